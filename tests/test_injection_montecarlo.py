"""The Monte Carlo of a problem with a trajectory section (issue 18): every sample's burn flown
in its orbit, its orbit in the store, the orbit's statistics and the probability of missing an
orbit tolerance (spinopt.montecarlo.orbit).

Oracles, named in each test: ``spinopt.simulate`` of each sample's disturbances on the same
problem (an independent path: one recorded burn, its own orbit); the invariant that with nothing
dispersed but the spin every sample's orbit is the simulate orbit; order statistics computed
here from the sorted column with scipy.stats.binom; the count of violating samples and the
Clopper-Pearson interval from scipy.stats.beta; a resumed run against the uninterrupted one.
"""

import json
import math

import numpy as np
import pytest
import yaml
from scipy import stats as sps

import spinopt
from spinopt.errors import ProblemError
from spinopt.models.sixdof_schedule import _bucket, steps_for_burn
from spinopt.montecarlo import monte_carlo
from spinopt.montecarlo.orbit import DEVIATION, QUANTITIES
from spinopt.montecarlo.sampling import FAILED, OK
from spinopt.options import SIXDOF_METHOD
from spinopt.problem import problem_from_dict
from spinopt.vehicle import DISTURBANCE_NAMES, Disturbance, Disturbances

DISTURBANCES = {
    "thrust_misalignment": {"distribution": "rayleigh", "scale": "0.05 deg"},
    "thrust_offset": {"distribution": "uniform", "low": "0 mm", "high": "1 mm"},
    "initial_pitch_rate": {"distribution": "rayleigh", "scale": "0.3 deg/s"},
    "spin_rate": {"distribution": "normal", "std": "2 %"},
}
SAMPLES = 160


@pytest.fixture(scope="module")
def base(problems_dir):
    with open(problems_dir / "scout_injection_monte_carlo.yaml") as f:
        return yaml.safe_load(f)


def injection_problem(base, dispersions=None, monte_carlo=None, path="test.yaml"):
    data = dict(base)
    if dispersions is not None:
        data["dispersions"] = dispersions
    data["monte_carlo"] = {**base["monte_carlo"], "samples": SAMPLES, **(monte_carlo or {})}
    return problem_from_dict(data, path)


@pytest.fixture(scope="module")
def disturbed(base):
    """The misalignments and the spin dispersed, the nominal vehicle (simulate flies it)."""
    return injection_problem(base, DISTURBANCES)


@pytest.fixture(scope="module")
def run(disturbed):
    return monte_carlo(disturbed, sensitivity=False, control_variate=False)


def _simulated(problem, r, i):
    """``simulate`` of sample ``i``'s disturbances at its spin, at the step count the batched
    6-DOF took for it (its bucketed ``steps_for_burn``)."""
    d = Disturbances(**{n: Disturbance(float(r[n][i]), float(r[f"{n}_azimuth"][i])) for n in DISTURBANCE_NAMES})
    spin = float(r["spin_rate"][i])
    n = _bucket(int(steps_for_burn(problem.vehicle, np.array([d.params(spin)]), method=SIXDOF_METHOD)[0]))
    return spinopt.simulate(problem.with_disturbances(d), spin, steps=n)


def test_each_sample_orbit_equals_simulate(disturbed, run):
    """Independent path: ``spinopt.simulate`` of four samples' disturbances (one recorded burn
    each, its orbit from ``orbital_elements``) gives the stored orbit and its deviation to 1e-9
    relative, and sigma to 1e-9."""
    assert run.success and run.orbit is not None
    for i in (0, 1, 57, SAMPLES - 1):
        traj = _simulated(disturbed, run, i)
        e, d = traj.orbit, traj.orbit_deviation
        for name in QUANTITIES:
            assert run[name][i] == pytest.approx(getattr(e, name), rel=1e-9, abs=1e-12), name
            assert run[name + DEVIATION][i] == pytest.approx(getattr(d, name), rel=1e-6, abs=1e-9 * max(
                1.0, abs(getattr(e, name)))), name
        assert run.sigma[i] == pytest.approx(traj.sigma_final, rel=1e-9)


