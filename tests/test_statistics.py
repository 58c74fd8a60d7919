"""Tests of the sign-off statistics (spinopt.montecarlo.statistics).

Each test names its oracle: closed forms (Wilks' formula, Clopper-Pearson's beta quantiles, the
Ishigami function's and a linear-surrogate sigma^2's analytic Sobol' indices), exact rational
arithmetic (the binomial sums behind the order-statistic bounds), published tables (Wilks' 95/95
sample sizes), simulation of the coverage a bound claims, an independent implementation
(scipy.stats.sobol_indices drawing its own design), or NumPy for plain summaries.
"""

import math
from fractions import Fraction

import numpy as np
import pytest
from scipy import stats

from spinopt.errors import SpinoptError
from spinopt.montecarlo import sensitivity as se
from spinopt.montecarlo import statistics as st

# A simulated coverage is a binomial proportion over REPLICATES; it must lie within this many of
# its standard errors of the exact coverage (a false alarm about once in 16 000 runs, and the
# runs are seeded).
COVERAGE_SIGMAS = 4.0
# scipy's binomtest finds Clopper-Pearson bounds by root finding: 1e-12 from the beta quantile
# (measured), so 1e-9 relative.
CP_RTOL = 1e-9
# Ishigami at n = 2^14 (scrambled Sobol'): largest error over 20 seeds 0.003 (measured).
ISHIGAMI_N = 2**14
ISHIGAMI_TOL = 0.01
# Grouped sigma^2 case at n = 2^14: first-order estimator s.d. 0.0055 over seeds (measured; the
# inter-group interaction makes it noisy), total-order s.d. under 0.001.
GROUPED_N = 2**14
GROUPED_FIRST_TOL = 0.03
GROUPED_TOTAL_TOL = 0.01
# Same design and estimator as scipy: agreement to rounding.
SAME_ESTIMATOR_TOL = 1e-12


# --- summary -----------------------------------------------------------------------------------

def test_summary_matches_numpy_with_nan_excluded_and_counted():
    """Oracle: NumPy's mean, std(ddof=1), median, min, max of the finite entries."""
    rng = np.random.default_rng(1)
    x = rng.lognormal(size=501)
    x[[3, 77, 400]] = np.nan
    finite = x[np.isfinite(x)]
    s = st.summarize(x)
    assert (s.n, s.n_failed) == (498, 3)
    assert s.mean == pytest.approx(np.mean(finite), rel=1e-14)
    assert s.std == pytest.approx(np.std(finite, ddof=1), rel=1e-14)
    assert s.median == np.median(finite)
    assert (s.min, s.max) == (finite.min(), finite.max())
    assert s.to_dict()["n_failed"] == 3


def test_summary_of_one_sample_has_undefined_std():
    """Oracle: the ddof=1 standard deviation of one sample is undefined (NaN)."""
    s = st.summarize([0.25, np.nan])
    assert (s.n, s.mean, s.median) == (1, 0.25, 0.25)
    assert math.isnan(s.std)


# --- Wilks sample sizes and which order statistic bounds ---------------------------------------

def test_wilks_classic_sample_sizes():
    """Oracle: Wilks' closed form n = ceil(ln(1 - c) / ln q): 230 for 99 %/90 %, 59 for 95 %/95 %,
    852 for 99.73 %/90 %; the largest sample is the bound. Probabilities are fractions."""
    assert st.wilks_sample_size(0.99, 0.90).n == 230
    assert st.wilks_sample_size(0.95, 0.95).n == 59
    assert st.wilks_sample_size(0.9973, 0.90).n == 852
    plan = st.wilks_sample_size(0.99, 0.90)
    assert (plan.rank, plan.k) == (1, 230)
    assert plan.coverage == pytest.approx(1 - 0.99**230, rel=1e-12)


