"""How spinopt runs its CasADi functions: one explicit runtime object, ``Backend``.

A ``Backend`` says whether functions are compiled to native code (``compile="compile"``) or run
in CasADi's virtual machine (``"vm"``: the same answer bit for bit, several times slower),
where compiled libraries are cached (``cache_dir``), how many threads a batch of burns uses, and
whether a missing library is built in the background while this run uses the virtual machine
(``background=True``, what the command line does) or before the run goes on (the default of the
Python API). It is created at the boundary (the command line, or the caller of ``simulate``,
``sweep``, ``solve``, ``monte_carlo``, ``export`` and ``run_study``, which take
``backend=``) and passed down; ``None`` there means ``Backend()``.

The environment is read here and nowhere else, when a ``Backend`` is made without the values it
governs: ``SPINOPT_NO_COMPILE`` (any non-empty value: the virtual machine), ``SPINOPT_CACHE``
(the cache directory), else ``XDG_CACHE_HOME/spinopt``, else ``~/.cache/spinopt``. A value given
explicitly wins over the environment. ``reason`` records why the compile mode is what it is, and
results report it with what actually ran (``RunInfo.native`` and the info of the other results).

Threads have one source, ``Backend.threads``. Where a public function also takes ``threads=``
(``monte_carlo``, the 6-DOF ``sweep``), that argument is a shorthand for the backend's field, read
by one rule (``with_threads``): given, it wins over the backend's (``backend.with_(threads=...)``,
as an explicit value wins over the environment), and the run then uses that backend everywhere;
None, the backend's.

The old ``compile=`` keywords (``True``/``False``, ``"now"``/``"background"``/``"off"``) map onto
a Backend through ``from_compile_keyword`` with a DeprecationWarning.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

from .cache import default_cache_dir
from .checks import check_whole_number
from .errors import SpinoptError

COMPILE_MODES = ("vm", "compile")
# The old vocabularies of compile=: booleans (simulate, the 6-DOF, the gain model) and the
# strings of SixDof.build, solve and monte_carlo.
_OLD_COMPILE = {True: ("compile", False), "now": ("compile", False), False: ("vm", False),
                "off": ("vm", False), "background": ("compile", True)}


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one, else the count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class Backend:
    """Where and how spinopt's CasADi functions run (module notes).

    Parameters
    ----------
    compile : str, optional
        ``"compile"`` (native code, loaded from the cache or built with the system C compiler) or
        ``"vm"`` (CasADi's virtual machine). Default: ``"vm"`` when ``SPINOPT_NO_COMPILE`` is set,
        else ``"compile"``.
    cache_dir : path, optional
        The compile cache (default from the environment, module notes).
    threads : int, optional
        Threads of a batch of 6-DOF burns (default: the CPUs this process may use).
    background : bool
        Build a missing library in this process's own threads while the run goes on in the
        virtual machine (the next run loads it); ``spinopt.native.finish_builds`` waits for them.
        Default False: build it first.
    reason : str, optional
        Why ``compile`` is what it is (filled in when not given).
    """

    compile: str | None = None
    cache_dir: Path | str | None = None
    threads: int | None = None
    background: bool = False
    reason: str = ""

    def __post_init__(self):
        mode, reason = self.compile, self.reason
        if mode is None:
            if os.environ.get("SPINOPT_NO_COMPILE"):
                mode, reason = "vm", reason or "SPINOPT_NO_COMPILE is set in the environment"
            else:
                mode, reason = "compile", reason or "the default"
        elif mode not in COMPILE_MODES:
            raise SpinoptError(f"must be one of {', '.join(COMPILE_MODES)}; got {mode!r}", argument="compile")
        else:
            reason = reason or f"compile={mode!r} given"
        threads = usable_cpus() if self.threads is None else check_whole_number(self.threads, "threads", 1)
        if not isinstance(self.background, bool):
            raise SpinoptError(f"must be True or False; got {self.background!r}", argument="background")
        cache = default_cache_dir() if self.cache_dir is None else Path(self.cache_dir).expanduser()
        object.__setattr__(self, "compile", mode)
        object.__setattr__(self, "reason", reason)
        object.__setattr__(self, "threads", threads)
        object.__setattr__(self, "cache_dir", cache.absolute())

    @classmethod
    def from_environment(cls, **given) -> "Backend":
        """A Backend from the environment (module notes), with any of the fields ``given``."""
        return cls(**given)

    @classmethod
    def from_compile_keyword(cls, compile, *, where: str, stacklevel: int = 3) -> "Backend":
        """The Backend an old ``compile=`` value meant, with a DeprecationWarning naming the
        replacement (``where`` is the function it was given to)."""
        known = isinstance(compile, (bool, str)) and compile in _OLD_COMPILE
        if not known:
            raise SpinoptError(f"must be True, False, 'now', 'background' or 'off' (deprecated: pass "
                               f"backend=spinopt.Backend(...)); got {compile!r}", argument="compile")
        mode, background = _OLD_COMPILE[compile]
        new = "Backend(compile='vm')" if mode == "vm" else (
            "Backend(background=True)" if background else "Backend()")
        warnings.warn(f"{where}(compile={compile!r}) is deprecated: pass backend=spinopt.{new}",
                      DeprecationWarning, stacklevel=stacklevel)
        if mode == "vm":
            return cls(compile="vm", reason=f"compile={compile!r} given", background=background)
        # compile=True was the default: it kept honouring SPINOPT_NO_COMPILE, and still does
        return cls(background=background)

    def with_(self, **changes) -> "Backend":
        """This backend with some fields changed (``reason`` follows a changed compile mode)."""
        if "compile" in changes and "reason" not in changes:
            changes["reason"] = ""
        return replace(self, **changes)

    def to_dict(self) -> dict:
        return {"compile": self.compile, "reason": self.reason, "cache_dir": str(self.cache_dir),
                "threads": self.threads, "background": self.background}


def resolve(backend: Backend | None = None, compile=None, *, where: str) -> Backend:
    """The Backend of a public entry point: ``backend``, else one from a deprecated ``compile=``
    value, else ``Backend()``. Both together are an error."""
    if compile is not None:
        if backend is not None:
            raise SpinoptError("give backend= or the deprecated compile=, not both", argument="compile")
        return Backend.from_compile_keyword(compile, where=where, stacklevel=4)
    if backend is None:
        return Backend()
    if not isinstance(backend, Backend):
        raise SpinoptError(f"must be a spinopt.Backend; got {type(backend).__name__}", argument="backend")
    return backend


def with_threads(backend: Backend, threads: int | None) -> Backend:
    """``backend`` with a ``threads=`` argument given beside it (module notes: the argument wins;
    None leaves the backend's)."""
    if threads is None:
        return backend
    threads = check_whole_number(threads, "threads", 1)
    return backend if threads == backend.threads else backend.with_(threads=threads)


__all__ = ["COMPILE_MODES", "Backend", "resolve", "usable_cpus", "with_threads"]
