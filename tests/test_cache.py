"""The compile cache under concurrency, damage, hostile permissions and interruption (issue 15),
and the runtime object that governs it (``spinopt.Backend``, issue 16).

Oracles: invariants of the cache (every run succeeds; a damaged, foreign or unwritable entry is
never loaded, is reported once and gives the answer of an intact cache; nothing is left behind by
a run that was killed or interrupted; no process outlives the command that started it) and an
independent method (CasADi's virtual machine against the compiled code, which agree to rounding:
the compiled 6-DOF fuses multiply-adds, so they differ by about 1e-15 relative).

Faults about processes are made with processes: the command line or the Python API run in
subprocesses on a cache of the test's own. Faults root would not see (a read-only directory does
not stop root from writing) are made by failing the write itself or by changing the owner or mode
bits that the cache checks, so the tests hold whoever runs them.
"""

from __future__ import annotations

import errno
import json
import os
import pickle
import shutil
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

import spinopt
from spinopt import builds, native
from spinopt.backend import Backend, usable_cpus
from spinopt.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent
SCOUT = ROOT / "problems" / "scout_like.yaml"
MONTE_CARLO = ROOT / "problems" / "scout_monte_carlo.yaml"
RTOL = 1e-12  # the virtual machine against the compiled code (module notes)
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0

pytestmark = pytest.mark.skipif(native.find_compiler() is None, reason="needs a C compiler")


def _env(cache, **extra) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("SPINOPT_NO_COMPILE", "SPINOPT_CACHE", "XDG_CACHE_HOME")}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    env["MPLBACKEND"] = "Agg"
    if cache is not None:
        env["SPINOPT_CACHE"] = str(cache)
    env.update(extra)
    return env


def _cli(*args, cache, env=None, timeout=600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "spinopt.cli", *map(str, args)],
                          env=env or _env(cache), capture_output=True, text=True, timeout=timeout)


def _simulate(cache, env=None) -> tuple[subprocess.CompletedProcess, dict | None]:
    proc = _cli("simulate", SCOUT, "--json", cache=cache, env=env)
    return proc, (json.loads(proc.stdout) if proc.returncode == 0 else None)


def _warnings(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("warning:")]


def _temporaries(cache: Path) -> list[str]:
    return [n for n in os.listdir(cache) if ".tmp" in n or n.endswith((".c", ".building"))]


def _processes_in(path: Path) -> list[int]:
    """Processes whose working directory is inside ``path`` (a compiler left running)."""
    if not os.path.isdir("/proc"):
        return []
    inside, root = [], os.path.realpath(path)
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if os.readlink(f"/proc/{pid}/cwd").startswith(root):
                inside.append(int(pid))
        except OSError:
            pass
    return inside


def _wait_gone(path: Path, seconds: float = 20.0) -> list[int]:
    end = time.monotonic() + seconds
    while _processes_in(path) and time.monotonic() < end:
        time.sleep(0.1)
    return _processes_in(path)


def _entry_file(cache: Path, pattern: str) -> Path:
    found = sorted(cache.glob(pattern))
    assert len(found) == 1, (pattern, os.listdir(cache))
    return found[0]


def _slow_compiler(tmp_path: Path, seconds: int = 60, after: bool = False) -> Path:
    """A C compiler that waits before it compiles (or, ``after``, once it has written its
    output), so a test can act while it runs."""
    script = tmp_path / "slowcc"
    cc = native.find_compiler()
    body = f'{cc} "$@" || exit 1\nsleep {seconds}\n' if after else f'sleep {seconds}\nexec {cc} "$@"\n'
    script.write_text("#!/bin/sh\n" + body)
    script.chmod(0o755)
    return script


