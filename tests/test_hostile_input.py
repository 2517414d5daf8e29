"""Hostile numbers on the command line: refused in one line naming the
option and its range (exit 2) before any work; valid extremes give a finite
answer or a one-line refusal; a non-finite result is an error, never a
printed NaN."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bact_symbolic import cli, ranges
from bact_symbolic.errors import InputError
from conftest import shipped_model_copy

#: An LQG design, without its --out.
DESIGN = ["design", "lqg", "--q-psf", "170", "--velocity-fps", "400", "--sensors", "tei", "--surfaces", "te"]

#: The extreme values the issue lists, and more of their kind: (argv, what the one line must say).
REFUSED = [
    (["flutter", "--q-max-psf", "1e308"], "--q-max-psf: 1e308 is outside the dynamic pressure range"),
    (["eig", "--q-psf", "1e308"], "--q-psf: 1e308 is outside the dynamic pressure range 0 to 2000 psf"),
    (["frf", "--q-psf", "125", "--velocity-fps", "1e-300"], "--velocity-fps: 1e-300 is outside the speed range"),
    (["rms", "--q-psf", "1e308"], "--q-psf: 1e308 is outside"),
    (["equilibrium", "--q-psf", "1e308", "--theta-t-deg", "1"], "--q-psf: 1e308 is outside"),
    (["rms", "--q-psf", "100", "--bandwidth-hz", "1e308"], "--bandwidth-hz: 1e308 is outside the frequency range"),
    (["rms", "--q-psf", "100", "--bandwidth-hz", "0"], "--bandwidth-hz: 0 is outside the frequency range above 0"),
    (["flutter", "--velocity-fps", "1e308"], "--velocity-fps: 1e308 is outside the speed range 1 to 3000 fps"),
    (["flutter", "--velocity-fps", "400", "1e308"], "--velocity-fps: 1e308 is outside"),
    (["flutter", "--points", "1000000000"], "--points: 1000000000 is outside the point count range 3 to 100000"),
    (["flutter", "--points", "2"], "--points: 2 is outside the point count range"),
    (["flutter", "--points", "3.5"], "--points: 3.5 is not a whole number"),
    (
        ["flutter", "--velocity-range-fps", "300", "500", "1e9"],
        "COUNT: 1e9 is outside the speed count range 1 to 10000",
    ),
    (["flutter", "--velocity-range-fps", "300", "1e9", "3"], "STOP: 1e9 is outside the speed range"),
    (["flutter", "--velocity-range-fps", "0", "500", "3"], "START: 0 is outside the speed range"),
    (["flutter", "--velocity-range-fps", "300", "500", "0"], "COUNT: 0 is outside the speed count range"),
    (["flutter", "--mach", "0"], "--mach: 0 is outside the Mach number range above 0, up to 5"),
    (["flutter", "--mach", "6"], "--mach: 6 is outside the Mach number range"),
    (
        ["equilibrium", "--q-psf", "120", "--theta-t-deg", "91"],
        "--theta-t-deg: 91 is outside the angle range -90 to 90",
    ),
    (["equilibrium", "--q-psf", "120", "--theta-t-deg", "1", "--delta-te-deg=-1e308"], "--delta-te-deg: -1e308"),
    (["frf", "--q-psf", "125", "--f-max-hz", "1e308"], "--f-max-hz: 1e308 is outside the frequency range 0 to 1000"),
    (["frf", "--q-psf", "125", "--f-min-hz", "-1"], "--f-min-hz: -1 is outside"),
    (["frf", "--q-psf", "125", "--points", "100001"], "--points: 100001 is outside"),
    (["frf", "--q-psf", "0_0003"], "--q-psf: '0_0003' is not a number (plain decimal or scientific notation)"),
    (["frf", "--q-psf", "infinity"], "--q-psf: 'infinity' is not a number"),
    (["frf", "--q-psf", "0x10"], "--q-psf: '0x10' is not a number"),
    (["frf", "--q-psf", "1" * 400], "is outside the dynamic pressure range"),
    (["rms", "--q-over-qf", "6"], "--q-over-qf: 6 is outside the fraction of the flutter dynamic pressure range"),
    (["rms", "--q-over-qf", "1"], "--q-over-qf: 151.236 psf at 400 fps is at flutter or too near it to bound"),
    (["rms", "--q-over-qf", "1e308"], "--q-over-qf: 1e308 is outside"),
    (["rms", "--q-psf", "100", "--reference-speed-fps", "0"], "--reference-speed-fps: 0 is outside the speed range"),
    (["plot", "vg", "--out", "x", "--points", "1e9"], "--points: 1e9 is outside"),
    (["plot", "vg", "--out", "x", "--q-max-psf", "0"], "--q-max-psf: 0 is outside"),
    (["plot", "psd", "--out", "x", "--reference-speed-fps", "1e300"], "--reference-speed-fps: 1e300 is outside"),
    (["plot", "bode", "--out", "x", "--f-min-hz", "5", "--f-max-hz", "2"], "--f-min-hz must be below --f-max-hz"),
    (["sensitivity", "--velocity-fps", "1e9"], "--velocity-fps: 1e9 is outside the speed range 1 to 3000 fps"),
    (["sensitivity", "--velocity-fps", "0.5"], "--velocity-fps: 0.5 is outside the speed range"),
    (["sensitivity", "--q-max-psf", "1e308"], "--q-max-psf: 1e308 is outside the dynamic pressure range"),
    (["sensitivity", "--equilibrium", "--q-psf", "1e308", "--theta-t-deg", "1"], "--q-psf: 1e308 is outside"),
    (["sensitivity", "--equilibrium", "--q-psf", "120", "--theta-t-deg", "400"], "--theta-t-deg: 400 is outside"),
    (["montecarlo", "--samples-file", "x.csv", "--workers", "1000000"], "--workers: 1000000 is outside the worker"),
    (["montecarlo", "--samples-file", "x.csv", "--workers", "1_0"], "--workers: '1_0' is not a number"),
    (["discrepancy", "x", "--workers", "0"], "--workers: 0 is outside the worker count range 1 to 256"),
    (["flutter", "--set", "C_Malpha=1e308"], "--set C_Malpha: 1e308 is outside the parameter value range"),
    (["flutter", "--set", "m=1_0"], "--set m: '1_0' is not a number"),
    (["flutter", "--set", "m=inf"], "--set m: 'inf' is not a number"),
    (["flutter", "--set", "m"], "--set expects NAME=VALUE"),
    (["flutter", "--set", "m=6", "--set", "m=7"], "--set m=7: m is set twice (also --set m=6)"),
    (["flutter", "--set", "m=6", "--set", "m=6"], "--set m=6: m is set twice (also --set m=6)"),  # (alike: review)
    # an option's value given twice is refused, not the last taken (found by review: two --controller ran one)
    (["flutter", "--controller", "a.toml", "--controller", "b.toml"], "argument --controller: given twice"),
    (["rms", "--q-psf", "100", "--q-psf=120"], "argument --q-psf: given twice; give it once"),
    ([*DESIGN, "--out", "a.toml", "--out", "b.toml"], "argument --out: given twice"),
    ([*DESIGN[:7], "tei,tei", "--surfaces", "te", "--out", "k.toml"], "--sensors: tei is given twice"),
    ([*DESIGN[:9], "te,us,te", "--out", "k.toml"], "--surfaces: te is given twice"),
    # in range, but the model has no finite answer with them: the input's fault, exit 2
    (["frf", "--q-psf", "125", "--set", "g=0"], "--set g=0: the model has no finite answer with these values"),
    (["frf", "--q-psf", "125", "--set", "m=7", "--set", "g=0"], "--set m=7 g=0: the model has no finite answer"),
    # the model with these values has no answer at the condition: the refusal says which values (found by review)
    # and why, where the structure's own matrices say (found by review: m = 0 was only "already unstable")
    (
        ["flutter", "--set", "m=0"],
        "q = 0 psf (at 400 fps): the structural mass matrix is not positive definite "
        "(kinetic energy cannot be negative: check the masses, inertias and couplings); with --set m=0",
    ),
    (["flutter", "--set", "I_theta=-1"], "the structural mass matrix is not positive definite"),
    (["flutter", "--set", "K_theta=-10"], "the structural stiffness matrix is not positive semidefinite"),
    (["flutter", "--set", "omega_theta=-32"], "the structural damping matrix is not positive semidefinite"),
    (["rms", "--q-over-qf", "0.9", "--set", "K_theta=0"], "it has no stationary response); with --set K_theta=0"),
    (["rms", "--q-over-qf", "0.9", "--set", "K_theta=300000"], "there is none (none); with --set K_theta=300000"),
    (["plot", "psd", "--set", "K_theta=20000", "--out", "p"], "(no flutter point up to 1000 psf at 400 fps for"),
    (["plot", "psd", "--q-psf", "100", "--set", "zeta_theta=-0.5", "--out", "p"], "unbounded; with --set zeta_theta"),
    # the turbulence filter's length scale and pole parameter must be positive (declared so)
    (["rms", "--q-psf", "100", "--set", "gamma_p=0"], "--set gamma_p=0: parameter gamma_p must be positive, got 0"),
    (["rms", "--q-psf", "136", "--set", "L_t=-1"], "--set L_t=-1: parameter L_t must be positive, got -1"),
    # values an analysis cannot work with at all (a zero gain, a zero speed ratio): one line, not a traceback
    (["validate", "--set", "alpha_t=0"], "--set alpha_t=0: the model has no answer with these values"),
    (["validate", "--set", "g=0"], "--set g=0: the model has no answer with these values"),
    ([*DESIGN, "--out", "k.toml", "--set", "g=0"], "--set g=0: the model has no answer with these values"),
    ([*DESIGN, "--out", "c.toml", "--weights", "sensor_noise=1e308"], "--weights sensor_noise: 1e308 is outside"),
    ([*DESIGN, "--out", "/proc/c.toml"], "--out /proc/c.toml: cannot write in /proc"),
    (["export", "mat", "--q-psf", "100", "--velocity-fps", "400", "--out", ""], "--out: give a file name"),
]


def _options(parser, path=()):
    """(subcommand path, option, type) of every option of the command line, subcommands included."""
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _options(sub, (*path, name))
        elif action.option_strings:
            yield path, action.option_strings[-1], action.type


def _value_options(parser, path=()):
    """(subcommand path, option) of every option that takes one value, subcommands included."""
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _value_options(sub, (*path, name))
        elif action.option_strings and action.nargs != 0 and not isinstance(action, argparse._AppendAction):
            yield path, action.option_strings[-1]


def test_every_option_given_twice_is_refused(capsys, tmp_path, monkeypatch):
    """Any option that takes a value, given twice, is refused in one line naming it (exit 2), nothing written."""
    monkeypatch.chdir(tmp_path)
    options = list(_value_options(cli.build_parser()))
    assert len(options) > 50  # (the walk reaches the subcommands)
    for path, option in options:
        assert cli.main([*path, option, "1", option, "2"]) == 2, (path, option)
        err = capsys.readouterr().err
        assert err == f"bact: error: argument {option}: given twice; give it once\n", (path, option)
    assert list(tmp_path.iterdir()) == []


def test_every_numeric_option_is_read_against_a_range():
    """No option takes a bare float or int: each number goes through ``ranges`` (strict form, stated range)."""
    bare = [(" ".join(path), option) for path, option, kind in _options(cli.build_parser()) if kind in (float, int)]
    assert bare == []


@pytest.mark.parametrize("argv, message", REFUSED, ids=[" ".join(a)[:60] for a, _ in REFUSED])
def test_extreme_numbers_are_refused_in_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("bact: error: "), captured.err
    assert message in lines[0], lines[0]
    assert captured.out == ""
    assert list(tmp_path.iterdir()) == []  # nothing written, not even --out x


def test_too_many_speeds_are_refused(capsys):
    speeds = ["400"] * (ranges.SPEED_COUNT.high + 1)
    assert cli.main(["flutter", "--velocity-fps", *speeds]) == 2
    assert (
        "--velocity-fps (number of speeds): 10001 is outside the speed count range 1 to 10000"
        in capsys.readouterr().err
    )


def test_the_flutter_at_1e308_fps_case_through_the_real_entry_point():
    """The issue's 'flutter at 220 psf, plunge mode' answer for 1e308 fps, as a user runs it."""
    result = subprocess.run(
        [sys.executable, "-m", "bact_symbolic", "flutter", "--velocity-fps", "1e308"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr == ("bact: error: argument --velocity-fps: 1e308 is outside the speed range 1 to 3000 fps\n")


#: Valid but extreme: the corners of the ranges. Each gives a finite answer or a one-line refusal.
CORNERS = [
    ["eig", "--q-psf", "2000", "--velocity-fps", "1"],
    ["eig", "--q-psf", "0", "--velocity-fps", "3000", "--states", "wing"],
    ["eig", "--q-psf", "1e-300", "--velocity-fps", "1"],
    ["frf", "--q-psf", "2000", "--velocity-fps", "1", "--f-max-hz", "1000", "--points", "50"],
    ["frf", "--q-psf", "0", "--velocity-fps", "3000", "--f-min-hz", "999.999999", "--f-max-hz", "1000"],
    ["rms", "--q-psf", "0", "--velocity-fps", "3000", "--bandwidth-hz", "1000"],
    ["rms", "--q-psf", "150", "--velocity-fps", "30", "--bandwidth-hz", "1e-300"],
    ["rms", "--q-psf", "2000", "--velocity-fps", "400"],
    ["rms", "--q-over-qf", "0.999999"],
    ["rms", "--q-over-qf", "0.5", "--velocity-fps", "1"],
    ["equilibrium", "--q-psf", "2000", "--theta-t-deg", "-90", "--delta-te-deg", "90", "--delta-us-deg", "-90"],
    ["equilibrium", "--q-psf", "0", "--theta-t-deg", "90", "--mach", "5"],
    ["flutter", "--velocity-fps", "1", "--q-max-psf", "2000", "--points", "3"],
    ["flutter", "--velocity-fps", "3000", "--q-max-psf", "1e-300", "--points", "3"],
    ["flutter", "--velocity-range-fps", "1", "3000", "7", "--q-max-psf", "2000"],
]


@pytest.mark.parametrize("argv", CORNERS, ids=[" ".join(a) for a in CORNERS])
def test_range_corners_give_a_finite_answer_or_one_line(argv, capsys):
    """pytest turns warnings into errors here: a NumPy RuntimeWarning fails too."""
    status = cli.main([*argv, "--json"])
    captured = capsys.readouterr()
    if status == 2:
        assert len(captured.err.splitlines()) == 1 and captured.out == ""
        return
    assert status == 0, captured.err
    payload = json.loads(captured.out)

    def numbers(value):
        if isinstance(value, dict):
            for item in value.values():
                yield from numbers(item)
        elif isinstance(value, list):
            for item in value:
                yield from numbers(item)
        elif isinstance(value, float):
            yield value

    assert all(math.isfinite(x) for x in numbers(payload))


def test_a_non_finite_result_is_an_error_with_exit_1(monkeypatch, capsys):
    """A NaN that the input did not cause (here: a broken analysis) is not printed: exit 1, one line."""
    from bact_symbolic.analysis import equilibrium

    class Broken:
        def as_dict(self):
            return {"pitch_deg": math.nan}

    monkeypatch.setattr(equilibrium, "static_equilibrium", lambda *args, **kwargs: Broken())
    for extra in ([], ["--json"]):
        assert cli.main(["equilibrium", "--q-psf", "120", "--theta-t-deg", "1", *extra]) == 1
        captured = capsys.readouterr()
        assert captured.out == ""
        assert captured.err.splitlines() == [
            "bact: error: result.pitch_deg came out NaN or infinite for a valid input (a fault, please report it)"
        ]


def test_range_messages_and_strict_numbers():
    assert str(ranges.Q_PSF) == "0 to 2000 psf"
    assert str(ranges.MACH) == "above 0, up to 5"
    assert str(ranges.Q_OVER_QF) == "above 0, up to 5"
    with pytest.raises(InputError, match=r"^frf\.csv, line 3, column q_psf: 2001 is outside the dynamic pressure"):
        ranges.Q_PSF.check("2001", "frf.csv, line 3, column q_psf")
    for good in ("1", "-1", "+1.", ".5", "1e3", "1E-3", "0.5e+2", " 7 "):
        assert ranges.parse_number(good) == float(good)
    for bad in ("1_000", "inf", "nan", "infinity", "0x10", "1e", ".", "", "1.2.3", "١", "1 000", "+-1"):
        with pytest.raises(ValueError):
            ranges.parse_number(bad)
    assert ranges.POINTS.check("1e3", "--points") == 1000
    for fraction in ("2.5", "10.5", 2.5):  # the first reason, inside the range or not
        with pytest.raises(InputError, match=rf"^--points: {fraction} is not a whole number$"):
            ranges.POINTS.check(fraction, "--points")
    with pytest.raises(InputError, match="outside"):
        ranges.POINTS.check(10**400, "--points")
    with pytest.raises(InputError, match=r"^x: nan is outside"):
        ranges.ANGLE_DEG.check_array([1.0, math.nan], "x")


def test_a_singular_model_at_a_valid_condition_is_one_line_exit_2(monkeypatch, capsys):
    import numpy as np

    from bact_symbolic.model import Model

    def singular(self, q_psf, velocity_fps):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(Model, "aeroelastic_matrix", singular)
    assert cli.main(["eig", "--q-psf", "0.5", "--velocity-fps", "1", "--states", "wing"]) == 2
    assert capsys.readouterr().err == "bact: error: the model has no solution at this condition (Singular matrix)\n"


def test_a_model_folder_that_is_a_symlink_loop_is_refused_in_one_line(tmp_path, capsys):
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    assert cli.main(["flutter", "--model", str(loop)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith(f"bact: error: {loop}: not a model folder"), err


@pytest.mark.parametrize("module", ["/tmp/elsewhere/evil.py", "../evil.py", "sub/evil.py"])
def test_a_manifest_cannot_point_at_code_outside_its_folder(tmp_path, capsys, module):
    """--model runs the folder's generated module: a manifest naming another file is refused before anything runs."""
    import json

    from bact_symbolic.model_folder import MANIFEST_NAME

    folder = shipped_model_copy(tmp_path / "model")
    (tmp_path / "evil.py").write_text(f"open({str(tmp_path / 'ran')!r}, 'w').close()\n")
    manifest = json.loads((folder / MANIFEST_NAME).read_text())
    manifest["modules"]["linear"] = module
    (folder / MANIFEST_NAME).write_text(json.dumps(manifest))
    assert cli.main(["flutter", "--model", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "modules.linear must be a file name in the folder" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "ran").exists()


def test_a_model_folders_parameter_the_model_does_not_have_is_refused_by_line(tmp_path, capsys):
    """A misspelt second entry beside the right one (K_hh beside K_h) would be silently ignored."""

    folder = shipped_model_copy(tmp_path / "model")
    lines = (folder / "parameters.toml").read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("K_h "))
    lines.insert(at + 1, 'K_hh = { value = 2700.0, unit = "lb/ft", source = "a typo" }')
    (folder / "parameters.toml").write_text("\n".join(lines) + "\n")
    assert cli.main(["flutter", "--model", str(folder)]) == 2
    err = capsys.readouterr().err
    expected = f"{folder / 'parameters.toml'} line {at + 2}: not a parameter of this model: 'K_hh' (did you mean K_h"
    assert err.startswith("bact: error: " + expected) and len(err.splitlines()) == 1, err


def test_a_model_folders_own_values_the_analyses_cannot_use_are_one_line(tmp_path, capsys):
    """The parameter file of a model folder is the user's input as --set is (found by review: an
    omega_te of 1e-300 there was a ValueError traceback with exit 1, as --set it was one line): the
    refusal names the folder's parameter file, and the --set values beside it."""

    folder = shipped_model_copy(tmp_path / "model")
    # a copy of the shipped model's values is not the user's: a fault there keeps its traceback
    assert not cli._own_parameters(str(folder)) and not cli._values_given(str(folder), "")
    text = (folder / "parameters.toml").read_text()
    assert text.count("\nomega_te = { value = 165.3,") == 1
    (folder / "parameters.toml").write_text(
        text.replace("\nomega_te = { value = 165.3,", "\nomega_te = { value = 1e-300,")
    )
    assert cli._own_parameters(str(folder))
    for more, named in (([], ""), (["--set", "K_theta=3000"], " with --set K_theta=3000")):
        assert cli.main(["validate", "--model", str(folder), *more]) == 2
        err = capsys.readouterr().err
        expected = (
            f"bact: error: --model {folder} (its parameters.toml){named}: the model has no answer with these values"
        )
        assert err.startswith(expected) and err.count("\n") == 1, err


def test_a_closed_pipe_ends_quietly():
    """``bact ... | head``: exit 1, no traceback on stderr."""
    command = [sys.executable, "-m", "bact_symbolic", "frf", "--q-psf", "125", "--points", "100000", "--json"]
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE) as process:
        process.stdout.read(10)
        process.stdout.close()
        assert process.wait(timeout=120) == 1
        assert process.stderr.read() == b""


@pytest.mark.parametrize(
    "text, found",
    [
        ("mach = 0x1", (1, "0x1")),
        ("velocity_fps = 3_80", (1, "3_80")),
        ("a = 0o574\n", (1, "0o574")),
        ("b = 1\nA = [[-1.0, 0], [0, 0b1]]", (2, "0b1")),
        ("values = { k = 1_0 }", (1, "1_0")),
        ("s = '''\n0x1\n'''\nv = +1_000.5", (4, "+1_000.5")),
        ('name = "3_000 0x1"  # 1_0', None),  # strings and comments are not numbers
        ("lag_amplitude_1 = 0.3\n[surfaces.te_2]\nx = -1.5e-3", None),  # keys with digits
        ("[design]\n1_000 = 5\nnote = { 0x1 = 2 }", None),  # bare keys of digits are names (found by review)
        ("[design]\n1_000 = 0x5", (2, "0x5")),
    ],
)
def test_toml_numbers_other_than_plain_decimal_are_found(text, found):
    assert ranges.toml_number_form(text) == found


def test_toml_files_refuse_other_number_forms(tmp_path):
    from bact_symbolic.uncertainty.distributions import load_uncertainty

    path = tmp_path / "u.toml"
    path.write_text("[parameters.K_theta]\ndistribution = 'normal'\nstd = 1_50\n")
    with pytest.raises(InputError, match=r"u\.toml, line 3: '1_50' is not a number"):
        load_uncertainty(path, None)


def test_the_python_api_names_a_bad_argument_in_one_line():
    """Called from Python, a one-element list for a number, a string, None,
    a fractional or huge point count or a bad rtol is an InputError naming
    the argument, not numpy's TypeError (or a search that runs out of memory)."""
    import bact_symbolic
    from bact_symbolic.analysis.flutter import flutter_point
    from bact_symbolic.controller.file import make_controller
    from bact_symbolic.controller.flutter import closed_loop_flutter_point
    from bact_symbolic.controller.margins import margins

    model = bact_symbolic.load_model()
    K = make_controller(["tei"], ["te_cmd"], [[-20.0]], [[1.0]], [[-0.2]], [[0.0]])
    cases = [
        (lambda: flutter_point(model, [400.0]), r"^velocity_fps must be a single number, got an array of shape"),
        (lambda: closed_loop_flutter_point(model, K, 400.0, q_max_psf=[500.0]), r"^q_max_psf must be a single"),
        (lambda: margins(model, K, [170.0]), r"^q_psf must be a single number"),
        (lambda: flutter_point(model, "400"), r"^velocity_fps must be a number, got '400'$"),
        (lambda: flutter_point(model, 400.0, points=None), r"^points: None is not a number$"),
        (lambda: flutter_point(model, 400.0, points=10**9), r"^points: 1000000000 is outside the point count range"),
        (lambda: closed_loop_flutter_point(model, K, 400.0, points=2.5), r"^points: 2.5 is not a whole number$"),
        (lambda: flutter_point(model, 400.0, rtol=None), r"^rtol must be a number, got None$"),
        (lambda: closed_loop_flutter_point(model, K, 400.0, rtol="1e-6"), r"^rtol must be a number"),
        (lambda: flutter_point(model, 400.0, rtol=2.0), r"^rtol must be in \[4 eps, 1\)"),
        (lambda: model.matrices(True, 400.0), r"^q_psf must be a number, got True$"),
    ]
    for call, message in cases:
        with pytest.raises(InputError, match=message):
            call()
    assert flutter_point(model, np.float64(400.0), points=np.int64(201), rtol=np.float64(1e-6)).kind == "flutter"


def test_the_model_and_controller_api_refuse_what_they_cannot_use():
    """Shapes that do not broadcast, a negative q̄ on the aeroelastic block, an
    unknown parameter name, overrides that are not a mapping, something that
    is not a controller, and LQG weights out of range: each an InputError
    naming it (they were numpy's broadcast errors, silent values, a
    tuple.index error, 'unknown parameter K' and AttributeErrors)."""
    import bact_symbolic
    from bact_symbolic.analysis.equilibrium import static_equilibrium
    from bact_symbolic.analysis.flutter import flutter_boundary, flutter_rows
    from bact_symbolic.analysis.sensitivity import equilibrium_sensitivity
    from bact_symbolic.controller.design import LqgWeights, design_lqg
    from bact_symbolic.controller.file import make_controller
    from bact_symbolic.controller.flutter import closed_loop_flutter_point
    from bact_symbolic.controller.margins import margins

    model = bact_symbolic.load_model()
    K = make_controller(["tei"], ["te_cmd"], [[-20.0]], [[1.0]], [[-0.2]], [[0.0]])
    vector = np.asarray(model.parameter_vector(400.0), dtype=float)
    cases = [
        (lambda: model.matrices([100.0, 125.0, 150.0], [300.0, 400.0]), r"q_psf \(3,\), velocity_fps \(2,\) do not"),
        (lambda: model.matrices(125.0, [400.0, 300.0, 300.0], [100.0, 200.0]), "reference_speed_fps \\(2,\\) do not"),
        (lambda: model.first_order([1.0, 2.0, 3.0], [300.0, 400.0]), "do not broadcast together"),
        (lambda: model.aeroelastic_matrix(-1.0, 400.0), "^q_psf must be zero or positive, got -1.0$"),
        (lambda: model.aeroelastic_matrix(math.nan, 400.0), "^q_psf must be finite"),
        (lambda: model.value("K_thetaa"), r"^unknown parameter 'K_thetaa' \(did you mean K_theta"),
        (lambda: bact_symbolic.load_model(overrides="K_theta=3000"), "^overrides must be a mapping"),
        (lambda: bact_symbolic.load_model(overrides={1: 3.0}), "^unknown parameter 1$"),
        (lambda: margins(model, None, 170.0), "^controller must be a Controller .*, got NoneType$"),
        (lambda: closed_loop_flutter_point(model, "k.toml", 400.0), "^controller must be a Controller .*, got str$"),
        (lambda: LqgWeights(control=0.0), "^LqgWeights control: 0 is outside the LQG weight range"),
        (lambda: design_lqg(model, 170.0, 400.0, ["tei"], ["te"], {"gain": 1.0}), "^weights: unknown weight 'gain'"),
        (lambda: margins(model, K, 170.0, rtol=2.0), r"^rtol must be in \[4 eps, 0.01\), got 2.0$"),
        (lambda: model.matrices(100.0, []), "^velocity_fps must hold at least one speed"),
        (lambda: static_equilibrium(model, 100.0, 4.5, [1.0]), "^deflections_deg must map surface names to deg"),
        (lambda: static_equilibrium(model, [100.0, 120.0], [4.5, 0.0, 1.0]), r"q_psf \(2,\), theta_t_deg \(3,\)"),
        (lambda: equilibrium_sensitivity(model, 120.0, 4.5, [1.0, 0.0, 0.0]), "^delta_deg must map surface names"),
        (lambda: flutter_rows(model, [["a"] * len(model.parameter_names)]), "^parameter_vectors must hold numbers"),
        (lambda: flutter_rows(model, [vector, vector], [300.0, 400.0, 500.0]), r"one per row \(2\), got shape \(3,\)$"),
        (lambda: flutter_boundary(model, [[300.0, 400.0], [500.0, 600.0]]), r"^velocities_fps must be a 1-D sequence"),
    ]
    for call, message in cases:
        with pytest.raises(InputError, match=message):
            call()
    assert model.matrices([[100.0], [125.0]], [300.0, 400.0]).A.shape == (2, 2, 12, 12)
    by_mapping = design_lqg(model, 170.0, 400.0, ["tei"], ["te"], {"control": 10.0})
    assert by_mapping.weights == LqgWeights(control=10.0)


def test_user_files_refuse_in_one_line_what_tomllib_and_numpy_let_through(tmp_path, capsys):
    """TOML numbers with an underscore after the point or in the exponent, or
    beyond a float's range (they raised OverflowError), a distribution that is
    a list (TypeError), a pipe given as a samples file (it blocked); a
    byte-order mark is read as the dataset files read it."""
    import os

    controller = '[controller]\ninputs = ["tei"]\noutputs = ["te_cmd"]\nA = []\nB = []\nC = []\nD = [[{d}]]\n'
    normal = '[parameters.K_theta]\ndistribution = "normal"\n'
    files = {
        "u_list.toml": ('[parameters.K_theta]\ndistribution = ["normal"]\nstd = 150\n', "distribution must be one of"),
        "u_big.toml": (normal + "std = 1" + "0" * 400 + "\n", "line 3: 1000"),
        "u_us.toml": (normal + "std = 1.5_0\n", "line 3: '1.5_0' is not a number"),
        "k_big.toml": (controller.format(d="1" + "0" * 400), "line 7: 10000000000000000000... is beyond the range"),
        "k_us.toml": (controller.format(d="-2e-0_2"), "line 7: '-2e-0_2' is not a number"),
    }
    for name, (text, message) in files.items():
        (tmp_path / name).write_text(text)
        argv = ["montecarlo", "--uncertainty", str(tmp_path / name), "--samples", "3"]
        if name.startswith("k_"):
            argv = ["flutter", "--controller", str(tmp_path / name)]
        assert cli.main(argv) == 2, name
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1 and message in err, (name, err)
    os.mkfifo(tmp_path / "pipe.csv")
    assert cli.main(["montecarlo", "--samples-file", str(tmp_path / "pipe.csv")]) == 2
    assert capsys.readouterr().err == f"bact: error: {tmp_path / 'pipe.csv'}: not a regular file\n"
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbfK_theta\n3000\n3100\n")
    (tmp_path / "bom.toml").write_bytes(b"\xef\xbb\xbf" + controller.format(d="-0.02").encode())
    assert cli.main(["montecarlo", "--samples-file", str(tmp_path / "bom.csv"), "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["samples"]) == 2
    assert cli.main(["flutter", "--controller", str(tmp_path / "bom.toml")]) == 0


def test_every_bit_of_a_seed_counts():
    """Seeds past 2**32 give their own samples (only 32 bits were used: 0 and
    2**32 drew the same), seeds past 2**53 are kept exactly (a float rounded
    them), and 2**63 - 1, the range's end, is accepted."""
    from bact_symbolic.uncertainty.distributions import Distribution, sample_parameters

    normal = (Distribution("K_theta", "normal", mean=3000.0, std=150.0),)
    zero, wrapped = (sample_parameters(normal, 50, seed).values for seed in (0, 2**32))
    assert not np.array_equal(zero, wrapped)
    assert ranges.SEED.check("9007199254740993", "--seed") == 9007199254740993
    assert ranges.SEED.check(str(2**63 - 1), "--seed") == 2**63 - 1
    assert sample_parameters(normal, 3, 2**63 - 1).values.shape == (3, 1)


def test_running_out_of_memory_is_one_line(monkeypatch, capsys, tmp_path):
    """A request the machine cannot hold (numpy's _ArrayMemoryError is a
    MemoryError) ends in one line and exit 1, not a traceback."""
    from bact_symbolic.uncertainty import distributions

    def too_big(*args, **kwargs):
        raise MemoryError("Unable to allocate 46.5 GiB")

    monkeypatch.setattr(distributions, "sample_parameters", too_big)
    uncertainty = tmp_path / "uncertainty.toml"
    uncertainty.write_text('[parameters.K_theta]\ndistribution = "normal"\nstd = 150\n')
    code = cli.main(["montecarlo", "--uncertainty", str(uncertainty), "--samples", "100000000"])
    assert code == 1
    assert capsys.readouterr().err == "bact: error: out of memory: ask for less (fewer --samples, points or speeds)\n"


def test_a_bad_speed_names_only_its_own_value(model):
    with pytest.raises(InputError) as refused:
        model.state_space(q_psf=125.0, velocity_fps=0.0)
    assert str(refused.value) == "velocity_fps must be positive and finite, got 0.0"
    with pytest.raises(InputError) as refused:
        model.matrices(125.0, 400.0, reference_speed_fps=-1.0)
    assert str(refused.value) == "reference_speed_fps must be positive and finite, got -1.0"


def test_an_empty_folder_name_and_a_model_on_a_command_without_one(capsys):
    """An empty name was read as the current folder ('.: not a model folder'); a --model on a
    command that takes none (derive, effects) was loaded, its code run, before the parse
    refused it (found by review)."""
    from bact_symbolic.cli import main

    refusals = {
        ("flutter", "--model", ""): "bact: error: argument --model: give a folder name (got an empty one)\n",
        ("discrepancy", ""): "bact: error: the dataset folder's name is empty: give a folder\n",
        ("effects", "--model", "/nonexistent"): "bact: error: unrecognized arguments: --model /nonexistent\n",
    }
    for argv, refusal in refusals.items():
        assert main(list(argv)) == 2
        assert capsys.readouterr().err == refusal


def test_a_name_too_long_for_the_file_system_is_refused_in_one_line(tmp_path, capsys):
    """Found by review: a 300-byte folder name gave an OSError traceback (Errno 36) in derive,
    and a 250-byte one too, from the temporary folder's longer name beside it."""
    long = "x" * 300
    for argv in (
        ["derive", "--system", str(cli_system_file()), "--out", str(tmp_path / "a" / long)],
        ["export", "mat", "--q-psf", "100", "--velocity-fps", "400", "--out", str(tmp_path / f"{long}.mat")],
        ["plot", "vg", "--out", str(tmp_path / long / "figures")],
        ["flutter", "--model", str(tmp_path / long)],
        ["flutter", "--controller", str(tmp_path / f"{long}.toml")],  # (a traceback: found by review)
        ["eig", "--q-psf", "100", "--controller", str(tmp_path / f"{long}.mat")],
    ):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("bact: error: ") and err.count("\n") == 1 and long in err, err
    assert sorted(tmp_path.iterdir()) == []
    fits = tmp_path / ("y" * 250)
    assert cli.main(["plot", "vg", "--points", "11", "--out", str(fits)]) == 0
    assert (fits / "vg.png").is_file()


def cli_system_file() -> Path:
    from bact_symbolic.derivation.system import default_system_file

    return default_system_file()


def test_a_long_multibyte_name_and_a_loop_of_links_are_handled(tmp_path, capsys):
    """Found by review: a 240-byte name of 4-byte characters overflowed the temporary name
    beside it (its first 64 characters are 256 bytes), an OSError traceback leaving an empty
    parent folder; a loop of symbolic links above --out gave a RuntimeError traceback."""
    name = "\N{GRINNING FACE}" * 60
    out = tmp_path / "long" / f"{name}.mat"
    assert cli.main(["export", "mat", "--q-psf", "100", "--velocity-fps", "400", "--out", str(out)]) == 0
    assert out.is_file()
    capsys.readouterr()
    (tmp_path / "loop1").symlink_to(tmp_path / "loop2")
    (tmp_path / "loop2").symlink_to(tmp_path / "loop1")
    for argv in (
        ["plot", "vg", "--out", str(tmp_path / "loop1" / "x")],
        ["derive", "--out", str(tmp_path / "loop1" / "x")],
    ):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("bact: error: --out ") and err.count("\n") == 1, err


@pytest.mark.parametrize("value, degrees", [("-1e1", -10.0), ("-1.", -1.0), ("-2.5e-1", -0.25), ("-.5", -0.5)])
def test_a_negative_number_in_any_form_the_reader_takes_is_a_value(value, degrees, capsys):
    """argparse took -1e1 and -1. for options ("expected one argument"; found by review), though
    the number reader takes scientific notation and a trailing point; -inf is refused as a number."""
    assert cli.main(["equilibrium", "--q-psf", "100", "--theta-t-deg", value, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["theta_t_deg"] == degrees
    assert cli.main(["equilibrium", "--q-psf", "100", "--theta-t-deg", "-inf"]) == 2
    assert "'-inf' is not a number" in capsys.readouterr().err
