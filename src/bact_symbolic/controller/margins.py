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
- ``phase_margin_deg``: the smallest phase lag φ (a lag of φ at every
  positive frequency) at which it is unstable (None if none up to 180 deg),
  and ``phase_lead_margin_deg`` the smallest lead. The loop with the
  constant factor e^{-jφ} is complex; at positive frequencies (Im s > 0) it
  lags by φ, at negative ones it leads. Its poles cannot cross the real
  axis in the right half-plane for 0 < φ < 180 deg (a real pole s > 0 needs
  e^{-jφ} L_j(s) = 1 with L_j(s) real), so a pole of Im s ≥ 0 turns unstable
  only through a lag crossing at s = jω, ω ≥ 0: the lag margin is where the
  largest growth rate of those poles crosses zero, and the lead margin where
  that of the poles of Im s ≤ 0 does (digital: of ln(z)/dt);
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
and just outside it is not. Where to look comes from the frequency
response: with factor f on loop j the closed loop has a pole at s = jω
exactly where f L_j(jω) = 1, L_j = 1 − 1/S_jj the loop's return ratio with
the others closed. So a real f crosses where S_jj(jω) is real (f =
S_jj/(S_jj − 1)), and a phase where Re S_jj(jω) = 1/2 (|L_j| = 1: at ω ≥ 0
a lag φ = arg L_j, or a lead φ = −arg L_j), both found on the
sensitivity's frequency grid (``_frequency_grid``, clustered
around the lightly damped poles of the loop and of loop j opened). Each
factor's range is sampled around those predicted crossings and, as a net
for what the grid may miss, at ``NET_POINTS`` samples (``PHASE_NET_POINTS``
for the phase), from its start up to the first unstable sample; the
eigenvalues decide.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bact_symbolic.analysis.flutter import SMALLEST_RTOL, first_crossing
from bact_symbolic.analysis.frequency import evaluate_at
from bact_symbolic.analysis.reach import reached_mask
from bact_symbolic.analysis.solvers import bounded_minimum
from bact_symbolic.analysis.stability import split_members
from bact_symbolic.controller.file import Controller
from bact_symbolic.controller.flutter import MARGINAL_GROWTH, LoopGrowth, s_plane, scan_until_unstable
from bact_symbolic.controller.loop import IllPosedLoop, close_loop, digital_scale
from bact_symbolic.errors import InputError
from bact_symbolic.model import Model, check_scalar

EPS = float(np.finfo(float).eps)
#: The largest gain factor searched (60 dB).
GAIN_LIMIT = 1000.0
#: Samples of each gain factor's range besides the predicted crossings (log-spaced for the upper gain).
NET_POINTS = 33
#: Samples of the phase lag's range, 0 to 180 deg, besides the predicted crossings (every 10 deg).
PHASE_NET_POINTS = 19
#: Relative offsets at which each predicted crossing is sampled (the prediction is refined to about 1e-9).
CLUSTER = np.array([-1e-2, -1e-3, -1e-5, 0.0, 1e-5, 1e-3, 1e-2])
#: Samples evaluated at a time while the range is scanned for its first unstable one.
SCAN_CHUNK = 12
#: The sensitivity is evaluated from the closed loop's eigenvectors where their condition number is below this.
MODAL_CONDITION = 1e6
#: A mode whose residue in S is within this many roundings of the modal sum's is one S does not have.
RESIDUE_ROUNDINGS = 64


