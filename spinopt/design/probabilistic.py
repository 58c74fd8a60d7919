"""Probabilistic design: sigma within the tolerance with a probability, shown at a confidence.

``design.combine: probability`` asks that the ``probability`` quantile of sigma at burnout over
the problem's dispersions stay within ``pointing_tolerance``, shown by its one-sided upper
confidence bound at ``confidence`` (Wilks' order statistic, ``montecarlo.bound_order_statistic``),
the statement an engineer signs off on. ``ProbabilisticSolver`` is the design table's solver for it
(``design.methods``); the ``Design`` it returns carries ``statistics`` (``DesignStatistics``). The
method:

1. **Common random numbers** (``design.common_samples``). One fixed set of ``n`` samples
   (``monte_carlo.samples``, default ``DEFAULT_DESIGN_SAMPLES``; sample ``i`` from its own stream of
   the run's seed) serves every spin and every scale tried, so the statistic is a continuous
   function of them: the order statistic ``x_(k)`` of sigma that bounds the quantile.
2. **Surrogate solve.** On the linear surrogate (every sample's ``Y = sum_i G_i(p) x_i
   e^{i phi_i}``): ``min_spin_rate`` scans the ripple-resolving grid (``design.gains.scan_grid``)
   from the top of the range down and brackets the highest spin where the statistic breaks the
   target, then refines it by bisection, so the statistic holds at every grid spin
   above the answer, as in the worst-case design; ``budget`` scales the dispersions' magnitudes
   by ``k w_i`` (the budget items' weights) and finds the largest ``k`` below which the statistic
   holds, the same way on a logarithmic grid of ``k``.
3. **6-DOF verification.** A 6-DOF Monte Carlo on the same samples at the answer gives the
   bound that is reported. If it breaks the tolerance, or misses it by more than ``ACTIVE_RTOL``
   where the constraint is active, the surrogate statistic is scaled by the 6-DOF to surrogate
   ratio, aimed ``VERIFY_MARGIN`` inside the tolerance and solved again (as ``design.solver``
   corrects the worst-case design).

The linear surrogate uses the nominal vehicle; the vehicle dispersions enter through the 6-DOF
verification and its correction. Where the linear model's validity screen fires on more than
``VALIDITY_SHARE`` of the samples the result says so: the answer then rests on the 6-DOF.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, replace

import numpy as np

from ..backend import Backend, resolve
from ..errors import SpinoptError
from ..montecarlo import FAILED, OK, MonteCarloResult, SampleSet, bound_order_statistic, monte_carlo
from ..problem import Problem
from ..progress import phased
from ..status import Status
from ..text import percent_text
from ..units import RPM
from ..vehicle import DISTURBANCE_NAMES
from .common_samples import (DEFAULT_DESIGN_SAMPLES, MARGIN_SHARE, MARGIN_STEP, MAX_DESIGN_SAMPLES,
                             CommonSamples, bisect_bracket, grown_samples)
from .gains import scan_grid
from .nlp import dips
from .result import Design, DesignIteration, DesignStatistics, DesignTimings, Robustness, SolverStats, StatisticScan
# the design loop's constants, the same as the worst-case design's (ACTIVE_RTOL, VERIFY_MARGIN)
from .solver import ACTIVE_RTOL, VERIFY_MARGIN, SolveOptions, check_corrections

SCAN_CHUNK = 24  # grid spins evaluated at once in the top-down scan
# The budget's common scale is searched on a logarithmic grid over this range.
SCALE_RANGE = (1e-3, 1e3)
SCALE_POINTS = 121
SCAN_SPAN = 10.0  # the reported scan of a budget covers scales from 1/10 to 10 times the answer
VALIDITY_SHARE = 0.01
# Once the samples grow, each solve scans the surrogate's grid only this fraction either side of
# the last answer (samples added near the answer): the first solve, on all the grid above it,
# found the statistic inside the target there, by more than the sampling error that more samples
# remove
WINDOW = 0.1


@dataclass(frozen=True)
class Answer:
    """The surrogate's answer on the current samples: the spin [rad/s] (``min_spin_rate``) or the
    common scale (``budget``) ``x``, whether the target is ``active`` there, the verifying 6-DOF
    Monte Carlo (None unverified) and whether it ``converged``."""

    x: float
    active: bool
    result: MonteCarloResult | None
    converged: bool


def _rms(problem: Problem, dispersions) -> dict[str, float]:
    out = {}
    for name in DISTURBANCE_NAMES:
        d = dispersions.disturbance(name)
        out[name] = (math.sqrt(d.magnitude.moments()[1]) if d is not None
                     else getattr(problem.disturbances, name).value)
    return out


class _ProbabilisticRun:
    def __init__(self, problem: Problem, samples: int | None, seed: int | None, backend: Backend):
        self.problem, self.spec = problem, problem.design
        mc = problem.monte_carlo
        self.n = int(samples if samples is not None else (mc.samples if mc is not None else DEFAULT_DESIGN_SAMPLES))
        SampleSet.check_size(self.n, (None, "samples") if samples is not None else
                             (problem.path or "problem", "monte_carlo.samples"))
        self.progress = None
        self.seed = int(seed if seed is not None else (mc.seed if mc is not None else 0))
        self.backend = backend
        self.start = _time.perf_counter()
        lo, hi = self.spec.spin_rate_range
        spin_range = (lo, hi) if self.spec.find == "min_spin_rate" else (problem.spin_rate, problem.spin_rate)
        order = bound_order_statistic(self.n, self.spec.probability, self.spec.confidence)
        if order.k is None:
            raise SpinoptError(f"{order.message}; raise monte_carlo.samples to at least "
                               f"{order.samples_needed}", path=problem.path or "problem",
                               argument="monte_carlo.samples")
        self.spin_range = spin_range
        self.crn = CommonSamples(problem, self.n, self.seed, spin_range)
        self.sizes = [self.n]
        self.achieved = None
        self.setup_seconds = _time.perf_counter() - self.start
        self.grid = scan_grid(problem.vehicle, lo, hi)
        self.weights = np.array([self.spec.budget[n].weight if n in self.spec.budget else 0.0
                                 for n in DISTURBANCE_NAMES])
        self.corr, self.target, self.tol = 1.0, self.spec.pointing_tolerance, self.spec.pointing_tolerance
        # per-sample 6-DOF to surrogate ratio of sigma at the last verified point (1 until then)
        self.ratio = np.ones(self.n)
        self.history: list[DesignIteration] = []
        self.t_sur = self.t_six = 0.0
        self.burns = 0
        self.warnings = list(problem.warnings)
        self.cache: dict = {}
        self.native: dict[str, str] = {}  # what the verifying Monte Carlo's 6-DOF ran on

    # -- the surrogate solves ---------------------------------------------------------------

    def raw(self, x: float) -> tuple[np.ndarray, np.ndarray]:
        """Screened samples and their surrogate sigma at spin ``x`` (min_spin) or scale ``x``."""
        if x not in self.cache:
            if self.spec.find == "min_spin_rate":
                self.cache[x] = self.crn.sigma(x)
            else:
                self.cache[x] = self.crn.sigma(self.problem.spin_rate, self.factors(x))
        return self.cache[x]

    def stat(self, x: float) -> float:
        """The corrected surrogate bound at ``x``: the order statistic of each sample's sigma
        times its 6-DOF to surrogate ratio at the last verified point (so at that point it is the
        6-DOF's bound, and near it it follows the 6-DOF sample by sample)."""
        rows, sigma = self.raw(x)
        return self.crn.bound(sigma * self.ratio[rows])

    def surrogate_stat(self, x: float) -> float:
        """The uncorrected surrogate bound at ``x``."""
        return self.crn.bound(self.raw(x)[1])

    def factors(self, k: float) -> np.ndarray:
        return np.where(self.weights > 0, k * self.weights, 1.0)

    def solve_min_spin(self, window: tuple[float, float] | None = None) -> tuple[float | None, bool]:
        """(spin, active) or (None, False) when the top of the range breaks the target; with a
        ``window`` (low, high) [rad/s], only the grid spins in it (``WINDOW``), from its top down,
        and the whole grid again where that does not bracket the answer."""
        grid, target = self.grid, self.target
        if window is not None:
            inside = np.flatnonzero((grid >= window[0]) & (grid <= window[1]))
            if len(inside) > 1 and not self.stat(float(grid[inside[-1]])) > target:
                for j in inside[::-1][1:]:
                    if self.stat(float(grid[j])) > target:
                        return bisect_bracket(lambda q: self.stat(q) > target, float(grid[j]), float(grid[j + 1])), True
        end = len(grid)
        broken = None
        while end > 0 and broken is None:
            start = max(0, end - SCAN_CHUNK)
            for j in range(end - 1, start - 1, -1):
                if self.stat(float(grid[j])) > target:
                    broken = j
                    break
            end = start
        if broken == len(grid) - 1:
            return None, False
        if broken is None:
            return float(grid[0]), False
        return bisect_bracket(lambda q: self.stat(q) > target, float(grid[broken]),
                       float(grid[broken + 1])), True

    def solve_budget(self, window: tuple[float, float] | None = None) -> tuple[float | None, bool]:
        """(k, active): the largest common scale whose statistic holds for every scale below
        (within ``window`` when given, as ``solve_min_spin``)."""
        ks = np.geomspace(*SCALE_RANGE, SCALE_POINTS)
        target = self.target
        if window is not None:
            inside = np.flatnonzero((ks >= window[0]) & (ks <= window[1]))
            if len(inside) > 1 and not self.stat(float(ks[inside[0]])) > target:
                for j in inside[1:]:
                    if self.stat(float(ks[j])) > target:
                        return bisect_bracket(lambda k: self.stat(k) > target, float(ks[j]), float(ks[j - 1])), True
        if self.stat(float(ks[0])) > target:
            return None, False
        for j in range(1, len(ks)):
            if self.stat(float(ks[j])) > target:
                return bisect_bracket(lambda k: self.stat(k) > target, float(ks[j]),
                               float(ks[j - 1])), True
        return float(ks[-1]), False

    def estimate_stat(self, x: float) -> float:
        """The corrected surrogate's point estimate of the percentile at ``x``."""
        rows, sigma = self.raw(x)
        return self.crn.estimate(sigma * self.ratio[rows])

    def margin_cost(self, x: float) -> float:
        """What the confidence bound's margin costs at ``x``, as a fraction of ``x``: the bound's
        excess over the point estimate, over the estimate's change per unit relative change of
        the spin (or scale), by central differences over ``MARGIN_STEP``; inf where it is flat."""
        lo, hi = self.estimate_stat(x * (1 - MARGIN_STEP)), self.estimate_stat(x * (1 + MARGIN_STEP))
        slope = (lo - hi if self.spec.find == "min_spin_rate" else hi - lo) / (2 * MARGIN_STEP)
        excess = self.stat(x) - self.estimate_stat(x)
        if not (slope > 0 and math.isfinite(excess)):
            return math.inf
        return max(excess, 0.0) / slope

    def grow(self, cost: float) -> bool:
        """More common samples for a margin that costs ``cost`` (``common_samples.grown_samples``);
        False at ``MAX_DESIGN_SAMPLES``. The first samples stay (sample ``i`` is the same in any run
        of the seed), with their correction ratios."""
        n = grown_samples(self.n, cost, self.spec.precision)
        if n is None:
            return False
        SampleSet.check_size(n, (None, "design.precision"))
        self.crn = CommonSamples(self.problem, n, self.seed, self.spin_range)
        ratio = np.ones(n)
        ratio[:self.n] = self.ratio
        self.ratio, self.n, self.cache = ratio, n, {}
        self.sizes.append(n)
        return True

    # -- verification -----------------------------------------------------------------------

    def verify(self, x: float) -> MonteCarloResult:
        t0 = _time.perf_counter()
        if self.spec.find == "min_spin_rate":
            prob, spin = self.problem, x
        else:
            prob, spin = self.scaled_problem(x), self.problem.spin_rate
        result = monte_carlo(prob, samples=self.n, seed=self.seed, model="sixdof",
                             probability=self.spec.probability, confidence=self.spec.confidence,
                             spin_rate=spin, tolerance=self.tol, sensitivity=False,
                             control_variate=False, backend=self.backend,
                             progress=phased(self.progress, f"6-DOF Monte Carlo check {len(self.history) + 1}"))
        self.t_six += _time.perf_counter() - t0
        self.burns += result.info.sixdof_samples
        if result.info.native:
            self.native = {"sixdof": result.info.native}
        return result

    def scaled_problem(self, k: float) -> Problem:
        factors = {n: float(f) for n, f in zip(DISTURBANCE_NAMES, self.factors(k)) if n in self.spec.budget}
        return replace(self.problem, dispersions=self.problem.dispersions.scaled(factors))

    def validity_share(self, x: float) -> float:
        """Share of the screened samples outside the linear model's validity at the answer."""
        if self.spec.find == "min_spin_rate":
            return self.crn.samples.validity_share(x)
        return self.crn.samples.validity_share(self.problem.spin_rate, self.factors(x))

    # -- the loop ---------------------------------------------------------------------------

    def run(self, verify: bool, max_corrections: int) -> Design:
        """Solve, verify and correct on the common samples, then, while the confidence bound's
        margin costs more than ``design.precision``, add samples and solve again near the answer."""
        window = None
        while True:
            out = self.solve_verified(verify, max_corrections, window)
            if isinstance(out, Design):  # infeasible
                return out
            x, active, result, converged = out.x, out.active, out.result, out.converged
            if not (verify and converged and active and result is not None):
                break
            self.achieved = self.margin_cost(x)
            if self.achieved <= MARGIN_SHARE * self.spec.precision:
                break
            cost = self.achieved
            if not self.grow(cost):
                self.warnings.append(
                    f"the confidence bound's margin costs {100 * cost:.3g} % of the answer, more than half "
                    f"the {100 * self.spec.precision:g} % of design.precision, at the {MAX_DESIGN_SAMPLES} "
                    "samples a design may take: the answer is conservative by about that much")
                break
            window = (x / (1 + WINDOW), x * (1 + WINDOW))
        return self.finish(x, active, result, converged)

    def solve_verified(self, verify: bool, max_corrections: int, window) -> Answer | Design:
        """The surrogate solve, verified and corrected on the 6-DOF up to ``max_corrections``
        times on the current samples: its ``Answer``, or the infeasible design."""
        find = self.spec.find
        x = active = result = None
        converged = not verify
        for it in range(max_corrections + 1):
            t0 = _time.perf_counter()
            x, active = self.solve_min_spin(window) if find == "min_spin_rate" else self.solve_budget(window)
            self.t_sur += _time.perf_counter() - t0
            if x is None:
                return self.infeasible(it)
            sur = self.surrogate_stat(x)
            row = DesignIteration(len(self.history) + 1,
                                  (x if find == "min_spin_rate" else self.problem.spin_rate) / RPM,
                                  self.budget_at(x), math.degrees(sur), math.degrees(self.target), 0,
                                  {n: self.corr for n in DISTURBANCE_NAMES})
            if not verify:
                self.history.append(row)
                break
            result = self.verify(x)
            six = result.statistics.percentile_upper_bound if result.statistics is not None else None
            row = replace(row, sixdof_sigma_deg=None if six is None else math.degrees(six))
            self.history.append(row)
            if six is None:
                break
            ok = six <= self.tol and (not active or six >= self.tol * (1 - ACTIVE_RTOL))
            if ok:
                converged = True
                break
            self.correct(result)
            self.corr = six / sur if sur > 0 else 1.0
            self.target = self.tol * (1 - VERIFY_MARGIN)
        return Answer(x, active, result, converged)

    def correct(self, result: MonteCarloResult) -> None:
        """Per-sample ratios sigma_6dof / sigma_surrogate from the verification's own columns
        (the same samples); a failed 6-DOF sample counts as worse than every other (inf)."""
        idx, status, linear = result["sample"], result["status"], result.linear_sigma
        with np.errstate(divide="ignore", invalid="ignore"):
            r = result.sigma / linear
        ratio = np.ones(self.n)
        good = (status == OK) & np.isfinite(r) & (linear > 0)
        ratio[idx[good]] = r[good]
        ratio[idx[status == FAILED]] = np.inf
        self.ratio = ratio

    def budget_at(self, x: float) -> dict[str, float]:
        if self.spec.find == "min_spin_rate":
            return _rms(self.problem, self.problem.dispersions)
        return _rms(self.problem, self.scaled_problem(x).dispersions)

    def scan(self, x: float | None = None) -> StatisticScan:
        """The corrected statistic over the spin grid, or over scales around ``x`` (budget); once
        the samples grew, over the grid within ``WINDOW`` of the answer only (where the last solves
        looked: the whole grid on a million samples would cost a minute)."""
        if self.spec.find == "min_spin_rate":
            values = self.grid
            if x is not None and len(self.sizes) > 1:
                near = (self.grid >= x / (1 + WINDOW)) & (self.grid <= x * (1 + WINDOW))
                values = self.grid[near] if near.any() else self.grid
        elif x is None:
            values = np.geomspace(*SCALE_RANGE, SCALE_POINTS)
        else:
            span = 1 + WINDOW if len(self.sizes) > 1 else SCAN_SPAN
            values = np.geomspace(max(SCALE_RANGE[0], x / span), min(SCALE_RANGE[1], x * span),
                                  SCALE_POINTS // 2 if span == SCAN_SPAN else 9)
        bound = np.array([self.stat(float(v)) for v in values])
        return StatisticScan(np.asarray(values), bound, self.n)

    def common(self, status: Status, message: str, statistics: dict, **fields) -> Design:
        """The ``Design``, with its ``statistics`` (``DesignStatistics``: ``statistics`` adds to
        the run's own numbers)."""
        return Design(
            status=status, message=message, find=self.spec.find, combine="probability",
            surrogate="linear", pointing_tolerance=self.tol, warnings=self.warnings,
            problem=self.problem, history=self.history,
            corrections={n: self.corr for n in DISTURBANCE_NAMES},
            statistics=DesignStatistics(
                self.spec.probability, self.spec.confidence, samples=self.n, seed=self.seed,
                precision=self.spec.precision, achieved_margin=self.achieved,
                sample_sizes=tuple(self.sizes), **statistics), **fields)

    def stats(self, result: MonteCarloResult | None = None) -> SolverStats:
        accuracy = result.integration_error() if result is not None and result.columns else None
        return SolverStats(0, len(self.history), 0, "", self.burns, len(self.grid),
                           None if accuracy is None else accuracy["estimate_rad"],
                           None if accuracy is None else accuracy["relative"], native=dict(self.native))

    def timings(self) -> DesignTimings:
        return DesignTimings(self.t_sur, self.setup_seconds, self.t_six, 0.0, _time.perf_counter() - self.start)

    def infeasible(self, it: int) -> Design:
        p_text = f"{percent_text(self.spec.probability)} % of flights ({percent_text(self.spec.confidence)} % confidence)"
        if self.spec.find == "min_spin_rate":
            hi = self.spec.spin_rate_range[1]
            at = self.stat(hi)
            msg = (f"infeasible: no spin up to {hi / RPM:.4g} rpm keeps sigma within "
                   f"{math.degrees(self.tol):.4g} deg in {p_text}: the bound is {math.degrees(at):.4g} deg "
                   "at the top of the range on the linear surrogate; tighten the dispersions or widen "
                   "design.spin_rate_range")
            spin = None
        else:
            k = SCALE_RANGE[0]
            msg = (f"infeasible: even the dispersions scaled by {k:g} give a bound of "
                   f"{math.degrees(self.stat(k)):.4g} deg, above the tolerance "
                   f"{math.degrees(self.tol):.4g} deg, at {self.problem.spin_rate / RPM:.4g} rpm: the "
                   "disturbances left out of the budget exceed it on their own")
            spin = self.problem.spin_rate
        return self.common(Status.INFEASIBLE, msg, {"statistic_scan": self.scan()}, spin_rate=spin,
                           budget=_rms(self.problem, self.problem.dispersions),
                           iterations=it + 1, solver=self.stats(), timings=self.timings())

    def finish(self, x: float, active: bool, result: MonteCarloResult | None, converged: bool,
               report: bool = True) -> Design:
        """The design at ``x``; without ``report`` (a calibration round of design.orbit_design)
        neither the validity share nor the statistic's scan, each a table of the samples."""
        find = self.spec.find
        sur = self.surrogate_stat(x)
        sigma = {"surrogate": sur}
        six = None
        if result is not None and result.statistics is not None:
            six = result.statistics.percentile_upper_bound
            if six is not None:
                sigma["sixdof"] = six
            self.warnings += [f"6-DOF Monte Carlo: {w}" for w in result.warnings if w not in self.problem.warnings]
        share = self.validity_share(x) if report else None
        if share is not None and share > VALIDITY_SHARE:
            self.warnings.append(f"the linear surrogate's small-angle limits may not hold on {100 * share:.3g} % "
                                 "of the samples at the answer (validity tier by the peak-tilt bound): the "
                                 "answer rests on the 6-DOF Monte Carlo and its correction")
        if self.problem.dispersions.vehicle_names and self.problem.vehicle.jet_damping != "none":
            self.warnings.append("the linear surrogate carries the vehicle dispersions "
                                 f"({', '.join(self.problem.dispersions.vehicle_names)}) by its scale laws, "
                                 "all but their change of the jet damping, which enters through the 6-DOF "
                                 "verification and its correction")
        scan = self.scan(x) if report else None
        robust = Robustness()
        spin = x if find == "min_spin_rate" else self.problem.spin_rate
        if find == "min_spin_rate" and active and scan is not None:
            found = dips(scan.values, scan.bound, x, self.target)
            robust = Robustness(bracket_rpm=None, dips_rpm=tuple(tuple(d) for d in found),
                                scan_points=len(self.grid))
        factors = {}
        scale = None
        if find == "budget":
            scale = float(x)
            factors = {n: float(f) for n, f in zip(DISTURBANCE_NAMES, self.factors(x)) if n in self.spec.budget}
        msg = self.message(x, sigma, converged, scale)
        if result is None:  # not verified on purpose (verify=False): the surrogate's answer
            status = Status.OK
        elif result.statistics is None:  # no 6-DOF sample could be run
            status = Status.FAILED
        else:
            status = Status.OK if converged and six is not None else Status.NOT_VERIFIED
        statistics = {"dispersion_scale": scale, "dispersion_factors": factors, "validity_share": share,
                      "statistic_scan": scan, "monte_carlo": result}
        return self.common(status, msg, statistics,
                           spin_rate=float(spin), budget=self.budget_at(x),
                           designed=tuple(factors) if find == "budget" else (), sigma=sigma,
                           active=bool(active), iterations=len(self.history), solver=self.stats(result),
                           timings=self.timings(), robustness=robust)

    def message(self, x, sigma, converged, scale) -> str:
        p_text = (f"sigma's {percent_text(self.spec.probability)}th percentile is at most "
                  f"{{:.4g}} deg with {percent_text(self.spec.confidence)} % confidence")
        where = "6-DOF Monte Carlo" if "sixdof" in sigma else "linear surrogate (not verified)"
        value = sigma.get("sixdof", sigma["surrogate"])
        if self.spec.find == "min_spin_rate":
            head = f"minimum spin {x / RPM:.5g} rpm"
            tail = "at every spin above it on the surrogate's grid"
        else:
            head = f"the dispersions' magnitudes may be scaled by {scale:.4g} (times each budget weight)"
            tail = f"at {self.problem.spin_rate / RPM:.4g} rpm"
        msg = (f"{head}: {p_text.format(math.degrees(value))} on the {where} ({self.n} samples; "
               f"surrogate {math.degrees(sigma['surrogate']):.4g} deg), within the "
               f"{math.degrees(self.tol):.4g} deg tolerance {tail}")
        if self.achieved is not None:
            msg += (f"; the confidence bound's margin costs {100 * self.achieved:.2g} % of the "
                    + ("spin" if self.spec.find == "min_spin_rate" else "scale")
                    + f" (design.precision {100 * self.spec.precision:g} %)")
        if not converged:
            msg = (f"not verified: after {len(self.history)} surrogate solves the 6-DOF bound is "
                   f"{math.degrees(value):.4g} deg against the tolerance {math.degrees(self.tol):.4g} deg. " + msg)
        return msg


class ProbabilisticSolver:
    """``combine: probability`` in flat space (module notes): a ``DesignSolver`` of the design
    table (``design.methods``). It solves on the linear surrogate's per-sample gains and verifies
    on a 6-DOF Monte Carlo of the problem's dispersions (``progress(done, total, phase)``: the
    samples of each); the ``Design`` it returns carries ``statistics``."""

    def __init__(self, problem: Problem, options: SolveOptions):
        if (options.surrogate or problem.design.surrogate) != "linear" or options.gains is not None:
            raise SpinoptError("combine: probability solves on the linear surrogate's per-sample "
                               "gains; remove surrogate: r110 (and gains)", argument="surrogate")
        if problem.dispersions is None:
            raise SpinoptError("combine: probability needs a dispersions section", argument="dispersions")
        self.problem, self.options = problem, options

    def solve(self) -> Design:
        opts = self.options
        verify = self.problem.design.verify if opts.verify is None else bool(opts.verify)
        run = _ProbabilisticRun(self.problem, None, None, opts.backend)
        run.progress = opts.progress
        return run.run(verify, check_corrections(opts.max_corrections))


def probabilistic_designs(problem: Problem, backend: Backend | None = None):
    """``design_at(tau, report=True) -> Design``: the linear surrogate's unverified
    design of ``problem.design`` (``combine: probability``) at the pointing tolerance ``tau``
    [rad] (without ``report``, no validity share and no scan), on one set of common samples and
    one cache of their sigma for every ``tau``
    (``design.orbit_design`` calibrates ``tau`` on the 6-DOF Monte Carlo in orbit)."""
    run = _ProbabilisticRun(problem, None, None, resolve(backend, where="probabilistic_designs"))

    def design_at(tau: float, report: bool = True) -> Design:
        run.tol = run.target = float(tau)
        run.history, run.warnings = [], list(problem.warnings)
        run.t_sur, run.start = 0.0, _time.perf_counter()
        out = run.solve_verified(False, 0, None)
        if isinstance(out, Design):  # infeasible
            return out
        return run.finish(out.x, out.active, None, True, report)
    return design_at


__all__ = ["ProbabilisticSolver", "probabilistic_designs"]
