"""The executors: results in order, and a Monte Carlo run identical
in-process, on a LocalCluster, and on a scheduler with two workers started
here as processes on 127.0.0.1 (the `dask` command of this environment)."""

import contextlib
import logging
import operator
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import interrupts
import numpy as np
import pytest

from bact_symbolic.controller.file import make_controller
from bact_symbolic.distributed import executor
from bact_symbolic.errors import InputError
from bact_symbolic.uncertainty.distributions import Samples
from bact_symbolic.uncertainty.montecarlo import run_montecarlo

DASK = Path(sys.executable).with_name("dask")


def samples(model, count=2300, seed=3):
    """More rows than one chunk (1000), varied enough to give several outcomes."""
    rng = np.random.default_rng(seed)
    names = ("K_theta", "C_Malpha", "zeta_theta")
    nominal = np.array([model.parameters["K_theta"], model.parameters["C_Malpha"], model.parameters["zeta_theta"]])
    values = nominal * (1 + np.array([0.1, 0.1, 1.0]) * rng.standard_normal((count, 3)))
    return Samples(names, values, "test")


def run(model, data, where):
    return run_montecarlo(model, data, 400.0, q_max_psf=170.0, executor=where)


def assert_identical(a, b):
    assert a.rows.kind == b.rows.kind and a.rows.mode == b.rows.mode
    np.testing.assert_array_equal(a.rows.q_psf, b.rows.q_psf)
    np.testing.assert_array_equal(a.rows.frequency_hz, b.rows.frequency_hz)
    assert a.summary == b.summary


@pytest.fixture(scope="module")
def in_process(model):
    with executor() as where:
        result = run(model, samples(model), where)
    assert {"flutter", "none", "unstable"} <= set(result.rows.kind)
    return result


def test_in_process_map_keeps_order():
    with executor() as where:
        assert where.map(operator.neg, [3, 1, 2]) == [-3, -1, -2]


def test_bad_options():
    with pytest.raises(InputError, match="not both"), executor("tcp://127.0.0.1:1", 2):
        pass
    with pytest.raises(InputError, match="positive integer"), executor(workers=0):
        pass


@pytest.mark.slow
def test_local_cluster_gives_the_in_process_result(model, in_process):
    with executor(workers=2) as where:
        assert where.workers == 2
        assert where.map(operator.neg, list(range(7))) == [-i for i in range(7)]
        assert_identical(run(model, samples(model), where), in_process)
        # a closed-loop run (the controller travels with each chunk)
        K = make_controller(["tei", "teo"], ["te_cmd"], [[-20.0]], [[1.0, -1.0]], [[-0.2]], [[0.0, 0.01]])
        few = samples(model, count=9)
        closed = run_montecarlo(model, few, 400.0, q_max_psf=300.0, executor=where, chunk_rows=4, controller=K)
    assert_identical(closed, run_montecarlo(model, few, 400.0, q_max_psf=300.0, chunk_rows=4, controller=K))
    assert closed.controller == K.source and "flutter" in closed.rows.kind


