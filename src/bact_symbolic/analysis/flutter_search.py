"""The batched flutter kernel: the first instability of the aeroelastic
block A(q̄) for k rows (a parameter vector and a speed each) at once.

Per row, on the grid q̄ = linspace(0, q_max, points):

1. **Scan** (by chunks of the grid, from q̄ = 0 up, until each row meets
   an unstable sample): the Routh–Hurwitz test and the two functions whose
   zeros bound the stable region, Δₙ₋₁ and aₙ (``stability``); no
   eigenvalues. For the generated block, det M(q̄)·det(sI − A(q̄)) is a
   polynomial in q̄ of degree at most n: its coefficients are interpolated
   from n + 1 evaluations, checked at one more, and give the margins at
   every sample; other blocks are evaluated at each sample.
2. **Humps**: a local minimum of Δₙ₋₁ or aₙ among the samples before the
   first unstable one may dip below zero between samples and come back (a
   mode that goes unstable and stable again). It is passed over when the
   parabola through the three samples stays positive by more than the
   cubic term (a bound on the interpolation error); otherwise it is
   refined by batched minimization, and it counts as a crossing only if the
   function goes negative there (touching zero is not crossing).
3. **Root**: a polynomial through the six samples around the bracket gives
   the zero q̂, and one batched evaluation at q̂(1 − rtol/2), q̂, q̂(1 + rtol/2)
   verifies it with eigenvalues: the largest real part must be at most
   ``stable_growth`` at the first point and above it at the last (an
   undamped root, on the axis in rounding, does not pass). Rows that fail,
   and hump crossings, are refined by batched subdivision of the bracket on
   the largest real part.
4. **Kind**: a mass singularity (a root through infinity, where the
   apparent mass cancels the structural mass) shows as a jump of the largest
   real part across the final bracket rather than a linear change; otherwise
   a complex critical root is flutter and a real one divergence.
5. **Mode**: the eigenvalues at q̂/3, 2q̂/3 and q̂ are matched to the in-vacuo
   modes by continuity (``modes.follow``); where the critical root comes
   close to a differently named one, the steps at which it does are halved
   (only for those rows, only those steps).

There is no Python loop over rows except in the rare refinements. The
eigenvalues of stacks of 4×4 blocks (steps 3 and 5, and the in-vacuo
modes) come from ``eigenvalues``: the quartic in closed form where its
error bound holds the roots to 1e-12 of the largest, LAPACK elsewhere.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from bact_symbolic.analysis.eigenvalues import eigenvalues
from bact_symbolic.analysis.modes import InVacuoModes, Origin, follow, in_vacuo_modes
from bact_symbolic.analysis.stability import characteristic_coefficients, stability_margins
from bact_symbolic.errors import InputError

if TYPE_CHECKING:
    from bact_symbolic.model import Model

FLUTTER, DIVERGENCE, SINGULARITY, NONE, UNSTABLE = range(5)
#: Kind names, indexed by the codes above.
KIND_NAMES = ("flutter", "divergence", "mass-singularity", "none", "unstable")
#: Samples the polynomial through the bracket uses.
WINDOW = 6
#: A jump of the growth across the final bracket larger than this fraction of the change is a singularity.
JUMP_RATIO = 0.25
#: ... and larger than this fraction of the largest |eigenvalue|. A singularity's jump is of the
#: order of the eigenvalues themselves (they pass through infinity); a departure this small is
#: not one: the eigenvalues' rounding (about 1e-13 of it, where a tight rtol makes the change
#: itself that small), or the kink where the crossing root overtakes a marginal one (an
#: undamped mode the wing does not couple to, whose roots stay on the axis).
JUMP_NOISE = 1e-4


def jump(bend: ArrayLike, change: ArrayLike, scale: ArrayLike) -> np.ndarray | np.bool_:
    """Whether the growth's departure ``bend`` from linear across a bracket over which it
    changes by ``change`` is a jump (a singularity), eigenvalues of magnitude up to ``scale``."""
    with np.errstate(all="ignore"):
        noise = JUMP_NOISE * np.where(np.isfinite(scale), scale, 0.0)
        return ~(bend <= JUMP_RATIO * change + noise)


#: Finest tracking path (steps from q̄ = 0 to the crossing) before the assignment is taken as it is.
MAX_TRACKING_STEPS = 384
#: Growth rates (1/s) up to this count as stable: an undamped structure
#: (ζ = 0: in-vacuo roots on the imaginary axis, their real parts rounding,
#: ±1e-15) is marginal at q̄ = 0, not unstable; so is a controller's exact
#: integrator. It moves a crossing by 1e-9 over the growth's slope (about 1e-8 psf).
MARGINAL_GROWTH = 1e-9


def stable_growth(evaluate: Evaluate) -> float:
    """The largest real part (1/s) of ``evaluate``'s matrices that still counts as
    stable: ``MARGINAL_GROWTH``, or the evaluator's own ``stable_growth`` (0 for the
    closed loop's, whose matrices are shifted by the margin already)."""
    return getattr(evaluate, "stable_growth", MARGINAL_GROWTH)


class TooManyHumps(Exception):
    """The scan found more humps to refine than the evaluator's ``max_humps``
    (noisy Hurwitz margins of a high-order block): its caller has a cheaper search."""


Evaluate = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class RowsSolution:
    """First instability per row (arrays of length k): q̄ (psf; NaN for
    "none"; 0 for "unstable"), kind codes (``KIND_NAMES``), the critical
    eigenvalue (rad/s; inf for a singularity, NaN for none) and its in-vacuo
    column (−1 without a mode)."""

    q_psf: np.ndarray
    kind: np.ndarray
    eigenvalue: np.ndarray
    column: np.ndarray
    modes: InVacuoModes


