"""Two-body mechanics of injection: the frames, the ignition state and attitude, gravity, and the
osculating orbit of a burnout state (issue 18; derivations in docs/orbit.md). What each orbit
quantity is (unit, display, wrap) and the records that hold them (``OrbitalElements``,
``OrbitDeviation``) are ``spinopt.orbit_quantities``; this module computes them.

Conventions (the problem file's ``trajectory`` section, ``spinopt.trajectory_spec``):

- **Inertial frame**: centred on the body, not rotating; x through latitude 0, longitude 0 at
  ignition, z to the north pole, y = z x x. The body is a sphere of its equatorial radius
  (altitudes are above it); its rotation does not enter: speeds are inertial. SI throughout
  (m, m/s, rad); latitude and longitude are geocentric on that sphere.
- **Local axes** at a latitude and longitude: north, east, up (``local_axes``). The flight-path
  angle is the elevation of the velocity above the local horizontal (up positive), the heading
  its azimuth from north, clockwise seen from above (90 deg: east).
- **Attitude at ignition**: body x is the ignition velocity turned by ``pitch`` up in its
  vertical plane, then by ``yaw`` to the right (about the local vertical): body x has elevation
  ``flight_path_angle + pitch`` and heading ``heading + yaw``. Body z is local down projected
  perpendicular to body x (so it lies in the vertical plane of body x); body y = z x x is
  horizontal, to the right of the flight direction. These are the 3-2-1 Euler angles (heading +
  yaw, flight-path angle + pitch, roll 0) of the body relative to the local north-east-down axes.
  Disturbance azimuths keep their meaning in these body axes (from +y toward +z).
- **Relation to a trajectory-less problem**: there the body axes at ignition are the reference
  axes, and the velocity is along +x. With ``pitch = yaw = 0`` the body axes at ignition are
  those reference axes carried into the inertial frame: a vector with components ``c`` in
  reference axes has inertial components ``attitude_matrix(...) @ c``; the velocity along +x is
  the ignition velocity.
- **Quaternions** are body -> inertial, scalar first (the 6-DOF's, ``models.sixdof.STATE_NAMES``):
  a body vector ``b`` has inertial components ``R(q) b``.
- **Gravity**: inverse square, plus the zonal J2 term when asked (``gravity_acceleration``). The
  osculating elements are the Keplerian ones of the central term alone (mu), J2 or not.

Every function that builds a vector takes NumPy (floats, or ``(3, N)`` arrays for gravity) and
CasADi symbols (SX, MX) alike: CasADi maths where an input is symbolic, NumPy otherwise, so the
compiled 6-DOF and the element Jacobian use the same formulas as the float code.

References: D. A. Vallado, "Fundamentals of Astrodynamics and Applications", 4th ed., algorithm 9
(RV2COE) and example 2-5; H. D. Curtis, "Orbital Mechanics for Engineering Students", ch. 4
(algorithm 4.2, example 4.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..errors import SpinoptError
from ..options import BODIES, Body
from ..orbit_quantities import OrbitalElements, full_turn

# Below this eccentricity the orbit counts as circular: the argument of perigee and the true
# anomaly are undefined (the argument of latitude, or the true longitude, is given instead).
# Computing e from a state in double precision leaves an error of a few 1e-16 times
# (1 + v^2 r / mu), about 1e-15 for an orbit; at 1e-10 the perigee direction would still carry an
# error of 1e-5 rad from rounding alone, and the perigee and apogee radii of a 7000 km orbit
# differ by 2 a e = 1.4 mm. Vallado's RV2COE uses a tolerance of the same order.
ECCENTRICITY_TOL = 1e-10
# Below this inclination, or this close to 180 deg, the orbit counts as equatorial: the ascending
# node (RAAN) and the argument of perigee are undefined (the longitude of perigee or the true
# longitude is given instead) [rad]. i from atan2(|h_xy|, h_z) is accurate to about 1e-16 rad; an
# orbit tilted by 1e-10 rad leaves its plane by 0.7 mm at 7000 km.
INCLINATION_TOL = 1e-10
# |1 - e| below this is a parabola: no semi-major axis, apogee or period (C3 ~ 0); same reasoning
# as ECCENTRICITY_TOL.
PARABOLIC_TOL = 1e-10
# h / (r v) below this: rectilinear (r parallel to v), no orbital plane; refused
RECTILINEAR_TOL = 1e-12

# The smooth quantities of the burnout orbit: differentiable wherever they are defined (see
# ``element_function``), in this order, names with their SI units.
SMOOTH_ELEMENT_NAMES = (
    "semi_major_axis_m", "specific_energy_m2_s2", "c3_m2_s2", "angular_momentum_m2_s",
    "eccentricity", "eccentricity_x", "eccentricity_y", "eccentricity_z",
    "perigee_radius_m", "apogee_radius_m", "perigee_altitude_m", "apogee_altitude_m",
    "inclination_rad", "raan_rad", "argument_of_perigee_rad", "true_anomaly_rad",
    "argument_of_latitude_rad", "flight_path_angle_rad", "radius_m", "speed_m_s",
)
# The burnout state the element Jacobian differentiates by (inertial frame)
BURNOUT_STATE_NAMES = ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s")


def resolve_body(body: str | Body) -> Body:
    """A body by name (``options.BODIES``) or as given; SpinoptError naming the choices."""
    if isinstance(body, Body):
        return body
    if body not in BODIES:
        raise SpinoptError(f"unknown body {body!r}; built in: {', '.join(BODIES)}", argument="body")
    return BODIES[body]


# ----------------------------------------------------------------------------------------------
# NumPy or CasADi, by the inputs


def _symbolic(*xs) -> bool:
    return any(isinstance(x, (ca.SX, ca.MX, ca.DM)) for x in xs)


class _NumPy:
    sqrt, sin, cos, atan2 = np.sqrt, np.sin, np.cos, np.arctan2


class _CasADi:
    sqrt, sin, cos, atan2 = ca.sqrt, ca.sin, ca.cos, ca.atan2


def _lib(*xs):
    return _CasADi if _symbolic(*xs) else _NumPy


def _components(vec):
    """The three components of a 3-vector (CasADi column, NumPy (3,) or (3, N), sequence)."""
    if isinstance(vec, (ca.SX, ca.MX, ca.DM)):
        if vec.numel() != 3:
            raise SpinoptError(f"needs a 3-vector; got a CasADi {vec.shape[0]}x{vec.shape[1]}",
                               argument="vector")
        return vec[0], vec[1], vec[2]
    if isinstance(vec, (list, tuple)) and len(vec) == 3:
        return tuple(vec)
    arr = np.asarray(vec, dtype=float)
    if arr.shape[:1] != (3,):
        raise SpinoptError(f"needs a 3-vector or a (3, N) array; got shape {arr.shape}", argument="vector")
    return arr[0], arr[1], arr[2]


def _vector(*comps):
    """A 3-vector (or 3 x 3 rows) as a CasADi column when symbolic, else a NumPy array."""
    if _symbolic(*comps):
        return ca.vertcat(*comps)
    return np.array([np.asarray(c, dtype=float) for c in comps])


# ----------------------------------------------------------------------------------------------
# Frames, ignition state and attitude


def local_axes(latitude, longitude):
    """The local north, east and up unit vectors at a latitude and longitude [rad].

    Returns
    -------
    north, east, up : 3-vectors [-], inertial frame. At a pole north is the direction of the
        meridian of ``longitude`` (the limit along it), so it stays defined.
    """
    m = _lib(latitude, longitude)
    sl, cl, so, co = m.sin(latitude), m.cos(latitude), m.sin(longitude), m.cos(longitude)
    north = _vector(-sl * co, -sl * so, cl)
    east = _vector(-so, co, 0.0 * so)
    up = _vector(cl * co, cl * so, sl)
    return north, east, up


def ignition_state(altitude, speed, flight_path_angle, heading, latitude, longitude,
                   body: str | Body = "earth"):
    """Position and velocity at ignition [m, m/s], inertial frame.

    Parameters
    ----------
    altitude : float or CasADi [m], above the body's equatorial radius (spherical body).
    speed : [m/s], inertial.
    flight_path_angle : [rad], of the velocity above the local horizontal, up positive.
    heading : [rad], of the velocity from north, clockwise seen from above (pi/2: east).
    latitude, longitude : [rad], of the ignition point (longitude 0 is the frame's +x at ignition).
    body : name in ``options.BODIES`` or a ``Body``.

    Returns
    -------
    position, velocity : 3-vectors [m], [m/s]:
        ``r = (R + h) up``, ``v = V (cos(gamma) (cos(psi) north + sin(psi) east) + sin(gamma) up)``.
    """
    b = resolve_body(body)
    m = _lib(altitude, speed, flight_path_angle, heading, latitude, longitude)
    north, east, up = local_axes(latitude, longitude)
    cg, sg = m.cos(flight_path_angle), m.sin(flight_path_angle)
    ch, sh = m.cos(heading), m.sin(heading)
    position = (b.equatorial_radius + altitude) * up
    velocity = speed * (cg * (ch * north + sh * east) + sg * up)
    return position, velocity


def _qmul(a, b):
    """Hamilton product a (x) b of scalar-first quaternions (tuples of 4)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def ignition_attitude(flight_path_angle, heading, latitude, longitude, pitch=0.0, yaw=0.0):
    """The attitude at ignition as the quaternion body -> inertial, scalar first (qw, qx, qy, qz).

    Parameters
    ----------
    flight_path_angle, heading, latitude, longitude : [rad], of the ignition state (as in
        ``ignition_state``).
    pitch : [rad], body x above the velocity in its vertical plane (up positive).
    yaw : [rad], then to the right of it, about the local vertical.

    Returns
    -------
    quaternion : 4-vector [-], unit norm. Body x has elevation ``flight_path_angle + pitch`` and
        heading ``heading + yaw``; body z is local down perpendicular to body x; body y = z x x is
        horizontal, to the right.

    Notes
    -----
    The product of four axis rotations (docs/orbit.md): the north-east-down axes at (0, 0) are the
    inertial axes turned by -90 deg about y; at (latitude, longitude) they are further turned by
    -latitude about y and longitude about z; the body is then turned by the 3-2-1 Euler angles
    (heading + yaw about down, elevation about the new east, no roll):
    ``q = q_z(lon) (x) q_y(-(lat + pi/2)) (x) q_z(heading + yaw) (x) q_y(flight_path_angle + pitch)``.
    """
    m = _lib(flight_path_angle, heading, latitude, longitude, pitch, yaw)

    def about_y(angle):
        return (m.cos(0.5 * angle), 0.0, m.sin(0.5 * angle), 0.0)

    def about_z(angle):
        return (m.cos(0.5 * angle), 0.0, 0.0, m.sin(0.5 * angle))

    q = _qmul(about_z(longitude), about_y(-(latitude + 0.5 * math.pi)))
    q = _qmul(q, about_z(heading + yaw))
    q = _qmul(q, about_y(flight_path_angle + pitch))
    return _vector(*q)


def quaternion_matrix(q):
    """The rotation matrix R(q) of a quaternion body -> inertial, scalar first [-].

    Returns
    -------
    matrix : 3 x 3 (NumPy array, or CasADi matrix when ``q`` is symbolic), divided by |q|^2 as
        ``models.sixdof_equations.rotate`` does; its columns are the body x, y, z axes in the
        inertial frame.
    """
    w, x, y, z = (q[0], q[1], q[2], q[3])
    s = 2.0 / (w * w + x * x + y * y + z * z)
    rows = ((1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)),
            (s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)),
            (s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)))
    if _symbolic(w, x, y, z):
        return ca.vertcat(*(ca.horzcat(*row) for row in rows))
    return np.array([[float(v) for v in row] for row in rows])


