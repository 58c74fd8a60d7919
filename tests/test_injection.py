"""The burn in its orbit (issue 18): the orbit-aware 6-DOF, the orbit at burnout and the
surrogates' orbit deviations (spinopt.models.sixdof in a central field, models.injection).

Oracles, named in each test: energy and angular momentum conserved by a coast (zero thrust)
through the 6-DOF; vis-viva at the apogee reached by an independent SciPy two-body coast from the
6-DOF's burnout; the circular orbit from the circular speed; the first-order injection
sensitivities from the vis-viva and angular-momentum relations against finite differences of the
6-DOF; the plane of a horizontal ignition; the old uniform-gravity burn (bit for bit, and turned
into the inertial frame); CVODES on the same right-hand side; the linear model's first-order map
converging to the 6-DOF as the disturbances shrink.
"""

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import spinopt
from spinopt import Backend
from spinopt.models import linear, orbit
from spinopt.models.sixdof import SixDof, sixdof_model
from spinopt.models.sixdof_fields import CentralField, UniformField, ignition_row
from spinopt.models.sixdof_reference import undisturbed_burn
from spinopt.options import BODIES
from spinopt.vehicle import NOMINAL_SCALES, PARAM_INDEX, SCALE_INDEX, Disturbance, Disturbances, Profile

MU, RE = BODIES["earth"].mu, BODIES["earth"].equatorial_radius
DEG = math.pi / 180
RPM = 2 * math.pi / 60


@pytest.fixture(scope="module")
def sim(injection):
    return sixdof_model(injection.vehicle, CentralField("earth"), Backend(), "dp5_nonrolling")


def _params(spin, **disturbances):
    return np.array(Disturbances(**{k: Disturbance(*v) for k, v in disturbances.items()}).params(spin))


def _ignition(altitude, speed, fpa=0.0, heading=90 * DEG, lat=28.5 * DEG, lon=0.0, pitch=0.0, yaw=0.0):
    r, v = orbit.ignition_state(altitude, speed, fpa, heading, lat, lon)
    return np.concatenate([r, v, orbit.ignition_attitude(fpa, heading, lat, lon, pitch, yaw)])


def test_coast_conserves_energy_and_angular_momentum(injection):
    """Oracle: a coast conserves the energy (with J2 its potential) and the angular momentum (with
    J2 its polar component): a stage with zero thrust through the 6-DOF, over its 30 s "burn"
    and over 3000 s (half an orbit), to 1e-10 relative."""
    coast = dataclasses.replace(injection.vehicle, thrust=Profile((0.0,), (0.0,)))
    for j2, duration in ((False, 30.0), (True, 30.0), (False, 3000.0)):
        vehicle = dataclasses.replace(coast, burn_time=duration,
                                      mass=Profile((0.0, duration), (304.3, 97.5)),
                                      roll_inertia=Profile((0.0, duration), (8.8, 2.8)),
                                      transverse_inertia=Profile((0.0, duration), (79.0, 25.0)))
        model = SixDof.build(vehicle, CentralField("earth", j2), method="dp5_nonrolling")
        g = _ignition(700e3, 7000.0, 3 * DEG, 40 * DEG, 10 * DEG, 30 * DEG)
        out = model.batch(_params(120 * RPM)[None], ignition=g, lanes=False)
        r0, v0, r, v = g[0:3], g[3:6], out.xf[0, 0:3], out.xf[0, 3:6]
        e0, e1 = orbit.specific_energy(r0, v0, "earth", j2), orbit.specific_energy(r, v, "earth", j2)
        assert abs(e1 / e0 - 1) < 1e-10
        h0, h1 = np.cross(r0, v0), np.cross(r, v)
        if j2:
            assert abs(h1[2] / h0[2] - 1) < 1e-10
        else:
            assert np.linalg.norm(h1 - h0) / np.linalg.norm(h0) < 1e-10
        assert np.linalg.norm(r - r0) > 1e5  # it moved


