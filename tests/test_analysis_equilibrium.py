"""Static equilibrium (Eq 19): Table 6 of the paper, the hand-coded model, gravity, Mach."""

import numpy as np
import pytest

import hand_reference
from bact_symbolic.analysis import paper
from bact_symbolic.analysis.equilibrium import static_equilibrium
from bact_symbolic.errors import InputError


def test_paper_values_as_printed():
    """The transcription of Table 6 (model and experiment columns)."""
    assert [r.pitch_model_deg for r in paper.TABLE6] == [2.17, 2.05, 2.28, 2.20, 1.95, 6.27]
    assert [r.pitch_experiment_deg for r in paper.TABLE6] == [2.1, 2.0, 2.4, 2.0, 2.0, 6.0]
    assert [(i.model_deg, i.experiment_deg) for i in paper.TABLE6_INCREMENTS] == [
        (0.12, 0.1),
        (0.08, 0.4),
        (-4.32, -4.0),
    ]
    for inc in paper.TABLE6_INCREMENTS:  # the printed increments are these row differences
        rows = paper.TABLE6
        assert rows[inc.baseline].pitch_model_deg - rows[inc.changed].pitch_model_deg == pytest.approx(inc.model_deg)


@pytest.mark.parametrize(
    "row", paper.TABLE6, ids=lambda r: f"q{r.q_psf:g}-tt{r.theta_t_deg:g}-te{r.delta_te_deg:g}-us{r.delta_us_deg:g}"
)
def test_table6_within_tolerance_of_paper_model(model, row):
    result = static_equilibrium(model, row.q_psf, row.theta_t_deg, row.deflections_deg, mach=row.mach)
    assert abs(result.pitch_deg - row.pitch_model_deg) <= paper.TABLE6_TOLERANCE_DEG


def test_table6_increments(model):
    rows = paper.TABLE6
    pitch = [static_equilibrium(model, r.q_psf, r.theta_t_deg, r.deflections_deg).pitch_deg for r in rows]
    for inc in paper.TABLE6_INCREMENTS:
        assert abs(pitch[inc.baseline] - pitch[inc.changed] - inc.model_deg) <= paper.TABLE6_TOLERANCE_DEG


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_against_hand_model(model, seed):
    rng = np.random.default_rng(seed)
    q, theta_t = rng.uniform(20, 180), rng.uniform(-3, 5)
    delta = rng.uniform(-10, 10, 3)
    result = static_equilibrium(model, q, theta_t, dict(zip(("te", "us", "ls"), delta, strict=True)), mach=0.7)
    h0, theta0 = hand_reference.equilibrium(model.parameters.scalars(), q, np.radians(theta_t), np.radians(delta))
    np.testing.assert_allclose(result.pitch_deg, theta_t + np.degrees(theta0), rtol=1e-12)
    np.testing.assert_allclose(result.theta_elastic_deg, np.degrees(theta0), rtol=1e-10)
    np.testing.assert_allclose(result.plunge_ft, h0, rtol=1e-10)


def test_gravity_is_included(model):
    """The gravity term raises the pitch by about 0.012 deg (Table 6 rows): the
    hand model with g = 0 is lower by that much."""
    p = model.parameters.scalars()
    result = static_equilibrium(model, 120.0, 4.5)
    without = hand_reference.equilibrium(p | {"g": 0.0}, 120.0, np.radians(4.5), np.zeros(3))[1]
    assert 0.010 < result.pitch_deg - (4.5 + np.degrees(without)) < 0.014


def test_mach_is_reported_not_used(model):
    low = static_equilibrium(model, 120.0, 1.4, mach=0.65)
    high = static_equilibrium(model, 120.0, 1.4, mach=0.77)
    assert low.mach == 0.65 and high.mach == 0.77
    assert low.pitch_deg == high.pitch_deg
    assert "0.77" in low.note


