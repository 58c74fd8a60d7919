"""Figures an engineer puts in a report. Every function returns the figure and never shows it.

The layouts mirror NASA TR R-110: body attitude theta against psi (fig. 3), sigma against time
(fig. 4), pitch and yaw Euler angles against time (figs. 5, 6), sigma at burnout against spin rate
(figs. 7 to 16). Figures are ``matplotlib.figure.Figure`` objects made without pyplot, so nothing
here touches pyplot's global state or needs a display.

The plots of results take ``ax=``, as python-control's do: ``None`` draws on a new ``Figure``
(laid out and returned as before), an ``Axes`` draws the headline panel into it (sigma against
time, against spin, its histogram), and an array of as many Axes as the figure has panels draws
every panel; the caller's figure is then neither laid out nor titled. ``axes_of(fig, ax)`` gives
back the Axes drawn into, which the results' ``.plot`` returns.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .models import MODELS
from .models.linear import combine
from .models.validity import SMALL_ANGLE_LIMIT, outside_validity
from .text import percent, percent_text
from .units import RPM
from .vehicle import DISTURBANCE_LABELS

MODEL_STYLES = {"sixdof": dict(color="k", lw=1.8), "linear": dict(color="tab:blue", ls="--", lw=1.4),
                "r110": dict(color="tab:red", ls=":", lw=1.6)}
# The Euler angles of the 6-DOF outputs, R-110 eq. A13 order.
EULER_SEQUENCE = "Euler angles z-y-x (yaw psi, then pitch theta, then roll phi; R-110 eq. A13)"
# A sigma axis spans more than this ratio: plot it on a log scale.
LOG_AXIS_RATIO = 30.0
TITLE_WIDTH = 70  # characters per title line at the default figure widths
DPI = 130
LABELS = DISTURBANCE_LABELS  # in DISTURBANCE_NAMES order, the columns of a design's contributions


def _label(model: str) -> str:
    return MODELS[model].label if model in MODELS else model


def _title(fig_or_ax, text: str, *, suptitle: bool = False):
    """Set a title wrapped to fit the figure width, and remember it on the figure."""
    wrapped = "\n".join(textwrap.wrap(text, TITLE_WIDTH))
    if suptitle:
        fig_or_ax.suptitle(wrapped)
        fig = fig_or_ax
    else:
        fig_or_ax.set_title(wrapped, fontsize=10)
        fig = fig_or_ax.figure
    if not getattr(fig, "spinopt_title", None):
        fig.spinopt_title = text


def _finish(fig: Figure, path=None, own: bool = True) -> Figure:
    """Lay out a figure made here (not a caller's, whose layout is theirs) and write it."""
    if own:
        fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=DPI)
    return fig


def _given_axes(ax, panels: tuple[str, ...], shape: tuple[int, ...], what: str, headline: str | None = None):
    """The caller's ``ax``: (figure, axes, every panel?). One Axes takes the ``headline`` panel
    (default ``panels[0]``); an array must hold one Axes a panel, in the order of ``panels`` (the
    figure's layout, row by row), and is reshaped to ``shape``."""
    headline = headline or panels[0]
    from matplotlib.axes import Axes

    if isinstance(ax, Axes):
        return ax.figure, ax, False
    arr = np.asarray(ax, dtype=object)
    if arr.size != len(panels) or not all(isinstance(a, Axes) for a in arr.flat):
        from .errors import SpinoptError

        raise SpinoptError(f"{what} draws {len(panels)} panels ({', '.join(panels)}): give one "
                           f"matplotlib Axes for the {headline} panel alone, or {len(panels)} Axes "
                           f"for all of them; got {_describe_axes(ax)}", argument="ax")
    return arr.flat[0].figure, arr.reshape(shape) if len(shape) == 2 and shape[1] > 1 else arr.ravel(), True


def _describe_axes(ax) -> str:
    try:
        return f"{len(ax)} objects"
    except TypeError:
        return type(ax).__name__