@pytest.mark.parametrize("percentile", [50.0, 80.0, 90.0, 97.5, 99.0, 99.9])
@pytest.mark.parametrize("confidence", [0.6, 0.8, 0.9, 0.95, 0.99])
def test_wilks_rank_one_closed_form(percentile, confidence):
    """Oracle: Wilks' formula n = ceil(ln(1 - c) / ln q) for the largest sample."""
    q = percentile / 100
    exact = math.log(1 - confidence) / math.log(q)
    if abs(exact - round(exact)) < 1e-9:
        pytest.skip("the closed form is an integer: rounding decides, not the method")
    assert st.wilks_sample_size(q, confidence).n == math.ceil(exact)


def test_wilks_published_95_95_table():
    """Oracle: the one-sided 95 %/95 % sample sizes for the 1st to 5th largest sample, 59, 93,
    124, 153, 181 (Wilks 1941; the table used in nuclear best-estimate-plus-uncertainty
    practice, e.g. Nutt & Wallis, Reliab. Eng. Syst. Saf. 83:57-77, 2004)."""
    assert [st.wilks_sample_size(0.95, 0.95, r).n for r in range(1, 6)] == [59, 93, 124, 153, 181]


def _exact_tail(n: int, p: Fraction, r: int) -> Fraction:
    """P(Binomial(n, p) >= r) in exact rational arithmetic."""
    return 1 - sum(math.comb(n, j) * p**j * (1 - p) ** (n - j) for j in range(r))


@pytest.mark.parametrize("percentile, confidence, ranks", [
    ("99", "0.9", (1, 2, 3)), ("95", "0.95", (1, 2, 3, 4)), ("99.73", "0.9", (1, 2)),
    ("90", "0.5", (1, 2, 5)), ("50", "0.99", (1, 3, 7)), ("75", "0.8", (2, 10)),
])
def test_wilks_general_rank_against_exact_search(percentile, confidence, ranks):
    """Oracle: brute-force search over n in exact rational arithmetic for the first n at which
    at least r of n samples exceed the quantile with probability >= c."""
    p = 1 - Fraction(percentile) / 100
    c = Fraction(confidence)
    for r in ranks:
        n = r
        while _exact_tail(n, p, r) < c:
            n += 1
        plan = st.wilks_sample_size(float(1 - p), float(confidence), r)
        assert plan.n == n, (percentile, confidence, r)
        assert plan.coverage == pytest.approx(float(_exact_tail(n, p, r)), rel=1e-10)


@pytest.mark.parametrize("n", [1, 2, 5, 13, 40])
@pytest.mark.parametrize("percentile, confidence", [("50", "0.9"), ("90", "0.75"), ("20", "0.95"),
                                                    ("95", "0.5")])
def test_bound_order_statistic_against_exact_binomial(n, percentile, confidence):
    """Oracle: the defining sums in exact arithmetic: the smallest k with
    P(Binomial(n, q) <= k - 1) >= c (upper), the largest k with P(Binomial(n, q) >= k) >= c
    (lower), or none."""
    q, c = Fraction(percentile) / 100, Fraction(confidence)

    def cdf(m):
        return sum(math.comb(n, j) * q**j * (1 - q) ** (n - j) for j in range(m + 1))

    upper = next((k for k in range(1, n + 1) if cdf(k - 1) >= c), None)
    lower = next((k for k in range(n, 0, -1) if 1 - cdf(k - 1) >= c), None)
    up = st.bound_order_statistic(n, float(q), float(confidence), "upper")
    lo = st.bound_order_statistic(n, float(q), float(confidence), "lower")
    assert (up.k, lo.k) == (upper, lower)
    if upper is not None:
        assert up.coverage == pytest.approx(float(cdf(upper - 1)), rel=1e-10)
    if lower is not None:
        assert lo.coverage == pytest.approx(float(1 - cdf(lower - 1)), rel=1e-10)


def test_too_few_samples_for_a_bound_says_how_many_are_needed():
    """Oracle: Wilks' 230 for 99 %/90 %: 229 samples give no bound, 230 give the largest."""
    short = st.bound_order_statistic(229, 0.99, 0.9)
    assert short.k is None and short.samples_needed == 230
    assert "230 samples" in short.message
    enough = st.bound_order_statistic(230, 0.99, 0.9)
    assert (enough.k, enough.rank_from_top) == (230, 1)
    values = np.arange(229.0)
    result = st.percentile_bound(values, 0.99, 0.9)
    assert result.upper is None and "230 samples" in result.upper_order.message


