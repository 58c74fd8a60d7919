"""Tests of R-110's closed form (spinopt.r110; docs/r110-derivation.md).

Oracles, named in each test: an independent method (SciPy integration of R-110's own fitted
equations 15, 18, 21, 22 and 24; the linear model where R-110's approximations hold exactly; the
6-DOF for trends), R-110's published forms (eqs. 17, 19, 20), exact results, and invariants.
"""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from spinopt.backend import Backend
from spinopt.disturbances import DISTURBANCES
from spinopt.models import linear, r110
from spinopt.errors import SpinoptError
from spinopt.vehicle import DISTURBANCE_NAMES, PARAM_INDEX, PARAM_NAMES, Disturbance, Disturbances, Profile, Vehicle

from builders import MAGNITUDES, R110_DISTURBANCES, scout_vehicle, spherical_vehicle

RPM = 2 * math.pi / 60
DEG = math.pi / 180
# The closed form against a tight integration of the same (fitted) equations: only round-off.
CLOSED_FORM_AGREEMENT = 1e-8
# Against the linear model on a vehicle where R-110's approximations hold to the tables' accuracy.
EXACT_CASE_AGREEMENT = 1e-5
# The registry's disturbances the closed form has a term for, and those it refuses
REFUSED = tuple(d.name for d in DISTURBANCES if d.r110_refusal is not None)
TAKEN = [i for i, n in enumerate(DISTURBANCE_NAMES) if n not in REFUSED]


def exact_vehicle(c=0.05, n=601):
    """A stage on which R-110's approximations hold: I(t) = I0 e^{-beta t}, I_x/I = 0.11 constant,
    T/(mV) constant (m = m0 e^{-a t} with a = T/(m0 V0), so V = V0 e^{a t}; then eq. 24 is exact
    with k2 = 0), c = c'/I constant, l T constant (M/I exactly exponential). Tables of n points."""
    tb = 30.0
    t = np.linspace(0.0, tb, n)
    T, V0, m0 = 17.3e3, 4850.0, 304.3
    a = T / (m0 * V0)
    inertia = 79.0 * np.exp(-math.log(79 / 25) / tb * t)
    tab = lambda y: Profile(tuple(t), tuple(y))  # noqa: E731
    return Vehicle(burn_time=tb, thrust=Profile.constant(T), mass=tab(m0 * np.exp(-a * t)),
                   roll_inertia=tab(0.11 * inertia), transverse_inertia=tab(inertia),
                   nozzle_distance=Profile.constant(0.9), initial_speed=V0,
                   jet_damping="coefficient" if c else "none",
                   jet_damping_coefficient=tab(c * inertia) if c else None)


def fitted_equations_y(f, p0, column):
    """Y(t_b) from SciPy DOP853 (rtol 1e-12) on R-110's fitted equations, unit disturbance at
    azimuth 0: eq. 15 dw/dt = (-c + i n) w + m e^{(k + i p0) t}; eq. 18 dX/dt = -i w; eqs. 21, 22
    with the eq. 24 weight: d(Z)/dt = k1 C1 e^{C2bar t} (X + u e^{i p0 t}), Y = e^{-kbar (e^{k2 t} - 1)} Z."""
    lam = -f.damping + 1j * f.inertia_ratio * p0
    forcing, k = 0.0, 0.0
    if column < 3:
        name = r110.MOMENT_SOURCES[column]
        scale = p0 * p0 if name == "principal_axis_misalignment" else 1.0
        forcing, k = -1j * f.moments[name].value0 * scale, f.moments[name].rate
    u = 1.0 if column == 0 else 0.0

    def rhs(t, y):
        w, X = y[0] + 1j * y[1], y[2] + 1j * y[3]
        dw = lam * w + forcing * np.exp((k + 1j * p0) * t)
        dz = f.k1 * f.normalised_c1 * np.exp(f.C2bar * t) * (X + u * np.exp(1j * p0 * t))
        return [dw.real, dw.imag, (-1j * w).real, (-1j * w).imag, dz.real, dz.imag]

    y0 = [1.0 if column == 3 else 0.0, 0, 0, 0, 0, 0]
    y = solve_ivp(rhs, (0, f.burn_time), y0, method="DOP853", rtol=1e-12, atol=1e-16).y[:, -1]
    tb = f.burn_time
    kbar_term = f.k1 * tb * (math.expm1(f.k2 * tb) / (f.k2 * tb) if f.k2 else 1.0)
    return (y[4] + 1j * y[5]) * math.exp(-kbar_term)


