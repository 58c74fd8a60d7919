"""The screened 6-DOF tail (spinopt.montecarlo.screen, docs/montecarlo.md).

Oracles: an independent method, the brute-force run (the 6-DOF on every sample, ``screen="off"``):
the screened run's percentile, its upper and lower bounds, the exceedance count, the minimum and
the maximum are the brute force's bit for bit, on several seeds, a case with the vehicle dispersed
and one near the surrogate's validity limit, and every sample the screen ran is the brute force's
bit for bit; a mutant margin rule is caught by the audit; the resume contract (a run stopped and
resumed, or that lost a batch of its 6-DOF phase, ends at the uninterrupted answer bit for bit).
"""

import math

import numpy as np
import pytest
import yaml

from builders import SCOUT_YAML
from spinopt.montecarlo import monte_carlo, screen
from spinopt.montecarlo.cost import check_run_size
from spinopt.problem import problem_from_dict
from spinopt.status import Status

DISTURBANCES = {"thrust_misalignment": {"distribution": "rayleigh", "scale": "0.05 deg"},
                "thrust_offset": {"distribution": "uniform", "low": "0 mm", "high": "1 mm"},
                "initial_pitch_rate": {"distribution": "rayleigh", "scale": "0.3 deg/s"},
                "spin_rate": {"distribution": "normal", "std": "2 %"}}
VEHICLE = {"thrust": {"distribution": "normal", "std": "1 %"},
           "burn_time": {"distribution": "normal", "std": "0.5 %"},
           "mass": {"distribution": "normal", "std": "0.3 %"},
           "transverse_inertia": {"distribution": "normal", "std": "1 %"}}
DESIGN = {"find": "min_spin_rate", "pointing_tolerance": "0.5 deg"}  # the exceedance's tolerance
FAST = dict(sensitivity=False)


def stage(dispersions, **extra):
    return problem_from_dict(dict(yaml.safe_load(SCOUT_YAML), dispersions=dispersions, design=DESIGN, **extra),
                             "screen.yaml")


def brute_and_screened(problem, **kw):
    brute = monte_carlo(problem, screen="off", control_variate=False, **FAST, **kw)
    screened = monte_carlo(problem, screen="on", **FAST, **kw)
    return brute, screened


def assert_same_tail(screened, brute):
    """The order statistics and the exceedance count are the brute force's, bit for bit, and each
    sample the 6-DOF ran is the brute force's sample."""
    a, b = screened.statistics, brute.statistics
    for k in ("percentile_estimate", "percentile_upper_bound", "min", "max"):
        assert getattr(a, k) == getattr(b, k), k
    assert a.bound.lower == b.bound.lower
    assert a.exceedance.exceedances == b.exceedance.exceedances
    assert a.exceedance.interval == b.exceedance.interval
    ran = screened.columns["sigma_source"] > 0
    assert 0 < np.count_nonzero(ran) < len(ran)
    for k in ("sigma", "gamma", "lambda", "speed", "steps", "integration_error", "status", "linear_sigma"):
        np.testing.assert_array_equal(screened.columns[k][ran], brute.columns[k][ran], err_msg=k)
    # the mean by control variate is within a few of its standard errors of the brute force's
    assert abs(a.mean - b.mean) < 5 * a.mean_std_error
    assert a.median_interval[0] <= b.median <= a.median_interval[1]


@pytest.mark.parametrize("seed", [1, 2])
def test_screened_tail_is_the_brute_force_tail(seed):
    """Independent method: the brute-force 6-DOF run on the same samples (module notes), the
    disturbances dispersed; the screen runs the 6-DOF on a fraction of them."""
    brute, screened = brute_and_screened(stage(DISTURBANCES), samples=4000, seed=seed)
    assert screened.status is Status.OK and screened.info.screen == "on"
    assert_same_tail(screened, brute)
    assert screened.info.sixdof_samples < 0.6 * 4000
    assert screened.info.audit_samples == 1000


def test_screened_tail_with_the_vehicle_dispersed():
    """Independent method, as above, with the vehicle dispersed: the surrogate carries the scales
    by its scale laws, within a few per cent of the 6-DOF."""
    brute, screened = brute_and_screened(stage(dict(DISTURBANCES, **VEHICLE)), samples=4000, seed=3)
    assert_same_tail(screened, brute)
    assert screened.info.surrogate_error_max < 0.05


