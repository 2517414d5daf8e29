"""The derivation report's section on flutter suppression: how the loop is
closed and evaluated, and the shipped example controller (the LQG design of
the README) evaluated on the model: closed-loop flutter boundary, root locus
with and without it, margins against q̄, RMS in turbulence. Picked up by
``bact_symbolic.report`` (``SECTION_MODULES``)."""

from __future__ import annotations

import functools
import math
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bact_symbolic.controller.plots import ZOOM_Q_OVER_QF
from bact_symbolic.report.build import Inputs, Section
from bact_symbolic.report.latex import number_tex

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "controllers" / "lqg-te-170psf.toml"
#: The robustness range of the README's design, as fractions of the open-loop q_f, and its check grid.
ROBUST_RANGE = (0.5, 1.3)
ROBUST_POINTS = 801
#: Speeds of the boundary figure (fps) and the q̄/q_f of the margins' table, over the robustness range.
BOUNDARY_SPEEDS_FPS = tuple(float(v) for v in np.linspace(200.0, 600.0, 9))
#: The q̄/q_f of the margins figure, and every ``MARGIN_TABLE_EVERY``-th of them the table's.
MARGIN_CURVE_FRACTIONS = tuple(float(x) for x in np.linspace(*ROBUST_RANGE, 33))
MARGIN_TABLE_EVERY = 4
MARGIN_FRACTIONS = MARGIN_CURVE_FRACTIONS[::MARGIN_TABLE_EVERY]


@dataclass(frozen=True)
class Evaluation:
    """Everything the section shows, computed once per model."""

    controller: object
    velocity_fps: float
    open_point: object
    closed_point: object
    open_boundary: object
    closed_boundary: object
    margins: tuple
    margin_curve: tuple  # the margins on the figure's finer grid
    robust_growth: float
    rms: dict
    open_rms: object


@functools.cache
def _evaluate(model) -> Evaluation:
    from bact_symbolic.analysis.flutter import flutter_boundary, flutter_point
    from bact_symbolic.analysis.turbulence import rms_response
    from bact_symbolic.controller.file import load_controller
    from bact_symbolic.controller.flutter import LoopGrowth, closed_loop_flutter_boundary, closed_loop_flutter_point
    from bact_symbolic.controller.margins import margins_over_q
    from bact_symbolic.controller.response import closed_loop_rms

    controller = load_controller(EXAMPLE, model)
    velocity = float(controller.design.get("velocity_fps", 400.0))
    open_point = flutter_point(model, velocity)
    q_f = open_point.q_psf
    grid = np.linspace(ROBUST_RANGE[0] * q_f, ROBUST_RANGE[1] * q_f, ROBUST_POINTS)
    curve = tuple(margins_over_q(model, controller, [x * q_f for x in MARGIN_CURVE_FRACTIONS], velocity))
    return Evaluation(
        controller=controller,
        velocity_fps=velocity,
        open_point=open_point,
        closed_point=closed_loop_flutter_point(model, controller, velocity),
        open_boundary=flutter_boundary(model, BOUNDARY_SPEEDS_FPS),
        closed_boundary=closed_loop_flutter_boundary(model, controller, BOUNDARY_SPEEDS_FPS),
        margins=curve[::MARGIN_TABLE_EVERY],
        margin_curve=curve,
        robust_growth=float(LoopGrowth(model, controller, velocity)(grid).max()),
        rms={x: closed_loop_rms(model, controller, x * q_f, velocity) for x in (0.9, 1.2)},
        open_rms=rms_response(model, 0.9 * q_f, velocity),
    )


NONE = r"\text{--}"


def _factor(value) -> str:
    return NONE if value is None else number_tex(value, 3)


