"""The discrepancy workflow on data with a hidden effect.

Datasets come from the independent frequency-domain truth model of
``tests/synthetic.py`` (not the package's model, not the fitting models),
with one effect injected at a seeded random magnitude, several conditions
below flutter and noise on magnitude (2 %), phase (1.5°) and statics
(0.01°). The workflow is told nothing: it must name the effect, recover its
parameters within the stated tolerance and remove at least 80 % of the gap.
"""

import json
import subprocess
import sys
import zlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import bact_symbolic
from bact_symbolic.discrepancy import fit
from bact_symbolic.discrepancy.workflow import run
from synthetic import make_truth, theodorsen, write_dataset

EXAMPLE = Path(__file__).parent / "data" / "example-delay"
PAPER_TABLE6 = Path(bact_symbolic.__file__).parent / "data" / "examples" / "paper-table6"

#: Relative tolerances on recovered parameters (absolute in ft for d_ft).
TOLERANCE = {
    "time_delay": {"delay_s": 0.03},
    "control_effectiveness": {"factor": 0.03},
    "control_rate_derivatives": {"C_L_rate": 0.05, "C_M_rate": 0.05},
    # the lower spoiler's, which the paper gives none (its responses are in the data)
    "surface_aerodynamics": {"C_L_delta": 0.02, "C_M_delta": 0.02},
    "structural_damping": {"zeta_h": 0.05, "zeta_theta": 0.05},
    "structural_stiffness": {"factor": 0.01},
    # the data's actuator has a further real pole at 2000 rad/s: the fitted
    # second-order model sits a little off the data's second-order part
    "actuator_dynamics": {"frequency_rad_s": 0.08, "damping_ratio": 0.08, "gain": 0.03},
    "sensor_location": {"d_ft": 0.02},
    "sensor_gain": {"gain": 0.01},
    # the data's mode is coupled inertially and has its own shape
    "structural_mode": {"frequency_hz": 0.02, "damping_ratio": 0.3},
    "unsteady_aerodynamics": {},
    "stability_derivatives": {"factor": 0.01},
    "none": {},
}


def dataset_for(effects, tmp_path: Path, **kwargs):
    """A dataset of the truth model with the effect(s) hidden (``effect:variant`` picks a variant)."""
    paper = bact_symbolic.load_model().parameters.scalars()
    key = "+".join((effects,) if isinstance(effects, str) else effects)
    rng = np.random.default_rng(zlib.crc32(key.encode()))
    truth = make_truth(effects, paper, rng)
    folder = write_dataset(tmp_path / key, truth, rng, q_values=(60.0, 120.0), points=60, **kwargs)
    return truth, folder


def check_parameters(effect: str, fitted: dict, truth: dict) -> None:
    for name, tolerance in TOLERANCE[effect].items():
        if name == "d_ft":
            assert abs(fitted[name] - truth[name]) <= tolerance, (name, fitted[name], truth[name])
        else:
            assert fitted[name] == pytest.approx(truth[name], rel=tolerance), (name, fitted[name], truth[name])
    for label in ("surface", "coefficient", "sensor", "coordinate"):
        if label in truth and label in fitted:
            assert fitted[label] == truth[label]


def mode_is_refused_or_not_fitted(result: dict) -> None:
    """No mode is hidden in these datasets: a structural mode is either not
    fitted (the misfit has no pattern a mode explains) or, where its fit beats
    the paper's model, refused as implausible; its parameters cannot stand in
    for the effect that is there."""
    for row in result["ranking"]:
        if row["effect"] == "structural_mode" and row["evidence"] > 0:
            assert row.get("refused"), row
    assert "structural_mode" not in [e["effect"] for e in result["effects"]]


@pytest.mark.slow
def test_a_long_delay_is_fitted_without_the_pade_bias(tmp_path):
    """30 ms (2 pi f tau = 2.8 at the data's 15 Hz): a [2/2] Padé is 7 deg off in phase there,
    which biased the fit by tens of its sigma and, at 40 ms, brought three false effects
    (found by a blind review); the [4/4] is 0.1 deg off. The exact delay is in the data."""
    paper = bact_symbolic.load_model().parameters.scalars()
    rng = np.random.default_rng(30)
    truth = make_truth("time_delay", paper, rng)
    truth.delay_s = truth.notes["delay_s"] = 0.030
    folder = write_dataset(tmp_path / "delay30ms", truth, rng, q_values=(60.0, 120.0), points=60)
    result = run(folder).to_json()
    assert [e["effect"] for e in result["effects"]] == ["time_delay"], result["effects"]
    fitted, sigma = result["parameters"]["delay_s"], result["uncertainties"]["delay_s"]
    assert abs(fitted - 0.030) <= 3 * sigma and abs(fitted / 0.030 - 1) < 0.005, (fitted, sigma)


