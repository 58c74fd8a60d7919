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
vehicle; a burn of any length is a CasADi ``fold`` over the block per run of equal steps, the runs
putting step boundaries on the profiles' breakpoints (``sixdof_schedule``), and carries an
estimate of sigma's integration error (``sixdof_error``), so it can be mapped over many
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
from ..checks import check_whole_number
from ..errors import SpinoptError
from ..native import DEFAULT_FLAGS, entry_for, load_or_compile, obtain, simd_flags, simd_lanes
from ..options import (  # noqa: F401  (re-exported: the 6-DOF's option sets)
    DEFAULT_STEPS_PER_REVOLUTION, INTEGRATORS, SIXDOF_METHOD, SIXDOF_METHODS, STEPS_PER_REVOLUTION,
    TRANSVERSE_STEP_FACTOR,
)
from . import runge_kutta as rk
from .lanes import deinterleave, interleave, lanes_source
from .reference import burnout_velocity
from .sixdof_schedule import (  # noqa: F401  (re-exported: the step rule is part of this module's interface)
    BLOCK_STEPS, DEFAULT_METHOD, METHODS, MIN_STEPS, Schedule, _as_rows, _bucket, _floor, _round_steps,
    boundary_times, check_method, spin_bound, step_schedule, steps_for, steps_for_burn, transverse_rate_bound,
)
from .sixdof_error import N_ERROR, N_FIELD, block_terms, sigma_error
from .sixdof_equations import (  # noqa: F401  (the scale tables and cross-checks are part of this module's interface)
    N_PARAMS, N_SCALES, N_STATES, NOMINAL_SCALES, SCALE_INDEX, SCALE_NAMES, STATE_NAMES, STATE_UNITS,
    StepSpan, VehicleModel, body_axes_rhs, cmul, cvodes_integrator, nonrolling_rhs, reciprocal,
    rhs_expression, rhs_function,
)
from ..vehicle import PARAM_INDEX, PARAM_NAMES, Vehicle


# The most steps one burn may take (about 8 s of dp5_nonrolling, 3 s of rk4): beyond it a run is
# refused with the numbers, rather than exhausting time or memory.
MAX_STEPS = 20_000_000
# The most states a recorded trajectory keeps (14 floats each, about 30 MB): longer burns are
# recorded every few steps.
MAX_RECORDED_STEPS = 250_000
RECORD_CHUNK = 4096  # recorded points a call of SixDof.record's accumulator
# Steps unrolled in one compiled block; a burn folds it n / block_steps times. Blocks of 4, 8
# and 16 DP5 steps ran equally fast (within 2 %, measured), and 4 compile in about a second
# where 16 take about 7.
METHOD_BLOCK_STEPS = {"rk4": 16, "dp5_nonrolling": 4}
# Samples per mapped call in SixDof.batch: big groups are split into equal chunks of at most this
# many, so repeated batches reuse a few mapped functions (and their work memory).
BATCH_CHUNK = 256


# ----------------------------------------------------------------------------------------------
# Integration


