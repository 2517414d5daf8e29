"""The registry of effects the discrepancy workflow can name.

Each effect is one object. It declares its id, a one-line description, its
fitted parameters (name, unit, bounds; starting and neutral values), how it
changes the model (the derivation's augmentation it switches on, see
``bact_symbolic.derivation.augmentations``, and the model parameters it
sets), how a result is said in text and in LaTeX, and its variants for a
model and a dataset (per surface, sensor or coefficient, from the model's
names). Everything else is built from ``REGISTRY``: the candidates fitted,
the JSON, ``bact effects``, the README's list and the report's catalog table.

Adding an effect is one new ``Effect`` subclass in ``REGISTRY`` (plus a
derivation hook in ``augmentations.py`` where its physics is new).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from bact_symbolic.discrepancy.dataset import Dataset
from bact_symbolic.discrepancy.localize import Hints, MisfitPattern, mode_edges
from bact_symbolic.model import Model

if TYPE_CHECKING:
    from bact_symbolic.discrepancy.selection import Change


@dataclass(frozen=True)
class Parameter:
    """A fitted parameter of an effect, in its unit; ``scales`` when its
    value multiplies the model's own value of the parameter it sets (a
    factor over the paper's), else it is that parameter's value."""

    name: str
    unit: str
    description: str
    lower: float
    upper: float
    scales: bool = False


@dataclass(frozen=True)
class Choice:
    """A variant's label: which surface, sensor or coefficient an effect applies to."""

    name: str
    description: str


@dataclass(frozen=True)
class Augmentation:
    """An augmentation of the derivation (``augmentations.REGISTRY`` id and
    options). ``exact_neutral``: at its neutral values the augmented model is
    exactly the paper's (an uncoupled mode, a lag of zero amplitude, factors
    of one), so a model derived with it serves the fits of other effects too."""

    id: str
    options: tuple[tuple[str, int], ...] = ()
    exact_neutral: bool = True


@dataclass(frozen=True)
class Scope:
    """What a dataset offers the effects: the data kinds present, the
    surfaces driven in frequency responses or deflected in statics, the
    sensors measured, the frequency band (Hz) of the responses, the band
    around the model's own modes over the dynamic data's conditions (the
    responses', the RMS rows' and the flutter onsets': ``localize.mode_edges``),
    and the localization's hints."""

    kinds: frozenset[str]
    frf_inputs: tuple[str, ...]
    static_surfaces: tuple[str, ...]
    sensors: tuple[str, ...]
    band_hz: tuple[float, float] | None
    modes_hz: tuple[float, float] | None = None
    hints: Hints = field(default_factory=Hints)

    @classmethod
    def of(cls, dataset: Dataset, model: Model, hints: Hints | None = None) -> Scope:
        from bact_symbolic.discrepancy.predict import static_deflections_deg

        surfaces = model.surface_names
        frf_inputs = tuple(j for j in surfaces if any(c.input == j for c in dataset.channels))
        static_surfaces: tuple[str, ...] = ()
        if dataset.static is not None:
            deflections = static_deflections_deg(dataset.static, surfaces)
            static_surfaces = tuple(j for k, j in enumerate(surfaces) if (deflections[:, k] != 0).any())
        measured = {c.output for c in dataset.channels} | set(dataset.rms.sensor if dataset.rms is not None else ())
        band = modes = None
        if dataset.channels:
            band = (
                min(float(c.frequency_hz.min()) for c in dataset.channels),
                max(float(c.frequency_hz.max()) for c in dataset.channels),
            )
        # the model's own modes at the dynamic data's conditions (the flutter onsets' too: a fitted mode
        # there stands for a change of those, with or without frequency responses; found by review)
        conditions = {(c.q_psf, c.velocity_fps) for c in dataset.channels}
        for rows in (dataset.rms, dataset.flutter):
            if rows is not None:
                conditions |= set(zip(rows.q_psf.tolist(), rows.velocity_fps.tolist(), strict=True))
        if conditions:
            edges = [mode_edges(model, q, u) for q, u in sorted(conditions)]
            modes = (min(e[0] for e in edges), max(e[1] for e in edges))
        sensors = tuple(s for s in model.sensor_names if s in measured)
        return cls(frozenset(dataset.kinds), frf_inputs, static_surfaces, sensors, band, modes, hints or Hints())


Variant = tuple[tuple[str, str], ...]
DYNAMIC = frozenset({"frf", "rms", "flutter"})
ALL_KINDS = frozenset({"frf", "static", "rms", "flutter"})


def _g(value: float) -> str:
    return f"{value:.3g}"


def value_with_sigma(value: float, sigma: float) -> str:
    """``value ± σ``: σ to 2 significant digits and the value to the same decimal place
    (12.031 ± 0.049, not 12 ± 0.0486: found by review, a value printed more coarsely than
    its σ read as the value hidden); 3 significant digits where that would be unreadable."""
    return " ± ".join(_with_sigma(value, sigma))


def _with_sigma(value: float, sigma: float) -> tuple[str, str]:
    """The two numbers of ``value_with_sigma``, as text (Python's, exponents as ``e``)."""
    if not (math.isfinite(sigma) and sigma > 0 and math.isfinite(value)):
        return _g(value), _g(sigma)
    decimals = 1 - math.floor(math.log10(sigma))
    if decimals < 0 or decimals > 8 or abs(value) >= 1e6:
        return f"{value:.4g}", f"{sigma:.2g}"
    return f"{value:.{decimals}f}", f"{sigma:.{decimals}f}"


def _pm(values: Mapping[str, float], sigmas: Mapping[str, float], name: str, scale: float = 1.0) -> str:
    """``value ± σ`` in text (``value_with_sigma``)."""
    sigma = sigmas.get(name, math.nan)
    text = _g(scale * values[name])
    if math.isinf(sigma):
        return f"{text} (not determined by the data)"
    return value_with_sigma(scale * values[name], scale * sigma) if math.isfinite(sigma) else text


