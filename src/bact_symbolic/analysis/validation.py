"""Every number of the paper's validation section next to ours: the flutter
point, Table 6 and its increments, Table 7 and its ratio, and the 125 psf
frequency-response peaks. The paper's values live in ``analysis.paper``."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from bact_symbolic.analysis import paper
from bact_symbolic.analysis.turbulence import CONVENTION, FEEDTHROUGH_NOTE, READING
from bact_symbolic.model import Model

TABLE7_METHOD = f"{READING}; {CONVENTION}; {FEEDTHROUGH_NOTE}"


@dataclass(frozen=True)
class ValidationRow:
    """One validation number. ``difference`` = ours − paper (None where the
    paper gives no number); ``tolerance``, where set, bounds |difference|."""

    key: str
    group: str
    quantity: str
    paper: float | None
    ours: float | None
    difference: float | None
    unit: str
    note: str = ""
    experiment: float | None = None
    tolerance: float | None = None

    @property
    def within_tolerance(self) -> bool | None:
        if self.tolerance is None or self.difference is None:
            return None
        return abs(self.difference) <= self.tolerance

    def as_dict(self) -> dict:
        return asdict(self) | {"within_tolerance": self.within_tolerance}


def _row(key, group, quantity, paper_value, ours, unit, **extra) -> ValidationRow:
    ours = None if ours is None or not math.isfinite(ours) else float(ours)
    difference = None if paper_value is None or ours is None else ours - paper_value
    return ValidationRow(key, group, quantity, paper_value, ours, difference, unit, **extra)


def _lacking(model: Model, surfaces=(), outputs=()) -> str:
    """A note naming what of the paper's setup the model lacks ('' if nothing)."""
    missing = [s for s in surfaces if s not in model.surface_names]
    missing += [o for o in outputs if o not in model.output_names]
    return f"not computed: this model has no {', '.join(missing)}" if missing else ""


def flutter_rows(model: Model) -> list[ValidationRow]:
    from bact_symbolic.analysis.flutter import flutter_point
    from bact_symbolic.analysis.modes import mode_label

    target = paper.FLUTTER
    point = flutter_point(model, target.velocity_fps)
    where = f"{target.velocity_fps:g} fps, Mach {target.mach:g}"
    note = f"{point.kind} of the {mode_label(point.mode)}; ISAC {target.isac_q_psf[0]:g}-{target.isac_q_psf[1]:g} psf"
    if point.kind not in ("flutter", "divergence"):  # none up to q_max, or a mass singularity: no number
        note = (
            f"no flutter point: {point.kind} at {point.q_psf:g} psf"
            if point.kind == "mass-singularity"
            else f"no flutter point up to {point.q_max_psf:g} psf"
        )
        point = replace(point, q_psf=math.nan, frequency_hz=math.nan)
    tolerance = paper.FLUTTER_RELATIVE_TOLERANCE
    return [
        _row(
            "flutter.q_psf",
            "flutter",
            f"flutter q ({where})",
            target.q_psf,
            point.q_psf,
            "psf",
            note=note,
            experiment=target.experiment_q_psf,
            tolerance=tolerance * target.q_psf,
        ),
        _row(
            "flutter.frequency_hz",
            "flutter",
            f"flutter frequency ({where})",
            target.frequency_hz,
            point.frequency_hz,
            "Hz",
            note=f"ISAC about {target.isac_frequency_hz:g} Hz",
            experiment=target.experiment_frequency_hz,
            tolerance=tolerance * target.frequency_hz,
        ),
    ]


def table6_pitch(model: Model) -> np.ndarray:
    """Our θ_T + θ_0 (deg) at each Table 6 condition, gravity included (NaN
    where the model lacks a surface the row deflects)."""
    from bact_symbolic.analysis.equilibrium import static_equilibrium

    rows = paper.TABLE6
    usable = [all(v == 0 or s in model.surface_names for s, v in r.deflections_deg.items()) for r in rows]
    names = [s for s in rows[0].deflections_deg if s in model.surface_names]
    result = static_equilibrium(
        model,
        q_psf=[r.q_psf for r in rows],
        theta_t_deg=[r.theta_t_deg for r in rows],
        deflections_deg={s: [r.deflections_deg[s] for r in rows] for s in names},
        mach=[r.mach for r in rows],
    )
    return np.where(usable, np.asarray(result.pitch_deg), np.nan)