def test_screened_tail_near_the_validity_limit():
    """Independent method, as above, where the surrogate is near its validity limit: larger
    misalignments put samples in tiers minor to invalid; those outside it run on the 6-DOF."""
    big = dict(DISTURBANCES, thrust_misalignment={"distribution": "rayleigh", "scale": "0.06 deg"},
               initial_pitch_rate={"distribution": "rayleigh", "scale": "1 deg/s"})
    p = stage(big)
    brute, screened = brute_and_screened(p, samples=3000, seed=4)
    tiers = screened.columns["validity_tier"]
    assert np.any(tiers >= 2) and np.count_nonzero(tiers == 1) > 1000
    assert screened.info.screen == "on" and screened.info.validity_samples == np.count_nonzero(tiers >= 2)
    outside = (tiers >= 2) & (screened.columns["status"] == 0)
    assert np.all(screened.columns["sigma_source"][outside] > 0)  # every one ran
    assert_same_tail(screened, brute)


def test_a_mutant_margin_rule_is_caught_by_the_audit(monkeypatch):
    """Mutation: a margin rule giving a quarter of the stated margin is caught by the audit's check
    (the samples seen outside it are counted and the margin restored), so the tail stays the brute
    force's; without the check (the rule's margin used as it is) the tail is wrong."""
    p = stage(dict(DISTURBANCES, **VEHICLE))
    brute = monte_carlo(p, samples=4000, seed=5, screen="off", control_variate=False, **FAST)
    honest = screen.margin_rule
    monkeypatch.setattr(screen, "margin_rule", lambda e: 0.25 * honest(e))
    caught = monte_carlo(p, samples=4000, seed=5, screen="on", **FAST)
    assert caught.info.screen_violations > 0
    assert any("outside the margin" in w for w in caught.warnings)
    assert_same_tail(caught, brute)
    # the same mutant with the check switched off: the screen passes over samples whose 6-DOF
    # sigma lies outside their intervals, so its premise, and with it the exactness, is gone
    monkeypatch.setattr(screen, "margin_rule", lambda e: 0.5 * float(np.max(e)))
    monkeypatch.setattr(screen, "SAFETY_FACTOR", 0.0)
    wrong = monte_carlo(p, samples=4000, seed=5, screen="on", **FAST)
    assert wrong.info.screen_violations == 0
    passed = wrong.columns["sigma_source"] == 0
    mu = np.array([wrong.info.screen_margin[str(t)] for t in wrong.columns["validity_tier"][passed]])
    floor = wrong.info.screen_floor
    sl, s6 = wrong.columns["linear_sigma"][passed], brute.columns["sigma"][passed]
    assert np.count_nonzero(np.abs(s6 - sl) > mu * np.maximum(sl, floor)) > 0


def test_a_stopped_screened_run_resumes_to_the_same_answer(tmp_path):
    """The resume contract: a screened run stopped after one 6-DOF batch (max_chunks) is partial;
    resumed, it reads back what it wrote, runs the rest and ends at the uninterrupted answer bit
    for bit."""
    pytest.importorskip("pyarrow")
    p = stage(DISTURBANCES)
    kw = dict(samples=3000, seed=6, chunk_size=500, **FAST)
    whole = monte_carlo(p, **kw)
    out = tmp_path / "run"
    first = monte_carlo(p, out_dir=out, max_chunks=1, **kw)
    assert first.status is Status.PARTIAL and first.statistics is None
    resumed = monte_carlo(p, out_dir=out, resume=True, **kw)
    assert resumed.status is Status.OK and resumed.info.chunks_resumed == 1
    for k, v in whole.columns.items():
        np.testing.assert_array_equal(resumed.columns[k], v, err_msg=k)
    for k in ("mean", "std", "median", "percentile_estimate", "percentile_upper_bound"):
        assert getattr(resumed.statistics, k) == getattr(whole.statistics, k)
    again = monte_carlo(p, out_dir=out, resume=True, **kw)  # everything on disk: no 6-DOF run
    assert again.info.chunks == 0 and again.statistics.percentile_upper_bound == whole.statistics.percentile_upper_bound


