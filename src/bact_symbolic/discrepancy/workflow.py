"""The model-discrepancy workflow: compare the model with measured data, say
where they disagree, name the missing physical effects, add them to the
symbolic model, regenerate, and show how much of the gap is gone.

    result = run(dataset_dir)          # nothing written
    result = run(dataset_dir, out=dir) # augmented model, plots, summary

Every candidate of the catalog (``effects.REGISTRY``) is fitted alone; then
a forward selection adds, one at a time, the candidate that lowers the
criterion of ``selection`` most, while one does.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bact_symbolic.discrepancy.dataset import Dataset, load_dataset
from bact_symbolic.discrepancy.effects import Augmentation, Scope, candidates
from bact_symbolic.discrepancy.fit import DerivedModel, Fit, Fitter, Mapper, ModelFactory, starting_points
from bact_symbolic.discrepancy.gap import Noise, estimate_noise
from bact_symbolic.discrepancy.localize import Localization, localize, misfit_pattern
from bact_symbolic.discrepancy.predict import Predictor
from bact_symbolic.discrepancy.selection import Change, Criterion, Step, Trial
from bact_symbolic.jsonable import jsonable
from bact_symbolic.model import Model, load_model

#: At most this many effects are named (a bound on the work, not a criterion).
MAX_EFFECTS = 4


def derive_model(system_text: str, augmentations: tuple[Augmentation, ...]) -> DerivedModel:
    """Derive the base system with the augmentations symbolically and render
    its model folder (runs in a worker process)."""
    from bact_symbolic.derivation import augmentations as derivation_augmentations
    from bact_symbolic.derivation import bact, generate, system

    base = system.parse_system(system_text, "the model's system file")
    specs = tuple(derivation_augmentations.spec(a.id, **dict(a.options)) for a in augmentations)
    d = bact.derive(base, augmentations=specs, nonlinear=False)
    neutral = derivation_augmentations.neutral_values(d.declarations.augmentations, d.system)
    return DerivedModel(generate.render_model_folder(d), neutral)


@dataclass(frozen=True)
class Correlation:
    """The correlation of two fitted parameters of different effects chosen together."""

    first: str
    second: str
    correlation: float


@dataclass(frozen=True)
class Result:
    """Everything the workflow found; ``to_json`` gives the command's output."""

    dataset: Dataset
    noise: Noise
    baseline: Fit
    fits: tuple[Fit, ...]
    trials: tuple[Trial, ...]
    steps: tuple[Step, ...]
    rounds: tuple[tuple[Trial, ...], ...]
    localization: Localization
    criterion: Criterion
    seconds: float

    @property
    def selected(self) -> tuple[Fit, ...]:
        """The fit after each step (the last holds every effect named)."""
        return tuple(step.fit for step in self.steps)

    @property
    def final(self) -> Fit:
        return self.steps[-1].fit if self.steps else self.baseline

    @property
    def effect(self) -> str:
        return self.steps[0].chosen.added.candidate.effect_id if self.steps else "none"

    def description(self) -> str:
        if not self.steps:
            total = self.baseline.gaps.total
            if not self.criterion.open(self.baseline):
                return (
                    f"The model agrees with the data within their noise (normalized gap {total:.2f}); "
                    "no effect is missing."
                )
            return (
                f"No effect of the catalog explains the gap (normalized gap {total:.2f}) clearly enough to be "
                "named; see the findings."
            )
        return " ".join(e.describe(self.baseline.model) for e in self.final.effects)

    def correlations(self) -> list[Correlation]:
        """Correlations between the parameters of different effects in the final fit."""
        final = self.final
        labels = final.estimate_labels()
        owner = [k for k, e in enumerate(final.effects) for _ in e.estimates]
        out = []
        for i in range(len(labels)):
            for j in range(i + 1, len(labels)):
                if owner[i] != owner[j]:
                    out.append(Correlation(labels[i], labels[j], float(final.correlation[i, j])))
        return out

    def effects(self) -> list[dict]:
        """Each effect named, with its parameters from the final (joint) fit."""
        out = []
        for step, effect in zip(self.steps, self.final.effects, strict=True):
            c = effect.candidate
            out.append(
                {
                    "effect": c.effect_id,
                    "parameters": {**c.labels, **effect.values},
                    "uncertainties": effect.sigmas,
                    "description": effect.describe(self.baseline.model),
                    "evidence": step.chosen.evidence,
                    "gap_after": step.fit.gaps.total,
                    "gaps_after": step.fit.gaps.to_json(),
                }
            )
        return out

    def ranking(self) -> list[dict]:
        none_bic = self.baseline.bic
        rows = [
            {
                "effect": "none",
                "variant": {},
                "gap_after": self.baseline.gaps.total,
                "score": 0.0,
                "bic": none_bic,
                "parameters": {},
            }
        ]
        for trial in self.trials:
            fit, effect = trial.fit, trial.added
            c = effect.candidate
            row = {
                "effect": c.effect_id,
                "variant": c.labels,
                "gap_after": fit.gaps.total,
                "score": none_bic - fit.bic,
                "bic": fit.bic,
                "evidence": trial.evidence,
                "parameters": {**c.labels, **effect.values},
                "uncertainties": effect.sigmas,
                "seconds": fit.seconds,
            }
            if trial.refused:
                row["refused"] = trial.refused
            rows.append(row)
        return sorted(rows, key=lambda row: -row["score"])

    def _best_not_named(self) -> dict | None:
        """The strongest candidate of the round that ended the selection (evidence ≤ 0, or refused)."""
        if len(self.rounds) <= len(self.steps) or not self.rounds[len(self.steps)]:
            return None
        best = max(self.rounds[len(self.steps)], key=lambda t: t.evidence)
        return {"effect": best.added.candidate.key, "evidence": best.evidence, "refused": best.refused}

    def to_json(self) -> dict:
        effects = self.effects()
        return {
            "dataset": self.dataset.name,
            "effect": self.effect,
            "description": self.description(),
            "parameters": effects[0]["parameters"] if effects else {},
            "uncertainties": effects[0]["uncertainties"] if effects else {},
            "gap_before": self.baseline.gaps.total,
            "gap_after": self.final.gaps.total,
            "gaps_before": self.baseline.gaps.to_json(),
            "gaps_after": self.final.gaps.to_json(),
            "where": self.localization.to_json(),
            "ranking": self.ranking(),
            "effects": effects,
            "correlations": [vars(c) for c in self.correlations()],
            "selection": {
                **self.criterion.to_json(),
                "steps": [
                    {"effect": s.chosen.added.candidate.key, "evidence": s.chosen.evidence, "tried": s.tried}
                    for s in self.steps
                ],
                "best_not_named": self._best_not_named(),
            },
            "noise": {"sources": self.noise.sources},
            "seconds": self.seconds,
        }


