"""Packaging: the wheel builds without a warning, installs into a fresh
virtual environment outside the repository, and works there: ``bact
--version``, and ``bact derive`` writes only where ``--out`` says, files
0644, the same code as the committed generated/."""

import importlib.metadata
import os
import shutil
import stat
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

import bact_symbolic

ROOT = Path(__file__).resolve().parent.parent
#: Not part of a source tree: left out of the copy the wheel is built from.
IGNORED = shutil.ignore_patterns(
    ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache", ".ruff_cache", ".hypothesis",
    ".benchmarks", "out",
)  # fmt: skip


def test_version_from_one_place(capsys):
    from bact_symbolic import cli

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "version" not in project and "version" in project["dynamic"]
    assert importlib.metadata.version("bact-symbolic") == bact_symbolic.__version__
    with pytest.raises(SystemExit) as done:
        cli.main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out == f"bact {bact_symbolic.__version__}\n"


def test_discrepancy_help_names_the_data_format_page(capsys):
    from bact_symbolic import cli

    with pytest.raises(SystemExit):
        cli.main(["discrepancy", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    page = help_text.split("refusals): ")[1].split()[0]
    assert page.endswith("measured-data.md") and Path(page).is_file()
    assert Path(page).read_text() == (ROOT / "docs" / "measured-data.md").read_text()


def test_runtime_dependencies_are_ranges_and_the_lock_pins_them():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT"
    pins = {}
    for line in (ROOT / "requirements-lock.txt").read_text().splitlines():
        name, _, version = line.partition("==")
        pins[name.strip().lower()] = version.strip()
    for requirement in project["dependencies"]:
        assert "==" not in requirement, requirement
        name = requirement.split(">")[0].split("<")[0].split("=")[0].split("[")[0].strip().lower()
        assert name in pins, f"{name} is not pinned in requirements-lock.txt"
    assert {"sympy", "jinja2", "ruff", "hypothesis"} <= pins.keys()


def _clean_environment() -> dict:
    """This environment without the variables that change what a build or install says or writes."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "PIP_"))}
    return env | {"PIP_DISABLE_PIP_VERSION_CHECK": "1", "PIP_CONFIG_FILE": os.devnull}


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in folder.rglob("*")}


@pytest.mark.slow
def test_wheel_builds_cleanly_installs_and_derives_only_into_out(tmp_path):
    """The wheel is built (no isolation: the setuptools of the test extra) from a
    copy of the source tree, so nothing is written into the checkout. It is
    installed without dependencies into a fresh venv; the dependencies come
    from this test environment through a .pth file added after the install,
    so the test needs no network and the package itself comes only from the wheel."""
    env = _clean_environment()
    source = tmp_path / "source"
    shutil.copytree(ROOT, source, ignore=IGNORED, symlinks=True)
    built = subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(tmp_path / "dist"), str(source)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    log = built.stdout + built.stderr
    assert built.returncode == 0, log
    warnings = [line for line in log.splitlines() if "warn" in line.lower() or "deprecat" in line.lower()]
    assert warnings == [], "\n".join(warnings)
    (wheel,) = (tmp_path / "dist").glob("bact_symbolic-*.whl")

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, env=env, timeout=120)
    python = venv / "bin" / "python"
    installed = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", str(wheel)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert installed.returncode == 0, installed.stderr
    assert "warning" not in (installed.stdout + installed.stderr).lower(), installed.stdout + installed.stderr
    site = Path(subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())  # fmt: skip
    (site / "test-dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    bact = venv / "bin" / "bact"
    work = tmp_path / "work"
    work.mkdir()

    def run(*argv: str) -> subprocess.CompletedProcess:
        return subprocess.run([bact, *argv], capture_output=True, text=True, env=env, cwd=work, timeout=600)

    where = subprocess.run([python, "-c", "import bact_symbolic; print(bact_symbolic.__file__)"],
                           capture_output=True, text=True, cwd=work, env=env, check=True).stdout  # fmt: skip
    assert where.startswith(str(site)), where
    assert run("--version").stdout == f"bact {bact_symbolic.__version__}\n"

    package = site / "bact_symbolic"
    before = _snapshot(package)
    refused = run("derive")
    assert refused.returncode == 2 and refused.stdout == ""
    assert refused.stderr.count("\n") == 1 and "--out" in refused.stderr and "Traceback" not in refused.stderr
    out = tmp_path / "D"
    derived = run("derive", "--out", str(out))
    assert derived.returncode == 0, derived.stderr
    assert derived.stderr == ""
    model_files = ["bact_linear.py", "bact_nonlinear.py", "bact_sensitivity.py", "manifest.json", "parameters.toml"]
    assert sorted(p.name for p in out.iterdir()) == sorted([".bact-output", *model_files, "system.toml"])
    for path in out.iterdir():
        assert stat.S_IMODE(path.stat().st_mode) == 0o644, path
    for name in model_files:  # the shipped system's model folder: what generated/ holds
        assert (out / name).read_text() == (ROOT / "generated" / name).read_text(), f"{name} differs"
    assert _snapshot(package) == before, "bact derive wrote into the installed package"
    # the installed package finds its system file, templates and controller example too
    exported = run("export", "matlab", "--out", str(tmp_path / "M"))
    assert exported.returncode == 0 and (tmp_path / "M" / "bact_state_space.m").is_file(), exported.stderr
    assert _snapshot(package) == before, "bact export wrote into the installed package"
    assert sorted(p.name for p in work.iterdir()) == [] and sorted(p.name for p in tmp_path.iterdir()) == [
        "D", "M", "dist", "source", "venv", "work",
    ]  # fmt: skip
    check = run("derive", "--check")
    assert check.returncode == 0 and "up to date" in check.stdout, check.stdout + check.stderr
    shipped = sorted(p.name for p in (package / "docs").iterdir() if p.suffix == ".md")
    assert shipped == sorted(p.name for p in (ROOT / "docs").glob("*.md"))
