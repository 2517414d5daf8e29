"""How cost grows (issue 14): batched evaluation time against batch size,
derive time against the number of surfaces and accelerometers, discrepancy
time against dataset size.

    .venv/bin/python benchmarks/growth.py [--discrepancy | --only-discrepancy] [--out DIR]

Writes ``DIR/growth.csv``, ``DIR/growth.md`` and ``DIR/growth.png`` (default
``build/bench``) and prints the growth order found (the log-log slope over
the largest sizes). The derive series derives variant system files with 1
to 6 surfaces and 1 to 8 accelerometers (``variant_text``) and generates
their model folders. ``--discrepancy`` adds the (slow) discrepancy series.
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import bact_symbolic
from timing import ROOT, machine, per_call

BATCH_SIZES = (1, 10, 100, 1_000, 10_000, 100_000, 1_000_000)
SURFACE_COUNTS = (1, 2, 3, 4, 5, 6)
SENSOR_COUNTS = (1, 2, 4, 8)


@dataclass(frozen=True)
class Series:
    """Seconds against a size, with what the size counts."""

    name: str
    size: str
    points: tuple[tuple[int, float], ...]
    note: str = ""

    def order(self) -> float | None:
        """The log-log slope between the two largest sizes (the growth order)."""
        if len(self.points) < 2:
            return None
        (n1, t1), (n2, t2) = self.points[-2:]
        return math.log(t2 / t1) / math.log(n2 / n1)

    def line(self) -> tuple[float, float] | None:
        """(a, b) of the least-squares line t = a + b n, s and s per unit (the cost of one more)."""
        if len(self.points) < 2:
            return None
        n, t = np.array(self.points, dtype=float).T
        b, a = np.polyfit(n, t, 1)
        return float(a), float(b)


# ----------------------------------------------------------------- batched evaluation


def _available_bytes() -> float:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024
    except OSError:
        pass
    return math.inf


def batched_evaluation() -> Series:
    """``model.matrices`` over a q̄ array of each batch size (one call)."""
    model = bact_symbolic.load_model()
    one = model.matrices(125.0, 400.0)
    # output bytes per condition, times a margin for the kernel's temporaries
    per_condition = 8 * sum(x.size for x in (one.A, one.B, one.C, one.D)) * 3  # peak ≈ 2.2 × output measured
    points, skipped = [], []
    for n in BATCH_SIZES:
        if n * per_condition > 0.5 * _available_bytes():
            skipped.append(n)
            continue
        q = np.linspace(1.0, 200.0, n)
        if n >= 100_000:  # seconds per call: one timed call (the smaller batches warmed the kernel)
            start = time.perf_counter()
            model.matrices(q, 400.0)
            points.append((n, time.perf_counter() - start))
        else:
            points.append((n, per_call(lambda q=q: model.matrices(q, 400.0))))
    note = f"skipped {skipped} (memory)" if skipped else ""
    return Series("model.matrices over a q̄ batch", "batch size", tuple(points), note)


# ----------------------------------------------------------------- derivation variants


def variant_text(n_surfaces: int, n_sensors: int) -> str:
    """A system file of the BACT family with ``n_surfaces`` surfaces (f1, f2, ...)
    and ``n_sensors`` accelerometers (a1, a2, ..., inboard and outboard in turn)."""
    lines = ["[system]", 'name = "variant"', 'title = "growth benchmark variant"']
    for k in range(1, n_surfaces + 1):
        lines += [
            "",
            f"[surfaces.f{k}]",
            f'label = "flap {k}"',
            f'abbreviation = "F{k}"',
            f"latex = '\\mathrm{{F{k}}}'",
        ]
    for k in range(1, n_sensors + 1):
        side = "inboard" if k % 2 else "outboard"
        lines += ["", f"[sensors.a{k}]", f'label = "accelerometer {k}"', f'abbreviation = "A{k}"']
        lines += [f"latex = '\\mathrm{{A{k}}}'", f'side = "{side}"']
    return "\n".join(lines) + "\n"


def variant_system(n_surfaces: int, n_sensors: int):
    """The derivation of a BACT-like system with ``n_surfaces`` control surfaces
    and ``n_sensors`` accelerometers, and its generated model folder."""
    from bact_symbolic.derivation import bact, generate
    from bact_symbolic.derivation.system import parse_system

    bact._structure_cached.cache_clear()  # each variant derived from the bodies up
    d = bact.derive(parse_system(variant_text(n_surfaces, n_sensors), "variant"))
    return d, generate.render_model_folder(d)


def derive_time(n_surfaces: int, n_sensors: int, repeat: int = 3) -> float:
    """Seconds to derive and generate one variant (SymPy loaded already), the median of ``repeat`` runs."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        variant_system(n_surfaces, n_sensors)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def derivation_growth() -> list[Series]:
    series = []
    variant_system(3, 4)  # warm-up: SymPy's own caches and lazy imports, not the derivation
    for name, size, cases in (
        ("derive against surfaces (4 sensors)", "surfaces", [(n, (n, 4)) for n in SURFACE_COUNTS]),
        ("derive against accelerometers (3 surfaces)", "accelerometers", [(n, (3, n)) for n in SENSOR_COUNTS]),
    ):
        try:
            points = tuple((n, derive_time(*arguments)) for n, arguments in cases)
            series.append(Series(name, size, points))
        except NotImplementedError as error:
            series.append(Series(name, size, (), f"skipped: {error}"))
    return series


