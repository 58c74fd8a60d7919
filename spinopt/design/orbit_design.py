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
4. **The 6-DOF check in orbit** at that answer (``WorstFlights``, ``MonteCarloCheck``): the
   largest usage, over the flights whose disturbances line up in each direction ``psi`` (the
   linear regime's worst case over the azimuths, the pointing design's azimuth search's start),
   or its order statistic that bounds the ``probability`` quantile at the ``confidence`` over the
   6-DOF Monte Carlo of the problem's dispersions (the vehicle, the spin and the impulse dispersed
   too: what spin cannot remove stays in).
5. **Calibration.** While that usage ``U`` breaks 1, or is below ``1 - ACTIVE_RTOL`` where the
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
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ProblemError, SpinoptError
from ..status import Status
from ..text import percent
from ..units import RPM
from ..vehicle import DISTURBANCE_NAMES, Disturbance, Disturbances
# design.precision, applied as the pointing design applies it (design.probabilistic)
from .probabilistic import (DEFAULT_DESIGN_SAMPLES, MARGIN_SHARE, MARGIN_STEP, MAX_DESIGN_SAMPLES,
                            SAMPLES_GROWTH, SAMPLES_SAFETY)
from .result import DesignTimings

# The accepted band of the 6-DOF check's usage where the design is active: [1 - ACTIVE_RTOL, 1];
# the calibration aims at its middle. Tighter than the pointing design's 0.005 on sigma
# (design.solver.ACTIVE_RTOL): the band is how far above the true minimum the answer may lie, and
# on the example, at a flat step of sigma's ripple, 0.5 % of the perigee's usage was 1.5 % of the
# spin; a round costs one surrogate solve and a few hundred burns
ACTIVE_RTOL = 0.002
AIM = 1.0 - 0.5 * ACTIVE_RTOL
# Directions around the burnout velocity of the first sweep, and the two refinements about each
# requirement's worst (each REFINE_POINTS over +-1 step of the sweep before): near its worst a
# usage is quadratic in psi, so the last step (0.6 deg) leaves it about 1e-5 of itself
SWEEP_POINTS = 48
REFINE_POINTS = 9
# The equivalent tolerance is searched from TAU_RANGE [rad]: past 0.3 rad (17 deg) the surrogates'
# small angles are gone
TAU_RANGE = (1e-9, 0.3)
# The secant's slope of log usage against log tau is kept in this range (the apsides at a
# horizontal injection: 2; the inclination, sigma: 1)
SLOPE_RANGE = (0.25, 4.0)
MAX_CALIBRATIONS = 6  # as design.solver.MAX_CORRECTIONS
# Rounds the calibration may take beyond max_corrections to find its bracket: the first estimate
# may be far (C3 and the semi-major axis do not move with the tilt alone; a factor MAX_STEP a round)
BRACKET_ROUNDS = 4
# The most tau changes in one round of the calibration (a factor either way)
MAX_STEP = 10.0


@dataclass(frozen=True)
class Requirement:
    """One bound of the design: ``quantity`` (a ``montecarlo.orbit.QUANTITIES`` name, or
    ``sigma``), ``rule`` (``min``, ``max``, ``max_deviation``), ``limit`` and the nominal vehicle's
    undisturbed value ``nominal`` [SI]."""

    quantity: str
    rule: str
    limit: float
    nominal: float

    @property
    def allowance(self) -> float:
        """How far the undisturbed orbit is inside the bound [SI] (<= 0: it misses already)."""
        if self.rule == "min":
            return self.nominal - self.limit
        if self.rule == "max":
            return self.limit - self.nominal
        return self.limit

    def usage(self, values) -> np.ndarray:
        """The usage of values [SI] (1 at the bound; inf where the value is undefined)."""
        v = np.asarray(values, dtype=float)
        with np.errstate(invalid="ignore"):
            if self.rule == "min":
                u = (self.nominal - v) / self.allowance
            elif self.rule == "max":
                u = (v - self.nominal) / self.allowance
            else:
                u = np.abs(self.deviation(v)) / self.allowance
        return np.where(np.isfinite(u), u, np.inf)

    def deviation(self, values) -> np.ndarray:
        """``values - nominal`` [SI]; for a RAAN or an argument of perigee across 0 deg, in
        (-pi, pi] (``OrbitQuantity.wrap``)."""
        from ..orbit_quantities import ORBIT_QUANTITIES

        d = np.asarray(values, dtype=float) - self.nominal
        return ORBIT_QUANTITIES[self.quantity].wrap(d) if self.quantity in ORBIT_QUANTITIES else d

    def describe(self) -> str:
        unit, factor = _shown(self.quantity)
        return f"{self.quantity} {self.rule} {self.limit * factor:.6g} {unit}".rstrip()

    def to_dict(self) -> dict:
        unit, factor = _shown(self.quantity)
        return {"quantity": self.quantity, "rule": self.rule, "unit": unit,
                "limit": self.limit * factor, "undisturbed": self.nominal * factor}