def test_circular_orbit_from_the_circular_speed(injection):
    """Oracle: at the circular speed sqrt(mu / r), horizontal, a coast keeps its radius and its
    speed (to 1e-10) and the osculating orbit is circular (e below 1e-10)."""
    coast = dataclasses.replace(injection.vehicle, thrust=Profile((0.0,), (0.0,)))
    model = SixDof.build(coast, CentralField("earth"), method="dp5_nonrolling")
    r = RE + 500e3
    g = _ignition(500e3, math.sqrt(MU / r), 0.0, 60 * DEG, -20 * DEG, 100 * DEG)
    out = model.batch(_params(60 * RPM)[None], ignition=g, lanes=False)
    assert np.linalg.norm(out.xf[0, :3]) / r - 1 == pytest.approx(0, abs=1e-10)
    assert np.linalg.norm(out.xf[0, 3:6]) / math.sqrt(MU / r) - 1 == pytest.approx(0, abs=1e-10)
    assert orbit.orbital_elements(out.xf[0, :3], out.xf[0, 3:6]).eccentricity < 1e-10


def test_vis_viva_at_the_apogee_of_the_burnout_orbit(injection, sim):
    """Oracle: vis-viva, v^2 = mu (2/r - 1/a), at the apogee reached by an independent two-body
    coast (SciPy DOP853 at rtol 1e-12) from the 6-DOF's burnout state; there the radius is the
    burnout orbit's apogee radius."""
    run = spinopt.simulate(injection)
    el = run.orbit
    state = run.injection.burnout_state

    def f(t, y):
        r = y[:3]
        return np.concatenate([y[3:], -MU * r / np.linalg.norm(r) ** 3])

    def apogee(t, y):
        return np.dot(y[:3], y[3:])
    apogee.direction = -1.0
    coast = solve_ivp(f, (0, el.period), state, method="DOP853", rtol=1e-12, atol=1e-6, events=apogee)
    y = coast.y_events[0][0]
    r, v = np.linalg.norm(y[:3]), np.linalg.norm(y[3:])
    assert r == pytest.approx(el.apogee_radius, rel=1e-9)
    assert v**2 == pytest.approx(MU * (2 / r - 1 / el.semi_major_axis), rel=1e-9)


def _apogee_partials(r, v, gamma):
    """d r_a / d(r, v, gamma) of r_a = a (1 + e), a from vis-viva (1/a = 2/r - v^2/mu) and e from
    the angular momentum (e^2 = 1 - h^2 / (mu a), h = r v cos gamma), differentiated by hand."""
    k = 2 / r - v * v / MU
    p = (r * v * math.cos(gamma)) ** 2 / MU
    e = math.sqrt(1 - p * k)
    out = []
    for dk, dp in ((-2 / r**2, 2 * p / r), (-2 * v / MU, 2 * p / v), (0.0, -2 * p * math.tan(gamma))):
        de = -(k * dp + p * dk) / (2 * e)
        out.append(de / k - (1 + e) / k**2 * dk)
    return np.array(out)


def test_injection_sensitivities_against_finite_differences(injection, sim):
    """Oracle: the first-order injection sensitivities from the vis-viva and angular-momentum
    relations (``_apogee_partials``), applied to the burnout radius, speed and flight-path angle
    changes, against central finite differences of the 6-DOF's apogee over the ignition speed
    (the initial-speed scale, +-1 m/s) and over the ignition pitch (+-0.05 deg)."""
    params = _params(120 * RPM)
    base = ignition_row(injection.trajectory)
    t = injection.trajectory.ignition

    def burnout(scale=1.0, pitch=0.0):
        s = np.array(NOMINAL_SCALES)
        s[SCALE_INDEX["initial_speed"]] = scale
        g = base if pitch == 0.0 else _ignition(t.altitude, t.speed, t.flight_path_angle, t.heading,
                                                t.latitude, t.longitude, pitch)
        x = sim.batch(params[None], s[None], ignition=g, lanes=False).xf[0, :6]
        el = orbit.orbital_elements(x[:3], x[3:])
        return np.array([np.linalg.norm(x[:3]), np.linalg.norm(x[3:]), el.flight_path_angle]), el.apogee_radius

    x0, _ = burnout()
    partials = _apogee_partials(*x0)
    for plus, minus in ((dict(scale=1 + 1 / t.speed), dict(scale=1 - 1 / t.speed)),
                        (dict(pitch=0.05 * DEG), dict(pitch=-0.05 * DEG))):
        (xp, rp), (xm, rm) = burnout(**plus), burnout(**minus)
        assert (rp - rm) == pytest.approx(partials @ (xp - xm), rel=2e-5)
        assert abs(rp - rm) > 500.0  # a change the oracle sees [m]


