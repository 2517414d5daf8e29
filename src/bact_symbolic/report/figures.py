"""Figures of the report, drawn with matplotlib (Agg, default style) and
saved as PDF without timestamps and with their data rounded
(``analysis.plots.steady``), so that a re-run gives the same bytes, on
another processor too.

The section schematic is drawn from the parameters: chord, shear center at
mid-chord, the angle-of-attack reference point l, the accelerometer
positions d (Table 5) and the control-surface chords of the paper's
Figure 1. Body c.g. offsets have no numeric values in the paper; they are
drawn at illustrative positions and labelled with their symbols.
"""

from __future__ import annotations

import io
from collections.abc import Callable

import numpy as np

from bact_symbolic.analysis.plots import steady
from bact_symbolic.model import Model

#: Metadata of every figure PDF: no creation date, fixed creator.
PDF_METADATA = {"CreationDate": None, "ModDate": None, "Creator": "bact_symbolic.report"}
#: Figure 1 of the paper: TE control 0.25c, spoilers 0.15c (chord fractions).
FLAP_CHORD = 0.25
SPOILER_CHORD = 0.15


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def pdf_bytes(draw: Callable[[object], None], size_in: tuple[float, float]) -> bytes:
    """Draw into a new figure with matplotlib's default style and return its PDF."""
    plt = _pyplot()
    import matplotlib

    with matplotlib.rc_context(matplotlib.rcParamsDefault):
        matplotlib.rcParams.update(
            {
                "mathtext.fontset": "cm",
                "font.family": "serif",
                "font.serif": ["cmr10"],
                "axes.formatter.use_mathtext": True,
                "font.size": 9,
                "pdf.compression": 6,
            }
        )
        fig = plt.figure(figsize=size_in)
        try:
            draw(fig)
            steady(fig)
            buffer = io.BytesIO()
            fig.savefig(buffer, format="pdf", metadata=PDF_METADATA)
        finally:
            plt.close(fig)
    return buffer.getvalue()


def _naca0012(x_over_c: np.ndarray) -> np.ndarray:
    """Half thickness of the NACA 0012 section (chord fractions)."""
    x = x_over_c
    return 0.6 * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1036 * x**4)


