"""Units at the boundary: one pint registry, parsing to SI floats and formatting for display.

Everything inside spinopt is SI (s, kg, m, N, rad). Problem files and the command line may use any
consistent units (slug, ft, in, lbf, lbm, rpm, deg, deg/s, ...); they are converted here, once.
Angles are SI radians: pint treats them as dimensionless, so an angle is recognised by its unit
name, and a bare number is refused (``0.1`` could be degrees or radians) unless it is exactly 0.
What a quantity text may look like (one number, then one unit expression) is
``spinopt.quantity_grammar``; this module resolves the unit with pint and checks its dimension.
"""

from __future__ import annotations

import math
import os
import reprlib
import sys
import threading
from functools import lru_cache
from pathlib import Path

from .cache import CacheWarning, default_cache_dir, prepare_directory, untrusted_directory, untrusted_file
from .disturbances import DISTURBANCES
from .errors import ProblemError
from .quantity_grammar import Refused, parse
from .text import printable

# Conversion factors for code that formats or builds SI values by hand.
RPM = 2.0 * math.pi / 60.0  # [rad/s per rpm]
DEG = math.pi / 180.0  # [rad per deg]


# pint's rule is one registry per application (quantities of two registries do not mix), so the
# process builds one; the lock keeps two threads parsing at once from building two.
_REGISTRY: list = []
_REGISTRY_LOCK = threading.RLock()


def registry(cache_dir: str | os.PathLike | None = None):
    """The pint unit registry, built on first use (importing pint and parsing its definitions
    costs a few tenths of a second, which ``spinopt --help`` and a cached run need not pay); its
    parsed definitions are cached on disk beside the compiled libraries (0.02 s to read back
    against 0.2-0.4 s to parse), where they are read only when nobody else could have written
    them: pint's cache is pickles, and unpickling runs code (``spinopt.cache``).

    ``cache_dir``: the compile cache of the Backend in force (``Backend.cache_dir``) where the
    first call comes from one (``load_problem(..., backend=)``, the command line); default the
    default Backend's (``$SPINOPT_CACHE``). The disk is touched only when the registry is built:
    later calls return the one registry whatever directory they name."""
    with _REGISTRY_LOCK:
        if not _REGISTRY:
            where = default_cache_dir() if cache_dir is None else Path(cache_dir).expanduser()
            _REGISTRY.append(_build_registry(where.absolute()))
        return _REGISTRY[0]


def _build_registry(cache_dir: Path):
    pint = _import_pint()
    folder = _pint_folder(cache_dir)
    try:
        ureg = pint.UnitRegistry(cache_folder=str(folder)) if folder else pint.UnitRegistry()
    except Exception:  # an unwritable or damaged cache: parse the definitions again
        ureg = pint.UnitRegistry()
    if folder:
        _keep_private(folder)
    for definition in ("lbm = pound", "rev = revolution", "rpm = revolution / minute"):
        name = definition.split("=")[0].strip()
        if name not in ureg:
            ureg.define(definition)
    return ureg


def _import_pint():
    """pint, imported without dask: pint.compat imports dask when it is installed (0.2 s, a fifth
    of a cached command) only to accept dask arrays as magnitudes, which spinopt never gives it.
    ``find_spec`` reports a module that ``sys.modules`` holds as None as absent; dask imports
    normally afterwards (the Monte Carlo's scheduler)."""
    hide = "dask" not in sys.modules
    if hide:
        sys.modules["dask"] = None
    try:
        import pint
    finally:
        if hide and "dask" in sys.modules and sys.modules["dask"] is None:
            del sys.modules["dask"]
    return pint


def _pint_folder(cache_dir: Path) -> Path | None:
    """The folder for pint's cache, or None (parse the definitions) when there is none to use or
    it is not to be trusted. An untrusted pint folder in a trusted cache says so once (a
    ``CacheWarning``); an untrusted cache directory is reported by the compiled code's loader."""
    unusable, untrusted = prepare_directory(cache_dir)
    if unusable or untrusted:
        return None
    folder = cache_dir / "pint"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        why = untrusted_directory(folder)
        for path in sorted(folder.iterdir()):
            if not why and untrusted_file(path):
                why = f"{path.name} in it {untrusted_file(path)}"
    except OSError:
        return None
    if why:
        import warnings

        warnings.warn(f"not reading pint's cached unit definitions in {folder}: {why}, so another "
                      "user could have planted a pickle there, which runs code when read; parsing "
                      "the definitions instead; chmod go-w the folder and its files if they are "
                      "yours, or set SPINOPT_CACHE to a private directory", CacheWarning, stacklevel=3)
        return None
    return folder