def run(
    dataset_dir: str | Path,
    out: str | Path | None = None,
    model: Model | None = None,
    progress: Callable[[str], None] | None = None,
    workers: int = 2,
    mapper: Mapper = map,
) -> Result:
    """Run the workflow on a dataset folder; write to ``out`` only if given.
    ``workers`` processes derive the augmented models while fits run
    (0: derive in this process); ``mapper`` runs the fit tasks of a round
    (``map(fit_task, tasks)``-like; default: in this process)."""
    start = time.perf_counter()
    say = progress or (lambda message: None)
    dataset = load_dataset(dataset_dir)
    if out is not None:
        out = Path(out)
        if out.exists() and not out.is_dir():
            from bact_symbolic.errors import InputError

            raise InputError(f"--out {out}: exists and is not a folder")
    base = model or load_model()
    noise = estimate_noise(dataset)
    executor = None
    if workers > 0:
        from concurrent.futures import ProcessPoolExecutor

        executor = ProcessPoolExecutor(max_workers=workers)
    try:
        from threadpoolctl import threadpool_limits

        # Small matrices: threaded BLAS only contends for the cores the
        # derivation workers need (measured: 41 s → 23 s on 2 cores).
        with threadpool_limits(limits=1):
            factory = ModelFactory(base, derive_model, executor)
            fitter = Fitter(dataset, noise, factory, mapper)
            result = analyse(fitter, say, start)
            if out is not None:
                write_outputs(result, out, factory, fitter.predictor)
            return replace(result, seconds=time.perf_counter() - start)
    finally:
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)


