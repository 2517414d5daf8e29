"""Measured datasets: one folder with dataset.toml and any of frf.csv,
static.csv, rms.csv, flutter.csv (the format: docs/measured-data.md).

Loading checks everything before anything else happens; a refused dataset
raises ``DatasetError`` (an ``InputError``) with one line naming the file
and, where there is one, the line, the column or the key:

- numbers are plain decimal or scientific notation (``ranges.NUMBER_PATTERN``)
  and lie in the physical range of their column (``ranges``);
- names (surface commands, outputs, sensors) are the model's;
- ``dataset.toml`` holds known keys only, each of its type and range;
- a data file that is a folder, a broken or looping link, a device or too
  large, is not UTF-8 or is badly quoted, is refused, not skipped.
"""

from __future__ import annotations

import csv
import difflib
import io
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bact_symbolic import ranges, textfile
from bact_symbolic.errors import InputError
from bact_symbolic.ranges import Range

if TYPE_CHECKING:
    from bact_symbolic.model import Model

#: The data files, in the order they are read.
DATA_FILES = ("frf", "static", "rms", "flutter")
#: A dataset file may be at most this large.
MAX_FILE_BYTES = textfile.MAX_FILE_BYTES
#: ``[noise]`` keys of dataset.toml: meaning and range.
NOISE_KEYS = {
    "static_pitch_deg": ("standard deviation of a static pitch reading, deg", ranges.NOISE_DEG),
    "rms_log": ("standard deviation of ln(rms_g)", ranges.NOISE_RELATIVE),
    "flutter_q_rel": ("relative standard deviation of the flutter dynamic pressure", ranges.NOISE_RELATIVE),
    "flutter_frequency_rel": ("relative standard deviation of the flutter frequency", ranges.NOISE_RELATIVE),
    "frf_log_magnitude": ("standard deviation of ln|G| of a frequency-response point", ranges.NOISE_RELATIVE),
    "frf_phase_deg": ("standard deviation of a frequency-response phase, deg", ranges.NOISE_DEG),
}
#: Top-level keys of dataset.toml (``noise`` is the table above).
TOML_KEYS = ("name", "description", "mach", "velocity_fps", "noise")
#: The columns dataset.toml may give for rows that lack them.
DATASET_DEFAULTS = ("mach", "velocity_fps")
#: Columns a file may have beyond its required ones and defaults.
OPTIONAL_COLUMNS = ("coherence",)
#: A static deflection column, of any surface (the model's or another's).
SURFACE_COLUMN = re.compile(r"delta_[a-z][a-z0-9]*_deg")
#: The static file needs the deflection columns of this many of the model's
#: first surfaces (the paper's Table 6 gives TE and US); the others may be absent (zero).
REQUIRED_STATIC_SURFACES = 2
#: Words of a column name that say nothing of which column it is (units, and the
#: word every deflection column has), and words that name the same thing.
#: Words that qualify a quantity without changing which it is are left out too.
_GENERIC_WORDS = frozenset(
    {"deg", "rad", "fps", "psf", "hz", "g", "s", "ft", "delta", "number", "meas", "measured", "true", "actual"}
)
_SAME_WORD = {"speed": "velocity", "vel": "velocity", "airspeed": "velocity", "coh": "coherence"}
#: Longest dataset name, characters.
MAX_NAME_LENGTH = 200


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
    """Static pitch readings, one row per condition. ``deflections_deg`` is
    (n_rows, n_surfaces), columns in ``surfaces`` order (the model's);
    ``delta_<surface>_deg`` gives one column (``delta_te_deg``, ...)."""

    mach: np.ndarray
    q_psf: np.ndarray
    theta_t_deg: np.ndarray
    surfaces: tuple[str, ...]
    deflections_deg: np.ndarray
    pitch_deg: np.ndarray
    decimals: int

    def __len__(self) -> int:
        return len(self.q_psf)

    def deflection_deg(self, surface: str) -> np.ndarray:
        """The deflection (deg) of one surface in every row."""
        return self.deflections_deg[:, self.surfaces.index(surface)]

    def __getattr__(self, name: str) -> np.ndarray:
        surfaces = self.__dict__.get("surfaces", ())
        match = re.fullmatch(r"delta_(\w+)_deg", name)
        if match and match.group(1) in surfaces:
            return self.deflection_deg(match.group(1))
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def baselines(self) -> np.ndarray:
        """For each row, the row it is an increment from, or −1.

        A row with one surface deflected is paired with a row at the same
        Mach number and turntable angle, q̄ within 3 %, and every surface at
        zero — the comparison the paper makes (Table 6: Δθ(δ_TE), Δθ(δ_US))."""
        deflections = self.deflections_deg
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


