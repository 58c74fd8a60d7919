"""The problem-file boundary never misreads, crashes or hangs: every reproducer users hit, as a
regular test.

Oracles: the quantity grammar of problems/README.md (one decimal number, one unit expression),
with pint's reading of each near-miss written out where it differs (pint 0.25: "17,3 kN" is
173 kN, "1;2 kN" 2 kN, "17 300 N" 5100 N, "1.2.3 kN" 0.36 kN, "-" in U+2212 dropped, "17.3 k N"
the Boltzmann constant times a newton, "17.3 kN # note" 17.3 kN, "kN 17.3" 17.3 kN); exact
conversion factors by hand; the eigenvalues of the inertia tensor from numpy.linalg.eigvalsh on a
dense time grid (an independent method) and the closed-form 2x2 eigenvalues by hand; the
published specific impulse of the X-248 (about 255 s, problems/scout_like.yaml) for the Isp
formula; the same file in two encodings loading to the same Problem.
"""

import codecs
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from spinopt.errors import ProblemError
from spinopt.problem import MAX_TABLE_ROWS, Problem, load_problem, problem_from_dict
from spinopt.units import ECHO_CHARS, MAX_QUANTITY_CHARS, echo, parse_quantity
from spinopt.vehicle import (Disturbances, Profile, Vehicle, inertia_is_physical, inertia_violation,
                             max_principal_axis_misalignment)
from spinopt.yaml_reader import MAX_DEPTH, MAX_FILE_BYTES, MAX_NODES

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SCOUT_TEXT = (PROBLEMS / "scout_like.yaml").read_text(encoding="utf-8")
DEG = math.pi / 180
LBF = 4.4482216152605  # N, exact by definition


def refused(value, dimension="force", match=""):
    with pytest.raises(ProblemError, match=match) as err:
        parse_quantity(value, dimension, path="problems/x.yaml", key="vehicle.thrust")
    message = str(err.value)
    assert message.startswith("problems/x.yaml: vehicle.thrust: ")
    assert len(message) < 600, message  # bounded: the echoed value is shortened
    return message


def write(tmp_path, text, name="p.yaml"):
    f = tmp_path / name
    f.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    return f


def scout_with(old, new):
    assert old in SCOUT_TEXT, old
    return SCOUT_TEXT.replace(old, new)


def load_refused(tmp_path, text, match):
    f = write(tmp_path, text)
    with pytest.raises(ProblemError, match=match) as err:
        load_problem(f)
    assert str(err.value).startswith(str(f) + ": ")
    return str(err.value)


# ------------------------------------------------------------------------------------------
# 1. quantities: near-miss spellings are read correctly or refused with the fix


@pytest.mark.parametrize("text, si", [
    ("17.3 kN", 17300.0),
    ("17.3kN", 17300.0),  # no space: still one number, one unit
    ("1e3 N", 1000.0),
    ("17.3e3N", 17300.0),
    (".5 kN", 500.0),
    ("5. kN", 5000.0),
    ("+17.3 kN", 17300.0),
    ("-17.3 kN", -17300.0),
    ("17.3 (kN)", 17300.0),
    ("17.3 kilonewton", 17300.0),
    ("3900 lbf", 3900 * LBF),
    ("1 kg*m/s^2", 1.0),
    ("1 kg m s^-2", 1.0),  # a space is a product
    ("1 kg*m*s**(-2)", 1.0),
    ("1 kg/m*m^2/s^2", 1.0),  # left to right: ((kg/m)*m^2)/s^2
    ("1 kg·m/s^2", 1.0),
    ("  17.3 kN  ", 17300.0),
])
def test_quantities_read(text, si):
    """Oracle: exact conversion factors by hand (kN = 1000 N, lbf by definition)."""
    assert parse_quantity(text, "force") == pytest.approx(si, rel=1e-15)


