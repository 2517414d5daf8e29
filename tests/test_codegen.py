"""The code generator: declared symbols only, CSE, formatting, templates."""

import pytest
import sympy as sp

from bact_symbolic.symbolic.codegen import Argument, CodegenError, generate_block, python_expression


def test_undeclared_symbol_is_named():
    x, y = sp.symbols("x y")
    with pytest.raises(CodegenError, match=r"K\[0, 1\] uses undeclared symbol\(s\): y"):
        generate_block({"K": sp.Matrix([[x, x * y]])}, [Argument("params", (x,))])


def test_common_subexpressions_are_hoisted():
    x, y = sp.symbols("x y")
    block = generate_block({"M": sp.Matrix([[sp.cos(x) ** 2 * y, sp.cos(x) ** 2 + y]])}, [Argument("params", (x, y))])
    assert block.temporaries and "numpy.cos(x)" in block.temporaries[0]
    assert block.operations < block.operations_before_cse
    assert block.unpack == ("x = params[..., 0]", "y = params[..., 1]")


def test_readable_powers():
    x = sp.Symbol("x")
    assert python_expression(1 / x) == "1/x"
    assert python_expression(x**-2) == "1/x**2"
    assert python_expression(sp.sqrt(x)) == "numpy.sqrt(x)"
