"""Exceptions a user can cause. Bad input is an exception; a numerical failure is a result."""


class SpinoptError(ValueError):
    """A user error: bad problem file, bad option or bad command-line value.

    The message names the file, the key path, the rule, the value with its unit and the fix; the
    command line prints it without a traceback and exits 2.
    """


class ProblemError(SpinoptError):
    """A problem file that cannot be used as written."""

    def __init__(self, message: str, *, path: str | None = None, key: str | None = None):
        self.path = path
        self.key = key
        prefix = ": ".join(p for p in (path, key) if p)
        super().__init__(f"{prefix}: {message}" if prefix else message)
