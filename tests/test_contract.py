"""The result contract and the command line's contract that follows from it.

Every result has a ``status`` (``spinopt.status.Status``), ``to_dict`` carries it, the exit code
follows from it in one place, and ``--json`` prints exactly one JSON object for every outcome,
errors included. The Python API takes probabilities as fractions and physical values with units;
results give their numbers to pandas and draw into the caller's axes.

Oracles: the distinct mechanisms behind each status (a design no spin meets, a surrogate the 6-DOF
contradicts); the same run reached by another path (the file's and the command line's percentages
against the API's fractions, text with units against SI floats, the Parquet files a run wrote
against its own DataFrame), bit for bit; and the stated contracts themselves (one JSON object,
the exit codes, no traceback without --debug).
"""

import json
import math
import subprocess
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

import spinopt
from spinopt.cli import main
from spinopt.design.gains import gain_model
from spinopt.errors import SpinoptError
from spinopt.montecarlo import monte_carlo, plan
from spinopt.montecarlo.sampling import FAILED_REASONS, REASONS, REJECTED_REASONS
from spinopt.status import Status
from spinopt.text import format_percent, json_ready
from spinopt.units import RPM, registry

ROOT = Path(__file__).resolve().parent.parent


def _one_json(text: str) -> dict:
    """Exactly one JSON object in ``text`` (json.loads refuses anything after it)."""
    out = json.loads(text)
    assert isinstance(out, dict)
    return out


# ----------------------------------------------------------------------------------------------
# Statuses


def test_infeasible_and_not_verified_are_distinct_statuses(problems_dir):
    """Oracle: two different mechanisms. scout_infeasible.yaml has a principal-axis misalignment
    whose sigma alone exceeds the tolerance at every spin (R-110: spin cannot cure it), so no spin
    meets it: infeasible. A surrogate whose gains are half the linear model's puts the answer at a
    spin where the 6-DOF gives about twice the tolerance, and with no correction round allowed the
    6-DOF cannot confirm it: not verified. Both are not success and exit 1."""
    infeasible = spinopt.solve(spinopt.load_problem(problems_dir / "scout_infeasible.yaml"))
    assert infeasible.status is Status.INFEASIBLE and not infeasible.success
    assert infeasible.to_dict()["status"] == "infeasible"

    problem = spinopt.load_problem(problems_dir / "scout_min_spin.yaml")
    halved = gain_model(problem).scaled(0.5)
    unverified = spinopt.solve(problem, gains=halved, max_corrections=0, azimuth_search=False)
    assert unverified.status is Status.NOT_VERIFIED and not unverified.success
    assert unverified.sigma["sixdof"] > 1.5 * problem.design.pointing_tolerance
    assert unverified.to_dict()["status"] == "not_verified"
    assert spinopt.status.exit_code(unverified.status) == spinopt.status.exit_code(infeasible.status) == 1


def test_every_result_type_has_a_status_and_success_follows_it(scout, tmp_path):
    """Invariant of the contract: each result type carries a Status, success is status is OK, and
    to_dict (the --json object) carries both."""
    results = [spinopt.simulate(scout, model="linear"),
               spinopt.sweep(scout, [40 * RPM, 400 * RPM], models=["linear"]),
               spinopt.export(scout, tmp_path / "x", functions="rhs")]
    for r in results:
        assert isinstance(r.status, Status) and r.success is (r.status is Status.OK)
        d = r.to_dict()
        assert d["status"] == str(r.status) and d["success"] is r.success
    r = results[0]
    assert not replace(r, status=Status.FAILED).success


def test_a_non_finite_burn_is_failed(scout):
    """Oracle: a trajectory of NaN (a thrust profile scaled by NaN through the model is what a
    broken input gives) is status failed, and the message says it was not finite."""
    from spinopt.vehicle import Profile

    bad = replace(scout.vehicle, thrust=Profile.constant(math.nan))
    t = spinopt.simulate(replace(scout, vehicle=bad), model="linear")
    assert t.status is Status.FAILED and "non-finite" in t.message


# ----------------------------------------------------------------------------------------------
# The command line's contract


