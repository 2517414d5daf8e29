"""The numeric model: a generated module plus its parameter values.

``load_model()`` pairs the shipped generated model with Tables 1–5;
``load_model(model_dir=DIR)`` loads any model folder (``bact derive --out``,
``bact discrepancy --out``). Every name — coordinates, surfaces, sensors,
states, inputs, outputs, parameters and their units — comes from the
generated module. ``Model.state_space(q_psf=…, velocity_fps=…)`` returns a
python-control system with named signals, ``Model.matrices(...)`` the same
matrices for one condition or a whole batch in one call.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from bact_symbolic.errors import InputError
from bact_symbolic.parameters import (
    REFERENCE_SPEED,
    REFERENCE_SPEED_FIXED,
    TURBULENCE_COLUMNS,
    TURBULENCE_NAMES,
    Parameters,
    default_parameter_file,
    load_parameters,
)

if TYPE_CHECKING:
    import control
    from numpy.typing import ArrayLike

#: Cached coefficient sets per model (distinct speeds); a cache this size holds a whole flutter boundary.
_COEFFICIENT_CACHE = 256


def check_condition(name: str, value: ArrayLike, *, allow_zero: bool = False, any_sign: bool = False) -> np.ndarray:
    """``value`` as a float array, finite and positive (or ≥ 0, or of any sign);
    else InputError naming it."""
    try:
        array = np.asarray(value)
        if array.dtype.kind not in "iuf":  # (numpy would read "400" as a number, and None as NaN)
            raise TypeError
        array = array.astype(float, copy=False)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name} must be finite, got {value!r}")
    if any_sign:
        return array
    if allow_zero and np.any(array < 0):
        raise InputError(f"{name} must be zero or positive, got {value!r}")
    if not allow_zero and np.any(array <= 0):
        raise InputError(f"{name} must be positive, got {value!r}")
    return array


def check_scalar(name: str, value: ArrayLike, *, allow_zero: bool = False, any_sign: bool = False) -> float:
    """``check_condition`` for one number (a Python or numpy number, or a 0-d
    array): a float; InputError naming it for an array of several."""
    array = check_condition(name, value, allow_zero=allow_zero, any_sign=any_sign)
    if array.ndim:
        raise InputError(f"{name} must be a single number, got an array of shape {array.shape}")
    return float(array)


def _check_broadcast(**arrays) -> None:
    """InputError naming the arguments whose shapes do not broadcast together (None: not given)."""
    shapes = {name: np.shape(value) for name, value in arrays.items() if value is not None}
    try:
        np.broadcast_shapes(*shapes.values())
    except ValueError:
        given = ", ".join(f"{name} {shape}" for name, shape in shapes.items())
        raise InputError(f"the shapes of {given} do not broadcast together") from None


def _scalar(value) -> bool:
    return type(value) is float or type(value) is int


def unknown_name_error(name: str, known: Collection[str], what: str = "parameter") -> InputError:
    """InputError for an unknown name, with the closest known names."""
    close = difflib.get_close_matches(name, list(known), n=3) if isinstance(name, str) else []
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    if not close and isinstance(name, str) and known:  # (none alike: what there is, as the README promises)
        hint = f" (the model's are {', '.join(list(known)[:6])}{', ...' if len(known) > 6 else ''})"
    return InputError(f"unknown {what} {name!r}{hint}")


def check_override_names(overrides: Iterable[str], known: Collection[str]) -> None:
    """Every name of ``overrides`` a parameter of the model, and none the reference
    speed, which is the chosen Table 4 column's (InputError otherwise)."""
    for name in overrides:
        if name not in known:
            raise unknown_name_error(name, known)
        if name == REFERENCE_SPEED:  # (set alone it would mix one column's filter with another speed)
            raise InputError(REFERENCE_SPEED_FIXED)


def positive_parameters(module: ModuleType) -> tuple[str, ...]:
    """The parameters of a generated module whose values must be > 0 (none in a
    module generated before they were declared)."""
    return tuple(getattr(module, "POSITIVE_PARAMETERS", ()))


def not_positive(name: str, value: float) -> str:
    """What is wrong with a value of a parameter that must be > 0."""
    return f"{name} must be positive, got {value:.6g}"


def first_not_positive(values: np.ndarray) -> int | None:
    """The index of the first of ``values`` (1-D) that is not > 0 (NaN included), or None."""
    bad = ~(np.asarray(values) > 0)
    return int(np.argmax(bad)) if bad.any() else None


