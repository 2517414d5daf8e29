"""Where a model and a dataset disagree: per kind, condition, channel,
frequency band; magnitude or phase; trends with q̄ and frequency.

Each finding is a dataclass with a sentence (``finding``) and the numbers
behind it; ``to_json`` gives them as the command's JSON does (``kind``,
``finding`` and the fields).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from bact_symbolic.analysis.modal import damped_frequencies_hz
from bact_symbolic.discrepancy.dataset import Channel, Dataset, StaticData
from bact_symbolic.discrepancy.gap import Noise, Residuals, excess
from bact_symbolic.discrepancy.predict import Prediction, static_deflections_deg
from bact_symbolic.model import Model

MIN_FINDING_GAP = 0.3


@dataclass(frozen=True)
class Finding:
    """A sentence about one kind of data (``frf``, ``static``, ``rms``, ``flutter``)."""

    kind: str
    finding: str

    def to_json(self) -> dict:
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}


def _plain(value):
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


@dataclass(frozen=True)
class KindGap(Finding):
    """The gap of one data kind."""

    gap: float


@dataclass(frozen=True)
class FrfGap(Finding):
    """The frequency-response gap, split into magnitude and phase."""

    gap: float
    magnitude: float
    phase: float


@dataclass(frozen=True)
class ChannelGap:
    """The gap of one measured channel."""

    q_psf: float
    velocity_fps: float
    input: str
    output: str
    gap: float
    magnitude: float
    phase: float


@dataclass(frozen=True)
class LargestChannels(Finding):
    channels: tuple[ChannelGap, ...]


@dataclass(frozen=True)
class Concentrated(Finding):
    """Most of the excess on one input or output."""

    attribute: str
    name: str
    share: float


@dataclass(frozen=True)
class Spread(Finding):
    """The excess shared by every input or output."""

    attribute: str


@dataclass(frozen=True)
class PhaseSlope(Finding):
    """A phase error linear in frequency on every channel (model − measured slope)."""

    slope_deg_per_hz: float


@dataclass(frozen=True)
class Bands(Finding):
    """The gap below, around and above the pitch and plunge modes."""

    bands: dict[str, float]


@dataclass(frozen=True)
class LocalizedMisfit(Finding):
    """A misfit concentrated near one frequency, away from the modes."""

    frequency_hz: float


@dataclass(frozen=True)
class GrowingMisfit(Finding):
    """A misfit growing toward the highest measured frequencies."""


@dataclass(frozen=True)
class ByCondition(Finding):
    """The gap at each dynamic pressure (psf)."""

    by_condition: dict[float, float]


@dataclass(frozen=True)
class FlutterOnset(Finding):
    """Model − measured flutter q̄ and frequency (%) per speed (None where the model has no onset)."""

    gap: float
    q_percent: tuple[float | None, ...]
    frequency_percent: tuple[float | None, ...]


@dataclass(frozen=True)
class UnstableCondition:
    """A measured condition at or above the model's flutter point (psf, fps)."""

    q_psf: float
    velocity_fps: float


@dataclass(frozen=True)
class RmsGap(Finding):
    """The turbulence-RMS gap, and the conditions where the model has no RMS (unstable)."""

    gap: float
    unstable: tuple[UnstableCondition, ...]


@dataclass(frozen=True)
class StaticIncrement(Finding):
    """A measured pitch increment between rows that differ in one setting, against the model's."""

    setting: str
    measured_deg: float
    model_deg: float
    ratio: float | None  # None where the model does not respond to the setting


@dataclass(frozen=True)
class UnitsSuspect(Finding):
    """Every channel's magnitudes about 180/π (or π/180) times the model's, or every static pitch
    reading about π/180 of it: degrees and radians mixed up."""

    ratio: float


#: The magnitudes of every channel (each its median over frequency of measured/model) within
#: this factor of 180/π (or π/180) suggest radians for degrees. No effect of the catalog comes
#: near: an actuator gain 0.94 of Table 3's gives 0.94, a flap's C_Mδ 4 times the paper's at most 4
#: and on some channels only.
UNITS_FACTOR = 1.25


