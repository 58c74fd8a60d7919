"""thrust_offset_drift: the thrust line's offset grows with the propellant burned.

The thrust point is ``(-l, 0, 0) + d e(phi_d) + D b(t) e(phi_D)`` with the burned fraction
``b(t) = (m(0) - m(t)) / (m(0) - m(t_b))``; the inertia is unchanged.

Oracles, strongest first:
- an independent method: the rigid-body equations written here (``J dw/dt = M - w x J w``, the
  quaternion, ``dv/dt = R F / m``) with the thrust point as an explicit function of time, integrated
  by SciPy's DOP853 at rtol 1e-11, against spinopt's 6-DOF (its own fixed-step integration error is
  about 1e-7 of sigma on this stage);
- the linear model against the 6-DOF (small-angle agreement, as tests/test_linear.py);
- invariants: D = 0 gives the same sigma bit for bit; the linear model is linear in D; turning
  phi_D turns the burnout direction Y by the same angle; the mass scale factor does not change b.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from builders import SCOUT_YAML, problem, scout_vehicle
from spinopt import ProblemError, SpinoptError, problem_from_dict
from spinopt.backend import Backend
from spinopt.disturbances import burned_fraction, disturbance
from spinopt.models import linear
from spinopt.models.surrogate import GainTable
from spinopt.simulation import simulate
from spinopt.vehicle import (DISTURBANCE_NAMES, N_SCALES, SCALE_INDEX, Disturbance, Disturbances, Profile,
                             Vehicle, scaled_vehicle)

RPM = 2 * math.pi / 60
DEG = math.pi / 180
VM = Backend(compile="vm", reason="tests: no native build")
# DOP853 at this tolerance is far below the 6-DOF's own integration error
REFERENCE_RTOL = 1e-11
# The 6-DOF's fixed steps (dp5_nonrolling) leave about 1e-7 of sigma on the Scout-like stage
SIXDOF_RTOL = 2e-6
# The linear model's small-angle promise against the 6-DOF (tests/test_linear.py)
LINEAR_RTOL = 0.01
DRIFT, OFFSET = DISTURBANCE_NAMES.index("thrust_offset_drift"), DISTURBANCE_NAMES.index("thrust_offset")


def stage() -> Vehicle:
    """The Scout-like stage (undamped) with a mass table that is not linear, so that b(t) is not
    t / t_b: the oracle must follow the mass, not the clock."""
    v = scout_vehicle()
    return Vehicle(burn_time=v.burn_time, thrust=v.thrust,
                   mass=Profile((0.0, 10.0, 30.0), (304.3, 190.0, 97.5)),
                   roll_inertia=v.roll_inertia, transverse_inertia=v.transverse_inertia,
                   nozzle_distance=v.nozzle_distance, initial_speed=v.initial_speed)


def rigid_body_sigma(vehicle: Vehicle, spin: float, thrust_point) -> tuple[float, np.ndarray]:
    """sigma at burnout [rad] and the burnout velocity [m/s] of a rigid body with ``J = diag(I_x,
    I, I)``, no jet damping and no gravity, thrust ``(T, 0, 0)`` in body axes at ``thrust_point(t)``
    (body axes, from the cg), starting along +x at V0 spinning at ``spin``. Written here from the
    textbook equations, not from spinopt's."""
    def rhs(t, y):
        q, w = y[3:7], y[7:10]
        ix, i = vehicle.roll_inertia(t), vehicle.transverse_inertia(t)
        thrust, mass = vehicle.thrust(t), vehicle.mass(t)
        force = np.array([thrust, 0.0, 0.0])
        moment = np.cross(thrust_point(t), force)
        jw = np.array([ix, i, i]) * w
        dw = (moment - np.cross(w, jw)) / np.array([ix, i, i])
        qw, qx, qy, qz = q
        rot = np.array([
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
            [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
            [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)]])
        dq = 0.5 * np.array([-qx * w[0] - qy * w[1] - qz * w[2], qw * w[0] + qy * w[2] - qz * w[1],
                             qw * w[1] + qz * w[0] - qx * w[2], qw * w[2] + qx * w[1] - qy * w[0]])
        return np.concatenate([rot @ force / mass, dq, dw])

    y0 = np.concatenate([[vehicle.initial_speed, 0, 0], [1, 0, 0, 0], [spin, 0, 0]])
    # the mass table's kink at 10 s: integrate the two pieces apart
    y = y0
    for a, b in ((0.0, 10.0), (10.0, vehicle.burn_time)):
        y = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=REFERENCE_RTOL, atol=1e-12).y[:, -1]
    v = y[0:3]
    return float(math.atan2(math.hypot(v[1], v[2]), v[0])), v


