"""The batched flutter kernel on blocks whose answer is known: synthetic
growth curves with the classical traps, divergence and a root through
infinity, an augmented block with extra states, and the characteristic
polynomial against eigenvalues."""

from types import SimpleNamespace

import numpy as np
import pytest

from bact_symbolic.analysis import flutter_search
from bact_symbolic.analysis.flutter import flutter_point, flutter_rows
from bact_symbolic.analysis.stability import characteristic_coefficients, routh_margins, stability_margins


class Synthetic:
    """A stand-in for the model: only what the kernel asks of it, with the
    aeroelastic block A(q̄) given by a function of q̄ (one parameter, unused)."""

    parameter_names = ("unused",)
    positive_parameters = ()  # (none must be > 0: flutter_rows checks the model's)

    def __init__(self, block, states, coordinates, mass):
        self._block = block
        self.aeroelastic_states = states
        self.coordinate_names = coordinates
        self.coordinate_labels = {"h": "plunge", "theta": "pitch"}
        self.module = SimpleNamespace(second_order_matrices=lambda params, q, U: {"M_s": np.asarray(mass)})
        self._caches = {}

    def cache(self, analysis):
        return self._caches.setdefault(analysis, {})

    def parameter_vector(self, velocity_fps=400.0):
        return np.zeros(1)

    def aeroelastic_matrix(self, q_psf, velocity_fps, parameter_vector=None):
        q = np.asarray(q_psf, dtype=float)
        return self._block(q)


def pair_with_real_part(sigma, omega=3.0):
    """A 2x2 block with eigenvalues sigma(q) ± i omega."""

    def block(q):
        s = sigma(q)
        return np.stack([np.stack([s, omega + 0 * s], -1), np.stack([-omega + 0 * s, s], -1)], -2)

    return Synthetic(block, ("h_dot", "h"), ("h",), [[1.0]])


def one_root(value):
    """A 1x1 block whose eigenvalue is value(q)."""
    return Synthetic(lambda q: value(q)[..., None, None], ("h",), ("h",), [[1.0]])


def solve(model, q_max=100.0, points=11, rtol=1e-9):
    """The one-row kernel (flutter_point) and the batched one (flutter_rows) must agree."""
    single = flutter_point(model, 400.0, q_max, points, rtol)
    batched = flutter_rows(model, np.zeros((2, 1)), 400.0, q_max, points, rtol).point(1)
    assert (single.kind, single.mode) == (batched.kind, batched.mode)
    np.testing.assert_allclose(single.q_psf, batched.q_psf, rtol=1e-12)
    return single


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
def test_traps_between_samples(hump, expected):
    found = solve(pair_with_real_part(lambda q: np.maximum(hump(q), _late(q))))
    assert found.kind == "flutter" and found.mode == "plunge"
    np.testing.assert_allclose(found.q_psf, expected, rtol=1e-8)
    np.testing.assert_allclose(found.frequency_hz, 3.0 / (2 * np.pi), rtol=1e-12)


def test_a_root_within_the_marginal_growth_is_not_taken_for_the_crossing():
    """A root whose growth crosses 0 at q = 45 but stays below MARGINAL_GROWTH
    (1e-9 1/s) up to q = 145 is marginal there, as at q = 0 and in the closed
    loop: the first instability is the one at 80. The verification of the
    scan's zero used to test > 0 and took 45 (found on a new machine, where
    an undamped mode's roots rounded to +1e-14 1/s and were called flutter)."""
    found = solve(pair_with_real_part(lambda q: np.maximum(1e-11 * (q - 45.0), _late(q))))
    assert found.kind == "flutter" and found.mode == "plunge"
    np.testing.assert_allclose(found.q_psf, 80.0, rtol=1e-8)


def test_stable_in_range_is_none():
    found = solve(pair_with_real_part(lambda q: -1.0 - q))
    assert found.kind == "none" and np.isnan(found.q_psf) and found.mode == "-"


def test_divergence_of_a_real_root():
    found = solve(one_root(lambda q: -1.0 + q / 47.0))
    assert found.kind == "divergence" and found.frequency_hz == 0.0
    np.testing.assert_allclose(found.q_psf, 47.0, rtol=1e-8)


def test_root_through_infinity_is_a_singularity_not_a_crossing():
    """-1 - 10/(q_s - q): -> -inf below q_s, +inf above; the growth jumps there."""
    q_s = 63.3
    found = solve(one_root(lambda q: -1.0 - 10.0 / (q_s - q)))
    assert found.kind == "mass-singularity" and np.isinf(found.eigenvalue.real)
    np.testing.assert_allclose(found.q_psf, q_s, rtol=1e-8)


