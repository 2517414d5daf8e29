"""Worker processes that stop with their parent.

``worker_pool(n)`` is a ``ProcessPoolExecutor`` whose workers ignore
SIGINT: a Ctrl-C at a terminal reaches the whole process group, and the
workers would each print a traceback. The parent gets the
``KeyboardInterrupt`` instead; leaving the ``with`` by any exception
terminates the workers at once (a normal exit waits for them).
``interrupts_ignored()`` does the same for processes started without an
initializer (a Dask local cluster's).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager

#: Seconds to wait for a terminated worker before killing it.
STOP_TIMEOUT_S = 5.0


def _ignore_interrupts() -> None:
    """In a new worker: ignore SIGINT, and let SIGTERM (``stop_workers``) end it
    quietly (a forked worker inherits the program's handler, which raises)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def stop_workers(executor: ProcessPoolExecutor) -> None:
    """Cancel what is queued and end the worker processes now (terminate, then kill).

    Python 3.14 has ``terminate_workers``; before it the processes are only
    reachable through the executor's ``_processes`` (pid → process)."""
    if hasattr(executor, "terminate_workers"):
        executor.terminate_workers()
        return
    processes = list((getattr(executor, "_processes", None) or {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(STOP_TIMEOUT_S)
        if process.is_alive():
            process.kill()
            process.join()


@contextmanager
def worker_pool(workers: int) -> Iterator[ProcessPoolExecutor | None]:
    """``workers`` processes (None for 0: work in this process); see the module docstring."""
    if workers <= 0:
        yield None
        return
    executor = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_interrupts)
    try:
        yield executor
    except BaseException:
        stop_workers(executor)
        raise
    executor.shutdown(wait=True, cancel_futures=True)


@contextmanager
def interrupts_ignored() -> Iterator[None]:
    """SIGINT ignored in this process while it starts processes that are to
    ignore it too (main thread only; a Dask local cluster's, which offers no
    initializer). A process started while SIGINT is ignored keeps it ignored
    (Python and asyncio install no handler then). A Ctrl-C in this short
    window is lost."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
