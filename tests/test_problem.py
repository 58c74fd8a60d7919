"""Problem files and units: every validation rule, every accepted form, unit-system equivalence.

Oracles: hand conversions with exact factors (NIST / international definitions of lbf, lbm, slug,
ft, in) for unit-system equivalence; the documented rules of problems/README.md for the error
cases (each test matches the message the rule promises); docs/provenance.md for the examples.
"""

import copy
import math

import pytest
import yaml

from spinopt.errors import ProblemError
from spinopt.problem import (DEFAULT_SPIN_RATE_RANGE, BudgetItem, load_problem,
                             problem_from_dict)
from spinopt.units import DISPLAY_UNITS, format_quantity, parse_quantity, to_si, to_unit
from spinopt.vehicle import Disturbance, Disturbances, Profile

# Exact conversion factors (international definitions), written out by hand.
LBF = 4.4482216152605  # N
LBM = 0.45359237  # kg
SLUG = 14.593902937206  # kg
FT = 0.3048  # m
INCH = 0.0254  # m
SLUG_FT2 = 1.3558179483314  # kg m^2
RPM = 2 * math.pi / 60
DEG = math.pi / 180
REL = 1e-12  # unit-system equivalence: only float round-off separates the two paths

SCOUT_DATA = {
    "name": "Scout-like fourth stage",
    "source": "estimates from public X-248 figures, not R-110 Table I",
    "vehicle": {
        "burn_time": "30 s",
        "thrust": "17.3 kN",
        "mass": ["304.3 kg", "97.5 kg"],
        "roll_inertia": ["8.8 kg*m^2", "2.8 kg*m^2"],
        "transverse_inertia": ["79 kg*m^2", "25 kg*m^2"],
        "nozzle_distance": "0.9 m",
        "nozzle_exit_radius": "0.15 m",
        "jet_damping": None,
        "initial_speed": "4850 m/s",
    },
    "disturbances": {"thrust_misalignment": "0.1 deg", "thrust_offset": 0},
    "spin_rate": "120 rpm",
    "gravity": False,
}


def scout_data(**changes):
    """A deep copy of SCOUT_DATA with dotted-path changes; the value DELETE removes the key."""
    data = copy.deepcopy(SCOUT_DATA)
    for dotted, value in changes.items():
        *parents, last = dotted.split("__")
        node = data
        for p in parents:
            node = node.setdefault(p, {})
        if value is DELETE:
            node.pop(last, None)
        else:
            node[last] = value
    return data


DELETE = object()
MIN_SPIN = {"find": "min_spin_rate", "pointing_tolerance": "0.5 deg"}
BUDGET = {"find": "budget", "pointing_tolerance": "0.5 deg",
          "budget": {"thrust_misalignment": {"min": "0.01 deg", "max": "0.5 deg"}}}


def raises(match, **changes):
    with pytest.raises(ProblemError, match=match):
        problem_from_dict(scout_data(**changes), path="problems/x.yaml")


# ------------------------------------------------------------------------------------------
# units


def test_parse_quantity_units():
    """Oracle: exact conversion factors by hand."""
    assert parse_quantity("120 rpm", "angular_rate") == pytest.approx(120 * RPM, rel=REL)
    assert parse_quantity("0.5 deg/s", "angular_rate") == pytest.approx(0.5 * DEG, rel=REL)
    assert parse_quantity("1 lbm", "mass") == pytest.approx(LBM, rel=REL)
    assert parse_quantity("1 slug", "mass") == pytest.approx(SLUG, rel=REL)
    assert parse_quantity("1 lbf", "force") == pytest.approx(LBF, rel=REL)
    assert parse_quantity("1 slug*ft^2", "inertia") == pytest.approx(SLUG_FT2, rel=REL)
    assert parse_quantity("2 in", "length") == pytest.approx(2 * INCH, rel=REL)
    assert parse_quantity("3 mm", "length") == pytest.approx(3e-3, rel=REL)
    assert parse_quantity("3.8 N*m*s", "damping") == pytest.approx(3.8, rel=REL)
    assert parse_quantity("1 ft*lbf*s", "damping") == pytest.approx(FT * LBF, rel=REL)
    assert parse_quantity("1 rev/s", "angular_rate") == pytest.approx(2 * math.pi, rel=REL)
    assert parse_quantity("-9.81 m/s^2", "acceleration") == -9.81
    assert parse_quantity(0, "angle") == 0.0 and parse_quantity("0", "mass") == 0.0


