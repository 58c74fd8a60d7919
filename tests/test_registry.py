"""The disturbance registry (``spinopt.disturbances``) is the one definition every table derives from.

Oracle: invariants. Each table the package reads (the parameter vector, the file reader's rules,
the display units, the messages, the dispersions' fields, the Monte Carlo's columns, the linear
model's forcing) has exactly the registry's entries, in its order; and the problem files' docs
(problems/README.md) list exactly the registry's disturbances with their units.
"""

import re
from dataclasses import fields
from pathlib import Path

from spinopt import dispersions, problem, units, vehicle
from spinopt.design import messages
from spinopt.disturbances import DISTURBANCES, disturbance
from spinopt.models import linear, r110
from spinopt.montecarlo import sampling

README = Path(__file__).resolve().parent.parent / "problems" / "README.md"
NAMES = tuple(d.name for d in DISTURBANCES)


def test_parameter_vector_is_the_registry():
    """The parameter vector: the spin, then each disturbance's magnitude and azimuth."""
    assert vehicle.DISTURBANCE_NAMES == NAMES
    assert vehicle.PARAM_NAMES == ("spin_rate",) + tuple(x for n in NAMES for x in (n, n + "_azimuth"))
    assert vehicle.PARAM_UNITS[1::2] == tuple(d.si_unit for d in DISTURBANCES)
    assert set(vehicle.PARAM_UNITS[2::2]) == {"rad"}
    assert tuple(f.name for f in fields(vehicle.Disturbances)) == NAMES


def test_every_table_has_the_registry_entries():
    """Labels, dimensions, units, advice, small-angle rules, dispersions and columns: one source."""
    assert vehicle.DISTURBANCE_LABELS == {d.name: d.label for d in DISTURBANCES}
    assert vehicle.DISTURBANCE_DIMENSIONS == {d.name: d.dimension for d in DISTURBANCES}
    assert all(d.dimension in units.DIMENSIONS for d in DISTURBANCES)
    assert all(units.DISPLAY_UNITS[d.name] == d.display_unit for d in DISTURBANCES)
    assert messages.FIX_HINTS == {d.name: d.fix for d in DISTURBANCES}
    assert problem.SMALL_ANGLE_DISTURBANCES == sampling.SMALL_ANGLE == tuple(
        d.name for d in DISTURBANCES if d.small_angle)
    assert tuple(f.name for f in fields(dispersions.Dispersions))[:len(NAMES)] == NAMES
    assert set(sampling.COLUMNS) >= {c for n in NAMES for c in (n, n + "_azimuth")}
    assert len(sampling.COLUMNS) == len(set(sampling.COLUMNS))
    assert linear.MOMENT_SOURCES == tuple(d.name for d in DISTURBANCES if d.linear.moment)
    assert linear.COMPONENT_NAMES == tuple(c for d in DISTURBANCES for c in d.components())
    assert all(len(d.scale_laws) == len(d.components()) for d in DISTURBANCES)
    assert set(r110.MOMENT_SOURCES) <= set(linear.MOMENT_SOURCES)


def test_an_unknown_name_lists_the_registry():
    try:
        disturbance("thrust_wobble")
    except KeyError as e:
        assert all(n in str(e) for n in NAMES)
    else:
        raise AssertionError("no KeyError")


def _docs_table() -> list[list[str]]:
    text = README.read_text()
    section = text[text.index("### `disturbances`"):]
    rows = []
    for line in section.splitlines()[1:]:
        if line.startswith("### "):
            break
        if line.startswith("| `"):
            rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def test_docs_table_lists_exactly_the_registry():
    """problems/README.md's table of disturbances: the registry's keys, symbols, dimensions and
    units, in order, and the small-angle rule on exactly the small-angle ones."""
    rows = _docs_table()
    assert [r[0].strip("`") for r in rows] == list(NAMES)
    for row, d in zip(rows, DISTURBANCES):
        key, symbol, dimension, si, display, rule = row
        assert symbol.strip("`") == d.symbol, d.name
        assert dimension == d.dimension.replace("_", " "), d.name
        assert (si, display) == (d.si_unit, d.display_unit), d.name
        assert bool(re.search(r"< 10 deg", rule)) == d.small_angle, d.name