@pytest.mark.parametrize("argv, key", [
    (["simulate", "{p}/scout_like.yaml", "--spin-rate", "12 1/s", "--json"], "--spin-rate"),
    (["sweep", "{p}/scout_like.yaml", "--spin-range", "400 rpm", "40 rpm", "--json"], None),
    (["solve", "{p}/scout_like.yaml", "--json"], None),
    (["montecarlo", "{p}/scout_like.yaml", "--json"], None),
    (["simulate", "{p}/no_such_file.yaml", "--json"], None),
    (["simulate", "--json"], None),
    (["simulate", "{p}/scout_like.yaml", "--no-such-flag", "--json"], None),
])
def test_bad_input_with_json_is_one_object_and_exit_2(argv, key, problems_dir, capsys):
    """Reproducer: with --json an error printed nothing on stdout. Oracle: the contract, one JSON
    object on stdout with status bad_input, the message of stderr and the error's parts; exit 2."""
    code = main([a.format(p=problems_dir) for a in argv])
    captured = capsys.readouterr()
    out = _one_json(captured.out)
    assert code == 2
    assert out["status"] == "bad_input" and out["message"] and out["warnings"] == []
    assert out["message"] in captured.err and "Traceback" not in captured.err
    assert "type" in out["error"] and "detail" in out["error"]
    if key is not None:
        assert out["error"]["key"] == key


