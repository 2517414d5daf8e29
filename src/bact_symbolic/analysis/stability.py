"""Stability of real square matrices without eigenvalues, batched over any
leading axes: the characteristic polynomial and its Hurwitz determinants.

For a real n×n matrix A with det(sI − A) = sⁿ + a₁sⁿ⁻¹ + … + aₙ, every
eigenvalue lies in the open left half-plane if and only if a₁ … aₙ > 0 and
the Hurwitz determinants Δₙ₋₁, Δₙ₋₃, … > 0 (Liénard–Chipart). Along a path
A(q̄) that starts stable, stability is lost first where aₙ = det(−A) = ∏(−λᵢ)
or Δₙ₋₁ = ±∏ᵢ<ⱼ(λᵢ + λⱼ) (Orlando's formula) crosses zero: aₙ for a real
root through the origin (divergence), Δₙ₋₁ for a complex pair through the
imaginary axis (flutter). Both are polynomials in the entries of A, smooth
wherever A is, so a coarse scan of them brackets the first instability and
a polynomial through the samples locates it, without one eigenvalue problem
per sample.

The polynomial comes from the sums of principal minors for stacks of
``MINORS_FROM`` or more 4×4 matrices (``quartic_coefficients``: fewer
operations than matrix products there), from the Faddeev–LeVerrier
recursion (n − 1 matrix products) up to order ``RECURSION_ORDER``, and from
the eigenvalues above it
(the recursion loses the last coefficients' digits there: 1e-8 relative on
the 14-state closed loop of the shipped LQG example, against 1e-14 from the
eigenvalues), on A divided by a positive ``scale`` per matrix (which leaves
every sign unchanged and keeps the coefficients near one).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def characteristic_coefficients(A: np.ndarray, scale: ArrayLike | None = None) -> np.ndarray:
    """a₁ … aₙ of det(sI − A/scale), (..., n), for A (..., n, n) and a
    positive ``scale`` broadcasting with the leading axes (default 1)."""
    A = np.asarray(A, dtype=float)
    if scale is not None:
        A = A / np.asarray(scale, dtype=float)[..., None, None]
    n = A.shape[-1]
    if n > RECURSION_ORDER:
        return _from_eigenvalues(np.linalg.eigvals(A))
    if n == 4 and A.size >= 16 * MINORS_FROM:
        entries = np.moveaxis(A.reshape(-1, 4, 4), 0, -1)
        return np.stack(quartic_coefficients(np.ascontiguousarray(entries)), axis=-1).reshape(A.shape[:-1])
    coefficients = np.empty(A.shape[:-1])
    if n <= SMALL_ORDER:  # fewest numpy calls
        identity = np.eye(n)
        product = A  # A M_k, M_1 = I, M_k+1 = A M_k + a_k I
        for k in range(1, n + 1):
            a_k = np.einsum("...ii->...", product) * (-1.0 / k)
            coefficients[..., k - 1] = a_k
            if k < n:
                product = A @ (product + a_k[..., None, None] * identity)
        return coefficients
    diagonal = np.arange(n)
    product = A.copy()  # the same, a_k added on the diagonal in place (no n x n temporaries)
    for k in range(1, n + 1):
        a_k = np.trace(product, axis1=-2, axis2=-1) * (-1.0 / k)
        coefficients[..., k - 1] = a_k
        if k < n:
            product[..., diagonal, diagonal] += a_k[..., None]
            product = A @ product
    return coefficients


#: Up to this order the recursion builds a_k I (fewer calls); above it adds a_k on the diagonal in place.
SMALL_ORDER = 8
#: Above this order the coefficients come from the eigenvalues (see the module docstring).
RECURSION_ORDER = 10
#: From this many 4×4 matrices on, the coefficients come from the principal minors (fewer operations).
MINORS_FROM = 64


def quartic_coefficients(A: np.ndarray, sign: float = -1.0) -> list[np.ndarray]:
    """a₁ … a₄ of det(xI − A) for 4×4 matrices given entry by entry, A (4, 4, ...):
    sums of principal minors (the determinant by Laplace on rows 0, 1 and 2, 3).

    With ``sign`` = +1 every term is added instead (permanents, not
    determinants): for |A| these bound the sums of absolute terms, to which
    the rounding errors of the coefficients are proportional."""
    (a, b, c, d), (e, f, g, h), (i, j, k, m), (n, o, p, r) = A

    def pair(w, x, y, z):  # w x − y z
        return w * x + sign * (y * z)

    # 2×2 minors of rows 0, 1 and of rows 2, 3, by their columns
    top = {(0, 1): pair(a, f, b, e), (0, 2): pair(a, g, c, e), (0, 3): pair(a, h, d, e)}
    top |= {(1, 2): pair(b, g, c, f), (1, 3): pair(b, h, d, f), (2, 3): pair(c, h, d, g)}
    low = {(0, 1): pair(i, o, j, n), (0, 2): pair(i, p, k, n), (0, 3): pair(i, r, m, n)}
    low |= {(1, 2): pair(j, p, k, o), (1, 3): pair(j, r, m, o), (2, 3): pair(k, r, m, p)}
    determinant = (
        top[0, 1] * low[2, 3]
        + top[0, 3] * low[1, 2]
        + top[1, 2] * low[0, 3]
        + top[2, 3] * low[0, 1]
        + sign * (top[0, 2] * low[1, 3] + top[1, 3] * low[0, 2])
    )
    minors2 = top[0, 1] + low[2, 3] + pair(a, k, c, i) + pair(a, r, d, n) + pair(f, k, g, j) + pair(f, r, h, o)
    lower = low[2, 3]  # k r − m p
    minors3 = (
        (k + r) * top[0, 1]  # rows and columns 0, 1, 2 and 0, 1, 3: their first terms
        + c * pair(e, j, f, i)
        + d * pair(e, o, f, n)
        + a * lower
        + d * pair(i, p, k, n)
        + f * lower
        + h * pair(j, p, k, o)
        + sign * (g * pair(a, j, b, i) + h * pair(a, o, b, n) + c * pair(i, r, m, n) + g * pair(j, r, m, o))
    )
    return [sign * (a + f + k + r), minors2, sign * minors3, determinant]


def _from_eigenvalues(values: np.ndarray) -> np.ndarray:
    """a₁ … aₙ of ∏(s − λᵢ) for eigenvalues (..., n) of real matrices (the product expanded root by root)."""
    n = values.shape[-1]
    product = np.zeros((*values.shape[:-1], n + 1), dtype=complex)
    product[..., 0] = 1.0
    for i in range(n):
        product[..., 1 : i + 2] -= values[..., i, None] * product[..., : i + 1]
    return product[..., 1:].real.copy()


def hurwitz_determinant(a: np.ndarray, order: int) -> np.ndarray:
    """The Hurwitz determinant Δ_order of the monic polynomial with
    coefficients ``a`` (..., n) = a₁ … aₙ; Δ₀ = 1."""
    n = a.shape[-1]
    if order == 0:
        return np.ones(a.shape[:-1])

    def c(k: int):
        return a[..., k - 1] if 1 <= k <= n else (1.0 if k == 0 else 0.0)

    if order == 1:
        return a[..., 0].copy()
    if order == 2:
        return c(1) * c(2) - c(3)
    if order == 3:
        return c(3) * (c(1) * c(2) - c(3)) - c(1) * (c(1) * c(4) - c(5))
    H = np.zeros((*a.shape[:-1], order, order))
    for i in range(order):
        for j in range(order):
            k = 2 * (j + 1) - (i + 1)
            if 0 <= k <= n:
                H[..., i, j] = c(k)
    return np.linalg.det(H)


def stability_margins(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For coefficients ``a`` (..., n): (stable, Δₙ₋₁, aₙ).

    ``stable`` is the Liénard–Chipart test (all roots in the open left
    half-plane); Δₙ₋₁ and aₙ are the two functions whose zeros bound the
    stable region (see the module docstring)."""
    n = a.shape[-1]
    if n > HURWITZ_ORDER:
        return routh_margins(a)
    stable = np.all(a > 0, axis=-1)
    last = hurwitz_determinant(a, n - 1)
    for order in range(n - 1, 1, -2):  # Δ₁ = a₁ is checked already
        stable &= (last if order == n - 1 else hurwitz_determinant(a, order)) > 0
    return stable, last, a[..., n - 1].copy()


