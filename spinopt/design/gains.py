"""The gain models a design is solved on, and the spin grid that resolves their ripple.

By linearity (docs/models.md, the linear model) ``Y(t_b) = sum_i G_i(p) x_i e^{i phi_i}``; only the
magnitudes ``|G_i|(p)`` enter the worst-case and RSS combinations, so any surrogate that gives them
(the linear model's complex gains, R-110's sigma of one disturbance at a time, a table measured on
the 6-DOF) can drive the design. The gain models themselves are the surrogate interface's
(``spinopt.models.surrogate``: ``GainModel`` and its builders, re-exported here); this module adds
what a design needs around them: the spins they must cover, the scan grid and its work bounds.
"""

from __future__ import annotations

import math

import numpy as np

from ..backend import Backend, resolve
from ..checks import check_choice
from ..errors import ProblemError, SpinoptError
from ..models import surrogate as _surrogate
from ..models.reference import gain_scale
from ..models.surrogate import (GAIN_GUARD, GAIN_REFERENCE, GainModel, linear_gain_model,
                                r110_gain_model, tabulated_gain_model)
from ..options import SURROGATE_CHOICES
from ..problem import Problem
from ..units import RPM
from ..vehicle import DISTURBANCE_NAMES, Vehicle

N_DIST = len(DISTURBANCE_NAMES)
# The scan resolves the ripple of sigma(p), whose period in spin is that of the nutation phase at
# burnout, (I_x/I) p t_b (measured on the 6-DOF of the scout stage: 18 rpm; no ripple at the
# spin-phase period 2 pi / t_b was found at 0.1 rpm resolution): this many points a period.
SCAN_POINTS_PER_RIPPLE = 8
SCAN_MIN_POINTS = 32
SCAN_MAX_POINTS = 4000
# Segment evaluations (scan spins times linear-model segments) a design's scan may take: about
# a minute here; the examples need 1e6
SCAN_MAX_WORK = 2e7
# Segments of the linear gain function IPOPT evaluates (with its Jacobian) at every iteration:
# the examples need 200 to 550, the spherical motor 2700 at 10000 rpm; 20000 is about 0.1 s an
# evaluation compiled
GAIN_FUNCTION_MAX_SEGMENTS = 20_000


def gain_top(problem: Problem) -> float:
    """The highest spin [rad/s] a design evaluates the gains at: the top of its spin range, and
    the file's spin rate where the budget is designed at it. (The file's spin is not a design
    point of a minimum-spin search: a fuzzed 1.3e9 rad/s there built a 130,000-segment gain
    function for a 40 rad/s range, 1000 times slower than needed.)"""
    if problem.design is None:
        return problem.spin_rate
    top = problem.design.spin_rate_range[1]
    if problem.design.find == "budget" and problem.spin_rate is not None:
        top = max(top, problem.spin_rate)
    return top


def check_scan_work(problem: Problem, surrogate: str) -> None:
    """Refuse a design whose spin scan on the linear surrogate would take minutes or more: scan
    points times segments past ``SCAN_MAX_WORK`` (a spin range up to a unit slip's spin, where a
    changing I_x/I needs segments in proportion to the square root of the spin), or a gain
    function of more than ``GAIN_FUNCTION_MAX_SEGMENTS`` segments (each of IPOPT's evaluations
    runs them all)."""
    if surrogate != "linear" or problem.design is None:
        return
    from ..models import linear

    lo, hi = problem.design.spin_rate_range
    n = len(linear.segment_nodes(problem.vehicle, hi)) - 1
    points = len(scan_grid(problem.vehicle, lo, hi))
    if n * points > SCAN_MAX_WORK:
        raise SpinoptError(
            f"the linear surrogate's scan of spin rates up to {hi / RPM:.4g} rpm needs {points} spins "
            f"of {n} segments each ({n * points:.3g} segment evaluations, more than the "
            f"{SCAN_MAX_WORK:.3g} a design may take): check the range's units, narrow it, or use "
            "surrogate: r110", path=problem.path, argument="design.spin_rate_range")
    top = gain_top(problem)
    n_top = n if top == hi else len(linear.segment_nodes(problem.vehicle, top)) - 1
    if n_top > GAIN_FUNCTION_MAX_SEGMENTS:
        key = "spin_rate" if top > problem.design.spin_rate_range[1] else "design.spin_rate_range"
        raise ProblemError(  # the file's value: named as its key, not as a command-line flag
            f"the linear surrogate's gain function up to {top / RPM:.4g} rpm needs {n_top} segments, "
            f"more than the {GAIN_FUNCTION_MAX_SEGMENTS} a design may evaluate at every solver "
            "iteration: check the spin's units, lower it, or use surrogate: r110",
            path=problem.path, key=key)


def gain_model(problem: Problem, surrogate: str = "linear", *, backend: Backend | None = None,
               compile=None) -> GainModel:
    """The gain magnitudes of the named surrogate (``SURROGATE_CHOICES``) for ``problem``'s vehicle
    and spin range, built once per process and backend (vehicles are frozen and hashable;
    ``compile`` is the deprecated form of ``backend``).

    With gravity the gains are scaled by ``reference.gain_scale``: sigma is measured from the
    undisturbed velocity, whose speed gravity changes, and the worst case over azimuths lies in
    the direction normal to gravity, where that scale is exact.
    """
    backend = resolve(backend, compile, where="gain_model")
    check_choice(surrogate, SURROGATE_CHOICES, "surrogate")
    top = gain_top(problem)
    model = _surrogate.gain_model(problem.vehicle, surrogate, top if top > 0 else None, backend)
    return model.scaled(gain_scale(problem.vehicle, problem.gravity))


def scan_grid(vehicle: Vehicle, low: float, high: float, points: int | None = None) -> np.ndarray:
    """Spin rates [rad/s] over [low, high] that resolve the ripple of sigma(p).

    The ripple comes from the phase at burnout of the nutation, ``(I_x/I) p t_b`` (the
    ``-c + i n`` mode of the linear model); each period gets ``SCAN_POINTS_PER_RIPPLE`` points,
    taking the largest ``I_x/I`` of the burn (the shortest period).
    """
    if points is None:
        ratio = max(vehicle.inertia_ratio_range()[1], 1e-3)
        ripple = 2 * math.pi / (ratio * vehicle.burn_time)  # spin change per nutation cycle [rad/s]
        points = max(SCAN_MIN_POINTS, math.ceil(SCAN_POINTS_PER_RIPPLE * (high - low) / ripple) + 1)
        points = min(points, SCAN_MAX_POINTS)
    return np.linspace(low, high, int(points))


__all__ = ["GAIN_FUNCTION_MAX_SEGMENTS", "GAIN_GUARD", "GAIN_REFERENCE", "GainModel", "check_scan_work",
           "gain_model", "gain_top", "linear_gain_model", "r110_gain_model", "scan_grid", "tabulated_gain_model"]
