"""Benchmark of the exact sensitivities (issue 13, item 1).

    .venv/bin/python benchmarks/bench_sensitivity.py

Times the generation of the sensitivity module from a derivation (SymPy),
one call of the generated derivatives (state matrix, equilibrium), a batched
call, the complete flutter sensitivity (flutter point, Newton polish,
eigenvectors, all parameters) and, for comparison, what central finite
differences of the flutter solve would cost (two solves per parameter).
"""

from __future__ import annotations

import time

import numpy as np

import bact_symbolic
from bact_symbolic.analysis.flutter import flutter_point
from bact_symbolic.analysis.sensitivity import equilibrium_sensitivity, flutter_sensitivity, sensitivity_at
from bact_symbolic.generated import bact_sensitivity
from timing import best_of


def main() -> None:
    from bact_symbolic.derivation import generate
    from bact_symbolic.derivation.bact import derive

    start = time.perf_counter()
    d = derive()
    print(f"derive() for reference: {time.perf_counter() - start:.2f} s")
    t = best_of(lambda: generate.render_sensitivity(d), repeat=3, number=1)
    print(f"render_sensitivity (derivatives, CSE, template, ruff): {t:.2f} s")

    model = bact_symbolic.load_model()
    params = model.parameter_vector(400.0)
    n = len(params)
    t = best_of(lambda: bact_sensitivity.state_matrix_sensitivities(params, 150.0, 400.0), repeat=5, number=200)
    print(f"state_matrix_sensitivities, one condition (A, {n} dA/dp, dA/dq): {t * 1e6:.0f} us per call")
    q = np.linspace(1.0, 200.0, 1000)
    t = best_of(lambda: bact_sensitivity.state_matrix_sensitivities(params, q, 400.0), repeat=5, number=3)
    print(f"state_matrix_sensitivities over 1,000 dynamic pressures: {t * 1e3:.1f} ms ({t / q.size * 1e6:.1f} us each)")
    delta = np.zeros(3)
    t = best_of(lambda: bact_sensitivity.equilibrium_sensitivities(params, 120.0, 0.08, delta), repeat=5, number=500)
    print(f"equilibrium_sensitivities, one condition: {t * 1e6:.0f} us per call")

    t_point = best_of(lambda: flutter_point(model, 400.0), repeat=5, number=20)
    print(f"flutter_point at 400 fps (for reference): {t_point * 1e3:.2f} ms")
    point = flutter_point(model, 400.0)
    t_at = best_of(lambda: sensitivity_at(model, point), repeat=5, number=50)
    print(f"sensitivity_at the flutter point (polish, eigenvectors, all {n} parameters): {t_at * 1e3:.2f} ms")
    t = best_of(lambda: flutter_sensitivity(model, 400.0), repeat=5, number=20)
    print(f"flutter_sensitivity at 400 fps (flutter point included): {t * 1e3:.2f} ms")
    print(f"central finite differences instead: 2 x {n} flutter solves ~ {2 * n * t_point * 1e3:.0f} ms "
          f"({2 * n * t_point / t:.0f}x)")  # fmt: skip
    t = best_of(lambda: equilibrium_sensitivity(model, 120.0, 4.5), repeat=5, number=200)
    print(f"equilibrium_sensitivity (Table 6 condition), all parameters: {t * 1e6:.0f} us")


if __name__ == "__main__":
    main()
