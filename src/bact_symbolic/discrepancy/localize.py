"""Where a model and a dataset disagree: per kind, condition, channel,
frequency band; magnitude or phase; trends with q̄ and frequency."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from bact_symbolic.discrepancy.dataset import Dataset
from bact_symbolic.discrepancy.gap import Noise, Residuals, excess
from bact_symbolic.discrepancy.predict import Prediction
from bact_symbolic.model import Model

MIN_FINDING_GAP = 0.3


@dataclass
class Localization:
    """Findings (each a dict with ``kind`` and a sentence ``finding``) and
    starting guesses for the fits they suggest (``hints``)."""

    findings: list[dict] = field(default_factory=list)
    hints: dict[str, float] = field(default_factory=dict)

    def add(self, kind: str, finding: str, **details) -> None:
        self.findings.append({"kind": kind, "finding": finding, **details})


def _weighted_line(x: np.ndarray, y: np.ndarray, sigma: np.ndarray) -> tuple[float, float, float]:
    """Weighted least-squares slope, intercept and slope standard error."""
    w = 1.0 / sigma**2
    X = np.stack([np.ones_like(x), x], axis=1)
    normal = X.T @ (X * w[:, None])
    coefficients = np.linalg.solve(normal, X.T @ (w * y))
    covariance = np.linalg.inv(normal)
    return float(coefficients[1]), float(coefficients[0]), float(math.sqrt(covariance[1, 1]))


def modal_band(model: Model, q_psf: float, velocity_fps: float) -> tuple[float, float]:
    """The damped frequencies (Hz) of the model's pitch and plunge modes."""
    eig = np.linalg.eigvals(model.aeroelastic_matrix(q_psf, velocity_fps))
    f = np.sort(np.abs(eig.imag[eig.imag > 0])) / (2 * np.pi)
    if f.size == 0:
        return (1.0, 10.0)
    return (float(f[0]), float(f[-1]))


def localize(dataset: Dataset, noise: Noise, prediction: Prediction, r: Residuals, model: Model) -> Localization:
    loc = Localization()
    gaps = r.gaps()
    if dataset.channels:
        _frf(dataset, noise, prediction, r, model, gaps, loc)
    if dataset.static is not None:
        _static(dataset, prediction, r, gaps, loc, model)
    if dataset.rms is not None:
        _rms(dataset, prediction, gaps, loc)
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
        loc.add(
            "flutter",
            f"flutter onset (model − measured): {'; '.join(parts)}; gap {gaps['flutter']:.2f}",
            gap=gaps["flutter"],
            q_percent=[float(x) if ok else None for x, ok in zip(dq, found, strict=True)],
            frequency_percent=[float(x) if ok else None for x, ok in zip(df, found, strict=True)],
        )
    return loc


def _rms(dataset, prediction, gaps, loc) -> None:
    """The largest RMS difference among the conditions where the model is
    stable; the conditions where it is not (no RMS: at or above its flutter) named as such."""
    r = dataset.rms
    stable = np.isfinite(prediction.rms_g)
    responds = stable & (np.where(stable, prediction.rms_g, 0.0) > 0)
    parts = [f"turbulence RMS: gap {gaps['rms']:.2f}"]
    if responds.any():
        ratio = np.where(responds, prediction.rms_g, 1.0) / r.rms_g
        worst = int(np.argmax(np.where(responds, np.abs(np.log(ratio)), -1.0)))
        parts.append(
            f"the largest difference is {r.sensor[worst].upper()} at {r.q_psf[worst]:g} psf, "
            f"model/measured = {ratio[worst]:.3g}"
        )
    silent = sorted({f"{q:g} psf" for q, ok, no in zip(r.q_psf, stable, responds, strict=True) if ok and not no})
    if silent:
        parts.append(f"the model's RMS is zero at {', '.join(silent)} (no aerodynamic forces at zero q̄)")
    conditions = zip(r.q_psf, r.velocity_fps, stable, strict=True)
    unstable = sorted({(float(q), float(v)) for q, v, ok in conditions if not ok})
    if unstable:
        where = ", ".join(f"{q:g} psf at {v:g} fps" for q, v in unstable)
        parts.append(f"the model is unstable (at or above its flutter point) at {where}: it has no RMS there")
    loc.add("rms", "; ".join(parts), gap=gaps["rms"], unstable=[{"q_psf": q, "velocity_fps": v} for q, v in unstable])


