"""Which states a set of inputs can move: the inputs' nonzero rows of B and
every state that depends (A_ij ≠ 0) on a reached one, over the nonzero
pattern of A in any batch item. The other states stay at zero whatever the
inputs do, so a response, a variance or a closed loop can leave them out
(the frequency response, the turbulence RMS, the discrepancy predictor and
the closed loop all do)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def reached_mask(A: np.ndarray, B: np.ndarray, columns: Sequence[int] | None = None) -> np.ndarray:
    """Whether each state is reached (boolean, (n,)) from the inputs ``columns``
    of B (default all), A (..., n, n) and B (..., n, m) batched alike."""
    A, B = np.asarray(A), np.asarray(B)
    n = A.shape[-1]
    if columns is not None:
        B = B[..., list(columns)]
    graph = np.any(A.reshape(-1, n, n) != 0, axis=0)
    reached = np.any(B.reshape(-1, n, B.shape[-1]) != 0, axis=(0, 2))
    while True:
        grown = reached | np.any(graph[:, reached], axis=1)
        if np.array_equal(grown, reached):
            return reached
        reached = grown


def reachable_states(A: np.ndarray, B: np.ndarray, columns: Sequence[int] | None = None) -> np.ndarray:
    """The indices of the states ``reached_mask`` marks."""
    return np.flatnonzero(reached_mask(A, B, columns))
