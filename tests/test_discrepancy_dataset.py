"""Loading measured datasets: conventions, and refusals that name file, line and column."""

import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from bact_symbolic.discrepancy.dataset import DatasetError, load_dataset

EXAMPLE = Path(__file__).parent / "data" / "example-delay"


def test_example_loads():
    dataset = load_dataset(EXAMPLE)
    assert dataset.kinds == ("frf", "static", "flutter")
    assert len(dataset.channels) == 24  # 3 conditions × 2 inputs × 4 outputs
    channel = dataset.channels[0]
    assert channel.velocity_fps == 380.0  # from dataset.toml
    assert channel.frequency_hz.size == 200 and np.all(np.diff(channel.frequency_hz) > 0)
    assert dataset.static.pitch_deg[0] == pytest.approx(2.1789)
    assert dataset.static.decimals == 4
    np.testing.assert_array_equal(dataset.static.baselines(), [-1, 0, -1, 2, -1, -1])
    assert dataset.flutter.q_psf[0] == pytest.approx(151.144)


def _copy(tmp_path: Path) -> Path:
    folder = tmp_path / "data"
    shutil.copytree(EXAMPLE, folder)
    return folder


def _edit(folder: Path, name: str, old: str, new: str, count: int = 1) -> None:
    path = folder / name
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, count))


@pytest.mark.parametrize(
    "file, old, new, message",
    [
        (
            "frf.csv",
            "q_psf,velocity_fps,input",
            "q,velocity_fps,input",
            r"frf\.csv, line 1, column q_psf: missing required column",
        ),
        (
            "frf.csv",
            "60,380,te,lei,0.500000",
            "60,380,flap,lei,0.500000",
            r"frf\.csv, line 2, column input: unknown name 'flap'",
        ),
        (
            "frf.csv",
            "60,380,te,lei,0.500000",
            "60,380,te,lex,0.500000",
            r"frf\.csv, line 2, column output: unknown name 'lex'",
        ),
        ("frf.csv", "0.00024894543", "abc", r"frf\.csv, line 2, column magnitude: 'abc' is not a number"),
        ("frf.csv", "0.00024894543", "nan", r"frf\.csv, line 2, column magnitude: 'nan' is not a number"),
        (
            "frf.csv",
            "0.00024894543",
            "-0.00024894543",
            r"frf\.csv, line 2, column magnitude: -0\.00024894543 is outside the FRF magnitude range above 0",
        ),
        (
            "frf.csv",
            "60,380,te,lei,0.500000",
            "-60,380,te,lei,0.500000",
            r"frf\.csv, line 2, column q_psf: -60 is outside the dynamic pressure range 0 to 2000 psf",
        ),
        (
            "frf.csv",
            "60,380,te,lei,0.500000",
            "60,380,te,lei,-0.5",
            r"frf\.csv, line 2, column frequency_hz: -0\.5 is outside the frequency range above 0 Hz",
        ),
        ("frf.csv", "177.4684,0.9532", "177.4684,1.5", r"frf\.csv, line 2, column coherence: 1\.5 is outside"),
        ("static.csv", "0.65,112,1.6,0,0,0,2.1789", "0.65,112,1.6,0,0,0,x", r"static\.csv, line 2, column pitch_deg"),
        (
            "static.csv",
            "0.65,112,1.6,0,0,0,2.1789",
            "0.65,112,1.6,0,0",
            r"static\.csv, line 2: 5 fields, the header has 7",
        ),
        (
            "flutter.csv",
            "0.77,380,151.144,4.1722",
            "0.77,-380,151.144,4.1722",
            r"flutter\.csv, line 2, column velocity_fps",
        ),
        (
            "dataset.toml",
            "velocity_fps = 380.0",
            "velocity_fps = -1",
            r"dataset\.toml, key velocity_fps: -1 is outside the speed range 1 to 3000 fps",
        ),
        ("dataset.toml", 'name = "example-delay"', 'name = "example-delay', r"dataset\.toml: "),
    ],
)
def test_refusals_name_file_line_and_column(tmp_path, file, old, new, message):
    folder = _copy(tmp_path)
    _edit(folder, file, old, new)
    with pytest.raises(DatasetError, match=message):
        load_dataset(folder)


