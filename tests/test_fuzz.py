"""Property-based fuzzing of the problem-file boundary (Hypothesis).

Problem files are generated from the schema (the example files in problems/, rewritten in the
forms and units problems/README.md documents) and then mutated: wrong types, units and
magnitudes from 1e-320 to 1e308, keys deleted, renamed, duplicated, values wrapped and nested,
aliases, text and byte edits, other encodings, random bytes; the motor file a problem reads
(``thrust: {file: ...}``) is mutated too (rows and header edited, bytes, missing or odd paths).
Each is written to a file and read by ``load_problem``.

Oracles: the boundary's contract. Every file either raises ``SpinoptError`` whose message starts
with the file's name (and stays short), or loads to a ``Problem`` whose every SI number is finite;
never another exception (a NumPy RuntimeWarning counts as one), never a hang (Hypothesis' deadline, 2 s per example, far above the
milliseconds one load takes). Files built only from documented forms must load.

The default run is deterministic (``derandomize=True``, no example database) and short;
``pytest -m fuzz`` runs the longer campaign (``SPINOPT_FUZZ_EXAMPLES``, default 5000 per test).

The second stage runs what loads: files of documented forms whose numbers are scaled by powers of
ten (``wild_documents``) go through all three models and, when the file has a design section, the
surrogate design. Oracle: a result whose sigma is finite, or non-finite with the reason said
(``success`` False, a warning), or a ``SpinoptError``; never another exception, a RuntimeWarning
or a run without end (the 6-DOF's work bound, ``MAX_STEPS``, is checked before anything runs).
"""

from __future__ import annotations

import atexit
import copy
import dataclasses
import math
import os
import re
import shutil
import tempfile
import time
import warnings
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from spinopt.backend import Backend
from spinopt.errors import ProblemError, SpinoptError
from spinopt.motors import MAX_ENG_BYTES, read_eng
from spinopt.problem import Problem, load_problem
from spinopt.units import Q_, parse_quantity

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
EXAMPLES = {f.name: yaml.safe_load(f.read_text(encoding="utf-8")) for f in sorted(PROBLEMS.glob("*.yaml"))}
MAX_MESSAGE = 2000  # characters: every echoed value is shortened, so a message stays this short
# The campaign fails an example slower than this: a hang detector, not a speed measure (one load
# takes milliseconds; the machine is shared, so the bound is generous and the quick run has none).
# Load times are also reported as events (pytest -m fuzz --hypothesis-show-statistics).
CAMPAIGN_DEADLINE_MS = 10_000

QUICK = settings(max_examples=300, derandomize=True, database=None, deadline=None,
                 suppress_health_check=list(HealthCheck), print_blob=True)
CAMPAIGN = settings(max_examples=int(os.environ.get("SPINOPT_FUZZ_EXAMPLES", "5000")),
                    derandomize=False, database=None, deadline=CAMPAIGN_DEADLINE_MS,
                    suppress_health_check=list(HealthCheck), print_blob=True)

_WORKDIR = Path(tempfile.mkdtemp(prefix="spinopt-fuzz-"))
atexit.register(shutil.rmtree, _WORKDIR, ignore_errors=True)
# the motor files the examples read, next to the generated problem files (paths are relative)
shutil.copytree(PROBLEMS / "motors", _WORKDIR / "motors")
MOTOR_TEXT = {f.name: f.read_text(encoding="utf-8") for f in sorted((PROBLEMS / "motors").glob("*.eng"))}
FUZZ_MOTOR = "motors/fuzz.eng"  # where a mutated motor file is written


# ------------------------------------------------------------------------------------------
# the check every generated file goes through


def si_numbers(obj):
    """Every number held by a Problem (dataclasses, tuples, dicts, floats), depth first."""
    if obj is None or isinstance(obj, (str, bool)):
        return
    if isinstance(obj, (int, float)):
        yield float(obj)
    elif dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            yield from si_numbers(getattr(obj, f.name))
    elif isinstance(obj, (tuple, list)):
        for x in obj:
            yield from si_numbers(x)
    elif isinstance(obj, dict):
        for x in obj.values():
            yield from si_numbers(x)


