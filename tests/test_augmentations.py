"""The derivation's augmentations against hand-written frequency-domain models.

Each augmented model is derived and generated (in memory) like the paper's
model; its frequency responses must equal a hand model of the same physics,
and at neutral parameter values the paper's model itself."""

import math

import numpy as np
import pytest

import bact_symbolic
from bact_symbolic.derivation import bact, generate
from bact_symbolic.derivation.augmentations import spec
from bact_symbolic.errors import InputError
from bact_symbolic.model import Model
from synthetic import SENSORS, SURFACES, Truth

#: g per rad of command → g per degree (the hand model's unit).
PER_DEGREE = math.pi / 180

FREQUENCIES_HZ = np.array([0.7, 2.0, 3.4, 4.6, 8.0, 13.0])
CONDITION = (95.0, 380.0)


@pytest.fixture(scope="module")
def base():
    return bact_symbolic.load_model()


def augmented(*specs) -> Model:
    """The model derived with these augmentations, at Tables 1–5 and the augmentations' neutral values."""
    derivation = bact.derive(augmentations=specs, nonlinear=False)
    module = generate.module_from_source(generate.render_linear(derivation), "augmented")
    return Model(generate.known_values(derivation), module)


def response(model: Model) -> dict:
    """(input, sensor) → complex response per degree, by a dense solve per frequency."""
    m = model.matrices(*CONDITION)
    out = {}
    for f in FREQUENCIES_HZ:
        G = m.C @ np.linalg.solve(2j * math.pi * f * np.eye(m.A.shape[0]) - m.A, m.B) + m.D
        for i, name in enumerate(("te", "us")):
            for sensor in SENSORS:
                out.setdefault((name, sensor), []).append(G[m.outputs.index(sensor), i] * PER_DEGREE)
    return {k: np.array(v) for k, v in out.items()}


def assert_same(a: dict, b: dict, rtol: float):
    for key in a:
        scale = np.abs(b[key]).max()
        np.testing.assert_allclose(a[key], b[key], rtol=0, atol=rtol * scale, err_msg=str(key))


def test_neutral_values_give_the_paper_model(base):
    model = augmented(spec("control_effectiveness"), spec("structural_mode"), spec("circulatory_lags", count=2))
    assert_same(response(model), response(base), 1e-12)
    q0 = model.equilibrium(120.0, 0.03, np.array([0.1, -0.05, 0.0]))
    np.testing.assert_allclose(q0[:2], base.equilibrium(120.0, 0.03, np.array([0.1, -0.05, 0.0])), rtol=1e-12)


def test_the_delay_must_be_positive(base):
    """τ = 0 makes the Padé states singular (realized in t/T, T ∝ τ) and τ < 0
    puts their poles in the right half-plane: the module declares delay_s
    positive and the model refuses such a value."""
    model = augmented(spec("time_delay", order=2))
    actuators = ("omega_te", "omega_us", "omega_ls")  # (the actuators' frequencies: found by review, ω < 0 taken)
    assert model.positive_parameters == (*actuators, "gamma_p", "L_t", "delay_s")
    assert base.positive_parameters == (*actuators, "gamma_p", "L_t")  # (and the turbulence filter's pole and scale)
    for value in (0.0, -1e-3):
        with pytest.raises(InputError, match=f"^parameter delay_s must be positive, got {value:g}$"):
            model.with_parameters(delay_s=value)
    assert model.with_parameters(delay_s=0.02).parameters["delay_s"] == 0.02


def test_effectiveness_factor_scales_the_derivative(base):
    """Against the hand frequency-domain model with the derivatives scaled."""
    model = augmented(spec("control_effectiveness")).with_parameters(factor_CM_te=2.5, factor_CL_us=0.6)
    p = base.parameters.scalars()
    p["C_Mdelta_te"] *= 2.5
    p["C_Ldelta_us"] *= 0.6
    assert_same(response(model), Truth(p).frf(*CONDITION, FREQUENCIES_HZ), 1e-10)


def test_sensor_gain_scales_its_own_accelerometer(base):
    """Neutral gains give the paper's model; κ on TEI and LEO scales those two
    readings alone, against the hand model with the same gains (the pitch and
    plunge outputs, which are no accelerometer's, unchanged)."""
    model = augmented(spec("sensor_gain"))
    assert {f"gain_{s}" for s in SENSORS} <= set(model.parameter_names)
    assert_same(response(model), response(base), 1e-12)
    gains = {"tei": 0.8635, "leo": 1.12}
    scaled = model.with_parameters(**{f"gain_{s}": g for s, g in gains.items()})
    assert_same(response(scaled), Truth(base.parameters.scalars(), gains=gains).frf(*CONDITION, FREQUENCIES_HZ), 1e-10)
    ours, paper = scaled.matrices(*CONDITION), base.matrices(*CONDITION)
    for output in ("pitch", "plunge"):
        k = ours.outputs.index(output)
        np.testing.assert_array_equal(ours.C[k], paper.C[k])
        np.testing.assert_array_equal(ours.D[k], paper.D[k])


@pytest.mark.parametrize("delay_s", [0.002, 0.006])
def test_delay_is_the_pade_approximant(base, delay_s):
    """[2/2] Padé: (1 − sτ/2 + (sτ)²/12)/(1 + sτ/2 + (sτ)²/12), written by hand;
    and within its known error of e^{−sτ}."""
    model = augmented(spec("time_delay", order=2)).with_parameters(delay_s=delay_s)
    s = 2j * math.pi * FREQUENCIES_HZ
    x = s * delay_s
    pade = (1 - x / 2 + x**2 / 12) / (1 + x / 2 + x**2 / 12)
    paper = Truth(base.parameters.scalars()).frf(*CONDITION, FREQUENCIES_HZ)  # the hand model, no delay
    assert_same(response(model), {k: v * pade for k, v in paper.items()}, 1e-10)
    exact = {k: v * np.exp(-s * delay_s) for k, v in paper.items()}
    assert_same(response(model), exact, 1e-4)


