"""The LQG design: the README's design (170 psf, 400 fps, TEI and TEO, TE)
keeps the hand closure (``hand_closure``) stable from 0.5 to 1.3 of the
open-loop flutter q̄ on a fine grid; the shipped example is that design;
weights are parsed strictly and matter."""

import numpy as np
import pytest

import hand_closure
from bact_symbolic.analysis.flutter import flutter_point
from bact_symbolic.controller.design import LqgWeights, design_lqg, parse_weights
from bact_symbolic.controller.file import load_controller
from bact_symbolic.controller.report_section import EXAMPLE
from bact_symbolic.errors import InputError


@pytest.fixture(scope="module")
def design(model):
    return design_lqg(model, 170.0, 400.0, ["tei", "teo"], ["te"])


def test_design_is_stable_from_half_to_1_3_of_open_loop_flutter(model, paper_parameters, design):
    q_f = flutter_point(model, 400.0).q_psf
    assert abs(q_f - 151.2) < 0.1
    q = np.arange(0.5 * q_f, 1.3 * q_f + 0.1, 0.1)  # 75.6 to 196.6 psf, every 0.1 psf
    growth = np.array([hand_closure.growth(paper_parameters, x, 400.0, design.controller) for x in q])
    assert growth.max() < -0.1, (q[growth.argmax()], growth.max())
    # and the plant alone is unstable over the upper part: the controller does the work
    from bact_symbolic.controller.file import make_controller

    nothing = make_controller(["tei"], ["te_cmd"], [], [], [], [[0.0]])
    assert hand_closure.growth(paper_parameters, 1.3 * q_f, 400.0, nothing) > 0.5


def test_design_is_stable_from_wind_off_to_420_psf(paper_parameters, design):
    """The README says: in fact from 0 to the closed-loop divergence at 426 psf."""
    for x in np.arange(0.0, 420.5, 0.5):
        assert hand_closure.stable(paper_parameters, x, 400.0, design.controller), x


def test_other_weights_can_fail_the_requirement(paper_parameters, model):
    """Not every LQG meets it: a fast Kalman filter without the input noise (no loop
    recovery) destabilizes the model at 0.5 q_f, far from its design point, and a
    weak regulator loses 1.3 q_f."""
    fast = LqgWeights(input_noise=1e-9, sensor_noise=1e-8)
    fragile = design_lqg(model, 170.0, 400.0, ["tei", "teo"], ["te"], fast)
    assert hand_closure.stable(paper_parameters, 170.0, 400.0, fragile.controller)
    assert not hand_closure.stable(paper_parameters, 0.5 * 151.2357, 400.0, fragile.controller)
    weak = design_lqg(model, 170.0, 400.0, ["tei", "teo"], ["te"], LqgWeights(control=1e4))
    assert not hand_closure.stable(paper_parameters, 1.3 * 151.2357, 400.0, weak.controller)


def test_design_controller_fields(design):
    K = design.controller
    assert K.inputs == ("tei", "teo") and K.outputs == ("te_cmd",)
    assert not K.digital and K.order == len(design.states) == 8
    assert set(design.states) == {"h_dot", "theta_dot", "h", "theta", "delta_te", "delta_te_dot"} | {
        "turbulence_1",
        "turbulence_2",
    }
    assert np.all(K.D == 0)
    assert np.all(design.regulator_poles.real < 0) and np.all(design.estimator_poles.real < 0)
    assert K.design["weights"] == LqgWeights().as_dict() and K.design["q_psf"] == 170.0


def test_shipped_example_is_the_readme_design(model, design):
    """src/bact_symbolic/data/examples/controllers/lqg-te-170psf.toml is what
    `bact design lqg --q-psf 170 --velocity-fps 400 --sensors tei,teo --surfaces te` writes now."""
    shipped = load_controller(EXAMPLE, model)
    for key in "ABCD":
        fresh = getattr(design.controller, key)
        np.testing.assert_allclose(getattr(shipped, key), fresh, rtol=1e-8, atol=1e-10 * np.abs(fresh).max())
    assert shipped.design["weights"] == LqgWeights().as_dict()