def check_positive_values(values: Mapping[str, float], positive: Iterable[str], where: str = "") -> None:
    """InputError (prefixed with ``where``) for the first value in ``values`` of a
    parameter of ``positive`` that is not > 0."""
    for name in positive:
        if name in values and not values[name] > 0:
            raise InputError(f"{where + ': ' if where else ''}parameter {not_positive(name, values[name])}")


def check_positive_turbulence(parameters: Parameters, positive: Iterable[str], where: str = "") -> None:
    """The same for the Table 4 columns among ``positive``, in every row (a name an
    override gives is not taken from the rows)."""
    for name in (n for n in positive if n in TURBULENCE_COLUMNS and n not in parameters.values):
        for row in parameters.turbulence:
            if not getattr(row, name) > 0:
                column = f"[turbulence] column at {row.reference_speed_fps:g} fps"
                raise InputError(f"{where + ': ' if where else ''}{column}: {not_positive(name, getattr(row, name))}")


@dataclass(frozen=True)
class StateSpaceMatrices:
    """x' = A x + B u, y = C x + D u, with batch axes leading."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    output_units: Mapping[str, str]


class Model:
    """A generated model evaluated with one parameter set."""

    def __init__(self, parameters: Parameters, module: ModuleType | None = None, folder: Path | None = None) -> None:
        if module is None:
            from bact_symbolic.generated import bact_linear as module
        self.parameters = parameters
        self.module = module
        self.folder = folder
        names = tuple(module.PARAMETER_NAMES)
        missing = [n for n in names if n not in parameters and n not in TURBULENCE_NAMES]
        if missing:
            raise InputError(
                f"model parameter(s) without a value: {', '.join(missing)} "
                "(give them with --set NAME=VALUE, or overrides= in Python)"
            )
        positive = positive_parameters(module)
        check_positive_values(parameters.values, positive)
        check_positive_turbulence(parameters, positive)
        self._base = np.array([parameters.values.get(n, math.nan) for n in names])
        self._row_columns = tuple((names.index(n), n) for n in TURBULENCE_NAMES if n in names and n not in parameters)
        self._vectors: dict[float, np.ndarray] = {}
        self._coefficients: dict[tuple[float, float], tuple] = {}
        self._aeroelastic: dict[tuple[float, float], tuple] = {}
        self._caches: dict[str, dict] = {}

    # ---------------------------------------------------------------- names (all from the generated module)

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(self.module.STATE_NAMES)

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(self.module.INPUT_NAMES)

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(self.module.OUTPUT_NAMES)

    @property
    def output_units(self) -> dict[str, str]:
        """Output name → unit (g for accelerometers, rad, ft)."""
        return dict(self.module.OUTPUT_UNITS)

    @property
    def surface_names(self) -> tuple[str, ...]:
        """Short surface names (``te``, ...); surface ``j`` is driven by ``command_input(j)``."""
        return tuple(self.module.SURFACE_NAMES)

    @property
    def surface_labels(self) -> dict[str, str]:
        return dict(self.module.SURFACE_LABELS)

    @property
    def surface_abbreviations(self) -> dict[str, str]:
        return dict(self.module.SURFACE_ABBREVIATIONS)

    def command_input(self, surface: str) -> str:
        """The input name of a surface's command (rad)."""
        return self.module.COMMAND_INPUTS[surface]

    @property
    def noise_input(self) -> str:
        """The turbulence input: unit-intensity white noise."""
        return self.module.NOISE_INPUT

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """The accelerometer outputs (unit g)."""
        return tuple(self.module.SENSOR_NAMES)

    @property
    def sensor_labels(self) -> dict[str, str]:
        return dict(self.module.SENSOR_LABELS)

    @property
    def sensor_abbreviations(self) -> dict[str, str]:
        return dict(self.module.SENSOR_ABBREVIATIONS)

    def short_name(self, name: str) -> str:
        """A surface's or accelerometer's abbreviation as the system file gives it ("TE", "TEI"),
        the upper-case name of another output ("PITCH"): for tables, legends and headers."""
        return self.surface_abbreviations.get(name) or self.sensor_abbreviations.get(name) or name.upper()

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(self.module.COORDINATE_NAMES)

    @property
    def coordinate_labels(self) -> dict[str, str]:
        """Coordinate → what it is in words (``h`` → plunge)."""
        return dict(self.module.COORDINATE_LABELS)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(self.module.PARAMETER_NAMES)

    @property
    def parameter_units(self) -> dict[str, str]:
        return dict(self.module.PARAMETER_UNITS)

    @property
    def parameter_descriptions(self) -> dict[str, str]:
        return dict(self.module.PARAMETER_DESCRIPTIONS)

    @property
    def positive_parameters(self) -> tuple[str, ...]:
        """The parameters whose values must be > 0 (the turbulence's L_t and gamma_p; an augmentation's
        delay, mode frequency and mass, lag poles)."""
        return positive_parameters(self.module)

    @property
    def aeroelastic_states(self) -> tuple[str, ...]:
        """The states whose dynamics change with q̄: the wing's and any coupled
        to it (the others drive them but are not driven by them)."""
        return tuple(self.module.AEROELASTIC_STATES)

    @property
    def system_file(self) -> Path:
        """The system file this model was derived from (in its model folder),
        refused if it changed since its modules were derived from it."""
        from bact_symbolic import model_folder

        return model_folder.system_file(self.folder or model_folder.default_model_dir())

    @property
    def title(self) -> str:
        return (self.module.__doc__ or "").strip().splitlines()[0] if self.module.__doc__ else "generated model"

    # ---------------------------------------------------------------- parameters

    def cache(self, analysis: str) -> dict:
        """The dict in which ``analysis`` (a name) keeps what it computes for this model: it
        dies with the model, also where what it holds refers back to the model (a weak-keyed
        cache whose values hold their model frees none)."""
        return self._caches.setdefault(analysis, {})

    def with_parameters(self, **overrides: float) -> Model:
        """The same model with some parameters replaced (names checked against the model's)."""
        check_override_names(overrides, self.parameter_names)
        return Model(self.parameters.replace(**overrides), self.module, self.folder)

    def value(self, name: str, velocity_fps: float = 400.0) -> float:
        """A parameter's value (turbulence ones from the Table 4 row nearest the speed)."""
        if name not in self.parameter_names:
            raise unknown_name_error(name, self.parameter_names)
        vector = self.parameter_vector(velocity_fps)
        return float(vector[self.parameter_names.index(name)])

    def _vector(self, reference_fps: float) -> np.ndarray:
        vector = self._vectors.get(reference_fps)
        if vector is None:
            vector = self._base.copy()
            if self._row_columns:
                row = self.parameters.turbulence_row(reference_fps)
                for index, name in self._row_columns:
                    vector[index] = row.reference_speed_fps if name == REFERENCE_SPEED else getattr(row, name)
            vector.setflags(write=False)
            self._vectors[reference_fps] = vector
        return vector

    def parameter_vector(
        self, velocity_fps: ArrayLike = 400.0, reference_speed_fps: ArrayLike | None = None
    ) -> np.ndarray:
        """Values in ``module.PARAMETER_NAMES`` order. The turbulence entries
        come from the Table 4 column nearest ``reference_speed_fps`` (default:
        the speed itself); an array of speeds gives one row per speed. A speed
        that is not a positive finite number is refused (InputError naming it)."""
        check_condition("velocity_fps", velocity_fps)
        if reference_speed_fps is not None:
            check_condition("reference_speed_fps", reference_speed_fps)
        vector = self._parameters_for(velocity_fps, reference_speed_fps)
        shape = np.shape(velocity_fps if reference_speed_fps is None else reference_speed_fps)
        return np.broadcast_to(vector, (*shape, self._base.size)).copy() if shape else vector

    def _parameters_for(self, velocity_fps, reference_speed_fps=None) -> np.ndarray:
        """``parameter_vector``, but one vector where every speed has the same
        (it broadcasts against any shape of conditions, and is not copied)."""
        reference = np.asarray(velocity_fps if reference_speed_fps is None else reference_speed_fps, dtype=float)
        if reference.ndim == 0:
            return self._vector(float(reference))
        rows = [self._vector(float(v)) for v in reference.reshape(-1)]
        if all(row is rows[0] or np.array_equal(row, rows[0]) for row in rows):
            return rows[0]
        return np.stack(rows).reshape((*reference.shape, self._base.size))

    # ---------------------------------------------------------------- evaluation

    def _scalar_coefficients(self, velocity: float, reference: float) -> tuple:
        key = (velocity, reference)
        coefficients = self._coefficients.get(key)
        if coefficients is None:
            if len(self._coefficients) >= _COEFFICIENT_CACHE:
                self._coefficients.clear()
            coefficients = self.module.state_space_coefficients(self._vector(reference), velocity)
            self._coefficients[key] = coefficients
        return coefficients

    def coefficients(
        self,
        velocity_fps: ArrayLike,
        reference_speed_fps: ArrayLike | None = None,
        parameter_vector: ArrayLike | None = None,
    ) -> tuple:
        """``state_space_coefficients`` at speed(s) U (fps): the complete model
        affine in q̄ (cached per speed for this model's own parameters)."""
        if (
            parameter_vector is None
            and _scalar(velocity_fps)
            and (reference_speed_fps is None or _scalar(reference_speed_fps))
        ):
            velocity = float(velocity_fps)
            reference = velocity if reference_speed_fps is None else float(reference_speed_fps)
            if not (math.isfinite(velocity) and velocity > 0 and math.isfinite(reference) and reference > 0):
                bad = not (math.isfinite(velocity) and velocity > 0)
                name, value = ("velocity_fps", velocity_fps) if bad else ("reference_speed_fps", reference_speed_fps)
                raise InputError(f"{name} must be positive and finite, got {value!r}")
            return self._scalar_coefficients(velocity, reference)
        velocity = check_condition("velocity_fps", velocity_fps)
        if velocity.size == 0:
            raise InputError("velocity_fps must hold at least one speed, got an empty array")
        if reference_speed_fps is not None:
            check_condition("reference_speed_fps", reference_speed_fps)
            _check_broadcast(velocity_fps=velocity, reference_speed_fps=reference_speed_fps)
        params = self._parameters_for(velocity, reference_speed_fps) if parameter_vector is None else parameter_vector
        return self.module.state_space_coefficients(params, velocity)

    def matrices(
        self, q_psf: ArrayLike, velocity_fps: ArrayLike, reference_speed_fps: ArrayLike | None = None
    ) -> StateSpaceMatrices:
        """State-space matrices at one condition or a batch (arrays broadcast)."""
        if _scalar(q_psf):
            if not (math.isfinite(q_psf) and q_psf >= 0):
                raise InputError(f"q_psf must be zero or positive and finite, got {q_psf!r}")
            q = float(q_psf)
        else:
            q = check_condition("q_psf", q_psf, allow_zero=True)
            _check_broadcast(q_psf=q, velocity_fps=velocity_fps, reference_speed_fps=reference_speed_fps)
        coefficients = self.coefficients(velocity_fps, reference_speed_fps)
        A, B, C, D = self.module.state_space_from_coefficients(coefficients, q)
        return StateSpaceMatrices(A, B, C, D, self.state_names, self.input_names, self.output_names, self.output_units)

    def aeroelastic_matrix(
        self, q_psf: ArrayLike, velocity_fps: ArrayLike, parameter_vector: ArrayLike | None = None
    ) -> np.ndarray:
        """The state matrix of the aeroelastic block (``aeroelastic_states``),
        batched over q̄ (psf), U (fps) and the leading axes of
        ``parameter_vector`` (default: this model's values at U)."""
        if _scalar(q_psf) and math.isfinite(q_psf) and q_psf >= 0:
            q = float(q_psf)
        else:
            q = check_condition("q_psf", q_psf, allow_zero=True)
            _check_broadcast(q_psf=q, velocity_fps=velocity_fps)
        return self.module.aeroelastic_from_coefficients(self.aeroelastic_block(velocity_fps, parameter_vector), q)

    def aeroelastic_block(self, velocity_fps: ArrayLike, parameter_vector: ArrayLike | None = None) -> tuple:
        """The generated ``aeroelastic_coefficients`` at U (fps): what the
        aeroelastic block needs, affine in q̄ (``module.aeroelastic_from_coefficients``
        combines them at any q̄); for a given ``parameter_vector``, from the
        generated ``aeroelastic_block_coefficients`` (the same entries, to
        rounding, without the rest of the model) where the module has it.
        Cached per speed for this model's own parameter vector, also when it
        is passed explicitly (as the flutter kernels do)."""
        if parameter_vector is not None:
            speeds, vector = np.asarray(velocity_fps, dtype=float), np.asarray(parameter_vector, dtype=float)
            if speeds.size == 1 and vector.size == self._base.size:
                speed = float(speeds.reshape(-1)[0])
                if speed > 0 and math.isfinite(speed):
                    own = self._vector(speed)  # read-only: a view of it holds its values
                    if vector.base is own or vector is own or np.array_equal(vector.reshape(-1), own):
                        parameter_vector, velocity_fps = None, speed
        if parameter_vector is None and _scalar(velocity_fps):
            key = (float(velocity_fps), float(velocity_fps))
            block = self._aeroelastic.get(key)
            if block is None:
                if len(self._aeroelastic) >= _COEFFICIENT_CACHE:
                    self._aeroelastic.clear()
                block = self.module.aeroelastic_coefficients(self.coefficients(velocity_fps))
                self._aeroelastic[key] = block
            return block
        if parameter_vector is None or not hasattr(self.module, "aeroelastic_block_coefficients"):
            return self.module.aeroelastic_coefficients(self.coefficients(velocity_fps, None, parameter_vector))
        # the block's entries alone (modules generated before it have only the complete model's)
        velocity = check_condition("velocity_fps", velocity_fps)
        return self.module.aeroelastic_block_coefficients(parameter_vector, velocity)

    def state_space(
        self, q_psf: float, velocity_fps: float, reference_speed_fps: float | None = None
    ) -> control.StateSpace:
        """The complete linear model at one condition as ``control.StateSpace``,
        with the model's state, input and output names."""
        import control

        m = self.matrices(q_psf, velocity_fps, reference_speed_fps)
        if m.A.ndim != 2:
            raise InputError("state_space takes one condition; use matrices() for a batch")
        return control.ss(
            m.A, m.B, m.C, m.D, states=list(m.states), inputs=list(m.inputs), outputs=list(m.outputs),
            name=f"bact_q{float(q_psf):g}_U{float(velocity_fps):g}".replace(".", "p"),
        )  # fmt: skip

    def second_order(self, q_psf: ArrayLike, velocity_fps: ArrayLike) -> dict[str, np.ndarray]:
        """The Eq 18 matrices (``EQ18_NAMES``)."""
        q = check_condition("q_psf", q_psf, allow_zero=True)
        velocity = check_condition("velocity_fps", velocity_fps)
        _check_broadcast(q_psf=q, velocity_fps=velocity)
        return self.module.second_order_matrices(self._parameters_for(velocity), q, velocity)

    def first_order(self, q_psf: ArrayLike, velocity_fps: ArrayLike) -> dict[str, np.ndarray]:
        """The Eq 22 matrices: A and the inputs' B_ddot, B_dot, B_0, B_w."""
        q = check_condition("q_psf", q_psf, allow_zero=True)
        velocity = check_condition("velocity_fps", velocity_fps)
        _check_broadcast(q_psf=q, velocity_fps=velocity)
        return self.module.first_order_matrices(self._parameters_for(velocity), q, velocity)

    def equilibrium(self, q_psf: ArrayLike, theta_t_rad: ArrayLike, delta_rad: ArrayLike | None = None) -> np.ndarray:
        """Eq 19: q_0 (``coordinate_names``, ft and rad) for turntable angle and
        surface angles in rad (last axis in ``surface_names`` order; default all zero)."""
        q = check_condition("q_psf", q_psf, allow_zero=True)
        theta_t = check_condition("theta_t_rad", theta_t_rad, any_sign=True)
        surfaces = len(self.surface_names)
        delta = np.zeros(surfaces) if delta_rad is None else check_condition("delta_rad", delta_rad, any_sign=True)
        if delta.ndim == 0 or delta.shape[-1] != surfaces:
            raise InputError(
                f"delta_rad must end in an axis of {surfaces} surface angles ({', '.join(self.surface_names)}), "
                f"got shape {delta.shape}"
            )
        _check_broadcast(q_psf=q, theta_t_rad=theta_t, delta_rad=np.empty(delta.shape[:-1]))  # (its batch axes)
        return self.module.equilibrium(self.parameter_vector(), q, theta_t, delta)


