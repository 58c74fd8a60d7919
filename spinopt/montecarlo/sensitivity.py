"""Which input drives the spread of sigma: variance-based (Sobol') indices with grouped inputs, and
the linear surrogate's exact shares of ``E[sigma^2]``.

- :func:`saltelli_design` and :func:`sobol_group_indices`: Sobol' indices where a disturbance's
  magnitude and azimuth count as one input (a group), estimated by ``scipy.stats.sobol_indices``
  on a Saltelli design built here (SciPy has no groups; its estimator does not care how the
  ``f_AB`` matrices were made, so the groups become its "inputs").
- :func:`linear_sigma_shares`: each disturbance's exact share of ``E[sigma^2]`` under the linear
  surrogate.

References
----------
.. [1] A. Saltelli et al., "Variance based sensitivity analysis of model output. Design and
   estimator for the total sensitivity index", Comput. Phys. Commun. 181(2):259-270, 2010.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import check_fraction, check_whole_number
from ..errors import SpinoptError
from ..text import percent, percent_text
from .statistics import frozen_array

# --- variance-based sensitivity with grouped inputs --------------------------------------------

def _check_groups(groups: Mapping[str, Sequence[int]]
                  ) -> tuple[tuple[str, ...], tuple[tuple[int, ...], ...], int]:
    """Group names, their columns, and the number of columns, checked to partition 0..d-1."""
    if not isinstance(groups, Mapping) or len(groups) < 2:
        raise SpinoptError(
            "groups must map at least two group names to their input columns, e.g. "
            "{'thrust_misalignment': (0, 1), 'thrust_offset': (2, 3)}: with one group covering "
            "every input the indices are 1 by definition")
    owner: dict[int, str] = {}
    columns = []
    for name, cols in groups.items():
        try:
            cols = tuple(operator.index(j) for j in cols)
        except TypeError:
            raise SpinoptError(f"groups[{name!r}] must be a sequence of column indices, "
                               f"not {cols!r}") from None
        if not cols:
            raise SpinoptError(f"groups[{name!r}] is empty: a group needs at least one column")
        for j in cols:
            if j < 0:
                raise SpinoptError(f"groups[{name!r}]: column {j} is negative")
            if j in owner:
                raise SpinoptError(f"column {j} is in groups {owner[j]!r} and {name!r}: every "
                                   f"input column must be in exactly one group")
            owner[j] = name
        columns.append(cols)
    d = max(owner) + 1
    missing = sorted(set(range(d)) - set(owner))
    if missing:
        raise SpinoptError(f"columns {missing} belong to no group: every input column 0..{d - 1} "
                           f"must be in exactly one group")
    return tuple(str(k) for k in groups), tuple(columns), d


def _check_power_of_two(n: int, what: str) -> None:
    if n & (n - 1):
        lower = 1 << (n.bit_length() - 1)
        raise SpinoptError(
            f"{what} = {n} is not a power of two: scipy.stats.sobol_indices requires one (the "
            f"balance of Sobol' points); use {lower} or {2 * lower}")


@dataclass(frozen=True, repr=False, eq=False)
class SaltelliDesign:
    """The sample matrices of a Saltelli design on the unit hypercube, with grouped inputs.

    ``A`` and ``B`` are independent samples; ``AB[g]`` is ``A`` with the columns of group ``g``
    taken from ``B`` (Saltelli et al. 2010). Map the points through the input distributions
    (inverse CDFs), evaluate the model at every row, and pass the outputs to
    :func:`sobol_group_indices` (``split`` sorts them back from one stacked batch).

    Attributes
    ----------
    names : tuple of str
        Group names.
    columns : tuple of tuple of int
        Each group's input columns.
    A, B : ndarray, shape (n, d)
        Points in [0, 1]^d (read-only).
    AB : ndarray, shape (n_groups, n, d)
        ``AB[g] = A`` with the columns of group ``g`` from ``B`` (read-only).
    """

    names: tuple[str, ...]
    columns: tuple[tuple[int, ...], ...]
    A: np.ndarray
    B: np.ndarray
    AB: np.ndarray

    @property
    def n(self) -> int:
        """Rows of ``A`` (and ``B``, and each ``AB[g]``)."""
        return self.A.shape[0]

    @property
    def d(self) -> int:
        """Input columns."""
        return self.A.shape[1]

    def points(self) -> np.ndarray:
        """Every point to evaluate, stacked: ``A``, ``B``, ``AB[0]``, ..., shape (n (g + 2), d)."""
        return np.concatenate([self.A, self.B, *self.AB])

    def split(self, outputs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Model outputs at :meth:`points`, shape (n (g + 2),), as ``(f_A, f_B, f_AB)``."""
        y = np.asarray(outputs, dtype=float)
        n, g = self.n, len(self.names)
        if y.shape != (n * (g + 2),):
            raise SpinoptError(f"outputs has shape {y.shape}: one output per row of points(), "
                               f"shape ({n * (g + 2)},), is expected")
        return y[:n], y[n:2 * n], y[2 * n:].reshape(g, n)

    def to_dict(self) -> dict:
        return {"names": list(self.names), "columns": [list(c) for c in self.columns],
                "A": self.A.tolist(), "B": self.B.tolist(), "AB": self.AB.tolist()}

    def __repr__(self) -> str:
        groups = ", ".join(f"{n} {list(c)}" for n, c in zip(self.names, self.columns))
        return (f"SaltelliDesign(n={self.n}, d={self.d}, {len(self.names)} groups: {groups}; "
                f"{self.n * (len(self.names) + 2)} model runs)")


