"""The command-line side of flutter suppression: what ``bact flutter``, ``eig``,
``frf``, ``rms`` and ``plot`` do with ``--controller FILE``, and the
subcommands ``bact margins`` and ``bact design lqg``.

Each function takes the parsed arguments and the model and returns the exit
status; ``bact_symbolic.cli`` holds the parser and calls them, so the
option checks and the output (``--json``) are the rest of the command
line's.
"""

from __future__ import annotations

import math
import shlex
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bact_symbolic.analysis import modal
from bact_symbolic.controller.file import Controller, load_controller
from bact_symbolic.errors import InputError, ModelAnswerError

if TYPE_CHECKING:
    import argparse

    from bact_symbolic.analysis.flutter import FlutterPoint
    from bact_symbolic.controller.design import DesignEvaluation, LqgDesign
    from bact_symbolic.controller.margins import Margins
    from bact_symbolic.controller.response import ClosedLoopRms
    from bact_symbolic.model import Model


def _cli():
    from bact_symbolic import cli

    return cli


def _printable(text: object) -> str:
    """A recorded text as one line: as it is, or quoted with escapes where it holds a line break or the like."""
    text = str(text)
    return text if text.isprintable() else repr(text)


def controller_from(args: argparse.Namespace, model: Model) -> Controller:
    """The ``--controller`` file, checked against the model; a design of ``bact design lqg``
    whose record says it was made on another model than this run's (``model_identity``: its
    generated code and parameter values) is noted on stderr (found by review: it ran without a
    word). A --set that differs is the robustness question, and is not noted; a file without the
    record (written before it was kept) is taken as it is."""
    controller = load_controller(args.controller, model)
    record = controller.design.get("made_with") if controller.design.get("generator") == "bact design lqg" else None
    if isinstance(record, Mapping) and "identity" in record and record["identity"] != model_identity(model):
        on = f"the model folder {_printable(record['model'])}" if record.get("model") else "the shipped model"
        now = f"the model folder {_printable(_resolved_model(args))}" if args.model else "the shipped model"
        if on == now:  # (found by review: "designed on the shipped model; this run is on the shipped model")
            on, now = f"{on} as it was then", "it as it is now (its generated code or parameter values changed since)"
        print(f"bact: note: {controller.source} was designed on {on}; this run is on {now}", file=sys.stderr)
    return controller


def _resolved_model(args: argparse.Namespace) -> str:
    return str(Path(args.model).expanduser().resolve())


def model_identity(model: Model) -> str:
    """What a design was made on, as a digest of the model's generated code and its parameter file's
    values (before any --set): a folder that ``bact derive --out`` wrote of the shipped system is the
    shipped model, wherever it lies."""
    import hashlib

    from bact_symbolic import model_folder
    from bact_symbolic.parameters import default_parameter_file, load_parameters

    if model.folder is None:
        path = default_parameter_file()
    else:
        path = model.folder / model_folder.read_manifest(model.folder)["parameter_file"]
    digest = hashlib.sha256(Path(model.module.__file__).read_bytes())
    digest.update(repr(sorted(load_parameters(path).values.items())).encode())
    return digest.hexdigest()[:16]


def made_with(args: argparse.Namespace, model: Model) -> dict:
    """A design's record of what it was made with: the command line's (``cli._made_with``: the
    model folder, here resolved, and the ``--set`` values) and the model's identity (``model_identity``)."""
    record = _cli()._made_with(args)
    if "model" in record:
        record["model"] = _resolved_model(args)
    record["identity"] = model_identity(model)
    return record


# ---------------------------------------------------------------- flutter, eig


