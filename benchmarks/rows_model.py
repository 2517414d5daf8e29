"""Rows of the benchmark table for the generated model: one state-space
evaluation and one flutter solve, each against the hand-coded numpy model."""

from __future__ import annotations

import bact_symbolic
from bact_symbolic.analysis.flutter import flutter_point
from peer_hand import bisection_flutter, hand_parameters, hand_reference
from table import Row
from timing import side_by_side

Q_PSF, VELOCITY_FPS = 125.0, 400.0


def state_space_evaluation(runs: int) -> list[Row]:
    model = bact_symbolic.load_model()
    p = hand_parameters(model)
    ours, peer = side_by_side(
        lambda: model.matrices(Q_PSF, VELOCITY_FPS),
        lambda: hand_reference.state_space(p, Q_PSF, VELOCITY_FPS),
        rounds=2 * runs + 1,
    )
    note = f"A, B, C, D at {Q_PSF:g} psf, {VELOCITY_FPS:g} fps"
    return [Row("one state-space evaluation", ours, peer, 0.15, "tests/hand_reference.py::state_space (numpy)", note)]


def flutter_solve(runs: int) -> list[Row]:
    model = bact_symbolic.load_model()
    p = hand_parameters(model)
    q_ours = flutter_point(model, VELOCITY_FPS, rtol=1e-6).q_psf
    q_peer = bisection_flutter(p, VELOCITY_FPS, rtol=1e-6)
    ours, peer = side_by_side(
        lambda: flutter_point(model, VELOCITY_FPS, rtol=1e-6),
        lambda: bisection_flutter(p, VELOCITY_FPS, rtol=1e-6),
        rounds=2 * runs + 1,
    )
    peer_name = "bisection of max Re eig of hand_reference.eq22(...)['A'] on [0, 1000] psf"
    note = f"{VELOCITY_FPS:g} fps, rtol 1e-6: ours {q_ours:.6f} psf, peer {q_peer:.6f} psf"
    return [Row("one flutter solve (rtol 1e-6)", ours, peer, 0.10, peer_name, note)]