@pytest.mark.parametrize("rank", [1, 2, 3, 6])
def test_plan_and_bound_agree(rank):
    """Invariant: at the planned sample size, the bounding order statistic is the planned one."""
    plan = st.wilks_sample_size(0.9973, 0.9, rank)
    assert st.bound_order_statistic(plan.n, 0.9973, 0.9).rank_from_top == rank
    assert st.bound_order_statistic(plan.n - 1, 0.9973, 0.9).rank_from_top in (None, rank - 1)


# --- coverage of the order-statistic bounds, by simulation -------------------------------------

def _within_binomial(observed: float, expected: float, replicates: int) -> bool:
    return abs(observed - expected) <= COVERAGE_SIGMAS * math.sqrt(
        expected * (1 - expected) / replicates)


def test_bounds_cover_the_true_quantile_as_often_as_claimed_exponential():
    """Oracle: simulation. For 2000 exponential samples of size 100, the upper (lower) bound of the
    90th percentile -ln(0.1) at 90 % holds in the exact coverage's share of them (binomial
    tolerance)."""
    replicates, n = 2000, 100
    rng = np.random.default_rng(20240901)
    truth = -math.log(0.1)
    above = below = 0
    for sample in rng.exponential(size=(replicates, n)):
        r = st.percentile_bound(sample, 0.9, 0.9)
        above += r.upper >= truth
        below += r.lower <= truth
    up = st.bound_order_statistic(n, 0.9, 0.9, "upper")
    lo = st.bound_order_statistic(n, 0.9, 0.9, "lower")
    assert up.coverage >= 0.9 and lo.coverage >= 0.9
    assert _within_binomial(above / replicates, up.coverage, replicates)
    assert _within_binomial(below / replicates, lo.coverage, replicates)


def test_wilks_largest_sample_covers_the_3_sigma_percentile_normal():
    """Oracle: simulation. With Wilks' 852 normal samples the largest bounds the 99.73th percentile
    (z = 2.7822) in about 90 % of 1000 replicates (exact coverage 1 - 0.9973^852)."""
    replicates = 1000
    plan = st.wilks_sample_size(0.9973, 0.9)
    rng = np.random.default_rng(7)
    truth = stats.norm.ppf(0.9973)
    samples = rng.standard_normal(size=(replicates, plan.n))
    covered = sum(st.percentile_bound(s, 0.9973, 0.9).upper >= truth for s in samples)
    assert plan.coverage == pytest.approx(1 - 0.9973**852, rel=1e-12)
    assert _within_binomial(covered / replicates, plan.coverage, replicates)


def test_percentile_estimate_is_numpy_linear_percentile():
    """Oracle: numpy.percentile (linear interpolation) of the finite entries, at the level in
    percent the fraction reads as in a file (99.73 % is 0.9973)."""
    rng = np.random.default_rng(3)
    x = rng.normal(size=1000)
    assert st.percentile_bound(x, float("99.73") / 100, 0.9).estimate == np.percentile(x, 99.73)


def test_worst_policy_equals_failures_beyond_every_value():
    """Oracle: an equivalent input. failed='worst' gives the bounds and counts one gets by
    replacing each NaN with a value beyond every sample; 'exclude' those of the finite entries."""
    rng = np.random.default_rng(5)
    x = rng.exponential(size=400)
    x[rng.choice(400, 6, replace=False)] = np.nan
    huge = np.where(np.isnan(x), 1e300, x)
    worst = st.percentile_bound(x, 0.95, 0.9, failed="worst")
    ref = st.percentile_bound(huge, 0.95, 0.9)
    assert (worst.n, worst.n_failed) == (400, 6)
    assert (worst.upper, worst.lower) == (ref.upper, ref.lower)
    excl = st.percentile_bound(x, 0.95, 0.9)
    assert excl.n == 394 and excl.upper == st.percentile_bound(x[np.isfinite(x)], 0.95, 0.9).upper
    assert any("failed='worst'" in w for w in excl.warnings)
    e_worst = st.exceedance_probability(x, 3.0, 0.9, failed="worst")
    assert e_worst.exceedances == st.exceedance_probability(huge, 3.0, 0.9).exceedances
    tail = st.percentile_bound(x, 0.99, 0.9, failed="worst")  # the bound is the 2nd largest of 400
    assert math.isinf(tail.upper) and math.isinf(tail.estimate)


