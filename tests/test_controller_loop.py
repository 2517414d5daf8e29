"""The closed loop against a hand closure (``hand_closure``: the hand-coded
plant and the controller wired as a linear-fractional interconnection,
scipy's ZOH): closed-loop flutter point and frequency to 1e-6, continuous
and digital, SISO and MIMO; the closed-loop matrices themselves; the
closed-loop frequency response and turbulence RMS."""

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm, matrix_balance, solve_continuous_lyapunov, solve_discrete_lyapunov

import controllers
import hand_closure
import hand_reference
from bact_symbolic.analysis.stability import on_boundary, split_spread
from bact_symbolic.controller.file import load_controller, make_controller
from bact_symbolic.controller.flutter import (
    closed_loop_eigenvalues,
    closed_loop_flutter_boundary,
    closed_loop_flutter_point,
    closed_loop_root_locus,
    closed_loop_stable_ranges,
    closed_loop_vg_data,
)
from bact_symbolic.controller.loop import close_loop
from bact_symbolic.controller.margins import margins
from bact_symbolic.controller.response import closed_loop_frequency_response, closed_loop_rms
from bact_symbolic.errors import InputError


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("controllers")


def controller(model, folder, name):
    return load_controller(controllers.write(folder, name), model)


@pytest.mark.parametrize("name", list(controllers.CONTROLLERS))
def test_closed_loop_flutter_matches_hand_closure(model, paper_parameters, folder, name):
    K = controller(model, folder, name)
    for velocity in (400.0, 300.0) if name == "mimo" else (400.0,):
        point = closed_loop_flutter_point(model, K, velocity, rtol=1e-10)
        q_hand, f_hand = hand_closure.flutter(paper_parameters, velocity, K)
        assert point.kind == "flutter", point
        assert abs(point.q_psf / q_hand - 1) < 1e-6, (point, q_hand)
        assert abs(point.frequency_hz / f_hand - 1) < 1e-6, (point, f_hand)
        # and the loop really changes the flutter point (the test would not see a dropped loop)
        assert abs(q_hand / 151.2357 - 1) > 0.005


@pytest.mark.parametrize("dt", [1e-5, 1e-6])
def test_a_digital_loop_with_a_short_sample_period_finds_its_hump(model, paper_parameters, dt):
    """A band-pass loop from TEO destabilizes the plunge mode in a hump from about 65 to
    78 psf (growth below 7e-4 1/s). Discretized at dt = 1e-6, the kernel's growth threshold
    applied to the Cayley plane, where eigenvalues are (s - sigma) dt/2, made it 2e-3 1/s:
    the hump was missed and flutter reported at 207 psf (3 % late at dt = 1e-5; found by
    review). The hand closure's crossing to 1e-6, and near the continuous loop's."""
    from scipy.signal import cont2discrete

    from bact_symbolic.controller.file import make_controller

    A = np.array([[0.0, 1.0, 0.0], [-676.0, -26.0, 0.0], [0.0, 0.0, -60.0]])
    B, C = np.array([[0.0], [1.0], [60.0]]), np.array([[0.0, -4.7542691592, -0.03961890966]])
    continuous = make_controller(["teo"], ["te_cmd"], A, B, C, [[0.0]])
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, np.zeros((1, 1))), dt, method="zoh")
    K = make_controller(["teo"], ["te_cmd"], Ad, Bd, Cd, Dd, dt=dt, delay_samples=1)
    point = closed_loop_flutter_point(model, K, 400.0, rtol=1e-10)
    q_hand, f_hand = hand_closure.flutter(paper_parameters, 400.0, K, q_max=120.0, step=0.5)
    assert point.kind == "flutter" and point.mode == "plunge", point
    assert abs(point.q_psf / q_hand - 1) < 1e-6 and abs(point.frequency_hz / f_hand - 1) < 1e-6, (point, q_hand)
    assert abs(point.q_psf / closed_loop_flutter_point(model, continuous, 400.0).q_psf - 1) < 0.05


def test_default_tolerance_and_boundary(model, paper_parameters, folder):
    """The default search (rtol 1e-6) brackets the hand root; the boundary gives each speed's point."""
    K = controller(model, folder, "mimo")
    boundary = closed_loop_flutter_boundary(model, K, [300.0, 400.0])
    for point in boundary.points:
        q_hand, _ = hand_closure.flutter(paper_parameters, point.velocity_fps, K)
        assert abs(point.q_psf / q_hand - 1) < 2e-6
        below, above = point.q_psf * (1 - 3e-6), point.q_psf * (1 + 3e-6)
        assert hand_closure.stable(paper_parameters, below, point.velocity_fps, K)
        assert not hand_closure.stable(paper_parameters, above, point.velocity_fps, K)
    np.testing.assert_array_equal(boundary.velocity_fps, [300.0, 400.0])


def test_zero_controller_gives_the_open_loop_point(model, folder, tmp_path):
    """A controller that does nothing: the closed loop flutters where the open loop does, in the same mode."""
    from bact_symbolic.analysis.flutter import flutter_point

    path = tmp_path / "zero.toml"
    path.write_text('[controller]\ninputs = ["tei"]\noutputs = ["te_cmd"]\nA = []\nB = []\nC = []\nD = [[0.0]]\n')
    point = closed_loop_flutter_point(model, load_controller(path, model), 400.0)
    open_point = flutter_point(model, 400.0)
    assert abs(point.q_psf / open_point.q_psf - 1) < 2e-6
    assert abs(point.frequency_hz / open_point.frequency_hz - 1) < 1e-6
    assert point.mode == open_point.mode == "pitch"


