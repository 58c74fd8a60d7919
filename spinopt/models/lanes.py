"""C for one CasADi SX function evaluated on several samples side by side (SIMD lanes).

CasADi generates scalar C, one value per operation, and a C compiler does not vectorise that
straight-line code. This module writes the same instruction sequence (``Function.instruction_*``)
with GCC/Clang vector types (``__attribute__((vector_size))``), so each operation acts on ``lanes``
samples in one SIMD register: the 6-DOF block for 4 samples costs about what it costs for one
(bench/bench_sixdof.py). Functions without a vector form (trigonometry, comparisons, ``fmax``) run
lane by lane; in the 6-DOF block they are a few per block. The square root (a few a stage in
the orbit-aware burn's field) has one on x86 (``SQRT_SOURCE``: the SSE2/AVX/AVX-512 square-root
instructions, correctly rounded as the C library's ``sqrt``, so the lanes' results are the
scalar code's), and runs lane by lane elsewhere.

Layout: every input and output is a dense column with its elements interleaved by lane: element
``i`` of sample ``l`` at ``i * lanes + l`` (``interleave``, ``deinterleave``). The generated function
follows CasADi's external-function API (``casadi.external`` loads it; ``fold`` and ``map`` work).
"""

from __future__ import annotations

import casadi as ca

_OPS = {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}
_VECTOR_BINARY = {"OP_ADD": "+", "OP_SUB": "-", "OP_MUL": "*", "OP_DIV": "/"}
_LANE_UNARY = {"OP_SIN": "sin", "OP_COS": "cos", "OP_TAN": "tan", "OP_EXP": "exp",
               "OP_LOG": "log", "OP_FABS": "fabs", "OP_ATAN": "atan", "OP_ASIN": "asin", "OP_ACOS": "acos"}
_LANE_BINARY = {"OP_FMAX": "fmax", "OP_FMIN": "fmin", "OP_ATAN2": "atan2", "OP_POW": "pow",
                "OP_CONSTPOW": "pow"}
_LANE_COMPARE = {"OP_LE": "<=", "OP_LT": "<", "OP_EQ": "==", "OP_NE": "!="}
# The square root of a whole vector: the widest x86 square-root instruction the compiler flags
# allow, on as many chunks as the vector holds (IEEE 754 correctly rounded, as sqrt() is), else
# lane by lane. Emitted only into functions that take a square root.
SQRT_SOURCE = """#if defined(__SSE2__)
#include <immintrin.h>
#endif
static inline vd spinopt_vsqrt(vd x) {
  unsigned k;
#if defined(__AVX512F__)
  if (sizeof(vd) % 64 == 0) {
    for (k = 0; k < sizeof(vd); k += 64) { __m512d v; memcpy(&v, (char*)&x + k, 64);
      v = _mm512_sqrt_pd(v); memcpy((char*)&x + k, &v, 64); }
    return x;
  }
#endif
#if defined(__AVX__)
  if (sizeof(vd) % 32 == 0) {
    for (k = 0; k < sizeof(vd); k += 32) { __m256d v; memcpy(&v, (char*)&x + k, 32);
      v = _mm256_sqrt_pd(v); memcpy((char*)&x + k, &v, 32); }
    return x;
  }
#endif
#if defined(__SSE2__)
  if (sizeof(vd) % 16 == 0) {
    for (k = 0; k < sizeof(vd); k += 16) { __m128d v; memcpy(&v, (char*)&x + k, 16);
      v = _mm_sqrt_pd(v); memcpy((char*)&x + k, &v, 16); }
    return x;
  }
#endif
  for (k = 0; k < sizeof(vd) / sizeof(double); ++k) x[k] = sqrt(x[k]);
  return x;
}"""