@pytest.mark.parametrize("order", [2, 6])
def test_a_short_delay_leaves_the_closed_loop_as_it_was(base, order):
    """A 0.1 ms delay (the neutral value) moves the shipped LQG loop's turbulence RMS by
    under 0.2 % and its upper gain margin (a crossover near 100 rad/s) by under 10 %: the
    companion form in s had entries up to τ^-order (3.7e9 at order 2, 2e30 at order 6), and
    the Lyapunov solve gave 0 g at order 2 and 3.7e15 g at order 6, the margins a singular
    matrix (found by review). Realized in t/T, T = τ/((2n)!/n!)^(1/n), they are O(1/T)."""
    from bact_symbolic.controller.file import load_controller
    from bact_symbolic.controller.margins import margins
    from bact_symbolic.controller.report_section import EXAMPLE
    from bact_symbolic.controller.response import closed_loop_rms

    delayed = augmented(spec("time_delay", order=order)).with_parameters(delay_s=1e-4)
    for model in (base, delayed):
        controller = load_controller(EXAMPLE, model)
        rms = closed_loop_rms(model, controller, 136.0, 400.0)["tei"]
        upper = margins(model, controller, 170.0, 400.0).loops[0].gain_margin_upper
        if model is base:
            reference = rms, upper
    assert abs(rms / reference[0] - 1) < 2e-3 and abs(upper / reference[1] - 1) < 0.1, (rms, upper, reference)
    assert np.abs(delayed.matrices(0.0, 400.0).A).max() < 1e7  # (1.2e6 at order 6)


def test_circulatory_lag_against_hand_model(base):
    """C(s̄) = 1 − A s̄/(s̄ + b) on the circulatory forces, s̄ = s c/(2U): the
    hand model of tests/synthetic.py with that C."""
    A, b = 0.3, 0.12
    model = augmented(spec("circulatory_lags", count=1)).with_parameters(lag_amplitude_1=A, lag_pole_1=b)
    truth = Truth(base.parameters.scalars(), circulatory=lambda k: 1 - A * 1j * k / (1j * k + b))
    by_hand = {k: v for k, v in truth.frf(*CONDITION, FREQUENCIES_HZ).items()}
    assert_same(response(model), by_hand, 1e-10)


def test_structural_mode_against_hand_model(base):
    """A further mode ξ: the section moves by (φ_h + φ_θ x) ξ for the
    aerodynamics (forces by virtual work, Q_ξ = φ_h Q_h + φ_θ Q_θ), the
    sensors by their own shapes; modal mass μ, no inertial coupling."""
    values = dict(mode_frequency_hz=11.0, mode_damping_ratio=0.03, mode_mass=1.0, mode_phi_h=0.08,
                  mode_phi_theta=0.05, mode_phi_h_inboard=0.2, mode_phi_theta_inboard=0.3,
                  mode_phi_h_outboard=0.25, mode_phi_theta_outboard=0.4)  # fmt: skip
    model = augmented(spec("structural_mode")).with_parameters(**values)
    p = base.parameters.scalars()
    truth = Truth(p)
    omega = 2 * math.pi * values["mode_frequency_hz"]
    T = np.array([[1.0, 0.0, values["mode_phi_h"]], [0.0, 1.0, values["mode_phi_theta"]]])
    by_hand = {}
    for f in FREQUENCIES_HZ:
        s = 2j * math.pi * f
        M, D, K, B_inertial = truth._structure()
        A_q, A_d, _, _ = truth._aero(*CONDITION, s)
        Z = np.zeros((3, 3), dtype=complex)
        Z[:2, :2] = M * s**2 + D * s + K
        Z[2, 2] = values["mode_mass"] * (s**2 + 2 * values["mode_damping_ratio"] * omega * s + omega**2)
        Z -= T.T @ A_q @ T
        F = T.T @ A_d
        F[:2] += B_inertial * s**2
        actuators = np.array([truth.actuator(j, s) for j in SURFACES])
        x = np.linalg.solve(Z, F * actuators[None, :])
        for sensor in SENSORS:
            station = "outboard" if sensor in ("leo", "teo") else "inboard"
            d = p[f"d_{sensor}"]
            shape = values[f"mode_phi_h_{station}"] + values[f"mode_phi_theta_{station}"] * d
            down = x[0] + d * x[1] + shape * x[2]
            for i, name in enumerate(("te", "us")):
                by_hand.setdefault((name, sensor), []).append(-(s**2) * down[i] / p["g"] * math.pi / 180)
    assert_same(response(model), {k: np.array(v) for k, v in by_hand.items()}, 1e-10)


def test_an_undamped_uncoupled_mode_leaves_the_flutter_point(base):
    """A further mode with zero damping and its neutral (zero) shapes keeps its roots on the
    imaginary axis at every q̄: the largest growth then has a kink where the wing's flutter
    root crosses, which the jump test took for a mass singularity at 151.2357 psf (found by
    review). The answer is the paper model's flutter point."""
    from bact_symbolic.analysis.flutter import flutter_point

    undamped = augmented(spec("structural_mode")).with_parameters(mode_damping_ratio=0.0)
    for velocity in (300.0, 400.0):
        found, paper = flutter_point(undamped, velocity), flutter_point(base, velocity)
        assert found.kind == "flutter" and found.mode == paper.mode, found
        np.testing.assert_allclose(found.q_psf, paper.q_psf, rtol=1e-6)
        np.testing.assert_allclose(found.frequency_hz, paper.frequency_hz, rtol=1e-6)