@pytest.mark.parametrize("text, match", [
    ("17,3 kN", r'"17,3 kN": a comma is not a decimal point; write "17\.3 kN"'),
    ("17,300 N", r'a comma is neither a thousands separator nor a decimal point here; write "17300 N" '
                 r'\(or "17\.300 N" if the comma was a decimal point\)'),
    ("17 300 N", r'a second number "300" after 17.*write "17300 N" if the space separates thousands'),
    ("17_300 N", r'an underscore is not a digit separator here; write "17300 N"'),
    ("1;2 kN", r'a ";" is not allowed in a quantity'),
    ("1.2.3 kN", r"1\.2\.3 is not a number \(more than one decimal point\)"),
    ("kN 17.3", r'the number comes first, then the unit: write "17\.3 kN"'),
    ("17.3 k N", r"expected a force.*pint reads k as boltzmann_constant.*kN not k N"),
    ("1e400 N", r"1e400 is not a finite number \(it overflows a float"),
    ("1e-400 N", r"1e-400 is too small to compute with"),
    ("nan kN", r"nan is not a finite number"),
    ("inf kN", r"inf is not a finite number"),
    ("-inf kN", r"inf is not a finite number"),
    ("0x10 N", r"0x10 is not a decimal number \(no hexadecimal"),
    ("\u221217.3 kN", r'"\u2212" \(U\+2212\) is not the ASCII minus sign; write "-17\.3 kN"'),
    ("\u201317.3 kN", r"U\+2013\) is not the ASCII minus sign"),
    ("17.3 kN kN", r"the unit kN is written twice \(a space between units multiplies them"),
    ("(17.3) kN", r"the number must not be in parentheses"),
    ("17.3 kN # note", r'# starts a YAML comment only outside quotes.*write "17\.3 kN"'),
    ("2 3 kN", r'a second number "3" after 2'),
    ("17.3 kN 2", r'a second number "2" inside the unit'),
    ("1/2 kN", r"arithmetic on numbers is not evaluated"),
    ("17.3 kN/", r'the unit ends with "/"'),
    ("17.3 kN^0.5", r"a unit's power must be a whole number from -4 to 4, got 0\.5"),
    ("17.3 kN^9", r"a unit's power must be a whole number from -4 to 4, got 9"),
    ("17.3 kN^2^2", r"one power per unit name"),
    ("17.3 (kN", r'a "\(" without its "\)"'),
    ("17.3 kN)", r'a "\)" without its "\("'),
    ("17.3 kN.", r'the character "\." \(U\+002E, full stop\) is not allowed'),
    ("17.3 kN%", r"percent sign"),
    ("1 kg*m²/s^2", r'superscript "²" is not read as a power: write \^'),
    ("1e3e3 N", r"1e3e3 is not a number \(two exponents\)"),
    ("17.3 kN\n2", r'"17\.3 kN\\n2"'),  # a newline is echoed escaped
    ("17.3 Kn", r"cannot read \"17\.3 Kn\" as a force"),
    ("", r"is empty; write a force"),
    ("kN", r'"kN" has no number'),
    ("*3 N", r'"\*" before the number'),
    ("3 *N", r'"\*" between the number and the unit'),
])
def test_quantity_near_misses_refused(text, match):
    """Oracle: the grammar (one decimal number, one unit expression). Each of these is misread
    or crashes in pint itself (see the module docstring) and must be refused with the fix."""
    refused(text, "force", match)


@pytest.mark.parametrize("text, dimension, match", [
    ("12 1/s", "angular_rate", r"1/s \(or 1/min\) does not say whether radians or revolutions per "
                               r"second; write rad/s, rpm, rev/s or deg/s"),
    ("12 Hz", "angular_rate", r"Hz is ambiguous for an angular rate"),
    ("12 kHz", "angular_rate", r"Hz is ambiguous"),
    ("720 1/min", "angular_rate", r"does not say whether radians or revolutions"),
    ("12 s^-1", "angular_rate", r"has no angle unit: 1/s"),
    ("12 rad^2/s", "angular_rate", r"has 2 angle units over a time"),
    ("30 s*rad", "time", r"holds an angle unit \(rad, deg, rev\) that a time does not have"),
    ("1 percent", "angle", r"expected an angle.*a ratio, not an angle unit"),
    ("3.8 Nms", "damping", r"expected a damping coefficient.*pint reads Nms as number_meter"),
    ("1.5e308 km", "length", r"is not a finite number in SI"),
    ("1e-307 mm", "length", r"too small to compute with in SI"),
])
def test_dimension_rules(text, dimension, match):
    """Oracle: spinopt recognises angles by unit (pint treats them as dimensionless, so 1/s and
    rad/s have the same pint dimension): an angular rate needs exactly one angle unit."""
    refused(text, dimension, match)


