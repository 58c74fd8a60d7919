"""The study of NASA TR R-110, end to end: figures 3 to 16 and a Markdown report.

Each figure mirrors one of the report's (same quantity, same axes) on the example problems, with
the three models overlaid, and the report checks R-110's conclusions against the numbers:
spin beats thrust misalignment and pitch rate but not principal-axis misalignment, sigma is linear
in each disturbance, jet damping reduces sigma, and the closed form degrades as I_x/I varies.
``run`` computes and writes; ``report`` judges and renders.
"""

from .report import conclusions, envelope, error_table, linear_warns, relative_errors
from .run import (
    DEFAULT_POINTS, MAX_STUDY_POINTS, MODELS, STUDY_MAGNITUDES, Study, check_study_points, run_study,
    study_problem, study_spin_rates,
)

__all__ = ["DEFAULT_POINTS", "MAX_STUDY_POINTS", "MODELS", "check_study_points", "STUDY_MAGNITUDES", "Study", "conclusions", "envelope",
           "error_table", "linear_warns", "relative_errors", "run_study", "study_problem",
           "study_spin_rates"]
