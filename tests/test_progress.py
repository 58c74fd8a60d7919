"""The one progress display (spinopt.progress) and the time format (spinopt.text).

Oracles: the documented behaviour, driven by a fake clock (no sleeps): on a terminal a bar redrawn
in place with the elapsed time and the time left, otherwise a plain line every interval and a
closing line only after one; the estimate is said only when long; a two-argument callable keeps
working. The commands' progress on a non-terminal stderr, with the interval at zero, through
``cli.main``. Times in units that read, checked against the arithmetic by hand.
"""

import io
import re
from pathlib import Path

import pytest

from spinopt import progress as progress_module
from spinopt.cli import main
from spinopt.progress import Progress, adapt, estimate, phased
from spinopt.text import format_bytes, format_duration

ROOT = Path(__file__).resolve().parent.parent


class Clock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


class Stream(io.StringIO):
    def __init__(self, tty: bool):
        super().__init__()
        self.tty = tty

    def isatty(self):
        return self.tty


def test_plain_lines_every_interval_with_elapsed_and_time_left():
    """Oracle: at a constant rate (10 a second), 40 of 100 done after 4 s leaves 6 s; a line only
    once the interval (3 s) has passed since the last, and a closing line with the total time."""
    clock, out = Clock(), Stream(tty=False)
    p = Progress("sweep", stream=out, interval=3.0, clock=clock)
    for done in range(0, 101, 10):
        p(done, 100)
        clock.now += 1.0
    p.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == "sweep: 30 % (30 of 100), 3.0 s elapsed, about 7.0 s left"
    assert lines[1] == "sweep: 60 % (60 of 100), 6.0 s elapsed, about 4.0 s left"
    assert lines[2] == "sweep: 90 % (90 of 100), 9.0 s elapsed, about 1.0 s left"
    assert lines[3] == "sweep: done in 11.0 s"
    assert len(lines) == 4


def test_a_short_run_writes_nothing_when_not_a_terminal():
    """Oracle: the rule 'quiet when stderr is not a terminal and the run is short'."""
    clock, out = Clock(), Stream(tty=False)
    with Progress("simulate", stream=out, clock=clock) as p:
        for done in range(11):
            p(done, 10)
            clock.now += 0.5
    assert out.getvalue() == ""


def test_the_terminal_bar_is_redrawn_in_place_and_ended_with_a_newline():
    """Oracle: the bar's form (carriage return, 30 cells, percent, count, elapsed, left) after the
    first half second; nothing before it; one newline when done."""
    clock, out = Clock(), Stream(tty=True)
    p = Progress("montecarlo", stream=out, clock=clock)
    p(0, 8)
    assert out.getvalue() == ""  # within TTY_DELAY
    clock.now += 2.0
    p(2, 8)
    text = out.getvalue()
    assert text.startswith("\rmontecarlo [" + "#" * 7 + "." * 23 + "]  25 % 2/8, 2.0 s, about 6.0 s left")
    assert "\n" not in text
    clock.now += 6.0
    p(8, 8)
    assert out.getvalue().endswith("100 % 8/8, 8.0 s\x1b[K\n")
    p.close()
    assert out.getvalue().count("\n") == 1


def test_phases_start_their_own_bar_and_their_own_clock():
    """Oracle: a new phase ends the bar of the last one, names itself, and measures its own time."""
    clock, out = Clock(), Stream(tty=False)
    p = Progress("montecarlo", stream=out, interval=0.0, clock=clock)
    clock.now += 4.0
    p(10, 10)
    clock.now += 1.0
    p(1, 4, "sensitivity")
    assert out.getvalue().splitlines()[-1] == ("montecarlo, sensitivity: 25 % (1 of 4), 1.0 s elapsed, "
                                               "about 3.0 s left")


def test_estimates_are_said_only_when_long_and_reach_progress_objects_only():
    """Oracle: the rule (at least ESTIMATE_SECONDS); a plain callable has no estimate and is
    skipped; phased() passes both the phase and the estimate on."""
    out = Stream(tty=False)
    p = Progress("simulate", stream=out)
    estimate(p, 1.0, "a short burn")
    assert out.getvalue() == ""
    estimate(p, 125.0, "1.44e+07 steps")
    assert out.getvalue() == "simulate: about 2 min 5 s expected (1.44e+07 steps); progress follows\n"
    seen = []
    estimate(lambda done, total: seen.append((done, total)), 500.0, "ignored")
    inner = phased(p, "6-DOF check 1")
    inner(3, 4)
    estimate(inner, 60.0, "4000 samples")
    assert "simulate: about 1 min 0 s expected (6-DOF check 1: 4000 samples)" in out.getvalue()
    assert seen == []


