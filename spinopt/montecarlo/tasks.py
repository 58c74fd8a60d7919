"""Running chunks of work on the run's scheduler, in this process or on Dask, and the chunks that
are not contiguous samples.

``evaluate_chunks(evaluator, todo, record, scheduler, workers)`` is the one way a Monte Carlo runs
work: every chunk of ``todo`` through ``record``, in this process (CasADi map threads) or on a Dask
cluster (``distributed``), a chunk whose evaluation raises recorded as failed samples
(``engine.evaluate_or_fail``), a chunk the cluster loses returned as lost (never recorded). A chunk
is ``(start, stop)`` of a callable ``evaluator(start, stop) -> engine.Chunk``: a run's contiguous
samples (``engine.ChunkEvaluator``), or rows of given inputs (``RowsEvaluator``: the screened
tail's 6-DOF samples, the Saltelli design of the sensitivity analysis), so every phase of a run
goes through the same scheduler, retries and lost-work accounting.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass

from ..errors import DeferredInterrupt
from .engine import Chunk, ChunkEvaluator, evaluate_or_fail, failed_chunk
from .sampling import Inputs


@dataclass(frozen=True)
class ClusterRun:
    """How the chunks of one call went: the lost ones {(start, stop): why}, the wall time of the
    evaluation [s], and the workers (alive at the end, the most at once, gone by the end)."""

    lost: dict
    seconds: float
    workers: int = 1
    workers_most: int = 1
    workers_lost: int = 0


class Scheduler:
    """Where a run's work goes: ``address`` None (this process, CasADi map threads), ``"local"``
    or ``"tcp://HOST:PORT"`` (Dask, ``distributed.DaskRunner``, started on first use and shared by
    every phase of the run; ``close`` stops what it started)."""

    def __init__(self, address: str | None = None, workers: int | None = None):
        self.address, self.workers = address, workers
        self.runner = None

    def __enter__(self) -> "Scheduler":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self, interrupted: bool = False) -> None:
        """Stop what this scheduler started; ``interrupted`` (Ctrl-C): distributed stays quiet to
        the end (``distributed.DaskRunner.close``)."""
        if self.runner is not None:
            runner, self.runner = self.runner, None
            runner.close(interrupted=interrupted)

    def run(self, evaluator, todo: list, record) -> ClusterRun:
        """Every chunk of ``todo`` through ``record`` (``evaluate_chunks``)."""
        if self.address is None:
            t0 = time.perf_counter()
            with DeferredInterrupt() as interrupt:  # a chunk is written and counted whole, or not at all
                for a, b in todo:
                    interrupt.check()
                    record(evaluate_or_fail(evaluator, a, b))
            return ClusterRun({}, time.perf_counter() - t0)
        with DeferredInterrupt() as interrupt:  # Ctrl-C: stop between distributed's calls, then close
            try:
                if self.runner is None:
                    from .distributed import DaskRunner

                    self.runner = DaskRunner(self.address, self.workers)  # before the clock: throughput only
                runner = self.runner
                t0 = time.perf_counter()
                interrupt.check()
                lost = runner.run(evaluator, todo, record,
                                  lambda a, b, msg: record(failed_chunk(evaluator, a, b, msg)), interrupt)
            except BaseException:
                self.close(interrupted=interrupt.hit)
                raise
        return ClusterRun(lost, time.perf_counter() - t0, runner.workers, runner.workers_most, runner.workers_lost)


def evaluate_chunks(evaluator, todo: list, record, scheduler) -> ClusterRun:
    """Every chunk of ``todo`` through ``record`` on ``scheduler`` (a ``Scheduler``, or None for
    this process), module notes. Ctrl-C stops between chunks (a chunk is recorded whole or not at
    all) and raises KeyboardInterrupt."""
    return (scheduler or Scheduler()).run(evaluator, todo, record)


class RowsEvaluator:
    """Chunks of given inputs: ``(start, stop)`` are positions in ``inputs`` (any samples, in any
    order), evaluated by ``base`` (a ``ChunkEvaluator``: the same model, surrogate and screen as
    the run's own chunks, so each sample's result is the one a contiguous chunk gives it, bit for
    bit). The chunk's ``sample`` column holds the samples' own indices. Picklable, like ``base``.
    """

    def __init__(self, base: ChunkEvaluator, inputs: Inputs):
        self.base, self.inputs = base, inputs
        self.nominal_spin = base.nominal_spin
        self.sampler = self  # failed_chunk draws a chunk's inputs through ``sampler.draw``

    @property
    def threads(self) -> int:
        return self.base.threads

    @property
    def orbit(self) -> bool:
        """Whether the base flies the burns in their orbit (its chunks carry the orbit columns)."""
        return getattr(self.base, "orbit", False)

    @threads.setter
    def threads(self, value: int) -> None:
        # the Dask runner sets the threads of its copy (one a worker): on a copy of the base, so
        # this process's evaluator keeps its own
        base = copy.copy(self.base)
        base.threads = int(value)
        self.base = base

    def draw(self, start: int, stop: int) -> Inputs:
        return self.inputs.take(slice(int(start), int(stop)))

    def __call__(self, start: int, stop: int) -> Chunk:
        t0 = time.perf_counter()
        return self.base.evaluate(self.draw(start, stop), start, stop, t0)


def positions(count: int, size: int) -> list[tuple[int, int]]:
    """``(start, stop)`` chunks of ``size`` over ``count`` positions."""
    return [(a, min(a + size, count)) for a in range(0, count, size)]


__all__ = ["ClusterRun", "RowsEvaluator", "Scheduler", "evaluate_chunks", "positions"]
