"""Dispersions: the distributions a Monte Carlo draws the disturbances and the vehicle from.

A problem file's ``dispersions`` section gives each dispersed input a distribution; an input it
does not name keeps its nominal value (the ``disturbances`` section, the vehicle, the spin rate).
Its ``monte_carlo`` section says how many samples to draw, with which seed and model, and which
percentile to bound at which confidence. Both are read here into frozen SI dataclasses
(``Dispersions``, ``MonteCarloSpec``) by ``read_dispersions`` and ``read_monte_carlo``, which
``spinopt.problem`` calls with its reader, so every rule fails with the file, the key, the rule,
the value with its unit and the fix (``problems/README.md`` documents the keys).

- A disturbance (``DISTURBANCE_NAMES``) has a magnitude distribution [SI: rad, m, rad/s] and an
  azimuth distribution [rad], uniform on [0, 2 pi) unless given. ``rayleigh`` is the length of two
  independent normal components of standard deviation ``scale``; its azimuth is uniform by
  construction, so it takes none.
- The spin rate and the vehicle (``SCALE_NAMES``, the 6-DOF's run-time scale factors) disperse by a
  factor on their nominal, written as a relative spread in ``%``: ``thrust: {distribution: normal,
  std: 1 %}`` is a factor ``1 + 0.01 z`` on the whole thrust profile; ``burn_time`` stretches every
  profile in time; the spin factor multiplies the file's or the design's spin rate.

Each distribution maps a uniform ``u`` in (0, 1) to a value by its inverse CDF (``Distribution.ppf``,
vectorised; ``spinopt.distributions``), which is how ``spinopt.montecarlo.sampling`` draws reproducible samples.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields, make_dataclass, replace

from .distributions import (  # noqa: F401  (re-exported: they were defined here)
    EXTREME_PROBABILITY, EXTREME_Z, FULL_TURN, MIN_TRUNCATED_MASS, UNIFORM_AZIMUTH, Distribution,
    _normal_mass,
)
from .errors import ProblemError
from .options import (DEFAULT_CONFIDENCE, DEFAULT_PROBABILITY, DEFAULT_SAMPLES,
                      DEFAULT_SEED, DISTRIBUTIONS, MONTE_CARLO_MODELS, REJECTED_CHOICES, SCREEN_CHOICES)
from .text import from_percent, percent
from .units import echo, format_number
from .vehicle import DISTURBANCE_NAMES, SCALE_NAMES

# The spin and the vehicle's scale factors (``vehicle.SCALE_NAMES``) disperse as factors
RELATIVE_NAMES = ("spin_rate",) + SCALE_NAMES  # dispersed by a factor on their nominal
DISPERSION_KEYS = DISTURBANCE_NAMES + RELATIVE_NAMES

# Keys each distribution takes, for a magnitude and for a relative spread (None: not allowed).
MAGNITUDE_KEYS = {
    "normal": (("mean", "std"), ("truncate",)),
    "uniform": (("low", "high"), ()),
    "rayleigh": (("scale",), ()),
    "lognormal": (("median", "log_std"), ()),
    "fixed": (("value",), ()),
}
RELATIVE_KEYS = {
    "normal": (("std",), ("mean", "truncate")),
    "uniform": (("low", "high"), ()),
    "lognormal": (("log_std",), ()),
}
AZIMUTH_KEYS = {
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ()),
    "fixed": (("value",), ()),
}
RELATIVE_LABELS = {
    "spin_rate": "spin rate", "thrust": "thrust", "mass": "mass", "roll_inertia": "roll inertia",
    "transverse_inertia": "transverse inertia", "nozzle_distance": "nozzle distance",
    "burn_time": "burn time", "initial_speed": "initial speed",
}

_PERCENT = re.compile(r"\s*([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*%\s*")




@dataclass(frozen=True)
class DisturbanceDispersion:
    """A disturbance's magnitude [SI: rad, m or rad/s] and azimuth [rad] distributions."""

    magnitude: Distribution
    azimuth: Distribution = UNIFORM_AZIMUTH


