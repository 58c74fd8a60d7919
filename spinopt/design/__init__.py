"""Design: the minimum spin rate and the misalignment budget for a pointing tolerance.

``solve(problem)`` solves the problem's ``design`` block on a surrogate's gain model and verifies
it on the 6-DOF. The parts: ``gains`` (gain models and the ripple-resolving scan grid), ``nlp``
(the surrogate problems, and the minimum-spin solve as one CasADi function for export),
``verify`` (the 6-DOF check), ``messages`` (diagnoses in the user's terms), ``result``
(``Design`` and its records); ``orbit_design`` (a trajectory problem's design, to its
``orbit_tolerance``, flown in its orbit).
"""

from .gains import GainModel, gain_model, linear_gain_model, r110_gain_model, scan_grid, tabulated_gain_model
from .result import Design, DesignIteration, DesignScan, DesignTimings, Robustness, SolverStats
from .solver import solve

__all__ = ["Design", "DesignIteration", "DesignScan", "DesignTimings", "GainModel", "Robustness",
           "SolverStats", "gain_model", "linear_gain_model", "r110_gain_model", "scan_grid", "solve",
           "tabulated_gain_model"]
