"""Probabilistic design (spinopt.design.probabilistic, ``design.combine: probability``).

Oracles: exact reductions (one disturbance of fixed magnitude and uniform azimuth gives the same
sigma on every sample, so every percentile is the worst case: the probabilistic minimum spin is
the worst-case design's, and the budget's common scale is tol / (|G| x w) in closed form); an
independent recomputation (a fresh 6-DOF Monte Carlo at the answer); the design's own robustness
rule (the statistic holds at every scan spin above the answer).
"""

import json
import math
from pathlib import Path
from dataclasses import replace

import numpy as np
import pytest
import yaml

from builders import SCOUT_YAML
from spinopt.backend import Backend
from spinopt.cli import main
from spinopt.design import solve
from spinopt.design import DesignStatistics
from spinopt.design.probabilistic import ACTIVE_RTOL
from spinopt.models import linear
from spinopt.montecarlo import monte_carlo
from spinopt.problem import problem_from_dict
from spinopt.status import Status

DEG = math.pi / 180
RPM = 2 * math.pi / 60
STAGE = yaml.safe_load(SCOUT_YAML)
# IPOPT (worst case) and bisection (probabilistic) refine the same crossing of the same gains.
SAME_CROSSING_RTOL = 1e-6


def problem(dispersions, design, **extra):
    return problem_from_dict(dict(STAGE, dispersions=dispersions, design=design, **extra), "design.yaml")


FIXED = {"thrust_misalignment": {"distribution": "fixed", "value": "0.1 deg"}}


def test_one_fixed_disturbance_gives_the_worst_case_minimum_spin():
    """Exact: a fixed magnitude at a uniform azimuth gives sigma = |G(p)| x on every sample, so
    the percentile's bound is the worst case and the minimum spins agree."""
    p = problem(FIXED, {"find": "min_spin_rate", "pointing_tolerance": "0.5 deg", "combine": "probability",
                        "probability": "99 %"}, monte_carlo={"samples": 300})
    d = solve(p, verify=False)
    assert isinstance(d.statistics, DesignStatistics) and d.success and d.active
    worst = problem_from_dict(dict(STAGE, disturbances={"thrust_misalignment": "0.1 deg"},
                                   design={"find": "min_spin_rate", "pointing_tolerance": "0.5 deg"}),
                              "worst.yaml")
    w = solve(worst, verify=False, backend=Backend(compile="vm"))
    assert d.spin_rate == pytest.approx(w.spin_rate, rel=SAME_CROSSING_RTOL)
    assert d.sigma["surrogate"] == pytest.approx(0.5 * DEG, rel=1e-8)


@pytest.mark.parametrize("weight", [1.0, 2.0])
def test_budget_scale_of_one_fixed_disturbance_is_closed_form(weight):
    """Exact: sigma = |G(p0)| k w x on every sample, so the largest common scale is
    k = tol / (|G(p0)| w x)."""
    p = problem(FIXED, {"find": "budget", "pointing_tolerance": "0.5 deg", "combine": "probability",
                        "probability": "99.73 %", "budget": {"thrust_misalignment": {"weight": weight}}},
                monte_carlo={"samples": 900})
    d = solve(p, verify=False)
    g = abs(linear.gains(p.vehicle, [p.spin_rate])[0][0])
    assert d.success and d.statistics.dispersion_scale == pytest.approx(0.5 * DEG / (g * weight * 0.1 * DEG), rel=1e-8)
    assert d.budget["thrust_misalignment"] == pytest.approx(d.statistics.dispersion_scale * weight * 0.1 * DEG, rel=1e-8)


@pytest.mark.slow  # 10 to 25 s: the design grows its samples to design.precision
def test_verified_minimum_spin_meets_the_tolerance_on_the_6dof():
    """Independent recomputation: a fresh 6-DOF Monte Carlo at the answer, on the same seed and
    samples (the design's last: it grew them from 500 until the bound's margin cost under
    design.precision), gives the bound the design reports, inside [tol (1 - ACTIVE_RTOL), tol];
    and the corrected surrogate statistic holds at every scan spin above the answer (robust to
    the ripple)."""
    disp = {"thrust_misalignment": {"distribution": "rayleigh", "scale": "0.05 deg"},
            "initial_pitch_rate": {"distribution": "rayleigh", "scale": "0.25 deg/s"},
            "thrust": {"distribution": "normal", "std": "1 %"}}
    p = problem(disp, {"find": "min_spin_rate", "pointing_tolerance": "0.5 deg", "combine": "probability",
                       "probability": "99 %", "confidence": "90 %"}, monte_carlo={"samples": 500, "seed": 3})
    d = solve(p)
    tol = 0.5 * DEG
    assert d.success, d.message
    assert tol * (1 - ACTIVE_RTOL) <= d.sigma["sixdof"] <= tol
    fresh = monte_carlo(p, samples=d.statistics.samples, seed=3, probability=0.99, confidence=0.9, spin_rate=d.spin_rate,
                        sensitivity=False, control_variate=False)
    assert fresh.statistics.percentile_upper_bound == d.sigma["sixdof"]
    above = d.statistics.statistic_scan.values > d.spin_rate
    assert np.all(d.statistics.statistic_scan.bound[above] <= tol)
    assert d.statistics.sample_sizes[0] == 500 and d.statistics.samples == d.statistics.sample_sizes[-1] > 500
    assert d.statistics.achieved_margin <= d.statistics.precision == 0.01
    # the screened verifications ran the 6-DOF on fewer samples than they had
    assert 0 < d.solver.sixdof_burns < sum(d.statistics.sample_sizes) * len(d.history)


