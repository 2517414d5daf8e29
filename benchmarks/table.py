"""Rows of the side-by-side benchmark table (ours against a peer in the
same run) and their output as text, Markdown and CSV."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Row:
    """One operation timed for us and for a peer in the same run (seconds);
    ``goal`` is the largest ours/peer ratio wanted (or, with no peer, the
    largest time in s)."""

    operation: str
    ours_s: float
    peer_s: float | None
    goal: float
    peer: str = ""
    note: str = ""

    @property
    def ratio(self) -> float | None:
        return None if self.peer_s is None else self.ours_s / self.peer_s

    @property
    def met(self) -> bool:
        value = self.ours_s if self.ratio is None else self.ratio
        return value <= self.goal

    def goal_text(self) -> str:
        return f"≤ {self.goal:g} s" if self.peer_s is None else f"≤ {self.goal:g}"


def seconds(value: float | None) -> str:
    """A time with a unit that keeps 3 significant digits."""
    if value is None or not math.isfinite(value):
        return "–"
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if value >= scale:
            return f"{value / scale:.3g} {unit}"
    return f"{value * 1e9:.3g} ns"


HEADER = ("operation", "ours", "peer", "ours/peer", "goal", "met")


def cells(row: Row) -> tuple[str, ...]:
    ratio = "–" if row.ratio is None else f"{row.ratio:.3g}"
    return (row.operation, seconds(row.ours_s), seconds(row.peer_s), ratio, row.goal_text(), "yes" if row.met else "no")


def text_table(rows: list[Row]) -> str:
    table = [HEADER, *map(cells, rows)]
    widths = [max(len(r[i]) for r in table) for i in range(len(HEADER))]
    lines = [" | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in table]
    lines.insert(1, "-+-".join("-" * w for w in widths))
    peers = [f"  {row.operation}: peer = {row.peer}" + (f"; {row.note}" if row.note else "") for row in rows]
    return "\n".join([*lines, "", *peers])


def markdown_table(rows: list[Row], machine: str) -> str:
    lines = [f"Machine: {machine}", "", "| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(cells(row)) + " |" for row in rows]
    lines += ["", *(f"- {row.operation}: peer = {row.peer}" + (f"; {row.note}" if row.note else "") for row in rows)]
    return "\n".join(lines) + "\n"


def write_csv(rows: list[Row], path: Path) -> None:
    with path.open("w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(["operation", "ours_s", "peer_s", "ratio", "goal", "met", "peer", "note"])
        for row in rows:
            peer = "" if row.peer_s is None else f"{row.peer_s:.6g}"
            ratio = "" if row.ratio is None else f"{row.ratio:.4g}"
            writer.writerow([row.operation, f"{row.ours_s:.6g}", peer, ratio, row.goal, row.met, row.peer, row.note])
