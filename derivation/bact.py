"""The BACT system declared with the symbolic machinery, and its derivation.

What is stated here by hand is what the paper assumes: the bodies and their
geometry, the springs, the damping form, the angle of attack (Eq 1) and the
coefficient model (Eqs 15–16), the actuator and turbulence transfer
functions (Eqs 23–24) and the sensor kinematics (Eq 25). The surfaces and
accelerometers come from the system file (``bact-system.toml``, read by
``system.load_system``); the effects beyond the paper's model from its
augmentations (``augmentations.py``), which hook into the stages below.
Everything from Eq 6 on is derived by ``derive()``, stage by stage:

    declarations → structure (Eqs 2–11) → aerodynamics (Eqs 12–22)
    → actuators and delay (Eq 23) → turbulence (Eq 24) → lags → sensors (Eq 25)
    → assembly (the complete linear model) [→ nonlinear rows]

Signs: h plunge positive down, θ pitch positive nose up, δ surface rotation
positive trailing edge down, x aft of the shear center, lift positive up.
"""

from __future__ import annotations

import functools
from collections import Counter
from dataclasses import dataclass, replace

import sympy as sp

from bact_symbolic.derivation import augmentations as aug
from bact_symbolic.derivation.system import AugmentationSpec, System, load_system
from bact_symbolic.symbolic import aerodynamics, energies, kinematics, lagrange, reduction, state_space
from bact_symbolic.symbolic.aerodynamics import Term
from bact_symbolic.symbolic.kinematics import Signal, signal, to_plain
from bact_symbolic.symbolic.linear_forms import Perturbation, SecondOrderForm, perturbation, second_order_form
from bact_symbolic.symbolic.lumping import LumpedParameters, lump
from bact_symbolic.symbolic.symbols import SymbolTable
from bact_symbolic.symbolic.virtual_work import (
    HingedSurface,
    PressureWork,
    generalized_forces,
    pressure_virtual_work,
    virtual_displacements,
    viscous_virtual_work,
)

#: Units of the outputs that are not accelerometers (those are in g).
MOTION_OUTPUTS = (("pitch", "rad"), ("plunge", "ft"))
NOISE_INPUT = "eta"


# --------------------------------------------------------------------------- declarations


def declare_parameters(system: System) -> SymbolTable:
    """Parameters of the generated numeric model (Tables 1–5), in vector order."""
    p = SymbolTable()
    p.declare("m", "m", "slug", "plunge generalized mass (all bodies)")
    p.declare("I_theta", r"I_{\theta}", "slug ft^2", "pitch inertia about the shear center")
    p.declare("s_htheta", r"s_{h\theta}", "slug ft", "plunge-pitch inertial coupling")
    for s in system.surfaces:
        p.declare(f"s_hdelta_{s.name}", rf"s_{{h\delta_{{{s.latex}}}}}", "slug ft", f"plunge-{s.abbreviation} coupling")
        p.declare(
            f"s_thetadelta_{s.name}",
            rf"s_{{\theta\delta_{{{s.latex}}}}}",
            "slug ft^2",
            f"pitch-{s.abbreviation} coupling",
        )
    p.declare("K_h", "K_{h}", "lb/ft", "plunge stiffness")
    p.declare("K_theta", r"K_{\theta}", "ft lb/rad", "pitch stiffness")
    p.declare("omega_h", r"\omega_{h}", "rad/s", "in-vacuo plunge frequency")
    p.declare("omega_theta", r"\omega_{\theta}", "rad/s", "in-vacuo pitch frequency")
    p.declare("zeta_h", r"\zeta_{h}", "-", "plunge damping ratio")
    p.declare("zeta_theta", r"\zeta_{\theta}", "-", "pitch damping ratio")
    p.declare("g", "g", "ft/s^2", "gravitational acceleration")
    p.declare("S", "S", "ft^2", "planform area")
    p.declare("c", "c", "ft", "mean aerodynamic chord")
    p.declare("l_ref", "l", "ft", "shear center to angle-of-attack reference point, positive aft")
    for coefficient, latex, meaning in (
        ("C_L0", "C_{L_{0}}", "lift at zero angle of attack"),
        ("C_M0", "C_{M_{0}}", "pitching moment at zero angle of attack"),
        ("C_Lalpha", r"C_{L_{\alpha}}", "lift-curve slope"),
        ("C_Malpha", r"C_{M_{\alpha}}", "moment-curve slope"),
        ("C_Lalphadot", r"C_{L_{\dot{\alpha}}}", "lift due to angle-of-attack rate"),
        ("C_Malphadot", r"C_{M_{\dot{\alpha}}}", "moment due to angle-of-attack rate"),
        ("C_Lq", "C_{L_{q}}", "lift due to pitch rate"),
        ("C_Mq", "C_{M_{q}}", "moment due to pitch rate"),
    ):
        p.declare(coefficient, latex, "1/rad" if coefficient[-1] != "0" else "-", meaning)
    for s in system.surfaces:
        j, x, name = s.name, s.latex, s.abbreviation
        p.declare(f"C_Ldelta_{j}", rf"C_{{L_{{\delta_{{{x}}}}}}}", "1/rad", f"{name} lift effectiveness")
        p.declare(f"C_Mdelta_{j}", rf"C_{{M_{{\delta_{{{x}}}}}}}", "1/rad", f"{name} moment effectiveness")
        p.declare(
            f"C_Ldeltadot_{j}", rf"C_{{L_{{\dot{{\delta}}_{{{x}}}}}}}", "1/rad", f"{name} rate lift effectiveness"
        )
        p.declare(
            f"C_Mdeltadot_{j}", rf"C_{{M_{{\dot{{\delta}}_{{{x}}}}}}}", "1/rad", f"{name} rate moment effectiveness"
        )
    for s in system.surfaces:
        p.declare(f"k_{s.name}", rf"k_{{{s.latex}}}", "deg/deg", f"{s.abbreviation} actuator gain")
        p.declare(f"zeta_{s.name}", rf"\zeta_{{{s.latex}}}", "-", f"{s.abbreviation} actuator damping ratio")
        p.declare(
            f"omega_{s.name}",
            rf"\omega_{{{s.latex}}}",
            "rad/s",
            f"{s.abbreviation} actuator frequency",
            must_be_positive=True,
        )
    p.declare("alpha_t", r"\alpha_{t}", "fps", "turbulence gain")
    p.declare("beta_p", r"\beta_{p}", "-", "turbulence zero parameter")
    p.declare("gamma_p", r"\gamma_{p}", "-", "turbulence pole parameter", must_be_positive=True)
    p.declare("L_t", "L_{t}", "ft", "turbulence length scale", must_be_positive=True)
    p.declare("V_ref", "V", "fps", "turbulence reference speed")
    for sensor in system.sensors:
        p.declare(
            f"d_{sensor.name}",
            rf"d_{{{sensor.latex}}}",
            "ft",
            f"{sensor.abbreviation} accelerometer, aft of the shear center",
        )
    return p