def units_suspect(channels: Sequence[Channel], prediction: Prediction) -> UnitsSuspect | None:
    """The finding that the frequency responses may be per radian (or the model's π/180), if every
    channel of at least three points where the model responds says so."""
    medians = []
    for c, model_response in zip(channels, prediction.frf, strict=True):
        responds = np.isfinite(model_response) & (np.abs(model_response) > 0)
        if np.count_nonzero(responds) < 3:
            continue
        medians.append(float(np.median(np.log(c.magnitude[responds] / np.abs(model_response[responds])))))
    if not medians:
        return None
    ratio = math.exp(float(np.median(medians)))
    for factor, words in ((180 / math.pi, "180/π"), (math.pi / 180, "π/180")):
        if all(abs(m - math.log(factor)) < math.log(UNITS_FACTOR) for m in medians):
            times = f"{ratio:.3g} times" if factor > 1 else f"1/{1 / ratio:.3g} of"
            why = "per radian of command" if factor > 1 else "angles in radians where degrees are meant, or the like"
            text = (
                f"the measured frequency-response magnitudes are {times} the model's on every channel (median; "
                f"{words} = {factor:.4g}): the data may be {why}; the format is per degree of command, angles in "
                "degrees (docs/measured-data.md), and what follows takes them so"
            )
            return UnitsSuspect("frf", text, ratio)
    return None


#: Static rows whose model pitch is at least this (deg) tell the unit of the readings.
STATIC_UNITS_LEAST_DEG = 0.5


def static_units_suspect(static: StaticData, model_pitch_deg: np.ndarray) -> UnitsSuspect | None:
    """The finding that the static pitch readings may be in radians, if every row of at least three
    whose model pitch is 0.5 deg or more reads about π/180 of it (found by review: such a file was
    fitted into effects at their bounds without a word on its unit)."""
    measured = np.asarray(static.pitch_deg, dtype=float)
    use = np.isfinite(model_pitch_deg) & (np.abs(model_pitch_deg) >= STATIC_UNITS_LEAST_DEG)
    if np.count_nonzero(use) < 3:
        return None
    with np.errstate(all="ignore"):
        ratios = measured[use] / model_pitch_deg[use]
    factor = math.pi / 180
    if not np.all((ratios > 0) & (np.abs(np.log(np.abs(ratios) / factor)) < math.log(UNITS_FACTOR))):
        return None
    ratio = float(np.median(ratios))
    text = (
        f"the measured static pitch is 1/{1 / ratio:.3g} of the model's on every row where the model's is "
        f"{STATIC_UNITS_LEAST_DEG:g} deg or more (median; π/180 = 1/57.3): the readings may be in radians; the "
        "format is degrees (docs/measured-data.md), and what follows takes them so"
    )
    return UnitsSuspect("static", text, ratio)


@dataclass(frozen=True)
class Hints:
    """Starting guesses the findings suggest: a delay (s), a mode's frequency (Hz), and the lift
    and moment derivatives (1/rad) of surfaces the model gives none (surface, C_Lδ, C_Mδ)."""

    delay_s: float | None = None
    mode_frequency_hz: float | None = None
    surface_derivatives: tuple[tuple[str, float, float], ...] = ()


@dataclass(frozen=True)
class Localization:
    """The findings, in order, and the hints they give the fits."""

    findings: tuple[Finding, ...] = ()
    hints: Hints = field(default_factory=Hints)

    def to_json(self) -> list[dict]:
        return [f.to_json() for f in self.findings]


def _weighted_line(x: np.ndarray, y: np.ndarray, sigma: np.ndarray) -> tuple[float, float, float]:
    """Weighted least-squares slope, intercept and slope standard error."""
    w = 1.0 / sigma**2
    X = np.stack([np.ones_like(x), x], axis=1)
    normal = X.T @ (X * w[:, None])
    coefficients = np.linalg.solve(normal, X.T @ (w * y))
    covariance = np.linalg.inv(normal)
    return float(coefficients[1]), float(coefficients[0]), float(math.sqrt(covariance[1, 1]))


#: A mode whose outputs are below this fraction of the most visible mode's is seen by no output.
UNSEEN = 1e-8


def modal_band(model: Model, q_psf: float, velocity_fps: float) -> tuple[float, float]:
    """The lowest and highest damped frequencies (Hz) of the model's aeroelastic
    modes that the outputs see: a mode whose eigenvector the outputs (the
    accelerometers, pitch and plunge) do not see, such as a further structural
    mode at its neutral values (no coupling, no mode shape), is none of the
    modes a dataset can measure."""
    q, velocity = float(q_psf), float(velocity_fps)
    values, vectors = np.linalg.eig(model.aeroelastic_matrix(q, velocity))
    states = [model.state_names.index(name) for name in model.aeroelastic_states]
    seen = np.linalg.norm(model.matrices(q, velocity).C[:, states] @ vectors, axis=0)  # (unit eigenvectors)
    f = damped_frequencies_hz(values[seen > UNSEEN * seen.max(initial=0.0)])
    if f.size == 0:
        return (1.0, 10.0)
    return (float(f[0]), float(f[-1]))


