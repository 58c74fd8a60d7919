"""spinopt.models.lanes: an SX function written for several samples side by side, against CasADi itself."""

import casadi as ca
import numpy as np
import pytest

from spinopt.native import DEFAULT_FLAGS, compile_source, find_compiler, simd_lanes
from spinopt.models.lanes import deinterleave, interleave, lanes_source

pytestmark = pytest.mark.skipif(find_compiler() is None, reason="needs a C compiler")


def _every_operation():
    """An SX function that uses each operation the lane code writes, on dense inputs."""
    x = ca.SX.sym("x", 3)
    y = ca.SX.sym("y")
    a = ca.sin(x[0]) * ca.cos(x[1]) + ca.tan(0.3 * x[2]) - x[0] / (2.0 + y * y)
    b = ca.fmax(x[1] - y, 0.0) + ca.fmin(x[2], y) + ca.if_else(x[0] >= y, 1.0, 0.0) * 2 * x[1]
    c = ca.if_else(x[2] < 0.5, x[0], 0.0) + (x[0] <= x[1]) + 1 / (3.0 + x[2] ** 2) - (-y)
    d = ca.sqrt(1.0 + x[0] ** 2) + ca.atan2(x[1], 1.5 + y) + ca.exp(-x[2] ** 2) + ca.fabs(x[1])
    return ca.Function("every_op", [x, y], [ca.vertcat(a, b), ca.vertcat(c, d, x[2])])


@pytest.mark.parametrize("lanes", sorted({2, simd_lanes()[0]}))
def test_lane_code_equals_casadi_sample_by_sample(lanes):
    """Independent method: the lane function, loaded with casadi.external, gives for every lane
    what CasADi's own evaluation of the SX function gives for that sample (to rounding: the C
    compiler may fuse multiply-adds)."""
    f = _every_operation()
    name = f"test_every_op_lanes{lanes}"
    library, warning = compile_source(lanes_source(f, lanes, name), name, [name],
                                      flags=DEFAULT_FLAGS + (simd_lanes()[1] if lanes > 2 else ()))
    assert warning is None
    g = ca.external(name, str(library))
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (3, lanes))
    y = rng.uniform(-1, 1, (1, lanes))
    out = g(np.array(interleave(ca.DM(x))), np.array(interleave(ca.DM(y))))
    for k, expected in enumerate(f.map(lanes)(x, y)):
        got = np.array(deinterleave(ca.DM(out[k]), lanes))
        assert got == pytest.approx(np.array(expected), rel=1e-14, abs=1e-15)


def test_unsupported_operation_is_refused():
    """An operation without a lane form raises, so the caller can fall back to scalar code."""
    x = ca.SX.sym("x")
    with pytest.raises(ValueError, match="no lane form"):
        lanes_source(ca.Function("f", [x], [ca.erf(x)]), 4, "f")


@pytest.mark.parametrize("lanes, flags", [(2, ()), (4, ("-mavx2",)), (8, simd_lanes()[1])])
def test_square_root_lanes_are_correctly_rounded(lanes, flags):
    """Oracle: IEEE 754 (the square root is correctly rounded). The vector square root of the
    lane code (SSE2, AVX or AVX-512 by the flags, lane by lane elsewhere) equals NumPy's sqrt bit
    for bit, so the orbit-aware burn's lanes give the scalar code's field."""
    if lanes == 8 and simd_lanes()[0] != 8:
        pytest.skip("this CPU has no AVX-512")
    x = ca.SX.sym("x")
    name = f"test_sqrt_lanes{lanes}"
    library, warning = compile_source(lanes_source(ca.Function("f", [x], [ca.sqrt(x)]), lanes, name), name, [name],
                                      flags=DEFAULT_FLAGS + tuple(flags))
    assert warning is None
    g = ca.external(name, str(library))
    rng = np.random.default_rng(1)
    values = np.concatenate([rng.uniform(0, 1, 400), 10.0 ** rng.uniform(-300, 300, 400), [0.0, 2.0, 5e13]])
    values = values[: len(values) // lanes * lanes]
    got = np.concatenate([np.array(g(values[k:k + lanes])).ravel() for k in range(0, len(values), lanes)])
    assert np.array_equal(got, np.sqrt(values))
