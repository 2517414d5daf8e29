"""Loading measured datasets: conventions, and refusals that name file, line and column."""

import shutil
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
        ("frf.csv", "0.00024894543", "nan", r"frf\.csv, line 2, column magnitude: 'nan' is not a finite number"),
        ("frf.csv", "0.00024894543", "-0.00024894543", r"frf\.csv, line 2, column magnitude: .* must be positive"),
        (
            "frf.csv",
            "60,380,te,lei,0.500000",
            "-60,380,te,lei,0.500000",
            r"frf\.csv, line 2, column q_psf: .* zero or positive",
        ),
        (
            "frf.csv",
            "60,380,te,lei,0.500000",
            "60,380,te,lei,-0.5",
            r"frf\.csv, line 2, column frequency_hz: .* positive",
        ),
        ("frf.csv", "177.4684,0.9532", "177.4684,1.5", r"frf\.csv, line 2, column coherence: 1\.5 must be at most 1"),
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
        ("dataset.toml", "velocity_fps = 380.0", "velocity_fps = -1", r"dataset\.toml: velocity_fps must be positive"),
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


def test_missing_velocity_without_default(tmp_path):
    folder = tmp_path / "frf"
    folder.mkdir()
    (folder / "frf.csv").write_text("q_psf,input,output,frequency_hz,magnitude,phase_deg\n60,te,lei,1.0,0.001,170\n")
    with pytest.raises(DatasetError, match=r"frf\.csv, line 1, column velocity_fps: missing required column"):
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
