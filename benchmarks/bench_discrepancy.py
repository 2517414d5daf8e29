"""Benchmark of the discrepancy workflow (issues 5, 9, 14): a dataset of
3 conditions × 2 inputs × 4 outputs × 200 frequencies (plus statics and the
flutter onset) analysed against the whole catalog (goal: 15 s each on 2 cores).

    .venv/bin/python benchmarks/bench_discrepancy.py

Runs on tests/data/example-delay (made by a separate implementation), on
synthetic datasets of the same size from tests/synthetic.py with other
hidden effects, and on the paper's Table 6; prints wall time, the effects
named and the gap.
"""

from __future__ import annotations

import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import bact_symbolic  # noqa: E402
from bact_symbolic.discrepancy.workflow import run  # noqa: E402


def timed(folder: Path) -> None:
    start = time.perf_counter()
    result = run(folder)
    seconds = time.perf_counter() - start
    data = result.to_json()
    channels = len(result.dataset.channels)
    points = sum(c.frequency_hz.size for c in result.dataset.channels)
    named = " + ".join(e["effect"] for e in data["effects"]) or "none"
    print(
        f"{folder.name:30s} {channels:2d} channels, {points:4d} FRF points: {seconds:5.1f} s  -> {named:44s} "
        f"gap {data['gap_before']:.2f} -> {data['gap_after']:.2f}",
        flush=True,
    )


def main() -> None:
    from rows_discrepancy import EFFECTS, PAPER_TABLE6
    from synthetic import make_truth, write_dataset

    timed(ROOT / "tests" / "data" / "example-delay")
    paper = bact_symbolic.load_model().parameters.scalars()
    with tempfile.TemporaryDirectory() as tmp:
        for effect in EFFECTS:
            key = "+".join((effect,) if isinstance(effect, str) else effect)
            rng = np.random.default_rng(zlib.crc32(key.encode()))
            folder = write_dataset(Path(tmp) / key, make_truth(effect, paper, rng), rng)
            timed(folder)
    timed(PAPER_TABLE6)


if __name__ == "__main__":
    main()
