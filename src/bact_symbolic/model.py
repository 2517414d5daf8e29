"""The numeric BACT model: a generated module plus a parameter set.

``load_model()`` pairs the committed generated module with Tables 1–5;
``Model.state_space(q_psf=…, velocity_fps=…)`` returns a python-control
state-space system with named signals, and ``Model.matrices(...)`` the same
matrices for a whole batch of conditions in one call.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from bact_symbolic.errors import InputError
from bact_symbolic.parameters import Parameters, load_parameters

TURBULENCE_SYMBOLS = {"alpha_t": "alpha_t", "beta_p": "beta_p", "gamma_p": "gamma_p", "L_t": "L_t"}


def check_condition(name: str, value, *, allow_zero: bool = False, any_sign: bool = False) -> np.ndarray:
    """``value`` as a float array, finite and positive (or ≥ 0, or of any sign);
    else InputError naming it."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name} must be finite, got {value!r}")
    if any_sign:
        return array
    if allow_zero and np.any(array < 0):
        raise InputError(f"{name} must be zero or positive, got {value!r}")
    if not allow_zero and np.any(array <= 0):
        raise InputError(f"{name} must be positive, got {value!r}")
    return array


@dataclass(frozen=True)
class StateSpaceMatrices:
    """x' = A x + B u, y = C x + D u, with batch axes leading."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    output_units: Mapping[str, str]


class Model:
    """A generated BACT model evaluated with one parameter set."""

    def __init__(
        self,
        parameters: Parameters,
        module: ModuleType | None = None,
        extra: Mapping[str, float] | None = None,
    ) -> None:
        if module is None:
            from bact_symbolic.generated import bact_linear as module
        self.parameters = parameters
        self.module = module
        self.extra = dict(extra or {})
        self._values = parameters.scalars() | self.extra
        known = set(parameters.scalar_names()) | set(TURBULENCE_SYMBOLS) | {"V_ref"} | set(self.extra)
        missing = [name for name in module.PARAMETER_NAMES if name not in known]
        if missing:
            raise InputError(f"model parameter(s) without a value: {', '.join(missing)}")

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(self.module.STATE_NAMES)

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(self.module.INPUT_NAMES)

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(self.module.OUTPUT_NAMES)

    @property
    def output_units(self) -> dict[str, str]:
        """Output name → unit (g for accelerometers, rad, ft)."""
        return dict(self.module.OUTPUT_UNITS)

    @property
    def surface_names(self) -> tuple[str, ...]:
        """Short surface names (``te``, ...); the command input of surface ``j`` is ``f"{j}_cmd"``."""
        return tuple(self.module.SURFACE_NAMES)

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """The accelerometer outputs (unit g)."""
        return tuple(name for name in self.output_names if self.output_units.get(name) == "g")

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(self.module.COORDINATE_NAMES)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(self.module.PARAMETER_NAMES)

    def with_parameters(self, **overrides: float) -> Model:
        """The same model with some parameters replaced."""
        scalar = {k: v for k, v in overrides.items() if k not in self.extra}
        extra = self.extra | {k: float(v) for k, v in overrides.items() if k in self.extra}
        return Model(self.parameters.replace(**scalar) if scalar else self.parameters, self.module, extra)

    def parameter_vector(self, velocity_fps=400.0, reference_speed_fps=None) -> np.ndarray:
        """Values in ``module.PARAMETER_NAMES`` order. The turbulence entries
        come from the Table 4 column nearest ``reference_speed_fps`` (default:
        the speed itself); an array of speeds gives one row per speed."""
        reference = np.asarray(velocity_fps if reference_speed_fps is None else reference_speed_fps, dtype=float)
        names = list(self.module.PARAMETER_NAMES)
        base = np.array([self._values.get(name, math.nan) for name in names])
        columns = [(names.index(n), n) for n in (*TURBULENCE_SYMBOLS, "V_ref") if n in names]
        rows = [self.parameters.turbulence_row(float(v)) for v in reference.reshape(-1)]

        def filled(vector: np.ndarray, row) -> np.ndarray:
            for index, name in columns:
                vector[index] = row.reference_speed_fps if name == "V_ref" else getattr(row, name)
            return vector

        if len(set(rows)) == 1:
            return filled(base.copy(), rows[0])
        vectors = np.stack([filled(base.copy(), row) for row in rows])
        return vectors.reshape((*reference.shape, base.size))

    def matrices(self, q_psf, velocity_fps, reference_speed_fps=None) -> StateSpaceMatrices:
        """State-space matrices at one condition or a batch (arrays broadcast)."""
        q = check_condition("q_psf", q_psf, allow_zero=True)
        velocity = check_condition("velocity_fps", velocity_fps)
        if reference_speed_fps is not None:
            check_condition("reference_speed_fps", reference_speed_fps)
        params = self.parameter_vector(velocity, reference_speed_fps)
        A, B, C, D = self.module.state_space_matrices(params, q, velocity)
        units = getattr(self.module, "OUTPUT_UNITS", {})
        return StateSpaceMatrices(A, B, C, D, self.state_names, self.input_names, self.output_names, units)

    def state_space(self, q_psf: float, velocity_fps: float, reference_speed_fps: float | None = None):
        """The complete linear model at one condition as ``control.StateSpace``.

        Inputs ``te_cmd``, ``us_cmd``, ``ls_cmd`` (rad) and ``eta`` (unit white
        noise); outputs ``lei``, ``leo``, ``tei``, ``teo`` (g, positive up),
        ``pitch`` (rad) and ``plunge`` (ft, positive down)."""
        import control

        m = self.matrices(q_psf, velocity_fps, reference_speed_fps)
        if m.A.ndim != 2:
            raise InputError("state_space takes one condition; use matrices() for a batch")
        return control.ss(
            m.A, m.B, m.C, m.D, states=list(m.states), inputs=list(m.inputs), outputs=list(m.outputs),
            name=f"bact_q{float(q_psf):g}_U{float(velocity_fps):g}".replace(".", "p"),
        )  # fmt: skip

    def second_order(self, q_psf, velocity_fps) -> dict[str, np.ndarray]:
        """The Eq 18 matrices (``EQ18_NAMES``)."""
        q = check_condition("q_psf", q_psf, allow_zero=True)
        velocity = check_condition("velocity_fps", velocity_fps)
        return self.module.second_order_matrices(self.parameter_vector(velocity), q, velocity)

    def first_order(self, q_psf, velocity_fps) -> dict[str, np.ndarray]:
        """The Eq 22 matrices: A and the inputs' B_ddot, B_dot, B_0, B_w."""
        q = check_condition("q_psf", q_psf, allow_zero=True)
        velocity = check_condition("velocity_fps", velocity_fps)
        return self.module.first_order_matrices(self.parameter_vector(velocity), q, velocity)

    @property
    def aeroelastic_states(self) -> tuple[str, ...]:
        """The states of the aeroelastic block: those the wing couples with
        (the other states drive it but are not driven by it)."""
        n = 2 * len(self.coordinate_names)
        return tuple(self.state_names[:n])

    def aeroelastic_matrix(self, q_psf, velocity_fps, parameter_vector=None) -> np.ndarray:
        """The state matrix of the aeroelastic block (``aeroelastic_states``),
        batched over q̄ (psf), U (fps) and the leading axes of
        ``parameter_vector`` (default: this model's values at U)."""
        q = check_condition("q_psf", q_psf, allow_zero=True)
        velocity = check_condition("velocity_fps", velocity_fps)
        params = self.parameter_vector(velocity) if parameter_vector is None else parameter_vector
        return self.module.first_order_matrices(params, q, velocity)["A"]

    def equilibrium(self, q_psf, theta_t_rad, delta_rad=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Eq 19: (h_0 [ft], theta_0 [rad]) for turntable angle and surface angles in rad."""
        q = check_condition("q_psf", q_psf, allow_zero=True)
        theta_t = np.asarray(theta_t_rad, dtype=float)
        delta = np.asarray(delta_rad, dtype=float)
        if not (np.all(np.isfinite(theta_t)) and np.all(np.isfinite(delta))):
            raise InputError("theta_t and the surface angles must be finite")
        return self.module.equilibrium(self.parameter_vector(), q, theta_t, delta)


def load_model(
    overrides: Mapping[str, float] | None = None, parameter_file=None, module: ModuleType | None = None
) -> Model:
    """The BACT model with Tables 1–5 (optionally overridden, name → value)."""
    return Model(load_parameters(parameter_file, overrides), module)
