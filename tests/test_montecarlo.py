"""Monte Carlo dispersion (spinopt.montecarlo): sampling, the batched burn, statistics, storage.

Oracles, by test: exact identities of the linear model (E[sigma^2] = sum |G_i|^2 x_i^2 with
uniform azimuths; a single disturbance's sigma does not depend on its azimuth); Wilks' closed
form; an independent method (the 6-DOF against the linear surrogate on the same samples, the
batched burn against ``spinopt.simulate`` one sample at a time, the scaled block against a scaled
``Vehicle``, scipy.stats' moments, the vehicle module's exact inertia check, numpy's own Philox
stream); invariants (any chunking, threads, resume; rejected and failed samples recorded).
"""

import json
import math

import numpy as np
import pytest
import yaml
from matplotlib.figure import Figure

from spinopt.backend import Backend
import spinopt
from builders import SCOUT_YAML
from spinopt._compat import trapezoid
from spinopt.cli import main
from spinopt.errors import SpinoptError
from spinopt.models import linear
from spinopt.models.reference import angle_between
from spinopt.montecarlo import analysis, monte_carlo
from spinopt.models.surrogate import GainTable
from spinopt.montecarlo.engine import ChunkEvaluator, SixDofEngine, evaluate_sixdof
from spinopt.montecarlo.sampling import (BLOCK0_COLUMNS, COLUMNS, LATER_DISTURBANCES, Sampler, philox_key, screen,
                                         uniforms)
from spinopt.problem import problem_from_dict
from spinopt.vehicle import DISTURBANCE_NAMES, Disturbance, Disturbances, inertia_is_physical, scaled_vehicle

DEG = math.pi / 180
RPM = 2 * math.pi / 60

STAGE = yaml.safe_load(SCOUT_YAML)
DISTURBANCES = {
    "thrust_misalignment": {"distribution": "rayleigh", "scale": "0.04 deg"},
    "thrust_offset": {"distribution": "uniform", "low": "0 mm", "high": "0.5 mm"},
    "principal_axis_misalignment": {"distribution": "normal", "mean": "0.02 deg", "std": "0.01 deg",
                                    "truncate": ["0 deg", "0.08 deg"]},
    "initial_pitch_rate": {"distribution": "rayleigh", "scale": "0.2 deg/s"},
    "spin_rate": {"distribution": "normal", "std": "2 %"},
}
VEHICLE = {
    "thrust": {"distribution": "normal", "std": "1 %"},
    "mass": {"distribution": "normal", "std": "0.5 %"},
    "transverse_inertia": {"distribution": "uniform", "low": "-2 %", "high": "2 %"},
    "burn_time": {"distribution": "normal", "std": "0.5 %"},
    "initial_speed": {"distribution": "normal", "std": "1 %"},
}
# The linear model's error against the 6-DOF grows with the body tilt; with every disturbance
# dispersed at once it reached 0.4 % below 2 deg of peak tilt, 0.63 % below 3 deg and 1.0 % at
# 3.4-3.7 deg (measured on this test's 400 samples): below SMALL_TILT it must be within 1 %.
LINEAR_AGREEMENT = 0.01
SMALL_TILT = 3.0 * DEG
# The batch buckets step counts up (at most 1/16 more) where simulate uses steps_for exactly:
# the 6-DOF at its default resolution is within 1e-5 of CVODES, so two step counts agree to 1e-4.
STEP_COUNT_RTOL = 1e-4


def stage(dispersions, **extra):
    data = dict(STAGE, dispersions=dispersions, **extra)
    return problem_from_dict(data, "test.yaml")


@pytest.fixture(scope="module")
def dispersed():
    """Every misalignment and the spin dispersed (the nominal vehicle)."""
    return stage(DISTURBANCES)


@pytest.fixture(scope="module")
def full():
    """Misalignments, spin and the vehicle dispersed."""
    return stage({**DISTURBANCES, **VEHICLE})


# ------------------------------------------------------------------------------------------
# Sampling


