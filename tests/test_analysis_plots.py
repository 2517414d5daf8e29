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


def test_bode_draws_no_phase_where_the_response_is_zero(model):
    """An accelerometer reads nothing at 0 Hz, and the lower spoiler (no data in Tables
    1-5) moves nothing: the phase there was drawn, the neighbour's or 0, as if it were one."""
    response = frequency_response(model, 125.0, 400.0, np.linspace(0, 12, 25), ["te", "ls"], "tei")
    _, bottom = plots.bode_figure(response).axes
    te, ls = (line.get_ydata() for line in bottom.get_lines())
    assert np.isnan(te[0]) and np.all(np.isfinite(te[1:])) and np.all(np.isnan(ls))
    texts = [t.get_text() for t in bottom.get_legend().get_texts()]
    assert texts == ["TEI due to TE", "TEI due to LS (zero: no phase)"]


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


def _legend(axis) -> list[str]:
    return [t.get_text() for t in axis.get_legend().get_texts()]


def test_a_flutter_point_beyond_the_plotted_range_is_not_marked(model):
    """The open-loop flutter point (151 psf in the paper) is starred on a
    root locus to 200 psf, not on one to 100 psf (it was, at 151.2 psf)."""
    flutter = flutter_point(model)
    for q_max, starred in ((100.0, False), (200.0, True)):
        data = root_locus_data(model, np.linspace(0.0, q_max, 101))
        (axis,) = plots.root_locus_figure(data, flutter).axes
        assert any(label.startswith("flutter at 151.") for label in _legend(axis)) is starred, _legend(axis)
        assert any(line.get_marker() == "*" for line in axis.lines) is starred


def test_vg_legend_one_entry_and_colour_per_name_and_no_mode_mode():
    """Columns of one name share a colour and a legend entry ("controller
    mode" was listed twice in two colours); a name ending in "mode" gets no
    second one ("structural mode mode"); a closed-loop V-g says so."""
    from bact_symbolic.analysis.flutter import VgData

    q = np.linspace(0.0, 10.0, 3)
    values = np.array([[-1 + 20j, -2 + 30j, -3 + 40j, -4 + 0j]] * 3)
    vg = VgData(400.0, q, ("structural mode", "controller", "pitch", "controller"), values, values.imag, values.real)
    figure = plots.vg_figure(vg, closed_loop=True)
    damping, frequency = figure.axes
    for axis in (damping, frequency):
        assert _legend(axis) == ["structural mode", "controller mode", "pitch mode"]
        colours = [line.get_color() for line in axis.lines if np.size(line.get_xdata()) == q.size]
        assert colours[1] == colours[3] and len({colours[0], colours[1], colours[2]}) == 3
    assert damping.get_title() == "Closed-loop V-g / V-f at 400 fps"
    assert plots.vg_figure(vg).axes[0].get_title() == "V-g / V-f at 400 fps"


def test_closed_loop_root_locus_marks_only_points_in_range_and_poles_off_axis(model):
    """The report's closed-loop root locus (to 1.3 q_f) starred the closed-loop
    divergence at 426.4 psf, outside its range, and listed the TE actuator's
    poles (|Im s| ≈ 137 rad/s, beyond the view of twice the pitch frequency)
    as if drawn; its title did not say closed loop."""
    from bact_symbolic.controller import plots as loop_plots
    from bact_symbolic.controller.file import load_controller
    from bact_symbolic.controller.flutter import closed_loop_flutter_point, closed_loop_root_locus
    from bact_symbolic.controller.report_section import EXAMPLE

    K = load_controller(EXAMPLE, model)
    open_point, closed_point = flutter_point(model), closed_loop_flutter_point(model, K, 400.0)
    for q_max, starred in ((200.0, False), (500.0, True)):
        q = np.linspace(0.0, q_max, 101)
        figure = loop_plots.root_locus_comparison_figure(
            root_locus_data(model, q), closed_loop_root_locus(model, K, q, 400.0), open_point, closed_point
        )
        axis, zoom = figure.axes
        labels = _legend(axis)
        assert any(label.startswith("closed-loop divergence at 426.4") for label in labels) is starred, labels
        assert any(label.startswith("open-loop flutter at 151.") for label in labels)
        assert "closed: te actuator (off axis)" in labels and "closed: pitch" in labels
        (left, right), (bottom, top) = axis.get_xlim(), axis.get_ylim()
        for label in (line for line in axis.lines if line.get_label().startswith("closed: ")):
            group = [line for line in axis.lines if line.get_color() == label.get_color()]  # one colour per name
            x = np.concatenate([np.atleast_1d(line.get_xdata()) for line in group])
            y = np.concatenate([np.atleast_1d(line.get_ydata()) for line in group])
            inside = np.any((x >= left) & (x <= right) & (y >= bottom) & (y <= top))
            assert bool(inside) != label.get_label().endswith("(off axis)"), label.get_label()
        assert axis.get_title().startswith("Closed-loop root locus")
        # the lower panel zooms on the open loop's branches up to 1.3 q_f, in the upper half plane
        # (found by review: the loop's far poles left the wing's branches a few millimetres)
        near = root_locus_data(model, q).eigenvalues[q <= 1.3 * open_point.q_psf]
        (zoom_left, zoom_right), (zoom_bottom, zoom_top) = zoom.get_xlim(), zoom.get_ylim()
        assert zoom_left <= near.real.min() and near.real.max() <= zoom_right and zoom_bottom == 0.0
        assert zoom_top >= near.imag.max() and zoom_right - zoom_left < 0.5 * (right - left)


