"""Hostile or careless files and paths: what a file that is not what it claims, a path that cannot
be written, or text that would drive the terminal does to spinopt. Each test is a reproducer of a
defect, held to the command line's contract (exit 2, no traceback, a message naming the file, key
or option, the value and the fix).

Oracles: the documented rules (problems/README.md's thrust.file rules, the export directory rule,
CasADi's function-name rule, matplotlib's formats) and, for what must not leak or reach the
terminal, the bytes of the output itself (no line of a secret file, no ESC or BEL byte).
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from spinopt.cli import main
from spinopt.errors import ProblemError, SpinoptError
from spinopt.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent
SCOUT_TEXT = (ROOT / "problems" / "scout_like.yaml").read_text()
SECRET = "root:$6$TOPSECRETHASH:19000:0:99999:7:::"


def cli(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "spinopt.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def refused(proc: subprocess.CompletedProcess) -> str:
    """The CLI's refusal contract: exit 2, one message, no traceback; the message."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-800:])
    assert "Traceback" not in proc.stderr, proc.stderr[-800:]
    assert "spinopt: error: " in proc.stderr
    return proc.stderr


def motor_problem(tmp_path, motor: str) -> Path:
    """The Scout-like stage with ``thrust: {file: <motor>}`` (the burn time from the curve)."""
    path = tmp_path / "stage.yaml"
    path.write_text(SCOUT_TEXT.replace("  burn_time: 30 s", "  # burn_time from the curve")
                    .replace("thrust: 17.3 kN", f"thrust: {{file: {json.dumps(motor)}}}"))
    return path


# ------------------------------------------------------------------------------------------
# thrust.file naming a file that is not a motor file


@pytest.mark.parametrize("content", [
    f"{SECRET}\ndaemon:*:19000:0:99999:7:::\nbin:SECONDSECRET:19000\n",  # /etc/shadow-like
    "555b9717a000-555b9717b000 r--p 00000000 fe:00 26723   /usr/bin/TOPSECRET\n",  # /proc/self/maps
    "password = TOPSECRET\n0 1\n",
    "; a comment line first\nTOPSECRET 1 2 3 4 5\n",
])
def test_a_file_that_is_not_a_motor_file_is_refused_without_quoting_it(tmp_path, content):
    """Reproducer: thrust: {file: /etc/shadow} was refused with the file's first line (and later
    lines) in the message. Oracle: the rule (problems/README.md): a file whose first non-comment
    line is not a RASP header in outline is "not a RASP .eng motor file", named with its path and
    size and what was expected; no text of it appears in the message."""
    secret = tmp_path / "secret"
    secret.write_text(content)
    path = motor_problem(tmp_path, str(secret))
    with pytest.raises(ProblemError) as exc:
        load_problem(path)
    message = str(exc.value)
    assert message.startswith(f"{path}: vehicle.thrust.file: motor file {secret}: not a RASP .eng "
                              f"motor file ({len(content.encode())} bytes)")
    assert "a motor file starts with the header name diameter length" in message
    assert "TOPSECRET" not in message and "SECONDSECRET" not in message
    for line in content.splitlines():
        assert line.strip(" ;") not in message
    err = refused(cli("simulate", path, "--model", "linear"))
    assert "TOPSECRET" not in err and "not a RASP .eng motor file" in err


def test_relative_paths_out_of_the_problem_folder_are_refused_the_same_way(tmp_path):
    """Reproducer: ../../../etc/passwd quoted the passwd file's first line. Oracle: the same rule,
    on a path that climbs out of the problem's folder (a planted file stands in for passwd)."""
    (tmp_path / "etc").mkdir()
    (tmp_path / "etc" / "passwd").write_text("root:x:0:0:TOPSECRET:/root:/bin/bash\n")
    deep = tmp_path / "a" / "b" / "c"
    deep.mkdir(parents=True)
    path = motor_problem(deep, "../../../etc/passwd")
    err = refused(cli("simulate", path, "--model", "linear"))
    assert "TOPSECRET" not in err and "root:x" not in err
    assert "../../../etc/passwd: not a RASP .eng motor file (37 bytes)" in err