def test_each_row_gets_its_own_outcome(model):
    """Rows that flutter, are stable in range and are unstable at q = 0, in
    one batch, in row order: none dropped."""
    base = model.parameter_vector(400.0)
    rows = np.repeat(base[None], 3, axis=0)
    damping = model.parameter_names.index("zeta_theta")
    stiffness = model.parameter_names.index("K_theta")
    rows[1, stiffness] *= 20.0  # a stiff wing: no flutter below 200 psf
    rows[2, damping] = -0.05  # negative structural damping: unstable in still air
    found = flutter_rows(model, rows, 400.0, q_max_psf=200.0)
    assert found.kind == ("flutter", "none", "unstable")
    assert found.q_psf[2] == 0.0 and np.isnan(found.q_psf[1])
    # the one-row kernel samples the grid, the batched one interpolates: the same zero to rounding
    np.testing.assert_allclose(found.point(0).q_psf, flutter_point(model, 400.0, q_max_psf=200.0).q_psf, rtol=1e-12)


def _augmented(model, velocity=400.0):
    """The BACT block with two first-order lag states driven by the pitch
    rate and feeding back into both coordinates' accelerations."""
    params = model.parameter_vector(velocity)
    coupling = np.array([[0.0, 4.0, 0.0, 0.0], [0.0, 0.0, 0.0, 9.0]])  # lag rows: from theta_dot and theta
    feedback = np.array([[0.2, -0.1], [-1.5, 0.8], [0.0, 0.0], [0.0, 0.0]])  # into h_ddot, theta_ddot

    def block(q):
        A = model.aeroelastic_matrix(q, velocity, params)
        lags = np.broadcast_to(np.diag([-60.0, -140.0]), (*A.shape[:-2], 2, 2))
        scaled = feedback * (np.asarray(q)[..., None, None] / 150.0)
        top = np.concatenate([A, scaled], axis=-1)
        bottom = np.concatenate([np.broadcast_to(coupling, (*A.shape[:-2], 2, 4)), lags], axis=-1)
        return np.concatenate([top, bottom], axis=-2)

    mass = model.second_order(0.0, velocity)["M_s"]
    states = (*model.aeroelastic_states, "lag_1", "lag_2")
    return Synthetic(block, states, model.coordinate_names, mass), block


def test_augmented_block_against_a_fine_eigenvalue_scan(model):
    """A 6-state block: the flutter point matches a 0.01 psf eigenvalue scan
    refined by bisection, and the lag modes are named after their states."""
    synthetic, block = _augmented(model)
    found = flutter_rows(synthetic, np.zeros((1, 1)), 400.0, 1000.0).point(0)

    def growth(q):
        return np.linalg.eigvals(block(np.atleast_1d(q))).real.max(axis=-1)

    q = np.arange(0.0, 400.0, 0.01)
    k = int(np.argmax(growth(q) > 0))
    lo, hi = q[k - 1], q[k]
    while hi - lo > 1e-9 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if growth(mid)[0] > 0 else (mid, hi)
    assert found.kind == "flutter"
    np.testing.assert_allclose(found.q_psf, hi, rtol=2e-6)
    values = np.linalg.eigvals(block(np.array([found.q_psf])))[0]
    critical = values[np.argmax(values.real)]
    np.testing.assert_allclose(found.frequency_hz, abs(critical.imag) / (2 * np.pi), rtol=1e-6)
    from bact_symbolic.analysis.modes import in_vacuo_modes

    modes = in_vacuo_modes(synthetic, block(np.zeros(1)), np.zeros((1, 1)), np.array([400.0]))
    names = modes.names(0)
    assert sorted(names) == ["lag_1", "lag_2", "pitch", "pitch", "plunge", "plunge"]


def test_characteristic_polynomial_and_routh_hurwitz_against_eigenvalues():
    rng = np.random.default_rng(5)
    for n in range(1, 9):
        A = rng.normal(size=(4000, n, n)) - rng.uniform(0, 2, size=(4000, 1, 1)) * np.eye(n)
        a = characteristic_coefficients(A)
        expected = np.array([np.poly(x)[1:] for x in A[:40]])
        np.testing.assert_allclose(a[:40], expected, rtol=1e-9, atol=1e-9)
        stable, _, a_n = stability_margins(a)
        values = np.linalg.eigvals(A)
        np.testing.assert_array_equal(stable, values.real.max(axis=-1) < 0)
        np.testing.assert_allclose(a_n, np.prod(-values, axis=-1).real, rtol=1e-8, atol=1e-10)


def test_routh_array_against_eigenvalues_and_the_hurwitz_determinants():
    rng = np.random.default_rng(6)
    for n in range(1, 15):
        A = rng.normal(size=(3000, n, n)) - rng.uniform(0, 2.5, size=(3000, 1, 1)) * np.eye(n)
        a = characteristic_coefficients(A)
        stable, last, a_n = routh_margins(a)
        np.testing.assert_array_equal(stable, np.linalg.eigvals(A).real.max(axis=-1) < 0)
        _, expected_last, expected_a_n = stability_margins(a)
        assert stable.sum() > 3, n
        np.testing.assert_allclose(last[stable], expected_last[stable], rtol=1e-9)
        np.testing.assert_array_equal(a_n, expected_a_n)


