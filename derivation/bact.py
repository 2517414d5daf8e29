"""The BACT system declared with the symbolic machinery, and its derivation.

What is stated here by hand is what the paper assumes: the bodies and their
geometry, the springs, the damping form, the angle of attack (Eq 1) and the
coefficient model (Eqs 15–16), the actuator and turbulence transfer
functions (Eqs 23–24) and the sensor kinematics (Eq 25). Everything from
Eq 6 on is derived by ``derive()``.

Signs: h plunge positive down, θ pitch positive nose up, δ surface rotation
positive trailing edge down, x aft of the shear center, lift positive up.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field

import sympy as sp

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

SURFACES = ("te", "us", "ls")
SURFACE_LATEX = {"te": r"\mathrm{TE}", "us": r"\mathrm{US}", "ls": r"\mathrm{LS}"}
SENSORS = ("lei", "leo", "tei", "teo")
SENSOR_LATEX = {name: rf"\mathrm{{{name.upper()}}}" for name in SENSORS}
OUTBOARD_SENSORS = ("leo", "teo")


def declare_parameters() -> SymbolTable:
    """Parameters of the generated numeric model (Tables 1–5), in vector order."""
    p = SymbolTable()
    p.declare("m", "m", "slug", "plunge generalized mass (all bodies)")
    p.declare("I_theta", r"I_{\theta}", "slug ft^2", "pitch inertia about the shear center")
    p.declare("s_htheta", r"s_{h\theta}", "slug ft", "plunge-pitch inertial coupling")
    for j in SURFACES:
        p.declare(
            f"s_hdelta_{j}",
            rf"s_{{h\delta_{{{SURFACE_LATEX[j]}}}}}",
            "slug ft",
            f"plunge-{j.upper()} coupling",
        )
        p.declare(
            f"s_thetadelta_{j}",
            rf"s_{{\theta\delta_{{{SURFACE_LATEX[j]}}}}}",
            "slug ft^2",
            f"pitch-{j.upper()} coupling",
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
    for j in SURFACES:
        s = SURFACE_LATEX[j]
        p.declare(f"C_Ldelta_{j}", rf"C_{{L_{{\delta_{{{s}}}}}}}", "1/rad", f"{j.upper()} lift effectiveness")
        p.declare(f"C_Mdelta_{j}", rf"C_{{M_{{\delta_{{{s}}}}}}}", "1/rad", f"{j.upper()} moment effectiveness")
        p.declare(
            f"C_Ldeltadot_{j}",
            rf"C_{{L_{{\dot{{\delta}}_{{{s}}}}}}}",
            "1/rad",
            f"{j.upper()} rate lift effectiveness",
        )
        p.declare(
            f"C_Mdeltadot_{j}",
            rf"C_{{M_{{\dot{{\delta}}_{{{s}}}}}}}",
            "1/rad",
            f"{j.upper()} rate moment effectiveness",
        )
    for j in SURFACES:
        s = SURFACE_LATEX[j]
        p.declare(f"k_{j}", rf"k_{{{s}}}", "deg/deg", f"{j.upper()} actuator gain")
        p.declare(f"zeta_{j}", rf"\zeta_{{{s}}}", "-", f"{j.upper()} actuator damping ratio")
        p.declare(f"omega_{j}", rf"\omega_{{{s}}}", "rad/s", f"{j.upper()} actuator frequency")
    p.declare("alpha_t", r"\alpha_{t}", "fps", "turbulence gain")
    p.declare("beta_p", r"\beta_{p}", "-", "turbulence zero parameter")
    p.declare("gamma_p", r"\gamma_{p}", "-", "turbulence pole parameter")
    p.declare("L_t", "L_{t}", "ft", "turbulence length scale")
    p.declare("V_ref", "V", "fps", "turbulence reference speed")
    for sensor in SENSORS:
        p.declare(
            f"d_{sensor}",
            rf"d_{{{SENSOR_LATEX[sensor]}}}",
            "ft",
            f"{sensor.upper()} accelerometer, aft of the shear center",
        )
    return p


def declare_conditions() -> SymbolTable:
    """Test conditions: arguments of the generated functions, not parameters."""
    c = SymbolTable()
    c.declare("q_psf", r"\bar{q}", "psf", "dynamic pressure")
    c.declare("velocity_fps", "U", "fps", "freestream speed")
    c.declare("theta_t", r"\theta_{T}", "rad", "turntable angle")
    return c


def declare_body_parameters() -> SymbolTable:
    """Parameters of the individual rigid bodies (Figure 4); they reach the
    numeric model only through the lumped parameters of Eq 7."""
    b = SymbolTable()
    b.declare("m_1", "m_{1}", "slug", "wing/PAPA mass")
    b.declare("I_1", "I_{1}", "slug ft^2", "wing/PAPA inertia about its c.g.")
    b.declare("e_1", "e_{1}", "ft", "wing/PAPA c.g. aft of the shear center")
    for j in SURFACES:
        s = SURFACE_LATEX[j]
        b.declare(f"m_{j}", rf"m_{{{s}}}", "slug", f"{j.upper()} mass")
        b.declare(f"I_{j}", rf"I_{{{s}}}", "slug ft^2", f"{j.upper()} inertia about its c.g.")
        b.declare(f"e_{j}", rf"e_{{{s}}}", "ft", f"{j.upper()} hinge aft of the shear center")
        b.declare(f"r_{j}", rf"r_{{{s}}}", "ft", f"{j.upper()} c.g. aft of its hinge")
    for j in SURFACES:
        b.declare(
            f"K_delta_{j}",
            rf"K_{{\delta_{{{SURFACE_LATEX[j]}}}}}",
            "ft lb/rad",
            f"{j.upper()} actuator support stiffness",
        )
    for j in SURFACES:
        b.declare(
            f"I_delta_{j}",
            rf"I_{{\delta_{{{SURFACE_LATEX[j]}}}}}",
            "slug ft^2",
            f"{j.upper()} inertia about its hinge",
        )
    b.declare("epsilon", r"\varepsilon", "rad/(ft lb)", "inverse actuator stiffness")
    return b


@dataclass(frozen=True)
class Augmentations:
    """Physical effects added to the paper's model, each an extra term,
    coordinate or element of the derivation (the discrepancy workflow's
    catalog). Every one reduces to the paper's model at its neutral values.

    - ``effectiveness``: a factor κ on each control derivative C_Lδ, C_Mδ of
      each surface (Eqs 15–16); neutral κ = 1.
    - ``structural_mode``: a further flexible mode ξ with modal mass μ,
      frequency f_ξ and damping ζ_ξ. Its shape at the aerodynamic section,
      (φ_h + φ_θ x) ξ, gives its generalized aerodynamic force by virtual
      work and its angle of attack; the accelerometers see it with the shape
      at their own span station, (φ_h,i + φ_θ,i x) inboard (LEI, TEI) and
      (φ_h,o + φ_θ,o x) outboard (LEO, TEO), since a wing mode varies along
      the span; neutral φ = 0.
    - ``delay_order``: a pure delay τ in every command path, as a Padé
      approximant of this order (0: none); neutral τ → 0.
    - ``circulatory_lags``: lag states of the circulatory (α) part of the
      aerodynamic forces, C(s̄) = 1 − Σ A_i s̄/(s̄ + b_i) with s̄ = s c/(2U)
      (R. T. Jones form; 0: quasi-steady); neutral A_i = 0.
    """

    effectiveness: bool = False
    structural_mode: bool = False
    delay_order: int = 0
    circulatory_lags: int = 0

    def union(self, other: Augmentations) -> Augmentations:
        return Augmentations(
            self.effectiveness or other.effectiveness,
            self.structural_mode or other.structural_mode,
            max(self.delay_order, other.delay_order),
            max(self.circulatory_lags, other.circulatory_lags),
        )

    @property
    def label(self) -> str:
        parts = []
        if self.effectiveness:
            parts.append("effectiveness")
        if self.structural_mode:
            parts.append("structural mode")
        if self.delay_order:
            parts.append(f"delay (Padé {self.delay_order})")
        if self.circulatory_lags:
            parts.append(f"{self.circulatory_lags} circulatory lag(s)")
        return ", ".join(parts) or "the paper's model"


def declare_augmentation_parameters(augmentations: Augmentations) -> SymbolTable:
    """Parameters that augmentations add, after the paper's in vector order."""
    a = SymbolTable()
    if augmentations.effectiveness:
        for j in SURFACES:
            s = SURFACE_LATEX[j]
            a.declare(f"factor_CL_{j}", rf"\kappa_{{L,{s}}}", "-", f"{j.upper()} lift effectiveness factor")
            a.declare(f"factor_CM_{j}", rf"\kappa_{{M,{s}}}", "-", f"{j.upper()} moment effectiveness factor")
    if augmentations.structural_mode:
        a.declare("mode_frequency_hz", r"f_{\xi}", "Hz", "further structural mode: frequency")
        a.declare("mode_damping_ratio", r"\zeta_{\xi}", "-", "further structural mode: damping ratio")
        a.declare("mode_mass", r"\mu_{\xi}", "slug", "further structural mode: modal mass")
        a.declare(
            "mode_phi_h", r"\phi_{h}", "ft/ft", "aerodynamic mode shape: downward motion of the shear center per unit ξ"
        )
        a.declare("mode_phi_theta", r"\phi_{\theta}", "rad/ft", "aerodynamic mode shape: nose-up rotation per unit ξ")
        for station, latex in (("inboard", "i"), ("outboard", "o")):
            a.declare(
                f"mode_phi_h_{station}", rf"\phi_{{h,{latex}}}", "ft/ft", f"mode shape at the {station} sensors: plunge"
            )
            a.declare(f"mode_phi_theta_{station}", rf"\phi_{{\theta,{latex}}}", "rad/ft",
                      f"mode shape at the {station} sensors: pitch")  # fmt: skip
    if augmentations.delay_order:
        a.declare("delay_s", r"\tau", "s", "pure delay in every command path")
    for i in range(1, augmentations.circulatory_lags + 1):
        a.declare(f"lag_amplitude_{i}", rf"A_{{{i}}}", "-", f"circulatory lag {i}: amplitude")
        a.declare(f"lag_pole_{i}", rf"b_{{{i}}}", "-", f"circulatory lag {i}: reduced pole (on the semichord)")
    return a


