"""The orbit at burnout of every Monte Carlo sample of a problem with a ``trajectory`` section
(issue 18): its columns, their statistics and the probability of missing an orbit tolerance.

Each sample's burn is flown in its orbit by the 6-DOF in the field of its body (``models.sixdof``, ``models.sixdof_fields``); its
burnout state (r, v) gives the osculating orbit (``models.orbit.orbital_elements``, the function
``simulate`` uses) and its undisturbed burnout state, the undisturbed burn of the same ignition
state, attitude and vehicle scales, the undisturbed orbit the deviations are taken from. The
columns (``QUANTITIES``, SI: m, rad, m^2/s^2; what each quantity is, ``spinopt.orbit_quantities``)
are NaN where the orbit lacks the quantity (an escape orbit has no apogee; a circular one no
argument of perigee, an equatorial one no RAAN and no argument of perigee) and for a sample that
was rejected or failed.

The statistics (``orbit_statistics``) are over the ok samples: the mean and standard deviation
of the quantities defined, and the two-sided percentile interval ``(1 - p)/2``, ``(1 + p)/2``
of the run's probability ``p``, each end with its distribution-free bound by exact binomial order
statistics at the run's confidence (``statistics.bound_order_statistic``): the lower
percentile's lower bound, the upper percentile's upper bound. A failed sample counts below every
sample at the lower end and above every sample at the upper end (its orbit is unknown: the
bounds stay conservative); an escape orbit's apogee counts as above every bound apogee. The
angles of orientation (RAAN, argument of perigee), wrapped to [0, 360 deg) in the columns, enter
the statistics as the undisturbed value plus the deviation (wrapped to (-180, 180] deg), so that a
dispersion across 0 deg is not torn apart.

A ``monte_carlo.orbit_tolerance`` (``trajectory_spec.OrbitTolerance``) bounds where the payload
ends up: its ``max_deviation`` is from the nominal vehicle's undisturbed orbit (the target the
ignition state was chosen for), not from each sample's own undisturbed burn, whose vehicle is
dispersed too (the ``_deviation`` columns, sigma's reference, are from the latter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..orbit_quantities import ORBIT_QUANTITIES, full_turn
from ..text import percent, percent_text
from .sampling import FAILED, OK, REJECTED
from .statistics import bound_order_statistic, exceedance_probability

# The orbit quantities of a run, in the order of its columns and statistics (name ->
# orbit_quantities.OrbitQuantity); an orbit tolerance may bound each of them (trajectory_spec)
QUANTITIES = {name: ORBIT_QUANTITIES[name] for name in (
    "perigee_altitude", "apogee_altitude", "inclination", "eccentricity", "semi_major_axis", "raan",
    "argument_of_perigee", "flight_path_angle", "c3")}
DEVIATION = "_deviation"  # the column of a quantity's deviation from the undisturbed orbit


def json_key(name: str) -> str:
    """The --json key of a quantity: its name and the unit (``perigee_altitude_km``)."""
    return QUANTITIES[name].json_key


def column_units() -> dict[str, str]:
    """The orbit columns a trajectory run adds to the store, with their units."""
    out = {}
    for name, q in QUANTITIES.items():
        out[name] = q.si_unit + " (NaN: rejected, failed, or the orbit lacks it, e.g. no apogee on escape)"
        out[name + DEVIATION] = q.si_unit + " (from the undisturbed orbit of the same ignition; angles in (-pi, pi])"
    return out


def orbit_columns(states: np.ndarray, references: np.ndarray, body: str) -> dict[str, np.ndarray]:
    """The orbit columns of burnout states (n, 6) [m, m/s, inertial] against each sample's
    undisturbed burnout state (n, 6): NaN where a state is not finite or the orbit lacks the
    quantity. ``models.orbit.orbital_elements`` and ``OrbitalElements.deviation_from`` over whole
    columns: the same formulas (``orbit._element_expressions``) and the same rules for what is
    undefined (its tolerances: escape and parabolic orbits, circular, equatorial, rectilinear)."""
    states, references = np.asarray(states, dtype=float), np.asarray(references, dtype=float)
    elements, undisturbed = _elements(states, body), _elements(references, body)
    out = {}
    for name, q in QUANTITIES.items():
        value, ref = elements[name], undisturbed[name]
        out[name] = value
        out[name + DEVIATION] = q.wrap(value - ref)
    return out


def _elements(states: np.ndarray, body: str) -> dict[str, np.ndarray]:
    """The ``QUANTITIES`` of states (n, 6) as ``orbital_elements`` gives them, NaN for its None
    (and for a state it refuses: not finite, at the centre, rectilinear)."""
    from ..models import orbit as _orbit

    b = _orbit.resolve_body(body)
    n = len(states)
    good = np.all(np.isfinite(states), axis=1)
    r, v = states[good, :3].T, states[good, 3:6].T
    with np.errstate(divide="ignore", invalid="ignore"):
        s = _orbit._element_expressions(r, v, b.mu, b.equatorial_radius)
        rn = np.sqrt(np.sum(r * r, axis=0))
        vn = np.sqrt(np.sum(v * v, axis=0))
    e, i, h = s["eccentricity"], s["inclination_rad"], s["angular_momentum_m2_s"]
    valid = (rn > 0.0) & (h > _orbit.RECTILINEAR_TOL * rn * vn)
    parabolic = np.abs(1.0 - e) < _orbit.PARABOLIC_TOL
    bound = ~parabolic & ~(s["c3_m2_s2"] > 0.0)
    circular = e < _orbit.ECCENTRICITY_TOL
    equatorial = (i < _orbit.INCLINATION_TOL) | (math.pi - i < _orbit.INCLINATION_TOL)
    nan = np.nan
    values = {
        "perigee_altitude": s["perigee_altitude_m"],
        "apogee_altitude": np.where(bound, s["apogee_radius_m"] - b.equatorial_radius, nan),
        "inclination": i,
        "eccentricity": e,
        "semi_major_axis": np.where(parabolic, nan, s["semi_major_axis_m"]),
        "raan": np.where(equatorial, nan, full_turn(s["raan_rad"])),
        "argument_of_perigee": np.where(equatorial | circular, nan, full_turn(s["argument_of_perigee_rad"])),
        "flight_path_angle": s["flight_path_angle_rad"],
        "c3": s["c3_m2_s2"],
    }
    out = {}
    for name in QUANTITIES:
        column = np.full(n, nan)
        column[good] = np.where(valid, values[name], nan)
        out[name] = column
    return out


def statistic_values(columns: dict, name: str) -> np.ndarray:
    """The values of quantity ``name`` the statistics take (module notes): the column, or for an
    angle of orientation the undisturbed value plus the deviation."""
    if not QUANTITIES[name].orientation:
        return columns[name]
    undisturbed = full_turn(columns[name] - columns[name + DEVIATION])
    return undisturbed + columns[name + DEVIATION]


@dataclass(frozen=True)
class QuantityStatistics:
    """One orbit quantity over a run's samples [SI: m, rad, m^2/s^2].

    ``n``: ok samples with the quantity defined (finite); ``undefined``: ok samples without it
    (an escape orbit's apogee, which the upper end counts as above every bound); ``n_failed``:
    failed samples (below every sample at the lower end, above at the upper end). ``lower`` and
    ``upper``: the percentile estimates at the levels ``lower_probability`` and ``upper_probability``
    (fractions; ``to_dict`` writes them in percent as ``lower_percentile``, ``upper_percentile``);
    ``lower_bound`` the lower percentile's lower confidence bound, ``upper_bound`` the upper
    one's upper bound (None: too few samples, ``lower_order`` and ``upper_order`` say how many are
    needed; +-inf: the bound falls on a failed sample or an escape orbit)."""

    name: str
    n: int
    undefined: int
    n_failed: int
    mean: float | None
    std: float | None
    min: float | None
    max: float | None
    lower_probability: float  # fraction
    upper_probability: float  # fraction
    lower: float | None
    upper: float | None
    lower_bound: float | None
    upper_bound: float | None
    lower_order: object = None  # statistics.OrderStatistic
    upper_order: object = None

    def to_dict(self) -> dict:
        q = QUANTITIES[self.name]
        factor = q.factor

        def f(x):
            return None if x is None or not math.isfinite(x) else float(x) * factor

        return {"n": self.n, "undefined": self.undefined, "failed": self.n_failed,
                q.key("mean"): f(self.mean), q.key("std"): f(self.std),
                q.key("min"): f(self.min), q.key("max"): f(self.max),
                "lower_percentile": percent(self.lower_probability),
                "upper_percentile": percent(self.upper_probability),
                q.key("lower"): f(self.lower), q.key("upper"): f(self.upper),
                q.key("lower_bound"): _signed(self.lower_bound, factor),
                q.key("upper_bound"): _signed(self.upper_bound, factor),
                "lower_bound_rank": None if self.lower_order is None else self.lower_order.k,
                "upper_bound_rank": None if self.upper_order is None else self.upper_order.k}


def _signed(x, factor):
    """A bound for JSON: None when there is none, the strings "-inf"/"inf" when it falls on a
    failed sample or an escape orbit (JSON has no infinity)."""
    if x is None:
        return None
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return float(x) * factor


def quantity_statistics(values: np.ndarray, status: np.ndarray, name: str, probability: float,
                        confidence: float) -> QuantityStatistics:
    """``QuantityStatistics`` of one quantity's ``values`` (the statistic values, NaN where
    undefined) with the samples' ``status`` (module notes)."""
    ok = status == OK
    x = np.asarray(values, dtype=float)[ok]
    finite = x[np.isfinite(x)]
    undefined = int(x.size - finite.size)
    failed = int(np.count_nonzero(status == FAILED))
    # the ends: failed samples beyond every sample; an escape apogee above every sample
    top = np.inf if name == "apogee_altitude" else np.nan
    low_end = np.sort(np.concatenate([finite, np.full(failed, -np.inf)]))
    high_end = np.sort(np.concatenate([finite, np.full(undefined, top), np.full(failed, np.inf)]))
    high_end = high_end[~np.isnan(high_end)]
    p_lo, p_hi = 0.5 * (1.0 - probability), 0.5 * (1.0 + probability)  # the two-sided interval's ends
    lo_est = hi_est = lo_b = hi_b = None
    lo_order = hi_order = None
    if low_end.size:
        lo_order = bound_order_statistic(low_end.size, p_lo, confidence, "lower")
        lo_b = None if lo_order.k is None else float(low_end[lo_order.k - 1])
        lo_est = _percentile(low_end, p_lo)
    if high_end.size:
        hi_order = bound_order_statistic(high_end.size, p_hi, confidence, "upper")
        hi_b = None if hi_order.k is None else float(high_end[hi_order.k - 1])
        hi_est = _percentile(high_end, p_hi)
    have = finite.size > 0
    return QuantityStatistics(
        name=name, n=int(finite.size), undefined=undefined, n_failed=failed,
        mean=float(np.mean(finite)) if have else None,
        std=float(np.std(finite, ddof=1)) if finite.size > 1 else None,
        min=float(finite.min()) if have else None, max=float(finite.max()) if have else None,
        lower_probability=p_lo, upper_probability=p_hi, lower=lo_est, upper=hi_est,
        lower_bound=lo_b, upper_bound=hi_b, lower_order=lo_order, upper_order=hi_order)


