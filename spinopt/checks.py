"""Checks of arguments shared by every layer: closed option sets, spin rates, whole numbers, and
the output directory. Each raises ``SpinoptError`` naming the argument, the rule, the value and the
fix; the command line names its own flag instead of the argument (``SpinoptError.argument``).
"""

from __future__ import annotations

import difflib
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import SpinoptError


def check_choice(value, choices: Sequence[str], argument: str) -> str:
    """``value`` if it is one of ``choices``; else an error listing them (closed option sets)."""
    if not isinstance(value, str) or value not in choices:
        close = difflib.get_close_matches(str(value), choices, n=1)
        hint = f' (did you mean "{close[0]}"?)' if close else ""
        raise SpinoptError(f"must be one of {', '.join(choices)}; got {value!r}{hint}",
                           argument=argument)
    return value


def check_whole_number(value, argument: str, minimum: int) -> int:
    """``value`` as an int if it is a whole number >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or (
            not math.isfinite(value) or int(value) != value or value < minimum):
        raise SpinoptError(f"must be a whole number >= {minimum}; got {value!r}", argument=argument)
    return int(value)


def check_spin_rate(value, argument: str = "spin_rate") -> float:
    """A spin rate [rad/s]: finite and not negative (spin is about +x; give its magnitude)."""
    try:
        p = float(value)
    except (TypeError, ValueError):
        raise SpinoptError(f"must be a spin rate in rad/s; got {value!r}", argument=argument) from None
    if not math.isfinite(p) or p < 0:
        raise SpinoptError(f"must be a finite value >= 0 rad/s; got {p} rad/s", argument=argument)
    return p


def check_spin_rates(values, argument: str = "spin_rates") -> np.ndarray:
    """Spin rates [rad/s] as a non-empty 1-D float array of finite values >= 0."""
    try:
        p = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise SpinoptError(f"must be a list of spin rates in rad/s; got {values!r}",
                           argument=argument) from None
    if p.ndim != 1 or p.size == 0 or not np.all(np.isfinite(p)) or np.any(p < 0):
        raise SpinoptError("must be a non-empty list of finite values >= 0 rad/s", argument=argument)
    return p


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
