"""The closed-loop flutter kernel (``controller.loop_search``): on matrices
whose eigenvalues are known in closed form (a crossing, a hump that crosses
and turns back, one that crosses between two grid samples, one that turns
back short of zero, a divergence, a digital loop), and on the closed loops
of the test controllers against the search on every grid sample (which the
kernel must agree with to the tolerance)."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import controllers
from bact_symbolic.controller import loop_search
from bact_symbolic.controller.file import load_controller, make_controller
from bact_symbolic.controller.flutter import _prepared, _sampled_point, closed_loop_flutter_point


def pair_block(growth, frequency_rad_s):
    """A real 2 x 2 block with eigenvalues growth ± i frequency."""
    return np.array([[growth, frequency_rad_s], [-frequency_rad_s, growth]])


def kernel_for(growth_of_q, frequency=20.0, rest=(-3.0, -50.0)):
    """An evaluator of block-diagonal matrices: a pair with growth ``growth_of_q(q)``, two fixed real poles."""

    def matrix(q):
        q = np.asarray(q, dtype=float)
        out = np.zeros((q.size, 4, 4))
        for k, x in enumerate(q):
            out[k, :2, :2] = pair_block(growth_of_q(x), frequency + 0.01 * x)
            out[k, 2, 2], out[k, 3, 3] = rest
        return out

    return loop_search.LoopEvaluator(matrix, 0.0, 1e-9)


def run(evaluator, q_max=1000.0, points=201, rtol=1e-8):
    """The kernel's crossing (None where it leaves it to the search on every sample)."""
    start = np.linalg.eigvals(evaluator.matrix(np.zeros(1))[0])
    modes = loop_search.start_modes(evaluator, start, ["root"] * start.size)
    return loop_search.search(evaluator, modes, q_max, points, rtol)


def zero_of(growth, lo, hi):
    """Where the growth reaches the marginal growth (1e-9 1/s) in [lo, hi]."""
    return brentq(lambda q: growth(q) - 1e-9, lo, hi, xtol=1e-12, rtol=1e-14)


def test_a_plain_crossing_is_found_to_the_tolerance():
    found = run(kernel_for(lambda q: -2.0 + 0.01 * q + 2e-6 * q**2))
    root = (-0.01 + math.sqrt(1e-4 + 8e-6 * (2.0 + 1e-9))) / 4e-6  # g(q) = marginal growth
    assert found is not None and abs(found.q_psf / root - 1) < 1e-8
    assert abs(found.mu.imag - (20.0 + 0.01 * root)) < 1e-6


def test_a_hump_that_turns_back_is_its_first_crossing():
    """Unstable over about 20 psf (four grid steps) below 300 psf and stable
    again after, then unstable for good past 400 psf: the first crossing is
    the hump's."""

    def growth(q):
        return -1.0 + 1.2 * math.exp(-(((q - 300.0) / 20.0) ** 2)) + 0.002 * q

    found = run(kernel_for(growth))
    assert found is not None and abs(found.q_psf / zero_of(growth, 250.0, 300.0) - 1) < 1e-8


def test_a_hump_that_crosses_between_two_samples_is_caught_by_the_margins():
    """Stable at every grid sample, unstable between two of them (300 and 305
    psf): the margins' dip there is refined, and the crossing is the dip's,
    not the late one (or the kernel leaves it to the search on every sample)."""

    def growth(q):
        return -0.8 + 0.6 * math.exp(-(((q - 302.5) / 4.0) ** 2)) + 0.001 * q  # +0.1 at 302.5 psf

    samples = np.linspace(0.0, 1000.0, 201)
    assert max(growth(q) for q in samples if q < 700) < 0  # every sample before the late crossing is stable
    found = run(kernel_for(growth))
    assert found is None or abs(found.q_psf / zero_of(growth, 295.0, 302.5) - 1) < 1e-8


def test_a_hump_that_turns_back_short_of_zero_is_passed_over():
    def growth(q):
        return -1.0 + 0.8 * math.exp(-(((q - 300.0) / 20.0) ** 2)) + 0.0005 * q  # -0.05 at its peak

    found = run(kernel_for(growth))
    root = (1.0 + 1e-9) / 0.0005  # the linear rise reaches zero at 2000 psf: out of range
    assert root > 1000.0
    assert found is not None and math.isnan(found.q_psf)


