"""The 6-DOF's accuracy on thrust curves with corners, and its estimate of its own error.

Oracle: CVODES (rtol 1e-12) on the same right-hand side, restarted at every breakpoint of every
profile, so the reference itself never steps across a kink or a jump of a rate (written here, not
with ``cvodes_integrator``'s output grid, which would step across them). The curves are RASP files
written by the tests: an ignition spike (corners at 0.04, 0.12 and 0.25 s), a near-discontinuity
(the thrust falls by 9 kN in 20 ms) and a long regressive tail-off, with the masses and inertias
following the impulse and the mass-flow jet damping, whose rates jump at every row of those
tables. Before steps were put on the breakpoints, the default resolution was 3e-3 to 6e-2 off
this oracle on these curves, converging at second order at best.
"""

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from builders import RPM
from spinopt import Backend, load_problem
from spinopt.models import sixdof_error
from spinopt.models.sixdof import (
    N_PARAMS, N_SCALES, N_STATES, SixDof, boundary_times, initial_state, reference_velocity,
    rhs_expression, sigma_of_velocity, steps_for_burn,
)
from spinopt.simulation import simulate, sweep

CURVES = {
    "spike": """; ignition spike: corners at 0.04, 0.12, 0.25 s
SPIKE 457 1500 P 206.8 229.8 test
 0.01 2000
 0.04 42000
 0.12 14000
 0.25 18000
 6.0 18500
 14.0 19800
 22.0 18400
 27.0 16500
 28.4 9000
 29.2 2500
 30.0 0
""",
    "step": """; a near-discontinuity: the thrust falls by 9 kN in 20 ms at 12.31 s
STEP 457 1500 P 206.8 229.8 test
 0.05 9000
 0.15 23000
 12.31 23500
 12.33 14500
 26.0 13000
 27.7 9000
 28.5 3000
 29.9 0
""",
    "tail": """; progressive, then a long regressive tail-off with many corners
TAIL 457 1500 P 206.8 229.8 test
 0.03 12000
 0.20 19000
 3.0 17500
 10.0 19500
 18.0 20500
 21.0 19000
 23.0 15000
 24.5 10500
 25.6 7600
 26.7 5200
 27.9 3100
 29.0 1300
 30.4 0
""",
}

MOTOR_YAML = """name: test {name}
vehicle:
  thrust: {{file: {name}.eng}}
  mass: {{follows: impulse, ignition: 304.3 kg}}
  roll_inertia: {{follows: impulse, ignition: 8.8 kg*m^2, burnout: 2.8 kg*m^2}}
  transverse_inertia: {{follows: impulse, ignition: 79 kg*m^2, burnout: 25 kg*m^2}}
  nozzle_distance: 0.9 m
  nozzle_exit_radius: 0.15 m
  jet_damping: mass_flow
  initial_speed: 4850 m/s
disturbances:
  thrust_misalignment: 0.1 deg
  thrust_offset: {{value: 0.5 mm, azimuth: 60 deg}}
spin_rate: 120 rpm
gravity: off
"""

# A short-table stage (every table at most 9 rows, so the SIMD lane code applies): an ignition
# spike, a step and a tail-off in the thrust, the mass with a corner, mass-flow damping.
SHORT_TABLE_YAML = """name: short-table motor
vehicle:
  burn_time: 30 s
  thrust: {table: [[0 s, 1 kN], [0.04 s, 40 kN], [0.12 s, 15 kN], [0.25 s, 18 kN], [12.31 s, 19 kN],
                   [12.33 s, 12 kN], [27 s, 11 kN], [29 s, 3 kN], [30 s, 0.5 kN]]}
  mass: {table: [[0 s, 304.3 kg], [0.25 s, 302 kg], [12.33 s, 200 kg], [30 s, 97.5 kg]]}
  roll_inertia: [8.8 kg*m^2, 2.8 kg*m^2]
  transverse_inertia: {table: [[0 s, 79 kg*m^2], [12.33 s, 55 kg*m^2], [30 s, 25 kg*m^2]]}
  nozzle_distance: 0.9 m
  nozzle_exit_radius: 0.15 m
  jet_damping: mass_flow
  initial_speed: 4850 m/s
disturbances:
  thrust_misalignment: 0.1 deg
  thrust_offset: {value: 0.5 mm, azimuth: 60 deg}
spin_rate: 120 rpm
dispersions:
  thrust_misalignment: {distribution: rayleigh, scale: 0.05 deg}
  burn_time: {distribution: normal, std: 3 %}
  thrust: {distribution: normal, std: 2 %}
monte_carlo: {samples: 16}
"""


