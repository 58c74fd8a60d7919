"""Equations of the 6-DOF with run-time vehicle scales, in body variables and with the spin taken out.

The rigid body of docs/models.md, the 6-DOF (``models.sixdof`` has the state, the conventions and the
integrators): ``VehicleModel`` forms forces, moments and mass properties of one vehicle for
symbolic parameters and scales; ``body_axes_rhs`` is d(state)/dt in the state's own variables and
``nonrolling_rhs`` the same motion in variables that roll with the spin (method
``dp5_nonrolling``). Both are CasADi expressions built once per compiled block.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..options import JET_DAMPING_MODELS, ROLL_MODELS
from ..vehicle import (  # noqa: F401  (the scale tables: part of this module's interface)
    HINGE_LIMIT, N_SCALES, NOMINAL_SCALES, PARAM_INDEX, PARAM_NAMES, SCALE_INDEX, SCALE_NAMES, Profile,
    Vehicle, unit_vector,
)


# The 6-DOF's state (models.sixdof): position and velocity in reference axes [m, m/s], the attitude
# quaternion body -> reference (scalar first), body rates (p, q, r) [rad/s].
STATE_NAMES = ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "p", "q", "r")
STATE_UNITS = ("m",) * 3 + ("m/s",) * 3 + ("1",) * 4 + ("rad/s",) * 3
N_STATES = len(STATE_NAMES)
N_PARAMS = len(PARAM_NAMES)



def reciprocal(x):
    """1/x, formed so that CasADi keeps it as one division.

    CasADi rewrites ``y * (1/x)`` as ``y / x``, which turns one division and several products into
    several divisions (the slowest arithmetic in the generated code); ``2 / (2 x)`` is not rewritten.
    """
    return 2.0 / (2.0 * x)


class Stretched:
    """``scale * profile(t / time_scale)``, written as ``A + B t + sum_k C_k max(t - t'_k, 0)``.

    The coefficients depend only on the scales, so in a compiled block they are computed once and
    every stage costs a multiply-add per segment. Same linear extension as ``Profile.__call__``. A
    table longer than ``vehicle.HINGE_LIMIT`` is looked up instead (``Profile.__call__`` at the
    scaled time), so a long table costs a binary search per stage, not a term per row.
    """

    def __init__(self, profile: Profile, scale, time_scale):
        s = profile.slopes()
        inv_ts = 1.0 / time_scale
        self.lookup = (profile, scale, inv_ts) if len(profile.times) > HINGE_LIMIT + 1 else None
        self.a = scale * (profile.values[0] - s[0] * profile.times[0])
        self.b = scale * s[0] * inv_ts if s[0] != 0.0 else 0.0
        self.hinges = [(scale * (s[k] - s[k - 1]) * inv_ts, time_scale * profile.times[k])
                       for k in range(1, len(s)) if s[k] != s[k - 1]]

    def __call__(self, t):
        if self.lookup is not None:
            profile, scale, inv_ts = self.lookup
            return scale * profile(t * inv_ts)
        out = self.a + self.b * t  # b may be the float 0, whose product CasADi drops
        for c, tk in self.hinges:
            out = out + c * ca.fmax(t - tk, 0.0)
        return out

    def rate(self, t):
        """d/dt [unit per s], piecewise constant (right-continuous), like ``Profile.rate``;
        ``t`` may be a ``StepSpan``: then the rate a fixed step sees (``step_rate``)."""
        if isinstance(t, StepSpan):
            return self.step_rate(t)
        if self.lookup is not None:
            profile, scale, inv_ts = self.lookup
            return scale * inv_ts * profile.rate(t * inv_ts)
        out = self.b + 0.0 * t
        for c, tk in self.hinges:
            out = out + c * ca.if_else(t >= tk, 1.0, 0.0)
        return out

    def step_rate(self, span: "StepSpan"):
        """The rate every stage of one fixed step sees.

        A short table's breakpoints are all step boundaries (``sixdof_schedule``), so its rate at
        the step's midpoint is the rate of the whole step. A long table's rows need not all be
        boundaries: it gets its mean rate over the step, ``(P(t0 + h) - P(t0)) / h`` from the
        values at the step's ends (which the stages compute anyway), so a row inside the step
        costs a second-order error rather than the first-order one of a rate that jumps there.
        """
        if self.lookup is None:
            return self.rate(span.t0 + 0.5 * span.h)
        return (self(span.t0 + span.h) - self(span.t0)) * reciprocal(span.h)


@dataclass(frozen=True)
class StepSpan:
    """One fixed step, ``[t0, t0 + h]`` (CasADi expressions): where a step's profile rates come
    from (``Stretched.step_rate``)."""

    t0: object
    h: object


@dataclass
class Props:
    """What the equations need at one stage time (CasADi expressions)."""

    thrust: object  # T [N]
    mass: object  # m [kg]
    roll_inertia: object  # I_x [kg m^2]
    transverse_inertia: object  # I [kg m^2]
    damping: object  # c' [N m s]
    moment: tuple  # M_b [N m], body axes
    roll_damping: object = 0.0  # c'_x [N m s] with roll "free"
    roll_torque: object = 0.0  # [N m] about +x with roll "free"
    mdot: object = 0.0  # propellant outflow [kg/s] where the options need it
    exit_point: tuple = (0.0, 0.0, 0.0)  # nozzle exit from the cg, body axes [m]


class VehicleModel:
    """Forces, moments and mass properties of one vehicle for symbolic params and scales.

    Built once per compiled block: everything that depends only on the parameters and scales
    (trigonometry of the disturbances, profile coefficients, J_xe) is formed here, once.
    """

    def __init__(self, vehicle: Vehicle, gravity, params, scales=None):
        if vehicle.jet_damping not in JET_DAMPING_MODELS:
            raise ValueError(f"jet_damping must be one of {', '.join(JET_DAMPING_MODELS)}, "
                             f"not {vehicle.jet_damping!r}")
        s = NOMINAL_SCALES if scales is None else [scales[i] for i in range(N_SCALES)]
        ts = s[SCALE_INDEX["burn_time"]]
        self.vehicle = vehicle
        # ``gravity``: a uniform field [m/s^2] (3 numbers), or a field of position with an
        # ``acceleration(r)`` method (``sixdof_fields.CentralField``: the orbit-aware burn)
        self.field = gravity if hasattr(gravity, "acceleration") else None
        self.gravity = ca.DM(gravity) if self.field is None else None
        self.spin = params[PARAM_INDEX["spin_rate"]]
        self.thrust = Stretched(vehicle.thrust, s[SCALE_INDEX["thrust"]], ts)
        self.mass = Stretched(vehicle.mass, s[SCALE_INDEX["mass"]], ts)
        self.roll_inertia = Stretched(vehicle.roll_inertia, s[SCALE_INDEX["roll_inertia"]], ts)
        self.transverse_inertia = Stretched(vehicle.transverse_inertia,
                                             s[SCALE_INDEX["transverse_inertia"]], ts)
        self.arm = Stretched(vehicle.nozzle_distance, s[SCALE_INDEX["nozzle_distance"]], ts)
        if vehicle.jet_damping == "coefficient":  # a given c'(t): stretched in time, not scaled
            self.coefficient = Stretched(vehicle.jet_damping_coefficient, 1.0, ts)
        if vehicle.roll not in ROLL_MODELS:
            raise ValueError(f"roll must be one of {', '.join(ROLL_MODELS)}, not {vehicle.roll!r}")
        self.free_roll = vehicle.roll == "free"
        self.roll_torque = (Stretched(vehicle.roll_torque, 1.0, ts)
                            if self.free_roll and vehicle.roll_torque is not None else None)
        self.coriolis = bool(vehicle.jet_coriolis)

        delta = params[PARAM_INDEX["thrust_misalignment"]]
        phi_delta = params[PARAM_INDEX["thrust_misalignment_azimuth"]]
        offset = params[PARAM_INDEX["thrust_offset"]]
        phi_offset = params[PARAM_INDEX["thrust_offset_azimuth"]]
        eps = params[PARAM_INDEX["principal_axis_misalignment"]]
        phi_eps = params[PARAM_INDEX["principal_axis_misalignment_azimuth"]]
        # Thrust direction in body axes (docs/conventions.md), and M_b = r x F_b per unit
        # thrust with r = (-l, 0, 0) + d e(phi_d): l (-x cross f) + d (e cross f).
        f = ca.vertcat(ca.cos(delta), 0, 0) + ca.sin(delta) * unit_vector(phi_delta)
        self.direction = (f[0], f[1], f[2])
        self.moment_per_arm = (0.0, f[2], -f[1])
        m2 = ca.cross(offset * unit_vector(phi_offset), f)
        self.moment_offset = (m2[0], m2[1], m2[2])
        # The nozzle-exit point per unit arm and its offset part, for the jet Coriolis force.
        e_d = offset * unit_vector(phi_offset)
        self.exit_offset = (e_d[0], e_d[1], e_d[2])
        # Thrust-offset drift D at phi_D: the thrust point moves by b(t) D e(phi_D), b the burned
        # fraction (m(0) - m(t)) / (m(0) - m(t_b)), from the scaled mass the props form anyway
        # (invariant under the mass scale); a stage that burns no mass does not drift.
        drift = params[PARAM_INDEX["thrust_offset_drift"]] * unit_vector(params[PARAM_INDEX["thrust_offset_drift_azimuth"]])
        m3 = ca.cross(drift, f)
        self.moment_drift = (m3[0], m3[1], m3[2])
        self.exit_drift = (drift[0], drift[1], drift[2])
        m0, mb = vehicle.mass.initial, float(vehicle.mass(vehicle.burn_time))
        sm = s[SCALE_INDEX["mass"]]
        self.drift_start = sm * m0
        self.drift_per_kg = reciprocal(sm * (m0 - mb)) if m0 != mb else None
        # J_xe (R-110 eq. 31) from the scaled inertias at ignition, as Vehicle.product_of_inertia.
        ix0 = s[SCALE_INDEX["roll_inertia"]] * vehicle.roll_inertia.initial
        i0 = s[SCALE_INDEX["transverse_inertia"]] * vehicle.transverse_inertia.initial
        self.jxe = 0.5 * (ix0 - i0) * ca.tan(2.0 * eps)
        self.ce, self.se = ca.cos(phi_eps), ca.sin(phi_eps)
        self.jxe_ce, self.jxe_se = self.jxe * self.ce, self.jxe * self.se

    def gravity_at(self, position):
        """The gravitational acceleration at ``position`` [m/s^2, reference axes]: the uniform
        field itself (the same expression as before there was a field), or the field's
        ``acceleration`` of the position."""
        if self.field is None:
            return self.gravity
        return self.field.acceleration(position)

    def props(self, t, rate_time=None) -> Props:
        """Mass properties, damping and moment at ``t`` [s]; profile rates at ``rate_time``.

        The rates (mdot, dI/dt in the mass-flow damping) jump at table breakpoints. A fixed step
        passes its ``StepSpan`` as ``rate_time`` so all its stages see one rate
        (``Stretched.step_rate``): evaluated at each stage time, the last stage of the step ending
        on a breakpoint sees the next segment's rate, or not, by rounding of t, and the method
        drops to first order (measured: sigma 3e-4 off at 5 steps a turn, halving per doubling).
        """
        rate_time = t if rate_time is None else rate_time
        thrust, arm = self.thrust(t), self.arm(t)
        it = self.transverse_inertia(t)
        v = self.vehicle
        if v.jet_damping == "none":
            damping = 0.0
        elif v.jet_damping == "coefficient":
            damping = self.coefficient(t)
        else:  # mass_flow: c' = mdot (l^2 + r_n^2/4) + dI/dt (docs/conventions.md, jet damping)
            damping = -self.mass.rate(rate_time) * (arm * arm + v.nozzle_exit_radius**2 / 4.0) + \
                self.transverse_inertia.rate(rate_time)
        mass = self.mass(t)
        burned = 0.0 if self.drift_per_kg is None else (self.drift_start - mass) * self.drift_per_kg
        moment = tuple(thrust * (arm * a + b + burned * c)
                       for a, b, c in zip(self.moment_per_arm, self.moment_offset, self.moment_drift))
        roll_damping, roll_torque, mdot = 0.0, 0.0, 0.0
        if self.free_roll:  # c'_x = mdot r_n^2 / 2 + dI_x/dt (Vehicle.roll_damping_coefficient)
            mdot = -self.mass.rate(rate_time)
            roll_damping = mdot * v.nozzle_exit_radius**2 / 2.0 + self.roll_inertia.rate(rate_time)
            if self.roll_torque is not None:
                roll_torque = self.roll_torque(t)
        if self.coriolis and not self.free_roll:
            mdot = -self.mass.rate(rate_time)
        exit_point = tuple(e + burned * k for e, k in
                           zip((-arm + self.exit_offset[0], self.exit_offset[1], self.exit_offset[2]), self.exit_drift))
        return Props(thrust, mass, self.roll_inertia(t), it, damping, moment,
                     roll_damping, roll_torque, mdot, exit_point)

    def coriolis_force(self, pr: Props, p, q, r):
        """The jet Coriolis force in body axes [N]: ``-2 mdot omega x r_e`` with ``r_e`` the
        nozzle-exit point from the cg (docs/conventions.md, options); zero when not asked for."""
        if not self.coriolis:
            return (0.0, 0.0, 0.0)
        ex, ey, ez = pr.exit_point
        k = -2.0 * pr.mdot
        return (k * (q * ez - r * ey), k * (r * ex - p * ez), k * (p * ey - q * ex))

    def rate_derivative(self, pr: Props, p, q, r):
        """d(p, q, r)/dt [rad/s^2] from J domega/dt = M_b - omega x (J omega) - C omega."""
        ix, it, a = pr.roll_inertia, pr.transverse_inertia, self.jxe
        # J omega with J = diag(Ix, I, I) + a (x e^T + e x^T), e = (0, ce, se).
        hx = ix * p + a * (self.ce * q + self.se * r)
        hy = self.jxe_ce * p + it * q
        hz = self.jxe_se * p + it * r
        m = pr.moment
        bx = m[0] + pr.roll_torque - (q * hz - r * hy) - pr.roll_damping * p
        by = m[1] - (r * hx - p * hz) - pr.damping * q
        bz = m[2] - (p * hy - q * hx) - pr.damping * r
        # Solve J dw = b by the Schur complement of the transverse block (I times identity):
        # S = Ix - a^2 / I, exact for any a, and cheaper in generated code than a general solve.
        inv_it = reciprocal(it)
        dp = (bx - a * inv_it * (self.ce * by + self.se * bz)) * reciprocal(ix - a * a * inv_it)
        dq = (by - self.jxe_ce * dp) * inv_it
        dr = (bz - self.jxe_se * dp) * inv_it
        return dp, dq, dr


def rotate(qw, qx, qy, qz, v):
    """R(q) v for a quaternion body -> reference (scalar first), divided by |q|^2.

    The division keeps it a rotation while the integrator lets the norm drift (by about 1e-6 over a
    burn at the default steps): the drift then cannot scale the thrust.
    ``R v = v + s (w (u x v) + u x (u x v))``, ``s = 2 / |q|^2``, ``u = (qx, qy, qz)``.
    """
    s = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
    cx, cy, cz = qy * v[2] - qz * v[1], qz * v[0] - qx * v[2], qx * v[1] - qy * v[0]
    dx, dy, dz = qy * cz - qz * cy, qz * cx - qx * cz, qx * cy - qy * cx
    return (v[0] + s * (qw * cx + dx), v[1] + s * (qw * cy + dy), v[2] + s * (qw * cz + dz))


def quaternion_rate(qw, qx, qy, qz, wx, wy, wz):
    """dq/dt = q (x) (0, omega) / 2, omega in the quaternion's own (moving) axes."""
    wx, wy, wz = 0.5 * wx, 0.5 * wy, 0.5 * wz
    return (-qx * wx - qy * wy - qz * wz,
            qw * wx + qy * wz - qz * wy,
            qw * wy + qz * wx - qx * wz,
            qw * wz + qx * wy - qy * wx)


def body_axes_rhs(model: VehicleModel, t, x, rate_time=None):
    """d(state)/dt in the state's own variables [SI] (method rk4); ``rate_time``: ``VehicleModel.props``."""
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    p, q, r = x[10], x[11], x[12]
    pr = model.props(t, rate_time)
    dp, dq, dr = model.rate_derivative(pr, p, q, r)
    acc = pr.thrust / pr.mass
    force = [acc * f for f in model.direction]
    if model.coriolis:
        inv_m = reciprocal(pr.mass)
        force = [a + c * inv_m for a, c in zip(force, model.coriolis_force(pr, p, q, r))]
    dv = rotate(qw, qx, qy, qz, force)
    dquat = quaternion_rate(qw, qx, qy, qz, p, q, r)
    return ca.vertcat(x[3:6], ca.vertcat(*dv) + model.gravity_at(x[0:3]), *dquat, dp, dq, dr)


def cmul(a, b):
    """(a0 + i a1)(b0 + i b1): a rotation of the y-z pair b by the unit complex a."""
    return (a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


def nonrolling_rhs(model: VehicleModel, t, x, turn_a, turn_b, rate_b, rate_time):
    """d(state)/dt in rolled variables [SI], frames fixed by the block's start.

    ``x``: position and velocity (reference axes), ``q_a`` (frame A -> reference), ``p``, and the
    transverse rates in frame B. Frame A is the body rolled back by ``theta_a = p0 (t - t0)`` about
    x, frame B by ``theta_b = rate_b (t - t0)`` with ``rate_b = (1 - I_x/I) p0``; a y-z pair
    turns from body to frame K by ``turn_k = exp(i theta_k)``. So (docs/models.md, the linear model, with the
    complex pair ``w = omega_y + i omega_z``): body rates ``w_b = conj(turn_b) w_B``;
    ``dw_B/dt = turn_b dw_b/dt + i rate_b w_B``; frame A turns at ``(p - p0, turn_a w_b)``
    relative to the reference axes; the thrust in frame A is ``(F_x, turn_a F_yz)``.
    """
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    p, wy, wz = x[10], x[11], x[12]
    q, r = cmul((turn_b[0], -turn_b[1]), (wy, wz))
    pr = model.props(t, rate_time)
    dp, dq, dr = model.rate_derivative(pr, p, q, r)
    dwy, dwz = cmul(turn_b, (dq, dr))
    dwy, dwz = dwy - rate_b * wz, dwz + rate_b * wy
    acc = pr.thrust / pr.mass
    f = model.direction
    if model.coriolis:  # the force per unit mass, body axes, before the frame turn
        fc = model.coriolis_force(pr, p, q, r)
        inv_m = reciprocal(pr.mass)
        f = tuple(acc * a + c * inv_m for a, c in zip(f, fc))
        acc = 1.0
    fy, fz = cmul(turn_a, (f[1], f[2]))
    dv = rotate(qw, qx, qy, qz, (acc * f[0], acc * fy, acc * fz))
    ay, az = cmul(turn_a, (q, r))
    dquat = quaternion_rate(qw, qx, qy, qz, p - model.spin, ay, az)
    return ca.vertcat(x[3:6], ca.vertcat(*dv) + model.gravity_at(x[0:3]), *dquat, dp, dwy, dwz)


# ----------------------------------------------------------------------------------------------
# The right-hand side as a function, and CVODES on it (the adaptive cross-check)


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
