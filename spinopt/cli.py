"""The ``spinopt`` command line: a thin layer over the Python API.

Exit codes (``spinopt.status``), decided in one place: a command's result goes through ``_finish``
(its ``status`` maps to the code by ``status.exit_code``) and every other outcome through ``main``:
0 ok, 1 a result that does not meet the request (infeasible, not verified, failed), 2 bad input
(the message says what and how to fix it; no traceback), 3 an internal error (a defect; the
traceback with ``--debug``), 4 partial (a Monte Carlo that lost work: resume it), 130 interrupted
(Ctrl-C: one line says what is kept and how to continue). With ``--json`` every outcome, errors
included, is one JSON object on stdout with ``status``, ``message`` and ``warnings``. The numerics
import on first use, so ``spinopt --help`` answers at once. Every command runs with one ``spinopt.Backend(background=True)``
(``cli_parser.NATIVE_HELP``): what is not compiled yet runs in CasADi's virtual machine while it builds, and
the command waits for those builds before it exits.
"""

from __future__ import annotations

import math
import os
import sys

from . import options, status
from .console import (check_output_paths, error_object, finite, montecarlo_rows, print_json, print_rows,
                      print_warnings, say, solve_rows, write_csv, write_plot, orbit_plot_path)
from .cli_parser import UsageError, build_parser
from .errors import Interrupted, ProblemError, SpinoptError, interrupt_behind
from .progress import Progress
from .text import format_duration, percent, percent_text, printable

# Python argument names (SpinoptError.argument) -> the flag a command-line user typed.
FLAGS = {
    "spin_rate": "--spin-rate", "steps_per_revolution": "--steps-per-revolution",
    "integrator": "--integrator", "fit": "--r110-fit", "inertia_ratio": "--r110-inertia-ratio",
    "out_dir": "--out", "real": "--real", "functions": "--functions", "prefix": "--prefix",
    "points": "--points", "model": "--model", "models": "--model", "surrogate": "--surrogate",
    "samples": "--samples", "seed": "--seed", "scheduler": "--scheduler", "workers": "--workers",
    "chunk_size": "--chunk-size", "threads": "--threads", "percentile": "--percentile",
    "probability": "--percentile", "spin_range": "--spin-range",
    "confidence": "--confidence", "resume": "--resume", "max_chunks": "--max-chunks",
    "method": "--method", "steps": "--steps",
}
RPM = 2.0 * math.pi / 60.0  # [rad/s per rpm], for messages before the units module loads
def _quantity(text: str, dimension: str, option: str) -> float:
    from .units import parse_quantity

    return parse_quantity(text, dimension, path="command line", key=option)


def _models(text: str) -> list[str]:
    from .checks import check_choice

    return [check_choice(m.strip(), options.MODEL_NAMES, "model") for m in text.split(",") if m.strip()]


def _model_options(args, models: list[str]) -> dict:
    """The model options the user gave, each checked against the models it applies to."""
    given = {"integrator": args.integrator, "method": args.method,
             "steps_per_revolution": args.steps_per_revolution,
             "fit": args.r110_fit, "inertia_ratio": args.r110_inertia_ratio}
    given = {k: v for k, v in given.items() if v is not None}
    if ("fit" in given or "inertia_ratio" in given) and "r110" not in models:
        raise SpinoptError("command line: --r110-fit and --r110-inertia-ratio apply to --model r110 only")
    if ({"integrator", "method", "steps_per_revolution"} & set(given)) and "sixdof" not in models:
        raise SpinoptError("command line: --integrator, --method and --steps-per-revolution apply to "
                           "--model sixdof only")
    return given


# The printers live in spinopt.console (every line escaped: text from files cannot drive the terminal).
_finite, _print_json, _print_rows, _print_warnings = finite, print_json, print_rows, print_warnings
_write_csv = write_csv


def _load(args):
    """The command's problem file, with the plausibility lines held unless --allow-implausible."""
    from .problem import load_problem

    return load_problem(args.problem, allow_implausible=args.allow_implausible, backend=args.backend)