def saltelli_design(n, groups: Mapping[str, Sequence[int]], *,
                    sampler: Callable[[int, int], np.ndarray] | None = None,
                    seed=None) -> SaltelliDesign:
    """A Saltelli sample design on the unit hypercube for grouped Sobol' indices.

    One draw of ``n`` points in ``2 d`` dimensions gives ``A`` (the first ``d`` columns) and ``B``
    (the last ``d``), as ``scipy.stats.sobol_indices`` draws them; ``AB[g]`` is ``A`` with the
    columns of group ``g`` from ``B``. Grouping a disturbance's magnitude and azimuth matters: with
    a uniform azimuth, the magnitude alone can explain no variance of a signed component.

    Parameters
    ----------
    n : int
        Points per matrix, a power of two; the model runs ``n (n_groups + 2)`` times.
    groups : mapping of str to sequence of int
        Group name to its input columns; every column ``0 .. d-1`` in exactly one group, at least
        two groups.
    sampler : callable ``(n, dim) -> ndarray (n, dim)``, optional
        Draws ``n`` points of ``[0, 1]^dim`` with independent columns (so a QMC sampler needs all
        ``2 d`` dimensions from one sequence). Default: a scrambled Sobol' sequence,
        ``scipy.stats.qmc.Sobol(dim, rng=seed, bits=64)``, the points ``scipy.stats.sobol_indices``
        uses with the same seed.
    seed : int or numpy.random.Generator, optional
        Seed of the default sampler; give ``sampler`` or ``seed``, not both.

    Returns
    -------
    SaltelliDesign
        ``A``, ``B`` (n, d) and ``AB`` (n_groups, n, d) on the unit hypercube.
    """
    n = check_whole_number(n, "n", 2)
    _check_power_of_two(n, "n")
    names, columns, d = _check_groups(groups)
    if sampler is None:
        from scipy.stats import qmc  # imported where used: scipy.stats is slow to load

        u = qmc.Sobol(2 * d, rng=seed, bits=64).random(n)
    elif seed is not None:
        raise SpinoptError("give sampler or seed, not both: seed only seeds the default sampler")
    else:
        u = np.asarray(sampler(n, 2 * d), dtype=float)
        if u.shape != (n, 2 * d):
            raise SpinoptError(f"sampler(n={n}, dim={2 * d}) returned shape {u.shape}, "
                               f"not ({n}, {2 * d})")
        if not (np.all(np.isfinite(u)) and u.min() >= 0.0 and u.max() <= 1.0):
            raise SpinoptError(f"sampler(n={n}, dim={2 * d}) returned points outside [0, 1]")
    A, B = u[:, :d], u[:, d:]
    AB = np.repeat(A[None], len(names), axis=0)
    for g, cols in enumerate(columns):
        AB[g][:, cols] = B[:, cols]
    return SaltelliDesign(names=names, columns=columns, A=frozen_array(A), B=frozen_array(B), AB=frozen_array(AB))


