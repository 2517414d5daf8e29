"""Parameter values of a model: scalars by name (Tables 1–3 and 5 of the
paper for the shipped model) and the Table 4 turbulence rows, read from a
TOML parameter file into an immutable object.

Which names a model needs is the generated model's business
(``PARAMETER_NAMES``); ``bact_symbolic.model.Model`` checks that each has a
value and refuses unknown overrides. The file format: any table except
``[turbulence]`` holds entries ``name = { value = ..., unit = "...", source = "..." }``;
``[turbulence]`` holds columns over ``reference_speed_fps``.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import numpy as np

from bact_symbolic import ranges, textfile
from bact_symbolic.errors import InputError

TURBULENCE_COLUMNS = ("alpha_t", "beta_p", "gamma_p", "L_t")
#: The parameter that carries the reference speed of the turbulence row used.
REFERENCE_SPEED = "V_ref"
TURBULENCE_NAMES = (*TURBULENCE_COLUMNS, REFERENCE_SPEED)
#: Why ``V_ref`` is never set by hand (``--set``, the API, uncertainty and samples files).
REFERENCE_SPEED_FIXED = (
    f"{REFERENCE_SPEED} is the reference speed of the Table 4 column the turbulence takes (the column nearest "
    "the flow speed, or the one rms and psd take with --reference-speed-fps): it cannot be set"
)


class ParameterError(InputError):
    """A parameter file or override is invalid; the message names it."""


@dataclass(frozen=True)
class TurbulenceRow:
    """One column of Table 4: the Eq 24 filter at one reference speed."""

    reference_speed_fps: float
    alpha_t: float
    beta_p: float
    gamma_p: float
    L_t: float


@dataclass(frozen=True)
class Parameters:
    """Scalar values by name and the turbulence rows. Units: slug, ft, lb, s, rad (see ``units``).

    The turbulence names (``TURBULENCE_NAMES``) take their values from the row
    nearest the speed unless ``values`` gives them (an override)."""

    values: Mapping[str, float]
    turbulence: tuple[TurbulenceRow, ...]
    units: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)
    sources: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)
    overridden: frozenset[str] = field(default_factory=frozenset, compare=False)
    turbulence_units: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_entries(
        cls,
        entries: Mapping[str, tuple[float, str, str]],
        turbulence: tuple[TurbulenceRow, ...],
        turbulence_units: Mapping[str, str] | None = None,
    ) -> Parameters:
        """From name → (value, unit, source)."""
        return cls(
            {name: float(value) for name, (value, _, _) in entries.items()},
            tuple(turbulence),
            {name: unit for name, (_, unit, _) in entries.items()},
            {name: source for name, (_, _, source) in entries.items()},
            turbulence_units=dict(turbulence_units or {}),
        )

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def __contains__(self, name: object) -> bool:
        return name in self.values

    def names(self) -> tuple[str, ...]:
        return tuple(self.values)

    @staticmethod
    def turbulence_names() -> tuple[str, ...]:
        return TURBULENCE_NAMES

    def scalars(self) -> dict[str, float]:
        return dict(self.values)

    def entry(self, name: str) -> tuple[float, str, str]:
        """(value, unit, source) of a scalar parameter."""
        return self.values[name], self.units.get(name) or "-", self.sources.get(name, "")

    def replace(self, source: str = "override", **overrides: float) -> Parameters:
        """A copy with some values replaced or added (and marked as overridden);
        names are checked by the model, values here (finite numbers)."""
        checked = {name: _finite(value, f"parameter {name}") for name, value in overrides.items()}
        return replace(
            self,
            values={**self.values, **checked},
            sources={**self.sources, **dict.fromkeys(checked, source)},
            overridden=self.overridden | frozenset(checked),
        )

    def turbulence_row(self, velocity_fps: float) -> TurbulenceRow:
        """The Table 4 column whose reference speed is nearest ``velocity_fps``
        (the paper: R-12 tests used the nearest air-data speed); ties go to the lower speed."""
        return min(
            self.turbulence,
            key=lambda row: (abs(row.reference_speed_fps - velocity_fps), row.reference_speed_fps),
        )


def _finite(value: object, what: str) -> float:
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]  # a 0-d array is its number
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer | np.floating):
        raise ParameterError(f"{what} must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ParameterError(f"{what} must be finite, got {value!r}")
    return number


def default_parameter_file() -> Path:
    return Path(str(resources.files("bact_symbolic.data") / "bact_parameters.toml"))


def load_parameters(path: str | Path | None = None, overrides: Mapping[str, float] | None = None) -> Parameters:
    """Read a parameter file (default: the package's Tables 1–5) and apply
    ``overrides`` (name → value)."""
    path = Path(path) if path is not None else default_parameter_file()
    text = textfile.read_text(path, error=ParameterError)  # (a non-UTF-8 byte named by line, as in every input)
    if text is None:
        raise ParameterError(f"{path}: no such parameter file")
    try:
        ranges.check_toml_numbers(text, str(path), ParameterError)
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ParameterError(f"{path}: {error}") from None
    entries: dict[str, tuple[float, str, str]] = {}
    for section, table in data.items():
        if section == "turbulence":
            continue
        # (found by review: a plain number above the first table read as a table's name; an entry
        # { value, unit, source } there, a file without its [parameters] line, as a table of them,
        # refused as "[m] unit must be a number or a table with a 'value'")
        entry_like = isinstance(table, dict) and "value" in table and set(table) <= {"value", "unit", "source"}
        if not isinstance(table, dict) or entry_like:
            raise ParameterError(
                f"{path}: {section} is outside every table: a parameter goes in a table such as [parameters]"
            )
        for name, entry in table.items():
            if isinstance(entry, int | float) and not isinstance(entry, bool):
                entry = {"value": entry}  # a plain number: the value in the model's unit
            if not isinstance(entry, dict) or "value" not in entry:
                raise ParameterError(f"{path}: [{section}] {name} must be a number or a table with a 'value'")
            if name in entries:
                raise ParameterError(f"{path}: parameter {name} given twice")
            # (found by review: `units = "ft lb/deg"` was ignored, and the value taken in the model's unit)
            unknown = sorted(set(entry) - {"value", "unit", "source"})
            if unknown:
                raise ParameterError(
                    f"{path}: [{section}] {name}: unknown key {unknown[0]!r} (an entry holds value, unit and source)"
                )
            if name == REFERENCE_SPEED:  # (found by review: it was taken, and moved the turbulence column)
                raise ParameterError(f"{path}: [{section}] {name}: {REFERENCE_SPEED_FIXED}")
            if name in TURBULENCE_COLUMNS:
                raise ParameterError(
                    f"{path}: [{section}] {name}: a Table 4 column, over the reference speeds: give it in [turbulence]"
                )
            value = _finite(entry["value"], f"{path}: [{section}] {name}")
            try:  # the range --set, samples and uncertainty files hold a value to
                ranges.PARAMETER.verify(value)
            except ValueError as error:
                raise ParameterError(f"{path}: [{section}] {name}: {error}") from None
            # (no unit given: "", the model's unit; a file that names one is checked against the model's)
            entries[name] = (value, str(entry.get("unit", "")), str(entry.get("source", "")))
    turbulence = _turbulence_rows(data.get("turbulence"), path)
    units = data["turbulence"].get("units", {})
    parameters = Parameters.from_entries(entries, turbulence, units if isinstance(units, dict) else {})
    return parameters.replace(**overrides) if overrides else parameters


def _turbulence_rows(table: object, path: Path) -> tuple[TurbulenceRow, ...]:
    if not isinstance(table, dict):
        raise ParameterError(f"{path}: missing section [turbulence]")
    columns = ("reference_speed_fps", *TURBULENCE_COLUMNS)
    unknown = sorted(set(table) - {*columns, "units", "source"})
    if unknown:
        raise ParameterError(
            f"{path}: [turbulence] unknown key {unknown[0]!r} (it holds {', '.join(columns)}, units and source; "
            "a parameter written after the table lands in it: put it above)"
        )
    lists = {}
    for name in columns:
        column = table.get(name)
        if not isinstance(column, list) or not column:
            raise ParameterError(f"{path}: [turbulence] {name} must be a non-empty list")
        lists[name] = [_finite(v, f"{path}: [turbulence] {name}") for v in column]
    lengths = {len(v) for v in lists.values()}
    if len(lengths) != 1:
        raise ParameterError(f"{path}: [turbulence] columns have different lengths")
    rows = tuple(TurbulenceRow(*values) for values in zip(*(lists[n] for n in columns), strict=True))
    if any(row.reference_speed_fps <= 0 for row in rows):
        raise ParameterError(f"{path}: [turbulence] reference_speed_fps must be positive")
    speeds = [row.reference_speed_fps for row in rows]
    if len(set(speeds)) != len(speeds):
        twice = next(speed for speed in speeds if speeds.count(speed) > 1)
        raise ParameterError(f"{path}: [turbulence] reference_speed_fps {twice:g} is given twice (which column is it?)")
    return rows


def _toml_string(text: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's)."""
    import json

    return json.dumps(text, ensure_ascii=False)


def _numbers(values: Iterable[float]) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def dump_parameters(parameters: Parameters, title: str, names: Iterable[str] | None = None) -> str:
    """The parameter file of ``parameters`` (the format ``load_parameters`` reads);
    ``names`` (default: all) in order."""
    lines = [f"# {title}.", "# Units: slug, ft, lb, s, rad. Read by bact_symbolic.parameters.load_parameters.", ""]
    lines.append("[parameters]")
    for name in names if names is not None else parameters.names():
        value, unit, source = parameters.entry(name)
        lines.append(f"{name} = {{ value = {value!r}, unit = {_toml_string(unit)}, source = {_toml_string(source)} }}")
    rows = parameters.turbulence
    lines += ["", "[turbulence] # Table 4: the row nearest the speed is used"]
    lines.append(f"reference_speed_fps = {_numbers(r.reference_speed_fps for r in rows)}")
    for column in TURBULENCE_COLUMNS:
        lines.append(f"{column} = {_numbers(getattr(r, column) for r in rows)}")
    units = ", ".join(f"{k} = {_toml_string(v)}" for k, v in parameters.turbulence_units.items())
    lines.append(f"units = {{ {units} }}" if units else "units = {}")
    return "\n".join(lines) + "\n"
