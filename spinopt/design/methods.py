"""The design table: which solver answers a problem's ``design`` block, and ``solve``.

``METHODS`` maps ``(find, combine, tolerance)`` to a solver class (``design.protocol.DesignSolver``:
built from the problem and the ``SolveOptions``, then ``solve() -> Design``), as
``scipy.integrate.solve_ivp`` maps its ``method`` names to ``OdeSolver`` classes. The tolerance is
what the design bounds and where (``tolerance_kind``):

- ``pointing``: sigma at burnout, in flat space (a problem without a ``trajectory``);
- ``pointing_in_orbit``: sigma at burnout, flown in its orbit (a trajectory, no orbit tolerance);
- ``orbit``: the orbit at burnout (``design.orbit_tolerance``, with or without a pointing
  tolerance), flown in its orbit.

A combination no solver answers maps to a ``Refused``, which raises the ``ProblemError`` the file
reader raises for it (the same key and words), so a problem built in Python is refused as its file
would be. ``find: aim`` (an attitude, not a spin or a budget) is not in the table: it has its own
function and result, ``spinopt.aim`` (``design.aim``).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..backend import Backend, resolve
from ..errors import ProblemError, SpinoptError
from ..problem import PROBABILITY_SPIN_AND_BUDGET, Problem
from ..trajectory_spec import ORBIT_TOLERANCE_RSS, ORBIT_TOLERANCE_SPIN_AND_BUDGET
from .gains import GainModel
from .orbit_design import OrbitSolver
from .probabilistic import ProbabilisticSolver
from .protocol import MAX_CORRECTIONS, SolveOptions
from .result import Design
from .solver import PointingSolver

FINDS = ("min_spin_rate", "budget", "spin_and_budget")
COMBINES = ("worst_case", "rss", "probability")
TOLERANCES = ("pointing", "pointing_in_orbit", "orbit")

SPIN_AND_BUDGET_IN_ORBIT = ("find: spin_and_budget does not fly the burn in its orbit: it trades the spin "
                            "against the budget on sigma alone; use find: min_spin_rate or budget, or "
                            "remove the trajectory section for the flat-space design")


@dataclass(frozen=True)
class Refused:
    """A combination no solver answers: called as a solver class is, it raises the
    ``ProblemError`` with ``key`` and ``message`` (the file reader's for the same rule)."""

    key: str
    message: str

    def __call__(self, problem: Problem, options: SolveOptions):
        raise ProblemError(self.message, path=problem.path or "problem", key=self.key)


def _table() -> dict:
    table = {}
    for find in FINDS:
        for combine in ("worst_case", "rss"):
            table[find, combine, "pointing"] = PointingSolver
        table[find, "probability", "pointing"] = ProbabilisticSolver
        for combine in COMBINES:
            table[find, combine, "pointing_in_orbit"] = OrbitSolver
        for combine in ("worst_case", "probability"):
            table[find, combine, "orbit"] = OrbitSolver
        table[find, "rss", "orbit"] = Refused("design.orbit_tolerance", ORBIT_TOLERANCE_RSS)
    table["spin_and_budget", "probability", "pointing"] = Refused("design.find", PROBABILITY_SPIN_AND_BUDGET)
    for combine in COMBINES:
        table["spin_and_budget", combine, "pointing_in_orbit"] = Refused("design.find", SPIN_AND_BUDGET_IN_ORBIT)
        table["spin_and_budget", combine, "orbit"] = Refused("design.orbit_tolerance",
                                                             ORBIT_TOLERANCE_SPIN_AND_BUDGET)
    return table


# (find, combine, tolerance) -> a DesignSolver class, or the Refused rule
METHODS = _table()


def tolerance_kind(problem: Problem) -> str:
    """What ``problem.design`` bounds and where: ``pointing``, ``pointing_in_orbit`` or ``orbit``."""
    if problem.design.orbit_tolerance is not None:
        return "orbit"
    return "pointing" if problem.trajectory is None else "pointing_in_orbit"


def method_of(problem: Problem):
    """The design table's entry for ``problem.design`` (a solver class or a ``Refused``)."""
    spec = problem.design
    return METHODS[spec.find, spec.combine, tolerance_kind(problem)]


def solve(problem: Problem, *, verify: bool | None = None, surrogate: str | None = None,
          gains: GainModel | None = None, scan_points: int | None = None,
          azimuth_search: bool = True, max_corrections: int = MAX_CORRECTIONS,
          backend: Backend | None = None, compile=None, progress=None) -> Design:
    """Solve ``problem.design`` on the surrogate, then verify and correct it on the 6-DOF, by the
    solver the design table (``METHODS``) gives its ``find``, ``combine`` and tolerance.

    Parameters
    ----------
    problem : Problem
        A problem with a ``design`` block (``DesignSpec``).
    verify, surrogate : optional
        Override the problem file's ``design.verify`` and ``design.surrogate``.
    gains : GainModel, optional
        A gain model to use instead of the named surrogate (tests, tabulated 6-DOF gains; the
        pointing design only).
    scan_points : int, optional
        Spins in the ripple scan (default from ``scan_grid``; the pointing design only).
    azimuth_search : bool
        Also search the relative azimuths on the full 6-DOF (worst case only).
    max_corrections : int
        Correction rounds (of the orbit design: calibration rounds) before the design is reported
        as not verified.
    backend : Backend, optional
        How the gain function (and its Jacobian) and the 6-DOF check run (``spinopt.Backend``;
        ``compile`` is its deprecated form).
    progress : callable, optional
        ``progress(done, total, phase)``: each round (surrogate solve and 6-DOF check), or the
        samples of each 6-DOF Monte Carlo check.

    Returns
    -------
    Design
        Spin rate [rad/s], budget [SI], sigma per model [rad], and ``status``: ``ok``,
        ``infeasible`` (the reason in ``message``), ``not_verified`` (the 6-DOF did not confirm
        it within ``max_corrections`` rounds) or ``failed``. With ``combine: probability`` its
        ``statistics`` hold the Monte Carlo; flown in its orbit, its ``orbit`` what the 6-DOF
        there met. ``find: aim`` is answered by ``spinopt.aim`` instead.
    """
    spec = problem.design
    if getattr(spec, "find", None) == "aim":
        raise SpinoptError("find: aim asks for the ignition attitude, not a spin or a budget: call "
                           "spinopt.aim(problem), which returns an AimDesign (the command line's "
                           "spinopt solve does so for such a file)", argument="design")
    if spec is None:
        raise SpinoptError("the problem has no design block; add one, e.g. design: {find: "
                           "min_spin_rate, pointing_tolerance: 0.5 deg} (problems/README.md)",
                           path=problem.path or "problem", argument="design")
    options = SolveOptions(verify, surrogate, gains, scan_points, azimuth_search, max_corrections,
                           resolve(backend, compile, where="solve"), progress)
    return method_of(problem)(problem, options).solve()


__all__ = ["METHODS", "Refused", "method_of", "solve", "tolerance_kind"]
