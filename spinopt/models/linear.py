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

The code reads each disturbance's forcing from the registry (``DisturbanceSpec.linear``: a moment
profile, a side force, an initial rate), so a disturbance of these kinds needs no code here.

The model is linear in every disturbance magnitude (``sin delta ~ delta``, ``tan(2 eps)/2 ~ eps``,
relative differences below 1e-5 for angles under 0.5 deg), so ``Y(t_b) = sum_i G_i(p0) x_i
e^{i phi_i}`` with per-disturbance complex gains ``G_i`` (``gains``).

Numerical scheme (why it is exact and fast)
-------------------------------------------
The burn is cut into segments (``models.segment_grid``: 200, plus every table breakpoint; more
only where ``I_x/I`` or ``c`` change fast, see ``ALPHA_LIMIT``). On a segment the exponent ``lambda = -c + i n`` is linear in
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

import casadi as ca
import numpy as np

from ..checks import check_spin_rates
from ..disturbances import DISTURBANCES
from ..errors import SpinoptError
from ..vehicle import DISTURBANCE_NAMES, PARAM_INDEX, PARAM_NAMES, Disturbances, Vehicle
from .complex import Cx, cabs, safe_sqrt
from .divided_differences import ExpDividedDifferences
from .reference import apply_to_surrogate, surrogate_sigma
from .results import ModelRun, ModelSweep, RunInfo, history_points
from .segment_grid import (  # noqa: F401  (the grid's names: part of this model's interface)
    ALPHA_LIMIT, DEFAULT_MAX_SPIN_RATE, DEFAULT_SEGMENTS, GRADING, MAX_SEGMENTS, MOMENT_SOURCES, N_PROFILES,
    SegmentGrid, _DATA_ROWS, segment_grid, segment_nodes,
)
from .validity import point_warnings, sweep_warnings


GAINS_CHUNK = 1_000_000

