"""Peers built on the hand-coded numeric model of ``tests/hand_reference.py``
(written from the spec's equations, independently of the derivation): its
parameter values and a plain bisection for the flutter point."""

from __future__ import annotations

import sys

import numpy as np

from timing import ROOT

sys.path.insert(0, str(ROOT / "tests"))

import hand_reference


def hand_parameters(model, reference_speed_fps: float = 400.0) -> dict:
    """Tables 1–5 as the hand model's dict, with the turbulence row of the reference speed."""
    values = model.parameters.scalars()
    row = model.parameters.turbulence_row(reference_speed_fps)
    values |= {"alpha_t": row.alpha_t, "beta_p": row.beta_p, "gamma_p": row.gamma_p, "L_t": row.L_t}
    return values | {"V_ref": reference_speed_fps}


def hand_growth_rate(p: dict, q_psf: float, velocity_fps: float) -> float:
    """Largest real part (1/s) of the hand model's Eq 22 wing eigenvalues."""
    return float(np.linalg.eigvals(hand_reference.eq22(p, q_psf, velocity_fps)["A"]).real.max())


def bisection_flutter(p: dict, velocity_fps: float, q_max_psf: float = 1000.0, rtol: float = 1e-6) -> float:
    """Plain bisection of the hand model's largest real part on [0, q_max] (psf) to ``rtol``."""
    low, high = 0.0, q_max_psf
    while high - low > rtol * high:
        middle = 0.5 * (low + high)
        if hand_growth_rate(p, middle, velocity_fps) > 0:
            high = middle
        else:
            low = middle
    return 0.5 * (low + high)
