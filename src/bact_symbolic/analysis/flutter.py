"""Flutter and divergence: the lowest dynamic pressure at which the wing
becomes unstable, the flutter boundary over speed, and the data of V-g/V-f
and root-locus diagrams.

The analyses use the aeroelastic block of the generated model
(``model.aeroelastic_matrix``, states ``model.aeroelastic_states``: the
wing's, and any that couple to it such as circulatory lags). The other
states (actuators, Eq 23; turbulence filter, Eq 24; command delays) drive the
block but are not driven by it, and their dynamics do not depend on q̄: the
generated model checked that the complete A is block triangular, so they
cannot flutter. Eigenvalues are in rad/s; modes are named after the
in-vacuo mode (q̄ = 0) they continue, by the coordinate that holds most of the
mode's kinetic energy (``model.coordinate_labels``: "plunge", "pitch", ...)
or, for a real root of a state that is not a coordinate, after that state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from bact_symbolic.analysis import modal
from bact_symbolic.errors import InputError
from bact_symbolic.model import Model, check_condition

#: Kinds of the first instability.
KINDS = ("flutter", "divergence", "mass-singularity", "none")


@dataclass(frozen=True)
class FlutterPoint:
    """The first instability at one speed.

    ``kind`` is "flutter" (a complex pair crosses, ``frequency_hz`` > 0),
    "divergence" (a real root crosses zero, frequency 0), "mass-singularity"
    (at very low speed the quasi-steady apparent mass, ∝ q̄/U², cancels the
    structural mass and a root passes through infinity: the model is not
    valid there) or "none" (stable up to ``q_max_psf``; q̄ and frequency NaN).
    ``mode`` names the in-vacuo mode that goes unstable.
    """

    velocity_fps: float
    q_psf: float
    frequency_hz: float
    kind: str
    mode: str
    eigenvalue: complex
    q_max_psf: float

    def as_dict(self) -> dict:
        return {
            "velocity_fps": self.velocity_fps,
            "q_psf": _finite_or_none(self.q_psf),
            "frequency_hz": _finite_or_none(self.frequency_hz),
            "kind": self.kind,
            "mode": self.mode,
            "eigenvalue": [_finite_or_none(self.eigenvalue.real), _finite_or_none(self.eigenvalue.imag)],
            "q_max_psf": self.q_max_psf,
        }


@dataclass(frozen=True)
class FlutterBoundary:
    """First instability at each speed (arrays over ``velocity_fps``)."""

    velocity_fps: np.ndarray
    q_psf: np.ndarray
    frequency_hz: np.ndarray
    kind: tuple[str, ...]
    mode: tuple[str, ...]
    points: tuple[FlutterPoint, ...] = field(repr=False)


@dataclass(frozen=True)
class VgData:
    """Tracked modes against q̄ at one speed: the data of a V-g/V-f diagram.

    Arrays are (n_q, n_modes), one column per mode (the upper-half-plane
    member of each pair, followed by continuity): ``frequency_hz`` is
    |Im λ|/2π, ``damping_ratio`` is −Re λ/|λ| (negative: unstable)."""

    velocity_fps: float
    q_psf: np.ndarray
    modes: tuple[str, ...]
    eigenvalues: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray


@dataclass(frozen=True)
class RootLocusData:
    """All wing eigenvalues (rad/s) against q̄, (n_q, n_states), tracked by continuity."""

    velocity_fps: float
    q_psf: np.ndarray
    modes: tuple[str, ...]
    eigenvalues: np.ndarray


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def wing_matrix(model: Model, q_psf, velocity_fps) -> np.ndarray:
    """The aeroelastic block's state matrix, batched over q̄ (psf) and U (fps)."""
    return model.aeroelastic_matrix(q_psf, velocity_fps)


def growth_rate(model: Model, q_psf, velocity_fps) -> np.ndarray:
    """Largest real part of the wing eigenvalues (1/s), batched over q̄."""
    return np.linalg.eigvals(wing_matrix(model, q_psf, velocity_fps)).real.max(axis=-1)


