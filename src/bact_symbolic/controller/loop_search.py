"""The closed-loop flutter kernel: the open loop's kernel (``flutter_one``,
deferring to the batched ``flutter_search.solve`` where it does: the
Hurwitz scan of the grid, the hump rule, the polynomial zero verified by
eigenvalues, the following of the roots from q̄ = 0) on the state matrix
M(q̄) of the loop's part.

The kernel tests Re λ < 0. A ``LoopEvaluator`` hands it a matrix with the
same stability as the loop:

- continuous: M(q̄) − σI, σ the growth rate that still counts as stable (a
  controller's exact integrator is marginal, not flutter);
- digital: the Cayley transform (2/dt)(Φ/ρ − I)(Φ/ρ + I)⁻¹ of the transition
  matrix Φ(q̄), ρ = e^{σ dt}; its eigenvalues (2/dt)(z/ρ − 1)/(z/ρ + 1) are in
  the open left half-plane exactly when |z| < ρ, and real exactly when z is.
  The factor 2/dt (Tustin's) makes them s − σ to first order in dt: the
  kernel's own growth threshold (``flutter_search.MARGINAL_GROWTH``, 1/s) is
  then one in 1/s, not one of (s − σ)dt/2 (2e-3 1/s at dt = 1e-6, which hid
  an unstable hump).

For a continuous loop without feed-through, M(q̄) = X₀ + q̄X₁ + W T(q̄) P
with T(q̄) = (M₀ + q̄M₁)⁻¹(R₀ + q̄R₁) (``LoopGrowth.affine_loop``). Then
det(M₀ + q̄M₁)·det(sI − M(q̄)) is the determinant of the pencil

    [[sI − X₀ − q̄X₁,  −W           ],
     [−(R₀ + q̄R₁)P,   M₀ + q̄M₁     ]],

whose rows are affine in q̄: its coefficients in s are polynomials in q̄ of
degree at most the number of rows that depend on q̄ (2 for the BACT loop:
the mass rows of plunge and pitch). The scan interpolates them from that
many evaluations plus one (and checks one more) and takes the Hurwitz
margins at every grid sample from them: four evaluations of the loop for
the whole grid. The same holds with a controller feed-through (the
algebraic loop), with the factor det(M₀ + q̄M₁)·det(I − D_c D(q̄))
(``LoopGrowth.feedthrough_loop``). Digital loops are evaluated at each
sample the scan needs.

``search`` returns None for what the kernel does not settle (a jump of the
growth, a matrix it cannot form); the caller then searches every sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from bact_symbolic.analysis import flutter_one
from bact_symbolic.analysis import flutter_search as fs
from bact_symbolic.analysis.modes import InVacuoModes
from bact_symbolic.controller.loop import IllPosedLoop


@dataclass(frozen=True)
class Crossing:
    """The first instability: q̄ (psf; NaN: none in range), the crossing
    eigenvalue μ of the loop (s-plane, or z-plane when digital) at q̄, and
    its column among the q̄ = 0 eigenvalues."""

    q_psf: float
    mu: complex
    column: int


class Unsettled(Exception):
    """The evaluator cannot form the loop's test matrix (the caller searches every sample)."""


#: The humps a loop's kernel search refines before it leaves the point to the sampled search.
MAX_HUMPS = 2


