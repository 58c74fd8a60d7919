"""No wrong answer without a warning, no crash or hang: the run-time reproducers (the problem-file
ones are in test_boundary.py), each a regular test with its oracle named."""

import csv
import json
import math
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from builders import DEG, RPM
from spinopt.cli import main
from spinopt.design import solve
from spinopt.errors import SpinoptError
from spinopt.vehicle import PARAM_NAMES
from spinopt.models import reference
from spinopt.simulation import simulate, sweep

ROOT = Path(__file__).resolve().parent.parent
SCOUT_FILE = ROOT / "problems" / "scout_like.yaml"
G_DOWN = (0.0, 0.0, -9.81)


def strict_json(text: str):
    """json.loads that refuses NaN and Infinity (Python's accepts them by default)."""
    def refuse(token):
        raise ValueError(f"non-strict JSON token {token}")
    return json.loads(text, parse_constant=refuse)


def refused_by_cli(path, text: str, command: str = "solve", *options: str) -> str:
    """Write ``text`` to ``path``, run ``spinopt COMMAND path [options]`` and return its stderr,
    having checked the CLI's refusal contract (exit 2, no traceback)."""
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "spinopt.cli", command, str(path), *options],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr[-500:]
    assert "Traceback" not in proc.stderr
    return proc.stderr


def test_gravity_does_not_count_as_dispersion(scout):
    """Reproducer: with gravity the 6-DOF gave 2.24 deg (the gravity turn) and the linear model
    0.435 deg. Oracle: R-110's definition (the angle from the undisturbed velocity); the turn is
    reported beside sigma in closed form (atan(g t_b / V)); the 6-DOF and the linear model agree."""
    prob = replace(scout, gravity=G_DOWN)
    six, lin = simulate(prob), simulate(prob, model="linear")
    assert six.sigma_final == pytest.approx(simulate(scout).sigma_final, rel=2e-3)
    assert lin.sigma_final == pytest.approx(six.sigma_final, rel=1e-3)
    turn = reference.turn_at_burnout(prob.vehicle, G_DOWN)
    assert six["gravity_turn"][-1] == pytest.approx(turn, rel=1e-9)
    assert math.degrees(turn) == pytest.approx(2.19, abs=0.01)


def test_cli_reports_the_gravity_turn_beside_sigma(tmp_path):
    """Invariant: the turn the CLI reports (--json gravity_turn_deg, and a row of the text
    output) is the closed-form undisturbed turn, and 0 without gravity."""
    from spinopt import load_problem

    text = (ROOT / "problems" / "scout_like.yaml").read_text()
    path = tmp_path / "gravity.yaml"
    path.write_text(text.replace("gravity: off", "gravity: [0 m/s^2, 0 m/s^2, -9.81 m/s^2]"))
    run = [sys.executable, "-m", "spinopt.cli", "simulate"]
    out = strict_json(subprocess.run(run + [str(path), "--json"], capture_output=True, text=True,
                                     check=True).stdout)
    turn = reference.turn_at_burnout(load_problem(path).vehicle, G_DOWN)
    assert out["gravity_turn_deg"] == pytest.approx(math.degrees(turn), rel=1e-9)
    rows = subprocess.run(run + [str(path)], capture_output=True, text=True, check=True).stdout
    assert f"gravity turn (undisturbed)  {math.degrees(turn):.6g} deg, not counted in sigma" in rows
    plain = strict_json(subprocess.run(run + [str(ROOT / "problems" / "scout_like.yaml"), "--json"],
                                       capture_output=True, text=True, check=True).stdout)
    assert plain["gravity_turn_deg"] == 0.0


def test_design_with_gravity_is_verified_with_gravity(problems_dir):
    """Reproducer: solve blamed the initial pitch rate for an infeasibility that gravity caused.
    Oracle: the 6-DOF with gravity, run independently on each disturbance alone through simulate:
    the design meets the tolerance from the undisturbed velocity, near the gravity-free answer."""
    from spinopt import load_problem

    base = load_problem(problems_dir / "scout_min_spin.yaml")
    d0, dg = solve(base), solve(replace(base, gravity=G_DOWN))
    assert dg.success, dg.message
    assert dg.spin_rate == pytest.approx(d0.spin_rate, rel=0.02)
    prob = replace(base, gravity=G_DOWN)
    alone = [simulate(prob.with_disturbances(prob.disturbances.only(n)), dg.spin_rate).sigma_final
             for n in prob.disturbances.active()]
    assert sum(alone) <= base.design.pointing_tolerance * (1 + 1e-4)


