"""``bact eig``'s names: each eigenvalue by the block it belongs to, against
the hand-coded model (its eigenvalues, the turbulence filter's double pole
at −U/(γ_p L_t), the actuators' ω and ζ, the wind-off modes' frequencies),
and the blocks themselves against small matrices of known structure."""

import json
import subprocess
import sys

import numpy as np
import pytest

import hand_reference
from bact_symbolic.analysis.named_eigenvalues import block_eigenvalues, components, stem_label


def eig_json(*args):
    result = subprocess.run(
        [sys.executable, "-m", "bact_symbolic", "eig", *args, "--json"], capture_output=True, text=True, check=True
    )
    data = json.loads(result.stdout)
    # (a digital loop's pole at z = 0 has s = -inf: null in JSON)
    return np.array([complex(-np.inf if re is None else re, im) for re, im in data["eigenvalues"]]), data["modes"]


def test_the_named_eigenvalues_are_the_hand_models_and_each_block_is_its_own(paper_parameters):
    p = paper_parameters
    values, modes = eig_json("--q-psf", "100")
    hand = np.linalg.eigvals(hand_reference.state_space(p, 100.0, 400.0)[0])
    assert len(values) == len(modes) == hand.size == 12
    for value in hand:  # every hand eigenvalue is there (the double pole to its rounding, 2e-6j)
        assert np.min(np.abs(values - value)) < 1e-7 * abs(value)
    by_name = {name: values[[m == name for m in modes]] for name in set(modes)}
    assert set(by_name) == {"plunge", "pitch", "te actuator", "us actuator", "ls actuator", "turbulence filter"}
    # the Eq 24 filter's double pole at 2 pi / gamma = U / (gamma_p L_t): real, twice (not a pair 2e-6j apart)
    pole = -400.0 / (p["gamma_p"] * p["L_t"])
    np.testing.assert_allclose(by_name["turbulence filter"], [pole, pole], rtol=1e-12)
    assert np.all(by_name["turbulence filter"].imag == 0)
    for surface in ("te", "us", "ls"):  # Eq 23: s^2 + 2 zeta omega s + omega^2
        omega, zeta = p[f"omega_{surface}"], p[f"zeta_{surface}"]
        roots = np.roots([1.0, 2 * zeta * omega, omega**2])
        np.testing.assert_allclose(np.sort_complex(by_name[f"{surface} actuator"]), np.sort_complex(roots), rtol=1e-12)
    # listed by frequency, a pair's members side by side
    assert np.all(np.diff(np.abs(values.imag)) >= 0)


def test_the_wind_off_modes_are_named_by_the_hand_models_in_vacuo_shapes(paper_parameters):
    """At 0 psf the wing's pairs are the in-vacuo modes: the one whose shape has the larger
    plunge kinetic energy (m h^2 against I_theta theta^2, from the hand mass matrix) is "plunge"."""
    values, modes = eig_json("--q-psf", "0", "--states", "wing")
    e = hand_reference.eq18(paper_parameters, 0.0, 400.0)
    M, K = e["M_s"], e["K_s"]
    squared, shapes = np.linalg.eig(np.linalg.solve(M, K))
    for omega2, shape in zip(squared.real, shapes.T, strict=True):
        energy = np.abs(shape) ** 2 * np.diag(M)
        name = "plunge" if energy[0] > energy[1] else "pitch"
        named = values[[m == name for m in modes]]
        assert named.size == 2
        np.testing.assert_allclose(np.abs(named.imag), np.sqrt(omega2), rtol=1e-3)  # (damping: a trace)


def test_past_the_mass_singularity_the_wing_is_not_named_by_mode():
    _, modes = eig_json("--q-psf", "20", "--velocity-fps", "5")
    assert modes.count("wing") == 4 and "plunge" not in modes


def test_components_of_a_block_triangular_matrix():
    A = np.array(
        [
            [1.0, 2.0, 0.0, 5.0, 0.0],
            [3.0, 4.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 6.0, 0.0, 7.0],
            [0.0, 0.0, 0.0, 8.0, 0.0],
            [0.0, 0.0, 9.0, 0.0, 1.0],
        ]
    )
    parts = sorted(tuple(part.tolist()) for part in components(A))
    assert parts == [(0, 1), (2, 4), (3,)]


def test_a_double_root_is_one_only_within_rounding():
    a = 180.27
    companion = np.array([[0.0, 1.0], [-a * a, -2 * a]])  # (s + a)^2
    np.testing.assert_array_equal(block_eigenvalues(companion), [-a, -a])
    b = a * (1 + 1e-6)  # (s + a)(s + b): two real roots 1.8e-4 apart, far above rounding
    split = block_eigenvalues(np.array([[0.0, 1.0], [-a * b, -(a + b)]]))
    np.testing.assert_allclose(np.sort(split.real), [-b, -a], rtol=1e-9)
    pair = block_eigenvalues(np.array([[0.0, 1.0], [-(a * a + 1.0), -2 * a]]))  # roots -a +- 1j
    np.testing.assert_allclose(np.sort(pair.imag), [-1.0, 1.0], rtol=1e-9)


