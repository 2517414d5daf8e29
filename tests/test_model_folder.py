"""A model folder is read only as `bact derive` wrote it: the manifest records
the digest of each file it wrote but the editable parameters.toml, and a file
that differs (edited, or copied from another model) is refused by name; the
manifest's file names stay inside the folder; reading writes nothing there."""

import json
import shutil
import sys

import pytest

import bact_symbolic
from bact_symbolic import cli, model_folder
from bact_symbolic.errors import InputError

FILES = ("manifest.json", "system.toml", "parameters.toml", "bact_linear.py", "bact_sensitivity.py")
FILES += ("bact_nonlinear.py",)


@pytest.fixture
def folder(tmp_path):
    """A copy of the shipped model's folder."""
    shipped = model_folder.default_model_dir()
    for name in FILES:
        shutil.copy(shipped / name, tmp_path / name)
    return tmp_path


def edit(path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert old in text
    path.write_text(text.replace(old, new, 1), encoding="utf-8")


def test_the_copy_reads_as_the_shipped_model(folder):
    assert bact_symbolic.load_model(model_dir=folder).state_names == bact_symbolic.load_model().state_names


def test_an_edited_module_is_refused(folder):
    """Found by review: 1.1 K_theta written into bact_linear.py gave flutter at 176.8 psf, exit 0."""
    edit(folder / "bact_linear.py", "K_theta = params[..., ", "K_theta = 1.1 * params[..., ")
    with pytest.raises(InputError, match=r"bact_linear\.py: changed since `bact derive` wrote this model folder"):
        bact_symbolic.load_model(model_dir=folder)


@pytest.mark.parametrize("name", ["bact_nonlinear.py", "bact_sensitivity.py"])
def test_every_recorded_module_is_checked_when_the_model_loads(folder, name, capsys):
    """Found by review: an edited bact_nonlinear.py was refused by no command, bact_sensitivity.py
    only by sensitivity, though the README says a file that no longer matches is refused."""
    (folder / name).write_text((folder / name).read_text(encoding="utf-8") + "# edited\n", encoding="utf-8")
    assert cli.main(["eig", "--model", str(folder), "--q-psf", "100"]) == 2
    assert f"{name}: changed since `bact derive`" in capsys.readouterr().err
    (folder / name).unlink()  # (absent: only the commands that need it say so)
    assert cli.main(["eig", "--model", str(folder), "--q-psf", "100"]) == 0


def test_a_parameter_file_may_be_edited(folder):
    edit(folder / "parameters.toml", "K_theta = { value = 3000.0", "K_theta = { value = 3300.0")
    assert bact_symbolic.load_model(model_dir=folder).parameters["K_theta"] == 3300.0


def test_an_edited_system_file_is_refused(folder, tmp_path_factory, capsys):
    """Found by review: a system file edited after `bact derive` (its lower spoiler removed) was
    exported to MATLAB as that other system, while every analysis used the folder's modules;
    then the analyses accepted it, unchanged by the edit, and only the export refused it."""
    edit(folder / "system.toml", "[surfaces.ls]", "[surfaces.lx]")
    with pytest.raises(InputError, match=r"system\.toml: changed since `bact derive`"):
        bact_symbolic.load_model(model_dir=folder)
    assert cli.main(["flutter", "--model", str(folder)]) == 2
    assert "system.toml: changed since `bact derive`" in capsys.readouterr().err
    out = tmp_path_factory.mktemp("export") / "m"
    assert cli.main(["export", "matlab", "--model", str(folder), "--out", str(out)]) == 2
    assert "system.toml: changed since `bact derive`" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("value", ["../parameters.toml", "/etc/passwd.toml", ["x"], "params.py"])
def test_the_parameter_file_is_a_file_of_the_folder(folder, value):
    """Found by review: "../other.toml" was read silently, and a list gave a TypeError traceback."""
    manifest = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
    manifest["parameter_file"] = value
    (folder / "manifest.json").write_text(json.dumps(manifest), encoding="utf-8")
    with pytest.raises(InputError, match="parameter_file must be a file name in the folder"):
        bact_symbolic.load_model(model_dir=folder)


def test_reading_a_folder_writes_no_bytecode_into_it(folder, monkeypatch):
    """Found by review: with bytecode writing on (the default outside this machine's
    environment), --model left a __pycache__ that made `bact derive --out` refuse the folder."""
    monkeypatch.setattr(sys, "dont_write_bytecode", False)
    bact_symbolic.load_model(model_dir=folder)
    assert not (folder / "__pycache__").exists()
    assert sys.dont_write_bytecode is False


@pytest.mark.parametrize(("name", "command"), [("equilibrium", "equilibrium"), ("INPUT_REACH", "rms")])
def test_a_module_of_another_version_is_refused_by_the_name_it_lacks(folder, name, command, capsys):
    """Found by review: a module without ``equilibrium`` (or ``INPUT_REACH``), as an earlier
    generator's would be, gave an AttributeError traceback in the command that reads it."""
    manifest = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
    del manifest[model_folder.RECORD_KEY]  # (a folder of an earlier version has no digests either)
    (folder / "manifest.json").write_text(json.dumps(manifest), encoding="utf-8")
    edit(
        folder / "bact_linear.py",
        f"\n{'def ' if name.islower() else ''}{name}",
        f"\n{'def ' if name.islower() else ''}_{name}",
    )
    argv = [command, "--model", str(folder), "--q-psf", "100"] + (
        ["--theta-t-deg", "1"] if command == "equilibrium" else []
    )
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert f"not a generated linear module of this version (no {name})" in err and err.count("\n") == 1, err


def test_a_unit_the_model_does_not_take_is_refused_by_line(folder):
    """Found by review: K_theta's unit edited to "ft lb/deg" was ignored (3000 taken as ft lb/rad)."""
    edit(folder / "parameters.toml", 'unit = "ft lb/rad"', 'unit = "ft lb/deg"')
    line = next(i for i, t in enumerate((folder / "parameters.toml").read_text().splitlines(), 1) if "ft lb/deg" in t)
    with pytest.raises(InputError, match=rf"parameters\.toml line {line}: unit 'ft lb/deg', but the model takes"):
        bact_symbolic.load_model(model_dir=folder)


def test_a_checkout_with_crlf_line_ends_reads_as_written(folder):
    """A folder checked out with CRLF line ends (git on Windows may) is the same content."""
    for name in ("bact_linear.py", "system.toml"):
        path = folder / name
        path.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
    model = bact_symbolic.load_model(model_dir=folder)
    assert model.system_file == folder / "system.toml"


@pytest.mark.parametrize("unit", ["ft*lb/rad", "lb ft/rad", "ft-lb/rad", "ft lb / rad", "FT LB/RAD", "lbf ft/rad"])
def test_a_unit_spelled_another_way_is_the_same_unit(folder, unit):
    """Found by review of the unit check: spellings of ft lb/rad a user might write were refused."""
    edit(folder / "parameters.toml", 'unit = "ft lb/rad"', f'unit = "{unit}"')
    assert bact_symbolic.load_model(model_dir=folder).parameters["K_theta"] == 3000.0


def test_an_entry_without_a_unit_is_in_the_model_unit(folder):
    """Found by review: a line with no unit key was refused as "unit '-'", a unit nobody wrote."""
    text = (folder / "parameters.toml").read_text(encoding="utf-8")
    line = next(t for t in text.splitlines() if t.startswith("K_theta = "))
    edit(folder / "parameters.toml", line, 'K_theta = { value = 3300.0, source = "edited" }')
    model = bact_symbolic.load_model(model_dir=folder)
    assert model.parameters["K_theta"] == 3300.0 and model.parameters.entry("K_theta")[1] == "-"


@pytest.mark.slow
def test_deriving_again_keeps_an_edited_parameter_file(tmp_path, capsys):
    """Found by review: `bact derive` into its own folder again put K_theta back from an edited
    3300 to 3000 without a word (flutter from 176.8 back to 151.2 psf). It refuses now, and
    --force replaces it; a folder whose parameter file is as written is derived again freely."""
    out = tmp_path / "m"
    assert cli.main(["derive", "--out", str(out)]) == 0
    assert cli.main(["derive", "--out", str(out)]) == 0  # (as written: replaced)
    edit(out / "parameters.toml", "K_theta = { value = 3000.0", "K_theta = { value = 3300.0")
    capsys.readouterr()
    assert cli.main(["derive", "--out", str(out)]) == 2
    assert "parameters.toml was edited since `bact derive` wrote it" in capsys.readouterr().err
    assert bact_symbolic.load_model(model_dir=out).parameters["K_theta"] == 3300.0
    assert cli.main(["derive", "--out", str(out), "--force"]) == 0
    assert bact_symbolic.load_model(model_dir=out).parameters["K_theta"] == 3000.0
