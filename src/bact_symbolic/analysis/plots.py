"""Figures of the analyses: V-g/V-f diagram, root locus, Bode plots (paper
style: 0–12 Hz linear, g/deg, deg), turbulence PSD and flutter sensitivities.

Each ``*_plot`` draws a response object and writes ``<stem>.png`` and
``<stem>.pdf`` byte-reproducibly (no dates or software versions in the
metadata, fixed dpi), for the report; it returns the two paths. matplotlib
(Agg, no pyplot state) is imported only here.

Byte-reproducible across machines too: the same computation can differ in
its last bits on another CPU (BLAS and LAPACK pick their kernels per
processor), and the PDF writes coordinates to ten decimals, so a figure's
data and axis limits are rounded to ``STEADY_DIGITS`` significant digits
before it is saved (``steady``): far below what a figure can show.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from bact_symbolic.analysis.flutter import FlutterPoint, RootLocusData, VgData
from bact_symbolic.analysis.frequency import FrequencyResponse
from bact_symbolic.analysis.modes import mode_label
from bact_symbolic.analysis.sensitivity import FlutterSensitivity
from bact_symbolic.analysis.turbulence import TurbulencePsd

if TYPE_CHECKING:
    from matplotlib.figure import Figure

DPI = 150
PDF_METADATA = {"CreationDate": None, "Creator": None, "Producer": None}
PNG_METADATA = {"Software": None}
STYLE = {
    "font.size": 9,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "legend.fontsize": 8,
    "figure.figsize": (6.4, 4.8),
}


#: matplotlib's default colour cycle, named (modes take them by name: ``mode_colours``).
MODE_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive")


def _figure(rows: int = 1, sharex: bool = False):
    from matplotlib.figure import Figure

    figure = Figure(layout="constrained")
    axes = figure.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0]
    return figure, axes


#: The line ``save`` writes at the head of each figure within ``footnote`` (None: none).
_FOOTNOTE: list[str | None] = [None]


#: The footnote's type size (points); a character of it is about 0.6 of that wide.
FOOTNOTE_POINTS = 7


@contextlib.contextmanager
def footnote(text: str | None) -> Iterator[None]:
    """Within it, ``save`` writes ``text`` in small grey type above each figure:
    what the figures were made with that their titles do not say (the command
    line's ``--model`` and ``--set``). None or empty: nothing is added."""
    _FOOTNOTE.append(text or None)
    try:
        yield
    finally:
        _FOOTNOTE.pop()


def current_footnote() -> str | None:
    """The footnote ``save`` adds now (``footnote``): to hand to a process that draws a figure."""
    return _FOOTNOTE[-1]


def save(figure: Figure, path_stem: str | Path) -> tuple[Path, Path]:
    """Write ``<stem>.png`` and ``<stem>.pdf`` deterministically (``steady``
    rounds the figure's data and fixes its limits first, in place); return their paths.
    The PDF keeps the layout the PNG's drawing found (the figure's layout engine is
    left off after it: laid out again, a many-axes figure took 40 % longer)."""
    stem = Path(path_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    png, pdf = stem.with_name(stem.name + ".png"), stem.with_name(stem.name + ".pdf")
    if _FOOTNOTE[-1]:
        # wrapped to the figure's width (found by review: a long --set line ran off both sides)
        import textwrap

        columns = max(int(figure.get_figwidth() * 72 / (FOOTNOTE_POINTS * 0.6)), 20)
        text = textwrap.fill(_FOOTNOTE[-1], columns, break_long_words=True, break_on_hyphens=False)
        figure.suptitle(text, fontsize=FOOTNOTE_POINTS, color="0.35")
    steady(figure)
    with _style():
        figure.savefig(png, dpi=DPI, metadata=PNG_METADATA)
        figure.set_layout_engine("none")
        figure.savefig(pdf, dpi=DPI, metadata=PDF_METADATA)
    return png, pdf


#: Significant digits a figure's data and limits keep when saved (see the module docstring).
STEADY_DIGITS = 9


def rounded(values: ArrayLike) -> np.ndarray:
    """``values`` (array-like, float) to ``STEADY_DIGITS`` significant digits (zeros and non-finite kept)."""
    a = np.array(values, dtype=float)
    with np.errstate(all="ignore"):
        magnitude = np.where(np.isfinite(a) & (a != 0), np.floor(np.log10(np.abs(a))), 0.0)
        scale = 10.0 ** (STEADY_DIGITS - 1 - magnitude)
        out = np.round(a * scale) / scale
    return np.where(np.isfinite(out), out, a)


def _rounded_like(values):
    """``rounded`` that keeps a masked array's mask."""
    if np.ma.isMaskedArray(values):
        return np.ma.array(rounded(np.ma.getdata(values)), mask=np.ma.getmask(values))
    return rounded(values)


def steady(figure: Figure) -> None:
    """Round the data of every line, collection, bar and text position of
    ``figure`` and its axis limits to ``STEADY_DIGITS`` significant digits, in place."""
    for axes in figure.axes:
        for line in axes.lines:
            x, y = line.get_data(orig=True)
            line.set_data(_rounded_like(x), _rounded_like(y))
        for collection in axes.collections:
            offsets = collection.get_offsets()
            if np.size(offsets):
                collection.set_offsets(_rounded_like(offsets))
            for path in collection.get_paths():
                if not path.readonly:
                    path.vertices = rounded(path.vertices)
        for patch in axes.patches:
            if hasattr(patch, "get_width") and hasattr(patch, "set_x"):  # rectangles (bars)
                x, y, width, height = rounded([patch.get_x(), patch.get_y(), patch.get_width(), patch.get_height()])
                patch.set_bounds(x, y, width, height)
        for text in axes.texts:
            if hasattr(text, "xy"):  # an annotation's point
                text.xy = tuple(rounded(text.xy)) if _numeric(text.xy) else text.xy
            position = text.get_position()
            if _numeric(position):
                text.set_position(tuple(rounded(position)))
        axes.set_xlim(*rounded(axes.get_xlim()))
        axes.set_ylim(*rounded(axes.get_ylim()))


def _numeric(pair) -> bool:
    try:
        return np.asarray(pair, dtype=float).shape == (2,)
    except (TypeError, ValueError):
        return False


def _style():
    import matplotlib

    return matplotlib.rc_context(STYLE)


def mode_colours(names: Iterable[str]) -> dict[str, str]:
    """One colour per mode name, the same in every figure of a model (by name, not by the
    column order of each figure's data: the V-g and the root locus differed, found by review):
    the wing's modes first, so that a closed loop's figure, which adds the actuator and
    controller poles, colours them as the open loop's does (plunge was orange in one and
    green in the other, found by review)."""
    ordered = sorted(set(names), key=lambda name: (not is_wing_mode(name), name))
    return {name: MODE_COLOURS[i % len(MODE_COLOURS)] for i, name in enumerate(ordered)}


def is_wing_mode(name: str) -> bool:
    """Whether a branch's name is a wing mode's (not a closed loop's actuator, controller or other plant pole)."""
    return not (name in ("controller", "plant") or name.endswith(" actuator"))


def marked(point: FlutterPoint | None, q_psf: np.ndarray, kinds: tuple[str, ...] | None = None) -> bool:
    """Whether a figure over the q̄ grid ``q_psf`` (psf) marks ``point``: one
    (of ``kinds``, if given) at a finite q̄ within the grid's range."""
    return (
        point is not None
        and (kinds is None or point.kind in kinds)
        and bool(np.isfinite(point.q_psf))
        and float(q_psf[0]) <= point.q_psf <= float(q_psf[-1])
    )


def vg_figure(vg: VgData, flutter: FlutterPoint | None = None, closed_loop: bool = False) -> Figure:
    """V-g (damping ratio) and V-f (frequency) against q̄, one curve per
    column and one colour (and legend entry) per mode name; ``closed_loop``
    says so in the title."""
    with _style():
        figure, (damping, frequency) = _figure(2, sharex=True)
        colours, labelled = mode_colours(vg.modes), set()
        for k, name in enumerate(vg.modes):
            label = None if name in labelled else mode_label(name)
            labelled.add(name)
            damping.plot(vg.q_psf, vg.damping_ratio[:, k], color=colours[name], label=label)
            frequency.plot(vg.q_psf, vg.frequency_hz[:, k], color=colours[name], label=label)
        damping.axhline(0.0, color="black", linewidth=0.8)
        if marked(flutter, vg.q_psf):
            label = f"{flutter.kind}: {flutter.q_psf:.1f} psf"
            for axis in (damping, frequency):
                axis.axvline(
                    flutter.q_psf,
                    color="gray",
                    linestyle="--",
                    linewidth=0.8,
                    label=None if np.isfinite(flutter.frequency_hz) or axis is damping else label,
                )
            if np.isfinite(flutter.frequency_hz):
                label += f", {flutter.frequency_hz:.2f} Hz"
                frequency.plot([flutter.q_psf], [flutter.frequency_hz], "ko", label=label)
        damping.set_ylabel(r"damping ratio $\zeta$ (–)")
        frequency.set_ylabel("frequency (Hz)")
        frequency.set_xlabel(r"dynamic pressure $\bar q$ (psf)")
        damping.set_title(f"{'Closed-loop ' if closed_loop else ''}V-g / V-f at {vg.velocity_fps:g} fps")
        damping.legend()
        frequency.legend()
    return figure


def vg_plot(
    vg: VgData, path_stem: str | Path, flutter: FlutterPoint | None = None, closed_loop: bool = False
) -> tuple[Path, Path]:
    """Write the V-g/V-f diagram to ``<stem>.png`` and ``<stem>.pdf``."""
    return save(vg_figure(vg, flutter, closed_loop), path_stem)


def root_locus_figure(data: RootLocusData, flutter: FlutterPoint | None = None) -> Figure:
    """Wing eigenvalues in the complex plane as q̄ rises; markers at the first and last q̄."""
    with _style():
        figure, (axis,) = _figure()
        colours, labelled = mode_colours(data.modes), set()
        for k, name in enumerate(data.modes):
            values = data.eigenvalues[:, k]
            label = None if name in labelled else mode_label(name)
            labelled.add(name)
            axis.plot(values.real, values.imag, color=colours[name], label=label)
            axis.plot(values.real[0], values.imag[0], "x", color=colours[name])
            axis.plot(values.real[-1], values.imag[-1], "o", color=colours[name], markersize=4)
        if marked(flutter, data.q_psf, ("flutter", "divergence")):
            axis.plot(
                [0.0, 0.0],
                [flutter.eigenvalue.imag, -flutter.eigenvalue.imag],
                "k*",
                label=f"{flutter.kind} at {flutter.q_psf:.1f} psf",
            )
        axis.axvline(0.0, color="black", linewidth=0.8)
        axis.set_xlabel("real part (1/s)")
        axis.set_ylabel("imaginary part (rad/s)")
        axis.set_title(
            f"Root locus, $\\bar q$ = {data.q_psf[0]:g} (x) to {data.q_psf[-1]:g} psf (o), {data.velocity_fps:g} fps"
        )
        axis.legend()
    return figure


def root_locus_plot(
    data: RootLocusData, path_stem: str | Path, flutter: FlutterPoint | None = None
) -> tuple[Path, Path]:
    """Write the root locus against q̄ to ``<stem>.png`` and ``<stem>.pdf``."""
    return save(root_locus_figure(data, flutter), path_stem)


def bode_figure(
    response: FrequencyResponse,
    f_max_hz: float | None = 12.0,
    f_min_hz: float = 0.0,
    closed_loop: bool = False,
    unstable_plant: bool = False,
) -> Figure:
    """Magnitude (per degree of command) and phase (deg) on a linear frequency
    axis from ``f_min_hz`` to ``f_max_hz`` (Hz; None: the data's own range);
    the title says "closed-loop" and "(unstable plant)" where asked (G(jω) of
    an unstable plant is no response a test can measure). The phase is drawn
    where it is defined (``FrequencyResponse.phase_defined``): not where the
    response is zero (an accelerometer at 0 Hz; a channel without effect, such
    as the lower spoiler's, whose legend says so), where a value borrowed from a
    neighbour would read as a phase."""
    magnitude, phase, defined = response.magnitude, response.phase_deg, response.phase_defined
    with _style():
        figure, (top, bottom) = _figure(2, sharex=True)
        units = sorted(set(response.units.values()))
        for i, output in enumerate(response.outputs):
            for j, surface in enumerate(response.inputs):
                label = f"{response.short_name(output)} due to {response.short_name(surface)}"
                top.plot(response.frequency_hz, magnitude[:, i, j], label=label)
                shown = np.where(defined[:, i, j], phase[:, i, j], np.nan)
                bottom.plot(
                    response.frequency_hz, shown, label=label if defined[:, i, j].any() else f"{label} (zero: no phase)"
                )
        top.set_ylabel(f"magnitude ({', '.join(units)})")
        bottom.set_ylabel("phase (deg)")
        bottom.set_xlabel("frequency (Hz)")
        title = f"{'Closed-loop frequency' if closed_loop else 'Frequency'} response"
        title += f" at {response.q_psf:g} psf, {response.velocity_fps:g} fps"
        top.set_title(title + (" (unstable plant)" if unstable_plant else ""))
        if f_max_hz is not None:
            bottom.set_xlim(f_min_hz, f_max_hz)
        top.set_ylim(bottom=0.0)
        top.legend()
        bottom.legend()
    return figure


def bode_plot(
    response: FrequencyResponse,
    path_stem: str | Path,
    f_max_hz: float | None = 12.0,
    f_min_hz: float = 0.0,
    closed_loop: bool = False,
    unstable_plant: bool = False,
) -> tuple[Path, Path]:
    """Write the Bode plot (paper style, ``f_min_hz``–``f_max_hz`` Hz linear) to ``<stem>.png`` and ``<stem>.pdf``."""
    return save(bode_figure(response, f_max_hz, f_min_hz, closed_loop, unstable_plant), path_stem)


def psd_figure(psd: TurbulencePsd) -> Figure:
    """One-sided PSD (g²/Hz) of each sensor: strictly proper part and with the ẇ_g feed-through."""
    with _style():
        figure, (axis,) = _figure()
        for k, sensor in enumerate(psd.sensors):
            (line,) = axis.semilogy(
                psd.frequency_hz, psd.psd_g2_per_hz[:, k], label=f"{psd.short_name(sensor)}, strictly proper (RMS)"
            )
            axis.semilogy(
                psd.frequency_hz,
                psd.psd_with_feedthrough_g2_per_hz[:, k],
                linestyle=":",
                color=line.get_color(),
                label=f"{psd.short_name(sensor)} with $\\dot w_g$ feed-through",
            )
        axis.set_xlabel("frequency (Hz)")
        axis.set_ylabel("one-sided PSD (g$^2$/Hz)")
        axis.set_xlim(psd.frequency_hz[0], psd.frequency_hz[-1])
        top = float(np.max(psd.psd_g2_per_hz))
        axis.set_ylim(top * 1e-7, top * 3)  # the PSDs vanish at 0 Hz: keep eight decades
        axis.set_title(
            f"Turbulence response at {psd.q_psf:.1f} psf, {psd.velocity_fps:g} fps "
            f"(Table 4 at {psd.reference_speed_fps:g} fps)"
        )
        axis.legend()
    return figure


def psd_plot(psd: TurbulencePsd, path_stem: str | Path) -> tuple[Path, Path]:
    """Write the turbulence PSD plot to ``<stem>.png`` and ``<stem>.pdf``."""
    return save(psd_figure(psd), path_stem)


def sensitivity_figure(result: FlutterSensitivity, count: int = 10, labels: Mapping[str, str] | None = None) -> Figure:
    """Horizontal bars of the ``count`` largest normalized flutter
    sensitivities (p/q_f) dq_f/dp, largest on top; ``labels`` maps parameter
    names to axis labels (mathtext allowed; default: the names)."""
    ranked = result.ranked()[:count][::-1]
    values = result.normalized[ranked]
    names = [result.parameter_names[k] for k in ranked]
    with _style():
        figure, (axis,) = _figure()
        colours = ["tab:blue" if v >= 0 else "tab:red" for v in values]
        axis.barh(range(len(ranked)), values, color=colours)
        axis.set_yticks(range(len(ranked)), [(labels or {}).get(n, n) for n in names], fontsize=11)
        axis.axvline(0.0, color="black", linewidth=0.8)
        axis.grid(axis="y", visible=False)
        axis.set_xlabel(r"normalized sensitivity $(p/\bar q_f)\,d\bar q_f/dp$ (–)")
        axis.set_title(
            f"Largest flutter sensitivities at {result.velocity_fps:g} fps, "
            f"$\\bar q_f$ = {result.q_psf:.1f} psf (blue: raises $\\bar q_f$)"
        )
    return figure


def sensitivity_plot(
    result: FlutterSensitivity, path_stem: str | Path, count: int = 10, labels: Mapping[str, str] | None = None
) -> tuple[Path, Path]:
    """Write the bar chart of the largest normalized flutter sensitivities to ``<stem>.png`` and ``<stem>.pdf``."""
    return save(sensitivity_figure(result, count, labels), path_stem)
