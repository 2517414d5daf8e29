"""Other systems of the family, declared in a system file and derived into a
model folder inside the test: the analyses, the command line and the
discrepancy predictor run on them with no other code change.

The variant copies the shipped file, adds an accelerometer (``mid``) and a
fourth surface (``fs``, with its values in the file), and removes the lower
spoiler. References: acceleration is linear in station (Eq 25), so a sensor
midway between two others gives the mean of their responses; the lower
spoiler has no aerodynamic data and no inertial coupling, so removing it
leaves every other channel unchanged; and hand computations of the augmented
models (tests/synthetic.py).
"""

import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import bact_symbolic
import hand_reference
from bact_symbolic.analysis.equilibrium import static_equilibrium
from bact_symbolic.analysis.flutter import flutter_point, flutter_rows
from bact_symbolic.analysis.frequency import frequency_response
from bact_symbolic.analysis.turbulence import rms_response
from bact_symbolic.derivation import generate
from bact_symbolic.derivation.system import default_system_file
from bact_symbolic.discrepancy.localize import modal_band
from bact_symbolic.errors import InputError
from synthetic import Truth

SHIPPED = default_system_file().read_text(encoding="utf-8")
LOWER_SPOILER = """[surfaces.ls]
label = "lower spoiler"
abbreviation = "LS"
latex = '\\mathrm{LS}'
"""
NEW_SENSOR = """[sensors.mid]
label = "mid-chord inboard accelerometer"
abbreviation = "MID"
latex = '\\mathrm{MID}'
side = "inboard"
"""
#: A fourth surface: a copy of the TE table under a new name, with values of its own.
FOURTH_SURFACE = """[surfaces.fs]
label = "further flap"
abbreviation = "FS"
latex = '\\mathrm{FS}'
values = { s_hdelta = 0.001, s_thetadelta = 0.0006, C_Ldelta = 0.3, C_Mdelta = -0.05, C_Ldeltadot = 0.0, \
C_Mdeltadot = 0.0, k = 1.0, zeta = 0.6, omega = 150.0 }
"""
FREQUENCIES_HZ = np.linspace(0.5, 12.0, 47)


def derive_folder(text: str, folder: Path) -> Path:
    """``bact derive --system F --out D`` (in this process)."""
    system_file = folder.with_suffix(".toml")
    system_file.write_text(text, encoding="utf-8")
    assert generate.main(["--system", str(system_file), "--out", str(folder)]) == 0
    return folder


@pytest.fixture(scope="module")
def variant_dir(tmp_path_factory):
    assert LOWER_SPOILER in SHIPPED
    text = SHIPPED.replace(LOWER_SPOILER, FOURTH_SURFACE).replace("[sensors.teo]", NEW_SENSOR + "\n[sensors.teo]")
    return derive_folder(text, tmp_path_factory.mktemp("variant") / "model")


@pytest.fixture(scope="module")
def paper():
    return bact_symbolic.load_model()


@pytest.fixture(scope="module")
def variant(variant_dir, paper):
    middle = (paper.parameters["d_lei"] + paper.parameters["d_tei"]) / 2
    return bact_symbolic.load_model(model_dir=variant_dir, overrides={"d_mid": middle})


def test_folder_holds_the_model_and_its_manifest(variant_dir):
    names = {p.name for p in variant_dir.iterdir()}
    assert {"bact_linear.py", "manifest.json", "system.toml", "parameters.toml"} <= names
    manifest = json.loads((variant_dir / "manifest.json").read_text())
    assert [s["name"] for s in manifest["surfaces"]] == ["te", "us", "fs"]
    assert [s["name"] for s in manifest["sensors"]] == ["lei", "leo", "tei", "mid", "teo"]
    units = {p["name"]: p["unit"] for p in manifest["parameters"]}
    assert units["d_mid"] == "ft" and units["C_Ldelta_fs"] == "1/rad" and units["omega_fs"] == "rad/s"
    known = {p["name"]: p["value_known"] for p in manifest["parameters"]}
    assert known["d_mid"] is False and known["C_Mdelta_fs"] is True and known["K_h"] is True
    assert "SymPy" in manifest["generated_by"]["toolchain"]
    assert "ls" not in (variant_dir / "bact_linear.py").read_text().split("SURFACE_NAMES = ")[1].split("\n")[0]