class _DispersionSet:
    """The methods of ``Dispersions`` (its fields are derived: one per registry disturbance, then
    the spin rate and each vehicle scale)."""

    def disturbance(self, name: str) -> DisturbanceDispersion | None:
        return getattr(self, name)

    def factor(self, name: str) -> Distribution | None:
        """The spin-rate or vehicle-scale factor distribution ``name`` (``RELATIVE_NAMES``)."""
        return getattr(self, name)

    @property
    def names(self) -> tuple[str, ...]:
        """The dispersed inputs, in ``DISPERSION_KEYS`` order."""
        return tuple(f.name for f in fields(self) if getattr(self, f.name) is not None)

    @property
    def vehicle_names(self) -> tuple[str, ...]:
        """The dispersed vehicle scales (``SCALE_NAMES`` order)."""
        return tuple(n for n in SCALE_NAMES if getattr(self, n) is not None)

    def scaled(self, factors: dict[str, float]) -> "Dispersions":
        """These dispersions with each named disturbance's magnitude distribution times its factor."""
        out = {}
        for name, k in factors.items():
            d = self.disturbance(name)
            out[name] = replace(d, magnitude=d.magnitude.scaled(k))
        return replace(self, **out)

    def to_dict(self) -> dict:
        out = {}
        for name in self.names:
            entry = getattr(self, name)
            if isinstance(entry, DisturbanceDispersion):
                out[name] = {"magnitude": entry.magnitude.to_dict(), "azimuth": entry.azimuth.to_dict()}
            else:
                out[name] = {"factor": entry.to_dict()}
        return out


# The problem's ``dispersions`` section [SI]; ``None`` where an input is held nominal: a
# ``DisturbanceDispersion`` per disturbance, a factor ``Distribution`` (1 = nominal) for
# ``spin_rate`` and each of ``SCALE_NAMES``; fields in ``DISPERSION_KEYS`` order.
Dispersions = make_dataclass(
    "Dispersions", [(n, "DisturbanceDispersion | None", field(default=None)) for n in DISTURBANCE_NAMES]
    + [(n, "Distribution | None", field(default=None)) for n in RELATIVE_NAMES],
    bases=(_DispersionSet,), frozen=True)
Dispersions.__module__ = __name__
Dispersions.__doc__ = ("The problem's ``dispersions`` section [SI]; ``None`` where an input is held "
                       "nominal: a ``DisturbanceDispersion`` per disturbance, a factor distribution "
                       "(1 = nominal) for the spin rate and each vehicle scale.")


@dataclass(frozen=True)
class MonteCarloSpec:
    """The problem's ``monte_carlo`` section: how many samples, which seed and model, and the
    sign-off statistic: the ``probability`` quantile of sigma (the file's ``percentile``, as a
    fraction) bounded at ``confidence`` (a fraction)."""

    samples: int = DEFAULT_SAMPLES
    seed: int = DEFAULT_SEED
    model: str = "sixdof"  # one of MONTE_CARLO_MODELS
    probability: float = DEFAULT_PROBABILITY  # fraction: monte_carlo.percentile / 100
    confidence: float = DEFAULT_CONFIDENCE  # fraction
    chunk_size: int | None = None  # default per model: DEFAULT_CHUNK_SIZE
    screen: str = "on"  # model sixdof: the screened tail (SCREEN_CHOICES), or off: the 6-DOF on every sample
    rejected: str = "exclude"  # rejected samples in the tail statistics (REJECTED_CHOICES)
    # bounds on the orbit at burnout (a trajectory problem): trajectory_spec.OrbitTolerance
    orbit_tolerance: object = None

    @property
    def percentile(self) -> float:
        """Deprecated: the level in percent, as the file writes it; read ``probability`` (a fraction)."""
        import warnings

        warnings.warn("MonteCarloSpec.percentile in percent is deprecated: read .probability, a fraction",
                      DeprecationWarning, stacklevel=2)
        return percent(self.probability)


