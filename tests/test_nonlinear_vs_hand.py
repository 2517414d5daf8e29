"""The generated nonlinear equations (before the small-angle step) against
the hand-coded Kane's-method reference of ``tests/hand_nonlinear.py``, at
nonzero rates, accelerations, large angles and gusts, for random rigid
bodies lumped into the model's parameters by hand (Eq 7)."""

import numpy as np
import pytest

import hand_nonlinear
from bact_symbolic.generated import bact_nonlinear
from conftest import random_parameters


def random_bodies(rng: np.random.Generator) -> dict:
    """A wing/PAPA and three surfaces of plausible size (slug, ft, slug ft²)."""
    body = {"m_1": rng.uniform(5.0, 7.0), "e_1": rng.uniform(-0.02, 0.02), "I_1": rng.uniform(2.0, 3.0)}
    for j in hand_nonlinear.SURFACES:
        body |= {
            f"m_{j}": rng.uniform(0.02, 0.2),
            f"e_{j}": rng.uniform(0.2, 0.5),
            f"r_{j}": rng.uniform(0.01, 0.1),
            f"I_{j}": rng.uniform(1e-5, 1e-3),
        }
    return body


def random_state(rng: np.random.Generator) -> dict:
    return {
        "q_psf": rng.uniform(20.0, 200.0),
        "U": rng.uniform(150.0, 600.0),
        "theta_t": rng.uniform(-0.3, 0.3),
        "q": np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.6, 0.6)]),
        "q_dot": rng.uniform(-3.0, 3.0, 2),
        "q_ddot": rng.uniform(-40.0, 40.0, 2),
        "delta": rng.uniform(-0.6, 0.6, 3),
        "delta_dot": rng.uniform(-8.0, 8.0, 3),
        "delta_ddot": rng.uniform(-300.0, 300.0, 3),
        "gust": rng.uniform(-5.0, 5.0, 2) * [1.0, 20.0],
    }


@pytest.mark.parametrize("seed", range(12))
def test_generated_nonlinear_residual_matches_kanes_method(paper_parameters, seed):
    rng = np.random.default_rng(seed)
    body = random_bodies(rng) | {"g": paper_parameters["g"]}
    p = random_parameters(paper_parameters, seed) | hand_nonlinear.lumped(body) | {"g": body["g"]}
    vector = np.array([p[name] for name in bact_nonlinear.PARAMETER_NAMES])
    x = random_state(rng)
    signals = (x["q"], x["q_dot"], x["q_ddot"], x["delta"], x["delta_dot"], x["delta_ddot"], x["gust"])
    generated = bact_nonlinear.residual(vector, x["q_psf"], x["U"], x["theta_t"], *signals)
    expected = hand_nonlinear.residual(body, p, x["q_psf"], x["U"], x["theta_t"], *signals)
    assert generated.shape == expected.shape == (2,)
    scale = np.abs(expected).max() + p["m"] * p["g"]
    np.testing.assert_allclose(generated, expected, rtol=1e-10, atol=1e-11 * scale)


def test_the_comparison_can_fail(paper_parameters):
    """A wrong lumping (the surfaces' first moment left out of s_hθ) is caught at finite angles."""
    rng = np.random.default_rng(99)
    body = random_bodies(rng) | {"g": paper_parameters["g"]}
    p = paper_parameters | hand_nonlinear.lumped(body)
    wrong = p | {"s_htheta": body["m_1"] * body["e_1"]}
    x = random_state(rng)
    signals = (x["q"], x["q_dot"], x["q_ddot"], x["delta"], x["delta_dot"], x["delta_ddot"], x["gust"])
    vector = np.array([wrong[name] for name in bact_nonlinear.PARAMETER_NAMES])
    generated = bact_nonlinear.residual(vector, x["q_psf"], x["U"], x["theta_t"], *signals)
    expected = hand_nonlinear.residual(body, p, x["q_psf"], x["U"], x["theta_t"], *signals)
    assert np.abs(generated - expected).max() > 1e-3 * np.abs(expected).max()


def test_at_rest_the_residual_is_the_static_balance(paper_parameters):
    """Zero rates, angles and gust: only springs, gravity and the θ_T lift remain (a hand number)."""
    p = paper_parameters | {"I_delta_te": 1e-4, "I_delta_us": 1e-5, "I_delta_ls": 0.0}
    vector = np.array([p[name] for name in bact_nonlinear.PARAMETER_NAMES])
    zeros2, zeros3 = np.zeros(2), np.zeros(3)
    theta_t = 0.05
    r = bact_nonlinear.residual(vector, 100.0, 400.0, theta_t, zeros2, zeros2, zeros2, zeros3, zeros3, zeros3, zeros2)
    qS = 100.0 * p["S"]
    gravity = p["g"] * np.cos(theta_t)
    expected_h = -p["m"] * gravity + qS * p["C_Lalpha"] * theta_t
    expected_theta = -p["s_htheta"] * gravity - qS * p["c"] * p["C_Malpha"] * theta_t
    np.testing.assert_allclose(r, [expected_h, expected_theta], rtol=1e-12)
