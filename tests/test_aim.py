"""``find: aim`` (issue 18): the ignition attitude that puts the undisturbed burnout on a target.

Oracles, named in each test: an independent root find (SciPy's brentq over the pitch, on the
compiled 6-DOF with every disturbance zero, its own steps and code path); the 6-DOF's own
elements at burnout (``spinopt.simulate`` of the aimed problem); an independent bounded search
for the closest reachable orbit (SciPy's minimize_scalar on the 6-DOF); the rule that an orbit
through latitude phi has an inclination of at least |phi|; the invariance of the answer to the
spin (the undisturbed burn has no moment); the problem file's rules.
"""

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

import spinopt
from spinopt import Backend
from spinopt.design.aim import AIM_TOLERANCE, aimed
from spinopt.errors import ProblemError, SpinoptError
from spinopt.models import orbit
from spinopt.models.sixdof import sixdof_model
from spinopt.models.sixdof_fields import CentralField
from spinopt.status import Status
from spinopt.trajectory_spec import AimSpec
from spinopt.vehicle import Disturbances

DEG = math.pi / 180
RPM = 2 * math.pi / 60


@pytest.fixture(scope="module")
def burnout(injection):
    """The undisturbed burnout orbit on the compiled 6-DOF (every disturbance zero, at the file's
    spin) as a function of pitch and yaw [rad]: the oracle's own path (SixDof.batch from the ignition)."""
    sim = sixdof_model(injection.vehicle, CentralField("earth"), Backend(), "dp5_nonrolling")
    g = injection.trajectory.ignition
    params = np.array(Disturbances().params(injection.spin_rate))

    def elements(pitch, yaw=0.0):
        r, v = orbit.ignition_state(g.altitude, g.speed, g.flight_path_angle, g.heading, g.latitude,
                                    g.longitude)
        q = orbit.ignition_attitude(g.flight_path_angle, g.heading, g.latitude, g.longitude, pitch, yaw)
        xf = sim.batch(params[None], ignition=np.concatenate([r, v, q]), lanes=False).xf[0]
        return orbit.orbital_elements(xf[:3], xf[3:6])
    return elements


def _aim(problem, verify=True, **target):
    return spinopt.aim(dataclasses.replace(problem, design=AimSpec(target=target, verify=verify)))


def test_horizontal_injection_against_a_root_find(injection, burnout):
    """Oracle: brentq over the pitch of the burnout flight-path angle on the 6-DOF (no
    disturbance): the aim's pitch for a horizontal injection is the same root, to 1e-9 rad, and
    the 6-DOF check meets it to the tolerance."""
    design = _aim(injection, flight_path_angle=0.0)
    root = brentq(lambda p: burnout(p).flight_path_angle, -5 * DEG, 5 * DEG, xtol=1e-14, rtol=1e-15)
    assert design.status is Status.OK and design.designed == ("pitch",)
    assert design.attitude["pitch"] == pytest.approx(root, abs=1e-9)
    assert design.attitude["yaw"] == 0.0
    assert 0.5 * DEG < root < 1.5 * DEG  # the burn ends 0.31 deg down without it: pitch up
    assert abs(design.sixdof.miss["flight_path_angle"]) <= AIM_TOLERANCE["flight_path_angle"]
    assert abs(design.orbit.flight_path_angle) <= AIM_TOLERANCE["flight_path_angle"]


def test_target_apogee_on_the_resulting_orbit(injection, burnout):
    """Oracle: the 6-DOF's own elements at burnout (``simulate`` of the aimed problem, every
    disturbance zero) have the target apogee within the tolerance; and of the two roots (pitch
    down and up, brentq on the 6-DOF), the design takes the one with the least turn."""
    target = 1600e3
    design = _aim(injection, apogee_altitude=target)
    assert design.status is Status.OK
    flown = aimed(injection, design.attitude)
    run = spinopt.simulate(dataclasses.replace(flown, disturbances=Disturbances()))
    assert abs(run.orbit.apogee_altitude - target) <= AIM_TOLERANCE["apogee_altitude"]
    low = brentq(lambda p: burnout(p).apogee_altitude - target, -20 * DEG, 0.0, xtol=1e-14)
    high = brentq(lambda p: burnout(p).apogee_altitude - target, 0.5 * DEG, 20 * DEG, xtol=1e-14)
    chosen = design.attitude["pitch"]
    assert chosen == pytest.approx(low if abs(low) < abs(high) else high, abs=1e-9)
    assert min(abs(low), abs(high)) < max(abs(low), abs(high)) - 0.1 * DEG


