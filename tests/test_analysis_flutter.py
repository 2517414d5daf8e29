"""Flutter and divergence: against the paper, a fine-grid sweep of the
hand-coded model, closed-form divergence and mass-singularity points, and
synthetic growth curves with the classical traps."""

import numpy as np
import pytest

import hand_reference
from bact_symbolic.analysis import paper
from bact_symbolic.analysis.flutter import (
    first_crossing,
    flutter_boundary,
    flutter_point,
    flutter_rows,
    root_locus_data,
    track_modes,
    vg_data,
)
from bact_symbolic.errors import InputError


def hand_growth(p, q_psf, velocity_fps=400.0):
    """Largest real part of the hand-coded Eq 22 eigenvalues."""
    return max(np.linalg.eigvals(hand_reference.eq22(p, q, velocity_fps)["A"]).real.max() for q in np.atleast_1d(q_psf))


@pytest.fixture(scope="module")
def point(model):
    return flutter_point(model, 400.0)


def test_flutter_point_within_one_percent_of_paper(point):
    assert point.kind == "flutter"
    assert abs(point.q_psf / paper.FLUTTER.q_psf - 1) < paper.FLUTTER_RELATIVE_TOLERANCE, point
    assert abs(point.frequency_hz / paper.FLUTTER.frequency_hz - 1) < paper.FLUTTER_RELATIVE_TOLERANCE, point
    assert point.velocity_fps == 400.0


def test_fine_grid_sweep_of_hand_model_confirms_root(paper_parameters, point):
    """A 0.0025 psf sweep of the hand-coded model: the first sign change of the
    largest real part is in the grid cell holding the root-found point."""
    q = np.linspace(145.0, 155.0, 4001)
    growth = np.array([hand_growth(paper_parameters, x) for x in q])
    first = np.argmax(growth > 0)
    assert first > 0 and np.all(growth[:first] <= 0)
    assert q[first - 1] <= point.q_psf <= q[first]


def test_relative_tolerance_is_met(paper_parameters, point):
    """Just below the root (by 3e-6 relative) the hand model is stable, just above it is not."""
    assert (
        hand_growth(paper_parameters, point.q_psf * (1 - 3e-6))
        < 0
        < hand_growth(paper_parameters, point.q_psf * (1 + 3e-6))
    )


def test_flutter_frequency_and_mode_from_hand_model(paper_parameters, point):
    eig = np.linalg.eigvals(hand_reference.eq22(paper_parameters, point.q_psf, 400.0)["A"])
    critical = eig[np.argmax(eig.real)]
    assert abs(critical.real) < 1e-6
    np.testing.assert_allclose(point.frequency_hz, abs(critical.imag) / (2 * np.pi), rtol=1e-6)
    # The frequency falls from the in-vacuo pitch frequency (5.2 Hz) towards
    # the plunge one: it is the pitch mode that goes unstable (see the V-g test).
    assert point.mode == "pitch"


def test_divergence_at_low_speed_is_closed_form(model, paper_parameters):
    """At 30 fps the aerodynamic damping keeps flutter away and the wing
    diverges where det(K_s - K_a) = 0: q = K_theta / (S c C_Malpha)."""
    p = paper_parameters
    expected = p["K_theta"] / (p["S"] * p["c"] * p["C_Malpha"])
    found = flutter_point(model, 30.0)
    assert found.kind == "divergence"
    assert found.frequency_hz == 0.0
    np.testing.assert_allclose(found.q_psf, expected, rtol=2e-6)


def test_vg_draws_the_root_that_diverges(model, paper_parameters):
    """Past flutter the plunge pair meets on the real axis (about 415 psf at
    400 fps) and one root diverges at q = K_theta / (S c C_Malpha): the V-g
    draws both real branches (it kept the upper member at q = 0 only, which
    became the stable one), the diverging one crossing zero damping there."""
    p = paper_parameters
    expected = p["K_theta"] / (p["S"] * p["c"] * p["C_Malpha"])
    q = np.linspace(0.0, 500.0, 201)
    vg = vg_data(model, q, 400.0)
    assert vg.modes.count("plunge") == 2 and vg.modes.count("pitch") == 1
    k = int(np.searchsorted(q, expected))
    crossing = np.nonzero((vg.damping_ratio[k - 1] > 0) & (vg.damping_ratio[k] < 0))[0]
    assert crossing.size == 1 and vg.modes[crossing[0]] == "plunge"
    before, after = vg.eigenvalues[k - 1, crossing[0]], vg.eigenvalues[k, crossing[0]]
    q_zero = q[k - 1] + (q[k] - q[k - 1]) * before.real / (before.real - after.real)
    assert abs(q_zero - expected) < 0.1, (q_zero, expected)


