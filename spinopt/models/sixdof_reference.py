"""The undisturbed burn sigma is measured from: every disturbance zero.

sigma keeps R-110's meaning: the angle between the disturbed burnout velocity and the undisturbed
one (``sigma_of_velocity``), the undisturbed burn starting from the same state. With every
disturbance zero no moment acts, the body keeps its attitude, and the thrust stays along body x,
fixed in space: the undisturbed burn is a point mass, ``r'' = (T/m) d + g(r)``.

- From the origin along +x in a uniform field it has a closed form (``reference_velocity``,
  ``models.reference.burnout_velocity``).
- From an ignition state (``sixdof_fields``), with ``d`` the ignition body x axis, it is
  integrated (``reference_block_function``; no closed form in an inverse-square field) by
  Dormand-Prince 5 on the profiles' breakpoints at ``REFERENCE_RESOLUTION`` steps, independent of
  the spin (nothing in it turns): once when the rows of vehicle scales and ignition state are all
  alike (``simulate``, a sweep, undispersed samples), else once a sample (a Monte Carlo that
  disperses the vehicle), several side by side in SIMD lanes, a small fraction of a disturbed
  burn (``UndisturbedBurn.burnout``; bench/bench_sixdof.py measures it).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from ..backend import Backend, resolve
from ..native import DEFAULT_FLAGS, load_or_compile, simd_flags
from . import runge_kutta as rk
from .lanes import deinterleave, interleave
from .reference import burnout_velocity
from .sixdof_blocks import BATCH_CHUNK, obtain_lanes
from .sixdof_equations import N_SCALES, SCALE_INDEX, Stretched
from .sixdof_fields import N_IGNITION, thrust_direction
from .sixdof_schedule import step_schedule
from ..vehicle import Vehicle

# The undisturbed (point-mass) burn's uniform steps, refined on the breakpoints: its velocity
# direction is then within 1.4e-14 and its speed within 4e-13 relative of the burn at 64 times
# the steps on scout_injection.yaml (1e-12 at 32 steps, 6e-16 at 128), at a tenth of a disturbed
# burn's cost in a batch (about 8 us a sample). Nothing in it turns, so a higher spin needs no
# more steps. Blocks of 16: fewer calls of the block a burn.
REFERENCE_RESOLUTION = 64
REFERENCE_BLOCK_STEPS = 16


def sigma_of_velocity(v, reference=None):
    """Angle between the velocity ``v`` and the undisturbed velocity ``reference`` [rad]; +x when
    ``reference`` is None (R-110 eq. A14, written with atan2 of the cross and dot products)."""
    if reference is None:
        return ca.atan2(ca.sqrt(v[1] ** 2 + v[2] ** 2), v[0])
    cross = ca.cross(v, reference)
    return ca.atan2(ca.sqrt(ca.sumsqr(cross)), ca.dot(v, reference))


def reference_velocity(vehicle: Vehicle, gravity, scales=None):
    """The undisturbed burnout velocity [m/s, reference axes] for the sample's ``scales``, a
    CasADi column (``models.reference.burnout_velocity``: ``x (s_V V0 + s_T s_t / s_m dV) + g s_t
    t_b``, since the speed gained scales as thrust times time over mass and gravity acts over the
    stretched burn)."""
    return ca.vertcat(*burnout_velocity(vehicle, gravity, scales))


def reference_block_function(vehicle: Vehicle, field, steps: int, name: str = "spinopt_reference_block"):
    """``steps`` Dormand-Prince 5 steps of the undisturbed burn: ``([r; v; t], h, d, scales) ->
    [r; v; t]``, ``d`` the thrust direction (inertial, unit), ``r'' = s_T T(t / s_t) / (s_m m(t /
    s_t)) d + g(r)`` with the scaled profiles of the 6-DOF (``sixdof_equations.Stretched``)."""
    xt = ca.SX.sym("xt", 7)
    h = ca.SX.sym("h")
    d = ca.SX.sym("d", 3)
    scales = ca.SX.sym("scales", N_SCALES)
    ts = scales[SCALE_INDEX["burn_time"]]
    thrust = Stretched(vehicle.thrust, scales[SCALE_INDEX["thrust"]], ts)
    mass = Stretched(vehicle.mass, scales[SCALE_INDEX["mass"]], ts)
    x, t = xt[:6], xt[6]

    def f(tau, state, i):
        return ca.vertcat(state[3:6], (thrust(tau) / mass(tau)) * d + field.acceleration(state[0:3]))
    for _ in range(steps):
        x = rk.step(rk.DP5, f, t, x, h)
        t = t + h
    return ca.Function(name, [xt, h, d, scales], [ca.cse(ca.vertcat(x, t))], ["xt0", "h", "d", "scales"], ["xt"])


class UndisturbedBurn:
    """The undisturbed burn of a vehicle in a field: every disturbance zero, a point mass thrust
    along the ignition body x axis (the module notes), compiled once (a small block) per vehicle
    and field; ``burnout`` for rows of scales and ignition, ``record`` for a history."""

    def __init__(self, vehicle: Vehicle, field, backend: Backend | None = None):
        self.vehicle, self.field = vehicle, field
        self.backend = resolve(backend, where="UndisturbedBurn")
        name = "spinopt_reference_block"

        def build():
            return [reference_block_function(vehicle, field, REFERENCE_BLOCK_STEPS, name)]
        self.key = f"{vehicle!r} field={field!r} reference"
        funcs, got = load_or_compile("spinopt_reference", self.key, [name], build, self.backend,
                                     flags=DEFAULT_FLAGS + simd_flags())
        self.warning, self.compiled, self.native = got.warning, got.compiled, got.how
        self.block = funcs[name]
        self._functions: dict = {}

    def schedule(self):
        """The undisturbed burn's steps: ``REFERENCE_RESOLUTION`` on the breakpoints."""
        return step_schedule(self.vehicle, REFERENCE_RESOLUTION, REFERENCE_BLOCK_STEPS)

    def function(self) -> ca.Function:
        """``(scales, ignition) -> xt``: the undisturbed burnout ``[r_u; v_u; t_b]`` [m, m/s, s,
        inertial]. The start state, the thrust direction and the steps come from one SX call:
        a few MX operations each would cost more than the burn (about a microsecond each)."""
        if "burnout" not in self._functions:
            runs = self.schedule().runs
            ss, gs = ca.SX.sym("scales", N_SCALES), ca.SX.sym("ignition", N_IGNITION)
            ts = ss[SCALE_INDEX["burn_time"]]
            start = ca.Function("spinopt_reference_start", [ss, gs], [
                ca.vertcat(gs[0:3], gs[3:6] * ss[SCALE_INDEX["initial_speed"]], 0.0),
                thrust_direction(gs[6:10]), ca.vertcat(*[ts * h for _, h in runs])])
            self._functions["start"] = start
            scales = ca.MX.sym("scales", N_SCALES)
            ignition = ca.MX.sym("ignition", N_IGNITION)
            xt, d, hs = start(scales, ignition)
            for k, (n, _) in enumerate(runs):
                xt = self.block.fold(n // REFERENCE_BLOCK_STEPS)(xt, hs[k], d, scales)
            self._functions["burnout"] = ca.Function("spinopt_reference", [scales, ignition], [xt],
                                                     ["scales", "ignition"], ["xt"])
        return self._functions["burnout"]

    def burnout(self, scales, ignition, *, threads: int | None = None) -> np.ndarray:
        """The undisturbed burnout states (n, 6) [m, m/s, inertial] of rows of ``scales`` (n, 7)
        and ``ignition`` (n, 10) (or one row of either for all): one burn for rows all alike, else
        one a row, ``lanes()`` side by side."""
        s = np.atleast_2d(np.asarray(scales, dtype=float))
        g = np.atleast_2d(np.asarray(ignition, dtype=float))
        n = max(len(s), len(g))
        rows = np.hstack([np.broadcast_to(s, (n, N_SCALES)), np.broadcast_to(g, (n, N_IGNITION))])
        # one burn when every row is the same (a sweep, a design, undispersed scales); else one a
        # row (finding the distinct rows of dispersed samples costs more than burning them all)
        same = bool((rows == rows[0]).all())
        unique, back = (rows[:1], np.zeros(n, dtype=int)) if same else (rows, np.arange(n))
        width = self.lanes() if len(unique) > 1 else 1
        threads = self.backend.threads if threads is None else int(threads)
        out = np.empty((len(unique), 6))
        for start in range(0, len(unique), BATCH_CHUNK):
            part = unique[start:start + BATCH_CHUNK]
            # a few mapped sizes (powers of two of lane groups, padded by repeating a row), kept:
            # building a mapped function costs more than the burns
            size = 1 << (-(-len(part) // width) - 1).bit_length()
            padded = np.vstack([part, np.repeat(part[-1:], size * width - len(part), axis=0)])
            xt = self._mapped(size, threads, width)(padded[:, :N_SCALES].T, padded[:, N_SCALES:].T)
            out[start:start + len(part)] = np.array(xt).reshape(7, -1).T[:len(part), :6]
        return out[np.ravel(back)]

    def _mapped(self, size: int, threads: int, width: int = 1) -> ca.Function:
        key = ("map", size, threads, width)
        if key not in self._functions:
            f = self.function() if width == 1 else self.lane_function()
            self._functions[key] = f if size == 1 else f.map(size, "thread", threads)
        return self._functions[key]

    def lanes(self) -> int:
        """Undisturbed burns one call of ``lane_function`` takes side by side (1: no lane code),
        as ``SixDof.lanes``; the lane block is compiled on first use (then cached on disk)."""
        if "lanes" not in self._functions:
            self._functions["lanes"] = (1, None)
            if self.compiled:
                def block():
                    return reference_block_function(self.vehicle, self.field, REFERENCE_BLOCK_STEPS)

                lanes, name, got = obtain_lanes("spinopt_reference", self.key, block, self.backend)
                if got.compiled:
                    self._functions["lanes"] = (lanes, ca.external(name, str(got.library)))
        return self._functions["lanes"][0]

    def lane_function(self) -> ca.Function:
        """``function`` for ``lanes()`` rows side by side: ``(scales (7, L), ignition (10, L)) ->
        xt (7, L)``."""
        if "lane_burnout" not in self._functions:
            lanes, block = self.lanes(), self._functions["lanes"][1]
            runs = self.schedule().runs
            self.function()  # builds the start function
            start = self._functions["start"].map(lanes)
            scales = ca.MX.sym("scales", N_SCALES, lanes)
            ignition = ca.MX.sym("ignition", N_IGNITION, lanes)
            xt, d, hs = start(scales, ignition)
            xt, d, sc = interleave(xt), interleave(d), interleave(scales)
            for k, (n, _) in enumerate(runs):
                xt = block.fold(n // REFERENCE_BLOCK_STEPS)(xt, interleave(hs[k, :]), d, sc)
            self._functions["lane_burnout"] = ca.Function(
                "spinopt_reference_lanes", [scales, ignition], [deinterleave(xt, lanes)], ["scales", "ignition"], ["xt"])
        return self._functions["lane_burnout"]

    def record(self, scales, ignition, times) -> tuple[np.ndarray, np.ndarray]:
        """The undisturbed position and velocity (each (3, k) [m, m/s, inertial]) at ``times`` [s]
        within the burn: the undisturbed burn on its own steps, between them the cubic Hermite
        interpolants of (r, v) and of (v, a) (fourth order in the step; burnout, a step end, is
        the burn's own). For the histories (sigma over the burn) and the surrogates' map."""
        s, g = np.asarray(scales, dtype=float).ravel(), np.asarray(ignition, dtype=float).ravel()
        xt = np.concatenate([g[0:3], g[3:6] * s[SCALE_INDEX["initial_speed"]], [0.0]])
        d = np.array(thrust_direction(ca.DM(g[6:10]))).ravel()
        if "step" not in self._functions:
            self._functions["step"] = reference_block_function(self.vehicle, self.field, 1, "spinopt_reference_step")
        ts = s[SCALE_INDEX["burn_time"]]
        states = [xt]
        for n, h in self.schedule().runs:
            out = np.array(self._functions["step"].mapaccum(n)(xt, ts * h, d, s))
            states += list(out.T)
            xt = out[:, -1]
        states = np.array(states)
        t, r, v = states[:, 6], states[:, 0:3], states[:, 3:6]
        # the acceleration at the step ends (thrust and mass tables are continuous in time)
        thrust = np.array([self.vehicle.thrust(x / ts) for x in t]) * s[SCALE_INDEX["thrust"]]
        mass = np.array([self.vehicle.mass(x / ts) for x in t]) * s[SCALE_INDEX["mass"]]
        field = np.asarray(self.field.acceleration(r.T), dtype=float).reshape(3, -1).T
        acc = (thrust / mass)[:, None] * d[None, :] + field
        times = np.clip(np.asarray(times, dtype=float), t[0], t[-1])
        k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
        h = (t[k + 1] - t[k])[:, None]
        u = (times[:, None] - t[k][:, None]) / h
        a00, a10, a01, a11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
        pos = a00 * r[k] + a10 * h * v[k] + a01 * r[k + 1] + a11 * h * v[k + 1]
        vel = a00 * v[k] + a10 * h * acc[k] + a01 * v[k + 1] + a11 * h * acc[k + 1]
        return pos.T, vel.T


# Keyed by content (vehicle, field and backend are frozen and hashable) and bounded; an
# UndisturbedBurn only memoises functions derived from what it was built with.
@lru_cache(maxsize=8)
def undisturbed_burn(vehicle: Vehicle, field, backend: Backend | None = None) -> UndisturbedBurn:
    """The undisturbed burn of ``vehicle`` in ``field``, built once per process and backend."""
    return UndisturbedBurn(vehicle, field, backend)
