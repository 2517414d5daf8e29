"""Figures of a Monte Carlo run, in the conventions of ``analysis.plots``
(PNG and PDF, byte-reproducible)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bact_symbolic.analysis.plots import _figure, _style, save


def _found(result):
    kind = np.array(result.rows.kind)
    return (kind == "flutter") | (kind == "divergence"), kind == "flutter"


def histogram_figure(result):
    """Histograms of q_f (flutter and divergence rows) and f_f (flutter rows)."""
    found, flutter = _found(result)
    with _style():
        figure, (top, bottom) = _figure(2)
        top.hist(result.rows.q_psf[found], bins="auto", color="tab:blue")
        top.set_xlabel(r"first instability $\bar q_f$ (psf)")
        top.set_ylabel("samples")
        bottom.hist(result.rows.frequency_hz[flutter], bins="auto", color="tab:orange")
        bottom.set_xlabel("flutter frequency $f_f$ (Hz)")
        bottom.set_ylabel("samples")
        counts = ", ".join(f"{n} {k}" for k, n in result.summary.counts.items() if n)
        top.set_title(f"Monte Carlo at {result.velocity_fps:g} fps: {len(result.samples)} samples\n({counts})")
    return figure


def cdf_figure(result):
    """Empirical CDF over all samples of the first limit of the model: q_f (flutter or
    divergence), 0 for a sample unstable wind-off and the q̄ of a singular mass, as
    ``probability_q_below`` counts them (samples stable in range never reach 1)."""
    kind = np.array(result.rows.kind)
    limited = _found(result)[0] | (kind == "mass-singularity")
    q = np.sort(np.concatenate([result.rows.q_psf[limited], np.zeros(np.count_nonzero(kind == "unstable"))]))
    n = len(result.samples)
    with _style():
        figure, (axis,) = _figure()
        label = r"P($\bar q_f \leq \bar q$) (unstable wind-off at 0, singular mass at its $\bar q$)"
        axis.step(q, np.arange(1, q.size + 1) / n, where="post", label=label)
        threshold = result.summary.q_threshold_psf
        if threshold is not None:
            label = f"P(q_f < {threshold:g} psf) = {result.summary.probability_q_below:.4g}"
            axis.axvline(threshold, color="gray", linestyle="--", linewidth=0.8, label=label)
        axis.set_xlabel(r"dynamic pressure $\bar q$ (psf)")
        axis.set_ylabel("cumulative probability")
        axis.set_ylim(0.0, 1.0)
        axis.set_title(f"Empirical CDF of the first instability, {n} samples, {result.velocity_fps:g} fps")
        axis.legend()
    return figure


def histogram_plot(result, path_stem: str | Path) -> tuple[Path, Path]:
    return save(histogram_figure(result), path_stem)


def cdf_plot(result, path_stem: str | Path) -> tuple[Path, Path]:
    return save(cdf_figure(result), path_stem)