def test_a_motor_file_with_a_bad_row_quotes_only_the_offending_token(tmp_path):
    """Oracle: the rule: in a file that is a motor file, a message quotes at most the token at
    fault, not the rest of its line."""
    (tmp_path / "m.eng").write_text("X 100 500 P 1.2 2.0 t\n0 100\n1 TOKEN ; TOPSECRET after it\n2 0\n"
                                    "3 4 TOPSECRET\n")
    with pytest.raises(ProblemError, match=r'line 3: "TOKEN" is not a plain number; a row is two') as exc:
        load_problem(motor_problem(tmp_path, "m.eng"))
    assert "TOPSECRET" not in str(exc.value)
    (tmp_path / "m.eng").write_text("X 100 500 P 1.2 2.0 t\n0 100\n1 2 TOPSECRET\n")
    with pytest.raises(ProblemError, match=r"line 3: has 3 fields; a row is two plain numbers") as exc:
        load_problem(motor_problem(tmp_path, "m.eng"))
    assert "TOPSECRET" not in str(exc.value)


# ------------------------------------------------------------------------------------------
# terminal escapes in text from files

ESCAPES = '"\\e[31mRED\\e]0;title\\a"'  # YAML double-quoted: ESC [31m, ESC ]0;title BEL


def escape_problem(tmp_path) -> Path:
    """The Monte Carlo example with escape sequences in its name, source, description and a note,
    and a motor-free stage, so every printer has file text to print."""
    text = (ROOT / "problems" / "scout_monte_carlo.yaml").read_text()
    text = re.sub(r"(?m)^name: .*$", lambda _: f"name: {ESCAPES}", text)
    text = re.sub(r"(?m)^source: .*$", lambda _: 'source: "\\e[32mSOURCE\\a"', text)
    path = tmp_path / "escapes.yaml"
    path.write_text(text)
    return path


def assert_no_control_bytes(*texts):
    for text in texts:
        assert "\x1b" not in text and "\x07" not in text, text[:300]


@pytest.mark.parametrize("args", [
    ["simulate", "--model", "linear"],
    ["simulate", "--model", "linear", "--json"],
    ["sweep", "--model", "linear", "--spin-range", "100 rpm", "140 rpm", "--points", "3"],
    ["montecarlo", "--model", "linear", "--samples", "2000", "--no-sensitivity"],
])
def test_escape_sequences_from_a_file_never_reach_the_terminal(tmp_path, args, capsys):
    """Reproducer: name: "\\e[31mRED\\e]0;title\\a" was printed raw (recolouring the terminal
    and retitling its window). Oracle: the bytes written: no ESC or BEL on stdout or stderr, and
    the name shown escaped."""
    path = escape_problem(tmp_path)
    code = main([args[0], str(path), *args[1:]])
    out, err = capsys.readouterr()
    assert code in (0, 1), err
    assert_no_control_bytes(out, err)
    if "--json" not in args:
        assert "\\x1b[31mRED\\x1b]0;title\\x07" in out


def test_escape_sequences_in_keys_values_and_warnings_are_escaped(tmp_path, capsys):
    """Oracle: the bytes written, for an error quoting an unknown key and for a warning quoting a
    value (both came from the file)."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(SCOUT_TEXT + '"\\e[31mkey\\a": 1\n')
    assert main(["simulate", str(bad), "--model", "linear"]) == 2
    out, err = capsys.readouterr()
    assert_no_control_bytes(out, err)
    assert 'unknown key "\\x1b[31mkey\\x07"' in err
    warn = tmp_path / "warn.yaml"  # a warning that quotes the problem's path, itself with an escape
    odd = tmp_path / "odd\x1b[31m"
    odd.mkdir()
    (odd / "p.yaml").write_text(SCOUT_TEXT.replace("nozzle_distance: 0.9 m", "nozzle_distance: 20 m"))
    warn = odd / "p.yaml"
    assert main(["simulate", str(warn), "--model", "linear"]) == 0
    out, err = capsys.readouterr()
    assert_no_control_bytes(out, err)
    assert "warning: " in err and "odd\\x1b[31m" in err


def test_printable_escapes_every_control_and_format_character():
    """Oracle: Python's unicode_escape of each character str.isprintable refuses (C0, DEL, C1, the
    bidirectional overrides, line separators); printable text is untouched."""
    from spinopt.text import printable

    assert printable("Scout-like stage, 0.5 deg (X-248) éß") == "Scout-like stage, 0.5 deg (X-248) éß"
    for c in ["\x1b", "\x07", "\r", "\b", "\x7f", "\x9b", "\u202e", "\u2028", "\n", "\t", "\x00"]:
        shown = printable(f"a{c}b")
        assert c not in shown and shown == "a" + c.encode("unicode_escape").decode("ascii") + "b"
    assert printable("one\ntwo\x1b", newlines=True) == "one\ntwo\\x1b"


# ------------------------------------------------------------------------------------------
# export: the directory and the prefix

SCOUT = ROOT / "problems" / "scout_like.yaml"


@pytest.mark.parametrize("existing", ["README.md", "manifest.json", "notes.txt"])
def test_export_refuses_a_directory_that_is_not_an_earlier_export(tmp_path, existing):
    """Reproducer: export --out DIR over a DIR holding a README.md or manifest.json overwrote them
    silently. Oracle: the rule (a non-empty directory that is not an earlier export, recognised by
    its manifest, is refused unless --force) and the bytes of the user's file, unchanged."""
    out = tmp_path / "mine"
    out.mkdir()
    keep = out / existing
    keep.write_text('{"my": "own notes"}\n')
    err = refused(cli("export", SCOUT, "--out", out, "--functions", "rhs"))
    assert f"--out: the output directory holds 1 entry ({existing}) and is not an earlier output" in err
    assert "pass --force" in err
    assert keep.read_text() == '{"my": "own notes"}\n'
    proc = cli("export", SCOUT, "--out", out, "--functions", "rhs", "--force")
    assert proc.returncode == 0, proc.stderr
    assert (out / "spinopt_rhs.c").is_file()


