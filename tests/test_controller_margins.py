"""Margins checked by scaling the loop of the hand closure (``hand_closure``):
the loop is stable just inside each reported gain and phase margin and
unstable just outside (±1 %), also where the open loop is unstable; the disk
margins against the hand sensitivity and random perturbations in the disk."""

import numpy as np
import pytest
from scipy.signal import cont2discrete

import controllers
import hand_closure
import hand_reference
from bact_symbolic.controller.file import load_controller, make_controller
from bact_symbolic.controller.margins import GAIN_LIMIT, disk_gains, disk_phase_deg, margins, mu_upper_bound
from bact_symbolic.controller.report_section import EXAMPLE

CASES = [
    # (controller, q psf): open loop unstable above 151.2 psf at 400 fps
    ("example", 170.0),
    ("example", 196.6),
    ("example", 100.0),
    ("mimo", 140.0),
    ("digital-delay", 160.0),
    ("digital-mimo", 155.0),
]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("controllers")


def controller(model, folder, name):
    path = EXAMPLE if name == "example" else controllers.write(folder, name)
    return load_controller(path, model)


def factors(K, j, value):
    f = np.ones(len(K.outputs), dtype=complex if np.iscomplexobj(value) else float)
    f[j] = value
    return f


@pytest.mark.parametrize("name, q", CASES)
def test_margins_are_where_the_hand_loop_goes_unstable(model, paper_parameters, folder, name, q):
    check_against_the_hand_loop(model, paper_parameters, controller(model, folder, name), q)


def random_controller(seed: int, order: int, digital: bool):
    """A stable random controller on the flap and the upper spoiler from two sensors,
    with a feed-through (and a sample of delay when digital)."""
    rng = np.random.default_rng(seed)
    if digital:
        A = 0.85 * np.eye(order) + 0.05 * rng.normal(size=(order, order))
    else:
        A = rng.normal(size=(order, order)) * 4 - 25 * np.eye(order)
    B = rng.normal(size=(order, 2))
    C = 0.03 * rng.normal(size=(2, order)) / np.sqrt(order)
    D = 0.004 * rng.normal(size=(2, 2))
    return make_controller(
        ["tei", "teo"], ["te_cmd", "us_cmd"], A, B, C, D, dt=0.005 if digital else 0.0, delay_samples=int(digital)
    )


@pytest.mark.parametrize(
    "seed, order, digital, q",
    # (the digital ones above open-loop flutter, 151.2 psf: a lower margin, and phase margins in both loops)
    [(1, 20, False, 120.0), (7, 12, True, 160.0), (7, 12, True, 120.0), (8, 12, True, 120.0)],
)
def test_margins_of_random_mimo_controllers_are_where_the_hand_loop_goes_unstable(
    model, paper_parameters, seed, order, digital, q
):
    """Controllers of higher order than the shipped ones, two loops, feed-through, digital with delay."""
    check_against_the_hand_loop(model, paper_parameters, random_controller(seed, order, digital), q)


def check_against_the_hand_loop(model, paper_parameters, K, q):
    """Each reported margin: the hand loop scaled by it ±1 % is stable inside and unstable outside;
    each margin reported as none: the hand loop is stable over the factor's range."""
    result = margins(model, K, q, 400.0)
    assert result.stable and hand_closure.stable(paper_parameters, q, 400.0, K)
    assert [loop.loop for loop in result.loops] == list(K.outputs)

    def stable(j, value):
        return hand_closure.stable(paper_parameters, q, 400.0, K, factors(K, j, value))

    def half_stable(j, phase_deg, half):
        return half_growth(paper_parameters, q, K, j, phase_deg, half) < 0

    for j, loop in enumerate(result.loops):
        if loop.gain_margin_upper is None:
            assert all(stable(j, k) for k in np.geomspace(1.0, GAIN_LIMIT, 30))
        else:
            assert stable(j, 0.99 * loop.gain_margin_upper) and not stable(j, 1.01 * loop.gain_margin_upper)
        if loop.gain_margin_lower is None:
            assert all(stable(j, k) for k in np.linspace(0.0, 1.0, 30))
        else:
            assert stable(j, 1.01 * loop.gain_margin_lower) and not stable(j, 0.99 * loop.gain_margin_lower)
        for half, margin in ((1, loop.phase_margin_deg), (-1, loop.phase_lead_margin_deg)):
            # a lag of φ: the poles of Im s ≥ 0 of the loop with e^{-jφ}; a lead: those of Im s ≤ 0
            if margin is None:
                assert all(half_stable(j, phi, half) for phi in np.linspace(0.0, 180.0, 37))
            else:
                assert half_stable(j, 0.99 * margin, half) and not half_stable(j, 1.01 * margin, half)
        # the disk's guarantees are within the loop's real margins
        low, high = disk_gains(loop.disk_margin)
        assert loop.gain_margin_upper is None or loop.gain_margin_upper >= high * (1 - 1e-6)
        assert loop.gain_margin_lower is None or loop.gain_margin_lower <= low * (1 + 1e-6)
        for phase in (loop.phase_margin_deg, loop.phase_lead_margin_deg):
            assert phase is None or phase >= disk_phase_deg(loop.disk_margin) - 1e-6
    assert result.disk_margin <= min(loop.disk_margin for loop in result.loops) * (1 + 1e-9)


