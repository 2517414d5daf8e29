"""Approximation steps of the derivation: small angles (Eq 6 linear form) and
stiff actuators (Eqs 8–9)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from bact_symbolic.symbolic.kinematics import Signal, to_plain


def plain_variables(signals: Sequence[Signal]) -> list[sp.Symbol]:
    """The plain stand-ins of the signals: values, rates and accelerations."""
    return [v for s in signals for v in (s.value, s.rate, s.acceleration)]


def small_angle(rows: sp.Matrix, signals: Sequence[Signal]) -> sp.Matrix:
    """First-order expansion about rest (all signals, rates, accelerations zero).

    This is the small-angle step: sin φ → φ, cos φ → 1 and products of small
    quantities dropped, for every coordinate and rate, while parameters such
    as the turntable angle keep their full trigonometric form. Returns rows in
    the plain symbols of the signals.
    """
    plain = to_plain(rows, signals)
    variables = plain_variables(signals)
    at_rest = {v: 0 for v in variables}
    constant = plain.xreplace(at_rest)
    jacobian = plain.jacobian(sp.Matrix(variables)).xreplace(at_rest)
    return sp.expand(constant + jacobian * sp.Matrix(variables))


@dataclass(frozen=True)
class StiffActuatorLimit:
    """Result of the stiff-actuator step: the retained rows, the relation
    each eliminated surface obeys (Eq 8, δ = δ_c), each surface row scaled by
    ε = 1/K_δ, and that row's limit as ε → 0."""

    rows: sp.Matrix
    relations: dict[sp.Symbol, sp.Expr]
    scaled_rows: dict[sp.Symbol, sp.Expr]
    limits: dict[sp.Symbol, sp.Expr]


def stiff_actuator_limit(
    rows: sp.Matrix,
    row_names: Sequence[str],
    surfaces: Sequence[tuple[str, sp.Symbol, sp.Symbol, sp.Symbol]],
    epsilon: sp.Symbol,
) -> StiffActuatorLimit:
    """Take K_δ → ∞ with K_δ⁻¹ = ε ≪ 1 for each surface (Eqs 8–9).

    ``surfaces`` lists (row name, surface angle δ, command δ_c, stiffness K_δ).
    Each surface row, multiplied by ε = 1/K_δ, tends to δ − δ_c = 0 as ε → 0:
    the surface follows its command (Eq 8) and its row leaves the system.
    The other rows must not contain K_δ (they are unchanged to order ε⁰).
    """
    names = list(row_names)
    relations: dict[sp.Symbol, sp.Expr] = {}
    scaled: dict[sp.Symbol, sp.Expr] = {}
    limits: dict[sp.Symbol, sp.Expr] = {}
    for row_name, angle, command, stiffness in surfaces:
        row = rows[names.index(row_name)]
        scaled_row = sp.expand(row.xreplace({stiffness: 1 / epsilon}) * epsilon)
        limit = sp.limit(scaled_row, epsilon, 0)
        solution = sp.solve(limit, angle, dict=True)
        if len(solution) != 1:
            raise ValueError(f"stiff-actuator limit of row {row_name} does not fix {angle}")
        relations[angle] = solution[0][angle]
        scaled[angle] = scaled_row
        limits[angle] = limit
        if relations[angle] != command:
            raise ValueError(f"stiff-actuator limit of row {row_name} gives {relations[angle]}, not {command}")
    eliminated = {row_name for row_name, *_ in surfaces}
    stiffnesses = {stiffness for *_, stiffness in surfaces}
    kept = [rows[i] for i, name in enumerate(names) if name not in eliminated]
    for row in kept:
        if row.free_symbols & stiffnesses:
            raise ValueError("a retained row depends on an actuator stiffness")
    return StiffActuatorLimit(sp.Matrix(kept), relations, scaled, limits)
