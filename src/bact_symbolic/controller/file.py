"""The controller file: a linear controller in state space, read from TOML or
from a MATLAB ``.mat`` file, and written back as TOML.

TOML (``docs/controller-file.md`` documents it)::

    [controller]
    inputs  = ["tei", "teo"]      # plant outputs it reads (the model's output names)
    outputs = ["te_cmd"]          # plant inputs it drives (the model's command inputs)
    A = [[...]]                   # any order; A = [] (with B = [], C = []) is a static gain
    B = [[...]]
    C = [[...]]
    D = [[...]]
    dt = 0.005                    # optional: > 0 is a digital controller with this sample period, s
    delay_samples = 0             # optional: computational delay of a digital controller, samples

The controller is x_c' = A x_c + B y, u = C x_c + D y (x_c[k+1], u[k] for a
digital one), and the loop closes as **u = K y exactly as written**, with no
implied minus sign. Signals are in the model's units (g, rad, ft). A ``.mat``
file holds the same fields as variables, or as the fields of one struct
variable named ``controller``. Every check names the file and the key.
"""

from __future__ import annotations

import math
import tomllib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bact_symbolic import ranges, textfile
from bact_symbolic.errors import InputError

if TYPE_CHECKING:
    from bact_symbolic.model import Model

REQUIRED_KEYS = ("inputs", "outputs", "A", "B", "C", "D")
OPTIONAL_KEYS = ("dt", "delay_samples")
#: Top-level tables a controller file may hold besides [controller] (free-form, not used to close the loop).
INFORMATION_TABLES = ("design",)


