"""Signal names shared by the analyses and the command line: surface
commands, outputs, sensors, and the per-degree units of the responses."""

from __future__ import annotations

from collections.abc import Iterable

from bact_symbolic.errors import InputError

#: Short surface-command names → the model's input names.
SURFACE_INPUTS = {"te": "te_cmd", "us": "us_cmd", "ls": "ls_cmd"}
#: The turbulence input (unit-intensity white noise).
NOISE_INPUT = "eta"
#: Model outputs: four accelerometers (g, positive up), pitch and plunge.
OUTPUTS = ("lei", "leo", "tei", "teo", "pitch", "plunge")
SENSORS = ("lei", "leo", "tei", "teo")
#: Units of a response per degree of surface command.
PER_DEGREE_UNITS = {
    "lei": "g/deg",
    "leo": "g/deg",
    "tei": "g/deg",
    "teo": "g/deg",
    "pitch": "deg/deg",
    "plunge": "ft/deg",
}


def surface_names(names: str | Iterable[str] | None) -> tuple[str, ...]:
    """Short surface names (``te``, ``us``, ``ls``); ``te_cmd`` etc. are accepted too."""
    if names is None:
        return tuple(SURFACE_INPUTS)
    if isinstance(names, str):
        names = (names,)
    result = []
    for name in names:
        short = name.removesuffix("_cmd") if isinstance(name, str) else name
        if short not in SURFACE_INPUTS:
            raise InputError(f"unknown input {name!r}: choose from {', '.join(SURFACE_INPUTS)}")
        result.append(short)
    if not result:
        raise InputError("no input given: choose from " + ", ".join(SURFACE_INPUTS))
    return tuple(result)


def checked_names(names: str | Iterable[str] | None, known: tuple[str, ...], what: str) -> tuple[str, ...]:
    """``names`` (default: all of ``known``) as a tuple, each one known; else InputError naming it."""
    if names is None:
        return known
    if isinstance(names, str):
        names = (names,)
    result = tuple(names)
    for name in result:
        if name not in known:
            raise InputError(f"unknown {what} {name!r}: choose from {', '.join(known)}")
    if not result:
        raise InputError(f"no {what} given: choose from {', '.join(known)}")
    return result