# --- Clopper-Pearson ---------------------------------------------------------------------------

def _indicator_sample(k, n):
    """n samples of which k exceed a tolerance of 0.5."""
    return np.r_[np.ones(k), np.zeros(n - k)]


@pytest.mark.parametrize("confidence", [0.8, 0.9, 0.95, 0.99])
def test_clopper_pearson_against_beta_quantiles(confidence):
    """Oracle: the closed form of the exact interval: lower B^-1((1-c)/2; k, n-k+1), upper
    B^-1((1+c)/2; k+1, n-k), one-sided upper B^-1(c; k+1, n-k), with 0 and 1 at the ends."""
    n = 25
    a = 1 - confidence
    for k in range(n + 1):
        r = st.exceedance_probability(_indicator_sample(k, n), 0.5, confidence)
        low = 0.0 if k == 0 else stats.beta.ppf(a / 2, k, n - k + 1)
        high = 1.0 if k == n else stats.beta.ppf(1 - a / 2, k + 1, n - k)
        upper = 1.0 if k == n else stats.beta.ppf(confidence, k + 1, n - k)
        assert r.exceedances == k and r.estimate == k / n
        assert r.interval[0] == pytest.approx(low, rel=CP_RTOL, abs=1e-300)
        assert r.interval[1] == pytest.approx(high, rel=CP_RTOL)
        assert r.upper == pytest.approx(upper, rel=CP_RTOL)


@pytest.mark.parametrize("n", [1, 10, 59, 300, 5000])
def test_clopper_pearson_no_exceedance(n):
    """Oracle: with no exceedance in n samples the one-sided upper bound is 1 - (1 - c)^(1/n)
    (about 3/n at 95 %, the 'rule of three'), the two-sided one 1 - ((1 - c)/2)^(1/n)."""
    r = st.exceedance_probability(np.zeros(n), 0.5, 0.95)
    assert r.upper == pytest.approx(1 - 0.05 ** (1 / n), rel=CP_RTOL)
    assert r.interval == (0.0, pytest.approx(1 - 0.025 ** (1 / n), rel=CP_RTOL))


def test_clopper_pearson_textbook_value():
    """Oracle: the textbook example, 1 exceedance in 10 at 95 %: (0.0025, 0.4450) to 4 decimals."""
    r = st.exceedance_probability(_indicator_sample(1, 10), 0.5, 0.95)
    assert round(r.interval[0], 4) == 0.0025 and round(r.interval[1], 4) == 0.4450


def test_clopper_pearson_coverage_by_exact_enumeration():
    """Oracle: the definition of an exact interval, enumerated: for every P on a grid, the sum of
    Binomial(n, P) probabilities of the counts whose bound covers P is at least c."""
    n, c = 40, 0.9
    results = [st.exceedance_probability(_indicator_sample(k, n), 0.5, c) for k in range(n + 1)]
    upper = np.array([r.upper for r in results])
    low = np.array([r.interval[0] for r in results])
    high = np.array([r.interval[1] for r in results])
    for p in np.linspace(0.001, 0.999, 400):
        pmf = stats.binom.pmf(np.arange(n + 1), n, p)
        assert pmf[upper >= p].sum() >= c - 1e-12
        assert pmf[(low <= p) & (p <= high)].sum() >= c - 1e-12


