"""Motor files and impulse-following quantities: the RASP reader, the tables, every rule.

Oracles: exact analytic solutions (constant thrust makes an impulse-following quantity linear in
time, equal to the [ignition, burnout] pair; the impulse of a two-segment curve in closed form;
the chord error of a quadratic, q'' h^2 / 8 at the step's midpoint); the header's propellant
mass; unit-system equivalence (exact lbf, lbm, slug ft^2 factors); the documented rules of
problems/README.md for every refusal (each test matches the message the rule promises).
"""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from spinopt.backend import Backend
from spinopt.cli import main
from spinopt.errors import ProblemError
from spinopt.motors import (IMPULSE_TABLE_RTOL, MAX_ENG_BYTES, MAX_ENG_ROWS, MAX_IMPULSE_TABLE_ROWS,
                            ImpulseGrid,
                            cumulative_impulse, read_eng, sensitivity)
from spinopt.problem import load_problem
from spinopt.simulation import simulate
from spinopt.vehicle import Profile

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"
EXAMPLE = ROOT / "problems" / "scout_motor_file.yaml"
EXAMPLE_CURVE = ROOT / "problems" / "motors" / "scout_like_estimate.eng"
LBF = 4.4482216152605  # N, exact (international pound-force)
LBM = 0.45359237  # kg, exact
SLUG_FT2 = 1.3558179483314  # kg m^2
REL = 1e-12  # two exact paths to the same SI number: only float round-off separates them

CURVE = """; a test curve: 100 N rising to 150 N, then falling to zero (Isp 269 s with its 1.2 kg)
T1500 100 500 P 1.2 2.0 test
0.5 100
10 150
20 120 ; a comment after a row
30 0
"""

CURVE_ROWS = ([0.5, 10.0, 20.0, 30.0], [100.0, 150.0, 120.0, 0.0])
VEHICLE = {
    "thrust": {"file": "motors/test.eng"},
    "mass": {"follows": "impulse", "ignition": "3 kg"},
    "roll_inertia": ["0.02 kg*m^2", "0.01 kg*m^2"],
    "transverse_inertia": ["0.5 kg*m^2", "0.3 kg*m^2"],
    "nozzle_distance": "0.25 m",
    "initial_speed": "300 m/s",
}


def write(tmp_path, curve=CURVE, name="test.eng", **vehicle) -> Path:
    """A problem file in ``tmp_path`` whose thrust is ``motors/<name>`` holding ``curve``; keyword
    arguments replace vehicle keys (None removes one)."""
    (tmp_path / "motors").mkdir(exist_ok=True)
    if curve is not None:
        (tmp_path / "motors" / name).write_bytes(curve.encode("latin-1") if isinstance(curve, str) else curve)
    v = {**VEHICLE, **vehicle}
    v = {k: val for k, val in v.items() if val is not None}
    f = tmp_path / "stage.yaml"
    f.write_text(yaml.safe_dump({"name": "test", "vehicle": v, "spin_rate": "100 rpm"}, sort_keys=False))
    return f


def exact_impulse(times, thrusts, t):
    """int_0^t T for the piecewise-linear (times, thrusts), (0, 0) in front when times[0] > 0,
    written out segment by segment (independent of spinopt.motors)."""
    if times[0] > 0:
        times, thrusts = [0.0, *times], [0.0, *thrusts]
    total = 0.0
    for (a, ta), (b, tb_) in zip(zip(times, thrusts), zip(times[1:], thrusts[1:])):
        if t <= a:
            break
        x = min(t, b) - a
        slope = (tb_ - ta) / (b - a)
        total += ta * x + slope * x * x / 2.0
    return total


# ------------------------------------------------------------------------------------------
# the reader


def test_read_example_curve():
    """Oracle: the file's own header and rows; its comment says it is an estimate."""
    c = read_eng(EXAMPLE_CURVE)
    assert (c.name, c.delays, c.manufacturer) == ("X248-EST", "P", "spinopt_estimate")
    assert (c.diameter, c.length, c.propellant_mass, c.total_mass) == (0.457, 1.5, 206.8, 229.8)
    assert c.times[0] == 0.05 and c.end_time == 30.0 and c.thrusts[-1] == 0.0
    assert c.profile.times[:2] == (0.0, 0.05) and c.profile.values[:2] == (0.0, 8355.0)
    # the header comment's total impulse, and Isp = 255.9 s for 206.8 kg (scout_like.yaml's)
    assert c.total_impulse == pytest.approx(518997.2, rel=1e-12)
    assert c.total_impulse / (9.80665 * 206.8) == pytest.approx(255.9, abs=0.05)
    assert "ESTIMATE" in EXAMPLE_CURVE.read_text() and "NOT a real motor" in EXAMPLE_CURVE.read_text()