@pytest.mark.parametrize("text, dimension, si", [
    ("12 rad/s", "angular_rate", 12.0),
    ("120 rpm", "angular_rate", 4 * math.pi),
    ("2 rev/s", "angular_rate", 4 * math.pi),
    ("1 cycle/s", "angular_rate", 2 * math.pi),  # "cycle" names the angle: unambiguous
    ("0.5 deg/s", "angular_rate", 0.5 * DEG),
    ("0.1 \u00b0", "angle", 0.1 * DEG),
    ("6 arcmin", "angle", 0.1 * DEG),
    ("3.8 N*m*s/rad", "damping", 3.8),  # per radian is allowed for a damping coefficient
    ("1 g0", "acceleration", 9.80665),
])
def test_angle_units_read(text, dimension, si):
    """Oracle: exact factors by hand (rev = 2 pi rad, deg = pi/180 rad, g0 = 9.80665 m/s^2)."""
    assert parse_quantity(text, dimension) == pytest.approx(si, rel=1e-14)


# ------------------------------------------------------------------------------------------
# 2. huge numbers and expensive expressions are refused before pint evaluates anything


@pytest.mark.parametrize("text, match", [
    ("1" * 310 + " kN", r"\(313 characters\) is too long for a quantity \(at most 100 characters\)"),
    ("2**2**2**2**2 kN", r"arithmetic on numbers is not evaluated"),  # OverflowError in pint
    ("9**9**9 kN", r"arithmetic on numbers is not evaluated"),  # pint never returns
    ("1 " + "*".join(["m"] * 10000), r"\(20001 characters\) is too long"),  # 4 s in pint
    ("1 " + "m" * 100000 + " N", r"\(100004 characters\) is too long"),  # over a minute in pint
])
def test_expensive_quantities_refused(text, match):
    """Oracle: the limits of units.py (MAX_QUANTITY_CHARS, integer unit powers, no arithmetic on
    numbers); the echoed value is cut to ECHO_CHARS characters."""
    message = refused(text, "force", match)
    assert "..." in message or len(text) <= ECHO_CHARS


def test_longest_accepted_quantity():
    """Oracle: the length limit is inclusive; a 100-character quantity is read."""
    text = "1" + "0" * (MAX_QUANTITY_CHARS - 3) + " N"
    assert len(text) == MAX_QUANTITY_CHARS
    assert parse_quantity(text, "force") == 10.0 ** (MAX_QUANTITY_CHARS - 3)


@pytest.mark.parametrize("value, match", [
    (10 ** 400, r"<an integer of about 401 digits> needs a unit"),
    (float("inf"), r"inf is not a finite number"),
    (float("nan"), r"nan is not a finite number"),
    (True, r"expected a force.*got true"),
    ([1, 2], r"expected a force.*got \[1, 2\]"),
])
def test_non_text_values(value, match):
    """Oracle: the bare-number rule (only an exact 0 without a unit) and finiteness."""
    refused(value, "force", match)


def test_echo_is_bounded():
    """Oracle: echo's contract (about ECHO_CHARS characters, whatever the value)."""
    shared = ["lol"] * 9
    for _ in range(9):  # 9^9 leaves through shared lists: repr would be gigabytes
        shared = [shared] * 9
    recursive = []
    recursive.append(recursive)
    for value in (shared, recursive, 10 ** 5000, "x" * 10 ** 6, {"a" * 1000: 1}, b"\x00" * 10 ** 6):
        assert len(echo(value)) <= ECHO_CHARS + 30  # text, quotes and "(N characters)"
    assert echo("a\nb") == '"a\\nb"' and echo(None) == "none" and echo(False) == "false"


# ------------------------------------------------------------------------------------------
# 3. file level: encodings, nesting, aliases, size


