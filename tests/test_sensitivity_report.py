"""The report's sensitivity section: discovered, its table and bar chart are
the ten largest normalized flutter sensitivities, the chart is reproducible."""

import numpy as np
import pytest

from bact_symbolic.analysis import plots
from bact_symbolic.analysis.sensitivity import flutter_sensitivity
from bact_symbolic.derivation import bact
from bact_symbolic.report import build, sensitivity


@pytest.fixture(scope="module")
def flutter(model):
    return flutter_sensitivity(model, sensitivity.VELOCITY_FPS)


def test_section_is_discovered_after_validation():
    names = [section.name for section in build.ordered_sections(build.discovered_sections())]
    assert names.index("validation") + 1 == names.index("sensitivity")
    assert "discrepancy" in names


def test_figure_is_the_ten_largest(flutter):
    figure = plots.sensitivity_figure(flutter, 10, {"K_theta": "$K_{\\theta}$"})
    (axis,) = figure.axes
    widths = [bar.get_width() for bar in axis.patches]
    top = flutter.ranked()[:10]
    assert widths == list(flutter.normalized[top][::-1])
    labels = [label.get_text() for label in axis.get_yticklabels()]
    assert labels[-1] == "$K_{\\theta}$" and labels[:-1] == [flutter.parameter_names[k] for k in top[::-1][:-1]]
    others = np.delete(np.abs(flutter.normalized), top)
    assert others.max() <= min(abs(w) for w in widths)
    assert "(" in axis.get_xlabel() and axis.get_xlabel().endswith(")")


def test_figure_bytes_are_reproducible(flutter, tmp_path):
    first = plots.sensitivity_plot(flutter, tmp_path / "a")
    second = plots.sensitivity_plot(flutter, tmp_path / "b")
    assert [p.read_bytes() for p in first] == [p.read_bytes() for p in second]


def test_context_ranks_and_names(model, flutter):
    d = bact.derive(nonlinear=False)
    context = sensitivity._context(build.Inputs(d, model, None))
    top = flutter.ranked()[:10]
    assert [row["symbol"] for row in context["flutter"]] == [d.parameters.entries[flutter.parameter_names[k]].latex
                                                            for k in top]  # fmt: skip
    assert [float(row["normalized"]) for row in context["flutter"]] == pytest.approx(
        [round(float(flutter.normalized[k]), 3) for k in top], abs=1e-12
    )
    assert context["first"]["symbol"] == d.parameters.entries["K_theta"].latex and context["first"]["verb"] == "raises"
    assert context["separation"] is True
    assert len(context["equilibrium"]) == sensitivity.EQUILIBRIUM_COUNT
