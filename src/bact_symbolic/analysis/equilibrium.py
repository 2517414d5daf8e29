"""Static equilibrium (Eq 19) at given Mach, q̄, turntable angle and surface
deflections, gravity included; pitch reported as measured, θ_T + θ.

The aerodynamic data (Table 2) are for Mach 0.77 only and the model has no
Mach dependence: Mach is accepted and reported, not used.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from bact_symbolic.errors import InputError
from bact_symbolic.model import Model, check_condition

MACH_NOTE = "aerodynamic data are for Mach 0.77 only; the model has no Mach dependence (Mach is reported, not used)"


@dataclass(frozen=True)
class Equilibrium:
    """Eq 19 solution. Angles in deg; ``pitch_deg`` = θ_T + θ_0 (the measured
    pitch), ``theta_elastic_deg`` = θ_0; ``plunge_ft`` = h_0 (positive down).
    ``deflections_deg`` are surface positions by surface name (the actuator
    gain does not apply); ``coordinates`` every q_0 entry in its unit (ft,
    rad). Fields are floats for scalar input, arrays for batched input."""

    mach: float | np.ndarray
    q_psf: float | np.ndarray
    theta_t_deg: float | np.ndarray
    deflections_deg: Mapping[str, float | np.ndarray]
    pitch_deg: float | np.ndarray
    theta_elastic_deg: float | np.ndarray
    plunge_ft: float | np.ndarray
    coordinates: Mapping[str, float | np.ndarray] = field(default_factory=dict)
    note: str = MACH_NOTE

    def as_dict(self) -> dict:
        """JSON-ready: the deflections as ``delta_<surface>_deg`` keys."""

        def plain(value):
            return np.asarray(value).tolist()

        out = {"mach": plain(self.mach), "q_psf": plain(self.q_psf), "theta_t_deg": plain(self.theta_t_deg)}
        out |= {f"delta_{name}_deg": plain(value) for name, value in self.deflections_deg.items()}
        out |= {
            "pitch_deg": plain(self.pitch_deg),
            "theta_elastic_deg": plain(self.theta_elastic_deg),
            "plunge_ft": plain(self.plunge_ft),
            "coordinates": {name: plain(value) for name, value in self.coordinates.items()},
            "note": self.note,
        }
        return out


def _out(value: np.ndarray) -> float | np.ndarray:
    return float(value) if np.ndim(value) == 0 else value


def deflections_by_surface(model: Model, deflections: Mapping[str, object] | None, argument: str) -> dict:
    """The surface deflections (deg) given by surface name, checked: a mapping of the model's surface names."""
    if deflections is None:
        return {}
    if not isinstance(deflections, Mapping):
        raise InputError(
            f"{argument} must map surface names to deg (e.g. {{'{model.surface_names[0]}': 5.0}}), "
            f"got {type(deflections).__name__}"
        )
    for name in deflections:
        if name not in model.surface_names:
            raise InputError(f"unknown surface {name!r}: choose from {', '.join(model.surface_names)}")
    return dict(deflections)


class NoStaticEquilibrium(InputError):
    """At or past static divergence, or a pitch beyond the small-angle range; ``angles``: from the
    turntable angle and deflections asked for, not from q̄ close below divergence."""

    def __init__(self, message: str, angles: bool = False) -> None:
        super().__init__(message)
        self.angles = angles

    def for_option(self, option: str, assigned: str = "", angles_option: str = "") -> InputError:
        """The same refusal naming the command-line option (``angles_option`` where the angles are the
        cause), and the ``--set`` values, which may be its cause."""
        cause = f" with --set {assigned}" if assigned else ""
        named = angles_option if self.angles and angles_option else option
        return InputError(f"{named}{cause}: {str(self).removeprefix('q_psf: ')}")


#: Below this fraction of the structural stiffness left by the airloads (K_s − K_a against K_s), the
#: pitch is said to come from q̄ close below static divergence (amplified over 4 times).
NEAR_DIVERGENCE = 0.25


#: A speed at which to evaluate Eq 18's stiffness, fps: K_s − K_a does not depend on it (the speed
#: enters through the aerodynamic damping only).
_ANY_SPEED_FPS = 400.0


def statically_stable(model: Model, q_psf: ArrayLike) -> np.ndarray:
    """Whether the wing has a stable static equilibrium at each q̄ (psf, any shape): the stiffness
    K_s − K_a Eq 19 inverts has every eigenvalue of positive real part (below static divergence)."""
    q = np.asarray(q_psf, dtype=float)
    second = model.second_order(q.reshape(-1), _ANY_SPEED_FPS)
    return (np.linalg.eigvals(second["K_s"] - second["K_a"]).real.min(axis=-1) > 0).reshape(q.shape)


