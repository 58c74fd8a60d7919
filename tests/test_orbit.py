"""Two-body mechanics of injection (spinopt.models.orbit): frames, ignition state and attitude,
gravity, osculating elements and their exact Jacobian.

Oracles, named in each test: the definitions of the angles recomputed by geometry (dot
products); the 6-DOF's own quaternion rotation (models.sixdof_equations.rotate); a = -grad U by
CasADi's AD of the separately written potential; textbook closed forms of the J2 field; energy and
angular momentum conserved by a SciPy coast (DOP853 at rtol 1e-13); vis-viva and an independently
written COE2RV (Curtis algorithm 4.5); the published worked examples of Vallado (example 2-5) and
Curtis (example 4.3); Skyfield's independent element code (skyfield.elementslib, "matches NASA
HORIZONS"); Gauss's variational equations and physics.md's injection sensitivities for the
Jacobian, and central finite differences.
"""

import json
import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from spinopt.models import orbit
from spinopt.models.sixdof_equations import rotate
from spinopt.options import BODIES, Body

EARTH = BODIES["earth"]
MU, RE = EARTH.mu, EARTH.equatorial_radius
DEG = math.pi / 180
# Curtis's and Vallado's worked examples use their own constants [m^3/s^2, m]
CURTIS = Body("curtis", 398600e9, 6378e3, 0.0, 9.25e8)
VALLADO = Body("vallado", 398600.4418e9, 6378.137e3, 0.0, 9.25e8)
# (altitude, speed, flight-path angle, heading, latitude, longitude) [m, m/s, rad x 4]
IGNITIONS = [
    (700e3, 4850.0, 0.0, 90 * DEG, 28.5 * DEG, 0.0),
    (300e3, 7800.0, 2 * DEG, 30 * DEG, -45 * DEG, 120 * DEG),
    (1500e3, 8500.0, -5 * DEG, 200 * DEG, 60 * DEG, -75 * DEG),
    (200e3, 11200.0, 10 * DEG, 315 * DEG, -5 * DEG, 179 * DEG),
]


def _unit(x):
    return np.asarray(x) / np.linalg.norm(x)


def _geometry(r):
    """Up, east, north at r, by geometry alone (east = z x up)."""
    up = _unit(r)
    east = _unit(np.cross([0.0, 0.0, 1.0], up))
    return up, east, np.cross(up, east)


# ------------------------------------------------------------------------------------------
# frames


@pytest.mark.parametrize("alt, speed, fpa, heading, lat, lon", IGNITIONS)
def test_ignition_state_recovers_its_angles(alt, speed, fpa, heading, lat, lon):
    """Oracle: geometry. Altitude, latitude, longitude, speed, flight-path angle and heading read
    back from the inertial state with dot products (east = z x up, north = up x east)."""
    r, v = orbit.ignition_state(alt, speed, fpa, heading, lat, lon)
    up, east, north = _geometry(r)
    assert np.linalg.norm(r) - RE == pytest.approx(alt, rel=1e-13)
    assert math.asin(r[2] / np.linalg.norm(r)) == pytest.approx(lat, abs=1e-14)
    assert math.atan2(r[1], r[0]) == pytest.approx(lon, abs=1e-14)
    assert np.linalg.norm(v) == pytest.approx(speed, rel=1e-14)
    assert math.asin(v @ up / speed) == pytest.approx(fpa, abs=1e-14)
    assert math.atan2(v @ east, v @ north) % (2 * math.pi) == pytest.approx(heading, abs=1e-13)


ATTITUDES = [(0.0, 0.0), (3 * DEG, 0.0), (0.0, 7 * DEG), (-4 * DEG, -12 * DEG), (30 * DEG, 150 * DEG)]


@pytest.mark.parametrize("pitch, yaw", ATTITUDES)
@pytest.mark.parametrize("alt, speed, fpa, heading, lat, lon", IGNITIONS)
def test_attitude_axes_by_geometry(alt, speed, fpa, heading, lat, lon, pitch, yaw):
    """Oracle: the convention's words checked with dot products. Body x has elevation fpa + pitch
    and heading heading + yaw (with yaw 0 it lies in the velocity's vertical plane at pitch from
    the velocity); body z is local down projected perpendicular to x; y = z x x, horizontal; the
    quaternion turns body vectors as the 6-DOF's ``rotate`` does (body -> inertial, scalar first)."""
    r, v = orbit.ignition_state(alt, speed, fpa, heading, lat, lon)
    q = orbit.ignition_attitude(fpa, heading, lat, lon, pitch, yaw)
    m = orbit.attitude_matrix(fpa, heading, lat, lon, pitch, yaw)
    up, east, north = _geometry(r)
    x, y, z = m[:, 0], m[:, 1], m[:, 2]
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
    assert m.T @ m == pytest.approx(np.eye(3), abs=1e-15)
    assert np.linalg.det(m) == pytest.approx(1.0, abs=1e-14)
    for axis, column in zip(np.eye(3), (x, y, z)):  # the 6-DOF's rotation of each body axis
        assert np.array(rotate(*q, axis)) == pytest.approx(column, abs=1e-15)
    assert math.asin(x @ up) == pytest.approx(fpa + pitch, abs=1e-14)
    assert math.atan2(x @ east, x @ north) % (2 * math.pi) == pytest.approx((heading + yaw) % (2 * math.pi),
                                                                           abs=1e-13)
    if yaw == 0.0:
        vhat = _unit(v)
        assert x @ np.cross(vhat, up) == pytest.approx(0.0, abs=1e-15)  # in the vertical plane
        assert math.acos(min(1.0, x @ vhat)) == pytest.approx(abs(pitch), abs=1e-7)
        if pitch == 0.0:
            assert x == pytest.approx(vhat, abs=1e-15)
    down = -up
    z_expected = _unit(down - (down @ x) * x)
    assert z == pytest.approx(z_expected, abs=1e-14)
    assert z @ down > 0.0
    assert y == pytest.approx(np.cross(z, x), abs=1e-15)
    assert y @ up == pytest.approx(0.0, abs=1e-15)  # horizontal
    assert y @ np.cross(x, up) > 0.0  # to the right of the flight direction, seen from above


