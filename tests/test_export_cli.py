"""``bact export mat`` and ``bact export matlab``: the .mat file read back
with scipy (layout, names, parameters, eigenvalues against the Python model
and the hand-coded one), the MATLAB folder against the committed one, and
every bad input as one line with exit status 2."""

import json

import numpy as np
import pytest
import scipy.io

import hand_reference
from bact_symbolic import cli
from bact_symbolic.derivation import generate

Q_PSF = (0.0, 80.0, 125.0, 150.0)


def _strings(cell: np.ndarray) -> list[str]:
    """A column cell array of strings as loaded by scipy (each a 1-element array, '' empty)."""
    return [str(item[0]) if item.size else "" for item in cell[:, 0]]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    path = tmp_path_factory.mktemp("mat") / "bact.mat"
    status = cli.main(["export", "mat", "--q-psf", "0,80", "125", "150", "--velocity-fps", "400", "--out", str(path)])
    assert status == 0
    return scipy.io.loadmat(path)


def test_mat_out_replaces_only_an_earlier_export(tmp_path, capsys):
    args = ["export", "mat", "--q-psf", "100", "--velocity-fps", "400", "--out"]
    other = tmp_path / "theirs.mat"
    scipy.io.savemat(other, {"x": np.ones(3)})
    before = other.read_bytes()
    assert cli.main([*args, str(other)]) == 2
    err = capsys.readouterr().err
    assert "is not an earlier output of `bact export mat`" in err and len(err.splitlines()) == 1, err
    assert other.read_bytes() == before
    assert cli.main([*args, str(tmp_path / "ours.mat")]) == 0
    assert cli.main([*args, str(tmp_path / "ours.mat")]) == 0  # its own earlier file
    assert cli.main([*args, str(other), "--force"]) == 0 and "A" in scipy.io.loadmat(other)


def test_a_users_mat_file_with_the_same_variables_is_not_taken_for_an_export(tmp_path, capsys):
    """Only the file's ``generator`` variable marks an earlier export: a user's file holding
    ``A``, ``state_names`` and ``parameters`` beside results of their own was replaced
    without --force (found by review)."""
    theirs = tmp_path / "mywork.mat"
    scipy.io.savemat(theirs, {"A": np.eye(2), "state_names": ["x"], "parameters": {"m": 1.0}, "my_results": 7.0})
    before = theirs.read_bytes()
    args = ["export", "mat", "--q-psf", "100", "--velocity-fps", "400", "--out", str(theirs)]
    assert cli.main(args) == 2
    assert "is not an earlier output of `bact export mat`" in capsys.readouterr().err
    assert theirs.read_bytes() == before
    ours = tmp_path / "ours.mat"
    assert cli.main([*args[:-1], str(ours)]) == 0
    assert str(scipy.io.loadmat(ours)["generator"][0]) == "bact export mat"


