"""What is exported: each function with its inputs, outputs, units and a sampler of test inputs.

``build_exportables`` turns a problem into the list of ``Exportable`` items ``export`` writes:
the 6-DOF right-hand side, the fixed-step burn (with its ``initial_state`` helper), the
linear-surrogate sigma with its gradient, and the minimum-spin design function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import casadi as ca
import numpy as np

from ..backend import Backend
from ..design.gains import linear_gain_model, scan_grid
from ..design.nlp import design_function
from ..models import linear
from ..models.sixdof import (
    BLOCK_STEPS, DEFAULT_STEPS_PER_REVOLUTION, N_PARAMS, N_STATES, STATE_NAMES, STATE_UNITS,
    block_function, boundary_times, initial_state, reference_velocity, rhs_function, sigma_of_velocity,
    step_schedule, steps_for,
)
from ..models.surrogate import LinearSurrogate
from ..problem import DEFAULT_SPIN_RATE_RANGE, Problem
from ..units import RPM
from ..vehicle import DISTURBANCE_NAMES, DISTURBANCE_SI_UNITS, PARAM_INDEX, PARAM_NAMES, PARAM_UNITS

ACCURACY_TARGET = ("sigma_final within 1e-4 relative of a tight adaptive (CVODES) solution, "
                   f"at {DEFAULT_STEPS_PER_REVOLUTION} RK4 steps per revolution of the fastest "
                   "rotation (tests/test_sixdof.py)")

_STATE_RATE_UNITS = ("m/s",) * 3 + ("m/s^2",) * 3 + ("1/s",) * 4 + ("rad/s^2",) * 3


@dataclass
class Port:
    """One input or output: name, shape and units (one per element when ``layout`` is given)."""

    name: str
    shape: tuple[int, int]
    units: str | tuple[str, ...]
    layout: tuple[str, ...] | None = None
    description: str = ""

    def to_dict(self) -> dict:
        out = {"name": self.name, "shape": list(self.shape),
               "units": list(self.units) if isinstance(self.units, tuple) else self.units}
        if self.layout is not None:
            out["layout"] = list(self.layout)
        if self.description:
            out["description"] = self.description
        return out


@dataclass
class Exportable:
    """A function to export, its metadata, helpers in the same C file, and a random-input sampler."""

    key: str  # one of FUNCTION_CHOICES
    function: ca.Function
    inputs: list[Port]
    outputs: list[Port]
    description: str
    sample: Callable[[np.random.Generator], list[np.ndarray]]
    helpers: list["Exportable"] = field(default_factory=list)
    codegen: bool = True
    codegen_note: str = ""
    extra: dict = field(default_factory=dict)
    float_steps: int = 1  # sequential steps a float evaluation accumulates rounding over
    float_gain: float = 20.0  # rounding amplification per step (codegen.check.float_tolerance)

    def all_functions(self) -> list["Exportable"]:
        return [self] + self.helpers

    def signature(self) -> dict:
        return {
            "symbol": self.function.name(),
            "description": self.description,
            "inputs": [p.to_dict() for p in self.inputs],
            "outputs": [p.to_dict() for p in self.outputs],
        }


def _params_port(name="params") -> Port:
    return Port(name, (N_PARAMS, 1), PARAM_UNITS, PARAM_NAMES,
                 "spin rate, then each disturbance magnitude and its azimuth (PARAM_NAMES order)")


def _state_port(name: str, what: str) -> Port:
    return Port(name, (N_STATES, 1), STATE_UNITS, STATE_NAMES, what)


def _dense_function(name: str, symbols: list, outputs: list, in_names, out_names) -> ca.Function:
    """A named function with dense outputs (C callers get full arrays, no sparsity bookkeeping)."""
    return ca.Function(name, symbols, [ca.densify(o) for o in outputs], list(in_names), list(out_names))


def _random_params(rng: np.random.Generator, spin_max: float) -> np.ndarray:
    """Spin in [spin_max/4, spin_max], disturbances of R-110's size or a few times it, any azimuth."""
    magnitude = {"thrust_misalignment": math.radians(0.3), "thrust_offset": 3e-3,
                 "principal_axis_misalignment": math.radians(0.3), "initial_pitch_rate": math.radians(1.0)}
    p = np.zeros(N_PARAMS)
    p[PARAM_INDEX["spin_rate"]] = rng.uniform(0.25, 1.0) * spin_max
    for name in DISTURBANCE_NAMES:
        p[PARAM_INDEX[name]] = rng.uniform(0.0, magnitude[name])
        p[PARAM_INDEX[name + "_azimuth"]] = rng.uniform(0.0, 2 * math.pi)
    return p


