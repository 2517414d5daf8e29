"""Findings at measured conditions where the model has no answer: an RMS
point at or above the model's flutter, a zero model RMS, no model flutter
onset near the measured one, a static increment the model does not respond
to. Each is said in words; no NaN or infinity reaches the result."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bact_symbolic import load_model
from bact_symbolic.discrepancy.dataset import load_dataset
from bact_symbolic.discrepancy.gap import RESOLVED_GAP, Comparison, estimate_noise
from bact_symbolic.discrepancy.localize import localize
from bact_symbolic.discrepancy.predict import Predictor
from bact_symbolic.finite import require_finite


@pytest.fixture(scope="module")
def model():
    return load_model()


def findings(folder: Path, files: dict[str, str], model) -> dict[str, list[dict]]:
    folder.mkdir()
    for name, text in files.items():
        (folder / name).write_text(text)
    dataset = load_dataset(folder, model)
    noise = estimate_noise(dataset)
    prediction = Predictor(dataset).predict(model)
    where = localize(dataset, noise, prediction, Comparison(dataset, noise).residuals(prediction), model)
    found = where.to_json()
    require_finite(found, "findings")
    by_kind: dict[str, list[dict]] = {}
    for finding in found:
        by_kind.setdefault(finding["kind"], []).append(finding)
    return by_kind


def test_rms_above_flutter_and_at_zero_q(tmp_path, model):
    rms = "q_psf,velocity_fps,sensor,rms_g\n120,400,tei,0.05\n160,400,tei,0.2\n2000,400,teo,10\n0,400,lei,0.001\n"
    (finding,) = findings(tmp_path / "rms", {"rms.csv": rms}, model)["rms"]
    text = finding["finding"]
    assert "nan" not in text.lower()
    assert "the largest difference is TEI at 120 psf, model/measured = " in text
    assert "the model is unstable (at or above its flutter point) at 160 psf at 400 fps, 2000 psf at 400 fps" in text
    assert "the model's RMS is zero at 0 psf" in text
    assert finding["unstable"] == [{"q_psf": 160.0, "velocity_fps": 400.0}, {"q_psf": 2000.0, "velocity_fps": 400.0}]


def test_rms_only_above_flutter(tmp_path, model):
    (finding,) = findings(tmp_path / "rms", {"rms.csv": "q_psf,velocity_fps,sensor,rms_g\n170,400,tei,0.3\n"}, model)[
        "rms"
    ]
    assert "largest difference" not in finding["finding"] and "unstable" in finding["finding"]


def test_no_model_flutter_near_the_measured_one(tmp_path, model):
    flutter = "mach,velocity_fps,q_psf,frequency_hz\n0.77,1,1e-3,0.05\n0.77,400,150,4.2\n"
    (finding,) = findings(tmp_path / "flutter", {"flutter.csv": flutter}, model)["flutter"]
    assert "1 fps: the model has no flutter onset between 0 and 3 times the measured 0.001 psf" in finding["finding"]
    assert finding["q_percent"][0] is None and finding["frequency_percent"][0] is None
    assert np.isfinite(finding["q_percent"][1]) and np.isfinite(finding["frequency_percent"][1])


def test_a_static_increment_the_model_does_not_respond_to(tmp_path, model):
    """The lower spoiler has no aerodynamic data: the model's LS increment is zero."""
    static = (
        "mach,q_psf,theta_t_deg,delta_te_deg,delta_us_deg,delta_ls_deg,pitch_deg\n"
        "0.77,120,1.4,0,0,0,2.0\n0.77,120,1.4,0,0,10,2.1\n"
    )
    found = findings(tmp_path / "static", {"static.csv": static}, model)["static"]
    (increment,) = [f for f in found if f.get("setting") == "LS"]
    assert "has no counterpart in the model" in increment["finding"] and increment["ratio"] is None


