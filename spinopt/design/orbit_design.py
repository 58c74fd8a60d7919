"""Designs to an orbit tolerance: ``design.orbit_tolerance`` with ``find: min_spin_rate`` or
``budget`` on a problem with a ``trajectory`` (issue 18), worst case or ``combine: probability``.

The question is "the smallest spin (or the loosest misalignments) for which the perigee stays above
600 km", over the azimuths (worst case) or in 99.73 % of flights with 90 % confidence. Spin acts on
the orbit only through the burnout velocity's deviation: the disturbances tilt it by sigma, and
the orbit follows from the tilted burnout state. So an orbit tolerance is met through a pointing
tolerance, its *equivalent*: the sigma ``tau`` whose design just meets the orbit tolerance on the
6-DOF flown in its orbit. The method:

1. **Requirements.** Each bound of the tolerance becomes a *usage*, 1 at the bound, 0 at the
   nominal vehicle's undisturbed orbit (``Requirement``): ``(q_u - q) / (q_u - min)``,
   ``(q - q_u) / (max - q_u)``, ``|q - q_u| / max_deviation``, and ``sigma / pointing_tolerance``
   when that is given too. A flight meets everything when its largest usage is at most 1. An
   undisturbed orbit that misses a bound already is infeasible at any spin (aim the stage first:
   ``find: aim``).
2. **A first equivalent tolerance** from the undisturbed burnout state: the largest usage over the
   directions ``psi`` around the velocity of the state whose burnout velocity is tilted by
   ``tau`` (exact elements, ``models.orbit``), set to 1 by bisection in ``log tau``. At a
   horizontal injection the apsides move at second order in the tilt (the line of apsides turns
   first), the inclination at first: the elements, not a linearisation, see both.
3. **The pointing design** at ``tau`` on the surrogate (``design.solver`` for the worst case,
   ``design.probabilistic`` for ``combine: probability``), in flat space (the surrogates'),
   unverified: its answer is checked here.
4. **The 6-DOF check in orbit** at that answer (``design.orbit_flights``: ``WorstFlights``,
   ``MonteCarloCheck``, each a ``FlightCheck``): the
   largest usage, over the flights whose disturbances line up in each direction ``psi`` (the
   linear regime's worst case over the azimuths, the pointing design's azimuth search's start),
   or its order statistic that bounds the ``probability`` quantile at the ``confidence`` over the
   6-DOF Monte Carlo of the problem's dispersions (the vehicle, the spin and the impulse dispersed
   too: what spin cannot remove stays in).
5. **Calibration** (``Calibration``). While that usage ``U`` breaks 1, or is below ``1 - ACTIVE_RTOL`` where the
   design is active, ``tau`` moves along the secant of ``log U`` against ``log tau`` (the first
   step with the slope of step 2), kept inside the bracket found so far, and steps 3 and 4 run
   again. ``U`` grows with ``tau`` (a looser tilt, a lower spin or looser misalignments), so the
   answer is the design whose 6-DOF check just meets the orbit tolerance.

For ``find: min_spin_rate`` the spin is the one free number, so the answer is the smallest spin
(at the pointing design's grid resolution, robust to the ripple above it) whose worst flight, or
whose bound, meets the orbit tolerance. For ``find: budget`` the level is the tolerance's and the
split between the budget items is the pointing design's (their weights against their sigma
gains).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, replace

import numpy as np

from ..errors import SpinoptError
from ..models.injection import undisturbed_state
from ..models.orbit import orbital_elements
from ..problem import Problem
from ..progress import adapt
from ..status import Status
from ..text import percent
from ..units import RPM
from ..vehicle import DISTURBANCE_NAMES
# design.precision, applied as the pointing design applies it (design.common_samples)
from .common_samples import DEFAULT_DESIGN_SAMPLES, MARGIN_SHARE
from .orbit_flights import SLOPE_RANGE, FlightCheck, MonteCarloCheck, WorstFlights, first_tolerance
from .probabilistic import probabilistic_designs
from .protocol import SolveOptions, check_corrections
from .requirements import OrbitCheck, Requirement, requirements
from .result import Design, DesignTimings
from .solver import pointing_designs

# The accepted band of the 6-DOF check's usage where the design is active: [1 - ACTIVE_RTOL, 1];
# the calibration aims at its middle. Tighter than the pointing design's 0.005 on sigma
# (design.protocol.ACTIVE_RTOL): the band is how far above the true minimum the answer may lie,
# and on the example, at a flat step of sigma's ripple, 0.5 % of the perigee's usage was 1.5 % of
# the spin; a round costs one surrogate solve and a few hundred burns
ACTIVE_RTOL = 0.002
AIM = 1.0 - 0.5 * ACTIVE_RTOL
MAX_CALIBRATIONS = 6  # as design.protocol.MAX_CORRECTIONS
# Rounds the calibration may take beyond max_corrections to find its bracket: the first estimate
# may be far (C3 and the semi-major axis do not move with the tilt alone; a factor MAX_STEP a round)
BRACKET_ROUNDS = 4
# The most tau changes in one round of the calibration (a factor either way)
MAX_STEP = 10.0


class Calibration:
    """The equivalent tolerance ``tau`` [rad] and its search: the (tau, usage) ``points`` of every
    round, the bracket [``good``, ``bad``] found on the current samples, and the first ``slope``
    of log usage against log tau (``first_tolerance``)."""

    def __init__(self, tau: float, slope: float):
        self.tau, self.slope = float(tau), float(slope)
        self.points: list[tuple[float, float]] = []
        self.good: float | None = None
        self.bad: float | None = None

    def restart(self) -> None:
        """A new bracket (the samples grew: the usage at a tau moved)."""
        self.good = self.bad = None

    def record(self, usage: float) -> None:
        """The 6-DOF check's usage at the current tau."""
        self.points.append((self.tau, usage))
        if usage <= 1.0:
            self.good = self.tau
        else:
            self.bad = self.tau

    def loosen(self, top: float) -> None:
        """Loosen tau toward ``top``, the usage at the top of the spin range (where the surrogate
        found no spin at tau but the 6-DOF meets the tolerance): the first tolerance leaves out
        the position deviation and may be tighter than needed."""
        raised = self.tau * (AIM / top) ** (1.0 / self.slope) if top > 0 else 2.0 * self.tau
        self.tau = min(raised, math.sqrt(self.tau * self.bad)) if self.bad is not None else raised

    def advance(self) -> None:
        """The next tolerance: the secant of log usage against log tau through the last two
        points (the first with ``slope``), aimed at ``AIM``, kept strictly inside the bracket."""
        points, slope, good, bad = self.points, self.slope, self.good, self.bad
        tau, u = points[-1]
        if len(points) > 1:
            (t0, u0), (t1, u1) = points[-2], points[-1]
            if t0 != t1 and u0 > 0 and u1 > 0 and math.isfinite(u0) and math.isfinite(u1):
                s = math.log(u1 / u0) / math.log(t1 / t0)
                if math.isfinite(s) and s > 0:
                    slope = float(np.clip(s, *SLOPE_RANGE))
        if not (u > 0 and math.isfinite(u)):
            new = tau * 0.5
        else:  # at most a factor MAX_STEP a round: far from the answer the slope says little
            new = tau * float(np.clip(math.exp((math.log(AIM) - math.log(u)) / slope), 1 / MAX_STEP, MAX_STEP))
        lo = good if good is not None else 0.0
        hi = bad if bad is not None else math.inf
        if not lo < new < hi:
            new = math.sqrt(lo * hi) if lo > 0 and math.isfinite(hi) else (0.5 * hi if lo == 0 else 2.0 * lo)
        self.tau = float(new)


