"""The orbit-aware 6-DOF: the burn in the field of a body, from a run-time ignition state.

With a problem's ``trajectory`` section (docs/orbit.md, docs/injection.md) the 6-DOF's state is
inertial: position and velocity in the body-centred frame of ``models.orbit``, the quaternion body
-> inertial. The translation feels the inverse-square field (plus J2 when asked,
``CentralField``) at the stage's own position; the rotation is as without a trajectory, and so are
both methods, their frames and the step rule (gravity is a slow term: its time scale at 700 km,
``sqrt(r^3 / mu)``, is 950 s). The compiled blocks are ``sixdof``'s with the field in place of the
uniform gravity; what the trajectory adds comes in at run time, one column of ``ORBIT_INPUTS`` a
sample: the ignition position, velocity and attitude (``IGNITION_NAMES``), and the undisturbed
burnout velocity sigma is measured from. So a design step or a Monte Carlo sample with another
ignition state or attitude compiles nothing.

sigma keeps R-110's meaning: the angle between the disturbed burnout velocity and the undisturbed
one, the undisturbed burn starting from the same ignition state and attitude. With every
disturbance zero no moment acts, the body keeps its ignition attitude, and the thrust stays along
body x, fixed in inertial space: the undisturbed burn is a point mass, ``r'' = (T/m) d + g(r)``
with ``d`` the ignition body x axis (``reference_block_function``), with no closed form in an
inverse-square field. It is integrated by Dormand-Prince 5 on the profiles' breakpoints at
``REFERENCE_RESOLUTION`` steps, independent of the spin (nothing in it turns): once when the
rows of vehicle scales and ignition state are all alike (``simulate``, a sweep, undispersed
samples), else once a sample (a Monte Carlo that disperses the vehicle), several side by side in
SIMD lanes, a small fraction of a disturbed burn (``UndisturbedBurn.burnout``;
bench/bench_sixdof.py measures it).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..backend import Backend, resolve
from ..native import DEFAULT_FLAGS, load_or_compile, simd_flags
from ..options import BODIES
from . import runge_kutta as rk
from .lanes import deinterleave, interleave
from .orbit import gravity_acceleration, ignition
from .sixdof import (
    BATCH_CHUNK, N_PARAMS, N_STATES, Batch, SixDof, _as_rows, _bucket, _round_steps, obtain_lanes,
    sigma_of_velocity,
)
from .sixdof_equations import N_SCALES, NOMINAL_SCALES, SCALE_INDEX, Stretched, reciprocal
from .sixdof_error import N_ERROR, sigma_error
from .sixdof_schedule import BLOCK_STEPS, step_schedule
from ..vehicle import PARAM_INDEX, Vehicle

# The run-time ignition of one sample: position [m], velocity [m/s] (inertial), the attitude
# quaternion body -> inertial (scalar first)
IGNITION_NAMES = ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz")
N_IGNITION = len(IGNITION_NAMES)
# The orbit-aware burn's run-time input per sample: the ignition, then the undisturbed burnout
# velocity [m/s, inertial] sigma is measured from
ORBIT_INPUTS = IGNITION_NAMES + ("vx_undisturbed", "vy_undisturbed", "vz_undisturbed")
N_ORBIT_INPUTS = len(ORBIT_INPUTS)
# The undisturbed (point-mass) burn's uniform steps, refined on the breakpoints: its velocity
# direction is then within 1.4e-14 and its speed within 4e-13 relative of the burn at 64 times
# the steps on scout_injection.yaml (1e-12 at 32 steps, 6e-16 at 128), at a tenth of a disturbed
# burn's cost in a batch (about 8 us a sample). Nothing in it turns, so a higher spin needs no
# more steps. Blocks of 16: fewer calls of the block a burn.
REFERENCE_RESOLUTION = 64
REFERENCE_BLOCK_STEPS = 16


@dataclass(frozen=True)
class CentralField:
    """The field of a body of ``options.BODIES``: inverse square, plus J2 with ``j2``
    (``orbit.gravity_acceleration``). Its repr names the constants, so a compiled burn's cache key
    changes with them."""

    body: str
    j2: bool = False

    def acceleration(self, r):
        return gravity_acceleration(r, self.body, self.j2)

    def __repr__(self) -> str:
        b = BODIES[self.body]
        return (f"CentralField(body={self.body!r}, j2={self.j2}, mu={b.mu!r}, "
                f"radius={b.equatorial_radius!r}" + (f", J2={b.j2!r})" if self.j2 else ")"))


@dataclass(frozen=True)
class UniformField:
    """A uniform field [m/s^2, inertial] taken through the orbit-aware burn: the same equations as
    ``sixdof`` with ``gravity``, from a run-time ignition state (the check that the orbit-aware
    burn reduces to the old one, tests/test_injection.py)."""

    gravity: tuple[float, float, float]

    def acceleration(self, r):
        return ca.DM(self.gravity)


def field_of(trajectory) -> CentralField:
    """The field of a problem's ``trajectory`` (``trajectory_spec.TrajectorySpec``)."""
    return CentralField(trajectory.body, bool(trajectory.j2))


