"""Synthetic measured datasets with a hidden effect, for testing the
discrepancy workflow.

The truth model is written here in the frequency domain, independently of
the package (its matrices, its derivation and its generated code) and of the
fitting models: where the workflow fits a Padé delay, the data carry the
exact e^{-sτ}; where it fits a one-lag circulatory model, the data carry the
exact Theodorsen function; where it fits an orthogonal chordwise mode, the
data's mode is inertially coupled to plunge and differs between inboard and
outboard sensors; the data's actuator has a further real pole. A stability
derivative error scales the derivative in this model's own aerodynamics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import fsolve
from scipy.special import hankel2

SURFACES = ("te", "us", "ls")
SENSORS = ("lei", "leo", "tei", "teo")
OUTBOARD = {"lei": False, "leo": True, "tei": False, "teo": True}
TABLE6 = [  # mach, q, theta_T, delta_TE, delta_US (deg)
    (0.65, 112.0, 1.6, 0.0, 0.0),
    (0.65, 115.0, 1.6, 0.0, -10.0),
    (0.70, 126.0, 1.6, 0.0, 0.0),
    (0.70, 126.0, 1.6, 10.0, 0.0),
    (0.77, 120.0, 1.4, 0.0, 0.0),
    (0.77, 120.0, 4.5, 0.0, 0.0),
]


def theodorsen(k: np.ndarray) -> np.ndarray:
    """C(k) = H1(k) / (H1(k) + i H0(k)), H the Hankel functions of the second kind."""
    k = np.maximum(np.asarray(k, dtype=float), 1e-9)
    h1, h0 = hankel2(1, k), hankel2(0, k)
    return h1 / (h1 + 1j * h0)


@dataclass
class Truth:
    """The paper's parameters (a dict) plus at most one hidden effect."""

    p: dict
    effect: str = "none"
    delay_s: float = 0.0
    actuator_pole_rad_s: float | None = None
    circulatory: object = None  # C(k) applied to the circulatory (α) forces, k = ωc/2U

    mode: dict | None = None
    notes: dict = field(default_factory=dict)
    #: The surfaces whose command the frequency responses drive (and whose static deflection varies).
    driven: tuple[str, ...] = ("te", "us")
    #: What each accelerometer reads per g (its calibration; absent: 1).
    gains: dict = field(default_factory=dict)

    # --- frequency-domain model -------------------------------------------------
    def _aero(self, q_psf: float, U: float, s: complex):
        """Generalized aerodynamic forces: Q = A_q(s) [h, θ] + A_d(s) δ, by hand
        from L = qS[C_Lα C α + C_Lδ δ + c/2U (C_Lα̇ α̇ + C_Lq θ̇ + C_Lδ̇ δ̇)]."""
        p = self.p
        S, c, l_ref = p["S"], p["c"], p["l_ref"]
        qS = q_psf * S
        lift_direction = np.array([-qS, qS * c])  # Q = [−L, M] per unit coefficient, M per unit c
        # α(s) = θ + s (h + l θ)/U for the perturbation: as a row on [h, θ]
        alpha = np.array([s / U, 1 + s * l_ref / U])
        circulatory = 1.0
        if self.circulatory is not None and s != 0:
            circulatory = complex(self.circulatory(abs(s.imag) * c / (2 * U)))
            if s.imag < 0:
                circulatory = np.conj(circulatory)
        CL = np.array([p["C_Lalpha"], p["C_Malpha"]])
        CLad = np.array([p["C_Lalphadot"], p["C_Malphadot"]])
        Cq = np.array([p["C_Lq"], p["C_Mq"]])
        k = c / (2 * U)
        A_q = np.outer(lift_direction * CL * circulatory, alpha)
        A_q += np.outer(lift_direction * CLad * k, s * alpha)
        A_q[:, 1] += lift_direction * Cq * k * s
        A_d = np.zeros((2, 3), dtype=complex)
        for j, name in enumerate(SURFACES):
            Cd = np.array([p[f"C_Ldelta_{name}"], p[f"C_Mdelta_{name}"]])
            Cdd = np.array([p[f"C_Ldeltadot_{name}"], p[f"C_Mdeltadot_{name}"]])
            A_d[:, j] = lift_direction * (Cd + k * s * Cdd)
        return A_q, A_d, lift_direction * CL, alpha

    def _structure(self):
        p = self.p
        M = np.array([[p["m"], p["s_htheta"]], [p["s_htheta"], p["I_theta"]]])
        D = M @ np.diag([2 * p["zeta_h"] * p["omega_h"], 2 * p["zeta_theta"] * p["omega_theta"]])
        K = np.diag([p["K_h"], p["K_theta"]])
        B_inertial = -np.array([[p[f"s_hdelta_{j}"] for j in SURFACES], [p[f"s_thetadelta_{j}"] for j in SURFACES]])
        return M, D, K, B_inertial

    def dynamic_matrix(self, q_psf: float, U: float, s: complex):
        """Z(s) x = F(s) δ with x = [h, θ] or [h, θ, η] (η the data's mode)."""
        M, D, K, B_inertial = self._structure()
        A_q, A_d, _, _ = self._aero(q_psf, U, s)
        Z = M * s**2 + D * s + K - A_q
        F = B_inertial * s**2 + A_d
        if self.mode is None:
            return Z, F
        md = self.mode
        omega = 2 * math.pi * md["frequency_hz"]
        n = 3
        Z3 = np.zeros((n, n), dtype=complex)
        F3 = np.zeros((n, 3), dtype=complex)
        Z3[:2, :2], F3[:2] = Z, F
        # modal mass 1, inertial coupling to plunge, its own aerodynamic weights
        Z3[2, 2] = s**2 + 2 * md["damping_ratio"] * omega * s + omega**2
        Z3[0, 2] = Z3[2, 0] = md["plunge_coupling"] * s**2
        # the mode twists the section: α gains twist·η; its force is w_L (−L) + w_M M
        lift_row = self._aero(q_psf, U, s)[2]
        twist = md["twist"]
        Z3[:2, 2] -= lift_row * twist
        weights = np.array([md["weight_lift"], md["weight_moment"]])
        Z3[2, :2] = -(weights @ A_q)
        Z3[2, 2] -= weights @ lift_row * twist
        F3[2] = weights @ A_d
        return Z3, F3

    def actuator(self, j: str, s: complex) -> complex:
        p = self.p
        k, zeta, omega = p[f"k_{j}"], p[f"zeta_{j}"], p[f"omega_{j}"]
        value = k * omega**2 / (s**2 + 2 * zeta * omega * s + omega**2)
        if self.actuator_pole_rad_s is not None and j == self.notes.get("actuator_surface"):
            value *= self.actuator_pole_rad_s / (s + self.actuator_pole_rad_s)
        return value * np.exp(-s * self.delay_s)

    def frf(self, q_psf: float, U: float, frequency_hz: np.ndarray) -> dict:
        """(input, output) → complex response per degree of command."""
        out = {}
        for f in frequency_hz:
            s = 2j * math.pi * f
            Z, F = self.dynamic_matrix(q_psf, U, s)
            x = np.linalg.solve(Z, F * np.array([self.actuator(j, s) for j in SURFACES])[None, :])
            for sensor in SENSORS:
                d = self.p[f"d_{sensor}"]
                down = x[0] + d * x[1]
                if self.mode is not None:
                    shape = self.mode["outboard"] if OUTBOARD[sensor] else self.mode["inboard"]
                    down = down + (shape[0] + shape[1] * d) * x[2]
                acceleration = -(s**2) * down / self.p["g"] * math.pi / 180 * self.gains.get(sensor, 1.0)
                for name in self.driven:
                    out.setdefault((name, sensor), []).append(acceleration[SURFACES.index(name)])
        return {key: np.array(values) for key, values in out.items()}

    def static_pitch_deg(self, q_psf: float, theta_t_deg: float, delta_deg) -> float:
        """θ_T + θ_0 from the s = 0 equations with gravity and θ_T loads."""
        p = self.p
        Z, F = self.dynamic_matrix(q_psf, 400.0, 0.0)
        _, _, circulatory_row, _ = self._aero(q_psf, 400.0, 0.0)
        theta_t = math.radians(theta_t_deg)
        load = np.zeros(Z.shape[0])
        load[:2] = circulatory_row * theta_t + np.array([p["m"], p["s_htheta"]]) * p["g"] * math.cos(theta_t)
        load[:2] += np.array([-q_psf * p["S"] * p["C_L0"], q_psf * p["S"] * p["c"] * p["C_M0"]])
        if self.mode is not None:
            weights = np.array([self.mode["weight_lift"], self.mode["weight_moment"]])
            load[2] = weights @ (circulatory_row * theta_t)
        x = np.linalg.solve(Z.real, load + (F.real @ np.radians(np.asarray(delta_deg, dtype=float))))
        return theta_t_deg + math.degrees(x[1])

    def flutter(self, U: float, q_guess: float = 150.0, omega_guess: float = 26.0) -> tuple[float, float]:
        """Neutral stability: det Z(iω; q) = 0 for real ω, by Newton from a guess."""

        def equations(x):
            value = np.linalg.det(self.dynamic_matrix(x[0], U, 1j * x[1])[0])
            return [value.real / 1e6, value.imag / 1e6]

        q, omega = fsolve(equations, [q_guess, omega_guess], xtol=1e-12)
        return float(q), float(omega / (2 * math.pi))