def test_names_come_from_the_model(variant):
    assert variant.surface_names == ("te", "us", "fs")
    assert variant.sensor_names == ("lei", "leo", "tei", "mid", "teo")
    assert variant.input_names == ("te_cmd", "us_cmd", "fs_cmd", "eta")
    assert variant.output_units["mid"] == "g"
    assert variant.state_names[-2:] == ("turbulence_1", "turbulence_2") and len(variant.state_names) == 12


def test_a_missing_value_is_refused_by_name(variant_dir):
    with pytest.raises(InputError, match=r"without a value: d_mid"):
        bact_symbolic.load_model(model_dir=variant_dir)
    with pytest.raises(InputError, match=r"unknown parameter 'd_midd' \(did you mean d_mid"):
        bact_symbolic.load_model(model_dir=variant_dir, overrides={"d_midd": 0.1})


def test_sensor_midway_gives_the_mean_response(variant):
    response = frequency_response(variant, 125.0, 400.0, FREQUENCIES_HZ)
    channel = {name: response.response[:, k, :] for k, name in enumerate(response.outputs)}
    np.testing.assert_allclose(channel["mid"], (channel["lei"] + channel["tei"]) / 2, rtol=1e-12, atol=1e-15)


def test_removing_the_lower_spoiler_leaves_other_channels(variant, paper):
    """The variant has no LS and a new FS: the TE and US channels are the paper model's."""
    ours = frequency_response(variant, 125.0, 400.0, FREQUENCIES_HZ, ("te", "us"), ("lei", "leo", "tei", "teo"))
    theirs = frequency_response(paper, 125.0, 400.0, FREQUENCIES_HZ, ("te", "us"), ("lei", "leo", "tei", "teo"))
    np.testing.assert_allclose(ours.response, theirs.response, rtol=1e-12, atol=1e-16)
    # the fourth surface moves the wing: it has values of its own
    fs = frequency_response(variant, 125.0, 400.0, FREQUENCIES_HZ, "fs", "tei").magnitude
    assert fs.max() > 1e-3


def test_analyses_run_on_the_variant(variant, paper):
    ours = flutter_point(variant, 400.0)
    theirs = flutter_point(paper, 400.0)
    # the fourth surface adds inertial coupling only through its actuator-driven motion: flutter is the wing's
    assert ours.kind == "flutter" and ours.q_psf == pytest.approx(theirs.q_psf, rel=1e-9)
    assert ours.mode == theirs.mode
    moved = static_equilibrium(variant, 120.0, 1.0, {"fs": 5.0})
    still = static_equilibrium(variant, 120.0, 1.0)
    assert moved.pitch_deg != pytest.approx(still.pitch_deg) and set(moved.deflections_deg) == {"te", "us", "fs"}
    rms = rms_response(variant, 120.0)
    assert set(rms.rms_g) == set(variant.sensor_names)
    assert rms["mid"] < max(rms["lei"], rms["tei"])


