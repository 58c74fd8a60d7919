"""The compiled blocks of the 6-DOF: a few steps of an integration method, unrolled as SX.

A burn of any length is a CasADi ``fold`` over a block per run of equal steps (``models.sixdof``);
the same graph, generated for several samples side by side, is the lane block (``models.lanes``,
``obtain_lanes``). Two methods (``METHODS``, module notes of ``models.sixdof``): ``rk4`` steps the
body-axes state; ``dp5_nonrolling`` steps the attitude in non-rolling axes and the transverse
rates in nutation axes, both exact changes of variables undone at the end of each block, and
carries the embedded estimate of sigma's integration error (``sixdof_error``). A block takes its
field as the equations do (``sixdof_fields``): three numbers for a uniform field, the field itself
for a field of position.
"""

from __future__ import annotations

import casadi as ca

from ..backend import Backend
from ..native import DEFAULT_FLAGS, entry_for, obtain, simd_lanes
from . import runge_kutta as rk
from .lanes import lanes_source
from .sixdof_equations import (
    N_PARAMS, N_SCALES, N_STATES, SCALE_INDEX, StepSpan, VehicleModel, body_axes_rhs, cmul, nonrolling_rhs,
    reciprocal,
)
from .sixdof_error import N_ERROR, N_FIELD, block_terms
from .sixdof_fields import as_field, equation_gravity
from .sixdof_schedule import DEFAULT_METHOD, check_method
from ..vehicle import Vehicle

# Steps unrolled in one compiled block; a burn folds it n / block_steps times. Blocks of 4, 8
# and 16 DP5 steps ran equally fast (within 2 %, measured), and 4 compile in about a second
# where 16 take about 7.
METHOD_BLOCK_STEPS = {"rk4": 16, "dp5_nonrolling": 4}
# Samples per mapped call of a batch: big groups are split into equal chunks of at most this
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
    ``N_FIELD`` in a field of position (``sixdof_error``); ``gravity`` a field or three numbers."""
    return (N_ERROR + (0 if as_field(gravity).uniform else N_FIELD)) if estimate else 0


def block_function(vehicle: Vehicle, gravity, steps: int, *, method: str = DEFAULT_METHOD,
                   name: str | None = None, scaled: bool = True) -> ca.Function:
    """``steps`` steps of ``method``: ``([x; t; e], h, params, scales) -> [x; t; e]`` (SX, unrolled).

    ``x`` is the 13-state in body variables at both ends whatever the method; ``t`` [s] the time;
    ``e`` the method's ``METHOD_ERROR_STATES`` error accumulators (``sixdof_error``; none for
    rk4); ``h`` [s] the step, ``params`` in ``PARAM_NAMES`` order, ``scales`` in ``SCALE_NAMES``
    order. ``scaled=False`` bakes the scales in at 1: ``([x; t; e], h, params) -> [x; t; e]``,
    the signature of ``rk4_block_function``. ``gravity``: a field (``sixdof_fields``) or three
    numbers [m/s^2] (a ``UniformField``); in a field of position ``x`` is inertial, and ``e``
    carries ``N_FIELD`` more accumulators (``error_states``).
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
    model = VehicleModel(vehicle, equation_gravity(gravity), params, scales)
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
