"""Stability margins of a closed loop, loop at a time at each plant input the
controller drives, and the multivariable disk margin.

The plant is open-loop unstable above flutter, which is the main case: no
margin here assumes a stable open loop. Each is found on the closed loop's
eigenvalues (continuous: Re s < 0; digital: |z| < 1) as a factor f on the
loop's signal (the command the controller sends to that input, the other
loops closed) varies:

- ``gain_margin_upper``: the smallest real f > 1 at which the loop is
  unstable (None if it stays stable up to ``GAIN_LIMIT``);
- ``gain_margin_lower``: the largest real f < 1, down to 0 (the loop open),
  at which it is unstable (None if it stays stable);
- ``phase_margin_deg``: the smallest phase lag φ, f = e^{-jφ}, at which it is
  unstable (None if none up to 180 deg); the closed loop is then complex,
  and its eigenvalues decide as well (lag and lead are alike: their systems
  are complex conjugates);
- ``disk_margin``: the balanced (skew 0) disk margin α of that loop, the
  largest α for which every f in the disk {(2 + αδ)/(2 - αδ): |δ| < 1}
  keeps it stable, α = 1/‖S_jj - 1/2‖∞ with S = (I - K P)⁻¹ at the plant
  input (u = K y convention); it guarantees gains in
  [(2 - α)/(2 + α), (2 + α)/(2 - α)] and phases ±2 atan(α/2) together.

The multivariable disk margin lets every loop's factor vary independently in
the disk at once: α = 1/sup_ω μ(S - I/2), μ for diagonal complex
perturbations, bounded from above by optimized diagonal scaling (exact for
up to three loops, and never optimistic). Frequencies: s = jω, or
z = e^{jω dt} up to the Nyquist frequency for a digital loop.

Every crossing is found by ``analysis.flutter.first_crossing`` on the
largest growth rate, so the loop just inside the reported factor is stable
and just outside it is not.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bact_symbolic.analysis.flutter import SMALLEST_RTOL, first_crossing
from bact_symbolic.analysis.frequency import evaluate_at
from bact_symbolic.controller.file import Controller
from bact_symbolic.controller.flutter import MARGINAL_GROWTH, LoopGrowth, s_plane
from bact_symbolic.controller.loop import close_loop
from bact_symbolic.errors import InputError
from bact_symbolic.model import Model, check_scalar

#: The largest gain factor searched (60 dB).
GAIN_LIMIT = 1000.0
#: Samples of each factor's scan before Brent (log-spaced for the upper gain).
SCAN_POINTS = 241


@dataclass(frozen=True)
class LoopMargins:
    """Margins of one loop (a plant input), see the module docstring."""

    loop: str
    gain_margin_upper: float | None
    gain_margin_lower: float | None
    phase_margin_deg: float | None
    disk_margin: float

    def as_dict(self) -> dict:
        return {
            "loop": self.loop,
            "gain_margin_upper": self.gain_margin_upper,
            "gain_margin_lower": self.gain_margin_lower,
            "phase_margin_deg": self.phase_margin_deg,
            "disk_margin": self.disk_margin,
        }


@dataclass(frozen=True)
class Margins:
    """The margins at one condition: per loop and multivariable (``disk_margin``,
    with the gain range and phase it guarantees in every loop at once).
    ``stable`` is the nominal closed loop's stability; when it is unstable
    every margin is zero (factor 1, no phase, no disk)."""

    q_psf: float
    velocity_fps: float
    controller: str
    stable: bool
    loops: tuple[LoopMargins, ...]
    disk_margin: float
    gain_limit: float

    @property
    def disk_gain_range(self) -> tuple[float, float]:
        return disk_gains(self.disk_margin)

    @property
    def disk_phase_deg(self) -> float:
        return disk_phase_deg(self.disk_margin)

    def as_dict(self) -> dict:
        low, high = self.disk_gain_range
        return {
            "q_psf": self.q_psf,
            "velocity_fps": self.velocity_fps,
            "controller": self.controller,
            "stable": self.stable,
            "loops": [loop.as_dict() for loop in self.loops],
            "disk_margin": self.disk_margin,
            "disk_gain_range": [low, high if math.isfinite(high) else None],
            "disk_phase_deg": self.disk_phase_deg,
            "gain_limit": self.gain_limit,
        }


def disk_gains(alpha: float) -> tuple[float, float]:
    """The gain factors a balanced disk of size α guarantees."""
    if alpha >= 2:
        return 0.0, math.inf
    return (2 - alpha) / (2 + alpha), (2 + alpha) / (2 - alpha)


def disk_phase_deg(alpha: float) -> float:
    """The phase (deg, either sign) a balanced disk of size α guarantees."""
    return math.degrees(2 * math.atan(alpha / 2))


class _FactorGrowth:
    """Largest closed-loop growth rate (1/s) as one loop's factor varies, at one condition."""

    def __init__(self, growth: LoopGrowth, q: float) -> None:
        self.growth = growth
        A, B, C, D, outside = growth.plant(np.float64(q))
        self.plant = (A, B, C, D)
        self.outside = float(growth.outside_growth(A, outside))

    def __call__(self, loop: int, factors: np.ndarray) -> np.ndarray:
        f = np.ones((factors.size, len(self.growth.u_cols)), dtype=np.result_type(factors, float))
        f[:, loop] = factors.reshape(-1)
        matrices = self.growth.close(*self.plant, factors=f)
        values = np.linalg.eigvals(matrices)
        if self.growth.controller.digital:
            values = s_plane(values, self.growth.controller.dt)
        return np.maximum(values.real.max(axis=-1), self.outside) - MARGINAL_GROWTH


