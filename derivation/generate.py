"""Generate model folders from the derivation (what `make derive` and `bact derive` run).

    python -m bact_symbolic.derivation [--system FILE] [--out DIR] [--check]

A model folder holds the generated numeric modules (``bact_linear.py``,
``bact_nonlinear.py``, ``bact_sensitivity.py``: the derivatives of the
model's matrices by every parameter), ``manifest.json`` (the system, every name and unit,
each parameter's unit and meaning, the toolchain), ``system.toml`` (the
system file it was derived from) and ``parameters.toml`` (the parameter
values the derivation knows of). Without ``--out`` the shipped system is
derived into ``generated/`` of a source checkout, with its MATLAB/Octave
functions in ``generated/matlab/``; an installed package writes only where
``--out`` says (without it, it refuses). ``--check`` compares instead of
writing, prints a unified diff of any drift and names a toolchain that
differs from the one in the header. Files get mode 0644.
"""

from __future__ import annotations

import argparse
import difflib
import functools
import importlib.metadata
import json
import os
import re
import subprocess
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path

import sympy as sp

from bact_symbolic.derivation.augmentations import neutral_values
from bact_symbolic.derivation.bact import Derivation, derive
from bact_symbolic.derivation.system import SystemFileError, load_system
from bact_symbolic.errors import InputError
from bact_symbolic.model import not_positive
from bact_symbolic.model_folder import (  # noqa: F401 (module_from_source: re-exported)
    MANIFEST_FORMAT,
    MANIFEST_NAME,
    PARAMETER_FILE,
    RECORD_KEY,
    SYSTEM_FILE,
    WRITTEN_PARAMETERS_KEY,
    content_digest,
    module_from_source,
    read_manifest,
)
from bact_symbolic.parameters import Parameters, dump_parameters, load_parameters
from bact_symbolic.symbolic import state_space
from bact_symbolic.symbolic.codegen import (
    Argument,
    CodegenError,
    format_python_files,
    generate_block,
    render_python,
    render_template,
    ruff_command,
)
from bact_symbolic.symbolic.derivatives import stacked_derivatives
from bact_symbolic.symbolic.linear_forms import EQ18_NAMES

DERIVATION_FILE = "derivation/bact.py"
LINEAR_MODULE = "bact_linear.py"
NONLINEAR_MODULE = "bact_nonlinear.py"
SENSITIVITY_MODULE = "bact_sensitivity.py"
#: Units of the generalized coordinates the derivation can have.
COORDINATE_UNITS = {"h": "ft", "theta": "rad", "xi": "ft"}
#: The subfolder of generated/ with the MATLAB/Octave functions of the paper's model.
MATLAB_FOLDER = "matlab"


@functools.cache
def toolchain_versions() -> str:
    ruff = subprocess.run([*ruff_command(), "--version"], capture_output=True, text=True, check=True).stdout.split()[-1]
    return f"SymPy {sp.__version__}, Jinja2 {importlib.metadata.version('jinja2')}, ruff {ruff}"


#: The toolchain as the generated headers record it: "(SymPy 1.14.0, Jinja2 3.1.6, ruff 0.17.7)".
RECORDED_TOOLCHAIN = re.compile(r"\((SymPy [^()]*)\)\.$", re.MULTILINE)


def installed_output_dir() -> Path:
    """The folder of the ``bact_symbolic.generated`` package this code runs with."""
    import bact_symbolic.generated

    return Path(bact_symbolic.generated.__file__).resolve().parent


def checkout_root() -> Path | None:
    """The source checkout the package runs from (an editable install), or
    None for an installed package: the generated package is a folder
    ``generated/`` with ``pyproject.toml`` and ``derivation/`` next to it,
    outside any site-packages."""
    generated = installed_output_dir()
    root = generated.parent
    installed = any(part in ("site-packages", "dist-packages") for part in generated.parts)
    in_checkout = (
        generated.name == "generated"
        and (root / "pyproject.toml").is_file()
        and (root / "derivation" / "generate.py").is_file()
    )
    return root if in_checkout and not installed else None


