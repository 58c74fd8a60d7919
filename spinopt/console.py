"""What the command line writes, and the checks of where it will write, made before the work.

Every line the command line prints goes through ``say``, which escapes control characters
(``spinopt.text.printable``): a problem's name, source or notes, a key or a value quoted in a
message, a warning, a path, all of it can come from a file, and none of it may drive the
terminal. ``--json`` output is escaped by ``json.dumps`` itself. The output paths a command takes
(``--plot``, ``--csv``; ``--out`` directories are checked by the functions that write them) are
checked by ``check_output_paths`` before anything runs, and a plot that still fails at the end
(``write_plot``) leaves the printed result in place. ``error_object`` is the ``--json`` form of
an outcome without a result (bad input, an internal error, Ctrl-C); ``*_rows`` are the commands'
tables.
"""

from __future__ import annotations

import json
import math
import sys

from .errors import SpinoptError
from .options import PLOT_FORMATS
from .text import format_duration, json_ready, percent, percent_text, printable


def say(text="", file=None) -> None:
    """Print ``text`` (one line or several) with every control character escaped."""
    stream = sys.stdout if file is None else file
    for line in str(text).split("\n"):
        print(printable(line), file=stream)


def finite(x):
    """Strict JSON data (``spinopt.text.json_ready``): NaN and infinities become null (the
    message or warnings say why)."""
    return json_ready(x, strict=True)


def print_json(data) -> None:
    """One strict JSON object on stdout (``json.dumps`` writes control characters as ``\\u001b``)."""
    print(json.dumps(finite(data), indent=2, allow_nan=False))


def print_rows(rows, plot=None) -> None:
    """A two-column summary table, and the plot file when one was written."""
    if plot:
        rows = rows + [("plot", plot)]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        say(f"{k:<{width}}  {v}")


def print_warnings(warnings) -> None:
    for w in warnings:
        say(f"warning: {w}", file=sys.stderr)


def check_output_paths(args) -> None:
    """The files a command will write (``--plot``, ``--csv``), checked before the work: the
    directory exists and is writable, and a plot's extension is one matplotlib writes."""
    from .checks import output_file

    if getattr(args, "plot", None):
        output_file(args.plot, "--plot", PLOT_FORMATS)
    if getattr(args, "csv", None):
        output_file(args.csv, "--csv")


def orbit_plot_path(path) -> str:
    """Where ``--plot PATH`` writes a trajectory Monte Carlo's orbit figure: ``PATH`` with
    ``_orbit`` before its suffix (``mc.png`` -> ``mc_orbit.png``)."""
    from pathlib import Path

    p = Path(path)
    return str(p.with_name(f"{p.stem}_orbit{p.suffix}"))


def write_plot(result, path) -> SpinoptError | None:
    """``result.plot(path)``, or the error that stopped it (a disk that filled, a directory removed
    since the check): the caller prints the result first and then this, and exits 2."""
    if not path:
        return None
    try:
        result.plot(path)
        # a second figure, the orbit's dispersion: of a trajectory Monte Carlo, or of the Monte
        # Carlo that verified an orbit-tolerance design (combine: probability)
        if hasattr(result, "plot_orbit"):
            second = result.plot_orbit if result.orbit is not None else None
        else:  # a Design: the Monte Carlo of its statistics, when it has them
            mc = getattr(getattr(result, "statistics", None), "monte_carlo", None)
            second = mc.plot_orbit if getattr(mc, "orbit", None) is not None else None
        if second is not None:
            second(orbit_plot_path(path))
    except (OSError, ValueError, RuntimeError) as exc:
        why = getattr(exc, "strerror", None) or str(exc).splitlines()[0][:300]
        return SpinoptError(f"could not write the plot ({why}); the result above is complete: "
                            "rerun with a writable --plot path for the figure", path=path,
                            argument="--plot")
    return None


