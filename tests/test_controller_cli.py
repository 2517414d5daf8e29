"""``bact`` with controllers: ``--controller`` on flutter, eig, frf, rms and
plot, ``bact margins`` and ``bact design lqg``, checked against the library
and the hand closure; every error in one line, exit 2."""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import controllers
import hand_closure
import hand_reference
from bact_symbolic.controller.file import load_controller
from bact_symbolic.controller.report_section import EXAMPLE
from conftest import shipped_model_copy

EXAMPLE_FILE = str(EXAMPLE)


def bact(*args: str, check: bool = True, cwd=None) -> subprocess.CompletedProcess:
    result = subprocess.run(
        [sys.executable, "-m", "bact_symbolic", *args], capture_output=True, text=True, timeout=300, cwd=cwd
    )
    if check:
        assert result.returncode == 0, result.stderr
        assert "Traceback" not in result.stderr
    return result


def bact_json(*args: str, cwd=None) -> dict:
    return json.loads(bact(*args, "--json", cwd=cwd).stdout)


@pytest.mark.parametrize("command", ["margins", "design"])
def test_help(command):
    out = bact(command, "--help").stdout
    assert out.startswith("usage: bact " + command)
    assert ("--controller FILE" if command == "margins" else "--weights NAME=VALUE") in out
    assert "--controller FILE" in bact("flutter", "--help").stdout


def test_flutter_with_controller_matches_hand_closure(tmp_path, paper_parameters, model):
    path = controllers.write(tmp_path, "digital-delay")
    data = bact_json("flutter", "--controller", str(path))
    q_hand, f_hand = hand_closure.flutter(paper_parameters, 400.0, load_controller(path, model))
    assert data["closed_loop"] is True and data["controller"] == str(path) and data["sample_period_s"] == 0.005
    assert abs(data["q_psf"] / q_hand - 1) < 2e-6 and abs(data["frequency_hz"] / f_hand - 1) < 1e-5
    assert data["kind"] == "flutter" and data["mode"] == "pitch"
    text = bact("flutter", "--controller", str(path)).stdout
    assert f"flutter at {data['q_psf']:.6g} psf" in text and "digital, dt 0.005 s, delay 1 sample)" in text


def test_flutter_boundary_with_controller(tmp_path):
    path = controllers.write(tmp_path, "mimo")
    data = bact_json("flutter", "--controller", str(path), "--velocity-fps", "300", "400")
    assert data["velocity_fps"] == [300.0, 400.0] and len(data["points"]) == 2
    assert all(kind == "flutter" for kind in data["kind"]) and data["q_psf"][0] < data["q_psf"][1]


def test_margins_json(paper_parameters, model):
    data = bact_json("margins", "--controller", EXAMPLE_FILE, "--q-psf", "196.6")
    assert data["stable"] is True and data["q_psf"] == 196.6 and data["velocity_fps"] == 400.0
    (loop,) = data["loops"]
    assert set(loop) == {"loop", "gain_margin_upper", "gain_margin_lower", "phase_margin_deg", "disk_margin"}
    assert loop["loop"] == "te_cmd"
    K = load_controller(EXAMPLE, model)
    upper, lower = loop["gain_margin_upper"], loop["gain_margin_lower"]
    assert hand_closure.stable(paper_parameters, 196.6, 400.0, K, [0.99 * upper])
    assert not hand_closure.stable(paper_parameters, 196.6, 400.0, K, [1.01 * upper])
    assert hand_closure.stable(paper_parameters, 196.6, 400.0, K, [1.01 * lower])
    assert not hand_closure.stable(paper_parameters, 196.6, 400.0, K, [0.99 * lower])
    assert 0 < data["disk_margin"] <= loop["disk_margin"] * (1 + 1e-9)
    text = bact("margins", "--controller", EXAMPLE_FILE, "--q-psf", "196.6").stdout
    assert "te_cmd: gain" in text and "all loops at once: disk margin" in text


def test_design_writes_the_readme_controller(tmp_path, paper_parameters, model):
    out = tmp_path / "lqg.toml"
    args = ["design", "lqg", "--q-psf", "170", "--velocity-fps", "400", "--sensors", "tei,teo", "--surfaces", "te"]
    result = bact(*args, "--out", str(out))
    assert out.read_text().startswith("# LQG flutter-suppression controller written by `bact design lqg")
    K = load_controller(out, model)
    shipped = load_controller(EXAMPLE, model)
    np.testing.assert_allclose(K.A, shipped.A, rtol=1e-8, atol=1e-10 * np.abs(K.A).max())
    for line in ("wrote", "weights: energy=1, control=100", "te_cmd: gain", "closed-loop divergence at 426.4"):
        assert line in result.stdout, result.stdout
    assert "RMS in turbulence at 0.9 q_f" in result.stdout and "delta_te_dot" in result.stdout
    # the JSON form: margins, flutter point and RMS at 0.9 and 1.2 q_f
    data = bact_json(*args, "--out", str(tmp_path / "again.toml"), "--weights", "control=10")
    assert data["weights"]["control"] == 10.0 and data["order"] == 8
    assert [r["q_over_qf"] for r in data["rms"]] == [0.9, 1.2]
    assert all("delta_te" in r["rms"] and "delta_te_dot" in r["rms"] for r in data["rms"])
    assert data["margins"]["loops"][0]["loop"] == "te_cmd" and data["closed_loop_flutter"]["closed_loop"]
    assert (tmp_path / "again.toml").exists()


def test_design_out_replaces_only_its_own_earlier_file(tmp_path, capsys):
    """A file that is not an earlier design is kept unless --force; a file of
    the command's inputs (here the model folder's parameters) never is."""

    from bact_symbolic import cli

    folder = shipped_model_copy(tmp_path / "model")
    parameters = (folder / "parameters.toml").read_text()
    (tmp_path / "notes.toml").write_text("mine = 1\n")
    args = ["design", "lqg", "--q-psf", "170", "--velocity-fps", "400", "--sensors", "tei", "--surfaces", "te"]
    refusals = [
        (["--model", str(folder), "--out", str(folder / "parameters.toml"), "--force"], "one of the command's inputs"),
        (["--out", str(tmp_path / "notes.toml")], "is not an earlier output of `bact design lqg`"),
    ]
    for more, says in refusals:
        assert cli.main([*args, *more]) == 2
        err = capsys.readouterr().err
        assert says in err and len(err.splitlines()) == 1, err
    assert (folder / "parameters.toml").read_text() == parameters
    assert (tmp_path / "notes.toml").read_text() == "mine = 1\n"
    for more in (["--out", str(tmp_path / "k.toml")], ["--out", str(tmp_path / "k.toml")]):  # again: its own file
        assert cli.main([*args, *more]) == 0
    assert cli.main([*args, "--out", str(tmp_path / "notes.toml"), "--force"]) == 0
    assert (tmp_path / "notes.toml").read_text().startswith("# LQG flutter-suppression controller")