def track_modes(eigenvalues: np.ndarray, progress: bool = False) -> np.ndarray:
    """Reorder each row of ``eigenvalues`` (n_steps, n) so that each column
    follows one root by continuity.

    Row k+1 is matched to a linear prediction from rows k−1, k (the previous
    row alone at the start) by the Hungarian algorithm on the distance, so the
    order LAPACK happens to return and mode crossings do not switch modes."""
    from bact_symbolic.analysis.solvers import assignment

    values = np.array(eigenvalues, dtype=complex)
    if values.ndim != 2:
        raise InputError(f"eigenvalues must be (n_steps, n), got shape {values.shape}")
    steps = range(1, values.shape[0])
    if progress:
        from tqdm import tqdm

        steps = tqdm(steps, desc="tracking modes", unit="step", leave=False)
    n = values.shape[1]
    for k in steps:
        predicted = values[k - 1] if k == 1 else 2 * values[k - 1] - values[k - 2]
        cost = np.abs(predicted[:, None] - values[k][None, :])
        columns = cost.argmin(axis=1)
        # each root's nearest candidate distinct: that is the optimal assignment already
        if np.unique(columns).size != n:
            columns = assignment(cost)
        values[k] = values[k][columns]
    return values


def mode_names(model: Model, velocity_fps: float) -> tuple[np.ndarray, tuple[str, ...]]:
    """The in-vacuo (q̄ = 0) eigenvalues of the aeroelastic block and a name for
    each: the coordinate with the largest kinetic energy M_ii |q̇_i|² in its
    eigenvector, or the state with the largest share of a real root that moves
    no coordinate (a lag state)."""
    A = wing_matrix(model, 0.0, velocity_fps)
    values, vectors = np.linalg.eig(A)
    states = model.aeroelastic_states
    coordinates = model.coordinate_names
    rates = [states.index(f"{c}_dot") for c in coordinates]
    mass = np.diag(model.second_order(0.0, velocity_fps)["M_s"])
    energy = mass[:, None] * np.abs(vectors[rates, :]) ** 2
    labels = model.coordinate_labels
    names = []
    for k in range(values.size):
        share = energy[:, k].sum() / max(np.sum(np.abs(vectors[:, k]) ** 2), 1e-300)
        if share > 1e-6:
            names.append(labels.get(coordinates[int(np.argmax(energy[:, k]))], coordinates[0]))
        else:
            names.append(states[int(np.argmax(np.abs(vectors[:, k])))])
    # Two distinct pairs named alike: number them by frequency.
    for name in set(names):
        members = [i for i, other in enumerate(names) if other == name]
        pairs = sorted({round(abs(values[i].imag), 9) for i in members})
        if len(pairs) > 1:
            for i in members:
                names[i] = f"{name} {pairs.index(round(abs(values[i].imag), 9)) + 1}"
    return values, tuple(names)


#: Tracking runs on at least this many steps from q̄ = 0, whatever grid is asked for.
TRACKING_STEPS = 400


def _tracked(model: Model, q_psf: np.ndarray, velocity_fps: float, progress: bool = False):
    """Wing eigenvalues at increasing q̄ (psf), tracked from q̄ = 0, with the
    names of the columns and the q̄ = 0 eigenvalues. Tracking runs on the asked q̄ merged with a fine
    uniform grid from 0, so a coarse or late-starting grid does not switch modes."""
    start, names = mode_names(model, velocity_fps)
    fine = np.linspace(0.0, q_psf[-1], TRACKING_STEPS + 1)[1:]
    grid = np.union1d(q_psf[q_psf > 0], fine)
    rows = np.concatenate([start[None, :], np.linalg.eigvals(wing_matrix(model, grid, velocity_fps))], axis=0)
    tracked = track_modes(rows, progress)
    # row 0 is q = 0; the asked q̄ are found in the merged grid
    index = np.where(q_psf > 0, np.searchsorted(grid, q_psf) + 1, 0)
    return tracked[index], names, start