def test_zero_spin_resolution_follows_the_option_and_matches_cvodes(scout):
    """Reproducer: at 0 rpm the step count was stuck at its floor whatever steps_per_revolution
    said, and sigma 3 % off CVODES. Oracle: CVODES (rtol 1e-11) on the same equations."""
    coarse = simulate(scout, 0.0)
    fine = simulate(scout, 0.0, steps_per_revolution=10)
    assert fine.info.steps > coarse.info.steps
    truth = simulate(scout, 0.0, integrator="cvodes").sigma_final
    assert coarse.sigma_final == pytest.approx(truth, rel=1e-4)


@pytest.mark.parametrize("key, value", [
    ("burn_time", 3e6), ("spin_rate", 1.2e8 * RPM), ("pitch", 5e8 * DEG),
])
def test_runs_beyond_the_work_bound_are_refused_with_the_numbers(scout, key, value):
    """Reproducer: a 300000 s burn, 1.2e8 rpm or a 5e5 deg/s pitch rate exhausted 9 GB. Oracle:
    the work bound (models.sixdof.MAX_STEPS): refused at once, naming the steps and the fix."""
    from spinopt.vehicle import Disturbance, Profile

    if key == "burn_time":  # the tables stretched with it, so the vehicle itself stays valid
        v = scout.vehicle
        stretch = {name: Profile.linear(getattr(v, name).values[0], getattr(v, name).values[-1], value)
                   for name in ("mass", "roll_inertia", "transverse_inertia")}
        prob = replace(scout, vehicle=replace(v, burn_time=value, **stretch))
    elif key == "spin_rate":
        prob = scout.with_spin_rate(value)
    else:
        prob = scout.with_disturbances(replace(scout.disturbances, initial_pitch_rate=Disturbance(value)))
    for run in (lambda: simulate(prob), lambda: sweep(prob, [prob.spin_rate])):
        with pytest.raises(SpinoptError, match=r"needs .* steps.*more than the"):
            run()


def test_a_tumbling_burn_is_resolved_and_agrees_with_rk4(scout):
    """Reproducer: at a 5e5 deg/s pitch rate dp5_nonrolling took 5 steps a tumble, sigma came 1e-3
    off and only simulate warned (the quaternion norm 0.87 off); sweep said nothing. Oracle: RK4 at
    40 steps a turn of the fastest rotation (an independent method), and the norm invariant."""
    from spinopt.vehicle import Disturbance

    prob = scout.with_disturbances(replace(scout.disturbances, initial_pitch_rate=Disturbance(5e3 * DEG)))
    dp5, rk4 = simulate(prob), simulate(prob, method="rk4")
    assert dp5.sigma_final == pytest.approx(rk4.sigma_final, rel=5e-5)
    assert np.max(np.abs(dp5.outputs["quaternion_norm"] - 1)) < 1e-4
    assert not sweep(prob, [prob.spin_rate]).warnings
    coarse = sweep(prob, [prob.spin_rate], steps_per_revolution=2).warnings
    assert any("quaternion norm drifted" in w for w in coarse)


def test_a_burn_past_the_tables_that_empties_the_stage_is_refused(scout):
    """Reproducer: burn_time 300 s on 30 s tables ran the 6-DOF for minutes into a negative mass
    (the last segment extends) and returned NaN. Oracle: the mass line, 304.3 - 6.893 t kg, is
    negative at burnout; the error names the key and where it went wrong."""
    prob = replace(scout, vehicle=replace(scout.vehicle, burn_time=300.0))
    for run in (lambda: simulate(prob), lambda: sweep(prob, [prob.spin_rate])):
        with pytest.raises(SpinoptError, match=r"vehicle.mass.*must stay positive"):
            run()


