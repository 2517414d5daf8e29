"""The ``bact`` command line: derive models, and run their analyses.

    bact flutter [--velocity-fps 400] [--json]
    bact equilibrium --q-psf 120 --theta-t-deg 4.5 [--delta-te-deg 0] ...
    bact frf --q-psf 125 --input te --output tei [--f-min-hz 0 --f-max-hz 12 --points 241]
    bact rms --q-psf 136 [--sensor tei] [--reference-speed-fps 400]
    bact eig --q-psf 125
    bact validate
    bact plot vg|rootlocus|bode|psd|all --out DIR
    bact derive [--system FILE] [--out DIR] [--check]
    bact discrepancy DATASET_DIR [--out DIR]
    bact effects

Every analysis takes ``--model DIR`` (a model folder: ``bact derive --out``,
or ``bact discrepancy --out``'s ``model/``) and ``--set NAME=VALUE``
(repeatable: any parameter of the model). Names — surfaces, sensors,
outputs, the per-surface ``--delta-<surface>-deg`` options — come from the
model. Every subcommand takes ``--json`` (results on stdout). Bad input gives
one line on stderr, ``bact: error: ...``, and exit status 2. Numeric
subcommands load numpy and scipy only: SymPy loads for ``derive``,
matplotlib for ``plot``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from types import ModuleType

import numpy as np

from bact_symbolic.errors import InputError
from bact_symbolic.jsonable import jsonable

PLOT_KINDS = ("vg", "rootlocus", "bode", "psd", "all")
MACH_NOTE = "aerodynamic data are for Mach 0.77 only; the model has no Mach dependence (Mach is reported, not used)"
#: Subcommands that analyse a model (they take --model and --set).
MODEL_COMMANDS = ("flutter", "equilibrium", "frf", "rms", "eig", "plot", "validate", "discrepancy")


class UsageError(Exception):
    """An argparse error, reported in one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        raise UsageError(message)


# ---------------------------------------------------------------- checks


def _positive(option: str, value: float | None) -> float:
    if value is None:
        raise InputError(f"{option} is required")
    if not math.isfinite(value):
        raise InputError(f"{option} must be a finite positive number, got {value:g}")
    if value <= 0:
        raise InputError(f"{option} must be positive, got {value:g}")
    return value


def _nonnegative(option: str, value: float) -> float:
    if not math.isfinite(value) or value < 0:
        raise InputError(f"{option} must be zero or positive, got {value:g}")
    return value


def _finite(option: str, value: float) -> float:
    if not math.isfinite(value):
        raise InputError(f"{option} must be a finite number, got {value:g}")
    return value


def _points(option: str, value: int, minimum: int) -> int:
    if value < minimum:
        raise InputError(f"{option} must be at least {minimum}, got {value}")
    return value


def _frequency_range(args) -> np.ndarray:
    f_min = _nonnegative("--f-min-hz", args.f_min_hz)
    f_max = _positive("--f-max-hz", args.f_max_hz)
    if f_min >= f_max:
        raise InputError(f"--f-min-hz must be below --f-max-hz, got {f_min:g} >= {f_max:g}")
    return np.linspace(f_min, f_max, _points("--points", args.points, 2))


def _assignment(text: str) -> tuple[str, float]:
    """``NAME=VALUE`` of ``--set``."""
    name, sign, value = text.partition("=")
    name = name.strip()
    if not sign or not name:
        raise InputError(f"--set expects NAME=VALUE, got {text!r}")
    try:
        number = float(value)
    except ValueError:
        raise InputError(f"--set {name}: {value.strip()!r} is not a number") from None
    if not math.isfinite(number):
        raise InputError(f"--set {name}: the value must be finite, got {value.strip()!r}")
    return name, number


# ---------------------------------------------------------------- the model of a command


def _model_module(model_dir: str | None) -> ModuleType:
    """The generated module whose names the parser offers (the shipped one without ``--model``)."""
    if model_dir is None:
        from bact_symbolic.generated import bact_linear

        return bact_linear
    from bact_symbolic import model_folder

    return model_folder.load_module(model_dir)


def _model(args):
    """The model of ``--model`` (default: the shipped one) with the ``--set`` values."""
    from bact_symbolic import load_model

    overrides = dict(_assignment(text) for text in args.set or ())
    return load_model(overrides=overrides, model_dir=args.model, module=args.module)


def _preferred(choices: Sequence[str], preferred: str) -> str:
    """The paper's default channel if the model has it, else its first."""
    return preferred if preferred in choices else choices[0]