def test_spin_alone_dispersed_gives_the_simulate_orbit_on_every_sample(base):
    """Invariant: with every disturbance zero and only the spin dispersed, no moment acts, the
    body keeps its ignition attitude whatever the spin, so every sample's orbit is the undisturbed
    simulate orbit (deviations and sigma 0 to rounding)."""
    p = injection_problem(base, {"spin_rate": {"distribution": "normal", "std": "2 %"}}, {"samples": 24})
    p = p.with_disturbances(Disturbances())
    r = monte_carlo(p, sensitivity=False, control_variate=False)
    e = spinopt.simulate(p).orbit
    for name in QUANTITIES:
        np.testing.assert_allclose(r[name], getattr(e, name), rtol=1e-9, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(r[name + DEVIATION], 0.0, atol=1e-9 * max(1.0, abs(getattr(e, name))))
    assert np.all(r.sigma < 1e-12)  # rounding: the two burns integrate the same motion on other steps


def test_percentile_interval_is_the_order_statistics_of_the_column(run):
    """Independent order statistics: from the sorted column, the lower bound is x_(k) with k the
    largest rank of P(Binomial(n, q_lo) >= k) >= c, the upper one x_(k) with k the smallest of
    P(Binomial(n, q_hi) <= k - 1) >= c, by scipy.stats.binom; q = (1 -+ p)/2. At 160 samples
    no order statistic bounds 0.135 % (None); at p = 0.9, c = 0.9 both exist."""
    stats = run.orbit.quantities["perigee_altitude"]
    assert stats.lower_bound is None and stats.upper_bound is None
    r = monte_carlo(run.problem, sensitivity=False, control_variate=False, probability=0.9, confidence=0.9)
    n = SAMPLES
    for name in ("perigee_altitude", "apogee_altitude", "inclination", "eccentricity"):
        x = np.sort(r[name][r.ok])
        q_lo, q_hi = 0.05, 0.95
        k_lo = max(k for k in range(1, n + 1) if sps.binom.sf(k - 1, n, q_lo) >= 0.9)
        k_hi = min(k for k in range(1, n + 1) if sps.binom.cdf(k - 1, n, q_hi) >= 0.9)
        s = r.orbit.quantities[name]
        assert s.lower_bound == x[k_lo - 1] and s.upper_bound == x[k_hi - 1], name
        assert s.lower == pytest.approx(np.percentile(x, 5.0), rel=1e-12)
        assert s.upper == pytest.approx(np.percentile(x, 95.0), rel=1e-12)
        assert s.mean == pytest.approx(np.mean(x), rel=1e-12)
        assert s.std == pytest.approx(np.std(x, ddof=1), rel=1e-12)


@pytest.mark.parametrize("model", ["linear", "r110"])
def test_surrogate_model_with_a_trajectory_is_refused(disturbed, model):
    """A surrogate's gain table (linear or R-110) has no position deviation: refused, naming the
    key and the model."""
    with pytest.raises(ProblemError) as info:
        monte_carlo(disturbed, model=model)
    text = str(info.value)
    assert "monte_carlo.model" in text and "sixdof" in text and f"model {model}" in text


def test_screen_is_off_and_said(run):
    """The screened tail is about sigma: with a trajectory the 6-DOF runs every sample, and
    info says why."""
    assert run.info.screen == "off" and "orbit" in run.info.screen_fallback
    assert run.info.sixdof_samples == SAMPLES


def test_resumed_trajectory_run_equals_the_uninterrupted_one(disturbed, run, tmp_path):
    """A run stopped after one chunk and resumed from its Parquet store gives every column of the
    uninterrupted run bit for bit (orbit columns included), and the manifest names their units."""
    out = tmp_path / "run"
    first = monte_carlo(disturbed, sensitivity=False, control_variate=False, chunk_size=64,
                        out_dir=out, max_chunks=1)
    assert str(first.status) == "partial"
    again = monte_carlo(disturbed, sensitivity=False, control_variate=False, chunk_size=64,
                        out_dir=out, resume=True)
    assert again.info.chunks_resumed == 1
    for k, v in run.columns.items():
        assert np.array_equal(again[k], v, equal_nan=True), k
    manifest = json.loads((out / "_manifest.json").read_text())
    assert manifest["columns"]["perigee_altitude"].startswith("m ")
    assert manifest["columns"]["inclination_deviation"].startswith("rad ")
    assert again.orbit.to_dict() == run.orbit.to_dict()


TOLERANCE = {"perigee_altitude": {"min": "690 km"}, "apogee_altitude": {"max": "1700 km"},
             "inclination": {"max_deviation": "0.004 deg"}}


def test_orbit_tolerance_miss_probability_is_the_count_and_clopper_pearson(base, run):
    """Independent count: a sample misses when its perigee is below 690 km, its apogee above
    1700 km or |i - i_undisturbed| above 0.004 deg (counted here from the columns, i_undisturbed
    from ``simulate`` without disturbances); the estimate is misses / n exactly, the interval the
    Clopper-Pearson one from scipy.stats.beta at 90 %."""
    p = injection_problem(base, DISTURBANCES, {"orbit_tolerance": TOLERANCE})
    r = monte_carlo(p, sensitivity=False, control_variate=False)
    ok = r.ok
    assert np.array_equal(r["perigee_altitude"], run["perigee_altitude"], equal_nan=True)
    i0 = spinopt.simulate(p.with_disturbances(Disturbances())).orbit.inclination
    per = {"perigee_altitude": r["perigee_altitude"] < 690e3, "apogee_altitude": r["apogee_altitude"] > 1700e3,
           "inclination": np.abs(r["inclination"] - i0) > 0.004 * math.pi / 180}
    c = 0.9
    for m in r.orbit.tolerance:
        miss = (np.logical_or.reduce(list(per.values())) if m.quantity == "any" else per[m.quantity])[ok]
        k, n = int(miss.sum()), int(ok.sum())
        assert (m.misses, m.n) == (k, n) and m.estimate == k / n
        lo = 0.0 if k == 0 else sps.beta.ppf((1 - c) / 2, k, n - k + 1)
        hi = 1.0 if k == n else sps.beta.ppf((1 + c) / 2, k + 1, n - k)
        assert m.interval == pytest.approx((lo, hi), rel=1e-9)
    assert 0 < r.orbit.miss.misses < SAMPLES  # the bounds are chosen to bite
    d = r.to_dict()["orbit"]["tolerance"]
    assert d["misses"] == r.orbit.miss.misses and set(d["quantities"]) == set(TOLERANCE)


@pytest.mark.parametrize("tolerance, key, words", [
    ({"perigee": {"min": "600 km"}}, "monte_carlo.orbit_tolerance.perigee", ["unknown key", "perigee_altitude"]),
    ({"perigee_altitude": {"min": "700 km", "max": "600 km"}}, "monte_carlo.orbit_tolerance.perigee_altitude",
     ["min 700 km is above max 600 km", "swap"]),
    ({"perigee_altitude": {"min": "600 deg"}}, "monte_carlo.orbit_tolerance.perigee_altitude.min", ["length"]),
    ({"inclination": {"max_deviation": "0.05 km"}}, "monte_carlo.orbit_tolerance.inclination.max_deviation",
     ["angle"]),
    ({"inclination": {"max_deviation": "-0.05 deg"}}, "monte_carlo.orbit_tolerance.inclination.max_deviation",
     ["negative", "positive"]),
    ({"eccentricity": {"max": "0.1 m"}}, "monte_carlo.orbit_tolerance.eccentricity.max", ["plain number"]),
    ({"inclination": {}}, "monte_carlo.orbit_tolerance.inclination", ["no bound", "max_deviation"]),
    ({}, "monte_carlo.orbit_tolerance", ["empty"]),
])
def test_bad_orbit_tolerance_is_refused_with_file_key_rule_and_fix(base, tolerance, key, words):
    """Each bad orbit_tolerance is a ProblemError naming the file, the key, the rule and the fix."""
    with pytest.raises(ProblemError) as info:
        injection_problem(base, DISTURBANCES, {"orbit_tolerance": tolerance}, path="mine.yaml")
    text = str(info.value)
    assert "mine.yaml" in text and key in text, text
    for w in words:
        assert w in text, text


def test_orbit_tolerance_without_a_trajectory_is_refused(base):
    """orbit_tolerance needs the orbit: without a trajectory section it names the key and the fix."""
    data = {k: v for k, v in base.items() if k != "trajectory"}
    data["vehicle"] = {**base["vehicle"], "initial_speed": "4850 m/s"}
    data["monte_carlo"] = {**base["monte_carlo"], "orbit_tolerance": {"perigee_altitude": {"min": "600 km"}}}
    with pytest.raises(ProblemError) as info:
        problem_from_dict(data, "flat.yaml")
    text = str(info.value)
    assert "flat.yaml" in text and "monte_carlo.orbit_tolerance" in text and "trajectory" in text


def test_escape_orbits_store_nan_apogee_and_miss_apogee_bounds(base):
    """Invariant of an escape burn (ignition at 9000 m/s, burnout far past the escape speed at
    700 km, 10.4 km/s): every sample has C3 > 0, its apogee stored as NaN (only for an escape
    orbit), its perigee finite; the apogee's upper bound counts it as above every bound apogee
    (inf), and every sample misses an apogee bound."""
    data = dict(base)
    data["trajectory"] = {**base["trajectory"], "ignition": {**base["trajectory"]["ignition"], "speed": "9000 m/s"}}
    data["monte_carlo"] = {**base["monte_carlo"], "samples": 12, "percentile": "50 %", "confidence": "50 %",
        "orbit_tolerance": {"apogee_altitude": {"max": "1e6 km"}}}
    data["dispersions"] = DISTURBANCES
    r = monte_carlo(problem_from_dict(data, "escape.yaml"), sensitivity=False, control_variate=False)
    assert np.all(r["c3"] > 0) and np.all(np.isnan(r["apogee_altitude"]))
    assert np.all(np.isfinite(r["perigee_altitude"]))
    apo = r.orbit.quantities["apogee_altitude"]
    assert apo.n == 0 and apo.undefined == 12 and apo.upper_bound == math.inf
    assert r.to_dict()["orbit"]["apogee_altitude_km"]["upper_bound_km"] == "inf"
    assert r.orbit.miss.misses == 12


def test_result_columns_json_text_and_plots(base, tmp_path, capsys):
    """The documented contract: to_pandas has the orbit columns with their units, ``spinopt
    montecarlo --json`` an ``orbit`` object with units in its key names and the two-sided
    percentiles (1 -+ p)/2, the text a few lines with units, ``--plot`` a second figure of the
    orbit; plot_orbit draws into the caller's Axes and returns them."""
    from matplotlib.figure import Figure

    from spinopt.cli import main

    data = dict(base, dispersions=DISTURBANCES)
    data["monte_carlo"] = {**base["monte_carlo"], "samples": 40}
    path = tmp_path / "inj.yaml"
    path.write_text(yaml.safe_dump(data))
    png = tmp_path / "mc.png"
    assert main(["montecarlo", str(path), "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)["orbit"]
    assert {"perigee_altitude_km", "apogee_altitude_km", "inclination_deg", "eccentricity", "semi_major_axis_km",
            "raan_deg", "argument_of_perigee_deg", "flight_path_angle_deg", "c3_km2_s2", "tolerance"} <= set(out)
    assert out["perigee_altitude_km"]["lower_percentile"] == pytest.approx(0.135)
    assert out["perigee_altitude_km"]["upper_percentile"] == pytest.approx(99.865)
    assert {"mean_km", "std_km", "lower_km", "upper_km", "lower_bound_km", "upper_bound_km"} <= set(out["perigee_altitude_km"])
    assert png.stat().st_size > 0 and (tmp_path / "mc_orbit.png").stat().st_size > 0
    assert main(["montecarlo", str(path)]) == 0
    text = capsys.readouterr().out
    assert "perigee altitude" in text and " km" in text and "P(miss tolerance)" in text
    r = monte_carlo(spinopt.load_problem(path), sensitivity=False, control_variate=False)
    df = r.to_pandas()
    assert "perigee_altitude" in df and "inclination_deviation" in df
    assert df.attrs["units"]["perigee_altitude"].startswith("m ")
    fig = Figure()
    axes = fig.subplots(1, 2)
    assert r.plot_orbit(ax=axes) is axes and len(axes[0].collections) + len(axes[0].lines) > 0


def test_orbit_sobol_indices_without_disturbances_belong_to_the_thrust(base):
    """Invariant (physics): with every disturbance zero no moment acts and the body keeps its
    ignition attitude whatever its spin, so with the spin and the thrust dispersed the orbit
    depends on the thrust alone: the spin rate's Sobol' indices (first and total order) on the
    Saltelli runs are 0 to rounding (its A_B runs are its A runs, bit for bit but for the step
    count), the thrust's 1 within the estimator's noise at 64 rows, for the perigee and apogee."""
    p = injection_problem(base, {"spin_rate": {"distribution": "normal", "std": "2 %"},
                                 "thrust": {"distribution": "normal", "std": "1 %"}}, {"samples": 8})
    r = monte_carlo(p.with_disturbances(Disturbances()), sensitivity_rows=64, control_variate=False)
    orbit = r.sensitivity.orbit
    assert set(orbit) == {"perigee_altitude", "apogee_altitude", "inclination"}
    for q in ("perigee_altitude", "apogee_altitude"):
        for order in ("first_order", "total_order"):
            assert orbit[q][order]["spin_rate"] == pytest.approx(0.0, abs=1e-6), (q, order)
            assert orbit[q][order]["thrust"] == pytest.approx(1.0, abs=0.1), (q, order)
    detail = r.to_dict()["sensitivity_detail"]["orbit"]
    assert detail["apogee_altitude"]["total_order"]["spin_rate"] == pytest.approx(0.0, abs=1e-6)


def test_orbit_columns_equal_orbital_elements_state_by_state():
    """Independent path: the columns over whole arrays against ``orbital_elements`` and
    ``deviation_from`` one state at a time (None as NaN), on an inclined ellipse, a circular and an
    equatorial orbit (their undefined angles), a retrograde one, an escape (no apogee), and states
    orbital_elements refuses (rectilinear, not finite): NaN."""
    from spinopt.models.orbit import orbital_elements
    from spinopt.montecarlo.orbit import orbit_columns

    mu, r0 = 3.986004418e14, 7.078e6
    vc = math.sqrt(mu / r0)
    states = np.array([
        [r0, 0, 0, 0, 1.05 * vc * math.cos(0.5), 1.05 * vc * math.sin(0.5)],   # inclined ellipse
        [r0, 0, 0, 0, vc * math.cos(0.3), vc * math.sin(0.3)],                 # circular
        [0, r0, 0, -1.1 * vc, 0, 0],                                           # equatorial
        [r0, 0, 1e5, 50.0, -1.02 * vc * math.cos(0.2), 1.02 * vc * math.sin(0.2)],  # retrograde
        [r0, 1e4, 0, 300.0, 1.5 * vc, 2e3],                                    # escape
        [r0, 0, 0, 7e3, 0, 0],                                                 # rectilinear
        [np.nan, 0, 0, 0, vc, 0],                                              # not finite
    ])
    refs = np.repeat(states[:1] * [1, 1, 1, 0.999, 0.999, 0.999], len(states), axis=0)
    cols = orbit_columns(states, refs, "earth")
    base = orbital_elements(refs[0, :3], refs[0, 3:], "earth")
    for k, x in enumerate(states[:5]):
        e = orbital_elements(x[:3], x[3:], "earth")
        d = e.deviation_from(base)
        for name in QUANTITIES:
            for got, want in ((cols[name][k], getattr(e, name)), (cols[name + DEVIATION][k], getattr(d, name))):
                if want is None:
                    assert np.isnan(got), (k, name)
                else:
                    assert got == pytest.approx(want, rel=1e-13, abs=1e-12 * max(1.0, abs(getattr(base, name) or 1.0))), (k, name)
    assert np.isnan(cols["apogee_altitude"][4]) and cols["c3"][4] > 0
    assert np.isnan(cols["raan"][2]) and np.isnan(cols["argument_of_perigee"][1])
    for k in (5, 6):
        assert all(np.isnan(cols[c][k]) for c in cols), k
