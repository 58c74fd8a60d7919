"""What is exported for a problem with a ``trajectory`` section: the burn in its orbit.

``rhs`` and ``burn`` are the orbit-aware 6-DOF's (``models.sixdof_orbit``): the state is
inertial (position and velocity in the body-centred frame of ``models.orbit``, the quaternion body
-> inertial), the field the body's (inverse square, plus J2 with ``j2: true``). The burn is the
same fixed-step RK4 on the profiles' breakpoints as without a trajectory (``exportables``), and
measures sigma from the undisturbed burn it integrates itself from ``x0`` (the point-mass burn
along the ignition body x, Dormand-Prince 5 at ``REFERENCE_RESOLUTION`` steps on the breakpoints:
the one ``spinopt simulate`` measures sigma from). Its helpers build ``x0``: ``ignition`` (the
file's ignition quantities and attitude, named and with their units, ``TRAJECTORY_NAMES``, ->
the inertial ignition row ``IGNITION_NAMES``) and ``initial_state`` ((params, ignition) -> x0).
``elements`` maps a burnout state to the smooth orbital elements (``orbit.element_function``),
their Jacobian, and a flag a quantity for whether the orbit has it (C has no null).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..models.orbit import (
    BURNOUT_STATE_NAMES, ECCENTRICITY_TOL, INCLINATION_TOL, PARABOLIC_TOL, SMOOTH_ELEMENT_NAMES,
    element_jacobian_function, ignition_attitude, ignition_state, orbital_elements,
)
from ..models.sixdof import (
    BLOCK_STEPS, N_PARAMS, N_STATES, STATE_NAMES, block_function, boundary_times, sigma_of_velocity,
    step_schedule,
)
from ..models.sixdof_orbit import (
    IGNITION_NAMES, N_IGNITION, REFERENCE_BLOCK_STEPS, REFERENCE_RESOLUTION, field_of, ignition_row,
    orbit_initial_state, reference_block_function, thrust_direction,
)
from ..models.sixdof_equations import rhs_function
from ..problem import Problem
from ..vehicle import NOMINAL_SCALES
from .exportables import (Exportable, Port, _dense_function, _params_port, _random_params, _state_port,
                          burn_validity, perturbed_state)

# The file's ignition quantities and attitude (trajectory.ignition, trajectory.attitude): the
# input of the ``ignition`` helper
TRAJECTORY_NAMES = ("altitude", "speed", "flight_path_angle", "heading", "latitude", "longitude", "pitch", "yaw")
TRAJECTORY_UNITS = ("m", "m/s", "rad", "rad", "rad", "rad", "rad", "rad")
IGNITION_UNITS = ("m",) * 3 + ("m/s",) * 3 + ("1",) * 4
_STATE_RATE_UNITS = ("m/s",) * 3 + ("m/s^2",) * 3 + ("1/s",) * 4 + ("rad/s^2",) * 3
FRAME = ("inertial: position and velocity in the body-centred, non-rotating frame (x through "
         "latitude 0, longitude 0 at ignition, z to the north pole; docs/orbit.md), quaternion "
         "body -> inertial, body rates (p, q, r)")
# Which element outputs an orbit lacks, and when (orbit.orbital_elements; docs/orbit.md)
UNDEFINED = {
    "escape (C3 > 0) or parabolic": ("apogee_radius_m", "apogee_altitude_m"),
    "parabolic (|1 - e| < 1e-10)": ("semi_major_axis_m",),
    "circular (e < 1e-10)": ("argument_of_perigee_rad", "true_anomaly_rad"),
    "equatorial (i or 180 deg - i < 1e-10 rad)": ("raan_rad", "argument_of_perigee_rad", "argument_of_latitude_rad"),
}


def element_units(name: str) -> str:
    """The unit of an ``orbit.SMOOTH_ELEMENT_NAMES`` entry, from its name's suffix."""
    for suffix, unit in (("_m2_s2", "m^2/s^2"), ("_m2_s", "m^2/s"), ("_m_s", "m/s"), ("_rad", "rad"), ("_m", "m")):
        if name.endswith(suffix):
            return unit
    return "1"


def _trajectory_row(problem: Problem) -> np.ndarray:
    t = problem.trajectory
    g, a = t.ignition, t.attitude
    return np.array([g.altitude, g.speed, g.flight_path_angle, g.heading, g.latitude, g.longitude,
                     a.pitch, a.yaw])


