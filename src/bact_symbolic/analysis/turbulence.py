"""Accelerometer response to tunnel turbulence (Eq 24 filter driven by white noise).

Convention: η is unit-intensity white noise, E[η(t) η(t+τ)] = δ(τ), i.e. a
two-sided spectral density of 1 in rad/s. An output y = G(s) η then has
variance (1/2π) ∫ |G(jω)|² dω over all ω, equal to C P Cᵀ with
A P + P Aᵀ + B Bᵀ = 0; its one-sided PSD in g²/Hz is 2 |G(j2πf)|².

Feed-through: the Eq 24 filter has relative degree one, so ẇ_g carries η
straight to the accelerations (a D term of the model). That white part has
unbounded variance. ``rms_response`` excludes it, using the strictly proper
part C (sI − A)⁻¹ B (D_η = 0); the option ``bandwidth_hz`` instead integrates
the complete PSD, feed-through included, up to a cutoff (a band-limited
sensor).

The filter parameters are the Table 4 column nearest the reference speed
(default 400 fps, as in the paper's Table 7).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from bact_symbolic.analysis.flutter_search import MARGINAL_GROWTH
from bact_symbolic.analysis.frequency import check_frequencies, evaluate
from bact_symbolic.analysis.modal import frequency_hz
from bact_symbolic.analysis.reach import reachable_states
from bact_symbolic.analysis.signals import checked_names
from bact_symbolic.errors import InputError, ModelAnswerError
from bact_symbolic.model import Model, check_scalar
from bact_symbolic.parameters import REFERENCE_SPEED

CONVENTION = (
    "eta is unit-intensity white noise, E[eta(t) eta(t+tau)] = delta(tau) (two-sided PSD 1 in rad/s); "
    "variance = (1/2pi) integral of |G(jw)|^2 dw = C P C^T with A P + P A^T + B B^T = 0"
)
READING = (
    "Eq 24 read as w_g/eta = alpha_t (1 + beta s/2pi) / (1 + gamma s/2pi)^2 (zero at 2pi/beta, double pole at "
    "2pi/gamma, DC gain alpha_t), beta = beta_p 2pi L_t/V, gamma = gamma_p 2pi L_t/V, Table 4 column nearest the "
    "reference speed V"
)
FEEDTHROUGH_NOTE = (
    "the white w_g_dot feed-through from eta to the accelerations (D_eta) is excluded: "
    "the RMS is that of the strictly proper part C (sI - A)^-1 B"
)


@dataclass(frozen=True)
class TurbulenceRms:
    """RMS accelerations (g) per sensor at one condition; indexable by sensor name.
    ``reference_speed_fps``: that of the Table 4 column the filter took."""

    rms_g: dict[str, float]
    q_psf: float
    velocity_fps: float
    reference_speed_fps: float
    method: str
    convention: str = CONVENTION

    def __getitem__(self, sensor: str) -> float:
        return self.rms_g[sensor]


@dataclass(frozen=True)
class TurbulencePsd:
    """One-sided PSD (g²/Hz) of each sensor, (n_f, n_sensors): ``psd_g2_per_hz``
    of the strictly proper part (what the RMS integrates) and
    ``psd_with_feedthrough_g2_per_hz`` including the white ẇ_g feed-through."""

    frequency_hz: np.ndarray
    sensors: tuple[str, ...]
    psd_g2_per_hz: np.ndarray
    psd_with_feedthrough_g2_per_hz: np.ndarray
    q_psf: float
    velocity_fps: float
    reference_speed_fps: float
    convention: str = CONVENTION
    #: The sensors' abbreviations for legends (``Model.short_name``; else upper case).
    short_names: dict[str, str] = field(default_factory=dict)

    def short_name(self, sensor: str) -> str:
        return self.short_names.get(sensor, sensor.upper())


def _noise_system(model: Model, q_psf, velocity_fps, reference_speed_fps, sensors):
    """The system from η to the chosen sensors (A, B, C, D), the part of it
    the noise reaches (A, B, C), the sensors and the condition."""
    q = _number("q_psf", q_psf, allow_zero=True)
    velocity = _number("velocity_fps", velocity_fps)
    reference = _number("reference_speed_fps", reference_speed_fps)
    chosen = checked_names(sensors, model.sensor_names, "sensor")
    m = model.matrices(q, velocity, reference)
    if m.A.ndim != 2:
        raise InputError("the turbulence response takes one condition (scalar q_psf and velocity_fps)")
    rows = [m.outputs.index(name) for name in chosen]
    column = m.inputs.index(model.noise_input)
    B, C = m.B[:, [column]], m.C[rows]
    keep, block = _reach(model.module, model.noise_input)
    reached = (m.A.reshape(-1)[block].reshape(keep.size, keep.size), B[keep], C[:, keep])
    return (m.A, B, C, m.D[rows][:, [column]]), reached, chosen, (q, velocity, reference)


@functools.lru_cache(maxsize=32)
def _reach(module, input_name: str) -> tuple[np.ndarray, np.ndarray]:
    """The states an input can move (the generated ``INPUT_REACH``: from the
    model's structure) and the flat indices of their block of A."""
    keep = np.array(module.INPUT_REACH[input_name])
    n = len(module.STATE_NAMES)
    return keep, (keep[:, None] * n + keep[None, :]).reshape(-1)


@dataclass(frozen=True)
class _NoiseBlock:
    """The part of the model the noise reaches (states ``keep``, the mass
    rows first) at one speed, for the chosen sensors, in the generated
    coefficients' form: affine in q̄ but for the mass block's solve. The
    states the noise does not reach have no derivative in its response, so
    the sensors' rows need only the reached states' rates."""

    mass0: np.ndarray  # (r, r)
    mass1: np.ndarray
    rows0: np.ndarray  # (r, K + 1): the mass rows, columns keep and the noise
    rows1: np.ndarray
    explicit0: np.ndarray  # (K - r, K + 1): the reached explicit rows
    explicit1: np.ndarray
    outputs: np.ndarray  # (p, K + 1): the sensors
    output_rates: np.ndarray  # (p, K)

    def at(self, q: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of the reached part at q̄ (psf)."""
        mass, rows = self.mass0 + q * self.mass1, self.rows0 + q * self.rows1
        if not math.isfinite(mass.sum() + rows.sum()):  # non-finite coefficients: a non-finite answer
            K = self.output_rates.shape[1]
            return np.full((K, K), np.nan), np.full((K, 1), np.nan), np.full((self.outputs.shape[0], K), np.nan)
        _, _, top, info = _lapack("gesv")(mass, rows)
        if info != 0:  # on the mass singularity: as numpy's solve in ``Model.matrices``
            raise np.linalg.LinAlgError("Singular matrix")
        AB = np.concatenate([top, self.explicit0 + q * self.explicit1])
        C = self.outputs + self.output_rates @ AB
        return AB[:, :-1], AB[:, -1:], C[:, :-1]


#: The model's cache (``Model.cache``) of noise blocks: (speed, reference speed, sensors) → _NoiseBlock
#: (None: the form does not hold).
NOISE_BLOCKS = "turbulence: noise blocks"


def _noise_block(model: Model, velocity: float, reference: float, sensors: tuple[str, ...]) -> _NoiseBlock | None:
    """The model's noise block (cached per model, speeds and sensors), None
    where the generated coefficients are not of that form."""
    blocks = model.cache(NOISE_BLOCKS)
    key = (velocity, reference, sensors)
    if key in blocks:
        return blocks[key]
    block = None
    coefficients = model.coefficients(velocity, reference) if hasattr(model.module, "INPUT_REACH") else None
    if coefficients is not None and len(coefficients) == 8:
        mass0, mass1, rows0, rows1, explicit0, explicit1, outputs, output_rates = coefficients
        keep, _ = _reach(model.module, model.noise_input)
        r, n = mass0.shape[-1], len(model.state_names)
        if mass0.ndim == 2 and np.array_equal(keep[:r], np.arange(r)):
            columns = np.append(keep, n + model.input_names.index(model.noise_input))
            rows = [model.output_names.index(name) for name in sensors]
            explicit = keep[r:] - r
            block = _NoiseBlock(
                mass0, mass1, rows0[:, columns], rows1[:, columns],
                explicit0[np.ix_(explicit, columns)], explicit1[np.ix_(explicit, columns)],
                outputs[np.ix_(rows, columns)], output_rates[np.ix_(rows, keep)],
            )  # fmt: skip
    if len(blocks) >= 64:
        blocks.clear()
    blocks[key] = block
    return block


def _unbounded(condition, A_reached: np.ndarray) -> InputError:
    q, velocity, _ = condition
    growth = np.linalg.eigvals(A_reached).real.max()
    # (a root on the axis, at flutter itself, rounds to either side of it: +2e-15 1/s on one machine)
    if growth > MARGINAL_GROWTH:
        return ModelAnswerError(
            f"{q:g} psf at {velocity:g} fps is not below flutter (largest real part {growth:.3g} 1/s): "
            "the response to turbulence is unbounded"
        )
    if growth >= -MARGINAL_GROWTH:
        # (within the marginal band, on either side of the axis; a zero pitch stiffness leaves its
        # root at +9e-10 1/s at 0.9 of the flutter q̄ found with that band)
        return ModelAnswerError(
            f"{q:g} psf at {velocity:g} fps is at flutter or too near it to bound the response (largest real "
            f"part {growth:.3g} 1/s, within the {MARGINAL_GROWTH:g} 1/s of zero that counts as marginal: "
            "it has no stationary response)"
        )
    # (stable by the eigenvalues, but a Lyapunov solution too ill-conditioned to be positive definite
    # in working precision: found by review on a non-normal A, not on the BACT model)
    return ModelAnswerError(
        f"{q:g} psf at {velocity:g} fps is too near flutter to bound the response in working precision "
        f"(largest real part {growth:.3g} 1/s: the Lyapunov solution is not positive definite)"
    )


def _number(name: str, value, allow_zero: bool = False) -> float:
    """``check_condition`` for one plain number, without numpy for the common case."""
    plain = isinstance(value, float | int) and not isinstance(value, bool) and math.isfinite(value)
    if plain and (value > 0 or (allow_zero and value == 0)):
        return float(value)
    return check_scalar(name, value, allow_zero=allow_zero)


def output_variance(A: ArrayLike, B: ArrayLike, C: ArrayLike) -> np.ndarray:
    """Variance of each output of x' = A x + B η, y = C x, η unit-intensity
    white noise: diag(C P Cᵀ) with A P + P Aᵀ + B Bᵀ = 0 (A stable).

    The Lyapunov equation is solved on the states the noise reaches only (the
    others have no variance), as one linear system in the n(n+1)/2 entries
    of the symmetric P where that is small, else by Bartels–Stewart."""
    variance, _ = _variance(*_reached_system(A, B, C))
    return variance


def _reached_system(A, B, C):
    A, B, C = (np.asarray(x, dtype=float) for x in (A, B, C))
    keep = reachable_states(A, B)
    return A[np.ix_(keep, keep)], B[keep], C[:, keep]


def _variance(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, bool]:
    """diag(C P Cᵀ) of the (reduced) system and whether A is stable by more than
    the marginal band (every root left of −``MARGINAL_GROWTH``). Stability by
    Lyapunov's theorem, from the same factorization: A is stable if and only
    if the solution of A X + X Aᵀ + I = 0 is positive definite. A root σ + iω
    with left eigenvector w gives w*Xw = |w|²/(2|σ|), so trace X ≥ 1/(2|σ|):
    only where the trace reaches 1/(2 MARGINAL_GROWTH) can a root lie in the
    band, and there the eigenvalues decide (found by review: in the band, at
    flutter itself, X was positive definite or not by rounding, and the RMS
    printed 1e5-1e6 g on some machines)."""
    n = A.shape[0]
    if n > 16:
        from scipy.linalg import solve_continuous_lyapunov

        P = solve_continuous_lyapunov(A, -B @ B.T)
        return ((C @ P) * C).sum(axis=1), bool(np.all(np.linalg.eigvals(A).real < -MARGINAL_GROWTH))
    form = _symmetric_lyapunov(n)
    m = form.unknowns
    rhs = form.rhs.copy()
    rhs[:, 0] = -(B @ B.T).reshape(-1)[form.upper]
    if not math.isfinite(A.sum() + rhs[:, 0].sum()):  # a sum overflows only past 1e308
        return np.full(C.shape[0], np.nan), False
    operator = (form.operator @ A.reshape(-1)).reshape(m, m)
    # LAPACK directly (dgesv, dpotrf): numpy's wrappers cost more than these small factorizations
    _, _, solution, info = _lapack("gesv")(operator, rhs)
    if info != 0:  # λ_i + λ_j = 0 for some pair: not asymptotically stable
        return np.full(C.shape[0], np.nan), False
    P, X = solution[form.unpack, 0], solution[form.unpack, 1]
    _, info = _lapack("potrf")(X)
    stable = info == 0
    if stable and not X.trace() < 0.5 / MARGINAL_GROWTH:
        stable = bool(np.all(np.linalg.eigvals(A).real < -MARGINAL_GROWTH))
    return ((C @ P) * C).sum(axis=1), stable


@functools.cache
def _lapack(name: str):
    """The double-precision LAPACK routine ``name`` (scipy's binding)."""
    from scipy.linalg import lapack

    return getattr(lapack, "d" + name)


@dataclass(frozen=True)
class _SymmetricLyapunov:
    """A X + X Aᵀ as a linear map on the upper-triangle entries of a symmetric
    n×n X: ``operator`` @ A.ravel() is that map's matrix (unknowns²,), built
    from A by one product; ``upper`` picks the unknowns from a ravelled
    symmetric matrix, ``unpack`` (n, n) maps them back; ``rhs`` holds −I in its
    second column (for the stability test)."""

    unknowns: int
    operator: np.ndarray
    upper: np.ndarray
    unpack: np.ndarray
    rhs: np.ndarray


@functools.cache
def _symmetric_lyapunov(n: int) -> _SymmetricLyapunov:
    """Equation (i, j), i ≤ j, of A X + X Aᵀ is Σ_k A_ik X_kj + A_jk X_ik."""
    pairs = list(zip(*np.triu_indices(n), strict=True))
    index = {pair: u for u, pair in enumerate(pairs)}
    m = len(pairs)

    def unknown(a: int, b: int) -> int:
        return index[(min(a, b), max(a, b))]

    operator = np.zeros((m * m, n * n))
    for row, (i, j) in enumerate(pairs):
        for k in range(n):
            operator[row * m + unknown(k, j), i * n + k] += 1.0
            operator[row * m + unknown(i, k), j * n + k] += 1.0
    rhs = np.zeros((m, 2))
    rhs[[index[(a, a)] for a in range(n)], 1] = -1.0
    upper = np.array([i * n + j for i, j in pairs])
    unpack = np.array([[unknown(a, b) for b in range(n)] for a in range(n)])
    return _SymmetricLyapunov(m, operator, upper, unpack, rhs)


def _integration_grid(A: np.ndarray, f_max_hz: float, points: int) -> np.ndarray:
    """Frequencies (Hz) on [0, f_max]: uniform, plus clusters around each lightly damped pole."""
    parts = [np.linspace(0.0, f_max_hz, points)]
    for pole in np.linalg.eigvals(A):
        f0 = float(frequency_hz(pole))
        width = max(abs(pole.real), 1e-9) / (2 * np.pi)  # half-power half-width, Hz
        if 0 < f0 < f_max_hz and width < f0:
            parts.append(np.clip(f0 + width * np.linspace(-50, 50, 2001), 0.0, f_max_hz))
    return np.unique(np.concatenate(parts))


def rms_response(
    model: Model,
    q_psf: float,
    velocity_fps: float = 400.0,
    reference_speed_fps: float | None = None,
    sensors: str | Iterable[str] | None = None,
    bandwidth_hz: float | None = None,
) -> TurbulenceRms:
    """RMS acceleration (g) of each accelerometer in turbulence at q̄ (psf)
    and U (fps), the filter's Table 4 column nearest ``reference_speed_fps``
    (default U; ``reference_speed_fps`` of the result is that column's).

    Default: Lyapunov equation of the strictly proper part (feed-through
    excluded; see the module docstring). With ``bandwidth_hz`` the complete
    one-sided PSD, feed-through included, is integrated numerically up to that
    cutoff (Hz)."""
    block = None
    if reference_speed_fps is None:
        reference_speed_fps = velocity_fps
    if bandwidth_hz is None:  # the noise block at this speed (the common case: no 12-state matrices)
        condition = tuple(
            _number(name, value, allow_zero=name == "q_psf")
            for name, value in (
                ("q_psf", q_psf),
                ("velocity_fps", velocity_fps),
                ("reference_speed_fps", reference_speed_fps),
            )
        )
        chosen = checked_names(sensors, model.sensor_names, "sensor")
        block = _noise_block(model, condition[1], condition[2], chosen)
    if block is not None:
        reached = block.at(condition[0])
    else:
        (A, B, C, D), reached, chosen, condition = _noise_system(
            model, q_psf, velocity_fps, reference_speed_fps, sensors
        )
    q, velocity, reference = condition
    if bandwidth_hz is None:
        variance, stable = _variance(*reached)
        if not stable and np.all(np.isfinite(reached[0])):  # non-finite matrices: a NaN result (``finite``)
            raise _unbounded(condition, reached[0])
        method = "lyapunov, strictly proper part (w_g_dot feed-through excluded)"
    else:
        if np.linalg.eigvals(reached[0]).real.max() >= -MARGINAL_GROWTH:
            raise _unbounded(condition, reached[0])
        cutoff = check_scalar("bandwidth_hz", bandwidth_hz)
        f = _integration_grid(A, cutoff, 20001)
        G = evaluate(A, B, C, D, 2 * np.pi * f)[..., 0]
        variance = np.trapezoid(2 * np.abs(G) ** 2, f, axis=0)
        method = f"PSD integral to {cutoff:g} Hz, w_g_dot feed-through included"
    rms = {name: float(np.sqrt(v)) for name, v in zip(chosen, variance, strict=True)}
    column = column_speed_fps(model, velocity, reference)
    return TurbulenceRms(rms_g=rms, q_psf=q, velocity_fps=velocity, reference_speed_fps=column, method=method)


def column_speed_fps(model: Model, velocity_fps: float, reference_speed_fps: float) -> float:
    """The reference speed V_ref (fps) of the Table 4 column the filter takes for ``reference_speed_fps``
    (the nearest; 300 for 350), or its ``--set`` value."""
    names = model.module.PARAMETER_NAMES
    return float(model.parameter_vector(velocity_fps, reference_speed_fps)[names.index(REFERENCE_SPEED)])


def turbulence_psd(
    model: Model,
    q_psf: float,
    velocity_fps: float = 400.0,
    frequency_hz: ArrayLike | None = None,
    reference_speed_fps: float | None = None,
    sensors: str | Iterable[str] | None = None,
) -> TurbulencePsd:
    """One-sided PSD (g²/Hz) of the accelerometers in turbulence at q̄ (psf),
    U (fps), at ``frequency_hz`` (default 0–40 Hz, 4001 points); the filter's
    Table 4 column nearest ``reference_speed_fps`` (default U)."""
    f = np.linspace(0.0, 40.0, 4001) if frequency_hz is None else check_frequencies(frequency_hz)
    reference_speed_fps = velocity_fps if reference_speed_fps is None else reference_speed_fps
    (A, B, C, D), reached, chosen, condition = _noise_system(model, q_psf, velocity_fps, reference_speed_fps, sensors)
    q, velocity, reference = condition
    if np.linalg.eigvals(reached[0]).real.max() >= -MARGINAL_GROWTH:
        raise _unbounded(condition, reached[0])
    strictly_proper = evaluate(A, B, C, None, 2 * np.pi * f)[..., 0]
    complete = strictly_proper + D[:, 0]
    return TurbulencePsd(
        frequency_hz=f,
        sensors=chosen,
        psd_g2_per_hz=2 * np.abs(strictly_proper) ** 2,
        psd_with_feedthrough_g2_per_hz=2 * np.abs(complete) ** 2,
        q_psf=q,
        velocity_fps=velocity,
        reference_speed_fps=column_speed_fps(model, velocity, reference),
        short_names={name: model.short_name(name) for name in chosen},
    )