@pytest.mark.parametrize("value, dimension, match", [
    ("5 m", "mass", r'expected a mass \(e\.g\. "304 kg" or "670 lbm"\), got "5 m" \(a length\)'),
    (0.1, "angle", r'0\.1 needs a unit: write an angle such as "0\.1 deg"'),
    ("0.1", "angle", r'"0\.1" needs a unit'),
    (5, "mass", r"5 needs a unit.*only an exact 0"),
    ("3 foo", "mass", r'cannot read "3 foo" as a mass.*e\.g\. "304 kg"'),
    ("kg", "mass", r'"kg" has no number'),
    ("1 Hz", "angular_rate", r"Hz is ambiguous"),
    ("1 percent", "angle", r"expected an angle"),
    ("1e999 kg", "mass", r"not a finite number"),
    (True, "mass", r"expected a mass.*got true"),
])
def test_parse_quantity_errors(value, dimension, match):
    """Oracle: the message rules of problems/README.md (file, key, rule, value, fix)."""
    with pytest.raises(ProblemError, match=match) as err:
        parse_quantity(value, dimension, path="problems/x.yaml", key="vehicle.mass")
    assert str(err.value).startswith("problems/x.yaml: vehicle.mass: ")
    assert err.value.path == "problems/x.yaml" and err.value.key == "vehicle.mass"


def test_format_quantity():
    """Oracle: hand conversion and rounding."""
    assert format_quantity(math.radians(0.1), "deg") == "0.1 deg"
    assert format_quantity(120 * RPM, "rpm") == "120 rpm"
    assert format_quantity(17300.0, "kN") == "17.3 kN"
    assert format_quantity(0.0005, "mm") == "0.5 mm"
    assert format_quantity(0.0, "deg") == "0 deg"
    assert format_quantity(1.23456e-6, "m", digits=3) == "1.23e-06 m"
    assert to_unit(to_si(3.0, "slug*ft^2"), "kg*m^2") == pytest.approx(3 * SLUG_FT2, rel=REL)
    assert DISPLAY_UNITS["spin_rate"] == "rpm" and DISPLAY_UNITS["thrust_offset"] == "mm"
    assert DISPLAY_UNITS["angle"] == "deg" and DISPLAY_UNITS["angular_rate"] == "deg/s"


# ------------------------------------------------------------------------------------------
# accepted forms


def test_unit_system_equivalence():
    """Oracle: unit-system equivalence. The scout stage written in slug/ft/lbf/lbm/in/rev/min
    (converted by hand with exact factors) loads to the same SI vehicle as the SI file."""
    si = problem_from_dict(scout_data())
    imperial = scout_data(
        vehicle__burn_time="0.5 min",
        vehicle__thrust=f"{17300 / LBF!r} lbf",
        vehicle__mass=[f"{304.3 / LBM!r} lbm", f"{97.5 / SLUG!r} slug"],
        vehicle__roll_inertia=[f"{8.8 / SLUG_FT2!r} slug*ft^2", f"{2.8 / SLUG_FT2!r} slug*ft^2"],
        vehicle__transverse_inertia=[f"{79 / SLUG_FT2!r} slug * ft**2", f"{25 / SLUG_FT2!r} slug*ft^2"],
        vehicle__nozzle_distance=f"{0.9 / INCH!r} in",
        vehicle__nozzle_exit_radius=f"{0.15 / FT!r} ft",
        vehicle__initial_speed=f"{4850 / FT!r} ft/s",
        disturbances={"thrust_misalignment": f"{math.radians(0.1)!r} rad", "thrust_offset": "0 in"},
        spin_rate="2 rev/s",
    )
    imp = problem_from_dict(imperial)
    for name in ("burn_time", "initial_speed", "nozzle_exit_radius"):
        assert getattr(imp.vehicle, name) == pytest.approx(getattr(si.vehicle, name), rel=REL), name
    for name in ("thrust", "mass", "roll_inertia", "transverse_inertia", "nozzle_distance"):
        a, b = getattr(imp.vehicle, name), getattr(si.vehicle, name)
        assert a.times == pytest.approx(b.times, rel=REL) and a.values == pytest.approx(b.values, rel=REL), name
    assert imp.spin_rate == pytest.approx(si.spin_rate, rel=REL)
    assert imp.disturbances.thrust_misalignment.value == pytest.approx(
        si.disturbances.thrust_misalignment.value, rel=REL)


