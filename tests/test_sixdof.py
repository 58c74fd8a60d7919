"""The 6-DOF truth model against exact solutions, a published case, CVODES and invariants.

Vehicles are built directly in SI here so these tests stand on the dynamics alone; the problem
files are tested in test_problem.py and end to end in test_cli.py.
"""

import math
from dataclasses import replace
from functools import lru_cache

import casadi as ca
import numpy as np
import pytest
from scipy.special import fresnel

from builders import problem, scout_vehicle, spherical_vehicle
from spinopt.backend import Backend
from spinopt.simulation import simulate
from spinopt.models.sixdof import (  # noqa: I001
    sixdof_model,
    N_SCALES, N_STATES, NOMINAL_SCALES, SCALE_INDEX, SCALE_NAMES, SixDof, cvodes_integrator,
    initial_state, steps_for, steps_for_burn,
)
from spinopt.vehicle import PARAM_NAMES, Disturbance, Disturbances, Profile, Vehicle

RPM = 2 * math.pi / 60
DEG = math.pi / 180

SCOUT_VEHICLE = scout_vehicle()
SCOUT_VEHICLE_DAMPED = scout_vehicle("mass_flow")
# problems/spherical_motor.yaml in SI: I_x/I from 0.82 to 0.32, tables with a breakpoint at 15 s.
SPHERICAL_VEHICLE = spherical_vehicle()
ALL_DISTURBANCES = Disturbances(
    thrust_misalignment=Disturbance(0.1 * DEG, 0.3),
    thrust_offset=Disturbance(0.5e-3, 1.1),
    principal_axis_misalignment=Disturbance(0.1 * DEG, 2.0),
    initial_pitch_rate=Disturbance(0.5 * DEG, -0.7),
)


def cvodes_sigma(vehicle, params, gravity=(0.0, 0.0, 0.0)):
    sigma, xf = _cvodes_sigma(vehicle, tuple(map(float, params)), tuple(gravity))
    return sigma, xf.copy()


@lru_cache(maxsize=None)
def _cvodes_sigma(vehicle, params, gravity):
    f = cvodes_integrator(vehicle, gravity, np.array([0.0, vehicle.burn_time]))
    xf = np.array(f(x0=initial_state(vehicle, ca.DM(params)), p=params)["xf"]).ravel()
    return math.atan2(math.hypot(xf[4], xf[5]), xf[3]), xf


@lru_cache(maxsize=None)
def dp5(vehicle, gravity=(0.0, 0.0, 0.0)):
    """The compiled dp5_nonrolling 6-DOF of a vehicle, built once per test session."""
    return SixDof.build(vehicle, gravity, method="dp5_nonrolling")


def test_torque_free_axisymmetric_body_keeps_invariants():
    """Exact: a torque-free, constant-mass axisymmetric body keeps |H|, energy and spin, and its
    transverse rate turns at (1 - Ix/I) p in body axes (Euler's equations, closed form)."""
    ix, it, p0, q0 = 2.0, 10.0, 12.0, 0.3
    veh = Vehicle(burn_time=10.0, thrust=Profile.constant(0.0), mass=Profile.constant(100.0),
                  roll_inertia=Profile.constant(ix), transverse_inertia=Profile.constant(it),
                  nozzle_distance=Profile.constant(1.0), initial_speed=100.0)
    prob = problem(veh, Disturbances(initial_pitch_rate=Disturbance(q0)), p0 / RPM)
    # RK4 is not symplectic: |H| and energy drift by its truncation error, ~1e-9 at 100 steps a turn.
    traj = simulate(prob, backend=Backend(compile="vm"), steps_per_revolution=100)
    p, q, r = (traj.outputs["spin"], *(np.array(sixdof_model(veh, (0, 0, 0), Backend(compile="vm")).record(
        prob.disturbances.params(p0), traj.info.steps)[1][11:13])))
    h = np.sqrt((ix * p) ** 2 + (it * q) ** 2 + (it * r) ** 2)
    energy = 0.5 * (ix * p**2 + it * (q**2 + r**2))
    assert np.max(np.abs(h / h[0] - 1)) < 1e-8
    assert np.max(np.abs(energy / energy[0] - 1)) < 1e-8
    assert np.max(np.abs(p - p0)) < 1e-12
    lam = (1 - ix / it) * p0
    t = traj.time
    assert np.max(np.abs(q - q0 * np.cos(lam * t))) < 1e-5 * q0  # RK4 phase error, ~5e-6 rad
    assert np.max(np.abs(r + q0 * np.sin(lam * t))) < 1e-5 * q0
    assert np.max(np.abs(traj.outputs["quaternion_norm"] - 1)) < 1e-7


