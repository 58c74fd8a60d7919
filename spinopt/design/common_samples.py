"""The common random numbers of a probabilistic design: one fixed set of samples, the sign-off
statistic on them, and the rule by which they grow.

Both designs with ``combine: probability`` (``design.probabilistic`` in flat space and
``design.orbit_design`` in orbit) show the ``probability`` quantile at the ``confidence`` by the
order statistic that bounds it (``montecarlo.bound_order_statistic``) on samples that stay the
same from one trial spin or scale to the next, so the statistic is a continuous function of them.
"""

from __future__ import annotations

import math

import numpy as np

from ..montecarlo import SampleSet, bound_order_statistic
from ..problem import Problem

DEFAULT_DESIGN_SAMPLES = 4000
BISECTION_RTOL = 1e-9
# design.precision: after a verified answer, the confidence bound's margin is costed as the spin
# (or scale) between the bound and the percentile's point estimate meeting the tolerance, from the
# estimate's slope over MARGIN_STEP either side. The margin may take MARGIN_SHARE of the precision:
# the point estimate's own sampling error, at the same confidence, is as large, and the answer is
# to be within the precision of the true requirement (measured on scout_probabilistic.yaml: with
# the whole precision to the margin, seeds 1 to 5 answered within 2.2 % of each other). While it
# costs more, the samples grow (the margin shrinks as 1/sqrt(n)) by SAMPLES_SAFETY times the square
# of the excess (between SAMPLES_GROWTH), up to MAX_DESIGN_SAMPLES
MARGIN_STEP = 0.01
MARGIN_SHARE = 0.5
SAMPLES_SAFETY = 1.5
SAMPLES_GROWTH = (2.0, 32.0)
MAX_DESIGN_SAMPLES = 1_000_000


def grown_samples(n: int, cost: float, precision: float) -> int | None:
    """The samples for a margin that costs ``cost`` (a fraction of the answer) at ``n`` samples,
    against ``design.precision``: ``SAMPLES_SAFETY`` times the square of the excess over
    ``MARGIN_SHARE`` of it, between ``SAMPLES_GROWTH``; None at ``MAX_DESIGN_SAMPLES`` already."""
    if n >= MAX_DESIGN_SAMPLES:
        return None
    lo, hi = SAMPLES_GROWTH
    wanted = MARGIN_SHARE * precision
    factor = min(hi, max(lo, SAMPLES_SAFETY * (cost / wanted) ** 2)) if math.isfinite(cost) else hi
    return min(MAX_DESIGN_SAMPLES, math.ceil(n * factor))


def bisect_bracket(broken, bad: float, good: float) -> float:
    """The end of the bracket that meets the target, after bisecting [bad, good] (either order)
    down to ``BISECTION_RTOL``: the statistic is continuous in the spin and the scale (an order
    statistic of continuous functions on fixed samples), and bisection keeps the end that holds."""
    while abs(good - bad) > BISECTION_RTOL * max(abs(good), abs(bad)):
        mid = 0.5 * (bad + good)
        if broken(mid):
            bad = mid
        else:
            good = mid
    return good


class CommonSamples:
    """The fixed samples of the design (``montecarlo.SampleSet``) and the statistic on them."""

    def __init__(self, problem: Problem, n: int, seed: int, spin_range: tuple[float, float]):
        self.samples = SampleSet(problem, n, seed, spin_range)
        self.spec = problem.design
        self.n = n
        mc = problem.monte_carlo
        self.exceed = mc is not None and mc.rejected == "exceed"

    def rows(self, factors: np.ndarray | None) -> tuple[np.ndarray, object]:
        """The samples that pass the physical screen with magnitudes times ``factors``."""
        return self.samples.physical(factors)

    def _values(self, sigma: np.ndarray) -> np.ndarray:
        """The kept values: with ``monte_carlo.rejected: exceed`` the rejected samples count as
        exceeding every sample (+inf), else they are left out."""
        if self.exceed and len(sigma) < self.n:
            return np.concatenate([sigma, np.full(self.n - len(sigma), np.inf)])
        return sigma

    def estimate(self, sigma: np.ndarray) -> float:
        """The percentile's point estimate (``numpy.quantile``) [rad] (inf when none is kept)."""
        values = self._values(sigma)
        if len(values) == 0:
            return math.inf
        with np.errstate(invalid="ignore"):
            out = float(np.quantile(values, self.spec.probability))
        return math.inf if math.isnan(out) else out

    def sigma(self, spin: float, factors: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The screened samples (their indices) and their linear-surrogate sigma [rad] at nominal
        spin ``spin`` [rad/s], magnitudes times ``factors``."""
        return self.samples.linear_sigma(spin, factors)

    def bound(self, sigma: np.ndarray) -> float:
        """The order statistic that bounds the quantile at the confidence [rad] (inf when every
        sample is rejected, e.g. magnitudes scaled past the small-angle limit)."""
        values = self._values(sigma)
        if len(values) == 0:
            return math.inf
        order = bound_order_statistic(len(values), self.spec.probability, self.spec.confidence)
        if order.k is None:  # too many samples rejected here for a bound: count it as broken
            return math.inf
        return float(np.partition(values, order.k - 1)[order.k - 1])


__all__ = ["CommonSamples", "bisect_bracket", "grown_samples"]
