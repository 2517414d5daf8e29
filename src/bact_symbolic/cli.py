"""The ``bact`` command line: derive the model, and run its analyses.

    bact flutter [--velocity-fps 400] [--json]
    bact equilibrium --q-psf 120 --theta-t-deg 4.5 [--delta-te-deg 0] ...
    bact frf --q-psf 125 --input te --output tei [--f-min-hz 0 --f-max-hz 12 --points 241]
    bact rms --q-psf 136 [--sensor tei] [--reference-speed-fps 400]
    bact eig --q-psf 125
    bact validate
    bact plot vg|rootlocus|bode|psd|all --out DIR
    bact derive [--out DIR] [--check]
    bact discrepancy DATASET_DIR [--out DIR]

Every subcommand takes ``--json`` (results on stdout). Bad input gives one
line on stderr, ``bact: error: ...``, and exit status 2: every number is
read strictly and checked against its physical range (``ranges``) before
any work. A result that comes out non-finite is an error (exit 1), Ctrl-C
prints one line and exits 130, and ``--out`` folders are written whole or
not at all (``output``). Numeric
subcommands load numpy and scipy only: SymPy loads for ``derive``,
matplotlib for ``plot``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from bact_symbolic import __version__, ranges
from bact_symbolic.errors import InputError
from bact_symbolic.finite import ResultError, require_finite
from bact_symbolic.jsonable import jsonable
from bact_symbolic.parameters import ParameterError

SURFACES = ("te", "us", "ls")
OUTPUTS = ("lei", "leo", "tei", "teo", "pitch", "plunge")
SENSORS = ("lei", "leo", "tei", "teo")
PLOT_KINDS = ("vg", "rootlocus", "bode", "psd", "all")
MACH_NOTE = "aerodynamic data are for Mach 0.77 only; the model has no Mach dependence (Mach is reported, not used)"


class UsageError(Exception):
    """An argparse error, reported in one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        raise UsageError(message)


# ---------------------------------------------------------------- checks


def _frequency_range(args) -> np.ndarray:
    f_min, f_max = args.f_min_hz, args.f_max_hz
    if f_min >= f_max:
        raise InputError(f"--f-min-hz must be below --f-max-hz, got {f_min:g} >= {f_max:g}")
    return np.linspace(f_min, f_max, args.points)


# ---------------------------------------------------------------- output


def _emit(args, payload: dict, text: Callable[[], str]) -> None:
    require_finite(payload)
    if args.json:
        print(json.dumps(jsonable(payload), indent=2, allow_nan=False))
    else:
        print(text())


def _progress(args) -> bool:
    return not args.json and sys.stderr.isatty()


def _model():
    from bact_symbolic import load_model

    return load_model()


# ---------------------------------------------------------------- subcommands


def _cmd_flutter(args) -> int:
    from bact_symbolic.analysis.flutter import flutter_boundary

    if args.velocity_range_fps is not None:
        start, stop, count = args.velocity_range_fps
        start = ranges.SPEED_FPS.check(start, "--velocity-range-fps START")
        stop = ranges.SPEED_FPS.check(stop, "--velocity-range-fps STOP")
        velocities = np.linspace(start, stop, ranges.SPEED_COUNT.check(count, "--velocity-range-fps COUNT"))
    else:
        ranges.SPEED_COUNT.check(len(args.velocity_fps), "--velocity-fps (number of speeds)")
        velocities = np.array(args.velocity_fps)
    mach, q_max, points = args.mach, args.q_max_psf, args.points
    boundary = flutter_boundary(_model(), velocities, q_max, points, progress=_progress(args) and velocities.size > 1)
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

    result = static_equilibrium(
        _model(),
        q_psf=args.q_psf,
        theta_t_deg=args.theta_t_deg,
        delta_te_deg=args.delta_te_deg,
        delta_us_deg=args.delta_us_deg,
        delta_ls_deg=args.delta_ls_deg,
        mach=args.mach,
    )
    payload = result.as_dict()

    def text() -> str:
        return "\n".join(
            [
                f"Mach {result.mach:g}, q {result.q_psf:g} psf, theta_T {result.theta_t_deg:g} deg, "
                f"TE {result.delta_te_deg:g}, US {result.delta_us_deg:g}, LS {result.delta_ls_deg:g} deg",
                f"pitch (theta_T + theta_0): {result.pitch_deg:.4f} deg",
                f"elastic pitch theta_0: {result.theta_elastic_deg:.4f} deg",
                f"plunge h_0: {result.plunge_ft:.5f} ft (positive down)",
                f"note: {result.note}",
            ]
        )

    _emit(args, payload, text)
    return 0


