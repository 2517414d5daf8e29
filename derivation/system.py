"""The system declaration file (``bact-system.toml``): the control surfaces and
accelerometers of a wing of the BACT family, and the augmentations switched on.

    system = load_system()                   # the shipped derivation/bact-system.toml
    system = load_system("my-system.toml")   # any file of the same form

Reading checks everything and refuses a bad file with one line naming the
file, the table and the key. Surface ``j`` and sensor ``s`` name their
parameters (``C_Ldelta_j``, ``k_j``, ``d_s``, ...); see the shipped file.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

from bact_symbolic import ranges, textfile
from bact_symbolic.errors import InputError

#: Keys of a surface table, and the parameter stems its optional ``values`` may set.
SURFACE_KEYS = ("label", "abbreviation", "latex", "values")
SURFACE_VALUE_STEMS = (
    "s_hdelta", "s_thetadelta", "C_Ldelta", "C_Mdelta", "C_Ldeltadot", "C_Mdeltadot", "k", "zeta", "omega",
)  # fmt: skip
SENSOR_KEYS = ("label", "abbreviation", "latex", "side", "values")
SENSOR_VALUE_STEMS = ("d",)
SYSTEM_KEYS = ("name", "title")
TOP_LEVEL = ("system", "surfaces", "sensors", "augmentations")
#: Names the derivation uses for other signals: no surface or sensor may take them.
RESERVED = ("pitch", "plunge", "eta", "h", "theta", "xi", "wing")  # (xi: the structural mode's coordinate)
NAME = re.compile(r"[a-z][a-z0-9]*")


class SystemFileError(InputError):
    """A system file is refused; the message names the file, table and key."""


@dataclass(frozen=True)
class Surface:
    """A control surface: a rigid body hinged to the wing, driven by an actuator."""

    name: str
    label: str
    abbreviation: str
    latex: str
    values: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Sensor:
    """An accelerometer at station ``d_<name>`` on the wing, on an inboard or outboard span station."""

    name: str
    label: str
    abbreviation: str
    latex: str
    side: str
    values: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class AugmentationSpec:
    """An augmentation switched on in the file: its id and options (sorted key, value pairs)."""

    id: str
    options: tuple[tuple[str, int], ...] = ()


@dataclass(frozen=True)
class System:
    """A parsed, checked system file."""

    name: str
    title: str
    surfaces: tuple[Surface, ...]
    sensors: tuple[Sensor, ...]
    augmentations: tuple[AugmentationSpec, ...] = ()
    text: str = field(default="", compare=False, repr=False)
    source: str = field(default="system file", compare=False, repr=False)  # (the file, as messages name it)

    @property
    def surface_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.surfaces)

    @property
    def sensor_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.sensors)

    @property
    def sides(self) -> tuple[str, ...]:
        """The sensors' span stations, in order of first appearance."""
        return tuple(dict.fromkeys(s.side for s in self.sensors))

    def surface(self, name: str) -> Surface:
        return next(s for s in self.surfaces if s.name == name)

    def sensor(self, name: str) -> Sensor:
        return next(s for s in self.sensors if s.name == name)

    def parameter_values(self) -> dict[str, float]:
        """The values the file itself gives (``values`` tables), by full parameter name."""
        values = {}
        for item in (*self.surfaces, *self.sensors):
            values |= {f"{stem}_{item.name}": value for stem, value in item.values}
        return values

    def with_augmentations(self, *specs: AugmentationSpec) -> System:
        """This system with further augmentations (an id already present takes the new options);
        its ``text`` becomes the canonical rendering."""
        merged = {a.id: a for a in self.augmentations} | {a.id: a for a in specs}
        from bact_symbolic.derivation.augmentations import canonical_order

        system = replace(self, augmentations=canonical_order(tuple(merged.values())))
        return replace(system, text=system.to_toml())

    def without_augmentations(self) -> System:
        system = replace(self, augmentations=())
        return replace(system, text=system.to_toml()) if self.augmentations else replace(system, text=self.text)

    def to_toml(self) -> str:
        """The system as a file of this format (canonical: sorted as declared, no comments)."""
        lines = ["[system]", f"name = {_string(self.name)}", f"title = {_string(self.title)}"]
        for kind, items in (("surfaces", self.surfaces), ("sensors", self.sensors)):
            for item in items:
                lines += ["", f"[{kind}.{item.name}]"]
                lines += [f"label = {_string(item.label)}", f"abbreviation = {_string(item.abbreviation)}"]
                lines.append(f"latex = {_string(item.latex)}")
                if isinstance(item, Sensor):
                    lines.append(f"side = {_string(item.side)}")
                if item.values:
                    lines.append("values = { " + ", ".join(f"{k} = {v!r}" for k, v in item.values) + " }")
        if self.augmentations:
            lines += ["", "[augmentations]"]
            for spec in self.augmentations:
                options = ", ".join(f"{k} = {v}" for k, v in spec.options)
                lines.append(f"{spec.id} = {{{' ' + options + ' ' if options else ''}}}")
        return "\n".join(lines) + "\n"


