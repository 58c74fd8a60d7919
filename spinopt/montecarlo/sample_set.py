"""A fixed set of Monte Carlo samples and the linear surrogate on them: the Monte Carlo's public
API for callers that evaluate the same samples many times (the probabilistic design's common
random numbers).

``SampleSet(problem, n, seed, spin_range)`` draws samples ``0 .. n - 1`` exactly as a Monte Carlo
run of that seed does (``sampling``: sample ``i`` from its own counter block), so a 6-DOF Monte
Carlo with the same seed and ``samples=n`` runs these very samples. ``linear_sigma(spin)`` is
every sample's linear-surrogate sigma at a nominal spin (``models.surrogate.GainTable.sigma``, the
same arithmetic as a Monte Carlo's ``linear_sigma`` column), ``physical(factors)`` which samples
pass the physical screen with their magnitudes scaled, ``validity_share(spin)`` the share outside
the linear model's validity.
"""

from __future__ import annotations

import numpy as np

from ..models.surrogate import GainTable
from .engine import surrogate_table
from ..options import DEFAULT_CHUNK_SIZE
from ..problem import Problem
from .cost import check_run_size
from .sampling import Inputs, Sampler, screen


class SampleSet:
    """Samples ``0 .. n - 1`` of ``problem``'s dispersions with ``seed`` [SI], for nominal spins
    within ``spin_range`` (low, high) [rad/s]: the linear surrogate's gain table covers every spin
    the samples can take there (the spin factor's extremes, ``Distribution.extremes``).

    ``argument``: the key or argument that gave ``n`` (``(path or None, name)``), named when the
    samples would not fit in memory (``cost.check_run_size``, as a 6-DOF Monte Carlo of ``n``).
    """

    def __init__(self, problem: Problem, n: int, seed: int, spin_range: tuple[float, float], *,
                 argument: tuple[str | None, str] = (None, "samples"), key: str = "design.spin_rate_range"):
        self.check_size(n, argument)
        self.problem = problem
        self.n, self.seed = int(n), int(seed)
        self.sampler = Sampler(problem, seed)
        self.inputs: Inputs = self.sampler.draw(0, self.n)
        self.spin_dispersed = problem.dispersions.spin_rate is not None or bool(problem.dispersions.vehicle_names)
        self.key = key
        self.table = None
        if self.spin_dispersed:
            self.table = surrogate_table(problem, spin_range, tilt=False, key=key)
        self._at_spin: dict[float, GainTable] = {}
        self._physical = None  # the screen of the samples as drawn, computed once

    @staticmethod
    def check_size(n: int, argument: tuple[str | None, str] = (None, "samples")) -> None:
        """Refuse ``n`` samples that would not fit in memory, as a 6-DOF Monte Carlo of them
        (``cost.check_run_size``), naming ``argument``."""
        check_run_size(model="sixdof", samples=int(n), chunk_size=DEFAULT_CHUNK_SIZE["sixdof"], threads=1,
                       workers=None, local_cluster=False, sensitivity_runs=0, linear_samples=0,
                       names={"samples": argument})

    def _table(self, spin: float) -> GainTable:
        """The gains for nominal spin ``spin``: the spin range's table, or (spin not dispersed)
        the gains at that one spin, computed once each."""
        if self.spin_dispersed:
            return self.table
        if spin not in self._at_spin:
            self._at_spin[spin] = GainTable.build(self.problem.vehicle, self.problem.gravity, spin, spin,
                                                  tilt=False, path=self.problem.path, key=self.key)
        return self._at_spin[spin]

    def physical(self, factors: np.ndarray | None = None) -> tuple[np.ndarray, Inputs]:
        """The indices of the samples that pass the physical screen (``sampling.screen``) with
        magnitudes times ``factors`` (4,) (None: as drawn), and those inputs."""
        if factors is None:
            if self._physical is None:
                rows = np.flatnonzero(screen(self.problem.vehicle, self.inputs) == 0)
                self._physical = (rows, self.inputs, self.inputs if len(rows) == self.n else self.inputs.take(rows))
            return self._physical[:2]
        inputs = self.inputs.with_magnitude_factors(factors)
        return np.flatnonzero(screen(self.problem.vehicle, inputs) == 0), inputs

    def linear_sigma(self, spin: float, factors: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The screened samples (their indices) and their linear-surrogate sigma [rad] at nominal
        spin ``spin`` [rad/s], magnitudes times ``factors``."""
        rows, inputs = self.physical(factors)
        sub = self._physical[2] if factors is None else inputs.take(rows)
        return rows, self._table(spin).sigma(sub.magnitudes, sub.azimuths, sub.spin_rates(spin), sub.scales)

    def validity_share(self, spin: float, factors: np.ndarray | None = None) -> float:
        """Share of the screened samples outside the linear model's validity (tier > 0 by the
        peak-tilt bound, ``GainTable.validity``) at nominal spin ``spin``."""
        rows, inputs = self.physical(factors)
        sub = inputs.take(rows)
        table = surrogate_table(self.problem, (spin, spin), key=self.key)
        tiers = table.evaluate(sub.magnitudes, sub.azimuths, sub.spin_rates(spin), sub.scales)["tier"]
        return float(np.count_nonzero(tiers > 0)) / max(1, len(tiers))


__all__ = ["SampleSet"]