@pytest.mark.parametrize(
    "matrices",
    [
        ([], [], [], [[0.01]], 0.0, 0),  # static
        ([[-20.0]], [[1.0]], [[-0.2]], [[0.01]], 0.0, 0),  # first order with feed-through
        ([[0.9]], [[1.0]], [[-0.004]], [[-0.01]], 0.005, 1),  # digital, one sample of delay
    ],
)
def test_a_loop_that_does_not_reach_the_wing_flutters_as_the_open_loop(model, matrices, paper_parameters):
    """The lower spoiler's command reaches only its own actuator (the model's
    lower-spoiler aerodynamics do not move the wing): a loop from TEI to
    ls_cmd leaves the wing outside it. Its flutter is the open loop's, in the
    same mode, and the hand closure agrees; the root locus names the loop's
    poles (actuator and controller). Such loops used to raise while naming."""
    from bact_symbolic.analysis.flutter import flutter_point
    from bact_symbolic.controller.file import make_controller

    A, B, C, D, dt, delay = matrices
    K = make_controller(["tei"], ["ls_cmd"], A, B, C, D, dt=dt, delay_samples=delay)
    point = closed_loop_flutter_point(model, K, 400.0)
    open_point = flutter_point(model, 400.0)
    assert point.kind == open_point.kind == "flutter"
    assert abs(point.q_psf / open_point.q_psf - 1) < 2e-6 and point.mode == open_point.mode == "pitch"
    assert abs(point.frequency_hz / open_point.frequency_hz - 1) < 1e-6
    q_hand, f_hand = hand_closure.flutter(paper_parameters, 400.0, K)
    assert abs(point.q_psf / q_hand - 1) < 2e-6 and abs(point.frequency_hz / f_hand - 1) < 1e-6
    locus = closed_loop_root_locus(model, K, np.linspace(0.0, 200.0, 5))
    assert locus.modes[:2] == ("ls actuator", "ls actuator") and set(locus.modes[2:]) <= {"controller"}


@pytest.mark.parametrize("name", ["mimo", "digital-delay", "digital-mimo"])
def test_closed_loop_eigenvalues_match_hand_closure(model, paper_parameters, folder, name):
    K = controller(model, folder, name)
    for q in (0.0, 120.0, 180.0):
        ours = closed_loop_eigenvalues(model, K, q, 400.0)
        matrix = hand_closure.closed_loop_matrix(paper_parameters, q, 400.0, K)
        hand = np.linalg.eigvals(matrix)
        mine = ours.z if K.digital else ours.s
        assert mine.size == hand.size
        # the same set, to a relative 1e-7: the turbulence filter's double pole is defective,
        # and computed eigenvalues of a defective pair are only good to about sqrt(eps)
        for value in hand:
            assert np.min(np.abs(mine - value)) <= 1e-7 * max(abs(value), 1.0), value
        assert ours.stable == (hand_closure.growth(paper_parameters, q, 400.0, K) < 0)


def test_closed_loop_matrices_match_hand_closure_up_to_similarity(model, paper_parameters, folder):
    """Same characteristic polynomial as the hand closure (the state order differs)."""
    K = controller(model, folder, "mimo")
    loop = close_loop(model, K, 150.0, 400.0)
    hand = hand_closure.closed_loop_matrix(paper_parameters, 150.0, 400.0, K)
    np.testing.assert_allclose(np.poly(loop.A), np.poly(hand), rtol=1e-7)


@pytest.mark.parametrize("name, inputs", [("static", ["us", "te"]), ("mimo", ["te", "us"])])
def test_frequency_response_matches_hand_closure(model, paper_parameters, folder, name, inputs):
    """Closed-loop response to TEI and the TE deflection from an undriven command (US
    with the static gain) and from commands added at driven inputs, by a hand solve."""
    K = controller(model, folder, name)
    q, U = 130.0, 400.0
    f = np.array([0.5, 3.0, 4.2, 7.0])
    response = closed_loop_frequency_response(model, K, q, U, f, inputs, ["tei", "delta_te"])
    expected = np.radians(1.0) * _hand_response(paper_parameters, K, q, U, f, inputs)  # per degree
    expected[:, 1] *= 180 / np.pi  # deg/deg
    assert np.all(np.abs(expected) > 1e-6)
    np.testing.assert_allclose(response.response, expected, rtol=1e-9)
    assert response.units == {"tei": "g/deg", "delta_te": "deg/deg"}


def _hand_response(p, K, q, U, f, inputs):
    """TEI (g/rad) and the TE deflection (rad/rad) of the hand closed loop at f (Hz), (f, 2, inputs),
    from the commands of the surfaces ``inputs`` added at the plant inputs: the plant's and the
    controller's transfer functions at s = 2πjf, or at z = e^{2πjf dt} with the plant held (ZOH) and
    the controller's delay z^-d when digital."""
    A, B, C, D = hand_closure.plant(p, q, U, K.dt)
    u = [hand_closure.INPUTS.index(n) for n in K.outputs]
    y = [hand_closure.OUTPUTS.index(n) for n in K.inputs]
    columns = [hand_closure.INPUTS.index(f"{n}_cmd") for n in inputs]
    out = []
    for fk in f:
        x = np.exp(2j * np.pi * fk * K.dt) if K.dt > 0 else 2j * np.pi * fk
        X = np.linalg.solve(x * np.eye(12) - A, B)  # states / plant inputs
        P = C @ X + D  # plant outputs / plant inputs
        Kc = K.D if K.order == 0 else K.C @ np.linalg.solve(x * np.eye(K.order) - K.A, K.B) + K.D
        Kc = Kc * x ** -float(K.delay_samples)
        # u_all = r + E v, v = Kc P[y] u_all  ->  u_all = (I - E Kc P[y])^-1 r
        E = np.zeros((4, len(u)))
        E[u, range(len(u))] = 1.0
        total = np.linalg.solve(np.eye(4) - E @ Kc @ P[y], np.eye(4))
        out.append([(P @ total)[2, columns], (X @ total)[4, columns]])
    return np.array(out)


