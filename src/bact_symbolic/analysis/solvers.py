"""Scalar root finding, bounded scalar minimization and small assignment
problems, in plain Python: the three pieces of ``scipy.optimize`` the
analyses use, without its import (about half a second, more than a whole
flutter solve; ``bact flutter`` would otherwise spend most of its time
importing it).

``brent_root`` follows ``scipy.optimize.brentq`` step for step and
``bounded_minimum`` ``scipy.optimize.minimize_scalar(method="bounded")``, so
results agree with SciPy's to rounding (the tests compare them);
``assignment`` is the O(n³) Hungarian algorithm (shortest augmenting paths
with potentials).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bact_symbolic.errors import InputError

_MACHINE_EPSILON = float(np.finfo(float).eps)


def brent_root(
    f: Callable[[float], float],
    a: float,
    b: float,
    xtol: float = 2e-12,
    rtol: float = 4 * _MACHINE_EPSILON,
    maxiter: int = 100,
) -> float:
    """A root of ``f`` in [a, b], where f(a) and f(b) differ in sign, by
    Brent's method (inverse quadratic interpolation, secant and bisection),
    to |x − x*| ≤ xtol + rtol |x*|."""
    x_pre, x_cur = float(a), float(b)
    f_pre, f_cur = float(f(x_pre)), float(f(x_cur))
    if f_pre * f_cur > 0:
        raise InputError(f"f({a:g}) and f({b:g}) must have different signs")
    if f_pre == 0:
        return x_pre
    if f_cur == 0:
        return x_cur
    x_blk = f_blk = s_pre = s_cur = 0.0
    for _ in range(maxiter):
        if f_pre != 0 and f_cur != 0 and (f_pre < 0) != (f_cur < 0):
            x_blk, f_blk = x_pre, f_pre
            s_pre = s_cur = x_cur - x_pre
        if abs(f_blk) < abs(f_cur):
            x_pre, x_cur, x_blk = x_cur, x_blk, x_cur
            f_pre, f_cur, f_blk = f_cur, f_blk, f_cur
        delta = (xtol + rtol * abs(x_cur)) / 2
        s_bis = (x_blk - x_cur) / 2
        if f_cur == 0 or abs(s_bis) < delta:
            return x_cur
        if abs(s_pre) > delta and abs(f_cur) < abs(f_pre):
            if x_pre == x_blk:  # secant
                s_try = -f_cur * (x_cur - x_pre) / (f_cur - f_pre)
            else:  # inverse quadratic interpolation
                d_pre = (f_pre - f_cur) / (x_pre - x_cur)
                d_blk = (f_blk - f_cur) / (x_blk - x_cur)
                s_try = -f_cur * (f_blk * d_blk - f_pre * d_pre) / (d_blk * d_pre * (f_blk - f_pre))
            if 2 * abs(s_try) < min(abs(s_pre), 3 * abs(s_bis) - delta):
                s_pre, s_cur = s_cur, s_try
            else:
                s_pre = s_cur = s_bis
        else:
            s_pre = s_cur = s_bis
        x_pre, f_pre = x_cur, f_cur
        x_cur += s_cur if abs(s_cur) > delta else (delta if s_bis > 0 else -delta)
        f_cur = float(f(x_cur))
    raise InputError(f"Brent's method did not converge in {maxiter} iterations on [{a:g}, {b:g}]")


@dataclass(frozen=True)
class Minimum:
    """A bounded minimum: where (``x``) and the value there (``fun``)."""

    x: float
    fun: float


def bounded_minimum(f: Callable[[float], float], lower: float, upper: float, xatol: float = 1e-5) -> Minimum:
    """A local minimum of ``f`` on [lower, upper] by Brent's bounded method
    (golden section and parabolic steps), to an absolute tolerance ``xatol``."""
    sqrt_eps = math.sqrt(2.2e-16)
    golden_mean = 0.5 * (3.0 - math.sqrt(5.0))
    a, b = float(lower), float(upper)
    fulc = a + golden_mean * (b - a)
    nfc = xf = fulc
    rat = e = 0.0
    fx = float(f(xf))
    calls = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        golden = True
        if abs(e) > tol1:  # try a parabolic fit
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            r, e = e, rat
            if abs(p) < abs(0.5 * q * r) and q * (a - xf) < p < q * (b - xf):
                rat = p / q
                x = xf + rat
                if (x - a) < tol2 or (b - x) < tol2:
                    rat = tol1 * (math.copysign(1.0, xm - xf) if xm != xf else 1.0)
            else:
                golden = True
        if golden:
            e = (a - xf) if xf >= xm else (b - xf)
            rat = golden_mean * e
        sign = math.copysign(1.0, rat) if rat != 0 else 1.0
        x = xf + sign * max(abs(rat), tol1)
        fu = float(f(x))
        calls += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if fu <= fnfc or nfc == xf:
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif fu <= ffulc or fulc in (xf, nfc):
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if calls >= 500:
            break
    return Minimum(xf, fx)


def assignment(cost: np.ndarray) -> np.ndarray:
    """The column assigned to each row in a minimum-cost perfect matching of
    a square ``cost`` matrix (the Hungarian algorithm, O(n³): shortest
    augmenting paths with potentials, on Python floats, which for the few
    roots it matches is 4-8 times faster than numpy's per-step calls).

    It starts from each row's least cost as its potential and the rows whose
    nearest column no earlier row took matched to it (the edges are tight,
    the potentials feasible: a valid start), so only the rows left over are
    augmented: along a root path, one or two of a dozen."""
    a = np.asarray(cost, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise InputError(f"cost must be a square matrix, got shape {a.shape}")
    n = a.shape[0]
    ceiling = float(np.abs(a).max(initial=0.0))  # (one reduction where every cost is finite, as along a path)
    finite = None if math.isfinite(ceiling) else np.isfinite(a)
    if finite is not None:
        ceiling = float(np.abs(a[finite]).max(initial=0.0))
    if ceiling > 1e290:  # (scaled: the potentials' sums would overflow to inf, and the search loop forever)
        a, ceiling = a / ceiling, 1.0
    if finite is not None:
        # an infinite or NaN cost (a root at a mass singularity) stands in as dearer than any n
        # finite ones together: a matching with fewer of them is always the cheaper
        a = np.where(finite, a, (2 * n + 1) * ceiling + 1.0)
    rows = a.tolist()
    u, v = [0.0] * (n + 1), [0.0] * (n + 1)  # row and column potentials (1-based, 0 a virtual row)
    row_of, previous = [0] * (n + 1), [0] * (n + 1)  # the row matched to each column (0: none)
    left = []
    for i, costs in enumerate(rows, start=1):
        least = min(costs)
        u[i] = least
        j = costs.index(least) + 1
        if row_of[j] == 0:
            row_of[j] = i
        else:
            left.append(i)
    for i in left:
        row_of[0], column = i, 0
        slack, used = [math.inf] * (n + 1), [False] * (n + 1)
        while True:
            used[column] = True
            row = row_of[column]
            delta, following, costs, potential = math.inf, 0, rows[row - 1], u[row]
            for j in range(1, n + 1):
                if not used[j]:
                    reduced = costs[j - 1] - potential - v[j]
                    if reduced < slack[j]:
                        slack[j], previous[j] = reduced, column
                    if slack[j] < delta:
                        delta, following = slack[j], j
            for j in range(n + 1):
                if used[j]:
                    u[row_of[j]] += delta
                    v[j] -= delta
                else:
                    slack[j] -= delta
            column = following
            if row_of[column] == 0:
                break
        while column:
            before = previous[column]
            row_of[column] = row_of[before]
            column = before
    columns = np.empty(n, dtype=int)
    for j in range(1, n + 1):
        columns[row_of[j] - 1] = j - 1
    return columns
