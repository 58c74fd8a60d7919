"""Chunks on a Dask cluster (``pip install "spinopt[dask]"``).

``scheduler="local"`` starts a ``dask.distributed.LocalCluster`` of worker processes on this
machine; ``"tcp://HOST:PORT"`` connects to a running scheduler. The chunk evaluator
(``engine.ChunkEvaluator``: the problem, the sampler, the linear surrogate's gain table and the
6-DOF's vehicle and options) is scattered to every worker once; each worker builds the 6-DOF on
its first chunk, its compiled library from spinopt's content-hash cache (``native.load_or_compile``;
a cache directory the workers share, ``SPINOPT_CACHE``, saves each a compile) and evaluates whole chunks, which stream
back as they finish. A worker evaluates a chunk exactly as the local process would, so the samples
are the same bit for bit.
"""

from __future__ import annotations

import copy
from typing import Callable, Iterable

from ..backend import usable_cpus
from ..errors import SpinoptError
from .engine import Chunk, ChunkEvaluator


def _dask():
    try:
        from dask import distributed
    except ImportError:
        raise SpinoptError('a Dask scheduler needs dask.distributed: pip install "spinopt[dask]"',
                           argument="scheduler") from None
    return distributed


def check_scheduler(scheduler: str) -> str:
    if scheduler == "local" or (isinstance(scheduler, str) and scheduler.startswith("tcp://")
                                and len(scheduler) > len("tcp://")):
        return scheduler
    raise SpinoptError(f"must be local (a cluster on this machine) or the address of a running Dask "
                       f"scheduler such as tcp://10.0.0.5:8786; got {scheduler!r}", argument="scheduler")


class DaskRunner:
    """A Dask client for one run: ``run(evaluator, chunks, on_chunk)``; ``close()`` stops the
    cluster it started (a tcp:// cluster is left running)."""

    def __init__(self, scheduler: str, workers: int | None = None):
        distributed = _dask()
        check_scheduler(scheduler)
        self.cluster = None
        if scheduler == "local":
            # one thread a worker: the parallelism is the processes (CasADi's map threads stay at 1)
            self.cluster = distributed.LocalCluster(n_workers=workers or usable_cpus(), threads_per_worker=1,
                                                    processes=True, dashboard_address=None)
            self.client = distributed.Client(self.cluster)
        else:
            try:
                self.client = distributed.Client(scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise SpinoptError(f"cannot reach the Dask scheduler at {scheduler} ({exc}); start "
                                   "one (dask scheduler) or use local", argument="scheduler") from None
        self.workers = len(self.client.scheduler_info().get("workers", {})) or (workers or 1)

    def run(self, evaluator: ChunkEvaluator, chunks: Iterable[tuple[int, int]],
            on_chunk: Callable[[Chunk], None], on_error: Callable[[int, int, str], None]) -> None:
        distributed = _dask()
        remote = copy.copy(evaluator)
        remote.threads = 1
        shared = self.client.scatter(remote, broadcast=True, hash=False)  # one key per run
        futures = {self.client.submit(_evaluate, shared, a, b, pure=False): (a, b) for a, b in chunks}
        for future in distributed.as_completed(futures):
            a, b = futures[future]
            try:
                chunk = future.result()
            except Exception as exc:  # a worker lost or a task that raised: record, carry on
                on_error(a, b, f"{type(exc).__name__}: {exc}")
            else:
                on_chunk(chunk)
            future.release()

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _evaluate(evaluator: ChunkEvaluator, start: int, stop: int) -> Chunk:
    return evaluator(start, stop)
