"""The design protocol: what every design solver takes and does, and the loop's shared constants.

A design solver (``DesignSolver``) is built from a problem and the caller's ``SolveOptions``
(refusing, as a ``SpinoptError``, an option it cannot honour) and answers ``solve() -> Design``.
The design table (``design.methods.METHODS``) picks the solver of a problem by its ``find``, its
``combine`` and the kind of its tolerance, as ``scipy.integrate.solve_ivp`` picks an ``OdeSolver``
class by its ``method``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from ..backend import Backend
from ..checks import check_whole_number
from ..errors import SpinoptError
from ..problem import Problem
from .gains import GainModel
from .result import Design

# Where the constraint is active the 6-DOF sigma must lie in [tol (1 - ACTIVE_RTOL), tol].
ACTIVE_RTOL = 0.005
# After a correction the surrogate aims this fraction inside the tolerance: the 6-DOF/surrogate
# ratio moves a little as the design moves, and this keeps the 6-DOF on the safe side of it.
VERIFY_MARGIN = 1e-3
# Correction rounds before giving up (each is one surrogate solve and 4 6-DOF burns; 2 suffice on
# the examples, since the linear model is within 0.5 % of the 6-DOF there).
MAX_CORRECTIONS = 6
# The most correction rounds one may ask for: each is a surrogate solve and a 6-DOF check, and the
# examples converge in one to three; past this a design that has not converged will not.
MAX_CORRECTIONS_LIMIT = 100


def check_corrections(value) -> int:
    """``max_corrections`` as a whole number from 0 to ``MAX_CORRECTIONS_LIMIT``."""
    n = check_whole_number(value, "max_corrections", 0)
    if n > MAX_CORRECTIONS_LIMIT:
        raise SpinoptError(f"must be at most {MAX_CORRECTIONS_LIMIT} correction rounds (each is a "
                           "surrogate solve and a 6-DOF check; designs converge in one to three); "
                           f"got {n}", argument="max_corrections")
    return n


@dataclass(frozen=True)
class SolveOptions:
    """The caller's options of ``spinopt.solve``, as every solver receives them (``None``: the
    problem file's ``design`` block decides). ``backend`` is resolved (a ``Backend``)."""

    verify: bool | None = None
    surrogate: str | None = None
    gains: GainModel | None = None
    scan_points: int | None = None
    azimuth_search: bool = True
    max_corrections: int = MAX_CORRECTIONS
    backend: Backend | None = None
    progress: Callable | None = None


class DesignSolver(Protocol):
    """One design method: ``__init__`` takes the problem and the options and refuses what it
    cannot honour; ``solve`` returns the ``Design`` (its status says whether it met the request)."""

    def __init__(self, problem: Problem, options: SolveOptions) -> None: ...

    def solve(self) -> Design: ...


__all__ = ["ACTIVE_RTOL", "MAX_CORRECTIONS", "VERIFY_MARGIN", "DesignSolver", "SolveOptions",
           "check_corrections"]
