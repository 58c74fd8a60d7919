"""The fields the 6-DOF flies in, and the ignition state it may start from.

One 6-DOF (``models.sixdof.SixDof``) flies every burn; what differs is the field and where the
burn starts (Orekit's numerical propagator with a list of force models, GMAT's finite burn):

- ``UniformField(g)``: a uniform field [m/s^2] (``UniformField((0, 0, 0))``, ``NO_FIELD``, for
  none): the burn of a problem without a ``trajectory`` section, in reference axes from the
  origin along +x (``initial_state``), sigma from the closed-form undisturbed velocity
  (``sixdof_reference.reference_velocity``). The equations get the three numbers, so the
  compiled arithmetic is the uniform-gravity burn's and nothing else.
- ``CentralField(body)``, ``CentralField(body, j2=True)``: the inverse-square field of a body of
  ``options.BODIES``, plus J2 when asked (docs/orbit.md, docs/injection.md). The state is then
  inertial (the body-centred frame of ``models.orbit``), the translation feels the field at the
  stage's own position, and the error estimate carries the velocity the field gave
  (``sixdof_error``).

In either field a burn may start from an ignition state given at run time, one column of
``ORBIT_INPUTS`` a sample: the ignition position, velocity and attitude (``IGNITION_NAMES``,
``orbit_initial_state``), and the undisturbed burnout velocity sigma is measured from (integrated
by ``sixdof_reference.UndisturbedBurn``). So a design step or a Monte Carlo sample with another
ignition state or attitude compiles nothing. In a field of position the ignition is needed: the
closed-form undisturbed velocity holds in a uniform field only.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..options import BODIES
from ..vehicle import PARAM_INDEX, SCALE_INDEX, Vehicle
from .orbit import gravity_acceleration, ignition

# The run-time ignition of one sample: position [m], velocity [m/s] (inertial), the attitude
# quaternion body -> inertial (scalar first)
IGNITION_NAMES = ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz")
N_IGNITION = len(IGNITION_NAMES)
# A burn's run-time input per sample when it starts from an ignition: the ignition, then the
# undisturbed burnout velocity [m/s, inertial] sigma is measured from
ORBIT_INPUTS = IGNITION_NAMES + ("vx_undisturbed", "vy_undisturbed", "vz_undisturbed")
N_ORBIT_INPUTS = len(ORBIT_INPUTS)


@dataclass(frozen=True)
class UniformField:
    """A uniform field [m/s^2] (reference axes, or inertial from an ignition state)."""

    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    uniform = True

    def __post_init__(self):
        object.__setattr__(self, "gravity", tuple(float(g) for g in self.gravity))

    def acceleration(self, r):
        return ca.DM(self.gravity)

    def equations(self):
        """What ``sixdof_equations.VehicleModel`` takes for this field: the three numbers, so the
        burn's arithmetic is the uniform-gravity burn's."""
        return self.gravity


@dataclass(frozen=True)
class CentralField:
    """The field of a body of ``options.BODIES``: inverse square, plus J2 with ``j2``
    (``orbit.gravity_acceleration``). Its repr names the constants, so a compiled burn's cache key
    changes with them."""

    body: str
    j2: bool = False
    uniform = False

    def acceleration(self, r):
        return gravity_acceleration(r, self.body, self.j2)

    def equations(self):
        """What ``sixdof_equations.VehicleModel`` takes for this field: the field itself (its
        ``acceleration(r)`` of the position)."""
        return self

    def __repr__(self) -> str:
        b = BODIES[self.body]
        return (f"CentralField(body={self.body!r}, j2={self.j2}, mu={b.mu!r}, "
                f"radius={b.equatorial_radius!r}" + (f", J2={b.j2!r})" if self.j2 else ")"))


NO_FIELD = UniformField((0.0, 0.0, 0.0))


def as_field(gravity) -> UniformField | CentralField:
    """A field of ``gravity``: a field as it is, three numbers [m/s^2] as a ``UniformField``."""
    if isinstance(gravity, (UniformField, CentralField)):
        return gravity
    return UniformField(tuple(gravity))


def equation_gravity(gravity):
    """What the equations take for a field or three numbers (``UniformField.equations``)."""
    return as_field(gravity).equations()


def field_of(trajectory) -> CentralField:
    """The field of a problem's ``trajectory`` (``trajectory_spec.TrajectorySpec``)."""
    return CentralField(trajectory.body, bool(trajectory.j2))


def ignition_row(trajectory) -> np.ndarray:
    """The ``IGNITION_NAMES`` row (10,) of a problem's ``trajectory`` (``orbit.ignition``)."""
    ig = ignition(trajectory)
    return np.concatenate([ig.position, ig.velocity, ig.quaternion])


def initial_state(vehicle: Vehicle, params, scales=None):
    """x(0) without an ignition state: at the origin, V0 along +x, body = reference axes,
    omega = (p0, 0, 0) + q0 e(phi)."""
    p0 = params[PARAM_INDEX["spin_rate"]]
    q0 = params[PARAM_INDEX["initial_pitch_rate"]]
    phi = params[PARAM_INDEX["initial_pitch_rate_azimuth"]]
    v0 = vehicle.initial_speed
    if scales is not None:
        v0 = v0 * scales[SCALE_INDEX["initial_speed"]]
    return ca.vertcat(0, 0, 0, v0, 0, 0, 1, 0, 0, 0, p0, q0 * ca.cos(phi), q0 * ca.sin(phi))


def orbit_initial_state(params, scales, ignition):
    """x(0) from an ignition state: its position, velocity (times the initial-speed scale) and
    attitude, body rates ``(p0, 0, 0) + q0 e(phi)`` as without one."""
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
