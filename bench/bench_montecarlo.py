"""Monte Carlo throughput: sampling, the batched 6-DOF, the linear surrogate and a Dask cluster.

problems/scout_monte_carlo.yaml (every misalignment, the spin and the vehicle dispersed), timed in
one process so the ratios are measured together:

- sampling: the counter-based Philox blocks against a SeedSequence and a Generator per sample;
- 6-DOF Monte Carlo in this process (CasADi map threads) against a plain loop of
  ``spinopt.simulate`` and against SciPy DOP853 on the same equations (``bench_sixdof``), per sample;
- the screened 6-DOF tail (``montecarlo.screen``) against the 6-DOF on every sample, on the same
  samples in the same run (their tail statistics compared: identical), and the screened run alone
  at a million and, with ``--screened-samples``, more;
- the linear-surrogate Monte Carlo of a million samples;
- a Dask LocalCluster of two worker processes against this process on the same samples.

    python bench/bench_montecarlo.py                      # 1e5 6-DOF samples, 1e6 linear, 2e4 Dask
    python bench/bench_montecarlo.py --sixdof-samples 20000 --skip-dask
    python bench/bench_montecarlo.py --screened-samples 1000000 10000000 --skip-dask
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import spinopt  # noqa: E402
from bench_sixdof import best_time  # noqa: E402
from spinopt.montecarlo.sampling import Sampler  # noqa: E402

FILE = ROOT / "problems" / "scout_monte_carlo.yaml"
DASK_CHUNK = 1000  # 20 chunks of 2e4 samples: two workers stay busy to the end



def sampling_rows(problem):
    sampler = Sampler(problem, 1)
    n = 1_000_000
    blocks = best_time(lambda: sampler.draw(0, n), 2)
    m = 20_000

    def per_sample():  # a stream per sample, the conversion still vectorised over all of them
        u = np.empty((m, 16))
        for i in range(m):
            u[i] = np.random.Generator(np.random.Philox(np.random.SeedSequence(1, spawn_key=(i,)))).random(16)
        sampler.from_uniforms(u)

    seeded = best_time(per_sample, 1) / m * n
    return [("sampling, Philox counter blocks", n, blocks, "draw + inverse CDFs of the file's dispersions"),
            ("sampling, SeedSequence + Generator a sample", n, seeded,
             f"timed on {m} samples, scaled; {seeded / blocks:.0f}x the blocks")]


def simulate_loop(problem, r, count):
    """``spinopt.simulate`` one sample at a time (nominal vehicle: the compiled 6-DOF of main)."""
    from spinopt.vehicle import DISTURBANCE_NAMES, Disturbance, Disturbances

    def run():
        for i in range(count):
            d = Disturbances(**{n: Disturbance(float(r[n][i]), float(r[f"{n}_azimuth"][i]))
                                for n in DISTURBANCE_NAMES})
            spinopt.simulate(problem.with_disturbances(d), float(r["spin_rate"][i]))

    run()  # compile or load once
    return best_time(run, 2) / count


def scipy_per_sample(problem, r, count=2):
    import casadi as ca

    from bench_sixdof import scipy_baseline
    from spinopt.models.sixdof import cvodes_integrator, initial_state

    veh = problem.vehicle
    total = 0.0
    for i in range(count):
        params = r.columns
        p = [float(params["spin_rate"][i])]
        for n in ("thrust_misalignment", "thrust_offset", "principal_axis_misalignment", "initial_pitch_rate"):
            p += [float(params[n][i]), float(params[f"{n}_azimuth"][i])]
        x0 = np.array(initial_state(veh, ca.DM(p))).ravel()
        cv = cvodes_integrator(veh, problem.gravity, np.array([0.0, veh.burn_time]), rtol=1e-12, atol=1e-13)
        xf = np.array(cv(x0=x0, p=p)["xf"]).ravel()
        reference = math.atan2(math.hypot(xf[4], xf[5]), xf[3])
        run = scipy_baseline(veh, p, x0, reference)[0]  # at the loosest rtol that meets 1e-4
        t0 = time.perf_counter()
        run()
        total += time.perf_counter() - t0
    return total / count


def print_table(rows):
    w = max(len(r[0]) for r in rows)
    print(f"| {'what':<{w}} | {'samples':>9} | {'seconds':>8} | {'samples/s':>10} | notes")
    print(f"|{'-' * (w + 2)}|{'-' * 11}|{'-' * 10}|{'-' * 12}|------")
    for name, n, sec, note in rows:
        print(f"| {name:<{w}} | {n:>9} | {sec:>8.3g} | {n / sec:>10.4g} | {note}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sixdof-samples", type=int, default=100_000)
    ap.add_argument("--linear-samples", type=int, default=1_000_000)
    ap.add_argument("--dask-samples", type=int, default=20_000)
    ap.add_argument("--skip-dask", action="store_true")
    ap.add_argument("--screened-samples", type=int, nargs="*", default=[1_000_000],
                    help="screened 6-DOF runs of these sizes (whole calls timed)")
    args = ap.parse_args()
    problem = spinopt.load_problem(FILE)
    rows = sampling_rows(problem)

    spinopt.monte_carlo(problem, samples=200, sensitivity=False, control_variate=False)  # compile/load
    n6 = args.sixdof_samples
    six = spinopt.monte_carlo(problem, samples=n6, sensitivity=False, control_variate=False, screen="off")
    per6 = six.info.evaluation_seconds / n6
    steps = six.columns["steps"]
    loop = simulate_loop(problem, six, 50)
    scipy_s = scipy_per_sample(problem, six)
    rows += [("6-DOF Monte Carlo, threads in this process", n6, six.info.evaluation_seconds,
              f"every sample; {six.info.method} {steps.min()}-{steps.max()} steps; {loop / per6:.1f}x a loop of simulate, "
              f"{scipy_s / per6:.0f}x SciPy DOP853"),
             ("loop of spinopt.simulate (nominal vehicle)", 50, 50 * loop, "one recorded burn a call"),
             ("SciPy DOP853 per burn (bench_sixdof)", 2, 2 * scipy_s, "rtol for 1e-4 sigma accuracy")]

    screened = spinopt.monte_carlo(problem, samples=n6, sensitivity=False)  # the default: screen on
    a, b = screened.statistics, six.statistics
    same = all(getattr(a, k) == getattr(b, k) for k in ("percentile_estimate", "percentile_upper_bound", "min", "max")) \
        and a.exceedance.exceedances == b.exceedance.exceedances and a.bound.lower == b.bound.lower
    i = screened.info
    rows.append(("screened 6-DOF tail, the same samples", n6, i.seconds,
                 f"{six.info.seconds / i.seconds:.1f}x the 6-DOF on every sample (whole calls); the 6-DOF on "
                 f"{i.sixdof_samples} ({100 * i.sixdof_samples / n6:.3g} %); percentile, bounds, exceedance, "
                 f"min, max identical: {same}"))
    for n in args.screened_samples:
        r = spinopt.monte_carlo(problem, samples=n, sensitivity=False)
        i, st = r.info, r.statistics
        rows.append(("screened 6-DOF tail", n, i.seconds,
                     f"the 6-DOF on {i.sixdof_samples} ({100 * i.sixdof_samples / n:.3g} %), margins "
                     + ", ".join(f"{100 * m:.2g} %" for m in i.screen_margin.values() if m is not None)
                     + f"; P{st.percentile:g} {math.degrees(st.percentile_estimate):.4g} deg, bound "
                     f"{math.degrees(st.percentile_upper_bound):.4g} deg"))

    nl = args.linear_samples
    spinopt.monte_carlo(problem, samples=1000, model="linear")
    lin_s = min(spinopt.monte_carlo(problem, samples=nl, model="linear").info.seconds for _ in range(3))
    rows.append(("linear-surrogate Monte Carlo, whole call", nl, lin_s,
                 "statistics and the exact linear shares included; best of 3"))

    if not args.skip_dask:
        nd = args.dask_samples
        common = dict(samples=nd, chunk_size=DASK_CHUNK, sensitivity=False, control_variate=False, screen="off")
        here_s, there_s = math.inf, math.inf
        for _ in range(2):  # alternated, the best of each: the load of a shared machine drifts
            here = spinopt.monte_carlo(problem, **common)
            there = spinopt.monte_carlo(problem, scheduler="local", workers=2, **common)
            here_s = min(here_s, here.info.evaluation_seconds)
            there_s = min(there_s, there.info.evaluation_seconds)
        same = all(np.array_equal(here.columns[k], there.columns[k], equal_nan=True) for k in here.columns)
        rows += [("6-DOF, this process (Dask reference)", nd, here_s,
                  f"2 threads, chunks of {DASK_CHUNK}; best of 2"),
                 ("6-DOF, Dask LocalCluster, 2 workers", nd, there_s,
                  f"{here_s / there_s:.2f} of this process's throughput; best of 2 (cluster start "
                  f"not timed); samples identical: {same}")]
    print(f"Monte Carlo throughput, {problem.name} ({FILE.name}), measured in one run\n")
    print_table(rows)


if __name__ == "__main__":
    main()
