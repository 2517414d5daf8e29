"""Exact sensitivities (generated derivatives + eigenvalue perturbation)
against central finite differences: of the generated state matrix and
equilibrium, and of a hand flutter solve and the hand Eq 19 solution of the
hand-coded model (``tests/hand_reference.py``), which shares no code with
the derivation."""

import numpy as np
import pytest

import hand_reference
from bact_symbolic.analysis.sensitivity import (
    EquilibriumSensitivity,
    FlutterSensitivity,
    equilibrium_sensitivity,
    flutter_sensitivity,
    sensitivity_module,
)
from bact_symbolic.errors import InputError
from bact_symbolic.generated import bact_linear, bact_sensitivity
from conftest import random_parameters

#: Relative step of the central differences (absolute step where a value is 0).
STEP = 1e-4
ZERO_STEP = 1e-4


def _step(value: float) -> float:
    return STEP * abs(value) if value != 0 else ZERO_STEP


def _vector(values: dict) -> np.ndarray:
    return np.array([values[name] for name in bact_linear.PARAMETER_NAMES])


# ---------------------------------------------------------------- generated derivatives


@pytest.mark.parametrize("seed", [None, 3])
def test_state_matrix_derivatives_match_differences_of_generated_A(paper_parameters, seed):
    """dA/dp and dA/dq of the sensitivity module against central differences
    of the linear module's A, at the paper's values and at a random set
    (which makes the paper's zero entries non-zero)."""
    values = paper_parameters if seed is None else random_parameters(paper_parameters, seed)
    p, q, U = _vector(values), 130.0, 400.0
    A, dA_dp, dA_dq = bact_sensitivity.state_matrix_sensitivities(p, q, U)
    np.testing.assert_allclose(A, bact_linear.state_space_matrices(p, q, U)[0], rtol=1e-12, atol=1e-12)
    for k, name in enumerate(bact_linear.PARAMETER_NAMES):
        h = 1e-6 * abs(p[k]) if p[k] else 1e-6
        up, down = p.copy(), p.copy()
        up[k] += h
        down[k] -= h
        difference = bact_linear.state_space_matrices(up, q, U)[0] - bact_linear.state_space_matrices(down, q, U)[0]
        difference /= 2 * h
        scale = max(np.abs(dA_dp[k]).max(), np.abs(A).max() / max(abs(p[k]), 1.0) * 1e-3)
        np.testing.assert_allclose(dA_dp[k], difference, rtol=0, atol=1e-6 * scale, err_msg=name)
    h = 1e-6 * q
    difference = bact_linear.state_space_matrices(p, q + h, U)[0] - bact_linear.state_space_matrices(p, q - h, U)[0]
    np.testing.assert_allclose(dA_dq, difference / (2 * h), rtol=0, atol=1e-6 * np.abs(dA_dq).max())


def test_state_matrix_derivatives_batch(paper_parameters):
    """Batch axes broadcast and lead, the parameter axis follows them."""
    p = _vector(paper_parameters)
    q = np.array([100.0, 140.0])
    A, dA_dp, dA_dq = bact_sensitivity.state_matrix_sensitivities(np.stack([p, 1.1 * p]), q[:, None], 400.0)
    assert A.shape == (2, 2, 12, 12) and dA_dp.shape == (2, 2, len(p), 12, 12) and dA_dq.shape == (2, 2, 12, 12)
    single = bact_sensitivity.state_matrix_sensitivities(1.1 * p, 140.0, 400.0)
    np.testing.assert_allclose(dA_dp[1, 1], single[1], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dA_dq[1, 1], single[2], rtol=1e-12, atol=1e-12)


def test_equilibrium_derivatives_match_differences_of_generated_equilibrium(paper_parameters):
    values = random_parameters(paper_parameters, 5)
    p, q, theta_t, delta = _vector(values), 120.0, np.radians(4.5), np.radians([10.0, -5.0, 3.0])
    q0, dq0_dp, dq0_dq = bact_sensitivity.equilibrium_sensitivities(p, q, theta_t, delta)
    np.testing.assert_allclose(q0, bact_linear.equilibrium(p, q, theta_t, delta), rtol=1e-12)
    for k, name in enumerate(bact_linear.PARAMETER_NAMES):
        h = 1e-6 * abs(p[k]) if p[k] else 1e-6
        up, down = p.copy(), p.copy()
        up[k] += h
        down[k] -= h
        difference = bact_linear.equilibrium(up, q, theta_t, delta) - bact_linear.equilibrium(down, q, theta_t, delta)
        np.testing.assert_allclose(dq0_dp[k], difference / (2 * h), rtol=1e-6, atol=1e-12, err_msg=name)
    h = 1e-6 * q
    difference = bact_linear.equilibrium(p, q + h, theta_t, delta) - bact_linear.equilibrium(p, q - h, theta_t, delta)
    np.testing.assert_allclose(dq0_dq, difference / (2 * h), rtol=1e-6)