@dataclass(frozen=True)
class Controller:
    """A linear controller: x_c' = A x_c + B y, u = C x_c + D y.

    ``inputs`` are the plant outputs it reads (y), ``outputs`` the plant
    inputs it drives (u). ``dt`` > 0 makes it digital (sample period, s;
    0 is continuous), with ``delay_samples`` samples of computational delay.
    ``source`` and ``section`` name the file and the key prefix in messages;
    ``design`` is the file's free-form [design] table."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float = 0.0
    delay_samples: int = 0
    source: str = "controller"
    section: str = "controller."
    design: Mapping[str, object] = field(default_factory=dict)

    @property
    def order(self) -> int:
        """The number of controller states."""
        return self.A.shape[0]

    @property
    def digital(self) -> bool:
        return self.dt > 0

    def key(self, name: str) -> str:
        """``name`` as the file spells the key (``controller.A``)."""
        return f"{self.section}{name}"


def make_controller(
    inputs: Sequence[str] | np.ndarray,
    outputs: Sequence[str] | np.ndarray,
    A: Sequence[Sequence[float]] | np.ndarray,
    B: Sequence[Sequence[float]] | np.ndarray,
    C: Sequence[Sequence[float]] | np.ndarray,
    D: Sequence[Sequence[float]] | np.ndarray,
    dt: float | np.ndarray | None = 0.0,
    delay_samples: int | np.ndarray = 0,
    source: str = "controller",
    section: str = "controller.",
    design: Mapping[str, object] | None = None,
) -> Controller:
    """A validated ``Controller``; InputError naming ``source`` and the key otherwise."""

    def where(key: str) -> str:
        return f"{source}: key {section}{key}"

    inputs = _names(inputs, where("inputs"))
    outputs = _names(outputs, where("outputs"))
    n_in, n_out = len(inputs), len(outputs)
    A = _matrix(A, where("A"), empty_shape=(0, 0))
    if A.shape[0] != A.shape[1]:
        raise InputError(f"{where('A')}: must be square, got {A.shape[0]} x {A.shape[1]}")
    n = ranges.CONTROLLER_ORDER.check(A.shape[0], f"{where('A')}: order")
    B = _matrix(B, where("B"), empty_shape=(0, n_in) if n == 0 else None)
    C = _matrix(C, where("C"), empty_shape=(n_out, 0) if n == 0 else None)
    D = _matrix(D, where("D"))
    expected = {"B": (n, n_in), "C": (n_out, n), "D": (n_out, n_in)}
    meaning = {
        "B": "(order of A) x (number of inputs)",
        "C": "(number of outputs) x (order of A)",
        "D": "(number of outputs) x (number of inputs)",
    }
    for key, matrix in (("B", B), ("C", C), ("D", D)):
        if matrix.shape != expected[key]:
            rows, columns = expected[key]
            raise InputError(
                f"{where(key)}: must be {rows} x {columns}, {meaning[key]}, got {matrix.shape[0]} x {matrix.shape[1]}"
            )
    for key, matrix in (("A", A), ("B", B), ("C", C), ("D", D)):
        if matrix.size and np.abs(matrix).max() > ranges.CONTROLLER_ENTRY.high:
            i, j = np.unravel_index(int(np.argmax(np.abs(matrix))), matrix.shape)
            ranges.CONTROLLER_ENTRY.check(float(matrix[i, j]), f"{where(key)}: entry ({i + 1}, {j + 1})")
    if dt is None:  # (python-control's unspecified timebase, as of a static gain: continuous)
        dt = 0.0
    if dt is True:  # (python-control's discrete system of unspecified sample period)
        raise InputError(f"{where('dt')}: a digital controller needs its sample period in s, got True")
    dt = _number(dt, where("dt"))
    if dt < 0:
        octave = "this controller has states" if n else "give 0 for a continuous gain"  # (.mat: read as 0)
        unspecified = {
            -1.0: " (MATLAB's Ts = -1, a sample period left unspecified: give it)",
            -2.0: f" (GNU Octave's Ts = -2 of a static gain: {octave})",
        }.get(dt, "")
        raise InputError(
            f"{where('dt')}: must be zero (continuous) or a positive sample period in s, got {dt:g}{unspecified}"
        )
    if dt > 0:
        try:
            ranges.SAMPLE_PERIOD_S.verify(dt)
        except ValueError as error:
            raise InputError(f"{where('dt')}: {error} (or 0 for a continuous controller)") from None
    delay = _number(delay_samples, where("delay_samples"))
    if delay != int(delay) or delay < 0:
        raise InputError(f"{where('delay_samples')}: must be a whole number of samples >= 0, got {delay:g}")
    ranges.DELAY_SAMPLES.check(delay, where("delay_samples"))
    if delay > 0 and dt == 0:
        raise InputError(f"{where('delay_samples')}: a delay in samples needs a digital controller (dt > 0)")
    return Controller(inputs, outputs, A, B, C, D, dt, int(delay), source, section, dict(design or {}))


def _show(value, limit: int = 60) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters; a numpy number or
    array (from a .mat file) as the plain value or list it holds (not ``np.float64(inf)``)."""
    if isinstance(value, np.generic | np.ndarray):
        value = value.tolist()
    if isinstance(value, bool):  # as the file spells it (found by review: "got True" for TOML's true)
        return "true (a boolean)" if value else "false (a boolean)"
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _names(value, where: str) -> tuple[str, ...]:
    if isinstance(value, str) or not isinstance(value, Sequence | np.ndarray):
        raise InputError(f"{where}: must be a list of signal names, got {_show(value)}")
    names = tuple(value)
    if not names:
        raise InputError(f"{where}: must name at least one signal")
    for name in names:
        if not isinstance(name, str) or not name:
            raise InputError(f"{where}: signal names must be non-empty strings, got {_show(name)}")
        if "," in name:  # (found by review: a .mat's 'tei,teo' was refused as a wrong size of B)
            raise InputError(
                f"{where}: {name!r} is not one signal name: give each name on its own "
                "(TOML [\"tei\", \"teo\"], MATLAB {'tei', 'teo'})"
            )
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise InputError(f"{where}: {', '.join(repeated)} given more than once")
    return names


def _is_number(x) -> bool:
    return isinstance(x, int | float | np.integer | np.floating) and not isinstance(x, bool | np.bool_)