def declare_conditions() -> SymbolTable:
    """Test conditions: arguments of the generated functions, not parameters."""
    c = SymbolTable()
    c.declare("q_psf", r"\bar{q}", "psf", "dynamic pressure")
    c.declare("velocity_fps", "U", "fps", "freestream speed")
    c.declare("theta_t", r"\theta_{T}", "rad", "turntable angle")
    return c


def declare_body_parameters(system: System) -> SymbolTable:
    """Parameters of the individual rigid bodies (Figure 4); they reach the
    numeric model only through the lumped parameters of Eq 7."""
    b = SymbolTable()
    b.declare("m_1", "m_{1}", "slug", "wing/PAPA mass")
    b.declare("I_1", "I_{1}", "slug ft^2", "wing/PAPA inertia about its c.g.")
    b.declare("e_1", "e_{1}", "ft", "wing/PAPA c.g. aft of the shear center")
    for s in system.surfaces:
        b.declare(f"m_{s.name}", rf"m_{{{s.latex}}}", "slug", f"{s.abbreviation} mass")
        b.declare(f"I_{s.name}", rf"I_{{{s.latex}}}", "slug ft^2", f"{s.abbreviation} inertia about its c.g.")
        b.declare(f"e_{s.name}", rf"e_{{{s.latex}}}", "ft", f"{s.abbreviation} hinge aft of the shear center")
        b.declare(f"r_{s.name}", rf"r_{{{s.latex}}}", "ft", f"{s.abbreviation} c.g. aft of its hinge")
    for s in system.surfaces:
        b.declare(
            f"K_delta_{s.name}",
            rf"K_{{\delta_{{{s.latex}}}}}",
            "ft lb/rad",
            f"{s.abbreviation} actuator support stiffness",
        )
    for s in system.surfaces:
        b.declare(
            f"I_delta_{s.name}",
            rf"I_{{\delta_{{{s.latex}}}}}",
            "slug ft^2",
            f"{s.abbreviation} inertia about its hinge",
        )
    b.declare("epsilon", r"\varepsilon", "rad/(ft lb)", "inverse actuator stiffness")
    return b


@dataclass(frozen=True)
class Signals:
    """The time signals of the system."""

    plunge: Signal
    pitch: Signal
    surfaces: tuple[Signal, ...]
    commands: tuple[Signal, ...]
    gust: Signal
    extra: tuple[Signal, ...] = ()

    @property
    def wing(self) -> tuple[Signal, ...]:
        """The coordinates kept after the stiff-actuator step: h, θ and any the augmentations add."""
        return (self.plunge, self.pitch, *self.extra)

    @property
    def coordinates(self) -> tuple[Signal, ...]:
        return (*self.wing, *self.surfaces)

    @property
    def all(self) -> tuple[Signal, ...]:
        return (*self.coordinates, *self.commands, self.gust)


