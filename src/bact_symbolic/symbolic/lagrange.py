"""Lagrange's equations (the paper's Eq 5) and the mass matrix of their result."""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp
from sympy.core.function import AppliedUndef

from bact_symbolic.symbolic.kinematics import TIME, Signal


def lagrange_operator(kinetic: sp.Expr, potential: sp.Expr, coordinates: Sequence[Signal]) -> sp.Matrix:
    """The left side of Eq 5 for each coordinate q_i:

        d/dt(∂T/∂q̇_i) − ∂T/∂q_i + ∂U/∂q_i

    Equating it to the generalized force Q_i gives the equation of motion.

    The partial derivatives are taken with plain stand-ins x, ẋ, ẍ for every
    function of time in T and U (differentiating by symbols, not by
    ``Derivative`` objects, which SymPy does much more slowly), and the time
    derivative of the momentum by the chain rule,
    d/dt p = Σ_x (∂p/∂x ẋ + ∂p/∂ẋ ẍ) + ∂p/∂t. The rows are returned in the
    functions of time again.
    """
    functions = sorted(
        {f for f in (kinetic + potential).atoms(AppliedUndef) if f.args == (TIME,)} | {q.function for q in coordinates},
        key=sp.default_sort_key,
    )
    stand_ins = {f: tuple(sp.Dummy(f"{f.func.__name__}_{k}", real=True) for k in range(3)) for f in functions}
    to_plain = {}
    for f, (_, rate, acceleration) in stand_ins.items():
        to_plain[sp.Derivative(f, (TIME, 2))] = acceleration
        to_plain[sp.Derivative(f, TIME)] = rate
    back = {d: derivative for derivative, d in to_plain.items()}
    back |= {value: f for f, (value, _, _) in stand_ins.items()}

    def plain(expr: sp.Expr) -> sp.Expr:
        expr = expr.xreplace({d: to_plain[d] for d in expr.atoms(sp.Derivative) if d in to_plain})
        expr = expr.xreplace({f: stand_ins[f][0] for f in functions})
        if expr.has(sp.Derivative) or any(f.has(TIME) for f in expr.atoms(AppliedUndef)):
            raise ValueError("Lagrange's equations need energies in functions of time and their first derivatives")
        return expr

    kinetic_plain, potential_plain = sp.expand(plain(kinetic)), sp.expand(plain(potential))
    rows = []
    for q in coordinates:
        value, rate, _ = stand_ins[q.function]
        momentum = derivative(kinetic_plain, rate)
        present = momentum.free_symbols
        momentum_rate = [derivative(momentum, TIME)] if TIME in present else []
        for x, x_dot, x_ddot in stand_ins.values():
            if x in present:
                momentum_rate.append(derivative(momentum, x) * x_dot)
            if x_dot in present:
                momentum_rate.append(derivative(momentum, x_dot) * x_ddot)
        row = sp.Add(*momentum_rate) - derivative(kinetic_plain, value) + derivative(potential_plain, value)
        rows.append(row.xreplace(back))
    return sp.Matrix(rows)


def derivative(expr: sp.Expr, variable: sp.Symbol) -> sp.Expr:
    """∂expr/∂variable, term by term and factor by factor (the product rule),
    with SymPy differentiating only the factors that contain the variable:
    the same derivative as ``sp.diff``, much faster on long expanded sums."""
    parts = []
    for term in sp.Add.make_args(expr):
        if variable not in term.free_symbols:
            continue
        factors = sp.Mul.make_args(term)
        for i, factor in enumerate(factors):
            if variable in factor.free_symbols:
                parts.append(sp.Mul(*factors[:i], sp.diff(factor, variable), *factors[i + 1 :]))
    return sp.Add(*parts)


def coefficient_matrix(rows: sp.Matrix, variables: Sequence[sp.Symbol]) -> sp.Matrix:
    """∂row_i/∂v_j: for rows linear in ``variables`` the coefficient matrix,
    for nonlinear rows the configuration-dependent one (e.g. M(q) for q̈)."""
    variables = list(variables)
    return sp.Matrix(rows.rows, len(variables), lambda i, j: derivative(rows[i], variables[j]))
