"""MATLAB/Octave functions generated from a derivation.

``render_matlab(derivation, values)`` prints the derivation's linear model
with SymPy's Octave/MATLAB code printer, through the jinja2 templates of
``templates/matlab/``, into the files of a MATLAB folder:

- ``bact_state_space.m``: ``[A, B, C, D] = bact_state_space(q_psf, velocity_fps[, params])``,
  the complete linear model (Eqs 22–25);
- ``bact_second_order.m``: ``M = bact_second_order(q_psf, velocity_fps[, params])``,
  the Eq 18 matrices as a struct;
- ``bact_parameters.m``: ``[params, units] = bact_parameters()``, the
  parameter values (a struct) and their units;
- ``bact_signal_names.m``: ``names = bact_signal_names()``, state, input and
  output names with units;
- ``Contents.m``: what each function is, and that the folder is generated.

The code blocks are the Python generator's (``derivation.generate``):
the same matrices, common subexpressions, undeclared-symbol check and
operation counts, spelled in ``MATLAB``. The mass rows are solved
numerically (``\\``), as in Python. The code keeps to the language common to
MATLAB and GNU Octave (``%`` comments, ``~=``, single-quoted strings,
``nargin`` instead of default arguments).
"""

from __future__ import annotations

import math
import re
import textwrap
import unicodedata
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from sympy.printing.octave import OctaveCodePrinter

from bact_symbolic.derivation import generate
from bact_symbolic.derivation.bact import Derivation
from bact_symbolic.errors import InputError
from bact_symbolic.parameters import TURBULENCE_COLUMNS, Parameters
from bact_symbolic.symbolic.codegen import (
    Argument,
    Block,
    CodegenError,
    Language,
    code_environment,
    generate_block,
)

MATLAB = Language(
    name="MATLAB",
    printer=OctaveCodePrinter({"strict": True, "allow_unknown_functions": False, "inline": True}),
    cse_prefix="tmp",
    unpack_vector="{symbol} = {argument}.{symbol};",
    unpack_scalar="{symbol} = {argument};",
    assignment="{name} = {code};",
)

#: Keywords of MATLAB and of GNU Octave (``iskeyword`` in each): never a variable or field name.
KEYWORDS = frozenset(
    {
        "arguments", "break", "case", "catch", "classdef", "continue", "do", "else", "elseif", "end",
        "end_try_catch", "end_unwind_protect", "endarguments", "endclassdef", "endenumeration", "endevents",
        "endfor", "endfunction", "endif", "endmethods", "endparfor", "endproperties", "endspmd", "endswitch",
        "endwhile", "enumeration", "events", "for", "function", "global", "if", "methods", "otherwise", "parfor",
        "persistent", "properties", "return", "spmd", "switch", "try", "until", "unwind_protect",
        "unwind_protect_cleanup", "while",
    }
)  # fmt: skip
#: Names the generated computations use besides their own variables: a
#: parameter of that name would shadow them.
RESERVED = frozenset({"params", "q_psf", "velocity_fps", "zeros", "pi", "i", "j", "e", "Inf", "NaN", "eps"})
IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,62}")
FUNCTION_CALL = re.compile(r"\b([A-Za-z]\w*)\(")

#: The parameter set to the reference speed of the chosen Table 4 column.
SPEED_PARAMETER = "V_ref"
TEMPLATES = {
    "bact_state_space.m": "matlab/bact_state_space.m.jinja",
    "bact_second_order.m": "matlab/bact_second_order.m.jinja",
    "bact_parameters.m": "matlab/bact_parameters.m.jinja",
    "bact_signal_names.m": "matlab/bact_signal_names.m.jinja",
    "Contents.m": "matlab/Contents.m.jinja",
}
HELP_WIDTH = 76


@dataclass(frozen=True)
class SpeedTable:
    """Parameters tabulated against a reference speed (the paper's Table 4).

    At speed U the generated functions use the column whose reference speed
    is nearest U, the lower speed on a tie (``Parameters.turbulence_row``),
    and set ``speed_parameter`` to that reference speed. ``columns`` maps a
    parameter name to its value in each column."""

    name: str
    source: str
    speed_parameter: str
    reference_speeds_fps: tuple[float, ...]
    columns: Mapping[str, tuple[float, ...]]


@dataclass(frozen=True)
class ParameterValues:
    """Values for every parameter of a derivation: ``scalars`` by name, and
    the speed-scheduled ones in ``table``."""

    scalars: Mapping[str, float]
    table: SpeedTable | None = None

    @property
    def names(self) -> frozenset[str]:
        table = () if self.table is None else (*self.table.columns, self.table.speed_parameter)
        return frozenset(self.scalars) | frozenset(table)