def test_read_tolerates_rasp_variants(tmp_path):
    """Oracle: the RASP format (comments anywhere after ;, blank lines, CRLF, Latin-1 comments, a
    curve starting at 0 needs no extra point, delays as a dash-separated list)."""
    f = tmp_path / "m.eng"
    f.write_bytes("; caf\xe9 \xa9 maker\r\n\r\nM1 98 732 6-10-14 3.5 8.9 AT ; trailing\r\n  0 100\r\n"
                  "\t2.5 200.0\r\n5 0\r\n;\r\n".encode("latin-1"))
    c = read_eng(f)
    assert c.delays == "6-10-14" and c.times == (0.0, 2.5, 5.0) and c.profile.times == (0.0, 2.5, 5.0)
    assert c.total_impulse == pytest.approx(0.5 * 2.5 * 300 + 0.5 * 2.5 * 200, rel=1e-15)


def test_cumulative_impulse_two_segments_closed_form():
    """Oracle: closed form of int_0^t T for T rising 0 -> T1 on [0, a] and T1 -> T2 on [a, b]:
    T1 t^2/(2a) for t <= a; T1 a/2 + T1 (t - a) + (T2 - T1)(t - a)^2 / (2 (b - a)) after."""
    a, b, t1, t2 = 0.4, 12.0, 9000.0, 6000.0

    def closed(t):
        return np.where(t <= a, t1 * t**2 / (2 * a),
                        t1 * a / 2 + t1 * (t - a) + (t2 - t1) * (t - a) ** 2 / (2 * (b - a)))

    thrust = Profile((0.0, a, b), (0.0, t1, t2))
    ts = np.array([0.0, 0.1, 0.25, a, 1.0, 5.5, 11.9, b])
    np.testing.assert_allclose(cumulative_impulse(thrust, ts), closed(ts), rtol=1e-14, atol=1e-9)
    total = t1 * a / 2 + (t1 + t2) / 2 * (b - a)
    grid = ImpulseGrid.build(thrust, b, total, sensitivity(10.0, 4.0))
    t = np.asarray(grid.times)
    np.testing.assert_allclose(grid.fraction, closed(t) / total, rtol=1e-13, atol=1e-16)
    assert grid.fraction[0] == 0.0 and grid.fraction[-1] == pytest.approx(1.0, rel=1e-15)
    assert a in grid.times  # the kink of the thrust is a row


# ------------------------------------------------------------------------------------------
# impulse-following quantities


def test_constant_thrust_follows_impulse_is_the_pair(tmp_path):
    """Oracle: exact. With constant thrust I(t)/I_total = t/t_b, so follows: impulse is the
    [ignition, burnout] pair, linear in time; from a motor file with a flat curve as well."""
    base = {"name": "s", "spin_rate": "100 rpm", "vehicle": {
        "burn_time": "30 s", "thrust": "17.3 kN", "mass": ["304.3 kg", "97.5 kg"],
        "roll_inertia": ["8.8 kg*m^2", "2.8 kg*m^2"], "transverse_inertia": ["79 kg*m^2", "25 kg*m^2"],
        "nozzle_distance": ["0.9 m", "1.1 m"], "initial_speed": "4850 m/s"}}
    follows = yaml.safe_load(yaml.safe_dump(base))
    for k in ("mass", "roll_inertia", "transverse_inertia", "nozzle_distance"):
        a, b = base["vehicle"][k]
        follows["vehicle"][k] = {"follows": "impulse", "ignition": a, "burnout": b}
    fa, fb = tmp_path / "a.yaml", tmp_path / "b.yaml"
    fa.write_text(yaml.safe_dump(base))
    fb.write_text(yaml.safe_dump(follows))
    pair, imp = load_problem(fa).vehicle, load_problem(fb).vehicle
    for k in ("mass", "roll_inertia", "transverse_inertia", "nozzle_distance"):
        assert getattr(imp, k) == getattr(pair, k), k  # same two rows, bit for bit
    flat = write(tmp_path, "F 100 500 P 206.8 230 t\n0 17300\n30 17300\n",
                 mass={"follows": "impulse", "ignition": "304.3 kg"})
    v = load_problem(flat).vehicle
    assert v.mass.times == (0.0, 30.0) and v.mass.values == pytest.approx((304.3, 97.5), rel=1e-15)


