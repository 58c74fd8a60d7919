"""The one surrogate interface (spinopt.models.surrogate) and the one undisturbed reference
(spinopt.models.reference.burnout_velocity), as the 6-DOF, the Monte Carlo and the design use them.

Oracles: exact (the rocket equation for the undisturbed speed, and its scale law); an independent
method (the speed gained by an explicitly scaled vehicle, ``vehicle.scaled_vehicle``, integrated
afresh); invariants (the three users of the reference agree bit for bit; a design's common samples
and a Monte Carlo of the same seed see the same surrogate, bit for bit).
"""

import ast
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

from builders import SCOUT_YAML, scout_vehicle
from spinopt.models import reference
from spinopt.models.sixdof import reference_velocity
from spinopt.montecarlo import SampleSet, monte_carlo
from spinopt.montecarlo.engine import undisturbed_velocity
from spinopt.problem import problem_from_dict
from spinopt.vehicle import SCALE_NAMES, scaled_vehicle

RPM = 2 * math.pi / 60
GRAVITY = (0.3, -0.2, -9.81)
SCALES = np.array([[1.02, 0.99, 1.0, 1.01, 0.98, 1.005, 1.03],
                   [0.97, 1.01, 1.02, 0.99, 1.0, 0.995, 0.98],
                   [1.0] * 7])


def test_burnout_velocity_is_the_rocket_equation_on_the_scaled_vehicle():
    """Exact: constant thrust and a linear mass give dV = (T/mdot) ln(m0/m1); a scaled vehicle
    (thrust s_T, mass s_m, time s_t) gains s_t (s_T/s_m) dV, and gravity acts over s_t t_b."""
    veh = scout_vehicle()
    T, m0, m1, tb = 17.3e3, 304.3, 97.5, 30.0
    dv = T / ((m0 - m1) / tb) * math.log(m0 / m1)
    s = dict(zip(SCALE_NAMES, SCALES[0]))
    vx, vy, vz = reference.burnout_velocity(veh, GRAVITY, SCALES)
    t = s["burn_time"] * tb
    expected = s["initial_speed"] * veh.initial_speed + s["burn_time"] * s["thrust"] / s["mass"] * dv
    # speed_gain integrates T/m by 10-point Gauss-Legendre per table piece: 1e-11 over this burn
    assert vx[0] == pytest.approx(expected + GRAVITY[0] * t, rel=1e-10)
    assert (vy[0], vz[0]) == pytest.approx((GRAVITY[1] * t, GRAVITY[2] * t), rel=1e-15)


def test_scale_law_against_the_explicitly_scaled_vehicle():
    """Independent method: the speed gained by ``scaled_vehicle`` (its tables rebuilt and
    integrated afresh by ``reference.speed_gain``) is the scale law's, for each sample."""
    veh = scout_vehicle()
    vx, _, _ = reference.burnout_velocity(veh, (0.0, 0.0, 0.0), SCALES)
    for row, v in zip(SCALES, vx):
        sv = scaled_vehicle(veh, row)
        assert v == pytest.approx(sv.initial_speed + float(reference.speed_gain(sv, sv.burn_time)[0]), rel=1e-12)


def test_the_6dof_the_monte_carlo_and_the_formula_agree():
    """Invariant: the Monte Carlo's reference (NumPy rows) is the formula's, bit for bit, and the
    6-DOF's (CasADi, symbolic scales evaluated) agrees to rounding: CasADi folds the constants of
    ``g s_t t_b`` into ``(g t_b) s_t``, which rounds differently in the last bit."""
    veh = scout_vehicle()
    rows = undisturbed_velocity(veh, GRAVITY, SCALES)
    direct = np.column_stack(reference.burnout_velocity(veh, GRAVITY, SCALES))
    s = ca.SX.sym("s", len(SCALE_NAMES))
    f = ca.Function("ref", [s], [reference_velocity(veh, GRAVITY, s)])
    symbolic = np.array([np.array(f(row)).ravel() for row in SCALES])
    assert np.array_equal(rows, direct)
    np.testing.assert_allclose(symbolic, rows, rtol=4e-16, atol=0)
    nominal = np.array(reference_velocity(veh, GRAVITY)).ravel()
    np.testing.assert_allclose(nominal, rows[2], rtol=4e-16, atol=0)