def table6_rows(model: Model) -> list[ValidationRow]:
    from bact_symbolic.analysis.equilibrium import NoStaticEquilibrium

    try:
        pitch, refused = table6_pitch(model), ""
    except NoStaticEquilibrium as error:  # (a --set past static divergence: the rows say so, the rest is made)
        pitch, refused = (
            np.full(len(paper.TABLE6), np.nan),
            "no static equilibrium: " + str(error).removeprefix("q_psf: "),
        )
    result = []
    for i, (r, ours) in enumerate(zip(paper.TABLE6, pitch, strict=True)):
        condition = (
            f"M {r.mach:.2f}, q {r.q_psf:g} psf, theta_T {r.theta_t_deg:g}, "
            f"TE {r.delta_te_deg:g}, US {r.delta_us_deg:g} deg"
        )
        note = "model has no Mach dependence (Mach 0.77 data)" if r.mach != paper.MACH else ""
        if not np.isfinite(ours):
            ours, note = None, refused or _lacking(model, [s for s, v in r.deflections_deg.items() if v])
        result.append(
            _row(
                f"table6.row{i + 1}",
                "table6",
                f"Table 6 pitch: {condition}",
                r.pitch_model_deg,
                ours,
                "deg",
                note=note,
                experiment=r.pitch_experiment_deg,
                tolerance=paper.TABLE6_TOLERANCE_DEG,
            )
        )
    for inc in paper.TABLE6_INCREMENTS:
        ours = pitch[inc.baseline] - pitch[inc.changed]
        ours = ours if np.isfinite(ours) else None
        quantity = f"Table 6 increment {inc.label} (row {inc.baseline + 1} - row {inc.changed + 1})"
        result.append(
            _row(
                f"table6.increment_{inc.name}",
                "table6-increment",
                quantity,
                inc.model_deg,
                ours,
                "deg",
                experiment=inc.experiment_deg,
            )
        )
    return result


def table7_rows(model: Model) -> list[ValidationRow]:
    from bact_symbolic.analysis.flutter import flutter_point
    from bact_symbolic.analysis.turbulence import rms_response

    lacking = _lacking(model, outputs=[paper.TABLE7_SENSOR])
    if lacking:
        return [_row("table7", "table7", "Table 7 RMS", None, None, "g", note=lacking)]
    point = flutter_point(model, paper.TABLE7_VELOCITY_FPS)
    computed = point.kind in ("flutter", "divergence")
    values = []
    result = []
    for row in paper.TABLE7:
        label, rms = f"Table 7 RMS TEI at {row.q_over_qf:.2f} q_f", None
        note = f"not computed: no flutter point at {paper.TABLE7_VELOCITY_FPS:g} fps ({point.kind})"
        if computed:
            q = row.q_over_qf * point.q_psf
            rms = rms_response(
                model, q, paper.TABLE7_VELOCITY_FPS, paper.TABLE7_REFERENCE_SPEED_FPS, sensors=paper.TABLE7_SENSOR
            )[paper.TABLE7_SENSOR]
            values.append(rms)
            label += f" ({q:.1f} psf, {paper.TABLE7_VELOCITY_FPS:g} fps)"
            note = "known exception: no reading of Eq 24 reproduces both rows; not tuned. " + TABLE7_METHOD
        result.append(
            _row(
                f"table7.q{round(row.q_over_qf * 100)}",
                "table7",
                label,
                row.model_g,
                rms,
                "g",
                experiment=row.experiment_g,
                note=note,
            )
        )
    if not computed:
        return result
    experiment_ratio = paper.TABLE7[1].experiment_g / paper.TABLE7[0].experiment_g
    result.append(
        _row(
            "table7.ratio",
            "table7",
            "Table 7 ratio RMS(0.90 q_f) / RMS(0.75 q_f)",
            paper.TABLE7_MODEL_RATIO,
            values[1] / values[0],
            "-",
            experiment=experiment_ratio,
            note="set by the distance to flutter, not by the spectrum level",
        )
    )
    return result


