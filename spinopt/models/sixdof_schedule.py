"""Where the 6-DOF's fixed steps fall: runs of equal steps whose boundaries sit on the breakpoints
of the vehicle's profiles.

A fixed-step Runge-Kutta method keeps its order only where the right-hand side is smooth within
each step. The profiles are piecewise linear, so their values have kinks and their rates (the mass
flow and dI/dt of the jet damping) jumps at the breakpoints; a step straddling one drops the
method to second (a kink) or first (a jump) order there. Measured on RASP curves with an
ignition spike, a near-discontinuity and a tail-off: sigma 3e-3 to 6e-2 off CVODES at the default
5 steps a revolution, converging at second order at best.

``step_schedule`` starts from the rotation rule's uniform step ``t_b / n`` (``steps_for_burn``) and
splits the burn at the breakpoints that matter (``boundary_times``): each stretch between two of
them gets whole blocks of steps no longer than ``t_b / n``. Without breakpoints inside the burn,
or with every breakpoint already on a block boundary of the uniform steps, the schedule is the
uniform one, one run of ``n`` steps of ``t_b / n``, so those burns are what they always were, bit
for bit. The burn-time scale stretches every profile in time, and so every breakpoint: a schedule
is in unscaled time and its steps are scaled at run time (``h s_t``), so one schedule serves every
sample of a batch and nothing recompiles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from ..errors import SpinoptError
from ..options import SIXDOF_METHODS, STEPS_PER_REVOLUTION, TRANSVERSE_STEP_FACTOR
from ..vehicle import (
    HINGE_LIMIT, N_SCALES, NOMINAL_SCALES, PARAM_INDEX, PARAM_NAMES, SCALE_INDEX, Profile, Vehicle,
)

N_PARAMS = len(PARAM_NAMES)
# rk4 stays the default of SixDof and steps_for: the exported burn (spinopt.codegen) is RK4 and
# its tests compare it with SixDof step for step; simulate, sweep, the design check and the Monte
# Carlo ask for options.SIXDOF_METHOD (dp5_nonrolling) by name.
METHODS = SIXDOF_METHODS
DEFAULT_METHOD = "rk4"
MIN_STEPS = 256  # a non-spinning burn still needs to resolve the mass-property histories
BLOCK_STEPS = 16  # step counts are multiples of this; every method's block divides it


def check_method(method: str) -> str:
    """Closed option set: the error lists the choices."""
    if method not in METHODS:
        raise SpinoptError(f"6-DOF method must be one of {', '.join(METHODS)}; got {method!r}")
    return method

# A row of a long (looked-up) table that the equations see through its values only (not its
# rate) is a step boundary when its relative kink ``kink_weight`` exceeds this. The rows of
# impulse-following tables that are not rows of the thrust are interpolation nodes whose kinks are
# far smaller (measured: straddling all of them moves sigma by at most 5e-7 at the default
# resolution on four motor curves, against 6e-6 to 4e-2 for straddling the thrust's rows).
KINK_WEIGHT = 1e-2
# At most this many breakpoints become boundaries (each costs at most one block of steps), the
# heaviest first: a table's rows are bounded (problem.MAX_TABLE_ROWS, motors.MAX_ENG_ROWS and
# motors.MAX_IMPULSE_TABLE_ROWS), so this is only a guard on the cost of a burn.
MAX_BOUNDARIES = 2048


@dataclass(frozen=True)
class Schedule:
    """Consecutive runs of equal fixed steps from ignition to burnout, unscaled time.

    ``runs``: ``(steps, h)`` pairs, ``steps`` a multiple of the method's block, ``h`` [s]; a run
    ends where the next begins. ``resolution``: the uniform step count the schedule refines.
    ``kink_allowance``: ``sum kink_weight (h / t_b)^2`` over the breakpoints the steps straddle
    (each with the step ``h`` that holds it), the relative change of sigma those kinks may make,
    which the error estimate adds (``sixdof_error``): an embedded pair sees a kink inside a step
    only in part, both its solutions being second order there.
    """

    runs: tuple[tuple[int, float], ...]
    resolution: int
    kink_allowance: float = 0.0

    @property
    def steps(self) -> int:
        """Steps taken over the burn."""
        return sum(n for n, _ in self.runs)

    @property
    def uniform(self) -> bool:
        return len(self.runs) == 1

    def boundaries(self) -> np.ndarray:
        """Where each run starts and the last ends [s, unscaled]."""
        return np.concatenate([[0.0], np.cumsum([n * h for n, h in self.runs])])

    def times(self) -> np.ndarray:
        """Every step boundary [s, unscaled], ``steps + 1`` of them, as the burn forms them."""
        out, t = [0.0], 0.0
        for n, h in self.runs:
            for _ in range(n):
                t = t + h
                out.append(t)
        return np.array(out)


def profiles(vehicle: Vehicle) -> dict[str, Profile]:
    """The profiles the 6-DOF evaluates for this vehicle, by name."""
    out = {"thrust": vehicle.thrust, "mass": vehicle.mass, "roll_inertia": vehicle.roll_inertia,
           "transverse_inertia": vehicle.transverse_inertia, "nozzle_distance": vehicle.nozzle_distance}
    if vehicle.jet_damping == "coefficient" and vehicle.jet_damping_coefficient is not None:
        out["jet_damping_coefficient"] = vehicle.jet_damping_coefficient
    if vehicle.roll == "free" and vehicle.roll_torque is not None:
        out["roll_torque"] = vehicle.roll_torque
    return out


def rate_profiles(vehicle: Vehicle) -> tuple[str, ...]:
    """The profiles whose rates the equations take (``VehicleModel.props``): mass flow and dI/dt
    of the mass-flow jet damping, the free roll's damping, the jet Coriolis force's mass flow."""
    out = set()
    if vehicle.jet_damping == "mass_flow":
        out.update(("mass", "transverse_inertia"))
    if vehicle.roll == "free":
        out.update(("mass", "roll_inertia"))
    if vehicle.jet_coriolis:
        out.add("mass")
    return tuple(sorted(out))


def kink_weight(profile: Profile, burn_time: float) -> np.ndarray:
    """The relative kink at each breakpoint of ``profile`` (``times[1:-1]``): ``|D| t_b / (8 max|P|)``
    for a slope change ``D``. A step ``h`` straddling the kink changes the integral of ``P`` by up
    to ``D h^2 / 8`` (the hinge against its chord): this weight times ``(h / t_b)^2`` relative to
    ``max|P| t_b``."""
    s = np.asarray(profile.slopes())
    scale = max(abs(v) for v in profile.values)
    if len(profile.times) < 3 or scale == 0.0:
        return np.zeros(max(0, len(profile.times) - 2))
    return np.abs(np.diff(s)) * burn_time / (8.0 * scale)


def boundary_times(vehicle: Vehicle) -> tuple[float, ...]:
    """The breakpoints inside the burn that no step may straddle [s, unscaled].

    Every breakpoint of a short table (at most ``HINGE_LIMIT``, evaluated as hinges), of the
    thrust, and of a table whose rate the equations take (``rate_profiles``: the rate jumps there,
    and a step straddling the jump is first order); of another long table, the rows whose
    ``kink_weight`` exceeds ``KINK_WEIGHT``. At most ``MAX_BOUNDARIES`` of them, the heaviest kinks
    first (the thrust's and short tables' before the others at equal weight).
    """
    tb = vehicle.burn_time
    rates = rate_profiles(vehicle)
    weight: dict[float, float] = {}
    for name, profile in profiles(vehicle).items():
        inner = profile.times[1:-1]
        kinks = kink_weight(profile, tb)
        every = len(profile.times) <= HINGE_LIMIT + 1 or name == "thrust" or name in rates
        for x, w in zip(inner, kinks):
            if 0.0 < x < tb and (every or w > KINK_WEIGHT):
                weight[float(x)] = max(weight.get(float(x), 0.0), w + (1.0 if every else 0.0))
    kept = sorted(weight, key=lambda x: -weight[x])[:MAX_BOUNDARIES]
    return tuple(sorted(kept))


@lru_cache(maxsize=512)
def step_schedule(vehicle: Vehicle, resolution: int, block_steps: int) -> Schedule:
    """The runs of a burn at ``resolution`` uniform steps (a multiple of ``block_steps``).

    Each stretch between boundaries (``boundary_times``) of length ``L`` gets ``block_steps *
    ceil(L / (block_steps h))`` steps, ``h = t_b / resolution``: whole blocks, none longer than
    ``h``. Stretches whose steps come out equal (as when every boundary is already on a block
    boundary of the uniform steps) form one run.
    """
    tb = vehicle.burn_time
    h = tb / resolution
    cuts = boundary_times(vehicle)
    block = block_steps * h
    # a boundary within rounding of a uniform block boundary needs no stretch of its own
    if all(abs(x / block - round(x / block)) < 1e-9 for x in cuts):
        runs = ((resolution, h),)
        return Schedule(runs, resolution, kink_allowance(vehicle, runs, cuts))
    edges = (0.0, *cuts, tb)
    runs: list[tuple[int, float]] = []
    for a, b in zip(edges[:-1], edges[1:]):
        n = block_steps * max(1, math.ceil((b - a) / block - 1e-9))
        step = (b - a) / n
        if runs and runs[-1][1] == step:
            runs[-1] = (runs[-1][0] + n, step)
        else:
            runs.append((n, step))
    return Schedule(tuple(runs), resolution, kink_allowance(vehicle, runs, cuts))


def kink_allowance(vehicle: Vehicle, runs, cuts) -> float:
    """``Schedule.kink_allowance``: the breakpoints not in ``cuts`` and not on a step boundary,
    weighed by ``kink_weight`` times the square of the step that holds them over t_b."""
    tb = vehicle.burn_time
    starts = np.concatenate([[0.0], np.cumsum([n * h for n, h in runs])])
    steps = np.array([h for _, h in runs])
    on_cut = set(np.round(np.asarray(cuts, dtype=float), 9))
    total = 0.0
    for profile in profiles(vehicle).values():
        inner = np.asarray(profile.times[1:-1], dtype=float)
        weight = kink_weight(profile, tb)
        keep = (inner > 0.0) & (inner < tb) & (weight > 0)
        for x, w in zip(inner[keep], weight[keep]):
            if round(float(x), 9) in on_cut:
                continue
            k = min(int(np.searchsorted(starts, x, side="right")) - 1, len(steps) - 1)
            offset = (x - starts[k]) / steps[k]
            if abs(offset - round(offset)) < 1e-9:  # on a step boundary after all
                continue
            total += w * (steps[k] / tb) ** 2
    return float(total)


# ----------------------------------------------------------------------------------------------
# Step counts


def _round_steps(n: float, floor: float = MIN_STEPS) -> int:
    # The 1e-9 keeps a spin that is a round number in rpm, give or take an ulp, on one step count.
    return BLOCK_STEPS * math.ceil(max(floor, n) / BLOCK_STEPS - 1e-9)


def _floor(method: str, steps_per_revolution: int) -> float:
    """The fewest steps of a burn: MIN_STEPS at the method's default resolution, and in
    proportion to a finer or coarser one asked for, so the option matters even without spin."""
    return MIN_STEPS * steps_per_revolution / STEPS_PER_REVOLUTION[method]


def steps_for(vehicle: Vehicle, spin_rate: float, pitch_rate: float = 0.0,
              steps_per_revolution: int | None = None, *, method: str = DEFAULT_METHOD) -> int:
    """Number of steps for the burn: ``steps_per_revolution`` (default the method's) per turn of
    the fastest rotation.

    The fastest rotation is the spin, or the nutation ``I_x/I p`` when the body is flat
    (``I_x > I``), plus the transverse rate. Rounded up to whole blocks. This rule does not see the
    transverse rate that the moments build up (a body spun slowly tumbles): ``steps_for_burn``
    does, from the whole parameter vector.
    """
    spr = STEPS_PER_REVOLUTION[check_method(method)] if steps_per_revolution is None else steps_per_revolution
    ratio = max(1.0, vehicle.inertia_ratio_range()[1])
    fastest = ratio * abs(spin_rate) + abs(pitch_rate)
    return _round_steps(spr * fastest * vehicle.burn_time / (2 * math.pi), _floor(method, spr))


def _as_rows(values, width: int, what: str) -> np.ndarray:
    a = np.atleast_2d(np.asarray(values, dtype=float))
    if a.shape[-1] != width:
        raise ValueError(f"{what} must have {width} columns, got shape {a.shape}")
    return a


def transverse_rate_bound(vehicle: Vehicle, params, scales=None) -> np.ndarray:
    """An estimate from above of the peak transverse body rate [rad/s] over the burn, per sample.

    ``|q0| + max(|M| / I) min(t_b, 2 / min|p0 (1 - I_x/I)|)``, with ``|M| <= T (l |sin delta| + |d| + |D|)
    + p0^2 |J_xe|``: the small-angle rate equation in body axes, ``dw_b/dt = -i (1 - I_x/I) p0 w_b
    + M_b / I`` (docs/models.md, the linear model), gives ``|w_b - w_0| <= 2 max|M/I| / |(1 - I_x/I) p0|`` with
    frozen coefficients, and ``max|M/I| t`` at any spin. Without spin the moments tumble the body,
    and this rate, not the spin, sets the step.
    """
    p = _as_rows(params, N_PARAMS, "params")
    s = _as_rows(NOMINAL_SCALES if scales is None else scales, N_SCALES, "scales")
    col = lambda a, name, index: a[:, index[name]][:, None]  # noqa: E731
    grid = np.linspace(0.0, vehicle.burn_time, 257)[None, :]  # [s], in unscaled time
    tb = vehicle.burn_time * col(s, "burn_time", SCALE_INDEX)
    thrust = col(s, "thrust", SCALE_INDEX) * vehicle.thrust.sample(grid)
    arm = col(s, "nozzle_distance", SCALE_INDEX) * vehicle.nozzle_distance.sample(grid)
    it = col(s, "transverse_inertia", SCALE_INDEX) * vehicle.transverse_inertia.sample(grid)
    ix = col(s, "roll_inertia", SCALE_INDEX) * vehicle.roll_inertia.sample(grid)
    spin = np.abs(col(p, "spin_rate", PARAM_INDEX))
    jxe = 0.5 * (ix[:, :1] - it[:, :1]) * np.tan(2 * col(p, "principal_axis_misalignment", PARAM_INDEX))
    # the drifting offset is at most its burnout value D (the burned fraction b <= 1)
    moment = thrust * (arm * np.abs(np.sin(col(p, "thrust_misalignment", PARAM_INDEX))) +
                       np.abs(col(p, "thrust_offset", PARAM_INDEX)) +
                       np.abs(col(p, "thrust_offset_drift", PARAM_INDEX))) + spin**2 * np.abs(jxe)
    accel = np.max(moment / it, axis=1)
    gap = (np.min(np.abs(1.0 - ix / it), axis=1) * spin[:, 0])
    with np.errstate(divide="ignore"):
        reach = np.minimum(tb[:, 0], np.where(gap > 0, 2.0 / gap, np.inf))
    return np.abs(p[:, PARAM_INDEX["initial_pitch_rate"]]) + accel * reach


def spin_bound(vehicle: Vehicle, spin_rates) -> np.ndarray:
    """The largest |spin| over the burn [rad/s] for each spin at ignition, with ``roll="free"``:
    the roll equation is affine in p0 (``Vehicle.spin_history``), so it is at most
    ``|p0| max|G| + max|P_T|`` with G the torque-free growth and P_T the roll torque's spin-up."""
    p = np.abs(np.asarray(spin_rates, dtype=float))
    if vehicle.roll == "constant":
        return p
    t = np.linspace(0.0, vehicle.burn_time, 129)
    growth = np.max(np.abs(replace(vehicle, roll_torque=None).spin_history(1.0, t)))
    torque = np.max(np.abs(vehicle.spin_history(0.0, t))) if vehicle.roll_torque is not None else 0.0
    return np.maximum(p, p * growth + torque)


def steps_for_burn(vehicle: Vehicle, params, scales=None, *, method: str = DEFAULT_METHOD,
                   steps_per_revolution: int | None = None) -> np.ndarray:
    """Steps for each sample (rows of ``params`` and ``scales``): ``steps_per_revolution`` per turn
    of ``max(1, I_x/I) |p0| + transverse_rate_bound`` over the scaled burn time, whole blocks."""
    spr = STEPS_PER_REVOLUTION[check_method(method)] if steps_per_revolution is None else steps_per_revolution
    p = _as_rows(params, N_PARAMS, "params")
    s = _as_rows(NOMINAL_SCALES if scales is None else scales, N_SCALES, "scales")
    s = np.broadcast_to(s, (len(p), N_SCALES)) if len(s) == 1 else s
    if len(s) != len(p):
        raise ValueError(f"params has {len(p)} rows but scales has {len(s)}")
    ratio = np.maximum(1.0, vehicle.inertia_ratio_range()[1] * s[:, SCALE_INDEX["roll_inertia"]] /
                       s[:, SCALE_INDEX["transverse_inertia"]])
    # dp5_nonrolling takes the spin out of its frame but not a tumble: a transverse turn needs
    # TRANSVERSE_STEP_FACTOR times the steps a spin turn does (at 5000 deg/s of pitch, 5 a turn
    # left sigma 5e-4 off RK4 and the quaternion norm 1e-2 off; 20 a turn, 1e-5 and 2e-5)
    factor = TRANSVERSE_STEP_FACTOR[check_method(method)]
    turns = vehicle.burn_time * s[:, SCALE_INDEX["burn_time"]] / (2 * math.pi)
    floor = _floor(method, spr)
    with np.errstate(over="ignore", invalid="ignore"):
        wanted = spr * turns * (ratio * spin_bound(vehicle, p[:, PARAM_INDEX["spin_rate"]]) +
                                factor * transverse_rate_bound(vehicle, p, s))
    # a non-finite or astronomically large count is reported by the caller, not rounded here
    return np.array([_round_steps(n, floor) if n < 1e15 else np.iinfo(np.int64).max for n in wanted],
                    dtype=np.int64)


def _bucket(n: int) -> int:
    """``n`` steps rounded up to 5 significant bits of whole blocks (at most 1/16 more steps), so
    a batch of dispersed samples falls into a few step counts, one mapped call each."""
    blocks = -(-int(n) // BLOCK_STEPS)
    unit = 1 << max(0, blocks.bit_length() - 5)
    return BLOCK_STEPS * (-(-blocks // unit) * unit)