def flutter(args: argparse.Namespace, model: Model) -> int:
    """``bact flutter --controller FILE``: the closed-loop flutter point (boundary over speed)."""
    from bact_symbolic.controller.flutter import (
        closed_loop_flutter_boundary,
        closed_loop_stable_ranges,
        plant_mass_singularity,
    )

    cli = _cli()
    controller = controller_from(args, model)
    velocities = cli._velocities(args)
    mach = args.mach
    q_max = args.q_max_psf
    points = args.points
    progress = cli._progress(args) and velocities.size > 1
    boundary = closed_loop_flutter_boundary(model, controller, velocities, q_max, points, progress=progress)
    ranges = [closed_loop_stable_ranges(model, controller, p, points) for p in boundary.points]
    singular = [plant_mass_singularity(model, controller, p, points) for p in boundary.points]
    rows = [
        p.as_dict() | {"mach": mach, "stable_ranges_psf": [list(r) for r in stable], "mass_singularity_psf": end}
        for p, stable, end in zip(boundary.points, ranges, singular, strict=True)
    ]
    if len(rows) == 1:
        payload = rows[0] | {"note": cli.MACH_NOTE}
    else:
        payload = {key: [row[key] for row in rows] for key in rows[0]} | {"points": rows, "note": cli.MACH_NOTE}

    def text() -> str:
        lines = [f"closed loop with {controller.source}{_digital_note(controller)}:"]
        for p, stable, end in zip(boundary.points, ranges, singular, strict=True):
            lines += [cli.flutter_line(p, mach), *stable_range_lines(p, stable, end)]
        return "\n".join([*lines, f"note: {cli.MACH_NOTE}"])

    cli._emit(args, payload, text)
    return 0


def stable_range_lines(
    point: FlutterPoint, ranges: Sequence[tuple[float, float]], singular_psf: float | None = None
) -> list[str]:
    """The stable ranges of q̄ besides the one up to the flutter point, as text (none if there are none);
    a range that ends at the plant's mass singularity ``singular_psf`` says so (found by review: it read
    as the loop turning unstable there)."""
    later = [r for r in ranges if r[0] > 0]
    again = "again " if point.q_psf > 0 else ""
    lines = []
    for low, high in later:
        end = f"{high:.6g} psf"
        if singular_psf is not None and high >= singular_psf * (1 - 1e-5):
            end = f"the apparent-mass singularity at {singular_psf:.6g} psf (the model is not valid past it)"
        elif high >= point.q_max_psf * (1 - 1e-6):
            end = f"the end of the range, {point.q_max_psf:g} psf"
        lines.append(f"  stable {again}from {low:.6g} to {end}")
    return lines


#: What the response of a digital loop is (``frf --controller`` with ``dt > 0``).
DIGITAL_RESPONSE = (
    "a digital loop's response is that of the sampled system, dt {dt:g} s: the command held over each "
    "sample, the output read at the samples, at z = exp(j omega dt), up to the Nyquist frequency"
)


def _digital_note(controller: Controller) -> str:
    if not controller.digital:
        return ""
    d = controller.delay_samples
    return f" (digital, dt {controller.dt:g} s, delay {d} sample{'' if d == 1 else 's'})"


