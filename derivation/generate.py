"""Generate the numeric modules from the derivation (what `make derive` runs).

    python -m bact_symbolic.derivation [--out DIR] [--check]

Writes ``bact_linear.py`` and ``bact_nonlinear.py`` (and the package marker)
into ``generated/``, and the MATLAB/Octave functions of the paper's model
into ``generated/matlab/``; ``--check`` compares instead of writing and
prints a unified diff of any drift.
"""

from __future__ import annotations

import argparse
import difflib
import functools
import importlib.metadata
import subprocess
import sys
import tempfile
from pathlib import Path
from types import ModuleType

import sympy as sp

from bact_symbolic.derivation.bact import Augmentations, Derivation, derive
from bact_symbolic.symbolic.codegen import Argument, CodegenError, generate_block, render_python
from bact_symbolic.symbolic.linear_forms import EQ18_NAMES

DERIVATION_FILE = "derivation/bact.py"
#: The subfolder of generated/ with the MATLAB/Octave functions of the paper's model.
MATLAB_FOLDER = "matlab"
OUTPUT_UNITS = {"lei": "g", "leo": "g", "tei": "g", "teo": "g", "pitch": "rad", "plunge": "ft"}


@functools.cache
def toolchain_versions() -> str:
    ruff = subprocess.run(
        [sys.executable, "-m", "ruff", "--version"], capture_output=True, text=True, check=True
    ).stdout.split()[-1]
    return f"SymPy {sp.__version__}, Jinja2 {importlib.metadata.version('jinja2')}, ruff {ruff}"


def default_output_dir() -> Path:
    import bact_symbolic.generated

    return Path(bact_symbolic.generated.__file__).parent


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
    k = len(d.wing_descriptor.implicit_rows)
    wing = d.wing_descriptor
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
    state_space_block = generate_block(state_space_parts(d), [params, *_conditions(d, "q_psf", "velocity_fps")])
    return {
        "template": template,
        "derivation": DERIVATION_FILE,
        "versions": versions,
        "title": "Linear BACT model, generated from the symbolic derivation (Waszak, AIAA 96-3437).",
        "parameter_names": [s.name for s in d.parameters.symbols],
        "parameter_units": [(e.name, e.unit) for e in d.parameters.entries.values()],
        "coordinate_names": [s.name for s in d.signals.wing],
        "surface_names": [s.name.removeprefix("delta_") for s in d.signals.surfaces],
        "gust_names": [d.signals.gust.value.name, d.signals.gust.rate.name],
        "eq18_names": list(EQ18_NAMES),
        "state_names": list(full.states),
        "input_names": list(full.inputs),
        "output_names": list(full.outputs),
        "output_units": [(name, OUTPUT_UNITS[name]) for name in full.outputs],
        "eq18_block": eq18_block,
        "residual_block": residual_block,
        "equilibrium_block": equilibrium_block,
        "eq22_block": eq22_block,
        "eq22_input_slices": eq22_input_slices,
        "state_space_block": state_space_block,
    }


def nonlinear_context(d: Derivation, versions: str, template: str) -> dict:
    hinge_inertias = tuple(d.body_parameters[f"I_delta_{s.name.removeprefix('delta_')}"] for s in d.signals.surfaces)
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
        "surface_names": [s.name.removeprefix("delta_") for s in d.signals.surfaces],
        "gust_names": [d.signals.gust.value.name, d.signals.gust.rate.name],
        "residual_block": block,
    }


def render_linear(d: Derivation, versions: str | None = None) -> str:
    """The source of the linear model module for a derivation (augmented or not)."""
    template = "python/linear_model.py.jinja"
    context = linear_context(d, versions or toolchain_versions(), template)
    if d.augmentations != Augmentations():
        context["title"] = f"Linear BACT model augmented with {d.augmentations.label}, generated from the derivation."
    return render_python(template, "bact_linear.py", **context)


def module_from_source(source: str, name: str) -> ModuleType:
    """Import generated source as a module without writing it anywhere."""
    module = ModuleType(name)
    module.__file__ = f"<generated {name}>"
    exec(compile(source, module.__file__, "exec"), module.__dict__)
    return module


def render_all(d: Derivation | None = None) -> dict[str, str]:
    """File name → generated source, for every generated module, and the
    MATLAB/Octave functions of the paper's model under ``matlab/``."""
    from bact_symbolic.export.matlab import parameter_values, render_matlab
    from bact_symbolic.parameters import load_parameters

    d = d or derive()
    versions = toolchain_versions()
    files = {}
    files["bact_linear.py"] = render_linear(d, versions)
    for filename, template, context in (
        ("bact_nonlinear.py", "python/nonlinear_model.py.jinja", nonlinear_context),
        (
            "__init__.py",
            "python/package_init.py.jinja",
            lambda d, v, t: {"template": t, "derivation": DERIVATION_FILE, "versions": v},
        ),
    ):
        files[filename] = render_python(template, filename, **context(d, versions, template))
    matlab = render_matlab(d, parameter_values(d, load_parameters()), versions)
    files |= {f"{MATLAB_FOLDER}/{name}": source for name, source in matlab.items()}
    return files


def write_files(files: dict[str, str], output_dir: Path) -> list[Path]:
    """Write all files or none: render everything first, then replace each
    file through a temporary file in the same folder."""
    output_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, source in files.items():
        target = output_dir / name
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=target.parent, delete=False, suffix=".tmp", encoding="utf-8") as tmp:
            tmp.write(source)
        Path(tmp.name).replace(target)
        written.append(target)
    return written


def drift(files: dict[str, str], output_dir: Path) -> str:
    """A unified diff between ``files`` and what ``output_dir`` holds ('' if none)."""
    chunks = []
    for name, source in files.items():
        path = output_dir / name
        current = path.read_text(encoding="utf-8") if path.exists() else ""
        if current != source:
            chunks.extend(
                difflib.unified_diff(
                    current.splitlines(keepends=True), source.splitlines(keepends=True),
                    fromfile=f"committed/{name}", tofile=f"derived/{name}",
                )
            )  # fmt: skip
    return "".join(chunks)


def report_drift(diff: str, output_dir: Path, what: str, remedy: str) -> int:
    """Print a drift check's outcome: the diff and a one-line remedy (status 1), or "up to date" (0)."""
    if diff:
        sys.stdout.write(diff)
        print(f"\n{what} in {output_dir} is out of date: run `{remedy}`", file=sys.stderr)
        return 1
    print(f"{output_dir}: up to date")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bact_symbolic.derivation", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: the generated/ package)")
    parser.add_argument("--check", action="store_true", help="compare with the output folder instead of writing")
    args = parser.parse_args(argv)
    output_dir = args.out or default_output_dir()
    files = render_all()
    if args.check:
        return report_drift(drift(files, output_dir), output_dir, "generated code", "make derive")
    for path in write_files(files, output_dir):
        print(f"wrote {path}")
    return 0
