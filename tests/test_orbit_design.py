"""Designs to an orbit tolerance (issue 18): design.orbit_tolerance with find: min_spin_rate and
budget, worst case and combine: probability, each checked by an independent method: closed-form
two-body relations, azimuth sweeps of the orbit-aware 6-DOF written here, and the Monte Carlo's
own Clopper-Pearson miss probability."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from spinopt.backend import Backend
from spinopt.design import solve
from spinopt.design.orbit_design import ACTIVE_RTOL
from spinopt.design.orbit_flights import first_tolerance
from spinopt.design.requirements import requirements
from spinopt.errors import ProblemError
from spinopt.models.injection import undisturbed_state
from spinopt.models.orbit import orbital_elements, resolve_body
from spinopt.models.sixdof import sixdof_model
from spinopt.models.sixdof_fields import field_of, ignition_row
from spinopt.montecarlo.orbit import orbit_columns
from spinopt.problem import load_problem
from spinopt.status import Status
from spinopt.units import RPM
from spinopt.vehicle import Disturbance, Disturbances


def _with_design(problems_dir, tmp_path, name: str, design: str, source="scout_injection.yaml"):
    path = tmp_path / name
    path.write_text((problems_dir / source).read_text() + design)
    return path


def _sweep(problem, spin, magnitudes: dict, azimuths: np.ndarray):
    """The orbit columns of flights at ``spin`` with the disturbances ``magnitudes`` [SI] at each
    row of ``azimuths`` (k, len(magnitudes)) [rad]: the orbit-aware 6-DOF batch called directly."""
    model = sixdof_model(problem.vehicle, field_of(problem.trajectory), Backend(), "dp5_nonrolling")
    rows = np.array([Disturbances(**{n: Disturbance(m, float(a)) for (n, m), a in zip(magnitudes.items(), az)}
                                  ).params(spin) for az in azimuths])
    out = model.batch(rows, ignition=ignition_row(problem.trajectory), bucket=False)
    cols = orbit_columns(out.xf[:, :6], out.reference, problem.trajectory.body)
    cols["sigma"] = out.sigma
    return cols


def test_the_first_equivalent_tolerance_is_the_closed_form_tilt_that_reaches_the_perigee_bound(
        problems_dir, tmp_path):
    """Oracle: two-body closed form. Tilting the burnout velocity by tau keeps the speed and turns
    the flight-path angle by +-tau in the plane (out of it, the angle stays); the perigee radius is
    h^2 / mu / (1 + e), h = r v cos(gamma), e = sqrt(1 + 2 eps h^2 / mu^2): the tilt whose worse
    side reaches the bound, by a root find, against the design's bisection over the directions."""
    path = _with_design(problems_dir, tmp_path, "p.yaml",
                        "design: {find: min_spin_rate, orbit_tolerance: {perigee_altitude: {min: 680 km}}}\n")
    problem = load_problem(path)
    ref = undisturbed_state(problem)
    body = resolve_body("earth")
    r, v = np.linalg.norm(ref[:3]), np.linalg.norm(ref[3:])
    gamma0 = math.asin(float(ref[:3] @ ref[3:]) / (r * v))
    eps = 0.5 * v * v - body.mu / r

    def perigee(gamma):
        h = r * v * math.cos(gamma)
        e = math.sqrt(1.0 + 2.0 * eps * h * h / body.mu**2)
        return h * h / body.mu / (1.0 + e) - body.equatorial_radius
    tau = brentq(lambda t: min(perigee(gamma0 + t), perigee(gamma0 - t)) - 680e3, 1e-6, 0.2, xtol=1e-15)
    undisturbed = orbital_elements(ref[:3], ref[3:], "earth")
    got, slope = first_tolerance(requirements(problem, undisturbed), ref, "earth")
    # the directions are swept at 1.9 deg: the in-plane one is among them
    assert got == pytest.approx(tau, rel=1e-6)
    # the slope of log usage against log tau: between the first order (burnout flight-path angle
    # not 0 after the gravity turn) and the second (a horizontal burnout)

    def usage(t):
        return (perigee(gamma0) - min(perigee(gamma0 + t), perigee(gamma0 - t))) / (perigee(gamma0) - 680e3)
    assert slope == pytest.approx(math.log(usage(1.01 * tau) / usage(tau)) / math.log(1.01), rel=1e-4)
    assert 1.0 < slope < 2.0


