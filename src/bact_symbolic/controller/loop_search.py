"""The closed-loop flutter kernel: the first q̄ at which an eigenvalue of
the closed loop's state matrix M(q̄) becomes unstable, by continuation of
the eigenvalues in q̄ rather than by sampling every point of the grid.

The open-loop kernel tests every grid sample of a 4 x 4 block with the
Hurwitz determinants; the closed loop of the shipped LQG example is 14 x 14,
where that test or an eigenvalue problem per sample costs several times
the whole open-loop search. Here, on the grid q̄ = linspace(0, q_max, points):

1. **Nodes** every ``NODES``-th of the grid (and the grid's end), a few per
   batched call from q̄ = 0 up: the eigenvalues μᵢ of M, and their slopes
   μᵢ' = wᵢᵀ M' vᵢ / wᵢᵀ vᵢ (first-order perturbation with the right and
   left eigenvectors; M' by a second-order difference of M).
2. **Following**: each eigenvalue is matched to its continuation at the
   next node (nearest to μᵢ + H μᵢ'), and its growth rate gᵢ (Re μ, or
   ln|μ|/dt for a digital loop, whose μ are the z-plane poles) is the cubic
   Hermite interpolant of the node values and slopes in between. An
   interval is passed when every eigenvalue's cubic stays below zero by more
   than its error estimate (the cubic's departure from the quadratic through
   the same data, plus the prediction's miss where the match was not
   clear); otherwise it is halved, down to one grid step, where a hump is
   settled by one evaluation at the cubic's peak.
3. **Root**: the first zero of the crossing eigenvalue's cubic starts
   Newton's method on that eigenvalue, and the result q̂ is verified with
   every eigenvalue at q̂(1 − rtol/2) (stable) and q̂(1 + rtol/2) (unstable),
   as in the open-loop kernel.
4. **Name**: the crossing eigenvalue is followed back through the nodes to
   q̄ = 0, where it is named after the open-loop pole it continues.

``search`` returns None for whatever it does not settle (an eigenvector
matrix that is singular, a non-finite matrix, a Newton step leaving its
bracket, a failed verification); the caller then uses the sampled search
(every grid sample, Brent), which handles everything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Node spacing: the grid is divided into this many intervals (of whole grid steps).
NODES = 8
#: Nodes evaluated per batched call: the first call, then each following one.
FIRST_CALL, NEXT_CALL = 4, 4
#: A match is clear when the nearest candidate is this many times nearer than the next.
CLEAR_RATIO = 3.0
#: The difference step for M', in grid steps.
DIFFERENCE_STEP = 1e-3
#: Newton iterations before the kernel gives up (to the sampled search).
NEWTON_STEPS = 8
#: |z| below this counts as this in ln|z| (a pole at z = 0, a pure delay).
SMALLEST_Z = 1e-12


@dataclass
class Nodes:
    """Eigenvalues at nodes q̄ (psf, (k,)): μ (k, N), their slopes dμ/dq̄, the
    growth rates g (1/s, minus the marginal growth) and their slopes."""

    q: np.ndarray
    mu: np.ndarray
    dmu: np.ndarray
    g: np.ndarray
    dg: np.ndarray


@dataclass(frozen=True)
class Crossing:
    """The first instability: q̄ (psf), the crossing eigenvalue μ (s-plane,
    or z-plane when digital) at q̄, and its column among the q̄ = 0 eigenvalues."""

    q_psf: float
    mu: complex
    column: int


class Kernel:
    """The search for one loop: ``matrix(q)`` gives M at q̄ (psf, (k,)) as
    (k, N, N), and with ``slope`` ``matrix(q, slope=True)`` gives (M, dM/dq̄)
    (otherwise dM/dq̄ is a second-order difference); ``dt`` > 0 makes μ
    z-plane poles; ``marginal`` (1/s) is the growth that still counts as stable."""

    def __init__(self, matrix, dt: float, marginal: float, slope: bool = False) -> None:
        self.matrix = matrix
        self.dt = float(dt)
        self.marginal = float(marginal)
        self.slope = slope

    def growth(self, mu: np.ndarray, dmu: np.ndarray | None = None):
        """Growth rates (1/s, minus the marginal growth) of eigenvalues μ, and their slopes if ``dmu``."""
        if self.dt > 0:
            size = np.maximum(np.abs(mu), SMALLEST_Z)
            g = np.log(size) / self.dt - self.marginal
            if dmu is None:
                return g
            tiny = np.abs(mu) < SMALLEST_Z
            with np.errstate(all="ignore"):
                dg = np.where(tiny, 0.0, (dmu / np.where(tiny, 1.0, mu)).real / self.dt)
            return g, dg
        g = mu.real - self.marginal
        return g if dmu is None else (g, dmu.real)

    def nodes(self, q: np.ndarray, step: float) -> Nodes | None:
        """Eigenvalues and slopes at q̄ (k,) (a difference step ``step`` psf for dM/dq̄); None if not settled."""
        k = q.size
        if self.slope:
            M0, slope = self.matrix(q, slope=True)
        else:
            M = self.matrix(np.concatenate([q, q + step, q + 2 * step]))
            M0 = M[:k]
            slope = (4 * M[k : 2 * k] - 3 * M0 - M[2 * k :]) / (2 * step)
        if not (np.all(np.isfinite(M0)) and np.all(np.isfinite(slope))):
            return None
        mu, V = np.linalg.eig(M0)
        try:
            dmu = np.einsum("kii->ki", np.linalg.solve(V, slope @ V))
        except np.linalg.LinAlgError:  # a defective eigenvalue: no slopes
            return None
        if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(dmu))):
            return None
        g, dg = self.growth(mu, dmu)
        return Nodes(q, mu, dmu, g, dg)

    def eigenvalues(self, q: float, near: complex) -> tuple[complex, float] | None:
        """The eigenvalue at q̄ (psf) nearest ``near`` and its growth rate (1/s, minus the marginal growth)."""
        M = self.matrix(np.array([q]))[0]
        if not np.all(np.isfinite(M)):
            return None
        mu = np.linalg.eigvals(M)
        k = int(np.argmin(np.abs(mu - near)))
        return complex(mu[k]), float(self.growth(mu[k : k + 1])[0])

    def largest_growth(self, q: np.ndarray) -> np.ndarray:
        """The largest growth rate (1/s, minus the marginal growth) at q̄ (k,)."""
        M = self.matrix(q)
        if not np.all(np.isfinite(M)):
            return np.full(q.shape, np.nan)
        return self.growth(np.linalg.eigvals(M)).max(axis=-1)


def certified(kernel: Kernel, q_psf: float, q_max_psf: float, points: int, rtol: float) -> bool:
    """Whether every grid sample below q̄ (psf, less its tolerance ``rtol``;
    NaN: the whole grid) is stable, and no margin dips below zero between
    samples: the Hurwitz test and the hump rule of the open-loop kernel
    (``flutter_search``: a local minimum that could dip is refined) on the
    loop's matrices. Then the crossing the eigenvalues were followed to is
    the first one at the grid's resolution, as a search on every sample
    would find it. A digital loop's z-plane matrix Φ is tested as the
    Cayley transform (Φ − I)(Φ + I)⁻¹, stable exactly when |z| < 1."""
    from bact_symbolic.analysis import flutter_search
    from bact_symbolic.analysis.stability import characteristic_coefficients, routh_margins

    grid = np.linspace(0.0, q_max_psf, points)
    samples = grid if math.isnan(q_psf) else grid[grid < q_psf * (1 - rtol)]
    if samples.size == 0:
        return True

    def tested(rows, q):
        """The matrices whose Hurwitz stability is the loop's, (1, m, N, N) at q̄ (1, m)."""
        M = kernel.matrix(np.asarray(q, dtype=float).reshape(-1))
        if kernel.dt > 0:
            identity, T = np.eye(M.shape[-1]), np.swapaxes(M, -1, -2)
            M = np.swapaxes(np.linalg.solve(T + identity, T - identity), -1, -2)  # (Φ − I)(Φ + I)⁻¹
        return M[None]

    try:
        M = tested(None, samples)
    except np.linalg.LinAlgError:  # a pole at z = -1
        return False
    if not np.all(np.isfinite(M)):
        return False
    scale = max(float(np.abs(M[0, 0]).max()), np.finfo(float).tiny)
    with np.errstate(all="ignore"):
        stable, last, a_n = routh_margins(characteristic_coefficients(M[0], scale))
    if not np.all(stable):
        return False
    margins = np.stack([last, a_n], axis=-1)[None]
    scan = flutter_search._Scan(np.array([samples.size]), margins, np.array([samples.size]), np.array([scale]), M[:, 0])
    for _, j, which in flutter_search._hump_candidates(scan, samples.size):
        try:
            dip = flutter_search._refine_hump(tested, 0, which, samples[j - 1], samples[j + 1], scale, 1e-6)
        except np.linalg.LinAlgError:
            return False
        if dip is not None:
            return False
    return True