def default_output_dir() -> Path:
    """``generated/`` of the source checkout; an installed package refuses (give ``--out``)."""
    if checkout_root() is None:
        raise InputError(
            "outside a source checkout bact derive writes only where --out says: give --out DIR "
            "(the installed package is not changed)"
        )
    return installed_output_dir()


def recorded_toolchain(output_dir: Path) -> str | None:
    """The toolchain named in the header of ``output_dir``'s generated linear model, or None."""
    try:
        head = (output_dir / "bact_linear.py").read_text(encoding="utf-8")[:2000]
    except (OSError, UnicodeDecodeError):
        return None
    match = RECORDED_TOOLCHAIN.search(head)
    return match.group(1) if match else None


def _signal_arguments(d: Derivation) -> list[Argument]:
    wing, surfaces = d.signals.wing, d.signals.surfaces
    return [
        Argument("q", tuple(s.value for s in wing)),
        Argument("q_dot", tuple(s.rate for s in wing)),
        Argument("q_ddot", tuple(s.acceleration for s in wing)),
        Argument("delta", tuple(s.value for s in surfaces)),
        Argument("delta_dot", tuple(s.rate for s in surfaces)),
        Argument("delta_ddot", tuple(s.acceleration for s in surfaces)),
        Argument("gust", (d.signals.gust.value, d.signals.gust.rate)),
    ]


def _conditions(d: Derivation, *names: str) -> list[Argument]:
    return [Argument(name, (d.conditions[name],), vector=False) for name in names]


def affine_parts(matrix: sp.Matrix, variable: sp.Symbol, what: str) -> tuple[sp.Matrix, sp.Matrix]:
    """(X0, X1) with ``matrix`` = X0 + variable X1; refuses a matrix that is not affine in ``variable``."""
    slope = matrix.diff(variable)
    if any(sp.diff(entry, variable) != 0 for entry in slope if entry != 0):
        raise CodegenError(f"{what} is not affine in {variable}")
    return sp.expand(matrix.xreplace({variable: 0})), sp.expand(slope)


def state_space_coefficients(d: Derivation) -> dict[str, sp.Matrix]:
    """The complete linear model as matrices affine in q̄: mass block, the
    mass rows and the explicit rows of [F G] (each X0 + q̄ X1), and the
    output rows [C D] and C_ẋ (free of q̄)."""
    full, q = d.full, d.conditions["q_psf"]
    k = len(full.implicit_rows)
    FG = full.F.row_join(full.G)
    parts = {}
    parts["mass0"], parts["mass1"] = affine_parts(full.E[:k, :k], q, "the mass matrix")
    parts["rows0"], parts["rows1"] = affine_parts(FG[:k, :], q, "the mass rows of [F G]")
    parts["explicit0"], parts["explicit1"] = affine_parts(FG[k:, :], q, "the explicit rows of [F G]")
    outputs = full.C.row_join(full.D)
    for name, matrix in (("outputs", outputs), ("output_rates", full.C_dot)):
        if matrix.has(q):
            raise CodegenError(f"the {name} of the linear model depend on {q}")
    parts["outputs"], parts["output_rates"] = outputs, full.C_dot
    return parts


def aeroelastic_block_coefficients(d: Derivation, parts: dict[str, sp.Matrix]) -> dict[str, sp.Matrix]:
    """The entries of ``state_space_coefficients`` (``parts``) that the
    aeroelastic block needs, as the generated ``aeroelastic_coefficients``
    picks them: the mass block, the mass rows' and the explicit aeroelastic
    rows' columns of the aeroelastic states."""
    full = d.full
    k = len(full.implicit_rows)
    columns = [full.states.index(name) for name in d.assembly.aeroelastic_states]
    explicit = [i - k for i in columns if i >= k]
    picked = {"mass0": parts["mass0"], "mass1": parts["mass1"]}
    for name in ("rows0", "rows1"):
        picked[name] = parts[name].extract(list(range(k)), columns)
    for name in ("explicit0", "explicit1"):
        picked[name] = parts[name].extract(explicit, columns)
    return picked


