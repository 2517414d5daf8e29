"""The model-discrepancy workflow: compare the model with measured data, say
where they disagree, name the missing physical effect, add it to the
symbolic model, regenerate, and show how much of the gap is gone.

    result = run(dataset_dir)          # nothing written
    result = run(dataset_dir, out=dir) # augmented model, plots, summary
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from bact_symbolic.discrepancy.catalog import Candidate, build_catalog
from bact_symbolic.discrepancy.dataset import Dataset, load_dataset
from bact_symbolic.discrepancy.fit import MAX_EFFECTS, SELECTION, Fit, Fitter, ModelFactory, accepts
from bact_symbolic.discrepancy.gap import Noise, estimate_noise
from bact_symbolic.discrepancy.localize import Localization, localize
from bact_symbolic.discrepancy.predict import Predictor
from bact_symbolic.jsonable import jsonable
from bact_symbolic.model import Model, load_model


def augmentations_for(names: frozenset[str]):
    """The derivation's Augmentations for catalog augmentation names."""
    from bact_symbolic.derivation.bact import Augmentations

    return Augmentations(
        effectiveness="effectiveness" in names,
        structural_mode="mode" in names,
        delay_order=2 if "delay" in names else 0,
        circulatory_lags=1 if "lag" in names else 0,
    )


def derive_source(names: frozenset[str]) -> str:
    """Derive the augmented model symbolically and render its module."""
    from bact_symbolic.derivation import bact, generate

    return generate.render_linear(bact.derive(augmentations_for(names), nonlinear=False))


@dataclass
class Result:
    """Everything the workflow found; ``to_json`` gives the command's output."""

    dataset: Dataset
    noise: Noise
    baseline: Fit
    fits: list[Fit]
    selected: list[Fit]
    localization: Localization
    seconds: float

    @property
    def final(self) -> Fit:
        return self.selected[-1] if self.selected else self.baseline

    @property
    def effect(self) -> str:
        return self.selected[0].candidates[0].effect if self.selected else "none"

    def description(self) -> str:
        if not self.selected:
            total = self.baseline.gaps["total"]
            if total < SELECTION["min_gap"]:
                return (
                    f"The model agrees with the data within their noise (normalized gap {total:.2f}); "
                    "no effect is missing."
                )
            return (
                f"No effect of the catalog explains the gap (normalized gap {total:.2f}) clearly enough to be "
                "named; see the findings."
            )
        fit = self.selected[0]
        return fit.candidates[0].describe(fit.values[0])

    def effects(self) -> list[dict]:
        out = []
        for fit in self.selected:
            candidate, values, sigmas = fit.candidates[-1], fit.values[-1], fit.uncertainties[-1]
            out.append(
                {
                    "effect": candidate.effect,
                    "parameters": {**candidate.labels, **values},
                    "uncertainties": sigmas,
                    "description": candidate.describe(values),
                    "gap_after": fit.gaps["total"],
                    "gaps_after": fit.gaps,
                }
            )
        return out

    def ranking(self) -> list[dict]:
        none_bic = self.baseline.bic
        rows = [
            {
                "effect": "none",
                "variant": {},
                "gap_after": self.baseline.gaps["total"],
                "score": 0.0,
                "bic": none_bic,
                "parameters": {},
            }
        ]
        for fit in self.fits:
            c = fit.candidates[0]
            rows.append(
                {
                    "effect": c.effect,
                    "variant": dict(c.labels),
                    "gap_after": fit.gaps["total"],
                    "score": none_bic - fit.bic,
                    "bic": fit.bic,
                    "parameters": {**c.labels, **fit.values[0]},
                    "uncertainties": fit.uncertainties[0],
                    "seconds": fit.seconds,
                }
            )
        return sorted(rows, key=lambda row: -row["score"])

    def to_json(self) -> dict:
        effects = self.effects()
        return {
            "dataset": self.dataset.name,
            "effect": self.effect,
            "description": self.description(),
            "parameters": effects[0]["parameters"] if effects else {},
            "uncertainties": effects[0]["uncertainties"] if effects else {},
            "gap_before": self.baseline.gaps["total"],
            "gap_after": self.final.gaps["total"],
            "gaps_before": self.baseline.gaps,
            "gaps_after": self.final.gaps,
            "where": self.localization.findings,
            "ranking": self.ranking(),
            "effects": effects,
            "selection": dict(SELECTION),
            "noise": {"sources": self.noise.sources},
            "seconds": self.seconds,
        }


