"""The quantities of an orbit, each defined once, and the records that hold them.

An orbit quantity (``OrbitQuantity``) is one field of the osculating orbit: its SI unit, the
unit it is shown in (text and ``--json`` keys) and the factor to it, the dimension the problem
reader reads a value of it in, its label, whether it is an angle of orientation (given in
[0, 360 deg), its differences wrapped to (-180, 180] deg), the output of
``models.orbit.element_function`` that gives it smoothly, and, for a target of ``find: aim``, the
scale of its constraint and the tolerance it is met to. ``ORBIT_QUANTITIES`` holds them by name,
in the order of the fields of ``OrbitalElements``. Everything that shows, reads, differences or
aims at an orbit quantity reads it here by name and attribute: the element results
(``OrbitalElements``, ``OrbitDeviation``, below), the orbit of a run (``models.injection``), the
Monte Carlo's columns and statistics (``montecarlo.orbit``), the problem reader's orbit tolerance
and aim target (``trajectory_spec``), the orbit-tolerance design and the aim design
(``design.orbit_design``, ``design.aim``).

Which quantities a consumer shows, and in what order, is the consumer's choice (a tuple of names
there: ``montecarlo.orbit.QUANTITIES``, ``trajectory_spec.ORBIT_TOLERANCE_QUANTITIES``,
``trajectory_spec.AIM_TARGETS``); what a quantity is, is decided here.

The records are plain SI data [m, s, rad, m^2/s^2]: ``models.orbit.orbital_elements`` computes
them from a state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

FULL_TURN = 2.0 * math.pi
_KM, _DEG = 1e-3, 180.0 / math.pi  # the factors from m and rad to km and deg


def full_turn(angle):
    """An angle [rad] moved by whole turns into [0, 2 pi): a float for a float, an array for an
    array (``fmod``, exact, then one turn up)."""
    if isinstance(angle, np.ndarray):
        out = np.fmod(angle, FULL_TURN)
        out = np.where(out < 0.0, out + FULL_TURN, out)
        return np.where(out >= FULL_TURN, 0.0, out)
    out = math.fmod(angle, FULL_TURN)
    out = out + FULL_TURN if out < 0.0 else out
    return 0.0 if out >= FULL_TURN else out


def half_turn(angle):
    """An angle [rad] moved by whole turns into (-pi, pi] (a float or an array, as ``full_turn``)."""
    out = full_turn(angle)
    if isinstance(out, np.ndarray):
        return np.where(out > math.pi, out - FULL_TURN, out)
    return out - FULL_TURN if out > math.pi else out


@dataclass(frozen=True, kw_only=True)
class OrbitQuantity:
    """One quantity of the osculating orbit, held in SI and shown in ``display_unit`` (built by
    keyword: every attribute is read by name)."""

    name: str  # the field of OrbitalElements and OrbitDeviation
    label: str  # in the user's words, for text
    si_unit: str  # what the value is in (pint's spelling; "1": a plain number)
    display_unit: str  # what text and --json show it in ("": a plain number)
    factor: float  # display value = SI value * factor
    dimension: str | None  # units.DIMENSIONS key a file gives it in (None: a plain number, or no file does)
    orientation: bool = False  # an angle of orientation: in [0, 2 pi), differences in (-pi, pi]
    row: str | None = None  # its output of models.orbit.element_function (None: not smooth there)
    aim_scale: float | None = None  # find: aim's constraint is the miss over this [SI]
    aim_tolerance: float | None = None  # find: aim meets the target to within this [SI]

    @property
    def angle(self) -> bool:
        """Whether the quantity is an angle (in rad)."""
        return self.si_unit == "rad"

    @property
    def json_key(self) -> str:
        """Its key in ``--json``: the name and the display unit, ``perigee_altitude_km``,
        ``c3_km2_s2`` (a plain number: the name alone)."""
        return self.key(self.name)

    def key(self, stem: str) -> str:
        """A ``--json`` key of a value of the quantity in its display unit: ``key("mean")`` is
        ``mean_km`` for an altitude, ``mean_km2_s2`` for C3, ``mean`` for the eccentricity."""
        suffix = self.display_unit.replace("^", "").replace("/", "_")
        return f"{stem}_{suffix}" if suffix else stem

    def wrap(self, difference):
        """A difference of two values [SI] as the quantity takes it: for an angle of orientation
        moved by whole turns into (-pi, pi] (a RAAN of 359 deg against 1 deg is 2 deg off), else
        as it is. A float for a float, an array for an array."""
        return half_turn(difference) if self.orientation else difference

    def shown(self, value) -> float | None:
        """An SI value in the display unit (None stays None)."""
        return None if value is None else float(value) * self.factor

    def format(self, value, sign: str = "", digits: int = 6) -> str:
        """An SI value as text in the display unit, ``"600.5 km"`` (``sign`` ``"+"``: always
        signed; None: ``"none"``)."""
        if value is None:
            return "none"
        return f"{value * self.factor:{sign}.{digits}g} {self.display_unit}".rstrip()


def _quantities(*items: OrbitQuantity) -> dict[str, OrbitQuantity]:
    return {q.name: q for q in items}


def _length(name: str, label: str, **more) -> OrbitQuantity:
    return OrbitQuantity(name=name, label=label, si_unit="m", display_unit="km", factor=_KM,
                         dimension="length", row=f"{name}_m", **more)


def _angle(name: str, label: str, *, orientation: bool, smooth: bool = True, **more) -> OrbitQuantity:
    return OrbitQuantity(name=name, label=label, si_unit="rad", display_unit="deg", factor=_DEG,
                         dimension="angle", orientation=orientation, row=f"{name}_rad" if smooth else None,
                         **more)


def _energy(name: str, label: str) -> OrbitQuantity:
    return OrbitQuantity(name=name, label=label, si_unit="m^2/s^2", display_unit="km^2/s^2",
                         factor=_KM**2, dimension="specific_energy", row=f"{name}_m2_s2")


# The aim design's constraints are misses over 1 km and 1 deg, all of order one. Its tolerances:
# 1 mm of altitude and 1e-8 rad (6e-7 deg) of angle; the undisturbed burn's velocity is within
# 4e-13 of its converged value (models.sixdof_reference.REFERENCE_RESOLUTION), which moves the
# apogee by 0.05 mm and the angles by 1e-13 rad: the tolerance is far above what the burn can
# resolve and far below what matters.
_AIM_LENGTH = {"aim_scale": 1e3, "aim_tolerance": 1e-3}
_AIM_ANGLE = {"aim_scale": math.radians(1.0), "aim_tolerance": 1e-8}

ORBIT_QUANTITIES: dict[str, OrbitQuantity] = _quantities(
    _length("semi_major_axis", "semi-major axis"),
    OrbitQuantity(name="eccentricity", label="eccentricity", si_unit="1", display_unit="", factor=1.0,
                  dimension=None, row="eccentricity"),
    _angle("inclination", "inclination", orientation=False, **_AIM_ANGLE),
    _angle("raan", "RAAN", orientation=True),
    _angle("argument_of_perigee", "argument of perigee", orientation=True),
    _angle("true_anomaly", "true anomaly", orientation=True),
    _length("perigee_altitude", "perigee altitude", **_AIM_LENGTH),
    _length("apogee_altitude", "apogee altitude", **_AIM_LENGTH),
    OrbitQuantity(name="period", label="period", si_unit="s", display_unit="s", factor=1.0,
                  dimension="time"),  # no row: the element function leaves it out (a^3 < 0 past escape)
    _angle("flight_path_angle", "flight-path angle", orientation=False, **_AIM_ANGLE),
    _energy("c3", "C3"),
    _length("perigee_radius", "perigee radius"),
    _length("apogee_radius", "apogee radius"),
    _energy("specific_energy", "specific energy"),
    # no file gives an angular momentum: it has no dimension of the problem reader
    OrbitQuantity(name="angular_momentum", label="angular momentum", si_unit="m^2/s",
                  display_unit="km^2/s", factor=_KM**2, dimension=None, row="angular_momentum_m2_s"),
    _angle("argument_of_latitude", "argument of latitude", orientation=True),
    # the equatorial orbit's angles, from +x: computed apart from the element function (no row)
    _angle("true_longitude", "true longitude", orientation=True, smooth=False),
    _angle("longitude_of_perigee", "longitude of perigee", orientation=True, smooth=False),
)


def _plain(values: dict, notes) -> dict:
    """The values [SI] by quantity as their ``--json`` keys in display units, and the notes."""
    out = {q.json_key: q.shown(values[name]) for name, q in ORBIT_QUANTITIES.items()}
    out["notes"] = list(notes)
    return out


@dataclass(frozen=True)
class OrbitalElements:
    """The osculating (Keplerian) orbit of a state, inertial frame [SI: m, s, rad, m^2/s^2].

    ``None`` marks what the orbit does not have, with the reason in ``notes`` (never NaN):
    escape (C3 > 0) and parabolic orbits have no apogee and no period, a parabola no semi-major
    axis (a hyperbola's is negative); a circular orbit (e below ``models.orbit.ECCENTRICITY_TOL``)
    has no argument of perigee and no true anomaly (the argument of latitude, or in the
    equatorial case the true longitude, locates the state); an equatorial orbit (i or 180 deg - i
    below ``models.orbit.INCLINATION_TOL``) has no RAAN and no argument of perigee (the longitude
    of perigee, or the true longitude, instead). Angles of orientation in [0, 2 pi); altitudes
    above the equatorial radius. The fields are the ``ORBIT_QUANTITIES``.
    """

    semi_major_axis: float | None  # a [m]; negative for a hyperbola, None for a parabola
    eccentricity: float  # e [-]
    inclination: float  # i [rad], in [0, pi]
    raan: float | None  # right ascension of the ascending node, from +x about +z [rad]
    argument_of_perigee: float | None  # from the ascending node, in the direction of motion [rad]
    true_anomaly: float | None  # from perigee, in the direction of motion [rad]
    perigee_altitude: float  # r_p - R [m] (negative: the orbit meets the body)
    apogee_altitude: float | None  # r_a - R [m]
    period: float | None  # 2 pi sqrt(a^3 / mu) [s]
    flight_path_angle: float  # of the velocity above the local horizontal [rad]
    c3: float  # 2 E [m^2/s^2], positive for escape
    perigee_radius: float  # [m]
    apogee_radius: float | None  # [m]
    specific_energy: float  # E = v^2/2 - mu/r [m^2/s^2]
    angular_momentum: float  # |r x v| [m^2/s]
    argument_of_latitude: float | None  # u = omega + nu, from the node (inclined orbits) [rad]
    true_longitude: float | None  # from +x, in the direction of motion (circular equatorial) [rad]
    longitude_of_perigee: float | None  # from +x to perigee, direction of motion (equatorial) [rad]
    body: str
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """Plain data with the keys of issue 18 (``semi_major_axis_km``, ``eccentricity``,
        ``inclination_deg``, ``raan_deg``, ``argument_of_perigee_deg``, ``true_anomaly_deg``,
        ``perigee_altitude_km``, ``apogee_altitude_km``, ``period_s``, ``flight_path_angle_deg``,
        ``c3_km2_s2``) and the rest (radii, energy, angular momentum, the alternative angles),
        ``None`` (JSON null) where undefined, ``notes`` a list, ``body`` its name."""
        out = _plain({f.name: getattr(self, f.name) for f in fields(self)}, self.notes)
        out["body"] = self.body
        return out

    def deviation_from(self, reference: "OrbitalElements") -> "OrbitDeviation":
        """These elements minus ``reference``'s, field by field (angles of orientation wrapped
        to (-pi, pi], ``OrbitQuantity.wrap``); ``None`` where either is undefined."""
        values = {}
        for name, q in ORBIT_QUANTITIES.items():
            a, b = getattr(self, name), getattr(reference, name)
            values[name] = None if a is None or b is None else q.wrap(a - b)
        one_sided = [name for name in ORBIT_QUANTITIES if values[name] is None
                     and (getattr(self, name) is not None or getattr(reference, name) is not None)]
        notes = (f"defined in only one of the two orbits: {', '.join(one_sided)}",) if one_sided else ()
        return OrbitDeviation(**values, notes=notes)

    def __repr__(self) -> str:
        def km(x):
            return "none" if x is None else f"{x / 1e3:.6g} km"
        return (f"OrbitalElements(perigee {km(self.perigee_altitude)}, apogee "
                f"{km(self.apogee_altitude)}, i {math.degrees(self.inclination):.6g} deg, e "
                f"{self.eccentricity:.6g}, C3 {self.c3 / 1e6:.6g} km^2/s^2"
                + (f", {len(self.notes)} notes" if self.notes else "") + ")")


@dataclass(frozen=True)
class OrbitDeviation:
    """One orbit's elements minus another's (``OrbitalElements.deviation_from``) [SI, rad];
    the fields and ``to_dict`` keys are ``OrbitalElements``' (angles of orientation wrapped to
    (-pi, pi]), ``None`` where either orbit lacks the quantity."""

    semi_major_axis: float | None
    eccentricity: float | None
    inclination: float | None
    raan: float | None
    argument_of_perigee: float | None
    true_anomaly: float | None
    perigee_altitude: float | None
    apogee_altitude: float | None
    period: float | None
    flight_path_angle: float | None
    c3: float | None
    perigee_radius: float | None
    apogee_radius: float | None
    specific_energy: float | None
    angular_momentum: float | None
    argument_of_latitude: float | None
    true_longitude: float | None
    longitude_of_perigee: float | None
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """Plain data with the keys of ``OrbitalElements.to_dict`` (no ``body``)."""
        return _plain({f.name: getattr(self, f.name) for f in fields(self)}, self.notes)


__all__ = ["ORBIT_QUANTITIES", "OrbitDeviation", "OrbitQuantity", "OrbitalElements", "full_turn",
           "half_turn"]