def write_csv(traj, path: str) -> None:
    """The trajectory's scalar histories as CSV, each column with its unit in the header."""
    import csv

    import numpy as np

    from .models.results import HISTORY_UNITS

    columns = [k for k, v in traj.outputs.items() if np.ndim(v) == 1]
    angle = {k for k in columns if HISTORY_UNITS.get(k) == "rad"}
    header = [f"{k} [deg]" if k in angle else f"{k} [{HISTORY_UNITS.get(k, '1')}]" for k in columns]
    try:
        with open(path, "w", newline="") as fh:
            out = csv.writer(fh)
            out.writerow(header)
            data = [np.degrees(traj.outputs[k]) if k in angle else traj.outputs[k] for k in columns]
            for row in zip(*data):
                out.writerow([f"{x:.10g}" for x in row])
    except OSError as exc:
        raise SpinoptError(f"cannot write the CSV file ({exc.strerror or exc})", path=path,
                           argument="--csv") from None


def error_object(exc: BaseException, status: str, message: str, flags: dict | None = None,
                 traceback_text: str | None = None) -> dict:
    """The ``--json`` form of an outcome without a result: ``status`` (``bad_input``,
    ``internal_error``, ``interrupted``), ``message`` (the line stderr shows) and ``error``: the
    exception's type, the file or directory at fault (``path``), the problem-file key
    (``key``), the Python argument and the flag a user typed (``argument``, ``flag``), the rule
    and fix without those prefixes (``detail``), and with --debug the traceback."""
    error = {"type": "usage" if type(exc).__name__ == "_UsageError" else type(exc).__name__}
    if isinstance(exc, SpinoptError):
        error.update(path=exc.path, key=getattr(exc, "key", None), argument=exc.argument,
                     flag=(flags or {}).get(exc.argument) if getattr(exc, "key", None) is None else None,
                     detail=exc.detail)
    elif isinstance(exc, OSError):
        error.update(path=exc.filename, detail=exc.strerror or str(exc))
    else:
        error.update(detail=str(exc))
    if traceback_text is not None:
        error["traceback"] = traceback_text
    return {"status": status, "message": message, "error": error}


# ----------------------------------------------------------------------------------------------
# The tables of the commands (two columns: what, value)


def solve_rows(problem, result) -> list[tuple[str, str]]:
    sig = result.sigma_deg
    rows = [("problem", problem.name),
            ("find", f"{result.find} ({result.combine.replace('_', ' ')}, {result.surrogate} surrogate)"),
            ("tolerance", "none: the orbit tolerance's" if math.isnan(result.pointing_tolerance) else
             f"{result.pointing_tolerance_deg:.6g} deg" + (" (equivalent)" if result.orbit is not None else "")),
            ("success", "yes" if result.success else f"no ({str(result.status).replace('_', ' ')})")]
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
    if result.orbit is not None:
        rows += result.orbit.rows()
    s, t = result.solver, result.timings
    rows.append(("iterations", f"{result.iterations} surrogate solves, {s.ipopt_iterations} IPOPT "
                               f"iterations, {s.sixdof_burns} 6-DOF burns"))
    rows.append(("time", f"{format_duration(t.total_seconds)} (surrogate "
                         f"{format_duration(t.surrogate_seconds)}, 6-DOF {format_duration(t.sixdof_seconds)})"))
    return rows + [("result", result.message)]


