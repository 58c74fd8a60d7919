"""Monte Carlo on a Dask cluster (spinopt.montecarlo.distributed), healthy and under faults.

Oracles: invariance (a LocalCluster of worker processes, which receive the vehicle and build the
6-DOF themselves, gives exactly the samples and statistics of the same run in this process, also
when its workers are killed by PID mid-run and replaced); the resume contract (samples lost by the
cluster are never stored, and a resume computes exactly those, ending at the uninterrupted answer
bit for bit); the exit-code contract of spinopt.status (a bad scheduler is exit 2 with a message,
no traceback).
"""

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from builders import SCOUT_YAML
from spinopt.montecarlo import monte_carlo
from spinopt.montecarlo.engine import ChunkEvaluator
from spinopt.problem import problem_from_dict
from spinopt.status import EXIT_PARTIAL, Status, exit_code

distributed = pytest.importorskip("dask.distributed")
from spinopt.montecarlo import distributed as md  # noqa: E402 (needs dask)

PROBLEM_FILE = Path(__file__).resolve().parent.parent / "problems" / "scout_monte_carlo.yaml"
STAGE = SCOUT_YAML + """dispersions:
  thrust_misalignment: {distribution: rayleigh, scale: 0.04 deg}
  initial_pitch_rate: {distribution: rayleigh, scale: 0.2 deg/s}
  spin_rate: {distribution: normal, std: 2 %}
  thrust: {distribution: normal, std: 1 %}
  transverse_inertia: {distribution: normal, std: 1 %}
"""
# 40 chunks of 100 samples: a kill at the first chunk lands with most of them outstanding.
COMMON = dict(samples=4000, seed=7, chunk_size=100, probability=0.99, confidence=0.9,
               sensitivity=False, control_variate=False, screen="off")  # the chunked brute force


@pytest.fixture(scope="module")
def problem():
    return problem_from_dict(yaml.safe_load(STAGE), "dask.yaml")


@pytest.fixture(scope="module")
def here(problem):
    """The in-process run every cluster run must reproduce bit for bit."""
    return monte_carlo(problem, **COMMON)


def assert_same_samples(result, reference):
    assert result.columns.keys() == reference.columns.keys()
    for k, v in reference.columns.items():
        np.testing.assert_array_equal(result.columns[k], v, err_msg=k)
    for k in ("mean", "std", "median", "percentile_estimate", "percentile_upper_bound"):
        assert getattr(result.statistics, k) == getattr(reference.statistics, k)


def kill_workers_once(how_many=None):
    """A progress callback that, when the first chunk arrives, SIGKILLs the worker processes of
    the run's cluster (found through client.run(os.getpid)): ``how_many`` of them, or all."""
    state = {"killed": []}

    def progress(done, total):
        if not state["killed"]:
            pids = sorted(distributed.default_client().run(os.getpid).values())
            for pid in pids[:how_many]:
                os.kill(pid, signal.SIGKILL)
                state["killed"].append(pid)
    return progress, state


def start_workers(address, n=2):
    """``n`` worker processes without a nanny (a killed one stays dead), registered."""
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                               "--no-nanny", "--nthreads", "1", "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(n)]
    with distributed.Client(address) as client:
        client.wait_for_workers(n, timeout=120)
    return procs


def stop(procs):
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=30)


@pytest.mark.slow
def test_local_cluster_gives_the_in_process_samples(problem):
    """Invariant: 2000 samples on a LocalCluster (2 worker processes, chunks of 250 streamed back
    in any order) are bit for bit the in-process samples, and so are the statistics."""
    common = dict(COMMON, samples=2000, chunk_size=250)
    here = monte_carlo(problem, **common)
    there = monte_carlo(problem, scheduler="local", workers=2, **common)
    assert there.success and there.info.workers == 2 and there.info.scheduler == "local"
    assert there.info.workers_lost == 0 and there.status is Status.OK
    assert_same_samples(there, here)


def test_one_worker_of_two_killed_gives_the_in_process_answer(problem, here):
    """Invariant under a fault: one of the two worker processes SIGKILLed after the first chunk;
    the scheduler reruns its work on the other (and on the nanny's replacement), and the answer is
    the in-process one bit for bit, with the loss counted in info."""
    progress, state = kill_workers_once(1)
    there = monte_carlo(problem, scheduler="local", workers=2, progress=progress, **COMMON)
    assert len(state["killed"]) == 1
    assert there.status is Status.OK and there.lost == 0 and there.info.chunks_lost == 0
    assert there.info.workers_lost >= 1 and there.info.workers_most == 2
    assert_same_samples(there, here)


