"""The package's numbers against the paper's tables typed independently in
``tests/paper_tables.py``: every Table 1–5 value, and the Table 7 level
within a band that states why it is about four times the paper's."""

import pytest

import paper_tables
from bact_symbolic import load_model, load_parameters
from bact_symbolic.analysis.flutter import flutter_point
from bact_symbolic.analysis.turbulence import rms_response


@pytest.mark.parametrize("name, value", sorted(paper_tables.SCALARS.items()))
def test_every_table_1_to_5_value(name, value):
    """A changed s_hδ,US (×10) or d_TEI (+0.1 ft) in the package's TOML fails here."""
    assert load_parameters()[name] == pytest.approx(value, rel=1e-12, abs=0.0)


def test_no_package_value_escapes_the_tables():
    assert set(load_parameters().names()) == set(paper_tables.SCALARS)


def test_table_4_columns():
    rows = load_parameters().turbulence
    for name, values in paper_tables.TABLE4.items():
        assert tuple(getattr(row, name) for row in rows) == values, name


def test_the_model_uses_the_tables():
    """The generated model's parameter vector holds the tables' values (the 400 fps Table 4 column)."""
    model = load_model()
    expected = paper_tables.with_turbulence(400.0)
    vector = model.parameter_vector(400.0)
    for name, value in zip(model.parameter_names, vector, strict=True):
        assert value == pytest.approx(expected[name], rel=1e-12, abs=0.0), name


#: Table 7, the paper's model column: RMS TEI acceleration (g) at 0.75 and 0.90 of the flutter q̄, 400 fps.
TABLE7_MODEL_G = {0.75: 0.0188, 0.90: 0.0350}


@pytest.mark.parametrize("fraction, paper_g", sorted(TABLE7_MODEL_G.items()))
def test_table7_level_is_four_times_the_papers_and_no_more(fraction, paper_g):
    """Our RMS is 0.078 g and 0.138 g against the paper's 0.0188 g and 0.035 g:
    4.2 and 3.9 times. Why about four, and why it is left so (the Table 7 notes
    of `bact validate`): Eq 24 is scrambled in the paper and no white-noise convention is
    stated; no reading of it reproduces both rows of Table 7, and the
    parameters are not tuned to hit the table. Our reading (DC gain α_t,
    unit-intensity white noise η of two-sided PSD 1 in rad/s, the ẇ_g
    feed-through excluded) sets the level alone: the factor is the same at
    both rows (their ratio, set by the distance to flutter, is within 6 % of
    the paper's). The band 3.5–4.5 holds that factor and nothing else: a ×10
    error, or a change of convention by √2 or √(2π), falls outside it."""
    model = load_model()
    q_flutter = flutter_point(model, 400.0).q_psf
    ours = rms_response(model, fraction * q_flutter, 400.0, 400.0)["tei"]
    assert 3.5 <= ours / paper_g <= 4.5, (ours, ours / paper_g)


def test_table7_ratio_is_the_papers_within_six_percent():
    model = load_model()
    q_flutter = flutter_point(model, 400.0).q_psf
    low, high = (rms_response(model, f * q_flutter, 400.0, 400.0)["tei"] for f in (0.75, 0.90))
    paper = TABLE7_MODEL_G[0.90] / TABLE7_MODEL_G[0.75]
    assert abs((high / low) / paper - 1) < 0.06