@pytest.mark.slow
@pytest.mark.parametrize(
    "case", [e for e in TOLERANCE if e != "none"] + ["stability_derivatives:C_Malpha", "stability_derivatives:C_Lalpha"]
)
def test_hidden_effect_is_named_fitted_and_removes_the_gap(case, tmp_path):
    effect = case.partition(":")[0]
    truth, folder = dataset_for(case, tmp_path)
    out = tmp_path / "out" if effect == "structural_mode" else None
    result = run(folder, out=out).to_json()
    assert result["effect"] == effect, [(r["effect"], r["score"]) for r in result["ranking"][:4]]
    if out is not None:
        # the model folder's parameters carry the units of its manifest (the fitted mode's were "-")
        import tomllib

        listed = tomllib.loads((out / "model" / "parameters.toml").read_text())["parameters"]
        manifest = json.loads((out / "model" / "manifest.json").read_text())["parameters"]
        units = {p["name"]: p["unit"] for p in manifest}
        assert {name: entry["unit"] for name, entry in listed.items()} == {name: units[name] for name in listed}
        assert listed["mode_frequency_hz"]["unit"] == "Hz"
    check_parameters(effect, result["parameters"], truth.notes)
    assert result["gap_after"] <= 0.2 * result["gap_before"], (result["gap_before"], result["gap_after"])
    assert "normalized gap of" not in result["description"]  # (it removed most of the gap: no caveat)
    assert result["noise"]["warning"] is None  # (white noise left: no warning of correlated residuals)
    assert all(e["determined"] for e in result["effects"]) and "do not determine" not in result["description"]
    assert [e["effect"] for e in result["effects"]] == [effect]
    if effect != "structural_mode":
        mode_is_refused_or_not_fitted(result)
    if effect == "unsteady_aerodynamics":
        # The one-lag C(k) fitted to data made with the exact Theodorsen
        # function matches it within 3 % over 1–6 Hz, where the pitch and
        # plunge modes put the information (measured: 1.9 %; 12 % at 15 Hz,
        # beyond what one lag can follow).
        c, velocity = bact_symbolic.load_model().parameters["c"], 380.0
        k = 2 * np.pi * np.geomspace(1.0, 6.0, 50) * c / (2 * velocity)
        A, b = result["parameters"]["lag_amplitude"], result["parameters"]["lag_pole"]
        fitted = 1 - A * 1j * k / (1j * k + b)
        assert np.max(np.abs(fitted - theodorsen(k)) / np.abs(theodorsen(k))) < 0.03


@pytest.mark.slow
def test_no_effect_answers_none(tmp_path):
    _, folder = dataset_for("none", tmp_path)
    result = run(folder, out=tmp_path / "out").to_json()
    assert result["effect"] == "none"
    assert result["effects"] == []
    assert result["gap_before"] < 0.3
    # nothing the criterion supports either: the summary may say that nothing is missing
    assert result["selection"]["supported_below_gap"] == [] and "no effect is missing" in result["description"]
    # its model folder is the paper's model, and says that nothing was fitted (it said "fitted", found by review)
    parameters = (tmp_path / "out" / "model" / "parameters.toml").read_text(encoding="utf-8")
    assert "named no effect" in parameters.splitlines()[0] and "fitted by" not in parameters


@pytest.mark.slow
def test_mode_does_not_stand_in_for_a_rate_derivative(tmp_path, monkeypatch):
    """The upper spoiler's moment rate derivative alone, the case where the
    eight-parameter mode used to win when the true candidate's fit stalled:
    the mode is not fitted or refused, and the rate derivative is named. With
    the rate derivative's fit made to stall (neutral start only, two
    evaluations), the mode still cannot take its place."""
    truth, folder = dataset_for("control_rate_derivatives:us_moment", tmp_path)
    result = run(folder).to_json()
    assert [e["effect"] for e in result["effects"]] == ["control_rate_derivatives"]
    assert result["parameters"]["surface"] == "us"
    assert result["parameters"]["C_M_rate"] == pytest.approx(truth.notes["C_M_rate"], rel=0.05)
    mode_is_refused_or_not_fitted(result)

    task = fit.Fitter.task

    def stalling(self, candidates, starts, held=0):
        made = task(self, candidates, starts, held)
        if candidates[-1].effect_id == "control_rate_derivatives":
            return replace(made, starts=made.starts[:1], max_evaluations=2)
        return made

    monkeypatch.setattr(fit.Fitter, "task", stalling)
    stalled = run(folder).to_json()
    mode_is_refused_or_not_fitted(stalled)