@pytest.fixture(scope="module")
def curves(tmp_path_factory):
    """The three motor-curve problems, loaded from files written here."""
    d = tmp_path_factory.mktemp("curves")
    out = {}
    for name, text in CURVES.items():
        (d / f"{name}.eng").write_text(text)
        (d / f"{name}.yaml").write_text(MOTOR_YAML.format(name=name))
        out[name] = load_problem(d / f"{name}.yaml")
    return out


@pytest.fixture(scope="module")
def short_table(tmp_path_factory):
    path = tmp_path_factory.mktemp("short") / "short.yaml"
    path.write_text(SHORT_TABLE_YAML)
    return load_problem(path)


def breakpoints(vehicle):
    """Every breakpoint of every profile inside the burn [s]."""
    out = set()
    for p in (vehicle.thrust, vehicle.mass, vehicle.roll_inertia, vehicle.transverse_inertia,
              vehicle.nozzle_distance, vehicle.jet_damping_coefficient, vehicle.roll_torque):
        if p is not None:
            out.update(t for t in p.times if 0 < t < vehicle.burn_time)
    return np.array(sorted(out))


_ORACLES = {}


def cvodes_sigma(vehicle, gravity, params, scales=None):
    """sigma at burnout [rad] by CVODES restarted at every breakpoint (in time scaled by s_t)."""
    key = (vehicle, tuple(gravity))
    if key not in _ORACLES:
        tau, t0, length = ca.SX.sym("tau"), ca.SX.sym("t0"), ca.SX.sym("L")
        x, p, s = ca.SX.sym("x", N_STATES), ca.SX.sym("p", N_PARAMS), ca.SX.sym("s", N_SCALES)
        ode = length * rhs_expression(vehicle, gravity, t0 + tau * length, x, p, s)
        dae = {"t": tau, "x": x, "p": ca.vertcat(p, s, t0, length), "ode": ode}
        _ORACLES[key] = ca.integrator("oracle", "cvodes", dae, 0.0, 1.0,
                                      {"reltol": 1e-12, "abstol": 1e-13, "max_num_steps": 10**7})
    f = _ORACLES[key]
    s = np.ones(N_SCALES) if scales is None else np.asarray(scales, dtype=float)
    grid = np.concatenate([[0.0], breakpoints(vehicle), [vehicle.burn_time]]) * s[5]
    x = np.array(initial_state(vehicle, ca.DM(params), ca.DM(s))).ravel()
    for a, b in zip(grid[:-1], grid[1:]):
        x = np.array(f(x0=x, p=np.concatenate([params, s, [a, b - a]]))["xf"]).ravel()
    ref = reference_velocity(vehicle, gravity, ca.DM(s))
    return float(sigma_of_velocity(ca.DM(x[3:6]), ref))


def bounds(error, estimate, sigma):
    """The estimate bounds the true error and is not wildly above it: within a factor 100, or
    below half the promised tolerance (so it raises no false warning) where the true error is far
    smaller still (measured: 140 to 200 times true errors of 5e-8 to 2e-7 of sigma on the
    short-table stage, estimates of 1e-5 to 2.3e-5)."""
    return error <= estimate <= max(100 * error, 0.5 * sixdof_error.TOLERANCE * sigma)


def vm(problem):
    """The default method's 6-DOF in CasADi's virtual machine (no compile: these vehicles have
    long tables, whose native code takes tens of seconds to build)."""
    return SixDof.build(problem.vehicle, problem.gravity, method="dp5_nonrolling", backend=Backend(compile="vm"))


def params_of(problem, spin=None):
    return np.array(problem.disturbances.params(problem.spin_rate if spin is None else spin))