def _finish(result, args, rows, data=None, warnings=None) -> int:
    """Write the plot (after the result is computed), print the result (``rows(plot)`` as text,
    or with --json the one object ``data()``, by default ``result.to_dict()``) and the warnings,
    and exit by the result's status: the one place a result becomes an exit code. A plot that
    fails after all still leaves the result printed, and exits 2 with the reason (with --json,
    in the same object: ``status`` bad_input and ``error``, the result's own status in
    ``result_status``). ``warnings(lines)``, when given, says the warnings instead of one line
    each on stderr."""
    error = write_plot(result, getattr(args, "plot", None))
    if getattr(args, "json", False):
        out = data() if data is not None else result.to_dict()
        if error is not None:
            out = {**out, "result_status": out.get("status"), "result_message": out.get("message"),
                   **error_object(error, status.BAD_INPUT, _message(error), FLAGS)}
        _print_json(out)
    else:
        rows(None if error else getattr(args, "plot", None))
    if warnings is None:
        _print_warnings(result.warnings)
    else:
        warnings(result.warnings)
    if error is not None:
        say(f"spinopt: error: {_message(error)}", file=sys.stderr)
        return status.EXIT_BAD_INPUT
    if not result.success:  # on stderr too, for a script that reads only the exit code and stderr
        said = str(result.status).replace("_", " ")
        text = result.message if result.message.startswith(said) else f"{result.status}: {result.message}"
        say(f"spinopt: {args.command}: {text}", file=sys.stderr)
    return status.exit_code(result.status)


def cmd_simulate(args) -> int:
    from .simulation import simulate

    check_output_paths(args)
    problem = _load(args)
    spin = None if args.spin_rate is None else _quantity(args.spin_rate, "angular_rate", "--spin-rate")
    models = _models(args.model)
    if len(models) != 1:
        raise SpinoptError("command line: --model: simulate takes one model (use sweep to compare models)")
    with Progress("simulate") as progress:
        traj = simulate(problem, spin, model=models[0], progress=progress, backend=args.backend,
                        **_model_options(args, models))
    if args.csv:
        _write_csv(traj, args.csv)

    # with --json, inputs: how each vehicle key was given (thrust: "file motors/x.eng", ...)
    return _finish(traj, args, lambda plot: _print_rows(
        _simulate_rows(problem, traj) + ([("csv", args.csv)] if args.csv else []), plot),
        lambda: {**traj.to_dict(), "inputs": problem.inputs})


def _simulate_rows(problem, traj) -> list[tuple[str, str]]:
    d = traj.to_dict()

    def deg(key):
        return "not finite" if d[key] is None else f"{d[key]:.6g} deg"

    info = traj.info
    how = info.method if info.integrator == "rk" else info.integrator
    model = traj.model if traj.model != "sixdof" else f"sixdof ({how}, {info.steps} steps)"
    rows = [
        ("problem", problem.name),
        ("model", model),
        ("spin rate", f"{traj.spin_rate_rpm:.6g} rpm"),
        ("sigma at burnout", deg("sigma_deg")),
        ("gamma, lambda at burnout", f"{deg('gamma_deg')}, {deg('lambda_deg')}"),
    ]
    if problem.gravity is not None and any(problem.gravity):
        rows.append(("gravity turn (undisturbed)", deg("gravity_turn_deg") + ", not counted in sigma"))
    rows += [
        ("peak body tilt", deg("peak_body_tilt_deg")),
        ("peak angle of attack", deg("peak_angle_of_attack_deg")),
        ("speed at burnout", f"{traj.final()['speed']:.6g} m/s"),
        ("run time", format_duration(info.seconds)),
        ("physics", ", ".join(f"{k} {v}" for k, v in problem.vehicle.options().items())),
    ]
    if traj.injection is not None:  # a trajectory: the orbit at burnout and its deviation
        from .models.injection import summary_rows

        rows += summary_rows(traj.injection)
    if traj.model == "r110":  # R-110's tables listed exactly these fitted constants
        from .models.r110 import MOMENT_SOURCES

        i = info.fit.as_dict()
        rows += [("R-110 fit", f"{i['fit']}, I_x/I at {i['inertia_ratio_option']} = {i['inertia_ratio']:.4g}"),
                 ("  T/(mV) = k1 e^(k2 t)", f"k1 = {i['k1']:.5g} 1/s, k2 = {i['k2']:.5g} 1/s"),
                 ("  eq. 24", f"C1bar = {i['C1bar']:.5g}, C2bar = {i['C2bar']:.5g} 1/s"),
                 ("  n, c", f"{i['n']:.5g} rad/s, {i['damping']:.5g} 1/s")]
        rows += [(f"  M/I, {name}", f"M0 = {i['M0_' + name]:.5g}, k = {i['k_' + name]:.5g} 1/s")
                 for name in MOMENT_SOURCES if "M0_" + name in i]
    if not traj.success:
        rows.append(("result", traj.message))
    return rows