@pytest.mark.slow
def test_two_effects_are_named_in_order(tmp_path):
    truth, folder = dataset_for(("time_delay", "structural_damping"), tmp_path)
    result = run(folder).to_json()
    named = [e["effect"] for e in result["effects"]]
    assert set(named) == {"time_delay", "structural_damping"}, named
    assert result["effects"][0]["effect"] == result["effect"]
    final = result["effects"][-1]
    assert final["gap_after"] <= 0.2 * result["gap_before"]
    for effect in result["effects"]:
        check_parameters(effect["effect"], effect["parameters"], truth.notes)
        assert effect["evidence"] > 0
    # the correlation between the delay and each damping ratio, from the joint fit
    pairs = {(c["first"], c["second"]) for c in result["correlations"]}
    assert len(pairs) == 2 and all(-1 <= c["correlation"] <= 1 for c in result["correlations"])


@pytest.mark.slow
def test_example_from_a_separate_implementation():
    """tests/data/example-delay (see its README): a 4 ms delay."""
    result = run(EXAMPLE).to_json()
    assert result["effect"] == "time_delay"
    assert result["parameters"]["delay_s"] == pytest.approx(0.004, rel=0.03)
    assert result["gap_after"] <= 0.2 * result["gap_before"]
    assert any("delay of" in finding["finding"] for finding in result["where"])


def test_the_figures_draw_each_model_as_a_curve_through_its_predictions():
    """Found by review: the models were drawn at the measured frequencies alone, and on a
    0.5 Hz grid a curve dipped between two peaks. The figure's curve (``frequency_response``
    on a fine grid) holds the channel's own frequencies, and there it is the prediction the
    fit compares with the data (``Predictor``, one batched solve: another path)."""
    from bact_symbolic.discrepancy import report
    from bact_symbolic.discrepancy.dataset import load_dataset
    from bact_symbolic.discrepancy.predict import Predictor

    dataset = load_dataset(EXAMPLE)
    model = bact_symbolic.load_model()
    predicted = Predictor(dataset).frf(model)
    for channel, prediction in zip(dataset.channels, predicted, strict=True):
        grid = report._curve_grid(channel.frequency_hz)
        assert grid.size >= report.CURVE_POINTS and np.all(np.isin(channel.frequency_hz, grid))
        curve = report._curve(model, channel, grid)
        np.testing.assert_allclose(curve[np.isin(grid, channel.frequency_hz)], prediction, rtol=1e-10)


@pytest.mark.slow
def test_a_starting_model_that_is_not_the_papers_is_not_called_so(tmp_path):
    """Found by review: a refit from a fitted model's folder was "the paper's model" in the
    summary and the figures, and its parameters.toml said "Tables 1-5". A --set value (here
    Table 1's own K_theta) makes the start another model, named "starting model"."""
    from bact_symbolic.discrepancy import report

    start = bact_symbolic.load_model(overrides={"K_theta": 3000.0})
    assert report.baseline_label(bact_symbolic.load_model()) == "paper's model"
    assert report.baseline_label(start) == "starting model"
    result = run(PAPER_TABLE6, out=tmp_path / "out", model=start, workers=0)
    summary = (tmp_path / "out" / "summary.md").read_text(encoding="utf-8")
    assert "## Where the starting model and the data disagree" in summary and "paper's model" not in summary
    title = (tmp_path / "out" / "model" / "parameters.toml").read_text(encoding="utf-8").splitlines()[0]
    assert "the starting model's" in title and "Tables 1-5" not in title, title
    assert result.selected  # (the same effects as from the paper's model: the same values)


def test_paper_static_data_name_te_moment_effectiveness_and_cannot_tell_c_malpha_from_the_spring():
    """Table 6, experimental column: the TE pitch increment is about five
    times the model's and the θ_T increment 7 % below it. The workflow names
    the TE moment effectiveness; the θ_T increment fits a C_Mα 7 % smaller
    and a pitch spring 7 % stiffer alike (the static pitch is the moment over
    K_θ − q̄Sc C_Mα, and the rows' q̄ span 112-126 psf), so neither is named
    and the summary says the data cannot tell them apart."""
    result = run(PAPER_TABLE6, workers=0).to_json()
    named = {e["effect"]: e["parameters"] for e in result["effects"]}
    assert set(named) == {"control_effectiveness"}, named
    assert (named["control_effectiveness"]["surface"], named["control_effectiveness"]["coefficient"]) == ("te", "C_M")
    assert 4.0 <= named["control_effectiveness"]["factor"] <= 7.0
    ambiguous = {row["effect"] for row in result["selection"]["ambiguous"]}
    assert ambiguous == {"stability_derivatives[coefficient=C_Malpha]", "structural_stiffness[coordinate=theta]"}
    fits = {row["effect"]: row for row in result["ranking"] if row["variant"].get("coefficient") in (None, "C_Malpha")}
    assert 0.88 <= fits["stability_derivatives"]["parameters"]["factor"] <= 0.97
    assert 1.03 <= fits["structural_stiffness"]["parameters"]["factor"] <= 1.12
    assert fits["structural_stiffness"]["variant"] == {"coordinate": "theta"}  # (static pitch does not see K_h)
    assert result["gap_after"] <= 0.85 * result["gap_before"], (result["gap_before"], result["gap_after"])
    assert "C_Mδ" in result["description"] and "cannot tell apart" in result["description"]
    assert result["gap_resolved"] is False and result["gap_after"] >= 0.3
    assert (
        "This effect leaves a normalized gap of 4.16 (of 5.31; a model that explains the data leaves less than"
        in (result["description"])
    )
    findings = [f["finding"] for f in result["where"]]
    assert any("TE static pitch increment" in f and "times the model's" in f for f in findings)


