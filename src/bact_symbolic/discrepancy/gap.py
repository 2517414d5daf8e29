"""Residuals between a model and a dataset, the noise they are measured
against, and the normalized gap.

Residuals, each divided by its noise standard deviation σ:

- frequency responses: ln|G_model| − ln|G_meas| and the wrapped phase
  difference (rad), separately; also the complex error relative to the
  measured magnitude, (G_model − G_meas)/|G_meas|, for reporting;
- statics: pitch difference (deg); a row with one surface deflected that has
  a baseline row at the same condition is compared as an increment from it,
  as the paper compares them (Table 6), so that an error of the model at
  that condition is not laid on the surface (σ√2 for a difference of two
  readings);
- RMS: ln(rms_model/rms_meas);
- flutter: relative differences of q̄ and frequency.

σ of a frequency response is estimated from the data alone, without any
model: the robust spread (median absolute deviation) of second differences
along frequency of ln|G| and of the unwrapped phase, which a smooth response
does not have; coherence, when given, scales it point by point. Other kinds
use stated noise from dataset.toml ``[noise]`` or the defaults below.

The normalized gap of a kind is sqrt(max(mean z² − 1 − 2 sqrt(2/N), 0)): the
misfit in excess of noise, in units of the noise, beyond the two-sigma band
that the mean square of N noise samples spans by chance (0 when the model
agrees with the data within their noise). The total is the root mean square
over the kinds present, so each kind counts once whatever its number of
points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bact_symbolic.discrepancy.dataset import Dataset
from bact_symbolic.discrepancy.predict import Prediction

#: Default noise where the dataset states none, with the reason.
DEFAULT_NOISE = {
    "static_pitch_deg": (0.01, "0.01 deg, a pitch-angle reading's accuracy, or the data's rounding if coarser"),
    "rms_log": (0.05, "5 % on an RMS level"),
    "flutter_q_rel": (0.01, "1 % on the flutter dynamic pressure"),
    "flutter_frequency_rel": (0.01, "1 % on the flutter frequency"),
}
#: Floors on the estimated frequency-response noise (a noise-free dataset).
FLOOR_LOG_MAGNITUDE = 1e-3
FLOOR_PHASE_RAD = math.radians(0.05)
#: Residual standing in for a prediction the model cannot make (unstable).
MISSING = 30.0


def robust_spread(second_differences: np.ndarray) -> float:
    """σ of white noise from its second differences (variance 6σ²), by MAD."""
    if second_differences.size < 3:
        return math.nan
    mad = np.median(np.abs(second_differences - np.median(second_differences)))
    return float(1.4826 * mad / math.sqrt(6.0))


@dataclass(frozen=True)
class Noise:
    """Noise standard deviations: per channel and point for frequency
    responses (ln-magnitude and phase in rad), scalars for the other kinds,
    and how each was obtained."""

    log_magnitude: tuple[np.ndarray, ...]
    phase_rad: tuple[np.ndarray, ...]
    static_pitch_deg: float
    rms_log: float
    flutter_q_rel: float
    flutter_frequency_rel: float
    sources: dict[str, str]


def estimate_noise(dataset: Dataset) -> Noise:
    log_magnitude, phase = [], []
    for channel in dataset.channels:
        ln_mag = np.log(channel.magnitude)
        unwrapped = np.unwrap(np.radians(channel.phase_deg))
        scale = np.ones_like(ln_mag)
        if channel.coherence is not None:
            coherence = np.clip(channel.coherence, 1e-3, 1 - 1e-6)
            spread = np.sqrt((1 - coherence) / coherence)
            scale = np.clip(spread / np.median(spread), 0.5, 2.0)
        # a second difference mixes three points: divide by their combined scale
        combined = np.sqrt((scale[:-2] ** 2 + 4 * scale[1:-1] ** 2 + scale[2:] ** 2) / 6.0)
        sigma_mag = max(robust_spread(np.diff(ln_mag, 2) / combined), FLOOR_LOG_MAGNITUDE)
        sigma_phase = max(robust_spread(np.diff(unwrapped, 2) / combined), FLOOR_PHASE_RAD)
        if not math.isfinite(sigma_mag) or not math.isfinite(sigma_phase):
            sigma_mag, sigma_phase = 0.05, math.radians(3.0)  # too few points to tell
        log_magnitude.append(sigma_mag * scale)
        phase.append(sigma_phase * scale)
    stated = dataset.noise
    sources = {}
    if dataset.channels:
        sigma_mag = float(np.median(np.concatenate(log_magnitude)))
        sigma_phase = math.degrees(float(np.median(np.concatenate(phase))))
        how = "estimated from the data (MAD of second differences along frequency"
        how += (
            ", scaled point by point by coherence)" if any(c.coherence is not None for c in dataset.channels) else ")"
        )
        sources["frf"] = f"median σ {sigma_mag:.3g} in ln|G|, {sigma_phase:.3g} deg in phase: {how}"
    present = {
        "static_pitch_deg": dataset.static is not None,
        "rms_log": dataset.rms is not None,
        "flutter_q_rel": dataset.flutter is not None,
        "flutter_frequency_rel": dataset.flutter is not None,
    }
    values = {}
    for key, (default, reason) in DEFAULT_NOISE.items():
        values[key] = float(stated.get(key, default))
        source = "stated in dataset.toml" if key in stated else f"default, {reason}"
        if key == "static_pitch_deg" and key not in stated and dataset.static is not None:
            rounding = 10.0 ** (-dataset.static.decimals) / math.sqrt(12.0)
            if rounding > values[key]:
                values[key] = rounding
                source = f"the data's rounding to {10.0 ** (-dataset.static.decimals):g} deg (its width over √12)"
        if present[key]:
            sources[key] = f"{values[key]:.3g}: {source}"
    return Noise(tuple(log_magnitude), tuple(phase), sources=sources, **values)


def wrap(angle_rad: np.ndarray) -> np.ndarray:
    return (angle_rad + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class Residuals:
    """Normalized residuals (z = error/σ) by kind, plus raw errors."""

    frf_magnitude: tuple[np.ndarray, ...]
    frf_phase: tuple[np.ndarray, ...]
    frf_complex: tuple[np.ndarray, ...]
    static: np.ndarray | None
    static_deg: np.ndarray | None
    rms: np.ndarray | None
    flutter: np.ndarray | None

    def by_kind(self) -> dict[str, np.ndarray]:
        kinds = {}
        if self.frf_magnitude:
            kinds["frf"] = np.concatenate([*self.frf_magnitude, *self.frf_phase])
        if self.static is not None:
            kinds["static"] = self.static
        if self.rms is not None:
            kinds["rms"] = self.rms
        if self.flutter is not None:
            kinds["flutter"] = self.flutter
        return kinds

    def vector(self) -> np.ndarray:
        """Every normalized residual: the fit minimizes its sum of squares."""
        return np.concatenate(list(self.by_kind().values()))

    def chi_square(self) -> float:
        return float(np.sum(self.vector() ** 2))

    def gaps(self) -> dict[str, float]:
        """Normalized gap per kind and ``total``."""
        values = {kind: excess(z) for kind, z in self.by_kind().items()}
        values["total"] = math.sqrt(sum(v**2 for v in values.values()) / max(len(values), 1))
        return values

    def frf_gaps(self) -> dict[str, float]:
        """The frequency-response gap split into magnitude and phase."""
        if not self.frf_magnitude:
            return {}
        return {
            "magnitude": excess(np.concatenate(self.frf_magnitude)),
            "phase": excess(np.concatenate(self.frf_phase)),
        }


def excess(z: np.ndarray) -> float:
    """sqrt(max(mean z² − 1 − 2 sqrt(2/N), 0)): misfit beyond noise and its
    chance spread, in noise units."""
    if z.size == 0:
        return 0.0
    return math.sqrt(max(float(np.mean(z**2)) - 1.0 - 2.0 * math.sqrt(2.0 / z.size), 0.0))


def _finite(z: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(z), z, MISSING)


def residuals(dataset: Dataset, noise: Noise, prediction: Prediction) -> Residuals:
    magnitude, phase, complex_error = [], [], []
    for channel, model, s_mag, s_phase in zip(
        dataset.channels, prediction.frf, noise.log_magnitude, noise.phase_rad, strict=True
    ):
        measured = channel.response
        with np.errstate(divide="ignore", invalid="ignore"):
            magnitude.append(_finite((np.log(np.abs(model)) - np.log(channel.magnitude)) / s_mag))
            phase.append(_finite(wrap(np.angle(model) - np.angle(measured)) / s_phase))
        complex_error.append((model - measured) / channel.magnitude)
    static = static_deg = rms = flutter = None
    if dataset.static is not None:
        static_deg = prediction.static_pitch_deg - dataset.static.pitch_deg
        baselines = dataset.static.baselines()
        paired = baselines >= 0
        compared = static_deg.copy()
        compared[paired] -= static_deg[baselines[paired]]
        sigma = np.where(paired, math.sqrt(2.0), 1.0) * noise.static_pitch_deg
        static = _finite(compared / sigma)
    if dataset.rms is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            rms = _finite(np.log(prediction.rms_g / dataset.rms.rms_g) / noise.rms_log)
    if dataset.flutter is not None:
        f = dataset.flutter
        dq = (prediction.flutter_q_psf - f.q_psf) / f.q_psf / noise.flutter_q_rel
        df = (prediction.flutter_frequency_hz - f.frequency_hz) / f.frequency_hz / noise.flutter_frequency_rel
        flutter = _finite(np.concatenate([dq, df]))
    return Residuals(tuple(magnitude), tuple(phase), tuple(complex_error), static, static_deg, rms, flutter)
