"""What `bact discrepancy --out DIR` writes besides the model: overlay plots
(measured, paper's model, augmented model), a residual map over frequency
and channel, and a short markdown summary."""

from __future__ import annotations

import math
import os
import textwrap
from collections.abc import Callable
from concurrent.futures import BrokenExecutor, Executor, Future
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bact_symbolic.analysis.plots import _style, current_footnote, footnote, save
from bact_symbolic.analysis.signals import per_degree
from bact_symbolic.discrepancy.effects import value_with_sigma
from bact_symbolic.discrepancy.predict import Predictor, static_deflections_deg
from bact_symbolic.discrepancy.workflow import is_paper_model

if TYPE_CHECKING:
    from bact_symbolic.discrepancy.dataset import Channel
    from bact_symbolic.discrepancy.workflow import Result
    from bact_symbolic.model import Model


def _figure(rows: int, cols: int, width: float, height: float):
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), layout="constrained")
    return figure, figure.subplots(rows, cols, squeeze=False)


def baseline_label(model: Model) -> str:
    """What the fits start from, as the figures and the summary name it: "paper's model",
    else "starting model" (found by review: a refit of a fitted model's folder was called the
    paper's model)."""
    return "paper's model" if is_paper_model(model) else "starting model"


@dataclass(frozen=True)
class FrfPanel:
    """One channel's pair of axes in an FRF figure: its grid cell (magnitude
    row, column), title and unit, the measured points and the two models'
    curves (Hz; per degree; phases in deg, each on the branch it is drawn on)."""

    row: int
    col: int
    title: str
    unit: str
    frequency_hz: np.ndarray
    magnitude: np.ndarray
    phase_deg: np.ndarray
    curve_hz: np.ndarray
    base_magnitude: np.ndarray
    base_phase_deg: np.ndarray
    augmented_magnitude: np.ndarray
    augmented_phase_deg: np.ndarray


@dataclass(frozen=True)
class FrfFigure:
    """One condition's FRF figure as plain data (``draw_frf`` draws it, in a
    worker process where there is one): where to save it, its grid of
    rows × columns, panels, legend labels (measured, baseline, augmented),
    title and the command line's footnote (``plots.footnote``)."""

    stem: Path
    rows: int
    cols: int
    panels: tuple[FrfPanel, ...]
    labels: tuple[str, str, str]
    title: str
    footnote: str | None


def frf_figures(result: Result, folder: Path) -> list[FrfFigure]:
    """One figure per condition: magnitude and phase of every channel."""
    dataset = result.dataset
    conditions = sorted({(c.q_psf, c.velocity_fps) for c in dataset.channels})
    model = result.baseline.model
    start = baseline_label(model)
    label = result.final.key if result.selected else start
    words = model.surface_abbreviations
    figures = []
    for q, velocity in conditions:
        members = [c for c in dataset.channels if (c.q_psf, c.velocity_fps) == (q, velocity)]
        inputs = sorted({c.input for c in members}, key=model.surface_names.index)
        outputs = sorted({c.output for c in members})
        panels = []
        for c in members:
            # the models as curves, on the measured frequencies and a fine grid between them (found by
            # review: drawn on a 0.5 Hz grid alone, a curve dipped between two peaks where the model does not)
            f = _curve_grid(c.frequency_hz)
            base_curve = _curve(result.baseline.model, c, f)
            augmented_curve = _curve(result.final.model, c, f)
            # every curve on the paper model's branch (noise-free, from the principal value at the
            # first frequency): the data unwrapped from a first point near ±180 deg moved a panel a turn
            base_phase = np.degrees(np.unwrap(np.angle(base_curve)))
            measured_phase = np.degrees(np.unwrap(np.radians(c.phase_deg)))
            measured_phase = _beside(measured_phase, np.interp(c.frequency_hz, f, base_phase))
            augmented_phase = np.degrees(np.unwrap(np.angle(augmented_curve)))
            augmented_phase = _beside(augmented_phase, np.interp(f, c.frequency_hz, measured_phase))
            panels.append(
                FrfPanel(
                    row=2 * outputs.index(c.output),
                    col=inputs.index(c.input),
                    title=f"{words[c.input]} → {model.short_name(c.output)}",
                    unit=per_degree(model.output_units[c.output])[0],
                    frequency_hz=c.frequency_hz,
                    magnitude=c.magnitude,
                    phase_deg=measured_phase,
                    curve_hz=f,
                    base_magnitude=np.abs(base_curve),
                    base_phase_deg=base_phase,
                    augmented_magnitude=np.abs(augmented_curve),
                    augmented_phase_deg=augmented_phase,
                )
            )
        figures.append(
            FrfFigure(
                stem=folder / f"frf_{q:g}psf_{velocity:g}fps",
                rows=2 * len(outputs),
                cols=len(inputs),
                panels=tuple(panels),
                labels=("measured", start, label),
                title=f"{dataset.name}: {q:g} psf, {velocity:g} fps",
                footnote=current_footnote(),
            )
        )
    return figures