def _shown(quantity: str) -> tuple[str, float]:
    from ..orbit_quantities import ORBIT_QUANTITIES

    if quantity == "sigma":
        return "deg", 180.0 / math.pi
    return ORBIT_QUANTITIES[quantity].display_unit, ORBIT_QUANTITIES[quantity].factor


def requirements(problem, undisturbed) -> list[Requirement]:
    """The design's bounds as ``Requirement`` s, from the nominal vehicle's ``undisturbed``
    ``OrbitalElements``; the pointing tolerance last when given."""
    spec = problem.design
    out = []
    tolerance = spec.orbit_tolerance
    for name, b in (tolerance.bounds.items() if tolerance is not None else ()):
        nominal = getattr(undisturbed, name)
        for rule, value in (("min", b.minimum), ("max", b.maximum), ("max_deviation", b.max_deviation)):
            if value is not None:
                out.append(Requirement(name, rule, float(value), math.nan if nominal is None else float(nominal)))
    if spec.pointing_tolerance is not None:
        out.append(Requirement("sigma", "max", float(spec.pointing_tolerance), 0.0))
    return out


def usages(reqs: list[Requirement], columns: dict) -> np.ndarray:
    """(n, len(reqs)) usages of flights whose orbit ``columns`` (``montecarlo.orbit.orbit_columns``)
    and ``sigma`` are given."""
    return np.stack([r.usage(columns[r.quantity]) for r in reqs], axis=1)


@dataclass(frozen=True)
class RequirementCheck:
    """A requirement at the design on the 6-DOF: the value that decides it (the worst flight's, or
    the order statistic that bounds the quantile of the usage, as a value) [SI], and the usage."""

    requirement: Requirement
    value: float
    usage: float

    def to_dict(self) -> dict:
        unit, factor = _shown(self.requirement.quantity)
        return {**self.requirement.to_dict(), "value": None if not math.isfinite(self.value) else self.value * factor,
                "usage": None if not math.isfinite(self.usage) else self.usage}


@dataclass(frozen=True)
class OrbitCheck:
    """What an orbit-tolerance design met on the 6-DOF in its orbit.

    ``method``: ``"worst flight"`` (the worst case over the directions of lined-up disturbances)
    or ``"Monte Carlo"`` (the order statistic of the usage that bounds its ``probability``
    quantile at ``confidence``); ``usage``: the largest (<= 1 when met); ``checks`` a
    ``RequirementCheck`` per bound; ``equivalent_pointing_tolerance`` [rad]: the sigma the pointing
    design held; ``calibration``: the (tau [rad], usage) of each round; ``misses``: with the Monte
    Carlo, the probability of missing each bound and the whole tolerance
    (``montecarlo.orbit.ToleranceMiss``)."""

    method: str
    usage: float
    checks: tuple[RequirementCheck, ...]
    equivalent_pointing_tolerance: float
    calibration: tuple[tuple[float, float], ...] = ()
    misses: tuple = ()
    probability: float | None = None
    confidence: float | None = None
    # by bound, the direction its worst flight's burnout velocity deviation points [deg], in the
    # ignition body axes as the disturbance azimuths: from +y (right of the flight direction)
    # toward +z (local down at ignition); worst case only
    directions: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        out = {"method": self.method, "usage": None if not math.isfinite(self.usage) else self.usage,
               "equivalent_pointing_tolerance_deg": math.degrees(self.equivalent_pointing_tolerance),
               "requirements": [c.to_dict() for c in self.checks],
               "calibration": [{"pointing_tolerance_deg": math.degrees(t),
                                "usage": None if not math.isfinite(u) else u} for t, u in self.calibration]}
        if self.directions:
            out["worst_direction_deg"] = dict(self.directions)
        if self.probability is not None:
            out.update(probability_percent=percent(self.probability), confidence_percent=percent(self.confidence))
        if self.misses:
            out["misses"] = {"quantities": {m.quantity: m.to_dict() for m in self.misses[:-1]},
                             **self.misses[-1].to_dict()}
        return out

    def rows(self) -> list[tuple[str, str]]:
        """The command line's lines: each bound, its deciding value and usage."""
        if self.method == "worst flight":
            what = "on the 6-DOF in orbit, the worst flight over the azimuths"
        elif self.method == "Monte Carlo":
            what = (f"on the 6-DOF Monte Carlo in orbit, {percent(self.probability):.4g} % of flights at "
                    f"{percent(self.confidence):.4g} % confidence")
        else:
            what = self.method
        if math.isfinite(self.equivalent_pointing_tolerance):
            what += f"; equivalent pointing tolerance {math.degrees(self.equivalent_pointing_tolerance):.6g} deg"
        rows = [("orbit tolerance", what)]
        for c in self.checks:
            rows.append((f"  {c.requirement.describe()}", f"{_value(c)} (usage {c.usage:.4g}"
                         + (", its own bound)" if self.method == "Monte Carlo" else ")")))
        if self.method == "Monte Carlo" and math.isfinite(self.usage):
            rows.append(("  every bound at once", f"usage {self.usage:.4g} (the bound of each flight's largest)"))
        if self.misses:
            m = self.misses[-1]
            rows.append(("  P(miss tolerance)", f"{m.estimate:.4g} ({m.misses} of {m.n}), "
                                                f"{percent(m.confidence):.4g} % interval [{m.interval[0]:.3g}, "
                                                f"{m.interval[1]:.3g}]"))
        return rows


