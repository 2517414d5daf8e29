"""Generalized forces by the principle of virtual work (the paper's Eq 10):
Q_i = ∂δW/∂δq_i, for viscous damping (Eq 11) and a pressure distribution
over a wing with hinged surfaces (Eqs 12–14)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import sympy as sp


def virtual_displacements(names: Sequence[str]) -> list[sp.Symbol]:
    """Symbols δq_i for the virtual displacements of the named coordinates."""
    return [sp.Symbol(f"virtual_{name}", real=True) for name in names]


def generalized_forces(virtual_work: sp.Expr, displacements: Sequence[sp.Symbol]) -> sp.Matrix:
    """Q_i = ∂δW/∂δq_i (Eq 10); δW must be linear in the δq_i."""
    forces = sp.Matrix([sp.diff(virtual_work, d) for d in displacements])
    remainder = sp.expand(virtual_work - (forces.T * sp.Matrix(displacements))[0])
    if remainder != 0:
        raise ValueError("virtual work is not linear in the virtual displacements")
    return forces


def viscous_virtual_work(damping: sp.Matrix, rates: Sequence[sp.Expr], displacements: Sequence[sp.Symbol]) -> sp.Expr:
    """δW = −δqᵀ C q̇ of a viscous damping matrix C acting on the rates."""
    return -(sp.Matrix(displacements).T * damping * sp.Matrix(list(rates)))[0]


@dataclass(frozen=True)
class HingedSurface:
    """A surface hinged at chordwise station ``hinge`` (ft, aft of the shear
    center) and spanning [hinge, hinge + chord] along the chord."""

    name: str
    hinge: sp.Symbol
    chord: sp.Symbol
    virtual_rotation: sp.Symbol


@dataclass(frozen=True)
class PressureWork:
    """The virtual work of a differential pressure p(x, y, t) (psf, positive
    up) over a wing section and the generalized forces it gives.

    Virtual displacement (Eq 13), positive down, x aft of the shear center::

        δz = δh + (x − x_p) δθ + Σ_j χ_j(x) (x − x_f,j) δδ_j

    where χ_j is 1 on surface j and 0 elsewhere: a named function χ_j(x)
    in the expressions, defined in ``indicators`` (χ_j(x) → its Piecewise),
    so that integrals of sums over many surfaces stay sums (a Piecewise
    integrand would be folded into one Piecewise of 2ⁿ cases).
    δW = −∫∫ p δz dx dy.
    """

    virtual_work: sp.Expr
    forces: sp.Matrix
    displacement: sp.Expr
    resultants: dict[str, sp.Expr]
    modal_forces: dict[sp.Symbol, tuple[sp.Expr, sp.Expr]] = field(default_factory=dict)
    indicators: dict[sp.Expr, sp.Piecewise] = field(default_factory=dict)


def pressure_virtual_work(
    pressure: sp.Expr,
    x: sp.Symbol,
    y: sp.Symbol,
    leading_edge: sp.Expr,
    trailing_edge: sp.Expr,
    semispan: sp.Symbol,
    reference_point: sp.Symbol,
    virtual_plunge: sp.Symbol,
    virtual_pitch: sp.Symbol,
    surfaces: Sequence[HingedSurface],
    modes: Sequence[tuple[sp.Symbol, sp.Expr]] = (),
) -> PressureWork:
    """Eqs 12–14: δW of the pressure and Q = (Q_h, Q_θ, Q_δ…) from it.

    Returns the generalized forces as unevaluated integrals and names them
    (Eq 14): Q_h = −L, Q_θ = M_p (nose-up moment about x_p), Q_δj = H_j.
    ``modes`` adds flexible modes (virtual displacement δξ, downward shape
    φ(x) linear in x); their forces come out as Q_ξ = −a L + b M_p with
    (a, b) in ``modal_forces``: the virtual work of the same pressure."""
    displacement = virtual_plunge + (x - reference_point) * virtual_pitch
    for virtual, shape in modes:
        displacement += shape * virtual
    indicators = {}
    for surface in surfaces:
        indicator = sp.Function(f"chi_{surface.name}", real=True)(x)
        indicators[indicator] = sp.Piecewise(
            (1, sp.And(x >= surface.hinge, x <= surface.hinge + surface.chord)), (0, True)
        )
        displacement += indicator * (x - surface.hinge) * surface.virtual_rotation
    limits = ((x, leading_edge, trailing_edge), (y, 0, semispan))
    integrand = sp.expand(pressure * displacement)
    virtual_work = -sp.Integral(integrand, *limits)
    displacements = [virtual_plunge, virtual_pitch] + [s.virtual_rotation for s in surfaces]
    displacements += [virtual for virtual, _ in modes]
    forces = sp.Matrix([-sp.Integral(sp.diff(integrand, d), *limits) for d in displacements])
    check = sp.expand(-integrand - sum(-sp.diff(integrand, d) * d for d in displacements))
    if check != 0:
        raise ValueError("pressure virtual work is not linear in the virtual displacements")
    resultants = {"L": -forces[0], "M_p": forces[1]}
    for surface, force in zip(surfaces, forces[2 : 2 + len(surfaces)], strict=True):
        resultants[f"H_{surface.name}"] = force
    modal = {}
    for virtual, shape in modes:
        # φ(x) = a + b (x − x_p): Q_ξ = −∫∫p φ = −a ∫∫p − b ∫∫p (x − x_p) = −a L + b M_p
        b = sp.diff(shape, x)
        a = sp.expand(shape - b * (x - reference_point))
        if sp.diff(b, x) != 0 or a.has(x):
            raise ValueError(f"mode shape {shape} is not linear in {x}")
        modal[virtual] = (a, b)
    return PressureWork(virtual_work, forces, displacement, resultants, modal, indicators)