def _pm_tex(values: Mapping[str, float], sigmas: Mapping[str, float], name: str, scale: float = 1.0) -> str:
    """``value \\pm σ`` in LaTeX math, to the places ``value_with_sigma`` gives (as the text does)."""
    from bact_symbolic.report.latex import number_tex

    sigma = sigmas.get(name, math.nan)
    text = number_tex(scale * values[name], 3)
    if math.isinf(sigma):
        return f"{text}\\ (\\text{{not determined by the data}})"
    if not math.isfinite(sigma):
        return text
    value_text, sigma_text = (_exponent_tex(part) for part in _with_sigma(scale * values[name], scale * sigma))
    return f"{value_text} \\pm {sigma_text}"


def _exponent_tex(text: str) -> str:
    """A number's text with its exponent (``1.2e-05``) as ×10^n in LaTeX math."""
    if "e" not in text:
        return text
    mantissa, exponent = text.split("e")
    return rf"{mantissa}\times 10^{{{int(exponent)}}}"


def _stated_by(model: Model, names: Sequence[str], tex: bool = False) -> str:
    """Where the model's values of ``names`` come from, as the effects' texts name it: the paper's
    table ("Table 3"), the run's --set, or the model's parameter file, joined by "and" where they
    differ (found by review: a custom system's own values were said to be Table 5's)."""

    def where(source: str) -> str:
        if source.startswith("Table"):
            return source.split(":")[0]
        if source == "override":
            return r"\texttt{-{}-set}" if tex else "--set"
        return "the model's parameter file"

    return " and ".join(dict.fromkeys(where(model.parameters.sources.get(name, "")) for name in names))


def _whose_value(model: Model, name: str, value: str, tex: bool = False) -> str:
    """ "the paper's value 1.49 per rad", or "the model's value 2 per rad (--set)" where the value is not
    a table's (found by review: a --set C_Mα was "the paper's value")."""
    by = _stated_by(model, [name], tex)
    if by.startswith("Table"):
        return f"the paper's value {value} per rad"
    return f"the model's value {value} per rad ({by})"


def _not_stated(model: Model, names: Sequence[str], paper: str, tex: bool = False) -> str:
    """ "not Table 1's 0.02, 0.04" (or "not 0.02, 0.04 (the model's parameter file)")."""
    by = _stated_by(model, names, tex)
    return f"not {by}'s {paper}" if by.startswith("Table") and " and " not in by else f"not {paper} ({by})"


def _symbol_tex(name: str) -> str:
    """A coordinate's name in LaTeX: Greek letters by their macro (``theta`` → ``\\theta``)."""
    greek = {"alpha", "beta", "gamma", "delta", "eta", "theta", "xi", "phi", "psi", "zeta"}
    return f"\\{name}" if name in greek else name


class Effect:
    """Base of the registry's effects (see the module docstring). Subclasses
    set the class attributes and override what differs."""

    id: ClassVar[str] = ""
    description: ClassVar[str] = ""
    #: What the effect changes in the model, in LaTeX (the report's catalog table).
    changes_tex: ClassVar[str] = ""
    choices: ClassVar[tuple[Choice, ...]] = ()
    fitted: ClassVar[tuple[Parameter, ...]] = ()
    augmentation: ClassVar[Augmentation | None] = None
    #: Data kinds that can inform it.
    informed_by: ClassVar[frozenset[str]] = ALL_KINDS
    #: Model parameters held at a value while it is fitted (name → value).
    fixed: ClassVar[Mapping[str, float]] = {}

    def parameters(self, model: Model) -> tuple[Parameter, ...]:
        """The fitted parameters for a model (their names may follow the model's)."""
        return self.fitted

    def variants(self, model: Model, scope: Scope) -> list[dict[str, str]]:
        """The labels of each variant this dataset can inform ([{}]: one, unlabelled; []: none)."""
        return [{}] if scope.kinds & self.informed_by else []

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        """Fitted parameter → the model parameter it sets."""
        raise NotImplementedError

    def neutral(self, model: Model, variant: Mapping[str, str]) -> tuple[float, ...]:
        """The values at which the effect is absent, for ``model`` (one that carries its augmentation)."""
        targets = self.targets(model, variant)
        return tuple(1.0 if p.scales else model.parameters[targets[p.name]] for p in self.parameters(model))

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        """Starting points of the fit, the most likely first."""
        return (self.neutral(model, variant),)

    def settings(self, base: Model, variant: Mapping[str, str], values: Mapping[str, float]) -> dict[str, float]:
        """Model parameter → value for fitted ``values`` (factors apply to ``base``'s values)."""
        targets = self.targets(base, variant)
        out = {}
        for p in self.parameters(base):
            value = values[p.name]
            out[targets[p.name]] = value * base.parameters[targets[p.name]] if p.scales else value
        return out

    def _stated(self, model: Model, variant: Mapping[str, str], tex: bool = False) -> str:
        """Where the model's values of the parameters it sets come from (``_stated_by``)."""
        return _stated_by(model, list(self.targets(model, variant).values()), tex)

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        """One sentence: what the fit found, with uncertainties."""
        raise NotImplementedError

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        """The same sentence in LaTeX."""
        raise NotImplementedError

    def unsupported(self, scope: Scope, patterns: tuple[MisfitPattern | None, MisfitPattern | None]) -> str | None:
        """Why fitting this effect on top of a fit is pointless (None: fit it):
        ``patterns`` (``localize.misfit_pattern`` of magnitude and phase, and of
        magnitude alone) is that fit's misfit along frequency."""
        return None

    def implausible(self, values: Mapping[str, float], scope: Scope, change: Change) -> str | None:
        """Why a fit of this effect cannot be what the data show (None: nothing
        against it); ``change`` (``selection.Change``) says where along
        frequency the fit it extends misfits and where this fit improved on it."""
        return None


