"""The dispersions and monte_carlo sections of problem files (spinopt.dispersions).

Oracles: scipy.stats (an independent implementation of each distribution's inverse CDF and
moments); exact unit conversions (the same file in deg and rad, mm and in gives the same SI
samples); the rule each bad input breaks, through the command line (exit 2, the message, no
traceback).
"""

import math
import subprocess
import sys

import numpy as np
import pytest
import yaml
from scipy import stats

from builders import SCOUT_YAML
from spinopt.cli import main
from spinopt.dispersions import Distribution, parse_percent
from spinopt.errors import ProblemError
from spinopt.montecarlo.sampling import Sampler
from spinopt.problem import problem_from_dict
from spinopt.yaml_reader import read_yaml_file

DEG = math.pi / 180
INCH = 0.0254

BASE = SCOUT_YAML

# The brief's example section, in degrees and millimetres.
EXAMPLE = """
dispersions:
  thrust_misalignment: {distribution: rayleigh, scale: 0.05 deg}
  thrust_offset: {distribution: uniform, low: 0 mm, high: 1 mm, azimuth: {distribution: uniform, low: 0 deg, high: 90 deg}}
  principal_axis_misalignment: {distribution: normal, mean: 0.03 deg, std: 0.01 deg, truncate: [0 deg, 0.1 deg]}
  initial_pitch_rate: {distribution: rayleigh, scale: 0.3 deg/s}
  spin_rate: {distribution: normal, std: 2 %}
  thrust: {distribution: normal, std: 1 %}
  burn_time: {distribution: normal, std: 0.5 %}
  mass: {distribution: normal, std: 0.3 %}
monte_carlo: {samples: 10000, seed: 1, model: sixdof, percentile: 99.73 %, confidence: 90 %}
"""
# The same in radians and inches (exact factors: 1 deg = pi/180 rad, 1 in = 25.4 mm).
EXAMPLE_RAD_IN = f"""
dispersions:
  thrust_misalignment: {{distribution: rayleigh, scale: {0.05 * DEG!r} rad}}
  thrust_offset: {{distribution: uniform, low: 0 in, high: {1e-3 / INCH!r} in, azimuth: {{distribution: uniform, low: 0 rad, high: {math.pi / 2!r} rad}}}}
  principal_axis_misalignment: {{distribution: normal, mean: {0.03 * DEG!r} rad, std: {0.01 * DEG!r} rad, truncate: [0 rad, {0.1 * DEG!r} rad]}}
  initial_pitch_rate: {{distribution: rayleigh, scale: {0.3 * DEG!r} rad/s}}
  spin_rate: {{distribution: normal, std: 2 %}}
  thrust: {{distribution: normal, std: 1 %}}
  burn_time: {{distribution: normal, std: 0.5 %}}
  mass: {{distribution: normal, std: 0.3 %}}
"""


def load(text: str, path="test.yaml"):
    return problem_from_dict(yaml.safe_load(BASE + text), path)


def test_example_section_reads_to_si():
    """Oracle: exact unit conversions of the brief's example (deg -> rad, mm -> m, % -> factor)."""
    p = load(EXAMPLE)
    d = p.dispersions
    assert d.thrust_misalignment.magnitude == Distribution("rayleigh", scale=0.05 * DEG)
    assert d.thrust_misalignment.azimuth.is_uniform_turn
    assert d.thrust_offset.magnitude.kind == "uniform" and d.thrust_offset.magnitude.high == pytest.approx(1e-3)
    assert d.thrust_offset.azimuth.high == pytest.approx(math.pi / 2)
    eps = d.principal_axis_misalignment.magnitude
    assert (eps.mean, eps.std) == pytest.approx((0.03 * DEG, 0.01 * DEG))
    assert eps.truncate == pytest.approx((0.0, 0.1 * DEG))
    assert d.spin_rate == Distribution("normal", mean=1.0, std=0.02)
    assert d.vehicle_names == ("thrust", "mass", "burn_time")
    mc = p.monte_carlo
    assert (mc.samples, mc.seed, mc.model, mc.probability, mc.confidence) == (10000, 1, "sixdof", 99.73 / 100, 0.9)