# ---------------------------------------------------------------- output


def _emit(args, payload: dict, text: Callable[[], str]) -> None:
    if args.json:
        print(json.dumps(jsonable(payload), indent=2, allow_nan=False))
    else:
        print(text())


def _progress(args) -> bool:
    return not args.json and sys.stderr.isatty()


# ---------------------------------------------------------------- subcommands


def _cmd_flutter(args) -> int:
    from bact_symbolic.analysis.flutter import flutter_boundary

    if args.velocity_range_fps is not None:
        start, stop, count = args.velocity_range_fps
        _positive("--velocity-range-fps start", start)
        _positive("--velocity-range-fps stop", stop)
        if count != int(count) or count < 1:
            raise InputError(f"--velocity-range-fps count must be a positive integer, got {count:g}")
        velocities = np.linspace(start, stop, int(count))
    else:
        velocities = np.array([_positive("--velocity-fps", v) for v in args.velocity_fps])
    mach = _positive("--mach", args.mach)
    q_max = _positive("--q-max-psf", args.q_max_psf)
    points = _points("--points", args.points, 3)
    model = _model(args)
    boundary = flutter_boundary(model, velocities, q_max, points, progress=_progress(args) and velocities.size > 1)
    rows = [p.as_dict() | {"mach": mach} for p in boundary.points]
    if len(rows) == 1:
        payload = rows[0] | {"note": MACH_NOTE}
    else:
        payload = {key: [row[key] for row in rows] for key in rows[0]} | {"points": rows, "note": MACH_NOTE}

    def text() -> str:
        lines = []
        for p in boundary.points:
            where = f"{p.velocity_fps:g} fps, Mach {mach:g}"
            if p.kind == "none":
                lines.append(f"{where}: stable up to {p.q_max_psf:g} psf")
            elif p.kind == "mass-singularity":
                lines.append(f"{where}: mass matrix singular at {p.q_psf:.6g} psf (apparent mass; model not valid)")
            else:
                lines.append(f"{where}: {p.kind} at {p.q_psf:.6g} psf, {p.frequency_hz:.5g} Hz ({p.mode} mode)")
        return "\n".join([*lines, f"note: {MACH_NOTE}"])

    _emit(args, payload, text)
    return 0


def _cmd_equilibrium(args) -> int:
    from bact_symbolic.analysis.equilibrium import static_equilibrium

    model = _model(args)
    deflections = {j: _finite(f"--delta-{j}-deg", getattr(args, f"delta_{j}_deg")) for j in model.surface_names}
    result = static_equilibrium(
        model,
        q_psf=_positive("--q-psf", args.q_psf),
        theta_t_deg=_finite("--theta-t-deg", args.theta_t_deg),
        deflections_deg=deflections,
        mach=_positive("--mach", args.mach),
    )
    payload = result.as_dict()
    words = model.surface_abbreviations

    def text() -> str:
        surfaces = ", ".join(f"{words[j]} {v:g}" for j, v in result.deflections_deg.items())
        return "\n".join(
            [
                f"Mach {result.mach:g}, q {result.q_psf:g} psf, theta_T {result.theta_t_deg:g} deg, {surfaces} deg",
                f"pitch (theta_T + theta_0): {result.pitch_deg:.4f} deg",
                f"elastic pitch theta_0: {result.theta_elastic_deg:.4f} deg",
                f"plunge h_0: {result.plunge_ft:.5f} ft (positive down)",
                *(
                    f"{model.coordinate_labels[name]} {name}_0: {value:.5g} {model.module.COORDINATE_UNITS[name]}"
                    for name, value in result.coordinates.items()
                    if name not in ("h", "theta")
                ),
                f"note: {result.note}",
            ]
        )

    _emit(args, payload, text)
    return 0


def _cmd_frf(args) -> int:
    from bact_symbolic.analysis.frequency import frequency_response

    q = _positive("--q-psf", args.q_psf)
    velocity = _positive("--velocity-fps", args.velocity_fps)
    mach = _positive("--mach", args.mach)
    f = _frequency_range(args)
    model = _model(args)
    response = frequency_response(model, q, velocity, f, args.input, args.output)
    magnitude, phase = response.magnitude[:, 0, 0], response.phase_deg[:, 0, 0]
    unit = response.units[args.output]
    payload = {
        "input": args.input,
        "output": args.output,
        "q_psf": q,
        "velocity_fps": velocity,
        "mach": mach,
        "unit": unit,
        "frequency_hz": f,
        "magnitude": magnitude,
        "phase_deg": phase,
    }

    def text() -> str:
        head = f"{args.output.upper()} due to {args.input.upper()} command at {q:g} psf, {velocity:g} fps"
        lines = [head, f"{'frequency_hz':>12}  {'magnitude (' + unit + ')':>18}  {'phase_deg':>10}"]
        lines += [f"{fi:12.4f}  {mi:18.6g}  {pi:10.2f}" for fi, mi, pi in zip(f, magnitude, phase, strict=True)]
        return "\n".join(lines)

    _emit(args, payload, text)
    return 0


