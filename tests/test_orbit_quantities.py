"""The registry of orbit quantities (``spinopt.orbit_quantities``) against independent truths.

Oracles: pint's unit conversions and dimensionalities (the factors and dimensions written in the
registry); the element function's outputs against ``orbital_elements`` on a generic orbit (each
quantity's smooth row is the right output); the invariants of the wrap (a whole turn changes
nothing, the range is (-pi, pi], the float and array paths agree); and the consumers' choices
of quantities against each other (what the file reader bounds, the Monte Carlo measures).
"""

import math

import numpy as np
import pytest
import yaml

from spinopt.models import orbit
from spinopt.montecarlo.orbit import QUANTITIES as MONTE_CARLO_QUANTITIES
from spinopt.orbit_quantities import (
    ORBIT_QUANTITIES, OrbitalElements, OrbitDeviation, full_turn, half_turn,
)
from spinopt.problem import problem_from_dict
from spinopt.trajectory_spec import AIM_TARGETS, ORBIT_TOLERANCE_QUANTITIES
from spinopt.units import DIMENSIONS, Q_, parse_quantity

QUANTITIES = list(ORBIT_QUANTITIES.values())
MU, R0 = 3.986004418e14, 7.078e6
VC = math.sqrt(MU / R0)
# An inclined, eccentric, prograde orbit away from every degenerate case (circular, equatorial)
STATE = np.array([R0, 2e5, -3e5, 150.0, 1.05 * VC * math.cos(0.6), 1.05 * VC * math.sin(0.6)])


@pytest.mark.parametrize("q", QUANTITIES, ids=lambda q: q.name)
def test_factor_is_pints_conversion_from_si_to_the_display_unit(q):
    """Oracle: pint converts one SI unit to the display unit by the registry's factor."""
    if q.si_unit == "1":
        assert q.display_unit == "" and q.factor == 1.0
        return
    assert Q_(1.0, q.si_unit).to(q.display_unit).magnitude == pytest.approx(q.factor, rel=1e-15)


@pytest.mark.parametrize("q", [q for q in QUANTITIES if q.dimension is not None], ids=lambda q: q.name)
def test_file_reader_reads_the_display_unit_back_by_the_factor(q):
    """Oracle: the problem reader (pint) reads "1 <display unit>" in the quantity's dimension as
    1 / factor in SI, and the SI unit has that dimension's dimensionality."""
    assert parse_quantity(f"1 {q.display_unit}", q.dimension) * q.factor == pytest.approx(1.0, rel=1e-15)
    assert q.angle == (q.dimension == "angle")
    if not q.angle:  # pint holds angles dimensionless: they are told apart by their unit
        assert Q_(1.0, q.si_unit).dimensionality == Q_(DIMENSIONS[q.dimension][1]).dimensionality


def test_records_have_one_field_per_quantity_and_their_keys():
    """Invariant: OrbitalElements and OrbitDeviation hold exactly the registry's quantities (in
    its order), and their plain data is each quantity's --json key."""
    fields = [f for f in OrbitalElements.__dataclass_fields__ if f not in ("body", "notes")]
    assert fields == list(ORBIT_QUANTITIES)
    assert [f for f in OrbitDeviation.__dataclass_fields__ if f != "notes"] == list(ORBIT_QUANTITIES)
    e = orbit.orbital_elements(STATE[:3], STATE[3:])
    assert set(e.to_dict()) == {q.json_key for q in QUANTITIES} | {"notes", "body"}
    for q in QUANTITIES:
        value = getattr(e, q.name)
        assert e.to_dict()[q.json_key] == (None if value is None else pytest.approx(value * q.factor, rel=1e-15))


def test_each_smooth_row_is_the_quantity_in_the_element_function():
    """Independent path: each quantity's ``row`` of ``element_function`` equals the value
    ``orbital_elements`` gives on a generic orbit (angles of orientation there in [0, 2 pi))."""
    outputs = dict(zip(orbit.SMOOTH_ELEMENT_NAMES, orbit.element_function()(STATE[:3], STATE[3:])))
    e = orbit.orbital_elements(STATE[:3], STATE[3:])
    rows = [q for q in QUANTITIES if q.row is not None]
    assert {"period", "true_longitude", "longitude_of_perigee"} == set(ORBIT_QUANTITIES) - {q.name for q in rows}
    for q in rows:
        value = float(outputs[q.row])
        want = getattr(e, q.name)
        assert (full_turn(value) if q.orientation else value) == pytest.approx(want, rel=1e-12, abs=1e-12), q.name