def eig(args: argparse.Namespace, model: Model) -> int:
    """``bact eig --controller FILE``: every closed-loop eigenvalue."""
    from bact_symbolic.controller.flutter import closed_loop_eigenvalues

    cli = _cli()
    if args.states != "full":
        raise InputError("--states wing is the open-loop wing alone: with --controller the closed loop is full")
    controller = controller_from(args, model)
    q = args.q_psf
    velocity = args.velocity_fps
    mach = args.mach
    note = cli._mass_singularity_note(model, q, velocity)
    # each eigenvalue as its block's, with its name (past the mass singularity names mean nothing: note only)
    result = closed_loop_eigenvalues(model, controller, q, velocity, names=not note)
    modes = result.modes or ("-",) * result.s.size
    values = result.s
    # a pole at z = 0 (a delay state nothing feeds back into) has no s = ln(z)/dt: its rounding
    # (|z| ~ 1e-18) gave a made-up s at the Nyquist frequency (found by review), and s_plane's floor
    # on |z| an s of ln(1e-300)/dt in JSON: there its real part is null (-inf), its z and frequency 0
    at_zero = np.zeros(values.size, dtype=bool) if result.at_zero is None else result.at_zero
    boundary = result.on_boundary  # (damping 0; a Jordan chain's members, split by rounding past the band, too)
    with np.errstate(invalid="ignore"):
        damping = np.where(boundary, 0.0, np.where(at_zero | ~np.isfinite(values), 1.0, modal.damping_ratio(values)))
    payload = {
        "q_psf": q,
        "velocity_fps": velocity,
        "mach": mach,
        "states": "closed loop",
        "controller": controller.source,
        "sample_period_s": controller.dt if controller.digital else None,
        "eigenvalues": [[None, 0.0] if zero else [v.real, v.imag] for v, zero in zip(values, at_zero, strict=True)],
        "modes": list(modes),
        "z": None
        if result.z is None
        else [[0.0, 0.0] if zero else [v.real, v.imag] for v, zero in zip(result.z, at_zero, strict=True)],
        "frequency_hz": np.where(at_zero, 0.0, values.imag / (2 * np.pi)),
        "damping_ratio": damping,
        "stable": result.stable,
        # poles within the marginal band of the boundary (an exact integrator's): stable to the analyses
        "marginal_poles": int(np.count_nonzero(boundary)),
    }
    if note:
        payload["note"] = note.removeprefix("note: ")

    def text() -> str:
        lines = [f"closed-loop eigenvalues with {controller.source} at {q:g} psf, {velocity:g} fps (1/s, rad/s):"]
        if controller.digital:
            lines[0] = lines[0].removesuffix("):") + f"; s = ln(z)/dt, dt {controller.dt:g} s):"
        lines += [
            f"  {'-inf':>12s} {'':13s}   z = 0 (gone in one sample)   {mode}"
            if zero
            else f"  {v.real:12.5g} {v.imag:+12.5g}j   {abs(v.imag) / (2 * np.pi):8.4f} Hz   zeta {zi:8.5f}   {mode}"
            for v, zi, mode, zero in zip(values, damping, modes, at_zero, strict=True)
        ]
        verdict = "stable" if result.stable else "UNSTABLE"
        marginal = payload["marginal_poles"]
        if result.stable and marginal:
            verdict += (
                f", with {marginal} pole{'s' if marginal > 1 else ''} on the boundary (within {cli._marginal():g} 1/s "
                "of it, or a multiple pole there split by rounding, such as an exact integrator's or a chain of "
                "them: frf and rms refuse a response that sees it)"
            )
        lines.append(verdict)
        return "\n".join([*lines, note] if note else lines)

    cli._emit(args, payload, text)
    return 0


# ---------------------------------------------------------------- frf, rms


def frf(args: argparse.Namespace, model: Model) -> int:
    """``bact frf --controller FILE``: the closed-loop response from a surface command to an output."""
    from bact_symbolic.controller.response import UnstableLoop, closed_loop_frequency_response

    cli = _cli()
    controller = controller_from(args, model)
    q = args.q_psf
    velocity = args.velocity_fps
    mach = args.mach
    # (found by review: the default 12 Hz was refused, as past the Nyquist frequency, with a 50 ms controller)
    f = cli._frequency_range(args, 0.5 / controller.dt if controller.digital else None)
    cli.refuse_past_mass_singularity(model, q, velocity, "--q-psf")  # (the plant's fault, not the loop's)
    try:
        f_max_option = "--f-max-hz" if args.f_max_hz is not None else f"--f-max-hz (default {f[-1]:g})"
        response = closed_loop_frequency_response(
            model, controller, q, velocity, f, args.input, args.output, f_max_option, rounding=True, follow_phase=True
        )
    except UnstableLoop as error:  # the condition's fault, as for rms
        raise ModelAnswerError(f"--q-psf: {error}") from None
    magnitude, phase = cli.response_columns(response)
    unit = response.units[args.output]
    driven = model.command_input(args.input) in controller.outputs
    payload = {
        "input": args.input,
        "output": args.output,
        "q_psf": q,
        "velocity_fps": velocity,
        "mach": mach,
        "unit": unit,
        "controller": controller.source,
        "sample_period_s": controller.dt if controller.digital else None,
        "input_driven_by_controller": driven,
        "frequency_hz": f,
        "magnitude": magnitude,
        "phase_deg": phase,
    }

    def text() -> str:
        extra = " (added to the controller's command)" if driven else ""
        output, surface = model.short_name(args.output), model.short_name(args.input)
        head = f"closed loop with {controller.source}: {output} due to {surface} command{extra}"
        lines = [f"{head} at {q:g} psf, {velocity:g} fps", *cli.response_table(f, magnitude, phase, unit)]
        if controller.digital:  # (found by review: only the code said what a digital loop's response is)
            lines.append(f"note: {DIGITAL_RESPONSE.format(dt=controller.dt)}")
        return "\n".join(lines)

    cli._emit(args, payload, text)
    return 0


