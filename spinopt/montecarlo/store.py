"""A Monte Carlo run on disk: one Parquet file per chunk and a manifest, so a run can be resumed.

``DIR/_manifest.json`` records what the samples depend on (the problem's content hash, the seed,
the model, the nominal spin, the chunking, the sampling scheme) and the versions that made them;
``DIR/chunk_<start>_<stop>.parquet`` holds the samples ``[start, stop)``, one row each, with the
columns of ``engine.Chunk`` (SI; units in the manifest). Every file that is not a chunk starts
with ``_`` or ``.``, which Parquet readers skip, so ``pandas.read_parquet(DIR)`` reads the
samples of the whole run. A run written before (its manifest named ``manifest.json``) resumes:
the manifest is moved to the new name when the run is opened. A chunk file appears atomically (written
under a temporary name unique to the process, flushed to the disk, then renamed), so a run killed
mid-write leaves only whole chunks (and a temporary that the next ``open`` removes once its process
is gone), and a resumed run recomputes exactly the missing ones: sample ``i`` is the same in any
chunking (``sampling``), so the resumed answer is the uninterrupted one.

A chunk is checked when it is read back (``read``): a readable Parquet file, the columns and
dtypes of a chunk, one row a sample of its range in order, and the SHA-256 of its columns written
with it (a flipped bit in a float would otherwise change the answer without a sign). A chunk that
fails raises ``DamagedChunk`` (the run warns, naming the file and the fault, and recomputes it).
Values are written without dictionary encoding, so each reads back bit for bit (a dictionary
would merge -0.0 with 0.0).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

import numpy as np

from ..checks import output_directory
from ..errors import SpinoptError
from ..problem import Problem
from ..vehicle import DISTURBANCE_NAMES, DISTURBANCE_SI_UNITS, SCALE_NAMES
from .engine import Chunk

FORMAT = "spinopt-montecarlo-1"  # chunk checksums were added within it: a chunk without one is read unchecked
MANIFEST = "_manifest.json"  # the leading underscore: Parquet dataset readers skip it
OLD_MANIFEST = "manifest.json"  # its name before, among the chunks (pandas.read_parquet(DIR) failed on it)
_CHUNK_FILE = re.compile(r"chunk_(\d+)_(\d+)\.parquet")
# A screened run's 6-DOF samples (its tail, audit and samples outside the surrogate's validity):
# any samples, named by a digest of their indices
_ROWS_FILE = re.compile(r"sixdof_([0-9a-f]{16})\.parquet")
_TEMPORARY = re.compile(r"\.(?:chunk_\d+_\d+\.parquet|sixdof_[0-9a-f]{16}\.parquet|_?manifest\.json)\.(\d+)\.tmp")
# The columns a chunk holds that are not float64 (``engine.input_columns``, ``OUTPUT_COLUMNS``).
_INTEGER_COLUMNS = {"sample": np.int64, "status": np.int8, "reason": np.int8, "steps": np.int64,
                    "validity_tier": np.int8}
# What must match for a resumed run to continue the samples on disk.
IDENTITY = ("format", "problem_hash", "seed", "model", "nominal_spin_rate", "chunk_size", "sampling_scheme",
            "screen")
# What a manifest written before a key existed meant by it
IDENTITY_DEFAULTS = {"screen": "off"}


def problem_hash(problem: Problem) -> str:
    """SHA-256 of what the samples depend on: the vehicle, the nominal disturbances, spin and
    gravity, and the dispersions (not the file's name, path, text or warnings)."""
    parts = (problem.vehicle, problem.disturbances, float(problem.spin_rate),
             tuple(map(float, problem.gravity)), problem.dispersions)
    if getattr(problem, "trajectory", None) is not None:  # without one, the hash of before
        parts += (problem.trajectory,)
    key = repr(parts)
    return hashlib.sha256(key.encode()).hexdigest()


def column_units(orbit: bool = False) -> dict[str, str]:
    """Each column of a chunk with its unit; ``orbit``: a trajectory run's, with the orbit columns
    (``montecarlo.orbit.column_units``)."""
    units = {"sample": "1"}
    for name in DISTURBANCE_NAMES:
        units[name] = DISTURBANCE_SI_UNITS[name]
        units[f"{name}_azimuth"] = "rad"
    units["spin_rate"] = "rad/s"
    units.update({f"{n}_scale": "1" for n in SCALE_NAMES})
    units.update(status="0 ok, 1 rejected, 2 failed", reason="code (manifest reasons)", sigma="rad",
                 gamma="rad", **{"lambda": "rad"}, speed="m/s", steps="1", linear_sigma="rad",
                 peak_body_tilt_bound="rad (linear model, all responses aligned)",
                 validity_tier="0 none, 1 minor, 2 major, 3 invalid (-1 not evaluated)",
                 integration_error="rad (6-DOF estimate of sigma's, models.sixdof_error)")
    if orbit:
        from .orbit import column_units as orbit_units

        units.update(orbit_units())
    return units


def versions() -> dict[str, str]:
    import casadi
    import scipy

    from .. import __version__

    out = {"spinopt": __version__, "casadi": casadi.__version__, "numpy": np.__version__,
           "scipy": scipy.__version__}
    try:
        import pyarrow

        out["pyarrow"] = pyarrow.__version__
    except ImportError:
        pass
    return out


def _pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise SpinoptError("writing samples needs pyarrow: pip install pyarrow (or "
                           "pip install 'spinopt[dask]')", argument="out_dir") from None
    return pyarrow, pyarrow.parquet


class DamagedChunk(Exception):
    """A chunk file on disk that cannot be used: ``path``, and ``what`` is wrong with it."""

    def __init__(self, path: Path, what: str):
        self.path, self.what = Path(path), what
        super().__init__(f"{path}: {what}")


def checksum(columns: dict, messages: list) -> str:
    """SHA-256 of a chunk's columns (names, dtypes and bytes, in name order) and its messages."""
    h = hashlib.sha256()
    for name in sorted(columns):
        a = np.ascontiguousarray(columns[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    h.update(json.dumps(list(messages)).encode())
    return h.hexdigest()


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


def _fsync_directory(directory: Path) -> None:
    """Make a rename in ``directory`` durable (where the system allows opening a directory)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


class RunStore:
    """The directory of one run (module notes). ``open`` checks a resumed run is the same run."""

    def __init__(self, directory: Path, manifest: dict):
        self.directory = Path(directory)
        self.manifest = manifest

    @classmethod
    def open(cls, out_dir, manifest: dict, *, resume: bool) -> "RunStore":
        _pyarrow()
        directory = output_directory(out_dir)
        path = directory / MANIFEST
        if not path.exists() and (directory / OLD_MANIFEST).is_file():
            path = directory / OLD_MANIFEST  # a run written before the rename: moved when opened
        if path.exists():
            try:
                old = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise SpinoptError(f"{path.name} cannot be read ({exc}); remove the directory or "
                                   "choose another", path=directory, argument="out_dir") from None
            if not isinstance(old, dict):
                raise SpinoptError(f"{path.name} is not a JSON object; remove the directory or "
                                   "choose another", path=directory, argument="out_dir")
            if path.name == OLD_MANIFEST and old.get("format") != FORMAT:  # another tool's file
                raise SpinoptError(f"holds a {OLD_MANIFEST} that is not a Monte Carlo run's (format "
                                   f"{old.get('format')!r}, not {FORMAT!r}); choose another "
                                   "directory", path=directory, argument="out_dir")
            if not resume:
                raise SpinoptError(f"already holds a Monte Carlo run ({path.name}); pass resume "
                                   "to continue it, or choose an empty directory", path=directory,
                                   argument="out_dir")
            diff = [k for k in IDENTITY
                    if old.get(k, IDENTITY_DEFAULTS.get(k)) != manifest.get(k, IDENTITY_DEFAULTS.get(k))]
            if diff:
                shown = ", ".join(f"{k} {old.get(k)!r} on disk, {manifest.get(k)!r} now" for k in diff)
                raise SpinoptError(f"holds a different run ({shown}): its samples cannot be "
                                   "continued; choose another directory or remove this one",
                                   path=directory, argument="out_dir")
        elif any(directory.glob("chunk_*.parquet")) or any(directory.glob("sixdof_*.parquet")):
            raise SpinoptError(f"holds chunk files but no {MANIFEST}; choose an empty directory",
                               path=directory, argument="out_dir")
        store = cls(directory, manifest)
        store.remove_stale_temporaries()
        store.write_manifest()
        if path.name == OLD_MANIFEST:  # the new one is whole on disk: the old name goes
            path.unlink(missing_ok=True)
        return store

    def remove_stale_temporaries(self) -> None:
        """Remove the temporaries of writers that died mid-write (their process is gone), and this
        process's own (left by an interrupted write: it writes none while opening a run)."""
        for p in self.directory.glob(".*.tmp"):
            m = _TEMPORARY.fullmatch(p.name)
            pid = int(m.group(1)) if m else None
            if pid is not None and (pid == os.getpid() or not _process_alive(pid)):
                try:
                    p.unlink()
                except OSError:  # removed by another resume meanwhile, or not ours to remove
                    pass

    def _replace(self, tmp: Path, path: Path) -> None:
        """``tmp`` flushed to the disk, then renamed to ``path``: the file appears whole or not at all."""
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        _fsync_directory(self.directory)

    def write_manifest(self) -> None:
        tmp = self.directory / f".{MANIFEST}.{os.getpid()}.tmp"
        tmp.write_text(json.dumps(self.manifest, indent=2))
        self._replace(tmp, self.directory / MANIFEST)

    def chunk_path(self, start: int, stop: int) -> Path:
        return self.directory / f"chunk_{start:012d}_{stop:012d}.parquet"

    def done(self) -> set[tuple[int, int]]:
        """The (start, stop) of every chunk on disk."""
        out = set()
        for p in self.directory.glob("chunk_*.parquet"):
            m = _CHUNK_FILE.fullmatch(p.name)
            if m:
                out.add((int(m.group(1)), int(m.group(2))))
        return out

    def _write(self, chunk: Chunk, path: Path) -> None:
        pa, pq = _pyarrow()
        columns = {k: np.asarray(v) for k, v in chunk.columns.items()}
        table = pa.table(columns)
        meta = {"messages": chunk.messages, "seconds": chunk.seconds,
                "sha256": checksum(columns, chunk.messages)}
        table = table.replace_schema_metadata({b"spinopt": json.dumps(meta).encode()})
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        pq.write_table(table, tmp, use_dictionary=False)
        self._replace(tmp, path)

    def rows_path(self, samples) -> Path:
        digest = hashlib.sha256(np.ascontiguousarray(samples, dtype=np.int64).tobytes()).hexdigest()[:16]
        return self.directory / f"sixdof_{digest}.parquet"

    def rows_files(self) -> list[Path]:
        """A screened run's files of 6-DOF samples, in name order."""
        return sorted(p for p in self.directory.glob("sixdof_*.parquet") if _ROWS_FILE.fullmatch(p.name))

    def write_rows(self, chunk: Chunk) -> None:
        """A chunk of any samples (a screened run's 6-DOF samples): written like ``write``, named
        by its samples (``rows_path``)."""
        self._write(chunk, self.rows_path(chunk.columns["sample"]))

    def write(self, chunk: Chunk) -> None:
        self._write(chunk, self.chunk_path(chunk.start, chunk.stop))

    def read_rows(self, path: Path, samples: int) -> Chunk:
        """A file of ``write_rows``, checked as ``read`` checks a chunk, its sample column distinct
        indices below ``samples`` (the run's count) and the file's name its digest."""
        columns, messages, seconds = self._read_columns(Path(path))
        index = columns["sample"]
        if len(index) == 0 or np.any(index < 0) or np.any(index >= samples) or len(np.unique(index)) != len(index):
            raise DamagedChunk(path, f"its sample column is not distinct samples of the run's {samples}")
        if self.rows_path(index).name != Path(path).name:
            raise DamagedChunk(path, "its samples are not those its name records")
        return Chunk(0, len(index), columns, messages, seconds)

    def read(self, start: int, stop: int) -> Chunk:
        """The chunk of samples ``[start, stop)``, checked (module notes); ``DamagedChunk`` if not."""
        path = self.chunk_path(start, stop)
        columns, messages, seconds = self._read_columns(path)
        if len(columns["sample"]) != stop - start:
            raise DamagedChunk(path, f"{len(columns['sample'])} rows for the {stop - start} samples {start} to {stop - 1}")
        if not np.array_equal(columns["sample"], np.arange(start, stop)):
            raise DamagedChunk(path, f"its sample column is not the samples {start} to {stop - 1} in order")
        return Chunk(start, stop, columns, messages, seconds)

    def _read_columns(self, path: Path):
        """A chunk file's columns, messages and seconds, checked: readable, the columns and dtypes
        of a chunk, and its SHA-256; ``DamagedChunk`` if not."""
        _, pq = _pyarrow()
        try:
            table = pq.read_table(path)
        except Exception as exc:  # whatever pyarrow raises on a damaged file: the file is the cause
            what = "empty" if path.exists() and path.stat().st_size == 0 else "not a readable Parquet file"
            raise DamagedChunk(path, f"{what} ({type(exc).__name__}: {str(exc)[:120]})") from None
        raw = (table.schema.metadata or {}).get(b"spinopt")
        if raw is None:  # every chunk spinopt ever wrote carries it (pyarrow drops it on rewriting)
            raise DamagedChunk(path, "it has no spinopt metadata, so spinopt did not write it")
        try:
            meta = json.loads(raw)
            messages = [str(m) for m in meta.get("messages", [])]
            seconds = float(meta.get("seconds", 0.0))
        except (ValueError, TypeError, AttributeError) as exc:
            raise DamagedChunk(path, f"its spinopt metadata cannot be read ({exc})") from None
        expected = set(self.manifest.get("columns") or column_units())
        names = set(table.column_names)
        if names != expected:
            parts = []
            if expected - names:
                parts.append("missing " + ", ".join(sorted(expected - names)))
            if names - expected:
                parts.append("unexpected " + ", ".join(sorted(names - expected)))
            raise DamagedChunk(path, "not the columns of a chunk (" + "; ".join(parts) + ")")
        columns = {}
        for name in table.column_names:
            try:
                a = table.column(name).to_numpy()
            except Exception as exc:  # a column pyarrow decodes but cannot hand over (nulls)
                raise DamagedChunk(path, f"column {name} cannot be read ({type(exc).__name__})") from None
            want = np.dtype(_INTEGER_COLUMNS.get(name, np.float64))
            if a.dtype != want:
                raise DamagedChunk(path, f"column {name} is {a.dtype}, not {want}")
            columns[name] = a
        if "sha256" in meta and meta["sha256"] != checksum(columns, messages):
            raise DamagedChunk(path, "its data do not match the SHA-256 written with them")
        return columns, messages, seconds
