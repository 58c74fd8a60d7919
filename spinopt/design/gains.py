"""The gain models a design is solved on, and the spin grid that resolves their ripple.

By linearity (docs/models.md, the linear model) ``Y(t_b) = sum_i G_i(p) x_i e^{i phi_i}``; only the
magnitudes ``|G_i|(p)`` enter the worst-case and RSS combinations, so any surrogate that gives them
can drive the design. ``GainModel`` is those magnitudes, derived from the surrogate interface
(``spinopt.models.surrogate.Surrogate``: its ``gains_function`` for the NLPs, its
``complex_gains`` for the scans): ``surrogate_gain_model`` for any surrogate,
``linear_gain_model`` (native code through the compile cache) and ``r110_gain_model`` for the two
built in, ``tabulated_gain_model`` for a table (measured on the 6-DOF or made up in a test), and
``gain_model``, one per problem, surrogate and backend. Around them: the spins they must cover, the
scan grid and its work bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import casadi as ca
import numpy as np

from ..backend import Backend, resolve
from ..checks import check_choice
from ..errors import ProblemError, SpinoptError
from ..models.reference import gain_scale
from ..models.surrogate import LinearSurrogate, R110Surrogate, Surrogate, surrogate_for
from ..native import load_or_compile
from ..options import SURROGATE_CHOICES
from ..problem import Problem
from ..units import RPM
from ..vehicle import DISTURBANCE_NAMES, Vehicle

N_DIST = len(DISTURBANCE_NAMES)

# ------------------------------------------------------------------------------------------------
# Gain magnitudes for the design NLPs

# |G| = sqrt(re^2 + im^2 + GAIN_GUARD^2): smooth where G = 0; negligible against real gains, which
# are O(1e-2 .. 1e3) in SI units.
GAIN_GUARD = 1e-12
LINEAR_GAIN_FUNCTION = "spinopt_linear_gain_magnitudes"
# -O0 for the gain function and its Jacobian (two straight-line functions of 8,000 and 20,000
# statements): gcc builds it in about 2 s where -O1 takes 7 s and -O2 11-14 s (measured on
# scout_min_spin.yaml, docs/cache.md), and it runs 2.6 times slower than at -O2, still 4 times
# faster than the virtual machine. Without -mfma every optimisation level (and the virtual
# machine) rounds alike, so the answers do not depend on it (tests/test_cache.py).
GAIN_FLAGS = ("-O0", "-fPIC", "-shared")


@dataclass(frozen=True)
class GainModel:
    """Per-disturbance gain magnitudes ``|G_i|(p)`` of a surrogate.

    ``|G_i|`` is sigma at burnout [rad] per SI unit of disturbance ``i`` (rad, m, rad/s), in
    ``DISTURBANCE_NAMES`` order. ``magnitudes`` is the vectorised NumPy form for scans;
    ``function`` the CasADi form for NLPs (``spin_rate`` [rad/s] -> ``gain_magnitudes`` (4)).
    """

    name: str
    function: ca.Function
    magnitudes: Callable[[np.ndarray], np.ndarray] | None = None
    warning: str | None = None  # e.g. no C compiler: the function runs in CasADi's VM
    native: str | None = None  # "compiled" or "virtual machine (why)"; None: nothing to compile

    def __call__(self, spin_rates) -> np.ndarray:
        """``(n, 4)`` gain magnitudes at ``spin_rates`` [rad/s]."""
        p = np.atleast_1d(np.asarray(spin_rates, dtype=float))
        if self.magnitudes is not None:
            return np.asarray(self.magnitudes(p), dtype=float).reshape(len(p), N_DIST)
        return np.array(self.function.map(len(p))(p[None, :])).T

    def scaled(self, factor: float) -> "GainModel":
        """The same gains times ``factor`` (gravity's ``V / |v_u|`` at burnout, for example)."""
        if factor == 1.0:
            return self
        p = ca.MX.sym("spin_rate")
        func = ca.Function(self.function.name() + "_scaled", [p], [factor * self.function(p)],
                           ["spin_rate"], ["gain_magnitudes"])
        mags = None if self.magnitudes is None else (lambda q: factor * np.asarray(self.magnitudes(q)))
        return GainModel(self.name, func, mags, self.warning, self.native)

    def __repr__(self) -> str:
        return (f"GainModel({self.name}: |G_i|(spin_rate) [rad per SI unit] for "
                f"{', '.join(DISTURBANCE_NAMES)}; CasADi function {self.function.name()!r}"
                + (f"; warning: {self.warning}" if self.warning else "") + ")")

    def to_dict(self) -> dict:
        return {"name": self.name, "function": self.function.name(),
                "vectorised": self.magnitudes is not None, "warning": self.warning, "native": self.native,
                "units": "rad of sigma per SI unit of each disturbance (rad, m, rad/s)",
                "order": list(DISTURBANCE_NAMES)}


def magnitude_function(name: str, gains: ca.Function) -> ca.Function:
    """CasADi ``spin_rate -> gain_magnitudes (4)`` from a surrogate's ``gains_function``, whose (re,
    im) pairs are in ``linear.GAIN_NAMES`` order: ``sqrt(re^2 + im^2 + GAIN_GUARD^2)``."""
    p = ca.MX.sym("spin_rate")
    g = gains(p)
    re, im = g[list(range(0, 2 * N_DIST, 2))], g[list(range(1, 2 * N_DIST, 2))]
    mags = ca.sqrt(re * re + im * im + GAIN_GUARD**2)
    return ca.Function(name, [p], [mags], ["spin_rate"], ["gain_magnitudes"])


def surrogate_gain_model(surrogate: Surrogate) -> GainModel:
    """The gain magnitudes of any ``Surrogate``, in CasADi's virtual machine: ``|gains_function|``
    for the NLPs, ``|complex_gains|`` for the scans."""
    func = magnitude_function(f"spinopt_{surrogate.name}_gain_magnitudes", surrogate.gains_function())
    return GainModel(surrogate.name, func, lambda p: np.abs(surrogate.complex_gains(p)))


def linear_gain_model(vehicle: Vehicle, max_spin_rate: float | None = None, *,
                      backend: Backend | None = None, compile=None) -> GainModel:
    """Gains of the linear small-angle model (``models.surrogate.LinearSurrogate``).

    ``max_spin_rate`` [rad/s] is the top of the spins it must cover. ``backend``
    (``spinopt.Backend``): the magnitude function and its exact Jacobian as native code (cached on
    disk by ``spinopt.native``, which then skips building the graph), built now or in the
    background (this run in CasADi's virtual machine meanwhile), or the virtual machine. Compiled,
    an IPOPT solve in log(spin) takes about 0.05 s on the Scout-like stage; in the virtual machine
    about 0.4 s. ``compile`` is the deprecated form of ``backend``.
    """
    backend = resolve(backend, compile, where="linear_gain_model")
    surrogate = LinearSurrogate(vehicle, None if max_spin_rate is None else float(max_spin_rate))
    opts = {} if max_spin_rate is None else {"max_spin_rate": float(max_spin_rate)}

    def build():
        func = magnitude_function(LINEAR_GAIN_FUNCTION, surrogate.gains_function())
        return [func, func.jacobian()]

    names = [LINEAR_GAIN_FUNCTION, "jac_" + LINEAR_GAIN_FUNCTION]
    funcs, got = load_or_compile("spinopt_linear_gains", f"{vehicle!r} {opts}", names, build, backend,
                                 flags=GAIN_FLAGS)
    return GainModel("linear", funcs[LINEAR_GAIN_FUNCTION], lambda p: np.abs(surrogate.complex_gains(p)),
                     got.warning, got.how)


def r110_gain_model(vehicle: Vehicle, **options) -> GainModel:
    """|G_i| from R-110's closed form (``models.surrogate.R110Surrogate``, ``options`` its fit
    options ``fit`` and ``inertia_ratio``)."""
    return surrogate_gain_model(R110Surrogate(vehicle, **options))


def tabulated_gain_model(spin_rates, gains, name: str = "table") -> GainModel:
    """Gain magnitudes interpolated (cubic B-spline, smooth for the NLP) from a table.

    ``spin_rates`` [rad/s] increasing; ``gains`` ``(n, 4)`` complex or magnitudes. Used to drive
    the design from gains measured on the 6-DOF, or from an analytic test model.
    """
    p = np.asarray(spin_rates, dtype=float)
    mags = np.abs(np.asarray(gains)).reshape(len(p), N_DIST)
    interp = ca.interpolant(f"spinopt_{name}_gain_table", "bspline", [p.tolist()], mags.ravel().tolist())
    s = ca.MX.sym("spin_rate")
    func = ca.Function(f"spinopt_{name}_gain_magnitudes", [s], [interp(s)], ["spin_rate"],
                       ["gain_magnitudes"])
    return GainModel(name, func)


# Keyed by content (vehicles and backends are frozen and hashable) and bounded; a GainModel is
# frozen and its functions are pure, so sharing one between callers is safe.
@lru_cache(maxsize=8)
def _gain_model(vehicle: Vehicle, surrogate: str, top: float | None, backend: Backend) -> GainModel:
    if surrogate == "linear":
        return linear_gain_model(vehicle, top, backend=backend)
    return surrogate_gain_model(surrogate_for(surrogate, vehicle))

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
    model = _gain_model(problem.vehicle, surrogate, top if top > 0 else None, backend)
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


__all__ = ["GAIN_FUNCTION_MAX_SEGMENTS", "GAIN_GUARD", "GainModel", "check_scan_work", "gain_model", "gain_top",
           "linear_gain_model", "magnitude_function", "r110_gain_model", "scan_grid", "surrogate_gain_model",
           "tabulated_gain_model"]
