"""Code generation: SymPy matrices → code blocks → jinja2 templates.

One strict jinja environment renders every template. Expressions of one
block share common subexpressions (``_tmp0``, ``_tmp1``, … in Python). Every
free symbol of a generated expression must be a declared argument, otherwise
generation stops and names it. A ``Language`` says how a block is spelled:
``PYTHON`` (numpy) here, MATLAB/Octave in ``bact_symbolic.export.matlab``.
Python output is formatted with the pinned ruff so that diffs stay readable
and output is byte-identical on re-runs.
"""

from __future__ import annotations

import functools
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import jinja2
import sympy as sp
from sympy.printing.codeprinter import CodePrinter
from sympy.printing.numpy import NumPyPrinter

LINE_LENGTH = 100


class CodegenError(ValueError):
    """An expression cannot be generated (undeclared symbol, bad shape)."""


class NumericPrinter(NumPyPrinter):
    """NumPy printer with readable integer powers (1/x, x**2, not x**(-1.0))."""

    def _print_Pow(self, expr, rational=False):
        base, exponent = expr.as_base_exp()
        if exponent.is_Integer and exponent < 0:
            power = sp.Pow(base, -exponent, evaluate=False) if exponent != -1 else base
            return f"1/{self.parenthesize(power, sp.printing.precedence.PRECEDENCE['Mul'] + 1)}"
        if exponent == sp.Rational(1, 2):
            return f"numpy.sqrt({self._print(base)})"
        return super()._print_Pow(expr, rational=rational)


_PRINTER = NumericPrinter({"fully_qualified_modules": True, "allow_unknown_functions": False})


def python_expression(expr: sp.Expr) -> str:
    return _PRINTER.doprint(expr)


@dataclass(frozen=True)
class Language:
    """How a block is spelled in one target language.

    ``printer`` prints expressions; ``cse_prefix`` names the common
    subexpressions; the format strings write a statement: ``unpack_vector``
    takes ``symbol``, ``argument`` and ``index`` (the symbol's position in a
    vector argument), ``unpack_scalar`` ``symbol`` and ``argument``,
    ``assignment`` ``name`` and ``code``."""

    name: str
    printer: CodePrinter
    cse_prefix: str
    unpack_vector: str
    unpack_scalar: str
    assignment: str

    def expression(self, expr: sp.Expr) -> str:
        return self.printer.doprint(expr)


PYTHON = Language(
    name="Python",
    printer=_PRINTER,
    cse_prefix="_tmp",
    unpack_vector="{symbol} = {argument}[..., {index}]",
    unpack_scalar="{symbol} = {argument}",
    assignment="{name} = {code}",
)


@dataclass(frozen=True)
class Argument:
    """A group of symbols passed to a generated function as one argument.

    ``vector`` arguments are arrays whose last axis holds ``symbols`` in order
    (``params[..., i]``); scalar arguments carry one symbol."""

    name: str
    symbols: tuple[sp.Symbol, ...]
    vector: bool = True


@dataclass(frozen=True)
class Entry:
    row: int
    col: int
    code: str


@dataclass(frozen=True)
class MatrixCode:
    name: str
    rows: int
    cols: int
    entries: tuple[Entry, ...]


@dataclass(frozen=True)
class Block:
    """Code computing a set of named matrices from the declared arguments."""

    unpack: tuple[str, ...]
    temporaries: tuple[str, ...]
    matrices: tuple[MatrixCode, ...]
    operations: int
    operations_before_cse: int
    used_arguments: frozenset[str] = field(default_factory=frozenset)