def perturbed_state(rng: np.random.Generator, x0: np.ndarray, position_std: float) -> np.ndarray:
    """A state near ``x0`` for checking a right-hand side: any attitude (a random unit
    quaternion), position off by ``position_std`` [m], velocity by 100 m/s, the transverse rates
    by 0.05 rad/s."""
    quat = rng.normal(size=4)
    x0[6:10] = quat / np.linalg.norm(quat)
    x0[0:6] += rng.normal(scale=[position_std] * 3 + [1e2] * 3)
    x0[11:13] += rng.normal(scale=0.05, size=2)
    return x0


def _rhs_exportable(problem: Problem, prefix: str) -> Exportable:
    vehicle = problem.vehicle
    base = rhs_function(vehicle, problem.gravity)
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", N_STATES), ca.SX.sym("params", N_PARAMS)
    f = _dense_function(prefix + "rhs", [t, x, p], [base(t, x, p)], ["t", "x", "params"], ["xdot"])
    spin = max(problem.spin_rate, 1.0)

    def sample(rng):
        params = _random_params(rng, 2 * spin)
        x0 = perturbed_state(rng, np.array(initial_state(vehicle, ca.DM(params))).ravel(), 1e3)
        return [np.array([rng.uniform(0, vehicle.burn_time)]), x0, params]

    return Exportable(
        "rhs", f,
        [Port("t", (1, 1), "s", None, "time since ignition"),
         _state_port("x", "6-DOF state (STATE_NAMES order)"), _params_port()],
        [Port("xdot", (N_STATES, 1), _STATE_RATE_UNITS, STATE_NAMES, "time derivative of the state")],
        "6-DOF right-hand side xdot = f(t, x, params) (docs/models.md, the 6-DOF), vehicle tables baked in",
        sample)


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