class BlockEvaluator:
    """A(rows, q): the aeroelastic block for the given rows at q̄ (r, m) psf, (r, m, n, n).

    For several rows the block's coefficients (affine in q̄) are computed
    once for all of them, and each evaluation only combines them at its q̄.
    Where the block is the generated affine form (mass, rows and explicit
    rows each affine in q̄), ``order`` bounds the degree in q̄ that ``_scan``
    interpolates (``_degree_bound``) and ``mass_determinant`` gives
    det M(q̄) (r, m); otherwise both are None."""

    def __init__(self, model, params: np.ndarray, velocity_fps: np.ndarray):
        self.model, self.params, self.velocity_fps = model, params, velocity_fps
        self.one = self.block = None
        self.module = getattr(model, "module", None)
        if hasattr(self.module, "aeroelastic_from_coefficients") and hasattr(model, "aeroelastic_block"):
            if params.shape[0] == 1:
                self.one = model.aeroelastic_block(
                    float(velocity_fps[0]), params[0]
                )  # cached for the model's own vector
            else:
                block = model.aeroelastic_block(velocity_fps, params)
                if all(c.ndim == 3 and c.shape[0] == params.shape[0] for c in block):
                    self.block = block  # else not one coefficient set per row: evaluate through the model
        self._known = self.one if self.one is not None else self.block
        self.size = len(model.aeroelastic_states)

    @functools.cached_property
    def order(self) -> int | None:
        return None if self._known is None else _degree_bound(self._known)

    def __call__(self, rows: np.ndarray, q: np.ndarray) -> np.ndarray:
        try:
            if self.one is not None:
                return self.module.aeroelastic_from_coefficients(self.one, q)
            if self.block is None:
                return self.model.aeroelastic_matrix(q, self.velocity_fps[rows, None], self.params[rows, None, :])
            return self.module.aeroelastic_from_coefficients(tuple(c[rows, None] for c in self.block), q)
        except np.linalg.LinAlgError:  # a sample exactly on a mass singularity
            return _one_by_one(self.model, q, self.velocity_fps[rows, None], self.params[rows, None, :])

    def mass_determinant(self, rows: np.ndarray, q: np.ndarray) -> np.ndarray:
        """det(M₀ + q̄ M₁) (r, m) of the block's mass rows (``order`` not None only)."""
        return determinant(self._mass(rows, q))

    def mass_singular(self, rows: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Whether M₀ + q̄ M₁ is singular to working precision (r, m): ``singular_mass``."""
        return singular_mass(self._mass(rows, q))

    def _mass(self, rows: np.ndarray, q: np.ndarray) -> np.ndarray:
        mass0, mass1 = self.one[:2] if self.one is not None else (c[rows, None] for c in self.block[:2])
        return mass0 + np.asarray(q, dtype=float)[..., None, None] * mass1


#: A mass block whose determinant is at most this fraction of Hadamard's bound (the product of
#: its rows' norms) is singular to working precision.
SINGULAR_MASS = 1e-12


def singular_mass(M: np.ndarray) -> np.ndarray:
    """Whether each mass block of a stack (..., r, r) is singular to working precision:
    |det M| at most ``SINGULAR_MASS`` of Hadamard's bound."""
    return np.abs(determinant(M)) <= SINGULAR_MASS * np.prod(np.linalg.norm(M, axis=-1), axis=-1)


def determinant(M: np.ndarray) -> np.ndarray:
    """det M for a stack (..., r, r): for 2×2 one expression for the whole stack,
    where LAPACK takes one call per matrix."""
    if M.shape[-1] == 2:
        return M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 1, 0]
    return np.linalg.det(M)


def _degree_bound(block: tuple) -> int:
    """The degree in q̄ of det M(q̄)·det(sI − A(q̄)) for the block's coefficients
    (mass, rows, explicit rows, each affine in q̄): the number of rows of the
    pencil s·[M(q̄), 0; 0, I] − [R(q̄); E(q̄)] that depend on q̄, i.e. the mass
    rows and the explicit rows with a q̄ term (none in the paper's block: 2)."""
    mass0, _, _, _, _, explicit1 = block
    moving = np.any(explicit1.reshape(-1, *explicit1.shape[-2:]) != 0, axis=(0, 2))
    return int(mass0.shape[-1] + np.count_nonzero(moving))


def block_evaluator(model: Model, params: np.ndarray, velocity_fps: np.ndarray) -> BlockEvaluator:
    """The aeroelastic block of ``params`` (k, P) at ``velocity_fps`` (k,) as a function of (rows, q̄)."""
    return BlockEvaluator(model, params, velocity_fps)


def _one_by_one(model, q, speed, vector):
    out = None
    for index in np.ndindex(q.shape):
        r = index[0]
        try:
            A = model.aeroelastic_matrix(q[index], speed[r, 0], vector[r, 0])
        except np.linalg.LinAlgError:
            A = None
        if out is None and A is not None:
            out = np.full((*q.shape, *A.shape), np.inf)
        if A is not None:
            out[index] = A
    if out is None:
        raise np.linalg.LinAlgError("the aeroelastic block is singular at every point asked")
    return out


def solve_rows(
    model: Model,
    params: np.ndarray,
    velocity_fps: np.ndarray,
    q_max_psf: float,
    points: int,
    rtol: float,
    start: InVacuoModes | None = None,
) -> RowsSolution:
    """The first instability in [0, q_max] for each row of ``params`` (k, P)
    at ``velocity_fps`` (k,); ``start`` the rows' in-vacuo modes if known."""
    params = np.asarray(params, dtype=float)
    velocity = np.asarray(velocity_fps, dtype=float)
    evaluate = block_evaluator(model, params, velocity)
    grid = np.linspace(0.0, q_max_psf, points)
    if start is None:
        return solve(evaluate, params.shape[0], grid, rtol, lambda A0: in_vacuo_modes(model, A0, params, velocity))
    return solve(evaluate, params.shape[0], grid, rtol, start)