def test_profile_forms():
    """Oracle: the three documented forms map to Profile.constant, Profile.linear, Profile(t, v)."""
    p = problem_from_dict(scout_data(vehicle__thrust={"table": [["0 s", "15 kN"], ["10 s", "18 kN"],
                                                           ["0.5 min", "16 kN"]]}))
    v = p.vehicle
    assert v.thrust == Profile((0.0, 10.0, 30.0), (15e3, 18e3, 16e3))
    assert v.mass == Profile.linear(304.3, 97.5, 30.0)
    assert v.nozzle_distance == Profile.constant(0.9)
    assert v.thrust(5.0) == pytest.approx(16.5e3)
    assert v.jet_damping == "none" and v.jet_damping_coefficient is None


def test_table_may_extend_past_burnout():
    """Oracle: rule 'last time >= burn time'."""
    p = problem_from_dict(scout_data(vehicle__thrust={"table": [["0 s", "15 kN"], ["40 s", "16 kN"]]}))
    assert p.vehicle.thrust.times == (0.0, 40.0)


@pytest.mark.parametrize("raw, expected", [
    ("3.8 N*m*s", Profile.constant(3.8)),
    (["4 N*m*s", "2 N*m*s"], Profile.linear(4.0, 2.0, 30.0)),
    ({"table": [["0 s", "4 N*m*s"], ["30 s", "1 N*m*s"]]}, Profile((0.0, 30.0), (4.0, 1.0))),
])
def test_jet_damping_coefficient_forms(raw, expected):
    """Oracle: documented mapping jet_damping quantity -> Vehicle(jet_damping='coefficient')."""
    v = problem_from_dict(scout_data(vehicle__jet_damping=raw)).vehicle
    assert v.jet_damping == "coefficient" and v.jet_damping_coefficient == expected


def test_jet_damping_named_models():
    """Oracle: documented closed set none | mass_flow (YAML's bare none arrives as None)."""
    for raw in ("none", None, False):
        assert problem_from_dict(scout_data(vehicle__jet_damping=raw)).vehicle.jet_damping == "none"
    v = problem_from_dict(scout_data(vehicle__jet_damping="mass_flow")).vehicle
    assert v.jet_damping == "mass_flow" and v.nozzle_exit_radius == 0.15
    assert problem_from_dict(scout_data(vehicle__jet_damping=DELETE)).vehicle.jet_damping == "none"


def test_disturbance_forms():
    """Oracle: the documented scalar and {value, azimuth} forms; absent means zero."""
    p = problem_from_dict(scout_data(disturbances={
        "thrust_misalignment": {"value": "0.1 deg", "azimuth": "90 deg"},
        "initial_pitch_rate": "0.5 deg/s",
        "thrust_offset": "0.5 mm",
    }))
    d = p.disturbances
    assert d.thrust_misalignment == Disturbance(0.1 * DEG, 90 * DEG)
    assert d.initial_pitch_rate == Disturbance(0.5 * DEG, 0.0)
    assert d.thrust_offset.value == pytest.approx(5e-4)
    assert d.principal_axis_misalignment == Disturbance()
    assert problem_from_dict(scout_data(disturbances=DELETE)).disturbances == Disturbances()
    assert problem_from_dict(scout_data(disturbances=None)).disturbances == Disturbances()


@pytest.mark.parametrize("raw, expected", [
    (False, (0.0, 0.0, 0.0)),
    (None, (0.0, 0.0, 0.0)),
    ("off", (0.0, 0.0, 0.0)),
    (["0 m/s^2", 0, "-9.81 m/s^2"], (0.0, 0.0, -9.81)),
    ({"vector": [0, 0, -9.81], "unit": "m/s^2"}, (0.0, 0.0, -9.81)),
    ({"vector": [0, 0, -32.174], "unit": "ft/s^2"}, (0.0, 0.0, -32.174 * FT)),
])
def test_gravity_forms(raw, expected):
    """Oracle: the documented gravity forms, ft/s^2 converted by hand."""
    g = problem_from_dict(scout_data(gravity=raw)).gravity
    assert g == pytest.approx(expected, rel=REL)


