"""Problem files: YAML in any consistent units -> validated SI dataclasses.

``load_problem("problems/scout_like.yaml")`` reads a file, ``problem_from_dict(data)`` a parsed
mapping. Every rule is checked here, before anything runs, and a broken rule raises
``ProblemError`` naming the file, the key path, the rule, the value with its unit and the fix.
The file format is documented key by key in ``problems/README.md``; the conventions it follows
(body axes, azimuths, e(phi)) are those of ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from .dispersions import (Dispersions, MonteCarloSpec, check_probability, parse_percent,
                          read_dispersions, read_monte_carlo)
from .backend import Backend
from .errors import ProblemError
from .motors import MotorCurve
from .plausibility import (  # noqa: F401  (re-exported: the lines were defined here)
    G0, ISP_RANGE, MAX_ACCELERATION, MAX_GYRATION_RADIUS, MAX_NOZZLE_ARM_RATIO, MAX_NOZZLE_DISTANCE,
    PHYSICAL_ISP_RANGE, PHYSICAL_MAX_ACCELERATION, plausibility,
)
from .options import COMBINE_CHOICES, DEFAULT_CONFIDENCE, FIND_CHOICES, SURROGATE_CHOICES
from .trajectory_spec import AimSpec, TrajectorySpec, read_aim, read_trajectory
from .units import (DIMENSIONS, RPM, display_unit, echo, format_quantity,
                    parse_quantity, registry, shorten)
from .disturbances import DISTURBANCES
from .vehicle import (DISTURBANCE_DIMENSIONS, DISTURBANCE_NAMES, Disturbance, Disturbances, Vehicle,
                      inertia_is_physical, inertia_violation, max_principal_axis_misalignment)
from .vehicle_reader import (  # noqa: F401  (re-exported: they were defined here)
    MAX_TABLE_ROWS, VEHICLE_OPTIONAL, VEHICLE_SCHEMA, VehicleReader, _close_match, _grid,
)
from .yaml_reader import read_yaml_file


DEFAULT_SPIN_RATE_RANGE = (20.0 * RPM, 400.0 * RPM)  # [rad/s]
# Misalignments at or above this are refused: the models are small-angle (sin(delta) ~ delta).
MAX_MISALIGNMENT = math.radians(10.0)  # [rad]

# The disturbances' file rules come from the registry (``spinopt.disturbances``): the dimension
# of each magnitude, and which are angles held below MAX_MISALIGNMENT.
SMALL_ANGLE_DISTURBANCES = tuple(d.name for d in DISTURBANCES if d.small_angle)
# design.precision (combine: probability): the default, 1 % of the spin, and its range (at 0.1 %
# the samples a 99.73 % bound needs pass ten million; past 20 % the bound's margin decides little)
DEFAULT_PRECISION = 0.01
MIN_PRECISION, MAX_PRECISION = 0.001, 0.2
TOP_KEYS = ("name", "source", "description", "note", "vehicle", "disturbances", "spin_rate",
            "gravity", "design", "dispersions", "monte_carlo", "trajectory")
# combine: probability's refusal (design.find), also the design table's (spinopt.design.methods)
PROBABILITY_SPIN_AND_BUDGET = "spin_and_budget is not available with combine: probability; use min_spin_rate or budget"
DESIGN_KEYS = ("find", "pointing_tolerance", "orbit_tolerance", "combine", "spin_rate_range", "surrogate",
               "verify", "budget", "spin_cost", "probability", "confidence", "precision", "note")
BUDGET_KEYS = ("min", "max", "weight", "fixed", "note")
SOURCE_NOT_GIVEN = "not given"  # Problem.source when the file has no source:
MISSING_HINTS = {
    "name": "every problem needs a name, a short title used in reports and plots",
    "initial_speed": 'missing required key "initial_speed": the speed at ignition, e.g. initial_speed: '
                     "4850 m/s, or a trajectory section (its ignition.speed is the initial speed)",
}


@dataclass(frozen=True)
class BudgetItem:
    """One disturbance in ``design.budget`` [SI unit of that disturbance]."""

    min: float | None = None
    max: float | None = None
    weight: float = 1.0
    fixed: float | None = None


@dataclass(frozen=True)
class DesignSpec:
    """What to design (the problem's ``design`` block) [SI]."""

    find: str  # one of FIND_CHOICES
    # [rad], on sigma at burnout; None when an orbit_tolerance stands in its place
    pointing_tolerance: float | None
    combine: str = "worst_case"  # one of COMBINE_CHOICES
    spin_rate_range: tuple[float, float] = DEFAULT_SPIN_RATE_RANGE  # [rad/s]
    surrogate: str = "linear"  # one of SURROGATE_CHOICES
    verify: bool = True  # verify and correct on the 6-DOF
    budget: dict[str, BudgetItem] = field(default_factory=dict)  # keys from DISTURBANCE_NAMES
    spin_cost: float = 1.0  # weight on log(spin rate) in spin_and_budget
    # combine "probability": sigma within the tolerance with this probability [fraction], shown
    # by a one-sided upper confidence bound at this confidence [fraction]
    probability: float | None = None
    confidence: float | None = None
    # combine "probability": samples are added until the confidence bound's margin costs less than
    # this fraction of the spin (or of the budget's scale) [fraction]
    precision: float | None = None
    # bounds on the orbit at burnout (a trajectory problem: trajectory_spec.OrbitTolerance), in
    # place of or beside pointing_tolerance (spinopt.design.orbit_design)
    orbit_tolerance: object = None


@dataclass(frozen=True)
class Problem:
    """A stage, its disturbances and its spin, as read from a problem file [SI]."""

    name: str
    source: str
    vehicle: Vehicle
    disturbances: Disturbances
    spin_rate: float  # p0 [rad/s]
    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m/s^2] reference axes; zeros when off
    description: str = ""
    path: str | None = None
    design: DesignSpec | AimSpec | None = None  # AimSpec: find: aim (spinopt.trajectory_spec)
    # plausibility warnings from loading (a stage no solid motor could be): "file: key: message"
    warnings: tuple[str, ...] = ()
    dispersions: Dispersions | None = None  # the Monte Carlo's distributions (spinopt.dispersions)
    monte_carlo: MonteCarloSpec | None = None
    # how each time-varying vehicle key was given: "constant", "pair", "table", "follows impulse",
    # "file <path as written>" (thrust); burn_time "given" or "motor file" (the curve's end)
    inputs: dict[str, str] = field(default_factory=dict)
    motor: MotorCurve | None = None  # the thrust curve of vehicle.thrust.file, if any
    trajectory: TrajectorySpec | None = None  # spinopt.trajectory_spec; sets vehicle.initial_speed

    def with_spin_rate(self, spin_rate) -> "Problem":
        """This problem at another spin rate: rad/s, a pint Quantity or text such as ``"150 rpm"``."""
        from .checks import check_spin_rate

        return replace(self, spin_rate=check_spin_rate(spin_rate))

    def with_disturbances(self, disturbances: Disturbances) -> "Problem":
        return replace(self, disturbances=disturbances)


