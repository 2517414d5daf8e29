"""Model folders: what ``bact derive --out DIR`` (and ``make derive`` into
``generated/``, and ``bact discrepancy --out DIR`` into ``DIR/model``) write,
and what ``load_model(model_dir=DIR)`` and ``--model DIR`` read.

A folder holds ``manifest.json`` (format, system, names, units, parameter
meanings, toolchain), ``system.toml`` (the system file it was derived from,
augmentations included), ``parameters.toml`` (parameter values) and the
generated modules ``bact_linear.py`` (numpy only) and, optionally,
``bact_nonlinear.py``. Reading needs no SymPy.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import re
import sys
from pathlib import Path
from types import ModuleType

from bact_symbolic.errors import InputError

MANIFEST_NAME = "manifest.json"
MANIFEST_FORMAT = "bact-model/1"
PARAMETER_FILE = "parameters.toml"
SYSTEM_FILE = "system.toml"
LINEAR_MODULE = "bact_linear.py"


def default_model_dir() -> Path:
    """The shipped model's folder: the ``generated`` package."""
    import bact_symbolic.generated

    return Path(bact_symbolic.generated.__file__).parent


def read_manifest(folder: str | Path) -> dict:
    """The manifest of a model folder; a folder that is not a model is refused in one line."""
    try:
        return _read_manifest(Path(folder))
    except OSError as error:  # (a name too long, a loop of links: in one line too)
        raise InputError(f"{folder}: not a readable model folder ({error.strerror or error})") from None


