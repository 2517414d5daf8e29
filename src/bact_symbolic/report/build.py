"""Render the derivation report and build its PDF.

``render_all()`` returns every file of ``generated/report/`` (the .tex and
its figures) from the derivation and the model; ``write_outputs`` writes
them atomically, ``output_drift`` compares them with a folder, and
``build_pdf`` runs latexmk/pdflatex with a fixed date so that the PDF is
byte-for-byte reproducible.

Sections are templates under ``templates/latex/sections/`` filled from a
context function each. Extra sections (the discrepancy workflow's, the
sensitivities', flutter suppression's) are added without editing this
module: pass ``extra_sections`` or provide ``report_sections()`` in one
of ``SECTION_MODULES``.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import sympy as sp

from bact_symbolic.derivation.bact import Derivation, derive
from bact_symbolic.derivation.generate import drift, write_files
from bact_symbolic.model import Model, load_model
from bact_symbolic.report import content, figures, numbers, validation
from bact_symbolic.report.latex import ReportError, Typesetter, latex_environment

TEX_NAME = "bact-derivation.tex"
PDF_NAME = "bact-derivation.pdf"
MAIN_TEMPLATE = "latex/bact-derivation.tex.jinja"
#: The fixed build date of the PDF (SOURCE_DATE_EPOCH): 1996-07-29 00:00 UTC,
#: the first day of the conference the paper was presented at. Fixed, so
#: that rebuilding the same sources gives the same bytes.
SOURCE_DATE_EPOCH = 838598400
#: Debian packages that provide latexmk, pdflatex, the fonts and pdftotext
#: are listed in .ci/tex-packages.txt (`make tex-tools` installs them).
TEX_TOOLS = ("latexmk", "pdflatex")


@dataclass(frozen=True)
class Inputs:
    """What every section context is computed from."""

    derivation: Derivation
    model: Model
    typesetter: Typesetter
    extra: Mapping[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class Section:
    """A section of the report: a template and the function giving its context.

    ``after`` names the section it follows (default: after the validation)."""

    name: str
    template: str
    context: Callable[[Inputs], Mapping[str, object]]
    after: str | None = None
    figures: Callable[[Inputs], Mapping[str, bytes]] | None = None


def _derivation_section(name: str, function) -> Section:
    return Section(name, f"latex/sections/{name}.tex.jinja", lambda i: function(i.derivation, i.typesetter))


def default_sections() -> list[Section]:
    """The report's own sections, in the order of the derivation."""
    return [
        Section("introduction", "latex/sections/introduction.tex.jinja", lambda i: {}),
        _derivation_section("system", content.system_context),
        _derivation_section("kinematics", content.kinematics_context),
        _derivation_section("energies", content.energies_context),
        _derivation_section("lagrange", content.lagrange_context),
        _derivation_section("stiff", content.stiff_context),
        _derivation_section("damping", content.damping_context),
        _derivation_section("pressure", content.pressure_context),
        _derivation_section("coefficients", content.coefficients_context),
        _derivation_section("eq18", content.eq18_context),
        _derivation_section("perturbation", content.perturbation_context),
        _derivation_section("components", content.components_context),
        Section(
            "parameters",
            "latex/sections/parameters.tex.jinja",
            lambda i: numbers.numbers_context(i.derivation, i.model),
        ),
        Section(
            "validation",
            "latex/sections/validation.tex.jinja",
            lambda i: validation.validation_context(i.model),
            figures=lambda i: validation.validation_figures(i.model),
        ),
    ]


#: Modules that may provide further sections, each by a ``report_sections()`` function.
SECTION_MODULES = (
    "bact_symbolic.discrepancy.report_section",
    "bact_symbolic.report.sensitivity",
    "bact_symbolic.controller.report_section",
)


def discovered_sections() -> list[Section]:
    """Sections provided by the ``report_sections()`` of each of ``SECTION_MODULES`` that exists, in that order."""
    sections = []
    for name in SECTION_MODULES:
        try:
            spec = importlib.util.find_spec(name)
        except ModuleNotFoundError:
            spec = None
        if spec is not None:
            sections.extend(importlib.import_module(name).report_sections())
    return sections


def ordered_sections(extra: Sequence[Section]) -> list[Section]:
    """Default sections with the extra ones inserted after their ``after`` (default: last)."""
    sections = default_sections()
    for section in extra:
        names = [s.name for s in sections]
        if section.name in names:
            raise ReportError(f"report section {section.name!r} given twice")
        if section.after is None:
            sections.append(section)
        elif section.after in names:
            sections.insert(names.index(section.after) + 1, section)
        else:
            raise ReportError(f"report section {section.name!r}: no section {section.after!r} to follow")
    return sections


def toolchain_versions() -> str:
    versions = [f"SymPy {sp.__version__}"]
    for package in ("Jinja2", "matplotlib", "numpy"):
        versions.append(f"{package} {importlib.metadata.version(package)}")
    return ", ".join(versions)


@dataclass(frozen=True)
class RenderedSection:
    name: str
    template: str
    context: Mapping[str, object]