def parameter_values(
    d: Derivation, parameters: Parameters, extra: Mapping[str, float] | None = None
) -> ParameterValues:
    """The values of ``parameters`` (Tables 1–5) that the derivation ``d``
    declares, and ``extra`` (e.g. an augmentation's, each declared); Table 4
    as the turbulence table."""
    declared = set(d.parameters.entries)
    unknown = sorted(set(extra or {}) - declared)
    if unknown:
        raise InputError(f"the model has no parameter(s) {', '.join(unknown)}")
    values = parameters.scalars() | dict(extra or {})
    rows = parameters.turbulence
    table = None
    if SPEED_PARAMETER in declared:
        if SPEED_PARAMETER in values:
            raise InputError(
                f"--set {SPEED_PARAMETER}: the MATLAB functions take {SPEED_PARAMETER} from the turbulence table's"
                " reference speeds; it cannot be fixed in an export"
            )
        # a Table 4 entry given as one value (--set alpha_t=...) holds at every speed: every column takes it
        fixed = {n: float(values.pop(n)) for n in TURBULENCE_COLUMNS if n in values}
        table = SpeedTable(
            name="turbulence",
            source="Table 4",
            speed_parameter=SPEED_PARAMETER,
            reference_speeds_fps=tuple(row.reference_speed_fps for row in rows),
            columns={
                n: (fixed[n],) * len(rows) if n in fixed else tuple(getattr(row, n) for row in rows)
                for n in TURBULENCE_COLUMNS
                if n in declared
            },
        )
    return ParameterValues({name: float(v) for name, v in values.items() if name in declared}, table)


@dataclass(frozen=True)
class SignalUnits:
    """Units of the states, inputs and outputs, by name ('' for the internal
    states of a realization: filter, delay and lag states)."""

    states: Mapping[str, str]
    inputs: Mapping[str, str]
    outputs: Mapping[str, str]


def signal_units(d: Derivation) -> SignalUnits:
    """Units of the signals of ``d.full``: coordinates in their unit (ft for
    plunge and a further mode's ξ, rad for pitch and surfaces) and their rates
    per second; surface commands in rad, the turbulence input η unit white
    noise ('-'); outputs as the derivation's sensors stage gives them."""
    signals = d.signals
    roles = [(s, generate.COORDINATE_UNITS.get(s.name, "-")) for s in signals.wing]
    roles += [(s, "rad") for s in signals.surfaces]
    units = {}
    for signal, unit in roles:
        units[signal.value.name] = unit
        units[signal.rate.name] = f"{unit}/s"
    commands = {str(c) for c in d.actuators.commands}
    full = d.full
    return SignalUnits(
        states={name: units.get(name, "") for name in full.states},
        inputs={name: "rad" if name in commands else "-" for name in full.inputs},
        outputs={name: d.sensors.units[name] for name in full.outputs},
    )


# ---------------------------------------------------------------- literals


def matlab_string(text: str) -> str:
    """A single-quoted MATLAB character vector."""
    if "\n" in text:
        raise CodegenError(f"a MATLAB string cannot hold a line break: {text!r}")
    return "'" + text.replace("'", "''") + "'"


def matlab_number(value: float) -> str:
    """The shortest literal that reads back as the same double."""
    return repr(float(value))


def matlab_row(values: Sequence[float]) -> str:
    return "[" + ", ".join(matlab_number(v) for v in values) + "]"


def help_list(label: str, items: Sequence[str]) -> list[str]:
    """``label`` and a comma-separated list, wrapped between items into help-text lines."""
    lines, line = [], label
    for index, item in enumerate(items):
        piece = item + ("." if index == len(items) - 1 else ",")
        if len(line) + 1 + len(piece) > HELP_WIDTH and line.strip():
            lines.append(line)
            line = " " * len(label)
        line += " " + piece
    return [*lines, line]


def help_text(text: str) -> list[str]:
    """A paragraph wrapped into help-text lines."""
    return textwrap.wrap(text, HELP_WIDTH, break_long_words=False, break_on_hyphens=False)


def _with_unit(name: str, unit: str) -> str:
    return f"{name} ({unit})" if unit else name


# ---------------------------------------------------------------- checks


def check_names(parameter_names: Sequence[str], blocks: Sequence[Block]) -> None:
    """Each parameter name is a MATLAB name that shadows nothing the generated
    code uses: no keyword, no function the printed expressions call."""
    called = {name for block in blocks for line in _code_lines(block) for name in FUNCTION_CALL.findall(line)}
    for name in parameter_names:
        if not IDENTIFIER.fullmatch(name):
            raise CodegenError(f"parameter {name!r} is not a MATLAB name (a letter, then letters, digits, _; ≤ 63)")
        if name in KEYWORDS or name in RESERVED or name in called:
            raise CodegenError(f"parameter {name!r} would shadow a MATLAB keyword or function of the generated code")