def test_export_writes_over_an_earlier_export_and_the_api_takes_force(tmp_path):
    """Oracle: the rule's other side: an earlier export (its manifest) is written over without
    force, in the CLI and the API; the API refuses a foreign directory unless force=True."""
    from spinopt.codegen import export

    out = tmp_path / "exp"
    assert main(["export", str(SCOUT), "--out", str(out), "--functions", "rhs", "--json"]) == 0
    assert main(["export", str(SCOUT), "--out", str(out), "--functions", "rhs", "--json"]) == 0
    other = tmp_path / "other"
    other.mkdir()
    (other / "README.md").write_text("mine\n")
    with pytest.raises(SpinoptError, match="is not an earlier output of this command.*force=True") as exc:
        export(SCOUT, other, functions="rhs")
    assert exc.value.argument == "out_dir"
    assert export(SCOUT, other, functions="rhs", force=True).success


@pytest.mark.parametrize("prefix, shown", [("__", "'__'"), ("a  b", "'a  b' (as a C identifier 'a__b')"),
                                           ("_x", "'_x'"), ("x__", "'x__'")])
def test_an_export_prefix_casadi_refuses_is_refused_at_the_boundary(tmp_path, prefix, shown):
    """Reproducer: export --prefix __ (or 'a  b', _x) ended in CasADi's "Function name is not
    valid" traceback. Oracle: CasADi's own rule, ca.Function.check_name, on every name export
    builds; the message gives the rule and a valid example."""
    import casadi as ca

    from spinopt.codegen.writer import EXPORTED_NAMES

    assert not all(ca.Function.check_name(prefix.replace(" ", "_") + n) for n in EXPORTED_NAMES)
    err = refused(cli("export", SCOUT, "--out", tmp_path / "e", "--prefix", prefix))
    assert f"--prefix: {shown} gives function names such as" in err
    assert "starts with a letter, followed by letters, digits or single underscores" in err
    assert "give a prefix such as 'spinopt_'" in err
    assert not (tmp_path / "e").exists() or not any((tmp_path / "e").iterdir())


def test_valid_prefixes_pass_casadis_rule():
    """Oracle: ca.Function.check_name accepts every name export builds from these prefixes."""
    from spinopt.codegen.writer import check_prefix

    for prefix in ("spinopt_", "stage4_", "x", "A1_b2_", ""):
        assert check_prefix(prefix) == (prefix, [])
    assert check_prefix("my-stage") == ("my_stage", ["prefix 'my-stage' is not a C identifier; using 'my_stage'"])


# ------------------------------------------------------------------------------------------
# output paths checked before the work; the result kept when a plot fails at the end

MC = ROOT / "problems" / "scout_monte_carlo.yaml"