def crossing_modes():
    """Two uncoupled modes whose frequencies cross at q = 50 with nearly equal
    damping: plunge (h) 2 -> 4 rad/s, pitch (theta) 3.5 -> 2.5 rad/s, and the
    pitch mode goes unstable at q = 80. Matching the three-point path by
    distance would confuse them; the kernel must refine where they meet."""

    def block(q):
        a = np.zeros((*q.shape, 4, 4))
        for dot, disp, sigma, omega in (
            (0, 2, -0.05 + 0 * q, 2.0 + 0.02 * q),
            (1, 3, (q - 80.0) / 1000.0, 3.5 - 0.01 * q),
        ):
            a[..., dot, dot] = a[..., disp, disp] = sigma
            a[..., dot, disp], a[..., disp, dot] = omega, -omega
        return a

    return Synthetic(block, ("h_dot", "theta_dot", "h", "theta"), ("h", "theta"), np.eye(2))


def test_tracking_through_a_frequency_crossing_names_the_right_mode(monkeypatch):
    from bact_symbolic.analysis import flutter_search

    refined = []
    critical = flutter_search._critical
    monkeypatch.setattr(flutter_search, "_critical", lambda *a: refined.append(1) or critical(*a))
    model = crossing_modes()
    single = flutter_point(model, 400.0, 100.0, 101)
    assert refined  # the three-point path was ambiguous and refined
    batch = flutter_rows(model, np.zeros((3, 1)), 400.0, 100.0, 101)
    for found in (single, batch.point(2)):
        assert found.kind == "flutter" and found.mode == "pitch"
        np.testing.assert_allclose(found.q_psf, 80.0, rtol=1e-6)
        np.testing.assert_allclose(found.frequency_hz, 2.7 / (2 * np.pi), rtol=1e-6)


def _perturbed_rows(model, rows=48, seed=3):
    base = model.parameter_vector(400.0)
    rng = np.random.default_rng(seed)
    return base[None] * (1 + 0.1 * rng.standard_normal((rows, base.size)))


def _sampled_scan(evaluate, k, grid):
    evaluate.order = None  # as for a block of any other form
    return flutter_search._scan(evaluate, k, grid)


def _assert_same_margins(interpolated, sampled, rows):
    np.testing.assert_array_equal(interpolated.first[rows], sampled.first[rows])
    for r in rows:
        both = ~np.isnan(interpolated.margins[r]) & ~np.isnan(sampled.margins[r])
        assert both[: sampled.first[r] + 1].all()
        a, b = interpolated.margins[r][both], sampled.margins[r][both]
        size = np.abs(sampled.margins[r, : sampled.first[r] + 1]).max(axis=0)
        assert np.all(np.abs(a - b).reshape(-1, 2) <= 1e-8 * np.abs(b).reshape(-1, 2) + 1e-10 * size)


@pytest.mark.parametrize("augmented", [False, True], ids=["paper", "lag-and-mode"])
def test_interpolated_scan_reproduces_the_sampled_scan(model, augmented):
    """The batched scan interpolates det M(q̄)·det(sI − A(q̄)) in q̄ (degree at
    most the number of the pencil's rows that move with q̄: here the mass
    rows, one per coordinate); its margins on the grid must be those of the
    block evaluated at every sample, for perturbed rows and for a 7-state block."""
    if augmented:
        from test_augmentations import augmented as derive_augmented

        from bact_symbolic.derivation.augmentations import spec

        model = derive_augmented(spec("circulatory_lags", count=1), spec("structural_mode")).with_parameters(
            lag_amplitude_1=0.3, lag_pole_1=0.12, mode_frequency_hz=11.0, mode_mass=1.0, mode_phi_theta=0.05
        )
    params = _perturbed_rows(model)
    speed = np.full(params.shape[0], 400.0)
    grid = np.linspace(0.0, 1000.0, 201)
    evaluate = flutter_search.block_evaluator(model, params, speed)
    assert evaluate.order == len(model.coordinate_names) < len(model.aeroelastic_states)
    interpolated = flutter_search._scan(evaluate, params.shape[0], grid)
    assert (interpolated.first < grid.size).all()
    _assert_same_margins(interpolated, _sampled_scan(evaluate, params.shape[0], grid), range(params.shape[0]))


class _WrongDegree(flutter_search.BlockEvaluator):
    """det M(q̄) times 1 + (q̄/300)^(n+1) on the even rows: a degree above the bound, which the check node must see."""

    def mass_determinant(self, rows, q):
        bent = 1 + (np.asarray(q) / 300.0) ** (self.order + 1) * (np.asarray(rows)[:, None] % 2 == 0)
        return super().mass_determinant(rows, q) * bent


