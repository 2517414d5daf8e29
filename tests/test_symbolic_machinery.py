"""The fast paths of the symbolic machinery against SymPy's general
operations (diff, jacobian, Taylor expansion, linear solve) on small
expressions of the same kinds as the derivation's, and their failures."""

import pytest
import sympy as sp

from bact_symbolic.symbolic.coefficients import NotAffineError, affine_coefficients
from bact_symbolic.symbolic.energies import relative_angles
from bact_symbolic.symbolic.lagrange import derivative
from bact_symbolic.symbolic.lumping import LumpedParameters
from bact_symbolic.symbolic.reduction import first_order

a, b, c, x, y, z = sp.symbols("a b c x y z", real=True)


def test_derivative_is_sympys():
    expr = sp.expand(a * sp.cos(x + y) * y**2 + b * x * sp.sin(x) + c / (1 + x) + x * y * z + 3)
    for v in (x, y, z, a):
        assert sp.expand(derivative(expr, v) - sp.diff(expr, v)) == 0


def test_first_order_is_the_taylor_polynomial():
    expr = a * sp.sin(x) * sp.cos(y) + b * sp.cos(x + y) * z + c * x * y + sp.cos(c) * sp.sin(x + 2 * z) + 7
    rest = {x: 0, y: 0, z: 0}
    expected = expr.subs(rest) + sum(sp.diff(expr, v).subs(rest) * v for v in (x, y, z))
    assert first_order(expr, [x, y, z]) == sp.expand(expected)


def test_affine_coefficients_are_the_jacobian():
    rows = sp.Matrix([a * x + b * y + c, 2 * x - a * b * z, sp.cos(a) * y + 1])
    jacobian, rest = affine_coefficients(rows, [x, y, z])
    assert jacobian == sp.expand(rows.jacobian([x, y, z]))
    assert rest == sp.Matrix([c, 0, 1])


@pytest.mark.parametrize("row", [x * y, x**2, sp.sin(x), x * sp.cos(x)])
def test_affine_coefficients_reject_nonlinear_terms(row):
    with pytest.raises(NotAffineError):
        affine_coefficients(sp.Matrix([a * row + x]), [x, y])


def test_relative_angles_cancel_absolute_angles():
    theta, delta, r, e = sp.symbols("theta delta r e", real=True)
    # v of a point hinged at e on a body pitched by theta, turned by delta relative to it
    vx = -(e * sp.sin(theta) + r * sp.sin(theta + delta))
    vz = e * sp.cos(theta) + r * sp.cos(theta + delta)
    speed = relative_angles(sp.expand(vx**2 + vz**2))
    assert speed == sp.expand(e**2 + r**2 + 2 * e * r * sp.cos(delta))


def test_lumping_rewrites_and_refuses():
    m1, m2, e2 = sp.symbols("m_1 m_2 e_2", real=True)
    M, S = sp.symbols("M S", real=True)
    lumped = LumpedParameters({M: m1 + m2, S: m2 * e2}, (m1, m2, e2))
    assert lumped.rewrite(sp.expand(3 * x * (m1 + m2) + y * m2 * e2)) == 3 * x * M + y * S
    with pytest.raises(ValueError, match="not a combination"):
        lumped.rewrite(x * m1)
    with pytest.raises(ValueError, match="not independent"):
        LumpedParameters({M: m1 + m2, S: 2 * m1 + 2 * m2}, (m1, m2, e2))