# ----------------------------------------------------------------------------------------------
# The first equivalent tolerance: tilted undisturbed burnout states


def tilted_states(state, tau: float, psi: np.ndarray) -> np.ndarray:
    """(k, 6) the burnout ``state`` (6,) with its velocity tilted by ``tau`` [rad] toward each
    direction ``psi`` [rad] around it (0: in the orbit plane, away from the centre's side; pi/2:
    along the orbit normal), its speed kept."""
    r, v = np.asarray(state[:3], float), np.asarray(state[3:6], float)
    speed = np.linalg.norm(v)
    vhat = v / speed
    normal = np.cross(r, v)
    normal /= np.linalg.norm(normal)
    up = np.cross(vhat, normal)  # in the plane, across v, on the side away from the centre
    psi = np.asarray(psi, float)[:, None]
    across = np.cos(psi) * up + np.sin(psi) * normal
    vel = speed * (math.cos(tau) * vhat + math.sin(tau) * across)
    return np.hstack([np.repeat(r[None], len(psi), axis=0), vel])


def _flight_columns(states, reference, body: str, sigma) -> dict:
    from ..montecarlo.orbit import orbit_columns

    cols = orbit_columns(states, np.repeat(np.asarray(reference, float)[None], len(states), axis=0), body)
    cols["sigma"] = np.asarray(sigma, dtype=float)
    return cols


def first_tolerance(reqs, reference, body: str) -> tuple[float, float]:
    """``(tau, slope)``: the tilt whose worst direction uses the requirements up to 1 (the
    pointing tolerance's usage is tau over it), and the slope of log usage against log tau there."""
    psi = np.linspace(0.0, 2.0 * math.pi, 4 * SWEEP_POINTS, endpoint=False)

    def usage(tau):
        cols = _flight_columns(tilted_states(reference, tau, psi), reference, body, np.full(len(psi), tau))
        return float(np.max(usages(reqs, cols)))
    lo, hi = TAU_RANGE
    if usage(hi) <= 1.0:
        tau = hi
    else:
        a, b = math.log(lo), math.log(hi)
        for _ in range(60):
            mid = 0.5 * (a + b)
            a, b = (mid, b) if usage(math.exp(mid)) <= 1.0 else (a, mid)
        tau = math.exp(a)
    u0, u1 = usage(tau), usage(tau * 1.01)
    slope = math.log(u1 / u0) / math.log(1.01) if u0 > 1e-6 and u1 > 1e-6 else math.nan
    if not (math.isfinite(slope) and slope >= SLOPE_RANGE[0]):
        # the tilt alone does not move it (C3, the semi-major axis: the speed is kept): what does
        # is the speed the coning loses, of second order in sigma
        slope = 2.0
    return tau, float(np.clip(slope, *SLOPE_RANGE))


# ----------------------------------------------------------------------------------------------
# The 6-DOF checks


