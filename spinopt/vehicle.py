"""The stage and its disturbances as plain SI data (frozen dataclasses).

Everything here is SI: seconds, kilograms, metres, newtons, radians. Units are parsed once at the
file boundary (``spinopt.problem``) and never again. Time-varying quantities are ``Profile``s,
piecewise linear in time, that evaluate on floats, NumPy arrays and CasADi symbols alike, so the
same vehicle feeds the 6-DOF, the linear model and the R-110 fits.

Conventions (``docs/conventions.md``):
body x forward along the geometric axis; the azimuth ``phi`` of a disturbance is measured in the
body y-z plane from +y toward +z, ``e(phi) = (0, cos phi, sin phi)``.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, make_dataclass, replace
from functools import cached_property, lru_cache

import casadi as ca
import numpy as np

from .disturbances import DISTURBANCES
from .errors import SpinoptError
from .options import JET_DAMPING_MODELS, ROLL_MODELS  # noqa: F401  (ROLL_MODELS: the Vehicle.roll set)

# The parameter vector shared by the 6-DOF right-hand side, the burn function and the surrogates,
# and the disturbances' tables, all derived from the one registry (``spinopt.disturbances``).
# Index it by name (``PARAM_INDEX["thrust_offset"]``), never by hand.
DISTURBANCE_NAMES = tuple(d.name for d in DISTURBANCES)
DISTURBANCE_SI_UNITS = {d.name: d.si_unit for d in DISTURBANCES}
# What messages, titles and reports call each disturbance (the registry's words).
DISTURBANCE_LABELS = {d.name: d.label for d in DISTURBANCES}
# The dimension of each disturbance's magnitude (``spinopt.units.DIMENSIONS``).
DISTURBANCE_DIMENSIONS = {d.name: d.dimension for d in DISTURBANCES}
PARAM_NAMES = ("spin_rate",) + tuple(
    n for name in DISTURBANCE_NAMES for n in (name, name + "_azimuth")
)
PARAM_UNITS = ("rad/s",) + tuple(
    u for name in DISTURBANCE_NAMES for u in (DISTURBANCE_SI_UNITS[name], "rad")
)
PARAM_INDEX = {name: i for i, name in enumerate(PARAM_NAMES)}

# Vehicle dispersion scale factors, dimensionless, 1 = the vehicle as given (``scaled_vehicle``;
# the 6-DOF takes them at run time, so a dispersed vehicle never recompiles). Index by name.
SCALE_NAMES = (
    "thrust",  # T(t) -> s T(t)
    "mass",  # the whole mass profile m(t) -> s m(t)
    "roll_inertia",  # I_x(t) -> s I_x(t)
    "transverse_inertia",  # I(t) -> s I(t)
    "nozzle_distance",  # l(t) -> s l(t)
    "burn_time",  # every profile f(t) -> f(t / s), burn time t_b -> s t_b
    "initial_speed",  # V0 -> s V0
)
SCALE_INDEX = {name: i for i, name in enumerate(SCALE_NAMES)}
N_SCALES = len(SCALE_NAMES)
NOMINAL_SCALES = (1.0,) * N_SCALES



@dataclass(frozen=True)
class Profile:
    """A quantity piecewise linear in time [SI unit of the quantity].

    ``times`` start at 0 and increase strictly; a single point is a constant. Outside the table the
    first and last segments extend linearly, which matters only for RK4 stages that land a hair past
    burnout.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    @classmethod
    def constant(cls, value: float) -> "Profile":
        return cls((0.0,), (float(value),))

    @classmethod
    def linear(cls, initial: float, final: float, burn_time: float) -> "Profile":
        return cls((0.0, float(burn_time)), (float(initial), float(final)))

    @property
    def is_constant(self) -> bool:
        return len(self.values) == 1 or all(v == self.values[0] for v in self.values)

    @property
    def initial(self) -> float:
        return self.values[0]

    def slopes(self) -> tuple[float, ...]:
        return self._slopes

    @cached_property
    def _slopes(self) -> tuple[float, ...]:
        # computed once: every sample and expression needs them, and a motor file's
        # impulse-following tables have up to 2000 rows
        t, v = self.times, self.values
        return tuple((v[k + 1] - v[k]) / (t[k + 1] - t[k]) for k in range(len(t) - 1)) or (0.0,)

    def __call__(self, t):
        """Value at ``t`` [s]: float in, float out; CasADi symbol in, CasADi expression out.

        Written as a sum of hinges ``max(t - t_k, 0)`` so it needs no branches in generated code;
        a longer table (more than ``HINGE_LIMIT`` breakpoints) is looked up instead, by CasADi's
        linear interpolant (the same values, extension and derivative; a binary search in
        generated code rather than a term per breakpoint at every evaluation).
        """
        if isinstance(t, (ca.SX, ca.MX)) and len(self.times) > HINGE_LIMIT + 1:
            return _lookup(self.times, self.values)(t)
        s = self.slopes()
        out = self.values[0] + s[0] * (t - self.times[0])
        for k in range(1, len(s)):
            out = out + (s[k] - s[k - 1]) * ca.fmax(t - self.times[k], 0.0)
        return _as_float(out)

    def rate(self, t):
        """Time derivative at ``t`` [SI unit per s], piecewise constant (right-continuous)."""
        if isinstance(t, (ca.SX, ca.MX)) and len(self.times) > HINGE_LIMIT + 1:
            return _rate_lookup(self.times, self.values)(t)
        s = self.slopes()
        out = s[0] + 0.0 * t
        for k in range(1, len(s)):
            out = out + (s[k] - s[k - 1]) * ca.if_else(t >= self.times[k], 1.0, 0.0)
        return _as_float(out)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Vectorised NumPy evaluation [SI], same linear extension as ``__call__``."""
        t = np.asarray(t, dtype=float)
        if len(self.times) > HINGE_LIMIT + 1:
            times, values, s = np.asarray(self.times), np.asarray(self.values), self.slopes()
            out = np.interp(t, times, values)
            out = np.where(t < times[0], values[0] + s[0] * (t - times[0]), out)
            return np.where(t > times[-1], values[-1] + s[-1] * (t - times[-1]), out)
        s = self.slopes()
        out = self.values[0] + s[0] * (t - self.times[0])
        for k in range(1, len(s)):
            out = out + (s[k] - s[k - 1]) * np.maximum(t - self.times[k], 0.0)
        return out

    def sample_rate(self, t: np.ndarray) -> np.ndarray:
        """Vectorised NumPy time derivative [SI unit per s], right-continuous like ``rate``."""
        t = np.asarray(t, dtype=float)
        if len(self.times) > HINGE_LIMIT + 1:
            k = np.searchsorted(np.asarray(self.times[1:-1]), t, side="right")
            return np.asarray(self.slopes())[k]
        s = self.slopes()
        out = np.full_like(t, s[0])
        for k in range(1, len(s)):
            out = out + (s[k] - s[k - 1]) * (t >= self.times[k])
        return out


# Tables with more breakpoints than this are looked up (an interpolant) in CasADi expressions
# and with np.interp in NumPy, instead of summed hinge by hinge: a motor file's impulse-following
# table of 161 rows made the 6-DOF's generated code take a minute to compile as hinges.
HINGE_LIMIT = 8


# Keyed by content and bounded: one interpolant per distinct table, so the expressions of one
# vehicle share it (and its generated C holds it once); named by the table's hash, so the names
# do not depend on what the process built before. CasADi Functions are immutable.
@lru_cache(maxsize=256)
def _lookup(times: tuple, values: tuple) -> ca.Function:
    """CasADi's linear interpolant through a table."""
    return ca.interpolant(f"spinopt_table_{_table_id(times, values)}", "linear", [list(times)], list(values))