def test_worst_case_min_spin_holds_the_perigee_bound_on_an_independent_azimuth_sweep(problems_dir, tmp_path):
    """Oracle: an independent method. The design's answer, flown on the orbit-aware 6-DOF at
    every azimuth of its one disturbance (0.5 deg apart, not the design's own search), keeps the
    perigee above 680 km and reaches it within the accepted band; 5 % below the answer some
    azimuth breaks it."""
    path = _with_design(problems_dir, tmp_path, "p.yaml",
                        "design: {find: min_spin_rate, orbit_tolerance: {perigee_altitude: {min: 680 km}, "
                        "inclination: {max_deviation: 0.02 deg}}}\n")
    problem = load_problem(path)
    d = solve(problem)
    assert d.status is Status.OK, d.message
    assert d.orbit.method == "worst flight" and d.orbit.usage <= 1.0
    allowance = d.orbit.checks[0].requirement.allowance
    az = np.radians(np.arange(0.0, 360.0, 0.5))[:, None]
    tm = {"thrust_misalignment": math.radians(0.1)}
    low = np.nanmin(_sweep(problem, d.spin_rate, tm, az)["perigee_altitude"])
    assert low >= 680e3 - 1e-4 * allowance
    assert low <= 680e3 + 2 * ACTIVE_RTOL * allowance
    assert np.nanmin(_sweep(problem, 0.95 * d.spin_rate, tm, az)["perigee_altitude"]) < 680e3
    out = d.to_dict()["orbit_tolerance"]
    assert out["method"] == "worst flight" and out["requirements"][0]["limit"] == pytest.approx(680.0)
    assert out["equivalent_pointing_tolerance_deg"] == pytest.approx(d.pointing_tolerance_deg)


def test_worst_case_budget_holds_an_inclination_bound_over_every_pair_of_azimuths(problems_dir, tmp_path):
    """Oracle: an independent method. With a designed thrust misalignment and a fixed tip-off
    rate, a 72 x 72 grid of both azimuths on the orbit-aware 6-DOF never moves the inclination by
    more than the bound, and comes within 1 % of it (the grid's 5 deg steps)."""
    path = _with_design(problems_dir, tmp_path, "p.yaml", """design:
  find: budget
  orbit_tolerance: {inclination: {max_deviation: 0.01 deg}}
  budget:
    thrust_misalignment: {min: 0.001 deg, max: 1 deg}
    initial_pitch_rate: {fixed: 0.2 deg/s}
""")
    problem = load_problem(path)
    d = solve(problem)
    assert d.status is Status.OK, d.message
    assert "thrust_misalignment" in d.designed
    a, b = np.meshgrid(np.radians(np.arange(0, 360, 5.0)), np.radians(np.arange(0, 360, 5.0)))
    cols = _sweep(problem, problem.spin_rate, {"thrust_misalignment": d.budget["thrust_misalignment"],
                                               "initial_pitch_rate": math.radians(0.2)},
                  np.stack([a.ravel(), b.ravel()], axis=1))
    worst = np.max(np.abs(cols["inclination_deviation"]))
    assert worst <= math.radians(0.01) * (1 + 1e-4)
    assert worst >= math.radians(0.01) * 0.99


def test_a_pointing_design_on_a_trajectory_problem_flies_in_its_orbit(problems_dir, tmp_path):
    """Oracle: an independent method. A pointing tolerance alone on a trajectory problem is met
    on the orbit-aware 6-DOF: sigma (from the undisturbed burn in the same field) over every
    azimuth at the answer stays within 0.5 deg and reaches it within the band."""
    path = _with_design(problems_dir, tmp_path, "p.yaml",
                        "design: {find: min_spin_rate, pointing_tolerance: 0.5 deg}\n")
    problem = load_problem(path)
    d = solve(problem)
    assert d.status is Status.OK, d.message
    sig = _sweep(problem, d.spin_rate, {"thrust_misalignment": math.radians(0.1)},
                 np.radians(np.arange(0.0, 360.0, 1.0))[:, None])["sigma"]
    assert np.max(sig) <= math.radians(0.5) * (1 + 1e-4)
    assert np.max(sig) >= math.radians(0.5) * (1 - 2 * ACTIVE_RTOL)
    assert d.orbit.checks[-1].requirement.quantity == "sigma"


