"""Text for a terminal: what came from a file made safe to print, and durations and sizes that read.

``printable`` escapes control characters (a problem file's ``name: "\\e[31mRED\\e]0;title\\a"``
would otherwise recolour the terminal or retitle its window), so every printer of the command line
and every echoed value in a message goes through it. ``format_duration`` writes a time the way a
person says it (``9.0 s``, ``140 ms``, ``2 min 5 s``), ``format_bytes`` a size (``2.3 GB``).
``json_ready`` makes result data plain JSON (the one sanitiser of every ``to_dict`` and of the
command line's ``--json``). ``percent`` and ``from_percent`` are the one conversion between the
API's fractions and the percentages of files, text and JSON; ``percent_text`` shows a fraction. Standard library only: the command line's progress display imports
this before any numerics.
"""

from __future__ import annotations

import math
import os
from enum import Enum


def printable(text, *, newlines: bool = False) -> str:
    """``text`` with every character that is not printable written as its Python escape.

    Control characters (ESC, BEL, carriage return, backspace, DEL, the C1 controls), format
    characters (the bidirectional overrides that reorder a line on screen) and separators other
    than the space become ``\\x1b``, ``\\x07``, ``\\u202e`` and so on, so text from a file can
    neither drive the terminal nor fake a line of output. ``newlines=True`` keeps ``\\n`` for
    multi-line text spinopt itself laid out (a report); every other character is still escaped.
    """
    text = str(text)
    if text.isprintable():
        return text
    out = []
    for c in text:
        if c.isprintable() or (newlines and c == "\n"):
            out.append(c)
        else:
            out.append(c.encode("unicode_escape").decode("ascii"))
    return "".join(out)


def format_duration(seconds: float) -> str:
    """A duration [s] in the unit that reads: ``0.14 ms``, ``140 ms``, ``9.0 s``, ``2 min 5 s``,
    ``3 h 12 min``, ``5 d 3 h``, ``2.1 years``; ``unknown`` for a value that is not finite."""
    s = float(seconds)
    if not math.isfinite(s) or s < 0:
        return "unknown"
    if s == 0:
        return "0 s"
    if s < 1e-5:
        return f"{s * 1e6:.2g} us"
    if s < 1e-3:
        return f"{s * 1e3:.2g} ms"
    if s < 0.9995:
        return f"{s * 1e3:.3g} ms"
    if s < 59.95:
        return f"{s:.1f} s"
    minutes, sec = divmod(round(s), 60)
    if minutes < 60:
        return f"{minutes} min {sec} s"
    hours, minutes = divmod(minutes, 60)
    if hours < 24:
        return f"{hours} h {minutes} min"
    days, hours = divmod(hours, 24)
    if days < 365:
        return f"{days} d {hours} h"
    return f"{s / (365.25 * 86400):.3g} years"


def format_bytes(n: float) -> str:
    """A size in bytes with a decimal prefix: ``950 B``, ``250 kB``, ``2.3 GB``, ``250 TB``."""
    n = float(n)
    if not math.isfinite(n):
        return "unbounded"
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if abs(n) < 999.5 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000.0
    return f"{n:.3g} PB"  # pragma: no cover (the loop returns)


def format_count(n: float) -> str:
    """A count as people write it: ``950``, ``12,000``, ``1.2e+09`` past ten million."""
    n = float(n)
    if not math.isfinite(n):
        return str(n)
    if abs(n) < 1e7 and n == int(n):
        return f"{int(n):,}"
    return f"{n:.3g}"


def finite_or_none(x):
    """``x`` as a float, or ``None`` where it is not finite (strict JSON has no NaN or Infinity)."""
    x = float(x)
    return x if math.isfinite(x) else None


def json_ready(x, *, strict: bool = False):
    """``x`` as plain JSON data: dicts (keys as text), lists (from tuples and arrays), NumPy
    scalars as Python numbers, paths and enumerations (a ``Status``) as text. ``strict``: NaN and
    infinities become ``None`` too (the command line's ``--json`` is strict JSON; the message or
    the warnings say why a number is missing). Duck-typed on ``item``/``tolist``, so this module
    needs no NumPy."""
    if isinstance(x, dict):
        return {(k.value if isinstance(k, Enum) else k): json_ready(v, strict=strict) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_ready(v, strict=strict) for v in x]
    if isinstance(x, Enum):
        return x.value
    if isinstance(x, (str, bool)) or x is None:
        return x
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    if type(x) not in (int, float) and hasattr(x, "item"):  # a NumPy array or scalar
        if getattr(x, "ndim", 0):
            return json_ready(x.tolist(), strict=strict)
        x = x.item()
    if strict and isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def percent(fraction: float) -> float:
    """A fraction (``0.9973``) as a percentage (``99.73``) [%]. Inside the Python API and its
    results every probability, confidence and share is a fraction; this is the one conversion to
    percent, made where a number leaves for a file, a text or the JSON."""
    return 100.0 * fraction


def from_percent(value: float) -> float:
    """A percentage as a file or the command line writes it (``99.73``) as the fraction the API
    takes (``0.9973``): the one conversion from percent, so that ``float("99.73") / 100`` is the
    same fraction wherever a percentage is read, and ``percent`` of it gives ``99.73`` back."""
    return value / 100.0


def percent_text(fraction: float, digits: int = 6) -> str:
    """A fraction shown in percent, ``format_percent(percent(fraction))``: ``0.9973`` -> ``"99.73"``
    (no ``%`` sign: the caller writes the unit, or ``th percentile``)."""
    return format_percent(percent(fraction), digits)


def format_percent(percent: float, digits: int = 6) -> str:
    """A percentage [%] to ``digits`` significant digits, or as many more as it takes to stay
    true: a level below 100 is never shown as 100, one above 0 never as 0 (``99.9999999`` stays
    ``99.9999999``, where ``:g`` writes ``100``). No ``%`` sign: the caller writes the unit."""
    p = float(percent)
    if not math.isfinite(p):
        return str(p)
    for d in range(digits, 18):
        text = f"{p:.{d}g}"
        shown = float(text)
        if (shown < 100.0 or p >= 100.0) and (shown > 0.0 or p <= 0.0):
            return text
    return repr(p)  # pragma: no cover (17 digits always round-trip)