def test_same_dispersions_in_other_units_give_the_same_samples():
    """Invariant: the same file in rad and in (instead of deg and mm) draws the same SI samples."""
    a = Sampler(load(EXAMPLE), 3).draw(0, 2000)
    b = Sampler(load(EXAMPLE_RAD_IN), 3).draw(0, 2000)
    for x, y in ((a.magnitudes, b.magnitudes), (a.azimuths, b.azimuths), (a.scales, b.scales),
                 (a.spin_factor, b.spin_factor)):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=0)


@pytest.mark.parametrize("dist,reference", [
    (Distribution("normal", mean=0.3, std=0.1), stats.norm(0.3, 0.1)),
    (Distribution("normal", mean=0.3, std=0.1, truncate=(0.0, 0.4)), stats.truncnorm(-3.0, 1.0, 0.3, 0.1)),
    (Distribution("normal", mean=0.0, std=1.0, truncate=(2.0, 6.0)), stats.truncnorm(2.0, 6.0)),
    (Distribution("uniform", low=0.1, high=0.7), stats.uniform(0.1, 0.6)),
    (Distribution("rayleigh", scale=0.05), stats.rayleigh(scale=0.05)),
    (Distribution("lognormal", median=0.02, log_std=0.4), stats.lognorm(0.4, scale=0.02)),
])
def test_inverse_cdf_and_moments_match_scipy(dist, reference):
    """Oracle: scipy.stats' own inverse CDFs and moments of the same distributions."""
    u = np.array([1e-9, 1e-4, 0.1, 0.37, 0.5, 0.9, 1 - 1e-6])
    np.testing.assert_allclose(dist.ppf(u), reference.ppf(u), rtol=1e-9, atol=1e-14)
    mean, second = dist.moments()
    assert mean == pytest.approx(reference.mean(), rel=1e-10)
    assert second == pytest.approx(reference.moment(2), rel=1e-10)


def test_percent_parsing():
    """Oracle: the definition of a percentage; a bare number is ambiguous and refused."""
    assert parse_percent("2 %") == pytest.approx(0.02)
    assert parse_percent("-1.5%") == pytest.approx(-0.015)
    assert parse_percent("99.73 %") == pytest.approx(0.9973)
    assert parse_percent(0) == 0.0
    for bad in (0.02, "2", "2 deg", "2 %%", True, "two %"):
        with pytest.raises(ProblemError):
            parse_percent(bad, path="f.yaml", key="k")


def test_scaled_dispersion_scales_every_magnitude():
    """Oracle: a scale family: the distribution of k x has each parameter with a unit times k."""
    d = Distribution("normal", mean=0.3, std=0.1, truncate=(0.0, 0.4))
    u = np.linspace(0.01, 0.99, 9)
    np.testing.assert_allclose(d.scaled(2.5).ppf(u), 2.5 * d.ppf(u), rtol=1e-14)
    assert d.scaled(2.5).moments()[1] == pytest.approx(6.25 * d.moments()[1])


GOOD_MC = "\nmonte_carlo: {samples: 100}\n"
DESIGN = "\ndesign: {find: min_spin_rate, pointing_tolerance: 0.5 deg, combine: probability, probability: 99 %}\n"
TM = "thrust_misalignment"