def _context(inputs: Inputs) -> Mapping[str, object]:
    from bact_symbolic.controller.loop import surface_states

    e = _evaluate(inputs.model)
    controller, design = e.controller, e.controller.design
    q_f = e.open_point.q_psf
    deflection, rate = surface_states(inputs.model)[design["surfaces"][0]]
    rows = []
    for fraction, result in zip(MARGIN_FRACTIONS, e.margins, strict=True):
        loop = result.loops[0]
        rows.append(
            {
                "fraction": number_tex(fraction, 3),
                "q": number_tex(result.q_psf, 4),
                "lower": _factor(loop.gain_margin_lower),
                "upper": _factor(loop.gain_margin_upper),
                "phase": _factor(loop.phase_margin_deg),
                "lead": _factor(loop.phase_lead_margin_deg),
                "disk": number_tex(loop.disk_margin, 3),
            }
        )
    sensors = design["sensors"]
    rms_rows = []
    for name in (*sensors, deflection, rate):
        unit = e.rms[0.9].units[name]
        scale = math.degrees(1.0) if unit in ("rad", "rad/s") else 1.0
        shown = unit.replace("rad", "deg")
        open_value = e.open_rms.rms_g.get(name)
        rms_rows.append(
            {
                "name": name.replace("_", "\\_"),
                "unit": shown,
                "open": NONE if open_value is None else number_tex(open_value, 3),
                "closed_09": number_tex(scale * e.rms[0.9][name], 3),
                "closed_12": number_tex(scale * e.rms[1.2][name], 3),
            }
        )
    closed = e.closed_point
    return {
        "order": controller.order,
        "design_q": number_tex(design["q_psf"], 4),
        "velocity": number_tex(e.velocity_fps, 4),
        "sensors": ", ".join(name.upper() for name in sensors),
        "surfaces": ", ".join(name.upper() for name in design["surfaces"]),
        "weights": [{"name": k.replace("_", "\\_"), "value": number_tex(v, 3)} for k, v in design["weights"].items()],
        "q_f": number_tex(q_f, 5),
        "f_f": number_tex(e.open_point.frequency_hz, 4),
        "closed_kind": closed.kind,
        "closed_q": number_tex(closed.q_psf, 5),
        "closed_ratio": number_tex(closed.q_psf / q_f, 3),
        "closed_f": number_tex(closed.frequency_hz, 4),
        "closed_mode": closed.mode,
        "low": number_tex(ROBUST_RANGE[0] * q_f, 4),
        "high": number_tex(ROBUST_RANGE[1] * q_f, 4),
        "range_low": number_tex(ROBUST_RANGE[0], 2),
        "range_high": number_tex(ROBUST_RANGE[1], 2),
        "robust_points": ROBUST_POINTS,
        "margin_curve_points": len(MARGIN_CURVE_FRACTIONS),
        "margin_table_points": len(MARGIN_FRACTIONS),
        "zoom_q_over_qf": number_tex(ZOOM_Q_OVER_QF, 3),
        "robust_growth": number_tex(e.robust_growth, 3),
        "margins": rows,
        "rms": rms_rows,
        "speeds_low": number_tex(BOUNDARY_SPEEDS_FPS[0], 4),
        "speeds_high": number_tex(BOUNDARY_SPEEDS_FPS[-1], 4),
        "file": EXAMPLE.name,
    }


def _figures(inputs: Inputs) -> Mapping[str, bytes]:
    from bact_symbolic.analysis import plots
    from bact_symbolic.analysis.flutter import root_locus_data
    from bact_symbolic.controller import plots as loop_plots
    from bact_symbolic.controller.flutter import closed_loop_root_locus

    e = _evaluate(inputs.model)
    q_f = e.open_point.q_psf
    # up to the closed loop's own instability (within 3 q_f), which the robustness range stops short of
    reach = e.closed_point.q_psf if math.isfinite(e.closed_point.q_psf) else 0.0
    grid = np.linspace(0.0, max(ROBUST_RANGE[1] * q_f, min(1.05 * reach, 3.0 * q_f)), 401)
    opened = root_locus_data(inputs.model, grid, e.velocity_fps)
    closed = closed_loop_root_locus(inputs.model, e.controller, grid, e.velocity_fps)
    figures = {
        "control-boundary": loop_plots.boundary_figure(e.open_boundary, e.closed_boundary, "with the LQG controller"),
        "control-root-locus": loop_plots.root_locus_comparison_figure(opened, closed, e.open_point, e.closed_point),
        "control-margins": loop_plots.margins_figure(e.margin_curve, q_f),
    }
    files = {}
    with tempfile.TemporaryDirectory() as folder:
        for name, figure in figures.items():
            _, pdf = plots.save(figure, Path(folder) / name)
            files[f"{name}.pdf"] = pdf.read_bytes()
    return files


def report_sections() -> list[Section]:
    return [Section("control", "latex/sections/control.tex.jinja", _context, figures=_figures)]
