"""The numerical parameters of the BACT model (the paper's Tables 1–5),
loaded from the package's TOML data file into a typed, immutable object."""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

#: Sections of the TOML file that hold scalar parameters.
SCALAR_SECTIONS = ("structure", "constants", "aerodynamics", "actuators", "sensors")
TURBULENCE_COLUMNS = ("alpha_t", "beta_p", "gamma_p", "L_t")
SURFACES = ("te", "us", "ls")
SENSORS = ("lei", "leo", "tei", "teo")


class ParameterError(ValueError):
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
    """Tables 1–5. Units: slug, ft, lb, s, rad (see ``units``)."""

    # Table 1: mass, stiffness, damping
    m: float
    I_theta: float
    s_htheta: float
    s_hdelta_te: float
    s_thetadelta_te: float
    s_hdelta_us: float
    s_thetadelta_us: float
    s_hdelta_ls: float
    s_thetadelta_ls: float
    K_h: float
    K_theta: float
    omega_h: float
    omega_theta: float
    zeta_h: float
    zeta_theta: float
    g: float
    # Table 2: aerodynamics
    S: float
    c: float
    l_ref: float
    C_L0: float
    C_M0: float
    C_Lalpha: float
    C_Malpha: float
    C_Lalphadot: float
    C_Malphadot: float
    C_Lq: float
    C_Mq: float
    C_Ldelta_te: float
    C_Mdelta_te: float
    C_Ldeltadot_te: float
    C_Mdeltadot_te: float
    C_Ldelta_us: float
    C_Mdelta_us: float
    C_Ldeltadot_us: float
    C_Mdeltadot_us: float
    C_Ldelta_ls: float
    C_Mdelta_ls: float
    C_Ldeltadot_ls: float
    C_Mdeltadot_ls: float
    # Table 3: actuators
    k_te: float
    zeta_te: float
    omega_te: float
    k_us: float
    zeta_us: float
    omega_us: float
    k_ls: float
    zeta_ls: float
    omega_ls: float
    # Table 5: accelerometers
    d_lei: float
    d_leo: float
    d_tei: float
    d_teo: float
    # Table 4: turbulence, one row per reference speed
    turbulence: tuple[TurbulenceRow, ...]
    units: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)
    sources: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)
    overridden: frozenset[str] = field(default_factory=frozenset, compare=False)

    @classmethod
    def scalar_names(cls) -> tuple[str, ...]:
        skip = {"turbulence", "units", "sources", "overridden"}
        return tuple(f.name for f in dataclasses.fields(cls) if f.name not in skip)

    def scalars(self) -> dict[str, float]:
        return {name: getattr(self, name) for name in self.scalar_names()}

    def replace(self, **overrides: float) -> Parameters:
        """A copy with some scalar values replaced (and marked as overridden)."""
        names = self.scalar_names()
        checked = {}
        for name, value in overrides.items():
            if name not in names:
                close = difflib.get_close_matches(name, names, n=3)
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                raise ParameterError(f"unknown parameter {name!r}{hint}")
            checked[name] = _finite(value, f"parameter {name}")
        return dataclasses.replace(self, **checked, overridden=self.overridden | frozenset(checked))

    def turbulence_row(self, velocity_fps: float) -> TurbulenceRow:
        """The Table 4 column whose reference speed is nearest ``velocity_fps``
        (the paper: R-12 tests used the nearest air-data speed)."""
        return min(
            self.turbulence,
            key=lambda row: (abs(row.reference_speed_fps - velocity_fps), row.reference_speed_fps),
        )


def _finite(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"{what} must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ParameterError(f"{what} must be finite, got {value!r}")
    return number


def default_parameter_file() -> Path:
    return Path(str(resources.files("bact_symbolic.data") / "bact_parameters.toml"))


def load_parameters(path: str | Path | None = None, overrides: Mapping[str, float] | None = None) -> Parameters:
    """Read Tables 1–5 from a TOML file (default: the package's own) and
    apply ``overrides`` (name → value)."""
    path = Path(path) if path is not None else default_parameter_file()
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ParameterError(f"{path}: no such parameter file") from None
    except tomllib.TOMLDecodeError as error:
        raise ParameterError(f"{path}: {error}") from None
    values, units, sources = {}, {}, {}
    for section in SCALAR_SECTIONS:
        table = data.get(section)
        if not isinstance(table, dict):
            raise ParameterError(f"{path}: missing section [{section}]")
        for name, entry in table.items():
            if not isinstance(entry, dict) or "value" not in entry:
                raise ParameterError(f"{path}: [{section}] {name} must be a table with a 'value'")
            if name in values:
                raise ParameterError(f"{path}: parameter {name} given twice")
            values[name] = _finite(entry["value"], f"{path}: [{section}] {name}")
            units[name] = str(entry.get("unit", "-"))
            sources[name] = str(entry.get("source", ""))
    expected = set(Parameters.scalar_names())
    missing, unknown = expected - values.keys(), values.keys() - expected
    if missing:
        raise ParameterError(f"{path}: missing parameter(s) {', '.join(sorted(missing))}")
    if unknown:
        raise ParameterError(f"{path}: unknown parameter(s) {', '.join(sorted(unknown))}")
    turbulence = _turbulence_rows(data.get("turbulence"), path)
    units |= dict(data["turbulence"].get("units", {}))
    parameters = Parameters(**values, turbulence=turbulence, units=units, sources=sources)
    return parameters.replace(**overrides) if overrides else parameters


def _turbulence_rows(table: object, path: Path) -> tuple[TurbulenceRow, ...]:
    if not isinstance(table, dict):
        raise ParameterError(f"{path}: missing section [turbulence]")
    columns = ("reference_speed_fps", *TURBULENCE_COLUMNS)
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
    return rows
