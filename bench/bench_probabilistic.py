"""The probabilistic design against a brute-force search for the true requirement.

``problems/scout_probabilistic.yaml`` asks for the smallest spin at which sigma stays within
0.5 deg in 99.73 % of flights (90 % confidence). The design answers on its own samples, grown
until the confidence bound's margin costs less than ``design.precision`` of the spin. The true
minimum spin is found here independently: a bisection over the nominal spin on Monte Carlos of a
million 6-DOF flights each (screened: the 6-DOF's own order statistics, docs/montecarlo.md) on a
seed the design never saw, taking the 99.73th percentile's point estimate (at a million samples
its sampling error is far below the precision). The table gives both spins, their ratio, and the
times, in the same run.

    python bench/bench_probabilistic.py                   # a million flights a bisection step
    python bench/bench_probabilistic.py --samples 200000  # quicker, coarser
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import spinopt  # noqa: E402
from spinopt.units import RPM  # noqa: E402

GOAL = (-0.01, 0.015)  # the design within -1 % / +1.5 % of the true minimum spin (issue 17)


def percentile_at(problem, spin: float, samples: int, seed: int) -> tuple[float, float, int]:
    """The 99.73th percentile's point estimate [rad] at nominal spin ``spin``, the run's time [s]
    and its 6-DOF burns."""
    r = spinopt.monte_carlo(problem, samples=samples, seed=seed, spin_rate=spin, sensitivity=False)
    return r.statistics.percentile_estimate, r.info.seconds, r.info.sixdof_samples or samples


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000, help="flights a bisection step")
    ap.add_argument("--seed", type=int, default=101, help="the brute force's seed (the design's is 1)")
    ap.add_argument("--steps", type=int, default=8, help="bisection steps")
    args = ap.parse_args()

    problem = spinopt.load_problem(ROOT / "problems" / "scout_probabilistic.yaml")
    tol = problem.design.pointing_tolerance
    t0 = time.perf_counter()
    d = spinopt.solve(problem)
    t_design = time.perf_counter() - t0
    if not d.success:
        print(f"the design did not succeed: {d.status}: {d.message}")
        return 1

    lo, hi = 0.9 * d.spin_rate, 1.1 * d.spin_rate
    t0, burns = time.perf_counter(), 0
    p_lo, _, n = percentile_at(problem, lo, args.samples, args.seed)
    p_hi, _, m = percentile_at(problem, hi, args.samples, args.seed)
    burns += n + m
    if not (p_lo > tol >= p_hi):
        print(f"the requirement is not bracketed by 0.9 and 1.1 times the design's spin: "
              f"{math.degrees(p_lo):.4g} and {math.degrees(p_hi):.4g} deg against {math.degrees(tol):.4g} deg")
        return 1
    for _ in range(args.steps):
        mid = 0.5 * (lo + hi)
        p, _, n = percentile_at(problem, mid, args.samples, args.seed)
        burns += n
        lo, hi = (mid, hi) if p > tol else (lo, mid)
    t_brute = time.perf_counter() - t0
    true_min = hi  # the smallest spin found whose percentile meets the tolerance
    ratio = d.spin_rate / true_min - 1.0
    within = GOAL[0] <= ratio <= GOAL[1]

    print(f"{'what':<44}{'spin [rpm]':>11}{'time [s]':>10}{'6-DOF burns':>13}")
    print(f"{'design (combine: probability, precision 1 %)':<44}{d.spin_rate / RPM:>11.4f}{t_design:>10.1f}"
          f"{d.solver.sixdof_burns:>13}")
    print(f"{'brute force, bisection on ' + format(args.samples, ',') + ' flights':<44}{true_min / RPM:>11.4f}"
          f"{t_brute:>10.1f}{burns:>13}")
    print(f"bisection bracket [{lo / RPM:.4f}, {hi / RPM:.4f}] rpm; design samples {d.statistics.samples}, "
          f"achieved margin {100 * (d.statistics.achieved_margin or 0):.3g} % of the spin")
    print(f"design / true minimum - 1 = {100 * ratio:+.2f} % (goal {100 * GOAL[0]:+.1f} % to "
          f"{100 * GOAL[1]:+.1f} %): {'met' if within else 'NOT met'}")
    return 0 if within else 1


if __name__ == "__main__":
    sys.exit(main())
