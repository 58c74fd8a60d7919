"""The orbit at burnout and its deviation from the undisturbed one, for each model (issue 18).

The 6-DOF flies the burn in the field of the body (``sixdof``, in a ``sixdof_fields.CentralField``):
its burnout state gives the osculating orbit directly (``from_states``). The surrogates (``linear``, ``r110``) are
small-angle models in flat space: what they compute is the deviation of the velocity direction
``Y(t)`` (complex, the ignition body axes' y + i z), so the transverse velocity deviation
``dv(t) = V(t) Y(t)``, ``V`` their speed. ``from_surrogate`` maps it to the orbit through the
exact first-order sensitivities of the elements to the burnout state
(``orbit.element_jacobian_function``, CasADi's AD, on the undisturbed burnout state of the
integrated point-mass burn, ``sixdof_reference.UndisturbedBurn``):

    d(elements) = J_r dr + J_v dv,   dv = R0 V(t_b) (0, Re Y, Im Y),   dr = R0 int_0^t_b V Y dt,

``R0`` the ignition attitude (body -> inertial). The position deviation is the integral of the
velocity deviation: a velocity direction alone misses it, and it moves the semi-major axis and
the apsides at first order (``dr`` of 1 km radial moves ``a`` by about 2 km at 700 km). What the
map neglects, all of second order in the disturbance or of the field's gradient, is measured in
docs/injection.md: the speed lost to the tilt of the thrust (``V sigma^2 / 2``), and the field's
gradient acting on ``dr`` (``(mu / r^3) t_b^2``, 1e-3 relative over a 30 s burn).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .orbit import SMOOTH_ELEMENT_NAMES, element_jacobian_function, ignition, orbital_elements
from .reference import angle_between
from ..orbit_quantities import ORBIT_QUANTITIES, OrbitalElements, OrbitDeviation
from ..vehicle import NOMINAL_SCALES

# A first-order map of the quantities that depend on the perigee direction needs deviations small
# beside e (orbit.element_function): past this fraction of e a note says so
CONE_FRACTION = 0.1
SURROGATE_NOTE = {
    "linear": ("the elements of the linear model's burnout state: its velocity and position "
               "deviations, the field's gradient on them, and the thrust direction to every order "
               "from the model's own transverse rate (the speed lost to the coning; "
               "docs/injection.md)"),
    "r110": ("the elements of R-110's burnout state, built as the linear model's from the closed "
             "form's velocity direction and rates: it carries the closed form's own error (its "
             "fitted speed and inertia ratio; compare model linear)"),
    "first_order": ("mapped to first order from the surrogate's burnout velocity and position "
                    "deviations through the exact sensitivities of the elements (the speed lost "
                    "to the coning, second order, left out: docs/injection.md)"),
}


@dataclass(frozen=True)
class Injection:
    """The orbit at burnout of one run and its undisturbed counterpart [SI, inertial].

    ``elements``: the osculating orbit of the burnout state (for a surrogate, of the state it
    predicts, the undisturbed one plus its ``(dr, dv)``);
    ``undisturbed``: the undisturbed burn's; ``deviation``: their difference (the 6-DOF's) or
    the first-order map of the surrogate's deviation; ``burnout_state`` and
    ``undisturbed_state`` (6,) [m, m/s]; ``method``: how the deviation was made."""

    elements: OrbitalElements
    undisturbed: OrbitalElements
    deviation: OrbitDeviation
    burnout_state: np.ndarray
    undisturbed_state: np.ndarray
    method: str  # "6-DOF burnout" or "first-order map"
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """``orbit`` (the issue's keys, ``OrbitalElements.to_dict``), ``orbit_deviation`` (the
        same keys), ``orbit_undisturbed`` and how the deviation was made."""
        out = {"orbit": self.elements.to_dict(),
               "orbit_deviation": self.deviation.to_dict(),
               "orbit_undisturbed": self.undisturbed.to_dict()}
        out["orbit_deviation"]["method"] = self.method
        out["orbit_deviation"]["notes"] = list(self.deviation.notes) + list(self.notes)
        return out


def summary_rows(inj: Injection) -> list[tuple[str, str]]:
    """A few lines of the orbit and its deviation, with units (the command line's text)."""
    e, d = inj.elements, inj.deviation

    def shown(record, name, sign=""):
        return ORBIT_QUANTITIES[name].format(getattr(record, name), sign)
    rows = [("orbit at burnout", f"perigee x apogee {shown(e, 'perigee_altitude')} x "
                                 f"{shown(e, 'apogee_altitude')}, i {shown(e, 'inclination')}, "
                                 f"e {e.eccentricity:.6g}"),
            ("  a, period, C3", f"{shown(e, 'semi_major_axis')}, {shown(e, 'period')}, {shown(e, 'c3')}"),
            ("  flight-path angle", shown(e, "flight_path_angle")),
            (f"orbit deviation ({inj.method})",
             f"perigee {shown(d, 'perigee_altitude', '+')}, apogee {shown(d, 'apogee_altitude', '+')}, "
             f"i {shown(d, 'inclination', '+')}, RAAN {shown(d, 'raan', '+')}"),
            ("  a, e, flight-path angle", f"{shown(d, 'semi_major_axis', '+')}, {shown(d, 'eccentricity', '+')}, "
                                          f"{shown(d, 'flight_path_angle', '+')}")]
    rows += [("  note", n) for n in (*e.notes, *d.notes, *inj.notes)]
    return rows


def from_states(state, undisturbed_state, body: str) -> Injection:
    """The orbits of a burnout state and of the undisturbed one (each (6,) [m, m/s, inertial])."""
    state, ref = np.asarray(state, dtype=float), np.asarray(undisturbed_state, dtype=float)
    elements = orbital_elements(state[:3], state[3:6], body)
    undisturbed = orbital_elements(ref[:3], ref[3:6], body)
    return Injection(elements, undisturbed, elements.deviation_from(undisturbed), state, ref, "6-DOF burnout")


def mapped_deviation(undisturbed_state, dr, dv, body: str) -> tuple[OrbitDeviation, tuple[str, ...]]:
    """The first-order element deviations of a burnout deviation ``(dr, dv)`` [m, m/s, inertial]
    from ``undisturbed_state`` (6,), ``None`` where the undisturbed orbit lacks the quantity."""
    ref = np.asarray(undisturbed_state, dtype=float)
    base = orbital_elements(ref[:3], ref[3:6], body)
    _, jac = element_jacobian_function(body)(ref[:3], ref[3:6])
    d = np.array(jac) @ np.concatenate([np.ravel(dr), np.ravel(dv)])
    row = dict(zip(SMOOTH_ELEMENT_NAMES, d))
    values = {}
    for name, q in ORBIT_QUANTITIES.items():  # the smooth ones straight from the Jacobian's rows
        if q.row is not None:
            values[name] = None if getattr(base, name) is None else float(row[q.row])
    if base.period is not None:  # T = 2 pi sqrt(a^3 / mu): dT = (3/2) T da / a
        values["period"] = 1.5 * base.period * values["semi_major_axis"] / base.semi_major_axis
    else:
        values["period"] = None
    retro = -1.0 if base.inclination > 0.5 * math.pi else 1.0
    ex, ey = row_of(ref, body, "eccentricity_x"), row_of(ref, body, "eccentricity_y")
    values["longitude_of_perigee"] = None if base.longitude_of_perigee is None else float(
        retro * (ex * row["eccentricity_y"] - ey * row["eccentricity_x"]) / (ex * ex + ey * ey))
    x, y = ref[0], ref[1]
    values["true_longitude"] = None if base.true_longitude is None else float(
        retro * (x * dr[1] - y * dr[0]) / (x * x + y * y))
    notes = []
    if base.eccentricity > 0 and abs(values["eccentricity"]) > CONE_FRACTION * base.eccentricity:
        notes.append(f"the eccentricity changes by {abs(values['eccentricity']):.3g}, more than "
                     f"{CONE_FRACTION:g} of its undisturbed {base.eccentricity:.3g}: the first-order map of the "
                     "perigee direction and the apsides is not valid there")
    return OrbitDeviation(**values, notes=tuple(notes)), tuple(notes)


def row_of(state, body: str, name: str) -> float:
    """One smooth element quantity of a state (6,) (``orbit.element_function``'s ``name``)."""
    from .orbit import element_function

    return float(element_function(body)(state[:3], state[3:6])[SMOOTH_ELEMENT_NAMES.index(name)])


def attitude_remainder(run, vehicle, thrust_misalignment: complex) -> np.ndarray:
    """``(3, k)`` the velocity [m/s, ignition body axes] that the thrust's direction adds beyond
    the surrogate's first order, ``int_0^t (T/m) (n - n_1) dt``, at the run's output times.

    The surrogate's first-order thrust direction is ``n_1 = (1, X + u_b e^{i p0 t})`` (complex y +
    i z of the ignition body axes; ``V Y`` is its integral). The exact direction follows from the
    same model's transverse rate ``w`` (``run.directions``): the non-rolling triad (body x and two
    axes across it, rolling with it but not spinning) turns with the angular velocity ``(0, Re w,
    Im w)`` in its own axes, ``C' = C [Omega]x``, and the thrust is ``C (cos|u_b|, sin|u_b| e^{i
    (arg u_b + p0 t)})``. The triad is integrated step by step on the output grid (fourth-order
    Magnus steps, ``w`` a cubic spline between the nodes), and its first-order part, summed the
    same way, is taken off: the remainder is of second order along the thrust (``-|X + u_b
    e^{i p0 t}|^2 / 2``, the speed the coning loses) and of third order across it, and the
    quadrature's own error cancels at first order (docs/injection.md)."""
    from scipy.interpolate import CubicSpline
    from scipy.spatial.transform import Rotation

    t = np.asarray(run.outputs["time"], dtype=float)
    w = np.asarray(run.directions["w"], dtype=complex)
    h = np.diff(t)
    spline = CubicSpline(t, w)
    # the two Gauss points of each step, and their triad rates (0, Re w, Im w)
    rates = []
    for node in (0.5 - math.sqrt(3.0) / 6.0, 0.5 + math.sqrt(3.0) / 6.0):
        wk = spline(t[:-1] + node * h)
        rates.append(np.stack([np.zeros_like(h), wk.real, wk.imag], axis=1))
    first = 0.5 * h[:, None] * (rates[0] + rates[1])
    steps = Rotation.from_rotvec(first + (math.sqrt(3.0) / 12.0) * (h * h)[:, None]
                                 * np.cross(rates[0], rates[1])).as_matrix()
    triad = np.empty((len(t), 3, 3))
    triad[0] = np.eye(3)
    for k in range(len(h)):
        triad[k + 1] = triad[k] @ steps[k]
    phi = np.vstack([np.zeros(3), np.cumsum(first, axis=0)])  # the first-order turn of the triad
    x1 = phi[:, 2] - 1j * phi[:, 1]  # its body axis, X to first order (dX/dt = -i w)
    side = complex(thrust_misalignment) * np.exp(1j * run.spin_rate * t)  # u_b e^{i p0 t}
    size = np.abs(side)
    across = np.where(size > 0.0, np.sin(size) / np.where(size > 0.0, size, 1.0), 1.0) * side
    n = np.einsum("kij,jk->ik", triad, np.vstack([np.cos(size), across.real, across.imag]))
    theta = x1 + side
    n1 = np.vstack([np.ones_like(t), theta.real, theta.imag])
    accel = vehicle.thrust.sample(t) / vehicle.mass.sample(t)
    return np.array([CubicSpline(t, row).antiderivative()(t) for row in accel * (n - n1)])


def surrogate_burnout_deviation(run, attitude_matrix, positions=None, field=None,
                                remainder=None) -> tuple[np.ndarray, np.ndarray]:
    """``(dr, dv)`` at burnout [m, m/s, inertial] of a surrogate's run.

    The surrogate gives the velocity the thrust's deviation added, ``u(t) = R0 V Y`` (flat
    space, first order), plus ``remainder`` (3, k) [m/s, ignition body axes] when given
    (``attitude_remainder``: the higher orders of the thrust's direction). In the field the
    deviation obeys ``dr' = dv``, ``dv' = u' + G(t) dr``, ``G`` the field's gradient along the
    undisturbed path (``positions`` (3, k) at the run's output times, ``field`` a
    ``sixdof_fields.CentralField``; without them ``G = 0``): with ``dv = u + w``, ``w' = G dr``,
    solved by fixed-point iteration (``G t_b^2`` is 1e-3, so two iterations leave 1e-9). The
    integrals are cubic splines' on the output grid (fourth order in its spacing: 24 points a
    revolution of the spin)."""
    from scipy.interpolate import CubicSpline

    t = np.asarray(run.outputs["time"], dtype=float)
    dvt = np.asarray(run.outputs["speed"], dtype=float) * np.asarray(run.directions["Y"])
    r0 = np.asarray(attitude_matrix, dtype=float)
    local = np.vstack([np.zeros_like(t), dvt.real, dvt.imag])
    u = r0 @ (local if remainder is None else local + remainder)

    def integral(f):  # (3, k) -> its running integral from t[0], (3, k)
        return np.array([CubicSpline(t, row).antiderivative()(t) for row in f])
    dr = integral(u)
    w = np.zeros_like(u)
    if positions is not None and field is not None:
        import casadi as ca

        x = ca.SX.sym("r", 3)
        grad = ca.Function("gradient", [x], [ca.jacobian(field.acceleration(x), x)]).map(len(t))
        gk = np.array(grad(np.asarray(positions, dtype=float))).reshape(3, len(t), 3).transpose(1, 0, 2)
        for _ in range(2):
            w = integral(np.einsum("kij,jk->ik", gk, dr))
            dr = integral(u + w)
    return dr[:, -1], u[:, -1] + w[:, -1]


def from_surrogate(run, trajectory, undisturbed_state, positions=None, vehicle=None,
                   disturbances=None) -> tuple[Injection, float]:
    """The orbit deviation of a surrogate's run on a problem with ``trajectory``, and its sigma
    measured from the undisturbed burnout velocity (the part of ``dv`` across ``v_u`` over
    ``|v_u|``, as ``reference.surrogate_sigma`` with gravity).

    With ``vehicle`` and ``disturbances`` (the run's), the burnout state carries the higher orders
    of the thrust's direction (``attitude_remainder``) and the deviation is the exact difference
    of the elements of that state and of the undisturbed one (method ``"surrogate burnout"``);
    without them, the first-order map through the element Jacobian (``mapped_deviation``)."""
    from .sixdof_fields import field_of

    ig = ignition(trajectory)
    higher = vehicle is not None and disturbances is not None
    remainder = attitude_remainder(run, vehicle, disturbances.amplitudes()[0]) if higher else None
    dr, dv = surrogate_burnout_deviation(run, ig.attitude_matrix, positions, field_of(trajectory), remainder)
    ref = np.asarray(undisturbed_state, dtype=float)
    undisturbed = orbital_elements(ref[:3], ref[3:6], trajectory.body)
    vu = ref[3:6]
    state = ref + np.concatenate([dr, dv])
    elements = orbital_elements(state[:3], state[3:6], trajectory.body)
    if higher:
        deviation, method = elements.deviation_from(undisturbed), "surrogate burnout"
    else:
        deviation, method = mapped_deviation(ref, dr, dv, trajectory.body)[0], "first-order map"
    sigma = float(angle_between((vu + dv)[:, None], vu[:, None])[0])
    notes = (SURROGATE_NOTE[run.model if higher else "first_order"],)
    return Injection(elements, undisturbed, deviation, state, ref, method, notes), sigma


def undisturbed_state(problem, backend=None) -> np.ndarray:
    """The undisturbed burnout state (6,) [m, m/s, inertial] of a problem with a trajectory
    (``backend``: ``spinopt.Backend``, default ``Backend()``)."""
    from ..backend import resolve
    from .sixdof_fields import field_of, ignition_row
    from .sixdof_reference import undisturbed_burn

    burn = undisturbed_burn(problem.vehicle, field_of(problem.trajectory), resolve(backend, where="undisturbed_state"))
    return burn.burnout(np.array(NOMINAL_SCALES), ignition_row(problem.trajectory))[0]


def deviation_fields() -> tuple[str, ...]:
    """The fields of ``OrbitDeviation`` (the keys of ``orbit_deviation``, SI names)."""
    return tuple(f.name for f in fields(OrbitDeviation) if f.name != "notes")


def _surrogate_sigma(dv_local, speed_u, vu_local):
    """sigma [rad] of transverse velocity deviations ``dv_local`` (complex y + i z, ignition body
    axes) against undisturbed velocities ``vu_local`` (3, k) in the same axes: the part of the
    deviation across ``v_u`` over ``|v_u|``."""
    dv = np.vstack([np.zeros(np.shape(dv_local)), np.real(dv_local), np.imag(dv_local)])
    along = np.sum(dv * vu_local, axis=0) / speed_u
    normal2 = np.maximum(np.sum(dv * dv, axis=0) - along**2, 0.0)
    return np.sqrt(normal2) / speed_u


def run_in_orbit(res, problem, backend=None):
    """A surrogate's run ``res`` (one burn or a sweep, flown in flat space) on a problem with a
    trajectory: its sigma measured from the undisturbed (integrated) velocity and, for one burn,
    its orbit deviation mapped to first order (``from_surrogate``). ``backend``
    (``spinopt.Backend``, the caller's): how the undisturbed burn is loaded or built. (The 6-DOF
    flies the orbit itself, ``sixdof_runs``.)"""
    from dataclasses import replace

    from ..backend import resolve
    from .reference import speed_gain
    from .sixdof_fields import field_of, ignition_row
    from .sixdof_reference import undisturbed_burn

    traj = problem.trajectory
    burn = undisturbed_burn(problem.vehicle, field_of(traj), resolve(backend, where="run_in_orbit"))
    row = ignition_row(traj)
    ref = burn.burnout(np.array(NOMINAL_SCALES), row)[0]
    r0t = ignition(traj).attitude_matrix.T
    if hasattr(res, "outputs"):  # one burn: the whole sigma history, and the orbit
        t = np.asarray(res.outputs["time"], dtype=float)
        ru, vi = burn.record(NOMINAL_SCALES, row, t)
        vu = r0t @ vi
        speed_u = np.sqrt(np.sum(vu * vu, axis=0))
        sigma = _surrogate_sigma(np.asarray(res.outputs["speed"]) * np.asarray(res.directions["Y"]), speed_u, vu)
        inj, _ = from_surrogate(res, traj, ref, ru, problem.vehicle, problem.disturbances)
        outputs = {**res.outputs, "sigma": sigma, "speed": speed_u,
                   "gravity_turn": angle_between(vu, np.repeat((r0t @ row[3:6])[:, None], len(t), axis=1))}
        return replace(res, outputs=outputs, sigma_final=float(sigma[-1]), orbit=inj,
                       warnings=tuple(res.warnings) + ((burn.warning,) if burn.warning else ()))
    # a sweep: sigma at burnout from each spin's burnout deviation (gains times amplitudes)
    v = problem.vehicle
    speed = v.initial_speed + float(speed_gain(v, v.burn_time)[0])
    vu = (r0t @ ref[3:6])[:, None]
    Y = np.asarray(res.gains) @ problem.disturbances.amplitudes()
    sigma = _surrogate_sigma(speed * Y, float(np.linalg.norm(vu)), vu)
    return replace(res, sigma=sigma, warnings=tuple(res.warnings) + ((burn.warning,) if burn.warning else ()))
