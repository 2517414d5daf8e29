"""Benchmark of the closed loop (issue 11): the closed-loop flutter point at
one speed against the open-loop one (the requirement: less than 3 times its
cost), and the margins (of the LQG loop, a two-loop controller and a
60-state one) and LQG design.

    .venv/bin/python benchmarks/bench_closed_loop.py

Controllers: the shipped LQG example (8 states, continuous), a first-order
continuous one and a static gain (a feed-through: the algebraic loop), and
a digital one (dt = 5 ms, 1 sample of delay).
Each ratio comes from alternating rounds of the closed and the open loop,
the fastest round of each (``timing.side_by_side``: the shared machine's
drift moved it by a third otherwise); the other times are medians of
repeated runs (``timing.best_of``).

Two ratios per loop: at a speed already prepared (the point's own search:
what both analyses keep per model and speed, the open loop's in-vacuo
modes, the closed loop's loop, its q̄ = 0 poles and their names, is
reused), and at a new speed each call, as a flutter boundary sweeps them
(that preparation included on both sides).
"""

from __future__ import annotations

import itertools

import numpy as np

import bact_symbolic
from bact_symbolic.analysis.flutter import flutter_point
from bact_symbolic.controller.design import design_lqg
from bact_symbolic.controller.file import load_controller, make_controller
from bact_symbolic.controller.flutter import closed_loop_flutter_point
from bact_symbolic.controller.margins import margins
from bact_symbolic.controller.report_section import EXAMPLE
from timing import best_of, side_by_side


def main() -> None:
    model = bact_symbolic.load_model()
    lqg = load_controller(EXAMPLE, model)
    digital = make_controller(["tei"], ["te_cmd"], [[0.9]], [[1.0]], [[-0.004]], [[-0.01]], dt=0.005, delay_samples=1)
    first_order = make_controller(["tei"], ["te_cmd"], [[-20.0]], [[1.0]], [[-0.2]], [[0.0]])
    static = make_controller(["tei"], ["te_cmd"], [], [], [], [[-0.02]])

    def open_loop():
        return flutter_point(model, 400.0)

    print(f"{'open-loop flutter point, 400 fps':58s} {1e3 * best_of(open_loop, repeat=7, number=5):8.2f} ms")
    loops = (
        ("LQG, 8 states, continuous", lqg),
        ("first order, continuous", first_order),
        ("static gain, continuous (feed-through)", static),
        ("digital, dt 5 ms, 1-sample delay", digital),
    )
    fresh = itertools.count(1)

    def new_speed() -> float:
        return 400.0 + 1e-7 * next(fresh)  # a speed no cache has seen

    for name, controller in loops:
        closed_s, open_s = side_by_side(lambda c=controller: closed_loop_flutter_point(model, c, 400.0), open_loop)
        point = closed_loop_flutter_point(model, controller, 400.0)
        print(
            f"{'closed-loop flutter point, ' + name:58s} {1e3 * closed_s:8.2f} ms  "
            f"ratio {closed_s / open_s:5.2f} (requirement < 3); {point.kind} at {point.q_psf:.4f} psf"
        )
        new_closed_s, new_open_s = side_by_side(
            lambda c=controller: closed_loop_flutter_point(model, c, new_speed()),
            lambda: flutter_point(model, new_speed()),
            rounds=7,
        )
        print(
            f"{'  the same at a new speed each call':58s} {1e3 * new_closed_s:8.2f} ms  "
            f"ratio {new_closed_s / new_open_s:5.2f} (open loop {1e3 * new_open_s:.2f} ms)"
        )
    margin_s = best_of(lambda: margins(model, lqg, 170.0, 400.0), repeat=5, number=1)
    print(f"{'margins of the LQG loop at 170 psf':58s} {1e3 * margin_s:8.2f} ms")
    two_loops = make_controller(
        ["tei", "teo", "pitch"],
        ["te_cmd", "us_cmd"],
        [[-8.0, 3.0], [-3.0, -8.0]],
        [[1.0, -0.5, 2.0], [0.3, 1.0, -1.0]],
        [[-0.04, 0.01], [0.02, 0.03]],
        [[-0.01, 0.004, 0.05], [0.002, -0.003, 0.0]],
    )
    margin_s = best_of(lambda: margins(model, two_loops, 140.0, 400.0), repeat=5, number=1)
    print(f"{'margins of a two-loop controller at 140 psf':58s} {1e3 * margin_s:8.2f} ms")
    margin_s = best_of(lambda: margins(model, high_order(60), 120.0, 400.0), repeat=3, number=1)
    print(f"{'margins of a 60-state controller at 120 psf':58s} {1e3 * margin_s:8.2f} ms")
    design_s = best_of(lambda: design_lqg(model, 170.0, 400.0, ["tei", "teo"], ["te"]), repeat=5, number=1)
    print(f"{'LQG design at 170 psf, 400 fps':58s} {1e3 * design_s:8.2f} ms")


def high_order(order: int):
    """A stable random controller of that order, from the flap's two accelerometers to its command."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((order, order))
    A -= (np.abs(np.linalg.eigvals(A)).max() + 30.0) * np.eye(order)
    B, C = rng.standard_normal((order, 2)), 0.02 * rng.standard_normal((1, order))
    return make_controller(["tei", "teo"], ["te_cmd"], A, B, C, [[-0.002, 0.001]])


if __name__ == "__main__":
    main()
