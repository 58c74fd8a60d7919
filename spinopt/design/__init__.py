"""Design: the minimum spin rate and the misalignment budget for a tolerance, and the aim.

``solve(problem)`` answers the problem's ``design`` block by the solver the design table gives its
``find``, ``combine`` and tolerance (``methods.METHODS``; every solver follows
``protocol.DesignSolver``) and returns one type, ``Design`` (``result``). The solvers:
``solver.PointingSolver`` (worst case or RSS, a pointing tolerance, flat space),
``probabilistic.ProbabilisticSolver`` (``combine: probability``, on ``common_samples``) and
``orbit_design.OrbitSolver`` (flown in its orbit, to ``orbit_tolerance``: ``requirements`` and
``orbit_flights``). Their parts: ``gains`` (gain models and the ripple-resolving scan grid),
``nlp`` (the surrogate problems, and the minimum-spin solve as one CasADi function for export),
``verify`` (the 6-DOF check), ``messages`` (diagnoses in the user's terms). ``find: aim``, the
ignition attitude, is its own question: ``spinopt.aim`` (``aim.aim``), returning an ``AimDesign``.
"""

from .gains import GainModel, gain_model, linear_gain_model, r110_gain_model, scan_grid, tabulated_gain_model
from .methods import METHODS, solve
from .protocol import DesignSolver, SolveOptions
from .requirements import OrbitCheck, Requirement, RequirementCheck
from .result import (Design, DesignIteration, DesignScan, DesignStatistics, DesignTimings, Robustness,
                     SolverStats, StatisticScan)

__all__ = ["METHODS", "Design", "DesignIteration", "DesignScan", "DesignSolver", "DesignStatistics",
           "DesignTimings", "GainModel", "OrbitCheck", "Requirement", "RequirementCheck", "Robustness",
           "SolveOptions", "SolverStats", "StatisticScan", "gain_model", "linear_gain_model",
           "r110_gain_model", "scan_grid", "solve", "tabulated_gain_model"]
