"""Simulate one burn or sweep the spin rate, with any of the three models.

``simulate`` returns a ``Trajectory`` (time histories in SI, ``sigma_final`` in rad); ``sweep``
returns a ``Sweep`` (sigma at burnout against spin rate, per model). Both carry ``success``,
``message`` and ``warnings`` and plot themselves; plotting and printing live elsewhere.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Callable, Sequence

import numpy as np

from .errors import SpinoptError
from .problem import Problem
from .sixdof import (
    DEFAULT_STEPS_PER_REVOLUTION, SixDof, cvodes_integrator, initial_state,
    steps_for, trajectory_outputs,
)
from .vehicle import Vehicle
from .units import RPM

MODELS = ("sixdof", "linear", "r110")
INTEGRATORS = ("rk", "cvodes")

# Quaternion norm drift beyond this means the step is far too coarse for the motion (the default
# step drifts by a few 1e-6 over a burn, and the rotation matrix divides the drift out).
QUATERNION_DRIFT_LIMIT = 1e-4


def check_choice(value: str, choices: Sequence[str], what: str) -> str:
    """Closed option sets: the error lists the choices."""
    if value not in choices:
        raise SpinoptError(f"{what} must be one of {', '.join(choices)}; got {value!r}")
    return value


@lru_cache(maxsize=8)
def sixdof_model(vehicle: Vehicle, gravity: tuple[float, float, float], compile: bool = True) -> SixDof:
    """The compiled 6-DOF of a vehicle, built once per process (vehicles are frozen and hashable)."""
    return SixDof.build(vehicle, gravity, compile=compile)


@dataclass
class Trajectory:
    """One burn. Angles in rad, rates in rad/s, time in s; ``*_deg`` properties for display."""

    model: str
    spin_rate: float  # [rad/s]
    time: np.ndarray  # [s]
    outputs: dict[str, np.ndarray]  # sigma, gamma, lambda, roll, pitch, yaw, body_tilt, ...
    sigma_final: float  # [rad]
    success: bool = True
    message: str = "ok"
    warnings: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)  # integrator, steps, timings, fitted constants
    problem: Problem | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.outputs[name]

    @property
    def sigma(self) -> np.ndarray:
        return self.outputs["sigma"]

    @property
    def sigma_final_deg(self) -> float:
        return math.degrees(self.sigma_final)

    @property
    def spin_rate_rpm(self) -> float:
        return self.spin_rate / RPM

    def final(self) -> dict[str, float]:
        """Burnout values of the scalar histories [SI]."""
        return {k: float(v[-1]) for k, v in self.outputs.items() if np.ndim(v) == 1 and k != "time"}

    def to_dict(self) -> dict:
        return {
            "model": self.model,
            "spin_rate_rpm": self.spin_rate_rpm,
            "sigma_deg": self.sigma_final_deg,
            "success": self.success,
            "message": self.message,
            "warnings": list(self.warnings),
            "burnout": {k: v for k, v in self.final().items()},
            "info": {k: v for k, v in self.info.items() if isinstance(v, (int, float, str, bool))},
        }

    def plot(self, path=None):
        from .plots import plot_trajectory

        return plot_trajectory(self, path)


@dataclass
class Sweep:
    """sigma at burnout against spin rate, one array per model."""

    spin_rates: np.ndarray  # [rad/s]
    sigma: dict[str, np.ndarray]  # model -> sigma_final [rad]
    success: bool = True
    message: str = "ok"
    warnings: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)
    problem: Problem | None = None
    gains: np.ndarray | None = None  # (n, 4) complex, linear model only
    peak_body_tilt: dict[str, np.ndarray] = field(default_factory=dict)  # surrogate -> [rad]

    @property
    def models(self) -> tuple[str, ...]:
        return tuple(self.sigma)

    @property
    def spin_rate_rpm(self) -> np.ndarray:
        return self.spin_rates / RPM

    @property
    def sigma_deg(self) -> dict[str, np.ndarray]:
        return {m: np.degrees(s) for m, s in self.sigma.items()}

    def to_dict(self) -> dict:
        out = {
            "model": ",".join(self.models),
            "spin_rate_rpm": [float(x) for x in self.spin_rate_rpm],
            "success": self.success,
            "message": self.message,
            "warnings": list(self.warnings),
        }
        if len(self.models) == 1:
            out["sigma_deg"] = [float(x) for x in self.sigma_deg[self.models[0]]]
        else:
            out["sigma_deg"] = {m: [float(x) for x in s] for m, s in self.sigma_deg.items()}
        out["info"] = {k: v for k, v in self.info.items() if isinstance(v, (int, float, str, bool))}
        return out

    def plot(self, path=None):
        from .plots import plot_sweep

        return plot_sweep(self, path)


def _spin(problem: Problem, spin_rate: float | None) -> float:
    p0 = problem.spin_rate if spin_rate is None else float(spin_rate)
    if not math.isfinite(p0) or p0 < 0:
        raise SpinoptError(f"spin rate must be a finite value >= 0 rad/s; got {p0} rad/s")
    return p0


def _steps(problem: Problem, p0: float, steps_per_revolution: int) -> tuple[int, list[str]]:
    if int(steps_per_revolution) != steps_per_revolution or steps_per_revolution < 4:
        raise SpinoptError(f"steps_per_revolution must be a whole number >= 4; got {steps_per_revolution}")
    warnings = []
    if steps_per_revolution < DEFAULT_STEPS_PER_REVOLUTION:
        warnings.append(
            f"RK4 with {steps_per_revolution} steps per revolution is coarser than the default "
            f"{DEFAULT_STEPS_PER_REVOLUTION}, which keeps sigma within 1e-4 relative of CVODES")
    q0 = problem.disturbances.initial_pitch_rate.value
    return steps_for(problem.vehicle, p0, q0, int(steps_per_revolution)), warnings


def simulate(problem: Problem, spin_rate: float | None = None, *, model: str = "sixdof",
             integrator: str = "rk", steps_per_revolution: int = DEFAULT_STEPS_PER_REVOLUTION,
             compile: bool = True, **surrogate_options) -> Trajectory:
    """Simulate the burn of ``problem`` at ``spin_rate`` [rad/s] (default: the file's spin rate).

    model: ``sixdof`` (truth), ``linear`` (small-angle, exact) or ``r110`` (closed form).
    integrator (sixdof): ``rk`` fixed-step RK4 tied to the spin, or ``cvodes`` adaptive.
    ``surrogate_options`` go to the R-110 model (``fit``, ``inertia_ratio``).
    """
    check_choice(model, MODELS, "model")
    check_choice(integrator, INTEGRATORS, "integrator")
    p0 = _spin(problem, spin_rate)
    params = problem.disturbances.params(p0)
    if model != "sixdof":
        if integrator != "rk":
            raise SpinoptError(f"integrator {integrator!r} applies to model sixdof only, not {model}")
        return _simulate_surrogate(problem, p0, model, **surrogate_options)
    if surrogate_options:
        raise SpinoptError(f"options {sorted(surrogate_options)} apply to the r110 model only")
    n, warnings = _steps(problem, p0, steps_per_revolution)
    start = _time.perf_counter()
    info = {"integrator": integrator, "steps": n}
    if integrator == "rk":
        sim = sixdof_model(problem.vehicle, problem.gravity, compile)
        if sim.warning:
            warnings.append(sim.warning)
        t, states = sim.record(params, n)
        info["compiled"] = sim.compiled
    else:
        import casadi as ca

        t = np.linspace(0.0, problem.vehicle.burn_time, n // 4 + 1)
        f = cvodes_integrator(problem.vehicle, problem.gravity, t)
        x0 = np.array(initial_state(problem.vehicle, ca.DM(params))).ravel()
        xs = np.array(f(x0=x0, p=params)["xf"])
        states = np.hstack([x0[:, None], xs])
    info["seconds"] = _time.perf_counter() - start
    out = trajectory_outputs(t, states)
    sigma_final = float(out["sigma"][-1])
    drift = float(np.max(np.abs(out["quaternion_norm"] - 1.0)))
    if drift > QUATERNION_DRIFT_LIMIT:
        warnings.append(f"quaternion norm drifted by {drift:.1e}: the step is too coarse; "
                        "raise steps_per_revolution")
    ok = bool(np.all(np.isfinite(states)))
    return Trajectory("sixdof", p0, t, out, sigma_final, ok,
                      "ok" if ok else "integration produced non-finite states", warnings, info, problem)


def _simulate_surrogate(problem: Problem, p0: float, model: str, **options) -> Trajectory:
    start = _time.perf_counter()
    if model == "linear":
        from .linear import simulate_linear

        if options:
            raise SpinoptError(f"options {sorted(options)} apply to the r110 model only")
        res = simulate_linear(problem.vehicle, problem.disturbances, p0)
    else:
        from .r110 import simulate_r110

        res = simulate_r110(problem.vehicle, problem.disturbances, p0, **options)
    info = dict(res.get("info", {}))
    info["seconds"] = _time.perf_counter() - start
    outputs = {k: np.asarray(v) for k, v in res["outputs"].items()}
    ok = math.isfinite(res["sigma_final"])
    return Trajectory(model, p0, outputs["time"], outputs, float(res["sigma_final"]), ok,
                      "ok" if ok else "surrogate returned a non-finite sigma",
                      list(res.get("warnings", [])), info, problem)


def sweep(problem: Problem, spin_rates, *, models: Sequence[str] = ("sixdof",),
          steps_per_revolution: int = DEFAULT_STEPS_PER_REVOLUTION, compile: bool = True,
          progress: Callable[[int, int], None] | None = None, **surrogate_options) -> Sweep:
    """sigma at burnout for each spin rate [rad/s] and each model in ``models``."""
    spin_rates = np.atleast_1d(np.asarray(spin_rates, dtype=float))
    if spin_rates.size == 0 or not np.all(np.isfinite(spin_rates)) or np.any(spin_rates < 0):
        raise SpinoptError("spin rates must be a non-empty list of finite values >= 0 rad/s")
    models = tuple(models)
    if not models:
        raise SpinoptError(f"give at least one model of {', '.join(MODELS)}")
    for m in models:
        check_choice(m, MODELS, "model")
    if surrogate_options and "r110" not in models:
        raise SpinoptError(f"options {sorted(surrogate_options)} apply to the r110 model only")
    sigma: dict[str, np.ndarray] = {}
    warnings: list[str] = []
    info: dict = {}
    gains = None
    peaks: dict[str, np.ndarray] = {}
    total = len(spin_rates) * len(models)
    done = 0
    for m in models:
        start = _time.perf_counter()
        if m == "sixdof":
            sim = sixdof_model(problem.vehicle, problem.gravity, compile)
            if sim.warning:
                warnings.append(sim.warning)
            values = np.empty(len(spin_rates))
            for i, p0 in enumerate(spin_rates):
                n, w = _steps(problem, p0, steps_per_revolution)
                warnings += [x for x in w if x not in warnings]
                values[i] = sim.sigma_final(problem.disturbances.params(p0), n)
                done += 1
                if progress:
                    progress(done, total)
        else:
            res = _sweep_surrogate(problem, spin_rates, m, **(surrogate_options if m == "r110" else {}))
            values = np.asarray(res["sigma"])
            warnings += [x for x in res.get("warnings", []) if x not in warnings]
            if res.get("peak_body_tilt") is not None:
                peaks[m] = np.asarray(res["peak_body_tilt"])
            if m == "linear":
                gains = res.get("gains")
            done += len(spin_rates)
            if progress:
                progress(done, total)
        sigma[m] = values
        info[f"{m}_seconds"] = _time.perf_counter() - start
    ok = all(np.all(np.isfinite(v)) for v in sigma.values())
    return Sweep(spin_rates, sigma, ok, "ok" if ok else "some points returned a non-finite sigma",
                 warnings, info, problem, gains, peaks)


def _sweep_surrogate(problem: Problem, spin_rates: np.ndarray, model: str, **options):
    """Vectorised surrogate sweep: a dict with sigma, warnings, and gains and peaks where known."""
    if model == "linear":
        from .linear import sweep_linear

        return sweep_linear(problem.vehicle, problem.disturbances, spin_rates)
    from .r110 import sweep_r110

    return sweep_r110(problem.vehicle, problem.disturbances, spin_rates, **options)
