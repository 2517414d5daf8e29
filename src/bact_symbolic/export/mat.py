"""The state space at given conditions as a MATLAB ``.mat`` file.

``write_mat(model, q_psf, velocity_fps, path)`` evaluates the model at the
dynamic pressures ``q_psf`` (psf) and one speed ``velocity_fps`` (fps) and
writes, with ``scipy.io.savemat``:

- ``A``, ``B``, ``C``, ``D``: n × n × k, n × m × k, p × n × k, p × m × k arrays,
  the layout of MATLAB's ``ss`` arrays (``sys = ss(A, B, C, D)``);
- ``q_psf`` (k × 1) and ``velocity_fps``;
- ``state_names``, ``input_names``, ``output_names``: cell arrays of strings
  (columns); ``output_units`` the unit of each output, in the same order;
- ``parameters``: a struct of the parameter values used (the Table 4 entries
  those of the column chosen for the speed), ``parameter_units`` their units.

numpy and scipy only: no SymPy at run time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import scipy.io

from bact_symbolic.errors import InputError, ModelAnswerError
from bact_symbolic.finite import require_finite
from bact_symbolic.model import Model, check_condition, check_scalar
from bact_symbolic.output import check_output_file, write_file

if TYPE_CHECKING:
    from numpy.typing import ArrayLike


@dataclass(frozen=True)
class MatExport:
    """What ``write_mat`` wrote: the file and the array sizes."""

    path: Path
    conditions: int
    states: int
    inputs: int
    outputs: int


#: The variable that marks a file as this command's output, and its value.
GENERATOR_VARIABLE, GENERATOR = "generator", "bact export mat"
#: MATLAB's namelengthmax: the longest variable or field name.
MATLAB_NAME_LENGTH = 63


def text_cell(names: Sequence[str]) -> np.ndarray:
    """A column cell array of strings for savemat (the controller's MAT-file takes it too)."""
    cell = np.empty((len(names), 1), dtype=object)
    for index, name in enumerate(names):
        cell[index, 0] = str(name)
    return cell


class MatlabNameError(InputError):
    """A name of the model that MATLAB cannot take (the command line adds which model)."""


def check_field_names(model: Model) -> None:
    """Every parameter name fits a MATLAB field name (the ``parameters`` struct's; savemat
    would fail on a longer one mid-write): MatlabNameError naming the first that does not."""
    long = next((name for name in model.parameter_names if len(name) > MATLAB_NAME_LENGTH), None)
    if long is not None:
        raise MatlabNameError(
            f"parameter {long!r} has {len(long)} characters: a MATLAB field name holds at most "
            f"{MATLAB_NAME_LENGTH} (shorten the name in the model's system file)"
        )


def check_mass(model: Model, q: np.ndarray, velocity: float) -> None:
    """The mass block M₀ + q̄M₁ of the descriptor form well conditioned at each q̄ (psf), as the
    exported MATLAB functions require (reciprocal condition ≥ eps): else ModelAnswerError naming
    the first q̄ (found by review: the .mat held |A| = 1e20 where bact_state_space.m refused)."""
    mass0, mass1 = model.coefficients(velocity)[:2]
    with np.errstate(all="ignore"):
        reciprocal = 1.0 / np.linalg.cond(mass0 + q[:, None, None] * mass1, 1)
    bad = np.nonzero(~(reciprocal >= np.finfo(float).eps))[0]
    if bad.size:
        k = int(bad[0])
        raise ModelAnswerError(
            f"the mass matrix is singular at q_psf = {q[k]:g}, {velocity:g} fps (reciprocal condition "
            f"{reciprocal[k]:.2g}): the model has no solution there; leave that q̄ out"
        )


def mat_contents(model: Model, q_psf: ArrayLike, velocity_fps: float) -> dict[str, object]:
    """The variables of the ``.mat`` file (name → value for ``savemat``)."""
    q = np.atleast_1d(check_condition("q_psf", q_psf, allow_zero=True)).astype(float)
    if q.ndim != 1:
        raise InputError(f"q_psf must be a list of dynamic pressures, got shape {q.shape}")
    velocity = check_scalar("velocity_fps", velocity_fps)
    check_field_names(model)
    check_mass(model, q, velocity)
    m = model.matrices(q, velocity)
    vector = model.parameter_vector(velocity)
    units = getattr(model.module, "PARAMETER_UNITS", {})
    return {
        GENERATOR_VARIABLE: GENERATOR,
        "A": np.moveaxis(m.A, 0, -1),
        "B": np.moveaxis(m.B, 0, -1),
        "C": np.moveaxis(m.C, 0, -1),
        "D": np.moveaxis(m.D, 0, -1),
        "q_psf": q.reshape(-1, 1),
        "velocity_fps": velocity,
        "state_names": text_cell(m.states),
        "input_names": text_cell(m.inputs),
        "output_names": text_cell(m.outputs),
        "output_units": text_cell([m.output_units[name] for name in m.outputs]),
        "parameters": {name: float(value) for name, value in zip(model.parameter_names, vector, strict=True)},
        "parameter_units": {name: units.get(name, "") for name in model.parameter_names},
    }


def is_export(path: Path) -> bool:
    """Whether the file is an earlier ``bact export mat``: its ``generator`` variable says so
    (a user's file that merely holds an ``A`` and ``parameters`` is not one)."""
    if GENERATOR_VARIABLE not in {name for name, *_ in scipy.io.whosmat(path)}:
        return False
    value = scipy.io.loadmat(path, variable_names=[GENERATOR_VARIABLE])[GENERATOR_VARIABLE]
    return value.dtype.kind == "U" and value.size == 1 and str(value.reshape(-1)[0]) == GENERATOR


def write_mat(model: Model, q_psf: ArrayLike, velocity_fps: float, path: str | Path, option: str = "path") -> MatExport:
    """Write the ``.mat`` file (all or nothing: a temporary file, then renamed),
    replacing one that is there; errors name ``option`` (the CLI's ``--out``)."""
    path = check_output_file(path, ".mat", option=option)
    contents = mat_contents(model, q_psf, velocity_fps)
    # a NaN or infinite matrix is an error, never written (as every command's result)
    require_finite({name: contents[name] for name in ("A", "B", "C", "D", "parameters")})

    def save(temporary: Path) -> None:
        options = {"appendmat": False, "oned_as": "column", "do_compression": True, "long_field_names": True}
        scipy.io.savemat(temporary, contents, **options)

    write_file(path, save, option=option)
    A = contents["A"]
    return MatExport(path, A.shape[2], A.shape[0], contents["B"].shape[1], contents["C"].shape[0])
