"""An estimate of the integration error of sigma, carried through a fixed-step burn.

Dormand-Prince 5 has an embedded fourth-order solution on the same stages (and the stage at the
step's end, the next step's first): their difference ``e`` estimates the local error of the
fourth-order solution, and so bounds the fifth-order one's at the steps the 6-DOF takes. Each
step's ``e`` is carried to burnout by how the motion propagates it (docs/models.md, the error
estimate), to first order:

- a velocity error stays as it is: nothing in the equations depends on the velocity;
- an attitude error, a small rotation ``dtheta`` of the body, rotates everything the thrust adds
  afterwards (the rotational motion does not depend on the attitude, and the thrust is fixed in
  the body): ``dv = dtheta x (V_T(t_b) - V_T(t))``, ``V_T = v - g t`` the velocity the thrust
  gave. Summed over steps this is ``A x V_T(t_b) - B`` with ``A = sum dtheta`` and
  ``B = sum dtheta x V_T(t)``, both accumulated in the burn. A rotation about the roll axis
  moves the velocity at second order only, and is left out;
- a transverse rate error ``dw`` (complex, non-rolling axes) turns at the nutation rate ``n =
  (I_x/I) p0`` and tilts the body by ``dw (e^{i n tau} - 1) / (i n)``, whose mean, ``dw / (-i n)``,
  acts on the rest of the burn as an attitude error. Without spin it tilts the body by ``dw tau``,
  on average ``dw tau_rem / 2`` over the time ``tau_rem`` left; ``dw / (2 / tau_rem - i n)``
  joins both (jet damping, left out, would only shorten the tilt).

In a field that depends on position (``sixdof_fields.CentralField``) the velocity the
thrust gave is ``V_T = v - G``, ``G(t) = int_0^t g(r) dt`` the velocity gravity gave, which the
burn carries as ``N_FIELD`` more accumulators (the steps' own quadrature of g at their stages);
in a uniform field ``G = g t``. The field's gradient couples the errors further: a velocity or
position error moves the position, so the field, by ``(mu / r^3) tau^2`` relative over a time
``tau`` (1.2e-6 s^-2 at 700 km: 2e-3 over a 40 s burn), and this is left out, as jet damping is.

The burnout velocity error ``dv`` then bounds sigma's by ``|dv_perp| / |v|``, its part across the
velocity (a change of direction by that angle moves the angle from any fixed reference by at most
as much). Errors of opposite sign cancel in the sums as the true errors do, turn after turn of the
spin; the estimate is the fourth-order solution's error, so it exceeds the fifth-order one's, by
a factor that grows as the step shrinks (measured: 1 to 10 at the default 5 steps a revolution).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

# Accumulators in the burn's folded state after [x; t] (dp5_nonrolling): the velocity errors
# (3, reference axes), A (3) and B (3).
N_ERROR = 9
# More accumulators in a field of position (the orbit-aware burn): G, the velocity gravity gave
# (3, reference axes)
N_FIELD = 3
# The promised accuracy of sigma (docs/models.md): an estimate past TOLERANCE * max(sigma,
# SIGMA_FLOOR) warns. Below SIGMA_FLOOR [rad] (0.057 deg, a tenth of the smallest pointing
# tolerances in use) a relative error says nothing about the pointing, and sigma is held to an
# absolute TOLERANCE * SIGMA_FLOOR = 1e-7 rad (6e-6 deg) instead. (With a floor of 1e-6 rad the
# Monte Carlo example warned on 1 % of its samples, all with sigma near 0.01 deg, whose true
# errors, 3e-9 to 1e-8 rad against CVODES, were 3e-5 to 6e-5 of sigma.)
TOLERANCE = 1e-4
SIGMA_FLOOR = 1e-3


def block_terms(steps: list, h, spin, rate_b, time_left, impulse, quat, velocity, acc):
    """The accumulators after one block, from each step's ``(e_v, e_theta, e_w, turn)``.

    ``e_v`` (3, reference axes) and ``e_w`` (complex pair, frame B) are embedded differences,
    ``e_theta`` (pair) the embedded difference of the transverse rotation of frame A, ``turn`` the
    pair turning frame B into frame A at the step's end. ``spin``, ``rate_b``: the block's frame
    rates; ``time_left`` [s] from the block's middle to burnout; ``impulse``, ``quat``,
    ``velocity``: the velocity gravity gave (``g t`` in a uniform field, G in a field of position),
    frame A's quaternion and the velocity at the block's end; ``acc``: the accumulators before the
    block (``N_ERROR`` of them; the field's G is the caller's).
    """
    ev = [0.0, 0.0, 0.0]
    ty, tz, wy, wz = 0.0, 0.0, 0.0, 0.0
    for e_v, e_theta, e_w, turn in steps:
        ev = [a + b for a, b in zip(ev, e_v)]
        ty, tz = ty + e_theta[0], tz + e_theta[1]
        # the rate error in frame A (non-rolling axes)
        wy = wy + turn[0] * e_w[0] - turn[1] * e_w[1]
        wz = wz + turn[0] * e_w[1] + turn[1] * e_w[0]
    # mean tilt of a rate error: dw / (c - i n), c = 2 / tau_rem, n = p0 - rate_b
    c = 2.0 / time_left
    n = spin - rate_b
    k = 2.0 / (2.0 * (c * c + n * n))
    ty, tz = ty + k * (c * wy - n * wz), tz + k * (c * wz + n * wy)
    # frame A's rotation (0, ty, tz) into reference axes: R(q) u
    qw, qx, qy, qz = quat
    s = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
    cx, cy, cz = qy * tz - qz * ty, -qx * tz, qx * ty
    dx, dy, dz = qy * cz - qz * cy, qz * cx - qx * cz, qx * cy - qy * cx
    theta = (s * (qw * cx + dx), ty + s * (qw * cy + dy), tz + s * (qw * cz + dz))
    vt = [velocity[i] - impulse[i] for i in range(3)]
    cross = (theta[1] * vt[2] - theta[2] * vt[1], theta[2] * vt[0] - theta[0] * vt[2],
             theta[0] * vt[1] - theta[1] * vt[0])
    return ca.vertcat(*[acc[i] + ev[i] for i in range(3)], *[acc[3 + i] + theta[i] for i in range(3)],
                      *[acc[6 + i] + cross[i] for i in range(3)])


def sigma_error(acc, xf, burn_end, gravity, impulse=None):
    """The estimate of sigma's error at burnout [rad] from the accumulators ``acc`` (``N_ERROR``)
    and the burnout state ``xf`` at ``burn_end`` [s] (CasADi expressions); ``impulse``: in a field
    of position, the velocity gravity gave by burnout (G, its accumulators; ``gravity`` is then
    not used)."""
    v = xf[3:6]
    vt = v - ca.DM(gravity) * burn_end if impulse is None else v - impulse
    dv = acc[0:3] + ca.cross(acc[3:6], vt) - acc[6:9]
    vv = ca.sumsqr(v)
    across = dv - (ca.dot(dv, v) / vv) * v
    return ca.sqrt(ca.sumsqr(across) / vv)




def relative(sigma, error):
    """``error / max(|sigma|, SIGMA_FLOOR)``, the estimate relative to sigma with its floor
    (arrays or floats; NaN where there is no estimate); the promise is ``relative <= TOLERANCE``."""
    return np.asarray(error, dtype=float) / np.maximum(np.abs(np.asarray(sigma, dtype=float)), SIGMA_FLOOR)


def worst(sigma, error) -> tuple[float, float] | None:
    """``(error [rad], relative)`` of the sample whose relative estimate is largest, or None when
    no sample has an estimate."""
    rel = np.atleast_1d(relative(sigma, error))
    if not np.isfinite(rel).any():
        return None
    k = int(np.nanargmax(rel))
    return float(np.atleast_1d(error)[k]), float(rel[k])


def warning(sigma, error, where: str = "") -> str | None:
    """The warning when an estimate passes the promised accuracy (``TOLERANCE`` relative, an
    absolute ``TOLERANCE * SIGMA_FLOOR`` below ``SIGMA_FLOOR``), else None. ``where``: which
    samples, e.g. " at 3 of 60 spin rates"."""
    rel = np.atleast_1d(relative(sigma, error))
    bad = rel > TOLERANCE
    if not bad.any():
        return None
    err, rel_max = worst(sigma, error)
    return (f"the 6-DOF's integration-error estimate reaches {err:.2g} rad, {rel_max:.2g} of sigma"
            f"{where}, past the promised {TOLERANCE:g} relative (an absolute {TOLERANCE * SIGMA_FLOOR:g} "
            f"rad where sigma is below {SIGMA_FLOOR:g} rad): raise steps_per_revolution")
