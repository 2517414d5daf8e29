"""The derivation report's section on the discrepancy workflow: the method,
the catalog (from the registry of effects), and the workflow's result on the
paper's own static data (Table 6, experimental column). Picked up by
``bact_symbolic.report``."""

from __future__ import annotations

import functools
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from bact_symbolic.discrepancy.effects import REGISTRY
from bact_symbolic.discrepancy.gap import RESOLVED_GAP
from bact_symbolic.discrepancy.localize import StaticIncrement
from bact_symbolic.discrepancy.workflow import AMBIGUOUS_EVIDENCE
from bact_symbolic.report.build import Inputs, Section
from bact_symbolic.report.latex import escape_tex, number_tex

if TYPE_CHECKING:
    from bact_symbolic.model import Model

PAPER_DATASET = Path(__file__).resolve().parents[1] / "data" / "examples" / "paper-table6"


@functools.cache
def _result():
    """The workflow on the paper's Table 6 data (deterministic: static data
    only, fits from fixed starts; derived in this process)."""
    from bact_symbolic.discrepancy.workflow import run

    return run(PAPER_DATASET, workers=0)


def catalog_rows(model: Model) -> list[dict]:
    """One row per registered effect: id, what it changes, what is fitted (LaTeX)."""
    rows = []
    for effect in REGISTRY.values():
        names = [c.name for c in effect.choices] + [p.name for p in effect.parameters(model)]
        rows.append(
            {
                "effect": escape_tex(effect.id),
                "adds": effect.changes_tex,
                # long names may break after an underscore
                "fitted": escape_tex(", ".join(names)).replace(r"\_", r"\_\allowbreak{}") if names else "--",
            }
        )
    return rows


def _context(inputs: Inputs) -> Mapping[str, object]:
    result = inputs.extra.get("discrepancy_result") or _result()
    data = result.to_json()
    model = result.baseline.model
    ranking = []
    for row in data["ranking"]:
        variant = ", ".join(f"{k} {v}" for k, v in row["variant"].items())
        ranking.append(
            {
                "effect": escape_tex(row["effect"]),
                "variant": escape_tex(variant),
                "gap": number_tex(row["gap_after"], 3),
                "score": number_tex(row["score"], 3),
            }
        )
    named = [
        {
            "effect": escape_tex(step.chosen.added.candidate.effect_id),
            "text": effect.describe_tex(model),
            "evidence": number_tex(step.chosen.evidence, 3),
            "gap": number_tex(step.fit.gaps.total, 3),
        }
        for step, effect in zip(result.steps, result.final.effects, strict=True)
    ]
    correlations = [
        {"first": _breakable(c.first), "second": _breakable(c.second), "value": number_tex(c.correlation, 2)}
        for c in result.correlations()
    ]
    ambiguous = [
        {
            "key": _breakable(t.added.candidate.key),
            "evidence": number_tex(t.evidence, 3),
            "text": t.added.describe_tex(model),
        }
        for t in result.ambiguous
    ]
    before, after = data["gap_before"], data["gap_after"]
    return {
        "catalog": catalog_rows(model),
        "resolved_gap": number_tex(RESOLVED_GAP, 3),
        "named": named,
        "correlations": correlations,
        "ambiguous": ambiguous,
        "ambiguous_within": number_tex(AMBIGUOUS_EVIDENCE, 3),
        "gap_before": number_tex(before, 3),
        "gap_after": number_tex(after, 3),
        "removed": number_tex(100 * (before - after) / before, 2) if before else "0",
        "removed_square": number_tex(100 * (1 - (after / before) ** 2), 2) if before else "0",
        "findings": [f["finding"] for f in data["where"]],
        "turntable_excess": _turntable_excess(result.localization.findings),
        "ranking": ranking,
        "noise": number_tex(result.noise.static_pitch_deg, 2),
        "dataset": result.dataset.name,
    }


def _breakable(label: str) -> str:
    """A candidate's parameter label in LaTeX, breakable after its punctuation."""
    text = escape_tex(label)
    for mark in (",", ".", "["):
        text = text.replace(mark, mark + r"\allowbreak{}")
    return text


def _turntable_excess(findings) -> str:
    """How much larger (%) the model's θ_T pitch increment is than measured."""
    for finding in findings:
        if isinstance(finding, StaticIncrement) and finding.setting == "θ_T" and finding.ratio:
            return number_tex(100 * (1 / finding.ratio - 1), 2)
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
