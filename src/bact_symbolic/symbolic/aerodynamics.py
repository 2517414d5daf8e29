"""Coefficient (stability-and-control-derivative) aerodynamics: the angle of
attack (Eq 1) and force and moment resultants built from derivatives
(Eqs 15–16)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from bact_symbolic.symbolic.kinematics import TIME


def angle_of_attack(
    turntable: sp.Expr,
    pitch: sp.Expr,
    plunge: sp.Expr,
    reference_offset: sp.Expr,
    speed: sp.Expr,
    gust: sp.Expr,
) -> sp.Expr:
    """Eq 1: α = θ_T + θ + ḣ/U + l θ̇/U − w_g/U (rad).

    h positive down, l the distance from the shear center to the
    angle-of-attack reference point (ft, positive aft), w_g the gust
    velocity (fps, positive down), U the speed (fps)."""
    return (
        turntable
        + pitch
        + sp.diff(plunge, TIME) / speed
        + reference_offset * sp.diff(pitch, TIME) / speed
        - gust / speed
    )


@dataclass(frozen=True)
class Term:
    """One derivative term: coefficient × variable."""

    coefficient: sp.Expr
    variable: sp.Expr


def coefficient_resultant(
    dynamic_pressure: sp.Expr,
    area: sp.Expr,
    reference_length: sp.Expr,
    chord: sp.Expr,
    speed: sp.Expr,
    constant: sp.Expr,
    static_terms: Sequence[Term],
    rate_terms: Sequence[Term],
) -> sp.Expr:
    """A force (``reference_length`` = 1) or moment resultant in derivative form:

    q̄ S ℓ [C_0 + Σ C_x x + (c / 2U) Σ C_ẋ ẋ]
    """
    static = sum((t.coefficient * t.variable for t in static_terms), sp.Integer(0))
    rates = sum((t.coefficient * t.variable for t in rate_terms), sp.Integer(0))
    return dynamic_pressure * area * reference_length * (constant + static + chord / (2 * speed) * rates)
