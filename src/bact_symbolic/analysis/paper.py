"""The paper's validation numbers (Waszak, AIAA 96-3437, "Validation of
Numerical Model"), in one place for the analyses, the report and the tests.

Values are as printed; ``experiment`` is the wind-tunnel measurement and
``model`` the paper's own numerical model. Angles in deg, q̄ in psf, speeds
in fps, frequencies in Hz, accelerations in g.
"""

from __future__ import annotations

from dataclasses import dataclass

MACH = 0.77
"""The only Mach number of the aerodynamic data (Table 2: Mach 0.77, 143 psf)."""


@dataclass(frozen=True)
class FlutterTarget:
    velocity_fps: float
    mach: float
    q_psf: float
    frequency_hz: float
    experiment_q_psf: float
    experiment_frequency_hz: float
    isac_q_psf: tuple[float, float]
    isac_frequency_hz: float


FLUTTER = FlutterTarget(
    velocity_fps=400.0,
    mach=0.77,
    q_psf=150.8,
    frequency_hz=4.16,
    experiment_q_psf=148.0,
    experiment_frequency_hz=4.0,
    isac_q_psf=(156.0, 163.0),
    isac_frequency_hz=4.22,
)
#: Our flutter point must be within 1 % of the paper's model (q̄ and frequency).
FLUTTER_RELATIVE_TOLERANCE = 0.01


@dataclass(frozen=True)
class Table6Row:
    """A static-equilibrium condition; pitch is θ_T + θ (as measured)."""

    mach: float
    q_psf: float
    theta_t_deg: float
    delta_te_deg: float
    delta_us_deg: float
    pitch_experiment_deg: float
    pitch_model_deg: float

    @property
    def deflections_deg(self) -> dict[str, float]:
        """The paper's surface positions by the shipped model's surface names."""
        return {"te": self.delta_te_deg, "us": self.delta_us_deg}


TABLE6 = (
    Table6Row(0.65, 112.0, 1.6, 0.0, 0.0, 2.1, 2.17),
    Table6Row(0.65, 115.0, 1.6, 0.0, -10.0, 2.0, 2.05),
    Table6Row(0.70, 126.0, 1.6, 0.0, 0.0, 2.4, 2.28),
    Table6Row(0.70, 126.0, 1.6, 10.0, 0.0, 2.0, 2.20),
    Table6Row(0.77, 120.0, 1.4, 0.0, 0.0, 2.0, 1.95),
    Table6Row(0.77, 120.0, 4.5, 0.0, 0.0, 6.0, 6.27),
)
#: Our Table 6 pitch must be within this of the paper's model column (deg).
TABLE6_TOLERANCE_DEG = 0.02


@dataclass(frozen=True)
class Increment:
    """Δθ = pitch(row ``baseline``) − pitch(row ``changed``), rows of TABLE6 (0-based)."""

    name: str
    label: str
    baseline: int
    changed: int
    experiment_deg: float
    model_deg: float


TABLE6_INCREMENTS = (
    Increment("delta_us", "Δθ(δ_US)", 0, 1, 0.1, 0.12),
    Increment("delta_te", "Δθ(δ_TE)", 2, 3, 0.4, 0.08),
    Increment("theta_t", "Δθ(θ_T)", 4, 5, -4.0, -4.32),
)


@dataclass(frozen=True)
class Table7Row:
    """RMS trailing-edge-inboard acceleration at a fraction of each one's own flutter q̄."""

    q_over_qf: float
    experiment_g: float
    model_g: float
    error_percent: float


TABLE7 = (
    Table7Row(0.75, 0.0207, 0.0188, -9.2),
    Table7Row(0.90, 0.0340, 0.0350, 2.9),
)
TABLE7_SENSOR = "tei"
TABLE7_VELOCITY_FPS = 400.0
TABLE7_REFERENCE_SPEED_FPS = 400.0
#: The paper's model ratio RMS(0.90 q̄_f) / RMS(0.75 q̄_f).
TABLE7_MODEL_RATIO = TABLE7[1].model_g / TABLE7[0].model_g


@dataclass(frozen=True)
class FrequencyResponseTarget:
    """Figs 6–7: TEI accelerometer due to TE and US commands at 125 psf, 0–12 Hz."""

    q_psf: float
    velocity_fps: float
    output: str
    inputs: tuple[str, ...]
    f_max_hz: float
    peak_frequency_hz: float


FREQUENCY_RESPONSE = FrequencyResponseTarget(
    q_psf=125.0,
    velocity_fps=400.0,
    output="tei",
    inputs=("te", "us"),
    f_max_hz=12.0,
    peak_frequency_hz=3.5,
)
