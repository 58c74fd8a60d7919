"""The screened 6-DOF tail: the linear surrogate on every sample, the 6-DOF only where the reported
order statistics and the exceedance count can depend on it, plus a random audit.

The rule (docs/montecarlo.md, "The screened 6-DOF tail", proves it). Every sample ``i`` the screen
passes over has an interval ``[L_i, U_i] = sigmaL_i -+ m_i`` around its surrogate sigma, the margin
``m_i = mu_t max(sigmaL_i, floor)`` relative to sigma (``floor``: ``FLOOR_FRACTION`` of the median
surrogate sigma) with ``mu_t`` per validity tier ``t``; a sample the 6-DOF ran has ``L_i = U_i =
sigma6_i``; a failed or (``rejected: exceed``) rejected one ``+inf``. If every interval holds its
6-DOF sigma, the ``j``-th smallest sigma lies between the ``j``-th smallest ``L`` and ``U``, and once
the 6-DOF has run every sample whose interval meets that range, the ``j``-th smallest of the column
(the 6-DOF where it ran, the surrogate elsewhere) *is* the 6-DOF's: every other sample lies wholly
above or below it. Likewise the exceedance count, once every interval that straddles the tolerance
is resolved. So the run evaluates, for each order statistic the statistics use (``needed_ranks``:
the two around the percentile, its upper and lower confidence bounds, the minimum and the
maximum), and the tolerance, the samples that can reach them, and its percentile, bounds,
exceedance count, minimum and maximum are those of a 6-DOF run on every sample, bit for bit.

The margins come from the 6-DOF samples themselves: a random audit (``audit``: ``AUDIT_FRACTION``
of the samples, at least ``AUDIT_MIN``, from their own random stream) and every screened sample,
which are exactly those near the order statistics. ``mu_t`` is ``SAFETY_FACTOR`` times the largest
relative error ``|sigma6 - sigmaL| / max(sigmaL, floor)`` seen in tier ``t``; when the samples a
round adds show a larger error, the margins widen and the bands are drawn again, until a round adds
none. Samples outside the surrogate's validity (tier major or invalid, ``SCREENED_TIERS``), those
of a tier with fewer than ``TIER_MIN_SAMPLES`` seen, and every sample when a screened sample fails
on the 6-DOF, a margin passes ``MAX_MARGIN`` or the screen would run more than ``FULL_SHARE`` of
the samples anyway, run on the 6-DOF.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..text import percent
from .sampling import FAILED, OK, REJECTED
from .statistics import bound_order_statistic

# The margin is this many times the largest relative error seen: the audit's largest error is that
# of 1 in its size, and the screened samples near the order statistics are thousands more; twice
# the worst of them leaves room for the unseen (measured on scout_monte_carlo.yaml: the largest
# error seen in tier minor was 2.7 % on 10,000 samples, 1544 of them on the 6-DOF, and 3.5 % on
# 100,000, 9000 on the 6-DOF: inside the 5.3 % margin the smaller run screened with)
SAFETY_FACTOR = 2.0
# The random audit: this share of the samples, at least AUDIT_MIN (all when fewer), drawn from a
# stream of its own so that it never depends on the screen
AUDIT_FRACTION = 0.002
AUDIT_MIN = 1000
AUDIT_STREAM = 0x5C4EE7
# A validity tier screened with its own margin needs this many samples seen on the 6-DOF, else its
# samples run on the 6-DOF
TIER_MIN_SAMPLES = 100
# Tiers the screen passes over (models.validity.TIERS: none, minor); major and invalid always run
SCREENED_TIERS = 2
# Errors and margins are relative to max(sigma, floor): at sigma near zero a relative error says
# nothing, and the floor keeps the margins of those samples small in absolute terms
FLOOR_FRACTION = 0.1
# Past this margin (or share of samples) the screen saves little: every sample runs instead
MAX_MARGIN = 0.25
FULL_SHARE = 0.5
MAX_ROUNDS = 12
# sigma_source column: what gave each sample's sigma
SOURCES = ("surrogate", "audit", "screen", "validity", "all")


def margin_rule(errors: np.ndarray) -> float:
    """The relative margin of a tier from the errors seen there: ``SAFETY_FACTOR`` times the
    largest (module notes). ``ScreenState.update_margins`` checks what it gives against the same
    errors, so a rule that gives too little is caught and overruled."""
    return SAFETY_FACTOR * float(np.max(errors))


def needed_ranks(n: int, finite: int, probability: float, confidence: float) -> list[int]:
    """0-based ranks, in the kept values sorted up (failed and exceeding-rejected ones last, as
    +inf), of the order statistics the statistics use: the two ``numpy.percentile`` interpolates
    between, the upper and lower confidence bounds (``statistics.bound_order_statistic``), the
    minimum and the largest finite value (``summarize``'s min and max); ``n`` kept values of which
    ``finite`` are finite; ``probability`` and ``confidence`` are fractions."""
    h = (n - 1) * probability  # numpy's virtual index of the quantile (linear interpolation)
    ranks = {int(math.floor(h)), min(int(math.floor(h)) + 1, n - 1), 0, max(finite - 1, 0)}
    for side in ("upper", "lower"):
        k = bound_order_statistic(n, probability, confidence, side).k
        if k is not None:
            ranks.add(k - 1)
    return sorted(r for r in ranks if 0 <= r < n)


@dataclass
class ScreenState:
    """The screen over one run's samples: the surrogate's sigma, tier and status of each, what the
    6-DOF gave where it ran, and the margins (module notes)."""

    linear: np.ndarray  # surrogate sigma [rad] (NaN where rejected)
    tier: np.ndarray  # validity tier (-1 where not evaluated)
    status: np.ndarray  # per-sample status of the surrogate pass (ok or rejected)
    probability: float  # fraction
    confidence: float  # fraction
    tolerance: float | None
    rejected: str
    seed: int
    sixdof: np.ndarray = field(init=False)  # sigma6 [rad] where run, NaN elsewhere
    failed: np.ndarray = field(init=False)  # the 6-DOF failed there
    run: np.ndarray = field(init=False)  # the 6-DOF ran there
    source: np.ndarray = field(init=False)  # SOURCES index
    margins: dict = field(default_factory=dict)
    rounds: int = 0
    widened: int = 0
    violations: int = 0  # samples seen outside the margin the rule gave (the audit's check)
    fallback: str | None = None

    def __post_init__(self):
        n = len(self.linear)
        self.sixdof = np.full(n, np.nan)
        self.failed = np.zeros(n, bool)
        self.run = np.zeros(n, bool)
        self.source = np.zeros(n, np.int8)
        ok = self.status == OK
        self.floor = FLOOR_FRACTION * float(np.median(self.linear[ok])) if ok.any() else 0.0
        self.kept = self.status != REJECTED if self.rejected == "exclude" else np.ones(n, bool)

    # -- what runs ------------------------------------------------------------------------------

    def first(self) -> tuple[np.ndarray, np.ndarray]:
        """The first round: the audit (a random sample of the screened tiers' ok samples) and
        every ok sample outside them, as (audit, validity) index arrays."""
        ok = self.status == OK
        screened = ok & (self.tier >= 0) & (self.tier < SCREENED_TIERS)
        eligible = np.flatnonzero(screened)
        size = min(len(eligible), max(AUDIT_MIN, math.ceil(AUDIT_FRACTION * len(self.linear))))
        rng = np.random.default_rng([int(self.seed), AUDIT_STREAM])
        audit = np.sort(rng.choice(eligible, size=size, replace=False)) if size else eligible[:0]
        return audit, np.flatnonzero(ok & ~screened)

    def record(self, rows: np.ndarray, sigma: np.ndarray, status: np.ndarray, source: int) -> None:
        """The 6-DOF's sigma [rad] and status at samples ``rows``, and why they ran."""
        self.run[rows] = True
        self.sixdof[rows] = sigma
        self.failed[rows] = status == FAILED
        self.source[rows] = np.where(self.source[rows] == 0, source, self.source[rows])

    def errors(self) -> np.ndarray:
        """Relative surrogate error ``|sigma6 - sigmaL| / max(sigmaL, floor)`` where the 6-DOF ran
        (NaN elsewhere)."""
        with np.errstate(invalid="ignore"):
            return np.abs(self.sixdof - self.linear) / np.maximum(self.linear, self.floor)

    def update_margins(self) -> dict:
        """``mu_t`` for the screened tiers from ``margin_rule`` (None for a tier with fewer than
        ``TIER_MIN_SAMPLES`` seen), then the audit's check: every sample seen must lie within
        ``1 / SAFETY_FACTOR`` of its margin; where one does not (a margin rule that gives too
        little), the tier's margin becomes ``SAFETY_FACTOR`` times the largest error seen and the
        violations are counted (``violations``)."""
        err = self.errors()
        seen = self.run & ~self.failed & (self.status == OK)
        new = {}
        for t in range(SCREENED_TIERS):
            e = err[seen & (self.tier == t)]
            e = e[np.isfinite(e)]
            if len(e) < TIER_MIN_SAMPLES:
                new[t] = None
                continue
            mu = margin_rule(e)
            outside = int(np.count_nonzero(SAFETY_FACTOR * e > mu))
            if outside:  # the audit catches a margin that does not cover what it has seen
                self.violations += outside
                mu = SAFETY_FACTOR * float(e.max())
            new[t] = mu
        if any(new[t] is not None and self.margins.get(t) is not None and new[t] > self.margins[t] for t in new):
            self.widened += 1
        self.margins = new
        return new

    def intervals(self) -> tuple[np.ndarray, np.ndarray]:
        """``(L, U)`` over the kept samples (module notes)."""
        lo, hi = np.full(len(self.linear), np.inf), np.full(len(self.linear), np.inf)
        open_ = (self.status == OK) & ~self.run
        for t, mu in self.margins.items():
            rows = open_ & (self.tier == t)
            if mu is None:
                lo[rows], hi[rows] = 0.0, np.inf
                continue
            m = mu * np.maximum(self.linear[rows], self.floor)
            lo[rows], hi[rows] = np.maximum(self.linear[rows] - m, 0.0), self.linear[rows] + m
        done = self.run & ~self.failed
        lo[done], hi[done] = self.sixdof[done], self.sixdof[done]
        return lo[self.kept], hi[self.kept]

    def next(self) -> np.ndarray:
        """The samples the next round runs: those whose intervals meet a needed order statistic's
        range or straddle the tolerance and have not run (empty when the statistics are settled),
        or every ok sample not yet run when the screen gives up (``fallback`` says why)."""
        self.rounds += 1
        margins = self.update_margins()
        ok_open = np.flatnonzero((self.status == OK) & ~self.run)
        if self.failed[self.run & (self.source != SOURCES.index("validity"))].any():
            return self._give_up("a sample inside the surrogate's validity failed on the 6-DOF", ok_open)
        finite_margins = [mu for mu in margins.values() if mu is not None]
        if finite_margins and max(finite_margins) > MAX_MARGIN:
            return self._give_up(f"the surrogate's margin reached {percent(max(finite_margins)):.3g} %, "
                                 f"past the {percent(MAX_MARGIN):g} % at which screening saves little", ok_open)
        if self.rounds > MAX_ROUNDS:
            return self._give_up(f"the margins still grew after {MAX_ROUNDS} rounds", ok_open)
        lo, hi = self.intervals()
        kept = np.flatnonzero(self.kept)
        n = len(kept)
        finite = n - int(np.count_nonzero(np.isinf(lo)))  # the known +inf: failed, rejected (exceed)
        want = np.zeros(n, bool)
        if n:
            for r in needed_ranks(n, finite, self.probability, self.confidence):
                a, b = np.partition(lo, r)[r], np.partition(hi, r)[r]
                want |= (hi >= a) & (lo <= b)
            if self.tolerance is not None:
                want |= (lo <= self.tolerance) & (hi > self.tolerance)
        rows = kept[want]
        rows = rows[(self.status[rows] == OK) & ~self.run[rows]]
        if np.count_nonzero(self.run) + len(rows) > FULL_SHARE * max(1, np.count_nonzero(self.status == OK)):
            return self._give_up(f"the screen would run more than {percent(FULL_SHARE):g} % of the samples", ok_open)
        return rows

    def _give_up(self, why: str, rows: np.ndarray) -> np.ndarray:
        if self.fallback is None:
            self.fallback = why
        return rows

    # -- the answer -----------------------------------------------------------------------------

    def column(self) -> np.ndarray:
        """sigma of every sample [rad]: the 6-DOF's where it ran, the surrogate's elsewhere."""
        return np.where(self.run, self.sixdof, self.linear)

    def statistics(self, stats, status: np.ndarray):
        """``stats`` (``analysis.sigma_statistics`` of ``column`` and ``status``: its order
        statistics and exceedance are the 6-DOF's) with the mean and std by control variate and
        their standard errors, and the bracket of the 6-DOF's median."""
        if stats is None or self.fallback is not None and not np.any((status == OK) & ~self.run):
            return stats  # every sample ran: the plain statistics are the 6-DOF's
        mean, mean_se, std, std_se = self.control_variate(status)
        lo, hi = self.intervals()
        ok = status[self.kept] == OK
        median = (float(np.median(lo[ok])), float(np.median(hi[ok]))) if ok.any() else (math.nan, math.nan)
        return replace(stats, mean=mean, std=std, mean_std_error=mean_se, std_std_error=std_se,
                       median_interval=median)

    def control_variate(self, status: np.ndarray) -> tuple[float, float, float, float]:
        """Mean and std of sigma over the ok samples [rad], with standard errors: the samples
        the 6-DOF ran outside the audit are known exactly; the rest is estimated from the
        surrogate on every one of them, corrected by the regression of the 6-DOF on the surrogate
        over the audit samples among them (a random sample of them)."""
        ok = status == OK
        audit = self.run & (self.source == SOURCES.index("audit")) & ok
        known = self.run & ~audit & ok
        rest = ok & ~known
        y_known = self.sixdof[known]
        x_rest = self.linear[rest]
        xa, ya = self.linear[audit & rest], self.sixdof[audit & rest]
        total = np.count_nonzero(ok)
        w = len(x_rest) / total
        na = len(xa)

        def estimate(xa, ya, x_all):
            """Regression estimator of the mean of y over ``rest``, and its residuals."""
            if na < 3:
                return float(np.mean(x_all)) if len(x_all) else 0.0, np.zeros(max(na, 1))
            cov = np.cov(xa, ya)
            beta = cov[0, 1] / cov[0, 0] if cov[0, 0] > 0 else 1.0
            return float(np.mean(ya) + beta * (np.mean(x_all) - np.mean(xa))), ya - beta * xa

        m1_rest, d1 = estimate(xa, ya, x_rest)
        m2_rest, d2 = estimate(xa * xa, ya * ya, x_rest * x_rest)
        m1 = (float(np.sum(y_known)) + len(x_rest) * m1_rest) / total
        m2 = (float(np.sum(y_known * y_known)) + len(x_rest) * m2_rest) / total
        var = max(m2 - m1 * m1, 0.0) * total / max(total - 1, 1)
        shrink = max(0.0, 1.0 - na / max(len(x_rest), 1))  # the audit is part of the rest
        scale = w * math.sqrt(shrink / max(na, 1))
        mean_se = scale * float(np.std(d1, ddof=1)) if na > 2 else math.nan
        var_se = scale * float(np.std(d2 - 2.0 * m1 * d1, ddof=1)) if na > 2 else math.nan
        std = math.sqrt(var)
        return m1, mean_se, std, (var_se / (2.0 * std) if std > 0 else math.nan)

    def summary(self) -> dict:
        """The run's ``info`` fields of the screen (``MonteCarloInfo``)."""
        err = self.errors()
        err = err[self.run & ~self.failed & np.isfinite(err) & (self.tier >= 0) & (self.tier < SCREENED_TIERS)]
        count = {name: int(np.count_nonzero(self.source == k)) for k, name in enumerate(SOURCES)}
        return {"screen": "all" if self.fallback else "on",
                "sixdof_samples": int(np.count_nonzero(self.run)), "audit_samples": count["audit"],
                "screened_samples": count["screen"], "validity_samples": count["validity"],
                "screen_rounds": self.rounds, "screen_widened": self.widened,
                "screen_violations": self.violations,
                "surrogate_error_max": float(err.max()) if len(err) else None,
                "screen_margin": {str(t): mu for t, mu in self.margins.items()},
                "screen_floor": self.floor, "screen_fallback": self.fallback}


__all__ = ["SAFETY_FACTOR", "SOURCES", "ScreenState", "margin_rule", "needed_ranks"]
