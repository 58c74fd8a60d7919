"""Simulate one burn or sweep the spin rate, with any of the three models.

``simulate`` returns a ``Trajectory`` (time histories in SI, ``sigma_final`` in rad); ``sweep``
returns a ``Sweep`` (sigma at burnout against spin rate, per model). Both carry ``status``
(``spinopt.status.Status``: ``ok``, or ``failed`` when the model produced non-finite values),
``success``, ``message`` and ``warnings``, give their numbers as a pandas DataFrame
(``to_pandas``) and plot themselves (``plot``); plotting and printing live elsewhere. The model
is chosen by name from ``spinopt.models.MODELS``, each with its own closed set of options.
Spin rates may be given in SI (rad/s), as pint quantities or as text such as ``"120 rpm"``.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from .backend import Backend, resolve
from .checks import check_spin_rate, check_spin_rates
from .errors import SpinoptError
from .models import MODEL_NAMES, RunInfo, get_model
from .models.results import HISTORY_UNITS, Peaks, data_frame

if TYPE_CHECKING:
    from .models.injection import Injection
    from .orbit_quantities import OrbitalElements, OrbitDeviation
from .problem import Problem
from .progress import adapt, estimate
from .status import Outcome, Status
from .text import finite_or_none, format_count, format_duration
from .units import RPM
from .vehicle import DISTURBANCE_NAMES, DISTURBANCE_SI_UNITS

__all__ = ["MODEL_NAMES", "Sweep", "Trajectory", "check_sweep_points", "simulate", "sweep"]

# The most spin rates one sweep may take. A sweep is a curve: the finest ripple of sigma against
# spin (2.4 rpm on the spherical motor, README) needs about 1100 points over 20-400 rpm, and
# 100,000 resolve it a hundred times over; past that the count is a slip (1e7 points ran for hours).
MAX_SWEEP_POINTS = 100_000
# Wall time a spin rate costs each model, for the estimate printed before a long sweep (measured on
# the Scout-like stage, 2000 points over 40-400 rpm: 6-DOF 0.1 ms, linear 1.4 ms, R-110 1.0 ms)
SWEEP_SECONDS_PER_POINT = {"sixdof": 1e-4, "linear": 1.5e-3, "r110": 1.1e-3}  # [s]


def check_sweep_points(points: int, models: Sequence[str], argument: str = "points") -> float:
    """Refuse a sweep of more than ``MAX_SWEEP_POINTS`` spin rates, at once and with the numbers;
    the estimated wall time [s] otherwise."""
    seconds = points * sum(SWEEP_SECONDS_PER_POINT.get(m, 1e-3) for m in models)
    if points > MAX_SWEEP_POINTS:
        raise SpinoptError(
            f"{format_count(points)} spin rates are more than the {format_count(MAX_SWEEP_POINTS)} a "
            f"sweep may take (they would take about {format_duration(seconds)} with "
            f"{', '.join(models)}); a sweep is a curve, and 1100 points resolve the finest ripple "
            "of sigma against spin of the examples: take fewer points, or narrow the spin range",
            argument=argument)
    return seconds


_finite_or_none = finite_or_none


@dataclass(eq=False)
class Trajectory(Outcome, Peaks):
    """One burn. Angles in rad, rates in rad/s, time in s; ``*_deg`` properties for display.

    ``outputs`` holds the time histories by name (``spinopt.models.results.HISTORY_UNITS``), all
    over ``time``; ``directions`` the surrogates' complex X, Y, w (non-rolling axes). ``status``
    is ``ok``, or ``failed`` (with the reason in ``message``) when the burn produced non-finite
    values; ``success`` is ``status is Status.OK``.
    """

    model: str
    spin_rate: float  # [rad/s]
    time: np.ndarray  # [s]
    outputs: dict[str, np.ndarray]  # sigma, gamma, lambda, roll, pitch, yaw, body_tilt, ...
    sigma_final: float  # [rad]
    info: RunInfo = field(default_factory=RunInfo)
    problem: Problem | None = None
    directions: dict[str, np.ndarray] | None = None
    # with a trajectory section: the osculating orbit at burnout, its deviation from the
    # undisturbed burnout orbit, and how it was made (models.injection.Injection; None without)
    injection: "Injection | None" = None

    @property
    def orbit(self) -> "OrbitalElements | None":
        """The osculating orbit at burnout (``orbit_quantities.OrbitalElements``), or None without a
        trajectory."""
        return None if self.injection is None else self.injection.elements

    @property
    def orbit_deviation(self) -> "OrbitDeviation | None":
        """The orbit at burnout minus the undisturbed one (``orbit_quantities.OrbitDeviation``; the
        surrogates' by the first-order map), or None without a trajectory."""
        return None if self.injection is None else self.injection.deviation

    def __getitem__(self, name: str) -> np.ndarray:
        return self.outputs[name]

    @property
    def sigma(self) -> np.ndarray:
        """sigma over the burn [rad]."""
        return self.outputs["sigma"]

    @property
    def sigma_final_deg(self) -> float:
        return math.degrees(self.sigma_final)

    @property
    def spin_rate_rpm(self) -> float:
        return self.spin_rate / RPM

    def final(self) -> dict[str, float]:
        """Burnout values of the scalar histories [SI]."""
        return {k: float(v[-1]) for k, v in self.outputs.items() if np.ndim(v) == 1 and k != "time"}

    def to_dict(self) -> dict:
        """Plain data for JSON: headline numbers with units in the key names, SI burnout values;
        with a trajectory also ``orbit``, ``orbit_deviation`` and ``orbit_undisturbed``
        (``models.injection.Injection.to_dict``)."""
        fin = self.final()
        out = {
            "model": self.model,
            "spin_rate_rpm": self.spin_rate_rpm,
            "sigma_deg": _finite_or_none(self.sigma_final_deg),
            "gamma_deg": _finite_or_none(math.degrees(fin.get("gamma", math.nan))),
            "lambda_deg": _finite_or_none(math.degrees(fin.get("lambda", math.nan))),
            # the undisturbed path's turn by gravity, which sigma leaves out (0 without gravity)
            "gravity_turn_deg": _finite_or_none(math.degrees(fin.get("gravity_turn", 0.0))),
            "peak_body_tilt_deg": _finite_or_none(math.degrees(self.peak_body_tilt)),
            "peak_angle_of_attack_deg": _finite_or_none(math.degrees(self.peak_angle_of_attack)),
            "speed_at_burnout_m_per_s": _finite_or_none(fin.get("speed", math.nan)),
            **super().to_dict(),
            "burnout_si": {k: _finite_or_none(v) for k, v in fin.items()},
            "info": self.info.to_dict(),
            "options": self.problem.vehicle.options() if self.problem is not None else None,
            "source": self.problem.source if self.problem is not None else None,
        }
        if self.injection is not None:
            out.update(self.injection.to_dict())
        return out

    def __repr__(self) -> str:
        name = self.problem.name if self.problem is not None else "stage"
        head = (f"Trajectory({self.model}, {name}, {self.spin_rate_rpm:.5g} rpm: sigma at burnout "
                f"{self.sigma_final_deg:.5g} deg, peak body tilt {math.degrees(self.peak_body_tilt):.3g} deg")
        return f"{head}; {len(self.time)} samples, {len(self.warnings)} warnings{self.failure_note()})"

    def to_pandas(self):
        """The time histories as a ``pandas.DataFrame``, one row a recorded time [SI, angles in
        rad]: a column per scalar history (``time`` first), a vector history as ``<name>_x``,
        ``_y``, ``_z``; ``df.attrs["units"]`` maps each column to its SI unit (the convention of
        every ``to_pandas``). Needs pandas (``pip install pandas``)."""
        columns: dict[str, np.ndarray] = {}
        units: dict[str, str] = {}
        for name, value in self.outputs.items():
            value = np.asarray(value)
            unit = HISTORY_UNITS.get(name, "1")
            if value.ndim == 1:
                columns[name], units[name] = value, unit
            elif value.ndim == 2 and value.shape[0] == 3:  # a vector over time (position, velocity)
                for axis, row in zip("xyz", value):
                    columns[f"{name}_{axis}"], units[f"{name}_{axis}"] = row, unit
        return data_frame(columns, units, "Trajectory.to_pandas")

    def plot(self, path=None, *, ax=None):
        """Attitude, sigma and Euler angles against time (``spinopt.plots.plot_trajectory``),
        drawn into ``ax`` (a 2 x 2 array of Axes for every panel, or one Axes for sigma against
        time alone) or, when ``ax`` is None, into a new ``Figure``; written to ``path`` when given.
        Returns the Axes drawn into (``ax`` itself, or the new figure's 2 x 2 array)."""
        from .plots import axes_of, plot_trajectory

        return axes_of(plot_trajectory(self, path, ax=ax), ax)


@dataclass(eq=False)
class Sweep(Outcome):
    """sigma at burnout against spin rate, one array per model [rad, rad/s].

    ``status`` is ``ok``, or ``failed`` (``message`` says at how many spin rates) when a model
    gave a non-finite sigma; ``success`` is ``status is Status.OK``.
    """

    spin_rates: np.ndarray  # [rad/s]
    sigma: dict[str, np.ndarray]  # model -> sigma_final [rad]
    seconds: dict[str, float] = field(default_factory=dict)  # model -> wall time [s]
    problem: Problem | None = None
    gains: np.ndarray | None = None  # (n, 4) complex, linear model only
    peak_body_tilt: dict[str, np.ndarray] = field(default_factory=dict)  # surrogate -> [rad]
    # sixdof -> each point's estimate of sigma's integration error [rad] (models.sixdof_error)
    error: dict[str, np.ndarray] = field(default_factory=dict)
    accuracy: dict[str, dict] = field(default_factory=dict)  # model -> its worst estimate (RunInfo keys)
    native: dict[str, str] = field(default_factory=dict)  # model -> "compiled" or "virtual machine (why)"

    @property
    def models(self) -> tuple[str, ...]:
        return tuple(self.sigma)

    @property
    def spin_rate_rpm(self) -> np.ndarray:
        return self.spin_rates / RPM

    @property
    def sigma_deg(self) -> dict[str, np.ndarray]:
        return {m: np.degrees(s) for m, s in self.sigma.items()}

    def to_dict(self) -> dict:
        """Plain data for JSON: aligned lists, ``null`` where a point is not finite."""
        def degrees(s):
            return [_finite_or_none(float(x)) for x in np.degrees(s)]

        out = {
            "model": ",".join(self.models),
            "spin_rate_rpm": [float(x) for x in self.spin_rate_rpm],
            **super().to_dict(),
        }
        if len(self.models) == 1:
            out["sigma_deg"] = degrees(self.sigma[self.models[0]])
        else:
            out["sigma_deg"] = {m: degrees(s) for m, s in self.sigma.items()}
        if self.peak_body_tilt:
            out["peak_body_tilt_deg"] = {m: degrees(s) for m, s in self.peak_body_tilt.items()}
        for m, e in self.error.items():  # the worst point, and every point's estimate
            out.setdefault("integration_error", {})[m] = {
                **self.accuracy.get(m, {}), "estimate_rad": [_finite_or_none(float(x)) for x in e]}
        out["seconds"] = dict(self.seconds)
        if self.native:
            out["native"] = dict(self.native)
        if self.problem is not None:
            out["options"] = self.problem.vehicle.options()
            out["source"] = self.problem.source
        return out

    def __repr__(self) -> str:
        name = self.problem.name if self.problem is not None else "stage"
        rpm = self.spin_rate_rpm
        peaks = ", ".join(f"{m} max {np.nanmax(s):.4g} deg" for m, s in self.sigma_deg.items())
        tail = self.failure_note()
        return (f"Sweep({', '.join(self.models)}, {name}: {len(rpm)} spin rates {rpm.min():.4g} to "
                f"{rpm.max():.4g} rpm; sigma {peaks}; {len(self.warnings)} warnings{tail})")

    def to_pandas(self):
        """The sweep as a ``pandas.DataFrame``, one row a spin rate [SI, angles in rad]:
        ``spin_rate``, then ``sigma_<model>`` for each model, ``peak_body_tilt_<model>`` for the
        surrogates, ``integration_error_<model>`` for the 6-DOF and, with the linear model, its
        complex gains ``gain_<disturbance>`` [rad per SI unit of the disturbance];
        ``df.attrs["units"]`` maps each column to its unit. Needs pandas."""
        columns: dict[str, np.ndarray] = {"spin_rate": np.asarray(self.spin_rates)}
        units = {"spin_rate": "rad/s"}
        for prefix, values in (("sigma", self.sigma), ("peak_body_tilt", self.peak_body_tilt),
                               ("integration_error", self.error)):
            for model, v in values.items():
                columns[f"{prefix}_{model}"], units[f"{prefix}_{model}"] = np.asarray(v), "rad"
        if self.gains is not None:
            for i, name in enumerate(DISTURBANCE_NAMES):
                columns[f"gain_{name}"] = np.asarray(self.gains)[:, i]
                units[f"gain_{name}"] = f"rad/({DISTURBANCE_SI_UNITS[name]})"
        return data_frame(columns, units, "Sweep.to_pandas")

    def plot(self, path=None, *, ax=None):
        """sigma against spin rate, one curve per model (``spinopt.plots.plot_sweep``), drawn into
        ``ax`` (one Axes for the curves; with the 6-DOF and a surrogate, an array of two adds the
        surrogates' error panel below) or into a new ``Figure``; written to ``path`` when given.
        Returns the Axes drawn into."""
        from .plots import axes_of, plot_sweep

        return axes_of(plot_sweep(self, path, ax=ax), ax)


def simulate(problem: Problem, spin_rate=None, *, model: str = "sixdof",
             backend: Backend | None = None, progress: Callable | None = None,
             **options) -> Trajectory:
    """Simulate the burn of ``problem`` at ``spin_rate`` [rad/s] (default: the file's spin rate).

    Parameters
    ----------
    problem : Problem
        The stage, its disturbances and gravity (``spinopt.load_problem``).
    spin_rate : float, pint Quantity or str, optional
        Spin rate p0, >= 0: a float in rad/s, a pint Quantity or text such as ``"120 rpm"``.
    model : str
        ``sixdof`` (truth), ``linear`` (small-angle, exact) or ``r110`` (closed form).
    backend : Backend, optional
        How the 6-DOF's native code is built and run (``spinopt.Backend``; default
        ``Backend()``: loaded from the compile cache, or compiled before the burn runs).
    **options
        The model's own options (``spinopt.models.MODELS[model].options``): for ``sixdof``
        ``integrator`` (``rk``, fixed steps tied to the fastest rotation, or ``cvodes``,
        adaptive), ``method`` (``dp5_nonrolling`` or ``rk4``), ``steps_per_revolution`` and
        ``steps`` (``compile``: deprecated, use ``backend``); for ``r110`` ``fit`` and
        ``inertia_ratio``.
    progress : callable, optional
        ``progress(done, total)`` in steps while a 6-DOF burn is recorded (the surrogates take
        milliseconds and do not call it); a ``spinopt.progress.Progress`` also hears the run's
        estimated time first.

    Returns
    -------
    Trajectory
        Time histories [SI, angles in rad]; ``status`` is ``failed`` (with the reason in
        ``message``) when the result is not finite.
    """
    spec = get_model(model)
    p0 = check_spin_rate(problem.spin_rate if spin_rate is None else spin_rate)
    options = spec.check_options(options)
    if progress is not None and "progress" in spec.options:
        options["progress"] = progress
    backend = resolve(backend, options.pop("compile", None), where="simulate")
    run = spec.simulate(problem, p0, backend=backend, **options)
    ok = bool(np.isfinite(run.sigma_final)) and all(
        np.all(np.isfinite(v)) for v in run.outputs.values())
    return Trajectory(model, p0, run.outputs["time"], dict(run.outputs), run.sigma_final,
                      run.info, problem, run.directions, run.orbit, status=Status.OK if ok else Status.FAILED,
                      message="ok" if ok else f"{model}: the burn produced non-finite values",
                      warnings=[*problem.warnings, *run.warnings])


def sweep(problem: Problem, spin_rates, *, models: Sequence[str] = ("sixdof",),
          progress: Callable[[int, int], None] | None = None, backend: Backend | None = None,
          **options) -> Sweep:
    """sigma at burnout for each spin rate [rad/s] and each model in ``models``.

    Parameters
    ----------
    problem : Problem
        The stage and its disturbances.
    spin_rates : array_like, pint Quantity or list of str
        Spin rates, each >= 0: floats in rad/s, a pint Quantity array, or texts such as
        ``["40 rpm", "400 rpm"]`` (``spinopt.units.si_values``).
    models : sequence of str
        Any of ``MODEL_NAMES``.
    progress : callable, optional
        Called as ``progress(done, total)`` while the sweep runs.
    backend : Backend, optional
        How the 6-DOF's native code is built and run (``spinopt.Backend``), and its threads.
    **options
        Model options; each goes to the requested models that take it (an option none of them
        takes is an error).

    Returns
    -------
    Sweep
        sigma [rad] per model, aligned with ``spin_rates``.
    """
    models = tuple(models)
    if not models:
        raise SpinoptError(f"give at least one model of {', '.join(MODEL_NAMES)}", argument="models")
    try:  # the count first: a slip of 1e7 spin rates is refused before they are converted
        count = len(spin_rates)
    except TypeError:
        count = int(np.size(spin_rates))
    if count > MAX_SWEEP_POINTS:
        check_sweep_points(count, models, argument="spin_rates")
    spin_rates = check_spin_rates(spin_rates)
    estimate(progress, check_sweep_points(len(spin_rates), models, argument="spin_rates"),
             f"{len(spin_rates)} spin rates, {', '.join(models)}")
    progress = adapt(progress)
    specs = [get_model(m) for m in models]
    for key in options:
        if not any(key in s.sweep_options for s in specs):
            specs[0].check_options({key: options[key]}, sweep=True)
    backend = resolve(backend, options.pop("compile", None), where="sweep")
    sigma: dict[str, np.ndarray] = {}
    warnings: list[str] = list(problem.warnings)
    seconds: dict[str, float] = {}
    gains = None
    peaks: dict[str, np.ndarray] = {}
    errors: dict[str, np.ndarray] = {}
    accuracy: dict[str, dict] = {}
    native: dict[str, str] = {}
    total = len(spin_rates) * len(models)
    for k, spec in enumerate(specs):
        start = _time.perf_counter()
        opts = {key: v for key, v in options.items() if key in spec.sweep_options}
        if progress and "progress" in spec.sweep_options:
            opts["progress"] = lambda done, _n, k=k: progress(k * len(spin_rates) + done, total)
        res = spec.sweep(problem, spin_rates, backend=backend, **opts)
        sigma[spec.name] = np.asarray(res.sigma)
        warnings += [w for w in res.warnings if w not in warnings]
        if res.peak_body_tilt is not None:
            peaks[spec.name] = np.asarray(res.peak_body_tilt)
        if res.error is not None:
            errors[spec.name] = np.asarray(res.error)
            accuracy[spec.name] = {k: v for k, v in res.info.to_dict().items() if k.startswith("integration_error")}
        if spec.name == "linear":
            gains = res.gains
        if res.info is not None and res.info.native:
            native[spec.name] = res.info.native
        seconds[spec.name] = _time.perf_counter() - start
        if progress and "progress" not in spec.sweep_options:
            progress((k + 1) * len(spin_rates), total)
    bad = {m: int(np.sum(~np.isfinite(v))) for m, v in sigma.items() if not np.all(np.isfinite(v))}
    ok = not bad
    message = "ok" if ok else "non-finite sigma at " + ", ".join(
        f"{n} of {len(spin_rates)} spin rates ({m})" for m, n in bad.items())
    return Sweep(spin_rates, sigma, seconds, problem, gains, peaks, errors, accuracy, native,
                 status=Status.OK if ok else Status.FAILED, message=message, warnings=warnings)