def test_empty_and_header_only_files(tmp_path):
    folder = _copy(tmp_path)
    (folder / "static.csv").write_text("")
    with pytest.raises(DatasetError, match=r"static\.csv, line 1: the file is empty"):
        load_dataset(folder)
    (folder / "static.csv").write_text("mach,q_psf,theta_t_deg,delta_te_deg,delta_us_deg,pitch_deg\n")
    with pytest.raises(DatasetError, match=r"static\.csv, line 2: the file has a header but no data"):
        load_dataset(folder)


def test_a_comment_line_is_refused_as_a_comment(tmp_path):
    """Found by review: a first line "# TDT run log" was taken as the header, and refused as
    missing the column q_psf; it is said to be a comment, which a data file does not have."""
    folder = tmp_path / "flutter"
    folder.mkdir()
    (folder / "flutter.csv").write_text("# TDT run log, entry 3\nvelocity_fps,q_psf,frequency_hz\n400,150,4.1\n")
    with pytest.raises(DatasetError, match=r"flutter\.csv, line 1: '# TDT run log' is a comment: a data file has none"):
        load_dataset(folder)


def test_missing_velocity_without_default(tmp_path):
    folder = tmp_path / "frf"
    folder.mkdir()
    (folder / "frf.csv").write_text("q_psf,input,output,frequency_hz,magnitude,phase_deg\n60,te,lei,1.0,0.001,170\n")
    with pytest.raises(
        DatasetError,
        match=r"frf\.csv, line 1, column velocity_fps: missing required column "
        r"\(or give velocity_fps in dataset\.toml\)$",
    ):
        load_dataset(folder)


def test_rms_sensor_and_value(tmp_path):
    folder = tmp_path / "rms"
    folder.mkdir()
    (folder / "rms.csv").write_text("q_psf,velocity_fps,sensor,rms_g\n120,400,tei,0.02\n130,400,xyz,0.03\n")
    with pytest.raises(DatasetError, match=r"rms\.csv, line 3, column sensor: unknown name 'xyz'"):
        load_dataset(folder)
    (folder / "rms.csv").write_text("q_psf,velocity_fps,sensor,rms_g\n120,400,tei,-0.02\n")
    with pytest.raises(DatasetError, match=r"rms\.csv, line 2, column rms_g"):
        load_dataset(folder)


def test_folder_without_data(tmp_path):
    with pytest.raises(DatasetError, match=r"no frf\.csv, static\.csv, rms\.csv or flutter\.csv"):
        load_dataset(tmp_path)
    with pytest.raises(DatasetError, match="not a dataset folder"):
        load_dataset(tmp_path / "missing")


def test_extra_columns_are_ignored_and_order_is_free(tmp_path):
    folder = tmp_path / "static"
    folder.mkdir()
    (folder / "static.csv").write_text(
        "pitch_deg,comment,q_psf,mach,theta_t_deg,delta_us_deg,delta_te_deg\n2.1,first,112,0.65,1.6,0,0\n"
    )
    dataset = load_dataset(folder)
    assert dataset.static.q_psf[0] == 112 and dataset.static.delta_ls_deg[0] == 0.0


# ---------------------------------------------------------------- strict numbers and ranges


@pytest.mark.parametrize(
    "text", ["0_0003", "infinity", "inf", "-inf", "nan", "NaN", "0x10", "1,5", "1e", "e5", "--1", "½"]
)
def test_numbers_are_decimal_or_scientific_only(tmp_path, text):
    folder = _copy(tmp_path)
    _edit(folder, "static.csv", "0.65,112,1.6,0,0,0,2.1789", f'0.65,112,1.6,0,0,0,"{text}"')
    with pytest.raises(DatasetError, match=r"static\.csv, line 2, column pitch_deg: .* is not a number"):
        load_dataset(folder)