@pytest.mark.parametrize("command", [
    ["simulate", SCOUT, "--model", "linear"],
    ["sweep", SCOUT, "--model", "linear", "--spin-range", "100 rpm", "140 rpm", "--points", "3"],
    ["solve", ROOT / "problems" / "scout_min_spin.yaml", "--no-verify"],
    ["montecarlo", MC, "--model", "linear", "--samples", "1000"],
])
@pytest.mark.parametrize("plot, rule", [
    ("/nonexistent/x.png", "the directory /nonexistent does not exist; create it"),
    ("x.txt", "ends in .txt, which matplotlib cannot write; give a file name ending in one of .png, .pdf"),
    ("x", "has no extension; give a file name ending in one of .png"),
])
def test_a_bad_plot_path_is_refused_before_the_work(tmp_path, command, plot, rule):
    """Reproducer: --plot /nonexistent/x.png or --plot x.txt ended in a traceback after the run
    (for the Monte Carlo, the computed result was lost). Oracle: the rule, checked before any
    work: nothing is printed on stdout, exit 2, the message names --plot, the path and the fix."""
    path = plot if plot.startswith("/") else str(tmp_path / plot)
    proc = cli(*command, "--plot", path)
    err = refused(proc)
    assert f"{path}: --plot: {rule}" in err
    assert proc.stdout == ""


def test_plot_formats_are_ones_matplotlib_writes():
    """Oracle: matplotlib's own list of the file types its canvas writes."""
    from matplotlib.figure import Figure

    from spinopt.options import PLOT_FORMATS

    assert set(PLOT_FORMATS) <= set(Figure().canvas.get_supported_filetypes())