def test_utf8_bom_and_utf16_load_like_utf8(tmp_path):
    """Oracle: the same text in another encoding loads to the same Problem. UTF-16 and UTF-32 are
    decoded when they carry a byte-order mark (it makes the encoding certain; YAML allows both and
    Windows editors save UTF-16 with one)."""
    reference = load_problem(write(tmp_path, SCOUT_TEXT, "ref.yaml"))
    for name, data in (("bom8.yaml", codecs.BOM_UTF8 + SCOUT_TEXT.encode("utf-8")),
                       ("u16.yaml", SCOUT_TEXT.encode("utf-16")),
                       ("u16be.yaml", codecs.BOM_UTF16_BE + SCOUT_TEXT.encode("utf-16-be")),
                       ("u32.yaml", SCOUT_TEXT.encode("utf-32"))):
        p = load_problem(write(tmp_path, data, name))
        assert (p.vehicle, p.disturbances, p.spin_rate, p.name) == (
            reference.vehicle, reference.disturbances, reference.spin_rate, reference.name), name


def test_bad_encodings_refused(tmp_path):
    """Oracle: the byte positions of the written files."""
    latin1 = scout_with("thrust_misalignment: 0.1 deg", "thrust_misalignment: 0.1 \u00b0").encode("latin-1")
    line = SCOUT_TEXT[:SCOUT_TEXT.index("thrust_misalignment: 0.1 deg")].count("\n") + 1
    load_refused(tmp_path, latin1, rf"line {line}, column \d+: byte 0xb0 is not UTF-8 \(in Latin-1 or "
                                   r'Windows-1252 that byte is "°"\); save the file as UTF-8')
    load_refused(tmp_path, SCOUT_TEXT.encode("utf-16-le"),
                 r"contains a NUL character: UTF-16 or UTF-32 without a byte-order mark")
    load_refused(tmp_path, codecs.BOM_UTF16_LE + b"n\x00a", r"starts with a UTF-16 byte-order mark "
                                                           r"but is not valid UTF-16")
    cut = SCOUT_TEXT.index("\n") + 11  # line 2, column 11
    load_refused(tmp_path, SCOUT_TEXT[:cut] + "\x07" + SCOUT_TEXT[cut:],
                 r"line 2, column 11: the character #x0007 is not allowed in YAML")
    load_refused(tmp_path, bytes(range(256)), r"is not UTF-8|NUL")


def test_deep_nesting_refused(tmp_path):
    """Oracle: MAX_DEPTH; 500 levels overflowed PyYAML's recursive composer (RecursionError)."""
    for text in (scout_with("thrust: 17.3 kN", "thrust: " + "[" * 500 + "]" * 500),
                 scout_with("thrust: 17.3 kN", "thrust:\n" + "".join("  " * (i + 2) + "-\n" for i in range(300)))):
        load_refused(tmp_path, text, rf"line \d+, column \d+: the file nests more than {MAX_DEPTH} levels")
    # the deepest documented value (a table cell) is far inside the limit
    load_problem(write(tmp_path, scout_with("thrust: 17.3 kN", "thrust: {table: [[0 s, 17 kN], [30 s, 17 kN]]}")))


def billion_laughs(key="name"):
    lines = ['note: &l0 "lol"'] + [f"_l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]"
                                  for i in range(1, 9)] + [f"{key}: [" + ", ".join(["*l8"] * 9) + "]"]
    return "\n".join(lines) + "\n"


def test_alias_bomb_refused(tmp_path):
    """Oracle: MAX_NODES counted over the composed node graph; the 2 kB bomb below expands to
    9^9 strings (it built an 800 MB message in 19 s)."""
    bomb = billion_laughs()
    assert len(bomb) < 2500
    load_refused(tmp_path, bomb, rf"line \d+, column \d+: this sequence expands to more than {MAX_NODES} "
                                 r"values through aliases")
    merge = "a0: &a0 {k: 1}\n" + "".join(f"a{i}: &a{i} {{<<: [" + ", ".join([f"*a{i - 1}"] * 9) + "]}\n"
                                          for i in range(1, 9))
    load_refused(tmp_path, merge, r"expands to more than \d+ values through aliases")
    load_refused(tmp_path, scout_with("thrust: 17.3 kN", "thrust: &r [*r]"),
                 r"an alias refers to a collection that contains it")


def test_small_aliases_still_work(tmp_path):
    """Oracle: YAML semantics (an alias repeats its anchor's value)."""
    text = scout_with("burn_time: 30 s", "burn_time: &tb 30 s").replace(
        "thrust: 17.3 kN", "thrust: {table: [[0 s, &f 17.3 kN], [*tb, *f]]}")
    assert load_problem(write(tmp_path, text)).vehicle.thrust == Profile((0.0, 30.0), (17300.0, 17300.0))