def _cmd_rms(args) -> int:
    from bact_symbolic.analysis.turbulence import CONVENTION, FEEDTHROUGH_NOTE, READING, rms_response

    model = _model(args)
    velocity = _positive("--velocity-fps", args.velocity_fps)
    reference = _positive("--reference-speed-fps", args.reference_speed_fps)
    mach = _positive("--mach", args.mach)
    q_flutter = None
    if args.q_over_qf is not None:
        from bact_symbolic.analysis.flutter import flutter_point

        fraction = _positive("--q-over-qf", args.q_over_qf)
        point = flutter_point(model, velocity)
        if point.kind in ("none", "mass-singularity"):
            raise InputError(f"--q-over-qf needs a flutter point; at {velocity:g} fps there is none ({point.kind})")
        q_flutter = point.q_psf
        q = fraction * q_flutter
    else:
        q = _positive("--q-psf", args.q_psf)
    bandwidth = None if args.bandwidth_hz is None else _positive("--bandwidth-hz", args.bandwidth_hz)
    try:
        result = rms_response(model, q, velocity, reference, bandwidth_hz=bandwidth)
    except InputError as error:
        option = "--q-psf" if args.q_over_qf is None else "--q-over-qf"
        raise InputError(f"{option}: {error}") from None
    payload = {
        "sensor": args.sensor,
        "rms_g": result[args.sensor],
        "q_psf": q,
        "q_flutter_psf": q_flutter,
        "velocity_fps": velocity,
        "reference_speed_fps": reference,
        "mach": mach,
        "all_sensors_rms_g": result.rms_g,
        "method": result.method,
        "convention": CONVENTION,
        "reading": READING,
        "feedthrough": FEEDTHROUGH_NOTE if bandwidth is None else "included, band-limited",
    }

    def text() -> str:
        lines = [
            f"RMS acceleration in turbulence at {q:.6g} psf, {velocity:g} fps (Table 4 at {reference:g} fps):",
            *(f"  {name.upper()}: {value:.5g} g" for name, value in result.rms_g.items()),
            f"method: {result.method}",
            f"convention: {CONVENTION}",
            f"filter: {READING}",
        ]
        return "\n".join(lines)

    _emit(args, payload, text)
    return 0


def _cmd_eig(args) -> int:
    from bact_symbolic.analysis import modal

    model = _model(args)
    q = _positive("--q-psf", args.q_psf)
    velocity = _positive("--velocity-fps", args.velocity_fps)
    mach = _positive("--mach", args.mach)
    A = model.aeroelastic_matrix(q, velocity) if args.states == "wing" else model.matrices(q, velocity).A
    values = np.linalg.eigvals(A)
    values = values[np.lexsort((values.real, values.imag, np.abs(values.imag)))]
    frequency = np.sign(values.imag) * modal.frequency_hz(values)  # signed: one per member of a pair
    damping = modal.damping_ratio(values)
    payload = {
        "q_psf": q,
        "velocity_fps": velocity,
        "mach": mach,
        "states": args.states,
        "state_names": list(model.aeroelastic_states if args.states == "wing" else model.state_names),
        "eigenvalues": [[v.real, v.imag] for v in values],
        "frequency_hz": frequency,
        "damping_ratio": damping,
        "stable": bool(np.all(values.real < 0)),
    }

    def text() -> str:
        which = "aeroelastic block" if args.states == "wing" else f"{len(model.state_names)} states"
        lines = [f"eigenvalues ({which}) at {q:g} psf, {velocity:g} fps (1/s, rad/s):"]
        lines += [
            f"  {v.real:12.5g} {v.imag:+12.5g}j   {abs(fi):8.4f} Hz   zeta {zi:8.5f}"
            for v, fi, zi in zip(values, frequency, damping, strict=True)
        ]
        return "\n".join(lines)

    _emit(args, payload, text)
    return 0


