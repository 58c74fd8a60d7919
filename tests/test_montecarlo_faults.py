"""A Monte Carlo that never loses finished work: damaged chunk files, interrupted writes, Ctrl-C.

Oracles: the resume contract (a resumed run ends at the uninterrupted answer bit for bit, and
computes only what is not on disk intact); the command line's contract for Ctrl-C (exit 130, no
traceback, one line saying what is kept and how to continue: spinopt.status.EXIT_INTERRUPTED).
The cluster faults (killed workers, a dead scheduler) are in test_montecarlo_dask.py.
"""

import glob
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from builders import SCOUT_YAML
from spinopt.cli import main
from spinopt.errors import Interrupted
from spinopt.montecarlo import monte_carlo
from spinopt.problem import problem_from_dict
from spinopt.status import EXIT_INTERRUPTED, EXIT_PARTIAL, Status

pytest.importorskip("pyarrow")
import pyarrow as pa  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

STAGE = SCOUT_YAML + """dispersions:
  thrust_misalignment: {distribution: rayleigh, scale: 0.04 deg}
  initial_pitch_rate: {distribution: rayleigh, scale: 0.2 deg/s}
  spin_rate: {distribution: normal, std: 2 %}
  thrust: {distribution: normal, std: 1 %}
"""
FAST = dict(sensitivity=False, control_variate=False, screen="off")  # the chunked brute force


@pytest.fixture(scope="module")
def problem():
    return problem_from_dict(yaml.safe_load(STAGE), "faults.yaml")


def assert_same_samples(result, reference):
    assert result.columns.keys() == reference.columns.keys()
    for k, v in reference.columns.items():
        np.testing.assert_array_equal(result.columns[k], v, err_msg=k)
    assert result.statistics.percentile_upper_bound == reference.statistics.percentile_upper_bound


def chunk_file(out, start, stop):
    return out / f"chunk_{start:012d}_{stop:012d}.parquet"