def cmd_sweep(args) -> int:
    import numpy as np

    from .simulation import check_sweep_points, sweep

    check_output_paths(args)
    problem = _load(args)
    from .checks import check_spin_range

    lo, hi = check_spin_range([_quantity(v, "angular_rate", "--spin-range") for v in args.spin_range])
    if args.points < 2:
        raise SpinoptError(f"command line: --points: need at least 2 points; got {args.points}")
    models = _models(args.model)
    check_sweep_points(args.points, models)
    if args.gains and "linear" not in models:
        raise SpinoptError("command line: --gains needs the linear model in --model")
    with Progress("sweep") as progress:
        result = sweep(problem, np.linspace(lo, hi, args.points), models=models, progress=progress,
                       backend=args.backend, **_model_options(args, models))
    return _finish(result, args, lambda plot: _print_sweep(problem, result, plot),
                   lambda: _sweep_json(args, result))


def _sweep_json(args, result) -> dict:
    out = result.to_dict()
    if args.gains:
        from .vehicle import DISTURBANCE_NAMES, DISTURBANCE_SI_UNITS

        # Y(t_b) per unit disturbance at azimuth 0, so sigma [rad] per SI unit of each.
        out["gains"] = {name: {"unit": f"rad/({DISTURBANCE_SI_UNITS[name]})",
                               "real": result.gains[:, i].real.tolist(),
                               "imag": result.gains[:, i].imag.tolist()}
                        for i, name in enumerate(DISTURBANCE_NAMES)}
    return out


def _print_sweep(problem, result, plot) -> None:
    say(f"{problem.name}: sigma at burnout [deg]")
    say(f"{'spin [rpm]':>11}" + "".join(f"{m:>14}" for m in result.models))
    for i, rpm in enumerate(result.spin_rate_rpm):
        say(f"{rpm:>11.5g}" + "".join(f"{result.sigma_deg[m][i]:>14.6g}" for m in result.models))
    if plot:
        say(f"plot: {plot}")
    if not result.success:
        say(f"result: {result.message}")


def cmd_solve(args) -> int:
    check_output_paths(args)
    problem = _load(args)
    if problem.design is None:
        raise SpinoptError(f"{args.problem}: design: solve needs a design block, e.g. "
                           "design: {find: min_spin_rate, pointing_tolerance: 0.5 deg} (problems/README.md)")
    aim = problem.design.find == "aim"
    if aim and args.plot:  # refused before the work, not after it
        raise SpinoptError(f"{args.problem}: --plot: find: aim has no plot (its answer is the attitude "
                           "and the orbit, printed); remove --plot")
    # the problem's question picks the function, and its table: the attitude (spinopt.aim), or a
    # spin rate or budget (spinopt.solve)
    if aim:
        from .design.aim import aim as answer
    else:
        from .design import solve as answer
    with Progress("solve") as progress:
        result = answer(problem, verify=False if args.no_verify else None, surrogate=args.surrogate,
                        progress=progress, backend=args.backend)
    rows = result.summary_rows if aim else (lambda: solve_rows(problem, result))
    return _finish(result, args, lambda plot: _print_rows(rows(), plot))


def cmd_export(args) -> int:
    from .codegen import export

    spin = None if args.spin_rate is None else _quantity(args.spin_rate, "angular_rate", "--spin-rate")
    quiet = args.json
    problem = _load(args)
    with Progress("export") as progress:
        result = export(problem, args.out, functions=args.functions, compile=args.compile,
                        real=args.real, spin_rate=spin, steps_per_revolution=args.steps_per_revolution,
                        prefix=args.prefix, log=None if quiet else say, force=args.force,
                        progress=progress, backend=args.backend)
    def rows(_plot):
        burn = result.manifest["functions"].get("burn")
        if burn:  # the exported burn is the classical RK4 (its C has no step-size control)
            v = burn["validity"]
            say(f"burn: {burn['steps']} RK4 steps, valid for spin rates up to "
                f"{v['spin_rate_range_rpm'][1]:.5g} rpm (re-export with --spin-rate for faster spin)")
        say(f"wrote {result.out_dir}/manifest.json and {result.out_dir}/README.md "
            f"({len(result.files)} files, C code in {result.manifest['real']})")
    return _finish(result, args, rows)