def test_weights_are_parsed_strictly():
    assert parse_weights("control=10, sensor_noise=1e-5") == LqgWeights(control=10.0, sensor_noise=1e-5)
    assert parse_weights(None) == LqgWeights()
    for text, message in [
        ("control", "expected NAME=VALUE"),
        ("gain=2", "expected NAME=VALUE with NAME one of energy, control, input_noise, sensor_noise"),
        ("control=abc", "--weights control: 'abc' is not a number"),
        ("control=-1", "--weights control: -1 is outside the LQG weight range 1e-12 to 1e"),
        ("energy=nan", "--weights energy: 'nan' is not a number"),
        ("energy=1_0", "--weights energy: '1_0' is not a number"),
        ("sensor_noise=1e308", "--weights sensor_noise: 1e308 is outside the LQG weight range"),
        ("control=10, control=20", "--weights: control is given twice"),
        ("", "--weights: give NAME=VALUE pairs"),  # (it ran with the defaults: found by review)
    ]:
        with pytest.raises(InputError, match=message):
            parse_weights(text)


def test_design_refuses_unknown_signals(model):
    with pytest.raises(InputError, match="unknown sensor 'tex': choose from lei, leo, tei, teo, pitch, plunge"):
        design_lqg(model, 170.0, 400.0, ["tex"], ["te"])
    with pytest.raises(InputError, match="unknown surface 'flap': choose from te, us, ls"):
        design_lqg(model, 170.0, 400.0, ["tei"], ["flap"])
    with pytest.raises(InputError, match="given twice"):
        design_lqg(model, 170.0, 400.0, ["tei", "tei"], ["te"])


def test_a_design_wind_off_is_made_as_any_other(model):
    """q̄ = 0 is in the dynamic-pressure range: the wind-off design is made
    (it used to be refused with a message naming no option); it is a
    stabilizing controller there, as the closed loop's eigenvalues show."""
    from bact_symbolic.controller.flutter import closed_loop_eigenvalues

    result = design_lqg(model, 0.0, 400.0, ["tei", "teo"], ["te"])
    assert result.q_psf == 0.0 and result.controller.A.shape == (8, 8)
    assert closed_loop_eigenvalues(model, result.controller, 0.0, 400.0).stable


def test_a_surface_that_cannot_reach_the_unstable_mode_is_refused(model):
    """Above open-loop flutter (170 psf) the flutter mode is unstable and the
    lower spoiler does not move the wing (zero effectiveness): the Riccati
    equation keeps the unstable pole, and the design is refused rather than
    written as a controller that does not stabilize. Names may be given as
    one comma-separated string, as on the command line."""
    with pytest.raises(InputError, match=r"not stabilizable from the surfaces ls: the LQG design keeps a pole at 0\.3"):
        design_lqg(model, 170.0, 400.0, ["tei"], ["ls"])
    # (found by review: with any weight not the default, the surface's fault was laid on --weights)
    with pytest.raises(InputError, match=r"^--surfaces: the plant at 170 psf, 400 fps is not stabilizable"):
        design_lqg(model, 170.0, 400.0, ["tei"], ["ls"], {"energy": 2.0})
    with pytest.raises(InputError, match=r"^--weights: with the weights .* which the default weights remove"):
        design_lqg(model, 170.0, 400.0, ["tei", "teo"], ["te"], {"sensor_noise": 1e-12, "input_noise": 1e12})
    as_text = design_lqg(model, 170.0, 400.0, "tei, teo", "te")
    as_lists = design_lqg(model, 170.0, 400.0, ["tei", "teo"], ["te"])
    assert as_text.sensors == ("tei", "teo") and as_text.surfaces == ("te",)
    np.testing.assert_array_equal(as_text.controller.A, as_lists.controller.A)