class NoEffect(Effect):
    id = "none"
    description = "The paper's model as it is: nothing is missing."
    changes_tex = "the paper's model"

    def variants(self, model: Model, scope: Scope) -> list[dict[str, str]]:
        return []

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        return {}

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return "The paper's model."

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return "The paper's model."


class ControlEffectiveness(Effect):
    id = "control_effectiveness"
    description = "A surface's lift or pitching-moment effectiveness differs from the paper's by a factor."
    changes_tex = r"a factor on a surface's $C_{L_\delta}$ or $C_{M_\delta}$ in Eqs (15)--(16)"
    choices = (
        Choice("surface", "the control surface"),
        Choice("coefficient", "C_L (lift) or C_M (pitching moment)"),
    )
    fitted = (Parameter("factor", "-", "the effectiveness over the paper's", -5.0, 20.0),)
    augmentation = Augmentation("control_effectiveness")
    COEFFICIENTS: ClassVar[dict[str, tuple[str, str]]] = {"C_L": ("lift", "L"), "C_M": ("pitching-moment", "M")}

    def variants(self, model: Model, scope: Scope) -> list[dict[str, str]]:
        surfaces = [j for j in model.surface_names if j in scope.frf_inputs or j in scope.static_surfaces]
        return [{"surface": j, "coefficient": c} for j in surfaces for c in self.COEFFICIENTS]

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        letter = self.COEFFICIENTS[variant["coefficient"]][1]
        return {"factor": f"factor_C{letter}_{variant['surface']}"}

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        return (*super().starts(model, variant, scope), (3.0,))

    def _name(self, variant) -> str:
        letter = self.COEFFICIENTS[variant["coefficient"]][1]
        return f"C_{letter}delta_{variant['surface']}"

    def _paper(self, model, variant) -> float:
        return model.parameters[self._name(variant)]

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        word = self.COEFFICIENTS[variant["coefficient"]][0]
        return (
            f"The {model.surface_labels[variant['surface']]}'s {word} effectiveness {variant['coefficient']}δ is "
            f"{_pm(values, sigmas, 'factor')} times "
            f"{_whose_value(model, self._name(variant), f'{self._paper(model, variant):g}')}."
        )

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        word = self.COEFFICIENTS[variant["coefficient"]][0]
        letter = self.COEFFICIENTS[variant["coefficient"]][1]
        return (
            f"The {model.surface_labels[variant['surface']]}'s {word} effectiveness "
            f"$C_{{{letter}_\\delta}}$ is ${_pm_tex(values, sigmas, 'factor')}$ times "
            f"{_whose_value(model, self._name(variant), f'${self._paper(model, variant):g}$', tex=True)}."
        )


class SurfaceAerodynamics(Effect):
    id = "surface_aerodynamics"
    description = (
        "A surface the model gives no aerodynamic effectiveness (C_Lδ = C_Mδ = 0: the lower spoiler, of which "
        "the paper has no data) has lift and pitching-moment derivatives."
    )
    changes_tex = r"non-zero $C_{L_\delta}$, $C_{M_\delta}$ of a surface that has none in the model (Eqs (15)--(16))"
    choices = (Choice("surface", "a control surface whose C_Lδ and C_Mδ are both zero in the model"),)
    fitted = (
        Parameter("C_L_delta", "1/rad", "lift per radian of deflection", -10.0, 10.0),
        Parameter("C_M_delta", "1/rad", "pitching moment per radian of deflection", -10.0, 10.0),
    )
    informed_by = frozenset({"frf", "static"})
    #: Starts away from (0, 0), where the surface moves nothing: its responses are exactly zero, whose
    #: logarithm the fit cannot follow; at about the upper spoiler's size.
    #: Zero-lift starts come first: where the data do not see the lift (static pitch alone), the
    #: undetermined C_Lδ stays at zero, not at a start's value (found by review: 0.2 was written).
    STARTS = ((0.0, 0.05), (0.0, -0.05), (0.2, 0.05), (-0.2, -0.05), (0.2, -0.05), (-0.2, 0.05))

    def variants(self, model: Model, scope: Scope) -> list[dict[str, str]]:
        p = model.parameters
        driven = [j for j in model.surface_names if j in scope.frf_inputs or j in scope.static_surfaces]
        return [{"surface": j} for j in driven if p[f"C_Ldelta_{j}"] == 0 and p[f"C_Mdelta_{j}"] == 0]

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        j = variant["surface"]
        return {"C_L_delta": f"C_Ldelta_{j}", "C_M_delta": f"C_Mdelta_{j}"}

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        """The data's linear estimate first (``linear_estimates``), then ``STARTS``."""
        first = [
            tuple(min(max(x, p.lower), p.upper) for x, p in zip(values, self.fitted, strict=True))
            for surface, *values in scope.hints.surface_derivatives
            if surface == variant["surface"]
        ]
        return (*first, *self.STARTS)

    def linear_estimates(
        self,
        dataset: Dataset,
        model: Model,
        scope: Scope,
        model_points: np.ndarray,
        frf_points: Callable[[Model], np.ndarray],
    ) -> tuple[tuple[str, float, float], ...]:
        """(surface, C_Lδ, C_Mδ) for each variant's surface driven in the frequency responses: the
        weighted least-squares fit of its measured responses, which are affine in the two derivatives,
        from the model's responses (``model_points``, where its derivatives are zero: every point, as
        ``frf_points(model)`` gives them) and those at unit values."""
        out = []
        inputs = np.concatenate([np.full(c.frequency_hz.size, c.input) for c in dataset.channels])
        measured = np.concatenate([c.response for c in dataset.channels])
        for j in (v["surface"] for v in self.variants(model, scope)):
            rows = (inputs == j) & (np.abs(measured) > 0)
            if not rows.any():
                continue
            names = self.targets(model, {"surface": j})
            at_zero = model_points[rows]
            columns = [frf_points(model.with_parameters(**{names[p.name]: 1.0}))[rows] - at_zero for p in self.fitted]
            weight = 1.0 / np.abs(measured[rows])  # relative error: the fit's log-magnitude residuals, near the data
            X = np.stack([column * weight for column in columns], axis=-1)
            y = (measured[rows] - at_zero) * weight
            coefficients, *_ = np.linalg.lstsq(np.concatenate([X.real, X.imag]), np.concatenate([y.real, y.imag]))
            if np.all(np.isfinite(coefficients)):
                out.append((j, *(float(x) for x in coefficients)))
        return tuple(out)

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"The {model.surface_labels[variant['surface']]} has lift and pitching-moment effectiveness C_Lδ = "
            f"{_pm(values, sigmas, 'C_L_delta')} and C_Mδ = {_pm(values, sigmas, 'C_M_delta')} per rad "
            "(the model has none)."
        )

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"The {model.surface_labels[variant['surface']]} has lift and pitching-moment effectiveness "
            f"$C_{{L_\\delta}} = {_pm_tex(values, sigmas, 'C_L_delta')}$ and "
            f"$C_{{M_\\delta}} = {_pm_tex(values, sigmas, 'C_M_delta')}$ per rad "
            "(the model has none)."
        )


