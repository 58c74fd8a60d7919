"""The distributions of dispersed inputs: each maps a uniform ``u`` in (0, 1) to a value by its
inverse CDF (``Distribution.ppf``, vectorised), which is how ``spinopt.montecarlo.sampling`` draws
reproducible samples; with its extremes at ``EXTREME_PROBABILITY`` from either end (the load-time
rules of ``spinopt.dispersions``), its moments and its description for messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .options import DISTRIBUTIONS
from .units import format_number

# The load-time rules judge a distribution by its values at this probability from either end: the
# one-sided tail of a normal beyond 5 standard deviations (a sample that lands past it is
# rejected when drawn, and reported). 2.9e-7: once in 3.5 million samples.
EXTREME_Z = 5.0
EXTREME_PROBABILITY = 0.5 * math.erfc(EXTREME_Z / math.sqrt(2.0))
# A truncated normal must keep at least this probability between its bounds, or its inverse CDF
# cannot be computed in double precision.
MIN_TRUNCATED_MASS = 1e-9
FULL_TURN = 2.0 * math.pi


def _ndtri(u):
    from scipy.special import ndtri  # scipy.special on first draw: loading a file stays fast

    return ndtri(u)


def _ndtr(x):
    from scipy.special import ndtr

    return ndtr(x)


def _phi(x: float) -> float:
    return 0.0 if math.isinf(x) else math.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)


def _normal_mass(a: float, b: float) -> float:
    """P(a < Z < b) for a standard normal, accurate in either tail."""
    if a > 0:
        return 0.5 * (math.erfc(a / math.sqrt(2.0)) - math.erfc(b / math.sqrt(2.0)))
    return 0.5 * (math.erfc(-b / math.sqrt(2.0)) - math.erfc(-a / math.sqrt(2.0)))


@dataclass(frozen=True)
class Distribution:
    """One input's distribution [SI unit of the input, or a dimensionless factor].

    ``kind`` is one of ``DISTRIBUTIONS``; the fields it uses: ``normal`` (``mean``, ``std``,
    optional ``truncate`` = (low, high)), ``uniform`` (``low``, ``high``), ``rayleigh`` (``scale``,
    the standard deviation of each of two independent normal components), ``lognormal``
    (``median``, ``log_std`` = the standard deviation of the natural log), ``fixed`` (``value``).
    """

    kind: str
    mean: float = 0.0
    std: float = 0.0
    low: float = 0.0
    high: float = 0.0
    scale: float = 0.0
    median: float = 0.0
    log_std: float = 0.0
    value: float = 0.0
    truncate: tuple[float, float] | None = None

    def _standard_bounds(self) -> tuple[float, float]:
        lo, hi = self.truncate if self.truncate is not None else (-math.inf, math.inf)
        return (lo - self.mean) / self.std, (hi - self.mean) / self.std

    def ppf(self, u) -> np.ndarray:
        """The inverse CDF at ``u`` (array in (0, 1)), vectorised [unit of the input]."""
        u = np.asarray(u, dtype=float)
        if self.kind == "normal":
            if self.truncate is None:
                return self.mean + self.std * _ndtri(u)
            a, b = self._standard_bounds()
            if a > 0:  # the interval lies in the upper tail: work with survival probabilities
                sa, sb = _ndtr(-a), _ndtr(-b)
                z = -_ndtri(sa - u * (sa - sb))
            else:
                ca_, cb = _ndtr(a), _ndtr(b)
                z = _ndtri(ca_ + u * (cb - ca_))
            lo, hi = self.truncate
            return np.clip(self.mean + self.std * z, lo, hi)
        if self.kind == "uniform":
            return self.low + (self.high - self.low) * u
        if self.kind == "rayleigh":
            return self.scale * np.sqrt(-2.0 * np.log1p(-u))
        if self.kind == "lognormal":
            return self.median * np.exp(self.log_std * _ndtri(u))
        if self.kind == "fixed":
            return np.full(u.shape, self.value)
        raise ValueError(f"unknown distribution {self.kind!r}; one of {', '.join(DISTRIBUTIONS)}")

    def extremes(self) -> tuple[float, float]:
        """The values at ``EXTREME_PROBABILITY`` from each end (the bounds where bounded)."""
        if self.kind == "normal":
            lo, hi = self.mean - EXTREME_Z * self.std, self.mean + EXTREME_Z * self.std
            if self.truncate is not None:
                lo, hi = max(lo, self.truncate[0]), min(hi, self.truncate[1])
            return lo, hi
        if self.kind == "uniform":
            return self.low, self.high
        if self.kind == "rayleigh":
            return 0.0, self.scale * math.sqrt(-2.0 * math.log(EXTREME_PROBABILITY))
        if self.kind == "lognormal":
            return (self.median * math.exp(-EXTREME_Z * self.log_std),
                    self.median * math.exp(EXTREME_Z * self.log_std))
        return self.value, self.value

    def moments(self) -> tuple[float, float]:
        """``(E[x], E[x^2])`` in closed form [unit, unit^2]."""
        if self.kind == "normal":
            if self.truncate is None:
                return self.mean, self.mean**2 + self.std**2
            a, b = self._standard_bounds()
            z = _normal_mass(a, b)
            pa, pb = _phi(a), _phi(b)
            ta = 0.0 if math.isinf(a) else a * pa
            tb = 0.0 if math.isinf(b) else b * pb
            m = (pa - pb) / z
            mean = self.mean + self.std * m
            var = self.std**2 * (1.0 + (ta - tb) / z - m * m)
            return mean, var + mean * mean
        if self.kind == "uniform":
            lo, hi = self.low, self.high
            return 0.5 * (lo + hi), (lo * lo + lo * hi + hi * hi) / 3.0
        if self.kind == "rayleigh":
            return self.scale * math.sqrt(math.pi / 2.0), 2.0 * self.scale**2
        if self.kind == "lognormal":
            return (self.median * math.exp(0.5 * self.log_std**2),
                    self.median**2 * math.exp(2.0 * self.log_std**2))
        return self.value, self.value**2

    def scaled(self, factor: float) -> "Distribution":
        """The distribution of ``factor * x`` (every parameter with the input's unit scales)."""
        k = float(factor)
        return replace(self, mean=k * self.mean, std=k * self.std, low=k * self.low,
                       high=k * self.high, scale=k * self.scale, median=k * self.median,
                       value=k * self.value,
                       truncate=None if self.truncate is None else (k * self.truncate[0],
                                                                    k * self.truncate[1]))

    @property
    def is_uniform_turn(self) -> bool:
        """An azimuth uniform over a whole turn (the linear surrogate's exact shares need it)."""
        return self.kind == "uniform" and abs((self.high - self.low) - FULL_TURN) <= 1e-12 * FULL_TURN

    def describe(self, unit: str = "", factor: float = 1.0, relative: bool = False) -> str:
        """For messages and reports: values in ``unit`` (SI divided by ``factor``); a relative
        factor is shown as its spread in %."""
        def v(x, offset=False):
            if relative:
                return f"{format_number(100.0 * (x - (1.0 if offset else 0.0)))} %"
            return f"{format_number(x / factor)} {unit}".rstrip()

        if self.kind == "normal":
            text = f"normal(mean {v(self.mean, True)}, std {v(self.std)}"
            if self.truncate is not None:
                text += f", truncated to [{v(self.truncate[0], True)}, {v(self.truncate[1], True)}]"
            return text + ")"
        if self.kind == "uniform":
            return f"uniform({v(self.low, True)} to {v(self.high, True)})"
        if self.kind == "rayleigh":
            return f"rayleigh(scale {v(self.scale)})"
        if self.kind == "lognormal":
            return f"lognormal(median {v(self.median, True)}, log std {format_number(self.log_std)})"
        return f"fixed({v(self.value, True)})"

    def to_dict(self) -> dict:
        keys = {"normal": ("mean", "std"), "uniform": ("low", "high"), "rayleigh": ("scale",),
                "lognormal": ("median", "log_std"), "fixed": ("value",)}[self.kind]
        out = {"distribution": self.kind, **{k: getattr(self, k) for k in keys}}
        if self.truncate is not None:
            out["truncate"] = list(self.truncate)
        return out


UNIFORM_AZIMUTH = Distribution("uniform", low=0.0, high=FULL_TURN)
