"""Exact sensitivities of the flutter point and of the static equilibrium to
every model parameter, from the generated derivatives of the derivation
(``generated/bact_sensitivity.py``): no finite differences.

Flutter: at the flutter point (q̄_f, U) the critical eigenvalue λ of the
aeroelastic block of the state matrix (``model.aeroelastic_states``: the
other states drive it but are not driven by it, so its eigenvalues and their
derivatives are those of the complete A) has Re λ = 0. With its right and left eigenvectors
v, w (A v = λ v, wᴴ A = λ wᴴ) first-order eigenvalue perturbation gives

    ∂λ/∂p = wᴴ (∂A/∂p) v / (wᴴ v),    ∂λ/∂q̄ likewise,

and the implicit-function theorem on Re λ(p, q̄_f(p)) = 0 gives

    dq̄_f/dp = −(∂ Re λ/∂p) / (∂ Re λ/∂q̄),
    dω_f/dp = ∂ Im λ/∂p + (∂ Im λ/∂q̄) dq̄_f/dp,   f_f = ω_f / 2π (Hz).

The normalized sensitivity (p/q̄_f) dq̄_f/dp is the relative change of q̄_f
per relative change of p (0.5: q̄_f rises 0.5 % when p rises 1 %). It is 0
for a parameter whose value is 0 (such as the paper's zero C_M0);
``dq_psf`` still gives its effect.

Static equilibrium: the pitch as measured, θ_T + θ_0 of Eq 19 (deg); its
derivative is that of θ_0, and the normalized one is (p/pitch) d pitch/dp
(undefined, NaN, when the pitch is exactly 0).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from bact_symbolic.analysis.equilibrium import check_static_balance, deflections_by_surface
from bact_symbolic.analysis.flutter import FlutterPoint, flutter_point
from bact_symbolic.errors import InputError
from bact_symbolic.model import Model, check_scalar

#: The pitch coordinate θ of Eq 19 (the coordinate the static pitch is read from).
PITCH_COORDINATE = "theta"
#: Newton steps on Re λ(q̄) = 0 that polish the flutter point with the exact ∂λ/∂q̄.
POLISH_STEPS = 4


@dataclass(frozen=True)
class FlutterSensitivity:
    """The flutter point at one speed and its derivatives with respect to
    each parameter (arrays in ``parameter_names`` order).

    ``dq_psf``: dq̄_f/dp, psf per unit of p (``parameter_units``);
    ``dfrequency_hz``: df_f/dp, Hz per unit of p; ``eigenvalue_dp``: ∂λ/∂p at
    fixed q̄ (1/s per unit); ``eigenvalue_dq_psf``: ∂λ/∂q̄ (1/s per psf)."""

    velocity_fps: float
    q_psf: float
    frequency_hz: float
    kind: str
    mode: str
    eigenvalue: complex
    eigenvalue_dq_psf: complex
    parameter_names: tuple[str, ...]
    parameter_units: tuple[str, ...]
    parameter_values: np.ndarray
    eigenvalue_dp: np.ndarray
    dq_psf: np.ndarray
    dfrequency_hz: np.ndarray

    @property
    def normalized(self) -> np.ndarray:
        """(p/q̄_f) dq̄_f/dp, dimensionless; 0 where p = 0."""
        return self.parameter_values * self.dq_psf / self.q_psf

    def ranked(self) -> list[int]:
        """Parameter indices by decreasing |normalized|, then decreasing |dq_psf|."""
        normalized = np.abs(self.normalized)
        return sorted(range(len(self.parameter_names)), key=lambda k: (-normalized[k], -abs(self.dq_psf[k]), k))

    def as_dict(self) -> dict:
        normalized = self.normalized
        return {
            "velocity_fps": self.velocity_fps,
            "q_psf": self.q_psf,
            "frequency_hz": self.frequency_hz,
            "kind": self.kind,
            "mode": self.mode,
            "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
            "parameters": {
                name: {
                    "dq_psf": float(self.dq_psf[k]) + 0.0,
                    "dfrequency_hz": float(self.dfrequency_hz[k]) + 0.0,
                    "normalized": float(normalized[k]) + 0.0,
                }
                for k, name in enumerate(self.parameter_names)
            },
            "parameter_values": dict(zip(self.parameter_names, self.parameter_values.tolist(), strict=True)),
            "parameter_units": dict(zip(self.parameter_names, self.parameter_units, strict=True)),
            "convention": NORMALIZED_CONVENTION,
        }


NORMALIZED_CONVENTION = (
    "dq_psf and dfrequency_hz are per unit of the parameter (parameter_units); "
    "normalized = (p/q_f) dq_f/dp, the % change of q_f per % change of p, is 0 when p = 0"
)


@dataclass(frozen=True)
class EquilibriumSensitivity:
    """The Eq 19 static pitch θ_T + θ_0 (deg) at one condition and its
    derivatives: ``dpitch_deg`` (deg per unit of each parameter),
    ``dpitch_deg_dq_psf`` (deg per psf)."""

    q_psf: float
    theta_t_deg: float
    delta_deg: Mapping[str, float]
    pitch_deg: float
    parameter_names: tuple[str, ...]
    parameter_units: tuple[str, ...]
    parameter_values: np.ndarray
    dpitch_deg: np.ndarray
    dpitch_deg_dq_psf: float

    @property
    def normalized(self) -> np.ndarray:
        """(p/pitch) d pitch/dp, dimensionless; 0 where p = 0, NaN for all if the pitch is 0."""
        if self.pitch_deg == 0:
            return np.full(len(self.parameter_names), math.nan)
        return self.parameter_values * self.dpitch_deg / self.pitch_deg

    def ranked(self) -> list[int]:
        """Parameter indices by decreasing |normalized|, then decreasing |dpitch_deg|."""
        normalized = np.nan_to_num(np.abs(self.normalized))
        return sorted(range(len(self.parameter_names)), key=lambda k: (-normalized[k], -abs(self.dpitch_deg[k]), k))

    def as_dict(self) -> dict:
        normalized = self.normalized
        return {
            "q_psf": self.q_psf,
            "theta_t_deg": self.theta_t_deg,
            **{f"delta_{name}_deg": value for name, value in self.delta_deg.items()},
            "pitch_deg": self.pitch_deg,
            "dpitch_deg_dq_psf": self.dpitch_deg_dq_psf,
            "parameters": {
                name: {
                    "dpitch_deg": float(self.dpitch_deg[k]) + 0.0,
                    # (null at a pitch of 0, as the convention says: found by review, its NaN refused the result)
                    "normalized": None if math.isnan(normalized[k]) else float(normalized[k]) + 0.0,
                }
                for k, name in enumerate(self.parameter_names)
            },
            "parameter_values": dict(zip(self.parameter_names, self.parameter_values.tolist(), strict=True)),
            "parameter_units": dict(zip(self.parameter_names, self.parameter_units, strict=True)),
            "convention": (
                "pitch_deg = theta_T + theta_0; dpitch_deg per unit of the parameter (parameter_units); "
                "normalized = (p/pitch) dpitch/dp, 0 when p = 0, null when the pitch is 0"
            ),
        }


def sensitivity_module(model: Model, module: ModuleType | None = None) -> ModuleType:
    """The generated sensitivity module for ``model`` (default: the one in its
    model folder, ``bact_sensitivity.py``); InputError if it was generated for
    other parameters or states."""
    if module is None and model.folder is None:
        from bact_symbolic.generated import bact_sensitivity as module
    elif module is None:
        from bact_symbolic import model_folder

        module = model_folder.load_module(model.folder, kind="sensitivity")
    if tuple(module.PARAMETER_NAMES) != model.parameter_names or tuple(module.STATE_NAMES) != model.state_names:
        raise InputError(
            "the sensitivity module was generated for another model (parameters or states differ): "
            "generate it from this model's derivation"
        )
    return module


def _aeroelastic_index(model: Model) -> np.ndarray:
    """Positions of the aeroelastic states in the complete model's state vector."""
    return np.array([model.state_names.index(name) for name in model.aeroelastic_states])