def _percentile(sorted_values: np.ndarray, q: float) -> float:
    """The ``q``-quantile (a fraction; ``numpy.quantile``, linear interpolation), +-inf where it
    falls among infinite ends."""
    with np.errstate(invalid="ignore"):
        out = float(np.quantile(sorted_values, q))
    if math.isnan(out):  # between two infinite entries of the same sign
        out = float(sorted_values[min(int(round(q * (len(sorted_values) - 1))), len(sorted_values) - 1)])
    return out


@dataclass(frozen=True)
class ToleranceMiss:
    """The probability of missing one bound of an orbit tolerance, or the whole tolerance
    (``quantity`` ``"any"``): ``misses`` of ``n`` samples, the estimate ``misses / n`` and its
    exact two-sided Clopper-Pearson ``interval`` and one-sided ``upper`` bound at ``confidence``
    (``statistics.exceedance_probability``)."""

    quantity: str
    rule: str  # e.g. "min 600 km", "max_deviation 0.05 deg"; "any bound" for the whole tolerance
    n: int
    misses: int
    estimate: float
    interval: tuple[float, float]
    upper: float
    confidence: float

    def to_dict(self) -> dict:
        return {"rule": self.rule, "n": self.n, "misses": self.misses, "probability": self.estimate,
                "interval": list(self.interval), "upper": self.upper}