def attitude_matrix(flight_path_angle, heading, latitude, longitude, pitch=0.0, yaw=0.0):
    """The attitude at ignition as a rotation matrix body -> inertial [-]: columns body x, y, z
    in the inertial frame (``ignition_attitude`` gives the arguments and the convention)."""
    return quaternion_matrix(ignition_attitude(flight_path_angle, heading, latitude, longitude,
                                               pitch, yaw))


@dataclass(frozen=True)
class Ignition:
    """The state and attitude at ignition of a problem's trajectory, inertial frame [SI]."""

    position: np.ndarray  # (3,) [m]
    velocity: np.ndarray  # (3,) [m/s]
    quaternion: np.ndarray  # (4,) body -> inertial, scalar first [-]
    attitude_matrix: np.ndarray  # (3, 3) body -> inertial: columns body x, y, z [-]
    body: Body
    j2: bool  # the J2 term is in the field


def ignition(spec) -> Ignition:
    """The ignition state and attitude of a ``trajectory_spec.TrajectorySpec`` (a problem's
    ``trajectory`` section) [SI, inertial frame]."""
    g, a = spec.ignition, spec.attitude
    r, v = ignition_state(g.altitude, g.speed, g.flight_path_angle, g.heading, g.latitude,
                          g.longitude, spec.body)
    q = ignition_attitude(g.flight_path_angle, g.heading, g.latitude, g.longitude, a.pitch, a.yaw)
    return Ignition(position=r, velocity=v, quaternion=q, attitude_matrix=quaternion_matrix(q),
                    body=resolve_body(spec.body), j2=spec.j2)


