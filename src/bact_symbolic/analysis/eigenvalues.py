"""Eigenvalues of large stacks of real 4×4 matrices, faster than LAPACK's one call per matrix.

A pitch-and-plunge block is 4×4, and a Monte Carlo flutter study asks for
its eigenvalues at a few points of every sample: tens of thousands of
matrices, where ``numpy.linalg.eigvals`` spends about 4 µs on each. For a
stack of them this module takes the characteristic polynomial
(``stability.quartic_coefficients``, of A over its largest entry, with x
scaled so that the roots are of size one) and factors it into two real
quadratics through the largest root u of Ferrari's resolvent cubic (closed
form, polished by Newton steps):

    y⁴ + p y² + q y + r = (y² + √u y + α)(y² − √u y + β),
    u³ + 2p u² + (p² − 4r) u − q² = 0,  α, β = (p + u)/2 ∓ q/(2√u),

with x = y − a₁/4 (for small u, α and β are the roots of
z² − (p + u) z + r instead, with β − α of the sign of q: no division by
√u). Where both quadratics have complex roots (two complex pairs, the
usual pitch and plunge pair of a wing), each upper root takes Newton steps
on the quartic. The roots are kept where the last step has converged, they
reproduce the polynomial's coefficients, they stay apart and off the real
axis, and a first-order bound of their error from the coefficients'
rounding (the same sums of principal minors with every term added, on |A|)
is at most ``ACCURACY`` of the largest root; they are then exact conjugate
pairs, upper member first, like LAPACK's. Every other matrix (a real or
nearly real root, roots that nearly meet, an ill-conditioned one,
non-finite entries) goes to LAPACK, as do stacks of other orders and small
stacks, where the closed form does not pay. ``eigenpairs`` adds the
eigenvectors, as cofactors of A − λI.
"""

from __future__ import annotations

import numpy as np

from bact_symbolic.analysis.stability import quartic_coefficients

#: Below this many 4×4 matrices, LAPACK alone is faster.
CLOSED_FORM_FROM = 64
#: The roots (scaled to size one) must reproduce the polynomial's coefficients to this.
COEFFICIENT_TOLERANCE = 1e-11
#: Roots scaled to size one must be this far apart, and this far off the real axis.
SEPARATION = 1e-5
#: Roots are kept where their error from the coefficients' rounding is at most this (roots of size one).
ACCURACY = 1e-12
#: The coefficients' rounding error, relative to the sums of absolute terms (a few roundings per term).
ROUNDING = 8 * np.finfo(float).eps
#: Newton steps of each root on the quartic; the last must be at most ``CONVERGED`` (roots of size one).
NEWTON_STEPS = 2
CONVERGED = 1e-13
#: Below this u (roots of size one), α and β come from their sum and product, not from q/√u.
SMALL_RESOLVENT = 1e-4


def eigenvalues(A: np.ndarray) -> np.ndarray:
    """Eigenvalues (..., n) of real matrices A (..., n, n), in no particular order
    (conjugate pairs adjacent, upper member first); complex where the closed
    form takes a matrix (it takes only complex pairs), else LAPACK's (real
    where every root is, as ``numpy.linalg.eigvals`` gives them). Matrices
    with non-finite entries give LAPACK's error, as ``numpy.linalg.eigvals``
    does."""
    A = np.asarray(A, dtype=float)
    count = int(np.prod(A.shape[:-2], dtype=int))
    if A.shape[-1] != 4 or A.shape[-2] != 4 or count < CLOSED_FORM_FROM:
        return np.linalg.eigvals(A)
    flat = A.reshape(count, 4, 4)
    values, ok = _two_pairs(flat)
    if not ok.any():  # LAPACK's for the whole stack, real where every root is
        return np.linalg.eigvals(A)
    if not ok.all():
        values[~ok] = np.linalg.eigvals(flat[~ok])
    return values.reshape(*A.shape[:-1])


