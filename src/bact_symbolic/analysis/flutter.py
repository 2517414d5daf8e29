"""Flutter and divergence: the lowest dynamic pressure at which the wing
becomes unstable, the flutter boundary over speed, batches of parameter
samples, and the data of V-g/V-f and root-locus diagrams.

The analyses use the aeroelastic block (``model.aeroelastic_matrix``,
states ``model.aeroelastic_states``: the Eq 22 wing, q̇ and q, and any extra
states that couple with it). The actuator (Eq 23) and turbulence-filter
(Eq 24) states drive the block but are not driven by it: the complete A is
block triangular, and its other eigenvalues do not depend on q̄, so they
cannot flutter. Eigenvalues are in rad/s; modes are named after the
in-vacuo mode (q̄ = 0) they continue (``modes``: "plunge" or "pitch" by the
coordinate that holds most of the mode's kinetic energy).

The search itself is ``flutter_search``: batched over rows (speeds or
parameter samples), Routh–Hurwitz on a coarse scan, a polynomial zero
verified by eigenvalues, tracking only where roots come close.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from bact_symbolic import ranges
from bact_symbolic.analysis import flutter_one, flutter_search, modal
from bact_symbolic.analysis.modes import InVacuoModes, in_vacuo_modes, track_modes
from bact_symbolic.errors import InputError, ModelAnswerError
from bact_symbolic.model import Model, check_condition, check_scalar, first_not_positive, not_positive

#: Kinds of the first instability ("unstable": already at q̄ = 0, a sample's outcome only).
KINDS = flutter_search.KIND_NAMES
__all__ = [
    "KINDS",
    "FlutterBoundary",
    "FlutterPoint",
    "FlutterRows",
    "RootLocusData",
    "VgData",
    "first_crossing",
    "flutter_boundary",
    "flutter_point",
    "flutter_rows",
    "growth_rate",
    "mode_names",
    "root_locus_data",
    "track_modes",
    "vg_data",
    "wing_matrix",
]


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


@dataclass(frozen=True)
class FlutterRows:
    """First instability for k rows (parameter samples, or speeds), arrays
    of length k in row order. ``kind`` per row: "flutter", "divergence",
    "mass-singularity", "none" (stable up to ``q_max_psf``) or "unstable"
    (unstable already at q̄ = 0, ``q_psf`` 0). q̄ and frequency are NaN
    where there is none; ``point(i)`` gives row i as a ``FlutterPoint``."""

    velocity_fps: np.ndarray
    q_psf: np.ndarray
    frequency_hz: np.ndarray
    kind: tuple[str, ...]
    mode: tuple[str, ...]
    eigenvalue: np.ndarray
    q_max_psf: float

    def __len__(self) -> int:
        return len(self.kind)

    @staticmethod
    def concatenate(parts: Sequence[FlutterRows], q_max_psf: float) -> FlutterRows:
        """The rows of ``parts`` one after the other (blocks or chunks of one search)."""
        return FlutterRows(
            velocity_fps=np.concatenate([p.velocity_fps for p in parts]),
            q_psf=np.concatenate([p.q_psf for p in parts]),
            frequency_hz=np.concatenate([p.frequency_hz for p in parts]),
            kind=tuple(kind for p in parts for kind in p.kind),
            mode=tuple(mode for p in parts for mode in p.mode),
            eigenvalue=np.concatenate([p.eigenvalue for p in parts]),
            q_max_psf=q_max_psf,
        )

    def point(self, i: int) -> FlutterPoint:
        return FlutterPoint(
            float(self.velocity_fps[i]),
            float(self.q_psf[i]),
            float(self.frequency_hz[i]),
            self.kind[i],
            self.mode[i],
            complex(self.eigenvalue[i]),
            self.q_max_psf,
        )


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def wing_matrix(model: Model, q_psf: ArrayLike, velocity_fps: ArrayLike) -> np.ndarray:
    """The aeroelastic block's state matrix, batched over q̄ (psf) and U (fps)."""
    return model.aeroelastic_matrix(q_psf, velocity_fps)


def growth_rate(model: Model, q_psf: ArrayLike, velocity_fps: ArrayLike) -> np.ndarray:
    """Largest real part of the aeroelastic eigenvalues (1/s), batched over q̄."""
    return np.linalg.eigvals(wing_matrix(model, q_psf, velocity_fps)).real.max(axis=-1)