def load_problem(path, *, allow_implausible: bool = False, backend: Backend | None = None) -> Problem:
    """Read and validate a YAML problem file (``problems/README.md`` documents the format).

    The file is read by ``spinopt.yaml_reader.read_yaml_file`` (size, encoding, nesting and alias
    limits), then checked by ``problem_from_dict``. A stage past a physical line (a specific
    impulse outside 50-1000 s, a thrust acceleration above 1000 g: ``spinopt.plausibility``) is
    refused unless ``allow_implausible``, when it loads with a warning. ``backend``: the runtime
    whose cache directory keeps pint's parsed unit definitions, if this read is the process's
    first (``units.registry``); default the default Backend's.
    """
    return problem_from_dict(read_yaml_file(path), path=str(path), allow_implausible=allow_implausible,
                             backend=backend)


def problem_from_dict(data, path: str = "<dict>", *, allow_implausible: bool = False,
                      backend: Backend | None = None) -> Problem:
    """Validate a parsed problem mapping (the YAML shape) and convert it to SI (``backend`` as
    for ``load_problem``)."""
    if backend is not None:
        registry(backend.cache_dir)
    return _Reader(path, allow_implausible).problem(data)


# ----------------------------------------------------------------------------------------------
# Validation and conversion


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _as_float(x) -> float | None:
    """A plain YAML number as a finite float, else None (an int too large for a float included)."""
    if not _is_number(x):
        return None
    try:
        value = float(x)
    except OverflowError:
        return None
    return value if math.isfinite(value) else None