def test_non_spinning_body_with_thrust_offset_matches_fresnel_closed_form():
    """Exact: constant T, m, I and an offset d at azimuth 0 give the moment -d T about z, so the
    yaw angle is psi = -a t^2 with a = d T / (2 I), and v_y = (T/m) int sin(psi) (Fresnel)."""
    thrust, mass, it, d, tb, v0 = 1000.0, 200.0, 50.0, 2e-4, 20.0, 1000.0  # yaw reaches -0.8 rad
    veh = Vehicle(burn_time=tb, thrust=Profile.constant(thrust), mass=Profile.constant(mass),
                  roll_inertia=Profile.constant(5.0), transverse_inertia=Profile.constant(it),
                  nozzle_distance=Profile.constant(1.0), initial_speed=v0)
    prob = problem(veh, Disturbances(thrust_offset=Disturbance(d)), 0.0)
    traj = simulate(prob, backend=Backend(compile="vm"))
    a = d * thrust / (2 * it)
    scale = math.sqrt(math.pi / (2 * a))
    s_f, c_f = fresnel(tb / scale)
    vx = v0 + thrust / mass * scale * c_f
    vy = -thrust / mass * scale * s_f
    v = traj.outputs["velocity"][:, -1]
    assert v[0] == pytest.approx(vx, rel=1e-8)
    assert v[1] == pytest.approx(vy, rel=1e-8)
    assert abs(v[2]) < 1e-12
    assert traj.outputs["yaw"][-1] == pytest.approx(-a * tb**2, rel=1e-10)


def _cylinder(exit_radius):
    """Eke and Nanjangud's uniformly burning cylinder (docs/provenance.md)."""
    rho, length, radius, mdot, tb = 1020.0, 1.0, 1.0, 32.04, 99.0
    h = length / 2
    m0 = rho * math.pi * radius**2 * length
    mf = m0 - mdot * tb
    k1sq = radius**2 / 4 + h**2 / 3
    k3sq = radius**2 / 2
    return Vehicle(
        burn_time=tb, thrust=Profile.constant(mdot * 5.0), mass=Profile.linear(m0, mf, tb),
        roll_inertia=Profile.linear(m0 * k3sq, mf * k3sq, tb),
        transverse_inertia=Profile.linear(m0 * k1sq, mf * k1sq, tb),
        nozzle_distance=Profile.constant(h), initial_speed=10.0,
        nozzle_exit_radius=exit_radius, jet_damping="mass_flow"), m0, k1sq, h


def test_eke_nanjangud_uniform_burn_cylinder_transverse_rate_decay():
    """Published: Nanjangud and Eke (J. Astronaut. Sci. 64(2), 2017), uniformly burning cylinder:
    |omega_t| = omega0 (m/m0)^(2 h^2 / (3 k1^2)) = 0.2 (m/m0)^0.5, spin constant; 0.0200 rad/s at
    burnout. Exhaust through the whole aft face (exit radius R)."""
    veh, m0, k1sq, h = _cylinder(exit_radius=1.0)
    exponent = 2 * h**2 / (3 * k1sq)
    assert exponent == pytest.approx(0.5)
    # spin 0.3 rad/s, transverse 0.2 rad/s
    prob = problem(veh, Disturbances(initial_pitch_rate=Disturbance(0.2)), 0.3 / RPM)
    traj = simulate(prob, backend=Backend(compile="vm"))
    ratio = veh.mass.sample(traj.time) / m0
    expected = 0.2 * ratio**exponent
    # RK4 truncation grows as m -> 0.01 m0 (c/I ~ 1/m); 1e-5 relative over the whole burn.
    assert np.max(np.abs(traj.outputs["transverse_rate"] / expected - 1)) < 1e-5
    # The published 0.0200 rad/s is rounded: m/m0 is 0.01013 at 99 s, so 0.2 sqrt(m/m0) = 0.02013.
    assert traj.outputs["transverse_rate"][-1] == pytest.approx(0.0200, abs=2e-4)
    assert np.max(np.abs(traj.outputs["spin"] - 0.3)) < 1e-12


