"""Model predictions of every measurement in a dataset, at its own condition.

One ``Predictor`` per dataset precomputes the layout (conditions, one
frequency grid, the flat index of every frequency-response point) so that
predicting with another model or parameter set is a few batched calls of
the analyses' kernels: the state space at all conditions of one speed in
one call (``Model.matrices``, coefficients cached per speed), every
response at every condition and frequency by one ``analysis.frequency.evaluate``,
the flutter onset by ``analysis.flutter``'s crossing search on the
aeroelastic block.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bact_symbolic.analysis.flutter import first_crossing, growth_rate
from bact_symbolic.analysis.flutter_search import MARGINAL_GROWTH
from bact_symbolic.analysis.frequency import evaluate
from bact_symbolic.analysis.modal import frequency_hz
from bact_symbolic.analysis.reach import reachable_states
from bact_symbolic.analysis.signals import per_degree
from bact_symbolic.analysis.turbulence import output_variance
from bact_symbolic.discrepancy.dataset import Dataset, StaticData
from bact_symbolic.errors import InputError
from bact_symbolic.model import Model

#: The flutter onset is searched on [0, FLUTTER_RANGE × the measured q̄] with this many samples.
FLUTTER_RANGE = 3.0
FLUTTER_POINTS = 41
#: Relative tolerance of the onset (tight: the fits difference it).
FLUTTER_RTOL = 1e-10


def static_deflections_deg(static: StaticData, surfaces: tuple[str, ...]) -> np.ndarray:
    """The static rows' surface positions (deg), (n_rows, n_surfaces) in ``surfaces`` order (absent: zero)."""
    zero = np.zeros(len(static))
    return np.stack([static.deflection_deg(j) if j in static.surfaces else zero for j in surfaces], axis=-1)


@dataclass(frozen=True)
class Prediction:
    """Model values for each measurement (NaN where the model has none, e.g.
    an RMS above the model's flutter). ``frf_points`` holds every
    frequency-response point (per degree of command), channel after channel."""

    frf_points: np.ndarray
    offsets: tuple[int, ...]
    static_pitch_deg: np.ndarray | None
    rms_g: np.ndarray | None
    flutter_q_psf: np.ndarray | None
    flutter_frequency_hz: np.ndarray | None

    @property
    def frf(self) -> tuple[np.ndarray, ...]:
        """The complex response of each channel (views into ``frf_points``)."""
        return tuple(np.split(self.frf_points, self.offsets[1:-1])) if len(self.offsets) > 1 else ()