def declare_signals(system: System, extra: tuple[Signal, ...] = ()) -> Signals:
    return Signals(
        plunge=signal("h", "h", "plunge"),
        pitch=signal("theta", r"\theta", "pitch"),
        surfaces=tuple(signal(f"delta_{s.name}", rf"\delta_{{{s.latex}}}", s.label) for s in system.surfaces),
        commands=tuple(signal(f"delta_c_{s.name}", rf"\delta_{{c,{s.latex}}}") for s in system.surfaces),
        gust=signal("w_g", "w_{g}", "gust velocity"),
        extra=extra,
    )


@dataclass(frozen=True)
class Declarations:
    """The declared symbols of a system and its augmentations: what every stage starts from."""

    system: System
    augmentations: tuple[aug.Augmentation, ...]
    parameters: SymbolTable
    augmentation_parameters: SymbolTable
    body_parameters: SymbolTable
    conditions: SymbolTable
    signals: Signals


def declare(system: System) -> Declarations:
    augmentations = aug.instantiate(system.augmentations)
    extra = SymbolTable()
    for a in augmentations:
        extra = extra.merged(a.declare(system))
    coordinates = tuple(c for a in augmentations for c in a.coordinates())
    return Declarations(
        system=system,
        augmentations=augmentations,
        parameters=declare_parameters(system).merged(extra),
        augmentation_parameters=extra,
        body_parameters=declare_body_parameters(system),
        conditions=declare_conditions(),
        signals=declare_signals(system, coordinates),
    )


def command_input(surface: str) -> sp.Symbol:
    """The command input of a surface (rad), a model input."""
    return sp.Symbol(f"{surface}_cmd", real=True)


def declared_names(system: System) -> list[str]:
    """Every name ``system``'s declarations give a symbol: parameters, body
    parameters, conditions, signals with their rates and accelerations, and
    command inputs (a name given twice appears twice; a parameter declared twice
    raises ValueError)."""
    d = declare(system)
    names = [*d.parameters.entries, *d.body_parameters.entries, *d.conditions.entries]
    names += [s.name for signal in d.signals.all for s in (signal.value, signal.rate, signal.acceleration)]
    return names + [command_input(j).name for j in system.surface_names]


def name_clash(system: System) -> str | None:
    """Which parts of ``system`` give a symbol the same name (``[surfaces.c] and
    [surfaces.dot] both give the name 'delta_c_dot'``: the rate of one, the command
    of the other), or None when every name is unique. A part is a surface or sensor
    table or an augmentation; the names it gives are those the system loses without it."""

    def without(kind: str, name: str) -> System:
        key = "id" if kind == "augmentations" else "name"
        return replace(system, **{kind: tuple(i for i in getattr(system, kind) if getattr(i, key) != name)})

    parts = [(f"[surfaces.{s.name}]", without("surfaces", s.name)) for s in system.surfaces]
    parts += [(f"[sensors.{s.name}]", without("sensors", s.name)) for s in system.sensors]
    parts += [(f"[augmentations] {a.id}", without("augmentations", a.id)) for a in system.augmentations]
    try:
        names = Counter(declared_names(system))
    except ValueError as error:  # a parameter declared twice: the parts whose removal avoids it
        involved = []
        for part, rest in parts:
            try:
                declared_names(rest)
                involved.append(part)
            except ValueError:
                pass
        return f"{' and '.join(involved) or 'the derivation'}: {error}"
    clash = next((name for name, count in names.items() if count > 1), None)
    if clash is None:
        return None
    given = [part for part, rest in parts if declared_names(rest).count(clash) < names[clash]]
    given += ["the derivation"] * (names[clash] - len(given))
    return f"{' and '.join(given)} both give the name {clash!r}"


# --------------------------------------------------------------------------- structure (Eqs 2–11)


@dataclass(frozen=True)
class Structure:
    """The structural stage: bodies, energies (Eqs 2–4), Lagrange's equations
    (Eqs 5–6, nonlinear and at small angles), lumped parameters (Eq 7), stiff
    actuators (Eqs 8–9) and damping by virtual work (Eq 11)."""

    bodies: tuple[kinematics.RigidBody, ...]
    gravity_vector: sp.Matrix
    kinetic: sp.Expr
    gravitational: sp.Expr
    strain: sp.Expr
    lagrange_rows: sp.Matrix
    small_rows: sp.Matrix
    eq6: dict[str, sp.Matrix]
    lumped: LumpedParameters
    eq6_lumped: dict[str, sp.Matrix]
    stiff: reduction.StiffActuatorLimit
    eq9: dict[str, sp.Matrix]
    damping_work: sp.Expr
    damping_forces: sp.Matrix
    damping_rates: sp.Matrix