def rms(args: argparse.Namespace, model: Model) -> int:
    """``bact rms --controller FILE``: closed-loop RMS of sensors, commands and surfaces in turbulence."""
    from bact_symbolic.analysis.turbulence import READING
    from bact_symbolic.controller.response import UnstableLoop, closed_loop_rms

    cli = _cli()
    controller = controller_from(args, model)
    velocity = args.velocity_fps
    reference = args.reference_speed_fps
    mach = args.mach
    if args.bandwidth_hz is not None:
        raise InputError("--bandwidth-hz is for the open loop: with --controller the RMS is by the Lyapunov equation")
    q, q_flutter, option = _condition(args, model, velocity)
    try:
        result = closed_loop_rms(model, controller, q, velocity, reference)
    except UnstableLoop as error:  # the condition's fault; a refused controller names its file itself
        raise ModelAnswerError(f"{option}: {error}") from None
    payload = {
        "sensor": args.sensor,
        "rms_g": result[args.sensor],
        "q_psf": q,
        "q_flutter_open_loop_psf": q_flutter,
        "velocity_fps": velocity,
        "reference_speed_fps": result.reference_speed_fps,
        "mach": mach,
        "controller": controller.source,
        "sample_period_s": controller.dt if controller.digital else None,
        "rms": result.rms,
        "units": result.units,
        "method": result.method,
        "convention": result.convention,
        "reading": READING,
    }

    def text() -> str:
        lines = [
            f"closed-loop RMS in turbulence with {controller.source} at {q:.6g} psf, {velocity:g} fps "
            f"(Table 4 at {result.reference_speed_fps:g} fps):"
        ]
        lines += [f"  {line}" for line in rms_lines(result)]
        lines.append(f"rms_g (--sensor {args.sensor}): {result[args.sensor]:.5g} g")
        return "\n".join([*lines, f"method: {result.method}", f"convention: {result.convention}"])

    cli._emit(args, payload, text)
    return 0


def rms_lines(result: ClosedLoopRms) -> list[str]:
    """One line per output: its RMS in its unit (and deg, deg/s for angles)."""
    lines = []
    for name, value in result.rms.items():
        unit = result.units[name]
        if unit in ("rad", "rad/s"):
            lines.append(f"{name}: {value:.5g} {unit} ({math.degrees(value):.4g} {unit.replace('rad', 'deg')})")
        else:
            lines.append(f"{name}: {value:.5g} {unit}")
    return lines


def _condition(args: argparse.Namespace, model: Model, velocity: float) -> tuple[float, float | None, str]:
    """The q̄ (psf) of ``--q-psf`` or ``--q-over-qf`` (times the open-loop flutter q̄, also
    returned, else None) and the option that gave it; refused past the mass singularity (the
    plant's fault, not the loop's)."""
    q_flutter = None
    if args.q_over_qf is not None:
        q_flutter = _open_loop_flutter_q(model, velocity, "--q-over-qf")
        q = args.q_over_qf * q_flutter
    else:
        q = args.q_psf
    option = "--q-psf" if args.q_over_qf is None else "--q-over-qf"
    _cli().refuse_past_mass_singularity(model, q, velocity, option)
    return q, q_flutter, option


def _open_loop_flutter_q(model, velocity: float, option: str) -> float:
    """The open-loop flutter q̄ (psf) at U (fps); InputError naming ``option`` if there is none."""
    from bact_symbolic.analysis.flutter import flutter_point

    point = flutter_point(model, velocity)
    if point.kind in ("none", "mass-singularity"):
        raise InputError(f"{option} needs an open-loop flutter point; at {velocity:g} fps there is none ({point.kind})")
    return point.q_psf


