"""A Monte Carlo run on disk: one Parquet file per chunk and a manifest, so a run can be resumed.

``DIR/manifest.json`` records what the samples depend on (the problem's content hash, the seed,
the model, the nominal spin, the chunking, the sampling scheme) and the versions that made them;
``DIR/chunk_<start>_<stop>.parquet`` holds the samples ``[start, stop)``, one row each, with the
columns of ``engine.Chunk`` (SI; units in the manifest). A chunk file appears atomically (written
beside and renamed), so an interrupted run leaves only whole chunks, and a resumed run recomputes
exactly the missing ones: sample ``i`` is the same in any chunking (``sampling``), so the resumed
answer is the uninterrupted one.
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

FORMAT = "spinopt-montecarlo-1"
MANIFEST = "manifest.json"
_CHUNK_FILE = re.compile(r"chunk_(\d+)_(\d+)\.parquet")
# What must match for a resumed run to continue the samples on disk.
IDENTITY = ("format", "problem_hash", "seed", "model", "nominal_spin_rate", "chunk_size", "sampling_scheme")


def problem_hash(problem: Problem) -> str:
    """SHA-256 of what the samples depend on: the vehicle, the nominal disturbances, spin and
    gravity, and the dispersions (not the file's name, path, text or warnings)."""
    key = repr((problem.vehicle, problem.disturbances, float(problem.spin_rate),
                tuple(map(float, problem.gravity)), problem.dispersions))
    return hashlib.sha256(key.encode()).hexdigest()


def column_units() -> dict[str, str]:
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
        if path.exists():
            try:
                old = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise SpinoptError(f"{MANIFEST} cannot be read ({exc}); remove the directory or "
                                   "choose another", path=directory, argument="out_dir") from None
            if not resume:
                raise SpinoptError("already holds a Monte Carlo run (manifest.json); pass resume "
                                   "to continue it, or choose an empty directory", path=directory,
                                   argument="out_dir")
            diff = [k for k in IDENTITY if old.get(k) != manifest.get(k)]
            if diff:
                shown = ", ".join(f"{k} {old.get(k)!r} on disk, {manifest.get(k)!r} now" for k in diff)
                raise SpinoptError(f"holds a different run ({shown}): its samples cannot be "
                                   "continued; choose another directory or remove this one",
                                   path=directory, argument="out_dir")
        elif any(directory.glob("chunk_*.parquet")):
            raise SpinoptError("holds chunk files but no manifest.json; choose an empty directory",
                               path=directory, argument="out_dir")
        store = cls(directory, manifest)
        store.write_manifest()
        return store

    def write_manifest(self) -> None:
        tmp = self.directory / f".{MANIFEST}.{os.getpid()}.tmp"
        tmp.write_text(json.dumps(self.manifest, indent=2))
        os.replace(tmp, self.directory / MANIFEST)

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

    def write(self, chunk: Chunk) -> None:
        pa, pq = _pyarrow()
        table = pa.table({k: np.asarray(v) for k, v in chunk.columns.items()})
        meta = {b"spinopt": json.dumps({"messages": chunk.messages, "seconds": chunk.seconds}).encode()}
        table = table.replace_schema_metadata(meta)
        path = self.chunk_path(chunk.start, chunk.stop)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, path)

    def read(self, start: int, stop: int) -> Chunk:
        _, pq = _pyarrow()
        table = pq.read_table(self.chunk_path(start, stop))
        meta = json.loads((table.schema.metadata or {}).get(b"spinopt", b"{}"))
        columns = {name: table.column(name).to_numpy() for name in table.column_names}
        return Chunk(start, stop, columns, list(meta.get("messages", [])), float(meta.get("seconds", 0.0)))
