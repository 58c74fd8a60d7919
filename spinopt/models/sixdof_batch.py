"""The run loops of the 6-DOF: many burns at once (``batch``) and one recorded burn (``record``).

``BurnLoops`` is mixed into ``models.sixdof.SixDof``: its loops run that model's burn functions
(``sample_burn``, ``lane_burn``, the one-step ``step``) whichever the field and whichever the
start, the ignition being one more per-sample input (``ORBIT_INPUTS``) that is absent for a burn
from the origin. A batch groups the samples by step count, maps each group over threads in chunks
of ``BATCH_CHUNK`` (several samples side by side in SIMD lanes where there is lane code) and keeps
the mapped functions; a recording steps one at a time through a mapaccum in bounded calls.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..checks import check_whole_number
from .sixdof_blocks import BATCH_CHUNK
from .sixdof_equations import N_PARAMS, N_SCALES, N_STATES, NOMINAL_SCALES, SCALE_INDEX
from .sixdof_error import sigma_error
from .sixdof_fields import N_IGNITION
from .sixdof_schedule import BLOCK_STEPS, _as_rows, _bucket, _round_steps, steps_for_burn

# The most states a recorded trajectory keeps (14 floats each, about 30 MB): longer burns are
# recorded every few steps.
MAX_RECORDED_STEPS = 250_000
RECORD_CHUNK = 4096  # recorded points a call of SixDof.record's accumulator
NEEDS_IGNITION = ("in a field of position sigma is measured from the undisturbed burn from an "
                  "ignition state: give ignition= (sixdof_fields.IGNITION_NAMES)")


@dataclass
class Batch:
    """Burnout of many samples: ``xf`` (n, 13) [SI; inertial from an ignition], ``sigma`` (n,)
    [rad], the resolution each ran at (``steps``: the uniform step count its schedule refines,
    ``SixDof.schedule``), the SIMD lanes used (1: scalar code), the wall time [s], the estimate
    of each sigma's integration error (``error`` [rad], ``sixdof_error``; rk4 by step doubling,
    NaN when not asked for), the steps each burn took (``steps_taken``) and, from an ignition,
    each sample's undisturbed burnout state ``reference`` (n, 6) [m, m/s, inertial] sigma was
    measured from."""

    xf: np.ndarray
    sigma: np.ndarray
    steps: np.ndarray
    lanes: int
    seconds: float
    error: np.ndarray | None = None
    steps_taken: np.ndarray | None = None
    reference: np.ndarray | None = None





class BurnLoops:
    """The run loops of a 6-DOF (module notes), over the burn functions of the model they are
    mixed into (``SixDof``: ``field``, ``vehicle``, ``method``, ``backend``, ``step``,
    ``schedule``, ``lanes``, ``sample_burn``, ``lane_burn``, ``start``, ``orbit_inputs``,
    ``error_states``, ``_outputs`` and the memo ``_burns``)."""

    def steps(self, params, scales=None, steps_per_revolution: int | None = None) -> np.ndarray:
        """Step counts of this method for rows of ``params`` and ``scales`` (``steps_for_burn``)."""
        return steps_for_burn(self.vehicle, params, scales, method=self.method,
                              steps_per_revolution=steps_per_revolution)

    def batch(self, params, scales=None, *, ignition=None, threads: int | None = None,
              steps_per_revolution: int | None = None, n_steps: int | None = None,
              lanes: bool = True, bucket: bool = True, error: bool = True) -> Batch:
        """Burn every row of ``params`` (n, 9) with the matching row of ``scales`` (n, 7).

        ``ignition``: the ignition rows (n, 10) or one row for all (``IGNITION_NAMES``; needed in
        a field of position): the undisturbed burns first (``reference``: one for rows all
        alike, else one a sample), then the disturbed ones from them, sigma from each sample's
        own. Each sample gets ``steps_for_burn`` steps rounded up to one of a few counts (at
        most 1/16 more); each count is one ``Function.map(k, "thread", threads)`` call per
        ``BATCH_CHUNK`` samples (``threads`` default: the backend's), over ``lane_burn``
        (``lanes()`` samples side by side; a short last group is padded by repeating a sample)
        or, with ``lanes=False`` or without lane code, ``sample_burn``. ``n_steps`` forces one
        count for all; ``bucket=False`` runs each sample at exactly its own count (as
        ``simulate`` would), in as many calls as there are distinct counts. ``error``: for rk4,
        estimate each sigma's error by step doubling (a second batch at half the resolution);
        dp5_nonrolling always carries its embedded estimate.
        """
        start = time.perf_counter()
        threads = self.backend.threads if threads is None else int(threads)
        p = _as_rows(params, N_PARAMS, "params")
        s = _as_rows(NOMINAL_SCALES if scales is None else scales, N_SCALES, "scales")
        s = np.repeat(s, len(p), axis=0) if len(s) == 1 else s
        if len(s) != len(p):
            raise ValueError(f"params has {len(p)} rows but scales has {len(s)}")
        orbit = ref = None
        if ignition is not None:
            g = _as_rows(ignition, N_IGNITION, "ignition")
            g = np.repeat(g, len(p), axis=0) if len(g) == 1 else g
            if len(g) != len(p):
                raise ValueError(f"params has {len(p)} rows but ignition has {len(g)}")
            orbit, ref = self.orbit_inputs(s, g, threads=threads)
        elif not self.field.uniform:
            raise ValueError(NEEDS_IGNITION)
        if n_steps is None:
            steps = self.steps(p, s, steps_per_revolution)
            steps = np.array([_bucket(n) for n in steps]) if bucket else steps
        else:
            steps = np.full(len(p), int(n_steps))
        width = self.lanes() if lanes else 1
        xf, sigma, err = self._run(p, s, orbit, steps, threads, width)
        if not self.error_states:
            err = np.full(len(p), np.nan)
            if error:  # step doubling: the same burns at half the resolution, RK4's 4th order
                coarse = np.array([_round_steps(n / 2, BLOCK_STEPS) for n in steps])
                ratio = (np.array([self.schedule(int(n)).steps for n in steps]) /
                         np.array([self.schedule(int(n)).steps for n in coarse]))
                err = np.abs(sigma - self._run(p, s, orbit, coarse, threads, width)[1]) / (ratio**4 - 1.0)
        taken = np.array([self.schedule(int(n)).steps for n in steps])
        return Batch(xf, sigma, steps, width, time.perf_counter() - start, err, taken, ref)

    def _run(self, p, s, orbit, steps, threads, width):
        xf = np.empty((len(p), N_STATES))
        sigma, err = np.empty(len(p)), np.empty(len(p))
        ignition = orbit is not None
        for n in np.unique(steps):
            group = np.flatnonzero(steps == n)
            for rows in np.array_split(group, -(-len(group) // BATCH_CHUNK)):
                padded = np.concatenate([rows, np.full(-len(rows) % width, rows[-1])])
                inputs = [p[padded].T, s[padded].T] + ([orbit[padded].T] if ignition else [])
                out_x, out_s, out_e = self._mapped(int(n), len(padded) // width, threads, width, ignition)(*inputs)
                xf[rows] = np.array(out_x).T[:len(rows)]
                sigma[rows] = np.array(out_s).ravel()[:len(rows)]
                err[rows] = np.array(out_e).ravel()[:len(rows)]
        return xf, sigma, err

    def _mapped(self, n_steps: int, count: int, threads: int, width: int, ignition: bool) -> ca.Function:
        # Kept: a mapped function allocates its work memory on its first call, which costs about
        # as much as the burns themselves (measured: 23 ms against 11 ms for 128 burns).
        key = ("map", n_steps, count, threads, width, ignition)
        if key not in self._burns:
            if len(self._burns) > 256:  # many sizes seen: start again rather than grow
                for k in [k for k in self._burns if isinstance(k, tuple)]:
                    del self._burns[k]
            burn = self.lane_burn(n_steps, ignition) if width > 1 else self.sample_burn(n_steps, ignition)
            self._burns[key] = burn.map(count, "thread", threads)
        return self._burns[key]

    def record(self, params, n_steps: int, scales=None, *, ignition=None, every: int = 1,
               with_error: bool = False, progress=None) -> tuple:
        """Time [s] and states (13, k) of the burn at ``n_steps`` (``schedule``), from the origin or
        from ``ignition`` (``IGNITION_NAMES``; inertial states), recorded every ``every`` steps
        of each run and at every run's end; ``with_error``: also the estimate of sigma's
        integration error at burnout [rad] (NaN for rk4, ``sixdof_error``);
        ``progress(done, total)`` in steps after each call of the recorder.

        Steps one at a time: for ``dp5_nonrolling`` the nutation axes then roll at the rate of each
        step's middle rather than the block's, so the burnout differs from ``burn``'s at the
        method's truncation error (measured 1e-11 relative in sigma on the Scout-like stage, 1e-8 on
        the spherical motor), not at rounding as for ``rk4``.
        """
        every = check_whole_number(every, "every", 1)
        if ignition is None:
            scales = ca.DM(NOMINAL_SCALES if scales is None else scales)
            x0 = np.array(self.start(ca.DM(params), scales)).ravel()
        else:
            scales = ca.DM(np.asarray(NOMINAL_SCALES if scales is None else scales, dtype=float).ravel())
            ignition = np.asarray(ignition, dtype=float).ravel()
            x0 = np.array(self.start(ca.DM(params), scales, ca.DM(ignition))).ravel()
        xt = self._record_from(x0, params, n_steps, scales, every, progress)
        if not with_error:
            return xt[N_STATES], xt[:N_STATES]
        return xt[N_STATES], xt[:N_STATES], self._record_error(xt[:, -1], params, n_steps, scales, ignition)

    def _record_from(self, x0, params, n_steps: int, scales, every: int, progress=None) -> np.ndarray:
        """``[x; t; e]`` (columns) of ``record`` from the state ``x0``, every ``every`` steps."""
        time_scale = float(scales[SCALE_INDEX["burn_time"]])
        # In calls of at most RECORD_CHUNK recorded points, each starting where the last ended
        # (the same operations in the same order): a mapaccum's work memory grows with its length,
        # and one call over a 1.4e7-step recording took more than 6 GB.
        x = np.concatenate([x0, np.zeros(1 + self.error_states)])
        parts = [x[:, None]]
        runs = self.schedule(n_steps).runs
        total, finished = sum(n for n, _ in runs), 0
        for n, h in runs:
            count, rest = divmod(n, every)
            for size, number in ((every, count), (rest, 1)):
                if not (size and number):
                    continue
                step = self.step if size == 1 else self.step.fold(size)
                for done in range(0, number, RECORD_CHUNK):
                    k = min(RECORD_CHUNK, number - done)
                    xt = np.array(self._recorder(step, size, k)(x, time_scale * h, ca.DM(params), scales))
                    parts.append(xt)
                    x = xt[:, -1]
                    finished += k * size
                    if progress is not None:
                        progress(finished, total)
        return np.hstack(parts)

    def _record_error(self, xf, params, n_steps, scales, ignition):
        """The estimate of sigma's integration error at the recorded burnout ``xf`` ([x; t; e])."""
        if ignition is not None:  # with the undisturbed velocity from the ignition, as batch
            orbit, _ = self.orbit_inputs(np.array(scales).ravel()[None, :], ignition[None, :])
            return float(self._outputs(ca.DM(xf), scales, n_steps, ca.DM(orbit[0]))[2])
        error = math.nan
        if self.error_states:
            sigma = float(self._outputs(ca.DM(xf), ca.DM(scales), n_steps)[1])
            time_scale = float(scales[SCALE_INDEX["burn_time"]])
            error = float(sigma_error(ca.DM(xf[N_STATES + 1:]), ca.DM(xf[:N_STATES]),
                                      time_scale * self.vehicle.burn_time, self.gravity))
            error += self.schedule(n_steps).kink_allowance * abs(sigma)
        return error

    def _recorder(self, step: ca.Function, every: int, count: int) -> ca.Function:
        key = ("record", every, count)
        if key not in self._burns:
            self._burns[key] = step.mapaccum(count)
        return self._burns[key]
