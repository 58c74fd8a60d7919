"""Design: minimum spin rate and budgets, solved on the surrogate, verified on the 6-DOF.

Each test names its oracle: exact closed forms (KKT of the budget NLP; an analytic gain model with
known crossings), an independent method (``spinopt.simulate`` on the 6-DOF, a dense scan, a naive
root find), or an invariant (unit-system equivalence, linearity in the disturbances).
"""

import json
import math
import re
from dataclasses import replace

import numpy as np
import pytest
import yaml
from scipy.optimize import brentq

from spinopt.backend import Backend
from spinopt import load_problem, problem_from_dict
from spinopt.cli import main
from spinopt.design import Design, gain_model, scan_grid, solve, tabulated_gain_model
from spinopt.design.solver import ACTIVE_RTOL
from spinopt.models.linear import combine
from spinopt.errors import SpinoptError
from spinopt.problem import BudgetItem
from spinopt.status import Status
from spinopt.simulation import simulate, sweep
from spinopt.vehicle import DISTURBANCE_NAMES, Disturbance, Disturbances

RPM = 2 * math.pi / 60
DEG = math.pi / 180
# The budget NLP is solved to IPOPT tol 1e-10 on x / nominal: the closed forms hold to this.
CLOSED_FORM_RTOL = 1e-6
# IPOPT iteration bounds with log(spin) and x / nominal scaling (measured: 9 and 8 on the examples).
MAX_IPOPT_ITERATIONS = 15


@pytest.fixture(scope="module")
def min_spin(problems_dir):
    return load_problem(problems_dir / "scout_min_spin.yaml")


@pytest.fixture(scope="module")
def budget_problem(problems_dir):
    return load_problem(problems_dir / "scout_budget.yaml")


@pytest.fixture(scope="module")
def min_spin_design(min_spin):
    return solve(min_spin)


@pytest.fixture(scope="module")
def budget_design(budget_problem):
    return solve(budget_problem)


def sixdof_alone(problem, spin, magnitudes):
    """Independent 6-DOF check through spinopt.simulate (its step-by-step recorder, not the
    design's batched burn), at the design check's step count: sigma of each disturbance alone [rad]."""
    from spinopt.models.sixdof import SIXDOF_METHOD, steps_for_burn

    out = {}
    for name, x in magnitudes.items():
        if x > 0:
            d = Disturbances().only(name, x, 0.0)
            n = int(steps_for_burn(problem.vehicle, d.params(spin), method=SIXDOF_METHOD)[0])
            out[name] = simulate(problem.with_disturbances(d), spin, steps=n).sigma_final
    return out


# ----------------------------------------------------------------------------------------------
# Minimum spin


def test_min_spin_meets_tolerance_on_sixdof_and_two_percent_lower_breaks_it(min_spin, min_spin_design):
    """Independent method: each disturbance simulated alone with spinopt.simulate (the recorder,
    not the design's burn function); the worst case is the sum (linear regime). At p* the 6-DOF
    sigma is within the tolerance and within 0.5 % of it (active); at 0.98 p* it breaks it."""
    d = min_spin_design
    tol = min_spin.design.pointing_tolerance
    assert d.success, d.message
    assert d.active
    lo, hi = min_spin.design.spin_rate_range
    assert lo < d.spin_rate < hi
    at = sum(sixdof_alone(min_spin, d.spin_rate, d.budget).values())
    assert tol * (1 - ACTIVE_RTOL) <= at <= tol
    assert at == pytest.approx(d.sigma["sixdof"], rel=1e-6)
    below = sum(sixdof_alone(min_spin, 0.98 * d.spin_rate, d.budget).values())
    assert below > tol
    assert d.robustness.sixdof_sigma_2pct_below_deg == pytest.approx(math.degrees(below), rel=1e-6)
    # The azimuth search on the full 6-DOF finds no worse alignment than the sum (linear regime).
    assert d.sigma["sixdof_azimuth_search"] <= tol * (1 + 1e-3)
    assert d.sigma["sixdof_azimuth_search"] == pytest.approx(d.sigma["sixdof"], rel=2e-3)


