"""Lumped inertia parameters (the paper's Eq 7): mass-matrix entries named as
parameters, and expressions rewritten from body parameters into them."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import sympy as sp

#: A monomial in the body parameters: the exponent of each, in ``body_symbols`` order.
Monomial = tuple[int, ...]


@dataclass(frozen=True)
class _Basis:
    """The definitions as columns of a monomial-coefficient matrix, with the
    inverse of one invertible square block of it (rows ``pivots``), computed
    once: a target's coefficients on the pivot monomials give the unique
    candidate combination, which is then checked on every monomial. Exact
    rational arithmetic (``Fraction``) throughout."""

    columns: tuple[dict[Monomial, Fraction], ...]
    pivots: tuple[Monomial, ...]
    inverse: tuple[tuple[Fraction, ...], ...]

    @classmethod
    def of(cls, definitions: Sequence[sp.Expr], body_symbols: Sequence[sp.Symbol]) -> _Basis:
        columns = tuple(_monomials(sp.expand(d), body_symbols) for d in definitions)
        monomials = sorted({m for column in columns for m in column})
        matrix = sp.Matrix([[_rational(column.get(m, 0)) for column in columns] for m in monomials])
        pivot_rows = matrix.T.rref()[1]  # independent rows of the matrix: pivot columns of its transpose
        if len(pivot_rows) < len(columns):
            raise ValueError("lumped parameter definitions are not independent")
        inverse = matrix.extract(list(pivot_rows), list(range(len(columns)))).inv()
        return cls(
            columns,
            tuple(monomials[i] for i in pivot_rows),
            tuple(tuple(_fraction(inverse[i, k]) for k in range(inverse.cols)) for i in range(inverse.rows)),
        )

    def solve(self, target: dict[Monomial, Fraction]) -> list[sp.Rational] | None:
        """The coefficients a_k with Σ a_k column_k = target, or None if there are none."""
        rhs = [target.get(m, 0) for m in self.pivots]
        solution = [sum((a * b for a, b in zip(row, rhs, strict=True)), Fraction(0)) for row in self.inverse]
        for m in set(target).union(*self.columns):
            if sum(a * column.get(m, 0) for a, column in zip(solution, self.columns, strict=True)) != target.get(m, 0):
                return None
        return [_rational(a) for a in solution]


def _fraction(number: sp.Rational) -> Fraction:
    if not number.is_Rational:
        raise ValueError(f"{number} is not a rational coefficient")
    return Fraction(int(number.p), int(number.q))


def _rational(number: Fraction | int) -> sp.Rational:
    number = Fraction(number)
    return sp.Rational(number.numerator, number.denominator)


def _monomials(polynomial: sp.Expr, body_symbols: Sequence[sp.Symbol]) -> dict[Monomial, Fraction]:
    """Exponent tuple → rational coefficient of an expanded polynomial in ``body_symbols``."""
    index = {s: i for i, s in enumerate(body_symbols)}
    result: dict[Monomial, Fraction] = {}
    for term in sp.Add.make_args(polynomial):
        number, rest = term.as_coeff_Mul()
        exponents = [0] * len(body_symbols)
        for base, exponent in rest.as_powers_dict().items():
            if base == 1:
                continue
            if base not in index or not (exponent.is_Integer and exponent > 0):
                raise ValueError(f"{polynomial} is not a polynomial in the body parameters")
            exponents[index[base]] += int(exponent)
        key = tuple(exponents)
        result[key] = result.get(key, Fraction(0)) + _fraction(number)
    return {m: c for m, c in result.items() if c != 0}


@dataclass(frozen=True)
class LumpedParameters:
    """Lumped parameters defined as mass-matrix entries.

    ``definitions`` maps each lumped symbol to its polynomial in the body
    parameters (m₁, I₁, e₁, m_j, I_j, e_j, r_j). ``rewrite`` recognizes, in any
    expression, each coefficient of body parameters as a linear combination
    of the definitions — exact linear algebra on monomial coefficients, no
    simplification heuristics — and fails if one is not. The monomial matrix
    of the definitions is factored once, when the parameters are made.
    """

    definitions: dict[sp.Symbol, sp.Expr]
    body_symbols: tuple[sp.Symbol, ...]
    _basis: _Basis = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_basis", _Basis.of(list(self.definitions.values()), self.body_symbols))

    def rewrite(self, expr: sp.Expr | sp.MatrixBase) -> sp.Expr | sp.MatrixBase:
        """Express ``expr`` (a scalar or a matrix) in the lumped parameters."""
        if isinstance(expr, sp.MatrixBase):
            return expr.applyfunc(self._rewrite_scalar)
        return self._rewrite_scalar(expr)

    def _rewrite_scalar(self, expr: sp.Expr) -> sp.Expr:
        # Group the terms by their factor free of body parameters (signals,
        # trigonometric functions, g, other parameters); the rest of each term
        # is a number times a monomial of body parameters.
        body = set(self.body_symbols)
        groups: dict[sp.Expr, sp.Expr] = {}
        for term in sp.Add.make_args(sp.expand(expr)):
            number, rest = term.as_coeff_Mul()
            factors = sp.Mul.make_args(rest)
            dependent = [f for f in factors if not f.free_symbols.isdisjoint(body)]
            key = sp.Mul(*(f for f in factors if f.free_symbols.isdisjoint(body)))
            groups.setdefault(key, []).append(number * sp.Mul(*dependent))
        return sp.Add(*(key * self._combination(sp.Add(*terms)) for key, terms in groups.items()))

    def _combination(self, coefficient: sp.Expr) -> sp.Expr:
        """The linear combination Σ a_k λ_k of lumped parameters λ_k whose
        definitions sum to ``coefficient`` (a polynomial in body parameters)."""
        if coefficient.free_symbols.isdisjoint(self.body_symbols):
            return coefficient
        solution = self._basis.solve(_monomials(coefficient, self.body_symbols))
        if solution is None:
            raise ValueError(f"{coefficient} is not a combination of the lumped parameters")
        return sp.Add(*(a * s for a, s in zip(solution, self.definitions, strict=True)))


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