@pytest.mark.slow
def test_design_on_a_model_with_an_uncoupled_mode_is_the_paper_models(model, design):
    """A structural mode at its neutral values (no shape: it does not couple)
    leaves the design model and the weights as the paper model's (its
    coordinate is not reached; the energy weight used to look it up)."""
    from bact_symbolic.derivation import bact, generate
    from bact_symbolic.derivation.augmentations import spec
    from bact_symbolic.model import Model

    derivation = bact.derive(augmentations=(spec("structural_mode"),), nonlinear=False)
    module = generate.module_from_source(generate.render_linear(derivation), "with_mode")
    augmented = Model(generate.known_values(derivation), module)
    other = design_lqg(augmented, 170.0, 400.0, ["tei", "teo"], ["te"])
    assert other.states == design.states
    for key in "ABCD":
        ours = getattr(design.controller, key)
        np.testing.assert_allclose(getattr(other.controller, key), ours, rtol=1e-8, atol=1e-10 * np.abs(ours).max())


def test_a_stiff_estimator_is_written_in_balanced_coordinates():
    """Entries beyond the controller file's ±1e8 (stiff plant states: a Padé delay
    realized in s reached 1e9) are brought within it by a diagonal
    similarity: the same transfer function C (sI − A)⁻¹ B at every s."""
    from bact_symbolic.controller.design import _within_file_range

    rng = np.random.default_rng(3)
    n = 6
    A = rng.normal(size=(n, n))
    A[4:, 4:] = [[0.0, 1.0], [-1.2e9, -6e4]]  # a second-order Padé block at tau = 1e-4 s
    L, K = rng.normal(size=(n, 2)), rng.normal(size=(1, n))
    Ab, Lb, Kb, scale = _within_file_range(A, L, K)
    assert max(np.abs(m).max() for m in (Ab, Lb, Kb)) <= 1e8
    assert np.all(np.log2(scale) == np.round(np.log2(scale)))  # powers of two: exact
    for s in (0.3j, 2.0 + 30j, 1e4j):
        expected = K @ np.linalg.solve(s * np.eye(n) - A, L)
        np.testing.assert_allclose(Kb @ np.linalg.solve(s * np.eye(n) - Ab, Lb), expected, rtol=1e-9)
    same = _within_file_range(A[:4, :4], L[:4], K[:, :4])  # in range: as it is
    assert np.all(same[0] == A[:4, :4]) and np.all(same[3] == 1)


@pytest.mark.slow
def test_design_on_a_model_with_a_command_delay(model):
    """The time_delay augmentation (at its neutral 0.1 ms, Padé poles near 3e4 1/s) designs
    a controller the file format holds, which stabilizes the loop at its design point. (With
    the Padé realized in s its states had entries of 1e9, and the design balanced them; in
    t/T they need no balancing.)"""
    from bact_symbolic.controller.flutter import closed_loop_eigenvalues
    from bact_symbolic.derivation import bact, generate
    from bact_symbolic.derivation.augmentations import spec
    from bact_symbolic.model import Model

    derivation = bact.derive(augmentations=(spec("time_delay", order=2),), nonlinear=False)
    module = generate.module_from_source(generate.render_linear(derivation), "with_delay")
    delayed = Model(generate.known_values(derivation), module)
    result = design_lqg(delayed, 170.0, 400.0, ["tei", "teo"], ["te"])
    assert closed_loop_eigenvalues(delayed, result.controller, 170.0, 400.0).stable
    assert result.controller.A.shape[0] > 8  # the delay's states are in the design model


def test_a_design_beyond_the_file_range_is_named_by_its_weights(tmp_path, capsys):
    """A control weight of 1e-12 (in the --weights range) gives gains beyond the controller file's
    range: the refusal names the design and its weights (it named the output file, not yet written)."""
    from bact_symbolic import cli

    out = tmp_path / "lqg.toml"
    arguments = ["design", "lqg", "--q-psf", "170", "--velocity-fps", "400", "--sensors", "tei,teo"]
    assert cli.main([*arguments, "--surfaces", "te", "--out", str(out), "--weights", "control=1e-12"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(
        "bact: error: --weights: the LQG design at 170 psf, 400 fps with the weights energy=1, control=1e-12"
    )
    assert "choose other --weights" in err and str(out) not in err and not out.exists()
