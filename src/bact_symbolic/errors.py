"""Errors for bad input: one line that names the argument, file, line or column."""


class InputError(ValueError):
    """Bad input from a user: the command line reports it in one line, exit 2."""
