"""Units at the boundary: one pint registry, parsing to SI floats and formatting for display.

Everything inside spinopt is SI (s, kg, m, N, rad). Problem files and the command line may use any
consistent units (slug, ft, in, lbf, lbm, rpm, deg, deg/s, ...); they are converted here, once.
Angles are SI radians: pint treats them as dimensionless, so an angle is recognised by its unit
name, and a bare number is refused (``0.1`` could be degrees or radians) unless it is exactly 0.
"""

from __future__ import annotations

import math
import re

import pint

from .errors import ProblemError

# Conversion factors for code that formats or builds SI values by hand.
RPM = 2.0 * math.pi / 60.0  # [rad/s per rpm]
DEG = math.pi / 180.0  # [rad per deg]

ureg = pint.UnitRegistry()
for _definition in ("lbm = pound", "rev = revolution", "rpm = revolution / minute"):
    _name = _definition.split("=")[0].strip()
    if _name not in ureg:
        ureg.define(_definition)
Q_ = ureg.Quantity

# name -> (what it is called in messages, two examples). The first example also fixes the
# dimensionality; the SI unit is pint's base unit for it (rad for angles).
DIMENSIONS: dict[str, tuple[str, str, str]] = {
    "time": ("a time", "30 s", "0.5 min"),
    "force": ("a force", "17.3 kN", "3900 lbf"),
    "mass": ("a mass", "304 kg", "670 lbm"),
    "inertia": ("a moment of inertia", "79 kg*m^2", "58 slug*ft^2"),
    "length": ("a length", "0.9 m", "35 in"),
    "angle": ("an angle", "0.1 deg", "0.0017 rad"),
    "angular_rate": ("an angular rate", "120 rpm", "0.5 deg/s"),
    "speed": ("a speed", "4850 m/s", "15900 ft/s"),
    "acceleration": ("an acceleration", "9.81 m/s^2", "32.2 ft/s^2"),
    "damping": ("a damping coefficient (torque x time)", "3.8 N*m*s", "2.8 slug*ft^2/s"),
}
_DIMENSIONALITY = {name: Q_(ex[1]).dimensionality for name, ex in DIMENSIONS.items()}
_ANGLE_UNITS = {"radian", "degree", "arcminute", "arcsecond", "revolution", "turn",
                "milliradian", "microradian", "gradian"}
_NUMBER_FIRST = re.compile(r"^[+-]?(\d|\.\d)")

# Display unit per dimension, and per quantity name where that differs (a name wins).
DISPLAY_UNITS: dict[str, str] = {
    "time": "s",
    "force": "N",
    "mass": "kg",
    "inertia": "kg*m^2",
    "length": "m",
    "angle": "deg",
    "angular_rate": "deg/s",
    "speed": "m/s",
    "acceleration": "m/s^2",
    "damping": "N*m*s",
    "spin_rate": "rpm",
    "thrust": "kN",
    "thrust_misalignment": "deg",
    "thrust_offset": "mm",
    "principal_axis_misalignment": "deg",
    "initial_pitch_rate": "deg/s",
    "pointing_tolerance": "deg",
    "sigma": "deg",
}


def _example(dimension: str) -> str:
    _, a, b = DIMENSIONS[dimension]
    return f'"{a}" or "{b}"'


def _describe(q) -> str:
    """What dimension a parsed quantity has, in words (for error messages)."""
    if q.dimensionless:
        return "a plain number" if not q.units._units else "a ratio, not an angle unit"
    for name, dim in _DIMENSIONALITY.items():
        if q.dimensionality == dim and name != "angle":
            return DIMENSIONS[name][0]
    return f"dimension {q.dimensionality}"


