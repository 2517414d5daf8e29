"""Tables 1-5 from TOML: values, overrides checked against the model's names, refused files."""

import re

import pytest

from bact_symbolic import load_model, load_parameters
from bact_symbolic.errors import InputError
from bact_symbolic.generated import bact_linear
from bact_symbolic.parameters import ParameterError, default_parameter_file


def test_paper_values():
    p = load_parameters()
    assert (p["m"], p["I_theta"], p["K_h"], p["K_theta"]) == (6.08, 2.80, 2686.0, 3000.0)
    assert p["l_ref"] == pytest.approx(-0.175 * 1.33)
    assert p.turbulence_row(380.0).reference_speed_fps == 400.0
    assert p.turbulence_row(140.0).reference_speed_fps == 100.0


def test_every_generated_parameter_has_a_value():
    names = set(load_parameters().names()) | {"alpha_t", "beta_p", "gamma_p", "L_t", "V_ref"}
    assert set(bact_linear.PARAMETER_NAMES) == names


def test_override_changes_the_model():
    base = load_model()
    changed = load_model(overrides={"C_Mdelta_te": -0.12})
    assert changed.parameters["C_Mdelta_te"] == -0.12
    assert changed.parameters.overridden == {"C_Mdelta_te"}
    assert (changed.matrices(120.0, 400.0).A != base.matrices(120.0, 400.0).A).any()


def test_unknown_override_suggests():
    with pytest.raises(InputError, match=r"unknown parameter 'C_Mdelta_TE' .*C_Mdelta_te"):
        load_model(overrides={"C_Mdelta_TE": 1.0})
    with pytest.raises(InputError, match=r"unknown parameter 'zeta_hh' .*zeta_h"):
        load_model().with_parameters(zeta_hh=0.1)


def test_the_reference_speed_cannot_be_set():
    """V_ref is the Table 4 column's own: set alone, the filter would mix one column's
    values with another speed while the output said "Table 4 at V_ref" (found by review)."""
    for make in (lambda: load_model(overrides={"V_ref": 100.0}), lambda: load_model().with_parameters(V_ref=100.0)):
        with pytest.raises(InputError, match="V_ref is the reference speed of the Table 4 column"):
            make()


def test_non_finite_override():
    with pytest.raises(ParameterError, match="K_h must be finite"):
        load_parameters(overrides={"K_h": float("nan")})


def test_refused_files(tmp_path):
    good = default_parameter_file().read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(good.replace("K_h = { value = 2686.0", "K_hh = { value = 2686.0"))
    with pytest.raises(InputError, match=r"without a value: K_h \(give them with --set"):
        load_model(parameter_file=bad)
    bad.write_text("[structure\n")
    with pytest.raises(ParameterError, match=r"bad\.toml"):
        load_parameters(bad)
    with pytest.raises(ParameterError, match="no such parameter file"):
        load_parameters(tmp_path / "missing.toml")


@pytest.mark.parametrize(
    "q, U, match", [(-1.0, 400.0, "q_psf"), (100.0, 0.0, "velocity_fps"), (float("nan"), 400.0, "q_psf")]
)
def test_bad_conditions(q, U, match):
    with pytest.raises(InputError, match=match):
        load_model().matrices(q, U)


def test_numpy_numbers_are_numbers_and_speeds_give_rows():
    """numpy scalars and 0-d arrays are accepted as override values (a value
    from np.arange is one); parameter_vector gives one row per speed whatever
    the values (two speeds sharing a Table 4 column gave one vector)."""
    import numpy as np

    model = load_model()
    reference = model.with_parameters(K_theta=3300.0).parameter_vector(400.0)
    for value in (np.int64(3300), np.float32(3300), np.array(3300.0)):
        np.testing.assert_array_equal(model.with_parameters(K_theta=value).parameter_vector(400.0), reference)
        np.testing.assert_array_equal(load_model(overrides={"K_theta": value}).parameter_vector(400.0), reference)
    with pytest.raises(InputError, match="must be a number"):
        model.with_parameters(K_theta=np.array([3300.0]))
    for speeds in ([400.0, 450.0], [100.0, 400.0]):
        rows = model.parameter_vector(speeds)
        assert rows.shape == (2, len(model.parameter_names))
        np.testing.assert_array_equal(rows[1], model.parameter_vector(speeds[1]))
    assert model.parameter_vector(np.full((2, 3), 400.0)).shape == (2, 3, len(model.parameter_names))