def test_both_sign_off_routes_agree():
    """Oracle: an identity. 'x_q <= tol at confidence c' from order statistics (upper bound <= tol)
    holds exactly when the Clopper-Pearson upper bound of P(x > tol) is <= 1 - q, for every
    tolerance: both invert the same binomial."""
    rng = np.random.default_rng(11)
    x = rng.gamma(2.0, size=1500)
    bound = st.percentile_bound(x, 0.99, 0.9)
    s = np.sort(x)
    tolerances = np.concatenate([s[-40:], (s[-41:-1] + s[-40:]) / 2])
    for tol in tolerances:
        e = st.exceedance_probability(x, tol, 0.9)
        assert (bound.upper <= tol) == (e.upper <= 1 - 0.99), tol


# --- grouped Sobol' indices --------------------------------------------------------------------

def _ishigami_indices(a=7.0, b=0.1):
    """Analytic first-order and total indices of the Ishigami function on [-pi, pi]^3
    (Ishigami & Homma 1990; Saltelli et al., Global Sensitivity Analysis: The Primer, 2008)."""
    pi4, pi8 = math.pi**4, math.pi**8
    v = a**2 / 8 + b * pi4 / 5 + b**2 * pi8 / 18 + 0.5
    v1 = 0.5 * (1 + b * pi4 / 5) ** 2
    v2 = a**2 / 8
    v13 = 8 * b**2 * pi8 / 225
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def _ishigami(x):
    return np.sin(x[..., 0]) + 7 * np.sin(x[..., 1]) ** 2 + 0.1 * x[..., 2] ** 4 * np.sin(x[..., 0])


def test_ishigami_ungrouped():
    """Oracle: the Ishigami function's analytic indices (S = 0.314, 0.442, 0;
    S_T = 0.558, 0.442, 0.244), each input its own group."""
    design = se.saltelli_design(ISHIGAMI_N, {"x1": [0], "x2": [1], "x3": [2]}, seed=42)
    y = _ishigami(-math.pi + 2 * math.pi * design.points())
    r = se.sobol_group_indices(*design.split(y), names=design.names)
    first, total = _ishigami_indices()
    np.testing.assert_allclose(r.first_order, first, atol=ISHIGAMI_TOL)
    np.testing.assert_allclose(r.total_order, total, atol=ISHIGAMI_TOL)
    assert r.names == ("x1", "x2", "x3")


def test_grouped_magnitude_and_azimuth_linear_sigma_squared():
    """Oracle: analytic indices of sigma^2 = |a1 x1 e^{i phi1} + a2 x2 e^{i phi2}|^2 with x_i
    uniform on [0, m_i], phi_i uniform, grouped as (x1, phi1) and (x2, phi2):
    V_i = a_i^4 Var(x_i^2) = a_i^4 4 m_i^4 / 45, interaction V_12 = 2 a1^2 a2^2 E[x1^2] E[x2^2]
    (the cross term's cos^2 averages 1/2), S_i = V_i / V, S_Ti = (V_i + V_12) / V."""
    a1, m1, a2, m2 = 1.0, 1.0, 1.5, 0.8
    v1, v2 = a1**4 * 4 * m1**4 / 45, a2**4 * 4 * m2**4 / 45
    v12 = 2 * a1**2 * a2**2 * (m1**2 / 3) * (m2**2 / 3)
    v = v1 + v2 + v12
    design = se.saltelli_design(GROUPED_N, {"delta": (0, 1), "epsilon": (2, 3)}, seed=3)
    u = design.points()
    z = (a1 * m1 * u[:, 0] * np.exp(2j * np.pi * u[:, 1])
         + a2 * m2 * u[:, 2] * np.exp(2j * np.pi * u[:, 3]))
    r = se.sobol_group_indices(*design.split(np.abs(z) ** 2), names=design.names)
    np.testing.assert_allclose(r.first_order, [v1 / v, v2 / v], atol=GROUPED_FIRST_TOL)
    np.testing.assert_allclose(r.total_order, [(v1 + v12) / v, (v2 + v12) / v],
                               atol=GROUPED_TOTAL_TOL)
    assert r.variance == pytest.approx(v, rel=0.02)