def test_a_screened_run_with_a_worker_killed_gives_the_in_process_answer(problem):
    """Invariant under a fault, for the screened 6-DOF tail (montecarlo.screen): one of the two
    worker processes SIGKILLed at the first batch of its 6-DOF phase; the scheduler reruns the
    work, and the answer is the in-process screened run's bit for bit (the same rounds, the same
    samples on the 6-DOF), which is the brute force's tail (tests/test_screen.py)."""
    common = dict(COMMON, screen="on", samples=3000, chunk_size=250)
    here = monte_carlo(problem, **common)
    state = {"killed": []}

    def progress(done, total, phase=None):
        if phase and phase.startswith("6-DOF") and not state["killed"]:
            pid = sorted(distributed.default_client().run(os.getpid).values())[0]
            os.kill(pid, signal.SIGKILL)
            state["killed"].append(pid)

    there = monte_carlo(problem, scheduler="local", workers=2, progress=progress, **common)
    assert len(state["killed"]) == 1
    assert there.status is Status.OK and there.lost == 0 and there.info.screen == "on"
    assert there.info.sixdof_samples == here.info.sixdof_samples
    assert_same_samples(there, here)


@pytest.mark.slow  # 30 s under load: the nannies' restarts and the workers' rebuilds
def test_every_worker_killed_once_still_completes(problem, here):
    """Reproducer: every worker killed mid-run ended with 90 % of the samples "failed" (their
    futures cancelled: the scattered evaluator died with its workers) and success true. Oracle:
    invariance: the evaluator is a task the scheduler recomputes, so once the nannies have
    replaced the workers the run completes to the in-process answer bit for bit."""
    progress, state = kill_workers_once()
    there = monte_carlo(problem, scheduler="local", workers=2, progress=progress, **COMMON)
    assert len(state["killed"]) == 2
    assert there.status is Status.OK and there.n_failed == here.n_failed
    assert there.info.workers_lost >= 2
    assert_same_samples(there, here)


def test_workers_gone_for_good_is_partial_and_a_resume_completes(problem, here, tmp_path, monkeypatch):
    """Reproducer: with every worker dead the run reported success and stored the lost chunks as
    done. Oracle: the resume contract: a scheduler whose two workers (no nanny) are SIGKILLed after
    the first chunk ends partial with the lost samples counted, exit 4, a message saying how to
    resume; only finished chunks are on disk; a resume in this process computes exactly the lost
    samples and ends at the in-process answer bit for bit."""
    monkeypatch.setattr(md, "REPLACEMENT_WAIT", 2.0)
    cluster = distributed.LocalCluster(n_workers=0, processes=True, dashboard_address=None)
    procs = []
    try:
        procs = start_workers(cluster.scheduler_address)
        killed = []

        def progress(done, total):
            if not killed:
                for p in procs:
                    os.kill(p.pid, signal.SIGKILL)
                    killed.append(p.pid)
        out = tmp_path / "run"
        there = monte_carlo(problem, scheduler=cluster.scheduler_address, out_dir=out,
                            progress=progress, **COMMON)
    finally:
        stop(procs)
        cluster.close()
    n = COMMON["samples"]
    assert there.status is Status.PARTIAL and not there.success and exit_code(there.status) == EXIT_PARTIAL
    assert 0 < there.lost < n and there.lost + len(there.columns["sigma"]) == n
    assert there.info.chunks_lost * COMMON["chunk_size"] == there.lost
    assert there.info.workers == 0 and there.info.workers_lost == 2
    assert f"{there.lost} of {n} samples were lost" in there.message
    assert "--resume" in there.message and str(out) in there.message
    on_disk = sorted(out.glob("chunk_*.parquet"))
    assert len(on_disk) * COMMON["chunk_size"] == n - there.lost  # nothing lost stored as done
    for k, v in there.columns.items():  # what finished is the in-process samples
        np.testing.assert_array_equal(v, here.columns[k][there.columns["sample"]], err_msg=k)
    d = there.to_dict()
    assert (d["status"], d["lost"], d["success"]) == ("partial", there.lost, False)

    resumed = monte_carlo(problem, out_dir=out, resume=True, **COMMON)
    assert resumed.status is Status.OK
    assert resumed.info.samples_evaluated == there.lost  # exactly the lost samples, nothing else
    assert resumed.info.chunks_resumed == len(on_disk) and resumed.info.chunks_damaged == 0
    assert_same_samples(resumed, here)


class CrashingEvaluator(ChunkEvaluator):
    """The run's evaluator, except that one chunk kills its worker process (as a SIGBUS in a
    damaged library would) and another raises inside the model (a failure of its samples)."""

    def __init__(self, base, crash, broken):
        self.__dict__.update(base.__dict__)
        self.crash, self.broken = crash, broken

    def __call__(self, start, stop):
        if (start, stop) == self.crash:
            os.kill(os.getpid(), signal.SIGKILL)
        if (start, stop) == self.broken:
            raise RuntimeError("the model broke on these samples")
        return super().__call__(start, stop)