def test_a_parameter_file_value_is_held_to_the_set_range(tmp_path):
    """A model folder's parameters.toml took m = 1e300, which --set refuses (the flutter search then
    named the static divergence a mass singularity): the file is refused, naming the entry."""
    good = default_parameter_file().read_text()
    bad = tmp_path / "parameters.toml"
    bad.write_text(good.replace("m = { value = 6.08", "m = { value = 1e300"))
    with pytest.raises(ParameterError, match=r"parameters\.toml: \[[a-z_]+\] m: 1e\+300 is outside the parameter"):
        load_parameters(bad)


def test_a_parameter_file_value_may_be_a_plain_number_in_the_models_unit(tmp_path):
    """Found by a README walk-through: "a value is a number in the model's unit", yet
    ``K_theta = 3300`` was refused as not a table; a plain number is the value, without a unit.
    A string or a boolean is still refused by name."""
    good = default_parameter_file().read_text()
    line = next(line for line in good.splitlines() if line.startswith("K_theta = {"))
    plain = tmp_path / "parameters.toml"
    plain.write_text(good.replace(line, "K_theta = 3300"))
    assert load_parameters(plain).values == load_parameters(overrides={"K_theta": 3300.0}).values
    assert load_parameters(plain).units.get("K_theta", "") == ""  # (no unit given: the model's)
    for bad in ('"3300"', "true"):
        plain.write_text(good.replace(line, f"K_theta = {bad}"))
        with pytest.raises(ParameterError, match=r"K_theta must be a number or a table with a 'value'"):
            load_parameters(plain)
    plain.write_text("K_theta = 3300\n" + good.replace(line, ""))  # above every table: not a parameter
    with pytest.raises(ParameterError, match=r"K_theta is outside every table: a parameter goes in a table such as"):
        load_parameters(plain)
    # an entry above every table (a file without its [parameters] line): refused as such, not as
    # a table named K_theta whose "unit" is not a number (found by review)
    plain.write_text(line + "\n" + good.replace(line, ""))
    with pytest.raises(ParameterError, match=r"K_theta is outside every table: a parameter goes in a table such as"):
        load_parameters(plain)


@pytest.mark.parametrize(
    "entry, message",
    [
        # (found by review: both were taken, the first as 3000 ft lb/rad, the second moving the turbulence column)
        ('K_theta = { value = 3000, units = "ft lb/deg" }', r"\] K_theta: unknown key 'units' \(an entry holds value"),
        ("V_ref = 1000", r"\] V_ref: V_ref is the reference speed .* it cannot be set"),
        ("alpha_t = 0.5", r"\] alpha_t: a Table 4 column, over the reference speeds: give it in \[turbulence\]"),
    ],
)
def test_a_parameter_file_entry_is_what_the_format_says(tmp_path, entry, message):
    good = default_parameter_file().read_text()
    line = next(line for line in good.splitlines() if line.startswith("K_theta = {"))
    bad = tmp_path / "parameters.toml"
    bad.write_text(good.replace(line, entry))
    with pytest.raises(ParameterError, match=message):
        load_parameters(bad)


def test_a_parameter_file_may_start_with_a_byte_order_mark(tmp_path):
    marked = tmp_path / "parameters.toml"
    marked.write_bytes(b"\xef\xbb\xbf" + default_parameter_file().read_bytes())
    assert load_parameters(marked).values == load_parameters().values


@pytest.mark.parametrize("speed", [float("nan"), -400.0, 0.0, None, "400", [300.0, float("nan")]])
def test_a_speed_that_is_no_speed_is_refused_by_parameter_vector(speed):
    """It took NaN, 0, a negative speed or None as the 100 fps Table 4 column (found by review)."""
    model = load_model()
    with pytest.raises(InputError, match=r"^velocity_fps must be"):
        model.parameter_vector(speed)
    with pytest.raises(InputError, match=r"^velocity_fps must be"):
        model.value("alpha_t", speed)