class WorstFlights:
    """The worst case over the azimuths on the 6-DOF in orbit: each disturbance alone at azimuth 0
    gives the direction of its burnout velocity deviation; the flights whose disturbances line
    up (azimuths turned so that every deviation points along ``psi``), swept over ``psi`` and
    refined about each requirement's worst, give the largest usage of each."""

    method = "worst flight"

    def __init__(self, problem, backend):
        from ..models.orbit import ignition
        from ..models.sixdof_orbit import field_of, ignition_row, orbit_sixdof_model

        traj = problem.trajectory
        self.body = traj.body
        self.model = orbit_sixdof_model(problem.vehicle, field_of(traj), backend)
        self.row = ignition_row(traj)
        self.axes = ignition(traj).attitude_matrix  # ignition body -> inertial
        self.burns = 0
        self.native = self.model.native  # "compiled" or "virtual machine (why)"

    def _fly(self, spin: float, magnitudes: np.ndarray, azimuths: np.ndarray):
        """Burnout states (k, 6), sigma (k,) and the undisturbed burnout state (6,) of flights
        with rows of ``magnitudes`` and ``azimuths`` (k, 4) [SI, rad], in one batch."""
        rows = np.array([Disturbances(**{n: Disturbance(float(m[i]), float(az[i]))
                                         for i, n in enumerate(DISTURBANCE_NAMES)}).params(spin)
                         for m, az in zip(magnitudes, azimuths)])
        out = self.model.batch(rows, ignition=self.row, bucket=False)
        self.burns += len(rows)
        return out.xf[:, :6], out.sigma, out.reference[0]

    def check(self, spin: float, x: np.ndarray, reqs, problem=None, factors=None) -> tuple[float, list, dict]:
        """``(usage, checks, info)`` at spin [rad/s] and magnitudes ``x`` (4,) [SI] (``problem``
        and ``factors``, the Monte Carlo check's, are not used)."""
        x = np.asarray(x, dtype=float)
        active = np.flatnonzero(x > 0)
        phase = np.zeros(len(DISTURBANCE_NAMES))
        if len(active):  # each alone at azimuth 0: where its deviation points
            alone = np.zeros((len(active), len(DISTURBANCE_NAMES)))
            alone[np.arange(len(active)), active] = x[active]
            states, _, ref = self._fly(spin, alone, np.zeros_like(alone))
            local = (states[:, 3:6] - ref[3:6]) @ self.axes  # in the ignition body axes
            phase[active] = np.angle(local[:, 1] + 1j * local[:, 2])
        psis, values, flown = [], [], []

        def fly(psi):  # the lined-up flights pointing along psi
            states, sigma, ref = self._fly(spin, np.repeat(x[None], len(psi), axis=0),
                                           psi[:, None] - phase[None, :])
            cols = _flight_columns(states, ref, self.body, sigma)
            psis.append(psi)
            values.append(np.where(np.isfinite(u := usages(reqs, cols)), u, 1e300))
            flown.append(cols)
        step = 2.0 * math.pi / SWEEP_POINTS
        fly(np.arange(SWEEP_POINTS) * step)
        for width in (step, 2.0 * step / (REFINE_POINTS - 1)):
            centres = np.concatenate(psis)[np.argmax(np.vstack(values), axis=0)]
            fly(np.concatenate([c + np.linspace(-width, width, REFINE_POINTS) for c in np.unique(centres)]))
        psi, uu = np.concatenate(psis), np.vstack(values)
        cols = {k: np.concatenate([c[k] for c in flown]) for k in flown[0]}
        best = np.argmax(uu, axis=0)
        checks = [RequirementCheck(r, float(cols[r.quantity][best[j]]),
                                   float(uu[best[j], j]) if uu[best[j], j] < 1e300 else math.inf)
                  for j, r in enumerate(reqs)]
        info = {"sigma": float(np.max(cols["sigma"])),
                "worst_direction_deg": {r.describe(): math.degrees(float(psi[best[j]]) % (2 * math.pi))
                                        for j, r in enumerate(reqs)}}
        info["usage"] = max(c.usage for c in checks)
        return info["usage"], checks, info