def test_a_name_too_long_for_matlab_is_one_line_and_nothing_written(tmp_path, capsys):
    """A sensor name of 70 characters makes d_<name> longer than MATLAB's 63: both exports
    name it (each was a traceback: CodegenError, and savemat's ValueError)."""
    long = "b" * 70
    system = tmp_path / "long.toml"
    system.write_text(
        '[system]\nname = "longsensor"\ntitle = "a sensor with a long name"\n\n'
        "[surfaces.te]\nlabel = 'flap'\nabbreviation = 'TE'\nlatex = 'TE'\n\n"
        f"[sensors.{long}]\nlabel = 'long'\nabbreviation = 'L'\nlatex = 'L'\nside = 'inboard'\n"
        "values = { d = 0.5 }\n"
    )
    model = tmp_path / "model"
    assert cli.main(["derive", "--system", str(system), "--out", str(model)]) == 0
    capsys.readouterr()
    for argv, out in (
        (["matlab"], tmp_path / "matlab"),
        (["mat", "--q-psf", "100", "--velocity-fps", "400"], tmp_path / "long.mat"),
    ):
        assert cli.main(["export", *argv, "--model", str(model), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"bact: error: --model {model}: parameter 'd_{long}'") and err.count("\n") == 1, err
        assert not out.exists()


def test_matlab_files_name_the_system_they_were_derived_from(tmp_path, capsys):
    """Exported from a model folder of another system file, every file's header said only
    "from derivation/bact.py", as for the shipped system (found by review): it names the system."""
    system = tmp_path / "one-sensor.toml"
    system.write_text(
        '[system]\nname = "onesensor"\ntitle = "a flap and one accelerometer"\n\n'
        "[surfaces.te]\nlabel = 'flap'\nabbreviation = 'TE'\nlatex = 'TE'\n\n"
        "[sensors.tip]\nlabel = 'tip'\nabbreviation = 'T'\nlatex = 'T'\nside = 'inboard'\n"
        "values = { d = 0.5 }\n"
    )
    model, out = tmp_path / "model", tmp_path / "matlab"
    assert cli.main(["derive", "--system", str(system), "--out", str(model)]) == 0
    assert cli.main(["export", "matlab", "--model", str(model), "--out", str(out)]) == 0
    capsys.readouterr()
    for path in sorted(out.glob("*.m")):
        assert "% for the system onesensor: a flap and one accelerometer.\n" in path.read_text(), path.name


def test_mat_layout_is_that_of_ss_arrays(exported, model):
    n, m, p, k = len(model.state_names), len(model.input_names), len(model.output_names), len(Q_PSF)
    assert exported["A"].shape == (n, n, k) and exported["B"].shape == (n, m, k)
    assert exported["C"].shape == (p, n, k) and exported["D"].shape == (p, m, k)
    assert exported["q_psf"].shape == (k, 1) and list(exported["q_psf"][:, 0]) == list(Q_PSF)
    assert exported["velocity_fps"].item() == 400.0
    for index, q in enumerate(Q_PSF):
        expected = model.matrices(q, 400.0)
        for name in "ABCD":
            np.testing.assert_array_equal(exported[name][:, :, index], getattr(expected, name))


def test_mat_names_and_units(exported, model):
    assert _strings(exported["state_names"]) == list(model.state_names)
    assert _strings(exported["input_names"]) == list(model.input_names)
    assert _strings(exported["output_names"]) == list(model.output_names)
    assert _strings(exported["output_units"]) == [model.output_units[name] for name in model.output_names]
    assert exported["state_names"].dtype == object and exported["state_names"].shape == (len(model.state_names), 1)


def test_mat_parameters_struct(exported, model, paper_parameters):
    parameters = exported["parameters"]
    assert parameters.shape == (1, 1) and list(parameters.dtype.names) == list(model.parameter_names)
    values = {name: parameters[name][0, 0].item() for name in parameters.dtype.names}
    assert values == pytest.approx(
        paper_parameters, rel=1e-15
    )  # Tables 1-5, 400 fps column of Table 4 (l = -0.175 c rounds)
    units = exported["parameter_units"]
    assert units["K_theta"][0, 0].item() == "ft lb/rad"


def test_mat_eigenvalues(exported, model, paper_parameters):
    """Eigenvalues of the exported A: those of the Python model, and of the hand model."""
    for index, q in enumerate(Q_PSF):
        found = np.sort_complex(np.linalg.eigvals(exported["A"][:, :, index]))
        np.testing.assert_array_equal(found, np.sort_complex(np.linalg.eigvals(model.matrices(q, 400.0).A)))
        hand = np.sort_complex(np.linalg.eigvals(hand_reference.state_space(paper_parameters, q, 400.0)[0]))
        # the Eq 24 double pole (defective) scatters by ~sqrt(eps) |lambda| in any computation
        np.testing.assert_allclose(found, hand, rtol=1e-6)
        simple = np.abs(hand.real + 180.0) > 10.0
        np.testing.assert_allclose(found[simple], hand[simple], rtol=1e-9)


def test_mat_json(tmp_path, capsys):
    path = tmp_path / "one.mat"
    assert cli.main(["export", "mat", "--q-psf", "100", "--velocity-fps", "300", "--out", str(path), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload == {"format": "mat", "files": [str(path)], "q_psf": [100.0], "velocity_fps": 300.0}
    assert scipy.io.loadmat(path)["A"].shape[2:] in ((), (1,))


def test_mat_at_a_condition_past_the_mass_singularity_says_so(tmp_path, capsys, paper_parameters):
    """At 1 fps the apparent mass cancels the structural mass at q = rho U^2/2 of about 0.52 psf
    (hand: det(M_s - M_a) of Eq 18 changes sign below 100 psf): the export is written, as the
    matrices are asked for, with the note the other commands give (it said nothing)."""
    masses = [hand_reference.eq18(paper_parameters, q, 1.0) for q in (0.0, 100.0)]
    determinants = [np.linalg.det(e["M_s"] - e["M_a"]) for e in masses]
    assert determinants[0] * determinants[1] < 0  # (the hand model's singularity lies between)
    path = tmp_path / "past.mat"
    assert cli.main(["export", "mat", "--q-psf", "0,100", "--velocity-fps", "1", "--out", str(path), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["note"].startswith("the model is not valid at 100 psf, 1 fps: ") and path.exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["mat", "--velocity-fps", "400"], "--q-psf is required"),
        (["mat", "--q-psf", "100,x", "--velocity-fps", "400"], "--q-psf: 'x' is not a number"),
        (["mat", "--q-psf", "-5", "--velocity-fps", "400"], "--q-psf: -5 is outside the dynamic pressure range"),
        (["mat", "--q-psf", "nan", "--velocity-fps", "400"], "--q-psf: 'nan' is not a number"),
        (["mat", "--q-psf", "100"], "--velocity-fps is required"),
        (["mat", "--q-psf", "100", "--velocity-fps", "0"], "--velocity-fps: 0 is outside the speed range"),
        (["matlab", "--q-psf", "100"], "--q-psf belongs to `bact export mat`"),
        (["matlab", "--velocity-fps", "400"], "--velocity-fps belongs to `bact export mat`"),
        (["fortran"], "invalid choice: 'fortran'"),
        # values that leave the model no finite answer, or that it refuses: an error, no file
        (["mat", "--q-psf", "100", "--velocity-fps", "400", "--set", "gamma_p=0"], "--set gamma_p=0: parameter gamma"),
        (["mat", "--q-psf", "100", "--velocity-fps", "400", "--set", "g=0"], "--set g=0: the model has no finite"),
        # V_ref is the chosen Table 4 column's reference speed (the exported functions take it from the table)
        (["matlab", "--set", "V_ref=300"], "--set V_ref=300: V_ref is the reference speed of the Table 4 column"),
        (["mat", "--q-psf", "100", "--velocity-fps", "400", "--set", "V_ref=100"], "--set V_ref=100: V_ref is"),
        (["mat", "--q-psf", "100", "--velocity-fps", "400", "--set", "K_thetaa=1"], "--set K_thetaa=1: unknown"),
    ],
)
def test_bad_input_is_one_line_and_status_2(tmp_path, capsys, argv, message):
    out = tmp_path / ("bact.mat" if argv[0] == "mat" else "matlab")
    assert cli.main(["export", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bact: error: ") and message in err and err.count("\n") == 1, err
    assert not out.exists()


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("bact.txt", "the file name must end in .mat"),
        ("file/bact.mat", "/file is not a folder"),
        ("folder.mat", "is a folder; give a file name ending in .mat"),
        ("/proc/bact.mat", "--out /proc/bact.mat: cannot write in /proc"),
    ],
)
def test_bad_mat_path(tmp_path, capsys, name, message):
    """Refused before any work: the name, a parent that is a file, a folder, a place that cannot be written."""
    out = tmp_path / name
    if name == "folder.mat":
        out.mkdir()
    if name == "file/bact.mat":
        (tmp_path / "file").write_text("")
    before = sorted(tmp_path.rglob("*"))
    assert cli.main(["export", "mat", "--q-psf", "100", "--velocity-fps", "400", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert sorted(tmp_path.rglob("*")) == before, "nothing written"


def test_mat_file_is_written_whole_with_the_usual_permissions(tmp_path, capsys):
    out = tmp_path / "new" / "folder" / "bact.mat"  # missing folders are created, as for --out DIR
    assert cli.main(["export", "mat", "--q-psf", "100", "--velocity-fps", "400", "--out", str(out)]) == 0
    assert out.stat().st_mode & 0o777 == 0o644
    assert sorted(p.name for p in out.parent.iterdir()) == ["bact.mat"]  # no temporary left beside it


def test_matlab_out_must_be_a_folder(tmp_path, capsys):
    path = tmp_path / "file"
    path.write_text("x")
    assert cli.main(["export", "matlab", "--out", str(path)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err


@pytest.mark.slow
def test_export_matlab_writes_the_committed_functions(tmp_path, capsys):
    """The paper's model through the CLI: the files of generated/matlab, byte for byte."""
    out = tmp_path / "matlab"
    assert cli.main(["export", "matlab", "--out", str(out), "--json"]) == 0
    written = json.loads(capsys.readouterr().out)["files"]
    committed = generate.default_output_dir() / generate.MATLAB_FOLDER
    assert sorted(written) == sorted(str(out / p.name) for p in committed.glob("*.m"))
    for path in committed.glob("*.m"):
        assert (out / path.name).read_bytes() == path.read_bytes(), path.name


def test_a_singular_mass_at_one_condition_is_refused_naming_it(tmp_path, paper_parameters, capsys):
    """Found by review: at the apparent-mass singularity (40 fps) the .mat was written with
    |A| = 1e20 where bact_state_space.m refuses (rcond < eps); with two conditions the error
    did not say which. Reference: the singular q̄ of the hand mass matrix (Eq 18)."""
    from scipy.optimize import brentq

    def determinant(q):
        e = hand_reference.eq18(paper_parameters, q, 40.0)
        return np.linalg.det(e["M_s"] - e["M_a"])

    singular = brentq(determinant, 100.0, 1500.0, xtol=1e-13, rtol=1e-15)
    out = tmp_path / "sing.mat"
    argv = ["export", "mat", "--q-psf", f"100,{singular!r}", "--velocity-fps", "40", "--out", str(out)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert f"--q-psf: the mass matrix is singular at q_psf = {singular:g}, 40 fps" in err and err.count("\n") == 1, err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_both_exports_print_their_output_as_given(tmp_path, monkeypatch, capsys):
    """Found by review: export mat printed an absolute path where export matlab printed --out as given."""
    monkeypatch.chdir(tmp_path)
    assert cli.main(["export", "mat", "--q-psf", "100", "--velocity-fps", "400", "--out", "rel.mat"]) == 0
    assert capsys.readouterr().out == "wrote rel.mat\n"
    assert (tmp_path / "rel.mat").is_file()