@dataclass(frozen=True)
class Names:
    """The names a dataset may use: the model's surfaces, outputs and sensors."""

    surfaces: tuple[str, ...]
    outputs: tuple[str, ...]
    sensors: tuple[str, ...]

    @classmethod
    def of(cls, model: Model) -> Names:
        return cls(tuple(model.surface_names), tuple(model.output_names), tuple(model.sensor_names))


# ---------------------------------------------------------------- reading files


def _closest(word: str, choices: Sequence[str]) -> str:
    """' (did you mean X?)' for the closest of ``choices``, or ''."""
    match = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


def read_text(path: Path) -> str | None:
    """The text of a dataset file, or None if there is none (``textfile.read_text``,
    named by the file's name)."""
    return textfile.read_text(path, path.name, DatasetError, MAX_FILE_BYTES)


def _records(name: str, text: str) -> list[tuple[int, list[str]]]:
    """CSV records with the line each starts on; quoting errors name that line."""
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    records = []
    start = 1
    while True:
        try:
            cells = next(reader)
        except StopIteration:
            return records
        except csv.Error as error:
            reason = "a quoted field is not closed" if "end of data" in str(error) else f"not valid CSV ({error})"
            raise DatasetError(f"{name}, line {start}: {reason}") from None
        if any("\x00" in cell for cell in cells):  # (this Python's csv module reads a NUL as a character)
            raise DatasetError(f"{name}, line {start}: contains a NUL character")
        records.append((start, cells))
        start = reader.line_num + 1


def _words(column: str) -> set[str]:
    """The words of a column name that say which column it is (``_GENERIC_WORDS`` left out)."""
    words = {_SAME_WORD.get(word, word) for word in re.split(r"[^a-z0-9]+", column.lower()) if word}
    return words - _GENERIC_WORDS


def _alike(words: set[str], others: set[str]) -> bool:
    """Every word of one is a word of the other (``delta_ls`` of ``delta_ls_deg``, ``speed_fps``
    of ``velocity_fps``), not merely one in common (``fan_speed_rpm`` is another quantity)."""
    return bool(words) and words <= others


