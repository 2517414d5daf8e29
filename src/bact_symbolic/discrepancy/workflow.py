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

import functools
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bact_symbolic.discrepancy.dataset import Dataset, load_dataset
from bact_symbolic.discrepancy.effects import Augmentation, Candidate, Scope, SurfaceAerodynamics, candidates
from bact_symbolic.discrepancy.fit import DerivedModel, Fit, Fitter, Mapper, ModelFactory, starting_points
from bact_symbolic.discrepancy.gap import (
    RESOLVED_GAP,
    STATED_FRF,
    WHITE_SECOND_DIFFERENCE_CORRELATION,
    Noise,
    estimate_noise,
    second_difference_correlation,
)
from bact_symbolic.discrepancy.localize import Localization, UnitsSuspect, localize, misfit_pattern
from bact_symbolic.discrepancy.predict import Predictor
from bact_symbolic.discrepancy.selection import Change, Criterion, Step, Trial
from bact_symbolic.jsonable import jsonable
from bact_symbolic.model import Model, load_model

#: At most this many effects are named (a bound on the work, not a criterion).
MAX_EFFECTS = 4
#: The residuals' second differences (``gap.second_difference_correlation``) are said to be
#: correlated beyond white noise's −2/3 by more than ``correlation_margin``, from this many on.
LEAST_CORRELATION_POINTS = 100


def correlation_margin(n: int) -> float:
    """0.1, or 5 sampling deviations of the lag-one correlation of n second differences of white
    noise if more (Bartlett's formula with ρ₁ = −2/3, ρ₂ = 1/6: variance 0.30/n, as a simulation
    gives; measured -0.64 to -0.67 on white data of 9504, -0.47 to -0.50 on noise averaged over 5
    frequencies, found by review; it read 0.61/n, seven deviations, and missed those below 2000)."""
    return max(0.1, 5.0 * math.sqrt(0.30 / max(n, 1)))


def derive_model(system_text: str, augmentations: tuple[Augmentation, ...], folder: bool = False) -> DerivedModel:
    """Derive the base system with the augmentations symbolically and render
    its linear module, what the fits evaluate, or with ``folder`` its whole
    model folder, as the output's ``model/`` (runs in a worker process; the
    folder's sensitivity module is half of the time)."""
    from bact_symbolic.derivation import augmentations as derivation_augmentations
    from bact_symbolic.derivation import bact, generate, system
    from bact_symbolic.model_folder import LINEAR_MODULE

    base = system.parse_system(system_text, "the model's system file")
    specs = tuple(derivation_augmentations.spec(a.id, **dict(a.options)) for a in augmentations)
    d = bact.derive(base, augmentations=specs, nonlinear=False)
    neutral = derivation_augmentations.neutral_values(d.declarations.augmentations, d.system)
    files = generate.render_model_folder(d) if folder else {LINEAR_MODULE: generate.render_linear(d)}
    return DerivedModel(files, neutral)


def is_paper_model(model: Model) -> bool:
    """Whether the fits start from the shipped model with Tables 1–5 (not a --model folder, no --set)."""
    return model.folder is None and not model.parameters.overridden


@dataclass(frozen=True)
class Correlation:
    """The correlation of two fitted parameters of different effects chosen together."""

    first: str
    second: str
    correlation: float


