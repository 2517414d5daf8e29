"""Coefficients of expressions affine in given variables, read off the terms
of the expanded expression in one pass (instead of one derivative per
variable): the Jacobian of affine rows, and what is left without them."""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp


class NotAffineError(ValueError):
    """An expression has a term that is not affine in the variables."""


def affine_coefficients(rows: sp.MatrixBase, variables: Sequence[sp.Symbol]) -> tuple[sp.Matrix, sp.Matrix]:
    """(J, r) with ``rows = J v + r`` for v = ``variables``, both expanded.

    J equals ``expand(rows.jacobian(v))`` and r the rows with v = 0, for rows
    affine in v; a term that is not (a product of two variables, a power or
    a function of one) raises ``NotAffineError`` naming it.
    """
    index = {v: k for k, v in enumerate(variables)}
    jacobian = sp.zeros(rows.rows, len(index))
    remainder = sp.zeros(rows.rows, 1)
    for i in range(rows.rows):
        coefficients: list[list[sp.Expr]] = [[] for _ in index]
        constant = []
        for term in sp.Add.make_args(sp.expand(rows[i])):
            found = term.free_symbols & index.keys()
            if not found:
                constant.append(term)
                continue
            factors = sp.Mul.make_args(term)
            variable = next(iter(found))
            others = [f for f in factors if f != variable]
            if len(found) > 1 or len(others) != len(factors) - 1 or any(variable in f.free_symbols for f in others):
                raise NotAffineError(f"row {i}: term {term} is not affine in {sorted(map(str, found))}")
            coefficients[index[variable]].append(sp.Mul(*others))
        for k, terms in enumerate(coefficients):
            jacobian[i, k] = sp.Add(*terms)
        remainder[i] = sp.Add(*constant)
    return jacobian, remainder