# ----------------------------------------------------------------------------------------------
# Gravity


def gravity_acceleration(r, body: str | Body = "earth", j2: bool = False):
    """The gravitational acceleration at ``r`` [m/s^2], inertial frame.

    Parameters
    ----------
    r : position [m], inertial frame: a 3-vector, a (3, N) array, or a CasADi 3-vector.
    body : name in ``options.BODIES`` or a ``Body``.
    j2 : add the zonal J2 term.

    Returns
    -------
    acceleration : same form as ``r`` [m/s^2]:
        ``-mu r / |r|^3`` plus, with ``j2``, ``-(3/2) J2 mu R^2 / |r|^5 (x (1 - 5 z^2/r^2),
        y (1 - 5 z^2/r^2), z (3 - 5 z^2/r^2))``, minus the gradient of ``gravity_potential``
        (Vallado ch. 8; Curtis, the chapter on perturbations). The frame is not rotating, but the
        J2 field is axisymmetric about z, the pole: the body-fixed formula holds in it unchanged.
    """
    b = resolve_body(body)
    x, y, z = _components(r)
    m = _lib(x, y, z)
    r2 = x * x + y * y + z * z
    rn = m.sqrt(r2)
    k = -b.mu / (r2 * rn)
    ax, ay, az = k * x, k * y, k * z
    if j2:
        f = -1.5 * b.j2 * b.mu * b.equatorial_radius**2 / (r2 * r2 * rn)
        s = 5.0 * z * z / r2
        ax, ay, az = ax + f * x * (1.0 - s), ay + f * y * (1.0 - s), az + f * z * (3.0 - s)
    return _vector(ax, ay, az)