@pytest.mark.parametrize("text", ["2.1789", "+2.1789", "2.", ".5", "2178.9e-3", "2.1789E0"])
def test_plain_and_scientific_numbers_load(tmp_path, text):
    folder = _copy(tmp_path)
    _edit(folder, "static.csv", "0.65,112,1.6,0,0,0,2.1789", f"0.65,112,1.6,0,0,0,{text}")
    assert load_dataset(folder).static.pitch_deg[0] == pytest.approx(float(text))


@pytest.mark.parametrize(
    "file, old, new, message",
    [
        (
            "frf.csv",
            "60,380,te,lei,0.500000",
            "1e308,380,te,lei,0.500000",
            r"column q_psf: 1e308 is outside .* 0 to 2000",
        ),
        ("frf.csv", "60,380,te,lei,0.500000", "60,1e300,te,lei,0.500000", r"column velocity_fps: 1e300 is outside"),
        ("frf.csv", "60,380,te,lei,0.500000", "60,380,te,lei,1001", r"column frequency_hz: 1001 is outside .* 1000 Hz"),
        ("frf.csv", "0.00024894543", "1e308", r"column magnitude: 1e308 is outside the FRF magnitude range"),
        ("frf.csv", "177.4684,0.9532", "1e9,0.9532", r"column phase_deg: 1e9 is outside the phase range"),
        (
            "static.csv",
            "0.65,112,1.6,0,0,0,2.1789",
            "-3,112,1.6,0,0,0,2.1789",
            r"column mach: -3 is outside .* above 0",
        ),
        ("static.csv", "0.65,112,1.6,0,0,0,2.1789", "0.65,112,91,0,0,0,2.1789", r"column theta_t_deg: 91 is outside"),
        ("static.csv", "0.65,112,1.6,0,0,0,2.1789", "0.65,112,1.6,0,-90.5,0,2.1789", r"column delta_us_deg: -90\.5"),
        ("static.csv", "0.65,112,1.6,0,0,0,2.1789", "0.65,112,1.6,0,0,1e3,2.1789", r"column delta_ls_deg: 1e3"),
        ("flutter.csv", "0.77,380,151.144,4.1722", "0.77,380,0,4.1722", r"column q_psf: 0 is outside .* above 0 psf"),
        ("flutter.csv", "0.77,380,151.144,4.1722", "6,380,151.144,4.1722", r"column mach: 6 is outside .* up to 5"),
        (
            "flutter.csv",
            "0.77,380,151.144,4.1722",
            "0.77,380,151.144,1e-300",
            r"column frequency_hz: 1e-300 is outside the flutter frequency range 0\.01 to 1000 Hz",
        ),
        (
            "dataset.toml",
            "mach = 0.77",
            "mach = 0.77\n[noise]\nstatic_pitch_deg = 1e-300",
            r"key noise\.static_pitch_deg: 1e-300 is outside the standard deviation range 1e-06 to 90 deg",
        ),
        ("dataset.toml", "mach = 0.77", "mach = -3", r"dataset\.toml, key mach: -3 is outside the Mach number range"),
        ("dataset.toml", "mach = 0.77", "mach = 0x1", r"dataset\.toml, line \d+: '0x1' is not a number"),
        ("dataset.toml", "velocity_fps = 380.0", "velocity_fps = 3_80", r"'3_80' is not a number"),
        ("dataset.toml", "mach = 0.77", "mach = nan", r"dataset\.toml, key mach: nan is outside"),
        ("dataset.toml", "mach = 0.77", 'mach = "0.77"', r"dataset\.toml, key mach: must be a number"),
        ("dataset.toml", "mach = 0.77", "mach = true", r"dataset\.toml, key mach: must be a number"),
        ("dataset.toml", "velocity_fps = 380.0", "velocity_fps = 1e300", r"key velocity_fps: 1e\+300 is outside"),
        ("dataset.toml", 'name = "example-delay"', "name = 3", r"dataset\.toml, key name: must be a string"),
        ("dataset.toml", 'name = "example-delay"', 'name = "a\\nb"', r"dataset\.toml, key name: must be one line"),
        ("dataset.toml", "description = ", "description = 1 #", r"dataset\.toml, key description: must be a string"),
    ],
)
def test_every_column_and_key_has_a_range(tmp_path, file, old, new, message):
    folder = _copy(tmp_path)
    _edit(folder, file, old, new)
    with pytest.raises(DatasetError, match=message):
        load_dataset(folder)