def test_size_limits(tmp_path):
    """Oracle: MAX_FILE_BYTES, MAX_NODES and MAX_TABLE_ROWS as documented."""
    load_refused(tmp_path, SCOUT_TEXT + "#" * MAX_FILE_BYTES, r"the file is larger than 1000 kB")
    load_refused(tmp_path, "x: [" + "0, " * MAX_NODES + "0]\n", rf"the file holds more than {MAX_NODES} values")
    rows = ", ".join(f"[{i * 0.03:.2f} s, 17 kN]" for i in range(MAX_TABLE_ROWS + 1))
    load_refused(tmp_path, scout_with("thrust: 17.3 kN", f"thrust: {{table: [{rows}]}}"),
                 rf"vehicle\.thrust\.table: has {MAX_TABLE_ROWS + 1} rows, more than {MAX_TABLE_ROWS}")
    rows = ", ".join(f"[{i * 30 / (MAX_TABLE_ROWS - 1)!r} s, 17 kN]" for i in range(MAX_TABLE_ROWS))
    assert len(load_problem(write(tmp_path, scout_with("thrust: 17.3 kN", f"thrust: {{table: [{rows}]}}")))
               .vehicle.thrust.times) == MAX_TABLE_ROWS


@pytest.mark.parametrize("value, match", [
    ("1" * 310, r"line 8, column 11: an integer of 310 digits is not a usable number"),
    ("1" * 5000, r"an integer of 5000 digits"),  # past CPython's int/str limit: ValueError in PyYAML
    ("2020-13-45", r'line 8, column 11: cannot read "2020-13-45" as YAML timestamp \(month must be in 1\.\.12\); quote it'),
    ("!!timestamp foo", r'cannot read "foo" as YAML timestamp'),  # AttributeError in PyYAML
    ("!!int abc", r'cannot read "abc" as YAML int'),
    ("!!float abc", r'cannot read "abc" as YAML float'),
    ("!!python/object:os.system x", r"YAML error: could not determine a constructor"),
    ("!!binary xyz", r"YAML error: failed to decode base64"),
])
def test_values_yaml_cannot_construct(tmp_path, value, match):
    """Oracle: the line of the value in the written file (thrust is on line 8 of scout_like)."""
    assert SCOUT_TEXT.splitlines()[7].startswith("  thrust: 17.3 kN")
    load_refused(tmp_path, scout_with("thrust: 17.3 kN", f"thrust: {value}"), match)


def test_long_keys_and_values_are_echoed_short(tmp_path):
    """Oracle: echo's bound; a 100 kB key or value appears shortened in the message."""
    msg = load_refused(tmp_path, scout_with("name: Scout", "k" * 1000 + ": 1\nname: Scout"), r"unknown key")
    assert len(msg) < 1000
    msg = load_refused(tmp_path, scout_with("jet_damping: none", "jet_damping: " + "z" * 100000),
                       r"vehicle\.jet_damping: must be none, mass_flow")
    assert len(msg) < 1000


# ------------------------------------------------------------------------------------------
# 4. physically impossible inertia under a principal-axis misalignment


def scout_vehicle() -> Vehicle:
    return load_problem(PROBLEMS / "scout_like.yaml").vehicle


def tensor_ok_dense(vehicle: Vehicle, eps: float, n: int = 3001) -> bool:
    """Independent method: eigenvalues of the full 3x3 tensor on a dense grid; positive definite
    and the largest principal moment at most the sum of the other two."""
    t = np.linspace(0.0, vehicle.burn_time, n)
    j = float(vehicle.product_of_inertia(eps))
    ix, i = vehicle.roll_inertia.sample(t), vehicle.transverse_inertia.sample(t)
    e = np.array([0.0, math.cos(0.7), math.sin(0.7)])  # any azimuth: I_y = I_z
    x = np.array([1.0, 0.0, 0.0])
    tensors = np.zeros((n, 3, 3))
    tensors[:, 0, 0], tensors[:, 1, 1], tensors[:, 2, 2] = ix, i, i
    tensors += j * (np.outer(x, e) + np.outer(e, x))
    lam = np.linalg.eigvalsh(tensors)
    return bool(np.all(lam[:, 0] > 0) and np.all(lam[:, 2] <= lam[:, 0] + lam[:, 1] + 1e-9 * lam[:, 2]))


