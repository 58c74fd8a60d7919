"""The linear model's segment grid: the burn cut into segments and the vehicle's data on them.

The burn is cut into segments (``DEFAULT_SEGMENTS``, plus every table breakpoint; more only where
``I_x/I`` or ``c`` change fast, see ``ALPHA_LIMIT``), graded smoothly (``GRADING``) so the peak
tilt sampled at the segment ends cannot lock to the spin phase. On each segment ``SegmentGrid``
holds what the segment map (``models.linear``) needs: exact means and least-squares changes of the
damping ``c = c'/I`` and of ``I_x/I``, and at the ends and the middle the moment profiles of the
registry's moment-forcing disturbances (``MOMENT_SOURCES``, ``DisturbanceSpec.linear.moment``),
``T/m`` and ``V - V0`` (Gauss-Legendre quadrature of ``T/m``). Pure NumPy, no CasADi.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..disturbances import DISTURBANCE_BY_NAME, DISTURBANCES
from ..errors import SpinoptError
from ..units import RPM
from ..vehicle import Vehicle, check_vehicle

# Segments: at least this many over the burn (keeps the piecewise-linear data error near 1e-6 of
# sigma on the example stages), plus the tables' breakpoints.
DEFAULT_SEGMENTS = 200
# Within a segment the exponent lambda = -c + i p0 I_x/I is taken linear and its curvature enters
# to first order in alpha = |d lambda/dt| h^2 / 2. The neglected alpha^2 error is tiny per segment
# but accumulates in X when a segment spans a whole number of revolutions, and matters most where
# |X| >> |Y| (the spherical motor); with alpha <= 0.002 that motor is within 2e-6 of a tight SciPy
# solution from 150 to 500 rpm (alpha 0.01: 5e-4). Vehicles with a constant I_x/I are unaffected.
ALPHA_LIMIT = 0.002
# Spin rate the CasADi functions are built for (only matters where I_x/I varies, see above).
DEFAULT_MAX_SPIN_RATE = 400.0 * RPM  # [rad/s]
# Segment lengths are graded smoothly by +-GRADING over each table piece, so that the peak tilt
# sampled at the segment ends cannot lock to the spin phase (an irregular stagger would roughen the
# piecewise-linear data error and cost an order of magnitude in accuracy).
GRADING = 0.2
# Work bound: a grid past this many segments is refused (about a second per million)
MAX_SEGMENTS = 5_000_000

# The disturbances that force a moment (``DisturbanceSpec.linear.moment``), one profile row of the
# segment grid each, in registry order; the other forcings are a side force and an initial rate.
MOMENT_SOURCES = tuple(d.name for d in DISTURBANCES if d.linear.moment is not None)
N_PROFILES = len(MOMENT_SOURCES)


# ------------------------------------------------------------------------------------------------
# Vehicle data on the segment grid
# ------------------------------------------------------------------------------------------------
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_GL_X = 0.5 * (_GL_X + 1.0)  # nodes on [0, 1]
_GL_W = 0.5 * _GL_W


@dataclass(frozen=True)
class SegmentGrid:
    """Vehicle data on the segment grid [SI]; nodes ``t`` (N + 1), segments between them.

    ``damping`` and ``inertia_ratio`` are exact segment means of ``c = c'/I`` [1/s] and
    ``I_x/I``, ``damping_change`` and ``ratio_change`` their least-squares change across the
    segment (slope times length); ``profiles`` (``N_PROFILES``, N + 1) are the moment profiles
    ``M_b / I`` per unit of each of ``MOMENT_SOURCES`` (the registry's ``linear.moment``) at the
    nodes; ``accel`` is ``T/m`` [m/s^2] and ``dv`` is
    ``V - V0`` [m/s] at the nodes; the ``*_mid`` arrays (N) are the same at the segment midpoints.
    """

    t: np.ndarray
    damping: np.ndarray
    inertia_ratio: np.ndarray
    damping_change: np.ndarray
    ratio_change: np.ndarray
    profiles: np.ndarray
    accel: np.ndarray
    dv: np.ndarray
    profiles_mid: np.ndarray
    accel_mid: np.ndarray
    dv_mid: np.ndarray
    initial_speed: float
    roll_minus_transverse0: float  # I_x(0) - I(0) [kg m^2]: J_xe per unit epsilon

    @property
    def h(self) -> np.ndarray:
        return np.diff(self.t)

    @property
    def n_segments(self) -> int:
        return len(self.t) - 1

    @property
    def speed(self) -> np.ndarray:
        return self.initial_speed + self.dv

    def data_matrix(self) -> np.ndarray:
        """Per-segment columns for the CasADi step (see ``_DATA_ROWS``)."""
        t0, t1 = self.t[:-1], self.t[1:]
        rows = [t0, t1 - t0, self.damping, self.inertia_ratio, self.damping_change,
                self.ratio_change]
        rows += [p[:-1] for p in self.profiles] + list(self.profiles_mid)
        rows += [p[1:] for p in self.profiles]
        rows += [self.dv[:-1], self.dv_mid, self.dv[1:], self.accel[:-1], self.accel_mid,
                 self.accel[1:], self.speed[1:]]
        return np.vstack(rows)


_DATA_ROWS = (("t0", "h", "damping", "inertia_ratio", "damping_change", "ratio_change")
              + tuple(f"F{k}_{i}" for k in ("0", "m", "1") for i in range(N_PROFILES))
              + ("G0", "Gm", "G1", "g0", "gm", "g1", "V1"))


def _breakpoints(vehicle: Vehicle) -> list[float]:
    profiles = [vehicle.thrust, vehicle.mass, vehicle.roll_inertia, vehicle.transverse_inertia,
                vehicle.nozzle_distance]
    if vehicle.jet_damping == "coefficient" and vehicle.jet_damping_coefficient is not None:
        profiles.append(vehicle.jet_damping_coefficient)
    tb = vehicle.burn_time
    return sorted({0.0, tb, *[t for p in profiles for t in p.times if 0.0 < t < tb]})


def _longest_segments(vehicle: Vehicle, pieces: np.ndarray, max_spin_rate: float, base: int) -> np.ndarray:
    """The longest segment [s] each table piece ``[pieces[k], pieces[k+1]]`` allows: ``t_b /
    base`` (the share of ``base`` segments over the burn), and ``ALPHA_LIMIT`` on the exponent's
    curvature (its rate of change sampled at 33 points a piece)."""
    a, b = pieces[:-1, None], pieces[1:, None]
    ts = a + (b - a) * np.linspace(0.0, 1.0, 33)[None, :]
    it = vehicle.transverse_inertia.sample(ts)
    rho = vehicle.roll_inertia.sample(ts) / it
    c = vehicle.sample_damping_coefficient(ts.ravel()).reshape(ts.shape) / it
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.max(np.abs(np.gradient(c, axis=1)) + max_spin_rate * np.abs(np.gradient(rho, axis=1)),
                       axis=1) / ((b - a)[:, 0] / 32)
        curvature = np.where(slope > 0, np.sqrt(2.0 * ALPHA_LIMIT / slope), np.inf)
    return np.minimum(vehicle.burn_time / base, curvature)


def segment_grid(vehicle: Vehicle, max_spin_rate: float = DEFAULT_MAX_SPIN_RATE, *,
                 segments: int = DEFAULT_SEGMENTS, times=None, stagger: bool = True) -> SegmentGrid:
    """The segment grid and the vehicle data on it (``segment_nodes``)."""
    return _grid_data(vehicle, segment_nodes(vehicle, max_spin_rate, segments=segments, times=times,
                                             stagger=stagger))


def segment_nodes(vehicle: Vehicle, max_spin_rate: float = DEFAULT_MAX_SPIN_RATE, *,
                  segments: int = DEFAULT_SEGMENTS, times=None, stagger: bool = True) -> np.ndarray:
    """The segment grid's nodes [s], from 0 to the burn time.

    ``times`` (optional, increasing, from 0 to the burn time): nodes that must appear (output times
    of ``simulate_linear``); each interval is subdivided as the accuracy criteria of its table
    piece require. More than ``MAX_SEGMENTS`` segments is refused (a unit slip in the spin rate or
    the burn time), before any is built.
    """
    check_vehicle(vehicle)
    tb = vehicle.burn_time
    pieces = np.array(_breakpoints(vehicle))
    longest = _longest_segments(vehicle, pieces, max_spin_rate, segments)
    knots = pieces
    if times is not None:
        x = np.asarray(times, dtype=float)
        knots = np.union1d(pieces, x[(x >= 0.0) & (x <= tb)])
    a, b = knots[:-1], knots[1:]
    keep = b - a > 1e-12 * tb
    a, b = a[keep], b[keep]
    piece = np.clip(np.searchsorted(pieces, 0.5 * (a + b)) - 1, 0, len(longest) - 1)
    with np.errstate(over="ignore", invalid="ignore"):
        wanted = (b - a) / longest[piece]
    total = float(np.sum(np.ceil(np.minimum(wanted, 1e18))))
    if not total <= MAX_SEGMENTS:
        raise SpinoptError(
            f"the linear model needs {total:.3g} segments at {max_spin_rate:.4g} rad/s over "
            f"{tb:.4g} s of burn, more than the {MAX_SEGMENTS:.3g} a run may take: check the spin "
            "rate and the burn time (a unit slip?)", argument="spin_rate")
    n = np.maximum(1, np.ceil(wanted - 1e-9)).astype(np.int64)
    # x: each interval's node fractions 1/n .. n/n, the intervals one after another
    owner = np.repeat(np.arange(len(n)), n)
    k = np.arange(len(owner)) - np.repeat(np.cumsum(n) - n, n) + 1
    x = k / n[owner]
    if stagger:
        # smooth grading: lengths vary as 1 + GRADING cos(2 pi x), so the sampled spin phase
        # drifts through all values while the data error stays smooth
        graded = n[owner] > 2
        x = np.where(graded, x + GRADING * np.sin(2 * math.pi * x) / (2 * math.pi), x)
    t = np.concatenate([[0.0], a[owner] + (b - a)[owner] * x])
    t[-1] = tb
    return t


def _grid_data(vehicle: Vehicle, t: np.ndarray) -> SegmentGrid:
    t0, h = t[:-1], np.diff(t)
    tq = t0[:, None] + h[:, None] * _GL_X[None, :]  # Gauss points, (N, 8)
    it_q = vehicle.transverse_inertia.sample(tq)
    c_q = vehicle.sample_damping_coefficient(tq.ravel()).reshape(tq.shape) / it_q
    rho_q = vehicle.roll_inertia.sample(tq) / it_q
    lsq = 12.0 * _GL_W * (_GL_X - 0.5)  # least-squares slope over s in [0, 1]
    damping, ratio = c_q @ _GL_W, rho_q @ _GL_W
    damping_change, ratio_change = c_q @ lsq, rho_q @ lsq
    accel_q = vehicle.thrust.sample(tq) / vehicle.mass.sample(tq)
    dv = np.concatenate([[0.0], np.cumsum((accel_q @ _GL_W) * h)])
    profiles, accel = _forcing_profiles(vehicle, t)
    tm = t0 + 0.5 * h
    profiles_mid, accel_mid = _forcing_profiles(vehicle, tm)
    # V - V0 at the midpoints: Gauss quadrature of T/m over each half segment
    tq2 = t0[:, None] + 0.5 * h[:, None] * _GL_X[None, :]
    half = (vehicle.thrust.sample(tq2) / vehicle.mass.sample(tq2)) @ _GL_W * (0.5 * h)
    dv_mid = dv[:-1] + half
    return SegmentGrid(t, damping, ratio, damping_change, ratio_change, profiles, accel, dv,
                       profiles_mid, accel_mid, dv_mid, float(vehicle.initial_speed),
                       float(vehicle.roll_inertia.initial - vehicle.transverse_inertia.initial))


def _forcing_profiles(vehicle: Vehicle, t: np.ndarray):
    """The moment profiles of ``MOMENT_SOURCES`` stacked (``N_PROFILES``, n), and T/m (n,), at
    times ``t`` [SI]."""
    profiles = np.vstack([DISTURBANCE_BY_NAME[n].linear.moment(vehicle, t)
                          for n in MOMENT_SOURCES])
    return profiles, vehicle.thrust.sample(t) / vehicle.mass.sample(t)