def _new(fig: Figure, axes) -> Figure:
    """Remember the Axes of a figure made here (``axes_of``)."""
    fig.spinopt_axes = axes
    return fig


def _single(ax, figsize, what: str):
    """(figure, Axes, made here?) of a one-panel plot: a new figure, or the caller's Axes."""
    if ax is None:
        fig = Figure(figsize=figsize)
        return _new(fig, fig.subplots(1, 1)), fig.spinopt_axes, True
    fig, given, _ = _given_axes(ax, ("main",), (1,), what)
    return fig, given if not isinstance(given, np.ndarray) else given[0], False


def axes_of(fig: Figure, ax=None):
    """The Axes a plot drew into: the caller's ``ax`` when given, else those of the new figure (one
    Axes, or an array in the figure's layout)."""
    return ax if ax is not None else getattr(fig, "spinopt_axes", fig.axes)


def save(fig: Figure, directory, name: str) -> tuple[str, str]:
    """Write ``fig`` as ``directory/name``; returns (name, the figure's title)."""
    _finish(fig, Path(directory) / name)
    return name, getattr(fig, "spinopt_title", name)


def _name(result) -> str:
    return result.problem.name if getattr(result, "problem", None) is not None else "stage"


def _disturbance_text(problem) -> str:
    """The active disturbances with their magnitudes, for titles."""
    if problem is None:
        return ""
    from .units import DISPLAY_UNITS, format_quantity

    parts = [f"{LABELS[n]} {format_quantity(getattr(problem.disturbances, n).value, DISPLAY_UNITS[n], 3)}"
             for n in problem.disturbances.active()]
    return ", ".join(parts) if parts else "no disturbance"


def _sigma_axis(ax, values_deg) -> None:
    """Log scale where sigma spans more than ``LOG_AXIS_RATIO``, else linear from zero."""
    v = np.asarray([x for x in np.ravel(values_deg) if np.isfinite(x) and x > 0])
    if v.size and v.max() / v.min() > LOG_AXIS_RATIO:
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    else:
        ax.set_ylim(bottom=0)
        ax.grid(True, alpha=0.3)


