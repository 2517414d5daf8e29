"""The flutter kernel for one row (``flutter_point``, and the closed loop's
``controller.loop_search``): the batched kernel's scan, then the root, the
kind and the mode in plain Python numbers.

After the scan only a few dozen numbers are left to handle (six margins,
five sets of eigenvalues), where numpy's cost per call would dominate: the
polynomial zero, the checks of ``flutter_search`` step 3-4 and the
tracking of step 5 are done here on Python floats, with the same rules
(the tracking's ambiguity test is stricter: any root's, not only the
critical one's). Anything out of the ordinary (a hump to refine, a failed
check, an ambiguous tracking step) goes to the batched kernel, which
handles it.

The scan: for the paper's block, the characteristic polynomial's
coefficients in closed form (quadratics in q̄, ``_second_order_scan``), and
the verification's eigenvalues from its companion matrices; for larger
blocks with the polynomial form, the polynomial interpolated in q̄
(``flutter_search._characteristic_polynomials``: four evaluations for the
whole grid); for any other block, the block sampled on the grid.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from bact_symbolic.analysis import flutter_search as fs
from bact_symbolic.analysis.modes import CLEAR_RATIO, InVacuoModes, assignment, follow
from bact_symbolic.analysis.stability import characteristic_coefficients, stability_margins

if TYPE_CHECKING:
    from bact_symbolic.model import Model

#: Blocks up to this order are sampled on the grid; larger ones with the polynomial form are interpolated.
SAMPLED_ORDER = 4
#: Up to this order the roots are followed on Python numbers; above it with ``modes.follow``.
LIST_ORDER = 8


def solve_one(
    model: Model,
    params: np.ndarray,
    velocity_fps: float,
    q_max_psf: float,
    points: int,
    rtol: float,
    start: InVacuoModes,
) -> fs.RowsSolution:
    """``flutter_search.solve_rows`` for one row (params (1, P)), ``start`` its in-vacuo modes."""
    speed = np.array([velocity_fps])
    evaluate = fs.block_evaluator(model, params, speed)
    grid = _grid(q_max_psf, points)
    return solve(
        evaluate, grid, rtol, start, lambda: fs.solve_rows(model, params, speed, q_max_psf, points, rtol, start)
    )


def solve(
    evaluate: fs.Evaluate,
    grid: np.ndarray,
    rtol: float,
    start: InVacuoModes,
    batched: Callable[[], fs.RowsSolution],
) -> fs.RowsSolution:
    """``flutter_search.solve`` for one row of any evaluator (``evaluate(rows, q)``,
    its ``size`` the block's order), ``start`` its roots at q̄ = 0;
    ``batched()`` gives the batched kernel's solution where this one defers to it."""
    points = grid.size
    scan = _scan(evaluate, grid)
    first = int(scan.first[0])
    if first == 0:
        if fs.marginal_start(start, 1)[0]:
            return batched()  # an undamped structure at q̄ = 0: searched on eigenvalues
        return _solution(0.0, fs.UNSTABLE, complex(math.nan, math.nan), -1, start)
    humps = fs._hump_candidates(scan, points)
    fs.check_humps(evaluate, humps)
    if first == points and not humps:
        return _solution(math.nan, fs.NONE, complex(math.nan, math.nan), -1, start)
    found = None if humps or first == points else _regular(evaluate, scan, grid, first, rtol, start)
    return found or batched()


_ROW = np.zeros(1, dtype=int)


def _scan(evaluate, grid: np.ndarray) -> fs._Scan:
    """``flutter_search._scan`` for one row (the same margins, less bookkeeping)."""
    if grid[0] == 0.0:
        scan = _second_order_scan(evaluate, grid)
        if scan is not None:
            return scan
    if evaluate.order and getattr(evaluate, "size", 0) > SAMPLED_ORDER and grid[0] == 0.0 and grid.size > 1:
        scan = _interpolated_scan(evaluate, grid)
        if scan is not None:
            return scan
    return _sampled_scan(evaluate, grid)


#: The explicit rows of a second-order block: the displacements' rates are the velocities.
_KINEMATIC = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


def _second_order_scan(evaluate, grid: np.ndarray) -> fs._Scan | None:
    """The margins on the whole grid for the paper's block (two coordinates,
    states (velocities, displacements), the mass rows affine in q̄ and the
    others kinematic): det(sI − A(q̄))·det M(q̄) = det(M(q̄)s² − V(q̄)s − K(q̄)),
    with R = [V K] the mass rows' right side. Its coefficients are quadratics
    in q̄, formed here from the block's coefficients in plain numbers, so the
    grid needs no evaluation of the block. The margins are those of the
    sampled scan up to a constant positive factor (its 1/scale powers), which
    changes neither their signs, their zero nor the hump rule. None for any
    other block."""
    block = getattr(evaluate, "one", None)
    if block is None or not _second_order(block):
        return None
    # each entry as (its value at q̄ = 0, its slope in q̄)
    (m11, m12), (m21, m22) = _affine_entries(block[0], block[1])
    (v11, v12, k11, k12), (v21, v22, k21, k22) = _affine_entries(block[2], block[3])

    det, add, neg = _det2, _add2, _neg2
    # det(M s² − V s − K) = det of [[e11, e12], [e21, e22]], e = m s² − v s − k, by powers of s:
    # the mixed terms of (e11 e22 − e12 e21) are 2 x 2 determinants of one column from each matrix
    coefficients = [
        det(m11, m12, m21, m22),  # s⁴
        neg(add(det(m11, v12, m21, v22), det(v11, m12, v21, m22))),  # s³
        add(neg(det(m11, k12, m21, k22)), det(v11, v12, v21, v22), neg(det(k11, m12, k21, m22))),  # s²
        add(det(v11, k12, v21, k22), det(k11, v12, k21, v22)),  # s¹
        det(k11, k12, k21, k22),  # s⁰
    ]
    polynomial = np.array(coefficients)
    with np.errstate(all="ignore"):
        values = _powers(float(grid[-1]), grid.size) @ polynomial.T  # (points, 5)
        stable, last, a_n = stability_margins(values[:, 1:] / values[:, :1])
    points = grid.size
    first = int(np.argmin(stable)) if not stable.all() else points
    margins = np.empty((1, points, 2))
    margins[0, :, 0], margins[0, :, 1] = last, a_n
    return fs._Scan(np.array([first]), margins, np.array([points]), np.ones(1), None, polynomial)


def _affine_entries(x0: np.ndarray, x1: np.ndarray) -> list[list[tuple[float, float]]]:
    """The entries of x0 + q̄ x1 as (x0, x1) pairs of plain numbers, row by row."""
    return [list(zip(r0, r1, strict=True)) for r0, r1 in zip(x0.tolist(), x1.tolist(), strict=True)]


def _det2(a, b, c, d):
    """a d − b c of entries affine in q̄ ((q⁰, q¹) each): (q⁰, q¹, q²)."""
    return (
        a[0] * d[0] - b[0] * c[0],
        a[0] * d[1] + a[1] * d[0] - b[0] * c[1] - b[1] * c[0],
        a[1] * d[1] - b[1] * c[1],
    )


def _add2(*terms):
    return tuple(map(sum, zip(*terms, strict=True)))


def _neg2(x):
    return (-x[0], -x[1], -x[2])


#: Blocks found to be second order: id of the block → the block (kept, so that the id stays its own).
_SECOND_ORDER: dict[int, tuple] = {}


def _second_order(block: tuple) -> bool:
    """Whether the block (``aeroelastic_coefficients``, cached per model and
    speed) has two coordinates, constant mass-row form and kinematic explicit rows."""
    known = _SECOND_ORDER.get(id(block))
    if known is not None and known[0] is block:
        return known[1]
    mass0, _, rows0, _, explicit0, explicit1 = block
    verdict = (
        mass0.shape == (2, 2)
        and rows0.shape == (2, 4)
        and not explicit1.any()
        and np.array_equal(explicit0, _KINEMATIC)
    )
    if len(_SECOND_ORDER) >= 256:
        _SECOND_ORDER.clear()
    _SECOND_ORDER[id(block)] = (block, verdict)
    return verdict


_DEGREES = np.arange(3.0)


def _companions(polynomial: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Companion matrices (m, 4, 4) of the second-order block's characteristic
    polynomial at q̄ (m,): their eigenvalues are the block's (its roots)."""
    values = (q[:, None] ** _DEGREES) @ polynomial.T  # (m, 5): s⁴ … s⁰
    out = np.zeros((q.size, 4, 4))
    out[:, 0, :] = -values[:, 1:] / values[:, :1]
    out[:, 1:, :3] = np.eye(3)
    return out


@functools.lru_cache(maxsize=16)
def _grid(q_max: float, points: int) -> np.ndarray:
    """The scan grid linspace(0, q_max, points) (read-only: shared)."""
    grid = np.linspace(0.0, q_max, points)
    grid.setflags(write=False)
    return grid


@functools.lru_cache(maxsize=16)
def _powers(q_max: float, points: int) -> np.ndarray:
    """(1, q̄, q̄²) at the grid linspace(0, q_max, points), (points, 3)."""
    q = _grid(q_max, points)
    return np.stack([np.ones_like(q), q, q * q], axis=-1)


def _interpolated_scan(evaluate, grid: np.ndarray) -> fs._Scan | None:
    """The margins on the whole grid from the characteristic polynomial
    interpolated in q̄ (``flutter_search._characteristic_polynomials`` for
    one row); None if it fails the check node."""
    points = grid.size
    scan = fs._Scan(np.full(1, points), None, np.full(1, points), None, None)
    coefficients, ok = fs._characteristic_polynomials(evaluate, 1, float(grid[-1]), scan)
    if not ok[0]:
        return None
    with np.errstate(all="ignore"):
        on_grid = fs._grid_basis(evaluate.order, points) @ coefficients[0]  # δ·(1, a₁ … aₙ)
        stable, last, a_n = stability_margins(on_grid[:, 1:] / on_grid[:, :1])
    first = int(np.argmin(stable)) if not stable.all() else points
    margins = np.empty((1, points, 2))
    margins[0, :, 0], margins[0, :, 1] = last, a_n
    return fs._Scan(np.array([first]), margins, scan.done, scan.scale, scan.first_matrices)


def _sampled_scan(evaluate, grid: np.ndarray) -> fs._Scan:
    """The block evaluated on the grid in chunks from q̄ = 0 up to the first unstable sample (and two more)."""
    points = grid.size
    margins = np.full((1, points, 2), np.nan)
    begin, size, first, done = 0, points // 4 + 1, points, points
    scale = first_matrices = None
    while begin < points:
        end = min(points, begin + max(3, size))
        A = evaluate(_ROW, grid[None, begin:end])
        if scale is None:
            first_matrices = A[:, 0]
            scale = np.maximum(np.abs(first_matrices).max(axis=(-2, -1)), np.finfo(float).tiny)
        with np.errstate(all="ignore"):
            stable, last, a_n = stability_margins(characteristic_coefficients(A, scale[:, None]))
        margins[0, begin:end, 0] = last[0]
        margins[0, begin:end, 1] = a_n[0]
        if not stable.all():
            first, done = begin + int(np.argmin(stable[0])), end
            break
        begin, size = end, 2 * size
    if first < points and done < min(first + 3, points):
        index = np.minimum(done + np.arange(2), points - 1)
        A = evaluate(_ROW, grid[None, index])
        with np.errstate(all="ignore"):
            _, last, a_n = stability_margins(characteristic_coefficients(A, scale[:, None]))
        margins[0, index, 0], margins[0, index, 1] = last[0], a_n[0]
        done = int(index[-1]) + 1
    return fs._Scan(np.array([first]), margins, np.array([done]), scale, first_matrices)


def _solution(q, kind, eigenvalue, column, start) -> fs.RowsSolution:
    return fs.RowsSolution(np.array([q]), np.array([kind]), np.array([eigenvalue]), np.array([column]), start)


def _regular(evaluate, scan, grid, first, rtol, start):
    """The polynomial zero, verified, its kind and mode; None if any step needs the batched kernel."""
    estimate = _polynomial_zero(scan.margins[0], grid, first)
    if estimate is None:
        return None
    x = estimate * np.array([1 / 3, 2 / 3, 1 - rtol / 2, 1.0, 1 + rtol / 2])
    A = evaluate(_ROW, x[None, :]) if scan.polynomial is None else _companions(scan.polynomial, x)[None]
    try:
        values = np.linalg.eigvals(A[0])
    except np.linalg.LinAlgError:  # non-finite entries: on a mass singularity
        values = fs._eigenvalues(A)[0]
    g0, g, g1 = values.real.max(axis=1).tolist()[2:]
    if not g0 <= fs.stable_growth(evaluate) < g1:
        return None
    bend, scale = abs(g - 0.5 * (g0 + g1)), float(np.abs(values[3]).max())
    if _mass_flips(evaluate, float(x[2]), float(x[4])) or fs.jump(bend, g1 - g0, scale):
        return _solution(float(x[3]), fs.SINGULARITY, complex(math.inf, 0.0), -1, start)
    # the path ends at the verified unstable point q̂(1 + rtol/2): there the root that crosses is the
    # one with the largest real part, not a marginal root (a controller's integrator) it has not yet passed
    steps = fs._PATH
    if values.shape[-1] <= LIST_ORDER:
        path = values[steps].tolist()
        ordered, ambiguous = _follow(start, x[steps].tolist(), path)
    else:  # many roots: numpy, and only the critical root's ambiguity counts
        path = values[steps]
        followed, unclear = follow(start, x[None, steps], path[None])
        ordered = followed[0].tolist()
        ambiguous = bool(unclear[0, _critical_index(ordered)])
    if ambiguous:
        rows = np.zeros(1, dtype=int)
        found, column = fs._critical(evaluate, start, rows, x[None, steps], values[None, steps])
        eigenvalue, column = complex(found[0]), int(column[0])
    else:
        column = _critical_index(ordered)
        eigenvalue = ordered[column]
    scale = max(abs(v) for v in path[-1])
    kind = fs.DIVERGENCE if abs(eigenvalue.imag) <= 1e-9 * scale else fs.FLUTTER
    return _solution(float(x[3]), kind, eigenvalue, column, start)


def _mass_flips(evaluate, lo: float, hi: float) -> bool:
    """``flutter_search.mass_flips`` for one row; for a 2 x 2 mass on Python floats, and
    without numpy's overheads where the evaluator gives no ``mass_singular`` (the closed loop's)."""
    block = getattr(evaluate, "one", None)
    if block is None or block[0].shape != (2, 2):
        if getattr(evaluate, "order", None) is None or hasattr(evaluate, "mass_singular"):
            return bool(fs.mass_flips(evaluate, _ROW, np.array([lo]), np.array([hi]))[0])
        with np.errstate(all="ignore"):
            low, high = np.asarray(evaluate.mass_determinant(_ROW, np.array([lo, hi]))).reshape(-1).tolist()
        return low * high <= 0
    (a0, b0), (c0, d0) = block[0].tolist()
    (a1, b1), (c1, d1) = block[1].tolist()
    ends = []
    for q in (lo, hi):
        a, b, c, d = a0 + q * a1, b0 + q * b1, c0 + q * c1, d0 + q * d1
        determinant = a * d - b * c
        if abs(determinant) <= fs.SINGULAR_MASS * math.hypot(a, b) * math.hypot(c, d):
            return True
        ends.append(determinant)
    return ends[0] * ends[1] <= 0


def _polynomial_zero(margins: np.ndarray, grid: np.ndarray, first: int) -> float | None:
    """``flutter_search._polynomial_zero`` for one row, on floats."""
    crossing = (margins[first] < 0).tolist()
    if crossing[0] == crossing[1]:
        return None
    which = int(crossing[1])
    points = grid.size
    width = min(fs.WINDOW, points)
    begin = min(max(first - width // 2, 0), points - width)
    shift = begin - first + 1
    inverse, _ = fs._vandermonde_inverse(width)
    samples = margins[begin : begin + width, which]
    coefficients = (inverse[shift + width] @ samples).tolist()
    f0, f1 = float(samples[-shift]), float(samples[1 - shift])
    try:
        x = f0 / (f0 - f1)
        for _ in range(3):
            p = dp = 0.0
            for c in reversed(coefficients):
                dp = dp * x + p
                p = p * x + c
            x -= p / dp
    except ZeroDivisionError:
        return None
    if not 0.0 <= x <= 1.0:
        return None
    return float(grid[first - 1] + (grid[1] - grid[0]) * x)


def _critical_index(values: list[complex]) -> int:
    scale = max(abs(v) for v in values)
    keys = [v.real + 1e-12 * scale * ((v.imag > 0) - (v.imag < 0)) for v in values]
    return max(range(len(values)), key=keys.__getitem__)


def _follow(start: InVacuoModes, path_q: list[float], path: list[list[complex]]):
    """``modes.follow`` for one row, on Python numbers."""
    codes = start.codes[0].tolist()
    previous_q, previous = 0.0, start.eigenvalues[0].tolist()
    before_q = before = None
    n = len(previous)
    ambiguous = False
    for q, candidates in zip(path_q, path, strict=True):
        if before is None:
            predicted = previous
        else:
            slope = (q - previous_q) / (previous_q - before_q)
            predicted = [p + (p - b) * slope for p, b in zip(previous, before, strict=True)]
        cost = [[abs(p - c) for c in candidates] for p in predicted]
        match = [row.index(min(row)) for row in cost]
        if len(set(match)) < n:
            match = assignment(np.array(cost)).tolist()
        held = [0] * n  # the code of the root that takes candidate j
        for i, j in enumerate(match):
            held[j] = codes[i]
        for i in range(n):  # plain loops: this runs on every flutter_point call
            row, code = cost[i], codes[i]
            limit = CLEAR_RATIO * row[match[i]]
            for j in range(n):
                if row[j] < limit and held[j] != code:
                    ambiguous = True
                    break
            if ambiguous:
                break
        before_q, before = previous_q, previous
        previous_q, previous = q, [candidates[j] for j in match]
    return previous, ambiguous