def test_attitude_and_state_take_casadi_symbols():
    """Oracle: one formula for floats and symbols. The SX path evaluated at the same point equals
    the float path (quaternion, matrix, state)."""
    s = ca.SX.sym("s", 8)
    alt, speed, fpa, heading, lat, lon, pitch, yaw = (s[i] for i in range(8))
    q = orbit.ignition_attitude(fpa, heading, lat, lon, pitch, yaw)
    r, v = orbit.ignition_state(alt, speed, fpa, heading, lat, lon)
    f = ca.Function("f", [s], [q, orbit.quaternion_matrix(q), r, v])
    point = (700e3, 4850.0, 2 * DEG, 80 * DEG, 28.5 * DEG, 10 * DEG, 3 * DEG, -2 * DEG)
    qs, ms, rs, vs = (np.array(o) for o in f(point))
    rf, vf = orbit.ignition_state(*point[:6])
    assert qs.ravel() == pytest.approx(orbit.ignition_attitude(*point[2:]), abs=1e-15)
    assert ms == pytest.approx(orbit.attitude_matrix(*point[2:]), abs=1e-15)
    assert rs.ravel() == pytest.approx(rf, rel=1e-15)
    assert vs.ravel() == pytest.approx(vf, rel=1e-14, abs=1e-12)


# ------------------------------------------------------------------------------------------
# gravity


@pytest.mark.parametrize("j2", [False, True])
def test_gravity_is_minus_the_gradient_of_the_potential(j2):
    """Oracle: a = -grad U, with U written separately (gravity_potential) and differentiated by
    CasADi's AD; also the CasADi path equals the NumPy path."""
    r = ca.SX.sym("r", 3)
    f = ca.Function("f", [r], [-ca.gradient(orbit.gravity_potential(r, "earth", j2), r),
                               orbit.gravity_acceleration(r, "earth", j2)])
    for point in ([7.0e6, 1.0e5, 2.0e6], [-3.0e6, 5.5e6, -4.0e6], [1e5, -2e5, 6.9e6]):
        grad, sym = (np.array(o).ravel() for o in f(point))
        num = orbit.gravity_acceleration(np.array(point), "earth", j2)
        assert num == pytest.approx(grad, rel=1e-13)
        assert num == pytest.approx(sym, rel=1e-15)


def test_gravity_closed_forms():
    """Oracle: the textbook values. Inverse square mu / r^2 toward the centre; with J2 at the
    equator -mu/r^2 (1 + 3/2 J2 (R/r)^2), at the pole -mu/r^2 (1 - 3 J2 (R/r)^2) (the zonal J2
    acceleration evaluated by hand at z = 0 and at x = y = 0); (3, N) arrays evaluate column by
    column."""
    r = RE + 700e3
    g = orbit.gravity_acceleration(np.array([0.0, r, 0.0]))
    assert g == pytest.approx([0.0, -MU / r**2, 0.0], rel=1e-15, abs=1e-18)
    k = EARTH.j2 * (RE / r) ** 2
    assert orbit.gravity_acceleration(np.array([r, 0.0, 0.0]), j2=True)[0] == pytest.approx(
        -MU / r**2 * (1 + 1.5 * k), rel=1e-14)
    assert orbit.gravity_acceleration(np.array([0.0, 0.0, r]), j2=True)[2] == pytest.approx(
        -MU / r**2 * (1 - 3 * k), rel=1e-14)
    many = np.array([[r, 0.0], [0.0, 2 * r], [0.0, r]])
    out = orbit.gravity_acceleration(many, j2=True)
    assert out.shape == (3, 2)
    assert out[:, 1] == pytest.approx(orbit.gravity_acceleration(many[:, 1], j2=True), rel=1e-15)


def _coast(r0, v0, j2, duration):
    def rhs(_, s):
        return np.concatenate([s[3:], orbit.gravity_acceleration(s[:3], "earth", j2)])
    sol = solve_ivp(rhs, (0.0, duration), np.concatenate([r0, v0]), method="DOP853", rtol=1e-13,
                    atol=1e-9, dense_output=False, t_eval=np.linspace(0.0, duration, 41))
    assert sol.success
    return sol.y[:3].T, sol.y[3:].T


