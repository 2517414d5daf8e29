"""bact-symbolic: the BACT aeroelastic model derived with SymPy, and the
numeric model generated from it.

    >>> import bact_symbolic
    >>> model = bact_symbolic.load_model()
    >>> sys = model.state_space(q_psf=125.0, velocity_fps=400.0)

Importing the package loads nothing heavy: the names below load their
modules (and numpy) when first used; SymPy loads when deriving and
python-control when a ``StateSpace`` is asked for.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from bact_symbolic.model import Model, StateSpaceMatrices, load_model
    from bact_symbolic.parameters import Parameters, load_parameters

#: Public name → the module that defines it (imported on first access).
_LAZY = {
    "Model": "bact_symbolic.model",
    "StateSpaceMatrices": "bact_symbolic.model",
    "load_model": "bact_symbolic.model",
    "Parameters": "bact_symbolic.parameters",
    "load_parameters": "bact_symbolic.parameters",
}

__all__ = ["Model", "Parameters", "StateSpaceMatrices", "load_model", "load_parameters"]
__version__ = "0.1.0"


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'bact_symbolic' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])