def test_point_exit_damping_makes_the_cylinder_anti_damped():
    """Published (same source): without the exit-radius term R-110's point-exit c' is negative for
    this cylinder, c' = mdot (h^2 - k1^2) < 0, and the transverse rate grows."""
    veh, m0, k1sq, h = _cylinder(exit_radius=0.0)
    prob = problem(veh, Disturbances(initial_pitch_rate=Disturbance(0.2)), 0.3 / RPM)
    traj = simulate(prob, backend=Backend(compile="vm"))
    assert traj.outputs["transverse_rate"][-1] > 0.2
    ratio = veh.mass.sample(traj.time[-1]) / m0
    # c'/I = -mdot (h^2 - k1^2) / (m k1^2) => |omega_t| ~ (m/m0)^((h^2 - k1^2)/k1^2)
    assert traj.outputs["transverse_rate"][-1] == pytest.approx(0.2 * ratio ** ((h**2 - k1sq) / k1sq), rel=1e-5)


@pytest.mark.parametrize("vehicle", [SCOUT_VEHICLE, SCOUT_VEHICLE_DAMPED], ids=["undamped", "mass_flow"])
def test_rk4_matches_cvodes(vehicle):
    """Independent method: fixed-step RK4 (fine step) against adaptive CVODES, 1e-6 relative in sigma,
    all four disturbances at once."""
    sim = SixDof.build(vehicle)
    params = ALL_DISTURBANCES.params(120 * RPM)
    n = steps_for(vehicle, 120 * RPM, steps_per_revolution=128)
    rk = sim.sigma_final(params, n)
    cv, _ = cvodes_sigma(vehicle, params)
    assert rk == pytest.approx(cv, rel=1e-6)


@pytest.mark.parametrize("spin_rpm", [40, 120, 400])
@pytest.mark.parametrize("name", ["thrust_misalignment", "thrust_offset", "principal_axis_misalignment",
                                  "initial_pitch_rate"])
def test_default_step_keeps_sigma_within_1e4_of_cvodes(name, spin_rpm):
    """Independent method: the default 40 steps per revolution stays within 1e-4 relative of CVODES
    for each disturbance alone (the accuracy the default promises)."""
    sim = sixdof_model(SCOUT_VEHICLE, (0.0, 0.0, 0.0))
    params = ALL_DISTURBANCES.only(name).params(spin_rpm * RPM)
    q0 = ALL_DISTURBANCES.only(name).initial_pitch_rate.value
    rk = sim.sigma_final(params, steps_for(SCOUT_VEHICLE, spin_rpm * RPM, q0))
    cv, _ = cvodes_sigma(SCOUT_VEHICLE, params)
    assert rk == pytest.approx(cv, rel=1e-4)


def test_cvodes_integrator_option_agrees_with_rk():
    """Independent method through the public API: simulate(integrator='cvodes') against 'rk'."""
    prob = problem(SCOUT_VEHICLE, ALL_DISTURBANCES, 90)
    rk = simulate(prob)
    cv = simulate(prob, integrator="cvodes")
    assert rk.sigma_final == pytest.approx(cv.sigma_final, rel=1e-4)
    assert rk.success and cv.success


def test_no_disturbance_gives_zero_sigma():
    """Invariant: with no disturbance the velocity never leaves +x."""
    traj = simulate(problem(SCOUT_VEHICLE, Disturbances(), 120))
    assert traj.sigma_final == 0.0
    assert np.max(np.abs(traj.sigma)) == 0.0


@pytest.mark.parametrize("name", ["thrust_misalignment", "principal_axis_misalignment", "initial_pitch_rate",
                                  "thrust_offset"])
def test_sigma_is_linear_in_a_small_disturbance(name):
    """Invariant: doubling a small disturbance doubles sigma (to second order in the angle)."""
    sim = sixdof_model(SCOUT_VEHICLE, (0.0, 0.0, 0.0))
    base = ALL_DISTURBANCES.only(name).scaled(0.1)
    n = steps_for(SCOUT_VEHICLE, 100 * RPM, ALL_DISTURBANCES.initial_pitch_rate.value)
    s1 = sim.sigma_final(base.params(100 * RPM), n)
    s2 = sim.sigma_final(base.scaled(2.0).params(100 * RPM), n)
    assert s1 > 0
    assert s2 / s1 == pytest.approx(2.0, rel=2e-4)


