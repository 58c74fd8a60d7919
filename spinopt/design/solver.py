"""The pointing design: the minimum spin rate and the misalignment budget for a pointing
tolerance, worst case over the azimuths or RSS, in flat space.

``PointingSolver`` (the design table's solver for ``combine: worst_case`` and ``rss``) solves
``problem.design`` (a ``DesignSpec``) on a surrogate's gain model (``design.nlp``), verifies the
answer on the 6-DOF (``design.verify``) and, if the 6-DOF breaks the tolerance or misses it by more
than ``ACTIVE_RTOL`` where the constraint is active, scales each gain by its 6-DOF to surrogate
ratio at the current point and solves again. ``pointing_designs`` is the same design at any
tolerance, unverified, for the orbit design's calibration (``design.orbit_design``).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import replace
from functools import partial

import numpy as np

from ..backend import Backend
from ..checks import check_whole_number
from ..errors import SpinoptError
from ..models.linear import combine, peak_tilt_bound
from ..models import sixdof_error
from ..models.validity import point_warnings
from ..problem import Problem
from ..units import RPM
from ..vehicle import DISTURBANCE_NAMES
from ..progress import adapt
from ..status import Status
from .gains import (N_DIST, SCAN_MAX_POINTS, SCAN_POINTS_PER_RIPPLE, GainModel, check_scan_work, gain_model,
                    scan_grid)
from .messages import deg, diagnose_budget, diagnose_min_spin, rpm, success_message
from .nlp import DesignSetup, SurrogatePoint, budget, dips, fill, min_spin, spin_and_budget
# the design loop's constants (design.protocol), shared with the probabilistic design
from .protocol import ACTIVE_RTOL, MAX_CORRECTIONS, VERIFY_MARGIN, SolveOptions, check_corrections
from .result import Design, DesignIteration, DesignScan, DesignTimings, SolverStats
from .verify import SixDofCheck

# A 6-DOF azimuth search that beats the sum of single-disturbance sigmas by more than this means
# the disturbances interact (nonlinear regime); the gains are then scaled up by the excess.
AZIMUTH_RTOL = 1e-3


def _by_name(values) -> dict[str, float]:
    return dict(zip(DISTURBANCE_NAMES, map(float, values)))


class _DesignRun:
    """The state of one ``solve``: the gain model, the scan, the corrections and the timings."""

    def __init__(self, problem: Problem, model: GainModel, verify: bool, scan_points, azimuth_search,
                 setup_seconds: float, backend: Backend):
        self.problem, self.spec, self.model = problem, problem.design, model
        self.setup = DesignSetup.from_problem(problem)
        self.grid = scan_grid(problem.vehicle, *self.spec.spin_rate_range, scan_points)
        self.grid_mags = np.full((len(self.grid), N_DIST), np.nan)  # |G_i| on the grid, on demand
        self.check = SixDofCheck(problem, backend) if verify else None
        self.azimuth_search = azimuth_search
        self.corr = np.ones(N_DIST)
        self.target = self.setup.tol
        self.history: list[DesignIteration] = []
        self.warnings: list[str] = [*problem.warnings, *([model.warning] if model.warning else [])]
        self.t_sur = self.t_six = 0.0
        self.setup_seconds = setup_seconds
        self.nlp_iters = 0
        self.start = _time.perf_counter()

    def surrogate_solve(self, it: int) -> SurrogatePoint:
        t0 = _time.perf_counter()
        s, find = self.setup, self.spec.find
        if find == "min_spin_rate":
            point = min_spin(s, self.model, self.corr, self.target, self.grid, self.grid_mags)
        elif find == "budget":
            point = budget(s, self.model, self.corr, self.target, self.problem.spin_rate)
        else:
            point = spin_and_budget(s, self.model, self.corr, self.target, self.grid,
                                    self.spec.spin_cost, self.grid_mags)
        self.t_sur += _time.perf_counter() - t0
        self.nlp_iters += point.nlp.iterations
        if point.nlp.status and not point.nlp.success:
            self.warnings.append(f"IPOPT: {point.nlp.status} (solve {it + 1})")
        return point

    def design(self, status: Status, message: str, **fields) -> Design:
        worst = self.check.worst_error if self.check else None
        if worst is not None and worst[1] > sixdof_error.TOLERANCE:
            note = (f"the 6-DOF check's integration-error estimate reaches {worst[0]:.2g} rad, "
                    f"{worst[1]:.2g} of sigma, past the promised {sixdof_error.TOLERANCE:g}")
            if note not in self.warnings:
                self.warnings.append(note)
        if self.check is not None:
            self.warnings += [w for w in self.check.sim.warnings if w not in self.warnings]
        return Design(status=status, message=message, find=self.spec.find, combine=self.spec.combine,
                      surrogate=self.model.name, pointing_tolerance=self.setup.tol,
                      warnings=self.warnings, problem=self.problem, history=self.history,
                      corrections=_by_name(self.corr), **fields)

    def stats(self, point: SurrogatePoint | None, solves: int) -> SolverStats:
        worst = self.check.worst_error if self.check else None
        native = {"gain_function": self.model.native} if self.model.native else {}
        if self.check is not None:
            native["sixdof"] = self.check.sim.native
        return SolverStats(self.nlp_iters, solves,
                           point.nlp.iterations if point else 0, point.nlp.status if point else "",
                           self.check.burns if self.check else 0, len(self.grid),
                           *(worst if worst is not None else (None, None)), native)

    def timings(self, report_seconds: float = 0.0) -> DesignTimings:
        return DesignTimings(self.t_sur, self.setup_seconds, self.t_six, report_seconds,
                             _time.perf_counter() - self.start)

    def infeasible(self, it: int) -> Design:
        """The design when no point meets the tolerance: the diagnosis, confirmed on the 6-DOF."""
        s, find = self.setup, self.spec.find
        lo, hi = self.spec.spin_rate_range
        contrib = fill(self.model, self.grid, self.grid_mags) * self.corr * s.x
        if find == "min_spin_rate":
            msg = diagnose_min_spin(s, contrib, lo, hi)
        elif find == "budget":
            p = self.problem.spin_rate
            msg = diagnose_budget(s, self.model([p])[0] * self.corr, p, self.problem.path or "problem")
        else:
            msg = diagnose_budget(s, self.model([hi])[0] * self.corr, hi,
                                  f"at every spin in {rpm(lo)} to {rpm(hi)}")
        sigma = {}
        if self.check is not None:  # confirm on the truth model at the top of the range
            t0 = _time.perf_counter()
            x_chk = s.x if find == "min_spin_rate" else np.where(s.free, s.lower, s.x)
            p_chk = hi if find != "budget" else self.problem.spin_rate
            _, s_alone = self.check.alone(p_chk, x_chk)
            sigma = {"sixdof": float(combine(s_alone, s.combine))}
            self.t_six += _time.perf_counter() - t0
            msg += f" [6-DOF: sigma {deg(sigma['sixdof'], 3)} at {rpm(p_chk)}]"
        return self.design(Status.INFEASIBLE, msg, spin_rate=None, budget=_by_name(s.x), sigma=sigma,
                           iterations=it + 1, solver=self.stats(None, it + 1), timings=self.timings(),
                           scan=DesignScan(self.grid, contrib))

    def verify_point(self, point: SurrogatePoint, row: DesignIteration):
        """6-DOF check of ``point``: (ok, row with the 6-DOF numbers, responses, sigmas, search)."""
        t0 = _time.perf_counter()
        tol = self.setup.tol
        ys, sig_alone = self.check.alone(point.spin_rate, point.x)
        sig6 = float(combine(sig_alone, self.setup.combine))
        row = replace(row, sixdof_sigma_deg=math.degrees(sig6))
        ok = sig6 <= tol and (not point.active or sig6 >= tol * (1 - ACTIVE_RTOL))
        extra, sig_search = 1.0, None
        if ok and self.spec.combine == "worst_case" and self.azimuth_search:
            sig_search, _ = self.check.azimuth_search(point.spin_rate, point.x, ys)
            row = replace(row, sixdof_azimuth_search_deg=math.degrees(sig_search))
            if sig_search > sig6 * (1 + AZIMUTH_RTOL) and sig_search > tol:
                extra, ok = sig_search / sig6, False
        self.t_six += _time.perf_counter() - t0
        if not ok:  # correct each gain by its 6-DOF to surrogate ratio and aim inside the tolerance
            mags = self.model([point.spin_rate])[0]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(point.x > 0, sig_alone / (mags * point.x), 1.0)
            self.corr = np.where(np.isfinite(ratio) & (ratio > 0), ratio, 1.0) * extra
            self.target = tol * (1 - VERIFY_MARGIN)
        return ok, row, sig6, sig_alone, sig_search

    def finish(self, point: SurrogatePoint, converged: bool, verified) -> Design:
        """The design at ``point``; ``verified`` is (sig6, sig_alone, sig_search) or None."""
        s, p, x = self.setup, point.spin_rate, point.x
        sur_contrib = self.model([p])[0] * self.corr * x
        sigma = {"surrogate": float(combine(sur_contrib, s.combine))}
        contributions = {"surrogate": _by_name(sur_contrib)}
        robust = point.robustness
        if verified is not None:
            sig6, sig_alone, sig_search = verified
            sigma["sixdof"] = sig6
            contributions["sixdof"] = _by_name(sig_alone)
            if sig_search is not None:
                sigma["sixdof_azimuth_search"] = sig_search
            if self.spec.find == "min_spin_rate" and point.active:
                t0 = _time.perf_counter()
                _, s98 = self.check.alone(0.98 * p, x)
                robust = replace(robust, sixdof_sigma_2pct_below_deg=math.degrees(float(combine(s98, s.combine))))
                self.t_six += _time.perf_counter() - t0
        designed = tuple(n for i, n in enumerate(DISTURBANCE_NAMES) if s.free[i])
        # The report scan (whole range, final corrections): the plot, and the dips below p*.
        t0 = _time.perf_counter()
        scan_contrib = fill(self.model, self.grid, self.grid_mags) * self.corr * x
        if self.spec.find == "min_spin_rate" and point.active:
            found = dips(self.grid, combine(scan_contrib, s.combine), p, self.target)
            robust = replace(robust, dips_rpm=tuple(tuple(d) for d in found))
        # The surrogate's own validity at the design and over the scan: the worst-case tilt.
        tilt_here = float(peak_tilt_bound(self.problem.vehicle, [p], x)[0])
        self.warnings += [f"at the design point: {w}" for w in point_warnings(
            self.problem.vehicle, p, peak_body_tilt=tilt_here, model=f"{self.model.name} surrogate")]
        t_report = _time.perf_counter() - t0
        msg = success_message(self.spec, s, point, sigma, robust, designed)
        if not converged:
            msg = (f"not verified: after {len(self.history)} surrogate solves the 6-DOF sigma is "
                   f"{deg(sigma['sixdof'], 4)} against the tolerance {deg(s.tol, 4)}; the surrogate "
                   "and the 6-DOF disagree (large angles?): check the peak body tilt with spinopt "
                   "simulate. " + msg)
        return self.design(Status.OK if converged else Status.NOT_VERIFIED, msg, spin_rate=float(p),
                           budget=_by_name(x), designed=designed,
                           sigma=sigma, contributions=contributions, active=point.active,
                           iterations=len(self.history), solver=self.stats(point, len(self.history)),
                           timings=self.timings(t_report), robustness=robust,
                           scan=DesignScan(self.grid, scan_contrib,
                                           partial(peak_tilt_bound, self.problem.vehicle, self.grid, x)))


class PointingSolver:
    """``combine: worst_case`` or ``rss`` to a pointing tolerance, in flat space (module notes): a
    ``DesignSolver`` of the design table (``design.methods``). Takes every ``SolveOptions``:
    ``gains`` (a gain model instead of the named surrogate), ``scan_points`` (the spins of the
    ripple scan), ``azimuth_search`` (also search the relative azimuths on the full 6-DOF, worst
    case only), ``max_corrections``; ``progress(done, total, phase)`` hears each round."""

    def __init__(self, problem: Problem, options: SolveOptions):
        n = options.scan_points
        if n is not None and check_whole_number(n, "scan_points", 3) > SCAN_MAX_POINTS:
            raise SpinoptError(f"must be at most {SCAN_MAX_POINTS} spins (the default grid resolves the "
                               f"ripple of sigma with {SCAN_POINTS_PER_RIPPLE} points a period); got "
                               f"{n}", argument="scan_points")
        self.problem, self.options = problem, options
        self.max_corrections = check_corrections(options.max_corrections)

    def solve(self) -> Design:
        problem, opts, spec = self.problem, self.options, self.problem.design
        verify = spec.verify if opts.verify is None else bool(opts.verify)
        tick = adapt(opts.progress) or (lambda *_: None)
        t0 = _time.perf_counter()
        if opts.gains is None and opts.scan_points is None:
            check_scan_work(problem, opts.surrogate or spec.surrogate)
        model = opts.gains if opts.gains is not None else gain_model(
            problem, opts.surrogate or spec.surrogate, backend=opts.backend)
        run = _DesignRun(problem, model, verify, opts.scan_points, opts.azimuth_search,
                         _time.perf_counter() - t0, opts.backend)
        point, verified, converged = None, None, not verify
        rounds = self.max_corrections + 1
        for it in range(rounds):
            tick(it, rounds, "surrogate solve and 6-DOF check")
            point = run.surrogate_solve(it)
            if not point.feasible:
                return run.infeasible(it)
            row = DesignIteration(it + 1, point.spin_rate / RPM, _by_name(point.x),
                                  math.degrees(point.sigma), math.degrees(run.target),
                                  point.nlp.iterations, _by_name(run.corr))
            if not verify:
                run.history.append(row)
                break
            ok, row, *verified = run.verify_point(point, row)
            run.history.append(row)
            if ok:
                converged = True
                break
        return run.finish(point, converged, verified)


def pointing_designs(problem: Problem, surrogate: str | None = None, backend: Backend | None = None):
    """``design_at(tau) -> Design``: the surrogate's unverified design of ``problem.design`` at
    the pointing tolerance ``tau`` [rad], on one gain model and one cache of its scan for every
    ``tau`` (``design.orbit_design`` calibrates ``tau`` on the 6-DOF in orbit)."""
    spec = problem.design
    t0 = _time.perf_counter()
    check_scan_work(problem, surrogate or spec.surrogate)
    model = gain_model(problem, surrogate or spec.surrogate, backend=backend)
    run = _DesignRun(problem, model, False, None, False, _time.perf_counter() - t0, backend)
    warnings = list(run.warnings)

    def design_at(tau: float, report: bool = True) -> Design:  # its report costs little: always made
        run.setup.tol = run.target = float(tau)
        run.warnings, run.history = list(warnings), []
        run.t_sur, run.nlp_iters, run.start = 0.0, 0, _time.perf_counter()
        point = run.surrogate_solve(0)
        if not point.feasible:
            return run.infeasible(0)
        run.history.append(DesignIteration(1, point.spin_rate / RPM, _by_name(point.x), math.degrees(point.sigma),
                                           math.degrees(run.target), point.nlp.iterations, _by_name(run.corr)))
        return run.finish(point, True, None)
    return design_at


__all__ = ["ACTIVE_RTOL", "MAX_CORRECTIONS", "VERIFY_MARGIN", "PointingSolver", "pointing_designs"]
