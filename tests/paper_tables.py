"""The paper's Tables 1–5 (Waszak, AIAA 96-3437), typed here from the tables
themselves: the tests' independent copy of the numbers.

Nothing here is read from the package (its TOML file is what these values
check). Where the paper gives no value the model takes zero (the lower
spoiler's inertial coupling and aerodynamics, the control-rate derivatives),
as the tables' notes say. l is printed as "-0.175 % c" and read as a fraction
of the chord, l = -0.175 c (the reading that reproduces the paper's 150.8 psf
flutter point).
"""

#: Table 1: mass, stiffness, damping (slug, slug ft, slug ft², lb/ft, ft-lb/rad, rad/s, -).
TABLE1 = {
    "m": 6.08,
    "I_theta": 2.80,
    "K_h": 2686.0,
    "K_theta": 3000.0,
    "omega_h": 21.01,
    "omega_theta": 32.72,
    "zeta_h": 0.0014,
    "zeta_theta": 0.0010,
    "s_htheta": 0.0142,
    "s_hdelta_te": 0.00288,
    "s_thetadelta_te": 0.00157,
    "s_hdelta_us": 0.00039,
    "s_thetadelta_us": 9.8e-05,
    "s_hdelta_ls": 0.0,  # no LS coupling in Table 1: zero
    "s_thetadelta_ls": 0.0,
}

#: Table 2: aerodynamic derivatives per rad (Mach 0.77, 143 psf), S (ft²), c (ft), l (ft).
TABLE2 = {
    "C_L0": 0.0,
    "C_M0": 0.0,
    "C_Lalpha": 4.584,
    "C_Malpha": 1.490,
    "C_Lalphadot": -3.1064,
    "C_Malphadot": -2.6505,
    "C_Lq": 2.5625,
    "C_Mq": -0.4035,
    "C_Ldelta_te": 0.63,
    "C_Mdelta_te": -0.0246,
    "C_Ldeltadot_te": 0.0,
    "C_Mdeltadot_te": 0.0,
    "C_Ldelta_us": 0.22,
    "C_Mdelta_us": 0.0573,
    "C_Ldeltadot_us": 0.0,
    "C_Mdeltadot_us": 0.0,
    "C_Ldelta_ls": 0.0,  # no LS aerodynamic data: zero
    "C_Mdelta_ls": 0.0,
    "C_Ldeltadot_ls": 0.0,
    "C_Mdeltadot_ls": 0.0,
    "S": 3.55,
    "c": 1.33,
    "l_ref": -0.175 * 1.33,
}

#: Table 3: actuators, gain (deg/deg), damping ratio, frequency (rad/s).
TABLE3 = {
    "k_te": 1.02,
    "zeta_te": 0.56,
    "omega_te": 165.3,
    "k_us": 1.16,
    "zeta_us": 0.85,
    "omega_us": 164.0,
    "k_ls": 1.09,
    "zeta_ls": 0.76,
    "omega_ls": 168.4,
}

#: Table 4: tunnel turbulence, one column per reference speed (fps).
TABLE4 = {
    "reference_speed_fps": (100.0, 200.0, 300.0, 400.0),
    "alpha_t": (0.01, 0.025, 0.007, 0.082),
    "beta_p": (0.477, 0.475, 0.521, 0.667),
    "gamma_p": (0.546, 0.464, 0.497, 0.533),
    "L_t": (3.261, 3.71, 3.391, 4.163),
}

#: Table 5: accelerometer positions, ft aft of the shear center.
TABLE5 = {"d_lei": -0.599, "d_leo": -0.599, "d_tei": 0.433, "d_teo": 0.420}

#: Not from the tables: standard gravity (ft/s²).
G = 32.174

#: Every scalar value, Tables 1, 2, 3, 5 and g.
SCALARS = TABLE1 | TABLE2 | TABLE3 | TABLE5 | {"g": G}


def with_turbulence(reference_speed_fps: float = 400.0) -> dict:
    """The scalars and the Table 4 column of one reference speed, as the
    generated model's parameter names (``alpha_t``, ..., ``V_ref``)."""
    column = TABLE4["reference_speed_fps"].index(reference_speed_fps)
    row = {name: TABLE4[name][column] for name in ("alpha_t", "beta_p", "gamma_p", "L_t")}
    return SCALARS | row | {"V_ref": reference_speed_fps}
