"""What is exported: each function with its inputs, outputs, units and a sampler of test inputs.

``build_exportables`` turns a problem into the list of ``Exportable`` items (``ports``) ``export``
writes: the 6-DOF right-hand side and fixed-step burn in the problem's field (with its
``initial_state`` helper; ``burn_export``, one path with or without a trajectory), and without a
trajectory the linear-surrogate sigma with its gradient and the minimum-spin design function, with
one the osculating elements of a burnout state (``orbit_exportables``).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..backend import Backend
from ..design.gains import linear_gain_model, scan_grid
from ..design.nlp import design_function
from ..errors import SpinoptError
from ..models import linear
from ..models.sixdof_equations import N_PARAMS
from ..models.surrogate import LinearSurrogate
from ..problem import DEFAULT_SPIN_RATE_RANGE, Problem
from ..units import RPM
from ..vehicle import DISTURBANCE_NAMES, DISTURBANCE_SI_UNITS, PARAM_NAMES, PARAM_UNITS
from .burn_export import (  # noqa: F401  (re-exported: the burn's steps and validity)
    ACCURACY_TARGET, burn_exportable, burn_steps, burn_validity, rhs_exportable,
)
from .orbit_exportables import elements_exportable
from .ports import Exportable, Port, dense_function, params_port, random_params  # noqa: F401  (re-exported)


def _sigma_exportable(problem: Problem, prefix: str, spin_rate: float | None = None) -> Exportable:
    # The linear model's segment grid is built for spins up to max_spin_rate (linear.py).
    max_spin = max(linear.DEFAULT_MAX_SPIN_RATE, spin_rate or 0.0, problem.spin_rate)
    # sigma of the gains the design and the Monte Carlo use (the one surrogate interface)
    base = LinearSurrogate(problem.vehicle, max_spin_rate=max_spin).sigma_function()
    segments = linear.segment_grid(problem.vehicle, max_spin).n_segments
    p = ca.SX.sym("params", N_PARAMS) if _is_sx(base) else ca.MX.sym("params", N_PARAMS)
    sigma = base(p)
    grad = ca.jacobian(sigma, p)
    f = dense_function(prefix + "sigma", [p], [sigma, grad], ["params"], ["sigma", "dsigma_dparams"])
    grad_units = tuple(f"rad/({u})" if u != "rad" else "rad/rad" for u in PARAM_UNITS)
    return Exportable(
        "sigma", f, [params_port()],
        [Port("sigma", (1, 1), "rad", None, "sigma at burnout from the small-angle linear model "
                                             "(docs/models.md, the linear model)"),
         Port("dsigma_dparams", (1, N_PARAMS), grad_units, PARAM_NAMES,
               "gradient of sigma with respect to the spin rate and each disturbance and azimuth")],
        "linear-surrogate sigma at burnout and its gradient",
        lambda rng: [random_params(rng, max_spin)],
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
    builders = {
        "rhs": lambda: rhs_exportable(problem, prefix),
        "burn": lambda: burn_exportable(problem, prefix, n_steps, steps_per_revolution),
        "sigma": lambda: _sigma_exportable(problem, prefix, spin_rate),
        "design": lambda: _design_exportable(problem, prefix),
        "elements": lambda: elements_exportable(problem, prefix),
    }
    return [builders[key]() for key in keys]