def _check_q_grid(q_psf) -> np.ndarray:
    q = check_condition("q_psf", q_psf, allow_zero=True)
    if q.ndim != 1 or q.size < 2:
        raise InputError(f"q_psf must be a 1-D array of at least 2 values, got shape {q.shape}")
    if np.any(np.diff(q) <= 0):
        raise InputError("q_psf must be strictly increasing")
    return q


def vg_data(model: Model, q_psf, velocity_fps: float = 400.0, progress: bool = False) -> VgData:
    """Damping ratio and frequency of each wing mode against q̄ (psf) at one speed (fps)."""
    q = _check_q_grid(q_psf)
    velocity = float(check_condition("velocity_fps", velocity_fps))
    values, names, start = _tracked(model, q, velocity, progress)
    keep = np.nonzero(start.imag >= 0)[0]
    keep = keep[np.argsort(np.abs(start[keep]))]
    eig = values[:, keep]
    return VgData(
        velocity_fps=velocity,
        q_psf=q,
        modes=tuple(names[i] for i in keep),
        eigenvalues=eig,
        frequency_hz=modal.frequency_hz(eig),
        damping_ratio=modal.damping_ratio(eig),
    )


def root_locus_data(model: Model, q_psf, velocity_fps: float = 400.0, progress: bool = False) -> RootLocusData:
    """All wing eigenvalues (rad/s) against q̄ (psf) at one speed (fps), tracked by continuity."""
    q = _check_q_grid(q_psf)
    velocity = float(check_condition("velocity_fps", velocity_fps))
    values, names, _ = _tracked(model, q, velocity, progress)
    return RootLocusData(velocity_fps=velocity, q_psf=q, modes=names, eigenvalues=values)


def first_crossing(growth: Callable[[np.ndarray], np.ndarray], q_grid: np.ndarray, rtol: float = 1e-6) -> float | None:
    """The lowest q in the range of ``q_grid`` at which ``growth`` (vectorized)
    goes from ≤ 0 to > 0, or None.

    The coarse grid is scanned for the first positive sample; every local
    maximum of the samples before it is refined (bounded maximization), so a
    hump that crosses zero between samples and turns back is caught, while one
    that only touches zero is not a crossing. The bracket is then refined
    with Brent's method to a relative tolerance ``rtol``."""
    from bact_symbolic.analysis.solvers import bounded_minimum, brent_root

    q = np.asarray(q_grid, dtype=float)
    values = np.asarray(growth(q), dtype=float)

    def scalar(x: float) -> float:
        return float(np.asarray(growth(np.array([x])))[0])

    if values[0] > 0:
        raise InputError(f"already unstable at the start of the range, q = {q[0]:g} psf")
    positive = np.nonzero(values > 0)[0]
    end = int(positive[0]) if positive.size else q.size - 1
    bracket = (float(q[end - 1]), float(q[end])) if positive.size else None
    for j in range(1, end):
        if values[j] >= values[j - 1] and values[j] >= values[j + 1]:
            peak = bounded_minimum(lambda x: -scalar(x), q[j - 1], q[j + 1], xatol=rtol * max(abs(q[j]), 1e-12))
            if -peak.fun > 0:
                bracket = (float(q[j - 1]), float(peak.x))
                break
    if bracket is None:
        return None
    return brent_root(scalar, *bracket, xtol=1e-12, rtol=rtol, maxiter=200)