def test_rows_that_fail_the_check_are_sampled(model):
    params = _perturbed_rows(model, rows=6)
    speed = np.full(6, 400.0)
    grid = np.linspace(0.0, 1000.0, 201)
    scan = flutter_search._scan(_WrongDegree(model, params, speed), 6, grid)
    sampled = _sampled_scan(flutter_search.block_evaluator(model, params, speed), 6, grid)
    np.testing.assert_array_equal(scan.margins[::2], sampled.margins[::2])  # the same path: the same numbers
    assert (scan.done[1::2] != sampled.done[1::2]).all()  # the odd rows are interpolated (other chunks)
    _assert_same_margins(scan, sampled, range(6))


def test_the_second_order_scan_gives_the_sampled_margins(model):
    """For the paper's block the one-row kernel forms det(M s² − V s − K) from
    the block's coefficients (quadratics in q̄) instead of evaluating the
    block on the grid: its margins are the sampled scan's times a constant
    positive factor (the sampled one's 1/scale powers), with the same first
    unstable sample, at several speeds and for perturbed parameters."""
    from bact_symbolic.analysis import flutter_one

    grid = np.linspace(0.0, 1000.0, 201)
    for velocity, params in ((400.0, model.parameter_vector(400.0)), (250.0, _perturbed_rows(model)[3])):
        evaluate = flutter_search.block_evaluator(model, params[None], np.array([velocity]))
        exact = flutter_one._second_order_scan(evaluate, grid)
        sampled = flutter_one._sampled_scan(evaluate, grid)
        assert exact is not None and exact.first[0] == sampled.first[0] < grid.size
        done = int(sampled.done[0])
        ratio = exact.margins[0, :done] / sampled.margins[0, :done]
        np.testing.assert_allclose(ratio / ratio[0], 1.0, rtol=1e-9)
        assert np.all(ratio > 0)


def test_names_of_many_rows_are_each_rows_names(model):
    """``InVacuoModes.names_at`` (all rows at once) against ``name`` row by row,
    on 300 perturbed parameter vectors, and on hand-built modes with numbered
    names ("plunge 1", "plunge 2")."""
    from bact_symbolic.analysis.flutter_search import block_evaluator
    from bact_symbolic.analysis.modes import in_vacuo_modes

    rng = np.random.default_rng(12)
    params = model.parameter_vector(400.0) * (1 + 0.3 * rng.uniform(-1, 1, (300, len(model.parameter_names))))
    speeds = np.full(300, 400.0)
    modes = in_vacuo_modes(
        model, block_evaluator(model, params, speeds)(np.arange(300), np.zeros((300, 1)))[:, 0], params, speeds
    )
    columns = rng.integers(-1, 4, 300)
    expected = tuple(modes.name(i, int(c)) if c >= 0 else "-" for i, c in enumerate(columns))
    assert modes.names_at(columns) == expected
    assert len(set(expected)) >= 3
    one = modes.row(5)
    assert one.names_at(columns[:7]) == tuple(one.name(0, int(c)) if c >= 0 else "-" for c in columns[:7])
    from bact_symbolic.analysis.modes import InVacuoModes

    base = np.array([[0, 0, 0, 0], [0, 0, 1, 1], [1, 1, 0, 0]])
    rank = np.array([[0, 0, 1, 1], [0, 0, 0, 0], [0, 0, 0, 0]])
    numbered = np.array([[True] * 4, [False] * 4, [False] * 4])
    built = InVacuoModes(np.zeros((3, 4), dtype=complex), base, rank, numbered, ("plunge", "pitch"))
    picked = np.array([2, 0, 3])
    assert built.names_at(picked) == ("plunge 2", "plunge", "plunge")
    assert built.names_at(np.array([0, 2, -1])) == ("plunge 1", "pitch", "-")


def test_rows_solved_in_blocks_give_each_rows_result(model, monkeypatch):
    """``flutter_rows`` over more rows than ``ROWS_PER_BLOCK``: the blocks'
    results in row order, as the rows solved at once (to rounding)."""
    from bact_symbolic.analysis import flutter

    rng = np.random.default_rng(21)
    params = model.parameter_vector(400.0) * (1 + 0.2 * rng.uniform(-1, 1, (250, len(model.parameter_names))))
    params[::7, model.parameter_names.index("C_Malpha")] *= -2  # stable in range: "none"
    speeds = rng.uniform(250.0, 500.0, 250)
    whole = flutter_rows(model, params, speeds)
    monkeypatch.setattr(flutter, "ROWS_PER_BLOCK", 100)
    blocks = flutter_rows(model, params, speeds)
    assert blocks.kind == whole.kind and blocks.mode == whole.mode and len(set(whole.kind)) >= 2
    np.testing.assert_array_equal(blocks.velocity_fps, whole.velocity_fps)
    np.testing.assert_allclose(blocks.q_psf, whole.q_psf, rtol=1e-12)
    np.testing.assert_allclose(blocks.frequency_hz, whole.frequency_hz, rtol=1e-10)