def test_batched_equals_scalar(model):
    rows = paper.TABLE6
    batch = static_equilibrium(
        model,
        [r.q_psf for r in rows],
        [r.theta_t_deg for r in rows],
        {"te": [r.delta_te_deg for r in rows], "us": [r.delta_us_deg for r in rows]},
    )
    for k, r in enumerate(rows):
        single = static_equilibrium(model, r.q_psf, r.theta_t_deg, r.deflections_deg)
        assert batch.pitch_deg[k] == pytest.approx(single.pitch_deg, rel=1e-14)
        assert batch.plunge_ft[k] == pytest.approx(single.plunge_ft, rel=1e-14)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"q_psf": -1.0}, "q_psf"),
        ({"q_psf": float("nan")}, "q_psf"),
        ({"theta_t_deg": float("inf")}, "theta_t_deg"),
        ({"deflections_deg": {"us": float("nan")}}, "delta_us_deg"),
        ({"deflections_deg": {"xx": 1.0}}, "unknown surface 'xx': choose from te, us, ls"),
        ({"mach": 0.0}, "mach"),
    ],
)
def test_bad_input(model, kwargs, match):
    arguments = {"q_psf": 120.0, "theta_t_deg": 1.0} | kwargs
    with pytest.raises(InputError, match=match):
        static_equilibrium(model, **arguments)


def test_no_equilibrium_at_or_past_static_divergence(model, paper_parameters, capsys):
    """Eq 19 inverts K_s − K_a, singular at the static divergence q_D =
    K_θ/(S c C_Mα) (by hand from Tables 1-2): past it there is no stable
    equilibrium, and just below it the small-angle answer runs away (51,809
    deg at 426.4 psf was printed); both are refused, naming the option on
    the command line, and the --set values where they moved q_D."""
    from bact_symbolic import cli
    from bact_symbolic.analysis.equilibrium import NoStaticEquilibrium
    from bact_symbolic.analysis.sensitivity import equilibrium_sensitivity

    p = paper_parameters
    q_d = p["K_theta"] / (p["S"] * p["c"] * p["C_Malpha"])
    assert abs(static_equilibrium(model, 0.9 * q_d, 4.5).pitch_deg) < 90  # well below: an answer
    for q in (q_d * (1 + 1e-6), 1.2 * q_d, q_d * (1 - 1e-6)):
        with pytest.raises(NoStaticEquilibrium):
            static_equilibrium(model, q, 4.5)
        with pytest.raises(NoStaticEquilibrium):
            equilibrium_sensitivity(model, q, 4.5)
    with pytest.raises(NoStaticEquilibrium):  # batched: any condition past it
        static_equilibrium(model, [100.0, 1.2 * q_d], 4.5)
    assert cli.main(["equilibrium", "--q-psf", "500", "--theta-t-deg", "4.5"]) == 2
    assert capsys.readouterr().err.startswith("bact: error: --q-psf: 500 psf is at or past the static divergence")
    stiffness = f"K_theta={0.9 * 120.0 * p['S'] * p['c'] * p['C_Malpha']:.6g}"  # q_D = 108 psf
    assert cli.main(["equilibrium", "--q-psf", "120", "--theta-t-deg", "4.5", "--set", stiffness]) == 2
    assert capsys.readouterr().err.startswith(f"bact: error: --q-psf with --set {stiffness}: 120 psf is at or past")


def test_a_pitch_beyond_the_small_angle_range_names_its_cause(model, paper_parameters, capsys):
    """At 200 psf the airloads amplify the elastic pitch only 1/(1 - q/q_D) = 1.9 times (q_D by hand
    from Tables 1-2): a 60 deg turntable angle is what puts the pitch past 90 deg, and the refusal
    names the angles, not static divergence and --q-psf (it did); close below q_D it names --q-psf."""
    from bact_symbolic import cli

    p = paper_parameters
    q_d = p["K_theta"] / (p["S"] * p["c"] * p["C_Malpha"])
    assert 1 - 200.0 / q_d > 0.5
    assert cli.main(["equilibrium", "--q-psf", "200", "--theta-t-deg", "60"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bact: error: --theta-t-deg and --delta-*-deg: the pitch at 200 psf comes out 11")
    assert "from the turntable angle and deflections" in err and "close below" not in err
    assert cli.main(["equilibrium", "--q-psf", f"{q_d * (1 - 1e-6):.10g}", "--theta-t-deg", "4.5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bact: error: --q-psf: the pitch at") and "close below static divergence" in err
