"""Peer of `python -m bact_symbolic.derivation --check`: the same 5-DOF wing
with SymPy's own mechanics package, timing only.

    .venv/bin/python benchmarks/peer_lagranges.py

Four rigid bodies (wing/PAPA and the TE, US, LS surfaces hinged to it),
coordinates h, θ, δ_TE, δ_US, δ_LS, the kinetic energy of the bodies, the
gravity potential along the plunge axis (g cos θ_T), the PAPA springs and
each actuator's support spring about its commanded angle; Lagrange's
equations by ``sympy.physics.mechanics.LagrangesMethod`` and their
linearization about rest by ``linearize`` (M, A, B, no symbolic inverse).
It does the comparable mechanics work, not our aerodynamics, stiff-actuator
step or code generation. Run in a fresh process (SymPy import included), as
the benchmark harness does; prints the wall time of the whole script body.
"""

from __future__ import annotations

import time

START = time.perf_counter()

import sympy as sp  # noqa: E402
from sympy.physics import mechanics as me  # noqa: E402

SURFACE_COUNT = 3  # TE, US, LS: the peer is independent of the package's names


def build() -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """Lagrange's equations of the four bodies, linearized about rest: M, A, B."""
    h, theta = me.dynamicsymbols("h theta")
    deltas = me.dynamicsymbols(f"delta_1:{SURFACE_COUNT + 1}")
    commands = me.dynamicsymbols(f"delta_c_1:{SURFACE_COUNT + 1}")
    g, theta_t, k_h, k_theta = sp.symbols("g theta_T K_h K_theta", real=True)
    m_1, i_1, e_1 = sp.symbols("m_1 I_1 e_1", real=True)

    # Inertial frame: x aft, z down; a nose-up pitch moves aft points down.
    inertial = me.ReferenceFrame("N")
    origin = me.Point("O")
    origin.set_vel(inertial, 0)
    wing = inertial.orientnew("W", "Axis", (-theta, inertial.y))
    shear_center = origin.locatenew("P", h * inertial.z)
    shear_center.set_vel(inertial, shear_center.pos_from(origin).dt(inertial))
    gravity = g * sp.cos(theta_t) * inertial.z

    def body(name, frame, point, mass, inertia):
        b = me.RigidBody(name, point, frame, mass, (me.inertia(frame, 0, inertia, 0), point))
        b.potential_energy = -mass * gravity.dot(point.pos_from(origin))
        return b

    wing_cg = shear_center.locatenew("G_W", e_1 * wing.x)
    wing_cg.v2pt_theory(shear_center, inertial, wing)
    bodies = [body("wing", wing, wing_cg, m_1, i_1)]
    strain = k_h * h**2 / 2 + k_theta * theta**2 / 2
    for j, (delta, command) in enumerate(zip(deltas, commands, strict=True), start=1):
        m_j, i_j, e_j, r_j, k_j = sp.symbols(f"m_{j} I_{j}_s e_{j} r_{j} K_delta_{j}", real=True)
        frame = wing.orientnew(f"S{j}", "Axis", (-delta, wing.y))
        hinge = shear_center.locatenew(f"H{j}", e_j * wing.x)
        hinge.v2pt_theory(shear_center, inertial, wing)
        cg = hinge.locatenew(f"G{j}", r_j * frame.x)
        cg.v2pt_theory(hinge, inertial, frame)
        bodies.append(body(f"surface_{j}", frame, cg, m_j, i_j))
        strain += k_j * (delta - command) ** 2 / 2

    coordinates = [h, theta, *deltas]
    lagrangian = me.Lagrangian(inertial, *bodies) - strain
    method = me.LagrangesMethod(lagrangian, coordinates, frame=inertial)
    method.form_lagranges_equations()
    rest = {q: 0 for q in coordinates} | {sp.diff(q, me.dynamicsymbols._t): 0 for q in coordinates}
    rest |= {c: 0 for c in commands}
    M, A, B, _ = method.linearize(q_ind=coordinates, qd_ind=[sp.diff(q) for q in coordinates], op_point=rest)
    return M, A, B


def main() -> None:
    M, A, B = build()
    print(f"M {M.shape}, A {A.shape}, B {B.shape}; {time.perf_counter() - START:.2f} s")


if __name__ == "__main__":
    main()
