"""A screened 6-DOF run (``montecarlo.screen`` is the rule): its two phases on the run's scheduler.

1. The surrogate on every sample, in this process (about a microsecond a sample, in chunks of
   ``LINEAR_CHUNK`` side by side in threads): each sample's inputs, status and linear sigma.
2. Rounds of the 6-DOF on the samples the screen asks for (the audit and the samples outside the
   surrogate's validity first, then the bands), as chunks of given rows (``tasks.RowsEvaluator``)
   through ``tasks.evaluate_chunks``: threads here, or Dask, with its retries; a batch the cluster
   loses stops the run (status partial: nothing lost is recorded, a resume computes it).

With ``out_dir`` each 6-DOF batch is written as it finishes (``RunStore.write_rows``); a resume
draws and screens the samples again (phase 1 is deterministic and cheap) and takes every 6-DOF
sample it asks for from disk where it is there, so it runs the same rounds and reaches the same
answer bit for bit. Phase 1 is never written: it costs less to recompute than to read.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field

import numpy as np

from ..vehicle import DISTURBANCE_NAMES, SCALE_NAMES
from .engine import Chunk, ChunkEvaluator, input_columns
from .sampling import Inputs
from .screen import SOURCES, ScreenState
from .store import DamagedChunk
from .tasks import RowsEvaluator, evaluate_chunks, positions

LINEAR_CHUNK = 100_000  # samples of the surrogate pass at once (about 40 MB of work arrays)


class Stop(Exception):
    """The 6-DOF phase cannot go on in this call: work lost, or ``max_chunks`` reached."""


@dataclass
class TailRun:
    """What a screened run's two phases gave: every sample's ``columns``, the ``state`` of the
    screen, the chunks' messages, and how the 6-DOF phase went."""

    columns: dict
    state: ScreenState | None = None
    messages: list = field(default_factory=list)
    lost: dict = field(default_factory=dict)  # {(start, stop) of a batch: why}
    lost_samples: int = 0
    stopped: bool = False  # max_chunks reached before the screen settled
    batches: int = 0  # 6-DOF batches evaluated in this call
    batches_resumed: int = 0  # files of 6-DOF samples read back
    damaged: list = field(default_factory=list)
    sixdof_evaluated: int = 0  # 6-DOF samples run in this call
    linear_seconds: float = 0.0
    sixdof_seconds: float = 0.0
    workers: int = 1
    workers_most: int = 1
    workers_lost: int = 0

    @property
    def complete(self) -> bool:
        return not self.lost and not self.stopped


def _linear_pass(evaluator: ChunkEvaluator, n: int, threads: int, progress) -> tuple[dict, np.ndarray, list]:
    """Phase 1: every sample's columns on the surrogate, and its spin factors (kept to give the
    6-DOF the very inputs a contiguous chunk would)."""
    lin = copy.copy(evaluator)
    lin.model, lin.sixdof = "linear", None
    spin_factor = np.empty(n)
    columns: dict = {}
    messages: list = []
    done = 0

    def one(c):
        inputs = evaluator.sampler.draw(*c)
        return c, inputs.spin_factor, lin.evaluate(inputs, c[0], c[1])

    def place(result):
        nonlocal done
        (a, b), factor, chunk = result
        if not columns:
            for k, v in chunk.columns.items():
                columns[k] = np.empty(n, dtype=v.dtype)
        for k, v in chunk.columns.items():
            columns[k][a:b] = v
        spin_factor[a:b] = factor
        messages.extend(m for m in chunk.messages if m not in messages)
        done += b - a
        if progress:
            progress(done, n)

    chunks = positions(n, LINEAR_CHUNK)
    if threads > 1 and len(chunks) > 1:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(min(threads, len(chunks))) as pool:
            for result in pool.map(one, chunks):
                place(result)
    else:
        for c in chunks:
            place(one(c))
    return columns, spin_factor, messages


def _inputs(columns: dict, spin_factor: np.ndarray, rows: np.ndarray) -> Inputs:
    """The drawn inputs of samples ``rows``, from the run's columns (the very values drawn)."""
    return Inputs(columns["sample"][rows],
                  np.column_stack([columns[n][rows] for n in DISTURBANCE_NAMES]),
                  np.column_stack([columns[f"{n}_azimuth"][rows] for n in DISTURBANCE_NAMES]),
                  spin_factor[rows],
                  np.column_stack([columns[f"{n}_scale"][rows] for n in SCALE_NAMES]))


