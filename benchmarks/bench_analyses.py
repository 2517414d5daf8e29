"""Benchmark of the analyses (issue 3) next to python-control on the same system.

    .venv/bin/python benchmarks/bench_analyses.py

Times a flutter solve at 400 fps, a 1,000-point frequency response with all
inputs and outputs, and a turbulence RMS computation, each done by
``bact_symbolic.analysis`` and by python-control's own functions on the same
system (``control.StateSpace``, ``poles``, ``frequency_response``, ``lyap``);
then the whole-process time of ``bact flutter --json``.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

import bact_symbolic
from bact_symbolic.analysis.flutter import flutter_point
from bact_symbolic.analysis.frequency import evaluate, frequency_response
from bact_symbolic.analysis.turbulence import rms_response
from timing import best_of


def control_system(model, control, q_psf: float, velocity_fps: float = 400.0):
    """The model as python-control's StateSpace (turbulence at 400 fps)."""
    del control  # Model.state_space imports it
    return model.state_space(q_psf, velocity_fps, 400.0)


def control_flutter(model, control, velocity_fps: float = 400.0) -> float:
    """The same algorithm on python-control objects: a StateSpace and its poles
    per condition, a 201-point coarse scan of [0, 1000] psf, Brent to 1e-6."""

    def growth(q: float) -> float:
        return float(np.max(control.poles(control_system(model, control, q, velocity_fps)).real))

    grid = np.linspace(0.0, 1000.0, 201)
    values = [growth(q) for q in grid]
    k = next(i for i, v in enumerate(values) if v > 0)
    return brentq(growth, grid[k - 1], grid[k], xtol=1e-12, rtol=1e-6)


def control_rms(system, control) -> np.ndarray:
    """RMS of the four accelerometers due to eta: control.lyap, strictly proper part."""
    A, B, C = (np.asarray(x) for x in (system.A, system.B, system.C))
    b = B[:, [3]]
    P = control.lyap(A, b @ b.T)
    return np.sqrt(np.diag(C[:4] @ P @ C[:4].T))


def row(label: str, ours: float, theirs: float) -> None:
    print(f"  {label:<58} ours {ours * 1e3:9.3f} ms   python-control {theirs * 1e3:9.3f} ms   x{theirs / ours:6.1f}")


def main() -> None:
    import control

    model = bact_symbolic.load_model()
    system = control_system(model, control, 125.0)
    print(f"python-control {control.__version__}, numpy {np.__version__}; median of 15 runs")

    ours_point = flutter_point(model, 400.0)
    theirs_q = control_flutter(model, control)
    t_ours = best_of(lambda: flutter_point(model, 400.0), repeat=15, number=20)
    t_theirs = best_of(lambda: control_flutter(model, control), repeat=15, number=2)
    print(f"flutter at 400 fps: ours {ours_point.q_psf:.6f} psf, python-control {theirs_q:.6f} psf")
    row("flutter solve (rtol 1e-6) vs 201-point scan + Brent on poles", t_ours, t_theirs)

    omega = 2 * np.pi * np.linspace(0.0, 12.0, 1000)
    m = model.matrices(125.0, 400.0)
    ours = evaluate(m.A, m.B, m.C, m.D, omega)
    theirs = control.frequency_response(system, omega)
    reference = np.moveaxis(np.asarray(theirs.magnitude * np.exp(1j * theirs.phase)), -1, 0)
    error = np.abs(ours - reference).max() / np.abs(reference).max()
    print(f"frequency response, 1000 frequencies x 6 outputs x 4 inputs: max relative difference {error:.1e}")
    t_theirs = best_of(lambda: control.frequency_response(system, omega), repeat=15, number=5)
    for method in ("blocks", "schur", "solve"):
        t_ours = best_of(lambda: evaluate(m.A, m.B, m.C, m.D, omega, method), repeat=15, number=20)  # noqa: B023
        row(f"FRF kernel evaluate(..., method={method!r}) vs frequency_response", t_ours, t_theirs)
    f_hz = omega / (2 * np.pi)
    t_ours = best_of(lambda: frequency_response(model, 125.0, 400.0, f_hz), repeat=15, number=20)
    t_theirs = best_of(
        lambda: control.frequency_response(control_system(model, control, 125.0), omega), repeat=15, number=5
    )
    row("FRF from (q, U): frequency_response vs state_space + frequency_response", t_ours, t_theirs)

    q = 0.9 * ours_point.q_psf
    system_q = control_system(model, control, q)
    ours_rms = rms_response(model, q, 400.0, 400.0)
    theirs_rms = control_rms(system_q, control)
    print(f"RMS at 0.9 q_f: TEI ours {ours_rms['tei']:.6f} g, python-control {theirs_rms[2]:.6f} g")
    t_ours = best_of(lambda: rms_response(model, q, 400.0, 400.0), repeat=15, number=50)
    t_theirs = best_of(lambda: control_rms(control_system(model, control, q), control), repeat=15, number=50)
    row("turbulence RMS, 4 sensors (Lyapunov)", t_ours, t_theirs)

    def process(*argv: str, python: bool = True) -> float:
        runs = []
        for _ in range(10):
            start = time.perf_counter()
            subprocess.run([sys.executable, *argv] if python else list(argv), check=True, capture_output=True)
            runs.append(time.perf_counter() - start)
        return statistics.median(runs)

    print("whole process, median of 10 runs:")
    script = Path(sys.executable).with_name("bact")
    if script.exists():
        seconds = process(str(script), "flutter", "--json", python=False)
        print(f"  bact flutter --json (console script)     {seconds:.3f} s")
    print(f"  python -m bact_symbolic flutter --json   {process('-m', 'bact_symbolic', 'flutter', '--json'):.3f} s")
    print(f"  python -c 'import control' (for scale)   {process('-c', 'import control'):.3f} s")
    print(f"  python -c 'import bact_symbolic'         {process('-c', 'import bact_symbolic'):.3f} s")


if __name__ == "__main__":
    main()