# ---------------------------------------------------------------- flutter against the hand model


def hand_growth(values: dict, q: float, velocity: float) -> float:
    return float(np.linalg.eigvals(hand_reference.eq22(values, q, velocity)["A"]).real.max())


def hand_flutter(values: dict, velocity: float, q_low: float, q_high: float, samples: int = 41) -> tuple[float, float]:
    """First crossing of the hand model's largest real part on [q_low, q_high]:
    a uniform scan for the bracket, then bisection to 1e-14 relative.
    Returns (q_f [psf], frequency [Hz] of the critical root)."""
    grid = np.linspace(q_low, q_high, samples)
    growth = np.array([hand_growth(values, q, velocity) for q in grid])
    assert growth[0] < 0, "unstable at the start of the scan"
    first = int(np.argmax(growth > 0))
    assert first > 0, "no crossing in the scan"
    low, high = grid[first - 1], grid[first]
    while high - low > 1e-14 * high:
        middle = 0.5 * (low + high)
        if hand_growth(values, middle, velocity) > 0:
            high = middle
        else:
            low = middle
    q = 0.5 * (low + high)
    eig = np.linalg.eigvals(hand_reference.eq22(values, q, velocity)["A"])
    return q, abs(eig[np.argmax(eig.real)].imag) / (2 * np.pi)


@pytest.fixture(scope="module", params=[400.0, 500.0], ids=["400fps", "500fps"])
def flutter_case(request, model, paper_parameters):
    velocity = request.param
    exact = flutter_sensitivity(model, velocity)
    # The hand scan over the whole range finds the same first crossing.
    q_hand, f_hand = hand_flutter(paper_parameters, velocity, 0.0, 2 * exact.q_psf, 401)
    return velocity, exact, q_hand, f_hand


def test_flutter_point_is_the_hand_models(flutter_case):
    _, exact, q_hand, f_hand = flutter_case
    assert exact.kind == "flutter"
    np.testing.assert_allclose(exact.q_psf, q_hand, rtol=1e-10)  # polished by Newton on the exact ∂λ/∂q̄
    np.testing.assert_allclose(exact.frequency_hz, f_hand, rtol=1e-9)
    assert abs(exact.eigenvalue.real) < 1e-9 * abs(exact.eigenvalue)


def _hand_differences(values: dict, velocity: float, q_f: float, names) -> dict[str, tuple[float, float]]:
    """Central differences of the hand flutter solve: name → (dq_f/dp, df_f/dp)."""
    result = {}
    for name in names:
        h = _step(values[name])
        up, down = dict(values), dict(values)
        up[name] += h
        down[name] -= h
        (q_up, f_up), (q_down, f_down) = (hand_flutter(v, velocity, 0.9 * q_f, 1.1 * q_f) for v in (up, down))
        result[name] = ((q_up - q_down) / (2 * h), (f_up - f_down) / (2 * h))
    return result


def test_flutter_sensitivities_match_hand_differences(flutter_case, paper_parameters):
    """Every parameter: stability derivatives, stiffness, inertia, damping,
    geometry, and those that cannot move the flutter point (exactly 0 on
    both sides: the hand model does not read them)."""
    velocity, exact, q_f, f_f = flutter_case
    differences = _hand_differences(paper_parameters, velocity, q_f, exact.parameter_names)
    for k, name in enumerate(exact.parameter_names):
        dq, df = differences[name]
        value = paper_parameters[name]
        assert _close_relative(exact.dq_psf[k], dq, value, q_f), (name, exact.dq_psf[k], dq)
        assert _close_relative(exact.dfrequency_hz[k], df, value, f_f), (name, exact.dfrequency_hz[k], df)
        if dq == 0 and df == 0:
            assert exact.dq_psf[k] == 0 and exact.dfrequency_hz[k] == 0, name


def _close_relative(exact: float, difference: float, value: float, reference: float) -> bool:
    """Derivatives compared as relative changes (p/y) dy/dp (per ZERO_STEP where p = 0):
    to 1e-5 of the difference's, or 1e-6 absolute (measured: ~1e-8)."""
    scale = max(abs(value), ZERO_STEP) / reference
    return abs(exact - difference) * scale <= 1e-6 + 1e-5 * abs(difference) * scale


def test_flutter_sensitivity_checks_hold(flutter_case):
    """Parameters the aeroelastic block reads do move q_f; the ones that
    enter only as q̄·S scale it exactly: (S/q_f) dq_f/dS = −1."""
    _, exact, _, _ = flutter_case
    names = list(exact.parameter_names)
    for name in ("C_Malpha", "C_Lalpha", "K_theta", "K_h", "m", "I_theta", "zeta_theta", "omega_theta", "C_Mq"):
        assert exact.dq_psf[names.index(name)] != 0, name
    assert exact.normalized[names.index("S")] == pytest.approx(-1.0, abs=1e-9)
    assert exact.dfrequency_hz[names.index("S")] == pytest.approx(0.0, abs=1e-9)


