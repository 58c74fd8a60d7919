"""Verification of a design on the 6-DOF: each disturbance alone, and an azimuth search.

A design is always re-simulated: each disturbance is simulated alone on the 6-DOF at its design
magnitude, ``sigma_i``; the 6-DOF worst case is ``sum sigma_i`` (exact in the linear regime) and,
for the reported point, a search over the relative azimuths of all disturbances together.
"""

from __future__ import annotations

import math

import numpy as np

from ..models import sixdof_error
from ..backend import Backend, resolve
from ..models.sixdof import reference_velocity, sixdof_model
from ..options import SIXDOF_METHOD
from ..problem import Problem
from ..vehicle import DISTURBANCE_NAMES, Disturbance, Disturbances
from .gains import N_DIST

# The azimuth search (SixDofCheck.azimuth_search): first step, tolerance [rad], iteration cap
SEARCH_STEP = 0.3
SEARCH_XTOL = 1e-4
SEARCH_MAX_ITERATIONS = 200


class SixDofCheck:
    """Single-disturbance burns and azimuth searches on the compiled 6-DOF (batched).

    ``backend`` (``spinopt.Backend``) as for ``SixDof.build``: with ``background=True`` (the
    command line) a cold cache runs CasADi's virtual machine while the native code builds for the
    next run (a design checks about a hundred burns, a few tenths of a second either way).
    ``compile`` is its deprecated form.
    """

    def __init__(self, problem: Problem, backend: Backend | None = None, *, compile=None):
        self.problem = problem
        self.backend = resolve(backend, compile, where="SixDofCheck")
        self.sim = sixdof_model(problem.vehicle, tuple(problem.gravity), self.backend, SIXDOF_METHOD)
        self.reference = reference_velocity(problem.vehicle, problem.gravity)
        self.burns = 0
        self.worst_error: tuple[float, float] | None = None  # (estimate [rad], relative)

    def _burn(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Deviation of the burnout velocity from the undisturbed one, (vy + i vz) / |v_u| [rad]
        to first order, and sigma [rad], for parameter rows (n, 9)."""
        out = self.sim.batch(rows, bucket=False, threads=self.backend.threads)  # each at its own count
        self.burns += len(rows)
        worst = sixdof_error.worst(out.sigma, out.error)
        if worst is not None and (self.worst_error is None or worst[1] > self.worst_error[1]):
            self.worst_error = worst
        ref = np.array(self.reference).ravel()
        dv = out.xf[:, 3:6] - ref
        return (dv[:, 1] + 1j * dv[:, 2]) / float(np.linalg.norm(ref)), out.sigma

    def alone(self, spin: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-disturbance burnout deviation [complex] and sigma [rad], each alone at azimuth 0."""
        ys, sig = np.zeros(N_DIST, complex), np.zeros(N_DIST)
        active = [i for i in range(N_DIST) if x[i] > 0]
        if active:
            rows = np.array([Disturbances().only(DISTURBANCE_NAMES[i], float(x[i]), 0.0).params(spin)
                             for i in active])
            ys[active], sig[active] = self._burn(rows)
        return ys, sig

    def together(self, spin: float, x: np.ndarray, azimuths: np.ndarray) -> float:
        return float(self.together_rows(spin, x, np.atleast_2d(azimuths))[0])

    def together_rows(self, spin: float, x: np.ndarray, azimuths: np.ndarray) -> np.ndarray:
        """6-DOF sigma [rad] with every disturbance at its magnitude ``x`` and each row of
        ``azimuths`` (n, 4) [rad], in one batched call."""
        rows = np.array([Disturbances(**{n: Disturbance(float(x[i]), float(az[i]))
                                         for i, n in enumerate(DISTURBANCE_NAMES)}).params(spin)
                         for az in azimuths])
        return self._burn(rows)[1]

    def azimuth_search(self, spin: float, x: np.ndarray, ys: np.ndarray, starts: int = 3,
                       seed: int = 0) -> tuple[float, np.ndarray]:
        """Largest 6-DOF sigma over the relative azimuths [rad], and the azimuths.

        A compass search (Kolda, Lewis and Torczon, SIAM Review 45(3), 2003) from the azimuths
        that line up the single-disturbance responses (the linear-regime worst case) and from
        ``starts - 1`` random ones: each start tries a step of ``SEARCH_STEP`` along every axis
        both ways, moves to the best improvement or halves its step, down to ``SEARCH_XTOL``.
        All starts' trial points go through one batched 6-DOF call per iteration; near the
        maximum sigma is quadratic in the azimuths, so the 1e-4 rad tolerance leaves it about 1e-8
        of itself below the local maximum. (It replaces SciPy's Nelder-Mead, one burn a call, whose
        package import alone took 0.4 s of every design.) Without gravity a common rotation of
        all azimuths only rotates Y, so the first active disturbance stays at azimuth 0."""
        active = np.nonzero(x > 0)[0]
        if len(active) == 0:
            return 0.0, np.zeros(N_DIST)
        gravity_free = not any(self.problem.gravity)
        movable = active[1:] if gravity_free else active
        aligned = np.zeros(N_DIST)
        aligned[active] = -np.angle(ys[active]) + (np.angle(ys[active[0]]) if gravity_free else 0.0)
        if len(movable) == 0:
            return self.together(spin, x, aligned), aligned

        def full(theta: np.ndarray) -> np.ndarray:  # (k, movable) -> (k, 4)
            az = np.repeat(aligned[None], len(theta), axis=0)
            az[:, movable] = theta
            return az

        m = len(movable)
        rng = np.random.default_rng(seed)
        points = np.vstack([aligned[movable]] + [rng.uniform(-math.pi, math.pi, m)
                                                 for _ in range(starts - 1)])
        values = self.together_rows(spin, x, full(points))
        step = np.full(len(points), SEARCH_STEP)
        directions = np.vstack([np.eye(m), -np.eye(m)])
        for _ in range(SEARCH_MAX_ITERATIONS):
            live = np.flatnonzero(step > SEARCH_XTOL)
            if len(live) == 0:
                break
            trial = points[live, None, :] + step[live, None, None] * directions[None]
            tried = self.together_rows(spin, x, full(trial.reshape(-1, m))).reshape(len(live), -1)
            k = np.argmax(tried, axis=1)
            best = tried[np.arange(len(live)), k]
            better = best > values[live]
            moved = live[better]
            points[moved] = trial[better, k[better]]
            values[moved] = best[better]
            step[live[~better]] *= 0.5
        i = int(np.argmax(values))
        return float(values[i]), full(points[i:i + 1])[0]