class ControlRateDerivatives(Effect):
    id = "control_rate_derivatives"
    description = "A surface has lift and moment derivatives in its deflection rate (the paper assumed zero)."
    changes_tex = r"non-zero $C_{L_{\dot\delta}}$, $C_{M_{\dot\delta}}$ of a surface (zero in the paper)"
    choices = (Choice("surface", "the control surface"),)
    fitted = (
        Parameter("C_L_rate", "1/rad", "lift per reduced deflection rate", -30.0, 30.0),
        Parameter("C_M_rate", "1/rad", "pitching moment per reduced deflection rate", -30.0, 30.0),
    )
    informed_by = frozenset({"frf"})

    def variants(self, model: Model, scope: Scope) -> list[dict[str, str]]:
        return [{"surface": j} for j in scope.frf_inputs]

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        j = variant["surface"]
        return {"C_L_rate": f"C_Ldeltadot_{j}", "C_M_rate": f"C_Mdeltadot_{j}"}

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        # the neutral start can stall in a flat valley (measured: one of six starts)
        return (*super().starts(model, variant, scope), (-1.0, -0.5), (1.0, 0.5))

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"The {model.surface_labels[variant['surface']]} has rate derivatives C_Lδ̇ = "
            f"{_pm(values, sigmas, 'C_L_rate')} and C_Mδ̇ = {_pm(values, sigmas, 'C_M_rate')} per rad "
            "(the paper assumed zero)."
        )

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"The {model.surface_labels[variant['surface']]} has rate derivatives "
            f"$C_{{L_{{\\dot\\delta}}}} = {_pm_tex(values, sigmas, 'C_L_rate')}$ and "
            f"$C_{{M_{{\\dot\\delta}}}} = {_pm_tex(values, sigmas, 'C_M_rate')}$ per rad (the paper assumed zero)."
        )


class TimeDelay(Effect):
    id = "time_delay"
    description = "Every surface command reaches its actuator late by a pure delay."
    changes_tex = r"a [4/4] Pad\'e delay $e^{-s\tau}$ in every command path, as extra states"
    fitted = (Parameter("delay_s", "s", "the delay", 1e-5, 0.05),)
    # neutral τ is small, not zero (the Padé states need τ > 0): only its own fits carry it
    augmentation = Augmentation("time_delay", (("order", 4),), exact_neutral=False)
    informed_by = frozenset({"frf"})

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        return {"delay_s": "delay_s"}

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        hint = min(max(scope.hints.delay_s or 0.003, 2e-4), 0.04)
        return ((hint,), (0.002,), (0.01,))

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"Every surface command reaches its actuator {_pm(values, sigmas, 'delay_s', 1000.0)} ms late "
            "(a pure delay, as from digital control or computation; open-loop data cannot tell it from the "
            "same delay in the sensors' signals, or from their filters' low-frequency group delay)."
        )

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"Every surface command reaches its actuator ${_pm_tex(values, sigmas, 'delay_s', 1000.0)}$~ms late "
            "(a pure delay, as from digital control or computation; open-loop data cannot tell it from the "
            "same delay in the sensors' signals, or from their filters' low-frequency group delay)."
        )