@lru_cache(maxsize=256)
def _rate_lookup(times: tuple, values: tuple) -> ca.Function:
    """The interpolant's slope as a function of a plain symbol, so it can be called on any
    expression of time (``ca.jacobian`` needs a symbol to differentiate by)."""
    tau = ca.SX.sym("t")
    return ca.Function(f"spinopt_table_rate_{_table_id(times, values)}", [tau],
                       [ca.jacobian(_lookup(times, values)(tau), tau)])


def _table_id(times: tuple, values: tuple) -> str:
    return hashlib.sha256(repr((times, values)).encode()).hexdigest()[:16]


def _as_float(x):
    """CasADi maths on floats returns DM; hand floats back as floats."""
    if isinstance(x, ca.DM):
        return float(x)
    return x


def unit_vector(azimuth):
    """e(phi) = (0, cos phi, sin phi) in body axes (docs/conventions.md)."""
    return ca.vertcat(0.0, ca.cos(azimuth), ca.sin(azimuth))


@dataclass(frozen=True)
class Vehicle:
    """Mass properties, thrust and geometry of the stage over its burn [SI].

    ``nozzle_distance`` is the distance from the cg aft to the nozzle-exit plane [m] (R-110's
    ``r_e``); the nozzle-exit point in body axes is ``(-l, 0, 0)``.
    """

    burn_time: float  # [s]
    thrust: Profile  # [N]
    mass: Profile  # [kg]
    roll_inertia: Profile  # I_x [kg m^2]
    transverse_inertia: Profile  # I = I_y = I_z [kg m^2]
    nozzle_distance: Profile  # l [m]
    initial_speed: float  # V0 [m/s]
    nozzle_exit_radius: float = 0.0  # r_n [m], used by jet_damping "mass_flow"
    jet_damping: str = "none"  # one of JET_DAMPING_MODELS
    jet_damping_coefficient: Profile | None = None  # c' [N m s] for jet_damping "coefficient"
    roll: str = "constant"  # one of ROLL_MODELS (docs/conventions.md, options)
    roll_torque: Profile | None = None  # [N m] about +x, with roll "free" (spin motors, swirl)
    jet_coriolis: bool = False  # the Coriolis force of the flow inside the body, -2 mdot omega x r_e

    def options(self) -> dict:
        """The physics options this vehicle runs with (docs/conventions.md, options)."""
        return {"jet_damping": self.jet_damping, "roll": self.roll,
                "roll_torque": self.roll_torque is not None, "jet_coriolis": self.jet_coriolis}

    def roll_damping_coefficient(self, t):
        """Roll jet-damping coefficient c'_x [N m s] with ``roll="free"``: ``mdot r_n^2 / 2 +
        dI_x/dt`` (the chamber gas turns with the case; the exhaust leaves through the exit disk
        with its angular momentum, docs/conventions.md); 0 with ``roll="constant"``."""
        if self.roll == "constant":
            return 0.0 * t
        return self.mass_flow(t) * self.nozzle_exit_radius**2 / 2.0 + self.roll_inertia.rate(t)

    def spin_history(self, spin_rate: float, t) -> np.ndarray:
        """The spin p(t) [rad/s] of the torque-free roll equation ``I_x dp/dt = -c'_x p + T_roll``
        at small transverse rates (exact for an axisymmetric body): ``spin_rate`` throughout with
        ``roll="constant"``; by quadrature with ``roll="free"``. ``t`` increasing from 0 [s]."""
        t = np.asarray(t, dtype=float)
        if self.roll == "constant":
            return np.full_like(t, spin_rate)
        fine = np.union1d(t, np.linspace(0.0, float(t[-1]), 2049))
        ix = self.roll_inertia.sample(fine)
        cx = -self.mass.sample_rate(fine) * self.nozzle_exit_radius**2 / 2.0 + self.roll_inertia.sample_rate(fine)
        torque = self.roll_torque.sample(fine) if self.roll_torque is not None else np.zeros_like(fine)
        # p' = -a p + b: integrating factor E = exp(int a), p = (p0 + int b E) / E (trapezoids).
        a, b = cx / ix, torque / ix
        dt = np.diff(fine)
        log_e = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * dt)])
        e = np.exp(log_e)
        integral = np.concatenate([[0.0], np.cumsum(0.5 * (b[1:] * e[1:] + b[:-1] * e[:-1]) * dt)])
        return np.interp(t, fine, (spin_rate + integral) / e)

    def mass_flow(self, t):
        """Propellant outflow mdot = -dm/dt [kg/s] (positive while burning)."""
        return -self.mass.rate(t)

    def damping_coefficient(self, t):
        """Transverse jet-damping coefficient c' [N m s] (docs/conventions.md, Jet damping).

        ``mass_flow``: ``c' = mdot (l^2 + r_n^2/4) + dI/dt``. R-110 (after eq. 10) has
        ``mdot r_e^2 + dI/dt``, a point exit; the exit-plane integral adds ``mdot r_n^2 / 4``
        (Eke and Nanjangud), without which a uniformly burning cylinder is anti-damped.
        """
        if self.jet_damping == "none":
            return 0.0 * t
        if self.jet_damping == "coefficient":
            return self.jet_damping_coefficient(t)
        if self.jet_damping == "mass_flow":
            arm = self.nozzle_distance(t)
            return self.mass_flow(t) * (arm * arm + self.nozzle_exit_radius**2 / 4.0) + (
                self.transverse_inertia.rate(t)
            )
        raise ValueError(
            f"jet_damping must be one of {', '.join(JET_DAMPING_MODELS)}, not {self.jet_damping!r}"
        )

    def sample_damping_coefficient(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        if self.jet_damping == "none":
            return np.zeros_like(t)
        if self.jet_damping == "coefficient":
            return self.jet_damping_coefficient.sample(t)
        arm = self.nozzle_distance.sample(t)
        mdot = -self.mass.sample_rate(t)
        return mdot * (arm * arm + self.nozzle_exit_radius**2 / 4.0) + self.transverse_inertia.sample_rate(t)

    def product_of_inertia(self, misalignment):
        """Tensor element J_xe [kg m^2] for a principal-axis misalignment epsilon [rad].

        R-110 eq. 31, ``tan 2 epsilon = 2 I_xy / (I_x - I)``, taken at ignition and held constant
        through the burn (a constructional imbalance), so the tilt itself varies as I_x - I does.
        """
        ix0 = self.roll_inertia.initial
        i0 = self.transverse_inertia.initial
        return _as_float(0.5 * (ix0 - i0) * ca.tan(2.0 * misalignment))

    def inertia_ratio_range(self) -> tuple[float, float]:
        """(min, max) of I_x / I over the burn, on the union of both tables' breakpoints."""
        grid = sorted({0.0, self.burn_time, *self.roll_inertia.times, *self.transverse_inertia.times})
        grid = np.array([g for g in grid if 0.0 <= g <= self.burn_time])
        grid = np.union1d(grid, np.linspace(0.0, self.burn_time, 65))
        ratio = self.roll_inertia.sample(grid) / self.transverse_inertia.sample(grid)
        return float(ratio.min()), float(ratio.max())


@dataclass(frozen=True)
class Disturbance:
    value: float = 0.0  # SI magnitude (rad, m or rad/s)
    azimuth: float = 0.0  # [rad] in the body y-z plane from +y toward +z


class _DisturbanceSet:
    """The methods of ``Disturbances`` (its fields come from the registry, one per disturbance)."""

    def params(self, spin_rate: float) -> list[float]:
        """The parameter vector in ``PARAM_NAMES`` order [SI]."""
        out = [float(spin_rate)]
        for name in DISTURBANCE_NAMES:
            d = getattr(self, name)
            out += [d.value, d.azimuth]
        return out

    def only(self, name: str, value=None, azimuth=None) -> "Disturbances":
        """These disturbances with all but ``name`` set to zero (for per-disturbance studies);
        ``value`` (its magnitude) and ``azimuth`` in SI, as pint Quantities or as text such as
        ``"0.2 deg"`` (``units.si_value``)."""
        from .units import si_value

        if value is not None:
            value = si_value(value, DISTURBANCE_DIMENSIONS[name], "value")
        if azimuth is not None:
            azimuth = si_value(azimuth, "angle", "azimuth")
        d = getattr(self, name)
        d = replace(d, value=d.value if value is None else value,
                    azimuth=d.azimuth if azimuth is None else azimuth)
        return replace(Disturbances(), **{name: d})

    def scaled(self, factor: float) -> "Disturbances":
        return Disturbances(**{
            n: replace(getattr(self, n), value=getattr(self, n).value * factor) for n in DISTURBANCE_NAMES
        })

    def amplitudes(self) -> np.ndarray:
        """Complex amplitudes ``x_i e^{i phi_i}`` (one per disturbance) in DISTURBANCE_NAMES order [SI]."""
        return np.array([getattr(self, n).value * np.exp(1j * getattr(self, n).azimuth)
                         for n in DISTURBANCE_NAMES])

    def active(self) -> tuple[str, ...]:
        return tuple(n for n in DISTURBANCE_NAMES if getattr(self, n).value != 0.0)


# One field per registry entry, each a ``Disturbance`` [SI magnitude, azimuth rad], zero by default:
# ``Disturbances(thrust_offset=Disturbance(1e-3, 0.5))``.
Disturbances = make_dataclass(
    "Disturbances", [(n, Disturbance, field(default_factory=Disturbance)) for n in DISTURBANCE_NAMES],
    bases=(_DisturbanceSet,), frozen=True)
Disturbances.__module__ = __name__
Disturbances.__doc__ = ("The stage's disturbances [SI], one ``Disturbance`` (magnitude, azimuth) per "
                        "registry entry (``spinopt.disturbances.DISTURBANCES``): " + ", ".join(DISTURBANCE_NAMES))


def check_vehicle(vehicle: Vehicle, needs_speed: bool = True) -> None:
    """SpinoptError unless ``vehicle`` is usable: a finite positive burn time, mass and inertias
    positive over the whole burn, and (``needs_speed``, the surrogates divide by it) V0 > 0.

    Problem files are checked in more detail when they are read (``spinopt.problem``); this guards
    vehicles built in Python.
    """
    tb = vehicle.burn_time
    if not (math.isfinite(tb) and tb > 0):
        raise SpinoptError(f"must be a positive, finite time; got {tb} s", argument="vehicle.burn_time")
    ts = np.linspace(0.0, tb, 65)
    for name in ("mass", "roll_inertia", "transverse_inertia"):
        profile = getattr(vehicle, name)
        ts_all = np.union1d(ts, [t for t in profile.times if 0.0 <= t <= tb])
        v = profile.sample(ts_all)
        if not np.all(np.isfinite(v)) or np.any(v <= 0):
            k = int(np.argmin(np.where(np.isfinite(v), v, -np.inf)))
            raise SpinoptError(f"must stay positive and finite over the burn; reaches {v[k]:.4g} "
                               f"(SI) at t = {ts_all[k]:.4g} s", argument=f"vehicle.{name}")
    if needs_speed and not (math.isfinite(vehicle.initial_speed) and vehicle.initial_speed > 0):
        raise SpinoptError(f"the small-angle surrogates need V0 > 0 (they divide by the speed); got "
                           f"{vehicle.initial_speed} m/s", argument="vehicle.initial_speed")


# ----------------------------------------------------------------------------------------------
# Physical inertia tensor under a principal-axis misalignment


def _burn_grid(vehicle: Vehicle) -> np.ndarray:
    """0, burnout and every inertia breakpoint between [s]: I_x and I are linear between them."""
    tb = vehicle.burn_time
    pts = {0.0, tb}
    for p in (vehicle.roll_inertia, vehicle.transverse_inertia):
        pts.update(t for t in p.times if 0.0 < t < tb)
    return np.array(sorted(pts))


def _min_over_burn(grid: np.ndarray, a: Profile, b: Profile) -> tuple[float, float]:
    """(min, argmin) over [0, t_b] of f(t) = a(t) b(t) for profiles linear between ``grid`` points.

    On each segment f is a quadratic, so its minimum is at an end or, when f is convex there
    (product of the slopes > 0), at the vertex: exact, not sampled.
    """
    t0, t1 = grid[:-1], grid[1:]
    with np.errstate(all="ignore"):  # a vertex that over- or underflows is not inside
        a0, b0 = a.sample(t0), b.sample(t0)
        a1, b1 = (a.sample(t1) - a0) / (t1 - t0), (b.sample(t1) - b0) / (t1 - t0)  # slopes
        tau = -(a0 * b1 + a1 * b0) / (2.0 * a1 * b1)
        inside = (a1 * b1 > 0) & (tau > 0) & (tau < t1 - t0)
    t = np.concatenate([grid, (t0 + tau)[inside]])
    f = a.sample(t) * b.sample(t)
    k = int(np.argmin(f))
    return float(f[k]), float(t[k])


def _inertia_margins(vehicle: Vehicle) -> tuple[float, float, float, float]:
    """Worst margins of the two tensor conditions over the burn, in units of ``_inertia_scale``
    squared, and their times [s].

    With ``J = J_xe`` the tensor ``diag(I_x, I, I) + J (x e^T + e x^T)`` has principal moments
    ``I`` and ``(I_x + I)/2 +- sqrt(((I_x - I)/2)^2 + J^2)``. It is positive definite iff
    ``J^2 < I_x I``, and the largest moment is at most the sum of the other two (triangle
    inequality) iff ``4 J^2 <= I_x (2 I - I_x)``; the second implies the first (the smallest
    moment is then at least ``I_x / 2``). Returns ``(min I_x I, t, min I_x (2 I - I_x), t)``.
    """
    grid = _burn_grid(vehicle)
    scale = _inertia_scale(vehicle)  # products of inertias near 1e200 kg m^2 would overflow
    ix = Profile(vehicle.roll_inertia.times, tuple(v / scale for v in vehicle.roll_inertia.values))
    it = Profile(vehicle.transverse_inertia.times, tuple(v / scale for v in vehicle.transverse_inertia.values))
    two_i_minus_ix = Profile(it.times, tuple(2.0 * v for v in it.values))
    # 2 I - I_x as one profile on the merged breakpoints (both are linear between grid points)
    diff = Profile(tuple(grid), tuple(two_i_minus_ix.sample(grid) - ix.sample(grid)))
    h_min, t_h = _min_over_burn(grid, ix, it)
    g_min, t_g = _min_over_burn(grid, ix, diff)
    return h_min, t_h, g_min, t_g


def _inertia_scale(vehicle: Vehicle) -> float:
    """The largest inertia value [kg m^2] (1 if none is positive): the unit of the margins."""
    top = max(max(abs(v) for v in vehicle.roll_inertia.values),
              max(abs(v) for v in vehicle.transverse_inertia.values))
    return top if top > 0 else 1.0


def _scaled_product_of_inertia(vehicle: Vehicle, eps):
    """J_xe / ``_inertia_scale`` for misalignments ``eps`` [rad] (R-110 eq. 31)."""
    scale = _inertia_scale(vehicle)
    d = vehicle.roll_inertia.initial / scale - vehicle.transverse_inertia.initial / scale
    return 0.5 * d * np.tan(2.0 * np.asarray(eps, dtype=float))


def max_principal_axis_misalignment(vehicle: Vehicle) -> float:
    """Largest principal-axis misalignment epsilon [rad] whose inertia tensor is physical over the
    whole burn (positive definite, principal moments obeying the triangle inequality).

    ``J_xe = (I_x(0) - I(0)) tan(2 epsilon) / 2`` (R-110 eq. 31) is held constant while I_x and
    I change, so a tilt that is harmless at ignition can be impossible at burnout. ``pi/4`` when
    ``I_x(0) = I(0)`` (then ``J_xe = 0`` for any epsilon); ``0`` when the tensor breaks the triangle
    inequality even without misalignment (``I_x > 2 I`` somewhere).
    """
    _, _, g_min, _ = _inertia_margins(vehicle)
    if g_min < 0:
        return 0.0
    scale = _inertia_scale(vehicle)
    d = abs(vehicle.roll_inertia.initial / scale - vehicle.transverse_inertia.initial / scale)
    if d == 0:
        return float(np.pi / 4)
    return float(0.5 * np.arctan(np.sqrt(g_min) / d))


def inertia_is_physical(vehicle: Vehicle, principal_axis_misalignment):
    """Whether each misalignment epsilon [rad] (a float or an array) gives a physical inertia
    tensor over the whole burn: ``4 J_xe^2 <= min_t I_x (2 I - I_x)``. Vectorised and cheap (the
    vehicle's margin is computed once per call, exactly); the azimuth does not matter (I_y = I_z).
    """
    _, _, g_min, _ = _inertia_margins(vehicle)
    j = _scaled_product_of_inertia(vehicle, principal_axis_misalignment)
    ok = 4.0 * j * j <= g_min
    return bool(ok) if ok.ndim == 0 else ok


def inertia_violation(vehicle: Vehicle, principal_axis_misalignment: float) -> tuple[float, str] | None:
    """``None`` if the inertia tensor with misalignment epsilon [rad] is physical over the whole
    burn, else ``(t, message)``: the time [s] where it is worst and a message giving the principal
    moments there, the condition broken, the largest misalignment this vehicle allows and the fix.

    For many samples (a Monte Carlo) use ``inertia_is_physical`` on the array, or compare with
    ``max_principal_axis_misalignment`` once.
    """
    eps = float(principal_axis_misalignment)
    if inertia_is_physical(vehicle, eps):
        return None
    h_min, t_h, g_min, t_g = _inertia_margins(vehicle)
    definite = float(_scaled_product_of_inertia(vehicle, eps)) ** 2 < h_min
    j = 0.5 * (vehicle.roll_inertia.initial - vehicle.transverse_inertia.initial) * np.tan(2.0 * eps)
    t = t_g if definite else t_h
    ix, i = float(vehicle.roll_inertia.sample(t)), float(vehicle.transverse_inertia.sample(t))
    root = float(np.hypot(0.5 * (ix - i), j))
    big, small = 0.5 * (ix + i) + root, 0.5 * (ix + i) - root
    moments = f"{big:.4g}, {i:.4g} and {small:.4g} kg*m^2"
    if definite:
        broken = (f"the largest, {big:.4g} kg*m^2, exceeds the sum of the other two, {i + small:.4g} "
                  "kg*m^2 (a rigid body's principal moments obey the triangle inequality)")
    else:
        broken = "one is not positive (the tensor is not positive definite)"
    limit = np.degrees(max_principal_axis_misalignment(vehicle))
    return t, (
        f"a principal-axis misalignment of {np.degrees(eps):.4g} deg gives an impossible inertia "
        f"tensor at t = {t:.4g} s: its principal moments there are {moments}, and {broken}. The "
        f"product of inertia J_xe = (I_x(0) - I(0)) tan(2 epsilon)/2 = {j:.4g} kg*m^2 is held "
        "constant while I_x and I change (R-110 eq. 31), so this vehicle allows at most "
        f"{limit:.4g} deg; reduce the misalignment below that, or check the inertia values")


def scaled_vehicle(vehicle: Vehicle, scales) -> Vehicle:
    """The vehicle with scale factors applied (``SCALE_NAMES`` order): thrust, mass, the inertias
    and the nozzle distance times their factor, every profile stretched in time by the burn-time
    factor (``f(t) -> f(t / s)``), V0 times its factor; a jet-damping coefficient table and a roll
    torque are stretched in time, not scaled. The vehicle the 6-DOF's run-time scales stand for
    (``models.sixdof_equations.VehicleModel``), rebuilt as a ``Vehicle``."""
    s = dict(zip(SCALE_NAMES, scales))
    st = s["burn_time"]

    def prof(p: Profile | None, k: float = 1.0):
        if p is None:
            return None
        return Profile(tuple(st * t for t in p.times), tuple(k * v for v in p.values))

    return replace(vehicle, burn_time=st * vehicle.burn_time, thrust=prof(vehicle.thrust, s["thrust"]),
                   mass=prof(vehicle.mass, s["mass"]), roll_inertia=prof(vehicle.roll_inertia, s["roll_inertia"]),
                   transverse_inertia=prof(vehicle.transverse_inertia, s["transverse_inertia"]),
                   nozzle_distance=prof(vehicle.nozzle_distance, s["nozzle_distance"]),
                   initial_speed=s["initial_speed"] * vehicle.initial_speed,
                   jet_damping_coefficient=prof(vehicle.jet_damping_coefficient),
                   roll_torque=prof(vehicle.roll_torque))