def _matrix(value, where: str, empty_shape: tuple[int, int] | None = None) -> np.ndarray:
    """A 2-D finite float array from a list of rows (or an array); an empty
    value takes ``empty_shape`` where given (a static gain's B and C)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "c":
            raise InputError(f"{where}: must hold real numbers, got complex ones")
        if value.dtype.kind == "O":
            raise InputError(f"{where}: must be a numeric matrix, got a cell array")
        if value.dtype.kind == "b":
            raise InputError(f"{where}: must hold numbers, got a logical array (save it as double)")
        if value.dtype.kind not in "iuf":
            raise InputError(f"{where}: must hold numbers, got an array of {value.dtype}")
        array = np.array(value, dtype=float)
    else:
        if isinstance(value, str) or not isinstance(value, Sequence):
            raise InputError(f"{where}: must be a matrix (a list of rows), got {_show(value)}")
        rows = list(value)
        if rows and not all(isinstance(row, Sequence) and not isinstance(row, str) for row in rows):
            raise InputError(f"{where}: must be a matrix (a list of rows of numbers), got {_show(value)}")
        widths = {len(row) for row in rows}
        if len(widths) > 1:
            raise InputError(f"{where}: rows of different lengths {sorted(widths)}")
        for i, row in enumerate(rows):
            for j, x in enumerate(row):
                if not _is_number(x):
                    raise InputError(f"{where}: entry ({i + 1}, {j + 1}) is not a number: {_show(x)}")
        array = np.array(rows, dtype=float).reshape(len(rows), widths.pop() if widths else 0)
    if array.size == 0 and empty_shape is not None:
        if array.ndim == 2 and array.shape not in ((0, 0), tuple(empty_shape)):  # (review: A = [[]], 1 x 0)
            rows, columns = empty_shape
            raise InputError(
                f"{where}: an empty {array.shape[0]} x {array.shape[-1]} matrix; a static gain's is "
                f"{rows} x {columns}, or [] in TOML"
            )
        return np.zeros(empty_shape)
    if array.ndim != 2:
        raise InputError(f"{where}: must be a matrix (2-D), got {array.ndim}-D")
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        i, j = bad[0]
        raise InputError(f"{where}: entry ({i + 1}, {j + 1}) is not finite: {float(array[i, j])!r}")
    return array


def _number(value, where: str) -> float:
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "O":
            raise InputError(f"{where}: must be one number, got a cell array")
        if value.dtype.kind == "b":
            shown = str(bool(value.reshape(-1)[0])).lower() if value.size == 1 else _show(value)
            raise InputError(f"{where}: must be a number, got the logical {shown}")
        if value.size != 1 or value.dtype.kind not in "iuf":
            raise InputError(f"{where}: must be one number, got {_show(value)}")
        value = value.reshape(-1)[0]
    if not _is_number(value):
        raise InputError(f"{where}: must be a number, got {_show(value)}")
    if not math.isfinite(float(value)):
        raise InputError(f"{where}: must be finite, got {_show(value)}")
    return float(value)


# ---------------------------------------------------------------- reading


def load_controller(path: str | Path, model: Model | None = None) -> Controller:
    """Read a controller from a ``.toml`` or ``.mat`` file; with ``model``,
    check its signal names against the model's (``check_signals``)."""
    from bact_symbolic.output import path_errors

    path = Path(path)
    with path_errors("controller file", path):  # (a name too long, a loop of links: in one line, found by review)
        return _load_controller(path, model)


def _load_controller(path: Path, model: Model | None) -> Controller:
    if not path.is_file():
        if path.is_dir():
            raise InputError(f"controller file {path}: is a folder, not a file")
        if path.is_symlink() or path.exists():
            raise InputError(f"controller file {path}: not a regular file (a device, a pipe or a symbolic-link loop)")
        raise InputError(f"controller file {path} not found")
    if path.suffix.lower() == ".mat":
        controller = _load_mat(path)
    elif path.suffix.lower() == ".toml":
        controller = _load_toml(path)
    else:
        raise InputError(f"{path}: a controller file must end in .toml or .mat")
    if model is not None:
        check_signals(controller, model)
    return controller


