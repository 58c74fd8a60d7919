"""Building native libraries: the compiler as a subprocess, the builds running in this process's
threads, the locks of the compile cache and the temporaries of builds that died.

``native.obtain`` decides what to build; this module builds it (docs/cache.md):

- the compiler runs in a directory of its own (``<entry>.<pid>.tmp/``, its temporaries there too,
  ``TMPDIR``), in its own process group, killed when the thread that started it dies
  (``PR_SET_PDEATHSIG`` on Linux) or by ``cancel_builds``; what a build leaves when its process
  is killed outright is removed by the next run that uses the cache (``clean_stale``);
- a build holds its entry's ``fcntl.flock`` lock from start to end (the kernel drops it if the
  process dies), checks what it built and publishes it with ``os.replace``, the library first and
  its metadata (size, SHA-256, what built it) last;
- ``finish_builds`` waits for this process's builds, ``cancel_builds`` stops them.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable

import casadi as ca

from .backend import usable_cpus
from .cache import unusable_message
from .errors import SpinoptError

try:
    import fcntl
except ImportError:  # Windows: builds are still atomic, but not locked against each other
    fcntl = None

META_FORMAT = 1  # of the metadata .json beside each library
# A foreground run waits this long for another process's build of the same entry before running
# the virtual machine instead.
LOCK_WAIT_SECONDS = 120.0
LOCK_POLL_SECONDS = 0.05
# -O2 rather than -O3: measured on the 6-DOF block, -O3 compiles slower and runs no faster;
# -ffp-contract=off: the virtual machine's rounding, operation for operation (native.SIMD_FLAGS).
DEFAULT_FLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off")


def find_compiler() -> str | None:
    """The C compiler to use: $CC if set and found, else cc, gcc or clang on PATH."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@dataclass(frozen=True)
class Entry:
    """One library of the cache: ``<name>.so``, its metadata ``<name>.json``, its ``<name>.lock``,
    the functions it must export and the flags it is built with."""

    directory: Path
    name: str
    functions: tuple[str, ...]
    flags: tuple[str, ...]

    @property
    def library(self) -> Path:
        return self.directory / f"{self.name}.so"

    @property
    def meta(self) -> Path:
        return self.directory / f"{self.name}.json"

    @property
    def lock(self) -> Path:
        return self.directory / f"{self.name}.lock"

    def workdir(self, pid: int | None = None) -> Path:
        return self.directory / f"{self.name}.{os.getpid() if pid is None else pid}.tmp"


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# Running the compiler


