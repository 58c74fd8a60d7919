"""Monte Carlo over misalignment and vehicle dispersions, and the statistics engineers sign off on.

``monte_carlo(problem)`` draws the problem's ``dispersions`` (``spinopt.dispersions``) and
returns a ``MonteCarloResult``: per-sample inputs and outputs, the percentile of sigma with its
distribution-free upper confidence bound, the exceedance probability of the pointing tolerance,
and which input drives sigma. The parts: ``sampling`` (reproducible counter-based draws),
``engine`` (the batched 6-DOF and the linear surrogate over a chunk), ``store`` (Parquet chunks and
a manifest, resumable), ``distributed`` (Dask), ``analysis`` (statistics, sensitivity, the
surrogate check), ``statistics``, ``order_statistics`` and ``sensitivity`` (the pure methods),
``result``, ``verdict`` (the run's status, sign-off sentence and warnings), and
``SampleSet`` (fixed samples and the linear surrogate on them, for callers that evaluate them many
times: the probabilistic design), and ``orbit`` (a trajectory run's orbit at burnout: its columns,
statistics and the probability of missing an orbit tolerance).

The design package (``spinopt.design``) uses only the names exported here: the order statistic
that bounds a quantile (``bound_order_statistic``) and the orbit columns of burnout states
(``orbit_columns``) are public for it.
"""

from .result import MonteCarloInfo, MonteCarloResult, Sensitivity, SigmaStatistics, SurrogateCheck
from .run import monte_carlo, plan
from .orbit import ToleranceMiss, orbit_columns
from .sample_set import SampleSet
from .sampling import FAILED, OK, REJECTED  # a sample's status in the columns (``status``)
from .order_statistics import OrderStatistic, bound_order_statistic

__all__ = ["FAILED", "OK", "REJECTED", "MonteCarloInfo", "MonteCarloResult", "OrderStatistic", "SampleSet", "Sensitivity",
           "SigmaStatistics", "SurrogateCheck", "ToleranceMiss", "bound_order_statistic", "monte_carlo", "orbit_columns", "plan"]