def _mass_singularity(model: Model, q: np.ndarray, velocity_fps: float, rtol: float) -> float | None:
    """Lowest q̄ on the grid's range where det(M_s − M_a) changes sign, or None."""
    from bact_symbolic.analysis.solvers import brent_root

    def determinant(x):
        e = model.second_order(x, velocity_fps)
        return np.linalg.det(e["M_s"] - e["M_a"])

    values = determinant(q)
    change = np.nonzero(np.sign(values[1:]) != np.sign(values[:-1]))[0]
    if not change.size:
        return None
    k = int(change[0])
    return brent_root(lambda x: float(determinant(x)), q[k], q[k + 1], xtol=1e-12, rtol=rtol)


def flutter_point(
    model: Model,
    velocity_fps: float = 400.0,
    q_max_psf: float = 1000.0,
    points: int = 201,
    rtol: float = 1e-6,
) -> FlutterPoint:
    """The first instability at one speed (fps): the lowest q̄ (psf) in
    [0, ``q_max_psf``] at which a wing eigenvalue enters the right half-plane.

    q̄ is scanned on ``points`` samples for the first bracket (see
    ``first_crossing``) and refined with Brent's method on the largest real
    part to a relative tolerance ``rtol``. The unstable mode is followed from
    q̄ = 0 by continuity to name it."""
    velocity = float(check_condition("velocity_fps", velocity_fps))
    q_max = float(check_condition("q_max_psf", q_max_psf))
    if int(points) != points or points < 3:
        raise InputError(f"points must be an integer of at least 3, got {points!r}")
    if not 4 * np.finfo(float).eps <= rtol < 1:
        raise InputError(f"rtol must be in [4 eps, 1), got {rtol!r}")
    grid = np.linspace(0.0, q_max, int(points))

    def growth(q: np.ndarray) -> np.ndarray:  # the model caches its coefficients at this speed
        return np.linalg.eigvals(model.aeroelastic_matrix(q, velocity)).real.max(axis=-1)

    crossing = first_crossing(growth, grid, rtol)
    singular = _mass_singularity(model, grid, velocity, rtol)
    if singular is not None and (crossing is None or singular <= crossing * (1 + 10 * rtol)):
        return FlutterPoint(velocity, singular, math.nan, "mass-singularity", "-", complex(math.inf, 0.0), q_max)
    if crossing is None:
        return FlutterPoint(velocity, math.nan, math.nan, "none", "-", complex(math.nan, math.nan), q_max)
    # Follow the modes from q = 0 to the crossing to name the unstable one.
    values, names, _ = _tracked(model, np.array([crossing]), velocity)
    last = values[-1]
    scale = np.abs(last).max()
    index = int(np.argmax(last.real + 1e-12 * scale * np.sign(last.imag)))  # the upper member of a pair
    eigenvalue = complex(last[index])
    divergence = abs(eigenvalue.imag) <= 1e-9 * scale
    frequency_hz = 0.0 if divergence else float(modal.frequency_hz(eigenvalue))
    kind = "divergence" if divergence else "flutter"
    return FlutterPoint(velocity, crossing, frequency_hz, kind, names[index], eigenvalue, q_max)


def flutter_boundary(
    model: Model,
    velocities_fps: Sequence[float] | np.ndarray,
    q_max_psf: float = 1000.0,
    points: int = 201,
    rtol: float = 1e-6,
    progress: bool = False,
) -> FlutterBoundary:
    """``flutter_point`` at each speed (fps); ``progress`` shows a bar on stderr."""
    velocities = check_condition("velocities_fps", velocities_fps).reshape(-1)
    if velocities.size == 0:
        raise InputError("velocities_fps must hold at least one speed")
    iterator = velocities
    if progress:
        from tqdm import tqdm

        iterator = tqdm(velocities, desc="flutter boundary", unit="speed")
    found = tuple(flutter_point(model, float(v), q_max_psf, points, rtol) for v in iterator)
    return FlutterBoundary(
        velocity_fps=velocities,
        q_psf=np.array([p.q_psf for p in found]),
        frequency_hz=np.array([p.frequency_hz for p in found]),
        kind=tuple(p.kind for p in found),
        mode=tuple(p.mode for p in found),
        points=found,
    )