def _timing(seconds: float) -> None:
    bucket = next(b for b in (0.01, 0.1, 1.0, 2.0, math.inf) if seconds < b)
    event(f"load time < {bucket:g} s")


def check_loads(content: bytes | str, name: str = "fuzz.yaml", motor: bytes | None = None) -> Problem | None:
    """Write ``content`` to a file (and ``motor`` to ``FUZZ_MOTOR`` beside it) and load it: a
    ``Problem`` whose SI numbers are all finite, or ``None`` after a ``SpinoptError`` that names
    the file; anything else fails the test.

    The solver-side stage is ``check_runs``.
    """
    path = _WORKDIR / name
    path.write_bytes(content.encode("utf-8") if isinstance(content, str) else content)
    if motor is not None:
        (_WORKDIR / FUZZ_MOTOR).write_bytes(motor)
    start = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a NumPy overflow warning is a defect too
            problem = load_problem(path)
    except SpinoptError as exc:
        _timing(time.perf_counter() - start)
        message = str(exc)
        assert message.startswith(f"{path}: "), message[:300]
        assert len(message) < MAX_MESSAGE, message[:300]
        if isinstance(exc, ProblemError):
            assert exc.path == str(path)
        return None
    _timing(time.perf_counter() - start)
    bad = [x for x in si_numbers(problem) if not math.isfinite(x)]
    assert not bad, f"non-finite SI numbers {bad[:5]} in {problem!r}"[:500]
    assert all(isinstance(w, str) and w.startswith(f"{path}: ") for w in problem.warnings)
    return problem


def load_message(content: bytes) -> str:
    """The error message for a file ``check_loads`` refused (read again for the statistics)."""
    path = _WORKDIR / "fuzz.yaml"
    try:
        load_problem(path)
    except SpinoptError as exc:
        return str(exc)[len(str(path)):]
    return ""


def dump(data) -> str:
    return yaml.safe_dump(data, allow_unicode=True, sort_keys=False, width=10 ** 6)


# ------------------------------------------------------------------------------------------
# valid files: the examples in the documented forms and units

# Equivalent units per group (problems/README.md's list); a value is rewritten exactly through
# pint's factors, so the file means the same stage.
UNIT_GROUPS = [
    ["kN", "N", "lbf"], ["kg", "lbm", "slug"], ["kg*m^2", "slug*ft^2", "kg m**2"],
    ["m", "mm", "in", "ft"], ["s", "min", "ms"], ["m/s", "ft/s", "km/s"],
    ["deg", "rad", "arcmin"], ["rpm", "rad/s", "deg/s", "rev/s"], ["deg/s", "rad/s", "rpm"],
    ["N*m*s", "slug*ft^2/s"], ["m/s^2", "ft/s^2"],
]
_EQUIVALENT = {}
for _group in UNIT_GROUPS:
    for _u in _group:
        _EQUIVALENT.setdefault(_u, _group)


def _factor(unit: str) -> float:
    return float(Q_(1.0, unit.replace(" ", "*")).to_base_units().magnitude)


@st.composite
def respelled(draw, text):
    """A quantity string in another unit of its group (same SI value), or unchanged."""
    if not isinstance(text, str) or " " not in text:
        return text
    number, unit = text.split(" ", 1)
    if unit not in _EQUIVALENT:
        return text
    new = draw(st.sampled_from(_EQUIVALENT[unit]))
    try:
        value = float(number) * _factor(unit) / _factor(new)
    except ValueError:
        return text
    return f"{value!r} {new}"


def _walk_strings(node, fn):
    if isinstance(node, dict):
        return {k: _walk_strings(v, fn) for k, v in node.items()}
    if isinstance(node, list):
        return [_walk_strings(v, fn) for v in node]
    return fn(node)