@pytest.mark.parametrize("name", sorted(CURVES))
def test_default_resolution_keeps_1e4_on_motor_curves(curves, name):
    """Independent method (piecewise CVODES): the batched burn at the default 5 steps a
    revolution, as sweeps, the design check and the Monte Carlo run it, is within the promised
    1e-4 of sigma (measured 2e-7 to 4e-7; 3e-3 to 6e-2 with steps chosen from the rotation alone),
    and its error estimate bounds the true error without being orders of magnitude above it."""
    problem = curves[name]
    params = params_of(problem)
    truth = cvodes_sigma(problem.vehicle, problem.gravity, params)
    out = vm(problem).batch(params[None, :], lanes=False)
    error = abs(out.sigma[0] - truth)
    assert error < 1e-4 * truth
    assert out.steps_taken[0] > out.steps[0]  # the breakpoints took steps of their own
    assert bounds(error, out.error[0], truth)


@pytest.mark.parametrize("name", sorted(CURVES))
def test_convergence_is_at_the_methods_order_on_motor_curves(curves, name):
    """Independent method (piecewise CVODES): the schedule's runs with every step halved cut the
    error by far more than second order's factor of 4 (measured 27 to 170 from a coarse 96-step
    resolution, Dormand-Prince 5 tending to 32; the halved burn is within the oracle's 1e-8),
    where a step straddling a rate's jump is first order and one straddling a kink second."""
    problem = curves[name]
    v, params = problem.vehicle, params_of(problem)
    truth = cvodes_sigma(v, problem.gravity, params)
    sim = vm(problem)
    base = sim.schedule(96).runs

    def error(halvings):
        xt = ca.vertcat(initial_state(v, ca.DM(params)), ca.DM.zeros(1 + sim.error_states))
        for k, h in base:
            xt = sim.block.fold(k * 2**halvings // sim.block_steps)(xt, h / 2**halvings, params,
                                                                    ca.DM.ones(N_SCALES))
        return abs(float(sigma_of_velocity(xt[3:6], reference_velocity(v, problem.gravity))) / truth - 1)

    assert error(0) / max(error(1), 1e-8) > 12


def test_simulate_on_a_motor_curve_reports_its_accuracy(curves):
    """Independent method (piecewise CVODES): simulate's recorded burn is within 1e-4, and its
    JSON says how accurate it is, an estimate that bounds the true error."""
    problem = curves["spike"]
    traj = simulate(problem, backend=Backend(compile="vm"))
    truth = cvodes_sigma(problem.vehicle, problem.gravity, params_of(problem))
    error = abs(traj.sigma_final - truth)
    assert error < 1e-4 * truth
    info = traj.to_dict()["info"]
    assert info["integration_error_method"] == "embedded"
    assert bounds(error, info["integration_error_estimate_rad"], truth)
    assert info["integration_error_estimate_relative"] == pytest.approx(
        info["integration_error_estimate_rad"] / max(truth, sixdof_error.SIGMA_FLOOR), rel=1e-6)


def test_sweep_on_a_motor_curve(curves):
    """Independent method (piecewise CVODES): a sweep's points are within 1e-4, and it reports
    each point's estimate and the worst."""
    problem = curves["step"]
    spins = np.array([60.0, 200.0]) * RPM
    out = sweep(problem, spins, backend=Backend(compile="vm"))
    for k, p0 in enumerate(spins):
        truth = cvodes_sigma(problem.vehicle, problem.gravity, params_of(problem, p0))
        assert abs(out.sigma["sixdof"][k] - truth) < 1e-4 * truth
        assert abs(out.sigma["sixdof"][k] - truth) <= out.error["sixdof"][k]
    block = out.to_dict()["integration_error"]["sixdof"]
    assert block["integration_error_estimate_rad"] == pytest.approx(max(block["estimate_rad"]), rel=0.5)