def test_rms_range_and_huge_values(tmp_path):
    folder = tmp_path / "rms"
    folder.mkdir()
    (folder / "rms.csv").write_text("q_psf,velocity_fps,sensor,rms_g\n120,400,tei,1e308\n")
    with pytest.raises(DatasetError, match=r"rms\.csv, line 2, column rms_g: 1e308 is outside the RMS acceleration"):
        load_dataset(folder)


# ---------------------------------------------------------------- dataset.toml keys


@pytest.mark.parametrize(
    "line, message",
    [
        ("velocty_fps = 380.0", r"unknown key 'velocty_fps' \(did you mean 'velocity_fps'\?\)"),
        ("Mach = 0.77", r"unknown key 'Mach' \(did you mean 'mach'\?\)"),
        ("zzz = 1", r"unknown key 'zzz'; known: name, description, mach, velocity_fps, noise"),
        ("[noise]\nstatic_pitch = 0.01", r"\[noise\] unknown key 'static_pitch' \(did you mean 'static_pitch_deg'\?\)"),
        ("[noise]\nrms_log = -0.1", r"key noise\.rms_log: -0\.1 is outside"),
        ("[noise]\nflutter_q_rel = 0", r"key noise\.flutter_q_rel: 0 is outside"),
        ("[noise]\nfrf_log_magnitude = 0", r"key noise\.frf_log_magnitude: 0 is outside the relative standard"),
        ("[noise]\nfrf_phase_deg = 100", r"key noise\.frf_phase_deg: 100 is outside the standard deviation range"),
        ("[noise]\nfrf_phase = 1.5", r"\[noise\] unknown key 'frf_phase' \(did you mean 'frf_phase_deg'\?\)"),
        ('noise = "loud"', r"key noise: must be a table"),
    ],
)
def test_unknown_or_bad_toml_keys_are_refused(tmp_path, line, message):
    folder = _copy(tmp_path)
    text = (folder / "dataset.toml").read_text().replace("velocity_fps = 380.0\n", "")
    (folder / "dataset.toml").write_text(text + line + "\n")
    with pytest.raises(DatasetError, match=r"dataset\.toml.*" + message):
        load_dataset(folder)


def test_toml_syntax_error_names_the_line(tmp_path):
    folder = _copy(tmp_path)
    (folder / "dataset.toml").write_text('name = "x"\nmach 0.77\n')
    with pytest.raises(DatasetError, match=r"dataset\.toml: .*line 2"):
        load_dataset(folder)


def test_toml_defaults_fill_absent_columns_and_empty_cells(tmp_path):
    folder = tmp_path / "flutter"
    folder.mkdir()
    (folder / "dataset.toml").write_text("mach = 0.77\nvelocity_fps = 400\n")
    (folder / "flutter.csv").write_text("velocity_fps,q_psf,frequency_hz\n,150,4.1\n380,151,4.2\n")
    flutter = load_dataset(folder).flutter
    np.testing.assert_array_equal(flutter.velocity_fps, [400.0, 380.0])
    np.testing.assert_array_equal(flutter.mach, [0.77, 0.77])
    (folder / "dataset.toml").unlink()
    with pytest.raises(DatasetError, match=r"flutter\.csv, line 1, column mach: missing required column"):
        load_dataset(folder)


# ---------------------------------------------------------------- what is not a file


