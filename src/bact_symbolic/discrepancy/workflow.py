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
from bact_symbolic.discrepancy.fit import MAX_EFFECTS, SELECTION, DerivedModel, Fit, Fitter, ModelFactory, accepts
from bact_symbolic.discrepancy.gap import Noise, estimate_noise
from bact_symbolic.discrepancy.localize import Localization, localize
from bact_symbolic.discrepancy.predict import Predictor
from bact_symbolic.jsonable import jsonable
from bact_symbolic.model import Model, load_model

#: Catalog augmentation names → the derivation's augmentation (id, options).
AUGMENTATION_SPECS = {
    "effectiveness": ("control_effectiveness", {}),
    "mode": ("structural_mode", {}),
    "delay": ("time_delay", {"order": 2}),
    "lag": ("circulatory_lags", {"count": 1}),
}


def derive_model(system_text: str, names: frozenset[str]) -> DerivedModel:
    """Derive the base system with the named augmentations symbolically and
    render its model folder (runs in a worker process)."""
    from bact_symbolic.derivation import augmentations, bact, generate, system

    base = system.parse_system(system_text, "the model's system file")
    specs = tuple(augmentations.spec(AUGMENTATION_SPECS[n][0], **AUGMENTATION_SPECS[n][1]) for n in sorted(names))
    d = bact.derive(base, augmentations=specs, nonlinear=False)
    return DerivedModel(
        generate.render_model_folder(d), augmentations.neutral_values(d.declarations.augmentations, d.system)
    )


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
        factory = ModelFactory(base, derive_model, executor)
        return _run(dataset, None if out is None else Path(out), base, noise, factory, say, start)


def _run(dataset, out, base, noise, factory, say, start) -> Result:
    fitter = Fitter(dataset, noise, factory)
    prediction = fitter.predictor.predict(base)
    baseline = fitter.baseline(prediction)
    where = localize(dataset, noise, prediction, baseline.residuals, base)
    catalog = build_catalog(dataset, base, where.hints)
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
    """The augmented model folder (re-derived, with its fitted parameters), plots and a summary."""
    from bact_symbolic.derivation.generate import write_files
    from bact_symbolic.discrepancy import report
    from bact_symbolic.model_folder import PARAMETER_FILE
    from bact_symbolic.parameters import dump_parameters

    out.mkdir(parents=True, exist_ok=True)
    final = result.final
    derived = factory.derived(_augmentation_names(final.candidates))
    fitted = {p.model_name for c in final.candidates for p in c.parameters} | {
        name for c in final.candidates for name in c.fixed
    }
    source = f"fitted by bact discrepancy to {result.dataset.name}"
    parameters = final.model.parameters
    parameters = type(parameters)(
        parameters.values,
        parameters.turbulence,
        parameters.units,
        {**parameters.sources, **dict.fromkeys(fitted, source)},
        parameters.overridden,
        parameters.turbulence_units,
    )
    files = dict(derived.files)
    title = f"Parameter values of the model {result.dataset.name} calls for (Tables 1-5, {source})"
    names = [name for name in final.model.parameter_names if name in parameters]
    files[PARAMETER_FILE] = dump_parameters(parameters, title, names)
    written = write_files(files, out / "model")
    written += report.write(result, out, predictor)
    (out / "result.json").write_text(json.dumps(jsonable(result.to_json()), indent=2) + "\n", encoding="utf-8")
    written.append(out / "result.json")
    return written