def _bodies(d: Declarations) -> tuple[kinematics.RigidBody, ...]:
    """Inertial frame at the undeformed shear center; wing frame moved down
    by h and turned nose up by θ; one frame per surface hinge."""
    body, sig = d.body_parameters, d.signals
    wing_frame = kinematics.translated_frame(
        "wing", kinematics.inertial_frame(), sig.plunge.function, sig.pitch.function
    )
    bodies = [kinematics.RigidBody("wing", wing_frame, body["m_1"], body["I_1"], body["e_1"])]
    for j, delta in zip(d.system.surface_names, sig.surfaces, strict=True):
        frame = wing_frame.child(j, body[f"e_{j}"], delta.function)
        bodies.append(kinematics.RigidBody(j, frame, body[f"m_{j}"], body[f"I_{j}"], body[f"r_{j}"]))
    return tuple(bodies)


def structure(d: Declarations) -> Structure:
    p, body, sig, surfaces = d.parameters, d.body_parameters, d.signals, d.system.surface_names
    h, theta, theta_t = sig.plunge, sig.pitch, d.conditions["theta_t"]
    bodies = _bodies(d)
    terms = [a.structure(d) for a in d.augmentations]

    # Energies (Eqs 2–4). Gravity: the component along the plunge axis,
    # g cos θ_T, as the paper's Eq 3 (the chordwise component is carried by
    # the PAPA's fore-aft stiffening and does no work to first order).
    gravity_vector = sp.Matrix([0, p["g"] * sp.cos(theta_t)])
    kinetic = energies.kinetic_energy(bodies) + sum((t.kinetic for t in terms), sp.Integer(0))
    gravitational = energies.gravitational_potential(bodies, gravity_vector)
    springs = [energies.Spring("plunge", p["K_h"], h.function), energies.Spring("pitch", p["K_theta"], theta.function)]
    for j, delta, command in zip(surfaces, sig.surfaces, sig.commands, strict=True):
        springs.append(energies.Spring(j, body[f"K_delta_{j}"], delta.function - command.function))
    springs += [spring for t in terms for spring in t.springs]
    strain = energies.strain_energy(springs)

    # Lagrange's equations (Eq 5) → Eq 6, nonlinear, then small-angle.
    coordinates = sig.coordinates
    rows = lagrange.lagrange_operator(kinetic, gravitational + strain, coordinates)
    small = reduction.small_angle(rows, sig.all)
    accelerations = [s.acceleration for s in coordinates]
    values = [s.value for s in coordinates]
    command_values = [s.value for s in sig.commands]
    mass_matrix = lagrange.coefficient_matrix(small, accelerations)
    eq6 = {
        "M": mass_matrix,
        "K": lagrange.coefficient_matrix(small, values),
        "gravity": -small.xreplace({v: 0 for v in accelerations + values + command_values}),
        "K_c": -lagrange.coefficient_matrix(small, command_values),
    }

    # Eq 7: lumped parameters recognized from the mass matrix.
    entries = [(p["m"], 0, 0), (p["s_htheta"], 0, 1), (p["I_theta"], 1, 1)]
    for k, j in enumerate(surfaces, start=len(sig.wing)):
        entries += [(p[f"s_hdelta_{j}"], 0, k), (p[f"s_thetadelta_{j}"], 1, k), (body[f"I_delta_{j}"], k, k)]
    inertial_parameters = [body[n] for n in ("m_1", "I_1", "e_1")]
    inertial_parameters += [body[f"{n}_{j}"] for j in surfaces for n in ("m", "I", "e", "r")]
    lumped = lump(mass_matrix, entries, inertial_parameters)
    eq6_lumped = {name: lumped.rewrite(matrix) for name, matrix in eq6.items()}

    # Eqs 8–9: stiff actuators, K_δ⁻¹ = ε → 0: δ = δ_c and the surface rows go.
    stiff = reduction.stiff_actuator_limit(
        lumped.rewrite(small),
        [s.name for s in coordinates],
        [
            (delta.name, delta.value, command.value, body[f"K_delta_{j}"])
            for j, delta, command in zip(surfaces, sig.surfaces, sig.commands, strict=True)
        ],
        body["epsilon"],
    )
    wing_rows = stiff.rows
    wing_acc = [s.acceleration for s in sig.wing]
    wing_val = [s.value for s in sig.wing]
    surface_acc = [s.acceleration for s in sig.surfaces]
    wing_mass = lagrange.coefficient_matrix(wing_rows, wing_acc)
    eq9 = {
        "M": wing_mass,
        "K": lagrange.coefficient_matrix(wing_rows, wing_val),
        "gravity": -wing_rows.xreplace({v: 0 for v in wing_acc + wing_val + surface_acc}),
        "B_inertial": -lagrange.coefficient_matrix(wing_rows, surface_acc),
    }

    # Eq 11: viscous damping by virtual work, C = M diag(2ζω).
    virtual = virtual_displacements([s.name for s in sig.wing])
    modal = [2 * p["zeta_h"] * p["omega_h"], 2 * p["zeta_theta"] * p["omega_theta"]]
    modal += [rate for t in terms for rate in t.modal_damping]
    damping_rates = sp.diag(*modal)
    damping_work = viscous_virtual_work(wing_mass * damping_rates, [s.rate for s in sig.wing], virtual)
    damping_forces = generalized_forces(damping_work, virtual)
    return Structure(
        bodies, gravity_vector, kinetic, gravitational, strain, rows, small, eq6, lumped, eq6_lumped, stiff, eq9,
        damping_work, damping_forces, damping_rates,
    )  # fmt: skip