def plot_trajectory(traj, path=None, *, ax=None) -> Figure:
    """Four panels: attitude (R-110 fig. 3), sigma (fig. 4), pitch and yaw (figs. 5, 6); into
    ``ax`` (one Axes: sigma alone; four: every panel) when given (module notes)."""
    t, o = traj.time, traj.outputs
    if ax is None:
        fig = Figure(figsize=(11, 8.5))
        axes, full, own = _new(fig, fig.subplots(2, 2)).spinopt_axes, True, True
    else:
        fig, axes, full = _given_axes(ax, ("attitude", "sigma", "pitch", "yaw"), (2, 2), "plot_trajectory",
                                      headline="sigma")
        own = False
    if not full:
        _sigma_panel(axes, traj)
        return _finish(fig, path, own)
    ax = axes[0, 0]
    # R-110 fig. 3 shows the last seconds of burning; show the last third of the burn.
    last = t >= t[-1] * 2 / 3
    ax.plot(np.degrees(o["yaw"][last]), np.degrees(o["pitch"][last]), lw=0.9)
    ax.set_xlabel("yaw Euler angle psi [deg]")
    ax.set_ylabel("pitch Euler angle theta [deg]")
    _title(ax, "body attitude, last third of the burn (cf. R-110 fig. 3)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)

    _sigma_panel(axes[0, 1], traj)

    for ax, key, label, fig_no in ((axes[1, 0], "pitch", "pitch Euler angle theta", 5),
                                   (axes[1, 1], "yaw", "yaw Euler angle psi", 6)):
        ax.plot(t, np.degrees(o[key]), lw=0.9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{label} [deg]")
        _title(ax, f"{label} (cf. R-110 fig. {fig_no})")
        ax.grid(True, alpha=0.3)
    problem = traj.problem
    if own:
        _title(fig, f"{_name(traj)}: {_label(traj.model)}, {traj.spin_rate_rpm:.4g} rpm, "
                    f"{_disturbance_text(problem)}; {EULER_SEQUENCE}", suptitle=True)
    return _finish(fig, path, own)


def _sigma_panel(ax, traj) -> None:
    """sigma against time, with its burnout value (R-110 fig. 4)."""
    t = traj.time
    ax.plot(t, np.degrees(traj.outputs["sigma"]), color="k", lw=1.2)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("sigma [deg]")
    _title(ax, "velocity-vector deviation sigma (cf. R-110 fig. 4)")
    ax.annotate(f"burnout: {traj.sigma_final_deg:.4g} deg", xy=(t[-1], traj.sigma_final_deg),
                xytext=(0.03, 0.92), textcoords="axes fraction")
    ax.grid(True, alpha=0.3)


def plot_sweep(sweep, path=None, *, title: str | None = None, tolerance_deg: float | None = None,
               ax=None) -> Figure:
    """sigma at burnout against spin rate, one curve per model (R-110 figs. 7 to 16 form).

    With the 6-DOF and a surrogate, a lower panel shows each surrogate's error against the 6-DOF
    [%], so curves that lie on top of each other above stay readable (given ``ax``: when it holds
    two Axes). Where the linear model flags itself (``validity.outside_validity``) the spins are
    shaded.
    """
    surrogates = [m for m in sweep.models if m != "sixdof"]
    panel = "sixdof" in sweep.models and bool(surrogates)
    own = ax is None
    if own:
        fig = Figure(figsize=(8.5, 7.5 if panel else 5.5))
        if panel:
            ax, err_ax = _new(fig, fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})).spinopt_axes
        else:
            ax, err_ax = _new(fig, fig.subplots(1, 1)).spinopt_axes, None
    elif panel:
        fig, given, full = _given_axes(ax, ("sigma", "surrogate error"), (2,), "plot_sweep")
        ax, err_ax = (given[0], given[1]) if full else (given, None)
    else:
        fig, ax, _ = _given_axes(ax, ("sigma",), (1,), "plot_sweep")
        ax, err_ax = (ax if not isinstance(ax, np.ndarray) else ax[0]), None
    rpm = sweep.spin_rate_rpm
    markers = len(rpm) <= 40
    for model, sig in sweep.sigma_deg.items():
        ax.plot(rpm, sig, label=_label(model), marker="." if markers else None, **MODEL_STYLES.get(model, {}))
    peaks = getattr(sweep, "peak_body_tilt", {}) or {}
    if "linear" in peaks and sweep.problem is not None:
        outside = outside_validity(sweep.problem.vehicle, sweep.spin_rates, peaks["linear"])
        if np.any(outside):
            for a in (ax, err_ax) if err_ax is not None else (ax,):
                a.fill_between(rpm, 0, 1, where=outside, color="tab:orange", alpha=0.15, step="mid",
                               transform=a.get_xaxis_transform(),
                               label=f"linear model outside its validity (tilt > "
                                     f"{math.degrees(SMALL_ANGLE_LIMIT):g} deg or nutation phase drift)"
                               if a is ax else None)
    if tolerance_deg is not None:
        ax.axhline(tolerance_deg, color="tab:green", ls="-.", label=f"tolerance {tolerance_deg:g} deg")
    ax.set_ylabel("sigma at burnout [deg]")
    _sigma_axis(ax, list(sweep.sigma_deg.values()))
    ax.legend(fontsize=8)
    if err_ax is not None:
        truth = sweep.sigma["sixdof"]
        with np.errstate(divide="ignore", invalid="ignore"):
            for m in surrogates:
                err_ax.plot(rpm, percent(sweep.sigma[m] / truth - 1), **MODEL_STYLES.get(m, {}),
                            label=f"{_label(m)} - 6-DOF")
        err_ax.axhline(0.0, color="k", lw=0.8)
        err_ax.set_ylabel("error vs 6-DOF [%]")
        err_ax.grid(True, alpha=0.3)
        err_ax.legend(fontsize=8)
    (err_ax or ax).set_xlabel("spin rate p0 [rpm]")
    _title(ax, title or f"{_name(sweep)}: sigma at burnout against spin rate; "
                        f"{_disturbance_text(sweep.problem)}")
    return _finish(fig, path, own)


