"""Generation of the sensitivity module: sparse stacked derivatives, the
declared-symbol check, and the derivatives against SymPy's own Jacobian."""

import dataclasses

import pytest
import sympy as sp

from bact_symbolic.derivation import bact, generate
from bact_symbolic.symbolic.codegen import CodegenError
from bact_symbolic.symbolic.derivatives import stacked_derivatives


@pytest.fixture(scope="module")
def derivation():
    return bact.derive(nonlinear=False)


def test_stacked_derivatives_small_case():
    x, y, z = sp.symbols("x y z")
    matrix = sp.Matrix([[x * y, 0], [sp.cos(y), z + x**2]])
    stacked = stacked_derivatives(matrix, (x, y, z))
    assert stacked.shape == (6, 2)
    assert stacked[:2, :] == sp.Matrix([[y, 0], [0, 2 * x]])
    assert stacked[2:4, :] == sp.Matrix([[x, 0], [-sp.sin(y), 0]])
    assert stacked[4:, :] == sp.Matrix([[0, 0], [0, 1]])
    with pytest.raises(ValueError, match="twice"):
        stacked_derivatives(matrix, (x, x))


def test_stacked_derivatives_of_F_are_the_jacobian(derivation):
    """Each parameter's block equals SymPy's dense derivative of F."""
    F = derivation.full.F
    symbols = derivation.parameters.symbols
    stacked = stacked_derivatives(F, symbols)
    n = F.rows
    for k, symbol in enumerate(symbols):
        assert sp.expand(stacked[k * n : (k + 1) * n, :] - F.diff(symbol)) == sp.zeros(n, F.cols), symbol


def test_undeclared_symbol_is_named(derivation):
    stray = sp.Symbol("stray_gain", real=True)
    F = derivation.full.F.copy()
    F[0, 0] += stray
    assembly = dataclasses.replace(derivation.assembly, full=dataclasses.replace(derivation.full, F=F))
    broken = dataclasses.replace(derivation, assembly=assembly)
    with pytest.raises(CodegenError, match=r"F\[0, 0\] uses undeclared symbol\(s\): stray_gain"):
        generate.sensitivity_context(broken, "versions", "python/sensitivity_model.py.jinja")