@pytest.mark.parametrize("j2", [False, True])
def test_coast_conserves_energy_and_angular_momentum(j2):
    """Oracle: conservation laws of a coast with zero thrust (SciPy DOP853, rtol 1e-13) over one and
    a half orbits of an eccentric, inclined orbit: the energy (with J2 its potential included) to
    1e-10 relative; without J2 the angular momentum vector, with J2 its z component (the field is
    axisymmetric about the pole), to 1e-10 relative."""
    r0, v0 = orbit.ignition_state(500e3, 8300.0, 3 * DEG, 40 * DEG, 20 * DEG, 0.0)
    period = orbit.orbital_elements(r0, v0).period
    rs, vs = _coast(r0, v0, j2, 1.5 * period)
    energy = np.array([orbit.specific_energy(r, v, "earth", j2) for r, v in zip(rs, vs)])
    h = np.cross(rs, vs)
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-10
    if j2:
        assert np.max(np.abs(h[:, 2] / h[0, 2] - 1.0)) < 1e-10
        assert np.max(np.abs(energy / orbit.specific_energy(r0, v0) - 1.0)) > 1e-6  # J2 matters
    else:
        assert np.max(np.linalg.norm(h - h[0], axis=1)) / np.linalg.norm(h[0]) < 1e-10


def test_horizontal_ignition_without_j2_stays_in_its_plane():
    """Oracle: the inverse-square force is central, so the motion stays in the plane of r0 and v0
    (to 1e-12 of the radius), over a whole orbit from a horizontal ignition."""
    r0, v0 = orbit.ignition_state(700e3, 7600.0, 0.0, 70 * DEG, 28.5 * DEG, 30 * DEG)
    normal = _unit(np.cross(r0, v0))
    rs, _ = _coast(r0, v0, False, orbit.orbital_elements(r0, v0).period)
    assert np.max(np.abs(rs @ normal) / np.linalg.norm(rs, axis=1)) < 1e-12


# ------------------------------------------------------------------------------------------
# elements


def coe2rv(p, e, i, raan, argp, nu, mu):
    """State from elements, written apart from spinopt (Curtis algorithm 4.5): the perifocal
    state turned by R3(-raan) R1(-i) R3(-argp)."""
    r_pf = p / (1 + e * math.cos(nu)) * np.array([math.cos(nu), math.sin(nu), 0.0])
    v_pf = math.sqrt(mu / p) * np.array([-math.sin(nu), e + math.cos(nu), 0.0])

    def r3(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    def r1(a):
        return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])

    q = r3(raan) @ r1(i) @ r3(argp)
    return q @ r_pf, q @ v_pf


@pytest.mark.parametrize("a, e, nu", [(7.0e6, 0.01, 0.3), (8.0e6, 0.3, 2.5), (4.2e7, 0.7, -1.0),
                                      (1.2e7, 0.95, 3.0)])
def test_vis_viva(a, e, nu):
    """Oracle: vis-viva. For a state built from a known semi-major axis by coe2rv, the speed obeys
    v^2 = mu (2/r - 1/a), and the elements give back a and the energy -mu / (2 a)."""
    r, v = coe2rv(a * (1 - e * e), e, 0.4, 1.0, 2.0, nu, MU)
    assert v @ v == pytest.approx(MU * (2 / np.linalg.norm(r) - 1 / a), rel=1e-13)
    el = orbit.orbital_elements(r, v)
    assert el.semi_major_axis == pytest.approx(a, rel=1e-12)
    assert el.specific_energy == pytest.approx(-MU / (2 * a), rel=1e-12)
    assert el.c3 == pytest.approx(-MU / a, rel=1e-12)


@pytest.mark.parametrize("alt, lat, heading", [(700e3, 28.5 * DEG, 90 * DEG), (300e3, -60 * DEG, 10 * DEG),
                                               (35786e3, 0.0, 90 * DEG)])
def test_circular_orbit_from_circular_speed(alt, lat, heading):
    """Oracle: the circular orbit. At the circular speed sqrt(mu/r), horizontal: e = 0 to rounding,
    perigee = apogee = the altitude, flight-path angle 0, period 2 pi sqrt(a^3/mu) with a = R + h;
    the argument of perigee and true anomaly undefined (None, with a note), the argument of
    latitude (or, equatorial, the true longitude) given."""
    rad = RE + alt
    r, v = orbit.ignition_state(alt, math.sqrt(MU / rad), 0.0, heading, lat, 0.0)
    el = orbit.orbital_elements(r, v)
    assert el.eccentricity < 1e-15
    assert el.perigee_altitude == pytest.approx(alt, rel=1e-12)
    assert el.apogee_altitude == pytest.approx(alt, rel=1e-12)
    assert el.flight_path_angle == pytest.approx(0.0, abs=1e-15)
    assert el.period == pytest.approx(2 * math.pi * math.sqrt(rad**3 / MU), rel=1e-12)
    assert el.argument_of_perigee is None and el.true_anomaly is None
    assert any("circular" in n for n in el.notes)
    if lat == 0.0:
        assert el.raan is None and el.argument_of_latitude is None
        assert el.true_longitude == pytest.approx(0.0, abs=1e-12)  # at +x, longitude 0
    else:
        # the state is at its greatest latitude |lat| when heading east or west, else in between
        assert math.sin(el.argument_of_latitude) * math.sin(el.inclination) == pytest.approx(
            math.sin(lat), rel=1e-12)


