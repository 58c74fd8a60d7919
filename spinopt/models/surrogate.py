"""One surrogate interface: the linear small-angle model and R-110's closed form behind one
``Surrogate``, and the batched table the Monte Carlo evaluates either on.

Both surrogates are linear in the disturbances (docs/models.md): ``Y(t_b) = sum_i G_i(p) x_i
e^{i phi_i}`` with per-disturbance complex gains ``G_i`` against the spin ``p``, so sigma at burnout
is ``|Y|`` measured from the undisturbed velocity (``models.reference``). A ``Surrogate`` gives

- ``complex_gains(spins)``: the gains ``(n, 4)`` complex, vectorised in NumPy;
- ``gains_function()``: the same as a CasADi function of the spin (``spin_rate -> gains (8,)``,
  (re, im) per disturbance in ``linear.GAIN_NAMES`` order), differentiable for the NLPs;
- ``peak_tilts(spins)``: each disturbance's peak body tilt at unit magnitude, the small-angle
  validity of the surrogate's own motion;
- ``sigma_function()``: sigma of one parameter vector (``params (9,) -> sigma``), derived from
  ``gains_function`` (what export writes);
- ``warnings(active)``: what the surrogate says of its own fit to the vehicle (R-110's fits).

``LinearSurrogate`` and ``R110Surrogate`` implement it (``surrogate_for`` by name). Everything else
is derived from it: the design's gain magnitudes (``design.gains.GainModel``, from
``gains_function`` and ``complex_gains``) and ``GainTable``: a surrogate's complex gains on a spin
grid fine enough for their phase (cubic spline in spin), with each disturbance's peak body tilt for
the validity tier, giving sigma of many samples with random azimuths at once (``sigma``,
``evaluate``): the Monte Carlo's (and, on the linear model, the probabilistic design's and the
6-DOF screen's) surrogate. Its build is bounded (``SURROGATE_MAX_WORK``). A dispersed vehicle is
carried by the linear model's scale laws (``scaled_direction``); a surrogate without them (R-110,
whose fits change with the vehicle) is refitted on each sample's scaled vehicle.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import ClassVar, Sequence

import casadi as ca
import numpy as np

from ..checks import check_choice
from ..errors import SpinoptError
from ..options import R110_FIT_METHODS, R110_INERTIA_RATIOS, SURROGATE_CHOICES
from ..units import RPM
from ..disturbances import DISTURBANCES
from ..vehicle import (DISTURBANCE_NAMES, N_SCALES, PARAM_INDEX, PARAM_NAMES, SCALE_NAMES, Profile, Vehicle,
                       scaled_vehicle)
from . import linear, r110, validity
from .complex import Cx, cabs
from .reference import burnout_velocity, has_gravity, speed_gain, speed_gain_factor, surrogate_sigma

N_DIST = len(DISTURBANCE_NAMES)
N_COMPONENTS = len(linear.COMPONENT_NAMES)

# ------------------------------------------------------------------------------------------------
# The interface


class Surrogate(ABC):
    """A surrogate linear in the disturbances, for one vehicle [SI].

    ``name`` is its ``SURROGATE_CHOICES`` entry; ``scale_laws``: whether ``GainTable`` carries a
    dispersed vehicle by the linear model's scale laws (else it refits each sample's vehicle,
    ``with_vehicle``).
    """

    name: ClassVar[str]
    scale_laws: ClassVar[bool] = False
    vehicle: Vehicle

    @abstractmethod
    def complex_gains(self, spins) -> np.ndarray:
        """``G_i(p)`` (n, 4) complex [rad per SI unit] at ``spins`` [rad/s], ``DISTURBANCE_NAMES`` order."""

    @abstractmethod
    def gains_function(self) -> ca.Function:
        """CasADi ``spin_rate [rad/s] -> gains (8,)``: (re, im) of each ``G_i``, ``linear.GAIN_NAMES`` order."""

    @abstractmethod
    def peak_tilts(self, spins) -> np.ndarray:
        """Each disturbance's peak body tilt over the burn at unit magnitude (n, 4) [rad per SI unit]."""

    @abstractmethod
    def with_vehicle(self, vehicle: Vehicle) -> "Surrogate":
        """The same surrogate, with the same options, for another vehicle."""

    def sample_gains(self, vehicles: Sequence[Vehicle], spins) -> np.ndarray:
        """Each sample's ``complex_gains`` (n, 4) on its own vehicle (the same object for samples
        that share one) at its own spin [rad/s]."""
        p = np.asarray(spins, dtype=float)
        return np.array([self.with_vehicle(v).complex_gains(p[k:k + 1])[0] for k, v in enumerate(vehicles)])

    def work_per_spin(self, spin_high: float) -> int:
        """Work units (segment evaluations) one spin's gains cost, up to spin ``spin_high`` [rad/s]."""
        return 1

    def warnings(self, active: Sequence[str] = DISTURBANCE_NAMES) -> list[str]:
        """What the surrogate says of its own fit to the vehicle, for disturbances ``active``."""
        return []

    def sigma_function(self) -> ca.Function:
        """CasADi ``{name}_sigma(params (9,)) -> sigma`` [rad] at burnout, ``PARAM_NAMES`` order [SI]:
        ``|sum_i G_i(p) x_i e^{i phi_i}|`` on ``gains_function`` (derivative 0 at zero disturbance)."""
        params = ca.MX.sym("params", len(PARAM_NAMES))
        g = self.gains_function()(params[PARAM_INDEX["spin_rate"]])
        y = Cx(0.0, 0.0)
        for i, name in enumerate(DISTURBANCE_NAMES):
            z = Cx.polar(params[PARAM_INDEX[name]], params[PARAM_INDEX[name + "_azimuth"]])
            y = y + Cx(g[2 * i], g[2 * i + 1]) * z
        return ca.Function(f"{self.name}_sigma", [params], [cabs(y)], ["params"], ["sigma"])


