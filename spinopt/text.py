"""Text for a terminal: what came from a file made safe to print, and durations and sizes that read.

``printable`` escapes control characters (a problem file's ``name: "\\e[31mRED\\e]0;title\\a"``
would otherwise recolour the terminal or retitle its window), so every printer of the command line
and every echoed value in a message goes through it. ``format_duration`` writes a time the way a
person says it (``9.0 s``, ``140 ms``, ``2 min 5 s``), ``format_bytes`` a size (``2.3 GB``).
Standard library only: the command line's progress display imports this before any numerics.
"""

from __future__ import annotations

import math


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