@pytest.mark.parametrize("name", ["thrust_misalignment", "principal_axis_misalignment", "initial_pitch_rate",
                                  "thrust_offset"])
def test_sigma_is_independent_of_a_single_disturbance_azimuth(name):
    """Invariant: the stage is axisymmetric, so turning one disturbance about x turns the whole
    solution and leaves sigma unchanged."""
    sim = sixdof_model(SCOUT_VEHICLE, (0.0, 0.0, 0.0))
    n = steps_for(SCOUT_VEHICLE, 150 * RPM, ALL_DISTURBANCES.initial_pitch_rate.value)
    values = [sim.sigma_final(ALL_DISTURBANCES.only(name, azimuth=az).params(150 * RPM), n)
              for az in (0.0, 1.0, 2.5, -2.0)]
    assert max(values) - min(values) < 1e-10 * max(values)


def test_gravity_bends_the_path_by_g_t_over_v():
    """Exact to first order: with gravity -g z and no disturbance, the body keeps its attitude and
    the velocity gains -g t_b in z, so gamma = atan(-g t_b / v_x)."""
    g = 9.81
    traj = simulate(problem(SCOUT_VEHICLE, Disturbances(), 120, gravity=(0.0, 0.0, -g)))
    v = traj.outputs["velocity"][:, -1]
    assert v[2] == pytest.approx(-g * SCOUT_VEHICLE.burn_time, rel=1e-12)
    assert traj.outputs["gamma"][-1] == pytest.approx(math.atan2(-g * 30.0, v[0]), rel=1e-12)


def test_batched_burn_matches_single_calls():
    """Invariant: the burn function mapped over a batch gives the same as one call at a time
    (the Monte Carlo path: no global state in the burn)."""
    sim = sixdof_model(SCOUT_VEHICLE, (0.0, 0.0, 0.0))
    n = steps_for(SCOUT_VEHICLE, 120 * RPM, ALL_DISTURBANCES.initial_pitch_rate.value)
    burn = sim.burn(n)
    rng = np.random.default_rng(1)
    params = np.array([ALL_DISTURBANCES.params(120 * RPM)] * 4).T
    params[[2, 4, 6, 8], :] = rng.uniform(-math.pi, math.pi, (4, 4))
    x0 = np.hstack([np.array(initial_state(SCOUT_VEHICLE, ca.DM(params[:, k]))) for k in range(4)])
    xf, sig = burn.map(4, "thread", 2)(x0, params)[:2]
    for k in range(4):
        assert float(sig[k]) == pytest.approx(sim.sigma_final(params[:, k], n), rel=1e-14)
    assert xf.shape == (N_STATES, 4)


def test_without_a_compiler_the_virtual_machine_gives_the_same_sigma(monkeypatch, tmp_path):
    """Independent method (same equations, interpreted): with no C compiler (and nothing compiled
    in the cache) the 6-DOF falls back to CasADi's virtual machine with a warning that says what to
    install, and the same sigma."""
    import spinopt.native

    compiled = sixdof_model(SCOUT_VEHICLE, (0.0, 0.0, 0.0))  # the session's cache
    assert compiled.compiled
    monkeypatch.setattr(spinopt.native, "find_compiler", lambda: None)
    monkeypatch.setenv("SPINOPT_CACHE", str(tmp_path))  # read by Backend(): an empty cache
    vm = SixDof.build(SCOUT_VEHICLE)
    assert not vm.compiled and vm.native == "virtual machine (no C compiler)"
    assert "no C compiler found" in vm.warning and "install gcc" in vm.warning
    n = steps_for(SCOUT_VEHICLE, 120 * RPM, ALL_DISTURBANCES.initial_pitch_rate.value)
    params = ALL_DISTURBANCES.params(120 * RPM)
    assert vm.sigma_final(params, n) == pytest.approx(compiled.sigma_final(params, n), rel=1e-12)


