"""The exported 6-DOF: its right-hand side and its fixed-step burn, one path for every field.

The burn is the 6-DOF's own (``models.sixdof``) in the problem's field (``models.sixdof_fields``):
a uniform field without a ``trajectory`` section, the body's inverse square (plus J2 with
``j2: true``) with one. Both are fixed-step RK4 on the profiles' breakpoints, the SX block folded
once per run of equal steps (a C loop). What the field changes is where the state lives and what
sigma is measured from (``models.sixdof_reference``): in a uniform field the state is in reference
axes from the origin and sigma is measured from the closed-form undisturbed velocity; in a
field of position the state is inertial and the burn integrates the undisturbed burn itself from
``x0`` (the point-mass burn along the ignition body x, Dormand-Prince 5 at
``REFERENCE_RESOLUTION`` steps on the breakpoints: the one ``spinopt simulate`` measures sigma
from) and returns it as ``undisturbed``; its helpers then build ``x0`` from the file's ignition
(``orbit_exportables.ignition_exportable``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import casadi as ca
import numpy as np

from ..models.orbit import BURNOUT_STATE_NAMES
from ..models.sixdof_blocks import block_function
from ..models.sixdof_equations import N_PARAMS, N_STATES, STATE_NAMES, rhs_function
from ..models.sixdof_fields import N_IGNITION, as_field, field_of, ignition_row, initial_state, orbit_initial_state
from ..models.sixdof_reference import (
    REFERENCE_BLOCK_STEPS, REFERENCE_RESOLUTION, reference_block_function, reference_velocity, sigma_of_velocity,
    thrust_direction,
)
from ..models.sixdof_schedule import BLOCK_STEPS, boundary_times, step_schedule, steps_for
from ..options import DEFAULT_STEPS_PER_REVOLUTION
from ..problem import Problem
from ..units import RPM
from ..vehicle import NOMINAL_SCALES
from .orbit_exportables import FRAME, IGNITION_PORT, ignition_exportable
from .ports import (
    STATE_RATE_UNITS, Exportable, Port, dense_function, params_port, perturbed_state, random_params, state_port,
)

ACCURACY_TARGET = ("sigma_final within 1e-4 relative of a tight adaptive (CVODES) solution, "
                   f"at {DEFAULT_STEPS_PER_REVOLUTION} RK4 steps per revolution of the fastest "
                   "rotation (tests/test_sixdof.py)")
_INTEGRATION_ERROR = ("not estimated in the exported burn (RK4 has no embedded pair); "
                      "spinopt simulate --method rk4 estimates it by step doubling")


def _field(problem: Problem):
    """The exported 6-DOF's field: the body's with a trajectory, else the uniform gravity."""
    return as_field(problem.gravity) if problem.trajectory is None else field_of(problem.trajectory)


def rhs_exportable(problem: Problem, prefix: str) -> Exportable:
    vehicle, traj = problem.vehicle, problem.trajectory
    base = rhs_function(vehicle, _field(problem).equations())
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", N_STATES), ca.SX.sym("params", N_PARAMS)
    f = dense_function(prefix + "rhs", [t, x, p], [base(t, x, p)], ["t", "x", "params"], ["xdot"])
    spin = max(problem.spin_rate, 1.0)
    row = None if traj is None else ignition_row(traj)

    def sample(rng):
        params = random_params(rng, 2 * spin)
        if row is None:
            x0 = perturbed_state(rng, np.array(initial_state(vehicle, ca.DM(params))).ravel(), 1e3)
        else:
            x0 = perturbed_state(rng, np.array(orbit_initial_state(ca.DM(params), None, ca.DM(row))).ravel(), 1e4)
        return [np.array([rng.uniform(0, vehicle.burn_time)]), x0, params]

    if traj is None:
        what, extra = ("6-DOF right-hand side xdot = f(t, x, params) (docs/models.md, the 6-DOF), vehicle "
                       "tables baked in"), {}
    else:
        what = (f"orbit-aware 6-DOF right-hand side xdot = f(t, x, params) in the field of {traj.body} "
                f"({'inverse square plus J2' if traj.j2 else 'inverse square'}; docs/injection.md), "
                "the vehicle tables baked in")
        extra = {"frame": FRAME}
    frame = "" if traj is None else ", inertial"
    return Exportable(
        "rhs", f,
        [Port("t", (1, 1), "s", None, "time since ignition"),
         state_port("x", f"6-DOF state{frame} (STATE_NAMES order)"), params_port()],
        [Port("xdot", (N_STATES, 1), STATE_RATE_UNITS, STATE_NAMES, "time derivative of the state")],
        what, sample, extra=extra)


def burn_steps(problem: Problem, spin_rate: float | None = None,
               steps_per_revolution: int = DEFAULT_STEPS_PER_REVOLUTION) -> int:
    """RK4 steps of the exported burn: ``steps_for`` at ``spin_rate`` (default the problem's)."""
    p0 = problem.spin_rate if spin_rate is None else spin_rate
    q0 = problem.disturbances.initial_pitch_rate.value
    return steps_for(problem.vehicle, p0, q0, steps_per_revolution, method="rk4")


def burn_validity(problem: Problem, n_steps: int,
                  steps_per_revolution: int = DEFAULT_STEPS_PER_REVOLUTION) -> dict:
    """The spin rates [rad/s] at which ``n_steps`` steps keep ``steps_per_revolution`` a turn.

    Inverts ``steps_for``: the fastest rotation ``max(1, I_x/I) p + |q0|`` may reach
    ``2 pi n / (steps_per_revolution t_b)``.
    """
    vehicle = problem.vehicle
    ratio = max(1.0, vehicle.inertia_ratio_range()[1])
    fastest = 2 * math.pi * n_steps / (steps_per_revolution * vehicle.burn_time)
    q0 = abs(problem.disturbances.initial_pitch_rate.value)
    return {
        "spin_rate_range": [0.0, max(0.0, (fastest - q0) / ratio)],
        "spin_rate_range_units": "rad/s",
        "spin_rate_range_rpm": [0.0, max(0.0, (fastest - q0) / ratio) / RPM],
        "at_initial_pitch_rate": q0,
        "rule": (f"max(1, I_x/I) * spin_rate + |initial_pitch_rate| <= {fastest:.6g} rad/s "
                 f"(max I_x/I over the burn {vehicle.inertia_ratio_range()[1]:.4g}); above it the "
                 f"fixed {n_steps} steps give fewer than {steps_per_revolution} a revolution and "
                 "sigma is under-resolved: re-export with a higher spin rate"),
        "steps_per_revolution": steps_per_revolution,
        "accuracy_target": ACCURACY_TARGET,
    }


class SigmaReference(NamedTuple):
    """What the exported burn measures sigma from: the undisturbed burnout ``velocity`` (a CasADi
    expression), the burn's further ``outputs`` and their ``ports``, the manifest's
    ``undisturbed_burn`` entry ({} for none) and the ``steps`` its integration takes."""

    velocity: object
    outputs: list
    ports: list
    manifest: dict
    steps: int


def _undisturbed(problem: Problem, prefix: str, field, x0) -> SigmaReference:
    """sigma's reference of a burn from ``x0``. In a uniform field the closed-form undisturbed
    burnout velocity (no more outputs); in a field of position the undisturbed burn integrated
    from ``x0``'s own position, velocity and attitude (thrust along its body x), returned as
    ``undisturbed``."""
    vehicle = problem.vehicle
    if field.uniform:
        return SigmaReference(reference_velocity(vehicle, problem.gravity), [], [], {}, 0)
    reference = reference_block_function(vehicle, field, REFERENCE_BLOCK_STEPS, prefix + "reference_block")
    ref_schedule = step_schedule(vehicle, REFERENCE_RESOLUTION, REFERENCE_BLOCK_STEPS)
    rt = ca.vertcat(x0[0:6], 0)
    d = thrust_direction(x0[6:10])
    scales = ca.DM(NOMINAL_SCALES)
    for n, h in ref_schedule.runs:
        rt = reference.fold(n // REFERENCE_BLOCK_STEPS)(rt, h, d, scales)
    port = Port("undisturbed", (6, 1), ("m",) * 3 + ("m/s",) * 3, BURNOUT_STATE_NAMES,
                "the undisturbed burnout position and velocity from x0 (every disturbance zero: thrust "
                "along x0's body x), sigma's reference")
    manifest = {
        "method": "dp5", "steps": ref_schedule.steps, "resolution": REFERENCE_RESOLUTION,
        "what": ("a point mass thrust along x0's body x in the field, r'' = (T/m) d + g(r): the "
                 "6-DOF with every disturbance zero (no moment acts), integrated as spinopt "
                 "simulate does (models.sixdof_reference.UndisturbedBurn), within 1.4e-14 in "
                 "direction and 4e-13 in speed of its converged value")}
    return SigmaReference(rt[3:6], [rt[:6]], [port], manifest, ref_schedule.steps)


def _initial_state_helper(problem: Problem, prefix: str, spin_max: float) -> tuple[Exportable, list, object]:
    """The ``initial_state`` helper (and the ignition helper from a trajectory), and a sampler of
    the burn's ``x0``."""
    vehicle, traj = problem.vehicle, problem.trajectory
    ps = ca.SX.sym("params", N_PARAMS)
    if traj is None:
        init = dense_function(prefix + "initial_state", [ps], [initial_state(vehicle, ps)], ["params"], ["x0"])

        def sample_x0(rng, params):
            return np.array(initial_state(vehicle, ca.DM(params))).ravel()

        helper = Exportable(
            "initial_state", init, [params_port()],
            [state_port("x0", "state at ignition: origin, V0 along +x, body = reference axes, "
                              "omega = (p0, 0, 0) + q0 e(phi)")],
            "the state at ignition for a parameter vector (use it to build the burn's x0)",
            lambda rng: [random_params(rng, spin_max)])
        return helper, [], sample_x0
    gs = ca.SX.sym("ignition", N_IGNITION)
    init = dense_function(prefix + "initial_state", [ps, gs], [orbit_initial_state(ps, None, gs)],
                          ["params", "ignition"], ["x0"])
    ignition, ignition_of = ignition_exportable(problem, prefix)

    def sample_x0(rng, params):
        return np.array(init(params, ignition_of(rng))).ravel()

    helper = Exportable(
        "initial_state", init, [params_port(), IGNITION_PORT],
        [state_port("x0", "state at ignition, inertial: the ignition position, velocity and "
                          "attitude, omega = (p0, 0, 0) + q0 e(phi)")],
        "the state at ignition for a parameter vector and an ignition row (build the burn's x0)",
        lambda rng: [random_params(rng, spin_max), ignition_of(rng)])
    return helper, [ignition], sample_x0


def burn_exportable(problem: Problem, prefix: str, n_steps: int, steps_per_revolution: int) -> Exportable:
    vehicle, traj = problem.vehicle, problem.trajectory
    field = _field(problem)
    # The SX block, not the compiled external of SixDof: folded inside an MX function, CasADi
    # generates it once and calls it in a C loop (n_steps / BLOCK_STEPS times). RK4, with the
    # profile rates at each step's midpoint (fourth order across table breakpoints).
    block = block_function(vehicle, field, BLOCK_STEPS, method="rk4", scaled=False, name=prefix + "rk4_block")
    x0, p = ca.MX.sym("x0", N_STATES), ca.MX.sym("params", N_PARAMS)
    # The steps of spinopt's own burn (models.sixdof_schedule): t_b / n_steps, with the profiles'
    # breakpoints as step boundaries; one fold (a C loop) per run of equal steps.
    schedule = step_schedule(vehicle, n_steps, BLOCK_STEPS)
    xt = ca.vertcat(x0, 0)
    for n, h in schedule.runs:
        xt = block.fold(n // BLOCK_STEPS)(xt, h, p)
    xf = xt[:N_STATES]
    ref = _undisturbed(problem, prefix, field, x0)
    burn = dense_function(prefix + "burn", [x0, p], [xf, sigma_of_velocity(xf[3:6], ref.velocity)] + ref.outputs,
                          ["x0", "params"], ["xf", "sigma_final"] + [q.name for q in ref.ports])
    validity = burn_validity(problem, n_steps, steps_per_revolution)
    helper, helpers, sample_x0 = _initial_state_helper(problem, prefix, validity["spin_rate_range"][1])

    def sample(rng):
        params = random_params(rng, validity["spin_rate_range"][1])
        return [sample_x0(rng, params), params]

    frame = "" if traj is None else ", inertial"
    return Exportable(
        "burn", burn,
        [state_port("x0", "state at ignition (initial_state(params))" if traj is None else
                    "state at ignition, inertial (initial_state(params, ignition))"), params_port()],
        [state_port("xf", f"state at burnout{frame}"),
         Port("sigma_final", (1, 1), "rad", None,
              "angle between the burnout velocity and the undisturbed one (+x without gravity; R-110 eq. A14)"
              if traj is None else "angle between the burnout velocity and the undisturbed one (R-110's sigma)")]
        + ref.ports,
        _burn_description(problem, n_steps, schedule, validity, ref.steps),
        sample, helpers=[helper] + helpers,
        extra=_burn_manifest(problem, n_steps, schedule, validity, ref.manifest),
        float_steps=schedule.steps + ref.steps, float_gain=5.0)


def _burn_description(problem: Problem, n_steps: int, schedule, validity: dict, ref_steps: int) -> str:
    vehicle, traj = problem.vehicle, problem.trajectory
    steps = (f"blocks of {BLOCK_STEPS}, steps of at most {vehicle.burn_time / n_steps:.4g} s with the "
             "profiles' breakpoints on step boundaries")
    valid = f"valid up to {validity['spin_rate_range_rpm'][1]:.4g} rpm"
    if traj is None:
        return f"fixed-step RK4 burn over {vehicle.burn_time:g} s in {schedule.steps} steps ({steps}); {valid}"
    return (f"orbit-aware fixed-step RK4 burn over {vehicle.burn_time:g} s in {schedule.steps} steps in the "
            f"field of {traj.body} ({steps}), sigma from the undisturbed burn "
            f"(Dormand-Prince 5, {ref_steps} steps); {valid}")


def _burn_manifest(problem: Problem, n_steps: int, schedule, validity: dict, undisturbed: dict) -> dict:
    vehicle = problem.vehicle
    runs = {"runs": [{"steps": n, "step_size": h} for n, h in schedule.runs],
            "breakpoints": list(boundary_times(vehicle)) if not schedule.uniform else []}
    out = {"method": "rk4"}
    if problem.trajectory is None:
        runs["rule"] = ("runs of equal steps between the breakpoints of the thrust, of the short "
                        "tables, of tables whose rates the equations take and of large kinks of "
                        "the others (spinopt.models.sixdof_schedule), each stretch in whole blocks "
                        f"of steps no longer than t_b / {n_steps}, so RK4 keeps its order on a "
                        "piecewise-linear curve; one run of equal steps without breakpoints "
                        "inside the burn")
    else:
        out["frame"] = FRAME
    out.update({"steps": schedule.steps, "resolution": n_steps, "block_steps": BLOCK_STEPS,
                "step_size": vehicle.burn_time / n_steps, "burn_time": vehicle.burn_time, "schedule": runs})
    if undisturbed:
        out["undisturbed_burn"] = undisturbed
    out.update({"integration_error": _INTEGRATION_ERROR, "validity": validity})
    return out