def test_eig_frf_rms_with_controller(tmp_path, paper_parameters, model):
    path = controllers.write(tmp_path, "mimo")
    K = load_controller(path, model)
    data = bact_json("eig", "--controller", str(path), "--q-psf", "140")
    hand = np.linalg.eigvals(hand_closure.closed_loop_matrix(paper_parameters, 140.0, 400.0, K))
    ours = np.array([complex(*v) for v in data["eigenvalues"]])
    assert data["stable"] is True and ours.size == hand.size
    assert all(np.min(np.abs(ours - v)) < 1e-7 * max(abs(v), 1) for v in hand)
    frf = bact_json("frf", "--controller", str(path), "--q-psf", "140", "--input", "ls", "--output", "tei")
    assert frf["input_driven_by_controller"] is False and len(frf["magnitude"]) == 241
    frf = bact_json("frf", "--controller", str(path), "--q-psf", "140", "--input", "te", "--points", "3")
    assert frf["input_driven_by_controller"] is True and frf["unit"] == "g/deg"
    rms = bact_json("rms", "--controller", str(path), "--q-over-qf", "0.9")
    assert abs(rms["q_flutter_open_loop_psf"] / 151.2357 - 1) < 1e-5
    assert {"tei", "te_cmd", "delta_te", "delta_te_dot", "delta_us"} <= set(rms["rms"])
    assert rms["units"]["delta_te_dot"] == "rad/s" and rms["rms_g"] == rms["rms"]["tei"]
    assert set(rms["units"]) == set(rms["rms"])  # (it listed surfaces it gave no RMS of: found by review)


@pytest.mark.slow
def test_plot_with_controller(tmp_path):
    data = bact_json("plot", "all", "--controller", EXAMPLE_FILE, "--out", str(tmp_path), "--points", "101")
    names = sorted(p.rsplit("/", 1)[1] for p in data["files"])
    assert names == sorted(
        f"{stem}-closed-loop.{ext}" for stem in ("vg", "rootlocus", "bode") for ext in ("png", "pdf")
    )


def test_plot_all_refuses_an_unstable_bode_condition_before_any_figure(tmp_path, monkeypatch, capsys):
    """The mimo loop is unstable at 170 psf (its frf is refused there): plot
    all --controller says --q-psf before computing the V-g and root locus (it
    computed both, then failed without naming the option)."""
    from bact_symbolic import cli
    from bact_symbolic.controller import flutter

    path = controllers.write(tmp_path, "mimo")

    def forbidden(*args, **kwargs):
        raise AssertionError("a figure was computed before the bode condition was checked")

    for name in ("closed_loop_flutter_point", "closed_loop_vg_data", "closed_loop_root_locus"):
        monkeypatch.setattr(flutter, name, forbidden)
    for more, says in (
        (["--q-psf", "170"], "--q-psf: the closed loop with"),
        (["--sensor", "lei"], "--sensor applies to plot psd, not to plot all with --controller"),
    ):
        assert cli.main(["plot", "all", "--controller", str(path), *more, "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("bact: error: ") and says in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "x").exists()


GOOD = controllers.CONTROLLERS["mimo"]
BAD_FILES = {
    "missing": (GOOD.replace("D = [[-0.01, 0.004, 0.05], [0.002, -0.003, 0.0]]\n", ""), "missing key controller.D"),
    "unknown": (GOOD.replace('"pitch"', '"yaw"'), "key controller.inputs: unknown plant output 'yaw'"),
    "shape": (GOOD.replace("[0.3, 1.0, -1.0]", "[0.3, 1.0]"), "key controller.B: rows of different lengths"),
    "negative-dt": (GOOD + "dt = -0.005\n", "key controller.dt: must be zero"),
    "boolean-delay": (GOOD + "dt = 0.005\ndelay_samples = true\n", "key controller.delay_samples"),
}


#: ``bact design lqg`` at 170 psf into x.toml, sensors and surfaces to add.
DESIGN = ["design", "lqg", "--q-psf", "170", "--out", "x.toml"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["flutter", "--controller", "{missing}"], "missing key controller.D"),
        (["flutter", "--controller", "{unknown}"], "unknown plant output 'yaw': choose from lei, leo"),
        (["eig", "--q-psf", "120", "--controller", "{shape}"], "key controller.B"),
        (["margins", "--q-psf", "120", "--controller", "{negative-dt}"], "key controller.dt"),
        (["flutter", "--controller", "nowhere.toml"], "controller file nowhere.toml not found"),
        (["margins", "--q-psf", "120"], "--controller"),
        (["margins", "--controller", "{good}"], "--q-psf"),
        (["eig", "--q-psf", "120", "--states", "wing", "--controller", "{good}"], "--states wing"),
        (["rms", "--q-psf", "120", "--bandwidth-hz", "50", "--controller", "{good}"], "--bandwidth-hz"),
        (["rms", "--q-psf", "170", "--controller", "{good}"], "--q-psf: the closed loop with"),
        (["frf", "--q-psf", "170", "--controller", "{good}"], "--q-psf: the closed loop with"),
        (["plot", "psd", "--out", "x", "--controller", "{good}"], "plot psd"),
        (["design", "lqg", "--q-psf", "170", "--sensors", "tei", "--surfaces", "te", "--out", "x.txt"], "--out"),
        ([*DESIGN, "--sensors", "tex", "--surfaces", "te"], "--sensors: "),
        ([*DESIGN, "--sensors", "tei", "--surfaces", "tx"], "--surfaces: "),
        # (found by review: refused after the design, naming no option; and an error of the Riccati solve)
        (
            [*DESIGN, "--velocity-fps", "1", "--sensors", "tei", "--surfaces", "te"],
            "--q-psf: 170 psf is at or past the apparent-mass singularity",
        ),
        (
            [*DESIGN, "--sensors", "tei,teo", "--surfaces", "te", "--weights", "energy=1e12,control=1e-12"],
            "--weights: the LQG design at 170 psf, 400 fps with the weights energy=1e+12",
        ),
        ([*DESIGN, "--sensors", "tei", "--surfaces", "te", "--weights", "gain=3"], "--weights"),
        (["design", "lqg", "--q-psf", "-170", "--sensors", "tei", "--surfaces", "te", "--out", "x.toml"], "--q-psf"),
        (["design", "pid", "--q-psf", "170", "--sensors", "tei", "--surfaces", "te", "--out", "x.toml"], "pid"),
        # (found by review: "tei," was taken as "tei", and delay_samples = true was "got True")
        (["design", "lqg", "--q-psf", "170", "--sensors", "tei,", "--surfaces", "te", "--out", "x.toml"], "empty name"),
        (["eig", "--q-psf", "120", "--controller", "{boolean-delay}"], "got true (a boolean)"),
        # (found by review: an empty --controller, as an unset "$K" gives, was the open loop with exit 0)
        (["flutter", "--controller", ""], "argument --controller: give a file name (got an empty one)"),
        (["plot", "vg", "--out", "x", "--controller", ""], "argument --controller: give a file name"),
        (["margins", "--q-psf", "120", "--controller", ""], "argument --controller: give a file name"),
        (["montecarlo", "--uncertainty", ""], "argument --uncertainty: give a file name"),
        (["montecarlo", "--samples-file", ""], "argument --samples-file: give a file name"),
        (["derive", "--system", "", "--out", "x"], "argument --system: give a file name"),
    ],
)
def test_bad_input_is_one_line_exit_2(tmp_path, argv, message):
    paths = {"good": tmp_path / "good.toml"}
    paths["good"].write_text(GOOD)
    for name, (text, _) in BAD_FILES.items():
        paths[name] = tmp_path / f"{name}.toml"
        paths[name].write_text(text)
    argv = [arg.format(**{k: str(v) for k, v in paths.items()}) for arg in argv]
    result = bact(*argv, check=False, cwd=tmp_path)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert "Traceback" not in result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("bact: error: ") and message in lines[0], result.stderr
    assert result.stdout == ""
    assert not (tmp_path / "x").exists() and not (tmp_path / "x.toml").exists()