class _Tail:
    """The 6-DOF phase: rounds of the screen, each sample from disk or evaluated."""

    def __init__(self, out: TailRun, evaluator, run, store, scheduler, spin_factor, progress):
        self.out, self.evaluator, self.run, self.store = out, evaluator, run, store
        self.scheduler, self.spin_factor, self.progress = scheduler, spin_factor, progress
        n = len(spin_factor)
        self.stored = np.zeros(n, bool)
        self.disk: dict[str, np.ndarray] = {}
        self.budget = run.max_chunks

    def read_store(self) -> None:
        """Every file of 6-DOF samples on disk, checked against this run's draws."""
        if self.store is None:
            return
        cols = self.out.columns
        n = len(self.spin_factor)
        for path in self.store.rows_files():
            try:
                chunk = self.store.read_rows(path, n)
                rows = chunk.columns["sample"]
                fresh = input_columns(_inputs(cols, self.spin_factor, rows), self.evaluator.nominal_spin)
                bad = [k for k, v in fresh.items() if not np.array_equal(chunk.columns[k], v, equal_nan=True)]
                if bad:
                    raise DamagedChunk(path, f"its inputs ({', '.join(bad[:3])}) are not the samples this run draws")
            except DamagedChunk as exc:
                self.out.damaged.append(f"{exc.path.name} in {exc.path.parent} is damaged ({exc.what}): its "
                                        "samples are computed again when the screen asks for them")
                continue
            if not self.disk:
                self.disk = {k: np.zeros(n, dtype=v.dtype) for k, v in chunk.columns.items()}
            for k, v in chunk.columns.items():
                self.disk[k][rows] = v
            self.stored[rows] = True
            self.out.messages.extend(m for m in chunk.messages if m not in self.out.messages)
            self.out.batches_resumed += 1

    def place(self, columns: dict, rows: np.ndarray, source: int) -> None:
        cols = self.out.columns
        for k, v in columns.items():
            cols[k][rows] = v
        self.out.state.record(rows, columns["sigma"], columns["status"], source)

    def request(self, rows: np.ndarray, source: int, phase: str) -> None:
        """The 6-DOF's results at samples ``rows``: from disk where there, else evaluated."""
        if not len(rows):
            return
        rows = np.sort(rows)
        have = rows[self.stored[rows]]
        if len(have):
            self.place({k: v[have] for k, v in self.disk.items()}, have, source)
        todo = rows[~self.stored[rows]]
        if not len(todo):
            return
        batches = positions(len(todo), self.run.chunk_size)
        if self.budget is not None:
            if self.budget <= 0:
                self.out.stopped = True
                raise Stop
            if len(batches) > self.budget:
                self.out.stopped = True
            batches = batches[:self.budget]
            self.budget -= len(batches)
        rows_eval = RowsEvaluator(self.evaluator, _inputs(self.out.columns, self.spin_factor, todo))
        done = 0
        total = sum(b - a for a, b in batches)

        def record(chunk: Chunk) -> None:
            nonlocal done
            if self.store is not None:
                self.store.write_rows(chunk)
            index = chunk.columns["sample"]
            self.place(chunk.columns, index, source)
            self.stored[index] = True
            self.out.messages.extend(m for m in chunk.messages if m not in self.out.messages)
            self.out.batches += 1
            self.out.sixdof_evaluated += len(index)
            done += len(index)
            if self.progress:
                self.progress(done, total, phase)

        cluster = evaluate_chunks(rows_eval, batches, record, self.scheduler)
        self.out.sixdof_seconds += cluster.seconds
        self.out.workers = cluster.workers
        self.out.workers_most = max(self.out.workers_most, cluster.workers_most)
        self.out.workers_lost += cluster.workers_lost
        if cluster.lost:
            self.out.lost.update(cluster.lost)
            self.out.lost_samples += sum(b - a for a, b in cluster.lost)
            raise Stop
        if self.out.stopped:
            raise Stop


def run_tail(evaluator: ChunkEvaluator, run, store, scheduler, progress, out: TailRun | None = None) -> TailRun:
    """Both phases of a screened 6-DOF run (module notes); ``run`` the run's checked settings
    (``run._Settings``), ``store`` its ``RunStore`` or None, ``progress(done, total, phase)``.
    ``out`` (optional) is filled as the run goes, so that an interrupted run can say what it kept."""
    n = run.samples
    t0 = time.perf_counter()
    phase = None if progress is None else (lambda d, t: progress(d, t, "surrogate on every sample"))
    columns, spin_factor, messages = _linear_pass(evaluator, n, max(1, run.threads), phase)
    out = out or TailRun(columns)
    out.columns = columns
    out.messages.extend(messages)
    out.linear_seconds = time.perf_counter() - t0
    out.state = ScreenState(columns["sigma"].copy(), columns["validity_tier"], columns["status"].copy(),
                            run.probability, run.confidence, run.tolerance, run.rejected, run.seed)
    tail = _Tail(out, evaluator, run, store, scheduler, spin_factor, progress)
    tail.read_store()
    state = out.state
    try:
        audit, outside = state.first()
        tail.request(audit, SOURCES.index("audit"), "6-DOF audit")
        tail.request(outside, SOURCES.index("validity"), "6-DOF outside the surrogate's validity")
        while True:
            rows = state.next()
            if not len(rows):
                break
            source = "all" if state.fallback else "screen"
            tail.request(rows, SOURCES.index(source), f"6-DOF tail, round {state.rounds}")
    except Stop:
        pass
    columns["sigma_source"] = state.source.copy()
    return out


__all__ = ["LINEAR_CHUNK", "TailRun", "run_tail"]
