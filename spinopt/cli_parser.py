"""The command line's grammar: its commands, their arguments and help, parsed by ``build_parser``.

``spinopt.cli`` runs what this parses: each command's name (``args.command``) picks its function
there (``cli.COMMANDS``). A usage error is raised to ``cli.main`` (``UsageError``), which owns
every exit code.
"""

from __future__ import annotations

import argparse
import textwrap

from . import __version__, options, status

PLOT_TYPES = "." + ", .".join(options.PLOT_FORMATS)
PLOT_HELP = f"write the plot to this file ({PLOT_TYPES}; the directory must exist)"
PROGRESS_HELP = ("Progress goes to stderr (stdout stays the result, or one JSON object with --json): "
                 "a bar on a terminal, otherwise a line every 10 s, nothing for a short run. Runs "
                 "estimated to take more than a few seconds say so first.")
NATIVE_HELP = """\
native code:
  The 6-DOF and the design's gain function run as C built with the system compiler (gcc or
  clang; $CC), cached in $SPINOPT_CACHE (default $XDG_CACHE_HOME/spinopt or ~/.cache/spinopt;
  docs/cache.md). From an empty cache a command runs in CasADi's virtual machine (the same
  answer to rounding, slower) while the libraries build in its own threads for the next run; it
  waits for those builds before it exits, saying so on stderr when that takes more than a
  moment. Ctrl-C stops them (and removes their files): the next run builds them again. A Monte
  Carlo and the study build first, as they run thousands of burns. SPINOPT_NO_COMPILE=1 runs the
  virtual machine only. A cache another user could write to is not loaded from (a warning says
  so). The JSON output says what ran ("native": "compiled" or "virtual machine (why)")."""


DEBUG_HELP = ("on an internal error (exit 3, a defect in spinopt) show the traceback; without it one "
              "line says what broke")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="spinopt", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Spin-rate and misalignment-budget design for spin-stabilised solid-rocket "
                    "stages (after NASA TR R-110). Problem files: see problems/README.md.",
        epilog="\n\n".join([NATIVE_HELP, "progress:\n" + textwrap.fill(PROGRESS_HELP, 94, initial_indent="  ",
                                                                   subsequent_indent="  "),
                             textwrap.fill(status.EXIT_CODES_HELP, 94, initial_indent="",
                                                              subsequent_indent="  ")]))
    parser.add_argument("--version", action="version", version=f"spinopt {__version__}")
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_simulate(sub)
    _add_sweep(sub)
    _add_study(sub)
    _add_solve(sub)
    _add_export(sub)
    _add_montecarlo(sub)
    for command in sub.choices.values():  # after the command too: spinopt solve x.yaml --debug
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=DEBUG_HELP)
        if command.epilog is None:
            command.epilog = status.EXIT_CODES_HELP
    return parser


def _add_allow_implausible(p: argparse.ArgumentParser) -> None:
    p.add_argument("--allow-implausible", action="store_true",
                   help="run a stage past the physical lines (specific impulse outside 50-1000 s, "
                        "thrust acceleration above 1000 g: usually a unit slip, problems/README.md), "
                        "with a warning instead of the refusal")


def _add_model_options(p: argparse.ArgumentParser) -> None:
    """The problem argument and the model options simulate and sweep share."""
    p.add_argument("problem", metavar="PROBLEM", help="problem file (YAML)")
    p.add_argument("--model", default="sixdof",
                   help="sixdof (truth), linear (small-angle) or r110 (closed form); "
                        "sweep takes a comma list. Default: %(default)s")
    p.add_argument("--method", choices=options.SIXDOF_METHODS, default=None,
                   help=f"6-DOF fixed-step method (default {options.SIXDOF_METHOD}; rk4 is the "
                        "classical cross-check the exported C burn uses)")
    p.add_argument("--steps-per-revolution", type=int, default=None, metavar="N",
                   help="6-DOF steps per revolution of the fastest rotation (default: the "
                        "method's, " + ", ".join(f"{m} {n}" for m, n in options.STEPS_PER_REVOLUTION.items())
                        + ")")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help=PLOT_HELP)
    _add_allow_implausible(p)
    p.add_argument("--r110-fit", choices=options.R110_FIT_METHODS,
                   help="R-110 exponential fits: least squares in log space over the burn "
                        "(default) or exact value and slope at ignition")
    p.add_argument("--r110-inertia-ratio", choices=options.R110_INERTIA_RATIOS,
                   help="R-110's constant I_x/I and c: at ignition (default) or the burn mean")


