"""Measured datasets: one folder with dataset.toml and any of frf.csv,
static.csv, rms.csv, flutter.csv (format: shared/spec/measured-data.md).

Loading checks everything before anything else happens; a refused dataset
raises ``DatasetError`` with a message naming the file, line and column.
"""

from __future__ import annotations

import csv
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bact_symbolic.errors import InputError
from bact_symbolic.generated import bact_linear as _shipped

# The shipped model's names (until datasets are checked against the model in use).
INPUTS = tuple(_shipped.SURFACE_NAMES)
OUTPUTS = tuple(_shipped.OUTPUT_NAMES)
SENSORS = tuple(_shipped.SENSOR_NAMES)
NOISE_KEYS = {
    "static_pitch_deg": "standard deviation of a static pitch reading, deg",
    "rms_log": "standard deviation of ln(rms_g)",
    "flutter_q_rel": "relative standard deviation of the flutter dynamic pressure",
    "flutter_frequency_rel": "relative standard deviation of the flutter frequency",
}


class DatasetError(InputError):
    """A dataset file is refused; the message names file, line and column."""


@dataclass(frozen=True)
class Channel:
    """One measured frequency response: a condition, a command and an output,
    frequencies sorted ascending."""

    q_psf: float
    velocity_fps: float
    input: str
    output: str
    frequency_hz: np.ndarray
    magnitude: np.ndarray
    phase_deg: np.ndarray
    coherence: np.ndarray | None
    lines: np.ndarray

    @property
    def response(self) -> np.ndarray:
        """Complex response per degree of command."""
        return self.magnitude * np.exp(1j * np.radians(self.phase_deg))

    @property
    def label(self) -> str:
        return f"{self.input}→{self.output} at {self.q_psf:g} psf, {self.velocity_fps:g} fps"


@dataclass(frozen=True)
class StaticData:
    mach: np.ndarray
    q_psf: np.ndarray
    theta_t_deg: np.ndarray
    delta_te_deg: np.ndarray
    delta_us_deg: np.ndarray
    delta_ls_deg: np.ndarray
    pitch_deg: np.ndarray
    decimals: int

    def __len__(self) -> int:
        return len(self.q_psf)

    def baselines(self) -> np.ndarray:
        """For each row, the row it is an increment from, or −1.

        A row with one surface deflected is paired with a row at the same
        Mach number and turntable angle, q̄ within 3 %, and every surface at
        zero — the comparison the paper makes (Table 6: Δθ(δ_TE), Δθ(δ_US))."""
        deflections = np.stack([self.delta_te_deg, self.delta_us_deg, self.delta_ls_deg], axis=1)
        out = np.full(len(self), -1)
        for i in range(len(self)):
            if np.count_nonzero(deflections[i]) != 1:
                continue
            for j in range(len(self)):
                same_condition = (
                    np.count_nonzero(deflections[j]) == 0
                    and self.mach[j] == self.mach[i]
                    and self.theta_t_deg[j] == self.theta_t_deg[i]
                    and abs(self.q_psf[j] - self.q_psf[i]) <= 0.03 * self.q_psf[i]
                )
                closer = out[i] < 0 or abs(self.q_psf[j] - self.q_psf[i]) < abs(self.q_psf[out[i]] - self.q_psf[i])
                if same_condition and closer:
                    out[i] = j
        return out


@dataclass(frozen=True)
class RmsData:
    q_psf: np.ndarray
    velocity_fps: np.ndarray
    sensor: tuple[str, ...]
    rms_g: np.ndarray

    def __len__(self) -> int:
        return len(self.q_psf)


@dataclass(frozen=True)
class FlutterData:
    mach: np.ndarray
    velocity_fps: np.ndarray
    q_psf: np.ndarray
    frequency_hz: np.ndarray

    def __len__(self) -> int:
        return len(self.q_psf)


@dataclass(frozen=True)
class Dataset:
    """A loaded, checked dataset."""

    path: Path
    name: str
    description: str
    mach: float | None
    velocity_fps: float | None
    channels: tuple[Channel, ...] = ()
    static: StaticData | None = None
    rms: RmsData | None = None
    flutter: FlutterData | None = None
    noise: Mapping[str, float] = field(default_factory=dict)

    @property
    def kinds(self) -> tuple[str, ...]:
        present = []
        if self.channels:
            present.append("frf")
        if self.static is not None:
            present.append("static")
        if self.rms is not None:
            present.append("rms")
        if self.flutter is not None:
            present.append("flutter")
        return tuple(present)


