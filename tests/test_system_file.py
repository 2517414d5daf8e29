"""The system declaration file refuses, in one line naming the file and the
tables or key (exit 2, no traceback), what the derivation cannot take: names
whose generated symbols collide, and values outside the range ``--set``
enforces. The collisions are found by hand from the naming scheme: surface
``c`` has the rate ``delta_c_dot`` and the acceleration ``delta_c_ddot``;
surface ``dot`` and surface ``ddot`` have the commands ``delta_c_dot`` and
``delta_c_ddot``."""

import json
from dataclasses import replace

import pytest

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


def test_values_at_the_ends_of_the_range_are_kept():
    system = parse_system("[surfaces.te]\nvalues = { k = -1e6 }\n[sensors.a]\nvalues = { d = 1e6 }\n")
    assert system.parameter_values() == {"k_te": -1e6, "d_a": 1e6}
    with pytest.raises(SystemFileError, match=r"^f\.toml: \[surfaces\.te\] values\.omega: 3e\+06 is outside"):
        parse_system("[surfaces.te]\nvalues = { omega = 3e6 }\n[sensors.a]\n", "f.toml")
