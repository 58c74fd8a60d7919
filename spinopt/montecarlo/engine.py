"""Evaluating a chunk of samples: the batched 6-DOF, the linear surrogate, and the chunk's record.

- ``SixDofEngine`` is the batched 6-DOF (``models.sixdof.SixDof.batch``) of the problem's
  vehicle, whose dispersions enter as run-time scale factors; it pickles to Dask workers as the
  vehicle and its options, and each process builds it once (compiled code comes from spinopt's
  content-hash cache, ``spinopt.native.load_or_compile``). ``evaluate_sixdof`` is the one
  function that runs burns: everything else in the Monte Carlo goes through it.
- ``surrogate_table`` builds a surrogate's table (``models.surrogate.GainTable``) over every spin
  the samples can take: every sample's velocity direction ``Y = sum_i G_i(p) x_i e^{i phi_i}``
  from the complex gains on a spin grid fine enough for their phase, and a bound on its peak body
  tilt for the validity tier (``models.validity.tier``). ``linear_surrogate_for`` is the linear
  model's (the screen, the control variate and the ``linear`` run); a run of ``model: r110`` has
  R-110's (``run_surrogate_for``).
- ``ChunkEvaluator`` draws a chunk (``sampling``), screens it, runs the model and returns its
  columns: it is what an in-process run and a Dask worker both call, so they agree bit for bit.

The linear surrogate carries the vehicle dispersions by its scale laws (``GainTable.scaled_direction``:
exact for the linear model without jet damping; with it, the damping profile is the nominal one in
stretched time); R-110, whose fits change with the vehicle, is refitted on each sample's vehicle.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..backend import Backend, with_threads
from ..models.reference import angle_between, burnout_velocity, elementwise
from ..models.surrogate import GainTable, LinearSurrogate, R110Surrogate, Surrogate
from ..models.sixdof import MAX_STEPS, N_STATES, SixDof, sixdof_model, steps_for_burn
from ..models.sixdof_fields import field_of, ignition_row
from ..options import SIXDOF_METHOD
from ..problem import Problem
from ..vehicle import DISTURBANCE_NAMES, SCALE_NAMES, Vehicle
from .sampling import (FAILED, OK, REASON_NON_FINITE, REASON_OK, REASON_RAISED, REASON_TOO_MANY_STEPS,
                       REJECTED, Inputs, Sampler, screen)

# ----------------------------------------------------------------------------------------------
# The 6-DOF


@dataclass
class SixDofEngine:
    """The batched 6-DOF of one vehicle (``models.sixdof.SixDof``, ``method``), with the vehicle's
    dispersions as run-time scales: one compile serves every sample.

    Pickles as its vehicle, gravity and options (a Dask worker rebuilds the model on first use,
    loading the compiled library from spinopt's cache when the cache is shared, compiling it
    once otherwise). ``backend`` (``spinopt.Backend``): native code or CasADi's virtual machine.
    A missing library is always built before the samples run, even with a background backend:
    thousands of burns cost more in the virtual machine than the compile, and one run never mixes
    samples of the two.
    """

    vehicle: Vehicle
    gravity: tuple[float, float, float]
    method: str = SIXDOF_METHOD
    backend: Backend = field(default_factory=Backend)
    # a problem's trajectory section: the burns then fly in its body's field from its ignition
    trajectory: object = None
    _model: SixDof | None = field(default=None, repr=False)

    @classmethod
    def from_problem(cls, problem: Problem, backend: Backend | None = None,
                     method: str = SIXDOF_METHOD) -> "SixDofEngine":
        return cls(problem.vehicle, tuple(float(g) for g in problem.gravity), method, backend or Backend(),
                   getattr(problem, "trajectory", None))

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_model"] = None
        return state

    def model(self) -> SixDof:
        """The 6-DOF, built (compiled or loaded) on first use in this process."""
        if self._model is None:
            backend = self.backend.with_(background=False)
            field = self.gravity if self.trajectory is None else field_of(self.trajectory)
            self._model = sixdof_model(self.vehicle, field, backend, self.method)
        return self._model

    @property
    def warnings(self) -> list[str]:
        return [] if self._model is None else self._model.warnings

    @property
    def compiled(self) -> bool | None:
        return None if self._model is None else self._model.compiled

    @property
    def native(self) -> str | None:
        return None if self._model is None else self._model.native

    def steps(self, params: np.ndarray, scales: np.ndarray) -> np.ndarray:
        """Each sample's step count before bucketing (``models.sixdof.steps_for_burn``)."""
        return steps_for_burn(self.vehicle, params, scales, method=self.method)