# ---------------------------------------------------------------- plot


def plot(args: argparse.Namespace, model: Model, kinds: Sequence[str], out: Path) -> tuple[list[Path], list[str]]:
    """``bact plot vg|rootlocus|bode --controller FILE``: the closed-loop
    figures; returns the files and notes on them (none). The closed-loop
    response of bode is computed first: a loop unstable at --q-psf is refused
    before the other figures' work."""
    from bact_symbolic.analysis import plots
    from bact_symbolic.controller import plots as loop_plots
    from bact_symbolic.controller.flutter import (
        closed_loop_flutter_point,
        closed_loop_root_locus,
        closed_loop_vg_data,
    )

    cli = _cli()
    controller = controller_from(args, model)
    velocity = args.velocity_fps
    if "psd" in kinds:
        raise InputError("plot psd is the open-loop turbulence PSD: with --controller use vg, rootlocus or bode")
    response = _closed_loop_bode(args, model, controller) if "bode" in kinds else None
    files = []
    flutter = closed_loop_flutter_point(model, controller, velocity)
    for name in kinds:
        if name in ("vg", "rootlocus"):
            grid = np.linspace(0.0, args.q_max_psf, cli._plot_points(args, name))
            if name == "vg":
                data = closed_loop_vg_data(model, controller, grid, velocity, progress=cli._progress(args))
                files += plots.vg_plot(data, out / "vg-closed-loop", flutter, closed_loop=True)
            else:
                from bact_symbolic.analysis.flutter import flutter_point, root_locus_data

                closed = closed_loop_root_locus(model, controller, grid, velocity, progress=cli._progress(args))
                opened = root_locus_data(model, grid, velocity)
                figure = loop_plots.root_locus_comparison_figure(
                    opened, closed, flutter_point(model, velocity), flutter
                )
                files += plots.save(figure, out / "rootlocus-closed-loop")
        else:
            f = response.frequency_hz
            files += plots.bode_plot(
                response, out / "bode-closed-loop", f_max_hz=float(f[-1]), f_min_hz=float(f[0]), closed_loop=True
            )
    return files, []


def _closed_loop_bode(args, model, controller):
    """The closed-loop frequency response of ``bact plot bode --controller``;
    a loop unstable at --q-psf (or its default) is refused naming the option."""
    from bact_symbolic.analysis import paper
    from bact_symbolic.controller.response import UnstableLoop, closed_loop_frequency_response, default_inputs

    cli = _cli()
    figures = paper.FREQUENCY_RESPONSE
    q = figures.q_psf if args.q_psf is None else args.q_psf
    inputs = (args.input,) if args.input else default_inputs(model, controller)
    f = cli._plot_frequencies(args, "bode", 0.5 / controller.dt if controller.digital else None)
    output = args.output or cli._preferred(model.sensor_names, figures.output)
    f_max_option = "--f-max-hz" if args.f_max_hz is not None else f"--f-max-hz (default {f[-1]:g} for bode)"
    option = "--q-psf" if args.q_psf is not None else f"--q-psf (default {q:g} for bode)"
    cli.refuse_past_mass_singularity(model, q, args.velocity_fps, option)  # (the plant's fault, not the loop's)
    try:
        return closed_loop_frequency_response(
            model, controller, q, args.velocity_fps, f, inputs, output, f_max_option, rounding=True, follow_phase=True
        )
    except UnstableLoop as error:
        raise ModelAnswerError(f"{option}: {error}") from None


# ---------------------------------------------------------------- margins, design


def margins(args: argparse.Namespace, model: Model) -> int:
    """``bact margins --controller FILE --q-psf Q``: loop-at-a-time and multivariable margins."""
    from bact_symbolic.controller.margins import margins as compute

    cli = _cli()
    controller = controller_from(args, model)
    velocity = args.velocity_fps
    q, q_flutter, _ = _condition(args, model, velocity)
    result = compute(model, controller, q, velocity)
    payload = result.as_dict()
    if q_flutter is not None:
        payload["q_flutter_psf"] = q_flutter
    note = open_loops_note(model, controller, velocity)
    if note:
        payload["note"] = note

    def text() -> str:
        return "\n".join([*margin_lines(result), *([f"note: {note}"] if note else [])])

    cli._emit(args, payload, text)
    return 0