def _critical(A: np.ndarray, target: complex) -> tuple[complex, np.ndarray, np.ndarray]:
    """The eigenvalue of ``A`` nearest ``target`` with its left and right eigenvectors."""
    from scipy.linalg import eig

    values, left, right = eig(A, left=True, right=True)
    k = int(np.argmin(np.abs(values - target)))
    return complex(values[k]), left[:, k], right[:, k]


def _perturbation(w: np.ndarray, v: np.ndarray, dA: np.ndarray) -> np.ndarray:
    """wᴴ dA v / (wᴴ v) over the leading axes of ``dA`` (..., n, n)."""
    return np.einsum("i,...ij,j->...", w.conj(), dA, v) / (w.conj() @ v)


def flutter_sensitivity(
    model: Model,
    velocity_fps: float = 400.0,
    q_max_psf: float = 1000.0,
    module: ModuleType | None = None,
) -> FlutterSensitivity:
    """Exact derivatives of the flutter (or divergence) point at one speed
    (fps) with respect to every parameter, by eigenvalue perturbation and the
    implicit-function theorem (see the module docstring).

    The point comes from ``flutter.flutter_point`` (searched up to
    ``q_max_psf``); see ``sensitivity_at`` for the rest. InputError if there
    is no flutter or divergence point."""
    velocity = check_scalar("velocity_fps", velocity_fps)
    return sensitivity_at(model, flutter_point(model, velocity, q_max_psf=q_max_psf), module)