@dataclass(frozen=True)
class LinearSurrogate(Surrogate):
    """The linear small-angle model (``spinopt.models.linear``): its gains by segment propagation.

    ``max_spin_rate`` [rad/s]: the top of the spins ``gains_function`` covers (None: the model's
    default, ``linear.DEFAULT_MAX_SPIN_RATE``); ``segments`` per burn as ``linear.gains`` takes it.
    """

    name: ClassVar[str] = "linear"
    scale_laws: ClassVar[bool] = True
    vehicle: Vehicle
    max_spin_rate: float | None = None
    segments: int = linear.DEFAULT_SEGMENTS

    def complex_gains(self, spins) -> np.ndarray:
        return np.asarray(linear.gains(self.vehicle, spins, segments=self.segments))

    def gains_function(self) -> ca.Function:
        top = {} if self.max_spin_rate is None else {"max_spin_rate": float(self.max_spin_rate)}
        return linear.gains_function(self.vehicle, segments=self.segments, **top)

    def peak_tilts(self, spins) -> np.ndarray:
        return np.column_stack([linear.peak_tilt_bound(self.vehicle, spins, np.eye(N_DIST)[i], segments=self.segments)
                                for i in range(N_DIST)])

    def with_vehicle(self, vehicle: Vehicle) -> "LinearSurrogate":
        return replace(self, vehicle=vehicle)

    def work_per_spin(self, spin_high: float) -> int:
        return len(linear.segment_nodes(self.vehicle, spin_high, segments=self.segments)) - 1