def test_table_error_against_exact_quadratic():
    """Oracle: exact. On each step the quantity is a quadratic whose chord is off by exactly
    |q''| h^2 / 8 at the midpoint; the worst over the burn is what the grid reports, and it is
    within IMPULSE_TABLE_RTOL of the smallest value (the exact values come from the closed-form
    segment integrals of exact_impulse, not from spinopt)."""
    p = load_problem(EXAMPLE)
    c, v = p.motor, p.vehicle
    ends = {"mass": (304.3, 97.5), "roll_inertia": (8.8, 2.8), "transverse_inertia": (79.0, 25.0)}
    t = np.asarray(v.mass.times)
    mid = 0.5 * (t[1:] + t[:-1])
    probe = np.concatenate([mid, np.linspace(0.0, 30.0, 3001)])
    impulse = np.array([exact_impulse(c.times, c.thrusts, x) for x in probe])
    worst = 0.0
    for k, (a, b) in ends.items():
        exact = a + (b - a) * impulse / c.total_impulse
        rel = np.abs(getattr(v, k).sample(probe) - exact) / min(a, b)
        assert rel.max() <= IMPULSE_TABLE_RTOL, k
        worst = max(worst, rel.max())
    grid = ImpulseGrid.build(c.profile, 30.0, c.total_impulse, max(sensitivity(*e) for e in ends.values()))
    assert grid.times == v.mass.times
    assert worst == pytest.approx(grid.max_relative_error, rel=1e-6)  # the midpoint error, attained
    assert 0.5 * IMPULSE_TABLE_RTOL < worst <= IMPULSE_TABLE_RTOL  # the table is not over-refined
    assert len(grid.times) == 161  # the bound the docs quote for this example


def test_tolerance_scales_as_step_squared():
    """Oracle: the chord error of a quadratic is q'' h^2/8: a 100x tighter tolerance needs about
    10x the steps on each segment, and every tolerance asked for is met."""
    c = read_eng(EXAMPLE_CURVE)
    rows = {}
    for rtol in (1e-4, 1e-6):
        g = ImpulseGrid.build(c.profile, 30.0, c.total_impulse, 2.16, rtol=rtol)
        assert g.max_relative_error <= rtol
        rows[rtol] = len(g.times) - len(c.profile.times)  # steps beyond the curve's own rows
    assert 7 < rows[1e-6] / rows[1e-4] < 13


def test_capped_table_warns(tmp_path):
    """Oracle: the bound MAX_IMPULSE_TABLE_ROWS; past it the tolerance is relaxed, the reported
    error is the midpoint error of the steps taken, and loading warns."""
    c = read_eng(EXAMPLE_CURVE)
    g = ImpulseGrid.build(c.profile, 30.0, c.total_impulse, 2.16, rtol=1e-12, max_rows=300)
    assert len(g.times) <= 300
    # steps spread to equalise the error: err ~ 1/steps^2, so from the 1e-6 grid's step count
    ref = ImpulseGrid.build(c.profile, 30.0, c.total_impulse, 2.16, rtol=1e-6)
    predicted = 1e-6 * ((len(ref.times) - 1) / (len(g.times) - 1)) ** 2
    assert predicted / 1.5 < g.max_relative_error < 1.5 * predicted
    # a mass falling by a factor 10^6 (sensitivity 10^6) cannot be tabulated to 1e-5 in 2000 rows
    # (a stage past the physical lines, 11700 g near burnout: allowed, to reach the cap)
    p = load_problem(write(tmp_path, mass={"follows": "impulse", "ignition": "1.2 kg", "burnout": "1.2e-6 kg"}),
                     allow_implausible=True)
    assert len(p.vehicle.mass.times) <= MAX_IMPULSE_TABLE_ROWS
    assert any(re.search(r"vehicle\.mass: the impulse-following tables are capped at \d+ rows, so they "
                         r"are within .* \(relative\) of the exact values, not 1e-05", w)
               for w in p.warnings), p.warnings


