"""Benchmark of the discrepancy workflow (issue 5): a dataset of
3 conditions × 2 inputs × 4 outputs × 200 frequencies (plus statics and the
flutter onset) analysed against the whole catalog.

    .venv/bin/python benchmarks/bench_discrepancy.py

Runs on tests/data/example-delay (made by a separate implementation) and on
synthetic datasets of the same size from tests/synthetic.py with other
hidden effects; prints wall time, the effect named and the gap.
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

import bact_symbolic  # noqa: E402
from bact_symbolic.discrepancy.workflow import run  # noqa: E402


def timed(folder: Path) -> None:
    start = time.perf_counter()
    result = run(folder)
    seconds = time.perf_counter() - start
    data = result.to_json()
    channels = len(result.dataset.channels)
    points = sum(c.frequency_hz.size for c in result.dataset.channels)
    print(
        f"{folder.name:28s} {channels} channels, {points} FRF points: {seconds:5.1f} s  -> {data['effect']:24s} "
        f"gap {data['gap_before']:.2f} -> {data['gap_after']:.2f}"
    )


def main() -> None:
    from synthetic import make_truth, write_dataset

    timed(ROOT / "tests" / "data" / "example-delay")
    paper = bact_symbolic.load_model().parameters.scalars()
    with tempfile.TemporaryDirectory() as tmp:
        for effect in ("none", "structural_mode", "unsteady_aerodynamics", ("time_delay", "structural_damping")):
            key = "+".join((effect,) if isinstance(effect, str) else effect)
            rng = np.random.default_rng(zlib.crc32(key.encode()))
            folder = write_dataset(Path(tmp) / key, make_truth(effect, paper, rng), rng)
            timed(folder)


if __name__ == "__main__":
    main()
