"""Export spinopt's CasADi functions as C code, shared libraries and serialized functions.

``export(problem, out_dir)`` writes, for each function asked for (``FUNCTION_CHOICES``):

- ``rhs``: the 6-DOF right-hand side ``xdot = f(t, x, params)``, the vehicle's tables baked in;
- ``burn``: the fixed-step RK4 burn ``(x0, params) -> (xf, sigma_final)``, generated as a loop over
  one SX block of ``BLOCK_STEPS`` steps (CVODES cannot be generated), with the helper
  ``initial_state`` (``params -> x0``) in the same C file;
- ``sigma``: the linear-surrogate sigma and its gradient with respect to the 9 parameters;
- ``design``: the minimum-spin solve on the surrogate as one function of the tolerance and the
  disturbances, ``error_on_fail`` so an infeasible call raises; IPOPT cannot be generated, so it is
  serialized only;
- with a ``trajectory`` section (``orbit_exportables``): ``rhs`` and ``burn`` in the field of the
  body, inertial, the burn measuring sigma from the undisturbed burn it integrates from ``x0``,
  with the helpers ``initial_state`` ((params, ignition) -> x0) and ``ignition`` (the file's
  ignition quantities and attitude -> the inertial ignition row); ``elements``, the osculating
  orbit of a burnout state with its Jacobian and a flag for each quantity the orbit lacks.
  ``sigma`` and ``design`` are flat-space functions and are refused there.

Each gets a C source and header (``casadi_real`` double, or float on request), a serialized
``.casadi`` file, and an entry in ``manifest.json`` (versions, problem hash, input and output names,
shapes, units, the state and parameter layouts). ``<prefix>layout.h`` gives C users named indices
and ``README.md`` shows how to call each function from C and from Python. With ``compile=True``
each C file is built into a shared library with the system compiler and checked against the
in-memory function on random inputs.

The burn's step count is fixed at export time: it resolves rotations up to the spin rate it was
exported for (``spin_rate``, default the problem's) at ``steps_per_revolution``; the manifest
records the spin-rate range where it meets the accuracy target. At a higher spin it is
under-resolved: re-export with a higher ``spin_rate``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import warnings as _warnings
from pathlib import Path
from typing import Callable, Sequence

import casadi as ca

from .. import native
from ..backend import Backend, resolve
from ..checks import check_choice, check_spin_rate, check_whole_number, output_directory
from ..errors import SpinoptError
from ..models.sixdof import DEFAULT_STEPS_PER_REVOLUTION, MAX_STEPS, STATE_NAMES, STATE_UNITS
from ..options import DEFAULT_PREFIX
from ..options import EXPORT_FUNCTIONS as FUNCTION_CHOICES
from ..options import FLAT_EXPORT_FUNCTIONS, TRAJECTORY_EXPORT_FUNCTIONS
from ..options import REAL_TYPES as REAL_CHOICES
from ..problem import Problem, load_problem
from ..progress import adapt
from ..status import Status
from ..vehicle import PARAM_NAMES, PARAM_UNITS
from .check import EXPORT_FLAGS, compile_and_check
from .docs import layout_header, readme
from ..text import format_duration, json_ready
from .exportables import build_exportables, burn_steps
from .ports import Exportable
from .orbit_exportables import trajectory_manifest
from .result import Exported, ExportResult

MANIFEST_FORMAT = 1
# An exported RK4 burn step through casadi.external: 0.40 ms for 320 steps (README, Speed).
RK4_SECONDS_PER_STEP = 1.25e-6  # [s]
# The names export builds from the prefix (``exportables``): each must pass CasADi's rule.
EXPORTED_NAMES = ("rhs", "burn", "rk4_block", "initial_state", "sigma", "design", "ignition",
                  "reference_block", "elements")
PREFIX_RULE = ("a function name starts with a letter, followed by letters, digits or single "
               "underscores (never two in a row), and is not null, jac or hess (CasADi's "
               "Function::check_name)")


def check_prefix(prefix: str) -> tuple[str, list[str]]:
    """The C prefix to export with, and the warnings: ``prefix`` made a C identifier (other
    characters become ``_``, as before), then refused unless every function name built from it
    passes CasADi's name rule (``ca.Function.check_name``): ``__``, ``_x`` or ``a  b`` would
    otherwise end the export in a CasADi traceback."""
    if not isinstance(prefix, str):
        raise SpinoptError(f"must be text such as {DEFAULT_PREFIX!r}; got {prefix!r}", argument="prefix")
    clean = native.sanitize(prefix) if prefix else ""
    warnings = []
    if prefix and clean != prefix:
        warnings.append(f"prefix {prefix!r} is not a C identifier; using {clean!r}")
    bad = [clean + name for name in EXPORTED_NAMES if not ca.Function.check_name(clean + name)]
    if bad:
        shown = f"{prefix!r}" + (f" (as a C identifier {clean!r})" if clean != prefix else "")
        raise SpinoptError(f"{shown} gives function names such as {bad[0]!r} that CasADi refuses: "
                           f"{PREFIX_RULE}; give a prefix such as {DEFAULT_PREFIX!r} or 'stage4_'",
                           argument="prefix")
    return clean, warnings


def is_export(directory) -> bool:
    """Whether ``directory`` holds an earlier ``spinopt export`` (its ``manifest.json`` is one this
    module wrote: the format number, the versions with spinopt's, the functions): only such a
    directory is written over without ``force``."""
    try:
        manifest = json.loads((Path(directory) / "manifest.json").read_text())
    except (OSError, ValueError):
        return False
    return (isinstance(manifest, dict) and manifest.get("format") == MANIFEST_FORMAT
            and isinstance(manifest.get("versions"), dict) and "spinopt" in manifest["versions"]
            and isinstance(manifest.get("functions"), dict) and "layout_header" in manifest)


# ----------------------------------------------------------------------------------------------
# Export


def _choose_functions(functions, problem: Problem | None = None) -> tuple[str, ...]:
    orbit = problem is not None and problem.trajectory is not None
    if functions is None:
        return TRAJECTORY_EXPORT_FUNCTIONS if orbit else FLAT_EXPORT_FUNCTIONS
    if isinstance(functions, str):
        functions = [f.strip() for f in functions.split(",") if f.strip()]
    functions = list(functions)
    if not functions:
        raise SpinoptError(f"give at least one of {', '.join(FUNCTION_CHOICES)}", argument="functions")
    for f in functions:
        if f not in FUNCTION_CHOICES:
            raise SpinoptError(f"unknown function {f!r}; choose from {', '.join(FUNCTION_CHOICES)} "
                               "(comma separated)", argument="functions")
    allowed = TRAJECTORY_EXPORT_FUNCTIONS if orbit else FLAT_EXPORT_FUNCTIONS
    for f in functions:
        if f not in allowed:
            why = ("is a flat-space function (the linear surrogate's sigma, the minimum-spin design), "
                   "and this problem flies its burn in orbit (trajectory)" if orbit else
                   "is the orbit of a burnout state, and this problem has no trajectory section")
            raise SpinoptError(f"{f!r} {why}: export {', '.join(allowed)} here", argument="functions",
                               path=problem.path if problem is not None else None)
    return tuple(k for k in FUNCTION_CHOICES if k in functions)


def _problem_identity(problem: Problem) -> dict:
    # The validated SI content only: where it was read from (path, and the warnings that quote it)
    # is not part of what the functions compute.
    content = dataclasses.asdict(dataclasses.replace(problem, path=None, warnings=()))
    canonical = json.dumps(content, sort_keys=True, default=repr)
    out = {"name": problem.name, "source": problem.source, "path": problem.path,
           "content_sha256": hashlib.sha256(canonical.encode()).hexdigest(),
           "content_hash_of": "JSON of the validated SI problem (dataclasses.asdict, sorted keys)",
           "spin_rate": problem.spin_rate, "spin_rate_units": "rad/s",
           "disturbances": dict(zip(PARAM_NAMES[1:], problem.disturbances.params(0.0)[1:]))}
    if problem.path and Path(problem.path).is_file():
        out["file_sha256"] = hashlib.sha256(Path(problem.path).read_bytes()).hexdigest()
    else:
        out["file_sha256"] = None
    return out


def _versions() -> dict:
    from .. import __version__

    import platform
    return {"spinopt": __version__, "casadi": ca.__version__, "python": platform.python_version()}


def export(problem, out_dir, *, functions: Sequence[str] | str | None = None, compile: bool = False,
           real: str = "double", spin_rate: float | None = None,
           steps_per_revolution: int = DEFAULT_STEPS_PER_REVOLUTION, prefix: str = DEFAULT_PREFIX,
           flags: Sequence[str] | None = None, log: Callable[[str], None] | None = None,
           force: bool = False, progress=None, backend: Backend | None = None) -> ExportResult:
    """Write C code, headers, serialized functions, ``manifest.json`` and ``README.md`` to ``out_dir``.

    Parameters
    ----------
    problem : Problem or path
        The problem, or a path to a problem file.
    out_dir : path
        Output directory (created if missing). A directory that holds other files and is not an
        earlier export (recognised by its ``manifest.json``, ``is_export``) is refused unless
        ``force``, so nothing a user keeps there is overwritten.
    functions : list or comma string, optional
        Any of ``FUNCTION_CHOICES`` (default all that apply: ``FLAT_EXPORT_FUNCTIONS``, or with a
        ``trajectory`` section ``TRAJECTORY_EXPORT_FUNCTIONS``).
    compile : bool
        Build each C file with the system compiler, load it and compare it with the in-memory
        function; ``flags`` replace ``EXPORT_FLAGS`` (a list of arguments, never a shell string;
        keep ``-fPIC -shared``).
    real : str
        ``double`` or ``float``: ``casadi_real`` of the C code (serialized functions are double).
    spin_rate : float, optional
        The highest spin rate [rad/s] the burn must resolve (default the problem's).
    steps_per_revolution : int
        RK4 steps a turn at that spin.
    prefix : str
        C symbol and file prefix (sanitised to a C identifier); refused when the function names
        built from it break CasADi's rule (``check_prefix``).
    log : callable, optional
        Gets progress lines (the command line prints them).
    force : bool
        Write into a non-empty directory that is not an earlier export.
    progress : callable, optional
        ``progress(done, total, phase)`` over the functions written, then the libraries built and
        checked (``spinopt.progress``).
    backend : Backend, optional
        ``threads``: the libraries built at once with ``compile=True`` (``spinopt.Backend``;
        default the usable CPUs). The export's functions themselves never come from the compile
        cache: they are written and serialized as CasADi expressions.

    Returns
    -------
    ExportResult
        The files written, the manifest, the compile checks; ``status`` ``failed`` with the
        reason in ``message`` when compiling or a check failed.
    """
    say = log or (lambda _msg: None)
    backend = resolve(backend, where="export")
    if not isinstance(problem, Problem):
        problem = load_problem(problem)
    check_choice(real, REAL_CHOICES, "real")
    steps_per_revolution = check_whole_number(steps_per_revolution, "steps_per_revolution", 4)
    if spin_rate is not None:
        spin_rate = check_spin_rate(spin_rate)
    if flags is None:
        flags = EXPORT_FLAGS
    elif isinstance(flags, str) or not all(isinstance(f, str) and f.startswith("-") for f in flags):
        raise SpinoptError(f"must be a list of compiler options such as ['-O2', '-fPIC', '-shared'] "
                           f"(each starting with '-', no shell string); got {flags!r}", argument="flags")
    flags = tuple(flags)
    clean_prefix, warnings = check_prefix(prefix)
    keys = _choose_functions(functions, problem)
    if "burn" in keys:
        _check_burn_steps(problem, spin_rate, steps_per_revolution)
    out = output_directory(out_dir, previous=is_export, force=force, force_flag="--force (force=True)")
    report = adapt(progress) or (lambda *_: None)
    items = build_exportables(problem, keys, clean_prefix, spin_rate, steps_per_revolution)
    files: list[Path] = []
    entries = {}
    for k, item in enumerate(items):
        report(k, len(items), "writing")
        entries[item.key] = _write_item(item, out, real, files, warnings, say)
    report(len(items), len(items), "writing")
    layout = out / f"{clean_prefix}layout.h"
    layout.write_text(layout_header(clean_prefix, entries.get("burn"), entries.get("elements"),
                                    problem.trajectory is not None))
    files.append(layout)
    manifest = _manifest(problem, real, clean_prefix, flags, entries, layout.name)
    result = ExportResult(out, keys, files, manifest, warnings=warnings)
    if compile:
        checks, libraries, error = compile_and_check(out, manifest["functions"], items, real, flags, say,
                                                     backend.threads, progress=report)
        result.checks += checks
        result.files += libraries
        if error:
            result.status, result.message = Status.FAILED, error
    manifest["checks"] = result.checks
    (out / "manifest.json").write_text(json.dumps(json_ready(manifest), indent=2) + "\n")
    (out / "README.md").write_text(readme(manifest))
    files += [out / "manifest.json", out / "README.md"]
    return result


def _check_burn_steps(problem: Problem, spin_rate, steps_per_revolution: int) -> None:
    """Refuse an exported burn past the 6-DOF's work bound (``MAX_STEPS`` steps a call), which its
    check would run and every caller would pay, with the numbers and the fix."""
    n = burn_steps(problem, spin_rate, steps_per_revolution)
    if n > MAX_STEPS:
        raise SpinoptError(f"{steps_per_revolution} steps a revolution give the exported burn {n:.3g} "
                           f"RK4 steps a call, more than the {MAX_STEPS:.3g} a burn may take (each call "
                           f"would cost about {format_duration(n * RK4_SECONDS_PER_STEP)}); lower it "
                           f"(default {DEFAULT_STEPS_PER_REVOLUTION}) or the spin rate it is exported for",
                           argument="steps_per_revolution")


def _write_item(item: Exportable, out: Path, real: str, files: list, warnings: list, say) -> dict:
    """Serialize ``item`` (and its helpers) and generate its C; its manifest entry."""
    entry = item.signature()
    entry.update(item.extra)
    entry["helpers"] = {h.key: h.signature() for h in item.helpers}
    serialized = {}
    for fn in item.all_functions():
        path = out / f"{fn.function.name()}.casadi"
        fn.function.save(str(path))
        serialized[fn.key] = path.name
        files.append(path)
    entry["files"] = {"casadi": serialized}
    if item.codegen:
        try:
            source = native.generate_c([fn.function for fn in item.all_functions()],
                                       item.function.name(), real=real, with_header=True, directory=out)
        except RuntimeError as exc:  # a plugin without code generation (e.g. an integrator)
            item.codegen = False
            item.codegen_note = f"CasADi cannot generate C for it ({str(exc).splitlines()[-1][:200]})"
            warnings.append(f"{item.key}: no C code: {item.codegen_note}; the .casadi file is written")
    if item.codegen:
        entry["files"].update({"c": source.name, "h": source.with_suffix(".h").name})
        files += [source, source.with_suffix(".h")]
    else:
        entry["files"].update({"c": None, "h": None})
        entry["codegen_note"] = item.codegen_note
    say(f"wrote {item.key}: " + ", ".join(
        v for v in [entry["files"]["c"], entry["files"]["h"], *serialized.values()] if v))
    return entry


def _manifest(problem: Problem, real: str, prefix: str, flags: tuple, entries: dict, layout: str) -> dict:
    return {
        "format": MANIFEST_FORMAT,
        "versions": _versions(),
        "problem": _problem_identity(problem),
        "real": real,
        "real_note": "casadi_real of the C code; the .casadi files are always double",
        "prefix": prefix,
        "compile_flags": list(flags),
        "state_layout": [{"index": i, "name": n, "units": u} for i, (n, u) in
                         enumerate(zip(STATE_NAMES, STATE_UNITS))],
        "param_layout": [{"index": i, "name": n, "units": u} for i, (n, u) in
                         enumerate(zip(PARAM_NAMES, PARAM_UNITS))],
        "gravity": list(problem.gravity),
        **({"trajectory": trajectory_manifest(problem)} if problem.trajectory is not None else {}),
        "physics": problem.vehicle.options(),
        "functions": entries,
        "layout_header": layout,
    }


# ----------------------------------------------------------------------------------------------
# Loading back


def load_exported(directory, *, source: str = "casadi", strict: bool = True) -> Exported:
    """Load the functions of an export directory: serialized (``source="casadi"``) or compiled.

    ``source="library"`` loads the double shared libraries with ``casadi.external`` (export with
    ``compile=True``). The manifest's CasADi version must match the running one: serialized
    functions are not portable across CasADi versions. ``strict=False`` downgrades a mismatch to
    a warning (``Exported.warnings`` and a Python warning).
    """
    directory = Path(directory)
    manifest_path = directory / "manifest.json"
    check_choice(source, ("casadi", "library"), "source")
    try:
        manifest = json.loads(manifest_path.read_text())
    except FileNotFoundError:
        raise SpinoptError(f"{manifest_path}: no manifest.json: not an export directory; create one "
                           "with spinopt export PROBLEM --out DIR") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise SpinoptError(f"{manifest_path}: cannot read the manifest ({exc}); re-export") from None
    notes = []
    exported_with = manifest.get("versions", {}).get("casadi")
    if exported_with != ca.__version__:
        msg = (f"{manifest_path}: versions.casadi: exported with CasADi {exported_with}, running CasADi "
               f"{ca.__version__}; serialized functions need the same CasADi version: re-export "
               f"with this CasADi, or install casadi=={exported_with}")
        if strict:
            raise SpinoptError(msg + " (or pass strict=False to try anyway)")
        notes.append(msg)
        _warnings.warn(msg, stacklevel=2)
    functions: dict[str, ca.Function] = {}
    for key, entry in manifest.get("functions", {}).items():
        if source == "library":
            lib = entry["files"].get("library")
            if lib is None:
                continue
            if manifest.get("real") != "double":
                raise SpinoptError(f"{manifest_path}: real: the libraries are {manifest.get('real')}; "
                                   "casadi.external calls double code only: use source='casadi' or "
                                   "spinopt.export.CFunction")
            functions[key] = ca.external(entry["symbol"], str(directory / lib))
            for hkey, h in entry.get("helpers", {}).items():
                functions[hkey] = ca.external(h["symbol"], str(directory / lib))
        else:
            for fkey, name in entry["files"]["casadi"].items():
                path = directory / name
                if not path.is_file():
                    raise SpinoptError(f"{path}: missing serialized function listed in the manifest; "
                                       "re-export")
                functions[fkey] = ca.Function.load(str(path))
    return Exported(directory, manifest, functions, notes)


