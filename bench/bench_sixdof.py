"""6-DOF burn speed and accuracy: spinopt's compiled methods against SciPy's DOP853 on the same equations.

Table 1, the Scout-like example at 120 rpm with 0.1 deg thrust misalignment: time per burn, the
relative error of sigma against CVODES at rtol 1e-11, and the ratio to SciPy DOP853 (NumPy
right-hand side, loosest rtol that meets 1e-4) timed in this process. Rows: the two methods of
``spinopt.sixdof``, variants tried on the way (not in the library), the cost of the run-time
vehicle scales and of the compile flags, and batches of dispersed samples on 1 and 2 threads.

Table 2, the worst relative error of sigma against CVODES (rtol 1e-11) of each method over both
example stages and the Scout-like stage with mass-flow jet damping, spins 0 to 400 rpm, each
disturbance alone at R-110's magnitudes and all four together.

Timings are the minimum over interleaved rounds (the machine is shared; the load average is
printed before and after).

    python bench/bench_sixdof.py            # both tables, about two minutes with a cold cache
    python bench/bench_sixdof.py --quick    # table 1 without the variants
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from spinopt.backend import Backend  # noqa: E402
from spinopt import load_problem  # noqa: E402
from spinopt.models import runge_kutta as rk  # noqa: E402
from spinopt.models.lanes import lanes_source  # noqa: E402
from spinopt.native import DEFAULT_FLAGS, compile_functions, compile_source, simd_flags, simd_lanes  # noqa: E402
from spinopt.models.sixdof_fields import CentralField, ignition_row  # noqa: E402
from spinopt.models.sixdof_reference import REFERENCE_RESOLUTION  # noqa: E402
from spinopt.models.sixdof import (  # noqa: E402
    N_PARAMS, N_SCALES, N_STATES, NOMINAL_SCALES, SixDof,
    custom_block_function, cvodes_integrator, initial_state, sigma_of_velocity, steps_for,
    steps_for_burn,
)
from spinopt.vehicle import PARAM_INDEX, Disturbance, Disturbances  # noqa: E402

RPM = 2 * math.pi / 60
DEG = math.pi / 180
TARGET = 1e-4  # relative sigma accuracy the SciPy baseline is tuned to
REFERENCE_RTOL = 1e-11  # CVODES reference, as in tests/test_sixdof.py
BATCH = 128  # samples in a timed batch
MAGNITUDES = {"thrust_misalignment": 0.1 * DEG, "thrust_offset": 0.5e-3,
              "principal_axis_misalignment": 0.1 * DEG, "initial_pitch_rate": 0.5 * DEG}
GRID_SPINS_RPM = (0, 10, 40, 80, 120, 200, 400)


def numpy_rhs(vehicle, params):
    """The 6-DOF right-hand side of spinopt.sixdof, hand-written in NumPy for solve_ivp."""
    delta = params[PARAM_INDEX["thrust_misalignment"]]
    phid = params[PARAM_INDEX["thrust_misalignment_azimuth"]]
    off = params[PARAM_INDEX["thrust_offset"]]
    phio = params[PARAM_INDEX["thrust_offset_azimuth"]]
    a = vehicle.product_of_inertia(params[PARAM_INDEX["principal_axis_misalignment"]])
    phie = params[PARAM_INDEX["principal_axis_misalignment_azimuth"]]
    ce, se = math.cos(phie), math.sin(phie)
    fdir = np.array([math.cos(delta), math.sin(delta) * math.cos(phid), math.sin(delta) * math.sin(phid)])
    point_offset = off * np.array([0.0, math.cos(phio), math.sin(phio)])

    def f(t, x):
        thrust, mass = float(vehicle.thrust.sample(t)), float(vehicle.mass.sample(t))
        ix, it = float(vehicle.roll_inertia.sample(t)), float(vehicle.transverse_inertia.sample(t))
        arm = float(vehicle.nozzle_distance.sample(t))
        damping = float(vehicle.sample_damping_coefficient(t))
        fb = thrust * fdir
        rpt = point_offset + np.array([-arm, 0.0, 0.0])
        m = np.cross(rpt, fb)
        qw, qx, qy, qz = x[6:10]
        p, q, r = x[10:13]
        w = x[10:13]
        h = np.array([ix * p + a * (ce * q + se * r), a * ce * p + it * q, a * se * p + it * r])
        b = m - np.cross(w, h) - np.array([0.0, damping * q, damping * r])
        s = ix - a * a / it
        dp = (b[0] - a * (ce * b[1] + se * b[2]) / it) / s
        dq = (b[1] - a * ce * dp) / it
        dr = (b[2] - a * se * dp) / it
        rot = np.array([
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
            [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
            [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)]])
        dv = rot @ fb / mass
        dquat = 0.5 * np.array([-qx * p - qy * q - qz * r, qw * p + qy * r - qz * q,
                                qw * q + qz * p - qx * r, qw * r + qx * q - qy * p])
        return np.concatenate([x[3:6], dv, dquat, [dp, dq, dr]])

    return f


def sigma_of(xf):
    return math.atan2(math.hypot(xf[4], xf[5]), xf[3])


def scipy_baseline(veh, params, x0, reference):
    """SciPy DOP853 on the NumPy RHS with the loosest rtol that meets TARGET: (callable, err, rtol, nfev)."""
    f = numpy_rhs(veh, params)
    for rtol in (1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 1e-10):
        sol = solve_ivp(f, (0.0, veh.burn_time), x0, method="DOP853", rtol=rtol, atol=rtol * 1e-3)
        err = abs(sigma_of(sol.y[:, -1]) / reference - 1)
        if err < TARGET:
            break
    run = lambda: solve_ivp(f, (0.0, veh.burn_time), x0, method="DOP853", rtol=rtol, atol=rtol * 1e-3)  # noqa: E731
    return run, err, rtol, sol.nfev


def best_time(fn, repeat: int = 3) -> float:
    """The fastest of ``repeat`` calls of ``fn`` [s] (the machine is shared)."""
    out = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out = min(out, time.perf_counter() - t0)
    return out


def interleaved_minimum(runs: dict, rounds: int, budget: float = 0.02) -> dict:
    """Seconds per call of each zero-argument callable: the minimum over ``rounds`` rounds, each
    round timing every callable in turn (so a change of machine load hits all of them alike)."""
    reps = {}
    for k, fn in runs.items():
        t0 = time.perf_counter()
        fn()
        reps[k] = max(1, int(budget / max(time.perf_counter() - t0, 1e-6)))
    best = dict.fromkeys(runs, math.inf)
    for _ in range(rounds):
        for k, fn in runs.items():
            t0 = time.perf_counter()
            for _ in range(reps[k]):
                fn()
            best[k] = min(best[k], (time.perf_counter() - t0) / reps[k])
    return best


def fold_burn(block: ca.Function, block_steps: int, vehicle, n_steps: int) -> ca.Function:
    """(x0, params) -> (xf, sigma) from a block with or without a scales input (scales at 1)."""
    x0, p = ca.MX.sym("x0", N_STATES), ca.MX.sym("params", N_PARAMS)
    args = [ca.vertcat(x0, 0), vehicle.burn_time / n_steps, p]
    if block.n_in() == 4:
        args.append(ca.DM(NOMINAL_SCALES))
    xf = block.fold(n_steps // block_steps)(*args)[:N_STATES]
    return ca.Function("burn", [x0, p], [xf, sigma_of_velocity(xf[3:6])])


LANE_GROUPS = 16  # lane groups a timed lane-block batch maps over


def lane_batches(vehicle, params, n):
    """The dp5_nonrolling lane block with and without the error estimate, each folded over ``n``
    uniform steps and mapped over ``LANE_GROUPS`` groups on one thread: the estimate's cost in
    the batched burn, timed in the same run."""
    lanes, flags = simd_lanes()
    out = {}
    for estimate in (False, True):
        block = custom_block_function(vehicle, (0.0, 0.0, 0.0), 4, tableau=rk.DP5, frames="nonrolling",
                                      name=f"bench_lane_block{int(estimate)}", estimate=estimate)
        name = f"bench_lanes{int(estimate)}"
        library, _ = compile_source(lanes_source(block, lanes, name), name, flags=DEFAULT_FLAGS + flags)
        width = block.size1_in(0)
        xt, h = ca.MX.sym("xt", width * lanes), ca.MX.sym("h", lanes)
        p, s = ca.MX.sym("p", N_PARAMS * lanes), ca.MX.sym("s", N_SCALES * lanes)
        folded = ca.external(name, str(library)).fold(n // 4)
        mapped = ca.Function("f", [xt, h, p, s], [folded(xt, h, p, s)]).map(LANE_GROUPS, "thread", 1)
        x0 = np.concatenate([np.array(initial_state(vehicle, ca.DM(params))).ravel(), np.zeros(width - N_STATES)])
        args = [np.tile(np.repeat(x0, lanes)[:, None], (1, LANE_GROUPS)),
                np.full((lanes, LANE_GROUPS), vehicle.burn_time / n),
                np.tile(np.repeat(params, lanes)[:, None], (1, LANE_GROUPS)), np.ones((N_SCALES * lanes, LANE_GROUPS))]
        out[estimate] = lambda f=mapped, a=args: f(*a)
    return out


class Variant:
    """A 6-DOF block not in spinopt.models.sixdof.METHODS, compiled like SixDof's, for the tables."""

    def __init__(self, vehicle, label, tableau, frames, steps_per_revolution, block_steps=4,
                 flags=None, scaled=True, method_rule="dp5_nonrolling"):
        self.label, self.vehicle = label, vehicle
        self.spr, self.block_steps, self.method_rule = steps_per_revolution, block_steps, method_rule
        block = custom_block_function(vehicle, (0.0, 0.0, 0.0), block_steps, tableau=tableau, frames=frames,
                                      name="bench_block", scaled=scaled)
        flags = DEFAULT_FLAGS + simd_flags() if flags is None else flags
        funcs, warning = compile_functions([block], f"bench_{tableau.name}_{frames}_{block_steps}", flags=flags)
        self.block = funcs["bench_block"]
        self._burns = {}

    def steps(self, params):
        return int(steps_for_burn(self.vehicle, params, method=self.method_rule,
                                  steps_per_revolution=self.spr)[0])

    def burn(self, n):
        if n not in self._burns:
            self._burns[n] = fold_burn(self.block, self.block_steps, self.vehicle, n)
        return self._burns[n]

    def sigma(self, params):
        x0 = initial_state(self.vehicle, ca.DM(params))
        return float(self.burn(self.steps(params))(x0, ca.DM(params))[1])


