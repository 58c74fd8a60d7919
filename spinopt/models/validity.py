"""Validity of the small-angle surrogates: the limits they must respect and the warnings they give.

Both surrogates (``linear`` and ``r110``) linearise about the undisturbed, spinning body. Their
error against the 6-DOF is set by two measured quantities, the peak body tilt and the nutation
phase the coning gains over the burn (``nutation_phase_drift``); nearness to resonance matters
only through them (the spherical example at 400 rpm, ``I_x/I`` 0.82 at ignition, is within 0.06 %
of the 6-DOF at 0.8 deg of tilt). Each warning states both quantities and their limits, and its
wording follows the error the same quantities gave on the example stages (thrust misalignment and
pitch rate from 0.1 to 20 deg and deg/s, 15 to 400 rpm, both stages; ``docs/validation.md``):

| tier | peak tilt, or phase lost | measured linear-model error |
|---|---|---|
| none | <= 5 deg and <= 0.1 rad | under 0.5 % |
| minor | <= 10 deg and <= 1 rad | up to 2 % |
| major | <= 30 deg and <= 10 rad | 2 to 15 % |
| invalid | beyond | tens of per cent to many times sigma |
"""

from __future__ import annotations

import math

import numpy as np

from .._compat import trapezoid
from ..units import DEG, RPM
from ..vehicle import Vehicle

# Peak body tilt [rad] and nutation phase lost [rad] at the edges of the tiers (module table).
SMALL_ANGLE_LIMIT = 5.0 * DEG
PHASE_DRIFT_LIMIT = 0.1
MINOR_TILT, MINOR_DRIFT = 10.0 * DEG, 1.0
MAJOR_TILT, MAJOR_DRIFT = 30.0 * DEG, 10.0
TIERS = ("none", "minor", "major", "invalid")
EXPECTED_ERROR = {
    "minor": "expect errors of up to a few per cent against the 6-DOF (up to 2 % measured on the "
             "example stages); check with model sixdof",
    "major": "expect errors of 2 to 15 % against the 6-DOF (measured on the example stages); use "
             "model sixdof for numbers you rely on",
    "invalid": "this is outside the small-angle model: errors of tens of per cent to many times "
               "sigma were measured here; use model sixdof",
}


def nutation_phase_drift(vehicle: Vehicle, spin_rates, peak_body_tilt) -> np.ndarray:
    """Estimated nutation phase the small-angle model loses over the burn [rad].

    At a coning angle theta the nutation runs at about n / cos(theta), faster than the linear
    model's n = (I_x/I) p0 by theta^2 / 2; over the burn that is theta^2 / 2 times the nutation
    phase p0 int I_x/I dt. The lost phase shifts the ripple of sigma against spin (measured on the
    spherical example: 0.66 rad lost at 3.2 deg of tilt gave a 1.8 % error).
    """
    grid = np.linspace(0.0, vehicle.burn_time, 257)
    ratio = vehicle.roll_inertia.sample(grid) / vehicle.transverse_inertia.sample(grid)
    phase = np.abs(np.asarray(spin_rates, dtype=float)) * trapezoid(ratio, grid)
    return 0.5 * np.asarray(peak_body_tilt, dtype=float) ** 2 * phase


def tier(peak_body_tilt, phase_drift) -> np.ndarray:
    """The validity tier (index into ``TIERS``) of each (tilt [rad], phase lost [rad]) pair."""
    tilt = np.asarray(peak_body_tilt, dtype=float)
    drift = np.asarray(phase_drift, dtype=float)
    out = np.zeros(np.broadcast(tilt, drift).shape, dtype=int)
    out = np.where((tilt > SMALL_ANGLE_LIMIT) | (drift > PHASE_DRIFT_LIMIT), 1, out)
    out = np.where((tilt > MINOR_TILT) | (drift > MINOR_DRIFT), 2, out)
    out = np.where((tilt > MAJOR_TILT) | (drift > MAJOR_DRIFT) | ~np.isfinite(tilt), 3, out)
    return out


def outside_validity(vehicle: Vehicle, spin_rates, peak_body_tilt) -> np.ndarray:
    """Where a small-angle surrogate flags itself (bool per spin rate): peak body tilt above
    ``SMALL_ANGLE_LIMIT``, or more nutation phase lost than ``PHASE_DRIFT_LIMIT``."""
    drift = nutation_phase_drift(vehicle, spin_rates, peak_body_tilt)
    return tier(peak_body_tilt, drift) > 0


def _describe(tilt: float, drift: float) -> str:
    return (f"peak body tilt {math.degrees(tilt):.3g} deg (limit {math.degrees(SMALL_ANGLE_LIMIT):g} deg), "
            f"nutation phase lost {drift:.2g} rad (limit {PHASE_DRIFT_LIMIT:g} rad)")