def test_inclination_target_with_yaw(injection):
    """Oracle: the 6-DOF's own elements at burnout. A horizontal injection into 30 deg (the
    stage fires at the northernmost point of a 28.5 deg orbit) takes pitch and yaw together,
    both met on the 6-DOF; the inclination alone takes the yaw only, the pitch kept."""
    design = _aim(injection, flight_path_angle=0.0, inclination=30 * DEG)
    assert design.status is Status.OK and design.designed == ("pitch", "yaw")
    run = spinopt.simulate(dataclasses.replace(aimed(injection, design.attitude), disturbances=Disturbances()))
    assert abs(run.orbit.inclination - 30 * DEG) <= AIM_TOLERANCE["inclination"]
    assert abs(run.orbit.flight_path_angle) <= AIM_TOLERANCE["flight_path_angle"]
    assert 10 * DEG < abs(design.attitude["yaw"]) < 40 * DEG
    alone = _aim(injection, verify=False, inclination=30 * DEG)
    assert alone.designed == ("yaw",) and alone.attitude["pitch"] == injection.trajectory.attitude.pitch
    assert abs(alone.orbit.inclination - 30 * DEG) <= AIM_TOLERANCE["inclination"]


def test_unreachable_perigee_is_infeasible_with_the_closest_orbit(injection, burnout):
    """Oracle: a bounded search (minimize_scalar on the 6-DOF) for the highest perigee any pitch
    reaches. A target above it is infeasible, and the design reports that closest orbit and the
    limit in the message."""
    design = _aim(injection, perigee_altitude=800e3)
    best = minimize_scalar(lambda p: -burnout(p).perigee_altitude, bounds=(-5 * DEG, 5 * DEG),
                           method="bounded", options={"xatol": 1e-10})
    assert design.status is Status.INFEASIBLE and not design.success
    assert design.orbit.perigee_altitude == pytest.approx(-best.fun, abs=1e-3)
    assert design.attitude["pitch"] == pytest.approx(best.x, abs=1e-5)
    assert design.sixdof is None
    assert "at most 699.267" in design.message and "800 km" in design.message
    assert design.miss["perigee_altitude"] == pytest.approx(design.orbit.perigee_altitude - 800e3)


def test_unreachable_inclination_names_the_latitude(injection, burnout):
    """Oracles: an orbit through latitude phi has an inclination of at least |phi|; a bounded
    search (minimize_scalar over the yaw on the 6-DOF) for the lowest inclination reachable. 20
    deg from 28.5 deg north is out of reach; the closest is that lowest one (28.4977 deg, above
    the burnout's latitude of 28.495 deg: the burn flies 0.8 deg of arc past the northernmost
    point)."""
    design = _aim(injection, inclination=20 * DEG)
    assert design.status is Status.INFEASIBLE
    r = design.burnout_state[:3]
    assert design.orbit.inclination >= math.asin(r[2] / np.linalg.norm(r))
    best = minimize_scalar(lambda y: burnout(0.0, y).inclination, bounds=(-5 * DEG, 5 * DEG),
                           method="bounded", options={"xatol": 1e-10})
    assert design.orbit.inclination == pytest.approx(best.fun, abs=1e-10)
    assert "latitude" in design.message and "at least" in design.message


def test_the_aim_is_invariant_to_the_spin(injection):
    """Invariant: with every disturbance zero no moment acts, so the spin changes neither the
    undisturbed burn nor the answer: the same pitch at 60 and 360 rpm (bit for bit: the NLP has
    no spin in it), and the 6-DOF with no disturbance meets the target at both spins."""
    designs = [_aim(dataclasses.replace(injection, spin_rate=rpm * RPM), flight_path_angle=0.0)
               for rpm in (60, 360)]
    assert designs[0].attitude == designs[1].attitude
    for d in designs:
        assert d.status is Status.OK
        assert abs(d.sixdof.miss["flight_path_angle"]) <= AIM_TOLERANCE["flight_path_angle"]
    assert designs[0].sixdof.spin_rate != designs[1].sixdof.spin_rate
    # the disturbed flights differ: the spin matters there
    assert designs[0].sixdof.sigma > 5 * designs[1].sixdof.sigma


def _write(tmp_path, injection_text, design):
    path = tmp_path / "aim.yaml"
    path.write_text(injection_text + design)
    return path


@pytest.mark.parametrize("design, key, words", [
    ("design: {find: aim, target: {apoapsis: 1600 km}}", "design.target.apoapsis", "unknown key"),
    ("design: {find: aim, target: {perigee_altitude: 30 deg}}", "design.target.perigee_altitude", "length"),
    ("design: {find: aim}", "design.target", "missing"),
    ("design: {find: aim, target: {}}", "design.target", "empty"),
    ("design: {find: aim, target: {flight_path_angle: 0 deg}, pointing_tolerance: 0.5 deg}",
     "design.pointing_tolerance", "means nothing for find: aim"),
    ("design: {find: aim, target: {flight_path_angle: 0 deg}, spin_rate_range: [60 rpm, 300 rpm]}",
     "design.spin_rate_range", "means nothing for find: aim"),
    ("design: {find: aim, target: {perigee_altitude: 600 km, apogee_altitude: 1600 km}}", "design.target",
     "one equation"),
    ("design: {find: aim, target: {flight_path_angle: 95 deg}}", "design.target.flight_path_angle",
     "strictly between -90 deg and 90 deg"),
    ("design: {find: aim, target: {perigee_altitude: -10 km}}", "design.target.perigee_altitude",
     "below the surface"),
    ("design: {find: aim, target: {inclination: 190 deg}}", "design.target.inclination", "[0 deg, 180 deg]"),
    ("design: {find: min_spin_rate, pointing_tolerance: 0.5 deg, target: {inclination: 30 deg}}",
     "design.target", "only by find: aim"),
    ("design: {find: aim, target: {flight_path_angle: 0 deg}, verify: maybe}", "design.verify", "true or false"),
])
def test_the_readers_rules(problems_dir, tmp_path, design, key, words):
    """Oracle: the rules of problems/README.md: each broken one names the file, the key and the
    rule."""
    text = (problems_dir / "scout_injection.yaml").read_text()
    with pytest.raises(ProblemError) as err:
        spinopt.load_problem(_write(tmp_path, text, design + "\n"))
    assert f"aim.yaml: {key}: " in str(err.value) and words in str(err.value)


