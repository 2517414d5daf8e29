"""The physical ranges every number from a user must lie in, stated once.

The command line and the measured-data loader check each number against
one of these ranges before any work is done; a number outside gets one
line that names where it came from (an option, or file, line and column)
and the range:

    bact: error: argument --q-psf: 1e308 is outside the dynamic pressure range 0 to 2000 psf
    frf.csv, line 7, column magnitude: 1e308 is outside the FRF magnitude range above 0 per deg, up to 1e+06 per deg

``Range.argument()`` is the argparse ``type`` of an option, ``Range.check``
the check of a number from anywhere else.

Numbers are read as plain decimal or scientific notation only
(``NUMBER_PATTERN``): Python's wider float syntax (``1_000``, ``inf``,
``nan``, ``infinity``) is refused.
"""

from __future__ import annotations

import argparse
import functools
import math
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from bact_symbolic.errors import InputError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

#: Plain decimal or scientific notation: ``12``, ``-0.5``, ``.5``, ``3.``, ``1.2e-3``.
NUMBER_PATTERN = r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
NUMBER = re.compile(NUMBER_PATTERN)


def parse_number(text: str) -> float:
    """``text`` as a float if it is plain decimal or scientific notation, else ValueError."""
    if not isinstance(text, str) or not NUMBER.fullmatch(text.strip()):
        raise ValueError(f"{text!r} is not a number (plain decimal or scientific notation)")
    return float(text)


#: TOML's number forms beyond plain decimal and scientific: hexadecimal, octal,
#: binary, digits grouped by underscores (``0x10``, ``0o17``, ``0b1``, ``3_000``).
_TOML_NUMBER_TOKEN = re.compile(
    r"(?<![\w.])[+-]?(?:0[xob][0-9A-Fa-f_]+|[0-9][0-9_]*(?:\.[0-9_]*)?(?:[eE][+-]?[0-9_]+)?)(?![\w.])"
)
_KEY_FOLLOWS = re.compile(r"\s*=(?!=)")  # (after a token: it is a key, not a value)
_TOML_STRING = re.compile(r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'')


def _toml_numbers(text: str) -> Iterator[tuple[int, str]]:
    """(line, token) of every number in TOML ``text``, strings, comments and keys
    (a bare key of digits, ``1_000 = 5``, is a name) left out."""
    blanked = _TOML_STRING.sub(lambda match: "\n" * match.group().count("\n") + '""', text)
    for number, line in enumerate(blanked.split("\n"), start=1):  # (TOML's lines end at \n only)
        content = line.split("#", 1)[0]
        for found in _TOML_NUMBER_TOKEN.finditer(content):
            if not _KEY_FOLLOWS.match(content, found.end()):
                yield number, found.group()


def _other_form(token: str) -> bool:
    """Hexadecimal, octal, binary, or digits with an underscore anywhere (``3_80``, ``0.7_7``)."""
    return "_" in token or token.lstrip("+-")[:2] in ("0x", "0o", "0b")


def toml_number_form(text: str) -> tuple[int, str] | None:
    """(line, token) of the first number in TOML ``text`` written in a form other
    than plain decimal or scientific (``0x1``, ``3_80``), or None; strings and
    comments are not looked at. Files are read with ``tomllib`` after this check."""
    return next(((line, token) for line, token in _toml_numbers(text) if _other_form(token)), None)


def check_toml_numbers(text: str, where: str, error: type[InputError] = InputError) -> None:
    """``error`` naming ``where`` and the line if ``text`` holds a number in another form
    (``toml_number_form``) or one beyond a float's range (an integer of 400 digits)."""
    for line, token in _toml_numbers(text):
        if _other_form(token):
            raise error(f"{where}, line {line}: {token!r} is not a number (plain decimal or scientific notation)")
        if math.isinf(float(token)):
            raise error(f"{where}, line {line}: {_shortened(token)} is beyond the range of a number")


def _shortened(text: str) -> str:
    """A number's text cut for a message (an integer of 400 digits)."""
    return text if len(text) <= 24 else text[:20] + "..."


def _number_text(value: float) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