@dataclass(frozen=True)
class Round:
    """One round of the calibration: the pointing design at a tau and its 6-DOF check in orbit
    (None without a verification)."""

    design: Design
    check: FlightCheck | None = None


@dataclass(frozen=True)
class Calibrated:
    """A calibration on one sample size: its last ``round``, whether it ``converged`` (met, and
    active within ``ACTIVE_RTOL`` where the design is active) and the last round that met the
    tolerance (``last_met``, reported when it did not converge)."""

    round: Round
    converged: bool
    last_met: Round | None = None


@dataclass(frozen=True)
class Unreachable:
    """The calibration asked the pointing design for a tau tighter than the surrogate reaches:
    its infeasible ``design``, and ``top``, the 6-DOF's usage at the top of the spin range (None
    when not flown)."""

    design: Design
    top: float | None = None


def _flat(problem, tau: float):
    """The pointing design's problem: flat space (the surrogates'), tolerance ``tau``."""
    spec = replace(problem.design, pointing_tolerance=float(tau), orbit_tolerance=None)
    return replace(problem, trajectory=None, design=spec)


class OrbitSolver:
    """A design flown in its orbit (module notes): ``find: min_spin_rate`` or ``budget`` on a
    problem with a trajectory, to its ``orbit_tolerance`` and/or ``pointing_tolerance``; a
    ``DesignSolver`` of the design table (``design.methods``). ``max_corrections`` bounds the
    calibration's rounds (plus ``BRACKET_ROUNDS`` to find its bracket); the surrogate's own gains
    and grid are used (``gains`` and ``scan_points`` are refused).

    The ``Design`` is the pointing design at the equivalent tolerance, with ``orbit``
    (``OrbitCheck``: what the 6-DOF met), the original problem, and the status of the whole:
    ``ok`` (met on the 6-DOF, active within ``ACTIVE_RTOL`` where the design is active),
    ``infeasible`` (the undisturbed orbit misses a bound, or no spin in the range or no budget
    meets it), ``not_verified`` (the calibration did not converge)."""

    def __init__(self, problem: Problem, options: SolveOptions):
        if options.gains is not None or options.scan_points is not None:
            raise SpinoptError("a design flown in its orbit takes the surrogate's own gains and grid; "
                               "remove gains and scan_points",
                               argument="gains" if options.gains is not None else "scan_points")
        self.problem, self.spec, self.options = problem, problem.design, options
        self.max_corrections = check_corrections(options.max_corrections)
        self.verify = self.spec.verify if options.verify is None else bool(options.verify)
        self.probabilistic = self.spec.combine == "probability"
        self.t_sur = self.t_six = self.t_setup = 0.0
        self.warnings: list[str] = []

    def solve(self) -> Design:
        self.start = _time.perf_counter()
        problem, spec, backend = self.problem, self.spec, self.options.backend
        reference = undisturbed_state(problem, backend)
        self.reqs = requirements(problem, orbital_elements(reference[:3], reference[3:6], problem.trajectory.body))
        missed = [r for r in self.reqs if not r.allowance > 0]
        if missed:
            return self._missed_already(missed)
        self.tick = adapt(self.options.progress) or (lambda *_: None)
        self.calibration = Calibration(*first_tolerance(self.reqs, reference, problem.trajectory.body))
        if self.probabilistic:
            mc = problem.monte_carlo
            self.checker = MonteCarloCheck(problem, backend, self.reqs,
                                           mc.samples if mc is not None else DEFAULT_DESIGN_SAMPLES,
                                           mc.seed if mc is not None else 0, self.options.progress)
        else:
            self.checker = WorstFlights(problem, backend, self.reqs)
        t0 = _time.perf_counter()
        flat = _flat(problem, self.calibration.tau)
        self.design_at = (probabilistic_designs(flat, backend) if self.probabilistic else
                          pointing_designs(flat, self.options.surrogate, backend))
        self.t_setup = _time.perf_counter() - t0
        self.retried, margin = False, None
        while True:  # the calibration on one sample size (the worst case: once)
            outcome = self._calibrate()
            if isinstance(outcome, Unreachable):
                return self._infeasible(outcome)
            # the confidence bound's margin, costed on the 6-DOF: a verified, active probabilistic answer
            if not (self.verify and self.probabilistic and outcome.converged and outcome.round.design.active):
                break
            t0 = _time.perf_counter()
            margin = self.checker.margin_cost(outcome.round.design, outcome.round.check)
            self.t_six += _time.perf_counter() - t0
            if margin <= MARGIN_SHARE * spec.precision:
                break
            if not self.checker.grow(margin, spec.precision):
                self.warnings.append(
                    f"the confidence bound's margin costs {100 * margin:.3g} % of the answer, more than half "
                    f"the {100 * spec.precision:g} % of design.precision, at the {self.checker.samples} samples a "
                    "design may take: the answer is conservative by about that much")
                break
        answer = outcome.round
        if self.verify and not outcome.converged and outcome.last_met is not None:  # the last that met it
            answer = outcome.last_met
        if self.probabilistic:  # its report (validity share, scan) once, at the answer
            t0 = _time.perf_counter()
            answer = Round(replace(self.design_at(answer.design.pointing_tolerance), solver=answer.design.solver),
                           answer.check)
            self.t_sur += _time.perf_counter() - t0
        return self._finish(answer, outcome.converged, margin)

    def _calibrate(self) -> Calibrated | Unreachable:
        """Rounds of the pointing design and its 6-DOF check, tau moved by the ``Calibration``,
        until the check's usage is met (and active) or the rounds run out."""
        cal = self.calibration
        cal.restart()
        rounds = self.max_corrections + 1 + BRACKET_ROUNDS
        current, last_met = None, None
        for it in range(rounds):
            self.tick(it, rounds, "pointing design and 6-DOF check in orbit")
            t0 = _time.perf_counter()
            design = self.design_at(cal.tau, report=False)
            self.t_sur += _time.perf_counter() - t0
            if design.status is Status.INFEASIBLE:  # tau tighter than the surrogate reaches
                top = self._top_of_range()
                if top is not None and top <= 1.0 and not self.retried:  # met there: loosen tau, once
                    self.retried = True
                    cal.loosen(top)
                    continue
                return Unreachable(design, top)
            if not self.verify:
                return Calibrated(Round(design), True)
            t0 = _time.perf_counter()
            x = np.array([design.budget[n] for n in DISTURBANCE_NAMES])
            factors = design.statistics.dispersion_factors if design.statistics is not None else None
            current = Round(design, self.checker.check(design.spin_rate, x, factors))
            self.t_six += _time.perf_counter() - t0
            usage = current.check.usage
            cal.record(usage)
            if usage <= 1.0:
                last_met = current
                if not design.active or usage >= 1.0 - ACTIVE_RTOL:
                    return Calibrated(current, True, last_met)
            cal.advance()
        return Calibrated(current, False, last_met)

    def _top_of_range(self) -> float | None:
        """The 6-DOF check's usage at the top of the spin range with the problem's magnitudes
        (min_spin_rate, verified), else None."""
        if not (self.verify and self.spec.find == "min_spin_rate"):
            return None
        x = np.array([getattr(self.problem.disturbances, n).value for n in DISTURBANCE_NAMES])
        return self.checker.check(self.spec.spin_rate_range[1], x).usage

    # -- the answers ------------------------------------------------------------------------

    def _missed_already(self, missed: list[Requirement]) -> Design:
        """Infeasible at any spin: the undisturbed orbit misses a bound already."""
        problem, spec = self.problem, self.spec
        parts = []
        for r in missed:
            unit, factor = r.shown()
            now = "undefined" if not math.isfinite(r.nominal) else f"{r.nominal * factor:.6g} {unit}".rstrip()
            parts.append(f"{r.describe()} (the undisturbed orbit's: {now})")
        msg = ("infeasible: the undisturbed burn misses the orbit tolerance already, at any spin: "
               + "; ".join(parts) + ". Aim the stage first (design: {find: aim}), change the ignition "
               "state, or loosen the bound (design.orbit_tolerance)")
        x = {n: getattr(problem.disturbances, n).value for n in DISTURBANCE_NAMES}
        return Design(status=Status.INFEASIBLE, message=msg, find=spec.find, combine=spec.combine,
                      surrogate=self.options.surrogate or spec.surrogate, pointing_tolerance=math.nan,
                      spin_rate=None, budget=x, warnings=list(problem.warnings), problem=problem,
                      orbit=OrbitCheck("undisturbed orbit", math.inf, (), math.nan),
                      timings=DesignTimings(total_seconds=_time.perf_counter() - self.start))

    def _infeasible(self, outcome: Unreachable) -> Design:
        spec, design, top = self.spec, outcome.design, outcome.top
        points, tau = self.calibration.points, self.calibration.tau
        what = ("no spin up to the top of design.spin_rate_range" if spec.find == "min_spin_rate"
                else "no budget within its bounds")
        where = (f"; at {spec.spin_rate_range[1] / RPM:.5g} rpm the 6-DOF in orbit uses {100 * top:.4g} % of it"
                 if top is not None else " (on the 6-DOF in orbit)" if points else
                 " (the first estimate, from the undisturbed burnout)")
        msg = (f"infeasible: {what} meets the orbit tolerance: it needs sigma within {math.degrees(tau):.4g} deg"
               + where + f"; the pointing design says: {design.message}")
        orbit = OrbitCheck(self.checker.method if self.verify else "not verified", math.nan, (), tau, tuple(points))
        timings = DesignTimings(0.0, 0.0, 0.0, 0.0, _time.perf_counter() - self.start)
        return replace(design, status=Status.INFEASIBLE, message=msg, problem=self.problem, orbit=orbit,
                       timings=timings, warnings=list(design.warnings))

    def _verified(self, answer: Round, converged: bool) -> tuple[OrbitCheck, str, Status, dict]:
        """The orbit check, message, status and sigma of a verified answer."""
        spec, design, check = self.spec, answer.design, answer.check
        tau = design.pointing_tolerance
        prob = spec.probability if self.probabilistic else None
        conf = spec.confidence if self.probabilistic else None
        orbit = OrbitCheck(self.checker.method, check.usage, check.checks, tau, tuple(self.calibration.points),
                           check.misses, prob, conf, dict(check.directions))
        where = ("its worst flight over the azimuths" if self.checker.method == "worst flight" else
                 f"the bound of {percent(spec.probability):.4g} % of flights at {percent(spec.confidence):.4g} % "
                 f"confidence ({self.checker.samples} samples)")
        head = (f"minimum spin {design.spin_rate / RPM:.5g} rpm" if spec.find == "min_spin_rate" else
                f"the budget at {self.problem.spin_rate / RPM:.5g} rpm")
        each = "; ".join(f"{c.requirement.describe()} {100 * c.usage:.4g} % ({c.value_text()})" for c in check.checks)
        msg = (f"{head}: on the 6-DOF in orbit {where} uses {100 * orbit.usage:.4g} % of the tolerance "
               f"({each}); equivalent pointing tolerance {math.degrees(tau):.5g} deg")
        if self.probabilistic and orbit.misses:
            m = orbit.misses[-1]
            msg += (f"; P(miss) {m.estimate:.3g}, {percent(m.confidence):.4g} % interval "
                    f"[{m.interval[0]:.3g}, {m.interval[1]:.3g}]")
        if not converged:
            msg = (f"not verified: after {len(self.calibration.points)} rounds the 6-DOF check's usage "
                   f"{100 * orbit.usage:.4g} % is not within [{100 * (1 - ACTIVE_RTOL):.4g} %, 100 %]: " + msg)
        sigma = dict(design.sigma)
        if math.isfinite(check.sigma):
            sigma["sixdof"] = check.sigma
        return orbit, msg, Status.OK if converged else Status.NOT_VERIFIED, sigma

    def _finish(self, answer: Round, converged: bool, margin: float | None) -> Design:
        spec, design = self.spec, answer.design
        tau = design.pointing_tolerance
        points = self.calibration.points
        if self.verify:
            orbit, msg, status, sigma = self._verified(answer, converged)
        else:
            orbit = OrbitCheck("not verified", math.nan, (), tau, (), (),
                               spec.probability if self.probabilistic else None,
                               spec.confidence if self.probabilistic else None)
            msg = (f"not verified on the 6-DOF (verify off): the pointing design at the equivalent "
                   f"tolerance {math.degrees(tau):.5g} deg of the undisturbed burnout state; " + design.message)
            status, sigma = design.status, dict(design.sigma)
        timings = DesignTimings(self.t_sur, self.t_setup, self.t_six, 0.0, _time.perf_counter() - self.start)
        native = dict(design.solver.native)
        if self.verify and self.checker.native:
            native["sixdof"] = self.checker.native
        solver = replace(design.solver, sixdof_burns=self.checker.burns, nlp_solves=len(points) or 1, native=native)
        statistics = design.statistics
        if self.probabilistic and self.verify:
            statistics = replace(statistics, monte_carlo=self.checker.result, samples=self.checker.samples,
                                 achieved_margin=margin, sample_sizes=tuple(self.checker.sizes))
            if margin is not None:
                msg += (f"; the confidence bound's margin costs {100 * margin:.2g} % of the "
                        + ("spin" if spec.find == "min_spin_rate" else "scale")
                        + f" (design.precision {100 * spec.precision:g} %)")
        return replace(design, status=status, message=msg, problem=self.problem, orbit=orbit, sigma=sigma,
                       warnings=[*design.warnings, *self.warnings], timings=timings, solver=solver,
                       iterations=len(points) or 1, statistics=statistics)


__all__ = ["ACTIVE_RTOL", "Calibrated", "Calibration", "OrbitSolver", "Round", "Unreachable"]
