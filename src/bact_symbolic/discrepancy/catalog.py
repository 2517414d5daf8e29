"""The catalog of physical effects the paper's model leaves out.

Each candidate is an augmentation of the symbolic derivation
(``bact_symbolic.derivation.bact.Augmentations``: an extra term, coordinate
or element, derived and generated like the base model) or a term the base
derivation already carries with a value the paper had to assume (damping
ratios, actuator models, rate derivatives, sensor stations), with named
parameters, bounds and starting guesses.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from bact_symbolic.discrepancy.dataset import Dataset
from bact_symbolic.model import Model

EFFECTS = (
    "none",
    "control_effectiveness",
    "control_rate_derivatives",
    "time_delay",
    "structural_mode",
    "unsteady_aerodynamics",
    "structural_damping",
    "actuator_dynamics",
    "sensor_location",
)


@dataclass(frozen=True)
class FitParameter:
    """A fitted parameter: its name in the results, the model parameter it
    sets, a starting value and bounds (in the model parameter's unit)."""

    name: str
    model_name: str
    start: float
    lower: float
    upper: float


@dataclass(frozen=True)
class Candidate:
    """One candidate effect, possibly one variant of it (a surface, a sensor)."""

    effect: str
    labels: Mapping[str, str]
    augmentation: str | None
    parameters: tuple[FitParameter, ...]
    describe: Callable[[Mapping[str, float]], str]
    extra_starts: tuple[tuple[float, ...], ...] = ()
    fixed: Mapping[str, float] = field(default_factory=dict)

    @property
    def key(self) -> str:
        suffix = ",".join(f"{k}={v}" for k, v in self.labels.items())
        return f"{self.effect}[{suffix}]" if suffix else self.effect

    def starts(self) -> list[tuple[float, ...]]:
        return [tuple(p.start for p in self.parameters), *self.extra_starts]


def _fmt(value: float) -> str:
    return f"{value:.3g}"


def build_catalog(dataset: Dataset, model: Model, hints: Mapping[str, float] | None = None) -> list[Candidate]:
    """The candidates the dataset can inform, for the model's surfaces and
    sensors. ``hints`` carries starting guesses from the localization
    (``delay_s``, ``mode_frequency_hz``)."""
    from bact_symbolic.discrepancy.predict import static_deflections_deg

    hints = hints or {}
    surfaces = model.surface_names
    labels = model.surface_labels
    frf_inputs = sorted({c.input for c in dataset.channels}, key=surfaces.index)
    frf_outputs = {c.output for c in dataset.channels}
    static_surfaces = []
    if dataset.static is not None:
        deflections = static_deflections_deg(dataset.static, surfaces)
        static_surfaces = [j for k, j in enumerate(surfaces) if (deflections[:, k] != 0).any()]
    dynamic = bool(dataset.channels) or dataset.rms is not None or dataset.flutter is not None
    p = model.parameters
    candidates: list[Candidate] = []

    # Control effectiveness: a factor on C_Lδ or C_Mδ of a surface with data
    # and a non-zero paper value (the lower spoiler has none).
    for surface in surfaces:
        if surface not in frf_inputs and surface not in static_surfaces:
            continue
        for coefficient in ("C_L", "C_M"):
            base = p[f"{coefficient}delta_{surface}"]
            if base == 0:
                continue
            if coefficient == "C_L" and not frf_inputs:
                continue  # lift does not move the static pitch (Eq 19 is triangular)

            def describe(v, s=surface, c=coefficient, base=base):
                return (
                    f"The {labels[s]}'s {(c[-1] == 'M' and 'pitching-moment') or 'lift'} effectiveness "
                    f"{c}δ is {_fmt(v['factor'])} times the paper's value {base:g} per rad."
                )

            candidates.append(
                Candidate(
                    "control_effectiveness",
                    {"surface": surface, "coefficient": coefficient},
                    "effectiveness",
                    (FitParameter("factor", f"factor_{coefficient.replace('_', '')}_{surface}", 1.0, -5.0, 20.0),),
                    describe,
                    extra_starts=((3.0,),),
                )
            )

    # Control-rate derivatives (zero in the paper): need dynamic data.
    for surface in frf_inputs:
        candidates.append(
            Candidate(
                "control_rate_derivatives",
                {"surface": surface},
                None,
                (
                    FitParameter("C_L_rate", f"C_Ldeltadot_{surface}", 0.0, -30.0, 30.0),
                    FitParameter("C_M_rate", f"C_Mdeltadot_{surface}", 0.0, -30.0, 30.0),
                ),
                lambda v, s=surface: (
                    f"The {labels[s]} has rate derivatives C_Lδ̇ = {_fmt(v['C_L_rate'])} and "
                    f"C_Mδ̇ = {_fmt(v['C_M_rate'])} per rad (the paper assumed zero)."
                ),
                # the neutral start can stall in a flat valley (measured: one of six starts)
                extra_starts=((-1.0, -0.5), (1.0, 0.5)),
            )
        )

    if frf_inputs:
        start = min(max(hints.get("delay_s", 0.003), 2e-4), 0.04)
        candidates.append(
            Candidate(
                "time_delay",
                {},
                "delay",
                (FitParameter("delay_s", "delay_s", start, 1e-5, 0.05),),
                lambda v: (
                    f"Every surface command reaches its actuator {1000 * v['delay_s']:.3g} ms late "
                    "(a pure delay, as from digital control or computation)."
                ),
                extra_starts=((0.002,), (0.01,)),
            )
        )

    if dynamic:
        f0 = hints.get("mode_frequency_hz", 10.0)
        starts = tuple((f, 0.02, *(0.05,) * 6) for f in (6.0, 14.0, 25.0) if abs(f - f0) > 2.0)
        candidates.append(
            Candidate(
                "structural_mode",
                {},
                "mode",
                (
                    FitParameter("frequency_hz", "mode_frequency_hz", f0, 4.0, 80.0),
                    FitParameter("damping_ratio", "mode_damping_ratio", 0.02, 0.002, 0.3),
                    FitParameter("phi_h_ft", "mode_phi_h", 0.05, -3.0, 3.0),
                    FitParameter("phi_theta_rad_per_ft", "mode_phi_theta", 0.05, -3.0, 3.0),
                    FitParameter("phi_h_inboard_ft", "mode_phi_h_inboard", 0.05, -3.0, 3.0),
                    FitParameter("phi_theta_inboard_rad_per_ft", "mode_phi_theta_inboard", 0.05, -3.0, 3.0),
                    FitParameter("phi_h_outboard_ft", "mode_phi_h_outboard", 0.05, -3.0, 3.0),
                    FitParameter("phi_theta_outboard_rad_per_ft", "mode_phi_theta_outboard", 0.05, -3.0, 3.0),
                ),
                lambda v: (
                    f"A further structural mode at {_fmt(v['frequency_hz'])} Hz (damping ratio "
                    f"{_fmt(v['damping_ratio'])}) couples with pitch and plunge through the aerodynamic forces "
                    f"and shows in the accelerometers."
                ),
                extra_starts=starts,
                fixed={"mode_mass": 1.0},
            )
        )
        candidates.append(
            Candidate(
                "unsteady_aerodynamics",
                {},
                "lag",
                (
                    FitParameter("lag_amplitude", "lag_amplitude_1", 0.3, 0.0, 1.5),
                    FitParameter("lag_pole", "lag_pole_1", 0.1, 0.005, 3.0),
                ),
                lambda v: (
                    f"The circulatory lift lags the motion: C(k) ≈ 1 − {_fmt(v['lag_amplitude'])} ik/(ik + "
                    f"{_fmt(v['lag_pole'])}) (k on the semichord) instead of quasi-steady aerodynamics."
                ),
                extra_starts=((0.5, 0.3),),
            )
        )
        candidates.append(
            Candidate(
                "structural_damping",
                {},
                None,
                (
                    FitParameter("zeta_h", "zeta_h", p["zeta_h"], 0.0, 0.3),
                    FitParameter("zeta_theta", "zeta_theta", p["zeta_theta"], 0.0, 0.3),
                ),
                lambda v: (
                    f"The structural damping ratios are ζ_h = {_fmt(v['zeta_h'])} and ζ_θ = "
                    f"{_fmt(v['zeta_theta'])}, not Table 1's {p['zeta_h']:g} and {p['zeta_theta']:g}."
                ),
                extra_starts=((0.02, 0.02),),
            )
        )

    for surface in frf_inputs:
        k, zeta, omega = (p[f"{n}_{surface}"] for n in ("k", "zeta", "omega"))
        candidates.append(
            Candidate(
                "actuator_dynamics",
                {"surface": surface},
                None,
                (
                    FitParameter("gain", f"k_{surface}", k, 0.1, 5.0),
                    FitParameter("frequency_rad_s", f"omega_{surface}", omega, 20.0, 1500.0),
                    FitParameter("damping_ratio", f"zeta_{surface}", zeta, 0.05, 3.0),
                ),
                lambda v, s=surface, k=k, zeta=zeta, omega=omega: (
                    f"The {labels[s]} actuator has gain {_fmt(v['gain'])}, frequency "
                    f"{_fmt(v['frequency_rad_s'])} rad/s and damping ratio {_fmt(v['damping_ratio'])} "
                    f"(Table 3: {k:g}, {omega:g} rad/s, {zeta:g})."
                ),
                extra_starts=((k, 0.7 * omega, 1.3 * zeta), (k, 1.4 * omega, 0.8 * zeta)),
            )
        )

    sensors = [
        s for s in model.sensor_names if s in frf_outputs or (dataset.rms is not None and s in dataset.rms.sensor)
    ]
    for sensor in sensors:
        d = p[f"d_{sensor}"]
        candidates.append(
            Candidate(
                "sensor_location",
                {"sensor": sensor},
                None,
                (FitParameter("d_ft", f"d_{sensor}", d, -2.0, 2.0),),
                lambda v, s=sensor, d=d: (
                    f"The {s.upper()} accelerometer sits {_fmt(v['d_ft'])} ft aft of the shear "
                    f"center, not {d:g} ft as Table 5 says."
                ),
                extra_starts=((d - 0.3,), (d + 0.3,)),
            )
        )
    return candidates