def test_header_propellant_mass_is_the_default(tmp_path):
    """Oracle: the header's propellant mass (1.2 kg): burnout = ignition - 1.2 kg, or ignition =
    burnout + 1.2 kg; both given must agree within 1 %."""
    v = load_problem(write(tmp_path)).vehicle
    assert v.mass(0.0) == 3.0 and v.mass(30.0) == pytest.approx(1.8, rel=1e-14)
    v = load_problem(write(tmp_path, mass={"follows": "impulse", "burnout": "1.8 kg"})).vehicle
    assert v.mass(0.0) == pytest.approx(3.0, rel=1e-14) and v.mass.values[-1] == 1.8
    v = load_problem(write(tmp_path, mass={"follows": "impulse", "ignition": "3 kg", "burnout": "1.81 kg"})).vehicle
    assert v.mass.values[-1] == 1.81  # 1.19 kg against 1.2 kg: within 1 %, the given values are used
    total = exact_impulse(*CURVE_ROWS, 30.0)
    for t in (0.25, 0.5, 7.0, 15.0, 29.0):
        assert v.mass(t) == pytest.approx(3.0 - 1.19 * exact_impulse(*CURVE_ROWS, t) / total,
                                          rel=IMPULSE_TABLE_RTOL)


def test_burn_cut_short(tmp_path):
    """Oracle: exact. burn_time before the curve's end cuts the burn there: the thrust is the
    curve's, and the mass at t_b has lost I(t_b)/I_total of the propellant (the rest is still
    aboard)."""
    p = load_problem(write(tmp_path, burn_time="20 s"))
    v = p.vehicle
    total = exact_impulse(*CURVE_ROWS, 30.0)
    assert total == 25.0 + 1187.5 + 1350.0 + 600.0 == p.motor.total_impulse
    lost = 1.2 * exact_impulse(*CURVE_ROWS, 20.0) / total
    assert v.burn_time == 20.0 and v.thrust == p.motor.profile and v.mass.times[-1] == 20.0
    assert v.mass(20.0) == pytest.approx(3.0 - lost, rel=1e-6)
    assert p.inputs["burn_time"] == "given"


def test_unit_independence(tmp_path):
    """Oracle: unit-system equivalence (exact lbf, lbm, slug ft^2 factors). The motor file's curve
    (N, s) with follows in kg gives the same SI vehicle as the same curve as a table in lbf and ms
    with follows in lbm and slug ft^2."""
    rows = [(0.0, 100.0), (10.0, 150.0), (20.0, 120.0), (30.0, 90.0)]
    curve = "T 100 500 P 1.2 2.0 test\n" + "".join(f"{t!r} {x!r}\n" for t, x in rows)
    si = load_problem(write(tmp_path, curve, roll_inertia={
        "follows": "impulse", "ignition": "0.02 kg*m^2", "burnout": "0.01 kg*m^2"})).vehicle
    us = tmp_path / "us.yaml"
    us.write_text(yaml.safe_dump({"name": "us", "spin_rate": "100 rpm", "vehicle": {
        "burn_time": "30000 ms",
        "thrust": {"table": [[f"{t * 1000!r} ms", f"{x / LBF!r} lbf"] for t, x in rows]},
        "mass": {"follows": "impulse", "ignition": f"{3 / LBM!r} lbm", "burnout": f"{1.8 / LBM!r} lbm"},
        "roll_inertia": {"follows": "impulse", "ignition": f"{0.02 / SLUG_FT2!r} slug*ft^2",
                         "burnout": f"{0.01 / SLUG_FT2!r} slug*ft^2"},
        "transverse_inertia": ["0.5 kg*m^2", "0.3 kg*m^2"], "nozzle_distance": "0.25 m",
        "initial_speed": "300 m/s"}}))
    imp = load_problem(us).vehicle
    assert imp.burn_time == pytest.approx(si.burn_time, rel=REL)
    for k in ("thrust", "mass", "roll_inertia"):
        a, b = getattr(si, k), getattr(imp, k)
        assert len(a.times) == len(b.times) > (3 if k == "thrust" else 20), k  # the same grid
        np.testing.assert_allclose(b.times, a.times, rtol=REL, atol=1e-12)
        np.testing.assert_allclose(b.values, a.values, rtol=REL)


