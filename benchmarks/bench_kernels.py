"""The numeric kernels of issue 14 next to their peers, in one run:

    .venv/bin/python benchmarks/bench_kernels.py [--rounds 30]

- flutter solve at 400 fps (rtol 1e-6) vs a plain bisection of the largest
  real part of the hand model's wing eigenvalues (tests/hand_reference.py
  ``eq22``) on [0, 1000] psf to rtol 1e-6;
- the 1000-frequency response, all 4 inputs x 6 outputs, vs
  ``control.frequency_response`` on the same system;
- the turbulence RMS of the four accelerometers at 0.9 q_f, matrices
  built in both (``rms_response`` vs ``Model.state_space`` + ``control.lyap``).

Each pair runs interleaved, ``--rounds`` times; the table gives the best
time of each (the least disturbed run on a shared machine) and the ratio
ours / peer (smaller is faster). The flutter solve is also split into the
time spent in ``model.aeroelastic_matrix`` and in the kernel itself.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import bact_symbolic
import hand_reference
from bact_symbolic.analysis.flutter import flutter_point
from bact_symbolic.analysis.frequency import evaluate
from bact_symbolic.analysis.turbulence import rms_response


def hand_values(model, velocity_fps: float = 400.0) -> dict:
    values = model.parameters.scalars()
    row = model.parameters.turbulence_row(velocity_fps)
    return values | {"alpha_t": row.alpha_t, "beta_p": row.beta_p, "gamma_p": row.gamma_p, "L_t": row.L_t}


def bisection(values: dict, velocity_fps: float = 400.0, rtol: float = 1e-6) -> float:
    """The peer: bisection of max Re eig of the hand Eq 22 A on [0, 1000] psf."""

    def growth(q: float) -> float:
        return float(np.linalg.eigvals(hand_reference.eq22(values, q, velocity_fps)["A"]).real.max())

    lo, hi = 0.0, 1000.0
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if growth(mid) > 0 else (mid, hi)
    return hi


def mean_time(function, number: int) -> float:
    start = time.perf_counter()
    for _ in range(number):
        function()
    return (time.perf_counter() - start) / number


def race(ours, peer, rounds: int, n_ours: int, n_peer: int) -> tuple[float, float]:
    ours(), peer()
    t_ours, t_peer = [], []
    for _ in range(rounds):
        t_ours.append(mean_time(ours, n_ours))
        t_peer.append(mean_time(peer, n_peer))
    return min(t_ours), min(t_peer)


def row(label: str, ours: float, peer: float, goal: float) -> None:
    verdict = "ok" if ours / peer <= goal else "ABOVE GOAL"
    print(f"  {label:<44} {ours * 1e3:9.3f} ms  {peer * 1e3:9.3f} ms  {ours / peer:7.3f}  (goal <= {goal})  {verdict}")


def flutter_split(model, number: int = 200) -> tuple[float, float]:
    """(total, in aeroelastic_matrix) per solve, best of 15 batches."""
    original = model.aeroelastic_matrix
    spent = [0.0]

    def timed(*args, **kwargs):
        start = time.perf_counter()
        result = original(*args, **kwargs)
        spent[0] += time.perf_counter() - start
        return result

    model.aeroelastic_matrix = timed
    try:
        best = None
        for _ in range(15):
            spent[0] = 0.0
            total = mean_time(lambda: flutter_point(model, 400.0), number)
            if best is None or total < best[0]:
                best = (total, spent[0] / number)
        return best
    finally:
        del model.aeroelastic_matrix


def main() -> None:
    import control

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=30)
    rounds = parser.parse_args().rounds
    model = bact_symbolic.load_model()
    values = hand_values(model)
    ours_q, peer_q = flutter_point(model, 400.0).q_psf, bisection(values)
    print(f"numpy {np.__version__}, python-control {control.__version__}; best of {rounds} interleaved rounds")
    print(f"flutter q at 400 fps: ours {ours_q:.6f} psf, bisection of the hand model {peer_q:.6f} psf")
    print(f"  {'operation':<44} {'ours':>12} {'peer':>12} {'ratio':>7}")
    ours, peer = race(lambda: flutter_point(model, 400.0), lambda: bisection(values), rounds, 20, 2)
    row("flutter solve, 400 fps, rtol 1e-6", ours, peer, 0.10)

    system = model.state_space(125.0, 400.0)
    omega = 2 * np.pi * np.linspace(0.0, 12.0, 1000)
    m = model.matrices(125.0, 400.0)
    ours, peer = race(
        lambda: evaluate(m.A, m.B, m.C, m.D, omega), lambda: control.frequency_response(system, omega), rounds, 5, 1
    )
    row("1000-frequency response, 4 x 6 channels", ours, peer, 0.05)

    q = 0.9 * ours_q

    def lyap():
        s = model.state_space(q, 400.0, 400.0)
        A, B, C = (np.asarray(x) for x in (s.A, s.B, s.C))
        b = B[:, [3]]
        return np.sqrt(np.diag(C[:4] @ control.lyap(A, b @ b.T) @ C[:4].T))

    difference = np.max(np.abs(np.array(list(rms_response(model, q).rms_g.values())) / lyap() - 1))
    ours, peer = race(lambda: rms_response(model, q, 400.0, 400.0), lyap, rounds, 20, 20)
    row("turbulence RMS at 0.9 q_f, build included", ours, peer, 0.3)
    print(f"  (RMS relative difference from control.lyap: {difference:.1e})")

    total, evaluation = flutter_split(model)
    print(
        f"flutter solve split: {total * 1e6:.0f} us = {evaluation * 1e6:.0f} us in model.aeroelastic_matrix "
        f"(2 calls) + {(total - evaluation) * 1e6:.0f} us kernel"
    )


if __name__ == "__main__":
    main()