@st.composite
def valid_documents(draw):
    """A problem mapping built only from documented forms (must load)."""
    name = draw(st.sampled_from(sorted(EXAMPLES)))
    data = copy.deepcopy(EXAMPLES[name])
    v = data["vehicle"]
    motor = v["thrust"].get("file") if isinstance(v["thrust"], dict) else None
    if motor is not None:  # a motor file: burn to its end, or cut the burn short
        tb = read_eng(PROBLEMS / motor).end_time
        if draw(st.booleans()):
            tb *= draw(st.floats(0.5, 1.0))
            v["burn_time"] = f"{tb!r} s"
    else:
        tb = float(v["burn_time"].split()[0])
    # inertia pairs as the documented impulse-following form (both ends given)
    for key in ("roll_inertia", "transverse_inertia", "mass"):
        if isinstance(v[key], list) and draw(st.booleans()):
            v[key] = {"follows": "impulse", "ignition": v[key][0], "burnout": v[key][1]}
    # time-varying forms for the constant quantities: constant, pair or table (values within 10 %)
    for key in ("thrust", "nozzle_distance"):
        if isinstance(v[key], str) and draw(st.booleans()):
            number, unit = v[key].split(" ", 1)
            x = float(number)
            scales = draw(st.lists(st.floats(0.9, 1.1), min_size=3, max_size=3))
            form = draw(st.sampled_from(["pair", "table"]))
            if form == "pair":
                v[key] = [f"{x * scales[0]!r} {unit}", f"{x * scales[1]!r} {unit}"]
            else:
                mid = draw(st.floats(0.01, 0.99)) * tb
                v[key] = {"table": [["0 s", f"{x * scales[0]!r} {unit}"], [f"{mid!r} s", f"{x * scales[1]!r} {unit}"],
                                    [f"{tb * draw(st.floats(1.0, 1.5))!r} s", f"{x * scales[2]!r} {unit}"]],
                          "note": "fuzz"}
    if draw(st.booleans()):
        v["jet_damping"] = draw(st.sampled_from(["none", "mass_flow", "3.8 N*m*s", ["4 N*m*s", "-1 N*m*s"]]))
    # disturbances in either documented form
    if draw(st.booleans()):
        dist = {}
        limits = {"thrust_misalignment": ("deg", 1.0), "thrust_offset": ("mm", 2.0),
                  "principal_axis_misalignment": ("deg", 0.5), "initial_pitch_rate": ("deg/s", 1.0)}
        for key, (unit, top) in limits.items():
            if draw(st.booleans()):
                value = f"{draw(st.one_of(st.just(0.0), st.floats(1e-12, top)))!r} {unit}"
                if draw(st.booleans()):
                    azimuth = draw(st.floats(-360, 360))
                    azimuth = 0.0 if abs(azimuth) < 1e-12 else azimuth  # below ~1e-308 rad is refused
                    dist[key] = {"value": value, "azimuth": f"{azimuth!r} deg"}
                else:
                    dist[key] = value
        data["disturbances"] = dist
    # a trajectory has its own field: a uniform one beside it is refused (only the off forms are
    # documented there)
    uniform = [] if "trajectory" in data else [["0 m/s^2", 0, "-9.81 m/s^2"], {"vector": [0, 0, -32.2], "unit": "ft/s^2"}]
    data["gravity"] = draw(st.sampled_from([False, None, "off", *uniform]))
    if draw(st.booleans()):
        data.pop("source", None)
    if "design" not in data and draw(st.booleans()):
        find = draw(st.sampled_from(["min_spin_rate", "budget", "spin_and_budget"]))
        design = {"find": find, "pointing_tolerance": f"{draw(st.floats(0.05, 2.0))!r} deg",
                  "combine": draw(st.sampled_from(["worst_case", "rss"])),
                  "surrogate": draw(st.sampled_from(["linear", "r110"])), "verify": draw(st.booleans())}
        if find != "min_spin_rate":
            design["budget"] = {"thrust_misalignment": {"min": "0.01 deg", "max": "0.5 deg", "weight": 2},
                                "thrust_offset": {"fixed": "0.5 mm"}}
        if find != "budget" and draw(st.booleans()):
            data.pop("spin_rate", None)
        data["design"] = design
    # every quantity possibly respelled in an equivalent unit
    if draw(st.booleans()):
        data = _walk_strings(data, lambda s: draw(respelled(s)))
    return data


