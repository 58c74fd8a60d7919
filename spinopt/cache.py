"""Where spinopt keeps files between runs (compiled libraries, pint's parsed unit definitions), and
whether what is there may be trusted.

Loading a shared library or unpickling a file runs its code, so, as ssh does with its keys,
nothing is read from a directory, or a file, that another user could have written: the cache
directory must belong to the current user and be writable by nobody else, and each file read must
be a regular file of the user's that nobody else may write.
(``docs/cache.md``.)
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path


class CacheWarning(UserWarning):
    """The compile cache (or pint's) was damaged, unusable or not trusted; what ran instead."""


def default_cache_dir() -> Path:
    """$SPINOPT_CACHE, else $XDG_CACHE_HOME/spinopt, else ~/.cache/spinopt (read by
    ``backend.Backend`` and nowhere else)."""
    env = os.environ.get("SPINOPT_CACHE")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "spinopt"


def _uid() -> int | None:
    return os.getuid() if hasattr(os, "getuid") else None  # no ownership model to check on Windows


def _writers(mode: int) -> str | None:
    who = [name for bit, name in ((stat.S_IWGRP, "its group"), (stat.S_IWOTH, "every user")) if mode & bit]
    return " and ".join(who) if who else None


def untrusted_file(path: Path) -> str | None:
    """Why the file ``path`` may not be loaded (not a regular file, another owner, writable by
    others), or None when it may; a missing file raises FileNotFoundError."""
    st = os.lstat(path)
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file" + (" (a symbolic link)" if stat.S_ISLNK(st.st_mode) else "")
    uid = _uid()
    if uid is None:
        return None
    if st.st_uid != uid:
        return f"belongs to uid {st.st_uid}, not to you (uid {uid})"
    writers = _writers(st.st_mode)
    return f"is writable by {writers} (mode {stat.S_IMODE(st.st_mode):04o})" if writers else None


def untrusted_directory(path: Path) -> str | None:
    """Why files in the existing directory ``path`` may not be trusted (module notes), or None."""
    uid = _uid()
    if uid is None:
        return None
    path = Path(os.path.realpath(path))
    st = os.stat(path)
    if st.st_uid != uid:
        return f"{path} belongs to uid {st.st_uid}, not to you (uid {uid})"
    writers = _writers(st.st_mode)
    if writers:
        return f"{path} is writable by {writers} (mode {stat.S_IMODE(st.st_mode):04o})"
    # The directories above are not checked: whoever could swap this one for another could not
    # make the new one the user's, which the owner check above then refuses.
    return None


def prepare_directory(path: Path) -> tuple[str | None, str | None]:
    """Create ``path`` (private to the user) if it is missing; ``(unusable, untrusted)``: why it
    cannot be written to, why it may not be read from, or None for each."""
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as exc:
        return f"cannot create it: {exc.strerror or exc}", None
    try:
        why = untrusted_directory(path)
    except OSError as exc:
        return f"cannot read it: {exc.strerror or exc}", None
    if why:
        return None, why
    if not os.access(path, os.W_OK | os.X_OK):
        return f"cannot write to it: {os.strerror(errno.EACCES)}", None
    return None, None


def unusable_message(path: Path, why: str) -> str:
    return (f"the compile cache {path} cannot be used ({why}): running CasADi's virtual machine "
            "instead (the same answer, slower); set SPINOPT_CACHE to a writable directory")


def untrusted_message(path: Path, why: str) -> str:
    return (f"not loading compiled code from the compile cache {path}: {why}, so another user could "
            "have put there what spinopt would run: running CasADi's virtual machine instead; if "
            "the directory is yours, chmod go-w it, or set SPINOPT_CACHE to a private directory")


__all__ = ["CacheWarning", "default_cache_dir", "prepare_directory", "untrusted_directory",
           "untrusted_file", "unusable_message", "untrusted_message"]