@dataclass(frozen=True)
class R110Surrogate(Surrogate):
    """R-110's closed form (``spinopt.models.r110``) with its fit options (``fit``:
    ``R110_FIT_METHODS``, ``inertia_ratio``: ``R110_INERTIA_RATIOS``); the fitted constants are
    made once (``fitted``). ``warnings`` are R-110's fit warnings (``r110.fit_warnings``)."""

    name: ClassVar[str] = "r110"
    vehicle: Vehicle
    fit: str = "least_squares"
    inertia_ratio: str = "ignition"

    def __post_init__(self):
        check_choice(self.fit, R110_FIT_METHODS, "fit")
        check_choice(self.inertia_ratio, R110_INERTIA_RATIOS, "inertia_ratio")

    @cached_property
    def fitted(self) -> r110.R110Fit:
        """R-110's fitted constants for the vehicle (``r110.fit_constants``)."""
        return r110.fit_constants(self.vehicle, fit=self.fit, inertia_ratio=self.inertia_ratio)

    def complex_gains(self, spins) -> np.ndarray:
        return r110.gains(self.vehicle, spins, fitted=self.fitted)

    def gains_function(self) -> ca.Function:
        return r110.gains_function(self.vehicle, fit=self.fit, inertia_ratio=self.inertia_ratio)

    def peak_tilts(self, spins) -> np.ndarray:
        return r110.unit_peak_tilts(spins, self.fitted)

    def with_vehicle(self, vehicle: Vehicle) -> "R110Surrogate":
        return R110Surrogate(vehicle, self.fit, self.inertia_ratio)

    def sample_gains(self, vehicles: Sequence[Vehicle], spins) -> np.ndarray:
        fits: dict[int, r110.R110Fit] = {}
        for v in vehicles:  # one fit a vehicle; the closed form of all samples at once
            if id(v) not in fits:
                fits[id(v)] = self.fitted if v is self.vehicle else self.with_vehicle(v).fitted
        return r110.gains(self.vehicle, spins, fitted=r110.stack_fits([fits[id(v)] for v in vehicles]))

    def warnings(self, active: Sequence[str] = DISTURBANCE_NAMES) -> list[str]:
        return r110.fit_warnings(self.fitted, tuple(n for n in r110.MOMENT_SOURCES if n in active))


SURROGATES = {"linear": LinearSurrogate, "r110": R110Surrogate}