def test_horizontal_ignition_stays_in_its_plane(injection, sim):
    """Oracle: without disturbances and without J2 the thrust and the field lie in the plane of
    the ignition position and velocity: the recorded burn leaves it by less than 1e-12 of the
    radius."""
    g = ignition_row(injection.trajectory)
    n = np.cross(g[0:3], g[3:6])
    n /= np.linalg.norm(n)
    _, states = sim.record(_params(120 * RPM), 1440, ignition=g)
    assert np.max(np.abs(n @ states[0:3])) < 1e-12 * np.linalg.norm(g[0:3])
    assert np.max(np.abs(n @ states[3:6])) < 1e-12 * np.linalg.norm(g[3:6])


def test_zero_disturbance_gives_zero_sigma_and_deviation(injection, sim):
    """Oracle: with every disturbance zero the burn is the undisturbed one (integrated apart, at
    other steps): sigma below 1e-12 rad and the burnout within 1e-6 m and 1e-8 m/s (1.3e-12 of
    the speed: the undisturbed burn's truncation error at its 64 steps) of it."""
    out = sim.batch(_params(120 * RPM)[None], ignition=ignition_row(injection.trajectory))
    assert out.sigma[0] < 1e-12
    assert np.abs(out.xf[0, :3] - out.reference[0, :3]).max() < 1e-6
    assert np.abs(out.xf[0, 3:6] - out.reference[0, 3:6]).max() < 1e-8


def test_uniform_field_reduces_to_the_old_burn(injection):
    """Oracle: the old uniform-gravity burn. From the origin along +x with the identity attitude,
    the orbit-aware burn in a uniform field is the old burn bit for bit (the same compiled
    arithmetic); from an inclined ignition state and attitude, it is the old burn with the field
    in the ignition axes, turned into the inertial frame (to rounding), sigma alike."""
    v = injection.vehicle
    g_ref = (0.3, -1.2, -8.0)
    old = SixDof.build(v, g_ref, method="dp5_nonrolling")
    params = _params(120 * RPM, thrust_misalignment=(0.1 * DEG, 0.4), initial_pitch_rate=(0.5 * DEG, 2.0))
    new = SixDof.build(v, UniformField(g_ref), method="dp5_nonrolling")
    start = np.array([0, 0, 0, v.initial_speed, 0, 0, 1, 0, 0, 0], dtype=float)
    a, b = old.batch(params[None], lanes=False), new.batch(params[None], ignition=start, lanes=False)
    assert np.array_equal(a.xf, b.xf)
    assert b.sigma[0] == pytest.approx(a.sigma[0], rel=1e-12)
    g = ignition_row(injection.trajectory)
    r0 = orbit.quaternion_matrix(g[6:10])
    turned = SixDof.build(v, UniformField(tuple(r0 @ g_ref)), method="dp5_nonrolling")
    c = turned.batch(params[None], ignition=g, lanes=False)
    assert r0 @ a.xf[0, 3:6] == pytest.approx(c.xf[0, 3:6], rel=1e-12, abs=1e-9)
    assert r0 @ a.xf[0, 0:3] + g[0:3] == pytest.approx(c.xf[0, 0:3], rel=1e-12, abs=1e-6)
    assert c.sigma[0] == pytest.approx(a.sigma[0], rel=1e-10)


def test_cvodes_agrees_with_the_fixed_step_burn(injection):
    """Oracle: CVODES (rtol 1e-11) on the same orbit-aware right-hand side: sigma within 1e-5
    relative, the burnout orbit's apogee within 1 m, its inclination change within 1e-5 of it."""
    rk = spinopt.simulate(injection)
    cv = spinopt.simulate(injection, integrator="cvodes")
    assert cv.sigma_final == pytest.approx(rk.sigma_final, rel=1e-5)
    assert cv.orbit.apogee_altitude == pytest.approx(rk.orbit.apogee_altitude, abs=1.0)
    assert cv.orbit_deviation.inclination == pytest.approx(rk.orbit_deviation.inclination, rel=1e-5)


def test_error_estimate_bounds_the_true_error(injection, sim):
    """Oracle: CVODES at rtol 1e-11 as the true sigma. The embedded estimate, carrying the
    velocity gravity gave (sixdof_error), bounds the default burn's error in sigma, and stays
    within a factor 100 of it (the estimate is the fourth-order solution's)."""
    rk = spinopt.simulate(injection, steps_per_revolution=5)
    cv = spinopt.simulate(injection, integrator="cvodes")
    err = abs(rk.sigma_final - cv.sigma_final)
    assert rk.info.error_estimate >= err
    assert rk.info.error_estimate < 1e-4 * rk.sigma_final


