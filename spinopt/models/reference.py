"""The undisturbed trajectory, in closed form, and sigma measured from it.

R-110 defines the dispersion as the deviation of the burnout velocity "from its undisturbed
orientation". With every disturbance zero the body keeps its attitude (no moment acts on it) and
the thrust stays along +x, so the undisturbed velocity in reference axes is exactly

    v_u(t) = (V0 + dV(t)) x + g t,   dV(t) = int_0^t T/m ds,

and sigma is the angle between the disturbed velocity and ``v_u`` at the same time. Without
gravity ``v_u`` is along +x and sigma is the angle from +x. With gravity the undisturbed path turns
by the gravity turn ``angle(v_u, x)``, roughly ``g_perp t / V``: a trajectory effect reported beside
sigma, not a dispersion.

For the small-angle surrogates, whose velocity direction ``Y`` is the transverse velocity
perturbation over the no-gravity speed, gravity enters only through the speed and the direction of
``v_u``: the perturbation ``dv = (V0 + dV) (0, Re Y, Im Y)`` is exactly the same with gravity (the
attitude does not feel it), and sigma is the part of ``dv`` normal to ``v_u`` over ``|v_u|``:

    sigma = (V / |v_u|) sqrt(|Y|^2 - sin^2(turn) (Y . e_g)^2),

with ``e_g`` the unit transverse direction of gravity and ``V = V0 + dV``. Over free azimuths the
worst case is the direction normal to ``e_g``, so gravity scales every surrogate gain by
``V / |v_u|`` for the worst case (``gain_scale``).

A dispersed vehicle (``vehicle.SCALE_NAMES``: thrust, mass, burn time and initial speed times
their factors ``s_T``, ``s_m``, ``s_t``, ``s_V``) keeps the same undisturbed path in stretched
time: the speed gained scales as thrust times time over mass, ``dV(t_b) -> s_t (s_T / s_m)
dV(t_b)`` (``speed_gain_factor``), and gravity acts over the stretched burn ``s_t t_b``.
``burnout_velocity`` writes that once, for NumPy arrays of samples and for CasADi symbols alike:
the 6-DOF's sigma, the surrogates and the Monte Carlo all measure sigma from it.
"""

from __future__ import annotations

import math

import numpy as np

from ..vehicle import SCALE_INDEX, Vehicle

_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


def speed_gain(vehicle: Vehicle, t) -> np.ndarray:
    """dV(t) = int_0^t T/m ds [m/s] at times ``t`` [s] (any order, within or past the burn).

    T and m are piecewise linear, so T/m is smooth on each piece between breakpoints; 10-point
    Gauss-Legendre per piece integrates it to rounding.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    breaks = {0.0, *(x for p in (vehicle.thrust, vehicle.mass) for x in p.times if x > 0)}
    nodes = np.unique(np.concatenate([sorted(breaks), np.clip(t, 0.0, None)]))
    a, b = nodes[:-1], nodes[1:]
    tq = a[:, None] + (b - a)[:, None] * _GL_X[None, :]
    inc = (vehicle.thrust.sample(tq) / vehicle.mass.sample(tq)) @ _GL_W * (b - a)
    cumulative = np.concatenate([[0.0], np.cumsum(inc)])
    return np.interp(np.clip(t, 0.0, None), nodes, cumulative)


def undisturbed_velocity(vehicle: Vehicle, gravity, t) -> np.ndarray:
    """v_u(t) [m/s], reference axes, shape (3, n): the burn with every disturbance zero."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    g = np.asarray(gravity, dtype=float).reshape(3, 1)
    v = g * t[None, :]
    v[0] += vehicle.initial_speed + speed_gain(vehicle, t)
    return v


def _scale(scales, name: str):
    """The factor ``name`` of ``scales``: a CasADi vector's element, or a NumPy array's last-axis
    column (one factor per sample)."""
    if isinstance(scales, np.ndarray):
        return scales[..., SCALE_INDEX[name]]
    return scales[SCALE_INDEX[name]]


def speed_gain_factor(scales):
    """``dV`` at the scaled burnout over the nominal one: ``int_0^{s_t t_b} s_T T(t/s_t) /
    (s_m m(t/s_t)) dt = s_t (s_T / s_m) dV(t_b)`` (``scales`` in ``SCALE_NAMES`` order: a CasADi
    vector, or NumPy rows)."""
    return _scale(scales, "burn_time") * _scale(scales, "thrust") / _scale(scales, "mass")


def burnout_velocity(vehicle: Vehicle, gravity, scales=None) -> tuple:
    """The undisturbed velocity at burnout [m/s, reference axes], as its three components.

    ``(s_V V0 + s_t (s_T / s_m) dV(t_b)) x + g s_t t_b`` (module notes): ``scales`` None for the
    vehicle as given, a CasADi vector (symbols of one sample), or NumPy rows (n, N_SCALES), one
    sample each; the components are then floats, CasADi expressions or (n,) arrays. One formula
    for the 6-DOF's sigma (``sixdof.reference_velocity``), the surrogates and the Monte Carlo.
    """
    dv = float(speed_gain(vehicle, vehicle.burn_time)[0])
    v0, tb = vehicle.initial_speed, vehicle.burn_time
    g = [float(x) for x in gravity]
    if scales is None:
        vx, t = v0 + dv, tb
    else:
        if not isinstance(scales, np.ndarray) and isinstance(scales, (list, tuple)):
            scales = np.asarray(scales, dtype=float)
        vx = _scale(scales, "initial_speed") * v0 + speed_gain_factor(scales) * dv
        t = _scale(scales, "burn_time") * tb
    return vx + g[0] * t, g[1] * t, g[2] * t