def dop853_tableau():
    """DOP853's eighth-order formula (Hairer, Norsett and Wanner), from SciPy's coefficient table."""
    try:
        from scipy.integrate._ivp import dop853_coefficients as d
    except ImportError:
        return None
    n = d.N_STAGES
    return rk.Tableau("dop853", 8, tuple(tuple(float(v) for v in d.A[i, :i]) for i in range(n)),
                      tuple(float(v) for v in d.B), tuple(float(v) for v in d.C[:n]), "SciPy dop853_coefficients")


def dispersed_batch(params, n, seed=7):
    """``n`` parameter rows (random azimuths, row 0 nominal) and scale rows (+-3 % uniform, row 0 at 1)."""
    rng = np.random.default_rng(seed)
    p = np.tile(np.asarray(params, float), (n, 1))
    for name in ("thrust_misalignment_azimuth", "thrust_offset_azimuth", "principal_axis_misalignment_azimuth",
                 "initial_pitch_rate_azimuth"):
        p[1:, PARAM_INDEX[name]] = rng.uniform(-math.pi, math.pi, n - 1)
    s = np.ones((n, N_SCALES))
    s[1:] = rng.uniform(0.97, 1.03, (n - 1, N_SCALES))
    return p, s


def print_burn_table(rows, scipy_seconds):
    """Rows of (method, seconds per burn, sigma relative error, note), with the ratio to SciPy."""
    w = max(len(r[0]) for r in rows)
    print(f"| {'method':<{w}} | {'time per burn':>14} | {'sigma rel. error':>16} | {'vs SciPy':>9} | notes")
    print(f"|{'-' * (w + 2)}|{'-' * 16}|{'-' * 18}|{'-' * 11}|------")
    for name, sec, err, note in rows:
        e = f"{err:>16.1e}" if err is not None else f"{'-':>16}"
        print(f"| {name:<{w}} | {sec * 1e3:>11.4f} ms | {e} | {scipy_seconds / sec:>8.0f}x | {note}")


