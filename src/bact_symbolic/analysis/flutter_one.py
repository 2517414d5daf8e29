"""The flutter kernel for one row (``flutter_point``, and the closed loop's
``controller.loop_search``): the batched kernel's scan, then the root, the
kind and the mode in plain Python numbers.

After the scan only a few dozen numbers are left to handle (six margins,
five sets of eigenvalues), where numpy's cost per call would dominate: the
polynomial zero, the checks of ``flutter_search`` step 3-4 and the
tracking of step 5 are done here on Python floats, with the same rules.
Anything out of the ordinary (a hump to refine, a failed check, an
ambiguous tracking step) goes to the batched kernel, which handles it.

The scan samples the block on the grid for the paper's 4 x 4 block, and
interpolates the characteristic polynomial in q̄ (``flutter_search._scan``)
for larger blocks with that form, where one evaluation per sample costs
more than four for the whole grid.
"""

from __future__ import annotations

import math

import numpy as np

from bact_symbolic.analysis import flutter_search as fs
from bact_symbolic.analysis.modes import CLEAR_RATIO, InVacuoModes, follow
from bact_symbolic.analysis.stability import characteristic_coefficients, stability_margins

#: Blocks up to this order are sampled on the grid; larger ones with the polynomial form are interpolated.
SAMPLED_ORDER = 4
#: Up to this order the roots are followed on Python numbers; above it with ``modes.follow``.
LIST_ORDER = 6


def solve_one(model, params, velocity_fps: float, q_max_psf: float, points: int, rtol: float, start: InVacuoModes):
    """``flutter_search.solve_rows`` for one row (params (1, P)), ``start`` its in-vacuo modes."""
    speed = np.array([velocity_fps])
    evaluate = fs.block_evaluator(model, params, speed)
    grid = np.linspace(0.0, q_max_psf, points)
    return solve(
        evaluate, grid, rtol, start, lambda: fs.solve_rows(model, params, speed, q_max_psf, points, rtol, start)
    )


def solve(evaluate, grid: np.ndarray, rtol: float, start: InVacuoModes, batched) -> fs.RowsSolution:
    """``flutter_search.solve`` for one row of any evaluator (``evaluate(rows, q)``,
    its ``size`` the block's order), ``start`` its roots at q̄ = 0;
    ``batched()`` gives the batched kernel's solution where this one defers to it."""
    points = grid.size
    scan = _scan(evaluate, grid)
    first = int(scan.first[0])
    if first == 0:
        return _solution(0.0, fs.UNSTABLE, complex(math.nan, math.nan), -1, start)
    humps = fs._hump_candidates(scan, points)
    if first == points and not humps:
        return _solution(math.nan, fs.NONE, complex(math.nan, math.nan), -1, start)
    found = None if humps or first == points else _regular(evaluate, scan, grid, first, rtol, start)
    return found or batched()


_ROW = np.zeros(1, dtype=int)


def _scan(evaluate, grid: np.ndarray) -> fs._Scan:
    """``flutter_search._scan`` for one row (the same margins, less bookkeeping)."""
    if evaluate.order and getattr(evaluate, "size", 0) > SAMPLED_ORDER and grid[0] == 0.0 and grid.size > 1:
        scan = _interpolated_scan(evaluate, grid)
        if scan is not None:
            return scan
    return _sampled_scan(evaluate, grid)


def _interpolated_scan(evaluate, grid: np.ndarray) -> fs._Scan | None:
    """The margins on the whole grid from the characteristic polynomial
    interpolated in q̄ (``flutter_search._characteristic_polynomials`` for
    one row); None if it fails the check node."""
    degree, points = evaluate.order, grid.size
    nodes, to_coefficients, check_row = fs._interpolation(degree)
    q = float(grid[-1]) * nodes[None]
    A = evaluate(_ROW, q)
    first_matrices = A[:, 0]
    scale = np.maximum(np.abs(first_matrices).max(axis=(-2, -1)), np.finfo(float).tiny)
    with np.errstate(all="ignore"):
        a = characteristic_coefficients(A[0], scale[0])
        determinant = evaluate.mass_determinant(_ROW, q)[0]
        values = np.empty((nodes.size, a.shape[-1] + 1))
        values[:, 0] = 1.0
        values[:, 1:] = a
        values *= (determinant / determinant[0])[:, None]
        coefficients = to_coefficients @ values[:-1]
        error = np.abs(check_row @ coefficients - values[-1])
        if not (np.all(error <= fs.CHECK_TOLERANCE * np.abs(values[:-1]).max(axis=0)) and np.isfinite(values).all()):
            return None
        on_grid = fs._grid_basis(degree, points) @ coefficients  # δ·(1, a₁ … aₙ)
        stable, last, a_n = stability_margins(on_grid[:, 1:] / on_grid[:, :1])
    first = int(np.argmin(stable)) if not stable.all() else points
    margins = np.stack([last, a_n], axis=-1)[None]
    return fs._Scan(np.array([first]), margins, np.array([points]), scale, first_matrices)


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
    A = evaluate(_ROW, x[None, :])
    try:
        values = np.linalg.eigvals(A[0])
    except np.linalg.LinAlgError:  # non-finite entries: on a mass singularity
        values = fs._eigenvalues(A)[0]
    g0, g, g1 = values.real.max(axis=1).tolist()[2:]
    if not g0 <= 0 < g1:
        return None
    if not abs(g - 0.5 * (g0 + g1)) <= fs.JUMP_RATIO * (g1 - g0):
        return _solution(float(x[3]), fs.SINGULARITY, complex(math.inf, 0.0), -1, start)
    if values.shape[-1] <= LIST_ORDER:
        path = values[[0, 1, 3]].tolist()
        ordered, ambiguous = _follow(start, x[[0, 1, 3]].tolist(), path)
    else:  # many roots: numpy, and only the critical root's ambiguity counts
        path = values[[0, 1, 3]]
        followed, unclear = follow(start, x[None, [0, 1, 3]], path[None])
        ordered = followed[0].tolist()
        ambiguous = bool(unclear[0, _critical_index(ordered)])
    if ambiguous:
        rows, steps = np.zeros(1, dtype=int), [0, 1, 3]
        found, column = fs._critical(evaluate, start, rows, x[None, steps], values[None, steps])
        eigenvalue, column = complex(found[0]), int(column[0])
    else:
        column = _critical_index(ordered)
        eigenvalue = ordered[column]
    scale = max(abs(v) for v in path[-1])
    kind = fs.DIVERGENCE if abs(eigenvalue.imag) <= 1e-9 * scale else fs.FLUTTER
    return _solution(float(x[3]), kind, eigenvalue, column, start)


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
            from scipy.optimize import linear_sum_assignment

            match = linear_sum_assignment(np.array(cost))[1].tolist()
        held = [0] * n  # the code of the root that takes candidate j
        for i, j in enumerate(match):
            held[j] = codes[i]
        for i in range(n):
            limit, code, row = CLEAR_RATIO * cost[i][match[i]], codes[i], cost[i]
            if any(row[j] < limit and held[j] != code for j in range(n)):
                ambiguous = True
                break
        before_q, before = previous_q, previous
        previous_q, previous = q, [candidates[j] for j in match]
    return previous, ambiguous
