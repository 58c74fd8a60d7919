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


def _runner(module: str, function: str, *, flies_orbit: bool = False) -> Callable:
    """``(problem, spin_rate(s), backend=None, **options) -> result`` calling
    ``models.<module>.<function>`` on the problem's vehicle, disturbances and gravity (the module
    imports on first use). ``flies_orbit``: the model flies a problem's ``trajectory`` itself
    (it takes ``trajectory=`` and the caller's ``backend``: the 6-DOF); else its run is mapped
    to the orbit (``injection.run_in_orbit``, with the caller's ``backend`` for the undisturbed
    burn)."""
    def run(problem, spin, backend=None, **options):
        fn = getattr(importlib.import_module(f"{__name__}.{module}"), function)
        if flies_orbit:
            options["backend"] = backend
        if problem.trajectory is None:
            return fn(problem.vehicle, problem.disturbances, spin, gravity=problem.gravity, **options)
        if flies_orbit:
            return fn(problem.vehicle, problem.disturbances, spin, gravity=problem.gravity,
                      trajectory=problem.trajectory, **options)
        # the surrogates' run in flat space, its deviations mapped to the orbit
        injection = importlib.import_module(f"{__name__}.injection")
        return injection.run_in_orbit(fn(problem.vehicle, problem.disturbances, spin, gravity=problem.gravity,
                                         **options), problem, backend)

    run.__name__ = f"{module}_{function}"
    return run


@dataclass(frozen=True)
class Model:
    """A model of the burn: its name, label, the options it takes and how it runs.

    ``simulate(problem, spin_rate, backend=None, **options) -> ModelRun``;
    ``sweep(problem, spin_rates, backend=None, **options) -> ModelSweep`` (spin rates [rad/s];
    ``backend``, a ``spinopt.Backend``: how native code runs, for every model, since a surrogate
    in orbit measures sigma from the compiled undisturbed burn).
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
    # backend: how native code runs (spinopt.Backend, given to simulate and sweep, which hand it
    # to every model's runner); compile: its deprecated form
    "sixdof": Model("sixdof", "6-DOF (truth)",
                    ("integrator", "method", "steps_per_revolution", "steps", "backend", "compile", "progress"),
                    ("method", "steps_per_revolution", "backend", "compile", "threads", "progress"),
                    _runner("sixdof_runs", "simulate_sixdof", flies_orbit=True),
                    _runner("sixdof_runs", "sweep_sixdof", flies_orbit=True),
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