def _check_folder_parameters(path: Path, parameters: Parameters, names) -> None:
    """A model folder's parameter file holds that model's parameters only: a
    name the model does not have (a typo beside the right name, an effect the
    model was not derived with) would be ignored, so it is refused, by line."""
    for name in parameters.values:
        if name in names:
            continue
        message = str(unknown_name_error(name, names)).replace("unknown parameter", "not a parameter of this model:")
        raise InputError(f"{_entry_place(path, name)}: {message}")


#: Spellings of one unit (lower case): each word on the left is read as the right.
_UNIT_WORDS = {"fps": "ft/s", "lbf": "lb", "sec": "s", "feet": "ft", "foot": "ft", "radian": "rad", "radians": "rad"}


def canonical_unit(unit: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """A unit as (numerator words, denominator words), sorted, what cancels removed:
    "ft lb/rad", "lb*ft / rad", "ft-lb/rad" and "FT·LB/RAD" are one unit; "-", "" and
    "deg/deg" are dimensionless. Only spelling is read: "1/s" and "rad/s" differ."""
    text = unit.strip().lower()
    if text in ("", "-"):
        return ((), ())
    for mark in ("·", "*", "^1"):
        text = text.replace(mark, " ")
    text = re.sub(r"(?<=[a-z])-(?=[a-z])", " ", text)  # (ft-lb; not s^-1)
    text = " ".join(_UNIT_WORDS.get(word, word) for word in text.replace("/", " / ").split())
    top, *bottoms = text.split("/")
    numerator = [w for w in top.split() if w != "1"]
    denominator = [w for part in bottoms for w in part.split()]
    for word in list(numerator):
        if word in denominator:
            numerator.remove(word)
            denominator.remove(word)
    return tuple(sorted(numerator)), tuple(sorted(denominator))


def _check_file_units(path: Path, parameters: Parameters, module: ModuleType) -> None:
    """Each unit the parameter file gives is the model's unit of that parameter, as
    ``canonical_unit`` reads them (a value is read as a number in the model's unit; found
    by review: 3000 in "ft lb/deg" was taken as ft lb/rad), refused by line; an entry
    without a unit is in the model's."""
    model_units = getattr(module, "PARAMETER_UNITS", {})
    given = [(name, unit, name) for name, unit in parameters.units.items()]
    given += [(name, unit, f"[turbulence] units.{name}") for name, unit in parameters.turbulence_units.items()]
    for name, unit, where in given:
        expected = model_units.get(name)
        if expected is not None and unit.strip() and canonical_unit(unit) != canonical_unit(expected):
            place = _entry_place(path, name) if where == name else f"{path} {where}"
            raise InputError(
                f"{place}: unit {unit!r}, but the model takes {name} in {expected!r}; give it in {expected}"
            )


def _check_file_values(path: Path, parameters: Parameters, positive) -> None:
    """Every value of the parameter file a positive parameter must have is > 0 (refused by line)."""
    for name in positive:
        if name in parameters.values and not parameters[name] > 0:
            raise InputError(f"{_entry_place(path, name)}: parameter {not_positive(name, parameters[name])}")
    check_positive_turbulence(parameters, positive, str(path))


def _entry_place(path: Path, name: str) -> str:
    """``path line N`` of the line that gives the parameter ``name`` (``path`` if none does)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    starts = (f"{name} ", f"{name}=")
    line = next((i for i, text in enumerate(lines, 1) if text.lstrip().startswith(starts)), None)
    return f"{path} line {line}" if line is not None else str(path)


def load_model(
    overrides: Mapping[str, float] | None = None,
    parameter_file: str | Path | None = None,
    module: ModuleType | None = None,
    model_dir: str | Path | None = None,
) -> Model:
    """A model with its parameter values, some replaced by ``overrides`` (name → value, checked).

    Default: the shipped model (generated/) with Tables 1–5. ``model_dir``: a
    model folder (``bact derive --out``, or ``bact discrepancy --out``'s
    ``model/``) with its own parameter values; ``parameter_file`` replaces the
    values, ``module`` the generated module."""
    from bact_symbolic import model_folder

    folder = None
    if model_dir is not None:
        folder = Path(model_dir)
        manifest = model_folder.read_manifest(folder)
        module = module or model_folder.load_module(folder, manifest)
        own_file = folder / manifest["parameter_file"]
        parameter_file = parameter_file or own_file
    if module is None:
        from bact_symbolic.generated import bact_linear as module
    parameters = load_parameters(parameter_file)
    if folder is not None and Path(parameter_file) == own_file:
        _check_folder_parameters(own_file, parameters, module.PARAMETER_NAMES)
    _check_file_units(Path(parameter_file or default_parameter_file()), parameters, module)
    if overrides is not None and not isinstance(overrides, Mapping):
        raise InputError(f"overrides must be a mapping of parameter names to values, got {type(overrides).__name__}")
    # a file's value an override replaces is not used; the model checks the values it takes
    positive = [name for name in positive_parameters(module) if name not in (overrides or {})]
    _check_file_values(Path(parameter_file or default_parameter_file()), parameters, positive)
    if overrides:
        check_override_names(overrides, module.PARAMETER_NAMES)
        parameters = parameters.replace(**overrides)
    return Model(parameters, module, folder)


__all__ = ["TURBULENCE_COLUMNS", "Model", "StateSpaceMatrices", "check_condition", "load_model"]