@pytest.mark.slow
def test_command_line_json_and_outputs(tmp_path):
    out = tmp_path / "out"
    command = [sys.executable, "-m", "bact_symbolic", "discrepancy", str(PAPER_TABLE6), "--json"]
    before = set(Path.cwd().iterdir())
    result = json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)
    assert set(Path.cwd().iterdir()) == before, "nothing may be written without --out"
    for key in ("effect", "description", "parameters", "gap_before", "gap_after", "where", "ranking", "effects"):
        assert key in result
    assert all({"effect", "gap_after", "score"} <= set(row) for row in result["ranking"])
    written = subprocess.run([*command, "--out", str(out)], check=True, capture_output=True, text=True)
    # --json is result.json (found by review: its seconds counted the writing of the outputs too)
    assert json.loads(written.stdout) == json.loads((out / "result.json").read_text(encoding="utf-8"))
    expected = ("summary.md", "result.json", "static.png", "static.pdf", "model/bact_linear.py")
    expected += ("model/parameters.toml", "model/manifest.json", "model/system.toml")
    for name in expected:
        assert (out / name).is_file(), name
    model_source = (out / "model" / "bact_linear.py").read_text()
    assert model_source.startswith("# Generated by bact_symbolic") and "factor_CM_te" in model_source
    assert "TE" in (out / "summary.md").read_text()
    # the folder is a model: its fitted effectiveness factor applies on top of Tables 1-5
    augmented = bact_symbolic.load_model(model_dir=out / "model")
    factor = result["parameters"]["factor"]
    assert augmented.parameters["factor_CM_te"] == pytest.approx(factor, rel=1e-12)
    assert augmented.parameters["C_Mdelta_te"] == bact_symbolic.load_model().parameters["C_Mdelta_te"]
    assert "control_effectiveness" in (out / "model" / "system.toml").read_text()
    flutter = subprocess.run(
        [sys.executable, "-m", "bact_symbolic", "flutter", "--model", str(out / "model"), "--json"],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    assert json.loads(flutter.stdout)["kind"] == "flutter"


def test_refused_dataset_writes_nothing(tmp_path):
    folder = tmp_path / "bad"
    folder.mkdir()
    header = "mach,q_psf,theta_t_deg,delta_te_deg,delta_us_deg,pitch_deg\n"
    (folder / "static.csv").write_text(header + "0.7,-126,1.6,0,0,2.4\n")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "bact_symbolic", "discrepancy", str(folder), "--out", str(out)]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "bact: error: static.csv, line 2, column q_psf: -126 is outside the dynamic pressure range 0 to 2000 psf"
    )
    assert "Traceback" not in done.stderr
    assert not out.exists()


def test_report_has_the_discrepancy_section():
    """The committed report carries the workflow's section with its result on
    the paper's data (the drift tests keep it in step with the code)."""
    import bact_symbolic.generated

    tex = (Path(bact_symbolic.generated.__file__).parent / "report" / "bact-derivation.tex").read_text()
    assert r"\label{sec:discrepancy}" in tex
    assert r"\texttt{control\_effectiveness}" in tex
    assert "figures/discrepancy-static.pdf" in tex


def test_fits_run_in_other_processes_alike():
    """The fits of a round are a map of a picklable function over picklable
    tasks: mapped over a process pool they give what they give in this process."""
    from concurrent.futures import ProcessPoolExecutor

    here = run(PAPER_TABLE6, workers=0).to_json()
    with ProcessPoolExecutor(max_workers=1) as pool:
        there = run(PAPER_TABLE6, workers=0, mapper=lambda f, tasks: pool.map(f, tasks)).to_json()
    assert [e["effect"] for e in there["effects"]] == [e["effect"] for e in here["effects"]]
    for a, b in zip(here["effects"], there["effects"], strict=True):
        assert a["parameters"].keys() == b["parameters"].keys()
        for name, value in a["parameters"].items():
            assert b["parameters"][name] == (value if isinstance(value, str) else pytest.approx(value, rel=1e-9))
    assert there["gap_after"] == pytest.approx(here["gap_after"], rel=1e-9)