def test_open_loop_unstable_case_has_a_lower_gain_margin(model, folder):
    """Above open-loop flutter, opening the loop destabilizes it: the lower margin is in (0, 1)."""
    result = margins(model, controller(model, folder, "example"), 170.0, 400.0)
    assert 0.0 < result.loops[0].gain_margin_lower < 1.0
    assert margins(model, controller(model, folder, "example"), 100.0, 400.0).loops[0].gain_margin_lower is None


def half_growth(p, q, K, j, phase_deg, half):
    """The largest growth rate of the hand loop's poles with Im s ≥ 0 (``half`` 1) or ≤ 0 (-1)
    with e^{-jφ} on loop j (s = ln(z)/dt when digital)."""
    matrix = hand_closure.closed_loop_matrix(p, q, 400.0, K, factors(K, j, np.exp(-1j * np.radians(phase_deg))))
    poles = np.linalg.eigvals(matrix)
    if K.dt > 0:
        with np.errstate(divide="ignore"):
            poles = np.log(poles.astype(complex)) / K.dt
    return poles.real[half * poles.imag >= 0].max()


def _hand_sensitivity(p, q, K, omega):
    """SISO S = 1/(1 - K P) at the plant input, from the hand plant and controller
    responses (continuous, or at z = e^{jω dt} with the delay z^-d)."""
    A, B, C, D = hand_reference.state_space(p, q, 400.0)
    u = hand_closure.INPUTS.index(K.outputs[0])
    y = [hand_closure.OUTPUTS.index(n) for n in K.inputs]
    A, B, C, D = A, B[:, [u]], C[y], D[np.ix_(y, [u])]
    if K.dt > 0:
        A, B, C, D, _ = cont2discrete((A, B, C, D), K.dt, method="zoh")
        points = np.exp(1j * omega * K.dt)
    else:
        points = 1j * omega
    S = []
    for s in points:
        P = C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D
        Kc = K.D if K.order == 0 else K.C @ np.linalg.solve(s * np.eye(K.order) - K.A, K.B) + K.D
        if K.delay_samples:
            Kc = Kc * s ** (-K.delay_samples)
        S.append(1.0 / (1.0 - (Kc @ P)[0, 0]))
    return np.array(S)


@pytest.mark.parametrize("name, q", [("example", 170.0), ("example", 196.6), ("digital-delay", 160.0)])
def test_loop_disk_margin_against_the_hand_sensitivity(model, paper_parameters, folder, name, q):
    K = controller(model, folder, name)
    alpha = margins(model, K, q, 400.0).loops[0].disk_margin
    top = np.pi / K.dt if K.digital else 2000.0
    omega = np.concatenate([np.linspace(0.0, 60.0, 6001), np.linspace(60.0, top, 4001)])
    hand = 1.0 / np.abs(_hand_sensitivity(paper_parameters, q, K, omega) - 0.5).max()
    # our peak is refined between samples: never smaller, and the grid's is close to it
    assert alpha <= hand * (1 + 1e-9)
    assert alpha >= hand * (1 - 5e-3)