def parse_quantity(value, dimension: str, *, path: str | None = None, key: str | None = None) -> float:
    """A quantity such as ``"17.3 kN"`` (or an exact ``0``) as an SI float [SI unit of ``dimension``].

    ``dimension`` is a key of ``DIMENSIONS``. Raises ``ProblemError`` naming ``path`` and ``key``
    for a bare non-zero number, an unreadable unit, a wrong dimension or a non-finite value.
    """
    if dimension not in DIMENSIONS:
        raise ValueError(f"unknown dimension {dimension!r}; choose from {', '.join(DIMENSIONS)}")
    what = DIMENSIONS[dimension][0]
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        shown = str(value).lower() if isinstance(value, bool) else repr(value)
        raise ProblemError(f"expected {what} (e.g. {_example(dimension)}), got {shown}", path=path, key=key)
    if isinstance(value, (int, float)):
        if value == 0:
            return 0.0
        raise ProblemError(
            f"{value} needs a unit: write {what} such as {_example(dimension)}; only an exact 0 "
            "may go without one", path=path, key=key)
    text = value.strip()
    try:
        q = Q_(text)
        if not isinstance(q, pint.Quantity):  # pint returns a plain number for "0.5"
            q = Q_(float(q))
    except Exception as exc:  # pint raises several types (undefined unit, syntax, tokenizer)
        raise ProblemError(
            f'cannot read "{text}" as {what} ({exc}); write a number then a unit, e.g. '
            f"{_example(dimension)}", path=path, key=key) from None
    units = set(q.units._units)
    if not units:
        if q.magnitude == 0:
            return 0.0
        raise ProblemError(
            f'"{text}" needs a unit: write {what} such as {_example(dimension)}; only an exact 0 '
            "may go without one", path=path, key=key)
    if not _NUMBER_FIRST.match(text):
        raise ProblemError(f'"{text}" has no number: write {what} such as {_example(dimension)}',
                           path=path, key=key)
    if dimension == "angle":
        ok = q.dimensionless and units <= _ANGLE_UNITS
    else:
        ok = q.dimensionality == _DIMENSIONALITY[dimension]
    if ok and dimension == "angular_rate" and "hertz" in units:
        raise ProblemError(
            f'"{text}": Hz is ambiguous for an angular rate (cycles or radians per second?); write '
            'rpm, rev/s, deg/s or rad/s, e.g. "120 rpm"', path=path, key=key)
    if not ok:
        raise ProblemError(
            f'expected {what} (e.g. {_example(dimension)}), got "{text}" ({_describe(q)})',
            path=path, key=key)
    si = float(q.to_base_units().magnitude)
    if not math.isfinite(si):
        raise ProblemError(f'"{text}" is not a finite number', path=path, key=key)
    return si


def _si_factor(unit: str) -> float:
    """SI value of one ``unit`` (e.g. 0.10472 for rpm)."""
    return float(Q_(1.0, unit).to_base_units().magnitude)


def to_unit(value_si: float, unit: str) -> float:
    """An SI value expressed in ``unit`` (``to_unit(12.566, "rpm") == 120``)."""
    return value_si / _si_factor(unit)


def to_si(value: float, unit: str) -> float:
    """A value given in ``unit`` as SI (``to_si(120, "rpm") == 12.566``)."""
    return value * _si_factor(unit)


def display_unit(name: str, dimension: str | None = None) -> str:
    """The display unit for a quantity name, else for its dimension, else SI."""
    return DISPLAY_UNITS.get(name) or DISPLAY_UNITS.get(dimension or "", "")


def format_number(x: float, digits: int = 4) -> str:
    """``x`` to ``digits`` significant digits, no trailing zeros, no exponent for 1e-4 <= |x| < 1e7."""
    if x == 0 or not math.isfinite(x):
        return "0" if x == 0 else str(x)
    magnitude = math.floor(math.log10(abs(x)))
    if -4 <= magnitude < 7:
        text = f"{round(x, digits - 1 - magnitude):.{max(digits - 1 - magnitude, 0)}f}"
        text = text.rstrip("0").rstrip(".") if "." in text else text
        return "0" if text in ("-0", "") else text
    return f"{x:.{digits}g}"


def format_quantity(value_si: float, unit: str, digits: int = 4) -> str:
    """An SI value in ``unit`` with ``digits`` significant digits: ``format_quantity(0.0017453, "deg")``
    gives ``"0.1 deg"``."""
    return f"{format_number(to_unit(value_si, unit), digits)} {unit}"