def _nearest_peak(peaks, frequency_hz):
    return min(peaks, key=lambda p: abs(p.frequency_hz - frequency_hz))


def frequency_response_rows(model: Model) -> list[ValidationRow]:
    from bact_symbolic.analysis.frequency import response_peaks

    t = paper.FREQUENCY_RESPONSE
    lacking = _lacking(model, outputs=[t.output])
    if lacking:
        return [_row("frf", "frf", "frequency-response peaks (Figs 6-7)", None, None, "Hz", note=lacking)]
    result = []
    for surface in t.inputs:
        lacking = _lacking(model, [surface])
        if lacking:  # (a model without this surface: the others' peaks are still computed)
            name = f"frf.{surface}.peak_frequency_hz"
            result.append(
                _row(name, "frf", f"{t.output.upper()}/{surface.upper()} peak", None, None, "Hz", note=lacking)
            )
            continue
        peaks = response_peaks(model, t.q_psf, t.velocity_fps, surface, t.output, 0.0, t.f_max_hz)
        near = _nearest_peak(peaks, t.peak_frequency_hz)
        largest = max(peaks, key=lambda p: p.magnitude)
        name = f"{t.output.upper()}/{surface.upper()} at {t.q_psf:g} psf, {t.velocity_fps:g} fps"
        others = ", ".join(f"{p.frequency_hz:.2f} Hz: {p.magnitude:.3g} g/deg" for p in peaks)
        result += [
            _row(
                f"frf.{surface}.peak_frequency_hz",
                "frf",
                f"{name}: peak near 3.5 Hz, frequency",
                t.peak_frequency_hz,
                near.frequency_hz,
                "Hz",
                note=f"paper: 'peak near 3.5 hertz'; peaks {others}",
            ),
            _row(
                f"frf.{surface}.peak_magnitude",
                "frf",
                f"{name}: peak near 3.5 Hz, magnitude",
                None,
                near.magnitude,
                "g/deg",
                note="paper gives the figure only",
            ),
            _row(
                f"frf.{surface}.largest_peak_frequency_hz",
                "frf",
                f"{name}: largest peak 0-12 Hz, frequency",
                None,
                largest.frequency_hz,
                "Hz",
            ),
            _row(
                f"frf.{surface}.largest_peak_magnitude",
                "frf",
                f"{name}: largest peak 0-12 Hz, magnitude",
                None,
                largest.magnitude,
                "g/deg",
            ),
        ]
    return result


def validation_rows(model: Model) -> list[ValidationRow]:
    """All validation rows: flutter, Table 6 (+ increments), Table 7 (+ ratio), FRF peaks."""
    return flutter_rows(model) + table6_rows(model) + table7_rows(model) + frequency_response_rows(model)


def _number(value: float | None, digits: int = 4) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.{digits}g}"


def format_table(rows: list[ValidationRow]) -> str:
    """A plain-text table of the rows (for a terminal), notes below."""
    header = ("quantity", "experiment", "paper", "ours", "difference", "unit", "ok")
    body = []
    for r in rows:
        ok = {None: "", True: "yes", False: "NO"}[r.within_tolerance]
        body.append(
            (
                r.quantity,
                _number(r.experiment),
                _number(r.paper),
                _number(r.ours, 5),
                _number(r.difference, 3),
                r.unit,
                ok,
            )
        )
    widths = [max(len(line[i]) for line in (header, *body)) for i in range(len(header))]

    def line(cells):
        return "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        )

    lines = [line(header), "  ".join("-" * w for w in widths), *(line(b) for b in body)]
    notes = [f"  {r.key}: {r.note}" for r in rows if r.note]
    if notes:
        lines += ["", "notes:", *notes]
    return "\n".join(lines)