def test_command_line_on_the_variant(variant_dir, paper):
    middle = (paper.parameters["d_lei"] + paper.parameters["d_tei"]) / 2

    def bact(*argv):
        done = subprocess.run(
            [sys.executable, "-m", "bact_symbolic", *argv], capture_output=True, text=True, check=False
        )
        return done.returncode, done.stdout, done.stderr

    code, out, _ = bact("frf", "--model", str(variant_dir), "--set", f"d_mid={middle}", "--output", "mid",
                        "--input", "fs", "--q-psf", "125", "--points", "5", "--json")  # fmt: skip
    assert code == 0 and json.loads(out)["output"] == "mid"
    code, out, _ = bact("equilibrium", "--model", str(variant_dir), "--set", "d_mid=0", "--q-psf", "120",
                        "--theta-t-deg", "1", "--delta-fs-deg", "3", "--json")  # fmt: skip
    assert code == 0 and json.loads(out)["delta_fs_deg"] == 3.0
    code, _, err = bact("equilibrium", "--model", str(variant_dir), "--set", "d_mid=0", "--q-psf", "120",
                        "--theta-t-deg", "1", "--delta-ls-deg", "3")  # fmt: skip
    assert code == 2 and "unrecognized arguments: --delta-ls-deg" in err
    code, _, err = bact("frf", "--model", str(variant_dir), "--q-psf", "125")
    assert code == 2 and err.strip() == (
        "bact: error: model parameter(s) without a value: d_mid "
        "(give them with --set NAME=VALUE, or overrides= in Python)"
    )
    code, out, _ = bact("sensitivity", "--model", str(variant_dir), "--set", "d_mid=0", "--json")
    sensitivities = json.loads(out)["parameters"]
    assert code == 0 and "C_Ldelta_fs" in sensitivities and "C_Ldelta_ls" not in sensitivities
    assert sensitivities["K_theta"]["normalized"] > 0.5
    code, _, err = bact("flutter", "--model", str(variant_dir.parent))
    assert code == 2 and "not a model folder" in err and "Traceback" not in err


def test_discrepancy_predictor_runs_on_the_variant(variant, tmp_path):
    from bact_symbolic.discrepancy.dataset import load_dataset
    from bact_symbolic.discrepancy.predict import Predictor

    folder = tmp_path / "data"
    folder.mkdir()
    f = np.array([1.0, 3.0, 5.0])
    rows = ["q_psf,velocity_fps,input,output,frequency_hz,magnitude,phase_deg"]
    rows += [f"100,400,te,tei,{x},0.01,10" for x in f]
    (folder / "frf.csv").write_text("\n".join(rows) + "\n")
    (folder / "static.csv").write_text(
        "mach,q_psf,theta_t_deg,delta_te_deg,delta_us_deg,pitch_deg\n0.77,120,1.4,0,0,2.0\n0.77,120,1.4,5,0,2.1\n"
    )
    (folder / "flutter.csv").write_text("mach,velocity_fps,q_psf,frequency_hz\n0.77,400,150,4.1\n")
    prediction = Predictor(load_dataset(folder)).predict(variant)
    direct = frequency_response(variant, 100.0, 400.0, f, "te", "tei").response[:, 0, 0]
    np.testing.assert_allclose(prediction.frf[0], direct, rtol=1e-10)
    equilibrium = static_equilibrium(variant, 120.0, 1.4, {"te": 5.0})
    assert prediction.static_pitch_deg[1] == pytest.approx(equilibrium.pitch_deg, rel=1e-12)
    assert prediction.flutter_q_psf[0] == pytest.approx(flutter_point(variant, 400.0).q_psf, rel=1e-5)


@pytest.fixture(scope="module")
def augmented_dirs(tmp_path_factory):
    root = tmp_path_factory.mktemp("augmented")
    mode = derive_folder(SHIPPED + "\n[augmentations]\nstructural_mode = {}\n", root / "mode")
    lag = derive_folder(SHIPPED + "\n[augmentations]\ncirculatory_lags = { count = 1 }\n", root / "lag")
    return mode, lag