def _code_lines(block: Block) -> list[str]:
    return [*block.temporaries, *(e.code for m in block.matrices for e in m.entries)]


def check_values(declared: Sequence[str], values: ParameterValues) -> None:
    """Every ``declared`` parameter has one finite value, and nothing else has one."""
    missing = [name for name in declared if name not in values.names]
    if missing:
        raise InputError(f"no value for the parameter(s) {', '.join(missing)}")
    unknown = sorted(values.names - set(declared))
    if unknown:
        raise InputError(f"the model has no parameter(s) {', '.join(unknown)}")
    numbers = dict(values.scalars)
    table = values.table
    if table is not None:
        if table.speed_parameter in values.scalars:
            raise InputError(f"{table.speed_parameter} is set by the {table.name} table; give no value for it")
        both = sorted(set(table.columns) & set(values.scalars))
        if both:
            raise InputError(f"{', '.join(both)}: given as a value and in the {table.name} table")
        lengths = {len(table.reference_speeds_fps), *(len(c) for c in table.columns.values())}
        if len(lengths) != 1 or not table.reference_speeds_fps:
            raise InputError(f"the {table.name} table needs columns of one non-zero length")
        if any(not math.isfinite(v) or v <= 0 for v in table.reference_speeds_fps):
            raise InputError(f"the {table.name} table's reference speeds must be finite and positive")
        numbers |= {f"{table.name}.{name}[{i}]": v for name, c in table.columns.items() for i, v in enumerate(c)}
    bad = [name for name, v in numbers.items() if not math.isfinite(v)]
    if bad:
        raise InputError(f"parameter value(s) not finite: {', '.join(bad)}")


# ---------------------------------------------------------------- rendering


@dataclass(frozen=True)
class ParameterLine:
    """One field of the generated parameter struct."""

    name: str
    value: str
    unit: str
    description: str

    @property
    def unit_literal(self) -> str:
        return matlab_string(self.unit)


def _parameter_lines(d: Derivation, values: ParameterValues) -> tuple[list[ParameterLine], list[ParameterLine]]:
    entries = d.parameters.entries
    table = values.table
    scheduled = set() if table is None else {*table.columns, table.speed_parameter}
    scalars = [
        ParameterLine(name, matlab_number(values.scalars[name]), e.unit, e.description)
        for name, e in entries.items()
        if name not in scheduled
    ]
    columns = []
    if table is not None:
        speed = entries[table.speed_parameter]
        columns.append(
            ParameterLine(
                "reference_speed_fps",
                matlab_row(table.reference_speeds_fps),
                speed.unit,
                f"{speed.description} (sets {table.speed_parameter})",
            )
        )
        columns += [
            ParameterLine(name, matlab_row(table.columns[name]), entries[name].unit, entries[name].description)
            for name in entries
            if name in table.columns
        ]
    return scalars, columns


def _positive_fields(d: Derivation, values: ParameterValues) -> list[str]:
    """The fields of the parameter struct the model declares positive (``SymbolTable.declare``):
    a scalar by name, a column of the speed table as ``table.name``."""
    table = values.table
    columns = set() if table is None else set(table.columns)
    return [
        f"{table.name}.{name}" if name in columns else name
        for name, entry in d.parameters.entries.items()
        if entry.must_be_positive and (name in columns or name in values.scalars)
    ]