#: Candidates whose evidence (the extended BIC's improvement, ``selection.Criterion``, about
#: 2 ln of the Bayes factor) is within this of the best one's are not told apart by the data: on
#: Kass and Raftery's (1995) scale a difference below 2 is "not worth more than a bare mention"
#: (flutter rows alone, four numbers, are often so). The step then names none of them; a lead
#: of 2 or more ("positive" evidence) names the best.
AMBIGUOUS_EVIDENCE = 2.0
#: Effects named that leave this share of the total gap or more, where the noise still
#: resolves it, are said to leave most of it: what is missing may be outside the catalog
#: (a structural mode at 35 Hz in data to 15 Hz, too weak for the localization's growth test,
#: left 70 % as four unrelated effects; the tests' hidden catalog effects, named, leave at most 20 %).
MOSTLY_LEFT = 0.5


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
    skipped: tuple[Skipped, ...] = ()
    #: The candidates of the round that ended the selection whose evidence is within
    #: ``AMBIGUOUS_EVIDENCE`` of the best one's (empty: it did not end so), best first.
    ambiguous: tuple[Trial, ...] = ()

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

    @property
    def weak(self) -> bool:
        """Whether the best candidate of the round that ended the selection leads adding nothing
        (evidence 0) by less than ``AMBIGUOUS_EVIDENCE``: it is one of those not told apart."""
        return bool(self.ambiguous) and self.ambiguous[0].evidence < AMBIGUOUS_EVIDENCE

    @property
    def supported_below_gap(self) -> tuple[Trial, ...]:
        """Where the paper's model leaves a gap below what the noise resolves (no selection ran):
        the candidates fitted alone that the criterion supports by ``AMBIGUOUS_EVIDENCE`` or more
        and that are not refused, best first."""
        if self.steps or self.criterion.open(self.baseline):
            return ()
        supported = [t for t in self.trials if t.refused is None and t.evidence >= AMBIGUOUS_EVIDENCE]
        return tuple(sorted(supported, key=lambda t: -t.evidence))

    def _tied(self) -> str:
        """What the round that ended the selection could not tell apart ('' if nothing)."""
        if not self.ambiguous:
            return ""
        nothing = "none (the model as it is)" if not self.steps else "none (no further effect)"
        keys = [t.added.candidate.key for t in self.ambiguous] + ([nothing] if self.weak else [])
        if len(keys) == 2 and self.weak:
            best = self.ambiguous[0]
            return (
                f"The best candidate, {keys[0]}, has evidence {best.evidence:.1f}, less than "
                f"{AMBIGUOUS_EVIDENCE:g} (not worth more than a bare mention): the data cannot tell it apart "
                f"from {nothing}, so it is not named."
            )
        return (
            f"The data cannot tell apart {', '.join(keys)}: their evidence is within {AMBIGUOUS_EVIDENCE:g} of each "
            "other, so none of them is named (data of other kinds would decide)."
        )

    def _below_gap(self) -> str:
        """A gap below what the noise resolves, and the effects the criterion still supports."""
        total, resolved = self.baseline.gaps.total, self.criterion.resolved_gap
        supported = self.supported_below_gap
        if not supported:
            return (
                f"The model agrees with the data within their noise (normalized gap {total:.2f}); no effect is missing."
            )
        best = supported[0]
        # rivals as the selection counts them (``analyse``): any other effect the criterion supports at all,
        # within AMBIGUOUS_EVIDENCE of the best (found by review: only those of evidence 2 or more were)
        alike = [best] + [
            t
            for t in self.trials
            if t.refused is None
            and t.evidence > 0
            and t.evidence >= best.evidence - AMBIGUOUS_EVIDENCE
            and t.added.candidate.key != best.added.candidate.key
        ]
        if len(alike) > 1:
            listed = ", ".join(f"{t.added.candidate.key} (evidence {t.evidence:.1f})" for t in alike)
            support = f"the data support {listed} alike (within {AMBIGUOUS_EVIDENCE:g} of each other)."
        else:
            support = (
                f"the data support {best.added.candidate.key} (evidence {best.evidence:.1f}; it lowers the gap to "
                f"{best.fit.gaps.total:.2f}). Fitted alone: {best.added.describe(self.baseline.model)}"
            )
        return (
            f"The model's gap is below what the noise resolves (normalized gap {total:.2f}, less than {resolved:g}), "
            f"so no effect is named, but {support} An effect too small to show in the gap may be missing, or the "
            "model's form may differ a little from the data's (why nothing is named below that gap)."
        )

    def description(self) -> str:
        units = [f.finding for f in self.localization.findings if isinstance(f, UnitsSuspect)]
        parts = [*(u[0].upper() + u[1:] + "." for u in units), self._description(), self.noise_warning]
        return " ".join(part for part in parts if part)

    @functools.cached_property  # (asked for by the description and the JSON: computed once, found by review)
    def noise_warning(self) -> str | None:
        """A warning that the frequency-response residuals the effects named leave are correlated from
        one frequency to the next (None: they are not, or too few to tell)."""
        if not self.dataset.channels:
            return None
        rho, n = second_difference_correlation(self.final.residuals)
        if n < LEAST_CORRELATION_POINTS or not rho > WHITE_SECOND_DIFFERENCE_CORRELATION + correlation_margin(n):
            return None
        said = (
            f"The frequency-response residuals left are correlated from one frequency to the next (their second "
            f"differences correlate by {rho:.2f}; white noise's by -0.67)"
        )
        if STATED_FRF.keys() & self.dataset.noise.keys():  # (the σ stated may be right; the independence is not)
            return (
                f"{said}: the criterion takes them as independent, so its evidence overstates what the data show "
                "(a fit follows the correlated noise), or a misfit is left that the model does not follow."
            )
        return (
            f"{said}: the noise may be correlated, and its "
            "estimate from second differences then too small (for noise averaged over 5 neighbouring frequencies, "
            "0.37 of it), so that what is named on it may not be there; or a misfit is left that the model does not "
            "follow. State the noise in dataset.toml [noise] (frf_log_magnitude, frf_phase_deg) if it is known."
        )

    def _description(self) -> str:
        tied = self._tied()
        if not self.steps and tied:
            return tied
        if not self.steps:
            total = self.baseline.gaps.total
            if not self.criterion.open(self.baseline):
                return self._below_gap()
            within = self._within_estimate()
            if within is not None:
                return within
            return (
                f"No effect of the catalog explains the gap (normalized gap {total:.2f}) clearly enough to be "
                "named; see the findings."
            )
        named = [e.describe(self.baseline.model) for e in self.final.effects]
        left = self.final.gaps.total >= MOSTLY_LEFT * self.baseline.gaps.total and not self.gap_resolved
        return " ".join([*named, *([self._gap_left()] if left else []), *([tied] if tied else [])])

    def _within_estimate(self) -> str | None:
        """Where nothing is named, no candidate had evidence of ``AMBIGUOUS_EVIDENCE`` or more (refused
        or not), and the gap is the frequency responses' alone: that it is within what the noise
        estimate's own chance error allows, if it is (``Residuals.frf_gap_within_estimate``); None
        otherwise."""
        gaps, resolved = self.baseline.gaps, self.criterion.resolved_gap
        if any(value >= resolved for kind, value in gaps.by_kind().items() if kind != "frf"):
            return None
        if any(t.evidence >= AMBIGUOUS_EVIDENCE for t in self.trials):
            return None  # (a candidate refused as implausible may still be what is missing)
        residuals = self.baseline.residuals
        within = residuals.frf_gap_within_estimate(self.noise)
        if within >= resolved:
            return None
        shown = math.floor(100 * within) / 100  # (not 0.30 for 0.2996, "less than 0.3")
        return (
            f"No effect of the catalog is clearly enough supported to be named, and the gap (normalized gap "
            f"{gaps.total:.2f}) is within what the noise estimate's own chance error allows on these "
            f"{residuals.magnitude_z.size} frequency-response points ({shown:.2f} with it allowed for, less than "
            f"{resolved:g}): the data do not show that the model lacks an effect; see the findings. State the "
            "noise in dataset.toml [noise] (frf_log_magnitude, frf_phase_deg) if it is known."
        )

    @property
    def gap_resolved(self) -> bool:
        """Whether the model with the effects named agrees with the data within their noise."""
        return not self.criterion.open(self.final)

    def _gap_left(self) -> str:
        """What the effects named leave (``MOSTLY_LEFT`` or more of a gap the noise resolves)."""
        after, before, resolved = self.final.gaps.total, self.baseline.gaps.total, self.criterion.resolved_gap
        return (
            f"{'These effects leave' if len(self.steps) > 1 else 'This effect leaves'} a normalized gap of "
            f"{after:.2f} (of {before:.2f}; a model that explains the data leaves less than {resolved:g}): what "
            "is missing may not be in the catalog, and what is named may only stand in for it."
        )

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
                    "uncertainties": _finite_or_none(effect.sigmas),
                    "description": effect.describe(self.baseline.model),
                    "determined": effect.determined,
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
                "uncertainties": _finite_or_none(effect.sigmas),
                "seconds": fit.seconds,
            }
            if trial.refused:
                row["refused"] = trial.refused
            rows.append(row)
        return sorted(rows, key=lambda row: -row["score"])

    def _best_not_named(self) -> dict | None:
        """The strongest candidate of the round that ended the selection (evidence ≤ 0 or a bare mention
        below ``AMBIGUOUS_EVIDENCE``, tied, or refused)."""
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
            "gap_resolved": self.gap_resolved,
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
                "ambiguous": [{"effect": t.added.candidate.key, "evidence": t.evidence} for t in self.ambiguous]
                + ([{"effect": "none", "evidence": 0.0}] if self.weak else []),
                "supported_below_gap": [
                    {
                        "effect": t.added.candidate.key,
                        "evidence": t.evidence,
                        "gap_after": t.fit.gaps.total,
                        "parameters": {**t.added.candidate.labels, **t.added.values},
                        "uncertainties": _finite_or_none(t.added.sigmas),
                    }
                    for t in self.supported_below_gap
                ],
                "not_fitted": [
                    {"effect": s.candidate.key, "step": s.step + 1, "reason": s.reason} for s in self.skipped
                ],
            },
            "noise": {"sources": self.noise.sources, "warning": self.noise_warning},
            "seconds": self.seconds,
        }