@pytest.mark.slow
def test_scheduler_and_two_workers_give_the_in_process_result(model, in_process, tmp_path):
    scheduler_file = tmp_path / "scheduler.json"
    log = (tmp_path / "dask.log").open("w")
    common = {"cwd": tmp_path, "stdout": log, "stderr": subprocess.STDOUT}
    started = [
        subprocess.Popen(
            [
                *(str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0"),
                *("--no-dashboard", "--scheduler-file", str(scheduler_file)),
            ],
            **common,
        )
    ]
    try:
        deadline = time.monotonic() + 120
        while not scheduler_file.exists():
            assert time.monotonic() < deadline and started[0].poll() is None, "the scheduler did not start"
            time.sleep(0.2)
        for _ in range(2):
            started.append(
                subprocess.Popen(
                    [
                        *(str(DASK), "worker", "--scheduler-file", str(scheduler_file), "--nworkers", "1"),
                        *("--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"),
                    ],
                    **common,
                )
            )
        import json

        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        with executor(scheduler=address) as where:
            where.client.wait_for_workers(2, timeout=120)
            assert where.workers == 2
            assert_identical(run(model, samples(model), where), in_process)
    finally:
        for process in reversed(started):
            process.terminate()
        for process in reversed(started):
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        log.close()


def test_unreachable_scheduler_is_one_line(monkeypatch):
    monkeypatch.setattr("bact_symbolic.distributed.CONNECT_TIMEOUT_S", 2)
    with pytest.raises(InputError, match="cannot reach the Dask scheduler"), executor("tcp://127.0.0.1:9"):
        pass


@pytest.mark.parametrize(
    ("port", "message"),
    [("0", "port 0 is outside 1 to 65535"), ("70000", "port 70000 is outside"), ("8786x", "port '8786x' is not a num")],
)
def test_a_port_outside_the_range_is_refused_at_once(port, message):
    """Not tried for the whole connection timeout (16 s before), nor named by int()'s message
    (found by review)."""
    with pytest.raises(InputError, match=message), executor(f"tcp://127.0.0.1:{port}"):
        pass


def test_a_listener_that_is_no_scheduler_is_one_line(monkeypatch):
    """A port that accepts connections and never answers (a web server, a forward):
    Dask's own timeout bounds the connection, not the wait for the handshake."""
    import socket
    import threading

    monkeypatch.setattr("bact_symbolic.distributed.CONNECT_TIMEOUT_S", 2)
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    held = []
    threading.Thread(target=lambda: held.append(listener.accept()), daemon=True).start()
    start = time.monotonic()
    address = f"tcp://127.0.0.1:{listener.getsockname()[1]}"
    try:
        with pytest.raises(InputError, match="answered as a Dask scheduler in 4 s"), executor(address):
            pass
    finally:
        for connection, _ in held:
            connection.close()
        listener.close()
    assert time.monotonic() - start < 20


def test_a_scheduler_without_workers_is_one_line(monkeypatch, tmp_path):
    monkeypatch.setattr("bact_symbolic.distributed.WORKERS_TIMEOUT_S", 2)
    scheduler_file = tmp_path / "scheduler.json"
    command = [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"]
    process = subprocess.Popen(
        [*command, "--scheduler-file", str(scheduler_file)], cwd=tmp_path, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while not scheduler_file.exists():
            assert time.monotonic() < deadline and process.poll() is None, "the scheduler did not start"
            time.sleep(0.2)
        import json

        address = json.loads(scheduler_file.read_text())["address"]
        refused = r"has no workers \(none joined in 2 s\): start some with `dask worker"
        with pytest.raises(InputError, match=refused), executor(scheduler=address):
            pass
    finally:
        process.terminate()
        process.wait(timeout=30)


@pytest.mark.slow
def test_discrepancy_fits_on_a_local_cluster_give_the_in_process_result():
    """`bact discrepancy --workers 2`: each round's fits as Dask tasks, the same effects and values."""
    import json

    from bact_symbolic.discrepancy.report_section import PAPER_DATASET

    results = []
    for extra in ([], ["--workers", "2"]):
        out = subprocess.run(
            [sys.executable, "-m", "bact_symbolic", "discrepancy", str(PAPER_DATASET), "--json", *extra],
            capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert out.returncode == 0, out.stderr
        results.append(json.loads(out.stdout))
    here, there = results
    assert [e["effect"] for e in there["effects"]] == [e["effect"] for e in here["effects"]]
    for a, b in zip(here["effects"], there["effects"], strict=True):
        for name, value in a["parameters"].items():
            assert b["parameters"][name] == (value if isinstance(value, str) else pytest.approx(value, rel=1e-9))


@pytest.mark.slow
def test_local_cluster_starts_when_the_dashboard_port_is_taken():
    """Another Dask cluster on this machine holds 8787: no warning (the suite runs with warnings as errors)."""
    import socket

    holder = socket.socket()
    try:
        holder.bind(("0.0.0.0", 8787))
        holder.listen()
    except OSError:
        pass  # taken already: what the test needs
    try:
        with executor(workers=1) as where:
            assert where.map(operator.neg, [1, 2]) == [-1, -2]
    finally:
        holder.close()


@pytest.mark.slow
def test_what_a_local_worker_logs_at_error_stays_off_the_terminal(capfd):
    """A worker's ERROR log (its heartbeat meeting a scheduler that has closed, on a Ctrl-C under
    load: found by CI, a traceback under the one line) does not reach the terminal; the workers
    inherit this process's stderr, which capfd reads."""
    with executor(workers=1) as where:
        where.map(logging.getLogger("distributed.worker").error, ["bact-test: the scheduler went away"])
    assert "bact-test" not in capfd.readouterr().err


@pytest.mark.slow
def test_a_worker_that_dies_is_one_error():
    """A chunk that kills its worker (as the system's out-of-memory killer would), with no retry
    allowed: ``WorkerLost``, which the command line prints in one line, not Dask's KilledWorker,
    whose text sends the user to worker logs a local cluster never shows (found by review)."""
    import dask

    from bact_symbolic.errors import WorkerLost

    no_retry = dask.config.set({"distributed.scheduler.allowed-failures": 0})
    with no_retry, pytest.raises(WorkerLost, match="died running a chunk"), executor(workers=1) as where:
        where.map(os._exit, [3])


def _descendants(pid: int) -> list[int]:
    found, todo = [], [pid]
    while todo:
        parent = todo.pop()
        children = []  # of every thread: the cluster starts its processes from its own thread
        for task in Path(f"/proc/{parent}/task").glob("*"):
            with contextlib.suppress(OSError):
                children += [int(c) for c in (task / "children").read_text().split()]
        found += children
        todo += children
    return found


def _ignores_sigint(pid: int) -> bool:
    """Whether the process ignores SIGINT now (/proc's SigIgn mask, bit SIGINT - 1)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigIgn:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGINT - 1) & 1)
    return False


def _workers(pid: int) -> list[int]:
    """The descendants that are multiprocessing workers (a local cluster's)."""
    found = []
    for child in _descendants(pid):
        with contextlib.suppress(OSError):
            if b"spawn_main" in Path(f"/proc/{child}/cmdline").read_bytes():
                found.append(child)
    return found


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc to find the worker processes")
def test_ctrl_c_on_a_local_cluster_is_one_line_and_stops_the_workers(tmp_path):
    """A real SIGINT to the process group (a Ctrl-C at a terminal) while the
    workers compute: one line, exit 130, no traceback from any worker or from
    the client, and no worker left."""
    uncertainty = tmp_path / "u.toml"
    uncertainty.write_text('[parameters.K_theta]\ndistribution = "normal"\nstd = 150.0\n')
    command = ["montecarlo", "--uncertainty", str(uncertainty), "--samples", "2000000", "--seed", "1"]
    process = interrupts.start([*command, "--workers", "2", "--json"], cwd=tmp_path)
    try:
        deadline = time.monotonic() + 90
        while len(_workers(process.pid)) < 2 and time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.2)
        started = _descendants(process.pid)  # the workers, and multiprocessing's resource tracker
        assert len(_workers(process.pid)) >= 2, "the local cluster did not start"
        while _ignores_sigint(process.pid) and time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.2)  # the cluster is still starting (SIGINT ignored meanwhile)
        time.sleep(1.0)  # the chunks are being solved
        stdout, stderr = interrupts.interrupt(process, timeout=60)
    finally:
        interrupts.kill_if_running(process)
    assert (process.returncode, stderr, stdout) == (130, "bact: interrupted; nothing written\n", "")
    deadline = time.monotonic() + 10  # the resource tracker exits once its pipe closes
    while any(Path(f"/proc/{pid}").exists() for pid in started) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert [pid for pid in started if Path(f"/proc/{pid}").exists()] == []


def test_a_bad_dataset_is_refused_before_a_scheduler_is_tried(tmp_path, capsys, monkeypatch):
    """The discrepancy tried an unreachable scheduler for its whole timeout before it read
    the dataset (found by review); montecarlo already checked its samples first."""
    from bact_symbolic.cli import main

    def never(*args, **kwargs):
        raise AssertionError("the scheduler was tried before the dataset was checked")

    monkeypatch.setattr("bact_symbolic.distributed.executor", never)
    (tmp_path / "static.csv").write_text(
        "mach,q_psf,theta_t_deg,delta_te_deg,delta_us_deg,pitch_deg\n0.77,120,1.4,0,0,nan\n"
    )
    assert main(["discrepancy", str(tmp_path), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert capsys.readouterr().err.startswith("bact: error: static.csv, line 2, column pitch_deg: 'nan' is not")