@pytest.mark.parametrize("azimuth", [0.0, 1.0, -2.5])
def test_principal_roll_axis_lies_at_epsilon_toward_e_phi(azimuth):
    """Exact (physics.md, Conventions): with J = diag(Ix, I, I) + J_xe (x e^T + e x^T) and
    J_xe = (Ix - I) tan(2 eps) / 2 (R-110 eq. 31), the principal roll axis at ignition is
    (cos eps, sin eps e(phi))."""
    eps = 0.3 * DEG
    a = SCOUT_VEHICLE.product_of_inertia(eps)
    e = np.array([0.0, math.cos(azimuth), math.sin(azimuth)])
    x = np.array([1.0, 0.0, 0.0])
    J = np.diag([SCOUT_VEHICLE.roll_inertia.initial, SCOUT_VEHICLE.transverse_inertia.initial,
                 SCOUT_VEHICLE.transverse_inertia.initial]) + a * (np.outer(x, e) + np.outer(e, x))
    w, v = np.linalg.eigh(J)
    axis = v[:, np.argmin(w)]
    axis *= np.sign(axis[0])
    assert axis == pytest.approx(math.cos(eps) * x + math.sin(eps) * e, abs=1e-12)


# ----------------------------------------------------------------------------------------------
# dp5_nonrolling: Dormand-Prince 5 with the spin taken out; run-time vehicle scales; batches


def _rotation(q):
    qw, qx, qy, qz = np.asarray(q) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
        [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
        [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)]])


def test_dp5_nonrolling_torque_free_body_is_exact_to_rounding():
    """Exact: a torque-free axisymmetric body keeps its spin, its body rates turn at (1 - Ix/I) p
    (Euler's equations), and its angular momentum is fixed in reference axes. In the nutation axes
    of dp5_nonrolling those rates stand still, so the method reproduces them to rounding: a wrong
    sign in any of the frame changes would be off by order one."""
    ix, it, p0, q0, tb = 2.0, 10.0, 12.0, 0.3, 10.0
    veh = Vehicle(burn_time=tb, thrust=Profile.constant(0.0), mass=Profile.constant(100.0),
                  roll_inertia=Profile.constant(ix), transverse_inertia=Profile.constant(it),
                  nozzle_distance=Profile.constant(1.0), initial_speed=100.0)
    params = Disturbances(initial_pitch_rate=Disturbance(q0)).params(p0)
    n = int(steps_for_burn(veh, params, method="dp5_nonrolling")[0])
    xf = np.array(dp5(veh).burn(n)(initial_state(veh, ca.DM(params)), params)[0]).ravel()
    lam = (1 - ix / it) * p0
    assert xf[10] == p0
    assert xf[11:13] == pytest.approx([q0 * math.cos(lam * tb), -q0 * math.sin(lam * tb)], abs=1e-12 * q0)
    h0 = np.array([ix * p0, it * q0, 0.0])
    hf = _rotation(xf[6:10]) @ (np.array([ix, it, it]) * xf[10:13])
    # Measured 1e-12: the attitude in non-rolling axes is integrated, not exact.
    assert np.max(np.abs(hf - h0)) < 1e-10 * np.linalg.norm(h0)
    assert abs(np.linalg.norm(xf[6:10]) - 1) < 1e-10


def test_dp5_nonrolling_non_spinning_thrust_offset_matches_fresnel_closed_form():
    """Exact: as test_non_spinning_body_with_thrust_offset_matches_fresnel_closed_form, through
    dp5_nonrolling (no spin: its frames stand still and it is DP5 on the body variables)."""
    thrust, mass, it, d, tb, v0 = 1000.0, 200.0, 50.0, 2e-4, 20.0, 1000.0
    veh = Vehicle(burn_time=tb, thrust=Profile.constant(thrust), mass=Profile.constant(mass),
                  roll_inertia=Profile.constant(5.0), transverse_inertia=Profile.constant(it),
                  nozzle_distance=Profile.constant(1.0), initial_speed=v0)
    params = Disturbances(thrust_offset=Disturbance(d)).params(0.0)
    n = int(steps_for_burn(veh, params, method="dp5_nonrolling")[0])
    xf = np.array(dp5(veh).burn(n)(initial_state(veh, ca.DM(params)), params)[0]).ravel()
    a = d * thrust / (2 * it)
    scale = math.sqrt(math.pi / (2 * a))
    s_f, c_f = fresnel(tb / scale)
    assert xf[3] == pytest.approx(v0 + thrust / mass * scale * c_f, rel=1e-10)
    assert xf[4] == pytest.approx(-thrust / mass * scale * s_f, rel=1e-10)
    assert abs(xf[5]) < 1e-12


@pytest.mark.parametrize("vehicle", [SCOUT_VEHICLE, SPHERICAL_VEHICLE], ids=["scout", "spherical"])
@pytest.mark.parametrize("spin_rpm", [0, 40, 120, 400])
@pytest.mark.parametrize("name", ["thrust_misalignment", "thrust_offset", "principal_axis_misalignment",
                                  "initial_pitch_rate"])
