"""The result of an aim design (``find: aim``, ``design.aim``): ``AimDesign`` and its records."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import SpinoptError
from ..models.injection import summary_rows
from ..orbit_quantities import ORBIT_QUANTITIES, OrbitalElements, OrbitDeviation
from ..problem import Problem
from ..status import Outcome
from ..text import format_duration
from ..trajectory_spec import AIM_TARGETS


def value_text(quantity: str, value: float | None, sign: str = "") -> str:
    """``"1600 km"``: the SI value of an orbit quantity (``ORBIT_QUANTITIES``) in its display unit."""
    return ORBIT_QUANTITIES[quantity].format(value, sign, digits=9)


def describe(quantity: str, value: float | None, sign: str = "") -> str:
    """``"apogee altitude 1600 km"`` for an orbit quantity and its SI value."""
    return f"{ORBIT_QUANTITIES[quantity].label} {value_text(quantity, value, sign)}"


def in_units(values: dict) -> dict:
    """A mapping quantity -> SI value as JSON keys with units (``apogee_altitude_km``)."""
    return {ORBIT_QUANTITIES[k].json_key: ORBIT_QUANTITIES[k].shown(v) for k, v in values.items()}


@dataclass(frozen=True)
class AimSolver:
    """How the aim NLP went: IPOPT's iterations over every start, the starts, IPOPT's status of
    the chosen solve, and how the functions ran."""

    ipopt_iterations: int = 0
    starts: int = 0
    ipopt_status: str = ""
    native: str = "virtual machine (the aim NLP: a few angles, exact derivatives by AD, no build)"


@dataclass(frozen=True)
class AimCheck:
    """The designed attitude flown on the 6-DOF (``simulate``) at the file's spin rate: with every
    disturbance zero (``undisturbed``, and its miss of each target [SI]) and with the file's
    disturbances (``disturbed``, its ``deviation`` from the undisturbed orbit, ``sigma`` [rad])."""

    spin_rate: float  # [rad/s]
    undisturbed: OrbitalElements
    miss: dict
    disturbed: OrbitalElements
    deviation: OrbitDeviation
    sigma: float  # [rad]
    model: str  # "sixdof (dp5_nonrolling, 1440 steps)"

    def to_dict(self) -> dict:
        return {"spin_rate_rpm": self.spin_rate * 60.0 / (2.0 * math.pi), "model": self.model,
                "undisturbed": {"orbit": self.undisturbed.to_dict(), "miss": in_units(self.miss)},
                "disturbed": {"orbit": self.disturbed.to_dict(), "orbit_deviation": self.deviation.to_dict(),
                              "sigma_deg": math.degrees(self.sigma)}}


@dataclass(eq=False)
class AimDesign(Outcome):
    """An aim design (``spinopt.design.aim``): the ignition attitude [rad] whose undisturbed
    burnout meets ``target`` [SI], the orbit it reaches, and its 6-DOF check.

    ``status``: ok (met, and the 6-DOF check agrees, or no check asked), infeasible (out of
    reach: ``attitude``, ``orbit`` and ``miss`` are then the closest the burn comes), not verified
    (the 6-DOF misses the target by more than the tolerance). ``miss``: each target quantity of
    ``orbit`` minus its target [SI]; ``tolerance``: what meeting it means [SI]."""

    target: dict  # quantity -> [SI]
    designed: tuple[str, ...]  # "pitch", "yaw"
    attitude: dict  # "pitch", "yaw" -> [rad]
    orbit: OrbitalElements  # of the undisturbed burnout at ``attitude``
    burnout_state: np.ndarray  # (6,) [m, m/s, inertial]
    miss: dict
    tolerance: dict
    sixdof: AimCheck | None = None
    solver: AimSolver = field(default_factory=AimSolver)
    timings: dict = field(default_factory=dict)  # nlp_seconds, sixdof_seconds, total_seconds
    problem: Problem | None = None
    find: str = "aim"

    NOT_A_TABLE = "its answer is the attitude (attitude, pitch_deg, yaw_deg) and the orbit (orbit); to_dict() gives them"

    @property
    def pitch_deg(self) -> float:
        return math.degrees(self.attitude["pitch"])

    @property
    def yaw_deg(self) -> float:
        return math.degrees(self.attitude["yaw"])

    def to_dict(self) -> dict:
        """Plain data for JSON: ``attitude`` (``pitch_deg``, ``yaw_deg``), ``orbit``
        (``OrbitalElements.to_dict``), ``target``, ``miss`` and ``tolerance`` in the orbit's keys
        and units, ``sixdof`` (the check, null without one)."""
        return {
            **super().to_dict(),
            "find": self.find, "target": in_units(self.target), "designed": list(self.designed),
            "attitude": {"pitch_deg": self.pitch_deg, "yaw_deg": self.yaw_deg},
            "orbit": self.orbit.to_dict(), "miss": in_units(self.miss),
            "tolerance": in_units(self.tolerance),
            "sixdof": None if self.sixdof is None else self.sixdof.to_dict(),
            "solver": asdict(self.solver), "timings": dict(self.timings),
            "source": self.problem.source if self.problem is not None else None,
            "options": self.problem.vehicle.options() if self.problem is not None else None,
        }

    def summary_rows(self) -> list[tuple[str, str]]:
        """The command line's text: the target, the attitude, the orbit, the miss, the 6-DOF check."""
        rows = [("problem", self.problem.name if self.problem is not None else "stage"),
                ("find", "aim (the undisturbed burn, IPOPT)"),
                ("target", ", ".join(describe(k, v) for k, v in self.target.items())),
                ("status", str(self.status)),
                ("attitude", f"pitch {self.pitch_deg:.9g} deg{' (designed)' * ('pitch' in self.designed)}, "
                             f"yaw {self.yaw_deg:.9g} deg{' (designed)' * ('yaw' in self.designed)}"),
                ("miss", ", ".join(describe(k, v, "+") for k, v in self.miss.items()))]
        rows += [(label if k else "undisturbed " + label, text)
                 for k, (label, text) in enumerate(summary_rows_of(self.orbit))]
        if self.sixdof is not None:
            c = self.sixdof
            rows.append(("6-DOF check, no disturbance", ", ".join(describe(k, v, "+") for k, v in c.miss.items())
                         + f" from the target ({c.model}, {c.spin_rate * 60 / (2 * math.pi):.6g} rpm)"))
            rows.append(("6-DOF, the file's disturbances",
                         f"sigma {math.degrees(c.sigma):.6g} deg; " + summary_rows_of(c.disturbed)[0][1]))
            d = c.deviation
            rows.append(("  deviation", ", ".join(describe(k, getattr(d, k), "+") for k in AIM_TARGETS)))
        t = self.timings
        rows.append(("iterations", f"{self.solver.ipopt_iterations} IPOPT iterations from {self.solver.starts} starts"))
        rows.append(("time", f"{format_duration(t.get('total_seconds', 0.0))} (NLP "
                             f"{format_duration(t.get('nlp_seconds', 0.0))}, 6-DOF "
                             f"{format_duration(t.get('sixdof_seconds', 0.0))})"))
        return rows + [("result", self.message)]

    def __repr__(self) -> str:
        name = self.problem.name if self.problem is not None else "stage"
        return (f"AimDesign({name}: pitch {self.pitch_deg:.6g} deg, yaw {self.yaw_deg:.6g} deg for "
                f"{', '.join(describe(k, v) for k, v in self.target.items())}; {self.status})")

    def plot(self, path=None, ax=None):
        """An aim design has no figure (its answer is two angles and an orbit): refused."""
        raise SpinoptError("find: aim has no plot (its answer is the attitude and the orbit, "
                           "printed); remove --plot", argument="plot")


def summary_rows_of(elements: OrbitalElements) -> list[tuple[str, str]]:
    """The orbit lines of ``models.injection.summary_rows`` for one orbit."""
    return [row for row in summary_rows(_Orbit(elements)) if not row[0].startswith(("orbit deviation", "  a, e"))]


class _Orbit:
    """An ``Injection``-shaped view of one orbit for ``summary_rows`` (its deviation lines dropped)."""

    def __init__(self, elements: OrbitalElements):
        self.elements, self.notes, self.method = elements, (), ""
        self.deviation = OrbitDeviation(**{k: None for k in OrbitDeviation.__dataclass_fields__ if k != "notes"})