def _perturbed_trajectory(rng: np.random.Generator, problem: Problem) -> np.ndarray:
    """The file's ignition, moved a little: other speeds, angles and attitudes near it."""
    row = _trajectory_row(problem)
    row[0] *= rng.uniform(0.9, 1.1)
    row[1] *= rng.uniform(0.9, 1.1)
    row[2:6] += rng.uniform(-0.05, 0.05, 4)
    row[6:8] += rng.uniform(-0.1, 0.1, 2)
    return row


def trajectory_manifest(problem: Problem) -> dict:
    """The manifest's ``trajectory``: the body, the field, the file's ignition (named, with
    units) and its ignition row, the frame, and the undisturbed burnout orbit (nulls and notes
    where it lacks a quantity)."""
    from ..models.injection import undisturbed_state

    t = problem.trajectory
    b = t.body_constants
    row = ignition_row(t)
    ref = undisturbed_state(problem)
    return {
        "body": t.body, "mu_m3_s2": b.mu, "equatorial_radius_m": b.equatorial_radius, "j2": t.j2,
        "j2_value": b.j2 if t.j2 else None, "frame": FRAME,
        "ignition": [{"name": n, "units": u, "value": float(v)}
                     for n, u, v in zip(TRAJECTORY_NAMES, TRAJECTORY_UNITS, _trajectory_row(problem))],
        "ignition_layout": [{"index": i, "name": n, "units": u, "value": float(v)}
                            for i, (n, u, v) in enumerate(zip(IGNITION_NAMES, IGNITION_UNITS, row))],
        "undisturbed_burnout_state": {"layout": list(BURNOUT_STATE_NAMES), "value": [float(x) for x in ref]},
        "undisturbed_orbit": orbital_elements(ref[:3], ref[3:6], t.body).to_dict(),
    }


def orbit_rhs_exportable(problem: Problem, prefix: str) -> Exportable:
    vehicle, field = problem.vehicle, field_of(problem.trajectory)
    base = rhs_function(vehicle, field)
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", N_STATES), ca.SX.sym("params", N_PARAMS)
    f = _dense_function(prefix + "rhs", [t, x, p], [base(t, x, p)], ["t", "x", "params"], ["xdot"])
    spin = max(problem.spin_rate, 1.0)
    row = ignition_row(problem.trajectory)

    def sample(rng):
        params = _random_params(rng, 2 * spin)
        x0 = perturbed_state(rng, np.array(orbit_initial_state(ca.DM(params), None, ca.DM(row))).ravel(), 1e4)
        return [np.array([rng.uniform(0, vehicle.burn_time)]), x0, params]

    return Exportable(
        "rhs", f,
        [Port("t", (1, 1), "s", None, "time since ignition"),
         _state_port("x", "6-DOF state, inertial (STATE_NAMES order)"), _params_port()],
        [Port("xdot", (N_STATES, 1), _STATE_RATE_UNITS, STATE_NAMES, "time derivative of the state")],
        f"orbit-aware 6-DOF right-hand side xdot = f(t, x, params) in the field of {problem.trajectory.body} "
        f"({'inverse square plus J2' if problem.trajectory.j2 else 'inverse square'}; docs/injection.md), "
        "the vehicle tables baked in", sample,
        extra={"frame": FRAME})