def state_space_parts(d: Derivation) -> dict[str, sp.Matrix]:
    """The pieces the generated state-space functions evaluate (every target
    language): the mass block of E, F, G and the output matrices. The
    functions then solve the mass rows numerically, A = E⁻¹F and B = E⁻¹G,
    and form C = C_x + C_dot A, D = D_u + C_dot B; nothing is inverted
    symbolically."""
    full = d.full
    full.check_structure()
    k = len(full.implicit_rows)
    if tuple(full.implicit_rows) != tuple(range(k)):
        raise CodegenError(f"the implicit (mass) rows must come first, got {full.implicit_rows}")
    return {"mass": full.E[:k, :k], "F": full.F, "G": full.G, "C_x": full.C, "C_dot": full.C_dot, "D_u": full.D}


def linear_context(d: Derivation, versions: str, template: str) -> dict:
    params = Argument("params", tuple(d.parameters.symbols))
    eq18 = d.eq18
    eq18_block = generate_block(eq18.matrices, [params, *_conditions(d, "q_psf", "velocity_fps")])
    residual_block = generate_block(
        {"residual": eq18.residual()},
        [params, *_conditions(d, "q_psf", "velocity_fps", "theta_t"), *_signal_arguments(d)],
    )
    equilibrium_block = generate_block(
        {"stiffness": eq18.stiffness, "load": eq18.static_load()},
        [params, *_conditions(d, "q_psf", "theta_t"), _signal_arguments(d)[3]],
    )
    wing = d.aerodynamics.wing_descriptor
    k = len(wing.implicit_rows)
    eq22_block = generate_block(
        {"mass": wing.E[:k, :k], "F": wing.F, "G": wing.G}, [params, *_conditions(d, "q_psf", "velocity_fps")]
    )
    n_surfaces = len(d.signals.surfaces)
    eq22_input_slices = [
        ("B_ddot", 0, n_surfaces),
        ("B_dot", n_surfaces, 2 * n_surfaces),
        ("B_0", 2 * n_surfaces, 3 * n_surfaces),
        ("B_w", 3 * n_surfaces, 3 * n_surfaces + 2),
    ]
    full = d.full
    coefficients = state_space_coefficients(d)
    coefficients_block = generate_block(coefficients, [params, *_conditions(d, "velocity_fps")])
    aeroelastic_block = generate_block(
        aeroelastic_block_coefficients(d, coefficients), [params, *_conditions(d, "velocity_fps")]
    )
    aeroelastic = d.assembly.aeroelastic_states
    system = d.system
    coordinates = d.signals.wing
    return {
        "template": template,
        "derivation": DERIVATION_FILE,
        "versions": versions,
        "title": _title(d),
        "system_name": system.name,
        "system_title": system.title,
        "augmentations": [a.ID for a in d.declarations.augmentations],
        "parameter_names": [s.name for s in d.parameters.symbols],
        "parameter_units": [(e.name, e.unit) for e in d.parameters.entries.values()],
        "parameter_descriptions": [(e.name, e.description) for e in d.parameters.entries.values()],
        "positive_parameters": [e.name for e in d.parameters.entries.values() if e.must_be_positive],
        "coordinate_names": [s.name for s in coordinates],
        "coordinate_labels": [(s.name, s.label) for s in coordinates],
        "coordinate_units": [(s.name, COORDINATE_UNITS.get(s.name, "-")) for s in coordinates],
        "q_description": ", ".join(s.name for s in coordinates),
        "surface_names": list(system.surface_names),
        "surface_labels": [(s.name, s.label) for s in system.surfaces],
        "surface_abbreviations": [(s.name, s.abbreviation) for s in system.surfaces],
        "command_inputs": [(s.name, str(c)) for s, c in zip(system.surfaces, d.actuators.commands, strict=True)],
        "noise_input": str(d.turbulence.noise),
        "sensor_names": list(system.sensor_names),
        "sensor_labels": [(s.name, s.label) for s in system.sensors],
        "sensor_abbreviations": [(s.name, s.abbreviation) for s in system.sensors],
        "sensor_stations": [(s.name, f"d_{s.name}") for s in system.sensors],
        "sensor_sides": [(s.name, s.side) for s in system.sensors],
        "gust_names": [d.signals.gust.value.name, d.signals.gust.rate.name],
        "eq18_names": list(EQ18_NAMES),
        "state_names": list(full.states),
        "input_names": list(full.inputs),
        "input_units": [(name, "-" if name == str(d.turbulence.noise) else "rad") for name in full.inputs],
        "output_names": list(full.outputs),
        "output_units": [(name, d.sensors.units[name]) for name in full.outputs],
        "aeroelastic_states": list(aeroelastic),
        "input_reach": [(name, list(state_space.reached_states(full, name))) for name in full.inputs],
        "aeroelastic_indices": [full.states.index(name) for name in aeroelastic],
        "n_states": len(full.states),
        "n_inputs": len(full.inputs),
        "n_implicit": len(full.implicit_rows),
        "eq18_block": eq18_block,
        "residual_block": residual_block,
        "equilibrium_block": equilibrium_block,
        "eq22_block": eq22_block,
        "eq22_input_slices": eq22_input_slices,
        "coefficients_block": coefficients_block,
        "aeroelastic_block": aeroelastic_block,
    }


