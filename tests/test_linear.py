"""Tests of the small-angle linear model (spinopt.models.linear; docs/models.md).

Each test names its oracle: an independent method (SciPy integration of the same complex ODE, the
6-DOF), exact results (zero disturbance, mpmath divided differences, the geometry of r x F), or
invariants (linearity, azimuth symmetry). The vehicles are built here, not read from files.
"""

import math
from pathlib import Path

import casadi as ca
import mpmath
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from builders import MAGNITUDES, MIXED_DISTURBANCES, amplitudes_of, scout_vehicle, spherical_vehicle
from spinopt.models import linear
from spinopt.errors import SpinoptError
from spinopt.vehicle import (
    DISTURBANCE_NAMES, PARAM_INDEX, PARAM_NAMES, Disturbances, Profile, Vehicle,
)

RPM = 2 * math.pi / 60
DEG = math.pi / 180
# SciPy reference tolerance (rtol) and the agreement the linear model promises.
REFERENCE_RTOL = 1e-10
AGREEMENT = 1e-4
# Divided differences: 7 nodes spread over |z| ~ 5 keep about 10 digits (1e-13 on low orders).
DD_AGREEMENT = 1e-9



def reference_y(vehicle, p0, amplitudes):
    """Y(t_b) by SciPy DOP853 (rtol 1e-10) on the model's complex ODE, written independently:
    dw/dt = (-c + i I_x p0 / I) w + (M_b/I) e^{i p0 t}, dX/dt = -i w, d(VY)/dt = (T/m)(X + u e^{i p0 t}).
    ``amplitudes``: complex x e^{i phi} per disturbance (DISTURBANCE_NAMES order); the offset
    drift's thrust point moves by ``b(t) D e(phi_D)``, ``b = (m(0) - m(t)) / (m(0) - m(t_b))``."""
    zd, zo, ze, zq, zD = amplitudes
    jxe = (vehicle.roll_inertia.initial - vehicle.transverse_inertia.initial) * ze
    m0, mb = vehicle.mass.sample(np.array([0.0, vehicle.burn_time]))

    def rhs(t, y):
        w, X = y[0] + 1j * y[1], y[2] + 1j * y[3]
        T, m = vehicle.thrust.sample(t), vehicle.mass.sample(t)
        I, Ix = vehicle.transverse_inertia.sample(t), vehicle.roll_inertia.sample(t)
        l = vehicle.nozzle_distance.sample(t)
        c = vehicle.sample_damping_coefficient(np.array([t]))[0] / I
        P = np.exp(1j * p0 * t)
        b = (m0 - m) / (m0 - mb)
        moment = -1j * (l * T * zd + T * zo + p0**2 * jxe + T * b * zD)  # r x F and -p0^2 J_xe (x cross e)
        dw = (-c + 1j * Ix * p0 / I) * w + moment / I * P
        dX = -1j * w
        dZ = T / m * (X + zd * P)
        return [dw.real, dw.imag, dX.real, dX.imag, dZ.real, dZ.imag, T / m]

    knots = sorted({0.0, vehicle.burn_time, *[t for p in (vehicle.roll_inertia, vehicle.transverse_inertia, vehicle.mass)
                                              for t in p.times if 0 < t < vehicle.burn_time]})
    y = np.array([zq.real, zq.imag, 0, 0, 0, 0, vehicle.initial_speed])
    for a, b in zip(knots[:-1], knots[1:]):
        y = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=REFERENCE_RTOL, atol=1e-15).y[:, -1]
    return (y[4] + 1j * y[5]) / y[6]


@pytest.mark.parametrize("vehicle, rpm", [
    (scout_vehicle(), 60.0), (scout_vehicle(), 400.0), (scout_vehicle("mass_flow"), 120.0), (spherical_vehicle(), 150.0),
    (spherical_vehicle(), 400.0),
])
def test_sigma_matches_tight_scipy_integration(vehicle, rpm):
    """Oracle: independent method, SciPy DOP853 at rtol 1e-10 on the same complex ODE.
    All five disturbances at different azimuths; sigma within 1e-4 relative."""
    p0 = rpm * RPM
    ref = reference_y(vehicle, p0, amplitudes_of(MIXED_DISTURBANCES))
    got = linear.simulate_linear(vehicle, MIXED_DISTURBANCES, p0).directions["Y"][-1]
    assert abs(abs(got) - abs(ref)) / abs(ref) < AGREEMENT
    assert abs(got - ref) / abs(ref) < AGREEMENT  # the direction too


