"""``find: aim``: the ignition attitude that puts the undisturbed burnout on a target orbit.

A problem with a ``trajectory`` section and ``design: {find: aim, target: {...}}``
(``trajectory_spec.AimSpec``) asks for the ignition ``pitch`` (an in-plane target: the burnout
flight-path angle, perigee or apogee altitude) and the ``yaw`` (the inclination) for which the
*undisturbed* burn ends on the target. The undisturbed burn is the 6-DOF with every disturbance
zero: no moment acts, so the body keeps its ignition attitude and the burn is the point mass of
``sixdof_reference.UndisturbedBurn``, thrust along the ignition body x, ``r'' = (T/m) d + g(r)``. No
spin enters it, so neither does the answer. ``d`` is a smooth function of pitch and yaw
(``orbit.ignition_attitude``), so the whole map from the angles to the elements at burnout is one
CasADi SX expression, the same Dormand-Prince 5 steps on the same schedule as the undisturbed
burn the 6-DOF measures sigma from, and IPOPT solves on it with exact first and second
derivatives (algorithmic differentiation, in CasADi's virtual machine: two unknowns and a
64-step burn need no native build).

The NLP: minimise the turn of body x from the velocity, ``pitch^2 + yaw^2`` (over the designed
angles; the other keeps the file's value), subject to each target quantity equal to its target,
within the bounds of the attitude (body x at most ``MAX_ELEVATION`` above or below the horizon,
the yaw within a half turn). Its constraints can have more than one root (a target apogee is met
by pitching up or down; an inclination by yawing left or right), so IPOPT starts from the file's
attitude and from ``START_OFFSET`` on either side of it in each designed angle, and the answer is
the root with the least turn (on a tie the larger yaw, then the larger pitch). When no start
meets the target within ``AIM_TOLERANCE`` the target is out of reach: the same starts minimise
the squared miss, and the closest orbit and what limits it are reported (status infeasible).

The answer is then flown on the full 6-DOF (``simulate``) at the designed attitude, with every
disturbance zero (it must meet the target within ``AIM_TOLERANCE``, or the status is not
verified) and with the file's disturbances at its spin rate (where the stage really goes).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import replace

import casadi as ca
import numpy as np

from ..backend import Backend, resolve
from ..errors import SpinoptError
from ..models.orbit import (
    SMOOTH_ELEMENT_NAMES, OrbitalElements, element_function, ignition_attitude, ignition_state,
    orbital_elements,
)
from ..models.sixdof_fields import field_of, thrust_direction
from ..models.sixdof_reference import REFERENCE_BLOCK_STEPS, REFERENCE_RESOLUTION, reference_block_function
from ..models.sixdof_schedule import step_schedule
from ..orbit_quantities import ORBIT_QUANTITIES
from ..problem import Problem
from ..progress import adapt
from ..status import Status
from ..trajectory_spec import AIM_TARGETS
from ..vehicle import NOMINAL_SCALES, Disturbances
from .aim_result import AimCheck, AimDesign, AimSolver, describe, value_text

# How close the undisturbed burnout must come to each target to meet it [SI]: each target
# quantity's aim tolerance (orbit_quantities.ORBIT_QUANTITIES, where its reason is)
AIM_TOLERANCE = {k: ORBIT_QUANTITIES[k].aim_tolerance for k in AIM_TARGETS}
# IPOPT's tolerance on the scaled constraints (km, deg): 1e-6 m and 2e-11 rad, inside AIM_TOLERANCE
CONSTRAINT_TOL = 1e-9
IPOPT_OPTIONS = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-12,
                 "ipopt.constr_viol_tol": CONSTRAINT_TOL, "ipopt.max_iter": 200,
                 "ipopt.max_wall_time": 20.0}
# Body x at most this far above or below the local horizon: at 90 deg it would have no heading
# to yaw from, and body z no direction (orbit.ignition_attitude)
MAX_ELEVATION = math.radians(89.0)
# The extra starts of IPOPT: this far on either side of the file's attitude in each designed angle
START_OFFSET = math.radians(5.0)
# Two roots whose turns differ by less than this [rad] are a tie
TIE_TOL = 1e-9


class AimNlp:
    """The map from the ignition pitch and yaw to the undisturbed burnout of a problem, as CasADi
    SX, and the NLPs on it (the module notes)."""

    def __init__(self, problem: Problem):
        traj = problem.trajectory
        self.problem, self.trajectory, self.spec = problem, traj, problem.design
        self.designed = self.spec.designed
        self.targets = tuple(k for k in AIM_TARGETS if k in self.spec.target)
        g = traj.ignition
        self.fixed = {"pitch": traj.attitude.pitch, "yaw": traj.attitude.yaw}
        self.x = ca.SX.sym("angles", len(self.designed))
        angles = self._angles()
        r0, v0 = ignition_state(g.altitude, g.speed, g.flight_path_angle, g.heading, g.latitude,
                                g.longitude, traj.body)
        q = ignition_attitude(g.flight_path_angle, g.heading, g.latitude, g.longitude,
                              angles["pitch"], angles["yaw"])
        state = _undisturbed_burnout(problem.vehicle, field_of(traj), r0, v0, thrust_direction(q))
        elements = element_function(traj.body)(state[:3], state[3:6])
        self.elements = {k: elements[SMOOTH_ELEMENT_NAMES.index(ORBIT_QUANTITIES[k].row)] for k in AIM_TARGETS}
        # each constraint is the miss over its quantity's aim scale (1 km, 1 deg): all of order one
        self.miss = ca.vertcat(*[(self.elements[k] - self.spec.target[k]) / ORBIT_QUANTITIES[k].aim_scale
                                 for k in self.targets])
        self.state_function = ca.Function("spinopt_aim_burnout", [self.x], [state], ["angles"], ["state"])
        lower = {"pitch": -MAX_ELEVATION - g.flight_path_angle, "yaw": -math.pi}
        upper = {"pitch": MAX_ELEVATION - g.flight_path_angle, "yaw": math.pi}
        self.lbx = [lower[n] for n in self.designed]
        self.ubx = [upper[n] for n in self.designed]
        self._solvers: dict = {}

    def _angles(self) -> dict:
        return {name: (self.x[self.designed.index(name)] if name in self.designed else self.fixed[name])
                for name in ("pitch", "yaw")}

    def starts(self) -> list[np.ndarray]:
        """The file's attitude, then ``START_OFFSET`` on either side in each designed angle (inside
        the bounds)."""
        base = np.array([self.fixed[n] for n in self.designed])
        out = [base]
        for i in range(len(base)):
            for sign in (1.0, -1.0):
                x = base.copy()
                x[i] = min(max(x[i] + sign * START_OFFSET, self.lbx[i]), self.ubx[i])
                out.append(x)
        return out

    def solver(self, kind: str) -> ca.Function:
        """``"aim"``: the least turn subject to the targets; ``"closest"``: the least squared miss."""
        if kind not in self._solvers:
            if kind == "aim":
                nlp = {"x": self.x, "f": ca.sumsqr(self.x), "g": self.miss}
            else:
                nlp = {"x": self.x, "f": ca.sumsqr(self.miss)}
            self._solvers[kind] = ca.nlpsol(f"spinopt_aim_{kind}", "ipopt", nlp, IPOPT_OPTIONS)
        return self._solvers[kind]

    def run(self, kind: str, start: np.ndarray) -> tuple[np.ndarray, dict]:
        solver = self.solver(kind)
        args = {"x0": start, "lbx": self.lbx, "ubx": self.ubx}
        if kind == "aim":
            args.update(lbg=0.0, ubg=0.0)
        out = solver(**args)
        return np.array(out["x"]).ravel(), solver.stats()

    def burnout(self, x) -> np.ndarray:
        """The undisturbed burnout state (6,) [m, m/s, inertial] at the designed angles ``x``."""
        return np.array(self.state_function(np.asarray(x, dtype=float))).ravel()

    def attitude(self, x) -> dict[str, float]:
        """Pitch and yaw [rad] with the designed angles ``x``."""
        return {name: (float(x[self.designed.index(name)]) if name in self.designed else self.fixed[name])
                for name in ("pitch", "yaw")}

    def misses(self, elements) -> dict[str, float]:
        """Each target quantity of ``elements`` (``OrbitalElements``) minus its target [SI]; None
        where the orbit lacks it (the apogee of an escape orbit)."""
        return {k: None if getattr(elements, k) is None else getattr(elements, k) - self.spec.target[k]
                for k in self.targets}

    def meets(self, misses: dict) -> bool:
        return all(misses[k] is not None and abs(misses[k]) <= AIM_TOLERANCE[k] for k in self.targets)


def _undisturbed_burnout(vehicle, field, r0, v0, direction):
    """The undisturbed burn's burnout ``[r; v]`` as SX in ``direction``: the steps of
    ``UndisturbedBurn`` (Dormand-Prince 5, ``REFERENCE_RESOLUTION`` on the breakpoints) at the
    nominal vehicle scales."""
    step = reference_block_function(vehicle, field, 1, "spinopt_aim_step")
    scales = ca.DM(NOMINAL_SCALES)
    xt = ca.vertcat(ca.DM(r0), ca.DM(v0), 0.0)
    for n, h in step_schedule(vehicle, REFERENCE_RESOLUTION, REFERENCE_BLOCK_STEPS).runs:
        for _ in range(n):
            xt = step(xt, h, direction, scales)
    return xt[:6]


def _choose(found: list[tuple[np.ndarray, str]], designed: tuple[str, ...]) -> tuple[np.ndarray, str]:
    """The root (angles, IPOPT's status) with the least turn; on a tie (``TIE_TOL``) the larger
    yaw, then the larger pitch."""
    def key(item):
        x = item[0]
        angles = dict(zip(designed, x))
        return (round(math.sqrt(float(np.sum(x * x))) / TIE_TOL), -angles.get("yaw", 0.0),
                -angles.get("pitch", 0.0))
    return min(found, key=key)


def _limits(nlp: AimNlp, elements: OrbitalElements, burnout: np.ndarray) -> str:
    """What keeps the burn from each target it misses, in the user's terms."""
    parts = []
    r = float(np.linalg.norm(burnout[:3]))
    altitude = r - nlp.trajectory.body_constants.equatorial_radius
    latitude = math.degrees(math.asin(abs(float(burnout[2])) / r))
    for k in nlp.targets:
        reached, wanted, label = getattr(elements, k), nlp.spec.target[k], ORBIT_QUANTITIES[k].label
        if reached is None:
            parts.append(f"the closest burnout is an escape orbit (C3 {elements.c3 / 1e6:.4g} km^2/s^2 > 0), "
                         f"which has no {label}: lower the ignition speed")
            continue
        if abs(reached - wanted) <= AIM_TOLERANCE[k]:
            continue
        low = reached < wanted
        text = (f"the burn can {'raise' if low else 'lower'} the {label} to {'at most' if low else 'at least'} "
                f"{value_text(k, reached)} (target {value_text(k, wanted)})")
        if k == "perigee_altitude" and low:
            text += (f": a perigee is never above the burnout point, {altitude / 1e3:.6g} km up; raise the "
                     "ignition altitude or speed")
        elif k == "apogee_altitude" and not low:
            text += (f": an apogee is never below the burnout point, {altitude / 1e3:.6g} km up, and the "
                     "burn's impulse is fixed; lower the ignition speed or altitude")
        elif k == "inclination" and not low:
            text += (f": an orbit through latitude {latitude:.6g} deg (the burnout's) is inclined at least "
                     "that much; fire from a lower latitude")
        else:
            text += "; change the ignition state (speed, altitude, flight-path angle) or the target"
        parts.append(text)
    return "; ".join(parts)


def aim(problem: Problem, *, verify: bool | None = None, surrogate: str | None = None,
        backend: Backend | None = None, compile=None, progress=None) -> AimDesign:
    """Solve ``design: {find: aim, target: ...}``: the ignition attitude (``spinopt.aim``; module
    notes). A spin or a budget is ``spinopt.solve``'s question; this one has its own result.

    Parameters
    ----------
    problem : Problem
        With a ``trajectory`` section and an ``AimSpec`` design.
    verify : bool, optional
        Override ``design.verify``: fly the answer on the 6-DOF.
    surrogate : None
        No surrogate enters an aim design; giving one is an error (the command line's
        ``--surrogate``).
    backend : Backend, optional
        How the 6-DOF check runs (``spinopt.Backend``; ``compile`` its deprecated form). The NLP
        itself runs in CasADi's virtual machine.
    progress : callable, optional
        ``progress(done, total, phase)``: the NLP's starts, then the 6-DOF check.

    Returns
    -------
    AimDesign
        The attitude [rad], the orbit it reaches, the miss; ``status`` infeasible with the closest
        orbit when the target is out of reach.
    """
    if getattr(problem.design, "find", None) != "aim":
        raise SpinoptError("spinopt.aim answers design: {find: aim, target: ...} (the ignition "
                           "attitude); for a spin rate or a budget call spinopt.solve(problem)",
                           path=problem.path or "problem", argument="design")
    if surrogate is not None:
        raise SpinoptError(f"find: aim solves on the undisturbed burn, which no surrogate models (no "
                           f"disturbance enters it); remove the surrogate ({surrogate!r})", argument="surrogate")
    backend = resolve(backend, compile, where="solve")
    spec = problem.design
    verify = spec.verify if verify is None else bool(verify)
    tick = adapt(progress) or (lambda *_: None)
    start = _time.perf_counter()
    nlp = AimNlp(problem)
    starts = nlp.starts()
    found, iterations = [], 0
    for k, x0 in enumerate(starts):
        tick(k, len(starts) + 1, "aim NLP")
        x, stats = nlp.run("aim", x0)
        iterations += int(stats.get("iter_count", 0))
        b = nlp.burnout(x)
        if not (stats.get("success") and np.all(np.isfinite(b))):
            continue
        misses = nlp.misses(orbital_elements(b[:3], b[3:6], problem.trajectory.body))
        if nlp.meets(misses):
            found.append((x, str(stats.get("return_status", ""))))
    feasible = bool(found)
    if feasible:
        x, chosen_status = _choose(found, nlp.designed)
    else:  # out of reach: the closest the burn comes, from the same starts
        closest = []
        for x0 in starts:
            x, stats = nlp.run("closest", x0)
            iterations += int(stats.get("iter_count", 0))
            closest.append((_squared_miss(nlp, x), x, str(stats.get("return_status", ""))))
        _, x, chosen_status = min(closest, key=lambda item: item[0])
    burnout = nlp.burnout(x)
    if not np.all(np.isfinite(burnout)):
        raise SpinoptError("the undisturbed burn does not end in a finite state at any attitude tried "
                           "(the stage, or its ignition state, is far from a credible one): check the "
                           "vehicle and the trajectory with spinopt simulate", path=problem.path,
                           argument="design.target")
    elements = orbital_elements(burnout[:3], burnout[3:6], problem.trajectory.body)
    attitude, misses = nlp.attitude(x), nlp.misses(elements)
    solver = AimSolver(iterations, len(starts), chosen_status)
    nlp_seconds = _time.perf_counter() - start
    warnings = list(problem.warnings)
    check, status = None, Status.OK if feasible else Status.INFEASIBLE
    turned = ", ".join(f"{name} {math.degrees(attitude[name]):.6g} deg" for name in nlp.designed)
    wanted = ", ".join(describe(k, spec.target[k]) for k in nlp.targets)
    if feasible:
        message = f"{turned} puts the undisturbed burnout on {wanted}"
    else:
        message = (f"no attitude reaches {wanted}: {_limits(nlp, elements, burnout)}; the closest orbit "
                   f"(below) is at {turned}")
    sixdof_seconds = 0.0
    if verify and feasible:
        tick(len(starts), len(starts) + 1, "6-DOF check")
        t0 = _time.perf_counter()
        check, check_warnings = _check(problem, attitude, nlp, backend)
        sixdof_seconds = _time.perf_counter() - t0
        warnings += [w for w in check_warnings if w not in warnings]
        if not nlp.meets(check.miss):
            status = Status.NOT_VERIFIED
            message = (f"not verified: the 6-DOF with no disturbance misses the target by "
                       f"{', '.join(describe(k, v, '+') for k, v in check.miss.items())}, more than the "
                       f"tolerance ({', '.join(value_text(k, AIM_TOLERANCE[k]) for k in nlp.targets)}); "
                       + message)
        else:
            message += (f"; the 6-DOF agrees to {', '.join(value_text(k, abs(v)) for k, v in check.miss.items())}, "
                        f"and with the file's disturbances at {check.spin_rate * 30 / math.pi:.6g} rpm ends on "
                        + ", ".join(describe(k, getattr(check.disturbed, k)) for k in nlp.targets))
    tick(len(starts) + 1, len(starts) + 1, "6-DOF check")
    timings = {"nlp_seconds": nlp_seconds, "sixdof_seconds": sixdof_seconds,
               "total_seconds": _time.perf_counter() - start}
    return AimDesign(dict(spec.target), nlp.designed, attitude, elements, burnout, misses,
                     {k: AIM_TOLERANCE[k] for k in nlp.targets}, check, solver, timings, problem=problem,
                     status=status, message=message, warnings=warnings)


def _squared_miss(nlp: AimNlp, x) -> float:
    b = nlp.burnout(x)
    if not np.all(np.isfinite(b)):
        return math.inf
    misses = nlp.misses(orbital_elements(b[:3], b[3:6], nlp.trajectory.body))
    if any(v is None for v in misses.values()):
        return math.inf
    return float(sum((v / ORBIT_QUANTITIES[k].aim_scale) ** 2 for k, v in misses.items()))


def aimed(problem: Problem, attitude: dict) -> Problem:
    """``problem`` with its ignition attitude set to ``attitude`` (``pitch``, ``yaw`` [rad])."""
    traj = problem.trajectory
    return replace(problem, trajectory=replace(traj, attitude=replace(traj.attitude, **attitude)))


def _check(problem: Problem, attitude: dict, nlp: AimNlp, backend: Backend) -> tuple[AimCheck, list[str]]:
    """The designed attitude on the 6-DOF: no disturbance, then the file's disturbances."""
    from ..simulation import simulate

    flown = aimed(problem, attitude)
    calm = simulate(replace(flown, disturbances=Disturbances()), model="sixdof", backend=backend)
    real = simulate(flown, model="sixdof", backend=backend)
    info = real.info
    model = f"sixdof ({info.method if info.integrator == 'rk' else info.integrator}, {info.steps} steps)"
    check = AimCheck(flown.spin_rate, calm.orbit, nlp.misses(calm.orbit), real.orbit, real.orbit_deviation,
                     real.sigma_final, model)
    return check, [*calm.warnings, *real.warnings]