def margins(
    model: Model,
    controller: Controller,
    q_psf: float,
    velocity_fps: float = 400.0,
    gain_limit: float = GAIN_LIMIT,
    rtol: float = 1e-6,
) -> Margins:
    """Loop-at-a-time gain, phase and disk margins at each plant input the
    controller drives, and the multivariable disk margin, at q̄ (psf), U (fps)."""
    q = check_scalar("q_psf", q_psf, allow_zero=True)
    velocity = check_scalar("velocity_fps", velocity_fps)
    limit = check_scalar("gain_limit", gain_limit)
    rtol = check_scalar("rtol", rtol)
    if not SMALLEST_RTOL <= rtol < 0.01:  # (the margins are searched to this relative tolerance)
        raise InputError(f"rtol must be in [4 eps, 0.01), got {rtol!r}")
    if limit <= 1:
        raise InputError(f"gain_limit must be above 1, got {limit:g}")
    growth = LoopGrowth(model, controller, velocity)
    factor_growth = _FactorGrowth(growth, q)
    stable = bool(factor_growth(0, np.ones(1))[0] <= 0)
    if not stable:
        loops = tuple(LoopMargins(name, 1.0, 1.0, 0.0, 0.0) for name in controller.outputs)
        return Margins(q, velocity, controller.source, False, loops, 0.0, limit)
    S = _input_sensitivity(model, controller, q, velocity)
    loops = []
    for j, name in enumerate(controller.outputs):

        def along(x, j=j):
            return factor_growth(j, np.asarray(x))

        upper = first_crossing(along, np.geomspace(1.0, limit, SCAN_POINTS), rtol)
        lower = first_crossing(lambda t, j=j: along(1.0 - np.asarray(t)), np.linspace(0.0, 1.0, SCAN_POINTS), rtol)
        phase = first_crossing(
            lambda phi, j=j: along(np.exp(-1j * np.radians(np.asarray(phi)))), np.linspace(0.0, 180.0, 181), rtol
        )
        disk = 1.0 / S.peak(lambda M, j=j: np.abs(M[..., j, j] - 0.5))
        loops.append(
            LoopMargins(
                loop=name,
                gain_margin_upper=upper,
                gain_margin_lower=None if lower is None else 1.0 - lower,
                phase_margin_deg=phase,
                disk_margin=disk,
            )
        )
    identity = np.eye(len(controller.outputs))
    multivariable = 1.0 / S.peak(lambda M: mu_upper_bound(M - identity / 2))
    return Margins(q, velocity, controller.source, True, tuple(loops), multivariable, limit)


# ---------------------------------------------------------------- the input sensitivity


class _Sensitivity:
    """S = (I - K P)⁻¹ at the plant input on a frequency grid, from the
    closed loop (the response of the total command to a command added at the
    plant input), and the peak of a function of it over frequency."""

    def __init__(self, A, B, C, D, dt: float) -> None:
        self.A, self.B, self.C, self.D, self.dt = A, B, C, D, dt
        self.grid = _frequency_grid(A, dt)
        self.values = self(self.grid)

    def __call__(self, omega: np.ndarray) -> np.ndarray:
        points = np.exp(1j * omega * self.dt) if self.dt > 0 else 1j * omega
        return evaluate_at(self.A, self.B, self.C, self.D, points)

    def peak(self, measure) -> float:
        """sup over ω of ``measure(S(ω))``: the grid's largest values refined by bounded maximization."""
        from scipy.optimize import minimize_scalar

        values = np.asarray(measure(self.values), dtype=float)
        best = float(values.max())
        top = np.argsort(values)[::-1][:3]
        for k in top:
            low, high = self.grid[max(k - 1, 0)], self.grid[min(k + 1, self.grid.size - 1)]
            if high <= low:
                continue
            result = minimize_scalar(
                lambda w: -float(measure(self(np.array([w])))[0]),
                bounds=(low, high),
                method="bounded",
                options={"xatol": 1e-9 * max(high, 1.0)},
            )
            best = max(best, -float(result.fun))
        return best


