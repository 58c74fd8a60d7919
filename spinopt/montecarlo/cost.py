"""What a Monte Carlo run will cost, known before it starts: the memory it keeps, its time, and the
bounds past which it is refused at once.

The rule. A run keeps every sample's inputs and results in memory until the end (the exact order
statistics sort all of sigma, and the result returns every column), and evaluates one chunk at a
time. It is refused when what it would keep, ``samples x BYTES_PER_SAMPLE`` plus one chunk's work
memory (``chunk_size x CHUNK_BYTES_PER_SAMPLE``), the Saltelli design and the local Dask workers,
exceeds ``memory_bound()`` (half this machine's memory), with the numbers and the fix. A run within
the bound is never refused for its length: it prints its estimated time (``seconds``) and shows
progress, and with ``out_dir`` can be stopped and resumed. So 1e7 linear samples (2.6 GB) run on a
machine with 8 GB or more; 1e8 samples (26 GB) are refused on this one (23 GB) until a run streams
its samples to ``--out`` instead of keeping them.

A screened 6-DOF run (``montecarlo.screen``, the default) costs the linear surrogate on every
sample (in threads) plus the 6-DOF on its audit and on ``SCREENED_SHARE`` of the samples, and keeps
``SCREEN_BYTES_PER_SAMPLE`` more a sample (the screen's arrays): 1e7 samples keep about 3.6 GB and
are estimated at about a minute here, where the 6-DOF on every one would take 10 min.

Counts that cost only overhead are bounded outright: ``MAX_THREADS``, ``MAX_WORKERS``.
"""

from __future__ import annotations

import os

from ..backend import usable_cpus
from ..errors import SpinoptError
from ..text import format_bytes, format_count, format_duration

# Memory a sample keeps until the run ends: its 27 columns are 195 bytes; measured peak 230 bytes a
# sample (1e7 linear samples: 2.3 GB resident, the statistics' sort included).
BYTES_PER_SAMPLE = 260
# Work memory of a chunk while it is evaluated, a sample (measured: a 20,000-sample 6-DOF chunk
# raised the peak by 250 MB, a 1,000,000-sample linear chunk by 240 MB over its 100,000 default)
CHUNK_BYTES_PER_SAMPLE = {"sixdof": 13_000, "linear": 400, "r110": 400}
SALTELLI_BYTES_PER_RUN = 200  # the design's uniforms (16 columns) and sigma
# A screened run's arrays beside the columns, a sample: the surrogate's sigma, status and tier
# copies, the 6-DOF's sigma and flags, the spin factors, the sources, and the screen's interval and
# partition work arrays (about 100 bytes)
SCREEN_BYTES_PER_SAMPLE = 100
# Share of a screened run's samples the 6-DOF runs beyond its audit, for the estimate: measured on
# scout_monte_carlo.yaml (a tolerance at the 84th percentile, margins of 3 and 7 %) 7 % at 1e5
# samples; a tolerance in the tail or none runs about 1 %
SCREENED_SHARE = 0.07
WORKER_BYTES = 300e6  # a local Dask worker process with spinopt and CasADi loaded
MEMORY_FRACTION = 0.5  # of the machine's memory a run may keep
FALLBACK_MEMORY = 8e9  # [bytes] assumed where the machine's memory cannot be read
# Wall time a sample costs, for the estimate: the batched 6-DOF runs about 17,000 samples a second
# on two threads (README, Monte Carlo), the linear surrogate about 350,000 (1e7 in 29 s with
# statistics) on one
SECONDS_PER_SAMPLE = {"sixdof": 2.0 / 17_000, "linear": 3e-6, "r110": 3e-6}  # [s] on one thread
# R-110 refitted on each sample's vehicle where the vehicle is dispersed (models.surrogate,
# GainTable.refit): its fits, 1 ms each profiled on scout_monte_carlo.yaml, 7 ms a sample with the
# machine loaded four times over its cores
REFIT_SECONDS_PER_SAMPLE = 1.5e-3  # [s] on one thread
# CasADi starts this many threads for each mapped call; past the cores they only add overhead
MAX_THREADS = 1024
# Local Dask worker processes: each loads spinopt and CasADi (about WORKER_BYTES) and past the
# cores they only take turns
MAX_WORKERS = 1024