def montecarlo_rows(problem, result, out_dir) -> list[tuple[str, str]]:
    import numpy as np

    s, info = result.statistics, result.info
    steps = result.columns.get("steps")
    model = result.model
    if model == "sixdof" and steps is not None and np.any(steps > 0):
        used = steps[steps > 0]  # the method that ran (info.method: dp5_nonrolling by default)
        model += f" ({info.method or 'fixed'} method, {used.min()} to {used.max()} steps a burn)"
    if info.screen != "off":
        margin = ", ".join(f"{percent(m):.3g} %" for m in info.screen_margin.values() if m is not None)
        model += (f"; screened: the 6-DOF on {info.sixdof_samples} samples ({info.audit_samples} audit, "
                  f"{info.screened_samples} near the tail statistics or the tolerance, {info.validity_samples} "
                  f"outside the surrogate's validity), margins {margin or 'none'}, largest surrogate "
                  f"error {percent(info.surrogate_error_max or 0.0):.3g} %"
                  + (f"; every sample ran: {info.screen_fallback}" if info.screen_fallback else ""))
    rows = [("problem", problem.name), ("model", model),
            ("samples", f"{result.samples} drawn (seed {result.seed}): {result.n_ok} ok, "
                        f"{result.n_rejected} rejected, {result.n_failed} failed"
                        + (f", {result.lost} lost by the cluster" if result.lost else "")),
            ("spin rate", f"{result.spin_rate_rpm:.6g} rpm nominal")]
    if s is not None:
        deg = math.degrees
        if s.mean_std_error is not None:  # a screened run: by control variate, with standard errors
            rows.append(("sigma at burnout", f"mean {deg(s.mean):.4g} +- {deg(s.mean_std_error):.2g} deg, "
                                             f"std {deg(s.std):.4g} +- {deg(s.std_std_error):.2g} deg "
                                             "(control variate), median in "
                                             f"[{deg(s.median_interval[0]):.4g}, {deg(s.median_interval[1]):.4g}] "
                                             f"deg, max {deg(s.max):.4g} deg"))
        else:
            rows.append(("sigma at burnout", f"mean {deg(s.mean):.4g} deg, std {deg(s.std):.4g} deg, "
                                             f"median {deg(s.median):.4g} deg, max {deg(s.max):.4g} deg"))
        bound = ("no bound: " + s.bound.upper_order.message if s.percentile_upper_bound is None else
                 f"at most {deg(s.percentile_upper_bound):.4g} deg with {percent_text(s.confidence)} % confidence "
                 f"(sample {s.bound.upper_order.rank_from_top} from the top)")
        rows.append((f"{percent_text(s.probability)}th percentile", f"{deg(s.percentile_estimate):.4g} deg; {bound}"))
        rows.append(("samples needed", f"{s.samples_needed} for any bound (Wilks)"))
        if s.exceedance is not None:
            e = s.exceedance
            rows.append((f"P(sigma > {deg(s.tolerance):.4g} deg)",
                         f"{e.estimate:.4g} ({e.exceedances} samples), {percent_text(s.confidence)} % interval "
                         f"[{e.interval[0]:.3g}, {e.interval[1]:.3g}]"))
    if getattr(result, "orbit", None) is not None:  # a trajectory run: the orbit at burnout
        from .montecarlo.orbit import text_rows

        rows += text_rows(result.orbit)
    if result.sensitivity is not None and result.sensitivity.shares:
        sens = result.sensitivity
        what = (f"share of E[sigma^2], {sens.model} model" if sens.method == "linear_shares" else
                f"Sobol' total-order index, {sens.runs} {sens.model} runs")
        ranked = sorted(sens.shares.items(), key=lambda kv: -kv[1])
        rows.append(("sensitivity", f"{what}: " + ", ".join(f"{k} {v:.3g}" for k, v in ranked)))
        for q, idx in (getattr(sens, "orbit", None) or {}).items():  # a trajectory run
            top = sorted(idx["total_order"].items(), key=lambda kv: -kv[1])[:4]
            rows.append((f"  {q.replace('_', ' ')}", "total order " + ", ".join(f"{k} {v:.3g}" for k, v in top)))
    if result.surrogate is not None:
        c = result.surrogate
        diff = ("n/a" if c.relative_difference_max is None else
                f"median {percent(c.relative_difference_median):.3g} %, max {percent(c.relative_difference_max):.3g} %")
        rows.append(("linear vs 6-DOF", f"{diff} inside its validity; outside it on "
                                        f"{percent(c.outside_validity):.3g} % of the samples"
                     + ("; the linear model takes the nominal vehicle, so this includes the "
                        "vehicle dispersions" if c.nominal_vehicle else "")))
        if c.control_variate_mean is not None:
            rows.append(("mean, control variate", f"{math.degrees(c.control_variate_mean):.6g} deg "
                         f"+- {math.degrees(c.control_variate_std_error):.2g} (plain "
                         f"+- {math.degrees(c.plain_std_error):.2g}; {c.linear_samples} linear samples)"))
    gone = f", {info.workers_lost} lost" if info.workers_lost else ""
    rows.append(("time", f"{format_duration(info.seconds)} ({info.samples_per_second:.4g} samples/s on "
                         f"{info.scheduler}, {info.workers} worker(s){gone}, {info.threads} thread(s))"))
    if out_dir:
        rows.append(("samples written", f"{out_dir} ({info.chunks} chunks, {info.chunks_resumed} resumed)"))
    return rows + [("status", str(result.status)), ("result", result.message)]
