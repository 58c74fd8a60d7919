"""Exponential fits ``y(t) ~ y0 e^{k t}`` of a vehicle's profiles, as R-110's closed form needs
them (its eqs. 14, 23 and 32): least squares on ``ln|y|`` over the burn, or matched at ignition
(value and exact log slope), with the worst relative error of the fit over the burn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SpinoptError


@dataclass(frozen=True)
class ExponentialFit:
    """``y(t) ~ value0 e^{rate t}`` [SI] and the worst relative error of the fit over the burn."""

    value0: float
    rate: float  # [1/s]
    max_relative_error: float

    def __call__(self, t):
        return self.value0 * np.exp(self.rate * np.asarray(t, dtype=float))


def _exp_fit(t: np.ndarray, y: np.ndarray, method: str, slope0: float | None = None) -> ExponentialFit:
    """Fit ``y = value0 e^{rate t}`` (y of one sign). ``slope0``: exact d ln y/dt at 0 (ignition)."""
    if np.any(y == 0) or np.any(np.sign(y) != np.sign(y[0])):
        k = int(np.argmax((y == 0) | (np.sign(y) != np.sign(y[0]))))
        raise SpinoptError(
            f"R-110's closed form fits exponentials (eqs. 14, 23) to quantities that keep one sign "
            f"over the burn, but one reaches {y[k]:.3g} at t = {t[k]:.4g} s (a thrust curve that "
            "starts or ends at zero, such as a motor file's, cannot be written k1 e^(k2 t)): use "
            "model linear or sixdof for this stage", argument="model")
    sign = float(np.sign(y[0]))
    ly = np.log(np.abs(y))
    if method == "least_squares":
        rate, intercept = np.polyfit(t, ly, 1)
    else:
        rate = slope0 if slope0 is not None else float((ly[1] - ly[0]) / (t[1] - t[0]))
        intercept = ly[0]
    fitted = sign * np.exp(intercept + rate * t)
    err = float(np.max(np.abs(fitted / y - 1.0)))
    return ExponentialFit(sign * float(np.exp(intercept)), float(rate), err)


def _log_slope_at_ignition(fn, tb: float) -> float:
    """d ln|f|/dt at t = 0+ by a one-sided second-order difference (profiles are smooth at 0+)."""
    h = 1e-6 * tb
    f0, f1, f2 = (abs(float(fn(np.array([x]))[0])) for x in (0.0, h, 2 * h))
    return (-3 * math.log(f0) + 4 * math.log(f1) - math.log(f2)) / (2 * h)
