"""The result of a Monte Carlo run, ``MonteCarloResult``, and the typed records it carries."""

from __future__ import annotations

import math
import warnings as _warnings
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..models.results import data_frame, json_plain
from ..problem import Problem
from ..status import Outcome
from ..text import percent, percent_text
from ..units import RPM
from .sampling import FAILED, OK, REASONS, REJECTED
from .statistics import ExceedanceProbability, PercentileBound

if TYPE_CHECKING:
    from .orbit import OrbitStatistics


def _deg(x):
    return None if x is None or not math.isfinite(x) else math.degrees(x)


def _deprecated_percentile(owner: str, probability: float) -> float:
    """The level in percent for the deprecated ``.percentile`` of a result: probabilities are
    fractions in the Python API (``.probability``); percent is for files, text and JSON."""
    _warnings.warn(f"{owner}.percentile in percent is deprecated: read .probability, a fraction "
                   f"(percent for display: spinopt.text.percent)", DeprecationWarning, stacklevel=3)
    return percent(probability)


@dataclass(frozen=True)
class SigmaStatistics:
    """The sign-off statistics of sigma at burnout [rad].

    Rejected samples (outside the dispersion model: an impossible inertia tensor, a factor that is
    not positive) are left out; failed ones (a burn that did not finish) are counted as worse than
    every sample in the tail statistics, and left out of the mean and standard deviation.

    Attributes
    ----------
    n, n_rejected, n_failed : int
        Samples used (ok plus failed), rejected and failed.
    mean, std, median, min, max : float
        Over the ok samples [rad].
    probability : float
        The level of the percentile (fraction: 0.9973 for the 3-sigma level).
    confidence : float
        Of the one-sided bound (fraction).
    percentile_estimate : float
        Point estimate of the percentile (``numpy.percentile``) [rad].
    percentile_upper_bound : float or None
        The order statistic ``x_(k)`` with ``P(x_(k) >= x_q) >= confidence`` (Wilks), None when
        there are too few samples (see ``bound.upper_order.message``) [rad].
    samples_needed : int
        Samples Wilks' formula needs for any bound at this percentile and confidence (the largest
        sample is then the bound).
    tolerance : float or None
        ``design.pointing_tolerance`` when the problem has one [rad].
    exceedance : ExceedanceProbability or None
        P(sigma > tolerance) with its Clopper-Pearson interval at ``confidence``.
    bound : PercentileBound
        The full percentile record (order statistics used, coverage, warnings).
    """

    n: int
    n_rejected: int
    n_failed: int
    mean: float
    std: float
    median: float
    min: float
    max: float
    probability: float
    confidence: float
    percentile_estimate: float
    percentile_upper_bound: float | None
    samples_needed: int
    tolerance: float | None
    exceedance: ExceedanceProbability | None
    bound: PercentileBound
    rejected: str = "exclude"  # how rejected samples entered the tail statistics: exclude or exceed
    # A screened 6-DOF run (``montecarlo.screen``): the mean and the std by control variate, with
    # their standard errors [rad]; the median is the run's sigma column's (the 6-DOF where it ran,
    # the surrogate elsewhere), and the 6-DOF's median lies in ``median_interval`` [rad]
    mean_std_error: float | None = None
    std_std_error: float | None = None
    median_interval: tuple[float, float] | None = None

    @property
    def percentile(self) -> float:
        """Deprecated: the level in percent; read ``probability`` (a fraction)."""
        return _deprecated_percentile("SigmaStatistics", self.probability)

    @property
    def meets_tolerance(self) -> bool | None:
        """Whether the percentile's upper bound is within the tolerance (None without one)."""
        if self.tolerance is None or self.percentile_upper_bound is None:
            return None
        return self.percentile_upper_bound <= self.tolerance

    def __repr__(self) -> str:
        # the levels in percent as the file wrote them (the fraction 99.73 % reads as is
        # 0.9973000000000001), the angles in deg
        def deg(x):
            return "none" if x is None else f"{math.degrees(x):.4g} deg"

        bound = f"at most {deg(self.percentile_upper_bound)} at {percent_text(self.confidence)} % confidence"
        return (f"SigmaStatistics({self.n} samples ({self.n_rejected} rejected, {self.n_failed} failed): "
                f"mean {deg(self.mean)}, std {deg(self.std)}, {percent_text(self.probability)}th "
                f"percentile {deg(self.percentile_estimate)}, {bound})")

    def to_dict(self) -> dict:
        out = {"mean": _deg(self.mean), "std": _deg(self.std), "median": _deg(self.median),
               "min": _deg(self.min), "max": _deg(self.max),
               "percentile": _deg(self.percentile_estimate),
               "percentile_upper_bound": _deg(self.percentile_upper_bound)}
        if self.mean_std_error is not None:
            out.update(mean_std_error=_deg(self.mean_std_error), std_std_error=_deg(self.std_std_error),
                       median_interval=[_deg(x) for x in self.median_interval])
        return out