def run(
    dataset_dir: str | Path | Dataset,
    out: str | Path | None = None,
    model: Model | None = None,
    progress: Callable[..., None] | None = None,
    workers: int = 1,
    mapper: Mapper = map,
) -> Result:
    """Run the workflow on a dataset folder (or a ``Dataset`` loaded from one for
    this model); write into the folder ``out``
    only if given (``bact discrepancy --out`` gives a temporary folder that
    ``bact_symbolic.output`` checks first and puts in place at the end).
    ``workers`` processes derive the augmented models while fits run, and
    with ``out`` the model folder and a share of the FRF figures (0: all in
    this process; one, the default, derives them one after the other with
    its caches warm and leaves the other core of a two-core machine to the
    fits: measured faster than two); ``mapper`` runs the fit
    tasks of a round (``map(fit_task, tasks)``-like, e.g. a Dask client's;
    default: in this process). ``progress(message, total=None)`` is told of
    each fit and of the number of fits planned so far."""
    from threadpoolctl import threadpool_limits

    from bact_symbolic.workers import worker_pool

    start = time.perf_counter()
    say = _Progress(progress)
    dataset = dataset_dir if isinstance(dataset_dir, Dataset) else load_dataset(dataset_dir, model)
    base = model or load_model()
    noise = estimate_noise(dataset, Predictor(dataset).frf(base) if dataset.channels else None)
    # Small matrices: threaded BLAS only contends for the cores the
    # derivation workers need (measured: 41 s → 23 s on 2 cores).
    with worker_pool(workers) as executor, threadpool_limits(limits=1):
        factory = ModelFactory(base, derive_model, executor)
        fitter = Fitter(dataset, noise, factory, mapper)
        result = analyse(fitter, say, start)  # (its seconds: the analysis, as result.json and --json both give it)
        if out is not None:
            write_outputs(result, Path(out), factory, fitter.predictor)
        return result