@pytest.mark.parametrize(
    ("states", "label"), [(("delay_te_1", "delay_te_2"), "delay_te"), (("lag_1",), "lag"), (("x", "y_2"), "x, y")]
)
def test_a_block_without_a_name_is_named_by_its_states(states, label):
    assert stem_label(states) == label


@pytest.mark.parametrize("name", ["digital-delay", "static"])
def test_closed_loop_eigenvalues_are_named_by_block_and_by_the_pole_they_continue(paper_parameters, tmp_path, name):
    """The loop part's poles by the open-loop pole each continues, the rest by block: the
    undriven spoilers' actuators and the turbulence filter, whose poles are the hand model's
    (Eq 23 and Eq 24); a digital loop's ZOH leaves rounding where the blocks' zeros are, which
    must not join them (it named every pole by the list of all the loop's states)."""
    import controllers

    path = controllers.write(tmp_path, name)
    values, modes = eig_json("--q-psf", "100", "--controller", str(path))
    by_name = {m: values[[x == m for x in modes]] for m in set(modes)}
    assert {"plunge", "pitch", "us actuator", "ls actuator", "turbulence filter"} <= set(by_name), set(by_name)
    assert ("controller" in by_name) == (name != "static") and len(by_name) <= 7
    pole = -400.0 / (paper_parameters["gamma_p"] * paper_parameters["L_t"])
    np.testing.assert_allclose(by_name["turbulence filter"], [pole, pole], rtol=1e-9)
    for surface in ("us", "ls"):
        omega, zeta = paper_parameters[f"omega_{surface}"], paper_parameters[f"zeta_{surface}"]
        roots = np.roots([1.0, 2 * zeta * omega, omega**2])
        np.testing.assert_allclose(np.sort_complex(by_name[f"{surface} actuator"]), np.sort_complex(roots), rtol=1e-9)


@pytest.mark.parametrize("dt", [0.0, 0.005])
def test_a_loop_that_does_not_reach_the_wing_leaves_its_modes_named_as_open_loop(paper_parameters, tmp_path, dt):
    """A loop from pitch to the lower spoiler, which does not move the wing (no lower-spoiler
    data in Tables 1-5): the wing's poles are the hand plant's own and are named by mode as
    the open loop names them (they were named by their states, "h_dot, theta_dot, h, theta");
    digital, with a sample of delay, the delay's pole at z = 0 is shown as such, not as the
    made-up s of its rounding (in JSON: s = -inf, null, z = 0 and 0 Hz, not ln(1e-300)/dt)."""
    path = tmp_path / "pitch-to-ls.toml"
    timing = f"dt = {dt}\ndelay_samples = 1\n" if dt else ""
    path.write_text(
        '[controller]\ninputs = ["pitch"]\noutputs = ["ls_cmd"]\nA = [[0.5]]\nB = [[1.0]]\nC = [[0.1]]\nD = [[0.0]]\n'
        + timing
    )
    values, modes = eig_json("--q-psf", "100", "--controller", str(path))
    open_values, open_modes = eig_json("--q-psf", "100")
    hand = np.linalg.eigvals(hand_reference.state_space(paper_parameters, 100.0, 400.0)[0])
    for name in ("plunge", "pitch"):
        ours = values[[m == name for m in modes]]
        expected = open_values[[m == name for m in open_modes]]
        assert ours.size == 2
        np.testing.assert_allclose(np.sort_complex(ours), np.sort_complex(expected), rtol=1e-9)
        assert all(np.min(np.abs(hand - v)) < 1e-9 * abs(v) for v in ours)
    assert not any("theta" in m for m in modes)
    text = subprocess.run(
        [sys.executable, "-m", "bact_symbolic", "eig", "--q-psf", "100", "--controller", str(path)],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    assert ("z = 0 (gone in one sample)" in text) == bool(dt)
    data = json.loads(
        subprocess.run(
            [sys.executable, "-m", "bact_symbolic", "eig", "--q-psf", "100", "--controller", str(path), "--json"],
            capture_output=True, text=True, check=True,
        ).stdout
    )  # fmt: skip
    gone = [i for i, (re, _) in enumerate(data["eigenvalues"]) if re is None]
    assert len(gone) == (1 if dt else 0)
    assert all(data["z"][i] == [0.0, 0.0] and data["frequency_hz"][i] == 0.0 for i in gone)
    assert np.isneginf(values.real).sum() == len(gone) and np.isfinite(values).sum() == values.size - len(gone)