def test_rms_matches_hand_lyapunov(model, paper_parameters, folder):
    """Continuous: the hand closed loop's Lyapunov equation; the TE deflection and the TEI sensor."""
    K = controller(model, folder, "mimo")
    q, U = 130.0, 400.0
    result = closed_loop_rms(model, K, q, U, 400.0)
    Acl = hand_closure.closed_loop_matrix(paper_parameters, q, U, K)
    A, B, C, D = hand_reference.state_space(paper_parameters, q, U)
    # eta: into the plant states, and through D into the controller (which reads it)
    y = [hand_closure.OUTPUTS.index(n) for n in K.inputs]
    u = [hand_closure.INPUTS.index(n) for n in K.outputs]
    Bn = _noise_input(A, B, C, D, K, u, y)
    P = solve_continuous_lyapunov(Acl, -Bn @ Bn.T)
    assert abs(np.sqrt(P[4, 4]) / result["delta_te"] - 1) < 1e-8
    assert abs(np.sqrt(P[5, 5]) / result["delta_te_dot"] - 1) < 1e-8
    # TEI = C x + D u with u from the states (the white eta part excluded)
    Cu = _command_rows(Acl, A, B, C, D, K, u, y)
    tei = np.concatenate([C[2], np.zeros(K.order)]) + D[2, u] @ Cu
    assert abs(np.sqrt(tei @ P @ tei) / result["tei"] - 1) < 1e-8
    assert "delta_us" in result.rms and "delta_ls" not in result.rms  # driven surfaces only
    assert result.units["delta_te_dot"] == "rad/s"


def _noise_input(A, B, C, D, K, u, y):
    """The closed loop's eta column: the plant's, plus what the controller passes on (by hand)."""
    eta = hand_closure.INPUTS.index("eta")
    Dyu = D[np.ix_(y, u)]
    M = np.linalg.inv(np.eye(len(u)) - K.D @ Dyu)
    v = M @ K.D @ D[y, eta]  # the command from the eta feed-through
    return np.concatenate([B[:, eta] + B[:, u] @ v, K.B @ (D[y, eta] + Dyu @ v)])[:, None]


def _command_rows(Acl, A, B, C, D, K, u, y):
    """v as a function of the closed-loop state (x, x_c)."""
    Dyu = D[np.ix_(y, u)]
    M = np.linalg.inv(np.eye(len(u)) - K.D @ Dyu)
    return M @ np.hstack([K.D @ C[y], K.C])


def test_digital_rms_matches_hand_discrete_lyapunov(model, paper_parameters, folder):
    """Digital: the covariance over a sample by quadrature (not Van Loan), the
    discrete Lyapunov equation of the hand closed loop, at the samples."""
    K = controller(model, folder, "digital-delay")
    q, U = 130.0, 400.0
    result = closed_loop_rms(model, K, q, U, 400.0)
    Acl = hand_closure.closed_loop_matrix(paper_parameters, q, U, K)
    A, B, _, _ = hand_reference.state_space(paper_parameters, q, U)
    b = B[:, [3]]
    Q, _ = quad_vec(lambda s: expm(A * s) @ b @ b.T @ expm(A.T * s), 0.0, K.dt, epsabs=1e-14, epsrel=1e-12)
    full = np.zeros(Acl.shape)
    full[:12, :12] = Q
    P = solve_discrete_lyapunov(Acl, full)
    assert abs(np.sqrt(P[4, 4]) / result["delta_te"] - 1) < 1e-6
    assert abs(np.sqrt(P[5, 5]) / result["delta_te_dot"] - 1) < 1e-6
    assert "discrete" in result.method


def test_unstable_loop_has_no_rms_or_response(model, folder):
    K = controller(model, folder, "static")
    with pytest.raises(InputError, match="unstable"):
        closed_loop_rms(model, K, 200.0, 400.0)
    with pytest.raises(InputError, match="unstable"):
        closed_loop_frequency_response(model, K, 200.0, 400.0, [1.0])


def test_digital_response_stops_at_nyquist(model, folder):
    K = controller(model, folder, "digital-mimo")
    with pytest.raises(InputError, match="Nyquist frequency 50 Hz"):
        closed_loop_frequency_response(model, K, 100.0, 400.0, [10.0, 60.0])


def test_root_locus_and_vg_follow_the_modes(model, folder):
    """The tracked closed-loop eigenvalues at each q̄ are that q̄'s eigenvalues
    (loop part), named after the open-loop poles; V-g keeps the oscillatory ones."""
    K = controller(model, folder, "mimo")
    q = np.linspace(0.0, 200.0, 21)
    locus = closed_loop_root_locus(model, K, q, 400.0)
    assert locus.eigenvalues.shape == (21, 4 + 4 + K.order)  # wing, TE and US actuators, controller
    assert set(locus.modes) == {"plunge", "pitch", "te actuator", "us actuator", "controller"}
    full = closed_loop_eigenvalues(model, K, 150.0, 400.0).s
    for value in locus.eigenvalues[15]:
        assert np.min(np.abs(full - value)) < 1e-8 * max(abs(value), 1.0)
    vg = closed_loop_vg_data(model, K, q, 400.0)
    assert "pitch" in vg.modes and "plunge" in vg.modes
    pitch = vg.modes.index("pitch")
    point = closed_loop_flutter_point(model, K, 400.0)
    k = int(np.argmax(vg.damping_ratio[:, pitch] < 0))  # the pitch mode's damping changes sign there
    assert k > 0 and q[k - 1] <= point.q_psf <= q[k]