def _title(d: Derivation) -> str:
    model = "Linear BACT model" if d.system.name == "bact" else f"Linear model of the system {d.system.name}"
    if not d.augmented:
        return f"{model}, generated from the symbolic derivation (Waszak, AIAA 96-3437)."
    return f"{model} augmented with {d.label}, generated from the derivation."


#: The number of rigid bodies in words, for the nonlinear module's docstring.
_COUNT_WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine")


def _count_words(n: int) -> str:
    return _COUNT_WORDS[n] if n < len(_COUNT_WORDS) else str(n)


def nonlinear_context(d: Derivation, versions: str, template: str) -> dict:
    hinge_inertias = tuple(d.body_parameters[f"I_delta_{j}"] for j in d.system.surface_names)
    params = Argument("params", tuple(d.parameters.symbols) + hinge_inertias)
    block = generate_block(
        {"residual": d.nonlinear_rows},
        [params, *_conditions(d, "q_psf", "velocity_fps", "theta_t"), *_signal_arguments(d)],
    )
    units = [(e.name, e.unit) for e in d.parameters.entries.values()]
    units += [(s.name, d.body_parameters.entries[s.name].unit) for s in hinge_inertias]
    return {
        "template": template,
        "derivation": DERIVATION_FILE,
        "versions": versions,
        "parameter_names": [s.name for s in params.symbols],
        "parameter_units": units,
        "coordinate_names": [s.name for s in d.signals.wing],
        "q_description": ", ".join(s.name for s in d.signals.wing),
        "q_units": ", ".join(COORDINATE_UNITS.get(s.name, "-") for s in d.signals.wing),
        "bodies": _count_words(1 + len(d.system.surface_names)),
        "system_name": d.system.name,
        "surface_names": list(d.system.surface_names),
        "gust_names": [d.signals.gust.value.name, d.signals.gust.rate.name],
        "residual_block": block,
    }


