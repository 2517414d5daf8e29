"""A hand-coded reference of the nonlinear wing equations (before the
small-angle step), written from the paper's equations (Eqs 1–4, 11,
15–17) independently of the derivation:
Kane's method on the four rigid bodies instead of Lagrange's equations.

Bodies, in the wing's plane, x aft and z down from the undeformed shear
center: the wing/PAPA (mass m₁, inertia I₁ about its c.g., c.g. e₁ aft of
the shear center) and each surface j (mass m_j, inertia I_j, hinge e_j aft
of the shear center, c.g. r_j aft of the hinge). With plunge h (down),
pitch θ (nose up) and surface angle δ_j (trailing edge down), φ_j = θ + δ_j:

    wing c.g.:     x = e₁ cos θ,                  z = h + e₁ sin θ
    surface c.g.:  x = e_j cos θ + r_j cos φ_j,   z = h + e_j sin θ + r_j sin φ_j

For a coordinate q_i the generalized inertia force is Σ m a·∂r/∂q_i + I ω̇ ∂ω/∂q̇_i
(a the exact c.g. acceleration, ω = θ̇ or φ̇_j); gravity pulls along +z with
g cos θ_T (Eq 3); springs K_h h, K_θ θ (Eq 4, stiff actuators: δ = δ_c);
damping Eq 11; aerodynamics Eqs 15–17 with Q_h = −L, Q_θ = M_p. The residual
is inertia + springs − gravity − damping − aerodynamics, as the generated
module's ``residual``.

``lumped`` turns body parameters into the model's lumped ones (Eq 7).
"""

import numpy as np

SURFACES = ("te", "us", "ls")


def lumped(body: dict) -> dict:
    """Eq 7: m, s_hθ, I_θ and per surface s_hδ, s_θδ and the hinge inertia I_δ."""
    m = body["m_1"] + sum(body[f"m_{j}"] for j in SURFACES)
    s_htheta = body["m_1"] * body["e_1"] + sum(body[f"m_{j}"] * (body[f"e_{j}"] + body[f"r_{j}"]) for j in SURFACES)
    I_theta = body["I_1"] + body["m_1"] * body["e_1"] ** 2
    I_theta += sum(body[f"I_{j}"] + body[f"m_{j}"] * (body[f"e_{j}"] + body[f"r_{j}"]) ** 2 for j in SURFACES)
    values = {"m": m, "s_htheta": s_htheta, "I_theta": I_theta}
    for j in SURFACES:
        hinge = body[f"I_{j}"] + body[f"m_{j}"] * body[f"r_{j}"] ** 2
        values[f"s_hdelta_{j}"] = body[f"m_{j}"] * body[f"r_{j}"]
        values[f"I_delta_{j}"] = hinge
        values[f"s_thetadelta_{j}"] = hinge + body[f"m_{j}"] * body[f"e_{j}"] * body[f"r_{j}"]
    return values


def _inertia(body: dict, q, q_dot, q_ddot, delta, delta_dot, delta_ddot) -> np.ndarray:
    """Generalized inertia forces (h row, θ row) by Kane's method."""
    h_ddot = q_ddot[0]
    theta, theta_dot, theta_ddot = q[1], q_dot[1], q_ddot[1]
    bodies = [(body["m_1"], body["I_1"], body["e_1"], 0.0, 0.0, 0.0, 0.0)]
    for k, j in enumerate(SURFACES):
        bodies.append(
            (body[f"m_{j}"], body[f"I_{j}"], body[f"e_{j}"], body[f"r_{j}"], delta[k], delta_dot[k], delta_ddot[k])
        )
    force = np.zeros(2)
    for mass, inertia, e, r, d, d_dot, d_ddot in bodies:
        phi, phi_dot, phi_ddot = theta + d, theta_dot + d_dot, theta_ddot + d_ddot
        a_x = -e * (np.cos(theta) * theta_dot**2 + np.sin(theta) * theta_ddot)
        a_x -= r * (np.cos(phi) * phi_dot**2 + np.sin(phi) * phi_ddot)
        a_z = h_ddot + e * (np.cos(theta) * theta_ddot - np.sin(theta) * theta_dot**2)
        a_z += r * (np.cos(phi) * phi_ddot - np.sin(phi) * phi_dot**2)
        dx_dtheta = -e * np.sin(theta) - r * np.sin(phi)
        dz_dtheta = e * np.cos(theta) + r * np.cos(phi)
        force[0] += mass * a_z
        force[1] += mass * (a_x * dx_dtheta + a_z * dz_dtheta) + inertia * phi_ddot
    return force


def _gravity(body: dict, theta_t, q, delta) -> np.ndarray:
    """Generalized gravity forces: Σ m g cos θ_T ∂z/∂q."""
    theta = q[1]
    g = body["g"] * np.cos(theta_t)
    force = np.array([body["m_1"] * g, body["m_1"] * g * body["e_1"] * np.cos(theta)])
    for k, j in enumerate(SURFACES):
        mass, e, r = body[f"m_{j}"], body[f"e_{j}"], body[f"r_{j}"]
        force += [mass * g, mass * g * (e * np.cos(theta) + r * np.cos(theta + delta[k]))]
    return force


def _aerodynamics(p: dict, q_psf, U, theta_t, q, q_dot, q_ddot, delta, delta_dot, gust) -> np.ndarray:
    """Eqs 15–17: Q_h = −L, Q_θ = M_p with α = θ_T + θ + ḣ/U + lθ̇/U − w_g/U."""
    l_ref, c = p["l_ref"], p["c"]
    alpha = theta_t + q[1] + q_dot[0] / U + l_ref * q_dot[1] / U - gust[0] / U
    alpha_dot = q_dot[1] + q_ddot[0] / U + l_ref * q_ddot[1] / U - gust[1] / U
    k = c / (2 * U)
    lift = p["C_L0"] + p["C_Lalpha"] * alpha + k * (p["C_Lalphadot"] * alpha_dot + p["C_Lq"] * q_dot[1])
    moment = p["C_M0"] + p["C_Malpha"] * alpha + k * (p["C_Malphadot"] * alpha_dot + p["C_Mq"] * q_dot[1])
    for i, j in enumerate(SURFACES):
        lift += p[f"C_Ldelta_{j}"] * delta[i] + k * p[f"C_Ldeltadot_{j}"] * delta_dot[i]
        moment += p[f"C_Mdelta_{j}"] * delta[i] + k * p[f"C_Mdeltadot_{j}"] * delta_dot[i]
    qS = q_psf * p["S"]
    return np.array([-qS * lift, qS * c * moment])


def residual(body: dict, p: dict, q_psf, U, theta_t, q, q_dot, q_ddot, delta, delta_dot, delta_ddot, gust):
    """Inertia + springs − gravity − damping − aerodynamics, (h row, θ row).
    ``body`` holds the body parameters and g, ``p`` the rest (their lumped
    inertias from ``lumped(body)``, stiffness, damping, aerodynamics)."""
    M = np.array([[p["m"], p["s_htheta"]], [p["s_htheta"], p["I_theta"]]])
    damping = -M @ (np.array([2 * p["zeta_h"] * p["omega_h"], 2 * p["zeta_theta"] * p["omega_theta"]]) * q_dot)
    springs = np.array([p["K_h"] * q[0], p["K_theta"] * q[1]])
    return (
        _inertia(body, q, q_dot, q_ddot, delta, delta_dot, delta_ddot)
        + springs
        - _gravity(body, theta_t, q, delta)
        - damping
        - _aerodynamics(p, q_psf, U, theta_t, q, q_dot, q_ddot, delta, delta_dot, gust)
    )
