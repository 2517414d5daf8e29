"""``bact sensitivity``: exact flutter (or, with ``--equilibrium``, static
pitch) sensitivities to every parameter, as JSON or a ranked table.

    bact sensitivity [--velocity-fps 400] [--q-max-psf 1000] [--json]
    bact sensitivity --equilibrium --q-psf 120 --theta-t-deg 4.5 [--delta-te-deg 10 ...] [--json]

The command line adds the options (``add_arguments``) and calls ``run``
with the model it loaded; the per-surface options are those of the
generated model.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from bact_symbolic import ranges
from bact_symbolic.errors import InputError
from bact_symbolic.model import check_condition, check_scalar

if TYPE_CHECKING:  # the analysis loads on use: building the parser stays light
    from bact_symbolic.analysis.sensitivity import EquilibriumSensitivity, FlutterSensitivity
    from bact_symbolic.model import Model

DEFAULT_VELOCITY_FPS = 400.0


def _surface_names() -> tuple[str, ...]:
    from bact_symbolic.generated import bact_linear

    return tuple(bact_linear.SURFACE_NAMES)


def add_arguments(parser: argparse.ArgumentParser, surface_names: tuple[str, ...] | None = None) -> None:
    """The options of ``bact sensitivity`` (surfaces: the generated model's by default)."""
    parser.add_argument(
        "--velocity-fps", type=ranges.SPEED_FPS.argument(), default=None, metavar="FPS",
        help=f"flutter: speed, fps (default {DEFAULT_VELOCITY_FPS:g})",
    )  # fmt: skip
    parser.add_argument(
        "--q-max-psf",
        type=ranges.Q_PSF.positive.argument(),
        default=None,
        metavar="PSF",
        help="flutter: search up to this q (default 1000)",
    )
    parser.add_argument(
        "--equilibrium", action="store_true", help="sensitivities of the static pitch (Eq 19) instead of flutter"
    )
    parser.add_argument(
        "--q-psf", type=ranges.Q_PSF.argument(), default=None, metavar="PSF", help="equilibrium: dynamic pressure, psf"
    )
    parser.add_argument(
        "--theta-t-deg",
        type=ranges.ANGLE_DEG.argument(),
        default=None,
        metavar="DEG",
        help="equilibrium: turntable, deg",
    )
    for surface in surface_names or _surface_names():
        parser.add_argument(
            f"--delta-{surface}-deg", type=ranges.ANGLE_DEG.argument(), default=None, metavar="DEG",
            help=f"equilibrium: {surface.upper()} surface position, deg (default 0)",
        )  # fmt: skip


def _given_deltas(args: argparse.Namespace) -> dict[str, float]:
    return {
        key.removeprefix("delta_").removesuffix("_deg"): value
        for key, value in vars(args).items()
        if key.startswith("delta_") and key.endswith("_deg") and value is not None
    }


def run(model: Model, args: argparse.Namespace) -> tuple[dict, Callable[[], str]]:
    """The JSON payload and the text of ``bact sensitivity`` for ``model``."""
    from bact_symbolic.analysis.equilibrium import NoStaticEquilibrium
    from bact_symbolic.analysis.sensitivity import NoFlutterPoint, equilibrium_sensitivity, flutter_sensitivity

    deltas = _given_deltas(args)
    sets = " ".join(args.set or ())
    if args.equilibrium:
        if args.velocity_fps is not None or args.q_max_psf is not None:
            option = "--velocity-fps" if args.velocity_fps is not None else "--q-max-psf"
            raise InputError(f"{option} does not apply with --equilibrium (Eq 19 does not depend on the speed)")
        for option, value in (("--q-psf", args.q_psf), ("--theta-t-deg", args.theta_t_deg)):
            if value is None:
                raise InputError(f"{option} is required with --equilibrium")
        unknown = sorted(set(deltas) - set(model.surface_names))
        if unknown:
            raise InputError(f"--delta-{unknown[0]}-deg: the model has no surface {unknown[0]!r}")
        q = check_scalar("--q-psf", args.q_psf, allow_zero=True)
        theta_t = check_scalar("--theta-t-deg", args.theta_t_deg, any_sign=True)
        for name, value in deltas.items():
            check_condition(f"--delta-{name}-deg", value, any_sign=True)
        try:
            result = equilibrium_sensitivity(model, q, theta_t, deltas)
        except NoStaticEquilibrium as error:
            raise error.for_option("--q-psf", sets) from None
        return result.as_dict(), lambda: equilibrium_table(result, model.short_name)
    misplaced = [option for option, value in (("--q-psf", args.q_psf), ("--theta-t-deg", args.theta_t_deg))
                 if value is not None]  # fmt: skip
    misplaced += [f"--delta-{name}-deg" for name in deltas]
    if misplaced:
        raise InputError(f"{misplaced[0]} applies only with --equilibrium")
    velocity = DEFAULT_VELOCITY_FPS if args.velocity_fps is None else args.velocity_fps
    velocity = check_scalar("--velocity-fps", velocity)
    q_max = check_scalar("--q-max-psf", 1000.0 if args.q_max_psf is None else args.q_max_psf)
    try:
        result = flutter_sensitivity(model, velocity, q_max)
    except NoFlutterPoint as error:  # what could change the outcome
        if error.kind == "mass-singularity":
            hint = "the mass matrix is singular there: try another --velocity-fps"
        else:
            hint = "try another --velocity-fps or a larger --q-max-psf"
        cause = f" (with --set {sets})" if sets and error.kind != "none" else ""
        raise InputError(f"{error}{cause}; {hint}") from None
    except InputError as error:  # (unstable wind-off: the search says so itself; --set values may be why)
        raise (InputError(f"--set {sets}: {error}") if sets else error) from None
    return result.as_dict(), lambda: flutter_table(result)


def _row(name: str, value: float, unit: str, columns: tuple[float, ...], normalized: float) -> str:
    numbers = "".join(f"{x:>14.6g}" for x in columns)
    shown = "--" if math.isnan(normalized) else f"{normalized:+.4f}"
    return f"  {name:<18}{value:>11.5g}  {unit:<11}{numbers}{shown:>12}"


#: A parameter whose relative change moves q_f and f_f by less than this relative amount has no
#: effect: the derivatives' rounding (found by review: at a divergence, parameters it does not
#: depend on were ranked with dq_f/dp of 1e-14 to 1e-31 and normalized +0.0000).
NO_EFFECT = 1e-12


def _no_effect(result: FlutterSensitivity, k: int) -> bool:
    dq, df, value = float(result.dq_psf[k]), float(result.dfrequency_hz[k]), float(result.parameter_values[k])
    if dq == 0 and df == 0:
        return True
    if value == 0:  # (no scale for the parameter: only exact zeros are none)
        return False
    return abs(value * dq) <= NO_EFFECT * abs(result.q_psf) and abs(value * df) <= NO_EFFECT * max(
        abs(result.frequency_hz), 1.0
    )


def flutter_table(result: FlutterSensitivity) -> str:
    """The flutter point and the parameters ranked by |normalized|; those
    without effect on the flutter point listed at the end."""
    from bact_symbolic.analysis.modes import mode_label
    from bact_symbolic.analysis.sensitivity import NORMALIZED_CONVENTION

    head = (
        f"{result.kind} at {result.velocity_fps:g} fps: q_f = {result.q_psf:.6g} psf, "
        f"f_f = {result.frequency_hz:.5g} Hz ({mode_label(result.mode)})"
    )
    lines = [head, "exact sensitivities, ranked by |normalized| = |(p/q_f) dq_f/dp|:"]
    lines.append(f"  {'parameter':<18}{'value':>11}  {'unit':<11}{'dq_f/dp':>14}{'df_f/dp':>14}{'normalized':>12}")
    lines.append(f"  {'':<18}{'':>11}  {'':<11}{'(psf/unit)':>14}{'(Hz/unit)':>14}{'':>12}")
    normalized = result.normalized
    none = []
    for k in result.ranked():
        name = result.parameter_names[k]
        if _no_effect(result, k):
            none.append(name)
            continue
        columns = (float(result.dq_psf[k]), float(result.dfrequency_hz[k]))
        lines.append(_row(name, result.parameter_values[k], result.parameter_units[k], columns, normalized[k]))
    if none:
        lines.append(f"no effect on the flutter point ({len(none)}): {', '.join(none)}")
    lines.append(f"note: {NORMALIZED_CONVENTION}")
    return "\n".join(lines)


def equilibrium_table(result: EquilibriumSensitivity, short_name: Callable[[str], str]) -> str:
    """The static pitch and the parameters ranked by |normalized| (``short_name``: ``Model.short_name``)."""
    surfaces = ", ".join(f"{short_name(name)} {value:g}" for name, value in result.delta_deg.items())
    lines = [
        f"static pitch (theta_T + theta_0) at q {result.q_psf:g} psf, theta_T {result.theta_t_deg:g} deg, "
        f"{surfaces} deg: {result.pitch_deg:.6g} deg",
        f"d pitch/d q = {result.dpitch_deg_dq_psf:.6g} deg/psf",
        "exact sensitivities, ranked by |normalized| = |(p/pitch) d pitch/dp|:",
        f"  {'parameter':<18}{'value':>11}  {'unit':<11}{'d pitch/dp':>14}{'normalized':>12}",
        f"  {'':<18}{'':>11}  {'':<11}{'(deg/unit)':>14}{'':>12}",
    ]
    normalized = result.normalized
    none = []
    for k in result.ranked():
        name = result.parameter_names[k]
        if result.dpitch_deg[k] == 0:
            none.append(name)
            continue
        columns = (float(result.dpitch_deg[k]),)
        lines.append(_row(name, result.parameter_values[k], result.parameter_units[k], columns, normalized[k]))
    if none:
        lines.append(f"no effect on the static pitch ({len(none)}): {', '.join(none)}")
    lines.append("note: normalized = (p/pitch) d pitch/dp, the % change of the pitch per % change of p; 0 when p = 0")
    return "\n".join(lines)