def test_the_turbulence_table_is_refused_where_it_is_ambiguous_or_degenerate(tmp_path):
    """Two columns at one reference speed (the first was taken silently), a key the table
    does not hold (a parameter written after it lands there), and a length scale or pole
    parameter <= 0 (the filter has no finite answer, or is unstable and was blamed on
    --q-psf and flutter), found by review: refused, naming the file."""
    text = default_parameter_file().read_text(encoding="utf-8")
    cases = {
        ("reference_speed_fps = [100.0, 200.0, 300.0, 400.0]", "reference_speed_fps = [100.0, 400.0, 300.0, 400.0]"):
            "[turbulence] reference_speed_fps 400 is given twice (which column is it?)",
        ('source = "Table 4"', 'source = "Table 4"\nK_thetaa = 1.0'): "[turbulence] unknown key 'K_thetaa'",
        ("L_t = [3.261,", "L_t = [0.0,"): "[turbulence] column at 100 fps: L_t must be positive, got 0",
        ("gamma_p = [0.546, 0.464,", "gamma_p = [0.546, -0.5,"):
            "[turbulence] column at 200 fps: gamma_p must be positive, got -0.5",
    }  # fmt: skip
    for (old, new), refusal in cases.items():
        assert old in text
        path = tmp_path / "p.toml"
        path.write_text(text.replace(old, new), encoding="utf-8")
        with pytest.raises(InputError, match="^" + re.escape(f"{path}: {refusal}")):
            load_model(parameter_file=path)
    model = load_model()
    with pytest.raises(InputError, match=r"^parameter L_t must be positive, got -1$"):
        model.with_parameters(L_t=-1.0)
    # a column's value an override replaces is not used, so not refused (it was, found by review)
    path.write_text(text.replace("L_t = [3.261,", "L_t = [0.0,"), encoding="utf-8")
    assert load_model(parameter_file=path, overrides={"L_t": 5.0}).value("L_t", 100.0) == 5.0


@pytest.mark.parametrize(
    "args, message",
    [
        ((100.0, 0.05, [0.1, 0.2]), "delta_rad must end in an axis of 3 surface angles (te, us, ls), got shape (2,)"),
        ((100.0, 0.05, 0.1), "delta_rad must end in an axis of 3 surface angles (te, us, ls), got shape ()"),
        ((100.0, "a"), "theta_t_rad must be a number, got 'a'"),
        ((100.0, float("nan")), "theta_t_rad must be finite, got nan"),
        (([100.0, 110.0, 120.0], [0.05, 0.1]), "the shapes of q_psf (3,), theta_t_rad (2,), delta_rad () do not"),
    ],
)
def test_equilibrium_arguments_are_checked_by_name(args, message):
    """A bare ValueError from the generated module, or numpy's, before (found by review)."""
    with pytest.raises(InputError) as refused:
        load_model().equilibrium(*args)
    assert str(refused.value).startswith(message)


def test_a_parameter_or_system_file_not_utf8_is_named_by_line(tmp_path):
    """Both gave the byte offset ('position 4597', 'at byte 18'), where every other input names the
    line (found by review); both read through textfile.read_text now."""
    from bact_symbolic.derivation.system import SystemFileError, load_system

    path = tmp_path / "f.toml"
    path.write_bytes(default_parameter_file().read_bytes().replace(b"Table", b"T\xe9ble", 1))
    line = default_parameter_file().read_bytes().split(b"Table", 1)[0].count(b"\n") + 1
    with pytest.raises(ParameterError, match=rf"^{re.escape(str(path))}, line {line}: not UTF-8 text \(byte 0xe9\)$"):
        load_parameters(path)
    path.write_bytes(b'[system]\nname = "x"\n# caf\xe9\n')
    with pytest.raises(SystemFileError, match=rf"^{re.escape(str(path))}, line 3: not UTF-8 text \(byte 0xe9\)$"):
        load_system(path)