def _burn_exportable(problem: Problem, prefix: str, n_steps: int, steps_per_revolution: int) -> Exportable:
    vehicle = problem.vehicle
    # The SX block, not the compiled external of SixDof: folded inside an MX function, CasADi
    # generates it once and calls it in a C loop (n_steps / BLOCK_STEPS times). RK4, with the
    # profile rates at each step's midpoint (fourth order across table breakpoints).
    block = block_function(vehicle, problem.gravity, BLOCK_STEPS, method="rk4", scaled=False,
                           name=prefix + "rk4_block")
    x0, p = ca.MX.sym("x0", N_STATES), ca.MX.sym("params", N_PARAMS)
    # The steps of spinopt's own burn (models.sixdof_schedule): t_b / n_steps, with the profiles'
    # breakpoints as step boundaries; one fold (a C loop) per run of equal steps.
    schedule = step_schedule(vehicle, n_steps, BLOCK_STEPS)
    xt = ca.vertcat(x0, 0)
    for n, h in schedule.runs:
        xt = block.fold(n // BLOCK_STEPS)(xt, h, p)
    xf = xt[:N_STATES]
    ref = reference_velocity(vehicle, problem.gravity)
    burn = _dense_function(prefix + "burn", [x0, p], [xf, sigma_of_velocity(xf[3:6], ref)],
                           ["x0", "params"], ["xf", "sigma_final"])
    ps = ca.SX.sym("params", N_PARAMS)
    init = _dense_function(prefix + "initial_state", [ps], [initial_state(vehicle, ps)], ["params"], ["x0"])
    validity = burn_validity(problem, n_steps, steps_per_revolution)
    spin_max = validity["spin_rate_range"][1]

    def sample_params(rng):
        return [_random_params(rng, spin_max)]

    def sample(rng):
        params = _random_params(rng, spin_max)
        return [np.array(initial_state(vehicle, ca.DM(params))).ravel(), params]

    helper = Exportable(
        "initial_state", init, [_params_port()],
        [_state_port("x0", "state at ignition: origin, V0 along +x, body = reference axes, "
                           "omega = (p0, 0, 0) + q0 e(phi)")],
        "the state at ignition for a parameter vector (use it to build the burn's x0)", sample_params)
    return Exportable(
        "burn", burn,
        [_state_port("x0", "state at ignition (initial_state(params))"), _params_port()],
        [_state_port("xf", "state at burnout"),
         Port("sigma_final", (1, 1), "rad", None,
               "angle between the burnout velocity and the undisturbed one (+x without gravity; "
               "R-110 eq. A14)")],
        f"fixed-step RK4 burn over {vehicle.burn_time:g} s in {schedule.steps} steps "
        f"(blocks of {BLOCK_STEPS}, steps of at most {vehicle.burn_time / n_steps:.4g} s with the "
        f"profiles' breakpoints on step boundaries); valid up to "
        f"{validity['spin_rate_range_rpm'][1]:.4g} rpm",
        sample, helpers=[helper],
        extra={"method": "rk4", "steps": schedule.steps, "resolution": n_steps, "block_steps": BLOCK_STEPS,
               "step_size": vehicle.burn_time / n_steps, "burn_time": vehicle.burn_time,
               "schedule": {
                   "runs": [{"steps": n, "step_size": h} for n, h in schedule.runs],
                   "breakpoints": list(boundary_times(vehicle)) if not schedule.uniform else [],
                   "rule": ("runs of equal steps between the breakpoints of the thrust, of the short "
                            "tables, of tables whose rates the equations take and of large kinks of "
                            "the others (spinopt.models.sixdof_schedule), each stretch in whole blocks "
                            f"of steps no longer than t_b / {n_steps}, so RK4 keeps its order on a "
                            "piecewise-linear curve; one run of equal steps without breakpoints "
                            "inside the burn")},
               "integration_error": ("not estimated in the exported burn (RK4 has no embedded pair); "
                                     "spinopt simulate --method rk4 estimates it by step doubling"),
               "validity": validity},
        float_steps=schedule.steps, float_gain=5.0)


def _sigma_exportable(problem: Problem, prefix: str, spin_rate: float | None = None) -> Exportable:
    # The linear model's segment grid is built for spins up to max_spin_rate (linear.py).
    max_spin = max(linear.DEFAULT_MAX_SPIN_RATE, spin_rate or 0.0, problem.spin_rate)
    # sigma of the gains the design and the Monte Carlo use (the one surrogate interface)
    base = LinearSurrogate(problem.vehicle, max_spin_rate=max_spin).sigma_function()
    segments = linear.segment_grid(problem.vehicle, max_spin).n_segments
    p = ca.SX.sym("params", N_PARAMS) if _is_sx(base) else ca.MX.sym("params", N_PARAMS)
    sigma = base(p)
    grad = ca.jacobian(sigma, p)
    f = _dense_function(prefix + "sigma", [p], [sigma, grad], ["params"], ["sigma", "dsigma_dparams"])
    grad_units = tuple(f"rad/({u})" if u != "rad" else "rad/rad" for u in PARAM_UNITS)
    return Exportable(
        "sigma", f, [_params_port()],
        [Port("sigma", (1, 1), "rad", None, "sigma at burnout from the small-angle linear model "
                                             "(docs/models.md, the linear model)"),
         Port("dsigma_dparams", (1, N_PARAMS), grad_units, PARAM_NAMES,
               "gradient of sigma with respect to the spin rate and each disturbance and azimuth")],
        "linear-surrogate sigma at burnout and its gradient",
        lambda rng: [_random_params(rng, max_spin)],
        extra={"surrogate": "linear", "source_function": "spinopt.models.surrogate.LinearSurrogate.sigma_function",
               "spin_rate_range": [0.0, max_spin], "spin_rate_range_units": "rad/s",
               "validity": "small angles: check the peak body tilt with the 6-DOF (docs/models.md, the "
                           "linear model)", "segments": segments},
        float_steps=segments, float_gain=100.0)


def _is_sx(f: ca.Function) -> bool:
    return f.is_a("SXFunction")


def _design_exportable(problem: Problem, prefix: str) -> Exportable:
    spec = problem.design
    lo, hi = spec.spin_rate_range if spec is not None else DEFAULT_SPIN_RATE_RANGE
    combine = spec.combine if spec is not None else "worst_case"
    if combine == "probability":  # a Monte Carlo design has no closed symbolic form to export
        from ..errors import SpinoptError

        raise SpinoptError("the exported design function is the worst-case or RSS minimum-spin solve; "
                           "combine: probability is a Monte Carlo design (spinopt solve runs it): "
                           "export the other functions (--functions rhs,burn,sigma) or set "
                           "design.combine to worst_case or rss", argument="functions")
    grid = scan_grid(problem.vehicle, lo, hi)
    # Uncompiled: the exported function must serialize as CasADi expressions, not a local library.
    gains = linear_gain_model(problem.vehicle, max(hi, linear.DEFAULT_MAX_SPIN_RATE),
                              backend=Backend(compile="vm", reason="an exported function is serialized"))
    f = design_function(gains.function, grid, combine, prefix + "design")
    nominal = np.array([getattr(problem.disturbances, n).value for n in DISTURBANCE_NAMES])
    # an orbit-tolerance design may have no pointing tolerance: the check samples at 0.5 deg then
    tol = spec.pointing_tolerance if spec is not None and spec.pointing_tolerance is not None else math.radians(0.5)

    def sample(rng):
        return [np.array([tol]), nominal * rng.uniform(0.5, 1.0)]

    return Exportable(
        "design", f,
        [Port("tolerance", (1, 1), "rad", None, "pointing tolerance on sigma at burnout"),
         Port("disturbances", (len(DISTURBANCE_NAMES), 1),
               tuple(DISTURBANCE_SI_UNITS[n] for n in DISTURBANCE_NAMES), DISTURBANCE_NAMES,
               "disturbance magnitudes (any azimuths: the combination is over azimuths)")],
        [Port("spin_rate", (1, 1), "rad/s", None,
               "the lowest spin from which sigma stays within the tolerance to the top of the range"),
         Port("sigma", (1, 1), "rad", None, f"{combine.replace('_', ' ')} surrogate sigma at that spin")],
        f"minimum spin rate on the linear surrogate ({combine.replace('_', ' ')} over azimuths), "
        f"{lo / RPM:.4g} to {hi / RPM:.4g} rpm; raises when infeasible",
        sample, codegen=False,
        codegen_note="IPOPT (nlpsol) cannot be generated as C; use the serialized .casadi file",
        extra={"surrogate": "linear", "combine": combine, "spin_rate_range": [lo, hi],
               "scan_points": len(grid), "error_on_fail": True,
               "method": "ripple-resolving grid brackets the top crossing, IPOPT in log(spin) refines it"})


def build_exportables(problem: Problem, keys, prefix: str, spin_rate: float | None,
                      steps_per_revolution: int) -> list[Exportable]:
    """The ``Exportable`` of each of ``keys`` (``FUNCTION_CHOICES`` order) for ``problem``.

    ``spin_rate`` [rad/s] (default the problem's) is the highest spin the burn must resolve at
    ``steps_per_revolution``; it also widens the linear surrogate's range.
    """
    n_steps = burn_steps(problem, spin_rate, steps_per_revolution)
    if problem.trajectory is not None:  # the burn in its orbit (codegen.orbit_exportables)
        from . import orbit_exportables as orb

        builders = {
            "rhs": lambda: orb.orbit_rhs_exportable(problem, prefix),
            "burn": lambda: orb.orbit_burn_exportable(problem, prefix, n_steps, steps_per_revolution),
            "elements": lambda: orb.elements_exportable(problem, prefix),
        }
        return [builders[key]() for key in keys]
    builders = {
        "rhs": lambda: _rhs_exportable(problem, prefix),
        "burn": lambda: _burn_exportable(problem, prefix, n_steps, steps_per_revolution),
        "sigma": lambda: _sigma_exportable(problem, prefix, spin_rate),
        "design": lambda: _design_exportable(problem, prefix),
    }
    return [builders[key]() for key in keys]