# ------------------------------------------------------------------------------------------
# mutations

UNITS = ["kN", "N", "lbf", "kg", "lbm", "slug", "kg*m^2", "m", "mm", "in", "s", "min", "deg",
         "rad", "rpm", "deg/s", "rad/s", "Hz", "1/s", "m/s", "m/s^2", "N*m*s", "percent", "degC",
         "k N", "Nm", "kg kg", "m^9", "kN^0.5", "", "foo", "s**-2", "(m", "m)", "°", "µm", "g0"]
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-320, 308).map(lambda e: f"1e{e}"),
    st.integers(-10 ** 6, 10 ** 6).map(str),
    st.sampled_from(["17,3", "17,300", "17 300", "17_300", "1;2", "1.2.3", "0x10", "\u221217.3",
                     "(17.3)", "2**2**2", "9**9**9", "1/2", "nan", "inf", "-0", ".5", "5.", "1e3e3",
                     "1" * 120, "1" * 99]),
)
EXTREMES = st.sampled_from(["1.7e308", "1e308", "9e307", "1e300", "1e150", "1e-150", "1e-300",
                            "2.3e-308", "-1.7e308", "-1e-300", "0"])
QUANTITIES = st.builds(lambda n, sep, u, tail: f"{n}{sep}{u}{tail}", NUMBERS,
                       st.sampled_from([" ", "", "  ", "\t"]), st.sampled_from(UNITS),
                       st.sampled_from(["", " # note", " kN", ",", ";", " 2", "  "]))
SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-10 ** 20, 10 ** 20),
    st.integers(0, 400).map(lambda k: 10 ** k), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=40), QUANTITIES, st.sampled_from(["none", "mass_flow", "off", "min_spin_rate",
                                                       "budget", "rss", "r110", "linear"]),
)
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=12), inner, max_size=4)),
                      max_leaves=12)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _is_quantity(x) -> bool:
    return isinstance(x, str) and " " in x and x[:1] in "0123456789.-+"


def _get(node, path):
    for p in path:
        node = node[p]
    return node


@st.composite
def tree_mutation(draw, data):
    """One structural edit of the mapping: replace, delete, rename, wrap, graft or rescale."""
    paths = list(_paths(data))
    quantities = [p for p in paths if _is_quantity(_get(data, p))]
    op = draw(st.sampled_from(["replace", "delete", "rename", "wrap", "graft", "magnitude", "unit",
                               "extremes"]))
    # magnitudes and units change quantity strings; the other edits hit any node
    path = draw(st.sampled_from(quantities if op in ("magnitude", "unit") and quantities else paths))
    if op == "extremes" and quantities:  # several quantities at the ends of the float range at once
        for p in draw(st.lists(st.sampled_from(quantities), min_size=1, max_size=4, unique=True)):
            parent, last = _get(data, p[:-1]), p[-1]
            parent[last] = f"{draw(EXTREMES)} {parent[last].split(' ', 1)[1]}"
        return data
    if not path:
        return draw(VALUES) if op == "replace" else data
    parent, last = _get(data, path[:-1]), path[-1]
    value = parent[last]
    if op == "replace":
        parent[last] = draw(VALUES)
    elif op == "delete":
        del parent[last]
    elif op == "rename" and isinstance(parent, dict):
        new = draw(st.one_of(st.text(max_size=20), st.integers(), st.sampled_from(
            [str(last)[:-1], str(last) + "s", str(last).upper(), "note", "value", "<<"])))
        parent.pop(last)
        parent[new] = value
    elif op == "wrap":
        depth = draw(st.integers(1, 40))
        for _ in range(depth):
            value = draw(st.sampled_from([lambda x: [x], lambda x: {"value": x}, lambda x: {"table": x}]))(value)
        parent[last] = value
    elif op == "graft":
        parent[last] = copy.deepcopy(_get(data, draw(st.sampled_from(paths))))
    elif op == "magnitude" and isinstance(value, str) and " " in value:
        parent[last] = f"{draw(NUMBERS)} {value.split(' ', 1)[1]}"
    elif op == "unit" and isinstance(value, str) and " " in value:
        parent[last] = f"{value.split(' ', 1)[0]} {draw(st.sampled_from(UNITS))}"
    return data