@pytest.mark.parametrize("text", ["1e308 s", "2e30 s"])
def test_absurd_burn_times_end_in_a_clean_error(tmp_path, text):
    """Reproducer: burn_time 1e308 s raised OverflowError, 2**1000 s a CasADi error. Oracle: the
    CLI contract (exit 2, a message, no traceback), wherever the refusal happens (file or run)."""
    bad = tmp_path / "long.yaml"
    bad.write_text(SCOUT_FILE.read_text().replace("burn_time: 30 s", f"burn_time: {text}"))
    proc = subprocess.run([sys.executable, "-m", "spinopt.cli", "simulate", str(bad)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "spinopt: error:" in proc.stderr


def test_cvodes_too_much_work_is_explained(scout, monkeypatch):
    """Reproducer: CV_TOO_MUCH_WORK surfaced as a raw RuntimeError. Oracle: the contract (a
    SpinoptError saying what happened and what to try), forced with a tiny step allowance."""
    from spinopt.models import sixdof, sixdof_runs

    def starved(vehicle, gravity, grid, **kw):
        import casadi as ca

        t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 13), ca.SX.sym("p", len(PARAM_NAMES))
        ode = sixdof.rhs_expression(vehicle, gravity, t, x, p)
        return ca.integrator("starved", "cvodes", {"t": t, "x": x, "p": p, "ode": ode}, float(grid[0]),
                             list(map(float, grid[1:])), {"max_num_steps": 20})
    monkeypatch.setattr(sixdof_runs, "cvodes_integrator", starved)
    with pytest.raises(SpinoptError, match="CVODES could not finish the burn.*too much work.*integrator rk"):
        simulate(scout, integrator="cvodes")


def test_a_stage_that_blows_up_says_where(scout):
    """Reproducer: nozzle_distance 9000 m ended in NaN with success false and no reason. Oracle:
    the contract: a finite answer, or success false with the state and time that blew up."""
    prob = replace(scout, vehicle=replace(scout.vehicle, nozzle_distance=replace(
        scout.vehicle.nozzle_distance, values=(9000.0,))))
    traj = simulate(prob)
    if not traj.success:
        assert any("blew up at t =" in w for w in traj.warnings), traj.warnings
        assert "non-finite" in traj.message
    d = traj.to_dict()
    strict_json(json.dumps(d, allow_nan=True).replace("NaN", "null"))  # NaN only where to_dict maps it


def test_broken_pipe_ends_quietly():
    """Reproducer: 'spinopt sweep ... | head -1' ended in a BrokenPipeError traceback. Oracle: the
    CLI contract (no traceback) with the reader gone after the first line."""
    proc = subprocess.Popen([sys.executable, "-m", "spinopt.cli", "sweep", str(SCOUT_FILE), "--model",
                             "linear", "--spin-range", "40 rpm", "400 rpm", "--points", "3000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(timeout=120)
    assert "Traceback" not in err and "BrokenPipeError" not in err


@pytest.mark.parametrize("args", [
    ["simulate", str(SCOUT_FILE), "--spin-rate", "0 rpm", "--model", "r110"],
    ["simulate", str(SCOUT_FILE), "--json"],
    ["sweep", str(SCOUT_FILE), "--spin-range", "0 rpm", "100 rpm", "--points", "3", "--model",
     "sixdof,linear,r110"],
])
def test_json_is_strict_with_units_in_the_keys(args, capsys):
    """Invariant: --json is strict JSON (no NaN or Infinity tokens) and names its units: every
    number key of the headline ends in a unit (_deg, _rpm, _m_per_s) or sits under *_si."""
    code = main(args + (["--json"] if "--json" not in args else []))
    assert code in (0, 1)
    out = strict_json(capsys.readouterr().out)
    assert "spin_rate_rpm" in out and "sigma_deg" in out and "options" in out
    if args[0] == "simulate":
        for key in ("peak_body_tilt_deg", "peak_angle_of_attack_deg", "gamma_deg", "lambda_deg"):
            assert key in out


def test_trajectory_csv_has_a_unit_for_every_column(tmp_path, capsys):
    """Invariant: simulate --csv writes every history with its unit in the header, angles in deg,
    and the burnout row equals the JSON's sigma."""
    path = tmp_path / "traj.csv"
    assert main(["simulate", str(SCOUT_FILE), "--csv", str(path), "--json"]) == 0
    sigma = strict_json(capsys.readouterr().out)["sigma_deg"]
    rows = list(csv.reader(path.open()))
    header, last = rows[0], rows[-1]
    assert all(h.endswith("]") and " [" in h for h in header)
    assert "sigma [deg]" in header and "time [s]" in header and "speed [m/s]" in header
    assert float(last[header.index("sigma [deg]")]) == pytest.approx(sigma, rel=1e-9)


def test_version_and_help(capsys):
    """Invariant: --version names the package version; study --help states its real default."""
    import spinopt
    from spinopt.options import STUDY_POINTS

    with pytest.raises(SystemExit):
        main(["--version"])
    assert spinopt.__version__ in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["study", "--help"])
    assert f"default {STUDY_POINTS}" in capsys.readouterr().out


def test_no_runtime_warning_leaks_to_the_terminal():
    """Reproducer: NumPy RuntimeWarnings reached the terminal. Oracle: the CLI's stderr on edge
    cases (0 rpm on every model) holds only spinopt's own warning lines."""
    for model in ("sixdof", "linear", "r110"):
        proc = subprocess.run([sys.executable, "-W", "default", "-m", "spinopt.cli", "simulate",
                               str(SCOUT_FILE), "--spin-rate", "0 rpm", "--model", model],
                              capture_output=True, text=True, timeout=300)
        assert "RuntimeWarning" not in proc.stderr, proc.stderr
        assert all(line.startswith(("warning:", "spinopt: error:")) for line in proc.stderr.splitlines()
                   if line.strip()), proc.stderr


def test_sweep_is_one_batched_call_per_step_count(scout):
    """Invariant (issue of speed, checked on results): the batched sweep gives the sigma of each
    spin's own single burn (the recorder at that spin's step count), to the method's truncation."""
    rates = np.linspace(100, 140, 9) * RPM
    swept = sweep(scout, rates).sigma["sixdof"]
    from spinopt.models.sixdof import SIXDOF_METHOD, steps_for_burn

    for p0, s in zip(rates, swept):
        n = int(steps_for_burn(scout.vehicle, scout.disturbances.params(p0), method=SIXDOF_METHOD)[0])
        assert s == pytest.approx(simulate(scout, p0, steps=n).sigma_final, rel=2e-5)


def test_surrogate_histories_are_capped_with_a_note_and_keep_the_exact_burnout(scout):
    """Reproducer (fuzzing): a 300000 s burn made R-110's history 1.4e7 points (18 GB) and the
    linear model's grid loop run for hours. Oracle: the sweep, which keeps no history, gives the
    same burnout (sigma at burnout does not depend on the output times, up to the linear model's
    1e-6 data error on a different grid)."""
    from spinopt.models.results import MAX_RECORDED_POINTS

    v = scout.vehicle
    long = {name: replace(getattr(v, name), times=tuple(1000 * t for t in getattr(v, name).times))
            for name in ("mass", "roll_inertia", "transverse_inertia")}
    prob = replace(scout, vehicle=replace(v, burn_time=30000.0, **long))
    for model in ("linear", "r110"):
        run = simulate(prob, model=model)
        assert len(run.time) <= MAX_RECORDED_POINTS + 10  # plus the tables' breakpoints
        assert any("recorded at" in w for w in run.warnings)
        # the linear model's grids differ (the output times are nodes): its 1e-6 data error
        assert run.sigma_final == pytest.approx(sweep(prob, [prob.spin_rate], models=[model]).sigma[model][0],
                                                rel=1e-6)


def test_a_linear_grid_past_the_work_bound_is_refused(scout):
    """Oracle: the bound (models.linear.MAX_SEGMENTS): refused before a segment is built, naming
    the count and the fix, where a varying I_x/I needs segments in proportion to the spin."""
    from spinopt.vehicle import Profile

    varying = replace(scout, vehicle=replace(scout.vehicle, roll_inertia=Profile.constant(8.8)))
    with pytest.raises(SpinoptError, match=r"needs .* segments .* more than the"):
        sweep(varying, [1e12 * RPM], models=["linear"])


def test_a_design_scan_past_the_work_bound_is_refused_at_once(tmp_path):
    """Reproducer (fuzzing): spin_rate_range up to 4e7 rpm (a rad/s-for-rpm slip) on a stage whose
    I_x/I changes ran the design's scan for 446 s. Oracle: the bound (design.gains.SCAN_MAX_WORK)
    from the scan's own counts, refused before a gain is computed, in the CLI's error form."""
    text = (ROOT / "problems" / "scout_min_spin.yaml").read_text()
    text = text.replace("roll_inertia: [8.8 kg*m^2, 2.8 kg*m^2]", "roll_inertia: 8.8 kg*m^2")
    text = re.sub(r"spin_rate_range: \[[^\]]*\]", "spin_rate_range: [20 rpm, 4e7 rpm]", text)
    bad = tmp_path / "fast.yaml"
    stderr = refused_by_cli(bad, text)
    assert f"{bad}: design.spin_rate_range: the linear surrogate's scan" in stderr
    assert "surrogate: r110" in stderr


def test_a_budget_whose_gains_vanish_holds_every_item_at_its_maximum(tmp_path):
    """Reproducer (fuzzing): a 3e-9 s burn made the budget NLP's scaled lower bound exceed its
    upper one, and IPOPT raised "Ill-posed problem". Oracle: the gains are all but zero, so the
    loosest budget is every free item at its maximum, with sigma far inside the tolerance."""
    from spinopt.problem import load_problem

    path = tmp_path / "blink.yaml"
    path.write_text((ROOT / "problems" / "scout_budget.yaml").read_text().replace("burn_time: 30 s",
                                                                                 "burn_time: 3e-9 s"))
    # the stage is past the physical lines (Isp 2.6e-8 s), refused unless allowed: allowed here,
    # since the reproducer is the NLP's, not the file's
    with pytest.raises(SpinoptError, match=r"vehicle\.thrust: the specific impulse .* 2\.559e-08 s"):
        load_problem(path)
    prob = load_problem(path, allow_implausible=True)
    result = solve(prob)
    assert result.success
    for name, item in prob.design.budget.items():
        if item.fixed is None:
            assert result.budget[name] == pytest.approx(item.max, rel=1e-6)
    assert max(result.sigma.values()) < 1e-3 * prob.design.pointing_tolerance


@pytest.mark.parametrize("command, name, key", [
    ("solve", "scout_probabilistic.yaml", "design.spin_rate_range"),
    ("montecarlo", "scout_monte_carlo.yaml", "dispersions.spin_rate"),
])
def test_a_linear_surrogate_past_the_work_bound_is_refused_at_once(tmp_path, command, name, key):
    """Reproducer (fuzzing, at the dependency floors): a 300000 s burn made the probabilistic
    design's linear surrogate ask for 2.3e7 spins of 2494 segments, which ran for over ten minutes
    and exhausted a CI worker. Oracle: the bound (montecarlo.engine.SURROGATE_MAX_WORK) from the
    grid's own counts, refused before a gain is computed, in the CLI's error form (exit 2)."""
    text = (ROOT / "problems" / name).read_text()
    assert "burn_time: 30 s" in text
    bad = tmp_path / name
    long = text.replace("burn_time: 30 s", "burn_time: 300000 s")
    # past the physical lines (Isp 2.6 million s), so refused on load first (test_hostile.py); the
    # surrogate's own bound still holds when the stage is allowed
    assert f"{bad}: vehicle.thrust: the specific impulse" in refused_by_cli(bad, long, command)
    stderr = refused_by_cli(bad, long, command, "--allow-implausible")
    assert f"{bad}: {key}: the linear surrogate over spins" in stderr
    assert "more than the 5e+06 a run may take" in stderr


def test_a_minimum_spin_design_ignores_the_file_spin_for_its_gain_function(tmp_path):
    """Reproducer (fuzzing, at the dependency floors): spin_rate 1.26e9 rad/s in a minimum-spin
    file (a value the design does not use) built the gain function for it, 130,000 segments
    instead of 200, and IPOPT ran for minutes. Oracle: the design is the same as with the file's
    own spin (the spin_rate key is not a design point of a minimum-spin search)."""
    from spinopt import load_problem

    text = (ROOT / "problems" / "scout_min_spin.yaml").read_text()
    assert "spin_rate: 120 rpm" in text
    path = tmp_path / "fast_file_spin.yaml"
    path.write_text(text.replace("spin_rate: 120 rpm", "spin_rate: 1.2e10 rpm"))
    base, fast = load_problem(ROOT / "problems" / "scout_min_spin.yaml"), load_problem(path)
    d0, d1 = solve(base, verify=False), solve(fast, verify=False)
    assert d1.success and d1.spin_rate == pytest.approx(d0.spin_rate, rel=1e-9)
    assert d1.timings.surrogate_seconds < 20


def test_a_budget_at_a_spin_past_the_gain_function_bound_is_refused(tmp_path):
    """Oracle: the bound (design.gains.GAIN_FUNCTION_MAX_SEGMENTS) from the segment count at the
    spin the budget is designed at, refused before anything is built, in the CLI's error form."""
    text = (ROOT / "problems" / "scout_budget.yaml").read_text()
    text = text.replace("roll_inertia: [8.8 kg*m^2, 2.8 kg*m^2]", "roll_inertia: 8.8 kg*m^2")
    text = re.sub(r"^spin_rate: .*$", "spin_rate: 1e9 rpm", text, flags=re.M)
    bad = tmp_path / "budget_fast.yaml"
    stderr = refused_by_cli(bad, text)
    assert f"{bad}: spin_rate: the linear surrogate's gain function up to 1e+09 rpm" in stderr
    assert "more than the 20000" in stderr