def test_grouped_additive_where_single_inputs_explain_nothing():
    """Oracle: f = x1 x2 + x3 with x uniform on [-1, 1]: Var(x1 x2) = 1/9, Var(x3) = 1/3, so the
    group (x1, x2) has S = S_T = 1/4 and x3 has 3/4, while x1 alone has S = 0 (E[x1 x2 | x1] = 0)
    and S_T = 1/4: grouping is what sees the pair."""
    def f(u):
        x = 2 * u - 1
        return x[:, 0] * x[:, 1] + x[:, 2]

    grouped = se.saltelli_design(2**13, {"pair": (0, 1), "x3": (2,)}, seed=8)
    r = se.sobol_group_indices(*grouped.split(f(grouped.points())))
    np.testing.assert_allclose(r.first_order, [0.25, 0.75], atol=0.02)
    np.testing.assert_allclose(r.total_order, [0.25, 0.75], atol=0.02)
    single = se.saltelli_design(2**13, {"x1": (0,), "x2": (1,), "x3": (2,)}, seed=8)
    s = se.sobol_group_indices(*single.split(f(single.points())))
    np.testing.assert_allclose(s.first_order, [0.0, 0.0, 0.75], atol=0.02)
    np.testing.assert_allclose(s.total_order, [0.25, 0.25, 0.75], atol=0.02)


def test_agrees_with_scipy_sobol_indices_on_its_own_design():
    """Oracle: scipy.stats.sobol_indices(func=callable, dists=...) drawing its own A, B and AB
    (same seed, so the same scrambled Sobol' points) on a non-uniform ungrouped case."""
    dists = [stats.norm(1.0, 0.2), stats.uniform(0.0, 2 * math.pi), stats.expon(scale=0.5)]

    def model(x):  # x: (d, n), scipy's layout
        return x[0] * np.cos(x[1]) + x[2] ** 2 * x[0]

    n, seed = 2**10, 123
    ref = stats.sobol_indices(func=model, n=n, dists=dists, rng=seed)
    design = se.saltelli_design(n, {"a": [0], "b": [1], "c": [2]}, seed=seed)
    x = np.column_stack([dist.ppf(design.points()[:, j]) for j, dist in enumerate(dists)])
    r = se.sobol_group_indices(*design.split(model(x.T)))
    np.testing.assert_allclose(r.first_order, ref.first_order, rtol=0, atol=SAME_ESTIMATOR_TOL)
    np.testing.assert_allclose(r.total_order, ref.total_order, rtol=0, atol=SAME_ESTIMATOR_TOL)


def test_bootstrap_intervals_bracket_the_analytic_indices():
    """Oracle: the analytic indices of f = x1 + 2 x2 with x uniform (S = 1/5, 4/5, no interaction)
    lie inside seeded 95 % bootstrap intervals, which are reproducible with the seed."""
    design = se.saltelli_design(2**10, {"x1": (0,), "x2": (1,)}, seed=4)
    u = design.points()
    outputs = design.split(u[:, 0] + 2 * u[:, 1])
    r = se.sobol_group_indices(*outputs, names=design.names, confidence=0.95, n_resamples=300,
                               seed=9)
    for interval in (r.first_order_interval, r.total_order_interval):
        assert np.all(interval[:, 0] <= [0.2, 0.8]) and np.all([0.2, 0.8] <= interval[:, 1])
    again = se.sobol_group_indices(*outputs, confidence=0.95, n_resamples=300, seed=9)
    np.testing.assert_array_equal(again.total_order_interval, r.total_order_interval)
    assert set(r.to_dict()["groups"]["x1"]) >= {"first_order_interval", "total_order_interval"}