def e(phi: float) -> np.ndarray:
    return np.array([0.0, math.cos(phi), math.sin(phi)])


def drift_point(vehicle: Vehicle, drift: float, phi: float, offset: float = 0.0, phi_offset: float = 0.0):
    """The thrust point as a function of time, with b(t) from the mass table computed here."""
    m0, mb = vehicle.mass(0.0), vehicle.mass(vehicle.burn_time)

    def point(t):
        b = (m0 - vehicle.mass(t)) / (m0 - mb)
        return (np.array([-vehicle.nozzle_distance(t), 0.0, 0.0]) + offset * e(phi_offset)
                + drift * b * e(phi))
    return point


def sixdof(vehicle, disturbances, spin):
    return simulate(problem(vehicle, disturbances, spin / RPM), model="sixdof", backend=VM)


def test_burned_fraction_follows_the_mass():
    """b = 0 at ignition, 1 at burnout, (m0 - m) / (m0 - mb) between, and no drift without a burn."""
    v = stage()
    b = burned_fraction(v)
    t = np.array([0.0, 5.0, 10.0, 20.0, 30.0])
    np.testing.assert_allclose(b.sample(t), (304.3 - v.mass.sample(t)) / (304.3 - 97.5), rtol=0, atol=1e-15)
    assert b.sample([0.0])[0] == 0.0 and b.sample([30.0])[0] == 1.0
    still = Vehicle(burn_time=30.0, thrust=v.thrust, mass=Profile.constant(100.0), roll_inertia=v.roll_inertia,
                    transverse_inertia=v.transverse_inertia, nozzle_distance=v.nozzle_distance,
                    initial_speed=v.initial_speed)
    assert burned_fraction(still).values == (0.0,)


@pytest.mark.parametrize("spin_rpm", [60.0, 150.0])
def test_sixdof_matches_an_independent_rigid_body_integration(spin_rpm):
    """Oracle: SciPy DOP853 on the rigid-body equations with the thrust point as an explicit
    function of time (drift alone, and on top of a constant offset at another azimuth)."""
    v = stage()
    spin = spin_rpm * RPM
    for d, phi_d, D, phi_D in ((0.0, 0.0, 2e-3, 60 * DEG), (0.5e-3, -40 * DEG, 2e-3, 60 * DEG)):
        dist = Disturbances(thrust_offset=Disturbance(d, phi_d), thrust_offset_drift=Disturbance(D, phi_D))
        truth, v_truth = rigid_body_sigma(v, spin, drift_point(v, D, phi_D, d, phi_d))
        run = sixdof(v, dist, spin)
        assert run.sigma[-1] == pytest.approx(truth, rel=SIXDOF_RTOL), (spin_rpm, d)
        final = run.final()
        assert final["lambda"] == pytest.approx(math.atan2(v_truth[1], v_truth[0]), rel=SIXDOF_RTOL, abs=1e-12)


def test_linear_model_agrees_with_the_sixdof():
    """Oracle: the 6-DOF; the linear model's drift forcing is the moment profile T b / I."""
    v = stage()
    for spin_rpm in (40.0, 120.0, 300.0):
        dist = Disturbances(thrust_offset_drift=Disturbance(1e-3, 60 * DEG))
        lin = simulate(problem(v, dist, spin_rpm), model="linear")
        six = sixdof(v, dist, spin_rpm * RPM)
        assert lin.sigma[-1] == pytest.approx(six.sigma[-1], rel=LINEAR_RTOL), spin_rpm