class _Table:
    """Rows of one CSV file with checked access to typed cells."""

    def __init__(self, path: Path, required: tuple[str, ...], defaults: Mapping[str, object]):
        self.path = path
        self.name = path.name
        try:
            text = path.read_text(encoding="utf-8-sig")
        except UnicodeDecodeError as error:
            raise DatasetError(f"{self.name}: not UTF-8 text ({error.reason})") from None
        if not text.strip():
            raise DatasetError(f"{self.name}, line 1: the file is empty")
        reader = csv.reader(text.splitlines())
        try:
            header = [cell.strip() for cell in next(reader)]
        except csv.Error as error:
            raise DatasetError(f"{self.name}, line 1: {error}") from None
        seen = set()
        for column in header:
            if column in seen:
                raise DatasetError(f"{self.name}, line 1, column {column}: column given twice")
            seen.add(column)
        self.defaults = {k: v for k, v in defaults.items() if k not in seen}
        for column in required:
            if column not in seen and column not in self.defaults:
                raise DatasetError(f"{self.name}, line 1, column {column}: missing required column")
        self.header = header
        self.rows: list[tuple[int, dict[str, str]]] = []
        try:
            for line, cells in enumerate(reader, start=2):
                if not cells or all(not c.strip() for c in cells):
                    continue
                if len(cells) != len(header):
                    raise DatasetError(f"{self.name}, line {line}: {len(cells)} fields, the header has {len(header)}")
                self.rows.append((line, {h: c.strip() for h, c in zip(header, cells, strict=True)}))
        except csv.Error as error:
            raise DatasetError(f"{self.name}, line {reader.line_num}: {error}") from None
        if not self.rows:
            raise DatasetError(f"{self.name}, line 2: the file has a header but no data")

    def has(self, column: str) -> bool:
        return column in self.header or column in self.defaults

    def number(
        self,
        line: int,
        row: dict[str, str],
        column: str,
        *,
        minimum: float | None = None,
        strictly: bool = False,
        maximum: float | None = None,
    ) -> float:
        if column not in row:
            return float(self.defaults[column])
        text = row[column]
        try:
            value = float(text)
        except ValueError:
            raise DatasetError(f"{self.name}, line {line}, column {column}: {text!r} is not a number") from None
        if not math.isfinite(value):
            raise DatasetError(f"{self.name}, line {line}, column {column}: {text!r} is not a finite number")
        if minimum is not None and (value < minimum or (strictly and value == minimum)):
            need = "positive" if strictly and minimum == 0 else f"at least {minimum:g}"
            if minimum == 0 and not strictly:
                need = "zero or positive"
            raise DatasetError(f"{self.name}, line {line}, column {column}: {text} must be {need}")
        if maximum is not None and value > maximum:
            raise DatasetError(f"{self.name}, line {line}, column {column}: {text} must be at most {maximum:g}")
        return value

    def name_in(self, line: int, row: dict[str, str], column: str, allowed: tuple[str, ...]) -> str:
        text = row[column].strip().lower()
        if text not in allowed:
            raise DatasetError(
                f"{self.name}, line {line}, column {column}: unknown name {row[column]!r} (one of {', '.join(allowed)})"
            )
        return text

    def decimals(self, column: str) -> int:
        """The most decimal places any value of ``column`` is written with."""
        most = 0
        for _, row in self.rows:
            text = row.get(column, "").lower()
            mantissa, _, exponent = text.partition("e")
            places = len(mantissa.partition(".")[2])
            if exponent:
                places -= int(exponent)
            most = max(most, places)
        return most


def _read_toml(path: Path) -> dict:
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise DatasetError(f"{path.name}: {error}") from None
    except UnicodeDecodeError as error:
        raise DatasetError(f"{path.name}: not UTF-8 text ({error.reason})") from None
    for key in ("mach", "velocity_fps"):
        if key in data and (isinstance(data[key], bool) or not isinstance(data[key], int | float)):
            raise DatasetError(f"{path.name}: {key} must be a number, got {data[key]!r}")
    if "velocity_fps" in data and not data["velocity_fps"] > 0:
        raise DatasetError(f"{path.name}: velocity_fps must be positive, got {data['velocity_fps']!r}")
    noise = data.get("noise", {})
    if not isinstance(noise, dict):
        raise DatasetError(f"{path.name}: [noise] must be a table")
    for key, value in noise.items():
        if key not in NOISE_KEYS:
            raise DatasetError(f"{path.name}: [noise] unknown key {key!r} (one of {', '.join(NOISE_KEYS)})")
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            raise DatasetError(f"{path.name}: [noise] {key} must be a positive number, got {value!r}")
    return data


