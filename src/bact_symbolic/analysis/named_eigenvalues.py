"""Every eigenvalue of a state matrix at one condition, each named by the
part of the model it belongs to (``bact eig``).

A state matrix is block triangular in its strongly connected components
(the states that reach each other through its nonzero entries): the wing
drives nothing back into the actuators, the command delays or the
turbulence filter, which drive it. Its eigenvalues are so exactly those of
the diagonal blocks, and each block names its own:

- the block the caller names (the aeroelastic block, or a closed loop's
  loop part), by the names the caller gives each of its eigenvalues (the
  modes as the flutter analysis follows them from q̄ = 0);
- a surface's actuator states, "<surface> actuator";
- the states only the turbulence input reaches, "turbulence filter";
- any other block, by the stems of its state names ("delay_te" for
  ``delay_te_1``, ``delay_te_2``).

A 2 × 2 block whose discriminant ((a − d)/2)² + bc lies within the rounding
of its terms has a double real root, and is given as one (the turbulence
filter's double pole at −U/(γ_p L_t), which LAPACK returns as a pair ±2e-6j apart,
its rounding).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from bact_symbolic.analysis.modes import assignment

if TYPE_CHECKING:
    from bact_symbolic.model import Model

#: The discriminant of a 2 × 2 block is zero where it is within this many roundings of its terms.
DOUBLE_ROOT_ROUNDINGS = 8


#: Entries within this many roundings of the largest of their row and column are no coupling (a digital
#: loop's ZOH, e^{A dt} by scaling and squaring, leaves such entries where A's block-triangular form has
#: zeros; against the whole matrix's largest, one large entry anywhere split unrelated blocks: review).
COUPLING_ROUNDINGS = 16


def components(A: np.ndarray) -> list[np.ndarray]:
    """The strongly connected components of A's pattern of entries above rounding
    (``COUPLING_ROUNDINGS``; index arrays, in state order)."""
    n = A.shape[0]
    magnitude = np.abs(A)
    scale = np.maximum(magnitude.max(axis=1, initial=0.0)[:, None], magnitude.max(axis=0, initial=0.0)[None, :])
    reach = (magnitude > COUPLING_ROUNDINGS * np.finfo(float).eps * scale) | np.eye(n, dtype=bool)
    while True:  # transitive closure by squaring: log2(n) boolean products
        grown = (reach.astype(np.int64) @ reach.astype(np.int64)) > 0
        if np.array_equal(grown, reach):
            break
        reach = grown
    both = reach & reach.T
    seen = np.zeros(n, dtype=bool)
    found = []
    for i in range(n):
        if not seen[i]:
            members = np.flatnonzero(both[i])
            seen[members] = True
            found.append(members)
    return found


def block_eigenvalues(block: np.ndarray) -> np.ndarray:
    """The eigenvalues of a square block; a 2 × 2 one with a double real root to working precision gets it twice."""
    if block.shape == (2, 2) and np.all(np.isfinite(block)):
        (a, b), (c, d) = block
        half = 0.5 * (a - d)
        discriminant = half * half + b * c
        if abs(discriminant) <= DOUBLE_ROOT_ROUNDINGS * np.finfo(float).eps * (half * half + abs(b * c)):
            mean = 0.5 * (a + d)
            return np.array([mean, mean], dtype=complex)
    return np.linalg.eigvals(block).astype(complex)


def stem_label(states: Sequence[str]) -> str:
    """A block's name from its states' names, each without a trailing ``_<number>``, once each."""
    stems = dict.fromkeys(re.sub(r"_\d+$", "", name) for name in states)
    return ", ".join(stems)


def named_eigenvalues(
    A: np.ndarray,
    state_names: Sequence[str],
    label: Callable[[np.ndarray], str],
    named_block: np.ndarray | None = None,
    names: Callable[[np.ndarray], Sequence[str]] | None = None,
    more: Sequence[tuple[np.ndarray, Callable[[np.ndarray], Sequence[str]]]] = (),
) -> tuple[np.ndarray, tuple[str, ...]]:
    """The eigenvalues of A (n × n) and a name for each, by its block (see the
    module docstring), sorted by frequency (|Im|), then name, then Im.
    ``label(indices)`` names a component; ``named_block`` (indices) is the
    block named eigenvalue by eigenvalue: ``names(values)`` gives the names of
    its eigenvalues (the components that meet it, merged). Where those
    components hold other states too, or ``names`` fails, the block is one
    component named by ``label``. ``more``: further (block, names) pairs, named
    alike where they are blocks of their own."""
    values, labels = [], []
    parts = components(A)
    pairs = [(named_block, names)] if named_block is not None and names is not None else []
    for named_part, named_by in [*pairs, *more]:
        meets = [part for part in parts if np.isin(part, named_part).any()]
        merged = np.sort(np.concatenate(meets)) if meets else np.zeros(0, dtype=int)
        if merged.size and np.array_equal(merged, np.sort(named_part)):
            block = block_eigenvalues(A[np.ix_(merged, merged)])
            try:
                given = list(named_by(block))
            except (ArithmeticError, ValueError, np.linalg.LinAlgError):
                given = None
            if given is not None and len(given) == block.size:
                values += list(block)
                labels += given
                parts = [part for part in parts if not np.isin(part, named_part).any()]
    for part in parts:
        block = block_eigenvalues(A[np.ix_(part, part)])
        values += list(block)
        labels += [label(part)] * block.size
    values = np.array(values, dtype=complex)
    rank = {name: k for k, name in enumerate(sorted(set(labels)))}
    order = np.lexsort((values.real, values.imag, [rank[name] for name in labels], np.abs(values.imag)))
    return values[order], tuple(labels[k] for k in order)


def matched_names(values: np.ndarray, reference: np.ndarray, reference_names: Sequence[str]) -> list[str]:
    """The names of ``reference`` (the same eigenvalues computed another way) given to the nearest of ``values``."""
    return [reference_names[k] for k in matched(values, reference)]


def matched(values: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """For each of ``values``, the index of the one of ``reference`` (the same eigenvalues computed
    another way) it is matched to, one to one, by distance."""
    values, reference = np.asarray(values), np.asarray(reference)
    if values.size != reference.size:
        raise ValueError("the two sets of eigenvalues differ in size")
    return assignment(np.abs(values[:, None] - reference[None, :]))


def model_labeller(model: Model, state_names: Sequence[str]) -> Callable[[np.ndarray], str]:
    """``label`` for a model's components: its actuators, its turbulence filter, else the state stems."""
    from bact_symbolic.controller.loop import surface_states

    actuators = {frozenset(pair): f"{surface} actuator" for surface, pair in surface_states(model).items()}
    noise = model.noise_input
    reach = getattr(model.module, "INPUT_REACH", {})
    # states reached from the turbulence input and from no command (in model.state_names numbering)
    only_noise = set(reach.get(noise, ())) - {k for name, ks in reach.items() if name != noise for k in ks}
    turbulence = {model.state_names[k] for k in only_noise}

    def label(part: np.ndarray) -> str:
        states = [state_names[k] for k in part]
        if frozenset(states) in actuators:
            return actuators[frozenset(states)]
        if turbulence and set(states) <= turbulence:
            return "turbulence filter"
        return stem_label(states)

    return label