# ------------------------------------------------------- cached per model and speed

#: The model's cache (``Model.cache``) of {speed: (parameter vector, in-vacuo modes)}, the latest few.
PREPARED = "flutter: prepared speeds"
_PREPARED_SPEEDS = 256


def _prepared(model: Model, velocity_fps: float) -> tuple[np.ndarray, InVacuoModes]:
    """The parameter vector at one speed and the in-vacuo modes there, computed once per model and speed."""
    speeds = model.cache(PREPARED)
    entry = speeds.get(velocity_fps)
    if entry is None:
        entry = _preparation(model, np.array([velocity_fps]))
        if len(speeds) >= _PREPARED_SPEEDS:
            speeds.pop(next(iter(speeds)))
        speeds[velocity_fps] = entry
    return entry


def _preparation(model: Model, speeds: np.ndarray) -> tuple[np.ndarray, InVacuoModes]:
    """The parameter vectors (k, P) at the speeds (fps, (k,)) and the in-vacuo modes there (one batch)."""
    params = np.stack([np.asarray(model.parameter_vector(float(v)), dtype=float) for v in speeds])
    A0 = model.aeroelastic_matrix(np.zeros((speeds.size, 1)), speeds[:, None], params[:, None, :])[:, 0]
    return params, in_vacuo_modes(model, A0, params, speeds)


def mode_names(model: Model, velocity_fps: float) -> tuple[np.ndarray, tuple[str, ...]]:
    """The in-vacuo (q̄ = 0) eigenvalues of the aeroelastic block and a name for each (see ``modes``)."""
    _, start = _prepared(model, float(velocity_fps))
    return start.eigenvalues[0], start.names(0)


def wing_mode_names(model: Model, q_psf: float, velocity_fps: float) -> tuple[np.ndarray, tuple[str, ...]]:
    """The eigenvalues of the aeroelastic block at q̄ (psf) and the name of the in-vacuo mode each
    continues, followed from q̄ = 0 as the V-g and root-locus diagrams follow them."""
    if q_psf == 0:
        return mode_names(model, velocity_fps)
    values, names, _ = _tracked(model, np.array([float(q_psf)]), float(velocity_fps))
    return values[0], names


#: Tracking runs on at least this many steps from q̄ = 0, whatever grid is asked for.
TRACKING_STEPS = 400


def _tracked(model: Model, q_psf: np.ndarray, velocity_fps: float, progress: bool = False):
    """Eigenvalues at increasing q̄ (psf), tracked from q̄ = 0, with the
    names of the columns and the q̄ = 0 eigenvalues. Tracking runs on the asked q̄ merged with a fine
    uniform grid from 0, so a coarse or late-starting grid does not switch modes."""
    params, start = _prepared(model, velocity_fps)
    values0, names = start.eigenvalues[0], start.names(0)
    fine = np.linspace(0.0, q_psf[-1], TRACKING_STEPS + 1)[1:]
    grid = np.union1d(q_psf[q_psf > 0], fine)
    A = model.aeroelastic_matrix(grid, velocity_fps, params[0])
    rows = np.concatenate([values0[None, :], np.linalg.eigvals(A)], axis=0)
    tracked = track_modes(rows, progress)
    # row 0 is q = 0; the asked q̄ are found in the merged grid
    index = np.where(q_psf > 0, np.searchsorted(grid, q_psf) + 1, 0)
    return tracked[index], names, values0


def _check_q_grid(q_psf) -> np.ndarray:
    q = check_condition("q_psf", q_psf, allow_zero=True)
    if q.ndim != 1 or q.size < 2:
        raise InputError(f"q_psf must be a 1-D array of at least 2 values, got shape {q.shape}")
    if np.any(np.diff(q) <= 0):
        raise InputError("q_psf must be strictly increasing")
    return q


def vg_data(
    model: Model, q_psf: Sequence[float] | np.ndarray, velocity_fps: float = 400.0, progress: bool = False
) -> VgData:
    """Damping ratio and frequency of each mode against q̄ (psf) at one speed (fps)."""
    q = _check_q_grid(q_psf)
    velocity = check_scalar("velocity_fps", velocity_fps)
    values, names, _ = _tracked(model, q, velocity, progress)
    return tracked_vg_data(velocity, q, values, names)


