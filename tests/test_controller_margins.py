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
from bact_symbolic.controller.file import load_controller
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
    K = controller(model, folder, name)
    result = margins(model, K, q, 400.0)
    assert result.stable and hand_closure.stable(paper_parameters, q, 400.0, K)
    assert [loop.loop for loop in result.loops] == list(K.outputs)

    def stable(j, value):
        return hand_closure.stable(paper_parameters, q, 400.0, K, factors(K, j, value))

    for j, loop in enumerate(result.loops):
        if loop.gain_margin_upper is None:
            assert all(stable(j, k) for k in np.geomspace(1.0, GAIN_LIMIT, 30))
        else:
            assert stable(j, 0.99 * loop.gain_margin_upper) and not stable(j, 1.01 * loop.gain_margin_upper)
        if loop.gain_margin_lower is None:
            assert all(stable(j, k) for k in np.linspace(0.0, 1.0, 30))
        else:
            assert stable(j, 1.01 * loop.gain_margin_lower) and not stable(j, 0.99 * loop.gain_margin_lower)
        if loop.phase_margin_deg is None:
            assert all(stable(j, np.exp(-1j * np.radians(phi))) for phi in np.linspace(0.0, 180.0, 37))
        else:
            phi = np.radians(loop.phase_margin_deg)
            assert stable(j, np.exp(-0.99j * phi)) and not stable(j, np.exp(-1.01j * phi))
            assert not stable(j, np.exp(+1.01j * phi))  # a lead of the same size, too
        # the disk's guarantees are within the loop's real margins
        low, high = disk_gains(loop.disk_margin)
        assert loop.gain_margin_upper is None or loop.gain_margin_upper >= high * (1 - 1e-6)
        assert loop.gain_margin_lower is None or loop.gain_margin_lower <= low * (1 + 1e-6)
        assert loop.phase_margin_deg is None or loop.phase_margin_deg >= disk_phase_deg(loop.disk_margin) - 1e-6
    assert result.disk_margin <= min(loop.disk_margin for loop in result.loops) * (1 + 1e-9)


def test_open_loop_unstable_case_has_a_lower_gain_margin(model, folder):
    """Above open-loop flutter, opening the loop destabilizes it: the lower margin is in (0, 1)."""
    result = margins(model, controller(model, folder, "example"), 170.0, 400.0)
    assert 0.0 < result.loops[0].gain_margin_lower < 1.0
    assert margins(model, controller(model, folder, "example"), 100.0, 400.0).loops[0].gain_margin_lower is None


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