def draw_frf(spec: FrfFigure) -> tuple[Path, Path]:
    """Draw and save an FRF figure (``plots.save``): its PNG and PDF paths."""
    with footnote(spec.footnote), _style():
        figure, axes = _figure(spec.rows, spec.cols, 3.4 * spec.cols, 1.6 * spec.rows)
        measured, start, label = spec.labels
        for p in spec.panels:
            magnitude, phase = axes[p.row, p.col], axes[p.row + 1, p.col]
            magnitude.semilogy(p.frequency_hz, p.magnitude, ".", ms=2, color="0.4", label=measured)
            magnitude.semilogy(p.curve_hz, p.base_magnitude, "-", lw=1, color="tab:blue", label=start)
            magnitude.semilogy(p.curve_hz, p.augmented_magnitude, "--", lw=1, color="tab:red", label=label)
            phase.plot(p.frequency_hz, p.phase_deg, ".", ms=2, color="0.4")
            phase.plot(p.curve_hz, p.base_phase_deg, "-", lw=1, color="tab:blue")
            phase.plot(p.curve_hz, p.augmented_phase_deg, "--", lw=1, color="tab:red")
            magnitude.set_title(p.title, fontsize=8)
            magnitude.set_ylabel(f"|G| ({p.unit})")
            phase.set_ylabel("phase (deg)")
            phase.set_xlabel("frequency (Hz)")
        used = {(p.row, p.col) for p in spec.panels}
        for row in range(0, spec.rows, 2):  # (found by review: an empty pair of axes, 0-1 ticks)
            for col in range(spec.cols):
                if (row, col) not in used:
                    axes[row, col].set_visible(False)
                    axes[row + 1, col].set_visible(False)
        # below the grid, not inside one small axes: a long effect label would squeeze the layout to nothing;
        # one column of labels where the figure is one column wide (found by review: cut at the right)
        first = spec.panels[0]  # (the first axes with data: a grid cell without a channel has nothing to label)
        handles, labels = axes[first.row, first.col].get_legend_handles_labels()
        labels = [textwrap.fill(text, 50) for text in labels]
        figure.legend(handles, labels, loc="outside lower center", ncols=min(3, spec.cols))
        figure.suptitle(spec.title)
        return save(figure, spec.stem)


#: Points of a model's curve in an FRF figure, evenly spaced over the channel's range (besides its own).
CURVE_POINTS = 400


def _curve_grid(frequency_hz: np.ndarray) -> np.ndarray:
    """A channel's frequencies (Hz) and ``CURVE_POINTS`` more, evenly spaced over their range, sorted."""
    return np.union1d(frequency_hz, np.linspace(frequency_hz.min(), frequency_hz.max(), CURVE_POINTS))


def _curve(model: Model, channel: Channel, frequency_hz: np.ndarray) -> np.ndarray:
    """The model's complex response per degree of command for the channel's condition, input and
    output at ``frequency_hz`` (as ``Predictor.frf`` has it at the channel's own frequencies)."""
    from bact_symbolic.analysis.frequency import frequency_response

    response = frequency_response(
        model, channel.q_psf, channel.velocity_fps, frequency_hz, channel.input, channel.output
    )
    return response.response[:, 0, 0]


def _beside(phase_deg: np.ndarray, reference_deg: np.ndarray) -> np.ndarray:
    """An unwrapped phase (deg) shifted by the whole turns that put it nearest ``reference_deg``
    (each curve unwraps from its own first point: a fit drawn 360° from the data it fits
    looked far off, found by review)."""
    return phase_deg + 360 * np.round(np.median(reference_deg - phase_deg) / 360)