@dataclass(frozen=True)
class Sensitivity:
    """Which input drives sigma.

    ``method``: ``linear_shares`` (each disturbance's exact share of E[sigma^2] under the linear
    model, or R-110's in an ``r110`` run, ``montecarlo.sensitivity.linear_sigma_shares``) or ``sobol`` (variance-based indices of
    sigma, a disturbance's magnitude and azimuth grouped, on a separate Saltelli design of
    ``n (groups + 2)`` runs). ``shares``: the linear shares, or the total-order Sobol' indices
    (which sum to more than 1 where inputs interact); ``first_order`` and ``total_order`` for Sobol'.
    """

    method: str
    model: str
    shares: dict[str, float]
    first_order: dict[str, float] | None = None
    total_order: dict[str, float] | None = None
    n: int = 0  # rows of the Saltelli design
    runs: int = 0  # model evaluations it took
    seconds: float = 0.0
    warnings: tuple[str, ...] = ()
    # Sobol': percentile-bootstrap intervals (low, high) of each index at ``confidence``
    confidence: float | None = None
    first_order_interval: dict[str, list[float]] | None = None
    total_order_interval: dict[str, list[float]] | None = None
    lost: int = 0  # runs of the design a cluster lost (then no indices)
    # a trajectory run: the Sobol' indices of orbit quantities on the same runs, by quantity
    # (``analysis.ORBIT_SENSITIVITY``: first_order, total_order and their intervals)
    orbit: dict | None = None

    def to_dict(self) -> dict:
        out = asdict(self)
        if out["orbit"] is None:  # without a trajectory, the record of before
            del out["orbit"]
        return json_plain(out)


@dataclass(frozen=True)
class SurrogateCheck:
    """The linear surrogate on the 6-DOF run's own samples: agreement, validity and a control
    variate for the mean.

    ``relative_difference_*``: |sigma_linear / sigma_6dof - 1| over the ok samples inside the linear
    model's validity (tier 0); ``outside_validity``: the share of ok samples where its warnings
    fire (``models.validity.tier`` > 0, from the peak-tilt estimate); ``control_variate_mean``:
    the 6-DOF mean of sigma with the linear sigma as control variate, the linear mean taken over
    ``linear_samples`` samples (the 6-DOF's are its first ones), with its standard error beside the
    plain one [rad]; ``tail_recall``: of the 6-DOF samples above its percentile estimate, the share
    the linear surrogate also puts above its own estimate of the percentile at
    ``screen_probability`` (a fraction; ``to_dict`` writes it in percent as ``screen_percentile``:
    the screen that finds the tail without running the 6-DOF).
    ``nominal_vehicle``: the 6-DOF dispersed the vehicle and the surrogate did not, so their
    differences include the vehicle dispersions' effect (no longer so: the surrogate carries the
    vehicle scales, ``models.surrogate.GainTable.scaled_direction``; kept for the field's readers).
    """

    n: int
    relative_difference_median: float | None
    relative_difference_max: float | None
    outside_validity: float
    linear_samples: int
    linear_mean: float
    control_variate_mean: float | None
    control_variate_std_error: float | None
    plain_std_error: float | None
    screen_probability: float
    tail_recall: float | None
    nominal_vehicle: bool = False  # the surrogate took the nominal vehicle while the 6-DOF dispersed it

    def to_dict(self) -> dict:
        out = {("screen_percentile" if k == "screen_probability" else k): v
               for k, v in json_plain(asdict(self)).items()}
        out["screen_percentile"] = percent(self.screen_probability)
        for k in ("linear_mean", "control_variate_mean", "control_variate_std_error", "plain_std_error"):
            out[k + "_deg"] = _deg(out.pop(k))
        return out