def test_gravity_from_yaml_text():
    """Oracle: the YAML spellings in problems/README.md parse as documented."""
    for text, z in (("gravity: off", 0.0), ("gravity: [0 m/s^2, 0 m/s^2, -9.81 m/s^2]", -9.81),
                    ("gravity: {vector: [0, 0, -9.81], unit: m/s^2}", -9.81)):
        assert problem_from_dict(scout_data(gravity=yaml.safe_load(text)["gravity"])).gravity[2] == z
    assert problem_from_dict(scout_data(gravity=DELETE)).gravity == (0.0, 0.0, 0.0)


def test_design_block_and_defaults():
    """Oracle: documented defaults of the design block."""
    p = problem_from_dict(scout_data(design=dict(MIN_SPIN), spin_rate=DELETE))
    d = p.design
    assert (d.find, d.combine, d.surrogate, d.verify, d.budget, d.spin_cost) == (
        "min_spin_rate", "worst_case", "linear", True, {}, 1.0)
    assert d.pointing_tolerance == pytest.approx(0.5 * DEG)
    assert d.spin_rate_range == pytest.approx((20 * RPM, 400 * RPM)) == DEFAULT_SPIN_RATE_RANGE
    assert p.spin_rate == d.spin_rate_range[1]  # no spin_rate: the top of the search range
    b = problem_from_dict(scout_data(design={**BUDGET, "budget": {
        "thrust_misalignment": {"min": "0.01 deg", "max": "0.5 deg", "weight": 2},
        "thrust_offset": {"fixed": "0.5 mm"}, "initial_pitch_rate": "0.5 deg/s"},
        "combine": "rss", "surrogate": "r110", "verify": False, "spin_cost": 0})).design
    assert b.budget["thrust_misalignment"] == BudgetItem(min=0.01 * DEG, max=0.5 * DEG, weight=2.0)
    assert b.budget["thrust_offset"] == BudgetItem(fixed=pytest.approx(5e-4))
    assert b.budget["initial_pitch_rate"] == BudgetItem(fixed=pytest.approx(0.5 * DEG))
    assert (b.combine, b.surrogate, b.verify, b.spin_cost) == ("rss", "r110", False, 0.0)


def test_with_spin_rate_reads_a_spin_as_the_file_does(scout, problems_dir):
    """Oracle: the problem file. The Scout-like file with its spin rate rewritten to 200 rpm, read
    by load's own path, gives the spin that with_spin_rate gets from "200 rpm", from a pint
    Quantity and from 200 * RPM, bit for bit; the rest of the problem is the file's; a spin the
    file would refuse is refused, naming the argument."""
    from spinopt.errors import SpinoptError
    from spinopt.units import registry

    data = yaml.safe_load((problems_dir / "scout_like.yaml").read_text())
    data["spin_rate"] = "200 rpm"
    from_file = problem_from_dict(data, "scout_200.yaml")
    for given in ("200 rpm", registry().Quantity(200, "rpm"), 200 * RPM):
        faster = scout.with_spin_rate(given)
        assert faster.spin_rate == from_file.spin_rate
        assert faster.vehicle == from_file.vehicle and faster.disturbances == from_file.disturbances
    assert scout.spin_rate == load_problem(problems_dir / "scout_like.yaml").spin_rate  # frozen
    with pytest.raises(SpinoptError, match=">= 0 rad/s") as exc:
        scout.with_spin_rate(-1.0)
    assert exc.value.argument == "spin_rate"


def test_examples_load(problems_dir):
    """Oracle: docs/provenance.md (the values each example is built from): every example loads,
    states in source that it is an estimate, not R-110's tables."""
    files = sorted(problems_dir.glob("*.yaml"))
    assert {f.name for f in files} >= {"scout_like.yaml", "spherical_motor.yaml", "scout_min_spin.yaml",
                                       "scout_budget.yaml", "scout_infeasible.yaml"}
    for f in files:
        p = load_problem(f)
        assert "estimates" in p.source and "NOT R-110" in p.source and p.description, f.name
        assert p.path == str(f)
    assert load_problem(problems_dir / "scout_budget.yaml").design.find == "budget"
    assert load_problem(problems_dir / "scout_infeasible.yaml").design.pointing_tolerance == pytest.approx(0.2 * DEG)