def open_loops_note(model: Model, controller: Controller, velocity_fps: float) -> str:
    """Why some loops the margins list are open ("" if none): commands that reach none of the
    signals the controller reads (``blind_commands``), and commands the controller never moves (its
    rows of C and D zero: found by review, their "none .. none" margins went unexplained)."""
    unread = blind_commands(model, controller, velocity_fps)
    silent = [
        name
        for k, name in enumerate(controller.outputs)
        if name not in unread and not np.any(controller.C[k]) and not np.any(controller.D[k])
    ]
    notes = [_blind_note(unread, controller)] if unread else []
    if silent:
        many = len(silent) > 1
        notes.append(
            f"the controller never moves {', '.join(silent)} (zero rows of C and D): "
            f"{'those loops are' if many else 'that loop is'} open, and {'their' if many else 'its'} margins "
            "are those of no feedback"
        )
    return "; ".join(notes)


def blind_commands(model: Model, controller: Controller, velocity_fps: float) -> list[str]:
    """The commands the controller drives that reach none of the outputs it reads, at any q̄ (their
    loops are open: a surface without aerodynamic or inertial coupling, as the BACT lower spoiler,
    whose Tables 1-5 data are zero), from the plant's nonzero pattern at q̄ = 0 and 1 psf."""
    from bact_symbolic.analysis.reach import reached_mask

    plant = model.matrices(np.array([0.0, 1.0]), velocity_fps)  # (reached_mask takes the pattern of the batch)
    rows = [model.output_names.index(name) for name in controller.inputs]
    blind = []
    for command in controller.outputs:
        column = model.input_names.index(command)
        reached = np.flatnonzero(reached_mask(plant.A, plant.B, [column]))
        if not (np.any(plant.C[:, rows][..., reached]) or np.any(plant.D[:, rows, column])):
            blind.append(command)
    return blind


def _blind_note(commands: list[str], controller: Controller) -> str:
    many = len(commands) > 1
    return (
        f"{', '.join(commands)} reach{'' if many else 'es'} none of the signals the controller reads "
        f"({', '.join(controller.inputs)}) at any dynamic pressure: {'those loops are' if many else 'that loop is'} "
        f"open, and {'their' if many else 'its'} margins are those of no feedback"
    )


def margin_lines(result: Margins) -> list[str]:
    """The margins as text."""

    def factor(x):
        return "none" if x is None else f"{x:.4g} ({20 * math.log10(x):+.2f} dB)" if x > 0 else "0"

    head = f"margins at {result.q_psf:g} psf, {result.velocity_fps:g} fps with {result.controller}"
    lines = [head + ("" if result.stable else ": the closed loop is UNSTABLE")]

    def phase(x):
        return "none" if x is None else f"{x:.2f} deg"

    for loop in result.loops:
        lines.append(
            f"  {loop.loop}: gain {factor(loop.gain_margin_lower)} .. {factor(loop.gain_margin_upper)}, "
            f"phase lag {phase(loop.phase_margin_deg)} (lead {phase(loop.phase_lead_margin_deg)}), "
            f"disk {loop.disk_margin:.4g}"
        )
    low, high = result.disk_gain_range
    top = "inf" if not math.isfinite(high) else f"{high:.4g}"
    lines.append(
        f"  all loops at once: disk margin {result.disk_margin:.4g} "
        f"(gains {low:.4g} .. {top} with phases +-{result.disk_phase_deg:.2f} deg)"
    )
    if result.stable:
        if any(
            None in (loop.gain_margin_lower, loop.gain_margin_upper, loop.phase_margin_deg, loop.phase_lead_margin_deg)
            for loop in result.loops
        ):
            lines.append(
                f"  (none: stable for every factor on that side, from 0 to {result.gain_limit:g}, "
                "or every phase lag or lead up to 180 deg)"
            )
    else:
        lines.append("  (unstable as it is: these factors bound no stable range)")
    return lines