def test_batch_lanes_and_scales(injection, sim):
    """Invariant: a batch gives each sample what it gives it alone (lanes or scalar code, in any
    company), and a sample's vehicle scales get their own undisturbed burn (a longer burn ends
    on another orbit, sigma still measured from its own)."""
    g = ignition_row(injection.trajectory)
    params = np.array([_params(p * RPM, thrust_misalignment=(0.1 * DEG, az)) for p, az in
                       [(120, 0.0), (90, 1.0), (200, 2.0), (120, 3.0), (150, 0.5)]])
    scales = np.tile(NOMINAL_SCALES, (5, 1))
    scales[1, SCALE_INDEX["burn_time"]] = 1.05
    scales[2, SCALE_INDEX["thrust"]] = 0.97
    both = sim.batch(params, scales, ignition=g)
    assert both.lanes > 1
    for k in (0, 1, 2):
        alone = sim.batch(params[k][None], scales[k][None], ignition=g, lanes=False)
        assert alone.sigma[0] == pytest.approx(both.sigma[k], rel=1e-12)
        assert alone.reference[0] == pytest.approx(both.reference[k], rel=1e-14)
    assert not np.allclose(both.reference[1], both.reference[0])
    one = sim.batch(params[1][None], scales[1][None], ignition=g, bucket=False)
    assert one.sigma[0] == pytest.approx(both.sigma[1], rel=1e-6)


def test_linear_first_order_map_converges_to_the_sixdof(injection):
    """Oracle: the 6-DOF. The first-order map (``injection.from_surrogate`` without the vehicle:
    the element Jacobian on the linear model's first-order burnout deviation) is exact to first
    order: where the disturbances are small enough that the second-order terms are below the
    first (1e-4 deg of thrust misalignment, 1 um of offset, 5e-4 deg/s of pitch rate), every
    element's deviation is within 1 % of the 6-DOF's, and the gap shrinks in proportion to the
    disturbances (second-order terms, docs/injection.md)."""
    from spinopt.models import injection as inj

    gaps = []
    for scale in (1e-3, 1e-4):
        d = Disturbances(thrust_misalignment=Disturbance(0.1 * DEG * scale, 0.7),
                         thrust_offset=Disturbance(1e-3 * scale, 2.0),
                         initial_pitch_rate=Disturbance(0.5 * DEG * scale, -1.0))
        p = dataclasses.replace(injection, disturbances=d)
        a = spinopt.simulate(p, model="sixdof").orbit_deviation.to_dict()
        run = linear.simulate_linear(p.vehicle, d, p.spin_rate)
        ref = inj.undisturbed_state(p)
        burn = undisturbed_burn(p.vehicle, CentralField("earth"), Backend())
        positions, _ = burn.record(NOMINAL_SCALES, ignition_row(p.trajectory), run.outputs["time"])
        mapped, _ = inj.from_surrogate(run, p.trajectory, ref, positions)
        assert mapped.method == "first-order map"
        b = mapped.deviation.to_dict()
        keys = [k for k in a if isinstance(a[k], float)]
        assert {"semi_major_axis_km", "inclination_deg", "raan_deg", "perigee_altitude_km",
                "apogee_altitude_km", "flight_path_angle_deg", "c3_km2_s2"} <= set(keys)
        gap = {k: abs(b[k] / a[k] - 1) for k in keys}
        assert max(gap.values()) < 1e-2, gap
        gaps.append(max(gap.values()))
    assert gaps[1] < 0.2 * gaps[0]


ORBIT_KEYS = ("semi_major_axis_km", "eccentricity", "inclination_deg", "raan_deg", "argument_of_perigee_deg",
              "true_anomaly_deg", "perigee_altitude_km", "apogee_altitude_km", "period_s",
              "flight_path_angle_deg", "c3_km2_s2")