def eigenpairs(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (k, n) and unit right eigenvectors (k, n, n), column j for
    value j, of real matrices A (k, n, n), as ``numpy.linalg.eig`` gives them
    up to each vector's phase; for a stack of 4×4 matrices with two separated
    complex pairs, the eigenvectors are the cofactors of A − λI (its null
    vector, λ simple)."""
    A = np.asarray(A, dtype=float)
    if A.ndim != 3 or A.shape[-2:] != (4, 4) or A.shape[0] < CLOSED_FORM_FROM:
        return np.linalg.eig(A)
    values, ok = _two_pairs(A)
    if not ok.any():
        return np.linalg.eig(A)
    every = bool(ok.all())
    upper = _null_vectors(A if every else A[ok], values[:, ::2] if every else values[ok][:, ::2])  # (r, 4, 2)
    pairs = np.stack([upper[..., 0], upper[..., 0].conj(), upper[..., 1], upper[..., 1].conj()], axis=-1)
    if every:
        return values, pairs
    vectors = np.empty(A.shape, dtype=complex)
    vectors[ok] = pairs
    values[~ok], vectors[~ok] = np.linalg.eig(A[~ok])
    return values, vectors


def _null_vectors(A: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Unit null vectors (r, 4, m) of A − λI for A (r, 4, 4) and simple eigenvalues λ (r, m):
    of the four cofactor vectors (each the generalized cross product of
    three rows of (A − λI) over A's largest entry), the longest."""
    with np.errstate(all="ignore"):
        scale = np.abs(A).max(axis=(-2, -1))
        scale = np.where(scale > 0, scale, 1.0)
        entries = np.ascontiguousarray(np.moveaxis(A, 0, -1)) / scale  # (4, 4, r), entries of size one
        found = []
        for column in range(values.shape[1]):
            value = values[:, column] / scale
            B = [[entries[i, j] - value if i == j else entries[i, j] for j in range(4)] for i in range(4)]
            best = best_length = None
            for deleted in range(4):
                u, v, w = (B[i] for i in range(4) if i != deleted)
                minor = {(a, b): v[a] * w[b] - v[b] * w[a] for a in range(4) for b in range(a + 1, 4)}
                x = [
                    u[1] * minor[2, 3] - u[2] * minor[1, 3] + u[3] * minor[1, 2],
                    u[2] * minor[0, 3] - u[0] * minor[2, 3] - u[3] * minor[0, 2],
                    u[0] * minor[1, 3] - u[1] * minor[0, 3] + u[3] * minor[0, 1],
                    u[1] * minor[0, 2] - u[0] * minor[1, 2] - u[2] * minor[0, 1],
                ]
                length = sum(c.real * c.real + c.imag * c.imag for c in x)  # squared
                if best is None:
                    best, best_length = x, length
                else:
                    longer = length > best_length
                    best = [np.where(longer, c, b) for c, b in zip(x, best, strict=True)]
                    best_length = np.where(longer, length, best_length)
            found.append(np.stack(best, axis=-1) / np.sqrt(best_length)[:, None])
    return np.stack(found, axis=-1)


def _two_pairs(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The eigenvalues (k, 4) of A (k, 4, 4) where they are two separated complex
    pairs, and where that holds (k,); other rows hold NaN."""
    with np.errstate(all="ignore"):
        entries = np.ascontiguousarray(np.moveaxis(A, 0, -1))  # (4, 4, k): each entry a vector
        scale = np.abs(entries).max(axis=(0, 1))  # NaN or inf where an entry is not finite
        finite = np.isfinite(scale) & (scale > 0)
        scale = np.where(finite, scale, 1.0)
        entries = entries / scale
        a = quartic_coefficients(entries)
        bounds = quartic_coefficients(np.abs(entries), sign=1.0)  # the coefficients' rounding scales
        # roots of size one: x = ρ z with ρ = max |aₖ|^(1/k) (every root is within 2ρ)
        size = np.maximum(
            np.maximum(np.abs(a[0]), np.sqrt(np.abs(a[1]))),
            np.maximum(np.cbrt(np.abs(a[2])), np.sqrt(np.sqrt(np.abs(a[3])))),
        )
        size = np.where(np.isfinite(size) & (size > 0), size, 1.0)
        size2 = size * size  # (x**3 is pow(); products are faster)
        powers = (size, size2, size2 * size, size2 * size2)
        a1, a2, a3, a4 = (a[k] / powers[k] for k in range(4))
        bounds = [bounds[k] / powers[k] for k in range(4)]
        # the depressed quartic y⁴ + p y² + q y + r, x = y − a₁/4
        shift = a1 / 4
        shift2 = shift * shift
        p = a2 - 6 * shift2
        q = a3 - 2 * a2 * shift + 8 * shift2 * shift
        r = a4 - a3 * shift + a2 * shift2 - 3 * shift2 * shift2
        u = _largest_root(2 * p, p * p - 4 * r, -(q * q))
        s = np.sqrt(u)
        mean = (p + u) / 2
        half = np.where(u < SMALL_RESOLVENT, np.sign(q) * np.sqrt(np.maximum(mean * mean - r, 0.0)), q / (2 * s))
        alpha, beta = mean - half, mean + half
        # the upper roots of y² ± s y + c: ∓s/2 + i √(c − s²/4), complex where c > s²/4
        first = (-shift - s / 2) + 1j * np.sqrt(alpha - u / 4)
        second = (-shift + s / 2) + 1j * np.sqrt(beta - u / 4)
        for _ in range(NEWTON_STEPS):
            step_first, step_second = _newton_step(first, a1, a2, a3, a4), _newton_step(second, a1, a2, a3, a4)
            first, second = first - step_first, second - step_second
        b1, c1 = -2 * first.real, first.real**2 + first.imag**2
        b2, c2 = -2 * second.real, second.real**2 + second.imag**2
        residual = np.max(
            [
                np.abs(b1 + b2 - a1),
                np.abs(c1 + c2 + b1 * b2 - a2),
                np.abs(b1 * c2 + b2 * c1 - a3),
                np.abs(c1 * c2 - a4),
            ],
            axis=0,
        )
        # first-order error of each root from the coefficients' rounding: δp(λ)/p'(λ)
        sensitivity = [
            _rounding(x, bounds) / (2 * x.imag * np.abs(x - y) * np.abs(x - y.conj()))
            for x, y in ((first, second), (second, first))
        ]
        first, second = first * size * scale, second * size * scale  # (an overflow is not finite: refused)
        ok = (
            finite
            & (np.maximum(np.abs(step_first), np.abs(step_second)) <= CONVERGED)
            & (residual <= COEFFICIENT_TOLERANCE)
            & (np.maximum(*sensitivity) <= ACCURACY)
            & (u > 0)
            & (alpha > u / 4)
            & (beta > u / 4)
            & (first.imag > SEPARATION * size * scale)
            & (second.imag > SEPARATION * size * scale)
            & (np.abs(first - second) > SEPARATION * size * scale)
            & np.isfinite(first)
            & np.isfinite(second)
        )
    values = np.stack([first, first.conj(), second, second.conj()], axis=-1)
    values[~ok] = complex(np.nan, np.nan)
    return values, ok


def _rounding(x: np.ndarray, bounds) -> np.ndarray:
    """A bound on |δp(x)| when each coefficient aₖ is off by ``ROUNDING`` times its bound bₖ."""
    size = np.abs(x)
    return ROUNDING * (((bounds[0] * size + bounds[1]) * size + bounds[2]) * size + bounds[3])


def _newton_step(x: np.ndarray, a1, a2, a3, a4) -> np.ndarray:
    """p(x)/p'(x) for p = x⁴ + a₁x³ + a₂x² + a₃x + a₄."""
    value = (((x + a1) * x + a2) * x + a3) * x + a4
    slope = ((4 * x + 3 * a1) * x + 2 * a2) * x + a3
    return value / slope


def _largest_root(b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The largest root of u³ + b u² + c u + d where its three roots are real
    (trigonometric form, then Newton steps); NaN where they are not (the
    resolvent of a quartic with two complex pairs has three real roots)."""
    shift = b / 3
    P = c - b * shift
    Q = (2 * shift * shift - c) * shift + d  # t³ + P t + Q, u = t − b/3
    radius = np.sqrt(-P / 3)  # NaN where P > 0: one real root
    cosine = -Q / (2 * radius * radius * radius)
    u = np.where(np.abs(cosine) <= 1, 2 * radius * np.cos(np.arccos(cosine) / 3), np.nan) - shift
    for _ in range(2):  # Newton steps on the cubic
        value = ((u + b) * u + c) * u + d
        slope = (3 * u + 2 * b) * u + c
        u = u - value / slope
    return u