class StructuralMode(Effect):
    id = "structural_mode"
    description = "A further flexible mode couples with pitch and plunge and shows in the accelerometers."
    changes_tex = (
        r"a further coordinate $\xi$ with modal mass, stiffness and damping; forces by virtual work of its "
        r"aerodynamic shape; sensors see their own span station's shape"
    )
    fitted = (
        Parameter("frequency_hz", "Hz", "the mode's frequency", 4.0, 80.0),
        Parameter("damping_ratio", "-", "the mode's damping ratio", 0.002, 0.3),
        Parameter("phi_h_ft", "ft/ft", "aerodynamic shape: plunge per unit mode", -3.0, 3.0),
        Parameter("phi_theta_rad_per_ft", "rad/ft", "aerodynamic shape: pitch per unit mode", -3.0, 3.0),
    )
    augmentation = Augmentation("structural_mode")
    informed_by = DYNAMIC
    fixed: ClassVar[Mapping[str, float]] = {"mode_mass": 1.0}
    #: How far outside the measured band (as a ratio of frequencies) a fitted mode may sit.
    BAND_MARGIN = 1.5
    #: How far above the band (as a ratio to its top) a mode may sit whose mass line the top of the band shows.
    ABOVE_BAND = 3.0
    #: The least share of the fit's improvement that must lie near the mode's frequency.
    LOCAL_SHARE = 0.5

    @staticmethod
    def sides(model: Model) -> tuple[str, ...]:
        return tuple(dict.fromkeys(model.module.SENSOR_SIDES[s] for s in model.sensor_names))

    def parameters(self, model: Model) -> tuple[Parameter, ...]:
        shapes = []
        for side in self.sides(model):
            shapes.append(Parameter(f"phi_h_{side}_ft", "ft/ft", f"shape at the {side} sensors: plunge", -3.0, 3.0))
            shapes.append(
                Parameter(f"phi_theta_{side}_rad_per_ft", "rad/ft", f"shape at the {side} sensors: pitch", -3.0, 3.0)
            )
        return (*self.fitted, *shapes)

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        out = {
            "frequency_hz": "mode_frequency_hz",
            "damping_ratio": "mode_damping_ratio",
            "phi_h_ft": "mode_phi_h",
            "phi_theta_rad_per_ft": "mode_phi_theta",
        }
        for side in self.sides(model):
            out[f"phi_h_{side}_ft"] = f"mode_phi_h_{side}"
            out[f"phi_theta_{side}_rad_per_ft"] = f"mode_phi_theta_{side}"
        return out

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        """At the misfit's frequency (the hint), then at a few others where a
        fit could be plausible: in or near the band, away from the model's own modes."""
        f0 = scope.hints.mode_frequency_hz or 10.0
        shapes = (0.05,) * (len(self.parameters(model)) - 2)
        others = [f for f in (6.0, 14.0, 25.0) if abs(f - f0) > 2.0]
        if scope.band_hz is not None:
            others = [f for f in others if f <= scope.band_hz[1] * self.BAND_MARGIN]
        if scope.modes_hz is not None:
            others = [f for f in others if not scope.modes_hz[0] <= f <= scope.modes_hz[1]]
        return tuple((f, 0.02, *shapes) for f in (f0, *others))

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"A further structural mode at {_pm(values, sigmas, 'frequency_hz')} Hz (damping ratio "
            f"{_pm(values, sigmas, 'damping_ratio')}) couples with pitch and plunge through the aerodynamic "
            "forces and shows in the accelerometers."
        )

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"A further structural mode at ${_pm_tex(values, sigmas, 'frequency_hz')}$~Hz (damping ratio "
            f"${_pm_tex(values, sigmas, 'damping_ratio')}$) couples with pitch and plunge through the aerodynamic "
            "forces and shows in the accelerometers."
        )

    def unsupported(self, scope: Scope, patterns: tuple[MisfitPattern | None, MisfitPattern | None]) -> str | None:
        """A further mode explains a misfit localized away from the model's
        own modes, or, for a mode near the top of the band, one growing
        toward it in magnitude (a delay's grows in phase alone); with no such
        misfit in the fit it would extend, it is not fitted."""
        if scope.band_hz is None:
            return None  # no frequency responses: nothing to locate it by
        pattern, magnitude = patterns
        if pattern is None:
            return "the misfit is neither localized nor growing toward the top of the band"
        if pattern.kind == "growing" and getattr(magnitude, "kind", None) != "growing":
            return "the misfit growing toward the top of the band is in phase, not in magnitude as a mode's would be"
        return None

    @staticmethod
    def _among_own_modes(f: float, own: tuple[float, float] | None) -> str | None:
        """Why a mode at f Hz among the model's own modes (``Scope.modes_hz``) is refused (None: it is not)."""
        if own is None or not own[0] <= f <= own[1]:
            return None
        return (
            f"its frequency {f:.3g} Hz is among the model's own modes ({own[0]:.3g}-{own[1]:.3g} Hz), where it "
            "would stand for a change of those"
        )

    def implausible(self, values: Mapping[str, float], scope: Scope, change: Change) -> str | None:
        """A fitted mode is what the data show only if the misfit it extends
        has a mode's pattern (``unsupported``), it sits in or near the measured
        band, away from the model's own modes (there it would stand for a
        change of those, which other effects describe), at the pattern's
        frequency, and most of its improvement lies around its frequency; or it
        sits far above the band (up to ``ABOVE_BAND`` times its top: the paper's
        next mode is above six times the pitch and plunge frequencies), the
        misfit grows toward the top, and most of its improvement lies there, its
        mass line's. Otherwise its parameters are standing in for another effect."""
        if scope.band_hz is None:  # nothing to locate it by but the model's own modes (found by review: on RMS
            # data alone an 8-parameter mode fitted at 5 Hz, among them, tied with the sensor station hidden)
            return self._among_own_modes(values["frequency_hz"], scope.modes_hz)
        reason = self.unsupported(scope, (change.pattern, change.magnitude_pattern))
        if reason is not None:
            return reason
        low, high = scope.band_hz
        f, margin, pattern = values["frequency_hz"], self.BAND_MARGIN, change.pattern
        if not low <= f <= high * self.ABOVE_BAND:
            return (
                f"its frequency {f:.3g} Hz is outside the measured band {low:.3g}-{high:.3g} Hz "
                f"(a mode up to {self.ABOVE_BAND:g} times its top shows in it)"
            )
        far_above = f > high * margin
        if far_above and pattern.kind != "growing":
            return f"its frequency {f:.3g} Hz is far above the band, but the misfit does not grow toward its top"
        among = self._among_own_modes(f, scope.modes_hz)
        if among is not None:
            return among
        if pattern.kind == "localized" and not pattern.frequency_hz / margin <= f <= pattern.frequency_hz * margin:
            return f"the localized misfit is near {pattern.frequency_hz:.3g} Hz, not at its frequency {f:.3g} Hz"
        if pattern.kind == "growing" and f < high / margin:
            return f"the misfit grows toward {high:.3g} Hz, far above its frequency {f:.3g} Hz"
        if far_above:  # it shows through its mass line, at the top of the band
            share = change.share(high / margin, high)
            if share < self.LOCAL_SHARE:
                return (
                    f"{share:.0%} of its improvement lies within a factor {margin:g} of the band's top {high:.3g} Hz, "
                    f"below its frequency {f:.3g} Hz (at least {self.LOCAL_SHARE:.0%} for a mode above the band)"
                )
            return None
        share = change.share(f / margin, f * margin)
        if share < self.LOCAL_SHARE:
            return (
                f"{share:.0%} of its improvement lies within a factor {margin:g} of its frequency {f:.3g} Hz "
                f"(at least {self.LOCAL_SHARE:.0%} for a mode)"
            )
        return None


