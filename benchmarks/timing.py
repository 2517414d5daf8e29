"""Timing helpers shared by the benchmark scripts."""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def best_of(function, repeat: int, number: int) -> float:
    """Median over ``repeat`` runs of the mean time of ``number`` calls, in s
    (the median resists the bursts of a shared machine); one warm-up call
    first (lazy imports)."""
    function()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            function()
        times.append((time.perf_counter() - start) / number)
    return statistics.median(times)


def per_call(function: Callable[[], object], repeat: int = 7, budget_s: float = 0.05) -> float:
    """Seconds per call: ``best_of`` with as many calls per run as fit in
    about ``budget_s`` (at least one)."""
    start = time.perf_counter()
    function()
    once = max(time.perf_counter() - start, 1e-7)
    return best_of(function, repeat, max(1, int(budget_s / once)))


def side_by_side(
    ours: Callable[[], object], peer: Callable[[], object], rounds: int = 15, budget_s: float = 0.02
) -> tuple[float, float]:
    """Seconds per call of ``ours`` and ``peer``, measured in alternating
    rounds (each as many calls as fit in about ``budget_s``), the fastest
    round of each: a burst of the shared machine then slows both, or one
    round, not one side's whole measurement."""
    numbers = []
    for function in (ours, peer):
        function()  # warm-up (lazy imports)
        start = time.perf_counter()
        function()
        numbers.append(max(1, int(budget_s / max(time.perf_counter() - start, 1e-7))))
    best = [float("inf"), float("inf")]
    for _ in range(rounds):
        for side, (function, number) in enumerate(zip((ours, peer), numbers, strict=True)):
            start = time.perf_counter()
            for _ in range(number):
                function()
            best[side] = min(best[side], (time.perf_counter() - start) / number)
    return best[0], best[1]


def run_process(argv: Sequence[str], cwd: Path = ROOT) -> float:
    """Wall time (s) of one fresh process; fails loudly if it fails."""
    start = time.perf_counter()
    subprocess.run(list(argv), cwd=cwd, check=True, capture_output=True)
    return time.perf_counter() - start


def paired_processes(ours: Sequence[str], peer: Sequence[str], runs: int) -> tuple[float, float]:
    """Median wall times (s) of two commands run alternately ``runs`` times
    each, so that both see the same load of a shared machine."""
    run_process(ours), run_process(peer)  # warm the file cache and bytecode
    times: tuple[list[float], list[float]] = ([], [])
    for _ in range(runs):
        times[0].append(run_process(ours))
        times[1].append(run_process(peer))
    return statistics.median(times[0]), statistics.median(times[1])


def python(*argv: str) -> list[str]:
    """A command line running this interpreter."""
    return [sys.executable, *argv]


def machine() -> str:
    """CPU model, cores, Python and load, for the top of a benchmark's output."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = ""
    if hasattr(os, "getloadavg"):
        load = ", load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()} ({platform.system()}){load}"
