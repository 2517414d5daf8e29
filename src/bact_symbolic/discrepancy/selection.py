"""Choosing effects: one criterion, applied the same way at every step of a
forward selection (the first effect included).

At each step the current fit (at first the paper's model) is extended by
the candidate that lowers the criterion most, if one does:

1. The current fit must still disagree with the data beyond their noise:
   its total gap (the largest of its kinds') is at least ``gap.RESOLVED_GAP``
   noise units. Below that a misfit is not resolved by the noise estimate
   (what a correct model shows: ``gap.RESOLVED_GAP``), and an effect
   fitted to it explains model-form error or the noise estimate's error,
   not physics: measured on the benchmark's unsteady-aerodynamics dataset,
   after the one-lag fit to data made with Theodorsen's function left a gap
   of 0.17, an actuator and a damping change each lowered the information
   criterion below (by 47 and 20), although neither is in the data. With
   white-noise residuals a criterion in χ² alone names such fits whenever N
   is large: the model-form error is real, it is just not a missing effect.
2. Under the noise model the fits use (independent Gaussian residuals of the
   estimated or stated σ), −2 ln L is χ² up to a constant. A candidate with
   k parameters is supported when it lowers the extended Bayesian
   information criterion:

       evidence = χ²_current − χ²_with − k ln N − 2 ln M  > 0,

   N the number of residuals and M the number of candidates tried at that
   step: the first two terms are BIC (Schwarz); the last is the extended
   BIC's (Chen and Chen 2008) prior over which of the M candidates is added,
   so that trying twenty candidates does not name one by chance twenty
   times as often.
3. A supported candidate must be physically plausible
   (``Effect.implausible``: a structural mode must sit in or near the
   measured band and explain a misfit localized around its frequency).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bact_symbolic.discrepancy.fit import EffectFit, Fit
from bact_symbolic.discrepancy.gap import RESOLVED_GAP
from bact_symbolic.discrepancy.localize import MisfitPattern


@dataclass(frozen=True)
class Change:
    """Along frequency: the misfit pattern of the fit being extended
    (``localize.misfit_pattern``; of magnitude and phase together, and of
    magnitude alone) and the drop of z² (magnitude and phase together) at each
    frequency-response point from it to a trial fit."""

    frequency_hz: np.ndarray
    drop: np.ndarray
    pattern: MisfitPattern | None
    magnitude_pattern: MisfitPattern | None

    @classmethod
    def between(
        cls,
        frequency_hz: np.ndarray,
        before: Fit,
        after: Fit,
        patterns: tuple[MisfitPattern | None, MisfitPattern | None],
    ) -> Change:
        rb, ra = before.residuals, after.residuals
        drop = (rb.magnitude_z**2 + rb.phase_z**2) - (ra.magnitude_z**2 + ra.phase_z**2)
        return cls(frequency_hz, drop, *patterns)

    def share(self, low_hz: float, high_hz: float) -> float:
        """The fraction of the total drop at points within [low, high] Hz (0 when nothing improved)."""
        total = float(self.drop.sum())
        if not self.drop.size or total <= 0:
            return 0.0
        inside = (self.frequency_hz >= low_hz) & (self.frequency_hz <= high_hz)
        return float(self.drop[inside].sum()) / total


@dataclass(frozen=True)
class Criterion:
    """The selection step (see the module docstring)."""

    name: str = "extended BIC while the gap is resolved"
    resolved_gap: float = RESOLVED_GAP

    def open(self, current: Fit) -> bool:
        """Whether the current fit leaves a misfit the noise estimate resolves."""
        return current.gaps.total >= self.resolved_gap

    def penalty(self, k: int, n_residuals: int, tried: int) -> float:
        return k * math.log(max(n_residuals, 1)) + 2.0 * math.log(max(tried, 1))

    def evidence(self, current: Fit, trial: Fit, tried: int) -> float:
        """How much the trial's one further effect lowers the criterion (positive: supported)."""
        k = trial.n_parameters - current.n_parameters
        return current.chi_square - trial.chi_square - self.penalty(k, trial.n_residuals, tried)

    def to_json(self) -> dict:
        return {
            "criterion": self.name,
            "evidence": "chi2_current - chi2_with - k ln N - 2 ln M > 0",
            "resolved_gap": self.resolved_gap,
            "noise_model": "independent Gaussian residuals of the estimated or stated sigma",
        }


@dataclass(frozen=True)
class Trial:
    """One candidate tried at a step: the fit with it, its evidence, and why it was refused if it was."""

    fit: Fit
    evidence: float
    refused: str | None = None

    @property
    def added(self) -> EffectFit:
        return self.fit.effects[-1]


@dataclass(frozen=True)
class Step:
    """One step of the forward selection: the candidate chosen and what else was tried."""

    chosen: Trial
    tried: int
    refused: tuple[Trial, ...] = ()

    @property
    def fit(self) -> Fit:
        return self.chosen.fit
