"""The statistics a Monte Carlo result is signed off on: pure NumPy/SciPy, no model code.

A sign-off reads like "sigma at burnout stays under 0.5 deg in 99.73 % of flights, with 90 %
confidence". This module gives the pieces of such a statement:

- :func:`summarize`: mean, standard deviation, median and range of a sample.
- :func:`percentile_bound`: a percentile's point estimate and its distribution-free one-sided
  confidence bounds from order statistics (Wilks 1941); :func:`bound_order_statistic` says which
  order statistic of ``n`` samples is the bound, :func:`wilks_sample_size` how many samples a bound
  needs.
- :func:`exceedance_probability`: the probability of exceeding a tolerance, with exact
  (Clopper-Pearson) confidence bounds.

Which input drives the spread (Sobol' indices, the linear surrogate's exact shares) is in
``montecarlo.sensitivity``.

Conventions, the same in every function:

- ``percentile`` is in percent, in (0, 100) (``99.73`` for the 3-sigma level); ``confidence`` is a
  fraction in (0, 1) (``0.9`` for 90 %).
- A sample is a 1-D array of floats in any unit (spinopt keeps SI inside, so rad for sigma); the
  statistics come back in the same unit. NaN marks a failed or rejected sample: it is excluded
  and counted (``n_failed``), or, with ``failed="worst"``, counted as worse than every value.
- Bad arguments raise :class:`spinopt.errors.SpinoptError`; a statistic that the data cannot give
  (too few samples for a bound) is a result with ``None`` and a message.

References
----------
.. [1] S. S. Wilks, "Determination of sample sizes for setting tolerance limits", Ann. Math.
   Statist. 12(1):91-96, 1941.
.. [2] H. A. David and H. N. Nagaraja, "Order Statistics", 3rd ed., Wiley, 2003, sec. 7.1
   (distribution-free confidence intervals for quantiles).
.. [3] C. J. Clopper and E. S. Pearson, "The use of confidence or fiducial limits illustrated in
   the case of the binomial", Biometrika 26(4):404-413, 1934.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import check_choice, check_fraction, check_percentile, check_real, check_whole_number
from ..errors import SpinoptError
from ..text import format_percent

def _scipy_stats():
    """``scipy.stats``, imported on first use, by the functions that use it: it takes about a
    second to load (more on a busy machine), which importing this module (every result type and
    the command line do) should not cost."""
    from scipy import stats

    return stats


#: How a NaN (failed or rejected) sample enters a tail statistic: left out, or counted as worse
#: than every value. "exclude" is right for samples rejected as outside the dispersion model;
#: "worst" is the conservative reading when a failure may be a flight that went badly.
FAILED_POLICIES = ("exclude", "worst")

SIDES = ("upper", "lower")


# --- argument checks: the project's one set (``spinopt.checks``) --------------------------------

def check_confidence(confidence, name: str = "confidence") -> float:
    """A confidence as a fraction in (0, 1) (``checks.check_fraction``)."""
    return check_fraction(confidence, name)


def check_count(value, name: str, minimum: int = 1) -> int:
    """A count: a whole number >= ``minimum`` (``checks.check_whole_number``)."""
    return check_whole_number(value, name, minimum)


def _sample(values, name: str = "values") -> tuple[np.ndarray, int]:
    """The finite entries of a 1-D sample and the number of NaN (failed) entries."""
    try:
        x = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise SpinoptError(f"{name} must be a 1-D array of numbers") from None
    if x.ndim != 1:
        raise SpinoptError(f"{name} must be a 1-D array of samples, not of shape {x.shape}")
    if x.size == 0:
        raise SpinoptError(f"{name} is empty: a statistic needs at least one sample")
    if np.isinf(x).any():
        raise SpinoptError(
            f"{name} holds {int(np.isinf(x).sum())} infinite entries: mark a failed sample with "
            f"NaN, not inf")
    failed = np.isnan(x)
    n_failed = int(failed.sum())
    if n_failed == x.size:
        raise SpinoptError(f"{name}: all {x.size} samples are NaN (failed): nothing to compute")
    return x[~failed], n_failed


def _tail_sample(values, failed: str) -> tuple[np.ndarray, int, list[str]]:
    """The sorted sample for a tail statistic under a failure policy, with its warnings."""
    check_choice(failed, FAILED_POLICIES, "failed")
    x, n_failed = _sample(values)
    warnings = []
    if n_failed and failed == "exclude":
        warnings.append(
            f"{n_failed} failed (NaN) samples excluded; if a failure may be a bad flight, "
            f"pass failed='worst' to count them beyond every value")
    if failed == "worst":
        x = np.concatenate([x, np.full(n_failed, np.inf)])
    return np.sort(x), n_failed, warnings


def _percentile_warnings(p: float) -> list[str]:
    if p < 1.0:
        return [f"percentile {p:g} is below 1 %: percentiles are in percent (99.73 for 99.73 %)"]
    return []


def _ordinal(r: int) -> str:
    """'' for 1 (the largest), '2nd ', '3rd ', '4th ', ... for the rest."""
    if r == 1:
        return ""
    suffix = "th" if 10 <= r % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(r % 10, "th")
    return f"{r}{suffix} "


def frozen_array(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


# --- summary -----------------------------------------------------------------------------------

@dataclass(frozen=True, repr=False)
class Summary:
    """Summary statistics of a sample, NaN (failed) samples excluded.

    Attributes
    ----------
    n, n_failed : int
        Number of samples used (finite entries), and of NaN entries excluded.
    mean, std, median, min, max : float
        Sample mean, standard deviation with ``ddof=1`` (NaN when ``n = 1``), median, smallest and
        largest value [same unit as the sample: rad for sigma].
    """

    n: int
    n_failed: int
    mean: float
    std: float
    median: float
    min: float
    max: float

    def to_dict(self) -> dict:
        keys = ("n", "n_failed", "mean", "std", "median", "min", "max")
        return {k: getattr(self, k) for k in keys}

    def __repr__(self) -> str:
        return (f"Summary(n={self.n}, failed={self.n_failed}: mean {self.mean:.6g}, "
                f"std {self.std:.6g}, "
                f"median {self.median:.6g}, range [{self.min:.6g}, {self.max:.6g}])")


def summarize(values) -> Summary:
    """Mean, standard deviation, median and range of a sample, NaN entries excluded and counted.

    Parameters
    ----------
    values : array_like, shape (n,)
        The sample [any unit; rad for sigma]; NaN marks a failed or rejected sample.

    Returns
    -------
    Summary
        The statistics in the unit of ``values``.

    Raises
    ------
    SpinoptError
        If ``values`` is not 1-D, is empty, holds inf, or is all NaN.
    """
    x, n_failed = _sample(values)
    # std with ddof=1 of one sample is undefined: NaN, without NumPy's degrees-of-freedom warning.
    std = float(np.std(x, ddof=1)) if x.size > 1 else math.nan
    return Summary(n=int(x.size), n_failed=n_failed, mean=float(np.mean(x)), std=std,
                   median=float(np.median(x)), min=float(np.min(x)), max=float(np.max(x)))


# --- order statistics: which one bounds a quantile, and how many samples it needs --------------

def _upper_rank(n: int, q: float, c: float) -> int | None:
    """Smallest k in 1..n with P(Binomial(n, q) < k) >= c, or None."""
    stats = _scipy_stats()
    # binom.ppf gives the smallest m with cdf(m) >= c up to its own rounding; the loops make the
    # answer exact against cdf, the quantity the coverage is stated in.
    m = int(stats.binom.ppf(c, n, q))
    while m > 0 and stats.binom.cdf(m - 1, n, q) >= c:
        m -= 1
    while stats.binom.cdf(m, n, q) < c:
        m += 1
    return m + 1 if m + 1 <= n else None


def _lower_rank(n: int, q: float, c: float) -> int | None:
    """Largest k in 1..n with P(Binomial(n, q) >= k) >= c, or None."""
    stats = _scipy_stats()
    k = min(max(int(stats.binom.ppf(1.0 - c, n, q)), 1), n)
    while k < n and stats.binom.sf(k, n, q) >= c:
        k += 1
    while k >= 1 and stats.binom.sf(k - 1, n, q) < c:
        k -= 1
    return k if k >= 1 else None


def _sample_size(p: float, c: float, r: int) -> int:
    """Smallest n with P(Binomial(n, p) >= r) >= c: at least r of n samples fall in a tail of
    probability p, with probability c."""
    stats = _scipy_stats()
    def holds(n):
        return stats.binom.sf(r - 1, n, p) >= c

    if r == 1:
        # Wilks' closed form, then settled against the binomial it approximates in floating point.
        n = max(1, math.ceil(math.log1p(-c) / math.log1p(-p)))
        while n > 1 and holds(n - 1):
            n -= 1
        while not holds(n):
            n += 1
        return n
    lo, hi = r - 1, r  # holds(lo) is false (fewer than r samples cannot hold r)
    while not holds(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    return hi


@dataclass(frozen=True, repr=False)
class OrderStatistic:
    """Which order statistic of ``n`` samples is a one-sided confidence bound of a percentile.

    Attributes
    ----------
    side : str
        ``"upper"``: ``P(x_(k) >= x_q) >= confidence``; ``"lower"``: ``P(x_(k) <= x_q) >=
        confidence``, with ``x_q`` the true ``percentile`` / 100 quantile.
    n : int
        Sample size.
    percentile : float
        The percentile bounded [%].
    confidence : float
        The confidence asked for (fraction).
    k : int or None
        Rank from the smallest (1-based) of the order statistic ``x_(k)`` that is the bound: the
        smallest such ``k`` for an upper bound (the tightest), the largest for a lower bound.
        ``None`` when no order statistic of ``n`` samples is a bound.
    coverage : float or None
        The exact ``P(x_(k) >= x_q)`` (upper) or ``P(x_(k) <= x_q)`` (lower) for a continuous
        distribution, ``>= confidence``; for a discrete one it is a lower bound of the coverage.
    samples_needed : int
        The smallest sample size for which this side has a bound at all (the extreme sample).
    message : str
        What the bound is, or why there is none.
    """

    side: str
    n: int
    percentile: float
    confidence: float
    k: int | None
    coverage: float | None
    samples_needed: int
    message: str

    @property
    def found(self) -> bool:
        """Whether an order statistic of ``n`` samples is a bound."""
        return self.k is not None

    @property
    def rank_from_top(self) -> int | None:
        """``n - k + 1``: 1 for the largest sample."""
        return None if self.k is None else self.n - self.k + 1

    def to_dict(self) -> dict:
        return {"side": self.side, "n": self.n, "percentile": self.percentile,
                "confidence": self.confidence, "k": self.k, "rank_from_top": self.rank_from_top,
                "coverage": self.coverage, "samples_needed": self.samples_needed,
                "message": self.message}

    def __repr__(self) -> str:
        return f"OrderStatistic({self.message})"


def bound_order_statistic(n, percentile, confidence, side: str = "upper") -> OrderStatistic:
    """The order statistic of ``n`` samples that bounds a percentile at a confidence.

    For an upper bound: the smallest ``k`` with ``P(x_(k) >= x_q) >= c``. Since ``x_(k) >= x_q``
    exactly when fewer than ``k`` of the ``n`` samples fall below ``x_q``, and that count is
    ``Binomial(n, q)`` for any continuous distribution,

        ``P(x_(k) >= x_q) = P(Binomial(n, q) <= k - 1) = sum_{j<k} C(n, j) q^j (1 - q)^(n - j)``

    (David & Nagaraja sec. 7.1). For a lower bound: the largest ``k`` with ``P(x_(k) <= x_q) =
    P(Binomial(n, q) >= k) >= c``. The bound is distribution-free; for a discrete distribution the
    coverage is at least the one stated.

    Parameters
    ----------
    n : int
        Sample size (>= 1).
    percentile : float
        The percentile to bound [%], in (0, 100).
    confidence : float
        Confidence level, in (0, 1).
    side : {"upper", "lower"}
        Which one-sided bound.

    Returns
    -------
    OrderStatistic
        ``k`` (rank from the smallest) and ``rank_from_top``, the exact coverage, and the samples a
        bound needs at all; ``k`` is None, with a message giving that sample size, when ``n`` is
        too small.
    """
    stats = _scipy_stats()
    n = check_count(n, "n")
    p = check_percentile(percentile)
    c = check_confidence(confidence)
    check_choice(side, SIDES, "side")
    q = p / 100.0
    if side == "upper":
        k = _upper_rank(n, q, c)
        coverage = None if k is None else float(stats.binom.cdf(k - 1, n, q))
        needed = _sample_size(1.0 - q, c, 1)
        extreme, relation = "largest", "from above"
    else:
        k = _lower_rank(n, q, c)
        coverage = None if k is None else float(stats.binom.sf(k - 1, n, q))
        needed = _sample_size(q, c, 1)
        extreme, relation = "smallest", "from below"
    if k is None:
        message = (f"no order statistic of {n} samples bounds the {format_percent(p)}th percentile {relation} at "
                   f"{format_percent(100 * c)} % confidence: the {extreme} sample does from {needed} samples")
    else:
        rank = (f"{_ordinal(n - k + 1)}largest" if 2 * k > n else f"{_ordinal(k)}smallest")
        message = (f"x_({k}) of {n} (the {rank}) bounds the {format_percent(p)}th percentile {relation} with "
                   f"confidence {format_percent(100 * coverage, 4)} % (asked {format_percent(100 * c)} %)")
    return OrderStatistic(side=side, n=n, percentile=p, confidence=c, k=k, coverage=coverage,
                          samples_needed=needed, message=message)


@dataclass(frozen=True, repr=False)
class WilksPlan:
    """A sample size for a distribution-free upper bound of a percentile.

    Attributes
    ----------
    percentile : float
        The percentile bounded [%].
    confidence : float
        The confidence asked for (fraction).
    rank : int
        Which sample is the bound, counted from the largest (1: the largest).
    n : int
        The smallest sample size for which the ``rank``-th largest sample is an upper bound of the
        percentile at ``confidence``.
    coverage : float
        The exact ``P(x_(n - rank + 1) >= x_q)`` at that ``n`` (>= ``confidence``).
    """

    percentile: float
    confidence: float
    rank: int
    n: int
    coverage: float

    @property
    def k(self) -> int:
        """Rank from the smallest of the bounding sample, ``n - rank + 1``."""
        return self.n - self.rank + 1

    def to_dict(self) -> dict:
        return {"percentile": self.percentile, "confidence": self.confidence, "rank": self.rank,
                "n": self.n, "k": self.k, "coverage": self.coverage}

    def __repr__(self) -> str:
        return (f"WilksPlan({self.n} samples: the {_ordinal(self.rank)}largest bounds the "
                f"{format_percent(self.percentile)}th percentile with confidence {format_percent(100 * self.coverage, 4)} % "
                f"(asked {format_percent(100 * self.confidence)} %))")


def wilks_sample_size(percentile, confidence, rank=1) -> WilksPlan:
    """Samples needed so that the ``rank``-th largest is an upper bound of a percentile.

    The ``r``-th largest of ``n`` samples is at least the ``q``-quantile when at least ``r``
    samples fall above it, an event of probability ``P(Binomial(n, 1 - q) >= r)``; the plan is the
    smallest ``n`` for which that reaches ``confidence`` ``c``. For ``r = 1`` this is Wilks'
    formula ``1 - q^n >= c``, ``n = ceil(ln(1 - c) / ln q)`` (Wilks 1941): 59 samples for
    95 % / 95 %, 230 for 99 % / 90 %. A larger ``r`` costs samples and gives a less extreme,
    less noisy bound.

    Parameters
    ----------
    percentile : float
        The percentile to bound [%], in (0, 100).
    confidence : float
        Confidence level, in (0, 1).
    rank : int
        The bounding sample, counted from the largest (>= 1).

    Returns
    -------
    WilksPlan
        The sample size ``n``, the bounding sample's rank ``k`` from the smallest, and the coverage
        achieved.
    """
    stats = _scipy_stats()
    p = check_percentile(percentile)
    c = check_confidence(confidence)
    r = check_count(rank, "rank")
    q = p / 100.0
    n = _sample_size(1.0 - q, c, r)
    return WilksPlan(percentile=p, confidence=c, rank=r, n=n,
                     coverage=float(stats.binom.cdf(n - r, n, q)))


# --- percentile estimate and bounds ------------------------------------------------------------

@dataclass(frozen=True, repr=False)
class PercentileBound:
    """A percentile of a sample with its distribution-free one-sided confidence bounds.

    Attributes
    ----------
    percentile : float
        The percentile [%].
    confidence : float
        The confidence of each one-sided bound (fraction). ``lower`` and ``upper`` together form a
        two-sided interval of confidence ``2 confidence - 1``.
    n : int
        Samples used (with ``failed="worst"``, failed samples included).
    n_failed : int
        NaN (failed) samples in the input.
    failed : str
        The failure policy, one of :data:`FAILED_POLICIES`.
    estimate : float
        Point estimate, ``numpy.percentile`` with linear interpolation [unit of the sample]; inf
        when it falls among failed samples counted as worst.
    upper : float or None
        ``x_(k)`` with ``P(x_(k) >= x_q) >= confidence`` [unit of the sample]; None when ``n`` is
        too small (see ``upper_order.message``), inf when it falls on a failed sample.
    lower : float or None
        ``x_(k)`` with ``P(x_(k) <= x_q) >= confidence``, or None.
    upper_order, lower_order : OrderStatistic
        Which order statistics were used (``k``, ``n``, coverage, samples needed).
    warnings : tuple of str
    """

    percentile: float
    confidence: float
    n: int
    n_failed: int
    failed: str
    estimate: float
    upper: float | None
    lower: float | None
    upper_order: OrderStatistic
    lower_order: OrderStatistic
    warnings: tuple[str, ...]

    def to_dict(self) -> dict:
        return {"percentile": self.percentile, "confidence": self.confidence, "n": self.n,
                "n_failed": self.n_failed, "failed": self.failed, "estimate": self.estimate,
                "upper": self.upper, "lower": self.lower,
                "upper_order": self.upper_order.to_dict(),
                "lower_order": self.lower_order.to_dict(),
                "warnings": list(self.warnings)}

    def __repr__(self) -> str:
        def fmt(v):
            return "none" if v is None else f"{v:.6g}"

        lines = [f"PercentileBound({format_percent(self.percentile)}th percentile of {self.n} samples "
                 f"({self.n_failed} failed, {self.failed}): estimate {self.estimate:.6g}",
                 f"  upper {fmt(self.upper)}: {self.upper_order.message}",
                 f"  lower {fmt(self.lower)}: {self.lower_order.message}"]
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines) + ")"


def percentile_bound(values, percentile, confidence, *, failed: str = "exclude") -> PercentileBound:
    """A percentile's point estimate and its order-statistic confidence bounds.

    The upper bound is the smallest order statistic ``x_(k)`` with ``P(x_(k) >= x_q) >=
    confidence``, ``P(x_(k) >= x_q) = P(Binomial(n, q) < k)`` (see
    :func:`bound_order_statistic`): "the ``q``-quantile of sigma is below ``upper`` with
    ``confidence``", whatever sigma's distribution. The sign-off "sigma stays under a tolerance in
    99.73 % of flights with 90 % confidence" holds when ``upper <= tolerance`` at
    ``percentile=99.73, confidence=0.9``; :func:`exceedance_probability` reaches the same verdict
    through Clopper-Pearson.

    Parameters
    ----------
    values : array_like, shape (n,)
        The sample [any unit; rad for sigma]; NaN marks a failed or rejected sample.
    percentile : float
        The percentile [%], in (0, 100).
    confidence : float
        Confidence of each one-sided bound, in (0, 1).
    failed : {"exclude", "worst"}
        "exclude" leaves NaN samples out (and warns); "worst" counts them as larger than every
        value, so a bound that lands on one is inf.

    Returns
    -------
    PercentileBound
        The estimate, ``upper`` and ``lower`` (None when too few samples, with the samples needed)
        and the order statistics used.
    """
    p = check_percentile(percentile)
    c = check_confidence(confidence)
    x, n_failed, warnings = _tail_sample(values, failed)
    n = x.size
    up = bound_order_statistic(n, p, c, "upper")
    lo = bound_order_statistic(n, p, c, "lower")
    with np.errstate(invalid="ignore"):
        # Interpolating between inf entries (failed samples counted as worst) gives NaN: it is inf.
        estimate = float(np.percentile(x, p))
    if math.isnan(estimate):
        estimate = math.inf
    upper = None if up.k is None else float(x[up.k - 1])
    lower = None if lo.k is None else float(x[lo.k - 1])
    if upper is not None and math.isinf(upper):
        warnings.append("the upper bound falls on a failed sample counted as worst: it is inf")
    warnings += _percentile_warnings(p)
    return PercentileBound(percentile=p, confidence=c, n=n, n_failed=n_failed, failed=failed,
                           estimate=estimate, upper=upper, lower=lower, upper_order=up,
                           lower_order=lo, warnings=tuple(warnings))


# --- probability of exceeding a tolerance ------------------------------------------------------

@dataclass(frozen=True, repr=False)
class ExceedanceProbability:
    """The probability that a sample value exceeds a tolerance, with exact confidence bounds.

    Attributes
    ----------
    tolerance : float
        The tolerance [unit of the sample].
    confidence : float
        Confidence of the two-sided ``interval`` and of the one-sided ``upper`` (fraction).
    n, n_failed, failed : int, int, str
        Samples used and NaN (failed) samples in the input, and the failure policy (as in
        :class:`PercentileBound`).
    exceedances : int
        Samples strictly above the tolerance (with ``failed="worst"``, failed samples too).
    estimate : float
        ``exceedances / n``.
    interval : tuple of float
        Two-sided Clopper-Pearson interval: ``(B^-1((1 - c)/2; k, n - k + 1),
        B^-1((1 + c)/2; k + 1, n - k))``, 0 and 1 at the ends ``k = 0`` and ``k = n``.
    upper : float
        One-sided Clopper-Pearson upper bound, ``B^-1(c; k + 1, n - k)`` (1 when ``k = n``);
        with no exceedance ``1 - (1 - c)^(1/n)``.
    warnings : tuple of str
    """

    tolerance: float
    confidence: float
    n: int
    n_failed: int
    failed: str
    exceedances: int
    estimate: float
    interval: tuple[float, float]
    upper: float
    warnings: tuple[str, ...]

    def to_dict(self) -> dict:
        return {"tolerance": self.tolerance, "confidence": self.confidence, "n": self.n,
                "n_failed": self.n_failed, "failed": self.failed, "exceedances": self.exceedances,
                "estimate": self.estimate, "interval": list(self.interval), "upper": self.upper,
                "warnings": list(self.warnings)}

    def __repr__(self) -> str:
        lines = [f"ExceedanceProbability({self.exceedances} of {self.n} samples above "
                 f"{self.tolerance:.6g} ({self.n_failed} failed, {self.failed}): "
                 f"{self.estimate:.4g}, {format_percent(100 * self.confidence)} % interval "
                 f"[{self.interval[0]:.4g}, {self.interval[1]:.4g}], upper bound {self.upper:.4g}"]
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines) + ")"


def exceedance_probability(values, tolerance, confidence, *,
                           failed: str = "exclude") -> ExceedanceProbability:
    """The probability of exceeding a tolerance, with Clopper-Pearson confidence bounds.

    The number of samples above the tolerance is ``Binomial(n, P)``; the Clopper-Pearson bounds
    invert the binomial exactly (Clopper & Pearson 1934), via
    ``scipy.stats.binomtest(...).proportion_ci(method="exact")``, so their coverage is at least
    ``confidence`` for every ``P``. The sign-off "sigma stays under the tolerance in 99.73 % of
    flights with 90 % confidence" holds when ``upper <= 1 - 0.9973`` at ``confidence=0.9``, the
    same verdict as ``percentile_bound(values, 99.73, 0.9).upper <= tolerance``.

    Parameters
    ----------
    values : array_like, shape (n,)
        The sample [any unit; rad for sigma]; NaN marks a failed or rejected sample.
    tolerance : float
        The tolerance [unit of ``values``]; a sample exceeds it when strictly greater.
    confidence : float
        Confidence level, in (0, 1).
    failed : {"exclude", "worst"}
        "exclude" leaves NaN samples out (and warns); "worst" counts them as exceedances.

    Returns
    -------
    ExceedanceProbability
        The count, the estimate, the two-sided interval and the one-sided upper bound.
    """
    stats = _scipy_stats()
    tol = check_real(tolerance, "tolerance")
    c = check_confidence(confidence)
    x, n_failed, warnings = _tail_sample(values, failed)
    n = int(x.size)
    k = int(np.count_nonzero(x > tol))
    two_sided = stats.binomtest(k, n).proportion_ci(confidence_level=c, method="exact")
    one_sided = stats.binomtest(k, n, alternative="less").proportion_ci(
        confidence_level=c, method="exact")
    return ExceedanceProbability(
        tolerance=tol, confidence=c, n=n, n_failed=n_failed, failed=failed, exceedances=k,
        estimate=k / n, interval=(float(two_sided.low), float(two_sided.high)),
        upper=float(one_sided.high), warnings=tuple(warnings))
