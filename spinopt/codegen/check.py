"""Compile exported C and check it against the in-memory CasADi functions.

A library that differs from the function it was generated from is never handed to a user: the
check compares them on random inputs and the export fails loudly.
"""

from __future__ import annotations

import ctypes
import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca
import numpy as np

from .. import native
from ..errors import SpinoptError
from .ports import Exportable


# Compiled against in-memory: the generated C performs the same operations in the same order as
# CasADi's virtual machine, so they agree to rounding; the issue asks for 1e-12 relative.
# -ffp-contract=off stops compilers fusing a*b+c into one FMA (the default on arm64), which would
# change the rounding and so the last digits.
CHECK_RTOL = 1e-12
EXPORT_FLAGS = native.DEFAULT_FLAGS + ("-ffp-contract=off",)
CHECK_SAMPLES = 3  # random inputs per function in the compile check
CHECK_SEED = 20240605
# Float C code against the double function. Single precision rounds at FLOAT_EPS relative per
# operation; over N sequential steps the rounding errors random-walk to about
# gain * FLOAT_EPS * sqrt(N), where the gain is what one step amplifies them by. The check allows
# FLOAT_MARGIN times that, per function (``Exportable.float_steps``, ``Exportable.float_gain``):
# what float arithmetic can deliver over the function's steps, and still far below the order-one
# errors of a double/float mix-up or a wrong layout. Measured on the Scout-like stage: the burn
# (2400 RK4 steps, gain 5) 1.2e-5 in sigma; the linear sigma (200 closed-form segments whose
# divided differences cancel, gain 100) 1.2e-4.
FLOAT_EPS = 2.0**-24
FLOAT_MARGIN = 4.0
FLOAT_RTOL = 1e-4  # the single-step functions (right-hand side, initial state)


def float_tolerance(item) -> float:
    """The relative tolerance of ``item``'s float library against its double function."""
    return max(FLOAT_RTOL, FLOAT_MARGIN * item.float_gain * FLOAT_EPS * math.sqrt(item.float_steps))


def no_compiler_message(out: Path) -> str:
    return ("no C compiler found (looked for $CC, cc, gcc, clang): install one, for example "
            "'apt-get install gcc' (Debian, Ubuntu), 'dnf install gcc' (Fedora), 'xcode-select "
            "--install' (macOS), or set CC to its path; the C sources are written in "
            f"{out}, build them later with: cc -O2 -fPIC -shared FILE.c -o libFILE.so -lm")


def library_path(out: Path, stem: str) -> Path:
    return out / f"lib{stem}.so"


def compile_and_check(out: Path, entries: dict, items: list[Exportable], real: str, flags: tuple,
                      say, threads: int = 1, progress=None) -> tuple[list[dict], list[Path], str | None]:
    """Build each item's C into a library in ``out`` and check it against the in-memory function.

    The libraries are built ``threads`` at a time (``native.build_shared_library``: the
    compiler's files in a private temporary directory, the library moved into place whole),
    then checked in order. ``entries`` are the manifest's function entries (their ``files`` get
    the library name); ``progress(done, total, "compiling")`` is called as each item is checked.
    Returns (check records, libraries written, the error message or None).
    """
    report = progress or (lambda *_: None)
    compiler = native.find_compiler()
    if compiler is None:
        return [], [], no_compiler_message(out)

    def build(item):
        source = out / entries[item.key]["files"]["c"]
        try:
            native.build_shared_library(source, library_path(out, item.function.name()), compiler, flags)
        except SpinoptError as exc:
            return f"compiling {source.name} failed: {exc}"
        return None

    todo = [item for item in items if item.codegen]
    with ThreadPoolExecutor(max_workers=max(1, min(threads, len(todo) or 1))) as pool:
        built = dict(zip((item.key for item in todo), pool.map(build, todo)))
    rng = np.random.default_rng(CHECK_SEED)
    checks, libraries, error = [], [], None
    for k, item in enumerate(items):
        report(k, len(items), "compiling")
        entry = entries[item.key]
        if not item.codegen:
            checks.append({"function": item.key, "skipped": item.codegen_note})
            say(f"check {item.key}: skipped ({item.codegen_note})")
            continue
        library = library_path(out, item.function.name())
        if built[item.key]:  # as if built one by one: nothing after the failure is kept
            for later in items[k:]:
                if later.codegen:
                    library_path(out, later.function.name()).unlink(missing_ok=True)
            return checks, libraries, built[item.key]
        entry["files"]["library"] = library.name
        libraries.append(library)
        for fn in item.all_functions():
            check = check_library(fn.function, library, [fn.sample(rng) for _ in range(CHECK_SAMPLES)],
                                  real, float_tolerance(fn))
            check["function"] = fn.key
            checks.append(check)
            say(f"check {fn.key}: {library.name} ({'ca.external' if real == 'double' else 'ctypes, float'}) "
                f"vs in-memory CasADi on {check['samples']} random inputs: max relative difference "
                f"{check['max_relative_difference']:.2g} (limit {check['tolerance']:g}): "
                f"{'ok' if check['ok'] else 'FAILED'}")
            if not check["ok"]:
                error = (f"{fn.key}: the compiled library differs from the in-memory function by "
                         f"{check['max_relative_difference']:.3g} relative (limit {check['tolerance']:g}); "
                         f"do not use {library.name}")
    report(len(items), len(items), "compiling")
    return checks, libraries, error


