"""The ``spinopt`` command line: a thin layer over the Python API.

Exit codes: 0 success, 1 a result that failed (numerically, or an infeasible design), 2 bad input
(the message says what and how to fix it; no traceback).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from .errors import SpinoptError
from .units import RPM


def _quantity(text: str, dimension: str, option: str) -> float:
    from .units import parse_quantity

    return parse_quantity(text, dimension, path="command line", key=option)


def _models(text: str) -> list[str]:
    from .simulate import MODELS, check_choice

    return [check_choice(m.strip(), MODELS, "--model") for m in text.split(",") if m.strip()]


def _r110_options(args) -> dict:
    """R-110 fit options from the command line; only the r110 model takes them."""
    opts = {}
    if args.r110_fit is not None:
        opts["fit"] = args.r110_fit
    if args.r110_inertia_ratio is not None:
        opts["inertia_ratio"] = args.r110_inertia_ratio
    if opts and "r110" not in _models(args.model):
        raise SpinoptError("command line: --r110-fit and --r110-inertia-ratio apply to --model r110 only")
    return opts


def _print_rows(rows, plot=None) -> None:
    """A two-column summary table, and the plot file when one was written."""
    if plot:
        rows = rows + [("plot", plot)]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")


def _print_warnings(warnings) -> None:
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)


class _Progress:
    """A one-line progress counter on a terminal; silent when stderr is not a terminal."""

    def __init__(self, label: str):
        self.label = label
        self.active = sys.stderr.isatty()

    def __call__(self, done: int, total: int) -> None:
        if self.active:
            end = "\n" if done == total else ""
            print(f"\r{self.label}: {done}/{total}", end=end, file=sys.stderr, flush=True)


def cmd_simulate(args) -> int:
    from .problem import load_problem
    from .simulate import simulate

    problem = load_problem(args.problem)
    spin = None if args.spin_rate is None else _quantity(args.spin_rate, "angular_rate", "--spin-rate")
    models = _models(args.model)
    if len(models) != 1:
        raise SpinoptError("simulate takes one --model (use sweep to compare models)")
    traj = simulate(problem, spin, model=models[0], integrator=args.integrator,
                    steps_per_revolution=args.steps_per_revolution, **_r110_options(args))
    if args.plot:
        traj.plot(args.plot)
    if args.json:
        print(json.dumps(traj.to_dict(), indent=2))
    else:
        fin = traj.final()
        rows = [
            ("problem", problem.name),
            ("model", f"{traj.model} ({traj.info.get('integrator', '')}, {traj.info.get('steps', '')} steps)"
             if traj.model == "sixdof" else traj.model),
            ("spin rate", f"{traj.spin_rate_rpm:.6g} rpm"),
            ("sigma at burnout", f"{traj.sigma_final_deg:.6g} deg"),
            ("gamma, lambda at burnout", f"{math.degrees(fin['gamma']):.6g} deg, "
                                         f"{math.degrees(fin['lambda']):.6g} deg"),
            ("peak body tilt", f"{math.degrees(float(np.max(traj['body_tilt']))):.6g} deg"),
            ("peak angle of attack", f"{math.degrees(float(np.max(traj['angle_of_attack']))):.6g} deg"),
            ("speed at burnout", f"{fin['speed']:.6g} m/s"),
            ("run time", f"{traj.info.get('seconds', float('nan')) * 1e3:.3g} ms"),
        ]
        if traj.model == "r110":  # R-110's tables listed exactly these fitted constants
            i = traj.info
            rows += [("R-110 fit", f"{i['fit']}, I_x/I at {i['inertia_ratio_option']} = {i['inertia_ratio']:.4g}"),
                     ("  T/(mV) = k1 e^(k2 t)", f"k1 = {i['k1']:.5g} 1/s, k2 = {i['k2']:.5g} 1/s"),
                     ("  eq. 24", f"C1bar = {i['C1bar']:.5g}, C2bar = {i['C2bar']:.5g} 1/s"),
                     ("  n, c", f"{i['n']:.5g} rad/s, {i['damping']:.5g} 1/s")]
            rows += [(f"  M/I, {name}", f"M0 = {i['M0_' + name]:.5g}, k = {i['k_' + name]:.5g} 1/s")
                     for name in ("thrust_misalignment", "thrust_offset", "principal_axis_misalignment")
                     if "M0_" + name in i]
        _print_rows(rows, args.plot)
    _print_warnings(traj.warnings)
    return 0 if traj.success else 1


def cmd_sweep(args) -> int:
    from .problem import load_problem
    from .simulate import sweep

    problem = load_problem(args.problem)
    lo = _quantity(args.spin_range[0], "angular_rate", "--spin-range")
    hi = _quantity(args.spin_range[1], "angular_rate", "--spin-range")
    if not 0 <= lo < hi:
        raise SpinoptError(f"command line: --spin-range: need 0 <= low < high; got "
                           f"{lo / RPM:g} rpm to {hi / RPM:g} rpm: give the lower spin first")
    if args.points < 2:
        raise SpinoptError(f"command line: --points: need at least 2 points; got {args.points}")
    rates = np.linspace(lo, hi, args.points)
    result = sweep(problem, rates, models=_models(args.model),
                   steps_per_revolution=args.steps_per_revolution, progress=_Progress("sweep"),
                   **_r110_options(args))
    if args.plot:
        result.plot(args.plot)
    if args.json:
        out = result.to_dict()
        if args.gains:
            if result.gains is None:
                raise SpinoptError("--gains needs the linear model in --model")
            from .vehicle import DISTURBANCE_NAMES, DISTURBANCE_SI_UNITS

            # Y(t_b) per unit disturbance at azimuth 0, so sigma [rad] per SI unit of each.
            out["gains"] = {name: {"unit": f"rad/({DISTURBANCE_SI_UNITS[name]})",
                                   "real": result.gains[:, i].real.tolist(),
                                   "imag": result.gains[:, i].imag.tolist()}
                            for i, name in enumerate(DISTURBANCE_NAMES)}
        print(json.dumps(out, indent=2))
    else:
        models = result.models
        print(f"{problem.name}: sigma at burnout [deg]")
        print(f"{'spin [rpm]':>11}" + "".join(f"{m:>14}" for m in models))
        for i, rpm in enumerate(result.spin_rate_rpm):
            print(f"{rpm:>11.5g}" + "".join(f"{result.sigma_deg[m][i]:>14.6g}" for m in models))
        if args.plot:
            print(f"plot: {args.plot}")
    _print_warnings(result.warnings)
    return 0 if result.success else 1


def cmd_solve(args) -> int:
    from .design import solve
    from .problem import load_problem

    problem = load_problem(args.problem)
    if problem.design is None:
        raise SpinoptError(f"{args.problem}: design: solve needs a design block, e.g. "
                           "design: {find: min_spin_rate, pointing_tolerance: 0.5 deg} (problems/README.md)")
    result = solve(problem, verify=False if args.no_verify else None, surrogate=args.surrogate)
    if args.plot:
        result.plot(args.plot)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        sig = result.sigma_deg
        rows = [("problem", problem.name),
                ("find", f"{result.find} ({result.combine.replace('_', ' ')}, {result.surrogate} surrogate)"),
                ("tolerance", f"{result.pointing_tolerance_deg:.6g} deg"),
                ("success", "yes" if result.success else "no")]
        if result.spin_rate is not None:
            rows.append(("spin rate", f"{result.spin_rate_rpm:.6g} rpm"))
        for name, text in result.budget_display.items():
            mark = " (designed)" if name in result.designed else ""
            rows.append((f"  {name}", text + mark))
        for key, label in (("surrogate", "sigma, surrogate"), ("sixdof", "sigma, 6-DOF"),
                           ("sixdof_azimuth_search", "sigma, 6-DOF azimuth search")):
            if key in sig:
                rows.append((label, f"{sig[key]:.6g} deg"))
        if result.spin_rate is not None:
            rows.append(("corrections", ", ".join(f"{n} {c:.5g}" for n, c in result.corrections.items()
                                                   if result.budget.get(n, 0) > 0)))
        rows.append(("iterations", f"{result.iterations} surrogate solves, "
                                   f"{result.solver.get('ipopt_iterations', 0)} IPOPT iterations, "
                                   f"{result.solver.get('sixdof_burns', 0)} 6-DOF burns"))
        t = result.timings
        rows.append(("time", f"{t.get('total_seconds', 0):.3g} s (surrogate {t.get('surrogate_seconds', 0):.3g} s, "
                             f"6-DOF {t.get('sixdof_seconds', 0):.3g} s)"))
        _print_rows(rows + [("result", result.message)], args.plot)
    _print_warnings(result.warnings)
    return 0 if result.success else 1


def cmd_export(args) -> int:
    from .export import export

    spin = None if args.spin_rate is None else _quantity(args.spin_rate, "angular_rate", "--spin-rate")
    quiet = args.json
    result = export(args.problem, args.out, functions=args.functions, compile=args.compile,
                    real=args.real, spin_rate=spin, steps_per_revolution=args.steps_per_revolution,
                    prefix=args.prefix, log=None if quiet else print)
    if quiet:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        burn = result.manifest["functions"].get("burn")
        if burn:
            v = burn["validity"]
            print(f"burn: {burn['steps']} RK4 steps, valid for spin rates up to "
                  f"{v['spin_rate_range_rpm'][1]:.5g} rpm (re-export with --spin-rate for faster spin)")
        print(f"wrote {result.out_dir}/manifest.json and {result.out_dir}/README.md "
              f"({len(result.files)} files, C code in {result.manifest['real']})")
        if not result.success:
            print(f"spinopt: export: {result.message}", file=sys.stderr)
    _print_warnings(result.warnings)
    return 0 if result.success else 1


def cmd_study(args) -> int:
    from .problem import load_problem
    from .study import run_study

    if len(args.problems) > 2:
        raise SpinoptError("command line: study takes one or two problem files (the stage for "
                           f"figs. 3-15, then a stage whose I_x/I varies for fig. 16); got {len(args.problems)}")
    problems = [load_problem(p) for p in args.problems]
    if args.points < 5:
        raise SpinoptError(f"command line: --points: need at least 5 spin rates; got {args.points}")
    quiet = args.json or not sys.stderr.isatty()
    numbers = run_study(problems[0], problems[1] if len(problems) > 1 else None, args.out,
                        points=args.points, log=(lambda *_: None) if quiet else
                        (lambda msg: print(msg, file=sys.stderr)))
    if args.json:
        from .study import conclusions

        names = (problems[0].name, problems[1].name if len(problems) > 1 else None)
        print(json.dumps({
            "out": str(args.out), "figures": numbers["figures"], "seconds": numbers["seconds"],
            "conclusions": [{"claim": c, "holds": ok, "evidence": e}
                            for c, ok, e in conclusions(*names, numbers)],
        }, indent=2))
    else:
        print(numbers["report"].split("## Figures")[0].rstrip())
        print(f"\nreport and {len(numbers['figures'])} figures in {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from .r110 import FIT_METHODS, INERTIA_RATIO_OPTIONS
    from .sixdof import DEFAULT_STEPS_PER_REVOLUTION

    parser = argparse.ArgumentParser(
        prog="spinopt",
        description="Spin-rate and misalignment-budget design for spin-stabilised solid-rocket "
                    "stages (after NASA TR R-110). Problem files: see problems/README.md.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def common(p, model_default="sixdof"):
        p.add_argument("problem", metavar="PROBLEM", help="problem file (YAML)")
        p.add_argument("--model", default=model_default,
                       help="sixdof (truth), linear (small-angle) or r110 (closed form); "
                            "sweep takes a comma list. Default: %(default)s")
        p.add_argument("--steps-per-revolution", type=int, default=DEFAULT_STEPS_PER_REVOLUTION, metavar="N",
                       help="RK4 steps per revolution of the fastest rotation (default %(default)s)")
        p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
        p.add_argument("--plot", metavar="FILE.png", help="write the plot to this file")
        p.add_argument("--r110-fit", choices=FIT_METHODS,
                       help="R-110 exponential fits: least squares in log space over the burn "
                            "(default) or exact value and slope at ignition")
        p.add_argument("--r110-inertia-ratio", choices=INERTIA_RATIO_OPTIONS,
                       help="R-110's constant I_x/I and c: at ignition (default) or the burn mean")

    p = sub.add_parser("simulate", help="simulate one burn and report sigma at burnout",
                       description="Simulate one burn and report sigma at burnout.")
    common(p)
    p.add_argument("--spin-rate", metavar="QUANTITY", help='spin rate, e.g. "120 rpm" (default: the file\'s)')
    p.add_argument("--integrator", default="rk", choices=("rk", "cvodes"),
                   help="6-DOF integrator: fixed-step RK4 (fast) or adaptive CVODES (cross-check)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("sweep", help="sigma at burnout against spin rate",
                       description="sigma at burnout against spin rate, for one or more models.")
    common(p)
    p.add_argument("--spin-range", nargs=2, required=True, metavar=("LOW", "HIGH"),
                   help='spin-rate range, e.g. "40 rpm" "400 rpm"')
    p.add_argument("--points", type=int, default=25, help="number of spin rates (default %(default)s)")
    p.add_argument("--gains", action="store_true",
                   help="with --json and the linear model: per-disturbance complex gains")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("study", help="the R-110 study: figs. 3-16 and a Markdown report",
                       description="Reproduce the study of NASA TR R-110 on the given stages: "
                                   "counterparts of its figs. 3 to 16 with the three models, and "
                                   "report.md checking its conclusions against the numbers.")
    p.add_argument("problems", nargs="+", metavar="PROBLEM",
                   help="the stage for figs. 3-15, then optionally a stage whose I_x/I varies (fig. 16)")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for the figures and report.md")
    p.add_argument("--points", type=int, default=57, help="spin rates from 60 to 400 rpm (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print the conclusions as one JSON object")
    p.set_defaults(func=cmd_study)

    p = sub.add_parser("solve", help="design: minimum spin rate and misalignment budget",
                       description="Solve the problem's design block (minimum spin rate, misalignment "
                                   "budget, or both) on a surrogate and verify it on the 6-DOF. Exit 1 "
                                   "if the design is infeasible or fails verification.")
    p.add_argument("problem", metavar="PROBLEM", help="problem file (YAML) with a design block")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help="write sigma against spin for the design here")
    p.add_argument("--surrogate", choices=("linear", "r110"), default=None,
                   help="override design.surrogate")
    p.add_argument("--no-verify", action="store_true", help="skip the 6-DOF verification")
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("export", help="export the dynamics and design functions as C and .casadi",
                       description="Write C source and headers, serialized CasADi functions, "
                                   "manifest.json and README.md for the problem's functions. With "
                                   "--compile, build shared libraries and check them against the "
                                   "in-memory functions. Exit 1 if compiling or the check fails.")
    p.add_argument("problem", metavar="PROBLEM", help="problem file (YAML)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if missing)")
    p.add_argument("--functions", default=None, metavar="LIST",
                   help="comma list of rhs, burn, sigma, design (default: all)")
    p.add_argument("--compile", action="store_true",
                   help="build shared libraries with the system C compiler and check them")
    p.add_argument("--real", default="double", metavar="TYPE",
                   help="casadi_real of the C code: double or float (default %(default)s)")
    p.add_argument("--spin-rate", metavar="QUANTITY",
                   help='highest spin rate the burn must resolve, e.g. "200 rpm" (default: the file\'s); '
                        "the burn's step count is fixed for it")
    p.add_argument("--steps-per-revolution", type=int, default=DEFAULT_STEPS_PER_REVOLUTION, metavar="N",
                   help="RK4 steps per revolution at that spin (default %(default)s)")
    p.add_argument("--prefix", default="spinopt_", help="C symbol and file prefix (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of progress lines")
    p.set_defaults(func=cmd_export)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except SpinoptError as exc:
        print(f"spinopt: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