class UnsteadyAerodynamics(Effect):
    id = "unsteady_aerodynamics"
    description = "The circulatory lift lags the motion (one lag state) instead of following it quasi-steadily."
    changes_tex = (
        r"circulatory lag states: $C(\bar s) = 1 - A\bar s/(\bar s + b)$ on the $\alpha$ forces ($\bar s = sc/2U$)"
    )
    fitted = (
        Parameter("lag_amplitude", "-", "the lag's amplitude A", 0.0, 1.5),
        Parameter("lag_pole", "-", "the lag's reduced pole b (on the semichord)", 0.005, 3.0),
    )
    augmentation = Augmentation("circulatory_lags", (("count", 1),))
    informed_by = DYNAMIC

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        return {"lag_amplitude": "lag_amplitude_1", "lag_pole": "lag_pole_1"}

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        return ((0.3, 0.1), (0.5, 0.3))

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"The circulatory lift lags the motion: C(k) ≈ 1 − A ik/(ik + b) with A = "
            f"{_pm(values, sigmas, 'lag_amplitude')} and b = {_pm(values, sigmas, 'lag_pole')} (k on the semichord) "
            "instead of quasi-steady aerodynamics."
        )

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            r"The circulatory lift lags the motion: $C(k) \approx 1 - A\,ik/(ik + b)$ with "
            f"$A = {_pm_tex(values, sigmas, 'lag_amplitude')}$ and $b = {_pm_tex(values, sigmas, 'lag_pole')}$ "
            "($k$ on the semichord) instead of quasi-steady aerodynamics."
        )


class StructuralDamping(Effect):
    id = "structural_damping"
    description = "The structural damping ratios of the wing's coordinates differ from Table 1's."
    changes_tex = "Eq (11) with other damping ratios"
    informed_by = DYNAMIC

    def parameters(self, model: Model) -> tuple[Parameter, ...]:
        return tuple(
            Parameter(f"zeta_{c}", "-", f"damping ratio of {model.coordinate_labels.get(c, c)}", 0.0, 0.3)
            for c in model.coordinate_names
            if f"zeta_{c}" in model.parameter_names
        )

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        return {p.name: p.name for p in self.parameters(model)}

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        neutral = self.neutral(model, variant)
        return (neutral, (0.02,) * len(neutral))

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        paper = ", ".join(f"{model.parameters[p.name]:g}" for p in self.parameters(model))
        found = " and ".join(
            f"ζ_{p.name.removeprefix('zeta_')} = {_pm(values, sigmas, p.name)}" for p in self.parameters(model)
        )
        stated = _not_stated(model, [p.name for p in self.parameters(model)], paper)
        return f"The structural damping ratios are {found}, {stated}."

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        paper = ", ".join(f"${model.parameters[p.name]:g}$" for p in self.parameters(model))
        found = " and ".join(
            f"$\\zeta_{{{_symbol_tex(p.name.removeprefix('zeta_'))}}} = {_pm_tex(values, sigmas, p.name)}$"
            for p in self.parameters(model)
        )
        stated = _not_stated(model, [p.name for p in self.parameters(model)], paper, tex=True)
        return f"The structural damping ratios are {found}, {stated}."


class StructuralStiffness(Effect):
    id = "structural_stiffness"
    description = "A spring of the mount (plunge or pitch) is stiffer or softer than Table 1's, by a factor."
    changes_tex = r"Eq (11) with the spring $K_h$ or $K_\theta$ times a factor"
    choices = (Choice("coordinate", "the wing's coordinate whose spring it is"),)
    fitted = (Parameter("factor", "-", "the spring over the model's", 0.3, 3.0, scales=True),)
    #: The coordinates' names in text (the others by their own names).
    SYMBOLS: ClassVar[dict[str, str]] = {"theta": "θ"}

    def variants(self, model: Model, scope: Scope) -> list[dict[str, str]]:
        if not scope.kinds & self.informed_by:
            return []
        # one spring per variant: static pitch sees K_θ and not K_h, and a factor it cannot see would be
        # charged in the criterion all the same (found by review: a tie with C_Mα that hung on the row count)
        return [{"coordinate": c} for c in model.coordinate_names if f"K_{c}" in model.parameter_names]

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        return {"factor": f"K_{variant['coordinate']}"}

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        return ((1.0,), (1.1,), (0.9,))

    def _spring(self, model: Model, variant: Mapping[str, str], tex: bool) -> tuple[str, str]:
        """The spring's name and the model's value with its unit."""
        c = variant["coordinate"]
        name = f"K_{c}"
        value, unit = model.parameters[name], model.parameters.units.get(name, "")
        if tex:
            return f"$K_{{{_symbol_tex(c)}}}$", f"${value:g}$~{unit}"
        return f"K_{self.SYMBOLS.get(c, c)}", f"{value:g} {unit}".strip()

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        name, value = self._spring(model, variant, False)
        label = model.coordinate_labels.get(variant["coordinate"], variant["coordinate"])
        return (
            f"The mount's {label} spring {name} is {_pm(values, sigmas, 'factor')} times the model's {value} "
            f"({self._stated(model, variant)})."
        )

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        name, value = self._spring(model, variant, True)
        label = model.coordinate_labels.get(variant["coordinate"], variant["coordinate"])
        return (
            f"The mount's {label} spring {name} is ${_pm_tex(values, sigmas, 'factor')}$ times the model's {value} "
            f"({self._stated(model, variant, True)})."
        )