def analyse(fitter: Fitter, say: Callable[[str], None], start: float) -> Result:
    """Baseline, localization, every candidate alone, then the forward selection."""
    dataset, base, factory = fitter.dataset, fitter.factory.base, fitter.factory
    prediction = fitter.predictor.predict(base)
    baseline = fitter.baseline(prediction)
    where = localize(dataset, fitter.problem.noise, prediction, baseline.residuals, base)
    scope = Scope.of(dataset, base, where.hints)
    catalog = candidates(scope, base)
    # Derive the models the fits share in the background (the largest first).
    for names in reversed(factory.plan(catalog)):
        factory.prefetch(names)
    frequency_hz = np.concatenate([c.frequency_hz for c in dataset.channels]) if dataset.channels else np.zeros(0)
    criterion = Criterion()

    def judge(current: Fit, fits: list[Fit], tried: int) -> list[Trial]:
        patterns = (None, None)
        if dataset.channels:
            r = current.residuals
            patterns = (
                misfit_pattern(frequency_hz, r.magnitude_z**2 + r.phase_z**2, scope.modes_hz),
                misfit_pattern(frequency_hz, r.magnitude_z**2, scope.modes_hz),
            )
        trials = []
        for fit in fits:
            effect = fit.effects[-1]
            change = Change.between(frequency_hz, current, fit, patterns)
            refused = effect.candidate.effect.implausible(effect.values, scope, change)
            trials.append(Trial(fit, criterion.evidence(current, fit, tried), refused))
        return trials

    singles = [f for f in _fit_round(fitter, [[c] for c in catalog], scope, {}, {}, say) if f.informed]
    trials = judge(baseline, singles, len(singles))
    steps: list[Step] = []
    current, round_trials = baseline, trials
    rounds = [trials]
    while len(steps) < MAX_EFFECTS and criterion.open(current):
        supported = [t for t in round_trials if t.evidence > 0 and t.refused is None]
        if not supported:
            break
        chosen = max(supported, key=lambda t: t.evidence)
        refused = tuple(t for t in round_trials if t.evidence > 0 and t.refused is not None)
        steps.append(Step(chosen, len(round_trials), refused))
        current = chosen.fit
        # Candidates the data support alone (ΔBIC against the paper's model) are tried on top.
        used = {c.key for c in current.candidates}
        others = [
            t.fit.effects[-1].candidate
            for t in sorted(trials, key=lambda t: -t.evidence)
            if t.added.candidate.key not in used
            and baseline.chi_square - t.fit.chi_square > criterion.penalty(t.fit.n_parameters, t.fit.n_residuals, 1)
        ]
        if not others or not criterion.open(current):
            break
        known = {e.candidate.key: tuple(e.values.values()) for e in current.effects}
        warm = {t.added.candidate.key: tuple(t.added.values.values()) for t in trials}
        sets = [[*current.candidates, c] for c in others]
        round_trials = judge(current, _fit_round(fitter, sets, scope, known, warm, say), len(sets))
        rounds.append(round_trials)
    return Result(dataset, fitter.problem.noise, baseline, tuple(singles), tuple(trials), tuple(steps),
                  tuple(tuple(r) for r in rounds), where, criterion, time.perf_counter() - start)  # fmt: skip


def _fit_round(fitter: Fitter, sets, scope, current, warm, say) -> list[Fit]:
    """Fit each set of candidates (independent tasks): those whose model is
    ready first, the others as their derivations finish."""
    factory = fitter.factory
    base = factory.base
    order: list[int] = []
    fits: dict[int, Fit] = {}
    waiting = list(range(len(sets)))
    while waiting:
        ready = [i for i in waiting if factory.ready(factory.key(sets[i]))] or waiting[:1]
        waiting = [i for i in waiting if i not in ready]
        tasks = []
        for i in ready:
            say("fitting " + " + ".join(c.key for c in sets[i]))
            model = factory.model(factory.source(sets[i])) if factory.key(sets[i]) else base
            tasks.append(fitter.task(sets[i], starting_points(sets[i], model, scope, current, warm)))
        for i, fit in zip(ready, fitter.fit_many(tasks), strict=True):
            fits[i] = fit
            order.append(i)
    return [fits[i] for i in range(len(sets))]


def write_outputs(result: Result, out: Path, factory: ModelFactory, predictor: Predictor) -> list[Path]:
    """Into folder ``out``: the augmented model folder (``model/``, re-derived,
    with its fitted parameters), plots, ``summary.md`` and ``result.json``."""
    from bact_symbolic.discrepancy import report
    from bact_symbolic.model_folder import MANIFEST_NAME, PARAMETER_FILE
    from bact_symbolic.parameters import dump_parameters

    out.mkdir(parents=True, exist_ok=True)
    final = result.final
    derived = factory.derived(factory.needs(final.candidates))  # exactly the effects named
    source = f"fitted by bact discrepancy to {result.dataset.name}"
    fitted_model = factory.model(factory.source(final.candidates))
    fitted = set()
    for effect in final.effects:
        fitted |= set(effect.candidate.effect.targets(fitted_model, effect.candidate.labels).values())
        fitted |= set(effect.candidate.effect.fixed)
    parameters = final.model.parameters
    parameters = replace(parameters, sources={**parameters.sources, **dict.fromkeys(fitted, source)})
    files = dict(derived.files)
    title = f"Parameter values of the model {result.dataset.name} calls for (Tables 1-5, {source})"
    declared = [p["name"] for p in json.loads(derived.files[MANIFEST_NAME])["parameters"]]
    names = [name for name in declared if name in parameters]
    files[PARAMETER_FILE] = dump_parameters(parameters, title, names)
    folder = out / "model"
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
        written.append(folder / name)
    written += report.write(result, out, predictor)
    (out / "result.json").write_text(json.dumps(jsonable(result.to_json()), indent=2) + "\n", encoding="utf-8")
    written.append(out / "result.json")
    return written
