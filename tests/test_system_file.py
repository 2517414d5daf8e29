"""The system declaration file refuses, in one line naming the file and the
tables or key (exit 2, no traceback), what the derivation cannot take: names
whose generated symbols collide, and values outside the range ``--set``
enforces. The collisions are found by hand from the naming scheme: surface
``c`` has the rate ``delta_c_dot`` and the acceleration ``delta_c_ddot``;
surface ``dot`` and surface ``ddot`` have the commands ``delta_c_dot`` and
``delta_c_ddot``."""

import json
from dataclasses import replace

import numpy as np
import pytest

import bact_symbolic
from bact_symbolic import cli
from bact_symbolic.derivation import augmentations, bact
from bact_symbolic.derivation.system import SystemFileError, load_system, parse_system


def derive(tmp_path, text: str) -> int:
    """``bact derive --system FILE --out DIR`` on ``text`` (in this process)."""
    path = tmp_path / "system.toml"
    path.write_text(text, encoding="utf-8")
    return cli.main(["derive", "--system", str(path), "--out", str(tmp_path / "model")])


@pytest.mark.parametrize(
    "text, tables, name",
    [
        ("[surfaces.c]\n[surfaces.dot]\n[sensors.a]\n", "[surfaces.c] and [surfaces.dot]", "delta_c_dot"),
        ("[surfaces.ddot]\n[surfaces.c]\n[sensors.a]\n", "[surfaces.ddot] and [surfaces.c]", "delta_c_ddot"),
    ],
)
def test_surface_names_whose_symbols_collide_are_refused(tmp_path, capsys, text, tables, name):
    assert derive(tmp_path, text) == 2
    err = capsys.readouterr().err
    path = tmp_path / "system.toml"
    assert err == f"bact: error: {path}: {tables} both give the name {name!r} (rename one)\n"
    assert not (tmp_path / "model").exists()


def test_ordinary_names_still_derive(tmp_path, capsys):
    # c alone, and beside a surface whose command is delta_c_dots, not a rate of c
    assert derive(tmp_path, "[surfaces.c]\n[surfaces.dots]\n[sensors.a]\n[sensors.dot]\n") == 0
    manifest = json.loads((tmp_path / "model" / "manifest.json").read_text())
    assert {"delta_c", "delta_c_dot", "delta_dots", "delta_dots_dot"} <= set(manifest["states"])
    for name in ("c", "dot", "ddot", "cdot"):
        parse_system(f"[surfaces.{name}]\n[sensors.a]\n")  # one such surface alone is no clash


def test_the_shipped_system_with_every_augmentation_has_unique_names():
    every = [augmentations.spec(name) for name in augmentations.REGISTRY]
    system = load_system().with_augmentations(*every)
    assert bact.name_clash(system) is None
    names = bact.declared_names(system)
    assert len(names) == len(set(names)) and "delta_te_dot" in names and "mode_phi_h_inboard" in names


def test_a_name_the_derivation_declares_itself_is_named():
    # (the file refuses the reserved name first; built directly, zeta_theta would be declared twice)
    theta = replace(load_system().surfaces[0], name="theta")
    system = replace(parse_system("[surfaces.te]\n[sensors.a]\n"), surfaces=(theta,))
    assert bact.name_clash(system) == "[surfaces.theta]: symbol 'zeta_theta' declared twice"


@pytest.mark.parametrize("value", ["2e6", "-1.5e6", "1000001"])
def test_a_value_outside_the_set_range_is_refused(tmp_path, capsys, value):
    assert derive(tmp_path, f"[surfaces.te]\n[sensors.a]\nvalues = {{ d = {value} }}\n") == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and f"{tmp_path / 'system.toml'}: [sensors.a] values.d: " in err
    assert "outside the parameter value range -1e+06 to 1e+06" in err


def test_a_value_that_must_be_positive_is_refused_by_its_key_before_the_folder_is_written(tmp_path, capsys):
    """An actuator's omega of -5: derive wrote the folder, and every command then refused it,
    naming a line of the generated parameters.toml rather than the system file's key."""
    assert derive(tmp_path, "[surfaces.te]\nvalues = { omega = -5 }\n[sensors.a]\n") == 2
    err = capsys.readouterr().err
    where = tmp_path / "system.toml"
    assert err == f"bact: error: {where}: [surfaces.te] values.omega: omega_te must be positive, got -5\n"
    assert not (tmp_path / "model").exists()


def test_values_at_the_ends_of_the_range_are_kept():
    system = parse_system("[surfaces.te]\nvalues = { k = -1e6 }\n[sensors.a]\nvalues = { d = 1e6 }\n")
    assert system.parameter_values() == {"k_te": -1e6, "d_a": 1e6}
    with pytest.raises(SystemFileError, match=r"^f\.toml: \[surfaces\.te\] values\.omega: 3e\+06 is outside"):
        parse_system("[surfaces.te]\nvalues = { omega = 3e6 }\n[sensors.a]\n", "f.toml")


