"""Shared fixtures: the default model and random parameter sets; a copy of the shipped model folder."""

import shutil
from pathlib import Path

import numpy as np
import pytest

import bact_symbolic
import paper_tables


@pytest.fixture(scope="session")
def model():
    return bact_symbolic.load_model()


@pytest.fixture(scope="session")
def paper_parameters():
    """Table 1-5 values as a dict, with the 400 fps turbulence row: typed from
    the paper's tables (tests/paper_tables.py), not read through the package,
    so the hand-coded references check the package's numbers too."""
    return paper_tables.with_turbulence(400.0)


def random_parameters(base: dict, seed: int) -> dict:
    """Every value scaled by a random factor in [0.5, 1.5]; zero values (C_L0,
    rate derivatives, lower spoiler) replaced by random ones of a plausible
    size, so that every term of the equations is exercised."""
    rng = np.random.default_rng(seed)
    values = {}
    for name, value in base.items():
        if value == 0.0:
            scale = 1e-3 if name.startswith("s_") else 0.3
            values[name] = float(rng.uniform(-1, 1) * scale)
        else:
            values[name] = float(value * rng.uniform(0.5, 1.5))
    return values


def shipped_model_copy(folder: Path) -> Path:
    """A model folder at ``folder`` holding the shipped model's files (to edit in a test)."""
    from bact_symbolic.model_folder import MANIFEST_NAME

    generated = Path(__file__).resolve().parents[1] / "generated"
    folder.mkdir()
    for name in ("bact_linear.py", "parameters.toml", "system.toml", MANIFEST_NAME):
        shutil.copy(generated / name, folder / name)
    return folder