def test_example_values(scout, spherical):
    """Oracle: docs/provenance.md (Scout-like stage; R-110's spherical-motor I_x/I 0.82 -> 0.32)."""
    v = scout.vehicle
    assert (v.burn_time, v.thrust(0.0), v.mass(0.0), v.mass(30.0)) == (30.0, 17300.0, 304.3, 97.5)
    assert v.initial_speed == 4850.0 and v.jet_damping == "none"
    assert scout.spin_rate == pytest.approx(120 * RPM) and scout.gravity == (0.0, 0.0, 0.0)
    assert scout.disturbances.active() == ("thrust_misalignment",) and scout.design is None
    lo, hi = spherical.vehicle.inertia_ratio_range()
    assert hi == pytest.approx(0.82, abs=0.005) and lo == pytest.approx(0.32, abs=0.005)
    assert 40 <= spherical.vehicle.mass(30.0) <= 60


# ------------------------------------------------------------------------------------------
# validation rules (each test matches the message the rule promises)


def test_yaml_syntax_error_has_line(tmp_path):
    """Oracle: the file's own line numbering (the error is on line 3)."""
    f = tmp_path / "bad.yaml"
    f.write_text("name: x\nsource: y\nvehicle: [1, 2\nspin_rate: 3 rpm\n")
    with pytest.raises(ProblemError, match=r"bad\.yaml: line \d+, column \d+: YAML syntax error"):
        load_problem(f)
    f.write_text("name: x\nsource: y\n  vehicle: 1\n")
    with pytest.raises(ProblemError, match=r"line 3, column \d+: YAML syntax error"):
        load_problem(f)


def test_duplicate_key_and_missing_file(tmp_path):
    """Oracle: rule 'no key silently ignored' (a duplicate would overwrite)."""
    f = tmp_path / "dup.yaml"
    f.write_text("name: a\nsource: b\nname: c\n")
    with pytest.raises(ProblemError, match=r'line 3.*duplicate key "name" \(first given on line 1\)'):
        load_problem(f)
    with pytest.raises(ProblemError, match=r"nope\.yaml: cannot read the problem file"):
        load_problem(tmp_path / "nope.yaml")
    f.write_text("# nothing\n")
    with pytest.raises(ProblemError, match="empty"):
        load_problem(f)
    with pytest.raises(ProblemError, match="must be a mapping with keys name, source"):
        problem_from_dict([1, 2])


@pytest.mark.parametrize("changes, match", [
    ({"spin_rat": "1 rpm"}, r'problems/x\.yaml: spin_rat: unknown key "spin_rat" \(did you mean '
                            r'"spin_rate"\?\); valid keys here: name, source, description'),
    ({"vehicle__mas": "1 kg"}, r'vehicle\.mas: unknown key "mas" \(did you mean "mass"\?\); valid keys '
                               r'here: burn_time, thrust, mass'),
    ({"disturbances__thrust_misaligment": "1 deg"}, r'did you mean "thrust_misalignment"'),
    ({"disturbances__thrust_misalignment": {"value": "1 deg", "azimut": "0 deg"}},
     r'disturbances\.thrust_misalignment\.azimut: unknown key.*valid keys here: value, azimuth, note'),
    ({"vehicle__thrust": {"tabel": []}}, r'vehicle\.thrust\.tabel: unknown key.*"table"'),
    ({"design": {**MIN_SPIN, "tolerance": "1 deg"}}, r'design\.tolerance: unknown key.*valid keys here: find'),
    ({"design": {**BUDGET, "budget": {"thrust_misalignment": {"maximum": "1 deg"}}}},
     r'design\.budget\.thrust_misalignment\.maximum: unknown key.*valid keys here: min, max, weight, fixed'),
    ({"design": {**BUDGET, "budget": {"spin": {"max": "1 deg"}}}},
     r'design\.budget\.spin: unknown key.*valid keys here: thrust_misalignment'),
    ({"gravity": {"vector": [0, 0, 1], "units": "m/s^2"}}, r'gravity\.units: unknown key.*"unit"'),
])
def test_unknown_keys(changes, match):
    """Oracle: problems/README.md, Keys (unknown keys are errors, the valid ones listed)."""
    raises(match, **changes)


