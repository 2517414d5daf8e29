"""Monte Carlo flutter: rows against a hand flutter solve of the hand-coded
model, the batched solve against the single-point one, every outcome per
row, the input files, the statistics and the command line."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import controllers
import hand_closure
import hand_reference
from bact_symbolic.analysis.flutter import flutter_point, flutter_rows
from bact_symbolic.cli import main
from bact_symbolic.controller.file import load_controller, make_controller
from bact_symbolic.errors import InputError
from bact_symbolic.uncertainty.distributions import (
    Samples,
    load_samples_csv,
    load_uncertainty,
    sample_parameters,
)
from bact_symbolic.uncertainty.montecarlo import Statistics, parameter_rows, run_montecarlo, summarize

EXAMPLES = Path(__file__).resolve().parents[1] / "src" / "bact_symbolic" / "data" / "examples"
VARIED = ("K_theta", "K_h", "I_theta", "m", "zeta_theta", "C_Malpha", "C_Lalpha", "C_Mq", "C_Malphadot")


def random_samples(model, count, seed, spread=0.08):
    rng = np.random.default_rng(seed)
    nominal = dict(zip(model.parameter_names, model.parameter_vector(400.0), strict=True))
    values = np.array([[nominal[name] * (1 + spread * rng.standard_normal()) for name in VARIED] for _ in range(count)])
    return Samples(VARIED, values, "test")


def hand_flutter(p, velocity_fps, q_max=1000.0, step=1.0):
    """First crossing of the largest real part of the hand-coded Eq 22 A: a
    1 psf scan, then bisection to 1e-10; (q, frequency Hz) or None."""

    def growth(q):
        values = np.linalg.eigvals(hand_reference.eq22(p, q, velocity_fps)["A"])
        return values[np.argmax(values.real)]

    previous = 0.0
    for q in np.arange(step, q_max + step / 2, step):
        if growth(q).real > 0:
            lo, hi = previous, q
            while hi - lo > 1e-10 * hi:
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if growth(mid).real > 0 else (mid, hi)
            return hi, abs(growth(hi).imag) / (2 * np.pi)
        previous = q
    return None


def hand_parameters(paper_parameters, samples, row):
    return paper_parameters | dict(zip(samples.parameters, samples.values[row], strict=True))


def test_rows_match_a_hand_flutter_solve_of_the_hand_model(model, paper_parameters):
    samples = random_samples(model, 8, seed=11)
    result = run_montecarlo(model, samples, 400.0)
    for row in range(len(samples)):
        q, f = hand_flutter(hand_parameters(paper_parameters, samples, row), 400.0)
        assert result.rows.kind[row] == "flutter"
        np.testing.assert_allclose(result.rows.q_psf[row], q, rtol=1e-5)
        np.testing.assert_allclose(result.rows.frequency_hz[row], f, rtol=1e-5)


def test_batched_solve_equals_single_point_solves(model):
    samples = random_samples(model, 6, seed=4, spread=0.15)
    rows = flutter_rows(model, parameter_rows(model, samples, 400.0), 400.0)
    for row in range(len(samples)):
        single = flutter_point(model.with_parameters(**dict(zip(VARIED, samples.values[row], strict=True))), 400.0)
        assert (rows.kind[row], rows.mode[row]) == (single.kind, single.mode)
        np.testing.assert_allclose(rows.q_psf[row], single.q_psf, rtol=1e-12)
        np.testing.assert_allclose(rows.frequency_hz[row], single.frequency_hz, rtol=1e-12)


def test_divergence_rows_at_low_speed_are_closed_form(model, paper_parameters):
    """At 30 fps every sample diverges where K_theta = q S c C_Malpha."""
    samples = random_samples(model, 5, seed=2)
    result = run_montecarlo(model, samples, 30.0)
    assert result.rows.kind == ("divergence",) * 5
    for row in range(5):
        p = hand_parameters(paper_parameters, samples, row)
        np.testing.assert_allclose(result.rows.q_psf[row], p["K_theta"] / (p["S"] * p["c"] * p["C_Malpha"]), rtol=2e-6)
    assert np.all(result.rows.frequency_hz == 0.0)


def test_every_outcome_is_a_row_in_order(model):
    names = ("K_theta", "zeta_theta")
    nominal = [model.parameters["K_theta"], model.parameters["zeta_theta"]]
    values = np.array([nominal, [20 * nominal[0], nominal[1]], [nominal[0], -0.05], nominal])
    result = run_montecarlo(model, Samples(names, values, "test"), 400.0, q_max_psf=200.0, q_threshold_psf=160.0)
    assert result.rows.kind == ("flutter", "none", "unstable", "flutter")
    payload = result.to_json()
    assert [s["kind"] for s in payload["samples"]] == list(result.rows.kind)
    assert payload["samples"][1]["q_psf"] is None and payload["samples"][2]["q_psf"] == 0.0
    summary = payload["summary"]
    assert summary["counts"] == {"flutter": 2, "divergence": 0, "mass-singularity": 0, "none": 1, "unstable": 1}
    assert summary["q_psf"]["rows"] == 2 and summary["probability_q_below"] == 0.75  # 2 flutter + 1 unstable of 4


def test_the_cdf_figure_counts_what_the_probability_counts(model):
    """The CDF's value just below the threshold is ``probability_q_below``: a sample unstable
    wind-off counts at 0 (the curve left it out: 0.26 drawn against 0.42 in the legend, found
    by review), a singular mass at its q̄."""
    from bact_symbolic.uncertainty.plots import cdf_figure

    names = ("K_theta", "zeta_theta")
    nominal = [model.parameters["K_theta"], model.parameters["zeta_theta"]]
    values = np.array([nominal, [20 * nominal[0], nominal[1]], [nominal[0], -0.05], nominal])
    result = run_montecarlo(model, Samples(names, values, "test"), 400.0, q_max_psf=200.0, q_threshold_psf=160.0)
    curve = cdf_figure(result).axes[0].lines[0]
    q, p = np.asarray(curve.get_xdata()), np.asarray(curve.get_ydata())
    below = p[q < 160.0].max()  # a post step: the value held up to the next sample
    assert below == result.summary.probability_q_below == 0.75 and q[0] == 0.0
    # not drawn past --q-max-psf, where nothing was searched (found by review: flat 5 % of the range beyond it)
    near = run_montecarlo(model, Samples(names, values[[0, 2]], "test"), 400.0, q_max_psf=155.0)
    assert np.asarray(cdf_figure(near).axes[0].lines[0].get_xdata()).max() <= 155.0
    singular = run_montecarlo(model, random_samples(model, 3, seed=8, spread=0.02), 10.0)
    curve = cdf_figure(singular).axes[0].lines[0]
    # the samples, between a start at 0 and an end held at the last value (so one sample is a step)
    np.testing.assert_array_equal(curve.get_xdata()[1:-1], np.sort(singular.rows.q_psf))
    np.testing.assert_array_equal(curve.get_ydata(), [0.0, 1 / 3, 2 / 3, 1.0, 1.0])


def test_figures_with_nothing_to_count_say_so(model):
    """No sample unstable in range drew empty axes with made-up ranges, one sample a bar
    spread over ±0.5 psf (found by review): the panels say there is nothing, one value is one bar."""
    from bact_symbolic.uncertainty.plots import cdf_figure, histogram_figure

    stiff = np.array([[20 * model.parameters["K_theta"]]])
    none = run_montecarlo(model, Samples(("K_theta",), np.repeat(stiff, 3, axis=0), "test"), 400.0, q_max_psf=100.0)
    texts = [t.get_text() for axis in histogram_figure(none).axes for t in axis.texts]
    assert texts == ["no sample became unstable up to 100 psf", "no sample fluttered up to 100 psf"]
    assert [t.get_text() for t in cdf_figure(none).axes[0].texts] == ["no sample became unstable up to 100 psf"]
    one = run_montecarlo(model, Samples(("K_theta",), np.array([[model.parameters["K_theta"]]]), "test"), 400.0)
    top = histogram_figure(one).axes[0]
    (bar,) = top.patches
    assert bar.get_height() == 1 and bar.get_width() < 1e-2 * one.rows.q_psf[0]
    assert "1 sample\n" in top.get_title()


def test_mass_singularity_rows(model):
    samples = random_samples(model, 3, seed=8, spread=0.02)
    result = run_montecarlo(model, samples, 10.0)
    assert result.rows.kind == ("mass-singularity",) * 3
    assert all(mode == "-" for mode in result.rows.mode) and np.all(np.isfinite(result.rows.q_psf))


def test_summary_statistics(model):
    samples = random_samples(model, 40, seed=5)
    result = run_montecarlo(model, samples, 400.0, q_threshold_psf=150.0)
    q = result.rows.q_psf
    s = result.summary
    assert s.q_psf.rows == 40
    np.testing.assert_allclose(s.q_psf.mean, q.mean(), rtol=1e-14)
    np.testing.assert_allclose(s.q_psf.std, q.std(ddof=1), rtol=1e-14)
    np.testing.assert_allclose(s.q_psf.percentiles["5"], np.sort(q)[1] + 0.95 * (np.sort(q)[2] - np.sort(q)[1]))
    assert s.probability_q_below == np.count_nonzero(q < 150.0) / 40
    with pytest.raises(InputError, match="above --q-max-psf"):
        summarize(result.rows, 2000.0)
    # one row has a mean and no sample standard deviation (it was reported as 0)
    one = Statistics.of(np.array([151.2]))
    assert (one.rows, one.mean, one.std) == (1, 151.2, None)


# ------------------------------------------------------------------- input files


def test_samples_csv_round_trip_and_errors(model, tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("# comment\nK_theta, C_Malpha\n1300.5, 0.6\n\n1250, 0.61\n")
    samples = load_samples_csv(path, model)
    assert samples.parameters == ("K_theta", "C_Malpha")
    np.testing.assert_array_equal(samples.values, [[1300.5, 0.6], [1250, 0.61]])
    # a spreadsheet's trailing comma (a last column with no name and no values) is no column
    path.write_text("K_theta,C_Malpha,\n1300.5,0.6,\n1250,0.61\n")
    trailing = load_samples_csv(path, model)
    assert trailing.parameters == ("K_theta", "C_Malpha")
    np.testing.assert_array_equal(trailing.values, [[1300.5, 0.6], [1250, 0.61]])
    cases = {
        "K_theta,\n3000,5\n": "line 2, column 2: a value in the column with no name",
        "K_theta,,m\n3000,,6\n": "line 1, column 2: a column with no name",
        "K_thetaa,C_Malpha\n1,2\n": r"line 1, column 1: unknown parameter 'K_thetaa'; closest: K_theta",
        "K_theta,K_theta\n1,2\n": "given twice",
        "K_theta,V_ref\n1,2\n": r"line 1, column 2: V_ref is the reference speed of the Table 4 column",
        "K_theta\n1\nabc\n": r"line 3, column 1 \(K_theta\): 'abc' is not a number",
        "K_theta\n3_000\n": r"line 2, column 1 \(K_theta\): '3_000' is not a number",
        "K_theta\n\uff13\uff10\n": r"line 2, column 1 \(K_theta\): '\uff13\uff10' is not a number",
        "K_theta\n1e308\n": "1e308 is outside the parameter value range",
        'K_theta\n"3000\n': "line 2: not valid CSV",
        # a quoted field that runs onto the next line: refused by line, not a crash of the line count
        'K_theta,m\n"3000\n",6\n3000,6\n': "line 2: not valid CSV",
        '"K_\ntheta"\n3000\n': "line 1: not valid CSV",
        "K_theta\nnan\n": "line 2, column 1",
        "K_theta,m\n1\n": "line 2: 1 values for 2 columns",
        "K_theta\n": "no sample rows",
        "": "empty file",
    }
    for text, match in cases.items():
        path.write_text(text)
        with pytest.raises(InputError, match=match):
            load_samples_csv(path, model)


def test_uncertainty_file_and_sampling(model, tmp_path):
    path = tmp_path / "u.toml"
    path.write_text(
        "[parameters.K_theta]\ndistribution = 'normal'\nmean = 1000.0\nstd = 50.0\n"
        "[parameters.C_Malpha]\ndistribution = 'uniform'\nlow = 0.5\nhigh = 0.7\n"
        "[parameters.zeta_theta]\ndistribution = 'lognormal'\nrelative_std = 0.5\n"
    )
    laws = load_uncertainty(path, model)
    samples = sample_parameters(laws, 40000, seed=7)
    k, c, z = samples.values.T
    n = len(k)
    assert abs(k.mean() - 1000.0) < 4 * 50 / math.sqrt(n) and abs(k.std() / 50.0 - 1) < 0.03
    assert c.min() >= 0.5 and c.max() <= 0.7 and abs(c.mean() - 0.6) < 4 * 0.2 / math.sqrt(12 * n)
    zeta = model.parameters["zeta_theta"]
    assert z.min() > 0 and abs(z.mean() / zeta - 1) < 0.02 and abs(z.std() / (0.5 * zeta) - 1) < 0.05
    np.testing.assert_array_equal(sample_parameters(laws, 100, 7).values, samples.values[:100])
    # each parameter has its own stream: dropping one leaves the others' draws as they were
    np.testing.assert_array_equal(sample_parameters(laws[1:], 100, 7).values, samples.values[:100, 1:])
    assert not np.array_equal(sample_parameters(laws, 100, 8).values, samples.values[:100])


@pytest.mark.parametrize(
    "text, match",
    [
        ("[parameters.K_thetaa]\ndistribution='normal'\nstd=1\n", "unknown parameter 'K_thetaa'; closest: K_theta"),
        ("[parameters.K_theta]\ndistribution='gauss'\nstd=1\n", 'distribution must be one of .*, got "gauss"'),
        # as the file shows them, not Python's reprs "got None" and "datetime.date(...)" (found by review)
        ("[parameters.K_theta]\nstd=1\n", "no distribution: give distribution = one of normal, uniform, lognormal"),
        ("[parameters.K_theta]\ndistribution='normal'\nstd=1979-05-27\n", "std must be a finite number, got the date"),
        ("[parameters.K_theta]\ndistribution='normal'\n", "exactly one of std and relative_std"),
        ("[parameters.K_theta]\ndistribution='normal'\nstd=-1\n", "must be positive"),
        ("[parameters.K_theta]\ndistribution='lognormal'\nrelative_std=1e300\n", r"relative_std: 1e\+300 is outside"),
        ("[parameters.K_theta]\ndistribution='uniform'\nlow=-1e308\nhigh=1\n", r"low: -1e\+308 is outside"),
        ("[parameters.K_theta]\ndistribution='uniform'\nlow=2\nhigh=1\n", "need low < high"),
        ("[parameters.K_theta]\ndistribution='uniform'\nlow=1\n", "uniform needs high"),
        ("[parameters.K_theta]\ndistribution='normal'\nstd=1\nsigma=2\n", "unknown key"),
        ("[parameters.C_L0]\ndistribution='lognormal'\nstd=1\n", "nonzero mean"),
        ("[parameters.C_L0]\ndistribution='lognormal'\nrelative_std=0.1\n", r"model's value is 0: give mean"),
        ("[parameters.K_theta]\ndistribution='lognormal'\nmean=0\nstd=1\n", r"nonzero mean \(mean = 0 is given\)"),
        ("[parameters.C_L0]\ndistribution='normal'\nrelative_std=0.1\n", "relative_std of a mean of 0"),
        ("[parameters.K_theta\n", "not valid TOML"),
        ("title = 'x'\n", "unknown top-level"),
        ("[parameters.V_ref]\ndistribution='normal'\nstd=1\n", r"\[parameters.V_ref\]: V_ref is the reference"),
    ],
)
def test_uncertainty_file_errors(model, tmp_path, text, match):
    path = tmp_path / "u.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=match):
        load_uncertainty(path, model)


def test_a_draw_outside_the_parameter_range_is_refused(model, tmp_path):
    """The same value a samples file refuses in a cell (±1e6) is refused as a draw (a normal
    law of mean 9e5, std 9e5 ran with half its draws beyond it, found by review)."""
    path = tmp_path / "wide.toml"
    path.write_text("[parameters.K_theta]\ndistribution='normal'\nmean=9e5\nstd=9e5\n")
    laws = load_uncertainty(path, model)
    with pytest.raises(InputError, match=r"^u: \[parameters.K_theta\]: draw \d+ of 20: .* is outside the parameter"):
        sample_parameters(laws, 20, 0, "u")
    narrow = tmp_path / "narrow.toml"
    narrow.write_text("[parameters.K_theta]\ndistribution='normal'\nmean=3000\nstd=300\n")
    assert sample_parameters(load_uncertainty(narrow, model), 20, 0).values.shape == (20, 1)


def test_a_draw_not_positive_for_a_positive_parameter_is_refused(model, tmp_path):
    """A parameter the model declares positive (an augmentation's delay, lag pole, mode
    frequency or mass) gets no draw ≤ 0: the first is named, as a cell of a samples file is."""
    path = tmp_path / "wide.toml"
    path.write_text("[parameters.K_theta]\ndistribution='normal'\nmean=1\nstd=1\n")
    laws = load_uncertainty(path, model)
    draws = laws[0].sample(50, 0)
    first = int(np.argmax(draws <= 0)) + 1
    assert np.any(draws <= 0) and np.all(draws[: first - 1] > 0)
    with pytest.raises(InputError, match=rf"^u: \[parameters.K_theta\]: draw {first} of 50: K_theta must be positive"):
        sample_parameters(laws, 50, 0, "u", positive=("K_theta",))
    assert sample_parameters(laws, 50, 0, "u").values.shape == (50, 1)  # (K_theta itself is not declared positive)


# ------------------------------------------------------------------ command line


def test_cli_json_and_plots(tmp_path, capsys):
    path = tmp_path / "u.toml"
    path.write_text("[parameters.K_theta]\ndistribution = 'normal'\nrelative_std = 0.05\n")
    out = tmp_path / "plots"
    argv = ["montecarlo", "--uncertainty", str(path), "--samples", "30", "--seed", "1", "--q-psf", "150"]
    assert main([*argv, "--json", "--out", str(out)]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert len(payload["samples"]) == 30
    assert set(payload["samples"][0]) == {"q_psf", "frequency_hz", "mode", "kind", "values"}
    assert [s["values"]["K_theta"] for s in payload["samples"]] == _drawn(path, 30, 1)
    assert set(payload["summary"]["q_psf"]["percentiles"]) == {"1", "5", "50", "95", "99"}
    assert 0 <= payload["summary"]["probability_q_below"] <= 1 and payload["seed"] == 1
    assert sorted(p.name for p in out.iterdir() if p.name != ".bact-output") == [
        "montecarlo_cdf.pdf",
        "montecarlo_cdf.png",
        "montecarlo_histogram.pdf",
        "montecarlo_histogram.png",
    ]
    assert main([*argv, "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["samples"] == payload["samples"]  # deterministic with --seed


def test_a_set_value_a_samples_file_replaces_is_refused(tmp_path, capsys):
    """The file's K_theta replaced the --set one in every row, silently (found by review); an
    uncertainty file's law takes the --set value as its default mean, so there both are used."""
    samples = tmp_path / "s.csv"
    samples.write_text("K_theta\n3000\n3100\n")
    assert main(["montecarlo", "--samples-file", str(samples), "--set", "K_theta=2000"]) == 2
    assert capsys.readouterr().err == (
        f"bact: error: --set K_theta=2000: {samples} gives K_theta in every row: set it in one place\n"
    )
    assert main(["montecarlo", "--samples-file", str(samples), "--set", "K_h=2000", "--json"]) == 0
    law = tmp_path / "u.toml"
    law.write_text("[parameters.K_theta]\ndistribution = 'normal'\nrelative_std = 0.05\n")
    capsys.readouterr()
    assert main(["montecarlo", "--uncertainty", str(law), "--samples", "3", "--set", "K_theta=2000", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["distributions"] == ["K_theta: normal, mean 2000, std 100"]


@pytest.mark.parametrize(
    "law, own",
    [("distribution = 'uniform'\nlow = 1.4\nhigh = 1.6", "low and high"),
     ("distribution = 'normal'\nmean = 1.5\nstd = 0.05", "mean"),
     ("distribution = 'lognormal'\nmean = 1.5\nrelative_std = 0.05", "mean")],
)  # fmt: skip
def test_a_set_value_a_law_with_its_own_center_ignores_is_refused(tmp_path, capsys, law, own):
    """Every draw of a uniform law, or of one with its own mean, lay where the file said whatever
    the --set value, silently (found by review)."""
    path = tmp_path / "u.toml"
    path.write_text(f"[parameters.C_Malpha]\n{law}\n")
    argv = ["montecarlo", "--uncertainty", str(path), "--samples", "3", "--json"]
    assert main([*argv, "--set", "C_Malpha=1.0"]) == 2
    assert capsys.readouterr().err == (
        f"bact: error: --set C_Malpha=1.0: {path}: [parameters.C_Malpha] gives its own {own}: "
        "the --set would change no draw: set it in one place\n"
    )
    assert main([*argv, "--set", "C_Lalpha=4.0"]) == 0  # (another parameter's --set stands)
    draws = [row["values"]["C_Malpha"] for row in json.loads(capsys.readouterr().out)["samples"]]
    assert all(1.0 < d < 2.0 for d in draws)


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--samples", "10"], "one of the arguments --samples-file --uncertainty is required"),
        (["--uncertainty", "{u}"], "--uncertainty needs --samples"),
        (["--samples-file", "{u}", "--samples", "3"], "--samples goes with --uncertainty"),
        (["--samples-file", "{u}", "--seed", "3"], "--seed goes with --uncertainty"),
        (["--uncertainty", "{u}", "--samples", "0"], "--samples: 0 is outside the sample count range 1 to 100000000"),
        (["--uncertainty", "{u}", "--samples", "3", "--q-psf", "2000"], "must not exceed --q-max-psf"),
        (["--uncertainty", "{u}", "--samples", "3", "--workers", "2", "--scheduler", "x"], "not allowed with"),
        (["--uncertainty", "{u}", "--samples", "3", "--workers", "0"], "--workers: 0 is outside the worker count"),
        (["--uncertainty", "{u}", "--samples", "3", "--scheduler", "garbage"], "--scheduler: 'garbage' is not a Dask"),
        (["--uncertainty", "{u}", "--samples", "3", "--scheduler", "http://127.0.0.1:1"], "is not a Dask scheduler"),
    ],
)
def test_cli_errors(tmp_path, capsys, argv, match):
    path = tmp_path / "u.toml"
    path.write_text("[parameters.K_theta]\ndistribution = 'normal'\nrelative_std = 0.05\n")
    assert main(["montecarlo", *(a.format(u=path) for a in argv)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bact: error: ") and len(err.strip().splitlines()) == 1
    assert match in err


def test_model_reference_rebuilds_the_model_on_a_worker(model):
    """What a worker gets: the module by name and the model's values; the
    rebuilt model gives the same rows."""
    from bact_symbolic.uncertainty.montecarlo import _MODELS, Chunk, ModelRef, solve_chunk

    reference = ModelRef.of(model)
    assert (reference.module, reference.path) == ("bact_symbolic.generated.bact_linear", reference.path)
    assert dict(reference.values) == dict(zip(model.parameter_names, model.parameter_vector(), strict=True))
    samples = random_samples(model, 4, seed=9)
    vectors = parameter_rows(model, samples, 400.0)
    columns = np.array([model.parameter_names.index(name) for name in samples.parameters])
    chunk = Chunk(reference, vectors[0], columns, samples.values, 400.0, 1000.0, 201, 1e-6)
    np.testing.assert_array_equal(chunk.parameter_vectors, vectors)
    _MODELS.pop(reference, None)  # as in a fresh worker process
    rebuilt = solve_chunk(chunk)
    assert _MODELS[reference] is not model
    direct = flutter_rows(model, chunk.parameter_vectors, 400.0)
    np.testing.assert_array_equal(rebuilt.q_psf, direct.q_psf)
    assert rebuilt.mode == direct.mode


def test_a_default_mean_is_the_value_at_the_speed(model, tmp_path):
    """A Table 4 entry without a mean is centred on the column the run's speed
    takes (the 300 fps column at 300 fps, typed from the paper), not 400 fps's."""
    import paper_tables

    path = tmp_path / "u.toml"
    path.write_text('[parameters.L_t]\ndistribution = "normal"\nrelative_std = 0.01\n')
    for speed in (300.0, 400.0):
        (law,) = load_uncertainty(path, model, speed)
        assert f"mean {paper_tables.with_turbulence(speed)['L_t']:g}" in law.describe(), law.describe()


# ------------------------------------------------------------------ closed loop (--controller)


@pytest.mark.parametrize("name", ["mimo", "digital-delay"])
def test_closed_loop_rows_match_the_hand_closure(model, paper_parameters, tmp_path, name):
    """Each row's closed-loop flutter point against the hand closure of the hand-coded plant
    with that row's parameters (tests/hand_closure.py: a scan and Brent on its eigenvalues)."""
    K = load_controller(controllers.write(tmp_path, name), model)
    samples = random_samples(model, 3, seed=21, spread=0.05)
    result = run_montecarlo(model, samples, 400.0, rtol=1e-10, controller=K)
    assert result.controller == K.source and result.to_json()["controller"] == K.source
    for row in range(len(samples)):
        q, f = hand_closure.flutter(hand_parameters(paper_parameters, samples, row), 400.0, K)
        assert result.rows.kind[row] == "flutter"
        np.testing.assert_allclose(result.rows.q_psf[row], q, rtol=1e-6)
        np.testing.assert_allclose(result.rows.frequency_hz[row], f, rtol=1e-6)
    # and the loop moves them: the open-loop rows are elsewhere (a dropped controller would pass otherwise)
    open_loop = run_montecarlo(model, samples, 400.0)
    assert np.all(np.abs(result.rows.q_psf / open_loop.rows.q_psf - 1) > 0.005)


def test_a_zero_controller_gives_the_open_loop_rows_and_outcomes(model, paper_parameters):
    """u = 0·y: the closed loop is the plant, so every row (flutter, none in range, unstable
    wind-off) is the open loop's, found by another kernel; the probability counts them alike.
    The closed loop's unstable row keeps its pole's frequency and mode, as ``bact flutter
    --controller`` gives them (the open loop's rows have none): the hand plant's at q̄ = 0."""
    names = ("K_theta", "zeta_theta")
    nominal = [model.parameters["K_theta"], model.parameters["zeta_theta"]]
    values = np.array([nominal, [20 * nominal[0], nominal[1]], [nominal[0], -0.05], [0.9 * nominal[0], nominal[1]]])
    data = Samples(names, values, "test")
    K = make_controller(["tei"], ["te_cmd"], [], [], [], [[0.0]])
    closed = run_montecarlo(model, data, 400.0, q_max_psf=200.0, q_threshold_psf=160.0, controller=K)
    opened = run_montecarlo(model, data, 400.0, q_max_psf=200.0, q_threshold_psf=160.0)
    assert closed.rows.kind == opened.rows.kind == ("flutter", "none", "unstable", "flutter")
    np.testing.assert_allclose(closed.rows.q_psf, opened.rows.q_psf, rtol=1e-6)
    found = [0, 1, 3]
    np.testing.assert_allclose(closed.rows.frequency_hz[found], opened.rows.frequency_hz[found], rtol=1e-6)
    assert np.isnan(opened.rows.frequency_hz[2]) and opened.rows.mode[2] == "-"
    hand = np.linalg.eigvals(hand_reference.state_space(hand_parameters(paper_parameters, data, 2), 0.0, 400.0)[0])
    unstable = hand[hand.real > 0]
    assert unstable.size == 2 and closed.rows.mode[2] == "pitch"  # (zeta_theta < 0: the pitch mode, a pair)
    np.testing.assert_allclose(closed.rows.frequency_hz[2], abs(unstable[0].imag) / (2 * np.pi), rtol=1e-9)
    assert closed.summary.probability_q_below == opened.summary.probability_q_below == 0.75
    singular = Samples(("I_theta", "s_htheta"), np.array([[0.0, 0.0]]), "test")  # the structural mass wind-off
    assert run_montecarlo(model, singular, 400.0, controller=K).rows.kind == ("mass-singularity",)


def test_closed_loop_chunks_do_not_change_the_rows(model, tmp_path):
    K = load_controller(controllers.write(tmp_path, "digital-mimo"), model)
    samples = random_samples(model, 7, seed=5)
    whole = run_montecarlo(model, samples, 400.0, controller=K, chunk_rows=7)
    split = run_montecarlo(model, samples, 400.0, controller=K, chunk_rows=3)
    assert whole.rows.kind == split.rows.kind and whole.rows.mode == split.rows.mode
    np.testing.assert_array_equal(whole.rows.q_psf, split.rows.q_psf)


def test_cli_closed_loop(tmp_path, capsys):
    samples = tmp_path / "s.csv"
    samples.write_text("K_theta,C_Malpha\n3000,1.49\n2900,1.55\n")
    K = controllers.write(tmp_path, "static")
    argv = ["montecarlo", "--samples-file", str(samples), "--controller", str(K)]
    assert main([*argv, "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["controller"] == str(K) and [s["kind"] for s in payload["samples"]] == ["flutter", "flutter"]
    assert main(argv) == 0
    assert capsys.readouterr().out.startswith(f"Monte Carlo flutter at 400 fps, closed loop with {K}: 2 samples")
    assert main([*argv[:-1], str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bact: error: ") and "missing.toml" in err and len(err.strip().splitlines()) == 1
    bad = tmp_path / "bad.toml"
    bad.write_text(controllers.CONTROLLERS["static"].replace('"tei"', '"tie"'))
    assert main([*argv[:-1], str(bad)]) == 2
    assert "tie" in capsys.readouterr().err


def test_the_shipped_examples_wind_off_outcomes_are_the_hand_closures(model, paper_parameters):
    """The example uncertainty file with the shipped LQG loop: the loop removes most of the
    pitch mode's structural damping wind-off, so samples with less of it are unstable at
    q̄ = 0. Each row's wind-off stability is the hand closure's, and the rows that are
    stable there have their first instability above where the hand closure is still stable."""
    from bact_symbolic.controller.report_section import EXAMPLE

    laws = load_uncertainty(EXAMPLES / "uncertainty" / "stiffness-and-aero.toml", model, 400.0)
    samples = sample_parameters(laws, 40, 0, "example", model.positive_parameters)
    K = load_controller(EXAMPLE, model)
    result = run_montecarlo(model, samples, 400.0, controller=K)
    assert {"unstable", "divergence"} <= set(result.rows.kind)
    for row in range(len(samples)):
        p = hand_parameters(paper_parameters, samples, row)
        assert (result.rows.kind[row] == "unstable") == (not hand_closure.stable(p, 0.0, 400.0, K)), row
        if result.rows.kind[row] != "unstable":
            q = result.rows.q_psf[row]
            assert hand_closure.stable(p, 0.999 * q, 400.0, K) and not hand_closure.stable(p, 1.001 * q, 400.0, K)


def test_a_closed_loop_run_keeps_no_rows_model(model):
    """Found by review: each row's model stayed alive in a weak-keyed cache whose values held it
    (38 MB a thousand rows); the analyses keep their caches on the model, which then dies."""
    import gc

    from bact_symbolic.model import Model

    K = make_controller(["tei"], ["te_cmd"], [], [], [], [[-0.02]])
    gc.collect()
    before = sum(isinstance(o, Model) for o in gc.get_objects())
    run_montecarlo(model, random_samples(model, 20, seed=3), 400.0, controller=K)
    gc.collect()
    assert sum(isinstance(o, Model) for o in gc.get_objects()) <= before


def _drawn(path, count, seed):
    """The K_theta draws of an uncertainty file, as the package's sampler gives them."""
    import bact_symbolic

    model = bact_symbolic.load_model()
    laws = load_uncertainty(path, model, 400.0)
    return sample_parameters(laws, count, seed, str(path), model.positive_parameters).values[:, 0].tolist()