def gravity_potential(r, body: str | Body = "earth", j2: bool = False):
    """The gravitational potential U at ``r`` [m^2/s^2], with ``acceleration = -grad U``:
    ``-mu/r``, plus with ``j2`` ``mu J2 R^2 (3 z^2/r^2 - 1) / (2 r^3)`` (the degree-2 zonal term,
    Vallado ch. 8). ``r`` as in ``gravity_acceleration``."""
    b = resolve_body(body)
    x, y, z = _components(r)
    m = _lib(x, y, z)
    r2 = x * x + y * y + z * z
    rn = m.sqrt(r2)
    u = -b.mu / rn
    if j2:
        u = u + b.mu * b.j2 * b.equatorial_radius**2 * (3.0 * z * z / r2 - 1.0) / (2.0 * r2 * rn)
    return u


def specific_energy(r, v, body: str | Body = "earth", j2: bool = False):
    """Specific mechanical energy ``|v|^2 / 2 + U(r)`` [J/kg = m^2/s^2], conserved by a coast in
    the field of ``gravity_acceleration`` (with ``j2`` the J2 potential included)."""
    vx, vy, vz = _components(v)
    return 0.5 * (vx * vx + vy * vy + vz * vz) + gravity_potential(r, body, j2)


# ----------------------------------------------------------------------------------------------
# Osculating elements