@pytest.mark.parametrize("rpm", [120, 180, 240, 360])
def test_linear_orbit_deviation_at_the_files_magnitudes(injection, rpm):
    """Oracle: the 6-DOF (48 steps a revolution). At the example's own magnitude (0.1 deg of
    thrust misalignment) and spins where the linear model does not warn, every element's
    deviation of the linear model is within 1 % of the 6-DOF's (issue 18; measured: 1e-6, the
    linear model's own accuracy), though the speed the coning loses (second order) dominates the
    apogee and the semi-major axis: the first-order map alone misses the apogee by far more."""
    p = dataclasses.replace(injection, spin_rate=rpm * RPM)
    six = spinopt.simulate(p, model="sixdof", steps_per_revolution=48)
    lin = spinopt.simulate(p, model="linear")
    assert not [w for w in lin.warnings if w.startswith("linear")]
    assert lin.injection.method == "surrogate burnout"
    a, b = six.orbit_deviation.to_dict(), lin.orbit_deviation.to_dict()
    gap = {k: abs(b[k] / a[k] - 1) for k in ORBIT_KEYS}
    assert max(gap.values()) < 1e-3, gap
    if rpm == 120:  # the first-order map: apogee -0.30 km against the 6-DOF's -5.13 km
        from spinopt.models import injection as inj

        run = linear.simulate_linear(p.vehicle, p.disturbances, p.spin_rate)
        first, _ = inj.from_surrogate(run, p.trajectory, lin.injection.undisturbed_state)
        assert abs(first.deviation.apogee_altitude / six.orbit_deviation.apogee_altitude - 1) > 0.5


def test_json_orbit_keys_and_text(problems_dir, capsys):
    """Oracle: issue 18's keys. ``simulate --json`` has ``orbit`` and ``orbit_deviation`` with
    them (and null, never NaN, where undefined); the text output prints the orbit with units."""
    from spinopt.cli import main

    keys = {"semi_major_axis_km", "eccentricity", "inclination_deg", "raan_deg", "argument_of_perigee_deg",
            "true_anomaly_deg", "perigee_altitude_km", "apogee_altitude_km", "period_s",
            "flight_path_angle_deg", "c3_km2_s2"}
    path = str(problems_dir / "scout_injection.yaml")
    for model in ("sixdof", "linear", "r110"):
        assert main(["simulate", path, "--json", "--model", model]) == 0
        data = json.loads(capsys.readouterr().out)
        assert keys <= set(data["orbit"]) and keys <= set(data["orbit_deviation"])
        assert data["orbit"]["perigee_altitude_km"] == pytest.approx(697, abs=1)
        # the surrogates' orbit misses the second-order speed loss: 5 km of apogee
        assert data["orbit"]["apogee_altitude_km"] == pytest.approx(1514, abs=1 if model == "sixdof" else 7)
    assert main(["simulate", path]) == 0
    text = capsys.readouterr().out
    assert "perigee x apogee" in text and " km" in text and "deviation" in text


def test_escape_burn_has_null_elements_with_a_note(injection):
    """Oracle: an escape orbit (C3 > 0) has no apogee and no period: null with a note, in the
    burnout orbit and its deviation, never NaN."""
    p = dataclasses.replace(injection, trajectory=dataclasses.replace(
        injection.trajectory, ignition=dataclasses.replace(injection.trajectory.ignition, speed=8600.0)))
    run = spinopt.simulate(p)
    assert run.orbit.c3 > 0
    data = json.loads(json.dumps(run.to_dict(), allow_nan=False))
    assert data["orbit"]["apogee_altitude_km"] is None and data["orbit"]["period_s"] is None
    assert data["orbit_deviation"]["apogee_altitude_km"] is None
    assert any("escape" in n for n in data["orbit"]["notes"])


def test_no_trajectory_no_orbit(scout):
    """Invariant: without a trajectory section nothing changes: no orbit keys in the JSON."""
    run = spinopt.simulate(scout)
    assert run.injection is None and "orbit" not in run.to_dict()