@functools.cache
def _structure_cached(system: System) -> Structure:
    """The structural stage depends on the surfaces and on the augmentations
    that add coordinates, not on sensors or other augmentations: derivations in
    one process share it (SymPy symbols are equal by name and assumptions)."""
    return structure(declare(system))


def structural_key(d: Declarations) -> System:
    """The part of the system the structural stage depends on (its cache key)."""
    kept = tuple(a.spec for a in d.augmentations if a.coordinates())
    first = d.system.sensors[:1]
    return System("structure", "structure", d.system.surfaces, first, kept)


# --------------------------------------------------------------------------- aerodynamics (Eqs 12–22)


@dataclass(frozen=True)
class Aerodynamics:
    """The pressure's virtual work (Eqs 12–14), the angle of attack (Eq 1),
    the coefficient model (Eqs 15–16), the aerodynamic forces as matrices
    (Eq 17), the complete equations (Eq 18), equilibrium and perturbation
    (Eqs 19–22) and the first-order wing model."""

    pressure: PressureWork
    angle_of_attack: sp.Expr
    lift: sp.Expr
    moment: sp.Expr
    aero_forces: sp.Matrix
    eq17: dict[str, sp.Matrix]
    eq18: SecondOrderForm
    eq22: Perturbation
    wing_descriptor: state_space.Descriptor

    @functools.cached_property
    def equilibrium_solution(self) -> dict[sp.Symbol, sp.Expr]:
        """Eq 19 solved for q_0 (closed form, for the report)."""
        solution = sp.solve(list(self.eq22.equilibrium), list(self.eq22.equilibrium_unknowns), dict=True)
        if len(solution) != 1:
            raise ValueError("Eq 19 does not have one solution")
        return solution[0]


def _coefficient_model(d: Declarations, alpha, alpha_rate, pitch_rate):
    """Eqs 15–16: lift (up) and nose-up moment about the shear center;
    ``pitch_rate`` is the section's (θ̇ plus what augmentations add)."""
    p, sig = d.parameters, d.signals
    q_bar, speed = d.conditions["q_psf"], d.conditions["velocity_fps"]
    factors: dict[tuple[str, str], sp.Expr] = {}
    for a in d.augmentations:
        factors |= a.control_factors(d)
    surfaces = list(zip(d.system.surface_names, sig.surfaces, strict=True))
    lift = aerodynamics.coefficient_resultant(
        q_bar, p["S"], 1, p["c"], speed, p["C_L0"],
        static_terms=[Term(p["C_Lalpha"], alpha)]
        + [Term(factors.get(("L", j), 1) * p[f"C_Ldelta_{j}"], s.function) for j, s in surfaces],
        rate_terms=[Term(p["C_Lalphadot"], alpha_rate), Term(p["C_Lq"], pitch_rate)]
        + [Term(p[f"C_Ldeltadot_{j}"], s.d1) for j, s in surfaces],
    )  # fmt: skip
    moment = aerodynamics.coefficient_resultant(
        q_bar, p["S"], p["c"], p["c"], speed, p["C_M0"],
        static_terms=[Term(p["C_Malpha"], alpha)]
        + [Term(factors.get(("M", j), 1) * p[f"C_Mdelta_{j}"], s.function) for j, s in surfaces],
        rate_terms=[Term(p["C_Malphadot"], alpha_rate), Term(p["C_Mq"], pitch_rate)]
        + [Term(p[f"C_Mdeltadot_{j}"], s.d1) for j, s in surfaces],
    )  # fmt: skip
    return lift, moment


def _pressure_work(d: Declarations) -> PressureWork:
    """Eqs 12–14: virtual work of the pressure distribution; the reference
    point x_p is the shear center, the origin of x."""
    x, y = sp.symbols("x y", real=True)
    x_p = sp.Symbol("x_p", real=True)
    pressure = sp.Function("p", real=True)(x, y, kinematics.TIME)
    hinged = [
        HingedSurface(j, sp.Symbol(f"x_f_{j}", real=True), sp.Symbol(f"c_f_{j}", positive=True),
                      sp.Symbol(f"virtual_delta_{j}", real=True))
        for j in d.system.surface_names
    ]  # fmt: skip
    virtual = virtual_displacements([s.name for s in d.signals.wing])
    by_name = {s.name: v for s, v in zip(d.signals.wing, virtual, strict=True)}
    modes = [mode for a in d.augmentations for mode in a.pressure_modes(d, x, x_p, by_name)]
    return pressure_virtual_work(
        pressure, x, y, -sp.Symbol("c_minus", positive=True), sp.Symbol("c_plus", positive=True),
        sp.Symbol("b", positive=True), x_p, virtual[0], virtual[1], hinged, modes,
    )  # fmt: skip


