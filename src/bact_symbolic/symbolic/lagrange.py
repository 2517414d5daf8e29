"""Lagrange's equations (the paper's Eq 5) and the mass matrix of their result."""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from bact_symbolic.symbolic.kinematics import TIME, Signal


def lagrange_operator(kinetic: sp.Expr, potential: sp.Expr, coordinates: Sequence[Signal]) -> sp.Matrix:
    """The left side of Eq 5 for each coordinate q_i:

        d/dt(∂T/∂q̇_i) − ∂T/∂q_i + ∂U/∂q_i

    Equating it to the generalized force Q_i gives the equation of motion.
    """
    rows = []
    for q in coordinates:
        momentum = sp.diff(kinetic, q.d1)
        rows.append(sp.diff(momentum, TIME) - sp.diff(kinetic, q.function) + sp.diff(potential, q.function))
    return sp.Matrix(rows)


def coefficient_matrix(rows: sp.Matrix, variables: Sequence[sp.Symbol]) -> sp.Matrix:
    """∂row_i/∂v_j: for rows linear in ``variables`` the coefficient matrix,
    for nonlinear rows the configuration-dependent one (e.g. M(q) for q̈)."""
    return rows.jacobian(sp.Matrix(list(variables)))