def test_a_real_root_through_zero():
    def matrix(q):
        q = np.asarray(q, dtype=float)
        out = np.zeros((q.size, 3, 3))
        out[:, 0, 0] = -4.0 + 0.01 * q  # divergence at 400 psf
        out[:, 1:, 1:] = pair_block(-1.0, 30.0)
        return out

    found = run(loop_search.LoopEvaluator(matrix, 0.0, 1e-9))
    assert found is not None and abs(found.q_psf / (400.0 + 1e-7) - 1) < 1e-8 and found.mu.imag == 0


def test_a_digital_kernel_crosses_the_unit_circle():
    """z-plane poles r(q) e^{±iθ}: the crossing is where r = 1 (within the marginal growth)."""
    dt = 0.01

    def matrix(q):
        q = np.asarray(q, dtype=float)
        radius = 0.9 + 2e-4 * q  # 1 at 500 psf
        theta = 0.3
        out = np.zeros((q.size, 2, 2))
        out[:, 0, 0] = out[:, 1, 1] = radius * math.cos(theta)
        out[:, 0, 1], out[:, 1, 0] = radius * math.sin(theta), -radius * math.sin(theta)
        return out

    found = run(loop_search.LoopEvaluator(matrix, dt, 1e-9))
    root = (math.exp(1e-9 * dt) - 0.9) / 2e-4
    assert found is not None and abs(found.q_psf / root - 1) < 1e-8


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("loop-search")


def test_the_kernel_agrees_with_the_search_on_every_sample(model, folder):
    """Each test controller, and random static and dynamic gains on the TE
    loop: where the kernel settles a point (and its certification holds) it
    brackets the crossing the search on every sample finds, with its kind and
    frequency; and it settles most of them (else it would only be the fallback)."""
    loops = [load_controller(controllers.write(folder, name), model) for name in controllers.CONTROLLERS]
    rng = np.random.default_rng(7)
    for _ in range(6):
        loops.append(make_controller(["tei", "teo"], ["te_cmd"], [], [], [], [rng.normal(0, 0.02, 2).tolist()]))
        pole = -abs(rng.normal(20.0, 5.0))
        loops.append(make_controller(["tei"], ["te_cmd"], [[pole]], [[1.0]], [[rng.normal(0, 0.5)]], [[0.0]]))
    settled = tried = 0
    for controller in loops:
        for velocity in (300.0, 400.0):
            point = closed_loop_flutter_point(model, controller, velocity)
            prepared = _prepared(model, controller, velocity)
            common = {"controller": controller.source, "sample_period_s": controller.dt}
            reference = _sampled_point(prepared.growth, np.linspace(0.0, 1000.0, 201), None, 1e-6, common)
            assert point.kind == reference.kind, (controller, velocity, point, reference)
            if math.isnan(reference.q_psf):
                assert math.isnan(point.q_psf)
            else:
                assert abs(point.q_psf / reference.q_psf - 1) < 2e-6, (point, reference)
                if point.kind == "flutter":
                    assert abs(point.frequency_hz / reference.frequency_hz - 1) < 1e-5
            if prepared.modes() is None:
                continue
            tried += 1
            found = loop_search.search(prepared.evaluator, prepared.modes(), 1000.0, 201, 1e-6)
            if found is not None:
                settled += 1
                if not math.isnan(found.q_psf):
                    assert abs(found.q_psf / reference.q_psf - 1) < 2e-6
    assert tried >= len(loops) and settled >= 0.75 * tried, (settled, tried)


