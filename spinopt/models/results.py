"""What the models return: one burn (``ModelRun``) or sigma against spin (``ModelSweep``), typed.

All three models (``sixdof``, ``linear``, ``r110``) fill the same fields; the ones a model does not
have stay ``None``. Everything is SI, angles in rad. ``spinopt.simulation`` wraps these in the
user-facing ``Trajectory`` and ``Sweep``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..checks import check_whole_number
from ..errors import SpinoptError
from ..text import json_ready

# The surrogates' histories: 24 output times a revolution (the nutation turns about as fast as
# the spin), at least 2001 and at most MAX_RECORDED_POINTS; their burnout is exact at any count.
POINTS_PER_REVOLUTION = 24
MAX_RECORDED_POINTS = 200_001

# The time histories every model provides, with their SI units (the 6-DOF adds position, velocity,
# quaternion_norm and the Euler roll angle).
HISTORY_UNITS = {
    "time": "s", "sigma": "rad", "gamma": "rad", "lambda": "rad", "pitch": "rad", "yaw": "rad",
    "body_tilt": "rad", "angle_of_attack": "rad", "transverse_rate": "rad/s", "spin": "rad/s",
    "speed": "m/s", "roll": "rad", "gravity_turn": "rad",
    # the 6-DOF's own: inertial position and velocity (3 components each) and |q| - its drift test
    "position": "m", "velocity": "m/s", "quaternion_norm": "1",
}


@dataclass(frozen=True)
class RunInfo:
    """How a run was made: timings and the model's own numbers (``None`` where not applicable)."""

    seconds: float = 0.0  # wall time of the model call [s]
    integrator: str | None = None  # sixdof: "rk" or "cvodes"
    method: str | None = None  # sixdof rk: the fixed-step method (options.SIXDOF_METHODS)
    steps: int | None = None  # sixdof: fixed-step count (rk), output intervals (cvodes)
    compiled: bool | None = None  # sixdof rk: native code (True) or CasADi's virtual machine
    native: str | None = None  # sixdof rk: "compiled" or "virtual machine (why)" (spinopt.native)
    segments: int | None = None  # linear: segments of the closed-form scheme
    gains: np.ndarray | None = None  # linear: per-disturbance complex gains (4,) [rad per SI unit]
    fit: Any = None  # r110: the R110Fit (fitted constants and the options that made them)
    # sixdof rk: the estimate of sigma's integration error [rad] (the worst relative one over a
    # sweep's points), relative to max(sigma, its floor) (models.sixdof_error), and how it was made
    error_estimate: float | None = None
    error_relative: float | None = None
    error_method: str | None = None  # "embedded" (dp5_nonrolling) or "step doubling" (rk4)

    def to_dict(self) -> dict:
        """Plain data: numbers and strings; the R-110 constants flattened (``R110Fit.as_dict``)."""
        out: dict = {"seconds": self.seconds}
        for key in ("integrator", "method", "steps", "compiled", "native", "segments"):
            value = getattr(self, key)
            if value is not None:
                out[key] = value
        if self.error_method is not None:
            out["integration_error_estimate_rad"] = self.error_estimate
            out["integration_error_estimate_relative"] = self.error_relative
            out["integration_error_method"] = self.error_method
        if self.gains is not None:
            out["gains"] = {"real": np.real(self.gains).tolist(), "imag": np.imag(self.gains).tolist(),
                            "unit": "rad per SI unit of each disturbance"}
        if self.fit is not None:
            out.update(self.fit.as_dict())
        return out


class Peaks:
    """The peak angles of a burn from its ``outputs`` histories (shared by ModelRun and Trajectory)."""

    outputs: dict

    @property
    def peak_body_tilt(self) -> float:
        """Largest angle of the body x axis from +x over the burn [rad]."""
        return float(np.max(self.outputs["body_tilt"]))

    @property
    def peak_angle_of_attack(self) -> float:
        """Largest angle between the body x axis and the velocity over the burn [rad]."""
        return float(np.max(self.outputs["angle_of_attack"]))


@dataclass(frozen=True)
class ModelRun(Peaks):
    """One burn of one model [SI, angles in rad].

    ``outputs`` maps history names (``HISTORY_UNITS``) to arrays over ``outputs["time"]``.
    ``directions`` (surrogates only) holds the complex histories ``X`` (body axis), ``Y`` (velocity
    direction) and ``w`` (transverse rate) in non-rolling axes.
    """

    model: str
    spin_rate: float  # p0 [rad/s]
    outputs: dict[str, np.ndarray]
    sigma_final: float  # [rad]
    warnings: tuple[str, ...] = ()
    info: RunInfo = field(default_factory=RunInfo)
    directions: dict[str, np.ndarray] | None = None
    # with a problem's trajectory: the orbit at burnout and its deviation (models.injection.Injection)
    orbit: Any = None


@dataclass(frozen=True)
class ModelSweep:
    """sigma at burnout against spin rate for one model [SI, angles in rad].

    ``peak_body_tilt`` and ``peak_angle_of_attack`` (n,) come from the surrogates' own histories
    (``None`` for the 6-DOF sweep, which keeps only burnout states); ``gains`` (n, 4) complex are the
    per-disturbance gains where the model has them.
    """

    model: str
    spin_rates: np.ndarray  # [rad/s]
    sigma: np.ndarray  # [rad]
    warnings: tuple[str, ...] = ()
    peak_body_tilt: np.ndarray | None = None
    peak_angle_of_attack: np.ndarray | None = None
    gains: np.ndarray | None = None
    info: RunInfo = field(default_factory=RunInfo)
    error: np.ndarray | None = None  # sixdof: each point's estimate of sigma's integration error [rad]


def history_points(spin_rate: float, burn_time: float, n_points: int | None) -> tuple[int, list[str]]:
    """Output times of a surrogate's recorded burn, and a note when the default was capped at
    ``MAX_RECORDED_POINTS`` (the history then aliases the nutation; sigma at burnout does not
    depend on it). An ``n_points`` given beyond the cap is refused."""
    if n_points is not None:
        n = check_whole_number(n_points, "n_points", 2)
        if n > MAX_RECORDED_POINTS:
            raise SpinoptError(f"must be at most {MAX_RECORDED_POINTS} output times; got {n}",
                               argument="n_points")
        return n, []
    revs = spin_rate * burn_time / (2 * np.pi)
    wanted = POINTS_PER_REVOLUTION * revs + 1
    if wanted <= MAX_RECORDED_POINTS:
        return max(2001, int(wanted)), []
    return MAX_RECORDED_POINTS, [
        f"the history is recorded at {MAX_RECORDED_POINTS} times, fewer than {POINTS_PER_REVOLUTION} a "
        f"revolution over {revs:.3g} revolutions: plots of it alias the nutation (sigma at burnout "
        "is exact)"]


# Plain JSON data from dataclass dicts (the result types' ``to_dict``): ``spinopt.text.json_ready``.
json_plain = json_ready


def data_frame(columns: dict, units: dict, what: str):
    """A ``pandas.DataFrame`` of ``columns`` (name -> 1-D array, equal lengths) with the unit of
    each in ``df.attrs["units"]``: the convention of every result's ``to_pandas`` (plain column
    names, the same as the result's own keys, values in SI). pandas is imported here, on first use;
    without it the error says how to install it."""
    from .._compat import optional_import

    pd = optional_import("pandas", what, "pandas")
    df = pd.DataFrame({k: np.asarray(v) for k, v in columns.items()})
    df.attrs["units"] = {k: units[k] for k in columns}
    return df