def test_dp5_nonrolling_default_step_keeps_sigma_within_1e4_of_cvodes(vehicle, name, spin_rpm):
    """Independent method: dp5_nonrolling at its default 5 steps a revolution (steps_for_burn)
    stays within 1e-4 relative of CVODES on both example stages, without spin up to 400 rpm, each
    disturbance alone (measured worst 8e-6, bench/bench_sixdof.py table 2)."""
    params = ALL_DISTURBANCES.only(name).params(spin_rpm * RPM)
    cv, _ = cvodes_sigma(vehicle, params)
    if cv == 0.0:
        assert name == "principal_axis_misalignment" and spin_rpm == 0  # no spin, no moment
        return
    n = int(steps_for_burn(vehicle, params, method="dp5_nonrolling")[0])
    assert dp5(vehicle).sigma_final(params, n) == pytest.approx(cv, rel=1e-4)


@pytest.mark.parametrize("name", ["thrust_misalignment", "thrust_offset"])
def test_rk4_without_spin_needs_the_tumbling_rate(name):
    """Independent method: without spin the moments tumble the body; steps_for_burn counts that
    rate (transverse_rate_bound) and RK4 at 40 steps a turn of it stays within 1e-4 of CVODES,
    where the spin-only steps_for gives the 256-step floor and misses by far more."""
    sim = sixdof_model(SCOUT_VEHICLE, (0.0, 0.0, 0.0))
    params = ALL_DISTURBANCES.only(name).params(0.0)
    cv, _ = cvodes_sigma(SCOUT_VEHICLE, params)
    n = int(steps_for_burn(SCOUT_VEHICLE, params)[0])
    assert n > 4 * steps_for(SCOUT_VEHICLE, 0.0)
    assert sim.sigma_final(params, n) == pytest.approx(cv, rel=1e-4)
    assert abs(sim.sigma_final(params, steps_for(SCOUT_VEHICLE, 0.0)) / cv - 1) > 1e-4


def test_dp5_nonrolling_all_disturbances_and_damping_match_cvodes():
    """Independent method: dp5_nonrolling with all four disturbances at once and mass-flow jet
    damping on both stages, against CVODES, 1e-4 relative."""
    for vehicle in (SCOUT_VEHICLE_DAMPED, replace(SPHERICAL_VEHICLE, jet_damping="mass_flow")):
        params = ALL_DISTURBANCES.params(120 * RPM)
        n = int(steps_for_burn(vehicle, params, method="dp5_nonrolling")[0])
        cv, _ = cvodes_sigma(vehicle, params)
        assert dp5(vehicle).sigma_final(params, n) == pytest.approx(cv, rel=1e-4)


def test_dp5_nonrolling_no_disturbance_and_gravity():
    """Invariant and exact: no disturbance gives sigma = 0 exactly; gravity -g z with no disturbance
    adds -g t_b to v_z and nothing else (the body keeps its attitude)."""
    g = 9.81
    params = Disturbances().params(120 * RPM)
    n = int(steps_for_burn(SCOUT_VEHICLE, params, method="dp5_nonrolling")[0])
    assert dp5(SCOUT_VEHICLE).sigma_final(params, n) == 0.0
    xf = np.array(dp5(SCOUT_VEHICLE, (0.0, 0.0, -g)).burn(n)(initial_state(SCOUT_VEHICLE, ca.DM(params)), params)[0]).ravel()
    assert xf[5] == pytest.approx(-g * SCOUT_VEHICLE.burn_time, rel=1e-12)
    assert xf[4] == 0.0


def test_dp5_nonrolling_virtual_machine_gives_the_compiled_sigma():
    """Independent method (same equations, interpreted): CasADi's virtual machine and the compiled
    block (FMA where the CPU has it) agree to rounding accumulated over the burn."""
    vm = SixDof.build(SCOUT_VEHICLE, method="dp5_nonrolling", backend=Backend(compile="vm"))
    params = ALL_DISTURBANCES.params(120 * RPM)
    n = int(steps_for_burn(SCOUT_VEHICLE, params, method="dp5_nonrolling")[0])
    assert vm.sigma_final(params, n) == pytest.approx(dp5(SCOUT_VEHICLE).sigma_final(params, n), rel=1e-11)