def render_all(
    derivation: Derivation | None = None,
    model: Model | None = None,
    extra_sections: Sequence[Section] | None = None,
    extra_context: Mapping[str, object] | None = None,
    template_dirs: Sequence[Path] = (),
) -> dict[str, str | bytes]:
    """File name (relative to the report folder) → content, for the .tex and its figures.

    ``extra_sections`` (default: ``discovered_sections()``) are added to the
    report's own; their templates may also live in ``template_dirs``, and
    ``extra_context`` is passed to every section as ``inputs.extra``."""
    d = derivation or derive()
    model = model or load_model()
    inputs = Inputs(d, model, content.typesetter(d), dict(extra_context or {}))
    extra = discovered_sections() if extra_sections is None else list(extra_sections)
    files: dict[str, str | bytes] = {}
    for name, data in sorted(figures.derivation_figures(model).items()):
        files[f"figures/{name}"] = data
    rendered = []
    for section in ordered_sections(extra):
        rendered.append(RenderedSection(section.name, section.template, dict(section.context(inputs))))
        if section.figures is not None:
            for name, data in sorted(section.figures(inputs).items()):
                if f"figures/{name}" in files:
                    raise ReportError(f"figure {name} given by two sections")
                files[f"figures/{name}"] = data
    env = latex_environment(template_dirs)
    tex = env.get_template(MAIN_TEMPLATE).render(
        template=MAIN_TEMPLATE,
        generator="bact_symbolic.report",
        versions=toolchain_versions(),
        sections=rendered,
        figures=sorted(files),
        overridden=sorted(model.parameters.overridden),
        extra=inputs.extra,
    )
    files[TEX_NAME] = tex
    return files


def default_output_dir() -> Path:
    import bact_symbolic.generated

    return Path(bact_symbolic.generated.__file__).parent / "report"


def write_outputs(files: Mapping[str, str | bytes], output_dir: Path) -> list[Path]:
    """Write text files with the derivation's atomic writer and binary files
    the same way (temporary file in the target folder, then replace)."""
    written: list[Path] = []
    by_folder: dict[Path, dict[str, str]] = {}
    for name, data in files.items():
        target = output_dir / name
        if isinstance(data, str):
            by_folder.setdefault(target.parent, {})[target.name] = data
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("wb", dir=target.parent, delete=False, suffix=".tmp") as tmp:
            tmp.write(data)
        Path(tmp.name).replace(target)
        written.append(target)
    for folder, texts in by_folder.items():
        written.extend(write_files(texts, folder))
    return sorted(written)


def output_drift(files: Mapping[str, str | bytes], output_dir: Path) -> str:
    """A unified diff of the text files and a line per differing binary file ('' if none)."""
    texts = {name: data for name, data in files.items() if isinstance(data, str)}
    chunks = [drift(texts, output_dir)] if texts else []
    for name, data in files.items():
        if isinstance(data, bytes):
            path = output_dir / name
            current = path.read_bytes() if path.exists() else b""
            if current != data:
                chunks.append(f"binary file {name} differs: committed {_sha(current)}, derived {_sha(data)}\n")
    return "".join(chunks)


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16] if data else "(missing)"


def missing_tex_tools() -> list[str]:
    return [tool for tool in TEX_TOOLS if shutil.which(tool) is None]


@dataclass(frozen=True)
class PdfBuild:
    pdf: bytes
    log: str


def build_pdf(source_dir: Path, work_dir: Path | None = None) -> PdfBuild:
    """Build the PDF from the .tex and figures in ``source_dir`` with latexmk.

    Runs in ``work_dir`` (a fresh temporary folder by default) on a copy of
    the sources, with SOURCE_DATE_EPOCH and FORCE_SOURCE_DATE fixed, so the
    result does not depend on the folder or the time."""
    missing = missing_tex_tools()
    if missing:
        raise ReportError(
            f"{', '.join(missing)} not found: run `make tex-tools` (it installs the Debian packages "
            "listed in .ci/tex-packages.txt), or install them yourself"
        )
    with tempfile.TemporaryDirectory(prefix="bact-report-") as tmp:
        work = Path(tmp) if work_dir is None else work_dir
        work.mkdir(parents=True, exist_ok=True)
        for stale in work.glob("bact-derivation.*"):
            stale.unlink()
        shutil.copy2(source_dir / TEX_NAME, work / TEX_NAME)
        if (source_dir / "figures").is_dir():
            shutil.rmtree(work / "figures", ignore_errors=True)
            shutil.copytree(source_dir / "figures", work / "figures")
        env = dict(os.environ)
        env |= {"SOURCE_DATE_EPOCH": str(SOURCE_DATE_EPOCH), "FORCE_SOURCE_DATE": "1", "TZ": "UTC"}
        command = ["latexmk", "-pdf", "-interaction=nonstopmode", "-halt-on-error", "-file-line-error", TEX_NAME]
        result = subprocess.run(command, cwd=work, env=env, capture_output=True, text=True, check=False)
        log_path = work / TEX_NAME.replace(".tex", ".log")
        log = log_path.read_text(encoding="latin-1") if log_path.exists() else ""
        if result.returncode != 0:
            tail = "\n".join((log or result.stdout + result.stderr).splitlines()[-40:])
            raise ReportError(f"latexmk failed (exit {result.returncode}):\n{tail}")
        return PdfBuild((work / PDF_NAME).read_bytes(), log)
