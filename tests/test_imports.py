"""What a fresh interpreter has loaded after importing the package and using
parts of it: the heavy libraries load only where they are needed (SymPy to
derive, python-control for a StateSpace). Checked in ``sys.modules`` of a
subprocess, not by timing."""

import json
import subprocess
import sys

HEAVY = ("sympy", "control", "matplotlib", "scipy.optimize", "tqdm")


def loaded_after(code: str) -> set[str]:
    """Which of HEAVY are in sys.modules after running ``code`` in a fresh interpreter."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted(m for m in {list(HEAVY)!r} if m in sys.modules)))"
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return set(json.loads(result.stdout.splitlines()[-1]))


def test_import_loads_nothing_heavy():
    assert loaded_after("import bact_symbolic") == set()


def test_public_names_still_import():
    names = "Model, Parameters, StateSpaceMatrices, load_model, load_parameters"
    assert loaded_after(f"from bact_symbolic import {names}") == set()


def test_matrices_do_not_need_python_control():
    assert loaded_after("import bact_symbolic\nbact_symbolic.load_model().matrices(125.0, 400.0)") == set()


def test_state_space_loads_python_control():
    # the probe sees a library that is loaded: python-control arrives with the StateSpace
    assert "control" in loaded_after("import bact_symbolic\nbact_symbolic.load_model().state_space(125.0, 400.0)")


def test_flutter_solve_needs_no_scipy_optimize():
    code = "import bact_symbolic\nfrom bact_symbolic.analysis.flutter import flutter_point\n"
    code += "flutter_point(bact_symbolic.load_model(), 400.0)"
    assert loaded_after(code) == set()