def sensitivity_context(d: Derivation, versions: str, template: str) -> dict:
    """Context of the sensitivity module: ∂/∂p for every parameter p and
    ∂/∂q̄ of the complete linear model's E (its mass block) and F, and of
    the Eq 19 stiffness K_s − K_a and static load."""
    symbols = tuple(d.parameters.symbols)
    params = Argument("params", symbols)
    q_bar, speed, theta_t = (d.conditions[name] for name in ("q_psf", "velocity_fps", "theta_t"))
    full = d.full
    k = len(full.implicit_rows)
    if full.implicit_rows != tuple(range(k)):
        raise CodegenError(f"the implicit rows of the linear model must lead, got {full.implicit_rows}")
    mass, F = full.E[:k, :k], full.F
    state_block = generate_block(
        {
            "mass": mass,
            "F": F,
            "dmass_dparams": stacked_derivatives(mass, symbols),
            "dF_dparams": stacked_derivatives(F, symbols),
            "dmass_dq_psf": mass.diff(q_bar),
            "dF_dq_psf": F.diff(q_bar),
        },
        [params, Argument("q_psf", (q_bar,), vector=False), Argument("velocity_fps", (speed,), vector=False)],
    )
    stiffness, load = d.eq18.stiffness, d.eq18.static_load()
    equilibrium_block = generate_block(
        {
            "stiffness": stiffness,
            "load": load,
            "dstiffness_dparams": stacked_derivatives(stiffness, symbols),
            "dload_dparams": stacked_derivatives(load, symbols),
            "dstiffness_dq_psf": stiffness.diff(q_bar),
            "dload_dq_psf": load.diff(q_bar),
        },
        [
            params,
            Argument("q_psf", (q_bar,), vector=False),
            Argument("theta_t", (theta_t,), vector=False),
            Argument("delta", tuple(s.value for s in d.signals.surfaces)),
        ],
    )
    return {
        "template": template,
        "derivation": DERIVATION_FILE,
        "versions": versions,
        "parameter_names": [s.name for s in symbols],
        "parameter_units": [(e.name, e.unit) for e in d.parameters.entries.values()],
        "state_names": list(full.states),
        "coordinate_names": [s.name for s in d.signals.wing],
        "surface_names": [s.name.removeprefix("delta_") for s in d.signals.surfaces],
        "implicit": k,
        "state_block": state_block,
        "equilibrium_block": equilibrium_block,
    }


def render_sensitivity(d: Derivation, versions: str | None = None) -> str:
    """The source of the sensitivity module for a derivation (augmented or not)."""
    template = "python/sensitivity_model.py.jinja"
    context = sensitivity_context(d, versions or toolchain_versions(), template)
    return render_python(template, SENSITIVITY_MODULE, **context)


def render_linear(d: Derivation, versions: str | None = None) -> str:
    """The source of the linear model module for a derivation (augmented or not)."""
    template = "python/linear_model.py.jinja"
    return render_python(template, LINEAR_MODULE, **linear_context(d, versions or toolchain_versions(), template))


def render_nonlinear(d: Derivation, versions: str | None = None) -> str:
    template = "python/nonlinear_model.py.jinja"
    return render_python(template, NONLINEAR_MODULE, **nonlinear_context(d, versions or toolchain_versions(), template))


def manifest(d: Derivation, versions: str, values: Parameters) -> dict:
    """What a model folder holds, for users and tools: the system, every
    name with its unit, each parameter's unit, meaning and whether a value is
    known, the toolchain."""
    full, sensors = d.full, d.sensors
    known = set(values.names()) | set(values.turbulence_names())
    return {
        "format": MANIFEST_FORMAT,
        "title": _title(d),
        "system": {
            "name": d.system.name,
            "title": d.system.title,
            "file": SYSTEM_FILE,
            "augmentations": [a.ID for a in d.declarations.augmentations],
        },
        "modules": {"linear": LINEAR_MODULE, "sensitivity": SENSITIVITY_MODULE}
        | ({"nonlinear": NONLINEAR_MODULE} if d.nonlinear_rows is not None else {}),
        "parameter_file": PARAMETER_FILE,
        "generated_by": {"derivation": DERIVATION_FILE, "toolchain": versions},
        "coordinates": [
            {"name": s.name, "label": s.label, "unit": COORDINATE_UNITS.get(s.name, "-")} for s in d.signals.wing
        ],
        "surfaces": [
            {"name": s.name, "label": s.label, "abbreviation": s.abbreviation, "input": str(c)}
            for s, c in zip(d.system.surfaces, d.actuators.commands, strict=True)
        ],
        "sensors": [
            {"name": s.name, "label": s.label, "abbreviation": s.abbreviation, "station": f"d_{s.name}", "side": s.side}
            for s in d.system.sensors
        ],
        "states": list(full.states),
        "aeroelastic_states": list(d.assembly.aeroelastic_states),
        "inputs": [{"name": n, "unit": "-" if n == str(d.turbulence.noise) else "rad"} for n in full.inputs],
        "outputs": [{"name": n, "unit": sensors.units[n]} for n in full.outputs],
        "parameters": [
            {
                "name": e.name,
                "unit": e.unit,
                "description": e.description,
                "value_known": e.name in known,
                "positive": e.must_be_positive,
            }
            for e in d.parameters.entries.values()
        ],
    }