def _input_sensitivity(model: Model, controller: Controller, q: float, velocity: float) -> _Sensitivity:
    loop = close_loop(model, controller, q, velocity)
    columns = [loop.inputs.index(name) for name in controller.outputs]
    rows = [loop.outputs.index(name) for name in controller.outputs]  # the total command at each input
    return _Sensitivity(loop.A, loop.B[:, columns], loop.C[rows], loop.D[np.ix_(rows, columns)], loop.dt)


def _frequency_grid(A: np.ndarray, dt: float) -> np.ndarray:
    """ω (rad/s): logarithmic over the closed loop's poles, plus clusters
    around each lightly damped one; [0, π/dt] for a digital loop."""
    values = np.linalg.eigvals(A)
    if dt > 0:
        values = s_plane(values, dt)
        top = np.pi / dt
    else:
        top = 10 * max(float(np.abs(values).max()), 1.0)
    parts = [np.array([0.0]), np.geomspace(1e-3, top, 2000)]
    for pole in values:
        w0, width = abs(pole.imag), max(abs(pole.real), 1e-9)
        if 0 < w0 < top and width < w0:
            parts.append(np.clip(w0 + width * np.linspace(-20, 20, 201), 0.0, top))
    return np.unique(np.concatenate(parts))


# ---------------------------------------------------------------- μ for diagonal complex perturbations


def mu_upper_bound(M: np.ndarray, rounds: int = 4, iterations: int = 40) -> np.ndarray:
    """inf over positive diagonal D of σ̄(D M D⁻¹), batched over leading axes:
    an upper bound of μ for diagonal complex perturbations (equal to μ for
    up to three). log σ̄(e^X M e^-X) is convex in the diagonal X; it is
    minimized one coordinate at a time by golden-section search, from
    Osborne's balancing of |M|."""
    M = np.asarray(M, dtype=complex)
    m = M.shape[-1]
    if m == 1:
        return np.abs(M[..., 0, 0])
    x = _osborne(np.abs(M))
    golden = (math.sqrt(5) - 1) / 2

    def value(x):
        scaled = np.exp(x)[..., :, None] * M * np.exp(-x)[..., None, :]
        return np.linalg.norm(scaled, ord=2, axis=(-2, -1))

    for _ in range(rounds):
        for i in range(1, m):  # the first scale stays 1 (only ratios matter)
            low, high = x[..., i] - 6.0, x[..., i] + 6.0
            for _ in range(iterations):
                a = high - golden * (high - low)
                b = low + golden * (high - low)
                fa, fb = value(_with(x, i, a)), value(_with(x, i, b))
                high = np.where(fa < fb, b, high)
                low = np.where(fa < fb, low, a)
            x = _with(x, i, (low + high) / 2)
    return np.minimum(value(x), value(np.zeros_like(x)))


def _with(x: np.ndarray, i: int, column: np.ndarray) -> np.ndarray:
    y = x.copy()
    y[..., i] = column
    return y


def _osborne(magnitude: np.ndarray, sweeps: int = 20) -> np.ndarray:
    """log D that balances |M| (row and column norms alike), batched."""
    m = magnitude.shape[-1]
    x = np.zeros(magnitude.shape[:-1])
    for _ in range(sweeps):
        for i in range(m):
            scaled = np.exp(x)[..., :, None] * magnitude * np.exp(-x)[..., None, :]
            row = scaled[..., i, :].sum(axis=-1) - scaled[..., i, i]
            column = scaled[..., :, i].sum(axis=-1) - scaled[..., i, i]
            ok = (row > 0) & (column > 0)
            x[..., i] += np.where(ok, 0.5 * np.log(np.where(ok, column, 1.0) / np.where(ok, row, 1.0)), 0.0)
    return x - x[..., :1]


def margins_over_q(
    model: Model, controller: Controller, q_psf: Sequence[float] | np.ndarray, velocity_fps: float = 400.0
) -> list[Margins]:
    """``margins`` at each q̄ (psf) of a grid."""
    return [margins(model, controller, float(q), velocity_fps) for q in np.asarray(q_psf, dtype=float).reshape(-1)]