def residual_map(result: Result, folder: Path) -> list[Path]:
    """Normalized residual |z| (magnitude and phase combined) over frequency
    and channel, before and after adding the effect(s)."""
    dataset = result.dataset
    channels = dataset.channels
    grid = np.unique(np.concatenate([c.frequency_hz for c in channels]))
    words = result.baseline.model.surface_abbreviations
    short = result.baseline.model.short_name
    labels = [f"{words[c.input]}→{short(c.output)} {c.q_psf:g}" for c in channels]
    with _style():
        # at least 3.2 in: with few channels a shorter figure leaves the axes no room (constrained layout)
        figure, axes = _figure(1, 2, 10.0, max(0.25 * len(channels) + 1.8, 3.2))
        image = None
        for ax, fit, title in (
            (axes[0, 0], result.baseline, baseline_label(result.baseline.model)),
            (axes[0, 1], result.final, "augmented"),
        ):
            values = np.full((len(channels), grid.size), np.nan)
            for k, (c, zm, zp) in enumerate(
                zip(channels, fit.residuals.frf_magnitude, fit.residuals.frf_phase, strict=True)
            ):
                values[k, np.searchsorted(grid, c.frequency_hz)] = np.sqrt((zm**2 + zp**2) / 2)
            # (rasterized in the PDF: thousands of cells as vectors took 1.5 s and 0.5 MB, as an image 0.3 s)
            image = ax.pcolormesh(
                grid,
                np.arange(len(channels)),
                values,
                shading="nearest",
                vmin=0,
                vmax=6,
                cmap="magma_r",
                rasterized=True,
            )
            ax.set_xscale("log")
            ax.set_yticks(range(len(channels)), labels if ax is axes[0, 0] else [""] * len(channels), fontsize=6)
            ax.set_xlabel("frequency (Hz)")
            ax.set_title(f"{title}: gap {fit.gaps.frf or 0.0:.2f}")
        figure.colorbar(image, ax=axes[0, :], label="normalized residual |z| (noise units)")
        return list(save(figure, folder / "residual_map"))


def static_plot(result: Result, predictor: Predictor, folder: Path) -> list[Path]:
    s = result.dataset.static
    base = predictor.static(result.baseline.model)
    augmented = predictor.static(result.final.model)
    rows = np.arange(len(s))
    model = result.baseline.model
    deflections = static_deflections_deg(s, model.surface_names)
    shown = [k for k in range(deflections.shape[1]) if np.any(deflections[:, k] != 0)]
    words = [model.surface_abbreviations[model.surface_names[k]] for k in shown]
    labels = [
        f"{q:g} psf\n$\\theta_T$ {t:g}\n" + " ".join(f"{w} {d[k]:g}" for w, k in zip(words, shown, strict=True))
        for q, t, d in zip(s.q_psf, s.theta_t_deg, deflections, strict=True)
    ]
    with _style():
        figure, axes = _figure(1, 1, 7.0, 3.6)
        ax = axes[0, 0]
        # model − measured, as the findings give it (found by review: the figure had the opposite sign)
        ax.plot(rows, base - s.pitch_deg, "s", color="tab:blue", label=baseline_label(model))
        ax.plot(rows, augmented - s.pitch_deg, "o", color="tab:red", label="augmented")
        ax.axhline(0, color="0.3", lw=0.8)
        ax.set_xticks(rows, labels, fontsize=8)
        ax.set_ylabel("model − measured pitch (deg)")
        ax.legend(loc="best")
        ax.set_title(f"{result.dataset.name}: static pitch ($\\theta_T + \\theta$)")
        return list(save(figure, folder / "static"))


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}" if math.isfinite(value) else "–"
    return str(value)


def _with_sigma(value, sigma) -> str:
    """A fitted value and its σ (``effects.value_with_sigma``), "–" for what is not a number."""
    if isinstance(value, float) and isinstance(sigma, float) and math.isfinite(value) and math.isfinite(sigma):
        return value_with_sigma(value, sigma)
    return f"{_fmt(value)} ± {_fmt(sigma)}"


