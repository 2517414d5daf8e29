"""Real signals to a `bact` process in the tests: started as from a terminal,
interrupted as by a Ctrl-C (SIGINT to its process group), killed if a test
fails on the way."""

import os
import signal
import subprocess
import sys


def as_from_a_terminal() -> None:
    """``preexec_fn``: SIGINT at its default. A shell's background job
    (`make test &`) starts with SIGINT ignored, and a process that starts so
    keeps ignoring it, as it should (nohup)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(args: list[str], cwd) -> subprocess.Popen:
    """``python -m bact_symbolic *args`` in ``cwd``, in a session of its own, as from a terminal."""
    return subprocess.Popen(
        [sys.executable, "-m", "bact_symbolic", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        cwd=cwd,
        preexec_fn=as_from_a_terminal,
    )


def interrupt(process: subprocess.Popen, timeout: float) -> tuple[str, str]:
    """SIGINT to the process group of ``process`` (started with
    ``start_new_session``) while it still runs; its stdout and stderr."""
    assert process.poll() is None, "finished before the interrupt"
    os.killpg(process.pid, signal.SIGINT)
    return process.communicate(timeout=timeout)


def kill_if_running(process: subprocess.Popen) -> None:
    """SIGKILL to the process group if the test left it running."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
