"""Map a function over chunks of work, in order: in this process, on a
local Dask cluster, or on an existing Dask cluster.

    with executor(scheduler="tcp://10.0.0.5:8786") as run:   # or workers=4, or neither
        results = run.map(function, chunks)                   # results[i] = function(chunks[i])

A command takes the options with ``add_arguments(parser)`` and passes
``args.scheduler, args.workers`` to ``executor``.

``function`` must be picklable (a module-level function) and ``chunks``
picklable values; the results come back in the order of ``chunks``
whichever way they ran, so that a computation split into the same chunks
gives the same result in-process and on a cluster. The workers import
their code from their own environment: a cluster runs this package's
version (a shared virtual environment, or the same version installed).

Dask (``dask[distributed]``) is imported only when a cluster is asked for.
"""

from __future__ import annotations

import logging
import re
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, nullcontext
from typing import TYPE_CHECKING, Any

from bact_symbolic import ranges
from bact_symbolic.errors import InputError, WorkerLost
from bact_symbolic.workers import interrupts_ignored

if TYPE_CHECKING:
    import argparse

#: Seconds to wait for an existing scheduler before giving up (as long again for its answer).
CONNECT_TIMEOUT_S = 15
#: Seconds to wait for a worker to join a scheduler that has none.
WORKERS_TIMEOUT_S = 60


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command-line options of ``executor``: ``--scheduler ADDRESS`` or ``--workers N``."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on this Dask scheduler (tcp://...)")
    where.add_argument(
        "--workers",
        type=ranges.WORKER_COUNT.argument(),
        default=None,
        metavar="N",
        help="run on a local Dask cluster of N worker processes (1 to 256)",
    )


class InProcess:
    """Runs every chunk here, one after the other."""

    description = "in-process"

    def map(self, function: Callable[[Any], Any], chunks: Sequence[Any]) -> list:
        return [function(chunk) for chunk in chunks]


class DaskCluster:
    """Runs the chunks as Dask tasks through a ``distributed.Client``."""

    def __init__(self, client, description: str, remedy: str) -> None:
        self.client = client
        self.description = description
        #: What to try when a worker dies (``WorkerLost``).
        self.remedy = remedy

    def map(self, function: Callable[[Any], Any], chunks: Sequence[Any]) -> list:
        # pure=False: equal chunks are still separate tasks (no result sharing by hash).
        # The chunks are the data: their size is the point, not a sign of misuse (Dask
        # warns above 10 MiB that data could be loaded by the workers instead).
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Sending large graph", category=UserWarning)
            futures = self.client.map(function, list(chunks), pure=False)
        from distributed import KilledWorker

        try:
            return self.client.gather(futures)
        except KilledWorker:  # (its text points to worker logs that a local cluster never shows)
            raise WorkerLost(
                f"a worker of the {self.description} died running a chunk, as often as the scheduler retries "
                f"one (killed by the system, e.g. out of memory?): {self.remedy}"
            ) from None

    @property
    def workers(self) -> int:
        return len(self.client.scheduler_info().get("workers", {}))


@contextmanager
def _quiet() -> Iterator[None]:
    """Dask's loggers silent for a while, their levels put back after."""
    loggers = [logging.getLogger(name) for name in ("asyncio", "distributed")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels, strict=True):
            logger.setLevel(level)


@contextmanager
def _closed_after(*closing) -> Iterator[None]:
    """Close each of ``closing`` (client, cluster) after the block. Left by
    an interrupt or an error, quietly: the client's cancelled tasks are not
    reported (asyncio logs "Task exception was never retrieved" for each)."""
    stopped = True
    try:
        yield
        stopped = False
    finally:
        with _quiet() if stopped else nullcontext():
            for thing in closing:
                thing.close()