def aerodynamic_stage(d: Declarations, st: Structure) -> Aerodynamics:
    p, sig = d.parameters, d.signals
    speed, theta_t = d.conditions["velocity_fps"], d.conditions["theta_t"]
    pressure_work = _pressure_work(d)

    # Eqs 1, 15–16: angle of attack and coefficient aerodynamics, at the
    # section's motion (h and θ, plus what augmentations add).
    plunge, pitch = sig.plunge.function, sig.pitch.function
    for a in d.augmentations:
        extra_plunge, extra_pitch = a.section_motion(d)
        plunge, pitch = plunge + extra_plunge, pitch + extra_pitch
    alpha = aerodynamics.angle_of_attack(theta_t, pitch, plunge, p["l_ref"], speed, sig.gust.function)
    alpha_rate = sp.diff(alpha, kinematics.TIME)
    lift, moment = _coefficient_model(d, alpha, alpha_rate, sp.diff(pitch, kinematics.TIME))

    # Eq 14: Q_h = −L, Q_θ = M_p (the hinge moments H_j leave with the
    # surface rows); the coefficient model (Eqs 15–16) supplies L and M_p.
    lift_symbol, moment_symbol = sp.Symbol("L", real=True), sp.Symbol("M_p", real=True)
    named_forces = sp.Matrix(pressure_work.forces[:2]).xreplace(
        {pressure_work.resultants["L"]: lift_symbol, pressure_work.resultants["M_p"]: moment_symbol}
    )
    if named_forces != sp.Matrix([-lift_symbol, moment_symbol]):
        raise ValueError(f"unexpected generalized forces of the pressure: {named_forces.T}")
    for a_coefficient, b_coefficient in pressure_work.modal_forces.values():
        named_forces = named_forces.col_join(sp.Matrix([-a_coefficient * lift_symbol + b_coefficient * moment_symbol]))
    aero_forces_functions = named_forces.xreplace({lift_symbol: lift, moment_symbol: moment})
    gust = [sig.gust.value, sig.gust.rate]
    aero_forces = sp.expand(to_plain(aero_forces_functions, sig.all))

    # Eq 17: the aerodynamic forces as matrices (M_a, D_a, K_a and the loads).
    structural = sp.expand(st.stiff.rows - st.damping_forces)
    n = len(sig.wing)
    eq18 = second_order_form(structural, aero_forces, sig.wing, sig.surfaces, gust, theta_t, p["g"])
    aero_only = second_order_form(sp.zeros(n, 1), aero_forces, sig.wing, sig.surfaces, gust, theta_t, p["g"])
    eq17 = {name: aero_only[name] for name in ("M_a", "D_a", "K_a", "Q_0", "Q_thetaT", "B_1", "B_0", "E")}

    # Eqs 19–22: equilibrium and perturbation equations.
    eq22 = perturbation(eq18)
    surface_acc = [s.acceleration for s in sig.surfaces]
    wing_inputs = surface_acc + [s.rate for s in sig.surfaces] + [s.value for s in sig.surfaces] + gust
    wing_descriptor = state_space.descriptor(sig.wing, eq22.residual, [], wing_inputs, [])
    return Aerodynamics(
        pressure_work, alpha, lift, moment, aero_forces, eq17, eq18, eq22, wing_descriptor,
    )  # fmt: skip


# --------------------------------------------------------------------------- actuators and delay (Eq 23)


@dataclass(frozen=True)
class Actuators:
    """Eq 23 per surface, δ/δ_c = k ω² / (s² + 2ζωs + ω²), with states δ and
    δ̇; each driven by its command through the augmentations' command filter
    (a Padé delay), if any."""

    laplace: sp.Symbol
    commands: tuple[sp.Symbol, ...]
    transfer_functions: dict[str, sp.Expr]
    realizations: dict[str, state_space.Realization]
    filter_tf: sp.Expr | None
    filters: dict[str, state_space.Realization]
    explicit: tuple[tuple[sp.Symbol, sp.Expr], ...]
    command_path: dict[sp.Symbol, sp.Expr]