def cmd_study(args) -> int:
    from .problem import load_problem
    from .study import check_study_points, run_study

    if len(args.problems) > 2:
        raise SpinoptError("command line: study takes one or two problem files (the stage for "
                           f"figs. 3-15, then a stage whose I_x/I varies for fig. 16); got {len(args.problems)}")
    if args.points < 5:
        raise SpinoptError(f"command line: --points: need at least 5 spin rates; got {args.points}")
    check_study_points(args.points)
    problems = [load_problem(p, allow_implausible=args.allow_implausible, backend=args.backend)
                for p in args.problems]
    with Progress("study") as progress:
        study = run_study(problems[0], problems[1] if len(problems) > 1 else None, args.out,
                          points=args.points, progress=progress, backend=args.backend)
    def rows(_plot):
        say(study.report.split("## Figures")[0].rstrip())
        say(f"\nreport and {len(study.figures)} figures in {args.out}")

    def warnings(lines):  # the surrogates outside their validity are what the study shows: count them
        if lines:
            say(f"spinopt: study: {len(lines)} warning{'s' if len(lines) != 1 else ''} from its runs "
                "and sweeps (the surrogates "
                "outside their validity, R-110's fits; report.md discusses them): --json lists "
                "them", file=sys.stderr)
    return _finish(study, args, rows, warnings=warnings)


def _percent(text: str, option: str) -> float:
    from .dispersions import check_probability, parse_percent

    return check_probability(parse_percent(text, path="command line", key=option),
                             path="command line", key=option)


def cmd_montecarlo(args) -> int:
    check_output_paths(args)
    problem = _load(args)
    spec = problem.monte_carlo
    # percentages on the command line and in the file, fractions in the Python API
    prob = (_percent(args.percentile, "--percentile") if args.percentile is not None
            else (spec.probability if spec else options.DEFAULT_PROBABILITY))
    conf = (_percent(args.confidence, "--confidence") if args.confidence is not None
            else (spec.confidence if spec else options.DEFAULT_CONFIDENCE))
    if args.plan:
        return _montecarlo_plan(args, problem, prob, conf)
    if args.resume and not args.out:
        raise SpinoptError("command line: --resume continues a run written with --out; give --out DIR")
    from .montecarlo import monte_carlo

    with Progress("montecarlo") as progress:
        result = monte_carlo(problem, samples=args.samples, seed=args.seed, model=args.model,
                             probability=prob, confidence=conf, chunk_size=args.chunk_size,
                             threads=args.threads, scheduler=args.scheduler, workers=args.workers,
                             out_dir=args.out, resume=args.resume, max_chunks=args.max_chunks,
                             sensitivity=not args.no_sensitivity, screen=args.screen,
                             rejected=args.rejected, progress=progress,
                             backend=args.backend)
    def rows(plot):
        extra = [("orbit plot", orbit_plot_path(plot))] if plot and result.orbit is not None else []
        _print_rows(montecarlo_rows(problem, result, args.out) + extra, plot)
    return _finish(result, args, rows)


def _montecarlo_plan(args, problem, prob: float, conf: float) -> int:
    """Wilks' sample size for the sign-off statistic, and which sample bounds it at --samples."""
    from .montecarlo import bound_order_statistic, plan

    wilks = plan(prob, conf)
    spec = problem.monte_carlo
    n = args.samples if args.samples is not None else (spec.samples if spec else options.DEFAULT_SAMPLES)
    from .checks import check_whole_number

    n = check_whole_number(n, "samples", 1)
    order = bound_order_statistic(n, prob, conf)
    out = {"status": str(status.Status.OK), "message": order.message, "warnings": [],
           "percentile": percent(prob), "confidence": percent(conf), "probability_percent": percent(prob),
           "confidence_percent": percent(conf), "samples_needed": wilks.n, "samples": n,
           "bound": order.to_dict()}
    if args.json:
        _print_json(out)
    else:
        _print_rows([("problem", problem.name),
                     ("statistic", f"{percent_text(prob)}th percentile of sigma, one-sided upper bound at {percent_text(conf)} % confidence"),
                     ("samples needed", f"{wilks.n} (Wilks: the largest of {wilks.n} samples is the bound)"),
                     (f"with {n} samples", order.message)])
    return 0


def _message(exc: SpinoptError) -> str:
    """The error for a command-line user: Python argument names become the flags they typed."""
    flag = FLAGS.get(exc.argument) if not isinstance(exc, ProblemError) else None
    if flag is None:
        return str(exc)
    where = "command line" if exc.path is None else exc.path
    return f"{where}: {flag}: {exc.detail}"


def _backend(args):
    """The one runtime object of this command: builds in the background, the threads asked for."""
    from .backend import Backend

    return Backend(background=True, threads=getattr(args, "threads", None))


def _finish_builds() -> None:
    """Wait for the command's background builds (one line on stderr if that takes a while) and
    report the ones that failed."""
    native = sys.modules.get("spinopt.native")
    if native is None:  # nothing numeric ran
        return

    def tell(names):
        print(f"spinopt: finishing {len(names)} native build{'s' if len(names) > 1 else ''} for the "
              "next run (Ctrl-C stops them; the next run builds them again)", file=sys.stderr, flush=True)

    _print_warnings(native.finish_builds(on_wait=tell))