def make_truth(effects: str | tuple[str, ...], paper: dict, rng: np.random.Generator) -> Truth:
    """A truth model with the effect(s) at seeded random magnitudes."""
    effects = (effects,) if isinstance(effects, str) else tuple(effects)
    truth = Truth(dict(paper), "+".join(effects))
    for effect in effects:
        _inject(truth, effect, rng)
    return truth


def _inject(truth: Truth, effect: str, rng: np.random.Generator) -> None:
    p = truth.p
    if effect == "time_delay":
        truth.delay_s = float(rng.uniform(0.002, 0.008))
        truth.notes["delay_s"] = truth.delay_s
    elif effect == "control_effectiveness":
        factor = float(rng.uniform(1.8, 3.0))
        p["C_Mdelta_te"] *= factor
        truth.notes |= {"surface": "te", "coefficient": "C_M", "factor": factor}
    elif effect == "control_rate_derivatives":
        p["C_Ldeltadot_te"] = float(rng.uniform(-3.0, -1.5))
        p["C_Mdeltadot_te"] = float(rng.uniform(-1.0, -0.4))
        truth.notes |= {"surface": "te", "C_L_rate": p["C_Ldeltadot_te"], "C_M_rate": p["C_Mdeltadot_te"]}
    elif effect == "control_rate_derivatives:us_moment":
        # the upper spoiler's moment rate derivative alone (a case where a fitted mode used to stand in)
        p["C_Mdeltadot_us"] = float(rng.uniform(-1.0, -0.4))
        truth.notes |= {"surface": "us", "C_L_rate": 0.0, "C_M_rate": p["C_Mdeltadot_us"]}
    elif effect == "surface_aerodynamics":
        # the lower spoiler, which the paper gives no aerodynamics, has some: driven in the responses
        p["C_Ldelta_ls"] = float(rng.choice([-1, 1]) * rng.uniform(0.1, 0.3))
        p["C_Mdelta_ls"] = float(rng.choice([-1, 1]) * rng.uniform(0.02, 0.08))
        truth.driven = SURFACES
        truth.notes |= {"surface": "ls", "C_L_delta": p["C_Ldelta_ls"], "C_M_delta": p["C_Mdelta_ls"]}
    elif effect == "structural_stiffness":
        # the pitch spring off Table 1's (its in-vacuo frequency, which the damping uses, stays Table 1's)
        factor = 1.0 + float(rng.choice([-1, 1]) * rng.uniform(0.05, 0.15))
        p["K_theta"] *= factor
        truth.notes |= {"coordinate": "theta", "factor": factor}
    elif effect == "sensor_gain":
        gain = 1.0 + float(rng.choice([-1, 1]) * rng.uniform(0.05, 0.15))
        truth.gains["tei"] = gain
        truth.notes |= {"sensor": "tei", "gain": gain}
    elif effect == "structural_damping":
        p["zeta_h"] = float(rng.uniform(0.012, 0.025))
        p["zeta_theta"] = float(rng.uniform(0.008, 0.02))
        truth.notes |= {"zeta_h": p["zeta_h"], "zeta_theta": p["zeta_theta"]}
    elif effect == "actuator_dynamics":
        p["omega_te"] *= float(rng.uniform(0.6, 0.75))
        p["zeta_te"] *= float(rng.uniform(1.2, 1.5))
        truth.actuator_pole_rad_s = 2000.0
        truth.notes |= {
            "surface": "te",
            "frequency_rad_s": p["omega_te"],
            "damping_ratio": p["zeta_te"],
            "gain": p["k_te"],
            "actuator_surface": "te",
        }
    elif effect == "sensor_location":
        p["d_tei"] += float(rng.choice([-1, 1]) * rng.uniform(0.12, 0.2))
        truth.notes |= {"sensor": "tei", "d_ft": p["d_tei"]}
    elif effect == "structural_mode":
        frequency = float(rng.uniform(9.0, 13.0))
        truth.mode = {
            "frequency_hz": frequency,
            "damping_ratio": float(rng.uniform(0.015, 0.03)),
            "plunge_coupling": 0.02,
            "twist": 0.02,
            "weight_lift": 0.15,
            "weight_moment": 0.05,
            "inboard": (0.15, 0.25),
            "outboard": (0.2, 0.3),
        }
        truth.notes |= {"frequency_hz": frequency, "damping_ratio": truth.mode["damping_ratio"]}
    elif effect == "unsteady_aerodynamics":
        truth.circulatory = lambda k: theodorsen(np.array([k]))[0]
    elif effect.partition(":")[0] == "stability_derivatives":
        # "stability_derivatives:C_Malpha" names the derivative; else C_Mα or C_Lα at random
        coefficient = effect.partition(":")[2] or str(rng.choice(["C_Malpha", "C_Lalpha"]))
        factor = 1.0 + float(rng.choice([-1, 1]) * rng.uniform(0.05, 0.25))
        p[coefficient] *= factor
        truth.notes |= {"coefficient": coefficient, "factor": factor}
    elif effect != "none":
        raise ValueError(effect)


