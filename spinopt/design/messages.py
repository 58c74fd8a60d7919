"""Messages of a design, in the user's terms: what was found, and why an infeasible problem is.

Every number carries its display unit; a diagnosis names the disturbance to blame, how far it must
come down, and the other ways out (relax the tolerance, raise the top of the spin range).
"""

from __future__ import annotations

import math

import numpy as np

from ..disturbances import DISTURBANCES
from ..models.linear import combine
from ..units import DISPLAY_UNITS, RPM, format_number, format_quantity
from ..vehicle import DISTURBANCE_LABELS, DISTURBANCE_NAMES
from .nlp import DesignSetup, SurrogatePoint

LABELS = DISTURBANCE_LABELS
FIX_HINTS = {d.name: d.fix for d in DISTURBANCES}  # the registry's advice

# A disturbance whose contribution changes by less than this factor over the whole spin range is
# one that spin cannot cure (principal-axis misalignment, R-110).
FLAT_RATIO = 2.0


def rpm(p: float) -> str:
    """A spin rate [rad/s] for display: ``"125.8 rpm"``."""
    return f"{format_number(p / RPM, 4)} rpm"


def deg(x: float, digits: int = 4) -> str:
    """An angle [rad] for display: ``"0.5 deg"``."""
    return f"{format_number(math.degrees(x), digits)} deg"


def quantity(name: str, x: float, digits: int = 4) -> str:
    """A disturbance magnitude [SI] in its display unit: ``"0.5 mm"``."""
    return format_quantity(x, DISPLAY_UNITS[name], digits)


def diagnose_min_spin(setup: DesignSetup, contrib: np.ndarray, lo: float, hi: float) -> str:
    """Why no spin from ``lo`` to ``hi`` [rad/s] meets the tolerance; ``contrib`` (n, 4) [rad] on the scan."""
    tol = setup.tol
    span = f"{rpm(lo).replace(' rpm', '')} to {rpm(hi)}"
    total_top = float(combine(contrib[-1], setup.combine))
    for i, n in enumerate(DISTURBANCE_NAMES):
        ci = contrib[:, i]
        if setup.x[i] == 0 or ci.min() <= tol:
            continue
        others_top = float(combine(np.delete(contrib[-1], i), setup.combine))
        room = tol - others_top if setup.combine == "worst_case" else math.sqrt(max(tol**2 - others_top**2, 0))
        flat = ci.max() / ci.min() < FLAT_RATIO
        what = (f"{LABELS[n]} of {quantity(n, setup.x[i], 3)} alone gives sigma of "
                + (f"about {deg(float(np.median(ci)), 3)} at every spin in {span}: spin cannot reduce it"
                   + (" (R-110)" if n == "principal_axis_misalignment" else "")
                   if flat else
                   f"at least {deg(float(ci.min()), 2)} at every spin in {span}"))
        if room > 0:
            fix = (f"{FIX_HINTS[n]} below about {quantity(n, setup.x[i] * room / ci[-1], 2)} "
                   f"or relax the tolerance")
        else:
            fix = "reduce it and the other disturbances, or relax the tolerance"
        if not flat:
            fix += ", or raise the top of design.spin_rate_range"
        return f"infeasible: {what}; {fix} (tolerance {deg(tol, 4)})"
    parts = ", ".join(f"{LABELS[n]} {quantity(n, setup.x[i], 3)}: {deg(contrib[-1, i], 2)}"
                      for i, n in enumerate(DISTURBANCE_NAMES) if setup.x[i] > 0)
    i = int(np.argmax(contrib[-1]))
    return (f"infeasible: the combined ({setup.combine.replace('_', ' ')}) sigma is "
            f"{deg(total_top, 3)} even at the top of design.spin_rate_range ({rpm(hi)}), above the "
            f"tolerance {deg(tol, 4)} (contributions: {parts}); the largest is {LABELS[DISTURBANCE_NAMES[i]]}: "
            f"{FIX_HINTS[DISTURBANCE_NAMES[i]]}, raise the top of the spin range or relax the tolerance")


def diagnose_budget(setup: DesignSetup, a: np.ndarray, spin: float | None, where: str) -> str:
    """Why no budget meets the tolerance; ``a`` (4,) corrected gain magnitudes at ``spin``."""
    lo = np.where(setup.free, setup.lower, setup.x)
    contrib = a * lo
    total = float(combine(contrib, setup.combine))
    parts = ", ".join(
        f"{LABELS[n]} {'min' if setup.free[i] else 'fixed'} {quantity(n, lo[i], 3)}: {deg(contrib[i], 2)}"
        for i, n in enumerate(DISTURBANCE_NAMES) if lo[i] > 0)
    i = int(np.argmax(contrib))
    n = DISTURBANCE_NAMES[i]
    at = f"at {rpm(spin)}" if spin is not None else where
    return (f"infeasible: with every budget item at its minimum and the fixed items as given, sigma is "
            f"{deg(total, 3)} {at}, above the tolerance {deg(setup.tol, 4)} ({parts}); the largest "
            f"is {LABELS[n]}: lower its {'min' if setup.free[i] else 'fixed value'} below about "
            f"{quantity(n, lo[i] * max(setup.tol - (total - contrib[i]), 0) / contrib[i], 2) if contrib[i] > 0 else '0'}"
            " or relax the tolerance")


def success_message(spec, setup: DesignSetup, point: SurrogatePoint, sigma: dict, robust,
                    designed) -> str:
    """The headline of a feasible design (``robust`` a ``Robustness``)."""
    model = "6-DOF" if "sixdof" in sigma else "surrogate"
    s = sigma.get("sixdof", sigma["surrogate"])
    how = "worst case over azimuths" if setup.combine == "worst_case" else "RSS"
    head = f"sigma {deg(s, 4)} on the {model} ({how}), tolerance {deg(setup.tol, 4)}"
    if spec.find == "min_spin_rate":
        if not point.active:
            return (f"minimum spin rate {rpm(point.spin_rate)}: the bottom of design.spin_rate_range; "
                    f"the whole range meets the tolerance ({head})")
        text = f"minimum spin rate {rpm(point.spin_rate)}: {head}, active"
        if robust.broken_below_rpm is not None:
            text += f"; the tolerance is broken {format_number(robust.broken_below_rpm, 2)} rpm below it"
        if robust.dips_rpm:
            d = robust.dips_rpm[-1]
            text += (f"; a dip at {format_number(d[0], 4)}-{format_number(d[1], 4)} rpm also meets the "
                     f"tolerance but sigma rises above it again up to {rpm(point.spin_rate)}, so the "
                     "robust minimum is the higher spin")
        return text
    items = ", ".join(f"{n} {quantity(n, point.x[i])}" for i, n in enumerate(DISTURBANCE_NAMES)
                      if n in designed)
    spin = f"spin rate {rpm(point.spin_rate)}; " if spec.find == "spin_and_budget" else f"at {rpm(point.spin_rate)}: "
    return f"budget {spin}{items}; {head}" + ("" if point.active else " (inactive: bounds bind)")