def test_saltelli_design_structure_with_user_sampler():
    """Oracle: the definition of the design: AB[g] equals B on group g's columns and A elsewhere;
    A and B are the two halves of one draw of the user's sampler."""
    rng = np.random.default_rng(0)
    draws = []

    def sampler(n, dim):
        draws.append((n, dim))
        return rng.random((n, dim))

    groups = {"delta": (0, 3), "offset": (1, 2), "rate": (4,)}
    d = se.saltelli_design(16, groups, sampler=sampler)
    assert draws == [(16, 10)] and d.A.shape == (16, 5) and d.AB.shape == (3, 16, 5)
    for g, cols in enumerate(groups.values()):
        others = [j for j in range(5) if j not in cols]
        np.testing.assert_array_equal(d.AB[g][:, list(cols)], d.B[:, list(cols)])
        np.testing.assert_array_equal(d.AB[g][:, others], d.A[:, others])
    f_A, f_B, f_AB = d.split(d.points()[:, 0])
    np.testing.assert_array_equal(f_A, d.A[:, 0])
    np.testing.assert_array_equal(f_AB[1], d.AB[1][:, 0])
    assert not d.A.flags.writeable


# --- the linear surrogate's shares -------------------------------------------------------------

def test_linear_shares_exact_values():
    """Oracle: hand arithmetic. |3 + 4i|^2 * 1 = 25 and 1^2 * 2 = 2: E[sigma^2] = 27."""
    r = se.linear_sigma_shares([3 + 4j, 1.0], [1.0, 2.0], names=["delta", "epsilon"])
    np.testing.assert_allclose(r.contributions, [25.0, 2.0])
    assert r.mean_square == 27.0 and r.rms == math.sqrt(27.0)
    np.testing.assert_allclose(r.shares, [25 / 27, 2 / 27])


def test_linear_mean_square_by_simulation():
    """Oracle: simulation of sigma = |sum G_i x_i e^{i phi_i}| with independent uniform azimuths
    and correlated magnitudes: its mean square matches sum |G_i|^2 E[x_i^2] within 4 standard
    errors (the cross terms vanish)."""
    rng = np.random.default_rng(17)
    N = 400_000
    gains = np.array([0.8 * np.exp(0.3j), 1.7 * np.exp(-2.0j), 0.4j])
    u = rng.random(N)
    x = np.column_stack([0.1 * u, 0.05 * (u + rng.random(N)), rng.normal(0.0, 0.2, N)])
    phi = rng.uniform(0, 2 * np.pi, size=(N, 3))
    sigma2 = np.abs((gains * x * np.exp(1j * phi)).sum(axis=1)) ** 2
    second = np.array([0.01 / 3, 0.0025 * (1 / 3 + 1 / 2 + 1 / 3), 0.04])  # E[x^2] in closed form
    r = se.linear_sigma_shares(gains, second)
    assert abs(sigma2.mean() - r.mean_square) <= 4 * sigma2.std() / math.sqrt(N)
    assert r.shares.sum() == pytest.approx(1.0, rel=1e-15)


# --- bad arguments -----------------------------------------------------------------------------

@pytest.mark.parametrize("probability", [0, 1, 99, 150, -0.1, float("nan"), "high", True])
def test_bad_probability(probability):
    """Oracle: the rule probability in (0, 1), numbers only; the message names it, and a level
    given in percent (99) is answered with its fraction."""
    for call in (lambda: st.percentile_bound([1.0, 2.0, 3.0], probability, 0.9),
                 lambda: st.wilks_sample_size(probability, 0.9),
                 lambda: st.bound_order_statistic(10, probability, 0.9)):
        with pytest.raises(SpinoptError, match="probability"):
            call()
    if probability == 99:
        with pytest.raises(SpinoptError, match=r"0\.99 for 99 %"):
            st.bound_order_statistic(10, probability, 0.9)


@pytest.mark.parametrize("confidence", [0, 1, 90, -0.1, float("inf")])
def test_bad_confidence(confidence):
    """Oracle: the rule confidence in (0, 1); a percent value is answered with the fraction."""
    for call in (lambda: st.percentile_bound([1.0, 2.0], 0.99, confidence),
                 lambda: st.exceedance_probability([1.0, 2.0], 1.5, confidence),
                 lambda: st.bound_order_statistic(10, 0.99, confidence),
                 lambda: st.wilks_sample_size(0.99, confidence)):
        with pytest.raises(SpinoptError, match="confidence"):
            call()
    if confidence == 90:
        with pytest.raises(SpinoptError, match=r"0\.9 for 90 %"):
            st.wilks_sample_size(0.99, confidence)