def test_infeasible_tolerance_is_reported():
    """Oracle: the gains: 0.1 deg of thrust misalignment gives over 0.01 deg of sigma at 400 rpm
    (about 0.08 deg), so no spin in the range meets 0.01 deg."""
    p = problem(FIXED, {"find": "min_spin_rate", "pointing_tolerance": "0.01 deg", "combine": "probability",
                        "probability": "99 %"}, monte_carlo={"samples": 300})
    d = solve(p, verify=False)
    assert d.status is Status.INFEASIBLE and "no spin up to 400 rpm" in d.message


def test_solve_command_reports_the_probabilistic_design(capsys, problems_dir):
    """Oracle: the command line's contract (strict JSON with the probability, confidence and
    samples of the design)."""
    assert main(["solve", str(problems_dir / "scout_probabilistic.yaml"), "--no-verify", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["combine"], out["probability"], out["confidence"], out["samples"]) == (
        "probability", 99.73, 90.0, 4000)
    assert 100 < out["spin_rate_rpm"] < 200 and out["sixdof_monte_carlo"] is None


@pytest.mark.slow
def test_example_probabilistic_design_is_verified(problems_dir):
    """Independent method: the example's answer verified by a 6-DOF Monte Carlo of 4000 samples
    within ACTIVE_RTOL of the tolerance (problems/scout_probabilistic.yaml)."""
    from spinopt import load_problem

    d = solve(load_problem(problems_dir / "scout_probabilistic.yaml"))
    assert d.success and 0.5 * DEG * (1 - ACTIVE_RTOL) <= d.sigma["sixdof"] <= 0.5 * DEG
    assert d.plot() is not None
    assert replace is not None


def test_converged_minimum_spin_is_within_the_precision_of_the_true_requirement():
    """Exact: one Rayleigh thrust misalignment of scale s at a uniform azimuth, the spin fixed,
    gives sigma = |G(p)| x, so its 99.73th percentile is |G(p)| s sqrt(-2 ln 0.0027) in closed
    form; the true minimum spin is the worst-case design's for that magnitude (verified on the
    6-DOF). design.precision 1 % puts the answer within -1 % / +1.5 % of it (issue 17's goal),
    where the 1000 samples it starts from alone answer 12 % above it (precision 20 %)."""
    s = 0.05 * DEG
    xq = s * math.sqrt(-2.0 * math.log(1.0 - 0.9973))
    tol = {"find": "min_spin_rate", "pointing_tolerance": "0.5 deg", "spin_rate_range": ["40 rpm", "400 rpm"]}
    truth = solve(problem_from_dict(dict(STAGE, disturbances={"thrust_misalignment": f"{math.degrees(xq)!r} deg"},
                                         design=tol), "truth.yaml"))
    assert truth.success
    dist = {"thrust_misalignment": {"distribution": "rayleigh", "scale": "0.05 deg"}}
    design = dict(tol, combine="probability", probability="99.73 %")
    d = solve(problem(dist, design, monte_carlo={"samples": 1000, "seed": 1}))
    assert d.success and d.statistics.achieved_margin <= 0.01 and d.statistics.samples > 1000
    assert -0.01 <= d.spin_rate / truth.spin_rate - 1 <= 0.015, (d.spin_rate / RPM, truth.spin_rate / RPM)
    loose = solve(problem(dist, dict(design, precision="20 %"), monte_carlo={"samples": 1000, "seed": 1}))
    assert loose.statistics.samples == 1000 and loose.spin_rate / truth.spin_rate - 1 > 0.05


@pytest.mark.slow
def test_the_example_answers_the_same_across_seeds():
    """Invariant of the converged method (issue 17's goal): problems/scout_probabilistic.yaml
    answers the same minimum spin to 1.5 % across seeds 1 to 5 (it spread by 10 % on its 4000
    samples alone)."""
    from spinopt.problem import load_problem

    base = load_problem(Path(__file__).parents[1] / "problems" / "scout_probabilistic.yaml")
    spins = [solve(replace(base, monte_carlo=replace(base.monte_carlo, seed=seed))).spin_rate for seed in range(1, 6)]
    assert max(spins) / min(spins) - 1 <= 0.015, [x / RPM for x in spins]