def test_flutter_rows_alone_that_several_effects_explain_name_none(tmp_path):
    """Two flutter points (four residuals, 1 % noise) of a wing whose C_Mα is 0.9 of the paper's:
    for this draw of the noise the one-lag unsteady aerodynamics and the structural damping explain
    them about as well (evidence 0.3 apart, "not worth more than a bare mention"): the workflow
    names none and says which it cannot tell apart (it named the one a little ahead)."""
    from bact_symbolic.discrepancy.workflow import AMBIGUOUS_EVIDENCE

    paper = bact_symbolic.load_model().parameters.scalars()
    truth = make_truth("none", paper, np.random.default_rng(3))
    truth.p["C_Malpha"] *= 0.9
    rng = np.random.default_rng(2)
    rows = ["mach,velocity_fps,q_psf,frequency_hz"]
    for velocity in (400.0, 300.0):
        q_f, f_f = truth.flutter(velocity)
        rows.append(f"0.77,{velocity:g},{q_f * (1 + 0.01 * rng.normal()):.4f},{f_f * (1 + 0.01 * rng.normal()):.5f}")
    folder = tmp_path / "flutter-only"
    folder.mkdir()
    (folder / "flutter.csv").write_text("\n".join(rows) + "\n")
    (folder / "dataset.toml").write_text('name = "flutter-only"\nmach = 0.77\n')
    result = run(folder).to_json()
    assert result["effect"] == "none" and result["effects"] == []
    tied = result["selection"]["ambiguous"]
    assert len(tied) >= 2 and tied[0]["evidence"] - tied[-1]["evidence"] <= AMBIGUOUS_EVIDENCE
    assert result["description"].startswith("The data cannot tell apart ")


def test_a_static_row_past_divergence_has_no_model_pitch(tmp_path):
    """A static row at 500 psf, past the wing's static divergence q_D = K_θ/(S c C_Mα) = 426 psf (by
    hand from Tables 1-2): the model has no stable equilibrium there, and the findings say so (it was
    compared with the unstable linear solution, -8.75 deg, as bact equilibrium refuses to give)."""
    import shutil

    p = bact_symbolic.load_model().parameters
    assert p["K_theta"] / (p["S"] * p["c"] * p["C_Malpha"]) < 500.0
    folder = tmp_path / "past-divergence"
    shutil.copytree(PAPER_TABLE6, folder)
    with (folder / "static.csv").open("a") as file:
        file.write("0.77,500,1.5,0,0,0,2\n")
    result = run(folder).to_json()
    static = next(w for w in result["where"] if w["kind"] == "static" and "gap" in w)
    assert "no stable static equilibrium at 500 psf" in static["finding"] and "nan" not in static["finding"]


@pytest.mark.slow
def test_a_delay_on_channels_of_eight_frequencies_is_named(tmp_path):
    """Found by review: with 5-8 frequencies per channel the noise estimate took the response's
    own curvature for noise (0.4 in ln|G| for a true 0.02) and a 5 ms delay went unnamed ("no
    effect is missing"). The generator's hidden delay is the reference."""
    paper = bact_symbolic.load_model().parameters.scalars()
    rng = np.random.default_rng(zlib.crc32(b"sparse-delay"))
    truth = make_truth("time_delay", paper, rng)
    folder = write_dataset(tmp_path / "sparse", truth, rng, q_values=(60.0, 95.0, 120.0), points=8)
    result = run(folder).to_json()
    assert [e["effect"] for e in result["effects"]] == ["time_delay"], result["description"]
    fitted, sigma = result["parameters"]["delay_s"], result["uncertainties"]["delay_s"]
    assert abs(fitted - truth.delay_s) < max(3 * sigma, 1e-5), (fitted, sigma, truth.delay_s)


@pytest.mark.slow
def test_data_the_model_matches_do_not_hide_another_kinds_gap(tmp_path):
    """The flap actuator's frequency 7 % below Table 3's, in frequency responses with static and
    flutter files of the same truth (an actuator moves neither, so the model matches them). As
    the root mean square over the kinds, the total gap was the responses' divided by √3, below
    0.3, and the actuator went unnamed (found by review); the total is the largest kind's, and
    the actuator is named with the truth's frequency."""
    from synthetic import Truth

    paper = bact_symbolic.load_model().parameters.scalars()
    truth = Truth(dict(paper), "actuator_dynamics")
    truth.p["omega_te"] *= 0.93
    rng = np.random.default_rng(zlib.crc32(b"diluted"))
    folder = write_dataset(tmp_path / "diluted", truth, rng, q_values=(60.0, 95.0, 120.0), points=200)
    result = run(folder).to_json()
    gaps = result["gaps_before"]
    assert set(gaps) == {"frf", "static", "flutter", "total"} and gaps["static"] < 0.3 and gaps["flutter"] < 0.3
    assert 0.3 <= gaps["frf"] < 0.3 * np.sqrt(3), gaps  # (a gap the mean over three kinds would dilute)
    assert gaps["total"] == max(gaps["frf"], gaps["static"], gaps["flutter"])
    assert result["effect"] == "actuator_dynamics" and result["parameters"]["surface"] == "te", result["description"]
    fitted, sigma = result["parameters"]["frequency_rad_s"], result["uncertainties"]["frequency_rad_s"]
    assert abs(fitted - truth.p["omega_te"]) <= 3 * sigma, (fitted, sigma, truth.p["omega_te"])


