"""The result of a design, ``Design``, and the typed records it carries.

One type for every design ``solve`` makes: its optional parts say what kind it was,
``statistics`` (``DesignStatistics``) for ``combine: probability`` and ``orbit``
(``design.requirements.OrbitCheck``) for a design flown in its orbit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from functools import cached_property

import numpy as np

from ..models.results import data_frame, json_plain
from ..montecarlo import MonteCarloResult
from ..problem import Problem
from ..status import Outcome
from ..text import percent
from ..units import DISPLAY_UNITS, RPM, format_quantity
from ..vehicle import DISTURBANCE_NAMES, DISTURBANCE_SI_UNITS, Disturbance, Disturbances
from .requirements import OrbitCheck


@dataclass(frozen=True)
class SolverStats:
    """How much solving a design took."""

    ipopt_iterations: int = 0  # over every surrogate solve
    nlp_solves: int = 0  # surrogate solves (1 + correction rounds)
    ipopt_iterations_last: int = 0
    ipopt_status: str = ""  # IPOPT's return status of the last solve
    sixdof_burns: int = 0  # 6-DOF burns of the verification
    scan_points: int = 0  # spins of the ripple-resolving scan grid
    # the worst of those burns' estimates of sigma's integration error [rad], and relative to
    # max(sigma, its floor) (models.sixdof_error); None without a verification
    sixdof_integration_error_estimate_rad: float | None = None
    sixdof_integration_error_estimate_relative: float | None = None
    # what ran: "compiled" or "virtual machine (why)" for the gain function and the 6-DOF check
    native: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class DesignTimings:
    """Wall times of the parts of a design [s]."""

    surrogate_seconds: float = 0.0
    surrogate_setup_seconds: float = 0.0  # building (or loading) the gain model
    sixdof_seconds: float = 0.0
    report_scan_seconds: float = 0.0
    total_seconds: float = 0.0


@dataclass(frozen=True)
class Robustness:
    """How the design holds around its spin rate (``None`` where a number does not apply).

    ``dips_rpm``: spin intervals [rpm] below the design spin that meet the tolerance but are
    followed, higher up, by spins that break it (where a naive bottom-up root find would stop).
    """

    scan_points_evaluated: int | None = None
    broken_below_rpm: float | None = None  # how far below the design spin the tolerance breaks
    bracket_rpm: tuple[float, float] | None = None  # scan bracket the NLP refined
    surrogate_sigma_2pct_below_deg: float | None = None
    sixdof_sigma_2pct_below_deg: float | None = None
    dips_rpm: tuple[tuple[float, float], ...] = ()
    scan_points: int | None = None  # spin_and_budget: spins of its scan


@dataclass(frozen=True, eq=False)
class DesignScan:
    """Per-disturbance contributions |G_i| x_i [rad] on the scan grid [rad/s], final corrections.

    ``peak_body_tilt``: the worst-case peak tilt over azimuths on the grid [rad] (linear model),
    computed from ``tilt_of`` when first asked for (the design plot's validity shading): a tenth
    of a second that a design without a plot need not spend.
    """

    spin_rates: np.ndarray
    contributions: np.ndarray  # (n, 4), DISTURBANCE_NAMES order
    tilt_of: Callable[[], np.ndarray] | None = field(default=None, repr=False)

    @cached_property
    def peak_body_tilt(self) -> np.ndarray | None:
        return None if self.tilt_of is None else np.asarray(self.tilt_of())


@dataclass(frozen=True)
class DesignIteration:
    """One surrogate solve of the design loop, and its 6-DOF check."""

    iteration: int
    spin_rate_rpm: float
    budget: dict[str, float]  # [SI]
    surrogate_sigma_deg: float
    target_deg: float  # the tolerance the surrogate aimed at (inside it after a correction)
    ipopt_iterations: int
    corrections: dict[str, float]
    sixdof_sigma_deg: float | None = None
    sixdof_azimuth_search_deg: float | None = None


@dataclass(frozen=True, eq=False)
class StatisticScan:
    """The surrogate's bound of the percentile [rad] (final correction applied) against the spin
    rates [rad/s] or the common dispersion scales it was evaluated at, on ``samples`` samples."""

    values: np.ndarray
    bound: np.ndarray
    samples: int


@dataclass(frozen=True, eq=False)
class DesignStatistics:
    """The probabilistic part of a ``Design`` (``combine: probability``): its Monte Carlo.

    ``probability`` and ``confidence`` are fractions (the file's percentages / 100); ``samples``
    the common samples of the answer (``sample_sizes`` those of each round, the last the answer's)
    and ``seed`` their stream; for ``find: budget`` the common factor ``dispersion_scale`` and
    each budget item's factor ``dispersion_factors`` (k w_i); ``validity_share`` the samples
    outside the linear model's validity at the answer; ``statistic_scan`` the surrogate's bound
    around it; ``monte_carlo`` the 6-DOF Monte Carlo that verified it; ``achieved_margin`` what the
    confidence bound's margin costs there, as a fraction of the spin (or scale) between the bound
    and the percentile's point estimate meeting the tolerance, against ``precision``.
    """

    probability: float
    confidence: float
    samples: int = 0
    seed: int = 0
    dispersion_scale: float | None = None
    dispersion_factors: dict[str, float] = field(default_factory=dict)
    validity_share: float | None = None
    statistic_scan: StatisticScan | None = None
    monte_carlo: MonteCarloResult | None = None
    precision: float | None = None
    achieved_margin: float | None = None
    sample_sizes: tuple[int, ...] = ()

    def to_dict(self) -> dict:
        """The keys a probabilistic design adds to its ``Design.to_dict``: probability and
        confidence in percent as the file writes them (the unsuffixed keys kept for scripts
        written before the ``_percent`` ones)."""
        mc = self.monte_carlo
        return dict(probability=percent(self.probability), confidence=percent(self.confidence),
                    probability_percent=percent(self.probability),
                    confidence_percent=percent(self.confidence), samples=self.samples, seed=self.seed,
                    dispersion_scale=self.dispersion_scale,
                    dispersion_factors=dict(self.dispersion_factors), validity_share=self.validity_share,
                    precision=None if self.precision is None else 100.0 * self.precision,
                    achieved_margin=None if self.achieved_margin is None else 100.0 * self.achieved_margin,
                    sample_sizes=list(self.sample_sizes),
                    sixdof_monte_carlo=None if mc is None else mc.to_dict())


@dataclass(eq=False)
class Design(Outcome):
    """A design: spin rate [rad/s], disturbance magnitudes [SI], sigma per model [rad].

    ``status`` (``spinopt.status.Status``): ``ok`` (met, and verified on the 6-DOF when asked),
    ``infeasible`` (no point of the search range meets the tolerance: ``message`` says which
    disturbance stands in the way), ``not_verified`` (the 6-DOF did not confirm the surrogate's
    answer within the correction rounds), or ``failed`` (the 6-DOF check gave no usable number);
    ``success`` is ``status is Status.OK``.

    ``sigma`` holds ``surrogate`` (the corrected surrogate at the design), ``sixdof`` (the 6-DOF
    combination of single-disturbance burns: the worst case over azimuths in the linear regime, or
    the RSS) and, for the worst case, ``sixdof_azimuth_search`` (the largest sigma an azimuth search
    on the full 6-DOF found). ``corrections`` are the 6-DOF to surrogate gain ratios applied.

    With ``combine: probability``, ``statistics`` holds its Monte Carlo (``DesignStatistics``);
    ``sigma`` then holds ``surrogate`` (the linear surrogate's upper bound of the percentile at
    the answer, uncorrected) and ``sixdof`` (the 6-DOF Monte Carlo's) [rad], ``budget`` the RMS
    magnitude ``sqrt(E[x^2])`` of each disturbance at the answer [SI] and ``corrections`` the
    6-DOF to surrogate ratio of the bound applied to the surrogate. A design flown in its orbit
    (a problem with a ``trajectory``) has ``orbit`` (``OrbitCheck``: what the 6-DOF in orbit
    met), and ``pointing_tolerance`` is then its equivalent tolerance.
    """

    find: str
    combine: str
    surrogate: str
    pointing_tolerance: float  # [rad]
    spin_rate: float | None  # [rad/s]
    budget: dict[str, float]  # all four disturbances at the design [SI]
    designed: tuple[str, ...] = ()  # the names the design chose (the rest were given)
    sigma: dict[str, float] = field(default_factory=dict)  # [rad]
    contributions: dict[str, dict[str, float]] = field(default_factory=dict)  # model -> name -> [rad]
    corrections: dict[str, float] = field(default_factory=dict)
    active: bool = False  # the tolerance constraint is active
    iterations: int = 0  # surrogate solves (1 + correction rounds)
    history: list[DesignIteration] = field(default_factory=list)
    solver: SolverStats = field(default_factory=SolverStats)
    timings: DesignTimings = field(default_factory=DesignTimings)
    robustness: Robustness = field(default_factory=Robustness)
    scan: DesignScan | None = None
    problem: Problem | None = None
    statistics: DesignStatistics | None = None  # combine: probability
    orbit: OrbitCheck | None = None  # flown in its orbit (a trajectory problem)

    @property
    def spin_rate_rpm(self) -> float | None:
        return None if self.spin_rate is None else self.spin_rate / RPM

    @property
    def sigma_deg(self) -> dict[str, float]:
        return {k: math.degrees(v) for k, v in self.sigma.items()}

    @property
    def pointing_tolerance_deg(self) -> float:
        return math.degrees(self.pointing_tolerance)

    @property
    def budget_display(self) -> dict[str, str]:
        """Disturbance magnitudes in display units (``"0.07 deg"``, ``"0.5 mm"``)."""
        return {n: format_quantity(v, DISPLAY_UNITS[n]) for n, v in self.budget.items()}

    def disturbances(self) -> Disturbances:
        """The design's magnitudes as ``Disturbances`` (azimuths 0)."""
        return Disturbances(**{n: Disturbance(v) for n, v in self.budget.items()})

    def to_dict(self) -> dict:
        """Plain data for JSON: display units in the key names, SI where the key says ``_si``."""
        def deg(d):
            return {k: math.degrees(v) for k, v in d.items()}

        return {
            **super().to_dict(),
            "find": self.find,
            "combine": self.combine,
            "surrogate": self.surrogate,
            "pointing_tolerance_deg": self.pointing_tolerance_deg,
            "spin_rate_rpm": self.spin_rate_rpm,
            "budget": self.budget_display,
            "budget_si": dict(self.budget),
            "designed": list(self.designed),
            "sigma_deg": self.sigma_deg,
            "contributions_deg": {m: deg(c) for m, c in self.contributions.items()},
            "corrections": dict(self.corrections),
            "active": self.active,
            "iterations": self.iterations,
            "history": [json_plain(asdict(h)) for h in self.history],
            "solver": json_plain(asdict(self.solver)),
            "timings": json_plain(asdict(self.timings)),
            "robustness": json_plain(asdict(self.robustness)),
            "source": self.problem.source if self.problem is not None else None,
            "options": self.problem.vehicle.options() if self.problem is not None else None,
            **({"orbit_tolerance": self.orbit.to_dict()} if self.orbit is not None else {}),
            **(self.statistics.to_dict() if self.statistics is not None else {}),
        }

    def to_pandas(self):
        """The design's rounds as a ``pandas.DataFrame``, one row a surrogate solve (``history``)
        [SI, angles in rad]: ``iteration``, ``spin_rate``, ``surrogate_sigma``, ``target`` (the
        tolerance it aimed at), ``sixdof_sigma`` and ``sixdof_azimuth_search`` (NaN where not
        checked), ``ipopt_iterations``, then ``budget_<name>`` and ``correction_<name>`` per
        disturbance; ``df.attrs["units"]`` maps each column to its unit. Needs pandas."""
        def column(get):
            return np.array([math.nan if (v := get(h)) is None else float(v) for h in self.history])

        columns = {"iteration": np.array([h.iteration for h in self.history], dtype=int),
                   "spin_rate": column(lambda h: h.spin_rate_rpm) * RPM,
                   "surrogate_sigma": np.radians(column(lambda h: h.surrogate_sigma_deg)),
                   "target": np.radians(column(lambda h: h.target_deg)),
                   "sixdof_sigma": np.radians(column(lambda h: h.sixdof_sigma_deg)),
                   "sixdof_azimuth_search": np.radians(column(lambda h: h.sixdof_azimuth_search_deg)),
                   "ipopt_iterations": np.array([h.ipopt_iterations for h in self.history], dtype=int)}
        units = dict.fromkeys(columns, "rad")
        units.update(iteration="1", spin_rate="rad/s", ipopt_iterations="1")
        for name in DISTURBANCE_NAMES:
            columns[f"budget_{name}"] = column(lambda h: h.budget.get(name))
            columns[f"correction_{name}"] = column(lambda h: h.corrections.get(name))
            units[f"budget_{name}"], units[f"correction_{name}"] = DISTURBANCE_SI_UNITS[name], "1"
        return data_frame(columns, units, "Design.to_pandas")

    def __repr__(self) -> str:
        name = self.problem.name if self.problem is not None else "stage"
        what = f"{self.find} ({self.combine}, {self.surrogate} surrogate)"
        spin = "" if self.spin_rate is None else f" at {self.spin_rate_rpm:.5g} rpm"
        sig = ", ".join(f"{k} {v:.4g} deg" for k, v in self.sigma_deg.items())
        status = "success" if self.success else str(self.status).upper()
        return (f"Design({name}: {what}{spin}; sigma {sig or 'n/a'} against "
                f"{self.pointing_tolerance_deg:.4g} deg; {status}; {len(self.warnings)} warnings)")

    def plot(self, path=None, *, ax=None):
        """sigma against spin for the design (``spinopt.plots.plot_design``) or, with
        ``statistics``, the surrogate's bound of the percentile against spin or scale, the
        tolerance and the 6-DOF check (``spinopt.plots.plot_probabilistic_design``), drawn into
        ``ax`` or, when None, a new ``Figure``; written to ``path`` when given. Returns the Axes
        drawn into."""
        from ..plots import axes_of, plot_design, plot_probabilistic_design

        draw = plot_design if self.statistics is None else plot_probabilistic_design
        return axes_of(draw(self, path, ax=ax), ax)