def test_zero_drift_changes_nothing_bit_for_bit():
    """Invariant: a drift of exactly 0 adds exact zeros (6-DOF and linear model)."""
    v = stage()
    base = Disturbances(thrust_offset=Disturbance(0.5e-3, 0.3), thrust_misalignment=Disturbance(0.1 * DEG, 1.1))
    zero = Disturbances(thrust_offset=base.thrust_offset, thrust_misalignment=base.thrust_misalignment,
                        thrust_offset_drift=Disturbance(0.0, 2.0))
    for model in ("sixdof", "linear"):
        a = simulate(problem(v, base, 120.0), model=model, backend=VM).sigma
        b = simulate(problem(v, zero, 120.0), model=model, backend=VM).sigma
        np.testing.assert_array_equal(a, b)


def test_linear_in_the_drift_and_azimuth_turns_the_response():
    """Invariants of the linear model: Y is linear in D, and turning phi_D turns Y by as much."""
    v = stage()
    spins = np.array([80.0, 200.0]) * RPM
    g = linear.gains(v, spins)[:, DRIFT]
    for spin, gain in zip(spins, g):
        ys = []
        for D, phi in ((1e-3, 0.0), (3e-3, 0.0), (1e-3, 1.0)):
            dist = Disturbances(thrust_offset_drift=Disturbance(D, phi))
            ys.append(simulate(problem(v, dist, spin / RPM), model="linear").directions["Y"][-1])
        assert ys[1] == pytest.approx(3 * ys[0], rel=1e-12)
        assert ys[2] == pytest.approx(ys[0] * np.exp(1j), rel=1e-12)
        # gains() and a run use different segment grids (staggered or on the output times): their
        # piecewise-linear data errors differ by a few 1e-6 (models/linear.py, numerical scheme)
        assert ys[0] == pytest.approx(gain * 1e-3, rel=2e-5)


def _burning(v: Vehicle, times, masses) -> Vehicle:
    return Vehicle(burn_time=30.0, thrust=v.thrust, mass=Profile(times, masses), roll_inertia=v.roll_inertia,
                   transverse_inertia=v.transverse_inertia, nozzle_distance=v.nozzle_distance,
                   initial_speed=v.initial_speed)


def test_drift_is_nothing_or_an_offset_when_the_mass_burns_at_one_end():
    """Oracle: an equivalent route. With the mass burnt in the last millisecond (b = 0 until then)
    the drift does next to nothing; with all of it burnt in the first ``dt`` it is the constant
    offset D but for the impulse it misses over ``dt``, a difference proportional to ``dt``."""
    v = stage()
    spin = [120 * RPM]
    late = linear.gains(_burning(v, (0.0, 29.999, 30.0), (304.3, 304.3, 97.5)), spin)[0]
    assert abs(late[DRIFT]) < 1e-3 * abs(late[OFFSET])
    misses = []
    for dt in (1e-4, 1e-5, 1e-6):
        g = linear.gains(_burning(v, (0.0, dt, 30.0), (304.3, 97.5, 97.5)), spin)[0]
        misses.append(abs(g[DRIFT] / g[OFFSET] - 1))
    assert misses[-1] < 1e-5
    assert misses[0] / misses[1] == pytest.approx(10.0, rel=1e-2)


def test_surrogate_scale_laws_carry_the_drift():
    """Oracle: the direct gains of the scaled vehicle; the mass scale leaves b, so the drift's
    gain, unchanged, and the thrust and burn-time scales act as on an offset."""
    v = stage()
    table = GainTable.build(v, (0.0, 0.0, 0.0), 100 * RPM, 140 * RPM, tilt=False, ratio_range=(1.0, 1.0))
    scales = np.ones((3, N_SCALES))
    scales[0, SCALE_INDEX["mass"]] = 1.2
    scales[1, SCALE_INDEX["thrust"]] = 1.05
    scales[2, SCALE_INDEX["burn_time"]] = 1.03
    mags = np.zeros((3, len(DISTURBANCE_NAMES)))
    mags[:, DRIFT] = 1e-3
    az = np.full((3, len(DISTURBANCE_NAMES)), 0.4)
    spins = np.full(3, 120 * RPM)
    d = table.scaled_direction(mags, az, spins, scales)
    for k in range(3):
        sv = scaled_vehicle(v, scales[k])
        g = linear.gains(sv, [120 * RPM])[0, DRIFT] * 1e-3 * np.exp(0.4j)
        # the components are over the nominal speed: compare directions at the scaled speed
        assert d["yr"][k] + 1j * d["yi"][k] == pytest.approx(g, rel=2e-3), k