def known_values(d: Derivation, tables: Parameters | None = None) -> Parameters:
    """The parameter values the derivation knows of: Tables 1–5 (the package's
    parameter file, for the names the model has), the system file's own
    ``values``, and the augmentations' neutral values."""
    tables = tables or load_parameters()
    names = [s.name for s in d.parameters.symbols]
    entries = {name: tables.entry(name) for name in names if name in tables}
    for name, value in d.system.parameter_values().items():
        entries[name] = (value, d.parameters.entries[name].unit, f"system file {d.system.name}")
    _check_positive_values(d)
    for name, value in neutral_values(d.declarations.augmentations, d.system).items():
        entries[name] = (value, d.parameters.entries[name].unit, "neutral value of the augmentation")
    return Parameters.from_entries(entries, tables.turbulence, tables.turbulence_units)


def _check_positive_values(d: Derivation) -> None:
    """A system file's ``values`` entry for a parameter that must be > 0 (an actuator's omega) is
    refused naming its table and key (found by review: derive wrote it, and every command then
    refused the folder it had written, naming the generated parameters.toml)."""
    for kind, items in (("surfaces", d.system.surfaces), ("sensors", d.system.sensors)):
        for item in items:
            for stem, value in item.values:
                name = f"{stem}_{item.name}"
                if d.parameters.entries[name].must_be_positive and not value > 0:
                    raise SystemFileError(
                        f"{d.system.source}: [{kind}.{item.name}] values.{stem}: {not_positive(name, value)}"
                    )


def render_model_folder(
    d: Derivation, values: Parameters | None = None, versions: str | None = None, extra_python: Mapping | None = None
) -> dict[str, str]:
    """File name → content of the model folder of a derivation; ``values``
    default to ``known_values(d)``. The Python files (and ``extra_python``,
    name → (template, context)) are formatted by one ruff run."""
    versions = versions or toolchain_versions()
    values = values or known_values(d)
    python = {
        LINEAR_MODULE: ("python/linear_model.py.jinja", linear_context),
        SENSITIVITY_MODULE: ("python/sensitivity_model.py.jinja", sensitivity_context),
    }
    if d.nonlinear_rows is not None:
        python[NONLINEAR_MODULE] = ("python/nonlinear_model.py.jinja", nonlinear_context)
    unformatted = {name: render_template(t, **context(d, versions, t)) for name, (t, context) in python.items()}
    for name, (template, context) in (extra_python or {}).items():
        unformatted[name] = render_template(template, **context)
    files = format_python_files(unformatted)
    files[SYSTEM_FILE] = d.system.text or d.system.to_toml()
    contents = manifest(d, versions, values)
    # what the folder's readers check a file against before they use it (parameters.toml may be edited)
    contents[RECORD_KEY] = {name: content_digest(files[name].encode("utf-8")) for name in (*python, SYSTEM_FILE)}
    files[PARAMETER_FILE] = dump_parameters(values, f"Parameter values of the model derived from {d.system.name}")
    # and what parameters.toml was when written: a derive into the folder again keeps the user's edits (below)
    contents[WRITTEN_PARAMETERS_KEY] = content_digest(files[PARAMETER_FILE].encode("utf-8"))
    files[MANIFEST_NAME] = json.dumps(contents, indent=2, ensure_ascii=False) + "\n"
    return files