def test_each_sample_draws_the_same_uniforms_in_any_chunking():
    """Invariant: sample i's uniforms are the same drawn alone, in chunks of 1, 7 or 1000, or in
    one block; oracle: one plain numpy Philox stream from counter 0 (16 doubles a sample)."""
    whole = uniforms(5, 0, 2000)
    for size in (1, 7, 1000):
        parts = np.vstack([uniforms(5, a, min(a + size, 2000)) for a in range(0, 2000, size)])
        np.testing.assert_array_equal(parts, whole)
    base = len(BLOCK0_COLUMNS)  # the scheme's first 16 columns: one stream, 16 doubles a sample
    stream = np.random.Generator(np.random.Philox(key=philox_key(5))).random(2000 * base)
    np.testing.assert_array_equal(np.maximum(stream.reshape(2000, base), 2.0**-54), whole[:, :base])
    for block, name in enumerate(LATER_DISTURBANCES, start=1):
        # a later disturbance: its own stream keyed by (seed, block), 4 doubles a sample, the first two
        key = np.random.SeedSequence([5, block]).generate_state(2, np.uint64)
        own = np.random.Generator(np.random.Philox(key=key)).random(2000 * 4).reshape(2000, 4)[:, :2]
        cols = [COLUMNS.index(name), COLUMNS.index(name + "_azimuth")]
        np.testing.assert_array_equal(np.maximum(own, 2.0**-54), whole[:, cols])
    assert not np.array_equal(uniforms(6, 0, 10), whole[:10])


def test_monte_carlo_is_the_same_in_any_chunking_and_threads(full):
    """Invariant: the samples, and so every statistic, do not depend on the chunk size (1, 7,
    1000) or on the CasADi threads (1, 2)."""
    runs = [monte_carlo(full, samples=100, seed=3, chunk_size=cs, threads=th, sensitivity=False,
                        control_variate=False) for cs, th in ((1000, 2), (7, 1), (1, 2), (1000, 1))]
    ref = runs[0]
    assert ref.success and ref.n_ok == 100
    for r in runs[1:]:
        for k, v in ref.columns.items():
            np.testing.assert_array_equal(r.columns[k], v, err_msg=k)
        assert r.statistics.percentile_upper_bound == ref.statistics.percentile_upper_bound
        assert r.statistics.mean == ref.statistics.mean


def test_compiled_and_virtual_machine_give_the_same_samples_bit_for_bit(full):
    """Invariant (reproducer: a resume at the dependency floors whose first chunks ran in the
    virtual machine, while another process was compiling the shared cache's lanes, and the rest
    compiled, differed from the uninterrupted run in the last bit): the compiled block and lanes
    (built with -ffp-contract=off) round as CasADi's virtual machine does, so every column of
    every sample is the same either way."""
    common = dict(samples=120, seed=5, chunk_size=40, sensitivity=False, control_variate=False, screen="off")
    vm = monte_carlo(full, backend=Backend(compile="vm"), **common)
    native = monte_carlo(full, backend=Backend(compile="compile"), **common)
    if native.info.native != "compiled":
        pytest.skip(f"no compiled 6-DOF here: {native.info.native}")
    assert vm.info.native.startswith("virtual machine")
    for k, v in vm.columns.items():
        np.testing.assert_array_equal(native.columns[k], v, err_msg=k)