# ----------------------------------------------------------------------------------------------
# Reading



def parse_percent(raw, *, path: str | None = None, key: str | None = None) -> float:
    """``"2 %"`` as the fraction 0.02. A relative spread or a probability is written with ``%``;
    a bare number is refused (is 0.02 a fraction or 0.02 %?) except an exact 0."""
    def fail(message):
        raise ProblemError(message, path=path, key=key)

    if isinstance(raw, (int, float)) and not isinstance(raw, bool):
        if raw == 0:
            return 0.0
        fail(f"{echo(raw)} needs a %: write it in percent, e.g. \"{format_number(100 * raw) if abs(raw) < 1 else format_number(raw)} %\" "
             "(a bare number could be a fraction or a percentage); only an exact 0 may go without one")
    if not isinstance(raw, str):
        fail(f'expected a percentage such as "2 %", got {echo(raw)}')
    m = _PERCENT.fullmatch(raw)
    if m is None:
        bare = re.fullmatch(r"\s*[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?\s*", raw)
        if bare:
            x = float(raw)
            fail(f'{echo(raw)} needs a %: write "{format_number(100 * x) if abs(x) < 1 else format_number(x)} %" '
                 "(a bare number could be a fraction or a percentage)")
        if "%" not in raw:
            fail(f'{echo(raw)}: write this in percent (of the nominal, for a spread), e.g. "2 %"; '
                 "a unit is not allowed here")
        fail(f'{echo(raw)} is not a percentage: write one decimal number then %, e.g. "2 %" or "99.73 %"')
    value = from_percent(float(m.group(1)))
    if not math.isfinite(value):
        fail(f"{echo(raw)} is not a finite number; write e.g. \"2 %\"")
    return value + 0.0