def localize(dataset: Dataset, noise: Noise, prediction: Prediction, r: Residuals, model: Model) -> Localization:
    findings: list[Finding] = []
    hints: dict[str, float] = {}
    gaps = r.gaps()
    if dataset.channels:
        _frf(dataset, noise, prediction, r, model, gaps.frf, findings, hints)
    if dataset.static is not None:
        _static(dataset, prediction, r, gaps.static, findings, model)
    if dataset.rms is not None:
        findings.append(_rms(dataset, prediction, gaps.rms, model))
    if dataset.flutter is not None:
        f = dataset.flutter
        dq = (prediction.flutter_q_psf - f.q_psf) / f.q_psf * 100
        df = (prediction.flutter_frequency_hz - f.frequency_hz) / f.frequency_hz * 100
        found = np.isfinite(dq)
        parts = [
            f"{v:g} fps: q̄ {a:+.2f} %, frequency {b:+.2f} %"
            if ok
            else f"{v:g} fps: the model has no flutter onset between 0 and 3 times the measured {q:g} psf"
            for v, q, a, b, ok in zip(f.velocity_fps, f.q_psf, dq, df, found, strict=True)
        ]
        text = f"flutter onset (model − measured): {'; '.join(parts)}; gap {gaps.flutter:.2f}"
        q_percent = tuple(float(x) if ok else None for x, ok in zip(dq, found, strict=True))
        frequency_percent = tuple(float(x) if ok else None for x, ok in zip(df, found, strict=True))
        findings.append(FlutterOnset("flutter", text, gaps.flutter, q_percent, frequency_percent))
    return Localization(tuple(findings), Hints(**hints))


def _rms(dataset: Dataset, prediction: Prediction, gap: float, model: Model) -> RmsGap:
    """The largest RMS difference among the conditions where the model is
    stable; the conditions where it is not (no RMS: at or above its flutter) named as such."""
    r = dataset.rms
    stable = np.isfinite(prediction.rms_g)
    responds = stable & (np.where(stable, prediction.rms_g, 0.0) > 0)
    parts = [f"turbulence RMS: gap {gap:.2f}"]
    if responds.any():
        ratio = np.where(responds, prediction.rms_g, 1.0) / r.rms_g
        worst = int(np.argmax(np.where(responds, np.abs(np.log(ratio)), -1.0)))
        parts.append(
            f"the largest difference is {model.short_name(r.sensor[worst])} at {r.q_psf[worst]:g} psf, "
            f"model/measured = {ratio[worst]:.3g}"
        )
    silent = sorted({f"{q:g} psf" for q, ok, no in zip(r.q_psf, stable, responds, strict=True) if ok and not no})
    if silent:
        parts.append(f"the model's RMS is zero at {', '.join(silent)} (no aerodynamic forces at zero q̄)")
    conditions = zip(r.q_psf, r.velocity_fps, stable, strict=True)
    unstable = tuple(sorted({(float(q), float(v)) for q, v, ok in conditions if not ok}))
    if unstable:
        where = ", ".join(f"{q:g} psf at {v:g} fps" for q, v in unstable)
        parts.append(f"the model is unstable (at or above its flutter point) at {where}: it has no RMS there")
    return RmsGap("rms", "; ".join(parts), gap, tuple(UnstableCondition(q, v) for q, v in unstable))


def _channel_gaps(dataset: Dataset, r: Residuals) -> list[ChannelGap]:
    out = []
    for c, zm, zp in zip(dataset.channels, r.frf_magnitude, r.frf_phase, strict=True):
        gap = excess(np.concatenate([zm, zp]))
        out.append(ChannelGap(c.q_psf, c.velocity_fps, c.input, c.output, gap, excess(zm), excess(zp)))
    return out


