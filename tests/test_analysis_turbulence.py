"""Turbulence RMS: the white-noise convention, Lyapunov against a numerical
integral of the PSD of the hand-coded model, the band-limited option, Table 7."""

import numpy as np
import pytest
from scipy.integrate import quad

import hand_reference
from bact_symbolic.analysis import paper
from bact_symbolic.analysis.flutter import flutter_point
from bact_symbolic.analysis.turbulence import output_variance, rms_response, turbulence_psd
from bact_symbolic.errors import InputError

SENSORS = ("lei", "leo", "tei", "teo")


@pytest.fixture(scope="module")
def q_flutter(model):
    return flutter_point(model, 400.0).q_psf


def hand_gain(paper_parameters, q_psf, feedthrough: bool):
    """|G(jω)|² of the four accelerometers due to eta, hand-coded model."""
    A, B, C, D = hand_reference.state_space(paper_parameters, q_psf, 400.0)
    b, c, d = B[:, 3], C[:4], D[:4, 3] if feedthrough else np.zeros(4)

    def squared(omega, k):
        return abs(c[k] @ np.linalg.solve(1j * omega * np.eye(12) - A, b) + d[k]) ** 2

    poles = np.linalg.eigvals(A)
    return squared, sorted({abs(p.imag) for p in poles if 0 < abs(p.imag) < 300})


def test_variance_on_the_reached_states_equals_the_full_lyapunov(model, q_flutter):
    """The noise reaches the filter and the wing, not the actuators: the
    reduced Lyapunov equation gives the full one's variances."""
    from scipy.linalg import solve_continuous_lyapunov

    from bact_symbolic.analysis.reach import reachable_states

    m = model.matrices(0.8 * q_flutter, 400.0, 400.0)
    B = m.B[:, [m.inputs.index("eta")]]
    reached = [m.states[i] for i in reachable_states(m.A, B)]
    assert reached == ["h_dot", "theta_dot", "h", "theta", "turbulence_1", "turbulence_2"]
    P = solve_continuous_lyapunov(m.A, -B @ B.T)
    np.testing.assert_allclose(output_variance(m.A, B, m.C[:4]), np.diag(m.C[:4] @ P @ m.C[:4].T), rtol=1e-10)


@pytest.mark.parametrize("sensors", [None, ("teo", "lei")])
def test_the_noise_block_gives_the_full_models_variances(model, q_flutter, sensors):
    """``rms_response`` builds only the part the noise reaches (``_NoiseBlock``):
    the same RMS as the full 12-state matrices' Lyapunov equation, at several
    conditions, reference speeds and sensor subsets."""
    from scipy.linalg import solve_continuous_lyapunov

    for fraction, velocity, reference in ((0.0, 400.0, 400.0), (0.5, 300.0, 400.0), (0.95, 400.0, 300.0)):
        q = fraction * q_flutter
        m = model.matrices(q, velocity, reference)
        chosen = list(sensors or model.sensor_names)
        rows = [m.outputs.index(name) for name in chosen]
        B = m.B[:, [m.inputs.index("eta")]]
        P = solve_continuous_lyapunov(m.A, -B @ B.T)
        expected = np.sqrt(np.diag(m.C[rows] @ P @ m.C[rows].T))
        rms = rms_response(model, q, velocity, reference, sensors=sensors)
        np.testing.assert_allclose([rms[name] for name in chosen], expected, rtol=1e-9)


def test_convention_first_order_system():
    """x' = -a x + b eta, y = c x with unit-intensity white eta: var = c² b² / (2a)."""
    a, b, c = 3.0, 2.0, 0.5
    variance = output_variance([[-a]], [[b]], [[c]])
    np.testing.assert_allclose(variance, [c**2 * b**2 / (2 * a)], rtol=1e-12)


@pytest.mark.parametrize("fraction", [0.75, 0.9])
def test_lyapunov_equals_integral_of_hand_psd(model, paper_parameters, q_flutter, fraction):
    """Variance = (1/π) ∫_0^∞ |G_sp(jω)|² dω of the strictly proper part of the hand model."""
    q = fraction * q_flutter
    ours = rms_response(model, q, 400.0, 400.0)
    squared, poles = hand_gain(paper_parameters, q, feedthrough=False)
    for k, sensor in enumerate(SENSORS):
        body = quad(squared, 0.0, 300.0, args=(k,), points=poles, limit=400, epsabs=0, epsrel=1e-10)[0]
        tail = quad(squared, 300.0, np.inf, args=(k,), limit=400, epsabs=0, epsrel=1e-10)[0]
        np.testing.assert_allclose(ours[sensor] ** 2, (body + tail) / np.pi, rtol=1e-6)


def test_band_limited_option_integrates_complete_psd(model, paper_parameters, q_flutter):
    """With a cutoff, the PSD with the w_g_dot feed-through is integrated: (1/π) ∫_0^{ω_c} |G(jω)|² dω."""
    q, cutoff_hz = 0.9 * q_flutter, 50.0
    ours = rms_response(model, q, bandwidth_hz=cutoff_hz)
    squared, poles = hand_gain(paper_parameters, q, feedthrough=True)
    for k, sensor in enumerate(SENSORS):
        exact = quad(squared, 0.0, 2 * np.pi * cutoff_hz, args=(k,), points=poles, limit=400, epsrel=1e-10)[0] / np.pi
        np.testing.assert_allclose(ours[sensor] ** 2, exact, rtol=1e-4)
    assert "feed-through included" in ours.method