@pytest.mark.parametrize("vehicle", [scout_vehicle(), scout_vehicle("mass_flow"),
                                     pytest.param(spherical_vehicle(), marks=pytest.mark.slow)],  # 10 s
                         ids=["scout", "scout-damped", "spherical"])
@pytest.mark.parametrize("options", [dict(fit="least_squares", inertia_ratio="ignition"),
                                     dict(fit="ignition", inertia_ratio="mean")])
def test_closed_form_matches_integration_of_r110_fitted_equations(vehicle, options):
    """Oracle: independent method, SciPy on R-110's own fitted equations (15, 18, 21, 22, 24). This
    checks the re-derived eqs. 25 and 26 (garbled in the OCR) to 1e-8, at spins from 0 to 400 rpm."""
    f = r110.fit_constants(vehicle, **options)
    for rpm in (0.0, 3.0, 80.0, 400.0):
        G = r110.gains(vehicle, [rpm * RPM], fitted=f)[0]
        for col in range(4):
            if rpm == 0 and col == 2:
                assert G[col] == 0  # the principal-axis moment is p0^2 eps (I_x - I)/I (eq. 32)
                continue
            ref = fitted_equations_y(f, rpm * RPM, col)
            assert abs(G[col] - ref) <= CLOSED_FORM_AGREEMENT * abs(ref), (rpm, col)


@pytest.mark.parametrize("c", [0.0, 0.05])
def test_agrees_with_linear_model_where_r110_approximations_hold(c):
    """Oracle: independent method, the linear model (no fits) on a vehicle where R-110's
    approximations hold (constant I_x/I and c, exponential M/I, constant T/(mV) so eq. 24 is exact).
    Agreement to 1e-5 also checks the eq. 24 normalisation (C1bar ~ e^{kbar}, not 1)."""
    veh = exact_vehicle(c)
    f = r110.fit_constants(veh)
    assert f.k2 == pytest.approx(0.0, abs=1e-8) and f.damping == pytest.approx(c)
    p = np.array([0.0, 5.0, 60.0, 120.0, 400.0]) * RPM
    GL, GR = linear.gains(veh, p)[:, TAKEN], r110.gains(veh, p, fitted=f)[:, TAKEN]
    scale = np.abs(GL).max(axis=1, keepdims=True)
    assert np.max(np.abs(GR - GL) / scale) < EXACT_CASE_AGREEMENT