class _DispersionReader:
    """Reads ``dispersions`` with a ``spinopt.problem`` reader (its ``q``, ``fail``, ``mapping``,
    ``choice``, ``number`` and ``fmt``), so messages are the same as the rest of the file's."""

    def __init__(self, reader, disturbance_dimensions: dict, small_angle: tuple, max_misalignment: float):
        self.r = reader
        self.dims = disturbance_dimensions
        self.small_angle = small_angle
        self.max_misalignment = max_misalignment

    def fail(self, key, message):
        self.r.fail(key, message)

    def pct(self, raw, key) -> float:
        return parse_percent(raw, path=self.r.path, key=key)

    def kind(self, entry, key, table) -> str:
        if not isinstance(entry, dict):
            self.fail(key, f"must be a mapping with a distribution, e.g. {{distribution: normal, "
                      f"std: 1 %}}; got {echo(entry)}")
        if "distribution" not in entry or entry["distribution"] is None:
            self.fail(f"{key}.distribution", f"missing required key \"distribution\"; one of "
                      f"{', '.join(table)}")
        kind = entry["distribution"]
        if kind in DISTRIBUTIONS and kind not in table:
            self.fail(f"{key}.distribution", f"{kind} does not apply here; use one of {', '.join(table)}")
        return self.r.choice(kind, tuple(table), f"{key}.distribution")

    def keys(self, entry, key, table, kind, extra=()):
        required, optional = table[kind]
        self.r.mapping(entry, key, ("distribution",) + required + optional + tuple(extra) + ("note",),
                       required)

    # -- magnitudes -------------------------------------------------------------------------

    def magnitude(self, entry, name: str, key: str) -> Distribution:
        kind = self.kind(entry, key, MAGNITUDE_KEYS)
        self.keys(entry, key, MAGNITUDE_KEYS, kind, extra=("azimuth",))
        dim = self.dims[name]

        def q(k):
            return self.r.q(entry[k], dim, f"{key}.{k}")

        def fmt(x):
            return self.r.fmt(x, name)

        if kind == "normal":
            mean, std = q("mean"), q("std")
            self.positive(std, f"{key}.std", fmt, "a standard deviation")
            trunc = self.truncation(entry, key, lambda raw, k: self.r.q(raw, dim, k), fmt, mean, std)
            if trunc is not None and name in self.small_angle and trunc[1] >= self.max_misalignment:
                self.fail(f"{key}.truncate", f"its high end {fmt(trunc[1])} is not below "
                          f"{fmt(self.max_misalignment)}: the truncation must lie inside the "
                          "small-angle limit (misalignments below 10 deg)")
            if trunc is not None and trunc[0] < 0:
                self.fail(f"{key}.truncate", f"its low end {fmt(trunc[0])} is negative: a magnitude "
                          "cannot be negative (its direction is the azimuth); truncate at 0 or above")
            dist = Distribution("normal", mean=mean, std=std, truncate=trunc)
        elif kind == "uniform":
            low, high = q("low"), q("high")
            if not low < high:
                self.fail(f"{key}.high", f"needs low < high; got low {fmt(low)}, high {fmt(high)}: "
                          "swap them (or use distribution: fixed for one value)")
            dist = Distribution("uniform", low=low, high=high)
        elif kind == "rayleigh":
            scale = q("scale")
            self.positive(scale, f"{key}.scale", fmt, "a Rayleigh scale (the per-axis standard deviation)")
            if "azimuth" in entry:
                self.fail(f"{key}.azimuth", "a rayleigh magnitude is the length of two independent "
                          "normal components, whose direction is uniform by construction: remove "
                          "azimuth, or give the magnitude another distribution")
            dist = Distribution("rayleigh", scale=scale)
        elif kind == "lognormal":
            median = q("median")
            self.positive(median, f"{key}.median", fmt, "a lognormal median")
            log_std = self.r.number(entry["log_std"], f"{key}.log_std", 0.0, strict=True)
            dist = Distribution("lognormal", median=median, log_std=log_std)
        else:
            dist = Distribution("fixed", value=q("value"))
        self.magnitude_range(dist, name, key, fmt)
        return dist

    def positive(self, value, key, fmt, what):
        if not value > 0:
            self.fail(key, f"{what} must be positive, got {fmt(value)}")

    def truncation(self, entry, key, parse, fmt, mean, std):
        if "truncate" not in entry:
            return None
        raw = entry["truncate"]
        tkey = f"{key}.truncate"
        if not isinstance(raw, list) or len(raw) != 2:
            self.fail(tkey, f"must be a pair [low, high]; got {echo(raw)}")
        lo, hi = parse(raw[0], f"{tkey}[0]"), parse(raw[1], f"{tkey}[1]")
        if not lo < hi:
            self.fail(tkey, f"needs low < high; got [{fmt(lo)}, {fmt(hi)}]")
        mass = _normal_mass((lo - mean) / std, (hi - mean) / std)
        if mass < MIN_TRUNCATED_MASS:
            self.fail(tkey, f"[{fmt(lo)}, {fmt(hi)}] keeps a probability of {mass:.3g} of the normal "
                      f"(mean {fmt(mean)}, std {fmt(std)}), below {MIN_TRUNCATED_MASS:g}: the "
                      "truncation must overlap the distribution; move it toward the mean")
        return lo, hi

    def magnitude_range(self, dist: Distribution, name: str, key: str, fmt):
        """A magnitude cannot go negative; a misalignment stays inside the small-angle limit."""
        lo, hi = dist.extremes()
        where = self.where(dist)
        if lo < 0:
            fix = ("add truncate: [0, ...] or use rayleigh for a misalignment whose two components "
                   "are normal" if dist.kind == "normal" else "give bounds of 0 or more")
            self.fail(key, f"the magnitude reaches {fmt(lo)} {where}: a magnitude cannot be negative "
                      f"(its direction is the azimuth); {fix}")
        if name in self.small_angle and hi >= self.max_misalignment:
            self.fail(key, f"the magnitude reaches {fmt(hi)} {where}, not below "
                      f"{fmt(self.max_misalignment)}: spinopt is a small-angle study (misalignments "
                      "must stay below 10 deg); give a smaller spread or truncate it below 10 deg")

    @staticmethod
    def where(dist: Distribution) -> str:
        if dist.kind in ("uniform", "fixed") or (dist.kind == "normal" and dist.truncate is not None):
            return "at its bound"
        return f"at {EXTREME_Z:g} standard deviations (probability {EXTREME_PROBABILITY:.2g} beyond)"

    def azimuth(self, entry, key: str) -> Distribution:
        if entry is None:
            return UNIFORM_AZIMUTH
        if not isinstance(entry, dict):  # a fixed azimuth as a quantity
            return Distribution("fixed", value=self.r.q(entry, "angle", key))
        kind = self.kind(entry, key, AZIMUTH_KEYS)
        self.keys(entry, key, AZIMUTH_KEYS, kind)

        def q(k):
            return self.r.q(entry[k], "angle", f"{key}.{k}")

        def fmt(x):
            return self.r.fmt(x, "angle")

        if kind == "uniform":
            low, high = q("low"), q("high")
            if not low < high:
                self.fail(f"{key}.high", f"needs low < high; got low {fmt(low)}, high {fmt(high)}")
            if high - low > FULL_TURN * (1 + 1e-12):
                self.fail(f"{key}.high", f"the range {fmt(low)} to {fmt(high)} is more than a turn; "
                          "a uniform azimuth spans at most 360 deg")
            return Distribution("uniform", low=low, high=high)
        if kind == "normal":
            mean, std = q("mean"), q("std")
            self.positive(std, f"{key}.std", fmt, "a standard deviation")
            return Distribution("normal", mean=mean, std=std)
        return Distribution("fixed", value=q("value"))

    # -- relative spreads -------------------------------------------------------------------

    def relative(self, entry, name: str, key: str) -> Distribution:
        kind = self.kind(entry, key, RELATIVE_KEYS)
        self.keys(entry, key, RELATIVE_KEYS, kind)
        label = RELATIVE_LABELS[name]

        def pct(x):
            return f"{format_number(100.0 * x)} %"

        if kind == "normal":
            mean = self.pct(entry.get("mean", 0), f"{key}.mean")
            std = self.pct(entry["std"], f"{key}.std")
            if not std > 0:
                self.fail(f"{key}.std", f"a standard deviation must be positive, got {pct(std)}")
            trunc = self.truncation(entry, key, lambda raw, k: self.pct(raw, k), pct, mean, std)
            if trunc is not None and trunc[0] <= -1.0:
                self.fail(f"{key}.truncate", f"its low end {pct(trunc[0])} would make the {label} "
                          "zero or negative; truncate above -100 %")
            dist = Distribution("normal", mean=1.0 + mean, std=std,
                                truncate=None if trunc is None else (1.0 + trunc[0], 1.0 + trunc[1]))
        elif kind == "uniform":
            low, high = self.pct(entry["low"], f"{key}.low"), self.pct(entry["high"], f"{key}.high")
            if not low < high:
                self.fail(f"{key}.high", f"needs low < high; got low {pct(low)}, high {pct(high)}: swap them")
            dist = Distribution("uniform", low=1.0 + low, high=1.0 + high)
        else:
            log_std = self.r.number(entry["log_std"], f"{key}.log_std", 0.0, strict=True)
            dist = Distribution("lognormal", median=1.0, log_std=log_std)
        lo, _ = dist.extremes()
        if lo <= 0:
            self.fail(key, f"the {label} factor reaches {format_number(lo)} (a change of "
                      f"{pct(lo - 1.0)}) {self.where(dist)}: the {label} would not be positive; give "
                      "a smaller spread or truncate it (e.g. truncate: [-20 %, 20 %])")
        return dist

    def read(self, raw) -> Dispersions:
        self.r.mapping(raw, "dispersions", DISPERSION_KEYS + ("note",))
        out = {}
        for name in DISPERSION_KEYS:
            if name not in raw:
                continue
            key, entry = f"dispersions.{name}", raw[name]
            if name in DISTURBANCE_NAMES:
                magnitude = self.magnitude(entry, name, key)
                azimuth = self.azimuth(entry.get("azimuth"), f"{key}.azimuth")
                out[name] = DisturbanceDispersion(magnitude, azimuth)
            else:
                out[name] = self.relative(entry, name, key)
        if not out:
            self.fail("dispersions", "is empty; give at least one dispersed input, e.g. "
                      "thrust_misalignment: {distribution: rayleigh, scale: 0.05 deg}, or remove it")
        return Dispersions(**out)


