"""Frequency responses: python-control on the same system, the hand-coded
model, the static equilibrium at 0 Hz, and the paper's peak near 3.5 Hz."""

import numpy as np
import pytest

import hand_closure
import hand_reference
from bact_symbolic.analysis import paper
from bact_symbolic.analysis.equilibrium import static_equilibrium
from bact_symbolic.analysis.frequency import evaluate, frequency_response, response_peaks, unwrapped_phase_deg
from bact_symbolic.errors import InputError

FREQUENCY_HZ = np.linspace(0.0, 12.0, 301)


@pytest.mark.parametrize("method", ["blocks", "schur", "solve"])
def test_evaluate_matches_python_control(model, method):
    """All 4 inputs x 6 outputs of the same system, 1000 frequencies."""
    import control

    system = model.state_space(125.0, 400.0)
    omega = np.linspace(0.1, 200.0, 1000)
    m = model.matrices(125.0, 400.0)
    ours = evaluate(m.A, m.B, m.C, m.D, omega, method)
    theirs = control.frequency_response(system, omega)
    reference = np.moveaxis(np.asarray(theirs.magnitude * np.exp(1j * theirs.phase)), -1, 0)
    np.testing.assert_allclose(ours, reference, rtol=1e-9, atol=1e-12 * np.abs(reference).max())
    for k in (0, 500, 999):
        np.testing.assert_allclose(ours[k], control.evalfr(system, 1j * omega[k]), rtol=1e-9, atol=1e-15)


def test_per_degree_response_matches_hand_model(model, paper_parameters):
    """Scaling per degree of command: accelerometers g/rad → g/deg, pitch
    rad/rad → deg/deg (unchanged), plunge ft/rad → ft/deg."""
    A, B, C, D = hand_reference.state_space(paper_parameters, 125.0, 400.0)
    response = frequency_response(model, 125.0, 400.0, FREQUENCY_HZ)
    assert response.response.shape == (FREQUENCY_HZ.size, 6, 3)
    assert response.units == {
        "lei": "g/deg",
        "leo": "g/deg",
        "tei": "g/deg",
        "teo": "g/deg",
        "pitch": "deg/deg",
        "plunge": "ft/deg",
    }
    scale = np.array([np.pi / 180] * 4 + [1.0, np.pi / 180])[:, None]
    for k in (1, 100, 300):
        s = 2j * np.pi * FREQUENCY_HZ[k]
        hand = (C @ np.linalg.inv(s * np.eye(12) - A) @ B + D)[:, :3] * scale
        np.testing.assert_allclose(response.response[k], hand, rtol=1e-9, atol=1e-14)


def test_zero_frequency_is_the_static_equilibrium(model, paper_parameters):
    """At 0 Hz the pitch and plunge per degree of command are the Eq 19
    increments per degree of surface times the actuator gain; accelerations vanish."""
    response = frequency_response(model, 120.0, 400.0, [0.0])
    base = static_equilibrium(model, 120.0, 0.0)
    for j, surface in enumerate(("te", "us", "ls")):
        moved = static_equilibrium(model, 120.0, 0.0, {surface: 1.0})
        gain = paper_parameters[f"k_{surface}"]
        np.testing.assert_allclose(
            response.response[0, 4, j].real, gain * (moved.pitch_deg - base.pitch_deg), rtol=1e-9
        )
        np.testing.assert_allclose(
            response.response[0, 5, j].real, gain * (moved.plunge_ft - base.plunge_ft), rtol=1e-9
        )
        assert np.all(np.abs(response.response[0, :4, j]) < 1e-14)


@pytest.mark.parametrize("method", ["blocks", "schur", "solve"])
def test_batched_evaluate_equals_single(model, method):
    """Batch axes (2 x 3 conditions, B shared) against one condition at a time with the other method."""
    m = model.matrices(np.array([[100.0, 125.0, 140.0], [20.0, 60.0, 150.0]]), 400.0)
    omega = 2 * np.pi * FREQUENCY_HZ
    batched = evaluate(m.A, m.B[0, 0], m.C, None, omega, method)
    assert batched.shape == (2, 3, omega.size, 6, 4)
    other = "solve" if method == "schur" else "schur"
    for i, k in np.ndindex(2, 3):
        single = evaluate(m.A[i, k], m.B[0, 0], m.C[i, k], np.zeros((6, 4)), omega, other)
        np.testing.assert_allclose(batched[i, k], single, rtol=1e-8, atol=1e-12 * np.abs(single).max())