def _keep_private(folder: Path) -> None:
    """pint writes its files with the umask's mode: make them writable by the user alone, so the
    next run trusts them (a umask of 002 would make them group-writable)."""
    try:
        for path in folder.iterdir():
            st = path.lstat()
            if path.is_file() and not path.is_symlink() and st.st_mode & 0o022:
                os.chmod(path, st.st_mode & ~0o022)
    except OSError:
        pass


def Q_(*args):
    """A pint Quantity of the spinopt registry."""
    return registry().Quantity(*args)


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
    "torque": ("a torque", "12 N*m", "9 lbf*ft"),
    # twice the orbit's energy per unit mass: C3 of an escape burn (trajectory_spec's bounds)
    "specific_energy": ("a specific energy (C3)", "12.5 km^2/s^2", "1.35e8 ft^2/s^2"),
}


@lru_cache(maxsize=1)
def _dimensionalities() -> dict:
    return {name: Q_(ex[1]).dimensionality for name, ex in DIMENSIONS.items()}

# Powers of radian a quantity of each dimension may carry in pint's base units (angles are
# dimensionless in pint, so this is how an angle is told apart): a damping coefficient may be given
# per radian ("N*m*s/rad"); every other non-angle dimension has none.
_RADIAN_POWERS = {"damping": (0.0, -1.0)}

# Limits on the text the quantity parser reads, so that no input can misread, crash or hang it
# (pint alone evaluates "9**9**9 kN" for ever and takes minutes over a long string).
# The unit's powers are bounded by the grammar (quantity_grammar.MAX_UNIT_EXPONENT).
MAX_QUANTITY_CHARS = 100  # the longest documented example, "2.8 slug*ft^2/s", has 15
ECHO_CHARS = 80  # the most of any user value quoted in a message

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
    "torque": "N*m",
    "specific_energy": "km^2/s^2",
    "spin_rate": "rpm",
    "thrust": "kN",
    **{d.name: d.display_unit for d in DISTURBANCES},  # the registry's display units
    "pointing_tolerance": "deg",
    "sigma": "deg",
}


def _example(dimension: str) -> str:
    _, a, b = DIMENSIONS[dimension]
    return f'"{a}" or "{b}"'


# ----------------------------------------------------------------------------------------------
# Echoing user input in messages


class _Repr(reprlib.Repr):
    """``reprlib`` with small limits: bounded time and size on any structure, even a recursive one
    or one whose repr would be enormous (a YAML alias bomb, a 5000-digit integer)."""

    def __init__(self):
        super().__init__()
        self.maxlevel, self.maxlist, self.maxtuple, self.maxdict = 3, 6, 6, 6
        self.maxset = self.maxfrozenset = self.maxdeque = 6
        self.maxstring = self.maxother = ECHO_CHARS
        self.maxlong = 40

    def repr_int(self, x, level):
        # builtins.repr refuses integers past 4300 digits (CPython's int/str conversion limit)
        if x.bit_length() > 4 * self.maxlong:
            return f"<an integer of about {int(x.bit_length() * math.log10(2)) + 1} digits>"
        return super().repr_int(x, level)

    def repr_str(self, x, level):
        return f'"{shorten(x)}"'

    def repr_bool(self, x, level):
        return "true" if x else "false"


_REPR = _Repr()


def shorten(text: str, limit: int = ECHO_CHARS) -> str:
    """``text`` as at most ``limit`` characters for a message: non-printable characters escaped
    (a newline or a NUL cannot break the message), a longer text cut with ``...``."""
    cut = len(text) > limit
    head = text[:limit]
    head = printable(head)
    if cut or len(head) > limit:
        return head[: limit - 3] + "..."
    return head


def echo(value) -> str:
    """Any user value quoted for a message, at most about ``ECHO_CHARS`` characters.

    Text is double-quoted (``"17,3 kN"``) with its length added when cut; ``true``/``false`` and
    ``none`` are YAML's spellings; anything else is a bounded ``repr`` (``[1, 2, ...]``).
    """
    if isinstance(value, str):
        more = f" ({len(value)} characters)" if len(value) > ECHO_CHARS else ""
        return f'"{shorten(value)}"{more}'
    if value is None:
        return "none"
    try:
        return shorten(_REPR.repr(value))
    except Exception:  # an object whose repr itself fails: say what it is, never fail the message
        return f"<a {type(value).__name__}>"


def _describe(q) -> str:
    """What dimension a parsed quantity has, in words (for error messages)."""
    if q.dimensionless:
        return "a plain number" if not q.units._units else "a ratio, not an angle unit"
    for name, dim in _dimensionalities().items():
        if q.dimensionality == dim and name != "angle":
            return DIMENSIONS[name][0]
    return f"dimension {q.dimensionality}"


