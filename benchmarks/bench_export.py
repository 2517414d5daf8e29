"""Benchmark of the MATLAB/Octave export (issue 12).

    .venv/bin/python benchmarks/bench_export.py

Times the rendering of the MATLAB functions from a derivation (the
derivation itself excluded: `bench_model.py` times it), one `.mat` export of
100 conditions, and, where GNU Octave is installed, the exported
`bact_state_space` in Octave for 1 and for 1000 conditions (timed inside
Octave, so without its start-up, which is reported on its own).
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import bact_symbolic
from bact_symbolic.derivation import generate
from bact_symbolic.derivation.bact import derive
from bact_symbolic.export.mat import write_mat
from bact_symbolic.export.matlab import parameter_values, render_matlab
from timing import best_of

OCTAVE_SCRIPT = """
addpath('{folder}');
[A, B, C, D] = bact_state_space(125, 400);
times = zeros(1, 5);
for r = 1:5
    tic;
    for i = 1:100
        [A, B, C, D] = bact_state_space(125, 400);
    end
    times(r) = toc / 100;
end
one = median(times);
q = linspace(0, 200, 1000);
times = zeros(1, 3);
for r = 1:3
    tic;
    [A, B, C, D] = bact_state_space(q, 400);
    times(r) = toc;
end
printf('%.6f %.6f\\n', one, median(times));
"""


def main() -> None:
    model = bact_symbolic.load_model()
    d = derive(nonlinear=False)
    values = parameter_values(d, model.parameters)
    versions = generate.toolchain_versions()
    runs = []
    for _ in range(3):
        start = time.perf_counter()
        render_matlab(d, values, versions)
        runs.append(time.perf_counter() - start)
    print(f"render_matlab (5 files, derivation given): median {statistics.median(runs):.2f} s over 3 runs")

    with tempfile.TemporaryDirectory() as folder:
        q = np.linspace(0.0, 200.0, 100)
        path = Path(folder) / "bact.mat"
        t = best_of(lambda: write_mat(model, q, 400.0, path), repeat=5, number=5)
        print(f"write_mat, 100 conditions: {t * 1e3:.1f} ms per file ({path.stat().st_size / 1024:.0f} KiB)")

        octave = shutil.which("octave-cli")
        if octave is None:
            print("octave-cli not found: install the Debian package `octave` for the Octave timings")
            return
        matlab = Path(folder) / "matlab"
        generate.write_files(render_matlab(d, values, versions), matlab)
        script = Path(folder) / "bench.m"
        script.write_text(OCTAVE_SCRIPT.format(folder=matlab), encoding="utf-8")
        command = [octave, "--norc", "--quiet", "--no-history", "--no-window-system"]
        start = time.perf_counter()
        subprocess.run([*command, "--eval", "1;"], check=True, capture_output=True)
        print(f"octave-cli start-up and exit: {time.perf_counter() - start:.2f} s")
        output = subprocess.run([*command, str(script)], check=True, capture_output=True, text=True).stdout
        one, thousand = (float(word) for word in output.split())
        print(f"Octave bact_state_space(125, 400): {one * 1e3:.2f} ms per call")
        per_condition_ms = thousand / 1000 * 1e3
        print(
            f"Octave bact_state_space(1000 q values, 400): {thousand:.2f} s ({per_condition_ms:.2f} ms per condition)"
        )


if __name__ == "__main__":
    main()