def frf_rows(channels, frequencies) -> str:
    rows = "".join(f"100,400,{i},{o},{f:g},0.01,10\n" for i, o in channels for f in frequencies)
    return "q_psf,velocity_fps,input,output,frequency_hz,magnitude,phase_deg\n" + rows


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, frf",
    [
        # the lower spoiler: the model has no aerodynamic data, so no response at all
        (
            "lower-spoiler",
            frf_rows([("ls", "tei"), ("ls", "pitch"), ("ls", "plunge")], [0.5 + 0.4 * k for k in range(30)]),
        ),
        # the fewest frequencies a channel may have, and grid cells without a channel in the overlay
        ("three-points", frf_rows([("te", "tei"), ("us", "pitch")], [1, 2, 3])),
    ],
)
def test_odd_but_valid_frf_runs_to_the_end_quietly(tmp_path, name, frf):
    """The whole workflow with --out, every Python warning an error: exit 0, nothing on stderr."""
    data = tmp_path / name
    data.mkdir()
    (data / "frf.csv").write_text(frf)
    result = subprocess.run(
        [sys.executable, "-m", "bact_symbolic", "discrepancy", str(data), "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=600, env=os.environ | {"PYTHONWARNINGS": "error"},
    )  # fmt: skip
    assert result.returncode == 0 and result.stderr == "", result.stderr
    assert (tmp_path / "out" / "summary.md").is_file() and (tmp_path / "out" / "residual_map.png").is_file()


def test_a_parameter_the_data_do_not_see_is_not_determined():
    """By hand: residuals r = J x with J = [[2, 0], [0, 0], [0, 0]] see x₀ (σ = 1/2)
    and not x₁: its σ is infinite, where the pseudo-inverse gave 0 ("± 0"); with
    fewer residuals than parameters the directions the data cannot see are
    undetermined too, and a determined combination keeps its finite σ."""
    import math

    from bact_symbolic.discrepancy.fit import covariance

    sigma, _ = covariance(np.array([[2.0, 0.0], [0.0, 0.0], [0.0, 0.0]]), chi_square=0.0, n=3)
    assert sigma[0] == pytest.approx(0.5) and math.isinf(sigma[1])
    sigma, _ = covariance(np.array([[1.0, 1.0, 0.0]]), chi_square=0.0, n=1)
    assert np.all(np.isinf(sigma))  # x₀ and x₁ are seen only as their sum, x₂ not at all
    sigma, _ = covariance(np.array([[1.0, 0.0], [0.0, 3.0]]), chi_square=0.0, n=2)
    np.testing.assert_allclose(sigma, [1.0, 1.0 / 3.0])


def test_an_effect_with_more_parameters_than_data_is_refused(tmp_path):
    """One flutter point (2 residuals): an 8-parameter structural mode fits it
    exactly and used to be named with every parameter "± 0"; it is refused as
    undecidable, and what is named has fewer parameters than residuals."""
    import json

    folder = tmp_path / "one-point"
    folder.mkdir()
    (folder / "dataset.toml").write_text('name = "one point"\nmach = 0.77\n')
    (folder / "flutter.csv").write_text("mach,velocity_fps,q_psf,frequency_hz\n0.77,400,1999,999\n")
    result = subprocess.run(
        [sys.executable, "-m", "bact_symbolic", "discrepancy", str(folder), "--json"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    ranking = {row["effect"]: row for row in data["ranking"]}
    assert "the data cannot decide" in (ranking["structural_mode"].get("refused") or "")
    assert ranking["structural_mode"]["uncertainties"]["frequency_hz"] is None  # not determined, not 0
    for effect in data["effects"]:
        fitted = [name for name, value in effect["uncertainties"].items() if value is not None]
        assert len(fitted) < 2 and "± 0 " not in effect["description"], effect


def test_noise_of_channels_too_short_to_estimate_is_said_to_be_assumed(tmp_path, model):
    """Three points per channel give no second differences to estimate from: the fixed
    0.05 and 3 deg are used, and the noise source says so (it said 'estimated from the
    data'; found by review)."""
    folder = tmp_path / "short"
    folder.mkdir()
    rows = [f"125,400,te,tei,{f},{0.1 + 0.01 * k},{-10.0 * k}" for k, f in enumerate((1.0, 4.0, 8.0))]
    frf = "q_psf,velocity_fps,input,output,frequency_hz,magnitude,phase_deg\n" + "\n".join(rows) + "\n"
    (folder / "frf.csv").write_text(frf)
    noise = estimate_noise(load_dataset(folder, model))
    assert "1 of 1 channels too short to tell: 0.05 and 3 deg assumed" in noise.sources["frf"], noise.sources


def test_a_model_phase_is_drawn_beside_the_measured_one():
    """Each curve unwraps from its own first point: a fitted model was drawn 360° above the
    measured points it fits (found by review). It is shifted by whole turns to sit beside them."""
    from bact_symbolic.discrepancy.report import _beside

    measured = np.linspace(-10.0, -250.0, 60)
    for turns in (-2, -1, 1, 3):
        np.testing.assert_allclose(_beside(measured + 360 * turns + 4.0, measured), measured + 4.0)


def test_a_rise_of_the_gap_is_written_with_the_digits_that_show_it():
    """A candidate refused for raising the gap by 3e-9 read 'from 2.18 to 2.18', and then, with
    every digit, 'from 2.2440427791955053 to 2.2440427791955861' for a fit that never left its
    neutral start (both found by review): a rise below half the summary's last decimal is no
    improvement; a visible one is written to the decimals that show it, at most four."""
    from bact_symbolic.discrepancy.workflow import _gap_rise

    for before, after in ((2.2440427791955053, 2.2440427791955861), (2.1834254807, 2.1834254833)):
        assert _gap_rise(before, after) == f"no improvement: it leaves the total gap at {before:.3f} noise units"
    assert _gap_rise(2.1, 3.4) == "it raises the total gap from 2.10 to 3.40 noise units"
    assert _gap_rise(2.1834, 2.1841) == "it raises the total gap from 2.183 to 2.184 noise units"
    assert _gap_rise(2.1826, 2.1834) == "it raises the total gap from 2.1826 to 2.1834 noise units"


def test_an_effect_whose_values_sit_within_their_uncertainty_of_neutral_is_not_determined():
    """A lag fitted at A = 0.138 ± 10.5, b = 0.005 ± 1.43 (neutral 0 and 0.1), named from an
    unstable row's stand-in, read as a finding (found by review): it is marked undetermined."""
    from bact_symbolic.discrepancy.effects import Candidate
    from bact_symbolic.discrepancy.fit import EffectFit, Estimate

    candidate = Candidate("unsteady_aerodynamics", (), ("lag_amplitude", "lag_pole"))
    loose = (Estimate("lag_amplitude", "-", 0.138, 10.5), Estimate("lag_pole", "-", 0.005, 1.43))
    assert not EffectFit(candidate, loose, (0.0, 0.1)).determined
    tight = (Estimate("lag_amplitude", "-", 0.138, 0.01), Estimate("lag_pole", "-", 0.005, 1.43))
    assert EffectFit(candidate, tight, (0.0, 0.1)).determined
    nan = (Estimate("lag_amplitude", "-", 0.138, float("nan")), Estimate("lag_pole", "-", 0.005, float("nan")))
    assert not EffectFit(candidate, nan, (0.0, 0.1)).determined  # (no uncertainty: nothing shown determined)


def _noisy_dataset(folder: Path, effect: str, points: int, coherence_follows: bool = False, seed: int = 7) -> Path:
    """The hand-coded truth (tests/synthetic.py) with ``effect`` hidden, written with white noise:
    ln|G| + N(0, 0.02·s), phase + N(0, 1.5°·s), s = 1, or with ``coherence_follows`` the coherence
    scale sqrt((1 − γ)/γ)/median of a γ drawn in [0.8, 0.99]."""
    from synthetic import Truth, _inject, write_dataset

    rng = np.random.default_rng(seed)
    truth = Truth(dict(load_model().parameters.scalars()), effect)
    if effect != "none":
        _inject(truth, effect, rng)
    write_dataset(folder, truth, rng, q_values=(60.0, 120.0), points=points, flutter=False)
    if coherence_follows:  # rewrite the noise so that it grows where the coherence is low
        lines = (folder / "frf.csv").read_text().splitlines()
        head, rows = lines[0], [row.split(",") for row in lines[1:]]
        gamma = rng.uniform(0.8, 0.99, len(rows))
        spread = np.sqrt((1 - gamma) / gamma)
        scale = spread / np.median(spread)
        out = [head]
        for row, g, s in zip(rows, gamma, scale, strict=True):
            q, u, inp, outp, f = float(row[0]), float(row[1]), row[2], row[3], float(row[4])
            exact = truth.frf(q, u, np.array([f]))[(inp, outp)][0]
            magnitude = abs(exact) * np.exp(rng.normal(0.0, 0.02 * s))
            phase = np.degrees(np.angle(exact)) + rng.normal(0.0, 1.5 * s)
            out.append(f"{row[0]},{row[1]},{inp},{outp},{f:.6f},{magnitude:.8g},{phase:.4f},{g:.4f}")
        (folder / "frf.csv").write_text("\n".join(out) + "\n")
    return folder


def _median_sigmas(noise) -> tuple[float, float]:
    return float(np.median(np.concatenate(noise.log_magnitude))), float(
        np.degrees(np.median(np.concatenate(noise.phase_rad)))
    )


@pytest.mark.parametrize("points", [8, 60])
def test_the_noise_estimate_is_the_noise_the_data_were_made_with(tmp_path, model, points):
    """White noise of 0.02 in ln|G| and 1.5 deg (the generator's, an independent reference),
    coherence drawn apart from it: the estimate from the data less the paper model's response
    is within three of its sampling deviations of both (1.39/√N relative from N second
    differences, by simulation of white noise), and the coherence is not used (found by review: from the data alone
    the response's curvature raised it 7-10 % on 200 frequencies and 5-30 fold on 5-8, and the
    coherence scaling, which these data do not follow, inflated the residuals of a correct model)."""
    from bact_symbolic.discrepancy.predict import Predictor

    dataset = load_dataset(_noisy_dataset(tmp_path / "clean", "none", points), model)
    noise = estimate_noise(dataset, Predictor(dataset).frf(model))
    magnitude, phase = _median_sigmas(noise)
    bound = 3 * 1.39 / np.sqrt(sum(c.frequency_hz.size - 2 for c in dataset.channels))
    assert abs(magnitude / 0.02 - 1) < bound and abs(phase / 1.5 - 1) < bound, (bound, noise.sources["frf"])
    assert "coherence not used" in noise.sources["frf"] and "one for all channels" in noise.sources["frf"]
    # the paper's model agrees with these data: no gap the workflow would count (at 8 points the
    # estimate's own sampling error, 14 %, leaves a little; at 60, none to speak of)
    residuals = Comparison(dataset, noise).residuals(Predictor(dataset).predict(model))
    assert residuals.gaps().total < (0.1 if points >= 60 else RESOLVED_GAP), residuals.gaps()


def test_the_noise_estimates_own_chance_error_is_in_the_allowance():
    """By hand: two estimates, of 10 and 5 second differences, serving 2 and 1 of 4 points (the
    fourth's σ stated): (2²·(4 + 90/10)/10 + 1²·(4 + 90/5)/5)/4² = 0.6 added to the 2/N of mean
    z²'s chance variance."""
    from bact_symbolic.discrepancy.gap import estimate_variance, excess

    assert estimate_variance(np.array([0, 0, 1, -1]), np.array([10, 5])) == pytest.approx(0.6, rel=1e-15)
    z = np.full(4, 2.0)  # mean z² = 4: 3 − 2·sqrt(2/4 + 0.6) above noise
    assert excess(z, 0.6) == pytest.approx(np.sqrt(3 - 2 * np.sqrt(1.1)), rel=1e-15)
    assert excess(z) == pytest.approx(np.sqrt(3 - 2 * np.sqrt(0.5)), rel=1e-15)


def _one_short_channel(folder: Path, model, seed: int) -> Path:
    """One channel (TE to LEI) of 80 frequencies of the paper's model with white noise
    (tests/synthetic.py's generator, no effect hidden), at 95 psf, and no other data."""
    from synthetic import Truth, write_dataset

    truth = Truth(dict(model.parameters.scalars()), "none")
    write_dataset(folder, truth, np.random.default_rng(seed), q_values=(95.0,), points=80, flutter=False)
    lines = (folder / "frf.csv").read_text().splitlines()
    channel = lines[1].split(",")[2:4]
    kept = [lines[0], *(line for line in lines[1:] if line.split(",")[2:4] == channel)]
    (folder / "frf.csv").write_text("\n".join(kept) + "\n")
    (folder / "static.csv").unlink()
    return folder


@pytest.mark.slow
def test_a_correct_models_gap_on_one_short_channel_is_within_the_estimates_error(tmp_path, model):
    """60 seeds of ``_one_short_channel``: the paper's model's gap with the noise estimate's own
    chance error allowed for reaches ``RESOLVED_GAP`` on no more than 5 (a check on these seeds:
    2 of them do, and 15 of seeds 0-199, 7.5 %; by simulation of pure white noise the plain gap
    does on 11 %, 0.5 % with σ known). The plain gap reaches it on 8 of them (36 of 200), where
    the summary said that no effect of the catalog explained the gap (found by review)."""
    counted = []
    for seed in range(60):
        dataset = load_dataset(_one_short_channel(tmp_path / f"d{seed}", model, seed), model)
        predictor = Predictor(dataset)
        noise = estimate_noise(dataset, predictor.frf(model))
        residuals = Comparison(dataset, noise).residuals(predictor.predict(model))
        counted += [seed] if residuals.frf_gap_within_estimate(noise) >= RESOLVED_GAP else []
    assert len(counted) <= 5, counted


@pytest.mark.slow
def test_a_gap_within_the_estimates_error_is_said_to_show_nothing_missing(tmp_path, model):
    """Seed 16 of ``_one_short_channel``: a gap of 0.37, 0 with the noise estimate's error allowed
    for. Nothing is named, and the summary says the data do not show a missing effect."""
    from bact_symbolic.discrepancy.workflow import run

    result = run(_one_short_channel(tmp_path / "d16", model, 16)).to_json()
    assert result["effects"] == [] and result["gap_before"] >= RESOLVED_GAP, result["gap_before"]
    assert "the data do not show that the model lacks an effect" in result["description"], result["description"]


def test_noise_that_follows_the_coherence_is_scaled_by_it(tmp_path, model):
    """Noise made to grow where the coherence is low, sqrt((1 − γ)/γ): the scaling is taken."""
    from bact_symbolic.discrepancy.predict import Predictor

    dataset = load_dataset(_noisy_dataset(tmp_path / "coh", "none", 60, coherence_follows=True), model)
    noise = estimate_noise(dataset, Predictor(dataset).frf(model))
    assert "scaled point by point by coherence" in noise.sources["frf"], noise.sources["frf"]
    residuals = Comparison(dataset, noise).residuals(Predictor(dataset).predict(model))
    assert residuals.gaps().total < 0.1, residuals.gaps()


def test_a_marginal_structure_has_the_flutter_point_of_the_flutter_analysis(tmp_path, model):
    """A structure with a trace of negative damping (roots at +3e-12 1/s in still
    air, within the 1e-9 1/s that counts as marginal) flutters where
    ``flutter_point`` says; the prediction's own crossing used to test > 0 and
    found the model 'unstable already at q = 0' (no prediction: NaN)."""
    from bact_symbolic.analysis.flutter import flutter_point

    marginal = model.with_parameters(zeta_h=-1e-13, zeta_theta=-1e-13)
    folder = tmp_path / "flutter"
    folder.mkdir()
    (folder / "flutter.csv").write_text("mach,velocity_fps,q_psf,frequency_hz\n0.77,400,150,4.2\n")
    q_psf, frequency_hz = Predictor(load_dataset(folder, marginal)).flutter(marginal)
    expected = flutter_point(marginal, 400.0)
    np.testing.assert_allclose(q_psf[0], expected.q_psf, rtol=1e-5)
    np.testing.assert_allclose(frequency_hz[0], expected.frequency_hz, rtol=1e-5)


def _scaled_dataset(folder: Path, factor: float, change=None, points: int = 60) -> Path:
    """The truth model (tests/synthetic.py) with ``change(truth.p)`` applied, its magnitudes
    written times ``factor`` (180/π: per radian of command, as a units slip gives them)."""
    from synthetic import Truth, write_dataset

    truth = Truth(dict(load_model().parameters.scalars()), "none")
    if change is not None:
        change(truth.p)
    write_dataset(folder, truth, np.random.default_rng(11), q_values=(60.0, 120.0), points=points, flutter=False)
    lines = (folder / "frf.csv").read_text().splitlines()
    rows = [line.split(",") for line in lines[1:]]
    for row in rows:
        row[5] = f"{float(row[5]) * factor:.8g}"
    (folder / "frf.csv").write_text("\n".join([lines[0], *(",".join(row) for row in rows)]) + "\n")
    return folder


def _units_findings(folder: Path, model) -> list[dict]:
    dataset = load_dataset(folder, model)
    noise = estimate_noise(dataset)
    prediction = Predictor(dataset).predict(model)
    where = localize(dataset, noise, prediction, Comparison(dataset, noise).residuals(prediction), model).to_json()
    return [f for f in where if f["kind"] == "frf" and "ratio" in f]


def _times(name: str, factor: float):
    def change(p: dict) -> None:
        p[name] *= factor

    return change


@pytest.mark.parametrize(
    ("case", "factor", "change", "ratio"),
    [
        ("per-radian", 180 / np.pi, None, 180 / np.pi),
        ("pi-over-180", np.pi / 180, None, np.pi / 180),
        ("as-is", 1.0, None, None),
        ("actuator-gain", 1.0, _times("k_te", 0.94), None),
        ("flap-moment", 1.0, _times("C_Mdelta_te", 4.0), None),
        ("both-actuators", 1.0, lambda p: p.update(k_te=p["k_te"] * 0.5, k_us=p["k_us"] * 0.5), None),
    ],
)
def test_magnitudes_per_radian_are_said_to_be_so(tmp_path, model, case, factor, change, ratio):
    """Found by review: magnitudes per radian (57.3 times the model's on every channel) were fitted
    as four effects at the bounds of their ranges. Every channel's magnitudes about 180/π (or π/180)
    times the model's give one finding that says so; real effects (an actuator gain 0.94 or both
    halved, the flap's C_Mδ times 4) give none."""
    found = _units_findings(_scaled_dataset(tmp_path / case, factor, change), model)
    if ratio is None:
        assert found == [], found
    else:
        (finding,) = found
        assert finding["ratio"] == pytest.approx(ratio, rel=0.01)
        assert "per radian" in finding["finding"] or "radians" in finding["finding"]


@pytest.mark.slow
def test_the_summary_opens_with_the_units_note(tmp_path):
    """The note leads the description, before whatever the fits then make of such data."""
    from bact_symbolic.discrepancy.workflow import run

    result = run(_scaled_dataset(tmp_path / "per-radian", 180 / np.pi, points=8)).to_json()
    assert result["description"].startswith("The measured frequency-response magnitudes are 57."), result["description"]
    assert "the data may be per radian of command" in result["description"]


def _correlated_dataset(folder: Path, noise_toml: str = "", points: int = 60) -> Path:
    """The paper's wing without an effect (tests/synthetic.py), its frequency-response noise a mean
    over 5 neighbouring frequencies of the same 0.02 in ln|G| and 1.5 deg (as spectra averaged over
    neighbouring lines are); ``noise_toml`` appended to dataset.toml."""
    from synthetic import Truth, write_dataset

    truth = Truth(dict(load_model().parameters.scalars()), "none")
    write_dataset(folder, truth, np.random.default_rng(5), q_values=(60.0, 120.0), points=points, correlated=5)
    if noise_toml:
        with (folder / "dataset.toml").open("a") as file:
            file.write(noise_toml)
    return folder


def test_the_frequency_response_noise_can_be_stated(tmp_path, model):
    """Noise correlated over 5 frequencies (boxcar weights 1/√5: lag correlations 0.8 and 0.6) has
    second differences of variance (6 − 8·0.8 + 2·0.6) σ² = 0.8 σ², where white noise has 6 σ²: the
    estimate from them is √(0.8/6) = 0.37 of the truth (found by review: 0.0074 for 0.02, and false
    effects followed). dataset.toml [noise] frf_log_magnitude and frf_phase_deg state it; one stated
    replaces its part of the estimate alone."""
    dataset = load_dataset(_correlated_dataset(tmp_path / "estimated"), model)
    magnitude, phase = _median_sigmas(estimate_noise(dataset, Predictor(dataset).frf(model)))
    assert magnitude / 0.02 == pytest.approx(np.sqrt(0.8 / 6), rel=0.25) and phase / 1.5 < 0.6, (magnitude, phase)
    stated = "[noise]\nfrf_log_magnitude = 0.02\nfrf_phase_deg = 1.5\n"
    dataset = load_dataset(_correlated_dataset(tmp_path / "stated", stated), model)
    noise = estimate_noise(dataset, Predictor(dataset).frf(model))
    np.testing.assert_array_equal(np.concatenate(noise.log_magnitude), 0.02)
    np.testing.assert_allclose(np.concatenate(noise.phase_rad), np.radians(1.5), rtol=1e-15)
    assert noise.sources["frf"].count("stated in dataset.toml") == 2, noise.sources
    dataset = load_dataset(_correlated_dataset(tmp_path / "half", "[noise]\nfrf_phase_deg = 1.5\n"), model)
    noise = estimate_noise(dataset, Predictor(dataset).frf(model))
    np.testing.assert_allclose(np.concatenate(noise.phase_rad), np.radians(1.5), rtol=1e-15)
    assert np.median(np.concatenate(noise.log_magnitude)) == pytest.approx(magnitude, rel=1e-12)
    assert "estimated from the data" in noise.sources["frf"] and "1.5 deg (stated" in noise.sources["frf"]


@pytest.mark.slow
def test_correlated_residuals_are_warned_of_and_stated_noise_names_nothing(tmp_path):
    """The correlated noise above, no effect in the data: from the estimate the residuals' second
    differences correlate well above white noise's −2/3 (−0.5 for a mean over 5 frequencies, by
    the boxcar's weights), and the summary warns of it (found by review: two such datasets named
    false effects, unwarned). With the noise stated as the generator made it, nothing is named, and
    the warning says that the evidence, which takes the residuals as independent, overstates; white
    noise is not warned of."""
    from bact_symbolic.discrepancy.workflow import run

    estimated = run(_correlated_dataset(tmp_path / "estimated")).to_json()
    assert estimated["noise"]["warning"] and "correlated from one frequency to the next" in estimated["description"]
    stated = "[noise]\nfrf_log_magnitude = 0.02\nfrf_phase_deg = 1.5\n"
    result = run(_correlated_dataset(tmp_path / "stated", stated)).to_json()
    assert result["effect"] == "none" and result["effects"] == [], result["description"]
    assert "its evidence overstates what the data show" in result["noise"]["warning"]
    white = run(_noisy_dataset(tmp_path / "white", "none", 60)).to_json()
    assert white["noise"]["warning"] is None, white["noise"]


@pytest.mark.parametrize(
    ("gaps", "trend"),
    [
        ((7.36, 5.79, 4.95), "shrinks with q̄ (to 0.67 of it from 60 to 120 psf)"),  # 4.95/7.36 by hand
        ((1.0, 1.5, 2.0), "grows with q̄ (2 times from 60 to 120 psf)"),
        ((148.56, 148.58, 148.57), "is about the same at every q̄"),
        ((2.42, 2.43, 2.51), "is about the same at every q̄"),
        ((3.0, 1.0, 3.0), "does not follow q̄ steadily"),
        ((0.02, 0.05, 0.09), "is about the same at every q̄"),  # (all below 0.1: none resolved)
    ],
)
def test_the_gap_by_condition_is_said_to_follow_q_as_it_does(gaps, trend):
    """Found by review: gaps of 7.36, 5.79 and 4.95 at 60, 95 and 120 psf, falling steadily, read
    'the gap does not follow q̄' (the rule asked for a factor 1.5)."""
    from bact_symbolic.discrepancy.localize import q_trend

    assert q_trend([60.0, 95.0, 120.0], list(gaps)) == trend


def test_the_total_gap_is_the_largest_kinds_and_the_contradiction_rule_the_kinds_together():
    """By hand: the total is the largest kind's gap (NaN if any is; 0 with no kind), and a fit is
    refused as a contradiction when a kind's gap grows by more than 0.3, or the kinds' root mean
    square grows; of one kind, the message speaks of the total gap (found by the diff review)."""
    import math
    from types import SimpleNamespace

    from bact_symbolic.discrepancy.gap import Gaps
    from bact_symbolic.discrepancy.workflow import _contradicts

    assert Gaps.of({"frf": 0.4, "static": 0.0, "flutter": 0.1}).total == 0.4
    assert math.isnan(Gaps.of({"frf": 1.0, "static": math.nan}).total)
    assert math.isnan(Gaps.of({"frf": math.nan, "static": 1.0}).total)
    assert Gaps.of({}).total == 0.0
    assert Gaps.of({"frf": 3.0, "static": 4.0}).root_mean_square == pytest.approx(math.sqrt(12.5), rel=1e-15)

    def fit(**gaps):
        return SimpleNamespace(gaps=Gaps.of(gaps))

    # frf mended, static 0.2 worse (within 0.3) and now the largest: together they fell (0.95 -> 0.83)
    assert _contradicts(fit(frf=1.0, static=0.9), fit(frf=0.4, static=1.1)) is None
    # static 0.29 worse while frf moved by rounding: together they rose
    refused = _contradicts(fit(frf=2.0, static=0.0), fit(frf=1.99, static=0.29))
    assert refused == "it raises the kinds' root-mean-square gap from 1.41 to 1.42 noise units", refused
    assert _contradicts(fit(frf=2.0, static=0.0), fit(frf=0.1, static=0.35)).startswith("it contradicts the static")
    assert _contradicts(fit(frf=1.0), fit(frf=1.2)) == "it raises the total gap from 1.00 to 1.20 noise units"
    assert _contradicts(fit(static=0.9, frf=0.5), fit(static=0.2, frf=0.5)) is None