# Elements a SIMD register of any width holds, times a margin: see ``elementwise``.
_WHOLE_VECTORS = 64


def elementwise(f, *arrays) -> np.ndarray:
    """``f(*arrays)`` (a NumPy ufunc such as ``np.arctan2``) with each element's result independent
    of where it sits in the array. NumPy 1.25's AVX-512 loops round some functions (arctan2, hypot)
    differently in their vector body and in their scalar tail, so a sample's angles differed in
    the last bit between a run's chunk and a screened subset of samples (found at the dependency
    floors). Padded to whole vectors, every element takes the vector body."""
    arrays = np.broadcast_arrays(*[np.asarray(a, dtype=float) for a in arrays])
    shape, n = arrays[0].shape, arrays[0].size
    total = -(-n // _WHOLE_VECTORS) * _WHOLE_VECTORS
    padded = [np.concatenate([a.ravel(), np.ones(total - n)]) for a in arrays]
    return f(*padded)[:n].reshape(shape)


def angle_between(v, w) -> np.ndarray:
    """Angle between the columns of ``v`` and ``w`` (3, n) [rad], accurate at small angles
    (atan2 of the cross and dot products, not arccos)."""
    v, w = np.asarray(v, dtype=float), np.asarray(w, dtype=float)
    cross = np.cross(v, w, axis=0)
    return elementwise(np.arctan2, np.sqrt(np.sum(cross * cross, axis=0)), np.sum(v * w, axis=0))


def gravity_turn(vehicle: Vehicle, gravity, t) -> np.ndarray:
    """Angle of the undisturbed velocity from +x [rad] at times ``t``: zero without gravity."""
    v = undisturbed_velocity(vehicle, gravity, t)
    return angle_between(v, np.vstack([np.ones_like(v[0]), 0 * v[0], 0 * v[0]]))


def has_gravity(gravity) -> bool:
    return gravity is not None and any(float(g) != 0.0 for g in gravity)


def surrogate_sigma(vehicle: Vehicle, gravity, t, Y) -> np.ndarray:
    """sigma [rad] from a surrogate's velocity direction ``Y`` (complex, no-gravity normalisation)
    at times ``t``, measured from the undisturbed velocity (the module notes); ``|Y|`` without
    gravity. ``Y`` broadcasts against ``t``."""
    Y = np.asarray(Y)
    if not has_gravity(gravity):
        return np.abs(Y)
    t = np.asarray(t, dtype=float)
    V = vehicle.initial_speed + speed_gain(vehicle, np.ravel(t)).reshape(np.shape(t))
    vu = undisturbed_velocity(vehicle, gravity, np.ravel(t))
    speed_u = np.sqrt(np.sum(vu * vu, axis=0)).reshape(np.shape(t))
    # dv = V (0, Re Y, Im Y); its part along v_u is V (Re Y vu_y + Im Y vu_z) / |v_u|
    along = V * (Y.real * vu[1].reshape(np.shape(t)) + Y.imag * vu[2].reshape(np.shape(t))) / speed_u
    normal2 = np.maximum((V * np.abs(Y)) ** 2 - along**2, 0.0)
    return np.sqrt(normal2) / speed_u


def gain_scale(vehicle: Vehicle, gravity) -> float:
    """Factor on every surrogate gain magnitude at burnout for the worst case over azimuths with
    gravity: ``V(t_b) / |v_u(t_b)|`` (1 without gravity; the module notes)."""
    if not has_gravity(gravity):
        return 1.0
    tb = vehicle.burn_time
    V = vehicle.initial_speed + float(speed_gain(vehicle, tb)[0])
    vu = undisturbed_velocity(vehicle, gravity, tb)[:, 0]
    return V / float(np.linalg.norm(vu))


def turn_at_burnout(vehicle: Vehicle, gravity) -> float:
    """The gravity turn at burnout [rad] (``gravity_turn`` at t_b)."""
    return float(gravity_turn(vehicle, gravity, vehicle.burn_time)[0]) if has_gravity(gravity) else 0.0


def gravity_note(vehicle: Vehicle, gravity) -> str | None:
    """A line for results: how far gravity turned the undisturbed path (None without gravity)."""
    if not has_gravity(gravity):
        return None
    return (f"gravity turns the undisturbed path by {math.degrees(turn_at_burnout(vehicle, gravity)):.4g} "
            "deg by burnout; sigma is measured from that undisturbed velocity, as R-110 defines it")


def apply_to_surrogate(vehicle: Vehicle, gravity, outputs: dict, Y) -> tuple[dict, float]:
    """A surrogate's histories with gravity on: sigma from the undisturbed velocity, the speed of
    the undisturbed path and the gravity turn added. Returns (outputs, sigma at burnout)."""
    t = outputs["time"]
    out = dict(outputs)
    out["sigma"] = surrogate_sigma(vehicle, gravity, t, Y)
    if has_gravity(gravity):
        vu = undisturbed_velocity(vehicle, gravity, t)
        out["speed"] = np.sqrt(np.sum(vu * vu, axis=0))
    out["gravity_turn"] = gravity_turn(vehicle, gravity, t) if has_gravity(gravity) else np.zeros_like(t)
    return out, float(out["sigma"][-1])
