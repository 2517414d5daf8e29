"""Figures of a Monte Carlo run, in the conventions of ``analysis.plots``
(PNG and PDF, byte-reproducible)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bact_symbolic.analysis.plots import _figure, _style, save

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from bact_symbolic.uncertainty.montecarlo import MonteCarloResult


def _found(result):
    kind = np.array(result.rows.kind)
    return (kind == "flutter") | (kind == "divergence"), kind == "flutter"


def histogram_figure(result: MonteCarloResult) -> Figure:
    """Histograms of q_f (flutter and divergence rows) and f_f (flutter rows); a panel
    with nothing to count says so, and samples all at one value are one bar there."""
    found, flutter = _found(result)
    q_max = result.rows.q_max_psf
    # (found by review: "no sample became unstable" where some were unstable wind-off, which are not counted here)
    unstable = result.summary.counts.get("unstable", 0)
    aside = f"\n({unstable} unstable wind-off, not counted here)" if unstable else ""
    with _style():
        figure, (top, bottom) = _figure(2)
        nothing = f"no sample became unstable {'above 0 and ' if unstable else ''}up to {q_max:g} psf"
        _histogram(top, result.rows.q_psf[found], "tab:blue", nothing + aside)
        top.set_xlabel(r"first instability $\bar q_f$ (psf)")
        _histogram(
            bottom, result.rows.frequency_hz[flutter], "tab:orange", f"no sample fluttered up to {q_max:g} psf{aside}"
        )
        bottom.set_xlabel("flutter frequency $f_f$ (Hz)")
        counts = ", ".join(f"{n} {k}" for k, n in result.summary.counts.items() if n)
        top.set_title(
            f"Monte Carlo at {result.velocity_fps:g} fps: {_samples(len(result.samples))}{_loop(result)}\n({counts})"
        )
    return figure


def _loop(result: MonteCarloResult) -> str:
    """ ", closed loop with FILE" for a run with a controller, else nothing."""
    return "" if result.controller is None else f", closed loop with {Path(result.controller).name}"


def _histogram(axis, values: np.ndarray, color: str, nothing: str) -> None:
    """A histogram of ``values`` on ``axis``; ``nothing`` written there if there are none."""
    axis.set_ylabel("samples")
    if values.size == 0:
        axis.text(0.5, 0.5, nothing, transform=axis.transAxes, ha="center", va="center")
        axis.set_xticks([])
        axis.set_yticks([])
        return
    if np.ptp(values) == 0:  # (one value: one bar, not a spread of ±0.5 around it)
        width = 1e-3 * max(abs(float(values[0])), 1.0)
        axis.bar(values[:1], [values.size], width=width, color=color)
        axis.set_xlim(values[0] - 50 * width, values[0] + 50 * width)
        return
    axis.hist(values, bins="auto", color=color)


def _samples(count: int) -> str:
    return f"{count} sample{'s' if count != 1 else ''}"


def cdf_figure(result: MonteCarloResult) -> Figure:
    """Empirical CDF over all samples of the first limit of the model: q_f (flutter or
    divergence), 0 for a sample unstable wind-off and the q̄ of a singular mass, as
    ``probability_q_below`` counts them (samples stable in range never reach 1)."""
    kind = np.array(result.rows.kind)
    limited = _found(result)[0] | (kind == "mass-singularity")
    q = np.sort(np.concatenate([result.rows.q_psf[limited], np.zeros(np.count_nonzero(kind == "unstable"))]))
    n = len(result.samples)
    q_max = result.rows.q_max_psf
    with _style():
        figure, (axis,) = _figure()
        label = r"P($\bar q_f \leq \bar q$) (unstable wind-off at 0, singular mass at its $\bar q$)"
        if q.size:  # (from a little before the first to a little after the last: one sample is a visible step)
            pad = 0.05 * (float(np.ptp(q)) or max(float(q[-1]), 1.0))
            # (not past q_max: nothing was searched there; found by review, the curve ran flat beyond it)
            x = np.concatenate([[max(float(q[0]) - pad, 0.0)], q, [min(float(q[-1]) + pad, q_max)]])
            axis.step(x, np.concatenate([[0.0], np.arange(1, q.size + 1) / n, [q.size / n]]), where="post", label=label)
        else:
            axis.text(0.5, 0.5, f"no sample became unstable up to {q_max:g} psf", transform=axis.transAxes,
                      ha="center", va="center")  # fmt: skip
            axis.set_xlim(0.0, q_max)
        threshold = result.summary.q_threshold_psf
        if threshold is not None:
            label = f"P(q_f < {threshold:g} psf) = {result.summary.probability_q_below:.4g}"
            axis.axvline(threshold, color="gray", linestyle="--", linewidth=0.8, label=label)
        axis.set_xlabel(r"dynamic pressure $\bar q$ (psf)")
        axis.set_ylabel("cumulative probability")
        axis.set_ylim(0.0, 1.0)
        title = f"Empirical CDF of the first instability, {_samples(n)}, {result.velocity_fps:g} fps"
        if result.controller is not None:  # (on one line it ran off both sides: found by review)
            title += f"\nclosed loop with {Path(result.controller).name}"
        axis.set_title(title)
        if axis.get_legend_handles_labels()[0]:
            axis.legend()
    return figure


def histogram_plot(result: MonteCarloResult, path_stem: str | Path) -> tuple[Path, Path]:
    return save(histogram_figure(result), path_stem)


def cdf_plot(result: MonteCarloResult, path_stem: str | Path) -> tuple[Path, Path]:
    return save(cdf_figure(result), path_stem)