def solve(
    evaluate: Evaluate,
    k: int,
    grid: np.ndarray,
    rtol: float,
    start: InVacuoModes | Callable[[np.ndarray], InVacuoModes],
) -> RowsSolution:
    """Steps 1-5 for the k rows of any ``evaluate(rows, q)`` (matrices (r, m, n, n)
    at q̄ (r, m) psf; with ``order`` and ``mass_determinant`` for the
    interpolated scan), on ``grid`` (q̄ = 0 first); ``start`` names the roots
    at q̄ = 0, or makes their names from the matrices there (k, n, n)."""
    scan = _scan(evaluate, k, grid)
    # a mass block singular at q̄ = 0 (m I_θ = s_hθ², say) leaves the block non-finite there: its
    # row is a mass singularity at q̄ = 0, and its roots are neither named nor followed
    singular = ~np.all(np.isfinite(scan.first_matrices), axis=(-2, -1))
    if callable(start):
        named = scan.first_matrices
        if singular.any():
            named = named.copy()
            named[singular] = -np.eye(named.shape[-1])
        start = start(named)
    q = np.full(k, np.nan)
    kind = np.full(k, NONE)
    eigenvalue = np.full(k, complex(np.nan, np.nan))
    column = np.full(k, -1)
    unstable = (scan.first == 0) & ~singular
    marginal = unstable & marginal_start(start, k)
    unstable &= ~marginal
    if unstable.any():
        kind[unstable], q[unstable] = UNSTABLE, 0.0
    if singular.any():
        kind[singular], q[singular], eigenvalue[singular] = SINGULARITY, 0.0, complex(np.inf, 0.0)
    brackets = _brackets(evaluate, scan, grid, rtol)
    rows = np.flatnonzero(~unstable & ~singular & ~marginal & ~np.isnan(brackets.lo))
    if rows.size:
        final = _locate(evaluate, scan, grid, brackets, rows, rtol)
        q[rows], kind[rows] = final.q, final.kind
        regular = final.kind <= DIVERGENCE
        eigenvalue[rows[final.kind == SINGULARITY]] = complex(np.inf, 0.0)
        if regular.all():
            values, columns = _critical(evaluate, start, rows, final.path_q, final.path_values)
            eigenvalue[rows], column[rows] = values, columns
        elif regular.any():
            chosen = rows[regular]
            values, columns = _critical(evaluate, start, chosen, final.path_q[regular], final.path_values[regular])
            eigenvalue[chosen], column[chosen] = values, columns
    if marginal.any():
        _solve_marginal(evaluate, start, np.flatnonzero(marginal), grid, rtol, (q, kind, eigenvalue, column))
    return RowsSolution(q, kind, eigenvalue, column, start)


def marginal_start(start: InVacuoModes, k: int) -> np.ndarray:
    """Which of the k rows have no root at q̄ = 0 growing faster than
    ``MARGINAL_GROWTH`` (k,): an undamped structure, which the scan's strict
    test at q̄ = 0 calls unstable."""
    growth = start.eigenvalues.real.max(axis=-1)
    return np.broadcast_to(growth <= MARGINAL_GROWTH, (k,))


def _solve_marginal(evaluate: Evaluate, start: InVacuoModes, rows: np.ndarray, grid, rtol: float, out) -> None:
    """The rows marginal at q̄ = 0 (``marginal_start``), solved on eigenvalues
    into ``out`` (q, kind, eigenvalue, column): the first q̄ at which the
    largest real part exceeds ``stable_growth`` (``flutter.first_crossing``:
    scan, humps, Brent), its kind and mode as for the other rows."""
    from bact_symbolic.analysis.flutter import first_crossing

    q, kind, eigenvalue, column = out
    for i in rows:
        row = np.array([i])

        def growth(x, row=row):
            return _growth(evaluate, row, np.asarray(x, dtype=float)[None, :])[0]

        try:
            crossing = first_crossing(growth, grid, rtol)
        except InputError:  # (the q̄ = 0 matrix grows faster than the in-vacuo roots said: unstable)
            q[i], kind[i] = 0.0, UNSTABLE
            continue
        if crossing is None:
            continue  # stable up to the grid's end
        x = crossing * np.array([[1 / 3, 2 / 3, 1 - rtol / 2, 1.0, 1 + rtol / 2]])
        values = _eigenvalues(evaluate(row, x))
        growth_x = values.real.max(axis=-1)[:, 2:] - stable_growth(evaluate)
        q[i], kind[i] = crossing, _kind(growth_x, values[:, 4], evaluate, row, x[:, 2], x[:, 4])[0]
        if kind[i] == SINGULARITY:
            eigenvalue[i] = complex(np.inf, 0.0)
        else:
            values, columns = _critical(evaluate, start, row, x[:, _PATH], values[:, _PATH])
            eigenvalue[i], column[i] = values[0], columns[0]


# ---------------------------------------------------------------- 1. scan


@dataclass
class _Scan:
    first: np.ndarray  # (k,) first unstable sample, points if none
    margins: np.ndarray  # (k, points, 2) Δₙ₋₁ and aₙ (NaN where not evaluated)
    done: np.ndarray  # (k,) samples evaluated
    scale: np.ndarray  # (k,) the scale of A at q̄ = 0
    first_matrices: np.ndarray  # (k, n, n) A at q̄ = 0
    #: For the one-row second-order scan: the characteristic polynomial's coefficients (s⁴ … s⁰, each (q̄⁰, q̄¹, q̄²)).
    polynomial: np.ndarray | None = None