def tracked_vg_data(velocity_fps: float, q_psf: np.ndarray, values: np.ndarray, names: Sequence[str]) -> VgData:
    """The V-g data of eigenvalues (rad/s) tracked over the q̄ grid (psf),
    (n_q, n), named per column: every column but the lower member of a pair
    that is complex over the whole range (its partner shows it). So a real
    root is drawn (ζ = ±1, 0 Hz), a pair that turns complex within the range
    by its upper member, and where a pair splits on the real axis both real
    roots: the one that diverges too. Ordered by |λ| at the first q̄."""
    # (a row at a mass singularity, non-finite, decides nothing)
    lower = (values.imag < -1e-9 * np.abs(values)) | ~np.isfinite(values)
    keep = np.nonzero(~lower.all(axis=0))[0]
    keep = keep[np.argsort(np.abs(values[0, keep]), kind="stable")]
    eig = values[:, keep]
    return VgData(
        velocity_fps=velocity_fps,
        q_psf=q_psf,
        modes=tuple(names[i] for i in keep),
        eigenvalues=eig,
        frequency_hz=modal.frequency_hz(eig),
        damping_ratio=modal.damping_ratio(eig, flutter_search.MARGINAL_GROWTH),
    )


def root_locus_data(
    model: Model, q_psf: Sequence[float] | np.ndarray, velocity_fps: float = 400.0, progress: bool = False
) -> RootLocusData:
    """All aeroelastic eigenvalues (rad/s) against q̄ (psf) at one speed (fps), tracked by continuity."""
    q = _check_q_grid(q_psf)
    velocity = check_scalar("velocity_fps", velocity_fps)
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
        raise ModelAnswerError(f"already unstable at the start of the range, q = {q[0]:g} psf")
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


def _wind_off_cause(model: Model) -> str:
    """Why the structure is unstable wind-off, where its matrices say (found by review: ``--set m=0``
    was only "already unstable"): a structural mass, stiffness or damping matrix that is not
    positive (semi)definite, and the parameters that make it (Table 1's, and an augmentation's); else nothing."""
    blocks = model.second_order(0.0, 400.0)  # (the structural matrices do not depend on the speed)
    causes = (
        ("M_s", "mass", "kinetic energy cannot be negative: check the masses, inertias and couplings", False),
        ("K_s", "stiffness", "a static instability: check the stiffnesses", True),
        ("D_s", "damping", "negative damping: check the damping ratios and frequencies", True),
    )
    for key, what, names, semidefinite in causes:
        matrix = np.asarray(blocks[key], dtype=float)
        lowest = float(np.linalg.eigvalsh(0.5 * (matrix + matrix.T)).min())
        if lowest < 0 or (lowest == 0 and not semidefinite):
            return f": the structural {what} matrix is not positive {'semi' if semidefinite else ''}definite ({names})"
    return ""


def structural_mass_singular(model: Model, velocity_fps: float) -> bool:
    """Whether the mass block at q̄ = 0 (the structural mass) is singular to
    working precision (m I_θ = s_hθ², say, or within 1e-12 of it): the model
    has no motion there, and its flutter point is a mass singularity at q̄ = 0,
    as ``flutter_rows`` gives it (found by review: a mass singular to 1e-16
    gave roots at ±3e9 1/s and "unstable at q = 0")."""
    return bool(flutter_search.singular_mass(model.coefficients(velocity_fps)[0]))


def mass_singularity_at(model: Model, q_psf: float, velocity_fps: float) -> float | None:
    """The q̄ (psf) of the mass singularity at this speed if ``q_psf`` lies at or past
    it, else None: 0 where the structural mass itself is singular (to working precision,
    as ``flutter_point`` has it), else where the apparent mass cancels it
    (det(M_s − M_a) changes sign on [0, q̄(1 + 1e-6)])."""
    if structural_mass_singular(model, velocity_fps):
        return 0.0
    if not q_psf > 0:
        return None
    return mass_singularity(model, np.linspace(0.0, q_psf * (1 + 1e-6), 65), velocity_fps, 1e-9)