def test_noisy_margins_of_a_high_order_loop_go_to_the_sampled_search(model, paper_parameters):
    """A random stable 8-state MIMO controller: the loop's degree-20
    characteristic polynomial has noisy Hurwitz margins (29 humps to refine,
    each about 20 evaluations: 1 s for one point). Past ``MAX_HUMPS`` the
    kernel leaves the point to the search on every sample, which gives the
    hand closure's flutter point."""
    import hand_closure

    rng = np.random.default_rng(1)
    n = 8
    A = rng.normal(size=(n, n)) / np.sqrt(n) - 2.0 * np.eye(n)
    K = make_controller(["tei", "teo"], ["te_cmd", "us_cmd"], A, 0.1 * rng.normal(size=(n, 2)),
                        0.001 * rng.normal(size=(2, n)), np.zeros((2, 2)))  # fmt: skip
    prepared = _prepared(model, K, 400.0)
    assert prepared.modes() is not None
    assert loop_search.search(prepared.evaluator, prepared.modes(), 1000.0, 201, 1e-6) is None  # deferred
    point = closed_loop_flutter_point(model, K, 400.0, rtol=1e-10)
    q_hand, f_hand = hand_closure.flutter(paper_parameters, 400.0, K)
    assert (
        point.kind == "flutter" and abs(point.q_psf / q_hand - 1) < 1e-6 and abs(point.frequency_hz / f_hand - 1) < 1e-6
    )


def test_the_batched_exponential_matches_scipy():
    """``loop.expm`` (one call for a batch, each matrix scaled by its own
    power of two) against ``scipy.linalg.expm`` per matrix, from norms that
    need no squaring to ones that need six."""
    from scipy.linalg import expm as scipy_expm

    from bact_symbolic.controller.loop import expm

    rng = np.random.default_rng(3)
    A = np.concatenate([rng.normal(size=(20, 8, 8)) * scale for scale in (1e-4, 0.05, 1.0, 10.0, 30.0)])
    expected = np.array([scipy_expm(a) for a in A])
    size = np.abs(expected).max(axis=(1, 2), keepdims=True)
    assert np.all(np.abs(expm(A) - expected) <= 1e-11 * size)


def test_the_batched_zoh_of_an_empty_batch_is_empty():
    from bact_symbolic.controller.loop import zoh

    Phi, Gamma = zoh(np.zeros((0, 3, 3)), np.zeros((0, 3, 1)), 0.01, batched=True)
    assert Phi.shape == (0, 3, 3) and Gamma.shape == (0, 3, 1)


@pytest.mark.parametrize("name", ["static", "mimo", "lqg"])
def test_continuous_loops_are_interpolated_exactly(model, folder, name):
    """A continuous loop's δ(q̄)·det(sI − M(q̄)) is quadratic in q̄, with a
    controller feed-through (the algebraic loop) or without: the scan's
    margins from four evaluations equal those of the loop's matrix at every
    grid sample, and the first unstable sample is the same."""
    from bact_symbolic.analysis import flutter_search
    from bact_symbolic.controller.report_section import EXAMPLE

    path = EXAMPLE if name == "lqg" else controllers.write(folder, name)
    prepared = _prepared(model, load_controller(path, model), 400.0)
    evaluator = prepared.evaluator
    assert evaluator.order == 2
    grid = np.linspace(0.0, 1000.0, 201)
    blank = flutter_search._Scan(np.full(1, 201), np.full((1, 201, 2), np.nan), np.zeros(1, dtype=int), None, None)
    _, ok = flutter_search._characteristic_polynomials(evaluator, 1, 1000.0, blank)
    assert ok.all()  # the check node holds: the margins below come from the polynomials, not from sampling
    interpolated = flutter_search._scan(evaluator, 1, grid)
    sampled_evaluator = loop_search.LoopEvaluator(evaluator.matrix, 0.0, evaluator.marginal)
    sampled = flutter_search._scan(sampled_evaluator, 1, grid)
    assert interpolated.first[0] == sampled.first[0] < grid.size
    end = int(sampled.first[0]) + 1
    a, b = interpolated.margins[0, :end], sampled.margins[0, :end]
    size = np.abs(b).max(axis=0)
    assert np.all(np.abs(a - b) <= 1e-7 * np.abs(b) + 1e-9 * size)