def test_curtis_example_4_3():
    """Oracle: published worked example. Curtis, "Orbital Mechanics for Engineering Students",
    example 4.3 (mu = 398600 km^3/s^2): r = (-6045, -3490, 2500) km, v = (-3.457, 6.618, 2.533)
    km/s give h = 58 310 km^2/s, i = 153.2 deg, RAAN = 255.3 deg, e = 0.1712, omega = 20.07 deg,
    theta = 28.45 deg, r_p = 7283 km, r_a = 10 290 km, a = 8788 km, T = 8200 s = 2.278 h (to the
    digits printed; the period was rounded to 8200 s before the hours)."""
    el = orbit.orbital_elements(np.array([-6045.0, -3490.0, 2500.0]) * 1e3,
                                np.array([-3.457, 6.618, 2.533]) * 1e3, CURTIS)
    assert el.angular_momentum / 1e6 == pytest.approx(58310, abs=5)
    assert el.inclination / DEG == pytest.approx(153.2, abs=0.05)
    assert el.raan / DEG == pytest.approx(255.3, abs=0.05)
    assert el.eccentricity == pytest.approx(0.1712, abs=5e-5)
    assert el.argument_of_perigee / DEG == pytest.approx(20.07, abs=0.005)
    assert el.true_anomaly / DEG == pytest.approx(28.45, abs=0.005)
    assert el.perigee_radius / 1e3 == pytest.approx(7283, abs=0.5)
    assert el.apogee_radius / 1e3 == pytest.approx(10290, abs=5)
    assert el.semi_major_axis / 1e3 == pytest.approx(8788, abs=0.5)
    assert el.period == pytest.approx(8200, abs=5)


def test_vallado_example_2_5():
    """Oracle: published worked example. Vallado, "Fundamentals of Astrodynamics and Applications",
    4th ed., example 2-5 (RV2COE, mu = 398600.4418 km^3/s^2): r = (6524.834, 6862.875, 6448.296)
    km, v = (4.901327, 5.533756, -1.976341) km/s give p = 11 067.790 km, a = 36 127.343 km,
    e = 0.832853, i = 87.870 deg, RAAN = 227.898 deg, omega = 53.38 deg, nu = 92.335 deg. Vallado's
    a and i carry rounding from his intermediate steps, 2e-7 of a and 9e-4 deg of i (Skyfield
    gives 36 127.3376 km and 87.8691 deg, as we do)."""
    el = orbit.orbital_elements(np.array([6524.834, 6862.875, 6448.296]) * 1e3,
                                np.array([4.901327, 5.533756, -1.976341]) * 1e3, VALLADO)
    assert el.angular_momentum**2 / VALLADO.mu / 1e3 == pytest.approx(11067.790, abs=0.01)
    assert el.semi_major_axis / 1e3 == pytest.approx(36127.343, rel=3e-7)
    assert el.eccentricity == pytest.approx(0.832853, abs=5e-7)
    assert el.inclination / DEG == pytest.approx(87.870, abs=1e-3)
    assert el.raan / DEG == pytest.approx(227.898, abs=5e-4)
    assert el.argument_of_perigee / DEG == pytest.approx(53.38, abs=0.005)
    assert el.true_anomaly / DEG == pytest.approx(92.335, abs=5e-4)