def past_mass_singularity(singular: float, q_psf: float, velocity_fps: float) -> str:
    """Why q̄ (psf) at U (fps) has no model: it is at or past the mass singularity ``singular``
    (psf, ``mass_singularity_at``'s; 0: the structural mass itself is singular)."""
    if singular == 0:
        return (
            f"the model is not valid at {velocity_fps:g} fps: its structural mass M_s itself is "
            "singular (bact flutter reports a mass singularity at 0 psf)"
        )
    return (
        f"{q_psf:.6g} psf is at or past the apparent-mass singularity at {velocity_fps:g} fps "
        f"({singular:.6g} psf: M_s - M_a singular), where the model is not valid"
    )


def mass_singularity(model: Model, q: np.ndarray, velocity_fps: float, rtol: float) -> float | None:
    """Lowest q̄ on the grid's range where det(M_s − M_a) changes sign, or None
    (the quasi-steady apparent mass cancels the structural mass: the model is
    not valid there). A property of the plant, whatever closes the loop."""
    from bact_symbolic.analysis.solvers import brent_root

    mass0, mass1 = model.coefficients(velocity_fps)[:2]  # M_s − M_a(q̄) = M₀ + q̄M₁

    def determinant(x):
        return flutter_search.determinant(mass0 + np.asarray(x, dtype=float)[..., None, None] * mass1)

    values = determinant(q)
    change = np.nonzero(np.sign(values[1:]) != np.sign(values[:-1]))[0]
    if not change.size:
        return None
    k = int(change[0])
    return brent_root(lambda x: float(determinant(x)), q[k], q[k + 1], xtol=1e-12, rtol=rtol)


def _positive(name: str, value) -> float:
    """A finite positive float (plain Python for one number: this is on every flutter_point call)."""
    if isinstance(value, float | int) and not isinstance(value, bool) and math.isfinite(value) and value > 0:
        return float(value)
    return check_scalar(name, value)


def check_search(q_max_psf: float, points: int, rtol: float) -> tuple[float, int, float]:
    """(q_max psf, points, rtol) of a flutter search, each checked: q_max
    positive, points a whole number in the command line's range (``ranges.POINTS``),
    rtol in [4 eps, 1); else InputError naming it."""
    q_max = _positive("q_max_psf", q_max_psf)
    if not (type(points) is int and ranges.POINTS.contains(points)):
        points = ranges.POINTS.check(points, "points")
    if not (type(rtol) is float and SMALLEST_RTOL <= rtol < 1):
        rtol = check_scalar("rtol", rtol, any_sign=True)
        if not SMALLEST_RTOL <= rtol < 1:
            raise InputError(f"rtol must be in [4 eps, 1), got {rtol!r}")
    return q_max, points, rtol


#: The finest relative tolerance a search may ask for.
SMALLEST_RTOL = 4 * float(np.finfo(float).eps)


def _rows(solution: flutter_search.RowsSolution, velocity: np.ndarray, q_max: float) -> FlutterRows:
    kind = solution.kind
    eigenvalue = solution.eigenvalue
    frequency = np.where(kind == flutter_search.FLUTTER, np.abs(eigenvalue.imag) / (2 * np.pi), np.nan)
    frequency[kind == flutter_search.DIVERGENCE] = 0.0
    return FlutterRows(
        velocity_fps=velocity,
        q_psf=solution.q_psf,
        frequency_hz=frequency,
        kind=tuple(np.array(KINDS, dtype=object)[kind].tolist()),
        mode=solution.modes.names_at(solution.column),
        eigenvalue=eigenvalue,
        q_max_psf=q_max,
    )


def flutter_point(
    model: Model,
    velocity_fps: float = 400.0,
    q_max_psf: float = 1000.0,
    points: int = 201,
    rtol: float = 1e-6,
) -> FlutterPoint:
    """The first instability at one speed (fps): the lowest q̄ (psf) in
    [0, ``q_max_psf``] at which an aeroelastic eigenvalue enters the right
    half-plane, to a relative tolerance ``rtol``.

    q̄ is scanned on ``points`` samples (Routh–Hurwitz, see
    ``flutter_search``); a mode that goes unstable between two samples and
    turns back is caught, one that only touches zero is not. The unstable
    mode is followed from q̄ = 0 by continuity to name it. The parameter
    vector and in-vacuo modes are computed once per model and speed."""
    velocity = _positive("velocity_fps", velocity_fps)
    q_max = check_search(q_max_psf, points, rtol)[0]
    return _point(model, velocity, q_max, points, rtol)


