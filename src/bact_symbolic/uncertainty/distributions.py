"""Parameter samples: stated distributions (an uncertainty TOML file) or
given rows (a CSV file). The file formats are in docs/uncertainty-file.md.

Uncertainty file, one table per parameter (names: ``model.parameter_names``)::

    [parameters.K_theta]
    distribution = "normal"      # mean (default: the model's value), std > 0
    std = 150.0

    [parameters.C_Malpha]
    distribution = "uniform"     # low < high
    low = 1.4
    high = 1.6

    [parameters.zeta_theta]
    distribution = "lognormal"   # mean (default: the model's value) != 0, std > 0
    std = 0.0003

``std`` may instead be given as ``relative_std`` (a fraction of |mean|).
A lognormal parameter X has X/mean lognormal with mean 1: ln(X/mean) is
normal with σ² = ln(1 + (std/mean)²) and mean −σ²/2, so X has the given
mean and standard deviation and never changes sign.

Each parameter draws from its own stream, seeded by (seed, parameter
name): adding or reordering parameters does not change the others' draws.
"""

from __future__ import annotations

import csv
import difflib
import math
import re
import tomllib
import zlib
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bact_symbolic import ranges, textfile
from bact_symbolic.errors import InputError
from bact_symbolic.model import Model, first_not_positive, not_positive
from bact_symbolic.parameters import REFERENCE_SPEED, REFERENCE_SPEED_FIXED

KINDS = {
    "normal": ("mean", "std", "relative_std"),
    "uniform": ("low", "high"),
    "lognormal": ("mean", "std", "relative_std"),
}


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution; ``mean``/``std`` for normal and
    lognormal, ``low``/``high`` for uniform (unused fields NaN)."""

    parameter: str
    kind: str
    mean: float = math.nan
    std: float = math.nan
    low: float = math.nan
    high: float = math.nan
    #: Whether the file states the law's center (a uniform's bounds, a given mean): the model's value
    #: (and a ``--set`` of it) then plays no part in the draws.
    own_center: bool = False

    def sample(self, count: int, seed: int) -> np.ndarray:
        """``count`` draws, reproducible from ``seed``."""
        rng = np.random.default_rng([int(seed), zlib.crc32(self.parameter.encode())])  # (every bit of the seed)
        if self.kind == "normal":
            return rng.normal(self.mean, self.std, count)
        if self.kind == "uniform":
            return rng.uniform(self.low, self.high, count)
        sigma2 = math.log1p((self.std / self.mean) ** 2)
        return self.mean * np.exp(rng.normal(-0.5 * sigma2, math.sqrt(sigma2), count))

    def describe(self) -> str:
        if self.kind == "uniform":
            return f"{self.parameter}: uniform on [{self.low:g}, {self.high:g}]"
        return f"{self.parameter}: {self.kind}, mean {self.mean:g}, std {self.std:g}"


@dataclass(frozen=True)
class Samples:
    """Values (n, len(parameters)) of the varied parameters, one row per
    sample; every other parameter keeps the model's value."""

    parameters: tuple[str, ...]
    values: np.ndarray
    source: str

    def __len__(self) -> int:
        return self.values.shape[0]


def unknown_parameter(name: str, known: tuple[str, ...]) -> str:
    """'unknown parameter X; closest: A, B' (or the first few known names)."""
    close = difflib.get_close_matches(name, known, n=3, cutoff=0.5)
    hint = f"closest: {', '.join(close)}" if close else f"known: {', '.join(known[:8])}, ..."
    return f"unknown parameter {name!r}; {hint}"


def _read(path: Path) -> str:
    """The file's text (``textfile.read_text``: a UTF-8 regular file of bounded size)."""
    text = textfile.read_text(path)
    if text is None:
        raise InputError(f"{path}: no such file")
    return text