def test_vg_marks_a_mass_singularity_without_a_frequency(model, paper_parameters):
    """At 20 fps the apparent mass cancels the structural mass below 400 psf (det(M_s - M_a) of the
    hand model changes sign there): the V-g marks it by its q̄ alone ("nan Hz" was in the legend)."""
    from scipy.optimize import brentq

    import hand_reference

    def determinant(q):
        m = hand_reference.eq18(paper_parameters, q, 20.0)
        return np.linalg.det(m["M_s"] - m["M_a"])

    singular = brentq(determinant, 1.0, 400.0)
    flutter = flutter_point(model, 20.0, q_max_psf=400.0)
    assert flutter.kind == "mass-singularity" and flutter.q_psf == pytest.approx(singular, rel=1e-6)
    figure = plots.vg_figure(vg_data(model, np.linspace(0.0, 400.0, 81), 20.0), flutter)
    labels = [label for axis in figure.axes if axis.get_legend() for label in _legend(axis)]
    assert f"mass-singularity: {singular:.1f} psf" in labels
    assert not any("nan" in label for label in labels)


def test_figures_of_a_model_unstable_wind_off_are_drawn(tmp_path):
    """A negative plunge damping makes the model unstable at q̄ = 0 (no flutter point to mark):
    bode, vg and root locus are drawn all the same, as frf computes its response."""
    for kind in ("bode", "vg", "rootlocus"):
        out = tmp_path / kind
        command = [sys.executable, "-m", "bact_symbolic", "plot", "--kind", kind, "--set", "zeta_h=-0.01"]
        result = subprocess.run([*command, "--out", str(out)], capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr
        assert (out / f"{kind}.png").is_file()


def test_a_mode_has_one_colour_in_the_v_g_and_the_root_locus():
    """The two figures' data order their modes differently; colours followed that order, so
    a mode changed colour between them on a model with a further mode and a lag (found by
    review). They are taken by name now."""
    from bact_symbolic.derivation import bact, generate
    from bact_symbolic.derivation.augmentations import spec
    from bact_symbolic.model import Model

    augmentations = (spec("structural_mode"), spec("circulatory_lags", count=1))
    derivation = bact.derive(augmentations=augmentations, nonlinear=False)
    module = generate.module_from_source(generate.render_linear(derivation), "augmented")
    values = {"mode_frequency_hz": 6.0, "mode_phi_h": 0.3, "mode_phi_theta": 0.5, "lag_amplitude_1": 0.3}
    model = Model(generate.known_values(derivation), module).with_parameters(lag_pole_1=0.2, **values)
    grid = np.linspace(0.0, 250.0, 26)
    colours = {}
    for figure in (plots.vg_figure(vg_data(model, grid, 400.0)), plots.root_locus_figure(root_locus_data(model, grid))):
        for line in figure.axes[0].lines:
            if line.get_label().endswith("mode"):
                assert colours.setdefault(line.get_label(), line.get_color()) == line.get_color(), line.get_label()
    assert len(colours) == 4, colours


def test_figures_say_the_model_options_their_titles_do_not(tmp_path, monkeypatch):
    """``bact plot`` with --set writes the overrides above each figure (two runs with
    different values would otherwise look alike); without them nothing is added."""
    from bact_symbolic import cli

    heads = []
    save = plots.save

    def recording(figure, stem):
        paths = save(figure, stem)
        heads.append(figure.get_suptitle())
        return paths

    monkeypatch.setattr(plots, "save", recording)
    command = ["plot", "vg", "--points", "21", "--set", "K_theta=2800", "--set", "zeta_h = 0.02"]
    assert cli.main([*command, "--out", str(tmp_path / "set")]) == 0
    assert heads == ["made with --set K_theta=2800 --set 'zeta_h = 0.02'"]
    assert cli.main(["plot", "vg", "--points", "21", "--out", str(tmp_path / "plain")]) == 0
    assert heads[1:] == [""]
    # a closed-loop figure names its controller (found by review: its title said "Closed-loop" only)
    from bact_symbolic.controller.report_section import EXAMPLE

    closed = ["plot", "vg", "--points", "21", "--controller", str(EXAMPLE), "--out", str(tmp_path / "closed")]
    assert cli.main(closed) == 0
    assert heads[2:] == [f"made with --controller {EXAMPLE}"]


def test_a_long_footnote_is_wrapped_to_the_figure(model, tmp_path):
    """Found by review: a "made with --set ..." line of eight options ran off both sides of the figure."""
    words = " ".join(f"--set PARAMETER_{k}=1.2345" for k in range(12))
    with plots.footnote(f"made with {words}"):
        figure = plots.vg_figure(vg_data(model, np.linspace(0.0, 200.0, 21)))
        plots.save(figure, tmp_path / "vg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    box = figure._suptitle.get_window_extent(FigureCanvasAgg(figure).get_renderer())
    assert box.x0 >= 0 and box.x1 <= figure.bbox.width and "\n" in figure._suptitle.get_text()