def point_warnings(vehicle: Vehicle, spin_rate: float, *, peak_body_tilt: float,
                   peak_angle_of_attack: float | None = None, sigma: float | None = None,
                   model: str = "linear") -> list[str]:
    """Warnings for one burn of a small-angle surrogate (empty when its assumptions hold).

    ``peak_angle_of_attack`` is accepted for the record; the tilt and the phase lost decide (the
    angle of attack follows the tilt to first order).
    """
    drift = float(nutation_phase_drift(vehicle, spin_rate, peak_body_tilt))
    k = int(tier(peak_body_tilt, drift))
    out = []
    if k:
        out.append(f"{model}: at {spin_rate / RPM:.4g} rpm, {_describe(peak_body_tilt, drift)}: "
                   f"{EXPECTED_ERROR[TIERS[k]]}")
    if sigma is not None and sigma > MINOR_TILT:
        out.append(f"{model}: sigma {math.degrees(sigma):.3g} deg exceeds {math.degrees(MINOR_TILT):g} "
                   "deg: the velocity direction itself is no longer a small angle; use model sixdof")
    return out + averaging_warnings(vehicle, [spin_rate], model) + option_warnings(vehicle, [spin_rate], model)


def sweep_warnings(vehicle: Vehicle, spin_rates: np.ndarray, angles: dict, model: str) -> list[str]:
    """Validity warnings over a sweep, one per tier reached, naming the spin rates affected.

    ``angles`` maps "peak body tilt" (and optionally "sigma") to arrays over ``spin_rates`` [rad].
    """
    spin_rates = np.asarray(spin_rates, dtype=float)
    tilt = np.asarray(angles["peak body tilt"], dtype=float)
    drift = nutation_phase_drift(vehicle, spin_rates, tilt)
    tiers = tier(tilt, drift)
    out = []
    for k in (3, 2, 1):
        bad = tiers == k
        if np.any(bad):
            rpm = spin_rates[bad] / RPM
            out.append(f"{model}: at {int(bad.sum())} of {len(bad)} spin rates ({rpm.min():.4g} to "
                       f"{rpm.max():.4g} rpm) {_describe(float(np.nanmax(tilt[bad])), float(np.nanmax(drift[bad])))} "
                       f"at worst: {EXPECTED_ERROR[TIERS[k]]}")
    sigma = angles.get("sigma")
    if sigma is not None and np.any(np.asarray(sigma) > MINOR_TILT):
        bad = np.asarray(sigma) > MINOR_TILT
        out.append(f"{model}: sigma exceeds {math.degrees(MINOR_TILT):g} deg at {int(bad.sum())} of "
                   f"{len(bad)} spin rates (up to {math.degrees(float(np.max(sigma))):.3g} deg): the "
                   "velocity direction itself is no longer a small angle there; use model sixdof")
    return out + averaging_warnings(vehicle, spin_rates, model) + option_warnings(vehicle, spin_rates, model)


def averaging_warnings(vehicle: Vehicle, spin_rates, model: str) -> list[str]:
    """A note where the spin is too slow to average the disturbances at all: the body turns less
    than one revolution relative to its nutation during the burn, ``p0 |1 - I_x/I| t_b < 2 pi``
    (a fact about the stage, whichever model runs; near resonance the detuning is small)."""
    lo, hi = vehicle.inertia_ratio_range()
    p = np.atleast_1d(np.asarray(spin_rates, dtype=float))
    detuning = p * min(abs(1 - lo), abs(1 - hi)) * vehicle.burn_time
    slow = (p > 0) & (detuning < 2 * math.pi)
    if not np.any(slow):
        return []
    rpm = p[slow] / RPM
    where = (f"at {rpm[0]:.4g} rpm" if len(p) == 1 else
             f"at {int(slow.sum())} of {len(p)} spin rates ({rpm.min():.4g} to {rpm.max():.4g} rpm)")
    return [f"{model}: {where} the body turns less than one revolution relative to its nutation "
            f"during the burn (p0 |1 - I_x/I| t_b = {float(detuning[slow].min()):.3g} rad, under 2 pi): "
            "spin does not average the disturbances out there"]


# A free roll may change the spin by this fraction over the burn before the surrogates, which
# hold it at p0, warn.
SPIN_CHANGE_LIMIT = 0.03


def option_warnings(vehicle: Vehicle, spin_rates, model: str) -> list[str]:
    """What the surrogates leave out of the vehicle's physics options (docs/conventions.md):
    they hold the spin at p0, so a free roll that moves it by more than ``SPIN_CHANGE_LIMIT`` over
    the burn is warned, with the change; the jet Coriolis force is not in them at all."""
    out = []
    p = np.atleast_1d(np.asarray(spin_rates, dtype=float))
    if vehicle.roll == "free":
        t = np.linspace(0.0, vehicle.burn_time, 129)
        worst, at = 0.0, float(p[0]) if len(p) else 0.0
        for p0 in p:
            history = vehicle.spin_history(float(p0), t)
            change = float(np.max(np.abs(history - p0))) / max(abs(float(p0)), 1e-12)
            if change > worst:
                worst, at = change, float(p0)
        if worst > SPIN_CHANGE_LIMIT:
            out.append(f"{model}: with roll: free the spin changes by up to {100 * worst:.3g} % over the "
                       f"burn (at {at / RPM:.4g} rpm; limit {100 * SPIN_CHANGE_LIMIT:g} %), but the "
                       "small-angle surrogates hold it at its ignition value; use model sixdof")
    if vehicle.jet_coriolis:
        out.append(f"{model}: jet_coriolis is not in the small-angle surrogates (it moves sigma by "
                   "4e-5 of itself on the Scout-like stage and 3e-4 on the spherical motor, measured "
                   "on the 6-DOF); model sixdof carries it")
    return out