class _Table:
    """Rows of one CSV file with checked access to typed cells. ``defaults``
    (from dataset.toml) stand in for an absent column or an empty cell."""

    def __init__(self, path: Path, text: str, required: tuple[str, ...], defaults: Mapping[str, object]):
        self.name = path.name
        if not text.strip():
            raise DatasetError(f"{self.name}, line 1: the file is empty")
        records = [(line, cells) for line, cells in _records(self.name, text) if any(c.strip() for c in cells)]
        if not records:
            raise DatasetError(f"{self.name}, line 1: the file has no header")
        (header_line, header_cells), rows = records[0], records[1:]
        header = [cell.strip() for cell in header_cells]
        if header[0].startswith("#"):  # (found by review: a comment was refused as a header missing its columns)
            raise DatasetError(
                f"{self.name}, line {header_line}: {header[0][:40]!r} is a comment: a data file has none "
                "(its first line is the header row; a note can go in a column of its own: extra columns are ignored)"
            )
        seen = set()
        for number, column in enumerate(header, start=1):
            if column in seen and not column:
                raise DatasetError(f"{self.name}, line {header_line}, column {number}: a second column with no name")
            if column in seen:
                raise DatasetError(f"{self.name}, line {header_line}, column {column}: column given twice")
            seen.add(column)
        self.defaults = dict(defaults)
        known = (*required, *OPTIONAL_COLUMNS, *self.defaults)
        for number, column in enumerate(header, start=1):
            # extra columns are ignored, but not a near-miss of a known one; a surface's deflection
            # (delta_le_deg) is a well-formed column of a surface this model does not have
            if column not in known and column != column.lower() and SURFACE_COLUMN.fullmatch(column.lower()):
                raise DatasetError(  # (delta_US_deg: a deflection column in capitals would be ignored)
                    f"{self.name}, line {header_line}, column {number}: unknown column {column!r} "
                    f"(did you mean {column.lower()}? column names are exact and lower case)"
                )
            if column not in known and not SURFACE_COLUMN.fullmatch(column):
                near = [k for k in known if k.lower() == column.lower() and k not in seen]
                near = near or difflib.get_close_matches(column, [k for k in known if k not in seen], n=1, cutoff=0.85)
                if near:
                    raise DatasetError(
                        f"{self.name}, line {header_line}, column {number}: unknown column {column!r} "
                        f"(did you mean {near[0]}? column names are exact and lower case)"
                    )
        self._check_stand_ins(header, header_line, known)
        for column in required:
            if column not in seen and column not in self.defaults:
                hint = f" (or give {column} in dataset.toml)" if column in DATASET_DEFAULTS else ""
                raise DatasetError(f"{self.name}, line {header_line}, column {column}: missing required column{hint}")
        self.header = header
        self.rows: list[tuple[int, dict[str, str]]] = []
        for line, cells in rows:
            if len(cells) != len(header):
                raise DatasetError(f"{self.name}, line {line}: {len(cells)} fields, the header has {len(header)}")
            self.rows.append((line, {h: c.strip() for h, c in zip(header, cells, strict=True)}))
        if not self.rows:
            raise DatasetError(f"{self.name}, line {header_line + 1}: the file has a header but no data")

    def _check_stand_ins(self, header: list[str], header_line: int, known) -> None:
        """An extra column is ignored, but not one that names what an absent column
        stands for (``delta_ls``, ``ls_deg`` beside no ``delta_ls_deg``: LS would be
        taken as undeflected; ``speed_fps`` beside no ``velocity_fps``: dataset.toml's
        speed would be used): its words, units and qualifiers left out, are that
        column's (``_alike``)."""
        absent = [k for k in (*self.defaults, *OPTIONAL_COLUMNS) if k not in header]
        for number, column in enumerate(header, start=1):
            if column in known or SURFACE_COLUMN.fullmatch(column):
                continue
            for meant in absent:
                if _alike(_words(column), _words(meant)):
                    if meant in DATASET_DEFAULTS:
                        instead = f"dataset.toml's {meant} = {self.defaults[meant]!r} is used"
                    elif meant in self.defaults:
                        instead = f"it is taken as {self.defaults[meant]!r}"
                    else:
                        instead = "none is used"
                    raise DatasetError(
                        f"{self.name}, line {header_line}, column {number}: unknown column {column!r} where there is "
                        f"no {meant} column ({instead}): name it {meant} if it is that, or give it another name"
                    )

    def has(self, column: str) -> bool:
        return column in self.header or column in self.defaults

    def number(self, line: int, row: dict[str, str], column: str, allowed: Range) -> float:
        """The cell as a number in ``allowed`` (the column's default if it is absent or empty)."""
        text = row.get(column, "")
        if not text and column in self.defaults:
            return float(self.defaults[column])
        if not text:
            raise DatasetError(f"{self.name}, line {line}, column {column}: empty; a number is needed")
        try:
            return float(allowed.verify(text))
        except ValueError as error:
            raise DatasetError(f"{self.name}, line {line}, column {column}: {error}") from None

    def name_in(self, line: int, row: dict[str, str], column: str, allowed: tuple[str, ...]) -> str:
        text = row[column].strip().lower()
        if text not in allowed:
            raise DatasetError(
                f"{self.name}, line {line}, column {column}: unknown name {row[column]!r} "
                f"(one of {', '.join(allowed)}){_closest(text, allowed)}"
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


# ---------------------------------------------------------------- dataset.toml


def _toml_number(file: str, key: str, value: object, allowed: Range) -> float:
    where = f"{file}, key {key}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DatasetError(f"{where}: must be a number, got {value!r}")
    try:
        return float(allowed.check(value, where))
    except InputError as error:
        raise DatasetError(str(error)) from None


def _toml_text(file: str, key: str, value: object, longest: int | None) -> str:
    if not isinstance(value, str):
        raise DatasetError(f"{file}, key {key}: must be a string, got {value!r}")
    if longest is not None and ("\n" in value or len(value) > longest):
        raise DatasetError(f"{file}, key {key}: must be one line of at most {longest} characters")
    return value


def read_toml(path: Path) -> dict:
    """dataset.toml checked key by key ({} if there is none)."""
    text = read_text(path)
    if text is None:
        return {}
    file = path.name
    ranges.check_toml_numbers(text, file, DatasetError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise DatasetError(f"{file}: {error}") from None
    for key in data:
        if key not in TOML_KEYS:
            raise DatasetError(f"{file}: unknown key {key!r}{_closest(key, TOML_KEYS)}; known: {', '.join(TOML_KEYS)}")
    meta: dict = {}
    if "name" in data:
        meta["name"] = _toml_text(file, "name", data["name"], MAX_NAME_LENGTH)
    if "description" in data:
        meta["description"] = _toml_text(file, "description", data["description"], None)
    if "mach" in data:
        meta["mach"] = _toml_number(file, "mach", data["mach"], ranges.MACH)
    if "velocity_fps" in data:
        meta["velocity_fps"] = _toml_number(file, "velocity_fps", data["velocity_fps"], ranges.SPEED_FPS)
    noise = data.get("noise", {})
    if not isinstance(noise, dict):
        raise DatasetError(f"{file}, key noise: must be a table ([noise]), got {noise!r}")
    meta["noise"] = {}
    for key, value in noise.items():
        if key not in NOISE_KEYS:
            raise DatasetError(
                f"{file}: [noise] unknown key {key!r}{_closest(key, tuple(NOISE_KEYS))}; known: {', '.join(NOISE_KEYS)}"
            )
        meta["noise"][key] = _toml_number(file, f"noise.{key}", value, NOISE_KEYS[key][1])
    return meta


# ---------------------------------------------------------------- the dataset


def load_dataset(folder: str | Path, model: Model | None = None) -> Dataset:
    """Read and check a measured dataset folder. Surface, output and sensor
    names are those of ``model`` (default: the paper's, ``load_model()``)."""
    if not str(folder).strip():  # (Path("") is the current folder)
        raise DatasetError("the dataset folder's name is empty: give a folder")
    folder = Path(folder)
    try:
        is_folder = folder.is_dir()
    except OSError:
        is_folder = False
    if not is_folder:
        raise DatasetError(f"{folder}: not a dataset folder")
    if model is None:
        from bact_symbolic import load_model

        model = load_model()
    names = Names.of(model)
    meta = read_toml(folder / "dataset.toml")
    defaults = {k: meta[k] for k in DATASET_DEFAULTS if k in meta}
    texts = {kind: read_text(folder / f"{kind}.csv") for kind in DATA_FILES}
    if all(text is None for text in texts.values()):
        raise DatasetError(f"{folder}: no frf.csv, static.csv, rms.csv or flutter.csv")

    def table(kind: str, required: tuple[str, ...], extra: Mapping[str, object] | None = None) -> _Table:
        return _Table(folder / f"{kind}.csv", texts[kind], required, {**defaults, **(extra or {})})

    return Dataset(
        path=folder,
        name=meta.get("name", folder.name),
        description=meta.get("description", ""),
        mach=meta.get("mach"),
        velocity_fps=meta.get("velocity_fps"),
        channels=_load_frf(table, names) if texts["frf"] is not None else (),
        static=_load_static(table, names) if texts["static"] is not None else None,
        rms=_load_rms(table, names) if texts["rms"] is not None else None,
        flutter=_load_flutter(table) if texts["flutter"] is not None else None,
        noise=meta.get("noise", {}),
    )


def _load_frf(table, names: Names) -> tuple[Channel, ...]:
    frf = table("frf", ("q_psf", "velocity_fps", "input", "output", "frequency_hz", "magnitude", "phase_deg"))
    coherent = frf.has("coherence")
    groups: dict[tuple, list] = {}
    for line, row in frf.rows:
        key = (
            frf.number(line, row, "q_psf", ranges.Q_PSF),
            frf.number(line, row, "velocity_fps", ranges.SPEED_FPS),
            frf.name_in(line, row, "input", names.surfaces),
            frf.name_in(line, row, "output", names.outputs),
        )
        values = (
            frf.number(line, row, "frequency_hz", ranges.FREQUENCY_HZ.positive),
            frf.number(line, row, "magnitude", ranges.FRF_MAGNITUDE),
            frf.number(line, row, "phase_deg", ranges.PHASE_DEG),
            frf.number(line, row, "coherence", ranges.COHERENCE) if coherent else math.nan,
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
            raise DatasetError(f"frf.csv, line {line}, column frequency_hz: frequency repeated in one channel")
        if not ranges.POINTS.contains(len(points)):
            raise DatasetError(
                f"frf.csv, line {int(data[0, 4])}: the channel {inp}→{out} at {q:g} psf, {velocity:g} fps has "
                f"{len(points)} frequencies; a channel needs {ranges.POINTS} (the point count range)"
            )
        coherence = data[:, 3] if coherent else None
        channels.append(
            Channel(q, velocity, inp, out, frequencies, data[:, 1], data[:, 2], coherence, data[:, 4].astype(int))
        )
    order = names.surfaces, names.outputs
    channels.sort(key=lambda c: (c.velocity_fps, c.q_psf, order[0].index(c.input), order[1].index(c.output)))
    return tuple(channels)


def _load_static(table, names: Names) -> StaticData:
    surfaces = names.surfaces
    columns = [f"delta_{surface}_deg" for surface in surfaces]
    required = ("mach", "q_psf", "theta_t_deg", *columns[:REQUIRED_STATIC_SURFACES], "pitch_deg")
    static = table("static", required, dict.fromkeys(columns[REQUIRED_STATIC_SURFACES:], 0.0))
    absent = [column for column in static.header if SURFACE_COLUMN.fullmatch(column) and column not in columns]
    mach, q, theta_t, deflections, pitch = [], [], [], [], []
    for line, row in static.rows:
        mach.append(static.number(line, row, "mach", ranges.MACH))
        q.append(static.number(line, row, "q_psf", ranges.Q_PSF))
        theta_t.append(static.number(line, row, "theta_t_deg", ranges.ANGLE_DEG))
        deflections.append([static.number(line, row, column, ranges.ANGLE_DEG) for column in columns])
        for column in absent:  # a surface the model lacks: only undeflected is the row a condition of the model
            if row[column] and static.number(line, row, column, ranges.ANGLE_DEG) != 0.0:
                raise DatasetError(
                    f"{static.name}, line {line}, column {column}: {row[column]} deg deflects a surface the model "
                    f"does not have (its surfaces: {', '.join(surfaces)}); the model can only be compared where "
                    "it is 0"
                )
        pitch.append(static.number(line, row, "pitch_deg", ranges.ANGLE_DEG))
    return StaticData(
        mach=np.array(mach),
        q_psf=np.array(q),
        theta_t_deg=np.array(theta_t),
        surfaces=surfaces,
        deflections_deg=np.array(deflections, dtype=float).reshape(len(q), len(surfaces)),
        pitch_deg=np.array(pitch),
        decimals=static.decimals("pitch_deg"),
    )


def _load_rms(table, names: Names) -> RmsData:
    rms = table("rms", ("q_psf", "velocity_fps", "sensor", "rms_g"))
    q, velocity, sensor, level = [], [], [], []
    for line, row in rms.rows:
        q.append(rms.number(line, row, "q_psf", ranges.Q_PSF))
        velocity.append(rms.number(line, row, "velocity_fps", ranges.SPEED_FPS))
        sensor.append(rms.name_in(line, row, "sensor", names.sensors))
        level.append(rms.number(line, row, "rms_g", ranges.RMS_G))
    return RmsData(np.array(q), np.array(velocity), tuple(sensor), np.array(level))


def _load_flutter(table) -> FlutterData:
    flutter = table("flutter", ("mach", "velocity_fps", "q_psf", "frequency_hz"))
    mach, velocity, q, frequency = [], [], [], []
    for line, row in flutter.rows:
        mach.append(flutter.number(line, row, "mach", ranges.MACH))
        velocity.append(flutter.number(line, row, "velocity_fps", ranges.SPEED_FPS))
        q.append(flutter.number(line, row, "q_psf", ranges.Q_PSF.positive))
        frequency.append(flutter.number(line, row, "frequency_hz", ranges.FLUTTER_FREQUENCY_HZ))
    return FlutterData(np.array(mach), np.array(velocity), np.array(q), np.array(frequency))