def _load_toml(path: Path) -> Controller:
    text = textfile.read_text(path)  # (a BOM dropped; the file exists: load_controller checked)
    ranges.check_toml_numbers(text, str(path))
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: not valid TOML: {error}") from None
    unknown = [key for key in data if key not in ("controller", *INFORMATION_TABLES)]
    if unknown:
        raise InputError(f"{path}: unknown key {unknown[0]!r} (a controller file holds [controller] and [design])")
    table = data.get("controller")
    if not isinstance(table, dict):
        raise InputError(f"{path}: missing table [controller]")
    design = data.get("design", {})
    if not isinstance(design, dict):
        raise InputError(f"{path}: key design must be a table")
    return _from_fields(table, str(path), "controller.", design)


def _from_fields(fields: Mapping[str, object], source: str, section: str, design=None) -> Controller:
    for key in REQUIRED_KEYS:
        if key not in fields:
            raise InputError(f"{source}: missing key {section}{key}")
    unknown = [key for key in fields if key not in (*REQUIRED_KEYS, *OPTIONAL_KEYS)]
    if unknown:
        known = ", ".join((*REQUIRED_KEYS, *OPTIONAL_KEYS))
        raise InputError(f"{source}: unknown key {section}{unknown[0]} (known: {known})")
    return make_controller(
        fields["inputs"],
        fields["outputs"],
        fields["A"],
        fields["B"],
        fields["C"],
        fields["D"],
        fields.get("dt", 0.0),
        fields.get("delay_samples", 0),
        source=source,
        section=section,
        design=design,
    )


#: HDF5's signature: at the start of a file, or at 512 after a MATLAB v7.3 header.
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _unreadable_kind(path: Path) -> str | None:
    """What a ``.mat`` file is when it is a format bact does not read (MATLAB
    v7.3 / HDF5, Octave's text format), from its first bytes; None otherwise."""
    try:
        with open(path, "rb") as file:
            head = file.read(520)
    except OSError as error:
        raise InputError(f"{path}: cannot be read ({error.strerror or error})") from None
    if head.startswith(_HDF5_SIGNATURE) or head[512:520] == _HDF5_SIGNATURE or head.startswith(b"MATLAB 7.3"):
        return "an HDF5 file (MATLAB v7.3, or Octave's -hdf5)"
    if head.startswith(b"# Created by Octave"):
        return "an Octave text file"
    if head.startswith(b"\x1f\x8b"):
        return "a gzip-compressed file (Octave's -zip)"
    return None


def _read_mat(path: Path) -> dict:
    """The variables of a MAT-file (``scipy.io.loadmat``); a file bact cannot read is refused in one line."""
    from scipy.io import loadmat

    kind = _unreadable_kind(path)
    if kind is not None:
        raise InputError(f"{path}: {kind}, which bact does not read: save it as a v7 MAT-file (save('-v7', ...))")
    try:
        data = loadmat(path, squeeze_me=False, chars_as_strings=True)
    except Exception as error:  # scipy raises several types for a file it cannot read
        reason = " ".join(str(error).split())
        raise InputError(f"{path}: not a readable v4-v7 MAT-file ({reason}); save it with save('-v7', ...)") from None
    return _with_logicals(path, data)


def _with_logicals(path: Path, data: dict) -> dict:
    """The variables with MATLAB's logicals as bool arrays (variables and a
    struct's fields), where scipy reads them as uint8 (found by review: a
    logical dt of true was read as 1 s). They are found by a second read in
    MATLAB's classes (``mat_dtype``), which is not the read itself since it
    drops the imaginary part of complex values."""
    from scipy.io import loadmat

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # (the complex values it drops, warned of)
            classes = loadmat(path, squeeze_me=False, chars_as_strings=True, mat_dtype=True)
    except Exception:  # (what the first read took, this one need not: nothing is changed)
        return data
    for key, value in classes.items():
        if not isinstance(value, np.ndarray) or not isinstance(data.get(key), np.ndarray):
            continue
        if value.dtype.kind == "b":
            data[key] = value
        elif value.dtype.names and value.size == 1 and data[key].dtype.names == value.dtype.names:
            record, read = value.reshape(-1)[0], data[key].reshape(-1)[0]
            for name in value.dtype.names:
                if isinstance(record[name], np.ndarray) and record[name].dtype.kind == "b":
                    read[name] = record[name]
    return data


