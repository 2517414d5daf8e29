"""The discrepancy workflow's row (no peer: a time goal), and its cost
against the dataset size. Datasets: the committed example and synthetic ones
from ``tests/synthetic.py`` (an independent frequency-domain truth model)."""

from __future__ import annotations

import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np

import bact_symbolic
from table import Row
from timing import ROOT

sys.path.insert(0, str(ROOT / "tests"))

#: Hidden effects of the synthetic benchmark datasets (one dataset each).
EFFECTS = (
    "none",
    "structural_mode",
    "unsteady_aerodynamics",
    ("time_delay", "structural_damping"),
    "stability_derivatives:C_Malpha",
)
#: The paper's own static data (Table 6).
PAPER_TABLE6 = ROOT / "src" / "bact_symbolic" / "data" / "examples" / "paper-table6"


def _key(effect) -> str:
    return "+".join((effect,) if isinstance(effect, str) else effect)


def synthetic_dataset(folder: Path, effect, q_values=(60.0, 95.0, 120.0)) -> Path:
    from synthetic import make_truth, write_dataset

    paper = bact_symbolic.load_model().parameters.scalars()
    rng = np.random.default_rng(zlib.crc32(_key(effect).encode()))
    return write_dataset(folder, make_truth(effect, paper, rng), rng, q_values=tuple(q_values))


def timed_run(folder: Path) -> float:
    from bact_symbolic.discrepancy.workflow import run

    start = time.perf_counter()
    run(folder)
    return time.perf_counter() - start


def discrepancy_rows(runs: int) -> list[Row]:
    """One row per benchmark dataset: the whole catalog, goal 15 s."""
    del runs  # one run each: they take seconds
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folders = [ROOT / "tests" / "data" / "example-delay"]
        folders += [synthetic_dataset(Path(tmp) / _key(e), e) for e in EFFECTS]
        folders.append(PAPER_TABLE6)
        for folder in folders:
            rows.append(Row(f"bact discrepancy: {folder.name}", timed_run(folder), None, 15.0, "(none exists)"))
    return rows


def discrepancy_growth(conditions=(1, 2, 3, 5, 7, 10)) -> list[tuple[int, float]]:
    """(number of conditions, seconds) of the workflow on synthetic datasets
    with that many dynamic pressures (no hidden effect)."""
    points = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in conditions:
            q_values = np.linspace(50.0, 130.0, n) if n > 1 else np.array([95.0])
            folder = synthetic_dataset(Path(tmp) / f"n{n}", "none", q_values)
            points.append((n, timed_run(folder)))
            print(f"  discrepancy, {n:2d} condition(s): {points[-1][1]:.1f} s", flush=True)
    return points