def surrogate_for(name: str, vehicle: Vehicle, **options) -> Surrogate:
    """The surrogate ``name`` (``SURROGATE_CHOICES``) of ``vehicle``, with its ``options``
    (``LinearSurrogate``'s or ``R110Surrogate``'s fields)."""
    return SURROGATES[check_choice(name, SURROGATE_CHOICES, "surrogate")](vehicle, **options)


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
    """A surrogate's complex gains over a spin range, for per-sample evaluation [SI].

    Built by ``GainTable.build``; holds arrays and its ``surrogate`` (a frozen dataclass), so it
    pickles to Dask workers. ``spin_grid`` (m,) [rad/s] and ``gain_grid`` (m, 4) complex [rad per
    SI unit]: the gains; ``tilt_grid`` (k,) and ``tilt_peaks`` (k, 4) [rad per SI unit]: each
    disturbance's peak body tilt over the burn at unit magnitude (NaN when built without them).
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
    surrogate: Surrogate | None = None  # None: the linear model of ``vehicle``
    # a dispersed vehicle on a surrogate without scale laws: each sample refitted (``_evaluate_refit``)
    refit: bool = False
    _spline: object = field(default=None, repr=False)
    _component_splines: object = field(default=None, repr=False)

    @classmethod
    def build(cls, source: Surrogate | Vehicle, gravity, spin_low: float, spin_high: float, *,
              tilt: bool = True, path=None, key: str = "spin_rate",
              ratio_range: tuple[float, float] | None = None, threads: int = 1) -> "GainTable":
        """Gains of ``source`` (a ``Surrogate``, or a vehicle for its ``LinearSurrogate``) on
        ``[spin_low, spin_high]`` [rad/s] (one spin when they are equal); ``tilt``: also the
        per-disturbance peak tilts (``peak_tilt``, the validity tier). ``ratio_range`` (low, high):
        the vehicle is dispersed; on the linear model the table then also holds the component gains
        for the scale laws (``scaled_direction``), over inertia-ratio scales ``s_x / s_I`` in that
        range, with spins then the stretched spins ``p s_t``; on a surrogate without scale laws its
        samples are refitted (``refit``). ``threads``: the ratio nodes' tables built side by side
        (NumPy releases the GIL in their array work). A build past ``SURROGATE_MAX_WORK`` raises a
        SpinoptError naming ``path`` and ``key``."""
        surrogate = source if isinstance(source, Surrogate) else LinearSurrogate(source)
        vehicle = surrogate.vehicle
        lo, hi = float(spin_low), float(spin_high)
        ratio = max(vehicle.inertia_ratio_range()[1], 1e-3)
        phase_period = 2.0 * math.pi / (max(1.0, ratio) * vehicle.burn_time)
        ripple_period = 2.0 * math.pi / (ratio * vehicle.burn_time)
        # counted before anything is allocated: a burn time or spin range off by powers of ten
        # (a fuzzed 300000 s burn asked for 2.3e7 spins) is refused at once, not run for hours
        n_gain = _grid_points(lo, hi, phase_period, GAIN_POINTS_PER_PERIOD)
        n_tilt = _grid_points(lo, hi, ripple_period, TILT_POINTS_PER_PERIOD) if tilt else 0
        laws = ratio_range is not None and surrogate.scale_laws
        ratios = _ratio_grid(vehicle, hi, *ratio_range) if laws else None
        n_ratio = 0 if ratios is None else len(ratios)
        segments = surrogate.work_per_spin(hi)
        work = (n_gain * (1 + n_ratio) + n_tilt) * segments
        if work > SURROGATE_MAX_WORK:
            raise SpinoptError(
                f"the {surrogate.name} surrogate over spins of {lo / RPM:.4g} to {hi / RPM:.4g} rpm on a "
                f"{vehicle.burn_time:.4g} s burn needs {n_gain + n_tilt} spins of {segments} segments "
                f"each ({work:.3g} segment evaluations, more than the {SURROGATE_MAX_WORK:.3g} a run "
                "may take): check burn_time and the spin's units and dispersion, or narrow the "
                "spin range", path=path, argument=key)
        spins = _grid(lo, hi, phase_period, GAIN_POINTS_PER_PERIOD)
        tilt_spins = _grid(lo, hi, ripple_period, TILT_POINTS_PER_PERIOD) if tilt else np.array([lo])
        gains = surrogate.complex_gains(spins)
        peaks = surrogate.peak_tilts(tilt_spins) if tilt else np.full((1, N_DIST), np.nan)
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
                   components, surrogate, refit=ratio_range is not None and not laws)

    def __post_init__(self):
        if self.surrogate is None:
            self.surrogate = LinearSurrogate(self.vehicle)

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
            out[i] = self.surrogate.complex_gains([float(p[i])])[0]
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
        if self.refit and scales is not None:
            return self._evaluate_refit(magnitudes, azimuths, spins, np.asarray(scales, dtype=float))["sigma"]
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
        out = np.zeros((len(P), N_COMPONENTS), dtype=complex)
        rows = np.flatnonzero(inside)

        def at(node: int, q: np.ndarray) -> np.ndarray:
            if single_spin:
                return np.broadcast_to(self.component_grid[node, 0], (len(q), N_COMPONENTS))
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
        disturbance's nominal forcing components times their registry scale laws (``scale_laws``:
        ``s_t^2 s_l s_T / s_I`` on the misalignment's moment, ``s_t q0`` for a start rate, ...), and ``Y = (a / V) int (T/m) (X + u
        e^{i P tau}) dtau`` with ``a = s_t s_T / s_m`` and ``V = s_V V0 + a dV``. Exact for the linear
        model without jet damping; with it, the damping profile is the nominal one in stretched time.
        """
        sc = np.asarray(scales, dtype=float)
        col = {name: sc[:, i] for i, name in enumerate(SCALE_NAMES)}
        st = col["burn_time"]
        P = np.asarray(spins, dtype=float) * st
        r = col["roll_inertia"] / col["transverse_inertia"]
        C = self.components(P, r)
        v = self.vehicle
        dv = float(speed_gain(v, v.burn_time)[0])
        a = speed_gain_factor(sc)
        V = col["initial_speed"] * v.initial_speed + a * dv
        f = a * (v.initial_speed + dv) / V  # the components are over the nominal speed
        G, tilt = scale_laws(v, col, C)
        G = G * f[:, None]
        yr, yi = _summed(G, magnitudes, azimuths)
        return {"yr": yr, "yi": yi, "spins": P, "ratios": r, "speed": V, "tilt_factors": tilt}

    def evaluate(self, magnitudes, azimuths, spins, scales=None) -> dict[str, np.ndarray]:
        """Per-sample outputs: ``sigma`` (``sigma``), ``gamma``, ``lambda`` and ``speed`` of the
        burnout velocity, ``Y`` (complex), ``peak_body_tilt_bound`` [rad] and the validity
        ``tier`` (``validity``). ``scales`` (n, 7): the samples' vehicle scales, carried by the
        scale laws (``scaled_direction``) when the table was built for them (``scaled``), or by
        refitting the surrogate on each sample's vehicle (``refit``); a table without them takes
        the nominal vehicle."""
        spins = np.asarray(spins, dtype=float)
        if self.refit and scales is not None:
            return self._evaluate_refit(magnitudes, azimuths, spins, np.asarray(scales, dtype=float))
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

    def _evaluate_refit(self, magnitudes, azimuths, spins, scales) -> dict[str, np.ndarray]:
        """``evaluate`` of a dispersed vehicle on a surrogate without scale laws (R-110, whose fits
        change with the vehicle): each sample's surrogate refitted on its own scaled vehicle
        (``vehicle.scaled_vehicle``, ``Surrogate.sample_gains``), its gains direct at its spin (no
        spline), samples with equal scales sharing one fit: sigma is ``simulate``'s on that
        vehicle, at a few ms a sample (R-110's fits). The peak-tilt bound and tier, which only
        classify validity, are the nominal vehicle's at the sample's spin (``validity``): the
        closed form's history on every sample would cost 5 times the fits."""
        rows, inverse = np.unique(scales, axis=0, return_inverse=True)
        vehicles = [self.vehicle if np.all(row == 1.0) else scaled_vehicle(self.vehicle, row) for row in rows]
        G = self.surrogate.sample_gains([vehicles[k] for k in inverse.ravel()], spins)
        yr, yi = _summed(G, magnitudes, azimuths)
        vu = burnout_velocity(self.vehicle, self.gravity, scales)
        V = scales[:, SCALE_NAMES.index("initial_speed")] * self.vehicle.initial_speed + speed_gain_factor(
            scales) * float(speed_gain(self.vehicle, self.vehicle.burn_time)[0])
        vx, vy, vz = vu[0], vu[1] + V * yr, vu[2] + V * yi
        horizontal = np.hypot(vx, vy)
        tilt, tier = self.validity(spins, magnitudes)
        return {"gamma": np.arctan2(vz, horizontal), "lambda": np.arctan2(vy, vx),
                "speed": np.hypot(horizontal, vz), "sigma": self._scaled_sigma({"yr": yr, "yi": yi, "speed": V}, vu),
                "Y": yr + 1j * yi, "peak_body_tilt_bound": tilt, "tier": tier}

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


