"""The ``bact`` command line through ``python -m bact_symbolic``: JSON results
checked against the paper and the hand-coded model, every error case, imports."""

import io
import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

import hand_reference
from bact_symbolic import cli

SUBCOMMANDS = ("derive", "flutter", "equilibrium", "frf", "rms", "eig", "validate", "plot", "export")


def bact(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    result = subprocess.run([sys.executable, "-m", "bact_symbolic", *args], capture_output=True, text=True, timeout=120)
    if check:
        assert result.returncode == 0, result.stderr
        assert "Traceback" not in result.stderr
    return result


def bact_json(*args: str) -> dict:
    return json.loads(bact(*args, "--json").stdout)


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_help(command):
    result = bact(command, "--help")
    assert "--json" in result.stdout and result.stdout.startswith("usage: bact " + command)


def test_top_level_help_lists_subcommands():
    out = bact("--help").stdout
    assert all(command in out for command in SUBCOMMANDS)


def test_flutter_json():
    data = bact_json("flutter")
    assert data["velocity_fps"] == 400.0
    assert abs(data["q_psf"] / 150.8 - 1) < 0.01 and abs(data["frequency_hz"] / 4.16 - 1) < 0.01
    assert data["kind"] == "flutter" and data["mode"] == "pitch" and "0.77" in data["note"]


def test_a_json_result_records_the_set_values_it_was_made_with(tmp_path):
    """A saved JSON did not say which --set or --model its numbers are of (found by review)."""
    assert "made_with" not in bact_json("flutter")
    made = bact_json("flutter", "--set", "K_theta=3100", "--set", "C_Malpha=1.4")
    assert made["made_with"] == {"set": {"K_theta": 3100.0, "C_Malpha": 1.4}}
    samples = tmp_path / "s.csv"
    samples.write_text("K_theta\n3000\n")
    assert bact_json("montecarlo", "--samples-file", str(samples), "--set", "m=6.1")["made_with"] == {"set": {"m": 6.1}}


def test_flutter_boundary_json_is_quiet_off_a_terminal():
    result = bact("flutter", "--velocity-fps", "30", "400", "--json")
    data = json.loads(result.stdout)
    assert data["velocity_fps"] == [30.0, 400.0] and data["kind"] == ["divergence", "flutter"]
    assert data["frequency_hz"][0] == 0.0 and len(data["points"]) == 2
    result = bact("flutter", "--velocity-range-fps", "100", "400", "4")
    assert result.stderr == "" and len(result.stdout.strip().splitlines()) == 5


def test_progress_bar_on_a_terminal_only(monkeypatch, capsys):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert cli.main(["flutter", "--velocity-range-fps", "100", "400", "3"]) == 0
    assert "flutter boundary" in terminal.getvalue()
    assert "flutter at" in capsys.readouterr().out
    quiet = Terminal()
    monkeypatch.setattr(sys, "stderr", quiet)
    assert cli.main(["flutter", "--velocity-range-fps", "100", "400", "3", "--json"]) == 0
    assert quiet.getvalue() == ""
    assert len(json.loads(capsys.readouterr().out)["q_psf"]) == 3


def test_equilibrium_json(paper_parameters):
    data = bact_json("equilibrium", "--mach", "0.77", "--q-psf", "120", "--theta-t-deg", "4.5")
    assert abs(data["pitch_deg"] - 6.27) <= 0.02  # Table 6, paper's model column
    h0, theta0 = hand_reference.equilibrium(paper_parameters, 120.0, np.radians(4.5), np.zeros(3))
    assert data["pitch_deg"] == pytest.approx(4.5 + np.degrees(theta0), rel=1e-12)
    assert data["plunge_ft"] == pytest.approx(h0, rel=1e-10)
    assert data["mach"] == 0.77
    data = bact_json("equilibrium", "--mach", "0.65", "--q-psf", "115", "--theta-t-deg", "1.6", "--delta-us-deg", "-10")
    assert abs(data["pitch_deg"] - 2.05) <= 0.02 and data["mach"] == 0.65


def test_frf_json(paper_parameters):
    data = bact_json(
        "frf",
        "--q-psf",
        "125",
        "--input",
        "us",
        "--output",
        "tei",
        "--f-min-hz",
        "1",
        "--f-max-hz",
        "10",
        "--points",
        "10",
    )
    f = np.array(data["frequency_hz"])
    np.testing.assert_allclose(f, np.linspace(1, 10, 10))
    A, B, C, D = hand_reference.state_space(paper_parameters, 125.0, 400.0)
    hand = np.array([(C @ np.linalg.solve(2j * np.pi * fi * np.eye(12) - A, B) + D)[2, 1] for fi in f]) * np.pi / 180
    np.testing.assert_allclose(data["magnitude"], np.abs(hand), rtol=1e-9)
    wrapped = (np.array(data["phase_deg"]) - np.degrees(np.angle(hand)) + 180) % 360 - 180
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-7)
    assert data["unit"] == "g/deg"