def ignition_row(trajectory) -> np.ndarray:
    """The ``IGNITION_NAMES`` row (10,) of a problem's ``trajectory`` (``orbit.ignition``)."""
    ig = ignition(trajectory)
    return np.concatenate([ig.position, ig.velocity, ig.quaternion])


def orbit_initial_state(params, scales, ignition):
    """x(0) of the orbit-aware burn: the ignition position, velocity (times the initial-speed
    scale) and attitude, body rates ``(p0, 0, 0) + q0 e(phi)`` as without a trajectory."""
    p0 = params[PARAM_INDEX["spin_rate"]]
    q0 = params[PARAM_INDEX["initial_pitch_rate"]]
    phi = params[PARAM_INDEX["initial_pitch_rate_azimuth"]]
    v0 = ignition[3:6] if scales is None else ignition[3:6] * scales[SCALE_INDEX["initial_speed"]]
    return ca.vertcat(ignition[0:3], v0, ignition[6:10], p0, q0 * ca.cos(phi), q0 * ca.sin(phi))


def thrust_direction(quaternion):
    """Body x in inertial axes, ``R(q) (1, 0, 0)`` (divided by ``|q|^2`` as ``sixdof_equations.rotate``)."""
    qw, qx, qy, qz = (quaternion[i] for i in range(4))
    s = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
    return ca.vertcat(1.0 - s * (qy * qy + qz * qz), s * (qx * qy + qw * qz), s * (qx * qz - qw * qy))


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


