"""The orbit design's flights: the first equivalent tolerance from tilted undisturbed burnout
states, and the two 6-DOF checks in orbit, the worst flight over the azimuths (``WorstFlights``)
and the Monte Carlo of the dispersions (``MonteCarloCheck``), each answering a ``FlightCheck``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..dispersions import MonteCarloSpec
from ..errors import SpinoptError
from ..models.orbit import ignition
from ..models.sixdof import sixdof_model
from ..options import SIXDOF_METHOD
from ..models.sixdof_fields import field_of, ignition_row
from ..montecarlo import FAILED, OK, REJECTED, ToleranceMiss, bound_order_statistic, monte_carlo, orbit_columns
from ..progress import phased
from ..vehicle import DISTURBANCE_NAMES, Disturbance, Disturbances
from .common_samples import MARGIN_STEP, grown_samples
from .requirements import RequirementCheck, usages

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


@dataclass(frozen=True)
class FlightCheck:
    """A 6-DOF check in orbit at a design: ``usage``, the largest (the worst flight's, or the
    order statistic of each flight's largest that bounds the quantile), ``checks`` a
    ``RequirementCheck`` per bound, and ``sigma`` [rad] (the worst flight's, or the Monte Carlo's
    bound of its percentile; NaN when it gave none). The worst case adds ``directions`` (by bound,
    where its worst flight's burnout velocity deviation points [deg]); the Monte Carlo the
    probability of missing each bound and the whole tolerance (``misses``) and the point estimate
    of the quantile of each flight's largest usage (``estimate``)."""

    usage: float
    checks: tuple[RequirementCheck, ...]
    sigma: float = math.nan
    directions: dict[str, float] = field(default_factory=dict)
    misses: tuple[ToleranceMiss, ...] = ()
    estimate: float = math.nan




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

    def __init__(self, problem, backend, reqs):
        traj = problem.trajectory
        self.reqs = reqs
        self.body = traj.body
        self.model = sixdof_model(problem.vehicle, field_of(traj), backend, SIXDOF_METHOD)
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

    def check(self, spin: float, x: np.ndarray, factors=None) -> FlightCheck:
        """The check at spin [rad/s] and magnitudes ``x`` (4,) [SI] (``factors``, the Monte Carlo
        check's, is not used)."""
        reqs = self.reqs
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
        checks = tuple(RequirementCheck(r, float(cols[r.quantity][best[j]]),
                                        float(uu[best[j], j]) if uu[best[j], j] < 1e300 else math.inf)
                       for j, r in enumerate(reqs))
        directions = {r.describe(): math.degrees(float(psi[best[j]]) % (2 * math.pi)) for j, r in enumerate(reqs)}
        return FlightCheck(max(c.usage for c in checks), checks, float(np.max(cols["sigma"])), directions)


class MonteCarloCheck:
    """``combine: probability`` on the 6-DOF in orbit: a Monte Carlo of the problem's dispersions
    (on the design's samples, ``monte_carlo.samples`` and ``seed``) at the answer; each sample's
    largest usage, a failed sample's inf, a rejected one's left out or inf (``monte_carlo.rejected``
    ``exceed``), and the order statistic of them that bounds the ``probability`` quantile at the
    ``confidence`` (``montecarlo.bound_order_statistic``). It is at most 1 exactly when
    the probability of meeting every bound is shown at the confidence."""

    method = "Monte Carlo"

    def __init__(self, problem, backend, reqs, samples: int, seed: int, progress=None):
        self.problem, self.reqs = problem, reqs
        self.backend, self.samples, self.seed = backend, samples, seed
        self.progress = progress
        self.burns = 0
        self.native = ""
        self.result = None
        self.rounds = 0
        self.sizes = [samples]

    def margin_cost(self, design, at: FlightCheck) -> float:
        """What the confidence bound's margin costs at ``design``, as a fraction of its spin (or
        scale), as ``design.probabilistic`` costs it: the bound's excess over the point estimate
        of the quantile (each flight's largest usage) over the estimate's change per unit relative
        change of the spin or scale, by one more 6-DOF Monte Carlo on the same samples
        ``MARGIN_STEP`` away (inf where flat); ``at`` is the check at ``design``."""
        factors = design.statistics.dispersion_factors if design.statistics is not None else None
        answer = self.result  # the answer's Monte Carlo stays the one reported
        if self.problem.design.find == "min_spin_rate":
            moved = self.check(design.spin_rate * (1 - MARGIN_STEP), None, factors)
        else:
            moved = self.check(design.spin_rate, None, {n: f * (1 + MARGIN_STEP) for n, f in (factors or {}).items()})
        self.result = answer
        slope = (moved.estimate - at.estimate) / MARGIN_STEP
        excess = at.usage - at.estimate
        if not (slope > 0 and math.isfinite(excess)):
            return math.inf
        return max(excess, 0.0) / slope

    def grow(self, cost: float, precision: float) -> bool:
        """More samples for a margin that costs ``cost`` (``common_samples.grown_samples``, the
        probabilistic design's rule); False at its ``MAX_DESIGN_SAMPLES``. Sample ``i`` is the same
        in any run of the seed."""
        n = grown_samples(self.samples, cost, precision)
        if n is None:
            return False
        self.samples = n
        self.sizes.append(n)
        return True

    def check(self, spin: float, x, factors: dict | None = None) -> FlightCheck:
        """The check at spin [rad/s], the budget's dispersion ``factors`` (name -> factor on its
        magnitude distribution) applied; ``x`` (the RMS magnitudes) is not used."""
        problem, reqs = self.problem, self.reqs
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
        return self._bound(result, u, tuple(checks), order.k)

    def _bound(self, result, u: np.ndarray, checks: tuple, k: int) -> FlightCheck:
        """The check from each kept sample's usages ``u`` (n, bounds) and the rank ``k`` that
        bounds the quantile."""
        spec = self.problem.design
        # the statement is about each flight meeting every bound: the order statistic of each
        # sample's largest usage (at least each bound's own, above)
        largest = np.max(u, axis=1)
        worst = float(np.partition(largest, k - 1)[k - 1])
        misses = tuple(result.orbit.tolerance) if result.orbit is not None else ()
        with np.errstate(invalid="ignore"):
            estimate = float(np.quantile(largest, spec.probability))
        bound = result.statistics.percentile_upper_bound if result.statistics is not None else None
        return FlightCheck(worst, checks, math.nan if bound is None else float(bound), misses=misses,
                           estimate=math.inf if math.isnan(estimate) else estimate)


__all__ = ["FlightCheck", "MonteCarloCheck", "WorstFlights", "first_tolerance", "tilted_states"]