def test_min_spin_holds_on_the_sixdof_at_every_spin_above_it(min_spin, min_spin_design):
    """Independent method: the 6-DOF itself (spinopt.sweep, not the surrogate the design solved
    on), each disturbance alone at its design magnitude and summed (the worst case over azimuths
    in the linear regime): at every spin of a dense grid from the answer p* to the top of the
    range sigma stays within the tolerance, to the 0.5 % band (ACTIVE_RTOL) by which the corrected
    surrogate may miss the 6-DOF away from p*: the answer is the top crossing, robust to the
    ripple, on the truth model (0.98 p* breaking it is the test above)."""
    d = min_spin_design
    tol = min_spin.design.pointing_tolerance
    spins = np.linspace(d.spin_rate, min_spin.design.spin_rate_range[1], 300)
    total = sum(sweep(min_spin.with_disturbances(Disturbances().only(n, x, 0.0)), spins).sigma["sixdof"]
                for n, x in d.budget.items() if x > 0)
    assert np.all(total <= tol * (1 + ACTIVE_RTOL)), float(np.max(total / tol))
    assert total[0] >= tol * (1 - ACTIVE_RTOL)  # active at p*


def rippled_gains(spin_rates):
    """An analytic gain model: thrust-misalignment gain 1/p^2 with a 30 % ripple of period
    10 rad/s (steep enough to turn sigma up between 15 and 55 rad/s); the other gains zero."""
    p = np.atleast_1d(spin_rates)
    g = np.zeros((len(p), len(DISTURBANCE_NAMES)))
    g[:, 0] = 400.0 / p**2 * (1 + 0.3 * np.sin(2 * math.pi * p / 10.0))
    return g


def test_robust_minimum_is_above_a_ripple_dip_analytic(min_spin):
    """Exact: with the analytic rippled gain, sigma(p) = tol has several roots; the robust answer is
    the largest root (found by brentq on the analytic function in the last sign-change bracket),
    while a naive bottom-up root find returns the smallest."""
    x = 0.1 * DEG
    grid = np.linspace(1.0, 60.0, 6000)
    model = tabulated_gain_model(grid, rippled_gains(grid), "rippled")
    f = lambda p: x * rippled_gains(p)[0, 0]
    # The tolerance halfway between a local minimum and the next local maximum (found on the
    # analytic function): sigma = tol then has a root in the dip and one above the maximum.
    fine = np.linspace(20.0, 40.0, 20001)
    fv = x * rippled_gains(fine)[:, 0]
    d1 = np.diff(fv)
    i_min = next(i for i in range(1, len(d1)) if d1[i - 1] < 0 <= d1[i])
    i_max = next(i for i in range(i_min + 1, len(d1)) if d1[i - 1] > 0 >= d1[i])
    tol = 0.5 * (fv[i_min] + fv[i_max])
    design = replace(min_spin.design, pointing_tolerance=tol, spin_rate_range=(5.0, 55.0))
    prob = replace(min_spin, design=design,
                   disturbances=Disturbances(thrust_misalignment=Disturbance(x)))
    d = solve(prob, gains=model, verify=False)
    dense = np.linspace(5.0, 55.0, 200001)
    over = np.array([f(p) for p in dense[::10]]) > tol
    roots = [brentq(lambda p: f(p) - tol, dense[::10][i], dense[::10][i + 1])
             for i in range(len(over) - 1) if over[i] != over[i + 1]]
    assert len(roots) >= 3
    naive = roots[0]
    assert d.success and d.active
    assert d.spin_rate == pytest.approx(roots[-1], rel=1e-6)
    assert d.spin_rate > naive * 1.05
    assert d.robustness.dips_rpm, "the dip below the robust minimum is reported"