@dataclass
class OrbitBatch(Batch):
    """``Batch`` of orbit-aware burns: ``xf`` inertial, and each sample's undisturbed burnout
    state ``reference`` (n, 6) [m, m/s, inertial] sigma was measured from."""

    reference: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class OrbitSixDof(SixDof):
    """The 6-DOF of one vehicle in the field of a body (``OrbitSixDof.build``), the ignition state
    and attitude given at run time (``ORBIT_INPUTS``).

    The same blocks, schedules, lanes and error estimate as ``SixDof`` (the estimate carrying the
    velocity gravity gave, ``sixdof_error``); the burn functions take one more input, ``orbit``
    (``ORBIT_INPUTS``, a column a sample), and ``reference`` integrates the undisturbed burns.
    """

    @classmethod
    def build(cls, vehicle: Vehicle, field, *, backend: Backend | None = None, compile=None,
              method: str = "dp5_nonrolling", flags: tuple[str, ...] | None = None) -> "OrbitSixDof":
        """The orbit-aware 6-DOF of ``vehicle`` in ``field`` (``CentralField``, ``UniformField``);
        ``backend`` (``compile`` its deprecated form), ``method`` and ``flags`` as for
        ``SixDof.build``."""
        return super().build(vehicle, (0.0, 0.0, 0.0), backend=backend, compile=compile, method=method,
                             flags=flags, gravity_field=field)

    def undisturbed(self) -> "UndisturbedBurn":
        """The undisturbed burn of this vehicle and field (``undisturbed_burn``)."""
        return undisturbed_burn(self.vehicle, self.gravity_field, self.backend)

    def reference(self, scales, ignition, *, threads: int | None = None) -> np.ndarray:
        """``UndisturbedBurn.burnout``."""
        return self.undisturbed().burnout(scales, ignition, threads=threads)

    # -- the disturbed burn -------------------------------------------------------------------

    def _orbit_outputs(self, xt, scales, orbit, n_steps: int):
        """``(xf, sigma_final, sigma_error)`` of a burn's final ``[x; t; e]`` with the undisturbed
        velocity in ``orbit`` (``ORBIT_INPUTS``); the estimate carries G (``sixdof_error``)."""
        key = ("orbit_outputs",)
        if key not in self._burns:
            x = ca.SX.sym("xt", N_STATES + 1 + self.error_states)
            s = ca.SX.sym("scales", N_SCALES)
            o = ca.SX.sym("orbit", N_ORBIT_INPUTS)
            allowance = ca.SX.sym("kink_allowance")
            xf = x[:N_STATES]
            sigma = sigma_of_velocity(xf[3:6], o[N_IGNITION:])
            if self.error_states:
                acc = x[N_STATES + 1:]
                end = self.vehicle.burn_time * s[SCALE_INDEX["burn_time"]]
                error = sigma_error(acc[:N_ERROR], xf, end, (0.0, 0.0, 0.0), acc[N_ERROR:]) + allowance * sigma
            else:
                error = ca.SX(math.nan)
            self._burns[key] = ca.Function("spinopt_orbit_burn_outputs", [x, allowance, s, o], [xf, sigma, error])
        return tuple(self._burns[key](xt, self.schedule(n_steps).kink_allowance, scales, orbit))

    def orbit_burn(self, n_steps: int) -> ca.Function:
        """``(params, scales, orbit) -> (xf, sigma_final, sigma_error)``: one sample's burn at
        ``n_steps`` (``SixDof.schedule``) from its ignition (``orbit``, ``ORBIT_INPUTS``)."""
        key = ("orbit_sample", n_steps)
        if key not in self._burns:
            params = ca.MX.sym("params", N_PARAMS)
            scales = ca.MX.sym("scales", N_SCALES)
            orbit = ca.MX.sym("orbit", N_ORBIT_INPUTS)
            x0 = orbit_initial_state(params, scales, orbit[:N_IGNITION])
            xt0 = ca.vertcat(x0, ca.DM.zeros(1 + self.error_states))
            xt = self._fold(self.block, n_steps, xt0, scales[SCALE_INDEX["burn_time"]], params, scales)
            self._burns[key] = ca.Function("spinopt_orbit_burn", [params, scales, orbit],
                                           list(self._orbit_outputs(xt, scales, orbit, n_steps)),
                                           ["params", "scales", "orbit"], ["xf", "sigma_final", "sigma_error"])
        return self._burns[key]

    def orbit_lane_burn(self, n_steps: int) -> ca.Function:
        """``orbit_burn`` for ``lanes()`` samples side by side (a column each)."""
        key = ("orbit_lane", n_steps)
        if key not in self._burns:
            lanes = self.lanes()
            if lanes == 1:
                raise ValueError("no lane code on this machine (no compiler, or the virtual machine)")
            block = self._burns["lanes"][1]
            params = ca.MX.sym("params", N_PARAMS, lanes)
            scales = ca.MX.sym("scales", N_SCALES, lanes)
            orbit = ca.MX.sym("orbit", N_ORBIT_INPUTS, lanes)
            ps, ss, gs = ca.SX.sym("params", N_PARAMS), ca.SX.sym("scales", N_SCALES), ca.SX.sym("o", N_ORBIT_INPUTS)
            init = ca.Function("spinopt_orbit_initial_state", [ps, ss, gs],
                               [orbit_initial_state(ps, ss, gs[:N_IGNITION])])
            xt0 = ca.vertcat(init.map(lanes)(params, scales, orbit), ca.DM.zeros(1 + self.error_states, lanes))
            xt = self._fold(block, n_steps, interleave(xt0), interleave(scales[SCALE_INDEX["burn_time"], :]),
                            interleave(params), interleave(scales))
            xt = deinterleave(xt, lanes)
            outs = [self._orbit_outputs(xt[:, k], scales[:, k], orbit[:, k], n_steps) for k in range(lanes)]
            self._burns[key] = ca.Function(
                "spinopt_orbit_lane_burn", [params, scales, orbit],
                [ca.horzcat(*[o[i] for o in outs]) for i in range(3)],
                ["params", "scales", "orbit"], ["xf", "sigma_final", "sigma_error"])
        return self._burns[key]

    def orbit_inputs(self, scales, ignition, *, threads: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(orbit (n, 13), reference (n, 6))``: each row's ``ORBIT_INPUTS`` with its undisturbed
        burnout velocity, and that undisturbed state."""
        ref = self.reference(scales, ignition, threads=threads)
        g = np.broadcast_to(np.atleast_2d(np.asarray(ignition, dtype=float)), (len(ref), N_IGNITION))
        return np.hstack([g, ref[:, 3:6]]), ref

    def batch(self, params, scales=None, *, ignition, threads: int | None = None,
              steps_per_revolution: int | None = None,
              n_steps: int | None = None, lanes: bool = True, bucket: bool = True,
              error: bool = True) -> OrbitBatch:
        """``SixDof.batch`` from the ignition rows ``ignition`` (n, 10) or one row for all
        (``IGNITION_NAMES``): the undisturbed burns first (``reference``: one for rows all alike,
        else one a sample), then the disturbed ones, sigma from each sample's own."""
        start = time.perf_counter()
        threads = self.backend.threads if threads is None else int(threads)
        p = _as_rows(params, N_PARAMS, "params")
        s = _as_rows(NOMINAL_SCALES if scales is None else scales, N_SCALES, "scales")
        s = np.repeat(s, len(p), axis=0) if len(s) == 1 else s
        if len(s) != len(p):
            raise ValueError(f"params has {len(p)} rows but scales has {len(s)}")
        g = _as_rows(ignition, N_IGNITION, "ignition")
        g = np.repeat(g, len(p), axis=0) if len(g) == 1 else g
        if len(g) != len(p):
            raise ValueError(f"params has {len(p)} rows but ignition has {len(g)}")
        orbit, ref = self.orbit_inputs(s, g, threads=threads)
        if n_steps is None:
            steps = self.steps(p, s, steps_per_revolution)
            steps = np.array([_bucket(n) for n in steps]) if bucket else steps
        else:
            steps = np.full(len(p), int(n_steps))
        width = self.lanes() if lanes else 1
        xf, sigma, err = self._orbit_run(p, s, orbit, steps, threads, width)
        if not self.error_states:
            err = np.full(len(p), np.nan)
            if error:  # step doubling, as SixDof.batch
                coarse = np.array([_round_steps(n / 2, BLOCK_STEPS) for n in steps])
                ratio = (np.array([self.schedule(int(n)).steps for n in steps]) /
                         np.array([self.schedule(int(n)).steps for n in coarse]))
                err = np.abs(sigma - self._orbit_run(p, s, orbit, coarse, threads, width)[1]) / (ratio**4 - 1.0)
        taken = np.array([self.schedule(int(n)).steps for n in steps])
        return OrbitBatch(xf, sigma, steps, width, time.perf_counter() - start, err, taken, ref)

    def _orbit_run(self, p, s, orbit, steps, threads, width):
        xf = np.empty((len(p), N_STATES))
        sigma, err = np.empty(len(p)), np.empty(len(p))
        for n in np.unique(steps):
            group = np.flatnonzero(steps == n)
            for rows in np.array_split(group, -(-len(group) // BATCH_CHUNK)):
                padded = np.concatenate([rows, np.full(-len(rows) % width, rows[-1])])
                out_x, out_s, out_e = self._orbit_mapped(int(n), len(padded) // width, threads, width)(
                    p[padded].T, s[padded].T, orbit[padded].T)
                xf[rows] = np.array(out_x).T[:len(rows)]
                sigma[rows] = np.array(out_s).ravel()[:len(rows)]
                err[rows] = np.array(out_e).ravel()[:len(rows)]
        return xf, sigma, err

    def _orbit_mapped(self, n_steps: int, count: int, threads: int, width: int) -> ca.Function:
        key = ("orbit_map", n_steps, count, threads, width)
        if key not in self._burns:
            if len(self._burns) > 256:  # as SixDof._mapped: start again rather than grow
                for k in [k for k in self._burns if isinstance(k, tuple) and k[0] == "orbit_map"]:
                    del self._burns[k]
            burn = self.orbit_lane_burn(n_steps) if width > 1 else self.orbit_burn(n_steps)
            self._burns[key] = burn.map(count, "thread", threads)
        return self._burns[key]

    def record_orbit(self, params, n_steps: int, scales, ignition, *, every: int = 1, progress=None) -> tuple:
        """``(time (k,), states (13, k), estimate, reference (6,))``: the burn at ``n_steps``
        recorded as ``SixDof.record`` (inertial states), the estimate of sigma's integration
        error at burnout [rad] (NaN for rk4) and the undisturbed burnout state."""
        scales = np.asarray(NOMINAL_SCALES if scales is None else scales, dtype=float).ravel()
        ignition = np.asarray(ignition, dtype=float).ravel()
        orbit, ref = self.orbit_inputs(scales[None, :], ignition[None, :])
        x0 = np.array(orbit_initial_state(ca.DM(params), ca.DM(scales), ca.DM(ignition))).ravel()
        xt = self._record_from(x0, params, n_steps, ca.DM(scales), every, progress)
        _, sigma, estimate = self._orbit_outputs(ca.DM(xt[:, -1]), ca.DM(scales), ca.DM(orbit[0]), n_steps)
        return xt[N_STATES], xt[:N_STATES], float(estimate), ref[0]

    def sample_burn(self, n_steps: int):
        raise TypeError("the orbit-aware burn takes the ignition: use orbit_burn(n_steps)")

    def lane_burn(self, n_steps: int):
        raise TypeError("the orbit-aware burn takes the ignition: use orbit_lane_burn(n_steps)")

    def record(self, *args, **kwargs):
        raise TypeError("the orbit-aware burn takes the ignition: use record_orbit")

    def sigma_final(self, *args, **kwargs):
        raise TypeError("the orbit-aware burn takes the ignition: use batch(..., ignition=...)")

    def burn(self, n_steps: int):
        raise TypeError("the orbit-aware burn takes the ignition: use orbit_burn(n_steps)")

    def burn_scaled(self, n_steps: int):
        raise TypeError("the orbit-aware burn takes the ignition: use orbit_burn(n_steps)")


def orbit_sixdof_model(vehicle: Vehicle, field, backend: Backend | None = None,
                       method: str = "dp5_nonrolling") -> OrbitSixDof:
    """The orbit-aware 6-DOF of a vehicle in ``field``, built once per process and backend."""
    return _orbit_model(vehicle, field, resolve(backend, where="orbit_sixdof_model"), method)


# Keyed by content and bounded, as sixdof._model: an OrbitSixDof is frozen.
@lru_cache(maxsize=8)
def _orbit_model(vehicle: Vehicle, field, backend: Backend, method: str) -> OrbitSixDof:
    return OrbitSixDof.build(vehicle, field, backend=backend, method=method)