def test_a_sample_s_angles_do_not_depend_on_its_place_in_the_array():
    """Invariant (reproducer: at the NumPy 1.25 floor, arctan2 and hypot rounded the tail of an
    array differently from its body, so a screened subset's gamma and lambda differed from the
    brute force's chunk in the last bit): the angles of any subset of burnout velocities equal the
    full array's rows bit for bit."""
    from spinopt.montecarlo.engine import burnout_angles

    rng = np.random.default_rng(2)
    for n in (1096, 4000, 37):
        xf = rng.normal(size=(n, 13))  # a burnout state, velocity in columns 3 to 5
        xf[:, 3] = 8000.0 + rng.normal(size=n)
        xf[:, 4:6] *= 50.0
        ref = np.tile([8000.0, 0.0, 0.0], (n, 1))
        full = burnout_angles(xf[:, 3:6], ref)
        rows = np.sort(rng.choice(n, n // 3, replace=False))
        part = burnout_angles(xf[rows][:, 3:6], ref[rows])
        for k, values in full.items():
            np.testing.assert_array_equal(part[k], values[rows], err_msg=f"{k}, {n} samples")


def test_resume_after_an_interruption_gives_the_uninterrupted_answer(tmp_path, full):
    """Invariant: a run stopped after 2 of 4 chunks and resumed from its Parquet files gives the
    same samples and statistics as one uninterrupted run (in memory)."""
    common = dict(samples=200, seed=2, chunk_size=50, sensitivity=False, control_variate=False, screen="off")
    stopped = monte_carlo(full, out_dir=tmp_path, max_chunks=2, **common)
    assert not stopped.success and stopped.status == "partial" and "resume" in stopped.message
    assert len(list(tmp_path.glob("chunk_*.parquet"))) == 2
    resumed = monte_carlo(full, out_dir=tmp_path, resume=True, **common)
    whole = monte_carlo(full, **common)
    assert resumed.success and resumed.info.chunks_resumed == 2
    for k, v in whole.columns.items():
        np.testing.assert_array_equal(resumed.columns[k], v, err_msg=k)
    assert resumed.statistics.percentile_upper_bound == whole.statistics.percentile_upper_bound
    manifest = json.loads((tmp_path / "_manifest.json").read_text())
    assert (manifest["seed"], manifest["samples"], manifest["chunk_size"]) == (2, 200, 50)
    assert {"spinopt", "casadi", "numpy", "pyarrow"} <= set(manifest["versions"])
    import pyarrow.parquet as pq

    table = pq.read_table(sorted(tmp_path.glob("chunk_*.parquet"))[1])
    np.testing.assert_array_equal(table.column("sigma").to_numpy(), whole.sigma[50:100])
    with pytest.raises(SpinoptError, match=r"holds a different run \(seed 2 on disk, 9 now\)"):
        monte_carlo(full, out_dir=tmp_path, resume=True, **{**common, "seed": 9})
    with pytest.raises(SpinoptError, match="already holds a Monte Carlo run"):
        monte_carlo(full, out_dir=tmp_path, **common)


# ------------------------------------------------------------------------------------------
# Exact identities of the linear model


def test_mean_square_of_sigma_is_the_sum_of_squared_gains():
    """Exact: with fixed magnitudes and independent uniform azimuths, E[sigma^2] = sum_i |G_i|^2
    x_i^2 (the cross terms average out); the Monte Carlo mean is within 4 standard errors."""
    x = {"thrust_misalignment": 0.1 * DEG, "thrust_offset": 0.5e-3, "initial_pitch_rate": 0.5 * DEG}
    p = stage({n: {"distribution": "fixed", "value": f"{v!r} {u}"} for (n, v), u in
               zip(x.items(), ("rad", "m", "rad/s"))})
    r = monte_carlo(p, samples=200_000, model="linear", chunk_size=100_000)
    G = linear.gains(p.vehicle, [p.spin_rate])[0]
    expected = sum(abs(G[DISTURBANCE_NAMES.index(n)]) ** 2 * v**2 for n, v in x.items())
    s2 = r.sigma**2
    assert abs(s2.mean() - expected) < 4 * s2.std() / math.sqrt(s2.size)
    assert r.sensitivity.method == "linear_shares"
    for n, v in x.items():
        share = abs(G[DISTURBANCE_NAMES.index(n)]) ** 2 * v**2 / expected
        assert r.sensitivity.shares[n] == pytest.approx(share, rel=1e-9)


def test_one_disturbance_gives_the_same_sigma_at_every_azimuth(dispersed):
    """Exact: an axisymmetric body without gravity is symmetric about its axis, so a single
    disturbance of fixed magnitude gives one sigma whatever its azimuth (linear and 6-DOF)."""
    p = stage({"thrust_misalignment": {"distribution": "fixed", "value": "0.1 deg"}})
    lin = monte_carlo(p, samples=5000, model="linear", sensitivity=False)
    assert np.ptp(lin.sigma) < 1e-12 * lin.sigma.mean()
    six = monte_carlo(p, samples=24, model="sixdof", sensitivity=False, control_variate=False)
    assert np.ptp(six.sigma) < 1e-9 * six.sigma.mean()
    assert np.ptp(six.columns["thrust_misalignment_azimuth"]) > 1.0


def test_wilks_sample_sizes_through_the_plan(capsys, problems_dir):
    """Exact: Wilks' n = ceil(ln(1 - c) / ln q): 230 samples for 99 % / 90 % and 59 for
    95 % / 95 %, the largest sample being the bound (no simulation)."""
    f = str(problems_dir / "scout_monte_carlo.yaml")
    for pct, conf, n in (("99 %", "90 %", 230), ("95 %", "95 %", 59)):
        assert main(["montecarlo", f, "--plan", "--json", "--percentile", pct, "--confidence", conf,
                     "--samples", str(n)]) == 0
        out = json.loads(capsys.readouterr().out)
        q, c = float(pct[:-2]) / 100, float(conf[:-2]) / 100
        assert out["samples_needed"] == n == math.ceil(math.log(1 - c) / math.log(q))
        assert out["bound"]["rank_from_top"] == 1 and out["bound"]["k"] == n


# ------------------------------------------------------------------------------------------
# Independent methods


def test_sixdof_agrees_with_the_linear_surrogate_sample_by_sample(dispersed):
    """Independent method: the 6-DOF against the linear surrogate on the same samples, within 1 %
    wherever the bound on the peak body tilt is under 3 deg."""
    r = monte_carlo(dispersed, samples=400, seed=4, sensitivity=False, control_variate=False)
    c = r.columns
    small = (c["status"] == 0) & (c["peak_body_tilt_bound"] < SMALL_TILT)
    assert small.sum() > 100
    rel = np.abs(c["linear_sigma"][small] / c["sigma"][small] - 1)
    assert rel.max() < LINEAR_AGREEMENT


def test_statistics_match_a_loop_of_simulate(dispersed):
    """Independent method: each sample run alone through ``spinopt.simulate`` (one recorded
    burn at its own step count), then numpy's mean, median and percentile of those sigmas, and
    their largest, which bounds the 95th percentile at 95 % confidence from 59 samples (Wilks)."""
    r = monte_carlo(dispersed, samples=59, seed=8, probability=0.95, confidence=0.95,
                    sensitivity=False, control_variate=False)
    sigma = []
    for i in range(59):
        d = Disturbances(**{n: Disturbance(float(r[n][i]), float(r[f"{n}_azimuth"][i]))
                            for n in DISTURBANCE_NAMES})
        sigma.append(spinopt.simulate(dispersed.with_disturbances(d), float(r["spin_rate"][i])).sigma_final)
    sigma = np.array(sigma)
    np.testing.assert_allclose(r.sigma, sigma, rtol=STEP_COUNT_RTOL)
    s = r.statistics
    assert s.mean == pytest.approx(np.mean(sigma), rel=STEP_COUNT_RTOL)
    assert s.median == pytest.approx(np.median(sigma), rel=STEP_COUNT_RTOL)
    assert s.percentile_estimate == pytest.approx(np.percentile(sigma, 95.0), rel=STEP_COUNT_RTOL)
    assert s.percentile_upper_bound == pytest.approx(np.sort(sigma)[-1], rel=STEP_COUNT_RTOL)


def test_vehicle_dispersions_match_simulate_on_the_scaled_vehicle(full):
    """Independent method: samples with vehicle scales against ``spinopt.simulate`` on a
    ``Vehicle`` rebuilt with the scaled profiles (CasADi's virtual machine, one vehicle each);
    with gravity, sigma from its burnout velocity and the undisturbed one, formed here."""
    g = (0.0, 0.0, -9.81)
    for problem in (full, stage({**DISTURBANCES, **VEHICLE}, gravity=["0 m/s^2", "0 m/s^2", "-9.81 m/s^2"])):
        r = monte_carlo(problem, samples=6, seed=1, sensitivity=False, control_variate=False)
        for i in range(6):
            scales = [r[f"{n}_scale"][i] for n in ("thrust", "mass", "roll_inertia", "transverse_inertia",
                                                     "nozzle_distance", "burn_time", "initial_speed")]
            v = scaled_vehicle(problem.vehicle, scales)
            d = Disturbances(**{n: Disturbance(float(r[n][i]), float(r[f"{n}_azimuth"][i]))
                                for n in DISTURBANCE_NAMES})
            traj = spinopt.simulate(
                type(problem)(**{**problem.__dict__, "vehicle": v, "disturbances": d}),
                float(r["spin_rate"][i]), backend=Backend(compile="vm"))
            vel = traj.outputs["velocity"][:, -1]
            dv = trapezoid(v.thrust.sample(traj.time) / v.mass.sample(traj.time), traj.time)
            vu = np.array([v.initial_speed + dv, 0.0, 0.0]) + np.array(problem.gravity) * v.burn_time
            sigma = float(angle_between(vel[:, None], vu[:, None])[0])
            assert r.sigma[i] == pytest.approx(sigma, rel=STEP_COUNT_RTOL)
    assert any(g)


def test_scaled_block_matches_a_scaled_vehicle_exactly(full):
    """Independent method: the batch with run-time scales against the 6-DOF of a ``Vehicle``
    rebuilt with scaled profiles (models.sixdof, virtual machine), at the same step count; and the
    vectorised step rule against ``models.sixdof.steps_for_burn`` of each scaled vehicle."""
    import casadi as ca

    from spinopt.models.sixdof import _bucket, initial_state, sixdof_model, steps_for_burn

    engine = SixDofEngine.from_problem(full)
    inputs = Sampler(full, 11).draw(0, 64)
    params, scales = inputs.params(full.spin_rate), inputs.scales
    xf, steps = evaluate_sixdof(engine, params, scales)[:2]
    for i in range(64):
        v = scaled_vehicle(full.vehicle, scales[i])
        assert steps[i] == _bucket(int(steps_for_burn(v, params[i], method=engine.method)[0]))
    for i in (0, 17, 40):
        v = scaled_vehicle(full.vehicle, scales[i])
        ref = np.array(sixdof_model(v, (0.0, 0.0, 0.0), Backend(compile="vm"), engine.method).burn(int(steps[i]))(
            initial_state(v, ca.DM(params[i])), ca.DM(params[i]))[0]).ravel()
        np.testing.assert_allclose(xf[i], ref, rtol=1e-9, atol=1e-9)


def test_interpolated_gains_match_direct_gains(dispersed):
    """Independent method: the spline gains of a dispersed spin against ``linear.gains`` at each
    spin (1e-5 of the largest gain, the accuracy GAIN_POINTS_PER_PERIOD is chosen for)."""
    lo, hi = 100 * RPM, 140 * RPM
    lin = GainTable.build(dispersed.vehicle, dispersed.gravity, lo, hi)
    spins = np.random.default_rng(0).uniform(lo, hi, 12)
    direct = np.array([linear.gains(dispersed.vehicle, [p])[0] for p in spins])
    scale = np.abs(direct).max(axis=0)
    # the drift's response nearly cancels (a moment ramping up from zero, 1e-3 of the offset's):
    # its spline error is measured on the offset's scale, per metre of either
    scale[DISTURBANCE_NAMES.index("thrust_offset_drift")] = scale[DISTURBANCE_NAMES.index("thrust_offset")]
    err = np.abs(lin.gains(spins) - direct) / scale
    assert err.max() < 1e-5


def test_moments_of_the_exact_shares_match_scipy():
    """Independent method: E[x^2] of each magnitude distribution from scipy.stats, the shares
    |G_i|^2 E[x_i^2] / sum from direct gains."""
    from scipy import stats

    p = stage({"thrust_misalignment": {"distribution": "rayleigh", "scale": "0.05 deg"},
               "principal_axis_misalignment": {"distribution": "normal", "mean": "0.03 deg",
                                               "std": "0.01 deg", "truncate": ["0 deg", "0.1 deg"]},
               "initial_pitch_rate": {"distribution": "uniform", "low": "0 deg/s", "high": "1 deg/s"}})
    r = monte_carlo(p, samples=1000, model="linear")
    G = np.abs(linear.gains(p.vehicle, [p.spin_rate])[0])
    m2 = {"thrust_misalignment": stats.rayleigh(scale=0.05 * DEG).moment(2),
          "principal_axis_misalignment": stats.truncnorm(-3, 7, 0.03 * DEG, 0.01 * DEG).moment(2),
          "initial_pitch_rate": stats.uniform(0, DEG).moment(2)}
    c = {n: G[DISTURBANCE_NAMES.index(n)] ** 2 * m for n, m in m2.items()}
    for n in c:
        assert r.sensitivity.shares[n] == pytest.approx(c[n] / sum(c.values()), rel=1e-8)


def test_sobol_indices_of_azimuth_only_dependence():
    """Exact: with two fixed magnitudes and uniform azimuths, sigma = |G_1 x_1 e^{i phi_1} + G_2
    x_2 e^{i phi_2}| depends on phi_1 - phi_2 only, so each group explains nothing alone (first
    order 0) and everything with its interactions (total order 1)."""
    p = stage({"thrust_misalignment": {"distribution": "fixed", "value": "0.1 deg"},
               "initial_pitch_rate": {"distribution": "fixed", "value": "0.5 deg/s"}})
    ev = ChunkEvaluator(p, 0, "linear", p.spin_rate)
    s = analysis.sobol(p, ev, 4096, seed=1)
    for n in ("thrust_misalignment", "initial_pitch_rate"):
        assert abs(s.first_order[n]) < 0.02
        assert s.total_order[n] == pytest.approx(1.0, abs=0.02)
    assert s.runs == 4096 * 4


def test_control_variate_reduces_the_error_of_the_mean(dispersed):
    """Invariant of the method: the linear sigma, correlated with the 6-DOF's, gives a smaller
    standard error than the plain mean, and an estimate within 4 standard errors of it."""
    r = monte_carlo(dispersed, samples=300, seed=5, sensitivity=False, screen="off")
    c = r.surrogate
    assert c.control_variate_std_error < 0.2 * c.plain_std_error
    assert abs(c.control_variate_mean - r.statistics.mean) < 4 * c.plain_std_error
    assert c.linear_samples == 100_000 and 0 < c.tail_recall <= 1


# ------------------------------------------------------------------------------------------
# Rejected and failed samples


def test_unphysical_samples_are_rejected_and_reported():
    """Oracle: the vehicle module's exact inertia check (``inertia_is_physical``): samples whose
    principal-axis misalignment exceeds the Scout-like stage's 4.65 deg are rejected, counted
    with their reason and left out of the statistics."""
    p = stage({"principal_axis_misalignment": {"distribution": "uniform", "low": "0 deg", "high": "6 deg"}})
    r = monte_carlo(p, samples=3000, model="linear", sensitivity=False)
    eps = r["principal_axis_misalignment"]
    physical = inertia_is_physical(p.vehicle, eps)
    np.testing.assert_array_equal(r["status"] == 1, ~physical)
    assert r.n_rejected == int((~physical).sum()) > 0
    assert r.statistics.n == 3000 - r.n_rejected
    assert np.all(np.isnan(r.sigma[~physical]))
    assert r.reasons == {"an impossible inertia tensor with the sample's principal-axis misalignment": r.n_rejected}
    assert any("rejected" in w for w in r.warnings)


def test_screen_of_scaled_inertias_matches_each_scaled_vehicle(spherical):
    """Oracle: ``inertia_is_physical`` and the I_x <= 2 I rule on each sample's scaled vehicle."""
    from spinopt.montecarlo.sampling import Inputs

    rng = np.random.default_rng(0)
    n = 300
    scales = np.ones((n, 7))
    scales[:, 2], scales[:, 3] = rng.uniform(0.5, 1.5, n), rng.uniform(0.5, 1.5, n)
    mags = np.zeros((n, 4))
    mags[:, 2] = rng.uniform(0.0, 0.17, n)
    reason = screen(spherical.vehicle, Inputs(np.arange(n), mags, np.zeros((n, 4)), np.ones(n), scales))
    grid = np.array([0.0, 15.0, 30.0])
    for i in range(n):
        v = scaled_vehicle(spherical.vehicle, scales[i])
        triangle = np.all(v.roll_inertia.sample(grid) <= 2 * v.transverse_inertia.sample(grid))
        ok = triangle and inertia_is_physical(v, mags[i, 2])
        assert (reason[i] == 0) == ok


def test_failed_samples_are_recorded_and_do_not_stop_the_run(dispersed, monkeypatch):
    """Invariant of the contract: a burn that returns non-finite values, and one that raises, are
    failed samples with their reason; the run completes and counts them as worst in the tail."""
    from spinopt.montecarlo import engine

    real = engine.evaluate_sixdof

    def flaky(eng, params, scales, threads=None):
        if len(params) > 1:
            raise RuntimeError("batch broke")
        xf, steps, error, sigma, reference = real(eng, params, scales, threads=threads)
        spin = params[0, 0]
        if spin > dispersed.spin_rate * 1.02:
            raise RuntimeError("this sample broke")
        if spin < dispersed.spin_rate * 0.98:
            xf[:] = np.nan
        return xf, steps, error, sigma, reference

    monkeypatch.setattr(engine, "evaluate_sixdof", flaky)
    r = monte_carlo(dispersed, samples=40, seed=1, probability=0.9, sensitivity=False,
                    control_variate=False)
    high = r["spin_rate"] > dispersed.spin_rate * 1.02
    low = r["spin_rate"] < dispersed.spin_rate * 0.98
    assert r.success and r.n_failed == int(high.sum() + low.sum()) > 0
    np.testing.assert_array_equal(r["reason"][high], 7)
    np.testing.assert_array_equal(r["reason"][low], 6)
    assert r.statistics.n_failed == r.n_failed and r.statistics.percentile_upper_bound == math.inf
    assert any("this sample broke" in w for w in r.warnings)


# ------------------------------------------------------------------------------------------
# Interfaces


def test_result_interfaces_and_command_line(tmp_path, capsys, problems_dir):
    """Oracle: the documented contract of the result and of ``spinopt montecarlo --json`` (strict
    JSON with the listed keys), the table, the plot and the Parquet output."""
    p = problems_dir / "scout_monte_carlo.yaml"
    out = tmp_path / "run"
    png = tmp_path / "mc.png"
    assert main(["montecarlo", str(p), "--samples", "300", "--model", "linear", "--json",
                 "--out", str(out), "--plot", str(png)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"samples", "seed", "model", "sigma_deg", "percentile", "confidence", "exceedance",
            "sensitivity", "failed", "rejected", "warnings"} <= set(data)
    assert set(data["sigma_deg"]) >= {"mean", "std", "median", "percentile", "percentile_upper_bound"}
    assert (data["samples"], data["seed"], data["model"], data["percentile"], data["confidence"]) == (
        300, 1, "linear", 99.73, 90.0)
    assert data["exceedance"]["tolerance_deg"] == pytest.approx(0.5)
    assert any("vehicle dispersions" in w for w in data["warnings"])
    assert png.stat().st_size > 0 and (out / "_manifest.json").exists()
    assert main(["montecarlo", str(p), "--samples", "300", "--model", "linear"]) == 0
    table = capsys.readouterr().out
    assert "99.73th percentile" in table and "samples needed" in table
    r = monte_carlo(spinopt.load_problem(p), samples=300, model="linear")
    axes = r.plot()  # the Axes of a new Figure, in its 2 x 2 layout
    assert axes.shape == (2, 2) and isinstance(axes[0, 0].figure, Figure) and len(axes[0, 0].figure.axes) == 4
    assert repr(r).startswith("MonteCarloResult(linear, ") and "\n" not in repr(r)
    assert spinopt.monte_carlo is monte_carlo


def test_bad_arguments_name_their_flag(capsys, problems_dir):
    """Oracle: the command line's contract: exit 2 and a message naming the flag and the fix."""
    f = str(problems_dir / "scout_monte_carlo.yaml")
    cases = [(["--samples", "0"], "--samples: must be a whole number >= 1"),
             (["--scheduler", "udp://x"], "--scheduler: must be local"),
             (["--percentile", "99.73"], '--percentile: "99.73" needs a %'),
             (["--resume"], "--resume continues a run written with --out")]
    for args, message in cases:
        assert main(["montecarlo", f, *args]) == 2
        assert message in capsys.readouterr().err


def test_the_threads_argument_is_the_backends_threads(full):
    """Invariant: one threads source. monte_carlo(threads=) is read by the backend's rule
    (``backend.with_threads``: given, it wins over Backend.threads), and the run reports the
    threads it used, the same samples bit for bit as the backend's own threads."""
    a = monte_carlo(full, samples=40, seed=4, threads=1, backend=Backend(threads=2), sensitivity=False,
                    control_variate=False)
    b = monte_carlo(full, samples=40, seed=4, backend=Backend(threads=1), sensitivity=False,
                    control_variate=False)
    assert a.info.threads == b.info.threads == 1
    np.testing.assert_array_equal(a.columns["sigma"], b.columns["sigma"])