@dataclass(frozen=True)
class LoopMargins:
    """Margins of one loop (a plant input), see the module docstring."""

    loop: str
    gain_margin_upper: float | None
    gain_margin_lower: float | None
    phase_margin_deg: float | None
    disk_margin: float
    phase_lead_margin_deg: float | None = None

    def as_dict(self) -> dict:
        """The issue's keys (the lead margin is in ``Margins.as_dict``)."""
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
            "phase_lead_margins_deg": {loop.loop: loop.phase_lead_margin_deg for loop in self.loops},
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

    def __call__(self, loop: int, factors: np.ndarray, half: int = 0) -> np.ndarray:
        """The growth rate (1/s, minus the marginal one) with ``factors`` on that loop;
        ``half`` +1 (-1): of the poles with Im s ≥ 0 (≤ 0) only, the lag's (lead's) of a
        complex factor e^{-jφ} (module docstring)."""
        f = np.ones((factors.size, len(self.growth.u_cols)), dtype=np.result_type(factors, float))
        f[:, loop] = factors.reshape(-1)
        try:
            matrices = self.growth.close(*self.plant, factors=f)
        except IllPosedLoop:
            if factors.size == 1:
                # a factor at which I - D_c D_plant is singular: a pole passes through infinity there
                # (found by review: the search sampled 1/(D_c D_plant) exactly and refused a sound loop)
                return np.full(1, np.inf)
            return np.concatenate([self(loop, factor, half) for factor in factors.reshape(-1, 1)])
        values = np.linalg.eigvals(matrices)
        if self.growth.controller.digital:
            values = s_plane(values, self.growth.controller.dt)
        # (a multiple pole on the boundary, a chain of integrators, split by rounding past the band: none)
        rates = np.where(
            split_members(values, MARGINAL_GROWTH, digital_scale(self.growth.controller.dt)), -np.inf, values.real
        )
        rates = rates if not half else np.where(half * values.imag >= 0, rates, -np.inf)
        return np.maximum(rates.max(axis=-1), self.outside) - MARGINAL_GROWTH

    def opened(self, loop: int) -> np.ndarray:
        """The closed loop's eigenvalues (s-plane) with that loop open (factor 0), the others closed."""
        f = np.ones((1, len(self.growth.u_cols)))
        f[0, loop] = 0.0
        values = np.linalg.eigvals(self.growth.close(*self.plant, factors=f))[0]
        return s_plane(values, self.growth.controller.dt) if self.growth.controller.digital else values