def test_scout_inertia_limits_by_hand():
    """Oracle: numpy.linalg.eigvalsh of the inertia tensor the vehicle's own tables give at
    burnout, where the Scout stage is worst (I_x and I at 30 s, J_xe from their ignition values,
    R-110 eq. 31): its smallest principal moment at 9.9 deg is the one the message quotes (the
    brief's -2.9 kg m^2), and bisection on those eigenvalues finds where the tensor stops being
    positive definite (the brief's "about 6.7 deg") and where it breaks the triangle inequality,
    the limit max_principal_axis_misalignment and the message state."""
    v = scout_vehicle()
    ix, i = (float(p.sample(np.array([30.0]))[0]) for p in (v.roll_inertia, v.transverse_inertia))

    def moments(eps):
        j = float(v.product_of_inertia(eps))
        return np.linalg.eigvalsh(np.array([[ix, j, 0.0], [j, i, 0.0], [0.0, 0.0, i]]))

    def limit(broken):  # the smallest misalignment in (0, 45 deg) where ``broken(moments)``
        lo, hi = 0.0, 45.0 * DEG
        while hi - lo > 1e-13:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if broken(moments(mid)) else (mid, hi)
        return hi

    lam = moments(9.9 * DEG)
    assert lam[0] == pytest.approx(-2.92, abs=0.005)
    pd_limit = limit(lambda m: m[0] <= 0.0)
    triangle_limit = limit(lambda m: m[2] > m[0] + m[1])
    assert pd_limit / DEG == pytest.approx(6.71, abs=0.01)
    assert max_principal_axis_misalignment(v) == pytest.approx(triangle_limit, rel=1e-9)
    t, message = inertia_violation(v, 9.9 * DEG)
    assert t == 30.0
    for part in ("9.9 deg", "t = 30 s", f"{lam[0]:.3g} kg*m^2", "not positive definite", "J_xe",
                 f"allows at most {triangle_limit / DEG:.4g} deg", "reduce the misalignment"):
        assert part in message, part
    t, message = inertia_violation(v, 6.0 * DEG)
    assert "exceeds the sum of the other two" in message and "triangle inequality" in message
    assert inertia_violation(v, 4.6 * DEG) is None


def test_inertia_limit_matches_dense_eigenvalues():
    """Oracle: numpy.linalg.eigvalsh on a dense grid, on the Scout stage and on a vehicle whose
    inertia tables have different interior breakpoints (the worst time is a breakpoint of one)."""
    odd = Vehicle(burn_time=30.0, thrust=Profile.constant(1e4), mass=Profile.linear(300, 100, 30),
                  roll_inertia=Profile((0.0, 10.0, 30.0), (20.0, 14.0, 12.0)),
                  transverse_inertia=Profile((0.0, 20.0, 30.0), (60.0, 7.5, 8.0)),
                  nozzle_distance=Profile.constant(1.0), initial_speed=1000.0)
    for v in (scout_vehicle(), odd):
        limit = max_principal_axis_misalignment(v)
        assert tensor_ok_dense(v, limit * (1 - 1e-6)) and not tensor_ok_dense(v, limit * (1 + 1e-3))
        eps = np.linspace(0.0, 2 * limit, 40)  # no point at the limit itself, where rounding decides
        ok = inertia_is_physical(v, eps)
        assert list(ok) == [inertia_violation(v, e) is None for e in eps]
        assert list(ok) == [tensor_ok_dense(v, e, 601) for e in eps]
    assert inertia_violation(odd, 1.5 * max_principal_axis_misalignment(odd))[0] == 20.0