def test_mass_singularity_at_very_low_speed(model, paper_parameters):
    """At 10 fps the apparent mass (C_Lalphadot, ∝ q/U²) cancels the structural
    mass first: det(M_s - M_a(q)) = 0, a quadratic in q, from the hand model."""
    U = 10.0
    M0 = hand_reference.eq18(paper_parameters, 0.0, U)["M_s"]
    M1 = hand_reference.eq18(paper_parameters, 1.0, U)["M_a"]  # M_a is linear in q
    # det(M0 - q M1) = det(M0) - q (M0[0,0] M1[1,1] + M0[1,1] M1[0,0] - M0[0,1] M1[1,0] - M0[1,0] M1[0,1]) + q² det(M1)
    linear = M0[0, 0] * M1[1, 1] + M0[1, 1] * M1[0, 0] - M0[0, 1] * M1[1, 0] - M0[1, 0] * M1[0, 1]
    roots = np.roots([np.linalg.det(M1), -linear, np.linalg.det(M0)])
    expected = min(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0)
    found = flutter_point(model, U)
    assert found.kind == "mass-singularity"
    np.testing.assert_allclose(found.q_psf, expected, rtol=1e-6)


def test_a_tight_rtol_tells_flutter_from_a_mass_singularity(model):
    """A sample (light wing, stiff pitch) that flutters at 41.6 psf with det(M_s - M_a)
    about 4.6 all along: at rtol 1e-12 and below its bracket's growth change fell under the
    eigenvalues' rounding and it was called a mass singularity (found by review); a real
    mass singularity (10 fps) stays one at such an rtol."""
    light = model.with_parameters(K_theta=5006.431175382512, zeta_theta=0.025143536572751937, m=1.6523669269679446)
    reference = flutter_point(light, 400.0)
    assert reference.kind == "flutter"
    for rtol in (1e-12, 1e-14):
        for found in (
            flutter_point(light, 400.0, rtol=rtol),
            flutter_rows(light, light.parameter_vector(400.0)[None, :], 400.0, rtol=rtol).point(0),
        ):
            assert found.kind == "flutter", (rtol, found)
            np.testing.assert_allclose(found.q_psf, reference.q_psf, rtol=1e-6)
            np.testing.assert_allclose(found.frequency_hz, reference.frequency_hz, rtol=1e-6)
    singular = flutter_point(model, 10.0, rtol=1e-14)
    assert singular.kind == "mass-singularity"
    np.testing.assert_allclose(singular.q_psf, flutter_point(model, 10.0).q_psf, rtol=1e-6)


def test_stable_up_to_the_search_limit(model):
    found = flutter_point(model, 400.0, q_max_psf=100.0)
    assert found.kind == "none" and np.isnan(found.q_psf) and np.isnan(found.frequency_hz)


def test_only_wing_modes_depend_on_q(model):
    """The complete A is block triangular: its eigenvalues are the wing's plus
    actuator and filter poles that do not move with q, all more stable."""
    extra = None
    for q in (0.0, 140.0, 151.0, 160.0):
        full = np.linalg.eigvals(model.matrices(q, 400.0).A)
        wing = np.linalg.eigvals(model.first_order(q, 400.0)["A"])
        for value in wing:
            assert np.min(np.abs(full - value)) < 1e-6 * abs(value)
        others = np.sort_complex(np.array([v for v in full if np.min(np.abs(wing - v)) > 1e-6 * abs(v)]))
        assert others.real.max() < -50
        if extra is None:
            extra = others
        np.testing.assert_allclose(others.real, extra.real, rtol=1e-6)
        np.testing.assert_allclose(np.sort(np.abs(others)), np.sort(np.abs(extra)), rtol=1e-6)


# ------------------------------------------------------ synthetic growth curves

GRID = np.linspace(0.0, 100.0, 11)


def _late(q):
    return (q - 80.0) / 10.0


