"""Which order statistic of ``n`` samples bounds a quantile, and how many samples a bound needs:
the distribution-free binomial arithmetic under every percentile bound (Wilks 1941; David &
Nagaraja sec. 7.1). No sample enters here, only ``n``, a probability and a confidence;
``montecarlo.statistics`` applies the ranks to a sample.

- :func:`bound_order_statistic`: the rank ``k`` whose ``x_(k)`` is a one-sided confidence bound of
  the ``probability``-quantile.
- :func:`wilks_sample_size`: the smallest ``n`` for which the ``rank``-th largest sample is an
  upper bound.

``probability`` (the quantile's level) and ``confidence`` are fractions in (0, 1) (``0.9973`` for
the 3-sigma level, ``0.9`` for 90 %), as everywhere in the Python API; text shows them in percent
(``spinopt.text.percent_text``), and ``to_dict`` keeps its ``percentile`` key in percent.

References
----------
.. [1] S. S. Wilks, "Determination of sample sizes for setting tolerance limits", Ann. Math.
   Statist. 12(1):91-96, 1941.
.. [2] H. A. David and H. N. Nagaraja, "Order Statistics", 3rd ed., Wiley, 2003, sec. 7.1
   (distribution-free confidence intervals for quantiles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..checks import check_choice, check_fraction, check_whole_number
from ..text import percent, percent_text

SIDES = ("upper", "lower")


def scipy_stats():
    """``scipy.stats``, imported on first use, by the functions that use it: it takes about a
    second to load (more on a busy machine), which importing this module (every result type and
    the command line do) should not cost."""
    from scipy import stats

    return stats



def ordinal(r: int) -> str:
    """'' for 1 (the largest), '2nd ', '3rd ', '4th ', ... for the rest."""
    if r == 1:
        return ""
    suffix = "th" if 10 <= r % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(r % 10, "th")
    return f"{r}{suffix} "



def _upper_rank(n: int, q: float, c: float) -> int | None:
    """Smallest k in 1..n with P(Binomial(n, q) < k) >= c, or None."""
    stats = scipy_stats()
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
    stats = scipy_stats()
    k = min(max(int(stats.binom.ppf(1.0 - c, n, q)), 1), n)
    while k < n and stats.binom.sf(k, n, q) >= c:
        k += 1
    while k >= 1 and stats.binom.sf(k - 1, n, q) < c:
        k -= 1
    return k if k >= 1 else None


def _sample_size(p: float, c: float, r: int) -> int:
    """Smallest n with P(Binomial(n, p) >= r) >= c: at least r of n samples fall in a tail of
    probability p, with probability c."""
    stats = scipy_stats()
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
        confidence``, with ``x_q`` the true ``probability``-quantile.
    n : int
        Sample size.
    probability : float
        The level of the quantile bounded (fraction: 0.9973 for the 99.73th percentile).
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
    probability: float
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
        return {"side": self.side, "n": self.n, "percentile": percent(self.probability),
                "confidence": self.confidence, "k": self.k, "rank_from_top": self.rank_from_top,
                "coverage": self.coverage, "samples_needed": self.samples_needed,
                "message": self.message}

    def __repr__(self) -> str:
        return f"OrderStatistic({self.message})"


def bound_order_statistic(n, probability, confidence, side: str = "upper") -> OrderStatistic:
    """The order statistic of ``n`` samples that bounds the ``probability``-quantile at a confidence.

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
    probability : float
        The level ``q`` of the quantile to bound, a fraction in (0, 1) (0.9973 for the 99.73th
        percentile).
    confidence : float
        Confidence level, a fraction in (0, 1).
    side : {"upper", "lower"}
        Which one-sided bound.

    Returns
    -------
    OrderStatistic
        ``k`` (rank from the smallest) and ``rank_from_top``, the exact coverage, and the samples a
        bound needs at all; ``k`` is None, with a message giving that sample size, when ``n`` is
        too small.
    """
    stats = scipy_stats()
    n = check_whole_number(n, "n", 1)
    q = check_fraction(probability, "probability")
    c = check_fraction(confidence, "confidence")
    check_choice(side, SIDES, "side")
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
        message = (f"no order statistic of {n} samples bounds the {percent_text(q)}th percentile {relation} at "
                   f"{percent_text(c)} % confidence: the {extreme} sample does from {needed} samples")
    else:
        rank = (f"{ordinal(n - k + 1)}largest" if 2 * k > n else f"{ordinal(k)}smallest")
        message = (f"x_({k}) of {n} (the {rank}) bounds the {percent_text(q)}th percentile {relation} with "
                   f"confidence {percent_text(coverage, 4)} % (asked {percent_text(c)} %)")
    return OrderStatistic(side=side, n=n, probability=q, confidence=c, k=k, coverage=coverage,
                          samples_needed=needed, message=message)


@dataclass(frozen=True, repr=False)
class WilksPlan:
    """A sample size for a distribution-free upper bound of a percentile.

    Attributes
    ----------
    probability : float
        The level of the quantile bounded (fraction).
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

    probability: float
    confidence: float
    rank: int
    n: int
    coverage: float

    @property
    def k(self) -> int:
        """Rank from the smallest of the bounding sample, ``n - rank + 1``."""
        return self.n - self.rank + 1

    def to_dict(self) -> dict:
        return {"percentile": percent(self.probability), "confidence": self.confidence, "rank": self.rank,
                "n": self.n, "k": self.k, "coverage": self.coverage}

    def __repr__(self) -> str:
        return (f"WilksPlan({self.n} samples: the {ordinal(self.rank)}largest bounds the "
                f"{percent_text(self.probability)}th percentile with confidence {percent_text(self.coverage, 4)} % "
                f"(asked {percent_text(self.confidence)} %))")


def wilks_sample_size(probability, confidence, rank=1) -> WilksPlan:
    """Samples needed so that the ``rank``-th largest is an upper bound of a percentile.

    The ``r``-th largest of ``n`` samples is at least the ``q``-quantile when at least ``r``
    samples fall above it, an event of probability ``P(Binomial(n, 1 - q) >= r)``; the plan is the
    smallest ``n`` for which that reaches ``confidence`` ``c``. For ``r = 1`` this is Wilks'
    formula ``1 - q^n >= c``, ``n = ceil(ln(1 - c) / ln q)`` (Wilks 1941): 59 samples for
    95 % / 95 %, 230 for 99 % / 90 %. A larger ``r`` costs samples and gives a less extreme,
    less noisy bound.

    Parameters
    ----------
    probability : float
        The level ``q`` of the quantile to bound, a fraction in (0, 1).
    confidence : float
        Confidence level, a fraction in (0, 1).
    rank : int
        The bounding sample, counted from the largest (>= 1).

    Returns
    -------
    WilksPlan
        The sample size ``n``, the bounding sample's rank ``k`` from the smallest, and the coverage
        achieved.
    """
    stats = scipy_stats()
    q = check_fraction(probability, "probability")
    c = check_fraction(confidence, "confidence")
    r = check_whole_number(rank, "rank", 1)
    n = _sample_size(1.0 - q, c, r)
    return WilksPlan(probability=q, confidence=c, rank=r, n=n,
                     coverage=float(stats.binom.cdf(n - r, n, q)))