def schematic(model: Model) -> bytes:
    """The wing section with h, θ, the TE hinge, spoilers, c.g. offsets, l and the accelerometers."""
    p = model.parameters
    c = p["c"]
    le = -c / 2  # shear center at mid-chord
    te = c / 2
    hinge = le + (1 - FLAP_CHORD) * c

    def draw(fig) -> None:
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        ax.set_aspect("equal")
        ax.axis("off")
        xc = np.linspace(0.0, 1.0, 401)
        half = _naca0012(xc) * c
        x = le + xc * c
        # The page shows −z upward (z and h are positive down).
        for part, shade in ((x <= hinge, "0.88"), (x >= hinge, "0.72")):
            ax.fill_between(x[part], -half[part], half[part], color=shade, lw=0)
            ax.plot(x[part], half[part], color="k", lw=0.8)
            ax.plot(x[part], -half[part], color="k", lw=0.8)
        thickness = float(np.interp(hinge, x, half))
        ax.plot([hinge, hinge], [-thickness, thickness], color="k", lw=0.6)
        # Spoilers: chord from Figure 1, chordwise position illustrative.
        sp0 = hinge - SPOILER_CHORD * c
        xs = np.linspace(sp0, hinge - 0.015 * c, 20)
        zs = np.interp(xs, x, half) + 0.006
        ax.plot(xs, zs, color="C0", lw=2.4, solid_capstyle="butt")
        ax.plot(xs, -zs, color="C0", lw=2.4, solid_capstyle="butt")
        ax.text(xs.mean(), zs.max() + 0.012, r"$\delta_{\mathrm{US}}$", ha="center", va="bottom", color="C0")
        ax.text(xs.mean(), -zs.max() - 0.012, r"$\delta_{\mathrm{LS}}$", ha="center", va="top", color="C0")
        # Axes at the shear center: x aft (beyond the trailing edge), z and h down.
        ax.plot([0.0], [0.0], "o", color="k", ms=3.5)
        ax.annotate(
            "", xy=(te + 0.16, 0.0), xytext=(0.0, 0.0), arrowprops={"arrowstyle": "-|>", "lw": 0.7, "color": "k"}
        )
        ax.text(te + 0.17, 0.0, "$x$ (aft)", va="center")
        ax.annotate("", xy=(0.0, -0.15), xytext=(0.0, 0.0), arrowprops={"arrowstyle": "-|>", "lw": 0.7, "color": "k"})
        ax.text(-0.015, -0.15, "$z$, $h$ (down)", ha="right", va="center")
        ax.text(-0.015, -0.012, "shear center", ha="right", va="top", fontsize=7.5)
        # Pitch, nose up: clockwise on the page, around the shear center.
        arc = np.linspace(np.radians(128.0), np.radians(62.0), 40)
        radius = 0.13
        ax.plot(radius * np.cos(arc), radius * np.sin(arc), color="k", lw=0.8)
        ax.annotate(
            "",
            xy=(radius * np.cos(arc[-1]), radius * np.sin(arc[-1])),
            xytext=(radius * np.cos(arc[-3]), radius * np.sin(arc[-3])),
            arrowprops={"arrowstyle": "-|>", "lw": 0.8, "color": "k"},
        )
        ax.text(radius * np.cos(arc[-1]) + 0.01, radius * np.sin(arc[-1]) + 0.01, r"$\theta$ (nose up)", va="bottom")
        # Trailing-edge control: hinge and rotation (trailing edge down: clockwise).
        ax.plot([hinge], [0.0], "o", color="k", ms=3.5, mfc="w", zorder=5)
        arc2 = np.linspace(np.radians(-4.0), np.radians(-34.0), 30)
        r2 = 0.9 * FLAP_CHORD * c
        ax.plot(hinge + r2 * np.cos(arc2), r2 * np.sin(arc2), color="C3", lw=0.8)
        ax.annotate(
            "",
            xy=(hinge + r2 * np.cos(arc2[-1]), r2 * np.sin(arc2[-1])),
            xytext=(hinge + r2 * np.cos(arc2[-3]), r2 * np.sin(arc2[-3])),
            arrowprops={"arrowstyle": "-|>", "lw": 0.8, "color": "C3"},
        )
        ax.text(
            hinge + r2 * np.cos(arc2[-1]) + 0.015,
            r2 * np.sin(arc2[-1]) - 0.01,
            r"$\delta_{\mathrm{TE}}$",
            color="C3",
            va="top",
        )
        # Centers of gravity (positions illustrative: no values in the paper).
        cg_wing = 0.05 * c
        cg_flap = hinge + 0.45 * FLAP_CHORD * c
        for xg in (cg_wing, cg_flap):
            ax.plot([xg], [0.0], marker="P", color="C3", ms=5.5, mew=0.0, zorder=6)
        # Dimensions below the section: e_1, e_TE, r_TE.
        dims = [
            (0.0, cg_wing, -0.20, "$e_1$"),
            (0.0, hinge, -0.28, r"$e_{\mathrm{TE}}$"),
            (hinge, cg_flap, -0.20, r"$r_{\mathrm{TE}}$"),
        ]
        for x0, x1, z, label in dims:
            for xe in (x0, x1):
                ax.plot([xe, xe], [-0.03, z - 0.015], color="0.55", lw=0.4)
            ax.annotate(
                "",
                xy=(x1, z),
                xytext=(x0, z),
                arrowprops={"arrowstyle": "<|-|>", "lw": 0.5, "color": "0.3", "mutation_scale": 6},
            )
            ax.text((x0 + x1) / 2, z - 0.015, label, ha="center", va="top")
        # Angle-of-attack reference point l (above the section).
        z_l = 0.20
        ax.plot([p["l_ref"]], [0.0], marker="^", color="C2", ms=5, zorder=6)
        for xe in (0.0, p["l_ref"]):
            ax.plot([xe, xe], [0.03, z_l + 0.015], color="0.55", lw=0.4)
        ax.annotate(
            "",
            xy=(p["l_ref"], z_l),
            xytext=(0.0, z_l),
            arrowprops={"arrowstyle": "<|-|>", "lw": 0.5, "color": "0.3", "mutation_scale": 6},
        )
        l_ref = p["l_ref"]
        ax.text(l_ref / 2, z_l + 0.015, f"$l = {l_ref / c:.3g}\\,c = {l_ref:.3g}$ ft", ha="center", va="bottom")
        # Accelerometers (Table 5), drawn above the chord line at their d;
        # sensors closer than 0.05 ft share a label.
        abbreviations = model.module.SENSOR_ABBREVIATIONS
        sensors = sorted((p[f"d_{n}"], abbreviations[n]) for n in model.sensor_names)
        groups: list[list[tuple[float, str]]] = []
        for d, name in sensors:
            if groups and d - groups[-1][-1][0] < 0.05:
                groups[-1].append((d, name))
            else:
                groups.append([(d, name)])
        for group in groups:
            for d, _ in group:
                ax.plot([d, d], [0.0, 0.25], color="C2", lw=0.4)
                ax.plot([d], [0.0], "s", color="C2", ms=3, zorder=6)
            label = ", ".join(f"{name} {d:g}" for d, name in group) + " ft"
            ax.text(np.mean([d for d, _ in group]), 0.255, label, ha="center", va="bottom", fontsize=7, color="C2")
        ax.text(
            le,
            -0.37,
            f"chord $c$ = {c:g} ft; TE control chord {FLAP_CHORD:g}$c$; upper and lower spoilers "
            f"(blue) {SPOILER_CHORD:g}$c$, position illustrative",
            fontsize=7.5,
            va="top",
        )
        ax.plot([le + 0.01], [-0.43], marker="P", color="C3", ms=5.5, mew=0.0)
        ax.text(
            le + 0.04,
            -0.43,
            r"centers of gravity of the wing ($m_1$, $I_1$) and of the TE control "
            r"($m_{\mathrm{TE}}$, $I_{\mathrm{TE}}$), positions illustrative",
            fontsize=7.5,
            va="center",
        )
        ax.set_xlim(le - 0.12, te + 0.32)
        ax.set_ylim(-0.47, 0.31)

    return pdf_bytes(draw, (6.3, 3.3))


def derivation_figures(model: Model) -> dict[str, bytes]:
    """File name (under figures/) → PDF bytes, for the figures the derivation sections use."""
    return {"section.pdf": schematic(model)}
