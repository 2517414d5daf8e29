"""Augmentations of the derivation: physical effects the paper's model leaves
out, each one object that hooks into the stages of ``bact.derive``.

An augmentation declares its parameters and implements the hooks of the
stages it changes; every other hook adds nothing. At its neutral parameter
values each one reduces to the paper's model. They are switched on in the
system file's ``[augmentations]`` table (ids as in ``REGISTRY``), and the
discrepancy catalog names the one each effect needs.

Hooks, by stage (``d`` is the stage's ``Declarations``):

- ``declare(system)``: the parameters it adds;
- ``coordinates()``: further generalized coordinates (time signals);
- ``structure(d)``: kinetic energy, springs and modal damping of its coordinates;
- ``section_motion(d)``: downward motion and nose-up rotation it adds at the aerodynamic section;
- ``pressure_modes(d, x, x_p, virtual)``: virtual displacements (δξ, shape φ(x)) for the pressure's work;
- ``control_factors(d)``: factors on the control derivatives, by (coefficient, surface);
- ``command_filter(d, s)``: a transfer function in every command path, the stem of its state names and
  the time scale it is realized in (None: none);
- ``lags(d, alpha, speed)``: lag states of the circulatory forces;
- ``sensor_motion(d, sensor)``: downward acceleration it adds at an accelerometer;
- ``sensor_gain(d, sensor)``: a factor on what an accelerometer reads (its calibration).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import sympy as sp

from bact_symbolic.derivation.system import AugmentationSpec, Sensor, System
from bact_symbolic.symbolic import energies
from bact_symbolic.symbolic.kinematics import Signal, signal
from bact_symbolic.symbolic.symbols import SymbolTable

if TYPE_CHECKING:
    from bact_symbolic.derivation.bact import Declarations


@dataclass(frozen=True)
class StructuralTerms:
    """What an augmentation adds to the structural stage: energy terms and,
    per coordinate it adds (in order), the modal damping rate 2ζω (1/s)."""

    kinetic: sp.Expr = sp.S.Zero
    springs: tuple[energies.Spring, ...] = ()
    modal_damping: tuple[sp.Expr, ...] = ()


@dataclass(frozen=True)
class LagTerms:
    """Lag states x_i of the circulatory forces: ẋ_i = ``derivatives[i]``; the
    forces gain ``force`` times the direction ∂Q/∂α (Eq 18's Q_θT)."""

    states: tuple[sp.Symbol, ...]
    derivatives: tuple[sp.Expr, ...]
    force: sp.Expr


class Augmentation:
    """Base: an augmentation that adds nothing. Subclasses set ``ID``,
    ``LABEL`` and ``OPTIONS`` (option → (lowest, highest) integer) and
    override the hooks they need."""

    ID: ClassVar[str] = ""
    LABEL: ClassVar[str] = ""
    OPTIONS: ClassVar[dict[str, tuple[int, int]]] = {}

    def __init__(self, spec: AugmentationSpec):
        self.spec = spec
        self.options = dict(spec.options)

    @property
    def label(self) -> str:
        return self.LABEL

    def declare(self, system: System) -> SymbolTable:
        return SymbolTable()

    def neutral(self, system: System) -> dict[str, float]:
        """Values of its parameters at which the model is the paper's."""
        return {}

    def coordinates(self) -> tuple[Signal, ...]:
        return ()

    def structure(self, d: Declarations) -> StructuralTerms:
        return StructuralTerms()

    def section_motion(self, d: Declarations) -> tuple[sp.Expr, sp.Expr]:
        return sp.Integer(0), sp.Integer(0)

    def pressure_modes(
        self, d: Declarations, x: sp.Symbol, x_p: sp.Symbol, virtual: dict[str, sp.Symbol]
    ) -> list[tuple[sp.Symbol, sp.Expr]]:
        return []

    def control_factors(self, d: Declarations) -> dict[tuple[str, str], sp.Expr]:
        return {}

    def command_filter(self, d: Declarations, s: sp.Symbol) -> tuple[sp.Expr, str, sp.Expr | None] | None:
        return None

    def lags(self, d: Declarations, alpha: sp.Expr, speed: sp.Symbol) -> LagTerms | None:
        return None

    def sensor_motion(self, d: Declarations, sensor: Sensor) -> sp.Expr:
        return sp.Integer(0)

    def sensor_gain(self, d: Declarations, sensor: Sensor) -> sp.Expr:
        return sp.Integer(1)


class ControlEffectiveness(Augmentation):
    """A factor κ on each control derivative C_Lδ, C_Mδ of each surface (Eqs 15–16); neutral κ = 1."""

    ID = "control_effectiveness"
    LABEL = "effectiveness"

    def declare(self, system: System) -> SymbolTable:
        a = SymbolTable()
        for s in system.surfaces:
            a.declare(
                f"factor_CL_{s.name}", rf"\kappa_{{L,{s.latex}}}", "-", f"{s.abbreviation} lift effectiveness factor"
            )
            a.declare(
                f"factor_CM_{s.name}", rf"\kappa_{{M,{s.latex}}}", "-", f"{s.abbreviation} moment effectiveness factor"
            )
        return a

    def neutral(self, system: System) -> dict[str, float]:
        return {f"factor_C{c}_{s.name}": 1.0 for s in system.surfaces for c in "LM"}

    def control_factors(self, d: Declarations) -> dict[tuple[str, str], sp.Expr]:
        p = d.parameters
        factors = {}
        for j in d.system.surface_names:
            factors[("L", j)] = p[f"factor_CL_{j}"]
            factors[("M", j)] = p[f"factor_CM_{j}"]
        return factors


class StructuralMode(Augmentation):
    """A further flexible mode ξ with modal mass μ, frequency f_ξ and damping
    ζ_ξ, orthogonal to pitch and plunge. Its shape at the aerodynamic section,
    (φ_h + φ_θ x) ξ, gives its generalized aerodynamic force by virtual work
    and its angle of attack; the accelerometers see it with the shape of their
    own span station, (φ_h,side + φ_θ,side x) ξ, since a wing mode varies along
    the span. Neutral φ = 0."""

    ID = "structural_mode"
    LABEL = "structural mode"

    def __init__(self, spec: AugmentationSpec):
        super().__init__(spec)
        self.mode = signal("xi", r"\xi", "structural mode")

    def declare(self, system: System) -> SymbolTable:
        a = SymbolTable()
        a.declare("mode_frequency_hz", r"f_{\xi}", "Hz", "further structural mode: frequency", must_be_positive=True)
        a.declare("mode_damping_ratio", r"\zeta_{\xi}", "-", "further structural mode: damping ratio")
        a.declare("mode_mass", r"\mu_{\xi}", "slug", "further structural mode: modal mass", must_be_positive=True)
        a.declare(
            "mode_phi_h", r"\phi_{h}", "ft/ft", "aerodynamic mode shape: downward motion of the shear center per unit ξ"
        )
        a.declare("mode_phi_theta", r"\phi_{\theta}", "rad/ft", "aerodynamic mode shape: nose-up rotation per unit ξ")
        for side in system.sides:
            latex = side[0]
            a.declare(
                f"mode_phi_h_{side}", rf"\phi_{{h,{latex}}}", "ft/ft", f"mode shape at the {side} sensors: plunge"
            )
            a.declare(f"mode_phi_theta_{side}", rf"\phi_{{\theta,{latex}}}", "rad/ft",
                      f"mode shape at the {side} sensors: pitch")  # fmt: skip
        return a

    def neutral(self, system: System) -> dict[str, float]:
        # Shapes zero: the mode is uncoupled; frequency, damping and mass only keep its own pole finite.
        shapes = {f"mode_phi_{dof}_{side}": 0.0 for side in system.sides for dof in ("h", "theta")}
        return {"mode_frequency_hz": 30.0, "mode_damping_ratio": 0.02, "mode_mass": 1.0} | {
            "mode_phi_h": 0.0, "mode_phi_theta": 0.0, **shapes,
        }  # fmt: skip

    def coordinates(self) -> tuple[Signal, ...]:
        return (self.mode,)

    def structure(self, d: Declarations) -> StructuralTerms:
        # A normal mode: modal mass μ, stiffness μ (2π f_ξ)², no inertial
        # coupling to the rigid-body coordinates (orthogonality).
        p = d.parameters
        omega = 2 * sp.pi * p["mode_frequency_hz"]
        return StructuralTerms(
            kinetic=sp.Rational(1, 2) * p["mode_mass"] * self.mode.d1**2,
            springs=(energies.Spring("mode", p["mode_mass"] * omega**2, self.mode.function),),
            modal_damping=(2 * p["mode_damping_ratio"] * 2 * sp.pi * p["mode_frequency_hz"],),
        )

    def section_motion(self, d: Declarations) -> tuple[sp.Expr, sp.Expr]:
        p = d.parameters
        return p["mode_phi_h"] * self.mode.function, p["mode_phi_theta"] * self.mode.function

    def pressure_modes(
        self, d: Declarations, x: sp.Symbol, x_p: sp.Symbol, virtual: dict[str, sp.Symbol]
    ) -> list[tuple[sp.Symbol, sp.Expr]]:
        p = d.parameters
        return [(virtual[self.mode.name], p["mode_phi_h"] + p["mode_phi_theta"] * (x - x_p))]

    def sensor_motion(self, d: Declarations, sensor: Sensor) -> sp.Expr:
        p = d.parameters
        shape = p[f"mode_phi_h_{sensor.side}"] + p[f"mode_phi_theta_{sensor.side}"] * p[f"d_{sensor.name}"]
        return shape * self.mode.acceleration


class TimeDelay(Augmentation):
    """A pure delay τ in every command path, as a Padé approximant of this order; neutral τ → 0."""

    ID = "time_delay"
    LABEL = "delay"
    OPTIONS: ClassVar[dict[str, tuple[int, int]]] = {"order": (1, 6)}

    @property
    def label(self) -> str:
        return f"delay (Padé {self.options['order']})"

    def declare(self, system: System) -> SymbolTable:
        a = SymbolTable()
        a.declare("delay_s", r"\tau", "s", "pure delay in every command path", must_be_positive=True)
        return a

    def neutral(self, system: System) -> dict[str, float]:
        return {"delay_s": 1e-4}  # τ → 0; at τ = 0 the Padé states would be singular

    def command_filter(self, d: Declarations, s: sp.Symbol) -> tuple[sp.Expr, str, sp.Expr | None] | None:
        # realized in t/T, T = τ/r with r the geometric mean of the denominator's roots in sτ,
        # ((2n)!/n!)^(1/n): the companion form in s had entries up to τ^-n (3.7e9 at order 2 and
        # τ = 1e-4 s, 2e30 at order 6), which wrecked Lyapunov solves and margins; now O(r/τ)
        n, delay = self.options["order"], d.parameters["delay_s"]
        r = (sp.factorial(2 * n) / sp.factorial(n)) ** sp.Rational(1, n)
        return pade_delay(s, delay, n), "delay", delay / r


class CirculatoryLags(Augmentation):
    """Lag states of the circulatory (α) part of the aerodynamic forces,
    C(s̄) = 1 − Σ A_i s̄/(s̄ + b_i) with s̄ = s c/(2U) (R. T. Jones form);
    neutral A_i = 0."""

    ID = "circulatory_lags"
    LABEL = "circulatory lags"
    OPTIONS: ClassVar[dict[str, tuple[int, int]]] = {"count": (1, 4)}

    @property
    def label(self) -> str:
        return f"{self.options['count']} circulatory lag(s)"

    def declare(self, system: System) -> SymbolTable:
        a = SymbolTable()
        for i in range(1, self.options["count"] + 1):
            a.declare(f"lag_amplitude_{i}", rf"A_{{{i}}}", "-", f"circulatory lag {i}: amplitude")
            pole = f"circulatory lag {i}: reduced pole (on the semichord)"
            a.declare(f"lag_pole_{i}", rf"b_{{{i}}}", "-", pole, must_be_positive=True)
        return a

    def neutral(self, system: System) -> dict[str, float]:
        count = self.options["count"]
        return {f"lag_amplitude_{i}": 0.0 for i in range(1, count + 1)} | {
            f"lag_pole_{i}": 0.1 for i in range(1, count + 1)
        }

    def lags(self, d: Declarations, alpha: sp.Expr, speed: sp.Symbol) -> LagTerms:
        # The α part of the forces, ∂Q/∂α = Q_θT of Eq 18, sees C(s̄) α̃ instead
        # of α̃, with states ẋ_i = −λ_i x_i + α̃, λ_i = b_i 2U/c:
        # C α̃ − α̃ = Σ A_i (λ_i x_i − α̃).
        p = d.parameters
        states, derivatives, force = [], [], sp.Integer(0)
        for i in range(1, self.options["count"] + 1):
            state = sp.Symbol(f"lag_{i}", real=True)
            rate = p[f"lag_pole_{i}"] * 2 * speed / p["c"]
            states.append(state)
            derivatives.append(-rate * state + alpha)
            force += p[f"lag_amplitude_{i}"] * (rate * state - alpha)
        return LagTerms(tuple(states), tuple(derivatives), force)


class SensorGain(Augmentation):
    """A calibration factor κ on each accelerometer's reading (Eq 25 times κ); neutral κ = 1."""

    ID = "sensor_gain"
    LABEL = "sensor gain"

    def declare(self, system: System) -> SymbolTable:
        a = SymbolTable()
        for sensor in system.sensors:
            a.declare(
                f"gain_{sensor.name}",
                rf"\kappa_{{{sensor.latex}}}",
                "-",
                f"{sensor.abbreviation} accelerometer gain (what it reads per g of acceleration)",
            )
        return a

    def neutral(self, system: System) -> dict[str, float]:
        return {f"gain_{sensor.name}": 1.0 for sensor in system.sensors}

    def sensor_gain(self, d: Declarations, sensor: Sensor) -> sp.Expr:
        return d.parameters[f"gain_{sensor.name}"]


def pade_delay(s: sp.Symbol, delay: sp.Expr, order: int) -> sp.Expr:
    """The [order/order] Padé approximant of e^{−sτ}:
    Σ c_k (−sτ)^k / Σ c_k (sτ)^k with c_k = (2n−k)! n! / ((2n)! k! (n−k)!)."""
    n = order
    f = sp.factorial
    coefficients = [f(2 * n - k) * f(n) / (f(2 * n) * f(k) * f(n - k)) for k in range(n + 1)]
    numerator = sum(c * (-s * delay) ** k for k, c in enumerate(coefficients))
    denominator = sum(c * (s * delay) ** k for k, c in enumerate(coefficients))
    return numerator / denominator


#: Every augmentation, by id, in the order their parameters and states follow the paper's.
REGISTRY: dict[str, type[Augmentation]] = {
    cls.ID: cls for cls in (ControlEffectiveness, StructuralMode, TimeDelay, CirculatoryLags, SensorGain)
}


def canonical_order(specs: tuple[AugmentationSpec, ...]) -> tuple[AugmentationSpec, ...]:
    order = list(REGISTRY)
    return tuple(sorted(specs, key=lambda spec: order.index(spec.id)))


def neutral_values(augmentations: tuple[Augmentation, ...], system: System) -> dict[str, float]:
    values = {}
    for a in augmentations:
        values |= a.neutral(system)
    return values


def instantiate(specs: tuple[AugmentationSpec, ...]) -> tuple[Augmentation, ...]:
    return tuple(REGISTRY[spec.id](spec) for spec in canonical_order(specs))


def spec(augmentation_id: str, **options: int) -> AugmentationSpec:
    """An ``AugmentationSpec`` with every option of the augmentation (defaults: the lowest)."""
    allowed = REGISTRY[augmentation_id].OPTIONS
    unknown = set(options) - set(allowed)
    if unknown:
        raise ValueError(f"{augmentation_id}: unknown option(s) {', '.join(sorted(unknown))}")
    return AugmentationSpec(augmentation_id, tuple((k, options.get(k, low)) for k, (low, _) in allowed.items()))
