"""Throughput of the trajectory Monte Carlo against the sigma-only run of the same stage.

problems/scout_injection_monte_carlo.yaml (the Scout-like stage fired at 700 km, every
misalignment, the spin and the vehicle dispersed), timed in one process so the ratios are
measured together, rounds interleaved, best of each:

- the trajectory run: every sample's burn in its orbit (the orbit-aware batched 6-DOF, each
  sample's own undisturbed burn), its orbit columns and the orbit statistics;
- the sigma-only run of the same stage and dispersions in flat space (the trajectory section
  removed, the ignition speed as vehicle.initial_speed), the 6-DOF on every sample too
  (``screen="off"``: the trajectory run has no screen);
- the orbit columns alone (``montecarlo.orbit.orbit_columns``, osculating elements of each sample
  against its undisturbed orbit, over whole columns), on the trajectory run's burnout states.

Both runs without the sensitivity analysis and the control variate (the same in both).

    python bench/bench_injection.py                 # 4000 samples, 2 rounds
    python bench/bench_injection.py --samples 10000 --rounds 3
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from spinopt.montecarlo import monte_carlo  # noqa: E402
from spinopt.montecarlo.orbit import orbit_columns  # noqa: E402
from spinopt.problem import problem_from_dict  # noqa: E402

FILE = ROOT / "problems" / "scout_injection_monte_carlo.yaml"


def problems():
    data = yaml.safe_load(FILE.read_text())
    data["monte_carlo"].pop("orbit_tolerance", None)
    trajectory = problem_from_dict(data, str(FILE))
    flat = {k: v for k, v in data.items() if k != "trajectory"}
    flat["vehicle"] = {**data["vehicle"], "initial_speed": data["trajectory"]["ignition"]["speed"]}
    return trajectory, problem_from_dict(flat, "flat")


def timed(problem, n):
    t0 = time.perf_counter()
    r = monte_carlo(problem, samples=n, screen="off", sensitivity=False, control_variate=False)
    return time.perf_counter() - t0, r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=4000)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args(argv)
    traj, flat = problems()
    timed(traj, 64), timed(flat, 64)  # build or load the compiled code and the tables first
    best = {"trajectory": np.inf, "flat": np.inf}
    result = None
    for _ in range(args.rounds):
        for name, problem in (("trajectory", traj), ("flat", flat)):
            seconds, r = timed(problem, args.samples)
            best[name] = min(best[name], seconds)
            if name == "trajectory":
                result = r
    n = args.samples
    ok = result.ok
    # the orbit columns alone: the run keeps no burnout states, so a batch of the orbit-aware
    # 6-DOF on the first samples gives them
    from spinopt.montecarlo.engine import ChunkEvaluator, evaluate_sixdof

    ev = ChunkEvaluator(traj, traj.monte_carlo.seed, "sixdof", traj.spin_rate)
    inputs = ev.sampler.draw(0, min(n, 2000))
    xf, _, _, _, ref = evaluate_sixdof(ev.sixdof, inputs.params(ev.nominal_spin), inputs.scales)
    t0 = time.perf_counter()
    orbit_columns(xf[:, :6], ref, traj.trajectory.body)
    per_sample = (time.perf_counter() - t0) / len(xf)
    rows = [("sigma only, flat space, 6-DOF on every sample", best["flat"], 1.0),
            ("trajectory: burns in their orbit + orbit columns and statistics", best["trajectory"],
             best["trajectory"] / best["flat"]),
            ("  of which the orbit columns (elements over whole columns)", per_sample * n,
             per_sample * n / best["flat"])]
    print(f"{n} samples of {FILE.name} ({int(ok.sum())} ok), best of {args.rounds} interleaved rounds")
    print(f"{'what':<66} {'seconds':>9} {'samples/s':>10} {'ratio':>7}")
    for what, seconds, ratio in rows:
        print(f"{what:<66} {seconds:9.3f} {n / seconds:10.4g} {ratio:7.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
