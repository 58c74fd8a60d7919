"""Exceptions a user can cause. Bad input is an exception; a numerical failure is a result."""

from __future__ import annotations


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