class _Progress:
    """Tells ``progress(message)`` of each fit, and ``progress(message, total=N)``
    of the number of fits planned so far (it grows by round)."""

    def __init__(self, progress: Callable[..., None] | None) -> None:
        self.progress, self.total = progress, 0

    def __call__(self, message: str) -> None:
        if self.progress is not None:
            self.progress(message)

    def planned(self, count: int) -> None:
        self.total += count
        if self.progress is not None:
            self.progress("fits", total=self.total)


def analyse(fitter: Fitter, say: Callable[[str], None], start: float) -> Result:
    """Baseline, localization, every candidate alone, then the forward selection."""
    dataset, base, factory = fitter.dataset, fitter.factory.base, fitter.factory
    prediction = fitter.predictor.predict(base)
    baseline = fitter.baseline(prediction)
    where = localize(dataset, fitter.problem.noise, prediction, baseline.residuals, base)
    scope = Scope.of(dataset, base, where.hints)
    if dataset.channels:  # the data's own estimate of the derivatives of surfaces that have none
        # (the base model's prediction is that at zero derivatives: not evaluated again)
        found = SurfaceAerodynamics().linear_estimates(
            dataset, base, scope, prediction.frf_points, fitter.predictor.frf_points
        )
        scope = replace(scope, hints=replace(scope.hints, surface_derivatives=found))
    selection = _Selection(fitter, scope, say)
    catalog = candidates(selection.scope, base)
    # Derive the models the fits share in the background (the largest first).
    for names in reversed(factory.plan(catalog)):
        factory.prefetch(names)
    trials = selection.round(baseline, [[c] for c in catalog])
    steps: list[Step] = []
    ambiguous: tuple[Trial, ...] = ()
    current, round_trials, rounds = baseline, trials, [trials]
    while len(steps) < MAX_EFFECTS and selection.criterion.open(current):
        supported = [t for t in round_trials if t.evidence > 0 and t.refused is None]
        if not supported:
            break
        chosen = max(supported, key=lambda t: t.evidence)
        rivals = [t for t in supported if t.added.candidate.key != chosen.added.candidate.key]
        rivals = [t for t in rivals if t.evidence >= chosen.evidence - AMBIGUOUS_EVIDENCE]
        if rivals or chosen.evidence < AMBIGUOUS_EVIDENCE:  # the data cannot tell these apart: none is named
            # (adding nothing, evidence 0, is a rival too: a lead below 2 over it is a bare mention)
            ambiguous = (chosen, *sorted(rivals, key=lambda t: -t.evidence))
            break
        refused = tuple(t for t in round_trials if t.evidence > 0 and t.refused is not None)
        steps.append(Step(chosen, len(round_trials), refused))
        current = chosen.fit
        others = selection.further(current, baseline, trials, catalog)
        if not others or not selection.criterion.open(current):
            break
        known = {e.candidate.key: tuple(e.values.values()) for e in current.effects}
        warm = {t.added.candidate.key: tuple(t.added.values.values()) for t in trials}
        round_trials = selection.round(current, [[*current.candidates, c] for c in others], known, warm)
        rounds.append(round_trials)
    return Result(dataset, fitter.problem.noise, baseline, tuple(t.fit for t in trials), tuple(trials),
                  tuple(steps), tuple(tuple(r) for r in rounds), where, selection.criterion,
                  time.perf_counter() - start, tuple(selection.skipped), ambiguous)  # fmt: skip


