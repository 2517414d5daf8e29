"""Lumped inertia parameters (the paper's Eq 7): mass-matrix entries named as
parameters, and expressions rewritten from body parameters into them."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp


@dataclass(frozen=True)
class LumpedParameters:
    """Lumped parameters defined as mass-matrix entries.

    ``definitions`` maps each lumped symbol to its polynomial in the body
    parameters (m₁, I₁, e₁, m_j, I_j, e_j, r_j). ``rewrite`` recognizes, in any
    expression, each coefficient of body parameters as a linear combination
    of the definitions — exact linear algebra on monomial coefficients, no
    simplification heuristics — and fails if one is not.
    """

    definitions: dict[sp.Symbol, sp.Expr]
    body_symbols: tuple[sp.Symbol, ...]

    def rewrite(self, expr):
        """Express ``expr`` (a scalar or a matrix) in the lumped parameters."""
        if isinstance(expr, sp.MatrixBase):
            return expr.applyfunc(self._rewrite_scalar)
        return self._rewrite_scalar(expr)

    def _rewrite_scalar(self, expr: sp.Expr) -> sp.Expr:
        # Group the terms by their factor free of body parameters (signals,
        # trigonometric functions, g, other parameters).
        groups: dict[sp.Expr, sp.Expr] = {}
        for term in sp.Add.make_args(sp.expand(expr)):
            key, coefficient = term.as_independent(*self.body_symbols, as_Add=False)
            number, key = key.as_coeff_Mul()
            groups[key] = groups.get(key, sp.Integer(0)) + number * coefficient
        return sp.Add(*(key * self._combination(coefficient) for key, coefficient in groups.items()))

    def _combination(self, coefficient: sp.Expr) -> sp.Expr:
        """The linear combination Σ a_k λ_k of lumped parameters λ_k whose
        definitions sum to ``coefficient`` (a polynomial in body parameters)."""
        if not coefficient.free_symbols & set(self.body_symbols):
            return coefficient
        symbols = list(self.definitions)
        polys = [sp.Poly(self.definitions[s], *self.body_symbols) for s in symbols]
        target = sp.Poly(coefficient, *self.body_symbols)
        monomials = sorted({m for p in [*polys, target] for m in p.monoms()})
        matrix = sp.Matrix([[p.coeff_monomial(m) for p in polys] for m in monomials])
        rhs = sp.Matrix([target.coeff_monomial(m) for m in monomials])
        try:
            solution, free = matrix.gauss_jordan_solve(rhs)
        except ValueError:
            raise ValueError(f"{coefficient} is not a combination of the lumped parameters") from None
        if free.shape[0]:
            raise ValueError("lumped parameter definitions are not independent")
        return sp.Add(*(a * s for a, s in zip(solution, symbols, strict=True)))


def lump(
    mass_matrix: sp.Matrix,
    entries: Sequence[tuple[sp.Symbol, int, int]],
    body_symbols: Sequence[sp.Symbol],
) -> LumpedParameters:
    """Name the mass-matrix entries at (row, column) as lumped parameters.

    Entries must be constant: take them from the small-angle mass matrix.
    """
    definitions = {symbol: sp.expand(mass_matrix[row, col]) for symbol, row, col in entries}
    for symbol, definition in definitions.items():
        if definition.free_symbols - set(body_symbols):
            raise ValueError(f"{symbol} is not a constant of the bodies: {definition}")
    return LumpedParameters(definitions, tuple(body_symbols))