def _cmd_frf(args) -> int:
    from bact_symbolic.analysis.frequency import frequency_response

    q, velocity, mach = args.q_psf, args.velocity_fps, args.mach
    f = _frequency_range(args)
    response = frequency_response(_model(), q, velocity, f, args.input, args.output)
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

    model = _model()
    velocity, reference, mach = args.velocity_fps, args.reference_speed_fps, args.mach
    q_flutter = None
    if args.q_over_qf is not None:
        from bact_symbolic.analysis.flutter import flutter_point

        fraction = args.q_over_qf
        point = flutter_point(model, velocity)
        if point.kind in ("none", "mass-singularity"):
            raise InputError(f"--q-over-qf needs a flutter point; at {velocity:g} fps there is none ({point.kind})")
        q_flutter = point.q_psf
        q = fraction * q_flutter
    else:
        q = args.q_psf
    bandwidth = args.bandwidth_hz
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
    model = _model()
    q, velocity, mach = args.q_psf, args.velocity_fps, args.mach
    A = model.first_order(q, velocity)["A"] if args.states == "wing" else model.matrices(q, velocity).A
    values = np.linalg.eigvals(A)
    values = values[np.lexsort((values.real, values.imag, np.abs(values.imag)))]
    magnitude = np.abs(values)
    frequency = values.imag / (2 * np.pi)
    damping = np.divide(-values.real, magnitude, out=np.ones_like(magnitude), where=magnitude > 0)
    payload = {
        "q_psf": q,
        "velocity_fps": velocity,
        "mach": mach,
        "states": args.states,
        "eigenvalues": [[v.real, v.imag] for v in values],
        "frequency_hz": frequency,
        "damping_ratio": damping,
        "stable": bool(np.all(values.real < 0)),
    }

    def text() -> str:
        lines = [f"eigenvalues ({args.states} model) at {q:g} psf, {velocity:g} fps (1/s, rad/s):"]
        lines += [
            f"  {v.real:12.5g} {v.imag:+12.5g}j   {abs(fi):8.4f} Hz   zeta {zi:8.5f}"
            for v, fi, zi in zip(values, frequency, damping, strict=True)
        ]
        return "\n".join(lines)

    _emit(args, payload, text)
    return 0


def _cmd_validate(args) -> int:
    from bact_symbolic.analysis.validation import format_table, validation_rows

    rows = validation_rows(_model())
    failed = [row.key for row in rows if row.within_tolerance is False]
    payload = {"rows": [row.as_dict() for row in rows], "failed": failed}
    _emit(args, payload, lambda: format_table(rows))
    return 1 if failed else 0


def _cmd_plot(args) -> int:
    from bact_symbolic.output import final_path, output_folder

    kind = args.kind_option or args.kind
    if kind is None:
        raise InputError("which plot: give one of " + ", ".join(PLOT_KINDS) + " (or --kind)")
    if args.kind_option and args.kind and args.kind_option != args.kind:
        raise InputError(f"--kind {args.kind_option} contradicts the positional kind {args.kind}")
    if kind in ("bode", "all"):
        args.points = 1201 if args.points is None else args.points
        _frequency_range(args)  # checked before any work
    velocity, q = args.velocity_fps, args.q_psf
    kinds = ("vg", "rootlocus", "bode", "psd") if kind == "all" else (kind,)
    with output_folder(args.out, f"bact plot {kind}", force=args.force) as out:
        files = _plots(args, kinds, velocity, q, out)
        shown = [final_path(path, out, args.out) for path in files]
    payload = {"kind": list(kinds), "files": [str(path) for path in shown]}
    _emit(args, payload, lambda: "\n".join(str(path) for path in shown))
    return 0


