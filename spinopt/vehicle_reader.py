"""The ``vehicle`` section of a problem file: its keys, forms and rules, read into a ``Vehicle``.

``spinopt.problem``'s reader mixes in ``VehicleReader`` (as it does ``VehicleForms``, the forms of
a time-varying quantity): the schema of the vehicle keys, the profiles and their signs, the roll and
jet-damping options, the physical checks of a whole vehicle (mass and inertias over the burn, the
triangle inequality of the inertias) and its plausibility. The host provides ``fail``, ``q``,
``fmt``, ``choice``, ``mapping``, ``pair``, ``warning``, ``path``, ``notes`` and
``allow_implausible``; the messages follow ``problems/README.md``.
"""

from __future__ import annotations

import difflib

import numpy as np

from .options import JET_DAMPING_MODELS, ROLL_MODELS
from .plausibility import plausibility
from .units import DIMENSIONS, echo
from .vehicle import Profile, Vehicle
from .vehicle_forms import TIME_MATCH_RTOL, VehicleForms

# key -> (dimension, form, label in messages, rule); form: scalar | profile | jet_damping.
VEHICLE_SCHEMA = {
    "burn_time": ("time", "scalar", "burn time", "positive"),
    "thrust": ("force", "profile", "thrust", "positive"),
    "mass": ("mass", "profile", "mass", "positive"),
    "roll_inertia": ("inertia", "profile", "roll inertia I_x", "positive"),
    "transverse_inertia": ("inertia", "profile", "transverse inertia I", "positive"),
    "nozzle_distance": ("length", "profile", "nozzle distance (cg to nozzle exit)", "positive"),
    "nozzle_exit_radius": ("length", "scalar", "nozzle exit radius", "non_negative"),
    "jet_damping": ("damping", "jet_damping", "jet-damping coefficient", None),
    "initial_speed": ("speed", "scalar", "initial speed", "positive"),
    "roll": (None, "roll", "roll equation", None),
    "roll_torque": ("torque", "profile", "roll torque", None),
    "jet_coriolis": (None, "flag", "jet Coriolis force", None),
}
VEHICLE_OPTIONAL = ("nozzle_exit_radius", "jet_damping", "roll", "roll_torque", "jet_coriolis", "note")

# Longest time-varying table: checks and the compiled 6-DOF cost grow with the rows (the hinge sum
# of Profile is O(rows) per evaluation); a measured thrust curve resampled to 1000 rows is exact
# to far below its measurement error
MAX_TABLE_ROWS = 1000


def _close_match(raw, choices) -> str:
    """`` (did you mean "x"?)`` for a near-miss of one of ``choices``, else ``""``."""
    if not isinstance(raw, str) or len(raw) > 100:  # difflib on long text is slow and never close
        return ""
    close = difflib.get_close_matches(raw, choices, n=1)
    return f' (did you mean "{close[0]}"?)' if close else ""