def _tolerance_label(design) -> str:
    """The tolerance line's legend: an orbit-tolerance design's is its equivalent on sigma."""
    if getattr(design, "orbit", None) is not None:
        return f"equivalent tolerance {design.pointing_tolerance_deg:.4g} deg (the orbit tolerance's, 6-DOF in orbit)"
    return f"tolerance {design.pointing_tolerance_deg:.4g} deg"


def _tolerance_text(design) -> str:
    """What the design holds, for its title: sigma's bound, or the orbit tolerance's bounds."""
    orbit = getattr(design, "orbit", None)
    if orbit is not None and orbit.checks:
        return ", ".join(c.requirement.describe() for c in orbit.checks)
    return f"sigma <= {design.pointing_tolerance_deg:.4g} deg"


def plot_design(design, path=None, *, ax=None) -> Figure:
    """sigma at burnout against spin for a design: the combined surrogate sigma (with the 6-DOF
    corrections), each disturbance's contribution at its design magnitude, the tolerance line and
    the design point (surrogate and 6-DOF); spins where the surrogate is outside its validity are
    shaded. Into ``ax`` when given."""
    fig, ax, own = _single(ax, (8.5, 5.8), "plot_design")
    scan = design.scan
    if scan is not None:
        rpm = np.asarray(scan.spin_rates) / RPM
        contrib = np.degrees(np.asarray(scan.contributions))
        for i, name in enumerate(LABELS):
            if np.any(contrib[:, i] > 0):
                ax.plot(rpm, contrib[:, i], lw=1.0, ls="--", label=f"{LABELS[name]} alone")
        total = combine(contrib, design.combine)
        ax.plot(rpm, total, color="k", lw=1.8,
                label=f"combined ({design.combine.replace('_', ' ')}), {design.surrogate} surrogate")
        tilt = getattr(scan, "peak_body_tilt", None)
        if tilt is not None and design.problem is not None:
            outside = outside_validity(design.problem.vehicle, scan.spin_rates, tilt)
            if np.any(outside):
                ax.fill_between(rpm, 0, 1, where=outside, color="tab:orange", alpha=0.15, step="mid",
                                transform=ax.get_xaxis_transform(),
                                label="surrogate outside its validity (worst-case tilt)")
    ax.axhline(design.pointing_tolerance_deg, color="tab:green", ls="-.", label=_tolerance_label(design))
    if design.spin_rate is not None:
        sig = design.sigma_deg
        ax.plot([design.spin_rate_rpm], [sig["surrogate"]], "o", color="tab:red", ms=7,
                label=f"design {design.spin_rate_rpm:.4g} rpm (surrogate)")
        if "sixdof" in sig:
            ax.plot([design.spin_rate_rpm], [sig["sixdof"]], "x", color="k", ms=10, mew=2,
                    label=f"6-DOF check {sig['sixdof']:.4g} deg")
    ax.set_xlabel("spin rate p0 [rpm]")
    ax.set_ylabel("sigma at burnout [deg]")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    what = {"min_spin_rate": "minimum spin rate", "budget": "misalignment budget",
            "spin_and_budget": "spin rate and budget"}.get(design.find, design.find)
    status = "" if design.success else ", not met"
    _title(ax, f"{_name(design)}: {what} for {_tolerance_text(design)}{status}")
    return _finish(fig, path, own)