def _load_mat(path: Path, data: dict | None = None) -> Controller:
    """The controller of a MAT-file (its variables ``data`` where they are read already)."""
    data = _read_mat(path) if data is None else data
    fields = {key: value for key, value in data.items() if not key.startswith("__")}
    if not fields:  # (found by review: a header-only file read as "missing key inputs")
        raise InputError(f"{path}: a MAT-file without variables: save the controller's fields in it")
    section = ""
    struct = fields.get("controller")
    if struct is not None and not (isinstance(struct, np.ndarray) and struct.dtype.names):
        kinds = {"O": "a cell array", "U": "text", "S": "text"}
        kind = kinds.get(struct.dtype.kind, "numbers") if isinstance(struct, np.ndarray) else type(struct).__name__
        raise InputError(f"{path}: variable controller must be one struct of the controller's fields, got {kind}")
    if isinstance(struct, np.ndarray) and struct.dtype.names:
        if struct.size != 1:
            raise InputError(f"{path}: variable controller must be one struct, got {struct.size}")
        beside = [key for key in fields if key in (*REQUIRED_KEYS, *OPTIONAL_KEYS)]
        if beside:  # (found by review: a dt beside the struct was ignored, and the loop read as continuous)
            raise InputError(
                f"{path}: variable {beside[0]} beside the struct controller: give every field in the struct "
                f"(controller.{beside[0]}) or none"
            )
        record = struct.reshape(-1)[0]
        fields = {name: record[name] for name in struct.dtype.names}
        section = "controller."
    for key in ("inputs", "outputs"):
        if key in fields:
            fields[key] = _mat_strings(fields[key], f"{path}: key {section}{key}")
    for key, value in fields.items():
        if hasattr(value, "toarray") and not isinstance(value, np.ndarray):  # (scipy's sparse matrices)
            raise InputError(f"{path}: key {section}{key}: a sparse matrix: save it full (full({key}))")
    if _octave_static_gain(fields):
        fields["dt"] = 0.0
    design = {key: value for key, value in _mat_design(data.get("design")).items() if key != "digest"}
    unknown = [key for key in fields if key not in (*REQUIRED_KEYS, *OPTIONAL_KEYS)]
    if unknown and not section:  # (found by review: a whole workspace's save was refused as an unknown key)
        raise InputError(
            f"{path}: variable {unknown[0]} is not a controller field: save only the controller's variables "
            "(save('-v7', 'k.mat', 'inputs', 'outputs', 'A', 'B', 'C', 'D', 'dt')), or its fields in one "
            "struct named controller (other variables beside it are ignored)"
        )
    return _from_fields(fields, str(path), section, design)


def _mat_design(struct) -> dict:
    """The design record of a MAT-file that ``controller_mat`` wrote, as far as the commands read it
    (its generator, digest and ``made_with``'s model and identity); {} for anything else."""
    if not (isinstance(struct, np.ndarray) and struct.dtype.names and struct.size == 1):
        return {}

    def text(record, name):
        if record is None or name not in (record.dtype.names or ()):
            return None
        value = record.reshape(-1)[0][name]
        return str(value.reshape(-1)[0]) if value.dtype.kind == "U" and value.size == 1 else None

    design = {}
    for key in ("generator", "digest"):
        if text(struct, key):
            design[key] = text(struct, key)
    made = struct.reshape(-1)[0]["made_with"] if "made_with" in struct.dtype.names else None
    if isinstance(made, np.ndarray) and made.dtype.names and made.size == 1:
        design["made_with"] = {key: text(made, key) for key in ("model", "identity") if text(made, key)}
    return design


#: The sample period GNU Octave's control package gives a static gain (``ss(D).Ts``): no time base.
OCTAVE_STATIC_TS = -2.0


