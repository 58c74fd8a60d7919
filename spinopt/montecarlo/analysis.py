"""From the samples to the numbers: the sign-off statistics, which input drives sigma, how the
linear surrogate does on the 6-DOF's own samples, and what a run on R-110 says of itself."""

from __future__ import annotations

import math
import time

import numpy as np

from ..checks import check_choice
from ..options import REJECTED_CHOICES
from ..models.reference import has_gravity
from ..problem import Problem
from ..text import percent
from ..vehicle import DISTURBANCE_NAMES
from ..models.surrogate import GainTable, R110Surrogate
from .engine import ChunkEvaluator
from .result import Sensitivity, SigmaStatistics, SurrogateCheck
from .sampling import COLUMNS, FAILED, N_COLUMNS, OK, REJECTED, SMALLEST_UNIFORM, Sampler
from .sensitivity import linear_sigma_shares, saltelli_design, sobol_group_indices
from .statistics import exceedance_probability, percentile_bound, summarize, wilks_sample_size

# Spin-factor quantiles of the quadrature of E_p[|G_i(p)|^2] (midpoints in probability).
SPIN_QUADRATURE_POINTS = 512
# The linear screen of the 6-DOF tail: the linear percentile this much probability below the
# requested one marks the samples it flags.
SCREEN_MARGIN = 0.005  # fraction: half a percentage point
# Bootstrap resamples of the Sobol' indices' intervals (the estimators on 1024 rows take about 2 ms
# each, so 400 cost about a second; the interval ends then move by a few per cent of their width)
SOBOL_RESAMPLES = 400
# How rejected samples enter the tail statistics (monte_carlo.rejected)
REJECTED_POLICIES = REJECTED_CHOICES
# A rejected share above this fraction of the tail probability is warned about
REJECTED_SHARE_WARNING = 0.1


def sigma_statistics(sigma: np.ndarray, status: np.ndarray, probability: float, confidence: float,
                     tolerance: float | None, rejected: str = "exclude") -> SigmaStatistics | None:
    """The statistics of ``SigmaStatistics`` from per-sample sigma [rad] and status.

    ``rejected`` (``REJECTED_POLICIES``): ``exclude`` leaves rejected samples out (the statement is
    then about physical vehicles only); ``exceed`` counts them, like failed ones, as worse than
    every sample in the tail statistics (the percentile, its bounds and the exceedance).
    ``probability`` and ``confidence`` are fractions."""
    check_choice(rejected, REJECTED_POLICIES, "rejected")
    keep = status != 1 if rejected == "exclude" else np.ones(len(status), bool)
    values = np.where((status == FAILED) | (status == REJECTED), np.nan, sigma)[keep]
    if not np.any(status == OK):
        return None
    summary = summarize(values)
    bound = percentile_bound(values, probability, confidence, failed="worst")
    exceedance = (exceedance_probability(values, tolerance, confidence, failed="worst")
                  if tolerance is not None else None)
    return SigmaStatistics(
        n=int(values.size), n_rejected=int(np.count_nonzero(status == REJECTED)),
        n_failed=int(np.count_nonzero(status == FAILED)), mean=summary.mean, std=summary.std,
        median=summary.median, min=summary.min, max=summary.max, probability=float(probability),
        confidence=float(confidence), percentile_estimate=bound.estimate,
        percentile_upper_bound=bound.upper, samples_needed=wilks_sample_size(probability, confidence).n,
        tolerance=tolerance, exceedance=exceedance, bound=bound, rejected=rejected)


def rejected_warning(status: np.ndarray, probability: float, rejected: str) -> str | None:
    """A warning when the rejected share exceeds ``REJECTED_SHARE_WARNING`` of the tail
    probability ``1 - probability`` (fractions): then leaving them out (or counting them as exceeding)
    moves the percentile by a visible part of its tail."""
    n = len(status)
    share = np.count_nonzero(status == REJECTED) / n if n else 0.0
    tail = 1.0 - probability
    if share <= REJECTED_SHARE_WARNING * tail:
        return None
    how = ("left out of the statistics (rejected: exclude), so the statement is about physical "
           "vehicles only and optimistic if they stand for bad flights; rejected: exceed counts them "
           "as exceeding" if rejected == "exclude" else
           "counted as exceeding every sample (rejected: exceed), so the statement is conservative")
    return (f"{int(np.count_nonzero(status == REJECTED))} of {n} samples ({percent(share):.3g} %) are rejected as "
            f"outside the dispersion model, more than a tenth of the tail probability "
            f"{percent(tail):.3g} % of the {percent(probability):g}th percentile: they are {how}")