def summary(result: Result, files: bool = True) -> str:
    """The analysis as Markdown (``summary.md``); ``files``: end with what the output folder holds."""
    data = result.to_json()
    lines = [f"# Discrepancy analysis: {result.dataset.name}", ""]
    if result.dataset.description:
        lines += [result.dataset.description, ""]
    # each step's effect with its variant (two variants of one effect are two effects)
    named = ", ".join(f"`{step['effect']}`" for step in data["selection"]["steps"]) or f"`{data['effect']}`"
    lines += [f"**Effect{'s' if len(data['effects']) > 1 else ''}:** {named}. {data['description']}", ""]
    lines += ["| gap (noise units) | before | after |", "|---|---|---|"]
    for kind in data["gaps_before"]:
        lines.append(f"| {kind} | {data['gaps_before'][kind]:.3f} | {data['gaps_after'].get(kind, float('nan')):.3f} |")
    before, after = data["gap_before"], data["gap_after"]
    if before > 0:
        lines += [
            "",
            f"The effect(s) remove {100 * (before - after) / before:.0f} % of the total gap "
            f"({100 * (1 - (after / before) ** 2):.0f} % of its square).",
        ]
    lines += ["", "## Effects selected", ""]
    if not data["effects"]:
        lines.append("None.")
    for k, effect in enumerate(data["effects"], start=1):
        parameters = ", ".join(
            f"{name} = {_fmt(value)}"
            if name not in effect["uncertainties"]
            else f"{name} = {_with_sigma(value, effect['uncertainties'][name])}"
            for name, value in effect["parameters"].items()
        )
        lines.append(
            f"{k}. `{effect['effect']}` ({parameters}); evidence {effect['evidence']:.1f}; "
            f"total gap after: {effect['gap_after']:.3f}."
        )
    if data["correlations"]:
        lines += ["", "Correlation between the fitted parameters of the effects chosen together:", ""]
        lines += [f"- {c['first']} and {c['second']}: {c['correlation']:+.2f}" for c in data["correlations"]]
    lines += ["", f"## Where the {baseline_label(result.baseline.model)} and the data disagree", ""]
    lines += [f"- {finding['finding']}" for finding in data["where"]]
    lines += [
        "",
        "## Ranking of the catalog (score = BIC improvement over `none`)",
        "",
        f"Selection: {data['selection']['criterion']}, an effect is added while {data['selection']['evidence']}.",
        "",
        "| effect | variant | gap after | score | note |",
        "|---|---|---|---|---|",
    ]
    for row in data["ranking"]:
        variant = ", ".join(f"{k}={v}" for k, v in row["variant"].items())
        note = f"refused: {row['refused']}" if row.get("refused") else ""
        lines.append(f"| {row['effect']} | {variant} | {row['gap_after']:.3f} | {row['score']:.1f} | {note} |")
    lines += ["", "## Noise", ""] + [f"- {kind}: {how}" for kind, how in data["noise"].get("sources", {}).items()]
    if files:
        lines += [
            "",
            "Files: `model/` (the augmented model folder, generated from the derivation, with its fitted values in "
            "`model/parameters.toml`: `bact frf --model model` analyses it), `result.json`, and the figures.",
        ]
    return "\n".join([*lines, ""])


def write(result: Result, out: Path, predictor: Predictor, executor: Executor | None = None) -> list[Path]:
    """The figures and ``summary.md`` into folder ``out``. The FRF figures
    (about 2 s each, of 16 axes) are shared with ``executor``'s worker, if
    given (``_draw_shared``), while this process draws the others."""

    def others() -> list[Path]:
        paths = residual_map(result, out) if result.dataset.channels else []
        if result.dataset.static is not None:
            paths += static_plot(result, predictor, out)
        return paths

    figures = frf_figures(result, out) if result.dataset.channels else []
    drawn, rest = _draw_shared(figures, executor, others)
    written = [path for paths in drawn for path in paths] + rest
    path = out / "summary.md"
    path.write_text(summary(result), encoding="utf-8")
    written.append(path)
    return written


def _draw_shared(
    figures: list[FrfFigure], executor: Executor | None, meanwhile: Callable[[], list[Path]]
) -> tuple[list[tuple[Path, Path]], list[Path]]:
    """Each figure's paths (in order), and what ``meanwhile()`` returns. Every
    figure is handed to the worker, which draws from the first, while this
    process runs ``meanwhile`` and then draws from the last; whoever starts
    a figure first takes it (``_take``), and the other skips it. (A pool
    cannot take back work it has queued; a second thread to hand it over one
    at a time forked the worker at a submit while this one drew, and the
    worker deadlocked on a lock held here.) What a dead worker had taken is
    drawn here. On an error the worker is stopped (``workers.worker_pool``)
    before the output folder is given up."""
    futures: list[Future] = []
    for spec in figures if executor is not None else ():
        try:
            futures.append(executor.submit(_draw_untaken, spec))
        except BrokenExecutor:  # (a worker died earlier)
            break
    rest = meanwhile()
    drawn: dict[int, tuple[Path, Path]] = {}
    for k in reversed(range(len(figures))):
        if _take(figures[k]):
            drawn[k] = draw_frf(figures[k])
    for k, future in enumerate(futures):  # every one: no task of these may be left to write after this returns
        try:
            paths = future.result()
        except BrokenExecutor:
            paths = None
        if k not in drawn:
            drawn[k] = paths or draw_frf(figures[k])
    for spec in figures:
        _taken(spec).unlink(missing_ok=True)
    return [drawn[k] for k in range(len(figures))], rest


def _draw_untaken(spec: FrfFigure) -> tuple[Path, Path] | None:
    """``draw_frf`` if no other process has taken the figure (``_take``), else None."""
    return draw_frf(spec) if _take(spec) else None


def _taken(spec: FrfFigure) -> Path:
    return spec.stem.with_name(spec.stem.name + ".taken")


def _take(spec: FrfFigure) -> bool:
    """Whether this process is the first to take the figure: the exclusive
    creation of a marker file beside it, atomic across processes."""
    try:
        os.close(os.open(_taken(spec), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    return True