class ActuatorDynamics(Effect):
    id = "actuator_dynamics"
    description = "A surface's actuator has another gain, natural frequency or damping than Table 3's."
    changes_tex = "Eq (23) with another gain, frequency and damping"
    choices = (Choice("surface", "the control surface"),)
    fitted = (
        Parameter("gain", "-", "actuator gain", 0.1, 5.0),
        Parameter("frequency_rad_s", "rad/s", "actuator natural frequency", 20.0, 1500.0),
        Parameter("damping_ratio", "-", "actuator damping ratio", 0.05, 3.0),
    )
    informed_by = frozenset({"frf"})

    def variants(self, model: Model, scope: Scope) -> list[dict[str, str]]:
        return [{"surface": j} for j in scope.frf_inputs]

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        j = variant["surface"]
        return {"gain": f"k_{j}", "frequency_rad_s": f"omega_{j}", "damping_ratio": f"zeta_{j}"}

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        k, omega, zeta = self.neutral(model, variant)
        return ((k, omega, zeta), (k, 0.7 * omega, 1.3 * zeta), (k, 1.4 * omega, 0.8 * zeta))

    def _paper(self, model, variant) -> str:
        j = variant["surface"]
        p = model.parameters
        return f"{p[f'k_{j}']:g}, {p[f'omega_{j}']:g} rad/s, {p[f'zeta_{j}']:g}"

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"The {model.surface_labels[variant['surface']]} actuator has gain {_pm(values, sigmas, 'gain')}, "
            f"frequency {_pm(values, sigmas, 'frequency_rad_s')} rad/s and damping ratio "
            f"{_pm(values, sigmas, 'damping_ratio')} ({self._stated(model, variant)}: {self._paper(model, variant)})."
        )

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"The {model.surface_labels[variant['surface']]} actuator has gain ${_pm_tex(values, sigmas, 'gain')}$, "
            f"frequency ${_pm_tex(values, sigmas, 'frequency_rad_s')}$~rad/s and damping ratio "
            f"${_pm_tex(values, sigmas, 'damping_ratio')}$ ({self._stated(model, variant, True)}: "
            f"{self._paper(model, variant)})."
        )


class SensorLocation(Effect):
    id = "sensor_location"
    description = "An accelerometer sits at another chordwise station than Table 5's."
    changes_tex = "Eq (25) with another station $d$"
    choices = (Choice("sensor", "the accelerometer"),)
    fitted = (Parameter("d_ft", "ft", "station aft of the shear center", -2.0, 2.0),)
    informed_by = frozenset({"frf", "rms"})

    def variants(self, model: Model, scope: Scope) -> list[dict[str, str]]:
        return [{"sensor": s} for s in scope.sensors]

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        return {"d_ft": f"d_{variant['sensor']}"}

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        (d,) = self.neutral(model, variant)
        return ((d,), (d - 0.3,), (d + 0.3,))

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        sensor = variant["sensor"]
        return (
            f"The {model.short_name(sensor)} accelerometer sits {_pm(values, sigmas, 'd_ft')} ft aft of the shear "
            "center, "
            f"not {model.parameters[f'd_{sensor}']:g} ft as {_stated_by(model, [f'd_{sensor}'])} says."
        )

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        sensor = variant["sensor"]
        by = _stated_by(model, [f"d_{sensor}"], True)
        return (
            f"The {model.short_name(sensor)} accelerometer sits ${_pm_tex(values, sigmas, 'd_ft')}$~ft aft of the "
            f"shear center, not ${model.parameters[f'd_{sensor}']:g}$~ft as {by} says."
        )


class SensorGain(Effect):
    id = "sensor_gain"
    description = "An accelerometer reads its acceleration times a factor (its calibration is off)."
    changes_tex = r"Eq (25) times a calibration factor $\kappa$ of one accelerometer"
    choices = (Choice("sensor", "the accelerometer"),)
    fitted = (Parameter("gain", "-", "what it reads per g of acceleration", 0.2, 5.0),)
    augmentation = Augmentation("sensor_gain")
    informed_by = frozenset({"frf", "rms"})

    def variants(self, model: Model, scope: Scope) -> list[dict[str, str]]:
        return [{"sensor": s} for s in scope.sensors]

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        return {"gain": f"gain_{variant['sensor']}"}

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        return ((1.0,), (1.2,), (0.8,))

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"The {model.short_name(variant['sensor'])} accelerometer reads {_pm(values, sigmas, 'gain')} times "
            "its acceleration (its calibration; the model takes it as exact)."
        )

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        return (
            f"The {model.short_name(variant['sensor'])} accelerometer reads ${_pm_tex(values, sigmas, 'gain')}$ "
            "times its acceleration (its calibration; the model takes it as exact)."
        )


#: The stability derivatives an effect can scale, with their names in text and in LaTeX.
STABILITY_DERIVATIVES = {
    "C_Lalpha": ("C_Lα", r"C_{L_\alpha}"),
    "C_Malpha": ("C_Mα", r"C_{M_\alpha}"),
    "C_Lq": ("C_Lq", r"C_{L_q}"),
    "C_Mq": ("C_Mq", r"C_{M_q}"),
    "C_Lalphadot": ("C_Lα̇", r"C_{L_{\dot\alpha}}"),
    "C_Malphadot": ("C_Mα̇", r"C_{M_{\dot\alpha}}"),
}


