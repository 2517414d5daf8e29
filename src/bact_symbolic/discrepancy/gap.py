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

σ of a frequency response is estimated from the data: the robust spread
(median absolute deviation) of second differences along frequency of ln|G|
and of the unwrapped phase, of the data less the paper model's response (the
response's own curvature is not noise: found by review, it raised the
estimate 7-10 % on 200 frequencies and 5-30 fold on 5-8, so that weak effects
went unnamed). One estimate serves every channel, but a channel whose own
differs from it by more than its sampling spread allows; a channel of fewer
than ``SHORT_CHANNEL`` frequencies is too short to tell. Coherence, when
given, scales σ point by point where the data's scatter follows it
(``_follows_coherence``). Noise correlated from one frequency to the next
(spectra averaged over neighbouring lines) has second differences smaller
than white noise of its size; ``frf_log_magnitude`` and ``frf_phase_deg`` of
dataset.toml ``[noise]`` state σ instead (one for every point), and
``second_difference_correlation`` tells when the residuals are so. Other
kinds use stated noise from dataset.toml ``[noise]`` or the defaults below.

The normalized gap of a kind is sqrt(max(mean z² − 1 − 2 sqrt(2/N), 0)): the
misfit in excess of noise, in units of the noise, beyond the two-sigma band
that the mean square of N noise samples spans by chance (0 when the model
agrees with the data within their noise). A σ estimated from the data is
itself off by chance, by about 1.39/√M from M second differences, which
moves the mean z² of the n points it serves by a variance of about
(4 + 90/M)n²/M over N² (``estimate_variance``); on few points that is more
than 2/N (a correct model's gap reached ``RESOLVED_GAP`` on 36 of 200 of the
tests' synthetic datasets of one 80-point channel). The gaps and the selection
leave it out: a fitted effect's evidence, a difference of χ², hardly moves
with σ's scale, and with it in the allowance effects of evidence 50-100 went
unnamed on such data (found by review). ``Residuals.frf_gap_within_estimate``
tells where an unexplained gap is within it. The total is the largest over the
kinds present, so each kind counts once whatever its number of points, and
data the model agrees with do not dilute a kind's misfit (found by review:
as the root mean square over the kinds, static and flutter files the model
matched divided a frequency-response gap by √3, below ``RESOLVED_GAP``, and
an actuator change of evidence 1593 went unnamed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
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
#: The least total gap (noise units) the noise estimate resolves: a misfit below
#: this is no evidence of a missing effect (a correct model shows 0.077 on the
#: tests' no-effect dataset, its frequency responses' gap; 0 on two blind ones of
#: 4800 points; it showed 0.19 before the estimate took the model's curvature and
#: the coherence's fit out).
RESOLVED_GAP = 0.3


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
    #: Per channel, the estimate its (ln|G|, phase) σ came from: an index into
    #: ``estimate_sizes``, or −1 for a σ stated or assumed (not estimated).
    estimates: tuple[tuple[int, int], ...] = ()
    #: The number of second differences each estimate was made from.
    estimate_sizes: tuple[int, ...] = ()

    def frf_estimate_variance(self) -> float:
        """The variance that the frequency-response σ estimates add to the mean z² of every
        frequency-response point, ln|G| and phase (``estimate_variance``; 0: none estimated)."""
        if not self.estimate_sizes:
            return 0.0
        points = [sigma.size for sigma in self.log_magnitude]
        ids = np.array(self.estimates, dtype=int).reshape(-1, 2)
        served = np.concatenate([np.repeat(ids[:, 0], points), np.repeat(ids[:, 1], points)])
        return estimate_variance(served, np.array(self.estimate_sizes))


def estimate_noise(dataset: Dataset, reference: Sequence[np.ndarray] | None = None) -> Noise:
    """The noise of each data kind (see the module docstring); ``reference``: the paper
    model's response on each channel (complex), whose curvature is taken out of the data's."""
    channels = dataset.channels
    subtracted = reference is not None and all(np.all(np.isfinite(r)) and np.all(r != 0) for r in reference)
    series = []
    for k, channel in enumerate(channels):
        ln_mag = np.log(channel.magnitude)
        unwrapped = np.unwrap(np.radians(channel.phase_deg))
        if subtracted:
            ln_mag = ln_mag - np.log(np.abs(reference[k]))
            unwrapped = np.unwrap(wrap(unwrapped - np.angle(reference[k])))
        series.append((ln_mag, unwrapped))
    given = any(channel.coherence is not None for channel in channels)
    scales = [_coherence_scale(channel) for channel in channels]
    followed = given and _follows_coherence(series, scales)
    if not followed:
        scales = [np.ones(channel.frequency_hz.size) for channel in channels]
    sigmas, pooled, estimates, estimate_sizes = _channel_sigmas(series, scales)
    log_magnitude = [sigma[0] * scale for sigma, scale in zip(sigmas, scales, strict=True)]
    phase = [sigma[1] * scale for sigma, scale in zip(sigmas, scales, strict=True)]
    stated = dataset.noise
    sources = {}
    if dataset.channels and STATED_FRF.keys() & stated.keys():
        magnitude_text, phase_text = _stated_frf(stated, log_magnitude, phase, channels)
        kept = [key not in stated for key in STATED_FRF]  # (ln|G|, phase): still estimated
        estimates = [tuple(e if keep else -1 for e, keep in zip(pair, kept, strict=True)) for pair in estimates]
        sources["frf"] = f"σ {magnitude_text} in ln|G|, {phase_text} in phase"
    elif dataset.channels:
        sigma_mag = float(np.median(np.concatenate(log_magnitude)))
        sigma_phase = math.degrees(float(np.median(np.concatenate(phase))))
        how = "estimated from the data" + (" less the paper model's response" if subtracted else "")
        how += " (MAD of second differences along frequency"
        how += ", scaled point by point by coherence" if followed else ""
        how += "; coherence not used: the scatter does not follow it" if given and not followed else ""
        how += ")"
        short = sum(1 for channel in channels if channel.frequency_hz.size < SHORT_CHANNEL)
        if pooled is None:  # (every channel short, or too few points in all)
            how += f"; {len(channels)} of {len(channels)} channels too short to tell: 0.05 and 3 deg assumed"
        else:
            own = sum(1 for sigma in sigmas if sigma is not pooled) - short
            how += f", one for all channels{f' but {own} of their own' if own else ''}"
            if short:
                how += f"; {short} of {len(channels)} channels too short to tell: 0.05 and 3 deg assumed"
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
    return Noise(
        tuple(log_magnitude),
        tuple(phase),
        sources=sources,
        estimates=tuple(estimates),
        estimate_sizes=tuple(estimate_sizes),
        **values,
    )


#: ``[noise]`` keys of the frequency responses and what each replaces.
STATED_FRF = {"frf_log_magnitude": "ln|G|", "frf_phase_deg": "phase"}


def _stated_frf(stated, log_magnitude: list, phase: list, channels) -> tuple[str, str]:
    """Put the σ stated in dataset.toml in place of the estimate (in ``log_magnitude`` and ``phase``,
    one per point); how each was obtained."""
    texts = []
    for key, series, to_rad in (("frf_log_magnitude", log_magnitude, 1.0), ("frf_phase_deg", phase, math.pi / 180)):
        if key in stated:
            series[:] = [np.full(c.frequency_hz.size, float(stated[key]) * to_rad) for c in channels]
            texts.append(f"{float(stated[key]):.3g}{' deg' if to_rad != 1.0 else ''} (stated in dataset.toml)")
        else:
            value = float(np.median(np.concatenate(series))) / to_rad
            texts.append(f"median {value:.3g}{' deg' if to_rad != 1.0 else ''} (estimated from the data)")
    return texts[0], texts[1]


#: White noise's second differences (weights 1, −2, 1) correlate by −4/6 from one to the next.
WHITE_SECOND_DIFFERENCE_CORRELATION = -2.0 / 3.0


def second_difference_correlation(residuals: Residuals) -> tuple[float, int]:
    """The lag-one correlation of the second differences along frequency of the frequency-response
    residuals (each series over its robust spread, clipped at 4; channels of ``SHORT_CHANNEL`` or
    more points), pooled, and their number (nan, 0 with none). White noise gives −2/3 whatever
    smooth misfit is left; noise averaged over neighbouring frequencies more (−0.5 over five)."""
    products = squares = 0.0
    count = 0
    for values in (*residuals.frf_magnitude, *residuals.frf_phase):
        if values.size < SHORT_CHANNEL:
            continue
        d = np.diff(values, 2)
        d = d - np.median(d)
        spread = 1.4826 * float(np.median(np.abs(d)))
        if not spread > 0:
            continue
        d = np.clip(d / spread, -4.0, 4.0)
        products += float(np.sum(d[:-1] * d[1:]))
        squares += float(np.sum(d * d))
        count += d.size
    return (products / squares, count) if squares > 0 else (math.nan, 0)


def _coherence_scale(channel) -> np.ndarray:
    """The noise's relative size at each point from the channel's coherence γ: sqrt((1 − γ)/γ)
    over its median, within [0.5, 2] (ones without a coherence column)."""
    if channel.coherence is None:
        return np.ones(channel.frequency_hz.size)
    coherence = np.clip(channel.coherence, 1e-3, 1 - 1e-6)
    spread = np.sqrt((1 - coherence) / coherence)
    return np.clip(spread / np.median(spread), 0.5, 2.0)


def _combined(scale: np.ndarray) -> np.ndarray:
    """The scale of a second difference, which mixes three points (weights 1, −2, 1)."""
    return np.sqrt((scale[:-2] ** 2 + 4 * scale[1:-1] ** 2 + scale[2:] ** 2) / 6.0)


#: A channel of fewer frequencies is too short to tell its noise (its second differences, a few
#: points far apart, see the missing effect's own curvature): 0.05 and 3 deg are assumed for it
#: (found by review: with 5-6 points an estimate that small named effects that are not there).
SHORT_CHANNEL = 8
#: The pooled second differences a choice needs; the spread of the coherence scale between
#: its lowest and highest thirds below which both readings of it agree.
LEAST_POOLED = 30
COHERENCE_TEST_SPREAD = 1.1
#: The relative standard deviation of ``robust_spread`` from n second differences of white
#: noise is about MAD_SPREAD/√n (1.39: 0.099 at n = 198, by simulation); a channel whose own
#: estimate differs from the pooled one by more than SEPARATE such deviations has its own.
MAD_SPREAD = 1.39
SEPARATE = 3.0


def _follows_coherence(series, scales) -> bool:
    """Whether the residuals' scatter grows with the coherence scale, as the scaling assumes,
    rather than staying constant (synthetic data's noise often does not depend on the coherence
    column). Each channel's second differences over its own spread, pooled: the reading
    (constant, or scaled) whose spread differs less between the lowest and the highest third of
    the scale is taken. Too few points, or a scale that hardly varies: the coherence is taken."""
    pooled, combined = [], []
    for (ln_mag, unwrapped), scale in zip(series, scales, strict=True):
        for values in (ln_mag, unwrapped):
            d = np.diff(values, 2)
            spread = robust_spread(d)
            if math.isfinite(spread) and spread > 0:
                pooled.append(d / spread)
                combined.append(_combined(scale))
    if sum(d.size for d in pooled) < 2 * LEAST_POOLED:
        return True
    d, c = np.concatenate(pooled), np.concatenate(combined)
    low, high = c <= np.quantile(c, 1 / 3), c >= np.quantile(c, 2 / 3)
    if np.median(c[high]) < COHERENCE_TEST_SPREAD * np.median(c[low]):
        return True

    def imbalance(x: np.ndarray) -> float:
        return abs(math.log(robust_spread(x[high]) / robust_spread(x[low])))

    return imbalance(d / c) < imbalance(d)


def _channel_sigmas(series, scales):
    """Each channel's (σ ln|G|, σ phase rad), the pooled pair they share (None: too few
    points, 0.05 and 3 deg assumed), each channel's pair of estimates (``Noise.estimates``) and
    the estimates' sizes. One estimate from every channel's second differences
    together, where a channel's own agrees with it within SEPARATE of its sampling spread: a
    channel's own from 60 points scatters by 18 %, and its error inflates that channel's mean z²
    (found by review: a correct model showed a gap of 0.36 on 60-point channels). A channel whose
    own differs more (noisier data) keeps its own."""
    parts = [[], []]
    own = []
    for (ln_mag, unwrapped), scale in zip(series, scales, strict=True):
        if ln_mag.size < SHORT_CHANNEL:
            own.append(None)  # (too short to tell)
            continue
        combined = _combined(scale)
        pair = []
        for kind, values in enumerate((ln_mag, unwrapped)):
            d = np.diff(values, 2) / combined
            parts[kind].append(d)
            pair.append((robust_spread(d), d.size))
        own.append(pair)
    floors = (FLOOR_LOG_MAGNITUDE, FLOOR_PHASE_RAD)
    assumed = (0.05, math.radians(3.0))
    if sum(d.size for d in parts[0]) < LEAST_POOLED:
        return [assumed] * len(series), None, [(-1, -1)] * len(series), []
    pooled = tuple(max(robust_spread(np.concatenate(parts[kind])), floors[kind]) for kind in (0, 1))
    sizes = [sum(d.size for d in parts[kind]) for kind in (0, 1)]  # estimates 0 and 1: the pooled pair
    sigmas, estimates = [], []
    for pair in own:
        if pair is None:
            sigmas.append(assumed)
            estimates.append((-1, -1))
            continue
        separate = any(
            n >= 3
            and math.isfinite(sigma)
            and abs(math.log(max(sigma, floors[kind]) / pooled[kind])) > SEPARATE * MAD_SPREAD / math.sqrt(n)
            for kind, (sigma, n) in enumerate(pair)
        )
        if separate:
            sigmas.append(tuple(max(sigma, floors[kind]) for kind, (sigma, _) in enumerate(pair)))
            estimates.append((len(sizes), len(sizes) + 1))
            sizes += [n for _, n in pair]
        else:
            sigmas.append(pooled)
            estimates.append((0, 1))
    return sigmas, pooled, estimates, sizes


def wrap(angle_rad: np.ndarray) -> np.ndarray:
    return (angle_rad + np.pi) % (2 * np.pi) - np.pi


#: The data kinds, in the order of the residual vector.
KINDS = ("frf", "static", "rms", "flutter")


@dataclass(frozen=True)
class Gaps:
    """The normalized gap (noise units) of each data kind present (None:
    absent) and the total, the largest over the kinds present."""

    total: float
    frf: float | None = None
    static: float | None = None
    rms: float | None = None
    flutter: float | None = None

    @classmethod
    def of(cls, by_kind: dict[str, float]) -> Gaps:
        values = list(by_kind.values())
        total = math.nan if any(math.isnan(v) for v in values) else max(values, default=0.0)
        return cls(total, **by_kind)

    @property
    def root_mean_square(self) -> float:
        """The kinds' gaps together: their root mean square (each kind once)."""
        values = self.by_kind().values()
        return math.sqrt(sum(v**2 for v in values) / max(len(values), 1))

    def by_kind(self) -> dict[str, float]:
        """Kind → gap for the kinds present."""
        return {kind: value for kind in KINDS if (value := getattr(self, kind)) is not None}

    def to_json(self) -> dict[str, float]:
        """As the command's JSON gives it: each kind present and ``total``."""
        return {**self.by_kind(), "total": self.total}


@dataclass(frozen=True)
class Residuals:
    """Normalized residuals (z = error/σ) by kind, plus raw errors. The
    frequency-response arrays hold every point, channel after channel
    (``offsets``); ``frf_magnitude`` and the like split them per channel."""

    magnitude_z: np.ndarray
    phase_z: np.ndarray
    complex_error: np.ndarray
    offsets: tuple[int, ...]
    static: np.ndarray | None
    static_deg: np.ndarray | None
    rms: np.ndarray | None
    flutter: np.ndarray | None

    def _split(self, values: np.ndarray) -> tuple[np.ndarray, ...]:
        return tuple(np.split(values, self.offsets[1:-1])) if len(self.offsets) > 1 else ()

    @property
    def frf_magnitude(self) -> tuple[np.ndarray, ...]:
        return self._split(self.magnitude_z)

    @property
    def frf_phase(self) -> tuple[np.ndarray, ...]:
        return self._split(self.phase_z)

    @property
    def frf_complex(self) -> tuple[np.ndarray, ...]:
        return self._split(self.complex_error)

    def by_kind(self) -> dict[str, np.ndarray]:
        kinds = {}
        if self.magnitude_z.size:
            kinds["frf"] = np.concatenate([self.magnitude_z, self.phase_z])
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

    def gaps(self) -> Gaps:
        """The normalized gap per kind and in total."""
        return Gaps.of({kind: excess(z) for kind, z in self.by_kind().items()})

    def frf_gaps(self) -> tuple[float, float]:
        """The frequency-response gap split into (magnitude, phase)."""
        return excess(self.magnitude_z), excess(self.phase_z)

    def frf_gap_within_estimate(self, noise: Noise) -> float:
        """The frequency-response gap with the chance error of ``noise``'s estimates (the noise
        these residuals were divided by) in its allowance (``Noise.frf_estimate_variance``)."""
        return excess(np.concatenate([self.magnitude_z, self.phase_z]), noise.frf_estimate_variance())


def excess(z: np.ndarray, estimated: float = 0.0) -> float:
    """sqrt(max(mean z² − 1 − 2 sqrt(2/N + estimated), 0)): misfit beyond noise and its
    chance spread, in noise units; ``estimated``: the variance of mean z² that the σ's
    estimates add (``estimate_variance``)."""
    if z.size == 0:
        return 0.0
    return math.sqrt(max(float(np.mean(z**2)) - 1.0 - 2.0 * math.sqrt(2.0 / z.size + estimated), 0.0))


#: The variance of the mean z² of the n points that one estimate of σ from M second differences
#: serves, from that estimate's chance error: (ESTIMATE_VARIANCE + ESTIMATE_VARIANCE_FEW/M)/M, with
#: the points those the differences came from (by simulation of white noise: 6.4, 5.1, 4.2 and
#: 4.0 over 1/M at M = 38, 78, 198 and 798; the estimate's bias, mean z² about 1 + 3/M, is left out).
ESTIMATE_VARIANCE = 4.0
ESTIMATE_VARIANCE_FEW = 90.0


def estimate_variance(ids: np.ndarray, sizes: np.ndarray) -> float:
    """The variance that the noise estimates add to the mean z² of the points whose σ came
    from estimates ``ids`` (−1: none), ``sizes`` each estimate's number M of second differences:
    Σ n²·(ESTIMATE_VARIANCE + ESTIMATE_VARIANCE_FEW/M)/M over the estimates, over N², n the
    points an estimate serves."""
    used = ids[ids >= 0]
    if not used.size:
        return 0.0
    served = np.bincount(used, minlength=sizes.size)
    m = np.maximum(sizes, 1)
    return float(np.sum(served**2 * (ESTIMATE_VARIANCE + ESTIMATE_VARIANCE_FEW / m) / m)) / ids.size**2


def _finite(z: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(z), z, MISSING)


class Comparison:
    """A dataset and its noise, laid out flat once, so that the residuals of
    a prediction are a few vectorized operations."""

    def __init__(self, dataset: Dataset, noise: Noise):
        self.dataset = dataset
        self.noise = noise
        channels = dataset.channels
        sizes = [c.frequency_hz.size for c in channels]
        self.offsets = (0, *np.cumsum(sizes).tolist()) if channels else (0,)
        if channels:
            self.measured = np.concatenate([c.response for c in channels])
            self.log_magnitude = np.concatenate([np.log(c.magnitude) for c in channels])
            self.magnitude = np.concatenate([c.magnitude for c in channels])
            self.angle = np.angle(self.measured)
            self.sigma_magnitude = np.concatenate(noise.log_magnitude)
            self.sigma_phase = np.concatenate(noise.phase_rad)
        if dataset.static is not None:
            baselines = dataset.static.baselines()
            self.paired = np.nonzero(baselines >= 0)[0]
            self.baseline_of = baselines[self.paired]
            self.static_sigma = np.where(baselines >= 0, math.sqrt(2.0), 1.0) * noise.static_pitch_deg
        sizes = {
            "frf": 2 * self.offsets[-1],
            "static": len(dataset.static) if dataset.static is not None else 0,
            "rms": len(dataset.rms) if dataset.rms is not None else 0,
            "flutter": 2 * len(dataset.flutter) if dataset.flutter is not None else 0,
        }
        self.kinds = tuple((kind, n) for kind, n in sizes.items() if n or kind in dataset.kinds)

    def gaps(self, vector: np.ndarray) -> Gaps:
        """The gaps of a residual vector (``Residuals.vector()``'s layout)."""
        out, start = {}, 0
        for kind, n in self.kinds:
            out[kind] = excess(vector[start : start + n])
            start += n
        return Gaps.of(out)

    def residuals(self, prediction: Prediction) -> Residuals:
        """The normalized residuals of a prediction (see the module docstring)."""
        d, noise = self.dataset, self.noise
        magnitude = phase = complex_error = np.zeros(0)
        if d.channels:
            model = prediction.frf_points
            with np.errstate(divide="ignore", invalid="ignore"):
                magnitude = _finite((np.log(np.abs(model)) - self.log_magnitude) / self.sigma_magnitude)
                phase = _finite(wrap(np.angle(model) - self.angle) / self.sigma_phase)
            complex_error = (model - self.measured) / self.magnitude
        static = static_deg = rms = flutter = None
        if d.static is not None:
            static_deg = prediction.static_pitch_deg - d.static.pitch_deg
            compared = static_deg.copy()
            compared[self.paired] -= static_deg[self.baseline_of]
            static = _finite(compared / self.static_sigma)
        if d.rms is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                rms = _finite(np.log(prediction.rms_g / d.rms.rms_g) / noise.rms_log)
        if d.flutter is not None:
            f = d.flutter
            dq = (prediction.flutter_q_psf - f.q_psf) / f.q_psf / noise.flutter_q_rel
            df = (prediction.flutter_frequency_hz - f.frequency_hz) / f.frequency_hz / noise.flutter_frequency_rel
            flutter = _finite(np.concatenate([dq, df]))
        return Residuals(magnitude, phase, complex_error, self.offsets, static, static_deg, rms, flutter)