def test_inertia_check_on_load(tmp_path):
    """Oracle: the limit above (4.65 deg on the Scout stage) applied where the file sets epsilon:
    disturbances, and the budget's max and fixed (the design may move there)."""
    load_refused(tmp_path, scout_with("  # principal_axis_misalignment: 0.1 deg",
                                      "  principal_axis_misalignment: 9.9 deg"),
                 r"disturbances\.principal_axis_misalignment: a principal-axis misalignment of 9\.9 deg "
                 r"gives an impossible inertia tensor at t = 30 s.*allows at most 4\.65 deg")
    load_refused(tmp_path, scout_with("  # principal_axis_misalignment: 0.1 deg",
                                      "  principal_axis_misalignment: {value: 5 deg, azimuth: 90 deg}"),
                 r"disturbances\.principal_axis_misalignment\.value: .* 5 deg")
    budget = (PROBLEMS / "scout_budget.yaml").read_text()
    old = "principal_axis_misalignment: {min: 0.01 deg, max: 0.5 deg, weight: 1}"
    assert old in budget
    # a budget's range is a bound, not a value: its physical part is searched (the rule changed
    # with the reproducer in test_hostile.py), and a range with no physical part is refused
    p = load_problem(write(tmp_path, budget.replace(old, "principal_axis_misalignment: {min: 0.01 deg, max: 6 deg}")))
    assert p.design.budget["principal_axis_misalignment"].max == pytest.approx(math.radians(4.65), rel=2e-3)
    assert len(p.warnings) == 1 and "design.budget.principal_axis_misalignment.max: the search range " \
        "0.01 deg to 6 deg reaches past 4.65 deg" in p.warnings[0]
    f = write(tmp_path, budget.replace(old, "principal_axis_misalignment: {min: 5 deg, max: 6 deg}"))
    with pytest.raises(ProblemError, match=r"design\.budget\.principal_axis_misalignment\.min: no part of "
                                           r"the search range 5 deg to 6 deg is physical"):
        load_problem(f)
    f = write(tmp_path, budget.replace(old, "principal_axis_misalignment: 7 deg"))
    with pytest.raises(ProblemError, match=r"design\.budget\.principal_axis_misalignment: .* 7 deg"):
        load_problem(f)
    p = load_problem(write(tmp_path, budget.replace(old, "principal_axis_misalignment: {min: 0.01 deg}")))
    assert len(p.warnings) == 1 and "has no max" in p.warnings[0] and "4.65 deg" in p.warnings[0]


# ------------------------------------------------------------------------------------------
# 5. plausibility warnings; 6. optional source; Problem stays backwards compatible


def test_examples_are_plausible():
    """Oracle: the X-248's published vacuum specific impulse, about 255 s (Altair: 251 to 256 s).
    The Scout-like stage as loaded, its thrust integrated over the burn by SciPy's quadrature and
    divided by g0 times the propellant its mass table burns, lies within 1 % of it, inside the
    100-400 s of solid motors; no example warns."""
    from scipy.integrate import quad

    v = load_problem(PROBLEMS / "scout_like.yaml").vehicle
    impulse = quad(lambda t: float(v.thrust.sample(np.array([t]))[0]), 0.0, v.burn_time, limit=200)[0]
    burned = float(v.mass.sample(np.array([0.0]))[0] - v.mass.sample(np.array([v.burn_time]))[0])
    assert impulse / (9.80665 * burned) == pytest.approx(255.0, rel=0.01)
    for f in sorted(PROBLEMS.glob("*.yaml")):
        assert load_problem(f).warnings == (), f.name


@pytest.mark.parametrize("old, new, parts", [
    # 2x the thrust gives 2x the 255.9 s: past solid motors, not past rockets
    ("thrust: 17.3 kN", "thrust: 34.6 kN", ["vehicle.thrust: the specific impulse", "511.8 s",
                                             "outside the 100-400 s of solid motors"]),
    # 20x the thrust for a 20th of the burn: Isp 255.9 s, T/m at burnout 346e3 / 97.5 / g0 = 361.9 g
    ("thrust: 17.3 kN", "thrust: 346 kN\n  burn_time: 1.5 s", ["361.9 g", "above 300 g"]),
    ("nozzle_distance: 0.9 m", "nozzle_distance: 9000 m", ["vehicle.nozzle_distance: 9000 m from the cg",
                                                            "longer than 50 m"]),
    ("nozzle_distance: 0.9 m", "nozzle_distance: 20 m", ["transverse radii of gyration", "above 10"]),
    ("transverse_inertia: [79 kg*m^2, 25 kg*m^2]", "transverse_inertia: [79e6 kg*m^2, 25e6 kg*m^2]",
     ["vehicle.transverse_inertia: the radius of gyration sqrt(I/m) = 509.5 m at t = 0 s", "above 15 m"]),
])
def test_plausibility_warnings(tmp_path, old, new, parts):
    """Oracle: Isp = total impulse / (g0 (m0 - m1)) by hand (1000x the thrust gives 1000x the
    255.9 s); T/m at burnout = 17.3e9 N / 97.5 kg / g0 = 1.809e7 g; sqrt(I/m) at burnout =
    sqrt(25 / 97.5) = 0.51 m, so 20 m is 39 radii; 1e6 times I gives at most sqrt(79e6 / 304.3) = 509.5 m, at ignition."""
    f = write(tmp_path, scout_with(old, new).replace("  burn_time: 30 s", "", 1 if "burn_time" in new else 0))
    text = "\n".join(load_problem(f).warnings)
    assert text.startswith(str(f) + ": ")
    for part in parts:
        assert part in text, part