# (the YAML added to BASE, the message expected on stderr)
BAD = [
    ("dispersions: {thrust_misalignmen: {distribution: rayleigh, scale: 0.05 deg}}",
     r'dispersions\.thrust_misalignmen: unknown key "thrust_misalignmen" \(did you mean "thrust_misalignment"\?\)'),
    (f"dispersions: {{{TM}: {{distribution: normla, mean: 1 deg, std: 1 deg}}}}",
     r'dispersions\.thrust_misalignment\.distribution: must be one of .*got "normla" \(did you mean "normal"\?\)'),
    (f"dispersions: {{{TM}: {{scale: 0.05 deg}}}}",
     r'dispersions\.thrust_misalignment\.distribution: missing required key "distribution"'),
    (f"dispersions: {{{TM}: {{distribution: normal, mean: 0.3 deg, sdt: 0.01 deg}}}}",
     r'dispersions\.thrust_misalignment\.sdt: unknown key "sdt" \(did you mean "std"\?\)'),
    (f"dispersions: {{{TM}: {{distribution: normal, mean: 0.3 deg}}}}",
     r'dispersions\.thrust_misalignment\.std: missing required key "std"'),
    (f"dispersions: {{{TM}: {{distribution: normal, mean: 0.3 deg, std: 0 deg}}}}",
     r"dispersions\.thrust_misalignment\.std: a standard deviation must be positive, got 0 deg"),
    (f"dispersions: {{{TM}: {{distribution: uniform, low: 0.2 deg, high: 0.1 deg}}}}",
     r"dispersions\.thrust_misalignment\.high: needs low < high; got low 0\.2 deg, high 0\.1 deg"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05 deg, azimuth: 10 deg}}}}",
     r"dispersions\.thrust_misalignment\.azimuth: a rayleigh magnitude .* uniform by construction"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05}}}}",
     r"dispersions\.thrust_misalignment\.scale: 0\.05 needs a unit"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05 mm}}}}",
     r"dispersions\.thrust_misalignment\.scale: expected an angle .*got \"0\.05 mm\" \(a length\)"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 5 %}}}}",
     r"dispersions\.thrust_misalignment\.scale: \"5 %\""),
    (f"dispersions: {{{TM}: {{distribution: normal, mean: 0.01 deg, std: 0.01 deg}}}}",
     r"dispersions\.thrust_misalignment: the magnitude reaches -0\.04 deg at 5 standard deviations .* "
     r"cannot be negative .* add truncate"),
    (f"dispersions: {{{TM}: {{distribution: uniform, low: 1 deg, high: 12 deg}}}}",
     r"dispersions\.thrust_misalignment: the magnitude reaches 12 deg at its bound, not below 10 deg"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 2 deg}}}}",
     r"dispersions\.thrust_misalignment: the magnitude reaches 10\.9\d* deg at 5 standard deviations"),
    (f"dispersions: {{{TM}: {{distribution: normal, mean: 1 deg, std: 0.5 deg, truncate: [0 deg, 11 deg]}}}}",
     r"dispersions\.thrust_misalignment\.truncate: its high end 11 deg is not below 10 deg: the "
     r"truncation must lie inside the small-angle limit"),
    (f"dispersions: {{{TM}: {{distribution: normal, mean: 1 deg, std: 3 deg, truncate: [-1 deg, 9 deg]}}}}",
     r"dispersions\.thrust_misalignment\.truncate: its low end -1 deg is negative"),
    (f"dispersions: {{{TM}: {{distribution: normal, mean: 9 deg, std: 3 deg}}}}",
     r"dispersions\.thrust_misalignment: the magnitude reaches -6 deg"),
    ("dispersions: {mass: {distribution: normal, std: 40 %, truncate: [-100 %, 10 %]}}",
     r"dispersions\.mass\.truncate: its low end -100 % would make the mass zero or negative"),
    (f"dispersions: {{{TM}: {{distribution: normal, mean: 1 deg, std: 0.1 deg, truncate: [0 deg]}}}}",
     r"dispersions\.thrust_misalignment\.truncate: must be a pair \[low, high\]"),
    (f"dispersions: {{{TM}: {{distribution: normal, mean: 1 deg, std: 0.1 deg, truncate: [2 deg, 1 deg]}}}}",
     r"dispersions\.thrust_misalignment\.truncate: needs low < high; got \[2 deg, 1 deg\]"),
    (f"dispersions: {{{TM}: {{distribution: normal, mean: 1 deg, std: 0.01 deg, truncate: [5 deg, 6 deg]}}}}",
     r"dispersions\.thrust_misalignment\.truncate: \[5 deg, 6 deg\] keeps a probability of 0 .* move it toward the mean"),
    (f"dispersions: {{{TM}: {{distribution: lognormal, median: 0.1 deg, log_std: 0}}}}",
     r"dispersions\.thrust_misalignment\.log_std: must be a plain number > 0; got 0"),
    (f"dispersions: {{{TM}: {{distribution: fixed, value: 0.1 deg, azimuth: {{distribution: uniform, low: 0 deg, high: 400 deg}}}}}}",
     r"dispersions\.thrust_misalignment\.azimuth\.high: the range 0 deg to 400 deg is more than a turn"),
    (f"dispersions: {{{TM}: {{distribution: fixed, value: 0.1 deg, azimuth: {{distribution: normal, mean: 0 deg, std: 0 deg}}}}}}",
     r"dispersions\.thrust_misalignment\.azimuth\.std: a standard deviation must be positive"),
    (f"dispersions: {{{TM}: {{distribution: fixed, value: 0.1 deg, azimuth: {{distribution: rayleigh, scale: 1 deg}}}}}}",
     r"dispersions\.thrust_misalignment\.azimuth\.distribution: rayleigh does not apply here; use one of uniform, normal, fixed"),
    ("dispersions: {mass: {distribution: normal, std: 0.3}}",
     r'dispersions\.mass\.std: 0\.3 needs a %: write it in percent, e\.g\. "30 %"'),
    ("dispersions: {mass: {distribution: normal, std: 3 kg}}",
     r'dispersions\.mass\.std: "3 kg": write this in percent .* a unit is not allowed here'),
    ("dispersions: {mass: {distribution: normal, std: 30 %}}",
     r"dispersions\.mass: the mass factor reaches -0\.5 \(a change of -150 %\) at 5 standard deviations .*: "
     r"the mass would not be positive"),
    ("dispersions: {transverse_inertia: {distribution: uniform, low: -120 %, high: 10 %}}",
     r"dispersions\.transverse_inertia: the transverse inertia factor reaches -0\.2 .* at its bound"),
    ("dispersions: {thrust: {distribution: rayleigh, scale: 1 %}}",
     r"dispersions\.thrust\.distribution: rayleigh does not apply here; use one of normal, uniform, lognormal"),
    ("dispersions: {spin_rate: {distribution: fixed, value: 2 %}}",
     r"dispersions\.spin_rate\.distribution: fixed does not apply here"),
    ("dispersions: {spin_rate: {distribution: normal, std: 2 %, truncate: [1 %, -1 %]}}",
     r"dispersions\.spin_rate\.truncate: needs low < high; got \[1 %, -1 %\]"),
    ("dispersions: {}", r"dispersions: is empty; give at least one dispersed input"),
    ("dispersions: [1, 2]", r"dispersions: must be a mapping with keys"),
    (f"dispersions: {{{TM}: 0.1 deg}}", r"dispersions\.thrust_misalignment: must be a mapping with a distribution"),
    ("monte_carlo: {samples: 100}", r"monte_carlo: needs a dispersions section"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05 deg}}}}\nmonte_carlo: {{samples: 0}}",
     r"monte_carlo\.samples: must be a whole number >= 1; got 0"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05 deg}}}}\nmonte_carlo: {{seed: -1}}",
     r"monte_carlo\.seed: must be a whole number >= 0; got -1"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05 deg}}}}\nmonte_carlo: {{model: r111}}",
     r'monte_carlo\.model: must be one of sixdof, linear, r110; got "r111"'),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05 deg}}}}\nmonte_carlo: {{percentile: 100 %}}",
     r"monte_carlo\.percentile: must be strictly between 0 % and 100 %; got 100 %"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05 deg}}}}\nmonte_carlo: {{confidence: 0.9}}",
     r'monte_carlo\.confidence: 0\.9 needs a %'),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05 deg}}}}\nmonte_carlo: {{sample: 10}}",
     r'monte_carlo\.sample: unknown key "sample" \(did you mean "samples"\?\)'),
    (DESIGN, r"design\.combine: probability needs a dispersions section"),
    ("design: {find: min_spin_rate, pointing_tolerance: 0.5 deg, combine: probability}",
     r"design\.probability: combine: probability needs the probability"),
    ("design: {find: min_spin_rate, pointing_tolerance: 0.5 deg, probability: 99 %}",
     r"design\.probability: applies to combine: probability only \(combine is worst_case\)"),
    ("design: {find: min_spin_rate, pointing_tolerance: 0.5 deg, combine: probability, probability: 100 %}",
     r"design\.probability: must be strictly between 0 % and 100 %"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05 deg}}}}\n"
     "design: {find: spin_and_budget, pointing_tolerance: 0.5 deg, combine: probability, probability: 99 %, "
     "budget: {thrust_misalignment: {weight: 1}}}",
     r"design\.find: spin_and_budget is not available with combine: probability"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05 deg}}}}\n"
     "design: {find: budget, pointing_tolerance: 0.5 deg, combine: probability, probability: 99 %, "
     "budget: {thrust_offset: {weight: 1}}}",
     r"design\.budget\.thrust_offset: thrust_offset has no entry in dispersions"),
    (f"dispersions: {{{TM}: {{distribution: rayleigh, scale: 0.05 deg}}}}\n"
     "design: {find: budget, pointing_tolerance: 0.5 deg, combine: probability, probability: 99 %, "
     "budget: {thrust_misalignment: {max: 1 deg}}}",
     r"design\.budget\.thrust_misalignment: with combine: probability a budget item takes only a weight"),
]