@dataclass(frozen=True)
class Signals:
    """The time signals of the system."""

    plunge: Signal
    pitch: Signal
    surfaces: tuple[Signal, ...]
    commands: tuple[Signal, ...]
    gust: Signal
    mode: Signal | None = None

    @property
    def wing(self) -> tuple[Signal, ...]:
        """The coordinates kept after the stiff-actuator step."""
        return (self.plunge, self.pitch) + ((self.mode,) if self.mode else ())

    @property
    def coordinates(self) -> tuple[Signal, ...]:
        return (*self.wing, *self.surfaces)

    @property
    def all(self) -> tuple[Signal, ...]:
        return (*self.coordinates, *self.commands, self.gust)


def declare_signals(structural_mode: bool = False) -> Signals:
    return Signals(
        plunge=signal("h", "h"),
        pitch=signal("theta", r"\theta"),
        surfaces=tuple(signal(f"delta_{j}", rf"\delta_{{{SURFACE_LATEX[j]}}}") for j in SURFACES),
        commands=tuple(signal(f"delta_c_{j}", rf"\delta_{{c,{SURFACE_LATEX[j]}}}") for j in SURFACES),
        gust=signal("w_g", "w_{g}"),
        mode=signal("xi", r"\xi") if structural_mode else None,
    )