def load_uncertainty(path: str | Path, model: Model, velocity_fps: float | None = None) -> tuple[Distribution, ...]:
    """The distributions of an uncertainty TOML file, checked against the model's parameter names;
    a mean not given is the parameter's value at ``velocity_fps`` (the Table 4 column nearest it)."""
    path = Path(path)
    text = _read(path)
    ranges.check_toml_numbers(text, str(path))
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: not valid TOML: {error}") from None
    extra = sorted(set(document) - {"parameters"})
    if extra:
        raise InputError(f"{path}: unknown top-level key(s) {', '.join(extra)}: expected [parameters.NAME] tables")
    tables = document.get("parameters")
    if not isinstance(tables, dict) or not tables:
        raise InputError(f"{path}: no [parameters.NAME] table")
    known = tuple(model.parameter_names)
    vector = model.parameter_vector() if velocity_fps is None else model.parameter_vector(velocity_fps)
    nominal = dict(zip(known, np.asarray(vector, dtype=float), strict=True))
    positive = model.positive_parameters
    return tuple(_distribution(path, name, table, known, nominal, positive) for name, table in tables.items())


def _as_written(value) -> str:
    """A TOML value as a file would show it, for an error (not Python's repr: found by review,
    a date read "datetime.date(1979, 5, 27)"): a string quoted, a date or time as written,
    a table or array by its kind."""
    if isinstance(value, str):
        return '"' + value.replace('"', '\\"') + '"'
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, bool):
        return "true" if value else "false"
    if hasattr(value, "isoformat"):
        return f"the date/time {value.isoformat()}"
    return str(value)


def _distribution(path: Path, name: str, table, known, nominal, positive=()) -> Distribution:
    where = f"{path}: [parameters.{name}]"
    if name not in known:
        raise InputError(f"{where}: {unknown_parameter(name, known)}")
    if name == REFERENCE_SPEED:
        raise InputError(f"{where}: {REFERENCE_SPEED_FIXED}")
    if not isinstance(table, dict):
        raise InputError(f"{where}: must be a table with 'distribution' and its values")
    kind = table.get("distribution")
    if kind is None:
        raise InputError(f"{where}: no distribution: give distribution = one of {', '.join(KINDS)}")
    if not isinstance(kind, str) or kind not in KINDS:
        raise InputError(f"{where}: distribution must be one of {', '.join(KINDS)}, got {_as_written(kind)}")
    allowed = KINDS[kind]
    extra = sorted(set(table) - {"distribution", *allowed})
    if extra:
        raise InputError(f"{where}: unknown key(s) {', '.join(extra)} for {kind} (allowed: {', '.join(allowed)})")
    values = {}
    for key in allowed:
        if key in table:
            value = table[key]
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise InputError(f"{where}: {key} must be a finite number, got {_as_written(value)}")
            limit = ranges.NOISE_RELATIVE if key == "relative_std" else ranges.PARAMETER
            values[key] = float(limit.check(value, f"{where}: {key}"))
    if kind == "uniform":
        missing = [key for key in ("low", "high") if key not in values]
        if missing:
            raise InputError(f"{where}: uniform needs {' and '.join(missing)}")
        if not values["low"] < values["high"]:
            raise InputError(f"{where}: need low < high, got {values['low']:g} >= {values['high']:g}")
        if name in positive and not values["low"] > 0:
            raise InputError(f"{where}: low: {not_positive(name, values['low'])}")
        return Distribution(name, kind, low=values["low"], high=values["high"], own_center=True)
    mean = values.get("mean", float(nominal[name]))
    if name in positive and not mean > 0:
        raise InputError(f"{where}: mean: {not_positive(name, mean)}")
    if ("std" in values) == ("relative_std" in values):
        raise InputError(f"{where}: give exactly one of std and relative_std")
    if kind == "lognormal" and mean == 0:
        given = "mean = 0 is given" if "mean" in values else "the model's value is 0: give mean"
        raise InputError(f"{where}: a lognormal needs a nonzero mean ({given})")
    std = values["std"] if "std" in values else values["relative_std"] * abs(mean)
    if not std > 0:
        why = " (relative_std of a mean of 0: give std, or a nonzero mean)" if mean == 0 else ""
        raise InputError(f"{where}: the standard deviation must be positive, got {std:g}{why}")
    return Distribution(name, kind, mean=mean, std=std, own_center="mean" in values)