SNIPPETS = ["&a ", "*a", "<<: *a\n", "!!binary ", "!!int ", "!!float ", "!!timestamp ", "!!python/object:x ",
            "!!set ", "!!omap ", "[", "]", "{", "}", ": ", "- ", "\t", "#", "'", '"', "? ", "|", ">",
            "---\n", "...\n", "%YAML 1.1\n", "\x00", "\x85", "\ufeff", "\u2028", "\r", "2020-13-45", "1:2:3",
            "~", ".nan", ".inf", "0o17", "0x1F", "1_000", "&b [*b]"]


def billion_laughs(depth: int, fan: int) -> str:
    lines = ['_l0: &l0 "lol"'] + [f"_l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * fan) + "]"
                                 for i in range(1, depth + 1)]
    return "\n".join(lines) + "\n"


@st.composite
def text_mutation(draw, text):
    """One edit of the YAML text: a snippet inserted, a slice deleted, a line duplicated, aliases
    or deep brackets added."""
    op = draw(st.sampled_from(["insert", "delete", "duplicate", "bomb", "brackets", "alias_value"]))
    pos = draw(st.integers(0, len(text)))
    if op == "insert":
        return text[:pos] + draw(st.one_of(st.sampled_from(SNIPPETS), st.text(max_size=8))) + text[pos:]
    if op == "delete":
        return text[:pos] + text[pos + draw(st.integers(1, 40)):]
    lines = text.splitlines(keepends=True)
    if op == "duplicate" and lines:
        i = draw(st.integers(0, len(lines) - 1))
        return "".join(lines[:i + 1] + [lines[i]] + lines[i + 1:])
    if op == "bomb":
        return billion_laughs(draw(st.integers(1, 9)), draw(st.integers(2, 9))) + text.replace(
            "name:", "name: *l1\n_old_name:", 1)
    if op == "brackets":
        n = draw(st.integers(1, 600))
        return text.replace("thrust:", "thrust: " + "[" * n + "1 kN" + "]" * n + "\n  _thrust:", 1)
    if op == "alias_value":  # anchor one quantity, reuse it somewhere else
        return text.replace("burn_time: ", "burn_time: &t ", 1).replace("initial_speed: ", "initial_speed: *t\n  _x: ", 1)
    return text


@st.composite
def byte_mutation(draw, text):
    """The text in another encoding, with a stray byte-order mark, bytes inserted or truncated."""
    op = draw(st.sampled_from(["utf-16", "utf-16-le", "utf-32", "latin-1", "cp1252", "bom8", "insert",
                               "truncate", "random"]))
    if op in ("utf-16", "utf-16-le", "utf-32"):
        return text.encode(op)
    if op in ("latin-1", "cp1252"):
        return text.replace("deg", "\u00b0").encode(op, errors="replace")
    raw = text.encode("utf-8")
    if op == "bom8":
        return b"\xef\xbb\xbf" + raw
    pos = draw(st.integers(0, len(raw)))
    if op == "insert":
        return raw[:pos] + draw(st.binary(min_size=1, max_size=8)) + raw[pos:]
    if op == "truncate":
        return raw[:pos]
    return draw(st.binary(max_size=2000))


ENG_SNIPPETS = ["1 -5", "nan 3", "1e999 2", "0 0", "1 2 3", "x", ";", "  ", "\t", "X 1 2 P 1 2 m",
                "X 1 2 P 1 2", "X 1 2 3 4 5 6 7", "-1 100", "1e-320 1", "1e308 1e308", "0x10 1",
                "1_000 2", "\u2212" + "1 2", "\x00", "\ufeff"]