def test_gains_match_scipy_per_disturbance():
    """Oracle: SciPy integration; each unit gain (damped Scout, 90 rpm) within 1e-6: the segment
    scheme is fourth order, far inside the 1e-4 asked."""
    veh, p0 = scout_vehicle("mass_flow"), 90 * RPM
    G = linear.gains(veh, [p0])[0]
    refs = []
    for i in range(len(DISTURBANCE_NAMES)):
        unit = np.zeros(len(DISTURBANCE_NAMES), dtype=complex)
        unit[i] = 1.0
        refs.append(reference_y(veh, p0, unit))
    for i, name in enumerate(DISTURBANCE_NAMES):
        # the drift's moment ramps up from zero and its response nearly cancels (1e-3 of the
        # offset's here): its error is measured on the offset's scale, per metre of either (2e-9;
        # against its own, 2e-6 at 200 segments, 1.2e-7 at 400, 9e-9 at 800: fourth order)
        scale = abs(refs[DISTURBANCE_NAMES.index("thrust_offset")]) if name == "thrust_offset_drift" else abs(refs[i])
        assert abs(G[i] - refs[i]) / scale < 1e-6, name


def test_exp_divided_differences_match_mpmath_in_confluences():
    """Oracle: exact, mpmath (40 digits) exp of the bidiagonal matrix, whose corner is the divided
    difference; nodes coincide (p0 = 0, c = 0, resonance) or nearly coincide."""
    mpmath.mp.dps = 40

    def exact(nodes):
        n = len(nodes)
        M = mpmath.zeros(n, n)
        for i, z in enumerate(nodes):
            M[i, i] = mpmath.mpc(z)
            if i + 1 < n:
                M[i, i + 1] = 1
        return complex(mpmath.expm(M)[0, n - 1])

    cases = [(0j, 0j), (1e-12j, 0j), (2j, 2j), (2j + 1e-9, 2j), (-0.1 + 5j, 5j), (0.29j, 0.31j),
             (-0.05 + 0.2j, 3j), (1e-7 - 1e-7j, 1e-8j)]
    for A, B in cases:
        dd = linear.ExpDividedDifferences([0.0, A, B])
        for cnt in [(0, 1, 1), (1, 1, 1), (2, 1, 2), (3, 2, 1), (4, 1, 2), (1, 2, 3), (2, 0, 2)]:
            nodes = [0.0] * cnt[0] + [A] * cnt[1] + [B] * cnt[2]
            ref = exact(nodes)
            # the recurrence loses a few digits on high-order differences over spread nodes
            assert abs(complex(dd(*cnt)) - ref) <= DD_AGREEMENT * abs(ref)


def test_zero_disturbance_gives_zero_sigma():
    """Oracle: exact; no disturbance, no deviation, at any spin including 0."""
    for p0 in (0.0, 120 * RPM):
        res = linear.simulate_linear(scout_vehicle(), Disturbances(), p0, n_points=101)
        assert res.sigma_final == 0.0
        assert np.all(res.outputs["body_tilt"] == 0.0)
    f = linear.sigma_function(scout_vehicle())
    assert float(f(np.r_[1.0, np.zeros(len(PARAM_NAMES) - 1)])) == 0.0


def test_linearity_and_superposition():
    """Oracle: invariant; sigma is linear in each disturbance and the combination is the sum of the
    gains with their azimuths (Y = sum G_i x_i e^{i phi_i})."""
    veh, p0 = scout_vehicle("mass_flow"), 150 * RPM
    res = linear.simulate_linear(veh, MIXED_DISTURBANCES, p0, n_points=201)
    y_all, G = res.directions["Y"][-1], res.info.gains  # gains on the same grid
    assert abs(y_all - G @ amplitudes_of(MIXED_DISTURBANCES)) < 1e-12 * abs(y_all)
    for name in DISTURBANCE_NAMES:
        s1 = linear.simulate_linear(veh, MIXED_DISTURBANCES.only(name), p0, n_points=101).sigma_final
        s3 = linear.simulate_linear(veh, MIXED_DISTURBANCES.only(name, value=3 * MAGNITUDES[name]), p0,
                                    n_points=101).sigma_final
        assert s3 == pytest.approx(3 * s1, rel=1e-12)


def test_azimuth_rotates_y_without_changing_sigma():
    """Oracle: invariant (axial symmetry); turning a disturbance's azimuth by phi turns Y by phi."""
    veh, p0 = scout_vehicle(), 100 * RPM
    for name in DISTURBANCE_NAMES:
        y0 = linear.simulate_linear(veh, MIXED_DISTURBANCES.only(name, azimuth=0.0), p0, n_points=101).directions["Y"]
        y1 = linear.simulate_linear(veh, MIXED_DISTURBANCES.only(name, azimuth=1.234), p0, n_points=101).directions["Y"]
        np.testing.assert_allclose(y1, y0 * np.exp(1.234j), rtol=1e-12, atol=1e-18)


