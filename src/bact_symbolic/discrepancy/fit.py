"""Fitting candidate effects to a dataset and choosing among them.

Each candidate's numeric model is generated once (``ModelFactory``); the
optimizer only changes its parameter vector. Fits minimize the sum of
squared normalized residuals (maximum likelihood for Gaussian noise of the
estimated σ) with bounded least squares from a few starts. Candidates are
ranked by the Bayesian information criterion BIC = χ² + k ln N; an effect is
named only if it beats the model without it by a clear margin in BIC *and*
removes a real part of the gap (see ``SELECTION``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import BrokenExecutor, Executor, Future
from dataclasses import dataclass
from types import ModuleType

import numpy as np
from scipy.optimize import least_squares

from bact_symbolic.discrepancy.catalog import Candidate, FitParameter
from bact_symbolic.discrepancy.dataset import Dataset
from bact_symbolic.discrepancy.gap import Noise, Residuals, residuals
from bact_symbolic.discrepancy.predict import Prediction, Predictor
from bact_symbolic.model import Model

#: Selection rules: the BIC improvement an effect needs (10: "very strong"
#: evidence), the least total gap worth explaining (below it the data agree
#: with the model within noise), and the least fraction of the squared gap
#: (the excess χ² per point) the first effect must remove, and a further
#: effect must remove of what the earlier ones left (a further effect must
#: explain most of the rest, not mop up model-form error).
SELECTION = {"min_bic_improvement": 10.0, "min_gap": 0.3, "min_first_reduction": 0.25, "min_further_reduction": 0.5}
MAX_EFFECTS = 3


@dataclass
class Fit:
    """A fitted model: one or more candidates with their parameter values."""

    candidates: tuple[Candidate, ...]
    values: tuple[dict[str, float], ...]
    uncertainties: tuple[dict[str, float], ...]
    model: Model
    residuals: Residuals
    chi_square: float
    n_parameters: int
    n_residuals: int
    seconds: float = 0.0

    @property
    def bic(self) -> float:
        return self.chi_square + self.n_parameters * math.log(max(self.n_residuals, 1))

    @property
    def gaps(self) -> dict[str, float]:
        return self.residuals.gaps()

    @property
    def key(self) -> str:
        return " + ".join(c.key for c in self.candidates) or "none"


@dataclass(frozen=True)
class DerivedModel:
    """A model folder's files (name → text) derived for a set of augmentations,
    and the neutral values of the parameters the augmentations add."""

    files: dict[str, str]
    neutral: dict[str, float]


class ModelFactory:
    """Numeric models of the base model's family, one per set of augmentations,
    each derived and generated once. ``derive`` (a picklable function of the
    base system file's text and the augmentation names returning a
    ``DerivedModel``) runs in ``executor``'s worker processes when one is
    given, so derivations overlap the fits."""

    def __init__(
        self,
        base: Model,
        derive: Callable[[str, frozenset[str]], DerivedModel],
        executor: Executor | None = None,
    ):
        self.base = base
        self.derive = derive
        self.executor = executor
        self.system_text = base.system_file.read_text(encoding="utf-8")
        self.pending: dict[frozenset[str], Future | DerivedModel] = {}
        self.results: dict[frozenset[str], DerivedModel] = {}
        self.modules: dict[frozenset[str], ModuleType] = {frozenset(): base.module}

    def prefetch(self, names: frozenset[str]) -> None:
        """Start deriving a model without waiting for it."""
        if not names or names in self.results or names in self.pending:
            return
        if self.executor is None:
            self.pending[names] = self.derive(self.system_text, names)
        else:
            self.pending[names] = self.executor.submit(self.derive, self.system_text, names)

    def ready(self, names: frozenset[str]) -> bool:
        """Whether ``module(names)`` would return without waiting."""
        pending = self.pending.get(names)
        return not names or names in self.results or not isinstance(pending, Future) or pending.done()

    def derived(self, names: frozenset[str]) -> DerivedModel:
        """The derived model folder of the base system with these augmentations (none: the base's own)."""
        if names not in self.results:
            self.prefetch(names)
            pending = self.pending.get(names)
            if pending is None:  # the base model itself
                pending = self.derive(self.system_text, names)
            try:
                self.results[names] = pending.result() if isinstance(pending, Future) else pending
            except BrokenExecutor:  # a worker died: derive here instead
                self.results[names] = self.derive(self.system_text, names)
        return self.results[names]

    def module(self, names: frozenset[str]) -> ModuleType:
        if names not in self.modules:
            from bact_symbolic.derivation.generate import LINEAR_MODULE, module_from_source

            source = self.derived(names).files[LINEAR_MODULE]
            self.modules[names] = module_from_source(source, "bact_linear_" + "_".join(sorted(names)))
        return self.modules[names]

    def model(self, candidates: Sequence[Candidate]) -> Model:
        names = frozenset(c.augmentation for c in candidates if c.augmentation)
        if not names:
            return self.base
        module = self.module(names)
        extra = dict(self.derived(names).neutral)
        for candidate in candidates:
            extra.update({k: v for k, v in candidate.fixed.items() if k in extra})
        return Model(self.base.parameters.replace(source="neutral value of the augmentation", **extra), module)


class Fitter:
    """Fits candidates to one dataset."""

    def __init__(self, dataset: Dataset, noise: Noise, factory: ModelFactory):
        self.dataset = dataset
        self.noise = noise
        self.factory = factory
        self.predictor = Predictor(dataset)

    def evaluate(self, model: Model) -> Residuals:
        return residuals(self.dataset, self.noise, self.predictor.predict(model))

    def baseline(self, prediction: Prediction | None = None) -> Fit:
        """The paper's model as a fit with no parameters (``prediction`` of it, if already made)."""
        model = self.factory.base
        r = residuals(self.dataset, self.noise, prediction or self.predictor.predict(model))
        return Fit((), (), (), model, r, r.chi_square(), 0, r.vector().size)

    def fit(self, candidates: Sequence[Candidate], previous: Fit | None = None, max_evaluations: int = 100) -> Fit:
        """Fit the parameters of ``candidates`` together; ``previous`` gives
        starting values for candidates fitted before."""
        start_time = time.perf_counter()
        model = self.factory.model(candidates)
        parameters = [p for c in candidates for p in c.parameters]
        lower = np.array([p.lower for p in parameters])
        upper = np.array([p.upper for p in parameters])
        starts = self._starts(candidates, previous)

        def vector(x: np.ndarray) -> np.ndarray:
            return self.evaluate(model.with_parameters(**_values(parameters, x))).vector()

        best, best_residuals, message = None, None, ""
        for start in starts:
            x0 = np.clip(np.array(start, dtype=float), lower + 1e-9 * (upper - lower), upper - 1e-9 * (upper - lower))
            try:
                result = least_squares(
                    vector,
                    x0,
                    bounds=(lower, upper),
                    x_scale="jac",
                    diff_step=1e-6,
                    max_nfev=max_evaluations,
                    method="trf",
                    ftol=1e-7,
                    xtol=1e-7,
                    gtol=1e-7,
                )
            except (ValueError, np.linalg.LinAlgError) as error:
                message = f"start {start}: {error}"
                continue
            if best is None or result.cost < best.cost:
                best = result
                best_residuals = self.evaluate(model.with_parameters(**_values(parameters, best.x)))
            if best_residuals.gaps()["total"] < SELECTION["min_gap"]:
                break  # agrees within noise: no other start can do better in a way that matters
        if best is None:
            raise RuntimeError(f"no start converged for {', '.join(c.key for c in candidates)}: {message}")
        fitted = model.with_parameters(**_values(parameters, best.x))
        r = best_residuals
        chi_square = r.chi_square()
        n = r.vector().size
        sigmas = _uncertainties(best.jac, chi_square, n)
        values, uncertainties, k = [], [], 0
        for candidate in candidates:
            v, u = {}, {}
            for p in candidate.parameters:
                v[p.name] = float(best.x[k])
                u[p.name] = float(sigmas[k])
                k += 1
            values.append(v)
            uncertainties.append(u)
        return Fit(
            tuple(candidates),
            tuple(values),
            tuple(uncertainties),
            fitted,
            r,
            chi_square,
            len(parameters),
            n,
            time.perf_counter() - start_time,
        )

    def _starts(self, candidates: Sequence[Candidate], previous: Fit | None) -> list[tuple[float, ...]]:
        known: dict[str, Mapping[str, float]] = {}
        if previous is not None:
            for c, v in zip(previous.candidates, previous.values, strict=True):
                known[c.key] = v
        combined: list[tuple[float, ...]] = [()]
        for candidate in candidates:
            if candidate.key in known:
                options = [tuple(known[candidate.key][p.name] for p in candidate.parameters)]
            else:
                options = candidate.starts()
            combined = [a + b for a in combined for b in options]
        return combined


def _values(parameters: Sequence[FitParameter], x: np.ndarray) -> dict[str, float]:
    """Model parameter name → value for an optimizer vector."""
    return {p.model_name: float(v) for p, v in zip(parameters, x, strict=True)}


def _uncertainties(jacobian: np.ndarray, chi_square: float, n: int) -> np.ndarray:
    """One-sigma parameter uncertainties from the Jacobian of the normalized
    residuals, inflated by the reduced χ² when the fit is worse than noise."""
    k = jacobian.shape[1]
    scale = max(1.0, chi_square / max(n - k, 1))
    covariance = np.linalg.pinv(jacobian.T @ jacobian) * scale
    return np.sqrt(np.clip(np.diag(covariance), 0.0, None))


def accepts(current: Fit, candidate: Fit) -> bool:
    """Whether ``candidate`` (current + one effect) is a real improvement."""
    before, after = current.gaps["total"], candidate.gaps["total"]
    if before < SELECTION["min_gap"]:
        return False
    if current.bic - candidate.bic < SELECTION["min_bic_improvement"]:
        return False
    needed = SELECTION["min_first_reduction"] if not current.candidates else SELECTION["min_further_reduction"]
    return before**2 - after**2 >= needed * before**2
