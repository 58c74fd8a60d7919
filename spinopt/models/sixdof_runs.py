"""Runs of the 6-DOF: one recorded burn (``simulate_sixdof``) or sigma at burnout for many spin
rates (``sweep_sixdof``), with the checks a run needs: the resolution asked for, a bound on the work,
CVODES failures and burns that blow up, all said in the user's terms.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from ..backend import Backend, resolve, with_threads
from ..checks import check_choice, check_spin_rate, check_spin_rates, check_whole_number
from ..errors import SpinoptError
from ..options import INTEGRATORS, SIXDOF_METHOD, STEPS_PER_REVOLUTION
from ..progress import adapt, estimate as say_estimate
from ..vehicle import NOMINAL_SCALES, Disturbances, Vehicle, check_vehicle
from .reference import angle_between, undisturbed_velocity
from . import sixdof_error
from .results import ModelRun, ModelSweep, RunInfo
from . import injection
from .sixdof_fields import as_field, field_of, ignition_row, initial_state, orbit_initial_state
from .sixdof_reference import undisturbed_burn
from .sixdof import (
    BLOCK_STEPS, MAX_RECORDED_STEPS, MAX_STEPS, STATE_NAMES, _round_steps, check_method, cvodes_integrator,
    sixdof_model, steps_for_burn,
)


# Quaternion norm drift beyond this means the step is far too coarse for the motion (the default
# step drifts by a few 1e-6 over a burn, and the rotation matrix divides the drift out).
QUATERNION_DRIFT_LIMIT = 1e-4
# A recorded step of the compiled 6-DOF (measured: 3.7-3.9 us on the 2-core machine, 14,400 and
# 144,000 steps); CasADi's virtual machine is about this many times slower (README, Dependencies).
RECORD_SECONDS_PER_STEP = 4e-6  # [s]
VM_SLOWDOWN = 6.0
# A recorded dp5_nonrolling burn takes at least this many steps a revolution of the spin, so the
# histories (the attitude plots of R-110 figs. 3, 5, 6) are smooth; sigma only gets more accurate.
RECORDED_STEPS_PER_REVOLUTION = 24


def _check_resolution(method: str, steps_per_revolution: int | None) -> tuple[int, list[str]]:
    spr = STEPS_PER_REVOLUTION[method] if steps_per_revolution is None else check_whole_number(
        steps_per_revolution, "steps_per_revolution", 2)
    warnings = []
    if spr < STEPS_PER_REVOLUTION[method]:
        warnings.append(f"{method} with {spr} steps per revolution is coarser than its default "
                        f"{STEPS_PER_REVOLUTION[method]}, which keeps sigma within 1e-4 relative of CVODES")
    return spr, warnings


def _check_work(steps: np.ndarray, vehicle: Vehicle, method: str) -> None:
    """Refuse a burn beyond ``MAX_STEPS``, with the numbers and the fix."""
    worst = int(np.max(steps))
    if worst > MAX_STEPS:
        seconds = worst * (4e-7 if method == "dp5_nonrolling" else 1.5e-7)
        raise SpinoptError(
            f"the burn needs {worst:.3g} steps ({vehicle.burn_time:.4g} s of burn at the fastest "
            f"rotation), more than the {MAX_STEPS:.3g} a run may take (about {seconds:.3g} s of "
            "compute each): check the burn time, the spin rate and the initial pitch rate (a unit "
            "slip?), or lower steps_per_revolution", argument="steps")


def blow_up(time: np.ndarray, states: np.ndarray) -> str | None:
    """Where a recorded burn stopped being finite: the first state and time, or None."""
    bad = ~np.isfinite(states)
    if not bad.any():
        return None
    k = int(np.argmax(bad.any(axis=0)))
    names = [STATE_NAMES[i] for i in np.flatnonzero(bad[:, k])]
    last = states[:, max(k - 1, 0)]
    rate = float(np.hypot(last[11], last[12]))
    return (f"the burn blew up at t = {time[k]:.4g} s: {', '.join(names)} became non-finite (the "
            f"transverse rate was {rate:.3g} rad/s a step before); the stage is outside what a "
            "rigid-body burn can represent (check the vehicle's values and warnings)")


def simulate_sixdof(vehicle: Vehicle, disturbances: Disturbances, spin_rate: float, *,
                    gravity=(0.0, 0.0, 0.0), integrator: str = "rk", method: str = SIXDOF_METHOD,
                    steps_per_revolution: int | None = None, steps: int | None = None,
                    backend: Backend | None = None, compile=None, progress=None,
                    trajectory=None) -> ModelRun:
    """One recorded burn of the 6-DOF at ``spin_rate`` [rad/s].

    ``integrator``: ``rk`` (the fixed-step ``method``, recorded at every step; at least
    ``RECORDED_STEPS_PER_REVOLUTION`` a turn for dp5_nonrolling, every few steps past
    ``MAX_RECORDED_STEPS``) or ``cvodes`` (adaptive, recorded at a quarter of the RK4 step count).
    ``steps_per_revolution`` (default the method's) sets the resolution; the step count follows the
    fastest rotation, including the tumbling a slow spin allows (``steps_for_burn``); ``steps``
    gives that count exactly instead (to compare with an exported burn step for step). Either is
    the resolution: the steps are ``t_b / n`` with the profiles' breakpoints as step boundaries
    (``SixDof.schedule``), and ``info.steps`` is the count taken. ``info`` also holds the
    estimate of sigma's integration error (``sixdof_error``; step doubling for rk4, none for
    cvodes), and a warning says when it passes the promised 1e-4. ``backend``
    (``spinopt.Backend``) says how the fixed-step burn runs; ``compile`` is its deprecated form.
    Returns a
    ``ModelRun`` whose ``outputs`` are ``trajectory_outputs`` (sigma from the undisturbed velocity,
    reference axes, angles in rad). ``trajectory`` (a problem's ``TrajectorySpec``): the burn in
    the field of its body from its ignition state and attitude (``sixdof_fields``; ``gravity``
    must then be zero), the histories in the ignition body axes (``orbit_histories``) and the
    orbit at burnout in ``orbit`` (``injection.Injection``).
    """
    backend = resolve(backend, compile, where="simulate")
    check_choice(integrator, INTEGRATORS, "integrator")
    check_method(method)
    p0 = check_spin_rate(spin_rate)
    check_vehicle(vehicle, needs_speed=False)
    params = np.array(disturbances.params(p0))
    spr, warnings = _check_resolution(method, steps_per_revolution)
    if steps is not None:
        n = check_whole_number(steps, "steps", 2)
    else:
        n = int(steps_for_burn(vehicle, params, method=method, steps_per_revolution=spr)[0])
    _check_work(np.array([n]), vehicle, method)
    start = time.perf_counter()
    compiled, native, error = None, None, {}
    orbit = None if trajectory is None else OrbitRun(vehicle, trajectory, backend)
    if integrator == "rk":
        if method == "dp5_nonrolling" and steps is None:
            n = max(n, _round_steps(RECORDED_STEPS_PER_REVOLUTION * p0 * vehicle.burn_time / (2 * math.pi)))
            _check_work(np.array([n]), vehicle, method)  # the recording's finer steps count too
        sim = sixdof_model(vehicle, gravity if orbit is None else orbit.field, backend, method)
        taken = sim.schedule(n).steps
        _check_work(np.array([taken]), vehicle, method)
        every = max(1, math.ceil(taken / MAX_RECORDED_STEPS))
        say_estimate(progress, taken * RECORD_SECONDS_PER_STEP * (1 if sim.compiled else VM_SLOWDOWN),
                     f"{taken:.3g} steps of {method} over {vehicle.burn_time:.4g} s of burn")
        warnings += sim.warnings
        if orbit is not None and orbit.burn().warning and orbit.burn().warning not in warnings:
            warnings.append(orbit.burn().warning)
        t, states, estimate = sim.record(params, n, ignition=None if orbit is None else orbit.row, every=every,
                                         with_error=True, progress=adapt(progress))
        compiled, native = sim.compiled, sim.native
        resolution, n = n, taken
    elif orbit is None:
        t, states = _cvodes_record(vehicle, gravity, params, n)
    else:
        t, states = _cvodes_record(vehicle, orbit.field, params, n, orbit.row)
    seconds = time.perf_counter() - start
    with np.errstate(all="ignore"):  # a blown-up burn's NaNs are reported below, not as RuntimeWarnings
        if orbit is None:
            out = trajectory_outputs(t, states, undisturbed_velocity(vehicle, gravity, t))
        else:
            out = orbit.histories(t, states)
    drift = float(np.nanmax(np.abs(out["quaternion_norm"] - 1.0))) if np.isfinite(states).any() else 0.0
    if drift > QUATERNION_DRIFT_LIMIT:
        warnings.append(f"quaternion norm drifted by {drift:.1e} (limit {QUATERNION_DRIFT_LIMIT:g}): "
                        "the step is too coarse for this motion; raise steps_per_revolution")
    problem = blow_up(t, states)
    if integrator == "rk":
        error = _error_info(sim, params, resolution, float(out["sigma"][-1]), estimate,
                            None if orbit is None else orbit.row)
    if problem:
        warnings.append(problem)
    elif error.get("error_estimate") is not None:
        note = sixdof_error.warning(out["sigma"][-1], error["error_estimate"])
        if note:
            warnings.append(note)
    return ModelRun("sixdof", p0, out, float(out["sigma"][-1]), tuple(warnings),
                    RunInfo(seconds=seconds, integrator=integrator, steps=n, compiled=compiled,
                            method=method if integrator == "rk" else None, native=native,
                            **error),
                    orbit=None if orbit is None or problem else orbit.injection(states[:6, -1]))


def _error_info(sim, params: np.ndarray, n: int, sigma: float, estimate: float, ignition=None) -> dict:
    """The ``RunInfo`` fields of sigma's integration-error estimate: dp5_nonrolling's embedded
    one, or for rk4 step doubling against a burn at half the resolution, ``|sigma(n) -
    sigma(n/2)| / ((N/N_half)^4 - 1)`` with ``N`` the steps each took (RK4's fourth order)."""
    if sim.error_states:
        method = "embedded"
    else:
        coarse = _round_steps(n / 2, BLOCK_STEPS)
        ratio = sim.schedule(n).steps / sim.schedule(coarse).steps
        half = sim.sigma_final(params, coarse, ignition=ignition)
        estimate = abs(sigma - half) / (ratio**4 - 1.0)
        method = "step doubling"
    if not math.isfinite(estimate):
        return {}
    rel = float(sixdof_error.relative(sigma, estimate))
    return {"error_estimate": float(estimate), "error_relative": rel, "error_method": method}


def _cvodes_record(vehicle: Vehicle, gravity, params: np.ndarray, n: int, ignition=None):
    """CVODES on the same equations, recorded at ``n // 4 + 1`` times; its failures are user-facing
    errors that say what happened and what to try. ``ignition`` (``sixdof_fields.IGNITION_NAMES``):
    the orbit-aware burn from it, ``gravity`` its field."""
    t = np.linspace(0.0, vehicle.burn_time, max(n // 4, 64) + 1)
    f = cvodes_integrator(vehicle, as_field(gravity).equations(), t)
    x0 = np.array(initial_state(vehicle, ca.DM(params)) if ignition is None else
                  orbit_initial_state(ca.DM(params), None, ca.DM(ignition))).ravel()
    try:
        xs = np.array(f(x0=x0, p=params)["xf"])
    except RuntimeError as exc:
        reason = "too much work (CV_TOO_MUCH_WORK)" if "TOO_MUCH_WORK" in str(exc) else \
            str(exc).strip().splitlines()[-1][:200]
        raise SpinoptError(
            f"CVODES could not finish the burn: {reason}; the motion is too fast or too stiff for "
            "an adaptive cross-check at rtol 1e-11: use integrator rk (the default), or check the "
            "stage (a tumbling body, a unit slip)", argument="integrator") from None
    return t, np.hstack([x0[:, None], xs])


def sweep_sixdof(vehicle: Vehicle, disturbances: Disturbances, spin_rates, *,
                 gravity=(0.0, 0.0, 0.0), method: str = SIXDOF_METHOD,
                 steps_per_revolution: int | None = None, backend: Backend | None = None,
                 threads: int | None = None, progress=None, compile=None, trajectory=None) -> ModelSweep:
    """sigma at burnout [rad] of the 6-DOF at each of ``spin_rates`` [rad/s], batched.

    All spins run through ``SixDof.batch``: one mapped call (the backend's threads; ``threads``,
    given, wins over them, ``backend.with_threads``; several samples side by side in SIMD
    registers) per group of step counts, each point at its own resolution. ``compile`` is the deprecated form of ``backend``.
    ``trajectory``: the orbit-aware burn (``simulate_sixdof``), one undisturbed burn for all.
    """
    backend = with_threads(resolve(backend, compile, where="sweep"), threads)  # one threads source
    p = check_spin_rates(spin_rates)
    check_method(method)
    check_vehicle(vehicle, needs_speed=False)
    spr, warnings = _check_resolution(method, steps_per_revolution)
    params = np.array([disturbances.params(p0) for p0 in p])
    # refused before compiling: a hopeless run should not cost a compile first
    _check_work(steps_for_burn(vehicle, params, method=method, steps_per_revolution=spr), vehicle, method)
    start = time.perf_counter()
    orbit = None if trajectory is None else OrbitRun(vehicle, trajectory, backend)
    sim = sixdof_model(vehicle, gravity if orbit is None else orbit.field, backend, method)
    extra = {} if orbit is None else {"ignition": orbit.row}
    sigma, drift, error = np.empty(len(p)), np.empty(len(p)), np.empty(len(p))
    chunk = max(64, len(p) // 8)  # a few calls, so a terminal shows progress
    for k in range(0, len(p), chunk):
        burnt = sim.batch(params[k:k + chunk], steps_per_revolution=spr, **extra)
        sigma[k:k + chunk] = burnt.sigma
        error[k:k + chunk] = burnt.error
        drift[k:k + chunk] = np.abs(np.linalg.norm(burnt.xf[:, 6:10], axis=1) - 1.0)
        if progress:
            progress(min(k + chunk, len(p)), len(p))
    warnings += sim.warnings
    coarse = drift > QUATERNION_DRIFT_LIMIT  # at burnout: a recorded run shows the whole history
    if coarse.any():
        warnings.append(f"quaternion norm drifted by up to {np.nanmax(drift[coarse]):.1e} (limit "
                        f"{QUATERNION_DRIFT_LIMIT:g}) at {int(coarse.sum())} of {len(p)} spin rates: "
                        "the step is too coarse for this motion; raise steps_per_revolution")
    bad = ~np.isfinite(sigma)
    if bad.any():
        warnings.append(f"the burn blew up at {int(bad.sum())} of {len(p)} spin rates (from "
                        f"{p[bad].min() * 60 / (2 * math.pi):.4g} rpm): run spinopt simulate at one "
                        "of them to see where and why")
    past = sixdof_error.relative(sigma, error) > sixdof_error.TOLERANCE
    note = sixdof_error.warning(sigma[~bad], error[~bad], f" at {int(past.sum())} of {len(p)} spin rates")
    if note:
        warnings.append(note)
    worst = sixdof_error.worst(sigma[~bad], error[~bad])
    accuracy = {} if worst is None else {
        "error_estimate": worst[0], "error_relative": worst[1],
        "error_method": "embedded" if sim.error_states else "step doubling"}
    return ModelSweep("sixdof", p, sigma, tuple(warnings),
                      info=RunInfo(seconds=time.perf_counter() - start, integrator="rk",
                                   compiled=sim.compiled, method=method, native=sim.native,
                                   **accuracy),
                      error=error)


def trajectory_outputs(time: np.ndarray, states: np.ndarray, reference=None) -> dict[str, np.ndarray]:
    """Derived time histories from 6-DOF states (13, n) [SI, angles in rad].

    sigma is the angle of the velocity from ``reference`` (3, n), the undisturbed velocity at the
    same times (``reference.undisturbed_velocity``; +x when None), and ``gravity_turn`` the angle
    of that reference from +x; gamma and lambda are R-110 eq. A14 (written with atan2, absolute
    flight-path angles); roll, pitch and yaw are the Euler angles of R-110 eq. A7-A10 (rotation psi
    about z, then theta about y, then phi about x).
    """
    v = states[3:6]
    qw, qx, qy, qz = states[6:10]
    norm = np.sqrt(qw**2 + qx**2 + qy**2 + qz**2)
    qw, qx, qy, qz = qw / norm, qx / norm, qy / norm, qz / norm
    r00 = 1 - 2 * (qy * qy + qz * qz)
    r10 = 2 * (qx * qy + qw * qz)
    r20 = 2 * (qx * qz - qw * qy)
    r21 = 2 * (qy * qz + qw * qx)
    r22 = 1 - 2 * (qx * qx + qy * qy)
    speed = np.sqrt(np.sum(v**2, axis=0))
    body_axis = np.vstack([r00, r10, r20])  # body x axis in reference axes
    cos_alpha = np.clip(np.sum(body_axis * v, axis=0) / speed, -1.0, 1.0)
    x_axis = np.zeros_like(v)
    x_axis[0] = 1.0
    ref = x_axis if reference is None else np.asarray(reference, dtype=float)
    return {
        "time": time,
        "sigma": angle_between(v, ref),
        "gravity_turn": angle_between(ref, x_axis),
        "gamma": np.arctan2(v[2], np.hypot(v[0], v[1])),
        "lambda": np.arctan2(v[1], v[0]),
        "roll": np.unwrap(np.arctan2(r21, r22)),
        "pitch": -np.arcsin(np.clip(r20, -1.0, 1.0)),
        "yaw": np.arctan2(r10, r00),
        "body_tilt": np.arccos(np.clip(r00, -1.0, 1.0)),
        "angle_of_attack": np.arccos(cos_alpha),
        "transverse_rate": np.hypot(states[11], states[12]),
        "spin": states[10],
        "speed": speed,
        "position": states[0:3],
        "velocity": v,
        "quaternion_norm": norm,
    }


class OrbitRun:
    """What a run of the orbit-aware 6-DOF needs of a problem's ``trajectory``: its field, the
    ignition row (``sixdof_fields.IGNITION_NAMES``), the undisturbed burn, and the histories and
    orbit of a recorded burn."""

    def __init__(self, vehicle: Vehicle, trajectory, backend: Backend):
        self.vehicle, self.trajectory, self.backend = vehicle, trajectory, backend
        self.field = field_of(trajectory)
        self.row = ignition_row(trajectory)
        self.attitude = injection.ignition(trajectory).attitude_matrix
        self._undisturbed = None

    def burn(self):
        return undisturbed_burn(self.vehicle, self.field, self.backend)

    @property
    def undisturbed(self) -> np.ndarray:
        """The undisturbed burnout state (6,) [m, m/s, inertial]."""
        if self._undisturbed is None:
            self._undisturbed = self.burn().burnout(np.array(NOMINAL_SCALES), self.row)[0]
        return self._undisturbed

    def histories(self, t: np.ndarray, states: np.ndarray) -> dict:
        """``trajectory_outputs`` of inertial states (13, k), in the ignition body axes: position
        from the ignition point, velocity and attitude turned by the ignition attitude's inverse
        (so with pitch and yaw 0 these are the reference axes of a burn without a trajectory);
        sigma from the undisturbed velocity at the same times, ``gravity_turn`` that velocity's
        angle from the ignition velocity (the field's turn, and the thrust's when the body is
        pitched or yawed from the velocity)."""
        r0t = self.attitude.T
        local = np.array(states, dtype=float, copy=True)
        local[0:3] = r0t @ (states[0:3] - self.row[0:3, None])
        local[3:6] = r0t @ states[3:6]
        qw, qv = self.row[6], -self.row[7:10]  # conj(q0) (x) q: the attitude from the ignition axes
        w, v = states[6], states[7:10]
        local[6] = qw * w - qv @ v
        local[7:10] = qw * v + w * qv[:, None] + np.cross(qv[:, None], v, axis=0)
        vu = r0t @ self.burn().record(NOMINAL_SCALES, self.row, t)[1]
        out = trajectory_outputs(t, local, vu)
        out["gravity_turn"] = angle_between(vu, np.repeat((r0t @ self.row[3:6])[:, None], len(t), axis=1))
        return out

    def injection(self, state) -> "injection.Injection":
        """The orbit at burnout of the inertial state (r, v) (6,), with the undisturbed one."""
        return injection.from_states(state, self.undisturbed, self.trajectory.body)