def test_a_two_argument_callable_keeps_working():
    """Oracle: the documented convention progress(done, total), unchanged for existing callers."""
    calls = []
    two = adapt(lambda done, total: calls.append((done, total)))
    two(1, 2, "phase")
    three = adapt(lambda done, total, phase=None: calls.append((done, total, phase)))
    three(3, 4, "p")
    assert calls == [(1, 2), (3, 4, "p")]
    assert adapt(None) is None


@pytest.mark.parametrize("seconds, text", [
    (0.0, "0 s"), (1.4e-4, "0.14 ms"), (0.0091, "9.1 ms"), (0.14, "140 ms"), (9.01, "9.0 s"),
    (59.94, "59.9 s"), (59.96, "1 min 0 s"), (125.0, "2 min 5 s"), (3 * 3600 + 12 * 60 + 20, "3 h 12 min"),
    (5 * 86400 + 3 * 3600, "5 d 3 h"), (2 * 365.25 * 86400, "2 years"), (float("inf"), "unknown"),
])
def test_durations_read(seconds, text):
    """Oracle: the arithmetic by hand (2 min 5 s is 125 s; 9.01e+03 ms is never written)."""
    assert format_duration(seconds) == text


def test_sizes_read():
    """Oracle: decimal prefixes by hand."""
    assert [format_bytes(b) for b in (950, 2.6e9, 2.6e14)] == ["950 B", "2.6 GB", "260 TB"]


# ------------------------------------------------------------------------------------------
# the commands, on a stderr that is not a terminal (capsys), with the interval at zero


@pytest.fixture
def every_call(monkeypatch):
    """Every progress call writes its line (the interval at 0 s)."""
    monkeypatch.setattr(progress_module, "LINE_INTERVAL", 0.0)
    monkeypatch.setattr(progress_module, "ESTIMATE_SECONDS", 0.0)


@pytest.mark.parametrize("args, label", [
    (["montecarlo", ROOT / "problems" / "scout_monte_carlo.yaml", "--model", "linear", "--samples", "3000",
      "--chunk-size", "1000"], "montecarlo"),
    (["sweep", ROOT / "problems" / "scout_like.yaml", "--model", "linear,r110", "--spin-range", "100 rpm",
      "140 rpm", "--points", "4", "--json"], "sweep"),
    (["solve", ROOT / "problems" / "scout_min_spin.yaml", "--no-verify"], "solve"),
    (["simulate", ROOT / "problems" / "scout_like.yaml"], "simulate"),
    (["export", ROOT / "problems" / "scout_like.yaml", "--functions", "rhs,sigma", "--json"], "export"),
])
def test_commands_write_progress_lines_to_stderr_when_it_is_not_a_terminal(args, label, every_call, capsys,
                                                                             tmp_path):
    """Oracle: the display's rule on a non-terminal stderr: plain lines naming the command, the
    percentage and the count, and a closing line; stdout keeps only the result (with --json, one
    JSON object)."""
    if args[0] == "export":
        args = args + ["--out", tmp_path / "exported"]
    assert main([str(a) for a in args]) == 0
    out, err = capsys.readouterr()
    lines = [x for x in err.splitlines() if x.startswith(label)]
    assert any(re.fullmatch(rf"{label}(, [^:]+)?: \d+ % \(\d+ of \d+\), .* elapsed.*", x) for x in lines), err
    assert lines[-1].startswith(f"{label}: done in ")
    assert label not in out.split("\n")[0] or args[0] == "sweep"
    if "--json" in args:
        import json
        json.loads(out)


def test_the_monte_carlo_reports_its_sensitivity_phase(every_call, capsys):
    """Oracle: the Sobol' phase of a 6-DOF Monte Carlo is reported under its own label."""
    assert main(["montecarlo", str(ROOT / "problems" / "scout_monte_carlo.yaml"), "--samples", "200"]) in (0, 1)
    err = capsys.readouterr().err
    assert re.search(r"montecarlo, sensitivity: \d+ % \(\d+ of \d+\)", err), err
    assert "montecarlo: about" in err and "expected (200 samples on the sixdof model, screened)" in err


def test_the_probabilistic_design_reports_its_monte_carlo_checks(every_call, capsys, tmp_path):
    """Oracle: the display's rule: each 6-DOF Monte Carlo check of a probabilistic design is a
    phase of solve's progress, counted in samples (4000, the file's monte_carlo.samples). The
    example at a coarse design.precision (20 %), so that its samples do not grow: the display is
    what is tested here, the precision in tests/test_montecarlo_design.py."""
    text = (ROOT / "problems" / "scout_probabilistic.yaml").read_text()
    f = tmp_path / "coarse.yaml"
    f.write_text(text.replace("  confidence: 90 %", "  precision: 20 %\n  confidence: 90 %", 1))
    assert main(["solve", str(f)]) == 0
    err = capsys.readouterr().err
    assert re.search(r"solve, 6-DOF Monte Carlo check 1: 100 % \(4000 of 4000\)", err), err