@dataclass(frozen=True)
class MonteCarloInfo:
    """How the run went: timings [s], throughput and where it ran."""

    seconds: float = 0.0
    setup_seconds: float = 0.0
    evaluation_seconds: float = 0.0  # the chunks evaluated in this call (not those resumed)
    samples_per_second: float = 0.0  # evaluated in this call, over evaluation_seconds
    samples_evaluated: int = 0  # in this call (a resume computes only what is not on disk)
    chunks: int = 0
    chunks_resumed: int = 0  # read back from out_dir
    chunks_lost: int = 0  # lost by the cluster in this call: not recorded, not stored
    chunks_damaged: int = 0  # found damaged in out_dir and computed again
    chunk_size: int = 0
    scheduler: str = "threads"
    workers: int = 1  # alive at the end of the run
    workers_most: int = 1  # the most alive at once
    workers_lost: int = 0  # seen during the run and gone by its end (killed, crashed or retired)
    threads: int = 1
    compiled: bool | None = None
    native: str | None = None  # the 6-DOF: "compiled" or "virtual machine (why)"
    method: str | None = None  # the 6-DOF's integration method (None: the linear model)
    sampling_scheme: str = ""
    out_dir: str | None = None
    sensitivity_runs: int = 0
    # The screened 6-DOF tail (``montecarlo.screen``; docs/montecarlo.md): "on", "off" (every
    # sample on the 6-DOF) or "all" (screened, then every sample run: the reason in screen_fallback)
    screen: str = "off"
    sixdof_samples: int = 0  # samples the 6-DOF ran (all ok samples when the screen is off)
    audit_samples: int = 0  # of them, the random audit
    screened_samples: int = 0  # of them, those near an order statistic or the tolerance
    validity_samples: int = 0  # of them, those outside the surrogate's validity
    screen_rounds: int = 0  # rounds of the screen (each after its margins grew)
    screen_widened: int = 0  # rounds whose margins grew past the previous round's
    screen_violations: int = 0  # samples the audit found outside the margins the rule gave
    surrogate_error_max: float | None = None  # the largest relative surrogate error seen
    screen_margin: dict = field(default_factory=dict)  # validity tier -> relative margin
    screen_floor: float | None = None  # [rad] errors and margins are relative to max(sigma, floor)
    screen_fallback: str | None = None  # why every sample ran, when it did