def actuator_stage(d: Declarations) -> Actuators:
    p, sig = d.parameters, d.signals
    s_lap = sp.Symbol("s")
    surfaces = d.system.surface_names
    commands = tuple(command_input(j) for j in surfaces)
    filters_found = [f for a in d.augmentations if (f := a.command_filter(d, s_lap)) is not None]
    if len(filters_found) > 1:
        raise ValueError("more than one augmentation filters the command paths")
    filter_tf, stem, time_scale = filters_found[0] if filters_found else (None, "", None)
    transfer_functions, realizations, filters, explicit, command_path = {}, {}, {}, [], {}
    for j, delta, command in zip(surfaces, sig.surfaces, commands, strict=True):
        k, zeta, omega = p[f"k_{j}"], p[f"zeta_{j}"], p[f"omega_{j}"]
        actuator_input = sp.Symbol(f"{j}_actuator_input", real=True)
        transfer_functions[j] = k * omega**2 / (s_lap**2 + 2 * zeta * omega * s_lap + omega**2)
        realizations[j] = state_space.realize(
            transfer_functions[j], s_lap, actuator_input, [delta.name, delta.rate.name]
        )
        explicit += list(zip(realizations[j].states, realizations[j].derivatives, strict=True))
        if filter_tf is not None:
            order = sp.Poly(sp.fraction(sp.together(filter_tf))[1], s_lap).degree()
            filters[j] = state_space.realize(
                filter_tf, s_lap, command, [f"{stem}_{j}_{i}" for i in range(1, order + 1)], time_scale
            )
            explicit += list(zip(filters[j].states, filters[j].derivatives, strict=True))
            command_path[actuator_input] = filters[j].output
        else:
            command_path[actuator_input] = command
    return Actuators(
        s_lap, commands, transfer_functions, realizations, filter_tf, filters, tuple(explicit), command_path
    )


# --------------------------------------------------------------------------- turbulence (Eq 24)


@dataclass(frozen=True)
class Turbulence:
    """Eq 24: the filter from unit white noise η to w_g (and ẇ_g)."""

    transfer_function: sp.Expr
    realization: state_space.Realization
    noise: sp.Symbol


def turbulence_stage(d: Declarations, s_lap: sp.Symbol) -> Turbulence:
    p = d.parameters
    beta = p["beta_p"] * 2 * sp.pi * p["L_t"] / p["V_ref"]
    gamma = p["gamma_p"] * 2 * sp.pi * p["L_t"] / p["V_ref"]
    eta = sp.Symbol(NOISE_INPUT, real=True)
    tf = p["alpha_t"] * (1 + beta * s_lap / (2 * sp.pi)) / (1 + gamma * s_lap / (2 * sp.pi)) ** 2
    return Turbulence(tf, state_space.realize(tf, s_lap, eta, ["turbulence_1", "turbulence_2"]), eta)


# --------------------------------------------------------------------------- lags


@dataclass(frozen=True)
class Lags:
    """Lag states of the circulatory forces (from the augmentations; none in the paper's model)."""

    states: tuple[sp.Symbol, ...]
    explicit: tuple[tuple[sp.Symbol, sp.Expr], ...]
    direction: sp.Matrix | None
    force: sp.Expr


def lag_stage(d: Declarations, ae: Aerodynamics) -> Lags:
    alpha = sp.expand(to_plain(ae.angle_of_attack, d.signals.all).xreplace({d.conditions["theta_t"]: 0}))
    found = [t for a in d.augmentations if (t := a.lags(d, alpha, d.conditions["velocity_fps"])) is not None]
    if not found:
        return Lags((), (), None, sp.Integer(0))
    states = tuple(s for t in found for s in t.states)
    explicit = tuple(pair for t in found for pair in zip(t.states, t.derivatives, strict=True))
    return Lags(states, explicit, ae.eq18["Q_thetaT"], sum((t.force for t in found), sp.Integer(0)))


# --------------------------------------------------------------------------- sensors (Eq 25)


@dataclass(frozen=True)
class Sensors:
    """Eq 25: accelerometers in g, positive up, z̈(d) = −(ḧ + d θ̈)/g plus what
    augmentations add at the sensor; and the pitch and plunge outputs."""

    accelerations: dict[str, sp.Expr]
    outputs: tuple[tuple[str, sp.Expr], ...]
    units: dict[str, str]


def sensor_stage(d: Declarations) -> Sensors:
    p, sig = d.parameters, d.signals
    accelerations = {}
    for sensor in d.system.sensors:
        down = sig.plunge.acceleration + p[f"d_{sensor.name}"] * sig.pitch.acceleration
        gain = sp.Integer(1)
        for a in d.augmentations:
            down += a.sensor_motion(d, sensor)
            gain *= a.sensor_gain(d, sensor)
        accelerations[sensor.name] = -gain * down / p["g"]
    outputs = (*accelerations.items(), ("pitch", sig.pitch.value), ("plunge", sig.plunge.value))
    units = dict.fromkeys(accelerations, "g") | dict(MOTION_OUTPUTS)
    return Sensors(accelerations, outputs, units)


# --------------------------------------------------------------------------- assembly