@pytest.mark.parametrize("changes, match", [
    ({"name": DELETE}, r"^problems/x\.yaml: name: every problem needs a name"),
    ({"source": " "}, r"source: must be a non-empty text"),
    ({"vehicle": DELETE}, r'vehicle: missing required key "vehicle"'),
    ({"vehicle__thrust": DELETE}, r'vehicle\.thrust: missing required key "thrust"; required here: burn_time'),
    ({"spin_rate": DELETE}, r'spin_rate: missing required key "spin_rate"'),
    ({"disturbances__thrust_misalignment": {"azimuth": "0 deg"}}, r'thrust_misalignment\.value: missing'),
    ({"design": {"find": "min_spin_rate"}}, r'design\.pointing_tolerance: missing required key'),
    ({"vehicle": [1]}, r"vehicle: must be a mapping with keys burn_time"),
])
def test_missing_keys(changes, match):
    """Oracle: the required keys of problems/README.md."""
    raises(match, **changes)


@pytest.mark.parametrize("changes, match", [
    ({"vehicle__mass": "5 m"}, r'vehicle\.mass: expected a mass \(e\.g\. "304 kg" or "670 lbm"\), got "5 m" \(a length\)'),
    ({"vehicle__mass": ["304 kg", "5 m"]}, r'vehicle\.mass\[1\]: expected a mass'),
    ({"vehicle__thrust": {"table": [["0 kg", "1 kN"], ["30 s", "1 kN"]]}}, r'thrust\.table\[0\]\[0\]: expected a time'),
    ({"vehicle__roll_inertia": "5 kg"}, r"expected a moment of inertia.*\(a mass\)"),
    ({"vehicle__jet_damping": "3 N*m"}, r"vehicle\.jet_damping: expected a damping coefficient"),
    ({"spin_rate": "120 deg"}, r"spin_rate: expected an angular rate"),
    ({"spin_rate": "2 Hz"}, r"spin_rate: .*Hz is ambiguous"),
    ({"disturbances__thrust_misalignment": 0.1}, r"thrust_misalignment: 0\.1 needs a unit"),
    ({"disturbances__initial_pitch_rate": "0.5 deg"}, r"initial_pitch_rate: expected an angular rate"),
    ({"vehicle__burn_time": "30 sec0nds"}, r'burn_time: cannot read "30 sec0nds" as a time'),
    ({"gravity": ["0 m/s^2", "0 m/s^2", "9.81 m"]}, r"gravity\[2\]: expected an acceleration"),
    ({"gravity": {"vector": [0, 0, -9.81], "unit": "m/s"}}, r"gravity\.unit: expected an acceleration"),
    ({"gravity": {"vector": [0, "0", -9.81], "unit": "m/s^2"}}, r"gravity\.vector: must be three plain numbers"),
    ({"gravity": True}, r"gravity: must be off, a list of three accelerations"),
    ({"gravity": [0, 0]}, r"gravity: must be off"),
])
def test_wrong_dimension_or_form(changes, match):
    """Oracle: the dimension table of spinopt.units (each key has one dimension)."""
    raises(match, **changes)


@pytest.mark.parametrize("changes, match", [
    ({"vehicle__burn_time": "0 s"}, r"vehicle\.burn_time: burn time must be positive, got 0 s; give"),
    ({"vehicle__burn_time": "-30 s"}, r"burn time must be positive, got -30 s"),
    ({"vehicle__thrust": "-1 kN"}, r"vehicle\.thrust: thrust must be positive, got -1 kN"),
    ({"vehicle__thrust": {"table": [["0 s", "1 kN"], ["10 s", "0 kN"], ["30 s", "1 kN"]]}},
     r"thrust must be positive, got 0 kN at t = 10 s"),
    ({"vehicle__mass": ["304.3 kg", "-1 kg"]}, r"vehicle\.mass: mass must be positive, got -1 kg at t = 30 s"),
    ({"vehicle__roll_inertia": ["0 kg*m^2", "2.8 kg*m^2"]}, r"roll inertia I_x must be positive, got 0 kg\*m\^2 at t = 0 s"),
    ({"vehicle__transverse_inertia": "-79 kg*m^2"}, r"transverse inertia I must be positive"),
    ({"vehicle__nozzle_distance": "0 m"}, r"nozzle distance \(cg to nozzle exit\) must be positive, got 0 m.*aft of the cg"),
    ({"vehicle__initial_speed": "0 m/s"}, r"initial speed must be positive, got 0 m/s"),
    ({"vehicle__nozzle_exit_radius": "-0.1 m"}, r"nozzle exit radius must be zero or positive"),
    ({"spin_rate": "-120 rpm"}, r"spin_rate: must not be negative, got -120 rpm"),
])
def test_non_positive(changes, match):
    """Oracle: physical positivity rules of problems/README.md."""
    raises(match, **changes)


