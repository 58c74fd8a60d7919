"""Model 2: the exact small-angle linear time-varying model (docs/models.md).

In non-rolling axes, with complex pairs ``(y component) + i (z component)`` [SI, angles in rad]:

    dw/dt = (-c(t) + i n(t)) w + (M_b(t) / I(t)) e^{i p0 t},   n = I_x p0 / I,  c = c' / I
    dX/dt = -i w
    Y(t)  = (1 / V(t)) int_0^t (T/m)(s) (X(s) + u_b e^{i p0 s}) ds,   V = V0 + int T/m

``w`` is the transverse rate, ``X`` the body x axis, ``Y`` the velocity direction, ``sigma = |Y|``.
No curve fits: the vehicle's tables are used as they are (R-110 eqs. 10b, 10c, 18, 21, 22 without
R-110's approximations 13, 14, 23, 24).

Forcing, derived from the conventions (M = r x F, body axes; see ``forcing_derivation`` below):

* thrust misalignment delta at phi: thrust ``T((cos d, 0, 0) + sin d e(phi))`` at ``(-l, 0, 0)`` gives
  ``M_b = -i l T delta e^{i phi}`` and the side force ``u_b = delta e^{i phi}``;
* thrust offset d at phi: thrust ``(T, 0, 0)`` at ``(-l, 0, 0) + d e(phi)`` gives ``M_b = -i T d e^{i phi}``;
* principal-axis misalignment epsilon at phi: with ``J = diag(I_x, I, I) + J_xe (x e^T + e x^T)``,
  linearising ``J dw/dt + w x Jw + C w = M`` about ``w = (p0, 0, 0)`` to first order in
  ``J_xe`` and in the transverse rates leaves a body-fixed moment ``M_b = -i p0^2 J_xe e^{i phi}``
  (R-110 eq. 30 with its sign from the geometry), ``J_xe = (I_x(0) - I(0)) epsilon``. The coupling
  through the inverse of ``J`` (the roll row) is of second order: the roll equation's right-hand
  side is itself second order, so the spin stays ``p0`` to first order (R-110 eq. 12a);
* initial rate q0 at phi: ``w(0) = q0 e^{i phi}``.

The model is linear in every disturbance magnitude (``sin delta ~ delta``, ``tan(2 eps)/2 ~ eps``,
relative differences below 1e-5 for angles under 0.5 deg), so ``Y(t_b) = sum_i G_i(p0) x_i
e^{i phi_i}`` with per-disturbance complex gains ``G_i`` (``gains``).

Numerical scheme (why it is exact and fast)
-------------------------------------------
The burn is cut into segments (200, plus every table breakpoint; more only where ``I_x/I`` or
``c`` change fast, see ``ALPHA_LIMIT``). On a segment the exponent ``lambda = -c + i n`` is linear in
time (exact segment mean, so the nutation phase and the damping are exact at every segment end, plus
its least-squares slope to first order), and the moment per unit disturbance, ``T/m`` and ``V - V0``
are quadratic through their exact values at the ends and the middle. The segment problem is then
solved *in closed form*: every integral is an exponential divided difference on the nodes
``{0, A, B}`` with ``A = (-c + i n) h`` and ``B = i p0 h`` (``ExpDividedDifferences``, stable in
every confluence), so the spin enters only through exact exponentials and the step does not have to
resolve the revolutions. The error is fourth order in the segment length and, for a constant
``I_x/I``, independent of the spin rate: against a SciPy DOP853 solution at rtol 1e-11, within 6e-7
of the gains on the Scout-like stage and 1e-6 on the spherical motor (0 to 400 rpm). The velocity
direction uses ``int (T/m) X = (V - V0) X + i int (V - V0) w`` (by parts, ``dX/dt = -i w``).
The same segment map is written once and evaluated on NumPy complex arrays (``gains``: vectorised
over spin rates and segments) or on CasADi (re, im) pairs (``gains_function``, ``sigma_function``:
a ``mapaccum`` over the segments, differentiable in the spin rate and in every disturbance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..checks import check_spin_rates
from ..errors import SpinoptError
from ..units import RPM
from ..vehicle import DISTURBANCE_NAMES, PARAM_INDEX, PARAM_NAMES, Disturbances, Vehicle, check_vehicle
from .complex import Cx, cabs, safe_sqrt
from .divided_differences import ExpDividedDifferences
from .reference import apply_to_surrogate, surrogate_sigma
from .results import ModelRun, ModelSweep, RunInfo, history_points
from .validity import point_warnings, sweep_warnings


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
GAINS_CHUNK = 1_000_000

GAIN_NAMES = tuple(f"{n}_{part}" for n in DISTURBANCE_NAMES for part in ("re", "im"))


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
    segment (slope times length); ``profiles`` (3, N + 1) are ``l T / I`` [1/s^2], ``T / I``
    [1/(m s^2)] and ``1 / I`` [1/(kg m^2)] at the nodes; ``accel`` is ``T/m`` [m/s^2] and ``dv`` is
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


_DATA_ROWS = ("t0", "h", "damping", "inertia_ratio", "damping_change", "ratio_change",
              "F0a", "F0b", "F0c", "Fma", "Fmb", "Fmc", "F1a", "F1b", "F1c",
              "G0", "Gm", "G1", "g0", "gm", "g1", "V1")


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
    """(l T / I, T / I, 1 / I) stacked (3, n), and T/m (n,), at times ``t`` [SI]."""
    thrust = vehicle.thrust.sample(t)
    inertia = vehicle.transverse_inertia.sample(t)
    profiles = np.vstack([vehicle.nozzle_distance.sample(t) * thrust / inertia, thrust / inertia,
                          1.0 / inertia])
    return profiles, thrust / vehicle.mass.sample(t)


# ------------------------------------------------------------------------------------------------
# The segment map (written once for NumPy complex arrays and CasADi pairs)
# ------------------------------------------------------------------------------------------------
def segment_coefficients(A, B) -> ExpDividedDifferences:
    """Exponential divided differences of one segment on the nodes ``{0, A, B}``.

    ``A = (-c + i n) h`` (free nutation over the segment), ``B = i p0 h`` (spin). Call the result
    with multiplicities: ``d(1, 1, 1)`` is ``exp[0, A, B]``.
    """
    return ExpDividedDifferences([0.0, A, B])


def advance(state, d, h, alpha, phase, F, G, g):
    """One segment of the exact solution of the segment problem.

    ``state = (w, X, Q, S)`` at the segment start: rate, body axis, ``Q = int (V - V0) w`` and
    ``S = int (T/m) e^{i p0 t}`` (the side-force integral per unit ``u_b``). ``d`` the segment's
    divided differences (``segment_coefficients``), ``phase = e^{i p0 t0}``; ``F``, ``G``, ``g``
    the moment/I (complex, per column), ``V - V0`` and ``T/m`` at the start, middle and end.

    With local time ``s = (t - t0)/h``: the exponent ``lambda = -c + i n`` is linear in the
    segment, ``int_0^s lambda h = A s + alpha (s^2 - s)``, and its curvature enters to first order
    in ``alpha = h lambda_s / 2`` (``lambda_s`` the change of lambda across the segment, kept small
    by the grid rules); ``F``, ``G`` and ``g`` are quadratic through their three values. Then

        w(s) = e^{A s}(1 - alpha s (1 - s)) w0
               + h e^{i p0 t0} int_0^s e^{A (s - r) + B r} (1 + alpha u (r - (1 - s))) F(r) dr

    (``u = s - r``), and every integral over the simplex ``theta_0 = 1 - s, theta_A = s - r,
    theta_B = r`` is a divided difference: ``int theta_0^a theta_A^b theta_B^c e^{A theta_A + B
    theta_B} = a! b! c! exp[0^(a+1), A^(b+1), B^(c+1)]`` (Hermite-Genocchi). This gives ``w(1)``
    and the moments ``int_0^1 (1 - s)^i w`` (i = 0, 1, 2) that ``X`` and ``Q`` need. (Products of
    the small ``alpha`` and the small curvature of ``F`` are dropped.)
    """
    w, X, Q, S = state
    hp = phase * h
    F0, Fm, F1 = F
    dF = F1 - F0
    cF = 2.0 * (F0 + F1) - 4.0 * Fm  # F(r) = F0 + dF r + cF r (r - 1)

    def moment(i):
        fi, fi1 = float(math.factorial(i)), float(math.factorial(i + 1))
        homog = fi * d(i + 1, 1, 0) - alpha * (fi1 * d(i + 2, 2, 0))
        forced = (fi * (F0 * d(i + 1, 1, 1) + dF * d(i + 1, 1, 2)
                        + alpha * (F0 * d(i + 1, 2, 2) + 2.0 * dF * d(i + 1, 2, 3)))
                  - alpha * (fi1 * (F0 * d(i + 2, 2, 1) + dF * d(i + 2, 2, 2)))
                  - cF * (fi * ((i + 1) * d(i + 2, 1, 2) + d(i + 1, 2, 2))))
        return homog * w + hp * forced

    w1 = d(0, 1, 0) * w + hp * (F0 * d(0, 1, 1) + dF * d(0, 1, 2)
                               + alpha * (F0 * d(0, 2, 2) + 2.0 * dF * d(0, 2, 3))
                               - cF * d(0, 2, 2))
    m0, m1, m2 = moment(0), moment(1), moment(2)
    G0, Gm, G1 = G
    g0, gm, g1 = g
    cG = 2.0 * (G0 + G1) - 4.0 * Gm
    cg = 2.0 * (g0 + g1) - 4.0 * gm
    X1 = X + (m0 * (-1j)) * h
    # int G w with G(s) = G0 + (G1 - G0) s + cG s (s - 1); s = 1 - (1 - s), s (1 - s) = m1 - m2
    Q1 = Q + h * (G0 * m0 + (G1 - G0) * (m0 - m1) - cG * (m1 - m2))
    S1 = S + hp * (g0 * d(1, 0, 1) + (g1 - g0) * d(1, 0, 2) - cg * d(2, 0, 2))
    return w1, X1, Q1, S1


def velocity_direction(X, Q, S, u, G, V):
    """``Y = (G X + i Q + u S) / V``: the velocity direction from the segment-end states."""
    return (G * X + 1j * Q + u * S) * (1.0 / V)


# ------------------------------------------------------------------------------------------------
# Per-disturbance forcing
# ------------------------------------------------------------------------------------------------
def _unit_columns(spin_rates: np.ndarray, grid: SegmentGrid):
    """Forcing per unit disturbance at azimuth 0, columns in DISTURBANCE_NAMES order.

    Returns (coef (n, 4, 3) complex profile weights, u (4,), w0 (4,)).
    """
    n = len(spin_rates)
    coef = np.zeros((n, 4, 3), dtype=complex)
    coef[:, 0, 0] = -1j  # thrust misalignment: M/I = -i l T / I per rad
    coef[:, 1, 1] = -1j  # thrust offset: M/I = -i T / I per m
    coef[:, 2, 2] = -1j * spin_rates**2 * grid.roll_minus_transverse0  # -i p0^2 J_xe / I per rad
    u = np.array([1.0, 0.0, 0.0, 0.0], dtype=complex)  # side force per rad of misalignment
    w0 = np.array([0.0, 0.0, 0.0, 1.0], dtype=complex)  # initial rate per rad/s
    return coef, u, w0


class _Segments:
    """Array-valued divided differences (n, N) viewed as (n, 1, N) for the columns axis."""

    def __init__(self, dd: ExpDividedDifferences):
        self.dd = dd

    def __call__(self, *counts):
        return self.dd(*counts)[:, None, :]


# exp(int c dt) above this would overflow the vectorised recurrence (then a loop is used)
_MAX_DAMPING_EXPONENT = 600.0


def _propagate_numpy(grid: SegmentGrid, p: np.ndarray, coef, u, w0, keep_history: bool):
    """Run the segment map for spin rates ``p`` (n,) and columns ``coef`` (n, K, 3).

    Returns the burnout ``Y`` (n, K) and, with ``keep_history``, ``w``, ``X``, ``Y`` (n, K, N + 1)
    at the nodes. The map is affine in the state, so all segments are evaluated at once and
    chained with cumulative sums: ``w_k = e^{Lambda_k} (w_0 + sum_{j<k} f_j e^{-Lambda_{j+1}})``
    with the exact ``Lambda_k = sum A`` (the nutation phase and damping at the nodes).
    """
    t, h = grid.t, grid.h
    A = (-grid.damping[None, :] + 1j * p[:, None] * grid.inertia_ratio[None, :]) * h[None, :]
    B = 1j * p[:, None] * h[None, :]
    d = _Segments(segment_coefficients(A, B))
    alpha = (0.5 * h[None, :] * (-grid.damping_change[None, :]
                                 + 1j * p[:, None] * grid.ratio_change[None, :]))[:, None, :]
    phase = np.exp(1j * p[:, None] * t[None, :-1])[:, None, :]  # (n, 1, N)
    n, K = coef.shape[0], coef.shape[1]
    G, g = grid.dv, grid.accel
    prof = grid.profiles[None, :, :]  # (1, 3, N+1): the forcing basis, real
    data = ((prof[..., :-1], grid.profiles_mid[None], prof[..., 1:]),
            (G[:-1], grid.dv_mid, G[1:]), (g[:-1], grid.accel_mid, g[1:]))
    zero = np.zeros((n, 3, grid.n_segments), dtype=complex)
    # forced increments per basis profile (zero start state), then per column
    wf, xf, qf, sf = advance((zero, zero, zero, zero[:, :1]), d, h, alpha, phase, *data)
    wf, xf, qf = (np.einsum("nki,nis->nks", coef, x) for x in (wf, xf, qf))
    # response to a unit start rate without forcing (the same for every column)
    z1 = zero[:, :1]
    nf = (np.zeros((1, 1, grid.n_segments)),) * 3
    wh, xh, qh, _ = advance((z1 + 1.0, z1, z1, z1), d, h, alpha, phase, nf, data[1], data[2])
    w0 = np.broadcast_to(np.asarray(w0, dtype=complex), (n, K))
    Lam = np.concatenate([np.zeros((n, 1)), np.cumsum(A, axis=1)], axis=1)[:, None, :]
    if np.max(-Lam.real) < _MAX_DAMPING_EXPONENT:
        inv = np.exp(-Lam[..., 1:])
        w = np.exp(Lam) * np.concatenate([w0[..., None], w0[..., None]
                                          + np.cumsum(wf * inv, axis=2)], axis=2)
    else:  # heavy damping: chain segment by segment
        w = np.empty((n, K, grid.n_segments + 1), dtype=complex)
        w[..., 0] = w0
        for k in range(grid.n_segments):
            w[..., k + 1] = wh[..., k] * w[..., k] + wf[..., k]
    start = np.zeros((n, K, 1), dtype=complex)
    X = np.concatenate([start, np.cumsum(xh * w[..., :-1] + xf, axis=2)], axis=2)
    Q = np.concatenate([start, np.cumsum(qh * w[..., :-1] + qf, axis=2)], axis=2)
    S = np.concatenate([start[:, :1], np.cumsum(sf, axis=2)], axis=2)  # (n, 1, N+1)
    u = np.asarray(u, dtype=complex)[None, :, None]
    if not keep_history:
        return velocity_direction(X[..., -1], Q[..., -1], S[..., -1], u[..., 0], G[-1],
                                  grid.speed[-1]), None
    Y = velocity_direction(X, Q, S, u, G, grid.speed)
    return Y[..., -1], {"w": w, "X": X, "Y": Y}


# ------------------------------------------------------------------------------------------------
# Public API: gains
# ------------------------------------------------------------------------------------------------
def gains(vehicle: Vehicle, spin_rates, *, segments: int = DEFAULT_SEGMENTS) -> np.ndarray:
    """Per-disturbance complex gains ``G_i(p0) = Y(t_b)`` [rad per unit disturbance], (n, 4).

    Columns in ``DISTURBANCE_NAMES`` order (thrust misalignment [per rad], thrust offset [per m],
    principal-axis misalignment [per rad], initial pitch rate [per rad/s]), each for a unit
    disturbance at azimuth 0. By linearity ``Y(t_b) = sum_i G_i x_i e^{i phi_i}``, so
    ``sigma = |sum_i G_i x_i e^{i phi_i}|`` (``sigma_from_gains``), at worst ``sum_i |G_i| x_i``
    (``sigma_worst_case``). Vectorised over ``spin_rates`` [rad/s].
    """
    p = check_spin_rates(spin_rates)
    grid = segment_grid(vehicle, float(p.max()), segments=segments)
    # spins in chunks of about GAINS_CHUNK spin-segments: the (spins, segments) work arrays stay
    # tens of MB however long the grid
    chunk = max(1, GAINS_CHUNK // grid.n_segments)
    parts = []
    for k in range(0, len(p), chunk):
        coef, u, w0 = _unit_columns(p[k:k + chunk], grid)
        parts.append(_propagate_numpy(grid, p[k:k + chunk], coef, u, w0, keep_history=False)[0])
    Y = np.concatenate(parts, axis=0)
    return Y


# The columns of ``component_gains``: the thrust misalignment's moment and side force apart, and
# the principal-axis misalignment per unit product of inertia, so that a scaled vehicle's gains
# are these times factors (``models.surrogate``, the scale laws).
COMPONENT_NAMES = ("thrust_misalignment_moment", "thrust_misalignment_side_force", "thrust_offset",
                   "product_of_inertia", "initial_pitch_rate")


def component_gains(vehicle: Vehicle, spin_rates, *, segments: int = DEFAULT_SEGMENTS) -> np.ndarray:
    """``Y(t_b)`` of each forcing component alone at azimuth 0, (n, 5) complex, ``COMPONENT_NAMES``
    order: the thrust misalignment's moment ``M/I = -i l T / I`` and its side force ``u_b = 1``
    [per rad], the offset's moment [per m], the moment ``-i p0^2 J_xe / I`` of a product of
    inertia [per kg m^2], and a unit initial rate [per rad/s]. ``gains`` is their sum per
    disturbance (the misalignment's two parts, and ``J_xe = (I_x(0) - I(0)) epsilon``)."""
    p = check_spin_rates(spin_rates)
    grid = segment_grid(vehicle, float(p.max()), segments=segments)
    chunk = max(1, GAINS_CHUNK // grid.n_segments)
    u = np.array([0.0, 1.0, 0.0, 0.0, 0.0], dtype=complex)
    w0 = np.array([0.0, 0.0, 0.0, 0.0, 1.0], dtype=complex)
    parts = []
    for k in range(0, len(p), chunk):
        q = p[k:k + chunk]
        coef = np.zeros((len(q), 5, 3), dtype=complex)
        coef[:, 0, 0] = -1j
        coef[:, 2, 1] = -1j
        coef[:, 3, 2] = -1j * q**2
        parts.append(_propagate_numpy(grid, q, coef, u, w0, keep_history=False)[0])
    return np.concatenate(parts, axis=0)


def peak_tilt_bound(vehicle: Vehicle, spin_rates, magnitudes, *, segments: int = DEFAULT_SEGMENTS,
                    chunk: int = 128) -> np.ndarray:
    """Largest peak body tilt over every choice of azimuths [rad], (n,) over ``spin_rates``.

    The body axis is ``X(t) = sum_i X_i(t) x_i e^{i phi_i}`` (linearity), so its tilt is at most
    ``max_t sum_i |X_i(t)| x_i``, reached when the responses line up at the peak: the tilt a
    worst-case design may meet. ``magnitudes`` (4,) [SI] in DISTURBANCE_NAMES order; the histories
    are sampled at the segment ends.
    """
    p = check_spin_rates(spin_rates)
    x = np.abs(np.asarray(magnitudes, dtype=float))
    grid = segment_grid(vehicle, float(p.max()), segments=segments)
    out = np.empty(len(p))
    for k in range(0, len(p), chunk):  # chunks keep the (n, 4, N) histories small
        q = p[k:k + chunk]
        coef, u, w0 = _unit_columns(q, grid)
        _, hist = _propagate_numpy(grid, q, coef, u, w0, keep_history=True)
        out[k:k + chunk] = np.max(np.einsum("i,nit->nt", x, np.abs(hist["X"])), axis=1)
    return out


def _magnitudes_and_azimuths(params):
    params = np.asarray(params, dtype=float)
    if params.shape[-1] != len(PARAM_NAMES):
        raise SpinoptError(f"params must have {len(PARAM_NAMES)} entries ({', '.join(PARAM_NAMES)}); "
                           f"got shape {params.shape}")
    x = np.stack([params[..., PARAM_INDEX[n]] for n in DISTURBANCE_NAMES], axis=-1)
    phi = np.stack([params[..., PARAM_INDEX[n + "_azimuth"]] for n in DISTURBANCE_NAMES], axis=-1)
    return x, phi


def sigma_from_gains(gains_, params) -> np.ndarray:
    """sigma = |sum_i G_i x_i e^{i phi_i}| [rad] for parameter vectors (..., 9) in PARAM_NAMES order."""
    x, phi = _magnitudes_and_azimuths(params)
    return np.abs(np.sum(np.asarray(gains_) * x * np.exp(1j * phi), axis=-1))


def combine(contributions, mode: str, *, squared: bool = False):
    """Combined sigma [rad] of per-disturbance contributions ``c_i = |G_i| x_i`` [rad].

    By linearity ``Y(t_b) = sum_i G_i x_i e^{i phi_i}`` (docs/models.md), so over free azimuths
    the worst case is ``sum_i c_i`` (``mode="worst_case"``, all responses aligned) and the
    root-sum-square bound ``sqrt(sum_i c_i^2)`` (``mode="rss"``). NumPy arrays combine along the last
    axis; a CasADi column combines over its rows. ``squared`` returns the square (smooth at zero,
    for NLP constraints).
    """
    if isinstance(contributions, (ca.SX, ca.MX, ca.DM)):
        total = ca.sum1(contributions) if mode == "worst_case" else ca.sum1(contributions * contributions)
    else:
        c = np.asarray(contributions, dtype=float)
        total = c.sum(axis=-1) if mode == "worst_case" else (c * c).sum(axis=-1)
    if mode == "worst_case":
        return total * total if squared else total
    if mode != "rss":
        raise ValueError(f"combine mode must be worst_case or rss, not {mode!r}")
    return total if squared else (ca.sqrt(total) if isinstance(total, (ca.SX, ca.MX, ca.DM)) else np.sqrt(total))


def sigma_worst_case(gains_, magnitudes) -> np.ndarray:
    """Worst case over the azimuths: ``sum_i |G_i| x_i`` [rad]; ``magnitudes`` (..., 4) SI."""
    return combine(np.abs(gains_) * np.abs(np.asarray(magnitudes, dtype=float)), "worst_case")


def sigma_rss(gains_, magnitudes) -> np.ndarray:
    """Statistical (root-sum-square) bound ``sqrt(sum_i (|G_i| x_i)^2)`` [rad]."""
    return combine(np.abs(gains_) * np.abs(np.asarray(magnitudes, dtype=float)), "rss")


# ------------------------------------------------------------------------------------------------
# CasADi functions
# ------------------------------------------------------------------------------------------------
def _step_function(K: int, peaks: bool) -> ca.Function:
    """The segment map as an SX Function for K columns (used by mapaccum over the segments)."""
    state = ca.SX.sym("state", 6 * K + 2)
    data = ca.SX.sym("data", len(_DATA_ROWS))
    p0 = ca.SX.sym("spin_rate")
    coef = ca.SX.sym("coef", 6 * K)  # per column: (re, im) of the weights of the 3 profiles
    uvec = ca.SX.sym("u", 2 * K)
    D = {name: data[i] for i, name in enumerate(_DATA_ROWS)}
    h = D["h"]
    A = Cx(-D["damping"] * h, p0 * D["inertia_ratio"] * h)
    B = Cx(0.0, p0 * h)
    d = segment_coefficients(A, B)
    alpha = Cx(-0.5 * h * D["damping_change"], 0.5 * h * p0 * D["ratio_change"])
    phase = Cx.polar(1.0, p0 * D["t0"])
    nxt, samples = [], []
    S = Cx(state[6 * K], state[6 * K + 1])
    S1 = None
    for j in range(K):
        w = Cx(state[2 * j], state[2 * j + 1])
        X = Cx(state[2 * K + 2 * j], state[2 * K + 2 * j + 1])
        Q = Cx(state[4 * K + 2 * j], state[4 * K + 2 * j + 1])
        c = [Cx(coef[6 * j + 2 * i], coef[6 * j + 2 * i + 1]) for i in range(3)]
        F0, Fm, F1 = (c[0] * D[f"F{k}a"] + c[1] * D[f"F{k}b"] + c[2] * D[f"F{k}c"]
                      for k in ("0", "m", "1"))
        w1, X1, Q1, S1 = advance((w, X, Q, S), d, h, alpha, phase, (F0, Fm, F1),
                                 (D["G0"], D["Gm"], D["G1"]), (D["g0"], D["gm"], D["g1"]))
        nxt.append((w1, X1, Q1))
        if peaks:
            u = Cx(uvec[2 * j], uvec[2 * j + 1])
            Y1 = velocity_direction(X1, Q1, S1, u, D["G1"], D["V1"])
            samples += [X1.abs2(), (X1 - Y1).abs2()]
    parts = []
    for k in range(3):
        for j in range(K):
            parts += [nxt[j][k].re, nxt[j][k].im]
    parts += [S1.re, S1.im]
    out = ca.vertcat(*parts)
    outs = [out] + ([ca.vertcat(*samples)] if peaks else [])
    names = ["state_next"] + (["samples"] if peaks else [])
    return ca.Function(f"linear_segment_{K}", [state, data, p0, coef, uvec], outs,
                       ["state", "data", "spin_rate", "coef", "u"], names)


def _burn(grid: SegmentGrid, K: int, peaks: bool, p0, coef, u, w0):
    """Symbolic burn over the grid: returns (Y list of K Cx, samples matrix or None)."""
    step = _step_function(K, peaks)
    N = grid.n_segments
    burn = step.mapaccum("linear_burn", N)
    x0 = []
    for j in range(K):
        x0 += [w0[j].re, w0[j].im]
    x0 += [0.0] * (4 * K + 2)
    x0 = ca.vertcat(*x0)
    data = ca.DM(grid.data_matrix())
    uv = ca.vertcat(*[v for j in range(K) for v in (u[j].re, u[j].im)])
    res = burn(x0, data, p0, coef, uv)
    states = res[0] if peaks else res
    xf = states[:, -1]
    S = Cx(xf[6 * K], xf[6 * K + 1])
    Ys = []
    for j in range(K):
        X = Cx(xf[2 * K + 2 * j], xf[2 * K + 2 * j + 1])
        Q = Cx(xf[4 * K + 2 * j], xf[4 * K + 2 * j + 1])
        Ys.append(velocity_direction(X, Q, S, u[j], float(grid.dv[-1]), float(grid.speed[-1])))
    return Ys, (res[1] if peaks else None)


def gains_function(vehicle: Vehicle, *, max_spin_rate: float = DEFAULT_MAX_SPIN_RATE,
                   segments: int = DEFAULT_SEGMENTS) -> ca.Function:
    """CasADi Function ``linear_gains(spin_rate [rad/s]) -> gains (8,)``.

    ``gains`` holds (re, im) of each per-disturbance gain in ``GAIN_NAMES`` order (the complex
    ``gains(...)`` columns, [rad per SI unit]). Differentiable in the spin rate; exact for any spin
    rate where I_x/I is constant, built for spin rates up to ``max_spin_rate`` otherwise.
    """
    grid = segment_grid(vehicle, max_spin_rate, segments=segments)
    p0 = ca.MX.sym("spin_rate")
    K = 4
    zero = ca.MX(0.0)
    coef_parts = []
    for j in range(K):
        for i in range(3):
            if j == i == 0 or j == i == 1:
                coef_parts += [zero, ca.MX(-1.0)]
            elif j == i == 2:
                coef_parts += [zero, -p0 * p0 * grid.roll_minus_transverse0]
            else:
                coef_parts += [zero, zero]
    coef = ca.vertcat(*coef_parts)
    u = [Cx(1.0), Cx(0.0), Cx(0.0), Cx(0.0)]
    w0 = [Cx(0.0), Cx(0.0), Cx(0.0), Cx(1.0)]
    Ys, _ = _burn(grid, K, False, p0, coef, u, w0)
    out = ca.vertcat(*[v for Y in Ys for v in (Y.re, Y.im)])
    return ca.Function("linear_gains", [p0], [out], ["spin_rate"], ["gains"])


def _forcing_from_params(params, grid: SegmentGrid):
    """Complex profile weights, side force and initial rate for one parameter vector (CasADi)."""
    P = {name: params[i] for i, name in enumerate(PARAM_NAMES)}
    p0 = P["spin_rate"]
    dirs = {n: Cx.polar(P[n], P[n + "_azimuth"]) for n in DISTURBANCE_NAMES}
    mi = Cx(0.0, -1.0)
    c_delta = mi * dirs["thrust_misalignment"]
    c_offset = mi * dirs["thrust_offset"]
    c_eps = mi * dirs["principal_axis_misalignment"] * (p0 * p0 * grid.roll_minus_transverse0)
    coef = ca.vertcat(c_delta.re, c_delta.im, c_offset.re, c_offset.im, c_eps.re, c_eps.im)
    return p0, coef, dirs["thrust_misalignment"], dirs["initial_pitch_rate"]


def sigma_function(vehicle: Vehicle, *, peaks: bool = False,
                   max_spin_rate: float = DEFAULT_MAX_SPIN_RATE,
                   segments: int = DEFAULT_SEGMENTS) -> ca.Function:
    """CasADi Function ``linear_sigma(params (9,)) -> sigma`` [rad] at burnout.

    ``params`` in ``PARAM_NAMES`` order [SI]. With ``peaks=True`` two more outputs:
    ``peak_body_tilt`` (max |X| over the burn) and ``peak_angle_of_attack`` (max |X - Y|) [rad],
    sampled at the (staggered) segment ends. Usable with ``ca.jacobian``; the derivative of sigma at
    exactly zero disturbance is taken as 0.
    """
    grid = segment_grid(vehicle, max_spin_rate, segments=segments)
    params = ca.MX.sym("params", len(PARAM_NAMES))
    p0, coef, u, w0 = _forcing_from_params(params, grid)
    Ys, samples = _burn(grid, 1, peaks, p0, coef, [u], [w0])
    sigma = cabs(Ys[0])
    outs, names = [sigma], ["sigma"]
    if peaks:
        tilt2 = ca.mmax(samples[0, :])
        aoa2 = ca.mmax(samples[1, :])
        outs += [safe_sqrt(tilt2), safe_sqrt(aoa2)]
        names += ["peak_body_tilt", "peak_angle_of_attack"]
    return ca.Function("linear_sigma", [params], outs, ["params"], names)


# ------------------------------------------------------------------------------------------------
# Simulation results
# ------------------------------------------------------------------------------------------------
def simulate_linear(vehicle: Vehicle, disturbances: Disturbances, spin_rate: float, *,
                    gravity=(0.0, 0.0, 0.0), n_points: int | None = None,
                    segments: int = DEFAULT_SEGMENTS) -> ModelRun:
    """One burn with the small-angle linear model.

    Arguments: ``vehicle`` (SI data), ``disturbances``, ``spin_rate`` p0 [rad/s]; ``gravity``
    [m/s^2, reference axes]: sigma is then measured from the undisturbed velocity
    (``models.reference``); ``n_points`` output times, uniform over the burn (default: 2001, or 24 a
    revolution if more, at most ``results.MAX_RECORDED_POINTS``), merged with the tables'
    breakpoints; the segment grid refines them where accuracy needs it.

    Returns
    -------
    ModelRun
        ``outputs``: real time histories [SI, angles in rad], the 6-DOF's names where they apply:
        ``time`` [s], ``sigma`` = |Y|, ``gamma`` = Im Y and ``lambda`` = Re Y (R-110 eq. A14 to
        first order), ``pitch`` = -Im X and ``yaw`` = Re X (R-110's theta and psi, eq. A13 order, to
        first order), ``body_tilt`` = |X|, ``angle_of_attack`` = |X - Y|, ``transverse_rate`` = |w|
        [rad/s], ``spin`` [rad/s], ``speed`` V [m/s]; ``directions``: ``X``, ``Y``, ``w`` (complex,
        non-rolling axes); ``warnings`` (empty when the small-angle assumptions hold); ``info``:
        segments and the per-disturbance ``gains`` (4,) complex.
    """
    p0 = float(check_spin_rates([spin_rate])[0])
    n_points, notes = history_points(p0, vehicle.burn_time, n_points)
    times = np.linspace(0.0, vehicle.burn_time, int(n_points))
    grid = segment_grid(vehicle, p0, segments=1, times=times, stagger=False)
    # keep the default accuracy: enough segments even when n_points is small
    if grid.n_segments < segments:
        fine = segment_grid(vehicle, p0, segments=segments, times=times, stagger=False)
        grid = fine
    p = np.array([p0])
    coef, u, w0 = _unit_columns(p, grid)
    Yg, hist = _propagate_numpy(grid, p, coef, u, w0, keep_history=True)
    amp = disturbances.amplitudes()
    X = np.tensordot(amp, hist["X"][0], axes=(0, 0))
    Y = np.tensordot(amp, hist["Y"][0], axes=(0, 0))
    w = np.tensordot(amp, hist["w"][0], axes=(0, 0))
    t = grid.t
    sigma = np.abs(Y)
    tilt = np.abs(X)
    aoa = np.abs(X - Y)
    outputs = {
        "time": t, "sigma": sigma, "gamma": Y.imag, "lambda": Y.real, "pitch": -X.imag,
        "yaw": X.real, "body_tilt": tilt, "angle_of_attack": aoa, "transverse_rate": np.abs(w),
        "spin": np.full_like(t, p0), "speed": grid.speed,
    }
    outputs, sigma_final = apply_to_surrogate(vehicle, gravity, outputs, Y)
    warnings = point_warnings(vehicle, p0, peak_body_tilt=float(tilt.max()),
                              peak_angle_of_attack=float(aoa.max()), sigma=sigma_final, model="linear")
    return ModelRun("linear", p0, outputs, sigma_final, tuple(notes + list(warnings)),
                    RunInfo(segments=grid.n_segments, gains=Yg[0]), {"X": X, "Y": Y, "w": w})


def sweep_linear(vehicle: Vehicle, disturbances: Disturbances, spin_rates, *,
                 gravity=(0.0, 0.0, 0.0), segments: int = DEFAULT_SEGMENTS) -> ModelSweep:
    """sigma at burnout for many spin rates [rad/s], vectorised.

    Returns a ``ModelSweep``: ``sigma`` (n,) [rad]; ``gains`` (n, 4) complex (``gains``);
    ``peak_body_tilt`` and ``peak_angle_of_attack`` (n,) [rad] sampled at the staggered segment
    ends; ``warnings`` (one entry per kind of failure with the spin rates affected).
    """
    p = check_spin_rates(spin_rates)
    grid = segment_grid(vehicle, float(p.max()), segments=segments)
    coef, u, w0 = _unit_columns(p, grid)
    G, hist = _propagate_numpy(grid, p, coef, u, w0, keep_history=True)
    amp = disturbances.amplitudes()
    X = np.einsum("i,nit->nt", amp, hist["X"])
    Y = np.einsum("i,nit->nt", amp, hist["Y"])
    sigma = surrogate_sigma(vehicle, gravity, vehicle.burn_time, G @ amp)
    tilt = np.abs(X).max(axis=1)
    aoa = np.abs(X - Y).max(axis=1)
    warnings = sweep_warnings(vehicle, p, {"peak body tilt": tilt, "peak angle of attack": aoa,
                                           "sigma": sigma}, "linear")
    return ModelSweep("linear", p, sigma, tuple(warnings), tilt, aoa, G, RunInfo(segments=grid.n_segments))
