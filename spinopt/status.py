"""One status for every result, and the command line's exit code that follows from it.

Every result type (``Trajectory``, ``Sweep``, ``Design``, ``MonteCarloResult``, ``ExportResult``)
carries a ``status`` from ``Status``; ``success`` is ``status is Status.OK``. The command line maps
a status to its exit code here and nowhere else (``exit_code``), so a script can tell "the answer
is no" (1) from "the input was wrong" (2), "spinopt broke" (3) and "work was lost, resume it" (4).
"""

from __future__ import annotations

from enum import Enum


class Status(str, Enum):
    """What a result is worth. A ``str`` subclass, so ``status == "ok"`` and JSON both work."""

    OK = "ok"  # the answer asked for, within its stated accuracy
    INFEASIBLE = "infeasible"  # a design that no point of the search range meets
    NOT_VERIFIED = "not_verified"  # an answer the truth model (6-DOF) did not confirm
    PARTIAL = "partial"  # work was lost (a worker, a scheduler, an interrupt): resume to finish
    FAILED = "failed"  # the computation ran but its result is not usable (non-finite, all failed)

    def __str__(self) -> str:
        return self.value


# Exit codes of the command line (``spinopt --help`` lists them).
EXIT_OK = 0
EXIT_NOT_MET = 1  # infeasible, not verified, or failed: the result says why
EXIT_BAD_INPUT = 2  # a file, an option or the environment (a scheduler, a directory) is wrong
EXIT_INTERNAL = 3  # a defect in spinopt: the traceback is shown with --debug
EXIT_PARTIAL = 4  # work was lost; the message says how to resume
EXIT_INTERRUPTED = 130  # Ctrl-C: what was finished is kept

_EXIT = {Status.OK: EXIT_OK, Status.INFEASIBLE: EXIT_NOT_MET, Status.NOT_VERIFIED: EXIT_NOT_MET,
         Status.FAILED: EXIT_NOT_MET, Status.PARTIAL: EXIT_PARTIAL}

EXIT_CODES_HELP = (
    "exit codes: 0 ok; 1 the result does not meet the request (infeasible, not verified, failed); "
    "2 bad input (a file, an option, a scheduler address); 3 an internal error (--debug shows the "
    "traceback); 4 partial: work was lost, rerun with --resume to finish it; 130 interrupted")


def exit_code(status: Status | str) -> int:
    """The command line's exit code for a result's ``status``."""
    return _EXIT[Status(status)]
