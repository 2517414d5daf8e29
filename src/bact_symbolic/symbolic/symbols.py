"""Declared symbols: every parameter and signal the derivation uses, with its
LaTeX form, unit and meaning, so that code generation and the report agree.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp


@dataclass(frozen=True)
class Declared:
    """One declared quantity: a SymPy symbol plus what a reader needs to know."""

    symbol: sp.Symbol
    latex: str
    unit: str
    description: str
    must_be_positive: bool = False  # its value must be > 0 (a checked domain, not a SymPy assumption)

    @property
    def name(self) -> str:
        return self.symbol.name


@dataclass
class SymbolTable:
    """An ordered register of declared symbols.

    The order of declaration is the order of the generated parameter vector,
    so it must not depend on hashing: it is the order of the ``declare`` calls.
    """

    entries: dict[str, Declared] = field(default_factory=dict)

    def declare(
        self,
        name: str,
        latex: str,
        unit: str = "-",
        description: str = "",
        must_be_positive: bool = False,
        **assumptions: bool,
    ) -> sp.Symbol:
        """A new real symbol; ``must_be_positive``: every value given for it must be > 0
        (checked where values enter; the symbol carries no SymPy assumption, so
        the equations are the same either way)."""
        if name in self.entries:
            raise ValueError(f"symbol {name!r} declared twice")
        if not name.isidentifier():
            raise ValueError(f"symbol name {name!r} is not a Python identifier")
        symbol = sp.Symbol(name, real=True, **assumptions)
        self.entries[name] = Declared(symbol, latex, unit, description, must_be_positive)
        return symbol

    def __getitem__(self, name: str) -> sp.Symbol:
        return self.entries[name].symbol

    def __contains__(self, name: str) -> bool:
        return name in self.entries

    @property
    def symbols(self) -> list[sp.Symbol]:
        return [entry.symbol for entry in self.entries.values()]

    def latex_names(self) -> dict[sp.Symbol, str]:
        """The mapping ``sympy.latex(..., symbol_names=...)`` takes."""
        return {entry.symbol: entry.latex for entry in self.entries.values()}

    def merged(self, other: SymbolTable) -> SymbolTable:
        """A new table with this table's entries followed by the other's."""
        table = SymbolTable(dict(self.entries))
        for name, entry in other.entries.items():
            if name in table.entries and table.entries[name] != entry:
                raise ValueError(f"symbol {name!r} declared differently in two tables")
            table.entries[name] = entry
        return table