@pytest.mark.parametrize("q", [q for q in QUANTITIES if q.orientation], ids=lambda q: q.name)
def test_wrap_of_an_orientation_angle_ignores_whole_turns(q):
    """Invariants: wrap(x + k turns) == wrap(x); the result is in (-pi, pi] and differs from x by
    whole turns; a float gives a float and an array the same values elementwise."""
    x = np.array([-7.0, -math.pi, -1e-9, 0.0, 1e-9, 1.0, math.pi, 3.5, 20.0])
    wrapped = q.wrap(x)
    assert isinstance(wrapped, np.ndarray)
    assert np.all((wrapped > -math.pi) & (wrapped <= math.pi))
    turns = (x - wrapped) / (2.0 * math.pi)
    assert turns == pytest.approx(np.round(turns), abs=1e-12)
    for k in (-3, -1, 1, 2):
        assert q.wrap(x + 2.0 * math.pi * k) == pytest.approx(wrapped, abs=1e-12)
    floats = [q.wrap(float(v)) for v in x]
    assert all(isinstance(v, float) for v in floats) and floats == list(wrapped)
    assert q.wrap(math.radians(359.0) - math.radians(1.0)) == pytest.approx(math.radians(-2.0), abs=1e-15)


def test_wrap_leaves_other_quantities_alone_and_the_turns_are_in_range():
    """Invariant: a quantity that is not an angle of orientation takes differences as they are
    (an inclination, a flight-path angle too); full_turn is in [0, 2 pi), half_turn in (-pi, pi]."""
    x = np.array([-7.0, -1.0, 0.0, 4.0, 100.0])
    for q in QUANTITIES:
        if not q.orientation:
            assert q.wrap(x) is x and q.wrap(-7.0) == -7.0
    for a in list(x) + [2.0 * math.pi, -2.0 * math.pi, -1e-300]:
        assert 0.0 <= full_turn(a) < 2.0 * math.pi and -math.pi < half_turn(a) <= math.pi
    assert np.array_equal(full_turn(x), [full_turn(float(v)) for v in x])


def test_what_the_file_bounds_is_what_the_monte_carlo_measures():
    """Invariant: every quantity an orbit tolerance may bound is a column of the Monte Carlo and
    vice versa (a bound on a quantity without a column could not be checked), and the aim
    targets are exactly the quantities with an aim scale and tolerance."""
    assert set(ORBIT_TOLERANCE_QUANTITIES) == set(MONTE_CARLO_QUANTITIES)
    assert all(ORBIT_TOLERANCE_QUANTITIES[k] is ORBIT_QUANTITIES[k] for k in ORBIT_TOLERANCE_QUANTITIES)
    assert set(AIM_TARGETS) == {q.name for q in QUANTITIES if q.aim_scale is not None}
    assert all((q.aim_scale is None) == (q.aim_tolerance is None) for q in QUANTITIES)


def test_file_reader_accepts_every_tolerance_quantity_in_its_display_unit(problems_dir):
    """Oracle: pint, through the problem reader: a bound of 0.5 in each quantity's display unit
    is read as 0.5 / factor in SI (the eccentricity a plain number)."""
    with open(problems_dir / "scout_injection_monte_carlo.yaml") as f:
        data = yaml.safe_load(f)
    tolerance = {name: {"max_deviation": 0.5 if q.dimension is None else f"0.5 {q.display_unit}"}
                 for name, q in ORBIT_TOLERANCE_QUANTITIES.items()}
    data["monte_carlo"] = {**data["monte_carlo"], "orbit_tolerance": tolerance}
    bounds = problem_from_dict(data, "test.yaml").monte_carlo.orbit_tolerance.bounds
    assert list(bounds) == list(ORBIT_TOLERANCE_QUANTITIES)
    for name, b in bounds.items():
        assert b.max_deviation * ORBIT_QUANTITIES[name].factor == pytest.approx(0.5, rel=1e-15), name