def test_undisturbed_burn_converges(injection):
    """Oracle: the undisturbed burn at 16 times its steps. At ``REFERENCE_RESOLUTION`` its
    burnout velocity is within 1e-12 relative (its direction within 1e-13), so sigma is
    measured from it to rounding."""
    from spinopt.models import sixdof_reference

    burn = undisturbed_burn(injection.vehicle, CentralField("earth"), Backend())
    g = ignition_row(injection.trajectory)
    coarse = burn.burnout(np.array(NOMINAL_SCALES), g)[0]
    fine = sixdof_reference.UndisturbedBurn(injection.vehicle, CentralField("earth"))
    fine.schedule = lambda: sixdof_reference.step_schedule(injection.vehicle, 16 * sixdof_reference.REFERENCE_RESOLUTION, 16)
    ref = fine.burnout(np.array(NOMINAL_SCALES), g)[0]
    assert np.linalg.norm(coarse[3:] - ref[3:]) < 1e-12 * np.linalg.norm(ref[3:])
    # the history interpolates it: at burnout exactly, inside to 1e-9
    r, v = burn.record(NOMINAL_SCALES, g, [0.0, 12.345, 30.0])
    assert v[:, 2] == pytest.approx(coarse[3:], rel=1e-15)
    assert v[:, 0] == pytest.approx(g[3:6], rel=1e-15)
    part = dataclasses.replace(injection.vehicle, burn_time=12.345,
                               mass=Profile((0.0, 12.345), (304.3, 304.3 - 206.8 * 12.345 / 30)))
    mid = undisturbed_burn(part, CentralField("earth"), Backend()).burnout(np.array(NOMINAL_SCALES), g)[0]
    assert v[:, 1] == pytest.approx(mid[3:], rel=1e-9)


def test_ignition_is_a_run_time_input(injection, sim):
    """Invariant: the ignition state and attitude are run-time inputs: one batch takes rows with
    other pitches and speeds (each with its own undisturbed burn) without building a block, and
    gives each what it gives alone."""
    t = injection.trajectory.ignition
    rows = np.array([_ignition(t.altitude, speed, 0.0, t.heading, t.latitude, t.longitude, pitch)
                     for speed, pitch in ((4850.0, 0.0), (4700.0, 2 * DEG), (5000.0, -1 * DEG))])
    params = np.tile(_params(120 * RPM, thrust_misalignment=(0.1 * DEG, 0.3)), (3, 1))
    block = sim.block
    out = sim.batch(params, ignition=rows)
    assert sim.block is block
    for k in range(3):
        alone = sim.batch(params[k][None], ignition=rows[k], lanes=False)
        assert alone.sigma[0] == pytest.approx(out.sigma[k], rel=1e-12)
        assert alone.xf[0, :6] == pytest.approx(out.xf[k, :6], rel=1e-12)
    assert len({round(float(np.linalg.norm(r[3:])), 3) for r in out.reference}) == 3


def test_one_burn_for_every_field(injection):
    """Invariant: the flat burn is the burn in a uniform field (one model, the same compiled
    block, for three numbers and for their UniformField), a field of position needs an ignition
    to measure sigma from (refused with the reason, not silently flat), and the burn from an
    ignition takes the same inputs plus the ignition's, in one run loop."""
    v = injection.vehicle
    flat = sixdof_model(v, (0.0, 0.0, 0.0), Backend(compile="vm"), "dp5_nonrolling")
    assert sixdof_model(v, UniformField((0.0, 0.0, 0.0)), Backend(compile="vm"), "dp5_nonrolling") is flat
    central = sixdof_model(v, CentralField("earth"), Backend(compile="vm"), "dp5_nonrolling")
    assert type(central) is type(flat) is SixDof
    params = _params(120 * RPM)[None]
    with pytest.raises(ValueError, match="ignition"):
        central.batch(params, lanes=False)
    with pytest.raises(ValueError, match="ignition"):
        central.sigma_final(params[0], 64)
    with pytest.raises(ValueError, match="ignition"):
        central.sample_burn(64)
    assert flat.sample_burn(64).n_in() == 2 and central.sample_burn(64, ignition=True).n_in() == 3
    out = central.batch(params, ignition=ignition_row(injection.trajectory), lanes=False)
    assert out.reference.shape == (1, 6) and np.isfinite(out.sigma).all()


def test_a_surrogate_in_orbit_uses_the_callers_backend(injection, tmp_path):
    """Invariant: the linear model on a trajectory problem measures sigma from the undisturbed
    burn of the caller's Backend (here the virtual machine with its own cache), not of a
    default one."""
    from spinopt.models.sixdof_fields import field_of

    vm = Backend(compile="vm", cache_dir=tmp_path)
    before = undisturbed_burn.cache_info()
    spinopt.simulate(injection, model="linear", backend=vm)
    burn = undisturbed_burn(injection.vehicle, field_of(injection.trajectory), vm)
    assert undisturbed_burn.cache_info().hits >= before.hits + 1  # built by the run above
    assert not burn.compiled and burn.backend is vm