# ----------------------------------------------------------------------------------------------
# Sensitivity


def exact_shares_apply(problem: Problem) -> tuple[bool, str]:
    """Whether the linear shares are exact: every cross term ``E[G_i x_i e^{i phi_i} conj(G_j x_j
    e^{i phi_j})]`` vanishes when at least one of i, j has an azimuth uniform over a whole turn,
    independent of the rest, so at most one active disturbance may lack one."""
    d = problem.dispersions
    fixed = []
    for name in DISTURBANCE_NAMES:
        entry = d.disturbance(name)
        if entry is None:
            if getattr(problem.disturbances, name).value > 0:
                fixed.append(name)
        elif not entry.azimuth.is_uniform_turn:
            fixed.append(name)
    if len(fixed) > 1:
        return False, (f"{' and '.join(fixed)} have azimuths that are not uniform over a whole turn, "
                       "so their cross term does not vanish")
    return True, ""


def linear_shares(problem: Problem, surrogate: GainTable, nominal_spin: float) -> Sensitivity:
    """Each disturbance's exact share of ``E[sigma^2] = sum_i E_p[|G_i(p)|^2] E[x_i^2]`` (the
    table's surrogate, linear or R-110, both linear in the disturbances; azimuths uniform;
    ``sensitivity.linear_sigma_shares``). ``E[x_i^2]`` in closed form
    (``Distribution.moments``), ``E_p`` by quadrature over the spin factor's quantiles."""
    t0 = time.perf_counter()
    dist = problem.dispersions.spin_rate
    if dist is None:
        spins = np.array([nominal_spin])
    else:
        u = (np.arange(SPIN_QUADRATURE_POINTS) + 0.5) / SPIN_QUADRATURE_POINTS
        spins = nominal_spin * dist.ppf(u)
    g2 = np.mean(np.abs(surrogate.gains(spins)) ** 2, axis=0)
    m2, names = [], []
    for i, name in enumerate(DISTURBANCE_NAMES):
        entry = problem.dispersions.disturbance(name)
        m2.append(entry.magnitude.moments()[1] if entry is not None
                  else getattr(problem.disturbances, name).value ** 2)
        names.append(name)
    active = [i for i in range(len(names)) if m2[i] > 0]
    shares = linear_sigma_shares(np.sqrt(g2[active]), np.array(m2)[active], [names[i] for i in active])
    warnings = []
    if has_gravity(problem.gravity):
        warnings.append("with gravity, the shares are of E[|Y|^2], the surrogate's velocity "
                        "deviation before its projection normal to the undisturbed velocity")
    if problem.dispersions.vehicle_names:
        warnings.append("the linear shares are for the nominal vehicle: the vehicle dispersions "
                        f"({', '.join(problem.dispersions.vehicle_names)}) are not in them")
    return Sensitivity("linear_shares", surrogate.surrogate.name, dict(zip(shares.names, map(float, shares.shares))),
                       seconds=time.perf_counter() - t0, warnings=tuple(warnings))


