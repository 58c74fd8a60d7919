"""The bounds of a design flown in its orbit, and what the 6-DOF met of them.

A design to ``design.orbit_tolerance`` (``design.orbit_design``) turns each bound into a
``Requirement`` whose *usage* is 1 at the bound and 0 at the nominal vehicle's undisturbed orbit;
``RequirementCheck`` is one bound at the design on the 6-DOF, and ``OrbitCheck`` all of them: the
``orbit`` part of a ``Design``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..montecarlo import ToleranceMiss
from ..orbit_quantities import ORBIT_QUANTITIES
from ..text import percent


@dataclass(frozen=True)
class Requirement:
    """One bound of the design: ``quantity`` (an ``orbit_quantities.ORBIT_QUANTITIES`` name, or
    ``sigma``), ``rule`` (``min``, ``max``, ``max_deviation``), ``limit`` and the nominal vehicle's
    undisturbed value ``nominal`` [SI]."""

    quantity: str
    rule: str
    limit: float
    nominal: float

    @property
    def allowance(self) -> float:
        """How far the undisturbed orbit is inside the bound [SI] (<= 0: it misses already)."""
        if self.rule == "min":
            return self.nominal - self.limit
        if self.rule == "max":
            return self.limit - self.nominal
        return self.limit

    def usage(self, values) -> np.ndarray:
        """The usage of values [SI] (1 at the bound; inf where the value is undefined)."""
        v = np.asarray(values, dtype=float)
        with np.errstate(invalid="ignore"):
            if self.rule == "min":
                u = (self.nominal - v) / self.allowance
            elif self.rule == "max":
                u = (v - self.nominal) / self.allowance
            else:
                u = np.abs(self.deviation(v)) / self.allowance
        return np.where(np.isfinite(u), u, np.inf)

    def deviation(self, values) -> np.ndarray:
        """``values - nominal`` [SI]; for a RAAN or an argument of perigee across 0 deg, in
        (-pi, pi] (``OrbitQuantity.wrap``)."""
        d = np.asarray(values, dtype=float) - self.nominal
        return ORBIT_QUANTITIES[self.quantity].wrap(d) if self.quantity in ORBIT_QUANTITIES else d

    def shown(self) -> tuple[str, float]:
        """The unit the quantity is shown in, and the factor from SI to it."""
        return _shown(self.quantity)

    def describe(self) -> str:
        unit, factor = _shown(self.quantity)
        return f"{self.quantity} {self.rule} {self.limit * factor:.6g} {unit}".rstrip()

    def to_dict(self) -> dict:
        unit, factor = _shown(self.quantity)
        return {"quantity": self.quantity, "rule": self.rule, "unit": unit,
                "limit": self.limit * factor, "undisturbed": self.nominal * factor}


def _shown(quantity: str) -> tuple[str, float]:
    if quantity == "sigma":
        return "deg", 180.0 / math.pi
    return ORBIT_QUANTITIES[quantity].display_unit, ORBIT_QUANTITIES[quantity].factor


def requirements(problem, undisturbed) -> list[Requirement]:
    """The design's bounds as ``Requirement`` s, from the nominal vehicle's ``undisturbed``
    ``OrbitalElements``; the pointing tolerance last when given."""
    spec = problem.design
    out = []
    tolerance = spec.orbit_tolerance
    for name, b in (tolerance.bounds.items() if tolerance is not None else ()):
        nominal = getattr(undisturbed, name)
        for rule, value in (("min", b.minimum), ("max", b.maximum), ("max_deviation", b.max_deviation)):
            if value is not None:
                out.append(Requirement(name, rule, float(value), math.nan if nominal is None else float(nominal)))
    if spec.pointing_tolerance is not None:
        out.append(Requirement("sigma", "max", float(spec.pointing_tolerance), 0.0))
    return out


def usages(reqs: list[Requirement], columns: dict) -> np.ndarray:
    """(n, len(reqs)) usages of flights whose orbit ``columns`` (``montecarlo.orbit.orbit_columns``)
    and ``sigma`` are given."""
    return np.stack([r.usage(columns[r.quantity]) for r in reqs], axis=1)


@dataclass(frozen=True)
class RequirementCheck:
    """A requirement at the design on the 6-DOF: the value that decides it (the worst flight's, or
    the order statistic that bounds the quantile of the usage, as a value) [SI], and the usage."""

    requirement: Requirement
    value: float
    usage: float

    def to_dict(self) -> dict:
        unit, factor = _shown(self.requirement.quantity)
        return {**self.requirement.to_dict(), "value": None if not math.isfinite(self.value) else self.value * factor,
                "usage": None if not math.isfinite(self.usage) else self.usage}

    def value_text(self) -> str:
        """The deciding value with its unit, and its deviation for a ``max_deviation``."""
        r = self.requirement
        unit, factor = _shown(r.quantity)
        if not math.isfinite(self.value):
            return "undefined"
        text = f"{self.value * factor:.6g} {unit}".rstrip()
        if r.rule == "max_deviation":
            text += f", deviation {float(r.deviation(self.value)) * factor:+.4g} {unit}".rstrip()
        return text


@dataclass(frozen=True)
class OrbitCheck:
    """What an orbit-tolerance design met on the 6-DOF in its orbit.

    ``method``: ``"worst flight"`` (the worst case over the directions of lined-up disturbances)
    or ``"Monte Carlo"`` (the order statistic of the usage that bounds its ``probability``
    quantile at ``confidence``); ``usage``: the largest (<= 1 when met); ``checks`` a
    ``RequirementCheck`` per bound; ``equivalent_pointing_tolerance`` [rad]: the sigma the pointing
    design held; ``calibration``: the (tau [rad], usage) of each round; ``misses``: with the Monte
    Carlo, the probability of missing each bound and the whole tolerance
    (``montecarlo.orbit.ToleranceMiss``)."""

    method: str
    usage: float
    checks: tuple[RequirementCheck, ...]
    equivalent_pointing_tolerance: float
    calibration: tuple[tuple[float, float], ...] = ()
    misses: tuple[ToleranceMiss, ...] = ()
    probability: float | None = None
    confidence: float | None = None
    # by bound, the direction its worst flight's burnout velocity deviation points [deg], in the
    # ignition body axes as the disturbance azimuths: from +y (right of the flight direction)
    # toward +z (local down at ignition); worst case only
    directions: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        out = {"method": self.method, "usage": None if not math.isfinite(self.usage) else self.usage,
               "equivalent_pointing_tolerance_deg": math.degrees(self.equivalent_pointing_tolerance),
               "requirements": [c.to_dict() for c in self.checks],
               "calibration": [{"pointing_tolerance_deg": math.degrees(t),
                                "usage": None if not math.isfinite(u) else u} for t, u in self.calibration]}
        if self.directions:
            out["worst_direction_deg"] = dict(self.directions)
        if self.probability is not None:
            out.update(probability_percent=percent(self.probability), confidence_percent=percent(self.confidence))
        if self.misses:
            out["misses"] = {"quantities": {m.quantity: m.to_dict() for m in self.misses[:-1]},
                             **self.misses[-1].to_dict()}
        return out

    def rows(self) -> list[tuple[str, str]]:
        """The command line's lines: each bound, its deciding value and usage."""
        if self.method == "worst flight":
            what = "on the 6-DOF in orbit, the worst flight over the azimuths"
        elif self.method == "Monte Carlo":
            what = (f"on the 6-DOF Monte Carlo in orbit, {percent(self.probability):.4g} % of flights at "
                    f"{percent(self.confidence):.4g} % confidence")
        else:
            what = self.method
        if math.isfinite(self.equivalent_pointing_tolerance):
            what += f"; equivalent pointing tolerance {math.degrees(self.equivalent_pointing_tolerance):.6g} deg"
        rows = [("orbit tolerance", what)]
        for c in self.checks:
            rows.append((f"  {c.requirement.describe()}", f"{c.value_text()} (usage {c.usage:.4g}"
                         + (", its own bound)" if self.method == "Monte Carlo" else ")")))
        if self.method == "Monte Carlo" and math.isfinite(self.usage):
            rows.append(("  every bound at once", f"usage {self.usage:.4g} (the bound of each flight's largest)"))
        if self.misses:
            m = self.misses[-1]
            rows.append(("  P(miss tolerance)", f"{m.estimate:.4g} ({m.misses} of {m.n}), "
                                                f"{percent(m.confidence):.4g} % interval [{m.interval[0]:.3g}, "
                                                f"{m.interval[1]:.3g}]"))
        return rows


__all__ = ["OrbitCheck", "Requirement", "RequirementCheck", "requirements", "usages"]