def test_multivariable_disk_margin_holds_for_perturbations_in_the_disk(model, paper_parameters, folder):
    """Every loop's factor drawn independently from the disk of the multivariable margin
    (98 % of its size): the hand loop stays stable."""
    K = controller(model, folder, "mimo")
    result = margins(model, K, 140.0, 400.0)
    alpha = 0.98 * result.disk_margin
    rng = np.random.default_rng(11)
    for _ in range(200):
        delta = rng.uniform(0, 1, 2) ** 0.5 * np.exp(2j * np.pi * rng.uniform(0, 1, 2))
        delta[rng.uniform(0, 1, 2) < 0.3] = np.exp(2j * np.pi * rng.uniform())  # on the edge, often
        f = (2 + alpha * delta) / (2 - alpha * delta)
        assert hand_closure.stable(paper_parameters, 140.0, 400.0, K, f), f


def test_mu_bound_is_exact_where_mu_is_known():
    """μ of a rank-one matrix a bᴴ for diagonal complex Δ is Σ|a_i b_i|; of a diagonal matrix its largest entry."""
    rng = np.random.default_rng(5)
    for m in (2, 3):
        a = rng.normal(size=m) + 1j * rng.normal(size=m)
        b = rng.normal(size=m) + 1j * rng.normal(size=m)
        M = np.outer(a, b.conj())
        assert abs(mu_upper_bound(M) / np.sum(np.abs(a * b)) - 1) < 1e-6
        diagonal = np.diag(rng.normal(size=m) + 1j * rng.normal(size=m))
        assert abs(mu_upper_bound(diagonal) / np.abs(np.diag(diagonal)).max() - 1) < 1e-9


def test_mu_bound_of_two_loops_is_the_best_diagonal_scaling():
    """Two loops: the bound (in closed form) against σ̄ of diag(1, d) M diag(1, 1/d) minimized over a dense grid of d."""
    rng = np.random.default_rng(8)
    M = rng.normal(size=(40, 2, 2)) + 1j * rng.normal(size=(40, 2, 2))
    M[:5, 1, 0] = 0.0  # triangular: the best scaling drives the off-diagonal entry out
    d = np.exp(np.linspace(-12.0, 12.0, 24001))
    scaled = np.empty((d.size, 2, 2), dtype=complex)
    for X, bound in zip(M, mu_upper_bound(M), strict=True):
        scaled[:, 0, 0], scaled[:, 0, 1], scaled[:, 1, 0], scaled[:, 1, 1] = X[0, 0], X[0, 1] / d, X[1, 0] * d, X[1, 1]
        best = np.linalg.svd(scaled, compute_uv=False)[:, 0].min()
        assert bound <= best * (1 + 1e-12)  # never above a scaling that exists
        assert bound >= best * (1 - 1e-5)  # and as low as the grid's best


def test_unstable_nominal_loop_has_no_margin(model, folder):
    K = controller(model, folder, "static")
    result = margins(model, K, 170.0, 400.0)  # its closed-loop flutter is 158.2 psf
    assert not result.stable
    assert result.loops[0].as_dict() == {
        "loop": "te_cmd",
        "gain_margin_upper": 1.0,
        "gain_margin_lower": 1.0,
        "phase_margin_deg": 0.0,
        "disk_margin": 0.0,
    }
    from bact_symbolic.controller.commands import margin_lines

    lines = margin_lines(result)
    assert lines[0].endswith(": the closed loop is UNSTABLE")
    assert lines[-1] == "  (unstable as it is: these factors bound no stable range)"
    assert not any("stable up to there" in line for line in lines)


@pytest.mark.parametrize("name, q", [("example", 170.0), ("mimo", 140.0), ("digital-mimo", 155.0)])
def test_predicted_crossings_put_a_hand_loop_pole_on_the_boundary(model, paper_parameters, folder, name, q):
    """Where the sensitivity predicts a crossing (a real factor, or a phase lag, on one loop), the
    hand closed loop with that factor has a pole on the stability boundary (Re s = 0, |z| = 1);
    except the factor at which a continuous loop's algebraic loop is singular (S_jj(∞) real: its
    poles pass through infinity there)."""
    from bact_symbolic.controller.flutter import LoopGrowth
    from bact_symbolic.controller.margins import _FactorGrowth, _input_sensitivity

    K = controller(model, folder, name)
    S = _input_sensitivity(model, K, q, 400.0, _FactorGrowth(LoopGrowth(model, K, 400.0), q))
    checked = 0
    for j in range(len(K.outputs)):
        gains, (lags, leads) = S.crossings(j)
        if K.dt == 0 and S.D[j, j] != 1:  # (S_jj(∞) = 1 without a feed-through: no such factor)
            gains = gains[~np.isclose(gains, (S.D[j, j] / (S.D[j, j] - 1)).real, rtol=1e-12)]
        for value in [
            *gains[(gains > 1e-3) & (gains < GAIN_LIMIT)],
            *np.exp(-1j * np.radians(lags)),
            *np.exp(1j * np.radians(leads)),
        ]:
            poles = np.linalg.eigvals(
                hand_closure.closed_loop_matrix(paper_parameters, q, 400.0, K, factors(K, j, value))
            )
            distance = np.abs(np.abs(poles) - 1) if K.dt > 0 else np.abs(poles.real) / np.maximum(np.abs(poles), 1.0)
            assert distance.min() < 1e-6, (j, value)
            checked += 1
    assert checked >= 1