def _stretch(profile, scale, time_scale):
    return Profile(tuple(t * time_scale for t in profile.times), tuple(v * scale for v in profile.values))


def _scaled_by_hand(vehicle, scales):
    """The vehicle with its profiles scaled and stretched in time by hand (SCALE_NAMES order)."""
    s = dict(zip(SCALE_NAMES, scales))
    ts = s["burn_time"]
    coefficient = vehicle.jet_damping_coefficient
    return replace(
        vehicle, burn_time=vehicle.burn_time * ts, initial_speed=vehicle.initial_speed * s["initial_speed"],
        thrust=_stretch(vehicle.thrust, s["thrust"], ts), mass=_stretch(vehicle.mass, s["mass"], ts),
        roll_inertia=_stretch(vehicle.roll_inertia, s["roll_inertia"], ts),
        transverse_inertia=_stretch(vehicle.transverse_inertia, s["transverse_inertia"], ts),
        nozzle_distance=_stretch(vehicle.nozzle_distance, s["nozzle_distance"], ts),
        jet_damping_coefficient=None if coefficient is None else _stretch(coefficient, 1.0, ts))


SCALES = (1.04, 0.97, 1.06, 0.95, 1.03, 1.05, 0.98)  # SCALE_NAMES order, all different from 1
SCOUT_VEHICLE_GIVEN_DAMPING = replace(SCOUT_VEHICLE, jet_damping="coefficient",
                              jet_damping_coefficient=Profile((0.0, 10.0, 30.0), (40.0, 25.0, 10.0)))


@pytest.mark.parametrize("method", ["rk4", "dp5_nonrolling"])
@pytest.mark.parametrize("vehicle", [replace(SPHERICAL_VEHICLE, jet_damping="mass_flow"), SCOUT_VEHICLE_GIVEN_DAMPING],
                         ids=["spherical_mass_flow", "scout_given_damping"])
def test_scales_match_a_vehicle_scaled_by_hand(vehicle, method):
    """Independent method: the run-time scales give the burn of a vehicle whose profiles, burn time
    and initial speed are scaled by hand (same steps, so to rounding); the mass-flow jet damping,
    J_xe and the step rule follow the scales."""
    params = ALL_DISTURBANCES.params(120 * RPM)
    by_hand = _scaled_by_hand(vehicle, SCALES)
    n = int(steps_for_burn(vehicle, params, SCALES, method=method)[0])
    assert n == int(steps_for_burn(by_hand, params, method=method)[0])
    # CasADi's virtual machine: the scales live in the expression graph, compiled or not, and
    # four vehicles compiled would cost more than the burns.
    sim = SixDof.build(vehicle, method=method, backend=Backend(compile="vm"))
    x0 = initial_state(vehicle, ca.DM(params), ca.DM(SCALES))
    xf, sigma = sim.burn_scaled(n)(x0, params, SCALES)[:2]
    x0_hand = initial_state(by_hand, ca.DM(params))
    xf_hand, sigma_hand = SixDof.build(by_hand, method=method, backend=Backend(compile="vm")).burn(n)(x0_hand, params)[:2]
    assert float(sigma) == pytest.approx(float(sigma_hand), rel=1e-9)
    assert np.array(xf).ravel() == pytest.approx(np.array(xf_hand).ravel(), rel=1e-9, abs=1e-9)


def test_unit_scales_give_the_nominal_burn():
    """Invariant: the 9-parameter burn is the scaled burn at scales 1, bit for bit."""
    params = ALL_DISTURBANCES.params(120 * RPM)
    n = int(steps_for_burn(SCOUT_VEHICLE, params, method="dp5_nonrolling")[0])
    x0 = initial_state(SCOUT_VEHICLE, ca.DM(params))
    a = dp5(SCOUT_VEHICLE).burn(n)(x0, params)
    b = dp5(SCOUT_VEHICLE).burn_scaled(n)(x0, params, NOMINAL_SCALES)
    assert np.array_equal(np.array(a[0]), np.array(b[0])) and float(a[1]) == float(b[1])