def _follow_by_loops(start, path_q, path_values):
    """``modes.follow``'s rule written out root by root (the reference): each
    step matched to the linear prediction (Hungarian assignment), a root
    flagged where a candidate held by a differently named root is less than
    CLEAR_RATIO times farther than the nearest held by its own name, and so
    is the rival holding that candidate."""
    from scipy.optimize import linear_sum_assignment

    from bact_symbolic.analysis.modes import CLEAR_RATIO

    k, count, n = path_values.shape
    ordered, flags = np.empty(path_values.shape, dtype=complex), np.zeros(path_values.shape, dtype=bool)
    for r in range(k):
        codes = start.codes[r]
        before_q = before = None
        previous_q, previous = 0.0, start.eigenvalues[r]
        for t in range(count):
            q = path_q[r, t]
            predicted = (
                previous
                if before is None
                else previous + (previous - before) * (q - previous_q) / (previous_q - before_q)
            )
            cost = np.abs(predicted[:, None] - path_values[r, t][None, :])
            match = linear_sum_assignment(cost)[1]
            owner = {int(match[i]): i for i in range(n)}
            for i in range(n):
                kin = min(cost[i, j] for j in range(n) if codes[owner[j]] == codes[i])
                for j in range(n):
                    if codes[owner[j]] != codes[i] and cost[i, j] < CLEAR_RATIO * kin:
                        flags[r, t, i] = flags[r, t, owner[j]] = True
            before_q, before = previous_q, previous
            previous_q, previous = q, path_values[r, t][match]
            ordered[r, t] = previous
    return ordered, flags


@pytest.mark.parametrize("count", [3, 6, 16])
@pytest.mark.parametrize("k", [3, 400])
def test_follow_orders_and_flags_as_its_rule_says(k, count):
    """``follow`` (batched, shuffled candidates, namesakes among the roots)
    against the rule written out with loops, on paths that pass close to each
    other so that flags are raised; both the small and the unrolled
    reductions, on short and long paths."""
    from bact_symbolic.analysis.modes import InVacuoModes, follow

    rng = np.random.default_rng(22)
    n = 4
    start_values = rng.normal(size=(k, n)) + 1j * rng.normal(size=(k, n))
    drift = 0.4 * (rng.normal(size=(k, 1, n)) + 1j * rng.normal(size=(k, 1, n)))
    steps = np.arange(1, count + 1)[None, :, None]
    true_values = start_values[:, None, :] + drift * steps + 0.05 * rng.normal(size=(k, count, n))
    shuffled = np.take_along_axis(true_values, rng.permuted(np.tile(np.arange(n), (k, count, 1)), axis=2), axis=2)
    base = np.tile(np.array([0, 0, 1, 2]), (k, 1))
    start = InVacuoModes(
        start_values, base, np.array([[0, 1, 0, 0]] * k), np.array([[True, True, False, False]] * k), ("a", "b", "c")
    )
    path_q = np.tile(np.arange(1.0, count + 1), (k, 1))
    ordered, flags = follow(start, path_q, shuffled, steps=True)
    expected_ordered, expected_flags = _follow_by_loops(start, path_q, shuffled)
    np.testing.assert_array_equal(ordered, expected_ordered)
    np.testing.assert_array_equal(flags, expected_flags)
    assert flags.any() and not flags.all()