def _add_simulate(sub) -> None:
    p = sub.add_parser("simulate", help="simulate one burn and report sigma at burnout",
                       description="Simulate one burn and report sigma at burnout; with a trajectory "
                                   "section, also the orbit at burnout and its deviation from the "
                                   "undisturbed one (orbit, orbit_deviation in --json).")
    _add_model_options(p)
    p.add_argument("--spin-rate", metavar="QUANTITY", help='spin rate, e.g. "120 rpm" (default: the file\'s)')
    p.add_argument("--integrator", default=None, choices=options.INTEGRATORS,
                   help="6-DOF integrator: rk, fixed-step (fast, the default; --method picks the "
                        "scheme) or cvodes, adaptive (the cross-check)")
    p.add_argument("--csv", metavar="FILE.csv",
                   help="write the time histories as CSV (angles in deg, units in the header)")


def _add_sweep(sub) -> None:
    p = sub.add_parser("sweep", help="sigma at burnout against spin rate",
                       description="sigma at burnout against spin rate, for one or more models.")
    _add_model_options(p)
    p.set_defaults(integrator=None)
    p.add_argument("--spin-range", nargs=2, required=True, metavar=("LOW", "HIGH"),
                   help='spin-rate range, e.g. "40 rpm" "400 rpm"')
    p.add_argument("--points", type=int, default=25, help="number of spin rates (default %(default)s)")
    p.add_argument("--gains", action="store_true",
                   help="with --json and the linear model: per-disturbance complex gains")


def _add_study(sub) -> None:
    p = sub.add_parser("study", help="the R-110 study: figs. 3-16 and a Markdown report",
                       description="Reproduce the study of NASA TR R-110 on the given stages: "
                                   "counterparts of its figs. 3 to 16 with the three models, and "
                                   "report.md checking its conclusions against the numbers. Ctrl-C "
                                   "keeps the figures written so far (exit 130).",
                       epilog=status.EXIT_CODES_HELP)
    p.add_argument("problems", nargs="+", metavar="PROBLEM",
                   help="the stage for figs. 3-15, then optionally a stage whose I_x/I varies (fig. 16)")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for the figures and report.md")
    p.add_argument("--points", type=int, default=options.STUDY_POINTS,
                   help="spin rates from 60 to 400 rpm (default %(default)s; more where the ripple "
                        "of sigma against spin needs them)")
    p.add_argument("--json", action="store_true", help="print the conclusions as one JSON object")
    _add_allow_implausible(p)


def _add_solve(sub) -> None:
    p = sub.add_parser("solve", help="design: minimum spin rate and misalignment budget, or the aim",
                       description="Solve the problem's design block (minimum spin rate, misalignment "
                                   "budget, or both) on a surrogate and verify it on the 6-DOF; or, with "
                                   "find: aim and a trajectory section, the ignition pitch (and yaw) that "
                                   "puts the undisturbed burnout on design.target, checked on the 6-DOF. "
                                   "Exit 1 if the design is infeasible or fails verification.")
    p.add_argument("problem", metavar="PROBLEM", help="problem file (YAML) with a design block")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help="write sigma against spin for the design here "
                                                      "(" + PLOT_TYPES + ")")
    _add_allow_implausible(p)
    p.add_argument("--surrogate", choices=options.SURROGATE_CHOICES, default=None,
                   help="override design.surrogate")
    p.add_argument("--no-verify", action="store_true", help="skip the 6-DOF verification")


def _add_export(sub) -> None:
    p = sub.add_parser("export", help="export the dynamics and design functions as C and .casadi",
                       description="Write C source and headers, serialized CasADi functions, "
                                   "manifest.json and README.md for the problem's functions (with a "
                                   "trajectory section: the burn in its orbit and the elements of a "
                                   "burnout state). With "
                                   "--compile, build shared libraries and check them against the "
                                   "in-memory functions. Exit 1 if compiling or the check fails.")
    p.add_argument("problem", metavar="PROBLEM", help="problem file (YAML)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if missing)")
    p.add_argument("--functions", default=None, metavar="LIST",
                   help=f"comma list of {', '.join(options.EXPORT_FUNCTIONS)} (default: all that apply: "
                        f"{','.join(options.FLAT_EXPORT_FUNCTIONS)}, or with a trajectory "
                        f"{','.join(options.TRAJECTORY_EXPORT_FUNCTIONS)})")
    p.add_argument("--compile", action="store_true",
                   help="build shared libraries with the system C compiler and check them")
    p.add_argument("--real", default="double", metavar="TYPE",
                   help=f"casadi_real of the C code: {' or '.join(options.REAL_TYPES)} (default %(default)s)")
    p.add_argument("--spin-rate", metavar="QUANTITY",
                   help='highest spin rate the burn must resolve, e.g. "200 rpm" (default: the file\'s); '
                        "the burn's step count is fixed for it")
    p.add_argument("--steps-per-revolution", type=int, default=options.DEFAULT_STEPS_PER_REVOLUTION,
                   metavar="N", help="RK4 steps per revolution at that spin (default %(default)s)")
    p.add_argument("--prefix", default=options.DEFAULT_PREFIX,
                   help="C symbol and file prefix: a letter, then letters, digits or single "
                        "underscores (CasADi's rule for function names; default %(default)s)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of progress lines")
    p.add_argument("--force", action="store_true",
                   help="write into --out even when it holds files and is not an earlier spinopt "
                        "export (recognised by its manifest.json); without it such a directory is "
                        "refused, so nothing kept there is overwritten")
    _add_allow_implausible(p)


