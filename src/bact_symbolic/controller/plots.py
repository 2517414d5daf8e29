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


def root_locus_comparison_figure(
    opened: RootLocusData,
    closed: RootLocusData,
    open_point: FlutterPoint | None = None,
    closed_point: FlutterPoint | None = None,
    imaginary_max: float | None = None,
) -> Figure:
    """The wing's open-loop root locus (grey) and the closed loop's (one
    colour per open-loop pole it continues) against q̄, in the s-plane; the
    view spans the wing's modes (imaginary parts up to ``imaginary_max``
    rad/s, default twice the largest open-loop one, real parts down to half
    that): a closed-loop pole entirely outside it is marked "off axis" in the
    legend. A flutter point is starred where its q̄ is within the plotted range."""
    top = imaginary_max or 2 * float(np.abs(opened.eigenvalues.imag).max())
    shown = np.concatenate([opened.eigenvalues.ravel(), closed.eigenvalues.ravel()])
    shown = shown[(np.abs(shown.imag) <= top) & (shown.real >= -top / 2)]
    left = min(float(shown.real.min()), -0.1 * top) * 1.1
    right = max(float(shown.real.max()), 0.0) + 0.1 * top

    def in_view(values: np.ndarray) -> bool:
        return bool(np.any((values.real >= left) & (values.real <= right) & (np.abs(values.imag) <= top)))

    with _style():
        figure, (axis,) = _figure()
        for k in range(opened.eigenvalues.shape[1]):
            values = opened.eigenvalues[:, k]
            axis.plot(values.real, values.imag, color="0.6", linewidth=1.0, label="open loop" if k == 0 else None)
        colours, labelled = mode_colours(closed.modes), set()
        for k, name in enumerate(closed.modes):
            values = closed.eigenvalues[:, k]
            label = None
            if name not in labelled:
                group = closed.eigenvalues[:, [i for i, n in enumerate(closed.modes) if n == name]]
                label = f"closed: {name}" + ("" if in_view(group) else " (off axis)")
            labelled.add(name)
            axis.plot(values.real, values.imag, color=colours[name], label=label)
            axis.plot(values.real[0], values.imag[0], "x", color=colours[name])
            axis.plot(values.real[-1], values.imag[-1], "o", color=colours[name], markersize=4)
        for point, data, marker, label in (
            (open_point, opened, "k*", "open-loop"),
            (closed_point, closed, "r*", "closed-loop"),
        ):
            if marked(point, data.q_psf, ("flutter", "divergence")):
                axis.plot(
                    [point.eigenvalue.real] * 2,
                    [point.eigenvalue.imag, -point.eigenvalue.imag],
                    marker,
                    label=f"{label} {point.kind} at {point.q_psf:.1f} psf",
                )
        axis.set_xlim(left, right)
        axis.set_ylim(-top, top)
        axis.axvline(0.0, color="black", linewidth=0.8)
        axis.set_xlabel("real part (1/s)")
        axis.set_ylabel("imaginary part (rad/s)")
        axis.set_title(
            f"Closed-loop root locus (grey: open loop), $\\bar q$ = {closed.q_psf[0]:g} (x) to "
            f"{closed.q_psf[-1]:g} psf (o), {closed.velocity_fps:g} fps"
        )
        axis.legend(loc="best")  # (fixed at lower left it hid a plunge branch, found by review)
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
            axis.plot(boundary.velocity_fps[found], q[found], "-", color=color)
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
            with np.errstate(divide="ignore"):
                (line,) = gain.plot(q, 20 * np.log10(upper), label=f"{name}: upper")
                gain.plot(q, 20 * np.log10(lower), "--", color=line.get_color(), label=f"{name}: lower")
            phase.plot(q, column("phase_margin_deg"), color=line.get_color(), label=f"{name}: lag")
            phase.plot(q, column("phase_lead_margin_deg"), "--", color=line.get_color(), label=f"{name}: lead")
            disk.plot(q, column("disk_margin"), color=line.get_color(), label=f"{name} alone")
        disk.plot(q, [r.disk_margin for r in results], "k:", label="all loops at once")
        gain.axhline(0.0, color="black", linewidth=0.8)
        for axis in (gain, phase, disk):
            if q_flutter_psf is not None:
                axis.axvline(q_flutter_psf, color="gray", linestyle="--", linewidth=0.8)
        gain.set_ylabel("gain margin (dB)")
        phase.set_ylabel("phase margin (deg)")
        disk.set_ylabel(r"disk margin $\alpha$")
        disk.set_xlabel(
            r"dynamic pressure $\bar q$ (psf)" + ("" if q_flutter_psf is None else "; dashed: open-loop $q_f$")
        )
        gain.set_title(f"Margins against $\\bar q$ at {results[0].velocity_fps:g} fps")
        gain.legend()
        phase.legend()
        disk.legend()
    return figure