@lru_cache(maxsize=1)
def _prctl():
    """libc's prctl on Linux (to tie the compiler's life to ours), else None."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


def _compiler_preexec(prctl):
    def die_with_parent():  # in the child, before exec: SIGKILL when the thread that started it dies
        prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    return die_with_parent


def _kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError, AttributeError, OSError):
        try:
            proc.kill()
        except OSError:
            pass


def _run_compiler(cmd: list[str], workdir: Path, started: Callable[[subprocess.Popen], None] | None = None
                  ) -> subprocess.CompletedProcess:
    """Run the compiler in ``workdir`` (its temporaries there too, ``TMPDIR``), in its own process
    group and killed with its parent; on any exception here (Ctrl-C included) the group is killed
    before the exception goes on."""
    prctl = _prctl()
    env = dict(os.environ, TMPDIR=str(workdir), TMP=str(workdir), TEMP=str(workdir))
    proc = subprocess.Popen(cmd, cwd=workdir, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=os.name == "posix",
                            preexec_fn=_compiler_preexec(prctl) if prctl else None)
    if started:
        started(proc)
    try:
        out, err = proc.communicate()
    except BaseException:
        _kill_group(proc)
        proc.wait()
        raise
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def _compile_failed(cmd: list[str], stderr: str) -> str:
    return f"C compiler failed ({' '.join(cmd)}):\n{stderr.strip()[:2000]}"


def build_shared_library(source: Path, library: Path, compiler: str | None = None,
                         flags: tuple[str, ...] = DEFAULT_FLAGS) -> Path:
    """Compile ``source`` into ``library`` (``export --compile``): arguments go as a list, never
    through a shell; the compiler works in a private temporary directory beside ``library`` and
    the result is moved into place atomically, so nothing half-written is ever left there."""
    compiler = compiler or find_compiler()
    if compiler is None:
        raise SpinoptError(
            "no C compiler found (looked for $CC, cc, gcc, clang): install one, for example "
            "'apt-get install gcc' on Debian or Ubuntu, or set CC to its path"
        )
    library.parent.mkdir(parents=True, exist_ok=True)
    # absolute: the compiler runs in ``work`` (cwd), so a relative -o (an --out given relative to
    # the current directory) would name a path inside it that does not exist
    work = Path(tempfile.mkdtemp(prefix=f".{library.name}.", suffix=".tmp", dir=library.parent)).absolute()
    try:
        tmp = work / library.name
        cmd = [compiler, *flags, str(Path(source).absolute()), "-o", str(tmp), "-lm"]
        proc = _run_compiler(cmd, work)
        if proc.returncode != 0:
            raise SpinoptError(_compile_failed(cmd, proc.stderr))
        os.replace(tmp, library)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return library


# ----------------------------------------------------------------------------------------------
# Locks, temporaries and builds in flight


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # someone else's process, or no way to tell: leave its files alone
    return True


def _kill_processes_in(work: Path) -> None:
    """Kill what still runs in the build directory ``work`` of a process that died: the compiler
    dies with it, but the compiler's own children (cc1, as) would finish on their own first.
    Linux only (``/proc``); only processes of this user whose working directory is ``work``."""
    if not os.path.isdir("/proc"):
        return
    target = os.path.realpath(work)
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                if os.readlink(f"/proc/{pid}/cwd") == target:
                    os.kill(int(pid), signal.SIGKILL)
            except OSError:
                continue


_TEMP = re.compile(r"^(?P<entry>.+)\.(?P<pid>\d+)\.tmp$")


def clean_stale(directory: Path) -> list[str]:
    """Remove the temporaries (``<entry>.<pid>.tmp``) and old-style ``.building`` markers of
    processes that are not running; returns the names removed."""
    removed = []
    try:
        names = os.listdir(directory)
    except OSError:
        return removed
    for name in names:
        path = directory / name
        m = _TEMP.match(name)
        if m:
            pid = int(m["pid"])
            if pid != os.getpid() and not _alive(pid):
                if path.is_dir() and not path.is_symlink():
                    _kill_processes_in(path)
                    shutil.rmtree(path, ignore_errors=True)
                else:
                    path.unlink(missing_ok=True)
                removed.append(name)
        elif name.endswith(".building"):  # the detached builder of earlier versions
            try:
                pid = int(path.read_text().strip() or "0")
            except (OSError, ValueError):
                pid = 0
            if not pid or not _alive(pid):
                path.unlink(missing_ok=True)
                (directory / (name[: -len(".building")] + ".c")).unlink(missing_ok=True)
                removed.append(name)
    return removed


def _try_lock(entry: Entry) -> int | None:
    """An exclusive lock on ``entry`` (a file descriptor), or None when another holds it."""
    fd = os.open(entry.lock, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o600)
    if fcntl is None:
        return fd
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except (BlockingIOError, PermissionError):
        os.close(fd)
        return None
    return fd


def _unlock(fd: int | None) -> None:
    if fd is not None:
        os.close(fd)  # closing drops the flock


class _Build:
    """One library being built in a thread of this process: compile, check, publish."""

    def __init__(self, entry: Entry, source: str, compiler: str, lock_fd: int, report: bool,
                 compilers: int | None = None):
        self.entry, self.source, self.compiler, self.lock_fd = entry, source, compiler, lock_fd
        self.report = report  # a background build's failure is reported by finish_builds
        # compilers this build may run beside (its own included): the threads of the Backend that
        # asked for it (``Backend.threads``; default the usable CPUs)
        self.compilers = usable_cpus() if compilers is None else max(1, int(compilers))
        self.error: str | None = None
        self.done = threading.Event()
        self._proc: subprocess.Popen | None = None
        self._cancelled = False
        self._guard = threading.Lock()
        self.started = time.monotonic()
        # not a daemon: an interpreter that exits with a build running waits for it to finish
        self.thread = threading.Thread(target=self._run, name=f"spinopt build {entry.name}")

    def _started(self, proc: subprocess.Popen) -> None:
        with self._guard:
            self._proc = proc
            if self._cancelled:
                _kill_group(proc)

    def cancel(self) -> None:
        with self._guard:
            self._cancelled = True
            if self._proc is not None and self._proc.poll() is None:
                _kill_group(self._proc)

    def _run(self) -> None:
        entry = self.entry
        work = entry.workdir()
        try:
            with _SLOTS.taken(self.compilers):  # at most the backend's threads of compilers
                if self._cancelled:
                    self.error = "cancelled"
                    return
                shutil.rmtree(work, ignore_errors=True)  # ours: the lock is held
                work.mkdir(mode=0o700)
                _write_source(work / "source.c", self.source)
                cmd = [self.compiler, *entry.flags, "source.c", "-o", "library.so", "-lm"]
                proc = _run_compiler(cmd, work, self._started)
            if self._cancelled:
                self.error = "cancelled"
            elif proc.returncode != 0:
                self.error = _compile_failed(cmd, proc.stderr)
            else:
                _publish(entry, work / "library.so", self.compiler)
        except OSError as exc:
            # the same words for every entry of the directory: one warning, however many fail
            self.error = unusable_message(entry.directory, f"writing to it failed: {exc.strerror or exc}")
        except Exception as exc:  # noqa: BLE001 (reported, never lost in a thread)
            self.error = f"building {entry.name} failed: {type(exc).__name__}: {exc}"
        finally:
            shutil.rmtree(work, ignore_errors=True)
            _unlock(self.lock_fd)
            with _REGISTRY_LOCK:
                _IN_FLIGHT.pop(entry.library, None)
                if self.report and self.error and self.error != "cancelled":
                    _FAILED.append(self.error)
            self.done.set()


def _write_source(path: Path, text: str) -> None:
    """The compiler's input (a full disk or a read-only directory fails here first)."""
    path.write_text(text)