def test_frf_gives_no_phase_where_the_response_is_zero(paper_parameters):
    """Found by review: an accelerometer's response is zero at 0 Hz (a static deflection has
    no acceleration), yet frf printed a phase there: the nearest frequency's, 3 Hz away on a
    5-point grid. It is null in JSON and "-" in the text; elsewhere the hand response's phase."""
    from bact_symbolic.controller.report_section import EXAMPLE

    A, B, C, D = hand_reference.state_space(paper_parameters, 125.0, 400.0)
    f = np.linspace(0.0, 12.0, 5)
    hand = np.array([(C @ np.linalg.solve(2j * np.pi * fi * np.eye(12) - A, B) + D)[2, 0] for fi in f])
    assert abs(hand[0]) < 1e-12 * np.abs(hand).max()  # the hand response's zero at 0 Hz
    data = bact_json("frf", "--q-psf", "125", "--points", "5")
    assert data["phase_deg"][0] is None and None not in data["phase_deg"][1:]
    wrapped = (np.array(data["phase_deg"][1:]) - np.degrees(np.angle(hand[1:])) + 180) % 360 - 180
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-7)
    for extra in ([], ["--controller", str(EXAMPLE)]):
        rows = bact("frf", "--q-psf", "125", "--points", "5", *extra).stdout.splitlines()[2:]
        assert rows[0].split()[-1] == "-" and all(row.split()[-1] != "-" for row in rows[1:]), rows
        # whatever the grid (found by review: below the resonance, 1e-12 of the grid's largest let it through)
        for top in ("0.05", "0.1", "1e-3"):
            data = bact_json("frf", "--q-psf", "125", "--f-max-hz", top, "--points", "3", *extra)
            assert data["phase_deg"][0] is None and None not in data["phase_deg"][1:], (top, extra, data["phase_deg"])


def test_frf_above_flutter_says_the_open_loop_is_unstable():
    """Above open-loop flutter (151 psf at 400 fps) the response is that of an
    unstable system: the JSON says so and the text ends with a note; below it, neither."""
    above = bact("frf", "--q-psf", "200", "--input", "te", "--output", "tei").stdout.splitlines()
    assert above[-1].startswith("note: the open loop is unstable here (a pole at Re s = ")
    above_json = bact_json("frf", "--q-psf", "200", "--input", "te", "--output", "tei")
    assert above_json["stable"] is False and above_json["note"] == above[-1].removeprefix("note: ")
    below = bact("frf", "--q-psf", "100", "--input", "te", "--output", "tei").stdout
    assert "note:" not in below
    below_json = bact_json("frf", "--q-psf", "100", "--input", "te", "--output", "tei")
    assert below_json["stable"] is True and "note" not in below_json


def test_a_marginal_root_is_marginal_not_unstable():
    """A trace of negative structural damping puts the still-air roots at
    +3e-12 1/s, within the 1e-9 1/s that the flutter analyses (and the
    closed loop's ``stable``) count as marginal: eig and frf call the plant
    stable, and frf notes a marginally stable plant, not an unstable one
    (they tested the sign of the largest real part, which for an undamped
    structure is a matter of rounding). The closed loop's response refuses
    such a loop; the open loop's is given with the note, as above flutter."""
    marginal = ("--q-psf", "0", "--set", "zeta_h=-1e-13", "--set", "zeta_theta=-1e-13")
    eig = bact_json("eig", *marginal)
    assert 0 < max(re for re, _ in eig["eigenvalues"]) < 1e-9 and eig["stable"] is True
    frf = bact_json("frf", *marginal)
    assert frf["stable"] is True and frf["note"].startswith("the open loop is marginally stable here")
    assert bact("frf", *marginal).stdout.splitlines()[-1] == "note: " + frf["note"]