def test_divergence_sensitivity_is_closed_form(model, paper_parameters):
    """At 30 fps the wing diverges at q_d = K_theta / (S c C_Malpha)."""
    exact = flutter_sensitivity(model, 30.0)
    p = paper_parameters
    q_d = p["K_theta"] / (p["S"] * p["c"] * p["C_Malpha"])
    assert exact.kind == "divergence" and exact.frequency_hz == 0.0
    np.testing.assert_allclose(exact.q_psf, q_d, rtol=1e-12)
    expected = {"K_theta": q_d / p["K_theta"], "S": -q_d / p["S"], "c": -q_d / p["c"], "C_Malpha": -q_d / p["C_Malpha"]}
    for k, name in enumerate(exact.parameter_names):
        np.testing.assert_allclose(exact.dq_psf[k], expected.get(name, 0.0), rtol=1e-9, atol=1e-9 * q_d, err_msg=name)
    assert not np.any(exact.dfrequency_hz)


def test_no_flutter_point_is_an_input_error(model):
    with pytest.raises(InputError, match=r"no flutter point at 400 fps up to 100 psf \(none\)"):
        flutter_sensitivity(model, 400.0, q_max_psf=100.0)


def test_module_for_another_model_is_refused(model):
    class Other:
        PARAMETER_NAMES = ("a",)
        STATE_NAMES = model.state_names

    with pytest.raises(InputError, match="generated for another model"):
        sensitivity_module(model, Other)


def test_flutter_as_dict(flutter_case):
    _, exact, _, _ = flutter_case
    data = exact.as_dict()
    assert set(data["parameters"]) == set(exact.parameter_names)
    for k, entry in enumerate(data["parameters"].values()):
        assert set(entry) == {"dq_psf", "dfrequency_hz", "normalized"}
        assert entry["normalized"] == pytest.approx(exact.parameter_values[k] / exact.q_psf * entry["dq_psf"])
    assert isinstance(exact, FlutterSensitivity) and data["q_psf"] == exact.q_psf


# ---------------------------------------------------------------- equilibrium against the hand model


@pytest.mark.parametrize(
    ("q", "theta_t_deg", "delta_deg"),
    [(120.0, 4.5, {}), (126.0, 0.0, {"te": 10.0, "us": 5.0}), (60.0, -2.0, {"ls": 4.0})],
)
def test_equilibrium_sensitivities_match_hand_differences(model, paper_parameters, q, theta_t_deg, delta_deg):
    exact = equilibrium_sensitivity(model, q, theta_t_deg, delta_deg)
    assert isinstance(exact, EquilibriumSensitivity)
    delta = np.radians([delta_deg.get(name, 0.0) for name in hand_reference.SURFACES])

    def pitch(values, q_psf=q):
        return theta_t_deg + np.degrees(hand_reference.equilibrium(values, q_psf, np.radians(theta_t_deg), delta)[1])

    assert exact.pitch_deg == pytest.approx(pitch(paper_parameters), rel=1e-12)
    for k, name in enumerate(exact.parameter_names):
        h = _step(paper_parameters[name])
        up, down = dict(paper_parameters), dict(paper_parameters)
        up[name] += h
        down[name] -= h
        difference = (pitch(up) - pitch(down)) / (2 * h)
        np.testing.assert_allclose(exact.dpitch_deg[k], difference, rtol=1e-6, atol=1e-12, err_msg=name)
    h = STEP * q
    np.testing.assert_allclose(
        exact.dpitch_deg_dq_psf, (pitch(paper_parameters, q + h) - pitch(paper_parameters, q - h)) / (2 * h), rtol=1e-6
    )


def test_equilibrium_normalized_and_errors(model):
    exact = equilibrium_sensitivity(model, 120.0, 4.5)
    names = list(exact.parameter_names)
    k = names.index("C_Malpha")
    assert exact.normalized[k] == pytest.approx(exact.parameter_values[k] / exact.pitch_deg * exact.dpitch_deg[k])
    assert exact.normalized[names.index("C_M0")] == 0.0  # p = 0
    data = exact.as_dict()
    assert set(data["parameters"]["K_theta"]) == {"dpitch_deg", "normalized"}
    assert {f"delta_{j}_deg" for j in model.surface_names} <= set(data)
    with pytest.raises(InputError, match="unknown surface"):
        equilibrium_sensitivity(model, 120.0, 4.5, {"flap": 1.0})
    with pytest.raises(InputError, match="q_psf"):
        equilibrium_sensitivity(model, -1.0, 4.5)
