"""The disturbances, defined once: every fact about each one in one table, ``DISTURBANCES``.

A disturbance is a small imperfection of the stage with a magnitude and an azimuth in the body
y-z plane (docs/conventions.md). Everything else spinopt knows about it is read from its
``DisturbanceSpec`` entry here: the parameter vector's names and units (``spinopt.vehicle``), the file
reader's dimension and small-angle rule (``spinopt.problem``, ``spinopt.dispersions``), display
units and labels (``spinopt.units``, messages, plots), the fix a diagnosis advises, how the linear
model forces it (``models.linear``), whether R-110's closed form can (``models.r110``), the scale
laws the Monte Carlo surrogate carries it by (``models.surrogate``), the Monte Carlo's columns and
sensitivity groups, the export's ports and the docs' table (``problems/README.md``, checked by
``tests/test_registry.py``). The 6-DOF's equations of each disturbance are in
``models.sixdof_equations`` (the physics, not a table).

This module is pure data and small functions of a vehicle: it imports nothing from spinopt, so the
lowest layer (``spinopt.units``) can read it too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable


@dataclass(frozen=True)
class LinearForcing:
    """How the small-angle linear model forces one unit of a disturbance at azimuth 0
    (docs/models.md, the linear model; ``models.linear``).

    ``moment``: ``vehicle, t -> M_b / I`` per unit [1/s^2 per SI unit] as a function of time on
    NumPy arrays (``Profile.sample``), the body-fixed moment enters as ``-i moment(t) e^{i phi}``;
    with ``spin_squared`` it is also times ``p0^2 (I_x(0) - I(0))`` (a product of inertia).
    ``side_force``: the thrust turns by the disturbance (``u_b = x e^{i phi}``);
    ``initial_rate``: the disturbance is the transverse rate at ignition (``w(0) = x e^{i phi}``).
    R-110 forces it the same way where it can (``DisturbanceSpec.r110_refusal`` is None), the moment
    profile then fitted by an exponential (R-110 eqs. 14, 32).
    """

    moment: Callable | None = None
    spin_squared: bool = False
    side_force: bool = False
    initial_rate: bool = False


@dataclass(frozen=True)
class ScaleLaw:
    """How one forcing component's gain scales with the vehicle's dispersion scale factors
    (``vehicle.SCALE_NAMES``): in the stretched time ``t / s_t`` a scaled vehicle is the nominal one
    with each component's forcing times ``factor(s, vehicle)`` (``s``: name -> factors (n,)), so
    its gain is the nominal component gain times the factor (``GainTable.scaled_direction``,
    docs/montecarlo.md). ``nominal(vehicle)`` is the factor the nominal gain carries (None: 1),
    so the factor on the nominal peak tilt is ``factor / nominal``."""

    factor: Callable
    nominal: Callable | None = None


@dataclass(frozen=True)
class DisturbanceSpec:
    """Everything spinopt knows about one kind of disturbance, except its 6-DOF equations.

    ``name`` is the file key and the parameter name; ``si_unit`` the magnitude's unit inside
    (and in the parameter vector), ``display_unit`` the one messages and tables use, ``dimension``
    the file reader's (``units.DIMENSIONS``); ``label`` what messages call it; ``small_angle``:
    an angle the models take as small (refused from ``problem.MAX_MISALIGNMENT`` up);
    ``has_azimuth``: it has a direction in the body y-z plane (all do: the parameter vector has
    ``<name>_azimuth``); ``linear`` how the linear model forces it; ``scale_laws`` one per forcing
    component (moment, side force, initial rate, in that order); ``r110_refusal`` None if R-110's
    closed form has a term for it, else why not; ``fix`` the advice to reduce it; ``symbol``
    the docs'; ``typical`` a magnitude of the size R-110 treats (or a few times it) [SI], where
    checks draw random disturbances (the export's).
    """

    name: str
    si_unit: str
    display_unit: str
    dimension: str
    label: str
    linear: LinearForcing
    scale_laws: tuple[ScaleLaw, ...]
    fix: str
    symbol: str
    typical: float
    small_angle: bool = False
    has_azimuth: bool = True
    r110_refusal: str | None = None
    note: str = ""  # a sentence for the docs' table

    def forcing_kinds(self) -> tuple[str, ...]:
        """Its forcing components, in ``scale_laws`` order: of "moment", "side_force",
        "initial_rate"."""
        f = self.linear
        kinds = (("moment", f.moment is not None), ("side_force", f.side_force),
                 ("initial_rate", f.initial_rate))
        return tuple(kind for kind, present in kinds if present)

    def components(self) -> tuple[str, ...]:
        """The forcing components' names (``<name>_<kind>``), in ``scale_laws`` order."""
        return tuple(f"{self.name}_{kind}" for kind in self.forcing_kinds())


# ----------------------------------------------------------------------------------------------
# Moment profiles M_b / I per unit disturbance [SI], and the scale laws beside them


def _lever_thrust(vehicle, t):
    """Thrust misalignment: ``l T / I`` per rad (``M_b = -i l T delta e^{i phi}``)."""
    thrust = vehicle.thrust.sample(t)
    return vehicle.nozzle_distance.sample(t) * thrust / vehicle.transverse_inertia.sample(t)


def _thrust(vehicle, t):
    """Thrust offset: ``T / I`` per m (``M_b = -i T d e^{i phi}``)."""
    return vehicle.thrust.sample(t) / vehicle.transverse_inertia.sample(t)


def _inverse_inertia(vehicle, t):
    """Product of inertia: ``1 / I`` per kg m^2 (``M_b = -i p0^2 J_xe e^{i phi}``, R-110 eq. 30)."""
    return 1.0 / vehicle.transverse_inertia.sample(t)


def _burned_thrust(vehicle, t):
    """Thrust-offset drift: ``T b / I`` per m of drift at burnout, ``b`` the burned fraction
    (``M_b = -i T D b e^{i phi_D}``: the offset grows with the propellant burned)."""
    return vehicle.thrust.sample(t) * burned_fraction(vehicle).sample(t) / vehicle.transverse_inertia.sample(t)


def _stretched_rate(s, vehicle):
    # a rate per unit of time: q0 in the stretched time t / s_t is s_t q0
    return s["burn_time"]


def _misalignment_moment(s, vehicle):
    # M/I = l T / I: s_l s_T / s_I, and s_t^2 from the stretched time (rate and angle)
    return s["burn_time"] * s["burn_time"] * s["nozzle_distance"] * s["thrust"] / s["transverse_inertia"]


def _thrust_moment(s, vehicle):
    # M/I = T / I (times a length fixed in the body): s_T / s_I, and s_t^2
    return s["burn_time"] * s["burn_time"] * s["thrust"] / s["transverse_inertia"]


def _unchanged(s, vehicle):
    # the side force per unit of the thrust's turn: the same fraction of any thrust
    return 1.0


def _product_of_inertia(s, vehicle):
    # J_xe / I = (s_x I_x(0) - s_I I(0)) epsilon / (s_I I), per unit epsilon over 1/I's nominal
    ix0, i0 = vehicle.roll_inertia.initial, vehicle.transverse_inertia.initial
    return (s["roll_inertia"] * ix0 - s["transverse_inertia"] * i0) / s["transverse_inertia"]


def _product_nominal(vehicle):
    return vehicle.roll_inertia.initial - vehicle.transverse_inertia.initial


# ----------------------------------------------------------------------------------------------
# The table (the parameter vector's order: append, never reorder; docs/conventions.md)

DISTURBANCES: tuple[DisturbanceSpec, ...] = (
    DisturbanceSpec(
        "thrust_misalignment", "rad", "deg", "angle", "thrust misalignment",
        LinearForcing(moment=_lever_thrust, side_force=True),
        (ScaleLaw(_misalignment_moment), ScaleLaw(_unchanged)),
        fix="tighten the nozzle alignment", symbol="delta", typical=math.radians(0.3), small_angle=True,
        note="angle delta between the thrust line and the body x axis"),
    DisturbanceSpec(
        "thrust_offset", "m", "mm", "length", "thrust offset",
        LinearForcing(moment=_thrust),
        (ScaleLaw(_thrust_moment),),
        fix="tighten the thrust-line offset", symbol="d", typical=3e-3,
        note="lateral distance d from the centre of mass to the thrust line"),
    DisturbanceSpec(
        "principal_axis_misalignment", "rad", "deg", "angle", "principal-axis misalignment",
        LinearForcing(moment=_inverse_inertia, spin_squared=True),
        (ScaleLaw(_product_of_inertia, _product_nominal),),
        fix="tighten the balance", symbol="epsilon", typical=math.radians(0.3), small_angle=True,
        note="tilt epsilon of the principal axis (dynamic imbalance, R-110 eq. 31)"),
    DisturbanceSpec(
        "initial_pitch_rate", "rad/s", "deg/s", "angular_rate", "initial pitch rate",
        LinearForcing(initial_rate=True),
        (ScaleLaw(_stretched_rate),),
        fix="reduce the tip-off rate", symbol="q0", typical=math.radians(1.0),
        note="transverse rate q0 at ignition (tip-off)"),
    DisturbanceSpec(
        # b(t) is invariant under the mass scale and follows t / s_t like every profile: the
        # offset's scale law
        "thrust_offset_drift", "m", "mm", "length", "thrust-offset drift",
        LinearForcing(moment=_burned_thrust),
        (ScaleLaw(_thrust_moment),),
        fix="reduce the lateral centre-of-mass migration (the grain's or the payload's balance)",
        symbol="D", typical=3e-3,
        r110_refusal="its closed form has moments only of the fitted form M/I = M0 e^(k t) (eqs. 14, 32), "
                     "and an offset that grows from zero with the propellant burned is not one",
        note="growth D of the offset by burnout, in proportion to the propellant burned"),
)

DISTURBANCE_BY_NAME = {d.name: d for d in DISTURBANCES}


def disturbance(name: str) -> DisturbanceSpec:
    """The registry entry of ``name`` (KeyError lists the names)."""
    try:
        return DISTURBANCE_BY_NAME[name]
    except KeyError:
        raise KeyError(f"no disturbance {name!r}; the disturbances are "
                       f"{', '.join(DISTURBANCE_BY_NAME)}") from None


def burned_fraction(vehicle):
    """``b(t) = (m(0) - m(t)) / (m(0) - m(t_b))`` as a profile (piecewise linear like the mass
    table, 0 at ignition and 1 at burnout; invariant under the mass scale factor). A stage that
    burns no mass has ``b = 0``."""
    mass = vehicle.mass
    m0, mb = mass.initial, float(mass.sample([vehicle.burn_time])[0])
    burned = m0 - mb
    values = tuple((m0 - m) / burned if burned != 0 else 0.0 for m in mass.values)
    return replace(mass, values=values)


__all__ = ["DISTURBANCES", "DISTURBANCE_BY_NAME", "DisturbanceSpec", "LinearForcing", "ScaleLaw",
           "burned_fraction", "disturbance"]