def sobol(problem: Problem, evaluator: ChunkEvaluator, n: int, seed: int, progress=None, *,
          scheduler=None, confidence: float = 0.9) -> Sensitivity | None:
    """Grouped Sobol' indices of sigma on a Saltelli design of ``n`` rows (``n (g + 2)`` runs of
    the evaluator's model, on the run's ``scheduler``, a ``tasks.Scheduler``: threads here or Dask),
    the inputs mapped by the same inverse CDFs as the samples, with percentile-bootstrap
    intervals at ``confidence`` (``SOBOL_RESAMPLES`` resamples of the design's rows; an estimate is
    reported as it is, a negative first-order one with its interval, never clipped);
    ``progress(done, total)`` in runs. Runs the cluster loses leave no indices, and say so."""
    from .tasks import RowsEvaluator, evaluate_chunks, positions

    t0 = time.perf_counter()
    sampler: Sampler = evaluator.sampler
    groups = sampler.dispersed_columns()
    if len(groups) < 2:
        return None
    names = tuple(groups)
    cols = [c for g in names for c in groups[g]]
    local = {}
    k = 0
    for g in names:
        local[g] = tuple(range(k, k + len(groups[g])))
        k += len(groups[g])
    design = saltelli_design(n, local, seed=seed)
    points = np.clip(design.points(), SMALLEST_UNIFORM, 1.0 - 2.0**-53)
    u = np.full((len(points), N_COLUMNS), 0.5)
    u[:, cols] = points
    runs = len(points)
    sigma = np.full(runs, np.nan)
    # a trajectory run: the orbit quantities of the same burns (ORBIT_SENSITIVITY)
    orbit = {q: np.full(runs, np.nan) for q in ORBIT_SENSITIVITY} if getattr(evaluator, "orbit", False) else {}
    done = 0

    def record(chunk):
        nonlocal done
        good = chunk.columns["status"] == OK
        sigma[chunk.columns["sample"]] = np.where(good, chunk.columns["sigma"], np.nan)
        for q, values in orbit.items():
            values[chunk.columns["sample"]] = np.where(good, chunk.columns[q], np.nan)
        done += chunk.stop - chunk.start
        if progress is not None:
            progress(done, runs)

    chunk = 2048
    cluster = evaluate_chunks(RowsEvaluator(evaluator, sampler.from_uniforms(u)), positions(runs, chunk),
                              record, scheduler)
    if cluster.lost:
        lost = sum(b - a for a, b in cluster.lost)
        return Sensitivity("sobol", evaluator.model, {}, n=n, runs=runs, seconds=time.perf_counter() - t0,
                           warnings=(f"{lost} of the {runs} runs of the Saltelli design were lost by the "
                                     "cluster; Sobol' indices need every run, so none are given: run again",),
                           lost=lost)
    bad = int(np.count_nonzero(~np.isfinite(sigma)))
    if bad:
        return Sensitivity("sobol", evaluator.model, {}, n=n, runs=runs, seconds=time.perf_counter() - t0,
                           warnings=(f"{bad} of the {runs} runs of the Saltelli design were rejected or "
                                     "failed; Sobol' indices need every run, so none are given",))
    f_a, f_b, f_ab = design.split(sigma)
    idx = sobol_group_indices(f_a, f_b, f_ab, names=names, confidence=confidence,
                              n_resamples=SOBOL_RESAMPLES, seed=seed)
    first = dict(zip(names, map(float, idx.first_order)))
    total = dict(zip(names, map(float, idx.total_order)))
    first_iv = {g: [float(a), float(b)] for g, (a, b) in zip(names, idx.first_order_interval)}
    total_iv = {g: [float(a), float(b)] for g, (a, b) in zip(names, idx.total_order_interval)}
    warnings = [w for w in idx.warnings if not w.startswith("negative first-order")]
    negative = [g for g in names if first[g] < 0]
    if negative:
        warnings.append("negative first-order estimates (estimator noise around 0; a larger "
                        "sensitivity_rows narrows it), with their "
                        f"{percent(confidence):g} % bootstrap intervals: " +
                        ", ".join(f"{g} {first[g]:.3g} [{first_iv[g][0]:.3g}, {first_iv[g][1]:.3g}]"
                                  for g in negative))
    orbit_indices = _orbit_indices(design, orbit, names, confidence, seed, warnings) if orbit else None
    return Sensitivity("sobol", evaluator.model, total, first, total, n=n, runs=runs,
                       seconds=time.perf_counter() - t0, warnings=tuple(warnings), confidence=confidence,
                       first_order_interval=first_iv, total_order_interval=total_iv, orbit=orbit_indices)


# The orbit quantities whose Sobol' indices a trajectory run gives (on the burns sigma's took)
ORBIT_SENSITIVITY = ("perigee_altitude", "apogee_altitude", "inclination")