def read_dispersions(raw, reader, *, disturbance_dimensions: dict, small_angle: tuple,
                     max_misalignment: float) -> Dispersions:
    """The ``dispersions`` mapping as ``Dispersions`` [SI], every rule checked (module notes)."""
    return _DispersionReader(reader, disturbance_dimensions, small_angle, max_misalignment).read(raw)


def read_monte_carlo(raw, reader, trajectory=None) -> MonteCarloSpec:
    """The ``monte_carlo`` mapping as ``MonteCarloSpec``; ``trajectory`` (the problem's
    ``TrajectorySpec``) is what an ``orbit_tolerance`` needs."""
    keys = ("samples", "seed", "model", "percentile", "confidence", "chunk_size", "screen", "rejected",
            "orbit_tolerance", "note")
    m = reader.mapping(raw, "monte_carlo", keys)
    out = {}
    if m.get("orbit_tolerance") is not None:
        from .trajectory_spec import read_orbit_tolerance

        out["orbit_tolerance"] = read_orbit_tolerance(m["orbit_tolerance"], reader, trajectory)
    for k, minimum in (("samples", 1), ("seed", 0), ("chunk_size", 1)):
        if k in m:
            out[k] = whole_number(m[k], minimum, path=reader.path, key=f"monte_carlo.{k}")
    if "model" in m:
        out["model"] = reader.choice(m["model"], MONTE_CARLO_MODELS, "monte_carlo.model")
    if "screen" in m:  # YAML reads a bare on / off as a boolean
        raw = m["screen"]
        out["screen"] = reader.choice({True: "on", False: "off"}.get(raw, raw) if isinstance(raw, bool) else raw,
                                      SCREEN_CHOICES, "monte_carlo.screen")
    if "rejected" in m:
        out["rejected"] = reader.choice(m["rejected"], REJECTED_CHOICES, "monte_carlo.rejected")
    for k in ("percentile", "confidence"):
        if k in m:
            value = parse_percent(m[k], path=reader.path, key=f"monte_carlo.{k}")
            check_probability(value, path=reader.path, key=f"monte_carlo.{k}")
            out["probability" if k == "percentile" else k] = value
    return MonteCarloSpec(**out)


def whole_number(raw, minimum: int, *, path=None, key=None) -> int:
    if isinstance(raw, bool) or not isinstance(raw, int) or raw < minimum:
        raise ProblemError(f"must be a whole number >= {minimum}; got {echo(raw)}", path=path, key=key)
    if raw >= 2**62:
        raise ProblemError(f"{echo(raw)} is too large; give a whole number below 2^62", path=path, key=key)
    return int(raw)


def check_probability(value: float, *, path=None, key=None) -> float:
    """A fraction strictly between 0 and 1 (0 % and 100 % are not statements about a tail)."""
    if not 0.0 < value < 1.0:
        raise ProblemError(f"must be strictly between 0 % and 100 %; got {format_number(percent(value))} %",
                           path=path, key=key)
    return value