def design(args: argparse.Namespace, model: Model) -> int:
    """``bact design lqg``: design, write the controller file, print its evaluation."""
    from bact_symbolic.controller.design import design_lqg, evaluate_design, parse_weights
    from bact_symbolic.controller.file import WRITTEN_SUFFIXES, write_controller
    from bact_symbolic.output import check_output_file

    cli = _cli()
    q = args.q_psf
    velocity = args.velocity_fps
    weights = parse_weights(args.weights)
    # the controller is written as TOML or a MAT-file; checked before the design
    check_output_file(
        args.out,
        WRITTEN_SUFFIXES,
        command="bact design lqg",
        earlier=_designed,
        force=args.force,
        keep=cli.command_inputs(args),
    )
    out = Path(args.out)
    sensors = _list("--sensors", args.sensors)
    surfaces = _list("--surfaces", args.surfaces)
    for option, names, valid in (
        ("--sensors", sensors, model.output_names),
        ("--surfaces", surfaces, model.surface_names),
    ):
        unknown = [name for name in names if name not in valid]
        if unknown:  # (named by the option: found by review)
            raise InputError(f"{option}: unknown name {unknown[0]!r}: choose from {', '.join(valid)}")
    # (found by review: refused only after the design, as "no open-loop flutter point", naming no option)
    cli.refuse_past_mass_singularity(model, q, velocity, "--q-psf")
    result = design_lqg(
        model, q, velocity, sensors, surfaces, weights, source=str(out), made_with=made_with(args, model)
    )
    evaluation = evaluate_design(model, result)
    command = " ".join(["bact design lqg", *_argv(args)])
    write_controller(result.controller, out, comments=design_comments(result, command), option="--out")
    q_f = evaluation.q_flutter_open_loop_psf
    payload = {
        "out": str(out),
        "q_psf": q,
        "velocity_fps": velocity,
        "sensors": list(sensors),
        "surfaces": list(surfaces),
        "weights": weights.as_dict(),
        "order": result.controller.order,
        "margins": evaluation.margins.as_dict(),
        "closed_loop_flutter": evaluation.flutter.as_dict(),
        "open_loop_flutter_q_psf": q_f,
        "rms": [
            {"q_over_qf": fraction, "q_psf": fraction * q_f}
            | (
                {"unstable": True}
                if r is None
                else {"no_answer": r}
                if isinstance(r, str)
                else {"rms": r.rms, "units": r.units}
            )
            for fraction, r in evaluation.rms.items()
        ],
    }
    from bact_symbolic.controller.flutter import closed_loop_stable_ranges, plant_mass_singularity

    ranges = closed_loop_stable_ranges(model, result.controller, evaluation.flutter)
    singular = plant_mass_singularity(model, result.controller, evaluation.flutter)
    payload["closed_loop_stable_ranges_psf"] = [list(r) for r in ranges]
    payload["mass_singularity_psf"] = singular  # (where the ranges end, as flutter --controller gives it)
    note = open_loops_note(model, result.controller, velocity)
    if note:  # (found by review: margins said so, design did not)
        payload["note"] = note
    cli._emit(
        args,
        payload,
        lambda: "\n".join(
            [*design_lines(model, result, evaluation, out, ranges, singular), *([f"note: {note}"] if note else [])]
        ),
    )
    return 0