def test_block_order_of_a_known_graph():
    """x0 depends on itself and x1, x1 on x2, x2 and x3 on each other, x4 on
    nothing: blocks {0}, {1}, {2, 3}, {4}, with {2, 3} solved before {1} before {0}."""
    from bact_symbolic.analysis.frequency import triangular_blocks

    pattern = np.zeros((5, 5), dtype=bool)
    pattern[0, 1] = pattern[1, 2] = pattern[2, 3] = pattern[3, 2] = pattern[0, 0] = True
    blocks = [b.tolist() for b in triangular_blocks(pattern)]
    assert sorted(map(tuple, blocks)) == [(0,), (1,), (2, 3), (4,)]
    assert blocks.index([2, 3]) < blocks.index([1]) < blocks.index([0])


@pytest.mark.parametrize("case", ["dense", "defective", "triangular", "sparse"])
def test_blocks_method_on_general_matrices(case):
    """One dense block (eigenvectors), a Jordan block (eigenvectors useless:
    LU), a triangular matrix (blocks of one state), and blocks that no input
    reaches or no output sees (skipped), against LU per frequency."""
    rng = np.random.default_rng(2)
    n = 5
    if case == "dense":
        A = rng.normal(size=(n, n)) - 3 * np.eye(n)
    elif case == "defective":
        A = -2.0 * np.eye(n) + np.diag(np.ones(n - 1), 1)
    else:
        A = np.triu(rng.normal(size=(n, n))) - 3 * np.eye(n)
    B, C, D = rng.normal(size=(n, 2)), rng.normal(size=(3, n)), rng.normal(size=(3, 2))
    if case == "sparse":  # x0 <- x1 <- {x2, x3}; x4 alone, unseen; input 1 reaches x3 only
        A = np.diag([-1.0, -2.0, -3.0, -4.0, -5.0])
        A[0, 1], A[1, 2], A[1, 3], A[2, 3], A[3, 2] = 1.0, 2.0, -1.0, 4.0, -4.0
        B[:3, 1] = 0.0
        C[:, 4] = 0.0
    omega = np.linspace(0.0, 20.0, 57)
    ours = evaluate(A, B, C, D, omega, "blocks")
    for k in (0, 20, 56):
        expected = C @ np.linalg.solve(1j * omega[k] * np.eye(n) - A, B) + D
        np.testing.assert_allclose(ours[k], expected, rtol=1e-10, atol=1e-13)


def test_evaluate_chunks_give_the_same_answer(model, monkeypatch):
    from bact_symbolic.analysis import frequency

    m = model.matrices(125.0, 400.0)
    omega = np.linspace(0.0, 100.0, 333)
    whole = evaluate(m.A, m.B, m.C, m.D, omega, "solve")
    monkeypatch.setattr(frequency, "_CHUNK_ELEMENTS", 1000)
    np.testing.assert_array_equal(evaluate(m.A, m.B, m.C, m.D, omega, "solve"), whole)


def test_phase_is_unwrapped_and_consistent(model):
    f = np.linspace(0.0, 12.0, 4801)
    response = frequency_response(model, 125.0, 400.0, f, ["te", "us"], "tei")
    phase = response.phase_deg
    assert np.abs(np.diff(phase, axis=0)).max() < 60.0
    unit = response.response[1:] / np.abs(response.response[1:])
    np.testing.assert_allclose(np.exp(1j * np.radians(phase[1:])), unit, atol=1e-9)
    # at 0 Hz the accelerometer response is zero: the phase takes the next value
    assert phase[0, 0, 0] == phase[1, 0, 0]


def test_zero_channel_has_zero_phase(model):
    """The lower spoiler has no aerodynamic data and no inertial coupling: no response."""
    response = frequency_response(model, 125.0, 400.0, FREQUENCY_HZ, "ls")
    assert np.all(response.magnitude == 0.0)
    assert np.all(response.phase_deg == 0.0)


def test_unwrapped_phase_bridges_zeros():
    values = np.array([0.0, np.exp(1j * 3.0), np.exp(-1j * 3.0), 0.0])
    np.testing.assert_allclose(unwrapped_phase_deg(values), np.degrees([3.0, 3.0, 2 * np.pi - 3.0, 2 * np.pi - 3.0]))


