"""The numbers of the report: Tables 1–5 as the model uses them (overridden
values marked), from the model's parameter set and the derivation's symbol
tables."""

from __future__ import annotations

import tomllib

from bact_symbolic.derivation.bact import Derivation
from bact_symbolic.model import Model
from bact_symbolic.parameters import TURBULENCE_COLUMNS, default_parameter_file
from bact_symbolic.report.latex import escape_tex, number_tex, unit_tex

#: Parameter-file sections and the paper's tables they hold.
TABLES = (
    ("structure", "Table 1: mass, stiffness and damping"),
    ("aerodynamics", "Table 2: aerodynamics (Mach 0.77, 143 psf)"),
    ("actuators", "Table 3: actuators"),
    ("turbulence", "Table 4: tunnel turbulence (air data)"),
    ("sensors", "Table 5: accelerometers, chordwise position aft of the shear center"),
    ("constants", "Constants"),
)


def _sections() -> dict[str, list[str]]:
    """Parameter names by section of the package's parameter file (the grouping of the tables)."""
    data = tomllib.loads(default_parameter_file().read_text(encoding="utf-8"))
    return {name: list(data[name]) for name, _ in TABLES if name != "turbulence"}


def parameter_tables(d: Derivation, model: Model) -> list[dict]:
    """One table per section: LaTeX symbol, meaning, value, unit, source, overridden?"""
    params = model.parameters
    values = params.scalars()
    sections = _sections()
    tables = []
    for section, title in TABLES:
        if section == "turbulence":
            tables.append({"section": section, "title": title, "rows": []})
            continue
        rows = []
        for name in sections[section]:
            entry = d.parameters.entries[name]
            rows.append(
                {
                    "symbol": entry.latex,
                    "meaning": escape_tex(entry.description),
                    "value": number_tex(values[name]),
                    "unit": unit_tex(params.units.get(name) or entry.unit),
                    "source": escape_tex(params.sources.get(name, "")),
                    "overridden": name in params.overridden,
                    "name": escape_tex(name),
                }
            )
        tables.append({"section": section, "title": title, "rows": rows})
    return tables


def turbulence_table(d: Derivation, model: Model) -> dict:
    """Table 4: one column per reference speed."""
    rows = model.parameters.turbulence
    return {
        "speeds": [number_tex(r.reference_speed_fps) for r in rows],
        "rows": [
            {
                "symbol": d.parameters.entries[name].latex,
                "meaning": escape_tex(d.parameters.entries[name].description),
                "unit": unit_tex(model.parameters.units.get(name) or d.parameters.entries[name].unit),
                "cells": [number_tex(getattr(r, name)) for r in rows],
            }
            for name in TURBULENCE_COLUMNS
        ],
    }


def numbers_context(d: Derivation, model: Model) -> dict:
    params = model.parameters
    overridden = sorted(params.overridden)
    return {
        "tables": parameter_tables(d, model),
        "turbulence": turbulence_table(d, model),
        "overridden": [escape_tex(n) for n in overridden],
    }