def test_rms_json(paper_parameters):
    data = bact_json("rms", "--q-psf", "120", "--sensor", "teo")
    A, B, C, _ = hand_reference.state_space(paper_parameters, 120.0, 400.0)
    P = solve_continuous_lyapunov(A, -np.outer(B[:, 3], B[:, 3]))
    assert data["sensor"] == "teo" and data["q_psf"] == 120.0
    assert data["rms_g"] == pytest.approx(np.sqrt(C[3] @ P @ C[3]), rel=1e-8)
    assert "excluded" in data["feedthrough"] and "unit-intensity" in data["convention"]
    fraction = bact_json("rms", "--q-over-qf", "0.75")
    assert fraction["q_psf"] == pytest.approx(0.75 * fraction["q_flutter_psf"])
    text = bact("rms", "--q-psf", "120", "--sensor", "teo").stdout
    assert f"rms_g (--sensor teo): {data['rms_g']:.5g} g" in text.splitlines()


def test_eig_json(paper_parameters):
    data = bact_json("eig", "--q-psf", "125")
    ours = np.array([complex(re, im) for re, im in data["eigenvalues"]])
    A = hand_reference.state_space(paper_parameters, 125.0, 400.0)[0]
    hand = np.linalg.eigvals(A)
    assert len(ours) == 12 and data["stable"] is True
    for value in hand:
        assert np.min(np.abs(ours - value)) < 1e-5 * abs(value)
    wing = bact_json("eig", "--q-psf", "160", "--states", "wing")
    assert len(wing["eigenvalues"]) == 4 and wing["stable"] is False


def test_validate_json_and_table():
    data = bact_json("validate")
    keys = {"quantity", "paper", "ours", "difference"}
    assert data["rows"] and all(keys <= set(row) for row in data["rows"])
    assert data["failed"] == []
    text = bact("validate").stdout
    assert "Table 7 ratio" in text and "flutter q" in text


def test_plot_writes_png_and_pdf(tmp_path):
    data = bact_json("plot", "bode", "--out", str(tmp_path))
    assert sorted(data["files"]) == sorted([str(tmp_path / "bode.png"), str(tmp_path / "bode.pdf")])
    data = bact_json("plot", "--kind", "vg", "--out", str(tmp_path / "vg"), "--points", "101")
    assert (tmp_path / "vg" / "vg.png").read_bytes().startswith(b"\x89PNG") and (tmp_path / "vg" / "vg.pdf").exists()