def _cmd_validate(args) -> int:
    from bact_symbolic.analysis.validation import format_table, validation_rows

    rows = validation_rows(_model(args))
    failed = [row.key for row in rows if row.within_tolerance is False]
    payload = {"rows": [row.as_dict() for row in rows], "failed": failed}
    _emit(args, payload, lambda: format_table(rows))
    return 1 if failed else 0


def _cmd_plot(args) -> int:
    from pathlib import Path

    from bact_symbolic.analysis import paper

    kind = args.kind_option or args.kind
    if kind is None:
        raise InputError("which plot: give one of " + ", ".join(PLOT_KINDS) + " (or --kind)")
    if args.kind_option and args.kind and args.kind_option != args.kind:
        raise InputError(f"--kind {args.kind_option} contradicts the positional kind {args.kind}")
    velocity = _positive("--velocity-fps", args.velocity_fps)
    q = None if args.q_psf is None else _positive("--q-psf", args.q_psf)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out must be a folder, got the file {out}")
    kinds = ("vg", "rootlocus", "bode", "psd") if kind == "all" else (kind,)
    model = _model(args)
    files = []
    from bact_symbolic.analysis import plots
    from bact_symbolic.analysis.flutter import flutter_point, root_locus_data, vg_data

    flutter = flutter_point(model, velocity)
    figures = paper.FREQUENCY_RESPONSE
    for name in kinds:
        if name in ("vg", "rootlocus"):
            q_max = _positive("--q-max-psf", args.q_max_psf)
            points = 401 if args.points is None else args.points
            grid = np.linspace(0.0, q_max, _points("--points", points, 2))
            if name == "vg":
                data = vg_data(model, grid, velocity, progress=_progress(args))
                files += plots.vg_plot(data, out / "vg", flutter)
            else:
                data = root_locus_data(model, grid, velocity, progress=_progress(args))
                files += plots.root_locus_plot(data, out / "rootlocus", flutter)
        elif name == "bode":
            from bact_symbolic.analysis.frequency import frequency_response

            default_inputs = tuple(j for j in figures.inputs if j in model.surface_names) or model.surface_names[:1]
            inputs = (args.input,) if args.input else default_inputs
            args.points = 1201 if args.points is None else args.points
            f = _frequency_range(args)
            output = args.output or _preferred(model.sensor_names, figures.output)
            response = frequency_response(model, figures.q_psf if q is None else q, velocity, f, inputs, output)
            stem = "bode" if args.input is None and args.output is None else f"bode_{output}_{'_'.join(inputs)}"
            files += plots.bode_plot(response, out / stem, f_max_hz=float(f[-1]))
        else:
            from bact_symbolic.analysis.turbulence import turbulence_psd

            if q is None and flutter.kind != "flutter":
                raise InputError(f"psd: give --q-psf (no flutter point at {velocity:g} fps for the 0.9 q_f default)")
            f = np.linspace(0.0, 40.0, _points("--points", 4001 if args.points is None else args.points, 2))
            reference = _positive("--reference-speed-fps", args.reference_speed_fps)
            sensor = args.sensor or _preferred(model.sensor_names, paper.TABLE7_SENSOR)
            psd = turbulence_psd(model, 0.9 * flutter.q_psf if q is None else q, velocity, f, reference, sensor)
            files += plots.psd_plot(psd, out / ("psd" if args.sensor is None else f"psd_{sensor}"))
    payload = {"kind": list(kinds), "files": [str(path) for path in files]}
    _emit(args, payload, lambda: "\n".join(str(path) for path in files))
    return 0


def _cmd_derive(args) -> int:
    from bact_symbolic.derivation.generate import main as generate

    argv = (["--system", args.system] if args.system else []) + (["--out", args.out] if args.out else [])
    argv += ["--check"] if args.check else []
    if not args.json:
        return generate(argv)
    import contextlib
    import io

    captured = io.StringIO()
    with contextlib.redirect_stdout(captured):
        status = generate(argv)
    payload = {
        "exit_status": status,
        "check": args.check,
        "system": args.system,
        "out": args.out,
        "messages": captured.getvalue().splitlines(),
    }
    _emit(args, payload, str)
    return status


