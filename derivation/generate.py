"""Generate the numeric modules from the derivation (what `make derive` runs).

    python -m bact_symbolic.derivation [--out DIR] [--check]

Writes ``bact_linear.py`` and ``bact_nonlinear.py`` (and the package marker)
into ``generated/`` of a source checkout, or into ``--out DIR`` (the only
place an installed package writes: without ``--out`` it refuses);
``--check`` compares instead of writing, prints a unified diff of any
drift and names a toolchain that differs from the one in the header.
Files get mode 0644.
"""

from __future__ import annotations

import argparse
import difflib
import functools
import importlib.metadata
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from types import ModuleType

import sympy as sp

from bact_symbolic.derivation.bact import Augmentations, Derivation, derive
from bact_symbolic.errors import InputError
from bact_symbolic.symbolic.codegen import Argument, generate_block, render_python
from bact_symbolic.symbolic.linear_forms import EQ18_NAMES

DERIVATION_FILE = "derivation/bact.py"
OUTPUT_UNITS = {"lei": "g", "leo": "g", "tei": "g", "teo": "g", "pitch": "rad", "plunge": "ft"}


@functools.cache
def toolchain_versions() -> str:
    ruff = subprocess.run(
        [sys.executable, "-m", "ruff", "--version"], capture_output=True, text=True, check=True
    ).stdout.split()[-1]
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
    k_full = len(full.implicit_rows)
    state_space_block = generate_block(
        {
            "mass": full.E[:k_full, :k_full],
            "F": full.F,
            "G": full.G,
            "C_x": full.C,
            "C_dot": full.C_dot,
            "D_u": full.D,
        },
        [params, *_conditions(d, "q_psf", "velocity_fps")],
    )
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
    """File name → generated source, for every generated module."""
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
    return files


def write_files(files: dict[str, str], output_dir: Path) -> list[Path]:
    """Write all files or none: render everything first, then replace each
    file through a temporary file in the same folder."""
    output_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, source in files.items():
        target = output_dir / name
        with tempfile.NamedTemporaryFile("w", dir=output_dir, delete=False, suffix=".tmp", encoding="utf-8") as tmp:
            tmp.write(source)
        try:
            os.chmod(tmp.name, 0o644)  # NamedTemporaryFile makes 0600: others could not import the module
            Path(tmp.name).replace(target)
        except BaseException:
            Path(tmp.name).unlink(missing_ok=True)
            raise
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


def run(out: str | None = None, check: bool = False) -> int:
    """Generate into ``out`` (default: the checkout's ``generated/``) or, with
    ``check``, compare with it; InputError for an ``out`` that cannot be written."""
    from bact_symbolic.output import check_output_path

    if out is not None and not out.strip():
        raise InputError("--out: give a folder name (got an empty one)")
    if check:
        output_dir = Path(out) if out is not None else installed_output_dir()
    else:
        output_dir = check_output_path(out) if out is not None else default_output_dir()
    files = render_all()
    if check:
        remedy = "make derive" if checkout_root() is not None and out is None else f"bact derive --out {output_dir}"
        recorded, current = recorded_toolchain(output_dir), toolchain_versions()
        if recorded is not None and recorded != current:
            print(
                f"toolchain differs: {output_dir} was generated with {recorded}, this environment has {current} "
                "(the pins are in requirements-lock.txt)",
                file=sys.stderr,
            )
        return report_drift(drift(files, output_dir), output_dir, "generated code", remedy)
    for path in write_files(files, output_dir):
        print(f"wrote {path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bact_symbolic.derivation", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="output folder (default: generated/ of the source checkout)")
    parser.add_argument("--check", action="store_true", help="compare with the output folder instead of writing")
    args = parser.parse_args(argv)
    try:
        return run(args.out, args.check)
    except InputError as error:
        print(f"{parser.prog}: error: {error}", file=sys.stderr)
        return 2