class MonteCarloCheck:
    """``combine: probability`` on the 6-DOF in orbit: a Monte Carlo of the problem's dispersions
    (on the design's samples, ``monte_carlo.samples`` and ``seed``) at the answer; each sample's
    largest usage, a failed sample's inf, a rejected one's left out or inf (``monte_carlo.rejected``
    ``exceed``), and the order statistic of them that bounds the ``probability`` quantile at the
    ``confidence`` (``montecarlo.statistics.bound_order_statistic``). It is at most 1 exactly when
    the probability of meeting every bound is shown at the confidence."""

    method = "Monte Carlo"

    def __init__(self, problem, backend, samples: int, seed: int, progress=None):
        self.backend, self.samples, self.seed = backend, samples, seed
        self.progress = progress
        self.burns = 0
        self.native = ""
        self.result = None
        self.rounds = 0
        self.sizes = [samples]

    def margin_cost(self, design, reqs, problem, info) -> float:
        """What the confidence bound's margin costs at ``design``, as a fraction of its spin (or
        scale), as ``design.probabilistic`` costs it: the bound's excess over the point estimate
        of the quantile (each flight's largest usage) over the estimate's change per unit relative
        change of the spin or scale, by one more 6-DOF Monte Carlo on the same samples
        ``MARGIN_STEP`` away (inf where flat)."""
        spec = problem.design
        factors = getattr(design, "dispersion_factors", None)
        answer = self.result  # the answer's Monte Carlo stays the one reported
        if spec.find == "min_spin_rate":
            _, _, moved = self.check(design.spin_rate * (1 - MARGIN_STEP), None, reqs, problem, factors)
        else:
            bigger = {n: f * (1 + MARGIN_STEP) for n, f in (factors or {}).items()}
            _, _, moved = self.check(design.spin_rate, None, reqs, problem, bigger)
        self.result = answer
        slope = (moved["estimate"] - info["estimate"]) / MARGIN_STEP
        excess = info["usage"] - info["estimate"]
        if not (slope > 0 and math.isfinite(excess)):
            return math.inf
        return max(excess, 0.0) / slope

    def grow(self, cost: float, precision: float) -> bool:
        """More samples for a margin that costs ``cost`` (``design.probabilistic``'s rule); False
        at its ``MAX_DESIGN_SAMPLES``. Sample ``i`` is the same in any run of the seed."""
        if self.samples >= MAX_DESIGN_SAMPLES:
            return False
        lo, hi = SAMPLES_GROWTH
        wanted = MARGIN_SHARE * precision
        factor = min(hi, max(lo, SAMPLES_SAFETY * (cost / wanted) ** 2)) if math.isfinite(cost) else hi
        self.samples = min(MAX_DESIGN_SAMPLES, math.ceil(self.samples * factor))
        self.sizes.append(self.samples)
        return True

    def check(self, spin: float, x, reqs, problem, factors: dict | None = None) -> tuple[float, list, dict]:
        """``(usage, checks, info)`` at spin [rad/s], the budget's dispersion ``factors`` (name ->
        factor on its magnitude distribution) applied; ``x`` (the RMS magnitudes) is not used."""
        from ..dispersions import MonteCarloSpec
        from ..montecarlo import FAILED, OK, REJECTED, monte_carlo
        from ..montecarlo.statistics import bound_order_statistic
        from ..progress import phased

        spec = problem.design
        mc = problem.monte_carlo or MonteCarloSpec()
        checked = replace(problem, monte_carlo=replace(mc, orbit_tolerance=spec.orbit_tolerance))
        if factors:
            checked = replace(checked, dispersions=problem.dispersions.scaled(factors))
        result = monte_carlo(checked, samples=self.samples, seed=self.seed, model="sixdof",
                             probability=spec.probability, confidence=spec.confidence, spin_rate=spin,
                             sensitivity=False, control_variate=False, backend=self.backend,
                             progress=phased(self.progress, f"6-DOF Monte Carlo check in orbit {self.rounds + 1}"))
        self.rounds += 1
        self.result = result
        self.burns += result.info.sixdof_samples
        if result.info.native:
            self.native = result.info.native
        c = result.columns
        status = c["status"]
        u = usages(reqs, c)
        u[status == FAILED] = np.inf
        keep = (status == OK) | (status == FAILED)
        if mc.rejected == "exceed":
            u[status == REJECTED] = np.inf
            keep |= status == REJECTED
        u, cols = u[keep], {k: np.asarray(v)[keep] for k, v in c.items() if np.ndim(v) == 1 and len(v) == len(status)}
        order = bound_order_statistic(len(u), spec.probability, spec.confidence)
        if order.k is None:
            raise SpinoptError(f"{order.message}; raise monte_carlo.samples to at least {order.samples_needed}",
                               path=problem.path or "problem", argument="monte_carlo.samples")
        checks = []
        for j, r in enumerate(reqs):
            k = np.argpartition(u[:, j], order.k - 1)[order.k - 1]
            checks.append(RequirementCheck(r, float(cols[r.quantity][k]), float(u[k, j])))
        # the statement is about each flight meeting every bound: the order statistic of each
        # sample's largest usage (at least each bound's own, above)
        largest = np.max(u, axis=1)
        worst = float(np.partition(largest, order.k - 1)[order.k - 1])
        misses = result.orbit.tolerance if result.orbit is not None else ()
        with np.errstate(invalid="ignore"):
            estimate = float(np.quantile(largest, spec.probability))
        return worst, checks, {"usage": worst, "misses": misses,
                               "estimate": math.inf if math.isnan(estimate) else estimate,
                               "sigma": result.statistics.percentile_upper_bound
                               if result.statistics is not None else math.nan}