def test_removable_singularities_give_the_limit():
    """Oracle: continuity; p0 -> 0 (all exponents vanish undamped) and c -> 0 give finite limits
    equal to the nearby values."""
    veh = scout_vehicle()
    g = linear.gains(veh, [0.0, 1e-9, 1e-6])
    assert np.all(np.isfinite(g))
    # (the principal-axis gain is p0^2 times a finite limit, so 0 at p0 = 0)
    np.testing.assert_allclose(np.abs(g[1]), np.abs(g[0]), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.abs(g[2]), np.abs(g[0]), rtol=1e-5, atol=1e-10)
    tiny = Vehicle(**{**veh.__dict__, "jet_damping": "coefficient",
                      "jet_damping_coefficient": Profile.constant(1e-9)})
    np.testing.assert_allclose(linear.gains(tiny, [0.0, 50 * RPM]), linear.gains(veh, [0.0, 50 * RPM]),
                               rtol=1e-8)


def _body_rate_derivative(vehicle, params, rates):
    """d(p, q, r)/dt of spinopt's 6-DOF right-hand side at ignition, body = reference axes."""
    from spinopt.models.sixdof import rhs_function

    x = np.zeros(13)
    x[3], x[6], x[10:13] = vehicle.initial_speed, 1.0, rates
    return np.array(rhs_function(vehicle)(0.0, x, params)).ravel()[10:13]


def _constant_stage(Ix=8.8, I=79.0, thrust=17.3e3, arm=0.9, damping=0.0):
    return Vehicle(burn_time=30.0, thrust=Profile.constant(thrust), mass=Profile.linear(304.3, 97.5, 30.0),
                   roll_inertia=Profile.constant(Ix), transverse_inertia=Profile.constant(I),
                   nozzle_distance=Profile.constant(arm), initial_speed=4850.0,
                   jet_damping="coefficient" if damping else "none",
                   jet_damping_coefficient=Profile.constant(damping) if damping else None)


def test_thrust_forcing_follows_r_cross_f():
    """Independent method: spinopt's 6-DOF right-hand side (M = r x F from the conventions'
    nozzle point and thrust direction, solved with the full inertia tensor) against the forcing
    the linear model is built on: a body at rest gets dw/dt = M_b / I with M_y + i M_z =
    -i l T delta e^{i phi} (misalignment) and -i T d e^{i phi} (offset), to first order."""
    l, T, I, phi = 0.9, 17.3e3, 79.0, 0.8
    veh = _constant_stage(I=I, thrust=T, arm=l)
    for name, size, expected in (("thrust_misalignment", 1e-6, -1j * l * T / I),
                                 ("thrust_offset", 1e-6, -1j * T / I)):
        params = Disturbances().only(name, size, phi).params(0.0)
        dp, dq, dr = _body_rate_derivative(veh, params, (0.0, 0.0, 0.0))
        assert (dq + 1j * dr) / (size * np.exp(1j * phi)) == pytest.approx(expected, rel=1e-6)
        assert abs(dp) < 1e-9 * abs(expected) * size


def test_product_of_inertia_linearisation_of_euler_equations():
    """Independent method: spinopt's 6-DOF right-hand side (J dw/dt = M - w x Jw - C w with
    J = diag(Ix, I, I) + J_xe (x e^T + e x^T), J_xe from Vehicle.product_of_inertia, solved by
    its Schur complement) at tiny J_xe, q, r against the linear model's transverse equation
    dw_b/dt = -c w_b - i (1 - Ix/I) p w_b - i p^2 J_xe e^{i phi} / I (the coupling through J^-1
    included), and dp/dt of second order."""
    Ix, I, cp, p, phi = 8.8, 79.0, 3.0, 12.0, 0.6
    veh = _constant_stage(Ix=Ix, I=I, thrust=0.0, damping=cp)
    for jxe, q, r in ((1e-7, 0.0, 0.0), (0.0, 2e-7, -1e-7), (1e-7, 2e-7, 3e-7)):
        eps = 0.5 * math.atan(2 * jxe / (Ix - I))  # R-110 eq. 31 inverted
        assert veh.product_of_inertia(eps) == pytest.approx(jxe, rel=1e-12, abs=1e-30)
        params = Disturbances().only("principal_axis_misalignment", eps, phi).params(p)
        dom = _body_rate_derivative(veh, params, (p, q, r))
        wb = q + 1j * r
        lin = -cp / I * wb - 1j * (1 - Ix / I) * p * wb - 1j * p**2 * jxe * np.exp(1j * phi) / I
        assert abs(dom[1] + 1j * dom[2] - lin) < 1e-9 * max(abs(lin), 1e-12)
        assert abs(dom[0]) < 1e-10