def plant_eigenvalues(
    model: Model, q_psf: float, velocity_fps: float, wing: bool = False, valid: bool = True
) -> tuple[np.ndarray, tuple[str, ...]]:
    """Every eigenvalue of the plant (``wing``: of its aeroelastic block) at q̄ (psf), U (fps),
    each named by its block (``named_eigenvalues``): the wing's by mode as the flutter analysis
    follows them from q̄ = 0, where the model is ``valid`` up to q̄ (else "wing": past a mass
    singularity the modes have no names)."""
    from bact_symbolic.analysis.flutter import wing_mode_names

    states = model.aeroelastic_states if wing else model.state_names
    A = model.aeroelastic_matrix(q_psf, velocity_fps) if wing else model.matrices(q_psf, velocity_fps).A
    block = np.array([states.index(name) for name in model.aeroelastic_states])
    label = model_labeller(model, states)

    def wing_label(part: np.ndarray) -> str:  # (the wing's block where its modes cannot be named)
        return "wing" if set(part) <= set(block) else label(part)

    def modes(values: np.ndarray) -> list[str]:
        if not valid:
            return ["wing"] * values.size
        reference, names = wing_mode_names(model, q_psf, velocity_fps)
        return matched_names(values, reference, names)

    return named_eigenvalues(A, states, wing_label, block, modes)