def _cancel_builds() -> None:
    native = sys.modules.get("spinopt.native")
    if native is not None:
        native.cancel_builds()


def _show_warning(shown):
    """Python warnings as the command's other warnings: a cache problem is one line on stderr."""
    from .cache import CacheWarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, CacheWarning):
            print(f"warning: {message}", file=sys.stderr)
        else:
            shown(message, category, filename, lineno, file, line)
    return show


# each command's function, by the name the parser gives it (cli_parser.build_parser)
COMMANDS = {"simulate": cmd_simulate, "sweep": cmd_sweep, "study": cmd_study, "solve": cmd_solve,
            "export": cmd_export, "montecarlo": cmd_montecarlo}

_OUTCOME_WORDS = {status.BAD_INPUT: "error", status.INTERNAL_ERROR: "internal error",
                  status.INTERRUPTED: "interrupted"}


def _outcome(json_mode: bool, code_status: str, exc: BaseException, message: str,
             traceback_text: str | None = None, **extra) -> int:
    """An outcome without a result: the message on stderr (``spinopt: error: ...``), and with
    --json the one JSON object; the exit code from ``status.exit_code``."""
    say(f"spinopt: {_OUTCOME_WORDS[code_status]}: {message}", file=sys.stderr)
    if json_mode:
        _print_json({**error_object(exc, code_status, message, FLAGS, traceback_text), **extra,
                     "warnings": []})
    return status.exit_code(code_status)


def main(argv=None) -> int:
    import warnings

    argv = sys.argv[1:] if argv is None else list(argv)
    json_mode = "--json" in argv  # known before parsing, so a usage error can answer in JSON too
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        exc.parser.print_usage(sys.stderr)
        return _outcome(json_mode, status.BAD_INPUT, exc, exc.message,
                        usage=exc.parser.format_usage().strip())
    json_mode = bool(getattr(args, "json", False))
    debug = bool(getattr(args, "debug", False))
    finished = False
    try:
        args.backend = _backend(args)
        with warnings.catch_warnings():
            # Numerical edge cases (overflow, 0/0) are reported in the results themselves
            # (status, message, warnings); NumPy's own RuntimeWarnings would only repeat them.
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.showwarning = _show_warning(warnings.showwarning)
            code = COMMANDS[args.command](args)
        _finish_builds()
        finished = True
        return code
    except SpinoptError as exc:
        return _outcome(json_mode, status.BAD_INPUT, exc, _message(exc))
    except KeyboardInterrupt as exc:  # Ctrl-C: the run stopped cleanly; say what is kept, no traceback
        return _interrupted(json_mode, exc)
    except BrokenPipeError:
        # The reader of our output went away (e.g. `spinopt sweep ... | head -1`): stop quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    except OSError as exc:  # the environment: a disk that filled, a directory removed mid-run
        where = f"{exc.filename}: " if exc.filename else ""
        if debug:
            print(_traceback(), file=sys.stderr, end="")
        return _outcome(json_mode, status.BAD_INPUT, exc,
                        f"{where}{exc.strerror or exc}; free the space or fix the path and "
                        "run again" + ("" if debug else " (--debug shows where it happened)"),
                        _traceback() if debug else None)
    except Exception as exc:  # a defect in spinopt: exit 3, the traceback only under --debug
        interrupt = interrupt_behind(exc)  # Ctrl-C inside a CasADi call: not a defect
        if interrupt is not None:
            return _interrupted(json_mode, interrupt)
        what = f"{type(exc).__name__}: {printable(str(exc))[:500]}"
        text = _traceback() if debug else None
        if text is not None:
            print(text, file=sys.stderr, end="")
        return _outcome(json_mode, status.INTERNAL_ERROR, exc,
                        f"{what}. This is a defect in spinopt, not in your input: "
                        + ("the traceback is above; please report it with the command and the "
                           "problem file" if debug else
                           "rerun with --debug for the traceback, and report it with the command "
                           "and the problem file"), text)
    finally:
        if not finished:  # an error or Ctrl-C: stop the builds and remove their files
            _cancel_builds()


def _interrupted(json_mode: bool, exc: KeyboardInterrupt) -> int:
    if sys.stderr.isatty():
        print(file=sys.stderr)  # off a progress bar's line
    kept = exc.kept if isinstance(exc, Interrupted) else "nothing of this command is kept"
    return _outcome(json_mode, status.INTERRUPTED, exc, kept, kept=kept)


def _traceback() -> str:
    import traceback

    return traceback.format_exc()


if __name__ == "__main__":
    sys.exit(main())