def _point(model: Model, velocity: float, q_max: float, points: int, rtol: float, prepared=None) -> FlutterPoint:
    """``flutter_point`` on checked arguments; ``prepared``: the speed's (params, start) where the caller has them."""
    try:
        params, start = _prepared(model, velocity) if prepared is None else prepared
    except np.linalg.LinAlgError:
        if not structural_mass_singular(model, velocity):
            raise
        return FlutterPoint(velocity, 0.0, math.nan, "mass-singularity", "-", complex(math.inf, 0.0), q_max)
    solution = flutter_one.solve_one(model, params, velocity, q_max, int(points), rtol, start)
    kind = int(solution.kind[0])
    # unstable from q̄ = 0, or a crossing at 0 in rounding: a structural mass singular to working
    # precision, solved in rounding only (found by review: roots at ±3e9 1/s, "unstable at q = 0")
    if (kind == flutter_search.UNSTABLE or solution.q_psf[0] <= 1e-9 * q_max) and structural_mass_singular(
        model, velocity
    ):
        return FlutterPoint(velocity, 0.0, math.nan, "mass-singularity", "-", complex(math.inf, 0.0), q_max)
    if kind == flutter_search.UNSTABLE:
        raise ModelAnswerError(
            f"already unstable at the start of the range, q = 0 psf (at {velocity:g} fps){_wind_off_cause(model)}"
        )
    eigenvalue, column = complex(solution.eigenvalue[0]), int(solution.column[0])
    frequency = {flutter_search.FLUTTER: abs(eigenvalue.imag) / (2 * math.pi), flutter_search.DIVERGENCE: 0.0}
    mode = start.name(0, column) if column >= 0 else "-"
    q = float(solution.q_psf[0])
    return FlutterPoint(velocity, q, frequency.get(kind, math.nan), KINDS[kind], mode, eigenvalue, q_max)