def test_casadi_functions_match_numpy_and_differentiate():
    """Oracle: the NumPy evaluation of the same map (same grid) and central finite differences."""
    veh = scout_vehicle("mass_flow")
    gf = linear.gains_function(veh)
    assert gf.name_in() == ["spin_rate"] and gf.name_out() == ["gains"]
    grid_max = linear.DEFAULT_MAX_SPIN_RATE
    for p0 in (0.0, 30 * RPM, 300 * RPM):
        g = np.array(gf(p0)).ravel()
        np.testing.assert_allclose(g[0::2] + 1j * g[1::2], linear.gains(veh, [p0, grid_max])[0],
                                   rtol=1e-6)
    sf = linear.sigma_function(veh, peaks=True)
    assert sf.name_out() == ["sigma", "peak_body_tilt", "peak_angle_of_attack"]
    x = np.array([120 * RPM, 1e-3, 0.3, 1e-3, 1.1, 2e-3, -0.5, 1e-2, 2.0, 1.5e-3, -1.3])
    G = linear.gains(veh, [x[0], grid_max])[0]
    assert float(sf(x)[0]) == pytest.approx(float(linear.sigma_from_gains(G, x)), rel=1e-6)
    p = ca.MX.sym("p", len(PARAM_NAMES))
    jac = ca.Function("dsigma", [p], [ca.jacobian(sf(p)[0], p)])
    j = np.array(jac(x)).ravel()
    for i in range(len(x)):
        h = 1e-6 * max(1.0, abs(x[i]))
        e = np.zeros(len(x))
        e[i] = h
        fd = (float(sf(x + e)[0]) - float(sf(x - e)[0])) / (2 * h)
        assert j[i] == pytest.approx(fd, rel=1e-5, abs=1e-7 * np.abs(j).max())
    assert np.all(np.isfinite(np.array(jac(np.zeros(len(x))))))


def test_simulate_result_layout():
    """Oracle: invariants of the result; Y(0) = 0, sigma = |Y|, burnout sigma = |sum G_i x_i e^{i phi}|,
    tilt and angle of attack from X and Y."""
    veh, p0 = scout_vehicle(), 120 * RPM
    res = linear.simulate_linear(veh, MIXED_DISTURBANCES, p0, n_points=301)
    o = res.outputs
    for key in ("time", "sigma", "gamma", "lambda", "pitch", "yaw", "body_tilt", "angle_of_attack",
                "transverse_rate", "spin", "speed"):
        assert o[key].shape == o["time"].shape
    assert o["time"][0] == 0.0 and o["time"][-1] == veh.burn_time
    Y, X = res.directions["Y"], res.directions["X"]
    assert Y[0] == 0 and X[0] == 0
    np.testing.assert_allclose(o["sigma"], np.abs(Y))
    np.testing.assert_allclose(o["angle_of_attack"], np.abs(X - Y))
    G = res.info.gains
    assert res.sigma_final == pytest.approx(abs(G @ amplitudes_of(MIXED_DISTURBANCES)), rel=1e-12)
    assert res.peak_body_tilt == pytest.approx(o["body_tilt"].max())
    sw = linear.sweep_linear(veh, MIXED_DISTURBANCES, [p0])
    assert sw.sigma[0] == pytest.approx(res.sigma_final, rel=1e-6)


def test_sigma_bounds_from_gains():
    """Oracle: exact; the worst case over azimuths is attained by aligning the phases, and the RSS
    bound lies between the largest term and the worst case."""
    G = linear.gains(scout_vehicle(), [80 * RPM])[0]
    mags = np.array([MAGNITUDES[n] for n in DISTURBANCE_NAMES])
    worst = linear.sigma_worst_case(G, mags)
    params = np.zeros(len(PARAM_NAMES))
    params[0] = 80 * RPM
    for i, n in enumerate(DISTURBANCE_NAMES):
        params[PARAM_INDEX[n]] = mags[i]
        params[PARAM_INDEX[n + "_azimuth"]] = -np.angle(G[i])
    assert float(linear.sigma_from_gains(G, params)) == pytest.approx(worst, rel=1e-12)
    rss = linear.sigma_rss(G, mags)
    assert np.max(np.abs(G) * mags) <= rss <= worst


