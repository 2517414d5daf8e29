"""The validation rows: every number of the paper's validation section, with
the tolerances the project holds itself to."""

import math

import numpy as np
import pytest

from bact_symbolic.analysis import paper
from bact_symbolic.analysis.validation import format_table, validation_rows


@pytest.fixture(scope="module")
def rows(model):
    return {row.key: row for row in validation_rows(model)}


def test_paper_values_as_printed():
    assert (paper.FLUTTER.q_psf, paper.FLUTTER.frequency_hz, paper.FLUTTER.velocity_fps) == (150.8, 4.16, 400.0)
    assert [(r.q_over_qf, r.experiment_g, r.model_g) for r in paper.TABLE7] == [
        (0.75, 0.0207, 0.0188),
        (0.90, 0.0340, 0.0350),
    ]
    assert (paper.FREQUENCY_RESPONSE.q_psf, paper.FREQUENCY_RESPONSE.peak_frequency_hz) == (125.0, 3.5)


def test_every_number_is_there(rows):
    expected = {"flutter.q_psf", "flutter.frequency_hz", "table7.q75", "table7.q90", "table7.ratio"}
    expected |= {f"table6.row{i}" for i in range(1, 7)}
    expected |= {f"table6.increment_{name}" for name in ("delta_us", "delta_te", "theta_t")}
    expected |= {f"frf.{s}.{what}" for s in ("te", "us") for what in ("peak_frequency_hz", "peak_magnitude")}
    assert expected <= set(rows)


def test_flutter_within_one_percent(rows):
    for key in ("flutter.q_psf", "flutter.frequency_hz"):
        row = rows[key]
        assert abs(row.ours / row.paper - 1) < 0.01, row
        assert row.within_tolerance


def test_table6_within_tolerance_with_experiment_shown(rows):
    for i, target in enumerate(paper.TABLE6, start=1):
        row = rows[f"table6.row{i}"]
        assert row.paper == target.pitch_model_deg and row.experiment == target.pitch_experiment_deg
        assert abs(row.ours - row.paper) <= 0.02, row
        assert row.within_tolerance


def test_differences_are_ours_minus_paper(rows):
    for row in rows.values():
        if row.paper is None:
            assert row.difference is None
        else:
            assert row.difference == pytest.approx(row.ours - row.paper, abs=1e-15)
        assert math.isfinite(row.ours)


def test_table7_rows_are_reported_not_tuned(rows):
    """The known exception: shown beside the paper's values, without a tolerance."""
    for key in ("table7.q75", "table7.q90", "table7.ratio"):
        assert rows[key].tolerance is None and rows[key].within_tolerance is None
    assert rows["table7.ratio"].paper == pytest.approx(0.0350 / 0.0188)
    assert rows["table7.ratio"].ours == pytest.approx(rows["table7.q90"].ours / rows["table7.q75"].ours)
    assert "no reading of Eq 24" in rows["table7.q75"].note


def test_table_text(rows):
    text = format_table(list(rows.values()))
    lines = text.splitlines()
    assert lines[0].split()[:4] == ["quantity", "experiment", "paper", "ours"]
    assert sum("Table 6 pitch" in line for line in lines) == 6
    assert "notes:" in text


def test_a_model_without_a_flutter_point_is_still_validated(paper_parameters):
    """A stiff pitch spring (K_θ = 10⁵ lb ft/rad) moves flutter beyond 1000 psf (the hand model stays
    stable on a scan up to there): the table is still made, its flutter and Table 7 rows empty, saying why."""
    import hand_reference
    from bact_symbolic import load_model

    stiff = dict(paper_parameters, K_theta=1e5)
    for q in np.linspace(0.0, 1000.0, 201):
        assert np.linalg.eigvals(hand_reference.state_space(stiff, q, 400.0)[0]).real.max() < 0
    rows = {row.key: row for row in validation_rows(load_model({"K_theta": 1e5}))}
    assert rows["flutter.q_psf"].ours is None and "no flutter point up to 1000 psf" in rows["flutter.q_psf"].note
    assert rows["flutter.frequency_hz"].ours is None
    table7 = [row for key, row in rows.items() if key.startswith("table7")]
    assert table7 and all(row.ours is None and "no flutter point" in row.note for row in table7)
    assert rows["table6.row1"].ours is not None  # the rest is computed as usual
    assert "nan" not in format_table(list(rows.values())).lower()


def test_a_model_without_a_static_equilibrium_is_still_validated():
    """K_θ = 1 lb ft/rad puts every Table 6 condition past static divergence (q_D = K_θ/(S c C_Mα) is
    about 0.14 psf): the Table 6 rows say so, and the rest of the table is made (it was refused,
    naming a q_psf option validate does not have)."""
    from bact_symbolic import load_model

    rows = {row.key: row for row in validation_rows(load_model({"K_theta": 1.0}))}
    table6 = [row for key, row in rows.items() if key.startswith("table6.row")]
    assert table6 and all(row.ours is None and row.note.startswith("no static equilibrium: ") for row in table6)
    assert rows["flutter.q_psf"].ours is not None