def test_robust_minimum_is_above_a_ripple_dip_on_the_scout_surrogate(min_spin):
    """Independent method (naive root find): with a tolerance between a local minimum and the next
    local maximum of the scout stage's surrogate curve, brentq from the bottom of the range stops in
    the dip; the design returns a spin above the local maximum, where the curve stays within the
    tolerance to the top of the range."""
    model = gain_model(min_spin)
    x = np.array([getattr(min_spin.disturbances, n).value for n in DISTURBANCE_NAMES])
    dense = np.linspace(100 * RPM, 200 * RPM, 1001)
    sig = combine(model(dense) * x, "worst_case")
    d1 = np.diff(sig)
    mins = [i for i in range(1, len(d1)) if d1[i - 1] < 0 <= d1[i]]
    maxs = [i for i in range(1, len(d1)) if d1[i - 1] > 0 >= d1[i]]
    i_min = mins[0]
    i_max = next(j for j in maxs if j > i_min)
    tol = 0.5 * (sig[i_min] + sig[i_max])
    prob = replace(min_spin, design=replace(min_spin.design, pointing_tolerance=tol))
    d = solve(prob, verify=False)
    lo = min_spin.design.spin_rate_range[0]
    f = lambda p: combine(model([p])[0] * x, "worst_case") - tol
    naive = brentq(f, lo, dense[i_min])
    assert d.success and d.active
    assert naive < dense[i_min] < dense[i_max] < d.spin_rate
    assert d.robustness.dips_rpm
    assert "dip" in d.message


def test_min_spin_at_bottom_of_range_when_the_whole_range_meets_the_tolerance(min_spin):
    """Exact (trivial case): a loose tolerance is met everywhere, so p* is the bottom of the range,
    the constraint is inactive and the 6-DOF sigma there is below the tolerance."""
    prob = replace(min_spin, design=replace(min_spin.design, pointing_tolerance=30 * DEG,
                                            spin_rate_range=(60 * RPM, 200 * RPM)))
    d = solve(prob, azimuth_search=False)
    assert d.success and not d.active
    assert d.spin_rate == pytest.approx(60 * RPM)
    assert d.sigma["sixdof"] < 30 * DEG


def test_min_spin_invariant_under_scaling_disturbances_and_tolerance(min_spin):
    """Invariant (linearity, docs/models.md): scaling every disturbance and the tolerance by
    the same factor leaves the surrogate's minimum spin unchanged."""
    base = solve(min_spin, verify=False)
    k = 0.37
    prob = replace(min_spin, disturbances=min_spin.disturbances.scaled(k),
                   design=replace(min_spin.design, pointing_tolerance=k * min_spin.design.pointing_tolerance))
    scaled = solve(prob, verify=False)
    assert scaled.spin_rate == pytest.approx(base.spin_rate, rel=1e-7)


def test_rss_min_spin_is_lower_than_worst_case(min_spin):
    """Invariant: RSS <= worst case for the same contributions, so the RSS minimum spin is no
    higher; its 6-DOF RSS lies within the tolerance and within 0.5 % of it."""
    wc = solve(min_spin, verify=False)
    prob = replace(min_spin, design=replace(min_spin.design, combine="rss"))
    rss = solve(prob)
    assert rss.success, rss.message
    assert rss.spin_rate < wc.spin_rate
    tol = min_spin.design.pointing_tolerance
    assert tol * (1 - ACTIVE_RTOL) <= rss.sigma["sixdof"] <= tol
    alone = sixdof_alone(min_spin, rss.spin_rate, rss.budget)
    assert math.sqrt(sum(s * s for s in alone.values())) == pytest.approx(rss.sigma["sixdof"], rel=1e-6)


# ----------------------------------------------------------------------------------------------
# Budgets


def free_budget_problem(budget_problem, combine, weights):
    """Three designed items, no bounds that bind, nothing fixed, no other disturbances."""
    budget = {n: BudgetItem(min=None, max=None, weight=w) for n, w in weights.items()}
    return replace(budget_problem, disturbances=Disturbances(),
                   design=replace(budget_problem.design, combine=combine, budget=budget))