#: Above this order ``stability_margins`` uses the Routh array (the determinants cost O(n⁴) there).
HURWITZ_ORDER = 6


def routh_margins(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``stability_margins`` by the Routh array, O(n²) operations on the
    batch instead of determinants (for large n): the first column f₁ … fₙ₋₁
    of the array is Δ₁, Δ₂/Δ₁, …, Δₙ₋₁/Δₙ₋₂, so the test is f₁ … fₙ₋₁ > 0
    and aₙ > 0, and Δₙ₋₁ = f₁ ⋯ fₙ₋₁. Where a pivot vanishes (only past a
    loss of stability) Δₙ₋₁ is not finite and the row counts as unstable."""
    a = np.asarray(a, dtype=float)
    n = a.shape[-1]
    c = np.concatenate([np.ones((*a.shape[:-1], 1)), a, np.zeros((*a.shape[:-1], 2))], axis=-1)
    width = n // 2 + 1
    above, row = c[..., 0 : 2 * width : 2], c[..., 1 : 2 * width + 1 : 2]
    stable = a[..., n - 1] > 0
    last = np.ones(a.shape[:-1])
    with np.errstate(all="ignore"):
        for _ in range(n - 1):
            pivot = row[..., :1]
            stable &= pivot[..., 0] > 0
            last = last * pivot[..., 0]
            below = np.zeros_like(row)
            below[..., :-1] = above[..., 1:] - (above[..., :1] / pivot) * row[..., 1:]
            above, row = row, below
    stable &= np.isfinite(last)
    return stable, last, a[..., n - 1].copy()


#: Eigenvalues within this distance (1/s) of one another whose mean lies within the marginal band
#: of the boundary are one defective eigenvalue on it, split by rounding (``on_boundary``), at least;
#: and at most ``SPLIT_ROUNDINGS`` √eps times the scale of the eigenvalues.
DEFECTIVE_SPREAD = 1e-6
SPLIT_ROUNDINGS = 16.0


def on_boundary(values: ArrayLike, marginal: float, scale: float | None = None) -> np.ndarray:
    """Which eigenvalues (1/s, s-plane; each row of the last axis those of one matrix) lie on the
    stability boundary as the analyses count it: within ``marginal`` (1/s) of it, or in a cluster
    within the split spread of one another (single linkage) whose mean is within ``marginal`` of
    it. That is a defective eigenvalue on the boundary (a Jordan chain, integrators in series),
    which rounding splits into k members on a circle of radius up to about √(eps ‖A‖ c) around
    it for k = 2 (c, the chain's coupling, at most ‖A‖), while their mean keeps the accuracy of a
    simple eigenvalue (found on a machine that split a chain at s = 0 into ±1.25e-9 1/s, past a
    band of 1e-9: the loop was called unstable there, and marginally stable on another machine;
    and by review, a chain of gain 1 split at ±1e-6). The spread is ``SPLIT_ROUNDINGS`` √eps
    times ``scale`` (1/s: the row's largest finite |eigenvalue| by default; π/dt for a digital
    loop's, whose z-plane split of √eps is √eps/dt in s), and at least ``DEFECTIVE_SPREAD``."""
    s = np.asarray(values, dtype=complex)
    with np.errstate(invalid="ignore"):
        on = np.abs(s.real) <= marginal
    if s.size == 0:
        return on
    rows = s.reshape(-1, s.shape[-1]) if s.ndim else s.reshape(1, 1)
    flags = on.reshape(rows.shape)
    finite = np.isfinite(rows)
    size = np.where(finite, np.abs(rows), 0.0).max(axis=1) if scale is None else np.full(rows.shape[0], float(scale))
    spread = _spread(size)
    with np.errstate(invalid="ignore"):
        candidates = finite & (np.abs(rows.real) <= spread[:, None]) & ~flags
    for r in np.flatnonzero(candidates.any(axis=1)):
        index = np.flatnonzero(candidates[r] | (flags[r] & finite[r]))
        if index.size < 2:
            continue
        members = rows[r, index]
        close = np.abs(members[:, None] - members[None, :]) <= spread[r]
        label = np.arange(index.size)
        for _ in range(index.size):  # each member takes the least label among its neighbours, to a fixed point
            new = np.where(close, label[None, :], index.size).min(axis=1)
            if np.array_equal(new, label):
                break
            label = new
        for k in np.unique(label):
            members = index[label == k]
            if members.size > 1 and abs(float(rows[r, members].real.mean())) <= marginal:
                flags[r, members] = True
    return flags.reshape(on.shape)


def split_spread(values: ArrayLike, scale: float | None = None) -> float:
    """The spread within which ``on_boundary`` takes eigenvalues ``values`` (1/s, one matrix's)
    as the members of one split pole, with its ``scale``."""
    s = np.asarray(values, dtype=complex).reshape(-1)
    size = float(np.abs(s[np.isfinite(s)]).max(initial=0.0)) if scale is None else float(scale)
    return float(_spread(np.array(size)))


def split_members(values: ArrayLike, marginal: float, scale: float | None = None) -> np.ndarray:
    """The members of split multiple poles on the boundary (``on_boundary``) that rounding put past
    the marginal band: the poles a growth rate leaves out (each row of the last axis one matrix's)."""
    s = np.asarray(values, dtype=complex)
    with np.errstate(invalid="ignore"):
        return on_boundary(s, marginal, scale) & (np.abs(s.real) > marginal)


def _spread(size: np.ndarray) -> np.ndarray:
    """``on_boundary``'s spread (1/s) for eigenvalues of scale ``size`` (1/s)."""
    return np.maximum(DEFECTIVE_SPREAD, SPLIT_ROUNDINGS * np.sqrt(np.finfo(float).eps) * size)
