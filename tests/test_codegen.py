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


def test_matlab_block_shares_the_generator():
    """The MATLAB spelling of a block: struct fields unpacked, the same CSE and counts as Python."""
    from bact_symbolic.export.matlab import MATLAB

    x, y, q = sp.symbols("x y q_psf")
    matrices = {"M": sp.Matrix([[sp.cos(x) ** 2 * y, sp.cos(x) ** 2 + y / q]])}
    arguments = [Argument("params", (x, y)), Argument("q_psf", (q,), vector=False)]
    python, matlab = generate_block(matrices, arguments), generate_block(matrices, arguments, MATLAB)
    assert matlab.unpack == ("x = params.x;", "y = params.y;")
    assert matlab.temporaries == ("tmp0 = cos(x).^2;",)
    assert [e.code for e in matlab.matrices[0].entries] == ["tmp0.*y", "tmp0 + y./q_psf"]
    assert (matlab.operations, matlab.operations_before_cse) == (python.operations, python.operations_before_cse)


def test_temporaries_avoid_declared_names_and_matrices_must_not_shadow():
    from bact_symbolic.export.matlab import MATLAB

    tmp0, x = sp.symbols("tmp0 x")
    block = generate_block({"M": sp.Matrix([[sp.cos(x) * tmp0, sp.cos(x)]])}, [Argument("params", (x, tmp0))], MATLAB)
    assert block.temporaries == ("tmp1 = cos(x);",)
    with pytest.raises(CodegenError, match="matrix name"):
        generate_block({"x": sp.Matrix([[x]])}, [Argument("params", (x,))])


@pytest.mark.parametrize(
    ("scalars", "table", "message"),
    [
        ({"a": 1.0}, None, "no value for the parameter.s. b"),
        ({"a": 1.0, "b": 2.0, "c": 3.0}, None, "no parameter.s. c"),
        ({"a": 1.0, "b": float("nan")}, None, "not finite: b"),
        ({"a": 1.0}, ((1.0, 2.0), {"b": (1.0,)}), "one non-zero length"),
        ({"a": 1.0}, ((0.0,), {"b": (1.0,)}), "finite and positive"),
        ({"a": 1.0, "b": 1.0}, ((1.0,), {"b": (1.0,)}), "given as a value and in the"),
    ],
)
def test_matlab_values_are_checked(scalars, table, message):
    from bact_symbolic.errors import InputError
    from bact_symbolic.export.matlab import ParameterValues, SpeedTable, check_values

    speed_table = None if table is None else SpeedTable("turbulence", "Table 4", "V", table[0], table[1])
    declared = ["a", "b"] + ([] if table is None else ["V"])
    with pytest.raises(InputError, match=message):
        check_values(declared, ParameterValues(scalars, speed_table))


@pytest.mark.parametrize(
    ("name", "message"),
    [("_x", "not a MATLAB name"), ("end", "shadow"), ("zeros", "shadow"), ("cos", "shadow"), ("pi", "shadow")],
)
def test_matlab_parameter_names_are_checked(name, message):
    from bact_symbolic.export.matlab import MATLAB, check_names

    x = sp.Symbol("x")
    block = generate_block({"M": sp.Matrix([[sp.cos(x)]])}, [Argument("params", (x,))], MATLAB)
    check_names(["x", "C_Lalpha"], [block])
    with pytest.raises(CodegenError, match=message):
        check_names(["x", name], [block])
