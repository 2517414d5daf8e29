"""Quiet runs: a normal run says nothing on stderr, even with every Python
warning made an error; on a terminal, progress shows the total and an ETA."""

import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import bact_symbolic
from bact_symbolic import cli

PAPER_TABLE6 = Path(bact_symbolic.__file__).parent / "data" / "examples" / "paper-table6"
NORMAL_RUNS = [
    ["flutter", "--velocity-range-fps", "100", "500", "5"],
    ["equilibrium", "--q-psf", "120", "--theta-t-deg", "4.5", "--delta-te-deg", "10"],
    ["frf", "--q-psf", "125", "--f-max-hz", "1000", "--points", "2000"],
    ["rms", "--q-over-qf", "0.9", "--bandwidth-hz", "1000"],
    ["eig", "--q-psf", "160", "--states", "wing"],
    ["validate"],
    ["plot", "all", "--out", "figures"],
    ["discrepancy", str(PAPER_TABLE6), "--out", "discrepancy"],
]


@pytest.mark.slow
def test_normal_runs_print_no_warning(tmp_path):
    env = os.environ | {"PYTHONWARNINGS": "error"}
    for argv in NORMAL_RUNS:
        result = subprocess.run(
            [sys.executable, "-m", "bact_symbolic", *argv], capture_output=True, text=True, env=env, cwd=tmp_path,
            timeout=300,
        )  # fmt: skip
        assert result.returncode == 0, (argv, result.stderr)
        assert result.stderr == "", (argv, result.stderr)


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_discrepancy_progress_shows_total_and_eta(monkeypatch, capsys):
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert cli.main(["discrepancy", str(PAPER_TABLE6)]) == 0
    shown = terminal.getvalue()
    counts = re.findall(r"(\d+)/(\d+) \[\d\d:\d\d<\d\d:\d\d", shown)
    assert counts, shown
    done, total = map(int, counts[-1])
    assert total >= 2 and 1 <= done <= total
    assert re.search(r"\*\*Effects?:\*\*", capsys.readouterr().out)