@pytest.mark.slow
def test_a_delay_below_the_resolved_gap_is_said_to_be_supported(tmp_path):
    """A 0.3 ms delay (1.6 deg of phase at the data's 15 Hz, against 1.5 deg of noise) leaves a
    gap below 0.3, where the selection names nothing; its fit still lowers the criterion by far
    more than 2 (0.4 ms did, while the total gap was the mean over the kinds, which diluted the
    responses' 0.38 with the static and flutter files' 0). Found by review on a 0.2 ms delay: the
    summary said "no effect is missing" over a ranking that gave the delay a score of 327. It
    names none but says that the delay is supported, and the delay fitted is the generator's
    within its uncertainty."""
    paper = bact_symbolic.load_model().parameters.scalars()
    rng = np.random.default_rng(zlib.crc32(b"small-delay"))
    truth = make_truth("time_delay", paper, rng)
    truth.delay_s = 0.0003
    folder = write_dataset(tmp_path / "small-delay", truth, rng, q_values=(60.0, 120.0), points=60)
    result = run(folder).to_json()
    assert result["gap_before"] < 0.3 and result["effect"] == "none" and result["effects"] == []
    assert "no effect is missing" not in result["description"], result["description"]
    assert "the data support time_delay" in result["description"], result["description"]
    (best, *_) = result["selection"]["supported_below_gap"]
    assert best["effect"] == "time_delay" and best["evidence"] >= 2
    fitted, sigma = best["parameters"]["delay_s"], best["uncertainties"]["delay_s"]
    assert abs(fitted - 0.0003) <= 3 * sigma, (fitted, sigma)


def _static_rows_with_a_weak_flap_effect(folder: Path, z_squared: float) -> Path:
    """Noise-free static rows of the truth model with the flap's C_Mδ doubled: a baseline and a
    +10 deg flap row at 126 psf, and a row at q̄ = 0 read 3σ high (a misfit no effect of the catalog
    reaches: no aerodynamics at q̄ = 0). σ is stated so that the flap increment's misfit is
    z² = ``z_squared``: Δθ = q̄ S c ΔC_Mδ δ / (K_θ − q̄ S c C_Mα) by hand, compared with σ√2."""
    from synthetic import Truth

    paper = bact_symbolic.load_model().parameters.scalars()
    truth = Truth(dict(paper), "control_effectiveness")
    truth.p["C_Mdelta_te"] *= 2.0
    q, theta_t, delta = 126.0, 1.6, 10.0
    qsc = q * paper["S"] * paper["c"]
    d_theta = np.degrees(qsc * paper["C_Mdelta_te"] * np.radians(delta) / (paper["K_theta"] - qsc * paper["C_Malpha"]))
    sigma = abs(d_theta) / np.sqrt(2 * z_squared)
    rows = ["mach,q_psf,theta_t_deg,delta_te_deg,delta_us_deg,pitch_deg"]
    rows.append(f"0.7,0,{theta_t:g},0,0,{truth.static_pitch_deg(0.0, theta_t, [0.0, 0.0, 0.0]) + 3 * sigma:.9f}")
    for te in (0.0, delta):
        rows.append(f"0.7,{q:g},{theta_t:g},{te:g},0,{truth.static_pitch_deg(q, theta_t, [te, 0.0, 0.0]):.9f}")
    folder.mkdir()
    (folder / "static.csv").write_text("\n".join(rows) + "\n")
    (folder / "dataset.toml").write_text(f'name = "weak flap"\n[noise]\nstatic_pitch_deg = {sigma:.9g}\n')
    return folder