def _element_expressions(r, v, mu: float, radius: float) -> dict:
    """The smooth element quantities of ``SMOOTH_ELEMENT_NAMES`` from (r, v), one formula for
    floats and CasADi symbols (Vallado algorithm 9; Curtis algorithm 4.2; docs/orbit.md).

    The angles are atan2 forms, accurate everywhere and smooth wherever they are defined, in
    (-pi, pi]: i = atan2(|h_xy|, h_z); RAAN = atan2(h_x, -h_y) (node n = z x h); the argument of
    latitude u = atan2(r_z h, r.n) and the argument of perigee atan2(e_z h, e.n) (since r_z =
    r sin i sin u and |n| = h sin i); the true anomaly atan2(h (r.v), h^2 - mu r) (from
    e cos(nu) = p/r - 1 and e sin(nu) = h (r.v) / (mu r)); the flight-path angle atan2(r.v, h).
    """
    rx, ry, rz = _components(r)
    vx, vy, vz = _components(v)
    m = _lib(rx, ry, rz, vx, vy, vz)
    rn = m.sqrt(rx * rx + ry * ry + rz * rz)
    v2 = vx * vx + vy * vy + vz * vz
    rv = rx * vx + ry * vy + rz * vz
    hx, hy, hz = ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx
    hxy2 = hx * hx + hy * hy
    h = m.sqrt(hxy2 + hz * hz)
    energy = 0.5 * v2 - mu / rn
    # e = ((v^2 - mu/r) r - (r.v) v) / mu, the eccentricity vector (Vallado algorithm 9)
    c = v2 - mu / rn
    ex, ey, ez = (c * rx - rv * vx) / mu, (c * ry - rv * vy) / mu, (c * rz - rv * vz) / mu
    e = m.sqrt(ex * ex + ey * ey + ez * ez)
    p = h * h / mu  # semi-latus rectum
    rp, ra = p / (1.0 + e), p / (1.0 - e)  # a (1 -+ e), well conditioned at small e
    nx, ny = -hy, hx  # the node vector z x h
    return {
        "semi_major_axis_m": -mu / (2.0 * energy),
        "specific_energy_m2_s2": energy,
        "c3_m2_s2": 2.0 * energy,
        "angular_momentum_m2_s": h,
        "eccentricity": e, "eccentricity_x": ex, "eccentricity_y": ey, "eccentricity_z": ez,
        "perigee_radius_m": rp, "apogee_radius_m": ra,
        "perigee_altitude_m": rp - radius, "apogee_altitude_m": ra - radius,
        "inclination_rad": m.atan2(m.sqrt(hxy2), hz),
        "raan_rad": m.atan2(ny, nx),
        "argument_of_perigee_rad": m.atan2(ez * h, ex * nx + ey * ny),
        "true_anomaly_rad": m.atan2(h * rv, h * h - mu * rn),
        "argument_of_latitude_rad": m.atan2(rz * h, rx * nx + ry * ny),
        "flight_path_angle_rad": m.atan2(rv, h),
        "radius_m": rn,
        "speed_m_s": m.sqrt(v2),
    }


