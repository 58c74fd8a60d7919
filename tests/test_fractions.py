"""Probabilities are fractions inside the Python API and its results; percent is made in one place
(``spinopt.text.percent``, ``from_percent``, ``percent_text``) where a number leaves for a file, a
text or the JSON.

Oracles: ``scipy.stats.binom`` directly for the order statistic at a fraction (the defining
inequalities, not the module's own search); the file reader's arithmetic (``float(text) / 100``)
for the round trip; the JSON keys that are in percent today, against the file's own percentages.
"""

import warnings

import numpy as np
import pytest
from scipy import stats

import spinopt
from spinopt.dispersions import parse_percent
from spinopt.montecarlo import monte_carlo
from spinopt.montecarlo import statistics as st
from spinopt.montecarlo.order_statistics import bound_order_statistic, wilks_sample_size
from spinopt.text import format_percent, from_percent, percent, percent_text


@pytest.mark.parametrize("n", [10, 230, 852, 5000])
@pytest.mark.parametrize("probability", [0.00135, 0.5, 0.9, 0.99, 0.9973, 0.99865])
@pytest.mark.parametrize("confidence", [0.5, 0.9, 0.95])
def test_the_order_statistic_at_a_fraction_is_scipy_s_binomial_bound(n, probability, confidence):
    """Oracle: scipy.stats.binom's cdf over every rank at once. The upper bound is the smallest k
    with P(Binomial(n, q) <= k - 1) >= c, the lower the largest k with P(Binomial(n, q) >= k) >= c;
    no k: no bound. The probability is the fraction q itself."""
    k = np.arange(1, n + 1)
    up_ok = stats.binom.cdf(k - 1, n, probability) >= confidence
    lo_ok = stats.binom.sf(k - 1, n, probability) >= confidence
    upper = int(k[up_ok][0]) if up_ok.any() else None
    lower = int(k[lo_ok][-1]) if lo_ok.any() else None
    up = bound_order_statistic(n, probability, confidence, "upper")
    lo = bound_order_statistic(n, probability, confidence, "lower")
    assert (up.k, lo.k) == (upper, lower)
    assert up.probability == lo.probability == probability
    if upper is not None:
        assert up.coverage == stats.binom.cdf(upper - 1, n, probability)


def test_the_wilks_plan_at_a_fraction_is_the_closed_form():
    """Oracle: 1 - q^n >= c for the largest sample: the smallest n, by scipy's binomial."""
    for q, c in ((0.9973, 0.9), (0.99, 0.9), (0.95, 0.95)):
        n = np.arange(1, 2000)
        first = int(n[1 - q**n >= c][0])
        plan = wilks_sample_size(q, c)
        assert plan.n == first and plan.probability == q


@pytest.mark.parametrize("text", ["99.73", "90", "95", "99.9999999", "0.135", "99.865", "50", "2"])
def test_percent_round_trip_of_what_files_write(text):
    """Oracle: the file reader's own arithmetic. A percentage a file writes reads as
    float(text) / 100 (parse_percent uses from_percent), and percent of that fraction gives the
    written number back, bit for bit, so the JSON keeps the file's percentages; shown, it is the
    text again."""
    fraction = parse_percent(f"{text} %")
    assert fraction == from_percent(float(text)) == float(text) / 100
    assert percent(fraction) == float(text)
    assert percent_text(fraction) == format_percent(float(text))


def test_every_two_decimal_percentage_shows_as_written():
    """Invariant over 0.01 % to 99.99 %: the display of the fraction a file's percentage reads as
    is that percentage (percent and back may move the last bit; the text never does)."""
    for hundredths in range(1, 10_000):
        written = hundredths / 100
        assert float(percent_text(from_percent(written))) == written


def test_results_hold_fractions_and_their_json_keeps_percent(problems_dir):
    """Oracle: the file's 99.73 % and 90 %. The result and its statistics hold the fractions the
    file's text reads as; their reprs show the file's percentages, not a float's rounding tail;
    the JSON's percent keys are the file's numbers; the deprecated .percentile warns and gives
    the percent."""
    problem = spinopt.load_problem(problems_dir / "scout_monte_carlo.yaml")
    r = monte_carlo(problem, samples=1000, seed=2, model="linear", sensitivity=False)
    s = r.statistics
    read = float("99.73") / 100  # 0.9973000000000001, what the file's text reads as
    assert (r.probability, r.confidence, s.probability, s.confidence) == (read, 0.9, read, 0.9)
    assert s.bound.probability == s.bound.upper_order.probability == read
    assert "99.73th percentile" in repr(s) and "at 90 % confidence" in repr(s) and "0.9973" not in repr(s)
    d = r.to_dict()
    assert (d["percentile"], d["probability_percent"], d["confidence"], d["confidence_percent"]) == (
        99.73, 99.73, 90.0, 90.0)
    assert "99.73th percentile" in repr(r) and "at 90 %" in repr(r)
    with pytest.warns(DeprecationWarning, match=r"\.probability"):
        assert r.percentile == 99.73
    with pytest.warns(DeprecationWarning):
        assert s.percentile == 99.73


def test_a_fraction_given_in_the_api_is_used_as_given():
    """Reproducer: a probability of 0.9973 passed through percent and back reached the statistics
    as 0.9972999999999999 (100 * 0.9973 is 99.72999999999999). Oracle: the fraction itself."""
    x = np.random.default_rng(4).normal(size=2000)
    b = st.percentile_bound(x, 0.9973, 0.9)
    assert b.probability == 0.9973 and b.upper_order.probability == 0.9973
    assert b.estimate == np.quantile(x, 0.9973)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no deprecation on the fraction API
        assert st.wilks_sample_size(0.9973, 0.9).n == 852
