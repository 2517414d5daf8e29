"""Frequency and damping ratio of eigenvalues (rad/s): the one conversion the
analyses, the command line and the discrepancy workflow share."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from bact_symbolic.analysis.stability import on_boundary


def frequency_hz(eigenvalue: ArrayLike) -> np.ndarray:
    """Damped frequency |Im λ|/2π (Hz) of eigenvalue(s) λ in rad/s."""
    return np.abs(np.imag(eigenvalue)) / (2 * np.pi)


def damping_ratio(eigenvalue: ArrayLike, marginal: float = 0.0) -> np.ndarray:
    """Damping ratio −Re λ/|λ| of eigenvalue(s) λ (negative: unstable; 1 at λ = 0); 0 where
    ``marginal`` > 0 (1/s) and λ lies on the stability boundary as the analyses count it
    (``stability.on_boundary``, each row of the last axis one matrix's eigenvalues; found by review:
    an exact integrator's pole at 0, computed at ±1e-14 1/s, had ζ = ±1 by the sign of its
    rounding, in eig beside "on the boundary" and in the V-g plot)."""
    value = np.asarray(eigenvalue, dtype=complex)
    magnitude = np.abs(value)
    ratio = np.divide(-value.real, magnitude, out=np.ones_like(magnitude), where=magnitude > 0)
    if marginal > 0:
        ratio = np.where(on_boundary(value, marginal), 0.0, ratio)
    return ratio


def damped_frequencies_hz(eigenvalues: ArrayLike) -> np.ndarray:
    """The damped frequencies (Hz) of the oscillatory eigenvalues (one per pair), ascending."""
    values = np.asarray(eigenvalues, dtype=complex)
    return np.sort(frequency_hz(values[values.imag > 0]))
