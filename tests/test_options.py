"""The rest of the rigid-body physics, as options: the free roll equation, a roll torque and the
jet Coriolis force (docs/conventions.md, options); R-110's model stays the default."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad

from builders import DEG, RPM, problem
from spinopt.backend import Backend
from spinopt.errors import ProblemError
from spinopt.models.sixdof import sixdof_model
from spinopt.problem import problem_from_dict
from spinopt.simulation import simulate
from spinopt.vehicle import Disturbance, Disturbances, Profile, Vehicle

# Integration accuracy of the default 6-DOF against closed forms on these smooth cases.
CLOSED_FORM_RTOL = 1e-7


def _bare_body(**changes) -> Vehicle:
    """A body with no thrust, constant mass 100 kg, I_x = 2, I = 10 kg m^2, l = 1 m."""
    base = dict(burn_time=10.0, thrust=Profile.constant(0.0), mass=Profile.constant(100.0),
                roll_inertia=Profile.constant(2.0), transverse_inertia=Profile.constant(10.0),
                nozzle_distance=Profile.constant(1.0), initial_speed=100.0, nozzle_exit_radius=0.1,
                roll="free")
    base.update(changes)
    return Vehicle(**base)


def test_free_roll_without_mass_flow_keeps_the_roll_angular_momentum():
    """Exact: torque-free, no mass flow, I_x falling from 2 to 1 kg m^2: the roll jet damping is
    dI_x/dt alone, so I_x p is conserved and the spin doubles (p = p0 I_x(0) / I_x(t))."""
    veh = _bare_body(roll_inertia=Profile.linear(2.0, 1.0, 10.0))
    traj = simulate(problem(veh, Disturbances(), 60.0))
    ix = veh.roll_inertia.sample(traj.time)
    np.testing.assert_allclose(ix * traj["spin"], 2.0 * 60.0 * RPM, rtol=CLOSED_FORM_RTOL)
    assert traj["spin"][-1] == pytest.approx(2 * 60.0 * RPM, rel=CLOSED_FORM_RTOL)
    # and the constant-roll default holds the spin instead
    held = simulate(problem(replace(veh, roll="constant"), Disturbances(), 60.0))
    np.testing.assert_allclose(held["spin"], 60.0 * RPM, rtol=1e-12)


def test_spin_motor_torque_integrates_to_the_closed_form():
    """Exact: a constant roll torque of 0.5 N m on I_x = 2 kg m^2 spins the body up linearly,
    p(t) = p0 + T t / I_x, from 10 rpm."""
    veh = _bare_body(roll_torque=Profile.constant(0.5))
    traj = simulate(problem(veh, Disturbances(), 10.0))
    np.testing.assert_allclose(traj["spin"], 10.0 * RPM + 0.5 * traj.time / 2.0, rtol=CLOSED_FORM_RTOL)
    assert veh.spin_history(10.0 * RPM, traj.time) == pytest.approx(traj["spin"], rel=1e-6)


def test_uniformly_burning_cylinder_keeps_its_spin_with_a_free_roll():
    """Published (Eke and Nanjangud's uniformly burning cylinder, docs/provenance.md): with the
    exhaust through the whole aft face (r_n = R), c'_x = mdot R^2/2 + dI_x/dt = 0, so the spin stays
    0.3 rad/s while the transverse rate decays as (m/m0)^0.5 (the transverse jet damping)."""
    R, L, rho = 1.0, 1.0, 1020.0
    h = L / 2
    m0 = rho * math.pi * R**2 * L
    mdot = 0.002 * rho * math.pi * R**2 * 5.0
    tb = 99.0
    m1 = m0 - mdot * tb
    k1sq, k3sq = R**2 / 4 + h**2 / 3, R**2 / 2
    veh = Vehicle(burn_time=tb, thrust=Profile.constant(0.0), mass=Profile.linear(m0, m1, tb),
                  roll_inertia=Profile.linear(m0 * k3sq, m1 * k3sq, tb),
                  transverse_inertia=Profile.linear(m0 * k1sq, m1 * k1sq, tb),
                  nozzle_distance=Profile.constant(h), initial_speed=1.0, nozzle_exit_radius=R,
                  jet_damping="mass_flow", roll="free")
    traj = simulate(problem(veh, Disturbances(initial_pitch_rate=Disturbance(0.2)), 0.3 / RPM))
    np.testing.assert_allclose(traj["spin"], 0.3, rtol=1e-9)
    assert traj["transverse_rate"][-1] == pytest.approx(0.2 * (m1 / m0) ** 0.5, rel=1e-4)


def test_jet_coriolis_force_against_quadrature():
    """Independent method (SciPy quadrature of the closed-form force): a non-spinning body turning
    at q0 = 0.1 rad/s about y while 5 kg/s flows out through an exit 1 m aft feels
    F = -2 mdot omega x r_e = (0, 0, -2 mdot q0 l) in body axes; its velocity gains
    int R_y(q0 t) F / m(t) dt, and nothing else changes (no thrust, no moment)."""
    q0, mdot, l, m0, tb = 0.1, 5.0, 1.0, 100.0, 10.0
    veh = _bare_body(mass=Profile.linear(m0, m0 - mdot * tb, tb), roll="constant", jet_coriolis=True)
    prob = problem(veh, Disturbances(initial_pitch_rate=Disturbance(q0)), 0.0)
    on, off = simulate(prob), simulate(replace(prob, vehicle=replace(veh, jet_coriolis=False)))
    dv = on["velocity"][:, -1] - off["velocity"][:, -1]
    fz = -2.0 * mdot * q0 * l

    def component(i):  # R_y(theta) (0, 0, fz) = fz (sin theta, 0, cos theta), theta = q0 t
        return quad(lambda t: fz * (math.sin(q0 * t), 0.0, math.cos(q0 * t))[i] / (m0 - mdot * t), 0.0, tb,
                    epsabs=1e-14, epsrel=1e-13)[0]

    np.testing.assert_allclose(dv, [component(0), 0.0, component(2)], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(on["body_tilt"], off["body_tilt"], atol=1e-12)


def test_defaults_leave_the_examples_unchanged(scout):
    """Invariant: roll constant and no Coriolis are the defaults, and naming them explicitly gives
    R-110's model bit for bit."""
    explicit = replace(scout, vehicle=replace(scout.vehicle, roll="constant", jet_coriolis=False))
    assert simulate(explicit).sigma_final == simulate(scout).sigma_final


def test_options_on_the_scout_like_stage(scout):
    """Invariant and scale: on the Scout-like stage (r_n = 0.15 m, while I_x falls from 8.8 to
    2.8 kg m^2) a free roll spins the body up as it burns (dI_x/dt outweighs mdot r_n^2/2), as
    Vehicle.spin_history predicts to 1e-4, to about twice its ignition spin; the late burn, which
    weighs most in the velocity, then tilts less and sigma falls by a few per cent (5 % measured);
    the jet Coriolis force moves sigma by 4.2e-5 of itself (measured; docs/validation.md)."""
    free = replace(scout, vehicle=replace(scout.vehicle, roll="free"))
    t_free = simulate(free)
    predicted = free.vehicle.spin_history(scout.spin_rate, t_free.time)
    np.testing.assert_allclose(t_free["spin"], predicted, rtol=1e-4)
    assert t_free["spin"][-1] > 1.5 * scout.spin_rate
    base = simulate(scout).sigma_final
    assert 0.01 < 1 - t_free.sigma_final / base < 0.1
    coriolis = simulate(replace(scout, vehicle=replace(scout.vehicle, jet_coriolis=True))).sigma_final
    assert 1e-6 < abs(coriolis / base - 1) < 1e-3
    # the surrogates hold the spin, and say so when a free roll moves it
    lin = simulate(free, model="linear")
    assert any("roll: free" in w and "use model sixdof" in w for w in lin.warnings)


def test_batched_burn_carries_the_options(scout):
    """Independent method: the batched, mapped burn (lanes) against the recorder, with every
    option on."""
    veh = replace(scout.vehicle, roll="free", roll_torque=Profile.linear(2.0, -1.0, 30.0), jet_coriolis=True)
    dist = Disturbances(thrust_misalignment=Disturbance(0.1 * DEG, 0.4),
                        initial_pitch_rate=Disturbance(0.3 * DEG, 1.0))
    prob = replace(scout, vehicle=veh, disturbances=dist)
    from spinopt.models.sixdof import steps_for_burn

    n = int(steps_for_burn(veh, dist.params(scout.spin_rate), method="dp5_nonrolling")[0])
    recorded = simulate(prob, steps=n).sigma_final
    batched = sixdof_model(veh, (0.0, 0.0, 0.0), Backend(), "dp5_nonrolling").batch(
        [dist.params(scout.spin_rate)], bucket=False).sigma[0]
    assert batched == pytest.approx(recorded, rel=1e-7)


SCOUT_DATA = {
    "name": "options", "vehicle": {
        "burn_time": "30 s", "thrust": "17.3 kN", "mass": ["304.3 kg", "97.5 kg"],
        "roll_inertia": ["8.8 kg*m^2", "2.8 kg*m^2"], "transverse_inertia": ["79 kg*m^2", "25 kg*m^2"],
        "nozzle_distance": "0.9 m", "nozzle_exit_radius": "0.15 m", "initial_speed": "4850 m/s"},
    "spin_rate": "120 rpm",
}


@pytest.mark.parametrize("changes, match", [
    ({"roll": "spinning"}, r"vehicle\.roll: must be one of constant, free"),
    ({"roll_torque": "2 N*m"}, r"vehicle\.roll_torque: acts only with roll: free"),
    ({"roll": "free", "roll_torque": "2 kg"}, r"vehicle\.roll_torque.*a torque"),
    ({"jet_coriolis": "yes please"}, r"vehicle\.jet_coriolis: must be true or false"),
])
def test_option_validation(changes, match):
    """Invariant: each option is a closed set or a typed value, and a roll torque without a free
    roll is refused rather than ignored."""
    data = {**SCOUT_DATA, "vehicle": {**SCOUT_DATA["vehicle"], **changes}}
    with pytest.raises(ProblemError, match=match):
        problem_from_dict(data, path="problems/x.yaml")


def test_free_roll_needs_the_exit_radius():
    """Invariant: the roll jet damping uses r_n; a free roll without it is refused, not run at 0."""
    vehicle = {k: v for k, v in SCOUT_DATA["vehicle"].items() if k != "nozzle_exit_radius"}
    with pytest.raises(ProblemError, match=r"vehicle\.roll: free needs vehicle\.nozzle_exit_radius"):
        problem_from_dict({**SCOUT_DATA, "vehicle": {**vehicle, "roll": "free"}}, path="problems/x.yaml")


def test_options_read_from_a_problem_file():
    """Invariant: the file's options reach the Vehicle."""
    data = {**SCOUT_DATA, "vehicle": {**SCOUT_DATA["vehicle"], "roll": "free",
                                      "roll_torque": ["3 N*m", "0 N*m"], "jet_coriolis": True}}
    v = problem_from_dict(data).vehicle
    assert v.roll == "free" and v.jet_coriolis and v.roll_torque.sample(15.0) == pytest.approx(1.5)