def test_warnings_when_small_angles_fail():
    """Oracle: the validity rules, whose tiers follow the errors measured against the 6-DOF
    (models.validity): a slow spin cones the body far beyond 5 deg and is called invalid; the
    spherical motor at 300 rpm loses 0.19 rad of nutation phase (minor: a few per cent); a
    well-spun Scout, and the spherical motor at 400 rpm with a small misalignment (near resonance,
    0.06 % off the 6-DOF), are clean; a sweep gives one warning per tier reached."""
    one = MIXED_DISTURBANCES.only("thrust_misalignment")
    slow = linear.simulate_linear(scout_vehicle(), one, 20 * RPM, n_points=201)
    assert any("peak body tilt" in w and "outside the small-angle model" in w for w in slow.warnings)
    ok = linear.simulate_linear(scout_vehicle(), one, 120 * RPM, n_points=201)
    assert ok.warnings == ()
    sph = linear.simulate_linear(spherical_vehicle(), one, 300 * RPM, n_points=201)
    assert len(sph.warnings) == 1 and "nutation phase lost 0.19 rad" in sph.warnings[0]
    assert "up to a few per cent" in sph.warnings[0]
    small = MIXED_DISTURBANCES.only("thrust_misalignment", value=0.02 * DEG)
    assert linear.simulate_linear(spherical_vehicle(), small, 400 * RPM, n_points=201).warnings == ()
    sw = linear.sweep_linear(scout_vehicle(), one, np.linspace(10, 300, 30) * RPM)
    tiers = [w for w in sw.warnings if "peak body tilt" in w]
    assert len(tiers) == 3  # invalid, major and minor, each once with its spin range
    assert "outside the small-angle model" in tiers[0] and "2 to 15 %" in tiers[1] and "a few per cent" in tiers[2]


def test_bad_input_is_an_error():
    """Oracle: the contract; negative or non-finite spin rates and wrong parameter shapes raise
    SpinoptError (a ValueError)."""
    with pytest.raises(SpinoptError):
        linear.gains(scout_vehicle(), [-1.0])
    with pytest.raises(SpinoptError):
        linear.simulate_linear(scout_vehicle(), MIXED_DISTURBANCES, float("nan"))
    with pytest.raises(SpinoptError):
        linear.sigma_from_gains(np.zeros(4), np.zeros(5))


# ------------------------------------------------------------------------------------------------
# Against the 6-DOF (spinopt.sixdof): the independent truth model
# ------------------------------------------------------------------------------------------------
# The promise: within 1 % of the 6-DOF wherever the linear model does not flag itself. (A promise
# on peak tilt alone, under 3 deg, fails on the spherical motor at 1.5 to 3 deg, where large
# coning shifts the nutation phase over its ~400 nutation radians; the phase warning covers it.)
SIXDOF_TOLERANCE = 0.01


@pytest.mark.slow
@pytest.mark.parametrize("damping", ["none", "mass_flow"])
@pytest.mark.parametrize("example", ["scout_like", "spherical_motor"])
def test_linear_is_within_one_percent_wherever_it_does_not_warn(example, damping):
    """Oracle: independent method, the 6-DOF, on sweeps dense enough to resolve sigma's ripple
    (2.4 rpm period on the spherical motor). Wherever the linear model raises neither its tilt
    warning (> 5 deg) nor its nutation-phase warning (> 0.1 rad lost), it is within 1 % of the
    6-DOF, each disturbance alone at R-110's magnitudes, 60 to 400 rpm; where it is more than
    1 % off, one of the two warnings fires (the sweep's warnings say so too)."""
    from spinopt import load_problem
    from spinopt.simulation import sweep
    from spinopt.study import STUDY_MAGNITUDES, linear_warns, study_problem, study_spin_rates

    problem = load_problem(Path(__file__).resolve().parent.parent / "problems" / f"{example}.yaml")
    rates = study_spin_rates(problem, (60, 400), 57)
    for name in STUDY_MAGNITUDES:
        prob = study_problem(problem, name, damped=(damping == "mass_flow"))
        res = sweep(prob, rates, models=("sixdof", "linear"))
        err = np.abs(res.sigma["linear"] / res.sigma["sixdof"] - 1)
        warned = linear_warns(res)
        assert np.all(err[~warned] < SIXDOF_TOLERANCE), (name, float(err[~warned].max()))
        if np.any(err > SIXDOF_TOLERANCE):
            assert any("nutation phase" in w or "exceeds 5 deg" in w for w in res.warnings)