# ------------------------------------------------------------------------------------------
# the example, simulate, the command line


def test_example_loads_and_simulates():
    """Oracle: the example's source and header (burnout 97.5 kg = 304.3 kg - 206.8 kg); sigma is
    finite on the 6-DOF and close to the linear model's (independent method, small angles)."""
    p = load_problem(EXAMPLE)
    assert "ESTIMATE" in p.source and "NOT a real motor" in p.source
    assert p.inputs == {"burn_time": "motor file", "thrust": "file motors/scout_like_estimate.eng",
                        "mass": "follows impulse", "roll_inertia": "follows impulse",
                        "transverse_inertia": "follows impulse", "nozzle_distance": "constant"}
    v = p.vehicle
    assert v.burn_time == 30.0 and v.mass(0.0) == 304.3 and v.mass(30.0) == pytest.approx(97.5, rel=1e-14)
    assert p.warnings == ()
    six = simulate(p, model="sixdof", backend=Backend(compile="vm"))
    lin = simulate(p, model="linear")
    assert six.success and math.isfinite(six.sigma_final_deg) and 0.1 < six.sigma_final_deg < 1.0
    assert lin.sigma_final_deg == pytest.approx(six.sigma_final_deg, rel=5e-3)


def test_cli_json_reports_the_thrust_source(capsys):
    """Invariant: the CLI's JSON names the thrust source and sigma is the API's."""
    assert main(["simulate", str(EXAMPLE), "--model", "linear", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["inputs"]["thrust"] == "file motors/scout_like_estimate.eng"
    assert out["inputs"]["mass"] == "follows impulse"
    assert out["sigma_deg"] == pytest.approx(simulate(load_problem(EXAMPLE), model="linear").sigma_final_deg,
                                             rel=1e-12)


# ------------------------------------------------------------------------------------------
# validation: each rule and its message

HEADER = "T1500 100 500 P 1.2 2.0 test\n"


@pytest.mark.parametrize("curve, match", [
    (None, r"stage\.yaml: vehicle\.thrust\.file: motor file .*motors/test\.eng: no such file; the path "
           r"is relative to the problem file"),
    ("; only a comment\n\n", r"test\.eng: holds no motor \(only comments or blank lines\)"),
    ("0.5 1000\n30 0\n", r"test\.eng, line 1: expected the header line, got a row of two numbers: "
                         r"the file has no header"),
    ("T1500 100 500 P 1.2 test\n0 1\n1 0\n", r"test\.eng: not a RASP \.eng motor file \(33 bytes\): its "
                                             r"first line that is not a ; comment, line 1, has 6 fields where "
                                             r"a RASP header has 7; a motor file starts with the header name "
                                             r"diameter length delays propellant_mass total_mass manufacturer"),
    ("Big T 100 500 P 1.2 2.0 test\n0 1\n1 0\n", r"the header has 8 fields.*a name with a space counts as two"),
    ("T 100mm 500 P 1.2 2.0 test\n0 1\n1 0\n", r"line 1: the header's diameter \"100mm\" is not a positive "
                                                r"plain number \(in mm\)"),
    ("T 100 500 P 0 2.0 test\n0 1\n1 0\n", r"header's propellant mass \"0\" is not a positive plain number \(in kg\)"),
    ("T 100 500 6,8 1.2 2.0 test\n0 1\n1 0\n", r"the header's delays \"6,8\" are not a dash-separated list"),
    ("T 100 500 P 2.0 1.2 test\n0 1\n1 0\n", r"total mass 1\.2 kg is below its propellant mass 2 kg.*swapped"),
    (HEADER + "0 1000\n1 abc\n2 0\n", r"test\.eng, line 3: \"abc\" is not a plain number; a row is two "
                                      r"plain numbers, time in s and thrust in N"),
    (HEADER + "0 1000\n1 2 3\n", r"line 3: has 3 fields; a row is two plain numbers"),
    (HEADER + "0 1000\n1 nan\n", r"line 3: \"nan\" is not a plain number; a row is two plain numbers"),
    (HEADER + "0 1000\n1 1e999\n", r"line 3: \"1e999\" is not a plain number"),
    (HEADER + "0 1000\n2 1500\n2 1200\n3 0\n", r"line 4: times must increase, but 2 s follows 2 s on "
                                               r"the row before"),
    (HEADER + "0 1000\n2 1500\n1 1200\n", r"line 4: times must increase, but 1 s follows 2 s"),
    (HEADER + "-0.1 1000\n2 0\n", r"line 2: time -0\.1 s is negative"),
    (HEADER + "0 1000\n1 -5\n2 0\n", r"line 3: thrust -5 N at 1 s is negative"),
    (HEADER + "0 1000\n", r"has 1 data row after the header; a thrust curve needs at least two"),
    (HEADER, r"has 0 data rows after the header"),
    (HEADER + "0 0\n1 0\n", r"the thrust is zero on every row: the curve delivers no impulse"),
    (HEADER + "0 1\n1 0\nT2 100 500 P 1.2 2.0 test\n0 1\n", r"line 4: a second header line: spinopt "
                                                             r"reads one motor a file"),
    (HEADER + "0 1e300\n1e-300 0\n", r"changes too fast, or its impulse is too large"),
    (b"T\x001500 100 500 P 1.2 2.0 test\n", r"contains NUL bytes: not a text file"),
    (HEADER + "".join(f"{i} 100\n" for i in range(MAX_ENG_ROWS + 1)), rf"more than {MAX_ENG_ROWS} rows; "
                                                                      r"resample the curve"),
    (HEADER + ";" * (MAX_ENG_BYTES + 1), r"the file is larger than 200 kB"),
])
def test_motor_file_rules(tmp_path, curve, match):
    """Oracle: the motor-file rules of problems/README.md (file, line, rule, fix)."""
    with pytest.raises(ProblemError, match=match) as exc:
        load_problem(write(tmp_path, curve))
    assert str(exc.value).startswith(f"{tmp_path / 'stage.yaml'}: vehicle.thrust.file: motor file ")


def test_directory_is_not_a_motor_file(tmp_path):
    """Oracle: the rule 'a regular file' (a directory or a device would hang or fail the read)."""
    (tmp_path / "motors" / "dir.eng").mkdir(parents=True)
    with pytest.raises(ProblemError, match=r"dir\.eng: no such file \(not a regular file\)"):
        load_problem(write(tmp_path, None, thrust={"file": "motors/dir.eng"}))


@pytest.mark.parametrize("vehicle, match", [
    ({"thrust": {"file": "motors/test.eng", "table": [["0 s", "1 kN"], ["30 s", "1 kN"]]}},
     r"vehicle\.thrust: table: and file: are two ways to give the thrust; keep one"),
    ({"thrust": {"file": "motors/test.eng", "ignition": "1 kN"}},
     r"vehicle\.thrust\.ignition: ignition: belongs to the form \{follows: impulse.*not to file:"),
    ({"thrust": {"file": "motors/test.eng", "scale": 2}},
     r'vehicle\.thrust\.scale: unknown key "scale"; valid keys here: file, note'),
    ({"thrust": {"file": 3}}, r"vehicle\.thrust\.file: must be the path of a RASP \.eng thrust curve"),
    ({"thrust": {"file": "motors/te\x00st.eng"}}, r"vehicle\.thrust\.file: must be the path"),
    ({"thrust": {"follows": "impulse", "ignition": "1 kN", "burnout": "2 kN"}, "burn_time": "30 s"},
     r"vehicle\.thrust\.follows: the thrust cannot follow the impulse \(the thrust defines the impulse\)"),
    ({"mass": {"file": "motors/test.eng"}}, r"vehicle\.mass\.file: only the thrust is read from a motor "
                                            r"file; give the mass as a constant.*follows: impulse"),
    ({"mass": {"follows": "linear", "ignition": "3 kg"}},
     r'vehicle\.mass\.follows: must be one of impulse; got "linear"'),
    ({"mass": {"follows": "impuls", "ignition": "3 kg"}}, r'did you mean "impulse"'),
    ({"mass": {"follows": "impulse", "ignition": "3 kg", "table": []}},
     r"vehicle\.mass: table: and follows: are two ways to give the mass; keep one"),
    ({"mass": {"table": [["0 s", "3 kg"], ["30 s", "1.8 kg"]], "burnout": "1.8 kg"}},
     r"vehicle\.mass\.burnout: burnout: belongs to the form \{follows: impulse"),
    ({"mass": {"follows": "impulse"}}, r"vehicle\.mass: give ignition: \(the burnout mass is then "
                                       r"ignition minus the 1\.2 kg of propellant in motors/test\.eng\)"),
    ({"mass": {"follows": "impulse", "ignition": "3 kg", "burnout": "2.5 kg"}},
     r"vehicle\.mass: ignition 3 kg minus burnout 2\.5 kg is 0\.5 kg, but the motor file "
     r"motors/test\.eng holds 1\.2 kg of propellant; they must agree within 1%"),
    ({"mass": {"follows": "impulse", "ignition": "1.1 kg"}},
     r"ignition mass 1\.1 kg is not more than the 1\.2 kg of propellant in motors/test\.eng"),
    ({"mass": {"follows": "impulse", "ignition": "3,5 kg"}}, r'vehicle\.mass\.ignition: "3,5 kg"'),
    ({"mass": {"follows": "impulse", "ignition": "3 m"}}, r"vehicle\.mass\.ignition: expected a mass"),
    ({"roll_inertia": {"follows": "impulse", "ignition": "0.02 kg*m^2"}},
     r"vehicle\.roll_inertia\.burnout: follows: impulse needs both ignition: and burnout: \(only the "
     r"mass with a motor file has a default"),
    ({"nozzle_distance": {"follows": "impulse", "ignition": "0.25 m", "burnout": "-0.1 m"}},
     r"vehicle\.nozzle_distance\.burnout: nozzle distance \(cg to nozzle exit\) must be positive, got "
     r"-0\.1 m at burnout; give its magnitude \(the nozzle exit is aft of the cg\)"),
    ({"mass": {"follows": "impulse", "burnout": "-0.1 kg"}, "burn_time": "10 s"},
     r"vehicle\.mass\.burnout: mass must be positive, got -0\.1 kg at burnout"),
    ({"burn_time": {"follows": "impulse"}}, r"vehicle\.burn_time: burn_time is one value, not a "
                                            r"time-varying quantity: it takes no follows:.*leave it out"),
    ({"initial_speed": {"follows": "impulse", "ignition": "1 m/s", "burnout": "2 m/s"}},
     r"vehicle\.initial_speed: initial_speed is one value.*give one value such as 4850 m/s"),
    ({"nozzle_exit_radius": {"file": "motors/test.eng"}}, r"vehicle\.nozzle_exit_radius: nozzle_exit_radius "
                                                          r"is one value.*it takes no file:"),
    ({"jet_damping": {"follows": "impulse", "ignition": "1 N*m*s", "burnout": "2 N*m*s"}},
     r"vehicle\.jet_damping\.follows: the jet-damping coefficient cannot follow the impulse.*follows: "
     r"impulse is for mass, roll_inertia, transverse_inertia, nozzle_distance"),
    ({"burn_time": "31 s"}, r"vehicle\.burn_time: 31 s is after the end of the motor file's curve, 30 s "
                            r"\(motors/test\.eng\); leave burn_time out"),
    ({"mass": {"follows": "impulse", "ignition": "1.9 kg"}},
     r"stage\.yaml: vehicle\.mass: the stage's ignition mass 1\.9 kg is below the loaded motor's 2 kg"),
])
def test_motor_form_rules(tmp_path, vehicle, match):
    """Oracle: the rules of the motor forms in problems/README.md (file, key, rule, fix)."""
    f = write(tmp_path, **vehicle)
    if "the stage's ignition mass" in match:  # a warning, not an error
        assert any(re.search(match, w) for w in load_problem(f).warnings)
    else:
        with pytest.raises(ProblemError, match=match):
            load_problem(f)


def test_follows_with_ordinary_thrust_needs_both_ends(tmp_path):
    """Oracle: the rule 'with constant, pair or table thrust both ignition and burnout are
    required' (there is no header to take the propellant mass from)."""
    with pytest.raises(ProblemError, match=r"vehicle\.mass\.burnout: follows: impulse needs both"):
        load_problem(write(tmp_path, thrust="1 kN", burn_time="30 s"))


def test_zero_impulse_before_burn_time(tmp_path):
    """Oracle: the rule 'the burn delivers some impulse' (a curve cut before its thrust starts)."""
    curve = HEADER + "0 0\n1 0\n2 100\n3 0\n"
    with pytest.raises(ProblemError, match=r"vehicle\.burn_time: the motor file's thrust is zero up to 1 s"):
        load_problem(write(tmp_path, curve, burn_time="1 s"))


def test_documented_examples_load(tmp_path):
    """Oracle: problems/README.md and docs/conventions.md (their follows and motor-file snippets
    load and mean what they say: the cg distance moves from 0.90 m to 1.05 m with the impulse)."""
    readme = (ROOT / "problems" / "README.md").read_text()
    snippet = readme[readme.index("### Impulse-following quantities"):]
    snippet = snippet[snippet.index("```yaml") + 7:]
    vehicle = yaml.safe_load(snippet[:snippet.index("```")])["vehicle"]
    f = tmp_path / "doc.yaml"
    f.write_text(yaml.safe_dump({"name": "doc", "spin_rate": "120 rpm", "vehicle": {
        **vehicle, "initial_speed": "4850 m/s"}}))
    v = load_problem(f).vehicle
    assert v.nozzle_distance.values[0] == 0.9 and v.nozzle_distance.values[-1] == 1.05
    assert np.all(np.diff(v.nozzle_distance.values) > 0)  # thrust > 0: the impulse always grows
    doc = (ROOT / "docs" / "conventions.md").read_text()
    snippet = doc[doc.index("**A centre of mass that moves.**"):]
    snippet = snippet[snippet.index("```yaml") + 7:]
    example = yaml.safe_load(EXAMPLE.read_text())
    example["vehicle"].update(yaml.safe_load(snippet[:snippet.index("```")])["vehicle"])
    g = tmp_path / "conventions.yaml"
    g.write_text(yaml.safe_dump(example))
    (tmp_path / "motors").mkdir()
    (tmp_path / "motors" / EXAMPLE_CURVE.name).write_bytes(EXAMPLE_CURVE.read_bytes())
    p = load_problem(g)
    assert p.vehicle.nozzle_distance.times == p.vehicle.mass.times  # one grid for both
    assert p.vehicle.nozzle_distance(30.0) == pytest.approx(1.05, rel=1e-12)


def test_a_long_table_rate_is_its_segment_slope_on_any_expression_of_time():
    """Reproducer: ``Profile.rate`` of a table past HINGE_LIMIT differentiated by the expression
    it was given, which CasADi refuses for ``t + h/2`` (the 6-DOF's stages). Oracle: the slope of
    the segment each time falls in (``sample_rate``, NumPy), away from the breakpoints."""
    import casadi as ca

    times = tuple(np.linspace(0.0, 30.0, 25))
    p = Profile(times, tuple(100.0 + 3.0 * np.sin(np.asarray(times))))
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [p.rate(x + 0.25)])
    ts = np.linspace(0.1, 29.3, 97)
    got = np.array([float(f(t)) for t in ts])
    np.testing.assert_allclose(got, p.sample_rate(ts + 0.25), rtol=1e-12, atol=1e-12)


def test_motor_file_with_mass_flow_damping_runs_the_6dof_and_agrees_with_cvodes():
    """Reproducer (fuzzing): the motor-file stage with jet_damping: mass_flow crashed building the
    6-DOF (the mass rate of its impulse-following table). Oracle: CVODES (rtol 1e-11) on the same
    equations, and the linear model, an independent formulation."""
    from dataclasses import replace

    p = load_problem(PROBLEMS / "scout_motor_file.yaml")
    q = replace(p, vehicle=replace(p.vehicle, jet_damping="mass_flow"))
    six, truth = simulate(q, backend=Backend(compile="vm")), simulate(q, integrator="cvodes")
    assert six.sigma_final == pytest.approx(truth.sigma_final, rel=1e-4)
    assert simulate(q, model="linear").sigma_final == pytest.approx(truth.sigma_final, rel=1e-3)
