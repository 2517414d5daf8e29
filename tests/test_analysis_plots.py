"""Figures: written as PNG and PDF, byte-reproducible, axes labelled with units."""

import hashlib
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from bact_symbolic.analysis import plots
from bact_symbolic.analysis.flutter import flutter_point, root_locus_data, vg_data
from bact_symbolic.analysis.frequency import frequency_response
from bact_symbolic.analysis.turbulence import turbulence_psd


@pytest.fixture(scope="module")
def figures(model):
    flutter = flutter_point(model)
    q = np.linspace(0.0, 200.0, 201)
    return {
        "vg": plots.vg_figure(vg_data(model, q), flutter),
        "rootlocus": plots.root_locus_figure(root_locus_data(model, q), flutter),
        "bode": plots.bode_figure(
            frequency_response(model, 125.0, 400.0, np.linspace(0, 12, 241), ["te", "us"], "tei")
        ),
        "psd": plots.psd_figure(turbulence_psd(model, 0.9 * flutter.q_psf, sensors=["tei", "lei"])),
    }


@pytest.mark.parametrize("kind", ["vg", "rootlocus", "bode", "psd"])
def test_axes_labelled_with_units_and_legends(figures, kind):
    for axis in figures[kind].axes:
        assert "(" in axis.get_ylabel() and axis.get_ylabel().endswith(")"), axis.get_ylabel()
        assert axis.get_legend() is not None
    bottom = figures[kind].axes[-1]
    assert "(" in bottom.get_xlabel() and bottom.get_xlabel().endswith(")")


def test_bode_axes_are_paper_style(figures):
    top, bottom = figures["bode"].axes
    assert bottom.get_xlim() == (0.0, 12.0) and bottom.get_xscale() == "linear"
    assert top.get_ylabel() == "magnitude (g/deg)" and bottom.get_ylabel() == "phase (deg)"
    assert [t.get_text() for t in top.get_legend().get_texts()] == ["TEI due to TE", "TEI due to US"]


def test_writes_png_and_pdf_without_dates_or_versions(figures, tmp_path):
    png, pdf = plots.save(figures["bode"], tmp_path / "sub" / "bode")
    assert png.read_bytes().startswith(b"\x89PNG") and pdf.read_bytes().startswith(b"%PDF")
    assert b"Software" not in png.read_bytes()
    assert b"CreationDate" not in pdf.read_bytes() and b"Producer" not in pdf.read_bytes()
    again = plots.save(figures["bode"], tmp_path / "again")
    assert png.read_bytes() == again[0].read_bytes() and pdf.read_bytes() == again[1].read_bytes()


def _figure_of(x, y):
    """A figure with each kind of artist the report uses, from data x, y."""
    figure, (axes,) = plots._figure()
    axes.plot(x, y, label="line (-)")
    axes.plot([x[7]], [y[7]], "ko")
    axes.fill_between(x, y, 0.5 * y, alpha=0.3)
    axes.barh([1.0, 2.0], [y[3], y[5]])
    axes.annotate("point", xy=(x[9], y[9]), xytext=(x[2], y[12]))
    axes.text(x[4], y[20], "label")
    return figure


def test_last_bit_differences_do_not_change_the_pdf(tmp_path):
    """Another CPU's BLAS can change a result's last bits; the saved figure must not change."""
    x = np.linspace(0.0, 10.0, 41)  # multiples of 1/4: exact in nine digits
    y = x * x / 8
    wobble = 1 + 1e-11 * np.where(np.arange(41) % 2, 1.0, -1.0)
    raw = []
    for data in ((x, y), (x * wobble, y * wobble[::-1])):
        buffer = tmp_path / f"raw{len(raw)}.pdf"
        _figure_of(*data).savefig(buffer, metadata=plots.PDF_METADATA)  # matplotlib alone
        raw.append(buffer.read_bytes())
    assert raw[0] != raw[1], "the raw PDFs should show the perturbation (else this test shows nothing)"
    first = plots.save(_figure_of(x, y), tmp_path / "first")[1].read_bytes()
    second = plots.save(_figure_of(x * wobble, y * wobble[::-1]), tmp_path / "second")[1].read_bytes()
    assert first == second


def test_rounded_keeps_nine_significant_digits():
    values = np.array([123456789.4, -0.000123456789123, 0.0, np.inf, np.nan, 1.0 + 4e-10])
    out = plots.rounded(values)
    assert out[0] == 123456789.0 and out[1] == -0.000123456789 and out[2] == 0.0
    assert out[3] == np.inf and np.isnan(out[4]) and out[5] == 1.0


SCRIPT = textwrap.dedent(
    """
    import hashlib, sys
    import numpy as np
    import bact_symbolic
    from bact_symbolic.analysis import flutter, frequency, plots, turbulence
    model = bact_symbolic.load_model()
    point = flutter.flutter_point(model)
    q = np.linspace(0.0, 200.0, 101)
    out = sys.argv[1]
    files = []
    files += plots.vg_plot(flutter.vg_data(model, q), out + "/vg", point)
    files += plots.root_locus_plot(flutter.root_locus_data(model, q), out + "/rootlocus", point)
    files += plots.bode_plot(frequency.frequency_response(model, 125.0, 400.0, np.linspace(0, 12, 121)), out + "/bode")
    files += plots.psd_plot(turbulence.turbulence_psd(model, 0.9 * point.q_psf), out + "/psd")
    for path in files:
        print(path.name, hashlib.sha256(path.read_bytes()).hexdigest())
    """
)


@pytest.mark.slow
def test_byte_identical_across_processes(tmp_path):
    """Two processes with different hash seeds write the same bytes."""
    outputs = []
    for seed in ("1", "2"):
        folder = tmp_path / seed
        folder.mkdir()
        env = os.environ | {"PYTHONHASHSEED": seed, "MPLBACKEND": "Agg"}
        result = subprocess.run([sys.executable, "-c", SCRIPT, str(folder)], capture_output=True, text=True, env=env)
        assert result.returncode == 0, result.stderr
        outputs.append(result.stdout)
    assert outputs[0] == outputs[1]
    assert len(outputs[0].splitlines()) == 8
    assert hashlib.sha256(b"").hexdigest() not in outputs[0]