def test_burnout_mass_rule():
    """Oracle: the example message of problems/README.md for a stage that gains mass."""
    raises(r"problems/x\.yaml: vehicle\.mass: burnout mass 310 kg exceeds ignition mass 304 kg",
           vehicle__mass=["304 kg", "310 kg"])
    raises(r"burnout mass 304 kg equals ignition mass 304 kg", vehicle__mass="304 kg")


def test_roll_inertia_triangle_inequality():
    """Oracle: rigid body I_x <= I_y + I_z = 2 I (checked at every breakpoint of both tables)."""
    raises(r"vehicle\.roll_inertia: roll inertia I_x = 60 kg\*m\^2 exceeds twice the transverse inertia, "
           r"2 I = 50 kg\*m\^2, at t = 30 s; a rigid body has I_x <= I_y \+ I_z = 2 I",
           vehicle__roll_inertia=["8.8 kg*m^2", "60 kg*m^2"])
    raises(r"I_x = 40 kg\*m\^2 exceeds.*at t = 10 s", vehicle__roll_inertia={
        "table": [["0 s", "8 kg*m^2"], ["10 s", "40 kg*m^2"], ["30 s", "2 kg*m^2"]]},
        vehicle__transverse_inertia=["20 kg*m^2", "10 kg*m^2"])
    # I_x = 2 I exactly (a thin disc) is allowed
    problem_from_dict(scout_data(vehicle__roll_inertia=["158 kg*m^2", "50 kg*m^2"]))


@pytest.mark.parametrize("table, match", [
    ([["0 s", "15 kN"], ["10 s", "18 kN"], ["10 s", "16 kN"], ["30 s", "16 kN"]],
     r"vehicle\.thrust\.table: times must increase strictly, but row 2 has 10 s after 10 s"),
    ([["0 s", "15 kN"], ["20 s", "18 kN"], ["10 s", "16 kN"]], r"times must increase strictly"),
    ([["1 s", "15 kN"], ["30 s", "16 kN"]], r"the first time must be 0 s \(ignition\), got 1 s"),
    ([["0 s", "15 kN"], ["20 s", "16 kN"]], r"the table ends at 20 s, before burnout at 30 s; extend it"),
    ([["0 s", "15 kN"]], r"must be a list of at least two \[time, value\] rows"),
    ([["0 s", "15 kN"], ["30 s"]], r"thrust\.table\[1\]: each row must be a pair \[time, value\]"),
])
def test_table_rules(table, match):
    """Oracle: table rules of problems/README.md (cover [0, burn_time], strictly increasing)."""
    raises(match, vehicle__thrust={"table": table})


def test_pair_rule():
    """Oracle: a pair is exactly [ignition, burnout]."""
    raises(r"vehicle\.mass: must be a pair \[ignition, burnout\]", vehicle__mass=["1 kg", "2 kg", "3 kg"])


@pytest.mark.parametrize("changes, match", [
    ({"disturbances__thrust_misalignment": "10 deg"},
     r"thrust_misalignment: 10 deg is too large: spinopt is a small-angle study.*below 10 deg"),
    ({"disturbances__principal_axis_misalignment": {"value": "0.2 rad"}},
     r"principal_axis_misalignment\.value: 11\.46 deg is too large"),
    ({"design": {**BUDGET, "budget": {"thrust_misalignment": {"max": "12 deg"}}}},
     r"design\.budget\.thrust_misalignment\.max: 12 deg is too large"),
    ({"disturbances__thrust_misalignment": "-0.1 deg"},
     r"thrust_misalignment: magnitude must not be negative, got -0\.1 deg; .*azimuth"),
    ({"disturbances__thrust_offset": "-1 mm"}, r"thrust_offset: magnitude must not be negative, got -1 mm"),
    ({"disturbances__initial_pitch_rate": {"value": "-0.5 deg/s"}}, r"must not be negative, got -0\.5 deg/s"),
    ({"design": {**BUDGET, "budget": {"thrust_offset": {"min": "-1 mm"}}}}, r"budget\.thrust_offset\.min: magnitude must not be negative"),
])
def test_magnitude_rules(changes, match):
    """Oracle: small-angle limit (10 deg) and non-negative magnitudes of problems/README.md."""
    raises(match, **changes)
    problem_from_dict(scout_data(disturbances__thrust_misalignment="9.9 deg"))  # just below is fine


