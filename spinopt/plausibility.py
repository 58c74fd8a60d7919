"""Is this a stage that could exist? Two lines, checked when a problem file is read.

A value past an **unusual** line (``ISP_RANGE``, ``MAX_ACCELERATION``, the nozzle arm and the radii
of gyration) is a stage no solid motor has been: a warning, and the run goes on. A value past a
**physical** line (``PHYSICAL_ISP_RANGE``, ``PHYSICAL_MAX_ACCELERATION``) is a stage no rocket can
be, almost always a unit slip (kN for N, seconds for minutes, 300000 s for 30 s), and such a burn
can run for minutes before its answer means nothing: it is refused before any work, naming the
key, the value and the fix, unless the caller allows it (``--allow-implausible``,
``load_problem(path, allow_implausible=True)``), when it is a warning like the others.

Where the physical lines are, and why (problems/README.md repeats them):

- specific impulse, 50 to 1000 s: the best chemical propellants deliver about 460 s in vacuum
  (LOX/LH2; 542 s is the theoretical tripropellant record), a nuclear thermal rocket about 900 s;
  below, a cold-gas thruster gives 60-70 s (nitrogen) and black powder about 80 s. An impulse
  outside the range means the thrust, the burn time and the mass change do not belong together.
  (Electric thrusters, 1500 s and more, are not spin-stabilised solid stages.)
- thrust acceleration T/m, 1000 g: the hardest-accelerating rocket stages flown (anti-ballistic
  missiles such as Sprint, sounding-rocket boosters) reach about 100-400 g; past 1000 g only guns
  launch, and the rigid-body model of a burning stage no longer describes the motor.
"""

from __future__ import annotations

import numpy as np

from ._compat import trapezoid
from .units import format_number
from .vehicle import Vehicle

G0 = 9.80665  # standard gravity [m/s^2], the g0 of specific impulse
# The unusual lines (warnings). Solid motors deliver 230-300 s in vacuum (X-248 ~255 s, Star
# motors 280-295 s); no solid or storable propellant reaches 400 s, and 100 s is below black powder.
ISP_RANGE = (100.0, 400.0)  # [s]
# spin-stabilised upper stages peak at 10-30 g (the Scout-like example 18 g at burnout); 300 g is
# beyond any rocket-propelled stage flown
MAX_ACCELERATION = 300.0 * G0  # [m/s^2]
# The physical lines (refusals unless allowed; module docstring).
PHYSICAL_ISP_RANGE = (50.0, 1000.0)  # [s]
PHYSICAL_MAX_ACCELERATION = 1000.0 * G0  # [m/s^2]
# longer than the whole length of any flown stage (Saturn V's first stage is 42 m)
MAX_NOZZLE_DISTANCE = 50.0  # [m]
# cg to nozzle exit over the transverse radius of gyration sqrt(I/m): a uniform rod has sqrt(3),
# the examples 1.8-2; 10 needs a point mass of under 1 % of the stage at the nozzle end
MAX_NOZZLE_ARM_RATIO = 10.0
# radii of gyration sqrt(I/m): a uniform 50 m rod has 14 m transversely; a thin tube of radius R has
# R in roll, and no flown stage is wider than 10 m (Saturn V: 10.1 m)
MAX_GYRATION_RADIUS = {"transverse_inertia": 15.0, "roll_inertia": 5.0}  # [m]
ALLOW_HINT = ("or, if the stage is meant to be so, pass --allow-implausible "
              "(load_problem(path, allow_implausible=True)) to run it with a warning")


