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
    bact sensitivity [--velocity-fps 400] | --equilibrium --q-psf 120 --theta-t-deg 4.5 [--delta-te-deg 10]
    bact export matlab --out DIR
    bact export mat --q-psf 100,125,150 --velocity-fps 400 --out FILE.mat
    bact margins --controller FILE --q-psf Q [--velocity-fps V]
    bact design lqg --q-psf Q --velocity-fps V --sensors tei,teo --surfaces te --out FILE [--weights ...]
    bact montecarlo --uncertainty FILE.toml --samples N [--seed S] | --samples-file CSV [--q-psf Q] [--workers N]
    bact effects

Every analysis takes ``--model DIR`` (a model folder: ``bact derive --out``,
or ``bact discrepancy --out``'s ``model/``) and ``--set NAME=VALUE``
(repeatable: any parameter of the model). Names — surfaces, sensors,
outputs, the per-surface ``--delta-<surface>-deg`` options — come from the
model. ``flutter``, ``eig``, ``frf``, ``rms``, ``plot`` and ``montecarlo`` take
``--controller FILE`` (close the loop). Every subcommand takes ``--json`` (results on stdout). Bad input gives
one line on stderr, ``bact: error: ...``, and exit status 2: every number is
read strictly and checked against its physical range (``ranges``) before
any work. A result that comes out non-finite is an error (exit 1), Ctrl-C
prints one line and exits 130, and ``--out`` folders are written whole or
not at all (``output``). Numeric
subcommands load numpy and scipy only: SymPy loads for ``derive``,
matplotlib for ``plot``.
"""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
import re
import shlex
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Sequence
from contextlib import suppress
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from bact_symbolic import __version__, ranges
from bact_symbolic.errors import (
    InputError,
    ModelAnswerError,
    Terminated,
    WorkerLost,
    dropped_stop,
    raise_interrupt,
    raise_terminated,
    stop_seen,
)
from bact_symbolic.finite import ResultError, require_finite
from bact_symbolic.jsonable import jsonable

if TYPE_CHECKING:
    from bact_symbolic.analysis.flutter import FlutterPoint
    from bact_symbolic.analysis.frequency import FrequencyResponse
    from bact_symbolic.model import Model

PLOT_KINDS = ("vg", "rootlocus", "bode", "psd", "all")
MACH_NOTE = "aerodynamic data are for Mach 0.77 only; the model has no Mach dependence (Mach is reported, not used)"
#: Subcommands that analyse a model (they take --model and --set).
MODEL_COMMANDS = (
    "flutter",
    "equilibrium",
    "frf",
    "rms",
    "eig",
    "plot",
    "validate",
    "discrepancy",
    "sensitivity",
    "export",
    "margins",
    "design",
    "montecarlo",
)


class UsageError(Exception):
    """An argparse error, reported in one line."""


#: A negative number in the forms ``ranges.parse_number`` reads (-10, -1., -.5, -2.5e-1), and -inf and
#: -nan, which it refuses as numbers (else argparse says "expected one argument").
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*(e[-+]?\d+)?|\.\d+(e[-+]?\d+)?|inf(inity)?|nan)$", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, allow_repeats: bool = False, **kwargs) -> None:
        # an option is spelt out: a prefix is refused, not taken for the option it starts
        # (found by review: --q ran as --q-psf, --velocity-fp as --velocity-fps)
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        self.allow_repeats = allow_repeats  # (the pre-parse of --model, whose full parse refuses a repeat)
        # a negative number in every form the number reader takes is a value, not an option (found by
        # review: argparse's own pattern took -1e1 and -1. for options, "expected one argument")
        self._negative_number_matcher = _NEGATIVE_NUMBER

    #: The model's surfaces, for the hint on a ``--delta-<surface>-deg`` of another model (set by ``build_parser``).
    surfaces: tuple[str, ...] = ()

    def error(self, message: str):
        if message.startswith("unrecognized arguments") and self.surfaces:
            # (found by review: --delta-us-deg on a model without the upper spoiler said no more)
            # only for a surface the model lacks (not for a command without these options: review)
            named = (re.fullmatch(r"--delta-(\w+)-deg(=.*)?", word) for word in message.split()[2:])
            unknown = [match for match in named if match and match.group(1) not in self.surfaces]
            if unknown:
                options = ", ".join(f"--delta-{surface}-deg" for surface in self.surfaces)
                message += f" (this model's surfaces are {', '.join(self.surfaces)}: {options})"
        raise UsageError(message)

    def parse_known_args(self, args=None, namespace=None):
        """argparse's, but an option it does not know is named before the arguments it then
        finds missing: ``bact --vers`` or ``montecarlo --uncertain X`` said only that a
        command, or one of --samples-file and --uncertainty, is required (found by review)."""
        repeated = None if self.allow_repeats else self._repeated_option(sys.argv[1:] if args is None else list(args))
        if repeated:
            raise UsageError(repeated)
        try:
            return super().parse_known_args(args, namespace)
        except UsageError as missing:
            if not str(missing).startswith(("the following arguments are required", "one of the arguments")):
                raise
            unknown = self._unknown_options(args)
            if unknown:
                raise UsageError(f"unrecognized arguments: {' '.join(unknown)}") from None
            raise

    def _repeated_option(self, args: list[str]) -> str | None:
        """The message for an option that takes a value given twice (argparse keeps the
        last: ``--controller a.toml --controller b.toml`` ran b alone, found by review), or
        None; the words after a command's name are its own parser's."""
        commands = any(isinstance(action, argparse._SubParsersAction) for action in self._actions)
        seen: set[str] = set()
        for word in args:
            if word == "--":
                break
            if not word.startswith("--"):
                if commands:
                    break
                continue
            name = word.split("=", 1)[0]
            action = self._option_string_actions.get(name)
            if action is None or action.nargs == 0 or isinstance(action, argparse._AppendAction):
                continue
            if action.dest in seen:
                return f"argument {name}: given twice; give it once"
            seen.add(action.dest)
        return None

    def _unknown_options(self, args) -> list[str]:
        """What this parser leaves over when nothing is required, if an option ('-…') is among it."""
        required = [(action, action.required) for action in self._actions]
        groups = [(group, group.required) for group in self._mutually_exclusive_groups]
        try:
            for item, _ in required + groups:
                item.required = False
            _, extras = super().parse_known_args(args, None)
        except UsageError:
            return []
        finally:
            for item, flag in required + groups:
                item.required = flag
        return extras if any(arg.startswith("-") for arg in extras) else []


# ---------------------------------------------------------------- checks


#: ``bact frf``'s default highest frequency (Hz), that of ``plot bode`` too (``PLOT_F_MAX_HZ``).
FRF_F_MAX_HZ = 12.0


def _frequency_range(args, top_hz: float | None = None) -> np.ndarray:
    """The frequencies of --f-min-hz, --f-max-hz (default ``FRF_F_MAX_HZ``, or ``top_hz`` where lower:
    a digital loop's Nyquist frequency) and --points (each in its range already)."""
    f_max = args.f_max_hz
    if f_max is None:
        f_max = FRF_F_MAX_HZ if top_hz is None else min(FRF_F_MAX_HZ, top_hz)
    return _frequencies(args.f_min_hz, f_max, args.points, "frf" if args.f_max_hz is None else None)


def _frequencies(f_min: float, f_max: float, points: int, default_for: str | None = None) -> np.ndarray:
    """``points`` frequencies (Hz) from ``f_min`` to ``f_max``, those of --f-min-hz and --f-max-hz
    (``default_for``: the plot kind whose default ``f_max`` is, where --f-max-hz was not given)."""
    if f_min >= f_max:
        top = "--f-max-hz" if default_for is None else f"--f-max-hz (default {f_max:g} for {default_for})"
        raise InputError(f"--f-min-hz must be below {top}, got {f_min:g} >= {f_max:g}")
    return np.linspace(f_min, f_max, points)


def _open_loop_growth(model, q_psf: float, velocity_fps: float) -> float:
    """The largest real part (1/s) of the plant's eigenvalues at q̄ (psf), U (fps); NaN for a non-finite model."""
    A = model.matrices(q_psf, velocity_fps).A
    return float(np.linalg.eigvals(A).real.max()) if np.all(np.isfinite(A)) else math.nan


def _marginal() -> float:
    """The growth rate (1/s) up to which a root counts as stable (the flutter analyses' ``MARGINAL_GROWTH``)."""
    from bact_symbolic.analysis.flutter_search import MARGINAL_GROWTH

    return MARGINAL_GROWTH


def _plant_note(growth: float) -> str | None:
    """The note that a frequency response is of an unstable plant (``growth``, 1/s, past the
    marginal band) or of a marginally stable one (within it, on either side of the axis: a
    marginal root rounds to either), else None."""
    if growth > _marginal():
        return (
            f"note: the open loop is unstable here (a pole at Re s = {growth:.4g} 1/s): this is G(j omega) "
            "of an unstable system, not a steady-state response a test can measure"
        )
    if growth >= -_marginal():  # (the closed loop's response refuses such a loop where it sees that pole)
        return (
            f"note: the open loop is marginally stable here (a pole at Re s = {growth:.4g} 1/s, within "
            f"{_marginal():g} 1/s of the axis): this is G(j omega) of a system whose response to a sine "
            "does not settle, not a steady-state response a test can measure"
        )
    return None


def _mass_singularity_note(model, q_psf: float, velocity_fps: float) -> str | None:
    """The note that the model is not valid at q̄ (psf), U (fps): at or past its mass
    singularity. At 0 psf a singular structural mass leaves no model at all: refused
    (ModelAnswerError naming --q-psf), before the matrices' solve fails."""
    from bact_symbolic.analysis.flutter import mass_singularity_at

    singular = mass_singularity_at(model, q_psf, velocity_fps)
    if singular is None:
        return None
    if singular == 0:  # (found by review: a singular M_s was said to be cancelled by the apparent mass)
        if q_psf == 0:
            raise _mass_refusal(singular, q_psf, velocity_fps, "--q-psf")
        return (
            f"note: the model is not valid here: at {velocity_fps:g} fps its structural mass M_s itself is "
            "singular (bact flutter reports a mass singularity at 0 psf)"
        )
    # (not "as bact flutter reports": found by review, flutter may come first)
    return (
        f"note: the model is not valid here: at {velocity_fps:g} fps its mass matrix M_s - M_a is singular at "
        f"{singular:.6g} psf (the quasi-steady apparent mass cancels the structural mass)"
    )


def refuse_past_mass_singularity(model: Model, q_psf: float, velocity_fps: float, option: str) -> None:
    """ModelAnswerError naming ``option`` where q̄ (psf) is at or past the model's mass singularity at U (fps)."""
    from bact_symbolic.analysis.flutter import mass_singularity_at

    singular = mass_singularity_at(model, q_psf, velocity_fps)
    if singular is not None:
        raise _mass_refusal(singular, q_psf, velocity_fps, option)


def _mass_refusal(singular: float, q_psf: float, velocity_fps: float, option: str) -> ModelAnswerError:
    """The refusal of q̄ (psf) at or past the mass singularity ``singular`` (psf; 0: the structural mass)."""
    from bact_symbolic.analysis.flutter import past_mass_singularity

    return ModelAnswerError(f"{option}: {past_mass_singularity(singular, q_psf, velocity_fps)}")


def _velocities(args) -> np.ndarray:
    """The speeds of --velocity-fps (one or several) or --velocity-range-fps START STOP COUNT."""
    if args.velocity_range_fps is not None:
        start, stop, count = args.velocity_range_fps
        start = ranges.SPEED_FPS.check(start, "--velocity-range-fps START")
        stop = ranges.SPEED_FPS.check(stop, "--velocity-range-fps STOP")
        count = ranges.SPEED_COUNT.check(count, "--velocity-range-fps COUNT")
        if count < 2 and stop != start:  # (one speed would silently drop STOP)
            raise InputError(
                f"--velocity-range-fps COUNT: {count} speed from {start:g} to {stop:g} fps; give 2 or more"
            )
        return np.linspace(start, stop, count)
    ranges.SPEED_COUNT.check(len(args.velocity_fps), "--velocity-fps (number of speeds)")
    return np.array(args.velocity_fps)


def set_assignment(text: str) -> tuple[str, float]:
    """``NAME=VALUE`` of ``--set``, checked (public: the montecarlo command parses its own --set with it)."""
    name, sign, value = text.partition("=")
    name = name.strip()
    if not sign or not name:
        raise InputError(f"--set expects NAME=VALUE, got {text!r}")
    return name, float(ranges.PARAMETER.check(value, f"--set {name}"))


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
    from bact_symbolic.model import check_override_names, check_positive_values, positive_parameters

    texts = list(args.set or ())
    given = {text: set_assignment(text) for text in texts}
    seen: dict[str, str] = {}
    for text in texts:  # (found by review: the last of two took effect, silently; and one given twice alike)
        name = given[text][0]
        if name in seen:
            raise InputError(f"--set {text.strip()}: {name} is set twice (also --set {seen[name].strip()})")
        seen[name] = text
    module = args.module or _model_module(args.model)
    for text, (name, value) in given.items():
        try:
            check_override_names({name: value}, module.PARAMETER_NAMES)
            check_positive_values({name: value}, positive_parameters(module))
        except InputError as error:
            raise InputError(f"--set {text.strip()}: {error}") from None
    return load_model(overrides=dict(given.values()), model_dir=args.model, module=args.module)


def _set_words(args) -> str:
    """The command line's ``--set`` options as it gave them (shell-quoted), "" without them."""
    return shlex.join(word for text in args.set or () for word in ("--set", text))


def figures_made_with(args: argparse.Namespace, controller: bool = False) -> str | None:
    """The options a figure's title does not show (``--model``, each ``--set``, and with
    ``controller`` the ``--controller`` file), as the command line gave them, for
    ``plots.footnote``; None without them."""
    parts = [shlex.join(["--model", args.model])] if args.model else []
    parts += [_set_words(args)] if args.set else []
    if controller and getattr(args, "controller", None):  # (found by review: a closed-loop figure named none)
        parts.append(shlex.join(["--controller", str(args.controller)]))
    return "made with " + " ".join(parts) if parts else None


def _made_with(args: argparse.Namespace) -> dict:
    """A JSON result's record of what its numbers are of, where the command line changed the
    model: ``model`` (the --model folder) and ``set`` (each --set, by name); empty without them."""
    record: dict[str, object] = {}
    if getattr(args, "model", None):
        record["model"] = str(args.model)
    if getattr(args, "set", None):
        record["set"] = dict(set_assignment(text) for text in args.set)
    return record


def _model_named(args) -> str:
    """The model of a command, as an error names it: ``--model DIR``, or the shipped one."""
    return f"--model {args.model}" if args.model else "the model"


def command_inputs(args: argparse.Namespace, *more: str | Path | None) -> list[Path]:
    """The files and folders a command reads (``--model``, ``--controller`` and ``more``):
    an ``--out`` that holds one of them is never replaced, not even with ``--force``."""
    given = [getattr(args, name, None) for name in ("model", "controller")] + list(more)
    return [Path(path) for path in given if path]


def _preferred(choices: Sequence[str], preferred: str) -> str:
    """The paper's default channel if the model has it, else its first."""
    return preferred if preferred in choices else choices[0]


# ---------------------------------------------------------------- output


def _emit(args, payload: dict, text: Callable[[], str]) -> None:
    require_finite(payload)
    if args.json:
        made_with = _made_with(args)
        if made_with and "made_with" not in payload:  # (found by review: a saved JSON did not say them)
            payload = payload | {"made_with": made_with}
        print(json.dumps(jsonable(payload), indent=2, allow_nan=False))
    else:
        print(text())


def flutter_line(p: FlutterPoint, mach: float) -> str:
    """One flutter point (open or closed loop) as a line of text."""
    from bact_symbolic.analysis.modes import mode_label

    where = f"{p.velocity_fps:g} fps, Mach {mach:g}"
    if p.kind == "none":
        return f"{where}: stable up to {p.q_max_psf:g} psf"
    if p.kind == "mass-singularity":
        cause = "the structural mass itself" if p.q_psf == 0 else "apparent mass"
        return f"{where}: mass matrix singular at {p.q_psf:.6g} psf ({cause}; model not valid)"
    if p.q_psf == 0:  # a closed loop the controller destabilizes wind-off
        return (
            f"{where}: unstable already at 0 psf (wind off): {p.kind}, {p.frequency_hz:.5g} Hz ({mode_label(p.mode)})"
        )
    return f"{where}: {p.kind} at {p.q_psf:.6g} psf, {p.frequency_hz:.5g} Hz ({mode_label(p.mode)})"


def file_name(text: str) -> str:
    """An argparse ``type`` for a file option: an empty name is refused (it would be read as the
    current folder, or, for ``--controller``, as no controller: the open loop, silently)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("give a file name (got an empty one)")
    return text


def search_arguments(p: argparse.ArgumentParser) -> None:
    """The flutter search's options: ``--q-max-psf`` and ``--points``."""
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


def _progress(args) -> bool:
    return not args.json and sys.stderr.isatty()


# ---------------------------------------------------------------- subcommands


def _cmd_flutter(args) -> int:
    from bact_symbolic.analysis.flutter import flutter_boundary

    if args.controller:
        from bact_symbolic.controller import commands

        return commands.flutter(args, _model(args))

    velocities = _velocities(args)
    mach = args.mach
    q_max = args.q_max_psf
    points = args.points
    model = _model(args)
    boundary = flutter_boundary(model, velocities, q_max, points, progress=_progress(args) and velocities.size > 1)
    rows = [p.as_dict() | {"mach": mach} for p in boundary.points]
    if len(rows) == 1:
        payload = rows[0] | {"note": MACH_NOTE}
    else:
        payload = {key: [row[key] for row in rows] for key in rows[0]} | {"points": rows, "note": MACH_NOTE}

    def text() -> str:
        lines = [flutter_line(p, mach) for p in boundary.points]
        return "\n".join([*lines, f"note: {MACH_NOTE}"])

    _emit(args, payload, text)
    return 0


def _cmd_equilibrium(args) -> int:
    from bact_symbolic.analysis.equilibrium import NoStaticEquilibrium, static_equilibrium

    model = _model(args)
    deflections = {j: getattr(args, f"delta_{j}_deg") for j in model.surface_names}
    try:
        result = static_equilibrium(
            model, q_psf=args.q_psf, theta_t_deg=args.theta_t_deg, deflections_deg=deflections, mach=args.mach
        )
    except NoStaticEquilibrium as error:
        raise error.for_option("--q-psf", " ".join(args.set or ()), "--theta-t-deg and --delta-*-deg") from None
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

    if args.controller:
        from bact_symbolic.controller import commands

        return commands.frf(args, _model(args))

    q = args.q_psf
    velocity = args.velocity_fps
    mach = args.mach
    f = _frequency_range(args)
    model = _model(args)
    invalid = _mass_singularity_note(model, q, velocity)
    response = frequency_response(model, q, velocity, f, args.input, args.output, rounding=True, follow_phase=True)
    magnitude, phase = response_columns(response)
    unit = response.units[args.output]
    growth = _open_loop_growth(model, q, velocity)  # (a non-finite model is refused below, by its response)
    payload = {
        "input": args.input,
        "output": args.output,
        "q_psf": q,
        "velocity_fps": velocity,
        "mach": mach,
        "unit": unit,
        "stable": None if math.isnan(growth) else growth < _marginal(),
        "frequency_hz": f,
        "magnitude": magnitude,
        "phase_deg": phase,
    }
    note = invalid or _plant_note(growth)
    if note:  # (the text's note, for a JSON reader too)
        payload["note"] = note.removeprefix("note: ")

    def text() -> str:
        output, surface = model.short_name(args.output), model.short_name(args.input)
        head = f"{output} due to {surface} command at {q:g} psf, {velocity:g} fps"
        lines = [head, *response_table(f, magnitude, phase, unit)]
        return "\n".join([*lines, note] if note else lines)

    _emit(args, payload, text)
    return 0


def response_columns(response: FrequencyResponse) -> tuple[np.ndarray, list[float | None]]:
    """A one-channel response's magnitude and phase (deg), the phase None where it is not
    defined (a zero of the response to working precision: an accelerometer at 0 Hz)."""
    # (found by review: the phase at such a zero was the nearest frequency's, 3 Hz away on a coarse grid)
    defined = response.phase_defined[:, 0, 0]
    phase = [float(p) if ok else None for p, ok in zip(response.phase_deg[:, 0, 0], defined, strict=True)]
    return response.magnitude[:, 0, 0], phase


def response_table(f: np.ndarray, magnitude: np.ndarray, phase: list[float | None], unit: str) -> list[str]:
    """The frf table's lines: frequency (Hz), magnitude, phase (deg; "-" where it is not defined)."""
    lines = [f"{'frequency_hz':>12}  {'magnitude (' + unit + ')':>18}  {'phase_deg':>10}"]
    for fi, mi, pi in zip(f, magnitude, phase, strict=True):
        lines.append(f"{fi:12.4f}  {mi:18.6g}  {'-' if pi is None else f'{pi:.2f}':>10}")
    return lines


def _cmd_rms(args) -> int:
    from bact_symbolic.analysis.turbulence import CONVENTION, FEEDTHROUGH_NOTE, READING, rms_response

    if args.controller:
        from bact_symbolic.controller import commands

        return commands.rms(args, _model(args))

    model = _model(args)
    velocity = args.velocity_fps
    reference = args.reference_speed_fps
    mach = args.mach
    q_flutter = None
    if args.q_over_qf is not None:
        from bact_symbolic.analysis.flutter import flutter_point

        fraction = args.q_over_qf
        point = flutter_point(model, velocity)
        if point.kind in ("none", "mass-singularity"):
            raise ModelAnswerError(
                f"--q-over-qf needs a flutter point; at {velocity:g} fps there is none ({point.kind})"
            )
        q_flutter = point.q_psf
        q = fraction * q_flutter
    else:
        q = args.q_psf
    bandwidth = args.bandwidth_hz
    refuse_past_mass_singularity(model, q, velocity, "--q-psf" if args.q_over_qf is None else "--q-over-qf")
    try:
        result = rms_response(model, q, velocity, reference, bandwidth_hz=bandwidth)
    except InputError as error:
        option = "--q-psf" if args.q_over_qf is None else "--q-over-qf"
        raise type(error)(f"{option}: {error}") from None
    payload = {
        "sensor": args.sensor,
        "rms_g": result[args.sensor],
        "q_psf": q,
        "q_flutter_psf": q_flutter,
        "velocity_fps": velocity,
        "reference_speed_fps": result.reference_speed_fps,
        "mach": mach,
        "all_sensors_rms_g": result.rms_g,
        "method": result.method,
        "convention": CONVENTION,
        "reading": READING,
        "feedthrough": FEEDTHROUGH_NOTE if bandwidth is None else "included, band-limited",
    }

    def text() -> str:
        lines = [
            f"RMS acceleration in turbulence at {q:.6g} psf, {velocity:g} fps "
            f"(Table 4 at {result.reference_speed_fps:g} fps):",
            *(f"  {name}: {value:.5g} g" for name, value in result.rms_g.items()),
            f"rms_g (--sensor {args.sensor}): {result[args.sensor]:.5g} g",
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
    if args.controller:
        from bact_symbolic.controller import commands

        return commands.eig(args, model)
    q = args.q_psf
    velocity = args.velocity_fps
    mach = args.mach
    note = _mass_singularity_note(model, q, velocity)
    from bact_symbolic.analysis.named_eigenvalues import plant_eigenvalues

    values, modes = plant_eigenvalues(model, q, velocity, args.states == "wing", valid=note is None)
    frequency = np.sign(values.imag) * modal.frequency_hz(values)  # signed: one per member of a pair
    damping = modal.damping_ratio(values, _marginal())
    payload = {
        "q_psf": q,
        "velocity_fps": velocity,
        "mach": mach,
        "states": args.states,
        "state_names": list(model.aeroelastic_states if args.states == "wing" else model.state_names),
        "eigenvalues": [[v.real, v.imag] for v in values],
        "modes": list(modes),
        "frequency_hz": frequency,
        "damping_ratio": damping,
        "stable": bool(np.all(values.real < _marginal())),
    }
    if note:
        payload["note"] = note.removeprefix("note: ")

    def text() -> str:
        which = "aeroelastic block" if args.states == "wing" else f"{len(model.state_names)} states"
        lines = [f"eigenvalues ({which}) at {q:g} psf, {velocity:g} fps (1/s, rad/s):"]
        lines += [
            f"  {v.real:12.5g} {v.imag:+12.5g}j   {abs(fi):8.4f} Hz   zeta {zi:8.5f}   {mode}"
            for v, fi, zi, mode in zip(values, frequency, damping, modes, strict=True)
        ]
        return "\n".join([*lines, note] if note else lines)

    _emit(args, payload, text)
    return 0


def _cmd_validate(args) -> int:
    from bact_symbolic.analysis.validation import format_table, validation_rows

    rows = validation_rows(_model(args))
    failed = [row.key for row in rows if row.within_tolerance is False]
    payload = {"rows": [row.as_dict() for row in rows], "failed": failed}
    _emit(args, payload, lambda: format_table(rows))
    return 1 if failed else 0


#: Options of ``bact plot`` that only some kinds use: destination → (option, the kinds that use it).
PLOT_OPTIONS = {
    "q_psf": ("--q-psf", ("bode", "psd")),
    "q_max_psf": ("--q-max-psf", ("vg", "rootlocus")),
    "input": ("--input", ("bode",)),
    "output": ("--output", ("bode",)),
    "sensor": ("--sensor", ("psd",)),
    "reference_speed_fps": ("--reference-speed-fps", ("psd",)),
    "f_min_hz": ("--f-min-hz", ("bode", "psd")),
    "f_max_hz": ("--f-max-hz", ("bode", "psd")),
}
#: ``bact plot`` defaults: q̄ range of vg and rootlocus (psf), samples per kind, highest frequency per kind (Hz).
PLOT_Q_MAX_PSF = 200.0
PLOT_POINTS = {"vg": 401, "rootlocus": 401, "bode": 1201, "psd": 4001}
PLOT_F_MAX_HZ = {"bode": FRF_F_MAX_HZ, "psd": 40.0}


def _plot_frequencies(args, kind: str, top_hz: float | None = None) -> np.ndarray:
    """The frequencies (Hz) of plot ``kind`` (bode or psd): --f-min-hz (default 0) to --f-max-hz (default per
    kind, or ``top_hz`` where lower: a digital loop's Nyquist frequency)."""
    f_min = 0.0 if args.f_min_hz is None else args.f_min_hz
    f_max = args.f_max_hz
    if f_max is None:
        f_max = PLOT_F_MAX_HZ[kind] if top_hz is None else min(PLOT_F_MAX_HZ[kind], top_hz)
    # (plot all: one --f-min-hz against each kind's own default top)
    return _frequencies(f_min, f_max, _plot_points(args, kind), kind if args.f_max_hz is None else None)


def _plot_points(args, kind: str) -> int:
    """--points, or the default of plot ``kind``."""
    return PLOT_POINTS[kind] if args.points is None else args.points


def _cmd_plot(args) -> int:
    from bact_symbolic.analysis import plots
    from bact_symbolic.output import final_path, output_folder

    kind = args.kind_option or args.kind
    if kind is None:
        raise InputError("which plot: give one of " + ", ".join(PLOT_KINDS) + " (or --kind)")
    if args.kind_option and args.kind and args.kind_option != args.kind:
        raise InputError(f"--kind {args.kind_option} contradicts the positional kind {args.kind}")
    kinds = ("vg", "rootlocus", "bode", "psd") if kind == "all" else (kind,)
    if args.controller and kind == "all":
        kinds = ("vg", "rootlocus", "bode")
    for dest, (option, users) in PLOT_OPTIONS.items():  # an option the figures do not use is refused
        if getattr(args, dest) is not None and not set(users) & set(kinds):
            shown = f"plot {kind}" + (" with --controller" if kind == "all" else "")
            raise InputError(f"{option} applies to plot {' and '.join(users)}, not to {shown}")
    args.q_max_psf = PLOT_Q_MAX_PSF if args.q_max_psf is None else args.q_max_psf
    for name in ("bode", "psd"):
        if name in kinds:
            _plot_frequencies(args, name)  # checked before any work
    model = _model(args)
    with output_folder(
        args.out, f"bact plot {kind}", force=args.force, keep=command_inputs(args), family="bact plot"
    ) as out:
        with plots.footnote(figures_made_with(args, controller=True)):
            files, notes = _plots(args, model, kinds, out)
        shown = [final_path(path, out, args.out) for path in files]
    payload = {"kind": list(kinds), "files": [str(path) for path in shown], "notes": notes}
    _emit(args, payload, lambda: "\n".join([*map(str, shown), *notes]))
    return 0


def _plots(args, model, kinds, out: Path) -> tuple[list[Path], list[str]]:
    """The figures of ``kinds`` (PNG and PDF) written into ``out``, and notes on them."""
    from bact_symbolic.analysis import paper, plots
    from bact_symbolic.analysis.flutter import flutter_point, root_locus_data, vg_data

    if args.controller:
        from bact_symbolic.controller import commands

        return commands.plot(args, model, kinds, out)
    velocity, q = args.velocity_fps, args.q_psf
    try:  # a marker on vg and rootlocus, and psd's default q: bode needs none
        flutter = flutter_point(model, velocity) if set(kinds) - {"bode"} else None
    except InputError:  # e.g. unstable wind-off: the figures are drawn without a flutter marker
        flutter = None
    if "psd" in kinds and q is None and (flutter is None or flutter.kind != "flutter"):
        searched = f" up to {flutter.q_max_psf:g} psf" if flutter is not None else ""
        raise ModelAnswerError(
            f"psd: give --q-psf (no flutter point{searched} at {velocity:g} fps for the 0.9 q_f default)"
        )
    if "psd" in kinds:  # (before any figure: found by review, plot all refused q = 0 after three of them)
        q_psd = 0.9 * flutter.q_psf if q is None else q
        if q_psd == 0:
            raise InputError("--q-psf: at 0 psf there are no airloads: the response to turbulence is zero")
        refuse_past_mass_singularity(model, q_psd, velocity, "--q-psf" if q is not None else "psd")
    figures = paper.FREQUENCY_RESPONSE
    files: list[Path] = []
    notes: list[str] = []
    for name in kinds:
        if name in ("vg", "rootlocus"):
            grid = np.linspace(0.0, args.q_max_psf, _plot_points(args, name))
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
            f = _plot_frequencies(args, name)
            output = args.output or _preferred(model.sensor_names, figures.output)
            q_bode = figures.q_psf if q is None else q
            # (found by review: past a mass singularity the figure blamed an unstable plant, as frf did)
            invalid = _mass_singularity_note(model, q_bode, velocity)
            response = frequency_response(model, q_bode, velocity, f, inputs, output, rounding=True, follow_phase=True)
            growth = _open_loop_growth(model, q_bode, velocity)
            note = invalid or _plant_note(growth)
            notes += [note] if note else []
            stem = "bode" if args.input is None and args.output is None else f"bode_{output}_{'_'.join(inputs)}"
            unstable = bool(growth > _marginal()) and invalid is None
            files += plots.bode_plot(
                response, out / stem, f_max_hz=float(f[-1]), f_min_hz=float(f[0]), unstable_plant=unstable
            )
        else:
            from bact_symbolic.analysis.turbulence import turbulence_psd

            f = _plot_frequencies(args, name)
            sensor = args.sensor or _preferred(model.sensor_names, paper.TABLE7_SENSOR)
            try:
                psd = turbulence_psd(model, q_psd, velocity, f, args.reference_speed_fps, sensor)
            except InputError as error:
                raise type(error)(f"{'--q-psf' if q is not None else 'psd'}: {error}") from None
            files += plots.psd_plot(psd, out / ("psd" if args.sensor is None else f"psd_{sensor}"))
    return files, notes


def _cmd_montecarlo(args) -> int:
    from contextlib import nullcontext

    from bact_symbolic.uncertainty import command

    made_with = figures_made_with(args) if args.out is not None else None  # (figures only with --out)
    if made_with:
        from bact_symbolic.analysis import plots
    with plots.footnote(made_with) if made_with else nullcontext():
        payload, text = command.run(args, _model(args))
    _emit(args, payload, text)
    return 0


def _cmd_margins(args) -> int:
    from bact_symbolic.controller import commands

    return commands.margins(args, _model(args))


def _cmd_design(args) -> int:
    from bact_symbolic.controller import commands

    return commands.design(args, _model(args))


def _cmd_derive(args) -> int:
    from bact_symbolic.derivation.generate import run as generate

    def derive() -> int:
        return generate(args.out, args.check, args.system, args.force)

    if not args.json:
        return derive()
    import contextlib
    import io

    captured = io.StringIO()
    with contextlib.redirect_stdout(captured):
        status = derive()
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
    import contextlib

    from bact_symbolic.discrepancy.report import summary
    from bact_symbolic.discrepancy.workflow import run
    from bact_symbolic.output import output_folder

    model = _model(args)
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

    from bact_symbolic.discrepancy.dataset import load_dataset
    from bact_symbolic.distributed import InProcess, executor

    writing = contextlib.nullcontext(None)
    if args.out is not None:
        inputs = command_inputs(args, args.dataset)
        writing = output_folder(args.out, "bact discrepancy", force=args.force, keep=inputs)
    dataset = load_dataset(args.dataset, model)  # (checked before a cluster is started or reached)
    try:
        with executor(args.scheduler, args.workers) as cluster, writing as out:
            mapper = map if isinstance(cluster, InProcess) else cluster.map  # the fits of each round
            result = run(dataset, out=out, model=model, progress=progress, mapper=mapper)
    finally:
        if bar is not None:
            bar.close()
    _emit(args, result.to_json(), lambda: summary(result, files=args.out is not None))
    return 0


def _cmd_sensitivity(args) -> int:
    from bact_symbolic.sensitivity_command import run

    payload, text = run(_model(args), args)
    _emit(args, payload, text)
    return 0


def _cmd_export(args) -> int:
    if args.format == "mat":
        from bact_symbolic.export.mat import MatlabNameError, is_export, write_mat
        from bact_symbolic.output import check_output_file

        keep = command_inputs(args)
        check_output_file(args.out, ".mat", command="bact export mat", earlier=is_export, force=args.force, keep=keep)

        if args.q_psf is None:
            raise InputError("--q-psf is required for `bact export mat`")
        q = [ranges.Q_PSF.check(value, "--q-psf") for value in _number_list("--q-psf", args.q_psf)]
        if args.velocity_fps is None:
            raise InputError("--velocity-fps is required for `bact export mat`")
        velocity = args.velocity_fps
        model = _model(args)
        # (found by review: written without a word where the other commands refuse the condition or note it)
        invalid = [x for x in q if _mass_singularity_note(model, x, velocity) is not None]
        try:
            write_mat(model, q, velocity, args.out, option="--out")
        except MatlabNameError as error:
            raise InputError(f"{_model_named(args)}: {error}") from None
        except ModelAnswerError as error:  # (a condition without a solution: the option that gave it)
            raise ModelAnswerError(f"--q-psf: {error}") from None
        files = [Path(args.out)]  # (as given, as export matlab and every other command print their outputs)
        payload = {"format": "mat", "files": [args.out], "q_psf": q, "velocity_fps": velocity}
        if invalid:
            payload["note"] = (
                f"the model is not valid at {', '.join(f'{x:g}' for x in invalid)} psf, {velocity:g} fps: "
                + _mass_singularity_note(model, invalid[0], velocity).removeprefix(
                    "note: the model is not valid here: "
                )
            )
    else:
        from bact_symbolic.derivation.bact import derive
        from bact_symbolic.derivation.system import load_system
        from bact_symbolic.export.matlab import export_matlab, parameter_values
        from bact_symbolic.symbolic.codegen import CodegenError

        for option, value in (("--q-psf", args.q_psf), ("--velocity-fps", args.velocity_fps)):
            if value is not None:
                raise InputError(f"{option} belongs to `bact export mat`; the MATLAB functions take the conditions")
        from bact_symbolic.output import final_path, output_folder

        model = _model(args)
        with output_folder(args.out, "bact export matlab", force=args.force, keep=command_inputs(args)) as folder:
            # the model's own system file (its augmentations included) derives it again
            derivation = derive(load_system(model.system_file), nonlinear=False)
            try:
                values = parameter_values(derivation, model.parameters)
                note = "the model's, with " + _set_words(args) if args.set else None
                written = export_matlab(derivation, values, folder, values_note=note)
            except CodegenError as error:  # a name of the model's own that MATLAB cannot take
                raise InputError(f"{_model_named(args)}: {error}") from None
            files = [final_path(path, folder, args.out) for path in written]
        payload = {"format": "matlab", "files": [str(path) for path in files]}
    notes = [f"note: {payload['note']}"] if "note" in payload else []
    _emit(args, payload, lambda: "\n".join([*(f"wrote {path}" for path in files), *notes]))
    return 0


def _number_list(option: str, texts: Sequence[str]) -> list[float]:
    """Numbers given as one or more arguments, each possibly comma-separated."""
    numbers = []
    for text in texts:
        for part in text.split(","):
            try:
                numbers.append(ranges.parse_number(part))
            except ValueError:
                raise InputError(f"{option}: {part.strip()!r} is not a number") from None
    return numbers


def _cmd_effects(args) -> int:
    from bact_symbolic.discrepancy.effects import listing, listing_markdown, listing_text

    if args.markdown and args.json:  # (found by review: --markdown was ignored)
        raise UsageError("--markdown and --json: give one (--json gives the listing as data)")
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
    parser.surfaces = surfaces
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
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

    def q_or_fraction(p):
        group = p.add_mutually_exclusive_group(required=True)
        group.add_argument("--q-psf", type=ranges.Q_PSF.argument(), metavar="PSF", help="dynamic pressure, psf")
        group.add_argument(
            "--q-over-qf",
            type=ranges.Q_OVER_QF.argument(),
            metavar="FRACTION",
            help="dynamic pressure as a fraction of the open-loop flutter q",
        )

    def controller(p, required: bool = False):
        p.add_argument(
            "--controller",
            type=file_name,
            required=required,
            default=None,
            metavar="FILE",
            help="close the loop with this controller (.toml or .mat; u = K y as written)",
        )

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
    search_arguments(p)
    controller(p)

    p = command("equilibrium", _cmd_equilibrium, "static equilibrium (Eq 19, gravity included): pitch and plunge")
    mach(p)
    q(p)
    p.add_argument(
        "--theta-t-deg", type=ranges.ANGLE_DEG.argument(), required=True, metavar="DEG", help="turntable angle, deg"
    )
    for surface in surfaces:
        p.add_argument(
            f"--delta-{surface}-deg",
            type=ranges.ANGLE_DEG.argument(),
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
    frequency = ranges.FREQUENCY_HZ.argument()
    p.add_argument("--f-min-hz", type=frequency, default=0.0, metavar="HZ", help="lowest frequency, Hz (default 0)")
    p.add_argument(
        "--f-max-hz",
        type=frequency,
        default=None,
        metavar="HZ",
        help="highest frequency, Hz (default 12, or a digital controller's Nyquist frequency where lower)",
    )
    p.add_argument("--points", type=ranges.POINTS.argument(), default=241, help="number of frequencies (default 241)")
    controller(p)

    default_sensor = _preferred(sensors, paper.TABLE7_SENSOR)
    p = command("rms", _cmd_rms, "RMS accelerations in tunnel turbulence (Lyapunov, Eq 24 filter)")
    q_or_fraction(p)
    velocity(p)
    mach(p)
    p.add_argument(
        "--reference-speed-fps",
        type=ranges.SPEED_FPS.argument(),
        default=None,
        metavar="FPS",
        help="turbulence: the Table 4 column nearest this speed (default: nearest --velocity-fps)",
    )
    p.add_argument(
        "--sensor", choices=sensors, default=default_sensor, help=f"accelerometer for rms_g (default {default_sensor})"
    )
    p.add_argument(
        "--bandwidth-hz",
        type=ranges.FREQUENCY_HZ.positive.argument(),
        default=None,
        metavar="HZ",
        help="instead: integrate the PSD with the feed-through up to this cutoff",
    )
    controller(p)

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
    controller(p)

    command("validate", _cmd_validate, "the paper's validation numbers next to ours")

    p = command("plot", _cmd_plot, "write a figure as PNG and PDF to --out")
    p.add_argument(
        "kind", nargs="?", choices=PLOT_KINDS, help="which plot (all: every kind; with --controller, all but psd)"
    )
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
        default=None,
        metavar="PSF",
        help="vg, rootlocus: q range (default 200)",
    )
    p.add_argument("--input", choices=surfaces, default=None, help="bode: one surface (default: the paper's Figs 6-7)")
    p.add_argument("--output", choices=outputs, default=None, help=f"bode: output (default {default_output})")
    p.add_argument("--sensor", choices=sensors, default=None, help=f"psd: accelerometer (default {default_sensor})")
    p.add_argument(
        "--reference-speed-fps",
        type=ranges.SPEED_FPS.argument(),
        default=None,
        metavar="FPS",
        help="psd: the turbulence's Table 4 column nearest this speed (default: nearest --velocity-fps)",
    )
    p.add_argument(
        "--f-min-hz", type=frequency, default=None, metavar="HZ", help="bode, psd: lowest frequency (default 0)"
    )
    p.add_argument(
        "--f-max-hz",
        type=frequency,
        default=None,
        metavar="HZ",
        help="bode, psd: highest frequency (default: bode 12, psd 40)",
    )
    p.add_argument(
        "--points",
        type=ranges.POINTS.argument(),
        default=None,
        help="samples (default: " + ", ".join(f"{kind} {n}" for kind, n in PLOT_POINTS.items()) + ")",
    )
    controller(p)

    p = command(
        "montecarlo",
        _cmd_montecarlo,
        "flutter under parameter uncertainty: one flutter point per sample (closed loop with --controller)",
    )
    from bact_symbolic.uncertainty.command import add_arguments as montecarlo_arguments

    montecarlo_arguments(p)

    p = command("margins", _cmd_margins, "stability margins of a closed loop: loop at a time and multivariable")
    controller(p, required=True)
    q_or_fraction(p)  # (as rms: found by review)
    velocity(p)

    p = command("design", _cmd_design, "design a flutter-suppression controller and write it as a controller file")
    p.add_argument("method", choices=("lqg",), help="design method: lqg (python-control)")
    q(p, help_text="design dynamic pressure, psf")
    velocity(p)
    p.add_argument(
        "--sensors", required=True, metavar="NAMES", help="plant outputs the controller reads, comma-separated"
    )
    p.add_argument("--surfaces", required=True, metavar="NAMES", help="surfaces it drives, comma-separated")
    p.add_argument(
        "--out", required=True, metavar="FILE", help="controller file to write (.toml, or .mat for MATLAB and Octave)"
    )
    p.add_argument(
        "--force", action="store_true", help="replace an existing --out that is not an earlier design's file"
    )
    p.add_argument(
        "--weights",
        default=None,
        metavar="NAME=VALUE,...",
        help="LQG weights, default " + _lqg_weights_text(),
    )

    p = command(
        "discrepancy",
        _cmd_discrepancy,
        "compare the model with measured data, name the missing effect, add it to the derivation and refit",
    )
    p.add_argument(
        "dataset", metavar="DATASET_DIR", help="measured-data folder (frf.csv, static.csv, rms.csv, flutter.csv)"
    )
    p.epilog = f"The measured-data format (files, columns, units, keys, refusals):\n  {_data_format_page()}"
    p.formatter_class = argparse.RawDescriptionHelpFormatter  # the path whole: help wraps at hyphens
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="write the augmented model, plots and a summary here (whole or not at all)",
    )
    p.add_argument(
        "--force", action="store_true", help="replace a non-empty --out that is not an earlier discrepancy output"
    )
    from bact_symbolic.distributed import add_arguments as executor_arguments

    executor_arguments(p)  # the fits of each selection round on a Dask cluster

    p = command(
        "sensitivity",
        _cmd_sensitivity,
        "exact sensitivities of the flutter point (or, with --equilibrium, the static pitch) to every parameter",
    )
    from bact_symbolic.sensitivity_command import add_arguments as sensitivity_arguments

    sensitivity_arguments(p, surfaces)

    p = command("export", _cmd_export, "MATLAB/Octave functions of the model (matlab) or its state space (mat)")
    p.add_argument(
        "format",
        choices=("matlab", "mat"),
        help="matlab: functions generated from the derivation into the folder --out (loads SymPy); "
        "mat: A, B, C, D at the conditions, names and parameters into the .mat file --out",
    )
    p.add_argument("--out", required=True, metavar="PATH", help="output folder (matlab) or .mat file (mat)")
    p.add_argument(
        "--q-psf",
        nargs="+",
        default=None,
        metavar="LIST",
        help="mat (required): dynamic pressures, psf, e.g. 100,125,150",
    )
    p.add_argument(
        "--velocity-fps",
        type=ranges.SPEED_FPS.argument(),
        default=None,
        metavar="FPS",
        help="mat (required): speed, fps",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace an existing --out (matlab: a non-empty folder; mat: a file) that is not an earlier export",
    )

    p = command("effects", _cmd_effects, "the effects bact discrepancy can name, with their parameters")
    p.add_argument("--markdown", action="store_true", help="as a Markdown list (the README's)")

    p = command("derive", _cmd_derive, "derive the equations and generate a model folder (loads SymPy)")
    p.add_argument(
        "--system",
        type=file_name,
        default=None,
        metavar="FILE",
        help="system file (default: the shipped bact-system.toml)",
    )
    p.add_argument("--out", default=None, metavar="DIR", help="model folder to write (default: the generated/ package)")
    p.add_argument("--check", action="store_true", help="compare with the output folder instead of writing")
    p.add_argument(
        "--force", action="store_true", help="replace a non-empty --out that is not an earlier derive output"
    )
    return parser


def _data_format_page() -> str:
    """Where the measured-data format is documented: docs/measured-data.md, and its installed copy."""
    import importlib.util

    spec = importlib.util.find_spec("bact_symbolic.docs")
    if spec is None or not spec.submodule_search_locations:
        return "docs/measured-data.md"
    return str(Path(next(iter(spec.submodule_search_locations))) / "measured-data.md")


def _lqg_weights_text() -> str:
    from bact_symbolic.controller.design import LqgWeights

    return ",".join(f"{name}={value:g}" for name, value in LqgWeights().as_dict().items())


def _one_line(message: str) -> str:
    return " ".join(part.strip() for part in str(message).splitlines() if part.strip())


def _model_dir_argument(argv: Sequence[str]) -> str | None:
    """The ``--model DIR`` of a command line, before the full parse (its names shape the parser);
    None for a command that takes no model (the full parse refuses its --model), and an
    empty name refused (it would be read as the current folder)."""
    pre = _Parser(add_help=False, allow_repeats=True)
    pre.add_argument("command", nargs="?")
    pre.add_argument("--model", default=None)
    known, _ = pre.parse_known_args(list(argv))
    if known.command not in MODEL_COMMANDS or known.model is None:
        return None  # (the full parse names a --model where it is not an option: found by review)
    words = list(argv)[: list(argv).index("--")] if "--" in argv else list(argv)
    if sum(word == "--model" or word.startswith("--model=") for word in words) > 1:
        raise UsageError("argument --model: given twice; give it once")  # (before either folder is read)
    if not known.model.strip():
        raise UsageError("argument --model: give a folder name (got an empty one)")
    return known.model


#: Write errors of the output itself (a closed pipe, a full or failing disk), reported in one line.
_OUTPUT_ERRORS = {errno.EPIPE, errno.ENOSPC, errno.EIO, errno.EDQUOT, errno.EFBIG}


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``bact``; returns the exit status (2 for bad input). Callable in a
    program of one's own: it installs no signal handler (``program`` does)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    return _main(argv)


def program() -> int:
    """The ``bact`` program (its console script and ``python -m bact_symbolic``):
    ``main`` with SIGTERM raised as ``Terminated``, so that a ``kill`` cleans
    up as a Ctrl-C does (main thread, where SIGTERM has its default action),
    and SIGINT as ``KeyboardInterrupt``; both remembered (``errors.raise_interrupt``):
    one that Python dropped (in a weakref callback) still ends it, with 130 or 143,
    and without a traceback."""
    if threading.current_thread() is threading.main_thread():
        if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
            signal.signal(signal.SIGTERM, raise_terminated)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            signal.signal(signal.SIGINT, raise_interrupt)
        previous = sys.unraisablehook

        def unraisable(info) -> None:  # (a dropped stop: ended below, not printed as a traceback)
            if not isinstance(info.exc_value, (KeyboardInterrupt, Terminated)):
                previous(info)

        sys.unraisablehook = unraisable
    status = main()
    dropped = dropped_stop()
    if dropped is not None:
        stop_seen()
        interrupted = isinstance(dropped, KeyboardInterrupt)
        print(f"bact: {'interrupted' if interrupted else 'terminated'}", file=sys.stderr)
        return 130 if interrupted else 143
    return status


def _refuse_option_before_command(argv: Sequence[str]) -> None:
    """An option of a command given before it (``bact --model DIR flutter``) is named as such: argparse
    took its value for the command ("invalid choice: 'DIR'", found by review). Checked first, on the
    shipped model's parser (a command line that begins with its command costs nothing)."""
    if not argv or not argv[0].startswith("-") or argv[0].split("=")[0] in ("-h", "--help", "--version"):
        return
    parser = build_parser(None)
    commands = next(a.choices for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    option = argv[0].split("=")[0]
    if not any(option in sub._option_string_actions for sub in commands.values()):
        return  # (no command's option: argparse names it as unrecognized)
    command = next((word for word in argv if word in commands), "COMMAND")
    raise UsageError(f"argument {option}: an option of a command goes after it (bact {command} {option} ...)")


def _values_given(model_dir: str | None, assigned: str) -> str:
    """Where the run's parameter values come from when the user gave them: a model folder's
    parameter file, where it is not the shipped model's (edited, or of another system file: found
    by review, an omega_te of 1e-300 there was a traceback where the same --set was one line), and
    the --set values; '' for the shipped model's own values (a fault then keeps its traceback)."""
    given = [f"--model {model_dir} (its parameters.toml)"] if _own_parameters(model_dir) else []
    return " with ".join([*given, *([f"--set {assigned}"] if assigned else [])])


def _own_parameters(model_dir: str | None) -> bool:
    """Whether a model folder's parameter file differs from the shipped model's (its content)."""
    from bact_symbolic.model_folder import PARAMETER_FILE, content_digest, default_model_dir

    if model_dir is None:
        return False
    try:
        theirs = (Path(model_dir) / PARAMETER_FILE).read_bytes()
        shipped = (default_model_dir() / PARAMETER_FILE).read_bytes()
    except OSError:
        return True
    return content_digest(theirs) != content_digest(shipped)


def _main(argv: list[str]) -> int:
    assigned, model_dir = "", None
    try:
        _refuse_option_before_command(argv)
        model_dir = _model_dir_argument(argv)
        module = _model_module(model_dir)
        args = build_parser(module).parse_args(argv)
        args.module = module if model_dir is not None else None
        assigned = " ".join(getattr(args, "set", None) or ())
        with warnings.catch_warnings():
            # numpy's overflow and division warnings: what they warn of is caught
            # as a non-finite result (``require_finite``) and reported in one line
            warnings.simplefilter("ignore", RuntimeWarning)
            return int(args.handler(args) or 0)
    except (UsageError, InputError) as error:
        with_set = f"; with --set {assigned}" if isinstance(error, ModelAnswerError) and assigned else ""
        print(f"bact: error: {_one_line(error)}{with_set}", file=sys.stderr)
        return 2
    except np.linalg.LinAlgError as error:
        # in-range inputs at which a matrix of the model is singular (e.g. the apparent
        # mass cancelling the structural mass at very low speed): the condition has no answer
        where = f"with --set {assigned} " if assigned else ""
        print(f"bact: error: the model has no solution {where}at this condition ({_one_line(error)})", file=sys.stderr)
        return 2
    except WorkerLost as error:
        print(f"bact: error: {error}", file=sys.stderr)
        return 1
    except MemoryError:
        # a request larger than the machine (``--samples 100000000`` holds about 50 GB of results)
        print("bact: error: out of memory: ask for less (fewer --samples, points or speeds)", file=sys.stderr)
        return 1
    except OSError as error:
        if error.errno not in _OUTPUT_ERRORS:
            raise
        # stdout closed early (``| head``) or a full disk: nothing more can be written there
        with suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        if error.errno != errno.EPIPE:
            print(f"bact: error: cannot write the output ({error.strerror})", file=sys.stderr)
        return 1
    except (ValueError, IndexError, ArithmeticError, TypeError) as error:
        values = _values_given(model_dir, assigned)
        if not values:
            raise  # with the shipped model's own values this is a fault: keep its traceback
        # parameter values the analyses cannot work with (zero gains, frequencies, lengths)
        message = f"the model has no answer with these values ({type(error).__name__}: {_one_line(error)})"
        print(f"bact: error: {values}: {message}", file=sys.stderr)
        return 2
    except ResultError as error:
        values = _values_given(model_dir, assigned)
        if values:  # the user's parameter values gave the model no finite answer: the input's fault
            message = f"the model has no finite answer with these values ({error.field} came out NaN or infinite)"
            print(f"bact: error: {values}: {message}", file=sys.stderr)
            return 2
        print(f"bact: error: {_one_line(error)}", file=sys.stderr)
        return 1
    except (KeyboardInterrupt, Terminated) as stop:
        stop_seen()
        what = "interrupted" if isinstance(stop, KeyboardInterrupt) else "terminated"
        # an argument: the output that was put in place whole before the stop was raised
        written = f"{stop.args[0]} was written whole" if stop.args else "nothing written"
        print(f"bact: {what}; {written}", file=sys.stderr)
        return 130 if isinstance(stop, KeyboardInterrupt) else 143