def test_the_unstable_root_is_named_through_a_close_approach():
    """Pair "a" sweeps from 14.8 to 39 rad/s (fast at first: as the square
    root of q̄) past pair "b" (20 rad/s), which goes unstable at 400 psf. On
    the coarse path (q̂/3, 2q̂/3, q̂) the nearest match names the unstable
    root "a"; its steps are ambiguous, so they are halved until they are
    not: the unstable root is named "b", as following it on a fine path
    (2000 steps, ``track_modes``) does."""
    from bact_symbolic.analysis.modes import follow, track_modes

    def matrix(q):
        q = np.asarray(q, dtype=float)
        out = np.zeros((q.size, 4, 4))
        for k, x in enumerate(q):
            out[k, :2, :2] = pair_block(-1.92 + x / 400.0, 14.8 + 24.2 * math.sqrt(x / 400.0))
            out[k, 2:, 2:] = pair_block(-1.0 + x / 400.0, 20.0)
        return out

    evaluator = loop_search.LoopEvaluator(matrix, 0.0, 0.0)
    start = np.linalg.eigvals(matrix(np.zeros(1))[0])
    names = ["a" if abs(abs(v.imag) - 14.8) < 1e-9 else "b" for v in start]
    modes = loop_search.start_modes(evaluator, start, names)
    found = loop_search.search(evaluator, modes, 1000.0, 201, 1e-8)
    assert found is not None and abs(found.q_psf / 400.0 - 1) < 1e-8
    fine = np.linspace(0.0, found.q_psf, 2001)
    tracked = track_modes(np.linalg.eigvals(matrix(fine)))
    order = [int(np.argmin(np.abs(tracked[0] - v))) for v in start]
    critical = int(np.argmax(tracked[-1][order].real + 1e-12 * np.sign(tracked[-1][order].imag)))
    assert names[found.column] == names[critical] == "b"
    coarse = found.q_psf * np.array([1 / 3, 2 / 3, 1.0])
    ordered, _ = follow(modes, coarse[None], np.linalg.eigvals(matrix(coarse))[None])  # its flags aside
    assert names[int(np.argmax(ordered[0].real + 1e-12 * np.sign(ordered[0].imag)))] == "a"  # what it corrects


@pytest.mark.parametrize("name", ["static", "mimo", "digital-delay", "digital-mimo", "digital-static-delay"])
def test_a_loop_from_the_coefficients_is_the_closed_plant(model, folder, name):
    """With a controller feed-through, or digital, the kernel's loop matrix
    comes from the model's coefficients (the mass solve, the algebraic loop
    closed on the loop part; the batched, balanced ZOH of that part): it
    equals the loop part's rows and columns of the whole closed loop
    (``close_loop``: every plant state, discretized by scipy's exponential
    one matrix at a time, the algebraic loop solved by ``close_arrays``) at
    q̄ from 0 to past flutter, batched."""
    from bact_symbolic.controller.loop import close_loop

    controller = load_controller(controllers.write(folder, name), model)
    prepared = _prepared(model, controller, 400.0)
    assert prepared.growth._coefficient_plant() is not None
    q = np.array([0.0, 60.0, 150.0, 420.0, 900.0])
    got = prepared.evaluator.matrix(q)
    whole = close_loop(model, controller, q, 400.0).A
    n = len(model.state_names)
    extra = len(whole[0]) - n  # the controller's states and its delay's
    index = np.concatenate([np.nonzero(prepared.growth.loop_part())[0], n + np.arange(extra)])
    expected = whole[:, index[:, None], index]
    size = np.abs(expected).max(axis=(1, 2), keepdims=True)
    assert np.all(np.abs(got - expected) <= 1e-11 * size)


def test_a_feedthrough_loop_without_the_coefficient_form_gives_the_same_point(model, folder, monkeypatch):
    """Where the coefficient form does not hold, the loop's matrix comes from
    the plant's matrices: the same closed-loop flutter point, to rounding."""
    from bact_symbolic.controller import flutter

    controller = load_controller(controllers.write(folder, "mimo"), model)
    fast = closed_loop_flutter_point(model, controller, 350.0)
    monkeypatch.setattr(flutter.LoopGrowth, "_coefficient_plant", lambda self: None)
    model.cache(flutter.PREPARED).clear()
    slow = closed_loop_flutter_point(model, controller, 350.0)
    model.cache(flutter.PREPARED).clear()
    assert (slow.kind, slow.mode) == (fast.kind, fast.mode)
    assert abs(slow.q_psf / fast.q_psf - 1) < 1e-9 and abs(slow.frequency_hz / fast.frequency_hz - 1) < 1e-9