def edited_parameters(folder: Path, new_text: str) -> str | None:
    """How the model folder's parameters.toml differs from what ``bact derive`` wrote there:
    edited since (against the manifest's digest of it), or, in a folder of an earlier version
    without one, different from ``new_text``, what this derive writes; None if it does not
    (or there is none)."""
    path = folder / PARAMETER_FILE
    try:
        data = path.read_bytes()
    except OSError:
        return None
    try:
        recorded = json.loads((folder / MANIFEST_NAME).read_text(encoding="utf-8")).get(WRITTEN_PARAMETERS_KEY)
    except (OSError, ValueError, AttributeError):
        recorded = None
    if recorded is None:
        if content_digest(data) == content_digest(new_text.encode("utf-8")):
            return None
        return "holds values other than those this derive writes (edited, or written by an earlier version)"
    return "was edited since `bact derive` wrote it" if content_digest(data) != recorded else None


def render_all(d: Derivation | None = None) -> dict[str, str]:
    """File name → generated source, for everything `make derive` writes into
    generated/ besides the report: the shipped system's model folder and the
    package marker."""
    from bact_symbolic.export.matlab import parameter_values, render_matlab

    d = d or derive()
    versions = toolchain_versions()
    template = "python/package_init.py.jinja"
    marker = {"template": template, "derivation": DERIVATION_FILE, "versions": versions}
    files = render_model_folder(d, versions=versions, extra_python={"__init__.py": (template, marker)})
    matlab = render_matlab(d, parameter_values(d, known_values(d)), versions)
    return files | {f"{MATLAB_FOLDER}/{name}": source for name, source in matlab.items()}


def render_system(system_file: Path | None) -> dict[str, str]:
    """The model folder of a system file (default: the shipped one)."""
    return render_model_folder(derive(load_system(system_file)))


def write_files(files: Mapping[str, str], output_dir: Path) -> list[Path]:
    """Write all files or none: render everything first, then replace each
    file through a temporary file in the same folder (mode 0644)."""
    output_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, source in files.items():
        target = output_dir / name
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=target.parent, delete=False, suffix=".tmp", encoding="utf-8") as tmp:
            tmp.write(source)
        try:
            os.chmod(tmp.name, 0o644)  # NamedTemporaryFile makes 0600: others could not import the module
            Path(tmp.name).replace(target)
        except BaseException:
            Path(tmp.name).unlink(missing_ok=True)
            raise
        written.append(target)
    return written


def drift(files: dict[str, str], output_dir: Path, held: str = "committed") -> str:
    """A unified diff between ``files`` and what ``output_dir`` holds ('' if none), the
    folder's side labelled ``held``."""
    chunks = []
    for name, source in files.items():
        path = output_dir / name
        current = path.read_text(encoding="utf-8") if path.exists() else ""
        if current != source:
            chunks.extend(
                difflib.unified_diff(
                    current.splitlines(keepends=True), source.splitlines(keepends=True),
                    fromfile=f"{held}/{name}", tofile=f"derived/{name}",
                )
            )  # fmt: skip
    return "".join(chunks)


def report_drift(diff: str, output_dir: Path, what: str, remedy: str, caution: str = "") -> int:
    """Print a drift check's outcome: the diff and a one-line remedy (status 1; ``caution``
    after it), or "up to date" (0)."""
    if diff:
        sys.stdout.write(diff)
        print(f"{what} in {output_dir} is out of date: run `{remedy}`{caution}", file=sys.stderr)
        return 1
    print(f"{output_dir}: up to date")
    return 0


