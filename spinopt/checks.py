"""Checks of the Python API's arguments, the one set every layer uses: closed option sets, whole
numbers, real numbers, fractions and percentages, physical values (spin rates and their lists, in
SI, as pint quantities or as text such as ``"120 rpm"``, ``spinopt.units.si_value``), and the
output files and directories. Each raises ``SpinoptError`` naming the argument, the rule, the value
and the fix; the command line names its own flag instead of the argument
(``SpinoptError.argument``). The problem file has its own readers (``spinopt.problem``), whose
errors name the file and the key.
"""

from __future__ import annotations

import difflib
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import SpinoptError
from .text import from_percent
from .units import si_value, si_values


def check_choice(value, choices: Sequence[str], argument: str) -> str:
    """``value`` if it is one of ``choices``; else an error listing them (closed option sets)."""
    if not isinstance(value, str) or value not in choices:
        close = difflib.get_close_matches(str(value), choices, n=1)
        hint = f' (did you mean "{close[0]}"?)' if close else ""
        raise SpinoptError(f"must be one of {', '.join(choices)}; got {value!r}{hint}",
                           argument=argument)
    return value


def check_whole_number(value, argument: str, minimum: int) -> int:
    """``value`` as an int if it is a whole number >= ``minimum`` (an int, a NumPy integer, or a
    float with no fraction such as ``1e5``; not a bool)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or (
            not math.isfinite(value) or int(value) != value or value < minimum):
        raise SpinoptError(f"must be a whole number >= {minimum}; got {value!r}", argument=argument)
    return int(value)


def check_real(value, argument: str) -> float:
    """``value`` as a finite float (an int, a float or a NumPy number; not a bool, not text)."""
    if isinstance(value, (bool, str)):
        raise SpinoptError(f"must be a number; got {value!r}", argument=argument)
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SpinoptError(f"must be a number; got {value!r}", argument=argument) from None
    if not math.isfinite(x):
        raise SpinoptError(f"must be finite; got {value!r}", argument=argument)
    return x


def check_fraction(value, argument: str) -> float:
    """A probability or a confidence as a fraction strictly between 0 and 1 (``0.9`` for 90 %):
    the Python API's convention; a value that reads as a percentage says so."""
    c = check_real(value, argument)
    if not 0.0 < c < 1.0:
        example = f"{from_percent(c):g} for {c:g} %" if 1.0 < c < 100.0 else "0.9 for 90 %"
        raise SpinoptError(f"{value!r} is outside (0, 1): give a fraction, e.g. {example}",
                           argument=argument)
    return c


def check_percentile(value, argument: str = "percentile") -> float:
    """A percentile's level in percent, strictly between 0 and 100 (``99.73``): the deprecated
    ``percentile=`` arguments only (``monte_carlo``, ``plan``); the API takes fractions
    (``check_fraction``)."""
    p = check_real(value, argument)
    if not 0.0 < p < 100.0:
        raise SpinoptError(f"{value!r} is outside (0, 100): give it in percent, e.g. 99.73 for the "
                           "3-sigma level", argument=argument)
    return p


def check_spin_rate(value, argument: str = "spin_rate") -> float:
    """A spin rate [rad/s]: a float in rad/s, a pint Quantity or text such as ``"120 rpm"``
    (``units.si_value``), finite and not negative (spin is about +x; give its magnitude)."""
    p = si_value(value, "angular_rate", argument)
    if not math.isfinite(p) or p < 0:
        raise SpinoptError(f"must be a finite value >= 0 rad/s; got {p} rad/s", argument=argument)
    return p


def check_spin_rates(values, argument: str = "spin_rates") -> np.ndarray:
    """Spin rates [rad/s] as a non-empty 1-D float array of finite values >= 0: floats in rad/s, a
    pint Quantity array or a list of texts such as ``"120 rpm"`` (``units.si_values``)."""
    p = np.atleast_1d(si_values(values, "angular_rate", argument))
    if p.ndim != 1 or p.size == 0 or not np.all(np.isfinite(p)) or np.any(p < 0):
        raise SpinoptError("must be a non-empty list of finite values >= 0 rad/s", argument=argument)
    return p