# ----------------------------------------------------------------------------------------------
# The loop


def _flat(problem, tau: float):
    """The pointing design's problem: flat space (the surrogates'), tolerance ``tau``."""
    spec = replace(problem.design, pointing_tolerance=float(tau), orbit_tolerance=None)
    return replace(problem, trajectory=None, design=spec)


def _pointing_designs(problem, tau, surrogate, backend):
    """``design_at(tau)``: the pointing design of the flat problem at any tolerance, one gain
    model (or one set of common samples) for all (``solver.pointing_designs``,
    ``probabilistic.probabilistic_designs``)."""
    from .probabilistic import probabilistic_designs
    from .solver import pointing_designs

    flat = _flat(problem, tau)
    if problem.design.combine == "probability":
        return probabilistic_designs(flat, backend)
    return pointing_designs(flat, surrogate, backend)


def _next_tau(points: list[tuple[float, float]], slope: float, good: float | None, bad: float | None) -> float:
    """The next tolerance: the secant of log usage against log tau through the last two points
    (the first with ``slope``), aimed at ``AIM``, kept strictly inside the bracket [good, bad]."""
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
    return float(new)


def solve_orbit_design(problem, *, verify: bool | None = None, surrogate: str | None = None,
                       max_corrections: int = MAX_CALIBRATIONS, backend=None, progress=None):
    """Solve ``problem.design`` (``min_spin_rate`` or ``budget``) on a problem with a trajectory, to
    its ``orbit_tolerance`` and/or ``pointing_tolerance``, flown in its orbit (module notes).

    Returns the pointing design (``Design``, ``design.probabilistic.ProbabilisticDesign``) at the
    equivalent tolerance, with ``orbit`` (``OrbitCheck``: what the 6-DOF met), the original
    problem, and the status of the whole: ``ok`` (met on the 6-DOF, active within
    ``ACTIVE_RTOL`` where the design is active), ``infeasible`` (the undisturbed orbit misses a
    bound, or no spin in the range or no budget meets it), ``not_verified`` (the calibration did not
    converge in ``max_corrections`` rounds, plus ``BRACKET_ROUNDS`` to find its bracket))."""
    from ..backend import resolve
    from ..models.injection import undisturbed_state
    from ..models.orbit import orbital_elements
    from ..progress import adapt

    start = _time.perf_counter()
    spec = problem.design
    verify = spec.verify if verify is None else bool(verify)
    backend = resolve(backend, where="solve")
    if spec.find == "spin_and_budget":
        raise ProblemError("find: spin_and_budget does not fly the burn in its orbit: it trades the spin "
                           "against the budget on sigma alone; use find: min_spin_rate or budget, or "
                           "remove the trajectory section for the flat-space design",
                           path=problem.path or "problem", key="design.find")
    body = problem.trajectory.body
    reference = undisturbed_state(problem, backend)
    undisturbed = orbital_elements(reference[:3], reference[3:6], body)
    reqs = requirements(problem, undisturbed)
    missed = [r for r in reqs if not r.allowance > 0]
    if missed:
        unit = {r.describe(): _shown(r.quantity) for r in missed}
        parts = []
        for r in missed:
            u, f = unit[r.describe()]
            now = "undefined" if not math.isfinite(r.nominal) else f"{r.nominal * f:.6g} {u}".rstrip()
            parts.append(f"{r.describe()} (the undisturbed orbit's: {now})")
        from .result import Design

        msg = ("infeasible: the undisturbed burn misses the orbit tolerance already, at any spin: "
               + "; ".join(parts) + ". Aim the stage first (design: {find: aim}), change the ignition "
               "state, or loosen the bound (design.orbit_tolerance)")
        x = {n: getattr(problem.disturbances, n).value for n in DISTURBANCE_NAMES}
        return Design(status=Status.INFEASIBLE, message=msg, find=spec.find, combine=spec.combine,
                      surrogate=surrogate or spec.surrogate, pointing_tolerance=math.nan, spin_rate=None,
                      budget=x, warnings=list(problem.warnings), problem=problem,
                      orbit=OrbitCheck("undisturbed orbit", math.inf, (), math.nan),
                      timings=DesignTimings(total_seconds=_time.perf_counter() - start))
    tick = adapt(progress) or (lambda *_: None)
    tau, slope = first_tolerance(reqs, reference, body)
    mc = problem.monte_carlo
    if spec.combine == "probability":
        samples = mc.samples if mc is not None else DEFAULT_DESIGN_SAMPLES
        seed = mc.seed if mc is not None else 0
        checker = MonteCarloCheck(problem, backend, samples, seed, progress)
    else:
        checker = WorstFlights(problem, backend)
    points: list[tuple[float, float]] = []
    design = checks = info = None
    converged = not verify
    t_sur = t_six = 0.0
    last_ok, retried = None, False
    t0 = _time.perf_counter()
    design_at = _pointing_designs(problem, tau, surrogate, backend)
    t_setup = _time.perf_counter() - t0
    margin = None
    while True:  # the calibration on one sample size (the worst case: once)
        good = bad = None
        converged = not verify
        rounds = max_corrections + 1 + BRACKET_ROUNDS
        for it in range(rounds):
            tick(it, rounds, "pointing design and 6-DOF check in orbit")
            t0 = _time.perf_counter()
            design = design_at(tau, report=False)
            t_sur += _time.perf_counter() - t0
            if design.status is Status.INFEASIBLE:  # tau tighter than the surrogate reaches
                top = None
                if verify and spec.find == "min_spin_rate":  # the top of the range on the 6-DOF: the
                    # first tolerance leaves out the position deviation and may be tighter than needed
                    x = np.array([getattr(problem.disturbances, n).value for n in DISTURBANCE_NAMES])
                    top, _, _ = checker.check(spec.spin_rate_range[1], x, reqs, problem)
                    if top <= 1.0 and not retried:  # it is met there: loosen tau toward it, once
                        retried = True
                        raised = tau * (AIM / top) ** (1.0 / slope) if top > 0 else 2.0 * tau
                        tau = min(raised, math.sqrt(tau * bad)) if bad is not None else raised
                        continue
                return _infeasible(problem, design, reqs, checker, tau, points, start, verify, top)
            if not verify:
                break
            t0 = _time.perf_counter()
            x = np.array([design.budget[n] for n in DISTURBANCE_NAMES])
            usage, checks, info = checker.check(design.spin_rate, x, reqs, problem,
                                                getattr(design, "dispersion_factors", None))
            t_six += _time.perf_counter() - t0
            points.append((tau, usage))
            if usage <= 1.0:
                good, last_ok = tau, (design, checks, info, usage)
                if not design.active or usage >= 1.0 - ACTIVE_RTOL:
                    converged = True
                    break
            else:
                bad = tau
            tau = _next_tau(points, slope, good, bad)
        if not (isinstance(checker, MonteCarloCheck) and converged and design.active):
            break
        t0 = _time.perf_counter()
        margin = checker.margin_cost(design, reqs, problem, info)
        t_six += _time.perf_counter() - t0
        if margin <= MARGIN_SHARE * spec.precision:
            break
        if not checker.grow(margin, spec.precision):
            design.warnings.append(
                f"the confidence bound's margin costs {100 * margin:.3g} % of the answer, more than half "
                f"the {100 * spec.precision:g} % of design.precision, at the {checker.samples} samples a "
                "design may take: the answer is conservative by about that much")
            break
        last_ok = None
    if verify and not converged and last_ok is not None:  # report the last design that met it
        design, checks, info, _ = last_ok
    if spec.combine == "probability":  # its report (validity share, scan) once, at the answer
        t0 = _time.perf_counter()
        design = replace(design_at(design.pointing_tolerance), solver=design.solver)
        t_sur += _time.perf_counter() - t0
    return _finish(problem, design, reqs, checker, checks, info, points, converged, verify, start,
                   (t_setup, t_sur, t_six), margin)