def _frf(dataset, noise, prediction, r, model, gaps, loc) -> None:
    channels = dataset.channels
    split = r.frf_gaps()
    dominant = (
        "phase"
        if split["phase"] > 1.5 * split["magnitude"]
        else ("magnitude" if split["magnitude"] > 1.5 * split["phase"] else "magnitude and phase")
    )
    loc.add(
        "frf",
        f"frequency responses: gap {gaps['frf']:.2f} (magnitude {split['magnitude']:.2f}, "
        f"phase {split['phase']:.2f}), mostly in {dominant}",
        gap=gaps["frf"],
        **split,
    )
    per_channel = []
    for c, zm, zp in zip(channels, r.frf_magnitude, r.frf_phase, strict=True):
        per_channel.append(
            {
                "q_psf": c.q_psf,
                "velocity_fps": c.velocity_fps,
                "input": c.input,
                "output": c.output,
                "gap": excess(np.concatenate([zm, zp])),
                "magnitude": excess(zm),
                "phase": excess(zp),
            }
        )
    if gaps["frf"] < MIN_FINDING_GAP:
        return
    ranked = sorted(per_channel, key=lambda g: -g["gap"])
    words = model.surface_abbreviations
    top = ", ".join(
        f"{words[g['input']]}→{g['output'].upper()} at {g['q_psf']:g} psf ({g['gap']:.2f})" for g in ranked[:3]
    )
    loc.add("frf", f"largest on {top}", channels=ranked[:3])
    squared = np.array([g["gap"] ** 2 for g in per_channel])
    for attribute in ("input", "output"):
        names = sorted({g[attribute] for g in per_channel})
        if len(names) > 1:
            shares = {
                n: squared[[g[attribute] == n for g in per_channel]].sum() / max(squared.sum(), 1e-300) for n in names
            }
            name, share = max(shares.items(), key=lambda item: item[1])
            if share > 0.7:
                loc.add(
                    "frf",
                    f"concentrated on {attribute} {name.upper()} ({100 * share:.0f} % of the excess)",
                    attribute=attribute,
                    name=name,
                    share=share,
                )
            elif min(shares.values()) > 0.5 / len(names):
                loc.add(
                    "frf",
                    f"spread over every {attribute} ("
                    + ", ".join(f"{n.upper()} {100 * s:.0f} %" for n, s in shares.items())
                    + ")",
                    attribute=attribute,
                )

    # Phase trend with frequency: a line through each channel's phase error.
    slopes, errors = [], []
    explained = []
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
    if slopes.size and split["phase"] >= MIN_FINDING_GAP:
        same_sign = np.mean(np.sign(slopes) == np.sign(np.median(slopes)))
        significant = np.mean(np.abs(slopes) > 3 * errors)
        if same_sign > 0.8 and significant > 0.8 and np.median(explained) > 0.5:
            lag = -np.median(slopes)  # deg/Hz, positive when the measured phase lags the model's
            word = "lag" if lag > 0 else "lead"
            finding = (
                f"measured phase {word} on the model growing linearly with frequency on every channel "
                f"({abs(lag):.3g} deg/Hz" + (f", as a delay of {lag / 360 * 1000:.3g} ms)" if lag > 0 else ")")
            )
            loc.add("frf", finding, slope_deg_per_hz=-lag)
            if lag > 0:
                loc.hints["delay_s"] = lag / 360.0

    # Frequency bands around the pitch and plunge modes of the first condition.
    first = channels[0]
    low, high = modal_band(model, first.q_psf, first.velocity_fps)
    edges = (0.7 * low, 1.3 * high)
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
    loc.add(
        "frf",
        f"by band ({edges[0]:.2g} and {edges[1]:.2g} Hz edges): "
        + ", ".join(f"{name} {value:.2f}" for name, value in band_gaps.items())
        + f"; largest {worst_band}",
        bands=band_gaps,
    )

    # Growth with frequency of the magnitude error; localized bumps.
    spectrum_f = np.concatenate([c.frequency_hz for c in channels])
    spectrum_z = np.concatenate([zm**2 + zp**2 for zm, zp in zip(r.frf_magnitude, r.frf_phase, strict=True)])
    order = np.argsort(spectrum_f)
    bins = np.geomspace(spectrum_f.min(), spectrum_f.max() * 1.0001, 25)
    index = np.digitize(spectrum_f[order], bins)
    binned = np.array(
        [spectrum_z[order][index == k].mean() if np.any(index == k) else 0.0 for k in range(1, len(bins))]
    )
    centers = np.sqrt(bins[:-1] * bins[1:])
    peak = int(np.argmax(binned))
    interior = 0 < peak < len(binned) - 1
    falls_after = interior and binned[peak + 1 :].min() < 0.5 * binned[peak]
    falls_before = interior and binned[:peak].min() < 0.5 * binned[peak]
    localized = falls_before and falls_after and binned[peak] > 4 * max(np.median(binned), 1.0)
    if localized and not (edges[0] <= centers[peak] <= edges[1]):
        loc.add(
            "frf",
            f"a localized misfit near {centers[peak]:.3g} Hz, away from the pitch and plunge modes",
            frequency_hz=float(centers[peak]),
        )
        loc.hints["mode_frequency_hz"] = float(centers[peak])
    elif binned[-3:].mean() > 4 * max(binned[: len(binned) // 2].mean(), 1.0):
        loc.add("frf", "misfit growing toward the highest measured frequencies")
        loc.hints["mode_frequency_hz"] = float(min(1.5 * spectrum_f.max(), 60.0))

    # Trend with dynamic pressure.
    conditions = sorted({(g["q_psf"], g["velocity_fps"]) for g in per_channel})
    if len(conditions) > 1:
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
        increasing = all(b >= a for a, b in itertools.pairwise(by_q)) and by_q[-1] > 1.5 * max(by_q[0], 0.1)
        decreasing = all(b <= a for a, b in itertools.pairwise(by_q)) and by_q[0] > 1.5 * max(by_q[-1], 0.1)
        trend = "grows with q̄" if increasing else ("shrinks with q̄" if decreasing else "does not follow q̄")
        loc.add(
            "frf",
            f"by condition: {text}; the gap {trend}",
            by_condition=dict(zip([q for q, _ in conditions], by_q, strict=True)),
        )


def _static(dataset, prediction, r, gaps, loc, model) -> None:
    from bact_symbolic.discrepancy.predict import static_deflections_deg

    s = dataset.static
    error = r.static_deg
    worst = int(np.argmax(np.abs(error)))
    loc.add(
        "static",
        f"static pitch: gap {gaps['static']:.2f}; RMS error {math.sqrt(np.mean(error**2)):.3g} deg, largest "
        f"{error[worst]:+.3g} deg (model − measured) at {s.q_psf[worst]:g} psf, θ_T {s.theta_t_deg[worst]:g} deg",
        gap=gaps["static"],
    )
    # Increments between rows that differ in one setting only (at most 3 %
    # apart in q̄), as the paper compares them: from the row with the setting
    # at zero (or the lower turntable angle) to the other.
    settings = np.column_stack([s.theta_t_deg, static_deflections_deg(s, model.surface_names)])
    names = ("θ_T", *(model.surface_abbreviations[j] for j in model.surface_names))
    for i, j in itertools.combinations(range(len(s)), 2):
        if abs(s.mach[i] - s.mach[j]) > 1e-9 or abs(s.q_psf[i] - s.q_psf[j]) > 0.03 * max(s.q_psf[i], 1e-9):
            continue
        differ = np.nonzero(np.abs(settings[i] - settings[j]) > 1e-9)[0]
        if differ.size != 1:
            continue
        k = int(differ[0])
        base, other = (i, j) if abs(settings[i, k]) <= abs(settings[j, k]) else (j, i)
        measured = s.pitch_deg[other] - s.pitch_deg[base]
        modeled = prediction.static_pitch_deg[other] - prediction.static_pitch_deg[base]
        ratio = float(measured / modeled) if modeled != 0 else None
        step = settings[other, k] - settings[base, k]
        times = f"is {ratio:.3g} times the model's" if ratio is not None else "has no counterpart in the model"
        loc.add(
            "static",
            f"{names[k]} static pitch increment ({step:+g} deg, {s.q_psf[base]:g} to {s.q_psf[other]:g} psf) "
            f"{times} (measured {measured:+.3g} deg, model {modeled:+.3g} deg)",
            setting=names[k],
            measured_deg=float(measured),
            model_deg=float(modeled),
            ratio=ratio,
        )
