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
from spinopt.models import linear, reference
from spinopt.models.sixdof import reference_velocity
from spinopt.montecarlo import SampleSet, monte_carlo
from spinopt.montecarlo.engine import undisturbed_velocity
from spinopt.problem import problem_from_dict
from spinopt.vehicle import DISTURBANCE_NAMES, SCALE_NAMES, scaled_vehicle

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


# -- the surrogate interface: both implementations, and what is derived from them -------------

SPINS = np.array([20.0, 80.0, 120.0, 157.0, 300.0]) * RPM
DRIFT, OFFSET = DISTURBANCE_NAMES.index("thrust_offset_drift"), DISTURBANCE_NAMES.index("thrust_offset")


def _surrogates():
    from spinopt.models.surrogate import LinearSurrogate, R110Surrogate

    veh = scout_vehicle()
    return [LinearSurrogate(veh), R110Surrogate(veh), R110Surrogate(veh, fit="ignition", inertia_ratio="mean")]


@pytest.mark.parametrize("index", [0, 1, 2], ids=["linear", "r110", "r110-ignition-mean"])
def test_complex_gains_are_the_models_and_the_casadi_form_agrees(index):
    """Invariant: ``complex_gains`` is the model's own ``gains`` (the same arithmetic, bit for
    bit, with its fit options). Independent method: ``gains_function`` is a CasADi graph built
    separately (the linear model's segment steps symbolically, R-110's closed form on SX pairs),
    evaluated at the same spins, within 1e-12 of the largest gain."""
    from spinopt.models import r110

    s = _surrogates()[index]
    G = s.complex_gains(SPINS)
    if s.name == "linear":
        np.testing.assert_array_equal(G, linear.gains(s.vehicle, SPINS))
    else:
        np.testing.assert_array_equal(G, r110.gains(s.vehicle, SPINS, fit=s.fit, inertia_ratio=s.inertia_ratio))
    f = s.gains_function()
    pairs = np.array([np.array(f(p)).ravel() for p in SPINS])
    assert np.max(np.abs(pairs[:, 0::2] + 1j * pairs[:, 1::2] - G)) < 1e-12 * np.abs(G).max()


@pytest.mark.parametrize("index", [0, 1], ids=["linear", "r110"])
def test_sigma_function_matches_the_models_own_sigma(index):
    """Independent method: the interface's ``sigma_function`` (|sum G_i x_i e^{i phi_i}| on the
    gains function, what export writes) against each model's sigma of the whole parameter vector
    (``linear.sigma_function`` propagates one forcing column; ``r110.sigma_function`` is the closed
    form of all disturbances at once), at random parameters."""
    from spinopt.models import r110
    from spinopt.vehicle import PARAM_NAMES

    s = _surrogates()[index]
    own = (linear.sigma_function(s.vehicle) if s.name == "linear" else r110.sigma_function(s.vehicle))
    mine = s.sigma_function()
    rng = np.random.default_rng(4)
    for _ in range(5):
        params = np.array([rng.uniform(20, 300) * RPM if n == "spin_rate" else
                           rng.uniform(0, 2 * math.pi) if n.endswith("_azimuth") else rng.uniform(0, 1e-3)
                           for n in PARAM_NAMES])
        assert float(mine(params)) == pytest.approx(float(own(params)), rel=1e-12)


def test_r110_peak_tilts_are_its_sweeps_peak_tilt():
    """Independent method: R-110's unit peak tilts (``R110Surrogate.peak_tilts``) against
    ``sweep_r110``'s peak body tilt of each disturbance alone at its nominal value, divided by it
    (the closed form is linear in the disturbances)."""
    from spinopt.models import r110
    from spinopt.models.surrogate import R110Surrogate
    from spinopt.vehicle import DISTURBANCE_NAMES, Disturbances

    s = R110Surrogate(scout_vehicle())
    peaks = s.peak_tilts(SPINS)
    from spinopt.disturbances import disturbance

    for i, name in enumerate(DISTURBANCE_NAMES):
        if disturbance(name).r110_refusal is not None:  # no term in the closed form: no tilt
            assert np.all(peaks[:, i] == 0.0)
            continue
        one = Disturbances().only(name, 1e-3)
        sweep = r110.sweep_r110(s.vehicle, one, SPINS)
        np.testing.assert_allclose(peaks[:, i] * 1e-3, sweep.peak_body_tilt, rtol=1e-12)


def test_gain_models_are_derived_from_the_interface():
    """Invariant: the design's gain magnitudes of either surrogate are |complex_gains| (the
    vectorised scan form) and |gains_function| (the NLP form) of the same ``Surrogate``; the two
    forms agree at sample spins to 1e-12 (independent paths, as above)."""
    from spinopt.backend import Backend
    from spinopt.design.gains import GAIN_GUARD, linear_gain_model, r110_gain_model

    veh = scout_vehicle()
    lin, r = _surrogates()[:2]
    for model, s in ((linear_gain_model(veh, backend=Backend(compile="vm")), lin), (r110_gain_model(veh), r)):
        mags = model(SPINS)
        np.testing.assert_array_equal(mags, np.abs(s.complex_gains(SPINS)))
        nlp = np.array([np.array(model.function(p)).ravel() for p in SPINS])
        # each column on its own scale, but the drift's on the offset's (per metre of either: its
        # response nearly cancels, 1e-3 of the offset's, so its rounding is the offset's)
        scale = np.abs(mags).copy()
        scale[:, DRIFT] = np.maximum(scale[:, DRIFT], scale[:, OFFSET])
        # (and R-110's refused drift: gain 0, which the NLP form guards to GAIN_GUARD)
        assert np.all(np.abs(nlp - mags) <= 1e-12 * scale + GAIN_GUARD)


