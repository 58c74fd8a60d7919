"""Compile CasADi functions to native code with the system C compiler, cached on disk.

CasADi's virtual machine interprets an expression graph; the same graph generated as C and built
runs several times faster (``VM_SLOWDOWN``). Every library spinopt builds for itself goes through
``obtain`` (docs/cache.md):

- an entry of the cache (``Entry``) is ``<stem>_<digest>.so`` with ``<stem>_<digest>.json``
  beside it: the functions it exports, the SHA-256 and size of the library recorded when it was
  built, and what built it. The digest hashes what the functions depend on (a key the caller
  gives, such as the vehicle, plus spinopt's own source, the CasADi version and the flags), so
  two vehicles never collide and a second run loads the library without building the graph;
- an entry is loaded only when its directory and files pass the ownership and permission checks
  of ``spinopt.cache`` and the library's checksum matches (``check_entry``): a truncated or
  edited library, or metadata that is not spinopt's, is reported once (the warning names the
  entry) and rebuilt;
- one process builds an entry at a time, under its lock; the others wait for it (foreground) or
  run the virtual machine meanwhile (background); the builds themselves, their locks and
  temporaries are ``spinopt.builds``;
- an unusable cache (read-only, full, missing HOME) or an untrusted one gives the virtual machine
  and one warning that says why and what to do.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import re
import signal
import tempfile
import threading
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable, Sequence

import casadi as ca

from .backend import Backend
from .builds import (  # noqa: F401  (build_shared_library, finish_builds, cancel_builds: re-exported)
    _CLEANED, _FAILED, _IN_FLIGHT, _REGISTRY_LOCK, DEFAULT_FLAGS, LOCK_WAIT_SECONDS, META_FORMAT,
    Entry, _Build, _sha256, _try_lock, _unlock, _wait_for_lock, build_shared_library,
    builds_in_flight, cancel_builds, clean_stale, finish_builds, find_compiler,
)
from .cache import prepare_directory, untrusted_file, untrusted_message, unusable_message

# Fused multiply-add and AVX2, for code that runs only on the machine that compiled it (the
# cache): the 6-DOF blocks run about 25 % faster with them (bench/bench_sixdof.py). Asked for by
# name rather than -march=native so a library cached on one CPU is valid on every CPU that has
# these features, and the flags are part of the library's name.
# -ffp-contract=off: no multiply-add fused by the compiler, so the compiled code rounds as the
# virtual machine does, operation for operation (a resume that mixes chunks run both ways, or a
# run on a cluster whose workers differ, gives one answer bit for bit; measured: no cost here).
SIMD_FLAGS = ("-mavx2", "-mfma", "-ffp-contract=off")
# SIMD widths for code written by spinopt.models.lanes, widest first: (doubles a register, flags,
# CPU features they need). Without any, SSE2 (part of x86-64, and 128-bit NEON on arm64) holds 2.
LANE_LEVELS = (
    (8, ("-mavx512f", "-mavx2", "-mfma", "-ffp-contract=off"), frozenset({"avx512f", "avx2", "fma"})),
    (4, SIMD_FLAGS, frozenset({"avx2", "fma"})),
)
# How much slower the virtual machine runs a 6-DOF burn with the default method than the compiled
# code (bench/bench_sixdof.py: 0.84 ms against 0.12 ms on the Scout-like stage at 120 rpm; 28
# times with rk4); README and docs/cache.md quote it.
VM_SLOWDOWN = "about 7 times slower"
NO_COMPILER = (f"no C compiler found: running CasADi's virtual machine, {VM_SLOWDOWN}; "
               "install gcc (or set CC) for compiled speed")
MAX_META_BYTES = 1 << 16


def cpu_features() -> frozenset[str]:
    """The CPU's feature flags on x86-64 Linux (``/proc/cpuinfo``), else an empty set."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return frozenset()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


def simd_flags() -> tuple[str, ...]:
    """``SIMD_FLAGS`` when this machine is x86-64 Linux and its CPU reports avx2 and fma, else ().

    (On arm64 FMA is part of the base instruction set and compilers use it unasked.)
    """
    return SIMD_FLAGS if {"avx2", "fma"} <= cpu_features() else ()