def test_lanes_with_burn_time_scales_on_a_short_table_motor(short_table):
    """Independent method (piecewise CVODES on the scaled breakpoints): the Monte Carlo's SIMD
    lanes with run-time scales, a burn-time scale moving every breakpoint, keep 1e-4 and the
    estimate bounds the error; the lanes and the scalar burn agree to rounding."""
    problem = short_table
    sim = SixDof.build(problem.vehicle, problem.gravity, method="dp5_nonrolling")
    rng = np.random.default_rng(3)
    params = np.repeat(params_of(problem)[None, :], 8, axis=0)
    params[:, 0] *= rng.uniform(0.8, 1.2, 8)
    scales = np.ones((8, N_SCALES))
    scales[:, 5] = rng.uniform(0.9, 1.1, 8)  # burn time
    scales[:, 0] = rng.uniform(0.95, 1.05, 8)  # thrust
    lanes = sim.batch(params, scales)
    scalar = sim.batch(params, scales, lanes=False)
    assert np.allclose(lanes.sigma, scalar.sigma, rtol=1e-12)
    if sim.lanes() == 1:
        pytest.skip("no SIMD lane code on this machine")
    assert lanes.lanes > 1
    for k in range(8):
        truth = cvodes_sigma(problem.vehicle, problem.gravity, params[k], scales[k])
        error = abs(lanes.sigma[k] - truth)
        assert error < 1e-4 * truth
        assert bounds(error, lanes.error[k], truth)


def test_monte_carlo_column_and_summary(short_table):
    """Invariant: the Monte Carlo records each sample's estimate and reports the worst, relative
    to max(sigma, the floor), with the count past the promised tolerance."""
    from spinopt.montecarlo.run import monte_carlo

    r = monte_carlo(short_table, samples=16, seed=2, sensitivity=False, control_variate=False)
    err = r.columns["integration_error"]
    ok = r["status"] == 0
    assert np.all(np.isfinite(err[ok])) and np.all(err[ok] > 0)
    summary = r.to_dict()["integration_error"]
    rel = err[ok] / np.maximum(r.sigma[ok], sixdof_error.SIGMA_FLOOR)
    assert summary["relative"] == pytest.approx(float(rel.max()))
    assert summary["samples_past_tolerance"] == int(np.sum(rel > sixdof_error.TOLERANCE))


def test_exported_burn_steps_on_the_breakpoints_as_simulate(short_table):
    """Independent method: the exported RK4 burn equals simulate's RK4 at the same resolution (the
    same steps, boundaries on the breakpoints; to rounding), which is within 1e-4 of piecewise
    CVODES; the manifest gives the runs."""
    from spinopt.codegen.burn_export import burn_exportable, burn_steps

    problem = short_table
    n = burn_steps(problem)
    item = burn_exportable(problem, "t_", n, 40)
    runs = item.extra["schedule"]["runs"]
    assert sum(r["steps"] for r in runs) == item.extra["steps"] > n
    params = params_of(problem)
    x0 = initial_state(problem.vehicle, ca.DM(params))
    exported = float(item.function(x0, params)[1])
    own = simulate(problem, method="rk4", steps=n, backend=Backend(compile="vm"))
    assert exported == pytest.approx(own.sigma_final, rel=1e-12)
    assert own.info.steps == item.extra["steps"]
    truth = cvodes_sigma(problem.vehicle, problem.gravity, params)
    assert abs(exported - truth) < 1e-4 * truth