def test_r110_refuses_the_drift_with_the_reason_and_the_fix():
    v = stage()
    dist = Disturbances(thrust_offset_drift=Disturbance(1e-3, 0.0))
    with pytest.raises(SpinoptError) as err:
        simulate(problem(v, dist, 120.0), model="r110")
    text = str(err.value)
    assert "thrust_offset_drift" in text and "linear or sixdof" in text
    assert disturbance("thrust_offset_drift").r110_refusal in text


# ----------------------------------------------------------------------------------------------
# The problem file

STAGE = SCOUT_YAML.replace("Scout-like test stage", "drift test")


def read(extra: str):
    import yaml

    return problem_from_dict(yaml.safe_load(STAGE + extra), "drift.yaml")


def test_file_reads_the_drift_in_any_length_unit():
    p = read("disturbances:\n  thrust_offset_drift: {value: 10 mm, azimuth: 60 deg}\n")
    assert p.disturbances.thrust_offset_drift == Disturbance(pytest.approx(0.01), pytest.approx(math.radians(60)))
    assert read("disturbances:\n  thrust_offset_drift: 0.4 in\n").disturbances.thrust_offset_drift.value == \
        pytest.approx(0.4 * 0.0254)


@pytest.mark.parametrize("text,key,words", [
    ("disturbances:\n  thrust_offset_drift: -1 mm\n", "disturbances.thrust_offset_drift",
     ("must not be negative", "mm", "azimuth")),
    ("disturbances:\n  thrust_offset_drift: 1 deg\n", "disturbances.thrust_offset_drift", ("length",)),
    ("disturbances:\n  thrust_offset_drift: {value: 1 mm, azimuth: 2 m}\n",
     "disturbances.thrust_offset_drift.azimuth", ("angle",)),
    ("disturbances:\n  thrust_offset_drift: 1 mm\ndesign:\n  find: min_spin_rate\n  pointing_tolerance: 0.5 deg\n"
     "  surrogate: r110\n", "disturbances.thrust_offset_drift", ("r110", "linear")),
])
def test_bad_drift_input_names_file_key_rule_and_fix(text, key, words):
    with pytest.raises(ProblemError) as err:
        read(text)
    assert err.value.path == "drift.yaml" and err.value.key == key
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_dispersions_and_budget_take_the_drift():
    p = read("dispersions:\n  thrust_offset_drift: {distribution: rayleigh, scale: 0.5 mm}\n"
             "design:\n  find: budget\n  pointing_tolerance: 0.5 deg\n"
             "  budget:\n    thrust_offset_drift: 1 mm\n    thrust_offset: {min: 0.1 mm, max: 2 mm}\n")
    assert p.dispersions.names == ("thrust_offset_drift",)
    assert p.dispersions.thrust_offset_drift.magnitude.scale == pytest.approx(5e-4)
    assert p.design.budget["thrust_offset_drift"].fixed == pytest.approx(1e-3)
    with pytest.raises(ProblemError) as err:
        read("dispersions:\n  thrust_offset_drift: {distribution: rayleigh, scale: 0.5 mm}\n"
             "design:\n  find: min_spin_rate\n  pointing_tolerance: 0.5 deg\n  surrogate: r110\n")
    assert err.value.key == "dispersions.thrust_offset_drift"


# ----------------------------------------------------------------------------------------------
# Everywhere a disturbance works: the Monte Carlo, the budget design, the export, the orbit burn


