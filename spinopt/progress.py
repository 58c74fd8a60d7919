"""One progress display for every command that can take more than a few seconds.

The library reports progress and never prints: its long functions take a ``progress`` callable,
called as ``progress(done, total)`` or, where a run has phases, ``progress(done, total, phase)``
(``adapt`` lets a two-argument callable receive both). The command line passes a ``Progress``,
which writes to stderr (so ``--json`` keeps stdout one JSON object):

- on a terminal, a bar redrawn in place: label, phase, bar, percent, count, elapsed time and an
  estimate of the time left; nothing for a command that ends within ``TTY_DELAY``;
- otherwise (a log file, CI), a plain line every ``interval`` seconds (``LINE_INTERVAL``), and a
  closing line only if an earlier one was written, so a short run writes nothing.

``Progress.estimate`` prints what a run is expected to cost before it starts, when that is more
than ``ESTIMATE_SECONDS``. Times are written by ``spinopt.text.format_duration``. Standard library
only: the command line builds one before importing the numerics.
"""

from __future__ import annotations

import inspect
import math
import sys
import time
from typing import Callable

from .text import format_duration

TTY_DELAY = 0.5  # [s] before the first bar: a command done sooner shows none
TTY_REFRESH = 0.1  # [s] between redraws of the bar (a redraw costs a write to the terminal)
LINE_INTERVAL = 10.0  # [s] between plain progress lines when stderr is not a terminal
ESTIMATE_SECONDS = 3.0  # [s] an estimate at least this long is printed before the run
BAR_WIDTH = 30


def adapt(progress: Callable | None) -> Callable | None:
    """``progress`` as a callable of ``(done, total, phase=None)``: a two-argument callable (the
    documented ``progress(done, total)``) gets the first two only."""
    if progress is None:
        return None
    try:
        inspect.signature(progress).bind(0, 0, None)
        return progress
    except TypeError:
        return lambda done, total, phase=None: progress(done, total)
    except ValueError:  # a builtin without a signature: call it as documented
        return lambda done, total, phase=None: progress(done, total)


def phased(progress: Callable | None, phase: str) -> Callable | None:
    """A two-argument ``progress(done, total)`` that reports to ``progress`` under ``phase`` (for a
    callee that knows nothing of phases, such as a Monte Carlo inside a design)."""
    report = adapt(progress)
    if report is None:
        return None
    out = lambda done, total: report(done, total, phase)  # noqa: E731
    out.estimate = lambda seconds, what: estimate(progress, seconds, f"{phase}: {what}")
    return out


def estimate(progress, seconds: float, what: str) -> None:
    """Tell ``progress`` what a run is expected to cost before it starts, if it can hear it (a
    ``Progress`` prints it when it is long; a plain callable has no ``estimate`` and is skipped)."""
    say = getattr(progress, "estimate", None)
    if callable(say):
        say(seconds, what)


class Progress:
    """A progress reporter for one command (module docstring): call it as ``progress(done, total)``
    or ``progress(done, total, phase)``; ``close()`` (or leaving a ``with`` block) ends the bar.

    Parameters
    ----------
    label : str
        The command, e.g. ``"montecarlo"``.
    stream : file, optional
        Where to write (default ``sys.stderr``).
    tty : bool, optional
        Draw a bar (default: whether ``stream`` is a terminal).
    interval : float, optional
        Seconds between plain lines when not a terminal (default ``LINE_INTERVAL``).
    clock : callable
        Returns the time in seconds (``time.monotonic``; tests pass a fake one).
    """

    def __init__(self, label: str, *, stream=None, tty: bool | None = None,
                 interval: float | None = None, clock: Callable[[], float] = time.monotonic):
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        if tty is None:
            try:
                tty = bool(self.stream.isatty())
            except (AttributeError, ValueError):  # a closed or unusual stream
                tty = False
        self.tty = tty
        self.interval = float(LINE_INTERVAL if interval is None else interval)
        self.clock = clock
        self.start = clock()
        self.phase: str | None = None
        self.phase_start = self.start
        self.last = None  # (done, total) of the current phase
        self.last_call = self.start  # when progress was last reported
        self.last_write = self.start  # when the last plain line (or bar) was written
        self.bar_open = False  # a bar is on the current terminal line
        self.lines = 0  # plain lines written

    # -- the callable -------------------------------------------------------------------------

    def __call__(self, done, total, phase: str | None = None) -> None:
        now = self.clock()
        if phase != self.phase:  # it began when the last report (of the phase before) was made
            self._end_bar()
            self.phase, self.phase_start = phase, self.last_call
        self.last, self.last_call = (done, total), now
        if self.tty:
            finished = total and done >= total
            if now - self.start >= TTY_DELAY and (finished or now - self.last_write >= TTY_REFRESH
                                                  or not self.bar_open):
                self._write("\r" + self._text(done, total, now, bar=True) + "\x1b[K", end="")
                self.bar_open, self.last_write = True, now
                if finished:
                    self._end_bar()
        elif now - self.last_write >= self.interval:
            self._write(self._text(done, total, now, bar=False))
            self.lines += 1
            self.last_write = now

    def estimate(self, seconds: float, what: str) -> None:
        """Say before a run what it will cost, when that is at least ``ESTIMATE_SECONDS``:
        ``simulate: about 2 min 5 s expected (14.4 million steps)``."""
        if math.isfinite(seconds) and seconds >= ESTIMATE_SECONDS:
            self._end_bar()
            self._write(f"{self.label}: about {format_duration(seconds)} expected ({what}); "
                        "progress follows")

    def note(self, text: str) -> None:
        """A line of its own among the progress (the bar is ended first)."""
        self._end_bar()
        self._write(f"{self.label}: {text}")

    def close(self) -> None:
        """End the bar; after plain lines, one closing line with the total time."""
        now = self.clock()
        self._end_bar()
        if not self.tty and self.lines:
            self._write(f"{self.label}: done in {format_duration(now - self.start)}")
            self.lines = 0

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- text ---------------------------------------------------------------------------------

    def _text(self, done, total, now: float, bar: bool) -> str:
        head = self.label + (f", {self.phase}" if self.phase else "")
        elapsed = now - self.phase_start
        fraction = min(1.0, done / total) if total else 0.0
        left = ""
        if 0 < done < total and elapsed > 0:
            left = f", about {format_duration(elapsed * (total - done) / done)} left"
        if bar:
            filled = int(BAR_WIDTH * fraction)
            return (f"{head} [{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {100 * fraction:3.0f} % "
                    f"{done}/{total}, {format_duration(elapsed)}{left}")
        return (f"{head}: {100 * fraction:.0f} % ({done} of {total}), "
                f"{format_duration(elapsed)} elapsed{left}")

    def _end_bar(self) -> None:
        if self.bar_open:
            self._write("")
            self.bar_open = False

    def _write(self, text: str, end: str = "\n") -> None:
        try:
            print(text, end=end, file=self.stream, flush=True)
        except (OSError, ValueError):  # stderr gone (a closed pipe): progress is not worth a crash
            pass