def plausibility(reader, vehicle: Vehicle, grid: np.ndarray, allow_implausible: bool) -> tuple[str, ...]:
    """The warnings for ``vehicle`` over the points ``grid`` [s] (where its piecewise-linear data
    takes its extremes); past a physical line, ``reader.fail`` (a ProblemError) unless
    ``allow_implausible``. ``reader`` is the problem reader: ``fail``, ``warning``, ``fmt``."""
    tb = vehicle.burn_time
    out = []
    with np.errstate(all="ignore"):  # overflow gives inf, which is out of range: still caught
        m0, m1 = float(vehicle.mass(0.0)), float(vehicle.mass(tb))
        impulse = float(trapezoid(vehicle.thrust.sample(grid), grid))
        isp = impulse / (G0 * (m0 - m1))
        accel = vehicle.thrust.sample(grid) / vehicle.mass.sample(grid)
        arm = vehicle.nozzle_distance.sample(grid)
        gyration = {k: np.sqrt(getattr(vehicle, k).sample(grid) / vehicle.mass.sample(grid))
                    for k in MAX_GYRATION_RADIUS}
        arm_ratio = arm / gyration["transverse_inertia"]
    isp_text = (f"the specific impulse implied by thrust, burn time and mass, Isp = total impulse / "
                f"(g0 (m0 - m1)) = {format_number(impulse)} N*s / (g0 x {reader.fmt(m0 - m1, 'mass')}) = "
                f"{format_number(isp)} s, is outside the")
    if not PHYSICAL_ISP_RANGE[0] <= isp <= PHYSICAL_ISP_RANGE[1]:
        _physical(reader, out, allow_implausible, "vehicle.thrust", (
            f"{isp_text} {PHYSICAL_ISP_RANGE[0]:g}-{PHYSICAL_ISP_RANGE[1]:g} s any rocket can deliver "
            "(chemical propellants reach about 460 s, a nuclear thermal rocket about 900 s): no stage "
            "burns so; check the units of thrust, burn_time and mass (a slip such as kN for N, or "
            "300000 s for 30 s)"))
    elif not ISP_RANGE[0] <= isp <= ISP_RANGE[1]:
        out.append(reader.warning("vehicle.thrust", (
            f"{isp_text} {ISP_RANGE[0]:g}-{ISP_RANGE[1]:g} s of solid motors; check the units of "
            "thrust, burn_time and mass")))
    k = int(np.nanargmax(np.where(np.isnan(accel), np.inf, accel)))
    accel_text = (f"peak thrust acceleration T/m = {format_number(accel[k] / G0)} g at t = "
                  f"{reader.fmt(grid[k], 'time')} is above")
    if not accel[k] <= PHYSICAL_MAX_ACCELERATION:
        _physical(reader, out, allow_implausible, "vehicle.thrust", (
            f"{accel_text} {PHYSICAL_MAX_ACCELERATION / G0:g} g, past what any rocket stage can be "
            "built for (the hardest-accelerating flew at a few hundred g; beyond 1000 g only guns "
            "launch); check the units of thrust and mass"))
    elif not accel[k] <= MAX_ACCELERATION:
        out.append(reader.warning("vehicle.thrust", (
            f"{accel_text} {MAX_ACCELERATION / G0:g} g, beyond any rocket-propelled stage; check the "
            "units of thrust and mass")))
    k = int(np.argmax(arm))
    if not arm[k] <= MAX_NOZZLE_DISTANCE:
        out.append(reader.warning("vehicle.nozzle_distance", (
            f"{reader.fmt(arm[k], 'length')} from the cg to the nozzle exit is longer than "
            f"{MAX_NOZZLE_DISTANCE:g} m, more than the whole length of any flown stage; check its unit")))
    else:
        k = int(np.nanargmax(np.where(np.isnan(arm_ratio), np.inf, arm_ratio)))
        if not arm_ratio[k] <= MAX_NOZZLE_ARM_RATIO:
            out.append(reader.warning("vehicle.nozzle_distance", (
                f"the nozzle exit is {format_number(arm_ratio[k])} transverse radii of gyration "
                f"sqrt(I/m) from the cg at t = {reader.fmt(grid[k], 'time')} (a uniform rod has "
                f"1.7, the examples 1.8-2); above {MAX_NOZZLE_ARM_RATIO:g} the stage would need "
                "under 1 % of its mass at the nozzle end: check the units of nozzle_distance, "
                "transverse_inertia and mass")))
    for name, limit in MAX_GYRATION_RADIUS.items():
        k = int(np.argmax(gyration[name]))
        if not gyration[name][k] <= limit:
            symbol = "I" if name == "transverse_inertia" else "I_x"
            out.append(reader.warning(f"vehicle.{name}", (
                f"the radius of gyration sqrt({symbol}/m) = {reader.fmt(gyration[name][k], 'length')} at "
                f"t = {reader.fmt(grid[k], 'time')} is above {limit:g} m, more than any flown stage "
                f"(a uniform 50 m rod has 14 m transversely, a thin tube of radius R has R in roll); "
                f"check the units of {name} and mass")))
    return tuple(out)


def _physical(reader, out: list, allow: bool, key: str, text: str) -> None:
    """A value past a physical line: refused, or (allowed) a warning that says it was allowed."""
    if not allow:
        reader.fail(key, f"{text}; {ALLOW_HINT}")
    out.append(reader.warning(key, f"{text} (run anyway: allow_implausible)"))