def _scan(evaluate: Evaluate, k: int, grid: np.ndarray) -> _Scan:
    """Margins on the grid from q̄ = 0 up to each row's first unstable sample
    and two more (for the polynomial around the bracket).

    Where the block is the generated affine form, its characteristic
    polynomial times det M(q̄) has coefficients that are polynomials in q̄ of
    degree at most the block's order n (every entry of the pencil
    s·M(q̄) − R(q̄) is affine in q̄; an evaluator may state a lower bound
    d as its ``order``: the number of the pencil's rows that depend on q̄).
    They are interpolated from d + 1
    evaluations (Chebyshev–Lobatto nodes on [0, q_max]), checked at one more,
    and the margins on the grid follow from them without further
    evaluations of the block. Rows that fail the check, and blocks of any
    other form, are sampled on the grid (``_scan_samples``)."""
    points = grid.size
    scan = _Scan(np.full(k, points), np.full((k, points, 2), np.nan), np.zeros(k, dtype=int), None, None)
    rows = np.arange(k)
    if getattr(evaluate, "order", None) and grid[0] == 0.0 and points > 1:
        coefficients, ok = _characteristic_polynomials(evaluate, k, float(grid[-1]), scan)
        _scan_polynomials(coefficients, rows[ok], points, scan)
        rows = rows[~ok]
    if rows.size:
        _scan_samples(evaluate, rows, grid, scan)
    return scan


#: The interpolated polynomials must reproduce the check node to this fraction of their size there.
CHECK_TOLERANCE = 1e-8


def _characteristic_polynomials(evaluate, k: int, q_max: float, scan: _Scan):
    """Chebyshev coefficients (k, d + 1, n + 1) in t = q̄/q_max (d = ``evaluate.order``) of δ(q̄)·(1, a₁ … aₙ)
    (the coefficients of A/scale, δ = det M(q̄)/det M(0)), and per row whether
    they reproduce the check node. Sets the scan's scale and A at q̄ = 0."""
    degree = evaluate.order
    nodes, to_coefficients, check_row = _interpolation(degree)
    rows = np.arange(k)
    q = np.broadcast_to(q_max * nodes, (k, nodes.size))
    A = evaluate(rows, q)
    scan.first_matrices = A[:, 0]
    with np.errstate(all="ignore"):
        scan.scale = np.maximum(np.abs(scan.first_matrices).max(axis=(-2, -1)), np.finfo(float).tiny)
        determinant = evaluate.mass_determinant(rows, q)
        a = characteristic_coefficients(A, scan.scale[:, None])
        values = (
            np.concatenate([np.ones((*a.shape[:-1], 1)), a], axis=-1) * (determinant / determinant[:, :1])[..., None]
        )
        coefficients = to_coefficients @ values[:, :-1]
        size = np.abs(values[:, :-1]).max(axis=1)
        error = np.abs(check_row @ coefficients - values[:, -1])
        ok = np.all(error <= CHECK_TOLERANCE * size, axis=1) & np.all(np.isfinite(values), axis=(1, 2))
    return coefficients, ok


def _scan_polynomials(coefficients: np.ndarray, rows: np.ndarray, points: int, scan: _Scan) -> None:
    """``_scan_chunks`` on the interpolated polynomials of ``rows``: 64 samples, then doubling."""
    if not rows.size:
        return
    basis = _grid_basis(coefficients.shape[1] - 1, points)

    def margins(active: np.ndarray, index: np.ndarray) -> np.ndarray:
        # δ·(1, a₁ … aₙ) at the samples, (n + 1, r, m): each coefficient one contiguous block
        if index.ndim == 1:  # the same samples for every row: one matrix product
            per_coefficient = np.ascontiguousarray(np.moveaxis(coefficients[active], 2, 0))  # (n + 1, r, d + 1)
            values = (per_coefficient.reshape(-1, basis.shape[1]) @ basis[index].T).reshape(-1, active.size, index.size)
        else:
            values = np.einsum("rmd,rdn->nrm", basis[index], coefficients[active])
        with np.errstate(all="ignore"):
            a = np.moveaxis(values[1:] / values[:1], 0, -1)  # (r, m, n)
            return _store(scan, active, index, stability_margins(a))

    _scan_chunks(rows, points, scan, margins, points if rows.size == 1 else 64, grow_from=0)


