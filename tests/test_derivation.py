"""Symbolic checks of the derivation against hand derivations."""

import numpy as np
import pytest
import sympy as sp

from bact_symbolic.derivation import bact

#: The paper's surfaces (the shipped system file), for the hand derivations.
SURFACES = ("te", "us", "ls")


@pytest.fixture(scope="module")
def derivation():
    return bact.derive()


def test_lumped_parameters_match_hand_derivation(derivation):
    """Eq 7 by hand from T = ½m₁(ḣ+e₁θ̇)² + ½I₁θ̇² + Σ ½m_j(ḣ+e_jθ̇+r_j(θ̇+δ̇_j))² + ½I_j(θ̇+δ̇_j)²."""
    b = derivation.body_parameters
    p = derivation.parameters
    m1, I1, e1 = b["m_1"], b["I_1"], b["e_1"]
    expected = {
        p["m"]: m1 + sum(b[f"m_{j}"] for j in SURFACES),
        p["s_htheta"]: m1 * e1 + sum(b[f"m_{j}"] * (b[f"e_{j}"] + b[f"r_{j}"]) for j in SURFACES),
        p["I_theta"]: I1
        + m1 * e1**2
        + sum(b[f"I_{j}"] + b[f"m_{j}"] * (b[f"e_{j}"] + b[f"r_{j}"]) ** 2 for j in SURFACES),
    }
    for j in SURFACES:
        m, inertia, e, r = b[f"m_{j}"], b[f"I_{j}"], b[f"e_{j}"], b[f"r_{j}"]
        expected[p[f"s_hdelta_{j}"]] = m * r
        expected[p[f"s_thetadelta_{j}"]] = inertia + m * r**2 + m * e * r
        expected[b[f"I_delta_{j}"]] = inertia + m * r**2
    assert set(derivation.structure.lumped.definitions) == set(expected)
    for symbol, definition in expected.items():
        assert sp.simplify(derivation.structure.lumped.definitions[symbol] - definition) == 0, symbol


def test_no_inertial_coupling_between_surfaces(derivation):
    M = derivation.structure.eq6_lumped["M"]
    for a in range(2, 5):
        for b_ in range(2, 5):
            if a != b_:
                assert M[a, b_] == 0


def test_mass_matrix_symmetric_positive_definite(derivation):
    """M = M(body parameters) is symmetric, and positive definite for any
    positive masses and inertias (random draws), as kinetic energy must be."""
    M = derivation.structure.eq6["M"]
    assert sp.simplify(M - M.T) == sp.zeros(5, 5)
    symbols = sorted(M.free_symbols, key=str)
    rng = np.random.default_rng(7)
    f = sp.lambdify(symbols, M, "numpy")
    for _ in range(50):
        values = {}
        for s in symbols:
            name = str(s)
            values[s] = rng.uniform(0.01, 2.0) if name[0] in "mI" else rng.uniform(-1.0, 1.0)
        eig = np.linalg.eigvalsh(np.array(f(*[values[s] for s in symbols]), dtype=float))
        assert eig.min() > 0


def test_eq9_by_hand(derivation):
    """Eq 9: wing rows with δ = δ_c, inertial coupling to δ̈ kept."""
    p = derivation.parameters
    eq9 = derivation.structure.eq9
    assert eq9["M"] == sp.Matrix([[p["m"], p["s_htheta"]], [p["s_htheta"], p["I_theta"]]])
    assert eq9["K"] == sp.diag(p["K_h"], p["K_theta"])
    gravity = p["g"] * sp.cos(derivation.conditions["theta_t"])
    assert sp.expand(eq9["gravity"] - sp.Matrix([p["m"], p["s_htheta"]]) * gravity) == sp.zeros(2, 1)
    expected_b = -sp.Matrix([[p[f"s_hdelta_{j}"] for j in SURFACES], [p[f"s_thetadelta_{j}"] for j in SURFACES]])
    assert eq9["B_inertial"] == expected_b
    for delta, command in zip(derivation.signals.surfaces, derivation.signals.commands, strict=True):
        assert derivation.structure.stiff.relations[delta.value] == command.value


def test_damping_by_virtual_work(derivation):
    """Eq 11: Q_nc = −M diag(2ζ_hω_h, 2ζ_θω_θ) q̇."""
    p, s = derivation.parameters, derivation.signals
    M = sp.Matrix([[p["m"], p["s_htheta"]], [p["s_htheta"], p["I_theta"]]])
    expected = -M * sp.diag(2 * p["zeta_h"] * p["omega_h"], 2 * p["zeta_theta"] * p["omega_theta"])
    expected = expected * sp.Matrix([s.plunge.rate, s.pitch.rate])
    assert sp.expand(derivation.structure.damping_forces - expected) == sp.zeros(2, 1)


def test_pressure_virtual_work_gives_lift_and_moment(derivation):
    """Eq 14: Q_h = −∫∫p, Q_θ = −∫∫p(x − x_p), Q_δ = −∫∫_surface p(x − x_f).

    The sign is checked exactly: p is the upward differential pressure, so
    a uniform p > 0 lifts the wing and, h being positive down, Q_h = −L < 0."""
    forces = derivation.aerodynamics.pressure.forces
    sign, integral_h = forces[0].as_coeff_Mul()
    assert sign == -1 and isinstance(integral_h, sp.Integral)
    pressure = integral_h.function
    assert pressure.func.__name__ == "p"
    x_p = sp.Symbol("x_p", real=True)
    x = sp.Symbol("x", real=True)
    sign, integral_theta = forces[1].as_coeff_Mul()
    assert sign == -1 and isinstance(integral_theta, sp.Integral)
    assert sp.expand(integral_theta.function - pressure * (x - x_p)) == 0
    # a uniform pressure p0 over the wing (chord c⁻ + c⁺, span b): Q_h = −p0 (c⁻ + c⁺) b exactly
    p0 = sp.Symbol("p_0", positive=True)
    uniform = forces[0].replace(pressure.func, lambda *args: p0).doit()
    (x_limits, y_limits) = integral_h.limits
    area = (x_limits[2] - x_limits[1]) * (y_limits[2] - y_limits[1])
    assert sp.simplify(uniform + p0 * area) == 0
    positive = {s: 1 for s in area.free_symbols}
    assert uniform.subs(positive | {p0: 1}) == -(area.subs(positive))


def test_small_angle_and_perturbation_steps(derivation):
    """The perturbation equations are Eq 18 without its constant terms."""
    form = derivation.eq18
    residual = derivation.eq22.residual
    zero = {v: 0 for s in (*form.coordinates, *form.surfaces) for v in (s.value, s.rate, s.acceleration)}
    zero |= {w: 0 for w in form.gusts}
    assert residual.xreplace(zero) == sp.zeros(2, 1)
    assert sp.expand(residual - (form.residual() - form.residual().xreplace(zero))) == sp.zeros(2, 1)
