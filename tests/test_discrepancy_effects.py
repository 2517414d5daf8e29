"""The registry of effects: every effect complete and consistent with the
derivation's augmentations and the model's names; ``bact effects``; the
selection's criterion and the mode's plausibility rule on constructed cases."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import bact_symbolic
from bact_symbolic.derivation import augmentations as derivation_augmentations
from bact_symbolic.derivation.system import load_system
from bact_symbolic.discrepancy.effects import REGISTRY, Candidate, Scope, candidates, listing, readme_with_catalog
from bact_symbolic.discrepancy.localize import Hints, MisfitPattern
from bact_symbolic.discrepancy.selection import Change
from conftest import shipped_model_copy

ALL_KINDS = frozenset({"frf", "static", "rms", "flutter"})


@pytest.fixture(scope="module")
def model():
    return bact_symbolic.load_model()


@pytest.fixture(scope="module")
def scope(model):
    """Every kind of data, every surface driven and deflected, every sensor measured."""
    return Scope(ALL_KINDS, model.surface_names, model.surface_names, model.sensor_names, (0.5, 15.0), (2.3, 6.3))


def derivation_augmentation(effect):
    spec = derivation_augmentations.spec(effect.augmentation.id, **dict(effect.augmentation.options))
    return derivation_augmentations.REGISTRY[spec.id](spec)


def augmentation_names(effect, system) -> set[str]:
    """The parameter names the derivation's augmentation of an effect declares."""
    if effect.augmentation is None:
        return set()
    return set(derivation_augmentation(effect).declare(system).entries)


def with_neutral_values(model, effect, system):
    """The model's values plus the augmentation's neutral ones (enough to read starting values from)."""
    if effect.augmentation is None:
        return model
    neutral = derivation_augmentation(effect).neutral(system)
    return bact_symbolic.Model(model.parameters.replace(**neutral), model.module)


def test_thirteen_effects_with_unique_ids():
    assert len(REGISTRY) == 13
    assert all(key == effect.id for key, effect in REGISTRY.items())
    assert "none" in REGISTRY and "stability_derivatives" in REGISTRY


@pytest.mark.parametrize("effect_id", list(REGISTRY))
def test_every_effect_is_complete(effect_id, model, scope):
    effect = REGISTRY[effect_id]
    system = load_system()
    assert effect.description and "\n" not in effect.description and effect.description.endswith(".")
    assert effect.changes_tex and effect.changes_tex.count("$") % 2 == 0
    parameters = effect.parameters(model)
    for p in parameters:
        assert p.name and p.unit and p.description and p.lower < p.upper, p
    if effect.augmentation is not None:
        assert effect.augmentation.id in derivation_augmentations.REGISTRY
        derivation_augmentations.spec(effect.augmentation.id, **dict(effect.augmentation.options))  # options valid
    variants = effect.variants(model, scope)
    if effect_id == "none":
        assert variants == [] and parameters == ()
        return
    assert variants, "an effect must have a variant when every kind of data is there"
    known = set(model.parameter_names) | augmentation_names(effect, system)
    labels = {c.name for c in effect.choices}
    for variant in variants:
        assert set(variant) == labels
        targets = effect.targets(model, variant)
        assert set(targets) == {p.name for p in parameters}
        assert set(targets.values()) <= known, set(targets.values()) - known
        assert set(effect.fixed) <= known
        for start in effect.starts(with_neutral_values(model, effect, system), variant, scope):
            assert len(start) == len(parameters)
            assert all(p.lower <= x <= p.upper for p, x in zip(parameters, start, strict=True)), (variant, start)
        values = {p.name: 0.5 * (p.lower + p.upper) for p in parameters}
        sigmas = dict.fromkeys(values, 0.01)
        text = effect.text(model, variant, values, sigmas)
        tex = effect.tex(model, variant, values, sigmas)
        assert text.endswith(".") and "±" in text and "{" not in text
        assert tex.count("$") % 2 == 0 and tex.count("{") == tex.count("}") and r"\pm" in tex


def test_a_parameter_only_effect_at_its_neutral_values_is_the_paper_model(model, scope):
    for effect in REGISTRY.values():
        if effect.augmentation is not None:
            continue
        for variant in effect.variants(model, scope):
            names = [p.name for p in effect.parameters(model)]
            neutral = dict(zip(names, effect.neutral(model, variant), strict=True))
            settings = effect.settings(model, variant, neutral)
            assert all(settings[k] == model.parameters[k] for k in settings), (effect.id, variant)