@pytest.mark.parametrize("values, message", [
    ([], "empty"), ([np.nan, np.nan], "all 2 samples are NaN"), ([[1.0, 2.0]], "1-D"),
    ([1.0, np.inf], "NaN, not inf"), (["a"], "numbers"),
])
def test_bad_samples(values, message):
    """Oracle: the rules for a sample (1-D, non-empty, not all NaN, inf is not a failure mark)."""
    for call in (lambda: st.summarize(values), lambda: st.percentile_bound(values, 0.99, 0.9),
                 lambda: st.exceedance_probability(values, 1.0, 0.9)):
        with pytest.raises(SpinoptError, match=message):
            call()


def test_bad_options_and_counts():
    """Oracle: the closed option sets list their choices; counts must be whole numbers >= 1 (the
    project's one set of argument checks, spinopt.checks)."""
    with pytest.raises(SpinoptError, match="failed: must be one of exclude, worst; got 'drop'"):
        st.percentile_bound([1.0], 0.5, 0.5, failed="drop")
    with pytest.raises(SpinoptError, match="side: must be one of upper, lower"):
        st.bound_order_statistic(10, 0.5, 0.5, side="both")
    with pytest.raises(SpinoptError, match="rank: must be a whole number >= 1; got 0"):
        st.wilks_sample_size(0.99, 0.9, 0)
    with pytest.raises(SpinoptError, match="whole number"):
        st.bound_order_statistic(10.5, 0.5, 0.5)
    with pytest.raises(SpinoptError, match="tolerance"):
        st.exceedance_probability([1.0], float("nan"), 0.5)


def test_bad_sobol_arguments():
    """Oracle: the rules of the design (power-of-two n, a partition of the columns into >= 2
    groups, sampler or seed) and of the outputs (finite, matching shapes)."""
    with pytest.raises(SpinoptError, match="power of two.*use 512 or 1024"):
        se.saltelli_design(1000, {"a": [0], "b": [1]})
    with pytest.raises(SpinoptError, match="column 1 is in groups 'a' and 'b'"):
        se.saltelli_design(8, {"a": [0, 1], "b": [1, 2]})
    with pytest.raises(SpinoptError, match=r"columns \[1\] belong to no group"):
        se.saltelli_design(8, {"a": [0], "b": [2]})
    with pytest.raises(SpinoptError, match="at least two group"):
        se.saltelli_design(8, {"a": [0, 1]})
    with pytest.raises(SpinoptError, match="not both"):
        se.saltelli_design(8, {"a": [0], "b": [1]}, sampler=lambda n, d: np.zeros((n, d)), seed=1)
    with pytest.raises(SpinoptError, match="returned shape"):
        se.saltelli_design(8, {"a": [0], "b": [1]}, sampler=lambda n, d: np.zeros((n, d + 1)))
    f = np.ones(8)
    with pytest.raises(SpinoptError, match="f_AB holds 1 non-finite"):
        se.sobol_group_indices(f, f, np.array([f, np.r_[f[:-1], np.nan]]))
    with pytest.raises(SpinoptError, match="power of two"):
        se.sobol_group_indices(f[:6], f[:6], np.ones((2, 6)))
    with pytest.raises(SpinoptError, match="n_groups >= 2"):
        se.sobol_group_indices(f, f, np.ones((1, 8)))
    with pytest.raises(SpinoptError, match="names has 3 entries"):
        se.sobol_group_indices(f, f, np.ones((2, 8)), names=["a", "b", "c"])


def test_bad_linear_share_arguments():
    """Oracle: the rules E[x^2] >= 0, matching lengths, and a non-zero E[sigma^2]."""
    with pytest.raises(SpinoptError, match="negative"):
        se.linear_sigma_shares([1.0, 1.0], [1.0, -1.0])
    with pytest.raises(SpinoptError, match="same non-zero length"):
        se.linear_sigma_shares([1.0, 1.0], [1.0])
    with pytest.raises(SpinoptError, match="zero"):
        se.linear_sigma_shares([0.0, 1.0], [1.0, 0.0])