@pytest.mark.parametrize("name, q", [("lead", 60.0), ("example", 170.0), ("digital-delay", 160.0)])
def test_phase_margins_are_the_lag_and_the_lead_at_the_hand_crossovers(model, paper_parameters, folder, name, q):
    """The hand loop's return ratio L = 1 - 1/S at its crossovers |L(jω)| = 1 (ω ≥ 0): a lag φ
    destabilizes where arg L = φ, a lead where arg L = -φ; the margins are the smallest of each
    up to 180 deg. The "lead" loop (a static gain on TEI) has a crossover needing only 32 deg of
    lead and none that a lag up to 180 deg reaches."""
    from scipy.optimize import brentq

    if name == "lead":
        K = make_controller(["tei"], ["te_cmd"], [], [], [], [[-0.1]])
    else:
        K = controller(model, folder, name)
    loop = margins(model, K, q, 400.0).loops[0]
    top = np.pi / K.dt if K.digital else 2000.0
    omega = np.concatenate([np.linspace(0.0, 60.0, 60001), np.linspace(60.0, top, 4001)[1:]])

    def excess(w):  # |L| - 1
        return np.abs(1.0 - 1.0 / _hand_sensitivity(paper_parameters, q, K, np.atleast_1d(w))) - 1.0

    values = excess(omega)
    lags, leads = [], []
    for k in np.nonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0]:
        w = brentq(lambda x: excess(x)[0], omega[k], omega[k + 1], xtol=1e-13)
        angle = np.degrees(np.angle(1.0 - 1.0 / _hand_sensitivity(paper_parameters, q, K, np.array([w]))[0]))
        (lags if angle >= 0 else leads).append(abs(angle))
    assert lags or leads
    for reported, hand in ((loop.phase_margin_deg, lags), (loop.phase_lead_margin_deg, leads)):
        if not hand:
            assert reported is None
        else:
            assert reported == pytest.approx(min(hand), rel=1e-5)
    if name == "lead":
        assert loop.phase_margin_deg is None and loop.phase_lead_margin_deg == pytest.approx(32.15, abs=0.01)


@pytest.mark.parametrize(
    "name, upper, lead",
    [("narrow-gain-window", (17.2, 17.5), None), ("narrow-lead-window", None, (53.0, 53.8))],
)
def test_a_narrow_instability_window_is_the_margin(model, paper_parameters, name, upper, lead):
    """A lightly damped controller mode can make the loop unstable in a window about 1 % of the
    gain wide (or half a degree of lead) below the margin it would have otherwise: the margin is
    that window's start, where a dense scan of the hand loop (every 0.1 % of gain, 0.05 deg of
    phase) first finds it unstable; the predictions missed it, with two zeros of S_jj between
    two frequency samples, and reported 87.1 and 88.3 deg."""
    from pathlib import Path

    K = load_controller(Path(__file__).parent / "data" / "controllers" / f"{name}.toml", model)
    loop = margins(model, K, 170.0, 400.0).loops[0]
    if upper is not None:
        gains = np.geomspace(1.0, 2 * upper[1], 1 + int(np.log(2 * upper[1]) / np.log(1.001)))
        first = next(g for g in gains if not hand_closure.stable(paper_parameters, 170.0, 400.0, K, factors(K, 0, g)))
        assert upper[0] < first < upper[1]
        assert loop.gain_margin_upper == pytest.approx(first, rel=2e-3)
    if lead is not None:
        phases = np.arange(0.0, 90.0, 0.05)
        first = next(phi for phi in phases if half_growth(paper_parameters, 170.0, K, 0, phi, -1) >= 0)
        assert lead[0] < first < lead[1]
        assert loop.phase_lead_margin_deg == pytest.approx(first, abs=0.06)