def test_plot_figures_honour_their_options(tmp_path, monkeypatch, capsys):
    """bode from --f-min-hz (the axis started at 0), psd over --f-min-hz to
    --f-max-hz (it drew 0-40 Hz whatever was asked), and a bode above the
    open-loop flutter point (151 psf in the paper) says "unstable plant" in
    its title and prints frf's note; below it neither."""
    from pathlib import Path

    from bact_symbolic.analysis import plots

    saved = {}
    original = plots.save

    def save(figure, stem):
        saved[Path(stem).name] = figure
        return original(figure, stem)

    monkeypatch.setattr(plots, "save", save)
    unstable = "note: the open loop is unstable here (a pole at Re s = "
    assert cli.main(["plot", "bode", "--f-min-hz", "2", "--q-psf", "160", "--out", str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith(unstable), out
    top, bottom = saved["bode"].axes
    assert bottom.get_xlim() == (2.0, 12.0) and top.get_title().endswith("at 160 psf, 400 fps (unstable plant)")
    assert cli.main(["plot", "bode", "--q-psf", "140", "--out", str(tmp_path / "c"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["notes"] == []
    assert saved["bode"].axes[0].get_title().endswith("at 140 psf, 400 fps")
    assert cli.main(["plot", "psd", "--f-min-hz", "1", "--f-max-hz", "100", "--out", str(tmp_path / "p")]) == 0
    assert saved["psd"].axes[0].get_xlim() == (1.0, 100.0)


@pytest.mark.slow
def test_plot_all_and_derive(tmp_path):
    data = bact_json("plot", "all", "--out", str(tmp_path / "figures"))
    assert len(data["files"]) == 8
    data = bact_json("derive", "--out", str(tmp_path / "generated"))
    assert data["exit_status"] == 0
    assert (tmp_path / "generated" / "bact_linear.py").read_text().startswith("# Generated by bact_symbolic")


def test_derive_check_of_a_folder_without_a_model_is_one_line(tmp_path):
    """Not a list of every file as drift: the folder is named and nothing is derived."""
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "x.txt").write_text("mine\n")
    for folder, says in (("notes", "not a model folder (no manifest.json"), ("missing", "not a model folder (no such")):
        result = bact("derive", "--check", "--out", str(tmp_path / folder), check=False)
        assert result.returncode == 2 and result.stdout == ""
        assert result.stderr.startswith("bact: error: --out: ") and says in result.stderr
        assert result.stderr.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes"]


def test_derive_check_of_an_outdated_folder_says_so_in_one_line(tmp_path):
    """The diff on stdout, the remedy on stderr in one line (it began with an empty one: review)."""
    out = tmp_path / "model"
    bact("derive", "--out", str(out))
    path = out / "bact_linear.py"
    path.write_text(path.read_text() + "# edited\n")
    result = bact("derive", "--check", "--out", str(out), check=False)
    assert result.returncode == 1 and "-# edited" in result.stdout
    assert result.stderr.count("\n") == 1 and "is out of date: run `" in result.stderr, result.stderr


def test_plot_all_refuses_a_psd_condition_before_any_figure(tmp_path, monkeypatch, capsys):
    """plot all --q-psf 0 was refused for psd after vg, rootlocus and bode were computed (review)."""
    import bact_symbolic.analysis.flutter as flutter

    def drawn(*args, **kwargs):
        raise AssertionError("a figure was computed before the refusal")

    monkeypatch.setattr(flutter, "vg_data", drawn)
    assert cli.main(["plot", "all", "--q-psf", "0", "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err
    assert err == "bact: error: --q-psf: at 0 psf there are no airloads: the response to turbulence is zero\n"
    assert not (tmp_path / "p").exists()


ERRORS = [
    (["flutter", "--velocity-fps", "0"], "argument --velocity-fps: 0 is outside the speed range 1 to 3000 fps"),
    (["flutter", "--velocity-fps", "-400"], "argument --velocity-fps: -400 is outside the speed range 1 to 3000 fps"),
    (["flutter", "--velocity-fps", "nan"], "argument --velocity-fps: 'nan' is not a number"),
    (["flutter", "--velocity-fps"], "--velocity-fps"),
    (["equilibrium", "--theta-t-deg", "1"], "--q-psf"),
    (["equilibrium", "--q-psf", "-1", "--theta-t-deg", "1"], "--q-psf: -1 is outside the dynamic pressure range"),
    (["equilibrium", "--q-psf", "2000.5", "--theta-t-deg", "1"], "--q-psf: 2000.5 is outside"),
    (["equilibrium", "--q-psf", "120", "--theta-t-deg", "nan"], "--theta-t-deg"),
    (["equilibrium", "--q-psf", "120", "--theta-t-deg", "1", "--mach", "-0.5"], "--mach"),
    (["frf", "--q-psf", "nan"], "--q-psf"),
    (["frf", "--q-psf", "abc"], "--q-psf"),
    (["frf"], "--q-psf"),
    (["frf", "--q-psf", "125", "--velocity-fps", "0"], "--velocity-fps"),
    (["frf", "--q-psf", "125", "--input", "flap"], "--input"),
    (["frf", "--q-psf", "125", "--output", "yaw"], "--output"),
    (["frf", "--q-psf", "125", "--f-min-hz", "5", "--f-max-hz", "5"], "--f-min-hz"),
    (["frf", "--q-psf", "125", "--f-min-hz", "8", "--f-max-hz", "2"], "--f-min-hz"),
    (["plot", "all", "--f-min-hz", "15", "--out", "x"], "--f-max-hz (default 12 for bode), got 15"),
    (["frf", "--q-psf", "125", "--points", "1"], "--points"),
    (["rms"], "--q-psf"),
    (["rms", "--q-psf", "120", "--sensor", "pitch"], "--sensor"),
    (["rms", "--q-psf", "-2"], "--q-psf"),
    (["rms", "--q-psf", "200"], "--q-psf"),
    (["rms", "--q-psf", "120", "--velocity-fps", "-1"], "--velocity-fps"),
    (["eig", "--q-psf", "inf"], "--q-psf"),
    (["plot", "vg"], "--out"),
    (["plot", "--out", "x", "--kind", "nyquist"], "--kind"),
    (["plot", "psd", "--out", "x", "--sensor", "tip"], "--sensor"),
    (["plot", "vg", "--out", "x", "--input", "us"], "--input applies to plot bode, not to plot vg"),
    (["plot", "vg", "--out", "x", "--f-max-hz", "30"], "--f-max-hz applies to plot bode and psd, not to plot vg"),
    (["plot", "rootlocus", "--out", "x", "--q-psf", "120"], "--q-psf applies to plot bode and psd"),
    (["plot", "bode", "--out", "x", "--q-max-psf", "300"], "--q-max-psf applies to plot vg and rootlocus"),
    (["plot", "bode", "--out", "x", "--sensor", "lei"], "--sensor applies to plot psd, not to plot bode"),
    (["plot", "psd", "--out", "x", "--output", "tei"], "--output applies to plot bode, not to plot psd"),
    (["plot", "psd", "--out", "x", "--reference-speed-fps", "300", "--f-min-hz", "50"], "--f-min-hz must be below"),
    (["bogus"], "command"),
    ([], "command"),
    # a prefix of an option is not that option (found by review: --velocity-fp ran at 400 fps)
    (["flutter", "--velocity-fp", "500"], "unrecognized arguments: --velocity-fp 500"),
    (["frf", "--q-psf", "125", "--out", "teo"], "unrecognized arguments: --out teo"),
    # a misspelt option is named, not what it leaves missing (found by review: "arguments are required")
    (["--vers"], "unrecognized arguments: --vers"),
    # a command's option before the command (found by review: "invalid choice: 'generated'")
    (["--model", "generated", "flutter"], "argument --model: an option of a command goes after it (bact flutter"),
    (["--q-psf=100"], "argument --q-psf: an option of a command goes after it (bact COMMAND --q-psf ...)"),
    (["montecarlo", "--uncertain", "u.toml", "--samples", "3"], "unrecognized arguments: --uncertain u.toml"),
    (["margins", "--q-psf", "100", "--contrller", "k.toml"], "unrecognized arguments: --contrller k.toml"),
    (["montecarlo", "u.toml"], "one of the arguments --samples-file --uncertainty is required"),
    # a surface the model lacks: its surfaces named (found by review: only "unrecognized arguments")
    (
        ["equilibrium", "--q-psf", "100", "--theta-t-deg", "1", "--delta-xx-deg", "3"],
        "(this model's surfaces are te, us, ls: --delta-te-deg, --delta-us-deg, --delta-ls-deg)",
    ),
]


@pytest.mark.parametrize("argv, message", ERRORS, ids=[" ".join(a) or "(none)" for a, _ in ERRORS])
def test_bad_input_is_one_line_exit_2(argv, message, tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "bact_symbolic", *argv], capture_output=True, text=True, timeout=60, cwd=tmp_path
    )
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert "Traceback" not in result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("bact: error: ") and message in lines[0], lines[0]
    assert result.stdout == ""
    assert not (tmp_path / "x").exists()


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


@pytest.mark.parametrize(
    "argv",
    [
        ["flutter", "--json"],
        ["equilibrium", "--q-psf", "120", "--theta-t-deg", "1"],
        ["frf", "--q-psf", "125", "--json"],
        ["rms", "--q-psf", "120"],
        ["eig", "--q-psf", "120"],
        ["validate", "--json"],
    ],
)
def test_numeric_subcommands_do_not_import_heavy_packages(argv):
    result = subprocess.run([sys.executable, "-c", IMPORTS, *argv], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr


def test_flutter_on_a_singular_structural_mass_says_so(capsys):
    """--set giving m I_θ = s_hθ² exactly: the flutter point is a mass
    singularity at 0 psf, named as the structural mass's (not the apparent
    mass's), open and closed loop, at exit 0 as for any other outcome."""
    from bact_symbolic.controller.report_section import EXAMPLE

    singular = ["--set", "m=4", "--set", "I_theta=1", "--set", "s_htheta=2"]
    for extra in ([], ["--controller", str(EXAMPLE)]):
        assert cli.main(["flutter", *singular, *extra]) == 0
        out = capsys.readouterr().out
        assert "mass matrix singular at 0 psf (the structural mass itself; model not valid)" in out, out
        assert cli.main(["flutter", *singular, *extra, "--json"]) == 0
        data = json.loads(capsys.readouterr().out)
        assert (data["kind"], data["q_psf"]) == ("mass-singularity", 0.0)


def test_rms_takes_the_turbulence_column_of_its_speed_and_reports_it():
    """At 200 fps the turbulence is Table 4's 200 fps column, as for the model everywhere else (it
    was the 400 fps one); --reference-speed-fps 350 takes the 300 fps column and says 300, not 350."""
    import paper_tables

    for velocity, reference, column in (("200", None, 200.0), ("400", "350", 300.0)):
        A, B, C, _ = hand_reference.state_space(paper_tables.with_turbulence(column), 100.0, float(velocity))
        P = solve_continuous_lyapunov(A, -np.outer(B[:, 3], B[:, 3]))
        extra = () if reference is None else ("--reference-speed-fps", reference)
        data = bact_json("rms", "--q-psf", "100", "--velocity-fps", velocity, "--sensor", "tei", *extra)
        assert data["rms_g"] == pytest.approx(np.sqrt(C[2] @ P @ C[2]), rel=1e-8)
        assert data["reference_speed_fps"] == column


def test_a_one_speed_range_and_psd_conditions_are_refused_by_option(tmp_path):
    """--velocity-range-fps 200 600 1 gave 200 fps alone, dropping STOP; plot psd at 0 psf drew an
    empty log plot with warnings, and above flutter did not name --q-psf."""
    result = bact("flutter", "--velocity-range-fps", "200", "600", "1", check=False)
    assert result.returncode == 2 and result.stderr.startswith("bact: error: --velocity-range-fps COUNT: 1 speed")
    for q, words in (("0", "no airloads"), ("160", "not below flutter")):
        result = bact("plot", "--kind", "psd", "--q-psf", q, "--out", str(tmp_path / q), check=False)
        assert result.returncode == 2 and result.stderr.startswith("bact: error: --q-psf: ") and words in result.stderr
        assert "Warning" not in result.stderr and not (tmp_path / q).exists()


def test_eig_frf_and_rms_past_the_apparent_mass_singularity_say_the_model_is_not_valid(paper_parameters, capsys):
    """Found by review: at 5 fps det(M_s − M_a) = 0 at 13.11 psf (``flutter`` says "model not
    valid"), yet eig printed a root at +55 1/s past it, frf called the plant unstable, and rms
    blamed flutter. Reference: the singular q̄ of the hand mass matrix (Eq 18), by bisection."""
    from scipy.optimize import brentq

    def determinant(q):
        e = hand_reference.eq18(paper_parameters, q, 5.0)
        return np.linalg.det(e["M_s"] - e["M_a"])

    singular = brentq(determinant, 1.0, 20.0, xtol=1e-12)
    for q, past in ((0.9 * singular, False), (1.5 * singular, True)):
        for command in (["eig"], ["frf", "--points", "3"]):
            assert cli.main([*command, "--q-psf", repr(q), "--velocity-fps", "5", "--json"]) == 0
            note = json.loads(capsys.readouterr().out).get("note", "")
            assert ("not valid" in note and f"{singular:.6g} psf" in note) == past, (command, q, note)
    assert cli.main(["rms", "--q-psf", repr(1.5 * singular), "--velocity-fps", "5"]) == 2
    err = capsys.readouterr().err
    assert "apparent-mass singularity" in err and f"{singular:.6g} psf" in err and err.count("\n") == 1, err


def test_the_closed_loop_commands_past_the_apparent_mass_singularity_say_the_model_is_not_valid(
    paper_parameters, capsys, tmp_path
):
    """Found by review: with --controller, eig gave no note past the singularity, and frf, rms and
    margins blamed the loop ("unstable ... unbounded", "unstable as it is"); the plant is not valid
    there. Reference: the singular q̄ of the hand mass matrix (Eq 18) at 5 fps, by bisection."""
    from scipy.optimize import brentq

    from bact_symbolic.controller.report_section import EXAMPLE

    def determinant(q):
        e = hand_reference.eq18(paper_parameters, q, 5.0)
        return np.linalg.det(e["M_s"] - e["M_a"])

    singular = brentq(determinant, 1.0, 20.0, xtol=1e-12)
    loop = ["--controller", str(EXAMPLE), "--velocity-fps", "5"]
    for q, past in ((0.9 * singular, False), (1.5 * singular, True)):
        assert cli.main(["eig", "--q-psf", repr(q), *loop, "--json"]) == 0
        note = json.loads(capsys.readouterr().out).get("note", "")
        assert ("not valid" in note and f"{singular:.6g} psf" in note) == past, (q, note)
    for command in (["frf", "--points", "3"], ["rms"], ["margins"]):
        assert cli.main([*command, "--q-psf", repr(1.5 * singular), *loop]) == 2
        err = capsys.readouterr().err
        assert "apparent-mass singularity" in err and f"{singular:.6g} psf" in err and err.count("\n") == 1, err
    # open loop: the figures too (found by review: bode blamed an unstable plant, psd "not below flutter")
    where = ["--q-psf", repr(1.5 * singular), "--velocity-fps", "5"]
    assert cli.main(["plot", "psd", *where, "--out", str(tmp_path / "psd")]) == 2
    err = capsys.readouterr().err
    assert "apparent-mass singularity" in err and err.count("\n") == 1 and not (tmp_path / "psd").exists(), err
    assert cli.main(["plot", "bode", *where, "--out", str(tmp_path / "bode")]) == 0
    out = capsys.readouterr().out
    assert "not valid" in out and f"{singular:.6g} psf" in out and "unstable" not in out, out


def test_a_singular_structural_mass_is_named_as_such_not_as_cancelled_by_the_apparent_mass(capsys):
    """Found by review: with I_theta = s_htheta = 0 the structural mass is singular by hand
    (det M_s = m I_theta - s_htheta^2 = 0), and flutter says so, but eig's note said the apparent
    mass cancels the structural mass, and rms called 125 psf past an apparent-mass singularity."""
    from bact_symbolic.controller.report_section import EXAMPLE

    singular = ["--q-psf", "125", "--set", "I_theta=0", "--set", "s_htheta=0"]
    for extra in ([], ["--controller", str(EXAMPLE)]):
        assert cli.main(["eig", *singular, *extra, "--json"]) == 0
        note = json.loads(capsys.readouterr().out)["note"]
        assert "structural mass M_s itself is singular" in note and "apparent" not in note, note
        for command in (["rms"], ["frf", "--points", "3"] if extra else ["rms", "--sensor", "lei"]):
            assert cli.main([*command, *singular, *extra]) == 2
            err = capsys.readouterr().err
            assert "structural mass M_s itself is singular" in err and "apparent" not in err, err
            assert err.count("\n") == 1, err
        # at 0 psf there is no model at all: refused as such (found by review: "no solution (Singular matrix)")
        for command in (["eig"], ["frf", "--points", "3"]):
            assert cli.main([*command, "--q-psf", "0", *singular[2:], *extra]) == 2
            err = capsys.readouterr().err
            assert "structural mass M_s itself is singular" in err and err.count("\n") == 1, err


def test_a_mode_named_structural_mode_is_not_called_structural_mode_mode():
    """Found by review: the flutter line of an augmented model said "(structural mode mode)"."""
    from bact_symbolic.analysis.flutter import FlutterPoint

    for mode, shown in (("structural mode", "(structural mode)"), ("pitch", "(pitch mode)")):
        point = FlutterPoint(400.0, 4.59, 3.0, "flutter", mode, complex(0.0, 18.8), 1000.0)
        assert cli.flutter_line(point, 0.77).endswith(f"3 Hz {shown}"), cli.flutter_line(point, 0.77)