def design_lines(
    model: Model,
    result: LqgDesign,
    evaluation: DesignEvaluation,
    out: Path,
    ranges: Sequence = (),
    singular_psf: float | None = None,
) -> list[str]:
    """What ``bact design`` prints: the file, the weights, margins, closed-loop flutter (and the
    loop's ``ranges`` of stability beyond it, ``closed_loop_stable_ranges``, which end at the
    plant's mass singularity ``singular_psf``), RMS."""
    from bact_symbolic.analysis.modes import mode_label
    from bact_symbolic.controller.loop import surface_states

    controller, point, q_f = result.controller, evaluation.flutter, evaluation.q_flutter_open_loop_psf
    lines = [
        f"wrote {out}: LQG controller of order {controller.order}, "
        f"designed at {result.q_psf:g} psf, {result.velocity_fps:g} fps",
        "weights: " + ", ".join(f"{k}={v:g}" for k, v in result.weights.as_dict().items()),
        *margin_lines(evaluation.margins),
    ]
    if point.kind in ("flutter", "divergence") and point.q_psf == 0:
        lines.append(
            f"closed loop unstable already at 0 psf (wind off): {point.kind}, {point.frequency_hz:.4g} Hz "
            f"({mode_label(point.mode)})"
        )
    elif point.kind in ("flutter", "divergence"):
        lines.append(
            f"closed-loop {point.kind} at {point.q_psf:.6g} psf, {point.frequency_hz:.4g} Hz "
            f"({point.q_psf / q_f:.3g} of the open-loop {q_f:.5g} psf)"
        )
    else:
        lines.append(f"closed loop: {point.kind} up to {point.q_max_psf:g} psf")
    lines += stable_range_lines(point, ranges, singular_psf)
    motion = [name for surface in result.surfaces for name in surface_states(model).get(surface, ())]
    for fraction, r in evaluation.rms.items():
        where = f"{fraction:g} q_f = {fraction * q_f:.5g} psf"
        if r is None or isinstance(r, str):
            lines.append(f"RMS in turbulence at {where}: {'the closed loop is unstable' if r is None else r}")
            continue
        values = [f"{name} {math.degrees(r.rms[name]):.4g} {r.units[name].replace('rad', 'deg')}" for name in motion]
        lines.append(f"RMS in turbulence at {where}: " + ", ".join(values))
    return lines


def _list(option: str, text: str) -> tuple[str, ...]:
    names = tuple(part.strip() for part in text.split(","))
    if not any(names):
        raise InputError(f"{option}: give a comma-separated list of names")
    if not all(names):  # (found by review: "tei," was taken as "tei")
        raise InputError(f"{option}: an empty name in {text!r} (a comma too many?)")
    twice = next((name for k, name in enumerate(names) if name in names[:k]), None)
    if twice is not None:  # (found by review: the refusal did not name the option)
        raise InputError(f"{option}: {twice} is given twice")
    return names


def _argv(args) -> list[str]:
    """The design's options as a shell would take them again (values quoted where they need it)."""
    quote = shlex.quote
    parts = [f"--q-psf {args.q_psf:g}", f"--velocity-fps {args.velocity_fps:g}"]
    parts += [f"--sensors {quote(args.sensors)}", f"--surfaces {quote(args.surfaces)}"]
    if args.weights:
        parts.append(f"--weights {quote(args.weights)}")
    if getattr(args, "model", None):  # the design model, when it is not the shipped one
        parts.append(f"--model {quote(str(args.model))}")
    parts += [f"--set {quote(assignment)}" for assignment in getattr(args, "set", None) or ()]
    return parts


#: The first line of a designed controller file: this, the command, then "`.".
DESIGN_TITLE = "LQG flutter-suppression controller written by `"


def _designed(path: Path) -> bool:
    """Whether the file is an earlier output of ``bact design lqg``, as written (a TOML file's first
    line and its header's digest of the rest, a MAT-file's ``design.generator`` and ``design.digest``)."""
    if path.suffix.lower() == ".mat":
        from bact_symbolic.controller.file import written_by

        return written_by(path, "bact design lqg")
    from bact_symbolic.controller.file import unedited

    text = path.read_text(encoding="utf-8")
    # (an earlier output edited since is the user's: found by review, a changed D was replaced silently)
    return text.startswith(f"# {DESIGN_TITLE}bact design lqg") and unedited(text)


def design_comments(result: LqgDesign, command: str) -> list[str]:
    """The header of a designed controller file (``command`` begins with ``bact design lqg``)."""
    weights = ", ".join(f"{k} = {v:g}" for k, v in result.weights.as_dict().items())
    return [
        f"{DESIGN_TITLE}{command}`.",
        f"Designed at {result.q_psf:g} psf, {result.velocity_fps:g} fps; reads {', '.join(result.sensors)} (g),",
        f"drives {', '.join(result.controller.outputs)} (rad); u = K y exactly as written (no implied minus sign).",
        f"Weights: {weights}.",
        "Its state estimates the design model's states (listed under [design]).",
        "",
    ]
