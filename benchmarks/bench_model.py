"""Benchmark of the generated model and the derivation (issue 2).

    .venv/bin/python benchmarks/bench_model.py

Times `make derive`'s work (derive + generate, in a fresh process, SymPy
import included), one `state_space(...)` call (python-control object) and one
`matrices(...)` call, and one batched call over 10,000 dynamic pressures.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import bact_symbolic
from timing import best_of


def main() -> None:
    root = Path(__file__).resolve().parents[1]
    runs = []
    for _ in range(3):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "bact_symbolic.derivation", "--check"], cwd=root, check=True,
                       capture_output=True)  # fmt: skip
        runs.append(time.perf_counter() - start)
    print(f"derive + generate (fresh process, --check): median {statistics.median(runs):.2f} s over 3 runs")

    model = bact_symbolic.load_model()
    model.state_space(125.0, 400.0)  # warm: imports python-control once
    t = best_of(lambda: model.state_space(q_psf=125.0, velocity_fps=400.0), repeat=5, number=200)
    print(f"state_space(q_psf=125, velocity_fps=400) -> control.StateSpace: {t * 1e6:.0f} us per call")
    t = best_of(lambda: model.matrices(q_psf=125.0, velocity_fps=400.0), repeat=5, number=500)
    print(f"matrices(q_psf=125, velocity_fps=400) (A, B, C, D arrays): {t * 1e6:.0f} us per call")
    q = np.linspace(1.0, 200.0, 10_000)
    t = best_of(lambda: model.matrices(q_psf=q, velocity_fps=400.0), repeat=5, number=3)
    each = t / q.size * 1e6
    print(f"matrices over 10,000 dynamic pressures (one batched call): {t * 1e3:.1f} ms ({each:.2f} us each)")
    t = best_of(lambda: model.first_order(q, 400.0), repeat=5, number=3)
    print(f"Eq 22 first-order matrices over 10,000 dynamic pressures: {t * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