IMPORTS = textwrap.dedent(
    """
    import contextlib, io, sys
    from bact_symbolic.cli import main
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(sys.argv[1:]) == 0
    heavy = [name for name in ("sympy", "matplotlib", "control", "jinja2") if name in sys.modules]
    assert not heavy, heavy
    """
)


@pytest.mark.parametrize("command", [["flutter"], ["margins", "--q-psf", "170"], ["eig", "--q-psf", "170"]])
def test_closed_loop_commands_do_not_import_heavy_packages(command):
    argv = [*command, "--controller", EXAMPLE_FILE, "--json"]
    result = subprocess.run([sys.executable, "-c", IMPORTS, *argv], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def test_a_loop_that_is_not_well_posed_is_the_file_fault_not_the_option(tmp_path, model, capsys):
    """A static gain D_c = 1/D_plant (tei from te_cmd at 170 psf) makes
    I − D_c D singular: every command names the controller file, and none
    blames --q-psf (rms did); an unstable loop still names --q-psf in rms."""
    from bact_symbolic import cli

    d = model.matrices(170.0, 400.0).D[model.output_names.index("tei"), model.input_names.index("te_cmd")]
    path = tmp_path / "illposed.toml"
    path.write_text(
        f'[controller]\ninputs = ["tei"]\noutputs = ["te_cmd"]\nA = []\nB = []\nC = []\nD = [[{float(1 / d)!r}]]\n'
    )
    for command in (["rms"], ["eig"], ["frf", "--input", "us", "--output", "tei"]):
        assert cli.main([*command, "--controller", str(path), "--q-psf", "170"]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"bact: error: {path}: the loop is not well posed"), err
    assert cli.main(["rms", "--controller", EXAMPLE_FILE, "--q-psf", "430"]) == 2
    assert capsys.readouterr().err.startswith("bact: error: --q-psf: the closed loop with")


def test_a_loop_singular_to_working_precision_is_not_well_posed(tmp_path, paper_parameters, capsys):
    """D_c = (1 + 4e-16)/D from the hand plant's D (tei from te_cmd at 125 psf) leaves 1 − D_c D at
    −4e-16, not exactly 0: eig gave a pole at −1.7e18 and called the loop unstable, and margins
    called it unstable as it is (found by review).
    Every command at that condition refuses it, as for an exactly singular one."""
    from bact_symbolic import cli

    D = hand_reference.state_space(paper_parameters, 125.0, 400.0)[3]
    path = tmp_path / "near.toml"
    gain = float(1 / D[2, 0] * (1 + 4e-16))  # hand outputs lei, leo, tei, ...; inputs te_cmd, ...
    # not exactly singular (1/D alone is: that case is refused by the inverse, found by review)
    assert 0 < abs(1 - gain * D[2, 0]) < 1e-15
    path.write_text(f'[controller]\ninputs = ["tei"]\noutputs = ["te_cmd"]\nA = []\nB = []\nC = []\nD = [[{gain!r}]]\n')
    for command in (["rms"], ["eig"], ["frf", "--input", "us", "--output", "tei"], ["margins"]):
        assert cli.main([*command, "--controller", str(path), "--q-psf", "125"]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"bact: error: {path}: the loop is not well posed"), err
    # a gain 1e-6 away is well posed: its poles are finite, and eig gives them
    path.write_text(path.read_text().replace(repr(gain), repr(gain * (1 + 1e-6))))
    assert cli.main(["eig", "--controller", str(path), "--q-psf", "125"]) == 0


def test_a_loop_unstable_wind_off_says_so(tmp_path, capsys):
    """An unstable controller (A = 1000/s) makes the loop unstable at q̄ = 0:
    the point is at 0 psf and the line says the loop is unstable wind-off,
    not that something diverges "at 0 psf" as if q̄ had been raised to it."""
    from bact_symbolic import cli

    path = tmp_path / "unstable.toml"
    path.write_text(
        '[controller]\ninputs = ["tei"]\noutputs = ["te_cmd"]\nA = [[1e3]]\nB = [[1.0]]\nC = [[1.0]]\nD = [[0.0]]\n'
    )
    assert cli.main(["flutter", "--controller", str(path)]) == 0
    assert "400 fps, Mach 0.77: unstable already at 0 psf (wind off): divergence, 0 Hz" in capsys.readouterr().out
    assert cli.main(["flutter", "--controller", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["q_psf"] == 0.0


def test_digital_eig_header_says_how_s_is_read(tmp_path):
    import controllers

    path = controllers.write(tmp_path, "digital-delay")
    header = bact("eig", "--q-psf", "100", "--controller", str(path)).stdout.splitlines()[0]
    assert header.endswith("(1/s, rad/s; s = ln(z)/dt, dt 0.005 s):"), header


def test_a_designed_file_with_a_line_break_in_an_option_reads_back(tmp_path):
    """An option's value is taken stripped ("tei,teo\\n" is tei, teo) but was written raw into the
    header comment: the line broke and the file was no TOML (found by review). The header now
    writes the break as its escape, quoted as a shell takes it again."""
    out = tmp_path / "k.toml"
    bact("design", "lqg", "--q-psf", "170", "--sensors", "tei,teo\n", "--surfaces", "te", "--set", "K_theta=3000\n",
         "--out", str(out))  # fmt: skip
    header = out.read_text().splitlines()[0]
    assert header.startswith("# LQG") and "--sensors 'tei,teo\\n'" in header and "--set 'K_theta=3000\\n'" in header
    assert bact("flutter", "--controller", str(out)).stdout.startswith("closed loop with ")


def test_a_digital_loop_above_nyquist_names_the_option(tmp_path):
    """The refusal named an internal argument, frequency_hz (found by review)."""
    controller = tmp_path / "d.toml"
    controller.write_text('[controller]\ninputs = ["tei"]\noutputs = ["te_cmd"]\nA = []\nB = []\nC = []\n'
                          "D = [[-0.01]]\ndt = 0.1\n")  # fmt: skip
    refusals = {
        ("frf", "--q-psf", "100", "--f-max-hz", "8"): "--f-max-hz: a digital loop's response ends at the Nyquist",
        ("plot", "bode", "--out", str(tmp_path / "p"), "--f-max-hz", "12"): "--f-max-hz: a digital loop's response",
    }
    for args, refusal in refusals.items():
        done = bact(*args, "--controller", str(controller), check=False)
        assert done.returncode == 2 and done.stderr.startswith(f"bact: error: {refusal}"), done.stderr
    assert not (tmp_path / "p").exists()
    # the defaults end at the Nyquist frequency, 5 Hz, where it is below theirs (12 Hz)
    bact("plot", "bode", "--out", str(tmp_path / "p"), "--controller", str(controller))
    assert (tmp_path / "p" / "bode-closed-loop.png").exists()


def test_a_digital_loops_response_says_what_it_is(tmp_path, capsys):
    """Only the code said that a digital loop's frf is the sampled system's (found by review)."""
    from bact_symbolic import cli

    path = controllers.write(tmp_path, "digital-delay")
    argv = ["frf", "--controller", str(path), "--q-psf", "140", "--input", "us", "--output", "tei", "--points", "3"]
    assert cli.main([*argv, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["sample_period_s"] == 0.005
    assert cli.main(argv) == 0
    assert capsys.readouterr().out.splitlines()[-1].startswith("note: a digital loop's response is that of the sampled")


def test_a_closed_loop_zero_has_no_phase_and_the_phase_does_not_hang_on_it(tmp_path):
    """TEI due to TE at 0 Hz is zero (a static deflection has no acceleration). Through a loop
    its block solve came out at ten roundings and was given a phase, -179.99 deg, from which the
    followed phase started: a turn from its value with --f-min-hz 0.001 (found by review)."""
    path = tmp_path / "leak.toml"
    path.write_text('[controller]\ninputs = ["tei"]\noutputs = ["te_cmd"]\nA = [[-1e-3]]\nB = [[1.0]]\n'
                    "C = [[0.01]]\nD = [[0.0]]\n")  # fmt: skip
    argv = ("frf", "--controller", str(path), "--q-psf", "100", "--input", "te", "--output", "tei", "--points", "3")
    from_zero = bact_json(*argv)
    assert from_zero["frequency_hz"][0] == 0.0 and from_zero["phase_deg"][0] is None
    from_above = bact_json(*argv, "--f-min-hz", "0.001")
    assert from_zero["frequency_hz"][-1] == from_above["frequency_hz"][-1] == 12.0
    assert abs(from_zero["phase_deg"][-1] - from_above["phase_deg"][-1]) < 1e-6
    assert bact(*argv).stdout.splitlines()[2].split()[-1] == "-"


def test_a_pole_on_the_boundary_has_no_damping_in_the_vg_data(model):
    """The V-g damping of an exact integrator's pole jumped between +1 and -1 by the sign of its
    rounding, filling the damping panel (found by review): on the boundary, as the analyses count
    it, ζ is 0; every other root's is -Re λ/|λ| of its eigenvalue."""
    from bact_symbolic.analysis.flutter_search import MARGINAL_GROWTH
    from bact_symbolic.controller.file import make_controller
    from bact_symbolic.controller.flutter import closed_loop_vg_data

    for dt in (0.0, 0.01):
        K = make_controller(["tei"], ["te_cmd"], [[1.0 if dt else 0.0]], [[1.0]], [[0.01]], [[0.0]], dt=dt)
        vg = closed_loop_vg_data(model, K, np.linspace(0.0, 200.0, 41), 400.0)
        on = np.abs(vg.eigenvalues.real) <= MARGINAL_GROWTH
        column = vg.modes.index("controller")
        assert on[:, column].all() and np.all(vg.damping_ratio[:, column] == 0.0)
        values = vg.eigenvalues[~on]
        np.testing.assert_allclose(vg.damping_ratio[~on], -values.real / np.abs(values), rtol=1e-12)


def test_eig_says_a_pole_on_the_boundary_is_marginal_and_frf_rms_give_its_hidden_response(tmp_path):
    """An exact integrator of TEI: its pole stays at s = 0 (the accelerometer reads nothing
    there), within the marginal band. eig calls the loop stable and counts that pole; frf
    and rms give the response of the other modes (it is hidden from every command); a
    leaking integrator has no such pole."""
    lines = ['inputs = ["tei"]', 'outputs = ["te_cmd"]', "B = [[1.0]]", "C = [[-0.01]]", "D = [[0.0]]"]
    for name, pole, count in (("exact", 0.0, 1), ("leaking", -1.0, 0)):
        path = tmp_path / f"{name}.toml"
        path.write_text("\n".join(["[controller]", *lines, f"A = [[{pole}]]"]) + "\n")
        data = bact_json("eig", "--controller", str(path), "--q-psf", "100")
        assert data["stable"] is True and data["marginal_poles"] == count
        nearest = min(abs(complex(*v)) for v in data["eigenvalues"])
        assert (nearest < 1e-9) == bool(count)
        # on the boundary: ζ 0 (it was ±1 by the sign of the pole's rounding, found by review)
        at = int(np.argmin([abs(complex(*v)) for v in data["eigenvalues"]]))
        assert data["damping_ratio"][at] == (0.0 if count else 1.0)
        verdict = bact("eig", "--controller", str(path), "--q-psf", "100").stdout.splitlines()[-1]
        assert verdict.startswith("stable, with 1 pole on the boundary") if count else verdict == "stable"
        assert bact_json("rms", "--controller", str(path), "--q-psf", "100")["rms"]["tei"] > 0
        frf = bact_json("frf", "--controller", str(path), "--q-psf", "100", "--points", "5")
        assert len(frf["magnitude"]) == 5 and np.all(np.isfinite(frf["magnitude"]))


def test_margins_note_a_loop_on_a_surface_that_moves_nothing_the_controller_reads(tmp_path, paper_parameters):
    """The paper gives the lower spoiler no aerodynamic or inertial coupling (zero in Tables
    1-5): the hand plant's response from LS to TEI and TEO is zero, so a loop on ls_cmd is
    open, and margins say so; the TE loop of the same controller is not."""
    A, B, C, D = hand_reference.state_space(paper_parameters, 140.0, 400.0)
    ls = hand_closure.INPUTS.index("ls_cmd")
    for s in (0.5j, 20j, 100j):
        assert not np.any(C[2:4] @ np.linalg.solve(s * np.eye(12) - A, B[:, ls]) + D[2:4, ls])
    path = tmp_path / "te-and-ls.toml"
    path.write_text(
        '[controller]\ninputs = ["tei", "teo"]\noutputs = ["te_cmd", "ls_cmd"]\n'
        "A = []\nB = []\nC = []\nD = [[-0.01, 0.0], [0.02, 0.01]]\n"
    )
    data = bact_json("margins", "--controller", str(path), "--q-psf", "140")
    assert data["note"].startswith("ls_cmd reaches none of the signals the controller reads (tei, teo)")
    assert (
        bact("margins", "--controller", str(path), "--q-psf", "140").stdout.splitlines()[-1].startswith("note: ls_cmd")
    )
    assert "note" not in bact_json("margins", "--controller", EXAMPLE_FILE, "--q-psf", "170")


def test_flutter_gives_the_ranges_where_the_loop_is_stable_again(tmp_path, paper_parameters, model):
    """A digital integrator of TEI flutters from 16.8 psf and is stable again in a band higher up;
    only the first instability was said (found by review). Each range ends where the hand
    closure's stability changes (0.1 % inside stable, outside not; its growth within the analyses'
    marginal band of 1e-9 1/s counts as stable: the integrator's own pole stays at z = 1, where
    TEI's sampled zero cancels it)."""
    path = tmp_path / "integrator.toml"
    path.write_text('[controller]\ninputs = ["tei"]\noutputs = ["te_cmd"]\nA = [[1.0]]\nB = [[1.0]]\nC = [[0.01]]\n'
                    "D = [[0.0]]\ndt = 0.01\n")  # fmt: skip
    data = bact_json("flutter", "--controller", str(path))
    ranges = data["stable_ranges_psf"]
    assert len(ranges) == 2 and ranges[0] == [0.0, data["q_psf"]] and ranges[1][0] > 2 * data["q_psf"]
    K = load_controller(path, model)

    def stable(q):
        return hand_closure.growth(paper_parameters, q, 400.0, K) < 1e-9

    for low, high in ranges:
        inside = [(low + high) / 2, high * (1 - 1e-3)] + ([low * (1 + 1e-3)] if low else [])
        assert all(stable(q) for q in inside)
        outside = [high * (1 + 1e-3)] + ([low * (1 - 1e-3)] if low else [])
        assert not any(stable(q) for q in outside)
    text = bact("flutter", "--controller", str(path)).stdout.splitlines()
    assert text[2] == f"  stable again from {ranges[1][0]:.6g} to {ranges[1][1]:.6g} psf"
    assert bact_json("flutter", "--controller", EXAMPLE_FILE)["stable_ranges_psf"] == [
        [0.0, bact_json("flutter", "--controller", EXAMPLE_FILE)["q_psf"]]
    ]


def test_a_stable_range_that_ends_at_the_mass_singularity_says_so(paper_parameters):
    """The ranges end at the plant's apparent-mass singularity, past which the model is not valid;
    the text read as the loop turning unstable there (found by review). JSON gives the singularity:
    where the hand mass matrix M_s - M_a(q) turns singular (at 30 fps; none up to 1000 psf at 400)."""
    from bact_symbolic.controller.commands import stable_range_lines
    from bact_symbolic.controller.flutter import ClosedLoopFlutterPoint

    q = bact_json("flutter", "--controller", EXAMPLE_FILE, "--velocity-fps", "30")["mass_singularity_psf"]

    def determinant(x):
        matrices = hand_reference.eq18(paper_parameters, x, 30.0)
        return np.linalg.det(matrices["M_s"] - matrices["M_a"])

    assert determinant(q * (1 - 1e-5)) * determinant(q * (1 + 1e-5)) < 0
    assert bact_json("flutter", "--controller", EXAMPLE_FILE)["mass_singularity_psf"] is None
    point = ClosedLoopFlutterPoint(30.0, 100.0, 4.0, "flutter", "pitch", 25j, 1000.0, "k.toml", 0.0)
    assert stable_range_lines(point, [(0.0, 100.0), (200.0, q)], q) == [
        f"  stable again from 200 to the apparent-mass singularity at {q:.6g} psf (the model is not valid past it)"
    ]
    assert stable_range_lines(point, [(0.0, 100.0), (200.0, 300.0)], q) == ["  stable again from 200 to 300 psf"]


def test_design_searches_its_stable_ranges_past_its_own_design_point(tmp_path, paper_parameters, model):
    """Designed at 1200 psf the loop is unstable wind-off and stable in a band around the design
    point; the search stopped at 1000 psf and gave no range (found by review). It now covers twice
    the design q̄: the band is there, and its ends are where the hand closure's stability changes."""
    path = tmp_path / "k.toml"
    design = ["design", "lqg", "--q-psf", "1200", "--sensors", "tei,teo", "--surfaces", "te", "--out", str(path)]
    data = bact_json(*design, "--json")
    assert data["closed_loop_flutter"]["q_max_psf"] == 2000.0
    [(low, high)] = [r for r in data["closed_loop_stable_ranges_psf"] if r[0] > 0]
    assert low < 1200 < high
    K = load_controller(path, model)

    def stable(q):
        return hand_closure.growth(paper_parameters, q, 400.0, K) < 1e-9

    assert stable(1200.0) and stable(low * (1 + 1e-3)) and stable(high * (1 - 1e-3))
    assert not stable(low * (1 - 1e-3)) and not stable(high * (1 + 1e-3))


def test_design_says_an_rms_condition_past_the_mass_singularity_has_no_answer(tmp_path, paper_parameters):
    """At 30 fps 1.2 q_f lies past the apparent-mass singularity (where the hand mass matrix
    M_s - M_a turns singular): design said the closed loop was unstable there (found by review)."""
    design = ["design", "lqg", "--q-psf", "300", "--velocity-fps", "30", "--sensors", "tei,teo", "--surfaces", "te"]
    data = bact_json(*design, "--out", str(tmp_path / "k.toml"), "--json")
    late = next(row for row in data["rms"] if row["q_over_qf"] == 1.2)

    def determinant(x):
        matrices = hand_reference.eq18(paper_parameters, x, 30.0)
        return np.linalg.det(matrices["M_s"] - matrices["M_a"])

    assert determinant(0.0) * determinant(late["q_psf"]) < 0  # (the reference: past the singularity by hand)
    singular = data["mass_singularity_psf"]
    assert determinant(singular * (1 - 1e-5)) * determinant(singular * (1 + 1e-5)) < 0
    assert "unstable" not in late and "rms" not in late
    assert late["no_answer"].startswith(f"{late['q_psf']:.6g} psf is at or past the apparent-mass singularity")
    early = next(row for row in data["rms"] if row["q_over_qf"] == 0.9)
    assert determinant(0.0) * determinant(early["q_psf"]) > 0 and "rms" in early
    text = bact(*design, "--out", str(tmp_path / "k2.toml")).stdout
    assert f"RMS in turbulence at 1.2 q_f = {late['q_psf']:.5g} psf: {late['no_answer']}" in text


def test_a_response_that_no_path_reaches_is_zero_with_no_phase(tmp_path, paper_parameters):
    """The lower spoiler moves nothing: Tables 2-3 give it no coefficient, so in the hand plant
    no entry leads from its actuator to the wing or an output. Through a loop that drives it (a
    pitch integrator, continuous and digital), its response at every sensor is then exactly zero;
    the rounding of the loop's arithmetic, 1e-16, was given phases (found by review)."""
    A, B, C, _ = hand_reference.state_space(paper_parameters, 100.0, 400.0)
    ls_states, ls_input = [8, 9], 2  # (states: wing 4, then (delta, delta') of te, us, ls; inputs te, us, ls, eta)
    assert not A[np.ix_([0, 1, 2, 3, 4, 5, 6, 7, 10, 11], ls_states)].any() and not C[:, ls_states].any()
    assert not B[:8, ls_input].any() and not B[10:, ls_input].any()
    text = (
        '[controller]\ninputs = ["pitch"]\noutputs = ["ls_cmd"]\nA = [[0.0]]\nB = [[1.0]]\nC = [[0.05]]\nD = [[0.0]]\n'
    )
    for name, extra in (("continuous", ""), ("digital", "dt = 0.01\ndelay_samples = 1\n")):
        path = tmp_path / f"{name}.toml"
        path.write_text(text + extra)
        for output in ("lei", "leo", "tei", "teo"):
            data = bact_json("frf", "--controller", str(path), "--q-psf", "100", "--input", "ls", "--output", output)
            assert set(data["magnitude"]) == {0.0} and set(data["phase_deg"]) == {None}, (name, output)
        reached = bact_json("frf", "--controller", str(path), "--q-psf", "100", "--input", "te", "--output", "tei")
        assert min(reached["magnitude"][1:]) > 0 and None not in reached["phase_deg"][1:]


def test_a_digital_loops_rms_says_its_sample_period_and_its_variance(tmp_path):
    """rms --controller of a digital loop gave no sample_period_s (frf, eig and flutter do) and stated
    the continuous Lyapunov equation while its method was the discrete one (found by review)."""
    path = tmp_path / "digital.toml"
    path.write_text(
        '[controller]\ninputs = ["tei"]\noutputs = ["te_cmd"]\nA = [[0.9]]\nB = [[1.0]]\nC = [[-0.004]]\n'
        "D = [[-0.01]]\ndt = 0.005\ndelay_samples = 1\n"
    )
    digital = bact_json("rms", "--controller", str(path), "--q-psf", "100")
    assert digital["sample_period_s"] == 0.005 and "discrete lyapunov" in digital["method"]
    assert "P = Phi P Phi^T + Q_d" in digital["convention"] and "A P + P A^T" not in digital["convention"]
    continuous = bact_json("rms", "--controller", EXAMPLE_FILE, "--q-psf", "100")
    assert continuous["sample_period_s"] is None
    assert continuous["convention"] == bact_json("rms", "--q-psf", "100")["convention"]


def test_design_writes_a_mat_file_that_reads_back_and_loads_in_octave(tmp_path, model):
    """``design lqg --out k.mat`` (found by review: only TOML was written, and MATLAB users had no
    way back): the same controller as the TOML file to the bit, read back by bact and loaded by
    GNU Octave; a second run replaces its own file, and a MAT-file of the user's is kept."""
    import shutil

    from scipy.io import savemat

    design = ["design", "lqg", "--q-psf", "170", "--sensors", "tei,teo", "--surfaces", "te", "--out"]
    bact(*design, str(tmp_path / "k.toml"))
    bact(*design, str(tmp_path / "k.mat"))
    toml, mat = (load_controller(tmp_path / name, model) for name in ("k.toml", "k.mat"))
    assert (mat.inputs, mat.outputs, mat.dt) == (toml.inputs, toml.outputs, toml.dt)
    for key in "ABCD":
        assert np.array_equal(getattr(mat, key), getattr(toml, key)), key
    assert bact(*design, str(tmp_path / "k.mat")).returncode == 0  # (its own earlier output)
    savemat(tmp_path / "mine.mat", {"x": np.eye(2)})
    refused = bact(*design, str(tmp_path / "mine.mat"), check=False)
    assert refused.returncode == 2 and "is not an earlier output of `bact design lqg`" in refused.stderr
    octave = shutil.which("octave-cli")
    assert octave is not None, "GNU Octave (octave-cli) is needed: apt-get install octave"
    script = (
        f"data = load('{tmp_path / 'k.mat'}'); K = data.controller; "
        "printf('%s %s %s %s\\n', K.inputs{1}, K.inputs{2}, K.outputs{1}, data.design.generator); "
        "printf('%d %d %d\\n', size(K.A, 1), size(K.B, 2), size(K.C, 1)); printf('%.17g\\n', K.A(1, :));"
    )
    run = subprocess.run([octave, "--no-gui", "--norc", "--quiet", "--eval", script], capture_output=True, text=True)
    lines = run.stdout.split("\n")
    assert lines[0] == "tei teo te_cmd bact design lqg" and lines[1] == "8 2 1", run.stdout + run.stderr
    assert [float(x) for x in lines[2 : 2 + 8]] == toml.A[0].tolist()


def test_a_chain_of_poles_at_z_zero_is_given_as_z_zero(tmp_path, paper_parameters, model):
    """A one-state controller driving two commands with a two-sample delay leaves a chain of two
    poles at z = 0 (by hand: the loop's transition matrix loses one rank and its square two),
    which rounding splits to |z| ~ 1e-8: eig gave them an s of rounding (found by review)."""
    path = tmp_path / "chain.toml"
    path.write_text(
        '[controller]\ninputs = ["teo"]\noutputs = ["te_cmd", "us_cmd"]\nA = [[0.92]]\nB = [[-0.35]]\n'
        "C = [[0.0016], [0.056]]\nD = [[-0.011], [0.0036]]\ndt = 0.008\ndelay_samples = 2\n"
    )
    M = hand_closure.closed_loop_matrix(paper_parameters, 80.0, 350.0, load_controller(path, model))
    n = M.shape[0]
    assert np.linalg.matrix_rank(M) == n - 1 and np.linalg.matrix_rank(M @ M) == n - 2
    data = bact_json("eig", "--controller", str(path), "--q-psf", "80", "--velocity-fps", "350")
    zero = [k for k, z in enumerate(data["z"]) if z == [0.0, 0.0]]
    assert len(zero) == 2 and all(data["eigenvalues"][k] == [None, 0.0] for k in zero)
    assert min(abs(complex(*z)) for k, z in enumerate(data["z"]) if k not in zero) > 1e-3
    # distinct fast poles are not a chain: a controller that feeds nothing back (C = 0) keeps its
    # own poles, here 1e-4 ... 9e-4, each given as itself (found by review: all five were "z = 0")
    fast = [1e-4, 3e-4, 5e-4, 7e-4, 9e-4]
    rows = ", ".join("[" + ", ".join(repr(v if i == j else 0.0) for j in range(5)) + "]" for i, v in enumerate(fast))
    path.write_text(
        f'[controller]\ninputs = ["tei"]\noutputs = ["te_cmd"]\nA = [{rows}]\nB = [[1.0], [1.0], [1.0], [1.0], '
        "[1.0]]\nC = [[0.0, 0.0, 0.0, 0.0, 0.0]]\nD = [[0.0]]\ndt = 0.01\n"
    )
    z = sorted(abs(complex(*z)) for z in bact_json("eig", "--controller", str(path), "--q-psf", "100")["z"])
    assert np.allclose(z[:5], fast, rtol=1e-9, atol=0.0) and z[5] > 0.1


def test_a_design_records_its_model_and_says_so_on_another(tmp_path):
    """A design made on a model folder ran on the shipped model without a word (found by review):
    its [design] table records the folder, the --set values and the model's identity (generated
    code and parameter values), and a run on a model of another identity says so on stderr, for a
    TOML and a MAT-file design. A --set of the run's own (the robustness question), a folder that
    `bact derive --out` wrote of the shipped system, and a file without the record are not noted."""
    import tomllib

    same, other = tmp_path / "same", tmp_path / "other"
    bact("derive", "--out", str(same))
    bact("derive", "--out", str(other))
    parameters = other / "parameters.toml"
    text = parameters.read_text()
    assert "K_theta = { value = 3000.0," in text
    parameters.write_text(text.replace("K_theta = { value = 3000.0,", "K_theta = { value = 2900.0,"))
    design = ["design", "lqg", "--q-psf", "170", "--sensors", "tei,teo", "--surfaces", "te", "--out"]
    for name in ("k.toml", "k.mat"):
        path = tmp_path / name
        bact(*design, str(path), "--model", str(other), "--set", "zeta_h=0.02")
        elsewhere = bact("flutter", "--controller", str(path))
        assert elsewhere.stderr == (
            f"bact: note: {path} was designed on the model folder {other.resolve()}; this run is on the shipped model\n"
        )
        assert bact("flutter", "--controller", str(path), "--model", str(other)).stderr == ""
        assert (
            bact(
                "eig", "--controller", str(path), "--model", str(other), "--set", "zeta_h=0.03", "--q-psf", "100"
            ).stderr
            == ""
        )
    record = tomllib.loads((tmp_path / "k.toml").read_text())["design"]["made_with"]
    assert (
        record["model"] == str(other.resolve()) and record["set"] == {"zeta_h": 0.02} and len(record["identity"]) == 16
    )
    bact(*design, str(tmp_path / "shipped.toml"))
    assert bact("flutter", "--controller", str(tmp_path / "shipped.toml"), "--model", str(same)).stderr == ""
    noted = bact("flutter", "--controller", str(tmp_path / "shipped.toml"), "--model", str(other)).stderr
    assert noted.endswith(f"was designed on the shipped model; this run is on the model folder {other.resolve()}\n")
    assert bact("flutter", "--controller", EXAMPLE_FILE, "--model", str(other)).stderr == ""  # (no record in it)
    # the shipped model as it was when designed (another identity) is not "the shipped model" twice (review)
    text = (tmp_path / "shipped.toml").read_text()
    identity = tomllib.loads(text)["design"]["made_with"]["identity"]
    (tmp_path / "older.toml").write_text(text.replace(identity, "0" * 16))
    assert bact("flutter", "--controller", str(tmp_path / "older.toml")).stderr.endswith(
        "was designed on the shipped model as it was then; this run is on it as it is now (its generated code or "
        "parameter values changed since)\n"
    )


def test_a_design_file_edited_since_is_kept_without_force(tmp_path):
    """A design's file edited by hand was replaced by the next design without --force (found by
    review): its header holds the digest of the text below it, and an edit that changes the text
    makes it the user's file; as written, it is replaced."""
    path = tmp_path / "k.toml"
    design = ["design", "lqg", "--q-psf", "170", "--sensors", "tei,teo", "--surfaces", "te", "--out", str(path)]
    bact(*design)
    assert bact(*design).returncode == 0  # (as written: an earlier output)
    text = path.read_text()
    assert "\nD = [\n    [0.0, 0.0],\n]\n" in text
    path.write_text(text.replace("\nD = [\n    [0.0, 0.0],\n]\n", "\nD = [\n    [0.001, 0.0],\n]\n"))
    refused = bact(*design, check=False)
    assert refused.returncode == 2 and "is not an earlier output of `bact design lqg`" in refused.stderr
    assert "[0.001, 0.0]" in path.read_text()
    assert bact(*design, "--force").returncode == 0 and "[0.001, 0.0]" not in path.read_text()


def test_a_mat_design_edited_since_is_kept_without_force(tmp_path, model):
    """The same for a MAT-file design (found by review: it was told by ``design.generator`` alone,
    and a changed D was replaced silently): ``design.digest`` keeps the controller's digest. An
    edit of D, saved back with the rest of the file as it was, makes it the user's file."""
    from scipy.io import loadmat, savemat

    path = tmp_path / "k.mat"
    design = ["design", "lqg", "--q-psf", "170", "--sensors", "tei,teo", "--surfaces", "te", "--out", str(path)]
    bact(*design)
    assert bact(*design).returncode == 0  # (as written: an earlier output)
    contents = {k: v for k, v in loadmat(path, squeeze_me=False).items() if not k.startswith("__")}
    assert contents["controller"]["D"][0, 0].tolist() == [[0.0, 0.0]]
    contents["controller"]["D"][0, 0][0, 0] = 0.001
    savemat(path, contents, long_field_names=True)
    assert load_controller(path, model).D.tolist() == [[0.001, 0.0]]
    refused = bact(*design, check=False)
    assert refused.returncode == 2 and "is not an earlier output of `bact design lqg`" in refused.stderr
    assert load_controller(path, model).D.tolist() == [[0.001, 0.0]]
    assert bact(*design, "--force").returncode == 0 and load_controller(path, model).D.tolist() == [[0.0, 0.0]]
    contents = {k: v for k, v in loadmat(path, squeeze_me=False).items() if not k.startswith("__")}
    savemat(path, contents, long_field_names=True)  # (saved back unchanged: still as written)
    assert bact(*design).returncode == 0
    assert "digest" not in load_controller(path, model).design


def test_margins_take_the_condition_as_a_fraction_of_the_open_loop_flutter_q():
    """--q-over-qf, as rms has it (found by review): the margins at that fraction of flutter's q̄."""
    q_f = bact_json("flutter")["q_psf"]
    by_fraction = bact_json("margins", "--controller", EXAMPLE_FILE, "--q-over-qf", "0.9")
    by_q = bact_json("margins", "--controller", EXAMPLE_FILE, "--q-psf", repr(0.9 * q_f))
    assert by_fraction["q_flutter_psf"] == q_f and by_fraction["q_psf"] == by_q["q_psf"]
    assert by_fraction["loops"] == by_q["loops"] and by_fraction["disk_margin"] == by_q["disk_margin"]


def test_margins_and_design_note_an_open_loop(tmp_path):
    """A command the controller never moves (zero rows of C and D) is an open loop too; and
    design lqg said neither (found by review: margins listed "none .. none, disk 2" unexplained)."""
    path = tmp_path / "zero-row.toml"
    path.write_text('[controller]\ninputs = ["tei"]\noutputs = ["te_cmd", "us_cmd"]\nA = []\nB = []\nC = []\n'
                    "D = [[-0.5], [0.0]]\n")  # fmt: skip
    data = bact_json("margins", "--controller", str(path), "--q-psf", "100")
    assert data["note"] == (
        "the controller never moves us_cmd (zero rows of C and D): that loop is open, and its margins are those "
        "of no feedback"
    )
    us = next(loop for loop in data["loops"] if loop["loop"] == "us_cmd")
    assert us["gain_margin_upper"] is None and us["gain_margin_lower"] is None
    out = tmp_path / "k.toml"
    argv = ("design", "lqg", "--q-psf", "170", "--sensors", "pitch,plunge", "--surfaces", "te,ls", "--out", str(out))
    assert bact_json(*argv)["note"].startswith("ls_cmd reaches none of the signals the controller reads (pitch,")
    assert bact(*argv, "--force").stdout.splitlines()[-1].startswith("note: ls_cmd reaches none")


def test_a_slow_digital_loops_default_response_ends_at_its_nyquist_frequency(tmp_path):
    """With dt = 50 ms the Nyquist frequency, 10 Hz, is below frf's default top of 12 Hz:
    the default was refused as past it, naming an option the user had not given. The
    default ends there; an --f-max-hz past it is still refused by name."""
    path = tmp_path / "slow.toml"
    path.write_text('[controller]\ninputs = ["tei"]\noutputs = ["te_cmd"]\nA = []\nB = []\nC = []\n'
                    "D = [[-0.01]]\ndt = 0.05\n")  # fmt: skip
    data = bact_json("frf", "--controller", str(path), "--q-psf", "100")
    assert data["frequency_hz"][-1] == pytest.approx(0.5 / 0.05, rel=1e-12) and len(data["frequency_hz"]) == 241
    result = bact("frf", "--controller", str(path), "--q-psf", "100", "--f-max-hz", "12", check=False)
    assert result.returncode == 2 and result.stderr.startswith("bact: error: --f-max-hz: a digital loop's response")
    assert bact_json("frf", "--q-psf", "100")["frequency_hz"][-1] == 12.0  # (the open loop's default)


def test_a_recorded_folder_name_is_noted_on_one_line():
    """A design's recorded folder with a line break made the note two lines (found by review)."""
    from bact_symbolic.controller.commands import _printable

    assert _printable("/data/model") == "/data/model"
    assert _printable("/data/x\ny") == "'/data/x\\ny'"
