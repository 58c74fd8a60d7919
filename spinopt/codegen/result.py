"""What an export returns (``ExportResult``) and what loading one back gives (``Exported``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca

from ..errors import SpinoptError
from ..status import Outcome


@dataclass
class ExportResult(Outcome):
    """What ``export`` wrote and how the compile check went.

    ``status`` is ``ok``, or ``failed`` (the reason in ``message``) when a library did not build
    or did not match the in-memory function; ``success`` is ``status is Status.OK``.
    """

    out_dir: Path
    functions: tuple[str, ...]  # keys exported, FUNCTION_CHOICES order
    files: list[Path]
    manifest: dict
    checks: list[dict] = field(default_factory=list)  # one per compiled function

    NOT_A_TABLE = ("it is the files written (files), the functions exported (functions) and their "
                   "compile checks (checks); to_dict() gives them as plain data")

    def to_dict(self) -> dict:
        return {"out_dir": str(self.out_dir), "functions": list(self.functions),
                "files": [str(f) for f in self.files], "checks": self.checks,
                **super().to_dict(), "source": self.manifest.get("problem", {}).get("source")}

    def __repr__(self) -> str:
        status = "success" if self.success else f"{str(self.status).upper()}: {self.message}"
        return (f"ExportResult({', '.join(self.functions)} to {self.out_dir}: {len(self.files)} files, "
                f"{len(self.checks)} compile checks; {status}; {len(self.warnings)} warnings)")


@dataclass
class Exported:
    """Functions loaded back from an export directory, with its manifest."""

    directory: Path
    manifest: dict
    functions: dict[str, ca.Function]
    warnings: list[str] = field(default_factory=list)

    def __getitem__(self, key: str) -> ca.Function:
        if key not in self.functions:
            raise SpinoptError(f"{self.directory}: no exported function {key!r}; this export has "
                               f"{', '.join(self.functions)}")
        return self.functions[key]

    def __contains__(self, key: str) -> bool:
        return key in self.functions

    def __repr__(self) -> str:
        name = self.manifest.get("problem", {}).get("name", "?")
        return (f"Exported({name} from {self.directory}: {', '.join(self.functions)}; "
                f"{len(self.warnings)} warnings)")

    def to_dict(self) -> dict:
        return {"directory": str(self.directory), "functions": list(self.functions),
                "warnings": list(self.warnings), "manifest": self.manifest}