def evaluate_sixdof(engine: SixDofEngine, params: np.ndarray, scales: np.ndarray, *,
                    threads: int | None = None) -> tuple[np.ndarray, ...]:
    """Burnout states of many samples, in the engine's field: ``(xf, steps, error, sigma,
    reference)``. ``xf`` (n, 13) [SI, reference axes, body rates]; the steps each burn took (n,;
    its schedule's, ``SixDof.schedule``); the estimate of each sigma's integration error (n,)
    [rad] (``models.sixdof_error``). With a trajectory the burns fly in their orbit from its
    ignition state and attitude, and ``sigma`` (n,) [rad] (against each sample's undisturbed burn
    from the same ignition, R-110's meaning) and ``reference`` (n, 6) [m, m/s, inertial] (that
    undisturbed burnout state) come with them; in a uniform field both are NaN, sigma's reference
    being the closed form (``undisturbed_velocity``). ``params`` (n, len(PARAM_NAMES)),
    ``scales`` (n, len(SCALE_NAMES)). The one place the Monte Carlo runs burns: ``SixDof.batch``,
    where a sample's step count depends on that sample only, so its result does not depend on the
    batch it came in. A sample past the 6-DOF's work bound (``MAX_STEPS``) is not run: its row is
    NaN, its step count the one it would need. ``threads`` default: the engine backend's."""
    n = len(params)
    xf, error, sigma = np.full((n, N_STATES), np.nan), np.full(n, np.nan), np.full(n, np.nan)
    reference = np.full((n, 6), np.nan)
    steps = engine.steps(params, scales)
    run = np.flatnonzero(steps <= MAX_STEPS)
    if len(run):
        ignition = None if engine.trajectory is None else {"ignition": ignition_row(engine.trajectory)}
        burnt = engine.model().batch(params[run], scales[run], **(ignition or {}),
                                     threads=engine.backend.threads if threads is None else threads)
        xf[run], steps[run], error[run] = burnt.xf, burnt.steps_taken, burnt.error
        if ignition:
            sigma[run], reference[run] = burnt.sigma, burnt.reference
    return xf, steps, error, sigma, reference


def undisturbed_velocity(vehicle: Vehicle, gravity, scales: np.ndarray) -> np.ndarray:
    """Each sample's undisturbed burnout velocity (n, 3) [m/s, reference axes]: with every
    disturbance zero the body keeps its attitude, so ``v_u = (s_V V0 + s_t (s_T/s_m) dV(t_b)) x +
    g s_t t_b`` (``models.reference.burnout_velocity``, on the scaled vehicle)."""
    return np.column_stack(burnout_velocity(vehicle, gravity, np.asarray(scales, dtype=float)))


def burnout_angles(velocity: np.ndarray, reference: np.ndarray) -> dict[str, np.ndarray]:
    """sigma (the angle from the undisturbed velocity), gamma and lambda (R-110 eq. A14 in
    reference axes) [rad] of burnout velocities (n, 3)."""
    v = np.asarray(velocity, dtype=float)
    return {"sigma": angle_between(v.T, np.asarray(reference, dtype=float).T),
            "gamma": elementwise(np.arctan2, v[:, 2], elementwise(np.hypot, v[:, 0], v[:, 1])),
            "lambda": elementwise(np.arctan2, v[:, 1], v[:, 0]),
            "speed": np.sqrt(np.sum(v * v, axis=1))}


# ----------------------------------------------------------------------------------------------
# The linear surrogate (``models.surrogate.GainTable``) over a run's spins


