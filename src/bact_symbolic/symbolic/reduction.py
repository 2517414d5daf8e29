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
    return plain.applyfunc(lambda row: first_order(row, variables))


def first_order(expr: sp.Expr, variables: Sequence[sp.Symbol]) -> sp.Expr:
    """The first-order Taylor polynomial of ``expr`` about ``variables`` = 0,
    expanded: f(0) + Σ_v ∂f/∂v(0) v.

    Term by term of the expanded ``expr``: a product of factors f_k is, to
    first order, Π f_k(0) + Σ_j f_j'(0) Π_{k≠j} f_k(0), where f_j'(0) is the
    linear part of the factor alone (a small expression, differentiated
    directly). Terms with two or more factors that vanish at rest drop out.
    """
    small = set(variables)
    at_rest = {v: 0 for v in variables}
    cache: dict[sp.Expr, tuple[sp.Expr, sp.Expr]] = {}

    def factor(f: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
        """(value at rest, linear part) of one factor."""
        if f not in cache:
            present = [v for v in variables if v in f.free_symbols]
            if not present:
                cache[f] = (f, sp.Integer(0))
            else:
                linear = sp.Add(*(sp.diff(f, v).xreplace(at_rest) * v for v in present))
                cache[f] = (f.xreplace(at_rest), linear)
        return cache[f]

    terms = []
    for term in sp.Add.make_args(sp.expand(expr)):
        if term.free_symbols.isdisjoint(small):
            terms.append(term)
            continue
        parts = [factor(f) for f in sp.Mul.make_args(term)]
        vanishing = [k for k, (value, _) in enumerate(parts) if value == 0]
        if len(vanishing) > 1:
            continue
        values = [value for value, _ in parts]
        candidates = vanishing or range(len(parts))
        if not vanishing:
            terms.append(sp.Mul(*values))
        for j in candidates:
            if parts[j][1] != 0:
                terms.append(sp.Mul(*values[:j], parts[j][1], *values[j + 1 :]))
    return sp.expand(sp.Add(*terms))


def _limit_relation(
    scaled_row: sp.Expr, epsilon: sp.Symbol, angle: sp.Symbol, row_name: str
) -> tuple[sp.Expr, sp.Expr]:
    """The row's ε → 0 limit and the angle it fixes. A row polynomial in ε
    (the usual case: linear in the stiffness) tends to its value at ε = 0,
    and a limit linear in the angle is solved directly; anything else goes
    to ``sp.limit`` and ``sp.solve``."""
    if scaled_row.is_polynomial(epsilon):
        limit = sp.expand(scaled_row.xreplace({epsilon: 0}))
    else:
        limit = sp.limit(scaled_row, epsilon, 0)
    slope = sp.diff(limit, angle)
    if slope != 0 and not slope.has(angle):
        return limit, sp.expand(-limit.xreplace({angle: 0}) / slope)
    solution = sp.solve(limit, angle, dict=True)
    if len(solution) != 1:
        raise ValueError(f"stiff-actuator limit of row {row_name} does not fix {angle}")
    return limit, solution[0][angle]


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
        limits[angle], relations[angle] = _limit_relation(scaled_row, epsilon, angle, row_name)
        scaled[angle] = scaled_row
        if relations[angle] != command:
            raise ValueError(f"stiff-actuator limit of row {row_name} gives {relations[angle]}, not {command}")
    eliminated = {row_name for row_name, *_ in surfaces}
    stiffnesses = {stiffness for *_, stiffness in surfaces}
    kept = [rows[i] for i, name in enumerate(names) if name not in eliminated]
    for row in kept:
        if row.free_symbols & stiffnesses:
            raise ValueError("a retained row depends on an actuator stiffness")
    return StiffActuatorLimit(sp.Matrix(kept), relations, scaled, limits)