def test_a_folder_or_link_where_a_file_should_be_is_refused(tmp_path):
    folder = _copy(tmp_path)
    (folder / "rms.csv").mkdir()
    with pytest.raises(DatasetError, match=r"^rms\.csv: a folder, not a file$"):
        load_dataset(folder)
    (folder / "rms.csv").rmdir()
    (folder / "rms.csv").symlink_to("rms.csv")
    with pytest.raises(DatasetError, match=r"^rms\.csv: a symbolic link that loops"):
        load_dataset(folder)
    (folder / "rms.csv").unlink()
    (folder / "rms.csv").symlink_to("missing.csv")
    with pytest.raises(DatasetError, match=r"^rms\.csv: a symbolic link to nothing"):
        load_dataset(folder)
    (folder / "rms.csv").unlink()
    (folder / "dataset.toml").unlink()
    (folder / "dataset.toml").mkdir()
    with pytest.raises(DatasetError, match=r"^dataset\.toml: a folder, not a file$"):
        load_dataset(folder)


def test_a_fifo_is_refused_without_reading_it(tmp_path):
    folder = _copy(tmp_path)
    os.mkfifo(folder / "frf.csv.fifo")
    (folder / "frf.csv").unlink()
    (folder / "frf.csv").symlink_to("frf.csv.fifo")
    with pytest.raises(DatasetError, match=r"^frf\.csv: not a regular file$"):
        load_dataset(folder)


def test_a_link_to_a_good_file_loads(tmp_path):
    folder = _copy(tmp_path)
    (folder / "static.csv").rename(tmp_path / "elsewhere.csv")
    (folder / "static.csv").symlink_to(tmp_path / "elsewhere.csv")
    assert len(load_dataset(folder).static) == 6


# ---------------------------------------------------------------- encodings and quoting


def test_non_utf8_names_the_line(tmp_path):
    folder = _copy(tmp_path)
    data = (folder / "static.csv").read_bytes().replace(b"0.7,126,1.6,10", b"0.7,126,1.6,\xff10")
    (folder / "static.csv").write_bytes(data)
    line = data[: data.index(b"\xff")].count(b"\n") + 1
    assert line == 5
    with pytest.raises(DatasetError, match=rf"^static\.csv, line {line}: not UTF-8 text \(byte 0xff\)$"):
        load_dataset(folder)
    (folder / "dataset.toml").write_bytes(b'name = "x"\n\ndescription = "\xe9t\xe9"\n')
    with pytest.raises(DatasetError, match=r"^dataset\.toml, line 3: not UTF-8"):
        load_dataset(folder)


def test_crlf_and_bom_are_read(tmp_path):
    folder = _copy(tmp_path)
    text = (folder / "static.csv").read_text()
    (folder / "static.csv").write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode())
    assert len(load_dataset(folder).static) == 6


def test_quoting_errors_name_the_line(tmp_path):
    folder = _copy(tmp_path)
    _edit(folder, "static.csv", "0.7,126,1.6,10,0,0", '0.7,126,1.6,"10"x,0,0')
    with pytest.raises(DatasetError, match=r"^static\.csv, line 5: not valid CSV"):
        load_dataset(folder)
    folder = _copy(tmp_path / "second")
    _edit(folder, "static.csv", "0.7,126,1.6,10,0,0", '0.7,126,1.6,"10,0,0')
    with pytest.raises(DatasetError, match=r"^static\.csv, line 5: a quoted field is not closed$"):
        load_dataset(folder)


def test_a_multi_line_record_is_named_by_its_first_line(tmp_path):
    folder = _copy(tmp_path)
    _edit(folder, "static.csv", "0.7,126,1.6,10,0,0", '0.7,126,1.6,"1\n0",0,0')
    with pytest.raises(DatasetError, match=r"^static\.csv, line 5, column delta_te_deg: '1\\n0' is not a number"):
        load_dataset(folder)