def test_eq19_attitude_from_published_constants():
    """Oracle: R-110's published eq. 19a, 19b with its constants (17a, 17b, 20a to 20d) for a
    moment in the vertical plane at t = 0 (M_Y = M cos p0 t, eq. 11): theta + i psi = i X."""
    veh, p0 = scout_vehicle("mass_flow"), 80 * RPM
    delta = 1e-3
    # -i e^{i phi} = 1 puts the misalignment moment along +y at t = 0, as R-110 eq. 11
    dist = Disturbances(thrust_misalignment=Disturbance(delta, math.pi / 2))
    res = r110.simulate_r110(veh, dist, p0, n_points=301)
    f = res.info.fit
    k, c, n = f.moments["thrust_misalignment"].rate, f.damping, f.n
    C1 = f.constants["C1_thrust_misalignment"] * delta
    C2 = f.constants["C2_thrust_misalignment"] * delta
    A = (C2 * k - C1 * p0) / (k * k + p0 * p0)  # eq. 20a
    B = (C2 * p0 + C1 * k) / (k * k + p0 * p0)  # eq. 20b
    D = (c * (0 - C2) - n * C1) / (c * c + n * n)  # eq. 20c, w(0) = 0
    E = (n * (0 - C2) + c * C1) / (c * c + n * n)  # eq. 20d
    t = res.outputs["time"]
    ek, ec = np.exp(k * t), np.exp(-c * t)
    theta = A * (ek * np.cos(p0 * t) - 1) + B * ek * np.sin(p0 * t) - D * (ec * np.cos(n * t) - 1) \
        + E * ec * np.sin(n * t)  # eq. 19a
    psi = A * ek * np.sin(p0 * t) - B * (ek * np.cos(p0 * t) - 1) - D * ec * np.sin(n * t) \
        - E * (ec * np.cos(n * t) - 1)  # eq. 19b
    iX = 1j * res.directions["X"]
    scale = np.abs(iX).max()
    np.testing.assert_allclose(iX.real, theta, atol=1e-10 * scale)
    np.testing.assert_allclose(iX.imag, psi, atol=1e-10 * scale)
    np.testing.assert_allclose(res.outputs["pitch"], theta, atol=1e-10 * scale)


def test_zero_disturbance_linearity_and_azimuth():
    """Oracles: exact (zero disturbance, zero sigma) and invariants (linearity, azimuth rotation)."""
    veh, p0 = scout_vehicle(), 150 * RPM
    assert r110.simulate_r110(veh, Disturbances(), p0, n_points=51).sigma_final == 0.0
    G = r110.gains(veh, [p0])[0]
    res = r110.simulate_r110(veh, R110_DISTURBANCES, p0, n_points=51)
    amp = np.array([getattr(R110_DISTURBANCES, n).value * np.exp(1j * getattr(R110_DISTURBANCES, n).azimuth) for n in DISTURBANCE_NAMES])
    assert res.directions["Y"][-1] == pytest.approx(G @ amp, rel=1e-12)
    for name in (DISTURBANCE_NAMES[i] for i in TAKEN):
        y0 = r110.simulate_r110(veh, R110_DISTURBANCES.only(name, azimuth=0.0), p0, n_points=51).directions["Y"]
        y1 = r110.simulate_r110(veh, R110_DISTURBANCES.only(name, azimuth=2.1), p0, n_points=51).directions["Y"]
        np.testing.assert_allclose(y1, y0 * np.exp(2.1j), rtol=1e-12, atol=1e-20)
        s2 = r110.simulate_r110(veh, R110_DISTURBANCES.only(name, value=2 * MAGNITUDES[name]), p0, n_points=51)
        assert s2.sigma_final == pytest.approx(2 * abs(y0[-1]), rel=1e-12)