@pytest.mark.parametrize("combine", ["worst_case", "rss"])
def test_budget_reproduces_closed_forms(budget_problem, combine):
    """Exact (KKT of max sum w log x s.t. the combined sigma = tol): worst case gives each
    disturbance the share w_i / sum w of the tolerance, x_i = tol w_i / (sum w |G_i|); RSS gives
    x_i = tol sqrt(w_i / sum w) / |G_i|."""
    weights = {"thrust_misalignment": 1.0, "initial_pitch_rate": 2.5, "principal_axis_misalignment": 0.5}
    prob = free_budget_problem(budget_problem, combine, weights)
    d = solve(prob, verify=False)
    assert d.success, d.message
    tol = prob.design.pointing_tolerance
    g = gain_model(prob)([prob.spin_rate])[0]
    wsum = sum(weights.values())
    for i, name in enumerate(DISTURBANCE_NAMES):
        if name not in weights:
            assert d.budget[name] == 0.0
            continue
        w = weights[name]
        expected = tol * w / wsum / g[i] if combine == "worst_case" else tol * math.sqrt(w / wsum) / g[i]
        assert d.budget[name] == pytest.approx(expected, rel=CLOSED_FORM_RTOL)
    assert d.sigma["surrogate"] == pytest.approx(tol, rel=CLOSED_FORM_RTOL)
    assert d.solver.ipopt_iterations_last <= MAX_IPOPT_ITERATIONS


def test_budget_example_verified_on_sixdof(budget_problem, budget_design):
    """Independent method: spinopt.simulate per disturbance at the design magnitudes; the sum is
    within the tolerance and within 0.5 % of it; bounds and the fixed item are respected."""
    d = budget_design
    tol = budget_problem.design.pointing_tolerance
    assert d.success, d.message
    assert set(d.designed) == {"thrust_misalignment", "initial_pitch_rate", "principal_axis_misalignment"}
    assert d.budget["thrust_offset"] == pytest.approx(0.5e-3)
    for name, item in budget_problem.design.budget.items():
        if item.fixed is None:
            assert item.min * (1 - 1e-9) <= d.budget[name] <= item.max * (1 + 1e-9)
    at = sum(sixdof_alone(budget_problem, budget_problem.spin_rate, d.budget).values())
    assert tol * (1 - ACTIVE_RTOL) <= at <= tol
    assert d.sigma["sixdof_azimuth_search"] <= tol * (1 + 1e-3)


def test_budget_respects_active_bounds(budget_problem):
    """Exact (KKT with a bound): capping one item below its free share leaves the tolerance to the
    others, which keep the ratios of the closed form among themselves."""
    weights = {"thrust_misalignment": 1.0, "initial_pitch_rate": 1.0}
    prob = free_budget_problem(budget_problem, "worst_case", weights)
    g = gain_model(prob)([prob.spin_rate])[0]
    tol = prob.design.pointing_tolerance
    cap = 0.25 * tol / g[0]  # half of its free share tol / (2 g0)
    budget = dict(prob.design.budget, thrust_misalignment=BudgetItem(max=cap, weight=1.0))
    prob = replace(prob, design=replace(prob.design, budget=budget))
    d = solve(prob, verify=False)
    assert d.budget["thrust_misalignment"] == pytest.approx(cap, rel=CLOSED_FORM_RTOL)
    assert d.budget["initial_pitch_rate"] == pytest.approx(0.75 * tol / g[3], rel=CLOSED_FORM_RTOL)