def load_dataset(folder: str | Path) -> Dataset:
    """Read and check a measured dataset folder."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DatasetError(f"{folder}: not a dataset folder")
    meta = _read_toml(folder / "dataset.toml") if (folder / "dataset.toml").is_file() else {}
    defaults = {k: meta[k] for k in ("mach", "velocity_fps") if k in meta}
    files = {name: folder / f"{name}.csv" for name in ("frf", "static", "rms", "flutter")}
    if not any(path.is_file() for path in files.values()):
        raise DatasetError(f"{folder}: no frf.csv, static.csv, rms.csv or flutter.csv")
    channels = _load_frf(files["frf"], defaults) if files["frf"].is_file() else ()
    static = _load_static(files["static"], defaults) if files["static"].is_file() else None
    rms = _load_rms(files["rms"], defaults) if files["rms"].is_file() else None
    flutter = _load_flutter(files["flutter"], defaults) if files["flutter"].is_file() else None
    return Dataset(
        path=folder,
        name=str(meta.get("name", folder.name)),
        description=str(meta.get("description", "")),
        mach=meta.get("mach"),
        velocity_fps=meta.get("velocity_fps"),
        channels=channels,
        static=static,
        rms=rms,
        flutter=flutter,
        noise=dict(meta.get("noise", {})),
    )


def _load_frf(path: Path, defaults: Mapping[str, object]) -> tuple[Channel, ...]:
    required = ("q_psf", "velocity_fps", "input", "output", "frequency_hz", "magnitude", "phase_deg")
    table = _Table(path, required, defaults)
    groups: dict[tuple, list] = {}
    for line, row in table.rows:
        key = (
            table.number(line, row, "q_psf", minimum=0),
            table.number(line, row, "velocity_fps", minimum=0, strictly=True),
            table.name_in(line, row, "input", INPUTS),
            table.name_in(line, row, "output", OUTPUTS),
        )
        values = (
            table.number(line, row, "frequency_hz", minimum=0, strictly=True),
            table.number(line, row, "magnitude", minimum=0, strictly=True),
            table.number(line, row, "phase_deg"),
            table.number(line, row, "coherence", minimum=0, maximum=1) if table.has("coherence") else math.nan,
            line,
        )
        groups.setdefault(key, []).append(values)
    channels = []
    for (q, velocity, inp, out), points in groups.items():
        points.sort(key=lambda p: p[0])
        data = np.array(points)
        frequencies = data[:, 0]
        repeated = np.nonzero(np.diff(frequencies) == 0)[0]
        if repeated.size:
            line = int(data[repeated[0] + 1, 4])
            raise DatasetError(f"{path.name}, line {line}, column frequency_hz: frequency repeated in one channel")
        coherence = data[:, 3] if table.has("coherence") else None
        channels.append(
            Channel(q, velocity, inp, out, frequencies, data[:, 1], data[:, 2], coherence, data[:, 4].astype(int))
        )
    channels.sort(key=lambda c: (c.velocity_fps, c.q_psf, INPUTS.index(c.input), OUTPUTS.index(c.output)))
    return tuple(channels)


def _load_static(path: Path, defaults: Mapping[str, object]) -> StaticData:
    required = ("mach", "q_psf", "theta_t_deg", "delta_te_deg", "delta_us_deg", "pitch_deg")
    table = _Table(path, required, {**defaults, "delta_ls_deg": 0.0})
    columns = {name: [] for name in (*required, "delta_ls_deg")}
    for line, row in table.rows:
        columns["mach"].append(table.number(line, row, "mach", minimum=0))
        columns["q_psf"].append(table.number(line, row, "q_psf", minimum=0))
        for name in ("theta_t_deg", "delta_te_deg", "delta_us_deg", "delta_ls_deg", "pitch_deg"):
            columns[name].append(table.number(line, row, name))
    arrays = {name: np.array(values) for name, values in columns.items()}
    return StaticData(**arrays, decimals=table.decimals("pitch_deg"))


def _load_rms(path: Path, defaults: Mapping[str, object]) -> RmsData:
    table = _Table(path, ("q_psf", "velocity_fps", "sensor", "rms_g"), defaults)
    q, velocity, sensor, rms = [], [], [], []
    for line, row in table.rows:
        q.append(table.number(line, row, "q_psf", minimum=0))
        velocity.append(table.number(line, row, "velocity_fps", minimum=0, strictly=True))
        sensor.append(table.name_in(line, row, "sensor", SENSORS))
        rms.append(table.number(line, row, "rms_g", minimum=0, strictly=True))
    return RmsData(np.array(q), np.array(velocity), tuple(sensor), np.array(rms))


def _load_flutter(path: Path, defaults: Mapping[str, object]) -> FlutterData:
    table = _Table(path, ("mach", "velocity_fps", "q_psf", "frequency_hz"), defaults)
    mach, velocity, q, frequency = [], [], [], []
    for line, row in table.rows:
        mach.append(table.number(line, row, "mach", minimum=0))
        velocity.append(table.number(line, row, "velocity_fps", minimum=0, strictly=True))
        q.append(table.number(line, row, "q_psf", minimum=0, strictly=True))
        frequency.append(table.number(line, row, "frequency_hz", minimum=0, strictly=True))
    return FlutterData(np.array(mach), np.array(velocity), np.array(q), np.array(frequency))
