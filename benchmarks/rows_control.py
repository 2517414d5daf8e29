"""Rows of the benchmark table against python-control on the same system:
a 1000-frequency response with every channel, and the turbulence RMS."""

from __future__ import annotations

import numpy as np

import bact_symbolic
from bact_symbolic.analysis.flutter import flutter_point
from bact_symbolic.analysis.frequency import frequency_response
from bact_symbolic.analysis.turbulence import rms_response
from table import Row
from timing import side_by_side

Q_PSF, VELOCITY_FPS, REFERENCE_FPS = 125.0, 400.0, 400.0


def frequency_response_row(runs: int) -> list[Row]:
    import control

    model = bact_symbolic.load_model()
    f_hz = np.linspace(0.0, 12.0, 1000)
    system = model.state_space(Q_PSF, VELOCITY_FPS, REFERENCE_FPS)
    ours, peer = side_by_side(
        lambda: frequency_response(model, Q_PSF, VELOCITY_FPS, f_hz),
        lambda: control.frequency_response(system, 2 * np.pi * f_hz),
        rounds=2 * runs + 1,
    )
    note = "ours from (q̄, U): surface inputs × all outputs; the peer's StateSpace (all inputs) is built beforehand"
    return [Row("1000-frequency response, all channels", ours, peer, 0.05, "control.frequency_response", note)]


def lyapunov_rms(model, control, q_psf: float) -> np.ndarray:
    """RMS (g) of the accelerometers due to η: the StateSpace, control.lyap, the strictly proper part."""
    system = model.state_space(q_psf, VELOCITY_FPS, REFERENCE_FPS)
    A, B, C = (np.asarray(x) for x in (system.A, system.B, system.C))
    b = B[:, [model.input_names.index("eta")]]
    rows = [model.output_names.index(name) for name in model.sensor_names]
    P = control.lyap(A, b @ b.T)
    return np.sqrt(np.diag(C[rows] @ P @ C[rows].T))


def turbulence_rms(runs: int) -> list[Row]:
    import control

    model = bact_symbolic.load_model()
    q = 0.9 * flutter_point(model, VELOCITY_FPS).q_psf
    ours_values = rms_response(model, q, VELOCITY_FPS, REFERENCE_FPS)
    peer_values = lyapunov_rms(model, control, q)
    difference = max(abs(ours_values[name] / peer_values[i] - 1) for i, name in enumerate(model.sensor_names))
    ours, peer = side_by_side(
        lambda: rms_response(model, q, VELOCITY_FPS, REFERENCE_FPS),
        lambda: lyapunov_rms(model, control, q),
        rounds=2 * runs + 1,
    )
    note = f"0.9 q̄_f = {q:.1f} psf, every accelerometer; largest relative difference {difference:.1e}"
    return [Row("turbulence RMS", ours, peer, 0.3, "control.lyap on the same system, build included", note)]