def _connected(Client, scheduler: str):
    """A Dask ``Client`` of the scheduler at ``scheduler``, within ``CONNECT_TIMEOUT_S``
    and as long again for the handshake: the Client's own timeout bounds the TCP
    connection, not the wait for an answer from whatever accepted it (a web server, a
    port forward), where it waits forever. The attempt runs in a daemon thread that
    is left behind when it does not return in time."""
    import threading

    outcome: dict[str, Any] = {}

    def connect() -> None:
        try:
            outcome["client"] = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
        except BaseException as error:  # (raised again in the caller's thread)
            outcome["error"] = error

    attempt = threading.Thread(target=connect, name="bact-dask-connect", daemon=True)
    attempt.start()
    attempt.join(2 * CONNECT_TIMEOUT_S)
    if attempt.is_alive():
        raise InputError(
            f"--scheduler: nothing at {scheduler} answered as a Dask scheduler in {2 * CONNECT_TIMEOUT_S} s "
            "(the port accepts connections: is it another service?)"
        )
    if "error" in outcome:
        raise outcome["error"]
    return outcome["client"]


@contextmanager
def executor(scheduler: str | None = None, workers: int | None = None) -> Iterator[InProcess | DaskCluster]:
    """An executor for ``map``: the Dask scheduler at ``scheduler`` (an
    address such as ``tcp://host:8786``), else a local cluster of
    ``workers`` processes (one thread each) started and stopped here, else
    in-process."""
    if scheduler is not None and workers is not None:
        raise InputError("give --scheduler or --workers, not both")
    if workers is not None and (int(workers) != workers or workers < 1):
        raise InputError(f"--workers must be a positive integer, got {workers!r}")
    if scheduler is None and workers is None:
        yield InProcess()
        return
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as error:  # pragma: no cover - a dependency of the package
        raise InputError(f"a Dask cluster needs dask[distributed]: {error}") from None
    if scheduler is not None:
        port = re.fullmatch(r".*[^:/]:([^:/\]]*)/?", scheduler.strip())  # (the text after the host's colon)
        if port is not None and not port[1].isdigit():  # (Dask's own message is int()'s)
            raise InputError(f"--scheduler: {scheduler!r}: port {port[1]!r} is not a number (tcp://HOST:PORT)")
        if port is not None and not 1 <= int(port[1]) <= 65535:  # (Dask would try it for the whole timeout)
            raise InputError(f"--scheduler: {scheduler!r}: port {int(port[1])} is outside 1 to 65535")
        try:
            client = _connected(Client, scheduler)
        except (OSError, TimeoutError) as error:
            raise InputError(f"--scheduler: cannot reach the Dask scheduler at {scheduler}: {error}") from None
        except (ValueError, TypeError) as error:  # not an address: no scheme, no port, an unknown scheme
            raise InputError(
                f"--scheduler: {scheduler!r} is not a Dask scheduler address (tcp://HOST:PORT): {error}"
            ) from None
        with _closed_after(client):
            try:  # (a scheduler without workers would hold the tasks, silently, for ever)
                client.wait_for_workers(1, timeout=WORKERS_TIMEOUT_S)
            except TimeoutError:
                raise InputError(
                    f"--scheduler: the Dask scheduler at {scheduler} has no workers (none joined in "
                    f"{WORKERS_TIMEOUT_S} s): start some with `dask worker {scheduler}`"
                ) from None
            yield DaskCluster(client, f"Dask scheduler {scheduler}", "see the workers' logs")
        return
    with interrupts_ignored():  # the worker processes inherit it: a Ctrl-C is this process's alone
        cluster = LocalCluster(
            n_workers=int(workers),
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # the HTTP server on a free port: 8787 may be taken by another cluster
            # the distributed logs of this process (its scheduler and nannies) and of the workers: a
            # failed task is raised here, and a worker that died is ``WorkerLost``, each in one line;
            # what they say at ERROR is the cluster's housekeeping (found by CI: on a Ctrl-C under
            # load a worker's heartbeat met the closed scheduler and printed its traceback)
            silence_logs=logging.CRITICAL,
        )
    client = Client(cluster)
    with _closed_after(client, cluster):
        yield DaskCluster(client, f"local Dask cluster of {int(workers)} worker(s)", "try fewer --workers, or none")