def _add_montecarlo(sub) -> None:
    p = sub.add_parser("montecarlo", help="Monte Carlo of sigma over the dispersions, with sign-off statistics",
                       description="Draw the problem's dispersions, run the linear surrogate on every "
                                   "sample and the 6-DOF where the answer can depend on it (--screen; "
                                   "or --model linear alone), and report sigma's percentile with its "
                                   "upper confidence bound, the probability of exceeding the pointing "
                                   "tolerance and which input drives sigma. Samples a Dask cluster "
                                   "loses are retried on the workers left, else reported lost (exit 4: "
                                   "--resume with the same --out computes exactly those). With a "
                                   "trajectory section every sample's burn flies in its orbit on the "
                                   "6-DOF (no screen; --model linear and r110 refused) and the run also reports "
                                   "the orbit's dispersion and the probability of missing "
                                   "monte_carlo.orbit_tolerance.",
                       epilog=status.EXIT_CODES_HELP)
    p.add_argument("problem", metavar="PROBLEM", help="problem file (YAML) with a dispersions section")
    p.add_argument("--samples", type=int, default=None, metavar="N", help="samples (default: monte_carlo.samples)")
    p.add_argument("--seed", type=int, default=None, metavar="S", help="seed (default: monte_carlo.seed)")
    p.add_argument("--model", default=None, choices=options.MONTE_CARLO_MODELS,
                   help="sixdof (truth), linear (small-angle surrogate, the vehicle dispersions carried "
                        "by its scale laws) or r110 (R-110's closed form on every sample, refitted on each "
                        "sample's vehicle; no screen)")
    p.add_argument("--screen", default=None, choices=options.SCREEN_CHOICES,
                   help="sixdof: on (default, monte_carlo.screen) runs the linear surrogate on every sample "
                        "and the 6-DOF only where the percentile, its bounds, the exceedance count, the "
                        "minimum and the maximum can depend on it, plus a random audit (those statistics "
                        "are then the 6-DOF's on every sample; the mean and std by control variate); off "
                        "runs the 6-DOF on every sample")
    p.add_argument("--rejected", default=None, choices=options.REJECTED_CHOICES,
                   help="samples rejected as outside the dispersion model: exclude (default, "
                        "monte_carlo.rejected) leaves them out of the statistics; exceed counts them as "
                        "exceeding every sample")
    p.add_argument("--percentile", default=None, metavar="P", help='percentile of sigma, e.g. "99.73 %%"')
    p.add_argument("--confidence", default=None, metavar="C", help='confidence of its bound, e.g. "90 %%"')
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="local (a Dask cluster on this machine) or tcp://HOST:PORT (a running Dask "
                        "scheduler); default: threads in this process")
    p.add_argument("--workers", type=int, default=None, metavar="K", help="worker processes of --scheduler local")
    p.add_argument("--threads", type=int, default=None, metavar="K",
                   help="threads in this process (default: the CPUs it may use)")
    p.add_argument("--chunk-size", type=int, default=None, metavar="N",
                   help=f"samples a chunk (default {options.DEFAULT_CHUNK_SIZE['sixdof']} for the 6-DOF, "
                        f"{options.DEFAULT_CHUNK_SIZE['linear']} for the linear model, "
                        f"{options.DEFAULT_CHUNK_SIZE['r110']} for R-110)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write the samples as Parquet, one file a chunk, and _manifest.json "
                        "(pandas.read_parquet(DIR) reads the samples)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--max-chunks", type=int, default=None, metavar="N",
                   help="stop after N chunks (continue with --resume)")
    p.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity analysis")
    p.add_argument("--plan", action="store_true",
                   help="print the samples Wilks' formula needs for the bound; no simulation")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help="write the histogram, CDF, gamma-lambda and "
                                                      "sensitivity plot (" + PLOT_TYPES + "); with a "
                                                      "trajectory also FILE_orbit.png (perigee against "
                                                      "apogee, the inclination histogram)")
    _add_allow_implausible(p)


class UsageError(Exception):
    """A command line argparse refuses (an unknown flag, a missing argument): bad input, exit 2."""

    def __init__(self, parser: argparse.ArgumentParser, message: str):
        self.parser, self.message = parser, message
        super().__init__(message)


class Parser(argparse.ArgumentParser):
    """argparse, with its usage errors raised to ``main`` (which owns every exit code and, with
    --json, prints them as one JSON object) instead of exiting from inside the parser."""

    def error(self, message):
        raise UsageError(self, message)