def test_refusals_are_one_line(tmp_path):
    folder = _copy(tmp_path)
    _edit(folder, "frf.csv", "60,380,te,lei,0.500000", "60,380,te\nlei,0.500000")
    with pytest.raises(DatasetError) as caught:
        load_dataset(folder)
    assert str(caught.value) == "frf.csv, line 2: 3 fields, the header has 8"


# ---------------------------------------------------------------- names from the model


@dataclass(frozen=True)
class FourSurfaceModel:
    """The three names the loader takes from a model, for a model with a fourth surface."""

    surface_names: tuple = ("te", "us", "ls", "le")
    output_names: tuple = ("lei", "tei", "pitch")
    sensor_names: tuple = ("lei", "tei")


def frf_text(inp: str, out: str, frequencies=(1.0, 2.0, 3.0)) -> str:
    rows = "".join(f"60,380,{inp},{out},{f},0.001,170\n" for f in frequencies)
    return "q_psf,velocity_fps,input,output,frequency_hz,magnitude,phase_deg\n" + rows


def test_names_come_from_the_model(tmp_path):
    folder = tmp_path / "frf"
    folder.mkdir()
    (folder / "frf.csv").write_text(frf_text("le", "tei"))
    with pytest.raises(DatasetError, match=r"column input: unknown name 'le' \(one of te, us, ls\)"):
        load_dataset(folder)
    assert load_dataset(folder, FourSurfaceModel()).channels[0].input == "le"
    (folder / "frf.csv").write_text(frf_text("te", "leo"))
    assert load_dataset(folder).channels[0].output == "leo"
    with pytest.raises(DatasetError, match=r"column output: unknown name 'leo' \(one of lei, tei, pitch\)"):
        load_dataset(folder, FourSurfaceModel())
    (folder / "frf.csv").unlink()
    (folder / "rms.csv").write_text("q_psf,velocity_fps,sensor,rms_g\n120,400,pitch,0.02\n")
    with pytest.raises(DatasetError, match=r"column sensor: unknown name 'pitch' \(one of lei, leo, tei, teo\)"):
        load_dataset(folder)


def test_a_channel_has_3_to_100000_frequencies(tmp_path):
    folder = tmp_path / "frf"
    folder.mkdir()
    (folder / "frf.csv").write_text(frf_text("te", "tei", (1.0, 2.0)))
    with pytest.raises(
        DatasetError, match=r"^frf\.csv, line 2: the channel te→tei at 60 psf, 380 fps has 2 frequencies; "
    ):
        load_dataset(folder)
    (folder / "frf.csv").write_text(frf_text("te", "tei", (1.0, 2.0, 3.0)))
    assert load_dataset(folder).channels[0].frequency_hz.size == 3