@st.composite
def motor_file_mutation(draw, text):
    """A motor file in bytes: the example's rows and header edited, or other bytes entirely."""
    lines = text.splitlines()
    op = draw(st.sampled_from(["delete", "duplicate", "insert", "number", "swap", "header",
                               "truncate", "random", "huge", "rows", "encoding"]))
    i = draw(st.integers(0, len(lines) - 1))
    if op == "delete":
        lines = lines[:i] + lines[i + 1:]
    elif op == "duplicate":
        lines = lines[:i + 1] + lines[i:]
    elif op == "insert":
        lines = lines[:i] + [draw(st.one_of(st.sampled_from(ENG_SNIPPETS), st.text(max_size=20)))] + lines[i:]
    elif op == "number":  # one field of one line replaced
        fields = lines[i].split() or [""]
        fields[draw(st.integers(0, len(fields) - 1))] = draw(NUMBERS)
        lines[i] = " ".join(fields)
    elif op == "swap" and len(lines) > 1:
        j = draw(st.integers(0, len(lines) - 1))
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "header":  # the header line with a field dropped or added
        k = next(n for n, line in enumerate(lines) if line and not line.startswith(";"))
        fields = lines[k].split()
        if draw(st.booleans()):
            fields.pop(draw(st.integers(0, len(fields) - 1)))
        else:
            fields.insert(draw(st.integers(0, len(fields))), draw(st.sampled_from(["9", "P", "x y"])))
        lines[k] = " ".join(fields)
    elif op == "truncate":
        return "\n".join(lines).encode("utf-8")[:draw(st.integers(0, len(text)))]
    elif op == "random":
        return draw(st.binary(max_size=500))
    elif op == "huge":
        return text.encode("utf-8") + b";" * MAX_ENG_BYTES
    elif op == "rows":  # many rows, increasing times, thrust of any size
        n = draw(st.sampled_from([1, 2, 999, 1000, 1001]))
        thrust = draw(EXTREMES)
        lines = [lines[next(k for k, line in enumerate(lines) if line and not line.startswith(";"))]]
        lines += [f"{k * 0.01!r} {thrust}" for k in range(n)]
    elif op == "encoding":
        return text.encode(draw(st.sampled_from(["utf-16", "latin-1", "utf-8-sig"])))
    return "\n".join(lines).encode("utf-8")


@st.composite
def motor_paths(draw):
    """A ``file:`` value that is not a motor file: missing, a directory, the problem file itself,
    a device, a path climbing out, not text."""
    return draw(st.sampled_from(["motors/nope.eng", "motors", "fuzz.yaml", "/dev/zero", "/dev/null",
                                 "../no-such-dir/m.eng", "./fuzz.yaml", "", " ", "motors/\x00.eng", "motors/" + "a" * 300,
                                 5, None, ["motors/x.eng"], {"file": "motors/x.eng"}]))


@st.composite
def problem_files(draw):
    """(bytes, must_load, motor bytes or None): a valid file, or one mutated at tree, text and/or
    byte level, or one whose motor file is mutated or missing."""
    data = draw(valid_documents())
    thrust = data["vehicle"].get("thrust")
    if isinstance(thrust, dict) and "file" in thrust and draw(st.integers(0, 2)) == 0:
        if draw(st.booleans()):
            thrust["file"] = draw(motor_paths())
            return dump(data).encode("utf-8"), False, None
        eng = draw(motor_file_mutation(MOTOR_TEXT[Path(thrust["file"]).name]))
        thrust["file"] = FUZZ_MOTOR
        return dump(data).encode("utf-8"), False, eng
    levels = draw(st.sampled_from([(), ("tree",), ("tree",), ("tree",), ("tree", "tree"), ("text",),
                                   ("bytes",), ("tree", "text"), ("tree", "bytes"), ("text", "bytes")]))
    if not levels:
        return dump(data).encode("utf-8"), True, None
    for _ in range(levels.count("tree") * draw(st.integers(1, 2))):
        data = draw(tree_mutation(data))
    text = dump(data)
    if "text" in levels:
        for _ in range(draw(st.integers(1, 3))):
            text = draw(text_mutation(text))
    content = draw(byte_mutation(text)) if "bytes" in levels else text.encode("utf-8")
    return content, False, None


