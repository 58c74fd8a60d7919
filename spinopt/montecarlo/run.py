"""``monte_carlo(problem)``: sigma at burnout over the problem's dispersions, and its sign-off
statistics.

A run draws ``samples`` samples (``sampling``: sample ``i`` from its own counter block, the same
in any chunking), cuts them into chunks of ``chunk_size``, evaluates each chunk through the batched
6-DOF or the linear surrogate (``engine``) in this process (CasADi map threads) or on a Dask
cluster (``distributed``), optionally writes each chunk to Parquet as it finishes (``store``, so
an interrupted run resumes), and reduces the samples to the statistics, the sensitivity and, for
the 6-DOF, the linear surrogate's check on the same samples (``analysis``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import warnings as _warnings

from ..backend import Backend, resolve, with_threads
from ..checks import check_choice, check_fraction, check_percentile, check_spin_rate, check_whole_number
from ..dispersions import MonteCarloSpec
from ..errors import Interrupted, SpinoptError
from ..text import from_percent
from ..options import DEFAULT_CHUNK_SIZE, MONTE_CARLO_MODELS, SCREEN_CHOICES
from ..problem import Problem
from ..units import si_value
from . import analysis
from .analysis import REJECTED_POLICIES
from ..progress import adapt, estimate, phased
from .cost import run_size
from .engine import Chunk, ChunkEvaluator, input_columns
from .result import MonteCarloInfo, MonteCarloResult
from .sampling import FAILED, REASON_OK, REASONS, SCHEME
from .statistics import wilks_sample_size
from .store import DamagedChunk
from .screen import SAFETY_FACTOR
from .tail import TailRun, run_tail
from .tasks import Scheduler, evaluate_chunks
from .verdict import run_warnings, screened_verdict, verdict

# Linear samples behind the control variate of a 6-DOF run: this many times the 6-DOF's, at least
# CONTROL_VARIATE_MIN, at most CONTROL_VARIATE_MAX (the linear model costs about 1 us a sample).
CONTROL_VARIATE_FACTOR = 10
CONTROL_VARIATE_MIN = 100_000
CONTROL_VARIATE_MAX = 1_000_000
DEFAULT_SENSITIVITY_ROWS = 1024  # rows of the 6-DOF's Saltelli design, a power of two


def probability_argument(probability, percentile, *, where: str, stacklevel: int = 3) -> float | None:
    """The ``probability`` [fraction] a call asked for, from ``probability`` or the deprecated
    ``percentile`` [%] (a DeprecationWarning; both at once is an error); None when neither."""
    if percentile is not None:
        if probability is not None:
            raise SpinoptError("give probability (a fraction, e.g. 0.9973) or the deprecated "
                               "percentile (in percent), not both", argument="percentile")
        _warnings.warn(f"{where}(percentile=...) in percent is deprecated: pass probability= as a "
                       f"fraction (probability={from_percent(check_percentile(percentile)):g} for "
                       f"percentile={percentile:g}), the Python API's convention for every "
                       "probability", DeprecationWarning, stacklevel=stacklevel)
        return from_percent(check_percentile(percentile))
    return None if probability is None else check_fraction(probability, "probability")


def plan(probability: float | None = None, confidence: float | None = None, rank: int = 1, *,
         percentile: float | None = None):
    """The samples Wilks' formula needs for the ``rank``-th largest sample to bound the
    ``probability`` quantile (a fraction, e.g. 0.9973) at ``confidence`` (a fraction, e.g. 0.9)
    (``statistics.wilks_sample_size``): no simulation. ``percentile`` [%] is the deprecated
    spelling of ``probability``."""
    p = probability_argument(probability, percentile, where="plan")
    if p is None:
        raise SpinoptError("give the probability to bound, a fraction such as 0.9973",
                           argument="probability")
    if confidence is None:
        raise SpinoptError("give the confidence of the bound, a fraction such as 0.9",
                           argument="confidence")
    return wilks_sample_size(p, check_fraction(confidence, "confidence"), rank)


def monte_carlo(problem: Problem, *, samples: int | None = None, seed: int | None = None,
                model: str | None = None, probability: float | None = None,
                confidence: float | None = None, spin_rate=None, tolerance=None,
                chunk_size: int | None = None, threads: int | None = None,
                scheduler: str | None = None, workers: int | None = None, out_dir=None,
                resume: bool = False, max_chunks: int | None = None, sensitivity: bool = True,
                sensitivity_rows: int = DEFAULT_SENSITIVITY_ROWS, control_variate: bool = True,
                screen: str | None = None, rejected: str | None = None,
                backend: Backend | None = None, progress=None, compile=None,
                percentile: float | None = None) -> MonteCarloResult:
    """Monte Carlo of sigma at burnout over ``problem.dispersions``.

    Parameters
    ----------
    problem : Problem
        With a ``dispersions`` section; its ``monte_carlo`` section gives the defaults below.
    samples, seed, model, chunk_size : optional
        Override ``monte_carlo.samples``, ``seed``, ``model`` (``sixdof``, ``linear`` or ``r110``:
        R-110's closed form on every sample, no screen; docs/montecarlo.md) and
        ``chunk_size``.
    probability : float, optional
        The quantile of sigma to bound, a fraction (0.9973 for the 99.73th percentile; default
        ``monte_carlo.percentile`` of the file). ``percentile`` [%] is its deprecated spelling.
    confidence : float, optional
        Confidence of its one-sided upper bound, a fraction (0.9 for 90 %).
    spin_rate : float, pint Quantity or str, optional
        Nominal spin rate the spin factor multiplies: rad/s, a Quantity or text such as
        ``"120 rpm"`` (default: the problem's).
    tolerance : float, pint Quantity or str, optional
        Pointing tolerance for the exceedance probability: rad, a Quantity or text such as
        ``"0.5 deg"`` (default: ``design.pointing_tolerance`` when the problem has a design block).
    threads : int, optional
        CasADi map threads of the in-process 6-DOF: a shorthand for ``backend.threads`` (given, it
        wins over the backend's, ``spinopt.backend.with_threads``; default the backend's, the
        usable CPUs).
    scheduler : str, optional
        ``"local"`` (a Dask ``LocalCluster`` here) or ``"tcp://HOST:PORT"``; default: this process.
    workers : int, optional
        Worker processes of the local cluster (default: the CPUs this process may use).
    out_dir : path, optional
        Write each chunk to Parquet with a manifest (``store``).
    resume : bool
        Continue the run in ``out_dir`` (the same answer as an uninterrupted run).
    max_chunks : int, optional
        Stop after evaluating this many chunks (the run can be continued with ``resume``).
    sensitivity : bool
        Which input drives sigma: the linear model's exact shares of E[sigma^2] (linear runs with
        uniform azimuths), else Sobol' indices on a Saltelli design of ``sensitivity_rows`` rows
        (``sensitivity_rows (groups + 2)`` runs of the model).
    control_variate : bool
        6-DOF runs with the screen off: the linear surrogate over more samples as a control
        variate and tail screen.
    screen : {"on", "off"}, optional
        6-DOF runs (default ``monte_carlo.screen``, on): the screened tail (``montecarlo.screen``,
        docs/montecarlo.md): the linear surrogate on every sample and the 6-DOF where the
        percentile, its bounds, the exceedance count, the minimum and the maximum can depend on
        it (those are then the 6-DOF's on every sample, bit for bit), plus a random audit; the
        mean and std by control variate with their standard errors. ``off``: the 6-DOF on every
        sample.
    rejected : {"exclude", "exceed"}, optional
        How samples rejected as outside the dispersion model enter the tail statistics (default
        ``monte_carlo.rejected``, exclude): left out, or counted as exceeding every sample.
    backend : Backend, optional
        How the 6-DOF runs (``spinopt.Backend``: native code, built before the samples run when
        it is not cached, or CasADi's virtual machine). ``compile`` (``"now"``, ``"off"``) is its
        deprecated form.
    progress : callable, optional
        ``progress(done, total)`` in samples, as chunks finish.

    Returns
    -------
    MonteCarloResult
        Per-sample columns, ``statistics`` (``SigmaStatistics``), ``sensitivity``, ``surrogate``
        (6-DOF runs), ``warnings``, ``info`` (timings, samples per second, workers) and ``status``:
        ``ok`` (complete), ``partial`` (samples lost by the cluster, or a run stopped by
        ``max_chunks``: resume it), ``failed`` (no sample could be evaluated).

    Raises
    ------
    SpinoptError
        A bad argument, or a scheduler that cannot be reached or has no workers.
    spinopt.errors.Interrupted
        Ctrl-C: the outstanding work cancelled, the cluster closed; ``kept`` says what is kept.
    """
    t_start = time.perf_counter()
    probability = probability_argument(probability, percentile, where="monte_carlo")
    backend = with_threads(resolve(backend, compile, where="monte_carlo"), threads)
    run = _settings(problem, samples=samples, seed=seed, model=model, probability=probability,
                    confidence=confidence, spin_rate=spin_rate, tolerance=tolerance,
                    chunk_size=chunk_size, threads=backend.threads, scheduler=scheduler, workers=workers,
                    out_dir=out_dir, resume=resume, max_chunks=max_chunks,
                    sensitivity_rows=sensitivity_rows, screen=screen, rejected=rejected)
    n = run.samples
    linear = min(max(CONTROL_VARIATE_FACTOR * n, CONTROL_VARIATE_MIN), CONTROL_VARIATE_MAX)
    screened = run.model == "sixdof" and run.screen == "on"
    estimate(progress, run_size(problem, run, scheduler, samples is None, chunk_size is None, sensitivity,
                                linear if run.model == "sixdof" and control_variate and not screened else 0),
             f"{n} samples on the {run.model} model" + (", screened" if screened else ""))
    evaluator = ChunkEvaluator(problem, run.seed, run.model, run.nominal_spin, backend=backend)
    store = _open_store(problem, run, out_dir, resume) if out_dir is not None else None
    with Scheduler(scheduler, run.workers) as sched:  # one cluster for every phase, closed at the end
        if screened:
            return _screened(problem, run, evaluator, store, sched, sensitivity, progress, t_start)
        return _every_sample(problem, run, evaluator, store, sched, sensitivity, control_variate, progress,
                             t_start)


def _every_sample(problem: Problem, run, evaluator: ChunkEvaluator, store, sched: Scheduler,
                  sensitivity: bool, control_variate: bool, progress, t_start: float) -> MonteCarloResult:
    """A run of the model on every sample, chunk by chunk (resumable with a store)."""
    n, scheduler = run.samples, sched.address
    chunks = [(a, min(a + run.chunk_size, n)) for a in range(0, n, run.chunk_size)]
    collected = _Collector(n, store, progress)
    try:  # Ctrl-C: what is finished is kept (on disk with out_dir); say so and how to go on
        damaged = []
        for c in sorted(set(store.done()) & set(chunks)) if store is not None else ():
            try:  # a damaged chunk is reported once and computed again
                collected.place(_read_chunk(store, evaluator, c))
            except DamagedChunk as exc:
                damaged.append(f"{exc.path.name} in {exc.path.parent} is damaged ({exc.what}): its "
                               f"samples {c[0]} to {c[1] - 1} are computed again")
        done = set(collected.messages)
        todo = [c for c in chunks if c not in done]
        if run.max_chunks is not None:
            todo = todo[:run.max_chunks]
        setup_seconds = time.perf_counter() - t_start

        cluster = evaluate_chunks(evaluator, todo, collected.record, sched)
        evaluated = sum(b - a for a, b in todo if (a, b) in collected.messages)
        lost = sum(b - a for a, b in cluster.lost)

        present = [c for c in chunks if c in collected.messages]
        complete = len(present) == len(chunks)
        columns = collected.columns
        if columns and not complete:  # an interrupted run: the samples so far, in order
            rows = np.concatenate([np.arange(a, b) for a, b in present])
            columns = {k: v[rows] for k, v in columns.items()}
        warnings: list[str] = list(problem.warnings) + damaged
        for c in present:
            warnings += [m for m in collected.messages[c] if m not in warnings]
        stats = (analysis.sigma_statistics(columns["sigma"], columns["status"], run.probability,
                                           run.confidence, run.tolerance, run.rejected) if columns else None)
        reasons = {}
        if columns:
            codes, counts = np.unique(columns["reason"], return_counts=True)
            reasons = {REASONS[int(c)]: int(k) for c, k in zip(codes, counts) if c != REASON_OK}
        warnings += run_warnings(problem, run, columns, stats)

        sens = surrogate = None
        if complete and columns:
            if sensitivity:
                sens = _sensitivity(problem, run, evaluator, warnings, phased(progress, "sensitivity"), sched)
            if run.model == "sixdof" and control_variate:
                big = min(max(CONTROL_VARIATE_FACTOR * n, CONTROL_VARIATE_MIN), CONTROL_VARIATE_MAX)
                lin_sigma, lin_status = _linear_extension(evaluator, columns, n, big)
                surrogate = analysis.surrogate_check(columns, lin_sigma, lin_status, run.probability)

        status, message = verdict(cluster.lost, lost, n, len(present), len(chunks), columns, stats,
                                   reasons, store)
        orbit = _orbit_statistics(problem, run, columns, warnings)
        info = MonteCarloInfo(
            seconds=time.perf_counter() - t_start, setup_seconds=setup_seconds,
            evaluation_seconds=cluster.seconds,
            samples_per_second=evaluated / cluster.seconds if cluster.seconds > 0 and evaluated else 0.0,
            samples_evaluated=evaluated, chunks=len(chunks), chunks_resumed=len(done),
            chunks_lost=len(cluster.lost), chunks_damaged=len(damaged), chunk_size=run.chunk_size,
            scheduler="threads" if scheduler is None else scheduler, workers=cluster.workers,
            workers_most=cluster.workers_most, workers_lost=cluster.workers_lost,
            threads=run.threads if scheduler is None else 1,
            compiled=evaluator.sixdof.compiled if evaluator.sixdof is not None else None,
            native=evaluator.sixdof.native if evaluator.sixdof is not None else None,
            method=evaluator.sixdof.method if evaluator.sixdof is not None else None,
            sampling_scheme=SCHEME, out_dir=None if store is None else str(store.directory),
            sensitivity_runs=sens.runs if sens is not None else 0,
            sixdof_samples=evaluated_sixdof(columns) if run.model == "sixdof" else 0,
            screen_fallback=run.screen_note)
        return MonteCarloResult(status=status, message=message, model=run.model, samples=n, seed=run.seed,
                                spin_rate=run.nominal_spin, probability=run.probability,
                                confidence=run.confidence, columns=columns, statistics=stats,
                                sensitivity=sens, surrogate=surrogate, reasons=reasons,
                                warnings=warnings, info=info, problem=problem, lost=lost, orbit=orbit)
    except KeyboardInterrupt:
        raise Interrupted(_kept(collected, n, store)) from None


def _screened(problem: Problem, run, evaluator: ChunkEvaluator, store, sched: Scheduler, sensitivity: bool,
              progress, t_start: float) -> MonteCarloResult:
    """A screened 6-DOF run (``tail``, ``screen``): the surrogate on every sample, the 6-DOF where
    the statistics can depend on it; the result as ``monte_carlo``'s."""
    n, scheduler = run.samples, sched.address
    out = TailRun({})
    try:
        run_tail(evaluator, run, store, sched, adapt(progress), out)
    except KeyboardInterrupt:
        kept = (f"the 6-DOF phase kept {out.sixdof_evaluated} samples in {store.directory}: continue with "
                f"--resume --out {store.directory} (resume=True in Python)" if store is not None else
                f"{out.sixdof_evaluated} 6-DOF samples were finished, but nothing is kept without --out "
                "(out_dir): run again, with --out DIR to make the run resumable")
        raise Interrupted(kept) from None
    setup_seconds = time.perf_counter() - t_start - out.linear_seconds - out.sixdof_seconds
    columns, state = out.columns, out.state
    warnings: list[str] = list(problem.warnings) + out.damaged
    warnings += [m for m in out.messages if m not in warnings]
    stats = None
    if out.complete:
        stats = state.statistics(analysis.sigma_statistics(columns["sigma"], columns["status"], run.probability,
                                                          run.confidence, run.tolerance, run.rejected),
                                 columns["status"])
    reasons = {}
    codes, counts = np.unique(columns["reason"], return_counts=True)
    reasons = {REASONS[int(c)]: int(k) for c, k in zip(codes, counts) if c != 0}
    if out.complete:
        warnings += run_warnings(problem, run, columns, stats)
    if state.violations:
        warnings.append(f"the screen's audit found {state.violations} samples outside the margin its rule "
                        f"gave; the margins were restored to {SAFETY_FACTOR:g} times the largest error seen")
    if state.fallback:
        warnings.append(f"the screen ran the 6-DOF on every sample: {state.fallback}")
    sens = surrogate = None
    if out.complete and sensitivity:
        sens = _sensitivity(problem, run, evaluator, warnings, phased(progress, "sensitivity"), sched)
    if out.complete:
        audit = state.source == 1
        surrogate = analysis.surrogate_check({k: v[audit] for k, v in columns.items()}, columns["linear_sigma"],
                                             columns["status"], run.probability)
    status, message = screened_verdict(out, n, columns, stats, reasons, store)
    seconds = out.linear_seconds + out.sixdof_seconds
    info = MonteCarloInfo(
        seconds=time.perf_counter() - t_start, setup_seconds=max(setup_seconds, 0.0), evaluation_seconds=seconds,
        samples_per_second=n / seconds if seconds > 0 else 0.0, samples_evaluated=n, chunks=out.batches,
        chunks_resumed=out.batches_resumed, chunks_lost=len(out.lost), chunks_damaged=len(out.damaged),
        chunk_size=run.chunk_size, scheduler="threads" if scheduler is None else scheduler,
        workers=out.workers, workers_most=out.workers_most, workers_lost=out.workers_lost,
        threads=run.threads if scheduler is None else 1, compiled=evaluator.sixdof.compiled,
        native=evaluator.sixdof.native, method=evaluator.sixdof.method, sampling_scheme=SCHEME,
        out_dir=None if store is None else str(store.directory),
        sensitivity_runs=sens.runs if sens is not None else 0, **state.summary())
    return MonteCarloResult(status=status, message=message, model=run.model, samples=n, seed=run.seed, spin_rate=run.nominal_spin,
                            probability=run.probability, confidence=run.confidence, columns=columns,
                            statistics=stats, sensitivity=sens, surrogate=surrogate, reasons=reasons,
                            warnings=warnings, info=info, problem=problem, lost=out.lost_samples)


def _orbit_statistics(problem: Problem, run, columns: dict, warnings: list):
    """The orbit statistics of a trajectory run (``montecarlo.orbit``), None without a
    trajectory; a failed sample's unknown orbit is said in ``warnings``."""
    if problem.trajectory is None or not columns:
        return None
    from ..models.injection import undisturbed_state
    from ..models.orbit import orbital_elements
    from .orbit import orbit_statistics

    ref = undisturbed_state(problem)  # the nominal vehicle's undisturbed burn from the ignition
    undisturbed = orbital_elements(ref[:3], ref[3:6], problem.trajectory.body)
    spec = problem.monte_carlo
    tolerance = None if spec is None else getattr(spec, "orbit_tolerance", None)
    failed = int(np.count_nonzero(columns["status"] == FAILED))
    if failed:
        warnings.append(f"orbit: {failed} failed samples have no orbit: the percentile bounds count them "
                        "beyond every sample at both ends, and an orbit tolerance as missed")
    return orbit_statistics(columns, run.probability, run.confidence, undisturbed, tolerance, run.rejected)


def _read_chunk(store, evaluator: ChunkEvaluator, c: tuple[int, int]):
    """Chunk ``c`` from disk, checked by the store and against this run's own draws of its inputs
    (a garbled input column would otherwise pass as another sample)."""
    chunk = store.read(*c)
    fresh = input_columns(evaluator.sampler.draw(*c), evaluator.nominal_spin)
    bad = [k for k, v in fresh.items() if not np.array_equal(chunk.columns[k], v, equal_nan=True)]
    if bad:
        raise DamagedChunk(store.chunk_path(*c), f"its inputs ({', '.join(bad[:3])}) are not the "
                                                 "samples this run draws")
    return chunk


def _kept(collected: "_Collector", n: int, store) -> str:
    """What an interrupted run keeps and how to continue it (``errors.Interrupted.kept``)."""
    if store is not None:
        return (f"{collected.done} of {n} samples are kept in {store.directory}: continue the run "
                f"with --resume --out {store.directory} (resume=True in Python)")
    return (f"{collected.done} of {n} samples were finished, but nothing is kept without --out "
            "(out_dir): run again, with --out DIR to make the run resumable")


@dataclass(frozen=True)
class _Settings:
    """A run's checked settings: the arguments over the file's ``monte_carlo`` section."""

    samples: int
    seed: int
    model: str
    chunk_size: int
    threads: int
    probability: float  # fraction
    confidence: float  # fraction
    max_chunks: int | None
    sensitivity_rows: int
    tolerance: float | None  # [rad]
    nominal_spin: float  # [rad/s]
    workers: int | None
    screen: str = "off"  # the screened 6-DOF tail (model sixdof): on or off
    rejected: str = "exclude"  # how rejected samples enter the tail statistics
    screen_note: str | None = None  # why the screen is off when it was asked (a trajectory run)


def _settings(problem: Problem, *, samples, seed, model, probability, confidence, spin_rate,
              tolerance, chunk_size, threads, scheduler, workers, out_dir, resume, max_chunks,
              sensitivity_rows, screen=None, rejected=None) -> _Settings:
    """Every argument checked (a SpinoptError naming it) before anything runs."""
    if problem.dispersions is None:
        raise SpinoptError("the problem has no dispersions section: a Monte Carlo draws its inputs "
                           "from it; add one (problems/README.md)", path=problem.path or "problem",
                           argument="dispersions")
    spec = problem.monte_carlo or MonteCarloSpec()
    model = check_choice(spec.model if model is None else model, MONTE_CARLO_MODELS, "model")
    cs = chunk_size if chunk_size is not None else spec.chunk_size
    if resume and out_dir is None:
        raise SpinoptError("resume continues a run written with out_dir; give out_dir", argument="resume")
    if tolerance is None and problem.design is not None:
        tolerance = problem.design.pointing_tolerance
    elif tolerance is not None:
        tolerance = si_value(tolerance, "angle", "tolerance")
    if scheduler is not None:
        from .distributed import check_scheduler

        check_scheduler(scheduler)
    screen = check_choice(spec.screen if screen is None else screen, SCREEN_CHOICES, "screen")
    screen_note = None
    if problem.trajectory is not None:
        _check_trajectory_model(problem, model)
        if screen == "on" and model == "sixdof":
            screen_note = TRAJECTORY_SCREEN_NOTE
        screen = "off"
    return _Settings(
        samples=check_whole_number(spec.samples if samples is None else samples, "samples", 1),
        seed=check_whole_number(spec.seed if seed is None else seed, "seed", 0),
        model=model,
        chunk_size=check_whole_number(DEFAULT_CHUNK_SIZE[model] if cs is None else cs, "chunk_size", 1),
        threads=check_whole_number(threads, "threads", 1),
        probability=check_fraction(spec.probability if probability is None else probability, "probability"),
        confidence=check_fraction(spec.confidence if confidence is None else confidence, "confidence"),
        max_chunks=None if max_chunks is None else check_whole_number(max_chunks, "max_chunks", 0),
        sensitivity_rows=check_whole_number(sensitivity_rows, "sensitivity_rows", 2),
        tolerance=tolerance,
        nominal_spin=problem.spin_rate if spin_rate is None else check_spin_rate(spin_rate),
        workers=None if workers is None else check_whole_number(workers, "workers", 1),
        screen=screen if model == "sixdof" else "off", screen_note=screen_note,
        rejected=check_choice(spec.rejected if rejected is None else rejected, REJECTED_POLICIES, "rejected"))


TRAJECTORY_SCREEN_NOTE = ("a trajectory run: the 6-DOF flies every sample in its orbit (the screened tail "
                          "is about sigma's order statistics, and the orbit statistics need every "
                          "sample's orbit)")


def _check_trajectory_model(problem: Problem, model: str) -> None:
    """The surrogates (linear, r110) are refused on a problem with a trajectory: their gain tables
    give each sample's burnout velocity direction only, and the orbit needs the position deviation
    too (the integral of the velocity deviation over the burn, ``models.injection.from_surrogate``),
    which only a recorded run of the surrogate has."""
    if model == "sixdof":
        return
    from ..errors import ProblemError

    raise ProblemError(f"model {model} cannot give the orbit of a Monte Carlo sample: its gain table has "
                       "each sample's burnout velocity direction, not the position deviation the orbit "
                       "also depends on (docs/injection.md); use model sixdof (--model sixdof), which "
                       "flies every sample in its orbit, or remove the trajectory section for sigma "
                       "alone in flat space", path=problem.path, key="monte_carlo.model")


def _open_store(problem: Problem, run: _Settings, out_dir, resume: bool):
    """The run's Parquet directory, with the manifest a resume must match."""
    from .store import FORMAT, RunStore, column_units, problem_hash, versions

    manifest = {"format": FORMAT, "problem": problem.name, "problem_source": problem.source,
                "problem_hash": problem_hash(problem), "seed": run.seed, "model": run.model,
                "nominal_spin_rate": run.nominal_spin, "samples": run.samples,
                "chunk_size": run.chunk_size, "sampling_scheme": SCHEME, "screen": run.screen,
                "versions": versions(),
                "columns": column_units(orbit=problem.trajectory is not None), "reasons": {str(k): v for k, v in REASONS.items()}}
    return RunStore.open(out_dir, manifest, resume=resume)


class _Collector:
    """The run's columns, each chunk copied in as it arrives (in any order), and its messages."""

    def __init__(self, n: int, store, progress):
        self.n, self.store, self.progress = n, store, progress
        self.columns: dict[str, np.ndarray] = {}
        self.messages: dict[tuple[int, int], list[str]] = {}
        self.done = 0

    def place(self, chunk: Chunk) -> None:
        if not self.columns:
            for k, v in chunk.columns.items():
                fill = np.nan if np.issubdtype(v.dtype, np.floating) else 0
                self.columns[k] = np.full(self.n, fill, dtype=v.dtype)
        for k, v in chunk.columns.items():
            self.columns[k][chunk.start:chunk.stop] = v
        self.messages[(chunk.start, chunk.stop)] = chunk.messages
        self.done += chunk.stop - chunk.start
        if self.progress:
            self.progress(self.done, self.n)

    def record(self, chunk: Chunk) -> None:
        if self.store is not None:
            self.store.write(chunk)
        self.place(chunk)


def _sensitivity(problem: Problem, run: _Settings, evaluator: ChunkEvaluator, warnings: list,
                 progress=None, scheduler=None):
    """Which input drives sigma: the exact linear shares where they apply, else Sobol' indices on
    the run's scheduler; their warnings are appended to ``warnings``."""
    exact, why = analysis.exact_shares_apply(problem)
    if run.model != "sixdof" and exact:  # either surrogate is linear in the disturbances
        sens = analysis.linear_shares(problem, evaluator.surrogate, run.nominal_spin)
    else:
        sens = analysis.sobol(problem, evaluator, run.sensitivity_rows, run.seed, progress=progress,
                              scheduler=scheduler, confidence=run.confidence)
        if sens is None:
            warnings.append("sensitivity: only one input is dispersed, so it drives all of sigma")
        elif run.model != "sixdof":
            sens = _with_warning(sens, f"Sobol' indices, not the exact linear shares: {why}")
    if sens is not None:
        warnings += [f"sensitivity: {w}" for w in sens.warnings]
    return sens


def _with_warning(sens, text):
    from dataclasses import replace

    return replace(sens, warnings=tuple(sens.warnings) + (text,))


def _linear_extension(evaluator: ChunkEvaluator, columns: dict, n: int, total: int):
    """The linear sigma and status over samples [0, total): the run's own for [0, n), more drawn
    for the rest (the same draws a longer run would make)."""
    lin = ChunkEvaluator.__new__(ChunkEvaluator)
    lin.__dict__.update(evaluator.__dict__)
    lin.model, lin.sixdof = "linear", None
    sig, status = [columns["linear_sigma"]], [columns["status"]]
    step = 200_000
    for a in range(n, total, step):
        c = lin(a, min(a + step, total))
        sig.append(c.columns["sigma"])
        status.append(c.columns["status"])
    return np.concatenate(sig), np.concatenate(status)


def evaluated_sixdof(columns: dict) -> int:
    """Samples the 6-DOF ran (its step counts are recorded)."""
    return int(np.count_nonzero(columns["steps"] > 0)) if columns else 0


__all__ = ["monte_carlo", "plan"]