def test_stability_derivative_factor_scales_the_paper_value(model, scope):
    effect = REGISTRY["stability_derivatives"]
    coefficients = [v["coefficient"] for v in effect.variants(model, scope)]
    assert coefficients == ["C_Lalpha", "C_Malpha", "C_Lq", "C_Mq", "C_Lalphadot", "C_Malphadot"]
    settings = effect.settings(model, {"coefficient": "C_Malpha"}, {"factor": 0.9})
    assert settings == {"C_Malpha": pytest.approx(0.9 * 1.490)}


def test_variants_follow_the_data_and_the_model(model):
    scope = Scope(frozenset({"frf"}), ("te",), (), ("tei",), (0.5, 15.0), (2.3, 6.3))
    found = candidates(scope, model)
    keys = {c.key for c in found}
    assert "control_rate_derivatives[surface=te]" in keys and "control_rate_derivatives[surface=us]" not in keys
    assert "sensor_location[sensor=tei]" in keys and "sensor_location[sensor=lei]" not in keys
    # the lower spoiler, which the paper gives no aerodynamics, can have some; the other surfaces have theirs
    every_surface = Scope(frozenset({"frf"}), ("te", "us", "ls"), (), ("tei",), (0.5, 15.0), (2.3, 6.3))
    keys = {c.key for c in candidates(every_surface, model)}
    assert {k for k in keys if k.startswith("surface_aerodynamics")} == {"surface_aerodynamics[surface=ls]"}
    static_only = Scope(frozenset({"static"}), (), ("te",), (), None)
    effects = {c.effect_id for c in candidates(static_only, model)}
    assert effects == {"control_effectiveness", "stability_derivatives", "structural_stiffness"}
    assert all(isinstance(c, Candidate) and c.parameter_names for c in found)


def test_effects_refuses_markdown_and_json_together(capsys):
    """--markdown was ignored beside --json (found by review)."""
    from bact_symbolic import cli

    assert cli.main(["effects", "--markdown", "--json"]) == 2
    err = capsys.readouterr().err
    assert err == "bact: error: --markdown and --json: give one (--json gives the listing as data)\n"


def test_texts_name_where_the_models_values_come_from(tmp_path):
    """A custom system's own sensor station and actuator were said to be "as Table 5 says" and
    "(Table 3: ...)" (found by review): the paper's table where the value is the table's, else
    --set or the model's parameter file."""

    folder = shipped_model_copy(tmp_path / "model")
    text = (folder / "parameters.toml").read_text()
    line = 'd_tei = { value = 0.433, unit = "ft", source = "Table 5" }'
    assert line in text
    (folder / "parameters.toml").write_text(text.replace(line, line.replace("Table 5", "system file mine")))
    sensor, actuator = REGISTRY["sensor_location"], REGISTRY["actuator_dynamics"]
    at = {"gain": 1.0, "frequency_rad_s": 150.0, "damping_ratio": 0.6}
    ones = dict.fromkeys(at, 0.01)
    shipped = bact_symbolic.load_model()
    assert sensor.text(shipped, {"sensor": "tei"}, {"d_ft": 0.6}, {"d_ft": 0.01}).endswith("as Table 5 says.")
    assert actuator.text(shipped, {"surface": "te"}, at, ones).endswith("(Table 3: 1.02, 165.3 rad/s, 0.56).")
    mine = bact_symbolic.load_model(model_dir=folder)
    said = sensor.text(mine, {"sensor": "tei"}, {"d_ft": 0.6}, {"d_ft": 0.01})
    assert said.endswith("not 0.433 ft as the model's parameter file says."), said
    with_set = bact_symbolic.load_model(overrides={"omega_te": 150.0})
    said = actuator.text(with_set, {"surface": "te"}, at, ones)
    assert said.endswith("(Table 3 and --set: 1.02, 150 rad/s, 0.56)."), said
    said = actuator.tex(with_set, {"surface": "te"}, at, ones)
    assert "(Table 3 and \\texttt{-{}-set}: 1.02, 150 rad/s, 0.56)" in said, said


def test_listing_is_the_json_of_bact_effects(model):
    rows = listing(model)
    assert [r["effect"] for r in rows] == list(REGISTRY)
    for row in rows:
        assert set(row) == {"effect", "description", "parameters"}
        assert all(set(p) == {"name", "unit"} for p in row["parameters"])
    stability = next(r for r in rows if r["effect"] == "stability_derivatives")
    assert [p["name"] for p in stability["parameters"]] == ["coefficient", "factor"]
    done = subprocess.run(
        [sys.executable, "-m", "bact_symbolic", "effects", "--json"], capture_output=True, text=True, check=True
    )
    assert json.loads(done.stdout) == rows
    text = subprocess.run([sys.executable, "-m", "bact_symbolic", "effects"], capture_output=True, text=True).stdout
    assert all(row["effect"] in text for row in rows)


