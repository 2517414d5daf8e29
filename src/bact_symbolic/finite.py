"""Results are finite or they are an error, never a printed NaN.

``require_finite(payload)`` walks a result (dicts, lists, tuples, numpy
arrays and scalars) before it is printed. A NaN or infinity raises
``ResultError`` naming the first such field: with every input inside its
stated range (``ranges``) a non-finite result is a fault of the model or of
the code, and the command line exits 1. Where a valid input can make a
result non-finite (a condition at which the model has no answer), the
analysis says so itself with an ``InputError`` (exit 2).

Fields that are deliberately absent are ``None`` (e.g. the flutter q̄ of a
speed that stays stable), not NaN.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar

import numpy as np

_T = TypeVar("_T")


class ResultError(RuntimeError):
    """A result came out NaN or infinite although the input was valid; ``field`` names it."""

    def __init__(self, message: str, field: str = "result"):
        super().__init__(message)
        self.field = field


def first_non_finite(value: object, path: str = "result") -> str | None:
    """The path (``result.points[2].q_psf``) of the first NaN or infinity in ``value``, or None."""
    if isinstance(value, Mapping):
        for key, item in value.items():
            found = first_non_finite(item, f"{path}.{key}")
            if found:
                return found
        return None
    if isinstance(value, list | tuple):
        for index, item in enumerate(value):
            found = first_non_finite(item, f"{path}[{index}]")
            if found:
                return found
        return None
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc" and not np.all(np.isfinite(value)):
            index = np.unravel_index(int(np.argmin(np.isfinite(value))), value.shape)
            return f"{path}[{', '.join(str(int(i)) for i in index)}]"
        return None
    if isinstance(value, float | complex | np.floating | np.complexfloating) and not np.isfinite(value):
        return path
    return None


def require_finite(payload: _T, what: str = "result") -> _T:
    """``payload`` unchanged if every number in it is finite; else ResultError naming the field."""
    found = first_non_finite(payload, what)
    if found is not None:
        raise ResultError(f"{found} came out NaN or infinite for a valid input (a fault, please report it)", found)
    return payload
