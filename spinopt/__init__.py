"""spinopt: spin-rate and misalignment-budget design for spin-stabilised solid-rocket stages.

After NASA TR R-110 (Buglia, Young, Timmons, Brinkworth, 1961), on CasADi. SI units inside.
"""

from .errors import ProblemError, SpinoptError
from .problem import Problem, load_problem, problem_from_dict
from .simulate import MODELS, Sweep, Trajectory, simulate, sweep
from .vehicle import DISTURBANCE_NAMES, PARAM_NAMES, Disturbance, Disturbances, Profile, Vehicle
from .export import export, load_exported  # spinopt.export is the function: import names "from spinopt.export"

__version__ = "0.1.0"

__all__ = [
    "DISTURBANCE_NAMES", "MODELS", "PARAM_NAMES", "Disturbance", "Disturbances", "Problem",
    "ProblemError", "Profile", "SpinoptError", "Sweep", "Trajectory", "Vehicle", "load_problem",
    "problem_from_dict", "simulate", "sweep", "__version__",
]
__all__ += ["export", "load_exported"]
from .design import Design, solve  # noqa: E402
__all__ += ["Design", "solve"]