def test_static_deflections_follow_the_model_surfaces(tmp_path):
    """The first two surfaces' columns are required, the others default to zero."""
    folder = tmp_path / "static"
    folder.mkdir()
    (folder / "static.csv").write_text(
        "mach,q_psf,theta_t_deg,delta_te_deg,delta_us_deg,delta_le_deg,pitch_deg\n0.77,120,1.4,2,-3,4,2.0\n"
    )
    s = load_dataset(folder, FourSurfaceModel()).static
    assert s.surfaces == ("te", "us", "ls", "le")
    np.testing.assert_array_equal(s.deflections_deg, [[2.0, -3.0, 0.0, 4.0]])
    assert s.delta_le_deg[0] == 4.0 and s.delta_ls_deg[0] == 0.0 and s.deflection_deg("us")[0] == -3.0
    with pytest.raises(AttributeError):
        _ = s.delta_xx_deg
    with pytest.raises(DatasetError) as refused:  # the paper's model has no le: 4 deg is no condition of it
        load_dataset(folder)
    assert str(refused.value) == (
        "static.csv, line 2, column delta_le_deg: 4 deg deflects a surface the model does not have "
        "(its surfaces: te, us, ls); the model can only be compared where it is 0"
    )
    (folder / "static.csv").write_text(
        "mach,q_psf,theta_t_deg,delta_te_deg,delta_us_deg,delta_le_deg,pitch_deg\n"
        "0.77,120,1.4,2,-3,0.0,2.0\n0.77,120,1.4,0,0,,2.1\n"
    )
    paper = load_dataset(folder).static  # at zero (or empty) the paper's model ignores the extra column
    assert paper.surfaces == ("te", "us", "ls") and paper.deflections_deg.shape == (2, 3)
    np.testing.assert_array_equal(paper.deflections_deg, [[2.0, -3.0, 0.0], [0.0, 0.0, 0.0]])
    (folder / "static.csv").write_text("mach,q_psf,theta_t_deg,delta_te_deg,pitch_deg\n0.77,120,1.4,2,2.0\n")
    with pytest.raises(DatasetError, match=r"static\.csv, line 1, column delta_us_deg: missing required column"):
        load_dataset(folder)
    # a deflection column in capitals is no column of any surface: refused, not ignored as an extra
    (folder / "static.csv").write_text(
        "mach,q_psf,theta_t_deg,delta_te_deg,delta_us_deg,delta_LE_deg,pitch_deg\n0.77,120,1.4,2,-3,4,2.0\n"
    )
    with pytest.raises(DatasetError) as refused:
        load_dataset(folder)
    assert str(refused.value) == (
        "static.csv, line 1, column 6: unknown column 'delta_LE_deg' "
        "(did you mean delta_le_deg? column names are exact and lower case)"
    )


@pytest.mark.parametrize(
    "file, old, new, message",
    [
        (
            "static.csv",
            "delta_ls_deg",
            "delta_LS_deg",
            "column 6: unknown column 'delta_LS_deg' (did you mean delta_ls",
        ),
        (
            "frf.csv",
            "velocity_fps",
            "velocity_fsp",
            "column 2: unknown column 'velocity_fsp' (did you mean velocity_fps",
        ),
        ("frf.csv", "coherence", "coherense", "column 8: unknown column 'coherense' (did you mean coherence"),
    ],
)
def test_a_near_miss_of_a_column_is_refused_not_ignored(tmp_path, file, old, new, message):
    """Extra columns are ignored, but one whose name is nearly a column of the
    format would have been ignored while its values were replaced by the
    default (an LS deflection read as 0, a speed by dataset.toml's)."""
    folder = _copy(tmp_path)
    _edit(folder, file, old, new)
    with pytest.raises(DatasetError, match="^" + re.escape(f"{file}, line 1, {message}")):
        load_dataset(folder)


@pytest.mark.parametrize(
    "file, old, new, column, meant, instead",
    [
        ("static.csv", "delta_ls_deg", "delta_ls", 6, "delta_ls_deg", "it is taken as 0.0"),
        ("static.csv", "delta_ls_deg", "ls_deg", 6, "delta_ls_deg", "it is taken as 0.0"),
        ("static.csv", "delta_ls_deg", "delta ls deg", 6, "delta_ls_deg", "it is taken as 0.0"),
        ("static.csv", "delta_ls_deg", "delta_ls_rad", 6, "delta_ls_deg", "it is taken as 0.0"),
        ("static.csv", "mach", "mach_number", 1, "mach", "dataset.toml's mach = 0.77 is used"),
        ("flutter.csv", "velocity_fps", "speed_fps", 2, "velocity_fps", "dataset.toml's velocity_fps = 380.0 is used"),
        ("frf.csv", "velocity_fps", "velocity", 2, "velocity_fps", "dataset.toml's velocity_fps = 380.0 is used"),
        ("frf.csv", "coherence", "coh", 8, "coherence", "none is used"),
        (
            "flutter.csv",
            "velocity_fps",
            "true_airspeed_fps",
            2,
            "velocity_fps",
            "dataset.toml's velocity_fps = 380.0 is used",
        ),
        ("static.csv", "delta_ls_deg", "delta_ls_deg_meas", 6, "delta_ls_deg", "it is taken as 0.0"),
    ],
)
def test_a_column_that_names_an_absent_one_is_refused(tmp_path, file, old, new, column, meant, instead):
    """Too far from the column meant to be a near-miss, but naming what it is (a
    word in common, not a unit): ignored, its values would have been replaced by
    the stand-in (LS read as undeflected, a 200 fps row taken at dataset.toml's
    speed), and an effect named for the difference (found by review)."""
    folder = _copy(tmp_path)
    _edit(folder, file, old, new)
    with pytest.raises(DatasetError) as refused:
        load_dataset(folder)
    assert str(refused.value) == (
        f"{file}, line 1, column {column}: unknown column {new!r} where there is no {meant} column ({instead}): "
        f"name it {meant} if it is that, or give it another name"
    )