def _nonrolling_steps(model: VehicleModel, tableau: rk.Tableau, steps: int, t, x, h, rate_frame="nutation",
                      errors: list | None = None, estimate: tuple | None = None):
    """``steps`` steps of ``tableau`` in the rolled variables, from and back to body variables.

    ``rate_frame``: ``nutation`` (frame B as described in ``nonrolling_rhs``) or ``spin`` (the rates
    in frame A too, kept for the benchmark: there they turn at the nutation rate ``(I_x/I) p0``,
    fast on a near-spherical body, and their phase error accumulates). ``errors``: a list each
    step appends ``(e, x, t)`` to, its embedded difference (``rk.embedded_difference``, rolled
    variables) and the state and time it ends at. ``estimate``: ``(acc, burn_end)``, the error
    accumulators before the block and the burnout time; then returns ``(x, t, acc)`` with the
    accumulators after it (``sixdof_error.block_terms``).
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
    terms, field_stages = [], []
    end = tableau.c.index(1.0) if (errors is not None or estimate is not None) else None
    for j in range(steps):
        seen = []

        def f(ts, xs, i, ta=turns_a[j], tb=turns_b[j], span=StepSpan(t, h), seen=seen):
            seen.append((xs, ta[i], tb[i]))
            return nonrolling_rhs(model, ts, xs, ta[i], tb[i], rate_b, span)
        stages = [] if end is not None else None
        x = rk.step(tableau, f, t, x, h, stages)
        if end is not None:
            # The stage at the step's end. Inside the block it is the next step's first (with
            # the next step's rates, the same segment's: breakpoints fall between blocks), and
            # ca.cse merges the two; the block's last step takes its own rates, which a
            # breakpoint at the block's end does not change.
            ta, tb = turns_a[j][end], turns_b[j][end]
            span = StepSpan(t + h, h) if j + 1 < steps else StepSpan(t, h)
            last = nonrolling_rhs(model, t + h, x, ta, tb, rate_b, span)
            e = rk.embedded_difference(tableau, stages, h, last)
            if errors is not None:
                errors.append((e, x, t + h))
            if estimate is not None:
                # frame A's transverse rotation rate at each stage (as nonrolling_rhs forms it)
                rates = [cmul(a, cmul((b[0], -b[1]), (xs[11], xs[12]))) for xs, a, b in seen]
                rates.append(cmul(ta, cmul((tb[0], -tb[1]), (x[11], x[12]))))
                theta = [rk.embedded_difference(tableau, [r[k] for r in rates[:-1]], h, rates[-1][k])
                         for k in (0, 1)]
                terms.append(((e[3], e[4], e[5]), theta, (e[11], e[12]), cmul(ta, (tb[0], -tb[1]))))
                if model.field is not None:  # the stages G's quadrature takes
                    field_stages += [(xs, b) for (xs, _, _), b in zip(seen, tableau.b) if b != 0.0]
        t = t + h
    acc = None
    if estimate is not None:
        acc, burn_end = estimate
        if model.field is None:
            impulse = [model.gravity[i] * t for i in range(3)]
        else:  # G carried on, the steps' own quadrature of the field at their stages
            impulse = [acc[N_ERROR + i] for i in range(3)]
            for xs, b in field_stages:
                g = model.gravity_at(xs[0:3])
                impulse = [impulse[i] + (b * h) * g[i] for i in range(3)]
        acc = block_terms(terms, h, p0, rate_b, burn_end - mid, impulse,
                          [x[6 + i] for i in range(4)], [x[3 + i] for i in range(3)], acc[:N_ERROR])
        acc = acc if model.field is None else ca.vertcat(acc, *impulse)
    # Back to body variables: q = q_a (x) (cos theta/2, sin theta/2, 0, 0), w_b = conj(turn_b) w_B.
    half = 0.5 * p0 * (steps * h)
    ch, sh = ca.cos(half), ca.sin(half)
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    quat = (qw * ch - qx * sh, qw * sh + qx * ch, qy * ch + qz * sh, qz * ch - qy * sh)
    wy, wz = cmul((end_b[0], -end_b[1]), (x[11], x[12]))
    x = ca.vertcat(x[0:6], *quat, x[10], wy, wz)
    return (x, t) if estimate is None else (x, t, acc)


# ----------------------------------------------------------------------------------------------
# Compiled blocks


# method -> (tableau, variables the steps are taken in)
METHOD_SPECS = {"rk4": (rk.RK4, "body"), "dp5_nonrolling": (rk.DP5, "nonrolling")}
FRAMES = ("body", "nonrolling", "spin")


# error accumulators each method's burn carries after [x; t] (``sixdof_error``; rk4: none)
METHOD_ERROR_STATES = {"rk4": 0, "dp5_nonrolling": N_ERROR}


def error_states(estimate: bool, gravity) -> int:
    """Error accumulators a burn carries after ``[x; t]``: ``N_ERROR`` with an estimate, plus
    ``N_FIELD`` in a field of position (``sixdof_error``)."""
    return (N_ERROR + (N_FIELD if hasattr(gravity, "acceleration") else 0)) if estimate else 0


def block_function(vehicle: Vehicle, gravity, steps: int, *, method: str = DEFAULT_METHOD,
                   name: str | None = None, scaled: bool = True) -> ca.Function:
    """``steps`` steps of ``method``: ``([x; t; e], h, params, scales) -> [x; t; e]`` (SX, unrolled).

    ``x`` is the 13-state in body variables at both ends whatever the method; ``t`` [s] the time;
    ``e`` the method's ``METHOD_ERROR_STATES`` error accumulators (``sixdof_error``; none for
    rk4); ``h`` [s] the step, ``params`` in ``PARAM_NAMES`` order, ``scales`` in ``SCALE_NAMES``
    order. ``scaled=False`` bakes the scales in at 1: ``([x; t; e], h, params) -> [x; t; e]``,
    the signature of ``rk4_block_function``. ``gravity``: a uniform field [m/s^2], or a field of
    position (``sixdof_orbit.CentralField``: ``x`` is then inertial, and ``e`` carries
    ``N_FIELD`` more accumulators, ``error_states``).
    """
    tableau, frames = METHOD_SPECS[check_method(method)]
    return custom_block_function(vehicle, gravity, steps, tableau=tableau, frames=frames,
                                 name=name or f"spinopt_{method}_block", scaled=scaled,
                                 estimate=METHOD_ERROR_STATES[method] > 0)


def custom_block_function(vehicle: Vehicle, gravity, steps: int, *, tableau: rk.Tableau, frames: str,
                          name: str, scaled: bool = True, estimate: bool = False) -> ca.Function:
    """``block_function`` for any tableau and choice of variables (``FRAMES``), for experiments.

    ``frames``: ``body`` (the state as it is), ``nonrolling`` (attitude in non-rolling axes, rates
    in nutation axes: ``dp5_nonrolling``'s), ``spin`` (attitude and rates in non-rolling axes).
    ``estimate`` (an embedded pair in rolled frames only): carry ``N_ERROR`` accumulators.
    """
    if frames not in FRAMES:
        raise ValueError(f"frames must be one of {', '.join(FRAMES)}, not {frames!r}")
    if estimate and (frames == "body" or tableau.b_hat is None):
        raise ValueError("an error estimate needs an embedded pair and rolled frames")
    n_err = error_states(estimate, gravity)
    xt = ca.SX.sym("xt", N_STATES + 1 + n_err)
    h = ca.SX.sym("h")
    params = ca.SX.sym("params", N_PARAMS)
    scales = ca.SX.sym("scales", N_SCALES) if scaled else None
    model = VehicleModel(vehicle, gravity, params, scales)
    x, t = xt[:N_STATES], xt[N_STATES]
    acc = []
    if frames == "body":
        for _ in range(steps):
            def f(ts, xs, i, span=StepSpan(t, h)):
                return body_axes_rhs(model, ts, xs, span)
            x = rk.step(tableau, f, t, x, h)
            t = t + h
    elif estimate:
        burn_end = vehicle.burn_time * (1.0 if scales is None else scales[SCALE_INDEX["burn_time"]])
        x, t, acc = _nonrolling_steps(model, tableau, steps, t, x, h, "nutation" if frames == "nonrolling"
                                      else "spin", estimate=(xt[N_STATES + 1:], burn_end))
        acc = [acc]
    else:
        x, t = _nonrolling_steps(model, tableau, steps, t, x, h,
                                 "nutation" if frames == "nonrolling" else "spin")
    # Common-subexpression elimination: the parameter trigonometry, the profile coefficients and
    # the mass properties at shared stage times are computed once per block.
    out = ca.cse(ca.vertcat(x, t, *acc))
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
    """The undisturbed burnout velocity [m/s, reference axes] for the sample's ``scales``, a
    CasADi column (``models.reference.burnout_velocity``: ``x (s_V V0 + s_T s_t / s_m dV) + g s_t
    t_b``, since the speed gained scales as thrust times time over mass and gravity acts over the
    stretched burn)."""
    return ca.vertcat(*burnout_velocity(vehicle, gravity, scales))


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
# The 6-DOF of one vehicle


def _model_key(vehicle: Vehicle, gravity, method: str, field=None) -> str:
    """What a vehicle's compiled 6-DOF depends on (besides spinopt's source and CasADi); a field
    of position (the orbit-aware burn) adds itself, so the uniform-field keys stay as they were."""
    key = f"{vehicle!r} gravity={tuple(gravity)!r} method={method}"
    return key if field is None else f"{key} field={field!r}"


@dataclass
class Batch:
    """Burnout of many samples: ``xf`` (n, 13) body variables [SI], ``sigma`` (n,) [rad], the
    resolution each ran at (``steps``: the uniform step count its schedule refines, ``SixDof.
    schedule``), the SIMD lanes used (1: scalar code), the wall time [s], the estimate of each
    sigma's integration error (``error`` [rad], ``sixdof_error``; rk4 by step doubling, NaN
    when not asked for) and the steps each burn took (``steps_taken``)."""

    xf: np.ndarray
    sigma: np.ndarray
    steps: np.ndarray
    lanes: int
    seconds: float
    error: np.ndarray | None = None
    steps_taken: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class SixDof:
    """The 6-DOF of one vehicle: the compiled blocks, and burn functions built from them.

    Build once per vehicle, gravity, method and backend (``SixDof.build``): the compiled block and
    step come from the cache or are built there, with the block for several samples side by side
    (``lanes``) built from the same graph beside them. ``burn(n_steps)`` is a CasADi Function
    ``(x0, params) -> (xf, sigma_final, sigma_error)`` with the scales at 1 (``n_steps`` the
    resolution, ``schedule``; ``sigma_error`` the estimate of sigma's integration error,
    ``sixdof_error``), ``burn_scaled(n_steps)`` takes ``scales`` too, and ``batch`` runs many
    samples; they hold no global state, so ``burn(n).map(k, "thread", threads)`` runs a batch.
    Frozen: what it computes is fixed when it is built; ``_burns`` only memoises functions derived
    from its fields.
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
    # a field of position in place of ``gravity`` (``sixdof_orbit``: the orbit-aware burn, whose
    # state is inertial and starts from a run-time ignition state); None: the uniform ``gravity``
    gravity_field: object = None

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
              compile=None, gravity_field=None) -> "SixDof":
        """The 6-DOF of ``vehicle`` under ``gravity`` [m/s^2] with ``method`` (``METHODS``).

        ``backend`` (``spinopt.Backend``, default ``Backend()``): native code from the disk cache
        or built now (about a second; a cached library is loaded without building the symbolic
        graph), built in the background while this model runs CasADi's virtual machine, or the
        virtual machine. ``flags``: C compiler flags (default ``-O2`` plus FMA/AVX2 where this CPU
        has them). ``compile`` is the deprecated form of ``backend``. ``gravity_field``: a field
        of position in place of ``gravity`` (``sixdof_orbit.OrbitSixDof.build``).
        """
        backend = resolve(backend, compile, where="SixDof.build")
        check_method(method)
        gravity = tuple(float(g) for g in gravity)
        bs = METHOD_BLOCK_STEPS[method]
        names = (f"spinopt_{method}_block", f"spinopt_{method}_step")
        flags = DEFAULT_FLAGS + simd_flags() if flags is None else tuple(flags)
        key = _model_key(vehicle, gravity, method, gravity_field)
        start = time.perf_counter()
        rhs_field = gravity if gravity_field is None else gravity_field
        graph = {}

        def build():
            graph["block"] = block_function(vehicle, rhs_field, bs, method=method, name=names[0])
            return [graph["block"], block_function(vehicle, rhs_field, 1, method=method, name=names[1])]

        def lanes():  # the lane code from the same graph, built beside the block
            graph["lanes"] = _obtain_lanes(key, method, lambda: graph["block"], backend, wait=False)

        funcs, got = load_or_compile(f"spinopt_sixdof_{method}", key, names, build, backend, flags=flags,
                                     started=lanes)
        sim = cls(vehicle, gravity, None, funcs[names[0]], funcs[names[1]], got.compiled, got.warning,
                  time.perf_counter() - start, method, bs, graph.get("block"), key, backend, got.how,
                  gravity_field=gravity_field)
        if "lanes" in graph and got.compiled and not backend.background:
            sim.lanes()  # built beside the block: a foreground build ends with both
        return sim

    def schedule(self, n_steps: int) -> Schedule:
        """The runs of steps a burn at ``n_steps`` (a multiple of ``BLOCK_STEPS``) takes: the
        uniform step ``t_b / n_steps`` with the profiles' breakpoints as step boundaries
        (``sixdof_schedule.step_schedule``), unscaled time."""
        if n_steps % BLOCK_STEPS:
            raise ValueError(f"n_steps must be a multiple of {BLOCK_STEPS}, got {n_steps}")
        return step_schedule(self.vehicle, int(n_steps), self.block_steps)

    @property
    def error_states(self) -> int:
        """Error accumulators the burn carries after ``[x; t]`` (``METHOD_ERROR_STATES``, plus
        ``N_FIELD`` in a field of position)."""
        return error_states(METHOD_ERROR_STATES[self.method] > 0, self.gravity_field or ())

    def _fold(self, block, n_steps: int, xt, time_scale, *args):
        # one fold of the block per run of equal steps; t carries on from run to run
        for n, h in self.schedule(n_steps).runs:
            xt = block.fold(n // self.block_steps)(xt, time_scale * h, *args)
        return xt

    def _outputs(self, xt, scales, n_steps: int):
        """``(xf, sigma_final, sigma_error)`` of a burn's final ``[x; t; e]`` (one sample; ``scales``
        None for scales at 1): the embedded estimate plus the schedule's ``kink_allowance`` times
        sigma. One call of an SX function: a few MX operations each would cost more than the
        arithmetic (about a microsecond each)."""
        key = ("outputs", scales is None)
        if key not in self._burns:
            x = ca.SX.sym("xt", N_STATES + 1 + self.error_states)
            s = None if scales is None else ca.SX.sym("scales", N_SCALES)
            allowance = ca.SX.sym("kink_allowance")
            xf = x[:N_STATES]
            ref = reference_velocity(self.vehicle, self.gravity, s)
            sigma = sigma_of_velocity(xf[3:6], ref)
            if self.error_states:  # else estimated by step doubling (``batch``)
                end = self.vehicle.burn_time * (1.0 if s is None else s[SCALE_INDEX["burn_time"]])
                error = sigma_error(x[N_STATES + 1:], xf, end, self.gravity) + allowance * sigma
            else:
                error = ca.SX(math.nan)
            inputs = [x, allowance] if s is None else [x, allowance, s]
            self._burns[key] = ca.Function("spinopt_burn_outputs", inputs, [xf, sigma, error])
        allowance = self.schedule(n_steps).kink_allowance
        out = self._burns[key](*([xt, allowance] if scales is None else [xt, allowance, scales]))
        return tuple(out)

    def _integrate(self, n_steps: int, x0, params, scales):
        xt0 = ca.vertcat(x0, ca.DM.zeros(1 + self.error_states))
        return self._fold(self.block, n_steps, xt0, scales[SCALE_INDEX["burn_time"]], params, scales)

    def burn(self, n_steps: int) -> ca.Function:
        """The burn at ``n_steps`` (a multiple of ``BLOCK_STEPS``, ``schedule``), scales at 1:
        ``(x0, params) -> (xf, sigma_final, sigma_error)``, ``sigma_error`` the estimate of
        sigma's integration error [rad] (``sixdof_error``; NaN for rk4)."""
        key = ("burn", n_steps)
        if key not in self._burns:
            x0 = ca.MX.sym("x0", N_STATES)
            params = ca.MX.sym("params", N_PARAMS)
            xt = self._integrate(n_steps, x0, params, ca.DM(NOMINAL_SCALES))
            self._burns[key] = ca.Function("spinopt_burn", [x0, params], list(self._outputs(xt, None, n_steps)),
                                           ["x0", "params"], ["xf", "sigma_final", "sigma_error"])
        return self._burns[key]

    def burn_scaled(self, n_steps: int) -> ca.Function:
        """``(x0, params, scales) -> (xf, sigma_final, sigma_error)``; steps ``s_t h``."""
        key = ("scaled", n_steps)
        if key not in self._burns:
            x0 = ca.MX.sym("x0", N_STATES)
            params = ca.MX.sym("params", N_PARAMS)
            scales = ca.MX.sym("scales", N_SCALES)
            xt = self._integrate(n_steps, x0, params, scales)
            self._burns[key] = ca.Function(
                "spinopt_burn_scaled", [x0, params, scales], list(self._outputs(xt, scales, n_steps)),
                ["x0", "params", "scales"], ["xf", "sigma_final", "sigma_error"])
        return self._burns[key]

    def sample_burn(self, n_steps: int) -> ca.Function:
        """``(params, scales) -> (xf, sigma_final, sigma_error)`` from the sample's initial state."""
        key = ("sample", n_steps)
        if key not in self._burns:
            params = ca.MX.sym("params", N_PARAMS)
            scales = ca.MX.sym("scales", N_SCALES)
            xt = self._integrate(n_steps, initial_state(self.vehicle, params, scales), params, scales)
            self._burns[key] = ca.Function(
                "spinopt_sample_burn", [params, scales], list(self._outputs(xt, scales, n_steps)),
                ["params", "scales"], ["xf", "sigma_final", "sigma_error"])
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
                    return self.block_sx or block_function(
                        self.vehicle, self.gravity if self.gravity_field is None else self.gravity_field,
                        self.block_steps, method=self.method)

                lanes, name, got = _obtain_lanes(self.key, self.method, block, self.backend)
                if got.warning:
                    self._burns.setdefault("notes", []).append(got.warning)
                if got.compiled:
                    self._burns["lanes"] = (lanes, ca.external(name, str(got.library)))
        return self._burns["lanes"][0]

    def lane_burn(self, n_steps: int) -> ca.Function:
        """``(params (9, L), scales (7, L)) -> (xf (13, L), sigma_final (1, L), sigma_error (1, L))``,
        ``L = lanes()``: L samples, one a column, integrated side by side in SIMD registers."""
        key = ("lane", n_steps)
        if key not in self._burns:
            lanes = self.lanes()
            if lanes == 1:
                raise ValueError("no lane code on this machine (no compiler, or the virtual machine)")
            self.schedule(n_steps)  # checks n_steps
            block = self._burns["lanes"][1]
            params = ca.MX.sym("params", N_PARAMS, lanes)
            scales = ca.MX.sym("scales", N_SCALES, lanes)
            ps, ss = ca.SX.sym("params", N_PARAMS), ca.SX.sym("scales", N_SCALES)
            init = ca.Function("spinopt_initial_state", [ps, ss], [initial_state(self.vehicle, ps, ss)])
            xt0 = ca.vertcat(init.map(lanes)(params, scales), ca.DM.zeros(1 + self.error_states, lanes))
            xt = self._fold(block, n_steps, interleave(xt0), interleave(scales[SCALE_INDEX["burn_time"], :]),
                            interleave(params), interleave(scales))
            xt = deinterleave(xt, lanes)
            outs = [self._outputs(xt[:, k], scales[:, k], n_steps) for k in range(lanes)]
            self._burns[key] = ca.Function(
                "spinopt_lane_burn", [params, scales], [ca.horzcat(*[o[i] for o in outs]) for i in range(3)],
                ["params", "scales"], ["xf", "sigma_final", "sigma_error"])
        return self._burns[key]

    def steps(self, params, scales=None, steps_per_revolution: int | None = None) -> np.ndarray:
        """Step counts of this method for rows of ``params`` and ``scales`` (``steps_for_burn``)."""
        return steps_for_burn(self.vehicle, params, scales, method=self.method,
                              steps_per_revolution=steps_per_revolution)

    def batch(self, params, scales=None, *, threads: int | None = None,
              steps_per_revolution: int | None = None, n_steps: int | None = None,
              lanes: bool = True, bucket: bool = True, error: bool = True) -> Batch:
        """Burn every row of ``params`` (n, 9) with the matching row of ``scales`` (n, 7).

        Each sample gets ``steps_for_burn`` steps rounded up to one of a few counts (at most 1/16
        more); each count is one ``Function.map(k, "thread", threads)`` call per ``BATCH_CHUNK``
        (``threads`` default: the backend's)
        samples, over ``lane_burn`` (``lanes()`` samples side by side; a short last group is padded
        by repeating a sample) or, with ``lanes=False`` or without lane code, ``sample_burn``.
        ``n_steps`` forces one count for all; ``bucket=False`` runs each sample at exactly its own
        count (as ``simulate`` would), in as many calls as there are distinct counts. ``error``:
        for rk4, estimate each sigma's error by step doubling (a second batch at half the
        resolution); dp5_nonrolling always carries its embedded estimate.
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
        xf, sigma, err = self._run(p, s, steps, threads, width)
        if not self.error_states:
            err = np.full(len(p), np.nan)
            if error:  # step doubling: the same burns at half the resolution, RK4's 4th order
                coarse = np.array([_round_steps(n / 2, BLOCK_STEPS) for n in steps])
                ratio = (np.array([self.schedule(int(n)).steps for n in steps]) /
                         np.array([self.schedule(int(n)).steps for n in coarse]))
                err = np.abs(sigma - self._run(p, s, coarse, threads, width)[1]) / (ratio**4 - 1.0)
        taken = np.array([self.schedule(int(n)).steps for n in steps])
        return Batch(xf, sigma, steps, width, time.perf_counter() - start, err, taken)

    def _run(self, p, s, steps, threads, width):
        xf = np.empty((len(p), N_STATES))
        sigma, err = np.empty(len(p)), np.empty(len(p))
        for n in np.unique(steps):
            group = np.flatnonzero(steps == n)
            for rows in np.array_split(group, -(-len(group) // BATCH_CHUNK)):
                padded = np.concatenate([rows, np.full(-len(rows) % width, rows[-1])])
                out_x, out_s, out_e = self._mapped(int(n), len(padded) // width, threads, width)(
                    p[padded].T, s[padded].T)
                xf[rows] = np.array(out_x).T[:len(rows)]
                sigma[rows] = np.array(out_s).ravel()[:len(rows)]
                err[rows] = np.array(out_e).ravel()[:len(rows)]
        return xf, sigma, err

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

    def record(self, params, n_steps: int, scales=None, *, every: int = 1,
               with_error: bool = False, progress=None) -> tuple:
        """Time [s] and states (13, k) of the burn at ``n_steps`` (``schedule``), recorded every
        ``every`` steps of each run and at every run's end; ``with_error``: also the estimate of
        sigma's integration error at burnout [rad] (NaN for rk4, ``sixdof_error``);
        ``progress(done, total)`` in steps after each call of the recorder.

        Steps one at a time: for ``dp5_nonrolling`` the nutation axes then roll at the rate of each
        step's middle rather than the block's, so the burnout differs from ``burn``'s at the
        method's truncation error (measured 1e-11 relative in sigma on the Scout-like stage, 1e-8 on
        the spherical motor), not at rounding as for ``rk4``.
        """
        every = check_whole_number(every, "every", 1)
        scales = ca.DM(NOMINAL_SCALES if scales is None else scales)
        x0 = np.array(initial_state(self.vehicle, ca.DM(params), scales)).ravel()
        time_scale = float(scales[SCALE_INDEX["burn_time"]])
        xt = self._record_from(x0, params, n_steps, scales, every, progress)
        return self._finish_record(xt, params, n_steps, scales, time_scale, with_error)

    def _record_from(self, x0, params, n_steps: int, scales, every: int, progress=None) -> np.ndarray:
        """``[x; t; e]`` (columns) of ``record`` from the state ``x0``, every ``every`` steps."""
        time_scale = float(scales[SCALE_INDEX["burn_time"]])
        # In calls of at most RECORD_CHUNK recorded points, each starting where the last ended
        # (the same operations in the same order): a mapaccum's work memory grows with its length,
        # and one call over a 1.4e7-step recording took more than 6 GB.
        x = np.concatenate([x0, np.zeros(1 + self.error_states)])
        parts = [x[:, None]]
        runs = self.schedule(n_steps).runs
        total, finished = sum(n for n, _ in runs), 0
        for n, h in runs:
            count, rest = divmod(n, every)
            for size, number in ((every, count), (rest, 1)):
                if not (size and number):
                    continue
                step = self.step if size == 1 else self.step.fold(size)
                for done in range(0, number, RECORD_CHUNK):
                    k = min(RECORD_CHUNK, number - done)
                    xt = np.array(self._recorder(step, size, k)(x, time_scale * h, ca.DM(params), scales))
                    parts.append(xt)
                    x = xt[:, -1]
                    finished += k * size
                    if progress is not None:
                        progress(finished, total)
        return np.hstack(parts)

    def _finish_record(self, xt, params, n_steps, scales, time_scale, with_error):
        if not with_error:
            return xt[N_STATES], xt[:N_STATES]
        error = math.nan
        if self.error_states:
            xf = xt[:, -1]
            sigma = float(self._outputs(ca.DM(xf), ca.DM(scales), n_steps)[1])
            error = float(sigma_error(ca.DM(xf[N_STATES + 1:]), ca.DM(xf[:N_STATES]),
                                      time_scale * self.vehicle.burn_time, self.gravity))
            error += self.schedule(n_steps).kink_allowance * abs(sigma)
        return xt[N_STATES], xt[:N_STATES], error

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


def _obtain_lanes(key: str, method: str, block, backend: Backend, *, wait: bool | None = None):
    """``obtain_lanes`` of the 6-DOF block of ``method``."""
    return obtain_lanes(f"spinopt_{method}", key, block, backend, wait=wait)


def obtain_lanes(stem: str, key: str, block, backend: Backend, *, wait: bool | None = None):
    """(lanes, function name, native.Native) of the lane block of ``block()`` (an SX block) for
    this machine's SIMD width, through the cache (one path for every lane build)."""
    lanes, flags = simd_lanes()
    name = f"{stem}_lanes{lanes}"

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
