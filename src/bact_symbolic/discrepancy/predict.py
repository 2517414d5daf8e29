"""Model predictions of every measurement in a dataset, at its own condition.

One ``Predictor`` per dataset precomputes the grouping (conditions,
frequency grids, channel indices) so that predicting with another model or
parameter set is a few batched numpy calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bact_symbolic.analysis.flutter import first_crossing
from bact_symbolic.analysis.frequency import evaluate
from bact_symbolic.analysis.signals import per_degree
from bact_symbolic.analysis.turbulence import output_variance
from bact_symbolic.discrepancy.dataset import Dataset, StaticData
from bact_symbolic.model import Model


def static_deflections_deg(static: StaticData, surfaces: tuple[str, ...]) -> np.ndarray:
    """The static rows' surface positions (deg), (n_rows, n_surfaces) in ``surfaces`` order (absent: zero)."""
    zero = np.zeros(len(static))
    return np.stack([static.deflection_deg(j) if j in static.surfaces else zero for j in surfaces], axis=-1)


def reachable_states(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Indices of the states that the inputs (columns of B) reach through
    the nonzero pattern of A; the others cannot respond to these inputs."""
    reached = np.any(B != 0, axis=1)
    graph = A != 0
    while True:
        grown = reached | np.any(graph[:, reached], axis=1)
        if (grown == reached).all():
            return np.nonzero(reached)[0]
        reached = grown


def modal_response(A, B, C, D, omega_rad_s: np.ndarray) -> np.ndarray:
    """C (jωI − A)⁻¹ B + D, (n_f, n_out, n_in), through the eigenvectors of
    the balanced A (diagonal similarity T⁻¹AT) when they are well
    conditioned, else by ``evaluate``'s batched solve. Only the states the
    inputs reach take part."""
    from scipy.linalg import matrix_balance

    keep = reachable_states(A, B)
    A, B, C = A[np.ix_(keep, keep)], B[keep], C[:, keep]
    A, scaling = matrix_balance(A, permute=False, separate=True)
    scale = scaling[0]
    B, C = B / scale[:, None], C * scale[None, :]
    eigenvalues, vectors = np.linalg.eig(A)
    if np.linalg.cond(vectors) > 1e8:
        return evaluate(A, B, C, D, omega_rad_s)
    left = C @ vectors
    right = np.linalg.solve(vectors, B)
    resolvent = 1.0 / (1j * omega_rad_s[:, None] - eigenvalues[None, :])
    return np.einsum("pn,fn,nm->fpm", left, resolvent, right) + D


@dataclass(frozen=True)
class Prediction:
    """Model values for each measurement (NaN where the model has none, e.g.
    an RMS above the model's flutter)."""

    frf: tuple[np.ndarray, ...]
    static_pitch_deg: np.ndarray | None
    rms_g: np.ndarray | None
    flutter_q_psf: np.ndarray | None
    flutter_frequency_hz: np.ndarray | None


class Predictor:
    """Predicts a dataset's measurements with any model of the BACT family."""

    def __init__(self, dataset: Dataset):
        self.dataset = dataset
        conditions = sorted({(c.q_psf, c.velocity_fps) for c in dataset.channels})
        self.conditions = conditions
        self.groups = []
        for q, velocity in conditions:
            members = [i for i, c in enumerate(dataset.channels) if (c.q_psf, c.velocity_fps) == (q, velocity)]
            grid = np.unique(np.concatenate([dataset.channels[i].frequency_hz for i in members]))
            positions = [np.searchsorted(grid, dataset.channels[i].frequency_hz) for i in members]
            self.groups.append((members, grid, positions))

    def predict(self, model: Model) -> Prediction:
        d = self.dataset
        flutter = self.flutter(model) if d.flutter is not None else (None, None)
        return Prediction(
            frf=self.frf(model) if d.channels else (),
            static_pitch_deg=self.static(model) if d.static is not None else None,
            rms_g=self.rms(model) if d.rms is not None else None,
            flutter_q_psf=flutter[0],
            flutter_frequency_hz=flutter[1],
        )

    def frf(self, model: Model) -> tuple[np.ndarray, ...]:
        """Complex response per degree of command for each channel."""
        channels = self.dataset.channels
        out: list[np.ndarray | None] = [None] * len(channels)
        if not channels:
            return ()
        q = np.array([c[0] for c in self.conditions])
        velocity = np.array([c[1] for c in self.conditions])
        m = model.matrices(q, velocity)
        A, B, C, D = (np.reshape(x, (len(q), *x.shape[-2:])) for x in (m.A, m.B, m.C, m.D))
        for k, (members, grid, positions) in enumerate(self.groups):
            inputs = sorted({model.command_input(channels[i].input) for i in members})
            outputs = sorted({channels[i].output for i in members})
            columns = [m.inputs.index(name) for name in inputs]
            rows = [m.outputs.index(name) for name in outputs]
            response = modal_response(A[k], B[k][:, columns], C[k][rows], D[k][rows][:, columns], 2 * np.pi * grid)
            for i, where in zip(members, positions, strict=True):
                channel = channels[i]
                row = outputs.index(channel.output)
                col = inputs.index(model.command_input(channel.input))
                out[i] = response[where, row, col] * per_degree(m.output_units[channel.output])[1]
        return tuple(out)

    def static(self, model: Model) -> np.ndarray:
        """Pitch θ_T + θ_0 (deg) for each static row (Eq 19, gravity included)."""
        s = self.dataset.static
        theta_t = np.radians(s.theta_t_deg)
        delta = np.radians(static_deflections_deg(s, model.surface_names))
        q0 = model.equilibrium(s.q_psf, theta_t, delta)
        return s.theta_t_deg + np.degrees(q0[..., model.coordinate_names.index("theta")])

    def rms(self, model: Model) -> np.ndarray:
        """RMS acceleration (g) per row; turbulence at the Table 4 speed nearest
        each row's speed; NaN where the model is not stable there."""
        r = self.dataset.rms
        values = np.full(len(r), math.nan)
        for q, velocity in sorted(set(zip(r.q_psf, r.velocity_fps, strict=True))):
            m = model.matrices(q, velocity)
            if np.linalg.eigvals(m.A).real.max() >= 0:
                continue
            column = m.inputs.index(model.noise_input)
            rows = [i for i in range(len(r)) if (r.q_psf[i], r.velocity_fps[i]) == (q, velocity)]
            sensors = [m.outputs.index(r.sensor[i]) for i in rows]
            variance = output_variance(m.A, m.B[:, [column]], m.C[sensors])
            values[rows] = np.sqrt(variance)
        return values

    def flutter(self, model: Model) -> tuple[np.ndarray, np.ndarray]:
        """Flutter q̄ (psf) and frequency (Hz) at each row's speed, from the
        complete state matrix: the first crossing on [0.6, 1.4] × the
        measured q̄, or below or above it if none (up to 3 ×); NaN if none."""
        f = self.dataset.flutter
        q_out = np.full(len(f), math.nan)
        f_out = np.full(len(f), math.nan)
        for i, (velocity, q_measured) in enumerate(zip(f.velocity_fps, f.q_psf, strict=True)):

            def growth(q, velocity=velocity):
                return np.linalg.eigvals(model.matrices(q, velocity).A).real.max(axis=-1)

            crossing = None
            for low, high, points in ((0.6, 1.4, 17), (0.0, 0.6, 13), (1.4, 3.0, 17)):
                grid = np.linspace(low * q_measured, high * q_measured, points)
                if growth(grid[:1])[0] > 0:
                    continue  # unstable already at the start: the crossing is lower
                crossing = first_crossing(growth, grid, rtol=1e-10)
                if crossing is not None:
                    break
            if crossing is None:
                continue
            eig = np.linalg.eigvals(model.matrices(crossing, velocity).A)
            q_out[i] = crossing
            f_out[i] = abs(eig[np.argmax(eig.real)].imag) / (2 * np.pi)
        return q_out, f_out