@dataclass(frozen=True)
class _Structure:
    """The structural stage: bodies to the stiff-actuator wing rows."""

    bodies: tuple[kinematics.RigidBody, ...]
    gravity_vector: sp.Matrix
    kinetic: sp.Expr
    gravitational: sp.Expr
    strain: sp.Expr
    lagrange_rows: sp.Matrix
    eq6: dict[str, sp.Matrix]
    lumped: LumpedParameters
    eq6_lumped: dict[str, sp.Matrix]
    stiff: reduction.StiffActuatorLimit
    eq9: dict[str, sp.Matrix]
    damping_work: sp.Expr
    damping_forces: sp.Matrix
    damping_rates: sp.Matrix


@dataclass(frozen=True)
class Derivation(_Structure):
    """Every intermediate result of the derivation, as SymPy objects: the
    structural stage's (``_Structure``) and those below."""

    parameters: SymbolTable
    conditions: SymbolTable
    body_parameters: SymbolTable
    signals: Signals
    positions: dict[str, sp.Matrix]
    velocities: dict[str, sp.Matrix]
    pressure: PressureWork
    angle_of_attack: sp.Expr
    lift: sp.Expr
    moment: sp.Expr
    aero_forces: sp.Matrix
    eq17: dict[str, sp.Matrix]
    eq18: SecondOrderForm
    eq22: Perturbation
    wing_descriptor: state_space.Descriptor
    actuators: dict[str, state_space.Realization]
    actuator_tf: dict[str, sp.Expr]
    turbulence: state_space.Realization
    turbulence_tf: sp.Expr
    sensor_outputs: dict[str, sp.Expr]
    full: state_space.Descriptor
    nonlinear_rows: sp.Matrix | None
    laplace: sp.Symbol
    augmentations: Augmentations = field(default_factory=Augmentations)
    augmentation_parameters: SymbolTable = field(default_factory=SymbolTable)
    delays: dict[str, state_space.Realization] = field(default_factory=dict)
    delay_tf: sp.Expr | None = None
    circulatory_direction: sp.Matrix | None = None
    lag_states: tuple[sp.Symbol, ...] = ()

    def latex_names(self) -> dict[sp.Symbol, str]:
        names = {}
        for table in (self.parameters, self.conditions, self.body_parameters):
            names |= table.latex_names()
        names |= kinematics.signal_latex_names(self.signals.all)
        return names


