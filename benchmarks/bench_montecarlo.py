# ruff: noqa: E402 (BLAS threads are limited before numpy is imported)
"""Benchmark of the Monte Carlo flutter solve (issue 13): batched rows
against the single-point solve called in a loop.

    .venv/bin/python benchmarks/bench_montecarlo.py [--samples 5000] [--loop 200] [--workers N]

Samples: nine structural and aerodynamic parameters, each scaled by
1 + 0.08 N(0, 1) (seed 1), at 400 fps, q in [0, 1000] psf, 201 scan points,
rtol 1e-6. Prints the flutter solves per second of ``flutter_rows`` on one
core (in-process), of ``flutter_point(model.with_parameters(...))`` in a
loop over the first ``--loop`` samples (BLAS on one thread; the two
alternate for three rounds, each timed at its best), their ratio per
sample, and
that the two agree; with ``--workers`` also the whole ``run_montecarlo`` on
a local Dask cluster. Then the closed-loop rows (``--controller``: one
search per row) over the first ``--closed`` samples, with the shipped LQG
example and a static gain.
"""

from __future__ import annotations

import argparse
import math
import os
import time

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_variable] = "1"  # one core: BLAS must not thread the batched products (set before numpy loads)

import numpy as np

import bact_symbolic
from bact_symbolic.analysis.flutter import flutter_point, flutter_rows
from bact_symbolic.uncertainty.distributions import Samples
from bact_symbolic.uncertainty.montecarlo import parameter_rows, run_montecarlo

VARIED = ("K_theta", "K_h", "I_theta", "m", "zeta_theta", "C_Malpha", "C_Lalpha", "C_Mq", "C_Malphadot")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=5000)
    parser.add_argument("--loop", type=int, default=200)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--closed", type=int, default=200)
    args = parser.parse_args()
    model = bact_symbolic.load_model()
    rng = np.random.default_rng(1)
    nominal = np.array([model.parameters[name] for name in VARIED])
    samples = Samples(VARIED, nominal * (1 + 0.08 * rng.standard_normal((args.samples, len(VARIED)))), "bench")
    vectors = parameter_rows(model, samples, 400.0)

    flutter_rows(model, vectors[:50], 400.0)  # warm-up (imports)
    loop = min(args.loop, args.samples)
    models = [model.with_parameters(**dict(zip(VARIED, samples.values[i], strict=True))) for i in range(2)]
    [flutter_point(m, 400.0) for m in models]  # warm-up of the single-point path

    def batched():
        return flutter_rows(model, vectors, 400.0)

    def looped():
        return [
            flutter_point(model.with_parameters(**dict(zip(VARIED, samples.values[i], strict=True))), 400.0)
            for i in range(loop)
        ]

    # the two alternate, three rounds, each timed at its best: a shared machine's speed drifts
    times, results = {batched: [], looped: []}, {}
    for _ in range(3):
        for run in (batched, looped):
            start, cpu = time.perf_counter(), time.process_time()
            results[run] = run()
            times[run].append((time.perf_counter() - start, time.process_time() - cpu))
    rows, single = results[batched], results[looped]
    t_batched, c_batched = (min(column) / args.samples for column in zip(*times[batched], strict=True))
    t_loop, c_loop = (min(column) / loop for column in zip(*times[looped], strict=True))
    difference = max(abs(p.q_psf / rows.q_psf[i] - 1) for i, p in enumerate(single) if p.kind == "flutter")
    same = all(p.kind == rows.kind[i] and p.mode == rows.mode[i] for i, p in enumerate(single))

    kinds = {kind: rows.kind.count(kind) for kind in sorted(set(rows.kind))}
    print(f"{args.samples} samples at 400 fps ({kinds}), numpy {np.__version__}")
    print("  (wall clock; CPU time of this process in brackets: the machine may be shared)")
    print(f"  batched flutter_rows, one core:      {1 / t_batched:8.0f} solves/s ({1 / c_batched:8.0f})")
    print(f"  flutter_point in a loop ({loop} rows): {1 / t_loop:8.0f} solves/s ({1 / c_loop:8.0f})")
    print(
        f"  per-sample speed-up: x{t_loop / t_batched:.1f} (x{c_loop / c_batched:.1f}); same kinds and modes: "
        f"{same}; max relative q difference {difference:.1e}"
    )
    if args.workers:
        from bact_symbolic.distributed import executor

        with executor(workers=args.workers) as where:
            run_montecarlo(model, samples, 400.0, executor=where)  # warm the workers
            start = time.perf_counter()
            run_montecarlo(model, samples, 400.0, executor=where)
            seconds = time.perf_counter() - start
        print(f"  run_montecarlo on {args.workers} local Dask worker(s): {args.samples / seconds:10.0f} solves/s")
    closed_loop(model, Samples(VARIED, samples.values[: args.closed], "bench"))


def closed_loop(model, samples: Samples) -> None:
    """Closed-loop rows per second (best of three runs), one core."""
    from bact_symbolic.controller.file import load_controller, make_controller
    from bact_symbolic.controller.report_section import EXAMPLE

    loops = (
        ("shipped LQG example (8 states)", load_controller(EXAMPLE, model)),
        ("static gain tei -> te_cmd", make_controller(["tei"], ["te_cmd"], [], [], [], [[-0.02]])),
    )
    for name, controller in loops:
        best = math.inf
        for _ in range(3):
            start = time.perf_counter()
            result = run_montecarlo(model, samples, 400.0, controller=controller)
            best = min(best, time.perf_counter() - start)
        kinds = {kind: result.rows.kind.count(kind) for kind in sorted(set(result.rows.kind))}
        print(f"  closed loop, {name}: {len(samples) / best:8.0f} solves/s ({len(samples)} rows, {kinds})")


if __name__ == "__main__":
    main()