def grid_cases():
    """(disturbance label, Disturbances) for each disturbance alone and all four together."""
    cases = [(name, Disturbances().only(name, value, 0.3)) for name, value in MAGNITUDES.items()]
    together = Disturbances(**{name: Disturbance(value, az) for (name, value), az in
                               zip(MAGNITUDES.items(), (0.3, 1.1, 2.0, -0.7))})
    return cases + [("all four", together)]


def accuracy_grid(stages, methods):
    """Worst |sigma / sigma_CVODES - 1| per method over stages x GRID_SPINS_RPM x grid_cases."""
    worst = {label: (0.0, None) for label in methods}
    count = 0
    for stage, veh in stages.items():
        cv = cvodes_integrator(veh, (0.0, 0.0, 0.0), np.array([0.0, veh.burn_time]), rtol=REFERENCE_RTOL)
        impls = {label: make(veh) for label, make in methods.items()}
        for rpm in GRID_SPINS_RPM:
            for dname, dist in grid_cases():
                params = dist.params(rpm * RPM)
                x0 = np.array(initial_state(veh, ca.DM(params))).ravel()
                ref = sigma_of(np.array(cv(x0=x0, p=params)["xf"]).ravel())
                if ref == 0.0:  # principal-axis misalignment without spin: no moment at all
                    continue
                count += 1
                for label, sigma in impls.items():
                    err = abs(sigma(params) / ref - 1)
                    if err > worst[label][0]:
                        worst[label] = (err, f"{stage}, {rpm} rpm, {dname}")
    return worst, count


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="table 1 without the variants, no table 2")
    args = ap.parse_args()
    load0 = os.getloadavg()
    os.environ["SPINOPT_CACHE"] = tempfile.mkdtemp(prefix="spinopt_bench_")

    problem = load_problem(ROOT / "problems" / "scout_like.yaml")
    veh = problem.vehicle
    p0 = 120 * RPM
    params = problem.disturbances.only("thrust_misalignment").params(p0)
    x0 = np.array(initial_state(veh, ca.DM(params))).ravel()
    cv = cvodes_integrator(veh, problem.gravity, np.array([0.0, veh.burn_time]), rtol=REFERENCE_RTOL)
    reference = sigma_of(np.array(cv(x0=x0, p=params)["xf"]).ravel())
    revs = p0 * veh.burn_time / (2 * math.pi)

    runs, rows = {}, []  # rows: (label, key in runs, sigma error, note)

    def add(label, key, fn, sigma, note):
        runs[key] = fn
        rows.append((label, key, None if sigma is None else abs(sigma / reference - 1), note))

    compile_seconds = {}
    for method in ("dp5_nonrolling", "rk4"):
        t0 = time.perf_counter()
        sim = SixDof.build(veh, problem.gravity, method=method)
        compile_seconds[method] = time.perf_counter() - t0
        n = int(steps_for_burn(veh, params, method=method)[0])
        burn = sim.burn(n)
        sig = float(burn(x0, params)[1])
        rule = "5/rev, recommended" if method == "dp5_nonrolling" else "40/rev, default, cross-check"
        rule += ", steps_for_burn"
        add(f"{method}, compiled", method, lambda b=burn: b(x0, params), sig,
            f"{n} steps ({n / revs:.1f}/rev); {rule}; -O2 {' '.join(simd_flags())}")
        scaled = sim.burn_scaled(n)
        ones = np.ones(N_SCALES)
        add(f"{method}, scales as inputs", method + " scaled", lambda b=scaled: b(x0, params, ones), sig,
            "burn_scaled: scale vector passed at run time")
        plain = SixDof.build(veh, problem.gravity, method=method, flags=DEFAULT_FLAGS).burn(n)
        add(f"{method}, -O2 only", method + " O2", lambda b=plain: b(x0, params), float(plain(x0, params)[1]),
            "no FMA/AVX2 flags")
        vm = SixDof.build(veh, problem.gravity, method=method, backend=Backend(compile="vm")).burn(n)
        add(f"{method}, CasADi VM", method + " vm", lambda b=vm: b(x0, params), float(vm(x0, params)[1]),
            "same function, not compiled")
        if method == "dp5_nonrolling":
            baked = Variant(veh, "", rk.DP5, "nonrolling", 5, scaled=False)
            baked_burn = baked.burn(n)
            add("dp5_nonrolling, scales baked in", "dp5 baked", lambda b=baked_burn: b(x0, params),
                float(baked_burn(x0, params)[1]), "block without the scale inputs: the cost of the scales")
            bare = Variant(veh, "", rk.DP5, "nonrolling", 5).burn(n)
            add("dp5_nonrolling, no error estimate", "dp5 bare", lambda b=bare: b(x0, params),
                float(bare(x0, params)[1]), "the block without the embedded estimate: the cost of the estimate")
            for estimate, lane_batch in lane_batches(veh, params, n).items():
                add(f"dp5_nonrolling, lane block x {LANE_GROUPS}, {'with' if estimate else 'without'} "
                    "the estimate", f"lanes{estimate}", lane_batch, None,
                    f"{LANE_GROUPS} groups of SIMD lanes, one thread, time per sample")
            t0 = time.perf_counter()
            sim.lanes()
            compile_seconds[f"{method} lane block"] = time.perf_counter() - t0
            bp, bs = dispersed_batch(params, BATCH)
            for threads, lanes in ((1, False), (1, True), (2, True)):
                res = sim.batch(bp, bs, threads=threads, lanes=lanes)
                add(f"dp5_nonrolling, batch, {threads} thread{'s' if threads > 1 else ''}, "
                    + (f"{res.lanes} lanes" if lanes else "scalar"), f"batch{threads}{lanes}",
                    lambda t=threads, lanes=lanes, sim=sim: sim.batch(bp, bs, threads=t, lanes=lanes),
                    res.sigma[0], f"{BATCH} dispersed samples (+-3 % scales), time per sample"
                    + (f", {threads} x that per core" if threads > 1 else "")
                    + f"; {len(np.unique(res.steps))} step counts; error of the nominal sample")
            # the burn in its orbit (scout_injection.yaml's ignition): the same stage from 700 km
            t0 = time.perf_counter()
            osim = SixDof.build(veh, CentralField("earth"), method=method)
            compile_seconds["orbit-aware dp5_nonrolling"] = time.perf_counter() - t0
            orbit_problem = load_problem(ROOT / "problems" / "scout_injection.yaml")
            row = ignition_row(orbit_problem.trajectory)
            ones = np.ones(N_SCALES)
            orbit_in, _ = osim.orbit_inputs(ones[None], row[None])
            oburn = osim.sample_burn(n, ignition=True)
            add("dp5_nonrolling in its orbit (inverse square)", "orbit", lambda: oburn(params, ones, orbit_in[0]),
                None, "scout_injection.yaml's ignition; scales as inputs: against the scales row")
            ref_fn = osim.undisturbed().function()
            add("undisturbed burn in its orbit", "orbit reference", lambda: ref_fn(ones, row), None,
                f"point mass, DP5 at {REFERENCE_RESOLUTION} steps on the breakpoints: once per problem, or per sample with dispersed scales")
            for threads in (2,):
                res = osim.batch(bp, bs, ignition=row, threads=threads)
                add(f"dp5_nonrolling in its orbit, batch, {threads} threads, {res.lanes} lanes",
                    f"orbitbatch{threads}", lambda t=threads: osim.batch(bp, bs, ignition=row, threads=t), None,
                    f"{BATCH} dispersed samples, time per sample, each with its own undisturbed burn")

    variants = []
    if not args.quick:
        variants = [
            ("rk4, non-rolling axes, 10/rev", rk.RK4, "nonrolling", 10),
            ("rk4, non-rolling axes, 20/rev", rk.RK4, "nonrolling", 20),
            ("dp5, rates in non-rolling axes too, 5/rev", rk.DP5, "spin", 5),
            ("dp5, body axes, 5/rev", rk.DP5, "body", 5),
            ("dp5_nonrolling, 4/rev", rk.DP5, "nonrolling", 4),
        ]
        if dop853_tableau() is not None:
            variants.append(("dop853 (8th order), non-rolling axes, 2.5/rev", dop853_tableau(), "nonrolling", 2.5))
        for label, tab, frames, spr in variants:
            v = Variant(veh, label, tab, frames, spr, block_steps=2 if tab.stages > 7 else 4)
            n = v.steps(params)
            add(label, label, lambda b=v.burn(n): b(x0, params), v.sigma(params),
                f"{n} steps, {tab.stages} stages; not in the library")

    scipy_run, scipy_err, rtol, nfev = scipy_baseline(veh, params, x0, reference)
    runs["scipy"] = scipy_run
    rows.append(("SciPy DOP853, NumPy RHS", "scipy", scipy_err, f"rtol {rtol:g}, {nfev} RHS evaluations"))

    seconds = interleaved_minimum(runs, rounds=20)
    for k in [k for k in seconds if k.startswith(("batch", "orbitbatch"))]:
        seconds[k] /= BATCH
    for k in [k for k in seconds if k.startswith("lanes")]:
        seconds[k] /= LANE_GROUPS * simd_lanes()[0]
    load1 = os.getloadavg()

    print(f"6-DOF burn, {problem.name}, 120 rpm, thrust misalignment 0.1 deg")
    print(f"reference sigma (CVODES rtol {REFERENCE_RTOL:g}): {math.degrees(reference):.8f} deg")
    print("one-time compile from an empty cache: " +
          ", ".join(f"{m} {s:.1f} s" for m, s in compile_seconds.items()))
    print(f"load average (1, 5, 15 min) before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
          f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f} on {os.cpu_count()} cores\n")
    print_burn_table([(label, seconds[key], err, note) for label, key, err, note in rows], seconds["scipy"])
    print(f"\nthe error estimate's cost (same run): single burn {seconds['dp5_nonrolling'] / seconds['dp5 bare']:.3f}x, "
          f"lane-block batch {seconds['lanesTrue'] / seconds['lanesFalse']:.3f}x")
    print(f"the orbit's cost (same run): single burn {seconds['orbit'] / seconds['dp5_nonrolling scaled']:.3f}x "
          f"(against the burn with scales as inputs), batch of {BATCH} with each sample's undisturbed burn "
          f"{seconds['orbitbatch2'] / seconds['batch2True']:.3f}x (against the same batch without a trajectory)")

    if args.quick:
        return
    stages = {"Scout-like": veh,
              "spherical": load_problem(ROOT / "problems" / "spherical_motor.yaml").vehicle}
    stages["Scout-like, mass-flow damping"] = replace(veh, jet_damping="mass_flow")

    def method_sigma(method, spr=None, legacy=False):
        def make(vehicle):
            sim = SixDof.build(vehicle, method=method)

            def sigma(params):
                if legacy:
                    n = steps_for(vehicle, params[0], params[PARAM_INDEX["initial_pitch_rate"]], method=method)
                else:
                    n = int(steps_for_burn(vehicle, params, method=method, steps_per_revolution=spr)[0])
                return sim.sigma_final(params, n)
            return sigma
        return make

    methods = {"dp5_nonrolling, 5/rev (steps_for_burn)": method_sigma("dp5_nonrolling"),
               "rk4, 40/rev (steps_for_burn)": method_sigma("rk4"),
               "rk4, 40/rev (steps_for: spin and q0 only)": method_sigma("rk4", legacy=True)}
    for label, tab, frames, spr in variants:
        methods[label] = (lambda tab, frames, spr: lambda vehicle: Variant(
            vehicle, "", tab, frames, spr, block_steps=2 if tab.stages > 7 else 4).sigma)(tab, frames, spr)
    t0 = time.perf_counter()
    worst, count = accuracy_grid(stages, methods)
    print(f"\nworst sigma error against CVODES (rtol {REFERENCE_RTOL:g}) over {count} cases: "
          f"{', '.join(stages)}; spins {', '.join(map(str, GRID_SPINS_RPM))} rpm; each disturbance "
          f"alone at R-110's magnitudes and all four together ({time.perf_counter() - t0:.0f} s)\n")
    w = max(len(k) for k in worst)
    print(f"| {'method':<{w}} | worst error | where")
    print(f"|{'-' * (w + 2)}|-------------|------")
    for label, (err, where) in worst.items():
        print(f"| {label:<{w}} | {err:>11.1e} | {where}")


if __name__ == "__main__":
    main()