GAIN_NAMES = tuple(f"{n}_{part}" for n in DISTURBANCE_NAMES for part in ("re", "im"))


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

    Returns (coef (n, K, ``N_PROFILES``) complex profile weights, u (K,), w0 (K,)).
    """
    return _columns(spin_rates, grid, [(d, None) for d in DISTURBANCES])


def _columns(spin_rates: np.ndarray, grid: SegmentGrid, columns):
    """Profile weights, side force and initial rate of ``columns``: (registry entry, component
    kind or None for all its forcing) each, per unit at azimuth 0. A moment is ``-i`` times its
    profile (R-110 eq. 14's sign from M = r x F), times ``p0^2 (I_x(0) - I(0))`` for a product of
    inertia (per unit J_xe when the column is the moment component alone, eq. 30)."""
    n = len(spin_rates)
    coef = np.zeros((n, len(columns), N_PROFILES), dtype=complex)
    u = np.zeros(len(columns), dtype=complex)
    w0 = np.zeros(len(columns), dtype=complex)
    for j, (d, kind) in enumerate(columns):
        f = d.linear
        if f.moment is not None and kind in (None, "moment"):
            row = MOMENT_SOURCES.index(d.name)
            if not f.spin_squared:
                coef[:, j, row] = -1j
            elif kind is None:
                coef[:, j, row] = -1j * spin_rates**2 * grid.roll_minus_transverse0
            else:
                coef[:, j, row] = -1j * spin_rates**2
        if f.side_force and kind in (None, "side_force"):
            u[j] = 1.0
        if f.initial_rate and kind in (None, "initial_rate"):
            w0[j] = 1.0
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
    prof = grid.profiles[None, :, :]  # (1, N_PROFILES, N+1): the forcing basis, real
    data = ((prof[..., :-1], grid.profiles_mid[None], prof[..., 1:]),
            (G[:-1], grid.dv_mid, G[1:]), (g[:-1], grid.accel_mid, g[1:]))
    zero = np.zeros((n, N_PROFILES, grid.n_segments), dtype=complex)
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


# The columns of ``component_gains``: each disturbance's forcing components apart (the registry's
# ``DisturbanceSpec.components``: a moment, a side force, an initial rate), a product of inertia's
# moment per unit J_xe, so that a scaled vehicle's gains are these times the registry's scale
# laws (``models.surrogate``).
_COMPONENTS = tuple((d, kind) for d in DISTURBANCES for kind in d.forcing_kinds())
COMPONENT_NAMES = tuple(name for d in DISTURBANCES for name in d.components())


def component_gains(vehicle: Vehicle, spin_rates, *, segments: int = DEFAULT_SEGMENTS) -> np.ndarray:
    """``Y(t_b)`` of each forcing component alone at azimuth 0, (n, ``len(COMPONENT_NAMES)``)
    complex: a moment per SI unit (a product of inertia's ``-i p0^2 J_xe / I`` per kg m^2), a
    side force ``u_b = 1`` per rad, a unit initial rate per rad/s. ``gains`` is their sum per
    disturbance (with ``J_xe = (I_x(0) - I(0)) epsilon``)."""
    p = check_spin_rates(spin_rates)
    grid = segment_grid(vehicle, float(p.max()), segments=segments)
    chunk = max(1, GAINS_CHUNK // grid.n_segments)
    parts = []
    for k in range(0, len(p), chunk):
        q = p[k:k + chunk]
        coef, u, w0 = _columns(q, grid, _COMPONENTS)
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
    P = N_PROFILES
    coef = ca.SX.sym("coef", 2 * P * K)  # per column: (re, im) of the weights of the P profiles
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
        c = [Cx(coef[2 * P * j + 2 * i], coef[2 * P * j + 2 * i + 1]) for i in range(P)]
        F0, Fm, F1 = (_weighted(c, [D[f"F{k}_{i}"] for i in range(P)]) for k in ("0", "m", "1"))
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
    K = len(DISTURBANCES)
    zero = ca.MX(0.0)
    coef_parts = []
    for d in DISTURBANCES:
        f = d.linear
        for source in MOMENT_SOURCES:
            if source != d.name:
                coef_parts += [zero, zero]
            elif f.spin_squared:
                coef_parts += [zero, -p0 * p0 * grid.roll_minus_transverse0]
            else:
                coef_parts += [zero, ca.MX(-1.0)]
    coef = ca.vertcat(*coef_parts)
    u = [Cx(1.0) if d.linear.side_force else Cx(0.0) for d in DISTURBANCES]
    w0 = [Cx(1.0) if d.linear.initial_rate else Cx(0.0) for d in DISTURBANCES]
    Ys, _ = _burn(grid, K, False, p0, coef, u, w0)
    out = ca.vertcat(*[v for Y in Ys for v in (Y.re, Y.im)])
    return ca.Function("linear_gains", [p0], [out], ["spin_rate"], ["gains"])


def _forcing_from_params(params, grid: SegmentGrid):
    """Complex profile weights, side force and initial rate for one parameter vector (CasADi)."""
    P = {name: params[i] for i, name in enumerate(PARAM_NAMES)}
    p0 = P["spin_rate"]
    dirs = {n: Cx.polar(P[n], P[n + "_azimuth"]) for n in DISTURBANCE_NAMES}
    mi = Cx(0.0, -1.0)
    parts = []
    for name in MOMENT_SOURCES:
        c = mi * dirs[name]
        if DISTURBANCES[DISTURBANCE_NAMES.index(name)].linear.spin_squared:
            c = c * (p0 * p0 * grid.roll_minus_transverse0)
        parts += [c.re, c.im]
    return (p0, ca.vertcat(*parts), _summed([dirs[d.name] for d in DISTURBANCES if d.linear.side_force]),
            _summed([dirs[d.name] for d in DISTURBANCES if d.linear.initial_rate]))


def _summed(terms):
    """The sum of complex ``terms`` (one term: itself, so its expression is unchanged)."""
    out = terms[0] if terms else Cx(0.0)
    for term in terms[1:]:
        out = out + term
    return out


def _weighted(weights, values):
    """``sum_i weights_i values_i``, summed in order (the profiles' forcing of one column)."""
    out = weights[0] * values[0]
    for w, v in zip(weights[1:], values[1:]):
        out = out + w * v
    return out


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