def test_removable_singularities_give_the_limit():
    """Oracle: continuity; k = 0 (constant M/I), c = 0, p0 = 0 and C2bar + lambda = 0 give finite
    values equal to those of nearby, non-singular cases."""
    tb = 30.0
    base = dict(burn_time=tb, thrust=Profile.constant(17.3e3), mass=Profile.linear(304.3, 97.5, tb),
                roll_inertia=Profile.constant(8.8), transverse_inertia=Profile.constant(79.0),
                nozzle_distance=Profile.constant(0.9), initial_speed=4850.0)
    flat = Vehicle(**base)  # k = 0 exactly for the misalignment and offset moments, c = 0
    f = r110.fit_constants(flat)
    assert f.moments["thrust_misalignment"].rate == pytest.approx(0.0, abs=1e-12)
    g0 = r110.gains(flat, [0.0, 1e-8, 1e-5, 50 * RPM], fitted=f)
    assert np.all(np.isfinite(g0))
    np.testing.assert_allclose(g0[1], g0[0], rtol=1e-7, atol=1e-12)
    # (the principal-axis gain is p0^2 times a finite limit: 6e-9 at 1e-5 rad/s)
    np.testing.assert_allclose(np.abs(g0[2]), np.abs(g0[0]), rtol=1e-4, atol=1e-7)
    # k -> 0: a slightly falling inertia, same spin
    tilted = Vehicle(**{**base, "transverse_inertia": Profile.linear(79.0, 79.0 * (1 - 1e-7), tb)})
    np.testing.assert_allclose(r110.gains(tilted, [50 * RPM])[0], g0[3], rtol=1e-6)
    # c -> 0
    damped = Vehicle(**{**base, "jet_damping": "coefficient",
                        "jet_damping_coefficient": Profile.constant(1e-7)})
    np.testing.assert_allclose(r110.gains(damped, [0.0, 50 * RPM]), g0[[0, 3]], rtol=1e-6)
    # C2bar + lambda = 0 at p0 = 0: damping c equal to C2bar
    c2 = f.C2bar
    onto = Vehicle(**{**base, "jet_damping": "coefficient",
                      "jet_damping_coefficient": Profile.constant(c2 * 79.0)})
    fo = r110.fit_constants(onto)
    assert fo.C2bar - fo.damping == pytest.approx(0.0, abs=1e-15)
    near = Vehicle(**{**base, "jet_damping": "coefficient",
                      "jet_damping_coefficient": Profile.constant(c2 * 79.0 * (1 + 1e-7))})
    np.testing.assert_allclose(r110.gains(onto, [0.0], fitted=fo), r110.gains(near, [0.0]), rtol=1e-5)


def test_true_resonance_raises():
    """Oracle: the rule; I_x/I = 1 with c + k = 0 makes eq. 17's denominators vanish at every spin:
    SpinoptError, not NaN. p0 = 0 alone is not resonance."""
    tb = 30.0
    sphere = Vehicle(burn_time=tb, thrust=Profile.constant(1e4), mass=Profile.linear(200.0, 60.0, tb),
                     roll_inertia=Profile.constant(10.0), transverse_inertia=Profile.constant(10.0),
                     nozzle_distance=Profile.constant(0.4), initial_speed=4000.0)
    with pytest.raises(SpinoptError, match="resonant"):
        r110.fit_constants(sphere)
    with pytest.raises(SpinoptError, match="resonant"):
        r110.sigma_function(sphere)


def _ripple(p, g):
    """Standard deviation of log sigma about a smooth (cubic in log p0) trend: the nutation ripple."""
    lp = np.log(p)
    return float(np.std(np.log(g) - np.polyval(np.polyfit(lp, np.log(g), 3), lp)))


def _envelope(g, width=20):
    return np.array([g[i:i + width].max() for i in range(0, len(g) - width, width)])


def test_r110_trends():
    """Oracle: R-110's published findings (figs. 7 to 15): sigma from principal-axis misalignment is
    nearly independent of spin; sigma from thrust misalignment and initial pitch rate falls steeply
    with spin; jet damping reduces sigma. On this stage damping reduces it as a smoothing: the
    ripple of sigma against spin (the free nutation left at burnout) shrinks several-fold and the
    envelope drops a little, while sigma at a single spin can rise by a few per cent (the linear
    model and the 6-DOF agree on that); the test checks the ripple and the envelope."""
    veh = scout_vehicle()
    p = np.linspace(60, 400, 341) * RPM
    G = np.abs(r110.gains(veh, p))
    eps = G[:, DISTURBANCE_NAMES.index("principal_axis_misalignment")]
    assert eps.max() / eps.min() < 1.25  # ripples of +-8 % about a flat trend
    delta = G[:, DISTURBANCE_NAMES.index("thrust_misalignment")]
    assert delta[-1] < 0.05 * delta[0]
    q0 = G[:, DISTURBANCE_NAMES.index("initial_pitch_rate")]
    assert q0[-1] < 0.3 * q0[0]
    for c, ripple_factor, envelope_factor in ((0.05, 0.3, 1.01), (0.5, 0.1, 0.99)):
        damped = Vehicle(**{**veh.__dict__, "jet_damping": "coefficient",
                            "jet_damping_coefficient": Profile.linear(c * 79.0, c * 25.0, 30.0)})
        Gd = np.abs(r110.gains(damped, p))
        for name in ("thrust_misalignment", "initial_pitch_rate"):
            i = DISTURBANCE_NAMES.index(name)
            assert _ripple(p, Gd[:, i]) < ripple_factor * _ripple(p, G[:, i])
            assert np.median(_envelope(Gd[:, i]) / _envelope(G[:, i])) < envelope_factor