def test_mode_augmented_model_shows_its_mode(augmented_dirs):
    """Through --model: a further mode at 11 Hz puts a resonance into the TEI
    response that the paper's model does not have."""
    mode_dir, _ = augmented_dirs
    values = ["mode_frequency_hz=11", "mode_damping_ratio=0.02", "mode_phi_h=0.05", "mode_phi_theta=0.05",
              "mode_phi_h_inboard=0.3", "mode_phi_theta_inboard=0.3"]  # fmt: skip
    command = [sys.executable, "-m", "bact_symbolic", "frf", "--q-psf", "100", "--f-min-hz", "6", "--f-max-hz", "16"]
    command += ["--points", "201", "--json"]
    with_mode = subprocess.run(
        [*command, "--model", str(mode_dir), *(a for v in values for a in ("--set", v))],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    without = subprocess.run(command, capture_output=True, text=True, check=True)
    f = np.array(json.loads(with_mode.stdout)["frequency_hz"])
    ratio = np.array(json.loads(with_mode.stdout)["magnitude"]) / np.array(json.loads(without.stdout)["magnitude"])
    peak = f[np.argmax(ratio)]
    assert abs(peak - 11.0) < 0.3 and ratio.max() > 3.0
    assert np.all(np.abs(ratio[f < 7.0] - 1) < 0.3)


@pytest.mark.parametrize("q_psf, velocity_fps", [(0.0, 400.0), (125.0, 400.0), (150.0, 300.0)])
def test_a_neutral_mode_is_none_of_the_modes_the_data_see(augmented_dirs, paper, paper_parameters, q_psf, velocity_fps):
    """At its neutral values the further mode (30 Hz) couples to nothing and
    no output sees it: the band of the model's own modes is that of the
    paper's pitch and plunge (the hand Eq 22), as for the shipped model; it
    was 3.3-30 Hz, and the discrepancy workflow refused a real mode inside it."""
    hand = np.linalg.eigvals(hand_reference.eq22(paper_parameters, q_psf, velocity_fps)["A"])
    hand_hz = np.sort(np.abs(hand[hand.imag > 0].imag)) / (2 * math.pi)
    mode = bact_symbolic.load_model(model_dir=augmented_dirs[0])
    assert "xi" in mode.aeroelastic_states
    for model in (mode, paper):
        assert modal_band(model, q_psf, velocity_fps) == pytest.approx((hand_hz[0], hand_hz[-1]), rel=1e-9)
    # with a mode shape the outputs see the mode: it is one of the model's own
    seen = mode.with_parameters(mode_phi_h_inboard=0.3)
    assert modal_band(seen, q_psf, velocity_fps)[1] == pytest.approx(30.0, rel=0.01)


@pytest.mark.slow
def test_the_neutral_mode_variant_finds_a_hidden_mode(augmented_dirs, tmp_path):
    """The discrepancy workflow on data with a hidden structural mode
    (tests/synthetic.py) names and fits it on the neutral-mode variant as on
    the paper's model."""
    from test_discrepancy_workflow import check_parameters, dataset_for

    from bact_symbolic.discrepancy.workflow import run

    truth, folder = dataset_for("structural_mode", tmp_path)
    result = run(folder, model=bact_symbolic.load_model(model_dir=augmented_dirs[0])).to_json()
    assert [e["effect"] for e in result["effects"]] == ["structural_mode"], result["ranking"][:3]
    check_parameters("structural_mode", result["parameters"], truth.notes)
    assert result["gap_after"] <= 0.2 * result["gap_before"]


def test_lag_augmented_flutter_agrees_with_hand_det_zero(augmented_dirs, paper):
    """Flutter of the lag-augmented model (its lag state couples to the wing,
    so the aeroelastic block includes it) against det Z(iω; q̄) = 0 of the
    hand frequency-domain model with C(k) = 1 − A ik/(ik + b)."""
    _, lag_dir = augmented_dirs
    A, b = 0.35, 0.15
    model = bact_symbolic.load_model(model_dir=lag_dir, overrides={"lag_amplitude_1": A, "lag_pole_1": b})
    assert "lag_1" in model.aeroelastic_states
    ours = flutter_point(model, 400.0)
    truth = Truth(paper.parameters.scalars(), circulatory=lambda k: 1 - A * 1j * k / (1j * k + b))
    q_hand, f_hand = truth.flutter(400.0, ours.q_psf * 1.02, 2 * math.pi * ours.frequency_hz)
    assert ours.kind == "flutter"
    assert ours.q_psf == pytest.approx(q_hand, rel=1e-5)
    assert ours.frequency_hz == pytest.approx(f_hand, rel=1e-5)
    # and the lag moves flutter: the paper's model flutters elsewhere
    assert abs(ours.q_psf - flutter_point(paper, 400.0).q_psf) > 1.0


def test_a_lag_pole_or_mode_must_be_positive(augmented_dirs, tmp_path):
    """A lag pole of 0 makes the lag an integrator whose root sits at 0 for
    every q̄ (flutter called it divergence at 150 psf, of the lag), a mode of
    no mass or a negative frequency is none: such values are refused where
    they enter, --set, the API, the folder's parameter file, samples."""
    from bact_symbolic.uncertainty.distributions import Samples, load_samples_csv, load_uncertainty
    from bact_symbolic.uncertainty.montecarlo import run_montecarlo

    mode_dir, lag_dir = augmented_dirs
    command = [sys.executable, "-m", "bact_symbolic", "flutter", "--model", str(lag_dir)]
    for value in ("0", "-0.1"):
        done = subprocess.run([*command, "--set", f"lag_pole_1={value}"], capture_output=True, text=True)
        assert done.returncode == 2 and done.stdout == ""
        expected = f"bact: error: --set lag_pole_1={value}: parameter lag_pole_1 must be positive, got {value}\n"
        assert done.stderr == expected
    assert subprocess.run([*command, "--set", "lag_pole_1=0.2"], capture_output=True).returncode == 0
    lag = bact_symbolic.load_model(model_dir=lag_dir)
    with pytest.raises(InputError, match=r"^parameter lag_pole_1 must be positive, got 0$"):
        lag.with_parameters(lag_pole_1=0.0)
    with pytest.raises(InputError, match=r"^parameter lag_pole_1 must be positive, got -1$"):
        bact_symbolic.Model(lag.parameters.replace(lag_pole_1=-1.0), lag.module)
    mode = bact_symbolic.load_model(model_dir=mode_dir)
    assert set(mode.positive_parameters) == {
        *("omega_te", "omega_us", "omega_ls", "gamma_p", "L_t", "mode_frequency_hz", "mode_mass")
    }
    for name in ("mode_mass", "mode_frequency_hz"):
        with pytest.raises(InputError, match=f"^parameter {name} must be positive, got -1$"):
            bact_symbolic.load_model(model_dir=mode_dir, overrides={name: -1.0})
    damped = mode.with_parameters(mode_damping_ratio=-0.01)  # (a damping ratio may be negative: not declared positive)
    assert damped.parameters["mode_damping_ratio"] == -0.01 and "mode_damping_ratio" not in damped.positive_parameters
    # the folder's own file, by line
    edited = tmp_path / "lag"
    shutil.copytree(lag_dir, edited)
    parameters = edited / "parameters.toml"
    lines = parameters.read_text(encoding="utf-8").splitlines()
    line = next(i for i, text in enumerate(lines, 1) if text.startswith("lag_pole_1 "))
    lines[line - 1] = 'lag_pole_1 = { value = 0.0, unit = "-", source = "edited" }'
    parameters.write_text("\n".join(lines) + "\n", encoding="utf-8")
    refusal = f"^{re.escape(str(parameters))} line {line}: parameter lag_pole_1 must be positive, got 0$"
    with pytest.raises(InputError, match=refusal):
        bact_symbolic.load_model(model_dir=edited)
    # (a value an override replaces is not used, so not refused)
    assert bact_symbolic.load_model(model_dir=edited, overrides={"lag_pole_1": 0.3}).parameters["lag_pole_1"] == 0.3
    # samples: a file's cell, by line and column, and samples made in Python, by row
    csv_file = tmp_path / "samples.csv"
    csv_file.write_text("lag_amplitude_1,lag_pole_1\n0.1,0.2\n0.1,-0.05\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"line 3, column 2 \(lag_pole_1\): lag_pole_1 must be positive, got -0.05$"):
        load_samples_csv(csv_file, lag)
    vectors = np.tile(lag.parameter_vector(400.0), (3, 1))
    vectors[1, lag.parameter_names.index("lag_pole_1")] = -0.5
    with pytest.raises(InputError, match=r"^parameter_vectors row 1: lag_pole_1 must be positive, got -0.5$"):
        flutter_rows(lag, vectors)
    samples = Samples(("lag_pole_1",), np.array([[0.2], [0.0]]), "mine")
    with pytest.raises(InputError, match=r"^mine: sample 2: lag_pole_1 must be positive, got 0$"):
        run_montecarlo(lag, samples)
    # an uncertainty law that can only give some draws ≤ 0 is refused when read, not by its seed's luck
    laws = {
        "distribution='uniform'\nlow=-0.05\nhigh=0.3": "low: lag_pole_1 must be positive, got -0.05",
        "distribution='uniform'\nlow=0\nhigh=0.3": "low: lag_pole_1 must be positive, got 0",
        "distribution='lognormal'\nmean=-0.1\nstd=0.01": "mean: lag_pole_1 must be positive, got -0.1",
        "distribution='normal'\nmean=0\nstd=0.01": "mean: lag_pole_1 must be positive, got 0",
    }
    for law, refusal in laws.items():
        path = tmp_path / "law.toml"
        path.write_text(f"[parameters.lag_pole_1]\n{law}\n", encoding="utf-8")
        with pytest.raises(InputError, match=rf"^{re.escape(str(path))}: \[parameters.lag_pole_1\]: {refusal}$"):
            load_uncertainty(path, lag)
    path.write_text("[parameters.lag_pole_1]\ndistribution='uniform'\nlow=0.01\nhigh=0.3\n", encoding="utf-8")
    assert load_uncertainty(path, lag)[0].low == 0.01


@pytest.mark.slow
def test_matlab_export_of_a_model_folder(augmented_dirs, tmp_path):
    """`bact export matlab --model DIR` derives the folder's own system again
    (its augmentation included): the functions run in Octave give the
    folder's Python model."""
    import scipy.io
    from test_export_matlab import run_octave

    _, lag_dir = augmented_dirs
    out = tmp_path / "matlab"
    done = subprocess.run(
        [sys.executable, "-m", "bact_symbolic", "export", "matlab", "--model", str(lag_dir),
         "--set", "lag_amplitude_1=0.3", "--out", str(out)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    run_octave(
        f"""
        addpath('{out}');
        [A, B, C, D] = bact_state_space(120, 400);
        names = bact_signal_names();
        save('-v7', 'lag.mat', 'A', 'B', 'C', 'D', 'names');
        """,
        tmp_path,
    )
    results = scipy.io.loadmat(tmp_path / "lag.mat", simplify_cells=True)
    model = bact_symbolic.load_model(model_dir=lag_dir, overrides={"lag_amplitude_1": 0.3})
    m = model.matrices(120.0, 400.0)
    assert list(results["names"]["states"]) == list(model.state_names)
    for name in "ABCD":
        np.testing.assert_allclose(
            results[name], getattr(m, name), rtol=1e-12, atol=1e-12 * np.abs(getattr(m, name)).max()
        )


def test_montecarlo_varies_a_parameter_the_folder_leaves_without_a_value(variant_dir, tmp_path):
    """A new sensor's station d_mid has no value: a samples file that gives it in every row
    took a --set to load the model, which it then refused ("set it in one place"). The --set
    is taken for such a parameter (the rows replace it); for one the folder's file gives, the
    refusal stands."""
    samples = tmp_path / "samples.csv"
    samples.write_text("d_mid,K_theta\n0.1,3000\n0.2,3100\n")

    def montecarlo(*argv):
        done = subprocess.run(
            [sys.executable, "-m", "bact_symbolic", "montecarlo", "--model", str(variant_dir), *argv, "--json"],
            capture_output=True, text=True, check=False,
        )  # fmt: skip
        return done.returncode, done.stdout, done.stderr

    code, _, err = montecarlo("--samples-file", str(samples))
    assert code == 2 and "without a value: d_mid (give them with --set" in err
    code, out, err = montecarlo("--samples-file", str(samples), "--set", "d_mid=0")
    assert code == 0, err
    rows = json.loads(out)["samples"]
    assert [row["values"]["d_mid"] for row in rows] == [0.1, 0.2]
    assert [row["values"]["K_theta"] for row in rows] == [3000.0, 3100.0]
    assert rows[0]["q_psf"] < rows[1]["q_psf"]  # (a stiffer pitch spring flutters later; d_mid moves no pole)
    code, _, err = montecarlo("--samples-file", str(samples), "--set", "d_mid=0", "--set", "K_theta=3000")
    assert code == 2 and "--set K_theta=3000: " in err and "gives K_theta in every row: set it in one place" in err