@lru_cache(maxsize=8)
def element_function(body: str | Body = "earth") -> ca.Function:
    """The CasADi function from a burnout state to the smooth element quantities.

    ``spinopt_orbit_elements(r_m[3], v_m_s[3]) -> (one scalar output per SMOOTH_ELEMENT_NAMES)``,
    inertial frame, SI (each output's name carries its unit). Evaluate with floats or call it on
    symbols; ``.map(N)`` evaluates N states at once.

    Each output is differentiable wherever it is defined, except at the degenerate orbits: the
    eccentricity (a vector norm) and whatever depends on its direction (perigee and apogee radii
    and altitudes, argument of perigee, true anomaly) have a cone at e = 0, so at an exactly
    circular burnout their derivatives are undefined and a first-order map is valid only for
    deviations that are small beside e; the eccentricity components ``eccentricity_x/y/z`` stay
    smooth there. The inclination has a cone at i = 0 and 180 deg, the RAAN and argument of
    latitude are undefined there; the semi-major axis is infinite at C3 = 0 (the energy and C3 are
    smooth everywhere). For an escape orbit (C3 > 0) the semi-major axis is negative and the
    "apogee" outputs are the formula p / (1 - e), not an apogee. Angles in (-pi, pi].
    """
    b = resolve_body(body)
    r, v = ca.SX.sym("r", 3), ca.SX.sym("v", 3)
    out = _element_expressions(r, v, b.mu, b.equatorial_radius)
    return ca.Function("spinopt_orbit_elements", [r, v], [out[k] for k in SMOOTH_ELEMENT_NAMES],
                       ["r_m", "v_m_s"], list(SMOOTH_ELEMENT_NAMES))


@lru_cache(maxsize=8)
def element_jacobian_function(body: str | Body = "earth") -> ca.Function:
    """The smooth element quantities and their exact Jacobian with respect to the burnout state.

    ``spinopt_orbit_element_jacobian(r_m[3], v_m_s[3]) -> (elements[n], jacobian[n x 6])``: the
    rows follow ``SMOOTH_ELEMENT_NAMES`` (their units), the columns ``BURNOUT_STATE_NAMES``
    (x, y, z [m], vx, vy, vz [m/s]), inertial frame; the Jacobian is CasADi's algorithmic
    derivative of ``element_function``, exact to rounding (its validity at degenerate orbits:
    ``element_function``). A burnout velocity deviation dv maps to element deviations
    ``jacobian[:, 3:] @ dv`` to first order.
    """
    b = resolve_body(body)
    r, v = ca.SX.sym("r", 3), ca.SX.sym("v", 3)
    out = _element_expressions(r, v, b.mu, b.equatorial_radius)
    elements = ca.vertcat(*(out[k] for k in SMOOTH_ELEMENT_NAMES))
    jac = ca.jacobian(elements, ca.vertcat(r, v))
    return ca.Function("spinopt_orbit_element_jacobian", [r, v], [elements, jac],
                       ["r_m", "v_m_s"], ["elements", "jacobian"])