def _frf(dataset, noise, prediction, r, model, gap, findings, hints) -> None:
    channels = dataset.channels
    magnitude, phase = r.frf_gaps()
    dominant = (
        "phase" if phase > 1.5 * magnitude else ("magnitude" if magnitude > 1.5 * phase else "magnitude and phase")
    )
    text = f"frequency responses: gap {gap:.2f} (magnitude {magnitude:.2f}, phase {phase:.2f}), mostly in {dominant}"
    findings.append(FrfGap("frf", text, gap, magnitude, phase))
    suspect = units_suspect(channels, prediction)
    if suspect is not None:
        findings.append(suspect)
    per_channel = _channel_gaps(dataset, r)
    if gap < MIN_FINDING_GAP:
        return
    ranked = sorted(per_channel, key=lambda g: -g.gap)
    words = model.surface_abbreviations
    top = ", ".join(
        f"{words[g.input]}→{model.short_name(g.output)} at {g.q_psf:g} psf ({g.gap:.2f})" for g in ranked[:3]
    )
    findings.append(LargestChannels("frf", f"largest on {top}", tuple(ranked[:3])))
    _shares(per_channel, findings, model)
    _phase_slope(channels, prediction, noise, phase, findings, hints)
    edges = _bands(channels, r, model, findings)
    _spectrum(channels, r, edges, findings, hints)
    _by_condition(channels, r, per_channel, findings)


def _shares(per_channel: list[ChannelGap], findings: list[Finding], model: Model) -> None:
    squared = np.array([g.gap**2 for g in per_channel])
    for attribute in ("input", "output"):
        names = sorted({getattr(g, attribute) for g in per_channel})
        if len(names) < 2:
            continue
        total = max(squared.sum(), 1e-300)
        shares = {n: squared[[getattr(g, attribute) == n for g in per_channel]].sum() / total for n in names}
        name, share = max(shares.items(), key=lambda item: item[1])
        if share > 0.7:
            text = f"concentrated on {attribute} {model.short_name(name)} ({100 * share:.0f} % of the excess)"
            findings.append(Concentrated("frf", text, attribute, name, float(share)))
        elif min(shares.values()) > 0.5 / len(names):
            listed = ", ".join(f"{model.short_name(n)} {100 * s:.0f} %" for n, s in shares.items())
            findings.append(Spread("frf", f"spread over every {attribute} ({listed})", attribute))


def _phase_slope(channels, prediction, noise, phase_gap, findings, hints) -> None:
    """A line through each channel's phase error: a delay shows as the same slope on every channel."""
    slopes, errors, explained = [], [], []
    for c, model_response, sigma in zip(channels, prediction.frf, noise.phase_rad, strict=True):
        # where the model responds (not at all to a surface without aerodynamic data: the LS)
        responds = np.abs(model_response) > 0
        if np.count_nonzero(responds) < 3:
            continue
        frequency = c.frequency_hz[responds]
        phase_error = np.degrees(np.angle(c.response[responds] / model_response[responds]))  # measured − model
        slope, intercept, error = _weighted_line(frequency, phase_error, np.degrees(sigma[responds]))
        slopes.append(slope)
        errors.append(error)
        line = intercept + slope * frequency
        total = np.sum(phase_error**2)
        explained.append(1 - np.sum((phase_error - line) ** 2) / total if total > 0 else 0.0)
    slopes, errors = np.array(slopes), np.array(errors)
    if phase_gap < MIN_FINDING_GAP or not slopes.size:
        return
    same_sign = np.mean(np.sign(slopes) == np.sign(np.median(slopes)))
    significant = np.mean(np.abs(slopes) > 3 * errors)
    if same_sign > 0.8 and significant > 0.8 and np.median(explained) > 0.5:
        lag = float(-np.median(slopes))  # deg/Hz, positive when the measured phase lags the model's
        word = "lag" if lag > 0 else "lead"
        text = (
            f"measured phase {word} on the model growing linearly with frequency on every channel "
            f"({abs(lag):.3g} deg/Hz" + (f", as a delay of {lag / 360 * 1000:.3g} ms)" if lag > 0 else ")")
        )
        findings.append(PhaseSlope("frf", text, -lag))
        if lag > 0:
            hints["delay_s"] = lag / 360.0


def mode_edges(model: Model, q_psf: float, velocity_fps: float) -> tuple[float, float]:
    """The band (Hz) around the model's own modes at a condition (those the outputs see, ``modal_band``):
    0.7 × the lowest to 1.3 × the highest."""
    low, high = modal_band(model, q_psf, velocity_fps)
    return (0.7 * low, 1.3 * high)