def generate_block(
    matrices: Mapping[str, sp.MatrixBase], arguments: Sequence[Argument], language: Language = PYTHON
) -> Block:
    """Generate code for ``matrices`` (name → SymPy matrix) with shared CSE,
    spelled in ``language``."""
    declared = _declared(arguments)
    clash = sorted(name for name in matrices if name in {s.name for s in declared})
    if clash:
        raise CodegenError(f"matrix name(s) {', '.join(clash)} are also argument symbols")
    positions: list[tuple[str, int, int]] = []
    expressions: list[sp.Expr] = []
    for name, matrix in matrices.items():
        for i in range(matrix.rows):
            for j in range(matrix.cols):
                value = matrix[i, j]
                if value != 0:
                    undeclared = value.free_symbols - declared.keys()
                    if undeclared:
                        names = ", ".join(sorted(str(s) for s in undeclared))
                        raise CodegenError(f"{name}[{i}, {j}] uses undeclared symbol(s): {names}")
                    positions.append((name, i, j))
                    expressions.append(value)
    operations_before = int(sum(sp.count_ops(e) for e in expressions))
    taken = {s.name for s in declared} | set(matrices)
    temporary_names = (s for s in sp.numbered_symbols(language.cse_prefix) if s.name not in taken)
    replacements, reduced = sp.cse(expressions, symbols=temporary_names, order="canonical")
    operations = int(sum(sp.count_ops(e) for _, e in replacements) + sum(sp.count_ops(e) for e in reduced))
    used = set().union(*(e.free_symbols for e in expressions)) if expressions else set()
    unpack = []
    for argument in arguments:
        for index, symbol in enumerate(argument.symbols):
            if symbol in used and not (symbol.name == argument.name and not argument.vector):
                form = language.unpack_vector if argument.vector else language.unpack_scalar
                unpack.append(form.format(symbol=symbol.name, argument=argument.name, index=index))
    temporaries = tuple(
        language.assignment.format(name=symbol, code=language.expression(value)) for symbol, value in replacements
    )
    entries: dict[str, list[Entry]] = {name: [] for name in matrices}
    for (name, i, j), value in zip(positions, reduced, strict=True):
        entries[name].append(Entry(i, j, language.expression(value)))
    codes = tuple(MatrixCode(name, matrix.rows, matrix.cols, tuple(entries[name])) for name, matrix in matrices.items())
    used_arguments = frozenset(a.name for a in arguments if any(s in used for s in a.symbols))
    return Block(tuple(unpack), temporaries, codes, operations, operations_before, used_arguments)


def _declared(arguments: Sequence[Argument]) -> dict[sp.Symbol, tuple[Argument, int]]:
    declared: dict[sp.Symbol, tuple[Argument, int]] = {}
    for argument in arguments:
        for index, symbol in enumerate(argument.symbols):
            if symbol in declared:
                raise CodegenError(f"symbol {symbol} is declared by two arguments")
            declared[symbol] = (argument, index)
    return declared


def templates_root() -> Path:
    """The folder of the jinja2 templates, in a checkout or an installed package."""
    return Path(str(resources.files("bact_symbolic.templates")))


@functools.cache
def code_environment() -> jinja2.Environment:
    """The strict jinja environment for generated code (Python, MATLAB), one
    per process (templates compile once); the filter ``py`` prints a Python
    literal (``repr``)."""
    environment = jinja2.Environment(
        loader=jinja2.FileSystemLoader(templates_root()),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    environment.filters["py"] = repr
    # text inside a """docstring""": backslashes and quotes kept literally
    environment.filters["docstring"] = lambda text: str(text).replace("\\", "\\\\").replace('"', '\\"')
    return environment


@functools.cache
def ruff_command() -> tuple[str, ...]:
    """The pinned ruff: its binary, run directly (no Python start-up per call),
    or ``python -m ruff`` where the binary cannot be found."""
    try:
        from ruff import find_ruff_bin

        return (find_ruff_bin(),)
    except (ImportError, FileNotFoundError):
        return (sys.executable, "-m", "ruff")


def _format_arguments() -> list[str]:
    return ["format", "--isolated", "--no-cache", f"--line-length={LINE_LENGTH}"]


def format_python(source: str, filename: str) -> str:
    """Format generated Python with the pinned ruff (isolated from any config)."""
    command = [*ruff_command(), *_format_arguments(), f"--stdin-filename={filename}", "-"]
    result = subprocess.run(command, input=source, capture_output=True, text=True, encoding="utf-8", check=False)
    if result.returncode != 0:
        raise CodegenError(f"ruff could not format {filename}: {result.stderr.strip()}")
    return result.stdout


def format_python_files(sources: Mapping[str, str]) -> dict[str, str]:
    """Format several generated Python files with one ruff run (as
    ``format_python`` does each): written to a temporary folder, formatted in
    place, read back."""
    with tempfile.TemporaryDirectory(prefix="bact-codegen-") as folder:
        paths = {name: Path(folder) / name for name in sources}
        for name, path in paths.items():
            path.write_text(sources[name], encoding="utf-8", newline="")
        command = [*ruff_command(), *_format_arguments(), "--quiet", *map(str, paths.values())]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise CodegenError(f"ruff could not format {', '.join(sources)}: {result.stderr.strip()}")
        return {name: _read(path) for name, path in paths.items()}


def _read(path: Path) -> str:
    with path.open(encoding="utf-8", newline="") as file:
        return file.read()


def render_template(template_name: str, **context: object) -> str:
    """Render a Python template, unformatted."""
    return code_environment().get_template(template_name).render(**context)


def render_python(template_name: str, filename: str, **context: object) -> str:
    """Render a Python template and format the result."""
    return format_python(render_template(template_name, **context), filename)