def test_fit_options_and_reported_constants():
    """Oracle: exact values at ignition; the ignition fit reproduces T/(mV) and its log-slope at t = 0,
    eq. 24's weight value (C1bar = e^{kbar}) and slope (C2bar = k1 + k2) there; options are closed
    sets whose errors list the choices."""
    veh = scout_vehicle()
    f = r110.fit_constants(veh, 120 * RPM, fit="ignition", inertia_ratio="ignition")
    a0 = 17.3e3 / (304.3 * 4850.0)
    assert f.k1 == pytest.approx(a0, rel=1e-12)
    # d ln(T/(mV))/dt at 0 = -m'/m - T/(mV) for constant thrust
    assert f.k2 == pytest.approx((304.3 - 97.5) / 30 / 304.3 - a0, rel=1e-6)
    assert f.C1bar == pytest.approx(math.exp(f.kbar), rel=1e-12)
    assert f.C2bar == pytest.approx(f.k1 + f.k2, rel=1e-12)
    assert f.inertia_ratio == pytest.approx(8.8 / 79.0)
    assert f.n == pytest.approx(8.8 / 79.0 * 120 * RPM)
    m = f.moments["thrust_misalignment"]
    assert m.value0 == pytest.approx(0.9 * 17.3e3 / 79.0) and m.rate == pytest.approx(54 / 30 / 79, rel=1e-6)
    # eq. 32: principal-axis moment per unit eps and p0^2 is (I_x - I)/I at ignition (negative)
    assert f.moments["principal_axis_misalignment"].value0 == pytest.approx((8.8 - 79.0) / 79.0)
    info = r110.simulate_r110(veh, R110_DISTURBANCES, 120 * RPM, n_points=11, fit="ignition").info.to_dict()
    for key in ("fit", "inertia_ratio_option", "k1", "k2", "kbar", "C1bar", "C2bar", "n",
                "M0_thrust_misalignment", "k_thrust_misalignment", "C1_thrust_misalignment"):
        assert key in info
    mean = r110.fit_constants(veh, inertia_ratio="mean")
    assert mean.inertia_ratio != f.inertia_ratio
    with pytest.raises(SpinoptError, match="least_squares, ignition"):
        r110.fit_constants(veh, fit="cubic")
    with pytest.raises(SpinoptError, match="ignition, mean"):
        r110.fit_constants(veh, inertia_ratio="final")


def test_casadi_functions_match_numpy_and_differentiate():
    """Oracle: the NumPy evaluation of the same closed form and central finite differences."""
    veh = scout_vehicle("mass_flow")
    sf = r110.sigma_function(veh)
    assert sf.name_in() == ["params"] and sf.name_out() == ["sigma"]
    rng = np.random.default_rng(3)
    P = np.zeros((50, len(PARAM_NAMES)))
    P[:, 0] = rng.uniform(0, 400, 50) * RPM
    n = len(DISTURBANCE_NAMES)
    P[:, 1::2] = rng.uniform(0, 1e-3, (50, n))
    P[:, 2::2] = rng.uniform(-3, 3, (50, n))
    for name in REFUSED:  # R-110 has no term for these (test_refuses_what_it_has_no_term_for)
        P[:, PARAM_INDEX[name]] = 0.0
    batch = r110.sigma_batch(veh, P)
    for x, s in zip(P[:10], batch[:10]):
        assert float(sf(x)) == pytest.approx(s, rel=1e-10)
    gf = r110.gains_function(veh)
    g = np.array(gf(100 * RPM)).ravel()
    np.testing.assert_allclose(g[0::2] + 1j * g[1::2], r110.gains(veh, [100 * RPM])[0], rtol=1e-10)
    p = ca.SX.sym("p", len(PARAM_NAMES))
    jac = ca.Function("dsigma", [p], [ca.jacobian(sf(p), p)])
    x = P[0]
    j = np.array(jac(x)).ravel()
    for i in range(len(x)):
        h = 1e-6 * max(1.0, abs(x[i]))
        e = np.zeros(len(x))
        e[i] = h
        fd = (float(sf(x + e)) - float(sf(x - e))) / (2 * h)
        assert j[i] == pytest.approx(fd, rel=1e-5, abs=1e-7 * np.abs(j).max())
    assert np.all(np.isfinite(np.array(jac(np.zeros(len(x))))))