def test_an_internal_error_is_exit_3_with_the_traceback_only_under_debug(problems_dir, capsys,
                                                                         monkeypatch):
    """Oracle: the contract of --help (EXIT_CODES_HELP): a defect (here a ZeroDivisionError
    planted in simulate) is exit 3 and one line on stderr naming it and --debug; --debug adds the
    traceback; --json is one object with status internal_error."""
    import spinopt.simulation

    def broken(*args, **kwargs):
        return 1 / 0

    monkeypatch.setattr(spinopt.simulation, "simulate", broken)
    path = str(problems_dir / "scout_like.yaml")
    assert main(["simulate", path]) == 3
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error: ZeroDivisionError" in err and "--debug" in err
    assert main(["simulate", path, "--debug"]) == 3
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "in broken" in err
    assert main(["--debug", "simulate", path, "--json"]) == 3
    out = _one_json(capsys.readouterr().out)
    assert out["status"] == "internal_error" and out["error"]["type"] == "ZeroDivisionError"
    assert "Traceback" in out["error"]["traceback"]
    assert "3 an internal error" in spinopt.status.EXIT_CODES_HELP
    for command in ("simulate", "solve", "montecarlo"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        help_text = " ".join(capsys.readouterr().out.split())  # argparse wraps the epilog
        assert "--debug" in help_text and "3 an internal error" in help_text


def test_ctrl_c_with_json_is_one_object_and_exit_130(problems_dir, capsys, monkeypatch):
    """Oracle: the contract for Ctrl-C: exit 130, one line saying what is kept, and with --json
    the one object with status interrupted."""
    import spinopt.simulation

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(spinopt.simulation, "simulate", interrupted)
    assert main(["simulate", str(problems_dir / "scout_like.yaml"), "--json"]) == 130
    captured = capsys.readouterr()
    out = _one_json(captured.out)
    assert out["status"] == "interrupted" and "nothing of this command is kept" in out["message"]
    assert "spinopt: interrupted:" in captured.err


def test_results_with_json_carry_status_message_and_warnings(problems_dir, capsys, tmp_path):
    """Invariant of --json: every command's object has status, message and warnings, and the exit
    code is the status's."""
    p = str(problems_dir / "scout_like.yaml")
    for argv in (["simulate", p, "--model", "linear"], ["sweep", p, "--spin-range", "40 rpm", "400 rpm",
                                                          "--points", "3", "--model", "linear"],
                 ["export", p, "--out", str(tmp_path / "e"), "--functions", "rhs"],
                 ["solve", str(problems_dir / "scout_infeasible.yaml"), "--no-verify"],
                 ["montecarlo", str(problems_dir / "scout_monte_carlo.yaml"), "--plan"]):
        code = main(argv + ["--json"])
        out = _one_json(capsys.readouterr().out)
        assert {"status", "message", "warnings"} <= set(out), argv
        assert code == spinopt.status.exit_code(out["status"]), argv


def test_probabilities_are_shown_with_the_digits_that_make_them_true(problems_dir, capsys):
    """Reproducer: a 99.9999999 % level was shown as the '100th percentile at 100 % confidence'.
    Oracle: the value itself; format_percent never rounds below 100 up to 100 (or above 0 to 0)."""
    assert format_percent(99.9999999) == "99.9999999" and format_percent(99.73) == "99.73"
    assert format_percent(90.0) == "90" and format_percent(1e-9) == "1e-09" and format_percent(100.0) == "100"
    main(["montecarlo", str(problems_dir / "scout_monte_carlo.yaml"), "--plan",
          "--percentile", "99.9999999 %", "--confidence", "99.99999 %"])
    out = capsys.readouterr().out
    assert "99.9999999th percentile" in out and "99.99999 % confidence" in out
    assert "100th" not in out and "100 %" not in out


def test_the_monte_carlo_text_names_the_method_it_ran(problems_dir, capsys):
    """Reproducer: the Monte Carlo's table said "RK4 steps" for the default dp5_nonrolling. Oracle:
    the run's own info.method."""
    main(["montecarlo", str(problems_dir / "scout_monte_carlo.yaml"), "--samples", "40",
          "--no-sensitivity"])
    out = capsys.readouterr().out
    model = next(line for line in out.splitlines() if line.startswith("model"))
    assert "dp5_nonrolling method" in model and "RK4" not in model


def test_scipy_stats_is_imported_only_where_it_is_used():
    """Reproducer: importing the Monte Carlo (every result type, the command line) loaded
    scipy.stats, about a second (3 s of a 10 s run on a loaded machine). Oracle: sys.modules in a
    fresh interpreter."""
    code = ("import sys, spinopt.cli, spinopt.montecarlo, spinopt.design.probabilistic; "
            "print('scipy.stats' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         check=True).stdout
    assert out.strip() == "False"


# ----------------------------------------------------------------------------------------------
# Probabilities: fractions in the Python API, percentages in files and on the command line


def test_probability_as_a_fraction_gives_the_file_s_answer_bit_for_bit(problems_dir, capsys):
    """Oracle: the same run reached three ways: the command line's "95 %" (read as the file reads
    it), the API's probability=0.95, and the deprecated percentile=95 (which warns). Their
    statistics are equal bit for bit; the JSON keeps percent."""
    problem = spinopt.load_problem(problems_dir / "scout_monte_carlo.yaml")
    common = dict(samples=200, seed=3, model="linear", sensitivity=False)
    fraction = monte_carlo(problem, probability=float("95") / 100, **common)
    with pytest.warns(DeprecationWarning, match="probability="):
        percent = monte_carlo(problem, percentile=95.0, **common)
    for r in (fraction, percent):
        assert r.probability == 0.95 and r.statistics.probability == 0.95
        with pytest.warns(DeprecationWarning, match=r"\.probability"):
            assert r.percentile == 95.0
    assert fraction.statistics == percent.statistics and fraction.statistics.percentile_upper_bound
    assert main(["montecarlo", str(problems_dir / "scout_monte_carlo.yaml"), "--samples", "200",
                 "--seed", "3", "--model", "linear", "--no-sensitivity", "--percentile", "95 %",
                 "--json"]) == 0
    out = _one_json(capsys.readouterr().out)
    assert out["percentile"] == out["probability_percent"] == 95.0
    assert out["sigma_deg"]["percentile_upper_bound"] == math.degrees(fraction.statistics.percentile_upper_bound)
    with pytest.raises(SpinoptError, match="not both"):
        monte_carlo(problem, probability=0.99, percentile=99.0, **common)
    with pytest.raises(SpinoptError, match=r"0\.9973 for 99\.73 %"):
        monte_carlo(problem, probability=99.73, **common)


def test_plan_takes_a_fraction():
    """Oracle: Wilks' formula, n = ceil(ln(1 - c) / ln q): 230 samples for 99 % / 90 %, 852 for
    99.73 % / 90 %; the deprecated percentile gives the same plan and warns."""
    assert plan(0.99, 0.9).n == math.ceil(math.log(0.1) / math.log(0.99)) == 230
    assert plan(0.9973, 0.9).n == 852
    with pytest.warns(DeprecationWarning):
        assert plan(percentile=99.0, confidence=0.9).n == 230


def test_the_default_probability_is_the_default_percentile_exactly():
    """Oracle: the file's reading of "99.73 %" (float / 100) and back: the default the API uses
    as a fraction gives the statistics' 99.73 to the last bit, so files without the key keep their
    answers."""
    from spinopt.dispersions import MonteCarloSpec
    from spinopt.options import DEFAULT_PERCENTILE, DEFAULT_PROBABILITY
    from spinopt.text import percent

    assert percent(DEFAULT_PROBABILITY) == DEFAULT_PERCENTILE == percent(MonteCarloSpec().probability)


# ----------------------------------------------------------------------------------------------
# Units at the Python API


def test_physical_values_take_units_at_the_api(scout, problems_dir):
    """Oracle: the quantity grammar of the problem file (parse_quantity) and pint's conversions:
    text, a pint Quantity and SI give the same run bit for bit; an error names the argument and
    the rule."""
    ureg = registry()
    by_si = spinopt.simulate(scout, 150 * RPM, model="linear")
    for given in ("150 rpm", ureg.Quantity(150, "rpm"), ureg.Quantity(2.5, "rev/s")):
        assert spinopt.simulate(scout, given, model="linear").sigma_final == by_si.sigma_final
    swept = spinopt.sweep(scout, ["40 rpm", "150 rpm"], models=["linear"])
    for given in ([40 * RPM, 150 * RPM], ureg.Quantity([40.0, 150.0], "rpm"), ["40 rpm", ureg.Quantity(150, "rpm")]):
        again = spinopt.sweep(scout, given, models=["linear"])
        assert np.array_equal(again.spin_rates, swept.spin_rates)
        assert np.array_equal(again.sigma["linear"], swept.sigma["linear"])
    for bad, match in (("150", "needs a unit"), ("12 1/s", "does not say whether radians"),
                       (ureg.Quantity(3, "m"), "an angular rate")):
        with pytest.raises(SpinoptError, match=match) as exc:
            spinopt.simulate(scout, bad, model="linear")
        assert exc.value.argument == "spin_rate"
    problem = spinopt.load_problem(problems_dir / "scout_monte_carlo.yaml")
    a = monte_carlo(problem, samples=100, model="linear", sensitivity=False, tolerance="0.5 deg",
                    spin_rate="120 rpm")
    b = monte_carlo(problem, samples=100, model="linear", sensitivity=False,
                    tolerance=0.5 * math.pi / 180, spin_rate=120 * RPM)
    assert a.statistics.exceedance == b.statistics.exceedance
    assert scout.with_spin_rate("150 rpm").spin_rate == 150 * RPM


# ----------------------------------------------------------------------------------------------
# Results a scientist can use


def test_to_pandas_gives_the_numbers_with_their_units(scout):
    """Oracle: the result's own arrays, column by column, and HISTORY_UNITS for the units."""
    from spinopt.models.results import HISTORY_UNITS

    t = spinopt.simulate(scout)
    df = t.to_pandas()
    assert np.array_equal(df["sigma"].to_numpy(), t.outputs["sigma"])
    assert np.array_equal(df["position_z"].to_numpy(), t.outputs["position"][2])
    assert df.attrs["units"]["speed"] == HISTORY_UNITS["speed"] == "m/s"
    s = spinopt.sweep(scout, [60 * RPM, 120 * RPM], models=["sixdof", "linear"])
    sf = s.to_pandas()
    assert np.array_equal(sf["sigma_linear"].to_numpy(), s.sigma["linear"])
    assert sf.attrs["units"]["spin_rate"] == "rad/s" and "integration_error_sixdof" in sf
    assert sf.attrs["units"]["gain_thrust_offset"] == "rad/(m)"


def test_monte_carlo_to_pandas_is_what_read_parquet_reads_of_its_store(problems_dir, tmp_path):
    """Reproducer: pandas.read_parquet(out_dir) failed on a run's directory (its manifest sat among
    the chunks). Oracle: the Parquet files the run wrote, read by pandas through pyarrow, against
    the result's own DataFrame."""
    pd = pytest.importorskip("pandas")
    problem = spinopt.load_problem(problems_dir / "scout_monte_carlo.yaml")
    out = tmp_path / "run"
    r = monte_carlo(problem, samples=300, chunk_size=100, model="linear", sensitivity=False, out_dir=out)
    stored = pd.read_parquet(out).sort_values("sample").reset_index(drop=True)
    mine = r.to_pandas()
    assert list(sorted(stored.columns)) == list(sorted(mine.columns))
    for column in mine.columns:
        assert np.array_equal(stored[column].to_numpy(), mine[column].to_numpy(), equal_nan=True), column
    assert mine.attrs["units"]["sigma"] == "rad" and mine.attrs["reasons"] == REASONS
    assert (out / "_manifest.json").exists() and not (out / "manifest.json").exists()


def test_a_run_stored_in_the_old_layout_resumes(problems_dir, tmp_path):
    """Oracle: an uninterrupted run. A store whose manifest has the old name (manifest.json among
    the chunks) and misses a chunk resumes to the same samples, and its manifest is moved to the
    new name; a manifest.json that is not a run's is refused with the fix."""
    problem = spinopt.load_problem(problems_dir / "scout_monte_carlo.yaml")
    common = dict(samples=300, chunk_size=100, model="linear", sensitivity=False)
    whole = monte_carlo(problem, **common)
    out = tmp_path / "old"
    monte_carlo(problem, out_dir=out, max_chunks=2, **common)
    (out / "_manifest.json").rename(out / "manifest.json")
    resumed = monte_carlo(problem, out_dir=out, resume=True, **common)
    assert resumed.success and np.array_equal(resumed.sigma, whole.sigma)
    assert (out / "_manifest.json").exists() and not (out / "manifest.json").exists()
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "manifest.json").write_text(json.dumps({"format": "spinopt-export-1"}))
    with pytest.raises(SpinoptError, match="not a Monte Carlo run's"):
        monte_carlo(problem, out_dir=foreign, resume=True, **common)


def test_plot_draws_into_the_callers_axes_and_returns_them(scout, problems_dir, tmp_path):
    """Oracle: the caller's figure afterwards: its Axes hold the curves, no Axes were added, the
    call returned them; without ax a new figure's Axes are returned; a wrong count is refused."""
    t = spinopt.simulate(scout, model="linear")
    fig = Figure()
    ax = fig.subplots()
    assert t.plot(ax=ax) is ax and len(fig.axes) == 1 and len(ax.lines) >= 1
    grid = Figure().subplots(2, 2)
    assert t.plot(ax=grid) is grid and all(a.has_data() for a in grid.flat)
    new = t.plot(tmp_path / "t.png")
    assert new.shape == (2, 2) and (tmp_path / "t.png").stat().st_size > 10_000
    s = spinopt.sweep(scout, [60 * RPM, 120 * RPM, 240 * RPM], models=["sixdof", "linear"])
    pair = Figure().subplots(2, 1)
    assert s.plot(ax=pair) is pair and pair[1].has_data()
    one = Figure().subplots()
    assert s.plot(ax=one) is one and len(one.lines) == 2
    with pytest.raises(SpinoptError, match="4 panels") as exc:
        t.plot(ax=[ax, ax, ax])
    assert exc.value.argument == "ax"
    d = spinopt.solve(spinopt.load_problem(problems_dir / "scout_min_spin.yaml"), verify=False)
    fig = Figure()
    ax = fig.subplots()
    assert d.plot(ax=ax) is ax and ax.get_yscale() == "log"


# ----------------------------------------------------------------------------------------------
# One each of what was several


def test_json_ready_is_the_one_sanitiser():
    """Oracle: json.dumps with allow_nan=False (strict JSON) accepts what json_ready(strict=True)
    gives; NumPy scalars and arrays, paths and statuses become plain data."""
    data = {"a": np.float64(1.5), "b": np.arange(3), "c": (np.int8(2), Path("/x")), "d": Status.PARTIAL,
            "e": [math.nan, math.inf], "f": np.array([np.nan, 2.0])}
    strict = json_ready(data, strict=True)
    assert json.loads(json.dumps(strict, allow_nan=False)) == {
        "a": 1.5, "b": [0, 1, 2], "c": [2, "/x"], "d": "partial", "e": [None, None], "f": [None, 2.0]}
    loose = json_ready(data)
    assert math.isnan(loose["e"][0]) and type(loose["a"]) is float


def test_reason_codes_are_named_and_partitioned():
    """Invariant: every reason code but ok is either a rejection (the sample never ran) or a
    failure (it ran and did not finish), and the names are the codes the store has recorded."""
    from spinopt.montecarlo import sampling

    assert set(REJECTED_REASONS) | set(FAILED_REASONS) == set(REASONS) - {sampling.REASON_OK}
    assert not set(REJECTED_REASONS) & set(FAILED_REASONS)
    assert (sampling.REASON_NON_FINITE, sampling.REASON_RAISED, sampling.REASON_TOO_MANY_STEPS) == (6, 7, 8)


def test_design_constants_and_labels_have_one_copy():
    """Invariant: the probabilistic design's loop constants are the worst-case design's objects,
    and every disturbance label is the vehicle's."""
    from spinopt import plots
    from spinopt.design import SolveOptions, probabilistic, solver
    from spinopt.design.messages import LABELS as messages
    from spinopt.study.report import LABELS as report
    from spinopt.vehicle import DISTURBANCE_LABELS

    for name in ("ACTIVE_RTOL", "VERIFY_MARGIN"):
        assert getattr(probabilistic, name) is getattr(solver, name)
    assert SolveOptions().max_corrections is solver.MAX_CORRECTIONS
    assert plots.LABELS is messages is DISTURBANCE_LABELS
    assert {k: v[0] for k, v in report.items()} == DISTURBANCE_LABELS


def test_probabilistic_design_is_a_design(problems_dir):
    """Invariant of solve's one return type: the probabilistic design is a Design whose
    ``statistics`` part holds its Monte Carlo (the worst-case design's is None), with a status
    from the same set (verify=False: the surrogate's answer, ok), and its JSON keeps the keys it
    always had."""
    from spinopt.design import Design, DesignStatistics

    d = spinopt.solve(spinopt.load_problem(problems_dir / "scout_probabilistic.yaml"), verify=False)
    assert type(d) is Design and d.status is Status.OK and isinstance(d.statistics, DesignStatistics)
    out = d.to_dict()
    assert out["status"] == "ok" and out["probability_percent"] == 100 * d.statistics.probability
    assert (out["samples"], out["seed"]) == (d.statistics.samples, d.statistics.seed)
    assert spinopt.solve(spinopt.load_problem(problems_dir / "scout_min_spin.yaml"), verify=False).statistics is None


def test_no_deprecation_warning_from_spinopt_itself(problems_dir):
    """Invariant: spinopt's own calls use the new spellings (probability=, backend=), so a user
    sees a DeprecationWarning only for what they wrote."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        spinopt.solve(spinopt.load_problem(problems_dir / "scout_probabilistic.yaml"), verify=False)
        main(["montecarlo", str(problems_dir / "scout_monte_carlo.yaml"), "--plan"])


def test_a_study_with_a_failed_sweep_is_failed_and_names_it(scout):
    """Invariant of the contract for the study: its status is failed when one of its sweeps is
    (the figures and conclusions would rest on non-finite numbers), the message names that sweep,
    and the warnings of its sweeps are there once each."""
    from spinopt.study.run import Study, _verdict

    ok = spinopt.sweep(scout, [60 * RPM, 120 * RPM], models=["linear"])
    bad = replace(ok, status=Status.FAILED, message="non-finite sigma at 1 of 2 spin rates (linear)",
                  warnings=["w"])
    study = Study(("s", None), ok.spin_rates,
                  sweeps={("s", "thrust_misalignment", False): replace(ok, warnings=["w"]),
                          ("s", "thrust_offset", True): bad})
    _verdict(study)
    assert study.status is Status.FAILED and not study.success
    assert "s, thrust_offset, damped: non-finite sigma" in study.message
    assert study.warnings == ["s, thrust_misalignment, undamped: w"]


def test_the_study_takes_its_spin_range_with_units(scout, tmp_path):
    """Oracle: the rule 0 <= low < high, checked before any work (no directory is made), naming
    the argument; two spellings at once are refused."""
    for bad in (["400 rpm", "40 rpm"], ["40 rpm"], "40 rpm"):
        with pytest.raises(SpinoptError, match="low then high") as exc:
            spinopt.run_study(scout, None, tmp_path / "s", spin_range=bad)
        assert exc.value.argument == "spin_range" and not (tmp_path / "s").exists()
    with pytest.raises(SpinoptError, match="not both"):
        spinopt.run_study(scout, None, tmp_path / "s", spin_range=("60 rpm", "400 rpm"),
                          spin_range_rpm=(60.0, 400.0))


def test_the_study_command_exits_by_the_study_s_status(problems_dir, tmp_path, capsys, monkeypatch):
    """Oracle: the contract, on a study whose result is failed (a study run is 20 s; its numbers
    are tested in test_study.py): exit 1, the message on stderr, and with --json the study's
    to_dict with status, message and warnings."""
    import spinopt.study
    from spinopt.study.run import Study

    def failed_study(scout, spherical, out_dir, **kwargs):
        study = Study((scout.name, None), np.array([1.0, 2.0]), out_dir=str(out_dir), report="# R-110\n",
                      status=Status.FAILED, message="1 of the study's 9 runs and sweeps gave non-finite numbers",
                      warnings=["attitude run (linear): w"])
        study.conclusions = lambda: []  # no sweeps to judge: this study is only its status
        return study

    monkeypatch.setattr(spinopt.study, "run_study", failed_study)
    argv = ["study", str(problems_dir / "scout_like.yaml"), "--out", str(tmp_path)]
    assert main(argv + ["--json"]) == 1
    captured = capsys.readouterr()
    out = _one_json(captured.out)
    assert out["status"] == "failed" and out["warnings"] == ["attitude run (linear): w"]
    assert "spinopt: study: failed: 1 of the study's 9 runs" in captured.err
    assert main(argv) == 1
    assert "1 warning from its runs and sweeps" in capsys.readouterr().err


def test_an_os_error_is_bad_input_not_a_defect(problems_dir, capsys, monkeypatch):
    """Oracle: the contract's line between the environment and spinopt: a disk that fills mid-run
    (an OSError with its file) is exit 2 with the file and the reason, no traceback; --json is the
    one object with status bad_input and the path."""
    import spinopt.simulation

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device", "/data/run/x.png")

    monkeypatch.setattr(spinopt.simulation, "simulate", full)
    assert main(["simulate", str(problems_dir / "scout_like.yaml"), "--json"]) == 2
    captured = capsys.readouterr()
    out = _one_json(captured.out)
    assert out["status"] == "bad_input" and out["error"]["path"] == "/data/run/x.png"
    assert "/data/run/x.png: No space left on device" in captured.err and "Traceback" not in captured.err


def test_ctrl_c_inside_casadi_is_an_interrupt_not_a_defect(problems_dir, capsys, monkeypatch):
    """Reproducer (the floors stage): Ctrl-C during a call into CasADi's C++ came back as
    "SystemError: <built-in function Function_mapaccum> returned a result with an exception set"
    and the command exited 3, an internal error. Oracle: the contract: exit 130, the one
    interrupted line, no traceback; --json the one object with status interrupted."""
    import spinopt.simulation

    def interrupted_inside(*args, **kwargs):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise SystemError("<built-in function Function_mapaccum> returned a result with an "
                              "exception set") from exc

    monkeypatch.setattr(spinopt.simulation, "simulate", interrupted_inside)
    assert main(["simulate", str(problems_dir / "scout_like.yaml")]) == 130
    err = capsys.readouterr().err
    assert "spinopt: interrupted" in err and "internal error" not in err and "Traceback" not in err
    assert main(["simulate", str(problems_dir / "scout_like.yaml"), "--json"]) == 130
    assert _one_json(capsys.readouterr().out)["status"] == "interrupted"