def surrogate_table(problem: Problem, spin_range, *, tilt: bool = True, key: str | None = None,
                    threads: int = 1, surrogate: Surrogate | None = None) -> GainTable:
    """The table of ``surrogate`` (default: the problem's linear model) over every spin the
    samples can take at nominal spins in ``spin_range`` (low, high) [rad/s] (the spin factor's
    extremes at 5 standard deviations, ``Distribution.extremes``). Where the problem disperses the
    vehicle, the linear table carries its scales by the scale laws (``GainTable.scaled_direction``):
    the spins are then stretched by the burn-time factor, and the inertia-ratio scale ``s_x / s_I``
    spans its factors' extremes (R-110 refits each sample instead, ``GainTable.refit``).
    ``key``: what a build past the work bound names (default: the spin's dispersion, or the burn
    time without one)."""
    d = problem.dispersions

    def extremes(name):
        f = d.factor(name)
        return (1.0, 1.0) if f is None else f.extremes()

    lo_f, hi_f = extremes("spin_rate")
    ratio_range = None
    if d.vehicle_names:
        lo_t, hi_t = extremes("burn_time")
        lo_f, hi_f = lo_f * lo_t, hi_f * hi_t
        (lo_x, hi_x), (lo_i, hi_i) = extremes("roll_inertia"), extremes("transverse_inertia")
        ratio_range = (lo_x / hi_i, hi_x / lo_i)
    if key is None:  # one spin without a spin dispersion: then only the burn is long
        key = "vehicle.burn_time" if d.spin_rate is None else "dispersions.spin_rate"
    return GainTable.build(surrogate or LinearSurrogate(problem.vehicle), problem.gravity,
                           max(0.0, spin_range[0] * lo_f), spin_range[1] * hi_f, tilt=tilt, path=problem.path,
                           ratio_range=ratio_range, threads=threads, key=key)


def linear_surrogate_for(problem: Problem, sampler: Sampler, nominal_spins, threads: int = 1) -> GainTable:
    """The surrogate of a run at its nominal spins [rad/s] (``surrogate_table``)."""
    nominal = np.atleast_1d(np.asarray(nominal_spins, dtype=float))
    return surrogate_table(problem, (nominal.min(), nominal.max()), threads=threads)


def run_surrogate_for(problem: Problem, model: str, nominal_spins, threads: int = 1) -> GainTable:
    """The table a run of ``model`` evaluates every sample on: R-110's for ``r110`` (its default
    fit options, the ones ``simulate --model r110`` takes), the linear model's otherwise (the
    6-DOF's screen and control variate, or the answer of a ``linear`` run)."""
    if model != "r110":
        return linear_surrogate_for(problem, None, nominal_spins, threads)
    nominal = np.atleast_1d(np.asarray(nominal_spins, dtype=float))
    return surrogate_table(problem, (nominal.min(), nominal.max()), threads=threads,
                           surrogate=R110Surrogate(problem.vehicle))


# ----------------------------------------------------------------------------------------------
# One chunk


def input_columns(inputs: Inputs, nominal_spin: float) -> dict[str, np.ndarray]:
    """The drawn inputs as named columns [SI]: each disturbance's magnitude and azimuth, the spin
    rate, and each vehicle scale factor (``<name>_scale``)."""
    out = {"sample": inputs.index}
    for i, name in enumerate(DISTURBANCE_NAMES):
        out[name] = inputs.magnitudes[:, i]
        out[f"{name}_azimuth"] = inputs.azimuths[:, i]
    out["spin_rate"] = inputs.spin_rates(nominal_spin)
    for j, name in enumerate(SCALE_NAMES):
        out[f"{name}_scale"] = inputs.scales[:, j]
    return out


OUTPUT_COLUMNS = ("status", "reason", "sigma", "gamma", "lambda", "speed", "steps", "linear_sigma",
                  "peak_body_tilt_bound", "validity_tier", "integration_error")


@dataclass
class Chunk:
    """The record of samples ``[start, stop)``: ``columns`` by name (``input_columns`` and
    ``OUTPUT_COLUMNS``, SI), the messages of any failure, and the wall time [s]."""

    start: int
    stop: int
    columns: dict[str, np.ndarray]
    messages: list[str]
    seconds: float