def _orbit_indices(design, orbit: dict, names, confidence: float, seed: int, warnings: list) -> dict:
    """Grouped Sobol' indices of each orbit quantity on the Saltelli runs sigma's came from:
    ``{quantity: {"first_order": {group: S}, "total_order": {...}, "first_order_interval": ...,
    "total_order_interval": ...}}``; a quantity undefined on some run (an escape orbit's apogee)
    has none, and says so."""
    out = {}
    for q, values in orbit.items():
        bad = int(np.count_nonzero(~np.isfinite(values)))
        if bad:
            warnings.append(f"no Sobol' indices of {q}: it is undefined on {bad} of the {len(values)} runs "
                            "(an escape orbit has no apogee)")
            continue
        f_a, f_b, f_ab = design.split(values)
        idx = sobol_group_indices(f_a, f_b, f_ab, names=names, confidence=confidence,
                                  n_resamples=SOBOL_RESAMPLES, seed=seed)
        out[q] = {"first_order": dict(zip(names, map(float, idx.first_order))),
                  "total_order": dict(zip(names, map(float, idx.total_order))),
                  "first_order_interval": {g: [float(a), float(b)] for g, (a, b) in zip(names, idx.first_order_interval)},
                  "total_order_interval": {g: [float(a), float(b)] for g, (a, b) in zip(names, idx.total_order_interval)}}
    return out


def r110_warnings(problem: Problem) -> list[str]:
    """What a run on R-110 says of itself: the closed form on every sample (no 6-DOF screen, no
    control variate), refitted on each sample's vehicle where the vehicle is dispersed, and its
    fits' own warnings for the nominal vehicle (``r110.fit_warnings``, of the moment sources the
    run has: dispersed, or nonzero at nominal)."""
    d = problem.dispersions
    active = [n for n in DISTURBANCE_NAMES
              if d.disturbance(n) is not None or getattr(problem.disturbances, n).value != 0]
    note = ("model r110: R-110's 1961 closed form (its default fits) on every sample, with no 6-DOF "
            "screen and no control variate, so the statistics are R-110's, its fit errors included; "
            "model linear or sixdof with the same seed runs the same samples")
    if d.vehicle_names:
        note += f"; the vehicle dispersions ({', '.join(d.vehicle_names)}) refit it on each sample's vehicle"
    return [note] + R110Surrogate(problem.vehicle).warnings(active)


# ----------------------------------------------------------------------------------------------
# The linear surrogate on the 6-DOF's samples


def surrogate_check(columns: dict, linear_sigma_all: np.ndarray, status_all: np.ndarray,
                    probability: float, nominal_vehicle: bool = False) -> SurrogateCheck:
    """Agreement, validity share, control-variate mean and tail recall (``SurrogateCheck``).

    ``linear_sigma_all`` and ``status_all``: the linear surrogate over a larger sample whose first
    ``len(columns["sigma"])`` samples are the 6-DOF's (the same draws, by construction).
    """
    s6, sl, status = columns["sigma"], columns["linear_sigma"], columns["status"]
    ok = status == OK
    tier0 = ok & (columns["validity_tier"] == 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.abs(sl[tier0] / s6[tier0] - 1.0)
    rel = rel[np.isfinite(rel)]
    outside = float(np.count_nonzero(ok & (columns["validity_tier"] > 0)) / max(1, np.count_nonzero(ok)))
    big_ok = status_all == OK
    linear_mean = float(np.mean(linear_sigma_all[big_ok])) if big_ok.any() else math.nan
    cv = cv_se = plain_se = None
    n_ok = int(np.count_nonzero(ok))
    if n_ok > 2:
        x, y = sl[ok], s6[ok]
        cov = np.cov(x, y)
        beta = cov[0, 1] / cov[0, 0] if cov[0, 0] > 0 else 0.0
        cv = float(np.mean(y) - beta * (np.mean(x) - linear_mean))
        residual = y - beta * x
        cv_se = float(np.std(residual, ddof=1) / math.sqrt(n_ok))
        plain_se = float(np.std(y, ddof=1) / math.sqrt(n_ok))
    screen_level = max(probability - SCREEN_MARGIN, 0.5 * probability)
    recall = None
    if n_ok > 0 and big_ok.any():
        threshold6 = np.quantile(s6[ok], probability)
        threshold_lin = np.quantile(linear_sigma_all[big_ok], screen_level)
        tail = ok & (s6 > threshold6)
        if tail.any():
            recall = float(np.count_nonzero(sl[tail] > threshold_lin) / np.count_nonzero(tail))
    return SurrogateCheck(n_ok, float(np.median(rel)) if rel.size else None,
                          float(np.max(rel)) if rel.size else None, outside, int(len(linear_sigma_all)),
                          linear_mean, cv, cv_se, plain_se, screen_level, recall, nominal_vehicle)


__all__ = ["COLUMNS", "exact_shares_apply", "linear_shares", "sigma_statistics", "sobol",
           "surrogate_check"]
