"""The closed-form eigenvalues of 4×4 stacks (analysis.eigenvalues) against known
eigenvalues and LAPACK, and the principal-minor characteristic polynomial
against numpy.poly and brute-force permanents."""

import itertools
import warnings

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import bact_symbolic
from bact_symbolic.analysis import stability
from bact_symbolic.analysis.eigenvalues import CLOSED_FORM_FROM, _two_pairs, eigenpairs, eigenvalues


def _sorted(values: np.ndarray) -> np.ndarray:
    return np.sort_complex(values.reshape(-1, values.shape[-1]))


def _relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    a, b = _sorted(a), _sorted(b)
    return float((np.abs(a - b).max(axis=-1) / np.abs(b).max(axis=-1)).max())


def _matched_errors(values: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per matrix, the largest distance of the eigenvalues from the reference's
    under the best one-to-one matching (sorting can pair close roots wrongly),
    relative to the largest reference eigenvalue."""
    errors = []
    for a, b in zip(values.reshape(-1, 4), reference.reshape(-1, 4), strict=True):
        cost = np.abs(a[:, None] - b[None, :])
        rows, columns = linear_sum_assignment(cost)
        errors.append(cost[rows, columns].max() / np.abs(b).max())
    return np.array(errors)


def _second_order_blocks(rng, count: int, ratio: tuple[float, float]) -> np.ndarray:
    """[[−C, −K], [I, 0]] with M = I, equal decay rates in both modes (C = 1.2 I)
    and frequencies (21 rad/s and 21 times a ratio in ``ratio``) coupled by a
    random rotation: the two pairs have equal real parts."""
    w1 = np.full(count, 21.0)
    w2 = w1 * rng.uniform(*ratio, count)
    Q = np.linalg.qr(rng.standard_normal((count, 2, 2)))[0]
    K = Q @ (np.stack([w1**2, w2**2], axis=1)[:, :, None] * np.swapaxes(Q, 1, 2))
    A = np.zeros((count, 4, 4))
    A[:, :2, :2] = -1.2 * np.eye(2)
    A[:, :2, 2:] = -K
    A[:, 2:, :2] = np.eye(2)
    return A


def _two_pair_matrices(rng, count: int, spread: float) -> tuple[np.ndarray, np.ndarray]:
    """Real 4×4 matrices V diag(pairs) V⁻¹ with eigenvalues σ ± iω, |ω| from 1 to
    ``spread``, V random (some of them ill-conditioned), and those eigenvalues."""
    sigma = -rng.uniform(0.0, 1.0, (count, 2)) * rng.uniform(1, spread, (count, 2)) * 0.1
    omega = rng.uniform(1.0, spread, (count, 2))
    blocks = np.zeros((count, 4, 4))
    for j in range(2):
        i = 2 * j
        blocks[:, i, i] = blocks[:, i + 1, i + 1] = sigma[:, j]
        blocks[:, i, i + 1], blocks[:, i + 1, i] = omega[:, j], -omega[:, j]
    V = rng.standard_normal((count, 4, 4))
    truth = np.concatenate([sigma + 1j * omega, sigma - 1j * omega], axis=1)
    return V @ blocks @ np.linalg.inv(V), truth


def _errors(values: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Per matrix, the largest error of the sorted eigenvalues relative to the largest one."""
    values, truth = _sorted(values), _sorted(truth)
    return np.abs(values - truth).max(axis=-1) / np.abs(truth).max(axis=-1)


def _bact_blocks() -> np.ndarray:
    """The paper's aeroelastic block at 0 to 300 psf and 200 to 500 fps, with parameters ±20 %."""
    model = bact_symbolic.load_model()
    rng = np.random.default_rng(7)
    names = ("K_theta", "K_h", "I_theta", "m", "zeta_theta", "C_Malpha", "C_Lalpha", "C_Mq")
    blocks = []
    for speed in (200.0, 350.0, 500.0):
        for _ in range(20):
            varied = model.with_parameters(**{n: model.parameters[n] * (1 + 0.2 * rng.uniform(-1, 1)) for n in names})
            blocks.append(varied.aeroelastic_matrix(np.linspace(0.0, 300.0, 8), speed))
    return np.concatenate(blocks)


def test_the_wing_blocks_eigenvalues_equal_lapacks():
    A = _bact_blocks()
    _, ok = _two_pairs(A)
    assert ok.mean() > 0.99  # the closed form is what runs
    assert _relative_difference(eigenvalues(A), np.linalg.eigvals(A)) < 1e-13


@pytest.mark.parametrize("spread", [2.0, 30.0, 1000.0])
def test_two_complex_pairs_are_as_accurate_as_lapacks(spread):
    A, truth = _two_pair_matrices(np.random.default_rng(3), 3000, spread)
    _, ok = _two_pairs(A)
    assert ok.mean() > 0.5  # the closed form takes most of them ...
    ours, lapack = _errors(eigenvalues(A), truth), _errors(np.linalg.eigvals(A), truth)
    # ... where its error bound holds them to 1e-12 (LAPACK's own error on these is 1e-16 to 1e-6)
    assert ours[ok].max() < 1e-12
    assert np.all(ours <= np.maximum(lapack, 1e-12))
    assert np.array_equal(ours[~ok], lapack[~ok])  # the others are LAPACK's


def test_pairs_are_exact_conjugates_upper_first():
    values = eigenvalues(_two_pair_matrices(np.random.default_rng(4), 500, 10.0)[0])
    assert np.array_equal(values[:, 1], values[:, 0].conj())
    assert np.array_equal(values[:, 3], values[:, 2].conj())
    assert np.all(values[:, [0, 2]].imag > 0)


def test_pairs_with_equal_real_parts_and_close_frequencies_are_held_to_their_bound():
    """Equal decay rates make the resolvent's largest root zero: the factors
    come from their sum and product there, and every root kept is within
    1e-12 (LAPACK is exact to 1e-15 on these)."""
    A = _second_order_blocks(np.random.default_rng(13), 4000, (1.0005, 1.01))
    _, ok = _two_pairs(A)
    assert ok.mean() > 0.9
    assert _matched_errors(eigenvalues(A), np.linalg.eigvals(A)).max() < 1e-12


def test_matrices_the_closed_form_does_not_take_get_lapacks_values():
    rng = np.random.default_rng(5)
    pairs, truth = _two_pair_matrices(rng, 100, 10.0)
    rotation = np.array([[0.0, 2.0], [-2.0, 0.0]])
    special = np.stack(
        [
            np.diag([-1.0, -2.0, -3.0, -4.0]),  # real roots
            np.kron(np.eye(2), rotation),  # a repeated pair
            np.kron(np.diag([1.0, 1.0 + 1e-9]), rotation),  # pairs that nearly meet
            np.kron(np.eye(2), np.array([[-1.0, 2.0], [-2.0, -1.0]])) + np.diag([0, 0, 0.5, 0.5]),  # equal ± shift
            np.zeros((4, 4)),
            rng.standard_normal((4, 4)) * 1e-300,  # tiny
            np.block([[np.zeros((2, 2)), np.eye(2)], [np.diag([-4.0, -9.0]), np.zeros((2, 2))]]),  # undamped
        ]
    )
    A = np.concatenate([pairs, special])
    values = eigenvalues(A)
    reference = np.linalg.eigvals(A)
    _, ok = _two_pairs(A)
    assert not ok[[100, 101, 102, 104]].any()
    for i in np.flatnonzero(~ok):
        assert np.array_equal(values[i], reference[i])  # the same LAPACK call
    assert np.all(_errors(values[:100], truth) <= np.maximum(_errors(reference[:100], truth), 1e-12))
    taken = np.flatnonzero(ok[100:]) + 100
    assert _relative_difference(values[taken], reference[taken]) < 1e-12


def test_non_finite_matrices_are_refused_as_lapack_refuses_them():
    A = _two_pair_matrices(np.random.default_rng(6), 100, 5.0)[0]
    A[17, 2, 3] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.eigvals(A)
    with pytest.raises(np.linalg.LinAlgError):
        eigenvalues(A)


def test_small_stacks_and_other_orders_are_lapacks():
    rng = np.random.default_rng(8)
    for A in (
        _two_pair_matrices(rng, CLOSED_FORM_FROM - 1, 5.0)[0],
        rng.standard_normal((200, 3, 3)),
        rng.standard_normal((200, 6, 6)),
        rng.standard_normal((4, 4)),
    ):
        assert np.array_equal(eigenvalues(A), np.linalg.eigvals(A))


def test_leading_axes_are_kept():
    A = _two_pair_matrices(np.random.default_rng(9), 120, 5.0)[0]
    values = eigenvalues(A.reshape(10, 12, 4, 4))
    assert values.shape == (10, 12, 4)
    assert np.array_equal(values.reshape(120, 4), eigenvalues(A))


def _assert_eigenpairs(A: np.ndarray, values: np.ndarray, vectors: np.ndarray) -> None:
    """Unit vectors with A x = λ x to 1e-12 of each matrix's largest eigenvalue."""
    residual = np.abs(A @ vectors - vectors * values[:, None, :]).max(axis=(-2, -1))
    assert np.all(residual <= 1e-12 * np.abs(values).max(axis=-1))
    assert np.allclose(np.linalg.norm(vectors, axis=-2), 1.0, atol=1e-14)


def test_eigenpairs_are_unit_eigenvectors_and_match_lapacks_magnitudes():
    A = np.concatenate([_bact_blocks(), np.diag([-1.0, -2.0, -3.0, -4.0])[None]])
    values, vectors = eigenpairs(A)
    _assert_eigenpairs(A, values, vectors)
    reference_values, reference_vectors = np.linalg.eig(A)
    order, reference_order = np.argsort(values.imag, axis=-1), np.argsort(reference_values.imag, axis=-1)
    magnitude = np.take_along_axis(np.abs(vectors), order[:, None, :], axis=-1)
    reference = np.take_along_axis(np.abs(reference_vectors), reference_order[:, None, :], axis=-1)
    assert np.abs(magnitude - reference).max() < 1e-10  # a unit vector is unique up to its phase
    assert np.array_equal(values[-1], reference_values[-1])  # the real one went to LAPACK


@pytest.mark.parametrize("scale", [1e-60, 1.0, 1e60])
def test_eigenpairs_of_decoupled_and_scaled_blocks(scale):
    """Block-diagonal matrices (plunge and pitch uncoupled: three of the four
    cofactor vectors vanish) and blocks scaled far from one, without warnings."""
    rng = np.random.default_rng(14)
    decoupled = np.zeros((100, 4, 4))
    for i in (0, 2):
        omega, damping = rng.uniform(5, 50, 100), rng.uniform(0.01, 2, 100)
        decoupled[:, i, i + 1] = 1.0
        decoupled[:, i + 1, i], decoupled[:, i + 1, i + 1] = -(omega**2), -damping
    A = np.concatenate([decoupled, _two_pair_matrices(rng, 100, 20.0)[0]]) * scale
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        values, vectors = eigenpairs(A)
    _, ok = _two_pairs(A)
    assert ok[:100].mean() > 0.9
    _assert_eigenpairs(A, values, vectors)


def test_eigenpairs_of_a_stack_without_complex_pairs_are_lapacks():
    A = np.random.default_rng(15).standard_normal((80, 4, 4))
    A = A + np.swapaxes(A, 1, 2)  # symmetric: real eigenvalues
    values, vectors = eigenpairs(A)
    reference_values, reference_vectors = np.linalg.eig(A)
    assert np.array_equal(values, reference_values) and np.array_equal(vectors, reference_vectors)
    assert values.dtype == reference_values.dtype == np.float64  # real, as numpy gives them
    only = eigenvalues(A)
    assert only.dtype == np.float64 and np.array_equal(only, np.linalg.eigvals(A))


def test_entries_near_the_largest_float_give_finite_eigenvalues_or_lapacks():
    A = _two_pair_matrices(np.random.default_rng(16), 100, 5.0)[0]
    A = A / np.abs(A).max(axis=(-2, -1))[:, None, None] * 1.7e308
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        values = eigenvalues(A)
    _, ok = _two_pairs(A)
    assert np.all(np.isfinite(values[ok]))
    for i in np.flatnonzero(~ok):
        assert np.array_equal(values[i], np.linalg.eigvals(A[i]), equal_nan=True)


def test_the_quartic_coefficients_are_numpy_polys():
    A = np.concatenate([_bact_blocks(), np.random.default_rng(10).standard_normal((300, 4, 4))])
    A = A / np.abs(A).max(axis=(-2, -1))[:, None, None]
    minors = stability.characteristic_coefficients(A)
    reference = np.array([np.poly(a)[1:] for a in A])
    assert np.abs(minors - reference).max() < 1e-13
    recursion = stability.characteristic_coefficients(A[: stability.MINORS_FROM - 1])  # the recursion's path
    assert np.abs(recursion - reference[: stability.MINORS_FROM - 1]).max() < 1e-13


def _permanent(M: np.ndarray) -> float:
    return sum(np.prod([M[i, p[i]] for i in range(len(M))]) for p in itertools.permutations(range(len(M))))


def test_the_added_sums_are_the_principal_permanents():
    """``quartic_coefficients(|A|, sign=1)``: the sums of the permanents of the
    principal minors of |A|, which bound each coefficient's sum of absolute terms."""
    rng = np.random.default_rng(17)
    A = np.abs(rng.standard_normal((5, 4, 4)))
    bounds = np.array(stability.quartic_coefficients(np.moveaxis(A, 0, -1), sign=1.0)).T
    for matrix, bound in zip(A, bounds, strict=True):
        expected = [
            sum(_permanent(matrix[np.ix_(rows, rows)]) for rows in itertools.combinations(range(4), k))
            for k in range(1, 5)
        ]
        np.testing.assert_allclose(bound, expected, rtol=1e-14)


def test_root_matching_does_not_import_scipy_optimize():
    """Roots are matched by the nearest columns, else ``solvers.assignment`` (the Hungarian method;
    tests/test_solvers.py checks it against every permutation) unless scipy.optimize is loaded
    already: importing it for linear_sum_assignment cost a closed-loop command 0.5-0.8 s. Here
    against scipy's on random costs (same assignment), with ties (same least cost), and no
    scipy.optimize import for the shipped loop's flutter point, whose roots collide."""
    import subprocess
    import sys

    from bact_symbolic.analysis.solvers import assignment  # (modes.assignment takes scipy's once it is loaded)

    rng = np.random.default_rng(12)
    for n in [*range(1, 25), *range(2, 9)]:
        cost = rng.uniform(size=(n, n))
        assert np.array_equal(assignment(cost), linear_sum_assignment(cost)[1])
        tied = np.round(3 * cost)  # few values: many optimal assignments
        ours, theirs = assignment(tied), linear_sum_assignment(tied)[1]
        assert sorted(ours.tolist()) == list(range(n))
        assert tied[np.arange(n), ours].sum() == tied[np.arange(n), theirs].sum()
    script = (
        "import sys, bact_symbolic\n"
        "from bact_symbolic.controller.file import load_controller\n"
        "from bact_symbolic.controller.flutter import closed_loop_flutter_point\n"
        "from bact_symbolic.controller.report_section import EXAMPLE\n"
        "m = bact_symbolic.load_model()\n"
        "closed_loop_flutter_point(m, load_controller(EXAMPLE, m), 400.0)\n"
        "print('scipy.optimize' in sys.modules)\n"
    )
    assert subprocess.run([sys.executable, "-c", script], capture_output=True, text=True).stdout.strip() == "False"