def test_closed_loop_vg_shows_real_roots_and_the_root_that_diverges(model, paper_parameters):
    """The shipped LQG loop diverges at q_D = K_θ/(S c C_Mα) on a root that is
    real at q̄ = 0 (one of the controller's real pair, which turns complex in
    between): the V-g draws it, its damping crossing zero at q_D, and every
    pole of the loop part in the closed upper half-plane at every q̄ (the V-g
    used to keep only the poles complex at q̄ = 0)."""
    from bact_symbolic.controller.report_section import EXAMPLE

    K = load_controller(EXAMPLE, model)
    p = paper_parameters
    q_divergence = p["K_theta"] / (p["S"] * p["c"] * p["C_Malpha"])  # 426.4 psf
    q = np.linspace(0.0, 500.0, 201)
    vg = closed_loop_vg_data(model, K, q, 400.0)
    locus = closed_loop_root_locus(model, K, q, 400.0)
    for row in range(0, q.size, 10):
        upper = locus.eigenvalues[row][locus.eigenvalues[row].imag >= 0]
        for value in upper:
            assert np.min(np.abs(vg.eigenvalues[row] - value)) < 1e-9 * max(abs(value), 1.0), (q[row], value)
    k = int(np.searchsorted(q, q_divergence))  # q[k - 1] < q_D < q[k]
    crossing = np.nonzero((vg.damping_ratio[k - 1] > 0) & (vg.damping_ratio[k] < 0))[0]
    assert crossing.size == 1, vg.damping_ratio[k - 1 : k + 1]
    before, after = vg.eigenvalues[k - 1, crossing[0]], vg.eigenvalues[k, crossing[0]]
    assert before.imag == after.imag == 0  # a real root
    q_zero = q[k - 1] + (q[k] - q[k - 1]) * before.real / (before.real - after.real)  # Re λ = 0, linearly
    assert abs(q_zero - q_divergence) < 0.1, (q_zero, q_divergence)


@pytest.mark.parametrize("dt", [0.0, 0.005])
@pytest.mark.parametrize("gain", [1e-3, 0.05])
def test_an_integrator_does_not_take_the_flutter_pole(model, paper_parameters, dt, gain):
    """An integrating controller on tei (A = 0, or z = 1 when digital) keeps a
    closed-loop pole at s = 0: the accelerometer's zero at s = 0 cancels it.
    That marginal pole is not the flutter pole: the pole that crosses is the
    pitch pair, as in the hand closure, where the pole just past the crossing
    (bisection on the largest real part above 1e-9 1/s) is the one with the
    largest real part. It used to be reported as divergence, 0 Hz, the
    controller's pole."""
    from bact_symbolic.controller.file import make_controller

    B = [[dt]] if dt else [[1.0]]
    K = make_controller(["tei"], ["te_cmd"], [[1.0 if dt else 0.0]], B, [[gain]], [[0.0]], dt=dt)

    def values(q):
        v = np.linalg.eigvals(hand_closure.closed_loop_matrix(paper_parameters, q, 400.0, K))
        return np.log(v.astype(complex)) / dt if dt else v

    assert np.abs(values(100.0)).min() < 1e-9  # the marginal pole stays at s = 0
    lo, hi = 100.0, 200.0
    assert values(lo).real.max() < 1e-9 < values(hi).real.max()
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if values(mid).real.max() > 1e-9 else (mid, hi)
    past = values(hi * (1 + 1e-6))
    critical = past[np.argmax(past.real)]
    for rtol in (1e-6, 1e-10):  # (at the default the crossing pole was still left of the marginal one at q̂)
        point = closed_loop_flutter_point(model, K, 400.0, rtol=rtol)
        assert (point.kind, point.mode) == ("flutter", "pitch"), point
        assert abs(point.q_psf / lo - 1) < 2 * rtol
        assert abs(point.frequency_hz / (abs(critical.imag) / (2 * np.pi)) - 1) < 1e-6