def test_readme_lists_the_registry(model):
    """The README's catalog is the registry's (make derive rewrites it)."""
    readme = (Path(__file__).parents[1] / "README.md").read_text(encoding="utf-8")
    assert readme_with_catalog(readme, listing(model)) == readme
    section = readme.split("## Finding what the model is missing")[1].split("\n## ")[0]
    assert all(f"`{effect_id}`" in section for effect_id in REGISTRY)


# ---------------------------------------------------------------- the structural mode's plausibility


def change(pattern, magnitude_pattern=None, share_at=None):
    """A Change whose whole improvement lies at ``share_at`` Hz."""
    f = np.geomspace(0.5, 15.0, 100)
    drop = np.zeros_like(f) if share_at is None else np.where(np.abs(np.log(f / share_at)) < 0.05, 1.0, 0.0)
    return Change(f, drop, pattern, magnitude_pattern)


@pytest.mark.parametrize(
    ("frequency_hz", "pattern", "magnitude_pattern", "share_at", "refused"),
    [
        (12.0, MisfitPattern("localized", 12.2), None, 12.0, None),  # a mode where the misfit is
        (5.0, MisfitPattern("localized", 12.2), None, 5.0, "among the model's own modes"),
        (50.0, MisfitPattern("growing", 22.5), MisfitPattern("growing", 22.5), 14.0, "outside the measured band"),
        # far above the band (up to 3 times its top), a mode shows through its mass line at the band's top
        (40.0, MisfitPattern("growing", 22.5), MisfitPattern("growing", 22.5), 14.0, None),
        (40.0, MisfitPattern("localized", 12.2), None, 12.0, "does not grow toward its top"),
        (40.0, MisfitPattern("growing", 22.5), MisfitPattern("growing", 22.5), 5.0, "of the band's top"),
        (9.0, None, None, 9.0, "neither localized nor growing"),
        (7.0, MisfitPattern("localized", 13.0), None, 7.0, "not at its frequency"),
        (14.0, MisfitPattern("growing", 22.5), None, 14.0, "in phase, not in magnitude"),
        (14.0, MisfitPattern("growing", 22.5), MisfitPattern("growing", 22.5), 14.0, None),
        (12.0, MisfitPattern("localized", 12.2), None, 1.0, "of its improvement lies within"),
    ],
)
def test_mode_plausibility(model, frequency_hz, pattern, magnitude_pattern, share_at, refused):
    scope = Scope(frozenset({"frf"}), ("te",), (), ("tei",), (0.5, 15.0), (2.3, 6.3), Hints())
    reason = REGISTRY["structural_mode"].implausible(
        {"frequency_hz": frequency_hz}, scope, change(pattern, magnitude_pattern, share_at)
    )
    if refused is None:
        assert reason is None
    else:
        assert reason is not None and refused in reason, reason


def test_mode_without_frequency_responses_is_not_refused(model):
    scope = Scope(frozenset({"flutter"}), (), (), (), None)
    assert REGISTRY["structural_mode"].implausible({"frequency_hz": 12.0}, scope, change(None)) is None
    assert math.isfinite(REGISTRY["structural_mode"].BAND_MARGIN)


def test_mode_among_the_models_own_is_refused_without_frequency_responses_too(model):
    """On RMS data alone a mode fitted at 5 Hz, among the model's own modes, tied with the sensor
    station hidden in the data (found by review): it stands for a change of those modes there too."""
    scope = Scope(frozenset({"rms"}), (), (), ("tei",), None, (2.3, 6.3))
    mode = REGISTRY["structural_mode"]
    assert "among the model's own modes" in mode.implausible({"frequency_hz": 5.0}, scope, change(None))
    assert mode.implausible({"frequency_hz": 12.0}, scope, change(None)) is None


def test_the_scope_has_the_models_modes_at_rms_and_flutter_conditions(model, tmp_path):
    from bact_symbolic.discrepancy.dataset import load_dataset
    from bact_symbolic.discrepancy.localize import mode_edges

    (tmp_path / "rms.csv").write_text("q_psf,velocity_fps,sensor,rms_g\n60,380,tei,0.01\n120,380,tei,0.02\n")
    (tmp_path / "flutter.csv").write_text("mach,velocity_fps,q_psf,frequency_hz\n0.77,300,20,4.3\n")
    scope = Scope.of(load_dataset(tmp_path, model), model)
    edges = [mode_edges(model, *condition) for condition in ((60.0, 380.0), (120.0, 380.0), (20.0, 300.0))]
    assert scope.band_hz is None and scope.modes_hz == (min(e[0] for e in edges), max(e[1] for e in edges))
    without_flutter = mode_edges(model, 60.0, 380.0), mode_edges(model, 120.0, 380.0)
    assert scope.modes_hz != (min(e[0] for e in without_flutter), max(e[1] for e in without_flutter))


