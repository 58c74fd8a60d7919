"""spinopt: spin-rate and misalignment-budget design for spin-stabilised solid-rocket stages.

After NASA TR R-110 (Buglia, Young, Timmons, Brinkworth, 1961), on CasADi. SI units inside.

The public API, imported on first use (so ``import spinopt`` and the command line start fast)::

    problem = spinopt.load_problem("problems/scout_like.yaml")
    traj = spinopt.simulate(problem, "150 rpm") # Trajectory (SI, a pint Quantity or text with units)
    result = spinopt.sweep(problem, spins)      # Sweep
    design = spinopt.solve(problem)             # Design (design.statistics, design.orbit: optional parts)
    aimed = spinopt.aim(problem)                # AimDesign (design: {find: aim}, a trajectory)
    spinopt.export(problem, "out/")             # ExportResult
    mc = spinopt.monte_carlo(problem, probability=0.9973)  # MonteCarloResult (a dispersions section)
    spinopt.simulate(problem, backend=spinopt.Backend(compile="vm"))  # how native code runs

Every result has a ``status`` (``spinopt.status.Status``: ok, infeasible, not_verified, partial,
failed) and ``success``; ``to_dict()`` for JSON, ``to_pandas()`` for the numbers, ``plot(path,
ax=...)`` for a figure. Probabilities are fractions here, percentages in files.
"""

from __future__ import annotations

import importlib

from .errors import ProblemError, SpinoptError

__version__ = "0.2.0"

# public name -> the module that owns it
_API = {
    "Problem": "problem", "DesignSpec": "problem", "BudgetItem": "problem",
    "load_problem": "problem", "problem_from_dict": "problem",
    "Vehicle": "vehicle", "Profile": "vehicle", "Disturbance": "vehicle", "Disturbances": "vehicle",
    "DISTURBANCE_NAMES": "vehicle", "PARAM_NAMES": "vehicle",
    "MODELS": "models", "MODEL_NAMES": "models", "ModelRun": "models", "ModelSweep": "models",
    "RunInfo": "models",
    "Backend": "backend",
    "simulate": "simulation", "sweep": "simulation", "Trajectory": "simulation", "Sweep": "simulation",
    "solve": "design", "Design": "design", "GainModel": "design", "SolverStats": "design",
    "DesignTimings": "design", "Robustness": "design", "DesignScan": "design",
    "DesignIteration": "design", "DesignStatistics": "design", "OrbitCheck": "design",
    "aim": "design.aim", "AimDesign": "design.aim_result",
    "R110Fit": "models.r110",
    "run_study": "study", "Study": "study",
    "monte_carlo": "montecarlo", "MonteCarloResult": "montecarlo", "plan": "montecarlo",
    "Status": "status",
    "export": "codegen", "load_exported": "codegen", "ExportResult": "codegen", "Exported": "codegen",
}

__all__ = ["ProblemError", "SpinoptError", "__version__", *_API]


def __getattr__(name: str):
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'spinopt' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later look-ups skip this hook
    return value


def __dir__():
    return sorted(__all__)