def test_source_is_optional(tmp_path):
    """Oracle: the documented default, "not given"."""
    text = "\n".join(line for line in SCOUT_TEXT.splitlines() if not line.startswith("source:"))
    assert load_problem(write(tmp_path, text)).source == "not given"


def test_problem_constructor_backwards_compatible():
    """Oracle: the dataclass signature before the warnings field (positional and keyword use)."""
    v = scout_vehicle()
    p = Problem("stage", "tests", v, Disturbances(), 10.0)
    assert p.warnings == () and p.design is None and p.gravity == (0.0, 0.0, 0.0)
    assert Problem(name="s", source="t", vehicle=v, disturbances=Disturbances(), spin_rate=1.0,
                   warnings=("w",)).warnings == ("w",)


@pytest.mark.parametrize("changes, match", [
    ({"weight": 10 ** 400}, r"weight: must be a finite plain number > 0; got <an integer of about 401 digits>"),
    ({"weight": float("nan")}, r"weight: must be a finite plain number > 0; got nan"),
    ({"max": "1e308 deg"}, r"max: .* is too large"),
])
def test_dict_values_beyond_float(changes, match):
    """Oracle: finiteness rules for values given as Python objects (problem_from_dict)."""
    data = {"name": "n", "vehicle": load_vehicle_dict(), "spin_rate": "120 rpm",
            "design": {"find": "budget", "pointing_tolerance": "0.5 deg",
                       "budget": {"thrust_misalignment": {"min": "0.01 deg", "max": "0.5 deg", **changes}}}}
    with pytest.raises(ProblemError, match=match):
        problem_from_dict(data, path="problems/x.yaml")


def load_vehicle_dict():
    import yaml
    return yaml.safe_load(SCOUT_TEXT)["vehicle"]


@pytest.mark.parametrize("vehicle_changes, match", [
    ({"burn_time": "1e-307 s"}, r"vehicle\.thrust|vehicle\.mass: its change over time is too large to compute with"),
    ({"thrust": {"table": [["0 s", "1e308 N"], ["1e-10 s", "1 N"], ["30 s", "1e308 N"]]}},
     r"vehicle\.thrust\.table: its change over time is too large"),
    ({"mass": ["1.7e308 kg", "1e-300 kg"]},
     r"vehicle\.mass: mass given as 1e-300 kg at t = 30 s evaluates to 0 kg there: its values span "
     r"too many orders of magnitude"),
    # finite: loads and warns when allowed; past the physical lines, so refused unless allowed
    ({"thrust": "1e308 N", "mass": ["1e-300 kg", "1e-301 kg"]}, None),
    ({"transverse_inertia": "1.7e308 kg*m^2"}, None),  # 2 I overflows: I_x <= 2 I is checked halved
])
def test_overflowing_profiles(vehicle_changes, match):
    """Oracle: IEEE double range; a Problem holds only finite numbers."""
    v = {**load_vehicle_dict(), **vehicle_changes}
    data = {"name": "n", "vehicle": v, "spin_rate": "120 rpm"}
    if match:
        with pytest.raises(ProblemError, match=match):
            problem_from_dict(data, path="problems/x.yaml")
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no NumPy overflow warning either
            if "thrust" in vehicle_changes:
                with pytest.raises(ProblemError, match=r"vehicle\.thrust: the specific impulse"):
                    problem_from_dict(data, path="problems/x.yaml")
            p = problem_from_dict(data, path="problems/x.yaml", allow_implausible=True)
        assert p.warnings and all(math.isfinite(x) for x in p.vehicle.transverse_inertia.values)