class VehicleReader(VehicleForms):
    """Reader methods of the ``vehicle`` section (mixed into the problem reader)."""

    schema = VEHICLE_SCHEMA

    def plausibility(self, vehicle: Vehicle) -> tuple[str, ...]:
        """Warnings for a stage no solid motor could be, and refusals for one no rocket could be
        (``spinopt.plausibility``: the lines and their reasons)."""
        grid = _grid(vehicle.burn_time, vehicle.thrust, vehicle.mass, vehicle.nozzle_distance,
                     vehicle.transverse_inertia, vehicle.roll_inertia)
        return plausibility(self, vehicle, grid, self.allow_implausible)

    # -- vehicle ----------------------------------------------------------------------------

    def vehicle(self, raw, initial_speed: float | None = None) -> Vehicle:  # speed: the trajectory's
        thrust = raw.get("thrust") if isinstance(raw, dict) else None
        from_file = isinstance(thrust, dict) and "file" in thrust
        required = tuple(k for k in VEHICLE_SCHEMA if k not in VEHICLE_OPTIONAL
                         and not (from_file and k == "burn_time")
                         and not (initial_speed is not None and k == "initial_speed"))
        v = self.mapping(raw, "vehicle", tuple(VEHICLE_SCHEMA) + ("note",), required)
        self.motor = self.motor_file(thrust) if from_file else None
        tb = self.burn_time(v.get("burn_time"))
        out, follows = {"burn_time": tb}, {}
        if initial_speed is not None:
            out["initial_speed"] = initial_speed
        self.inputs["burn_time"] = "motor file" if v.get("burn_time") is None else "given"
        for name, (dim, form, label, rule) in VEHICLE_SCHEMA.items():
            key = f"vehicle.{name}"
            if name == "burn_time" or name not in v:
                continue
            if form == "scalar":
                self.not_time_varying(v[name], name, key)
                out[name] = self.q(v[name], dim, key)
                self.check_sign(Profile.constant(out[name]), tb, key, name, dim, label, rule)
            elif form == "profile":
                given = self.form_of(v[name], key, name)
                self.inputs[name] = (f"file {self.motor.written}" if given == "file" else
                                     "follows impulse" if given == "follows" else given)
                if given == "follows":
                    follows[name] = self.follows(v[name], name, dim, key)
                elif given == "file":  # rows checked by read_eng: >= 0, some impulse
                    out[name] = self.motor.profile
                else:
                    out[name] = self.profile(v[name], dim, key, tb, name)
                    self.check_sign(out[name], tb, key, name, dim, label, rule)
            elif form == "jet_damping":
                out.update(self.jet_damping(v[name], v, tb))
            elif form == "roll":
                out["roll"] = self.choice(v[name], ROLL_MODELS, key)
            else:
                if not isinstance(v[name], bool):
                    self.fail(key, f"must be true or false; got {echo(v[name])}")
                out[name] = v[name]
        self.check_roll(v, out)
        out.update(self.impulse_following(follows, out["thrust"], tb))
        self.check_vehicle(out, tb)
        if self.motor is not None and out["mass"](0.0) < self.motor.total_mass:
            self.notes.append(self.warning("vehicle.mass", (
                f"the stage's ignition mass {self.fmt(out['mass'](0.0), 'mass')} is below the loaded "
                f"motor's {self.fmt(self.motor.total_mass, 'mass')} (header of {self.motor.written}): "
                "a stage weighs at least its motor; check the mass and the motor file")))
        return Vehicle(**out)

    def profile(self, raw, dim: str, key: str, tb: float, name: str = "jet_damping") -> Profile:
        """Constant, ``[ignition, burnout]`` pair (linear in time) or ``{table: [[t, v], ...]}``."""
        if isinstance(raw, list):
            return self.computable(Profile.linear(*self.pair(raw, dim, key, "ignition, burnout"), tb),
                                   key, dim, tb)
        if not isinstance(raw, dict):
            return Profile.constant(self.q(raw, dim, key))
        self.form_of(raw, key, name)
        rows = raw["table"]
        key = f"{key}.table"
        if not isinstance(rows, list) or len(rows) < 2:
            self.fail(key, f"must be a list of at least two [time, value] rows such as "
                           f"[[0 s, {DIMENSIONS[dim][1]}], [30 s, {DIMENSIONS[dim][1]}]]; got {echo(rows)}")
        if len(rows) > MAX_TABLE_ROWS:
            self.fail(key, f"has {len(rows)} rows, more than {MAX_TABLE_ROWS}; resample the curve (a "
                      "piecewise-linear table of a few tens of rows follows a thrust curve closely)")
        times, values = [], []
        for i, row in enumerate(rows):
            if not isinstance(row, list) or len(row) != 2:
                self.fail(f"{key}[{i}]", f"each row must be a pair [time, value]; got {echo(row)}")
            times.append(self.q(row[0], "time", f"{key}[{i}][0]"))
            values.append(self.q(row[1], dim, f"{key}[{i}][1]"))
        if times[0] != 0.0:
            self.fail(key, f"the first time must be 0 s (ignition), got {self.fmt(times[0], 'time')}")
        for i in range(1, len(times)):
            if times[i] <= times[i - 1]:
                self.fail(key, f"times must increase strictly, but row {i} has "
                          f"{self.fmt(times[i], 'time')} after {self.fmt(times[i - 1], 'time')}")
        if times[-1] < tb * (1.0 - TIME_MATCH_RTOL):
            self.fail(key, f"the table ends at {self.fmt(times[-1], 'time')}, before burnout at "
                      f"{self.fmt(tb, 'time')}; extend it to cover the whole burn")
        return self.computable(Profile(tuple(times), tuple(values)), key, dim, tb)

    def computable(self, prof: Profile, key: str, dim: str, tb: float) -> Profile:
        """``prof`` if its slopes and its values over the burn are finite floats (values near
        1e308, or a large change over a tiny time, overflow), else a ProblemError."""
        with np.errstate(all="ignore"):
            slopes = np.array(prof.slopes())
            ok = np.isfinite(slopes).all() and np.isfinite(np.diff(slopes)).all() and (
                np.isfinite(prof.sample(_grid(tb, prof))).all())
        if not ok:
            self.fail(key, f"its change over time is too large to compute with (values "
                      f"{', '.join(self.fmt(v, '', dim) for v in prof.values[:4])}"
                      f"{', ...' if len(prof.values) > 4 else ''} at times "
                      f"{', '.join(self.fmt(t, 'time') for t in prof.times[:4])}"
                      f"{', ...' if len(prof.times) > 4 else ''} overflow a float); check the units")
        return prof

    def check_roll(self, v: dict, out: dict) -> None:
        """A roll torque acts only on a free roll; a free roll needs the exit radius (its jet
        damping mdot r_n^2 / 2 + dI_x/dt), never a silent 0."""
        if "roll_torque" in out and out.get("roll", "constant") != "free":
            self.fail("vehicle.roll_torque", "acts only with roll: free (with roll: constant the spin is "
                      "held, as R-110 does); add roll: free, or remove roll_torque")
        if out.get("roll") == "free" and "nozzle_exit_radius" not in v:
            self.fail("vehicle.roll", "free needs vehicle.nozzle_exit_radius (the roll jet damping "
                      "c'_x = mdot r_n^2/2 + dI_x/dt); add it, e.g. nozzle_exit_radius: 0.15 m")

    def jet_damping(self, raw, v: dict, tb: float) -> dict:
        key = "vehicle.jet_damping"
        if raw is None or raw is False or raw == "none":
            return {"jet_damping": "none"}
        if raw == "mass_flow":
            if "nozzle_exit_radius" not in v:
                self.fail(key, "mass_flow needs vehicle.nozzle_exit_radius (the exit-plane term "
                          "mdot r_n^2/4 of c' = mdot (l^2 + r_n^2/4) + dI/dt); add it, e.g. "
                          'nozzle_exit_radius: 0.15 m (write 0 m for R-110\'s point-exit form)')
            return {"jet_damping": "mass_flow"}
        if isinstance(raw, str) and not raw.strip()[:1].isdigit() and raw.strip()[:1] not in "+-.":
            self.fail(key, f'must be none, mass_flow or a damping coefficient such as "3.8 N*m*s" '
                           f"(a constant, an [ignition, burnout] pair or a table); got {echo(raw)}"
                           f"{_close_match(raw, JET_DAMPING_MODELS)}")
        return {"jet_damping": "coefficient",
                "jet_damping_coefficient": self.profile(raw, "damping", key, tb)}

    def check_sign(self, prof: Profile, tb: float, key, name, dim, label, rule):
        if rule is None:
            return
        grid = _grid(tb, prof)
        vals = prof.sample(grid)
        k = int(np.argmin(vals))
        if vals[k] < 0 or (rule == "positive" and vals[k] == 0):
            when = f" at t = {self.fmt(grid[k], 'time')}" if not prof.is_constant else ""
            need = "positive" if rule == "positive" else "zero or positive"
            given = dict(zip(prof.times, prof.values)).get(float(grid[k]))
            if given is not None and (given > 0 or (given == 0 and rule != "positive")):
                # the table says positive but the piecewise-linear evaluation cannot: its values
                # span more orders of magnitude than a double resolves
                self.fail(key, f"{label} given as {self.fmt(given, name, dim)}{when} evaluates to "
                          f"{self.fmt(vals[k], name, dim)} there: its values span too many orders of "
                          "magnitude for double precision; check the units")
            self.fail(key, f"{label} must be {need}, got {self.fmt(vals[k], name, dim)}{when}; "
                      "give its magnitude" + (" (the nozzle exit is aft of the cg)"
                                              if name == "nozzle_distance" else ""))

    def check_vehicle(self, out: dict, tb: float):
        m = out["mass"]
        m0, m1 = float(m(0.0)), float(m(tb))
        if m1 >= m0:
            verb = "exceeds" if m1 > m0 else "equals"
            self.fail("vehicle.mass", f"burnout mass {self.fmt(m1, 'mass')} {verb} ignition mass "
                      f"{self.fmt(m0, 'mass')}; a burning stage loses mass: give [ignition, burnout]")
        ix, it = out["roll_inertia"], out["transverse_inertia"]
        grid = _grid(tb, ix, it)  # I_x - 2 I is linear between these points: exact check
        excess = 0.5 * ix.sample(grid) - it.sample(grid)  # halved: 2 I overflows for I near 1e308
        k = int(np.argmax(excess))
        if excess[k] > 0:
            self.fail("vehicle.roll_inertia",
                      f"roll inertia I_x = {self.fmt(ix.sample(grid[k]), 'inertia')} exceeds twice the "
                      f"transverse inertia, 2 I = {self.fmt(2 * it.sample(grid[k]), 'inertia')}, at "
                      f"t = {self.fmt(grid[k], 'time')}; a rigid body has I_x <= I_y + I_z = 2 I (triangle "
                      "inequality): check the two are not swapped and both are about the cg")


def _grid(tb: float, *profiles: Profile) -> np.ndarray:
    """Breakpoints of ``profiles`` inside [0, tb] plus both ends: piecewise-linear data (and any
    linear combination of it) takes its extremes over the burn at these points."""
    pts = {0.0, tb}
    for p in profiles:
        pts.update(t for t in p.times if 0.0 < t < tb)
    return np.array(sorted(pts))