def test_an_effect_whose_evidence_is_a_bare_mention_is_not_named(tmp_path):
    """Found by review: eight RMS values named a sensor location on evidence 1.6, below the 2 that
    the workflow takes elsewhere as "not worth more than a bare mention"; adding nothing (evidence 0)
    was not among the rivals. Three static rows (N = 3) whose flap increment misfits by z² = 3.5:
    the flap's C_Mδ removes it, evidence 3.5 − ln 3 − 2 ln M by hand (M candidates fitted), about 1.
    None is named; at z² = 7.5 (evidence 4 more) the flap is."""
    result = run(_static_rows_with_a_weak_flap_effect(tmp_path / "weak", 3.5)).to_json()
    tried = len(result["ranking"]) - 1  # (the ranking lists none and each candidate fitted)
    best = max(result["ranking"][1:] + result["ranking"][:1], key=lambda row: row.get("evidence", 0.0))
    assert best["effect"] == "control_effectiveness" and best["variant"] == {"surface": "te", "coefficient": "C_M"}
    assert best["evidence"] == pytest.approx(3.5 - np.log(3) - 2 * np.log(tried), abs=1e-3)
    assert 0 < best["evidence"] < 2 and result["gap_before"] >= 0.3
    assert result["effect"] == "none" and result["effects"] == [], result["description"]
    assert [t["effect"] for t in result["selection"]["ambiguous"]] == [
        "control_effectiveness[surface=te,coefficient=C_M]",
        "none",
    ]
    assert "not worth more than a bare mention" in result["description"]
    strong = run(_static_rows_with_a_weak_flap_effect(tmp_path / "strong", 7.5)).to_json()
    assert strong["effect"] == "control_effectiveness"
    assert strong["parameters"]["factor"] == pytest.approx(2.0, rel=1e-3)


def test_static_pitch_in_radians_is_said_and_names_no_undetermined_effect(tmp_path):
    """The paper's Table 6 with its pitch readings in radians (found by review): the summary said
    nothing of the unit and named three effects, each "not determined by the data" (C_Mα at its
    bound). It says the readings may be in radians (1/57.3 of the model's), and a candidate whose
    fitted values are all within one standard deviation of their values without it is refused."""
    import math

    folder = tmp_path / "radians"
    folder.mkdir()
    (folder / "dataset.toml").write_text((PAPER_TABLE6 / "dataset.toml").read_text())
    header, *rows = (PAPER_TABLE6 / "static.csv").read_text().splitlines()
    assert header.endswith(",pitch_deg")
    rows = [row.rpartition(",")[0] + f",{math.radians(float(row.rpartition(',')[2])):.6f}" for row in rows]
    (folder / "static.csv").write_text("\n".join([header, *rows]) + "\n")
    result = run(folder).to_json()
    assert result["effect"] == "none" and result["effects"] == [], result["description"]
    assert result["description"].startswith("The measured static pitch is 1/"), result["description"]
    assert "the readings may be in radians" in result["description"]
    undetermined = [t for t in result["ranking"] if "do not determine it" in (t.get("refused") or "")]
    assert undetermined, result["ranking"]
    # the paper's own readings, in degrees: no such finding, and its effect named as before
    paper = run(PAPER_TABLE6).to_json()
    assert "radians" not in paper["description"] and len(paper["effects"]) == 1


@pytest.mark.slow
def test_a_lower_spoiler_deflected_in_statics_alone_gives_its_moment_not_its_lift(tmp_path):
    """The static pitch sees a surface's moment about the pitch axis and not its lift (the plunge
    takes that): from static data alone the lower spoiler's C_Mδ is found and its C_Lδ is said not
    to be determined by the data, not given a value."""
    paper = bact_symbolic.load_model().parameters.scalars()
    rng = np.random.default_rng(5)
    truth = make_truth("surface_aerodynamics", paper, rng)
    folder = write_dataset(tmp_path / "ls-static", truth, rng, q_values=(60.0,), points=20, flutter=False)
    (folder / "frf.csv").unlink()
    assert "0,0,10," in (folder / "static.csv").read_text()  # (the lower spoiler deflected in one row)
    result = run(folder).to_json()
    assert [e["effect"] for e in result["effects"]] == ["surface_aerodynamics"]
    fitted, sigma = result["parameters"], result["uncertainties"]
    # (the undetermined lift stays at zero, where no start moved it: 0.2 from a start was written, found by review)
    assert sigma["C_L_delta"] is None and fitted["C_L_delta"] == 0.0
    assert "C_Lδ = 0 (not determined by the data)" in result["description"]
    assert abs(fitted["C_M_delta"] - truth.notes["C_M_delta"]) <= 3 * sigma["C_M_delta"]


@pytest.mark.slow
def test_a_mode_above_the_band_is_named_by_its_mass_line(tmp_path):
    """The paper puts the next structural mode above six times the pitch and plunge frequencies:
    at 30 Hz, twice the top of a 0.5-15 Hz band, it shows only as a magnitude misfit growing toward
    the top. It was refused as outside the band, and four effects stood in for it."""
    paper = bact_symbolic.load_model().parameters.scalars()
    rng = np.random.default_rng(11)
    truth = make_truth("structural_mode", paper, rng)
    truth.mode["frequency_hz"] = 30.0
    folder = write_dataset(tmp_path / "mode30", truth, rng, q_values=(60.0, 95.0, 120.0), points=200)
    result = run(folder).to_json()
    assert [e["effect"] for e in result["effects"]] == ["structural_mode"], result["description"]
    fitted, sigma = result["parameters"]["frequency_hz"], result["uncertainties"]["frequency_hz"]
    assert abs(fitted - 30.0) <= 3 * sigma and sigma < 0.1 * fitted, (fitted, sigma)
    assert result["gap_after"] < 0.3 <= result["gap_before"]