def _orbit_check(checker, reqs, checks, info, points, spec) -> OrbitCheck:
    tau = points[-1][0] if points else math.nan
    usage = (info or {}).get("usage", max((c.usage for c in checks or ()), default=math.nan))
    prob = spec.probability if spec.combine == "probability" else None
    conf = spec.confidence if spec.combine == "probability" else None
    return OrbitCheck(checker.method, usage, tuple(checks or ()), tau, tuple(points),
                      tuple((info or {}).get("misses", ())), prob, conf, dict((info or {}).get("worst_direction_deg", {})))


def _finish(problem, design, reqs, checker, checks, info, points, converged, verify, start, seconds,
            margin=None):
    spec = problem.design
    t_setup, t_sur, t_six = seconds
    tau = design.pointing_tolerance
    if verify:
        orbit = replace(_orbit_check(checker, reqs, checks, info, points, spec), equivalent_pointing_tolerance=tau)
        where = ("its worst flight over the azimuths" if checker.method == "worst flight" else
                 f"the bound of {percent(spec.probability):.4g} % of flights at {percent(spec.confidence):.4g} % "
                 f"confidence ({checker.samples} samples)")
        head = (f"minimum spin {design.spin_rate / RPM:.5g} rpm" if spec.find == "min_spin_rate" else
                f"the budget at {problem.spin_rate / RPM:.5g} rpm")
        each = "; ".join(f"{c.requirement.describe()} {100 * c.usage:.4g} % ({_value(c)})" for c in checks)
        msg = (f"{head}: on the 6-DOF in orbit {where} uses {100 * orbit.usage:.4g} % of the tolerance "
               f"({each}); equivalent pointing tolerance {math.degrees(tau):.5g} deg")
        if spec.combine == "probability" and orbit.misses:
            m = orbit.misses[-1]
            msg += (f"; P(miss) {m.estimate:.3g}, {percent(m.confidence):.4g} % interval "
                    f"[{m.interval[0]:.3g}, {m.interval[1]:.3g}]")
        if not converged:
            msg = (f"not verified: after {len(points)} rounds the 6-DOF check's usage "
                   f"{100 * orbit.usage:.4g} % is not within [{100 * (1 - ACTIVE_RTOL):.4g} %, 100 %]: " + msg)
        status = Status.OK if converged else Status.NOT_VERIFIED
        sigma = dict(design.sigma)
        if info and math.isfinite(info.get("sigma", math.nan)):
            sigma["sixdof"] = float(info["sigma"])
    else:
        orbit = OrbitCheck("not verified", math.nan, (), tau, (), (),
                           spec.probability if spec.combine == "probability" else None,
                           spec.confidence if spec.combine == "probability" else None)
        msg = (f"not verified on the 6-DOF (verify off): the pointing design at the equivalent "
               f"tolerance {math.degrees(tau):.5g} deg of the undisturbed burnout state; " + design.message)
        status, sigma = design.status, dict(design.sigma)
    warnings = [w for w in design.warnings]
    timings = DesignTimings(t_sur, t_setup, t_six, 0.0, _time.perf_counter() - start)
    native = dict(design.solver.native)
    if verify and checker.native:
        native["sixdof"] = checker.native
    solver = replace(design.solver, sixdof_burns=checker.burns, nlp_solves=len(points) or 1, native=native)
    extra = {}
    if spec.combine == "probability" and verify:
        extra = {"monte_carlo": checker.result, "samples": checker.samples, "achieved_margin": margin,
                 "sample_sizes": tuple(checker.sizes)}
        if margin is not None:
            msg += (f"; the confidence bound's margin costs {100 * margin:.2g} % of the "
                    + ("spin" if spec.find == "min_spin_rate" else "scale")
                    + f" (design.precision {100 * spec.precision:g} %)")
    return replace(design, status=status, message=msg, problem=problem, orbit=orbit, sigma=sigma,
                   warnings=warnings, timings=timings, solver=solver, iterations=len(points) or 1, **extra)