def test_feedthrough_is_present_and_excluded(model, q_flutter):
    """The model does carry eta straight to the accelerations (D ≠ 0); the PSD
    without it is the strictly proper part, and the two differ by D at high frequency."""
    m = model.matrices(0.9 * q_flutter, 400.0, 400.0)
    d = m.D[:4, m.inputs.index("eta")]
    assert np.all(np.abs(d) > 0)
    psd = turbulence_psd(model, 0.9 * q_flutter, frequency_hz=[1e7])
    np.testing.assert_allclose(psd.psd_with_feedthrough_g2_per_hz[0], 2 * d**2, rtol=1e-3)
    assert np.all(psd.psd_g2_per_hz[0] < 1e-6 * psd.psd_with_feedthrough_g2_per_hz[0])


def test_psd_integrates_to_the_variance(model, q_flutter):
    """One-sided PSD in g²/Hz: ∫ PSD df over 0..∞ = variance. Fine grid to
    2 kHz; beyond, the strictly proper part falls as 1/f (relative degree one),
    so the tail is PSD(f_c) f_c."""
    q = 0.75 * q_flutter
    f = np.concatenate([np.linspace(0.0, 10.0, 100001), np.geomspace(10.0, 2000.0, 20001)[1:]])
    psd = turbulence_psd(model, q, frequency_hz=f)
    area = np.trapezoid(psd.psd_g2_per_hz, f, axis=0) + psd.psd_g2_per_hz[-1] * f[-1]
    rms = rms_response(model, q)
    np.testing.assert_allclose(area, [rms[s] ** 2 for s in psd.sensors], rtol=1e-4)


def test_table7_ratio_in_the_independent_range(model, q_flutter):
    """For any reading of the scrambled Eq 24 the 0.90/0.75 q_f ratio comes out
    at 1.73–1.78 (set by the distance to flutter), against the paper's 1.86."""
    low, high = (rms_response(model, r.q_over_qf * q_flutter)[paper.TABLE7_SENSOR] for r in paper.TABLE7)
    assert 1.73 <= high / low <= 1.78
    assert abs(paper.TABLE7_MODEL_RATIO - 1.8617) < 1e-4


def test_reference_speed_selects_table4_column(model, paper_parameters, q_flutter):
    """Turbulence at 300 fps (alpha_t 0.007) against the 400 fps column
    (alpha_t 0.082): compare with the hand model built from each Table 4 column."""
    from scipy.linalg import solve_continuous_lyapunov

    q = 0.75 * q_flutter
    for reference in (300.0, 400.0):
        row = model.parameters.turbulence_row(reference)
        p = paper_parameters | {
            "alpha_t": row.alpha_t,
            "beta_p": row.beta_p,
            "gamma_p": row.gamma_p,
            "L_t": row.L_t,
            "V_ref": row.reference_speed_fps,
        }
        A, B, C, _ = hand_reference.state_space(p, q, 400.0)
        P = solve_continuous_lyapunov(A, -np.outer(B[:, 3], B[:, 3]))
        expected = np.sqrt(np.diag(C[:4] @ P @ C[:4].T))
        ours = rms_response(model, q, 400.0, reference)
        np.testing.assert_allclose([ours[s] for s in SENSORS], expected, rtol=1e-8)


def test_unstable_condition_is_refused(model, q_flutter):
    with pytest.raises(InputError, match="not below flutter"):
        rms_response(model, 1.01 * q_flutter)


@pytest.mark.parametrize(
    "kwargs, match",
    [({"sensors": "pitch"}, "sensor"), ({"q_psf": -1.0}, "q_psf"), ({"reference_speed_fps": 0.0}, "reference")],
)
def test_bad_input(model, kwargs, match):
    with pytest.raises(InputError, match=match):
        rms_response(model, **({"q_psf": 100.0} | kwargs))


def test_a_root_within_the_marginal_band_has_no_rms(model):
    """An undamped structure at 1e-7 psf: the wing's roots at -3.3e-10 1/s, within
    the 1e-9 1/s that the flutter analyses count as marginal (and the closed loop's
    RMS refuses), so the RMS is refused as at flutter, by each method; at 1e-6 psf
    (-3.3e-9 1/s) it is computed. The Lyapunov test alone accepted the band (and at
    flutter itself accepted or refused it by the machine's rounding)."""
    undamped = model.with_parameters(zeta_h=0.0, zeta_theta=0.0)
    for call in (
        lambda: rms_response(undamped, 1e-7, 400.0, 400.0),
        lambda: rms_response(undamped, 1e-7, 400.0, 400.0, bandwidth_hz=50.0),
        lambda: turbulence_psd(undamped, 1e-7, 400.0, [1.0]),
    ):
        with pytest.raises(InputError, match=r"at flutter or too near it .* counts as marginal"):
            call()
    assert np.all(np.isfinite(list(rms_response(undamped, 1e-6, 400.0, 400.0).rms_g.values())))


def test_a_stable_root_whose_lyapunov_solution_fails_is_not_called_marginal():
    """Stable by the eigenvalues (-2e-9 1/s, outside the band) but refused by the
    Lyapunov test in working precision (a non-normal A, found by review): the message
    says so instead of calling the root marginal."""
    from bact_symbolic.analysis.turbulence import _unbounded

    message = str(_unbounded((1.0, 400.0, 400.0), np.diag([-2e-9, -1.0])))
    assert "too near flutter to bound the response in working precision" in message
    assert "marginal" not in message
    assert "counts as marginal" in str(_unbounded((1.0, 400.0, 400.0), np.diag([-2e-10, -1.0])))