@pytest.mark.parametrize("text,message", BAD, ids=[f"rule{i}" for i in range(len(BAD))])
def test_bad_dispersions_exit_2_with_the_rule(tmp_path, capsys, text, message):
    """Oracle: the rule each input breaks, named with the file, the key, the value and the fix,
    through the command line (exit 2)."""
    path = tmp_path / "bad.yaml"
    path.write_text(BASE + text + "\n")
    assert main(["montecarlo", str(path), "--plan"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"spinopt: error: {path}: ")
    assert "Traceback" not in err
    import re

    assert re.search(message, err), err


def test_bad_dispersion_has_no_traceback_from_the_console_script(tmp_path):
    """Oracle: the command-line contract (exit 2, one message line, no traceback) in a real process."""
    path = tmp_path / "bad.yaml"
    path.write_text(BASE + "dispersions: {mass: {distribution: normal, std: 30 %}}\n")
    proc = subprocess.run([sys.executable, "-m", "spinopt.cli", "montecarlo", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "the mass would not be positive" in proc.stderr


def test_principal_axis_dispersion_past_the_inertia_limit_is_warned():
    """Oracle: the vehicle's exact inertia limit (4.65 deg on the Scout-like stage, problems/README.md)."""
    p = load("dispersions: {principal_axis_misalignment: {distribution: uniform, low: 0 deg, high: 6 deg}}")
    assert any("above the 4.65 deg this vehicle's inertia allows" in w for w in p.warnings)
    q = load("dispersions: {principal_axis_misalignment: {distribution: uniform, low: 0 deg, high: 4 deg}}")
    assert not any("inertia allows" in w for w in q.warnings)


def test_example_files_load(problems_dir):
    """Oracle: the documented example files satisfy every rule."""
    for name in ("scout_monte_carlo.yaml", "scout_probabilistic.yaml"):
        data = read_yaml_file(problems_dir / name)
        p = problem_from_dict(data, name)
        assert p.dispersions is not None