@dataclass(frozen=True, repr=False, eq=False)
class SobolIndices:
    """First-order and total Sobol' indices per input group.

    Attributes
    ----------
    names : tuple of str
        Group names.
    n : int
        Rows of the design.
    first_order : ndarray, shape (n_groups,)
        ``S_G = Var(E[Y | x_G]) / Var(Y)``: the share of the output variance explained by the
        group alone (Saltelli 2010 estimator).
    total_order : ndarray, shape (n_groups,)
        ``S_TG = E[Var(Y | x_~G)] / Var(Y)``: the group's share including its interactions
        (Jansen estimator).
    confidence : float or None
        Level of the bootstrap intervals, None when not asked for.
    first_order_interval, total_order_interval : ndarray, shape (n_groups, 2), or None
        Percentile-bootstrap intervals (low, high) at ``confidence``.
    mean : float
        Output mean over ``A`` and ``B`` [unit of the output].
    variance : float
        Output variance over ``A`` and ``B`` [unit of the output, squared].
    warnings : tuple of str
    """

    names: tuple[str, ...]
    n: int
    first_order: np.ndarray
    total_order: np.ndarray
    confidence: float | None
    first_order_interval: np.ndarray | None
    total_order_interval: np.ndarray | None
    mean: float
    variance: float
    warnings: tuple[str, ...]

    def to_dict(self) -> dict:
        groups = {}
        for g, name in enumerate(self.names):
            entry = {"first_order": float(self.first_order[g]),
                     "total_order": float(self.total_order[g])}
            if self.confidence is not None:
                entry["first_order_interval"] = self.first_order_interval[g].tolist()
                entry["total_order_interval"] = self.total_order_interval[g].tolist()
            groups[name] = entry
        return {"n": self.n, "confidence": self.confidence, "mean": self.mean,
                "variance": self.variance, "groups": groups, "warnings": list(self.warnings)}

    def __repr__(self) -> str:
        width = max(len(s) for s in self.names)
        lines = [f"SobolIndices(n={self.n}, mean {self.mean:.6g}, variance {self.variance:.6g}"]
        for g, name in enumerate(self.names):
            line = (f"  {name:<{width}}  first {self.first_order[g]:7.4f}  "
                    f"total {self.total_order[g]:7.4f}")
            if self.confidence is not None:
                lo, hi = self.total_order_interval[g]
                line += f"  total {percent_text(self.confidence)} % [{lo:.4f}, {hi:.4f}]"
            lines.append(line)
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines) + ")"