def simd_lanes() -> tuple[int, tuple[str, ...]]:
    """(doubles a SIMD register holds, the flags that enable it) on this machine (``LANE_LEVELS``)."""
    cpu = cpu_features()
    for lanes, flags, needs in LANE_LEVELS:
        if needs <= cpu:
            return lanes, flags
    return 2, ()


def sanitize(name: str) -> str:
    """A C identifier / file stem from any string (export names come from users)."""
    out = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return out if out and not out[0].isdigit() else "f_" + out


def c_source(functions: list[ca.Function], stem: str, *, real: str = "double") -> str:
    """C source of ``functions`` as text (nothing is written)."""
    cg = ca.CodeGenerator(sanitize(stem) + ".c", {"casadi_real": real})
    for f in functions:
        cg.add(f)
    return cg.dump()


def generate_c(functions: list[ca.Function], stem: str, *, real: str = "double",
               with_header: bool = False, directory: str | Path | None = None) -> Path:
    """Write C source for ``functions`` as ``stem.c`` (and ``stem.h``) in ``directory``."""
    directory = Path(directory or tempfile.mkdtemp(prefix="spinopt_"))
    directory.mkdir(parents=True, exist_ok=True)
    opts = {"with_header": with_header, "casadi_real": real}
    cg = ca.CodeGenerator(sanitize(stem) + ".c", opts)
    for f in functions:
        cg.add(f)
    cwd = os.getcwd()
    try:  # CodeGenerator writes into the current directory unless given a prefix
        cg.generate(str(directory) + os.sep)
    finally:
        os.chdir(cwd)
    return directory / (sanitize(stem) + ".c")


# ----------------------------------------------------------------------------------------------
# Cache entries


