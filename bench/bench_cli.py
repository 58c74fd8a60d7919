"""Wall time of each command the README shows: cold (an empty compile cache), the second run and
the third, as a user runs them.

    python bench/bench_cli.py                 # every command, best of 1 round
    python bench/bench_cli.py solve help      # only those whose name contains a word given
    python bench/bench_cli.py --rounds 3 solve

Each command runs in a fresh ``python -m spinopt.cli`` process. Cold: a new empty
``SPINOPT_CACHE``; the command builds what it needs in the background and waits for those
builds before it exits (``spinopt --help``), so the second run starts from a full cache. Each
round uses its own empty cache; the table shows the best of the rounds for each column, and the
ratios of those bests to the cold one. The load average is printed first: on a loaded machine the
times are not those of an idle one.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
P = ROOT / "problems"
COMMANDS = {
    "help": ["--help"],
    "solve": ["solve", str(P / "scout_min_spin.yaml")],
    "simulate": ["simulate", str(P / "scout_like.yaml"), "--spin-rate", "120 rpm"],
    "sweep 60 points, 3 models": ["sweep", str(P / "scout_like.yaml"), "--spin-range", "40 rpm", "400 rpm",
                                  "--points", "60", "--model", "sixdof,linear,r110"],
    "sweep 82 points, 6-DOF": ["sweep", str(P / "scout_like.yaml"), "--spin-range", "100 rpm", "140 rpm",
                               "--points", "82", "--json"],
    "export --compile": ["export", str(P / "scout_like.yaml"), "--out", "{tmp}/exported", "--compile"],
    "study": ["study", str(P / "scout_like.yaml"), str(P / "spherical_motor.yaml"), "--out", "{tmp}/study"],
    "simulate motor file": ["simulate", str(P / "scout_motor_file.yaml")],
    "montecarlo 10,000 flights": ["montecarlo", str(P / "scout_monte_carlo.yaml")],
    "solve probabilistic": ["solve", str(P / "scout_probabilistic.yaml")],
}


def run(args: list[str], cache: str, tmp: str) -> float:
    env = {k: v for k, v in os.environ.items() if k not in ("SPINOPT_NO_COMPILE", "XDG_CACHE_HOME")}
    env.update(SPINOPT_CACHE=cache, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]))
    argv = [a.format(tmp=tmp) for a in args]
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "spinopt.cli", *argv], env=env, capture_output=True,
                          text=True, cwd=tmp)
    seconds = time.perf_counter() - start
    if proc.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(argv)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return seconds


def main(argv: list[str]) -> None:
    rounds = 1
    if "--rounds" in argv:
        k = argv.index("--rounds")
        rounds = int(argv[k + 1])
        argv = argv[:k] + argv[k + 2:]
    chosen = {k: v for k, v in COMMANDS.items() if not argv or any(w in k for w in argv)}
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; best of {rounds} round(s)")
    print(f"{'command':<28} {'cold [s]':>9} {'2nd [s]':>8} {'3rd [s]':>8} {'2nd/cold':>9} {'3rd/cold':>9}")
    for name, args in chosen.items():
        best = None
        for _ in range(rounds):
            with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as tmp:
                times = [run(args, cache, tmp) for _ in range(3)]
            best = times if best is None else [min(a, b) for a, b in zip(best, times)]
        cold, second, third = best
        print(f"{name:<28} {cold:>9.2f} {second:>8.2f} {third:>8.2f} {second / cold:>9.2f} {third / cold:>9.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