class ChunkEvaluator:
    """Draws, screens and evaluates chunks of one run; picklable (a Dask worker receives it once).

    ``model``: ``sixdof`` (the linear surrogate runs beside it on the same samples, a screen and
    a control variate), ``linear`` or ``r110`` (the surrogate's table is the answer: R-110's closed
    form on every sample, its ``linear_sigma`` column NaN). ``nominal_spin`` [rad/s] is the spin the
    spin factor multiplies.
    """

    def __init__(self, problem: Problem, seed: int, model: str, nominal_spin: float, *,
                 threads: int | None = None, backend: Backend | None = None,
                 surrogate: GainTable | None = None):
        self.problem = problem
        self.sampler = Sampler(problem, seed)
        self.model = model
        self.nominal_spin = float(nominal_spin)
        backend = with_threads(backend or Backend(), threads)  # one threads source (backend notes)
        self.threads = backend.threads
        self.surrogate = surrogate or run_surrogate_for(problem, model, nominal_spin, self.threads)
        self.sixdof = SixDofEngine.from_problem(problem, backend) if model == "sixdof" else None

    def __call__(self, start: int, stop: int) -> Chunk:
        t0 = time.perf_counter()
        inputs = self.sampler.draw(start, stop)
        return self.evaluate(inputs, start, stop, t0)

    def evaluate(self, inputs: Inputs, start: int = 0, stop: int | None = None, t0: float | None = None) -> Chunk:
        t0 = time.perf_counter() if t0 is None else t0
        n = inputs.n
        cols = input_columns(inputs, self.nominal_spin)
        reason = screen(self.problem.vehicle, inputs)
        status = np.where(reason > 0, REJECTED, OK).astype(np.int8)
        out = {k: np.full(n, np.nan) for k in ("sigma", "gamma", "lambda", "speed", "linear_sigma",
                                              "peak_body_tilt_bound", "integration_error")}
        out["steps"] = np.zeros(n, dtype=np.int64)
        out["validity_tier"] = np.full(n, -1, dtype=np.int8)
        if self.orbit:
            out.update(orbit_nan_columns(n))
        messages: list[str] = []
        ok = np.flatnonzero(status == OK)
        if len(ok):
            sub = inputs if len(ok) == n else inputs.take(ok)
            lin = self.surrogate.evaluate(sub.magnitudes, sub.azimuths, sub.spin_rates(self.nominal_spin),
                                          sub.scales)
            if self.surrogate.surrogate.name == "linear":
                out["linear_sigma"][ok] = lin["sigma"]
            out["peak_body_tilt_bound"][ok] = lin["peak_body_tilt_bound"]
            out["validity_tier"][ok] = lin["tier"]
            if self.model != "sixdof":
                for k in ("sigma", "gamma", "lambda", "speed"):
                    out[k][ok] = lin[k]
            else:
                self._sixdof(sub, ok, out, messages)
        bad = (status == OK) & ~(np.isfinite(out["sigma"]) & np.isfinite(out["gamma"]) & np.isfinite(out["lambda"]))
        reason = np.where(bad & (reason == REASON_OK), REASON_NON_FINITE, reason).astype(np.int8)
        reason[np.flatnonzero(out.pop("_raised", np.zeros(n, bool)))] = REASON_RAISED
        reason[(status == OK) & (out["steps"] > MAX_STEPS)] = REASON_TOO_MANY_STEPS
        status = np.where(bad, FAILED, status).astype(np.int8)
        cols.update(status=status, reason=reason, **out)
        stop = start + n if stop is None else stop
        return Chunk(start, stop, cols, messages, time.perf_counter() - t0)

    @property
    def orbit(self) -> bool:
        """Whether this run flies the burns in their orbit (a 6-DOF run of a trajectory problem)."""
        return self.sixdof is not None and self.sixdof.trajectory is not None

    def _sixdof(self, sub: Inputs, rows: np.ndarray, out: dict, messages: list[str]) -> None:
        params = sub.params(self.nominal_spin)
        raised = np.zeros(len(out["sigma"]), bool)
        try:
            burnt = evaluate_sixdof(self.sixdof, params, sub.scales, threads=self.threads)
        except Exception as exc:  # isolate the samples that raise: the rest of the chunk still runs
            burnt = (np.full((len(rows), N_STATES), np.nan), np.zeros(len(rows), dtype=np.int64),
                     np.full(len(rows), np.nan), np.full(len(rows), np.nan), np.full((len(rows), 6), np.nan))
            for k in range(len(rows)):
                try:
                    one = evaluate_sixdof(self.sixdof, params[k:k + 1], sub.scales[k:k + 1], threads=1)
                    for whole, part in zip(burnt, one):
                        whole[k] = part[0]
                except Exception as exc_k:
                    raised[rows[k]] = True
                    messages.append(f"sample {int(sub.index[k])}: {type(exc_k).__name__}: {exc_k}")
            if not raised.any():
                messages.append(f"a batch raised {type(exc).__name__}: {exc}; its samples ran one by one")
        xf, steps, error = burnt[:3]
        messages += [w for w in self.sixdof.warnings if w not in messages]
        if self.orbit:
            angles = self._orbit(xf, burnt[3], burnt[4], rows, out)
        else:
            angles = burnout_angles(xf[:, 3:6], undisturbed_velocity(self.problem.vehicle, self.problem.gravity,
                                                                     sub.scales))
        for k in ("sigma", "gamma", "lambda", "speed"):
            out[k][rows] = angles[k]
        out["steps"][rows] = steps
        out["integration_error"][rows] = error
        out["_raised"] = raised


    def _orbit(self, xf, sigma, reference, rows, out) -> dict:
        """The orbit columns of burns in their orbit, and sigma (the 6-DOF's, against each
        sample's undisturbed burn), gamma, lambda and the speed of the burnout velocity in the
        ignition body axes (the reference axes of a burn without a trajectory, docs/injection.md)."""
        from ..models.orbit import ignition
        from .orbit import orbit_columns

        for k, v in orbit_columns(xf[:, :6], reference, self.problem.trajectory.body).items():
            out[k][rows] = v
        local = xf[:, 3:6] @ ignition(self.problem.trajectory).attitude_matrix  # R0^T v, row by row
        angles = burnout_angles(local, local)
        angles["sigma"] = sigma
        return angles


