"""Exceptions a user can cause. Bad input is an exception; a numerical failure is a result.

And Ctrl-C: ``Interrupted`` says what a stopped run kept; ``DeferredInterrupt`` holds a Ctrl-C back
until a step that must be whole (a file written, a cluster closed) is done.
"""

from __future__ import annotations

import signal
import threading


class SpinoptError(ValueError):
    """A user error: bad problem file, bad option or bad command-line value.

    The message names the file, the key path, the rule, the value with its unit and the fix; the
    command line prints it without a traceback and exits 2. ``path`` names a file or directory at
    fault and ``argument`` the Python argument (``"spin_rate"``, ``"out_dir"``, ...), so the command
    line can name its own flag instead (``detail`` is the message without those prefixes).
    """

    def __init__(self, message: str, *, path: str | None = None, argument: str | None = None):
        self.path = None if path is None else str(path)
        self.argument = argument
        self.detail = message
        super().__init__(": ".join(p for p in (self.path, argument, message) if p))


class ProblemError(SpinoptError):
    """A problem file that cannot be used as written."""

    def __init__(self, message: str, *, path: str | None = None, key: str | None = None):
        self.key = key
        super().__init__(message, path=path, argument=key)


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during a long run, once the run has stopped cleanly (its outstanding work cancelled,
    any cluster it started closed). A ``KeyboardInterrupt``, so code that does not know it still
    stops; ``kept`` says what was finished and kept and how to continue (one sentence), and the
    command line prints it and exits 130 (``status.EXIT_INTERRUPTED``).
    """

    def __init__(self, kept: str):
        self.kept = kept
        super().__init__(kept)


class DeferredInterrupt:
    """Inside ``with DeferredInterrupt() as interrupt``, in the main thread, SIGINT only sets a flag;
    ``interrupt.check()`` raises the KeyboardInterrupt at a point of the caller's choosing, and
    leaving the block raises it if it is still pending. A chunk or a figure is then written whole,
    a Ctrl-C never lands inside a call into Dask (whose cleanup of an interrupted call logs
    tracebacks), and a second Ctrl-C cannot cut a cluster's shutdown short. Outside the main
    thread, or where SIGINT is ignored, it changes nothing."""

    def __init__(self):
        self.hit = False
        self._previous = None

    def __enter__(self) -> "DeferredInterrupt":
        if threading.current_thread() is threading.main_thread():
            previous = signal.getsignal(signal.SIGINT)
            if previous is signal.default_int_handler:
                signal.signal(signal.SIGINT, self._handler)
                self._previous = previous
        return self

    def _handler(self, signum, frame) -> None:
        self.hit = True

    def check(self) -> None:
        if self.hit:
            raise KeyboardInterrupt

    def __exit__(self, *exc) -> bool:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        self.check()  # a Ctrl-C held back to here still stops the command
        return False


def interrupt_behind(exc: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt behind ``exc``, if any: Ctrl-C during a call into CasADi's C++ comes
    back as "SystemError: <built-in function ...> returned a result with an exception set", the
    interrupt as its cause. That is the user's Ctrl-C, not a defect."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None