def _octave_static_gain(fields: dict) -> bool:
    """Whether the fields are a static gain (A empty) whose dt is Octave's ``ss(D).Ts`` of -2: a gain
    with no time base, taken as continuous (found by review: the documented recipe refused it)."""
    dt, A = fields.get("dt"), fields.get("A")
    if not isinstance(dt, np.ndarray) or dt.size != 1 or dt.dtype.kind not in "fiu":
        return False
    return float(dt.reshape(-1)[0]) == OCTAVE_STATIC_TS and isinstance(A, np.ndarray) and A.size == 0


def _mat_strings(value, where: str) -> list[str]:
    """Names from a MATLAB char matrix, cell array of strings or string."""
    if isinstance(value, str):
        return [value.strip()]
    if isinstance(value, np.ndarray) and value.dtype.kind == "U":
        return [str(s).strip() for s in value.reshape(-1)]
    if isinstance(value, np.ndarray) and value.dtype.kind == "O":
        names = []
        for item in value.reshape(-1):
            inner = _mat_strings(item, where)
            if len(inner) != 1:
                raise InputError(f"{where}: each cell must hold one name, got {_show(inner)}")
            names += inner
        return names
    raise InputError(f"{where}: must be a cell array of names (or a char matrix), got {_show(value)}")


# ---------------------------------------------------------------- checks against a model


def command_inputs(model: Model) -> tuple[str, ...]:
    """The plant inputs a controller may drive: every model input but the turbulence."""
    return tuple(name for name in model.input_names if name != model.noise_input)


def check_controller(controller: object) -> None:
    """InputError unless ``controller`` is a ``Controller`` (a file path, a dict or a
    python-control system is not: ``load_controller`` and ``make_controller`` make one)."""
    if not isinstance(controller, Controller):
        made = "from load_controller or make_controller"
        raise InputError(f"controller must be a Controller ({made}), got {type(controller).__name__}")


def check_signals(controller: Controller, model: Model) -> None:
    """The controller reads model outputs and drives model command inputs; else InputError naming the key."""
    check_controller(controller)
    for key, names, valid, what in (
        ("inputs", controller.inputs, model.output_names, "plant output"),
        ("outputs", controller.outputs, command_inputs(model), "plant command input"),
    ):
        for name in names:
            if name not in valid:
                raise InputError(
                    f"{controller.source}: key {controller.key(key)}: unknown {what} {name!r}: "
                    f"choose from {', '.join(valid)}"
                )


# ---------------------------------------------------------------- writing


def _comment_text(text: str) -> str:
    """``text`` as a TOML comment may hold it: a control character other than a tab
    (a line break in an option's value) written as its escape, ``\\n``."""
    return "".join(c if c == "\t" or " " <= c != "\x7f" else repr(c)[1:-1] for c in text)


#: The last header line of a written controller file: the digest of what follows it.
DIGEST_LINE = "# sha256 of the lines below: "


def controller_toml(controller: Controller, comments: Sequence[str] = ()) -> str:
    """The controller as TOML text (floats written to round-trip exactly); with ``comments``, a
    header of them and, last, the digest of the text below it (``unedited`` tells an edited file)."""
    body = _toml_body(controller)
    if not comments:
        return body
    header = [f"# {_comment_text(line)}" if line else "#" for line in comments]
    return "\n".join([*header, DIGEST_LINE + _digest(body)]) + "\n" + body


def unedited(text: str) -> bool:
    """Whether a written controller file's text below its header still has the header's digest
    (True for a file written before the digest was kept: nothing to compare)."""
    lines = text.split("\n")
    for index, line in enumerate(lines):
        if line.startswith(DIGEST_LINE):
            return line[len(DIGEST_LINE) :].strip() == _digest("\n".join(lines[index + 1 :]))
        if not line.startswith("#"):
            return True
    return True


def _digest(text: str) -> str:
    import hashlib

    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _toml_body(controller: Controller) -> str:
    lines = ["[controller]", f"inputs = {_toml_value(list(controller.inputs))}"]
    lines += [f"outputs = {_toml_value(list(controller.outputs))}"]
    if controller.digital:
        lines += [f"dt = {_toml_float(controller.dt)}", f"delay_samples = {controller.delay_samples}"]
    for key in ("A", "B", "C", "D"):
        matrix = getattr(controller, key)
        if matrix.size == 0:
            lines.append(f"{key} = []")
            continue
        lines.append(f"{key} = [")
        lines += ["    [" + ", ".join(_toml_float(x) for x in row) + "]," for row in matrix]
        lines.append("]")
    if controller.design:
        lines += ["", "[design]"]
        lines += [f"{key} = {_toml_value(value)}" for key, value in controller.design.items()]
    return "\n".join(lines) + "\n"