def flutter_rows(
    model: Model,
    parameter_vectors: ArrayLike,
    velocity_fps: ArrayLike = 400.0,
    q_max_psf: float = 1000.0,
    points: int = 201,
    rtol: float = 1e-6,
) -> FlutterRows:
    """``flutter_point`` for k parameter vectors at once: ``parameter_vectors``
    (k, P) in ``model.parameter_names`` order (e.g. Monte Carlo samples), at
    one speed or one per row (fps). The search is batched over the rows (no
    Python loop over them; at most ``ROWS_PER_BLOCK`` at a time); each row gets its
    own outcome, never dropped."""
    params = np.asarray(parameter_vectors)
    if params.dtype.kind not in "iuf":
        raise InputError(f"parameter_vectors must hold numbers, got an array of {params.dtype}")
    params = params.astype(float, copy=False)
    if params.ndim != 2 or params.shape[1] != len(model.parameter_names):
        raise InputError(
            f"parameter_vectors must be (k, {len(model.parameter_names)}) in model.parameter_names order, "
            f"got shape {params.shape}"
        )
    if not np.all(np.isfinite(params)):
        bad = int(np.nonzero(~np.all(np.isfinite(params), axis=1))[0][0])
        raise InputError(f"parameter_vectors row {bad} is not finite")
    for name in model.positive_parameters:
        column = params[:, model.parameter_names.index(name)]
        bad = first_not_positive(column)
        if bad is not None:
            raise InputError(f"parameter_vectors row {bad}: {not_positive(name, column[bad])}")
    speeds = check_condition("velocity_fps", velocity_fps)
    if speeds.ndim > 1 or speeds.size not in (1, params.shape[0]):
        raise InputError(f"velocity_fps must be one speed or one per row ({params.shape[0]}), got shape {speeds.shape}")
    velocity = np.broadcast_to(speeds.reshape(-1) if speeds.ndim else speeds, params.shape[:1]).astype(float)
    q_max = check_search(q_max_psf, points, rtol)[0]
    if params.shape[0] == 0:
        empty = np.zeros(0)
        return FlutterRows(velocity, empty, empty, (), (), empty.astype(complex), q_max)
    blocks = []
    size = -(-params.shape[0] // -(-params.shape[0] // ROWS_PER_BLOCK))  # equal blocks of at most ROWS_PER_BLOCK
    for start in range(0, params.shape[0], size):
        rows = slice(start, start + size)
        solution = flutter_search.solve_rows(model, params[rows], velocity[rows], q_max, int(points), rtol)
        _singular_structures(model, params[rows], velocity[rows], solution, q_max)
        blocks.append(_rows(solution, velocity[rows], q_max))
    return blocks[0] if len(blocks) == 1 else FlutterRows.concatenate(blocks, q_max)


def _singular_structures(model: Model, params: np.ndarray, velocity: np.ndarray, solution, q_max: float) -> None:
    """Rows unstable from q̄ = 0 (or crossing at 0 in rounding) whose structural mass is singular
    to working precision are mass singularities at q̄ = 0, as ``flutter_point`` gives them (in place)."""
    suspect = np.flatnonzero((solution.kind == flutter_search.UNSTABLE) | (solution.q_psf <= 1e-9 * q_max))
    if not suspect.size:
        return
    mass = np.asarray(model.module.second_order_matrices(params[suspect], 0.0, velocity[suspect])["M_s"], dtype=float)
    rows = suspect[np.broadcast_to(flutter_search.singular_mass(mass), suspect.shape)]
    solution.kind[rows], solution.q_psf[rows] = flutter_search.SINGULARITY, 0.0
    solution.eigenvalue[rows], solution.column[rows] = complex(np.inf, 0.0), -1


#: ``flutter_rows`` solves at most this many rows at a time, in blocks of equal
#: size: the kernel's arrays (the margins on the grid, k × points × 2) stay
#: small, and its speed per row is highest from about 2000 rows to 20,000
#: (100,000 at once ran at 60 %).
ROWS_PER_BLOCK = 8192


def flutter_boundary(
    model: Model,
    velocities_fps: Sequence[float] | np.ndarray,
    q_max_psf: float = 1000.0,
    points: int = 201,
    rtol: float = 1e-6,
    progress: bool = False,
) -> FlutterBoundary:
    """``flutter_point`` at each speed (fps); ``progress`` shows a bar on stderr.

    Every speed's preparation (parameter vector, q̄ = 0 block, in-vacuo
    modes) in one batch, then one speed after the other with
    ``flutter_point``'s one-row kernel (a boundary point is the same number
    as the single point); for many parameter sets at once see ``flutter_rows``."""
    q_max = check_search(q_max_psf, points, rtol)[0]
    velocities = check_condition("velocities_fps", velocities_fps)
    prepared = {}
    if velocities.ndim == 1 and velocities.size > 1 and np.all(np.isfinite(velocities) & (velocities > 0)):
        prepared = _prepared_speeds(model, velocities)

    def point(v: float) -> FlutterPoint:
        return _point(model, _positive("velocity_fps", v), q_max, points, rtol, prepared.get(v))

    return sweep(point, velocities_fps, progress, "flutter boundary")


def _prepared_speeds(model: Model, velocities: np.ndarray) -> dict:
    """``_prepared`` for many speeds at once (the parameter vectors, one batched
    q̄ = 0 block and one batched naming of the in-vacuo modes), by speed; {} where
    the batch fails (a singular mass: each speed is then prepared on its own)."""
    speeds = np.unique(velocities.astype(float))
    try:
        params, start = _preparation(model, speeds)
    except (np.linalg.LinAlgError, InputError):
        return {}
    return {float(v): (params[i : i + 1], start.row(i)) for i, v in enumerate(speeds.tolist())}


def sweep(
    point: Callable[[float], FlutterPoint], velocities_fps: Sequence[float] | np.ndarray, progress: bool, label: str
) -> FlutterBoundary:
    """``point(v)`` at each speed (fps), as a boundary; ``progress`` shows a bar ``label`` on stderr."""
    velocities = check_condition("velocities_fps", velocities_fps)
    if velocities.ndim > 1:
        raise InputError(f"velocities_fps must be a 1-D sequence of speeds, got shape {velocities.shape}")
    velocities = velocities.reshape(-1)
    if velocities.size == 0:
        raise InputError("velocities_fps must hold at least one speed")
    iterator = velocities
    if progress:
        from tqdm import tqdm

        iterator = tqdm(velocities, desc=label, unit="speed")
    found = tuple(point(float(v)) for v in iterator)
    return FlutterBoundary(
        velocity_fps=velocities,
        q_psf=np.array([p.q_psf for p in found]),
        frequency_hz=np.array([p.frequency_hz for p in found]),
        kind=tuple(p.kind for p in found),
        mode=tuple(p.mode for p in found),
        points=found,
    )
