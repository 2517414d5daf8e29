"""LQG flutter-suppression design with python-control.

The design model is the plant at one condition (q̄, U) restricted to the
states the chosen surfaces' commands and the turbulence reach (the wing, the
chosen actuators, the turbulence filter; ``analysis.reach``): the
others are not driven by the loop and leave it unchanged.

- Regulator (``control.lqr``): minimizes
  ∫ [w_E (q̇ᵀ M_s q̇ + qᵀ K_s q) + w_u uᵀ u] dt, twice the wing's
  mechanical energy (M_s, K_s of Eq 9, ft·lb) against the commands (rad).
- Estimator (Kalman filter, by duality with ``control.lqr``): process noise
  the tunnel turbulence η (the model's own unit-intensity input) and a
  fictitious noise of intensity w_ν on each command (rad² s; the LTR knob:
  more of it recovers the regulator's loop at the plant input); sensor noise
  of intensity w_v on each sensor (g² s), plus the turbulence's white
  feed-through to the accelerations, correlated with η.
- Controller: x̂' = A x̂ + B u + L (y − C x̂ − D u), u = −K x̂, written as
  x_c' = (A − B K − L C + L D K) x_c + L y, u = −K x_c (u = K y as written:
  the sign is in the file).

The weights (``LqgWeights``) are ``energy`` w_E, ``control`` w_u,
``input_noise`` w_ν, ``sensor_noise`` w_v. Their defaults were chosen so
that the design at 170 psf, 400 fps with the TEI and TEO sensors and the TE
surface keeps the loop stable from 0 to beyond 1.3 q_f (the requirement is
0.5 to 1.3 q_f, 75.6 to 196.6 psf) with a disk margin above 1.1 there.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, fields, replace

import numpy as np

from bact_symbolic import ranges
from bact_symbolic.analysis.reach import reached_mask
from bact_symbolic.controller.file import Controller, command_inputs, make_controller
from bact_symbolic.errors import InputError, ModelAnswerError
from bact_symbolic.model import Model, check_scalar


@dataclass(frozen=True)
class LqgWeights:
    """LQG weights (see the module docstring): regulator ``energy`` and
    ``control`` (per rad²), estimator ``input_noise`` (rad² s) and
    ``sensor_noise`` (g² s)."""

    energy: float = 1.0
    control: float = 100.0
    input_noise: float = 1e-4
    sensor_noise: float = 1e-4

    def __post_init__(self) -> None:
        for f in fields(self):  # each in the --weights range: a zero or negative weight has no design
            ranges.LQG_WEIGHT.check(getattr(self, f.name), f"LqgWeights {f.name}")

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


#: The weights' names, in their order.
WEIGHT_NAMES = tuple(f.name for f in fields(LqgWeights))


def parse_weights(text: str | None, base: LqgWeights | None = None) -> LqgWeights:
    """``NAME=VALUE,...`` (names of ``LqgWeights``) over ``base`` (default the defaults)."""
    weights = base or LqgWeights()
    if text is None:
        return weights
    if not text.strip():  # (found by review: --weights "" ran with the defaults, as if not given)
        raise InputError(f"--weights: give NAME=VALUE pairs, NAME one of {', '.join(WEIGHT_NAMES)}")
    known = WEIGHT_NAMES
    changes = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in known:
            raise InputError(f"--weights: expected NAME=VALUE with NAME one of {', '.join(known)}, got {item!r}")
        if name in changes:
            raise InputError(f"--weights: {name} is given twice")
        changes[name] = float(ranges.LQG_WEIGHT.check(value, f"--weights {name}"))
    return replace(weights, **changes)


@dataclass(frozen=True)
class LqgDesign:
    """An LQG controller and how it was made: the design condition, signals,
    weights, the design model's states (the controller's state x_c estimates
    them), the regulator's and the estimator's poles (1/s, rad/s)."""

    controller: Controller
    q_psf: float
    velocity_fps: float
    sensors: tuple[str, ...]
    surfaces: tuple[str, ...]
    weights: LqgWeights
    states: tuple[str, ...]
    regulator_poles: np.ndarray
    estimator_poles: np.ndarray


def _names(chosen, valid, what: str) -> tuple[str, ...]:
    chosen = tuple(name.strip() for name in chosen.split(",")) if isinstance(chosen, str) else tuple(chosen)
    if not chosen:
        raise InputError(f"no {what} given: choose from {', '.join(valid)}")
    for name in chosen:
        if name not in valid:
            raise InputError(f"unknown {what} {name!r}: choose from {', '.join(valid)}")
    if len(set(chosen)) != len(chosen):
        raise InputError(f"a {what} is given twice: {', '.join(chosen)}")
    return chosen


def _stabilizes(solve: Callable, weights: LqgWeights) -> bool:
    """Whether the Riccati problem ``solve(weights)`` gives only stable poles (False where it has no solution)."""
    try:
        poles = solve(weights)[2]
    except InputError:
        return False
    return bool(np.all(np.real(poles) < 0))


def design_lqg(
    model: Model,
    q_psf: float,
    velocity_fps: float,
    sensors: str | Iterable[str],
    surfaces: str | Iterable[str],
    weights: LqgWeights | None = None,
    reference_speed_fps: float | None = None,
    source: str = "lqg design",
    made_with: Mapping[str, object] | None = None,
) -> LqgDesign:
    """An LQG controller reading ``sensors`` (model outputs) and driving
    ``surfaces`` (short names, ``te``), designed at q̄ (psf), U (fps); the
    turbulence model at ``reference_speed_fps`` (default U). ``made_with`` (the
    model folder and ``--set`` values the design was made with) goes into its design record."""
    import control

    weights = weights or LqgWeights()
    if not isinstance(weights, LqgWeights):  # a mapping of the weights' names
        unknown = [name for name in dict(weights) if name not in WEIGHT_NAMES]
        if unknown:
            raise InputError(f"weights: unknown weight {unknown[0]!r}: choose from {', '.join(WEIGHT_NAMES)}")
        weights = LqgWeights(**dict(weights))
    q = check_scalar("q_psf", q_psf, allow_zero=True)
    velocity = check_scalar("velocity_fps", velocity_fps)
    sensors = _names(sensors, model.output_names, "sensor")
    surfaces = _names(surfaces, model.surface_names, "surface")
    commands = tuple(model.command_input(surface) for surface in surfaces)
    _names(commands, command_inputs(model), "surface command")
    plant = model.matrices(q, velocity, reference_speed_fps)
    u = [plant.inputs.index(name) for name in commands]
    eta = plant.inputs.index(model.noise_input)
    y = [plant.outputs.index(name) for name in sensors]
    keep = np.nonzero(reached_mask(plant.A, plant.B, [*u, eta]))[0]
    A = plant.A[np.ix_(keep, keep)]
    B = plant.B[np.ix_(keep, u)]
    G = plant.B[np.ix_(keep, [eta])]
    C = plant.C[np.ix_(y, keep)]
    D = plant.D[np.ix_(y, u)]
    D_eta = plant.D[np.ix_(y, [eta])]
    states = tuple(plant.states[i] for i in keep)

    energy = _energy_weight(model, states, q, velocity)
    chosen = ", ".join(f"{k}={v:g}" for k, v in weights.as_dict().items())

    def riccati(*problem):
        try:
            return control.lqr(*problem)
        except (np.linalg.LinAlgError, ValueError) as error:  # (found by review: named no option)
            raise InputError(
                f"--weights: the LQG design at {q:g} psf, {velocity:g} fps with the weights {chosen} has no Riccati "
                f"solution to working precision ({' '.join(str(error).split())}): choose weights nearer the defaults"
            ) from None

    def regulator(w: LqgWeights):
        return riccati(A, B, w.energy * energy, w.control * np.eye(len(u)))

    def estimator(w: LqgWeights):
        # Kalman filter by duality: process noise G_w w, w = (eta, nu), and the
        # measurement noise D_eta eta + v, correlated with w through eta.
        G_w = np.hstack([G, B])
        W = np.diag([1.0, *([w.input_noise] * len(u))])
        noise = _symmetric(G_w @ W @ G_w.T)
        measurement = _symmetric(w.sensor_noise * np.eye(len(y)) + D_eta @ D_eta.T)
        return riccati(A.T, C.T, noise, measurement, G @ D_eta.T)

    K, _, regulator_poles = regulator(weights)
    L_T, _, estimator_poles = estimator(weights)
    L = L_T.T
    # where the surfaces cannot move an unstable mode (or the sensors not see it) the Riccati
    # equations keep it: the design would not stabilize the plant
    checks = (
        ("--surfaces", regulator_poles, regulator, f"stabilizable from the surfaces {', '.join(surfaces)}"),
        ("--sensors", estimator_poles, estimator, f"detectable with the sensors {', '.join(sensors)}"),
    )
    for option, poles, solve, what in checks:
        worst = complex(poles[np.argmax(np.real(poles))])
        if worst.real < 0:
            continue
        kept = f"the LQG design keeps a pole at {worst.real:.4g}{worst.imag:+.4g}j 1/s"
        if weights != LqgWeights() and _stabilizes(solve, LqgWeights()):
            # (found by review: with weights of 1e12 the Riccati solve lost the pole, and the sensors that
            # work with the default weights were said to be unable to see it)
            raise InputError(
                f"--weights: with the weights {chosen} {kept}, which the default weights remove: they are too far "
                "from the defaults for the Riccati solve to working precision"
            )
        raise InputError(f"{option}: the plant at {q:g} psf, {velocity:g} fps is not {what}: {kept}")
    Ac = A - B @ K - L @ C + L @ D @ K
    Ac, L, K, scale = _within_file_range(Ac, L, K)
    largest = max(np.abs(m).max(initial=0.0) for m in (Ac, L, K))
    if not largest <= ranges.CONTROLLER_ENTRY.high:  # (named by the design, not by the file it would be written to)
        raise InputError(
            f"--weights: the LQG design at {q:g} psf, {velocity:g} fps with the weights {chosen} gives a "
            f"controller entry of {largest:.4g}, beyond the controller file's {ranges.CONTROLLER_ENTRY.high:g} "
            "even balanced: choose other --weights"
        )
    design = {
        "method": "lqg",
        "generator": "bact design lqg",
        "q_psf": q,
        "velocity_fps": velocity,
        "sensors": list(sensors),
        "surfaces": list(surfaces),
        "weights": weights.as_dict(),
        "states": [
            f"estimate of {name}" + ("" if k == 1 else f" / {k:g}") for name, k in zip(states, scale, strict=True)
        ],
    }
    if made_with:
        design["made_with"] = dict(made_with)
    controller = make_controller(sensors, commands, Ac, L, -K, np.zeros((len(u), len(y))), source=source, design=design)
    return LqgDesign(controller, q, velocity, sensors, surfaces, weights, states, regulator_poles, estimator_poles)


def _within_file_range(Ac: np.ndarray, L: np.ndarray, K: np.ndarray):
    """The controller (A_c, L, K) as it is where its entries fit the controller
    file's range; otherwise in the coordinates of a diagonal similarity by
    powers of two that balances A_c (``scipy.linalg.matrix_balance``: the same
    transfer function, state i the estimate divided by ``scale[i]``). Stiff
    plant states (a model of the user's with poles decades apart, entries of
    1e9) give an estimator beyond the range otherwise. Returns (A_c, L, K, scale)."""
    import scipy.linalg

    limit = ranges.CONTROLLER_ENTRY.high
    scale = np.ones(Ac.shape[0])
    if max(np.abs(m).max(initial=0.0) for m in (Ac, L, K)) <= limit:
        return Ac, L, K, scale
    _, (scale, _) = scipy.linalg.matrix_balance(Ac, permute=False, separate=True)
    return Ac * scale[None, :] / scale[:, None], L / scale[:, None], K * scale[None, :], scale


def _symmetric(matrix: np.ndarray) -> np.ndarray:
    return (matrix + matrix.T) / 2


def _energy_weight(model: Model, states: tuple[str, ...], q: float, velocity: float) -> np.ndarray:
    """Q with q̇ᵀ M_s q̇ + qᵀ K_s q on the wing's states (Eq 9's mass and stiffness), zero elsewhere."""
    second = model.second_order(q, velocity)
    M, K = second["M_s"], second["K_s"]
    Q = np.zeros((len(states), len(states)))
    coordinates = model.coordinate_names
    # a coordinate the design model leaves out (not reached by the loop: an uncoupled mode) adds no energy
    kept = [i for i, a in enumerate(coordinates) if a in states and f"{a}_dot" in states]
    for i in kept:
        a = coordinates[i]
        for j in kept:
            b = coordinates[j]
            Q[states.index(f"{a}_dot"), states.index(f"{b}_dot")] = M[i, j]
            Q[states.index(a), states.index(b)] = K[i, j]
    return Q


@dataclass(frozen=True)
class DesignEvaluation:
    """What ``bact design`` prints about a design: its margins at the design
    point, its closed-loop flutter point at the design speed, the open-loop
    q_f there (psf), and the closed-loop RMS in turbulence at fractions of
    it (None where the closed loop is unstable; the reason, a string, where the model has no
    answer: at or past the mass singularity)."""

    margins: object
    flutter: object
    q_flutter_open_loop_psf: float
    rms: dict


#: The closed-loop flutter search of a design covers at least this (psf), and twice its design q̄.
SEARCH_PSF = 1000.0

#: Fractions of the open-loop q_f at which a design's turbulence RMS is evaluated.
RMS_FRACTIONS = (0.9, 1.2)


def evaluate_design(model: Model, design: LqgDesign) -> DesignEvaluation:
    """Margins, closed-loop flutter point and RMS (``RMS_FRACTIONS`` of the open-loop q_f) of a design."""
    from bact_symbolic.analysis.flutter import flutter_point
    from bact_symbolic.controller.flutter import closed_loop_flutter_point
    from bact_symbolic.controller.margins import margins
    from bact_symbolic.controller.response import PastMassSingularity, UnstableLoop, closed_loop_rms

    controller, velocity = design.controller, design.velocity_fps
    opened = flutter_point(model, velocity)
    if opened.kind in ("none", "mass-singularity"):
        raise ModelAnswerError(
            f"no open-loop flutter point at {velocity:g} fps ({opened.kind}): no q_f to scale the RMS"
        )
    rms = {}
    for fraction in RMS_FRACTIONS:
        try:
            rms[fraction] = closed_loop_rms(model, controller, fraction * opened.q_psf, velocity)
        except UnstableLoop:
            rms[fraction] = None
        except PastMassSingularity as error:  # (found by review: it was called unstable there)
            rms[fraction] = str(error)
    # the search covers twice the design point (found by review: designed at 1200 psf, the default
    # 1000 psf left out the range in which the loop is stable, around its own design point)
    q_max = min(max(SEARCH_PSF, 2.0 * design.q_psf), ranges.Q_PSF.high)
    return DesignEvaluation(
        margins=margins(model, controller, design.q_psf, velocity),
        flutter=closed_loop_flutter_point(model, controller, velocity, q_max),
        q_flutter_open_loop_psf=opened.q_psf,
        rms=rms,
    )