@pytest.fixture(scope="module")
def warm(tmp_path_factory):
    """A cache holding the Scout-like stage's 6-DOF (block, step and lanes) and pint's
    definitions, and the compiled sigma at its 120 rpm (simulate --json)."""
    cache = tmp_path_factory.mktemp("warm") / "cache"
    first, _ = _simulate(cache)  # cold: the virtual machine, the command waits for the builds
    assert first.returncode == 0, first.stderr
    proc, data = _simulate(cache)
    assert proc.returncode == 0 and data["info"]["native"] == "compiled", proc.stderr
    return cache, data["sigma_deg"]


def _copy(warm, tmp_path) -> Path:
    cache = tmp_path / "cache"
    shutil.copytree(warm[0], cache, symlinks=True)
    return cache


# -- concurrency -------------------------------------------------------------------------------


@pytest.mark.slow
def test_concurrent_cold_command_lines_share_one_empty_cache(tmp_path):
    """Invariant (reproducer: with 6 processes, 4 rounds in 5 crashed with 'Could not find any
    function/symbol starting with spinopt_dp5_nonrolling_block_', the C source being written
    under one fixed name): 6 cold `spinopt simulate` at once on one empty cache all succeed and
    agree, one of them builds each entry, and the cache ends whole with nothing left over."""
    cache = tmp_path / "cache"
    procs = [subprocess.Popen([sys.executable, "-m", "spinopt.cli", "simulate", str(SCOUT), "--json"],
                              env=_env(cache), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(6)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0] * 6, [err[-800:] for _, err in outs]
    sigma = [json.loads(out)["sigma_deg"] for out, _ in outs]
    assert sigma == pytest.approx([sigma[0]] * 6, rel=RTOL)
    assert not _temporaries(cache)
    proc, data = _simulate(cache)
    assert data["info"]["native"] == "compiled" and not _warnings(proc.stderr)
    assert data["sigma_deg"] == pytest.approx(sigma[0], rel=RTOL)


LIBRARY_RUN = """
import json, spinopt
t = spinopt.simulate(spinopt.load_problem({problem!r}))
print(json.dumps({{"sigma": t.sigma_final, "compiled": t.info.compiled}}))
"""


@pytest.mark.slow
def test_concurrent_cold_library_calls_wait_for_one_build(tmp_path):
    """Invariant: 4 processes calling spinopt.simulate (which compiles before it runs) at once on
    one empty cache: one compiles, the others wait for its lock and load the same library, so all
    run compiled and give the same sigma to the last bit."""
    cache = tmp_path / "cache"
    code = LIBRARY_RUN.format(problem=str(SCOUT))
    procs = [subprocess.Popen([sys.executable, "-c", code], env=_env(cache), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(4)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, [err[-800:] for _, err in outs]
    runs = [json.loads(out) for out, _ in outs]
    assert all(r["compiled"] for r in runs)
    assert len({r["sigma"] for r in runs}) == 1
    assert not _temporaries(cache)


def test_a_lock_held_by_a_live_process_is_waited_for_and_a_dead_ones_is_free(tmp_path):
    """Invariant: while another process holds an entry's lock a background run does not build it
    (the virtual machine meanwhile); when that process is killed the kernel drops its lock, so the
    next run builds at once: no marker can go stale."""
    backend = Backend(cache_dir=tmp_path / "c", background=True)
    entry, source = _tiny_entry(backend)
    holder = subprocess.Popen([sys.executable, "-c", (
        "import fcntl, os, sys, time\n"
        f"fd = os.open({str(entry.lock)!r}, os.O_RDWR | os.O_CREAT, 0o600)\n"
        "fcntl.flock(fd, fcntl.LOCK_EX); print('held', flush=True); time.sleep(120)\n")],
        stdout=subprocess.PIPE, text=True)
    try:
        entry.directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        assert holder.stdout.readline().strip() == "held"
        got = native.obtain(entry, source, backend)
        assert not got.compiled and got.how == "virtual machine (another process is compiling it)"
        assert not native.builds_in_flight()
    finally:
        holder.kill()
        holder.wait()
    got = native.obtain(entry, source, backend.with_(background=False))
    assert got.compiled and native.check_entry(entry) is None


def _tiny_entry(backend: Backend, name: str = "spinopt_test_tiny"):
    import casadi as ca

    x = ca.SX.sym("x")
    f = ca.Function(name, [x], [ca.sin(x) * 2.0 + 1.0])
    entry = native.entry_for(name, f"test {time.time_ns()}", [name], backend)
    return entry, (lambda: native.c_source([f], entry.name))


# -- processes killed or interrupted -----------------------------------------------------------


@pytest.mark.slow
def test_a_compile_killed_mid_way_leaves_nothing_that_stops_the_rerun(tmp_path):
    """Invariant (reproducer: a process killed mid-compile left `<lib>.<pid>.tmp` files that were
    never cleaned, and a `.building` marker that kept every run on the virtual machine for 600 s):
    SIGKILL a run while its compiler runs (its library written, not yet moved into place); the
    rerun succeeds, compiled next time, with no temporaries and no compiler left."""
    cache = tmp_path / "cache"
    proc = subprocess.Popen([sys.executable, "-c", LIBRARY_RUN.format(problem=str(SCOUT))],
                            env=_env(cache, CC=str(_slow_compiler(tmp_path, after=True))),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def compiled_not_published():
        names = os.listdir(cache) if cache.is_dir() else []
        return any(n.endswith(".tmp") and ((cache / n).is_file() or (cache / n / "library.so").exists())
                   for n in names)

    end = time.monotonic() + 300
    while time.monotonic() < end and not compiled_not_published():
        time.sleep(0.05)
    assert compiled_not_published(), "no compile started"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    rerun, data = _simulate(cache)
    assert rerun.returncode == 0, rerun.stderr
    assert not _temporaries(cache)
    assert not _wait_gone(cache)
    again, data = _simulate(cache)
    assert data["info"]["native"] == "compiled" and not _warnings(again.stderr)


def test_ctrl_c_stops_the_builds_and_removes_their_files(tmp_path):
    """Invariant: Ctrl-C while a command's background builds run stops them at once: exit 130,
    the compilers killed, their temporaries removed, and the next run builds again."""
    cache = tmp_path / "cache"
    # SIGINT as a terminal delivers it (a shell starts background jobs with it ignored)
    proc = subprocess.Popen([sys.executable, "-m", "spinopt.cli", "simulate", str(SCOUT)],
                            env=_env(cache, CC=str(_slow_compiler(tmp_path))),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    end = time.monotonic() + 120
    while time.monotonic() < end and not (cache.is_dir() and _temporaries(cache)):
        time.sleep(0.05)
    assert _temporaries(cache), "no build started"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, (proc.returncode, err[-3000:])
    assert not _temporaries(cache)
    assert not _wait_gone(cache, 5.0)
    assert not list(cache.glob("*.so"))


def test_a_library_call_starts_no_process_that_outlives_it(tmp_path):
    """Invariant (reproducer: solve() started a detached `python -m spinopt.native` that init
    adopted): after a process that asked for background builds exits, its builds are finished
    and no process of it runs in the cache."""
    cache = tmp_path / "cache"
    code = ("import spinopt\n"
            f"p = spinopt.load_problem({str(SCOUT)!r})\n"
            "t = spinopt.simulate(p, backend=spinopt.Backend(background=True))\n"
            "print(t.info.native)\n")
    proc = subprocess.run([sys.executable, "-c", code], env=_env(cache), capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "virtual machine (compiling in the background for the next run)"
    assert not _processes_in(cache) and not _temporaries(cache)
    _, data = _simulate(cache)
    assert data["info"]["native"] == "compiled"


def test_background_builds_finish_or_are_cancelled_in_process(tmp_path):
    """Invariant: a background build runs in this process's threads; finish_builds waits for it
    (the entry is then whole), cancel_builds kills its compiler and removes its files."""
    backend = Backend(cache_dir=tmp_path / "c", background=True)
    entry, source = _tiny_entry(backend, "spinopt_test_finish")
    got = native.obtain(entry, source, backend)
    assert got.how == "virtual machine (compiling in the background for the next run)"
    assert native.builds_in_flight() == [entry.name]
    assert native.finish_builds() == []
    assert native.check_entry(entry) is None and not native.builds_in_flight()
    assert native.obtain(entry, source, backend).compiled

    os.environ["CC"] = str(_slow_compiler(tmp_path))
    try:
        slow, source = _tiny_entry(backend, "spinopt_test_cancel")
        native.obtain(slow, source, backend)
        end = time.monotonic() + 30
        while not _processes_in(slow.directory) and time.monotonic() < end:
            time.sleep(0.02)
        assert native.cancel_builds() == [slow.name]
    finally:
        del os.environ["CC"]
    assert native.check_entry(slow) == native.MISSING and not _temporaries(slow.directory)
    assert not _wait_gone(slow.directory, 5.0)


# -- damaged entries ---------------------------------------------------------------------------


def _damaged_run(cache: Path, name: str, sigma: float) -> None:
    """One run on the damaged cache: it succeeds with the intact cache's sigma and one warning
    naming the entry; the next run is compiled and says nothing."""
    proc, data = _simulate(cache)
    assert proc.returncode == 0, proc.stderr
    assert data["sigma_deg"] == pytest.approx(sigma, rel=RTOL)
    said = [w for w in _warnings(proc.stderr) if name in w]
    assert len(said) == 1 and "could not be used" in said[0], proc.stderr
    again, data = _simulate(cache)
    assert data["info"]["native"] == "compiled" and not _warnings(again.stderr), again.stderr
    assert data["sigma_deg"] == pytest.approx(sigma, rel=RTOL)


def test_a_truncated_library_is_rebuilt_not_loaded(warm, tmp_path):
    """Invariant (reproducer: a cached .so cut to half its size crashed every later run with
    SIGBUS, exit 135, no message, until the cache was deleted)."""
    cache = _copy(warm, tmp_path)
    lib = _entry_file(cache, "spinopt_sixdof_dp5_nonrolling_*.so")
    data = lib.read_bytes()
    lib.write_bytes(data[: len(data) // 2])
    _damaged_run(cache, lib.stem, warm[1])


def test_an_edited_constant_in_a_library_is_caught_by_its_checksum(warm, tmp_path):
    """Invariant (reproducer: the thrust 17300.0 edited to 18000.0 inside the cached .so gave
    sigma 0.464 deg instead of 0.435, with no warning)."""
    cache = _copy(warm, tmp_path)
    lib = _entry_file(cache, "spinopt_sixdof_dp5_nonrolling_*.so")
    data = lib.read_bytes()
    old, new = struct.pack("<d", 17300.0), struct.pack("<d", 18000.0)
    assert old in data  # the thrust is a constant of the compiled block
    lib.write_bytes(data.replace(old, new))
    _damaged_run(cache, lib.stem, warm[1])


@pytest.mark.parametrize("content", ["5", "{}", "[1, 2"])
def test_damaged_metadata_is_rebuilt(warm, tmp_path, content):
    """Invariant (reproducer: a names .json holding 5 or {} gave a traceback)."""
    cache = _copy(warm, tmp_path)
    meta = _entry_file(cache, "spinopt_sixdof_dp5_nonrolling_*.json")
    meta.write_text(content)
    _damaged_run(cache, meta.stem, warm[1])


def test_an_empty_lanes_library_is_rebuilt(warm, tmp_path):
    """Invariant (reproducer: an empty lanes .so gave a traceback): a sweep, which runs the lanes,
    gives the sigma of an intact cache and one warning naming the entry."""
    sweep = ("sweep", SCOUT, "--spin-range", "100 rpm", "140 rpm", "--points", "3", "--json")
    intact = json.loads(_cli(*sweep, cache=warm[0]).stdout)["sigma_deg"]
    cache = _copy(warm, tmp_path)
    lanes = _entry_file(cache, "spinopt_dp5_nonrolling_lanes*.so")
    lanes.write_bytes(b"")
    proc = _cli(*sweep, cache=cache)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["sigma_deg"] == pytest.approx(intact, rel=RTOL)
    assert len([w for w in _warnings(proc.stderr) if lanes.stem in w]) == 1, proc.stderr
    assert native.check_entry(native.Entry(cache, lanes.stem, (lanes.stem.rsplit("_", 1)[0],),
                                           ())) is None  # rebuilt before the command ended


# -- unusable caches ---------------------------------------------------------------------------


def _one_cache_warning(stderr: str) -> str:
    said = _warnings(stderr)
    assert len(said) == 1, stderr
    assert "virtual machine" in said[0] and "SPINOPT_CACHE" in said[0], said[0]
    return said[0]


def test_a_cache_that_cannot_be_created_runs_the_virtual_machine(warm, tmp_path):
    """Invariant (reproducer: 'RuntimeError: Error opening stream' or PermissionError
    tracebacks): a cache directory that cannot be created (here under a regular file, which
    stops root too) gives the virtual machine's answer and one warning saying what to do."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    proc, data = _simulate(blocker / "cache")
    assert proc.returncode == 0, proc.stderr
    assert data["info"]["native"] == "virtual machine (the compile cache cannot be used)"
    assert data["sigma_deg"] == pytest.approx(warm[1], rel=RTOL)
    _one_cache_warning(proc.stderr)


def test_an_unwritable_home_without_xdg_cache_home_runs_the_virtual_machine(warm, tmp_path):
    """Invariant: HOME pointing where no ~/.cache can be made, no SPINOPT_CACHE or
    XDG_CACHE_HOME: the answer, exit 0, one warning."""
    home = tmp_path / "home"
    home.write_text("")
    proc, data = _simulate(None, env=_env(None, HOME=str(home)))
    assert proc.returncode == 0, proc.stderr
    assert data["sigma_deg"] == pytest.approx(warm[1], rel=RTOL)
    assert str(home) in _one_cache_warning(proc.stderr)


@pytest.mark.skipif(IS_ROOT, reason="root writes to a read-only directory: the failed-write tests "
                                    "below cover it for root")
def test_a_read_only_cache_directory_runs_the_virtual_machine(warm, tmp_path):
    """Invariant: a read-only (chmod 500) empty cache directory: the answer, one warning."""
    cache = tmp_path / "cache"
    cache.mkdir(mode=0o500)
    try:
        proc, data = _simulate(cache)
    finally:
        cache.chmod(0o700)
    assert proc.returncode == 0 and data["sigma_deg"] == pytest.approx(warm[1], rel=RTOL)
    _one_cache_warning(proc.stderr)


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EACCES, errno.EROFS])
def test_a_full_or_read_only_disk_runs_the_virtual_machine(scout, tmp_path, monkeypatch, code):
    """Invariant: the cache's first write failing (a full disk, a read-only directory, as root
    sees neither) gives the virtual machine's answer with one warning naming the cause, and a
    Monte Carlo whose samples all run (reproducer: '500 of 500 samples failed')."""
    def fail(path, text):
        raise OSError(code, os.strerror(code), str(path))

    monkeypatch.setattr(builds, "_write_source", fail)
    backend = Backend(cache_dir=tmp_path / "cache")
    traj = spinopt.simulate(scout, backend=backend)
    reference = spinopt.simulate(scout, backend=Backend(compile="vm"))
    assert traj.success and traj.info.native == "virtual machine (the compile cache cannot be used)"
    assert traj.sigma_final == reference.sigma_final
    cache_warnings = [w for w in traj.warnings if "compile cache" in w]
    assert len(cache_warnings) == 1 and os.strerror(code) in cache_warnings[0]
    assert "SPINOPT_CACHE" in cache_warnings[0]
    mc = spinopt.monte_carlo(load_problem(MONTE_CARLO), samples=40, sensitivity=False,
                             control_variate=False, backend=backend)
    assert mc.success and mc.n_ok == 40 and mc.info.native.startswith("virtual machine")
    assert len([w for w in mc.warnings if "compile cache" in w]) == 1
    assert not _temporaries(tmp_path / "cache")


def test_a_full_disk_gives_a_design_one_warning(tmp_path, monkeypatch, problems_dir):
    """Invariant: a design whose gain function and 6-DOF both fail to build on a full disk runs
    in the virtual machine with one warning for the two, and the virtual machine's answer."""
    def fail(path, text):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    problem = load_problem(problems_dir / "scout_min_spin.yaml")
    reference = spinopt.solve(problem, backend=Backend(compile="vm"))
    monkeypatch.setattr(builds, "_write_source", fail)
    design = spinopt.solve(problem, backend=Backend(cache_dir=tmp_path / "cache"))
    assert design.spin_rate == reference.spin_rate
    assert set(design.solver.native.values()) == {"virtual machine (the compile cache cannot be used)"}
    assert len([w for w in design.warnings if "compile cache" in w]) == 1


# -- ownership and permissions -----------------------------------------------------------------


def test_a_cache_directory_others_may_write_is_not_loaded_from(warm, tmp_path):
    """Invariant (as ssh does with its keys): a cache directory writable by its group is not
    loaded from: one warning, the virtual machine, and nothing written there."""
    cache = _copy(warm, tmp_path)
    cache.chmod(0o770)
    before = sorted(os.listdir(cache))
    proc, data = _simulate(cache)
    assert proc.returncode == 0 and data["sigma_deg"] == pytest.approx(warm[1], rel=RTOL)
    assert data["info"]["native"] == "virtual machine (the compile cache is not trusted)"
    said = _one_cache_warning(proc.stderr)
    assert "not loading compiled code" in said and "writable by its group" in said
    assert sorted(os.listdir(cache)) == before


def test_an_entry_others_may_write_is_not_loaded_but_rebuilt(warm, tmp_path):
    """Invariant: a library file writable by every user, in a private cache, is not loaded: it is
    reported and rebuilt (then private)."""
    cache = _copy(warm, tmp_path)
    lib = _entry_file(cache, "spinopt_sixdof_dp5_nonrolling_*.so")
    lib.chmod(0o757)
    _damaged_run(cache, lib.stem, warm[1])
    assert not lib.stat().st_mode & 0o022


def test_a_cache_of_another_user_is_not_loaded_from(warm, tmp_path, monkeypatch, scout):
    """Invariant: a cache directory that is not the user's (made so by reporting another uid:
    the test cannot give a directory away unless it runs as root) is not loaded from."""
    cache = _copy(warm, tmp_path)
    monkeypatch.setattr(os, "getuid", lambda: os.geteuid() + 1)
    traj = spinopt.simulate(scout, backend=Backend(cache_dir=cache))
    assert traj.info.native == "virtual machine (the compile cache is not trusted)"
    assert len([w for w in traj.warnings if "belongs to uid" in w]) == 1


@pytest.mark.skipif(not IS_ROOT, reason="only root can give a file to another user")
def test_an_entry_of_another_user_is_not_loaded_but_rebuilt(warm, tmp_path):
    """Invariant: a library owned by another user (chown, as root) is reported and rebuilt."""
    cache = _copy(warm, tmp_path)
    lib = _entry_file(cache, "spinopt_sixdof_dp5_nonrolling_*.so")
    os.chown(lib, 65534, 65534)
    _damaged_run(cache, lib.stem, warm[1])


class _Planted:
    """A pickle that, when loaded, creates a file: a stand-in for code run by a planted pickle."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


@pytest.mark.parametrize("where", ["folder", "file"])
def test_a_planted_pint_pickle_is_not_loaded(warm, tmp_path, where):
    """Invariant (reproducer: a pickle planted in the cache's pint/ folder ran its code on the next
    simulate): where another user could have written pint's cache (the folder, or a file in it),
    it is not read; one warning says so, and the run still succeeds."""
    cache = _copy(warm, tmp_path)
    pint_dir = cache / "pint"
    marker = tmp_path / "ran"
    pickles = list(pint_dir.glob("*.pickle"))
    assert pickles
    for path in pickles:
        path.write_bytes(pickle.dumps(_Planted(marker)))
        if where == "file":
            path.chmod(0o666)
    if where == "folder":
        pint_dir.chmod(0o777)
    proc, data = _simulate(cache)
    assert not marker.exists()
    assert proc.returncode == 0 and data["sigma_deg"] == pytest.approx(warm[1], rel=RTOL)
    said = _warnings(proc.stderr)
    assert len(said) == 1 and "pint" in said[0] and "pickle" in said[0], proc.stderr


def test_stale_temporaries_and_markers_of_dead_processes_are_removed(warm, tmp_path):
    """Invariant: the temporaries and old-style `.building` markers of a process that is not
    running are removed by the next run; a running process's are kept."""
    cache = _copy(warm, tmp_path)
    dead = subprocess.Popen(["true"])
    dead.wait()
    (cache / f"spinopt_sixdof_x_1.{dead.pid}.tmp").mkdir()
    (cache / f"spinopt_sixdof_x_1.{dead.pid}.tmp" / "source.c").write_text("int x;")
    (cache / f"spinopt_linear_gains_y.{dead.pid}.tmp").write_text("")
    (cache / "spinopt_linear_gains_y.building").write_text(str(dead.pid))
    (cache / "spinopt_linear_gains_y.c").write_text("int y;")
    live = cache / f"spinopt_sixdof_z.{os.getpid()}.tmp"
    live.mkdir()
    proc, data = _simulate(cache)
    assert proc.returncode == 0 and data["info"]["native"] == "compiled"
    assert _temporaries(cache) == [live.name]


# -- the runtime object ------------------------------------------------------------------------


def test_the_environment_is_read_by_backend_and_results_say_what_ran(monkeypatch, tmp_path, scout):
    """Invariant: SPINOPT_NO_COMPILE and SPINOPT_CACHE are read when a Backend is made (an
    explicit value wins), and the result says what ran and why."""
    monkeypatch.setenv("SPINOPT_NO_COMPILE", "1")
    monkeypatch.setenv("SPINOPT_CACHE", str(tmp_path / "env-cache"))
    b = Backend()
    assert b.compile == "vm" and "SPINOPT_NO_COMPILE" in b.reason
    assert b.cache_dir == tmp_path / "env-cache"
    assert Backend(compile="compile").compile == "compile"
    traj = spinopt.simulate(scout)
    assert traj.info.native == "virtual machine (SPINOPT_NO_COMPILE is set in the environment)"
    assert traj.info.to_dict()["native"] == traj.info.native
    swept = spinopt.sweep(scout, [10.0, 12.0])
    assert swept.native == {"sixdof": traj.info.native} and swept.to_dict()["native"] == swept.native
    assert not (tmp_path / "env-cache").exists() or not list((tmp_path / "env-cache").glob("*.so"))


def test_threads_default_to_the_usable_cpus():
    """Invariant: the default thread count is the CPUs this process may run on."""
    expected = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert Backend().threads == usable_cpus() == expected
    with pytest.raises(spinopt.SpinoptError, match="threads"):
        Backend(threads=0)


def test_the_old_compile_keywords_still_work_with_a_deprecation_warning(scout):
    """Invariant: compile=False (and the other old values) still select the virtual machine (or
    native code) and warn that backend= replaces them; both together are an error."""
    with pytest.warns(DeprecationWarning, match=r"backend=spinopt.Backend\(compile='vm'\)"):
        traj = spinopt.simulate(scout, compile=False)
    assert traj.info.native == "virtual machine (compile=False given)"
    with pytest.warns(DeprecationWarning, match=r"Backend\(background=True\)"):
        assert Backend.from_compile_keyword("background", where="solve").background
    with pytest.raises(spinopt.SpinoptError, match="not both"):
        spinopt.simulate(scout, compile=True, backend=Backend())


def test_the_gain_function_rounds_alike_compiled_and_interpreted(scout):
    """Independent method: the linear gain function and its Jacobian, compiled (at -O0, without
    fused multiply-adds) and in CasADi's virtual machine, agree to the last bit, so the design's
    answer does not depend on the optimisation level its library is built at."""
    import numpy as np

    from spinopt.design.gains import linear_gain_model

    compiled = linear_gain_model(scout.vehicle, 40.0, backend=Backend())
    vm = linear_gain_model(scout.vehicle, 40.0, backend=Backend(compile="vm"))
    assert compiled.native == "compiled" and vm.native.startswith("virtual machine")
    jac_c, jac_v = compiled.function.jacobian(), vm.function.jacobian()
    for p in (2.0, 12.6, 13.2, 39.0):
        assert np.array_equal(np.array(compiled.function(p)), np.array(vm.function(p)))
        out_c, out_v = compiled.function(p), vm.function(p)
        assert np.array_equal(np.array(jac_c(p, out_c)), np.array(jac_v(p, out_v)))


def test_a_threads_argument_wins_over_the_backends_by_one_rule():
    """Invariant: ``with_threads`` (the one rule for a threads= beside a Backend): given, it wins;
    None keeps the backend's; a bad count is refused naming threads."""
    from spinopt.backend import with_threads

    base = Backend(threads=3)
    assert with_threads(base, None) is base
    assert with_threads(base, 1).threads == 1 and with_threads(base, 1).cache_dir == base.cache_dir
    with pytest.raises(spinopt.SpinoptError, match="threads"):
        with_threads(base, 0)


def test_compilers_running_at_once_stay_within_the_backends_threads():
    """Invariant: a build waits for a compiler slot until fewer than its Backend's threads
    compile (builds._CompilerSlots): with a limit of 1 never two at once, with 2 two at once."""
    import threading
    import time

    from spinopt.builds import _CompilerSlots

    for limit in (1, 2):
        slots, most, lock = _CompilerSlots(), [0], threading.Lock()

        def compile_one():
            with slots.taken(limit):
                with lock:
                    most[0] = max(most[0], slots.running)
                time.sleep(0.05)

        workers = [threading.Thread(target=compile_one) for _ in range(4)]
        for w in workers:
            w.start()
        for w in workers:
            w.join()
        assert most[0] == limit and slots.running == 0


def test_pint_s_definitions_are_cached_in_the_callers_backend(tmp_path):
    """Invariant: the first file read of a process with ``backend=`` keeps pint's parsed unit
    definitions in that Backend's cache directory, not the default one ($SPINOPT_CACHE), and a
    later read naming another directory gets the same one registry (pint: one per application)."""
    mine, default, other = tmp_path / "mine", tmp_path / "default", tmp_path / "other"
    code = ("import sys; from spinopt.backend import Backend; from spinopt.problem import load_problem; "
            "from spinopt import units; "
            "p = load_problem(sys.argv[1], backend=Backend(cache_dir=sys.argv[2])); "
            "first = units.registry(); "
            "load_problem(sys.argv[1], backend=Backend(cache_dir=sys.argv[3])); "
            "print(units.registry() is first and p.spin_rate > 0)")
    env = {**os.environ, "SPINOPT_CACHE": str(default)}
    proc = subprocess.run([sys.executable, "-c", code, str(ROOT / "problems" / "scout_like.yaml"), str(mine),
                           str(other)], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == "True", proc.stderr
    assert list((mine / "pint").glob("*")), "pint's cache is not in the caller's cache directory"
    assert not (default / "pint").exists() and not (other / "pint").exists()