@lru_cache(maxsize=1)
def source_digest() -> str:
    """SHA-256 of spinopt's own source files: any change to the code that builds a function makes
    its cached library stale."""
    h = hashlib.sha256()
    for path in sorted(Path(__file__).resolve().parent.rglob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def entry_for(stem: str, key: str, functions: Sequence[str], backend: Backend,
              flags: tuple[str, ...] = DEFAULT_FLAGS) -> Entry:
    """The cache entry of ``stem`` for ``key`` (see the module notes)."""
    digest = hashlib.sha256("\n".join([key, source_digest(), ca.__version__, " ".join(flags)])
                            .encode()).hexdigest()[:20]
    return Entry(Path(backend.cache_dir), f"{sanitize(stem)}_{digest}", tuple(functions), tuple(flags))


def source_entry(stem: str, source: str, functions: Sequence[str], backend: Backend,
                 flags: tuple[str, ...] = DEFAULT_FLAGS) -> Entry:
    """The cache entry of a library named by its C ``source`` and ``flags``."""
    digest = hashlib.sha256(source.encode() + " ".join(flags).encode()).hexdigest()[:20]
    return Entry(Path(backend.cache_dir), f"{sanitize(stem)}_{digest}", tuple(functions), tuple(flags))


MISSING = "missing"


def check_entry(entry: Entry) -> str | None:
    """None when ``entry`` may be loaded, ``MISSING`` when it is not there, else what is wrong
    with it (damaged, or not to be trusted)."""
    lib, meta = entry.library, entry.meta
    have_lib, have_meta = os.path.lexists(lib), os.path.lexists(meta)
    if not have_lib and not have_meta:
        return MISSING
    if not have_lib:
        return "its library is missing"
    if not have_meta:
        return "its metadata file (the checksum) is missing"
    try:
        for path in (lib, meta):
            why = untrusted_file(path)
            if why:
                return f"{path.name} {why}"
        if os.path.getsize(meta) > MAX_META_BYTES:
            return "its metadata file is too large to be spinopt's"
        data = json.loads(meta.read_text())
    except FileNotFoundError:
        return "a file of it disappeared while it was read"
    except (OSError, ValueError) as exc:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        return f"its metadata is not readable JSON ({type(exc).__name__})"
    if not isinstance(data, dict) or data.get("format") != META_FORMAT:
        return f"its metadata is not spinopt's (format {META_FORMAT} expected, found {str(data)[:60]!r})"
    if data.get("functions") != list(entry.functions):
        return (f"its metadata lists the functions {str(data.get('functions'))[:120]}, not "
                f"{list(entry.functions)}")
    size, digest = data.get("size"), data.get("sha256")
    if not isinstance(size, int) or not isinstance(digest, str):
        return "its metadata has no size or checksum"
    try:
        actual = os.path.getsize(lib)
        if actual != size:
            return f"the library has {actual} bytes, {size} when it was built (truncated or replaced)"
        if _sha256(lib) != digest:
            return "the library's SHA-256 differs from the one recorded when it was built (edited)"
    except OSError as exc:
        return f"the library cannot be read ({exc.strerror or exc})"
    return None


# ----------------------------------------------------------------------------------------------
# The one path


@dataclass(frozen=True)
class Native:
    """What ``obtain`` found: a checked library to load, or why the virtual machine runs.

    ``how`` is ``"compiled"`` or ``"virtual machine (<why>)"``; ``warning`` what the user should
    know (a damaged entry, an unusable cache, a failed compile), else None."""

    library: Path | None
    how: str
    warning: str | None = None

    @property
    def compiled(self) -> bool:
        return self.library is not None


def _vm(why: str, warning: str | None = None) -> Native:
    return Native(None, f"virtual machine ({why})", warning)


def obtain(entry: Entry, source: Callable[[], str | None], backend: Backend, *,
           wait: bool | None = None, started: Callable[[], object] | None = None) -> Native:
    """The checked library of ``entry``: loaded from the cache, or built from ``source()`` (C
    text; None when there is none to build) now (``wait``, default ``not backend.background``)
    or in the background (this call then reports the virtual machine). ``started()`` is called
    once this call has started a build, before it waits for it (to start another beside it)."""
    wait = (not backend.background) if wait is None else wait
    if backend.compile == "vm":
        return _vm(backend.reason)
    unusable, untrusted = prepare_directory(entry.directory)
    if untrusted:
        return _vm("the compile cache is not trusted", untrusted_message(entry.directory, untrusted))
    if unusable:
        return _vm("the compile cache cannot be used", unusable_message(entry.directory, unusable))
    if entry.directory not in _CLEANED:
        _CLEANED.add(entry.directory)
        clean_stale(entry.directory)
    state = check_entry(entry)
    if state is None:
        return Native(entry.library, "compiled")
    damage = None if state == MISSING else state
    with _REGISTRY_LOCK:
        running = _IN_FLIGHT.get(entry.library)
    if running is not None:  # this process is building it already
        if not wait:
            return _vm("compiling in the background for the next run")
        running.done.wait()
        with _REGISTRY_LOCK:  # reported here, not once more by finish_builds
            if running.error in _FAILED:
                _FAILED.remove(running.error)
        return _after_wait(entry, running.error)
    compiler = find_compiler()
    if compiler is None:
        return _vm("no C compiler", NO_COMPILER)
    try:
        fd = _try_lock(entry)
        if fd is None:
            if not wait:
                return _vm("another process is compiling it")
            fd = _wait_for_lock(entry)
            if fd is None:
                return _vm("another process is compiling it", f"{entry.name}: another process has been "
                           f"compiling it for more than {LOCK_WAIT_SECONDS:g} s: running CasADi's "
                           "virtual machine this time")
    except OSError as exc:
        return _vm("the compile cache cannot be used",
                   unusable_message(entry.directory, f"cannot create a lock file: {exc.strerror or exc}"))
    handed = False
    try:
        state = check_entry(entry)  # built by another process while we waited for the lock?
        if state is None:
            return Native(entry.library, "compiled")
        damage = damage or (None if state == MISSING else state)
        clean_stale(entry.directory)
        text = source()
        if text is None:
            return _vm("no native form")
        build = _Build(entry, text, compiler, fd, report=not wait, compilers=backend.threads)
        # Registered, handed and started as one step: a Ctrl-C between them would leave a build
        # that cancel_builds cannot join, or a lock released twice. SIGINT is held back meanwhile.
        held = _hold_sigint()
        try:
            with _REGISTRY_LOCK:
                _IN_FLIGHT[entry.library] = build
            handed = True  # the build releases the lock when it ends
            build.thread.start()
        finally:
            _release_sigint(held)
    finally:
        if not handed:
            _unlock(fd)
    if started is not None:
        started()
    return _outcome(entry, build, damage, wait)


def _outcome(entry: Entry, build: _Build, damage: str | None, wait: bool) -> Native:
    """What a build ``obtain`` started gives: the virtual machine meanwhile for a background
    build, else the library once it is built (with a note when it replaces a damaged entry)."""
    note = (f"cache entry {entry.name} could not be used ({damage}): " if damage else None)
    if not wait:
        return _vm("compiling in the background for the next run",
                   note + "rebuilding it in the background" if note else None)
    try:
        build.done.wait()
    except BaseException:
        build.cancel()
        build.thread.join()
        raise
    got = _after_wait(entry, build.error)
    if note and got.compiled:
        return Native(got.library, got.how, note + "rebuilt")
    if note:
        return Native(None, got.how, note + (got.warning or "not rebuilt"))
    return got


def _hold_sigint():
    """Block SIGINT in this thread (the main thread, where Python handles it) until released;
    a signal arriving meanwhile is delivered, as KeyboardInterrupt, when it is released."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        return None
    return signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})


def _release_sigint(held) -> None:
    if held is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


def _after_wait(entry: Entry, error: str | None) -> Native:
    state = check_entry(entry)
    if state is None:
        return Native(entry.library, "compiled")
    if error and error.startswith("the compile cache"):
        return _vm("the compile cache cannot be used", error)
    if error:
        return _vm("compilation failed", f"compilation failed, running CasADi's virtual machine instead: {error}")
    return _vm("the build left no usable library", f"{entry.name}: the build left no usable library ({state})")


def externals(library: Path, names: Sequence[str]) -> dict[str, ca.Function]:
    return {name: ca.external(name, str(library)) for name in names}


def load_or_compile(stem: str, key: str, names: Sequence[str], build: Callable[[], list[ca.Function]],
                    backend: Backend, *, flags: tuple[str, ...] = DEFAULT_FLAGS,
                    started: Callable[[], object] | None = None) -> tuple[dict[str, ca.Function], Native]:
    """The functions ``names`` of ``key``, native (from the cache or built through ``obtain``) or
    in the virtual machine; ``build()`` makes them and is called only when the library is not
    cached; ``started`` as for ``obtain``. Returns (functions by name, what ran)."""
    entry = entry_for(stem, key, names, backend, flags)
    built: list = []

    def functions() -> list[ca.Function]:
        if not built:
            built.append(build())
        return built[0]

    got = obtain(entry, lambda: c_source(functions(), entry.name), backend, started=started)
    if got.compiled:
        try:
            return externals(got.library, names), got
        except RuntimeError as exc:
            got = _vm("the library did not load", f"{entry.name} did not load ({str(exc).strip()[:200]}): "
                      "running CasADi's virtual machine")
    return {f.name(): f for f in functions()}, got


def compile_functions(functions: list[ca.Function], stem: str, *, flags: tuple[str, ...] = DEFAULT_FLAGS,
                      backend: Backend | None = None) -> tuple[dict[str, ca.Function], str | None]:
    """Native versions of ``functions`` by name, the library named by their C source (bench and
    tests); ``(functions, warning)``, the virtual-machine functions with the warning on failure."""
    backend = backend or Backend()
    names = [f.name() for f in functions]
    text = c_source(functions, stem)
    got = obtain(source_entry(stem, text, names, backend, flags), lambda: text, backend, wait=True)
    if got.compiled:
        return externals(got.library, names), got.warning
    return {f.name(): f for f in functions}, got.warning


def compile_source(source: str, stem: str, names: Sequence[str], *, flags: tuple[str, ...] = DEFAULT_FLAGS,
                   backend: Backend | None = None) -> tuple[Path | None, str | None]:
    """A checked library built from C ``source``, named by it and ``flags`` (tests); ``(path,
    None)``, or ``(None, why)``."""
    backend = backend or Backend()
    got = obtain(source_entry(stem, source, names, backend, flags), lambda: source, backend, wait=True)
    return got.library, (got.warning or (None if got.compiled else got.how))


__all__ = ["DEFAULT_FLAGS", "Entry", "LANE_LEVELS", "NO_COMPILER", "Native", "SIMD_FLAGS",
           "VM_SLOWDOWN", "build_shared_library", "c_source", "cancel_builds", "check_entry",
           "clean_stale", "compile_functions", "compile_source", "entry_for", "externals",
           "find_compiler", "finish_builds", "generate_c", "load_or_compile", "obtain", "sanitize",
           "simd_flags", "simd_lanes", "source_entry"]