def run(out: str | None = None, check: bool = False, system: str | None = None, force: bool = False) -> int:
    """Derive the shipped system into ``generated/`` (a checkout only), or a
    system file (default: the shipped one) into the model folder ``out``
    (written whole, see ``bact_symbolic.output``); with ``check``, compare
    instead. InputError for an ``out`` that cannot be written."""
    from bact_symbolic.output import marked_command, output_folder

    if out is not None and not out.strip():
        raise InputError("--out: give a folder name (got an empty one)")
    if system is not None and out is None:
        raise InputError("--system needs --out: generated/ holds the shipped system's model")
    if check:
        output_dir = Path(out) if out is not None else installed_output_dir()
        if out is not None:  # a model folder: against anything else every file would be drift
            try:
                read_manifest(output_dir)
            except InputError as error:
                raise InputError(f"--out: {error}") from None
            if marked_command(output_dir) is None and marked_command(output_dir.resolve().parent) == "bact discrepancy":
                raise InputError(
                    f"--out {output_dir}: the model of a `bact discrepancy` output, with the fit's parameters "
                    "and no nonlinear module: --check compares a folder `bact derive` wrote"
                )
            if system is None:  # the folder's own system, not the shipped one
                system = str(output_dir / SYSTEM_FILE)
        files = render_all() if out is None else render_system(system)
        if out is None:
            remedy = "make derive" if checkout_root() is not None else "bact derive --out DIR"
        elif Path(system).resolve().parent == output_dir.resolve():  # --out never replaces the folder of its input
            remedy = f"cp {system} SYSTEM.toml && bact derive --system SYSTEM.toml --out {output_dir}"
        else:
            remedy = f"bact derive --system {system} --out {output_dir}"
        recorded, current = recorded_toolchain(output_dir), toolchain_versions()
        if recorded is not None and recorded != current:
            print(
                f"toolchain differs: {output_dir} was generated with {recorded}, this environment has {current} "
                "(the pins are in requirements-lock.txt)",
                file=sys.stderr,
            )
        if out is None:
            return report_drift(drift(files, output_dir), output_dir, "generated code", remedy)
        # a model folder's parameters.toml may be edited (its values are the user's): not compared
        files.pop(PARAMETER_FILE, None)
        # (found by review: the remedy silently replaced an edited parameters.toml)
        caution = f" (it writes {PARAMETER_FILE} anew: copy it aside first to keep values edited there)"
        return report_drift(drift(files, output_dir, held="folder"), output_dir, "generated code", remedy, caution)
    if out is None:
        output_dir = default_output_dir()
        written = write_files(render_all(), output_dir)
    else:
        keep = [Path(system)] if system is not None else []  # never replace the folder that holds the system file
        with output_folder(out, "bact derive", force=force, keep=keep) as folder:  # (its refusals before any work)
            files = render_system(system)
            edited = None if force else edited_parameters(Path(out), files[PARAMETER_FILE])
            if edited:  # (found by review: deriving again silently put K_theta back from an edited 3300 to 3000)
                raise InputError(
                    f"--out {out}: its {PARAMETER_FILE} {edited}, and deriving again writes it anew: "
                    "copy it aside first (or give --force to replace it)"
                )
            write_files(files, folder)
            # (--out as given, as every other command prints its outputs)
            written = [Path(out) / path.relative_to(folder) for path in sorted(folder.rglob("*")) if path.is_file()]
    for path in written:
        print(f"wrote {path}")
    if out is not None:
        missing = _missing_values(Path(out))
        if missing:  # (found by review: said only by the first command to load the folder)
            print(f"note: {missing}; or write them into {Path(out) / PARAMETER_FILE}", file=sys.stderr)
    return 0


def _missing_values(folder: Path) -> str | None:
    """What loading the model folder says of parameters no one gives a value (None if it loads)."""
    from bact_symbolic.model import load_model

    try:
        load_model(model_dir=folder)
    except InputError as error:
        text = str(error)
        return text if "without a value" in text else None
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        allow_abbrev=False, prog="python -m bact_symbolic.derivation", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--system", default=None, help="system file (default: derivation/bact-system.toml)")
    parser.add_argument("--out", default=None, help="model folder to write (default: generated/ of a source checkout)")
    parser.add_argument("--check", action="store_true", help="compare with the output folder instead of writing")
    parser.add_argument("--force", action="store_true", help="replace a non-empty --out folder whole")
    args = parser.parse_args(argv)
    try:
        return run(args.out, args.check, args.system, args.force)
    except InputError as error:
        print(f"{parser.prog}: error: {error}", file=sys.stderr)
        return 2