@pytest.mark.parametrize(
    "hump, expected",
    [
        # crosses zero between samples (positive on 52..54) and turns back: caught
        (lambda q: 0.01 - ((q - 53.0) / 10.0) ** 2, 52.0),
        # only touches zero: not a crossing
        (lambda q: -(((q - 53.0) / 10.0) ** 2), 80.0),
        # comes within 1e-6 of zero: not a crossing
        (lambda q: -1e-6 - ((q - 53.0) / 10.0) ** 2, 80.0),
        # unstable on (21, 31), stable again, unstable from 80: the first one
        (lambda q: 1.0 - ((q - 26.0) / 5.0) ** 2, 21.0),
    ],
)
def test_first_crossing_traps(hump, expected):
    found = first_crossing(lambda q: np.maximum(hump(q), _late(q)), GRID, rtol=1e-9)
    np.testing.assert_allclose(found, expected, rtol=1e-7)


def test_first_crossing_none_and_unstable_start():
    assert first_crossing(lambda q: -1.0 - q, GRID) is None
    with pytest.raises(InputError, match="already unstable"):
        first_crossing(lambda q: 1.0 + 0 * q, GRID)


def test_track_modes_through_a_crossing():
    """Two roots whose frequencies cross while their real parts differ by less
    than a frequency step, and their conjugates, each row shuffled: matching
    the nearest previous root would switch them at the crossing; tracking
    with a linear prediction does not."""
    t = np.linspace(0.025, 1.975, 40)
    truth = np.stack(
        [-0.10 + 1j * (1 + t), -0.12 + 1j * (3 - t), -0.10 - 1j * (1 + t), -0.12 - 1j * (3 - t), -0.5 + 0.2 * t + 0j],
        axis=1,
    )
    rng = np.random.default_rng(3)
    shuffled = np.array([row[rng.permutation(row.size)] for row in truth])
    shuffled[0] = truth[0]
    np.testing.assert_allclose(track_modes(shuffled), truth, atol=1e-12)
    # the two modes did swap their frequency order (sorting would switch them)
    assert truth[0, 0].imag < truth[0, 1].imag and truth[-1, 0].imag > truth[-1, 1].imag
    # and nearest-previous matching would switch them too
    k = np.argmin(np.abs(truth[:, 0].imag - 2.0))
    assert abs(truth[k + 1, 1] - truth[k, 0]) < abs(truth[k + 1, 0] - truth[k, 0])


def test_track_modes_assigns_when_two_roots_share_a_nearest_candidate():
    """Both roots are nearest to 0.45: the assignment (not the nearest
    neighbour) gives 0 → 0.45 and 1 → 5 (total 4.45 against 5.55)."""
    rows = np.array([[0.0, 1.0], [5.0, 0.45]], dtype=complex)
    np.testing.assert_array_equal(track_modes(rows)[1], [0.45, 5.0])


# ------------------------------------------------------------- V-g, root locus


@pytest.fixture(scope="module")
def vg(model):
    return vg_data(model, np.linspace(0.0, 200.0, 401), 400.0)


def test_vg_starts_at_in_vacuo_modes(vg, paper_parameters):
    eig = np.linalg.eigvals(hand_reference.eq22(paper_parameters, 0.0, 400.0)["A"])
    upper = np.sort(eig[eig.imag > 0].imag) / (2 * np.pi)
    assert vg.modes == ("plunge", "pitch")
    np.testing.assert_allclose(vg.frequency_hz[0], upper, rtol=1e-9)
    # plunge near omega_h, pitch near omega_theta (Table 1)
    np.testing.assert_allclose(vg.frequency_hz[0] * 2 * np.pi, [21.01, 32.72], rtol=2e-3)
    np.testing.assert_allclose(vg.damping_ratio[0], [0.0014, 0.0010], rtol=0.05)


def test_vg_modes_are_continuous_and_match_hand_model(vg, paper_parameters):
    assert np.abs(np.diff(vg.frequency_hz, axis=0)).max() < 0.01  # Hz per 0.5 psf
    assert np.abs(np.diff(vg.damping_ratio, axis=0)).max() < 0.002
    for k in (50, 200, 302, 400):
        eig = np.linalg.eigvals(hand_reference.eq22(paper_parameters, vg.q_psf[k], 400.0)["A"])
        upper = eig[eig.imag > 0]
        for value in vg.eigenvalues[k]:
            assert np.min(np.abs(upper - value)) < 1e-9 * abs(value)


def test_vg_damping_of_flutter_mode_crosses_zero_at_flutter(vg, point):
    k = vg.modes.index(point.mode)
    zeta = vg.damping_ratio[:, k]
    i = np.argmax(zeta < 0)
    q_zero = np.interp(0.0, [zeta[i], zeta[i - 1]], [vg.q_psf[i], vg.q_psf[i - 1]])
    assert abs(q_zero - point.q_psf) < 0.05
    other = vg.damping_ratio[:, 1 - k]
    assert np.all(other > 0)