@functools.lru_cache(maxsize=32)
def _interpolation(degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes t on [0, 1]: degree + 1 Chebyshev–Lobatto nodes (t = 0 first)
    and a check node last; the matrix from values at the first degree + 1
    to Chebyshev coefficients in x = 2t − 1; the Chebyshev basis at the check node."""
    t = (1 - np.cos(np.pi * np.arange(degree + 1) / degree)) / 2
    check = 0.5 * t[1]
    to_coefficients = np.linalg.inv(np.polynomial.chebyshev.chebvander(2 * t - 1, degree))
    check_row = np.polynomial.chebyshev.chebvander(np.array([2 * check - 1]), degree)[0]
    return np.append(t, check), to_coefficients, check_row


@functools.lru_cache(maxsize=32)
def _grid_basis(degree: int, points: int) -> np.ndarray:
    """The Chebyshev basis (points, degree + 1) at the grid t = linspace(0, 1, points)."""
    return np.polynomial.chebyshev.chebvander(np.linspace(-1.0, 1.0, points), degree)


def _scan_samples(evaluate: Evaluate, rows: np.ndarray, grid: np.ndarray, scan: _Scan) -> None:
    """``_scan_chunks`` by evaluating the block on the grid. One row scans a
    quarter of the grid per evaluation, doubling (few calls); many rows scan
    8 samples at a time up to sample 64, then doubling (few samples past each
    row's crossing)."""

    def margins(active: np.ndarray, index: np.ndarray) -> np.ndarray:
        A = evaluate(active, np.broadcast_to(grid[index], (active.size, index.shape[-1])))
        if scan.scale is None:  # every row is sampled: the scale comes from the first chunk (q̄ = 0 first)
            scan.first_matrices = A[:, 0]
            scan.scale = np.maximum(np.abs(scan.first_matrices).max(axis=(-2, -1)), np.finfo(float).tiny)
        with np.errstate(all="ignore"):
            coefficients = characteristic_coefficients(A, scan.scale[active, None])
            return _store(scan, active, index, stability_margins(coefficients))

    single = rows.size == 1
    _scan_chunks(rows, grid.size, scan, margins, grid.size // 4 + 1 if single else 8, grow_from=0 if single else 64)


def _scan_chunks(rows, points: int, scan: _Scan, margins, size: int, grow_from: int) -> None:
    """The scan of ``rows`` from q̄ = 0 up, ``size`` samples per chunk (doubling
    once a chunk ends at ``grow_from`` or later), each row until its first
    unstable sample and two more (for the polynomial around the bracket).
    ``margins(rows, index)`` stores the margins at the samples ``index``, (m,)
    for every row or (r, m) one row each, and returns their stability (r, m).
    The result does not depend on the chunks."""
    active, begin = rows, 0
    while active.size and begin < points:
        end = min(points, begin + max(3, size))
        stable = margins(active, np.arange(begin, end))
        scan.done[active] = end
        found = ~stable.all(axis=1)
        scan.first[active[found]] = begin + np.argmin(stable[found], axis=1)
        active = active[~found]
        begin = end
        if end >= grow_from:
            size *= 2
    first, done = scan.first[rows], scan.done[rows]
    short = rows[(first < points) & (done < np.minimum(first + 3, points))]
    if short.size:  # the window around the bracket reaches past the last chunk: up to two samples more
        index = np.minimum(scan.done[short, None] + np.arange(2), points - 1)
        margins(short, index)
        scan.done[short] = index[:, -1] + 1


def _store(scan: _Scan, rows: np.ndarray, index: np.ndarray, result) -> np.ndarray:
    """``stability_margins``' (stable, Δₙ₋₁, aₙ) into ``scan.margins[rows, index]``; the stability."""
    stable, last, a_n = result
    if index.ndim == 1:  # the same samples for every row: a slice of them (``_scan_chunks``' ranges)
        assert index[-1] - index[0] + 1 == index.size, "a 1-D index is a contiguous range"
        block = scan.margins[:, index[0] : index[-1] + 1]
        block[rows, :, 0], block[rows, :, 1] = last, a_n
    else:
        scan.margins[rows[:, None], index] = np.stack([last, a_n], axis=-1)
    return stable


# ---------------------------------------------------------------- 2. brackets and humps


@dataclass
class _Brackets:
    lo: np.ndarray  # (k,) stable end (NaN: none in range)
    hi: np.ndarray  # (k,) unstable end
    fast: np.ndarray  # (k,) bool: the scan's own bracket, for the polynomial estimate


def _brackets(evaluate: Evaluate, scan: _Scan, grid: np.ndarray, rtol: float) -> _Brackets:
    """The first bracket of each row: a hump that crosses zero, else the
    scan's last stable and first unstable samples."""
    k, points = scan.first.size, grid.size
    lo, hi = np.full(k, np.nan), np.full(k, np.nan)
    fast = np.zeros(k, dtype=bool)
    inside = (scan.first > 0) & (scan.first < points)
    lo[inside], hi[inside] = grid[scan.first[inside] - 1], grid[scan.first[inside]]
    fast[inside] = True
    hump = np.full(k, points)  # sample of the first hump that crosses
    candidates = _hump_candidates(scan, points)
    check_humps(evaluate, candidates)
    for row, j, which in candidates:
        if j > hump[row]:
            continue  # an earlier hump already crossed
        crossing = _refine_hump(evaluate, row, which, grid[j - 1], grid[j + 1], scan.scale[row], rtol)
        if crossing is not None and (hump[row] == points or crossing[1] < hi[row]):
            lo[row], hi[row], fast[row], hump[row] = crossing[0], crossing[1], False, j
    return _Brackets(lo, hi, fast)


def check_humps(evaluate: Evaluate, candidates: list) -> None:
    """``TooManyHumps`` where the evaluator bounds the humps to refine (``max_humps``) and there are more."""
    limit = getattr(evaluate, "max_humps", None)
    if limit is not None and len(candidates) > limit:
        raise TooManyHumps(f"{len(candidates)} humps to refine")


def _hump_candidates(scan: _Scan, points: int):
    """(row, sample, function) of the local minima before each row's first
    unstable sample that could dip below zero, in order of q̄."""
    if points < 4:
        return []
    # a candidate's samples reach its row's first unstable one at most (``before`` below)
    width = min(points, int(scan.first.max()) + 1)
    f = scan.margins[:, :width]
    center, left, right, far = f[:, 1:-2], f[:, :-3], f[:, 2:-1], f[:, 3:]
    before = (np.arange(2, width - 1) < scan.first[:, None])[:, :, None]
    minimum = (center <= left) & (center <= right) & before
    if not minimum.any():
        return []
    with np.errstate(all="ignore"):
        curvature = left - 2 * center + right
        parabola = np.where(curvature > 0, center - (left - right) ** 2 / (8 * curvature), center)
        cubic = np.abs(far - 3 * right + 3 * center - left)
        clear = (parabola > cubic) & np.isfinite(cubic)
    rows, samples, which = np.nonzero(minimum & ~clear)
    order = np.lexsort((which, samples, rows))
    return [(int(rows[i]), int(samples[i]) + 1, int(which[i])) for i in order]


def _refine_hump(evaluate: Evaluate, row: int, which: int, lo: float, hi: float, scale: float, rtol: float):
    """Minimize margin ``which`` of one row on [lo, hi] by subdivision: the
    bracket (last point ≥ 0, first point < 0) if it goes negative, else None."""
    rows = np.array([row])
    while hi - lo > rtol * max(lo, np.finfo(float).tiny):
        x = np.linspace(lo, hi, 11)
        with np.errstate(all="ignore"):
            A = evaluate(rows, x[None, :])
            _, last, a_n = stability_margins(characteristic_coefficients(A, np.array([[scale]])))
        f = (last, a_n)[which][0]
        negative = np.nonzero(f < 0)[0]
        if negative.size:
            return float(x[negative[0] - 1]), float(x[negative[0]])
        m = int(np.clip(np.argmin(f), 1, x.size - 2))
        lo, hi = float(x[m - 1]), float(x[m + 1])
        curvature = f[m - 1] - 2 * f[m] + f[m + 1]
        parabola = f[m] - (f[m - 1] - f[m + 1]) ** 2 / (8 * curvature) if curvature > 0 else f[m]
        cubic = abs(f[min(m + 2, x.size - 1)] - 3 * f[m + 1] + 3 * f[m] - f[m - 1]) if m + 2 < x.size else np.inf
        if parabola > cubic:
            return None
    return None


# ---------------------------------------------------------------- 3-4. root and kind


@dataclass
class _Located:
    q: np.ndarray
    kind: np.ndarray
    path_q: np.ndarray  # (r, 3): q̂/3, 2q̂/3, q̂(1 + rtol/2) (``_PATH``)
    path_values: np.ndarray  # (r, 3, n) eigenvalues there


def _locate(evaluate, scan, grid, brackets, rows, rtol) -> _Located:
    r = rows.size
    fast = brackets.fast[rows]
    estimate = np.full(r, np.nan)
    if fast.all():
        estimate = _polynomial_zero(scan, grid, rows)
    elif fast.any():
        estimate[fast] = _polynomial_zero(scan, grid, rows[fast])
    q = np.full(r, np.nan)
    kind = np.full(r, NONE)
    path_q = np.full((r, 3), np.nan)
    path_values = None
    lo, hi = brackets.lo[rows], brackets.hi[rows]
    g_lo, g_hi = np.full(r, np.nan), np.full(r, np.nan)
    tried = np.flatnonzero(~np.isnan(estimate))
    if tried.size:
        x = estimate[tried, None] * np.array([1 / 3, 2 / 3, 1 - rtol / 2, 1.0, 1 + rtol / 2])
        values = _eigenvalues(evaluate(rows[tried], x))
        growth = values.real.max(axis=-1) - stable_growth(evaluate)
        ok = (growth[:, 2] <= 0) & (growth[:, 4] > 0)
        path_values = np.full((r, 3, values.shape[-1]), complex(np.nan, np.nan))
        good = tried[ok]
        if ok.all():
            x_ok, values_ok, growth_ok = x, values, growth
        else:
            x_ok, values_ok, growth_ok = x[ok], values[ok], growth[ok]
            # a failed check still narrows the bracket
            bad, x_bad, growth_bad = tried[~ok], x[~ok], growth[~ok]
            up = (growth_bad[:, 4] <= 0) & (x_bad[:, 4] < hi[bad])
            down = (growth_bad[:, 2] > 0) & (x_bad[:, 2] > lo[bad])
            lo[bad[up]], g_lo[bad[up]] = x_bad[up, 4], growth_bad[up, 4]
            hi[bad[down]], g_hi[bad[down]] = x_bad[down, 2], growth_bad[down, 2]
        q[good] = x_ok[:, 3]
        kind[good] = _kind(growth_ok[:, 2:], values_ok[:, 4], evaluate, rows[good], x_ok[:, 2], x_ok[:, 4])
        path_q[good] = x_ok[:, _PATH]
        path_values[good] = values_ok[:, _PATH]
    slow = np.flatnonzero(np.isnan(q))
    if slow.size:
        result = _subdivide(evaluate, rows[slow], lo[slow], hi[slow], g_lo[slow], g_hi[slow], rtol, grid)
        q[slow], kind[slow], path_q[slow] = result.q, result.kind, result.path_q
        if path_values is None:
            path_values = np.full((r, 3, result.path_values.shape[-1]), complex(np.nan, np.nan))
        path_values[slow] = result.path_values
    return _Located(q, kind, path_q, path_values)


#: Columns of the verification points that make the tracking path: q̂/3, 2q̂/3 and q̂(1 + rtol/2),
#: the first verified unstable point, where the critical root (the largest real part) is the one that
#: crossed, not a marginal root (a controller's exact integrator) that it has not yet passed at q̂.
_PATH = [0, 1, 4]


def _polynomial_zero(scan: _Scan, grid: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Zero in the scan's bracket of the polynomial through the samples
    around it, of the margin (Δₙ₋₁ or aₙ) that changes sign there; NaN
    where neither or both do (those rows take the slow path)."""
    first, points = scan.first[rows], grid.size
    r = np.arange(rows.size)
    crossing = scan.margins[rows, first] < 0  # (r, 2)
    width = min(WINDOW, points)
    begin = np.clip(first - width // 2, 0, points - width)
    index = begin[:, None] + np.arange(width)
    f = scan.margins[rows[:, None], index, crossing[:, 1, None].astype(int)]  # (r, width)
    # in u = (q̄ − q̄_(first−1))/h the bracket is [0, 1] and the samples sit at begin − first + 1 + 0, 1, …
    shift = begin - first + 1
    inverse, powers = _vandermonde_inverse(width)
    with np.errstate(all="ignore"):
        coefficients = (inverse[shift + width] @ f[:, :, None])[:, :, 0]  # (r, width), in powers of u
        f0, f1 = f[r, -shift], f[r, 1 - shift]
        x = f0 / (f0 - f1)
        slope = coefficients[:, 1:] * powers[1:]
        for _ in range(3):
            xp = x[:, None] ** powers
            x = x - (xp * coefficients).sum(axis=1) / (xp[:, :-1] * slope).sum(axis=1)
        good = (crossing[:, 0] != crossing[:, 1]) & (x >= 0) & (x <= 1)
    return np.where(good, grid[first - 1] + (grid[1] - grid[0]) * x, np.nan)


_VANDERMONDE: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _vandermonde_inverse(width: int) -> tuple[np.ndarray, np.ndarray]:
    """Inverses of the Vandermonde matrices of the nodes s, s + 1, … s + width − 1
    for every shift s in [−width, width) (indexed by s + width), and the powers."""
    if width not in _VANDERMONDE:
        powers = np.arange(width)
        nodes = np.arange(-width, width)[:, None] + powers  # (2 width, width)
        _VANDERMONDE[width] = (np.linalg.inv(nodes[:, :, None] ** powers.astype(float)), powers)
    return _VANDERMONDE[width]


def _eigenvalues(A: np.ndarray) -> np.ndarray:
    """Eigenvalues of a stack; a matrix with non-finite entries (on a mass
    singularity) gets +inf for all of them."""
    finite = np.all(np.isfinite(A), axis=(-2, -1))
    if np.all(finite):
        return eigenvalues(A)
    values = np.full(A.shape[:-1], complex(np.inf, 0.0))
    values[finite] = eigenvalues(A[finite])
    return values


def mass_flips(evaluate: Evaluate, rows: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether det M(q̄) of the block's mass rows changes sign between the bracket
    ends lo and hi (psf, (r,)), or is singular to working precision at one of them
    (``singular_mass``, where the evaluator gives ``mass_singular``): a root passes
    through infinity there, a mass singularity, whatever the rounded eigenvalues
    near it show (found by review: with a structural mass singular to 4e-9 the
    apparent mass cancels it at 1.8e-5 psf, where M is singular to working precision
    over a relative 1e-6 of q̄; the growth across the final bracket looked linear
    against roots of 4e9 1/s, and the point was "divergence"). False where the
    evaluator does not give det M (no ``order``)."""
    if getattr(evaluate, "order", None) is None:
        return np.zeros(np.shape(lo), dtype=bool)
    q = np.stack([lo, hi], axis=-1)
    with np.errstate(all="ignore"):
        ends = evaluate.mass_determinant(rows, q)
        flips = ends[:, 0] * ends[:, 1] <= 0
        singular = getattr(evaluate, "mass_singular", None)
        if singular is not None:
            flips |= singular(rows, q).any(axis=1)
    return flips


def _kind(growth: np.ndarray, values: np.ndarray, evaluate, rows: np.ndarray, lo, hi) -> np.ndarray:
    """From the growth at (q̂(1 − δ), q̂, q̂(1 + δ)) and the eigenvalues at q̂ of
    ``rows``: a jump (not a linear change), or a mass determinant that flips
    across the bracket [lo, hi] (``mass_flips``), is a singularity; else a real
    critical root is divergence, a complex one flutter."""
    flips = mass_flips(evaluate, rows, lo, hi)
    with np.errstate(all="ignore"):  # (infinite growth and eigenvalues on a mass singularity: a jump)
        bend = np.abs(growth[:, 1] - 0.5 * (growth[:, 0] + growth[:, 2]))
        scale = np.abs(values).max(axis=-1)
        linear = ~jump(bend, growth[:, 2] - growth[:, 0], scale)
        critical = values[np.arange(values.shape[0]), _critical_index(values, scale)]
        real = np.abs(critical.imag) <= 1e-9 * scale
    return np.where(linear & ~flips, np.where(real, DIVERGENCE, FLUTTER), SINGULARITY)


def _critical_index(values: np.ndarray, scale=None) -> np.ndarray:
    """The root with the largest real part; of a pair, the upper member."""
    if scale is None:
        scale = np.abs(values).max(axis=-1)
    return np.argmax(values.real + (1e-12 * scale)[..., None] * np.sign(values.imag), axis=-1)


@dataclass
class _Subdivided:
    q: np.ndarray
    kind: np.ndarray
    path_q: np.ndarray
    path_values: np.ndarray


def _growth(evaluate: Evaluate, rows: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The largest real part (1/s) less ``stable_growth``: > 0 is unstable."""
    return _eigenvalues(evaluate(rows, x)).real.max(axis=-1) - stable_growth(evaluate)


def _subdivide(evaluate, rows, lo, hi, g_lo, g_hi, rtol, grid) -> _Subdivided:
    """Bracket refinement on the largest real part: each round evaluates 15
    equally spaced interior points and a few near the secant zero, and keeps
    the first sign change."""
    lo, hi, g_lo, g_hi = lo.copy(), hi.copy(), g_lo.copy(), g_hi.copy()
    unknown = np.isnan(g_lo) | np.isnan(g_hi)
    if np.any(unknown):
        ends = _growth(evaluate, rows[unknown], np.stack([lo[unknown], hi[unknown]], axis=1))
        g_lo[unknown] = np.where(np.isnan(g_lo[unknown]), ends[:, 0], g_lo[unknown])
        g_hi[unknown] = np.where(np.isnan(g_hi[unknown]), ends[:, 1], g_hi[unknown])
    consistent = (g_lo <= 0) & (g_hi > 0)
    active = np.nonzero(consistent & (hi - lo > rtol * lo))[0]
    offsets = rtol / 2 * np.array([-1000.0, -100.0, -10.0, -1.0, 1.0, 10.0, 100.0, 1000.0])
    while active.size:
        a, b = lo[active], hi[active]
        with np.errstate(all="ignore"):
            secant = a + (b - a) * np.clip(g_lo[active] / (g_lo[active] - g_hi[active]), 0.0, 1.0)
        near = np.clip(secant[:, None] * (1 + offsets), a[:, None], b[:, None])
        x = np.sort(np.concatenate([a[:, None] + (b - a)[:, None] * np.arange(1, 16) / 16, near], axis=1), axis=1)
        g = _growth(evaluate, rows[active], x)
        x = np.concatenate([a[:, None], x, b[:, None]], axis=1)
        g = np.concatenate([g_lo[active, None], g, g_hi[active, None]], axis=1)
        j = np.argmax(g > 0, axis=1)  # the last column is positive
        r = np.arange(active.size)
        lo[active], g_lo[active] = x[r, j - 1], g[r, j - 1]
        hi[active], g_hi[active] = x[r, j], g[r, j]
        active = active[hi[active] - lo[active] > rtol * lo[active]]
    for i in np.nonzero(~consistent)[0]:
        # the Hurwitz test and the eigenvalues disagree at a bracket end (an
        # ill-conditioned block): this row is solved on eigenvalues alone
        lo[i], hi[i], g_lo[i], g_hi[i] = _eigenvalue_bracket(evaluate, rows[i], grid, rtol)
    mid = 0.5 * (lo + hi)
    # the path ends at the bracket's unstable end (see ``_PATH``); the growth at mid tests for a jump
    x = np.concatenate([mid[:, None] * np.array([1 / 3, 2 / 3, 1.0]), hi[:, None]], axis=1)
    values = _eigenvalues(evaluate(rows, np.where(np.isfinite(x), x, 0.0)))
    growth = np.stack([g_lo, values[:, 2].real.max(axis=-1) - stable_growth(evaluate), g_hi], axis=1)
    kind = np.where(np.isfinite(mid), _kind(growth, values[:, 3], evaluate, rows, lo, hi), NONE)
    return _Subdivided(mid, kind, x[:, [0, 1, 3]], values[:, [0, 1, 3]])


def _eigenvalue_bracket(evaluate: Evaluate, row: int, grid: np.ndarray, rtol: float):
    """(lo, hi, growth at lo, growth at hi) around the first crossing of the
    largest real part (``flutter.first_crossing`` on the grid), NaN if none."""
    from bact_symbolic.analysis.flutter import first_crossing

    rows = np.array([row])
    crossing = first_crossing(lambda x: _growth(evaluate, rows, np.asarray(x)[None, :])[0], grid, rtol / 4)
    if crossing is None:
        return np.nan, np.nan, np.nan, np.nan
    x = crossing * np.array([1 - rtol / 2, 1 + rtol / 2])
    g = _growth(evaluate, rows, x[None, :])[0]
    return x[0], x[1], g[0], g[1]


# ---------------------------------------------------------------- 5. mode


def _critical(evaluate, start: InVacuoModes, rows, path_q, path_values):
    """The critical eigenvalue at the end of each path and the in-vacuo
    column it continues. Where the path is ambiguous for the critical root
    (``modes.follow``), that row's path is refined (``_refined``)."""
    sub = _subset(start, rows)
    ordered_steps, step_flags = follow(sub, path_q, path_values, steps=True)
    ordered, unclear = ordered_steps[:, -1], np.any(step_flags, axis=1)
    column = _critical_index(ordered)
    for i in np.nonzero(unclear[np.arange(rows.size), column])[0]:  # only the critical root's name matters
        ordered[i], column[i] = _refined(
            evaluate, _subset(sub, [i]), rows[i : i + 1], path_q[i], path_values[i], ordered_steps[i], step_flags[i]
        )
    return ordered[np.arange(rows.size), column], column


def _refined(evaluate, start: InVacuoModes, row: np.ndarray, q, values, ordered: np.ndarray, flags: np.ndarray):
    """Halve each step of one row's path at which the critical root's
    following is ambiguous, and follow again from the point before the
    first new one, until no step is ambiguous for the root that ends
    critical; a step of q̂/``MAX_TRACKING_STEPS`` or less is taken as it is.
    ``ordered`` and ``flags`` are ``follow``'s steps along the path as given.
    Returns the ordered eigenvalues at q̂ (n,) and the critical column."""
    q, values = np.asarray(q, dtype=float), np.asarray(values, dtype=complex)  # (new points may be complex)
    smallest = q[-1] / MAX_TRACKING_STEPS * (1 + 1e-9)
    while True:
        column = int(_critical_index(ordered[-1:])[0])
        width = np.diff(q, prepend=0.0)
        bad = np.nonzero(flags[:, column] & (width > smallest))[0]
        if not bad.size:
            return ordered[-1], column
        new = q[bad] - 0.5 * width[bad]
        new_values = _eigenvalues(evaluate(row, new[None]))[0]
        first = int(bad[0])  # the path is unchanged before it: resume after its two points
        q = np.insert(q, bad, new)
        values = np.insert(values, bad, new_values, axis=0)
        ordered, flags = ordered[:first], flags[:first]
        if first == 0:
            origin = None
        else:
            before = (q[first - 2], ordered[first - 2]) if first >= 2 else (0.0, start.eigenvalues[0])
            origin = Origin(q[first - 1 : first], ordered[first - 1][None], np.array([before[0]]), before[1][None])
        tail, tail_flags = follow(start, q[None, first:], values[None, first:], origin=origin, steps=True)
        ordered = np.concatenate([ordered, tail[0]])
        flags = np.concatenate([flags, tail_flags[0]])


def _subset(modes: InVacuoModes, rows) -> InVacuoModes:
    pick = np.zeros(len(rows), dtype=int) if modes.eigenvalues.shape[0] == 1 else np.asarray(rows)
    return InVacuoModes(modes.eigenvalues[pick], modes.base[pick], modes.rank[pick], modes.numbered[pick], modes.labels)
