"""One result base (``spinopt.status.Outcome``): ``status``, ``message``, ``warnings``,
``success``, the common part of ``to_dict`` and ``to_pandas`` are declared once, and every result
type inherits them.

Oracles: invariants of the contract. Each result class's own declarations, read from the class
(none redeclares what the base holds); for every status, ``success`` is ``status is Status.OK``
and ``to_dict`` says both; a result that is not a table refuses ``to_pandas`` naming what it has.
"""

import dataclasses

import numpy as np
import pytest

import spinopt
from spinopt.codegen.result import ExportResult
from spinopt.design.aim_result import AimDesign
from spinopt.design.result import Design
from spinopt.errors import SpinoptError
from spinopt.montecarlo.result import MonteCarloResult
from spinopt.simulation import Sweep, Trajectory
from spinopt.status import Outcome, Status
from spinopt.study.run import Study
from spinopt.units import RPM

RESULT_TYPES = [Trajectory, Sweep, MonteCarloResult, Design, AimDesign,
                ExportResult, Study]
COMMON = ("status", "message", "warnings")


@pytest.mark.parametrize("cls", RESULT_TYPES, ids=lambda c: c.__name__)
def test_the_common_part_is_declared_once_in_the_base(cls):
    """Invariant: every result type is an Outcome, and no class below the base declares status,
    message, warnings, success or the common to_dict part again: they are the base's fields."""
    assert issubclass(cls, Outcome)
    for klass in cls.__mro__:
        if klass is Outcome or not issubclass(klass, Outcome):
            continue
        own = set(vars(klass).get("__annotations__", {})) | set(vars(klass))
        assert not own & {*COMMON, "success", "failure_note"}, (klass.__name__, own & {*COMMON, "success"})
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for name in COMMON:  # keyword-only, so each result keeps its own positional fields in front
        assert fields[name].kw_only and fields[name] is not None


class _Orbit:
    """An orbit that is only its plain data (AimDesign.to_dict asks no more of it)."""

    def to_dict(self):
        return {}


class _Study(Study):
    """A study whose conclusions are not drawn (they need its 6-DOF sweeps, hours of burns)."""

    def conclusions(self):
        return []


def _results(scout, tmp_path):
    """One instance of each result type: run where it is cheap, made from its fields otherwise."""
    sweep = spinopt.sweep(scout, [40 * RPM, 400 * RPM], models=["linear"])
    design = dict(find="min_spin_rate", combine="worst_case", surrogate="linear",
                  pointing_tolerance=0.01, spin_rate=10.0, budget={})
    return [
        spinopt.simulate(scout, model="linear"),
        sweep,
        MonteCarloResult(model="linear", samples=0, seed=1, spin_rate=10.0, probability=0.9973,
                         confidence=0.9, columns={}, statistics=None),
        Design(**design),
        AimDesign({}, ("pitch",), {"pitch": 0.0, "yaw": 0.0}, _Orbit(), np.zeros(6), {}, {}),
        ExportResult(tmp_path, ("rhs",), [], {}),
        _Study(("s", None), sweep.spin_rates, sweeps={("s", "thrust_misalignment", False): sweep}),
    ]


def test_every_result_s_to_dict_carries_the_common_part_and_success_follows_status(scout, tmp_path):
    """Invariant, for every status of every result type: success is status is OK, and to_dict
    carries status as its string, success, message and the warnings, a copy of the list."""
    results = _results(scout, tmp_path)
    assert [type(r) for r in results] == [_Study if c is Study else c for c in RESULT_TYPES]
    for result in results:
        for status in Status:
            r = dataclasses.replace(result, status=status, message=f"why {status}", warnings=["w"])
            assert r.success is (status is Status.OK)
            d = r.to_dict()
            assert (d["status"], d["success"], d["message"], d["warnings"]) == (
                status.value, status is Status.OK, f"why {status}", ["w"]), type(r).__name__
            assert d["warnings"] is not r.warnings
            assert r.failure_note() == ("" if status is Status.OK else f"; {status.value.upper()}: why {status}")


def test_a_result_that_is_not_a_table_says_what_it_has_instead(tmp_path):
    """The base's to_pandas refuses with the class's own NOT_A_TABLE, naming where its numbers are."""
    with pytest.raises(SpinoptError, match=r"ExportResult is not a table.*files.*checks"):
        ExportResult(tmp_path, ("rhs",), [], {}).to_pandas()
    with pytest.raises(SpinoptError, match=r"Study is not a table.*Sweep.*to_pandas"):
        Study(("s", None), np.zeros(2)).to_pandas()