@dataclass(frozen=True)
class Range:
    """A closed (or, with ``low_open``/``high_open``, half-open) interval of
        one physical quantity in one unit. ``integer`` ranges hold counts (a
    whole number, which may be written ``1e3``)."""

    quantity: str
    unit: str
    low: float
    high: float
    low_open: bool = False
    high_open: bool = False
    integer: bool = False

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        low, high = _number_text(self.low), _number_text(self.high)
        if self.low_open and self.high_open:
            return f"above {low} and below {high}{unit}"
        if self.low_open:
            return f"above {low}{unit}, up to {high}{unit}"
        if self.high_open:
            return f"{low}{unit} up to below {high}{unit}"
        return f"{low} to {high}{unit}"

    @functools.cached_property
    def positive(self) -> Range:
        """The same range without its lower end (for quantities that must be above it)."""
        return replace(self, low_open=True)

    def contains(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def refusal(self, text: str) -> str:
        """Why a number is refused: the number as given and the range."""
        return f"{_shortened(text)} is outside the {self.quantity} range {self}"

    def verify(self, value: object) -> float | int:
        """``value`` (a number, or its text read strictly) if it lies in the range; else ValueError saying why."""
        if isinstance(value, str):
            text = value.strip()
            number = parse_number(text)
            if self.integer and re.fullmatch(r"[+-]?[0-9]+", text):
                number = int(text)  # exactly: a float keeps 53 bits (a seed of 2**63 - 1)
        elif isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
            raise ValueError(f"{value!r} is not a number")
        else:
            text = _number_text(value)
            try:
                number = int(value) if self.integer and isinstance(value, int | np.integer) else float(value)
            except OverflowError:  # an integer with hundreds of digits
                number = math.inf
        if isinstance(number, int) and not -1e308 < number < 1e308:
            number = math.inf if number > 0 else -math.inf  # (beyond a float: outside every range)
        if self.integer and math.isfinite(number) and number != int(number):
            raise ValueError(f"{text} is not a whole number")  # (whatever the range: the first reason)
        if not self.contains(number):
            raise ValueError(self.refusal(text))
        return int(number) if self.integer else number

    def check(self, value: object, where: str) -> float | int:
        """``verify`` with InputError naming ``where`` (an option, or file, line and column)."""
        try:
            return self.verify(value)
        except ValueError as error:
            raise InputError(f"{where}: {error}") from None

    def check_array(self, values: ArrayLike, where: str) -> np.ndarray:
        """Every entry of ``values`` in the range; else InputError naming ``where`` and the first outlier."""
        array = np.asarray(values, dtype=float)
        for value in array.reshape(-1):
            self.check(float(value), where)
        return array

    def argument(self) -> Callable[[str], float | int]:
        """An argparse ``type``: the option's text read strictly and checked here; argparse
        reports a refusal as ``argument OPTION: <number> is outside the ... range ...``."""

        def parse(text: str):
            try:
                return self.verify(text)
            except ValueError as error:
                raise argparse.ArgumentTypeError(str(error)) from None

        parse.__name__ = self.quantity.replace(" ", "_")
        return parse


# ---------------------------------------------------------------- the ranges

#: Dynamic pressure q̄.
Q_PSF = Range("dynamic pressure", "psf", 0.0, 2000.0)
#: Freestream (or turbulence reference) speed U.
SPEED_FPS = Range("speed", "fps", 1.0, 3000.0)
#: Mach number (reported only: the aerodynamic data are for Mach 0.77).
MACH = Range("Mach number", "", 0.0, 5.0, low_open=True)
#: Angles: turntable, surface deflections, static pitch.
ANGLE_DEG = Range("angle", "deg", -90.0, 90.0)
#: Frequencies (of a response, a flutter onset, a band limit).
FREQUENCY_HZ = Range("frequency", "Hz", 0.0, 1000.0)
#: A measured flutter onset frequency (its noise is relative to it).
FLUTTER_FREQUENCY_HZ = Range("flutter frequency", "Hz", 0.01, 1000.0)
#: Numbers of samples (of q̄, of frequency).
POINTS = Range("point count", "", 3, 100_000, integer=True)
#: Numbers of speeds of a flutter boundary.
SPEED_COUNT = Range("speed count", "", 1, 10_000, integer=True)
#: Frequency-response magnitudes, output units per degree of command.
FRF_MAGNITUDE = Range("FRF magnitude", "per deg", 0.0, 1e6, low_open=True)
#: Frequency-response phases, wrapped or unwrapped (100 turns either way).
PHASE_DEG = Range("phase", "deg", -36000.0, 36000.0)
#: Coherence of a frequency-response estimate.
COHERENCE = Range("coherence", "", 0.0, 1.0)
#: RMS accelerations in turbulence.
RMS_G = Range("RMS acceleration", "g", 0.0, 1000.0, low_open=True)
#: A dynamic pressure as a fraction of the open-loop flutter dynamic pressure (above 1 only a closed loop is stable).
Q_OVER_QF = Range("fraction of the flutter dynamic pressure", "", 0.0, 5.0, low_open=True)
#: Standard deviations stated in a dataset: of a static pitch reading (deg).
NOISE_DEG = Range("standard deviation", "deg", 1e-6, 90.0)
#: Relative standard deviations and standard deviations of a logarithm.
NOISE_RELATIVE = Range("relative standard deviation", "", 1e-6, 10.0)
#: Numbers of Monte Carlo samples.
SAMPLE_COUNT = Range("sample count", "", 1, 100_000_000, integer=True)
#: Random seeds.
SEED = Range("random seed", "", 0, 2**63 - 1, integer=True)
#: A model parameter set on the command line (``--set``), in the parameter's own unit (Tables 1–5 reach 3000).
PARAMETER = Range("parameter value", "(in the parameter's unit)", -1e6, 1e6)
#: Entries of a controller's A, B, C, D (signals in g, rad and ft, time in s).
CONTROLLER_ENTRY = Range("controller matrix entry", "", -1e8, 1e8)
#: States of a controller.
CONTROLLER_ORDER = Range("controller order", "states", 0, 200, integer=True)
#: The sample period of a digital controller (``dt = 0`` is a continuous one).
SAMPLE_PERIOD_S = Range("sample period", "s", 1e-6, 1.0)
#: The computational delay of a digital controller.
DELAY_SAMPLES = Range("computational delay", "samples", 0, 100, integer=True)
#: The weights of an LQG design (their ratios set the design).
LQG_WEIGHT = Range("LQG weight", "", 1e-12, 1e12)
#: Worker processes of a local Dask cluster (one machine).
WORKER_COUNT = Range("worker count", "", 1, 256, integer=True)
