"""Kinetic energy, gravitational potential and strain energy of rigid bodies
(the paper's Eqs 2–4, in general form)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp
from sympy.simplify.fu import TR10i

from bact_symbolic.symbolic.kinematics import RigidBody


def kinetic_energy(bodies: Sequence[RigidBody]) -> sp.Expr:
    """T = Σ ½ m v_cg·v_cg + ½ I ω² (ft-lb).

    Each body's v·v is reduced with cos a cos b + sin a sin b = cos(a − b)
    and sin² a = 1 − cos² a (exact rewrite rules, no heuristic search), so
    that T shows relative angles as the paper's Eq 2 does."""
    total = sp.Integer(0)
    for body in bodies:
        velocity = body.cg_velocity()
        speed_squared = relative_angles(sp.expand((velocity.T * velocity)[0]))
        total += sp.Rational(1, 2) * body.mass * speed_squared
        total += sp.Rational(1, 2) * body.inertia * body.angular_velocity() ** 2
    return total


def relative_angles(expr: sp.Expr) -> sp.Expr:
    """Rewrite products of sines and cosines of absolute angles into cosines
    of relative angles: TR10i, then sin² → 1 − cos² and expansion."""
    combined = TR10i(expr)
    squared_sines = {
        power: 1 - sp.cos(power.base.args[0]) ** 2
        for power in combined.atoms(sp.Pow)
        if power.exp == 2 and isinstance(power.base, sp.sin)
    }
    return sp.expand(combined.xreplace(squared_sines))


def gravitational_potential(bodies: Sequence[RigidBody], gravity: sp.Matrix) -> sp.Expr:
    """U_g = −Σ m g·r_cg (ft-lb), ``gravity`` the acceleration vector in
    inertial (x aft, z down) coordinates, ft/s²."""
    total = sp.Integer(0)
    for body in bodies:
        total -= body.mass * (gravity.T * body.cg_position())[0]
    return total


@dataclass(frozen=True)
class Spring:
    """A linear spring of stiffness ``stiffness`` stretched by ``stretch``."""

    name: str
    stiffness: sp.Symbol
    stretch: sp.Expr


def strain_energy(springs: Sequence[Spring]) -> sp.Expr:
    """U_e = Σ ½ K s² (ft-lb)."""
    return sum((sp.Rational(1, 2) * s.stiffness * s.stretch**2 for s in springs), sp.Integer(0))