@dataclass(frozen=True)
class Skipped:
    """A candidate not fitted at a step, and why (the data show nothing it could explain)."""

    candidate: Candidate
    reason: str
    step: int


class _Selection:
    """The rounds of the forward selection on one dataset: which candidates
    are fitted, their fits and how the criterion judges them."""

    def __init__(self, fitter: Fitter, scope: Scope, say: Callable[[str], None]):
        self.fitter, self.scope, self.say = fitter, scope, say
        self.criterion = Criterion()
        channels = fitter.dataset.channels
        self.frequency_hz = np.concatenate([c.frequency_hz for c in channels]) if channels else np.zeros(0)
        self.skipped: list[Skipped] = []
        self.rounds = 0

    def patterns(self, fit: Fit):
        """The misfit patterns of a fit along frequency (of magnitude and phase, of magnitude alone)."""
        if not self.fitter.dataset.channels:
            return None, None
        r, f = fit.residuals, self.frequency_hz
        both = misfit_pattern(f, r.magnitude_z**2 + r.phase_z**2, self.scope.modes_hz)
        return both, misfit_pattern(f, r.magnitude_z**2, self.scope.modes_hz)

    def round(self, current: Fit, sets: list[list[Candidate]], known=None, warm=None) -> list[Trial]:
        """Fit each set (the current fit's candidates plus one) that the
        current misfit could support, and judge it against ``current``.

        On top of earlier effects each candidate is first fitted with their
        parameters held (cheap); a Gauss-Newton step freeing them says how
        much more a joint fit could remove. Since freeing parameters only
        lowers χ², the held fit's evidence is a lower bound: the candidates
        whose bound plus that gain is positive are refitted jointly, and
        their joint fits are judged."""
        patterns = self.patterns(current)
        viable = []
        for members in sets:
            reason = members[-1].effect.unsupported(self.scope, patterns)
            if reason is None:
                viable.append(members)
            else:
                self.skipped.append(Skipped(members[-1], reason, self.rounds))
        self.rounds += 1
        scope = self.scope
        if patterns[0] is not None:  # start a mode where the current misfit is
            scope = replace(scope, hints=replace(scope.hints, mode_frequency_hz=patterns[0].frequency_hz))
        held = current.n_parameters
        plans = [(m, functools.partial(self._starts, m, scope, known or {}, warm or {}), held) for m in viable]
        fits = [f for f in _fit_round(self.fitter, plans, self.say) if f.informed]  # the candidates tried
        trials = self._judge(current, fits, patterns, len(fits))
        if held:
            promising = [k for k, t in enumerate(trials) if t.evidence + t.fit.freed_gain > 0]
            plans = [
                (list(trials[k].fit.candidates), functools.partial(list, [self._values(trials[k].fit)]), 0)
                for k in promising
            ]
            joint = self._judge(current, _fit_round(self.fitter, plans, self.say), patterns, len(fits))
            for k, trial in zip(promising, joint, strict=True):
                trials[k] = trial
        return trials

    def _starts(self, members: list[Candidate], scope: Scope, known, warm) -> list[tuple[float, ...]]:
        factory = self.fitter.factory
        model = factory.model(factory.source(members)) if factory.key(members) else factory.base
        return starting_points(members, model, scope, known, warm)

    @staticmethod
    def _values(fit: Fit) -> tuple[float, ...]:
        return tuple(e.value for effect in fit.effects for e in effect.estimates)

    def _judge(self, current: Fit, fits: list[Fit], patterns, tried: int) -> list[Trial]:
        trials = []
        for fit in fits:
            effect = fit.effects[-1]
            change = Change.between(self.frequency_hz, current, fit, patterns)
            refused = effect.candidate.effect.implausible(effect.values, self.scope, change)
            if refused is None:
                refused = _contradicts(current, fit)
            if refused is None and fit.n_parameters >= fit.n_residuals:
                refused = f"{fit.n_parameters} parameters fitted to {fit.n_residuals} residuals: the data cannot decide"
            evidence = self.criterion.evidence(current, fit, tried)
            if refused is None and evidence >= AMBIGUOUS_EVIDENCE and effect.estimates and not effect.determined:
                # an effect the evidence would name, whose values the data do not determine (found by review:
                # static pitch read in radians named three effects, each "not determined by the data")
                refused = "the data do not determine it: each fitted value is within one standard deviation of its "
                refused += "value without the effect"
            trials.append(Trial(fit, evidence, refused))
        return trials

    def further(self, current: Fit, baseline: Fit, singles: list[Trial], catalog: list[Candidate]) -> list[Candidate]:
        """Candidates to try on top of ``current``: those the data support
        alone (their BIC below the paper's model's), strongest first, and
        those not fitted alone for want of a misfit they could explain."""
        used = {c.key for c in current.candidates}
        penalty = self.criterion.penalty
        supported = [
            t.added.candidate
            for t in sorted(singles, key=lambda t: -t.evidence)
            if baseline.chi_square - t.fit.chi_square > penalty(t.fit.n_parameters, t.fit.n_residuals, 1)
        ]
        unfitted = [s.candidate for s in self.skipped if s.step == 0]
        return [c for c in dict.fromkeys(supported + unfitted) if c.key not in used]


