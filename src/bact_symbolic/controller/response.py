"""Closed-loop responses: frequency response from the plant inputs, and the
RMS of sensors, commands and surface motion in tunnel turbulence.

Frequency responses are per degree of command, as the open-loop ones
(``analysis.frequency``): g/deg for accelerometers, deg/deg for angles,
deg/s per deg for rates, ft/deg for plunge. An input the controller drives
is a command added to the controller's (u = K y + r); the others are the
plant's inputs as they are. A digital loop's response is that of the
sampled system with held inputs, z = e^{jω dt}, up to the Nyquist
frequency 1/(2 dt).

Turbulence (``analysis.turbulence``'s convention: η unit-intensity white
noise, the Eq 24 filter at the Table 4 column nearest the reference speed):
continuous loops by the Lyapunov equation of the closed loop's strictly
proper part (the white ẇ_g feed-through of the accelerations is excluded
from the RMS, as open-loop; the controller still reads it); digital loops
at the sampling instants, with the turbulence's exact discrete covariance
over a sample (Van Loan) and sensors sampled without the white
feed-through (an anti-aliasing filter), by the discrete Lyapunov equation.

A loop with a pole on the stability boundary (within the flutter analyses'
marginal band: a controller's exact integrator) has a stationary response
only where that pole is hidden from it: not driven by the inputs asked for
(an integrator of an accelerometer, whose double zero at s = 0 cancels it)
or not seen by the outputs (an integrator that feeds nothing back). Then the
response is that of the loop's other modes (``_without_hidden_marginal``);
else it is refused as marginally stable.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from bact_symbolic.analysis.flutter import mass_singularity_at, past_mass_singularity
from bact_symbolic.analysis.flutter_search import MARGINAL_GROWTH
from bact_symbolic.analysis.frequency import (
    FrequencyResponse,
    check_frequencies,
    evaluate_at,
    followed_phase_deg,
    phase_defined,
    rounding_floor,
)
from bact_symbolic.analysis.reach import reached_mask
from bact_symbolic.analysis.signals import per_degree
from bact_symbolic.analysis.stability import on_boundary, split_spread
from bact_symbolic.analysis.turbulence import CONVENTION, column_speed_fps, output_variance
from bact_symbolic.controller.file import Controller
from bact_symbolic.controller.loop import (
    ClosedLoop,
    close_loop,
    digital_scale,
    loop_indices,
    s_plane,
    surface_states,
)
from bact_symbolic.errors import InputError, ModelAnswerError
from bact_symbolic.model import Model, check_scalar

EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class ClosedLoopRms:
    """RMS in turbulence of every closed-loop output at one condition, in
    ``units`` (g, rad, rad/s, ft); indexable by name."""

    rms: dict[str, float]
    units: dict[str, str]
    q_psf: float
    velocity_fps: float
    reference_speed_fps: float
    controller: str
    method: str
    convention: str = CONVENTION

    def __getitem__(self, name: str) -> float:
        return self.rms[name]


def _surface_inputs(model: Model, inputs) -> tuple[str, ...]:
    """Plant input names from surface names (``te``) or input names (``te_cmd``)."""
    commands = {surface: model.command_input(surface) for surface in model.surface_names}
    chosen = []
    for name in (inputs,) if isinstance(inputs, str) else inputs:
        command = commands.get(name, name)
        if command not in commands.values():
            raise InputError(f"unknown input {name!r}: choose from {', '.join(commands)}")
        chosen.append(command)
    if not chosen:
        raise InputError("no input given: choose from " + ", ".join(commands))
    return tuple(chosen)


def _surface_of(model: Model, command: str) -> str:
    """The surface a command input drives."""
    return next(j for j in model.surface_names if model.command_input(j) == command)


def default_inputs(model: Model, controller: Controller) -> tuple[str, ...]:
    """The surface commands the controller does not drive (all of them if it drives every one)."""
    commands = [model.command_input(surface) for surface in model.surface_names]
    remaining = tuple(name for name in commands if name not in controller.outputs)
    return remaining or tuple(commands)


#: Frequencies where a response lies within this many roundings (``rounding_floor``) of zero are
#: evaluated again by LU solves, which the floor bounds: the block solve's eigenvectors round by up
#: to their condition times eps (found by review: a closed loop's TEI at 0 Hz, a zero, came out at
#: ten floors from them and was given a phase, which the followed phase then started from).
NEAR_FLOOR = 1e4


def closed_loop_frequency_response(
    model: Model,
    controller: Controller,
    q_psf: float,
    velocity_fps: float,
    frequency_hz: ArrayLike,
    inputs: str | Iterable[str] | None = None,
    outputs: str | Iterable[str] | None = None,
    top_option: str = "frequency_hz",
    rounding: bool = False,
    follow_phase: bool = False,
) -> FrequencyResponse:
    """Closed-loop frequency response at q̄ (psf), U (fps) from surface
    commands (default: those the controller does not drive) to closed-loop
    outputs (default: the plant's), per degree of command, at
    ``frequency_hz`` (Hz). The loop must be stable; a digital loop's ends at
    the Nyquist frequency (a higher one is refused naming ``top_option``); with
    ``rounding``, the size of each entry's rounding too (``rounding_floor``);
    with ``follow_phase``, the phase followed between the frequencies (``followed_phase_deg``)."""
    f = check_frequencies(frequency_hz)
    chosen_inputs = default_inputs(model, controller) if inputs is None else _surface_inputs(model, inputs)
    loop, marginal = _stable_loop(model, controller, q_psf, velocity_fps)
    chosen_outputs = tuple(model.output_names) if outputs is None else _outputs(loop, outputs)
    if loop.digital and f.max() > 0.5 / loop.dt:
        raise InputError(
            f"{top_option}: a digital loop's response ends at the Nyquist frequency {0.5 / loop.dt:g} Hz, "
            f"got {f.max():g} Hz"
        )
    columns = [loop.inputs.index(name) for name in chosen_inputs]
    rows = [loop.outputs.index(name) for name in chosen_outputs]
    reached = reached_outputs(model, controller, q_psf, velocity_fps, loop)[np.ix_(rows, columns)]
    omega = 2 * np.pi * f
    points = np.exp(1j * omega * loop.dt) if loop.digital else 1j * omega
    seen = _seen_system(loop, loop.B[:, columns], loop.C[rows], marginal)
    system = (*seen, loop.D[np.ix_(rows, columns)])
    G = evaluate_at(*system, points)
    units = {name: per_degree(loop.output_units[name]) for name in chosen_outputs}
    factors = np.array([units[name][1] for name in chosen_outputs])[:, None]
    units = {name: unit for name, (unit, _) in units.items()}
    floor = None
    if rounding:
        floor = rounding_floor(*system, points)
        near = np.any(np.abs(G) <= NEAR_FLOOR * floor, axis=(1, 2))
        if near.any():  # (the floor bounds the rounding of LU solves: those frequencies are solved so)
            G[near] = evaluate_at(*system, points[near], method="solve")
        floor = floor * factors
    # an output no path reaches from an input responds not at all: exactly 0, no phase (found by review:
    # the rounding of a loop through a surface that moves nothing, 1e-16, was given phases)
    G[:, ~reached] = 0.0
    if floor is not None:
        floor[:, ~reached] = 0.0
    response = G * factors
    followed = None
    if follow_phase:

        def respond(more: np.ndarray) -> np.ndarray:
            at = np.exp(2j * np.pi * more * loop.dt) if loop.digital else 2j * np.pi * more
            return evaluate_at(*system, at) * factors

        followed = followed_phase_deg(f, response, phase_defined(response, rounding=floor), respond)
    inputs = tuple(_surface_of(model, name) for name in chosen_inputs)
    return FrequencyResponse(
        frequency_hz=f,
        response=response,
        inputs=inputs,
        outputs=chosen_outputs,
        units=units,
        q_psf=float(q_psf),
        velocity_fps=float(velocity_fps),
        rounding=floor,
        followed_phase=followed,
        short_names={name: model.short_name(name) for name in (*inputs, *chosen_outputs)},
    )


def reached_outputs(
    model: Model, controller: Controller, q_psf: float, velocity_fps: float, loop: ClosedLoop
) -> np.ndarray:
    """Whether a path of nonzero entries leads from each input of the closed loop ``loop`` (of
    ``controller`` at q̄ psf, U fps) to each of its outputs, (outputs, inputs): over the plant's
    continuous-time pattern at that condition and the controller's, whose graph a digital loop's
    sampling and delay leave as it is (e^{A dt} reaches what A reaches). Where none does, the
    response is zero exactly, whatever the rounding of the closed loop's arithmetic gives."""
    plant = model.matrices(q_psf, velocity_fps)
    u_cols, y_rows = loop_indices(plant, controller)
    n, m, p, order = plant.A.shape[-1], plant.B.shape[-1], plant.C.shape[-2], controller.order
    x, xc, u, y = 0, n, n + order, n + order + m  # the node blocks: plant and controller states, inputs, outputs
    graph = np.zeros((y + p, y + p), dtype=bool)  # graph[to, from]
    graph[x:xc, x:xc], graph[x:xc, u:y] = plant.A != 0, plant.B != 0
    graph[y:, x:xc], graph[y:, u:y] = plant.C != 0, plant.D != 0
    read = y + np.asarray(y_rows, dtype=int)
    driven = u + np.asarray(u_cols, dtype=int)
    graph[xc:u, xc:u] = controller.A != 0
    graph[np.ix_(np.arange(xc, u), read)] = controller.B != 0
    graph[np.ix_(driven, np.arange(xc, u))] = controller.C != 0
    graph[np.ix_(driven, read)] |= controller.D != 0
    # the closed loop's outputs as nodes: the plant's outputs, the driven commands, the surface states
    nodes = {name: y + k for k, name in enumerate(plant.outputs)}
    nodes |= {name: u + plant.inputs.index(name) for name in controller.outputs}
    nodes |= {name: x + plant.states.index(name) for name in loop.outputs if name in plant.states}
    targets = [nodes[name] for name in loop.outputs]
    reached = np.empty((len(loop.outputs), len(loop.inputs)), dtype=bool)
    for j, name in enumerate(loop.inputs):
        reached[:, j] = reached_mask(graph, np.eye(y + p)[:, [u + plant.inputs.index(name)]])[targets]
    return reached


def _outputs(loop: ClosedLoop, outputs) -> tuple[str, ...]:
    chosen = (outputs,) if isinstance(outputs, str) else tuple(outputs)
    for name in chosen:
        if name not in loop.outputs:
            raise InputError(f"unknown output {name!r}: choose from {', '.join(loop.outputs)}")
    if not chosen:
        raise InputError("no output given: choose from " + ", ".join(loop.outputs))
    return chosen


class UnstableLoop(InputError):
    """The closed loop is unstable at the asked condition: it has no bounded response there."""


class PastMassSingularity(ModelAnswerError):
    """The asked condition is at or past the plant's mass singularity: the model is not valid there."""


def _stable_loop(model, controller, q_psf, velocity_fps, reference_speed_fps=None) -> tuple[ClosedLoop, str | None]:
    """The closed loop at the condition, refused if unstable; and, where it is marginally stable (a pole
    within the flutter analyses' marginal band of the boundary), the refusal to give if that pole
    is not hidden from the response asked for (``_seen_system``), else None."""
    q = check_scalar("q_psf", q_psf, allow_zero=True)
    velocity = check_scalar("velocity_fps", velocity_fps)
    singular = mass_singularity_at(model, q, velocity)
    if singular is not None:  # (found by review: design's RMS past it said the loop was unstable)
        raise PastMassSingularity(past_mass_singularity(singular, q, velocity))
    loop = close_loop(model, controller, q, velocity, reference_speed_fps)
    values = np.linalg.eigvals(loop.A)
    s = s_plane(values, loop.dt) if loop.digital else values
    boundary = on_boundary(s, MARGINAL_GROWTH, digital_scale(loop.dt))  # (a Jordan chain's members, split, too)
    growth = float(s.real[~boundary].max(initial=-np.inf))
    where = f"the closed loop with {controller.source}"
    if growth > MARGINAL_GROWTH:
        raise UnstableLoop(f"{where} is unstable at {q:g} psf, {velocity:g} fps: its response is unbounded")
    if not boundary.any():
        return loop, None
    # stable to the flutter analyses (within MARGINAL_GROWTH), but a pole on the axis, computed within
    # rounding of it on either side (an exact integrator's came out at -1e-17 1/s on one machine)
    return loop, (
        f"{where} is marginally stable at {q:g} psf, {velocity:g} fps (a pole on the stability boundary that "
        "the response sees, such as a controller's exact integrator): it has no stationary response"
    )


def _seen_system(
    loop: ClosedLoop, B: np.ndarray, C: np.ndarray, marginal: str | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of the loop's response from the inputs ``B`` to the outputs ``C``: the loop's
    own where it is strictly stable (``marginal`` None), else with its marginal modes moved off the
    boundary where they are hidden from that response (``_without_hidden_marginal``); else
    ``marginal`` is raised."""
    if marginal is None:
        return loop.A, B, C

    def plane(value):  # (the s-plane: growth in 1/s)
        return s_plane(value, loop.dt) if loop.digital else value

    values = plane(np.linalg.eigvals(loop.A))
    scale = digital_scale(loop.dt)
    boundary, spread = values[on_boundary(values, MARGINAL_GROWTH, scale)], split_spread(values, scale)

    def is_stable(value: complex) -> bool:  # (a member of a split Jordan chain is not, wherever the sort puts it)
        s = complex(plane(value))
        return s.real < -MARGINAL_GROWTH and not np.any(np.abs(boundary - s) <= spread)

    moved = _without_hidden_marginal(loop.A, B, C, is_stable, 0.0 if loop.digital else None)
    if moved is None:
        raise UnstableLoop(marginal)
    return moved, B, C


#: The marginal modes are hidden where their block's response is within this many roundings of zero.
HIDDEN_ROUNDINGS = 64
#: Nor are they taken as hidden where a stable pole lies within this fraction of the matrix's largest entry of one.
HIDDEN_GAP = 1e-8


def _without_hidden_marginal(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, is_stable: Callable[[complex], bool], target: float | None
) -> np.ndarray | None:
    """A with its marginal modes (the eigenvalues ``is_stable`` rejects) moved to ``target`` (a
    z-plane pole; None: s = -max|λ|), where they take no part in the response from B to C; None
    where they do.

    In the real Schur form Zᵀ A Z = [[T₁₁, T₁₂], [0, T₂₂]] with the marginal modes first, the
    spectral projector onto them is P = Z₁(Z₁ᵀ − Y Z₂ᵀ), T₁₁Y − Y T₂₂ = −T₁₂, and their part of
    C(sI − A)⁻¹B is C Z₁ (sI − T₁₁)⁻¹ B_m, B_m = (Z₁ᵀ − Y Z₂ᵀ)B: zero where its Markov parameters
    C Z₁ T₁₁ᵏ B_m, k < m, are (to rounding: the subspaces are computed to about eps ‖A‖ over the gap
    between the two sets of eigenvalues). That holds for a mode not driven (an integrator of an
    accelerometer), one not seen, several of either kind, and a Jordan block (a chain of
    integrators) only where the chain as a whole is hidden (found by review: per-mode residues of
    a Jordan block split by rounding passed a chain whose command walks). Then the response, and
    the output covariance in white noise through B that it determines, are those of
    A + (μI − A)P, which has the marginal modes at μ and every other mode as A has it, in A's own
    coordinates (so the outputs keep the accuracy of a stable loop's)."""
    from scipy.linalg import schur, solve_sylvester

    n = A.shape[0]
    try:
        T, Z, m = schur(A, output="real", sort=lambda re, im: not is_stable(complex(re, im)))
    except np.linalg.LinAlgError:  # the reordering moved an eigenvalue across the test (found by fuzzing)
        return None
    if m == 0:
        return A
    if m == n:
        return None
    T11, T12, T22 = T[:m, :m], T[:m, m:], T[m:, m:]
    marginal, stable = np.linalg.eigvals(T11), np.linalg.eigvals(T22)
    gap = float(np.abs(stable[:, None] - marginal[None, :]).min())
    size = float(np.abs(A).max())
    if gap <= HIDDEN_GAP * size:
        return None  # a stable pole all but on a marginal one: the two are not separable
    Y = solve_sylvester(T11, -T22, -T12)
    onto = Z[:, :m].T - Y @ Z[:, m:].T  # (m, n): the marginal modes' coordinates along the others
    seen, driven = C @ Z[:, :m], onto @ B
    rounding = HIDDEN_ROUNDINGS * EPS * size / max(gap, EPS * size)
    scale = np.linalg.norm(C) * np.linalg.norm(B) * (1.0 + np.linalg.norm(Y))
    step = max(1.0, float(np.linalg.norm(T11)))
    power = np.eye(m)
    for k in range(m):  # the Markov parameters of the marginal block's response
        if np.abs(seen @ power @ driven).max(initial=0.0) > rounding * scale * step**k:
            return None
        power = T11 @ power
    mu = -float(np.abs(np.concatenate([marginal, stable])).max()) if target is None else target
    return A + (mu * np.eye(n) - A) @ (Z[:, :m] @ onto)


def closed_loop_rms(
    model: Model,
    controller: Controller,
    q_psf: float,
    velocity_fps: float = 400.0,
    reference_speed_fps: float | None = None,
) -> ClosedLoopRms:
    """RMS of every closed-loop output (sensors in g, commands and the driven
    surfaces' deflections in rad, rates in rad/s, pitch rad, plunge ft) in turbulence
    at q̄ (psf), U (fps), the filter's Table 4 column nearest ``reference_speed_fps``
    (default U; see the module docstring for continuous and digital loops)."""
    reference = check_scalar(
        "reference_speed_fps", velocity_fps if reference_speed_fps is None else reference_speed_fps
    )
    loop, marginal = _stable_loop(model, controller, q_psf, velocity_fps, reference)
    noise = loop.inputs.index(model.noise_input)
    if loop.digital:
        from scipy.linalg import solve_discrete_lyapunov

        plant = model.matrices(q_psf, velocity_fps, reference)
        n = plant.A.shape[-1]
        # the covariance over a sample as L Lᵀ: the drive of the states, for ``_seen_system``
        w, V = np.linalg.eigh(noise_covariance(plant.A, plant.B[:, [noise]], loop.dt))
        drive = np.zeros((loop.A.shape[0], n))
        drive[:n] = V * np.sqrt(np.maximum(w, 0.0))
        A, L, C = _seen_system(loop, drive, loop.C, marginal)
        P = solve_discrete_lyapunov(A, L @ L.T)
        variance = np.einsum("ij,jk,ik->i", C, P, C)
        method = (
            f"discrete lyapunov at the samples (dt {loop.dt:g} s), sensors sampled without the w_g_dot feed-through"
        )
    else:
        variance = output_variance(*_seen_system(loop, loop.B[:, [noise]], loop.C, marginal))
        method = "lyapunov, strictly proper part (w_g_dot feed-through excluded)"
    # the motion of a surface the controller does not drive is zero: not listed
    undriven = {
        name
        for surface, states in surface_states(model).items()
        if model.command_input(surface) not in controller.outputs
        for name in states
    }
    # a variance below zero by rounding is zero; by more, the solve failed (NaN: reported as a fault)
    floor = -1e-9 * float(np.max(np.abs(variance), initial=0.0))
    rms = {
        name: float(np.sqrt(max(v, 0.0))) if v >= floor else math.nan
        for name, v in zip(loop.outputs, variance, strict=True)
        if name not in undriven
    }
    return ClosedLoopRms(
        rms=rms,
        units={name: unit for name, unit in loop.output_units.items() if name in rms},  # (of those given: review)
        q_psf=float(q_psf),
        velocity_fps=float(velocity_fps),
        reference_speed_fps=column_speed_fps(model, float(velocity_fps), reference),
        controller=controller.source,
        method=method,
        convention=DIGITAL_CONVENTION if loop.digital else CONVENTION,
    )


#: The digital loop's variance: at the samples, of the plant driven by the same continuous noise.
DIGITAL_CONVENTION = (
    CONVENTION.split("; variance")[0] + "; variance at the samples = C P C^T with P = Phi P Phi^T + Q_d, "
    "Q_d = integral over one sample period of e^(A t) B B^T e^(A^T t) dt (the noise over a sample, exactly)"
)


def noise_covariance(A: np.ndarray, B: np.ndarray, dt: float) -> np.ndarray:
    """Covariance over one sample of x' = A x + B η, η unit-intensity white
    noise: ∫₀^dt e^{As} B Bᵀ e^{Aᵀs} ds (Van Loan's matrix exponential)."""
    from scipy.linalg import expm

    n = A.shape[-1]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A, B @ B.T, A.T
    E = expm(M * dt)
    Q = E[n:, n:].T @ E[:n, n:]
    return (Q + Q.T) / 2
