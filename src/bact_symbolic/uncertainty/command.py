"""``bact montecarlo``: options and handler (the CLI module only wires them in).

bact montecarlo --uncertainty FILE.toml --samples N [--seed S] [--velocity-fps V] [--q-psf Q] [--out DIR]
bact montecarlo --samples-file CSV ...
... [--controller FILE] [--scheduler ADDRESS | --workers N] [--json]
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from bact_symbolic import ranges
from bact_symbolic.errors import InputError
from bact_symbolic.output import final_path

if TYPE_CHECKING:
    import argparse

    from bact_symbolic.model import Model
    from bact_symbolic.uncertainty.montecarlo import MonteCarloResult


def add_arguments(p: argparse.ArgumentParser) -> None:
    source = p.add_mutually_exclusive_group(required=True)
    from bact_symbolic.cli import file_name

    source.add_argument(
        "--samples-file", type=file_name, metavar="CSV", help="one sample per row, columns named after parameters"
    )
    source.add_argument(
        "--uncertainty", type=file_name, metavar="TOML", help="a distribution per parameter (docs/uncertainty-file.md)"
    )
    p.add_argument(
        "--samples", type=ranges.SAMPLE_COUNT.argument(), default=None, metavar="N", help="with --uncertainty: samples"
    )
    p.add_argument(
        "--seed",
        type=ranges.SEED.argument(),
        default=None,
        metavar="S",
        help="with --uncertainty: random seed (default 0)",
    )
    p.add_argument(
        "--velocity-fps",
        type=ranges.SPEED_FPS.argument(),
        default=400.0,
        metavar="FPS",
        help="speed, fps (default 400)",
    )
    p.add_argument(
        "--q-psf", type=ranges.Q_PSF.positive.argument(), default=None, metavar="PSF", help="report P(q_f < this), psf"
    )
    from bact_symbolic.cli import search_arguments

    search_arguments(p)
    p.add_argument(
        "--controller",
        type=file_name,
        default=None,
        metavar="FILE",
        help="the closed loop's flutter point per sample, with this controller (.toml or .mat; u = K y as written)",
    )
    p.add_argument("--out", default=None, metavar="DIR", help="write histogram and CDF plots (PNG, PDF) here")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out that is not an earlier one")
    from bact_symbolic.distributed import add_arguments as executor_arguments

    executor_arguments(p)


def run(args: argparse.Namespace, model: Model) -> tuple[dict, Callable[[], str]]:
    """Check the options, run, write the plots; returns the JSON payload and a text maker."""
    from bact_symbolic.output import output_folder

    if args.q_psf is not None and args.q_psf > args.q_max_psf:
        raise InputError(f"--q-psf {args.q_psf:g} must not exceed --q-max-psf {args.q_max_psf:g}")
    writing = contextlib.nullcontext(None)
    if args.out is not None:  # checked now, before any work; written whole at the end
        from bact_symbolic.cli import command_inputs

        inputs = command_inputs(args, args.samples_file, args.uncertainty)
        writing = output_folder(args.out, "bact montecarlo", force=args.force, keep=inputs)
    with writing as out:
        return _run(args, model, out)


def _run(args, model, out: Path | None) -> tuple[dict, Callable[[], str]]:
    from bact_symbolic.distributed import executor
    from bact_symbolic.uncertainty import distributions
    from bact_symbolic.uncertainty.montecarlo import run_montecarlo, write_plots

    settings = {}
    controller = None
    if args.controller is not None:  # (read before the samples are drawn: a bad file costs nothing)
        from bact_symbolic.controller.commands import controller_from

        controller = controller_from(args, model)
    if args.uncertainty is not None:
        if args.samples is None:
            raise InputError("--uncertainty needs --samples N")
        laws = distributions.load_uncertainty(args.uncertainty, model, args.velocity_fps)
        centered = {
            law.parameter: f"{args.uncertainty}: [parameters.{law.parameter}] gives its own "
            f"{'low and high' if law.kind == 'uniform' else 'mean'}: the --set would change no draw"
            for law in laws
            if law.own_center
        }
        _check_sets(args, model, centered)
        seed = 0 if args.seed is None else args.seed
        samples = distributions.sample_parameters(
            laws, args.samples, seed, str(args.uncertainty), model.positive_parameters
        )
        settings = {"seed": seed, "distributions": [law.describe() for law in laws]}
    else:
        if args.samples is not None:
            raise InputError("--samples goes with --uncertainty; a --samples-file has its own rows")
        if args.seed is not None:
            raise InputError("--seed goes with --uncertainty; a --samples-file has its own rows")
        samples = distributions.load_samples_csv(args.samples_file, model)
        _check_sets(args, model, {name: f"{samples.source} gives {name} in every row" for name in samples.parameters})
    with executor(args.scheduler, args.workers) as where:
        result = run_montecarlo(
            model,
            samples,
            args.velocity_fps,
            args.q_max_psf,
            args.points,
            q_threshold_psf=args.q_psf,
            executor=where,
            controller=controller,
        )
    files = [final_path(f, out, args.out) for f in write_plots(result, out)] if out is not None else []
    written = {"files": [str(f) for f in files]}
    if getattr(args, "json", False):
        payload = result.to_json() | settings | written
    else:  # what the text prints (checked finite as every result is), not a dict per sample
        summary = result.summary.as_dict()
        payload = {"velocity_fps": result.velocity_fps, "count": len(result.samples), "summary": summary} | written
        payload["controller"] = result.controller
    return payload, lambda: text(result, files)


def text(result: MonteCarloResult, files: Sequence[Path]) -> str:
    s = result.summary
    count = f"{len(result.samples)} sample{'s' if len(result.samples) != 1 else ''}"
    lines = [f"{result.title}: {count} ({result.executor})"]
    lines.append("  outcomes: " + ", ".join(f"{n} {kind}" for kind, n in s.counts.items() if n))
    for label, stats, unit, over in (
        ("q_f", s.q_psf, "psf", "flutter and divergence"),
        ("f_f", s.frequency_hz, "Hz", "flutter"),
    ):
        if stats.rows:
            p = stats.percentiles
            lines.append(
                f"  {label} ({stats.rows} {over} rows): "
                f"mean {stats.mean:.6g} {unit}, std {'-' if stats.std is None else f'{stats.std:.4g}'}, "
                f"percentiles 1/5/50/95/99: {p['1']:.5g} / {p['5']:.5g} / {p['50']:.5g} / {p['95']:.5g} / {p['99']:.5g}"
            )
    if s.q_threshold_psf is not None:
        lines.append(f"  P(q_f < {s.q_threshold_psf:g} psf) = {s.probability_q_below:.6g}")
    lines += [f"  {path}" for path in files]
    return "\n".join(lines)


def _check_sets(args, model: Model, replaced: dict[str, str]) -> None:
    """Refuse a ``--set`` of a parameter whose every draw a file gives (``replaced``: name → how):
    the file's value would replace it, silently (found by review: a uniform law's, or one with its own
    mean, made a --set do nothing). A parameter the model's file leaves without a value needs one
    to load the model at all (found by review: a samples file could never vary a new sensor's
    station): its --set stands."""
    from bact_symbolic.cli import set_assignment

    for assignment in getattr(args, "set", None) or ():
        name, _ = set_assignment(assignment)
        if name in replaced and _file_gives_value(model, name):
            given = assignment.strip()
            raise InputError(f"--set {given}: {replaced[name]}: set it in one place")


def _file_gives_value(model: Model, name: str) -> bool:
    """Whether the model's parameter file (its folder's, else the package's) gives ``name`` a value."""
    from bact_symbolic import model_folder
    from bact_symbolic.parameters import default_parameter_file, load_parameters

    if model.folder is None:
        path = default_parameter_file()
    else:
        path = model.folder / model_folder.read_manifest(model.folder)["parameter_file"]
    return name in load_parameters(path)
