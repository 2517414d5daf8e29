"""Static equilibrium (Eq 19) at given Mach, q̄, turntable angle and surface
deflections, gravity included; pitch reported as measured, θ_T + θ.

The aerodynamic data (Table 2) are for Mach 0.77 only and the model has no
Mach dependence: Mach is accepted and reported, not used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bact_symbolic.model import Model, check_condition

MACH_NOTE = "aerodynamic data are for Mach 0.77 only; the model has no Mach dependence (Mach is reported, not used)"


@dataclass(frozen=True)
class Equilibrium:
    """Eq 19 solution. Angles in deg; ``pitch_deg`` = θ_T + θ_0 (the measured
    pitch), ``theta_elastic_deg`` = θ_0; ``plunge_ft`` = h_0 (positive down).
    Deflections are surface positions (the actuator gain does not apply).
    Fields are floats for scalar input, arrays for batched input."""

    mach: float | np.ndarray
    q_psf: float | np.ndarray
    theta_t_deg: float | np.ndarray
    delta_te_deg: float | np.ndarray
    delta_us_deg: float | np.ndarray
    delta_ls_deg: float | np.ndarray
    pitch_deg: float | np.ndarray
    theta_elastic_deg: float | np.ndarray
    plunge_ft: float | np.ndarray
    note: str = MACH_NOTE

    def as_dict(self) -> dict:
        return {
            name: (np.asarray(value).tolist() if not isinstance(value, str) else value)
            for name, value in self.__dict__.items()
        }


def _out(value: np.ndarray) -> float | np.ndarray:
    return float(value) if np.ndim(value) == 0 else value


def static_equilibrium(
    model: Model,
    q_psf,
    theta_t_deg,
    delta_te_deg=0.0,
    delta_us_deg=0.0,
    delta_ls_deg=0.0,
    mach=0.77,
) -> Equilibrium:
    """Eq 19 with gravity: pitch θ_T + θ_0 (deg) and plunge h_0 (ft, down)
    at q̄ (psf, ≥ 0), turntable angle and surface positions (deg). Arguments
    broadcast (numpy rules); Mach is reported only (see ``MACH_NOTE``)."""
    q = check_condition("q_psf", q_psf, allow_zero=True)
    mach_value = check_condition("mach", mach)
    theta_t = check_condition("theta_t_deg", theta_t_deg, any_sign=True)
    deltas = [
        check_condition(name, value, any_sign=True)
        for name, value in (
            ("delta_te_deg", delta_te_deg),
            ("delta_us_deg", delta_us_deg),
            ("delta_ls_deg", delta_ls_deg),
        )
    ]
    shape = np.broadcast_shapes(q.shape, theta_t.shape, mach_value.shape, *(d.shape for d in deltas))
    q, theta_t, mach_value, *deltas = (np.broadcast_to(a, shape) for a in (q, theta_t, mach_value, *deltas))
    delta_rad = np.radians(np.stack(deltas, axis=-1))
    h0, theta0 = np.moveaxis(model.equilibrium(q, np.radians(theta_t), delta_rad), -1, 0)
    theta0_deg = np.degrees(theta0)
    return Equilibrium(
        mach=_out(mach_value),
        q_psf=_out(q),
        theta_t_deg=_out(theta_t),
        delta_te_deg=_out(deltas[0]),
        delta_us_deg=_out(deltas[1]),
        delta_ls_deg=_out(deltas[2]),
        pitch_deg=_out(theta_t + theta0_deg),
        theta_elastic_deg=_out(theta0_deg),
        plunge_ft=_out(h0),
    )