def run(
    dataset_dir: str | Path,
    out: str | Path | None = None,
    model: Model | None = None,
    progress: Callable[..., None] | None = None,
    workers: int = 2,
) -> Result:
    """Run the workflow on a dataset folder; write into the folder ``out``
    only if given (``bact discrepancy --out`` gives a temporary folder that
    ``bact_symbolic.output`` checks first and puts in place at the end).
    ``workers`` processes derive the augmented models while fits run
    (0: derive in this process). ``progress(message, total=None)`` is told
    of each fit and, when known, of the number of fits."""
    start = time.perf_counter()
    say = progress or (lambda message, total=None: None)
    dataset = load_dataset(dataset_dir, model)
    base = model or load_model()
    noise = estimate_noise(dataset)
    from threadpoolctl import threadpool_limits

    from bact_symbolic.workers import worker_pool

    # Small matrices: threaded BLAS only contends for the cores the
    # derivation workers need (measured: 41 s → 23 s on 2 cores).
    with worker_pool(workers) as executor, threadpool_limits(limits=1):
        factory = ModelFactory(base, derive_source, executor)
        return _run(dataset, None if out is None else Path(out), base, noise, factory, say, start)


def _run(dataset, out, base, noise, factory, say, start) -> Result:
    fitter = Fitter(dataset, noise, factory)
    prediction = fitter.predictor.predict(base)
    baseline = fitter.baseline(prediction)
    where = localize(dataset, noise, prediction, baseline.residuals, base)
    catalog = build_catalog(dataset, base.parameters, where.hints)
    # Derive the augmented models in the background; fit the others first.
    # The mode's derivation is the longest: start it first.
    needed = dict.fromkeys(frozenset({c.augmentation}) for c in catalog if c.augmentation)
    for names in sorted(needed, key=lambda n: "mode" not in n):
        factory.prefetch(names)
    fits = []
    remaining = list(catalog)
    total = len(remaining)
    say("fits", total=total)
    while remaining:
        # parameter-only candidates first, then whichever derived model is ready
        ready = [c for c in remaining if c.augmentation is None or factory.ready(frozenset({c.augmentation}))]
        candidate = (ready or remaining)[0]
        remaining.remove(candidate)
        say(f"fitting {candidate.key}")
        fits.append(fitter.fit([candidate]))
    fits.sort(key=lambda f: f.bic)
    selected: list[Fit] = []
    if fits and accepts(baseline, fits[0]):
        selected.append(fits[0])
        while len(selected) < MAX_EFFECTS and selected[-1].gaps["total"] >= SELECTION["min_gap"]:
            current = selected[-1]
            used = {c.effect for c in current.candidates}
            # Every other effect is tried: one that the first round ranked low
            # (it could not explain a gap another effect dominated) may be the
            # second effect. Cheap ones first, the mode last.
            others = [f.candidates[0] for f in fits if f.candidates[0].effect not in used]
            others.sort(key=lambda c: (c.augmentation is not None, c.augmentation == "mode"))
            for candidate in others:
                factory.prefetch(frozenset(c.augmentation for c in (*current.candidates, candidate) if c.augmentation))
            trials = []
            total += len(others)
            say("fits", total=total)
            for candidate in others:
                say(f"fitting {current.key} + {candidate.key}")
                trials.append(fitter.fit([*current.candidates, candidate], previous=current))
            trials.sort(key=lambda f: f.bic)
            if trials and accepts(current, trials[0]):
                selected.append(trials[0])
            else:
                break
    result = Result(dataset, noise, baseline, fits, selected, where, time.perf_counter() - start)
    if out is not None:
        write_outputs(result, out, factory, fitter.predictor)
    result.seconds = time.perf_counter() - start
    return result


def _augmentation_names(candidates: tuple[Candidate, ...]) -> frozenset[str]:
    return frozenset(c.augmentation for c in candidates if c.augmentation)


def write_outputs(result: Result, out: Path, factory: ModelFactory, predictor: Predictor) -> list[Path]:
    """The augmented generated model, its parameters, plots and a summary."""
    from bact_symbolic.discrepancy import report

    out.mkdir(parents=True, exist_ok=True)
    final = result.final
    names = _augmentation_names(final.candidates)
    module = factory.module(names)
    source = getattr(module, "SOURCE", None)
    if source is None:
        source = derive_source(names)
    written = []
    model_dir = out / "model"
    model_dir.mkdir(exist_ok=True)
    (model_dir / "bact_linear.py").write_text(source, encoding="utf-8")
    (model_dir / "__init__.py").write_text(
        '"""Augmented BACT model written by `bact discrepancy`."""\n', encoding="utf-8"
    )
    values = {}
    for candidate, fitted in zip(final.candidates, final.values, strict=True):
        for p in candidate.parameters:
            values[p.model_name] = fitted[p.name]
        values.update(candidate.fixed)
    extra = {k: v for k, v in final.model.extra.items()}
    overrides = {k: v for k, v in values.items() if k not in extra}
    (model_dir / "parameters.json").write_text(
        json.dumps(
            {
                "overrides": overrides,
                "augmentation_parameters": extra | {k: v for k, v in values.items() if k in extra},
                "augmentations": sorted(names),
            },
            indent=2,
        )
        + "\n",
        encoding="utf-8",
    )
    written += [model_dir / "bact_linear.py", model_dir / "parameters.json"]
    written += report.write(result, out, predictor)
    (out / "result.json").write_text(json.dumps(jsonable(result.to_json()), indent=2) + "\n", encoding="utf-8")
    written.append(out / "result.json")
    return written