def test_a_fit_on_the_bound_of_its_range_says_so():
    """A factor pinned at its lower bound 0.1 (static pitch written in radians, in a blind
    review, fitted C_Malpha x 0.1 and read as a result) is said to be on the bound, in the
    text and in the report's LaTeX; one inside the range is not."""
    import bact_symbolic
    from bact_symbolic.discrepancy.effects import Candidate
    from bact_symbolic.discrepancy.fit import EffectFit, Estimate

    model = bact_symbolic.load_model()
    candidate = Candidate("stability_derivatives", (("coefficient", "C_Malpha"),), ("factor",))
    pinned = EffectFit(candidate, (Estimate("factor", "-", 0.1, 1.95),))
    inside = EffectFit(candidate, (Estimate("factor", "-", 0.925, 0.043),))
    assert pinned.at_bounds(model) == ["factor"] and inside.at_bounds(model) == []
    assert pinned.describe(model).endswith(
        "(factor at the bound of the fitted range: the data ask for more than this effect gives.)"
    )
    assert r"\texttt{factor} at the bound" in pinned.describe_tex(model)
    assert "bound" not in inside.describe(model)


@pytest.mark.parametrize(
    "value, sigma, text",
    [
        (12.031, 0.0486, "12.031 ± 0.049"),  # (it read "12 ± 0.0486": found by review)
        (0.5199, 0.00123, "0.5199 ± 0.0012"),
        (1.0595, 0.00071, "1.05950 ± 0.00071"),  # (it read "1.06 ± 0.00071", the value hidden)
        (1234.0, 56.0, "1234 ± 56"),
        (123456.0, 5600.0, "1.235e+05 ± 5.6e+03"),
        (-0.25, 0.5, "-0.25 ± 0.50"),
    ],
)
def test_a_fitted_value_is_shown_to_the_place_of_its_sigma(value, sigma, text):
    from bact_symbolic.discrepancy.effects import value_with_sigma

    assert value_with_sigma(value, sigma) == text


@pytest.mark.parametrize(
    "value, sigma, tex",
    [
        (5.96, 2.4, r"6.0 \pm 2.4"),  # (the report read "5.96 \pm 2.4" where the text says 6.0: found by review)
        (1.0595, 0.00071, r"1.05950 \pm 0.00071"),
        (123456.0, 5600.0, r"1.235\times 10^{5} \pm 5.6\times 10^{3}"),
    ],
)
def test_the_report_shows_a_fitted_value_to_the_place_of_its_sigma_as_the_text_does(value, sigma, tex):
    from bact_symbolic.discrepancy.effects import _pm_tex

    assert _pm_tex({"factor": value}, {"factor": sigma}, "factor") == tex


@pytest.mark.slow
def test_shared_fits_keep_the_base_models_own_values_of_an_augmentation(tmp_path, capsys):
    """A model folder derived with sensor_gain whose TEI gain is calibrated to 1.2: the fits that
    share a model derived with the catalog's augmentations took the augmentations' neutral 1.0
    over the folder's own 1.2 (found by review), and so fitted another model than the user's."""
    from bact_symbolic import cli
    from bact_symbolic.discrepancy.fit import ModelFactory
    from bact_symbolic.discrepancy.workflow import derive_model

    shipped = (Path(__file__).parents[1] / "derivation" / "bact-system.toml").read_text(encoding="utf-8")
    system = tmp_path / "calibrated.toml"
    system.write_text(shipped + "\n[augmentations]\nsensor_gain = {}\n", encoding="utf-8")
    folder = tmp_path / "model"
    assert cli.main(["derive", "--system", str(system), "--out", str(folder)]) == 0
    capsys.readouterr()
    base = bact_symbolic.load_model(overrides={"gain_tei": 1.2}, model_dir=folder)
    scope = Scope(frozenset({"frf"}), ("te",), (), ("tei",), (0.5, 15.0), (2.3, 6.3))
    catalog = candidates(scope, base)
    factory = ModelFactory(base, derive_model)
    factory.plan(catalog)
    shared = next(c for c in catalog if c.effect_id == "control_effectiveness")
    assert factory.key([shared])  # (fitted on a model derived with the catalog's augmentations)
    assert factory.source([shared]).parameters["gain_tei"] == 1.2
    assert factory.source([shared]).parameters["factor_CM_te"] == 1.0  # (the base lacks it: neutral)