def _readings(names) -> str:
    """How pint reads names that are not plain unit spellings (``Nm`` is number_meter, ``k`` the
    Boltzmann constant): shown when the dimension comes out wrong, the usual sign of a misreading."""
    out = []
    for name in dict.fromkeys(names):
        try:
            read = str(registry().parse_units(name))
        except Exception:  # already parsed once as part of the whole unit; never fail a message
            continue
        if ("_" in read and "_" not in name) or " " in read:
            out.append(f"{name} as {read}")
    if not out:
        return ""
    return (f"; pint reads {', '.join(out)}: check each unit's spelling (a product is written "
            "with *, N*m not Nm; a prefix is joined to its unit, kN not k N)")


def parse_quantity(value, dimension: str, *, path: str | None = None, key: str | None = None) -> float:
    """A quantity such as ``"17.3 kN"`` (or an exact ``0``) as an SI float [SI unit of ``dimension``].

    ``dimension`` is a key of ``DIMENSIONS``. The text must be one decimal number and one unit
    expression (``quantity_grammar.parse`` gives the grammar; at most ``MAX_QUANTITY_CHARS``
    characters); pint
    resolves only the unit. Raises ``ProblemError`` naming ``path`` and ``key`` for anything else:
    a bare non-zero number, separators or stray characters, a second number, arithmetic, an
    unknown unit, a wrong dimension, a number that is not finite or that underflows.
    """
    if dimension not in DIMENSIONS:
        raise ValueError(f"unknown dimension {dimension!r}; choose from {', '.join(DIMENSIONS)}")
    what = DIMENSIONS[dimension][0]
    example = _example(dimension)

    def fail(message: str):
        raise ProblemError(message, path=path, key=key)

    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        fail(f"expected {what} (e.g. {example}), got {echo(value)}")
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not math.isfinite(value):
            fail(f"{echo(value)} is not a finite number; write {what} such as {example}")
        if value == 0:
            return 0.0
        fail(f"{echo(value)} needs a unit: write {what} such as {example}; only an exact 0 may go "
             "without one")
    text = value.strip()
    if not text:
        fail(f"is empty; write {what} such as {example}")
    if len(text) > MAX_QUANTITY_CHARS:
        fail(f"{echo(text)} is too long for a quantity (at most {MAX_QUANTITY_CHARS} characters); "
             f"write one number then one unit, such as {example}")
    try:
        reading = parse(text, dimension)
    except Refused as exc:
        reason = str(exc)
        fail(f"{echo(text)}{' ' if reason.startswith('has ') else ': '}{reason}{example if reason.endswith(('e.g. ', 'write ', 'or ')) else ''}")
    if not reading.unit:
        if reading.number == 0:
            return 0.0
        fail(f"{echo(text)} needs a unit: write {what} such as {example}; only an exact 0 may go "
             "without one")
    return _in_si(reading.number, reading.unit, dimension, text, fail, reading.names)


def _in_si(number, unit: str, dimension: str, text: str, fail, names=()):
    """``number`` (a float, or an array of them) given in ``unit`` as SI, after the checks that
    the unit has ``dimension`` (angles told apart by their unit names); ``fail(message)`` raises."""
    what = DIMENSIONS[dimension][0]
    example = _example(dimension)
    try:
        units = registry().parse_units(unit)
        base = Q_(1.0, units).to_base_units()
        factor = float(base.magnitude)
    except Exception as exc:  # pint raises several types (undefined unit, offset units, ...)
        unknown = getattr(exc, "unit_names", None)
        why = (f"unknown unit {', '.join(echo(u) for u in unknown)}" if unknown
               else shorten(str(exc) or type(exc).__name__))
        fail(f"cannot read {echo(text)} as {what} ({why}); write a number then a unit, e.g. {example}")
    q = Q_(1.0, units)
    base_units = {name: float(power) for name, power in base.units._units.items()}
    radians = base_units.get("radian", 0.0)
    if dimension == "angle":
        ok = q.dimensionless and base_units == {"radian": 1.0}
    else:
        ok = q.dimensionality == _dimensionalities()[dimension]
    if ok and dimension == "angular_rate" and radians != 1.0:
        if "hertz" in units._units or any(n.endswith("hertz") for n in units._units):
            fail(f'{echo(text)}: Hz is ambiguous for an angular rate (cycles or radians per second?); '
                 'write rpm, rev/s, deg/s or rad/s, e.g. "120 rpm"')
        if radians == 0:
            fail(f"{echo(text)} has no angle unit: 1/s (or 1/min) does not say whether radians or "
                 'revolutions per second; write rad/s, rpm, rev/s or deg/s, e.g. "120 rpm"')
        fail(f"{echo(text)} has {format_number(radians)} angle units over a time; an angular rate has "
             'one, e.g. "120 rpm" or "0.5 deg/s"')
    if ok and dimension not in ("angle", "angular_rate") and radians not in _RADIAN_POWERS.get(dimension, (0.0,)):
        fail(f"{echo(text)} holds an angle unit (rad, deg, rev) that {what} does not have; write it "
             f"without one, e.g. {example}")
    if not ok:
        fail(f"expected {what} (e.g. {example}), got {echo(text)} ({_describe(q)}"
             f"{_readings(names)})")
    if not isinstance(number, (int, float)):  # an array of magnitudes (a pint Quantity array)
        return number * factor
    si = number * factor
    if not math.isfinite(si):
        fail(f"{echo(text)} is not a finite number in SI ({format_number(number)} x "
             f"{format_number(factor)}); give a value below {sys.float_info.max:.3g} in SI units")
    if si != 0 and abs(si) < sys.float_info.min:
        fail(f"{echo(text)} is too small to compute with in SI (below {sys.float_info.min:.3g}); give 0 "
             "or a representable value")
    return si + 0.0  # -0.0 -> 0.0


