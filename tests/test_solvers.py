"""The plain-Python solvers the analyses use instead of scipy.optimize,
checked against SciPy's own (brentq, bounded minimize_scalar) and, for the
assignment, against every permutation."""

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from bact_symbolic.analysis.solvers import assignment, bounded_minimum, brent_root
from bact_symbolic.errors import InputError

FUNCTIONS = [
    (lambda x: x**3 - 2 * x - 5, 2.0, 3.0),
    (lambda x: math.cos(x) - x, 0.0, 1.0),
    (lambda x: math.exp(x) - 10.0, -5.0, 5.0),
    (lambda x: math.tanh(50 * (x - 0.3)), -1.0, 2.0),  # steep: bisection steps
    (lambda x: (x - 1e-3) * (x**2 + 1), 0.0, 1e3),
]


@pytest.mark.parametrize(("f", "a", "b"), FUNCTIONS)
@pytest.mark.parametrize("rtol", [1e-6, 1e-12])
def test_brent_root_matches_scipy(f, a, b, rtol):
    ours = brent_root(f, a, b, xtol=1e-12, rtol=rtol)
    theirs = brentq(f, a, b, xtol=1e-12, rtol=rtol)
    assert ours == pytest.approx(theirs, rel=1e-14, abs=1e-15)


def test_brent_root_needs_a_bracket():
    with pytest.raises(InputError, match="different signs"):
        brent_root(lambda x: x**2 + 1, -1.0, 1.0)


@pytest.mark.parametrize(
    ("f", "lower", "upper"),
    [
        (lambda x: (x - 0.7) ** 2, 0.0, 2.0),
        (lambda x: -math.sin(x), 0.0, 3.0),
        (lambda x: abs(x - 0.25), 0.0, 1.0),  # a kink: golden-section steps
        (lambda x: x, 1.0, 2.0),  # minimum on the bound
        (lambda x: -math.exp(-((x - 151.2) ** 2)), 140.0, 160.0),  # a narrow peak
    ],
)
@pytest.mark.parametrize("xatol", [1e-5, 1e-9])
def test_bounded_minimum_matches_scipy(f, lower, upper, xatol):
    ours = bounded_minimum(f, lower, upper, xatol=xatol)
    theirs = minimize_scalar(f, bounds=(lower, upper), method="bounded", options={"xatol": xatol})
    assert ours.x == pytest.approx(theirs.x, rel=1e-13, abs=1e-15)
    assert ours.fun == pytest.approx(theirs.fun, rel=1e-13, abs=1e-15)


@pytest.mark.parametrize("n", [1, 2, 4, 6])
def test_assignment_is_the_cheapest_permutation(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        cost = rng.random((n, n))
        columns = assignment(cost)
        assert sorted(columns) == list(range(n))
        best = min(itertools.permutations(range(n)), key=lambda p: cost[range(n), p].sum())
        assert cost[range(n), columns].sum() == pytest.approx(cost[range(n), best].sum(), rel=1e-12)


@pytest.mark.parametrize("n", [3, 6, 14])
def test_assignment_from_a_warm_start_is_the_cheapest(n):
    """Near-diagonal costs where a few rows share their nearest column (the
    warm start matches the others at once and augments only these): the
    least total cost still, against every permutation (n ≤ 6) or scipy's."""
    from scipy.optimize import linear_sum_assignment

    rng = np.random.default_rng(10 + n)
    for _ in range(30):
        cost = rng.random((n, n)) + 2.0 * (1 - np.eye(n))
        clash = rng.choice(n, size=min(3, n), replace=False)
        cost[clash, clash[0]] = 0.01 * rng.random(clash.size)  # these rows all want clash[0]
        columns = assignment(cost)
        assert sorted(columns) == list(range(n))
        best = cost[linear_sum_assignment(cost)].sum()
        assert cost[range(n), columns].sum() == pytest.approx(best, rel=1e-12)


def test_assignment_with_infinite_costs_ends():
    """A root at a mass singularity is +inf away from every candidate: the
    assignment still ends (it looped forever) and matches the finite ones."""
    inf = np.inf
    assert list(assignment(np.array([[1.0, inf], [inf, inf]]))) == [0, 1]
    assert list(assignment(np.array([[inf, inf, inf], [0.2, 0.1, 5.0], [0.1, 0.3, 5.0]]))) == [2, 1, 0]
    # scattered infinite costs: a matching with fewer of them is the cheaper, as scipy's (found by review)
    from scipy.optimize import linear_sum_assignment

    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(2, 7))
        cost = 10 * rng.random((n, n))
        cost[rng.random((n, n)) < 0.4] = inf
        try:
            best = cost[linear_sum_assignment(cost)].sum()
        except ValueError:  # (no finite matching)
            continue
        assert cost[range(n), assignment(cost)].sum() == pytest.approx(best, rel=1e-12)
    # costs near the float maximum (the potentials' sums overflowed to inf: it looped forever too)
    assert sorted(assignment(np.array([[inf, 1e308], [inf, 1e308]]))) == [0, 1]
    assert list(assignment(np.array([[-1e308, 1e308], [1e308, -1e308]]))) == [0, 1]
    assert list(assignment(np.array([[1e308, -1e308], [-1e308, 1e308]]))) == [1, 0]


def test_assignment_of_crossing_roots():
    # two roots predicted at 1 and 2 land at 2.1 and 0.9: the nearest-candidate
    # rule alone would send both to one of them
    predicted = np.array([1.0, 2.0, 1.05])
    found = np.array([2.1, 0.9, 1.02])
    cost = np.abs(predicted[:, None] - found[None, :])
    assert list(assignment(cost)) == [1, 0, 2]


def test_assignment_rejects_a_rectangular_cost():
    with pytest.raises(InputError, match="square"):
        assignment(np.zeros((2, 3)))