# ----------------------------------------------------------------- output


def write(series: list[Series], out: Path, where: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with (out / "growth.csv").open("w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(["series", "size", "n", "seconds"])
        for s in series:
            writer.writerows([s.name, s.size, n, f"{t:.6g}"] for n, t in s.points)
    lines = [f"Machine: {where}", "", "| series | n | time | growth order |", "|---|---|---|---|"]
    for s in series:
        order = s.order()
        line = s.line() if s.size != "batch size" else None
        for k, (n, t) in enumerate(s.points):
            last = k == len(s.points) - 1
            growth = f"n^{order:.2f}" if last and order else ""
            if last and line:
                growth += f"; line {line[0]:.3g} s + {line[1]:.3g} s per {s.size.rstrip('s')}"
            lines.append(f"| {s.name} | {n:,} | {t:.3g} s | {growth} |")
        if not s.points:
            lines.append(f"| {s.name} | – | – | {s.note} |")
    (out / "growth.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    plot(series, out / "growth.png")


def plot(series: list[Series], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    drawn = [s for s in series if s.points]
    fig, axes = plt.subplots(1, len(drawn), figsize=(4.5 * len(drawn), 3.6), squeeze=False)
    for ax, s in zip(axes[0], drawn, strict=True):
        n, t = np.array(s.points, dtype=float).T
        ax.loglog(n, t, "o-")
        order = s.order()
        ax.set_title(s.name + (f"\n(growth ~ n^{order:.2f})" if order is not None else ""), fontsize=9)
        ax.set_xlabel(s.size)
        ax.set_ylabel("time (s)")
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120, metadata={"Software": None})
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--discrepancy", action="store_true", help="add the discrepancy series (slow: minutes)")
    parser.add_argument("--only-discrepancy", action="store_true", help="the discrepancy series alone")
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "bench")
    args = parser.parse_args(argv)
    where = machine()
    print(f"machine: {where}")
    series = [] if args.only_discrepancy else [batched_evaluation(), *derivation_growth()]
    if args.discrepancy or args.only_discrepancy:
        from rows_discrepancy import discrepancy_growth

        series.append(Series("bact discrepancy against conditions", "conditions", tuple(discrepancy_growth())))
    for s in series:
        order = s.order()
        print(f"{s.name}:" + (f" growth order n^{order:.2f} (largest sizes)" if order is not None else ""))
        if s.line() is not None and s.size != "batch size":
            a, b = s.line()
            print(f"  least-squares line: {a:.3g} s + {b:.3g} s per {s.size.rstrip('s')}")
        for n, t in s.points:
            print(f"  {n:>9,}  {t:.3g} s  ({t / n * 1e6:.3g} µs each)")
        if s.note:
            print(f"  note: {s.note}")
    write(series, args.out, where)
    print(f"wrote {args.out / 'growth.csv'}, growth.md and growth.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