def test_text_with_a_line_break_is_refused(tmp_path, capsys):
    """A label is written into comments of the generated MATLAB code: a line
    break there would end the comment and run the rest as code."""
    text = '[surfaces.te]\nabbreviation = "T\\nE = 1; error(\\"x\\")"\n[sensors.a]\n'
    assert derive(tmp_path, text) == 2
    err = capsys.readouterr().err
    assert "[surfaces.te] abbreviation must be one line of text" in err and err.count("\n") == 1
    assert not (tmp_path / "model").exists()


def test_a_title_with_backslashes_and_quotes_derives_and_imports(tmp_path, capsys):
    import importlib.util
    import warnings

    text = "[system]\nname = 'q\"x'\ntitle = 'Wing \"\"\" \\N{x} \\u12 \\ y'\n"
    text += "[surfaces.te]\n[sensors.a]\nvalues = { d = 0.1 }\n"
    assert derive(tmp_path, text) == 0
    spec = importlib.util.spec_from_file_location("titled", tmp_path / "model" / "bact_linear.py")
    module = importlib.util.module_from_spec(spec)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        spec.loader.exec_module(module)
    assert module.SYSTEM_NAME == 'q"x'
    assert 'System q"x: Wing """ \\N{x} \\u12 \\ y.' in module.__doc__


def test_check_of_a_model_folder_uses_its_own_system(tmp_path, capsys):
    """`bact derive --check --out DIR` compares DIR with the system it was
    derived from, and a drift names a remedy that derives that system again."""
    text = "[surfaces.flap]\n[sensors.a]\nvalues = { d = 0.1 }\n"
    assert derive(tmp_path, text) == 0
    model = tmp_path / "model"
    assert cli.main(["derive", "--check", "--out", str(model)]) == 0
    # its parameters.toml may be edited (found by review: an edit was drift, and the remedy overwrote it)
    with (model / "parameters.toml").open("a") as file:
        file.write("# edited\n")
    assert cli.main(["derive", "--check", "--out", str(model)]) == 0
    with (model / "bact_linear.py").open("a") as file:
        file.write("# edited\n")
    capsys.readouterr()
    assert cli.main(["derive", "--check", "--out", str(model)]) == 1
    out, err = capsys.readouterr()
    assert f"--system SYSTEM.toml --out {model}" in err and f"cp {model / 'system.toml'} SYSTEM.toml" in err
    assert "--- folder/bact_linear.py" in out and "+++ derived/bact_linear.py" in out
    assert "it writes parameters.toml anew: copy it aside first" in err  # (the remedy replaces the edit)


def test_a_system_file_may_start_with_a_byte_order_mark(tmp_path):
    """As controller, uncertainty and dataset files may (it was 'Invalid statement at line 1, column 1')."""
    from bact_symbolic.derivation.system import default_system_file

    marked = tmp_path / "marked.toml"
    marked.write_bytes(b"\xef\xbb\xbf" + default_system_file().read_bytes())
    assert load_system(marked) == load_system()


def test_validate_on_a_model_without_a_spoiler_keeps_the_flap_rows(tmp_path, capsys, paper_parameters):
    """A te-only system lacks the upper spoiler of Figs 6-7: its TE peak rows are still computed (all
    the frequency-response rows were dropped), the US rows say what is missing. The TE→TEI peak at
    125 psf, 400 fps is the hand model's (tests/hand_reference.py on a 0.001 Hz grid)."""
    import numpy as np

    import hand_reference

    A, B, C, D = hand_reference.state_space(paper_parameters, 125.0, 400.0)
    f = np.arange(0.5, 12.0, 0.001)
    te, tei = hand_reference.SURFACES.index("te"), hand_reference.SENSORS.index("tei")
    response = [C[tei] @ np.linalg.solve(2j * np.pi * x * np.eye(A.shape[0]) - A, B[:, te]) + D[tei, te] for x in f]
    magnitude = np.abs(response)
    inner = np.arange(1, f.size - 1)
    peaks = f[inner[(magnitude[inner] > magnitude[inner - 1]) & (magnitude[inner] >= magnitude[inner + 1])]]
    assert derive(tmp_path, "[surfaces.te]\n[sensors.tei]\n") == 0
    capsys.readouterr()
    cli.main(["validate", "--model", str(tmp_path / "model"), "--json"])
    rows = {row["key"]: row for row in json.loads(capsys.readouterr().out)["rows"]}
    near = peaks[np.argmin(np.abs(peaks - 3.5))]  # the paper's "peak near 3.5 hertz"
    assert rows["frf.te.peak_frequency_hz"]["ours"] == pytest.approx(near, abs=0.002)
    assert rows["frf.te.largest_peak_frequency_hz"]["ours"] == pytest.approx(f[np.argmax(magnitude)], abs=0.002)
    assert rows["frf.us.peak_frequency_hz"]["ours"] is None and "no us" in rows["frf.us.peak_frequency_hz"]["note"]


