"""Chunks on a Dask cluster (``pip install "spinopt[dask]"``), and what happens when it fails.

``scheduler="local"`` starts a ``dask.distributed.LocalCluster`` of worker processes on this
machine; ``"tcp://HOST:PORT"`` connects to a running scheduler. The chunk evaluator
(``engine.ChunkEvaluator``: the problem, the sampler, the linear surrogate's gain table and the
6-DOF's vehicle and options, about 14 kB pickled) enters the cluster once, as a task whose input is
its pickle, so the scheduler can compute it again when every worker holding it dies (scattered
data cannot be: that is how a run with every worker killed once lost 90 % of its samples). Each
worker builds the 6-DOF on its first chunk, its compiled library from spinopt's content-hash cache
(``native.load_or_compile``; a cache directory the workers share, ``SPINOPT_CACHE``, saves each a
compile) and evaluates whole chunks, which stream back as they finish. A worker evaluates a chunk
exactly as the local process would (``engine.evaluate_or_fail``), so the samples are the same bit
for bit.

Faults. A model failure is the chunk's own: it comes back as a chunk of failed samples with its
real reason. An exception raised by a chunk's future is therefore the cluster's, told apart by its
type (``lost_work_types``: a cancelled future, a ``KilledWorker``, a closed comm, a timeout, the
scheduler gone): that chunk is lost work, never a failure of its samples. Lost work is submitted
again on the workers left (``MAX_RESUBMITS``); when it cannot be (the scheduler is gone, no worker
is alive for ``REPLACEMENT_WAIT``, the retries are spent, or the scheduler already reran it until it
gave up with ``KilledWorker``), ``run`` returns it as lost, and the run is partial: nothing lost is
recorded or stored, so a resume computes exactly those chunks.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import copy
import logging
import pickle
import signal
import threading
import time
from typing import Callable, Iterable

from ..backend import usable_cpus
from ..errors import DeferredInterrupt, SpinoptError
from .engine import Chunk, ChunkEvaluator, evaluate_or_fail

# A scheduler answers a connection in milliseconds; this leaves room for a loaded machine or a slow
# network, and says "nothing listening" in 5 s rather than after distributed's default 30 s.
CONNECT_TIMEOUT = 5.0  # [s]
# A scheduler with no worker: workers that are running register within a second of connecting;
# waiting this long for a first one covers a cluster still starting, and then the run stops and
# says so (distributed itself would wait 30 s and raise "No valid workers found").
WORKER_WAIT = 5.0  # [s]
# Mid-run, every worker gone: a nanny restarts a killed worker in 1 to 2 s, and a LocalCluster
# worker took up to 7 s to come back on a loaded 2-core machine (measured); a cluster with no
# worker for this long is not coming back by itself, so the chunks still outstanding are lost.
REPLACEMENT_WAIT = 30.0  # [s]
# How many times a chunk whose future was lost is submitted again. The scheduler already reruns a
# task whose worker died (distributed.scheduler.allowed-failures, 3 by default) and gives up with
# KilledWorker, which is not retried here (the chunk may be what kills the workers); what reaches
# this loop is a cancelled future or a lost connection: one retry covers a transient loss, a
# second a loss during the retry itself, and more would keep feeding a cluster that is going away.
MAX_RESUBMITS = 2
POLL_SECONDS = 0.5  # how often the run looks at the cluster while no chunk finishes [s]
WAIT_SLICE = 0.05  # the loop's sleep while no chunk is ready: a Ctrl-C is acted on this fast [s]
CLOSE_TIMEOUT = 10.0  # closing the client and a local cluster, also after Ctrl-C [s]


def _dask():
    try:
        from dask import distributed
    except ImportError:
        raise SpinoptError('a Dask scheduler needs dask.distributed: pip install "spinopt[dask]"',
                           argument="scheduler") from None
    return distributed


def lost_work_types(distributed) -> tuple[type, ...]:
    """The exceptions a chunk's future raises when the cluster lost the work, not the model:
    a cancelled future (``FutureCancelledError`` is a ``concurrent.futures.CancelledError``; the
    reason is "already forgotten" when its input died with its workers, "scheduler-connection-lost"
    when the scheduler went away), ``KilledWorker`` (its workers died running it, past the
    scheduler's retries), ``CommClosedError`` and every other ``OSError`` of the comm, and timeouts.
    """
    from distributed.comm import CommClosedError

    return (concurrent.futures.CancelledError, asyncio.CancelledError, _killed_worker(distributed),
            CommClosedError, OSError, TimeoutError, asyncio.TimeoutError)


def _killed_worker(distributed) -> type:
    try:
        return distributed.KilledWorker
    except AttributeError:  # older releases export it from the scheduler module only
        from distributed.scheduler import KilledWorker

        return KilledWorker


def check_scheduler(scheduler) -> str:
    """``local`` or ``tcp://HOST:PORT`` with a port number, checked before anything starts."""
    if scheduler == "local":
        return scheduler
    if isinstance(scheduler, str) and scheduler.startswith("tcp://"):
        host, _, port = scheduler[len("tcp://"):].rpartition(":")
        if host and port.isdigit() and 0 < int(port) < 65536:
            return scheduler
    raise SpinoptError(f"must be local (a cluster on this machine) or the address of a running Dask "
                       f"scheduler, tcp://HOST:PORT with a port number 1 to 65535, such as "
                       f"tcp://10.0.0.5:8786; got {scheduler!r}", argument="scheduler")


def _exception_of(future, value) -> BaseException | None:
    """The exception an as_completed item carries (None for a result): an erred future's is the
    (type, exception, traceback) of the task, a cancelled one's the CancelledError itself."""
    if isinstance(value, BaseException):
        return value
    if future.status == "error":
        return value[1] if isinstance(value, tuple) and len(value) == 3 else RuntimeError(repr(value))
    return None


def _describe(exc: BaseException, killed: type | None = None) -> str:
    """Why a chunk was lost, the same for every chunk lost the same way (no task keys)."""
    name = type(exc).__name__
    if killed is not None and isinstance(exc, killed):
        return f"{name}: the workers running it died, past the scheduler's retries"
    reason = getattr(exc, "reason", None)
    if isinstance(exc, (concurrent.futures.CancelledError, asyncio.CancelledError)):
        return f"{name}: cancelled ({reason or 'no reason given'})"
    text = f"{name}: {exc}".strip()
    return text if len(text) <= 200 else text[:197] + "..."


class DaskRunner:
    """A Dask client for one run: ``run(evaluator, chunks, on_chunk, on_error)`` returns the lost
    chunks; ``close()`` cancels what is outstanding and stops the cluster it started (a tcp://
    cluster is left running). ``workers``: alive at the last look; ``workers_most``: the most seen
    at once; ``workers_lost``: seen during the run and gone by its end."""

    def __init__(self, scheduler: str, workers: int | None = None):
        distributed = _dask()
        self.scheduler = check_scheduler(scheduler)
        self.cluster = self.client = None
        self._pending: dict = {}
        self._quiet = _Quiet()
        if scheduler == "local":
            # one thread a worker: the parallelism is the processes (CasADi's map threads stay at 1)
            # preload: each worker process runs this module's dask_setup (ignore Ctrl-C)
            self.cluster = distributed.LocalCluster(n_workers=workers or usable_cpus(), threads_per_worker=1,
                                                    processes=True, dashboard_address=None,
                                                    preload=[__name__])
            self.client = distributed.Client(self.cluster)
        else:
            self.client = self._connect(distributed, scheduler)
        self.seen: set[str] = set()
        self.alive: set[str] = set()
        self.workers_most = 0
        self._census()

    def _connect(self, distributed, scheduler: str):
        try:
            client = distributed.Client(scheduler, timeout=f"{CONNECT_TIMEOUT}s")
        except (OSError, TimeoutError, asyncio.TimeoutError, ValueError) as exc:
            raise SpinoptError(
                f"cannot reach a Dask scheduler at {scheduler} within {CONNECT_TIMEOUT:g} s "
                f"({_describe(exc)}): check the host and port, start one there (dask scheduler, "
                f"then dask worker {scheduler}), or use local", argument="scheduler") from None
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT)
        except (OSError, TimeoutError, asyncio.TimeoutError):
            self._close_quietly(client)
            raise SpinoptError(
                f"the Dask scheduler at {scheduler} has no workers: none joined within "
                f"{WORKER_WAIT:g} s; start some (dask worker {scheduler}) and run again, or use "
                "local", argument="scheduler") from None
        return client

    @property
    def workers(self) -> int:
        return len(self.alive)

    @property
    def workers_lost(self) -> int:
        return len(self.seen - self.alive)

    def _gone(self) -> bool:
        """The scheduler is gone (the client lost its connection and is not running)."""
        if self.client.status == "running":
            return False
        self._quiet.on()  # the client's reconnection attempts would log a traceback each
        return True

    def _census(self) -> None:
        if self._gone():
            self.alive = set()
            return
        try:
            alive = set(self.client.nthreads())
        except (OSError, TimeoutError, asyncio.TimeoutError):
            self.alive = set()
            return
        self.seen |= alive
        self.alive = alive
        self.workers_most = max(self.workers_most, len(alive))

    def run(self, evaluator: ChunkEvaluator, chunks: Iterable[tuple[int, int]],
            on_chunk: Callable[[Chunk], None], on_error: Callable[[int, int, str], None],
            interrupt: DeferredInterrupt | None = None) -> dict[tuple[int, int], str]:
        """Every chunk through ``on_chunk`` (``on_error(start, stop, message)`` for a task that
        raised something that is not lost work), or returned as lost, {(start, stop): why}.
        ``interrupt``: a Ctrl-C it caught raises KeyboardInterrupt here, between calls."""
        interrupt = interrupt or DeferredInterrupt()
        distributed = _dask()
        lost_types = lost_work_types(distributed)
        killed = _killed_worker(distributed)
        remote = copy.copy(evaluator)
        remote.threads = 1
        payload = pickle.dumps(remote, protocol=pickle.HIGHEST_PROTOCOL)
        shared = None

        # as_completed fetches each result in the background as its task finishes (a fetch from a
        # worker that died with the result waits for the scheduler to compute it again; this loop
        # never blocks on one), and hands over cancelled and erred futures with their exceptions
        done = distributed.as_completed(loop=self.client.loop, with_results=True, raise_errors=False)

        def submit(c):
            nonlocal shared
            if shared is None or shared.status in ("error", "cancelled", "lost"):
                shared = self.client.submit(pickle.loads, payload, pure=False)
            future = self.client.submit(_evaluate, shared, c[0], c[1], pure=False)
            self._pending[future] = c
            done.add(future)

        attempts: dict[tuple[int, int], int] = {}
        lost: dict[tuple[int, int], str] = {}
        for c in chunks:
            submit(c)
        last_alive = last_look = time.monotonic()
        while self._pending:
            interrupt.check()
            batch = done.next_batch(block=False)
            if not batch:
                time.sleep(WAIT_SLICE)
            now = time.monotonic()
            if now - last_look >= POLL_SECONDS:
                self._census()
                last_look = now
            for future, value in batch:
                c = self._pending.pop(future, None)
                if c is None:  # already counted lost (the cluster went away meanwhile)
                    continue
                exc = _exception_of(future, value)
                if exc is None:
                    on_chunk(value)
                elif isinstance(exc, lost_types):
                    attempts[c] = attempts.get(c, 0) + 1
                    if self._gone() or isinstance(exc, killed) or attempts[c] > MAX_RESUBMITS:
                        lost[c] = _describe(exc, killed)
                    else:
                        submit(c)
                else:  # raised by the task, yet not by the model (unpickling on the worker)
                    on_error(c[0], c[1], _describe(exc))
                future.release()
                interrupt.check()
            if not self._pending:
                break
            if self._gone():
                why = f"the scheduler at {self.scheduler} went away"
            elif self.alive:
                last_alive = now
                continue
            elif now - last_alive > REPLACEMENT_WAIT:
                why = f"no worker was alive for {REPLACEMENT_WAIT:g} s"
            else:
                continue
            lost.update({c: why for c in self._pending.values()})
            self._cancel()
        self._census()
        return lost

    def _cancel(self) -> None:
        futures, self._pending = list(self._pending), {}
        if futures and not self._gone():
            try:
                self.client.cancel(futures, force=True)
            except Exception:  # a cluster going away: nothing is left to cancel
                pass

    def close(self, interrupted: bool = False) -> None:
        """Cancel what is outstanding, close the client and any cluster this runner started;
        bounded, quiet (a dead scheduler or a Ctrl-C must not end in a cascade of tracebacks).
        ``interrupted`` (Ctrl-C): distributed's loggers stay silenced after the close, as the
        command ends: a local cluster's scheduler, in this process, can still log the shutdown of
        its connections (with a traceback) after ``close`` returns, and a user who pressed Ctrl-C
        must see the one line saying what is kept, never a traceback."""
        self._quiet.on()
        try:
            self._cancel()
            self._close_quietly(self.client)
            if self.cluster is not None:
                try:
                    self.cluster.close(timeout=CLOSE_TIMEOUT)
                except Exception:  # its workers may already be dead (killed, or Ctrl-C)
                    pass
        finally:
            if not interrupted:
                self._quiet.off()

    @staticmethod
    def _close_quietly(client) -> None:
        if client is None:
            return
        try:
            client.close(timeout=CLOSE_TIMEOUT)
        except Exception:  # a dead scheduler cannot be told goodbye
            pass


