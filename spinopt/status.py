"""One status for every result, the result base that carries it, and the command line's exit
code that follows from it.

Every result type (``Trajectory``, ``Sweep``, ``Design``, ``AimDesign``, ``MonteCarloResult``,
``ExportResult``, ``Study``) derives from ``Outcome``, which holds its ``status`` (a ``Status``),
``message`` and ``warnings``; ``success`` is ``status is Status.OK``. The command line maps
a status to its exit code here and nowhere else (``exit_code``), so a script can tell "the answer
is no" (1) from "the input was wrong" (2), "spinopt broke" (3) and "work was lost, resume it" (4).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import ClassVar

from .errors import SpinoptError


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

# What the command line's JSON says in "status" when there is no result to carry one: the input
# was refused, spinopt broke, or Ctrl-C stopped the command.
BAD_INPUT = "bad_input"
INTERNAL_ERROR = "internal_error"
INTERRUPTED = "interrupted"

_EXIT = {Status.OK: EXIT_OK, Status.INFEASIBLE: EXIT_NOT_MET, Status.NOT_VERIFIED: EXIT_NOT_MET,
         Status.FAILED: EXIT_NOT_MET, Status.PARTIAL: EXIT_PARTIAL, BAD_INPUT: EXIT_BAD_INPUT,
         INTERNAL_ERROR: EXIT_INTERNAL, INTERRUPTED: EXIT_INTERRUPTED}

EXIT_CODES_HELP = (
    "exit codes: 0 ok; 1 the result does not meet the request (infeasible, not verified, failed); "
    "2 bad input (a file, an option, a scheduler address); 3 an internal error, a defect in "
    "spinopt (--debug shows the traceback); 4 partial: work was lost, rerun with --resume to "
    "finish it; 130 interrupted. With --json every outcome is one JSON object on stdout whose "
    '"status" says which: ok, infeasible, not_verified, failed, partial, bad_input, '
    "internal_error or interrupted")


def exit_code(status: Status | str) -> int:
    """The command line's exit code for a result's ``status``, or for one of the outcomes without
    a result (``BAD_INPUT``, ``INTERNAL_ERROR``, ``INTERRUPTED``)."""
    key = status if status in (BAD_INPUT, INTERNAL_ERROR, INTERRUPTED) else Status(status)
    return _EXIT[key]


def status_of(success: bool, failure: Status = Status.FAILED) -> Status:
    """``Status.OK`` when ``success``, else ``failure``: for results whose only way to fail is one."""
    return Status.OK if success else failure


@dataclass(eq=False)
class Outcome:
    """The base of every result type (as scipy's ``OptimizeResult`` is of its solvers'): the
    ``status``, ``message`` and ``warnings`` every result carries, ``success``, the common part of
    ``to_dict`` and ``to_pandas``, declared here once.

    The three fields are keyword-only, so a result dataclass keeps its own fields positional in
    front of them (``Trajectory(model, spin_rate, ...)``) and gives these by name. A result's
    ``to_dict`` starts from ``super().to_dict()`` (``status`` as its string, ``success``,
    ``message``, ``warnings``) and adds its own keys; a result that is a table of numbers overrides
    ``to_pandas``, one that is not says what it has instead in ``NOT_A_TABLE``.
    """

    status: Status = field(default=Status.OK, kw_only=True)
    message: str = field(default="ok", kw_only=True)
    warnings: list[str] = field(default_factory=list, kw_only=True)

    # what ``to_pandas`` names instead when the result is not a table (a subclass says its own)
    NOT_A_TABLE: ClassVar[str] = "to_dict() gives its numbers as plain data"

    @property
    def success(self) -> bool:
        """Whether the result is the answer asked for (``status`` is ``Status.OK``)."""
        return Status(self.status) is Status.OK

    def to_dict(self) -> dict:
        """The part of the plain data for JSON every result shares: ``status`` (its string),
        ``success``, ``message`` and ``warnings``; a result adds its own keys to it."""
        return {"status": str(self.status), "success": self.success, "message": self.message,
                "warnings": list(self.warnings)}

    def to_pandas(self):
        """The result's numbers as a ``pandas.DataFrame`` (one row a sample, a time or a spin rate,
        ``df.attrs["units"]`` the columns' units); refused, naming what it has instead, by a
        result that is not a table."""
        raise SpinoptError(f"{type(self).__name__} is not a table, so it has no to_pandas(): "
                           f"{self.NOT_A_TABLE}", argument="to_pandas")

    def failure_note(self) -> str:
        """``"; FAILED: why"`` for a repr's tail when the result is not ok, else ``""``."""
        return "" if self.success else f"; {str(self.status).upper()}: {self.message}"