class NoFlutterPoint(InputError):
    """The flutter search found no point to differentiate: ``kind`` is what it found
    ("none" in range, "unstable" at q̄ = 0, "mass-singularity")."""

    def __init__(self, message: str, kind: str) -> None:
        super().__init__(message)
        self.kind = kind


def sensitivity_at(model: Model, point: FlutterPoint, module: ModuleType | None = None) -> FlutterSensitivity:
    """The sensitivities at a flutter or divergence point found before
    (``flutter.flutter_point``). The point is first polished by Newton steps
    on Re λ(q̄) = 0 with the exact ∂λ/∂q̄ (the reported ``q_psf`` is the
    polished one); λ is the eigenvalue of the aeroelastic block nearest the
    point's, in the upper half-plane."""
    generated = sensitivity_module(model, module)
    if point.kind not in ("flutter", "divergence"):
        raise NoFlutterPoint(
            f"no flutter point at {point.velocity_fps:g} fps up to {point.q_max_psf:g} psf ({point.kind})", point.kind
        )
    velocity = point.velocity_fps
    params = model.parameter_vector(velocity)
    block = _aeroelastic_index(model)
    q, target = point.q_psf, complex(point.eigenvalue.real, abs(point.eigenvalue.imag))
    for attempt in range(POLISH_STEPS + 1):
        matrices = generated.state_matrix_sensitivities(params, q, velocity)
        A, dA_dp, dA_dq = (m[..., block[:, None], block] for m in matrices)
        eigenvalue, w, v = _critical(A, target)
        dlambda_dq = complex(_perturbation(w, v, dA_dq))
        step = -eigenvalue.real / dlambda_dq.real
        if attempt == POLISH_STEPS or not 1e-14 * q < abs(step) < 1e-3 * q:
            break
        q, target = q + step, eigenvalue
    dlambda_dp = _perturbation(w, v, dA_dp)
    dq_dp = -dlambda_dp.real / dlambda_dq.real
    if point.kind == "divergence":
        frequency, dfrequency = 0.0, np.zeros_like(dq_dp)
    else:
        frequency = abs(eigenvalue.imag) / (2 * np.pi)
        dfrequency = (dlambda_dp.imag + dlambda_dq.imag * dq_dp) / (2 * np.pi)
    units = tuple(generated.PARAMETER_UNITS[name] for name in generated.PARAMETER_NAMES)
    return FlutterSensitivity(
        velocity_fps=velocity, q_psf=float(q), frequency_hz=float(frequency), kind=point.kind, mode=point.mode,
        eigenvalue=eigenvalue, eigenvalue_dq_psf=dlambda_dq, parameter_names=model.parameter_names,
        parameter_units=units, parameter_values=np.asarray(params, dtype=float), eigenvalue_dp=dlambda_dp,
        dq_psf=dq_dp, dfrequency_hz=dfrequency,
    )  # fmt: skip


def equilibrium_sensitivity(
    model: Model,
    q_psf: float,
    theta_t_deg: float,
    delta_deg: Mapping[str, float] | None = None,
    module: ModuleType | None = None,
) -> EquilibriumSensitivity:
    """Exact derivatives of the static pitch θ_T + θ_0 (deg, Eq 19, gravity
    included) at q̄ (psf), turntable angle (deg) and surface positions
    (deg, keyed by ``model.surface_names``; missing ones are 0) with respect
    to every parameter and to q̄."""
    generated = sensitivity_module(model, module)
    q = check_scalar("q_psf", q_psf, allow_zero=True)
    theta_t = check_scalar("theta_t_deg", theta_t_deg, any_sign=True)
    given = deflections_by_surface(model, delta_deg, "delta_deg")
    deltas = {name: check_scalar(f"delta_{name}_deg", given.get(name, 0.0), any_sign=True)
              for name in model.surface_names}  # fmt: skip
    delta_rad = np.radians([deltas[name] for name in generated.SURFACE_NAMES])
    params = model.parameter_vector()
    q0, dq0_dp, dq0_dq = generated.equilibrium_sensitivities(params, q, math.radians(theta_t), delta_rad)
    pitch = list(generated.COORDINATE_NAMES).index(PITCH_COORDINATE)
    check_static_balance(model, q, theta_t + math.degrees(float(q0[pitch])))
    units = tuple(generated.PARAMETER_UNITS[name] for name in generated.PARAMETER_NAMES)
    return EquilibriumSensitivity(
        q_psf=q, theta_t_deg=theta_t, delta_deg=deltas, pitch_deg=theta_t + math.degrees(float(q0[pitch])),
        parameter_names=model.parameter_names, parameter_units=units,
        parameter_values=np.asarray(params, dtype=float), dpitch_deg=np.degrees(dq0_dp[:, pitch]),
        dpitch_deg_dq_psf=math.degrees(float(dq0_dq[pitch])),
    )  # fmt: skip