def _key_text(k) -> str:
    """A mapping key as it appears in a key path or a suggestion (bounded, any type)."""
    return shorten(k) if isinstance(k, str) else echo(k)




class _Reader(VehicleReader):
    """Walks one problem mapping; ``self.path`` names the file in every error."""

    def __init__(self, path: str, allow_implausible: bool = False):
        self.path = path
        self.allow_implausible = bool(allow_implausible)
        self.motor: MotorCurve | None = None
        self.inputs: dict[str, str] = {}
        self.notes: list[str] = []  # warnings found while reading the vehicle

    def fail(self, key: str | None, message: str):
        raise ProblemError(message, path=self.path, key=key)

    def q(self, raw, dimension: str, key: str) -> float:
        return parse_quantity(raw, dimension, path=self.path, key=key)

    def mapping(self, raw, key: str | None, valid, required=()) -> dict:
        """``raw`` as a dict whose keys are all in ``valid`` and include ``required``."""
        where = "" if key else "the problem "
        if not isinstance(raw, dict):
            self.fail(key, f"{where}must be a mapping with keys {', '.join(valid)}; got {echo(raw)}")
        for k in raw:
            if k not in valid:
                self.fail(_join(key, k), f'unknown key {echo(k)}{_close_match(k, valid)}; valid keys '
                          f'here: {", ".join(valid)}')
        for k in required:
            if k not in raw or raw[k] is None:
                self.fail(_join(key, k), MISSING_HINTS.get(k, f'missing required key "{k}"; '
                          f'required here: {", ".join(required)}'))
        return raw

    def choice(self, raw, choices, key: str) -> str:
        if not isinstance(raw, str) or raw not in choices:
            self.fail(key, f'must be one of {", ".join(choices)}; got {echo(raw)}{_close_match(raw, choices)}')
        return raw

    def text(self, raw, key: str) -> str:
        if not isinstance(raw, str) or not raw.strip():
            self.fail(key, f"must be a non-empty text; got {echo(raw)}")
        return raw.strip()

    def number(self, raw, key: str, minimum: float, strict: bool) -> float:
        value = _as_float(raw)
        if value is None or value < minimum or (strict and value == minimum):
            rule = f"{'>' if strict else '>='} {minimum:g}"
            finite = "finite " if _is_number(raw) and value is None else ""
            self.fail(key, f"must be a {finite}plain number {rule}; got {echo(raw)}")
        return value

    def pair(self, raw, dimension: str, key: str, what: str) -> tuple[float, float]:
        if not isinstance(raw, list) or len(raw) != 2:
            self.fail(key, f"must be a pair [{what}] such as [{DIMENSIONS[dimension][1]}, "
                           f"{DIMENSIONS[dimension][1]}]; got {echo(raw)}")
        return self.q(raw[0], dimension, f"{key}[0]"), self.q(raw[1], dimension, f"{key}[1]")

    # -- top level --------------------------------------------------------------------------

    def problem(self, data) -> Problem:
        if data is None:
            self.fail(None, "the problem file is empty; start from problems/scout_like.yaml")
        finds_spin = isinstance(data, dict) and isinstance(data.get("design"), dict) and (
            data["design"].get("find") in ("min_spin_rate", "spin_and_budget"))
        required = ("name", "vehicle") + (() if finds_spin else ("spin_rate",))
        self.mapping(data, None, TOP_KEYS, required)
        name = self.text(data["name"], "name")
        # provenance is asked for, not required: a quick what-if file needs none
        source = self.text(data["source"], "source") if data.get("source") is not None else SOURCE_NOT_GIVEN
        trajectory, trajectory_warnings = read_trajectory(data, self)
        vehicle = self.vehicle(data["vehicle"], None if trajectory is None else trajectory.ignition.speed)
        design = self.design(data["design"], trajectory) if data.get("design") is not None else None
        if "spin_rate" in data and data["spin_rate"] is not None:
            spin_rate = self.q(data["spin_rate"], "angular_rate", "spin_rate")
            if spin_rate < 0:
                self.fail("spin_rate", f"must not be negative, got {self.fmt(spin_rate, 'spin_rate')}; "
                          "spin is about the +x body axis: give its magnitude")
        else:  # only when the design searches the spin: start from the top of the range
            spin_rate = design.spin_rate_range[1]
        disturbances = self.disturbances(data.get("disturbances"))
        aim = design if isinstance(design, AimSpec) else None  # no budget, no combine
        design, warnings = self.check_inertia_tensor(vehicle, data.get("disturbances"), disturbances,
                                                     data.get("design"), None if aim else design)
        design = aim or design
        dispersions = (read_dispersions(data["dispersions"], self,
                                        disturbance_dimensions=DISTURBANCE_DIMENSIONS,
                                        small_angle=SMALL_ANGLE_DISTURBANCES,
                                        max_misalignment=MAX_MISALIGNMENT)
                       if data.get("dispersions") is not None else None)
        monte_carlo = (read_monte_carlo(data["monte_carlo"], self, trajectory)
                       if data.get("monte_carlo") is not None else None)
        warnings += self.check_dispersions(vehicle, dispersions, monte_carlo, None if aim else design)
        self.check_surrogate_takes(None if aim else design, disturbances, dispersions, monte_carlo)
        return Problem(
            name=name,
            source=source,
            description=self.text(data["description"], "description") if data.get("description") else "",
            vehicle=vehicle,
            disturbances=disturbances,
            spin_rate=spin_rate,
            gravity=self.gravity(data.get("gravity")),
            path=None if self.path == "<dict>" else self.path,
            design=design,
            warnings=tuple(warnings) + tuple(self.notes) + self.plausibility(vehicle) + tuple(trajectory_warnings),
            dispersions=dispersions,
            monte_carlo=monte_carlo,
            inputs=self.inputs,
            motor=self.motor,
            trajectory=trajectory,
        )

    def check_surrogate_takes(self, design, disturbances: Disturbances, dispersions, monte_carlo) -> None:
        """Refuse a disturbance R-110's closed form has no term for (the registry's
        ``r110_refusal``) where R-110 would meet it (``design.surrogate: r110``, a Monte Carlo of
        ``model: r110``): in ``disturbances``, the budget or the dispersions (the closed form
        would give it no gain)."""
        users = [key for key, uses in (
            ("design.surrogate", design is not None and getattr(design, "surrogate", "linear") == "r110"),
            ("monte_carlo.model", monte_carlo is not None and monte_carlo.model == "r110")) if uses]
        if not users:
            return
        budget = getattr(design, "budget", {}) if design is not None else {}
        for d in DISTURBANCES:
            if d.r110_refusal is None:
                continue
            where = [k for k, present in (
                (f"disturbances.{d.name}", getattr(disturbances, d.name).value != 0),
                (f"design.budget.{d.name}", d.name in budget),
                (f"dispersions.{d.name}", dispersions is not None and dispersions.disturbance(d.name) is not None),
            ) if present]
            if where:
                self.fail(where[0], f"{users[0]} r110 cannot take the {d.label}: {d.r110_refusal}; use "
                          f"linear (or the 6-DOF) there, or remove {d.name}")

    def fmt(self, value: float, name: str, dimension: str | None = None) -> str:
        return format_quantity(value, display_unit(name, dimension))

    def warning(self, key: str, message: str) -> str:
        """A plausibility warning in the form of an error message (file: key: text)."""
        return str(ProblemError(message, path=None if self.path == "<dict>" else self.path, key=key))

    # -- physical checks across keys ---------------------------------------------------------

    def check_inertia_tensor(self, vehicle: Vehicle, raw_disturbances, disturbances: Disturbances,
                             raw_design, design: DesignSpec | None) -> tuple[DesignSpec | None, list[str]]:
        """Refuse a principal-axis misalignment whose inertia tensor is impossible at some time in
        the burn (``vehicle.inertia_violation``), in ``disturbances`` and as a fixed budget value.
        A budget's range is a bound, not a value: the design searches its physical part (its max
        lowered to the limit, with a warning naming the key, the range and the part searched), and
        only a range with no physical part is refused. Warns when the budget has no max for it.
        Returns the design (its range narrowed where needed) and the warnings."""
        name = "principal_axis_misalignment"
        checks = []
        if disturbances.principal_axis_misalignment.value > 0:
            form = raw_disturbances.get(name) if isinstance(raw_disturbances, dict) else None
            checks.append((f"disturbances.{name}" + (".value" if isinstance(form, dict) else ""),
                           disturbances.principal_axis_misalignment.value))
        item = design.budget.get(name) if design is not None else None
        key = f"design.budget.{name}"
        dotted = item is not None and isinstance(raw_design["budget"][name], dict)
        if item is not None and item.fixed is not None:
            checks.append((key + (".fixed" if dotted else ""), item.fixed))
        for where, eps in checks:
            broken = inertia_violation(vehicle, eps)
            if broken is not None:
                self.fail(where, broken[1])
        if item is None or item.fixed is not None:
            return design, []
        limit = max_principal_axis_misalignment(vehicle)
        while limit > 0 and not inertia_is_physical(vehicle, limit):  # the limit itself, to rounding
            limit = math.nextafter(limit, 0.0)
        if item.max is None:
            return design, [self.warning(key, "has no max, so the design may choose a misalignment "
                                         f"above the {self.fmt(limit, name)} this vehicle's inertia "
                                         f"allows (past it the tensor is not physical); add max: "
                                         f"{self.fmt(min(limit, MAX_MISALIGNMENT), name)} or less")]
        if item.max <= limit:
            return design, []
        low = item.min if item.min is not None else 0.0
        given = f"{self.fmt(low, name)} to {self.fmt(item.max, name)}"
        if low >= limit:
            self.fail(key + (".min" if item.min is not None else ""),
                      f"no part of the search range {given} is physical: past "
                      f"{self.fmt(limit, name)} this vehicle's inertia tensor is impossible (the "
                      f"product of inertia J_xe = (I_x(0) - I(0)) tan(2 epsilon)/2 is held while "
                      f"I_x and I change, R-110 eq. 31); give a range below {self.fmt(limit, name)}, "
                      "or check the inertia values")
        budget = {**design.budget, name: replace(item, max=limit)}
        return replace(design, budget=budget), [self.warning(key + ".max", (
            f"the search range {given} reaches past {self.fmt(limit, name)}, where this vehicle's "
            f"inertia tensor stops being physical; the design searches its physical part, "
            f"{self.fmt(low, name)} to {self.fmt(limit, name)}"))]

    def check_dispersions(self, vehicle: Vehicle, dispersions: Dispersions | None,
                          monte_carlo: MonteCarloSpec | None, design: DesignSpec | None) -> list[str]:
        """Rules across sections: a Monte Carlo and a probabilistic design need dispersions, and
        a probabilistic budget scales dispersions by a weight only. Warns when a dispersed
        principal-axis misalignment can exceed what the inertia tensor allows (those samples are
        rejected when drawn)."""
        if monte_carlo is not None and dispersions is None:
            self.fail("monte_carlo", "needs a dispersions section: with every input at its nominal "
                      "value all samples are the same flight; add e.g. dispersions: "
                      "{thrust_misalignment: {distribution: rayleigh, scale: 0.05 deg}}")
        if design is not None and design.combine == "probability":
            if dispersions is None:
                self.fail("design.combine", "probability needs a dispersions section (the "
                          "distributions the probability is over); add one (problems/README.md)")
            if design.find == "spin_and_budget":
                self.fail("design.find", PROBABILITY_SPIN_AND_BUDGET)
            for name, item in design.budget.items():
                key = f"design.budget.{name}"
                if dispersions.disturbance(name) is None:
                    self.fail(key, f"{name} has no entry in dispersions: a probabilistic budget "
                              "scales the dispersions' magnitudes; add its distribution there")
                if item.min is not None or item.max is not None or item.fixed is not None:
                    self.fail(key, "with combine: probability a budget item takes only a weight "
                              "(the design scales this dispersion's magnitudes by weight times one "
                              "common factor); remove min, max and fixed")
        eps = dispersions.principal_axis_misalignment if dispersions is not None else None
        if eps is None:
            return []
        limit = max_principal_axis_misalignment(vehicle)
        top = eps.magnitude.extremes()[1]
        if top <= limit:
            return []
        return [self.warning("dispersions.principal_axis_misalignment", (
            f"reaches {self.fmt(top, 'angle')}, above the {self.fmt(limit, 'angle')} this vehicle's "
            "inertia allows (past it the tensor is not physical): samples beyond it are rejected "
            "when drawn, and reported"))]

    # -- disturbances -----------------------------------------------------------------------

    def magnitude(self, raw, name: str, key: str) -> float:
        """A disturbance magnitude [SI]: not negative, misalignments below MAX_MISALIGNMENT."""
        value = self.q(raw, DISTURBANCE_DIMENSIONS[name], key)
        if value < 0:
            self.fail(key, f"magnitude must not be negative, got {self.fmt(value, name)}; give the "
                      "magnitude and set the direction with azimuth (e.g. azimuth: 180 deg)")
        if name in SMALL_ANGLE_DISTURBANCES and value >= MAX_MISALIGNMENT:
            self.fail(key, f"{self.fmt(value, name)} is too large: spinopt is a small-angle study "
                      "(the linear and R-110 models take sin(delta) ~ delta); misalignments must be "
                      "below 10 deg")
        return value

    def disturbances(self, raw) -> Disturbances:
        if raw is None:
            return Disturbances()
        self.mapping(raw, "disturbances", DISTURBANCE_NAMES + ("note",))
        out = {}
        for name in DISTURBANCE_NAMES:
            if name not in raw:
                continue
            key, entry = f"disturbances.{name}", raw[name]
            if isinstance(entry, dict):
                self.mapping(entry, key, ("value", "azimuth", "note"), ("value",))
                value = self.magnitude(entry["value"], name, f"{key}.value")
                azimuth = self.q(entry.get("azimuth", 0), "angle", f"{key}.azimuth")
            else:
                value, azimuth = self.magnitude(entry, name, key), 0.0
            out[name] = Disturbance(value=value, azimuth=azimuth)
        return Disturbances(**out)

    # -- gravity ----------------------------------------------------------------------------

    def gravity(self, raw) -> tuple[float, float, float]:
        forms = ('off, a list of three accelerations such as [0 m/s^2, 0 m/s^2, -9.81 m/s^2], or '
                 "{vector: [0, 0, -9.81], unit: m/s^2} (reference axes)")
        if raw is None or raw is False or raw in ("off", "none"):
            return (0.0, 0.0, 0.0)
        if isinstance(raw, list) and len(raw) == 3:
            return tuple(self.q(g, "acceleration", f"gravity[{i}]") for i, g in enumerate(raw))
        if isinstance(raw, dict):
            self.mapping(raw, "gravity", ("vector", "unit", "note"), ("vector", "unit"))
            vec, unit = raw["vector"], raw["unit"]
            if not (isinstance(vec, list) and len(vec) == 3 and all(_as_float(g) is not None for g in vec)):
                self.fail("gravity.vector", f"must be three plain numbers such as [0, 0, -9.81] "
                          f"(finite); got {echo(vec)}")
            if not isinstance(unit, str):
                self.fail("gravity.unit", f'must be an acceleration unit such as "m/s^2" or "ft/s^2"; '
                          f"got {echo(unit)}")
            factor = self.q(f"1 {unit}", "acceleration", "gravity.unit")
            out = tuple(_as_float(g) * factor for g in vec)
            if not all(math.isfinite(g) for g in out):
                self.fail("gravity.vector", f"{echo(vec)} {shorten(unit)} is not finite in SI; give "
                          "a finite acceleration such as [0, 0, -9.81]")
            return out
        self.fail("gravity", f"must be {forms}; got {echo(raw)}")

    # -- design -----------------------------------------------------------------------------

    def design(self, raw, trajectory: TrajectorySpec | None = None) -> DesignSpec | AimSpec:
        if isinstance(raw, dict) and raw.get("find") == "aim":  # spinopt.trajectory_spec
            return read_aim(raw, self, trajectory)
        if isinstance(raw, dict) and "target" in raw:
            self.fail("design.target", "is used only by find: aim (the orbit the ignition attitude "
                      "aims at); remove it, or set find: aim")
        orbit_given = isinstance(raw, dict) and raw.get("orbit_tolerance") is not None
        d = self.mapping(raw, "design", DESIGN_KEYS, ("find",) if orbit_given else ("find", "pointing_tolerance"))
        find = self.choice(d["find"], FIND_CHOICES, "design.find")
        tol = None
        if d.get("pointing_tolerance") is not None or not orbit_given:
            tol = self.q(d["pointing_tolerance"], "angle", "design.pointing_tolerance")
            if tol <= 0:
                self.fail("design.pointing_tolerance", f"must be positive, got {self.fmt(tol, 'angle')}")
        out = {"find": find, "pointing_tolerance": tol}
        if "combine" in d:
            out["combine"] = self.choice(d["combine"], COMBINE_CHOICES, "design.combine")
        if orbit_given:
            from .trajectory_spec import read_design_orbit_tolerance

            out["orbit_tolerance"] = read_design_orbit_tolerance(d["orbit_tolerance"], self, trajectory,
                                                                 find, out.get("combine", "worst_case"))
        if "surrogate" in d:
            out["surrogate"] = self.choice(d["surrogate"], SURROGATE_CHOICES, "design.surrogate")
        if "verify" in d:
            if not isinstance(d["verify"], bool):
                self.fail("design.verify", f"must be true or false; got {echo(d['verify'])}")
            out["verify"] = d["verify"]
        if "spin_rate_range" in d:
            lo, hi = self.pair(d["spin_rate_range"], "angular_rate", "design.spin_rate_range", "low, high")
            if not 0 < lo < hi:
                self.fail("design.spin_rate_range", f"needs 0 < low < high; got [{self.fmt(lo, 'spin_rate')}, "
                          f"{self.fmt(hi, 'spin_rate')}]")
            out["spin_rate_range"] = (lo, hi)
        if "spin_cost" in d:
            out["spin_cost"] = self.number(d["spin_cost"], "design.spin_cost", 0.0, strict=False)
        out.update(self.design_probability(d, out.get("combine", "worst_case")))
        budget = d.get("budget")
        if find == "min_spin_rate" and budget is not None:
            self.fail("design.budget", "is used only by find: budget or spin_and_budget; remove it "
                      "or change design.find")
        if find != "min_spin_rate":
            if not budget:
                self.fail("design.budget", f"find: {find} needs a non-empty budget, e.g. "
                          "thrust_misalignment: {min: 0.01 deg, max: 0.5 deg, weight: 1}")
            out["budget"] = self.budget(budget)
        return DesignSpec(**out)

    def design_probability(self, d: dict, combine: str) -> dict:
        """``probability`` (required) and ``confidence`` (default 90 %) of combine: probability."""
        if combine != "probability":
            for k in ("probability", "confidence", "precision"):
                if k in d:
                    self.fail(f"design.{k}", f"applies to combine: probability only (combine is "
                              f"{combine}); remove it or set combine: probability")
            return {}
        if d.get("probability") is None:
            self.fail("design.probability", 'combine: probability needs the probability sigma stays '
                      'within the tolerance, e.g. probability: 99.73 %')
        out = {}
        for k in ("probability", "confidence"):
            if d.get(k) is not None:
                out[k] = check_probability(parse_percent(d[k], path=self.path, key=f"design.{k}"),
                                           path=self.path, key=f"design.{k}")
        out.setdefault("confidence", DEFAULT_CONFIDENCE)
        if d.get("precision") is not None:
            value = parse_percent(d["precision"], path=self.path, key="design.precision")
            if not MIN_PRECISION <= value <= MAX_PRECISION:
                self.fail("design.precision", f"must be from {100 * MIN_PRECISION:g} % to {100 * MAX_PRECISION:g} % "
                          f"of the spin (or of the budget's scale); got {100 * value:g} %: below, the "
                          "samples it needs run into the millions; above, it says little")
            out["precision"] = value
        out.setdefault("precision", DEFAULT_PRECISION)
        return out

    def budget(self, raw) -> dict[str, BudgetItem]:
        self.mapping(raw, "design.budget", DISTURBANCE_NAMES)
        out = {}
        for name, entry in raw.items():
            key = f"design.budget.{name}"
            if not isinstance(entry, dict):  # a bare quantity is shorthand for {fixed: ...}
                out[name] = BudgetItem(fixed=self.magnitude(entry, name, key))
                continue
            self.mapping(entry, key, BUDGET_KEYS)
            vals = {k: self.magnitude(entry[k], name, f"{key}.{k}")
                    for k in ("min", "max", "fixed") if entry.get(k) is not None}
            if "fixed" in vals and ("min" in vals or "max" in vals):
                self.fail(key, "fixed cannot be combined with min or max: a fixed disturbance is not "
                          "designed; give either fixed or min/max")
            if "min" in vals and "max" in vals and vals["min"] > vals["max"]:
                self.fail(key, f"min {self.fmt(vals['min'], name)} exceeds max "
                          f"{self.fmt(vals['max'], name)}; swap them")
            weight = self.number(entry.get("weight", 1.0), f"{key}.weight", 0.0, strict=True)
            out[name] = BudgetItem(weight=weight, **vals)
        return out


def _join(key: str | None, k) -> str:
    return f"{key}.{_key_text(k)}" if key else _key_text(k)