def test_a_csv_path_in_a_missing_directory_is_refused_before_the_run(tmp_path, capsys):
    """Oracle: the rule (the directory of --csv exists and is writable), before the run."""
    assert main(["simulate", str(SCOUT), "--model", "linear", "--csv", str(tmp_path / "no" / "t.csv")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and f"{tmp_path / 'no'} does not exist" in err and "--csv" in err


def test_a_plot_that_fails_at_the_end_leaves_the_result_printed(tmp_path, capsys, monkeypatch):
    """Reproducer: a Monte Carlo whose plot failed lost its computed result. Oracle: the result is
    printed in full (the same JSON as without a plot) in the one JSON object, with the plot's error
    (status bad_input, the result's own status and message kept as result_status and
    result_message), then the error on stderr, exit 2."""
    from spinopt.montecarlo.result import MonteCarloResult

    def broken(self, path=None):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(MonteCarloResult, "plot", broken)
    args = ["montecarlo", str(MC), "--model", "linear", "--samples", "1000", "--json", "--no-sensitivity"]
    assert main(args + ["--plot", str(tmp_path / "mc.png")]) == 2
    out, err = capsys.readouterr()
    assert main(args) == 0
    plain = capsys.readouterr().out
    drop = ("info",)  # timings differ between runs
    failed, whole = json.loads(out), json.loads(plain)
    assert (failed.pop("status"), failed.pop("result_status")) == ("bad_input", whole["status"])
    assert failed.pop("result_message") == whole["message"]
    assert "could not write the plot" in failed.pop("message")
    assert failed.pop("error")["argument"] == "--plot"
    assert {k: v for k, v in failed.items() if k not in drop} == \
        {k: v for k, v in whole.items() if k not in drop and k not in ("status", "message")}
    assert f"{tmp_path / 'mc.png'}: --plot: could not write the plot (No space left on device); the " \
           "result above is complete" in err
    assert "Traceback" not in err


# ------------------------------------------------------------------------------------------
# sizes a user can type: refused at once past the bound, with the numbers and the fix


@pytest.mark.parametrize("args, parts", [
    (["sweep", SCOUT, "--spin-range", "40 rpm", "400 rpm", "--points", "1000000000"],
     ["--points: 1e+09 spin rates are more than the 100,000 a sweep may take (they would take about",
      "take fewer points"]),
    (["sweep", SCOUT, "--spin-range", "40 rpm", "400 rpm", "--points", "10000000", "--model", "linear"],
     ["--points: 1e+07 spin rates are more than the 100,000", "with linear"]),
    (["study", SCOUT, "--out", "OUT", "--points", "1000000000"],
     ["--points: 1e+09 spin rates are more than the 10,000 the study may take", "take the default 57"]),
    (["montecarlo", MC, "--samples", "1000000000000"],  # screened: 100 bytes a sample more
     ["--samples: 1e+12 samples would keep about 360 TB in memory (360 bytes a sample",
      "a run may keep (half this machine's memory), and take about", "on the sixdof model (screened): give at most",
      "see spinopt montecarlo --plan"]),
    (["montecarlo", MC, "--samples", "1000000000000", "--screen", "off"],
     ["--samples: 1e+12 samples would keep about 260 TB in memory (260 bytes a sample", "on the sixdof model: give"]),
    (["montecarlo", MC, "--samples", "1000000000000", "--model", "linear"],
     ["--samples: 1e+12 samples would keep about 260 TB", "on the linear model"]),
    (["montecarlo", MC, "--threads", "1000000"], ["--threads: 1,000,000 threads are more than the 1024"]),
    (["montecarlo", MC, "--scheduler", "local", "--workers", "100000"],
     ["--workers: 100,000 worker processes are more than the 1024"]),
    (["export", SCOUT, "--out", "OUT", "--steps-per-revolution", "1000000000"],
     ["--steps-per-revolution: 1000000000 steps a revolution give the exported burn", "more than the 2e+07"]),
])
def test_counts_past_their_bound_are_refused_at_once(tmp_path, args, parts):
    """Reproducer: sweep --points 1e9 and study --points 1e9 failed with _ArrayMemoryError, 1e7
    points ran on for hours, montecarlo --samples 1e12 ran into MemoryError after 65 s (linear)
    or grew past 3.5 GB (6-DOF). Oracle: the documented bounds (simulation.MAX_SWEEP_POINTS,
    study.MAX_STUDY_POINTS, montecarlo.cost): refused before any work, exit 2, with what was
    asked, the bound, the cost and the fix."""
    err = refused(cli(*[tmp_path / "out" if a == "OUT" else a for a in args]))
    for part in parts:
        assert part in err, (part, err)


def test_the_python_api_refuses_the_same_counts(scout, tmp_path):
    """Oracle: the same bounds in the API, each naming its argument (or the file's key)."""
    import numpy as np

    from spinopt.design import solve
    from spinopt.montecarlo import monte_carlo
    from spinopt.simulation import sweep

    mc = load_problem(MC)
    with pytest.raises(SpinoptError, match=r"1e\+12 samples would keep about 360 TB") as exc:
        monte_carlo(mc, samples=10 ** 12)
    assert exc.value.argument == "samples"
    big = tmp_path / "big.yaml"
    big.write_text(MC.read_text().replace("samples: 10000", "samples: 1000000000000"))
    with pytest.raises(SpinoptError, match=rf"^{re.escape(str(big))}: monte_carlo\.samples: 1e\+12 samples"):
        monte_carlo(load_problem(big))
    with pytest.raises(SpinoptError, match=r"sensitivity_rows: a Saltelli design of 7\.56e\+11 runs needs"):
        monte_carlo(mc, sensitivity_rows=2 ** 36)  # 11 groups of 9 dispersed inputs + 2, 200 bytes a run
    with pytest.raises(SpinoptError, match=r"spin_rates: 200,001 spin rates are more than the 100,000"):
        sweep(scout, np.linspace(1.0, 40.0, 200_001), models=["linear"])
    design = load_problem(ROOT / "problems" / "scout_min_spin.yaml")
    with pytest.raises(SpinoptError, match=r"max_corrections: must be at most 100 correction rounds"):
        solve(design, max_corrections=10 ** 6)
    with pytest.raises(SpinoptError, match=r"scan_points: must be at most 4000 spins"):
        solve(design, scan_points=10 ** 9)
    prob = tmp_path / "prob.yaml"
    prob.write_text((ROOT / "problems" / "scout_probabilistic.yaml").read_text()
                    .replace("samples: 4000", "samples: 1000000000000"))
    with pytest.raises(SpinoptError, match=r"monte_carlo\.samples: 1e\+12 samples would keep"):
        solve(load_problem(prob))


def test_the_bounds_leave_real_runs_alone(monkeypatch):
    """Oracle: the rule's arithmetic (montecarlo.cost): 1e7 linear samples keep 2.6 GB, inside the
    4 GB bound of a machine with 8 GB; 1e8 (26 GB) are refused there, and so is a 6-DOF chunk of
    1e6 samples (13 GB of work memory), named as the chunk size."""
    from spinopt.montecarlo import cost

    monkeypatch.setattr(cost, "memory_bound", lambda: 4e9)
    names = {k: (None, k) for k in ("samples", "chunk_size", "threads", "workers")}
    common = dict(threads=2, workers=None, local_cluster=False, sensitivity_runs=0, linear_samples=0,
                  names=names)
    seconds = cost.check_run_size(model="linear", samples=10 ** 7, chunk_size=100_000, **common)
    assert seconds == pytest.approx(10 ** 7 * 3e-6)  # the linear surrogate runs in one thread
    with pytest.raises(SpinoptError, match=r"1e\+08 samples would keep about 26 GB") as exc:
        cost.check_run_size(model="linear", samples=10 ** 8, chunk_size=100_000, **common)
    assert exc.value.argument == "samples"
    with pytest.raises(SpinoptError, match=r"a chunk of 1,000,000 sixdof samples needs about 13 GB") as exc:
        cost.check_run_size(model="sixdof", samples=10 ** 6, chunk_size=10 ** 6, **common)
    assert exc.value.argument == "chunk_size"


# ------------------------------------------------------------------------------------------
# inputs that cost minutes: refused before any work unless allowed; a search range is a bound


@pytest.mark.parametrize("old, new, parts", [
    ("burn_time: 30 s", "burn_time: 300000 s", ["2559000 s, is outside the 50-1000 s any rocket can deliver"]),
    ("thrust: 17.3 kN", "thrust: 17.3e6 kN", ["2.559e+08 s, is outside the 50-1000 s"]),
])
def test_a_physically_impossible_stage_is_refused_before_any_work(tmp_path, old, new, parts):
    """Reproducer: a 300000 s burn (a units slip for 30 s) and a 17.3e6 kN thrust ran for more
    than a minute, warning of a 2.6 million s specific impulse and 1.8e7 g. Oracle: Isp = total
    impulse / (g0 (m0 - m1)) by hand (10^4 and 10^6 times the example's 255.9 s) against the
    documented physical line, 50-1000 s; the message names the key, the value, the line and the
    fix, and the CLI exits 2 without running."""
    path = tmp_path / "slip.yaml"
    path.write_text(SCOUT_TEXT.replace(old, new))
    err = refused(cli("simulate", path))
    assert f"{path}: vehicle.thrust: the specific impulse implied by thrust, burn time and mass" in err
    for part in parts:
        assert part in err
    assert "check the units of thrust, burn_time and mass" in err and "--allow-implausible" in err
    allowed = load_problem(path, allow_implausible=True)
    assert any("outside the 50-1000 s" in w and "allow_implausible" in w for w in allowed.warnings)


def test_an_allowed_long_burn_says_its_estimate_and_shows_progress(tmp_path, capsys, monkeypatch):
    """Oracle: the rule 'anything estimated to take more than a few seconds prints its estimate and
    shows progress', here with the threshold and the interval at zero (a 3000 s burn: 144,000
    recorded steps of dp5_nonrolling, 24 a revolution at 2 revolutions a second)."""
    from spinopt import progress

    monkeypatch.setattr(progress, "ESTIMATE_SECONDS", 0.0)
    monkeypatch.setattr(progress, "LINE_INTERVAL", 0.0)
    path = tmp_path / "long.yaml"
    path.write_text(SCOUT_TEXT.replace("burn_time: 30 s", "burn_time: 3000 s"))
    assert main(["simulate", str(path)]) == 2
    assert main(["simulate", str(path), "--allow-implausible"]) == 0
    out, err = capsys.readouterr()
    assert "simulate: about" in err and "expected (1.44e+05 steps of dp5_nonrolling over 3000 s of burn)" in err
    assert re.search(r"simulate: 100 % \(144000 of 144000\)", err)
    assert "warning: " in err and "allow_implausible" in err


def test_a_budget_range_past_the_physical_inertia_searches_its_physical_part(tmp_path, capsys):
    """Reproducer: find: budget with a principal-axis range up to 5 deg on the Scout-like stage was
    refused (5 deg is past the 4.65 deg where its inertia tensor stops being physical), though the
    answer is far inside. Oracle: an invariant: a bound the answer does not reach does not change
    it, so the answer is the one with the range up to 0.5 deg; the warning names the key, the range
    given and the part searched."""
    text = (ROOT / "problems" / "scout_budget.yaml").read_text()
    old = "principal_axis_misalignment: {min: 0.01 deg, max: 0.5 deg, weight: 1}"
    wide = tmp_path / "wide.yaml"
    wide.write_text(text.replace(old, "principal_axis_misalignment: {min: 0.01 deg, max: 5 deg, weight: 1}"))
    assert main(["solve", str(wide), "--json"]) == 0
    out, err = capsys.readouterr()
    assert f"{wide}: design.budget.principal_axis_misalignment.max: the search range 0.01 deg to 5 deg " \
           "reaches past 4.65 deg, where this vehicle's inertia tensor stops being physical; the design " \
           "searches its physical part, 0.01 deg to 4.65 deg" in err
    assert main(["solve", str(ROOT / "problems" / "scout_budget.yaml"), "--json"]) == 0
    narrow = json.loads(capsys.readouterr().out)
    got = json.loads(out)
    assert got["budget_si"] == pytest.approx(narrow["budget_si"], rel=1e-6)