class StabilityDerivatives(Effect):
    id = "stability_derivatives"
    description = "An aerodynamic stability derivative differs from the paper's value by a factor."
    changes_tex = (
        r"one of $C_{L_\alpha}$, $C_{M_\alpha}$, $C_{L_q}$, $C_{M_q}$, $C_{L_{\dot\alpha}}$, "
        r"$C_{M_{\dot\alpha}}$ (Table 2) times a factor"
    )
    choices = (Choice("coefficient", "the stability derivative: one of " + ", ".join(STABILITY_DERIVATIVES)),)
    fitted = (Parameter("factor", "-", "the derivative over the paper's value", 0.1, 10.0, scales=True),)
    COEFFICIENTS = STABILITY_DERIVATIVES

    def variants(self, model: Model, scope: Scope) -> list[dict[str, str]]:
        if not scope.kinds & self.informed_by:
            return []
        known = model.parameter_names
        return [{"coefficient": c} for c in self.COEFFICIENTS if c in known and model.parameters[c] != 0]

    def targets(self, model: Model, variant: Mapping[str, str]) -> dict[str, str]:
        return {"factor": variant["coefficient"]}

    def starts(self, model: Model, variant: Mapping[str, str], scope: Scope) -> tuple[tuple[float, ...], ...]:
        return ((1.0,), (0.7,), (1.4,))

    def text(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        c = variant["coefficient"]
        return (
            f"The stability derivative {self.COEFFICIENTS[c][0]} is {_pm(values, sigmas, 'factor')} times "
            f"{_whose_value(model, c, f'{model.parameters[c]:g}')}."
        )

    def tex(
        self, model: Model, variant: Mapping[str, str], values: Mapping[str, float], sigmas: Mapping[str, float]
    ) -> str:
        c = variant["coefficient"]
        return (
            f"The stability derivative ${self.COEFFICIENTS[c][1]}$ is ${_pm_tex(values, sigmas, 'factor')}$ times "
            f"{_whose_value(model, c, f'${model.parameters[c]:g}$', tex=True)}."
        )


#: Every effect, by id, in the order of the catalog's listings.
REGISTRY: dict[str, Effect] = {
    e.id: e
    for e in (
        NoEffect(),
        ControlEffectiveness(),
        SurfaceAerodynamics(),
        StabilityDerivatives(),
        ControlRateDerivatives(),
        TimeDelay(),
        StructuralMode(),
        UnsteadyAerodynamics(),
        StructuralDamping(),
        StructuralStiffness(),
        ActuatorDynamics(),
        SensorLocation(),
        SensorGain(),
    )
}


@dataclass(frozen=True)
class Candidate:
    """One variant of one effect, to be fitted: the effect's id, its labels
    and its fitted parameters' names (in the optimizer's order)."""

    effect_id: str
    variant: Variant
    parameter_names: tuple[str, ...]

    @property
    def effect(self) -> Effect:
        return REGISTRY[self.effect_id]

    @property
    def labels(self) -> dict[str, str]:
        return dict(self.variant)

    @property
    def key(self) -> str:
        suffix = ",".join(f"{k}={v}" for k, v in self.variant)
        return f"{self.effect_id}[{suffix}]" if suffix else self.effect_id

    @property
    def augmentation(self) -> Augmentation | None:
        return self.effect.augmentation


def candidates(scope: Scope, model: Model) -> list[Candidate]:
    """Every variant of every registered effect that the dataset (``scope``) can inform, for the model's names."""
    out = []
    for effect in REGISTRY.values():
        names = tuple(p.name for p in effect.parameters(model))
        for variant in effect.variants(model, scope):
            out.append(Candidate(effect.id, tuple(variant.items()), names))
    return out


def listing(model: Model | None = None) -> list[dict]:
    """The catalog as ``bact effects --json`` prints it: id, description and
    parameters (the variant's labels, then the fitted ones) with units."""
    if model is None:
        from bact_symbolic.model import load_model

        model = load_model()
    rows = []
    for effect in REGISTRY.values():
        parameters = [{"name": c.name, "unit": "-"} for c in effect.choices]
        parameters += [{"name": p.name, "unit": p.unit} for p in effect.parameters(model)]
        rows.append({"effect": effect.id, "description": effect.description, "parameters": parameters})
    return rows


def listing_text(rows: Sequence[dict]) -> str:
    """The catalog as plain text: one line per effect, its parameters below."""
    lines = []
    for row in rows:
        lines.append(f"{row['effect']}: {row['description']}")
        if row["parameters"]:
            lines.append("    " + ", ".join(f"{p['name']} ({p['unit']})" for p in row["parameters"]))
    return "\n".join(lines)


def listing_markdown(rows: Sequence[dict]) -> str:
    """The catalog as a Markdown list (the README's)."""
    lines = []
    for row in rows:
        names = ", ".join(f"`{p['name']}`" + (f" ({p['unit']})" if p["unit"] != "-" else "") for p in row["parameters"])
        lines.append(f"- `{row['effect']}`: {row['description']}" + (f" Parameters: {names}." if names else ""))
    return "\n".join(lines)


#: The README's catalog lies between these lines (`python -m bact_symbolic.discrepancy.effects README.md` rewrites it).
README_BEGIN = "<!-- catalog: from the registry of effects (make derive rewrites it) -->"
README_END = "<!-- end of catalog -->"


def readme_with_catalog(text: str, rows: Sequence[dict]) -> str:
    """``text`` (the README) with the catalog block replaced by the registry's list."""
    head, begin, rest = text.partition(README_BEGIN)
    _, end, tail = rest.partition(README_END)
    if not begin or not end:
        raise ValueError(f"the README has no block {README_BEGIN!r} ... {README_END!r}")
    return f"{head}{README_BEGIN}\n{listing_markdown(rows)}\n{README_END}{tail}"


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite the catalog block of the README(s) given on the command line."""
    import sys
    from pathlib import Path

    rows = listing()
    for name in sys.argv[1:] if argv is None else argv:
        path = Path(name)
        text = path.read_text(encoding="utf-8")
        updated = readme_with_catalog(text, rows)
        if updated != text:
            path.write_text(updated, encoding="utf-8")
            print(f"updated the catalog in {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