class Predictor:
    """Predicts a dataset's measurements with any model of the BACT family."""

    def __init__(self, dataset: Dataset):
        self.dataset = dataset
        channels = dataset.channels
        self.conditions = sorted({(c.q_psf, c.velocity_fps) for c in channels})
        self.inputs = tuple(dict.fromkeys(c.input for c in channels))
        self.outputs = tuple(dict.fromkeys(c.output for c in channels))
        sizes = [c.frequency_hz.size for c in channels]
        self.offsets = (0, *np.cumsum(sizes).tolist()) if channels else (0,)
        if channels:
            self.grid_hz = np.unique(np.concatenate([c.frequency_hz for c in channels]))
            self._condition = np.repeat([self.conditions.index((c.q_psf, c.velocity_fps)) for c in channels], sizes)
            self._frequency = np.concatenate([np.searchsorted(self.grid_hz, c.frequency_hz) for c in channels])
            self._output = np.repeat([self.outputs.index(c.output) for c in channels], sizes)
            self._input = np.repeat([self.inputs.index(c.input) for c in channels], sizes)
        # conditions grouped by speed: one coefficient evaluation and one batched solve each
        speeds = sorted({float(u) for _, u in self.conditions})
        self._by_speed = [(u, np.array([k for k, (_, v) in enumerate(self.conditions) if v == u])) for u in speeds]

    def predict(self, model: Model) -> Prediction:
        d = self.dataset
        flutter = self.flutter(model) if d.flutter is not None else (None, None)
        return Prediction(
            frf_points=self.frf_points(model) if d.channels else np.zeros(0, dtype=complex),
            offsets=tuple(self.offsets),
            static_pitch_deg=self.static(model) if d.static is not None else None,
            rms_g=self.rms(model) if d.rms is not None else None,
            flutter_q_psf=flutter[0],
            flutter_frequency_hz=flutter[1],
        )

    def frf_points(self, model: Model) -> np.ndarray:
        """Complex response per degree of command at every point of every channel (channel after channel)."""
        columns = [model.input_names.index(model.command_input(j)) for j in self.inputs]
        rows = [model.output_names.index(name) for name in self.outputs]
        q = np.array([c[0] for c in self.conditions])
        parts = []
        for velocity, members in self._by_speed:
            m = model.matrices(q[members], velocity)
            parts.append((members, m))
        n = parts[0][1].A.shape[-1]
        A = np.empty((len(self.conditions), n, n))
        B = np.empty((len(self.conditions), n, len(columns)))
        C = np.empty((len(self.conditions), len(rows), n))
        D = np.empty((len(self.conditions), len(rows), len(columns)))
        for members, m in parts:
            A[members] = m.A
            B[members] = m.B[..., columns]
            C[members] = m.C[..., rows, :]
            D[members] = m.D[..., rows, :][..., columns]
        keep = reachable_states(A, B)
        A, B, C = A[:, keep][:, :, keep], B[:, keep], C[:, :, keep]
        response = evaluate(A, B, C, D, 2 * np.pi * self.grid_hz)  # (condition, frequency, output, input)
        units = model.output_units
        scale = np.array([per_degree(units[name])[1] for name in self.outputs])
        return response[self._condition, self._frequency, self._output, self._input] * scale[self._output]

    def frf(self, model: Model) -> tuple[np.ndarray, ...]:
        """Complex response per degree of command for each channel."""
        if not self.dataset.channels:
            return ()
        return tuple(np.split(self.frf_points(model), self.offsets[1:-1]))

    def static(self, model: Model) -> np.ndarray:
        """Pitch θ_T + θ_0 (deg) for each static row (Eq 19, gravity included); NaN where
        the model has no stable static equilibrium (at or past its static divergence)."""
        from bact_symbolic.analysis.equilibrium import statically_stable

        s = self.dataset.static
        theta_t = np.radians(s.theta_t_deg)
        delta = np.radians(static_deflections_deg(s, model.surface_names))
        q0 = model.equilibrium(s.q_psf, theta_t, delta)
        pitch = s.theta_t_deg + np.degrees(q0[..., model.coordinate_names.index("theta")])
        return np.where(statically_stable(model, s.q_psf), pitch, math.nan)

    def rms(self, model: Model) -> np.ndarray:
        """RMS acceleration (g) per row; turbulence at the Table 4 speed nearest
        each row's speed; NaN where the model is not stable there."""
        r = self.dataset.rms
        values = np.full(len(r), math.nan)
        for q, velocity in sorted(set(zip(r.q_psf, r.velocity_fps, strict=True))):
            m = model.matrices(q, velocity)
            if np.linalg.eigvals(m.A).real.max() >= -MARGINAL_GROWTH:  # (marginal: no stationary RMS)
                continue
            column = m.inputs.index(model.noise_input)
            rows = [i for i in range(len(r)) if (r.q_psf[i], r.velocity_fps[i]) == (q, velocity)]
            sensors = [m.outputs.index(r.sensor[i]) for i in rows]
            variance = output_variance(m.A, m.B[:, [column]], m.C[sensors])
            values[rows] = np.sqrt(variance)
        return values

    def flutter(self, model: Model) -> tuple[np.ndarray, np.ndarray]:
        """Flutter q̄ (psf) and frequency (Hz) at each row's speed: the first
        crossing of the aeroelastic block's growth rate on [0, 3 ×] the measured
        q̄ (``analysis.flutter.first_crossing``); NaN if there is none."""
        f = self.dataset.flutter
        q_out = np.full(len(f), math.nan)
        f_out = np.full(len(f), math.nan)
        for i, (velocity, q_measured) in enumerate(zip(f.velocity_fps.tolist(), f.q_psf.tolist(), strict=True)):
            grid = np.linspace(0.0, FLUTTER_RANGE * q_measured, FLUTTER_POINTS)
            try:
                crossing = first_crossing(
                    lambda q, u=velocity: growth_rate(model, q, u) - MARGINAL_GROWTH, grid, FLUTTER_RTOL
                )
            except InputError:  # unstable already at q̄ = 0
                crossing = None
            if crossing is None:
                continue
            eig = np.linalg.eigvals(model.aeroelastic_matrix(crossing, velocity))
            q_out[i] = crossing
            f_out[i] = frequency_hz(eig[np.argmax(eig.real)])
        return q_out, f_out