def _cmd_discrepancy(args) -> int:
    from bact_symbolic.discrepancy.report import summary
    from bact_symbolic.discrepancy.workflow import run

    model = _model(args)
    bar = None
    if _progress(args):
        from tqdm import tqdm

        bar = tqdm(desc="discrepancy", unit="fit", leave=False, file=sys.stderr)

    def progress(message: str) -> None:
        if bar is not None:
            bar.set_postfix_str(message, refresh=False)
            bar.update(1)

    try:
        result = run(args.dataset, out=args.out, model=model, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    _emit(args, result.to_json(), lambda: summary(result))
    return 0


def _cmd_effects(args) -> int:
    from bact_symbolic.discrepancy.effects import listing, listing_markdown, listing_text

    rows = listing()
    _emit(args, rows, lambda: listing_markdown(rows) if args.markdown else listing_text(rows))
    return 0


# ---------------------------------------------------------------- parser


def build_parser(module: ModuleType | None = None) -> argparse.ArgumentParser:
    """The parser, with the names (surfaces, sensors, outputs) of ``module``
    (a generated model module; default: the shipped one)."""
    from bact_symbolic.analysis import paper

    module = module or _model_module(None)
    surfaces, sensors, outputs = tuple(module.SURFACE_NAMES), tuple(module.SENSOR_NAMES), tuple(module.OUTPUT_NAMES)
    words = module.SURFACE_ABBREVIATIONS
    parser = _Parser(prog="bact", description="The BACT wind-tunnel model (Waszak, AIAA 96-3437): derive and analyse.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="command", parser_class=_Parser)

    def command(name: str, handler, help_text: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
        if name in MODEL_COMMANDS:
            p.add_argument(
                "--model",
                metavar="DIR",
                default=None,
                help="a model folder (bact derive --out, or bact discrepancy --out's model/); default: shipped model",
            )
            p.add_argument(
                "--set",
                action="append",
                metavar="NAME=VALUE",
                default=[],
                help="replace a parameter of the model (repeatable), e.g. --set C_Malpha=1.4",
            )
        p.set_defaults(handler=handler)
        return p

    def velocity(p):
        p.add_argument("--velocity-fps", type=float, default=400.0, metavar="FPS", help="speed, fps (default 400)")

    def mach(p):
        p.add_argument(
            "--mach",
            type=float,
            default=0.77,
            help="Mach number, reported only (aerodynamic data are for Mach 0.77; default 0.77)",
        )

    def q(p, required: bool = True, help_text: str = "dynamic pressure, psf"):
        p.add_argument("--q-psf", type=float, required=required, metavar="PSF", help=help_text)

    p = command("flutter", _cmd_flutter, "flutter (or divergence) onset: lowest unstable q at each speed")
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--velocity-fps",
        type=float,
        nargs="+",
        default=[400.0],
        metavar="FPS",
        help="speed(s), fps (default 400); several give the flutter boundary",
    )
    group.add_argument(
        "--velocity-range-fps",
        type=float,
        nargs=3,
        metavar=("START", "STOP", "COUNT"),
        help="flutter boundary at COUNT speeds from START to STOP fps",
    )
    mach(p)
    p.add_argument("--q-max-psf", type=float, default=1000.0, metavar="PSF", help="search up to this q (default 1000)")
    p.add_argument("--points", type=int, default=201, help="coarse-scan samples of q in [0, q-max] (default 201)")

    p = command("equilibrium", _cmd_equilibrium, "static equilibrium (Eq 19, gravity included): pitch and plunge")
    mach(p)
    q(p)
    p.add_argument("--theta-t-deg", type=float, required=True, metavar="DEG", help="turntable angle, deg")
    for surface in surfaces:
        p.add_argument(
            f"--delta-{surface}-deg",
            type=float,
            default=0.0,
            metavar="DEG",
            help=f"{words[surface]} surface position, deg (default 0)",
        )

    default_input = _preferred(surfaces, paper.FREQUENCY_RESPONSE.inputs[0])
    default_output = _preferred(sensors, paper.FREQUENCY_RESPONSE.output)
    p = command("frf", _cmd_frf, "frequency response from a surface command to an output, per degree of command")
    q(p)
    velocity(p)
    mach(p)
    p.add_argument(
        "--input", choices=surfaces, default=default_input, help=f"surface command (default {default_input})"
    )
    p.add_argument("--output", choices=outputs, default=default_output, help=f"output (default {default_output})")
    p.add_argument("--f-min-hz", type=float, default=0.0, metavar="HZ", help="lowest frequency, Hz (default 0)")
    p.add_argument("--f-max-hz", type=float, default=12.0, metavar="HZ", help="highest frequency, Hz (default 12)")
    p.add_argument("--points", type=int, default=241, help="number of frequencies (default 241)")

    default_sensor = _preferred(sensors, paper.TABLE7_SENSOR)
    p = command("rms", _cmd_rms, "RMS accelerations in tunnel turbulence (Lyapunov, Eq 24 filter)")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--q-psf", type=float, metavar="PSF", help="dynamic pressure, psf")
    group.add_argument(
        "--q-over-qf", type=float, metavar="FRACTION", help="dynamic pressure as a fraction of flutter q"
    )
    velocity(p)
    mach(p)
    p.add_argument(
        "--reference-speed-fps",
        type=float,
        default=400.0,
        metavar="FPS",
        help="turbulence reference speed: nearest Table 4 column (default 400)",
    )
    p.add_argument(
        "--sensor", choices=sensors, default=default_sensor, help=f"accelerometer for rms_g (default {default_sensor})"
    )
    p.add_argument(
        "--bandwidth-hz",
        type=float,
        default=None,
        metavar="HZ",
        help="instead: integrate the PSD with the feed-through up to this cutoff",
    )

    p = command("eig", _cmd_eig, "eigenvalues of the linear model at one condition")
    q(p)
    velocity(p)
    mach(p)
    p.add_argument(
        "--states",
        choices=("full", "wing"),
        default="full",
        help="full model, or the aeroelastic block (the wing and what couples to it); default full",
    )

    command("validate", _cmd_validate, "the paper's validation numbers next to ours")

    p = command("plot", _cmd_plot, "write a figure as PNG and PDF to --out")
    p.add_argument("kind", nargs="?", choices=PLOT_KINDS, help="which plot")
    p.add_argument("--kind", dest="kind_option", choices=PLOT_KINDS, help="which plot (instead of the positional)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    velocity(p)
    q(p, required=False, help_text="dynamic pressure, psf (bode default 125, psd default 0.9 flutter q)")
    p.add_argument("--q-max-psf", type=float, default=200.0, metavar="PSF", help="vg/rootlocus: q range (default 200)")
    p.add_argument("--input", choices=surfaces, default=None, help="bode: one surface (default: the paper's Figs 6-7)")
    p.add_argument("--output", choices=outputs, default=None, help=f"bode: output (default {default_output})")
    p.add_argument("--sensor", choices=sensors, default=None, help=f"psd: accelerometer (default {default_sensor})")
    p.add_argument(
        "--reference-speed-fps",
        type=float,
        default=400.0,
        metavar="FPS",
        help="psd: turbulence reference speed (default 400)",
    )
    p.add_argument("--f-min-hz", type=float, default=0.0, metavar="HZ", help="bode: lowest frequency (default 0)")
    p.add_argument("--f-max-hz", type=float, default=12.0, metavar="HZ", help="bode: highest frequency (default 12)")
    p.add_argument("--points", type=int, default=None, help="samples (vg 401, bode 1201, psd 4001)")

    p = command(
        "discrepancy",
        _cmd_discrepancy,
        "compare the model with measured data, name the missing effect, add it to the derivation and refit",
    )
    p.add_argument(
        "dataset", metavar="DATASET_DIR", help="measured-data folder (frf.csv, static.csv, rms.csv, flutter.csv)"
    )
    p.add_argument("--out", default=None, metavar="DIR", help="write the augmented model, plots and a summary here")

    p = command("effects", _cmd_effects, "the effects bact discrepancy can name, with their parameters")
    p.add_argument("--markdown", action="store_true", help="as a Markdown list (the README's)")

    p = command("derive", _cmd_derive, "derive the equations and generate a model folder (loads SymPy)")
    p.add_argument("--system", default=None, metavar="FILE", help="system file (default: the shipped bact-system.toml)")
    p.add_argument("--out", default=None, metavar="DIR", help="model folder to write (default: the generated/ package)")
    p.add_argument("--check", action="store_true", help="compare with the output folder instead of writing")
    return parser


def _one_line(message: str) -> str:
    return " ".join(part.strip() for part in str(message).splitlines() if part.strip())


def _model_dir_argument(argv: Sequence[str]) -> str | None:
    """The ``--model DIR`` of a command line, before the full parse (its names shape the parser)."""
    pre = _Parser(add_help=False)
    pre.add_argument("--model", default=None)
    known, _ = pre.parse_known_args(list(argv))
    return known.model


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``bact``; returns the exit status (2 for bad input)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        model_dir = _model_dir_argument(argv)
        module = _model_module(model_dir)
        args = build_parser(module).parse_args(argv)
        args.module = module if model_dir is not None else None
        return int(args.handler(args) or 0)
    except (UsageError, InputError) as error:
        print(f"bact: error: {_one_line(error)}", file=sys.stderr)
        return 2