def matlab_context(d: Derivation, values: ParameterValues, versions: str, values_note: str | None = None) -> dict:
    """The template context shared by the MATLAB files of a derivation; ``values_note``
    says where the values come from when not from the model's own file (``--set``)."""
    check_values(list(d.parameters.entries), values)
    params = Argument("params", tuple(d.parameters.symbols))
    conditions = [Argument(name, (d.conditions[name],), vector=False) for name in ("q_psf", "velocity_fps")]
    state_space_block = generate_block(generate.state_space_parts(d), [params, *conditions], MATLAB)
    eq18_block = generate_block(d.eq18.matrices, [params, *conditions], MATLAB)
    check_names(list(d.parameters.entries), (state_space_block, eq18_block))
    full, units, eq18 = d.full, signal_units(d), d.eq18
    scalars, columns = _parameter_lines(d, values)
    title = "linear BACT model (Waszak, AIAA 96-3437)"
    if d.augmented:
        title += f" augmented with {d.label}"
    system = d.system.name if d.system.title == d.system.name else f"{d.system.name}: {d.system.title}"
    return {
        "derivation": generate.DERIVATION_FILE,
        "system": ascii_text(system),
        "versions": versions,
        "title": title,
        "heading": title[0].upper() + title[1:],
        "scalars": scalars,
        "required": [line.name for line in scalars],
        "positive": _positive_fields(d, values),
        "values_note": ascii_text(values_note) if values_note else None,
        "table": values.table,
        "table_columns": columns,
        "state_space_block": state_space_block,
        "eq18_block": eq18_block,
        "implicit": len(full.implicit_rows),
        "n_states": len(full.states),
        "n_inputs": len(full.inputs),
        "n_outputs": len(full.outputs),
        "states": [(name, matlab_string(name), matlab_string(units.states[name])) for name in full.states],
        "inputs": [(name, matlab_string(name), matlab_string(units.inputs[name])) for name in full.inputs],
        "outputs": [(name, matlab_string(name), matlab_string(units.outputs[name])) for name in full.outputs],
        "coordinates": [matlab_string(s.name) for s in eq18.coordinates],
        "surfaces": [matlab_string(s.name) for s in eq18.surfaces],
        "gusts": [matlab_string(s.name) for s in eq18.gusts],
        "eq18_matrices": [(name, m.rows, m.cols) for name, m in eq18.matrices.items()],
        "help_summary": help_text(
            f"evaluates the {title} (Eqs 22-25) at dynamic pressure Q_PSF (psf) and speed VELOCITY_FPS (fps)"
            " with the parameters of BACT_PARAMETERS."
        ),
        "help_eq18_summary": help_text(
            f"for the {title} at dynamic pressure Q_PSF (psf) and speed VELOCITY_FPS (fps)"
            " with the parameters of BACT_PARAMETERS."
        ),
        "help_eq18_fields": help_list("Fields of M:", list(eq18.matrices)),
        "help_states": help_list("States:", [_with_unit(n, units.states[n]) for n in full.states]),
        "help_inputs": help_list("Inputs:", [_with_unit(n, units.inputs[n]) for n in full.inputs]),
        "help_outputs": help_list("Outputs:", [_with_unit(n, units.outputs[n]) for n in full.outputs]),
        "help_coordinates": help_list("Rows (q):", [s.name for s in eq18.coordinates]),
        "help_surfaces": help_list("Surfaces (delta):", [s.name for s in eq18.surfaces]),
        "help_gusts": help_list("Gust (w):", [s.name for s in eq18.gusts]),
    }


def render_matlab(
    d: Derivation, values: ParameterValues, versions: str | None = None, values_note: str | None = None
) -> dict[str, str]:
    """File name → MATLAB source, for the linear model of ``d`` with ``values`` (``values_note``:
    where they come from, written in bact_parameters.m, e.g. the command line's --set)."""
    context = matlab_context(d, values, versions or generate.toolchain_versions(), values_note)
    environment = code_environment()
    return {
        filename: ascii_text(environment.get_template(template).render(template=template, **context))
        for filename, template in TEMPLATES.items()
    }


#: Spellings of the non-ASCII characters of descriptions and units (MATLAB
#: before R2020a reads a .m file in the system's encoding).
_ASCII = {"–": "-", "—": "-", "−": "-", "²": "^2", "³": "^3", "·": "*", "×": "x", "→": "->", "≤": "<=",
          "≥": ">=", "°": " deg", "∂": "d", "Σ": "sum", "∞": "inf", "≈": "~", "’": "'", "‘": "'", "“": '"',
          "”": '"', "µ": "mu"}  # fmt: skip
_DOTS = {"\u0307": "_dot", "\u0308": "_ddot"}


def ascii_text(text: str) -> str:
    """``text`` in ASCII: accents dropped (Padé → Pade), dots spelled (ẋ →
    x_dot), Greek letters by name (ξ → xi), a few symbols spelled out, any
    other character by its Unicode name."""
    if text.isascii():
        return text
    out = []
    spelled = "".join(_ASCII.get(character, character) for character in text)  # (before NFKD reads ² as 2)
    for character in unicodedata.normalize("NFKD", spelled):
        if character.isascii():
            out.append(character)
        elif unicodedata.combining(character):
            out.append(_DOTS.get(character, ""))  # accents dropped (e acute → e); dots spelled (x dot → x_dot)
        else:
            name = unicodedata.name(character, "")
            if name.startswith("GREEK"):
                letter = name.split()[-1].lower()
                out.append(letter.capitalize() if "CAPITAL" in name else letter)
            else:
                out.append(f"<{name.lower() or f'U+{ord(character):04X}'}>")
    return "".join(out)


def write_matlab(files: Mapping[str, str], out: Path) -> list[Path]:
    """Write the rendered files into the folder ``out`` (created if needed)."""
    if out.exists() and not out.is_dir():
        raise InputError(f"--out must be a folder, got the file {out}")
    return generate.write_files(dict(files), out)


def export_matlab(d: Derivation, values: ParameterValues, out: Path, values_note: str | None = None) -> list[Path]:
    """Render the MATLAB functions of ``d`` with ``values`` and write them into ``out``."""
    if out.exists() and not out.is_dir():
        raise InputError(f"--out must be a folder, got the file {out}")
    return write_matlab(render_matlab(d, values, values_note=values_note), out)
