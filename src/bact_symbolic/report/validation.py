"""The validation section: the paper's numbers next to ours, and the figures
(V-g/V-f, root locus, the 125 psf frequency responses, turbulence PSD).

Numbers come from ``bact_symbolic.analysis.validation.validation_rows`` and
the paper's conditions from ``bact_symbolic.analysis.paper``; figures from
``bact_symbolic.analysis.plots`` (written to a temporary folder, their PDF
bytes kept).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from bact_symbolic.model import Model
from bact_symbolic.report.latex import escape_tex, number_tex

#: The q̄ range of the V-g/V-f diagram and the root locus (psf) and its samples.
Q_RANGE_PSF = (0.0, 200.0)
Q_SAMPLES = 401
#: Frequencies of the Bode plots (Hz): the paper's 0–12 Hz.
FREQUENCY_HZ = np.linspace(0.02, 12.0, 600)


def _num(value: float | None, digits: int = 4) -> str:
    if value is None or not math.isfinite(value):
        return "--"
    return "$" + number_tex(value, digits) + "$"


def _fixed(value: float | None, decimals: int, sign: bool = False) -> str:
    """Fixed decimals, as the paper prints its tables (2.20, not 2.2)."""
    if value is None or not math.isfinite(value):
        return "--"
    return f"${value:{'+' if sign else ''}.{decimals}f}$"


def _percent(ours: float, reference: float | None) -> str:
    if reference is None or reference == 0 or not math.isfinite(ours):
        return "--"
    return f"${100 * (ours - reference) / reference:+.1f}\\,\\%$"


def _quantity(text: str) -> str:
    """A validation row's description as LaTeX text (q_f as math)."""
    return escape_tex(text).replace(r"q\_f", r"$\bar q_f$")


def _row(r) -> dict:
    return {
        "key": r.key,
        "quantity": _quantity(r.quantity),
        "experiment": _num(r.experiment),
        "paper": _num(r.paper),
        "ours": _num(r.ours, 5),
        "difference": _num(r.difference, 3),
        "relative": _percent(r.ours, r.paper),
        "unit": escape_tex(r.unit),
        "note": escape_tex(r.note),
        "ok": {None: "", True: "yes", False: "\\textbf{no}"}[r.within_tolerance],
    }


def validation_context(model: Model) -> dict:
    from bact_symbolic.analysis import paper
    from bact_symbolic.analysis.validation import validation_rows

    rows = validation_rows(model)
    by_key = {r.key: r for r in rows}
    table6 = []
    for i, condition in enumerate(paper.TABLE6):
        r = by_key[f"table6.row{i + 1}"]
        table6.append(
            {
                "mach": f"${condition.mach:.2f}$",
                "q": f"${condition.q_psf:g}$",
                "theta_t": f"${condition.theta_t_deg:g}$",
                "te": f"${condition.delta_te_deg:g}$",
                "us": f"${condition.delta_us_deg:g}$",
                "experiment": _fixed(condition.pitch_experiment_deg, 1),
                "paper": _fixed(condition.pitch_model_deg, 2),
                "ours": _fixed(r.ours, 3),
                "difference": _fixed(r.difference, 3, sign=True),
                "ok": _row(r)["ok"],
            }
        )
    increments = [_row(r) for r in rows if r.group == "table6-increment"]
    increment_labels = {inc.name: inc for inc in paper.TABLE6_INCREMENTS}
    for item, r in zip(increments, [r for r in rows if r.group == "table6-increment"], strict=True):
        name = r.key.removeprefix("table6.increment_")
        inc = increment_labels[name]
        item["label"] = {"delta_us": r"\delta_{\mathrm{US}}", "delta_te": r"\delta_{\mathrm{TE}}"}.get(
            name, r"\theta_T"
        )
        item["rows"] = f"row {inc.baseline + 1} $-$ row {inc.changed + 1}"  # (the paper's sign: baseline − changed)
        item |= {
            "experiment": _fixed(inc.experiment_deg, 1),
            "paper": _fixed(inc.model_deg, 2),
            "ours": _fixed(r.ours, 3),
            "difference": _fixed(r.difference, 3, sign=True),
        }
    flutter = [_row(r) for r in rows if r.group == "flutter"]
    table7 = [_row(r) for r in rows if r.group == "table7"]
    frf = [_row(r) for r in rows if r.group == "frf"]
    return {
        "flutter": flutter,
        "flutter_q": by_key["flutter.q_psf"],
        "flutter_f": by_key["flutter.frequency_hz"],
        "table6": table6,
        "table6_tolerance": number_tex(paper.TABLE6_TOLERANCE_DEG),
        "increments": increments,
        "table7": table7,
        "table7_velocity": f"{paper.TABLE7_VELOCITY_FPS:g}",
        "frf": frf,
        "frf_q": f"{paper.FREQUENCY_RESPONSE.q_psf:g}",
        "frf_velocity": f"{paper.FREQUENCY_RESPONSE.velocity_fps:g}",
        "q_range": f"{Q_RANGE_PSF[0]:g}--{Q_RANGE_PSF[1]:g}",
        "flutter_tolerance": f"{100 * paper.FLUTTER_RELATIVE_TOLERANCE:g}",
    }


def validation_figures(model: Model) -> dict[str, bytes]:
    """V-g/V-f, root locus, Bode plots of TEI due to TE and US at 125 psf, and the turbulence PSD."""
    from bact_symbolic.analysis import flutter, frequency, paper, plots, turbulence

    target = paper.FREQUENCY_RESPONSE
    velocity = paper.FLUTTER.velocity_fps
    q = np.linspace(*Q_RANGE_PSF, Q_SAMPLES)
    point = flutter.flutter_point(model, velocity)
    figures: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory(prefix="bact-figures-") as tmp:
        folder = Path(tmp)
        plots.vg_plot(flutter.vg_data(model, q, velocity), folder / "vg", flutter=point)
        plots.root_locus_plot(flutter.root_locus_data(model, q, velocity), folder / "root-locus", flutter=point)
        for surface in target.inputs:
            # the grid and the peaks the table gives (on the grid alone a sharp peak drew 4 % low)
            peaks = frequency.response_peaks(
                model, target.q_psf, target.velocity_fps, surface, target.output, 0.0, target.f_max_hz
            )
            grid = np.union1d(FREQUENCY_HZ, [p.frequency_hz for p in peaks if p.frequency_hz >= FREQUENCY_HZ[0]])
            response = frequency.frequency_response(
                model, target.q_psf, target.velocity_fps, grid, inputs=surface, outputs=target.output
            )
            plots.bode_plot(response, folder / f"bode-{target.output}-{surface}", f_max_hz=target.f_max_hz)
        q_table7 = paper.TABLE7[1].q_over_qf * point.q_psf
        psd = turbulence.turbulence_psd(
            model, q_table7, paper.TABLE7_VELOCITY_FPS, None, paper.TABLE7_REFERENCE_SPEED_FPS, paper.TABLE7_SENSOR
        )
        plots.psd_plot(psd, folder / "psd-tei")
        for path in sorted(folder.glob("*.pdf")):
            figures[path.name] = path.read_bytes()
    return figures
