"""LaTeX for the report: the jinja environment with LaTeX-friendly delimiters,
the text escape filter, the SymPy printer and the layout of long equations.

Every symbol the printer emits is wrapped as ``\\sym{<LaTeX name>}`` (a no-op
macro in the preamble), so the report's equations can be read back into
SymPy unambiguously: replace each ``\\sym{...}`` by a placeholder and parse.
A symbol without a declared LaTeX name stops the report (as code generation
stops on an undeclared symbol) instead of printing a raw identifier.

Long sums are laid out term by term: each term's printed width is estimated
from its LaTeX (a small model of TeX's math widths, in em) and terms are
packed greedily into rows of an ``align*`` environment.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import jinja2
import sympy as sp
from sympy.core.function import AppliedUndef
from sympy.printing.latex import LatexPrinter

from bact_symbolic.symbolic.codegen import templates_root

#: Width of the text block in em of the body font (11 pt, 6.5 in).
TEXT_WIDTH_EM = 42.0
#: Room kept for an equation number at the right margin, em.
TAG_EM = 3.5


class ReportError(ValueError):
    """The report cannot be produced as asked (e.g. a symbol without a LaTeX name)."""


# --- jinja -------------------------------------------------------------------------------------------------------

_TEX_SPECIALS = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "<": r"\textless{}",
    ">": r"\textgreater{}",
}
_TEX_SPECIALS_RE = re.compile("|".join(re.escape(k) for k in _TEX_SPECIALS))
_UNICODE_TEXT = {
    "−": "-",
    "–": "--",
    "—": "---",
    "θ": r"$\theta$",
    "δ": r"$\delta$",
    "Δ": r"$\Delta$",
    "α": r"$\alpha$",
    "ζ": r"$\zeta$",
    "ω": r"$\omega$",
    "η": r"$\eta$",
    "ε": r"$\varepsilon$",
    "q̄": r"$\bar{q}$",
    "·": r"$\cdot$",
    "≈": r"$\approx$",
    "×": r"$\times$",
    "°": r"$^\circ$",
    "²": r"$^2$",
    "₀": r"$_0$",
    "_f": r"$_f$",
    "→": r"$\to$",
    "φ": r"$\phi$",
    "ξ": r"$\xi$",
    "τ": r"$\tau$",
    "μ": r"$\mu$",
    "κ": r"$\kappa$",
    "≥": r"$\geq$",
    "≤": r"$\leq$",
    "…": r"\dots{}",
}


def escape_tex(value: object) -> str:
    """Escape text for LaTeX: the ten special characters, and the few
    non-ASCII characters our data files use (to math or ASCII)."""
    # the turntable angle θ_T is one symbol: the parts around it escaped, it typeset as math
    parts = (_TEX_SPECIALS_RE.sub(lambda m: _TEX_SPECIALS[m.group()], part) for part in str(value).split("θ_T"))
    text = r"$\theta_T$".join(parts)
    for char, replacement in _UNICODE_TEXT.items():
        if not char.isascii():
            text = text.replace(char, replacement)
    if not text.isascii():
        raise ReportError(f"text has characters the report cannot typeset: {value!r}")
    return text


def unit_tex(unit: str) -> str:
    """A unit string of the parameter file ("slug ft^2", "1/rad", "-") as LaTeX text."""
    if unit in ("-", ""):
        return "--"
    parts = re.split(r"\^(-?\d+)", unit)
    out = []
    for k, part in enumerate(parts):
        out.append(escape_tex(part) if k % 2 == 0 else f"$^{{{part}}}$")
    return "".join(out)


def number_tex(value: float, digits: int = 6) -> str:
    """A number as LaTeX math text: ``g`` format, exponents as ×10^n, minus signs as math."""
    text = f"{value:.{digits}g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        return rf"{mantissa}\times 10^{{{int(exponent)}}}"
    return text


def latex_environment(extra_dirs: Sequence[Path] = ()) -> jinja2.Environment:
    """The strict jinja environment for LaTeX templates (``\\VAR{}``, ``\\BLOCK{}``, ``\\#{}``):
    the package's templates, then any ``extra_dirs``."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader([templates_root(), *extra_dirs]),
        block_start_string=r"\BLOCK{",
        block_end_string="}",
        variable_start_string=r"\VAR{",
        variable_end_string="}",
        comment_start_string=r"\#{",
        comment_end_string="}",
        line_comment_prefix="%#",
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["tex"] = escape_tex
    env.filters["unit"] = unit_tex
    env.filters["num"] = number_tex
    return env


# --- SymPy printing ----------------------------------------------------------------------------------------------


class ReportPrinter(LatexPrinter):
    """SymPy's LaTeX printer with declared names only, each wrapped in ``\\sym{}``.

    ``names`` maps symbol names to their LaTeX; ``functions`` maps names of
    undefined functions (p, χ) to theirs. Undefined functions print as
    ``p(x, y, t)``."""

    printmethod = "_report_latex"

    def __init__(self, names: Mapping[str, str], functions: Mapping[str, str] | None = None) -> None:
        super().__init__({"order": None})
        self._names = dict(names)
        self._functions = dict(functions or {})

    def _print_Symbol(self, expr: sp.Symbol, style: str = "plain") -> str:
        try:
            return rf"\sym{{{self._names[expr.name]}}}"
        except KeyError:
            raise ReportError(f"symbol {expr.name!r} has no LaTeX name in the report") from None

    def _print_Mul(self, expr: sp.Mul) -> str:
        """As SymPy's, except that a fraction whose numerator has a sum as a
        factor prints as ``\\frac{c}{2 U} \\left(…\\right)``, as the paper writes Eqs 15–16."""
        if expr.could_extract_minus_sign():
            return "- " + self._print(-expr)
        numerator, denominator = sp.fraction(expr, exact=True)
        if denominator != 1 and not denominator.has(sp.Add) and isinstance(numerator, sp.Mul):
            sums = [f for f in numerator.args if isinstance(f, sp.Add)]
            if len(sums) == 1:
                rest = sp.Mul(*[f for f in numerator.args if f is not sums[0]])
                return rf"{self._print(rest / denominator)} \left({self._print(sums[0])}\right)"
        return super()._print_Mul(expr)

    def _print_Function(self, expr, exp=None) -> str:
        if isinstance(expr, AppliedUndef):
            name = expr.func.__name__
            if name not in self._functions:
                raise ReportError(f"function {name!r} has no LaTeX name in the report")
            args = ", ".join(self._print(a) for a in expr.args)
            text = rf"{self._functions[name]}({args})"
            return rf"{text}^{{{exp}}}" if exp is not None else text
        return super()._print_Function(expr, exp)


@dataclass(frozen=True)
class Row:
    """One row of an ``align*``: left side (empty on continuation rows) and right side."""

    lhs: str
    rhs: str
    first: bool


@dataclass(frozen=True)
class Entry:
    """One equation of a list: ``lhs = rhs`` laid out in rows, with a key that
    tests use to find it in the .tex (a ``% entry <key>`` comment)."""

    key: str
    rows: tuple[Row, ...]


class Typesetter:
    """Prints SymPy objects and lays out long equations within the text width."""

    def __init__(self, names: Mapping[str, str], functions: Mapping[str, str] | None = None) -> None:
        self.printer = ReportPrinter(names, functions)

    def latex(self, expr: sp.Basic | sp.MatrixBase | float) -> str:
        return self.printer.doprint(sp.sympify(expr))

    def pieces(
        self, expr: sp.Expr, width_em: float, order: Callable[[sp.Expr], object] | None = None, lead: bool = True
    ) -> list[str]:
        """The terms of a sum as signed LaTeX pieces, in SymPy's display order
        (or sorted by ``order``, stable), between which a row may break.

        A term wider than ``width_em`` that is a product with one sum as a
        factor is opened up: ``coefficient \\bigl(`` + the sum's pieces +
        ``\\bigr)``, recursively. ``lead``: the first piece carries no ``+``."""
        expr = sp.sympify(expr)
        terms = expr.as_ordered_terms() if isinstance(expr, sp.Add) else [expr]
        if order is not None:
            terms = sorted(terms, key=order)
        out: list[str] = []
        for k, term in enumerate(terms):
            negative = term.could_extract_minus_sign()
            body = -term if negative else term
            sign = "- " if negative else ("" if (k == 0 and lead) else "+ ")
            text = sign + self.latex(body)
            factors = _sum_factor(body)
            if latex_width(text) <= width_em or factors is None:
                out.append(text)
                continue
            coefficient, inner = factors
            opening = sign + ("" if coefficient == 1 else self.latex(coefficient) + " ") + r"\bigl("
            inner_pieces = self.pieces(inner, width_em - latex_width(opening), lead=True)
            inner_pieces[0] = opening + inner_pieces[0]
            inner_pieces[-1] += r"\bigr)"
            out.extend(inner_pieces)
        return out

    def rows(
        self, lhs: str, expr: sp.Expr, width_em: float, order: Callable[[sp.Expr], object] | None = None
    ) -> tuple[Row, ...]:
        """``lhs = expr`` broken into rows whose right sides fit ``width_em``."""
        return pack_pieces(lhs, self.pieces(expr, width_em, order), width_em)

    def entries(
        self,
        items: Iterable[tuple[str, str, sp.Expr]],
        width_em: float = TEXT_WIDTH_EM,
        order: Callable[[sp.Expr], object] | None = None,
    ) -> list[Entry]:
        """(key, lhs LaTeX, expression) → entries sharing one alignment: the
        right-side budget is the width less the widest left side."""
        items = list(items)
        if not items:
            return []
        lhs_width = max(latex_width(lhs) for _, lhs, _ in items) + latex_width("=")
        budget = width_em - lhs_width
        return [Entry(key, self.rows(lhs, expr, budget, order)) for key, lhs, expr in items]

    def matrix_entries(
        self, key: str, name: str, matrix: sp.MatrixBase, width_em: float = TEXT_WIDTH_EM
    ) -> tuple[list[Entry], list[str]]:
        """The nonzero entries of a matrix as equations ``(name)_{ij} = …``
        (1-based; one index for a column vector), and the LaTeX indices of
        its zero entries."""
        items, zeros = [], []
        comma = "," if max(matrix.rows, matrix.cols) > 9 else ""
        for i in range(matrix.rows):
            for j in range(matrix.cols):
                index = f"{i + 1}" if matrix.cols == 1 else f"{i + 1}{comma}{j + 1}"
                if matrix[i, j] == 0:
                    zeros.append(index)
                else:
                    items.append((f"{key}[{i + 1},{j + 1}]", rf"({name})_{{{index}}}", matrix[i, j]))
        return self.entries(items, width_em), zeros

    def polynomial(self, expr: sp.Expr, variable: sp.Symbol) -> str:
        """A polynomial in ``variable`` with its terms in descending powers (s² + 2ζωs + ω²)."""
        poly = sp.Poly(sp.expand(expr), variable)
        terms = [coefficient * variable**power for (power,), coefficient in sorted(poly.terms(), reverse=True)]
        pieces = self.pieces(sp.Add(*terms, evaluate=False), float("inf"), order=lambda t: -sp.degree(t, variable))
        return " ".join(pieces)

    def transfer_function(self, expr: sp.Expr, variable: sp.Symbol) -> str:
        """A rational function as one fraction, numerator and denominator in descending powers."""
        numerator, denominator = sp.fraction(sp.cancel(sp.together(expr)))
        return rf"\frac{{{self.polynomial(numerator, variable)}}}{{{self.polynomial(denominator, variable)}}}"

    def bmatrix(self, matrix: sp.MatrixBase, small: bool = False) -> str:
        """A matrix as ``bmatrix`` (for small ones; see ``matrix_width``), or
        as a bracketed ``smallmatrix`` for running text."""
        body = r" \\ ".join(
            " & ".join(self.latex(matrix[i, j]) for j in range(matrix.cols)) for i in range(matrix.rows)
        )
        if small:
            return rf"\left[\begin{{smallmatrix}} {body} \end{{smallmatrix}}\right]"
        return rf"\begin{{bmatrix}} {body} \end{{bmatrix}}"

    def matrix_width(self, matrix: sp.MatrixBase) -> float:
        """Estimated printed width of ``bmatrix(matrix)``, em."""
        columns = [max(latex_width(self.latex(matrix[i, j])) for i in range(matrix.rows)) for j in range(matrix.cols)]
        return sum(columns) + 1.0 * (matrix.cols - 1) + 1.2


def _sum_factor(term: sp.Expr) -> tuple[sp.Expr, sp.Expr] | None:
    """(coefficient, sum) for a product with exactly one sum among its factors, else None."""
    if not isinstance(term, sp.Mul):
        return None
    sums = [f for f in term.args if isinstance(f, sp.Add)]
    if len(sums) != 1:
        return None
    return sp.Mul(*[f for f in term.args if f is not sums[0]]), sums[0]


def pack_pieces(lhs: str, pieces: Sequence[str], width_em: float) -> tuple[Row, ...]:
    """Pack pieces greedily into rows of at most ``width_em`` (the first row
    starts at the relation, continuation rows are indented by a quad)."""
    if not pieces:
        return (Row(lhs, "0", True),)
    rows: list[list[str]] = [[]]
    used = 0.0
    indent = latex_width(r"\quad")
    for piece in pieces:
        width = latex_width("{}" + piece)  # a leading sign is a binary operator here
        limit = width_em - (indent if len(rows) > 1 else 0.0)
        if rows[-1] and used + width > limit:
            rows.append([])
            used = 0.0
            limit = width_em - indent
        rows[-1].append(piece)
        used += width
    out = []
    for k, row in enumerate(rows):
        text = " ".join(row)
        out.append(Row(lhs if k == 0 else "", text if k == 0 else "{} " + text, k == 0))
    return tuple(out)


# --- width model -------------------------------------------------------------------------------------------------

_TOKEN_RE = re.compile(r"\\[A-Za-z]+|\\.|[{}^_&]|\s+|.")
_ONE_ARGUMENT = {
    "sym", "dot", "ddot", "bar", "tilde", "hat", "vec", "mathrm", "mathit", "mathbf", "boldsymbol",
    "operatorname", "text", "textrm", "sqrt", "overline", "underline", "mathcal",
}  # fmt: skip
_FUNCTIONS = {"cos", "sin", "tan", "log", "exp", "ln", "det", "lim", "max", "min"}
_SPACES = {",": 0.17, ":": 0.22, ";": 0.28, "!": -0.17, " ": 0.33, "quad": 1.0, "qquad": 2.0}
_WIDE_GLYPHS = {"int": 0.9, "sum": 1.3, "infty": 1.0, "cdot": 0.78, "times": 1.2, "approx": 1.33, "to": 1.33}
_RELATIONS = set("=<>")
_BINARY = set("+-")


def _tokens(text: str) -> list[str]:
    return [t for t in _TOKEN_RE.findall(text) if not t.isspace()]


def _group(tokens: list[str], start: int) -> tuple[list[str], int]:
    """The tokens of the group or single token at ``start`` and the index after it."""
    if start >= len(tokens):
        return [], start
    if tokens[start] != "{":
        return [tokens[start]], start + 1
    depth, k = 0, start
    while k < len(tokens):
        if tokens[k] == "{":
            depth += 1
        elif tokens[k] == "}":
            depth -= 1
            if depth == 0:
                return tokens[start + 1 : k], k + 1
        k += 1
    raise ReportError("unbalanced braces in LaTeX")


def _width(tokens: list[str], scale: float) -> float:
    total, k = 0.0, 0
    previous_binary = True  # a leading sign is unary
    while k < len(tokens):
        tok = tokens[k]
        k += 1
        if tok in ("^", "_"):
            arg, k = _group(tokens, k)
            script = max(scale * 0.7, 0.5)
            width = _width(arg, script)
            # A subscript and a superscript on one base stack: count the wider.
            if k < len(tokens) and tokens[k] in ("^", "_") and tokens[k] != tok:
                arg2, k = _group(tokens, k + 1)
                width = max(width, _width(arg2, script))
            total += width
            previous_binary = False
            continue
        if tok == "{":
            arg, k = _group(tokens, k - 1)
            total += _width(arg, scale)
            previous_binary = False
            continue
        if tok.startswith("\\"):
            name = tok[1:]
            if name == "frac":
                num, k = _group(tokens, k)
                den, k = _group(tokens, k)
                total += max(_width(num, scale), _width(den, scale)) + 0.3 * scale
            elif name in ("left", "right"):
                k += 1  # the delimiter
                total += 0.45 * scale
            elif name in _ONE_ARGUMENT:
                arg, k = _group(tokens, k)
                factor = 1.1 if name in ("mathrm", "text", "operatorname", "textrm") else 1.0
                total += factor * _width(arg, scale) + (0.8 * scale if name == "sqrt" else 0.0)
            elif name in _FUNCTIONS:
                total += (0.5 * len(name) + 0.17) * scale
            elif name in _SPACES:
                total += _SPACES[name] * scale
            elif name in _WIDE_GLYPHS:
                total += _WIDE_GLYPHS[name] * scale
            elif name in ("limits", "nolimits", "displaystyle", "textstyle"):
                pass
            elif name == "begin":
                environment, k = _group(tokens, k)
                body, k = _environment(tokens, k, "".join(environment))
                total += _matrix_width(body, scale)
            else:
                total += 0.6 * scale  # Greek letters and other symbols
            previous_binary = name in ("cdot", "times")
            continue
        if tok in _RELATIONS:
            total += 1.33 * scale
            previous_binary = True
        elif tok in _BINARY:
            total += (0.78 if previous_binary else 1.22) * scale
            previous_binary = True
        elif tok in "()[]|":
            total += 0.39 * scale
            previous_binary = tok in "(["
        elif tok == ",":
            total += 0.45 * scale
            previous_binary = True
        elif tok == "&":
            pass
        elif tok.isdigit():
            total += 0.5 * scale
            previous_binary = False
        else:
            total += _GLYPH.get(tok, 0.75 if tok.isupper() else 0.58) * scale
            previous_binary = False
    return total


_GLYPH = {"m": 0.88, "w": 0.72, "M": 0.97, "W": 1.05, "Q": 0.8, "i": 0.35, "l": 0.3, "j": 0.41, "I": 0.44}


def _environment(tokens: list[str], start: int, name: str) -> tuple[list[str], int]:
    """The tokens up to the matching ``\\end{name}`` and the index after it."""
    depth, k = 1, start
    while k < len(tokens):
        if tokens[k] in (r"\begin", r"\end") and k + 1 < len(tokens):
            group, after = _group(tokens, k + 1)
            if "".join(group) == name:
                depth += 1 if tokens[k] == r"\begin" else -1
                if depth == 0:
                    return tokens[start:k], after
            k = after
            continue
        k += 1
    raise ReportError(f"unterminated environment {name}")


def _matrix_width(tokens: list[str], scale: float) -> float:
    """Width of a matrix body: columns side by side (widest cell each), brackets."""
    rows: list[list[list[str]]] = [[[]]]
    depth = 0
    for tok in tokens:
        if tok == "{":
            depth += 1
        elif tok == "}":
            depth -= 1
        if depth == 0 and tok == r"\\":
            rows.append([[]])
        elif depth == 0 and tok == "&":
            rows[-1].append([])
        else:
            rows[-1][-1].append(tok)
    columns = max(len(r) for r in rows)
    widths = [0.0] * columns
    for row in rows:
        for j, cell in enumerate(row):
            widths[j] = max(widths[j], _width(cell, scale))
    return sum(widths) + (columns - 1) * 0.9 * scale + 1.0 * scale


def latex_width(text: str) -> float:
    """Estimated width of a math-mode LaTeX fragment in em (display style)."""
    return _width(_tokens(text), 1.0)