def _publish(entry: Entry, built: Path, compiler: str) -> None:
    """Record the checksum, make the files the user's alone, and move both into place."""
    meta = {"format": META_FORMAT, "functions": list(entry.functions), "size": built.stat().st_size,
            "sha256": _sha256(built), "flags": list(entry.flags), "compiler": compiler,
            "built_by": {"pid": os.getpid(), "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                         "casadi": ca.__version__, "python": platform.python_version()}}
    staged = built.with_name("meta.json")
    staged.write_text(json.dumps(meta, indent=1) + "\n")
    os.chmod(built, 0o755)
    os.chmod(staged, 0o644)
    os.replace(built, entry.library)  # the library first: its metadata is the mark of a whole entry
    os.replace(staged, entry.meta)


# The builds running in this process, by library path (so one process never builds an entry
# twice, and finish_builds / cancel_builds can reach them), and the failures not yet reported.
# Process state by nature: bounded by the entries being built, it holds no models or results.
_IN_FLIGHT: dict[Path, _Build] = {}
_FAILED: list[str] = []
_REGISTRY_LOCK = threading.Lock()


class _CompilerSlots:
    """The compilers running in this process. A build starts its compiler once fewer than its
    ``limit`` run (its Backend's threads), so a backend asking for one thread compiles one thing
    at a time whatever other backends allow."""

    def __init__(self):
        self.running = 0
        self._changed = threading.Condition()

    @contextmanager
    def taken(self, limit: int):
        with self._changed:
            self._changed.wait_for(lambda: self.running < limit)
            self.running += 1
        try:
            yield
        finally:
            with self._changed:
                self.running -= 1
                self._changed.notify_all()


_SLOTS = _CompilerSlots()
_CLEANED: set = set()  # cache directories swept for stale temporaries by this process


def builds_in_flight() -> list[str]:
    """The entries being built by this process."""
    with _REGISTRY_LOCK:
        return [b.entry.name for b in _IN_FLIGHT.values()]


def finish_builds(timeout: float | None = None, on_wait: Callable[[list[str]], None] | None = None,
                  patience: float = 0.5) -> list[str]:
    """Wait for this process's background builds (at most ``timeout`` seconds); ``on_wait(names)``
    is called once if they take longer than ``patience`` seconds. Returns the failures not yet
    reported (messages)."""
    start = time.monotonic()
    told = on_wait is None
    while True:
        with _REGISTRY_LOCK:
            pending = list(_IN_FLIGHT.values())
        now = time.monotonic()
        if not pending or (timeout is not None and now - start >= timeout):
            break
        if not told and now - start >= patience:
            on_wait([b.entry.name for b in pending])
            told = True
        pending[0].done.wait(0.05)
    with _REGISTRY_LOCK:
        failed, _FAILED[:] = list(_FAILED), []
    return failed


def cancel_builds() -> list[str]:
    """Stop this process's builds (their compilers killed, temporaries removed, locks released);
    returns the entries stopped."""
    with _REGISTRY_LOCK:
        pending = list(_IN_FLIGHT.values())
    for b in pending:
        b.cancel()
    for b in pending:
        b.thread.join()
    return [b.entry.name for b in pending]


def _wait_for_lock(entry: Entry) -> int | None:
    end = time.monotonic() + LOCK_WAIT_SECONDS
    while time.monotonic() < end:
        time.sleep(LOCK_POLL_SECONDS)
        fd = _try_lock(entry)
        if fd is not None:
            return fd
    return None