class _Quiet:
    """Silences distributed's own logging once the scheduler is gone and while a cluster shuts
    down: its tracebacks of connections refused by a dead scheduler would bury the run's one
    message, which says what happened. ``on`` is idempotent; ``off`` restores every level."""

    def __init__(self):
        self._levels: dict[str, int] | None = None

    def on(self) -> None:
        if self._levels is not None:
            return
        names = ["distributed"] + [n for n in logging.root.manager.loggerDict
                                   if n.startswith("distributed.")]
        self._levels = {n: logging.getLogger(n).level for n in names}
        for n in names:  # a child with its own level ignores its parent's; above CRITICAL, as
            # the scheduler logs its closed comms to a client that is gone at CRITICAL
            logging.getLogger(n).setLevel(logging.CRITICAL + 1)

    def off(self) -> None:
        for n, level in (self._levels or {}).items():
            logging.getLogger(n).setLevel(level)
        self._levels = None


def _evaluate(evaluator: ChunkEvaluator, start: int, stop: int) -> Chunk:
    return evaluate_or_fail(evaluator, start, stop)


def dask_setup(worker) -> None:
    """Run by each worker process of a local cluster as it starts (``preload``), restarted ones
    too: ignore SIGINT. A Ctrl-C in a terminal reaches every process of its group, and only the
    client must act on it (it cancels the work and closes the cluster); workers that caught it
    would die first, each printing a traceback."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