def test_spin_and_budget_trades_spin_for_looser_tolerances(budget_problem):
    """Independent method: the NLP optimum is no worse than the best point of a 400-spin scan of
    exact bounded budgets (water-filling KKT per spin), and it is verified on the 6-DOF."""
    prob = replace(budget_problem, design=replace(budget_problem.design, find="spin_and_budget",
                                                  spin_rate_range=(60 * RPM, 300 * RPM), spin_cost=2.0))
    d = solve(prob, azimuth_search=False)
    assert d.success, d.message
    tol = prob.design.pointing_tolerance
    assert 60 * RPM <= d.spin_rate <= 300 * RPM
    assert d.sigma["sixdof"] <= tol
    w = np.array([prob.design.budget[n].weight if n in d.designed else 0.0 for n in DISTURBANCE_NAMES])
    x = np.array([d.budget[n] for n in DISTURBANCE_NAMES])
    objective = 2.0 * math.log(d.spin_rate) - float(np.sum(w[w > 0] * np.log(x[w > 0])))
    # Scan: exact budgets at each spin without the robustness constraints (a lower bound).
    from spinopt.design.nlp import DesignSetup, waterfill
    setup = DesignSetup.from_problem(prob)
    grid = np.linspace(60 * RPM, 300 * RPM, 400)
    corr = np.array([d.corrections[n] for n in DISTURBANCE_NAMES])
    xs, feas = waterfill(gain_model(prob)(grid) * corr, setup, tol)
    scan = 2.0 * np.log(grid) - np.sum(np.where(w > 0, w * np.log(np.where(w > 0, xs, 1.0)), 0.0), axis=1)
    assert objective <= np.min(scan[feas]) + 0.05


# ----------------------------------------------------------------------------------------------
# Infeasible problems


def test_infeasible_principal_axis_misalignment_is_diagnosed(problems_dir):
    """Published trend (R-110: spin is ineffective against principal-axis misalignment) checked on
    the 6-DOF: 0.1 deg gives about 0.29 deg at every spin, so a 0.2 deg tolerance is infeasible; the
    message says so and gives the balance that would do (0.2 / 0.29 x 0.1 deg ~ 0.07 deg)."""
    prob = load_problem(problems_dir / "scout_infeasible.yaml")
    d = solve(prob)
    assert d.status is Status.INFEASIBLE and not d.success
    m = d.message
    assert "principal-axis misalignment of 0.1 deg alone" in m
    about = re.search(r"about ([0-9.]+) deg at every spin in 20 to 400 rpm", m)
    assert about and float(about.group(1)) == pytest.approx(0.29, abs=0.011)
    assert "spin cannot reduce it (R-110)" in m
    assert "tighten the balance below about 0.069 deg" in m
    assert d.sigma["sixdof"] == pytest.approx(0.29 * DEG, rel=0.03)


def test_infeasible_budget_names_the_fixed_item(budget_problem):
    """Exact: a fixed principal-axis misalignment whose contribution alone exceeds the tolerance
    leaves no budget; the message names it and the value that would fit."""
    budget = dict(budget_problem.design.budget, principal_axis_misalignment=BudgetItem(fixed=0.3 * DEG))
    prob = replace(budget_problem, design=replace(budget_problem.design, budget=budget))
    d = solve(prob, verify=False)
    assert d.status is Status.INFEASIBLE
    assert "principal-axis misalignment" in d.message and "fixed value below about" in d.message


