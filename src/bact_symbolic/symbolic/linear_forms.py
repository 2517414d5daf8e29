"""Matrix forms of linear equations of motion: the complete equations
(Eq 18), the static equilibrium (Eq 19) and the perturbation equations
(Eqs 20–22), all by coefficient extraction — no symbolic inversion."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from bact_symbolic.symbolic.coefficients import NotAffineError, affine_coefficients
from bact_symbolic.symbolic.kinematics import Signal

#: Names of the Eq 18 matrices, in the order the paper introduces them.
EQ18_NAMES = (
    "M_s", "M_a", "D_s", "D_a", "K_s", "K_a",
    "Q_0", "Q_thetaT", "M_g", "B_2", "B_1", "B_0", "E",
)  # fmt: skip


def _values(signals: Sequence[Signal]) -> list[sp.Symbol]:
    return [s.value for s in signals]


def _rates(signals: Sequence[Signal]) -> list[sp.Symbol]:
    return [s.rate for s in signals]


def _accelerations(signals: Sequence[Signal]) -> list[sp.Symbol]:
    return [s.acceleration for s in signals]


@dataclass(frozen=True)
class SecondOrderForm:
    """Eq 18::

    (M_s − M_a) q̈ + (D_s − D_a) q̇ + (K_s − K_a) q
        = Q_0 + Q_θT θ_T + M_g g cos θ_T + B_2 δ̈ + B_1 δ̇ + B_0 δ + E w
    """

    coordinates: tuple[Signal, ...]
    surfaces: tuple[Signal, ...]
    gusts: tuple[sp.Symbol, ...]
    turntable: sp.Symbol
    gravity: sp.Symbol
    matrices: dict[str, sp.Matrix]

    def __getitem__(self, name: str) -> sp.Matrix:
        return self.matrices[name]

    @property
    def mass(self) -> sp.Matrix:
        return self["M_s"] - self["M_a"]

    @property
    def damping(self) -> sp.Matrix:
        return self["D_s"] - self["D_a"]

    @property
    def stiffness(self) -> sp.Matrix:
        return self["K_s"] - self["K_a"]

    def static_load(self, surface_values: Sequence[sp.Expr] | None = None) -> sp.Matrix:
        """Q_0 + Q_θT θ_T + M_g g cos θ_T + B_0 δ_0 (the right side of Eq 19)."""
        deltas = sp.Matrix(list(surface_values) if surface_values is not None else _values(self.surfaces))
        load = self["Q_0"] + self["Q_thetaT"] * self.turntable
        load += self["M_g"] * self.gravity * sp.cos(self.turntable)
        if deltas.rows:
            load += self["B_0"] * deltas
        return load

    def residual(self) -> sp.Matrix:
        """Left side minus right side of Eq 18, in the plain symbols."""
        q = sp.Matrix(_values(self.coordinates))
        lhs = self.mass * sp.Matrix(_accelerations(self.coordinates))
        lhs += self.damping * sp.Matrix(_rates(self.coordinates)) + self.stiffness * q
        rhs = self.static_load()
        if self.surfaces:
            rhs += self["B_2"] * sp.Matrix(_accelerations(self.surfaces))
            rhs += self["B_1"] * sp.Matrix(_rates(self.surfaces))
        if self.gusts:
            rhs += self["E"] * sp.Matrix(list(self.gusts))
        return lhs - rhs


def second_order_form(
    structural: sp.Matrix,
    aerodynamic: sp.Matrix,
    coordinates: Sequence[Signal],
    surfaces: Sequence[Signal],
    gusts: Sequence[sp.Symbol],
    turntable: sp.Symbol,
    gravity: sp.Symbol,
) -> SecondOrderForm:
    """Extract the Eq 18 matrices from linear rows ``structural − aerodynamic = 0``.

    ``structural`` holds the Lagrange rows minus the damping forces, and
    ``aerodynamic`` the aerodynamic generalized forces; both must be affine in
    the plain symbols of coordinates, surfaces and gusts (checked).
    """
    q, qd, qdd = _values(coordinates), _rates(coordinates), _accelerations(coordinates)
    d, dd, ddd = _values(surfaces), _rates(surfaces), _accelerations(surfaces)
    groups = {"q": q, "qd": qd, "qdd": qdd, "d": d, "dd": dd, "ddd": ddd, "w": list(gusts)}
    variables = [v for group in groups.values() for v in group]
    try:
        structural_jacobian, structural_constant = affine_coefficients(structural, variables)
        aero_jacobian, aero_constant = affine_coefficients(aerodynamic, variables)
    except NotAffineError as error:
        raise ValueError(f"equations are not affine in the coordinates and inputs: {error}") from None
    residual_jacobian = (structural_jacobian - aero_jacobian).applyfunc(sp.expand)
    starts = dict(zip(groups, itertools.accumulate((len(g) for g in groups.values()), initial=0), strict=False))

    def block(jacobian: sp.Matrix, name: str) -> sp.Matrix:
        return jacobian[:, starts[name] : starts[name] + len(groups[name])]

    constant = sp.expand(structural_constant - aero_constant)
    gravity_part = sp.expand(-constant.diff(gravity) / sp.cos(turntable))
    aero_constant = constant.xreplace({gravity: 0})
    matrices = {
        "M_s": block(structural_jacobian, "qdd"),
        "M_a": block(aero_jacobian, "qdd"),
        "D_s": block(structural_jacobian, "qd"),
        "D_a": block(aero_jacobian, "qd"),
        "K_s": block(structural_jacobian, "q"),
        "K_a": block(aero_jacobian, "q"),
        "Q_0": sp.expand(-aero_constant.xreplace({turntable: 0})),
        "Q_thetaT": sp.expand(-aero_constant.diff(turntable)),
        "M_g": gravity_part,
        "B_2": -block(residual_jacobian, "ddd"),
        "B_1": -block(residual_jacobian, "dd"),
        "B_0": -block(residual_jacobian, "d"),
        "E": -block(residual_jacobian, "w"),
    }
    form = SecondOrderForm(tuple(coordinates), tuple(surfaces), tuple(gusts), turntable, gravity, matrices)
    # The terms in the variables are the matrices by construction; the
    # constant terms must be Q_0 + Q_θT θ_T + M_g g cos θ_T.
    load = matrices["Q_0"] + matrices["Q_thetaT"] * turntable + matrices["M_g"] * gravity * sp.cos(turntable)
    leftover = sp.expand(constant + load)
    if leftover != sp.zeros(*leftover.shape):
        raise ValueError(f"equations are not affine in the coordinates and inputs: {leftover.T}")
    return form


@dataclass(frozen=True)
class Perturbation:
    """Eqs 20–22: the equations for q̃ = q − q_0 and δ̃ = δ − δ_0.

    ``equilibrium`` is Eq 19 as the linear system K q_0 = load (rows
    ``K q_0 − load``); ``residual`` the perturbation equations, which are Eq 18
    without its constant terms."""

    equilibrium_unknowns: tuple[sp.Symbol, ...]
    surface_bias: tuple[sp.Symbol, ...]
    equilibrium: sp.Matrix
    residual: sp.Matrix
    coordinates: tuple[Signal, ...]
    surfaces: tuple[Signal, ...]


def perturbation(form: SecondOrderForm) -> Perturbation:
    """Substitute q = q_0 + q̃, δ = δ_0 + δ̃ into Eq 18 and remove Eq 19.

    The perturbation signals reuse the plain symbols of the originals (the
    generated code names them after the coordinates); q_0 and δ_0 are new
    constant symbols. Checks that every constant term cancels.
    """
    q0 = tuple(sp.Symbol(f"{s.name}_0", real=True) for s in form.coordinates)
    d0 = tuple(sp.Symbol(f"{s.name}_0", real=True) for s in form.surfaces)
    equilibrium = form.stiffness * sp.Matrix(q0) - form.static_load(d0)
    shifted = form.residual().xreplace(
        {s.value: b + s.value for s, b in zip(form.coordinates, q0, strict=True)}
        | {s.value: b + s.value for s, b in zip(form.surfaces, d0, strict=True)}
    )
    residual = sp.expand(shifted - equilibrium)
    if residual.free_symbols & (set(q0) | set(d0) | {form.turntable}):
        raise ValueError("constant terms do not cancel in the perturbation equations")
    return Perturbation(q0, d0, equilibrium, residual, form.coordinates, form.surfaces)