@dataclass(frozen=True)
class Assembly:
    """The complete linear model: Eq 22 driven by actuators and turbulence,
    with lags and sensors, as a descriptor; and the aeroelastic states (those
    whose dynamics change with q̄: the wing's and any coupled to it)."""

    full: state_space.Descriptor
    aeroelastic_states: tuple[str, ...]


def assembly_stage(
    d: Declarations, ae: Aerodynamics, act: Actuators, turb: Turbulence, lags: Lags, sensors: Sensors
) -> Assembly:
    sig = d.signals
    mechanical = ae.eq22.residual
    if lags.direction is not None:
        mechanical = mechanical - lags.direction * lags.force
    explicit = [*act.explicit]
    explicit += list(zip(turb.realization.states, turb.realization.derivatives, strict=True))
    explicit += list(lags.explicit)
    drive = {
        delta.acceleration: act.realizations[j].output_acceleration
        for j, delta in zip(d.system.surface_names, sig.surfaces, strict=True)
    }
    drive[sig.gust.value] = turb.realization.output
    drive[sig.gust.rate] = turb.realization.output_rate

    def driven(expr):
        return sp.expand(expr.xreplace(drive).xreplace(act.command_path))

    full = state_space.descriptor(
        sig.wing,
        driven(mechanical),
        [(state, driven(rhs)) for state, rhs in explicit],
        [*act.commands, turb.noise],
        list(sensors.outputs),
    )
    seeds = [s.rate.name for s in sig.wing] + [s.name for s in sig.wing]
    return Assembly(full, state_space.coupled_states(full, seeds, d.conditions["q_psf"]))


# --------------------------------------------------------------------------- the derivation


def nonlinear_rows(d: Declarations, st: Structure, ae: Aerodynamics) -> sp.Matrix:
    """The equations before the small-angle step, for checking the
    linearization: Lagrange rows with δ = δ_c, Eq 11 damping, Eq 17 forces."""
    sig = d.signals
    wing_rows = sp.Matrix(st.lagrange_rows[: len(sig.wing), :])
    return sp.expand(st.lumped.rewrite(to_plain(wing_rows, sig.all)) - st.damping_forces - ae.aero_forces)


@dataclass(frozen=True)
class Derivation:
    """Every stage of the derivation, as SymPy objects (see the module docstring)."""

    declarations: Declarations
    structure: Structure
    aerodynamics: Aerodynamics
    actuators: Actuators
    turbulence: Turbulence
    lags: Lags
    sensors: Sensors
    assembly: Assembly
    nonlinear_rows: sp.Matrix | None

    # The quantities most callers need, named as before the stages.
    @property
    def system(self) -> System:
        return self.declarations.system

    @property
    def parameters(self) -> SymbolTable:
        return self.declarations.parameters

    @property
    def augmentation_parameters(self) -> SymbolTable:
        return self.declarations.augmentation_parameters

    @property
    def body_parameters(self) -> SymbolTable:
        return self.declarations.body_parameters

    @property
    def conditions(self) -> SymbolTable:
        return self.declarations.conditions

    @property
    def signals(self) -> Signals:
        return self.declarations.signals

    @property
    def eq18(self) -> SecondOrderForm:
        return self.aerodynamics.eq18

    @property
    def eq22(self) -> Perturbation:
        return self.aerodynamics.eq22

    @property
    def full(self) -> state_space.Descriptor:
        return self.assembly.full

    @property
    def laplace(self) -> sp.Symbol:
        return self.actuators.laplace

    @property
    def augmented(self) -> bool:
        return bool(self.declarations.augmentations)

    @property
    def label(self) -> str:
        """The augmentations in words, or "the paper's model"."""
        return ", ".join(a.label for a in self.declarations.augmentations) or "the paper's model"

    def latex_names(self) -> dict[sp.Symbol, str]:
        names = {}
        for table in (self.parameters, self.conditions, self.body_parameters):
            names |= table.latex_names()
        names |= kinematics.signal_latex_names(self.signals.all)
        return names


def derive(
    system: System | None = None, *, augmentations: tuple[AugmentationSpec, ...] = (), nonlinear: bool = True
) -> Derivation:
    """Run the derivation of Eqs 1–25 for a system (default: the shipped
    ``bact-system.toml``) with its augmentations and any further
    ``augmentations``; ``nonlinear=False`` skips the nonlinear rows."""
    system = system or load_system()
    if augmentations:
        system = system.with_augmentations(*augmentations)
    d = declare(system)
    st = _structure_cached(structural_key(d))
    ae = aerodynamic_stage(d, st)
    act = actuator_stage(d)
    turb = turbulence_stage(d, act.laplace)
    lags = lag_stage(d, ae)
    sensors = sensor_stage(d)
    assembly = assembly_stage(d, ae, act, turb, lags, sensors)
    rows = nonlinear_rows(d, st, ae) if nonlinear else None
    return Derivation(d, st, ae, act, turb, lags, sensors, assembly, rows)