@pytest.mark.parametrize(
    "file, old, new",
    [
        ("flutter.csv", "velocity_fps", "fan_speed_rpm"),
        ("flutter.csv", "velocity_fps", "speed_of_sound_fps"),
        ("flutter.csv", "velocity_fps", "vel_gain"),
        ("static.csv", "mach", "machine_id"),
        ("static.csv", "delta_ls_deg", "ls_hydraulic_psi"),
        ("frf.csv", "coherence", "coh_avg_count"),
    ],
)
def test_a_column_with_a_word_of_its_own_is_another_quantity(tmp_path, file, old, new):
    """A test log's fan speed, speed of sound or machine id share a word with an absent
    column but are other quantities: ignored, as extra columns are (a first rule refused
    them, found by review); the stand-in (dataset.toml's speed and Mach, LS at 0) is used."""
    folder = _copy(tmp_path)
    _edit(folder, file, old, new)
    assert load_dataset(folder) is not None


def test_extra_columns_of_other_things_are_still_ignored(tmp_path):
    folder = _copy(tmp_path)
    _edit(folder, "static.csv", "pitch_deg\n", "pitch_deg,pitch_deg_std,run_id,delta_te_cmd,note\n")
    path = folder / "static.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], *(line + ",0.01,7,0.5,ok" for line in lines[1:] if line)]) + "\n")
    assert load_dataset(folder).static.pitch_deg.size == len(lines) - 1


def test_a_nul_anywhere_is_refused_and_empty_field_lines_are_skipped(tmp_path):
    """A NUL character, even in an ignored column, is refused with its line
    (the csv module reads it as a character); a line of empty fields only is
    skipped like a blank one, as the format says."""
    folder = tmp_path / "static"
    folder.mkdir()
    header = "mach,q_psf,theta_t_deg,delta_te_deg,delta_us_deg,delta_ls_deg,pitch_deg,note\n"
    (folder / "static.csv").write_text(header + "0.65,112,1.6,0,0,0,2.1,ok\n,,,,,,,\n0.65,115,1.6,0,0,0,2.0,o\x00k\n")
    with pytest.raises(DatasetError, match=r"^static\.csv, line 4: contains a NUL character$"):
        load_dataset(folder)
    (folder / "static.csv").write_text(header + "0.65,112,1.6,0,0,0,2.1,ok\n,,,,,,,\n0.65,115,1.6,0,0,0,2.0,ok\n")
    assert list(load_dataset(folder).static.q_psf) == [112.0, 115.0]


def test_two_columns_with_no_name_are_named_by_number(tmp_path):
    """A header ending in ',,' was refused as 'column : column given twice' (found by review);
    one empty name (a trailing comma, as spreadsheets write) is an ignored extra column."""
    folder = _copy(tmp_path)
    path = folder / "flutter.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0] + ",", *(line + "," for line in lines[1:] if line)]) + "\n")
    assert load_dataset(folder).flutter is not None
    path.write_text("\n".join([lines[0] + ",,", *(line + ",," for line in lines[1:] if line)]) + "\n")
    with pytest.raises(DatasetError) as refused:
        load_dataset(folder)
    assert str(refused.value) == "flutter.csv, line 1, column 6: a second column with no name"