def _contradicts(current: Fit, fit: Fit) -> str | None:
    """Why a fit cannot be what the data show because it explains some data
    kinds by contradicting others (None: it does not): a kind whose gap grows
    by more than the noise estimate resolves, or gaps that grow together (their
    root mean square over the kinds; of one kind, the total gap). The
    fit minimizes χ² over every residual, where the kind with the most points
    (frequency responses) outweighs the others; the gap weighs each kind once."""
    before, after = current.gaps.by_kind(), fit.gaps.by_kind()
    worse = [k for k in after if after[k] - before.get(k, 0.0) > RESOLVED_GAP]
    if worse:
        said = ", ".join(f"{k} {before.get(k, 0.0):.2f} -> {after[k]:.2f}" for k in worse)
        return f"it contradicts the {', '.join(worse)} data (gap {said} noise units)"
    # (the gaps together, not the total: of several kinds that is the largest kind's, and a fit that
    # mends another kind while the largest moves by rounding contradicts nothing)
    together, now = current.gaps.root_mean_square, fit.gaps.root_mean_square
    if now > together:
        return _gap_rise(together, now, "the total gap" if len(after) == 1 else "the kinds' root-mean-square gap")
    return None


#: A rise of the total gap below this (noise units, half the last of the three decimals the
#: summary shows) is no change: a fit that stays at its neutral start moves the gap by rounding.
NO_CHANGE = 5e-4


def _gap_rise(before: float, after: float, gap: str = "the total gap") -> str:
    """Why a fit whose total gap is above ``before`` is refused, in numbers that show it: 'no
    improvement' for a rise within ``NO_CHANGE`` (a fit at its neutral start read 'from
    2.2440427791955053 to 2.2440427791955861', found by review), else both to two decimals or
    as many more (up to four) as tell them apart."""
    if after - before < NO_CHANGE:
        return f"no improvement: it leaves {gap} at {before:.3f} noise units"
    for decimals in range(2, 5):
        texts = f"{before:.{decimals}f}", f"{after:.{decimals}f}"
        if texts[0] != texts[1]:
            break
    return f"it raises {gap} from {texts[0]} to {texts[1]} noise units"