def _is_quantity(value) -> bool:
    """A pint Quantity (of any registry), told by its shape: ``magnitude``, ``units``, ``to``."""
    return all(hasattr(value, a) for a in ("magnitude", "units", "to"))


def si_value(value, dimension: str, argument: str) -> float:
    """A physical value given to the Python API, as an SI float: a number is taken as SI already
    (rad/s for a spin rate), a pint Quantity is converted, and text such as ``"120 rpm"`` is read
    by the file's grammar (``parse_quantity``: one number and one unit; a bare number other than
    0 is refused). The one helper every public function uses at its boundary; errors are
    ``SpinoptError`` naming ``argument`` (the command line's flag)."""
    from .errors import SpinoptError

    def fail(message):
        raise SpinoptError(message, argument=argument)

    if isinstance(value, bool):
        fail(f"expected {DIMENSIONS[dimension][0]} (a number in SI, a pint Quantity or text such as "
             f"{_example(dimension)}), got {value!r}")
    if isinstance(value, str):
        try:
            return parse_quantity(value, dimension, key=argument)
        except ProblemError as exc:
            raise SpinoptError(exc.detail, argument=argument) from None
    if _is_quantity(value):
        magnitude = value.magnitude
        if not isinstance(magnitude, (int, float)) and getattr(magnitude, "ndim", 0) == 0:
            magnitude = float(magnitude)
        if not isinstance(magnitude, (int, float)):
            fail(f"expected one value, got a Quantity of shape {getattr(magnitude, 'shape', '?')}")
        return _in_si(float(magnitude), str(value.units), dimension, f"{magnitude:g} {value.units}", fail)
    try:
        return float(value)
    except (TypeError, ValueError):
        fail(f"expected {DIMENSIONS[dimension][0]} (a number in SI, a pint Quantity or text such as "
             f"{_example(dimension)}), got {echo(value)}")


def si_values(values, dimension: str, argument: str):
    """Several physical values as a float array in SI (``si_value`` for each): numbers taken as SI,
    a pint Quantity array converted at once, or a sequence of numbers, quantities and texts."""
    import numpy as np

    from .errors import SpinoptError

    if isinstance(values, (str, bool)) or _is_quantity(values) and np.ndim(values.magnitude) == 0:
        return np.array([si_value(values, dimension, argument)])
    if _is_quantity(values):
        def fail(message):
            raise SpinoptError(message, argument=argument)

        magnitude = np.asarray(values.magnitude, dtype=float)
        return np.asarray(_in_si(magnitude, str(values.units), dimension, f"{values.units}", fail), dtype=float)
    # a sequence holding quantities or texts goes item by item: NumPy would try each quantity's
    # float first (pint 0.23 warns that it strips the unit, before the text fails the array)
    mixed = isinstance(values, (list, tuple)) and any(_is_quantity(v) or isinstance(v, str) for v in values)
    if not mixed:
        try:
            return np.asarray(values, dtype=float)  # numbers: SI already (the fast path of a long list)
        except (TypeError, ValueError):
            pass
    try:
        items = list(values)
    except TypeError:
        raise SpinoptError(f"expected a list of values of {DIMENSIONS[dimension][0]}, got "
                           f"{echo(values)}", argument=argument) from None
    return np.array([si_value(v, dimension, f"{argument}[{i}]") for i, v in enumerate(items)], dtype=float)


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