@dataclass(eq=False)
class MonteCarloResult(Outcome):
    """A Monte Carlo of sigma at burnout over the problem's dispersions [SI, angles in rad].

    ``columns`` holds one array per named column over the samples in order: the drawn inputs
    (each disturbance's magnitude and ``_azimuth``, ``spin_rate`` [rad/s], the vehicle's
    ``<name>_scale`` factors), ``status`` (0 ok, 1 rejected, 2 failed) with its ``reason``
    (``REASONS``), ``sigma``, ``gamma`` and ``lambda`` at burnout (R-110 eq. A14), ``speed``
    [m/s], ``steps`` (the 6-DOF's, breakpoints included), ``linear_sigma`` (NaN in an ``r110``
    run), ``peak_body_tilt_bound`` (the linear model's bound on the peak body tilt, all responses
    aligned; R-110's own in an ``r110`` run), ``validity_tier`` and ``integration_error``
    (the 6-DOF's estimate of sigma's [rad], ``models.sixdof_error``). ``statistics`` are the sign-off numbers.
    A problem with a ``trajectory`` section adds each sample's orbit at burnout to the columns
    (``montecarlo.orbit.QUANTITIES`` and their ``_deviation``, SI) and ``orbit``, its statistics and
    the probability of missing ``monte_carlo.orbit_tolerance`` (``montecarlo.orbit.OrbitStatistics``).

    ``status`` (``spinopt.status.Status``): ``ok`` for a complete run, ``partial`` when samples
    were lost by the cluster (``lost`` of them, not in ``columns``) or the run was stopped early
    (``max_chunks``): resume it; ``failed`` when no sample could be evaluated. ``success`` is
    ``status is Status.OK``. The per-sample status is the column, ``result["status"]``
    (``sampling.OK``, ``REJECTED``, ``FAILED``), its reason the ``reason`` column
    (``sampling.REASONS``).

    ``probability`` and ``confidence`` are fractions (0.9973, 0.9), as everywhere in the Python
    API; ``to_dict`` (``--json``) writes them in percent, as the file does (``percentile``).
    """

    model: str
    samples: int
    seed: int
    spin_rate: float  # the nominal spin [rad/s] the spin factor multiplies
    probability: float  # fraction: the level of the percentile bounded (0.9973)
    confidence: float  # fraction
    columns: dict[str, np.ndarray]
    statistics: SigmaStatistics | None
    sensitivity: Sensitivity | None = None
    surrogate: SurrogateCheck | None = None
    reasons: dict[str, int] = field(default_factory=dict)  # reason text -> samples
    info: MonteCarloInfo = field(default_factory=MonteCarloInfo)
    problem: Problem | None = None
    lost: int = 0  # samples the cluster lost (status partial): a resume computes exactly these
    # a trajectory run: the orbit at burnout over the samples (None without a trajectory)
    orbit: "OrbitStatistics | None" = None

    @property
    def percentile(self) -> float:
        """Deprecated: the level in percent; read ``probability`` (a fraction)."""
        return _deprecated_percentile("MonteCarloResult", self.probability)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def sigma(self) -> np.ndarray:
        """sigma at burnout per sample [rad] (NaN where rejected or failed)."""
        return self.columns["sigma"]

    @property
    def linear_sigma(self) -> np.ndarray:
        """Each sample's linear-surrogate sigma [rad] (the ``linear_sigma`` column: the surrogate
        on that sample's own draws, NaN where it was not evaluated)."""
        return self.columns["linear_sigma"]

    @property
    def gamma(self) -> np.ndarray:
        return self.columns["gamma"]

    @property
    def lambda_(self) -> np.ndarray:
        return self.columns["lambda"]

    def _sample_status(self) -> np.ndarray:
        # no columns when no chunk was evaluated (every one lost, or max_chunks = 0)
        return self.columns.get("status", np.zeros(0, np.int8))

    @property
    def ok(self) -> np.ndarray:
        return self._sample_status() == OK

    @property
    def n_ok(self) -> int:
        return int(np.count_nonzero(self.ok))

    @property
    def n_rejected(self) -> int:
        return int(np.count_nonzero(self._sample_status() == REJECTED))

    @property
    def n_failed(self) -> int:
        return int(np.count_nonzero(self._sample_status() == FAILED))

    @property
    def sigma_deg(self) -> np.ndarray:
        return np.degrees(self.sigma)

    @property
    def spin_rate_rpm(self) -> float:
        return self.spin_rate / RPM

    def integration_error(self) -> dict | None:
        """The 6-DOF's estimates of sigma's integration error over the ok samples
        (``models.sixdof_error``): the worst relative one (``estimate_rad``, ``relative``) and how
        many samples pass the promised ``tolerance``; None without estimates (the linear model)."""
        from ..models import sixdof_error

        err = self.columns.get("integration_error")
        ok = self.ok  # no columns at all when every chunk was lost
        if err is None or not ok.any():
            return None
        worst = sixdof_error.worst(self.sigma[ok], err[ok])
        if worst is None:
            return None
        past = int(np.count_nonzero(sixdof_error.relative(self.sigma[ok], err[ok]) > sixdof_error.TOLERANCE))
        return {"estimate_rad": worst[0], "relative": worst[1], "tolerance": sixdof_error.TOLERANCE,
                "sigma_floor_rad": sixdof_error.SIGMA_FLOOR, "samples_past_tolerance": past}

    def to_dict(self) -> dict:
        """Plain data for JSON: angles in deg where the key says so, statistics only (not the
        per-sample arrays, which ``--out`` writes as Parquet)."""
        s = self.statistics
        out = {
            **super().to_dict(),
            "lost": self.lost,
            "samples": self.samples,
            "seed": self.seed,
            "model": self.model,
            "spin_rate_rpm": self.spin_rate_rpm,
            # in percent, as the file writes them (the unit in the key names too; the unsuffixed
            # keys are kept for scripts written before)
            "percentile": percent(self.probability),
            "confidence": percent(self.confidence),
            "probability_percent": percent(self.probability),
            "confidence_percent": percent(self.confidence),
            "sigma_deg": s.to_dict() if s is not None else None,
            "samples_needed": s.samples_needed if s is not None else None,
            "ok": self.n_ok,
            "failed": self.n_failed,
            "rejected": self.n_rejected,
            "reasons": dict(self.reasons),
        }
        if s is not None and s.bound.upper_order.found:
            out["bound_order_statistic"] = {"rank_from_top": s.bound.upper_order.rank_from_top,
                                            "coverage": s.bound.upper_order.coverage}
        if s is not None and s.tolerance is not None:
            e = s.exceedance
            out["exceedance"] = {"tolerance_deg": math.degrees(s.tolerance), "probability": e.estimate,
                                 "interval": list(e.interval), "upper": e.upper,
                                 "exceedances": e.exceedances, "meets_tolerance": s.meets_tolerance}
        accuracy = self.integration_error()
        if accuracy is not None:
            out["integration_error"] = accuracy
        if self.sensitivity is not None:
            out["sensitivity"] = dict(self.sensitivity.shares)
            out["sensitivity_detail"] = self.sensitivity.to_dict()
        if self.surrogate is not None:
            out["surrogate"] = self.surrogate.to_dict()
        if self.orbit is not None:
            out["orbit"] = self.orbit.to_dict()
        out["info"] = json_plain(asdict(self.info))
        return out

    def __repr__(self) -> str:
        name = self.problem.name if self.problem is not None else "stage"
        head = f"MonteCarloResult({self.model}, {name}, {self.samples} samples, seed {self.seed}"
        s = self.statistics
        if s is None:
            return f"{head}: no statistics; {self.message})"
        bound = ("no bound" if s.percentile_upper_bound is None else
                 f"upper bound {math.degrees(s.percentile_upper_bound):.4g} deg at {percent_text(s.confidence)} %")
        tail = self.failure_note()
        return (f"{head}: sigma mean {math.degrees(s.mean):.4g} deg, {percent_text(s.probability)}th percentile "
                f"{math.degrees(s.percentile_estimate):.4g} deg ({bound}); {self.n_rejected} rejected, "
                f"{self.n_failed} failed, {len(self.warnings)} warnings{tail})")

    def to_pandas(self):
        """The samples as a ``pandas.DataFrame``, one row a sample in order (``sample`` is its
        index in the run): the columns of ``columns`` [SI, angles in rad], ``df.attrs["units"]``
        mapping each to its unit (the store's ``column_units``, the same words the Parquet
        manifest uses) and ``df.attrs["reasons"]`` the reason codes. Needs pandas."""
        from .store import column_units

        units = column_units(orbit=self.orbit is not None)
        df = data_frame(self.columns, {k: units.get(k, "1") for k in self.columns},
                        "MonteCarloResult.to_pandas")
        df.attrs["reasons"] = dict(REASONS)
        return df

    def plot(self, path=None, *, ax=None):
        """Histogram and CDF of sigma, gamma against lambda with covariance ellipses, and the
        sensitivity shares (``spinopt.plots.plot_monte_carlo``), drawn into ``ax`` (a 2 x 2 array
        of Axes, or one Axes for the histogram alone) or a new ``Figure``; written to ``path``
        when given. Returns the Axes drawn into."""
        from ..plots import axes_of, plot_monte_carlo

        return axes_of(plot_monte_carlo(self, path, ax=ax), ax)

    def plot_orbit(self, path=None, *, ax=None):
        """A trajectory run's orbit at burnout: perigee against apogee altitude (scatter, with the
        tolerance box when ``monte_carlo.orbit_tolerance`` bounds them) and the inclination
        histogram (``spinopt.plots.plot_orbit_dispersion``), drawn into ``ax`` (two Axes, or one for
        the scatter alone) or a new ``Figure``; written to ``path`` when given. Returns the Axes."""
        from ..plots import axes_of, plot_orbit_dispersion

        return axes_of(plot_orbit_dispersion(self, path, ax=ax), ax)

