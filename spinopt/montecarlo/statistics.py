"""The statistics a Monte Carlo result is signed off on: pure NumPy/SciPy, no model code.

A sign-off reads like "sigma at burnout stays under 0.5 deg in 99.73 % of flights, with 90 %
confidence". This module gives the pieces of such a statement:

- :func:`summarize`: mean, standard deviation, median and range of a sample.
- :func:`percentile_bound`: a percentile's point estimate and its distribution-free one-sided
  confidence bounds from order statistics (Wilks 1941); ``montecarlo.order_statistics`` gives the
  ranks: :func:`bound_order_statistic` says which order statistic of ``n`` samples is the bound,
  :func:`wilks_sample_size` how many samples a bound needs (both importable from here too).
- :func:`exceedance_probability`: the probability of exceeding a tolerance, with exact
  (Clopper-Pearson) confidence bounds.

Which input drives the spread (Sobol' indices, the linear surrogate's exact shares) is in
``montecarlo.sensitivity``.

Conventions, the same in every function:

- ``probability`` (the level of the percentile) and ``confidence`` are fractions in (0, 1)
  (``0.9973`` for the 3-sigma level, ``0.9`` for 90 %), as everywhere in the Python API; text
  shows them in percent (``spinopt.text.percent_text``) and ``to_dict`` keeps the key
  ``percentile`` in percent, as the files and the command line's JSON write it.
- A sample is a 1-D array of floats in any unit (spinopt keeps SI inside, so rad for sigma); the
  statistics come back in the same unit. NaN marks a failed or rejected sample: it is excluded
  and counted (``n_failed``), or, with ``failed="worst"``, counted as worse than every value.
- Bad arguments raise :class:`spinopt.errors.SpinoptError`; a statistic that the data cannot give
  (too few samples for a bound) is a result with ``None`` and a message.

References
----------
.. [1] S. S. Wilks, "Determination of sample sizes for setting tolerance limits", Ann. Math.
   Statist. 12(1):91-96, 1941.
.. [2] C. J. Clopper and E. S. Pearson, "The use of confidence or fiducial limits illustrated in
   the case of the binomial", Biometrika 26(4):404-413, 1934.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import check_choice, check_fraction, check_real
from ..errors import SpinoptError
from ..text import percent, percent_text
from .order_statistics import OrderStatistic, WilksPlan, bound_order_statistic, scipy_stats, wilks_sample_size

__all__ = ["FAILED_POLICIES", "ExceedanceProbability", "OrderStatistic", "PercentileBound", "Summary",
           "WilksPlan", "bound_order_statistic", "exceedance_probability", "percentile_bound",
           "summarize", "wilks_sample_size"]

#: How a NaN (failed or rejected) sample enters a tail statistic: left out, or counted as worse
#: than every value. "exclude" is right for samples rejected as outside the dispersion model;
#: "worst" is the conservative reading when a failure may be a flight that went badly.
FAILED_POLICIES = ("exclude", "worst")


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


# --- percentile estimate and bounds ------------------------------------------------------------

@dataclass(frozen=True, repr=False)
class PercentileBound:
    """A percentile of a sample with its distribution-free one-sided confidence bounds.

    Attributes
    ----------
    probability : float
        The level of the percentile (fraction: 0.9973 for the 99.73th).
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

    probability: float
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
        return {"percentile": percent(self.probability), "confidence": self.confidence, "n": self.n,
                "n_failed": self.n_failed, "failed": self.failed, "estimate": self.estimate,
                "upper": self.upper, "lower": self.lower,
                "upper_order": self.upper_order.to_dict(),
                "lower_order": self.lower_order.to_dict(),
                "warnings": list(self.warnings)}

    def __repr__(self) -> str:
        def fmt(v):
            return "none" if v is None else f"{v:.6g}"

        lines = [f"PercentileBound({percent_text(self.probability)}th percentile of {self.n} samples "
                 f"({self.n_failed} failed, {self.failed}): estimate {self.estimate:.6g}",
                 f"  upper {fmt(self.upper)}: {self.upper_order.message}",
                 f"  lower {fmt(self.lower)}: {self.lower_order.message}"]
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines) + ")"


def percentile_bound(values, probability, confidence, *, failed: str = "exclude") -> PercentileBound:
    """A percentile's point estimate and its order-statistic confidence bounds.

    The upper bound is the smallest order statistic ``x_(k)`` with ``P(x_(k) >= x_q) >=
    confidence``, ``P(x_(k) >= x_q) = P(Binomial(n, q) < k)`` (see
    :func:`bound_order_statistic`): "the ``q``-quantile of sigma is below ``upper`` with
    ``confidence``", whatever sigma's distribution. The sign-off "sigma stays under a tolerance in
    99.73 % of flights with 90 % confidence" holds when ``upper <= tolerance`` at
    ``probability=0.9973, confidence=0.9``; :func:`exceedance_probability` reaches the same verdict
    through Clopper-Pearson.

    Parameters
    ----------
    values : array_like, shape (n,)
        The sample [any unit; rad for sigma]; NaN marks a failed or rejected sample.
    probability : float
        The level ``q`` of the percentile, a fraction in (0, 1) (0.9973 for the 99.73th).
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
    q = check_fraction(probability, "probability")
    c = check_fraction(confidence, "confidence")
    x, n_failed, warnings = _tail_sample(values, failed)
    n = x.size
    up = bound_order_statistic(n, q, c, "upper")
    lo = bound_order_statistic(n, q, c, "lower")
    with np.errstate(invalid="ignore"):
        # Interpolating between inf entries (failed samples counted as worst) gives NaN: it is inf.
        estimate = float(np.quantile(x, q))
    if math.isnan(estimate):
        estimate = math.inf
    upper = None if up.k is None else float(x[up.k - 1])
    lower = None if lo.k is None else float(x[lo.k - 1])
    if upper is not None and math.isinf(upper):
        warnings.append("the upper bound falls on a failed sample counted as worst: it is inf")
    return PercentileBound(probability=q, confidence=c, n=n, n_failed=n_failed, failed=failed,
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
                 f"{self.estimate:.4g}, {percent_text(self.confidence)} % interval "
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
    same verdict as ``percentile_bound(values, 0.9973, 0.9).upper <= tolerance``.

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
    stats = scipy_stats()
    tol = check_real(tolerance, "tolerance")
    c = check_fraction(confidence, "confidence")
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
