"""Monte Carlo flutter: the flutter point of every parameter sample.

The samples are split into chunks of ``CHUNK_ROWS`` rows, each solved by
``flutter_rows`` (batched over its rows: no Python loop over samples), and
the chunks run in-process or on a Dask cluster (``distributed``). The
samples are drawn once, here; the chunks and their order do not depend on
where they run, so the results are identical whichever way is used.

With a controller (``--controller``) each row's point is the closed loop's
(``controller.flutter.closed_loop_flutter_point``, the row's parameters
set on the model): one search per row, in a Python loop, as there is no
batched closed-loop kernel; the chunks are smaller (``CLOSED_LOOP_CHUNK_ROWS``)
to spread that slower work over the workers.

Statistics: q_f over the rows with an instability in range (flutter or
divergence), f_f over the flutter rows; the probability that q_f falls
below a threshold counts, over all rows, the flutter and divergence rows
below it and the rows unstable already at q̄ = 0, and (conservatively) the
rows whose mass matrix turns singular below it (the model says nothing
beyond that point); rows stable up to q_max are not below (the threshold
may not exceed q_max).
"""

from __future__ import annotations

import importlib
import importlib.util
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bact_symbolic.analysis.flutter import KINDS, FlutterPoint, FlutterRows, flutter_rows
from bact_symbolic.controller.file import Controller, check_signals
from bact_symbolic.distributed import DaskCluster, InProcess
from bact_symbolic.errors import InputError
from bact_symbolic.model import Model, check_scalar, first_not_positive, not_positive
from bact_symbolic.uncertainty.distributions import Samples

#: Rows per task (fixed, so that the chunks do not depend on the executor).
CHUNK_ROWS = 1000
#: Rows per task of a closed-loop run (one search per row: milliseconds each).
CLOSED_LOOP_CHUNK_ROWS = 100
PERCENTILES = (1, 5, 50, 95, 99)