def _fit_round(fitter: Fitter, plans, say) -> list[Fit]:
    """Fit each plan (candidates, a function giving the starts, number of
    leading parameters held) as independent tasks: those whose model is
    ready first, the others as their derivations finish. The starts are
    asked for only then, since a start may need the derived model (its
    values of the augmentation's parameters): asked for while planning, the
    fits on the base model waited for every derivation."""
    factory = fitter.factory
    for names in {factory.key(members) for members, _, _ in plans}:
        factory.prefetch(names)
    planned = getattr(say, "planned", None)
    if planned is not None:
        planned(len(plans))
    fits: dict[int, Fit] = {}
    waiting = list(range(len(plans)))
    while waiting:
        ready = [i for i in waiting if factory.ready(factory.key(plans[i][0]))] or waiting[:1]
        waiting = [i for i in waiting if i not in ready]
        tasks = []
        for i in ready:
            members, starts, held = plans[i]
            say("fitting " + " + ".join(c.key for c in members))
            tasks.append(fitter.task(members, starts(), held))
        fits.update(zip(ready, fitter.fit_many(tasks), strict=True))
    return [fits[i] for i in range(len(plans))]


def write_outputs(result: Result, out: Path, factory: ModelFactory, predictor: Predictor) -> list[Path]:
    """Into folder ``out``: the augmented model folder (``model/``, re-derived,
    with its fitted parameters), plots, ``summary.md`` and ``result.json``."""
    from bact_symbolic.discrepancy import report
    from bact_symbolic.model_folder import MANIFEST_NAME, PARAMETER_FILE, WRITTEN_PARAMETERS_KEY, content_digest
    from bact_symbolic.parameters import dump_parameters

    out.mkdir(parents=True, exist_ok=True)
    final = result.final
    named = factory.needs(final.candidates)  # exactly the effects named
    factory.prefetch_folder(named)  # (derived in a worker while this process draws the figures)
    figures = report.write(result, out, predictor, factory.executor)
    derived = factory.folder(named)
    source = f"fitted by bact discrepancy to {result.dataset.name}"
    fitted_model = factory.model(factory.source(final.candidates))
    fitted = set()
    for effect in final.effects:
        fitted |= set(effect.candidate.effect.targets(fitted_model, effect.candidate.labels).values())
        fitted |= set(effect.candidate.effect.fixed)
    parameters = final.model.parameters
    parameters = replace(parameters, sources={**parameters.sources, **dict.fromkeys(fitted, source)})
    files = dict(derived.files)
    # (found by review: a refit of a fitted model's folder said "Tables 1-5")
    start = "Tables 1-5" if is_paper_model(result.baseline.model) else "the starting model's"
    if final.effects:
        title = f"Parameter values of the model {result.dataset.name} calls for ({start}, {source})"
    else:  # (no effect named: nothing was fitted, found by review)
        title = f"Parameter values of the model ({start}: bact discrepancy named no effect in {result.dataset.name})"
    manifest = json.loads(derived.files[MANIFEST_NAME])["parameters"]
    declared = [p["name"] for p in manifest]
    # an augmentation's parameters reach the fitted model as overrides, without units: the manifest has them
    parameters = replace(
        parameters, units={**parameters.units, **{p["name"]: p["unit"] for p in manifest if p.get("unit")}}
    )
    names = [name for name in declared if name in parameters]
    files[PARAMETER_FILE] = dump_parameters(parameters, title, names)
    whole = json.loads(derived.files[MANIFEST_NAME])  # (its parameters.toml as written: this one)
    whole[WRITTEN_PARAMETERS_KEY] = content_digest(files[PARAMETER_FILE].encode("utf-8"))
    files[MANIFEST_NAME] = json.dumps(whole, indent=2, ensure_ascii=False) + "\n"
    folder = out / "model"
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
        written.append(folder / name)
    written += figures
    (out / "result.json").write_text(json.dumps(jsonable(result.to_json()), indent=2) + "\n", encoding="utf-8")
    written.append(out / "result.json")
    return written


def _finite_or_none(values: dict[str, float]) -> dict[str, float | None]:
    """Uncertainties for JSON: None where a parameter is not determined by the data (σ infinite) or not fitted."""
    return {name: value if math.isfinite(value) else None for name, value in values.items()}