def orbital_elements(r, v, body: str | Body = "earth") -> OrbitalElements:
    """The osculating orbit of the state (r, v) about ``body`` (Vallado RV2COE, algorithm 9;
    Curtis algorithm 4.2).

    Parameters
    ----------
    r : position [m], inertial frame (3-vector).
    v : velocity [m/s], inertial frame (3-vector).
    body : name in ``options.BODIES`` or a ``Body`` (its mu and equatorial radius; J2 does not
        enter osculating elements).

    Returns
    -------
    OrbitalElements : SI; undefined quantities ``None`` with a note (the tolerances
        ``ECCENTRICITY_TOL``, ``INCLINATION_TOL``, ``PARABOLIC_TOL``).

    Raises
    ------
    SpinoptError : a state that is not finite, at the centre, or rectilinear (r parallel to v:
        no orbital plane).
    """
    b = resolve_body(body)
    r = np.asarray(r, dtype=float).reshape(3)
    v = np.asarray(v, dtype=float).reshape(3)
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(v))):
        raise SpinoptError(f"the state must be finite; got r = {r} m, v = {v} m/s", argument="state")
    rn, vn = float(np.linalg.norm(r)), float(np.linalg.norm(v))
    if rn == 0.0:
        raise SpinoptError("the position is the body's centre: no orbit", argument="state")
    with np.errstate(divide="ignore", invalid="ignore"):  # a parabola's 1/(1 - e): not used then
        s = {k: float(x) for k, x in _element_expressions(r, v, b.mu, b.equatorial_radius).items()}
    h = s["angular_momentum_m2_s"]
    if not h > RECTILINEAR_TOL * rn * vn:
        raise SpinoptError(f"the state is rectilinear (velocity along the radius, h = {h:.3g} m^2/s): "
                           "it has no orbital plane and no elements", argument="state")
    e, i = s["eccentricity"], s["inclination_rad"]
    notes = []
    parabolic = abs(1.0 - e) < PARABOLIC_TOL
    escape = not parabolic and s["c3_m2_s2"] > 0.0
    circular = e < ECCENTRICITY_TOL
    equatorial = i < INCLINATION_TOL or math.pi - i < INCLINATION_TOL
    a = None if parabolic else s["semi_major_axis_m"]
    if parabolic:
        notes.append(f"parabolic (|1 - e| = {abs(1.0 - e):.2g} < {PARABOLIC_TOL:g}): no semi-major "
                     "axis, apogee or period")
    elif escape:
        notes.append("escape orbit (hyperbolic, C3 > 0): no apogee and no period; the semi-major "
                     "axis is negative")
    bound = not (parabolic or escape)
    ra = s["apogee_radius_m"] if bound else None
    if circular:
        notes.append(f"circular (e = {e:.2g} < {ECCENTRICITY_TOL:g}): argument of perigee and true "
                     "anomaly undefined; " + ("the true longitude locates the state" if equatorial
                                              else "the argument of latitude locates the state"))
    if equatorial:
        notes.append(f"equatorial (i within {INCLINATION_TOL:g} rad of 0 or 180 deg): RAAN and "
                     "argument of perigee undefined; " + (
                         "see the true longitude" if circular else "see the longitude of perigee"))
    if s["perigee_altitude_m"] < 0.0:
        notes.append("the perigee is below the surface: the orbit meets the body")
    # Vallado's conventions for the equatorial angles: from +x, in the direction of motion
    retro = i > 0.5 * math.pi
    sign = -1.0 if retro else 1.0
    true_longitude = (full_turn(math.atan2(sign * r[1], r[0]))
                      if equatorial and circular else None)
    longitude_of_perigee = (full_turn(math.atan2(sign * s["eccentricity_y"], s["eccentricity_x"]))
                            if equatorial and not circular else None)
    return OrbitalElements(
        semi_major_axis=a,
        eccentricity=e,
        inclination=i,
        raan=None if equatorial else full_turn(s["raan_rad"]),
        argument_of_perigee=None if equatorial or circular else full_turn(s["argument_of_perigee_rad"]),
        true_anomaly=None if circular else full_turn(s["true_anomaly_rad"]),
        perigee_altitude=s["perigee_altitude_m"],
        apogee_altitude=None if ra is None else ra - b.equatorial_radius,
        period=2.0 * math.pi * math.sqrt(a**3 / b.mu) if bound else None,
        flight_path_angle=s["flight_path_angle_rad"],
        c3=s["c3_m2_s2"],
        perigee_radius=s["perigee_radius_m"],
        apogee_radius=ra,
        specific_energy=s["specific_energy_m2_s2"],
        angular_momentum=h,
        argument_of_latitude=None if equatorial else full_turn(s["argument_of_latitude_rad"]),
        true_longitude=true_longitude,
        longitude_of_perigee=longitude_of_perigee,
        body=b.name,
        notes=tuple(notes),
    )