@dataclass(frozen=True)
class ModelRef:
    """A picklable reference to a model, for the workers: its generated
    module's import name (and file, for a module not importable by name, such
    as a model folder's) and the model's parameter values (so that a model
    whose values come from ``--set`` loads there too; every sample row is a
    full parameter vector anyway)."""

    module: str
    path: str | None
    values: tuple[tuple[str, float], ...] = ()

    @classmethod
    def of(cls, model: Model) -> ModelRef:
        values = tuple(zip(model.parameter_names, map(float, model.parameter_vector()), strict=True))
        return cls(model.module.__name__, getattr(model.module, "__file__", None), values)

    def load(self) -> Model:
        cached = _MODELS.get(self)
        if cached is None:
            from bact_symbolic.parameters import Parameters, load_parameters

            tables = load_parameters()
            entries = {name: (value, "-", "sample base") for name, value in self.values}
            parameters = Parameters.from_entries(entries, tables.turbulence, tables.turbulence_units)
            cached = _MODELS[self] = Model(parameters, self._module())
        return cached

    def _module(self):
        try:
            return importlib.import_module(self.module)
        except ImportError:
            if self.path is None:
                raise
            spec = importlib.util.spec_from_file_location(self.module, self.path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            return module


_MODELS: dict[ModelRef, Model] = {}


@dataclass(frozen=True)
class Chunk:
    """One task: the sampled columns of some rows, the vector they go into,
    and the search settings (the full vectors are built where the task runs,
    so that a million samples do not travel as a million full vectors)."""

    model: ModelRef
    base: np.ndarray  # (P,) the model's parameter vector at the speed
    columns: np.ndarray  # (p,) where the sampled parameters go in it
    values: np.ndarray  # (rows, p)
    velocity_fps: float
    q_max_psf: float
    points: int
    rtol: float
    controller: Controller | None = None  # close the loop with it

    @property
    def parameter_vectors(self) -> np.ndarray:
        rows = np.repeat(self.base[None, :], self.values.shape[0], axis=0)
        rows[:, self.columns] = self.values
        return rows


def solve_chunk(chunk: Chunk) -> FlutterRows:
    """The flutter point of every row of one chunk (runs where the executor puts it)."""
    model = chunk.model.load()
    if chunk.controller is not None:
        return _closed_loop_rows(model, chunk)
    return flutter_rows(model, chunk.parameter_vectors, chunk.velocity_fps, chunk.q_max_psf, chunk.points, chunk.rtol)


def _unstable(point: FlutterPoint) -> FlutterPoint:
    """A closed-loop point at q̄ = 0 as the open-loop rows give an outcome "unstable", with the
    frequency and mode of its unstable pole as ``bact flutter --controller`` gives them (found by
    review: they were dropped, where the open-loop rows have none to give)."""
    return FlutterPoint(
        point.velocity_fps, 0.0, point.frequency_hz, "unstable", point.mode, point.eigenvalue, point.q_max_psf
    )


def _closed_loop_rows(model: Model, chunk: Chunk) -> FlutterRows:
    """The closed-loop flutter point of every row of a chunk: the model with
    the row's full parameter vector (the reference speed aside: it follows
    the Table 4 column, as in the vector), one search per row."""
    from bact_symbolic.controller.flutter import closed_loop_flutter_point
    from bact_symbolic.parameters import REFERENCE_SPEED

    names = model.parameter_names
    columns = [k for k, name in enumerate(names) if name != REFERENCE_SPEED]
    points = []
    for vector in chunk.parameter_vectors:
        row = model.with_parameters(**{names[k]: float(vector[k]) for k in columns})
        point = closed_loop_flutter_point(
            row, chunk.controller, chunk.velocity_fps, chunk.q_max_psf, chunk.points, chunk.rtol
        )
        points.append(point)
    # a loop unstable wind-off is a point at q̄ = 0 there; here the open-loop rows' outcome "unstable"
    points = [_unstable(p) if p.q_psf == 0 and p.kind in ("flutter", "divergence") else p for p in points]
    return FlutterRows(
        velocity_fps=np.array([p.velocity_fps for p in points]),
        q_psf=np.array([p.q_psf for p in points]),
        frequency_hz=np.array([p.frequency_hz for p in points]),
        kind=tuple(p.kind for p in points),
        mode=tuple(p.mode for p in points),
        eigenvalue=np.array([p.eigenvalue for p in points], dtype=complex),
        q_max_psf=chunk.q_max_psf,
    )


def parameter_rows(model: Model, samples: Samples, velocity_fps: float) -> np.ndarray:
    """The full parameter vectors (n, P) of the samples: the model's values at
    the speed, with the sampled parameters replaced."""
    base, columns = _base_and_columns(model, samples, velocity_fps)
    rows = np.repeat(base[None, :], len(samples), axis=0)
    rows[:, columns] = samples.values
    return rows


def _base_and_columns(model: Model, samples: Samples, velocity_fps: float) -> tuple[np.ndarray, np.ndarray]:
    """The model's parameter vector at the speed and the samples' columns in it
    (a sample not > 0 for a parameter that must be is refused, by row)."""
    for column, name in enumerate(samples.parameters):
        row = first_not_positive(samples.values[:, column]) if name in model.positive_parameters else None
        if row is not None:
            raise InputError(f"{samples.source}: sample {row + 1}: {not_positive(name, samples.values[row, column])}")
    names = tuple(model.parameter_names)
    base = np.asarray(model.parameter_vector(velocity_fps), dtype=float)
    return base, np.array([names.index(name) for name in samples.parameters], dtype=int)


@dataclass(frozen=True)
class Statistics:
    """Mean, standard deviation (ddof 1: None with fewer than two rows) and
    percentiles (linear interpolation) of one quantity over ``rows`` samples;
    None without rows."""

    rows: int
    mean: float | None
    std: float | None
    percentiles: dict[str, float | None]

    @classmethod
    def of(cls, values: np.ndarray) -> Statistics:
        values = np.asarray(values, dtype=float)
        if values.size == 0:
            return cls(0, None, None, {str(p): None for p in PERCENTILES})
        std = float(np.std(values, ddof=1)) if values.size > 1 else None  # (one sample tells no spread)
        points = np.percentile(values, PERCENTILES)
        table = {str(p): float(v) for p, v in zip(PERCENTILES, points, strict=True)}
        return cls(int(values.size), float(np.mean(values)), std, table)

    def as_dict(self) -> dict:
        return {"rows": self.rows, "mean": self.mean, "std": self.std, "percentiles": dict(self.percentiles)}


@dataclass(frozen=True)
class Summary:
    q_psf: Statistics
    frequency_hz: Statistics
    counts: dict[str, int]
    q_threshold_psf: float | None = None
    probability_q_below: float | None = None

    def as_dict(self) -> dict:
        out = {"q_psf": self.q_psf.as_dict(), "frequency_hz": self.frequency_hz.as_dict(), "counts": dict(self.counts)}
        if self.q_threshold_psf is not None:
            out["q_threshold_psf"] = self.q_threshold_psf
            out["probability_q_below"] = self.probability_q_below
        return out


def summarize(rows: FlutterRows, q_threshold_psf: float | None = None) -> Summary:
    """Statistics of q_f and f_f and, with a threshold (psf), P(q_f < threshold); see the module docstring."""
    kind = np.array(rows.kind)
    found = (kind == "flutter") | (kind == "divergence")
    counts = {name: int(np.count_nonzero(kind == name)) for name in KINDS}
    probability = None
    if q_threshold_psf is not None:
        if q_threshold_psf > rows.q_max_psf:
            raise InputError(
                f"--q-psf {q_threshold_psf:g} is above --q-max-psf {rows.q_max_psf:g}: "
                "samples stable in range could still flutter below it"
            )
        below = (found | (kind == "mass-singularity")) & (rows.q_psf < q_threshold_psf)
        below |= kind == "unstable"
        probability = float(np.count_nonzero(below)) / len(kind) if len(kind) else None
    return Summary(
        q_psf=Statistics.of(rows.q_psf[found]),
        frequency_hz=Statistics.of(rows.frequency_hz[kind == "flutter"]),
        counts=counts,
        q_threshold_psf=q_threshold_psf,
        probability_q_below=probability,
    )


@dataclass(frozen=True)
class MonteCarloResult:
    samples: Samples
    velocity_fps: float
    rows: FlutterRows
    summary: Summary
    executor: str
    settings: dict = field(default_factory=dict)
    controller: str | None = None  # the controller file of a closed-loop run

    @property
    def title(self) -> str:
        """What was solved, for the text and the figures."""
        loop = f", closed loop with {self.controller}" if self.controller is not None else ""
        return f"Monte Carlo flutter at {self.velocity_fps:g} fps{loop}"

    def to_json(self) -> dict:
        # each sample with its values (found by review: which draws were the unstable ones could not be told)
        names = self.samples.parameters
        samples = [
            {
                "q_psf": _finite(q),
                "frequency_hz": _finite(f),
                "mode": mode,
                "kind": kind,
                "values": dict(zip(names, v, strict=True)),
            }
            for q, f, mode, kind, v in zip(
                self.rows.q_psf.tolist(),
                self.rows.frequency_hz.tolist(),
                self.rows.mode,
                self.rows.kind,
                self.samples.values.tolist(),
                strict=True,
            )
        ]
        return {
            "velocity_fps": self.velocity_fps,
            "count": len(self.samples),
            "parameters": list(self.samples.parameters),
            "source": self.samples.source,
            "executor": self.executor,
            "controller": self.controller,
            **self.settings,
            "samples": samples,
            "summary": self.summary.as_dict(),
        }


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def run_montecarlo(
    model: Model,
    samples: Samples,
    velocity_fps: float = 400.0,
    q_max_psf: float = 1000.0,
    points: int = 201,
    rtol: float = 1e-6,
    q_threshold_psf: float | None = None,
    executor: InProcess | DaskCluster | None = None,
    chunk_rows: int | None = None,
    controller: Controller | None = None,
) -> MonteCarloResult:
    """The flutter point of every sample at one speed (fps), in row order, and
    their statistics; with ``controller``, the closed loop's. ``executor``:
    ``distributed.executor(...)``'s object (default in-process); ``chunk_rows``
    default ``CHUNK_ROWS`` (``CLOSED_LOOP_CHUNK_ROWS`` with a controller)."""
    velocity = check_scalar("velocity_fps", velocity_fps)
    q_max = check_scalar("q_max_psf", q_max_psf)
    if q_threshold_psf is not None:
        q_threshold_psf = check_scalar("q_psf", q_threshold_psf)
    base, columns = _base_and_columns(model, samples, velocity)
    if controller is not None:
        check_signals(controller, model)
    if chunk_rows is None:
        chunk_rows = CHUNK_ROWS if controller is None else CLOSED_LOOP_CHUNK_ROWS
    reference = ModelRef.of(model)
    _MODELS[reference] = model  # in-process chunks use this very model
    chunks = [
        Chunk(
            reference,
            base,
            columns,
            samples.values[start : start + chunk_rows],
            velocity,
            q_max,
            int(points),
            rtol,
            controller,
        )
        for start in range(0, len(samples), chunk_rows)
    ]
    run = executor or InProcess()
    parts = run.map(solve_chunk, chunks)
    rows = FlutterRows.concatenate(parts, q_max)
    if len(rows) != len(samples):
        raise RuntimeError(f"{len(rows)} results for {len(samples)} samples")  # never drop a row
    summary = summarize(rows, q_threshold_psf)
    settings = {"q_max_psf": q_max, "points": int(points), "rtol": float(rtol)}
    source = None if controller is None else controller.source
    return MonteCarloResult(samples, velocity, rows, summary, run.description, settings, source)


def write_plots(result: MonteCarloResult, out: str | Path) -> list[Path]:
    """Histogram and empirical CDF of q_f (and the f_f histogram) as PNG and PDF in ``out``."""
    from bact_symbolic.uncertainty import plots

    out = Path(out)
    histogram = plots.histogram_plot(result, out / "montecarlo_histogram")
    return [*histogram, *plots.cdf_plot(result, out / "montecarlo_cdf")]