def _bands(channels, r, model, findings) -> tuple[float, float]:
    """The gap below, around and above the modes of the first condition; returns the band's edges (Hz)."""
    first = channels[0]
    edges = mode_edges(model, first.q_psf, first.velocity_fps)
    band_z = {"below the modes": [], "around the modes": [], "above the modes": []}
    for c, zm, zp in zip(channels, r.frf_magnitude, r.frf_phase, strict=True):
        for name, mask in (
            ("below the modes", c.frequency_hz < edges[0]),
            ("around the modes", (c.frequency_hz >= edges[0]) & (c.frequency_hz <= edges[1])),
            ("above the modes", c.frequency_hz > edges[1]),
        ):
            band_z[name].append(np.concatenate([zm[mask], zp[mask]]))
    band_gaps = {name: excess(np.concatenate(values)) for name, values in band_z.items() if np.concatenate(values).size}
    worst_band = max(band_gaps, key=band_gaps.get)
    text = (
        f"by band ({edges[0]:.2g} and {edges[1]:.2g} Hz edges): "
        + ", ".join(f"{name} {value:.2f}" for name, value in band_gaps.items())
        + f"; largest {worst_band}"
    )
    findings.append(Bands("frf", text, band_gaps))
    return edges


def binned_spectrum(frequency_hz: np.ndarray, z_squared: np.ndarray, bins: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Mean z² in ``bins`` logarithmic frequency bins: (bin centres in Hz, values; 0 where a bin is empty)."""
    edges = np.geomspace(frequency_hz.min(), frequency_hz.max() * 1.0001, bins + 1)
    index = np.digitize(frequency_hz, edges)
    sums = np.bincount(index, weights=z_squared, minlength=bins + 2)[1 : bins + 1]
    counts = np.bincount(index, minlength=bins + 2)[1 : bins + 1]
    values = np.divide(sums, counts, out=np.zeros(bins), where=counts > 0)
    return np.sqrt(edges[:-1] * edges[1:]), values


@dataclass(frozen=True)
class MisfitPattern:
    """A misfit along frequency that a further mode would explain: ``localized``
    around ``frequency_hz`` (away from the model's own modes), or ``growing``
    toward the highest measured frequency (a mode above the band)."""

    kind: str
    frequency_hz: float


def misfit_pattern(frequency_hz: np.ndarray, z_squared: np.ndarray, edges: tuple[float, float]) -> MisfitPattern | None:
    """The pattern of z² along frequency (Hz), if any: a peak of the binned
    spectrum that falls to half on both sides and stands 4 times above its
    median (and noise), outside the modes' band ``edges`` (Hz); else a top
    quarter 4 times above the lower half."""
    centers, binned = binned_spectrum(frequency_hz, z_squared)
    peak = int(np.argmax(binned))
    interior = 0 < peak < len(binned) - 1
    falls_after = interior and binned[peak + 1 :].min() < 0.5 * binned[peak]
    falls_before = interior and binned[:peak].min() < 0.5 * binned[peak]
    localized = falls_before and falls_after and binned[peak] > 4 * max(np.median(binned), 1.0)
    if localized and not (edges[0] <= centers[peak] <= edges[1]):
        return MisfitPattern("localized", float(centers[peak]))
    if binned[-3:].mean() > 4 * max(binned[: len(binned) // 2].mean(), 1.0):
        return MisfitPattern("growing", float(min(1.5 * frequency_hz.max(), 60.0)))
    return None


def _spectrum(channels, r, edges, findings, hints) -> None:
    """Growth with frequency of the misfit, and localized bumps."""
    frequency_hz = np.concatenate([c.frequency_hz for c in channels])
    pattern = misfit_pattern(frequency_hz, r.magnitude_z**2 + r.phase_z**2, edges)
    if pattern is None:
        return
    if pattern.kind == "localized":
        text = f"a localized misfit near {pattern.frequency_hz:.3g} Hz, away from the pitch and plunge modes"
        findings.append(LocalizedMisfit("frf", text, pattern.frequency_hz))
    else:
        findings.append(GrowingMisfit("frf", "misfit growing toward the highest measured frequencies"))
    hints["mode_frequency_hz"] = pattern.frequency_hz


def _by_condition(channels, r, per_channel, findings) -> None:
    """The gap at each dynamic pressure, and whether it follows q̄."""
    conditions = sorted({(g.q_psf, g.velocity_fps) for g in per_channel})
    if len(conditions) < 2:
        return
    by_q = [
        excess(
            np.concatenate(
                [
                    np.concatenate([zm, zp])
                    for c, zm, zp in zip(channels, r.frf_magnitude, r.frf_phase, strict=True)
                    if (c.q_psf, c.velocity_fps) == cond
                ]
            )
        )
        for cond in conditions
    ]
    text = ", ".join(f"{q:g} psf {v:.2f}" for (q, _), v in zip(conditions, by_q, strict=True))
    trend = q_trend([q for q, _ in conditions], by_q)
    by_condition = dict(zip([q for q, _ in conditions], by_q, strict=True))
    findings.append(ByCondition("frf", f"by condition: {text}; the gap {trend}", by_condition))


#: Gaps at the conditions within this factor of each other are about the same; a steady change
#: by more is a trend with q̄.
SAME_GAP = 1.2


def q_trend(q_psf: list[float], gaps: list[float]) -> str:
    """How the gap at each condition (ascending q̄) goes with q̄, in words: 'grows' or 'shrinks'
    where it changes steadily by more than ``SAME_GAP`` from the lowest q̄ to the highest (found
    by review: 7.36, 5.79, 4.95 read 'does not follow q̄'), 'about the same' within it."""
    floor = [max(g, 0.1) for g in gaps]
    if max(floor) < SAME_GAP * min(floor):
        return "is about the same at every q̄"
    ratio, span = floor[-1] / floor[0], f"from {q_psf[0]:g} to {q_psf[-1]:g} psf"
    if all(b >= a for a, b in itertools.pairwise(gaps)) and ratio >= SAME_GAP:
        return f"grows with q̄ ({ratio:.2g} times {span})"
    if all(b <= a for a, b in itertools.pairwise(gaps)) and ratio <= 1 / SAME_GAP:
        return f"shrinks with q̄ (to {ratio:.2g} of it {span})"
    return "does not follow q̄ steadily"


def _static(dataset, prediction, r, gap, findings, model) -> None:
    s = dataset.static
    error = r.static_deg
    found = np.isfinite(error)
    parts = [f"static pitch: gap {gap:.2f}"]
    if found.any():
        worst = int(np.argmax(np.where(found, np.abs(error), -1.0)))
        parts.append(
            f"RMS error {math.sqrt(np.mean(error[found] ** 2)):.3g} deg, largest {error[worst]:+.3g} deg "
            f"(model − measured) at {s.q_psf[worst]:g} psf, θ_T {s.theta_t_deg[worst]:g} deg"
        )
    if not found.all():
        where = ", ".join(f"{q:g}" for q in sorted(set(s.q_psf[~found].tolist())))
        parts.append(
            f"the model has no stable static equilibrium at {where} psf (at or past its static divergence): "
            "no pitch there"
        )
    findings.append(KindGap("static", "; ".join(parts), gap))
    suspect = static_units_suspect(s, prediction.static_pitch_deg)
    if suspect is not None:
        findings.append(suspect)
    # Increments between rows that differ in one setting only (at most 3 %
    # apart in q̄), as the paper compares them: from the row with the setting
    # at zero (or the lower turntable angle) to the other.
    settings = np.column_stack([s.theta_t_deg, static_deflections_deg(s, model.surface_names)])
    names = ("θ_T", *(model.surface_abbreviations[j] for j in model.surface_names))
    for i, j in itertools.combinations(range(len(s)), 2):
        if abs(s.mach[i] - s.mach[j]) > 1e-9 or abs(s.q_psf[i] - s.q_psf[j]) > 0.03 * max(s.q_psf[i], 1e-9):
            continue
        differ = np.nonzero(np.abs(settings[i] - settings[j]) > 1e-9)[0]
        if differ.size != 1 or not (found[i] and found[j]):
            continue
        k = int(differ[0])
        base, other = (i, j) if abs(settings[i, k]) <= abs(settings[j, k]) else (j, i)
        measured = float(s.pitch_deg[other] - s.pitch_deg[base])
        modeled = float(prediction.static_pitch_deg[other] - prediction.static_pitch_deg[base])
        ratio = measured / modeled if modeled != 0 else None
        step = settings[other, k] - settings[base, k]
        times = f"is {ratio:.3g} times the model's" if ratio is not None else "has no counterpart in the model"
        text = (
            f"{names[k]} static pitch increment ({step:+g} deg, {s.q_psf[base]:g} to {s.q_psf[other]:g} psf) "
            f"{times} (measured {measured:+.3g} deg, model {modeled:+.3g} deg)"
        )
        findings.append(StaticIncrement("static", text, names[k], measured, modeled, ratio))