def test_aim_needs_a_trajectory(problems_dir, tmp_path):
    """Oracle: the rule: find: aim without a trajectory section is refused, naming the key."""
    text = (problems_dir / "scout_like.yaml").read_text()
    with pytest.raises(ProblemError, match="design.find: aim needs a trajectory section"):
        spinopt.load_problem(_write(tmp_path, text, "design: {find: aim, target: {flight_path_angle: 0 deg}}\n"))


def test_the_command_line(problems_dir, tmp_path, capsys):
    """Oracle: issue 18's keys. ``solve --json`` reports ``attitude`` (``pitch_deg``,
    ``yaw_deg``), the orbit reached (``OrbitalElements.to_dict``), the target and the miss;
    the text prints them with units; an unreachable target exits 1 with status infeasible;
    ``--plot`` and ``--surrogate`` mean nothing for an aim and are refused (exit 2)."""
    from spinopt.cli import main

    text = (problems_dir / "scout_injection.yaml").read_text()
    path = _write(tmp_path, text, "design: {find: aim, target: {flight_path_angle: 0 deg}}\n")
    assert main(["solve", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "ok" and data["find"] == "aim"
    assert set(data["attitude"]) == {"pitch_deg", "yaw_deg"}
    assert data["attitude"]["pitch_deg"] == pytest.approx(0.8487, abs=1e-3)
    assert {"perigee_altitude_km", "apogee_altitude_km", "inclination_deg", "flight_path_angle_deg"} <= set(data["orbit"])
    assert data["target"] == {"flight_path_angle_deg": 0.0}
    assert abs(data["miss"]["flight_path_angle_deg"]) < 1e-6
    assert set(data["sixdof"]) >= {"undisturbed", "disturbed", "spin_rate_rpm"}
    assert main(["solve", str(path)]) == 0
    out = capsys.readouterr().out
    assert "pitch 0.8487" in out and " deg" in out and " km" in out and "6-DOF check" in out
    far = _write(tmp_path, text, "design: {find: aim, target: {perigee_altitude: 800 km}}\n")
    assert main(["solve", str(far), "--json", "--no-verify"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "infeasible" and data["orbit"]["perigee_altitude_km"] == pytest.approx(699.27, abs=0.01)
    assert main(["solve", str(path), "--plot", str(tmp_path / "a.png")]) == 2
    assert "find: aim has no plot" in capsys.readouterr().err
    assert main(["solve", str(path), "--surrogate", "linear"]) == 2
    assert "no surrogate" in capsys.readouterr().err


def test_the_nlp_burn_is_the_undisturbed_burn(injection):
    """Oracle: ``UndisturbedBurn`` (the compiled point-mass burn sigma is measured from): the
    NLP's SX burn at the file's attitude ends on the same state to rounding."""
    from spinopt.design.aim import AimNlp
    from spinopt.models.injection import undisturbed_state

    nlp = AimNlp(dataclasses.replace(injection, design=AimSpec(target={"flight_path_angle": 0.0})))
    got, want = nlp.burnout([injection.trajectory.attitude.pitch]), undisturbed_state(injection)
    assert np.abs(got[:3] - want[:3]).max() < 1e-9 and np.abs(got[3:] - want[3:]).max() < 1e-11


def test_surrogate_argument_is_refused(injection):
    """Oracle: the rule (nothing silently ignored): no surrogate enters an aim."""
    with pytest.raises(SpinoptError, match="no surrogate"):
        spinopt.aim(dataclasses.replace(injection, design=AimSpec(target={"flight_path_angle": 0.0})),
                      surrogate="r110")


def test_solve_points_an_aim_problem_to_spinopt_aim_and_aim_refuses_a_spin_design(injection, problems_dir):
    """Oracle: the rule that each function answers one question and returns one type: solve (a
    Design) names spinopt.aim for find: aim, and aim (an AimDesign) names spinopt.solve for a spin
    design; the command line's solve answers an aim file by the problem's find."""
    aim_problem = dataclasses.replace(injection, design=AimSpec(target={"flight_path_angle": 0.0}))
    with pytest.raises(SpinoptError, match=r"spinopt\.aim\(problem\)"):
        spinopt.solve(aim_problem)
    with pytest.raises(SpinoptError, match=r"spinopt\.solve\(problem\)"):
        spinopt.aim(spinopt.load_problem(problems_dir / "scout_min_spin.yaml"))
