"""The code style the project holds itself to: ruff-clean (lint and format, with
the pinned ruff of requirements-lock.txt), and a type hint on every parameter
and the return of each public function and method of the package and the
derivation. Generated modules are checked by their own tests, not here."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKED = ("src", "derivation", "tests", "benchmarks")


@pytest.mark.parametrize("command", [["check"], ["format", "--check"]], ids=["lint", "format"])
def test_the_sources_are_ruff_clean(command):
    result = subprocess.run(
        [sys.executable, "-m", "ruff", *command, *CHECKED], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stdout + result.stderr


def _unannotated(path: Path) -> list[str]:
    """The public functions and methods of a module that lack a parameter's or the return's hint."""
    found = []

    def check(node: ast.FunctionDef, owner: str = "") -> None:
        arguments = node.args
        named = [*arguments.posonlyargs, *arguments.args, *arguments.kwonlyargs]
        every = [a for a in named if a.arg not in ("self", "cls")] + [
            a for a in (arguments.vararg, arguments.kwarg) if a is not None
        ]
        missing = [a.arg for a in every if a.annotation is None] + (["return"] if node.returns is None else [])
        if missing:
            found.append(f"{path.relative_to(ROOT)}:{node.lineno} {owner}{node.name} ({', '.join(missing)})")

    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
            check(node)
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            for member in node.body:
                if isinstance(member, ast.FunctionDef) and not member.name.startswith("_"):
                    check(member, f"{node.name}.")
    return found


def test_every_public_function_has_type_hints():
    modules = [
        path
        for folder in (ROOT / "src" / "bact_symbolic", ROOT / "derivation")
        for path in sorted(folder.rglob("*.py"))
        if "generated" not in path.relative_to(ROOT).parts
    ]
    assert len(modules) > 50  # (the walk found the package)
    missing = [entry for path in modules for entry in _unannotated(path)]
    assert not missing, "\n".join(missing)