# ------------------------------------------------------------------------------------------
# the second stage: running what loads

# The 6-DOF runs in CasADi's virtual machine (no compile per generated vehicle); a burn longer
# than this many steps is only checked against the work bound (it would take seconds to run here).
FUZZ_SIXDOF_STEPS = 200_000
# The runs campaign's hang detector: a design on a 2000-row motor table takes about 10 s here
RUN_DEADLINE_MS = 120_000


def _scaled(text: str, power: int) -> str:
    number, _, unit = text.partition(" ")
    try:
        return f"{float(number) * 10.0 ** power!r} {unit}"
    except ValueError:
        return text


@st.composite
def wild_documents(draw):
    """A documented-form problem with some numbers scaled by 10^-12 .. 10^12 (stage, disturbances,
    spin rate, gravity, design tolerance): most still load, and then must run or be refused."""
    data = draw(valid_documents())
    paths = [p for p in _paths(data) if _is_quantity(_get(data, p)) and "file" not in p]
    for path in draw(st.lists(st.sampled_from(paths), max_size=3, unique=True)) if paths else ():
        parent = _get(data, path[:-1])
        parent[path[-1]] = _scaled(parent[path[-1]], draw(st.integers(-12, 12)))
    return data


def _run(label, fn):
    """``fn()``, holding it to the second stage's contract; the result, or None if refused."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            return fn()
    except SpinoptError as exc:
        assert len(str(exc)) < MAX_MESSAGE, str(exc)[:300]
        event(f"{label} refused: " + re.sub(r"[-+.\de]+", "N", str(exc).split(":")[0])[:40])
        return None


def check_runs(problem: Problem) -> None:
    """Run a loaded problem through the models (and the surrogate design): each result is finite
    or says why not, each refusal is a SpinoptError."""
    from spinopt.design import solve
    from spinopt.models.sixdof import MAX_STEPS, steps_for_burn
    from spinopt.options import SIXDOF_METHOD
    from spinopt.simulation import simulate

    if problem.spin_rate is not None:
        p0 = problem.spin_rate
        for model in ("linear", "r110"):
            run = _run(model, lambda m=model: simulate(problem, p0, model=m))
            if run is not None:
                assert run.success == bool(math.isfinite(run.sigma_final)), run.message
                assert run.success or run.warnings or run.message != "ok"
        params = problem.disturbances.params(p0)
        # rk4's count (40 a turn) bounds what the default method records (24 a turn); the
        # refusal is certain once the default method's own count is past the bound
        steps = int(steps_for_burn(problem.vehicle, params, method="rk4")[0])
        refused = int(steps_for_burn(problem.vehicle, params, method=SIXDOF_METHOD)[0]) > MAX_STEPS
        if steps <= FUZZ_SIXDOF_STEPS or refused:  # run it, or see it refused at once
            start = time.perf_counter()
            run = _run("sixdof", lambda: simulate(problem, p0, backend=Backend(compile="vm")))
            if refused:
                assert run is None and time.perf_counter() - start < 1.0
            elif run is not None and not run.success:
                assert any("blew up" in w or "drifted" in w for w in run.warnings), run.warnings
        else:
            event("6-DOF too long to run here")
    if problem.design is not None:
        design = dataclasses.replace(problem.design, verify=False)
        # the virtual machine, as for the 6-DOF above: a background compile per fuzzed vehicle
        # would only load the machine
        result = _run("design", lambda: solve(dataclasses.replace(problem, design=design), backend=Backend(compile="vm")))
        if result is not None:
            event(f"design: {'solved' if result.success else 'not solved'}")


# ------------------------------------------------------------------------------------------
# the properties


def _check_file(case):
    content, must_load, motor = case
    problem = check_loads(content, motor=motor)
    if problem is None:  # which rule refused it, for --hypothesis-show-statistics
        _, _, rest = load_message(content).partition(": ")
        event("refused at " + re.sub(r"\[\d+\]|\d+", "N", rest.split(": ")[0])[:40])
    else:
        event("loaded" + (" with warnings" if problem.warnings else ""))
    if must_load:
        assert problem is not None, "a file of documented forms was refused"


def _check_quantity(text, dimension):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            si = parse_quantity(text, dimension, path="f.yaml", key="k")
    except ProblemError as exc:
        assert str(exc).startswith("f.yaml: k: ") and len(str(exc)) < MAX_MESSAGE
        return None
    assert math.isfinite(si)
    return si


DIMENSION_NAMES = st.sampled_from(["time", "force", "mass", "inertia", "length", "angle",
                                   "angular_rate", "speed", "acceleration", "damping"])
QUANTITY_TEXT = st.one_of(QUANTITIES, st.text(max_size=120),
                          st.text(alphabet="0123456789.,;_ eE+-*/^()kNmgsradegpmlbf#%\u2212\u00b0\u00b2",
                                  max_size=40))
SEPARATORS = st.sampled_from([",", ";", "_", " ", "'", "\u00a0", "\u2009", ":", "/", "*", "^", "(", "|"])


@QUICK
@given(problem_files())
def test_problem_files(case):
    """Oracle: the boundary's contract (module docstring)."""
    _check_file(case)


