"""``bact sensitivity``: JSON and text through ``python -m bact_symbolic``,
the same numbers as the analysis, and every error case."""

import json
import subprocess
import sys
import textwrap

import pytest

from bact_symbolic.analysis.sensitivity import equilibrium_sensitivity, flutter_sensitivity


def bact(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    result = subprocess.run([sys.executable, "-m", "bact_symbolic", *args], capture_output=True, text=True, timeout=120)
    if check:
        assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    return result


def test_help_lists_model_surfaces(model):
    out = bact("sensitivity", "--help").stdout
    assert out.startswith("usage: bact sensitivity") and "--json" in out and "--equilibrium" in out
    assert all(f"--delta-{name}-deg" in out for name in model.surface_names)
    assert "sensitivity" in bact("--help").stdout


def test_flutter_json_is_the_analysis(model):
    data = json.loads(bact("sensitivity", "--velocity-fps", "400", "--json").stdout)
    exact = flutter_sensitivity(model, 400.0)
    assert data["q_psf"] == exact.q_psf and data["frequency_hz"] == exact.frequency_hz
    assert list(data["parameters"]) == list(model.parameter_names)
    for k, name in enumerate(model.parameter_names):
        entry = data["parameters"][name]
        assert set(entry) == {"dq_psf", "dfrequency_hz", "normalized"}
        assert entry["dq_psf"] == exact.dq_psf[k] and entry["dfrequency_hz"] == exact.dfrequency_hz[k]
        assert entry["normalized"] == pytest.approx(exact.normalized[k], rel=1e-15, abs=0)
    assert data["parameters"]["S"]["normalized"] == pytest.approx(-1.0, abs=1e-9)


def test_flutter_text_is_ranked(model):
    lines = bact("sensitivity").stdout.splitlines()
    assert lines[0].startswith("flutter at 400 fps: q_f = 151.2")
    exact = flutter_sensitivity(model, 400.0)
    table = [line.split()[0] for line in lines[4:] if line.startswith("  ")]
    moving = [exact.parameter_names[k] for k in exact.ranked() if exact.dq_psf[k] or exact.dfrequency_hz[k]]
    assert table == moving and table[0] == "K_theta"
    assert any(line.startswith("no effect on the flutter point") and "k_te" in line for line in lines)


def test_equilibrium_json_and_text(model):
    args = ("sensitivity", "--equilibrium", "--q-psf", "126", "--theta-t-deg", "0", "--delta-te-deg", "10")
    data = json.loads(bact(*args, "--json").stdout)
    exact = equilibrium_sensitivity(model, 126.0, 0.0, {"te": 10.0})
    assert data["pitch_deg"] == exact.pitch_deg and data["delta_te_deg"] == 10.0
    for k, name in enumerate(model.parameter_names):
        assert data["parameters"][name]["dpitch_deg"] == exact.dpitch_deg[k]
    text = bact(*args).stdout
    assert "static pitch (theta_T + theta_0)" in text and "C_Mdelta_te" in text


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--velocity-fps", "-3"), "--velocity-fps: -3 is outside the speed range 1 to 3000 fps"),
        (("--q-max-psf", "100"), "no flutter point at 400 fps up to 100 psf (none); try another --velocity-fps"),
        # hints by what the search found: a larger --q-max-psf helps neither; --set named where it is the cause
        (("--velocity-fps", "20"), "(mass-singularity); the mass matrix is singular there: try another --velocity-fps"),
        (("--set", "zeta_theta=-0.01"), "--set zeta_theta=-0.01: already unstable at the start of the range"),
        (("--q-psf", "3"), "--q-psf applies only with --equilibrium"),
        (("--delta-te-deg", "3"), "--delta-te-deg applies only with --equilibrium"),
        (("--equilibrium", "--theta-t-deg", "3"), "--q-psf is required with --equilibrium"),
        (("--equilibrium", "--q-psf", "120"), "--theta-t-deg is required with --equilibrium"),
        (("--equilibrium", "--q-psf", "120", "--theta-t-deg", "4", "--velocity-fps", "300"), "does not apply"),
        (("--equilibrium", "--q-psf", "-1", "--theta-t-deg", "4"), "--q-psf: -1 is outside the dynamic pressure range"),
        (("--equilibrium", "--q-psf", "120", "--theta-t-deg", "inf"), "--theta-t-deg: 'inf' is not a number"),
    ],
)
def test_errors_are_one_line(args, message):
    result = bact("sensitivity", *args, check=False)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.startswith("bact: error: ") and message in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_loads_no_heavy_modules():
    """Like the other numeric subcommands: numpy and scipy only."""
    code = textwrap.dedent(
        """
        import contextlib, io, sys
        from bact_symbolic.cli import build_parser, main
        build_parser()
        assert "bact_symbolic.analysis.sensitivity" not in sys.modules
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["sensitivity", "--json"]) == 0
        heavy = [name for name in ("sympy", "matplotlib", "control", "jinja2") if name in sys.modules]
        assert not heavy, heavy
        """
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_equilibrium_sensitivities_at_a_pitch_of_zero(capsys):
    """θ_T = 0 without coupling or C_M0: the pitch is 0, the normalized column 0/0. It is null in
    the JSON, as its convention says, and the derivatives are given (found by review: the NaN
    refused the whole result, blaming --set). Reference: a central difference of the pitch."""
    import math

    from bact_symbolic import cli, load_model

    argv = ["sensitivity", "--equilibrium", "--q-psf", "100", "--theta-t-deg", "0", "--set", "s_htheta=0", "--json"]
    assert cli.main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["pitch_deg"] == 0.0 and result["parameters"]["C_M0"]["normalized"] is None

    def pitch(c_m0: float) -> float:
        model = load_model(overrides={"s_htheta": 0.0, "C_M0": c_m0})  # pitch = θ_T + θ_0, θ_T = 0
        return math.degrees(float(model.equilibrium(100.0, 0.0)[model.coordinate_names.index("theta")]))

    step = 1e-4
    central = (pitch(step) - pitch(-step)) / (2 * step)
    assert abs(result["parameters"]["C_M0"]["dpitch_deg"] / central - 1) < 1e-6, (result["parameters"]["C_M0"], central)


def test_a_divergence_depends_on_the_four_parameters_of_its_formula_only(capsys):
    """With K_h = 10000 the first instability is the static divergence q_D = K_θ/(S c C_Mα)
    (hand derivation, Eq 19): the table ranks exactly those four, normalized ±1; the others
    are listed as without effect (found by review: their rounding, 1e-14 to 1e-31, was ranked)."""
    from bact_symbolic import cli

    assert cli.main(["sensitivity", "--set", "K_h=10000"]) == 0
    lines = capsys.readouterr().out.splitlines()
    ranked = [line.split()[0] for line in lines[4:] if line.startswith("  ")]
    assert sorted(ranked) == ["C_Malpha", "K_theta", "S", "c"], lines
    assert all(abs(abs(float(line.split()[-1])) - 1) < 1e-4 for line in lines[4:8]), lines
