"""Rows of the benchmark table for whole processes: derive + generate
against SymPy's own mechanics on the same wing, and ``bact flutter --json``
against importing numpy and scipy.linalg. Each command runs in a fresh
process, alternately with its peer."""

from __future__ import annotations

import sys
from pathlib import Path

from table import Row
from timing import ROOT, paired_processes, python


def derive_generate(runs: int) -> list[Row]:
    ours, peer = paired_processes(
        python("-m", "bact_symbolic.derivation", "--check"), python(str(ROOT / "benchmarks" / "peer_lagranges.py")),
        max(3, runs // 2),
    )  # fmt: skip
    return [
        Row(
            "derive + generate, a fresh process",
            ours,
            peer,
            1.0,
            "benchmarks/peer_lagranges.py (LagrangesMethod + linearize, same 5-DOF wing)",
            "python -m bact_symbolic.derivation --check",
        )
    ]


def flutter_command() -> list[str]:
    script = Path(sys.executable).with_name("bact")
    return [str(script), "flutter", "--json"] if script.exists() else python("-m", "bact_symbolic", "flutter", "--json")


def flutter_process(runs: int) -> list[Row]:
    command = flutter_command()
    ours, peer = paired_processes(command, python("-c", "import numpy, scipy.linalg"), max(7, runs))
    name = " ".join(Path(command[0]).name if i == 0 else a for i, a in enumerate(command))
    peer_name = 'python -c "import numpy, scipy.linalg"'
    return [Row("`bact flutter --json`, whole process", ours, peer, 1.5, peer_name, name)]