def check_static_balance(model: Model, q_psf: ArrayLike, pitch_deg: ArrayLike) -> None:
    """``NoStaticEquilibrium`` where Eq 19's balance means nothing: the
    stiffness K_s − K_a it inverts has an eigenvalue with real part ≤ 0 at q̄
    (psf; at or past static divergence: no stable equilibrium), or the pitch
    (deg) is beyond ±90 deg (close below divergence, where the linear answer
    grows without bound)."""
    from bact_symbolic import ranges

    q = np.asarray(q_psf, dtype=float)
    stable = statically_stable(model, q.reshape(-1))
    if not np.all(stable):
        where = float(q.reshape(-1)[np.argmin(stable)])
        raise NoStaticEquilibrium(
            f"q_psf: {where:g} psf is at or past the static divergence of the wing (its stiffness K_s - K_a "
            "has an eigenvalue of real part <= 0): there is no stable static equilibrium"
        )
    pitch = np.asarray(pitch_deg, dtype=float)
    beyond = np.abs(pitch) > ranges.ANGLE_DEG.high
    if np.any(beyond):
        index = np.unravel_index(np.argmax(beyond), pitch.shape) if pitch.ndim else ()
        where = float(np.broadcast_to(q, pitch.shape)[index])
        at = model.second_order(where, _ANY_SPEED_FPS)
        left = float(np.linalg.eigvals(np.linalg.solve(at["K_s"], at["K_s"] - at["K_a"])).real.min())
        near = left < NEAR_DIVERGENCE
        cause = (
            f"close below static divergence: the airloads leave {left:.2g} of the stiffness"
            if near
            else f"from the turntable angle and deflections: the airloads leave {left:.2g} of the stiffness"
        )
        raise NoStaticEquilibrium(
            f"q_psf: the pitch at {where:g} psf comes out {float(pitch[index]):.4g} deg, beyond the "
            f"+-{ranges.ANGLE_DEG.high:g} deg of the small-angle model ({cause})",
            angles=not near,
        )


def static_equilibrium(
    model: Model,
    q_psf: ArrayLike,
    theta_t_deg: ArrayLike,
    deflections_deg: Mapping[str, object] | None = None,
    mach: ArrayLike = 0.77,
) -> Equilibrium:
    """Eq 19 with gravity: pitch θ_T + θ_0 (deg) and plunge h_0 (ft, down)
    at q̄ (psf, ≥ 0), turntable angle (deg) and surface positions (deg, by
    the model's surface names; others zero). Arguments broadcast (numpy
    rules); Mach is reported only (see ``MACH_NOTE``)."""
    q = check_condition("q_psf", q_psf, allow_zero=True)
    mach_value = check_condition("mach", mach)
    theta_t = check_condition("theta_t_deg", theta_t_deg, any_sign=True)
    given = deflections_by_surface(model, deflections_deg, "deflections_deg")
    deltas = [check_condition(f"delta_{name}_deg", given.get(name, 0.0), any_sign=True) for name in model.surface_names]
    try:
        shape = np.broadcast_shapes(q.shape, theta_t.shape, mach_value.shape, *(d.shape for d in deltas))
    except ValueError:
        shapes = ", ".join(f"{n} {a.shape}" for n, a in (("q_psf", q), ("theta_t_deg", theta_t), ("mach", mach_value)))
        raise InputError(f"the shapes of {shapes} and the deflections do not broadcast together") from None
    q, theta_t, mach_value, *deltas = (np.broadcast_to(a, shape) for a in (q, theta_t, mach_value, *deltas))
    delta_rad = np.radians(np.stack(deltas, axis=-1))
    q0 = np.moveaxis(model.equilibrium(q, np.radians(theta_t), delta_rad), -1, 0)
    coordinates = dict(zip(model.coordinate_names, q0, strict=True))
    theta0_deg = np.degrees(coordinates["theta"])
    check_static_balance(model, q, theta_t + theta0_deg)
    return Equilibrium(
        mach=_out(mach_value),
        q_psf=_out(q),
        theta_t_deg=_out(theta_t),
        deflections_deg={name: _out(d) for name, d in zip(model.surface_names, deltas, strict=True)},
        pitch_deg=_out(theta_t + theta0_deg),
        theta_elastic_deg=_out(theta0_deg),
        plunge_ft=_out(coordinates["h"]),
        coordinates={name: _out(value) for name, value in coordinates.items()},
    )