def _around(net: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """A factor's samples: the net and, within its range, each predicted crossing's cluster, sorted."""
    low, high = float(net[0]), float(net[-1])
    centres = centres[(centres >= low) & (centres <= high)]  # (NaN and other ranges' crossings dropped)
    cluster = (centres[:, None] * (1 + CLUSTER)).ravel()
    return np.unique(np.clip(np.concatenate([net, cluster]), low, high))


def _first_crossing(growth, grid: np.ndarray, rtol: float) -> float | None:
    """``first_crossing`` on ``grid``, whose samples are evaluated a chunk at a
    time from its start up to the first unstable one (it looks no further)."""
    scanned, known = scan_until_unstable(lambda part: (np.asarray(growth(part), dtype=float),), grid, SCAN_CHUNK)
    return first_crossing(lambda x: known if x is scanned else growth(x), scanned, rtol)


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
    # a loop not well posed as it is is refused (IllPosedLoop), also where singular to working precision only:
    # unit factors take close_arrays' test (found by review: the fast path's inverse took 1 - D_c D = -4e-16)
    growth.close(*factor_growth.plant, np.ones(len(controller.outputs)))
    stable = bool(factor_growth(0, np.ones(1))[0] <= 0)
    if not stable:
        loops = tuple(LoopMargins(name, 1.0, 1.0, 0.0, 0.0, 0.0) for name in controller.outputs)
        return Margins(q, velocity, controller.source, False, loops, 0.0, limit)
    S = _input_sensitivity(model, controller, q, velocity, factor_growth)
    loops = []
    for j, name in enumerate(controller.outputs):

        def along(x, j=j):
            return factor_growth(j, np.asarray(x))

        gains, phases = S.crossings(j)
        upper = _first_crossing(along, _around(np.geomspace(1.0, limit, NET_POINTS), gains), rtol)
        lower = _first_crossing(
            lambda t, j=j: along(1.0 - np.asarray(t)), _around(np.linspace(0.0, 1.0, NET_POINTS), 1.0 - gains), rtol
        )
        lags, leads = phases
        phase, lead = (
            _first_crossing(
                lambda phi, j=j, half=half: factor_growth(j, np.exp(-1j * np.radians(np.asarray(phi))), half),
                _around(np.linspace(0.0, 180.0, PHASE_NET_POINTS), predicted),
                rtol,
            )
            for half, predicted in ((1, lags), (-1, leads))
        )
        disk = 1.0 / S.peak(lambda M, j=j: np.abs(M[..., j, j] - 0.5))
        loops.append(
            LoopMargins(
                loop=name,
                gain_margin_upper=upper,
                gain_margin_lower=None if lower is None else 1.0 - lower,
                phase_margin_deg=phase,
                disk_margin=disk,
                phase_lead_margin_deg=lead,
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

    def __init__(self, A, B, C, D, dt: float, factor_growth: _FactorGrowth) -> None:
        self.A, self.B, self.C, self.D, self.dt = A, B, C, D, dt
        self.factor_growth = factor_growth
        poles, vectors = np.linalg.eig(A)
        #: S = Σ_k (C v_k)(w_kᵀ B)/(s − λ_k) + D from A's eigenvectors once, where they are well
        #: conditioned (the peak's refinement asks for one frequency at a time); else ``evaluate_at``
        self._modal = None
        try:
            inverse = np.linalg.inv(vectors)
        except np.linalg.LinAlgError:  # (a defective A: evaluate_at solves it)
            inverse = None
        # the 1-norm condition number, from the inverse the sum needs anyway (an SVD costs more)
        condition = np.linalg.norm(vectors, 1) * np.linalg.norm(inverse, 1) if inverse is not None else np.inf
        if condition < MODAL_CONDITION:
            left, right = C @ vectors, inverse @ B
            # a closed-loop pole the loop signal does not see (an integrator of an accelerometer, whose
            # double zero at s = 0 cancels it; a controller state that feeds nothing back) has no residue
            # in S; its computed one is rounding, which divided by s − λ at ω = 0 made the disk margin
            # 0.18 for 1.98, or NaN (found by review): such modes are left out of the sum
            residue = np.abs(left).max(axis=0) * np.abs(right).max(axis=1)
            rounding = RESIDUE_ROUNDINGS * EPS * condition * np.abs(C).max() * np.abs(B).max()
            seen = residue > rounding
            self._modal = (poles[seen], left[:, seen], right[seen])
        self.poles = poles
        self.grid = _off_poles(_frequency_grid(poles, dt), poles, dt)
        self.values = self(self.grid)

    def __call__(self, omega: np.ndarray) -> np.ndarray:
        points = np.exp(1j * omega * self.dt) if self.dt > 0 else 1j * omega
        if self._modal is None:
            return evaluate_at(self.A, self.B, self.C, self.D, points)
        poles, left, right = self._modal
        return np.einsum("ik,fk,kj->fij", left, 1.0 / (points[:, None] - poles), right) + self.D

    def crossings(self, loop: int) -> tuple[np.ndarray, np.ndarray]:
        """The loop's predicted crossings (module docstring): the real factors
        f at which the closed loop with f on that loop has a pole on the
        stability boundary, and the phase lags and leads φ (deg, 0 to 180) at
        which a lag (lead) of φ does. From S_jj on the grid, with clusters added around the lightly
        damped poles of the loop opened (where its return ratio moves fast);
        each zero refined between its two samples by false position."""
        extra = _off_poles(_clusters(self.factor_growth.opened(loop), self.grid[-1]), self.poles, self.dt)
        # (the clusters clip at 0 and meet the grid: each frequency once, or equal neighbours make false minima)
        omega, first = np.unique(np.concatenate([self.grid, extra]), return_index=True)
        S = np.concatenate([self.values[:, loop, loop], self(extra)[:, loop, loop]])[first]

        def S_at(w: np.ndarray) -> np.ndarray:
            return self(w)[:, loop, loop]

        # real factors: where S_jj is real; at ω = 0 and at the top of a digital grid (z = ±1) it is;
        # at s → ∞ its value is the feed-through
        ends = [S[0], S[-1] if self.dt > 0 else self.D[loop, loop]]
        real = np.concatenate([ends, _zeros(omega, S, S_at, lambda x: x.imag)])
        with np.errstate(all="ignore"):
            gains = (real / (real - 1)).real
            ratio = 1 - 1 / _zeros(omega, S, S_at, lambda x: x.real - 0.5)
        gains = gains[np.isfinite(gains)]
        # at ω ≥ 0 a lag φ meets e^{-jφ} L_j = 1 where arg L_j = φ; a lead where arg L_j = -φ
        angles = np.degrees(np.angle(ratio[np.isfinite(ratio)]))
        return gains, (angles[angles >= 0], -angles[angles <= 0])

    def peak(self, measure) -> float:
        """sup over ω of ``measure(S(ω))``: the grid's largest values refined by bounded maximization
        (``solvers.bounded_minimum``, scipy's bounded method step for step, without importing scipy.optimize),
        and for a continuous loop the limit s → ∞, where S is its feed-through (found by review: with
        D_c D_plant > 0 the peak is there, a pole through infinity, and the disk passed the gain margin)."""
        values = np.asarray(measure(self.values), dtype=float)
        best = float(values.max())
        if self.dt == 0:
            best = max(best, float(np.asarray(measure(self.D[None]), dtype=float)[0]))
        top = np.argsort(values)[::-1][:3]
        for k in top:
            low, high = self.grid[max(k - 1, 0)], self.grid[min(k + 1, self.grid.size - 1)]
            if high <= low:
                continue
            result = bounded_minimum(
                lambda w: -float(measure(self(np.array([w])))[0]), low, high, xatol=1e-9 * max(high, 1.0)
            )
            best = max(best, -float(result.fun))
        return best


def _zeros(omega: np.ndarray, S: np.ndarray, S_at, part) -> np.ndarray:
    """S_jj where the real function ``part(S_jj)`` of ω changes sign between
    two samples (or is zero at one), and where it has two zeros between two
    samples (a local minimum of its magnitude on the grid that, minimized
    between its neighbours, changes sign); each zero refined by three rounds
    of false position (batched: ``S_at`` evaluates S_jj at ω)."""
    h = part(S)
    k = np.nonzero((np.sign(h[:-1]) != np.sign(h[1:])) & np.isfinite(h[:-1]) & np.isfinite(h[1:]))[0]
    lo, hi, h_lo, h_hi = omega[k], omega[k + 1], h[k], h[k + 1]
    # a pair of zeros between two samples (a narrow loop of the Nyquist curve, finer than the grid)
    # leaves no sign change: where |h| has a local minimum without one, minimize h's magnitude on
    # its side (golden section, batched) and, where it changes sign there, bracket both zeros
    a = np.abs(h)
    inner = np.arange(1, h.size - 1)
    m = inner[
        (a[inner] < a[inner - 1])
        & (a[inner] <= a[inner + 1])
        & np.isfinite(a[inner - 1])
        & np.isfinite(a[inner + 1])
        & (np.sign(h[inner - 1]) == np.sign(h[inner]))
        & (np.sign(h[inner + 1]) == np.sign(h[inner]))
    ]
    if m.size:
        side = np.sign(h[m])
        left, right = _golden_section(lambda w: side * part(S_at(w)), omega[m - 1], omega[m + 1], 40)
        x = (left + right) / 2
        h_x = part(S_at(x))
        pair = np.sign(h_x) == -side
        if np.any(pair):
            m, x, h_x = m[pair], x[pair], h_x[pair]
            lo = np.concatenate([lo, omega[m - 1], x])
            hi = np.concatenate([hi, x, omega[m + 1]])
            h_lo = np.concatenate([h_lo, h[m - 1], h_x])
            h_hi = np.concatenate([h_hi, h_x, h[m + 1]])
    values = S[k]  # (empty where there is no zero; else the rounds below replace it)
    for _ in range(3):
        with np.errstate(all="ignore"):
            x = np.where(h_hi != h_lo, lo + (hi - lo) * h_lo / (h_lo - h_hi), lo)
        x = np.clip(np.where(np.isfinite(x), x, lo), lo, hi)
        values = S_at(x) if x.size else values
        h_x = part(values)
        left = np.sign(h_x) == np.sign(h_lo)
        lo, h_lo = np.where(left, x, lo), np.where(left, h_x, h_lo)
        hi, h_hi = np.where(left, hi, x), np.where(left, h_hi, h_x)
    return values


def _input_sensitivity(
    model: Model, controller: Controller, q: float, velocity: float, factor_growth: _FactorGrowth
) -> _Sensitivity:
    loop = close_loop(model, controller, q, velocity)
    columns = [loop.inputs.index(name) for name in controller.outputs]
    rows = [loop.outputs.index(name) for name in controller.outputs]  # the total command at each input
    B, C, D = loop.B[:, columns], loop.C[rows], loop.D[np.ix_(rows, columns)]
    reached = reached_mask(loop.A, B)  # (the turbulence filter is not: its double pole is defective)
    return _Sensitivity(loop.A[np.ix_(reached, reached)], B[reached], C[:, reached], D, loop.dt, factor_growth)


#: A frequency whose point (s = jω, z = e^{jω dt}) lies within this (relative) of a closed-loop pole, rounding,
#: is left out (a lightly damped pole near the axis, well above rounding, keeps its peak: found by review).
ON_A_POLE = 1e3 * EPS


def _off_poles(omega: np.ndarray, poles: np.ndarray, dt: float) -> np.ndarray:
    """The frequencies (rad/s) whose point is not on a closed-loop pole: in a stable loop only a pole
    the loop signal does not see lies on the boundary (an integrator's at s = 0, z = 1, whose zero
    cancels it), and S, finite there, evaluated at it is rounding (found by review: a digital
    integrator's S(z = 1) came out −0.75 for 0.995, and the disk margin 0.80 for 0.85, where the
    ill-conditioned eigenvectors keep the modal sum, which leaves such modes out, from being used)."""
    points = np.exp(1j * omega * dt) if dt > 0 else 1j * omega
    distance = np.abs(points[:, None] - poles[None, :]).min(axis=1, initial=np.inf)
    return omega[distance > ON_A_POLE * np.maximum(np.abs(points), 1.0)]


def _frequency_grid(poles: np.ndarray, dt: float) -> np.ndarray:
    """ω (rad/s): logarithmic over the closed loop's ``poles`` (its
    eigenvalues), plus clusters around each lightly damped one; [0, π/dt]
    for a digital loop."""
    if dt > 0:
        poles = s_plane(poles, dt)
        top = np.pi / dt
    else:
        top = 10 * max(float(np.abs(poles).max()), 1.0)
    return np.unique(np.concatenate([np.array([0.0]), np.geomspace(1e-3, top, 2000), _clusters(poles, top)]))


def _clusters(poles: np.ndarray, top: float) -> np.ndarray:
    """ω (rad/s) around each lightly damped pole (s-plane) below ``top``: 201 points over ±20 times its damping."""
    parts = [np.zeros(0)]
    for pole in poles:
        w0, width = abs(pole.imag), max(abs(pole.real), 1e-9)
        if 0 < w0 < top and width < w0:
            parts.append(np.clip(w0 + width * np.linspace(-20, 20, 201), 0.0, top))
    return np.concatenate(parts)


# ---------------------------------------------------------------- μ for diagonal complex perturbations


def mu_upper_bound(M: np.ndarray, rounds: int = 4, iterations: int = 40) -> np.ndarray:
    """inf over positive diagonal D of σ̄(D M D⁻¹), batched over leading axes:
    an upper bound of μ for diagonal complex perturbations (equal to μ for
    up to three). For two loops in closed form: D = diag(1, d) leaves det M
    and the diagonal as they are and makes the squared Frobenius norm
    |m₁₁|² + |m₂₂|² + |m₁₂|²/d² + |m₂₁|²d², least at d² = |m₁₂/m₂₁|, and σ̄² =
    (F + √(F² − 4|det M|²))/2 grows with it. For more, log σ̄(e^X M e^-X) is
    convex in the diagonal X; it is minimized one coordinate at a time by
    golden-section search, from Osborne's balancing of |M|."""
    M = np.asarray(M, dtype=complex)
    m = M.shape[-1]
    if m == 1:
        return np.abs(M[..., 0, 0])
    if m == 2:
        a, b, c, e = M[..., 0, 0], M[..., 0, 1], M[..., 1, 0], M[..., 1, 1]
        frobenius = np.abs(a) ** 2 + np.abs(e) ** 2 + 2 * np.abs(b * c)
        determinant = np.abs(a * e - b * c) ** 2
        return np.sqrt((frobenius + np.sqrt(np.maximum(frobenius**2 - 4 * determinant, 0.0))) / 2)
    x = _osborne(np.abs(M))

    def value(x):
        scaled = np.exp(x)[..., :, None] * M * np.exp(-x)[..., None, :]
        gram = np.swapaxes(scaled.conj(), -1, -2) @ scaled  # σ̄² is its largest eigenvalue
        return np.sqrt(np.maximum(np.linalg.eigvalsh(gram)[..., -1], 0.0))

    for _ in range(rounds):
        for i in range(1, m):  # the first scale stays 1 (only ratios matter)
            low, high = _golden_section(
                lambda c, i=i, x=x: value(_with(x, i, c)), x[..., i] - 6.0, x[..., i] + 6.0, iterations
            )
            x = _with(x, i, (low + high) / 2)
    return np.minimum(value(x), value(np.zeros_like(x)))


def _golden_section(f, low: np.ndarray, high: np.ndarray, iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """Golden-section search for minima of ``f`` (batched: arrays in, arrays out) on [low, high]
    elementwise; the bracket after ``iterations`` steps."""
    golden = (math.sqrt(5) - 1) / 2
    for _ in range(iterations):
        a, b = high - golden * (high - low), low + golden * (high - low)
        fa, fb = f(a), f(b)
        low, high = np.where(fa < fb, low, a), np.where(fa < fb, b, high)
    return low, high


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