def _dispersed(problems_dir, tmp_path, samples: int, design: str):
    """scout_injection_monte_carlo.yaml on ``samples`` samples, without its apogee bound, with
    ``design``."""
    text = (problems_dir / "scout_injection_monte_carlo.yaml").read_text().replace("samples: 10000", f"samples: {samples}")
    path = tmp_path / "p.yaml"
    path.write_text(text.replace("    apogee_altitude: {max: 1900 km}\n", "") + design)
    return load_problem(path)


def _to_design_tolerance(problem):
    """The problem whose Monte Carlo counts misses of the design's orbit tolerance."""
    return dataclasses.replace(problem, monte_carlo=dataclasses.replace(
        problem.monte_carlo, orbit_tolerance=problem.design.orbit_tolerance))


@pytest.mark.slow
def test_probabilistic_min_spin_shows_the_perigee_bound_by_the_monte_carlo_s_own_miss_probability(
        problems_dir, tmp_path):
    """Oracle: the Monte Carlo's exact (Clopper-Pearson) miss probability, computed by
    ``montecarlo.orbit.tolerance_misses`` in a run of its own on the answer's samples: at the
    answer its one-sided upper bound at 90 % is within the 1 % the design allows (the order
    statistic and the binomial bound are the same statement), and 10 % below the answer it is
    not. design.precision (4 %) adds samples until the confidence bound's margin costs at most
    half of it, as in the pointing design."""
    problem = _dispersed(problems_dir, tmp_path, 300, """design:
  find: min_spin_rate
  combine: probability
  probability: 99 %
  precision: 4 %
  spin_rate_range: [100 rpm, 200 rpm]
  orbit_tolerance: {perigee_altitude: {min: 680 km}, inclination: {max_deviation: 0.02 deg}}
""")
    d = solve(problem)
    assert d.status is Status.OK, d.message
    assert d.orbit.method == "Monte Carlo"
    assert len(d.statistics.sample_sizes) > 1 and d.statistics.samples == d.statistics.sample_sizes[-1] > 300
    assert d.statistics.achieved_margin <= 0.5 * 0.04
    from spinopt.montecarlo import monte_carlo

    def upper(spin):
        r = monte_carlo(_to_design_tolerance(problem), samples=d.statistics.samples, spin_rate=spin,
                        sensitivity=False, control_variate=False)
        return r.orbit.miss.upper
    assert d.active and d.spin_rate > 100 * RPM
    assert upper(d.spin_rate) <= 0.01
    assert upper(0.9 * d.spin_rate) > 0.01
    assert d.orbit.misses and d.orbit.misses[-1].upper <= 0.01


@pytest.mark.slow
def test_probabilistic_budget_scales_the_dispersions_to_the_orbit_bound(problems_dir, tmp_path):
    """Oracle: the Monte Carlo's own miss count in a run of its own with the design's scaled
    dispersions (``Dispersions.scaled``): within the 10 % a 90 % design allows at 90 %
    confidence (Clopper-Pearson upper bound), not with them 10 % larger."""
    problem = _dispersed(problems_dir, tmp_path, 200, """design:
  find: budget
  combine: probability
  probability: 90 %
  precision: 20 %
  orbit_tolerance: {perigee_altitude: {min: 680 km}}
  budget:
    thrust_misalignment: {weight: 1}
    initial_pitch_rate: {weight: 1}
""")
    d = solve(problem)
    assert d.status is Status.OK, d.message
    assert set(d.statistics.dispersion_factors) == {"thrust_misalignment", "initial_pitch_rate"}
    from spinopt.montecarlo import monte_carlo

    def upper(scale):
        factors = {n: f * scale for n, f in d.statistics.dispersion_factors.items()}
        scaled = dataclasses.replace(_to_design_tolerance(problem), dispersions=problem.dispersions.scaled(factors))
        r = monte_carlo(scaled, samples=d.statistics.samples, sensitivity=False, control_variate=False)
        return r.orbit.miss.upper
    assert upper(1.0) <= 0.1
    assert upper(1.1) > 0.1


