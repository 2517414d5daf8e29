"""Frequency and damping ratio of eigenvalues (rad/s): the one conversion the
analyses, the command line and the discrepancy workflow share."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def frequency_hz(eigenvalue: ArrayLike) -> np.ndarray:
    """Damped frequency |Im λ|/2π (Hz) of eigenvalue(s) λ in rad/s."""
    return np.abs(np.imag(eigenvalue)) / (2 * np.pi)


def damping_ratio(eigenvalue: ArrayLike) -> np.ndarray:
    """Damping ratio −Re λ/|λ| of eigenvalue(s) λ (negative: unstable; 1 at λ = 0)."""
    value = np.asarray(eigenvalue, dtype=complex)
    magnitude = np.abs(value)
    return np.divide(-value.real, magnitude, out=np.ones_like(magnitude), where=magnitude > 0)


def damped_frequencies_hz(eigenvalues: ArrayLike) -> np.ndarray:
    """The damped frequencies (Hz) of the oscillatory eigenvalues (one per pair), ascending."""
    values = np.asarray(eigenvalues, dtype=complex)
    return np.sort(frequency_hz(values[values.imag > 0]))