def _plots(args, kinds, velocity: float, q: float | None, out) -> list:
    from bact_symbolic.analysis import plots
    from bact_symbolic.analysis.flutter import flutter_point, root_locus_data, vg_data

    model = _model()
    files = []
    flutter = flutter_point(model, velocity)
    if "psd" in kinds and q is None and flutter.kind != "flutter":
        raise InputError(f"psd: give --q-psf (no flutter point at {velocity:g} fps for the 0.9 q_f default)")
    for name in kinds:
        if name in ("vg", "rootlocus"):
            grid = np.linspace(0.0, args.q_max_psf, 401 if args.points is None else args.points)
            if name == "vg":
                data = vg_data(model, grid, velocity, progress=_progress(args))
                files += plots.vg_plot(data, out / "vg", flutter)
            else:
                data = root_locus_data(model, grid, velocity, progress=_progress(args))
                files += plots.root_locus_plot(data, out / "rootlocus", flutter)
        elif name == "bode":
            from bact_symbolic.analysis.frequency import frequency_response

            inputs = (args.input,) if args.input else ("te", "us")
            f = _frequency_range(args)
            output = args.output or "tei"
            response = frequency_response(model, 125.0 if q is None else q, velocity, f, inputs, output)
            stem = "bode" if args.input is None and args.output is None else f"bode_{output}_{'_'.join(inputs)}"
            files += plots.bode_plot(response, out / stem, f_max_hz=float(f[-1]))
        else:
            from bact_symbolic.analysis.turbulence import turbulence_psd

            f = np.linspace(0.0, 40.0, 4001 if args.points is None else args.points)
            reference = args.reference_speed_fps
            psd = turbulence_psd(model, 0.9 * flutter.q_psf if q is None else q, velocity, f, reference, args.sensor)
            files += plots.psd_plot(psd, out / ("psd" if args.sensor == "tei" else f"psd_{args.sensor}"))
    return files


def _cmd_derive(args) -> int:
    from bact_symbolic.derivation.generate import run as generate

    if not args.json:
        return generate(args.out, args.check)
    import contextlib
    import io

    captured = io.StringIO()
    with contextlib.redirect_stdout(captured):
        status = generate(args.out, args.check)
    payload = {
        "exit_status": status,
        "check": args.check,
        "out": args.out,
        "messages": captured.getvalue().splitlines(),
    }
    _emit(args, payload, str)
    return status