class LoopEvaluator:
    """``evaluate(rows, q)`` for ``flutter_one.solve`` and ``flutter_search.solve``: the loop's test
    matrix (see the module docstring) at q̄ (psf, (1, m)), (1, m, N, N).

    ``matrix(q)`` gives M at q̄ (k,) as (k, N, N) (Φ when ``dt`` > 0);
    ``marginal`` (1/s) is the growth that still counts as stable; ``degree``
    and ``mass_determinant(q)`` (a continuous loop, ``AffineLoop``) give the
    interpolated scan; ``size`` is N."""

    def __init__(
        self,
        matrix: Callable[[np.ndarray], np.ndarray],
        dt: float,
        marginal: float,
        degree: int | None = None,
        mass_determinant: Callable[[np.ndarray], np.ndarray] | None = None,
        size: int | None = None,
    ) -> None:
        self.matrix = matrix
        self.dt = float(dt)
        #: More humps than this go to the sampled search (``flutter_search.TooManyHumps``): the Hurwitz
        #: margins of a high-order loop can be noisy, and each hump's refinement costs about 20
        #: evaluations (a random 8-state MIMO controller: 29 humps, 1 s, where the sampled search takes 10 ms).
        self.max_humps = MAX_HUMPS
        self.marginal = float(marginal)
        #: The matrices are shifted by ``marginal`` already: the kernel counts Re λ ≤ 0 as stable.
        self.stable_growth = 0.0
        self.order = degree if self.dt == 0 else None
        self._mass_determinant = mass_determinant
        self.radius = math.exp(self.marginal * self.dt)
        #: The loop's order N (from one evaluation if not given).
        self.size = int(size) if size is not None else int(np.shape(matrix(np.zeros(1)))[-1])
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # the latest call's q̄ (k,) and M (k, N, N)

    def __call__(self, rows: np.ndarray, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        M = self.matrix(q.reshape(-1))
        self._last = (q.reshape(-1), M)
        return self.test_matrix(M).reshape(*q.shape, *M.shape[-2:])

    def matrix_at(self, q: float) -> np.ndarray:
        """M at q̄ (psf), (N, N): from the latest call where it evaluated that q̄ (the search's
        last evaluation is at its crossing), else evaluated."""
        if self._last is not None:
            found = np.flatnonzero(self._last[0] == q)
            if found.size:
                return self._last[1][found[0]]
        return self.matrix(np.array([q]))[0]

    def test_matrix(self, M: np.ndarray) -> np.ndarray:
        """The test matrix of loop matrices M (..., N, N)."""
        identity = np.eye(M.shape[-1])
        if self.dt == 0:
            return M - self.marginal * identity
        scaled = M / self.radius
        try:  # (both are functions of Φ: they commute)
            return (2.0 / self.dt) * np.linalg.solve(scaled + identity, scaled - identity)
        except np.linalg.LinAlgError:  # a pole at z = -ρ
            raise Unsettled from None

    def to_loop(self, c: np.ndarray) -> np.ndarray:
        """Eigenvalues of the test matrix back to the loop's (s, or z when digital)."""
        c = np.asarray(c, dtype=complex)
        if self.dt == 0:
            return c + self.marginal
        half = 0.5 * self.dt * c
        with np.errstate(all="ignore"):
            return self.radius * (1 + half) / (1 - half)

    def mass_determinant(self, rows: np.ndarray, q: np.ndarray) -> np.ndarray:
        return self._mass_determinant(np.asarray(q, dtype=float))


def start_modes(evaluator: LoopEvaluator, start: np.ndarray, names: Sequence[str]) -> InVacuoModes | None:
    """The roots at q̄ = 0 in the test plane, in the order of ``start`` (the
    loop's eigenvalues there, N), named ``names`` (roots named alike may be
    exchanged by the following); None if they do not match one to one."""
    labels = tuple(dict.fromkeys(names))
    try:
        values = np.linalg.eigvals(evaluator.test_matrix(np.asarray(evaluator.matrix(np.zeros(1)), dtype=float)))[0]
    except Unsettled:
        return None
    order = np.argmin(np.abs(evaluator.to_loop(values)[None, :] - np.asarray(start)[:, None]), axis=1)
    if np.unique(order).size != order.size:
        return None
    base = np.array([[labels.index(name) for name in names]])
    return InVacuoModes(values[None, order], base, np.zeros_like(base), np.zeros(base.shape, dtype=bool), labels)


def search(
    evaluator: LoopEvaluator, modes: InVacuoModes, q_max_psf: float, points: int, rtol: float
) -> Crossing | None:
    """The first crossing on the grid linspace(0, q_max, points) of a loop
    stable at q̄ = 0, whose roots there are ``modes`` (``start_modes``); a
    Crossing with q̄ = NaN if there is none in range; None where the search
    on every sample must decide."""
    grid = flutter_one._grid(float(q_max_psf), int(points))
    try:
        with np.errstate(all="ignore"):
            solution = flutter_one.solve(
                evaluator, grid, rtol, modes, lambda: fs.solve(evaluator, 1, grid, rtol, modes)
            )
    except (Unsettled, fs.TooManyHumps, np.linalg.LinAlgError, IllPosedLoop):
        return None
    kind = int(solution.kind[0])
    if kind == fs.NONE:
        return Crossing(math.nan, complex(math.nan, math.nan), -1)
    if kind not in (fs.FLUTTER, fs.DIVERGENCE):
        return None  # a jump (a pole through z = -ρ) or unstable at q̄ = 0: not this kernel's case
    if not solution.eigenvalue[0].real > 0:
        # the root named is not unstable just past the crossing: near a q̄ where the loop is not well
        # posed a root passes through infinity, which the kernel does not follow (found by review)
        return None
    mu = complex(evaluator.to_loop(solution.eigenvalue)[0])
    return Crossing(float(solution.q_psf[0]), mu, int(solution.column[0]))