@pytest.mark.parametrize("lanes", [True, False], ids=["lanes", "scalar"])
def test_batch_matches_single_scaled_burns(lanes):
    """Invariant: SixDof.batch (mapped over threads, grouped by step count, several samples side
    by side in SIMD lanes or one at a time) gives each sample what one scaled burn with its own
    steps gives (the Monte Carlo path: no global state). The lane code computes the same
    operations, contracted into FMAs differently, so to rounding."""
    rng = np.random.default_rng(3)
    params = np.array([ALL_DISTURBANCES.params(p * RPM) for p in (60, 120, 120, 120, 200, 300, 300)])
    params[:, [2, 4, 6, 8]] = rng.uniform(-math.pi, math.pi, (7, 4))
    scales = rng.uniform(0.95, 1.05, (7, N_SCALES))
    scales[0] = 1.0
    res = dp5(SCOUT_VEHICLE).batch(params, scales, threads=2, lanes=lanes)
    assert res.xf.shape == (7, N_STATES) and len(set(res.steps)) >= 3
    assert (res.lanes > 1) == (lanes and dp5(SCOUT_VEHICLE).compiled)
    for k in range(7):
        assert res.steps[k] >= steps_for_burn(SCOUT_VEHICLE, params[k], scales[k], method="dp5_nonrolling")[0]
        x0 = initial_state(SCOUT_VEHICLE, ca.DM(params[k]), ca.DM(scales[k]))
        xf, sigma = dp5(SCOUT_VEHICLE).burn_scaled(int(res.steps[k]))(x0, params[k], scales[k])[:2]
        assert res.sigma[k] == pytest.approx(float(sigma), rel=1e-12)
        assert res.xf[k] == pytest.approx(np.array(xf).ravel(), rel=1e-12, abs=1e-9)
    assert scales[3, SCALE_INDEX["burn_time"]] != 1.0


def test_batch_rejects_mismatched_rows():
    """Bad input is an exception that names the shapes."""
    with pytest.raises(ValueError, match="3 rows but scales has 2"):
        dp5(SCOUT_VEHICLE).batch(np.zeros((3, len(PARAM_NAMES))), np.ones((2, N_SCALES)))


def test_long_tables_are_looked_up_with_the_same_result():
    """Invariant: a mass table of 41 collinear rows (looked up by CasADi's interpolant, past
    vehicle.HINGE_LIMIT) is the same function as its two-row form (summed as hinges): the same
    sigma from the batched burn and the recorder, to rounding."""
    from spinopt.vehicle import HINGE_LIMIT

    t = np.linspace(0.0, 30.0, 41)
    long_mass = Profile(tuple(t), tuple(304.3 + (97.5 - 304.3) * t / 30.0))
    assert len(long_mass.times) > HINGE_LIMIT + 1
    dist = Disturbances(thrust_misalignment=Disturbance(0.1 * DEG, 0.3),
                        initial_pitch_rate=Disturbance(0.5 * DEG, 1.0))
    short = problem(SCOUT_VEHICLE, dist, 120)
    long = problem(replace(SCOUT_VEHICLE, mass=long_mass), dist, 120)
    a, b = simulate(short), simulate(long)
    assert b.sigma_final == pytest.approx(a.sigma_final, rel=1e-10)
    sa = sixdof_model(short.vehicle, (0.0, 0.0, 0.0), Backend(), "dp5_nonrolling").batch([dist.params(4.0)])
    sb = sixdof_model(long.vehicle, (0.0, 0.0, 0.0), Backend(), "dp5_nonrolling").batch([dist.params(4.0)])
    assert sb.sigma[0] == pytest.approx(sa.sigma[0], rel=1e-10)


def test_recording_in_chunks_is_the_same_burn(monkeypatch, scout):
    """Invariant: SixDof.record runs its accumulator in calls of RECORD_CHUNK points (a single
    call over a 1.4e7-step recording took more than 6 GB); the chunks continue each other, so the
    history is bit for bit the one-call history, with and without thinning (every > 1)."""
    import spinopt.models.sixdof as sixdof
    import spinopt.models.sixdof_batch as sixdof_batch

    sim = sixdof.SixDof.build(scout.vehicle, (0.0, 0.0, 0.0), backend=Backend(compile="vm"))
    params = scout.disturbances.params(scout.spin_rate)
    for every in (1, 4):
        one = sim.record(params, 96, every=every)
        monkeypatch.setattr(sixdof_batch, "RECORD_CHUNK", 5)
        chunked = sim.record(params, 96, every=every)
        monkeypatch.setattr(sixdof_batch, "RECORD_CHUNK", 4096)
        np.testing.assert_array_equal(chunked[0], one[0])
        np.testing.assert_array_equal(chunked[1], one[1])
        assert chunked[1].shape == (13, 96 // every + 1)