def _structural_stage(p: SymbolTable, body: SymbolTable, cond: SymbolTable, sig: Signals) -> _Structure:
    """Kinematics, energies (Eqs 2–4), Lagrange (Eqs 5–6), lumped parameters
    (Eq 7), stiff actuators (Eqs 8–9) and damping (Eq 11)."""
    h, theta, theta_t = sig.plunge, sig.pitch, cond["theta_t"]

    # Kinematics: inertial frame at the undeformed shear center; wing frame
    # moved down by h and turned nose up by θ; one frame per surface hinge.
    inertial = kinematics.inertial_frame()
    wing_frame = kinematics.translated_frame("wing", inertial, h.function, theta.function)
    bodies = [kinematics.RigidBody("wing", wing_frame, body["m_1"], body["I_1"], body["e_1"])]
    for j, delta in zip(SURFACES, sig.surfaces, strict=True):
        frame = wing_frame.child(j, body[f"e_{j}"], delta.function)
        bodies.append(kinematics.RigidBody(j, frame, body[f"m_{j}"], body[f"I_{j}"], body[f"r_{j}"]))

    # Energies (Eqs 2–4). Gravity: the component along the plunge axis,
    # g cos θ_T, as the paper's Eq 3 (the chordwise component is carried by
    # the PAPA's fore-aft stiffening and does no work to first order).
    gravity_vector = sp.Matrix([0, p["g"] * sp.cos(theta_t)])
    kinetic = energies.kinetic_energy(bodies)
    gravitational = energies.gravitational_potential(bodies, gravity_vector)
    springs = [energies.Spring("plunge", p["K_h"], h.function), energies.Spring("pitch", p["K_theta"], theta.function)]
    for j, delta, command in zip(SURFACES, sig.surfaces, sig.commands, strict=True):
        springs.append(energies.Spring(j, body[f"K_delta_{j}"], delta.function - command.function))
    if sig.mode is not None:
        # A further normal mode: modal mass μ, stiffness μ (2π f_ξ)², no
        # inertial coupling to the rigid-body coordinates (orthogonality).
        mode_omega = 2 * sp.pi * p["mode_frequency_hz"]
        kinetic += sp.Rational(1, 2) * p["mode_mass"] * sig.mode.d1**2
        springs.append(energies.Spring("mode", p["mode_mass"] * mode_omega**2, sig.mode.function))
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
    first_surface = len(sig.wing)
    entries = [(p["m"], 0, 0), (p["s_htheta"], 0, 1), (p["I_theta"], 1, 1)]
    for k, j in enumerate(SURFACES, start=first_surface):
        entries += [(p[f"s_hdelta_{j}"], 0, k), (p[f"s_thetadelta_{j}"], 1, k), (body[f"I_delta_{j}"], k, k)]
    inertial_parameters = [body[n] for n in ("m_1", "I_1", "e_1")]
    inertial_parameters += [body[f"{n}_{j}"] for j in SURFACES for n in ("m", "I", "e", "r")]
    lumped = lump(mass_matrix, entries, inertial_parameters)
    eq6_lumped = {name: lumped.rewrite(matrix) for name, matrix in eq6.items()}

    # Eqs 8–9: stiff actuators, K_δ⁻¹ = ε → 0: δ = δ_c and the surface rows go.
    stiff = reduction.stiff_actuator_limit(
        lumped.rewrite(small),
        [s.name for s in coordinates],
        [
            (delta.name, delta.value, command.value, body[f"K_delta_{j}"])
            for j, delta, command in zip(SURFACES, sig.surfaces, sig.commands, strict=True)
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
    if sig.mode is not None:
        modal.append(2 * p["mode_damping_ratio"] * 2 * sp.pi * p["mode_frequency_hz"])
    damping_rates = sp.diag(*modal)
    damping_work = viscous_virtual_work(wing_mass * damping_rates, [s.rate for s in sig.wing], virtual)
    damping_forces = generalized_forces(damping_work, virtual)
    return _Structure(
        tuple(bodies), gravity_vector, kinetic, gravitational, strain, rows, eq6, lumped, eq6_lumped, stiff, eq9,
        damping_work, damping_forces, damping_rates,
    )  # fmt: skip


@functools.cache
def _structural_stage_cached(structural_mode: bool) -> _Structure:
    """The structural stage depends on the augmentations only through the
    further mode; derivations in one process share it (SymPy symbols are
    equal by name and assumptions)."""
    augmentations = Augmentations(structural_mode=structural_mode)
    p = declare_parameters().merged(declare_augmentation_parameters(augmentations))
    return _structural_stage(p, declare_body_parameters(), declare_conditions(), declare_signals(structural_mode))


def _coefficient_model(p, aug, sig, q_bar, speed, alpha, alpha_rate, pitch_rate):
    """Eqs 15–16: lift (up) and nose-up moment about the shear center;
    ``pitch_rate`` is the section's (θ̇, plus the further mode's twist rate)."""
    surfaces = list(zip(SURFACES, sig.surfaces, strict=True))
    factor_L = {j: p[f"factor_CL_{j}"] if aug.effectiveness else 1 for j in SURFACES}
    factor_M = {j: p[f"factor_CM_{j}"] if aug.effectiveness else 1 for j in SURFACES}
    lift = aerodynamics.coefficient_resultant(
        q_bar, p["S"], 1, p["c"], speed, p["C_L0"],
        static_terms=[Term(p["C_Lalpha"], alpha)]
        + [Term(factor_L[j] * p[f"C_Ldelta_{j}"], d.function) for j, d in surfaces],
        rate_terms=[Term(p["C_Lalphadot"], alpha_rate), Term(p["C_Lq"], pitch_rate)]
        + [Term(p[f"C_Ldeltadot_{j}"], d.d1) for j, d in surfaces],
    )  # fmt: skip
    moment = aerodynamics.coefficient_resultant(
        q_bar, p["S"], p["c"], p["c"], speed, p["C_M0"],
        static_terms=[Term(p["C_Malpha"], alpha)]
        + [Term(factor_M[j] * p[f"C_Mdelta_{j}"], d.function) for j, d in surfaces],
        rate_terms=[Term(p["C_Malphadot"], alpha_rate), Term(p["C_Mq"], pitch_rate)]
        + [Term(p[f"C_Mdeltadot_{j}"], d.d1) for j, d in surfaces],
    )  # fmt: skip
    return lift, moment


def derive(augmentations: Augmentations | None = None, *, nonlinear: bool = True) -> Derivation:
    """Run the derivation of the BACT equations of motion, Eqs 1–25, with
    any ``augmentations``; ``nonlinear=False`` skips the nonlinear rows."""
    aug = augmentations or Augmentations()
    extra = declare_augmentation_parameters(aug)
    p = declare_parameters().merged(extra)
    cond, body = declare_conditions(), declare_body_parameters()
    sig = declare_signals(aug.structural_mode)
    h, theta, mode = sig.plunge, sig.pitch, sig.mode
    q_bar, speed, theta_t = cond["q_psf"], cond["velocity_fps"], cond["theta_t"]
    st = _structural_stage_cached(aug.structural_mode)

    # Eqs 12–14: virtual work of the pressure distribution; the reference
    # point x_p is the shear center, the origin of x.
    x, y = sp.symbols("x y", real=True)
    x_p = sp.Symbol("x_p", real=True)
    pressure = sp.Function("p", real=True)(x, y, kinematics.TIME)
    surfaces_vw = [
        HingedSurface(j, sp.Symbol(f"x_f_{j}", real=True), sp.Symbol(f"c_f_{j}", positive=True),
                      sp.Symbol(f"virtual_delta_{j}", real=True))
        for j in SURFACES
    ]  # fmt: skip
    virtual = virtual_displacements([s.name for s in sig.wing])
    modes = [(virtual[2], p["mode_phi_h"] + p["mode_phi_theta"] * (x - x_p))] if mode else []
    pressure_work = pressure_virtual_work(
        pressure, x, y, -sp.Symbol("c_minus", positive=True), sp.Symbol("c_plus", positive=True),
        sp.Symbol("b", positive=True), x_p, virtual[0], virtual[1], surfaces_vw, modes,
    )  # fmt: skip

    # Eqs 1, 15–16: angle of attack and coefficient aerodynamics. With the
    # further mode the section moves by h + φ_h ξ and turns by θ + φ_θ ξ.
    plunge, pitch = h.function, theta.function
    if mode is not None:
        plunge += p["mode_phi_h"] * mode.function
        pitch += p["mode_phi_theta"] * mode.function
    alpha = aerodynamics.angle_of_attack(theta_t, pitch, plunge, p["l_ref"], speed, sig.gust.function)
    alpha_rate = sp.diff(alpha, kinematics.TIME)
    lift, moment = _coefficient_model(p, aug, sig, q_bar, speed, alpha, alpha_rate, sp.diff(pitch, kinematics.TIME))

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

    # Eq 23: actuators, δ/δ_c = k ω² / (s² + 2ζωs + ω²); states δ, δ̇. With a
    # delay, each actuator is driven by a Padé approximant of e^{−sτ}.
    s_lap = sp.Symbol("s")
    commands = [sp.Symbol(f"{j}_cmd", real=True) for j in SURFACES]
    actuator_inputs = [sp.Symbol(f"{j}_actuator_input", real=True) for j in SURFACES]
    actuators, actuator_tf, delays, delay_tf = {}, {}, {}, None
    explicit: list[tuple[sp.Symbol, sp.Expr]] = []
    command_path = {}
    if aug.delay_order:
        delay_tf = pade_delay(s_lap, p["delay_s"], aug.delay_order)
    for j, delta, command, actuator_input in zip(SURFACES, sig.surfaces, commands, actuator_inputs, strict=True):
        k, zeta, omega = p[f"k_{j}"], p[f"zeta_{j}"], p[f"omega_{j}"]
        actuator_tf[j] = k * omega**2 / (s_lap**2 + 2 * zeta * omega * s_lap + omega**2)
        actuators[j] = state_space.realize(actuator_tf[j], s_lap, actuator_input, [delta.name, delta.rate.name])
        explicit += list(zip(actuators[j].states, actuators[j].derivatives, strict=True))
        if delay_tf is not None:
            names = [f"delay_{j}_{i}" for i in range(1, aug.delay_order + 1)]
            delays[j] = state_space.realize(delay_tf, s_lap, command, names)
            explicit += list(zip(delays[j].states, delays[j].derivatives, strict=True))
            command_path[actuator_input] = delays[j].output
        else:
            command_path[actuator_input] = command

    # Eq 24: turbulence filter from unit white noise η to w_g.
    beta = p["beta_p"] * 2 * sp.pi * p["L_t"] / p["V_ref"]
    gamma = p["gamma_p"] * 2 * sp.pi * p["L_t"] / p["V_ref"]
    eta = sp.Symbol("eta", real=True)
    turbulence_tf = p["alpha_t"] * (1 + beta * s_lap / (2 * sp.pi)) / (1 + gamma * s_lap / (2 * sp.pi)) ** 2
    turbulence = state_space.realize(turbulence_tf, s_lap, eta, ["turbulence_1", "turbulence_2"])
    explicit += list(zip(turbulence.states, turbulence.derivatives, strict=True))

    # Circulatory lags: the α part of the forces, ∂Q/∂α = Q_θT of Eq 18, sees
    # C(s̄) α̃ instead of α̃, with states ẋ_i = −λ_i x_i + α̃, λ_i = b_i 2U/c:
    # C α̃ − α̃ = Σ A_i (λ_i x_i − α̃).
    mechanical = eq22.residual
    lag_states: tuple[sp.Symbol, ...] = ()
    circulatory = None
    if aug.circulatory_lags:
        circulatory = eq18["Q_thetaT"]
        alpha_dynamic = sp.expand(to_plain(alpha, sig.all).xreplace({theta_t: 0}))
        lag_states = tuple(sp.Symbol(f"lag_{i}", real=True) for i in range(1, aug.circulatory_lags + 1))
        lag_force = sp.Integer(0)
        for i, state in enumerate(lag_states, start=1):
            rate = p[f"lag_pole_{i}"] * 2 * speed / p["c"]
            explicit.append((state, -rate * state + alpha_dynamic))
            lag_force += p[f"lag_amplitude_{i}"] * (rate * state - alpha_dynamic)
        mechanical = mechanical - circulatory * lag_force

    # Eq 25: accelerometers in g, positive up: z̈(d) = −(ḧ + d θ̈)/g, plus the
    # further mode's motion at the sensor.
    sensor_outputs = {}
    for sensor in SENSORS:
        d = p[f"d_{sensor}"]
        down = h.acceleration + d * theta.acceleration
        if mode is not None:
            suffix = "_outboard" if sensor in OUTBOARD_SENSORS else "_inboard"
            down += (p[f"mode_phi_h{suffix}"] + p[f"mode_phi_theta{suffix}"] * d) * mode.acceleration
        sensor_outputs[sensor] = -down / p["g"]

    # The complete linear model: Eq 22 driven by actuators and turbulence.
    drive = {
        delta.acceleration: actuators[j].output_acceleration for j, delta in zip(SURFACES, sig.surfaces, strict=True)
    }
    drive[sig.gust.value] = turbulence.output
    drive[sig.gust.rate] = turbulence.output_rate

    def driven(expr):
        return sp.expand(expr.xreplace(drive).xreplace(command_path))

    mechanical = driven(mechanical)
    explicit = [(state, driven(rhs)) for state, rhs in explicit]
    outputs = [(sensor, expr) for sensor, expr in sensor_outputs.items()]
    outputs += [("pitch", theta.value), ("plunge", h.value)]
    full = state_space.descriptor(sig.wing, mechanical, explicit, [*commands, eta], outputs)

    # The nonlinear equations (before the small-angle step), for checking
    # the linearization: Lagrange rows with δ = δ_c, Eq 11 damping, Eq 17 forces.
    nonlinear_rows = None
    if nonlinear:
        nonlinear_lumped = st.lumped.rewrite(to_plain(st.lagrange_rows, sig.all))
        surface_rows = range(len(sig.wing), len(sig.coordinates))
        wing_part = sp.Matrix([nonlinear_lumped[i] for i in range(len(sig.coordinates)) if i not in surface_rows])
        nonlinear_rows = sp.expand(wing_part - st.damping_forces - aero_forces)

    return Derivation(
        **{f.name: getattr(st, f.name) for f in dataclasses.fields(_Structure)},
        parameters=p, conditions=cond, body_parameters=body, signals=sig,
        positions=kinematics.positions(st.bodies), velocities=kinematics.velocities(st.bodies),
        pressure=pressure_work, angle_of_attack=alpha, lift=lift, moment=moment, aero_forces=aero_forces,
        eq17=eq17, eq18=eq18, eq22=eq22, wing_descriptor=wing_descriptor, actuators=actuators,
        actuator_tf=actuator_tf, turbulence=turbulence, turbulence_tf=turbulence_tf,
        sensor_outputs=sensor_outputs, full=full, nonlinear_rows=nonlinear_rows, laplace=s_lap,
        augmentations=aug, augmentation_parameters=extra, delays=delays, delay_tf=delay_tf,
        circulatory_direction=circulatory, lag_states=lag_states,
    )  # fmt: skip


def pade_delay(s: sp.Symbol, delay: sp.Expr, order: int) -> sp.Expr:
    """The [order/order] Padé approximant of e^{−sτ}:
    Σ c_k (−sτ)^k / Σ c_k (sτ)^k with c_k = (2n−k)! n! / ((2n)! k! (n−k)!)."""
    n = order
    f = sp.factorial
    coefficients = [f(2 * n - k) * f(n) / (f(2 * n) * f(k) * f(n - k)) for k in range(n + 1)]
    numerator = sum(c * (-s * delay) ** k for k, c in enumerate(coefficients))
    denominator = sum(c * (s * delay) ** k for k, c in enumerate(coefficients))
    return numerator / denominator
