"""Fitting effects to a dataset.

A fit is one task: a ``FitTask`` (the dataset and its noise, the model to
fit on as generated source and parameter values, the candidates and their
starting points) handed to ``fit_task``, a module-level function of
picklable arguments, so that the fits of a round are a map over independent
tasks, in this process or in any executor's workers. A worker keeps what it
prepared for a dataset (its predictor and flat data) and for a model source
(the imported module) between tasks.

Each candidate's numeric model is generated once (``ModelFactory``, the
derivations running in worker processes); the optimizer only changes its
parameter values. Fits minimize the sum of squared normalized residuals
(maximum likelihood for Gaussian noise of the estimated σ) with bounded
least squares from the candidates' starting points.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import BrokenExecutor, Executor, Future
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

import numpy as np

from bact_symbolic.discrepancy.dataset import Dataset
from bact_symbolic.discrepancy.effects import Augmentation, Candidate, Parameter, Scope
from bact_symbolic.discrepancy.gap import RESOLVED_GAP, Comparison, Gaps, Noise, Residuals
from bact_symbolic.discrepancy.predict import Prediction, Predictor
from bact_symbolic.model import Model
from bact_symbolic.parameters import Parameters

#: Residual change (noise units) below which a parameter is taken not to move the prediction.
UNINFORMED = 1e-6
#: Two starts whose χ² agree to this relative tolerance found the same minimum.
SAME_MINIMUM = 1e-6
#: A fitted value this close to a bound (a fraction of the range's width) is on it.
AT_BOUND = 1e-4


# ---------------------------------------------------------------- results


@dataclass(frozen=True)
class Estimate:
    """A fitted parameter: value and one-sigma uncertainty, in ``unit``."""

    name: str
    unit: str
    value: float
    sigma: float


@dataclass(frozen=True)
class EffectFit:
    """One candidate of a fit with its estimates."""

    candidate: Candidate
    estimates: tuple[Estimate, ...]
    #: The fitted parameters' values without the effect (``Effect.neutral``), in ``estimates``' order.
    neutral: tuple[float, ...] = ()

    @property
    def determined(self) -> bool:
        """Whether the data determine the effect: some fitted value lies more than one
        standard deviation from its value without the effect (an effect fitted at
        0.138 ± 10.5 from a neutral 0 is not, found by review)."""
        if len(self.neutral) != len(self.estimates):
            return True
        return any(abs(e.value - n) > e.sigma for e, n in zip(self.estimates, self.neutral, strict=True))

    @property
    def values(self) -> dict[str, float]:
        return {e.name: e.value for e in self.estimates}

    @property
    def sigmas(self) -> dict[str, float]:
        return {e.name: e.sigma for e in self.estimates}

    def describe(self, model: Model) -> str:
        text = self.candidate.effect.text(model, self.candidate.labels, self.values, self.sigmas)
        return text + self._bounds(model, str) + self._undetermined()

    def describe_tex(self, model: Model) -> str:
        text = self.candidate.effect.tex(model, self.candidate.labels, self.values, self.sigmas)
        pinned = self._bounds(model, lambda name: r"\texttt{" + name.replace("_", r"\_") + "}")
        return text + pinned + self._undetermined()

    def _undetermined(self) -> str:
        if self.determined:
            return ""
        return (
            " (The data do not determine it: each fitted value is within one standard deviation of its value "
            "without the effect.)"
        )

    def at_bounds(self, model: Model) -> list[str]:
        """The fitted parameters that ended on a bound of their range (within 1e-4 of its width):
        the data asked for more than the effect gives there (a unit mistake, another effect)."""
        ranges = {p.name: (p.lower, p.upper) for p in self.candidate.effect.parameters(model)}
        out = []
        for e in self.estimates:
            if e.name in ranges:
                low, high = ranges[e.name]
                if min(abs(e.value - low), abs(high - e.value)) <= AT_BOUND * (high - low):
                    out.append(e.name)
        return out

    def _bounds(self, model: Model, name) -> str:
        pinned = self.at_bounds(model)
        if not pinned:
            return ""
        listed = ", ".join(name(p) for p in pinned)
        return f" ({listed} at the bound of the fitted range: the data ask for more than this effect gives.)"


@dataclass(frozen=True)
class Fit:
    """A model fitted to the data: its effects (none for the paper's model),
    the fitted model, its residuals, χ² over ``n_residuals`` and the
    correlation matrix of the fitted parameters (in the effects' order)."""

    effects: tuple[EffectFit, ...]
    model: Model
    residuals: Residuals
    chi_square: float
    n_residuals: int
    correlation: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    seconds: float = 0.0
    informed: bool = True
    #: For a conditional fit (the earlier effects' parameters held): the χ² a
    #: Gauss-Newton step freeing them would remove further (0 for a joint fit).
    freed_gain: float = 0.0
    conditional: bool = False

    @property
    def candidates(self) -> tuple[Candidate, ...]:
        return tuple(e.candidate for e in self.effects)

    @property
    def n_parameters(self) -> int:
        return sum(len(e.estimates) for e in self.effects)

    @property
    def bic(self) -> float:
        """χ² + k ln N: −2 ln L under the noise model, up to a constant, plus the BIC penalty."""
        return self.chi_square + self.n_parameters * math.log(max(self.n_residuals, 1))

    @property
    def gaps(self) -> Gaps:
        return self.residuals.gaps()

    @property
    def key(self) -> str:
        return " + ".join(c.key for c in self.candidates) or "none"

    def estimate_labels(self) -> list[str]:
        """``key.parameter`` for each fitted parameter, in the correlation matrix's order."""
        return [f"{e.candidate.key}.{p.name}" for e in self.effects for p in e.estimates]


@dataclass(frozen=True)
class DerivedModel:
    """A model folder's files (name → text; the linear module alone where
    derived for the fits) derived for a set of augmentations, and the neutral
    values of the parameters the augmentations add."""

    files: dict[str, str]
    neutral: dict[str, float]


# ---------------------------------------------------------------- tasks


@dataclass(frozen=True)
class Problem:
    """A dataset and its noise; ``token`` names it in a worker's cache."""

    dataset: Dataset
    noise: Noise
    token: str


@dataclass(frozen=True)
class ModelSource:
    """A generated linear module's source and the parameter values to evaluate it with."""

    name: str
    source: str
    parameters: Parameters
    digest: str

    @classmethod
    def of(cls, name: str, source: str, parameters: Parameters) -> ModelSource:
        return cls(name, source, parameters, hashlib.sha256(source.encode()).hexdigest()[:16])


@dataclass(frozen=True)
class FitTask:
    """Fit ``candidates`` together on ``model`` (which carries their
    augmentations at neutral values), from each of ``starts`` (one value per
    fitted parameter, in the candidates' order). The first ``held``
    parameters stay at their starting values (a conditional fit: the
    outcome then also estimates what freeing them would gain)."""

    problem: Problem
    model: ModelSource
    candidates: tuple[Candidate, ...]
    starts: tuple[tuple[float, ...], ...]
    max_evaluations: int = 100
    held: int = 0


@dataclass(frozen=True)
class FitOutcome:
    """What a task found: the best parameter vector with uncertainties and
    correlations, its χ² and residuals; ``informed`` says per parameter
    whether it moves the prediction at all."""

    x: np.ndarray
    sigma: np.ndarray
    correlation: np.ndarray
    chi_square: float
    n_residuals: int
    residuals: Residuals
    informed: tuple[bool, ...]
    seconds: float
    freed_gain: float = 0.0


_PREPARED: dict[str, tuple[Predictor, Comparison]] = {}
_MODULES: dict[str, ModuleType] = {}


def _prepared(problem: Problem) -> tuple[Predictor, Comparison]:
    if problem.token not in _PREPARED:
        _PREPARED.clear()  # one dataset at a time per process
        _PREPARED[problem.token] = (Predictor(problem.dataset), Comparison(problem.dataset, problem.noise))
    return _PREPARED[problem.token]


def register_module(source: ModelSource, module: ModuleType) -> None:
    """Make an imported module known to this process's tasks (no second import)."""
    _MODULES[source.digest] = module


def _module(source: ModelSource) -> ModuleType:
    if source.digest not in _MODULES:
        from bact_symbolic.model_folder import module_from_source

        _MODULES[source.digest] = module_from_source(source.source, f"bact_fit_{source.digest}")
    return _MODULES[source.digest]


def _parameters(candidates: Sequence[Candidate], model: Model) -> list[Parameter]:
    out = []
    for c in candidates:
        by_name = {p.name: p for p in c.effect.parameters(model)}
        out.extend(by_name[name] for name in c.parameter_names)
    return out


def overrides(candidates: Sequence[Candidate], model: Model, x: Sequence[float]) -> dict[str, float]:
    """Model parameter → value for the candidates' fitted values ``x`` (factors apply to ``model``'s values)."""
    out, k = {}, 0
    for c in candidates:
        n = len(c.parameter_names)
        values = dict(zip(c.parameter_names, (float(v) for v in x[k : k + n]), strict=True))
        out.update(c.effect.settings(model, c.labels, values))
        k += n
    return out


def fit_task(task: FitTask) -> FitOutcome:
    """Run one fit task (a picklable function of a picklable task: see the module docstring)."""
    started = time.perf_counter()
    predictor, comparison = _prepared(task.problem)
    model = Model(task.model.parameters, _module(task.model))
    parameters = _parameters(task.candidates, model)
    lower = np.array([p.lower for p in parameters])
    upper = np.array([p.upper for p in parameters])
    margin = 1e-9 * (upper - lower)
    starts = [np.clip(np.array(x, dtype=float), lower + margin, upper - margin) for x in task.starts]
    free = np.arange(task.held, len(parameters))

    def residuals(x: np.ndarray) -> Residuals:
        return comparison.residuals(predictor.predict(model.with_parameters(**overrides(task.candidates, model, x))))

    def vector(x: np.ndarray) -> np.ndarray:
        return residuals(x).vector()

    def free_vector(y: np.ndarray, fixed: np.ndarray) -> np.ndarray:
        x = fixed.copy()
        x[free] = y
        return vector(x)

    informed = _informed(vector, starts[0], lower, upper, free)
    if not any(informed[task.held :]):
        r = residuals(starts[0])
        nan = np.full(len(parameters), math.nan)
        chi_square = float(np.sum(r.vector() ** 2))
        return FitOutcome(starts[0], nan, np.full((nan.size, nan.size), math.nan), chi_square, r.vector().size, r,
                          informed, time.perf_counter() - started)  # fmt: skip
    best, best_x = _best_of_starts(free_vector, starts, free, lower, upper, task, comparison)
    r = residuals(best_x)
    chi_square = float(np.sum(best.fun**2))
    sigma = np.full(len(parameters), math.nan)
    correlation = np.full((len(parameters),) * 2, math.nan)
    sigma[free], correlation[np.ix_(free, free)] = covariance(best.jac, chi_square, best.fun.size)
    gain = 0.0
    if task.held:
        held = np.arange(task.held)
        jacobian = np.column_stack([_column(vector, best_x, best.fun, j, lower, upper) for j in held] + [best.jac])
        gain = gauss_newton_gain(jacobian, best.fun)
    return FitOutcome(best_x, sigma, correlation, chi_square, best.fun.size, r, informed,
                      time.perf_counter() - started, gain)  # fmt: skip


def _best_of_starts(free_vector, starts, free, lower, upper, task, comparison):
    """least_squares over the free parameters from each start; stops when a
    start agrees with the data within noise or a second one finds the same minimum."""
    from scipy.optimize import least_squares

    best, best_x, message = None, None, ""
    for x0 in starts:
        try:
            result = least_squares(
                lambda y, x0=x0: free_vector(y, x0), x0[free], bounds=(lower[free], upper[free]), x_scale="jac",
                diff_step=1e-6, max_nfev=task.max_evaluations, method="trf", ftol=1e-7, xtol=1e-7, gtol=1e-7,
            )  # fmt: skip
        except (ValueError, np.linalg.LinAlgError) as error:
            message = f"start {x0}: {error}"
            continue
        if best is not None and abs(result.cost - best.cost) <= SAME_MINIMUM * best.cost:
            break  # a second start found the same minimum: the others would too
        if best is None or result.cost < best.cost:
            best, best_x = result, x0.copy()
            best_x[free] = result.x
        if comparison.gaps(best.fun).total < RESOLVED_GAP:
            break  # agrees within noise: no other start can do better in a way that matters
    if best is None:
        raise RuntimeError(f"no start converged for {', '.join(c.key for c in task.candidates)}: {message}")
    return best, best_x


def _column(vector, x: np.ndarray, r0: np.ndarray, j: int, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The Jacobian column of parameter ``j`` at ``x`` by a forward difference (least_squares' relative step)."""
    step = 1e-6 * max(abs(x[j]), 1.0)
    shifted = x.copy()
    shifted[j] = x[j] + step if x[j] + step <= upper[j] else x[j] - step
    return (vector(shifted) - r0) / (shifted[j] - x[j])


def gauss_newton_gain(jacobian: np.ndarray, r: np.ndarray) -> float:
    """The χ² decrease a Gauss-Newton step on all columns of ``jacobian``
    would give from residuals ``r``: the squared norm of r's projection on
    the columns (exact for a model linear in its parameters)."""
    coefficients, *_ = np.linalg.lstsq(jacobian, r, rcond=None)
    return float(max(np.sum(r**2) - np.sum((r - jacobian @ coefficients) ** 2), 0.0))


def _informed(vector, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray, which) -> tuple[bool, ...]:
    """Per parameter: whether a step of 1e-4 of its range moves any residual (checked for ``which``; True else)."""
    r0 = vector(x0)
    out = []
    for k in range(x0.size):
        if k not in which:
            out.append(True)
            continue
        step = 1e-4 * (upper[k] - lower[k])
        x = x0.copy()
        x[k] = x[k] + step if x[k] + step <= upper[k] else x[k] - step
        out.append(bool(np.max(np.abs(vector(x) - r0)) > UNINFORMED))
    return tuple(out)


def covariance(jacobian: np.ndarray, chi_square: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """One-sigma parameter uncertainties and their correlation matrix from the
    Jacobian of the normalized residuals, inflated by the reduced χ² when the
    fit is worse than noise. A parameter that moves along a direction the
    residuals do not see (a zero singular value of the Jacobian: fewer
    residuals than parameters, or no effect on them) is not determined by
    the data: its σ is infinite (a pseudo-inverse gave it 0, "± 0")."""
    k = jacobian.shape[1]
    scale = max(1.0, chi_square / max(n - k, 1))
    _, singular, vt = np.linalg.svd(jacobian, full_matrices=False)
    tol = max(jacobian.shape) * np.finfo(float).eps * (singular.max() if singular.size else 0.0)
    rank = int(np.count_nonzero(singular > tol))
    basis = vt[:rank]
    matrix = (basis.T / singular[:rank] ** 2) @ basis * scale
    unseen = np.eye(k) - basis.T @ basis  # the projector on the directions the residuals do not see
    undetermined = np.linalg.norm(unseen, axis=0) > 1e-8
    sigma = np.sqrt(np.clip(np.diag(matrix), 0.0, None))
    sigma[undetermined] = math.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        correlation = matrix / np.outer(sigma, sigma)
    return sigma, np.clip(np.nan_to_num(correlation, nan=0.0), -1.0, 1.0)


# ---------------------------------------------------------------- models


class ModelFactory:
    """Numeric models of the base model's family, one per set of augmentations,
    each derived and generated once. ``derive`` (a picklable function of the
    base system file's text, the augmentations and whether to render the
    whole model folder, returning a ``DerivedModel``) runs in ``executor``'s
    worker processes when one is given, so derivations overlap the fits.
    The fits' models are their linear modules alone; ``folder`` gives a
    whole model folder.

    The fits share models: ``plan`` takes the catalog's augmentations; every
    fit needing an exactly neutral one (``Augmentation.exact_neutral``) runs
    on one model derived with all of them (plus any other it needs), a fit
    needing only others (the delay alone) on a model of those. So the single
    fits need at most two derivations, and the forward selection at most one
    more (the delay with the shared ones)."""

    def __init__(
        self,
        base: Model,
        derive: Callable[[str, tuple[Augmentation, ...], bool], DerivedModel],
        executor: Executor | None = None,
    ):
        self.base = base
        self.derive = derive
        self.executor = executor
        self.system_text = base.system_file.read_text(encoding="utf-8")
        self.pending: dict[frozenset[Augmentation], Future | DerivedModel] = {}
        self.results: dict[frozenset[Augmentation], DerivedModel] = {}
        self.folders: dict[frozenset[Augmentation], Future | DerivedModel] = {}
        self.sources: dict[frozenset[Augmentation], ModelSource] = {}
        self.shared: frozenset[Augmentation] = frozenset()

    @staticmethod
    def needs(candidates: Iterable[Candidate]) -> frozenset[Augmentation]:
        """The augmentations a set of candidates needs."""
        return frozenset(c.augmentation for c in candidates if c.augmentation is not None)

    def plan(self, catalog: Iterable[Candidate]) -> list[frozenset[Augmentation]]:
        """Share models among the catalog's fits (see the class docstring);
        returns the models the fits will use, to prefetch."""
        catalog = list(catalog)
        self.shared = frozenset(a for a in self.needs(catalog) if a.exact_neutral)
        return sorted({self.key([c]) for c in catalog if c.augmentation is not None}, key=len)

    def key(self, candidates: Iterable[Candidate]) -> frozenset[Augmentation]:
        """The augmentations of the model a set of candidates is fitted on."""
        needed = self.needs(candidates)
        if any(a.exact_neutral for a in needed):
            return needed | self.shared
        return needed

    def _ordered(self, names: frozenset[Augmentation]) -> tuple[Augmentation, ...]:
        return tuple(sorted(names, key=lambda a: (a.id, a.options)))

    def prefetch(self, names: frozenset[Augmentation]) -> None:
        """Start deriving a model without waiting for it (without a worker: derive it now)."""
        if not names or names in self.results or names in self.pending:
            return
        started = self._submit(names, False)
        if started is not None:
            self.pending[names] = started
        elif self.executor is None:
            self.pending[names] = self.derive(self.system_text, self._ordered(names), False)

    def ready(self, names: frozenset[Augmentation]) -> bool:
        """Whether ``source(names)`` would return without waiting."""
        pending = self.pending.get(names)
        return not names or names in self.results or not isinstance(pending, Future) or pending.done()

    def derived(self, names: frozenset[Augmentation]) -> DerivedModel:
        """The derived model folder of the base system with these augmentations (none: the base's own)."""
        if names not in self.results:
            self.prefetch(names)
            self.results[names] = self._collected(self.pending.get(names), names, False)
        return self.results[names]

    def prefetch_folder(self, names: frozenset[Augmentation]) -> None:
        """Start deriving the whole model folder (``folder``) in a worker, where there is one."""
        if names not in self.folders:
            started = self._submit(names, True)
            if started is not None:
                self.folders[names] = started

    def folder(self, names: frozenset[Augmentation]) -> DerivedModel:
        """The whole model folder of the base system with these augmentations
        (none: the base's own), derived in a worker where there is one (its
        caches warm)."""
        self.prefetch_folder(names)
        self.folders[names] = self._collected(self.folders.get(names), names, True)
        return self.folders[names]

    def _submit(self, names: frozenset[Augmentation], folder: bool) -> Future | None:
        """The derivation started in a worker; None without one, or where the pool is
        broken (a worker died earlier: ``_collected`` derives it here)."""
        if self.executor is None:
            return None
        with contextlib.suppress(BrokenExecutor):
            return self.executor.submit(self.derive, self.system_text, self._ordered(names), folder)
        return None

    def _collected(self, pending: Future | DerivedModel | None, names, folder: bool) -> DerivedModel:
        """What the derivation ``pending`` gave: waited for if a worker's, derived here
        if not started (None) or if its worker died."""
        if isinstance(pending, Future):
            try:
                return pending.result()
            except BrokenExecutor:
                pending = None
        return self.derive(self.system_text, self._ordered(names), folder) if pending is None else pending

    def source(self, candidates: Sequence[Candidate]) -> ModelSource:
        """The model to fit ``candidates`` on: the base's module, or the one
        derived with their augmentations, at neutral values (and the values
        the candidates hold fixed)."""
        from bact_symbolic.model_folder import LINEAR_MODULE, module_from_source

        names = self.key(candidates)
        if names not in self.sources:
            if not names:
                source = Path(self.base.module.__file__).read_text(encoding="utf-8")
                module, parameters = self.base.module, self.base.parameters
            else:
                derived = self.derived(names)
                source = derived.files[LINEAR_MODULE]
                module = module_from_source(source, "bact_linear_" + "_".join(a.id for a in self._ordered(names)))
                # neutral values only for what the base lacks: a base derived with the augmentation keeps its own
                # (found by review: a model folder's calibrated gain_tei = 1.2 was reset to 1 in the shared fits)
                neutral = {k: v for k, v in derived.neutral.items() if k not in self.base.parameter_names}
                parameters = self.base.parameters.replace(source="neutral value of the augmentation", **neutral)
            self.sources[names] = ModelSource.of("+".join(a.id for a in self._ordered(names)) or "base",
                                                 source, parameters)  # fmt: skip
            register_module(self.sources[names], module)
        source = self.sources[names]
        fixed = {k: v for c in candidates for k, v in c.effect.fixed.items() if k in source.parameters}
        if fixed:
            source = ModelSource(source.name, source.source, source.parameters.replace(**fixed), source.digest)
        return source

    def model(self, source: ModelSource) -> Model:
        return Model(source.parameters, _module(source), self.base.folder if source.name == "base" else None)


# ---------------------------------------------------------------- the fitter


Mapper = Callable[[Callable[[FitTask], FitOutcome], Iterable[FitTask]], Iterator[FitOutcome]]


class Fitter:
    """Fits candidates to one dataset: builds the tasks, maps ``fit_task``
    over them with ``mapper`` (default: in this process, in order) and turns
    the outcomes into ``Fit`` results."""

    def __init__(self, dataset: Dataset, noise: Noise, factory: ModelFactory, mapper: Mapper = map):
        self.problem = Problem(dataset, noise, f"{dataset.path}:{id(dataset)}:{time.time_ns()}")
        self.factory = factory
        self.mapper = mapper
        self.predictor, self.comparison = _prepared(self.problem)

    @property
    def dataset(self) -> Dataset:
        return self.problem.dataset

    def baseline(self, prediction: Prediction | None = None) -> Fit:
        """The paper's model as a fit with no parameters (``prediction`` of it, if already made)."""
        model = self.factory.base
        r = self.comparison.residuals(prediction or self.predictor.predict(model))
        return Fit((), model, r, r.chi_square(), r.vector().size)

    def task(self, candidates: Sequence[Candidate], starts: Sequence[tuple[float, ...]], held: int = 0) -> FitTask:
        return FitTask(self.problem, self.factory.source(candidates), tuple(candidates), tuple(starts), held=held)

    def fit_many(self, tasks: Sequence[FitTask]) -> list[Fit]:
        """Run the tasks (independent of each other) and assemble their fits."""
        return [self.assemble(t, o) for t, o in zip(tasks, self.mapper(fit_task, tasks), strict=True)]

    def assemble(self, task: FitTask, outcome: FitOutcome) -> Fit:
        model = self.factory.model(task.model)
        parameters = _parameters(task.candidates, model)
        effects, k = [], 0
        for c in task.candidates:
            n = len(c.parameter_names)
            estimates = tuple(
                Estimate(p.name, p.unit, float(outcome.x[k + i]), float(outcome.sigma[k + i]))
                for i, p in enumerate(parameters[k : k + n])
            )
            effects.append(EffectFit(c, estimates, tuple(float(v) for v in c.effect.neutral(model, c.labels))))
            k += n
        fitted = model.with_parameters(**overrides(task.candidates, model, outcome.x))
        return Fit(tuple(effects), fitted, outcome.residuals, outcome.chi_square, outcome.n_residuals,
                   outcome.correlation, outcome.seconds, any(outcome.informed[task.held :]), outcome.freed_gain,
                   task.held > 0)  # fmt: skip


def starting_points(
    candidates: Sequence[Candidate],
    model: Model,
    scope: Scope,
    current: Mapping[str, tuple[float, ...]] | None = None,
    warm: Mapping[str, tuple[float, ...]] | None = None,
) -> list[tuple[float, ...]]:
    """Starts for fitting ``candidates`` together: those of the current fit
    (``current``: key → values) start from their values only; a candidate
    fitted alone before (``warm``) from those values, then from its first own
    start (its others were tried alone); the others from their own starts
    (every combination)."""
    current, warm = current or {}, warm or {}
    combined: list[tuple[float, ...]] = [()]
    for c in candidates:
        if c.key in current:
            options = [tuple(current[c.key])]
        else:
            own = [tuple(x) for x in c.effect.starts(model, c.labels, scope)]
            options = [tuple(warm[c.key]), own[0]] if c.key in warm else own
        combined = [a + b for a in combined for b in options]
    return combined