def _string(text: str) -> str:
    """A TOML literal string when it can be one (LaTeX backslashes stay readable), else a basic string."""
    if "'" not in text and "\n" not in text:
        return f"'{text}'"
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def default_system_file() -> Path:
    return Path(str(resources.files("bact_symbolic.derivation") / "bact-system.toml"))


def load_system(path: str | Path | None = None) -> System:
    """Read and check a system file (default: the shipped ``bact-system.toml``)."""
    path = Path(path) if path is not None else default_system_file()
    text = textfile.read_text(path, error=SystemFileError)  # (a non-UTF-8 byte named by line, as in every input)
    if text is None:
        raise SystemFileError(f"{path}: no such system file")
    return parse_system(text, str(path))


def parse_system(text: str, where: str = "system file") -> System:
    """Parse and check the text of a system file; ``where`` names it in messages."""
    ranges.check_toml_numbers(text, where, SystemFileError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SystemFileError(f"{where}: {error}") from None
    _known(data, TOP_LEVEL, where, "")
    header = _table(data.get("system", {}), where, "[system]")
    _known(header, SYSTEM_KEYS, where, "[system] ")
    name = _text(header, "name", where, "[system]", default="bact")
    title = _text(header, "title", where, "[system]", default=name)
    surfaces = tuple(
        _surface(key, _table(value, where, f"[surfaces.{key}]"), where)
        for key, value in _table(data.get("surfaces"), where, "[surfaces]").items()
    )
    sensors = tuple(
        _sensor(key, _table(value, where, f"[sensors.{key}]"), where)
        for key, value in _table(data.get("sensors"), where, "[sensors]").items()
    )
    if not surfaces:
        raise SystemFileError(f"{where}: [surfaces] declares no surface (at least one is needed)")
    if not sensors:
        raise SystemFileError(f"{where}: [sensors] declares no accelerometer (at least one is needed)")
    shared = set(s.name for s in surfaces) & set(s.name for s in sensors)
    if shared:
        raise SystemFileError(f"{where}: {', '.join(sorted(shared))} names both a surface and a sensor")
    augmentations = _augmentations(_table(data.get("augmentations", {}), where, "[augmentations]"), where)
    system = System(name, title, surfaces, sensors, augmentations, text, where)
    from bact_symbolic.derivation.bact import name_clash

    clash = name_clash(system)
    if clash:
        raise SystemFileError(f"{where}: {clash} (rename one)")
    return system


def _known(table: Mapping, keys: tuple[str, ...], where: str, prefix: str) -> None:
    for key in table:
        if key not in keys:
            close = difflib.get_close_matches(key, keys, n=1)
            known = f" (known: {', '.join(keys)})" if keys else " (it takes none)"  # (not "known: ": review)
            hint = f" (did you mean {close[0]!r}?)" if close else known
            raise SystemFileError(f"{where}: {prefix}unknown key {key!r}{hint}")


def _table(value: object, where: str, what: str) -> dict:
    if value is None:
        raise SystemFileError(f"{where}: missing table {what}")
    if not isinstance(value, dict):
        raise SystemFileError(f"{where}: {what} must be a table")
    return value


def _text(table: Mapping, key: str, where: str, what: str, default: str | None = None) -> str:
    if key not in table:
        if default is None:
            raise SystemFileError(f"{where}: {what} needs the key {key!r}")
        return default
    value = table[key]
    if not isinstance(value, str) or not value.strip():
        raise SystemFileError(f"{where}: {what} {key} must be a non-empty string, got {value!r}")
    if any(ord(ch) < 32 or ord(ch) == 127 for ch in value):  # it is written into comments of generated code
        raise SystemFileError(
            f"{where}: {what} {key} must be one line of text without control characters, got {value!r}"
        )
    return value


def _name(key: str, where: str, kind: str) -> str:
    if not NAME.fullmatch(key):
        raise SystemFileError(
            f"{where}: [{kind}.{key}] name must be lower-case letters and digits, starting with a letter"
        )
    if key in RESERVED:
        raise SystemFileError(f"{where}: [{kind}.{key}] {key!r} is reserved (reserved: {', '.join(RESERVED)})")
    return key


def _values(table: Mapping, stems: tuple[str, ...], where: str, what: str) -> tuple[tuple[str, float], ...]:
    values = _table(table.get("values", {}), where, f"{what} values")
    _known(values, stems, where, f"{what} values: ")
    checked = []
    for stem, value in values.items():
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise SystemFileError(f"{where}: {what} values.{stem} must be a finite number, got {value!r}")
        try:
            checked.append((stem, float(ranges.PARAMETER.verify(value))))
        except ValueError as error:  # the range --set enforces
            raise SystemFileError(f"{where}: {what} values.{stem}: {error}") from None
    return tuple(checked)


def _surface(key: str, table: Mapping, where: str) -> Surface:
    what = f"[surfaces.{key}]"
    name = _name(key, where, "surfaces")
    _known(table, SURFACE_KEYS, where, f"{what} ")
    return Surface(
        name,
        _text(table, "label", where, what, default=f"{name} surface"),
        _text(table, "abbreviation", where, what, default=name.upper()),
        _text(table, "latex", where, what, default=rf"\mathrm{{{name.upper()}}}"),
        _values(table, SURFACE_VALUE_STEMS, where, what),
    )


def _sensor(key: str, table: Mapping, where: str) -> Sensor:
    what = f"[sensors.{key}]"
    name = _name(key, where, "sensors")
    _known(table, SENSOR_KEYS, where, f"{what} ")
    side = _text(table, "side", where, what, default="inboard")
    if not NAME.fullmatch(side):
        raise SystemFileError(f"{where}: {what} side must be a lower-case word such as 'inboard', got {side!r}")
    return Sensor(
        name,
        _text(table, "label", where, what, default=f"{name} accelerometer"),
        _text(table, "abbreviation", where, what, default=name.upper()),
        _text(table, "latex", where, what, default=rf"\mathrm{{{name.upper()}}}"),
        side,
        _values(table, SENSOR_VALUE_STEMS, where, what),
    )


def _augmentations(table: Mapping, where: str) -> tuple[AugmentationSpec, ...]:
    from bact_symbolic.derivation.augmentations import REGISTRY, canonical_order

    specs = []
    for key, options in table.items():
        if key not in REGISTRY:
            close = difflib.get_close_matches(key, list(REGISTRY), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else f" (known: {', '.join(REGISTRY)})"
            raise SystemFileError(f"{where}: [augmentations] unknown augmentation {key!r}{hint}")
        options = _table(options, where, f"[augmentations] {key}")
        allowed = REGISTRY[key].OPTIONS
        _known(options, tuple(allowed), where, f"[augmentations] {key}: ")
        checked = []
        for option, (lowest, highest) in allowed.items():
            value = options.get(option, lowest)
            if isinstance(value, bool) or not isinstance(value, int) or not lowest <= value <= highest:
                raise SystemFileError(
                    f"{where}: [augmentations] {key}.{option} must be an integer from {lowest} to {highest}, "
                    f"got {value!r}"
                )
            checked.append((option, value))
        specs.append(AugmentationSpec(key, tuple(checked)))
    return canonical_order(tuple(specs))