def test_damaged_chunks_are_reported_and_computed_again(problem, tmp_path):
    """Reproducer: --resume over an empty, truncated or garbled chunk ended in a pyarrow traceback
    and the chunk was never computed again. Oracle: the resume contract: each damaged file is
    named once in the warnings with what is wrong, exactly its samples are computed again, the
    intact chunk is read back, and the answer is the uninterrupted run's bit for bit."""
    common = dict(samples=350, seed=4, chunk_size=50, **FAST)
    whole = monte_carlo(problem, **common)
    out = tmp_path / "run"
    assert monte_carlo(problem, out_dir=out, **common).success
    files = [chunk_file(out, a, a + 50) for a in range(0, 350, 50)]
    files[0].write_bytes(b"")  # empty
    data = files[1].read_bytes()
    files[1].write_bytes(data[:len(data) // 2])  # truncated mid-file
    # garbled in the middle of the sigma column's data (not in bytes a reader may skip, such as
    # statistics: pyarrow 14 lays a file out differently from today's releases)
    column = pq.ParquetFile(files[2]).metadata.row_group(0)
    column = next(column.column(i) for i in range(column.num_columns)
                  if column.column(i).path_in_schema == "sigma")
    middle = column.data_page_offset + column.total_compressed_size // 2
    data = bytearray(files[2].read_bytes())
    data[middle - 8:middle + 8] = b"\xa5" * 16
    files[2].write_bytes(bytes(data))
    table = pq.read_table(files[3])  # a valid file whose data differ from their checksum
    sigma = table.column("sigma").to_numpy().copy()
    sigma[7] = np.nextafter(sigma[7], 1.0)
    pq.write_table(table.set_column(table.column_names.index("sigma"), "sigma", pa.array(sigma)),
                   files[3])
    pq.write_table(table.drop_columns(["sigma"]), files[4])  # a column missing
    other = tmp_path / "other"  # an intact chunk of another run (seed 5) under this run's name
    monte_carlo(problem, out_dir=other, **dict(common, seed=5))
    os.replace(chunk_file(other, 250, 300), files[5])

    resumed = monte_carlo(problem, out_dir=out, resume=True, **common)
    assert resumed.success and resumed.info.chunks_damaged == 6 and resumed.info.chunks_resumed == 1
    assert resumed.info.samples_evaluated == 300
    damaged = [w for w in resumed.warnings if "is damaged" in w]
    assert len(damaged) == 6
    for f, what in zip(files[:6], ("empty", "not a readable Parquet file", "", "SHA-256",
                                    "missing sigma", "not the samples this run draws")):
        (w,) = [w for w in damaged if f.name in w]
        assert what in w and "computed again" in w
    assert_same_samples(resumed, whole)
    again = monte_carlo(problem, out_dir=out, resume=True, **common)  # now every chunk is whole
    assert again.info.chunks_damaged == 0 and again.info.samples_evaluated == 0
    assert_same_samples(again, whole)


def test_a_damaged_chunk_through_the_command_line_is_a_warning(tmp_path, capsys):
    """Oracle: the CLI contract (spinopt.status): a run stopped by --max-chunks is partial, exit 4;
    a resume over a truncated chunk exits 0 with one warning naming the file on stderr, no
    traceback, and the JSON of the uninterrupted run."""
    f = tmp_path / "stage.yaml"
    f.write_text(STAGE)
    args = ["montecarlo", str(f), "--samples", "200", "--chunk-size", "50", "--no-sensitivity", "--screen", "off",
            "--json"]
    assert main(args) == 0
    whole = json.loads(capsys.readouterr().out)
    out = tmp_path / "run"
    assert main(args + ["--out", str(out), "--max-chunks", "2"]) == EXIT_PARTIAL  # stopped early
    captured = capsys.readouterr()
    stopped = json.loads(captured.out)
    assert (stopped["status"], stopped["success"], stopped["lost"]) == ("partial", False, 0)
    assert "spinopt: montecarlo: partial: stopped after 2 of 4 chunks" in captured.err
    assert main(args + ["--out", str(out), "--resume"]) == 0
    capsys.readouterr()
    chunk_file(out, 100, 150).write_bytes(chunk_file(out, 100, 150).read_bytes()[:100])
    assert main(args + ["--out", str(out), "--resume"]) == 0
    captured = capsys.readouterr()
    assert captured.err.count("is damaged") == 1 and "chunk_000000000100_000000000150" in captured.err
    assert "Traceback" not in captured.err
    resumed = json.loads(captured.out)
    assert resumed["sigma_deg"] == whole["sigma_deg"] and resumed["status"] == "ok"
    assert resumed["info"]["chunks_damaged"] == 1 and resumed["info"]["samples_evaluated"] == 50


def test_an_interrupted_write_leaves_no_chunk_and_its_temporary_is_removed(problem, tmp_path, monkeypatch):
    """Oracle: atomic writes: a write cut off halfway (its temporary half written, as by a kill)
    leaves no file under the chunk's name, the next open removes the temporary (of this process,
    or of a process that is gone, not of a live one), and the resume ends at the uninterrupted
    answer with nothing reported damaged."""
    common = dict(samples=200, seed=8, chunk_size=50, **FAST)
    whole = monte_carlo(problem, **common)
    real, calls = pq.write_table, []

    def cut_off(table, where, **kw):
        calls.append(where)
        real(table, where, **kw)
        if len(calls) == 2:
            with open(where, "r+b") as fh:
                fh.truncate(os.path.getsize(where) // 2)
            raise KeyboardInterrupt  # as if killed mid-write
    monkeypatch.setattr(pq, "write_table", cut_off)
    out = tmp_path / "run"
    with pytest.raises(Interrupted, match="50 of 200 samples are kept"):
        monte_carlo(problem, out_dir=out, **common)
    monkeypatch.setattr(pq, "write_table", real)
    assert [p.name for p in out.glob("chunk_*")] == [chunk_file(out, 0, 50).name]
    assert os.path.exists(calls[1]) and not chunk_file(out, 50, 100).exists()
    gone = subprocess.Popen(["true"])
    gone.wait()
    live = subprocess.Popen(["sleep", "60"])
    try:
        stale = out / f".chunk_000000000100_000000000150.parquet.{gone.pid}.tmp"
        alive = out / f".chunk_000000000150_000000000200.parquet.{live.pid}.tmp"
        stale.write_bytes(b"x")
        alive.write_bytes(b"x")
        resumed = monte_carlo(problem, out_dir=out, resume=True, **common)
        assert not os.path.exists(calls[1]) and not stale.exists() and alive.exists()
    finally:
        live.kill()
        live.wait()
    assert resumed.info.chunks_damaged == 0 and resumed.info.samples_evaluated == 150
    assert_same_samples(resumed, whole)


def test_an_interrupt_without_out_says_nothing_is_kept(problem):
    """Oracle: errors.Interrupted's contract: Ctrl-C (KeyboardInterrupt in the progress callback)
    stops the run, and without out_dir its message says nothing is kept and how to keep it."""
    def interrupt(done, total):
        raise KeyboardInterrupt
    with pytest.raises(Interrupted) as info:
        monte_carlo(problem, samples=100, chunk_size=50, progress=interrupt, **FAST)
    assert isinstance(info.value, KeyboardInterrupt)
    assert "nothing is kept without --out" in info.value.kept and "--out DIR" in info.value.kept


def _default_sigint():
    # A child of a process that ignores SIGINT (a background job of a non-interactive shell)
    # inherits the ignoring; Ctrl-C in a terminal reaches a foreground process that does not.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def interrupt_when(args, ready, *, group=False, timeout=300):
    """Run ``spinopt ARGS`` in a fresh process, send SIGINT once ``ready()`` is true (to its whole
    process group with ``group``, as a terminal's Ctrl-C does), and return (exit code, stderr)."""
    proc = subprocess.Popen([sys.executable, "-m", "spinopt.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=group,
                            preexec_fn=_default_sigint)
    deadline = time.monotonic() + timeout
    while not ready() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    if group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def check_interrupted_run(problem, tmp_path, scheduler_args=(), group=False):
    """A Monte Carlo interrupted by SIGINT after its first chunk is on disk: exit 130, no
    traceback, the one line saying how to resume, and a resume in this process that ends at the
    uninterrupted answer bit for bit having computed only what was not kept."""
    f = tmp_path / "stage.yaml"
    f.write_text(STAGE)
    out = tmp_path / "run"
    n, size = 5000, 50  # 100 chunks: the interrupt lands long before the end
    code, err = interrupt_when(["montecarlo", str(f), "--samples", str(n), "--chunk-size", str(size),
                                "--no-sensitivity", "--screen", "off", "--out", str(out), *scheduler_args],
                               lambda: bool(glob.glob(str(out / "chunk_*.parquet"))), group=group)
    assert code == EXIT_INTERRUPTED, err[-2000:]
    assert "Traceback" not in err, err[-2000:]
    line = err.strip().splitlines()[-1]
    assert line.startswith("spinopt: interrupted: ") and f"--resume --out {out}" in line
    kept = len(list(out.glob("chunk_*.parquet")))
    assert 0 < kept < n // size and f"{kept * size} of {n} samples are kept" in line
    common = dict(samples=n, chunk_size=size, **FAST)
    resumed = monte_carlo(problem, out_dir=out, resume=True, **common)
    assert resumed.status is Status.OK and resumed.info.chunks_damaged == 0
    assert resumed.info.samples_evaluated == n - kept * size
    assert_same_samples(resumed, monte_carlo(problem, **common))


def test_ctrl_c_during_a_monte_carlo_keeps_what_is_finished(problem, tmp_path):
    """Reproducer: Ctrl-C during a Monte Carlo printed a KeyboardInterrupt traceback. Oracle:
    the CLI and resume contracts (check_interrupted_run), for a run in this process's threads."""
    check_interrupted_run(problem, tmp_path)


@pytest.mark.slow
def test_ctrl_c_during_a_local_cluster_run_stops_it_cleanly(problem, tmp_path):
    """Oracle: the same contracts for a run on a local Dask cluster, with SIGINT sent to the whole
    process group as a terminal does: the workers ignore it, the client cancels the work and
    closes the cluster, and nothing prints a traceback."""
    check_interrupted_run(problem, tmp_path, ("--scheduler", "local", "--workers", "2"), group=True)


def test_ctrl_c_during_a_study_keeps_its_figures(tmp_path, problems_dir):
    """Reproducer: Ctrl-C during a study printed a KeyboardInterrupt traceback. Oracle: the CLI
    contract: exit 130, no traceback, one line saying which figures are kept where and that the
    study does not resume; the figures written before the interrupt are on disk."""
    out = tmp_path / "study"
    code, err = interrupt_when(["study", str(problems_dir / "scout_like.yaml"), "--out", str(out),
                                "--points", "5"], lambda: bool(glob.glob(str(out / "*.png"))))
    assert code == EXIT_INTERRUPTED and "Traceback" not in err, err[-2000:]
    line = err.strip().splitlines()[-1]
    figures = len(list(out.glob("*.png")))
    assert line.startswith("spinopt: interrupted: ") and f"kept in {out}" in line
    assert f"the {figures} figures finished" in line and "run it again" in line
    assert figures >= 1 and not (out / "report.md").exists()
