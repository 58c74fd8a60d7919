"""The truth model: variable-mass, variable-inertia rigid-body 6-DOF as CasADi functions.

State (13, ``STATE_NAMES``): position and velocity in reference axes [m, m/s], the attitude
quaternion body -> reference (scalar first), body rates (p, q, r) [rad/s]. Quaternions rather than
R-110's Euler angles (appendix eq. A13) so nothing is singular; Euler angles are an output.

Equations (docs/models.md, the 6-DOF; written in ``models.sixdof_equations``):

- translation, R-110 A1-A3 written in reference axes: ``m dv/dt = R(q) F_b + m g``;
- rotation, R-110 A4-A6 with a full inertia tensor and jet damping:
  ``J domega/dt + omega x (J omega) + C omega = M_b``, ``C = diag(0, c', c')``;
- thrust ``F_b = T ((cos delta, 0, 0) + sin delta e(phi))`` acting at the nozzle-exit point
  ``r = (-l, 0, 0) + d e(phi_d)``; ``M_b = r x F_b``, so the signs come out of the geometry;
- ``J = diag(I_x, I, I) + J_xe (x e^T + e x^T)``, ``J_xe`` from R-110 eq. 31 (``Vehicle``).

Vehicle dispersions enter at run time as scale factors (``SCALE_NAMES``): thrust, mass, the two
inertias and the nozzle distance scale their profiles, the burn-time factor stretches every profile
in time (``t -> t / s_t``, so rates pick up ``1 / s_t``), and the initial speed scales V0. Jet
damping ``mass_flow`` is built from the scaled profiles, so it follows them.

Integration: fixed-step explicit Runge-Kutta in blocks of steps compiled to native code once per
vehicle; a burn of any length is a CasADi ``fold`` over the block, so it can be mapped over many
samples (``SixDof.batch``, which also runs several samples side by side in SIMD registers,
``models.lanes``) and generated as C. Two methods (``METHODS``):

- ``rk4``: classical RK4 on the state above, 40 steps a revolution of the fastest rotation. The
  spin turns the attitude and, for a slender body, the body rates by a revolution a turn, and RK4's
  phase error on those rotations accumulates over the burn.
- ``dp5_nonrolling``: Dormand-Prince 5 with the spin taken out analytically. Within each block the
  attitude is carried in axes that roll with the body less the nominal spin ``p0`` (R-110's
  non-rolling axes, docs/models.md) and the transverse rates in axes that roll at the
  nutation rate, ``(I_x/I) p0``, where the torque-free rates stand still; both frames are exact
  changes of variables, undone at the end of each block. What remains fast is known forcing
  (the body-fixed thrust and moment seen turning at ``p0``), whose integration error does not
  accumulate from turn to turn, so 5 steps a revolution keep sigma within 1e-5 of CVODES on both
  example stages from 0 to 400 rpm (tests/test_sixdof.py, bench/bench_sixdof.py).

CVODES (``cvodes_integrator``) is the adaptive cross-check.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from functools import lru_cache

import casadi as ca
import numpy as np

from ..backend import Backend, resolve
from ..errors import SpinoptError
from ..native import DEFAULT_FLAGS, entry_for, load_or_compile, obtain, simd_flags, simd_lanes
from ..options import (  # noqa: F401  (re-exported: the 6-DOF's option sets)
    DEFAULT_STEPS_PER_REVOLUTION, INTEGRATORS, SIXDOF_METHOD, SIXDOF_METHODS, STEPS_PER_REVOLUTION,
    TRANSVERSE_STEP_FACTOR,
)
from . import runge_kutta as rk
from .lanes import deinterleave, interleave, lanes_source
from .reference import speed_gain
from .sixdof_equations import (  # noqa: F401  (the scale tables are part of this module's interface)
    N_SCALES, NOMINAL_SCALES, SCALE_INDEX, SCALE_NAMES, VehicleModel, body_axes_rhs, cmul,
    nonrolling_rhs, reciprocal,
)
from ..vehicle import PARAM_INDEX, PARAM_NAMES, Vehicle

STATE_NAMES = ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "p", "q", "r")
STATE_UNITS = ("m",) * 3 + ("m/s",) * 3 + ("1",) * 4 + ("rad/s",) * 3
N_STATES = len(STATE_NAMES)
N_PARAMS = len(PARAM_NAMES)

# rk4 stays the default of SixDof and steps_for: the exported burn (spinopt.codegen) is RK4 and
# its tests compare it with SixDof step for step; simulate, sweep, the design check and the Monte
# Carlo ask for options.SIXDOF_METHOD (dp5_nonrolling) by name.
METHODS = SIXDOF_METHODS
DEFAULT_METHOD = "rk4"
MIN_STEPS = 256  # a non-spinning burn still needs to resolve the mass-property histories
# The most steps one burn may take (about 8 s of dp5_nonrolling, 3 s of rk4): beyond it a run is
# refused with the numbers, rather than exhausting time or memory.
MAX_STEPS = 20_000_000
# The most states a recorded trajectory keeps (14 floats each, about 30 MB): longer burns are
# recorded every few steps.
MAX_RECORDED_STEPS = 250_000
RECORD_CHUNK = 4096  # recorded points a call of SixDof.record's accumulator
BLOCK_STEPS = 16  # step counts are multiples of this; every method's block divides it
# Steps unrolled in one compiled block; a burn folds it n / block_steps times. Blocks of 4, 8
# and 16 DP5 steps ran equally fast (within 2 %, measured), and 4 compile in about a second
# where 16 take about 7.
METHOD_BLOCK_STEPS = {"rk4": 16, "dp5_nonrolling": 4}
# Samples per mapped call in SixDof.batch: big groups are split into equal chunks of at most this
# many, so repeated batches reuse a few mapped functions (and their work memory).
BATCH_CHUNK = 256


def check_method(method: str) -> str:
    """Closed option set: the error lists the choices."""
    if method not in METHODS:
        raise SpinoptError(f"6-DOF method must be one of {', '.join(METHODS)}; got {method!r}")
    return method


def rhs_expression(vehicle: Vehicle, gravity, t, x, params, scales=None):
    """d(state)/dt as a CasADi expression [SI]; ``params`` in ``PARAM_NAMES`` order, ``scales``
    (optional) in ``SCALE_NAMES`` order."""
    return body_axes_rhs(VehicleModel(vehicle, gravity, params, scales), t, x)


def rhs_function(vehicle: Vehicle, gravity=(0.0, 0.0, 0.0), *, scaled: bool = False) -> ca.Function:
    """``xdot = f(t, x, params)`` with the vehicle's tables baked in (SX, named);
    ``scaled``: ``f(t, x, params, scales)``."""
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", N_STATES)
    params = ca.SX.sym("params", N_PARAMS)
    if not scaled:
        return ca.Function("spinopt_rhs", [t, x, params], [rhs_expression(vehicle, gravity, t, x, params)],
                           ["t", "x", "params"], ["xdot"])
    scales = ca.SX.sym("scales", N_SCALES)
    return ca.Function("spinopt_rhs", [t, x, params, scales],
                       [rhs_expression(vehicle, gravity, t, x, params, scales)],
                       ["t", "x", "params", "scales"], ["xdot"])


# ----------------------------------------------------------------------------------------------
# Integration


def _nonrolling_steps(model: VehicleModel, tableau: rk.Tableau, steps: int, t, x, h, rate_frame="nutation"):
    """``steps`` steps of ``tableau`` in the rolled variables, from and back to body variables.

    ``rate_frame``: ``nutation`` (frame B as described in ``nonrolling_rhs``) or ``spin`` (the rates
    in frame A too, kept for the benchmark: there they turn at the nutation rate ``(I_x/I) p0``,
    fast on a near-spherical body, and their phase error accumulates).
    """
    p0 = model.spin
    # Frame B rolls at the nutation rate of the block's middle, where the torque-free transverse
    # rates stand still; the frames are exact for any rate, the choice only sets the accuracy.
    mid = t + (0.5 * steps) * h
    if rate_frame == "nutation":
        rate_b = (1.0 - model.roll_inertia(mid) * reciprocal(model.transverse_inertia(mid))) * p0
    elif rate_frame == "spin":
        rate_b = p0
    else:
        raise ValueError(f"rate_frame must be nutation or spin, not {rate_frame!r}")

    def turns(rate):
        # Stage turns exp(i rate (j + c_i) h) as a step turn to the power j times a node turn:
        # a few sines a block instead of a few per stage.
        node = {c: (ca.cos(rate * h * c), ca.sin(rate * h * c)) for c in set(tableau.c) if c != 0.0}
        one = node.get(1.0) or (ca.cos(rate * h), ca.sin(rate * h))
        out, base = [], None  # base: exp(i rate j h); None is the identity of step 0
        for _ in range(steps):
            row = []
            for c in tableau.c:
                if c == 0.0:
                    row.append((1.0, 0.0) if base is None else base)
                else:
                    row.append(node[c] if base is None else cmul(base, node[c]))
            out.append(row)
            base = one if base is None else cmul(base, one)
        return out, base

    turns_a, _ = turns(p0)
    turns_b, end_b = turns(rate_b)
    for j in range(steps):
        def f(ts, xs, i, ta=turns_a[j], tb=turns_b[j], mid=t + 0.5 * h):
            return nonrolling_rhs(model, ts, xs, ta[i], tb[i], rate_b, mid)
        x = rk.step(tableau, f, t, x, h)
        t = t + h
    # Back to body variables: q = q_a (x) (cos theta/2, sin theta/2, 0, 0), w_b = conj(turn_b) w_B.
    half = 0.5 * p0 * (steps * h)
    ch, sh = ca.cos(half), ca.sin(half)
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    quat = (qw * ch - qx * sh, qw * sh + qx * ch, qy * ch + qz * sh, qz * ch - qy * sh)
    wy, wz = cmul((end_b[0], -end_b[1]), (x[11], x[12]))
    return ca.vertcat(x[0:6], *quat, x[10], wy, wz), t


# ----------------------------------------------------------------------------------------------
# Compiled blocks


# method -> (tableau, variables the steps are taken in)
METHOD_SPECS = {"rk4": (rk.RK4, "body"), "dp5_nonrolling": (rk.DP5, "nonrolling")}
FRAMES = ("body", "nonrolling", "spin")


def block_function(vehicle: Vehicle, gravity, steps: int, *, method: str = DEFAULT_METHOD,
                   name: str | None = None, scaled: bool = True) -> ca.Function:
    """``steps`` steps of ``method``: ``([x; t], h, params, scales) -> [x; t]`` (SX, unrolled).

    ``x`` is the 13-state in body variables at both ends whatever the method; ``h`` [s] the step,
    ``params`` in ``PARAM_NAMES`` order, ``scales`` in ``SCALE_NAMES`` order. ``scaled=False``
    bakes the scales in at 1: ``([x; t], h, params) -> [x; t]``, the signature of
    ``rk4_block_function``.
    """
    tableau, frames = METHOD_SPECS[check_method(method)]
    return custom_block_function(vehicle, gravity, steps, tableau=tableau, frames=frames,
                                 name=name or f"spinopt_{method}_block", scaled=scaled)


def custom_block_function(vehicle: Vehicle, gravity, steps: int, *, tableau: rk.Tableau, frames: str,
                          name: str, scaled: bool = True) -> ca.Function:
    """``block_function`` for any tableau and choice of variables (``FRAMES``), for experiments.

    ``frames``: ``body`` (the state as it is), ``nonrolling`` (attitude in non-rolling axes, rates
    in nutation axes: ``dp5_nonrolling``'s), ``spin`` (attitude and rates in non-rolling axes).
    """
    if frames not in FRAMES:
        raise ValueError(f"frames must be one of {', '.join(FRAMES)}, not {frames!r}")
    xt = ca.SX.sym("xt", N_STATES + 1)
    h = ca.SX.sym("h")
    params = ca.SX.sym("params", N_PARAMS)
    scales = ca.SX.sym("scales", N_SCALES) if scaled else None
    model = VehicleModel(vehicle, gravity, params, scales)
    x, t = xt[:N_STATES], xt[N_STATES]
    if frames == "body":
        for _ in range(steps):
            def f(ts, xs, i, mid=t + 0.5 * h):
                return body_axes_rhs(model, ts, xs, mid)
            x = rk.step(tableau, f, t, x, h)
            t = t + h
    else:
        x, t = _nonrolling_steps(model, tableau, steps, t, x, h,
                                 "nutation" if frames == "nonrolling" else "spin")
    # Common-subexpression elimination: the parameter trigonometry, the profile coefficients and
    # the mass properties at shared stage times are computed once per block.
    out = ca.cse(ca.vertcat(x, t))
    if scaled:
        return ca.Function(name, [xt, h, params, scales], [out], ["xt0", "h", "params", "scales"], ["xt"])
    return ca.Function(name, [xt, h, params], [out], ["xt0", "h", "params"], ["xt"])


def sigma_of_velocity(v, reference=None):
    """Angle between the velocity ``v`` and the undisturbed velocity ``reference`` [rad]; +x when
    ``reference`` is None (R-110 eq. A14, written with atan2 of the cross and dot products)."""
    if reference is None:
        return ca.atan2(ca.sqrt(v[1] ** 2 + v[2] ** 2), v[0])
    cross = ca.cross(v, reference)
    return ca.atan2(ca.sqrt(ca.sumsqr(cross)), ca.dot(v, reference))


def reference_velocity(vehicle: Vehicle, gravity, scales=None):
    """The undisturbed burnout velocity [m/s, reference axes] for the sample's ``scales``
    (``models.reference``): ``x (s_V V0 + s_T s_t / s_m dV) + g s_t t_b``, since the speed gained
    scales as thrust times time over mass and gravity acts over the stretched burn."""
    dv = float(speed_gain(vehicle, vehicle.burn_time)[0])
    v0, tb, g = vehicle.initial_speed, vehicle.burn_time, ca.DM(gravity)
    if scales is None:
        return ca.vertcat(v0 + dv, 0, 0) + g * tb
    s = {name: scales[SCALE_INDEX[name]] for name in SCALE_NAMES}
    return (ca.vertcat(s["initial_speed"] * v0 + s["thrust"] * s["burn_time"] / s["mass"] * dv, 0, 0)
            + g * (s["burn_time"] * tb))


def rk4_block_function(rhs: ca.Function, steps: int, name: str) -> ca.Function:
    """``steps`` RK4 steps of size h on any ``rhs(t, x, params)``: ([x; t], h, params) -> [x; t].

    ``rhs`` sees only stage times, so profile rates (the mass-flow jet damping) are taken at each
    stage; ``block_function(vehicle, gravity, steps, method="rk4", scaled=False)`` has the same
    signature and takes them at the step midpoint (``VehicleModel.props``), which keeps RK4 at
    fourth order across table breakpoints, and is otherwise the same arithmetic.
    """
    xt = ca.SX.sym("xt", N_STATES + 1)
    h = ca.SX.sym("h")
    params = ca.SX.sym("params", N_PARAMS)
    x, t = xt[:N_STATES], xt[N_STATES]
    for _ in range(steps):
        x = rk.step(rk.RK4, lambda ts, xs, i: rhs(ts, xs, params), t, x, h)
        t = t + h
    return ca.Function(name, [xt, h, params], [ca.cse(ca.vertcat(x, t))], ["xt0", "h", "params"], ["xt"])


def initial_state(vehicle: Vehicle, params, scales=None):
    """x(0): at the origin, V0 along +x, body = reference axes, omega = (p0, 0, 0) + q0 e(phi)."""
    p0 = params[PARAM_INDEX["spin_rate"]]
    q0 = params[PARAM_INDEX["initial_pitch_rate"]]
    phi = params[PARAM_INDEX["initial_pitch_rate_azimuth"]]
    v0 = vehicle.initial_speed
    if scales is not None:
        v0 = v0 * scales[SCALE_INDEX["initial_speed"]]
    return ca.vertcat(0, 0, 0, v0, 0, 0, 1, 0, 0, 0, p0, q0 * ca.cos(phi), q0 * ca.sin(phi))


# ----------------------------------------------------------------------------------------------
# Step counts


def _round_steps(n: float, floor: float = MIN_STEPS) -> int:
    # The 1e-9 keeps a spin that is a round number in rpm, give or take an ulp, on one step count.
    return BLOCK_STEPS * math.ceil(max(floor, n) / BLOCK_STEPS - 1e-9)


def _floor(method: str, steps_per_revolution: int) -> float:
    """The fewest steps of a burn: MIN_STEPS at the method's default resolution, and in
    proportion to a finer or coarser one asked for, so the option matters even without spin."""
    return MIN_STEPS * steps_per_revolution / STEPS_PER_REVOLUTION[method]


def steps_for(vehicle: Vehicle, spin_rate: float, pitch_rate: float = 0.0,
              steps_per_revolution: int | None = None, *, method: str = DEFAULT_METHOD) -> int:
    """Number of steps for the burn: ``steps_per_revolution`` (default the method's) per turn of
    the fastest rotation.

    The fastest rotation is the spin, or the nutation ``I_x/I p`` when the body is flat
    (``I_x > I``), plus the transverse rate. Rounded up to whole blocks. This rule does not see the
    transverse rate that the moments build up (a body spun slowly tumbles): ``steps_for_burn``
    does, from the whole parameter vector.
    """
    spr = STEPS_PER_REVOLUTION[check_method(method)] if steps_per_revolution is None else steps_per_revolution
    ratio = max(1.0, vehicle.inertia_ratio_range()[1])
    fastest = ratio * abs(spin_rate) + abs(pitch_rate)
    return _round_steps(spr * fastest * vehicle.burn_time / (2 * math.pi), _floor(method, spr))


def _as_rows(values, width: int, what: str) -> np.ndarray:
    a = np.atleast_2d(np.asarray(values, dtype=float))
    if a.shape[-1] != width:
        raise ValueError(f"{what} must have {width} columns, got shape {a.shape}")
    return a


def transverse_rate_bound(vehicle: Vehicle, params, scales=None) -> np.ndarray:
    """An estimate from above of the peak transverse body rate [rad/s] over the burn, per sample.

    ``|q0| + max(|M| / I) min(t_b, 2 / min|p0 (1 - I_x/I)|)``, with ``|M| <= T (l |sin delta| + |d|)
    + p0^2 |J_xe|``: the small-angle rate equation in body axes, ``dw_b/dt = -i (1 - I_x/I) p0 w_b
    + M_b / I`` (docs/models.md, the linear model), gives ``|w_b - w_0| <= 2 max|M/I| / |(1 - I_x/I) p0|`` with
    frozen coefficients, and ``max|M/I| t`` at any spin. Without spin the moments tumble the body,
    and this rate, not the spin, sets the step.
    """
    p = _as_rows(params, N_PARAMS, "params")
    s = _as_rows(NOMINAL_SCALES if scales is None else scales, N_SCALES, "scales")
    col = lambda a, name, index: a[:, index[name]][:, None]  # noqa: E731
    grid = np.linspace(0.0, vehicle.burn_time, 257)[None, :]  # [s], in unscaled time
    tb = vehicle.burn_time * col(s, "burn_time", SCALE_INDEX)
    thrust = col(s, "thrust", SCALE_INDEX) * vehicle.thrust.sample(grid)
    arm = col(s, "nozzle_distance", SCALE_INDEX) * vehicle.nozzle_distance.sample(grid)
    it = col(s, "transverse_inertia", SCALE_INDEX) * vehicle.transverse_inertia.sample(grid)
    ix = col(s, "roll_inertia", SCALE_INDEX) * vehicle.roll_inertia.sample(grid)
    spin = np.abs(col(p, "spin_rate", PARAM_INDEX))
    jxe = 0.5 * (ix[:, :1] - it[:, :1]) * np.tan(2 * col(p, "principal_axis_misalignment", PARAM_INDEX))
    moment = thrust * (arm * np.abs(np.sin(col(p, "thrust_misalignment", PARAM_INDEX))) +
                       np.abs(col(p, "thrust_offset", PARAM_INDEX))) + spin**2 * np.abs(jxe)
    accel = np.max(moment / it, axis=1)
    gap = (np.min(np.abs(1.0 - ix / it), axis=1) * spin[:, 0])
    with np.errstate(divide="ignore"):
        reach = np.minimum(tb[:, 0], np.where(gap > 0, 2.0 / gap, np.inf))
    return np.abs(p[:, PARAM_INDEX["initial_pitch_rate"]]) + accel * reach


def spin_bound(vehicle: Vehicle, spin_rates) -> np.ndarray:
    """The largest |spin| over the burn [rad/s] for each spin at ignition, with ``roll="free"``:
    the roll equation is affine in p0 (``Vehicle.spin_history``), so it is at most
    ``|p0| max|G| + max|P_T|`` with G the torque-free growth and P_T the roll torque's spin-up."""
    p = np.abs(np.asarray(spin_rates, dtype=float))
    if vehicle.roll == "constant":
        return p
    t = np.linspace(0.0, vehicle.burn_time, 129)
    growth = np.max(np.abs(replace(vehicle, roll_torque=None).spin_history(1.0, t)))
    torque = np.max(np.abs(vehicle.spin_history(0.0, t))) if vehicle.roll_torque is not None else 0.0
    return np.maximum(p, p * growth + torque)


def steps_for_burn(vehicle: Vehicle, params, scales=None, *, method: str = DEFAULT_METHOD,
                   steps_per_revolution: int | None = None) -> np.ndarray:
    """Steps for each sample (rows of ``params`` and ``scales``): ``steps_per_revolution`` per turn
    of ``max(1, I_x/I) |p0| + transverse_rate_bound`` over the scaled burn time, whole blocks."""
    spr = STEPS_PER_REVOLUTION[check_method(method)] if steps_per_revolution is None else steps_per_revolution
    p = _as_rows(params, N_PARAMS, "params")
    s = _as_rows(NOMINAL_SCALES if scales is None else scales, N_SCALES, "scales")
    s = np.broadcast_to(s, (len(p), N_SCALES)) if len(s) == 1 else s
    if len(s) != len(p):
        raise ValueError(f"params has {len(p)} rows but scales has {len(s)}")
    ratio = np.maximum(1.0, vehicle.inertia_ratio_range()[1] * s[:, SCALE_INDEX["roll_inertia"]] /
                       s[:, SCALE_INDEX["transverse_inertia"]])
    # dp5_nonrolling takes the spin out of its frame but not a tumble: a transverse turn needs
    # TRANSVERSE_STEP_FACTOR times the steps a spin turn does (at 5000 deg/s of pitch, 5 a turn
    # left sigma 5e-4 off RK4 and the quaternion norm 1e-2 off; 20 a turn, 1e-5 and 2e-5)
    factor = TRANSVERSE_STEP_FACTOR[check_method(method)]
    turns = vehicle.burn_time * s[:, SCALE_INDEX["burn_time"]] / (2 * math.pi)
    floor = _floor(method, spr)
    with np.errstate(over="ignore", invalid="ignore"):
        wanted = spr * turns * (ratio * spin_bound(vehicle, p[:, PARAM_INDEX["spin_rate"]]) +
                                factor * transverse_rate_bound(vehicle, p, s))
    # a non-finite or astronomically large count is reported by the caller, not rounded here
    return np.array([_round_steps(n, floor) if n < 1e15 else np.iinfo(np.int64).max for n in wanted],
                    dtype=np.int64)


def _bucket(n: int) -> int:
    """``n`` steps rounded up to 5 significant bits of whole blocks (at most 1/16 more steps), so
    a batch of dispersed samples falls into a few step counts, one mapped call each."""
    blocks = -(-int(n) // BLOCK_STEPS)
    unit = 1 << max(0, blocks.bit_length() - 5)
    return BLOCK_STEPS * (-(-blocks // unit) * unit)


# ----------------------------------------------------------------------------------------------
# The 6-DOF of one vehicle


def _model_key(vehicle: Vehicle, gravity, method: str) -> str:
    """What a vehicle's compiled 6-DOF depends on (besides spinopt's source and CasADi)."""
    return f"{vehicle!r} gravity={tuple(gravity)!r} method={method}"


@dataclass
class Batch:
    """Burnout of many samples: ``xf`` (n, 13) body variables [SI], ``sigma`` (n,) [rad], the step
    count each ran with, the SIMD lanes used (1: scalar code) and the wall time [s]."""

    xf: np.ndarray
    sigma: np.ndarray
    steps: np.ndarray
    lanes: int
    seconds: float


@dataclass(frozen=True, eq=False)
class SixDof:
    """The 6-DOF of one vehicle: the compiled blocks, and burn functions built from them.

    Build once per vehicle, gravity, method and backend (``SixDof.build``): the compiled block and
    step come from the cache or are built there, with the block for several samples side by side
    (``lanes``) built from the same graph beside them. ``burn(n_steps)`` is a CasADi Function
    ``(x0, params) -> (xf, sigma_final)`` with the scales at 1, ``burn_scaled(n_steps)`` takes
    ``scales`` too, and ``batch`` runs many samples; they hold no global state, so
    ``burn(n).map(k, "thread", threads)`` runs a batch. Frozen: what it computes is fixed when
    it is built; ``_burns`` only memoises functions derived from its fields.
    """

    vehicle: Vehicle
    gravity: tuple[float, float, float]
    rhs: ca.Function | None  # kept for callers that want it; built on demand (``right_hand_side``)
    block: ca.Function  # block_steps steps: (xt0, h, params, scales) -> xt
    step: ca.Function  # one step, for recorded trajectories
    compiled: bool
    warning: str | None
    compile_seconds: float
    method: str = DEFAULT_METHOD
    block_steps: int = METHOD_BLOCK_STEPS[DEFAULT_METHOD]
    block_sx: ca.Function | None = None  # the block before compilation, for the lane code
    key: str = ""  # what the compiled code depends on (native.load_or_compile)
    backend: Backend = field(default_factory=Backend)
    native: str = ""  # what runs: "compiled" or "virtual machine (why)" (native.Native.how)
    _burns: dict = field(default_factory=dict, repr=False)

    def right_hand_side(self) -> ca.Function:
        """``xdot = f(t, x, params)`` of this vehicle (``rhs_function``), built on first use."""
        if "rhs" not in self._burns:
            self._burns["rhs"] = self.rhs or rhs_function(self.vehicle, self.gravity)
        return self._burns["rhs"]

    @property
    def warnings(self) -> list[str]:
        """What the user should know about how this model runs (the build's, then the lanes')."""
        return [w for w in (self.warning, *self._burns.get("notes", ())) if w]

    @classmethod
    def build(cls, vehicle: Vehicle, gravity=(0.0, 0.0, 0.0), *, method: str = DEFAULT_METHOD,
              flags: tuple[str, ...] | None = None, backend: Backend | None = None,
              compile=None) -> "SixDof":
        """The 6-DOF of ``vehicle`` under ``gravity`` [m/s^2] with ``method`` (``METHODS``).

        ``backend`` (``spinopt.Backend``, default ``Backend()``): native code from the disk cache
        or built now (about a second; a cached library is loaded without building the symbolic
        graph), built in the background while this model runs CasADi's virtual machine, or the
        virtual machine. ``flags``: C compiler flags (default ``-O2`` plus FMA/AVX2 where this CPU
        has them). ``compile`` is the deprecated form of ``backend``.
        """
        backend = resolve(backend, compile, where="SixDof.build")
        check_method(method)
        gravity = tuple(float(g) for g in gravity)
        bs = METHOD_BLOCK_STEPS[method]
        names = (f"spinopt_{method}_block", f"spinopt_{method}_step")
        flags = DEFAULT_FLAGS + simd_flags() if flags is None else tuple(flags)
        key = _model_key(vehicle, gravity, method)
        start = time.perf_counter()
        graph = {}

        def build():
            graph["block"] = block_function(vehicle, gravity, bs, method=method, name=names[0])
            return [graph["block"], block_function(vehicle, gravity, 1, method=method, name=names[1])]

        def lanes():  # the lane code from the same graph, built beside the block
            graph["lanes"] = _obtain_lanes(key, method, lambda: graph["block"], backend, wait=False)

        funcs, got = load_or_compile(f"spinopt_sixdof_{method}", key, names, build, backend, flags=flags,
                                     started=lanes)
        sim = cls(vehicle, gravity, None, funcs[names[0]], funcs[names[1]], got.compiled, got.warning,
                  time.perf_counter() - start, method, bs, graph.get("block"), key, backend, got.how)
        if "lanes" in graph and got.compiled and not backend.background:
            sim.lanes()  # built beside the block: a foreground build ends with both
        return sim

    def _integrate(self, n_steps: int, x0, params, scales):
        if n_steps % BLOCK_STEPS:
            raise ValueError(f"n_steps must be a multiple of {BLOCK_STEPS}, got {n_steps}")
        h = scales[SCALE_INDEX["burn_time"]] * (self.vehicle.burn_time / n_steps)
        xt = self.block.fold(n_steps // self.block_steps)(ca.vertcat(x0, 0), h, params, scales)
        return xt[:N_STATES]

    def burn(self, n_steps: int) -> ca.Function:
        """The burn integrator for ``n_steps`` steps (a multiple of ``BLOCK_STEPS``), scales at 1."""
        key = ("burn", n_steps)
        if key not in self._burns:
            x0 = ca.MX.sym("x0", N_STATES)
            params = ca.MX.sym("params", N_PARAMS)
            xf = self._integrate(n_steps, x0, params, ca.DM(NOMINAL_SCALES))
            ref = reference_velocity(self.vehicle, self.gravity)
            self._burns[key] = ca.Function(
                "spinopt_burn", [x0, params], [xf, sigma_of_velocity(xf[3:6], ref)],
                ["x0", "params"], ["xf", "sigma_final"])
        return self._burns[key]

    def burn_scaled(self, n_steps: int) -> ca.Function:
        """``(x0, params, scales) -> (xf, sigma_final)``; the step is ``s_t t_b / n_steps``."""
        key = ("scaled", n_steps)
        if key not in self._burns:
            x0 = ca.MX.sym("x0", N_STATES)
            params = ca.MX.sym("params", N_PARAMS)
            scales = ca.MX.sym("scales", N_SCALES)
            xf = self._integrate(n_steps, x0, params, scales)
            ref = reference_velocity(self.vehicle, self.gravity, scales)
            self._burns[key] = ca.Function(
                "spinopt_burn_scaled", [x0, params, scales], [xf, sigma_of_velocity(xf[3:6], ref)],
                ["x0", "params", "scales"], ["xf", "sigma_final"])
        return self._burns[key]

    def sample_burn(self, n_steps: int) -> ca.Function:
        """``(params, scales) -> (xf, sigma_final)`` from the initial state of the sample."""
        key = ("sample", n_steps)
        if key not in self._burns:
            params = ca.MX.sym("params", N_PARAMS)
            scales = ca.MX.sym("scales", N_SCALES)
            xf = self._integrate(n_steps, initial_state(self.vehicle, params, scales), params, scales)
            ref = reference_velocity(self.vehicle, self.gravity, scales)
            self._burns[key] = ca.Function(
                "spinopt_sample_burn", [params, scales], [xf, sigma_of_velocity(xf[3:6], ref)],
                ["params", "scales"], ["xf", "sigma_final"])
        return self._burns[key]

    def lanes(self) -> int:
        """Samples one call of ``lane_burn`` takes side by side (1: no lane code, scalar batches).

        The lane block is usually built with the block (``build``); otherwise on the first call
        here, through the same cache (in the background, this model staying scalar meanwhile, when
        the backend says so).
        """
        if "lanes" not in self._burns:
            self._burns["lanes"] = (1, None)
            if self.compiled:
                def block():
                    return self.block_sx or block_function(self.vehicle, self.gravity,
                                                           self.block_steps, method=self.method)

                lanes, name, got = _obtain_lanes(self.key, self.method, block, self.backend)
                if got.warning:
                    self._burns.setdefault("notes", []).append(got.warning)
                if got.compiled:
                    self._burns["lanes"] = (lanes, ca.external(name, str(got.library)))
        return self._burns["lanes"][0]

    def lane_burn(self, n_steps: int) -> ca.Function:
        """``(params (9, L), scales (7, L)) -> (xf (13, L), sigma_final (1, L))``, ``L = lanes()``:
        L samples, one a column, integrated side by side in SIMD registers."""
        key = ("lane", n_steps)
        if key not in self._burns:
            lanes = self.lanes()
            if lanes == 1:
                raise ValueError("no lane code on this machine (no compiler, or the virtual machine)")
            if n_steps % BLOCK_STEPS:
                raise ValueError(f"n_steps must be a multiple of {BLOCK_STEPS}, got {n_steps}")
            block = self._burns["lanes"][1]
            params = ca.MX.sym("params", N_PARAMS, lanes)
            scales = ca.MX.sym("scales", N_SCALES, lanes)
            ps, ss = ca.SX.sym("params", N_PARAMS), ca.SX.sym("scales", N_SCALES)
            init = ca.Function("spinopt_initial_state", [ps, ss], [initial_state(self.vehicle, ps, ss)])
            xt0 = ca.vertcat(init.map(lanes)(params, scales), ca.DM.zeros(1, lanes))
            h = scales[SCALE_INDEX["burn_time"], :] * (self.vehicle.burn_time / n_steps)
            xt = block.fold(n_steps // self.block_steps)(
                interleave(xt0), interleave(h), interleave(params), interleave(scales))
            xf = deinterleave(xt, lanes)[:N_STATES, :]
            sigma = ca.horzcat(*[sigma_of_velocity(xf[3:6, k], reference_velocity(
                self.vehicle, self.gravity, scales[:, k])) for k in range(lanes)])
            self._burns[key] = ca.Function("spinopt_lane_burn", [params, scales], [xf, sigma],
                                           ["params", "scales"], ["xf", "sigma_final"])
        return self._burns[key]

    def steps(self, params, scales=None, steps_per_revolution: int | None = None) -> np.ndarray:
        """Step counts of this method for rows of ``params`` and ``scales`` (``steps_for_burn``)."""
        return steps_for_burn(self.vehicle, params, scales, method=self.method,
                              steps_per_revolution=steps_per_revolution)

    def batch(self, params, scales=None, *, threads: int | None = None,
              steps_per_revolution: int | None = None, n_steps: int | None = None,
              lanes: bool = True, bucket: bool = True) -> Batch:
        """Burn every row of ``params`` (n, 9) with the matching row of ``scales`` (n, 7).

        Each sample gets ``steps_for_burn`` steps rounded up to one of a few counts (at most 1/16
        more); each count is one ``Function.map(k, "thread", threads)`` call per ``BATCH_CHUNK``
        (``threads`` default: the backend's)
        samples, over ``lane_burn`` (``lanes()`` samples side by side; a short last group is padded
        by repeating a sample) or, with ``lanes=False`` or without lane code, ``sample_burn``.
        ``n_steps`` forces one count for all; ``bucket=False`` runs each sample at exactly its own
        count (as ``simulate`` would), in as many calls as there are distinct counts.
        """
        start = time.perf_counter()
        threads = self.backend.threads if threads is None else int(threads)
        p = _as_rows(params, N_PARAMS, "params")
        s = _as_rows(NOMINAL_SCALES if scales is None else scales, N_SCALES, "scales")
        if len(s) == 1:
            s = np.repeat(s, len(p), axis=0)
        if len(s) != len(p):
            raise ValueError(f"params has {len(p)} rows but scales has {len(s)}")
        if n_steps is None:
            steps = self.steps(p, s, steps_per_revolution)
            steps = np.array([_bucket(n) for n in steps]) if bucket else steps
        else:
            steps = np.full(len(p), int(n_steps))
        width = self.lanes() if lanes else 1
        xf = np.empty((len(p), N_STATES))
        sigma = np.empty(len(p))
        for n in np.unique(steps):
            group = np.flatnonzero(steps == n)
            for rows in np.array_split(group, -(-len(group) // BATCH_CHUNK)):
                padded = np.concatenate([rows, np.full(-len(rows) % width, rows[-1])])
                out_x, out_s = self._mapped(int(n), len(padded) // width, threads, width)(
                    p[padded].T, s[padded].T)
                xf[rows] = np.array(out_x).T[:len(rows)]
                sigma[rows] = np.array(out_s).ravel()[:len(rows)]
        return Batch(xf, sigma, steps, width, time.perf_counter() - start)

    def _mapped(self, n_steps: int, count: int, threads: int, width: int) -> ca.Function:
        # Kept: a mapped function allocates its work memory on its first call, which costs about
        # as much as the burns themselves (measured: 23 ms against 11 ms for 128 burns).
        key = ("map", n_steps, count, threads, width)
        if key not in self._burns:
            if len(self._burns) > 256:  # many sizes seen: start again rather than grow
                for k in [k for k in self._burns if isinstance(k, tuple)]:
                    del self._burns[k]
            burn = self.lane_burn(n_steps) if width > 1 else self.sample_burn(n_steps)
            self._burns[key] = burn.map(count, "thread", threads)
        return self._burns[key]

    def record(self, params, n_steps: int, scales=None, *, every: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Time [s] and states (13, n_steps / every + 1) every ``every`` steps (``n_steps`` a
        multiple of it).

        Steps one at a time: for ``dp5_nonrolling`` the nutation axes then roll at the rate of each
        step's middle rather than the block's, so the burnout differs from ``burn``'s at the
        method's truncation error (measured 1e-11 relative in sigma on the Scout-like stage, 1e-8 on
        the spherical motor), not at rounding as for ``rk4``.
        """
        if n_steps % every:
            raise ValueError(f"n_steps ({n_steps}) must be a multiple of every ({every})")
        scales = ca.DM(NOMINAL_SCALES if scales is None else scales)
        x0 = np.array(initial_state(self.vehicle, ca.DM(params), scales)).ravel()
        h = float(scales[SCALE_INDEX["burn_time"]]) * self.vehicle.burn_time / n_steps
        step = self.step if every == 1 else self.step.fold(every)
        # In calls of at most RECORD_CHUNK recorded points, each starting where the last ended
        # (the same operations in the same order): a mapaccum's work memory grows with its length,
        # and one call over a 1.4e7-step recording took more than 6 GB.
        count = n_steps // every
        x = np.append(x0, 0.0)
        parts = [x[:, None]]
        for done in range(0, count, RECORD_CHUNK):
            k = min(RECORD_CHUNK, count - done)
            xt = np.array(self._recorder(step, every, k)(x, h, ca.DM(params), scales))
            parts.append(xt)
            x = xt[:, -1]
        xt = np.hstack(parts)
        return xt[N_STATES], xt[:N_STATES]

    def _recorder(self, step: ca.Function, every: int, count: int) -> ca.Function:
        key = ("record", every, count)
        if key not in self._burns:
            self._burns[key] = step.mapaccum(count)
        return self._burns[key]

    def sigma_final(self, params, n_steps: int, scales=None) -> float:
        if scales is None:
            x0 = initial_state(self.vehicle, ca.DM(params))
            return float(self.burn(n_steps)(x0, ca.DM(params))[1])
        x0 = initial_state(self.vehicle, ca.DM(params), ca.DM(scales))
        return float(self.burn_scaled(n_steps)(x0, ca.DM(params), ca.DM(scales))[1])


def cvodes_integrator(vehicle: Vehicle, gravity, grid: np.ndarray, *, rtol: float = 1e-11,
                      atol: float = 1e-12, scaled: bool = False) -> ca.Function:
    """Adaptive CVODES on the same right-hand side, output on ``grid`` [s] (cross-check only).

    ``scaled``: the parameter input ``p`` is ``[params; scales]`` (put the grid in scaled time).
    """
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", N_STATES)
    params = ca.SX.sym("params", N_PARAMS)
    if scaled:
        scales = ca.SX.sym("scales", N_SCALES)
        ode, p = rhs_expression(vehicle, gravity, t, x, params, scales), ca.vertcat(params, scales)
    else:
        ode, p = rhs_expression(vehicle, gravity, t, x, params), params
    dae = {"t": t, "x": x, "p": p, "ode": ode}
    opts = {"reltol": rtol, "abstol": atol, "max_num_steps": 10_000_000}
    return ca.integrator("spinopt_cvodes", "cvodes", dae, float(grid[0]), list(map(float, grid[1:])), opts)


def _obtain_lanes(key: str, method: str, block, backend: Backend, *, wait: bool | None = None):
    """(lanes, function name, native.Native) of the lane block of ``block()`` (the SX block) for
    this machine's SIMD width, through the cache."""
    lanes, flags = simd_lanes()
    name = f"spinopt_{method}_lanes{lanes}"

    def source():
        try:
            return lanes_source(block(), lanes, name)
        except ValueError:  # an operation without a lane form: batches stay scalar
            return None

    entry = entry_for(name, key, [name], backend, DEFAULT_FLAGS + flags)
    return lanes, name, obtain(entry, source, backend, wait=wait)


def sixdof_model(vehicle: Vehicle, gravity: tuple[float, float, float], backend: Backend | None = None,
                 method: str = DEFAULT_METHOD) -> SixDof:
    """The 6-DOF of a vehicle, built once per process for each gravity, method and backend (a
    compile= value in place of ``backend`` is the deprecated form)."""
    if backend is not None and not isinstance(backend, Backend):
        backend = resolve(None, backend, where="sixdof_model")
    return _model(vehicle, tuple(float(g) for g in gravity), resolve(backend, where="sixdof_model"), method)


# Keyed by content (vehicles, gravity and backends are frozen and hashable) and bounded. Sharing
# is safe: a SixDof is frozen, and its memo holds only functions derived from its fields, so no
# caller can change what another computes.
@lru_cache(maxsize=8)
def _model(vehicle: Vehicle, gravity: tuple, backend: Backend, method: str) -> SixDof:
    return SixDof.build(vehicle, gravity, method=method, backend=backend)
