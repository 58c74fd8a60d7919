"""The closed option sets and defaults of spinopt, in one light module.

Each set is owned here and imported by the module that uses it (the models, the problem reader,
the design, export, the study) and by the command line, which builds its help from them without
importing the numerics (``spinopt --help`` stays fast). A string option is always checked against
its set (``checks.check_choice``), and the error lists the choices.
"""

from dataclasses import dataclass

from .text import from_percent

MODEL_NAMES = ("sixdof", "linear", "r110")  # spinopt.models.MODELS
INTEGRATORS = ("rk", "cvodes")  # 6-DOF: fixed-step Runge-Kutta tied to the spin, or adaptive CVODES
# The 6-DOF's fixed-step methods (models.sixdof): classical RK4 in body variables, and
# Dormand-Prince 5 with the spin taken out of the variables, which needs 8 times fewer steps.
SIXDOF_METHODS = ("rk4", "dp5_nonrolling")
SIXDOF_METHOD = "dp5_nonrolling"  # what simulate, sweep, design checks and Monte Carlo run
# Steps per revolution of the fastest rotation, per method: the worst relative sigma error against
# CVODES (rtol 1e-11) over both example stages, 0-400 rpm, each disturbance alone and all four,
# is 7e-5 for rk4 at 40 and 8e-6 for dp5_nonrolling at 5 (bench/bench_sixdof.py, table 2).
STEPS_PER_REVOLUTION = {"rk4": 40, "dp5_nonrolling": 5}
DEFAULT_STEPS_PER_REVOLUTION = STEPS_PER_REVOLUTION["rk4"]  # the exported C burn's (RK4)
# steps a transverse (tumbling) turn takes, per step a spin turn takes: RK4 resolves both alike;
# dp5_nonrolling's frame removes only the spin
TRANSVERSE_STEP_FACTOR = {"rk4": 1, "dp5_nonrolling": 4}
R110_FIT_METHODS = ("least_squares", "ignition")  # R-110's exponential fits
R110_INERTIA_RATIOS = ("ignition", "mean")  # R-110's constant I_x/I and c

JET_DAMPING_MODELS = ("none", "mass_flow", "coefficient")
# The roll equation (docs/conventions.md, options): "constant" holds the spin (R-110 eq. 12a: the
# exhaust takes away the angular momentum the burned propellant had), "free" integrates it with the
# chamber gas turning with the case (its own jet damping mdot r_n^2/2 + dI_x/dt, and a roll torque).
ROLL_MODELS = ("constant", "free")
FIND_CHOICES = ("min_spin_rate", "budget", "spin_and_budget", "aim")  # design.find
COMBINE_CHOICES = ("worst_case", "rss", "probability")  # design.combine
SURROGATE_CHOICES = ("linear", "r110")  # design.surrogate
# vehicle.<key>.follows: what a time-varying quantity moves with (spinopt.motors.ImpulseGrid)
FOLLOWS_CHOICES = ("impulse",)

EXPORT_FUNCTIONS = ("rhs", "burn", "sigma", "design", "elements")
# What export writes by default: without a trajectory the flat-space functions; with one the
# orbit-aware burn and the elements of its burnout (sigma and design are flat-space functions)
FLAT_EXPORT_FUNCTIONS = ("rhs", "burn", "sigma", "design")
TRAJECTORY_EXPORT_FUNCTIONS = ("rhs", "burn", "elements")
# File types a --plot may name: what matplotlib's Agg, PDF, SVG and PS backends write at every
# supported matplotlib release (pgf is left out: it needs a LaTeX installation, and would fail
# only after the run; tests/test_hostile.py checks each is one matplotlib writes)
PLOT_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")
REAL_TYPES = ("double", "float")  # casadi_real of exported C
DEFAULT_PREFIX = "spinopt_"

# Monte Carlo (spinopt.montecarlo, problem files' dispersions and monte_carlo sections)
DISTRIBUTIONS = ("normal", "uniform", "rayleigh", "lognormal", "fixed")
# linear and r110: a surrogate on every sample (r110: R-110's closed form, refitted on each sample's
# vehicle where the vehicle is dispersed; docs/montecarlo.md)
MONTE_CARLO_MODELS = ("sixdof", "linear", "r110")
# The screened 6-DOF tail (spinopt.montecarlo.screen): on (the default for model sixdof) or off
# (the 6-DOF on every sample, the brute-force run)
SCREEN_CHOICES = ("on", "off")
REJECTED_CHOICES = ("exclude", "exceed")  # monte_carlo.rejected: how rejected samples enter the tail
SCHEDULER_CHOICES = ("local",)  # or the address of a running Dask scheduler, tcp://HOST:PORT
DEFAULT_SAMPLES = 10_000
DEFAULT_SEED = 0
DEFAULT_PERCENTILE = 99.73  # [%], the 3-sigma level of a normal
# The same level as a fraction, the Python API's convention; written as the file's "99.73 %" is
# read (float("99.73") / 100), so that 100 * DEFAULT_PROBABILITY is DEFAULT_PERCENTILE exactly.
DEFAULT_PROBABILITY = from_percent(DEFAULT_PERCENTILE)
DEFAULT_CONFIDENCE = 0.9  # fraction
# Samples a chunk evaluates at once: the unit of the batched 6-DOF, of a Dask task and of a
# Parquet file; large enough to amortise a call, small enough to stream progress. The linear
# surrogate costs about 1 us a sample, so its chunks are larger; R-110 as much on a fixed vehicle,
# about 3 ms a sample refitted on a dispersed one, so its chunks are sized for that.
DEFAULT_CHUNK_SIZE = {"sixdof": 2000, "linear": 100_000, "r110": 10_000}

STUDY_POINTS = 57  # spin rates of the study's sweeps (more where the ripple needs them)


@dataclass(frozen=True)
class Body:
    """A central body of the two-body field (``trajectory.body``; spinopt.models.orbit) [SI].

    The body is a sphere of its equatorial radius: altitudes are above it. ``j2`` is the
    second zonal harmonic, used only when a problem asks for it (``trajectory.j2: true``).
    ``sphere_of_influence``: past it the two-body field is no model of the motion (problem files
    warn).
    """

    name: str
    mu: float  # gravitational parameter GM [m^3/s^2]
    equatorial_radius: float  # [m]
    j2: float  # second zonal harmonic [-], with equatorial_radius as its reference radius
    sphere_of_influence: float  # [m], from the body's centre


# The built-in bodies (``trajectory.body``). Earth: mu 3.986004418e14 m^3/s^2 (WGS 84, EGM96, IERS
# Conventions 2010 table 1.1); J2 = 1.08262668e-3 = -sqrt(5) C20 of EGM96 (normalised C20 =
# -0.484165371736e-3), the value Vallado's examples use; the WGS 84 equatorial radius 6378.137 km;
# the sphere of influence about the Sun 925,000 km (Curtis, "Orbital Mechanics for Engineering
# Students", table A.2).
BODIES = {
    "earth": Body(name="earth", mu=3.986004418e14, equatorial_radius=6378137.0, j2=1.08262668e-3,
                  sphere_of_influence=9.25e8),
}
BODY_NAMES = tuple(BODIES)
