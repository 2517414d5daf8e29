"""Planar rigid-body kinematics: time signals, frames and bodies in the x–z plane.

Coordinates are inertial: x aft along the undeformed chord, z **down**
(the sign of the plunge h). A frame rotated by a nose-up angle θ maps a point
at (ξ, ζ) in the frame to ``origin + R(θ) (ξ, ζ)`` with
``R(θ) = [[cos θ, −sin θ], [sin θ, cos θ]]``: points aft of the origin move
down when the nose goes up.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import sympy as sp

TIME = sp.Symbol("t", real=True)


@dataclass(frozen=True)
class Signal:
    """A function of time and the plain symbols that stand for it, its rate
    and its acceleration once the equations are linear (for code and report)."""

    function: sp.Expr
    value: sp.Symbol
    rate: sp.Symbol
    acceleration: sp.Symbol
    latex: str
    label: str = ""

    @property
    def name(self) -> str:
        return self.value.name

    @property
    def d1(self) -> sp.Expr:
        return sp.diff(self.function, TIME)

    @property
    def d2(self) -> sp.Expr:
        return sp.diff(self.function, TIME, 2)


def signal(name: str, latex: str, label: str = "") -> Signal:
    """Declare a time signal ``name(t)`` with plain stand-ins ``name``,
    ``name_dot`` and ``name_ddot``; ``label`` says what it is in words
    ("plunge"), where that differs from the name."""
    return Signal(
        function=sp.Function(name, real=True)(TIME),
        value=sp.Symbol(name, real=True),
        rate=sp.Symbol(f"{name}_dot", real=True),
        acceleration=sp.Symbol(f"{name}_ddot", real=True),
        latex=latex,
        label=label or name,
    )


def to_plain(expr: sp.Expr | sp.MatrixBase, signals: Iterable[Signal]) -> sp.Expr:
    """Replace each signal's function and derivatives by its plain symbols."""
    signals = list(signals)
    for order, attribute in ((2, "acceleration"), (1, "rate")):
        expr = expr.xreplace({sp.Derivative(s.function, (TIME, order)): getattr(s, attribute) for s in signals})
    return expr.xreplace({s.function: s.value for s in signals})


def signal_latex_names(signals: Iterable[Signal]) -> dict[sp.Symbol, str]:
    """LaTeX for the plain stand-ins: x, ẋ, ẍ."""
    names = {}
    for s in signals:
        names[s.value] = s.latex
        names[s.rate] = rf"\dot{{{s.latex}}}"
        names[s.acceleration] = rf"\ddot{{{s.latex}}}"
    return names


def rotation(angle: sp.Expr) -> sp.Matrix:
    """Rotation by a nose-up angle in (x aft, z down) coordinates."""
    return sp.Matrix([[sp.cos(angle), -sp.sin(angle)], [sp.sin(angle), sp.cos(angle)]])


@dataclass(frozen=True)
class Frame:
    """A planar frame: its origin in inertial coordinates (ft) and its total
    nose-up rotation from the inertial axes (rad)."""

    name: str
    origin: sp.Matrix
    angle: sp.Expr

    def point(self, xi: sp.Expr, zeta: sp.Expr = 0) -> sp.Matrix:
        """Inertial position of the point at (ξ aft, ζ down) in this frame."""
        return self.origin + rotation(self.angle) * sp.Matrix([xi, zeta])

    def child(self, name: str, hinge_xi: sp.Expr, relative_angle: sp.Expr) -> Frame:
        """A frame hinged at ξ = hinge_xi on this frame's x axis and rotated
        by ``relative_angle`` relative to it."""
        return Frame(name, self.point(hinge_xi), self.angle + relative_angle)


def inertial_frame() -> Frame:
    return Frame("inertial", sp.Matrix([0, 0]), sp.Integer(0))


def translated_frame(name: str, parent: Frame, plunge: sp.Expr, pitch: sp.Expr) -> Frame:
    """A frame whose origin moves down by ``plunge`` and turns by ``pitch``."""
    return Frame(name, parent.origin + sp.Matrix([0, plunge]), parent.angle + pitch)


@dataclass(frozen=True)
class RigidBody:
    """A rigid body fixed in ``frame``: mass (slug), inertia about its own
    c.g. (slug ft²) and c.g. position ξ along the frame's x axis (ft)."""

    name: str
    frame: Frame
    mass: sp.Symbol
    inertia: sp.Symbol
    cg_xi: sp.Expr

    def cg_position(self) -> sp.Matrix:
        return self.frame.point(self.cg_xi)

    def cg_velocity(self) -> sp.Matrix:
        return sp.diff(self.cg_position(), TIME)

    def angular_velocity(self) -> sp.Expr:
        return sp.diff(self.frame.angle, TIME)


def positions(bodies: Sequence[RigidBody]) -> dict[str, sp.Matrix]:
    return {body.name: body.cg_position() for body in bodies}


def velocities(bodies: Sequence[RigidBody]) -> dict[str, sp.Matrix]:
    return {body.name: body.cg_velocity() for body in bodies}