def violations(columns: dict, tolerance, nominal: dict) -> dict[str, np.ndarray]:
    """Per quantity of ``tolerance`` (``trajectory_spec.OrbitTolerance``), whether each sample
    misses it (n,) bool: a value outside min/max, a value farther than max_deviation from the
    nominal undisturbed orbit's (``nominal`` [SI] by quantity: the undisturbed burn of the
    nominal vehicle; angles of orientation compared across 0 deg), or the quantity undefined (an
    escape orbit misses every perigee and apogee bound)."""
    out = {}
    status = columns["status"]
    escape = columns["c3"] > 0.0
    for name, bounds in tolerance.bounds.items():
        value = columns[name]
        miss = ~np.isfinite(value)
        with np.errstate(invalid="ignore"):
            if bounds.minimum is not None:
                miss |= value < bounds.minimum
            if bounds.maximum is not None:
                miss |= value > bounds.maximum
            if bounds.max_deviation is not None:
                ref = nominal.get(name)
                dev = value - (np.nan if ref is None else ref)
                dev = QUANTITIES[name].wrap(dev)  # an angle of orientation: in (-pi, pi]
                miss |= ~np.isfinite(dev) | (np.abs(dev) > bounds.max_deviation)
        if name in ("perigee_altitude", "apogee_altitude"):
            miss |= escape
        out[name] = miss | (status == FAILED)
    return out