def test_lost_6dof_work_is_partial_and_resumes(tmp_path, monkeypatch):
    """Lost work (a batch of the 6-DOF phase the cluster loses, as ``distributed`` reports it) is
    never recorded: the run is partial, and a resume computes exactly what is missing and ends at
    the uninterrupted answer (the resume contract)."""
    pytest.importorskip("pyarrow")
    from spinopt.montecarlo import tasks

    p = stage(DISTURBANCES)
    kw = dict(samples=3000, seed=7, chunk_size=400, **FAST)
    whole = monte_carlo(p, **kw)
    real = tasks.Scheduler.run
    calls = {"n": 0}

    def losing(self, evaluator, todo, record):
        calls["n"] += 1
        if calls["n"] == 2:  # the second call's last batch is lost by the "cluster"
            out = real(self, evaluator, todo[:-1], record)
            return tasks.ClusterRun({todo[-1]: "CancelledError: cancelled (lost)"}, out.seconds)
        return real(self, evaluator, todo, record)

    monkeypatch.setattr(tasks.Scheduler, "run", losing)
    out = tmp_path / "run"
    lost = monte_carlo(p, out_dir=out, **kw)
    assert lost.status is Status.PARTIAL and lost.lost > 0 and lost.statistics is None
    assert "resume" in lost.message
    monkeypatch.setattr(tasks.Scheduler, "run", real)
    resumed = monte_carlo(p, out_dir=out, resume=True, **kw)
    assert resumed.status is Status.OK
    np.testing.assert_array_equal(resumed.columns["sigma"], whole.columns["sigma"])
    assert resumed.statistics.percentile_upper_bound == whole.statistics.percentile_upper_bound


def test_rejected_samples_exclude_or_exceed():
    """Exact: with rejected: exceed the rejected samples count as exceeding every sample, so the
    exceedance count grows by exactly their number, and the percentile cannot fall; the warning
    names both shares when they pass a tenth of the tail probability."""
    disp = dict(DISTURBANCES, principal_axis_misalignment={"distribution": "normal", "mean": "3 deg",
                                                           "std": "0.6 deg"})
    p = stage(disp)
    kw = dict(samples=2000, seed=8, model="linear", **FAST)
    exclude = monte_carlo(p, **kw)
    exceed = monte_carlo(p, rejected="exceed", **kw)
    rejected = exclude.n_rejected
    assert rejected > 0.1 * 0.0027 * 2000
    assert exceed.statistics.exceedance.exceedances == exclude.statistics.exceedance.exceedances + rejected
    assert exceed.statistics.percentile_estimate >= exclude.statistics.percentile_estimate
    for r in (exclude, exceed):
        (w,) = [w for w in r.warnings if "more than a tenth of the tail probability" in w]
        assert f"{100 * rejected / 2000:.3g} %" in w and "0.27 %" in w


def test_a_1e7_sample_screened_run_fits_and_its_estimate():
    """Exact arithmetic of the stated bound (cost.py): 1e7 screened 6-DOF samples are allowed where
    they fit (about 3.6 GB) and are estimated at about a minute on two threads, a tenth of the
    6-DOF on every sample."""
    names = {k: (None, k) for k in ("samples", "chunk_size", "threads", "workers", "sensitivity_rows")}
    common = dict(model="sixdof", samples=10_000_000, chunk_size=2000, threads=2, workers=None,
                  local_cluster=False, sensitivity_runs=0, linear_samples=0, names=names)
    from spinopt.montecarlo import cost

    if cost.memory_bound() < 10_000_000 * (cost.BYTES_PER_SAMPLE + cost.SCREEN_BYTES_PER_SAMPLE) + 1e9:
        pytest.skip("this machine has too little memory for 1e7 samples")
    screened = check_run_size(screened=True, **common)
    brute = check_run_size(**common)
    assert screened < 0.2 * brute and 20 < screened < 120


def test_needed_ranks_are_the_statistics_order_statistics():
    """Exact: the ranks are those numpy.percentile interpolates between, the Wilks bounds' and the
    ends, for 10,000 samples at 99.73 % / 90 %."""
    from spinopt.montecarlo.statistics import bound_order_statistic

    ranks = screen.needed_ranks(10_000, 10_000, 0.9973, 0.9)
    h = 9999 * 0.9973
    assert {math.floor(h), math.floor(h) + 1, 0, 9999} <= set(ranks)
    assert bound_order_statistic(10_000, 0.9973, 0.9).k - 1 in ranks
    assert bound_order_statistic(10_000, 0.9973, 0.9, "lower").k - 1 in ranks