def sample_parameters(
    distributions: tuple[Distribution, ...], count: int, seed: int, source: str = "", positive: Collection[str] = ()
) -> Samples:
    """``count`` samples of every distribution (seeded per parameter), from ``source`` (the
    uncertainty file); a draw outside the parameter value range (that of --set and of a
    samples file's cells), or not > 0 for a parameter of ``positive`` (the model's
    ``positive_parameters``), is refused, naming the source's table."""
    if int(count) != count or count < 1:
        raise InputError(f"--samples must be a positive integer, got {count!r}")
    if int(seed) != seed or seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {seed!r}")
    values = np.stack([d.sample(int(count), int(seed)) for d in distributions], axis=1)
    inside = (values >= ranges.PARAMETER.low) & (values <= ranges.PARAMETER.high)  # (a closed range; NaN is outside)
    for column, law in enumerate(distributions):
        outside = np.nonzero(~inside[:, column])[0]
        if outside.size:
            row = int(outside[0])
            raise InputError(
                f"{source + ': ' if source else ''}[parameters.{law.parameter}]: draw {row + 1} of {count}: "
                f"{ranges.PARAMETER.refusal(f'{values[row, column]:.6g}')}; give a narrower distribution"
            )
        row = first_not_positive(values[:, column]) if law.parameter in positive else None
        if row is not None:
            raise InputError(
                f"{source + ': ' if source else ''}[parameters.{law.parameter}]: draw {row + 1} of {count}: "
                f"{not_positive(law.parameter, values[row, column])}; give a narrower normal, or a lognormal"
            )
    return Samples(tuple(d.parameter for d in distributions), values, source or "distributions")


def load_samples_csv(path: str | Path, model: Model) -> Samples:
    """Rows of a CSV file whose header names parameters (``model.parameter_names``).

    Blank lines and lines starting with ``#`` are skipped; every cell must be a finite number."""
    path = Path(path)
    text = _read(path)
    # lines as the CSV reader counts them (\r\n, \r or \n; not str.splitlines' form feeds)
    lines = [(number, line) for number, line in enumerate(re.split(r"\r\n|\r|\n", text), start=1)]
    lines = [(number, line) for number, line in lines if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{path}: empty file: expected a header of parameter names and one row per sample")
    rows = []
    for number, line in lines:  # one record per line: a quoted field may not run past its line
        try:
            rows.extend(csv.reader([line], strict=True))
        except csv.Error as error:
            raise InputError(f"{path}: line {number}: not valid CSV: {error}") from None
    header_line, header = lines[0][0], [cell.strip() for cell in rows[0]]
    # a spreadsheet's trailing comma: a last column with no name, empty in every row (found by review:
    # it was refused as "unknown parameter ''")
    trailing = len(header) > 1 and not header[-1]
    if trailing:
        header = header[:-1]
    known = tuple(model.parameter_names)
    for column, name in enumerate(header, start=1):
        if not name:
            raise InputError(f"{path}: line {header_line}, column {column}: a column with no name (name a parameter)")
        if name not in known:
            raise InputError(f"{path}: line {header_line}, column {column}: {unknown_parameter(name, known)}")
        if name == REFERENCE_SPEED:
            raise InputError(f"{path}: line {header_line}, column {column}: {REFERENCE_SPEED_FIXED}")
        if header.index(name) != column - 1:
            raise InputError(f"{path}: line {header_line}, column {column}: parameter {name!r} given twice")
    if len(rows) < 2:
        raise InputError(f"{path}: no sample rows after the header")
    values = np.empty((len(rows) - 1, len(header)))
    for r, ((number, _), row) in enumerate(zip(lines[1:], rows[1:], strict=True)):
        if trailing and len(row) == len(header) + 1:
            if row[-1].strip():
                raise InputError(f"{path}: line {number}, column {len(row)}: a value in the column with no name")
            row = row[:-1]
        if len(row) != len(header):
            raise InputError(f"{path}: line {number}: {len(row)} values for {len(header)} columns")
        for column, cell in enumerate(row):
            where = f"{path}: line {number}, column {column + 1} ({header[column]})"
            values[r, column] = ranges.PARAMETER.check(cell, where)
            if header[column] in model.positive_parameters and not values[r, column] > 0:
                raise InputError(f"{where}: {not_positive(header[column], values[r, column])}")
    return Samples(tuple(header), values, str(path))