def _cmd_discrepancy(args) -> int:
    import contextlib
    from pathlib import Path

    from bact_symbolic.discrepancy.report import summary
    from bact_symbolic.discrepancy.workflow import run
    from bact_symbolic.output import output_folder

    bar = None
    if _progress(args):
        from tqdm import tqdm

        bar = tqdm(desc="discrepancy", unit="fit", leave=False, file=sys.stderr)

    def progress(message: str, total: int | None = None) -> None:
        if bar is None:
            return
        if total is not None:
            bar.total = total
            bar.refresh()
        else:
            bar.set_postfix_str(message, refresh=False)
            bar.update(1)

    writing = contextlib.nullcontext(None)
    if args.out is not None:
        writing = output_folder(args.out, "bact discrepancy", force=args.force, keep=[Path(args.dataset)])
    try:
        with writing as out:
            result = run(args.dataset, out=out, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    _emit(args, result.to_json(), lambda: summary(result))
    return 0


# ---------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="bact", description="The BACT wind-tunnel model (Waszak, AIAA 96-3437): derive and analyse.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="command", parser_class=_Parser)

    def command(name: str, handler, help_text: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
        p.set_defaults(handler=handler)
        return p

    def velocity(p):
        p.add_argument(
            "--velocity-fps",
            type=ranges.SPEED_FPS.argument(),
            default=400.0,
            metavar="FPS",
            help="speed, fps (default 400)",
        )

    def mach(p):
        p.add_argument(
            "--mach",
            type=ranges.MACH.argument(),
            default=0.77,
            help="Mach number, reported only (aerodynamic data are for Mach 0.77; default 0.77)",
        )

    def q(p, required: bool = True, help_text: str = "dynamic pressure, psf"):
        p.add_argument("--q-psf", type=ranges.Q_PSF.argument(), required=required, metavar="PSF", help=help_text)

    p = command("flutter", _cmd_flutter, "flutter (or divergence) onset: lowest unstable q at each speed")
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--velocity-fps",
        type=ranges.SPEED_FPS.argument(),
        nargs="+",
        default=[400.0],
        metavar="FPS",
        help="speed(s), fps (default 400); several give the flutter boundary",
    )
    group.add_argument(
        "--velocity-range-fps",
        nargs=3,
        metavar=("START", "STOP", "COUNT"),
        help="flutter boundary at COUNT speeds from START to STOP fps",
    )
    mach(p)
    p.add_argument(
        "--q-max-psf",
        type=ranges.Q_PSF.positive.argument(),
        default=1000.0,
        metavar="PSF",
        help="search up to this q (default 1000)",
    )
    p.add_argument(
        "--points",
        type=ranges.POINTS.argument(),
        default=201,
        help="coarse-scan samples of q in [0, q-max] (default 201)",
    )

    p = command("equilibrium", _cmd_equilibrium, "static equilibrium (Eq 19, gravity included): pitch and plunge")
    mach(p)
    q(p)
    p.add_argument(
        "--theta-t-deg", type=ranges.ANGLE_DEG.argument(), required=True, metavar="DEG", help="turntable angle, deg"
    )
    for surface in SURFACES:
        p.add_argument(
            f"--delta-{surface}-deg",
            type=ranges.ANGLE_DEG.argument(),
            default=0.0,
            metavar="DEG",
            help=f"{surface.upper()} surface position, deg (default 0)",
        )

    p = command("frf", _cmd_frf, "frequency response from a surface command to an output, per degree of command")
    q(p)
    velocity(p)
    mach(p)
    p.add_argument("--input", choices=SURFACES, default="te", help="surface command (default te)")
    p.add_argument("--output", choices=OUTPUTS, default="tei", help="output (default tei)")
    frequency = ranges.FREQUENCY_HZ.argument()
    p.add_argument("--f-min-hz", type=frequency, default=0.0, metavar="HZ", help="lowest frequency, Hz (default 0)")
    p.add_argument("--f-max-hz", type=frequency, default=12.0, metavar="HZ", help="highest frequency, Hz (default 12)")
    p.add_argument("--points", type=ranges.POINTS.argument(), default=241, help="number of frequencies (default 241)")

    p = command("rms", _cmd_rms, "RMS accelerations in tunnel turbulence (Lyapunov, Eq 24 filter)")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--q-psf", type=ranges.Q_PSF.argument(), metavar="PSF", help="dynamic pressure, psf")
    group.add_argument(
        "--q-over-qf",
        type=ranges.Q_OVER_QF.argument(),
        metavar="FRACTION",
        help="dynamic pressure as a fraction of flutter q",
    )
    velocity(p)
    mach(p)
    p.add_argument(
        "--reference-speed-fps",
        type=ranges.SPEED_FPS.argument(),
        default=400.0,
        metavar="FPS",
        help="turbulence reference speed: nearest Table 4 column (default 400)",
    )
    p.add_argument("--sensor", choices=SENSORS, default="tei", help="accelerometer for rms_g (default tei)")
    p.add_argument(
        "--bandwidth-hz",
        type=ranges.FREQUENCY_HZ.positive.argument(),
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
        help="full model (12 states) or the wing alone (Eq 22, 4 states); default full",
    )

    command("validate", _cmd_validate, "the paper's validation numbers next to ours")

    p = command("plot", _cmd_plot, "write a figure as PNG and PDF to --out")
    p.add_argument("kind", nargs="?", choices=PLOT_KINDS, help="which plot")
    p.add_argument("--kind", dest="kind_option", choices=PLOT_KINDS, help="which plot (instead of the positional)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (written whole, or not at all)")
    p.add_argument(
        "--force", action="store_true", help="replace a non-empty --out that is not an earlier plot of this kind"
    )
    velocity(p)
    q(p, required=False, help_text="dynamic pressure, psf (bode default 125, psd default 0.9 flutter q)")
    p.add_argument(
        "--q-max-psf",
        type=ranges.Q_PSF.positive.argument(),
        default=200.0,
        metavar="PSF",
        help="vg/rootlocus: q range (default 200)",
    )
    p.add_argument("--input", choices=SURFACES, default=None, help="bode: one surface (default te and us)")
    p.add_argument("--output", choices=OUTPUTS, default=None, help="bode: output (default tei)")
    p.add_argument("--sensor", choices=SENSORS, default="tei", help="psd: accelerometer (default tei)")
    p.add_argument(
        "--reference-speed-fps",
        type=ranges.SPEED_FPS.argument(),
        default=400.0,
        metavar="FPS",
        help="psd: turbulence reference speed (default 400)",
    )
    p.add_argument("--f-min-hz", type=frequency, default=0.0, metavar="HZ", help="bode: lowest frequency (default 0)")
    p.add_argument(
        "--f-max-hz", type=frequency, default=12.0, metavar="HZ", help="bode: highest frequency (default 12)"
    )
    p.add_argument(
        "--points", type=ranges.POINTS.argument(), default=None, help="samples (vg 401, bode 1201, psd 4001)"
    )

    p = command(
        "discrepancy",
        _cmd_discrepancy,
        "compare the model with measured data, name the missing effect, add it to the derivation and refit",
    )
    p.epilog = f"The measured-data format (files, columns, units, keys, refusals): {_data_format_page()}"
    p.add_argument(
        "dataset", metavar="DATASET_DIR", help="measured-data folder (frf.csv, static.csv, rms.csv, flutter.csv)"
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="write the augmented model, plots and a summary here (whole or not at all)",
    )
    p.add_argument(
        "--force", action="store_true", help="replace a non-empty --out that is not an earlier discrepancy output"
    )

    p = command("derive", _cmd_derive, "derive the equations and generate the numeric model (loads SymPy)")
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="output folder (default: generated/ of the source checkout; an installed package needs --out)",
    )
    p.add_argument("--check", action="store_true", help="compare with the output folder instead of writing")
    return parser


def _data_format_page() -> str:
    """Where the measured-data format is documented: docs/measured-data.md, and its installed copy."""
    import importlib.util

    spec = importlib.util.find_spec("bact_symbolic.docs")
    if spec is None or not spec.submodule_search_locations:
        return "docs/measured-data.md"
    return str(Path(next(iter(spec.submodule_search_locations))) / "measured-data.md")


def _one_line(message: str) -> str:
    return " ".join(part.strip() for part in str(message).splitlines() if part.strip())


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``bact``; returns the exit status (2 for bad input)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.handler(args) or 0)
    except (UsageError, InputError, ParameterError) as error:
        print(f"bact: error: {_one_line(error)}", file=sys.stderr)
        return 2
    except np.linalg.LinAlgError as error:
        # in-range inputs at which a matrix of the model is singular (e.g. the apparent
        # mass cancelling the structural mass at very low speed): the condition has no answer
        print(f"bact: error: the model has no solution at this condition ({_one_line(error)})", file=sys.stderr)
        return 2
    except ResultError as error:
        print(f"bact: error: {_one_line(error)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("bact: interrupted; nothing written", file=sys.stderr)
        return 130