def test_an_orbit_tolerance_the_undisturbed_orbit_misses_is_infeasible_at_any_spin(problems_dir, tmp_path, capsys):
    """Oracle: the rule. A perigee bound above the undisturbed orbit's (697 km) cannot be met by
    any spin: status infeasible (exit 1 on the command line), naming the bound, the undisturbed
    value and the fix, before any design work."""
    from spinopt.cli import main

    path = _with_design(problems_dir, tmp_path, "p.yaml",
                        "design: {find: min_spin_rate, orbit_tolerance: {perigee_altitude: {min: 800 km}}}\n")
    d = solve(load_problem(path))
    assert d.status is Status.INFEASIBLE
    assert "perigee_altitude min 800 km" in d.message and "find: aim" in d.message
    code = main(["solve", str(path), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and out["status"] == "infeasible"


def test_a_spin_range_too_low_for_the_bound_is_infeasible_as_its_top_flown_shows(problems_dir, tmp_path):
    """Oracle: an independent method. With the range's top at 90 rpm (the answer is near
    100 rpm) the design is infeasible and says what the 6-DOF uses at the top; the test's own
    azimuth sweep at 90 rpm finds a perigee below the bound."""
    path = _with_design(problems_dir, tmp_path, "p.yaml", "design: {find: min_spin_rate, spin_rate_range: "
                        "[40 rpm, 90 rpm], orbit_tolerance: {perigee_altitude: {min: 680 km}}}\n")
    problem = load_problem(path)
    d = solve(problem)
    assert d.status is Status.INFEASIBLE and d.spin_rate is None
    assert "at 90 rpm the 6-DOF in orbit uses" in d.message
    low = np.nanmin(_sweep(problem, 90 * RPM, {"thrust_misalignment": math.radians(0.1)},
                           np.radians(np.arange(0.0, 360.0, 1.0))[:, None])["perigee_altitude"])
    assert low < 680e3


def test_an_escape_burn_s_c3_bound_holds_on_an_independent_azimuth_sweep(problems_dir, tmp_path):
    """Oracle: an independent method. From 9000 m/s the burn escapes (C3 27.9 km^2/s^2); C3 does
    not move with the tilt alone (the speed is kept), only with the speed the coning loses, so the
    calibration finds its bracket from far. At the answer the test's own azimuth sweep keeps |dC3|
    within 0.05 km^2/s^2 and reaches it within the band."""
    text = (problems_dir / "scout_injection.yaml").read_text()
    path = tmp_path / "escape.yaml"
    path.write_text(text.replace("speed: 4850 m/s", "speed: 9000 m/s") +
                    "design: {find: min_spin_rate, orbit_tolerance: {c3: {max_deviation: 0.05 km^2/s^2}}}\n")
    problem = load_problem(path)
    assert problem.design.orbit_tolerance.bounds["c3"].max_deviation == pytest.approx(5e4)
    d = solve(problem)
    assert d.status is Status.OK, d.message
    cols = _sweep(problem, d.spin_rate, {"thrust_misalignment": math.radians(0.1)},
                  np.radians(np.arange(0.0, 360.0, 2.0))[:, None])
    assert np.all(cols["c3"] > 0)
    worst = np.max(np.abs(cols["c3_deviation"]))
    assert 5e4 * (1 - 2 * ACTIVE_RTOL) <= worst <= 5e4 * (1 + 1e-4)


@pytest.mark.parametrize("design, key, words", [
    ("{find: spin_and_budget, orbit_tolerance: {perigee_altitude: {min: 600 km}}, "
     "budget: {thrust_misalignment: {max: 1 deg}}}", "design.orbit_tolerance", "min_spin_rate or budget"),
    ("{find: min_spin_rate, combine: rss, orbit_tolerance: {perigee_altitude: {min: 600 km}}}",
     "design.orbit_tolerance", "combine: rss"),
    ("{find: min_spin_rate, orbit_tolerance: {perigee_altitude: {min: 600}}}",
     "design.orbit_tolerance.perigee_altitude.min", "length"),
    ("{find: min_spin_rate}", "design", "pointing_tolerance"),
    ("{find: min_spin_rate, orbit_tolerance: {c3: {min: 12 km}}}", "design.orbit_tolerance.c3.min",
     "a specific energy (C3)"),
])
def test_bad_orbit_tolerances_name_the_key_and_the_fix(problems_dir, tmp_path, design, key, words):
    """Oracle: the rules of design.orbit_tolerance, each refused with the file and the key."""
    path = _with_design(problems_dir, tmp_path, "p.yaml", f"design: {design}\n")
    with pytest.raises(ProblemError) as err:
        load_problem(path)
    text = str(err.value)
    assert "p.yaml" in text and key in text and words in text


def test_spin_and_budget_on_a_trajectory_problem_is_refused_at_solve(problems_dir, tmp_path):
    """Oracle: the rule: spin_and_budget trades spin against budget on sigma alone, so on a
    trajectory problem solve refuses it, naming the file and the key (the file still loads: simulate
    and the Monte Carlo fly it)."""
    path = _with_design(problems_dir, tmp_path, "p.yaml", "design: {find: spin_and_budget, pointing_tolerance: "
                        "1 deg, budget: {thrust_misalignment: {max: 1 deg}}}\n")
    with pytest.raises(ProblemError) as err:
        solve(load_problem(path))
    assert "p.yaml" in str(err.value) and err.value.key == "design.find" and "min_spin_rate or budget" in str(err.value)


def test_an_orbit_tolerance_needs_a_trajectory(problems_dir, tmp_path):
    """Oracle: the rule: without a trajectory there is no orbit to bound."""
    path = _with_design(problems_dir, tmp_path, "p.yaml",
                        "design: {find: min_spin_rate, orbit_tolerance: {perigee_altitude: {min: 600 km}}}\n",
                        source="scout_like.yaml")
    with pytest.raises(ProblemError, match="design.orbit_tolerance: needs a trajectory section"):
        load_problem(path)


def test_flat_space_designs_take_the_flat_path(problems_dir):
    """Invariant: without a trajectory a design takes the flat-space path it always did: no
    orbit check, the 6-DOF check of the pointing design (its single-disturbance burns)."""
    d = solve(load_problem(problems_dir / "scout_min_spin.yaml"))
    assert d.orbit is None and d.status is Status.OK
    assert "sixdof_azimuth_search" in d.sigma


def test_calibration_finds_the_tolerance_of_a_power_law_usage_by_its_secant():
    """Oracle: an exact solution. With usage (tau / t1)^2 (the apsides at a horizontal injection)
    the tau whose usage is the calibration's aim is t1 sqrt(AIM); from a slope guess of 1 (wrong)
    the secant of log usage against log tau has the exact slope after two rounds, so the third
    round lands on it (the first step is cut to MAX_STEP), and every tau stays strictly inside the
    bracket found so far."""
    from spinopt.design.orbit_design import AIM, MAX_STEP, Calibration

    t1 = 3e-3
    cal = Calibration(1e-4, 1.0)
    taus = []
    for _ in range(2):
        cal.record((cal.tau / t1) ** 2)
        cal.advance()
        taus.append(cal.tau)
        assert (cal.good or 0.0) < cal.tau < (cal.bad or math.inf)
    assert taus[0] == pytest.approx(1e-4 * MAX_STEP, rel=1e-15)
    assert cal.tau == pytest.approx(t1 * math.sqrt(AIM), rel=1e-12)
    cal.record((cal.tau / t1) ** 2)
    assert 1 - ACTIVE_RTOL <= cal.points[-1][1] <= 1.0 and cal.good == cal.tau
    cal.restart()
    assert cal.good is None and cal.bad is None and len(cal.points) == 3