def test_generated_modules_of_another_system_describe_it(tmp_path, capsys):
    """A one-surface system with a structural mode: its modules name the system (not "BACT"), count
    two rigid bodies (not four), give the mode's coordinate a unit, and say how to generate again."""
    text = "[system]\nname = 'solo'\ntitle = 'One flap'\n[surfaces.flap]\n[sensors.a]\nvalues = { d = 0.1 }\n"
    text += "[augmentations.structural_mode]\n"
    assert derive(tmp_path, text) == 0
    linear = (tmp_path / "model" / "bact_linear.py").read_text()
    nonlinear = (tmp_path / "model" / "bact_nonlinear.py").read_text()
    assert '"""Linear model of the system solo augmented with' in linear and "BACT model" not in linear
    assert "of the two\nrigid bodies" in nonlinear and "(h, theta, xi) (ft, rad, ft)" in nonlinear
    assert "`bact derive --system FILE --out DIR`" in linear.splitlines()[3]


def test_derive_prints_its_out_as_given(tmp_path, monkeypatch, capsys):
    """As export and plot print theirs (found by review: derive printed absolute paths)."""
    monkeypatch.chdir(tmp_path)
    assert cli.main(["derive", "--out", "given"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines and all(line.startswith("wrote given/") for line in lines), lines


def test_an_option_of_an_augmentation_that_takes_none_says_so(tmp_path, capsys):
    """Found by review: "unknown key 'foo' (known: )"."""
    assert derive(tmp_path, "[surfaces.te]\n[sensors.tei]\n[augmentations]\nstructural_mode = { foo = 1 }\n") == 2
    err = capsys.readouterr().err
    assert err.rstrip().endswith("[augmentations] structural_mode: unknown key 'foo' (it takes none)"), err


def test_a_sensor_may_not_take_the_structural_modes_name(tmp_path, capsys):
    """Found by review: a sensor "xi" beside the structural mode gave an output xi (g) beside the
    coordinate and state xi (ft); xi is reserved as h and theta are."""
    assert derive(tmp_path, "[surfaces.te]\n[sensors.xi]\n[augmentations]\nstructural_mode = {}\n") == 2
    err = capsys.readouterr().err
    assert "[sensors.xi] 'xi' is reserved" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "model").exists()


def test_derive_names_the_parameters_no_one_gives(tmp_path, capsys):
    """Found by review: a sensor without a station derived silently; only the first command to
    load the folder said that d_mid has no value."""
    assert derive(tmp_path, "[surfaces.te]\n[sensors.lei]\n[sensors.mid]\n") == 0
    err = capsys.readouterr().err
    assert err.startswith("note: model parameter(s) without a value: d_mid") and "parameters.toml" in err
    (tmp_path / "again").mkdir()
    assert derive(tmp_path / "again", "[surfaces.te]\n[sensors.lei]\n") == 0
    assert capsys.readouterr().err == ""


def test_the_system_files_abbreviations_are_the_short_names_everywhere(tmp_path, capsys):
    """A surface's and a sensor's ``abbreviation`` ("FLP", "ACC1") was used by equilibrium and
    ignored by frf's header, the Bode legend and sensitivity --equilibrium, which printed the
    names in upper case (found by review)."""
    from bact_symbolic.analysis import plots
    from bact_symbolic.analysis.frequency import frequency_response
    from bact_symbolic.analysis.turbulence import turbulence_psd
    from bact_symbolic.discrepancy.effects import REGISTRY

    text = (
        '[system]\nname = "short"\n[surfaces.te]\nabbreviation = "FLP"\nlabel = "my flap"\n'
        '[sensors.tei]\nabbreviation = "ACC1"\nvalues = { d = 0.5 }\n'
    )
    assert derive(tmp_path, text) == 0
    model_dir = str(tmp_path / "model")
    capsys.readouterr()
    for argv, first in (
        (["frf", "--q-psf", "100", "--input", "te", "--output", "tei"], "ACC1 due to FLP command at 100 psf"),
        (["frf", "--q-psf", "100", "--input", "te", "--output", "pitch"], "PITCH due to FLP command at 100 psf"),
        (["sensitivity", "--equilibrium", "--q-psf", "100", "--theta-t-deg", "1"], "static pitch"),
    ):
        assert cli.main([*argv, "--model", model_dir]) == 0
        line = capsys.readouterr().out.splitlines()[0]
        assert line.startswith(first) and "TE" not in line.replace("THETA", ""), line
    model = bact_symbolic.load_model(model_dir=model_dir)
    response = frequency_response(model, 100.0, 400.0, [1.0, 2.0], "te", "tei")
    figure = plots.bode_figure(response)
    assert [t.get_text() for t in figure.axes[0].get_legend().get_texts()] == ["ACC1 due to FLP"]
    psd = turbulence_psd(model, 100.0, 400.0, np.array([1.0, 2.0]))
    legend = [t.get_text() for t in plots.psd_figure(psd).axes[0].get_legend().get_texts()]
    assert legend[0].startswith("ACC1, ") and all("TEI" not in text for text in legend), legend
    said = REGISTRY["sensor_location"].text(model, {"sensor": "tei"}, {"d_ft": 0.6}, {"d_ft": 0.01})
    assert said.startswith("The ACC1 accelerometer sits"), said