def test_warnings_report_failed_assumptions():
    """Oracle: the validity rules; the spherical motor's I_x/I varies 0.82 to 0.32 (R-110: only
    order-of-magnitude there), the damped Scout's c = c'/I is not constant, a slow spin breaks
    small angles, the undamped Scout at 120 rpm only carries its fit-quality notes (nearness to
    resonance alone is not a warning: it matters through the tilt and phase the rules measure)."""
    sph = r110.simulate_r110(spherical_vehicle(), R110_DISTURBANCES.only("thrust_misalignment"), 200 * RPM, n_points=101)
    assert any("I_x/I varies" in w for w in sph.warnings)
    damped = r110.sweep_r110(scout_vehicle("mass_flow"), R110_DISTURBANCES.only("initial_pitch_rate"), [120 * RPM])
    assert any("jet damping" in w for w in damped.warnings)
    slow = r110.simulate_r110(scout_vehicle(), R110_DISTURBANCES.only("thrust_misalignment"), 20 * RPM, n_points=201)
    assert any("peak body tilt" in w for w in slow.warnings)
    ok = r110.simulate_r110(scout_vehicle(), R110_DISTURBANCES.only("thrust_misalignment"), 120 * RPM, n_points=201)
    assert not any("tilt" in w or "resonance" in w or "I_x/I varies" in w for w in ok.warnings)


@pytest.mark.slow
def test_r110_close_to_sixdof_on_scout():
    """Oracle: independent method, the 6-DOF; on the Scout-like stage (I_x/I nearly constant) R-110's
    closed form is within 15 % of the truth for each disturbance at 120 and 240 rpm (its fits
    alone move sigma by several per cent)."""
    from spinopt.models import sixdof
    veh = scout_vehicle()
    sim = sixdof.SixDof.build(veh, backend=Backend())
    for name in DISTURBANCE_NAMES:
        dist = R110_DISTURBANCES.only(name)
        for rpm in (120.0, 240.0):
            p0 = rpm * RPM
            params = dist.params(p0)
            truth = sim.sigma_final(params, sixdof.steps_for(veh, p0, params[PARAM_INDEX["initial_pitch_rate"]]))
            got = float(r110.sigma_batch(veh, [params])[0])
            assert got == pytest.approx(truth, rel=0.15), (name, rpm)


def test_refuses_what_it_has_no_term_for():
    """A disturbance with the registry's ``r110_refusal`` is refused by name, with the reason and
    the fix, wherever its magnitude is known (a run, a sweep, a batch), and has gain 0."""
    veh = scout_vehicle()
    for name in REFUSED:
        d = Disturbances(**{name: Disturbance(1e-3, 0.0)})
        for call in (lambda: r110.simulate_r110(veh, d, 10.0), lambda: r110.sweep_r110(veh, d, [10.0]),
                     lambda: r110.sigma_batch(veh, [d.params(10.0)])):
            with pytest.raises(SpinoptError, match=f"{name}.*linear or sixdof"):
                call()
        assert r110.gains(veh, [10.0])[0, DISTURBANCE_NAMES.index(name)] == 0
