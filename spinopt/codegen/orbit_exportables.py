"""What a problem with a ``trajectory`` section exports besides the burn: its orbit.

The burn and right-hand side in the body's field are ``burn_export``'s, the one path for every
field (the state inertial: position and velocity in the body-centred frame of ``models.orbit``,
the quaternion body -> inertial, ``FRAME``). Here: the ``ignition`` helper that builds the burn's
``x0`` (the file's ignition quantities and attitude, named and with their units,
``TRAJECTORY_NAMES``, -> the inertial ignition row ``IGNITION_NAMES``), the manifest's
``trajectory`` (``trajectory_manifest``), and ``elements``, which maps a burnout state to the
smooth orbital elements (``orbit.element_function``), their Jacobian, and a flag a quantity for
whether the orbit has it (C has no null).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..models.orbit import (
    BURNOUT_STATE_NAMES, ECCENTRICITY_TOL, INCLINATION_TOL, PARABOLIC_TOL, SMOOTH_ELEMENT_NAMES,
    element_jacobian_function, ignition_attitude, ignition_state, orbital_elements,
)
from ..models.sixdof_fields import IGNITION_NAMES, N_IGNITION, ignition_row
from ..problem import Problem
from .ports import Exportable, Port, dense_function

# The file's ignition quantities and attitude (trajectory.ignition, trajectory.attitude): the
# input of the ``ignition`` helper
TRAJECTORY_NAMES = ("altitude", "speed", "flight_path_angle", "heading", "latitude", "longitude", "pitch", "yaw")
TRAJECTORY_UNITS = ("m", "m/s", "rad", "rad", "rad", "rad", "rad", "rad")
IGNITION_UNITS = ("m",) * 3 + ("m/s",) * 3 + ("1",) * 4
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


IGNITION_PORT = Port("ignition", (N_IGNITION, 1), IGNITION_UNITS, IGNITION_NAMES,
                     "inertial ignition position, velocity and attitude quaternion body -> inertial "
                     "(from the ignition helper)")


def ignition_exportable(problem: Problem, prefix: str) -> tuple[Exportable, object]:
    """The ``ignition`` helper (the file's ignition quantities and attitude -> the inertial
    ignition row) and a sampler of ignition rows near the file's."""
    ts = ca.SX.sym("trajectory", len(TRAJECTORY_NAMES))
    r, v = ignition_state(ts[0], ts[1], ts[2], ts[3], ts[4], ts[5], problem.trajectory.body)
    q = ignition_attitude(ts[2], ts[3], ts[4], ts[5], ts[6], ts[7])
    ign = dense_function(prefix + "ignition", [ts], [ca.vertcat(r, v, q)], ["trajectory"], ["ignition"])

    def ignition_of(rng):
        return np.array(ign(_perturbed_trajectory(rng, problem))).ravel()

    helper = Exportable(
        "ignition", ign,
        [Port("trajectory", (len(TRAJECTORY_NAMES), 1), TRAJECTORY_UNITS, TRAJECTORY_NAMES,
              "the file's trajectory.ignition (altitude above the equatorial radius, inertial "
              "speed, flight-path angle, heading from north, latitude, longitude) and "
              "trajectory.attitude (pitch, yaw)")],
        [IGNITION_PORT], "the inertial ignition row of an ignition state and attitude "
        "(docs/orbit.md)", lambda rng: [_perturbed_trajectory(rng, problem)])
    return helper, ignition_of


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
    f = dense_function(prefix + "elements", [r, v], [out, jout, defined], ["r", "v"],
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