def plot_attitude_comparison(trajectories: dict, path=None, *, last_seconds: float = 5.0) -> Figure:
    """Body attitude theta against psi for several models, the last seconds of the burn (R-110
    fig. 3)."""
    fig = Figure(figsize=(7, 6.5))
    ax = fig.subplots(1, 1)
    for m, tr in trajectories.items():
        last = tr.time >= tr.time[-1] - last_seconds
        ax.plot(np.degrees(tr["yaw"][last]), np.degrees(tr["pitch"][last]), label=_label(m),
                **MODEL_STYLES.get(m, {}))
    ax.set_xlabel("yaw Euler angle psi [deg]")
    ax.set_ylabel("pitch Euler angle theta [deg]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    tr = next(iter(trajectories.values()))
    _title(ax, f"R-110 fig. 3: body attitude, last {last_seconds:g} s of burning; "
               f"{tr.spin_rate_rpm:.4g} rpm, {_disturbance_text(tr.problem)}; {EULER_SEQUENCE}")
    return _finish(fig, path)


def plot_history_comparison(trajectories: dict, key: str, figure_number: int, path=None) -> Figure:
    """One time history (``sigma``, ``pitch`` or ``yaw``) for several models (R-110 figs. 4-6),
    with the surrogates' difference from the 6-DOF in a lower panel."""
    labels = {"sigma": "sigma", "pitch": "pitch Euler angle theta", "yaw": "yaw Euler angle psi"}
    fig = Figure(figsize=(8.5, 7))
    ax, diff_ax = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    truth = trajectories.get("sixdof")
    for m, tr in trajectories.items():
        ax.plot(tr.time, np.degrees(tr[key]), label=_label(m), **MODEL_STYLES.get(m, {}))
        if truth is not None and m != "sixdof":
            ref = np.interp(tr.time, truth.time, truth[key])
            diff_ax.plot(tr.time, np.degrees(tr[key] - ref), label=f"{_label(m)} - 6-DOF",
                         **MODEL_STYLES.get(m, {}))
    ax.set_ylabel(f"{labels[key]} [deg]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    diff_ax.set_ylabel("difference [deg]")
    diff_ax.set_xlabel("time [s]")
    diff_ax.grid(True, alpha=0.3)
    diff_ax.legend(fontsize=8)
    tr = next(iter(trajectories.values()))
    euler = f"; {EULER_SEQUENCE}" if key != "sigma" else ""
    _title(ax, f"R-110 fig. {figure_number}: {labels[key]} against time; undamped, "
               f"{tr.spin_rate_rpm:.4g} rpm, {_disturbance_text(tr.problem)}{euler}")
    return _finish(fig, path)


def plot_linearity(magnitudes, sigma_by_spin: dict, xlabel: str, figure_number: int, what: str,
                   path=None) -> Figure:
    """6-DOF sigma at burnout against a disturbance's magnitude at several spins (R-110 figs. 9,
    12, 15), each with the straight line through zero and its last point."""
    fig = Figure(figsize=(8, 5.2))
    ax = fig.subplots(1, 1)
    x = np.asarray(magnitudes, dtype=float)
    for rpm, sig in sigma_by_spin.items():
        line = ax.plot(x, np.degrees(sig), "o", label=f"{rpm:g} rpm")[0]
        ax.plot(x, np.degrees(sig[-1] / x[-1] * x), lw=0.8, color=line.get_color())
    ax.set_xlabel(xlabel)
    ax.set_ylabel("sigma at burnout [deg]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, title="6-DOF (markers), straight line through zero")
    _title(ax, f"R-110 fig. {figure_number}: sigma against {what} (6-DOF, undamped)")
    return _finish(fig, path)


# ----------------------------------------------------------------------------------------------
# Monte Carlo


def _statistic_lines(ax, stats, *, vertical: bool = True) -> None:
    """The tolerance, the percentile estimate and its upper bound as lines [deg]."""
    line = ax.axvline if vertical else ax.axhline
    if stats.tolerance is not None:
        line(math.degrees(stats.tolerance), color="tab:green", ls="-.",
             label=f"tolerance {math.degrees(stats.tolerance):.4g} deg")
    line(math.degrees(stats.percentile_estimate), color="tab:red", ls="--",
         label=f"{percent_text(stats.probability)}th percentile {math.degrees(stats.percentile_estimate):.4g} deg")
    if stats.percentile_upper_bound is not None:
        line(math.degrees(stats.percentile_upper_bound), color="tab:red", ls=":",
             label=f"its {percent_text(stats.confidence)} % upper bound "
                   f"{math.degrees(stats.percentile_upper_bound):.4g} deg")


def covariance_ellipse(x, y, k: float, points: int = 181) -> tuple[np.ndarray, np.ndarray]:
    """The ellipse of Mahalanobis distance ``k`` about the mean of the points (x, y) (its
    sample covariance): the 1-, 2-, 3-sigma ellipses of a bivariate normal for k = 1, 2, 3."""
    cov = np.cov(np.vstack([x, y]))
    vals, vecs = np.linalg.eigh(cov)
    t = np.linspace(0.0, 2.0 * np.pi, points)
    circle = np.vstack([np.cos(t), np.sin(t)]) * (k * np.sqrt(np.maximum(vals, 0.0)))[:, None]
    e = vecs @ circle
    return np.mean(x) + e[0], np.mean(y) + e[1]


def plot_monte_carlo(result, path=None, *, ax=None) -> Figure:
    """Four panels of a Monte Carlo: the histogram and the empirical CDF of sigma at burnout with
    the tolerance and the percentile with its upper bound; gamma against lambda at burnout (R-110
    eq. A14) with the 1-, 2- and 3-sigma covariance ellipses; the sensitivity shares. Into ``ax``
    when given (one Axes: the histogram alone; four: every panel)."""
    own = ax is None
    if own:
        fig = Figure(figsize=(11, 8.5))
        axes, full = _new(fig, fig.subplots(2, 2)).spinopt_axes, True
    else:
        fig, axes, full = _given_axes(ax, ("histogram", "CDF", "gamma-lambda", "sensitivity"), (2, 2),
                                      "plot_monte_carlo")
    ok = result.ok
    sig = np.degrees(result.sigma[ok])
    stats = result.statistics
    ax = axes[0, 0] if full else axes
    if sig.size:
        ax.hist(sig, bins=min(80, max(10, int(np.sqrt(sig.size)))), color="0.6", edgecolor="0.4", lw=0.3)
    if stats is not None:
        _statistic_lines(ax, stats)
    ax.set_xlabel("sigma at burnout [deg]")
    ax.set_ylabel("samples")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    _title(ax, f"sigma at burnout, {result.n_ok} samples ({result.model})")
    if not full:
        return _finish(fig, path, own)

    ax = axes[0, 1]
    if sig.size:
        xs = np.sort(sig)
        ax.plot(xs, np.arange(1, xs.size + 1) / xs.size, color="k", lw=1.2, drawstyle="steps-post")
    if stats is not None:
        _statistic_lines(ax, stats)
        ax.axhline(stats.probability, color="0.5", lw=0.8)
    ax.set_xlabel("sigma at burnout [deg]")
    ax.set_ylabel("fraction of samples at or below")
    ax.grid(True, alpha=0.3)
    _title(ax, "empirical CDF of sigma")

    ax = axes[1, 0]
    lam, gam = np.degrees(result.lambda_[ok]), np.degrees(result.gamma[ok])
    if lam.size:
        ax.plot(lam, gam, ".", ms=1.5, color="tab:blue", alpha=0.4, rasterized=True)
    if lam.size > 2:
        for k, ls in ((1, "-"), (2, "--"), (3, ":")):
            ex, ey = covariance_ellipse(lam, gam, k)
            ax.plot(ex, ey, color="k", ls=ls, lw=1.0, label=f"{k}-sigma ellipse (sample covariance)")
        ax.legend(fontsize=7)
    ax.set_xlabel("lambda at burnout [deg]")
    ax.set_ylabel("gamma at burnout [deg]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    _title(ax, "flight-path angles at burnout (R-110 eq. A14)")

    ax = axes[1, 1]
    sens = result.sensitivity
    if sens is not None and sens.shares:
        names = list(sens.shares)
        y = np.arange(len(names))
        if sens.first_order is not None:
            ax.barh(y + 0.2, [sens.total_order[n] for n in names], height=0.4, color="tab:blue",
                    label="total order")
            ax.barh(y - 0.2, [sens.first_order[n] for n in names], height=0.4, color="tab:orange",
                    label="first order")
            ax.legend(fontsize=7)
            what = f"Sobol' indices of sigma ({sens.model}, {sens.runs} runs)"
        else:
            ax.barh(y, [sens.shares[n] for n in names], color="tab:blue")
            what = f"share of E[sigma^2] ({sens.model} model, exact)"
        ax.set_yticks(y, [LABELS.get(n, n.replace("_", " ")) for n in names], fontsize=8)
        ax.set_xlim(left=0)
        ax.grid(True, axis="x", alpha=0.3)
        _title(ax, what)
    else:
        ax.axis("off")
        ax.text(0.5, 0.5, "no sensitivity analysis", ha="center", va="center")
    if own:
        _title(fig, f"{_name(result)}: Monte Carlo of sigma at burnout, {result.samples} samples, seed "
                    f"{result.seed}, {result.spin_rate_rpm:.4g} rpm nominal", suptitle=True)
    return _finish(fig, path, own)


def plot_orbit_dispersion(result, path=None, *, ax=None) -> Figure:
    """Two panels of a trajectory Monte Carlo (``MonteCarloResult.orbit``): the perigee against
    the apogee altitude of every ok sample, with the undisturbed orbit and the box of
    ``monte_carlo.orbit_tolerance``'s perigee and apogee bounds when given; the histogram of the
    inclination with its percentile interval and the tolerance's inclination bounds. Into ``ax``
    when given (one Axes: the scatter alone; two: both panels). Escape orbits (no apogee) are
    left out of the scatter and counted in its title."""
    if getattr(result, "orbit", None) is None:
        from .errors import SpinoptError

        raise SpinoptError("plot_orbit draws the orbit at burnout of a trajectory run: this run has "
                           "no trajectory section", argument="result")
    own = ax is None
    if own:
        fig = Figure(figsize=(11, 4.5))
        axes, full = _new(fig, fig.subplots(1, 2)).spinopt_axes, True
    else:
        fig, axes, full = _given_axes(ax, ("perigee-apogee", "inclination"), (2,), "plot_orbit_dispersion")
    ok = result.ok
    per, apo = result["perigee_altitude"][ok] / 1e3, result["apogee_altitude"][ok] / 1e3
    bound = np.isfinite(apo)
    orbit = result.orbit
    tol = {} if result.problem is None or result.problem.monte_carlo is None or \
        result.problem.monte_carlo.orbit_tolerance is None else result.problem.monte_carlo.orbit_tolerance.bounds
    a = axes[0] if full else axes
    a.plot(apo[bound], per[bound], ".", ms=2, color="tab:blue", alpha=0.5, rasterized=True, label="samples")
    u = orbit.undisturbed
    if u.get("apogee_altitude") is not None:
        a.plot([u["apogee_altitude"] / 1e3], [u["perigee_altitude"] / 1e3], "k+", ms=10, label="undisturbed")
    box = [(tol.get(n).minimum if tol.get(n) else None, tol.get(n).maximum if tol.get(n) else None)
           for n in ("apogee_altitude", "perigee_altitude")]
    for (lo, hi), line in zip(box, (a.axvline, a.axhline)):
        for v in (lo, hi):
            if v is not None:
                line(v / 1e3, color="tab:red", ls="--", lw=1.0)
    if any(v is not None for pair in box for v in pair):
        a.plot([], [], color="tab:red", ls="--", lw=1.0, label="orbit tolerance")
    a.set_xlabel("apogee altitude [km]")
    a.set_ylabel("perigee altitude [km]")
    a.legend(fontsize=7)
    a.grid(True, alpha=0.3)
    escape = int(np.count_nonzero(~bound))
    _title(a, f"perigee against apogee, {int(bound.sum())} samples" + (f" ({escape} escape)" if escape else ""))
    if not full:
        return _finish(fig, path, own)
    a = axes[1]
    inc = np.degrees(result["inclination"][ok])
    inc = inc[np.isfinite(inc)]
    if inc.size:
        a.hist(inc, bins=min(80, max(10, int(np.sqrt(inc.size)))), color="0.6", edgecolor="0.4", lw=0.3)
    q = orbit.quantities["inclination"]
    for v, level in ((q.lower, q.lower_probability), (q.upper, q.upper_probability)):
        label = f"{percent_text(level)} % percentile"
        if v is not None and np.isfinite(v):
            a.axvline(np.degrees(v), color="k", ls=":", lw=1.0, label=label)
    t = tol.get("inclination")
    if t is not None:
        lines = [t.minimum, t.maximum]
        if t.max_deviation is not None and u.get("inclination") is not None:
            lines += [u["inclination"] - t.max_deviation, u["inclination"] + t.max_deviation]
        for k, v in enumerate(v for v in lines if v is not None):
            a.axvline(np.degrees(v), color="tab:red", ls="--", lw=1.0, label="orbit tolerance" if k == 0 else None)
    a.set_xlabel("inclination [deg]")
    a.set_ylabel("samples")
    a.legend(fontsize=7)
    a.grid(True, alpha=0.3)
    _title(a, "inclination at burnout")
    if own:
        _title(fig, f"{_name(result)}: the orbit at burnout, {result.samples} samples, seed {result.seed}",
               suptitle=True)
    return _finish(fig, path, own)


def plot_probabilistic_design(design, path=None, *, ax=None) -> Figure:
    """A probabilistic design: the surrogate's upper confidence bound of the percentile of sigma
    against spin (or against the common dispersion scale, for a budget) on the fixed samples,
    the tolerance, and the answer with its 6-DOF check. Into ``ax`` when given."""
    fig, ax, own = _single(ax, (8.5, 5.8), "plot_probabilistic_design")
    stats = design.statistics
    scan = stats.statistic_scan
    pct = f"{percent_text(stats.probability)}th percentile"
    if scan is not None:
        x = np.asarray(scan.values)
        x = x / RPM if design.find == "min_spin_rate" else x
        ax.plot(x, np.degrees(scan.bound), color="k", lw=1.6,
                label=f"{pct} of sigma, {percent_text(stats.confidence)} % upper bound (linear surrogate, "
                      f"{scan.samples} samples, final correction)")
    ax.axhline(design.pointing_tolerance_deg, color="tab:green", ls="-.", label=_tolerance_label(design))
    point = design.spin_rate_rpm if design.find == "min_spin_rate" else stats.dispersion_scale
    if point is not None and design.sigma:
        sig = design.sigma_deg
        if "surrogate" in sig:
            ax.plot([point], [sig["surrogate"]], "o", color="tab:red", ms=7, label="design (surrogate)")
        if "sixdof" in sig:
            ax.plot([point], [sig["sixdof"]], "x", color="k", ms=10, mew=2,
                    label=f"6-DOF Monte Carlo {sig['sixdof']:.4g} deg")
    ax.set_xlabel("spin rate p0 [rpm]" if design.find == "min_spin_rate"
                  else "common scale of the dispersions' magnitudes")
    ax.set_ylabel(f"{pct} of sigma at burnout [deg]")
    _sigma_axis(ax, np.degrees(scan.bound) if scan is not None else [])
    ax.legend(fontsize=8)
    what = "minimum spin rate" if design.find == "min_spin_rate" else "dispersion budget"
    status = "" if design.success else ", not met"
    _title(ax, f"{_name(design)}: {what} for {_tolerance_text(design)} in "
               f"{percent_text(stats.probability)} % of flights ({percent_text(stats.confidence)} % confidence){status}")
    return _finish(fig, path, own)