def test_vg_on_a_coarse_late_grid_keeps_the_modes(vg, model):
    """Three q values starting at 120 psf, far from q = 0 and one step across
    flutter: the same modes as on the fine grid."""
    coarse = vg_data(model, [120.0, 150.0, 180.0], 400.0)
    rows = [np.argmin(np.abs(vg.q_psf - q)) for q in coarse.q_psf]
    np.testing.assert_allclose(coarse.eigenvalues, vg.eigenvalues[rows], rtol=1e-12)
    assert coarse.modes == vg.modes


def test_root_locus_columns_come_in_conjugate_pairs(model):
    data = root_locus_data(model, np.linspace(0.0, 200.0, 201), 400.0)
    assert data.eigenvalues.shape == (201, 4)
    for k in range(4):
        partner = [j for j in range(4) if np.allclose(data.eigenvalues[:, j], np.conj(data.eigenvalues[:, k]))]
        assert len(partner) == 1 and data.modes[partner[0]] == data.modes[k]


def test_boundary_matches_single_points_and_is_quiet(model, capsys):
    speeds = [30.0, 100.0, 400.0]
    boundary = flutter_boundary(model, speeds)
    assert boundary.kind == ("divergence", "flutter", "flutter")
    for v, q in zip(speeds, boundary.q_psf, strict=True):
        assert q == flutter_point(model, v).q_psf
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"velocity_fps": 0.0}, "velocity_fps"),
        ({"velocity_fps": float("nan")}, "velocity_fps"),
        ({"q_max_psf": -5.0}, "q_max_psf"),
        ({"points": 2}, "points"),
    ],
)
def test_bad_input(model, kwargs, match):
    with pytest.raises(InputError, match=match):
        flutter_point(model, **kwargs)


def test_vg_grid_must_increase(model):
    with pytest.raises(InputError, match="increasing"):
        vg_data(model, [0.0, 50.0, 20.0])


@pytest.mark.parametrize("relative", [0.0, 1e-15])
def test_a_structural_mass_singular_to_working_precision_is_a_mass_singularity(model, paper_parameters, relative):
    """s_hθ = √(m I_θ)(1 − δ): δ = 0 makes M_s singular, δ = 1e-15 singular to working precision
    (found by review: its roots at ±3e9 1/s were reported as "already unstable at q = 0")."""
    from bact_symbolic import load_model

    p = paper_parameters
    coupling = np.sqrt(p["m"] * p["I_theta"]) * (1 - relative)
    M_s = hand_reference.eq18({**p, "s_htheta": coupling}, 0.0, 400.0)["M_s"]
    assert abs(np.linalg.det(M_s)) < 1e-12 * np.prod(np.linalg.norm(M_s, axis=1))
    model = load_model(overrides={"s_htheta": float(coupling)})
    point = flutter_point(model, 400.0)
    assert (point.kind, point.q_psf) == ("mass-singularity", 0.0), point
    from bact_symbolic.controller.file import make_controller
    from bact_symbolic.controller.flutter import closed_loop_flutter_point

    controller = make_controller(["tei"], ["te_cmd"], [[-20.0]], [[1.0]], [[-0.2]], [[0.0]])
    closed = closed_loop_flutter_point(model, controller, 400.0)
    assert (closed.kind, closed.q_psf) == ("mass-singularity", 0.0), closed


def test_a_row_whose_structural_mass_is_singular_to_working_precision_is_a_mass_singularity(model, paper_parameters):
    """flutter_rows (Monte Carlo) gives a row with s_hθ = √(m I_θ)(1 − 1e-15) what flutter_point
    gives: a mass singularity at q̄ = 0 (it was "unstable"); the nominal row beside it is untouched."""
    from bact_symbolic.analysis.flutter import flutter_rows

    p = paper_parameters
    nominal = np.asarray(model.parameter_vector(400.0), dtype=float)
    near = nominal.copy()
    near[model.parameter_names.index("s_htheta")] = np.sqrt(p["m"] * p["I_theta"]) * (1 - 1e-15)
    rows = flutter_rows(model, np.stack([nominal, near]), 400.0)
    assert rows.kind == ("flutter", "mass-singularity") and rows.q_psf[1] == 0.0, rows
    assert rows.q_psf[0] == pytest.approx(flutter_point(model, 400.0).q_psf, rel=1e-9)
