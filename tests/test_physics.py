"""Physical checks of the generated model: in-vacuo modes, flutter onset,
static equilibrium (Table 6) and the linearization of Eq 18 about Eq 19."""

import numpy as np
import pytest
from scipy.optimize import brentq

from bact_symbolic.generated import bact_linear, bact_nonlinear


def max_real_part(model, q_psf, velocity_fps=400.0):
    A = model.first_order(q_psf, velocity_fps)["A"]
    return np.max(np.linalg.eigvals(A).real)


def test_in_vacuo_modes(model, paper_parameters):
    """At q = 0 the eigenvalues solve det(M s^2 + M diag(2 zeta omega) s + K) = 0,
    the s_htheta-coupled plunge and pitch modes with their damping ratios."""
    p = paper_parameters
    eig = np.linalg.eigvals(model.first_order(0.0, 400.0)["A"])
    M = np.array([[p["m"], p["s_htheta"]], [p["s_htheta"], p["I_theta"]]])
    C = M @ np.diag([2 * p["zeta_h"] * p["omega_h"], 2 * p["zeta_theta"] * p["omega_theta"]])
    K = np.diag([p["K_h"], p["K_theta"]])
    # Quadratic eigenvalue problem by hand: det(M s^2 + C s + K) as a quartic.
    quartic = np.polynomial.Polynomial([0.0])
    poly = [[np.polynomial.Polynomial([K[i, j], C[i, j], M[i, j]]) for j in range(2)] for i in range(2)]
    quartic = poly[0][0] * poly[1][1] - poly[0][1] * poly[1][0]
    expected = quartic.roots()
    np.testing.assert_allclose(np.sort_complex(eig), np.sort_complex(expected), rtol=1e-9)
    # and with s_htheta this small they sit next to the uncoupled values
    frequencies = np.sort(np.abs(eig.imag))[::2]
    np.testing.assert_allclose(frequencies, [p["omega_h"], p["omega_theta"]], rtol=2e-3)
    zetas = np.sort(-eig.real / np.abs(eig))[::2]
    np.testing.assert_allclose(sorted(zetas), sorted([p["zeta_h"], p["zeta_theta"]]), rtol=0.05)


def test_flutter_onset_at_400_fps(model):
    """Paper: 150.8 psf, 4.16 Hz. Within 1 % and 1.5 %: the largest real part
    of the eigenvalues changes sign there."""
    assert max_real_part(model, 140.0) < 0 < max_real_part(model, 160.0)
    q_flutter = brentq(lambda q: max_real_part(model, q), 140.0, 160.0, xtol=1e-8)
    eig = np.linalg.eigvals(model.first_order(q_flutter, 400.0)["A"])
    frequency_hz = abs(eig[np.argmax(eig.real)].imag) / (2 * np.pi)
    assert abs(q_flutter / 150.8 - 1) < 0.01, q_flutter
    assert abs(frequency_hz / 4.16 - 1) < 0.015, frequency_hz


TABLE6 = [
    # mach, q_psf, theta_T, delta_TE, delta_US, paper model pitch (deg)
    (0.65, 112.0, 1.6, 0.0, 0.0, 2.17),
    (0.65, 115.0, 1.6, 0.0, -10.0, 2.05),
    (0.70, 126.0, 1.6, 0.0, 0.0, 2.28),
    (0.70, 126.0, 1.6, 10.0, 0.0, 2.20),
    (0.77, 120.0, 1.4, 0.0, 0.0, 1.95),
    (0.77, 120.0, 4.5, 0.0, 0.0, 6.27),
]


@pytest.mark.parametrize("mach, q_psf, theta_t, delta_te, delta_us, paper", TABLE6)
def test_table6_model_column(model, mach, q_psf, theta_t, delta_te, delta_us, paper):
    """Measured pitch is theta_T + theta_0; within +-0.02 deg of the paper's model."""
    _, theta0 = model.equilibrium(q_psf, np.radians(theta_t), np.radians([delta_te, delta_us, 0.0]))
    assert abs(theta_t + np.degrees(theta0) - paper) <= 0.02


def _jacobian(function, x0, step):
    columns = []
    for k in range(len(x0)):
        dx = np.zeros_like(x0)
        dx[k] = step[k]
        columns.append((function(x0 + dx) - function(x0 - dx)) / (2 * step[k]))
    return np.array(columns).T


