"""JSON-ready copies of results: numpy to Python, non-finite floats to None."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def jsonable(value: object) -> Any:
    """numpy scalars and arrays → Python; NaN and infinities → None (JSON has neither)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return value