@pytest.mark.parametrize("q", [25.0, 70.0, 95.0, 120.0, 135.0])
def test_a_feedthrough_gain_margin_is_where_the_algebraic_loop_breaks(model, paper_parameters, q):
    """K(s) = 0.3 s/(s + 3000) + … from tei to te_cmd: D_c D_plant > 0, so the upper gain
    margin is the factor 1/(D_c D_plant) at which I − f D_c D_plant is singular and a pole
    passes through infinity (found by review: the search sampled that factor exactly and
    refused the sound loop as not well posed, at 8 of 30 q̄). Reference: the hand plant's D."""
    K = make_controller(["tei"], ["te_cmd"], [[-3000.0]], [[1.0]], [[-900.0]], [[0.3]])
    D = hand_reference.state_space(paper_parameters, q, 400.0)[3]
    d_plant = D[hand_reference.SENSORS.index("tei"), hand_reference.SURFACES.index("te")]
    result = margins(model, K, q, 400.0)
    assert result.stable
    assert abs(result.loops[0].gain_margin_upper * 0.3 * d_plant - 1) < 1e-5, (result, d_plant)
    # a disk margin guarantees its whole gain range: it cannot pass that gain margin (it did, found
    # by review: the peak of |S - 1/2| is at s → ∞, beyond every frequency the search sampled)
    for alpha in (result.loops[0].disk_margin, result.disk_margin):
        assert disk_gains(alpha)[1] <= 1 / (0.3 * d_plant) * (1 + 1e-9), (alpha, disk_gains(alpha))


@pytest.mark.parametrize(
    "gain, C, D",
    [(-0.1, [[-0.1]], [[0.0]]), (0.5, [[0.5]], [[0.0]]), (None, [[0.0]], [[-0.6]])],
    ids=["velocity feedback -0.1", "velocity feedback 0.5", "integrator feeding nothing back"],
)
def test_a_closed_loop_pole_the_loop_signal_does_not_see_leaves_the_disk_margin_alone(
    model, paper_parameters, gain, C, D
):
    """An integrator of TEI (velocity feedback: the accelerometer's double zero at s = 0 cancels
    its pole) gave a disk margin of 0.18 where the hand sensitivity's is 1.98, and one whose output
    feeds nothing back a NaN (found by review): the closed-loop pole at s = 0 has no residue in S,
    and its computed one, rounding, was divided by s − λ at ω = 0. Reference: the hand sensitivity
    on a grid from 1e-4 rad/s (at 0 the hand controller's response is singular)."""
    K = make_controller(["tei"], ["te_cmd"], [[0.0]], [[1.0]], C, D)
    q = 120.0 if gain is not None else 170.0
    result = margins(model, K, q, 400.0)
    alpha = result.loops[0].disk_margin
    omega = np.concatenate([np.geomspace(1e-4, 60.0, 6001), np.linspace(60.0, 2000.0, 4001)])
    hand = 1.0 / np.abs(_hand_sensitivity(paper_parameters, q, K, omega) - 0.5).max()
    assert np.isfinite(alpha) and hand * (1 - 5e-3) <= alpha <= hand * (1 + 1e-9), (alpha, hand)
    assert result.disk_margin == pytest.approx(alpha, rel=1e-9)  # one loop: the same


def test_a_digital_integrators_hidden_pole_at_z_1_leaves_the_disk_margin_alone(model, paper_parameters):
    """A digital integrator of TEI: its pole stays at z = 1, hidden as in continuous time, but its
    eigenvectors keep the modal sum (which leaves such modes out) from being used, and S solved at
    z = 1 came out -0.75 for 0.995: the disk margin 0.80 for 0.85 (found by review). Reference: the
    hand sensitivity from 1e-4 rad/s to the Nyquist frequency."""
    K = make_controller(["tei"], ["te_cmd"], [[1.0]], [[0.005]], [[-3.0]], [[0.0]], dt=0.005)
    alpha = margins(model, K, 170.0, 400.0).loops[0].disk_margin
    omega = np.concatenate([np.geomspace(1e-4, 60.0, 6001), np.linspace(60.0, np.pi / 0.005, 4001)])
    hand = 1.0 / np.abs(_hand_sensitivity(paper_parameters, 170.0, K, omega) - 0.5).max()
    assert hand * (1 - 5e-3) <= alpha <= hand * (1 + 1e-9), (alpha, hand)
