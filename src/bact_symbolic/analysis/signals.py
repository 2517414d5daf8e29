"""Signal names and units shared by the analyses and the command line, all
taken from the model: surface commands, outputs, sensors, and the one
conversion of a response to units per degree of command."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING

from bact_symbolic.errors import InputError

if TYPE_CHECKING:
    from bact_symbolic.model import Model

#: An output unit → (its unit per degree of command, the factor from per rad to per degree).
#: Angles are shown in degrees per degree; others per degree of command.
_PER_DEGREE = {"rad": ("deg/deg", 1.0), "rad/s": ("deg/s per deg", 1.0)}


def per_degree(unit: str) -> tuple[str, float]:
    """(unit per degree of command, factor from per-rad-of-command to it) for an output in ``unit``:
    g → g/deg (× π/180), rad → deg/deg (× 1), rad/s → deg/s per deg (× 1), ft → ft/deg (× π/180)."""
    return _PER_DEGREE.get(unit, (f"{unit}/deg", math.pi / 180))


def surface_names(model: Model, names: str | Iterable[str] | None) -> tuple[str, ...]:
    """Short surface names of ``model`` (default: all); ``te_cmd``-style input names are accepted too."""
    known = model.surface_names
    if names is None:
        return known
    if isinstance(names, str):
        names = (names,)
    commands = {model.command_input(j): j for j in known}
    result = []
    for name in names:
        short = commands.get(name, name)
        if short not in known:
            raise InputError(f"unknown input {name!r}: choose from {', '.join(known)}")
        result.append(short)
    if not result:
        raise InputError("no input given: choose from " + ", ".join(known))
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