@pytest.mark.slow
def test_outputs_made_in_the_worker_are_those_made_here(tmp_path):
    """With a worker process, the FRF figures are drawn partly there and the model folder
    derived there: every file is byte for byte that of a run without workers, the command
    line's footnote on the figures included, and the footnote does change them."""
    from bact_symbolic.analysis.plots import footnote

    paper = bact_symbolic.load_model().parameters.scalars()
    rng = np.random.default_rng(11)
    data = write_dataset(tmp_path / "delay", make_truth("time_delay", paper, rng), rng, points=40)
    with footnote("made with --set C_Malpha=1.3"):
        run(data, out=tmp_path / "here", workers=0)
        result = run(data, out=tmp_path / "there", workers=1)
    run(data, out=tmp_path / "plain", workers=1)
    assert [e.candidate.key for e in result.final.effects] == ["time_delay"]
    here = sorted(p.relative_to(tmp_path / "here") for p in (tmp_path / "here").rglob("*") if p.is_file())
    assert here == sorted(p.relative_to(tmp_path / "there") for p in (tmp_path / "there").rglob("*") if p.is_file())
    assert len([p for p in here if p.name.startswith("frf_")]) == 6  # three conditions, PNG and PDF
    assert not [p for p in here if p.suffix == ".taken"]  # (the markers of who draws which figure, removed)
    assert Path("model/bact_sensitivity.py") in here  # (the whole folder: the fits' models have no such module)
    for name in here:
        a, b = (tmp_path / "here" / name).read_bytes(), (tmp_path / "there" / name).read_bytes()
        if name.name == "result.json":  # (its times differ)
            a, b = (_timeless(json.loads(x)) for x in (a, b))
        assert a == b, name
    for name in (p for p in here if p.suffix == ".png"):
        assert (tmp_path / "there" / name).read_bytes() != (tmp_path / "plain" / name).read_bytes(), name


def test_a_dead_worker_leaves_the_derivations_and_figures_to_this_process(tmp_path):
    """A pool whose worker died refuses all further work (``BrokenProcessPool`` on submit):
    the fits' derivations, the output's model folder and the FRF figures are then made
    here (found by review: the folder's and the figures' submits raised), the figures
    byte for byte those a working worker draws."""
    import os
    from concurrent.futures import BrokenExecutor, ProcessPoolExecutor

    from bact_symbolic.discrepancy import report
    from bact_symbolic.discrepancy.effects import REGISTRY
    from bact_symbolic.discrepancy.workflow import derive_model
    from bact_symbolic.model_folder import LINEAR_MODULE, MANIFEST_NAME

    base = bact_symbolic.load_model()
    delay = frozenset({REGISTRY["time_delay"].augmentation})
    f = np.linspace(1.0, 10.0, 30)
    panel = report.FrfPanel(0, 0, "TE → TEI", "g/deg", f, 1 / f, -f, f, 1 / f, -f, 1.1 / f, -1.1 * f)
    figures = [
        report.FrfFigure(tmp_path / f"{name}-{k}", 2, 1, (panel,), ("measured", "paper's model", "x"), "t", None)
        for name in ("dead", "alive")
        for k in range(3)
    ]
    with ProcessPoolExecutor(max_workers=1) as pool:
        with pytest.raises(BrokenExecutor):
            pool.submit(os._exit, 1).result()
        factory = fit.ModelFactory(base, derive_model, pool)
        factory.prefetch(delay)
        assert set(factory.derived(delay).files) == {LINEAR_MODULE}  # (the fits' derivation: its module alone)
        factory.prefetch_folder(delay)
        assert {LINEAR_MODULE, MANIFEST_NAME} <= set(factory.folder(delay).files)
        dead, rest = report._draw_shared(figures[:3], pool, lambda: ["meanwhile"])
    assert rest == ["meanwhile"] and [paths[0].name for paths in dead] == [f"dead-{k}.png" for k in range(3)]
    with ProcessPoolExecutor(max_workers=1) as pool:
        alive, _ = report._draw_shared(figures[3:], pool, list)
    for here, there in zip(dead, alive, strict=True):
        for a, b in zip(here, there, strict=True):
            assert a.read_bytes() == b.read_bytes()


def _timeless(data):
    """JSON data without its "seconds" keys, at any depth."""
    if isinstance(data, dict):
        return {k: _timeless(v) for k, v in data.items() if k != "seconds"}
    if isinstance(data, list):
        return [_timeless(v) for v in data]
    return data