def scale_laws(vehicle: Vehicle, scales: dict, components: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The gains (n, ``N_DIST``) of scaled vehicles from their component gains ``components`` (n,
    ``N_COMPONENTS``, ``linear.COMPONENT_NAMES`` order) by each component's registry scale law
    (``DisturbanceSpec.scale_laws``; ``scales``: name -> factors (n,)), and each disturbance's
    factor on its nominal peak tilt (n, ``N_DIST``): its first component's factor over the factor
    the nominal gain carries (zero where that is zero)."""
    columns, tilts, j = [], [], 0
    for d in DISTURBANCES:
        total = None
        for law in d.scale_laws:
            k = law.factor(scales, vehicle)
            term = (k[:, None] if np.ndim(k) else k) * components[:, j:j + 1]
            if total is None:  # the first component: the disturbance's own tilt factor
                nominal = None if law.nominal is None else law.nominal(vehicle)
                tilts.append(k if nominal is None else (k / nominal if nominal != 0 else k * 0))
            total = term if total is None else total + term
            j += 1
        columns.append(total)
    return np.concatenate(columns, axis=1), np.column_stack(tilts)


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


__all__ = ["GainTable", "LinearSurrogate", "R110Surrogate", "SURROGATES", "SURROGATE_MAX_WORK", "Surrogate",
           "surrogate_for"]