def _relative_difference(got: np.ndarray, want: np.ndarray) -> float:
    """Norm-wise relative difference max|got - want| / max|want| (0 when both are zero)."""
    scale = float(np.max(np.abs(want))) if want.size else 0.0
    diff = float(np.max(np.abs(got - want))) if want.size else 0.0
    if not np.all(np.isfinite(got)):
        return math.inf
    return diff / scale if scale > 0 else diff


def check_library(function: ca.Function, library: Path, samples: list[list[np.ndarray]],
                  real: str = "double", float_rtol: float = FLOAT_RTOL) -> dict:
    """Compare the compiled ``library`` with ``function`` on ``samples`` (lists of inputs).

    Double libraries are loaded with ``casadi.external``; float ones (which ``casadi.external``
    cannot call) through ctypes. The tolerance is ``CHECK_RTOL`` (double) or ``float_rtol``
    (``float_tolerance`` of the exportable).
    """
    name = function.name()
    if real == "double":
        compiled = ca.external(name, str(library))
        call = lambda args: [np.array(o) for o in compiled.call([ca.DM(a) for a in args])]  # noqa: E731
    else:
        c_fn = CFunction(library, name, "float")
        call = c_fn
    worst = 0.0
    per_output = [0.0] * function.n_out()
    for args in samples:
        want = [np.array(o) for o in function.call([ca.DM(a) for a in args])]
        got = call(args)
        for k in range(function.n_out()):
            d = _relative_difference(np.asarray(got[k]).ravel(order="F"), np.asarray(want[k]).ravel(order="F"))
            per_output[k] = max(per_output[k], d)
            worst = max(worst, d)
    tol = CHECK_RTOL if real == "double" else float_rtol
    return {"library": library.name, "real": real, "samples": len(samples), "seed": CHECK_SEED,
            "max_relative_difference": worst, "tolerance": tol, "ok": bool(worst <= tol),
            "per_output": dict(zip(function.name_out(), per_output)),
            "metric": "max|compiled - in-memory| / max|in-memory| per output"}


class CFunction:
    """Call one generated CasADi C function in a shared library through ctypes (double or float).

    Uses the generated API (``<name>_work``, ``<name>_checkout``, ``<name>(arg, res, iw, w, mem)``);
    inputs and outputs are dense, in column-major order, with the shapes of the in-memory function.
    """

    def __init__(self, library: Path, name: str, real: str = "double"):
        self.lib = ctypes.CDLL(str(library))
        self.name = name
        self.real_t = ctypes.c_float if real == "float" else ctypes.c_double
        self.np_real = np.float32 if real == "float" else np.float64
        int_t = ctypes.c_longlong  # casadi_int: long long int unless overridden at generation
        lib = self.lib
        for suffix, restype in (("_n_in", int_t), ("_n_out", int_t)):
            getattr(lib, name + suffix).restype = restype
        self.n_in, self.n_out = int(getattr(lib, name + "_n_in")()), int(getattr(lib, name + "_n_out")())
        sizes = [int_t() for _ in range(4)]
        work = getattr(lib, name + "_work")
        work.argtypes = [ctypes.POINTER(int_t)] * 4
        if work(*[ctypes.byref(s) for s in sizes]):
            raise SpinoptError(f"{library}: {name}_work failed")
        self.sz_arg, self.sz_res, self.sz_iw, self.sz_w = (int(s.value) for s in sizes)
        sparsity = getattr(lib, name + "_sparsity_out")
        sparsity.restype = ctypes.POINTER(int_t)
        sparsity.argtypes = [int_t]
        self.out_shapes = []
        for i in range(self.n_out):
            sp = sparsity(i)
            nrow, ncol = sp[0], sp[1]
            self.out_shapes.append((int(nrow), int(ncol)))
        fn = getattr(lib, name)
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.POINTER(ctypes.POINTER(self.real_t)), ctypes.POINTER(ctypes.POINTER(self.real_t)),
                       ctypes.POINTER(int_t), ctypes.POINTER(self.real_t), ctypes.c_int]
        self.fn = fn
        self.int_t = int_t
        self.checkout = getattr(lib, name + "_checkout")
        self.checkout.restype = ctypes.c_int
        self.release = getattr(lib, name + "_release")
        self.release.argtypes = [ctypes.c_int]

    def __call__(self, args) -> list[np.ndarray]:
        ptr = ctypes.POINTER(self.real_t)
        ins = [np.ascontiguousarray(np.asarray(a, dtype=float).ravel(order="F"), dtype=self.np_real) for a in args]
        outs = [np.zeros(r * c, dtype=self.np_real) for r, c in self.out_shapes]
        arg = (ptr * max(self.sz_arg, 1))(*[a.ctypes.data_as(ptr) for a in ins])
        res = (ptr * max(self.sz_res, 1))(*[o.ctypes.data_as(ptr) for o in outs])
        iw = (self.int_t * max(self.sz_iw, 1))()
        w = (self.real_t * max(self.sz_w, 1))()
        mem = self.checkout()
        try:
            if self.fn(arg, res, iw, w, mem):
                raise SpinoptError(f"{self.name}: the generated function returned an error")
        finally:
            self.release(mem)
        return [o.astype(float).reshape((r, c), order="F") for o, (r, c) in zip(outs, self.out_shapes)]