def tolerance_misses(columns: dict, tolerance, confidence: float, nominal: dict,
                     rejected: str = "exclude") -> list[ToleranceMiss]:
    """The probability of missing each quantity's bounds and the whole tolerance (last, quantity
    ``"any"``): failed samples miss; rejected ones are left out (``rejected="exclude"``) or miss
    (``"exceed"``), as in sigma's tail statistics."""
    status = columns["status"]
    use = (status == OK) | (status == FAILED) | ((status == REJECTED) & (rejected == "exceed"))
    per = violations(columns, tolerance, nominal)
    out = []
    anything = np.zeros(len(status), bool)
    for name, miss in per.items():
        miss = miss | (status == REJECTED)
        anything |= miss
        out.append(_miss(name, tolerance.bounds[name].describe(name), miss[use], confidence))
    out.append(_miss("any", "any bound", anything[use], confidence))
    return out


def _miss(name, rule, miss: np.ndarray, confidence: float) -> ToleranceMiss:
    e = exceedance_probability(miss.astype(float), 0.5, confidence)
    return ToleranceMiss(name, rule, e.n, e.exceedances, e.estimate, e.interval, e.upper, confidence)


@dataclass(frozen=True)
class OrbitStatistics:
    """The orbit at burnout over a trajectory run's samples: ``quantities`` by name
    (``QuantityStatistics``), ``undisturbed``: the values [SI] of the nominal vehicle's
    undisturbed orbit (None where it lacks one) and, with a
    ``monte_carlo.orbit_tolerance``, the probability of missing it (``tolerance``: one
    ``ToleranceMiss`` a quantity, then the whole tolerance's)."""

    probability: float
    confidence: float
    quantities: dict
    undisturbed: dict
    tolerance: tuple = ()

    @property
    def miss(self) -> ToleranceMiss | None:
        """The probability of missing any bound of the tolerance (None without one)."""
        return self.tolerance[-1] if self.tolerance else None

    def to_dict(self) -> dict:
        out = {"probability_percent": percent(self.probability),
               "confidence_percent": percent(self.confidence)}
        for name, q in self.quantities.items():
            out[json_key(name)] = q.to_dict()
        out["undisturbed"] = {json_key(k): None if v is None or not math.isfinite(v) else v * QUANTITIES[k].factor
                              for k, v in self.undisturbed.items()}
        if self.tolerance:
            out["tolerance"] = {"quantities": {m.quantity: m.to_dict() for m in self.tolerance[:-1]},
                                **self.tolerance[-1].to_dict()}
        return out


