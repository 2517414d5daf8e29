"""Closed-loop figures, in the style and with the writer of
``analysis.plots`` (``plots.save``: PNG and PDF, byte-reproducible): the
root locus with and without the controller, the flutter boundary with and
without it, and the margins against q̄."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from bact_symbolic.analysis.flutter import FlutterBoundary, FlutterPoint, RootLocusData
from bact_symbolic.analysis.plots import STYLE, marked, mode_colours
from bact_symbolic.controller.margins import Margins

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _figure(rows: int = 1, sharex: bool = False):
    import matplotlib
    from matplotlib.figure import Figure

    with matplotlib.rc_context(STYLE):
        figure = Figure(layout="constrained")
        axes = figure.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0]
    return figure, axes


def _style():
    import matplotlib

    return matplotlib.rc_context(STYLE)


#: The lower panel of ``root_locus_comparison_figure`` spans the open-loop branches up to this q̄/q_f.
ZOOM_Q_OVER_QF = 1.3


def root_locus_comparison_figure(
    opened: RootLocusData,
    closed: RootLocusData,
    open_point: FlutterPoint | None = None,
    closed_point: FlutterPoint | None = None,
    imaginary_max: float | None = None,
) -> Figure:
    """The wing's open-loop root locus (grey) and the closed loop's (one
    colour per open-loop pole it continues) against q̄, in the s-plane. The
    upper panel spans the wing's modes and the loop's poles near them
    (imaginary parts up to ``imaginary_max`` rad/s, default twice the largest
    open-loop one, real parts down to half that): a closed-loop pole entirely
    outside it is marked "off axis" in the legend. The lower panel zooms on
    the upper half plane near the imaginary axis, where the wing's branches
    cross it, spanning the open loop's up to ``ZOOM_Q_OVER_QF`` of its
    flutter q̄ (the loop's far poles set the upper panel's scale, and the
    wing's branches took a few millimetres of it: found by review). A
    flutter point is starred where its q̄ is within the plotted range."""
    top = imaginary_max or 2 * float(np.abs(opened.eigenvalues.imag).max())
    shown = np.concatenate([opened.eigenvalues.ravel(), closed.eigenvalues.ravel()])
    shown = shown[(np.abs(shown.imag) <= top) & (shown.real >= -top / 2)]
    left = min(float(shown.real.min()), -0.1 * top) * 1.1
    right = max(float(shown.real.max()), 0.0) + 0.1 * top
    # the zoom: the real parts the open-loop wing's branches span up to 1.3 of its flutter q̄ (all of them
    # without a flutter point), in the upper half plane up to 1.25 of their frequencies (closed-loop
    # branches that leave it are drawn to its edge)
    rows = np.ones(opened.q_psf.size, dtype=bool)
    if open_point is not None and np.isfinite(open_point.q_psf) and open_point.q_psf > 0:
        rows = opened.q_psf <= ZOOM_Q_OVER_QF * open_point.q_psf
    near = opened.eigenvalues[rows].ravel()
    near = near[np.isfinite(near)]
    if not near.size or not np.any(near.imag):  # (no oscillatory branch to zoom on: the upper panel's view)
        near = np.array([complex(left, top / 1.25), complex(right, 0.0)])
    zoom_top = 1.25 * float(np.abs(near.imag).max())
    low, high = min(float(near.real.min()), 0.0), max(float(near.real.max()), 0.0)
    span = max(high - low, 1e-3)
    zoom_left, zoom_right = low - 0.15 * span, high + 0.15 * span

    def in_view(values: np.ndarray) -> bool:
        return bool(np.any((values.real >= left) & (values.real <= right) & (np.abs(values.imag) <= top)))

    with _style():
        figure, (axis, zoom) = _figure(2)
        colours, labelled = mode_colours(closed.modes), set()
        for panel in (axis, zoom):
            for k in range(opened.eigenvalues.shape[1]):
                values = opened.eigenvalues[:, k]
                label = "open loop" if k == 0 and panel is axis else None
                panel.plot(values.real, values.imag, color="0.6", linewidth=1.0, label=label)
            for k, name in enumerate(closed.modes):
                values = closed.eigenvalues[:, k]
                label = None
                if panel is axis and name not in labelled:
                    group = closed.eigenvalues[:, [i for i, n in enumerate(closed.modes) if n == name]]
                    label = f"closed: {name}" + ("" if in_view(group) else " (off axis)")
                    labelled.add(name)
                panel.plot(values.real, values.imag, color=colours[name], label=label)
                panel.plot(values.real[0], values.imag[0], "x", color=colours[name])
                panel.plot(values.real[-1], values.imag[-1], "o", color=colours[name], markersize=4)
            for point, data, marker, label in (
                (open_point, opened, "k*", "open-loop"),
                (closed_point, closed, "r*", "closed-loop"),
            ):
                if marked(point, data.q_psf, ("flutter", "divergence")):
                    panel.plot(
                        [point.eigenvalue.real] * 2,
                        [point.eigenvalue.imag, -point.eigenvalue.imag],
                        marker,
                        markersize=9,
                        label=f"{label} {point.kind} at {point.q_psf:.1f} psf" if panel is axis else None,
                    )
            panel.axvline(0.0, color="black", linewidth=0.8)
            panel.set_ylabel("imaginary part (rad/s)")
        axis.set_xlim(left, right)
        axis.set_ylim(-top, top)
        zoom.set_xlim(zoom_left, zoom_right)
        zoom.set_ylim(0.0, zoom_top)
        zoom.set_xlabel("real part (1/s)")
        zoom.set_title("near the imaginary axis (upper half plane)")
        axis.set_title(
            f"Closed-loop root locus (grey: open loop), $\\bar q$ = {closed.q_psf[0]:g} (x) to "
            f"{closed.q_psf[-1]:.4g} psf (o), {closed.velocity_fps:g} fps"
        )
        axis.legend(loc="best", fontsize="small")  # (fixed at lower left it hid a plunge branch, found by review)
    return figure


def boundary_figure(opened: FlutterBoundary, closed: FlutterBoundary, label: str = "closed loop") -> Figure:
    """The first instability's q̄ (psf) against speed (fps) with and without the
    controller, flutter and static divergence marked apart (a flat line of
    divergence read as flutter suppressed to it, found by review); a speed at
    which the closed loop stays stable over the searched range is drawn at the
    range's end with an upward arrow."""
    with _style():
        figure, (axis,) = _figure()
        for boundary, name, marker, color in ((opened, "open loop", "o", "0.4"), (closed, label, "s", "tab:blue")):
            q = np.asarray(boundary.q_psf, dtype=float)
            kind = np.array(boundary.kind)
            found = np.isfinite(q)
            # a line joins neighbouring speeds of one kind only: where flutter gives way to divergence the
            # switch lies somewhere between two samples (one line through both read as one boundary: review)
            speeds = np.asarray(boundary.velocity_fps, dtype=float)
            for k in range(len(q) - 1):
                if found[k] and found[k + 1] and kind[k] == kind[k + 1]:
                    axis.plot(speeds[k : k + 2], q[k : k + 2], "-", color=color)
            for what, style, face in (("flutter", marker, color), ("divergence", "D", "none")):
                shown = kind == what
                if shown.any():
                    axis.plot(boundary.velocity_fps[shown], q[shown], style, color=color, markerfacecolor=face,
                              linestyle="none", label=f"{name}: {what}")  # fmt: skip
        stable = ~np.isfinite(np.asarray(closed.q_psf, dtype=float))
        if stable.any():
            top = np.array([p.q_max_psf for p in closed.points])[stable]
            axis.plot(closed.velocity_fps[stable], top, "^", label=f"{label}: stable up to here")
        axis.set_xlabel("speed U (fps)")
        axis.set_ylabel(r"first instability $\bar q$ (psf)")
        axis.set_title("Flutter and divergence boundary with and without the controller")
        axis.set_ylim(bottom=0.0)
        axis.legend()
    return figure


def margins_figure(results: Sequence[Margins], q_flutter_psf: float | None = None) -> Figure:
    """Gain margins (dB), phase margins (lag and lead, deg) and disk margins against q̄ (psf)."""
    q = np.array([r.q_psf for r in results])
    with _style():
        figure, (gain, phase, disk) = _figure(3, sharex=True)
        for j, name in enumerate(loop.loop for loop in results[0].loops):

            def column(key, j=j):
                values = [getattr(r.loops[j], key) for r in results]
                return np.array([np.nan if v is None else v for v in values], dtype=float)

            upper, lower = column("gain_margin_upper"), column("gain_margin_lower")
            # each computed q̄ marked: the curves join samples, they are not computed between them
            with np.errstate(divide="ignore"):
                (line,) = gain.plot(q, 20 * np.log10(upper), ".-", label=f"{name}: upper")
                gain.plot(q, 20 * np.log10(lower), "s-", markersize=3, color=line.get_color(), label=f"{name}: lower")
            phase.plot(q, column("phase_margin_deg"), ".-", color=line.get_color(), label=f"{name}: lag")
            phase.plot(q, column("phase_lead_margin_deg"), "s-", markersize=3, color=line.get_color(),
                       markerfacecolor="none", label=f"{name}: lead")  # fmt: skip
            disk.plot(q, column("disk_margin"), ".-", color=line.get_color(), label=f"{name} alone")
        disk.plot(q, [r.disk_margin for r in results], "k:", label="all loops at once")
        gain.axhline(0.0, color="black", linewidth=0.8)
        for axis in (gain, phase, disk):
            if q_flutter_psf is not None:
                axis.axvline(q_flutter_psf, color="gray", linestyle=(0, (1, 3)), linewidth=1.2)
        gain.set_ylabel("gain margin (dB)")
        phase.set_ylabel("phase margin (deg)")
        disk.set_ylabel(r"disk margin $\alpha$")
        disk.set_xlabel(
            r"dynamic pressure $\bar q$ (psf)"
            + ("" if q_flutter_psf is None else "; grey dotted line: the open-loop $q_f$")
        )
        gain.set_title(f"Margins against $\\bar q$ at {results[0].velocity_fps:g} fps")
        gain.legend()
        phase.legend()
        disk.legend()
    return figure