@pytest.mark.parametrize("pole, dt, delay", [(0.0, 0.0, 0), (-1e-12, 0.0, 0), (1.0, 0.01, 0), (1.0, 0.01, 1)])
def test_a_hidden_integrator_leaves_the_response_of_the_other_modes(model, paper_parameters, pole, dt, delay):
    """An exact integrator of an accelerometer leaves a closed-loop pole on the
    stability boundary (s = 0, z = 1; a leak of 1e-12 1/s is within the
    marginal band too) that no command drives: the accelerometer's double zero
    at s = 0 cancels it. The response from the commands is that of the other
    modes: the hand closure's transfer functions at s = jω (z = e^{jω dt});
    at 0 Hz, where the controller's transfer function has its pole, their
    limit: real, as a real system's at a real point, and the limit of the real
    part, even in ω, by Richardson from 1e-4 and 2e-4 Hz (nearer the pole the
    hand's rounding grows as eps/(ω dt): 2e-12 at 1e-6 Hz). Sampled, the accelerometer's
    zero at z = 1 is simple: the loop still acts at 0 Hz."""
    K = make_controller(["tei"], ["te_cmd"], [[pole]], [[1.0]], [[1e-3]], [[0.0]], dt=dt, delay_samples=delay)
    assert closed_loop_eigenvalues(model, K, 100.0, 400.0).stable
    f = np.array([0.0, 0.5, 3.0, 4.2, 7.0])  # (at 0 Hz: the pole itself, where TEI reads nothing)
    response = closed_loop_frequency_response(model, K, 100.0, 400.0, f, ["te", "us"], ["tei", "delta_te"])
    expected = np.radians(1.0) * _hand_response(paper_parameters, K, 100.0, 400.0, f[1:], ["te", "us"])
    expected[:, 1] *= 180 / np.pi
    np.testing.assert_allclose(response.response[1:], expected, rtol=1e-8)
    near = np.radians(1.0) * _hand_response(paper_parameters, K, 100.0, 400.0, [1e-4, 2e-4], ["te", "us"])
    near[:, 1] *= 180 / np.pi
    assert np.all(np.abs(response.response[0].imag) <= 1e-12)
    np.testing.assert_allclose(response.response[0].real, (4 * near[0].real - near[1].real) / 3, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("pole", [0.0, -1e-12])
def test_a_hidden_integrator_leaves_the_rms_of_the_other_modes(model, paper_parameters, pole):
    """The RMS with the integrator of TEI: the limit of the hand closure's
    Lyapunov solution as the integrator leaks less. A leak a < 0 lets the
    turbulence drive the integrator's mode by a part of order a, so its
    variance moves linearly in a: the limit from a = -1e-4 and -2e-4
    (Richardson). The hand Lyapunov equation is solved balanced (a diagonal
    scaling of the states, ``scipy.linalg.matrix_balance``): unbalanced, the
    small surface variances came out scattered by 3e-7 from one a to the next."""
    K = make_controller(["tei"], ["te_cmd"], [[pole]], [[1.0]], [[1e-3]], [[0.0]])
    result = closed_loop_rms(model, K, 100.0, 400.0, 400.0)
    A, B, C, D = hand_reference.state_space(paper_parameters, 100.0, 400.0)
    u, y = [hand_closure.INPUTS.index("te_cmd")], [hand_closure.OUTPUTS.index("tei")]

    def hand_variance(leak: float) -> np.ndarray:
        leaky = make_controller(["tei"], ["te_cmd"], [[leak]], [[1.0]], [[1e-3]], [[0.0]])
        Acl = hand_closure.closed_loop_matrix(paper_parameters, 100.0, 400.0, leaky)
        Bn = _noise_input(A, B, C, D, leaky, u, y)
        balanced, scaling = matrix_balance(Acl, permute=False)
        t = np.diagonal(scaling)
        P = solve_continuous_lyapunov(balanced, -(Bn / t[:, None]) @ (Bn / t[:, None]).T) * np.outer(t, t)
        return np.array([P[4, 4], P[5, 5]])

    limit = 2 * hand_variance(-1e-4) - hand_variance(-2e-4)
    np.testing.assert_allclose([result["delta_te"], result["delta_te_dot"]], np.sqrt(limit), rtol=1e-9)


def test_a_marginal_pole_the_response_sees_is_refused(model, paper_parameters):
    """An integrator of pitch that drives the lower spoiler, which does not move
    the wing: its pole stays at s = 0, driven by the turbulence and the commands
    through the pitch, and seen by the spoiler. The RMS (a random walk of the
    spoiler) and the response of the spoiler are refused as marginally stable;
    the response of TEI, which does not see that pole, is the open loop's (the
    hand plant's)."""
    K = make_controller(["pitch"], ["ls_cmd"], [[0.0]], [[1.0]], [[0.1]], [[0.0]])
    assert closed_loop_eigenvalues(model, K, 100.0, 400.0).stable
    for call in (
        lambda: closed_loop_rms(model, K, 100.0, 400.0),
        lambda: closed_loop_frequency_response(model, K, 100.0, 400.0, [1.0], ["te"], ["tei", "delta_ls"]),
    ):
        with pytest.raises(InputError, match=r"is marginally stable at 100 psf, 400 fps .* the response sees"):
            call()
    f = np.array([0.5, 3.0])
    response = closed_loop_frequency_response(model, K, 100.0, 400.0, f, ["te"], ["tei"])
    A, B, C, D = hand_reference.state_space(paper_parameters, 100.0, 400.0)
    te = hand_closure.INPUTS.index("te_cmd")
    for k, fk in enumerate(f):
        tei = C[2] @ np.linalg.solve(2j * np.pi * fk * np.eye(12) - A, B[:, te]) + D[2, te]
        np.testing.assert_allclose(response.response[k, 0, 0], np.radians(1.0) * tei, rtol=1e-9)
    with pytest.raises(InputError, match="is unstable at 160 psf"):
        closed_loop_rms(model, K, 160.0, 400.0)


def test_a_chain_of_integrators_is_hidden_only_where_the_whole_chain_is(model, paper_parameters):
    """An integrator of TEI on the flap (hidden: TEI's double zero) and one of the pitch on the
    lower spoiler: the flap's constant moves the pitch, which the second integrates, so the two
    poles at s = 0 form a Jordan chain, which rounding splits into two modes with all but parallel
    eigenvectors (found by review: their residues, taken mode by mode, passed the chain as hidden,
    and the RMS of a spoiler command that walks was given). The spoiler's response and the RMS are
    refused; TEI's response to the flap, which the chain does not reach, is the hand closure's. An
    integrator of the pitch that feeds nothing back instead is hidden by its output: the RMS is
    that of the flap's integrator alone."""
    K = make_controller(["tei", "pitch"], ["te_cmd", "ls_cmd"], np.zeros((2, 2)), np.eye(2), [[1e-3, 0.0], [0.0, 0.1]],
                        np.zeros((2, 2)))  # fmt: skip
    for call in (
        lambda: closed_loop_rms(model, K, 100.0, 400.0),
        lambda: closed_loop_frequency_response(model, K, 100.0, 400.0, [0.5], ["te"], ["delta_ls"]),
    ):
        with pytest.raises(InputError, match="is marginally stable at 100 psf, 400 fps"):
            call()
    f = np.array([0.5, 3.0])
    response = closed_loop_frequency_response(model, K, 100.0, 400.0, f, ["te"], ["tei"])
    expected = np.radians(1.0) * _hand_response(paper_parameters, K, 100.0, 400.0, f, ["te"])[:, 0]
    np.testing.assert_allclose(response.response[:, 0], expected, rtol=1e-8)
    quiet = make_controller(["tei", "pitch"], ["te_cmd", "ls_cmd"], np.zeros((2, 2)), np.eye(2),
                            [[1e-3, 0.0], [0.0, 0.0]], np.zeros((2, 2)))  # fmt: skip
    alone = make_controller(["tei"], ["te_cmd"], [[0.0]], [[1.0]], [[1e-3]], [[0.0]])
    ours, theirs = closed_loop_rms(model, quiet, 100.0, 400.0), closed_loop_rms(model, alone, 100.0, 400.0)
    for name in ("tei", "delta_te", "pitch"):
        assert ours[name] == pytest.approx(theirs[name], rel=1e-10)


def test_a_chain_of_integrators_on_the_boundary_is_not_flutter(model, paper_parameters):
    """The chain above stays at s = 0 at every q̄ (the flap's integrator is hidden by TEI's double
    zero, the spoiler moves nothing), but rounding splits it into a pair whose members lie past the
    marginal band (±1.25e-9 1/s on one machine, within it on another): eig called the loop unstable
    at 100 psf and flutter found a divergence of the controller at 22 psf. The pair's mean is on the
    boundary: eig counts both poles as marginal, and the flutter point is the hand closure's with the
    chain's two poles left out (bisection on the others' growth), the wing's pitch flutter."""
    K = make_controller(["tei", "pitch"], ["te_cmd", "ls_cmd"], np.zeros((2, 2)), np.eye(2), [[1e-3, 0.0], [0.0, 0.1]],
                        np.zeros((2, 2)))  # fmt: skip
    at = closed_loop_eigenvalues(model, K, 100.0, 400.0)
    assert at.stable and at.on_boundary.sum() == 2 and np.all(np.abs(at.s[at.on_boundary]) < 1e-7)

    assert np.abs(_without_chain(paper_parameters, K, 100.0)).min() > 1.0
    point = closed_loop_flutter_point(model, K, 400.0)
    assert (point.kind, point.mode) == ("flutter", "pitch"), point
    assert abs(point.q_psf / _flutter_without_chain(paper_parameters, K) - 1) < 2e-6
    assert margins(model, K, 100.0, 400.0).stable  # (it said "unstable as it is")


def _without_chain(paper_parameters, K, q):
    """The hand closed loop's poles at q̄ but a chain's two (those nearest s = 0, exactly 0 unrounded)."""
    values = np.linalg.eigvals(hand_closure.closed_loop_matrix(paper_parameters, q, 400.0, K))
    return values[np.argsort(np.abs(values))[2:]]


def _flutter_without_chain(paper_parameters, K):
    """The lowest q̄ (psf, 100 to 200) where the hand loop but its chain's two poles is unstable (bisection)."""
    lo, hi = 100.0, 200.0
    assert _without_chain(paper_parameters, K, lo).real.max() < 0 < _without_chain(paper_parameters, K, hi).real.max()
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _without_chain(paper_parameters, K, mid).real.max() > 0 else (mid, hi)
    return lo


@pytest.mark.parametrize("gain", [1.0, 3.0, 10.0])
def test_a_hidden_double_integrator_is_on_the_boundary_to_every_analysis(model, paper_parameters, gain):
    """A double integrator of TEI (found by review): TEI's double zero hides it, so its two poles stay
    at s = 0 at every q̄, split by rounding by up to 1e-6 1/s and more with the gain (past a fixed
    spread of 1e-6, a chain of gain 1 was unstable to frf and rms while eig called it stable, and its
    flutter point a divergence of the controller). The flutter point and its stable range are the hand
    closure's with the chain's two poles left out; eig, rms and margins call the loop stable below it."""
    K = make_controller(["tei"], ["te_cmd"], [[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[gain, 0.0]], [[0.0]])

    point = closed_loop_flutter_point(model, K, 400.0)
    assert (point.kind, point.mode) == ("flutter", "pitch"), point
    assert abs(point.q_psf / _flutter_without_chain(paper_parameters, K) - 1) < 2e-6
    assert closed_loop_stable_ranges(model, K, point) == ((0.0, point.q_psf),)
    for q in (15.0, 100.0):
        assert closed_loop_eigenvalues(model, K, q, 400.0).stable and margins(model, K, q, 400.0).stable
        assert closed_loop_rms(model, K, q, 400.0)["tei"] > 0


def test_on_boundary_takes_a_split_multiple_pole_whose_mean_is_on_it():
    """A Jordan block at 0 (and a pair of them at ±5j) beside a stable one, in random coordinates,
    split as rounding splits it: by δ = 1e-8, past the band, the square root of an entry δ² below
    the block's 1 (rounding of 1e-16 of an entry of 1 splits it by 1e-8). Its members' mean stays on
    the boundary; a simple pole past the band, or two whose mean is past it too, are not."""
    rng = np.random.default_rng(3)
    split = np.array([[0.0, 1.0], [1e-16, 0.0]])
    pair = np.kron(split, np.eye(2)) + np.kron(np.eye(2), [[0.0, 5.0], [-5.0, 0.0]])  # (at ±5j)
    stable = np.array([[-3.0, 1.0], [0.0, -3.0]])
    for chain in (split, pair):
        J = np.block([[chain, np.zeros((len(chain), 2))], [np.zeros((2, len(chain))), stable]])
        T = rng.normal(size=J.shape)
        values = np.linalg.eigvals(np.linalg.solve(T, J @ T))
        near = np.abs(values.real) < 1e-3
        assert near.sum() == len(chain) and np.abs(values[near].real).min() > 5e-9  # (each past the band)
        assert np.array_equal(on_boundary(values, 1e-9), near)
    # beside another candidate pair far from it (the wing's, crossing the axis): clusters are by distance
    # (found by review: an indexing slip put every candidate in one cluster, whose mean was past the band)
    near_flutter = np.array([-92.6 - 137.0j, -92.6 + 137.0j, -5.836e-07, 5.836e-07, 3.0e-05 - 26.2j, 3.0e-05 + 26.2j])
    assert split_spread(near_flutter) > 3.0e-05  # (the wing's pair is a candidate too)
    assert on_boundary(near_flutter, 1e-9).tolist() == [False, False, True, True, False, False]
    assert not on_boundary(np.array([2e-9, -1.0]), 1e-9).any()
    assert not on_boundary(np.array([5e-8, -1e-8]), 1e-9).any()  # (their mean, 2e-8, is past the band)


def test_a_digital_integrator_of_an_accelerometer_random_walks_in_turbulence(model):
    """Sampled, the accelerometer's double zero hides the integrator from the
    held commands (its response is computed above) but not from the turbulence:
    the samples of the acceleration alias the turbulence's higher frequencies
    onto 0 Hz, so their sum walks. The RMS is refused as marginally stable."""
    K = make_controller(["tei"], ["te_cmd"], [[1.0]], [[1.0]], [[1e-3]], [[0.0]], dt=0.01)
    with pytest.raises(InputError, match="is marginally stable at 100 psf, 400 fps"):
        closed_loop_rms(model, K, 100.0, 400.0)


@pytest.mark.parametrize("dt, a", [(0.0, 0.0), (0.01, 1.0)])
def test_an_integrator_outside_the_wing_loop_does_not_take_the_flutter_pole(model, dt, a):
    """A PI controller on the lower spoiler (which does not move the wing):
    its integrator's pole stays at s = 0, the wing flutters as in the open
    loop. At the crossing itself the wing's pole is still just left of the
    integrator's, so both the loop's and the plant's own poles are taken just
    past it; the plant's were taken at the crossing, and the point was
    "divergence, 0 Hz, controller"."""
    from bact_symbolic.analysis.flutter import flutter_point
    from bact_symbolic.controller.file import make_controller

    K = make_controller(["tei"], ["ls_cmd"], [[a]], [[1.0]], [[0.1]], [[0.1]], dt=dt)
    point = closed_loop_flutter_point(model, K, 400.0)
    open_point = flutter_point(model, 400.0)
    assert (point.kind, point.mode) == ("flutter", "pitch"), point
    assert abs(point.q_psf / open_point.q_psf - 1) < 2e-6
    assert abs(point.frequency_hz / open_point.frequency_hz - 1) < 1e-6


def test_a_divergence_the_controller_takes_no_part_in_is_the_wings(model, paper_parameters):
    """The shipped LQG loop is stable until the wing's static divergence,
    q_D = K_θ/(S c C_Mα) (Eq 18's stiffness K_s − K_a singular). Its
    accelerometers read nothing at s = 0, so the hand closure's null vector
    there has no controller part: the pole is named after the wing mode with
    the larger kinetic energy M_ii |x_i|², not "controller" (the closing and
    q̄ continuations meet real controller roots on the real axis)."""
    from bact_symbolic.controller.report_section import EXAMPLE

    K = load_controller(EXAMPLE, model)
    p = paper_parameters
    point = closed_loop_flutter_point(model, K, 400.0, rtol=1e-10)
    q_divergence = p["K_theta"] / (p["S"] * p["c"] * p["C_Malpha"])
    assert point.kind == "divergence" and abs(point.q_psf / q_divergence - 1) < 1e-8, point
    values, vectors = np.linalg.eig(hand_closure.closed_loop_matrix(p, q_divergence, 400.0, K))
    vector = vectors[:, np.argmin(np.abs(values))]
    plant_states = hand_reference.state_space(p, q_divergence, 400.0)[0].shape[0]
    assert np.abs(vector[plant_states:]).max() < 1e-9 * np.abs(vector).max()
    # hand state order: h', θ', h, θ, ...
    energy = {"plunge": p["m"] * abs(vector[2]) ** 2, "pitch": p["I_theta"] * abs(vector[3]) ** 2}
    assert point.mode == max(energy, key=energy.get), (point, energy)


@pytest.mark.parametrize("name", ["first-order", "example"])
def test_a_surface_that_reaches_the_wing_only_through_the_airloads_is_in_the_loop(model, paper_parameters, name):
    """Without inertial coupling (s_hδ = s_θδ = 0) the TE command moves the
    wing only through the airloads, nothing at q̄ = 0: the loop is the same
    and the hand closure's flutter point is found (the loop used to be taken
    at q̄ = 0 without the wing: a wrong point, or numpy's broadcast error)."""
    from bact_symbolic.controller.file import make_controller
    from bact_symbolic.controller.report_section import EXAMPLE

    uncoupled = {"s_hdelta_te": 0.0, "s_thetadelta_te": 0.0}
    if name == "example":
        K = load_controller(EXAMPLE, model)
    else:
        K = make_controller(["tei"], ["te_cmd"], [[-10.0]], [[1.0]], [[0.05]], [[0.0]])
    p = paper_parameters | uncoupled
    point = closed_loop_flutter_point(model.with_parameters(**uncoupled), K, 400.0, rtol=1e-10)
    q_hand, f_hand = hand_closure.flutter(p, 400.0, K, q_max=500.0)
    assert abs(point.q_psf / q_hand - 1) < 1e-6 and abs(point.frequency_hz - f_hand) <= 1e-6 * max(f_hand, 1), (
        point,
        q_hand,
        f_hand,
    )


def test_the_eigenvectors_that_name_a_pole_are_its_own():
    """Inverse iteration from a generic start, checked by its residual: a
    structured matrix whose eigenvector is orthogonal to a vector of ones
    ((1, -1) of [[-1, 2], [2, -1]]) still gets it, and a random one every
    eigenvector (against numpy's), right and left."""
    from bact_symbolic.controller.flutter import _eigenvectors

    right, left = _eigenvectors(np.array([[-1.0, 2.0], [2.0, -1.0]]), -3.0)
    np.testing.assert_allclose(right / right[0], [1.0, -1.0], atol=1e-9)
    np.testing.assert_allclose(left / left[0], [1.0, -1.0], atol=1e-9)
    A = np.random.default_rng(2).normal(size=(9, 9))
    values, vectors = np.linalg.eig(A)
    lefts = np.linalg.inv(vectors).T  # columns: left eigenvectors, yᵀA = λyᵀ
    for k in range(9):
        right, left = _eigenvectors(A, values[k] * (1 + 1e-7))
        for mine, reference in ((right, vectors[:, k]), (left, lefts[:, k])):
            cosine = abs(np.vdot(reference, mine)) / (np.linalg.norm(reference) * np.linalg.norm(mine))
            assert cosine > 1 - 1e-9, (k, cosine)


def test_the_naming_rule_without_the_wing_names_extra_states():
    """A loop part that does not reach the wing has no coordinate: each mode
    is named after the state that takes the largest part (here a diagonal
    matrix: each mode its own state)."""
    from bact_symbolic.analysis.modes import participation_base

    vectors = np.eye(3)[None]
    base, extras = participation_base(vectors, ("delta_te", "delta_te_dot", "controller_1"), [], np.zeros((1, 0)))
    assert extras == ("delta_te", "delta_te_dot", "controller_1")
    assert base.tolist() == [[0, 1, 2]]


def test_a_variance_below_zero_beyond_rounding_is_no_rms(model, folder, monkeypatch):
    """A failed Lyapunov solve (-0.0019 where the others are 1e-3: an ill-scaled loop, found by
    review) was shown as 0 g; it is NaN now, which every command reports as a fault. Rounding
    below zero (1e-20) is still 0."""
    import bact_symbolic.controller.response as response

    K = controller(model, folder, "mimo")
    honest = response.output_variance

    def failed(A, B, C):
        variance = honest(A, B, C)
        variance[0], variance[1] = -0.0019, -1e-20 * abs(variance).max()
        return variance

    monkeypatch.setattr(response, "output_variance", failed)
    rms = closed_loop_rms(model, K, 120.0, 400.0)
    first, second = rms.rms[next(iter(rms.rms))], list(rms.rms.values())[1]
    assert np.isnan(first) and second == 0.0, rms.rms


def test_the_boundary_figure_marks_divergence_apart_from_flutter(model):
    """The shipped LQG loop's first instability is the wing's static divergence up to 450 fps and
    flutter above: drawn as one 'flutter' line it read as flutter suppressed to 426 psf (found by
    review). Divergence points are open diamonds, labelled so."""
    from bact_symbolic.analysis.flutter import flutter_boundary
    from bact_symbolic.controller.flutter import closed_loop_flutter_boundary
    from bact_symbolic.controller.plots import boundary_figure
    from bact_symbolic.controller.report_section import EXAMPLE

    speeds = [400.0, 550.0]
    closed = closed_loop_flutter_boundary(model, load_controller(EXAMPLE, model), speeds)
    assert closed.kind == ("divergence", "flutter")
    axis = boundary_figure(flutter_boundary(model, speeds), closed, "LQG").axes[0]
    marked = {line.get_label(): line for line in axis.lines if not line.get_label().startswith("_")}
    assert set(marked) == {"open loop: flutter", "LQG: flutter", "LQG: divergence"}
    assert list(marked["LQG: divergence"].get_xdata()) == [400.0] and marked["LQG: divergence"].get_marker() == "D"
    assert "first instability" in axis.get_ylabel()


def _singular_at(paper_parameters, sensor: str, q: float) -> float:
    """D_c that makes I − D_c D_plant singular at q̄ (psf), 400 fps, from the hand plant's D (sensor, te_cmd)."""
    D = hand_reference.state_space(paper_parameters, q, 400.0)[3]
    return 1.0 / D[hand_reference.SENSORS.index(sensor), hand_reference.SURFACES.index("te")]


@pytest.mark.parametrize("points", [201, 77])
def test_a_loop_not_well_posed_at_one_grid_sample_is_searched_past_it(model, paper_parameters, points):
    """Found by review: a feed-through with D_c D_plant = 1 exactly at 100 psf, a grid sample
    of the default grid. A washout D_c s/(s + 3000) from lei: the loop is stable below 100 psf
    and a real pole returns from infinity above it; it was reported as flutter at 4.55 Hz with a
    stable pole. A static gain from tei, unstable wind off (hand closure): it was refused as not
    well posed. Neither may depend on whether 100 psf is on the grid."""
    d_c = _singular_at(paper_parameters, "lei", 100.0)
    washout = make_controller(["lei"], ["te_cmd"], [[-3000.0]], [[1.0]], [[-3000.0 * d_c]], [[d_c]])
    point = closed_loop_flutter_point(model, washout, 400.0, points=points)
    assert point.kind == "divergence" and abs(point.q_psf / 100.0 - 1) < 1e-5, point
    assert point.eigenvalue.real > 0, point
    static = make_controller(["tei"], ["te_cmd"], [], [], [], [[_singular_at(paper_parameters, "tei", 100.0)]])
    wind_off = np.linalg.eigvals(hand_closure.closed_loop_matrix(paper_parameters, 0.0, 400.0, static))
    assert wind_off.real.max() > 0
    point = closed_loop_flutter_point(model, static, 400.0, points=points)
    assert point.q_psf == 0.0 and point.eigenvalue.real > 0, point