def orbit_statistics(columns: dict, probability: float, confidence: float, undisturbed,
                     tolerance=None, rejected: str = "exclude") -> OrbitStatistics | None:
    """The ``OrbitStatistics`` of a trajectory run's columns (None without orbit columns);
    ``undisturbed``: the ``OrbitalElements`` of the nominal vehicle's undisturbed burn."""
    if not columns or "perigee_altitude" not in columns:
        return None
    status = columns["status"]
    quantities = {name: quantity_statistics(statistic_values(columns, name), status, name, probability,
                                            confidence) for name in QUANTITIES}
    nominal = {name: getattr(undisturbed, name) for name in QUANTITIES}
    misses = tuple(tolerance_misses(columns, tolerance, confidence, nominal, rejected)) if tolerance is not None else ()
    return OrbitStatistics(probability, confidence, quantities, nominal, misses)


def text_rows(orbit: OrbitStatistics) -> list[tuple[str, str]]:
    """A few lines of the orbit statistics with units, for the command line."""
    q = orbit.quantities
    lo, hi = q["perigee_altitude"].lower_probability, q["perigee_altitude"].upper_probability

    def interval(name, fmt=".5g"):
        s = q[name]
        shown, factor = QUANTITIES[name].display_unit, QUANTITIES[name].factor

        def v(x):
            if x is None:
                return "none"
            return ("-inf" if x < 0 else "inf") if math.isinf(x) else f"{x * factor:{fmt}}"
        mean = "none" if s.mean is None else f"{s.mean * factor:{fmt}}"
        std = "none" if s.std is None else f"{s.std * factor:.3g}"
        return (f"mean {mean} +- {std} {shown}".rstrip() + f", [{v(s.lower)}, {v(s.upper)}] "
                f"(bounds {v(s.lower_bound)}, {v(s.upper_bound)})")
    rows = [(f"orbit ({percent_text(lo)} to {percent_text(hi)} %)",
             f"mean +- std, percentile interval (its bounds at {percent_text(orbit.confidence)} % confidence)"),
            ("  perigee altitude", interval("perigee_altitude")),
            ("  apogee altitude", interval("apogee_altitude")),
            ("  inclination", interval("inclination", ".6g")),
            ("  eccentricity", interval("eccentricity", ".4g"))]
    for m in orbit.tolerance:
        label = "P(miss tolerance)" if m.quantity == "any" else f"  miss {m.quantity}"
        rows.append((label, ("" if m.quantity == "any" else f"{m.rule}: ")
                     + f"{m.estimate:.4g} ({m.misses} of {m.n}), {percent_text(m.confidence)} % interval "
                       f"[{m.interval[0]:.3g}, {m.interval[1]:.3g}]"))
    return rows


__all__ = ["OrbitStatistics", "QUANTITIES", "QuantityStatistics", "ToleranceMiss", "column_units",
           "json_key", "orbit_columns", "orbit_statistics", "tolerance_misses", "violations"]