@pytest.mark.parametrize("surface", paper.FREQUENCY_RESPONSE.inputs)
def test_peak_near_3_5_hz(model, paper_parameters, surface):
    """Figs 6-7: a magnitude peak near 3.5 Hz at 125 psf. Ours sits at the
    plunge-mode frequency of the hand model, and the refined peak is not
    beaten by a fine grid."""
    t = paper.FREQUENCY_RESPONSE
    peaks = response_peaks(model, t.q_psf, t.velocity_fps, surface, t.output, 0.0, t.f_max_hz)
    near = min(peaks, key=lambda p: abs(p.frequency_hz - t.peak_frequency_hz))
    assert abs(near.frequency_hz - t.peak_frequency_hz) < 0.25
    eig = np.linalg.eigvals(hand_reference.eq22(paper_parameters, t.q_psf, t.velocity_fps)["A"])
    modes_hz = np.sort(np.abs(eig[eig.imag > 0])) / (2 * np.pi)
    assert abs(near.frequency_hz - modes_hz[0]) < 0.03
    fine = np.linspace(near.frequency_hz - 0.05, near.frequency_hz + 0.05, 2001)
    magnitude = frequency_response(model, t.q_psf, t.velocity_fps, fine, surface, t.output).magnitude[:, 0, 0]
    assert magnitude.max() <= near.magnitude * (1 + 1e-9)
    assert magnitude.max() > near.magnitude * (1 - 1e-6)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"inputs": "xx"}, "input"),
        ({"outputs": "yy"}, "output"),
        ({"frequency_hz": [-1.0, 2.0]}, "frequency_hz"),
        ({"frequency_hz": [np.nan]}, "frequency_hz"),
        ({"q_psf": -3.0}, "q_psf"),
    ],
)
def test_bad_input(model, kwargs, match):
    arguments = {"q_psf": 125.0, "velocity_fps": 400.0, "frequency_hz": FREQUENCY_HZ} | kwargs
    with pytest.raises(InputError, match=match):
        frequency_response(model, **arguments)


@pytest.mark.parametrize("f_max", [60.0, 100.0, 400.0])
def test_the_followed_phase_does_not_depend_on_the_grid(model, paper_parameters, f_max):
    """TEI due to TE on 3 frequencies up to 60 Hz gave a phase a turn from its value on 4001
    (found by review: unwrapped on the asked grid, a turn between two samples is no turn).
    Reference: the hand model's response unwrapped on 400,001 frequencies."""
    A, B, C, D = hand_reference.state_space(paper_parameters, 125.0, 400.0)
    u, y = hand_closure.INPUTS.index("te_cmd"), hand_closure.OUTPUTS.index("tei")
    fine = np.linspace(0.0, f_max, 400_001)
    s = 2j * np.pi * fine[1:]
    poles, V = np.linalg.eig(A)  # (the hand response in modal form: 400,001 solves otherwise)
    left, right = C[y] @ V, np.linalg.solve(V, B[:, u])
    H = (left * right / (s[:, None] - poles)).sum(axis=1) + D[y, u]
    hand = np.degrees(np.unwrap(np.angle(H)))  # (0 Hz left out: an accelerometer's zero there)
    coarse = frequency_response(model, 125.0, 400.0, [0.0, f_max / 2, f_max], "te", "tei", True, True)
    np.testing.assert_allclose(coarse.phase_deg[1:, 0, 0], hand[[199_999, 399_999]], atol=1e-6)


def test_following_the_phase_of_rounding_alone_ends():
    """Found by review: on a response of rounding alone (1e-20, random phase), the added points
    counted as defined and turned at every halving: 1.5 M evaluations, then a MemoryError."""
    from bact_symbolic.analysis.frequency import PHASE_MOST_POINTS, followed_phase_deg

    rng = np.random.default_rng(0)
    calls = []

    def respond(f):
        calls.append(f.size)
        return 1e-20 * np.exp(2j * np.pi * rng.uniform(size=(f.size, 1, 1)))

    f = np.linspace(0.0, 10.0, 11)
    phase = followed_phase_deg(f, respond(f), np.ones((11, 1, 1), dtype=bool), respond)
    assert phase.shape == (11, 1, 1) and np.all(np.isfinite(phase)) and sum(calls) < 2 * PHASE_MOST_POINTS
