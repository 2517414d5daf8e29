"""The generated numeric model against the hand-coded reference (Eqs 9, 11,
17, 19, 22-25) at several conditions and random parameter sets."""

import numpy as np
import pytest

import hand_reference
from bact_symbolic.generated import bact_linear
from conftest import random_parameters

CONDITIONS = [(0.0, 400.0), (60.0, 250.0), (125.0, 400.0), (150.8, 400.0), (180.0, 520.0)]
SEEDS = [None, 1, 2, 3]


def parameter_sets(paper_parameters):
    for seed in SEEDS:
        yield paper_parameters if seed is None else random_parameters(paper_parameters, seed)


def vector(values: dict) -> np.ndarray:
    return np.array([values[name] for name in bact_linear.PARAMETER_NAMES])


def assert_close(actual, expected, what):
    """Relative agreement to 1e-10 of the matrix's largest entry."""
    scale = max(np.max(np.abs(expected)), 1e-300)
    np.testing.assert_allclose(actual, expected, rtol=1e-10, atol=1e-10 * scale, err_msg=what)


@pytest.mark.parametrize("q_psf, velocity_fps", CONDITIONS)
def test_eq18_matrices(paper_parameters, q_psf, velocity_fps):
    for values in parameter_sets(paper_parameters):
        generated = bact_linear.second_order_matrices(vector(values), q_psf, velocity_fps)
        expected = hand_reference.eq18(values, q_psf, velocity_fps)
        for name in bact_linear.EQ18_NAMES:
            assert_close(generated[name], expected[name], name)


@pytest.mark.parametrize("q_psf, velocity_fps", CONDITIONS)
def test_eq22_matrices(paper_parameters, q_psf, velocity_fps):
    for values in parameter_sets(paper_parameters):
        generated = bact_linear.first_order_matrices(vector(values), q_psf, velocity_fps)
        expected = hand_reference.eq22(values, q_psf, velocity_fps)
        for name in bact_linear.EQ22_NAMES:
            assert_close(generated[name], expected[name], name)


@pytest.mark.parametrize("q_psf, velocity_fps", CONDITIONS)
def test_full_state_space(paper_parameters, q_psf, velocity_fps):
    for values in parameter_sets(paper_parameters):
        generated = bact_linear.state_space_matrices(vector(values), q_psf, velocity_fps)
        expected = hand_reference.state_space(values, q_psf, velocity_fps)
        for name, a, b in zip("ABCD", generated, expected, strict=True):
            assert_close(a, b, name)


def test_equilibrium(paper_parameters):
    for values in parameter_sets(paper_parameters):
        for q_psf, theta_t, delta in [(112.0, 0.028, (0.0, 0.0, 0.0)), (126.0, 0.05, (0.17, -0.1, 0.05))]:
            generated = bact_linear.equilibrium(vector(values), q_psf, theta_t, np.array(delta))
            expected = hand_reference.equilibrium(values, q_psf, theta_t, np.array(delta))
            assert_close(generated, expected, "q_0")


def test_batch_equals_loop(paper_parameters):
    """A batch over q and U gives the same matrices as one call per condition."""
    q = np.array([0.0, 50.0, 125.0, 160.0])
    U = np.array([300.0, 350.0, 400.0, 450.0])
    A, B, C, D = bact_linear.state_space_matrices(vector(paper_parameters), q, U)
    assert A.shape == (4, 12, 12) and D.shape == (4, 6, 4)
    for k in range(4):
        single = bact_linear.state_space_matrices(vector(paper_parameters), q[k], U[k])
        for batched, one in zip((A, B, C, D), single, strict=True):
            np.testing.assert_array_equal(batched[k], one)


def test_shape_errors(paper_parameters):
    with pytest.raises(ValueError, match="params must end in an axis of length"):
        bact_linear.state_space_matrices(np.ones(3), 100.0, 400.0)
    with pytest.raises(ValueError, match="delta must end"):
        bact_linear.equilibrium(vector(paper_parameters), 100.0, 0.0, np.zeros(2))


@pytest.mark.parametrize("q_psf, velocity_fps", CONDITIONS)
def test_aeroelastic_block(paper_parameters, q_psf, velocity_fps):
    """The block's own coefficients (``aeroelastic_block_coefficients``, batched
    over parameter sets) give the aeroelastic states' rows and columns of the
    hand-coded A, and equal the entries picked from the complete model's."""
    sets = list(parameter_sets(paper_parameters))
    params = np.array([vector(values) for values in sets])
    speeds = np.full(len(sets), velocity_fps)
    own = bact_linear.aeroelastic_block_coefficients(params, speeds)
    picked = bact_linear.aeroelastic_coefficients(bact_linear.state_space_coefficients(params, speeds))
    for a, b in zip(own, picked, strict=True):
        assert_close(a, b, "coefficients")
    block = bact_linear.aeroelastic_from_coefficients(own, q_psf)
    index = np.ix_(bact_linear._AEROELASTIC, bact_linear._AEROELASTIC)
    for k, values in enumerate(sets):
        assert_close(block[k], hand_reference.state_space(values, q_psf, velocity_fps)[0][index], "A block")


@pytest.mark.parametrize("mass_shape, rows_shape", [((50, 3), (50, 3)), ((50, 1), (1, 3)), ((), (7,)), ((4,), ())])
def test_the_mass_solve_is_numpys_and_refuses_a_singular_block(mass_shape, rows_shape):
    """The generated 2 × 2 adjugate solve against numpy.linalg.solve, its leading axes broadcast alike."""
    rng = np.random.default_rng(11)
    mass = rng.standard_normal((*mass_shape, 2, 2))
    rows = rng.standard_normal((*rows_shape, 2, 5))
    np.testing.assert_allclose(bact_linear._solve_mass(mass, rows), np.linalg.solve(mass, rows), rtol=1e-10, atol=1e-12)
    mass.reshape(-1, 2, 2)[-1] = [[1.0, 2.0], [2.0, 4.0]]
    with pytest.raises(np.linalg.LinAlgError):
        bact_linear._solve_mass(mass, rows)