def _random_states(n, seed):
    """Elliptic and hyperbolic, prograde and retrograde, from random elements."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        e = rng.choice([rng.uniform(1e-4, 0.9), rng.uniform(1.05, 3.0)])
        rp = RE + rng.uniform(200e3, 5e7)
        nu_max = math.acos(-1 / e) if e > 1 else math.pi
        yield coe2rv(rp * (1 + e), e, rng.uniform(0.01, math.pi - 0.01), rng.uniform(0, 2 * math.pi),
                     rng.uniform(0, 2 * math.pi), rng.uniform(-0.9, 0.9) * nu_max, MU)


def test_elements_against_skyfield():
    """Oracle: an independent implementation, Skyfield's elementslib (its element code is written
    to match NASA JPL HORIZONS), on 200 random elliptic and hyperbolic, prograde and retrograde
    orbits: a, e, i, RAAN, omega, nu, perigee and apogee distances, period."""
    from skyfield.elementslib import OsculatingElements
    from skyfield.units import Distance, Velocity

    for r, v in _random_states(200, seed=18):
        ours = orbit.orbital_elements(r, v)
        sky = OsculatingElements(Distance(km=r / 1e3), Velocity(km_per_s=v / 1e3), None, MU / 1e9)
        assert ours.semi_major_axis / 1e3 == pytest.approx(sky.semi_major_axis.km, rel=1e-11)
        assert ours.eccentricity == pytest.approx(sky.eccentricity, rel=1e-11)
        assert ours.inclination == pytest.approx(sky.inclination.radians, abs=1e-12)
        for mine, theirs in ((ours.raan, sky.longitude_of_ascending_node.radians),
                             (ours.argument_of_perigee, sky.argument_of_periapsis.radians),
                             (ours.true_anomaly, sky.true_anomaly.radians)):
            assert math.remainder(mine - theirs, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        assert ours.perigee_radius / 1e3 == pytest.approx(sky.periapsis_distance.km, rel=1e-11)
        if ours.c3 < 0:
            assert ours.apogee_radius / 1e3 == pytest.approx(sky.apoapsis_distance.km, rel=1e-11)
            assert ours.period == pytest.approx(sky.period_in_days * 86400.0, rel=1e-11)
        else:
            assert ours.apogee_radius is None and ours.period is None


def test_elements_rebuild_the_state_including_degenerate_orbits():
    """Oracle: the independent coe2rv. The elements of a state rebuild it, for general orbits and
    for the degenerate ones with their substitute angles (Vallado's conventions): circular inclined
    (omega = 0, nu = argument of latitude), equatorial (RAAN = 0, omega = longitude of perigee;
    retrograde: i = 180 deg, the longitude counted in the direction of motion), circular
    equatorial (nu = true longitude)."""
    cases = list(_random_states(40, seed=5)) + [
        coe2rv(7.2e6, 0.0, 0.7, 1.0, 0.0, 2.0, MU), coe2rv(7.2e6, 0.2, 0.0, 0.0, 1.3, 2.2, MU),
        coe2rv(7.2e6, 0.2, math.pi, 0.0, 1.3, -2.2, MU), coe2rv(7.2e6, 0.0, 0.0, 0.0, 0.0, 4.0, MU),
        coe2rv(7.2e6, 0.0, math.pi, 0.0, 0.0, 4.0, MU)]
    for r, v in cases:
        el = orbit.orbital_elements(r, v)
        p = el.angular_momentum**2 / MU
        raan = 0.0 if el.raan is None else el.raan
        argp = (el.argument_of_perigee if el.argument_of_perigee is not None
                else el.longitude_of_perigee if el.longitude_of_perigee is not None else 0.0)
        nu = next(x for x in (el.true_anomaly, el.argument_of_latitude, el.true_longitude) if x is not None)
        r2, v2 = coe2rv(p, el.eccentricity, el.inclination, raan, argp, nu, MU)
        assert r2 == pytest.approx(r, abs=1e-7 * np.linalg.norm(r))
        assert v2 == pytest.approx(v, abs=1e-7 * np.linalg.norm(v))


def test_undefined_quantities_are_null_with_a_note_never_nan():
    """Oracle: the definitions. An escape orbit has no apogee and no period, a parabola no
    semi-major axis either; to_dict gives JSON null (json.dumps with allow_nan=False passes) and
    the keys of issue 18."""
    r = np.array([RE + 700e3, 0.0, 0.0])
    escape = orbit.orbital_elements(r, np.array([0.0, 12e3, 1e3]))
    parabola = orbit.orbital_elements(r, np.array([0.0, math.sqrt(2 * MU / r[0]), 0.0]))
    assert escape.c3 > 0 and escape.semi_major_axis < 0
    assert escape.apogee_altitude is None and escape.period is None
    assert any("escape" in n for n in escape.notes)
    assert parabola.semi_major_axis is None and parabola.apogee_altitude is None
    assert any("parabolic" in n for n in parabola.notes)
    for el in (escape, parabola):
        d = el.to_dict()
        json.dumps(d, allow_nan=False)
        assert d["apogee_altitude_km"] is None and d["period_s"] is None
        assert {"semi_major_axis_km", "eccentricity", "inclination_deg", "raan_deg",
                "argument_of_perigee_deg", "true_anomaly_deg", "perigee_altitude_km",
                "apogee_altitude_km", "period_s", "flight_path_angle_deg", "c3_km2_s2",
                "notes"} <= set(d)
    with pytest.raises(orbit.SpinoptError, match="rectilinear"):
        orbit.orbital_elements(r, np.array([3e3, 0.0, 0.0]))


def test_deviation_wraps_angles_and_keeps_the_keys():
    """Oracle: arithmetic. The deviation of two orbits either side of RAAN = 0 is the short way
    round (-2 deg, not 358 deg); its keys are the elements' (no body); undefined stays None."""
    a = orbit.orbital_elements(*coe2rv(7.2e6, 0.01, 0.5, 1 * DEG, 1.0, 0.5, MU))
    b = orbit.orbital_elements(*coe2rv(7.3e6, 0.01, 0.5, 359 * DEG, 1.0, 0.5, MU))
    d = b.deviation_from(a)
    assert d.raan == pytest.approx(-2 * DEG, abs=1e-9)
    assert d.semi_major_axis == pytest.approx(1e5 / (1 - 0.01**2), rel=1e-9)
    assert set(d.to_dict()) == set(a.to_dict()) - {"body"}
    c = orbit.orbital_elements(*coe2rv(7.2e6, 0.0, 0.5, 1 * DEG, 0.0, 0.5, MU))  # circular
    dc = c.deviation_from(a)
    assert dc.argument_of_perigee is None and dc.notes and "argument_of_perigee" in dc.notes[0]


# ------------------------------------------------------------------------------------------
# the exact sensitivities


def _jacobian(r, v):
    out = orbit.element_jacobian_function("earth")(r, v)
    return np.array(out[0]).ravel(), np.array(out[1])


def _row(name):
    return orbit.SMOOTH_ELEMENT_NAMES.index(name)


@pytest.mark.parametrize("speed", [7600.0, 8200.0, 9800.0])
def test_apogee_sensitivity_at_horizontal_burnout(speed):
    """Oracle: physics.md's first-order injection error. At horizontal burnout above the circular
    speed (perigee injection) r_a = r nu / (2 - nu) with nu = v^2 r / mu, so d r_a / d v =
    4 r nu / (v (2 - nu)^2), against the AD Jacobian along the velocity."""
    r, v = orbit.ignition_state(700e3, speed, 0.0, 90 * DEG, 28.5 * DEG, 0.0)
    _, jac = _jacobian(r, v)
    rn, nu = np.linalg.norm(r), speed**2 * np.linalg.norm(r) / MU
    exact = 4 * rn * nu / (speed * (2 - nu) ** 2)
    assert jac[_row("apogee_radius_m"), 3:] @ _unit(v) == pytest.approx(exact, rel=1e-10)
    assert jac[_row("apogee_altitude_m"), 3:] @ _unit(v) == pytest.approx(exact, rel=1e-10)


def test_gauss_variational_equations():
    """Oracle: Gauss's variational equations (Gauss's form of the planetary equations, Vallado ch. 9) for an impulse
    dv = (R, S, W) in the radial, along-track and orbit-normal directions: da = 2 a^2/h (e sin(nu) R
    + p/r S), de = (p sin(nu) R + ((p + r) cos(nu) + r e) S)/h, di = r cos(u) W / h, dRAAN =
    r sin(u) W / (h sin i); at the node (u = 0) di/dv_n = 1/v for a horizontal burnout
    (physics.md)."""
    for r, v in list(_random_states(20, seed=3))[:20]:
        el = orbit.orbital_elements(r, v)
        _, jac = _jacobian(r, v)
        rhat = _unit(r)
        w = _unit(np.cross(r, v))
        s = np.cross(w, rhat)
        h, e, nu, rn = el.angular_momentum, el.eccentricity, el.true_anomaly, np.linalg.norm(r)
        p, a, u, i = h * h / MU, el.semi_major_axis, el.argument_of_latitude, el.inclination
        jv = jac[:, 3:]
        assert jv[_row("semi_major_axis_m")] @ rhat == pytest.approx(2 * a * a / h * e * math.sin(nu),
                                                                     rel=1e-8, abs=1e-12 * abs(a) * rn / h)
        assert jv[_row("semi_major_axis_m")] @ s == pytest.approx(2 * a * a / h * p / rn, rel=1e-8)
        assert jv[_row("eccentricity")] @ rhat == pytest.approx(p * math.sin(nu) / h, rel=1e-8,
                                                               abs=1e-12 * p / h)
        assert jv[_row("eccentricity")] @ s == pytest.approx(((p + rn) * math.cos(nu) + rn * e) / h,
                                                            rel=1e-8, abs=1e-12 * p / h)
        assert jv[_row("inclination_rad")] @ w == pytest.approx(rn * math.cos(u) / h, rel=1e-8,
                                                               abs=1e-12 * rn / h)
        assert jv[_row("raan_rad")] @ w == pytest.approx(rn * math.sin(u) / (h * math.sin(i)), rel=1e-8,
                                                        abs=1e-12 * rn / h)
    r, v = orbit.ignition_state(700e3, 7700.0, 0.0, 60 * DEG, 0.0, 0.0)  # at the ascending node
    _, jac = _jacobian(r, v)
    assert jac[_row("inclination_rad"), 3:] @ _unit(np.cross(r, v)) == pytest.approx(1 / 7700.0, rel=1e-12)


def test_jacobian_against_finite_differences():
    """Oracle: central finite differences of the element function (steps 1 m and 1 mm/s, their
    truncation and rounding both below 1e-8 of each row's largest derivative; checked to 1e-7) for
    every smooth quantity, at an eccentric inclined orbit."""
    r, v = coe2rv(8.0e6, 0.15, 0.6, 1.1, 0.7, 2.0, MU)
    f = orbit.element_function("earth")
    x0 = np.concatenate([r, v])
    _, jac = _jacobian(r, v)

    def values(x):
        return np.array([float(o) for o in f(x[:3], x[3:])])

    for k, step in enumerate((1.0,) * 3 + (1e-3,) * 3):
        dx = np.zeros(6)
        dx[k] = step
        fd = (values(x0 + dx) - values(x0 - dx)) / (2 * step)
        scale = np.maximum(np.abs(jac).max(axis=1), 1e-300)
        assert np.all(np.abs(fd - jac[:, k]) <= 1e-7 * scale), orbit.SMOOTH_ELEMENT_NAMES


def test_element_function_names_and_values():
    """Oracle: the typed elements. The CasADi function's named outputs (units in the names) equal
    the float elements (angles mod 2 pi)."""
    f = orbit.element_function("earth")
    assert f.name_in() == ["r_m", "v_m_s"]
    assert f.name_out() == list(orbit.SMOOTH_ELEMENT_NAMES)
    jf = orbit.element_jacobian_function("earth")
    assert jf.name_out() == ["elements", "jacobian"]
    assert jf.size_out(1) == (len(orbit.SMOOTH_ELEMENT_NAMES), len(orbit.BURNOUT_STATE_NAMES))
    r, v = coe2rv(8.0e6, 0.15, 0.6, 1.1, 0.7, 2.0, MU)
    out = {k: float(x) for k, x in f(r_m=r, v_m_s=v).items()}
    el = orbit.orbital_elements(r, v)
    assert out["perigee_altitude_m"] == pytest.approx(el.perigee_altitude, rel=1e-14)
    assert out["apogee_altitude_m"] == pytest.approx(el.apogee_altitude, rel=1e-14)
    assert out["c3_m2_s2"] == pytest.approx(el.c3, rel=1e-14)
    for name in ("raan", "argument_of_perigee", "true_anomaly", "argument_of_latitude"):
        assert out[f"{name}_rad"] % (2 * math.pi) == pytest.approx(getattr(el, name), rel=1e-14)


# ------------------------------------------------------------------------------------------
# the problem file's trajectory section (spinopt.trajectory_spec)

from spinopt.errors import ProblemError  # noqa: E402
from spinopt.problem import problem_from_dict  # noqa: E402
from spinopt.trajectory_spec import TrajectorySpec  # noqa: E402

STAGE = {
    "name": "Scout-like injection",
    "vehicle": {"burn_time": "30 s", "thrust": "17.3 kN", "mass": ["304.3 kg", "97.5 kg"],
                "roll_inertia": ["8.8 kg*m^2", "2.8 kg*m^2"],
                "transverse_inertia": ["79 kg*m^2", "25 kg*m^2"], "nozzle_distance": "0.9 m"},
    "spin_rate": "120 rpm",
}
TRAJECTORY = {"body": "earth", "ignition": {
    "altitude": "700 km", "speed": "4850 m/s", "flight_path_angle": "0 deg", "heading": "90 deg",
    "latitude": "28.5 deg", "longitude": "0 deg"}}


def _data(trajectory=None, **top):
    """The stage with a trajectory section; ``trajectory`` entries "a.b" set (None deletes)."""
    t = json.loads(json.dumps(TRAJECTORY))
    for path, value in (trajectory or {}).items():
        *parents, last = path.split(".")
        node = t
        for p in parents:
            node = node.setdefault(p, {})
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
    data = json.loads(json.dumps(STAGE))
    data["trajectory"] = t
    for key, value in top.items():
        if key == "initial_speed":
            data["vehicle"]["initial_speed"] = value
        elif value is None:
            data.pop(key, None)
        else:
            data[key] = value
    return data


def _refused(match, trajectory=None, **top):
    with pytest.raises(ProblemError, match=match):
        problem_from_dict(_data(trajectory, **top), path="problems/x.yaml")


def test_trajectory_section_round_trips_to_si():
    """Oracle: exact unit factors by hand. A section in other units (nautical miles, ft/s, rad)
    reads as SI; heading and longitude are taken modulo a turn; the vehicle's initial speed is the
    ignition speed; pitch and yaw default to 0 and J2 to off."""
    problem = problem_from_dict(_data({
        "j2": True, "ignition.altitude": "378 nmi", "ignition.speed": "15912 ft/s",
        "ignition.flight_path_angle": "0.01 rad", "ignition.heading": "-90 deg",
        "ignition.longitude": "190 deg", "ignition.latitude": "-28.5 deg",
        "attitude": {"pitch": "1.5 deg", "yaw": "-0.25 deg"}}))
    t = problem.trajectory
    assert isinstance(t, TrajectorySpec) and t.body == "earth" and t.j2 is True
    assert t.ignition.altitude == pytest.approx(378 * 1852.0, rel=1e-15)
    assert t.ignition.speed == pytest.approx(15912 * 0.3048, rel=1e-15)
    assert problem.vehicle.initial_speed == t.ignition.speed
    assert t.ignition.flight_path_angle == pytest.approx(0.01, rel=1e-15)
    assert t.ignition.heading == pytest.approx(270 * DEG, rel=1e-15)
    assert t.ignition.longitude == pytest.approx(-170 * DEG, rel=1e-14)
    assert t.ignition.latitude == pytest.approx(-28.5 * DEG, rel=1e-15)
    assert (t.attitude.pitch, t.attitude.yaw) == pytest.approx((1.5 * DEG, -0.25 * DEG), rel=1e-15)
    assert t.body_constants is BODIES["earth"]
    plain = problem_from_dict(_data()).trajectory
    assert (plain.attitude.pitch, plain.attitude.yaw, plain.j2) == (0.0, 0.0, False)
    assert plain.ignition.longitude == 0.0 and math.copysign(1.0, plain.ignition.longitude) == 1.0
    # the ignition the models build from it (spinopt.models.orbit.ignition)
    ign = orbit.ignition(problem.trajectory)
    assert np.linalg.norm(ign.position) == pytest.approx(RE + 378 * 1852.0, rel=1e-15)
    assert ign.attitude_matrix[:, 0] == pytest.approx(orbit.attitude_matrix(
        0.01, 270 * DEG, -28.5 * DEG, -170 * DEG, 1.5 * DEG, -0.25 * DEG)[:, 0], abs=1e-15)
    assert ign.j2 and ign.body is BODIES["earth"]


def test_problem_without_trajectory_is_unchanged(scout):
    """Invariant: without a trajectory section the problem has none (the field defaults to None)
    and keeps its uniform gravity and initial speed as written."""
    assert scout.trajectory is None
    assert scout.vehicle.initial_speed == 4850.0 and scout.gravity == (0.0, 0.0, 0.0)
    assert not any(w.startswith("trajectory") for w in scout.warnings)


def test_trajectory_warnings():
    """Oracle: the documented warnings. Below 100 km (the Karman line) a vacuum burn is not
    credible, past the sphere of influence the two-body field is no model; both warn with the
    key and the value in km; a section at 700 km warns of nothing (the models fly it: the
    warning that they did not is gone with the orbit-aware burn)."""
    low = problem_from_dict(_data({"ignition.altitude": "700 m"}), path="problems/x.yaml")
    assert any("trajectory.ignition.altitude: 0.7 km is below 100 km" in w for w in low.warnings)
    far = problem_from_dict(_data({"ignition.altitude": "2e6 km"}))
    assert any("beyond the sphere of influence" in w for w in far.warnings)
    assert not [w for w in problem_from_dict(_data()).warnings if "trajectory" in w]


@pytest.mark.parametrize("changes, top, match", [
    ({"ignitoin": {}}, {}, r'problems/x\.yaml: trajectory\.ignitoin: unknown key "ignitoin" \(did you '
                           r'mean "ignition"\?\); valid keys here: body, j2, ignition, attitude, note'),
    ({"ignition.altitde": "1 km"}, {}, r'trajectory\.ignition\.altitde: unknown key.*"altitude"'),
    ({"attitude": {"roll": "1 deg"}}, {}, r"trajectory\.attitude\.roll: unknown key.*valid keys here: "
                                          r"pitch, yaw, note"),
    ({"body": "mars"}, {}, r"trajectory\.body: must be one of earth; got \"mars\""),
    ({"body": None}, {}, r'trajectory\.body: missing required key "body"'),
    ({"ignition.latitude": None}, {}, r'trajectory\.ignition\.latitude: missing required key'),
    ({"j2": "yes"}, {}, r"trajectory\.j2: must be true or false \(true adds J2 = 0\.00108262668"),
    ({"ignition.altitude": "-5 km"}, {}, r"trajectory\.ignition\.altitude: -5 km is below the surface "
                                         r"of earth .*6378 km.*e\.g\. altitude: 700 km"),
    ({"ignition.altitude": "700 kg"}, {}, r'trajectory\.ignition\.altitude: expected a length'),
    ({"ignition.speed": "4850 m"}, {}, r'trajectory\.ignition\.speed: expected a speed \(e\.g\. '
                                      r'"4850 m/s" or "15900 ft/s"\), got "4850 m" \(a length\)'),
    ({"ignition.speed": "0 m/s"}, {}, r"trajectory\.ignition\.speed: must be positive, got 0 m/s"),
    ({"ignition.speed": None}, {}, r"trajectory\.ignition\.speed: missing: the inertial speed at "
                                   r"ignition, e\.g\. speed: 4850 m/s$"),
    ({"ignition.latitude": "91 deg"}, {}, r"trajectory\.ignition\.latitude: 91 deg is out of range: a "
                                          r"latitude is in \[-90 deg, 90 deg\]"),
    ({"ignition.flight_path_angle": "90 deg"}, {}, r"flight_path_angle: 90 deg is out of range: .*"
                                                   r"strictly between -90 deg and 90 deg"),
    ({"ignition.flight_path_angle": "-1.5708 rad"}, {}, r"flight_path_angle: -90 deg is out of range"),
    ({"ignition.heading": "400 deg"}, {}, r"heading: 400 deg is out of range: .*\[0 deg, 360 deg\)"),
    ({"ignition.longitude": "-361 deg"}, {}, r"longitude: -361 deg is out of range"),
    ({"ignition.heading": "90"}, {}, r"trajectory\.ignition\.heading: \"90\" needs a unit"),
    ({"attitude": {"pitch": "90 deg"}}, {}, r"trajectory\.attitude\.pitch: 90 deg is out of range"),
    ({"attitude": {"pitch": "15 deg"}, "ignition.flight_path_angle": "80 deg"}, {},
     r"trajectory\.attitude\.pitch: 15 deg with the flight-path angle 80 deg points body x at 95 deg "
     r"from the local horizontal"),
    ({"attitude": {"yaw": "190 deg"}}, {}, r"trajectory\.attitude\.yaw: 190 deg is out of range: .*"
                                           r"\[-180 deg, 180 deg\]"),
    ({}, {"initial_speed": "4850 m/s"}, r"vehicle\.initial_speed: and trajectory\.ignition\.speed are "
                                        r"both given: .*remove vehicle\.initial_speed"),
    ({"ignition.speed": None}, {"initial_speed": "4850 m/s"},
     r"trajectory\.ignition\.speed: missing: .*it replaces vehicle\.initial_speed: move that value here"),
    ({}, {"gravity": ["0 m/s^2", "0 m/s^2", "-9.81 m/s^2"]},
     r"problems/x\.yaml: gravity: a uniform field .* cannot be given with a trajectory section.*"
     r"inverse square from trajectory\.body.*write gravity: off or remove it"),
])
def test_trajectory_refusals(changes, top, match):
    """Oracle: the rules of problems/README.md (trajectory), each message naming the file, the key,
    the rule, the value with its unit and the fix."""
    _refused(match, changes, **top)


def test_trajectory_and_gravity_off_and_missing_speed():
    """Oracle: the rules. ``gravity: off`` (no uniform field) is allowed beside a trajectory; with no
    trajectory the vehicle's initial speed is required, and the message names both ways to give
    it."""
    assert problem_from_dict(_data(gravity="off")).gravity == (0.0, 0.0, 0.0)
    data = _data()
    del data["trajectory"]
    with pytest.raises(ProblemError, match=r'vehicle\.initial_speed: missing required key "initial_speed": '
                                           r"the speed at ignition, .* or a trajectory section"):
        problem_from_dict(data)


def test_documented_trajectory_section_loads():
    """Oracle: problems/README.md's trajectory snippet (issue 18's) loads and means what its
    comments say: 700 km, 4850 m/s inertial as the initial speed, horizontal, east, 28.5 deg."""
    from pathlib import Path

    import yaml

    readme = (Path(__file__).resolve().parent.parent / "problems" / "README.md").read_text()
    snippet = readme[readme.index("### `trajectory`"):]
    snippet = snippet[snippet.index("```yaml") + 7:]
    data = json.loads(json.dumps(STAGE))
    data.update(yaml.safe_load(snippet[:snippet.index("```")]))
    problem = problem_from_dict(data)
    g = problem.trajectory.ignition
    assert (g.altitude, g.speed, g.flight_path_angle) == (700e3, 4850.0, 0.0)
    assert (g.heading, g.latitude, g.longitude) == pytest.approx((90 * DEG, 28.5 * DEG, 0.0), rel=1e-15)
    assert problem.vehicle.initial_speed == 4850.0 and problem.trajectory.j2 is False
    r, v = orbit.ignition_state(g.altitude, g.speed, g.flight_path_angle, g.heading, g.latitude, g.longitude)
    assert _unit(v) == pytest.approx(_geometry(r)[1], abs=1e-15)  # due east