def _scipy_indices(f_A: np.ndarray, f_B: np.ndarray,
                   f_AB: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from scipy import stats  # imported where used: scipy.stats is slow to load (statistics module)

    g, n = f_AB.shape
    # The "d" axis of f_AB is the groups: the estimators only ever see f(AB_G).
    res = stats.sobol_indices(func={"f_A": f_A[None], "f_B": f_B[None], "f_AB": f_AB[:, None, :]},
                              n=n)
    return np.reshape(res.first_order, g), np.reshape(res.total_order, g)


def sobol_group_indices(f_A, f_B, f_AB, *, names: Sequence[str] | None = None,
                        confidence=None, n_resamples=999, seed=None) -> SobolIndices:
    """First-order and total Sobol' indices per input group from a Saltelli design's outputs.

    The estimators are those of ``scipy.stats.sobol_indices`` (Saltelli et al. 2010, table 2:
    ``S_G = mean(f_B (f_AB_G - f_A)) / V``, ``S_TG = mean((f_A - f_AB_G)^2) / (2 V)``), given the
    precomputed outputs, with the groups as its "d" axis. A group is treated as one vector input,
    which the estimators allow unchanged.

    Parameters
    ----------
    f_A, f_B : array_like, shape (n,)
        Model outputs at ``A`` and ``B`` [any unit], all finite; ``n`` a power of two.
    f_AB : array_like, shape (n_groups, n)
        Outputs at ``AB[g]``, in the order of the design's groups.
    names : sequence of str, optional
        Group names (e.g. ``design.names``); default ``"group 0"``, ``"group 1"``, ...
    confidence : float, optional
        If given, percentile-bootstrap intervals of every index at this level (resampling the
        design's rows; ``n_resamples`` evaluations of the estimators). The bootstrap treats rows
        as independent; for a scrambled Sobol' design, whose error is smaller than that of
        independent points, the intervals are on the wide side.
    n_resamples : int
        Bootstrap resamples.
    seed : int or numpy.random.Generator, optional
        Seed of the bootstrap.

    Returns
    -------
    SobolIndices
        Indices per group, the output mean and variance, and bootstrap intervals if asked for.

    Notes
    -----
    Every row must have been evaluated: a failed run (NaN) would bias the estimators, and dropping
    rows breaks the power-of-two balance scipy requires; re-run or replace those points.
    """
    f_A = np.asarray(f_A, dtype=float)
    f_B = np.asarray(f_B, dtype=float)
    f_AB = np.asarray(f_AB, dtype=float)
    if f_A.ndim != 1 or f_B.shape != f_A.shape:
        raise SpinoptError(f"f_A and f_B must be 1-D of the same length, not shapes {f_A.shape} "
                           f"and {f_B.shape}")
    n = f_A.size
    if f_AB.ndim != 2 or f_AB.shape[1] != n or f_AB.shape[0] < 2:
        raise SpinoptError(f"f_AB must have shape (n_groups >= 2, {n}), one row per group, "
                           f"not {f_AB.shape}")
    g = f_AB.shape[0]
    _check_power_of_two(check_whole_number(n, "n (the length of f_A)", 2), "n (the length of f_A)")
    for label, f in (("f_A", f_A), ("f_B", f_B), ("f_AB", f_AB)):
        bad = int(np.count_nonzero(~np.isfinite(f)))
        if bad:
            raise SpinoptError(
                f"{label} holds {bad} non-finite outputs: Sobol' indices need every row of the "
                f"design evaluated; re-run or replace the failed points")
    if names is None:
        names = tuple(f"group {j}" for j in range(g))
    else:
        names = tuple(str(s) for s in names)
        if len(names) != g:
            raise SpinoptError(f"names has {len(names)} entries for {g} groups (rows of f_AB)")
    first, total = _scipy_indices(f_A, f_B, f_AB)
    variance = float(np.var(np.concatenate([f_A, f_B])))
    warnings = []
    if variance == 0.0:
        warnings.append("the output is constant: its variance is zero and every index is set to 0")
    negative = [nm for nm, s in zip(names, first) if s < 0.0]
    if negative:
        warnings.append(f"negative first-order estimates for {', '.join(negative)}: estimator "
                        f"noise around 0; a larger n narrows it")
    first_iv = total_iv = None
    c = None
    if confidence is not None:
        c = check_fraction(confidence, "confidence")
        resamples = check_whole_number(n_resamples, "n_resamples", 2)

        def statistic(rows):
            s1, st = _scipy_indices(f_A[rows], f_B[rows], f_AB[:, rows])
            return np.concatenate([s1, st])

        # A seeded percentile bootstrap over the rows: scipy's own SobolResult.bootstrap takes no
        # seed, and a BCa jackknife would need row counts (n - 1) that scipy refuses.
        from scipy import stats

        boot = stats.bootstrap((np.arange(n),), statistic, vectorized=False, method="percentile",
                               n_resamples=resamples, confidence_level=c, rng=seed)
        interval = np.column_stack([boot.confidence_interval.low, boot.confidence_interval.high])
        first_iv, total_iv = frozen_array(interval[:g]), frozen_array(interval[g:])
    return SobolIndices(names=names, n=n, first_order=frozen_array(first), total_order=frozen_array(total),
                        confidence=c, first_order_interval=first_iv, total_order_interval=total_iv,
                        mean=float(np.mean(np.concatenate([f_A, f_B]))), variance=variance,
                        warnings=tuple(warnings))


# --- the linear surrogate's exact shares -------------------------------------------------------

@dataclass(frozen=True, repr=False, eq=False)
class LinearShares:
    """Each disturbance's share of ``E[sigma^2]`` under the linear surrogate.

    Attributes
    ----------
    names : tuple of str, the disturbances
    contributions : ndarray, shape (m,)
        ``|G_i|^2 E[x_i^2]`` [rad^2].
    mean_square : float
        ``E[sigma^2] = sum_i |G_i|^2 E[x_i^2]`` [rad^2].
    shares : ndarray, shape (m,)
        ``contributions / mean_square``; they sum to 1.
    """

    names: tuple[str, ...]
    contributions: np.ndarray
    mean_square: float
    shares: np.ndarray

    @property
    def rms(self) -> float:
        """``sqrt(E[sigma^2])`` [rad]."""
        return math.sqrt(self.mean_square)

    def to_dict(self) -> dict:
        return {"mean_square": self.mean_square, "rms": self.rms,
                "contributions": dict(zip(self.names, self.contributions.tolist())),
                "shares": dict(zip(self.names, self.shares.tolist()))}

    def __repr__(self) -> str:
        parts = ", ".join(f"{nm} {percent(s):.1f} %" for nm, s in zip(self.names, self.shares))
        return f"LinearShares(rms sigma {math.degrees(self.rms):.4g} deg: {parts})"


def linear_sigma_shares(gains, second_moments, names: Sequence[str] | None = None) -> LinearShares:
    """Each disturbance's exact share of ``E[sigma^2]`` in the linear surrogate.

    The linear model gives the burnout velocity direction as ``Y = sum_i G_i x_i e^{i phi_i}`` and
    ``sigma = |Y|`` (complex gains ``G_i``, magnitudes ``x_i``, azimuths ``phi_i``). Then

        ``sigma^2 = sum_i sum_j G_i conj(G_j) x_i x_j e^{i (phi_i - phi_j)}``.

    If the azimuths are uniform on [0, 2 pi), independent of each other and of the magnitudes,
    a cross term ``i != j`` has expectation ``G_i conj(G_j) E[x_i x_j] E[e^{i phi_i}]
    E[e^{-i phi_j}] = 0``, because ``E[e^{i phi}] = 0`` for a uniform azimuth. Only the diagonal
    survives:

        ``E[sigma^2] = sum_i |G_i|^2 E[x_i^2]``,

    so disturbance ``i`` contributes ``|G_i|^2 E[x_i^2]``, exactly, whatever the magnitudes'
    distributions (they need not even be independent of each other). These are shares of the mean
    square of sigma, not Sobol' indices of sigma: sigma is not additive in the disturbances.

    Parameters
    ----------
    gains : array_like of complex or float, shape (m,)
        Per-disturbance gains ``G_i`` [rad of sigma per SI unit of the disturbance]; only ``|G_i|``
        matters.
    second_moments : array_like, shape (m,)
        ``E[x_i^2]`` of each magnitude [SI unit squared], e.g. ``a^2 / 3`` for a magnitude uniform
        on [0, a], ``s^2`` for a zero-mean normal of standard deviation ``s``.
    names : sequence of str, optional
        Disturbance names; default ``"disturbance 0"``, ...

    Returns
    -------
    LinearShares
        Contributions [rad^2], ``E[sigma^2]`` [rad^2] and the shares (summing to 1).
    """
    G = np.asarray(gains)
    try:
        G = G.astype(complex)
        m2 = np.asarray(second_moments, dtype=float)
    except (TypeError, ValueError):
        raise SpinoptError("gains and second_moments must be arrays of numbers") from None
    if G.ndim != 1 or G.size == 0 or m2.shape != G.shape:
        raise SpinoptError(f"gains and second_moments must be 1-D of the same non-zero length, "
                           f"not shapes {G.shape} and {m2.shape}")
    if not (np.all(np.isfinite(G)) and np.all(np.isfinite(m2))):
        raise SpinoptError("gains and second_moments must be finite")
    if np.any(m2 < 0.0):
        raise SpinoptError(f"second_moments {m2.tolist()} has a negative entry: E[x^2] >= 0")
    if names is None:
        names = tuple(f"disturbance {j}" for j in range(G.size))
    else:
        names = tuple(str(s) for s in names)
        if len(names) != G.size:
            raise SpinoptError(f"names has {len(names)} entries for {G.size} gains")
    contributions = np.abs(G) ** 2 * m2
    total = float(contributions.sum())
    if total == 0.0:
        raise SpinoptError("E[sigma^2] is zero (every gain or second moment is zero): shares are "
                           "undefined")
    return LinearShares(names=names, contributions=frozen_array(contributions), mean_square=total,
                        shares=frozen_array(contributions / total))