@pytest.mark.parametrize("changes, match", [
    ({"vehicle__jet_damping": "massflow"},
     r'vehicle\.jet_damping: must be none, mass_flow or a damping coefficient such as "3\.8 N\*m\*s".*'
     r'got "massflow" \(did you mean "mass_flow"\?\)'),
    ({"vehicle__jet_damping": True}, r"vehicle\.jet_damping: expected a damping coefficient"),
    ({"design": {**MIN_SPIN, "find": "min_spin"}},
     r'design\.find: must be one of min_spin_rate, budget, spin_and_budget, aim; got "min_spin" \(did you mean "min_spin_rate"\?\)'),
    ({"design": {**MIN_SPIN, "combine": "worst"}}, r'design\.combine: must be one of worst_case, rss, probability; got "worst"'),
    ({"design": {**MIN_SPIN, "surrogate": "R110"}}, r'design\.surrogate: must be one of linear, r110; got "R110" \(did you mean "r110"\?\)'),
    ({"design": {**MIN_SPIN, "verify": "yes please"}}, r"design\.verify: must be true or false"),
])
def test_closed_option_sets(changes, match):
    """Oracle: problems/README.md, rule 10 (closed option sets list their choices)."""
    raises(match, **changes)


def test_mass_flow_needs_exit_radius():
    """Oracle: rule 'mass_flow requires nozzle_exit_radius' (c' = mdot (l^2 + r_n^2/4) + dI/dt)."""
    raises(r"vehicle\.jet_damping: mass_flow needs vehicle\.nozzle_exit_radius",
           vehicle__jet_damping="mass_flow", vehicle__nozzle_exit_radius=DELETE)
    v = problem_from_dict(scout_data(vehicle__jet_damping="mass_flow", vehicle__nozzle_exit_radius=0)).vehicle
    assert v.nozzle_exit_radius == 0.0  # an explicit 0 is R-110's point-exit form


@pytest.mark.parametrize("design, match", [
    ({**BUDGET, "budget": {"thrust_misalignment": {"min": "0.5 deg", "max": "0.1 deg"}}},
     r"design\.budget\.thrust_misalignment: min 0\.5 deg exceeds max 0\.1 deg; swap them"),
    ({**BUDGET, "budget": {"thrust_offset": {"fixed": "0.5 mm", "max": "1 mm"}}},
     r"design\.budget\.thrust_offset: fixed cannot be combined with min or max"),
    ({**BUDGET, "budget": {"thrust_offset": {"max": "1 mm", "weight": 0}}},
     r"design\.budget\.thrust_offset\.weight: must be a plain number > 0; got 0"),
    ({**BUDGET, "budget": {}}, r"design\.budget: find: budget needs a non-empty budget"),
    ({**BUDGET, "find": "spin_and_budget", "budget": None}, r"find: spin_and_budget needs a non-empty budget"),
    ({**MIN_SPIN, "budget": BUDGET["budget"]}, r"design\.budget: is used only by find: budget or spin_and_budget"),
    ({**MIN_SPIN, "spin_rate_range": ["400 rpm", "20 rpm"]},
     r"design\.spin_rate_range: needs 0 < low < high; got \[400 rpm, 20 rpm\]"),
    ({**MIN_SPIN, "spin_rate_range": [0, "20 rpm"]}, r"needs 0 < low < high; got \[0 rpm, 20 rpm\]"),
    ({**MIN_SPIN, "spin_rate_range": []}, r"design\.spin_rate_range: must be a pair \[low, high\]"),
    ({**MIN_SPIN, "pointing_tolerance": "0 deg"}, r"design\.pointing_tolerance: must be positive, got 0 deg"),
    ({**MIN_SPIN, "pointing_tolerance": "-0.5 deg"}, r"must be positive, got -0\.5 deg"),
    ({**MIN_SPIN, "pointing_tolerance": 0.5}, r"pointing_tolerance: 0\.5 needs a unit"),
    ({**MIN_SPIN, "spin_cost": -1}, r"design\.spin_cost: must be a plain number >= 0; got -1"),
])
def test_design_rules(design, match):
    """Oracle: the design-block rules of problems/README.md."""
    raises(match, design=design)
