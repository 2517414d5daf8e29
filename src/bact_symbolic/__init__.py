"""bact-symbolic: the BACT aeroelastic model derived with SymPy, and the
numeric model generated from it.

    >>> import bact_symbolic
    >>> model = bact_symbolic.load_model()
    >>> sys = model.state_space(q_psf=125.0, velocity_fps=400.0)

Importing the package loads numpy only; SymPy loads when deriving.
"""

from bact_symbolic.model import Model, StateSpaceMatrices, load_model
from bact_symbolic.parameters import Parameters, load_parameters

__all__ = ["Model", "Parameters", "StateSpaceMatrices", "load_model", "load_parameters"]
__version__ = "0.1.0"
