"""The three models of a burn, and the registry ``simulate`` and ``sweep`` dispatch through.

- ``sixdof`` (``models.sixdof``): the variable-mass rigid-body 6-DOF, the truth model;
- ``linear`` (``models.linear``): the exact small-angle linear time-varying model;
- ``r110`` (``models.r110``): R-110's closed form, re-derived.

Each entry names the options its model accepts; ``simulate`` and ``sweep`` refuse any other, so a
misspelt or misplaced option is never silently ignored. The model modules import on first use.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Callable

from ..errors import SpinoptError
from .results import ModelRun, ModelSweep, RunInfo

__all__ = ["MODELS", "MODEL_NAMES", "Model", "ModelRun", "ModelSweep", "RunInfo", "get_model"]


def _runner(module: str, function: str) -> Callable:
    """``(problem, spin_rate(s), **options) -> result`` calling ``models.<module>.<function>`` on
    the problem's vehicle, disturbances and gravity (the module imports on first use)."""
    def run(problem, spin, **options):
        fn = getattr(importlib.import_module(f"{__name__}.{module}"), function)
        if problem.trajectory is None:
            return fn(problem.vehicle, problem.disturbances, spin, gravity=problem.gravity, **options)
        # the burn in its orbit: the 6-DOF flies it, the surrogates' deviations are mapped to it
        orbit = importlib.import_module(f"{__name__}.injection")
        return orbit.run_in_orbit(module, fn, problem, spin, **options)

    run.__name__ = f"{module}_{function}"
    return run


@dataclass(frozen=True)
class Model:
    """A model of the burn: its name, label, the options it takes and how it runs.

    ``simulate(problem, spin_rate, **options) -> ModelRun``;
    ``sweep(problem, spin_rates, **options) -> ModelSweep`` (spin rates [rad/s]).
    ``sweep_options`` are the options of ``sweep`` (``simulate`` may take more).
    """

    name: str
    label: str
    options: tuple[str, ...]
    sweep_options: tuple[str, ...]
    simulate: Callable[..., ModelRun]
    sweep: Callable[..., ModelSweep]
    small_angle: bool  # a surrogate linearised about the undisturbed body

    def check_options(self, options: dict, *, sweep: bool = False) -> dict:
        """``options`` if this model takes each of them; else an error naming the right model."""
        allowed = self.sweep_options if sweep else self.options
        for key in options:
            if key not in allowed:
                owners = [m.name for m in MODELS.values() if key in m.options]
                where = (f"it applies to model {', '.join(owners)} only" if owners
                         else "no model takes it")
                raise SpinoptError(f"model {self.name} has no option {key!r} ({where}); its options: "
                                   f"{', '.join(allowed) or 'none'}", argument=key)
        return options


MODELS: dict[str, Model] = {
    # backend: how native code runs (spinopt.Backend, given to simulate and sweep); compile: its
    # deprecated form
    "sixdof": Model("sixdof", "6-DOF (truth)",
                    ("integrator", "method", "steps_per_revolution", "steps", "backend", "compile", "progress"),
                    ("method", "steps_per_revolution", "backend", "compile", "threads", "progress"),
                    _runner("sixdof_runs", "simulate_sixdof"), _runner("sixdof_runs", "sweep_sixdof"),
                    small_angle=False),
    "linear": Model("linear", "linear small-angle", ("n_points", "segments"), ("segments",),
                    _runner("linear", "simulate_linear"), _runner("linear", "sweep_linear"),
                    small_angle=True),
    "r110": Model("r110", "R-110 closed form", ("fit", "inertia_ratio", "n_points"),
                  ("fit", "inertia_ratio"), _runner("r110", "simulate_r110"), _runner("r110", "sweep_r110"),
                  small_angle=True),
}
MODEL_NAMES = tuple(MODELS)


def get_model(name: str) -> Model:
    """The registered model ``name`` (one of ``MODEL_NAMES``), or an error listing them."""
    from ..checks import check_choice

    return MODELS[check_choice(name, MODEL_NAMES, "model")]
