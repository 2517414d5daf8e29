"""The side-by-side benchmark of issue 14: each operation timed for us and
for a peer in the same run, as ours/peer against the goal.

    .venv/bin/python benchmarks/ratios.py [--runs N] [--discrepancy] [--out DIR]

Prints the machine and the table, and writes it to ``DIR/ratios.md`` and
``DIR/ratios.csv`` (default ``build/bench``). Rows come from the per-topic
modules ``rows_*.py``: to add one, write a function ``(runs) -> list[Row]``
there and list it in ``ROWS``. ``--discrepancy`` adds the discrepancy
workflow on each benchmark dataset (minutes).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import rows_control
import rows_discrepancy
import rows_model
import rows_process
from table import markdown_table, text_table, write_csv
from timing import ROOT, machine

#: The rows of the table, in the order of the issue.
ROWS = (
    rows_process.derive_generate,
    rows_model.state_space_evaluation,
    rows_model.flutter_solve,
    rows_control.frequency_response_row,
    rows_control.turbulence_rms,
    rows_process.flutter_process,
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--runs",
        type=int,
        default=7,
        help=(
            "timed repetitions per measurement (processes: the median of runs; kernels: "
            "2 runs + 1 rounds alternating ours and the peer, each side's fastest)"
        ),
    )
    parser.add_argument("--discrepancy", action="store_true", help="add the discrepancy workflow rows (slow)")
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "bench", help="folder for ratios.md/.csv")
    args = parser.parse_args(argv)
    where = machine()
    print(f"machine: {where}", flush=True)
    functions = [*ROWS, *((rows_discrepancy.discrepancy_rows,) if args.discrepancy else ())]
    rows = []
    for function in functions:
        rows += function(args.runs)
        print(f"  measured: {rows[-1].operation}", file=sys.stderr, flush=True)
    print(text_table(rows))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "ratios.md").write_text(markdown_table(rows, where), encoding="utf-8")
    write_csv(rows, args.out / "ratios.csv")
    print(f"wrote {args.out / 'ratios.md'} and {args.out / 'ratios.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
