"""Names of the aeroelastic modes, and their tracking by continuity in q̄.

A mode is named after the in-vacuo mode (q̄ = 0) it continues. An in-vacuo
mode in which the structural coordinates take part (participation factors
of their displacement and rate states, summed, at least one half) is named
by the coordinate with the largest kinetic energy M_ii |x_i|², in words
(the model's ``coordinate_labels``: "plunge" for h, "pitch" for θ); any other mode (one of
the extra states of an augmented block, such as an aerodynamic lag) is
named after the state that takes the largest part. Two distinct modes named
alike are numbered by frequency ("plunge 1", "plunge 2").

Everything is batched over rows: k parameter vectors and speeds at once.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from bact_symbolic.analysis import solvers
from bact_symbolic.analysis.eigenvalues import eigenpairs
from bact_symbolic.errors import InputError

if TYPE_CHECKING:
    from bact_symbolic.model import Model

#: Tracking is unambiguous when every root's nearest candidate is at least
#: this many times nearer than any candidate held by a differently named root.
CLEAR_RATIO = 3.0


@dataclass(frozen=True)
class InVacuoModes:
    """The aeroelastic block's eigenvalues at q̄ = 0 (rad/s) for k rows,
    (k, n), and their names: ``base`` indexes ``labels``, ``rank`` numbers
    distinct modes of one base by frequency, ``numbered`` says whether the
    number is part of the name. Equal ``codes`` mean equal names."""

    eigenvalues: np.ndarray
    base: np.ndarray
    rank: np.ndarray
    numbered: np.ndarray
    labels: tuple[str, ...]

    @property
    def codes(self) -> np.ndarray:
        return self.base * self.eigenvalues.shape[-1] + self.rank

    def name(self, row: int, column: int) -> str:
        label = self.labels[int(self.base[row, column])]
        return f"{label} {int(self.rank[row, column]) + 1}" if self.numbered[row, column] else label

    def names(self, row: int) -> tuple[str, ...]:
        return tuple(self.name(row, i) for i in range(self.eigenvalues.shape[-1]))

    def names_at(self, columns: np.ndarray) -> tuple[str, ...]:
        """The name of column ``columns[i]`` of row i (of row 0 for a batch of one), "-" for −1."""
        columns = np.asarray(columns, dtype=int)
        rows = np.zeros(columns.size, dtype=int) if self.base.shape[0] == 1 else np.arange(columns.size)
        valid = columns >= 0
        pick = np.where(valid, columns, 0)
        code = np.where(valid, self.codes[rows, pick] * 2 + self.numbered[rows, pick], -1)
        unique, first, inverse = np.unique(code, return_index=True, return_inverse=True)
        words = np.array(
            ["-" if u < 0 else self.name(int(rows[i]), int(pick[i])) for u, i in zip(unique, first, strict=True)],
            dtype=object,
        )
        return tuple(words[inverse.reshape(-1)].tolist())

    def row(self, index: int) -> InVacuoModes:
        """The modes of one row, as a batch of one."""
        pick = slice(index, index + 1)
        return InVacuoModes(self.eigenvalues[pick], self.base[pick], self.rank[pick], self.numbered[pick], self.labels)


def mode_label(name: str) -> str:
    """A mode's label in text and legends: "<name> mode", or the name alone where it already
    ends in "mode" (a structural mode's name is "structural mode": not "structural mode mode")."""
    return name if name.split()[-1:] == ["mode"] else f"{name} mode"


def in_vacuo_modes(model: Model, A0: np.ndarray, params: np.ndarray, velocity_fps: np.ndarray) -> InVacuoModes:
    """Name the eigenvalues of the aeroelastic blocks ``A0`` (k, n, n) at
    q̄ = 0, for parameter vectors ``params`` (k, P) and speeds (k,) fps."""
    values, vectors = eigenpairs(A0)
    states = tuple(model.aeroelastic_states)
    coordinates = tuple(model.coordinate_names)
    missing = [c for c in coordinates if c not in states]
    if missing:
        raise InputError(f"the aeroelastic block has no state for coordinate(s) {', '.join(missing)}")
    mass = model.module.second_order_matrices(params, 0.0, velocity_fps)["M_s"]
    mass = np.broadcast_to(mass, (values.shape[0], len(coordinates), len(coordinates)))
    base, extras = participation_base(vectors, states, coordinates, np.diagonal(mass, axis1=-2, axis2=-1))
    rank, numbered = _numbering(values, base)
    words = model.coordinate_labels
    labels = tuple(words.get(c, c) for c in coordinates) + extras
    return InVacuoModes(values, base, rank, numbered, labels)


def participation_base(
    vectors: np.ndarray,
    states: Sequence[str],
    coordinates: Sequence[str],
    mass_diagonal: ArrayLike,
    left: np.ndarray | None = None,
) -> tuple[np.ndarray, tuple[str, ...]]:
    """The naming rule, for modes given by their right eigenvectors ``vectors``
    (k, n, m) over ``states`` (n names): where the coordinates' displacement
    and rate states take half part or more (participation factors |x_s y_s|,
    summed, over their sum), the coordinate with the largest kinetic energy
    M_ii |x_i|² (``mass_diagonal`` (k, c)); else the extra state (any other)
    with the largest participation. Returns the index of each mode's name
    (k, m) among the coordinates, then the extra states, and those states'
    names. ``left``: the left eigenvectors as columns (k, n, m), else from
    the inverse of ``vectors`` (normalized to yᵀx = 1)."""
    group = [next((i for i, c in enumerate(coordinates) if s in (c, f"{c}_dot")), -1) for s in states]
    extras = [i for i, g in enumerate(group) if g < 0]
    displacement = [states.index(c) for c in coordinates]
    energy = np.asarray(mass_diagonal)[..., None] * np.abs(vectors[:, displacement, :]) ** 2
    # (no coordinate among the states, as in a loop that does not reach the wing: every mode is an extra state's)
    base = np.argmax(energy, axis=1) if coordinates else np.zeros(vectors.shape[::2], dtype=int)
    if not extras:
        return base, ()
    if left is None:
        try:
            left = np.swapaxes(np.linalg.inv(vectors), -1, -2)  # rows of the inverse: left eigenvectors
        except np.linalg.LinAlgError:
            left = np.swapaxes(np.linalg.pinv(vectors), -1, -2)
    participation = np.abs(vectors * left)  # (k, state, mode)
    participation /= participation.sum(axis=1, keepdims=True)
    coordinate_share = participation[:, [i for i, g in enumerate(group) if g >= 0], :].sum(axis=1)
    extra = np.argmax(participation[:, extras, :], axis=1) + len(coordinates)
    return np.where(coordinate_share >= 0.5, base, extra), tuple(states[i] for i in extras)


def _numbering(values: np.ndarray, base: np.ndarray):
    """Rank of each mode's frequency among the distinct modes of its base, and
    whether that base holds more than one (a pair counts once, real roots
    together once)."""
    frequency = np.abs(values.imag)
    tolerance = 1e-9 * np.maximum(np.abs(values).max(axis=-1, keepdims=True), 1e-300)
    same = base[:, :, None] == base[:, None, :]
    upper = values.imag > tolerance
    real = frequency <= tolerance
    below = frequency[:, None, :] < frequency[:, :, None] - tolerance[..., None]
    same_upper = same & upper[:, None, :]
    rank = _last_axis(np.add, (same_upper & below).astype(int))
    has_real = _last_axis(np.logical_or, same & real[:, None, :])
    rank += has_real & ~real
    distinct = _last_axis(np.add, same_upper.astype(int)) + has_real
    return rank, distinct > 1


def follow(
    start: InVacuoModes,
    path_q: np.ndarray,
    path_values: np.ndarray,
    origin: Origin | None = None,
    steps: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Order the eigenvalues along a path so that column i continues the
    in-vacuo root i.

    ``path_q`` (k, T) increasing q̄ > 0, ``path_values`` (k, T, n) the
    eigenvalues there in any order. Each step is matched to a linear
    prediction from the two points before (q̄ = 0 is the first point; with
    ``origin``, the path resumes after its points instead). Returns the
    ordered eigenvalues at the last point (k, n) and, per row and root
    (k, n), whether some step was ambiguous for it: its match less than
    ``CLEAR_RATIO`` times nearer than a candidate held by a differently
    named root (its match, or a namesake's candidate where that is nearer),
    or it holds such a candidate of another root. A root
    whose flag is clear continues its in-vacuo root, whatever happened to
    the others. With ``steps``: both at every point, (k, T, n)."""
    codes = start.codes
    k, count, n = path_values.shape
    if k == 1:
        return _follow_row(codes[0], path_q, path_values, origin, start, steps)
    rows, columns = np.arange(k)[:, None], np.arange(n)
    if origin is None:
        origin = Origin(np.zeros(k), start.eigenvalues, None, None)
    previous_q, previous, before_q, before = origin.q, origin.values, origin.before_q, origin.before
    ambiguous = np.zeros((k, n), dtype=bool)
    if steps:
        ordered_steps = np.empty(path_values.shape, dtype=complex)
        ambiguous_steps = np.zeros(path_values.shape, dtype=bool)
    for t in range(count):
        q = path_q[:, t]
        if before is None:
            predicted = previous
        else:
            predicted = previous + (previous - before) * ((q - previous_q) / (previous_q - before_q))[:, None]
        candidates = path_values[:, t]
        cost = np.abs(predicted[:, :, None] - candidates[:, None, :])
        match = cost.argmin(axis=2)
        if (np.sort(match, axis=1) != columns).any():
            match = _assign(cost, match)
        # root i is ambiguous if a candidate held by a differently named root is not clearly
        # farther than the nearest one held by a root of its name (its own match or a
        # namesake's: two roots named alike may meet and part without changing any name)
        owner = np.empty_like(match)
        owner[rows, match] = columns  # candidate j is held by root owner[j] (match is a permutation)
        held = codes[rows, owner][:, None, :] != codes[:, :, None]  # candidate j is held by a rival of root i
        kin = _last_axis(np.minimum, np.where(held, np.inf, cost))
        close = held & (cost < CLEAR_RATIO * kin[:, :, None])  # (k, root, candidate)
        # root i is flagged, and so is the rival that holds a candidate close to a root (candidate match[o] of o)
        step = _last_axis(np.logical_or, close) | _last_axis(np.logical_or, np.swapaxes(close, 1, 2))[rows, match]
        ambiguous |= step
        before_q, before = previous_q, previous
        previous_q, previous = q, candidates[rows, match]
        if steps:
            ordered_steps[:, t], ambiguous_steps[:, t] = previous, step
    if steps:
        return ordered_steps, ambiguous_steps
    return previous, ambiguous


def _follow_row(codes: np.ndarray, path_q, path_values, origin, start: InVacuoModes, steps: bool):
    """``follow`` for one row: the matches step by step, then every step's flags at once (numpy's
    cost per call, paid per step for a dozen small arrays, was most of a short path's). The same
    operations on the same numbers (numpy's, q̄ as numpy floats: a step of zero width predicts
    inf or NaN, as the batched way does): the results are ``follow``'s, bit for bit."""
    values = np.asarray(path_values)[0]
    count, n = values.shape
    if origin is None:
        previous_q, previous, before_q, before = np.float64(0.0), start.eigenvalues[0], None, None
    else:
        previous_q, previous = origin.q[0], origin.values[0]
        before_q = None if origin.before_q is None else origin.before_q[0]
        before = None if origin.before is None else origin.before[0]
    costs = np.empty((count, n, n))
    matches = np.empty((count, n), dtype=int)
    ordered = np.empty((count, n), dtype=complex)
    for t, q in enumerate(np.asarray(path_q, dtype=float)[0]):
        if before is None:
            predicted = previous
        else:
            predicted = previous + (previous - before) * ((q - previous_q) / (previous_q - before_q))
        cost = np.abs(predicted[:, None] - values[t][None, :])
        match = cost.argmin(axis=1)
        if len(set(match.tolist())) < n:
            match = assignment(cost)
        costs[t], matches[t] = cost, match
        before_q, before = previous_q, previous
        previous_q, previous = q, values[t][match]
        ordered[t] = previous
    # the flags as ``follow`` has them, for every step at once (steps as its rows)
    steps_index, columns = np.arange(count)[:, None], np.arange(n)
    owner = np.empty_like(matches)
    owner[steps_index, matches] = columns
    held = codes[owner][:, None, :] != codes[None, :, None]
    kin = np.where(held, np.inf, costs).min(axis=2)
    close = held & (costs < CLEAR_RATIO * kin[:, :, None])
    flags = close.any(axis=2) | np.take_along_axis(close.any(axis=1), matches, axis=1)
    if steps:
        return ordered[None], flags[None]
    return previous[None], flags.any(axis=0)[None]


def _last_axis(operation: np.ufunc, x: np.ndarray) -> np.ndarray:
    """``operation.reduce(x, axis=-1)``, unrolled over a short last axis (numpy's
    reduction is slow there: a loop of a few elements per row)."""
    if x.shape[-1] > 8 or x.size < 1000:  # (a few calls cost more than one reduction on a small array)
        return operation.reduce(x, axis=-1)
    result = x[..., 0]
    for j in range(1, x.shape[-1]):
        result = operation(result, x[..., j])
    return result


@dataclass(frozen=True)
class Origin:
    """Where ``follow`` resumes: the last point's q̄ (k,) and ordered
    eigenvalues (k, n), and the point before it (None: the last point is
    the path's first, predicted as staying put)."""

    q: np.ndarray
    values: np.ndarray
    before_q: np.ndarray | None
    before: np.ndarray | None


def _assign(cost: np.ndarray, match: np.ndarray) -> np.ndarray:
    """The Hungarian assignment for the rows whose nearest candidates are not distinct."""
    n = cost.shape[-1]
    match = match.copy()
    for r in np.nonzero(np.any(np.sort(match, axis=1) != np.arange(n), axis=1))[0]:
        match[r] = assignment(cost[r])
    return match


def track_modes(eigenvalues: np.ndarray, progress: bool = False, ties: bool = True) -> np.ndarray:
    """Reorder each row of ``eigenvalues`` (n_steps, n) so that each column
    follows one root by continuity.

    Row k+1 is matched to a linear prediction from rows k−1, k (the previous
    row alone at the start) by the Hungarian algorithm on the distance, so the
    order LAPACK happens to return and mode crossings do not switch modes.
    Distances within ``TIE_TOLERANCE`` of a root's predicted value are ties, broken the
    same way on every machine: two real roots that meet and leave as a pair
    are equally far from both members, and the order LAPACK returned them in
    (or a rounding of 1e-16) chose which took the upper one (found by the
    report's root-locus figure, whose bytes differed on another processor).
    Without ``ties`` (the flutter point's naming, where each step's cost counts) each root takes its
    nearest as it comes, as before."""
    values = np.array(eigenvalues, dtype=complex)
    if values.ndim != 2:
        raise InputError(f"eigenvalues must be (n_steps, n), got shape {values.shape}")
    steps = range(1, values.shape[0])
    if progress:
        from tqdm import tqdm

        steps = tqdm(steps, desc="tracking modes", unit="step", leave=False)
    n = values.shape[1]
    # the bias breaks ties the same way on every machine; summed over any assignment it stays below
    # a tenth of the finest grid step, so it never outweighs a distance (found by review: i j/n² did for n > 60)
    order_bias = np.outer(np.arange(n), np.arange(n)) / (10.0 * max(n, 1) ** 3)
    for k in steps:
        predicted = values[k - 1] if k == 1 else 2 * values[k - 1] - values[k - 2]
        if not ties:
            values[k] = values[k][assignment(np.abs(predicted[:, None] - values[k][None, :]))]
            continue
        # each root's ties on the scale of its own prediction (found by review: a digital pole at z = 0,
        # s = ln(1e-300)/dt, made one grid for all so coarse that nearby branches swapped)
        finite = bool(np.isfinite(predicted).all() and np.isfinite(values[k]).all())
        grid = TIE_TOLERANCE * np.maximum(np.where(np.isfinite(predicted), np.abs(predicted), 0.0), 1.0)
        if finite and n > 1:  # each root's nearest, distinct and clearly the nearest: taken as it is
            cost = np.abs(predicted[:, None] - values[k][None, :])
            match = cost.argmin(axis=1)
            if len(set(match.tolist())) == n:
                two = np.partition(cost, 1, axis=1)
                if np.all(two[:, 1] - two[:, 0] > grid):
                    values[k] = values[k][match]
                    continue
        candidates = values[k][np.lexsort((-values[k].imag, values[k].real))]  # (by real part, upper member first)
        cost = np.abs(predicted[:, None] - candidates[None, :])
        with np.errstate(invalid="ignore"):
            finest = float(grid.min(initial=TIE_TOLERANCE))
            quantized = np.round(cost / grid[:, None]) * grid[:, None] + order_bias * finest
            cost = np.where(np.isfinite(cost), quantized, cost)
        values[k] = candidates[assignment(cost)]
    return values


#: ``track_modes``: distances within this fraction of a root's predicted value (at least 1) are ties.
TIE_TOLERANCE = 1e-9


def assignment(cost: np.ndarray) -> np.ndarray:
    """The column each row of the square ``cost`` takes in the least-cost one-to-one
    match: each row's nearest column where those are distinct (no match costs less:
    every row is at its least), else the Hungarian method: scipy's
    ``linear_sum_assignment`` where scipy.optimize is loaded already, else
    ``solvers.assignment`` (importing it costs a command 0.5-0.8 s; its C
    solver then takes 2 µs where ours takes 0.2 ms for 14 roots)."""
    columns = cost.argmin(axis=1)
    if len(set(columns.tolist())) == columns.size:  # (a set of a few ints: a tenth of np.unique's cost)
        return columns
    if "scipy.optimize" in sys.modules and np.isfinite(cost).all():
        return sys.modules["scipy.optimize"].linear_sum_assignment(cost)[1]
    # (scipy's refuses a NaN or infinite cost, a root at a mass singularity's: found by a test that
    # ran after scipy.optimize was loaded; ours takes such a cost as dearer than any finite ones)
    return solvers.assignment(cost)
