"""One surrogate interface: the linear small-angle model (and R-110's closed form where it applies)
as the design, the Monte Carlo and the probabilistic design use it.

Both surrogates are linear in the disturbances (docs/models.md): ``Y(t_b) = sum_i G_i(p) x_i
e^{i phi_i}`` with per-disturbance gains ``G_i`` against the spin ``p``, so sigma at burnout is
``|Y|`` measured from the undisturbed velocity (``models.reference``). Two forms serve:

- ``GainModel``: the gain *magnitudes* ``|G_i|(p)`` as a differentiable CasADi function (the
  design NLPs, worst case and RSS) and a vectorised NumPy form (the scans). ``linear_gain_model``
  (native code through the compile cache), ``r110_gain_model`` (R-110's closed form gives no
  phase, so only magnitudes), ``tabulated_gain_model`` (a table, measured on the 6-DOF or made up
  in a test); ``gain_model`` builds one once per vehicle and backend.
- ``GainTable``: the linear model's *complex* gains on a spin grid fine enough for their phase
  (cubic spline in spin), with each disturbance's peak body tilt for the validity tier: sigma of
  many samples with random azimuths at once (``sigma``, ``evaluate``), the Monte Carlo's and the
  probabilistic design's surrogate. Its build is bounded (``SURROGATE_MAX_WORK``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Callable

import casadi as ca
import numpy as np

from ..backend import Backend, resolve
from ..errors import SpinoptError
from ..native import load_or_compile
from ..units import RPM
from ..vehicle import DISTURBANCE_NAMES, N_SCALES, PARAM_INDEX, PARAM_NAMES, SCALE_NAMES, Profile, Vehicle
from . import linear, validity
from .reference import burnout_velocity, has_gravity, speed_gain, speed_gain_factor, surrogate_sigma

N_DIST = len(DISTURBANCE_NAMES)

# ------------------------------------------------------------------------------------------------
# Gain magnitudes for the design NLPs

# |G| = sqrt(re^2 + im^2 + GAIN_GUARD^2): smooth where G = 0; negligible against real gains, which
# are O(1e-2 .. 1e3) in SI units.
GAIN_GUARD = 1e-12
# Reference magnitudes for gains from a sigma-only surrogate: small, so sin(x) ~ x holds
# to 1e-7, and exact for the linear closed form.
GAIN_REFERENCE = 1e-3  # [rad, m or rad/s]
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


def _magnitude_function(name: str, components: Callable) -> ca.Function:
    p = ca.MX.sym("spin_rate")
    re, im = components(p)
    mags = ca.sqrt(re * re + im * im + GAIN_GUARD**2)
    return ca.Function(name, [p], [mags], ["spin_rate"], ["gain_magnitudes"])


def linear_gain_model(vehicle: Vehicle, max_spin_rate: float | None = None, *,
                      backend: Backend | None = None, compile=None) -> GainModel:
    """Gains of the linear small-angle model (``spinopt.models.linear``).

    ``linear.gains_function`` gives the 8 real components in ``linear.GAIN_NAMES`` order, (re, im)
    per disturbance; ``max_spin_rate`` [rad/s] is the top of the spins it must cover.
    ``backend`` (``spinopt.Backend``): the magnitude function and its exact Jacobian as native
    code (cached on disk by ``spinopt.native``, which then skips building the graph), built now
    or in the background (this run in CasADi's virtual machine meanwhile), or the virtual machine.
    Compiled, an IPOPT solve in log(spin) takes about 0.05 s on the Scout-like stage; in the
    virtual machine about 0.4 s. ``compile`` is the deprecated form of ``backend``.
    """
    backend = resolve(backend, compile, where="linear_gain_model")
    opts = {} if max_spin_rate is None else {"max_spin_rate": float(max_spin_rate)}

    def build():
        f = linear.gains_function(vehicle, **opts)
        index = {name: k for k, name in enumerate(linear.GAIN_NAMES)}
        re_idx = [index[f"{n}_re"] for n in DISTURBANCE_NAMES]
        im_idx = [index[f"{n}_im"] for n in DISTURBANCE_NAMES]

        def components(p):
            g = f(p)
            return g[re_idx], g[im_idx]

        func = _magnitude_function(LINEAR_GAIN_FUNCTION, components)
        return [func, func.jacobian()]

    names = [LINEAR_GAIN_FUNCTION, "jac_" + LINEAR_GAIN_FUNCTION]
    funcs, got = load_or_compile("spinopt_linear_gains", f"{vehicle!r} {opts}", names, build, backend,
                                 flags=GAIN_FLAGS)
    return GainModel("linear", funcs[LINEAR_GAIN_FUNCTION],
                     lambda p: np.abs(np.asarray(linear.gains(vehicle, p))), got.warning, got.how)


def r110_gain_model(vehicle: Vehicle, **options) -> GainModel:
    """|G_i| from R-110's closed form (``spinopt.models.r110``): sigma of each disturbance alone at
    a small reference magnitude, divided by it (the closed form is linear in the disturbances)."""
    from . import r110

    f = r110.sigma_function(vehicle, **options)
    p = ca.MX.sym("spin_rate")
    out = []
    for name in DISTURBANCE_NAMES:
        params = [ca.MX(0.0)] * len(PARAM_NAMES)
        params[PARAM_INDEX["spin_rate"]] = p
        params[PARAM_INDEX[name]] = ca.MX(GAIN_REFERENCE)
        sig = f(ca.vertcat(*params))
        sig = sig[0] if isinstance(sig, (list, tuple)) else sig
        out.append(sig / GAIN_REFERENCE)
    func = ca.Function("spinopt_r110_gain_magnitudes", [p], [ca.vertcat(*out)],
                       ["spin_rate"], ["gain_magnitudes"])
    return GainModel("r110", func)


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
def gain_model(vehicle: Vehicle, surrogate: str, top: float | None, backend: Backend) -> GainModel:
    """The gain magnitudes of surrogate ``linear`` or ``r110`` for ``vehicle``, covering spins up
    to ``top`` [rad/s] (None: the linear model's default), built once per process and backend."""
    if surrogate == "linear":
        return linear_gain_model(vehicle, top, backend=backend)
    return r110_gain_model(vehicle)


# ------------------------------------------------------------------------------------------------
# Complex gains on a spin grid, for many samples at once

# The linear gains' fastest phase in spin is that of the spin or the nutation at burnout,
# max(1, I_x/I) p t_b: this many cubic-spline points a period keep the interpolated gains within
# 5e-7 (Scout-like stage) and 1.3e-5 (spherical motor) of the largest direct gain, measured at
# 10-14 rad/s (8 points: 3e-6 and 7e-5; tests/test_montecarlo.py checks 1e-5 on the Scout-like).
GAIN_POINTS_PER_PERIOD = 12
# The peak-tilt estimate only feeds the validity screen: the nutation ripple at this resolution.
TILT_POINTS_PER_PERIOD = 8
MIN_GRID_POINTS = 8
# Segment evaluations (grid spins times linear-model segments) a table may take to build: about
# 40 s here (8 us each with the tilt bound); the examples need 3e4 (Monte Carlo) and 5.4e5
# (probabilistic design over 20 to 400 rpm), the spherical motor over the same range about 2e6
SURROGATE_MAX_WORK = 5e6


def _grid_points(low: float, high: float, period: float, per_period: int) -> int:
    if not high > low:
        return 1
    return max(MIN_GRID_POINTS, math.ceil(per_period * (high - low) / period) + 1)


def _grid(low: float, high: float, period: float, per_period: int) -> np.ndarray:
    if not high > low:
        return np.array([low])
    return np.linspace(low, high, _grid_points(low, high, period, per_period))


@dataclass
class GainTable:
    """The linear model's complex gains over a spin range, for per-sample evaluation [SI].

    Built by ``GainTable.build``; holds arrays only, so it pickles to Dask workers.
    ``spin_grid`` (m,) [rad/s] and ``gain_grid`` (m, 4) complex [rad per SI unit]: the gains;
    ``tilt_grid`` (k,) and ``tilt_peaks`` (k, 4) [rad per SI unit]: each disturbance's peak body
    tilt over the burn at unit magnitude (NaN when built without them).
    """

    vehicle: Vehicle
    gravity: tuple[float, float, float]
    spin_grid: np.ndarray
    gain_grid: np.ndarray
    tilt_grid: np.ndarray
    tilt_peaks: np.ndarray
    # The scale laws (``scaled``): component gains (``linear.component_gains``) on ``spin_grid``,
    # one table per inertia-ratio scale in ``ratio_grid`` (one entry, 1, when it is not dispersed)
    ratio_grid: np.ndarray | None = None
    component_grid: np.ndarray | None = None  # (len(ratio_grid), len(spin_grid), 5) complex
    _spline: object = field(default=None, repr=False)
    _component_splines: object = field(default=None, repr=False)

    @classmethod
    def build(cls, vehicle: Vehicle, gravity, spin_low: float, spin_high: float, *,
              tilt: bool = True, path=None, key: str = "spin_rate",
              ratio_range: tuple[float, float] | None = None, threads: int = 1) -> "GainTable":
        """Gains on ``[spin_low, spin_high]`` [rad/s] (one spin when they are equal); ``tilt``:
        also the per-disturbance peak tilts (``peak_tilt``, the validity tier). ``ratio_range``
        (low, high): also the component gains for the scale laws (``scaled_direction``), over
        inertia-ratio scales ``s_x / s_I`` in that range, with spins then the stretched spins ``p
        s_t``; ``threads``: the ratio nodes' tables built side by side (NumPy releases the GIL in
        their array work). A build past ``SURROGATE_MAX_WORK`` raises a SpinoptError naming
        ``path`` and ``key``."""
        lo, hi = float(spin_low), float(spin_high)
        ratio = max(vehicle.inertia_ratio_range()[1], 1e-3)
        phase_period = 2.0 * math.pi / (max(1.0, ratio) * vehicle.burn_time)
        ripple_period = 2.0 * math.pi / (ratio * vehicle.burn_time)
        # counted before anything is allocated: a burn time or spin range off by powers of ten
        # (a fuzzed 300000 s burn asked for 2.3e7 spins) is refused at once, not run for hours
        n_gain = _grid_points(lo, hi, phase_period, GAIN_POINTS_PER_PERIOD)
        n_tilt = _grid_points(lo, hi, ripple_period, TILT_POINTS_PER_PERIOD) if tilt else 0
        ratios = None if ratio_range is None else _ratio_grid(vehicle, hi, *ratio_range)
        n_ratio = 0 if ratios is None else len(ratios)
        segments = len(linear.segment_nodes(vehicle, hi)) - 1
        work = (n_gain * (1 + n_ratio) + n_tilt) * segments
        if work > SURROGATE_MAX_WORK:
            raise SpinoptError(
                f"the linear surrogate over spins of {lo / RPM:.4g} to {hi / RPM:.4g} rpm on a "
                f"{vehicle.burn_time:.4g} s burn needs {n_gain + n_tilt} spins of {segments} segments "
                f"each ({work:.3g} segment evaluations, more than the {SURROGATE_MAX_WORK:.3g} a run "
                "may take): check burn_time and the spin's units and dispersion, or narrow the "
                "spin range", path=path, argument=key)
        spins = _grid(lo, hi, phase_period, GAIN_POINTS_PER_PERIOD)
        tilt_spins = _grid(lo, hi, ripple_period, TILT_POINTS_PER_PERIOD) if tilt else np.array([lo])
        gains = np.asarray(linear.gains(vehicle, spins))
        peaks = (np.column_stack([linear.peak_tilt_bound(vehicle, tilt_spins, np.eye(N_DIST)[i])
                                  for i in range(N_DIST)]) if tilt else np.full((1, N_DIST), np.nan))
        components = None
        if ratios is not None:
            def table(r):
                return linear.component_gains(_with_ratio(vehicle, float(r)), spins)

            if threads > 1 and len(ratios) > 1:
                from concurrent.futures import ThreadPoolExecutor

                with ThreadPoolExecutor(min(int(threads), len(ratios))) as pool:
                    components = np.stack(list(pool.map(table, ratios)))
            else:
                components = np.stack([table(r) for r in ratios])
        return cls(vehicle, tuple(float(g) for g in gravity), spins, gains, tilt_spins, peaks, ratios,
                   components)

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_spline"] = state["_component_splines"] = None
        return state

    def gains(self, spins) -> np.ndarray:
        """Complex gains (n, 4) at ``spins`` [rad/s]: the spline inside the grid, direct (one
        spin a call, so a sample's gains never depend on the others) outside it."""
        p = np.asarray(spins, dtype=float)
        out = np.empty((len(p), N_DIST), dtype=complex)
        if len(self.spin_grid) == 1:
            same = p == self.spin_grid[0]
        else:
            if self._spline is None:
                from scipy.interpolate import CubicSpline

                self._spline = CubicSpline(self.spin_grid, self.gain_grid, axis=0)
            same = (p >= self.spin_grid[0]) & (p <= self.spin_grid[-1])
            out[same] = self._spline(p[same])
        if len(self.spin_grid) == 1:
            out[same] = self.gain_grid[0]
        for i in np.flatnonzero(~same):
            out[i] = np.asarray(linear.gains(self.vehicle, [float(p[i])]))[0]
        return out

    def peak_tilt(self, spins, magnitudes) -> np.ndarray:
        """A bound on the peak body tilt [rad]: ``sum_i x_i max_t |X_i(t)|``, the tilt if every
        response peaked at once and lined up (on the Scout-like stage, within 0.2 % of the
        time-resolved ``linear.peak_tilt_bound``: the misalignments' tilts peak at burnout),
        interpolated in spin. It feeds the validity tier, so the tier errs on the safe side."""
        p = np.asarray(spins, dtype=float)
        x = np.abs(magnitudes)
        out = np.zeros(len(p))
        q = np.clip(p, self.tilt_grid[0], self.tilt_grid[-1]) if len(self.tilt_grid) > 1 else None
        for i in range(N_DIST):
            if not np.any(x[:, i]):
                continue
            peak = (self.tilt_peaks[0, i] if q is None else np.interp(q, self.tilt_grid, self.tilt_peaks[:, i]))
            out += peak * x[:, i]
        return out

    def validity(self, spins, magnitudes) -> tuple[np.ndarray, np.ndarray]:
        """The peak-tilt bound [rad] (``peak_tilt``) and the validity tier (``models.validity``,
        int8: 0 none .. 3 invalid) it and its nutation phase drift give, per sample."""
        p = np.asarray(spins, dtype=float)
        tilt = self.peak_tilt(p, magnitudes)
        drift = validity.nutation_phase_drift(self.vehicle, p, tilt)
        return tilt, validity.tier(tilt, drift).astype(np.int8)

    def direction(self, magnitudes, azimuths, spins) -> tuple[np.ndarray, np.ndarray]:
        """``Y = sum_i G_i x_i e^{i phi_i}`` as (Re, Im) per sample [rad], in real arithmetic over
        the disturbances present; ``magnitudes`` and ``azimuths`` (n, 4) [SI], ``spins`` (n,)."""
        return _summed(self.gains(spins), magnitudes, azimuths)

    def sigma(self, magnitudes, azimuths, spins, scales=None) -> np.ndarray:
        """sigma at burnout per sample [rad], from the undisturbed velocity (gravity included);
        ``scales`` (n, 7) carried by the scale laws when the table is ``scaled`` (as ``evaluate``)."""
        if self.scaled and scales is not None:
            sc = np.asarray(scales, dtype=float)
            d = self.scaled_direction(magnitudes, azimuths, spins, sc)
            return self._scaled_sigma(d, burnout_velocity(self.vehicle, self.gravity, sc))
        yr, yi = self.direction(magnitudes, azimuths, spins)
        return self._sigma(yr, yi)

    def _scaled_sigma(self, d: dict, vu) -> np.ndarray:
        yr, yi, V = d["yr"], d["yi"], d["speed"]
        if not has_gravity(self.gravity):
            return np.hypot(yr, yi)
        # the part of dv = V (0, Re Y, Im Y) normal to v_u, over |v_u| (models.reference)
        speed_u = np.sqrt(vu[0] ** 2 + vu[1] ** 2 + vu[2] ** 2)
        along = V * (yr * vu[1] + yi * vu[2]) / speed_u
        return np.sqrt(np.maximum((V * np.hypot(yr, yi)) ** 2 - along**2, 0.0)) / speed_u

    def _sigma(self, yr, yi):
        if has_gravity(self.gravity):
            return surrogate_sigma(self.vehicle, self.gravity, self.vehicle.burn_time, yr + 1j * yi)
        return np.hypot(yr, yi)

    @property
    def scaled(self) -> bool:
        """Whether the table carries the vehicle scales (built with ``ratio_range``)."""
        return self.component_grid is not None

    def components(self, spins, ratios) -> np.ndarray:
        """Component gains (n, 5) at stretched spins ``spins`` [rad/s] and inertia-ratio scales
        ``ratios``: a cubic spline in spin on each ratio node, and cubic Lagrange interpolation
        over the four nodes around each ratio (one node: the spline alone); computed directly,
        one sample a call, outside the table (so a sample's value never depends on the others)."""
        P, r = np.asarray(spins, dtype=float), np.asarray(ratios, dtype=float)
        if self._component_splines is None:
            from scipy.interpolate import CubicSpline

            self._component_splines = ([CubicSpline(self.spin_grid, c, axis=0) for c in self.component_grid]
                                       if len(self.spin_grid) > 1 else None)
        nodes = self.ratio_grid
        single_spin = len(self.spin_grid) == 1
        inside = (P == self.spin_grid[0]) if single_spin else (P >= self.spin_grid[0]) & (P <= self.spin_grid[-1])
        if len(nodes) == 1:
            inside &= r == nodes[0]
        else:
            inside &= (r >= nodes[0]) & (r <= nodes[-1])
        out = np.zeros((len(P), 5), dtype=complex)
        rows = np.flatnonzero(inside)

        def at(node: int, q: np.ndarray) -> np.ndarray:
            if single_spin:
                return np.broadcast_to(self.component_grid[node, 0], (len(q), 5))
            return self._component_splines[node](q)

        if len(nodes) == 1:
            out[rows] = at(0, P[rows])
        else:
            step = nodes[1] - nodes[0]
            x = (r[rows] - nodes[0]) / step
            first = np.clip(np.floor(x).astype(np.int64) - 1, 0, len(nodes) - 4)
            t = x - first  # in [0, 3]: the sample's place among its four nodes
            weights = (-(t - 1) * (t - 2) * (t - 3) / 6, t * (t - 2) * (t - 3) / 2,
                       -t * (t - 1) * (t - 3) / 2, t * (t - 1) * (t - 2) / 6)
            weights = np.column_stack(weights)  # (m, 4): each sample's weight on nodes first .. first + 3
            for node in range(len(nodes)):
                use = np.flatnonzero((first <= node) & (first >= node - 3))
                if len(use):
                    w = weights[use, node - first[use]]
                    out[rows[use]] += w[:, None] * at(node, P[rows[use]])
        for i in np.flatnonzero(~inside):
            out[i] = linear.component_gains(_with_ratio(self.vehicle, float(r[i])), [float(P[i])])[0]
        return out

    def scaled_direction(self, magnitudes, azimuths, spins, scales) -> dict[str, np.ndarray]:
        """The scale laws: ``Y`` (Re, Im) [rad] of vehicles with scale factors ``scales`` (n, 7),
        the stretched spins, the no-gravity burnout speed ``V`` [m/s] and each disturbance's
        factor on its nominal peak tilt (module notes of ``linear_surrogate_for``, docs/models.md).

        In the stretched time ``tau = t / s_t`` a scaled vehicle is the nominal one spinning at ``P
        = p s_t`` with ``I_x / I`` times ``r = s_x / s_I`` (the ratio nodes), forced by each
        disturbance's nominal moment times ``k_delta = s_t^2 s_l s_T / s_I`` (misalignment),
        ``k_d = s_t^2 s_T / s_I`` (offset), ``J_xe / s_I`` with ``J_xe = (s_x I_x(0) - s_I I(0))
        epsilon`` (principal axis), a start rate ``s_t q0``, and ``Y = (a / V) int (T/m) (X + u
        e^{i P tau}) dtau`` with ``a = s_t s_T / s_m`` and ``V = s_V V0 + a dV``. Exact for the linear
        model without jet damping; with it, the damping profile is the nominal one in stretched time.
        """
        sc = np.asarray(scales, dtype=float)
        col = {name: sc[:, i] for i, name in enumerate(SCALE_NAMES)}
        st, sT, sI = col["burn_time"], col["thrust"], col["transverse_inertia"]
        P = np.asarray(spins, dtype=float) * st
        r = col["roll_inertia"] / sI
        C = self.components(P, r)
        v = self.vehicle
        ix0, i0 = v.roll_inertia.initial, v.transverse_inertia.initial
        dv = float(speed_gain(v, v.burn_time)[0])
        a = speed_gain_factor(sc)
        V = col["initial_speed"] * v.initial_speed + a * dv
        f = a * (v.initial_speed + dv) / V  # the components are over the nominal speed
        k_delta = st * st * col["nozzle_distance"] * sT / sI
        k_offset = st * st * sT / sI
        k_product = (col["roll_inertia"] * ix0 - sI * i0) / sI
        G = (k_delta[:, None] * C[:, :1] + C[:, 1:2], k_offset[:, None] * C[:, 2:3],
             k_product[:, None] * C[:, 3:4], st[:, None] * C[:, 4:5])
        G = np.concatenate(G, axis=1) * f[:, None]
        yr, yi = _summed(G, magnitudes, azimuths)
        tilt = np.column_stack([k_delta, k_offset, k_product / (ix0 - i0) if ix0 != i0 else k_product * 0, st])
        return {"yr": yr, "yi": yi, "spins": P, "ratios": r, "speed": V, "tilt_factors": tilt}

    def evaluate(self, magnitudes, azimuths, spins, scales=None) -> dict[str, np.ndarray]:
        """Per-sample outputs: ``sigma`` (``sigma``), ``gamma``, ``lambda`` and ``speed`` of the
        burnout velocity, ``Y`` (complex), ``peak_body_tilt_bound`` [rad] and the validity
        ``tier`` (``validity``). ``scales`` (n, 7): the samples' vehicle scales, carried by the
        scale laws (``scaled_direction``) when the table was built for them (``scaled``); a
        table without them takes the nominal vehicle."""
        spins = np.asarray(spins, dtype=float)
        if self.scaled and scales is not None:
            return self._evaluate_scaled(magnitudes, azimuths, spins, np.asarray(scales, dtype=float))
        yr, yi = self.direction(magnitudes, azimuths, spins)
        tb = self.vehicle.burn_time
        V = self.vehicle.initial_speed + float(speed_gain(self.vehicle, tb)[0])
        # burnout velocity v_u + V (0, Re Y, Im Y) in reference axes (``models.reference``)
        vu = burnout_velocity(self.vehicle, self.gravity, np.ones((1, N_SCALES)))
        vx, vy, vz = vu[0][0], vu[1][0] + V * yr, vu[2][0] + V * yi
        horizontal = np.hypot(vx, vy)
        out = {"gamma": np.arctan2(vz, horizontal), "lambda": np.arctan2(vy, vx),
               "speed": np.hypot(horizontal, vz), "sigma": self._sigma(yr, yi)}
        tilt, tier = self.validity(spins, magnitudes)
        out.update(Y=yr + 1j * yi, peak_body_tilt_bound=tilt, tier=tier)
        return out

    def _evaluate_scaled(self, magnitudes, azimuths, spins, scales) -> dict[str, np.ndarray]:
        d = self.scaled_direction(magnitudes, azimuths, spins, scales)
        yr, yi, V = d["yr"], d["yi"], d["speed"]
        vu = burnout_velocity(self.vehicle, self.gravity, scales)
        vx, vy, vz = vu[0], vu[1] + V * yr, vu[2] + V * yi
        horizontal = np.hypot(vx, vy)
        sigma = self._scaled_sigma(d, vu)
        x = np.abs(magnitudes)
        tilt = np.zeros(len(spins))
        P = d["spins"]
        q = np.clip(P, self.tilt_grid[0], self.tilt_grid[-1]) if len(self.tilt_grid) > 1 else None
        for i in range(N_DIST):
            if not np.any(x[:, i]):
                continue
            peak = (self.tilt_peaks[0, i] if q is None else np.interp(q, self.tilt_grid, self.tilt_peaks[:, i]))
            tilt += peak * np.abs(d["tilt_factors"][:, i]) * x[:, i]
        drift = validity.nutation_phase_drift(self.vehicle, P * d["ratios"], tilt)
        return {"gamma": np.arctan2(vz, horizontal), "lambda": np.arctan2(vy, vx),
                "speed": np.hypot(horizontal, vz), "sigma": sigma, "Y": yr + 1j * yi,
                "peak_body_tilt_bound": tilt, "tier": validity.tier(tilt, drift).astype(np.int8)}


# Inertia-ratio nodes of the scale laws: cubic Lagrange interpolation over the ratio scale r of
# the nutation phase r n t_b, this many nodes a period of it (8: within 3e-4 of the direct gains
# of the scaled vehicle on scout_monte_carlo.yaml, tests/test_surrogate.py, where the surrogate's
# own error against the 6-DOF is 1e-3 to 3e-2), spanning the range plus one node each side.
RATIO_POINTS_PER_PERIOD = 8


def _summed(G: np.ndarray, magnitudes: np.ndarray, azimuths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``sum_i G_i x_i e^{i phi_i}`` as (Re, Im) per sample, in real arithmetic over the
    disturbances present (a disturbance zero on every sample adds nothing, not even a rounding)."""
    n = len(G)
    yr, yi = np.zeros(n), np.zeros(n)
    for i in range(N_DIST):
        x = magnitudes[:, i]
        if not np.any(x):
            continue
        c, s_ = x * np.cos(azimuths[:, i]), x * np.sin(azimuths[:, i])
        g = G[:, i]
        yr += g.real * c - g.imag * s_
        yi += g.real * s_ + g.imag * c
    return yr, yi


def _ratio_grid(vehicle: Vehicle, spin_high: float, low: float, high: float) -> np.ndarray:
    """Uniform nodes over [low, high] (at least four, the range centred when it is one point)."""
    lo, hi = float(low), float(high)
    if hi == lo == 1.0:
        return np.array([1.0])
    phase = spin_high * vehicle.burn_time * vehicle.inertia_ratio_range()[1]  # nutation phase [rad]
    step = 2.0 * math.pi / (RATIO_POINTS_PER_PERIOD * max(phase, 1e-9))  # the phase is r times it
    count = max(4, math.ceil((hi - lo) / step) + 3)
    pad = 0.5 * ((count - 1) * step - (hi - lo))
    return lo - pad + step * np.arange(count)


def _with_ratio(vehicle: Vehicle, ratio: float) -> Vehicle:
    """The vehicle with its roll inertia times ``ratio`` (I_x / I times ``ratio``)."""
    if ratio == 1.0:
        return vehicle
    ix = vehicle.roll_inertia
    return replace(vehicle, roll_inertia=Profile(ix.times, tuple(ratio * x for x in ix.values)))


__all__ = ["GAIN_GUARD", "GAIN_REFERENCE", "GainModel", "GainTable", "SURROGATE_MAX_WORK", "gain_model",
           "linear_gain_model", "r110_gain_model", "tabulated_gain_model"]
