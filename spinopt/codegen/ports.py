"""What an exported function is: ``Exportable`` (a CasADi function, its ports with units and
layouts, its helpers and a sampler of test inputs), ``Port``, and the pieces every export builds
its ports and test inputs from."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import casadi as ca
import numpy as np

from ..disturbances import DISTURBANCES
from ..models.sixdof_equations import N_PARAMS, N_STATES, STATE_NAMES, STATE_UNITS
from ..vehicle import DISTURBANCE_NAMES, PARAM_INDEX, PARAM_NAMES, PARAM_UNITS

STATE_RATE_UNITS = ("m/s",) * 3 + ("m/s^2",) * 3 + ("1/s",) * 4 + ("rad/s^2",) * 3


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


def params_port(name="params") -> Port:
    return Port(name, (N_PARAMS, 1), PARAM_UNITS, PARAM_NAMES,
                 "spin rate, then each disturbance magnitude and its azimuth (PARAM_NAMES order)")


def state_port(name: str, what: str) -> Port:
    return Port(name, (N_STATES, 1), STATE_UNITS, STATE_NAMES, what)


def dense_function(name: str, symbols: list, outputs: list, in_names, out_names) -> ca.Function:
    """A named function with dense outputs (C callers get full arrays, no sparsity bookkeeping)."""
    return ca.Function(name, symbols, [ca.densify(o) for o in outputs], list(in_names), list(out_names))


def random_params(rng: np.random.Generator, spin_max: float) -> np.ndarray:
    """Spin in [spin_max/4, spin_max], disturbances of R-110's size or a few times it, any azimuth."""
    magnitude = {d.name: d.typical for d in DISTURBANCES}  # the registry's typical sizes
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