def write_dataset(
    folder: Path,
    truth: Truth,
    rng: np.random.Generator,
    q_values=(60.0, 95.0, 120.0),
    velocity_fps: float = 380.0,
    points: int = 200,
    flutter: bool = True,
    correlated: int = 1,
) -> Path:
    """Write frf.csv, static.csv, flutter.csv and dataset.toml with noise:
    magnitude × exp(N(0, 0.02)), phase + N(0, 1.5°), static + N(0, 0.01°); the
    frequency-response noise a moving average over ``correlated`` neighbouring
    frequencies (of the same standard deviation) where that is above 1."""
    folder.mkdir(parents=True, exist_ok=True)
    frequencies = np.geomspace(0.5, 15.0, points)
    lines = ["q_psf,velocity_fps,input,output,frequency_hz,magnitude,phase_deg,coherence"]
    for q in q_values:
        responses = truth.frf(q, velocity_fps, frequencies)
        for (inp, out), response in responses.items():
            magnitude = np.abs(response) * np.exp(_noise(rng, 0.02, frequencies.size, correlated))
            phase = np.degrees(np.angle(response)) + _noise(rng, 1.5, frequencies.size, correlated)
            coherence = rng.uniform(0.94, 0.99, frequencies.size)
            for f, a, b, g in zip(frequencies, magnitude, phase, coherence, strict=True):
                lines.append(f"{q:g},{velocity_fps:g},{inp},{out},{f:.6f},{a:.8g},{b:.4f},{g:.4f}")
    (folder / "frf.csv").write_text("\n".join(lines) + "\n")
    static = ["mach,q_psf,theta_t_deg,delta_te_deg,delta_us_deg,delta_ls_deg,pitch_deg"]
    rows = [(*row, 0.0) for row in TABLE6]
    if "ls" in truth.driven:  # the lower spoiler deflected too, at the last Table 6 condition
        rows.append((*TABLE6[-2][:3], 0.0, 0.0, 10.0))
    for mach, q, theta_t, te, us, ls in rows:
        pitch = truth.static_pitch_deg(q, theta_t, [te, us, ls]) + rng.normal(0.0, 0.01)
        static.append(f"{mach:g},{q:g},{theta_t:g},{te:g},{us:g},{ls:g},{pitch:.4f}")
    (folder / "static.csv").write_text("\n".join(static) + "\n")
    if flutter:
        q_f, f_f = truth.flutter(velocity_fps)
        (folder / "flutter.csv").write_text(
            f"mach,velocity_fps,q_psf,frequency_hz\n0.77,{velocity_fps:g},{q_f:.3f},{f_f:.4f}\n"
        )
    meta = f'name = "synthetic-{truth.effect}"\ndescription = "synthetic test data"\n'
    (folder / "dataset.toml").write_text(meta + f"mach = 0.77\nvelocity_fps = {velocity_fps}\n")
    return folder


def _noise(rng: np.random.Generator, sd: float, n: int, correlated: int) -> np.ndarray:
    """N(0, sd²) at n points: independent, or the mean of ``correlated`` neighbours' white noise
    (a boxcar of weights 1/√correlated, so that each point keeps the standard deviation sd)."""
    if correlated <= 1:
        return rng.normal(0.0, sd, n)
    white = rng.normal(0.0, sd, n + correlated - 1)
    return np.convolve(white, np.ones(correlated) / math.sqrt(correlated), "valid")