@pytest.mark.parametrize("path", ["scout_like.yaml", "spherical_motor.yaml", "scout_monte_carlo.yaml"])
def test_without_inner_breakpoints_the_steps_are_the_old_uniform_ones(path):
    """Invariant: without breakpoints inside the burn, or with each on a block boundary of the
    uniform steps (the spherical motor's at 15 s of 30), the schedule is one run of n steps of
    t_b / n, and the burn is the old rule's single fold over the block, bit for bit."""
    from pathlib import Path

    problem = load_problem(Path(__file__).parents[1] / "problems" / path)
    sim = SixDof.build(problem.vehicle, problem.gravity, method="dp5_nonrolling", backend=Backend(compile="vm"))
    params = params_of(problem)
    params[1] = max(params[1], 1e-3)
    n = int(steps_for_burn(problem.vehicle, params, method="dp5_nonrolling")[0])
    assert sim.schedule(n).runs == ((n, problem.vehicle.burn_time / n),)
    x0 = initial_state(problem.vehicle, ca.DM(params))
    xt0 = ca.vertcat(x0, ca.DM.zeros(1 + sim.error_states))
    old = sim.block.fold(n // sim.block_steps)(xt0, problem.vehicle.burn_time / n, params, ca.DM.ones(N_SCALES))
    new = sim.burn(n)(x0, params)
    assert np.array_equal(np.array(old[:N_STATES]), np.array(new[0]))


def test_schedule_puts_every_boundary_on_a_step_and_no_step_is_longer(curves):
    """Invariant: each boundary time is a step boundary (to rounding), the steps are never longer
    than t_b / n, whole blocks; every thrust row and, with mass-flow damping, every row of the
    mass and inertia tables is a boundary."""
    problem = curves["tail"]
    v = problem.vehicle
    sim = vm(problem)
    n = 336
    sched = sim.schedule(n)
    times = sched.times()
    cuts = np.array(boundary_times(v))
    assert set(np.round(v.thrust.times[1:-1], 9)) <= set(np.round(cuts, 9))
    assert set(np.round(v.mass.times[1:-1], 9)) <= set(np.round(cuts, 9))
    assert np.min(np.abs(times[None, :] - cuts[:, None]), axis=1).max() < 1e-9
    assert max(h for _, h in sched.runs) <= v.burn_time / n * (1 + 1e-12)
    assert all(k % sim.block_steps == 0 for k, _ in sched.runs)
    assert times[-1] == pytest.approx(v.burn_time, rel=1e-12)


@pytest.mark.parametrize("path", ["scout_like.yaml", "spherical_motor.yaml"])
def test_error_estimate_bounds_the_true_error_on_the_examples(path):
    """Independent method (CVODES): on the example stages, at 40 and 200 rpm with every
    disturbance, the estimate bounds the true error and is within a factor 100 of it (measured 5
    to 40)."""
    from pathlib import Path

    from builders import MIXED_DISTURBANCES

    problem = load_problem(Path(__file__).parents[1] / "problems" / path)
    sim = SixDof.build(problem.vehicle, problem.gravity, method="dp5_nonrolling")
    for rpm in (40.0, 200.0):
        params = np.array(MIXED_DISTURBANCES.params(rpm * RPM))
        truth = cvodes_sigma(problem.vehicle, problem.gravity, params)
        out = sim.batch(params[None, :])
        error = abs(out.sigma[0] - truth)
        assert bounds(error, out.error[0], truth)


def test_error_estimate_bounds_the_recorded_motor_file_burn():
    """Independent method (piecewise CVODES): simulate's recorded burn of the motor-file example
    (24 steps a revolution, its impulse tables' interpolation rows straddled) is within its
    estimate, the embedded one plus the schedule's allowance for straddled kinks (without the
    allowance the estimate was a third of the true error, 6e-8 of sigma)."""
    from pathlib import Path

    problem = load_problem(Path(__file__).parents[1] / "problems" / "scout_motor_file.yaml")
    traj = simulate(problem, backend=Backend(compile="vm"))
    truth = cvodes_sigma(problem.vehicle, problem.gravity, params_of(problem))
    assert bounds(abs(traj.sigma_final - truth), traj.info.error_estimate, truth)


def test_rk4_step_doubling_bounds_its_error(scout):
    """Independent method (CVODES): rk4 has no embedded pair; simulate estimates its error by
    step doubling, which bounds the true error (measured 1.2 times it)."""
    traj = simulate(scout, method="rk4")
    truth = cvodes_sigma(scout.vehicle, scout.gravity, params_of(scout))
    error = abs(traj.sigma_final - truth)
    assert traj.info.error_method == "step doubling"
    assert bounds(error, traj.info.error_estimate, truth)


def test_a_coarse_resolution_on_a_motor_curve_warns(curves):
    """Invariant: past the promised 1e-4 the result says so: a sweep at 2 steps a revolution on
    the spike curve warns with the estimate."""
    out = sweep(curves["spike"], np.array([150.0]) * RPM, steps_per_revolution=2, backend=Backend(compile="vm"))
    rel = out.error["sixdof"][0] / out.sigma["sixdof"][0]
    assert rel > sixdof_error.TOLERANCE
    assert any("integration-error estimate" in w for w in out.warnings)
