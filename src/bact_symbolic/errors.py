"""Errors for bad input: one line that names the argument, file, line or column."""

import signal


class InputError(ValueError):
    """Bad input from a user: the command line reports it in one line, exit 2."""


class WorkerLost(RuntimeError):
    """A worker process of a cluster died running a task (as often as the scheduler allows):
    the command line reports it in one line, exit 1."""


class ModelAnswerError(InputError):
    """The model, with the values it has, has no answer at the condition asked
    (unstable from q̄ = 0, not below flutter there, no flutter point to scale by):
    where ``--set`` values are in play the command line says so."""


class Terminated(BaseException):
    """SIGTERM (``kill``, a job scheduler's stop) while the ``bact`` program
    runs: raised like a Ctrl-C, so that temporary output and worker processes
    are removed on the way out (exit 143). Its argument, if any, is an
    output that was put in place whole before it was raised."""


#: The stops (signal numbers) ``raise_interrupt`` and ``raise_terminated`` raised that no
#: handler has seen yet (``stop_seen``).
_UNSEEN: list[int] = []


def raise_terminated(signum: int, frame: object) -> None:
    """The SIGTERM handler of the ``bact`` program: raise ``Terminated``, remembered as
    ``raise_interrupt`` remembers its stop."""
    _UNSEEN.append(signum)
    raise Terminated()


def raise_interrupt(signum: int, frame: object) -> None:
    """The SIGINT handler of the ``bact`` program: raise ``KeyboardInterrupt``, as
    Python's own does, and remember it until ``stop_seen``. Raised in a weakref
    callback or a ``__del__``, Python drops it (found by review: 3 of 50 Ctrl-C's
    while figures were drawn exited 0, their output written); ``dropped_stop``
    then still tells."""
    _UNSEEN.append(signum)
    raise KeyboardInterrupt()


def stop_seen() -> None:
    """The stop these handlers raised has reached a handler: forget it."""
    _UNSEEN.clear()


def dropped_stop() -> KeyboardInterrupt | Terminated | None:
    """The stop raised that no handler has seen (it was dropped), as a new exception; None if none."""
    if not _UNSEEN:
        return None
    return Terminated() if _UNSEEN[0] == signal.SIGTERM else KeyboardInterrupt()