def orbit_burn_exportable(problem: Problem, prefix: str, n_steps: int, steps_per_revolution: int) -> Exportable:
    vehicle, traj = problem.vehicle, problem.trajectory
    field = field_of(traj)
    block = block_function(vehicle, field, BLOCK_STEPS, method="rk4", scaled=False, name=prefix + "rk4_block")
    x0, p = ca.MX.sym("x0", N_STATES), ca.MX.sym("params", N_PARAMS)
    schedule = step_schedule(vehicle, n_steps, BLOCK_STEPS)
    xt = ca.vertcat(x0, 0)
    for n, h in schedule.runs:
        xt = block.fold(n // BLOCK_STEPS)(xt, h, p)
    xf = xt[:N_STATES]
    # The undisturbed burn from x0's own position, velocity and attitude: thrust along its body x
    reference = reference_block_function(vehicle, field, REFERENCE_BLOCK_STEPS, prefix + "reference_block")
    ref_schedule = step_schedule(vehicle, REFERENCE_RESOLUTION, REFERENCE_BLOCK_STEPS)
    rt = ca.vertcat(x0[0:6], 0)
    d = thrust_direction(x0[6:10])
    scales = ca.DM(NOMINAL_SCALES)
    for n, h in ref_schedule.runs:
        rt = reference.fold(n // REFERENCE_BLOCK_STEPS)(rt, h, d, scales)
    burn = _dense_function(prefix + "burn", [x0, p], [xf, sigma_of_velocity(xf[3:6], rt[3:6]), rt[:6]],
                           ["x0", "params"], ["xf", "sigma_final", "undisturbed"])
    ps, gs = ca.SX.sym("params", N_PARAMS), ca.SX.sym("ignition", N_IGNITION)
    init = _dense_function(prefix + "initial_state", [ps, gs], [orbit_initial_state(ps, None, gs)],
                           ["params", "ignition"], ["x0"])
    ts = ca.SX.sym("trajectory", len(TRAJECTORY_NAMES))
    r, v = ignition_state(ts[0], ts[1], ts[2], ts[3], ts[4], ts[5], traj.body)
    q = ignition_attitude(ts[2], ts[3], ts[4], ts[5], ts[6], ts[7])
    ign = _dense_function(prefix + "ignition", [ts], [ca.vertcat(r, v, q)], ["trajectory"], ["ignition"])
    validity = burn_validity(problem, n_steps, steps_per_revolution)
    spin_max = validity["spin_rate_range"][1]
    ignition_port = Port("ignition", (N_IGNITION, 1), IGNITION_UNITS, IGNITION_NAMES,
                         "inertial ignition position, velocity and attitude quaternion body -> inertial "
                         "(from the ignition helper)")

    def ignition_of(rng):
        return np.array(ign(_perturbed_trajectory(rng, problem))).ravel()

    def sample_init(rng):
        return [_random_params(rng, spin_max), ignition_of(rng)]

    def sample(rng):
        params = _random_params(rng, spin_max)
        return [np.array(init(params, ignition_of(rng))).ravel(), params]

    helpers = [
        Exportable("initial_state", init, [_params_port(), ignition_port],
                   [_state_port("x0", "state at ignition, inertial: the ignition position, velocity and "
                                      "attitude, omega = (p0, 0, 0) + q0 e(phi)")],
                   "the state at ignition for a parameter vector and an ignition row (build the burn's x0)",
                   sample_init),
        Exportable("ignition", ign,
                   [Port("trajectory", (len(TRAJECTORY_NAMES), 1), TRAJECTORY_UNITS, TRAJECTORY_NAMES,
                         "the file's trajectory.ignition (altitude above the equatorial radius, inertial "
                         "speed, flight-path angle, heading from north, latitude, longitude) and "
                         "trajectory.attitude (pitch, yaw)")],
                   [ignition_port], "the inertial ignition row of an ignition state and attitude "
                   "(docs/orbit.md)", lambda rng: [_perturbed_trajectory(rng, problem)]),
    ]
    return Exportable(
        "burn", burn,
        [_state_port("x0", "state at ignition, inertial (initial_state(params, ignition))"), _params_port()],
        [_state_port("xf", "state at burnout, inertial"),
         Port("sigma_final", (1, 1), "rad", None,
              "angle between the burnout velocity and the undisturbed one (R-110's sigma)"),
         Port("undisturbed", (6, 1), ("m",) * 3 + ("m/s",) * 3, BURNOUT_STATE_NAMES,
              "the undisturbed burnout position and velocity from x0 (every disturbance zero: thrust "
              "along x0's body x), sigma's reference")],
        f"orbit-aware fixed-step RK4 burn over {vehicle.burn_time:g} s in {schedule.steps} steps in the "
        f"field of {traj.body} (blocks of {BLOCK_STEPS}, steps of at most {vehicle.burn_time / n_steps:.4g} s "
        f"with the profiles' breakpoints on step boundaries), sigma from the undisturbed burn "
        f"(Dormand-Prince 5, {ref_schedule.steps} steps); valid up to "
        f"{validity['spin_rate_range_rpm'][1]:.4g} rpm",
        sample, helpers=helpers,
        extra={"method": "rk4", "frame": FRAME, "steps": schedule.steps, "resolution": n_steps,
               "block_steps": BLOCK_STEPS, "step_size": vehicle.burn_time / n_steps,
               "burn_time": vehicle.burn_time,
               "schedule": {"runs": [{"steps": n, "step_size": h} for n, h in schedule.runs],
                            "breakpoints": list(boundary_times(vehicle)) if not schedule.uniform else []},
               "undisturbed_burn": {
                   "method": "dp5", "steps": ref_schedule.steps, "resolution": REFERENCE_RESOLUTION,
                   "what": ("a point mass thrust along x0's body x in the field, r'' = (T/m) d + g(r): the "
                            "6-DOF with every disturbance zero (no moment acts), integrated as spinopt "
                            "simulate does (models.sixdof_orbit.UndisturbedBurn), within 1.4e-14 in "
                            "direction and 4e-13 in speed of its converged value")},
               "integration_error": ("not estimated in the exported burn (RK4 has no embedded pair); "
                                     "spinopt simulate --method rk4 estimates it by step doubling"),
               "validity": validity},
        float_steps=schedule.steps + ref_schedule.steps, float_gain=5.0)


def elements_exportable(problem: Problem, prefix: str) -> Exportable:
    body = problem.trajectory.body
    r, v = ca.SX.sym("r", 3), ca.SX.sym("v", 3)
    values, jac = element_jacobian_function(body)(r, v)
    row = {name: values[i] for i, name in enumerate(SMOOTH_ELEMENT_NAMES)}
    e, c3, inc = row["eccentricity"], row["c3_m2_s2"], row["inclination_rad"]
    parabolic = ca.fabs(1.0 - e) < PARABOLIC_TOL
    missing = {
        "apogee_radius_m": ca.logic_or(parabolic, c3 > 0.0), "apogee_altitude_m": ca.logic_or(parabolic, c3 > 0.0),
        "semi_major_axis_m": parabolic,
        "argument_of_perigee_rad": ca.logic_or(e < ECCENTRICITY_TOL,
                                               ca.logic_or(inc < INCLINATION_TOL, math.pi - inc < INCLINATION_TOL)),
        "true_anomaly_rad": e < ECCENTRICITY_TOL,
        "raan_rad": ca.logic_or(inc < INCLINATION_TOL, math.pi - inc < INCLINATION_TOL),
        "argument_of_latitude_rad": ca.logic_or(inc < INCLINATION_TOL, math.pi - inc < INCLINATION_TOL),
    }
    defined = ca.vertcat(*[1.0 - missing[n] if n in missing else ca.SX(1.0) for n in SMOOTH_ELEMENT_NAMES])
    # an undefined quantity is 0 with its flag 0, never a NaN or an infinity (a parabola's 1/(1 - e))
    out = ca.if_else(defined > 0.5, values, 0.0)
    jout = ca.if_else(ca.repmat(defined, 1, 6) > 0.5, jac, 0.0)
    f = _dense_function(prefix + "elements", [r, v], [out, jout, defined], ["r", "v"],
                        ["elements", "jacobian", "defined"])
    units = tuple(element_units(n) for n in SMOOTH_ELEMENT_NAMES)
    state_units = ("m",) * 3 + ("m/s",) * 3
    jac_units = tuple(f"{u}/({s})" for u in units for s in state_units)
    ref = None

    def sample(rng):
        nonlocal ref
        if ref is None:
            from ..models.injection import undisturbed_state

            ref = undisturbed_state(problem)
        state = ref + rng.normal(scale=[1e4] * 3 + [50.0] * 3)
        return [state[:3], state[3:]]

    return Exportable(
        "elements", f,
        [Port("r", (3, 1), "m", ("x", "y", "z"), "burnout position, inertial"),
         Port("v", (3, 1), "m/s", ("vx", "vy", "vz"), "burnout velocity, inertial")],
        [Port("elements", (len(SMOOTH_ELEMENT_NAMES), 1), units, SMOOTH_ELEMENT_NAMES,
              "the osculating elements about the body's mu (angles in (-pi, pi]; 0 where undefined)"),
         Port("jacobian", (len(SMOOTH_ELEMENT_NAMES), 6), jac_units, None,
              "d elements / d (r, v), rows as elements, columns x, y, z, vx, vy, vz (0 where undefined)"),
         Port("defined", (len(SMOOTH_ELEMENT_NAMES), 1), "1", SMOOTH_ELEMENT_NAMES,
              "1 where the orbit has the quantity, 0 where it does not (C has no null)")],
        f"the osculating orbit of a burnout state about {body} (Vallado RV2COE; docs/orbit.md) and its "
        "exact Jacobian (CasADi AD)", sample,
        extra={"source_function": "spinopt.models.orbit.element_jacobian_function", "body": body,
               "undefined": {k: list(v) for k, v in UNDEFINED.items()},
               "undefined_rule": ("the flag is 0 and the value 0 where the orbit lacks the quantity "
                                  "(spinopt's OrbitalElements gives null there, with a note): an escape "
                                  "orbit has no apogee (its semi-major axis is negative), and the period "
                                  "is 2 pi sqrt(a^3 / mu) of a bound orbit only")},
        float_steps=1, float_gain=1e3)