def test_r110_table_without_vehicle_dispersions_matches_sigma_batch():
    """Independent method: an r110 Monte Carlo of a fixed vehicle (R-110's gains splined in spin,
    ``GainTable`` of an ``R110Surrogate``) against ``r110.sigma_batch`` of the same samples'
    parameter vectors: within 1e-6 of the largest sigma (the spline's error is of the largest gain,
    as for the linear table; measured 1.2e-9 rad against 0.011 rad)."""
    from spinopt.models import r110

    data = dict(yaml.safe_load(SCOUT_YAML), monte_carlo={"model": "r110"},
                dispersions={"thrust_misalignment": {"distribution": "rayleigh", "scale": "0.05 deg"},
                             "thrust_offset": {"distribution": "uniform", "low": "0 mm", "high": "1 mm"},
                             "initial_pitch_rate": {"distribution": "rayleigh", "scale": "0.3 deg/s"},
                             "spin_rate": {"distribution": "normal", "std": "2 %"}})
    p = problem_from_dict(data, "stage.yaml")
    r = monte_carlo(p, samples=300, seed=2, sensitivity=False)  # the file's monte_carlo.model
    assert r.model == "r110" and r.status == "ok" and r.n_ok == 300
    cols = r.columns
    from spinopt.vehicle import PARAM_NAMES

    params = np.column_stack([cols[n] for n in PARAM_NAMES])
    batch = r110.sigma_batch(p.vehicle, params)
    np.testing.assert_allclose(cols["sigma"], batch, rtol=0, atol=1e-6 * batch.max())
    assert np.all(np.isnan(cols["linear_sigma"]))  # no linear model beside R-110
    assert any(w.startswith("model r110: R-110's 1961 closed form") for w in r.warnings)


@pytest.fixture(scope="module")
def example_runs(problems_dir):
    """The Monte Carlo example on R-110 and on the linear model, the same 400 samples (seed 1)."""
    import spinopt

    p = spinopt.load_problem(problems_dir / "scout_monte_carlo.yaml")
    return p, (monte_carlo(p, samples=400, model="r110", sensitivity=False),
               monte_carlo(p, samples=400, model="linear", sensitivity=False))


def test_r110_monte_carlo_of_the_example_is_simulate_on_each_scaled_vehicle(example_runs):
    """Independent method: each sample of the r110 run on scout_monte_carlo.yaml (every vehicle
    dispersed, so R-110 is refitted on each sample's vehicle) against ``r110.sigma_batch`` of that
    sample's vehicle rebuilt by ``scaled_vehicle`` (all samples) and ``simulate_r110`` (the closed
    form's history of all disturbances at once, ``simulate --model r110``; a few); its fit
    warnings are R-110's own."""
    from spinopt.models import r110
    from spinopt.vehicle import DISTURBANCE_NAMES, PARAM_NAMES, Disturbance, Disturbances

    p, (r, _) = example_runs
    cols = r.columns
    scales = np.column_stack([cols[f"{n}_scale"] for n in SCALE_NAMES])
    params = np.column_stack([cols[n] for n in PARAM_NAMES])
    batch = np.array([r110.sigma_batch(scaled_vehicle(p.vehicle, scales[k]), params[k:k + 1])[0]
                      for k in range(len(params))])
    np.testing.assert_allclose(cols["sigma"], batch, rtol=1e-12)
    for k in (0, 123, 399):
        d = Disturbances(**{n: Disturbance(cols[n][k], cols[f"{n}_azimuth"][k]) for n in DISTURBANCE_NAMES})
        run = r110.simulate_r110(scaled_vehicle(p.vehicle, scales[k]), d, cols["spin_rate"][k], gravity=p.gravity)
        assert run.sigma_final == pytest.approx(cols["sigma"][k], rel=1e-12)
    fits = r110.fit_warnings(r110.fit_constants(p.vehicle))
    assert fits and all(w in r.warnings for w in fits)


def test_r110_percentile_is_close_to_the_linear_one_on_the_example(example_runs):
    """Measured: on the same 400 samples R-110's sigma is 7.7 % below the linear model's at the
    median (per sample from -41 % to +88 %: its M/I fits are off by up to 12 % over this burn, and
    each sample's error depends on its mix of disturbances), and its 99.73th percentile estimate
    6 to 8 % below (2000 samples: 0.851 against 0.916 deg). The bound checks R-110 within 12 % of
    the linear model at every level, and below it (the fits' sign on this vehicle)."""
    _, (r, lin) = example_runs
    for q in (50.0, 90.0, 99.0):
        ratio = np.percentile(r.columns["sigma"], q) / np.percentile(lin.columns["sigma"], q)
        assert 0.88 < ratio < 1.0, (q, ratio)
    ratio = r.statistics.percentile_estimate / lin.statistics.percentile_estimate
    assert 0.88 < ratio < 1.0, ratio


def test_command_line_runs_model_r110(tmp_path, capsys):
    """The command line's --model offers r110 and its JSON says so, with R-110's own note."""
    import json

    from spinopt.cli import main

    path = tmp_path / "stage.yaml"
    path.write_text(SCOUT_YAML + "dispersions:\n  thrust_misalignment: {distribution: rayleigh, scale: 0.05 deg}\n"
                    "  spin_rate: {distribution: normal, std: 2 %}\n")
    assert main(["montecarlo", str(path), "--model", "r110", "--samples", "200", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model"] == "r110" and out["status"] == "ok"
    assert any(w.startswith("model r110") for w in out["warnings"])