def test_monte_carlo_of_the_drift_alone_scales_its_gain():
    """Oracle: linearity. With the drift the only dispersed input and the linear model, each
    sample's sigma is |G_drift(p)| times its magnitude (the gain computed here by linear.gains);
    the sensitivity puts all the variance on it."""
    from spinopt import monte_carlo

    p = read("dispersions:\n  thrust_offset_drift: {distribution: rayleigh, scale: 0.5 mm}\n"
             "monte_carlo: {samples: 500, model: linear}\n")
    r = monte_carlo(p, backend=VM)
    ratio = np.asarray(r.columns["sigma"]) / np.asarray(r.columns["thrust_offset_drift"])
    gain = abs(linear.gains(p.vehicle, [p.spin_rate])[0, DRIFT])
    np.testing.assert_allclose(ratio, gain, rtol=1e-5)  # the table's spline in spin: 5e-7 of the gain
    assert r.sensitivity.shares == {"thrust_offset_drift": pytest.approx(1.0)}


def test_budget_design_spends_the_tolerance_on_the_drift():
    """Oracle: the worst-case combination of the designed tolerances with gains computed here,
    sum_i |G_i(p)| x_i, is the pointing tolerance (find: budget at the file's spin)."""
    from spinopt import solve

    p = read("design:\n  find: budget\n  pointing_tolerance: 0.5 deg\n  budget:\n"
             "    thrust_offset_drift: {min: 0.1 mm, max: 5 mm}\n    thrust_offset: {min: 0.1 mm, max: 2 mm}\n")
    design = solve(p, verify=False, backend=VM)
    assert design.status == "ok"
    g = np.abs(linear.gains(p.vehicle, [p.spin_rate])[0])
    x = np.array([design.budget[n] for n in DISTURBANCE_NAMES])
    assert x[DRIFT] > 0
    assert float(g @ x) == pytest.approx(0.5 * DEG, rel=1e-4)


def test_export_ports_name_the_drift(tmp_path):
    """The exported functions' parameter ports are the registry's parameter vector."""
    import json

    from spinopt import export, load_problem
    from spinopt.vehicle import PARAM_NAMES

    root = __import__("pathlib").Path(__file__).resolve().parent.parent
    export(load_problem(root / "problems" / "scout_like.yaml"), tmp_path, functions="sigma", backend=VM)
    text = json.dumps(json.loads((tmp_path / "manifest.json").read_text()))
    assert PARAM_NAMES[-2:] == ("thrust_offset_drift", "thrust_offset_drift_azimuth")
    assert "thrust_offset_drift_azimuth" in text


# The orbit burn against the linear model: its undisturbed burnout direction ends ~5e-8 rad off its
# reference and its steps follow the disturbance (models.sixdof_schedule), so sigma of a 2 mm
# drift (8e-6 rad) agrees to 1.3 % here, where the flat burn's promise is 1 %
ORBIT_LINEAR_RTOL = 0.02


def test_orbit_burn_takes_the_drift():
    """The orbit-aware burn (one VehicleModel with the flat one): a zero drift changes nothing bit
    for bit; oracle: the linear model for a 2 mm drift."""
    from spinopt import load_problem

    root = __import__("pathlib").Path(__file__).resolve().parent.parent
    p = load_problem(root / "problems" / "scout_injection.yaml")
    base = simulate(p, model="sixdof", backend=VM)
    zero = simulate(p.with_disturbances(replace_drift(p.disturbances, 0.0)), model="sixdof", backend=VM)
    np.testing.assert_array_equal(base.sigma, zero.sigma)
    drift = p.with_disturbances(replace_drift(Disturbances(), 2e-3))
    six = simulate(drift, model="sixdof", backend=VM)
    assert six.injection is not None  # the orbit burn ran
    lin = simulate(drift, model="linear", backend=VM)
    assert six.sigma[-1] == pytest.approx(lin.sigma[-1], rel=ORBIT_LINEAR_RTOL)


def replace_drift(disturbances: Disturbances, value: float) -> Disturbances:
    from dataclasses import replace

    return replace(disturbances, thrust_offset_drift=Disturbance(value, 60 * DEG))