def _linearize(residual, q0, delta0):
    """M, D, K and the B's of a residual r(q, q', q'', delta, ...) about (q0, delta0)."""
    zeros2, zeros3 = np.zeros(2), np.zeros(3)

    def at(q=q0, qd=zeros2, qdd=zeros2, d=delta0, dd=zeros3, ddd=zeros3, w=zeros2):
        return residual(q, qd, qdd, d, dd, ddd, w)

    step2, step3 = np.full(2, 1e-6), np.full(3, 1e-6)
    return {
        "K": _jacobian(lambda x: at(q=x), q0, step2),
        "D": _jacobian(lambda x: at(qd=x), zeros2, step2),
        "M": _jacobian(lambda x: at(qdd=x), zeros2, step2),
        "B_0": -_jacobian(lambda x: at(d=x), delta0, step3),
        "B_1": -_jacobian(lambda x: at(dd=x), zeros3, step3),
        "B_2": -_jacobian(lambda x: at(ddd=x), zeros3, step3),
        "E": -_jacobian(lambda x: at(w=x), zeros2, step2),
        "static": at(),
    }


def _first_order(lin):
    Minv = np.linalg.inv(lin["M"])
    return np.block([[-Minv @ lin["D"], -Minv @ lin["K"]], [np.eye(2), np.zeros((2, 2))]])


CONDITION = dict(q_psf=120.0, velocity_fps=400.0, theta_t=np.radians(4.5))


def test_eq18_linearized_about_eq19_is_eq22(model):
    """Eq 18 (generated residual), linearized numerically about the Eq 19
    equilibrium, has zero residual there and reproduces the Eq 22 matrices."""
    params = model.parameter_vector()
    delta0 = np.radians([2.0, -3.0, 1.0])
    q0 = model.equilibrium(CONDITION["q_psf"], CONDITION["theta_t"], delta0)

    def residual(*signals):
        return bact_linear.eq18_residual(
            params, CONDITION["q_psf"], CONDITION["velocity_fps"], CONDITION["theta_t"], *signals
        )

    lin = _linearize(residual, q0, delta0)
    np.testing.assert_allclose(lin["static"], 0.0, atol=1e-9)
    eq22 = model.first_order(CONDITION["q_psf"], CONDITION["velocity_fps"])
    np.testing.assert_allclose(_first_order(lin), eq22["A"], rtol=1e-7, atol=1e-7 * np.abs(eq22["A"]).max())
    Minv = np.linalg.inv(lin["M"])
    for name, key in (("B_ddot", "B_2"), ("B_dot", "B_1"), ("B_0", "B_0"), ("B_w", "E")):
        np.testing.assert_allclose(Minv @ lin[key], eq22[name][:2], rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("theta_t_deg", [4.5, 1.0, 0.1])
def test_nonlinear_equations_linearize_to_eq22(model, paper_parameters, theta_t_deg):
    """The equations before the small-angle step, linearized numerically about
    the equilibrium, agree with Eq 22 up to the small-angle error.

    That error comes from sin/cos of the equilibrium pitch θ_0 multiplying the
    small inertial couplings, so it vanishes with θ_0: the bound used is
    1e-3·θ_0 of the largest entry of A (measured: 2.4e-4·θ_0). The static
    residual at the linear equilibrium is the dropped gravity term
    g s_hθ (1 − cos θ_0) ≈ g s_hθ θ_0²/2."""
    theta_t = np.radians(theta_t_deg)
    hinge_inertias = np.array([4e-4, 3e-5, 3e-5])
    params = np.concatenate([model.parameter_vector(), hinge_inertias])
    delta0 = np.zeros(3)
    q0 = model.equilibrium(120.0, theta_t, delta0)

    def residual(*signals):
        return bact_nonlinear.residual(params, 120.0, 400.0, theta_t, *signals)

    lin = _linearize(residual, q0, delta0)
    theta0 = abs(q0[1])
    A = model.first_order(120.0, 400.0)["A"]
    error = np.abs(_first_order(lin) - A).max() / np.abs(A).max()
    assert error < 1e-3 * theta0 + 1e-8
    gravity_bound = paper_parameters["g"] * paper_parameters["s_htheta"] * theta0**2
    assert np.all(np.abs(lin["static"]) < gravity_bound + 1e-9)