def orbit_nan_columns(n: int) -> dict[str, np.ndarray]:
    """The orbit columns (``montecarlo.orbit``) of ``n`` samples not evaluated: NaN."""
    from .orbit import column_units

    return {k: np.full(n, np.nan) for k in column_units()}


def failed_chunk(evaluator: ChunkEvaluator, start: int, stop: int, message: str) -> Chunk:
    """The record of a chunk whose evaluation raised as a whole: every sample failed (reason 7,
    the model raised), its inputs kept, the exception's type and text in its messages."""
    inputs = evaluator.sampler.draw(start, stop)
    n = inputs.n
    cols = input_columns(inputs, evaluator.nominal_spin)
    cols.update(status=np.full(n, FAILED, np.int8), reason=np.full(n, REASON_RAISED, np.int8),
                **{k: np.full(n, np.nan) for k in ("sigma", "gamma", "lambda", "speed", "linear_sigma",
                                                   "peak_body_tilt_bound", "integration_error")},
                steps=np.zeros(n, np.int64), validity_tier=np.full(n, -1, np.int8))
    if getattr(evaluator, "orbit", False):
        cols.update(orbit_nan_columns(n))
    return Chunk(start, stop, cols, [f"samples {start} to {stop - 1}: {message}"], 0.0)


def evaluate_or_fail(evaluator: ChunkEvaluator, start: int, stop: int) -> Chunk:
    """``evaluator(start, stop)``, or, when the evaluation itself raises, the chunk's samples
    failed with the exception's real reason (``failed_chunk``). An in-process run and a Dask
    worker both call this, so a model failure is recorded the same way in both, and an exception
    that reaches a Dask client from a task is never the model's: it is the cluster's (lost work).
    """
    try:
        return evaluator(start, stop)
    except Exception as exc:  # the model's failure: these samples failed, the run goes on
        return failed_chunk(evaluator, start, stop, f"{type(exc).__name__}: {exc}")


__all__ = ["Chunk", "ChunkEvaluator", "OUTPUT_COLUMNS", "surrogate_table", "SixDofEngine",
           "burnout_angles", "evaluate_or_fail", "evaluate_sixdof", "failed_chunk", "input_columns",
           "linear_surrogate_for", "run_surrogate_for", "undisturbed_velocity"]