def memory_bound() -> float:
    """The most memory [bytes] a run may keep: ``MEMORY_FRACTION`` of the machine's."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        total = 0
    return MEMORY_FRACTION * (total if total > 0 else FALLBACK_MEMORY)


def seconds(model: str, samples: int, threads: int, sensitivity_runs: int = 0,
            linear_samples: int = 0, screened: bool = False, refit: bool = False) -> float:
    """Estimated wall time [s] of a run in this process (the 6-DOF's burns spread over the
    threads, up to the CPUs this process may use, ``backend.usable_cpus``; the linear surrogate in
    one, or in ``threads`` for a screened run's surrogate pass). ``screened``: the 6-DOF on its
    audit and ``SCREENED_SHARE`` of the samples; ``refit``: R-110 refitted on every sample
    (``REFIT_SECONDS_PER_SAMPLE``)."""
    cores = max(1, min(threads, usable_cpus()))
    per = REFIT_SECONDS_PER_SAMPLE if refit else SECONDS_PER_SAMPLE[model] / (cores if model == "sixdof" else 1)
    if model == "sixdof" and screened:
        from .screen import AUDIT_FRACTION, AUDIT_MIN

        sixdof = min(samples, max(AUDIT_MIN, AUDIT_FRACTION * samples) + SCREENED_SHARE * samples)
        return ((sixdof + sensitivity_runs) * per + samples * SECONDS_PER_SAMPLE["linear"] / cores
                + linear_samples * SECONDS_PER_SAMPLE["linear"])
    return (samples + sensitivity_runs) * per + linear_samples * SECONDS_PER_SAMPLE["linear"]


def check_run_size(*, model: str, samples: int, chunk_size: int, threads: int, workers: int | None,
                   local_cluster: bool, sensitivity_runs: int, linear_samples: int,
                   names: dict[str, tuple[str | None, str]], screened: bool = False,
                   refit: bool = False) -> float:
    """Refuse a run past the bounds (module docstring), at once and with the numbers; else its
    estimated wall time [s]. ``names`` maps ``samples``, ``chunk_size``, ``threads`` and
    ``workers`` to (file or None, the key or argument that gave it), for the message."""
    def fail(what: str, message: str):
        path, key = names[what]
        raise SpinoptError(message, path=path, argument=key)

    if threads > MAX_THREADS:
        fail("threads", f"{format_count(threads)} threads are more than the {MAX_THREADS} a run may "
             f"start (this process may use {usable_cpus()} CPUs; threads past them only add overhead): "
             f"give at most {usable_cpus()}")
    if workers is not None and workers > MAX_WORKERS:
        fail("workers", f"{format_count(workers)} worker processes are more than the {MAX_WORKERS} a "
             f"local cluster may start (each loads spinopt, about {format_bytes(WORKER_BYTES)}; this "
             f"process may use {usable_cpus()} CPUs): give at most {usable_cpus()}")
    bound = memory_bound()
    if local_cluster and (workers or 2) * WORKER_BYTES > bound / 2:
        fail("workers", f"{format_count(workers)} worker processes would take about "
             f"{format_bytes(workers * WORKER_BYTES)} ({format_bytes(WORKER_BYTES)} each, spinopt and "
             f"CasADi loaded), more than half the {format_bytes(bound)} a run may keep: give at most "
             f"{max(1, int(bound / 2 // WORKER_BYTES))}")
    chunk = min(chunk_size, samples)
    per_sample = BYTES_PER_SAMPLE + (SCREEN_BYTES_PER_SAMPLE if screened else 0)
    kept = samples * per_sample
    chunk_bytes = chunk * CHUNK_BYTES_PER_SAMPLE[model]
    if screened:  # the surrogate pass's chunks, one a thread
        from .tail import LINEAR_CHUNK

        chunk_bytes += min(LINEAR_CHUNK, samples) * CHUNK_BYTES_PER_SAMPLE["linear"] * max(1, threads)
    work = (chunk_bytes + sensitivity_runs * SALTELLI_BYTES_PER_RUN +
            ((workers or 2) if local_cluster else 0) * WORKER_BYTES)
    time = seconds(model, samples, threads, sensitivity_runs, linear_samples, screened, refit)
    if kept + work > bound:
        fits = max(1, int((bound - work) // per_sample))
        saltelli = sensitivity_runs * SALTELLI_BYTES_PER_RUN
        if saltelli > bound / 2 and "sensitivity_rows" in names:
            fail("sensitivity_rows", f"a Saltelli design of {format_count(sensitivity_runs)} runs needs "
                 f"about {format_bytes(saltelli)} and would take about "
                 f"{format_duration(seconds(model, 0, threads, sensitivity_runs))}, more than the "
                 f"{format_bytes(bound)} a run may keep: give fewer rows (the default, 1024, ranks "
                 "the inputs; 4 times as many halve the indices' noise)")
        if chunk_bytes > bound / 2:  # the chunk, not the samples, is what does not fit
            fail("chunk_size", f"a chunk of {format_count(chunk)} {model} samples needs about "
                 f"{format_bytes(chunk_bytes)} of work memory, and the run "
                 f"{format_bytes(kept + work)} in all, more than the {format_bytes(bound)} a run may "
                 "keep (half this machine's memory): give a smaller chunk size (the default is "
                 "sized for it)")
        fail("samples", f"{format_count(samples)} samples would keep about {format_bytes(kept + work)} "
             f"in memory ({per_sample} bytes a sample: its inputs, sigma and status, kept for "
             f"the exact order statistics), more than the {format_bytes(bound)} a run may keep (half "
             f"this machine's memory), and take about {format_duration(time)} on the {model} model"
             f"{' (screened)' if screened else ''}: "
             f"give at most {format_count(fits)} samples (the sign-off bound needs far fewer: see "
             "spinopt montecarlo --plan)")
    return time


def run_size(problem, run, scheduler, samples_from_file: bool, chunk_from_file: bool,
             sensitivity: bool, linear_samples: int) -> float:
    """``check_run_size`` for a Monte Carlo's checked settings (``run._Settings``), each count
    named as the caller gave it (the problem file's ``monte_carlo.<key>`` when it came from there);
    the estimated wall time [s]."""
    path = problem.path or "problem"
    from_file = {"samples": samples_from_file, "chunk_size": chunk_from_file}

    def name(key: str) -> tuple[str | None, str]:
        if from_file.get(key) and problem.monte_carlo is not None and (
                getattr(problem.monte_carlo, key, None) is not None):
            return path, f"monte_carlo.{key}"
        return None, key

    groups = len(problem.dispersions.names) if problem.dispersions is not None else 0
    runs = run.sensitivity_rows * (groups + 2) if sensitivity else 0
    return check_run_size(model=run.model, samples=run.samples, chunk_size=run.chunk_size,
                          threads=run.threads, workers=run.workers,
                          local_cluster=scheduler == "local", sensitivity_runs=runs,
                          linear_samples=linear_samples, screened=run.model == "sixdof" and run.screen == "on",
                          refit=run.model == "r110" and bool(problem.dispersions.vehicle_names),
                          names={k: name(k) for k in ("samples", "chunk_size", "threads", "workers",
                                                      "sensitivity_rows")})