def search(kernel: Kernel, start: Nodes, q_max_psf: float, points: int, rtol: float) -> Crossing | None:
    """The first crossing on the grid linspace(0, q_max, points), from the
    nodes at q̄ = 0 (``start``, stable); a Crossing with q̄ = NaN if there is
    none in range; None where the sampled search must decide."""
    h = q_max_psf / (points - 1)
    step = DIFFERENCE_STEP * h
    spacing = max(1, (points - 1) // NODES)
    plan = [*range(spacing, points - 1, spacing), points - 1]
    a = _Node.first(start)
    pending: list[_Node] = []  # evaluated nodes ahead of a, in order
    calls = 0
    while plan or pending:
        if not pending:
            take = FIRST_CALL if calls == 0 else NEXT_CALL
            indices, plan = plan[:take], plan[take:]
            found = kernel.nodes(h * np.array(indices, dtype=float), step)
            calls += 1
            if found is None:
                return None
            pending = [_Node.of(found, j, index) for j, index in enumerate(indices)]
        b = pending[0]
        verdict = _interval(kernel, a, b, h, step)
        if verdict is None:
            return None
        if isinstance(verdict, _Midpoint):  # halve: the interval to the midpoint first
            pending.insert(0, verdict.node)
            continue
        if isinstance(verdict, _Bracket):
            return _root(kernel, verdict, rtol)
        pending.pop(0)
        a = verdict
    return Crossing(math.nan, complex(math.nan, math.nan), -1)


@dataclass
class _Node:
    """One node: grid index, q̄, eigenvalues and slopes, growth and slopes,
    and each eigenvalue's column among the q̄ = 0 eigenvalues."""

    index: int
    q: float
    mu: np.ndarray
    dmu: np.ndarray
    g: np.ndarray
    dg: np.ndarray
    column: np.ndarray

    @classmethod
    def first(cls, start: Nodes) -> _Node:
        n = start.mu.shape[-1]
        return cls(0, 0.0, start.mu[0], start.dmu[0], start.g[0], start.dg[0], np.arange(n))

    @classmethod
    def of(cls, nodes: Nodes, j: int, index: int) -> _Node:
        return cls(index, float(nodes.q[j]), nodes.mu[j], nodes.dmu[j], nodes.g[j], nodes.dg[j], np.empty(0, int))


@dataclass
class _Bracket:
    """A crossing of eigenvalue ``column`` between two nodes, its cubic's zero ``t`` (fraction of the interval)."""

    a: _Node
    b: _Node
    i: int  # the crossing eigenvalue's position at a
    j: int  # and at b
    t: float
    step: float  # the difference step for M' (psf)


def _interval(kernel: Kernel, a: _Node, b: _Node, h: float, step: float):
    """Settle the interval from node a (followed) to node b (just evaluated):
    b followed (passed), a _Bracket, a _Midpoint to follow to first
    (halve), or None (the sampled search decides)."""
    H = b.q - a.q
    match, candidate = _match(a, b, H)
    # every pairing the match leaves open (i at a, j at b), bounded by its cubic and the error
    pi, pj = np.nonzero(candidate)
    upper, where = _upper(*_cubic(a.g[pi], H * a.dg[pi], b.g[pj], H * b.dg[pj]))
    unsafe = np.zeros(match.size, dtype=bool)
    unsafe[pi[upper >= 0]] = True
    if not unsafe.any():
        return _followed(b, match, a.column)
    clear = np.bincount(pi, minlength=match.size) == 1
    g_a, g_b = a.g, b.g[match]
    m0, m1, m2, m3 = _cubic(g_a, H * a.dg, g_b, H * b.dg[match])
    crossing = unsafe & clear & (g_a <= 0) & (g_b > 0)
    crossing[crossing] = _narrow(m0[crossing], m1[crossing], m2[crossing], m3[crossing], b.index - a.index)
    if np.all(crossing | ~unsafe):
        t = _first_zero(m0, m1, m2, m3, crossing)
        i = int(np.argmin(t))
        return _Bracket(a, _followed(b, match, a.column), i, int(match[i]), float(t[i]), step)
    if b.index - a.index > 1:
        return _halve(kernel, a, b, h, step)
    # one grid step: an unsettled eigenvalue is decided by the largest growth where its bound peaks
    unsettled = unsafe & ~crossing
    if np.any(b.g[match[unsettled]] > 0):
        return None  # an unclear crossing within one grid step
    peaks = a.q + H * np.unique(where[unsettled[pi] & (upper >= 0)])
    growth = kernel.largest_growth(peaks)
    if not np.all(growth <= 0):
        return None  # a hump that crosses within one grid step (or not settled): the sampled search refines it
    if crossing.any():
        t = _first_zero(m0, m1, m2, m3, crossing)
        i = int(np.argmin(t))
        return _Bracket(a, _followed(b, match, a.column), i, int(match[i]), float(t[i]), step)
    return _followed(b, match, a.column)


@dataclass
class _Midpoint:
    """The node halving an interval, to be followed to first."""

    node: _Node


def _halve(kernel: Kernel, a: _Node, b: _Node, h: float, step: float) -> _Midpoint | None:
    if b.index - a.index <= 1:
        return None
    index = (a.index + b.index) // 2
    found = kernel.nodes(np.array([h * index]), step)
    return None if found is None else _Midpoint(_Node.of(found, 0, index))


def _followed(b: _Node, match: np.ndarray, columns: np.ndarray) -> _Node:
    """Node b with each eigenvalue's q̄ = 0 column carried over the match."""
    column = np.empty_like(columns)
    column[match] = columns
    return _Node(b.index, b.q, b.mu, b.dmu, b.g, b.dg, column)


def _match(a: _Node, b: _Node, H: float) -> tuple[np.ndarray, np.ndarray]:
    """Each eigenvalue at a to one at b (one to one), by how far the pair is
    from μ_b = μ_a + H (μ_a' + μ_b')/2 (the trapezoid rule, exact to H³):
    the match (position at b of each) and the candidates (N, N) each could
    continue as: those within ``CLEAR_RATIO`` times the matched distance."""
    cost = np.abs(a.mu[:, None] + 0.5 * H * (a.dmu[:, None] + b.dmu[None, :]) - b.mu[None, :])
    match = cost.argmin(axis=1)
    if np.unique(match).size != match.size:
        from scipy.optimize import linear_sum_assignment

        match = linear_sum_assignment(cost)[1]
    best = cost[np.arange(match.size), match]
    candidate = cost <= CLEAR_RATIO * best[:, None]
    return match, candidate


#: The interpolation error is taken as this times |c₃| t²(1 − t)² (the cubic
#: term's size standing for the next one's, which vanishes with its slope at both nodes).
CUBIC_ERROR = 2.0
#: Where on [0, 1] the bound is sampled (with the ends).
_T = np.linspace(0.0, 1.0, 17)


def _cubic(g0, d0, g1, d1):
    """Power-basis coefficients in t ∈ [0, 1] of the cubic Hermite interpolant (d = H g')."""
    return g0, d0, 3 * (g1 - g0) - 2 * d0 - d1, 2 * (g0 - g1) + d0 + d1


def _upper(c0, c1, c2, c3) -> tuple[np.ndarray, np.ndarray]:
    """The largest value on [0, 1] of each cubic (1-D arrays of coefficients)
    plus its error bound, and where: the bound is sampled at ``_T``, plus the
    most it can exceed the samples between them (its curvature's bound times
    spacing²/8)."""
    t = _T[:, None]
    bound = ((c3 * t + c2) * t + c1) * t + c0 + CUBIC_ERROR * np.abs(c3) * (t * (1 - t)) ** 2
    best = bound.argmax(axis=0)
    curvature = 2 * np.abs(c2) + (6 + 2 * CUBIC_ERROR) * np.abs(c3)
    return bound[best, np.arange(best.size)] + curvature * (_T[1] - _T[0]) ** 2 / 8, _T[best]


def _narrow(c0, c1, c2, c3, steps: int) -> np.ndarray:
    """Whether each cubic's first crossing is known to within one grid step
    (the interval is ``steps`` steps): from where its upper bound first
    reaches zero to where its lower bound is positive for good."""
    t = np.linspace(0.0, 1.0, 8 * steps + 1)[:, None]
    p = ((c3 * t + c2) * t + c1) * t + c0
    error = CUBIC_ERROR * np.abs(c3) * (t * (1 - t)) ** 2
    first = np.argmax(p + error >= 0, axis=0)
    settled = t.size - np.argmax((p - error <= 0)[::-1], axis=0)  # past the last sample not surely positive
    return (settled - first + 1) <= 8


def _first_zero(c0, c1, c2, c3, which: np.ndarray) -> np.ndarray:
    """The first zero in [0, 1] of each cubic ``which`` marks (they start ≤ 0 and end > 0); inf for the others."""
    out = np.full(c0.shape, np.inf)
    for i in np.nonzero(which)[0]:
        roots = np.roots([c3[i], c2[i], c1[i], c0[i]])
        real = roots[(np.abs(roots.imag) <= 1e-9) & (roots.real >= -1e-12) & (roots.real <= 1 + 1e-12)].real
        out[i] = float(real.min()) if real.size else 0.5
    return out


def _root(kernel: Kernel, bracket: _Bracket, rtol: float) -> Crossing | None:
    """The crossing eigenvalue's zero: from its cubic's zero, one step with
    the cubic's slope, then secant steps on the eigenvalue (eigenvalues only,
    no slopes), until the secant's error estimate |g''/2g'| |e₁ e₀| is below
    rtol/16; then the verification on every eigenvalue at q̂(1 ∓ rtol/2)."""
    a, b = bracket.a, bracket.b
    H, t, i, j = b.q - a.q, bracket.t, bracket.i, bracket.j
    _, c1, c2, c3 = _cubic(a.g[i], H * a.dg[i], b.g[j], H * b.dg[j])
    # the complex eigenvalue's cubic Hermite and its slope at t
    h = (2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2)
    dh = (6 * t**2 - 6 * t, 3 * t**2 - 4 * t + 1, -6 * t**2 + 6 * t, 3 * t**2 - 2 * t)
    ends = (a.mu[i], H * a.dmu[i], b.mu[j], H * b.dmu[j])
    mu_0 = complex(sum(w * v for w, v in zip(h, ends, strict=True)))
    dmu = complex(sum(w * v for w, v in zip(dh, ends, strict=True))) / H
    slope = (c1 + (2 * c2 + 3 * c3 * t) * t) / H
    curvature = 4 * (abs(2 * c2) + abs(6 * c3)) / H**2  # |g''| bound over the bracket, 4 times over
    if not slope > 0:
        return None
    q_0 = a.q + t * H
    found = kernel.eigenvalues(q_0, mu_0)
    if found is None:
        return None
    mu_0, g_0 = found
    q_1 = q_0 - g_0 / slope
    for _ in range(NEWTON_STEPS):
        if not a.q <= q_1 <= b.q:
            return None
        found = kernel.eigenvalues(q_1, mu_0 + (q_1 - q_0) * dmu)
        if found is None:
            return None
        mu_1, g_1 = found
        if g_1 == g_0:
            return None
        dmu = (mu_1 - mu_0) / (q_1 - q_0)
        q_2 = q_1 - g_1 * (q_1 - q_0) / (g_1 - g_0)
        settled = curvature * abs((q_2 - q_1) * (q_2 - q_0)) / (2 * slope) <= rtol * q_2 / 16
        q_0, mu_0, g_0, q_1 = q_1, mu_1, g_1, q_2
        if settled:
            break
    else:
        return None
    q = q_1
    growth = kernel.largest_growth(np.array([q * (1 - rtol / 2), q * (1 + rtol / 2)]))
    if not (growth[0] <= 0 < growth[1]):
        return None
    return Crossing(q, complex(mu_0 + (q - q_0) * dmu), int(b.column[j]))
