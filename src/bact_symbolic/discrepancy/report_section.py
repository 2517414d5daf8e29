"""The derivation report's section on the discrepancy workflow: the method,
the catalog, and the workflow's result on the paper's own static data
(Table 6, experimental column). Picked up by ``bact_symbolic.report``."""

from __future__ import annotations

import functools
import tempfile
from collections.abc import Mapping
from pathlib import Path

from bact_symbolic.discrepancy.catalog import EFFECTS
from bact_symbolic.discrepancy.fit import SELECTION
from bact_symbolic.report.build import Inputs, Section
from bact_symbolic.report.latex import number_tex

PAPER_DATASET = Path(__file__).resolve().parents[1] / "data" / "examples" / "paper-table6"

#: One line per catalog effect: what the augmentation adds and what is fitted.
CATALOG = {
    "control_effectiveness": (
        "a factor on a surface's $C_{L_\\delta}$ or $C_{M_\\delta}$ in Eqs (15)--(16)",
        "surface, coefficient, factor",
    ),
    "control_rate_derivatives": (
        "non-zero $C_{L_{\\dot\\delta}}$, $C_{M_{\\dot\\delta}}$ (zero in the paper)",
        "surface, C\\_L\\_rate, C\\_M\\_rate",
    ),
    "time_delay": ("a [2/2] Pad\\'e delay $e^{-s\\tau}$ in every command path, as extra states", "delay\\_s"),
    "structural_mode": (
        "a further coordinate $\\xi$ with modal mass, stiffness and damping; forces by virtual "
        "work of its aerodynamic shape; sensors see their own station's shape",
        "frequency\\_hz, damping\\_ratio, shapes",
    ),
    "unsteady_aerodynamics": (
        "circulatory lag states: $C(\\bar s) = 1 - A\\bar s/(\\bar s + b)$ on the $\\alpha$ forces ($\\bar s = sc/2U$)",
        "lag\\_amplitude, lag\\_pole",
    ),
    "structural_damping": ("Eq (11) with other damping ratios", "zeta\\_h, zeta\\_theta"),
    "actuator_dynamics": ("Eq (23) with another gain, frequency and damping", "surface, gain, frequency, damping"),
    "sensor_location": ("Eq (25) with another station $d$", "sensor, d\\_ft"),
    "none": ("the paper's model", "--"),
}


@functools.cache
def _result():
    """The workflow on the paper's Table 6 data (deterministic: static data
    only, fits from fixed starts; derived in this process)."""
    from bact_symbolic.discrepancy.workflow import run

    return run(PAPER_DATASET, workers=0)


def _context(inputs: Inputs) -> Mapping[str, object]:
    result = inputs.extra.get("discrepancy_result") or _result()
    data = result.to_json()
    effects = data["effects"]
    first = effects[0] if effects else None
    ranking = []
    for row in data["ranking"]:
        variant = ", ".join(f"{k} {v}" for k, v in row["variant"].items())
        ranking.append(
            {
                "effect": row["effect"].replace("_", "\\_"),
                "variant": variant.replace("_", "\\_"),
                "gap": number_tex(row["gap_after"], 3),
                "score": number_tex(row["score"], 3),
            }
        )
    before, after = data["gap_before"], data["gap_after"]
    return {
        "catalog": [{"effect": e.replace("_", "\\_"), "adds": CATALOG[e][0], "fitted": CATALOG[e][1]} for e in EFFECTS],
        "selection": {k: number_tex(v, 3) for k, v in SELECTION.items()},
        "effect": data["effect"].replace("_", "\\_"),
        "description": data["description"],
        "factor": number_tex(first["parameters"]["factor"], 3) if first else "--",
        "factor_sigma": number_tex(first["uncertainties"]["factor"], 2) if first else "--",
        "surface": first["parameters"].get("surface", "").upper() if first else "",
        "gap_before": number_tex(before, 3),
        "gap_after": number_tex(after, 3),
        "removed": number_tex(100 * (before - after) / before, 2) if before else "0",
        "removed_square": number_tex(100 * (1 - (after / before) ** 2), 2) if before else "0",
        "findings": [f["finding"] for f in data["where"]],
        "turntable_excess": _turntable_excess(data["where"]),
        "ranking": ranking,
        "noise": number_tex(result.noise.static_pitch_deg, 2),
        "dataset": result.dataset.name,
    }


def _turntable_excess(findings) -> str:
    """How much larger (%) the model's θ_T pitch increment is than measured."""
    for finding in findings:
        if finding.get("setting") == "θ_T" and finding.get("ratio"):
            return number_tex(100 * (1 / finding["ratio"] - 1), 2)
    return "--"


def _figures(inputs: Inputs) -> Mapping[str, bytes]:
    from bact_symbolic.discrepancy.predict import Predictor
    from bact_symbolic.discrepancy.report import static_plot

    result = inputs.extra.get("discrepancy_result") or _result()
    with tempfile.TemporaryDirectory() as folder:
        paths = static_plot(result, Predictor(result.dataset), Path(folder))
        pdf = next(p for p in paths if p.suffix == ".pdf")
        return {"discrepancy-static.pdf": pdf.read_bytes()}


def report_sections() -> list[Section]:
    return [
        Section("discrepancy", "latex/sections/discrepancy.tex.jinja", _context, after="validation", figures=_figures)
    ]