def _read_manifest(folder: Path) -> dict:
    if not folder.is_dir():
        raise InputError(
            f"{folder}: not a model folder (no such folder)" if not folder.exists() else f"{folder}: not a folder"
        )
    path = folder / MANIFEST_NAME
    if not path.is_file():
        raise InputError(f"{folder}: not a model folder (no {MANIFEST_NAME}; `bact derive --out DIR` writes one)")
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise InputError(f"{path}: not a readable manifest ({error})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT:
        found = manifest.get("format") if isinstance(manifest, dict) else None
        raise InputError(f"{path}: not a model manifest of format {MANIFEST_FORMAT!r} (found {found!r})")
    modules = manifest.get("modules", {})
    if not isinstance(modules, dict):
        raise InputError(f"{path}: modules must be a table of file names")
    for kind, name in modules.items():  # the folder's own files only: a manifest must not point elsewhere
        if not isinstance(name, str) or not MODULE_NAME.fullmatch(name):
            raise InputError(f"{path}: modules.{kind} must be a file name in the folder (name.py), got {name!r}")
    parameter_file = manifest.setdefault("parameter_file", PARAMETER_FILE)
    if not isinstance(parameter_file, str) or not PARAMETER_FILE_NAME.fullmatch(parameter_file):
        raise InputError(
            f"{path}: parameter_file must be a file name in the folder (name.toml), got {parameter_file!r}"
        )
    record = manifest.get(RECORD_KEY, {})
    if not isinstance(record, dict) or not all(isinstance(v, str) for v in record.values()):
        raise InputError(f"{path}: {RECORD_KEY} must be a table of file names and digests")
    for name in (modules.get("linear", LINEAR_MODULE), parameter_file, SYSTEM_FILE):
        if not (folder / name).is_file():
            raise InputError(f"{folder}: incomplete model folder (no {name})")
    return manifest


#: The manifest's table of the digests of the files ``bact derive`` wrote (all but the
#: editable parameters.toml), name → SHA-256; a folder of an earlier version has none.
RECORD_KEY = "sha256"
#: The manifest's digest of parameters.toml as ``bact derive`` wrote it (the file may be edited afterwards:
#: a derive into the folder again refuses to replace an edited one without --force).
WRITTEN_PARAMETERS_KEY = "parameters_sha256_as_written"


def content_digest(data: bytes) -> str:
    """The digest a manifest records of a file's bytes (SHA-256, hex), its line ends read as
    LF (a checkout that writes CRLF, as git on Windows may, leaves the content as it was)."""
    return hashlib.sha256(data.replace(b"\r\n", b"\n")).hexdigest()


def check_recorded(folder: str | Path, manifest: dict, name: str, data: bytes) -> None:
    """Refuse a file of the folder whose bytes ``data`` differ from the manifest's
    record of it: edited, or copied from another model, since `bact derive` wrote it."""
    recorded = manifest.get(RECORD_KEY, {}).get(name)
    if recorded is not None and recorded != content_digest(data):
        raise InputError(
            f"{Path(folder) / name}: changed since `bact derive` wrote this model folder (it no longer matches "
            f"the manifest's record); derive the folder again from its system file instead of editing it"
        )


def check_others(folder: Path, manifest: dict, checked: str) -> None:
    """Every file the manifest records but ``checked``, where present, against its record: a model is loaded
    from its linear module, and an edited system file or other module was refused only by the
    commands that read it (``export matlab``, ``sensitivity``; the nonlinear module by none: found
    by review), though the README says the folder's files are checked."""
    for name in manifest.get(RECORD_KEY, {}):
        if name == checked:
            continue
        path = folder / name
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            continue  # (a command that needs it says so: ``load_module``)
        except OSError as error:
            raise InputError(f"{path}: cannot be read ({error.strerror})") from None
        check_recorded(folder, manifest, name, data)


def system_file(folder: str | Path) -> Path:
    """The folder's system file, checked against the manifest's record (a model folder's
    system file is what its modules were derived from; `bact export matlab` derives it again)."""
    manifest = read_manifest(folder)
    path = Path(folder) / SYSTEM_FILE
    try:
        data = path.read_bytes()
    except OSError as error:
        raise InputError(f"{path}: cannot be read ({error.strerror})") from None
    check_recorded(folder, manifest, SYSTEM_FILE, data)
    return path


#: A module file name a manifest may give: a plain name in the folder, no path.
MODULE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\.py")
#: The parameter file name a manifest may give: a plain name in the folder, no path.
PARAMETER_FILE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*\.toml")


#: What each kind of generated module must define: every name the analyses read without a
#: fallback (a module of an earlier generator that lacks one is refused, not met by an AttributeError).
REQUIRED = {
    "linear": (
        "PARAMETER_NAMES", "PARAMETER_UNITS", "PARAMETER_DESCRIPTIONS", "STATE_NAMES", "INPUT_NAMES",
        "OUTPUT_NAMES", "OUTPUT_UNITS", "NOISE_INPUT", "COMMAND_INPUTS", "COORDINATE_NAMES", "COORDINATE_LABELS",
        "COORDINATE_UNITS", "SURFACE_NAMES", "SURFACE_LABELS", "SURFACE_ABBREVIATIONS", "SENSOR_NAMES",
        "SENSOR_LABELS", "SENSOR_ABBREVIATIONS", "SENSOR_SIDES", "AEROELASTIC_STATES", "INPUT_REACH",
        "state_space_matrices", "state_space_coefficients", "state_space_from_coefficients",
        "second_order_matrices", "first_order_matrices", "aeroelastic_coefficients", "aeroelastic_from_coefficients",
        "equilibrium",
    ),
    "sensitivity": (
        "PARAMETER_NAMES", "STATE_NAMES", "COORDINATE_NAMES", "SURFACE_NAMES", "state_matrix_sensitivities",
        "equilibrium_sensitivities",
    ),
    "nonlinear": ("PARAMETER_NAMES", "residual"),
}  # fmt: skip


def module_from_source(source: str, name: str) -> ModuleType:
    """Import generated source as a module without writing it anywhere."""
    module = ModuleType(name)
    module.__file__ = f"<generated {name}>"
    exec(compile(source, module.__file__, "exec"), module.__dict__)
    return module


def load_module(folder: str | Path, manifest: dict | None = None, kind: str = "linear") -> ModuleType:
    """Import one of a model folder's generated modules (``kind``: linear,
    sensitivity, nonlinear) under a name unique to its path and content."""
    manifest = manifest or read_manifest(folder)  # refuses a missing folder or a symbolic-link loop in one line
    folder = Path(folder).resolve()
    filename = manifest.get("modules", {}).get(kind)
    if filename is None and kind == "linear":
        filename = LINEAR_MODULE
    if filename is None or not (folder / filename).is_file():
        raise InputError(f"{folder}: this model folder has no {kind} module; derive it again with `bact derive`")
    path = folder / filename
    data = path.read_bytes()
    check_recorded(folder, manifest, filename, data)
    if kind == "linear":  # every model load: the folder's other recorded files too
        check_others(folder, manifest, filename)
    digest = hashlib.sha256(str(path).encode() + data).hexdigest()[:12]
    spec = importlib.util.spec_from_file_location(f"bact_model_{kind}_{digest}", path)
    module = importlib.util.module_from_spec(spec)
    writes_bytecode, sys.dont_write_bytecode = sys.dont_write_bytecode, True  # (reading a folder writes nothing
    try:  # into it: a __pycache__ there made `bact derive --out` refuse to replace the folder)
        spec.loader.exec_module(module)
    except Exception as error:  # a broken or foreign file: say so in one line
        raise InputError(f"{path}: cannot be loaded as a generated model ({type(error).__name__}: {error})") from None
    finally:
        sys.dont_write_bytecode = writes_bytecode
    for name in REQUIRED[kind]:
        if not hasattr(module, name):
            raise InputError(
                f"{path}: not a generated {kind} module of this version (no {name}); derive it again with `bact derive`"
            )
    return module