def test_cli_solve_json_and_infeasible_exit_code(problems_dir, capsys, tmp_path):
    """Interface: --json carries the documented keys; an infeasible design exits 1 and a problem
    without a design block exits 2 with a message."""
    png = tmp_path / "design.png"
    assert main(["solve", str(problems_dir / "scout_min_spin.yaml"), "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("status", "success", "message", "spin_rate_rpm", "budget", "sigma_deg", "iterations"):
        assert key in out
    assert out["status"] == "ok"
    assert set(out["sigma_deg"]) >= {"surrogate", "sixdof"}
    assert out["budget"]["thrust_misalignment"] == "0.1 deg"
    assert png.stat().st_size > 10_000
    assert main(["solve", str(problems_dir / "scout_infeasible.yaml")]) == 1
    captured = capsys.readouterr()
    assert "spin cannot reduce it" in captured.out and "no (infeasible)" in captured.out
    assert "spinopt: solve: infeasible: " in captured.err
    assert main(["solve", str(problems_dir / "scout_like.yaml")]) == 2
    assert "design" in capsys.readouterr().err


def test_solve_without_design_block_is_a_user_error(scout):
    """Interface: bad input is an exception (SpinoptError), naming the missing block."""
    with pytest.raises(SpinoptError, match="no design block"):
        solve(scout)


# ----------------------------------------------------------------------------------------------
# Scaling and units


def test_ipopt_iterations_stay_small(min_spin_design, budget_design):
    """Invariant of the scaling (log spin, x / nominal): IPOPT needs few iterations per solve."""
    for d in (min_spin_design, budget_design):
        assert d.solver.ipopt_iterations_last <= MAX_IPOPT_ITERATIONS
        assert d.solver.ipopt_iterations <= MAX_IPOPT_ITERATIONS * d.iterations
        assert d.iterations <= 3


# Exact conversion factors (international definitions): SI value per unit.
US_UNITS = {"kN": (1e3 / 4.4482216152605, "lbf"), "kg": (1 / 0.45359237, "lbm"),
            "kg*m^2": (1 / (14.593902937206 * 0.3048**2), "slug*ft^2"), "m": (1 / 0.0254, "in"),
            "mm": (1e-3 / 0.0254, "in"), "m/s": (1 / 0.3048, "ft/s"), "s": (1 / 60, "min"),
            "deg": (60.0, "arcmin"), "deg/s": (math.pi / 180, "rad/s"), "rpm": (1 / 60, "rev/s")}


def to_us(node):
    if isinstance(node, dict):
        return {k: to_us(v) for k, v in node.items()}
    if isinstance(node, list):
        return [to_us(v) for v in node]
    if isinstance(node, str):
        parts = node.split(" ")
        if len(parts) == 2 and parts[1] in US_UNITS:
            factor, unit = US_UNITS[parts[1]]
            return f"{float(parts[0]) * factor!r} {unit}"
    return node


@pytest.mark.parametrize("name", ["scout_min_spin", "scout_budget"])
def test_results_do_not_depend_on_the_unit_system(problems_dir, name):
    """Invariant (unit-system equivalence): the example rewritten in lbf, lbm, slug*ft^2, in, ft/s,
    min, arcmin, rad/s and rev/s gives the same design."""
    path = problems_dir / f"{name}.yaml"
    data = yaml.safe_load(path.read_text())
    us = to_us(data)
    assert us != data
    # The virtual machine: the US-unit vehicle differs in the last bits, so its compiled gain
    # function would be a new library (seconds to build once); the virtual machine gives the same
    # numbers.
    a = solve(load_problem(path), verify=False, backend=Backend(compile="vm"))
    b = solve(problem_from_dict(us, f"{name}_us.yaml"), verify=False, backend=Backend(compile="vm"))
    assert b.spin_rate == pytest.approx(a.spin_rate, rel=1e-9)
    for n in DISTURBANCE_NAMES:
        assert b.budget[n] == pytest.approx(a.budget[n], rel=1e-9, abs=1e-15)


def test_design_result_interface(min_spin_design):
    """Interface: SI values with suffixed display forms; to_dict is JSON-serialisable; plot returns
    a figure."""
    d = min_spin_design
    assert isinstance(d, Design)
    assert d.spin_rate_rpm == pytest.approx(d.spin_rate / RPM)
    assert d.sigma_deg["sixdof"] == pytest.approx(math.degrees(d.sigma["sixdof"]))
    json.dumps(d.to_dict())
    assert d.timings.total_seconds > 0
    fig = d.plot()
    assert fig.axes


def test_design_to_pandas_is_its_history_in_si(min_spin_design):
    """Oracle: the history's own records (rpm, deg) converted to SI by hand: one row a surrogate
    solve, the units in attrs, NaN where a number was not taken (no azimuth search before the
    last round)."""
    d = min_spin_design
    df = d.to_pandas()
    assert list(df["iteration"]) == [h.iteration for h in d.history]
    for row, h in zip(df.itertuples(), d.history):
        assert row.spin_rate == pytest.approx(h.spin_rate_rpm * 2 * math.pi / 60, rel=1e-15)
        assert row.surrogate_sigma == pytest.approx(math.radians(h.surrogate_sigma_deg), rel=1e-15)
        assert row.sixdof_sigma == pytest.approx(math.radians(h.sixdof_sigma_deg), rel=1e-15)
        for n in DISTURBANCE_NAMES:
            assert getattr(row, f"budget_{n}") == h.budget[n]
            assert getattr(row, f"correction_{n}") == h.corrections[n]
    assert df.attrs["units"]["spin_rate"] == "rad/s" and df.attrs["units"]["budget_thrust_offset"] == "m"
    assert df.attrs["units"]["sixdof_sigma"] == "rad"


def test_the_design_table_covers_every_combination_with_one_interface():
    """Invariant: every (find, combine, tolerance) has one entry, a class with the DesignSolver
    interface (__init__(problem, options), solve()) or a refusal; aim is not in it."""
    import inspect

    from spinopt.design.methods import COMBINES, FINDS, METHODS, TOLERANCES, Refused

    assert set(METHODS) == {(f, c, t) for f in FINDS for c in COMBINES for t in TOLERANCES}
    for key, entry in METHODS.items():
        if isinstance(entry, Refused):
            assert entry.key in ("design.find", "design.orbit_tolerance") and entry.message
            continue
        assert list(inspect.signature(entry.__init__).parameters) == ["self", "problem", "options"], key
        assert list(inspect.signature(entry.solve).parameters) == ["self"], key


@pytest.mark.parametrize("design, combine", [
    ("{find: spin_and_budget, orbit_tolerance: {perigee_altitude: {min: 600 km}}, "
     "budget: {thrust_misalignment: {max: 1 deg}}}", "worst_case"),
    ("{find: min_spin_rate, orbit_tolerance: {perigee_altitude: {min: 600 km}}}", "rss"),
])
def test_a_refused_combination_is_refused_by_solve_as_by_the_file_reader(problems_dir, tmp_path, design,
                                                                       combine):
    """Oracle: the file reader's error for the same rule: a problem built in Python with a
    combination the table refuses (spin_and_budget or rss with an orbit tolerance) is refused by
    solve with the reader's key and words."""
    from spinopt.errors import ProblemError

    ok = load_problem(problems_dir / "scout_injection_min_spin.yaml")
    written = design if combine == "worst_case" else design.replace("{find", "{combine: rss, find")
    path = tmp_path / "p.yaml"
    path.write_text((problems_dir / "scout_injection.yaml").read_text() + f"design: {written}\n")
    with pytest.raises(ProblemError) as read:
        load_problem(path)
    find = "spin_and_budget" if "spin_and_budget" in design else "min_spin_rate"
    built = replace(ok, design=replace(ok.design, find=find, combine=combine))
    with pytest.raises(ProblemError) as solved:
        solve(built)
    assert solved.value.key == read.value.key == "design.orbit_tolerance"
    assert solved.value.detail == read.value.detail


def test_scan_grid_resolves_the_nutation_ripple(min_spin):
    """Independent method: the ripple of the linear model's thrust-misalignment gain against spin,
    measured on a fine grid (spacing of its local maxima), is the nutation-phase period
    2 pi / ((I_x/I) t_b), shortest at the largest I_x/I of the burn, which is the one scan_grid
    takes; the scan puts at least 8 points in each measured period."""
    from scipy.signal import find_peaks

    from spinopt.models import linear

    v = min_spin.vehicle
    grid = scan_grid(v, 20 * RPM, 400 * RPM)
    shortest = 2 * math.pi / (v.inertia_ratio_range()[1] * v.burn_time)
    assert shortest / np.diff(grid).max() >= 8
    fine = np.linspace(100 * RPM, 300 * RPM, 4001)
    g = np.abs(linear.gains(v, fine)[:, 0]) * fine  # the gain falls as 1/spin: keep the ripple
    # prominent maxima only: the side force adds a ripple of 2 pi / t_b far below 0.1 % of it
    peaks, _ = find_peaks(g, prominence=1e-3 * g.max())
    measured = float(np.median(np.diff(fine[peaks])))
    assert measured == pytest.approx(shortest, rel=0.02)
    assert measured / np.diff(grid).max() >= 8


def test_r110_surrogate_is_corrected_to_the_same_sixdof_answer(min_spin, min_spin_design):
    """Independent method: R-110's closed form is several per cent off the 6-DOF (its fits), so the
    verification corrects its gains; the corrected design lands on the 6-DOF tolerance band at the
    same minimum spin as the linear surrogate's (to the 0.5 % band's worth of spin)."""
    d = solve(min_spin, surrogate="r110", azimuth_search=False)
    tol = min_spin.design.pointing_tolerance
    assert d.success, d.message
    assert d.surrogate == "r110"
    assert abs(d.corrections["thrust_misalignment"] - 1) > 0.01
    assert d.iterations >= 2
    assert tol * (1 - ACTIVE_RTOL) <= d.sigma["sixdof"] <= tol
    assert d.spin_rate == pytest.approx(min_spin_design.spin_rate, rel=5e-3)


def test_design_point_outside_the_surrogates_validity_is_warned(min_spin):
    """Oracle: the validity rules (models.validity) on the worst-case tilt bound at the design
    point: a 1 deg thrust misalignment designed to 3 deg cones the Scout-like stage by about 20 deg
    at the answer, and the design says so (the 6-DOF verification still holds the tolerance)."""
    prob = replace(min_spin, disturbances=Disturbances(thrust_misalignment=Disturbance(1.0 * DEG)),
                   design=replace(min_spin.design, pointing_tolerance=3.0 * DEG))
    d = solve(prob)
    assert d.success and d.sigma["sixdof"] <= 3.0 * DEG
    assert any(w.startswith("at the design point: linear surrogate") and "peak body tilt" in w
               for w in d.warnings), d.warnings
    assert d.scan.peak_body_tilt is not None and d.scan.peak_body_tilt.shape == d.scan.spin_rates.shape


@pytest.mark.parametrize("gravity", [(0.0, 0.0, 0.0), (0.0, 0.0, -9.81)], ids=["no gravity", "gravity"])
def test_azimuth_search_finds_the_grid_maximum(min_spin, gravity):
    """Independent method: a dense grid over the movable azimuths, in one batched 6-DOF call (one
    movable azimuth without gravity, a common rotation being a symmetry; both with gravity, which
    breaks it). The search's maximum is at least the grid's (to rounding) and above it by no more
    than the grid's resolution allows (quadratic in the spacing: 2e-6 at 0.5 deg, 2e-4 at 4 deg).
    At 20 rpm, far from the design point and out of the linear regime, where the aligned start is
    0.2 % (no gravity) and 2 % (gravity) below the maximum: the search must move to pass."""
    from spinopt.design.verify import SixDofCheck

    prob = replace(min_spin, gravity=gravity)
    check = SixDofCheck(prob, Backend())
    spin = 20 * RPM
    x = np.array([getattr(prob.disturbances, n).value for n in DISTURBANCE_NAMES])
    ys, _ = check.alone(spin, x)
    best, az = check.azimuth_search(spin, x, ys)
    assert check.together(spin, x, az) == pytest.approx(best, rel=1e-12)
    i, j = (DISTURBANCE_NAMES.index(n) for n in ("thrust_misalignment", "initial_pitch_rate"))
    n = 720 if gravity[2] == 0 else 90
    theta = np.linspace(-math.pi, math.pi, n, endpoint=False)
    grid = np.zeros((n, len(DISTURBANCE_NAMES)))
    grid[:, j] = theta
    if gravity[2] != 0:
        a, b = np.meshgrid(theta, theta, indexing="ij")
        grid = np.zeros((n * n, len(DISTURBANCE_NAMES)))
        grid[:, i], grid[:, j] = a.ravel(), b.ravel()
    top = check.together_rows(spin, x, grid).max()
    assert best >= top * (1 - 1e-9)
    assert best <= top * (1 + (1e-5 if gravity[2] == 0 else 1e-3))