def check_spin_range(values, argument: str = "spin_range") -> tuple[float, float]:
    """A spin-rate range (low, high) [rad/s], ``0 <= low < high``: two values in rad/s, pint
    quantities or texts such as ``("40 rpm", "400 rpm")``."""
    p = check_spin_rates(values, argument)
    if p.size != 2 or not p[0] < p[1]:
        shown = ", ".join(f"{x / (2 * math.pi / 60):.6g} rpm" for x in p[:4])
        raise SpinoptError(f"must be two spin rates, low then high (0 <= low < high); got {shown}: "
                           "give the lower spin first", argument=argument)
    return float(p[0]), float(p[1])


def output_file(path, argument: str, formats: Sequence[str] | None = None) -> Path:
    """``path`` as a file that can be written: its directory exists and is writable, it is not a
    directory, an existing file is writable, and its extension is one of ``formats`` (when given);
    else a SpinoptError saying what is in the way. Checked before the work that ends in writing it,
    so a long run is not lost to a typing slip in its output path."""
    out = Path(path)
    if formats is not None:
        ext = out.suffix.lower().lstrip(".")
        listed = ", ".join("." + f for f in formats)
        if ext not in formats:
            what = "has no extension" if not ext else f"ends in .{ext}, which matplotlib cannot write"
            raise SpinoptError(f"{what}; give a file name ending in one of {listed} (e.g. "
                               f"{out.stem or 'plot'}.{formats[0]})", path=out, argument=argument)
    if out.is_dir():
        raise SpinoptError("is a directory; give a file name in it", path=out, argument=argument)
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise SpinoptError(f"the directory {parent} does not exist; create it or give a path in an "
                           "existing directory", path=out, argument=argument)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise SpinoptError(f"the directory {parent} is not writable; choose a writable location",
                           path=out, argument=argument)
    if out.exists() and not os.access(out, os.W_OK):
        raise SpinoptError("the file exists and is not writable; choose another name or fix its "
                           "permissions", path=out, argument=argument)
    return out


def output_directory(out_dir, argument: str = "out_dir", *, previous=None, force: bool = False,
                     force_flag: str = "force=True") -> Path:
    """``out_dir`` as an existing writable directory (created if missing), or a SpinoptError that
    says what is in the way: the one check for every command that writes files.

    ``previous``: a function telling whether a non-empty ``out_dir`` holds an earlier output of the
    same command (an export recognised by its manifest); any other non-empty directory is refused,
    so files a user keeps there are not overwritten, unless ``force`` (named ``force_flag``).
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise SpinoptError("the output directory is an existing file, not a directory; give a "
                           "directory path (it is created if missing)", path=out, argument=argument)
    parent = out
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise SpinoptError(f"cannot create the output directory because {parent} is a file; give a "
                           "path whose parents are directories", path=out, argument=argument)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SpinoptError(f"cannot create the output directory ({exc.strerror or exc}); choose a "
                           "writable location", path=out, argument=argument) from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise SpinoptError("the output directory is not writable; choose a writable location or fix "
                           "its permissions", path=out, argument=argument)
    if previous is not None and not force:
        entries = sorted(p.name for p in out.iterdir())
        if entries and not previous(out):
            shown = ", ".join(entries[:5]) + (f" and {len(entries) - 5} more" if len(entries) > 5 else "")
            count = f"{len(entries)} {'entry' if len(entries) == 1 else 'entries'}"
            raise SpinoptError(f"the output directory holds {count} ({shown}) and is "
                               "not an earlier output of this command, whose files would overwrite "
                               f"them; choose a new or empty directory, or pass {force_flag} to "
                               "write into it anyway", path=out, argument=argument)
    return out
