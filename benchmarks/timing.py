"""Timing helper shared by the benchmark scripts."""

from __future__ import annotations

import statistics
import time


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