def _stage(dispersions):
    return problem_from_dict(dict(yaml.safe_load(SCOUT_YAML), dispersions=dispersions), "stage.yaml")


def test_design_samples_and_a_monte_carlo_share_the_surrogate():
    """Invariant: ``SampleSet`` (the probabilistic design's common samples) and a linear Monte
    Carlo of the same seed draw the same samples and evaluate the same surrogate on them, bit for
    bit, when the gain table covers the same spins."""
    p = _stage({"thrust_misalignment": {"distribution": "rayleigh", "scale": "0.05 deg"},
                "initial_pitch_rate": {"distribution": "rayleigh", "scale": "0.3 deg/s"},
                "spin_rate": {"distribution": "normal", "std": "2 %"}})
    spin = p.spin_rate
    samples = SampleSet(p, 500, 3, (spin, spin))
    rows, sigma = samples.linear_sigma(spin)
    mc = monte_carlo(p, samples=500, seed=3, model="linear", sensitivity=False)
    assert np.array_equal(rows, np.arange(500))
    assert np.array_equal(sigma, mc.columns["linear_sigma"])
    share = samples.validity_share(spin)
    assert share == np.count_nonzero(mc.columns["validity_tier"] > 0) / 500


def test_probabilistic_design_uses_the_monte_carlo_public_api():
    """Structure: the probabilistic design imports the Monte Carlo package (its public API) and
    its pure statistics, none of its internals (engine, sampling, cost, run)."""
    source = Path(__file__).parents[1] / "spinopt" / "design" / "probabilistic.py"
    imported = set()
    for node in ast.walk(ast.parse(source.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and "montecarlo" in node.module:
            imported.add(node.module)
    assert imported <= {"montecarlo", "montecarlo.statistics"}, imported


@pytest.mark.parametrize("inertia", [False, True])
def test_scale_laws_against_the_scaled_vehicles_own_gains(inertia):
    """Independent method: the Monte Carlo's surrogate of dispersed vehicles (the scale laws on
    the nominal vehicle's component gains, ``GainTable.scaled_direction``) against
    ``linear.gains`` of each sample's vehicle rebuilt by ``scaled_vehicle``. Without an inertia
    dispersion the laws are exact (the spline's 1e-6 is left); with one, the inertia-ratio
    table's interpolation adds up to 3e-4."""
    from spinopt.models import linear
    from spinopt.montecarlo.engine import linear_surrogate_for
    from spinopt.montecarlo.sampling import Sampler

    vehicle = {"thrust": {"distribution": "normal", "std": "1 %"},
               "mass": {"distribution": "normal", "std": "1 %"},
               "burn_time": {"distribution": "normal", "std": "1 %"},
               "nozzle_distance": {"distribution": "normal", "std": "2 %"},
               "initial_speed": {"distribution": "normal", "std": "2 %"}}
    if inertia:
        vehicle.update(transverse_inertia={"distribution": "normal", "std": "1 %"},
                       roll_inertia={"distribution": "normal", "std": "1 %"})
    p = _stage(dict({"thrust_misalignment": {"distribution": "rayleigh", "scale": "0.05 deg"},
                     "thrust_offset": {"distribution": "uniform", "low": "0 mm", "high": "1 mm"},
                     "principal_axis_misalignment": {"distribution": "uniform", "low": "0 deg", "high": "0.1 deg"},
                     "initial_pitch_rate": {"distribution": "rayleigh", "scale": "0.3 deg/s"},
                     "spin_rate": {"distribution": "normal", "std": "2 %"}}, **vehicle))
    sampler = Sampler(p, 9)
    table = linear_surrogate_for(p, sampler, p.spin_rate)
    inputs = sampler.draw(0, 24)
    spins = inputs.spin_rates(p.spin_rate)
    d = table.scaled_direction(inputs.magnitudes, inputs.azimuths, spins, inputs.scales)
    err = []
    for k in range(inputs.n):
        G = linear.gains(scaled_vehicle(p.vehicle, inputs.scales[k]), [spins[k]])[0]
        Y = np.sum(G * inputs.magnitudes[k] * np.exp(1j * inputs.azimuths[k]))
        err.append(abs(d["yr"][k] + 1j * d["yi"][k] - Y) / abs(Y))
    assert max(err) < (5e-4 if inertia else 1e-5), max(err)
