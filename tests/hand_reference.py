"""A hand-coded numeric BACT model, written from the paper's equations
(Eqs 9, 11, 17, 22-25) independently of the derivation and the generated
code. Tests compare the generated modules with it."""

import numpy as np

SURFACES = ("te", "us", "ls")
SENSORS = ("lei", "leo", "tei", "teo")


def eq18(p: dict, q_psf: float, U: float) -> dict:
    """Eq 18 matrices: Eq 9 (structure), Eq 11 (damping), Eq 17 (aerodynamics)."""
    S, c, l_ref = p["S"], p["c"], p["l_ref"]
    qS = q_psf * S
    m, inertia, s = p["m"], p["I_theta"], p["s_htheta"]
    M_s = np.array([[m, s], [s, inertia]])
    D_s = M_s @ np.diag([2 * p["zeta_h"] * p["omega_h"], 2 * p["zeta_theta"] * p["omega_theta"]])
    K_s = np.diag([p["K_h"], p["K_theta"]])
    # Lift L (up) and nose-up moment M; Q_h = -L, Q_theta = M. With
    # alpha = theta_T + theta + h'/U + l theta'/U - w/U and
    # alpha' = theta' + h''/U + l theta''/U - w'/U:
    CLa, CMa, CLad, CMad = p["C_Lalpha"], p["C_Malpha"], p["C_Lalphadot"], p["C_Malphadot"]
    CLq, CMq = p["C_Lq"], p["C_Mq"]
    k = c / (2 * U)
    M_a = np.array(
        [
            [-qS * k * CLad / U, -qS * k * CLad * l_ref / U],
            [qS * c * k * CMad / U, qS * c * k * CMad * l_ref / U],
        ]
    )
    D_a = np.array(
        [
            [-qS * CLa / U, -qS * (CLa * l_ref / U + k * (CLad + CLq))],
            [qS * c * CMa / U, qS * c * (CMa * l_ref / U + k * (CMad + CMq))],
        ]
    )
    K_a = np.array([[0.0, -qS * CLa], [0.0, qS * c * CMa]])
    Q_0 = np.array([[-qS * p["C_L0"]], [qS * c * p["C_M0"]]])
    Q_thetaT = np.array([[-qS * CLa], [qS * c * CMa]])
    M_g = np.array([[m], [s]])
    B_2 = -np.array([[p[f"s_hdelta_{j}"] for j in SURFACES], [p[f"s_thetadelta_{j}"] for j in SURFACES]])
    B_1 = np.array(
        [
            [-qS * k * p[f"C_Ldeltadot_{j}"] for j in SURFACES],
            [qS * c * k * p[f"C_Mdeltadot_{j}"] for j in SURFACES],
        ]
    )
    B_0 = np.array([[-qS * p[f"C_Ldelta_{j}"] for j in SURFACES], [qS * c * p[f"C_Mdelta_{j}"] for j in SURFACES]])
    E = np.array(
        [
            [qS * CLa / U, qS * k * CLad / U],
            [-qS * c * CMa / U, -qS * c * k * CMad / U],
        ]
    )
    return dict(
        M_s=M_s,
        M_a=M_a,
        D_s=D_s,
        D_a=D_a,
        K_s=K_s,
        K_a=K_a,
        Q_0=Q_0,
        Q_thetaT=Q_thetaT,
        M_g=M_g,
        B_2=B_2,
        B_1=B_1,
        B_0=B_0,
        E=E,
    )


def eq22(p: dict, q_psf: float, U: float) -> dict:
    """Eq 22: A and the input matrices for delta'', delta', delta and w."""
    e = eq18(p, q_psf, U)
    M, D, K = e["M_s"] - e["M_a"], e["D_s"] - e["D_a"], e["K_s"] - e["K_a"]
    Minv = np.linalg.inv(M)
    A = np.block([[-Minv @ D, -Minv @ K], [np.eye(2), np.zeros((2, 2))]])
    pad = lambda B: np.vstack([Minv @ B, np.zeros((2, B.shape[1]))])  # noqa: E731
    return dict(A=A, B_ddot=pad(e["B_2"]), B_dot=pad(e["B_1"]), B_0=pad(e["B_0"]), B_w=pad(e["E"]))


def equilibrium(p: dict, q_psf: float, theta_t: float, delta: np.ndarray) -> np.ndarray:
    """Eq 19."""
    e = eq18(p, q_psf, 400.0)
    load = e["Q_0"] + e["Q_thetaT"] * theta_t + e["M_g"] * p["g"] * np.cos(theta_t) + e["B_0"] @ delta.reshape(3, 1)
    return np.linalg.solve(e["K_s"] - e["K_a"], load)[:, 0]


def state_space(p: dict, q_psf: float, U: float):
    """Eqs 22-25 assembled by hand. States: h', theta', h, theta, then
    (delta, delta') per surface, then the two turbulence-filter states."""
    w = eq22(p, q_psf, U)
    n = 12
    A = np.zeros((n, n))
    B = np.zeros((n, 4))
    A[:4, :4] = w["A"]
    for i, j in enumerate(SURFACES):
        k, zeta, omega = p[f"k_{j}"], p[f"zeta_{j}"], p[f"omega_{j}"]
        d, dd = 4 + 2 * i, 5 + 2 * i
        # delta'' = -omega^2 delta - 2 zeta omega delta' + k omega^2 delta_c  (Eq 23)
        A[d, dd] = 1.0
        A[dd, d], A[dd, dd], B[dd, i] = -(omega**2), -2 * zeta * omega, k * omega**2
        A[:4, d] += w["B_0"][:, i] + w["B_ddot"][:, i] * (-(omega**2))
        A[:4, dd] += w["B_dot"][:, i] + w["B_ddot"][:, i] * (-2 * zeta * omega)
        B[:4, i] += w["B_ddot"][:, i] * k * omega**2
    # Eq 24: w_g/eta = alpha_t (1 + beta s/2pi) / (1 + gamma s/2pi)^2
    beta = p["beta_p"] * 2 * np.pi * p["L_t"] / p["V_ref"]
    gamma = p["gamma_p"] * 2 * np.pi * p["L_t"] / p["V_ref"]
    a = 2 * np.pi / gamma
    # = alpha_t a^2 (1 + beta s / 2pi) / (s + a)^2: controllable canonical form
    At = np.array([[0.0, 1.0], [-(a**2), -2 * a]])
    Bt = np.array([0.0, 1.0])
    Ct = p["alpha_t"] * a**2 * np.array([1.0, beta / (2 * np.pi)])
    A[10:, 10:], B[10:, 3] = At, Bt
    wg_x, wgdot_x, wgdot_u = Ct, Ct @ At, Ct @ Bt
    A[:4, 10:] += np.outer(w["B_w"][:, 0], wg_x) + np.outer(w["B_w"][:, 1], wgdot_x)
    B[:4, 3] += w["B_w"][:, 1] * wgdot_u
    # Eq 25: accelerations (g, up) from h'' and theta'' (rows 0, 1 of x')
    C = np.zeros((6, n))
    D = np.zeros((6, 4))
    for i, sensor in enumerate(SENSORS):
        row = -(np.eye(2)[0] + p[f"d_{sensor}"] * np.eye(2)[1]) / p["g"]
        C[i] = row @ A[:2]
        D[i] = row @ B[:2]
    C[4, 3] = 1.0
    C[5, 2] = 1.0
    return A, B, C, D