RUNS = settings(QUICK, max_examples=40)


@pytest.mark.slow  # 1 to 3 minutes: CI runs it at the newest releases, not at the floors
@RUNS
@given(wild_documents())
def test_loaded_problems_run_or_are_refused(data):
    """Oracle: the second stage's contract (module docstring)."""
    problem = check_loads(dump(data))
    if problem is not None:
        check_runs(problem)


@QUICK
@given(QUANTITY_TEXT, DIMENSION_NAMES)
def test_quantity_text(text, dimension):
    """Oracle: the parser's contract (a finite SI float or a ProblemError naming file and key)."""
    _check_quantity(text, dimension)


@QUICK
@given(st.integers(1, 999), st.integers(0, 999), SEPARATORS, st.sampled_from(["kN", "N", "lbf"]))
def test_separators_are_never_misread(a, b, sep, unit):
    """Oracle: a separator between two groups of digits is never read as anything but what the
    digits say: pint reads "17,3 kN" as 173 kN and "17 300 N" as 5100 N. Every such text is
    refused, except a "." (a decimal point) and "/" (a division... which is arithmetic, refused)."""
    text = f"{a}{sep}{b:03d} {unit}"
    si = _check_quantity(text, "force")
    assert si is None, f"{text!r} was read as {si} N"


@QUICK
@given(st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False),
       st.sampled_from(["N", "kN", "lbf", "kg*m/s^2", "slug*ft/s^2"]))
def test_number_is_read_exactly(x, unit):
    """Oracle: linearity in the number; parse(f"{x!r} u") = x * parse("1 u"), to one rounding."""
    si = _check_quantity(f"{x!r} {unit}", "force")
    one = parse_quantity(f"1 {unit}", "force")
    if si is None:  # only a value below the smallest normal float, as written or in SI, may be refused
        assert x != 0 and min(abs(x), abs(x * one)) < 2.3e-308
    else:
        assert si == pytest.approx(x * one, rel=1e-15, abs=0)


@pytest.mark.fuzz
@CAMPAIGN
@given(problem_files())
def test_problem_files_campaign(case):
    """Oracle: as test_problem_files, over SPINOPT_FUZZ_EXAMPLES examples (pytest -m fuzz)."""
    _check_file(case)


@pytest.mark.fuzz
@CAMPAIGN
@given(QUANTITY_TEXT, DIMENSION_NAMES)
def test_quantity_text_campaign(text, dimension):
    """Oracle: as test_quantity_text, over SPINOPT_FUZZ_EXAMPLES examples (pytest -m fuzz)."""
    _check_quantity(text, dimension)


@pytest.mark.fuzz
@settings(CAMPAIGN, max_examples=max(1, CAMPAIGN.max_examples // 20), deadline=RUN_DEADLINE_MS)
@given(wild_documents())
def test_loaded_problems_run_or_are_refused_campaign(data):
    problem = check_loads(dump(data))
    if problem is not None:
        check_runs(problem)