def _value(check: RequirementCheck) -> str:
    """The deciding value with its unit, and its deviation for a ``max_deviation``."""
    r = check.requirement
    unit, factor = _shown(r.quantity)
    if not math.isfinite(check.value):
        return "undefined"
    text = f"{check.value * factor:.6g} {unit}".rstrip()
    if r.rule == "max_deviation":
        text += f", deviation {float(r.deviation(check.value)) * factor:+.4g} {unit}".rstrip()
    return text


def _infeasible(problem, design, reqs, checker, tau, points, start, verify, top=None):
    spec = problem.design
    what = ("no spin up to the top of design.spin_rate_range" if spec.find == "min_spin_rate"
            else "no budget within its bounds")
    where = (f"; at {spec.spin_rate_range[1] / RPM:.5g} rpm the 6-DOF in orbit uses {100 * top:.4g} % of it"
             if top is not None else " (on the 6-DOF in orbit)" if points else
             " (the first estimate, from the undisturbed burnout)")
    msg = (f"infeasible: {what} meets the orbit tolerance: it needs sigma within {math.degrees(tau):.4g} deg"
           + where
           + f"; the pointing design says: {design.message}")
    orbit = OrbitCheck(checker.method if verify else "not verified", math.nan, (), tau, tuple(points))
    timings = DesignTimings(0.0, 0.0, 0.0, 0.0, _time.perf_counter() - start)
    return replace(design, status=Status.INFEASIBLE, message=msg, problem=problem, orbit=orbit, timings=timings,
                   warnings=list(design.warnings))


__all__ = ["OrbitCheck", "Requirement", "RequirementCheck", "solve_orbit_design"]
