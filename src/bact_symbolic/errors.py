"""Errors for bad input: one line that names the argument, file, line or column."""


class InputError(ValueError):
    """Bad input from a user: the command line reports it in one line, exit 2."""


class Terminated(BaseException):
    """SIGTERM (``kill``, a job scheduler's stop) while ``bact`` runs: raised
    like a Ctrl-C, so that temporary output and worker processes are removed
    on the way out (exit 143)."""