def _toml_float(x) -> str:
    return repr(float(x))


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return _toml_float(value)
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"')
        return f'"{escaped}"'
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{key} = {_toml_value(v)}" for key, v in value.items()) + " }"
    if isinstance(value, Sequence | np.ndarray):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


#: The file types a controller is written as.
WRITTEN_SUFFIXES = (".toml", ".mat")


def controller_mat(controller: Controller, comments: Sequence[str] = ()) -> dict:
    """The controller as MAT-file variables: a struct ``controller`` of the file format's fields
    (what ``load_controller`` reads back; MATLAB's ``ss(K.A, K.B, K.C, K.D)``, with ``K.dt`` for a
    digital one), a struct ``design`` of its design record where it has one, and ``notes``, the
    header lines a TOML file has as comments (cell arrays of text for lists of names)."""
    from bact_symbolic.export.mat import text_cell

    def value(x):
        if isinstance(x, Mapping):
            return {key: value(v) for key, v in x.items()}
        if isinstance(x, Sequence) and not isinstance(x, str):
            return text_cell(x) if all(isinstance(v, str) for v in x) else np.array(x, dtype=float)
        return x

    fields = {"inputs": text_cell(controller.inputs), "outputs": text_cell(controller.outputs)}
    fields |= {key: np.asarray(getattr(controller, key), dtype=float) for key in ("A", "B", "C", "D")}
    if controller.digital:
        fields |= {"dt": float(controller.dt), "delay_samples": float(controller.delay_samples)}
    contents: dict = {"controller": fields}
    if controller.design:
        contents["design"] = value(dict(controller.design)) | {"digest": mat_digest(controller)}
    lines = [line for line in comments if line]
    if lines:
        contents["notes"] = text_cell(lines)
    return contents


def mat_digest(controller: Controller) -> str:
    """The digest a MAT-file's ``design.digest`` keeps of its controller: of the names, the
    sample period and delay and the matrices, as the TOML body writes them (exact: repr)."""
    return _digest(_toml_body(replace(controller, design={})))


def written_by(path: Path, generator: str) -> bool:
    """Whether a controller ``.mat`` file is an earlier output of ``generator``, as written: its
    ``design`` struct names the generator, and its ``digest`` (where it has one: a file written
    before the digest was kept has none) still matches the controller the file holds."""
    try:
        data = _read_mat(path)  # (read once: the design record and the controller it keeps the digest of)
    except InputError:
        return False
    design = _mat_design(data.get("design"))
    if design.get("generator") != generator:
        return False
    if "digest" not in design:
        return True
    try:
        held = _load_mat(path, data)
    except InputError:
        return False  # (no longer a controller file: edited)
    return mat_digest(held) == design["digest"]


def write_controller(
    controller: Controller, path: str | Path, comments: Sequence[str] = (), option: str = "path"
) -> Path:
    """Write the controller to ``path`` atomically (nothing half-written), replacing one that is
    there: TOML (``controller_toml``) or a v5 MAT-file (``controller_mat``) by its suffix; errors
    name ``option`` (the CLI's ``--out``)."""
    from bact_symbolic.output import check_output_file, write_file

    path = check_output_file(path, WRITTEN_SUFFIXES, option=option)
    if path.suffix.lower() == ".mat":
        from scipy.io import savemat

        contents = controller_mat(controller, comments)
        options = {"appendmat": False, "oned_as": "column", "long_field_names": True}
        return write_file(path, lambda temporary: savemat(temporary, contents, **options), option=option)
    text = controller_toml(controller, comments)
    return write_file(path, lambda temporary: temporary.write_text(text, encoding="utf-8"), option=option)
