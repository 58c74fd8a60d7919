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

The field and the start (``sixdof_fields``): one ``SixDof`` flies every burn, built for a field
(a uniform one, which may be none, or a body's inverse square with or without J2) and started
either from the origin along +x (a uniform field; sigma from the closed-form undisturbed
velocity) or from an ignition state given at run time with each sample (sigma from the
integrated undisturbed burn, ``sixdof_reference``). The ignition is one more per-sample input of
the same burn functions and run loops; the compiled blocks do not depend on it
(``sixdof_blocks``), and in a uniform field they are the same blocks whichever start.

CVODES (``cvodes_integrator``) is the adaptive cross-check.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from ..backend import Backend, resolve
from ..native import DEFAULT_FLAGS, load_or_compile, simd_flags
from ..options import (  # noqa: F401  (re-exported: the 6-DOF's option sets)
    DEFAULT_STEPS_PER_REVOLUTION, INTEGRATORS, SIXDOF_METHOD, SIXDOF_METHODS, STEPS_PER_REVOLUTION,
    TRANSVERSE_STEP_FACTOR,
)
from .lanes import deinterleave, interleave
from .sixdof_batch import (  # noqa: F401  (re-exported: the run loops' results and bounds)
    MAX_RECORDED_STEPS, NEEDS_IGNITION, RECORD_CHUNK, Batch, BurnLoops,
)
from .sixdof_blocks import (  # noqa: F401  (re-exported: the blocks are part of this module's interface)
    BATCH_CHUNK, FRAMES, METHOD_BLOCK_STEPS, METHOD_ERROR_STATES, METHOD_SPECS, block_function,
    custom_block_function, error_states, obtain_lanes, rk4_block_function,
)
from .sixdof_schedule import (  # noqa: F401  (re-exported: the step rule is part of this module's interface)
    BLOCK_STEPS, DEFAULT_METHOD, METHODS, MIN_STEPS, Schedule, _as_rows, _bucket, _floor, _round_steps,
    boundary_times, check_method, spin_bound, step_schedule, steps_for, steps_for_burn, transverse_rate_bound,
)
from .sixdof_error import N_ERROR, sigma_error
from .sixdof_equations import (  # noqa: F401  (the scale tables and cross-checks are part of this module's interface)
    N_PARAMS, N_SCALES, N_STATES, NOMINAL_SCALES, SCALE_INDEX, SCALE_NAMES, STATE_NAMES, STATE_UNITS,
    StepSpan, VehicleModel, body_axes_rhs, cmul, cvodes_integrator, nonrolling_rhs, reciprocal,
    rhs_expression, rhs_function,
)
from .sixdof_fields import (  # noqa: F401  (re-exported: the fields and the start states)
    IGNITION_NAMES, N_IGNITION, N_ORBIT_INPUTS, ORBIT_INPUTS, CentralField, UniformField, as_field,
    initial_state, orbit_initial_state,
)
from .sixdof_reference import (  # noqa: F401  (re-exported: sigma's reference)
    UndisturbedBurn, reference_velocity, sigma_of_velocity, undisturbed_burn,
)
from ..vehicle import Vehicle


# The most steps one burn may take (about 8 s of dp5_nonrolling, 3 s of rk4): beyond it a run is
# refused with the numbers, rather than exhausting time or memory.
MAX_STEPS = 20_000_000


def _model_key(vehicle: Vehicle, field, method: str) -> str:
    """What a vehicle's compiled 6-DOF depends on (besides spinopt's source and CasADi); a field
    of position adds itself (the uniform fields' keys are those of the uniform-gravity burn)."""
    if field.uniform:
        return f"{vehicle!r} gravity={field.gravity!r} method={method}"
    return f"{vehicle!r} gravity={(0.0, 0.0, 0.0)!r} method={method} field={field!r}"


@dataclass(frozen=True, eq=False)
class SixDof(BurnLoops):
    """The 6-DOF of one vehicle in one field: the compiled blocks, and burn functions built from them.

    Build once per vehicle, field, method and backend (``SixDof.build``): the compiled block and
    step come from the cache or are built there, with the block for several samples side by side
    (``lanes``) built from the same graph beside them. ``sample_burn(n_steps)`` is a CasADi
    Function ``(params, scales) -> (xf, sigma_final, sigma_error)`` (``n_steps`` the resolution,
    ``schedule``; ``sigma_error`` the estimate of sigma's integration error, ``sixdof_error``);
    with ``ignition=True`` it takes the sample's ``ORBIT_INPUTS`` too; ``batch`` runs many
    samples from either start. In a uniform field ``burn`` and ``burn_scaled`` take a start state
    ``x0`` (sigma from the closed-form undisturbed velocity). They hold no global state, so
    ``burn(n).map(k, "thread", threads)`` runs a batch. Frozen: what it computes is fixed when it
    is built; ``_burns`` only memoises functions derived from its fields.
    """

    vehicle: Vehicle
    field: UniformField | CentralField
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

    @property
    def gravity(self) -> tuple[float, float, float] | None:
        """The uniform field's gravity [m/s^2] (None in a field of position)."""
        return self.field.gravity if self.field.uniform else None

    def right_hand_side(self) -> ca.Function:
        """``xdot = f(t, x, params)`` of this vehicle (``rhs_function``), built on first use."""
        if "rhs" not in self._burns:
            self._burns["rhs"] = rhs_function(self.vehicle, self.field.equations())
        return self._burns["rhs"]

    @property
    def warnings(self) -> list[str]:
        """What the user should know about how this model runs (the build's, then the lanes')."""
        return [w for w in (self.warning, *self._burns.get("notes", ())) if w]

    @classmethod
    def build(cls, vehicle: Vehicle, gravity=(0.0, 0.0, 0.0), *, method: str = DEFAULT_METHOD,
              flags: tuple[str, ...] | None = None, backend: Backend | None = None,
              compile=None) -> "SixDof":
        """The 6-DOF of ``vehicle`` in ``gravity`` with ``method`` (``METHODS``).

        ``gravity``: a field (``sixdof_fields``: ``UniformField``, ``CentralField``) or three
        numbers [m/s^2] (a ``UniformField``). ``backend`` (``spinopt.Backend``, default
        ``Backend()``): native code from the disk cache or built now (about a second; a cached
        library is loaded without building the symbolic graph), built in the background while
        this model runs CasADi's virtual machine, or the virtual machine. ``flags``: C compiler
        flags (default ``-O2`` plus FMA/AVX2 where this CPU has them). ``compile`` is the
        deprecated form of ``backend``.
        """
        backend = resolve(backend, compile, where="SixDof.build")
        check_method(method)
        fld = as_field(gravity)
        bs = METHOD_BLOCK_STEPS[method]
        names = (f"spinopt_{method}_block", f"spinopt_{method}_step")
        flags = DEFAULT_FLAGS + simd_flags() if flags is None else tuple(flags)
        key = _model_key(vehicle, fld, method)
        start = time.perf_counter()
        graph = {}

        def build():
            graph["block"] = block_function(vehicle, fld, bs, method=method, name=names[0])
            return [graph["block"], block_function(vehicle, fld, 1, method=method, name=names[1])]

        def lanes():  # the lane code from the same graph, built beside the block
            graph["lanes"] = _obtain_lanes(key, method, lambda: graph["block"], backend, wait=False)

        funcs, got = load_or_compile(f"spinopt_sixdof_{method}", key, names, build, backend, flags=flags,
                                     started=lanes)
        sim = cls(vehicle, fld, funcs[names[0]], funcs[names[1]], got.compiled, got.warning,
                  time.perf_counter() - start, method, bs, graph.get("block"), key, backend, got.how)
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
        return error_states(METHOD_ERROR_STATES[self.method] > 0, self.field)

    def start(self, params, scales=None, ignition=None):
        """x(0): ``initial_state`` without an ignition (a uniform field only), else
        ``orbit_initial_state`` from it (``IGNITION_NAMES``)."""
        if ignition is None:
            if not self.field.uniform:
                raise ValueError(NEEDS_IGNITION)
            return initial_state(self.vehicle, params, scales)
        return orbit_initial_state(params, scales, ignition)

    # -- sigma's reference ----------------------------------------------------------------------

    def undisturbed(self) -> UndisturbedBurn:
        """The undisturbed burn of this vehicle and field from an ignition (``undisturbed_burn``)."""
        return undisturbed_burn(self.vehicle, self.field, self.backend)

    def reference(self, scales, ignition, *, threads: int | None = None) -> np.ndarray:
        """``UndisturbedBurn.burnout``."""
        return self.undisturbed().burnout(scales, ignition, threads=threads)

    def orbit_inputs(self, scales, ignition, *, threads: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(orbit (n, 13), reference (n, 6))``: each row's ``ORBIT_INPUTS`` with its undisturbed
        burnout velocity, and that undisturbed state."""
        ref = self.reference(scales, ignition, threads=threads)
        g = np.broadcast_to(np.atleast_2d(np.asarray(ignition, dtype=float)), (len(ref), N_IGNITION))
        return np.hstack([g, ref[:, 3:6]]), ref

    # -- the burn functions ---------------------------------------------------------------------

    def _fold(self, block, n_steps: int, xt, time_scale, *args):
        # one fold of the block per run of equal steps; t carries on from run to run
        for n, h in self.schedule(n_steps).runs:
            xt = block.fold(n // self.block_steps)(xt, time_scale * h, *args)
        return xt

    def _outputs(self, xt, scales, n_steps: int, orbit=None):
        """``(xf, sigma_final, sigma_error)`` of a burn's final ``[x; t; e]`` (one sample; ``scales``
        None for scales at 1; ``orbit`` its ``ORBIT_INPUTS`` when it started from an ignition,
        sigma then from the undisturbed velocity there, else from the closed form): the
        embedded estimate plus the schedule's ``kink_allowance`` times sigma. One call of an SX
        function: a few MX operations each would cost more than the arithmetic (about a
        microsecond each)."""
        key = ("outputs", scales is None, orbit is None)
        if key not in self._burns:
            if orbit is None and not self.field.uniform:
                raise ValueError(NEEDS_IGNITION)
            x = ca.SX.sym("xt", N_STATES + 1 + self.error_states)
            s = None if scales is None else ca.SX.sym("scales", N_SCALES)
            o = None if orbit is None else ca.SX.sym("orbit", N_ORBIT_INPUTS)
            allowance = ca.SX.sym("kink_allowance")
            xf = x[:N_STATES]
            ref = reference_velocity(self.vehicle, self.gravity, s) if o is None else o[N_IGNITION:]
            sigma = sigma_of_velocity(xf[3:6], ref)
            if self.error_states:  # else estimated by step doubling (``batch``)
                acc = x[N_STATES + 1:]
                end = self.vehicle.burn_time * (1.0 if s is None else s[SCALE_INDEX["burn_time"]])
                if self.field.uniform:
                    error = sigma_error(acc, xf, end, self.gravity) + allowance * sigma
                else:  # the velocity the field gave carried as G (``sixdof_error``)
                    error = sigma_error(acc[:N_ERROR], xf, end, (0.0, 0.0, 0.0), acc[N_ERROR:]) + allowance * sigma
            else:
                error = ca.SX(math.nan)
            inputs = [x, allowance] + ([] if s is None else [s]) + ([] if o is None else [o])
            self._burns[key] = ca.Function("spinopt_burn_outputs", inputs, [xf, sigma, error])
        allowance = self.schedule(n_steps).kink_allowance
        args = [xt, allowance] + ([] if scales is None else [scales]) + ([] if orbit is None else [orbit])
        return tuple(self._burns[key](*args))

    def _integrate(self, n_steps: int, x0, params, scales):
        xt0 = ca.vertcat(x0, ca.DM.zeros(1 + self.error_states))
        return self._fold(self.block, n_steps, xt0, scales[SCALE_INDEX["burn_time"]], params, scales)

    def burn(self, n_steps: int) -> ca.Function:
        """The burn at ``n_steps`` (a multiple of ``BLOCK_STEPS``, ``schedule``) in a uniform field,
        scales at 1: ``(x0, params) -> (xf, sigma_final, sigma_error)``, ``sigma_error`` the
        estimate of sigma's integration error [rad] (``sixdof_error``; NaN for rk4)."""
        key = ("burn", n_steps)
        if key not in self._burns:
            x0 = ca.MX.sym("x0", N_STATES)
            params = ca.MX.sym("params", N_PARAMS)
            xt = self._integrate(n_steps, x0, params, ca.DM(NOMINAL_SCALES))
            self._burns[key] = ca.Function("spinopt_burn", [x0, params], list(self._outputs(xt, None, n_steps)),
                                           ["x0", "params"], ["xf", "sigma_final", "sigma_error"])
        return self._burns[key]

    def burn_scaled(self, n_steps: int) -> ca.Function:
        """``(x0, params, scales) -> (xf, sigma_final, sigma_error)`` in a uniform field; steps ``s_t h``."""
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

    def sample_burn(self, n_steps: int, ignition: bool = False) -> ca.Function:
        """``(params, scales) -> (xf, sigma_final, sigma_error)`` from the sample's initial state;
        ``ignition``: ``(params, scales, orbit)``, from the sample's ignition (``orbit``,
        ``ORBIT_INPUTS``)."""
        key = ("sample", n_steps, ignition)
        if key not in self._burns:
            params = ca.MX.sym("params", N_PARAMS)
            scales = ca.MX.sym("scales", N_SCALES)
            orbit = ca.MX.sym("orbit", N_ORBIT_INPUTS) if ignition else None
            x0 = self.start(params, scales, None if orbit is None else orbit[:N_IGNITION])
            xt = self._integrate(n_steps, x0, params, scales)
            inputs = [params, scales] + ([orbit] if ignition else [])
            self._burns[key] = ca.Function(
                "spinopt_orbit_burn" if ignition else "spinopt_sample_burn", inputs,
                list(self._outputs(xt, scales, n_steps, orbit)),
                ["params", "scales", "orbit"][:len(inputs)], ["xf", "sigma_final", "sigma_error"])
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
                    return self.block_sx or block_function(self.vehicle, self.field, self.block_steps,
                                                           method=self.method)

                lanes, name, got = _obtain_lanes(self.key, self.method, block, self.backend)
                if got.warning:
                    self._burns.setdefault("notes", []).append(got.warning)
                if got.compiled:
                    self._burns["lanes"] = (lanes, ca.external(name, str(got.library)))
        return self._burns["lanes"][0]

    def lane_burn(self, n_steps: int, ignition: bool = False) -> ca.Function:
        """``sample_burn`` for ``L = lanes()`` samples, one a column, integrated side by side in
        SIMD registers: ``(params (9, L), scales (7, L)[, orbit (13, L)]) -> (xf (13, L),
        sigma_final (1, L), sigma_error (1, L))``."""
        key = ("lane", n_steps, ignition)
        if key not in self._burns:
            lanes = self.lanes()
            if lanes == 1:
                raise ValueError("no lane code on this machine (no compiler, or the virtual machine)")
            self.schedule(n_steps)  # checks n_steps
            block = self._burns["lanes"][1]
            params = ca.MX.sym("params", N_PARAMS, lanes)
            scales = ca.MX.sym("scales", N_SCALES, lanes)
            ps, ss = ca.SX.sym("params", N_PARAMS), ca.SX.sym("scales", N_SCALES)
            inputs, symbols = [params, scales], [ps, ss]
            if ignition:
                inputs.append(ca.MX.sym("orbit", N_ORBIT_INPUTS, lanes))
                symbols.append(ca.SX.sym("o", N_ORBIT_INPUTS))
            init = ca.Function("spinopt_initial_state", symbols,
                               [self.start(ps, ss, symbols[2][:N_IGNITION] if ignition else None)])
            xt0 = ca.vertcat(init.map(lanes)(*inputs), ca.DM.zeros(1 + self.error_states, lanes))
            xt = self._fold(block, n_steps, interleave(xt0), interleave(scales[SCALE_INDEX["burn_time"], :]),
                            interleave(params), interleave(scales))
            xt = deinterleave(xt, lanes)
            outs = [self._outputs(xt[:, k], scales[:, k], n_steps, inputs[2][:, k] if ignition else None)
                    for k in range(lanes)]
            self._burns[key] = ca.Function(
                "spinopt_lane_burn", inputs, [ca.horzcat(*[o[i] for o in outs]) for i in range(3)],
                ["params", "scales", "orbit"][:len(inputs)], ["xf", "sigma_final", "sigma_error"])
        return self._burns[key]

    def sigma_final(self, params, n_steps: int, scales=None, ignition=None) -> float:
        """sigma at burnout [rad] of one burn at ``n_steps`` (from ``ignition`` when given)."""
        if ignition is not None:
            return float(self.batch(np.asarray(params, dtype=float)[None], scales, ignition=ignition,
                                    n_steps=n_steps, lanes=False, error=False).sigma[0])
        if scales is None:
            x0 = self.start(ca.DM(params))
            return float(self.burn(n_steps)(x0, ca.DM(params))[1])
        x0 = self.start(ca.DM(params), ca.DM(scales))
        return float(self.burn_scaled(n_steps)(x0, ca.DM(params), ca.DM(scales))[1])


def _obtain_lanes(key: str, method: str, block, backend: Backend, *, wait: bool | None = None):
    """``obtain_lanes`` of the 6-DOF block of ``method``."""
    return obtain_lanes(f"spinopt_{method}", key, block, backend, wait=wait)


def sixdof_model(vehicle: Vehicle, gravity=(0.0, 0.0, 0.0), backend: Backend | None = None,
                 method: str = DEFAULT_METHOD) -> SixDof:
    """The 6-DOF of a vehicle in ``gravity`` (a field, ``sixdof_fields``, or three numbers
    [m/s^2]), built once per process for each field, method and backend (a compile= value in
    place of ``backend`` is the deprecated form)."""
    if backend is not None and not isinstance(backend, Backend):
        backend = resolve(None, backend, where="sixdof_model")
    return _model(vehicle, as_field(gravity), resolve(backend, where="sixdof_model"), method)


# Keyed by content (vehicles, fields and backends are frozen and hashable) and bounded (16: the
# flat and the orbit burns shared one cache of 8 each before they were one). Sharing is safe: a
# SixDof is frozen, and its memo holds only functions derived from its fields, so no caller can
# change what another computes.
@lru_cache(maxsize=16)
def _model(vehicle: Vehicle, field, backend: Backend, method: str) -> SixDof:
    return SixDof.build(vehicle, field, method=method, backend=backend)
