"""Kinetic energy, gravitational potential and strain energy of rigid bodies
(the paper's Eqs 2–4, in general form)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp
from sympy.simplify.fu import TR8

from bact_symbolic.symbolic.kinematics import RigidBody


def kinetic_energy(bodies: Sequence[RigidBody]) -> sp.Expr:
    """T = Σ ½ m v_cg·v_cg + ½ I ω² (ft-lb).

    Each body's v·v is reduced to cosines of relative angles by the exact
    product-to-sum rules (the absolute angles cancel in a rigid body's
    speed), so that T shows relative angles as the paper's Eq 2 does."""
    total = sp.Integer(0)
    for body in bodies:
        velocity = body.cg_velocity()
        speed_squared = relative_angles(sp.expand((velocity.T * velocity)[0]))
        total += sp.Rational(1, 2) * body.mass * speed_squared
        total += sp.Rational(1, 2) * body.inertia * body.angular_velocity() ** 2
    return total


def relative_angles(expr: sp.Expr) -> sp.Expr:
    """Rewrite products of sines and cosines of absolute angles by the
    product-to-sum rules, cos a cos b = ½[cos(a − b) + cos(a + b)],
    sin a sin b = ½[cos(a − b) − cos(a + b)], sin a cos b = ½[sin(a + b) + sin(a − b)],
    and expand: in v·v the sums of angles cancel and cosines of the relative
    angles a − b remain (sin² + cos² = 1 included)."""
    return sp.expand(sp.Add(*(_product_to_sum(term) for term in sp.Add.make_args(sp.expand(expr)))))


def _product_to_sum(term: sp.Expr) -> sp.Expr:
    """One term with its product of two sines or cosines as a sum (other terms as they are)."""
    trigonometric, rest = [], []
    for factor in sp.Mul.make_args(term):
        base, exponent = factor.as_base_exp()
        if isinstance(base, (sp.sin, sp.cos)) and exponent.is_Integer and exponent > 0:
            trigonometric += [base] * int(exponent)
        else:
            rest.append(factor)
    if len(trigonometric) < 2:
        return term
    if len(trigonometric) > 2:
        return TR8(term)
    f, g = sorted(trigonometric, key=lambda t: isinstance(t, sp.sin))  # cosines first
    a, b = f.args[0], g.args[0]
    if isinstance(g, sp.cos):  # cos a cos b
        combined = sp.cos(a - b) + sp.cos(a + b)
    elif isinstance(f, sp.sin):  # sin a sin b
        combined = sp.cos(a - b) - sp.cos(a + b)
    else:  # cos a sin b
        combined = sp.sin(a + b) - sp.sin(a - b)
    return sp.Mul(*rest) * combined / 2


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