def lanes_source(f: ca.Function, lanes: int, name: str) -> str:
    """C source of ``name``: ``f`` (an SXFunction with dense inputs and outputs) on ``lanes`` samples.

    Raises ``ValueError`` for an operation it has no C form for (the caller falls back to scalar code).
    """
    if not f.is_a("SXFunction"):
        raise ValueError(f"{f.name()} is not an SX function")
    for io, n, sp in (("input", f.n_in(), f.sparsity_in), ("output", f.n_out(), f.sparsity_out)):
        for i in range(n):
            if not sp(i).is_dense():
                raise ValueError(f"{f.name()}: {io} {i} is not dense")
    out = ["#include <math.h>", "#include <string.h>", "typedef long long casadi_int;",
           f"typedef double vd __attribute__((vector_size({8 * lanes})));"]
    if any(_OPS[f.instruction_id(j)] == "OP_SQRT" for j in range(f.n_instructions())):
        out.append(SQRT_SOURCE)
    for io, n, nnz in (("in", f.n_in(), f.nnz_in), ("out", f.n_out(), f.nnz_out)):
        for i in range(n):
            m = nnz(i) * lanes
            out.append(f"static const casadi_int {name}_s{io}{i}[] = {{{m}, 1, 0, {m}, "
                       + ", ".join(map(str, range(m))) + "};")
    out.append(f"int {name}(const double** arg, double** res, casadi_int* iw, double* w, int mem) {{")
    out.append("  vd " + ", ".join(f"w{i}" for i in range(f.sz_w())) + ";")
    out.append("  int l;")
    for j in range(f.n_instructions()):
        op = _OPS[f.instruction_id(j)]
        a, o = f.instruction_input(j), f.instruction_output(j)
        lane = f"  for (l = 0; l < {lanes}; ++l) w{o[0]}[l] = "
        if op == "OP_INPUT":
            out.append(f"  memcpy(&w{o[0]}, arg[{a[0]}] + {a[1] * lanes}, sizeof(vd));")
        elif op == "OP_OUTPUT":
            out.append(f"  if (res[{o[0]}]) memcpy(res[{o[0]}] + {o[1] * lanes}, &w{a[0]}, sizeof(vd));")
        elif op == "OP_CONST":
            out.append(f"  w{o[0]} = (vd){{0}} + {float(f.instruction_constant(j))!r};")
        elif op in _VECTOR_BINARY:
            out.append(f"  w{o[0]} = w{a[0]} {_VECTOR_BINARY[op]} w{a[1]};")
        elif op == "OP_NEG":
            out.append(f"  w{o[0]} = -w{a[0]};")
        elif op == "OP_SQ":
            out.append(f"  w{o[0]} = w{a[0]} * w{a[0]};")
        elif op == "OP_TWICE":
            out.append(f"  w{o[0]} = w{a[0]} + w{a[0]};")
        elif op == "OP_INV":
            out.append(f"  w{o[0]} = 1.0 / w{a[0]};")
        elif op == "OP_SQRT":
            out.append(f"  w{o[0]} = spinopt_vsqrt(w{a[0]});")
        elif op in _LANE_UNARY:
            out.append(lane + f"{_LANE_UNARY[op]}(w{a[0]}[l]);")
        elif op in _LANE_BINARY:
            out.append(lane + f"{_LANE_BINARY[op]}(w{a[0]}[l], w{a[1]}[l]);")
        elif op in _LANE_COMPARE:
            out.append(lane + f"w{a[0]}[l] {_LANE_COMPARE[op]} w{a[1]}[l];")
        elif op == "OP_IF_ELSE_ZERO":
            out.append(lane + f"w{a[0]}[l] ? w{a[1]}[l] : 0.0;")
        else:
            raise ValueError(f"{f.name()}: no lane form for CasADi operation {op}")
    out.append("  return 0;\n}")
    out.append(f"casadi_int {name}_n_in(void) {{ return {f.n_in()}; }}")
    out.append(f"casadi_int {name}_n_out(void) {{ return {f.n_out()}; }}")
    for io, n in (("in", f.n_in()), ("out", f.n_out())):
        cases = " ".join(f"case {i}: return {name}_s{io}{i};" for i in range(n))
        out.append(f"const casadi_int* {name}_sparsity_{io}(casadi_int i) {{ switch (i) {{ {cases} "
                   "default: return 0; } }")
    out.append(f"int {name}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, "
               "casadi_int* sz_w) { "
               f"if (sz_arg) *sz_arg = {f.n_in()}; if (sz_res) *sz_res = {f.n_out()}; "
               "if (sz_iw) *sz_iw = 0; if (sz_w) *sz_w = 0; return 0; }")
    return "\n".join(out) + "\n"


def interleave(m):
    """(n, lanes) CasADi matrix, one sample a column -> (n * lanes, 1), interleaved by lane."""
    return ca.reshape(m.T, m.numel(), 1)


def deinterleave(v, lanes: int):
    """Inverse of ``interleave``: (n * lanes, 1) -> (n, lanes)."""
    return ca.reshape(v, lanes, v.numel() // lanes).T