@pytest.mark.parametrize("resume", [2, 5, 12])
def test_follow_resumed_from_an_origin_continues_the_whole_path(resume):
    """``follow`` from an ``Origin`` (the last two ordered points of a path)
    on the rest of the path gives what following the whole path gave there."""
    from bact_symbolic.analysis.modes import InVacuoModes, Origin, follow

    rng = np.random.default_rng(5)
    k, n, count = 30, 6, 16
    start_values = rng.normal(size=(k, n)) + 1j * rng.normal(size=(k, n))
    drift = 0.3 * (rng.normal(size=(k, 1, n)) + 1j * rng.normal(size=(k, 1, n)))
    true_values = start_values[:, None, :] + drift * np.arange(1, count + 1)[None, :, None]
    true_values += 0.03 * rng.normal(size=true_values.shape)
    shuffled = np.take_along_axis(true_values, rng.permuted(np.tile(np.arange(n), (k, count, 1)), axis=2), axis=2)
    base = np.tile(np.arange(n) // 2, (k, 1))
    start = InVacuoModes(start_values, base, np.zeros((k, n), dtype=int), np.zeros((k, n), dtype=bool), ("a", "b", "c"))
    path_q = np.tile(np.cumsum(rng.uniform(0.5, 1.5, count)), (k, 1))
    whole, whole_flags = follow(start, path_q, shuffled, steps=True)
    origin = Origin(path_q[:, resume - 1], whole[:, resume - 1], path_q[:, resume - 2], whole[:, resume - 2])
    tail, tail_flags = follow(start, path_q[:, resume:], shuffled[:, resume:], origin=origin, steps=True)
    np.testing.assert_array_equal(tail, whole[:, resume:])
    np.testing.assert_array_equal(tail_flags, whole_flags[:, resume:])


@pytest.mark.parametrize("count", [2, 24])
def test_follow_carries_crossing_roots_straight_through(count):
    """Roots on straight lines that cross (the nearest candidate of the last
    point changes hands there) come out on their own lines: the linear
    prediction, not the nearest neighbour, decides. The truth is the lines."""
    from bact_symbolic.analysis.modes import InVacuoModes, follow

    t = np.linspace(1.0, 2.0, count) / 2.0  # q̄ from 0.5 to 1
    lines = np.array([-1.0 + 0.5j, 1.0 + 0.5j, -1.0 - 0.5j, 1.0 - 0.5j]), np.array([4.0, -4.0, 4.0, -4.0])
    start_values, slope = lines
    true_values = start_values[None, :] + slope[None, :] * t[:, None]  # the pairs cross at t = 0.25
    shuffled = true_values[:, ::-1][None]
    start = InVacuoModes(start_values[None], np.array([[0, 1, 0, 1]]), np.zeros((1, 4), dtype=int),
                         np.zeros((1, 4), dtype=bool), ("a", "b"))  # fmt: skip
    path_q = np.concatenate([[0.05, 0.1], t])[None]
    values = np.concatenate([(start_values + slope * path_q[0, :2, None])[:, ::-1][None], shuffled], axis=1)
    ordered, _ = follow(start, path_q, values, steps=True)
    np.testing.assert_allclose(ordered[0, 2:], true_values, atol=1e-12)


@pytest.mark.parametrize("k", [1, 300])
def test_a_row_whose_structural_mass_is_singular_is_a_mass_singularity_at_zero(k):
    """A sample with m I_θ = s_hθ² exactly (here 4 × 1 = 2²) has no
    in-vacuo modes: that row is a mass singularity at q̄ = 0 with its pole at
    infinity, and the other rows are what they are without it (the
    closed-form eigenvalues at 300 rows, LAPACK at one). It used to make the
    whole call raise while naming the in-vacuo modes."""
    import bact_symbolic

    model = bact_symbolic.load_model()
    names = model.parameter_names
    rng = np.random.default_rng(4)
    rows = np.asarray(model.parameter_vector(400.0), dtype=float) * rng.normal(1.0, 0.02, (k, len(names)))
    singular = rows.copy()
    singular[k // 2, [names.index("m"), names.index("I_theta"), names.index("s_htheta")]] = 4.0, 1.0, 2.0
    result = flutter_rows(model, singular, 400.0)
    middle = k // 2
    assert result.kind[middle] == "mass-singularity" and result.q_psf[middle] == 0.0
    assert result.mode[middle] == "-" and np.isinf(result.eigenvalue[middle].real)
    others = [i for i in range(k) if i != middle]
    if others:
        reference = flutter_rows(model, rows[others], 400.0)
        assert tuple(result.kind[i] for i in others) == reference.kind
        assert tuple(result.mode[i] for i in others) == reference.mode
        np.testing.assert_allclose(result.q_psf[others], reference.q_psf, rtol=1e-12)


def test_one_point_on_a_singular_structural_mass_is_a_mass_singularity_at_zero():
    """``flutter_point`` and ``closed_loop_flutter_point`` on a model whose
    structural mass is exactly singular (m I_θ = s_hθ² = 4) give what
    ``flutter_rows`` gives for that row: a mass singularity at q̄ = 0. They
    used to raise numpy's LinAlgError; a model whose mass is merely close to
    singular is still solved."""
    import bact_symbolic
    from bact_symbolic.analysis.flutter import flutter_point
    from bact_symbolic.controller.file import make_controller
    from bact_symbolic.controller.flutter import closed_loop_flutter_point

    model = bact_symbolic.load_model().with_parameters(m=4.0, I_theta=1.0, s_htheta=2.0)
    row = flutter_rows(model, np.asarray(model.parameter_vector(400.0), dtype=float)[None], 400.0)
    assert row.kind == ("mass-singularity",) and row.q_psf[0] == 0.0
    point = flutter_point(model, 400.0)
    assert (point.kind, point.q_psf, point.mode) == ("mass-singularity", 0.0, "-") and np.isinf(point.eigenvalue.real)
    controller = make_controller(["tei"], ["te_cmd"], [[-20.0]], [[1.0]], [[-0.2]], [[0.0]])
    closed = closed_loop_flutter_point(model, controller, 400.0)
    assert (closed.kind, closed.q_psf, closed.mode) == ("mass-singularity", 0.0, "-")
    # nearly singular: solved, the apparent mass cancelling the little structural mass left just above 0
    # (without a warning: the kind of the bracket's infinite middle is a jump)
    near = bact_symbolic.load_model().with_parameters(m=4.0, I_theta=1.0 + 1e-9, s_htheta=2.0)
    point = flutter_point(near, 400.0)
    assert point.kind == "mass-singularity" and 0 < point.q_psf < 1e-3
    # the closed loop too, with a controller that does not move it (found by review: its search met a
    # q̄ whose mass solve is singular in working precision, and numpy's LinAlgError escaped)
    silent = make_controller(["tei"], ["te_cmd"], [[-20.0]], [[1.0]], [[0.0]], [[0.0]])
    closed = closed_loop_flutter_point(near, silent, 400.0)
    assert closed.kind == "mass-singularity" and closed.q_psf == pytest.approx(point.q_psf, rel=1e-5)


def test_an_undamped_structure_is_marginal_at_zero_not_unstable(paper_parameters):
    """ζ_h = ζ_θ = 0 (the standard undamped-structure assumption): the
    in-vacuo roots sit on the imaginary axis, their real parts rounding to
    ±1e-15, which the strict test at q̄ = 0 called "already unstable". The
    flutter point is where the hand-coded Eq 22 plant's largest real part
    crosses zero (bisection on its eigenvalues), the same in flutter_point,
    flutter_rows (an undamped row among damped ones) and the zero-gain
    closed loop; a structure with negative damping is still unstable at 0."""
    import bact_symbolic
    import hand_reference
    from bact_symbolic.analysis.flutter import flutter_point
    from bact_symbolic.controller.file import make_controller
    from bact_symbolic.controller.flutter import closed_loop_flutter_point
    from bact_symbolic.errors import InputError

    undamped = dict(paper_parameters, zeta_h=0.0, zeta_theta=0.0)

    def growth(q):
        return np.linalg.eigvals(hand_reference.eq22(undamped, q, 400.0)["A"]).real.max()

    lo, hi = 100.0, 200.0
    assert growth(1.0) < 0 and growth(lo) < 0 < growth(hi)
    for _ in range(60):
        lo, hi = (lo, 0.5 * (lo + hi)) if growth(0.5 * (lo + hi)) > 0 else (0.5 * (lo + hi), hi)
    model = bact_symbolic.load_model().with_parameters(zeta_h=0.0, zeta_theta=0.0)
    point = flutter_point(model, 400.0)
    assert point.kind == "flutter" and point.mode == "pitch"
    assert point.q_psf == pytest.approx(lo, rel=1e-6)
    base = np.asarray(bact_symbolic.load_model().parameter_vector(400.0), dtype=float)
    names = model.parameter_names
    rows = np.repeat(base[None], 5, axis=0)
    rows[2, [names.index("zeta_h"), names.index("zeta_theta")]] = 0.0
    result = flutter_rows(model, rows, 400.0)
    reference = flutter_rows(model, base[None], 400.0)
    assert result.q_psf[2] == pytest.approx(lo, rel=1e-6) and result.kind[2] == "flutter"
    np.testing.assert_allclose(np.delete(result.q_psf, 2), reference.q_psf[0], rtol=1e-12)
    zero_gain = make_controller(["tei"], ["te_cmd"], [[-20.0]], [[1.0]], [[0.0]], [[0.0]])
    assert closed_loop_flutter_point(model, zero_gain, 400.0).q_psf == pytest.approx(lo, rel=1e-6)
    with pytest.raises(InputError, match="already unstable"):
        flutter_point(bact_symbolic.load_model().with_parameters(zeta_theta=-0.01), 400.0)


def test_a_mass_determinant_that_changes_sign_or_vanishes_across_the_bracket_makes_a_singularity():
    """``mass_flips`` (the kind's check on det M over the final bracket), for one row and
    many, and in plain numbers (``flutter_one``): True across the apparent-mass singularity
    of a structural mass singular to 4e-9 (1.82e-5 psf) and where det M is zero to working
    precision at an end; False across ordinary flutter. With it ``_kind`` says singularity
    whatever the growth looks like."""
    import bact_symbolic
    from bact_symbolic.analysis import flutter_one
    from bact_symbolic.analysis.flutter import mass_singularity

    near = bact_symbolic.load_model().with_parameters(m=4.0, I_theta=1.0 + 1e-9, s_htheta=2.0)
    q_s = mass_singularity(near, np.linspace(0.0, 1.0, 11), 400.0, 1e-9)
    params = np.asarray(near.parameter_vector(400.0), dtype=float)
    one = flutter_search.block_evaluator(near, params[None], np.array([400.0]))
    many = flutter_search.block_evaluator(near, np.repeat(params[None], 3, axis=0), np.full(3, 400.0))
    lo, hi = np.array([0.5 * q_s, 150.0, 0.0]), np.array([2.0 * q_s, 152.0, q_s])
    expected = [True, False, True]  # across it; ordinary flutter; det M in rounding of 0 at q_s
    assert flutter_search.mass_flips(many, np.arange(3), lo, hi).tolist() == expected
    for k in range(3):
        assert flutter_search.mass_flips(one, np.zeros(1, dtype=int), lo[k : k + 1], hi[k : k + 1])[0] == expected[k]
        assert flutter_one._mass_flips(one, float(lo[k]), float(hi[k])) == expected[k]
    linear = np.array([[-1.0, 0.0, 1.0]])
    pair = np.array([[2.0 + 10j, 2.0 - 10j]])
    row = np.zeros(1, dtype=int)
    assert flutter_search._kind(linear, pair, one, row, lo[:1], hi[:1])[0] == flutter_search.SINGULARITY
    assert flutter_search._kind(linear, pair, one, row, lo[1:2], hi[1:2])[0] == flutter_search.FLUTTER


def test_following_one_row_gives_the_batched_rows_answer_bit_for_bit():
    """``modes.follow`` takes one row its own way (matches step by step, flags at once); a batch of
    two rows the batched way. The same row in both gives the same numbers, flags and ties included
    (random paths, some rounded so that distances tie, some resumed from an ``Origin``, some real,
    some with steps of zero width or from q̄ = 0, some with a NaN)."""
    from bact_symbolic.analysis.modes import InVacuoModes, Origin, follow

    rng = np.random.default_rng(5)
    for trial in range(600):
        n, count = int(rng.integers(1, 16)), int(rng.integers(1, 12))
        start_values = rng.standard_normal(n) + 1j * rng.standard_normal(n)
        path = start_values + np.cumsum(
            0.3 * (rng.standard_normal((count, n)) + 1j * rng.standard_normal((count, n))), 0
        )
        if trial % 3 == 0:
            start_values, path = np.round(start_values, 1), np.round(path, 1)
        path = np.array([row[rng.permutation(n)] for row in path])
        base, rank = rng.integers(0, 3, (1, n)), rng.integers(0, 2, (1, n))
        q = np.sort(rng.uniform(0.1, 5.0, count))[None]
        if trial % 5 == 0:  # real roots only
            start_values, path = start_values.real, path.real
        if trial % 7 == 0:  # a step of zero width, or a path from q̄ = 0 (found by review: it raised)
            q[0, -1 if count > 1 and trial % 2 else 0] = q[0, -2] if count > 1 and trial % 2 else 0.0
        if trial % 11 == 0:
            path = np.where(np.arange(n) == 0, np.nan, path)
        origin = None
        if trial % 2:
            before = (np.zeros(1), start_values[None]) if trial % 4 == 1 else (None, None)
            origin = Origin(np.array([0.05]), 1.01 * start_values[None], *before)

        def twice(x):
            return None if x is None else np.concatenate([x, x])

        one = InVacuoModes(start_values[None], base, rank, np.zeros((1, n), dtype=bool), ("a", "b", "c"))
        two = InVacuoModes(*(twice(x) for x in (one.eigenvalues, base, rank, one.numbered)), one.labels)
        batched_origin = None if origin is None else Origin(*(twice(x) for x in vars(origin).values()))
        for steps in (False, True):
            with np.errstate(all="ignore"):
                alone = follow(one, q, path[None], origin=origin, steps=steps)
                batched = follow(two, twice(q), twice(path[None]), origin=batched_origin, steps=steps)
            for a, b in zip(alone, batched, strict=True):
                assert a.dtype == b.dtype and np.array_equal(a[0], b[0], equal_nan=True), (trial, steps)


def test_the_assignment_takes_a_non_finite_cost_with_scipy_loaded_too():
    """``modes.assignment`` takes scipy's solver once scipy.optimize is loaded; that one refuses a
    NaN or infinite cost (a root at a mass singularity), which ours takes as dearer than any finite
    one: with such a cost it is ours, whatever is loaded. The reference: the least-cost matching
    by enumeration of the permutations with fewest non-finite entries."""
    import itertools

    import scipy.optimize  # noqa: F401  (loaded: the path under test)

    from bact_symbolic.analysis.modes import assignment

    cost = np.array([[1.0, 1.5, np.nan], [0.9, np.inf, 2.0], [0.8, 3.0, 0.5]])
    columns = assignment(cost)

    def key(p):
        entries = cost[np.arange(3), list(p)]
        return (int((~np.isfinite(entries)).sum()), float(entries[np.isfinite(entries)].sum()))

    assert tuple(columns.tolist()) == min(itertools.permutations(range(3)), key=key)
