"""Errors for bad input: one line that names the argument, file, line or column."""


class InputError(ValueError):
    """Bad input from a user: the command line reports it in one line, exit 2."""


class ModelAnswerError(InputError):
    """The model, with the values it has, has no answer at the condition asked
    (unstable from q̄ = 0, not below flutter there, no flutter point to scale by):
    where ``--set`` values are in play the command line says so."""


class Terminated(BaseException):
    """SIGTERM (``kill``, a job scheduler's stop) while the ``bact`` program
    runs: raised like a Ctrl-C, so that temporary output and worker processes
    are removed on the way out (exit 143). Its argument, if any, is an
    output that was put in place whole before it was raised."""


def raise_terminated(signum: int, frame: object) -> None:
    """The SIGTERM handler of the ``bact`` program: raise ``Terminated``."""
    raise Terminated()
