"""The problem file's ``trajectory`` section: where the stage is fired and how it is pointed.

```yaml
trajectory:
  body: earth                 # options.BODIES
  j2: false                   # optional: true adds the body's J2
  ignition: {altitude: 700 km, speed: 4850 m/s, flight_path_angle: 0 deg, heading: 90 deg,
             latitude: 28.5 deg, longitude: 0 deg}
  attitude: {pitch: 0 deg, yaw: 0 deg}   # optional
```

``read_trajectory`` checks it with the problem reader (``spinopt.problem``), so every rule fails
with the file, the key path, the rule, the value with its unit and the fix, and returns a frozen
SI ``TrajectorySpec`` for ``Problem.trajectory``. The frames and angles are those of
``spinopt.models.orbit`` (docs/orbit.md): inertial frame centred on the body, not rotating, x
through latitude 0 and longitude 0 at ignition, z to the north pole; the body a sphere of its
equatorial radius; speeds inertial. ``problems/README.md`` documents every key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .options import BODIES, BODY_NAMES, Body
from .orbit_quantities import ORBIT_QUANTITIES
from .units import echo, format_quantity

TRAJECTORY_KEYS = ("body", "j2", "ignition", "attitude", "note")
IGNITION_KEYS = ("altitude", "speed", "flight_path_angle", "heading", "latitude", "longitude", "note")
ATTITUDE_KEYS = ("pitch", "yaw", "note")
# Below this altitude a burn in vacuum is not credible: it is the Karman line, where the US
# Standard Atmosphere 1976 density is 5.6e-7 kg/m^3 and rises tenfold every 15 km or so below;
# a 5 km/s stage at 80 km meets a dynamic pressure of about 200 Pa. Warned, not refused.
MIN_VACUUM_ALTITUDE = 100e3  # [m]
# The forms of ``gravity`` that mean no uniform field (spinopt.problem's reader): the only ones a
# trajectory allows beside it
GRAVITY_OFF = (None, False, "off", "none")
FULL_TURN = 2.0 * math.pi
HALF_TURN = math.pi
QUARTER_TURN = 0.5 * math.pi


@dataclass(frozen=True)
class IgnitionSpec:
    """The state at ignition (``trajectory.ignition``) [SI, rad]."""

    altitude: float  # [m] above the equatorial radius
    speed: float  # [m/s], inertial
    flight_path_angle: float  # [rad], above the local horizontal, in (-pi/2, pi/2)
    heading: float  # [rad], from north clockwise, in [0, 2 pi)
    latitude: float  # [rad], in [-pi/2, pi/2]
    longitude: float  # [rad], in (-pi, pi]


@dataclass(frozen=True)
class AttitudeSpec:
    """The body x axis at ignition relative to the velocity (``trajectory.attitude``) [rad]."""

    pitch: float = 0.0  # up in the velocity's vertical plane
    yaw: float = 0.0  # then to the right, about the local vertical


@dataclass(frozen=True)
class TrajectorySpec:
    """A problem's ``trajectory`` section [SI]: the body, whether J2 is on, the ignition state and
    attitude. ``spinopt.models.orbit.ignition(spec)`` gives the inertial state and quaternion."""

    body: str  # a key of options.BODIES
    ignition: IgnitionSpec
    attitude: AttitudeSpec = field(default_factory=AttitudeSpec)
    j2: bool = False

    @property
    def body_constants(self) -> Body:
        return BODIES[self.body]


def _wrap(angle: float, low: float) -> float:
    """``angle`` moved by whole turns into [low, low + 2 pi)."""
    out = math.fmod(angle - low, FULL_TURN)
    out = out + FULL_TURN if out < 0.0 else out
    return low + (0.0 if out >= FULL_TURN else out)


def read_trajectory(data: dict, reader) -> tuple[TrajectorySpec | None, list[str]]:
    """``(TrajectorySpec, warnings)`` from the ``trajectory`` mapping of the problem mapping
    ``data``; ``(None, [])`` without one.

    ``reader`` is the problem reader (``mapping``, ``q``, ``fail``, ``warning``, ``choice``). The
    file's ``vehicle.initial_speed`` and ``gravity`` are errors beside a trajectory (its ignition
    speed is the initial speed; its field is the body's).
    """
    if data.get("trajectory") is None:
        return None, []
    raw_vehicle = data.get("vehicle")
    vehicle_speed_given = isinstance(raw_vehicle, dict) and raw_vehicle.get("initial_speed") is not None
    t = reader.mapping(data["trajectory"], "trajectory", TRAJECTORY_KEYS, ("body", "ignition"))
    if data.get("gravity") not in GRAVITY_OFF:
        reader.fail("gravity", f"a uniform field ({echo(data['gravity'])}) cannot be given with a "
                    "trajectory section, which has its own field: inverse square from trajectory.body "
                    "(plus J2 with trajectory.j2: true); write gravity: off or remove it, or remove "
                    "trajectory for a burn in a uniform field")
    body = reader.choice(t["body"], BODY_NAMES, "trajectory.body")
    b = BODIES[body]
    j2 = t.get("j2", False)
    if not isinstance(j2, bool):
        reader.fail("trajectory.j2", f"must be true or false (true adds J2 = {b.j2:.9g} of {body}); "
                    f"got {echo(j2)}")
    warnings = []
    g = reader.mapping(t["ignition"], "trajectory.ignition", IGNITION_KEYS,
                       tuple(k for k in IGNITION_KEYS if k not in ("note", "speed")))
    if vehicle_speed_given and g.get("speed") is not None:
        reader.fail("vehicle.initial_speed", "and trajectory.ignition.speed are both given: with a "
                    "trajectory the ignition speed is the initial speed; remove vehicle.initial_speed")
    if g.get("speed") is None:
        reader.fail("trajectory.ignition.speed", "missing: the inertial speed at ignition, e.g. speed: "
                    "4850 m/s" + (" (it replaces vehicle.initial_speed: move that value here)"
                                  if vehicle_speed_given else ""))
    key = "trajectory.ignition"
    altitude = reader.q(g["altitude"], "length", f"{key}.altitude")
    if altitude < 0.0:
        reader.fail(f"{key}.altitude", f"{format_quantity(altitude, 'km')} is below the surface of {body} "
                    f"(altitudes are above the equatorial radius, {format_quantity(b.equatorial_radius, 'km')}); "
                    "give the height of the ignition point, e.g. altitude: 700 km")
    if altitude < MIN_VACUUM_ALTITUDE:
        warnings.append(reader.warning(f"{key}.altitude", (
            f"{format_quantity(altitude, 'km')} is below {MIN_VACUUM_ALTITUDE / 1e3:g} km (the Karman "
            "line): the burn is modelled in vacuum, which is not credible in the atmosphere there; "
            "check the unit (km, not m)")))
    if b.equatorial_radius + altitude > b.sphere_of_influence:
        warnings.append(reader.warning(f"{key}.altitude", (
            f"{format_quantity(altitude, 'km')} puts ignition beyond the sphere of influence of {body} "
            f"({format_quantity(b.sphere_of_influence, 'km')} from its centre), where its two-body field "
            "is no model of the motion; check the unit")))
    speed = reader.q(g["speed"], "speed", f"{key}.speed")
    if not speed > 0.0:
        reader.fail(f"{key}.speed", f"must be positive, got {format_quantity(speed, 'm/s')}; give the "
                    "inertial speed at ignition, and its direction with flight_path_angle and heading")
    fpa = _angle(reader, g["flight_path_angle"], f"{key}.flight_path_angle", -QUARTER_TURN, QUARTER_TURN,
                 False, "the flight-path angle is from the local horizontal, strictly between -90 deg "
                 "and 90 deg (a vertical velocity has no heading)")
    heading = _angle(reader, g["heading"], f"{key}.heading", -FULL_TURN, FULL_TURN, True,
                     "the heading is from north, clockwise; give it in [0 deg, 360 deg) (-360 deg to "
                     "360 deg is taken modulo a turn)")
    latitude = _angle(reader, g["latitude"], f"{key}.latitude", -QUARTER_TURN, QUARTER_TURN, True,
                      "a latitude is in [-90 deg, 90 deg]")
    longitude = _angle(reader, g["longitude"], f"{key}.longitude", -FULL_TURN, FULL_TURN, True,
                       "give the longitude in (-180 deg, 180 deg] (-360 deg to 360 deg is taken modulo "
                       "a turn)")
    ignition = IgnitionSpec(altitude=altitude, speed=speed, flight_path_angle=fpa,
                            heading=_wrap(heading, 0.0), latitude=latitude,
                            longitude=0.0 - _wrap(-longitude, -HALF_TURN))
    attitude = _read_attitude(t["attitude"], reader, fpa) if t.get("attitude") is not None else AttitudeSpec()
    return TrajectorySpec(body=body, ignition=ignition, attitude=attitude, j2=j2), warnings


def _angle(reader, raw, key: str, low: float, high: float, closed: bool, rule: str) -> float:
    """An angle of the section [rad], refused outside [low, high] (``closed``) or (low, high)."""
    value = reader.q(raw, "angle", key)
    if not ((low <= value <= high) if closed else (low < value < high)):
        reader.fail(key, f"{format_quantity(value, 'deg')} is out of range: {rule}")
    return value


def _read_attitude(raw, reader, fpa: float) -> AttitudeSpec:
    """``trajectory.attitude`` [rad], given the ignition flight-path angle ``fpa`` [rad] that
    its pitch adds to."""
    a = reader.mapping(raw, "trajectory.attitude", ATTITUDE_KEYS)
    pitch = yaw = 0.0
    if a.get("pitch") is not None:
        pitch = _angle(reader, a["pitch"], "trajectory.attitude.pitch", -QUARTER_TURN, QUARTER_TURN, False,
                       "pitch turns body x up from the velocity in its vertical plane, strictly "
                       "between -90 deg and 90 deg")
        if not -QUARTER_TURN < fpa + pitch < QUARTER_TURN:
            reader.fail("trajectory.attitude.pitch", (
                f"{format_quantity(pitch, 'deg')} with the flight-path angle "
                f"{format_quantity(fpa, 'deg')} points body x at {format_quantity(fpa + pitch, 'deg')} "
                "from the local horizontal: it must stay strictly between -90 deg and 90 deg (a "
                "vertical body axis has no heading to yaw from); give a pitch that keeps it inside"))
    if a.get("yaw") is not None:
        yaw = _angle(reader, a["yaw"], "trajectory.attitude.yaw", -HALF_TURN, HALF_TURN, True,
                     "yaw turns body x to the right of the velocity, in [-180 deg, 180 deg]")
    return AttitudeSpec(pitch=pitch, yaw=yaw)


# ----------------------------------------------------------------------------------------------
# The aim design (``design: {find: aim, target: {...}}``): the ignition attitude that puts the
# undisturbed burnout on a target orbit (spinopt.design.aim)

# The orbit quantities a target may set (orbit_quantities.ORBIT_QUANTITIES, each with its aim
# scale and tolerance), in the order they are read and shown. Each is one equation; the in-plane
# ones are set by pitch, the inclination by yaw.
AIM_TARGETS = ("flight_path_angle", "perigee_altitude", "apogee_altitude", "inclination")
IN_PLANE_TARGETS = ("flight_path_angle", "perigee_altitude", "apogee_altitude")
AIM_KEYS = ("find", "target", "verify", "note")
# Design keys of the other finds, which mean nothing for aim: refused with the reason
AIM_MEANINGLESS = ("pointing_tolerance", "combine", "spin_rate_range", "surrogate", "budget",
                   "spin_cost", "probability", "confidence")
AIM_RULE = ("each target is one equation and each designed angle one unknown: the pitch sets one "
            "of flight_path_angle, perigee_altitude, apogee_altitude (the burn's impulse is fixed, "
            "so the others follow from it), the yaw sets the inclination; give one in-plane "
            "quantity, or the inclination, or one of each (pitch and yaw together)")


@dataclass(frozen=True)
class AimSpec:
    """``design`` with ``find: aim`` [SI]: the targets of the undisturbed burnout orbit
    (``AIM_TARGETS``: a flight-path angle or inclination [rad], a perigee or apogee altitude [m]
    above the equatorial radius), and whether the answer is checked on the 6-DOF."""

    target: dict  # quantity -> value [SI], keys from AIM_TARGETS
    verify: bool = True
    find: str = "aim"

    @property
    def designed(self) -> tuple[str, ...]:
        """The angles the design chooses: ``pitch`` for an in-plane target, ``yaw`` for the
        inclination (the other keeps the file's ``trajectory.attitude``)."""
        return tuple(name for name, wanted in (
            ("pitch", any(k in self.target for k in IN_PLANE_TARGETS)),
            ("yaw", "inclination" in self.target)) if wanted)

    @property
    def pointing_tolerance(self) -> None:
        """None: an aim design has no pointing tolerance (a Monte Carlo of its file has no
        tolerance unless given one)."""
        return None


def read_aim(raw: dict, reader, trajectory: TrajectorySpec | None) -> AimSpec:
    """The ``AimSpec`` of a ``design`` mapping with ``find: aim`` (``reader``: the problem
    reader, as for ``read_trajectory``), every rule of problems/README.md checked."""
    for key in AIM_MEANINGLESS:
        if key in raw:
            reader.fail(f"design.{key}", "means nothing for find: aim, which designs the ignition "
                        "attitude from the undisturbed burn (no disturbance and no spin enter it; "
                        "the 6-DOF check flies the file's disturbances at its spin_rate): remove it, "
                        "or use another find")
    if trajectory is None:
        reader.fail("design.find", "aim needs a trajectory section: it aims the ignition attitude "
                    "for an orbit at burnout, which only a burn in the field of a body has; add "
                    "trajectory (problems/README.md), or use another find")
    if raw.get("target") is None:
        reader.fail("design.target", "missing: find: aim needs the orbit to aim at, e.g. target: "
                    "{flight_path_angle: 0 deg} (a horizontal injection), or a perigee_altitude, "
                    "apogee_altitude or inclination")
    d = reader.mapping(raw, "design", AIM_KEYS, ("find", "target"))
    t = reader.mapping(d["target"], "design.target", tuple(AIM_TARGETS) + ("note",))
    target = {}
    for name in AIM_TARGETS:
        if t.get(name) is None:
            continue
        dimension = ORBIT_QUANTITIES[name].dimension
        key = f"design.target.{name}"
        value = reader.q(t[name], dimension, key)
        if name == "flight_path_angle" and not -QUARTER_TURN < value < QUARTER_TURN:
            reader.fail(key, f"{format_quantity(value, 'deg')} is out of range: a flight-path angle "
                        "is from the local horizontal, strictly between -90 deg and 90 deg")
        if name == "inclination" and not 0.0 <= value <= HALF_TURN:
            reader.fail(key, f"{format_quantity(value, 'deg')} is out of range: an inclination is in "
                        "[0 deg, 180 deg] (above 90 deg: retrograde)")
        if dimension == "length" and value < 0.0:
            reader.fail(key, f"{format_quantity(value, 'km')} is below the surface of "
                        f"{trajectory.body}: an orbit that meets the body is no target; give an "
                        "altitude above the equatorial radius, e.g. 600 km")
        target[name] = value
    if not target:
        reader.fail("design.target", "is empty: give the orbit to aim at, e.g. target: "
                    "{flight_path_angle: 0 deg}")
    in_plane = [k for k in target if k in IN_PLANE_TARGETS]
    if len(in_plane) > 1:
        reader.fail("design.target", f"sets {' and '.join(in_plane)}: {AIM_RULE}")
    verify = d.get("verify", True)
    if not isinstance(verify, bool):
        reader.fail("design.verify", f"must be true or false; got {echo(verify)}")
    return AimSpec(target=target, verify=verify)


# ----------------------------------------------------------------------------------------------
# monte_carlo.orbit_tolerance: bounds on the orbit at burnout (spinopt.montecarlo.orbit)

# The orbit quantities a tolerance may bound, in the order the reader lists them (name ->
# orbit_quantities.OrbitQuantity: its dimension, None a plain number, and display unit). Each is a
# column of the Monte Carlo (montecarlo.orbit.QUANTITIES), which measures the misses.
ORBIT_TOLERANCE_QUANTITIES = {name: ORBIT_QUANTITIES[name] for name in (
    "perigee_altitude", "apogee_altitude", "semi_major_axis", "inclination", "raan",
    "argument_of_perigee", "flight_path_angle", "eccentricity", "c3")}
ORBIT_BOUND_KEYS = ("min", "max", "max_deviation", "note")


@dataclass(frozen=True)
class OrbitBounds:
    """The bounds on one orbit quantity [SI]: ``minimum`` <= value <= ``maximum``, and
    |value - the undisturbed value| <= ``max_deviation``; None where not given."""

    minimum: float | None = None
    maximum: float | None = None
    max_deviation: float | None = None

    def describe(self, name: str) -> str:
        """The bounds in the display unit, e.g. ``min 600 km, max_deviation 0.05 deg``."""
        q = ORBIT_TOLERANCE_QUANTITIES[name]
        dimension, unit = q.dimension, q.display_unit
        parts = []
        for label, value in (("min", self.minimum), ("max", self.maximum), ("max_deviation", self.max_deviation)):
            if value is not None:
                parts.append(f"{label} " + (format_quantity(value, unit) if dimension else f"{value:.6g}"))
        return ", ".join(parts)


@dataclass(frozen=True)
class OrbitTolerance:
    """``monte_carlo.orbit_tolerance``: ``bounds`` by quantity (``ORBIT_TOLERANCE_QUANTITIES``).
    A sample misses it when any bound fails (``montecarlo.orbit.violations``)."""

    bounds: dict = field(default_factory=dict)

    def __hash__(self):
        return hash(tuple(sorted(self.bounds.items())))


def read_orbit_tolerance(raw, reader, trajectory, key: str = "monte_carlo.orbit_tolerance") -> OrbitTolerance:
    """``monte_carlo.orbit_tolerance`` as an ``OrbitTolerance`` [SI], every rule checked with the
    problem reader (file, key, rule, value with its unit, fix)."""
    if trajectory is None:
        reader.fail(key, "needs a trajectory section: the orbit at burnout exists only for a burn "
                    "in the field of a body; add trajectory (problems/README.md), or remove "
                    "orbit_tolerance")
    known = tuple(ORBIT_TOLERANCE_QUANTITIES)
    t = reader.mapping(raw, key, known + ("note",))
    bounds = {}
    for name in known:
        if t.get(name) is None:
            continue
        k = f"{key}.{name}"
        b = reader.mapping(t[name], k, ORBIT_BOUND_KEYS)
        q = ORBIT_TOLERANCE_QUANTITIES[name]
        dimension, unit = q.dimension, q.display_unit

        def value(label):
            if b.get(label) is None:
                return None
            if dimension is None:
                v = b[label]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    reader.fail(f"{k}.{label}", f"must be a plain number (the eccentricity has no "
                                f"unit), e.g. 0.05; got {echo(v)}")
                return float(v)
            return reader.q(b[label], dimension, f"{k}.{label}")

        def shown(v):
            return format_quantity(v, unit) if dimension else f"{v:.6g}"
        lo, hi, dev = value("min"), value("max"), value("max_deviation")
        if lo is None and hi is None and dev is None:
            reader.fail(k, f"gives no bound: give min, max or max_deviation, e.g. {name}: "
                        + {"length": "{min: 600 km}", "angle": "{max_deviation: 0.05 deg}",
                           "specific_energy": "{min: 12.5 km^2/s^2}"}.get(dimension, "{max: 0.06}"))
        if lo is not None and hi is not None and lo > hi:
            reader.fail(k, f"min {shown(lo)} is above max {shown(hi)}: no orbit meets it; swap them "
                        "or widen the range")
        if dev is not None and dev < 0.0:
            reader.fail(f"{k}.max_deviation", f"{shown(dev)} is negative: it bounds |value - the "
                        "undisturbed value|; give a positive deviation")
        bounds[name] = OrbitBounds(lo, hi, dev)
    if not bounds:
        reader.fail(key, f"is empty: give a bound on one of {', '.join(known)}, e.g. "
                    "{perigee_altitude: {min: 600 km}}")
    return OrbitTolerance(bounds)


# What design.orbit_tolerance refuses (key design.orbit_tolerance): the reader's words, and the
# design table's (spinopt.design.methods) for a problem built in Python
ORBIT_TOLERANCE_SPIN_AND_BUDGET = (
    "applies to find: min_spin_rate or budget (the spin and budget together trade the spin against "
    "the budget on sigma alone); set find: min_spin_rate or budget, or remove orbit_tolerance")
ORBIT_TOLERANCE_RSS = (
    "takes combine: worst_case (the worst flight over the azimuths) or probability (a share of the "
    "flights); combine: rss has no orbit to bound; change combine or remove orbit_tolerance")


def read_design_orbit_tolerance(raw, reader, trajectory, find: str, combine: str) -> OrbitTolerance:
    """``design.orbit_tolerance`` (``spinopt.design.orbit_design``): the form of
    ``monte_carlo.orbit_tolerance``, for ``find: min_spin_rate`` or ``budget``, worst case or
    probability."""
    key = "design.orbit_tolerance"
    if find == "spin_and_budget":
        reader.fail(key, ORBIT_TOLERANCE_SPIN_AND_BUDGET)
    if combine == "rss":
        reader.fail(key, ORBIT_TOLERANCE_RSS)
    return read_orbit_tolerance(raw, reader, trajectory, key=key)

