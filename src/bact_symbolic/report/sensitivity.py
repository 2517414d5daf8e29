"""The report's section on exact sensitivities: the ten largest normalized
flutter sensitivities (table and bar chart), what dominates, and the
sensitivities of the Table 6 pitch at the largest turntable angle. Picked up
by ``bact_symbolic.report.build.discovered_sections``."""

from __future__ import annotations

import functools
import tempfile
from collections.abc import Mapping
from pathlib import Path

from bact_symbolic.analysis.sensitivity import (
    EquilibriumSensitivity,
    FlutterSensitivity,
    equilibrium_sensitivity,
    flutter_sensitivity,
)
from bact_symbolic.model import Model
from bact_symbolic.report.build import Inputs, Section
from bact_symbolic.report.latex import number_tex, unit_tex

#: The speed of the flutter sensitivities (fps), that of the paper's flutter point.
VELOCITY_FPS = 400.0
#: How many parameters the bar chart and the flutter table show.
COUNT = 10
#: How many parameters the equilibrium table shows.
EQUILIBRIUM_COUNT = 6
FIGURE = "sensitivity-flutter.pdf"


@functools.cache
def _flutter(model: Model) -> FlutterSensitivity:
    return flutter_sensitivity(model, VELOCITY_FPS)


def _table6_condition():
    """The Table 6 row with the largest turntable angle (the one the pitch depends on most)."""
    from bact_symbolic.analysis import paper

    return max(paper.TABLE6, key=lambda row: row.theta_t_deg)


def _equilibrium(model: Model) -> EquilibriumSensitivity:
    row = _table6_condition()
    deltas = {name: getattr(row, f"delta_{name}_deg", 0.0) for name in model.surface_names}
    return equilibrium_sensitivity(model, row.q_psf, row.theta_t_deg, deltas)


def _symbol(inputs: Inputs, name: str) -> str:
    return inputs.derivation.parameters.entries[name].latex


#: A derivative whose relative effect |(p/y) dy/dp| is below this is rounding
#: of an exact zero (the frequency's derivative by S, which enters as q̄ S) and printed as 0.
ROUNDING = 1e-12


def _derivative_tex(derivative: float, value: float, reference: float) -> str:
    if reference and abs(derivative * max(abs(value), 1.0) / reference) < ROUNDING:
        return "0"
    return number_tex(derivative, 4)


def _rows(inputs: Inputs, result, indices, columns) -> list[dict]:
    """Table rows; ``columns`` pairs each derivative array with the quantity it is of."""
    rows = []
    for k in indices:
        name = result.parameter_names[k]
        value = float(result.parameter_values[k])
        rows.append(
            {
                "symbol": _symbol(inputs, name),
                "value": number_tex(value, 5),
                "unit": unit_tex(result.parameter_units[k]),
                "columns": [_derivative_tex(float(column[k]), value, reference) for column, reference in columns],
                "normalized": f"{float(result.normalized[k]):+.3f}",
            }
        )
    return rows


def _frequency_separation(result: FlutterSensitivity) -> bool:
    """q_f rises with the pitch stiffness and the plunge mass and falls with the pitch inertia
    and the plunge stiffness: the signs of a flutter set by the pitch-plunge frequency separation."""
    n = dict(zip(result.parameter_names, result.normalized, strict=True))
    return bool(n["K_theta"] > 0 and n["m"] > 0 and n["I_theta"] < 0 and n["K_h"] < 0)


def _damping(result: FlutterSensitivity) -> float:
    """The largest |normalized| of the structural damping ratios (Eq 11)."""
    n = dict(zip(result.parameter_names, result.normalized, strict=True))
    return max(abs(n["zeta_h"]), abs(n["zeta_theta"]))


def _zero_valued(inputs: Inputs, result, derivative, unit: str) -> list[dict]:
    """Parameters whose value is 0 (normalized sensitivity 0) but which do move the result."""
    return [
        {"symbol": _symbol(inputs, name), "derivative": number_tex(float(derivative[k]), 4), "unit": unit}
        for k, name in enumerate(result.parameter_names)
        if result.parameter_values[k] == 0 and derivative[k] != 0
    ]


def _context(inputs: Inputs) -> Mapping[str, object]:
    flutter = _flutter(inputs.model)
    top = flutter.ranked()[:COUNT]
    moving = [k for k in range(len(flutter.parameter_names)) if flutter.dq_psf[k] or flutter.dfrequency_hz[k]]
    equilibrium = _equilibrium(inputs.model)
    equilibrium_top = [k for k in equilibrium.ranked() if equilibrium.dpitch_deg[k]][:EQUILIBRIUM_COUNT]
    first = top[0]
    large = [k for k in top if abs(flutter.normalized[k]) >= 0.5]
    row = _table6_condition()
    return {
        "velocity": number_tex(flutter.velocity_fps),
        "q_f": number_tex(flutter.q_psf, 5),
        "f_f": number_tex(flutter.frequency_hz, 4),
        "mode": flutter.mode,
        "count": COUNT,
        "parameters": len(flutter.parameter_names),
        "moving": len(moving),
        "still": len(flutter.parameter_names) - len(moving),
        "flutter": _rows(
            inputs, flutter, top, ((flutter.dq_psf, flutter.q_psf), (flutter.dfrequency_hz, flutter.frequency_hz))
        ),
        "first": {
            "symbol": _symbol(inputs, flutter.parameter_names[first]),
            "percent": number_tex(abs(float(flutter.normalized[first])), 3),
            "verb": "raises" if flutter.normalized[first] > 0 else "lowers",
        },
        "large": [
            {"symbol": _symbol(inputs, flutter.parameter_names[k]), "normalized": f"{flutter.normalized[k]:+.2f}"}
            for k in large
        ],
        "separation": _frequency_separation(flutter),
        "damping": number_tex(_damping(flutter), 2),
        "equilibrium": _rows(inputs, equilibrium, equilibrium_top, ((equilibrium.dpitch_deg, equilibrium.pitch_deg),)),
        "pitch": number_tex(equilibrium.pitch_deg, 4),
        "table6": {"q": number_tex(row.q_psf), "theta_t": number_tex(row.theta_t_deg)},
        "figure": FIGURE,
        "flutter_zero": _zero_valued(inputs, flutter, flutter.dq_psf, "psf"),
        "equilibrium_zero": _zero_valued(inputs, equilibrium, equilibrium.dpitch_deg, "deg"),
    }


def _figures(inputs: Inputs) -> Mapping[str, bytes]:
    from bact_symbolic.analysis.plots import sensitivity_plot

    labels = {name: f"${entry.latex}$" for name, entry in inputs.derivation.parameters.entries.items()}
    with tempfile.TemporaryDirectory() as folder:
        paths = sensitivity_plot(_flutter(inputs.model), Path(folder) / FIGURE.removesuffix(".pdf"), COUNT, labels)
        return {FIGURE: next(p for p in paths if p.suffix == ".pdf").read_bytes()}


def report_sections() -> list[Section]:
    return [
        Section("sensitivity", "latex/sections/sensitivity.tex.jinja", _context, after="validation", figures=_figures)
    ]