@pytest.mark.slow
def test_a_chunk_that_kills_its_worker_is_lost_and_a_model_error_is_a_failure(problem):
    """Oracle: the two kinds of fault told apart by exception type: a chunk whose evaluation kills
    its worker comes back from the scheduler as KilledWorker and is lost (never a failure, never
    recorded); a chunk whose model raises on a healthy worker is a chunk of failed samples with
    the real reason; every other chunk is the in-process chunk bit for bit. (One task a worker and
    no scheduler retries, so only the crashing chunk is on the worker when it dies.)"""
    import dask

    base = ChunkEvaluator(problem, 7, "sixdof", problem.spin_rate, threads=1)
    chunks = [(a, a + 20) for a in range(0, 120, 20)]
    evaluator = CrashingEvaluator(base, crash=(20, 40), broken=(40, 60))
    got, errors = {}, []
    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "distributed.scheduler.worker-saturation": 1.0}):
        runner = md.DaskRunner("local", 2)
        try:
            lost = runner.run(evaluator, chunks, lambda c: got.__setitem__((c.start, c.stop), c),
                              lambda a, b, msg: errors.append((a, b, msg)))
        finally:
            runner.close()
    assert list(lost) == [(20, 40)] and lost[(20, 40)].startswith("KilledWorker")
    assert errors == [] and set(got) == set(chunks) - {(20, 40)}
    broken = got[(40, 60)]
    assert (broken.columns["status"] == 2).all() and (broken.columns["reason"] == 7).all()
    assert any("RuntimeError: the model broke on these samples" in m for m in broken.messages)
    for c in set(got) - {(40, 60)}:
        for k, v in base(*c).columns.items():
            np.testing.assert_array_equal(got[c].columns[k], v, err_msg=f"{c} {k}")


@pytest.mark.slow
def test_a_scheduler_that_dies_mid_run_is_partial(problem, tmp_path):
    """Oracle: the resume contract with the scheduler itself SIGKILLed after the first chunk: the
    run ends partial (not an exception, not success), names the scheduler, stores only what
    finished, and a resume completes to the in-process answer."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--port",
                                  str(port), "--no-dashboard"], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    procs = []
    try:
        procs = start_workers(address)

        def progress(done, total):
            if scheduler.poll() is None:
                scheduler.kill()
                scheduler.wait()
        out = tmp_path / "run"
        there = monte_carlo(problem, scheduler=address, out_dir=out, progress=progress, **COMMON)
    finally:
        stop(procs + [scheduler])
    assert there.status is Status.PARTIAL and there.lost > 0
    assert "scheduler" in there.message and "--resume" in there.message
    assert len(list(out.glob("chunk_*.parquet"))) * COMMON["chunk_size"] == COMMON["samples"] - there.lost
    resumed = monte_carlo(problem, out_dir=out, resume=True, **COMMON)
    assert resumed.success and resumed.info.samples_evaluated == there.lost


def free_port() -> int:
    """A port nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def refused(args) -> str:
    """``spinopt montecarlo`` with ``args`` in a fresh process: exit 2, no traceback; its stderr."""
    proc = subprocess.run([sys.executable, "-m", "spinopt.cli", "montecarlo", str(PROBLEM_FILE), "--samples",
                           "100", *args], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr[-800:]
    assert "Traceback" not in proc.stderr
    return proc.stderr


def test_bad_scheduler_addresses_are_exit_2_with_the_fix(capsys):
    """Reproducers: tcp://127.0.0.1:notaport raised a bare ValueError; a scheduler nobody listens
    at took the 20 s of its timeout. Oracle: the CLI contract (exit 2, no traceback, the flag, the
    address, what happened and the fix on stderr)."""
    from spinopt.cli import main

    assert main(["montecarlo", str(PROBLEM_FILE), "--scheduler", "tcp://127.0.0.1:notaport"]) == 2
    err = capsys.readouterr().err  # refused before dask is imported
    assert "--scheduler" in err and "tcp://127.0.0.1:notaport" in err and "port number" in err
    address = f"tcp://127.0.0.1:{free_port()}"
    err = refused(["--scheduler", address])
    assert "--scheduler" in err and f"cannot reach a Dask scheduler at {address}" in err
    assert "dask scheduler" in err  # the fix: start one


def test_a_scheduler_without_workers_is_exit_2_after_a_bounded_wait():
    """Reproducer: a scheduler with no workers ended in "TimeoutError: No valid workers found"
    after 37 s. Oracle: the CLI contract: exit 2 after WORKER_WAIT, naming the scheduler and how
    to start workers."""
    cluster = distributed.LocalCluster(n_workers=0, processes=True, dashboard_address=None)
    try:
        err = refused(["--scheduler", cluster.scheduler_address])
    finally:
        cluster.close()
    assert f"the Dask scheduler at {cluster.scheduler_address} has no workers" in err
    assert f"none joined within {md.WORKER_WAIT:g} s" in err and "dask worker" in err
