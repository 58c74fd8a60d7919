"""Figures an engineer puts in a report. Every function returns the figure and never shows it.

The figure layouts mirror NASA TR R-110: body attitude theta against psi (fig. 3), sigma against
time (fig. 4), pitch and yaw Euler angles against time (figs. 5, 6), and sigma at burnout against
spin rate (figs. 7 to 16).
"""

from __future__ import annotations


import matplotlib

matplotlib.use("Agg")  # headless-safe; the CLI and CI have no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .units import RPM  # noqa: E402

SMALL_ANGLE_DEG = 5.0  # the surrogates' validity limit on peak body tilt (spinopt.linear)
MODEL_LABELS = {"sixdof": "6-DOF (truth)", "linear": "linear small-angle", "r110": "R-110 closed form"}
MODEL_STYLES = {"sixdof": dict(color="k", lw=1.8), "linear": dict(color="tab:blue", ls="--", lw=1.4),
                "r110": dict(color="tab:red", ls=":", lw=1.6)}


def _finish(fig, path):
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=130)
    return fig


def _title(result, what: str) -> str:
    name = result.problem.name if result.problem is not None else "stage"
    return f"{name}: {what}"


def plot_trajectory(traj, path=None):
    """Four panels: attitude (R-110 fig. 3), sigma (fig. 4), pitch and yaw (figs. 5, 6)."""
    t = traj.time
    o = traj.outputs
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    ax = axes[0, 0]
    # R-110 fig. 3 shows the last seconds of burning; show the last third of the burn.
    last = t >= t[-1] * 2 / 3
    ax.plot(np.degrees(o["yaw"][last]), np.degrees(o["pitch"][last]), lw=0.9)
    ax.set_xlabel("yaw Euler angle psi [deg]")
    ax.set_ylabel("pitch Euler angle theta [deg]")
    ax.set_title("body attitude, last third of burn (cf. R-110 fig. 3)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)

    ax = axes[0, 1]
    ax.plot(t, np.degrees(o["sigma"]), color="k", lw=1.2)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("sigma [deg]")
    ax.set_title("velocity-vector deviation sigma (cf. R-110 fig. 4)")
    ax.annotate(f"burnout: {traj.sigma_final_deg:.4g} deg", xy=(t[-1], traj.sigma_final_deg),
                xytext=(0.03, 0.92), textcoords="axes fraction")
    ax.grid(True, alpha=0.3)

    for ax, key, label, fig_no in ((axes[1, 0], "pitch", "pitch Euler angle theta", 5),
                                   (axes[1, 1], "yaw", "yaw Euler angle psi", 6)):
        ax.plot(t, np.degrees(o[key]), lw=0.9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{label} [deg]")
        ax.set_title(f"{label} (cf. R-110 fig. {fig_no})")
        ax.grid(True, alpha=0.3)
    fig.suptitle(_title(traj, f"{MODEL_LABELS.get(traj.model, traj.model)}, "
                              f"{traj.spin_rate_rpm:.4g} rpm"))
    return _finish(fig, path)


def plot_sweep(sweep, path=None, *, title: str | None = None, tolerance_deg: float | None = None):
    """sigma at burnout against spin rate, one curve per model (R-110 figs. 7 to 16 form)."""
    fig, ax = plt.subplots(figsize=(8, 5.5))
    rpm = sweep.spin_rate_rpm
    for model, sig in sweep.sigma_deg.items():
        ax.plot(rpm, sig, label=MODEL_LABELS.get(model, model), **MODEL_STYLES.get(model, {}))
    # Where a surrogate's own small-angle check fails, say so on the figure, not only in warnings.
    peaks = getattr(sweep, "peak_body_tilt", {}) or {}
    if "linear" in peaks and "linear" in sweep.sigma:
        outside = np.degrees(peaks["linear"]) > SMALL_ANGLE_DEG
        if np.any(outside):
            ax.fill_between(rpm, 0, 1, where=outside, color="tab:orange", alpha=0.12, step="mid",
                            transform=ax.get_xaxis_transform(),
                            label=f"linear model: body tilt > {SMALL_ANGLE_DEG:g} deg (outside its validity)")
    if tolerance_deg is not None:
        ax.axhline(tolerance_deg, color="tab:green", ls="-.", label=f"tolerance {tolerance_deg:g} deg")
    ax.set_xlabel("spin rate p0 [rpm]")
    ax.set_ylabel("sigma at burnout [deg]")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(title or _title(sweep, "velocity deviation at burnout against spin rate"))
    return _finish(fig, path)


def plot_design(design, path=None):
    """sigma at burnout against spin for a design: the combined surrogate sigma (with the 6-DOF
    corrections), each disturbance's contribution at its design magnitude, the tolerance line and
    the design point (surrogate and 6-DOF)."""
    from .design import LABELS, _combine

    fig, ax = plt.subplots(figsize=(8.5, 5.5))
    scan = design.scan
    if scan:
        rpm = np.asarray(scan["spin_rates"]) / RPM
        contrib = np.degrees(np.asarray(scan["contributions"]))
        names = list(LABELS)
        for i, name in enumerate(names):
            if np.any(contrib[:, i] > 0):
                ax.plot(rpm, contrib[:, i], lw=1.0, ls="--", label=f"{LABELS[name]} alone")
        total = _combine(contrib, design.combine)
        ax.plot(rpm, total, color="k", lw=1.8,
                label=f"combined ({design.combine.replace('_', ' ')}), {design.surrogate} surrogate")
    ax.axhline(design.pointing_tolerance_deg, color="tab:green", ls="-.",
               label=f"tolerance {design.pointing_tolerance_deg:.4g} deg")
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
    name = design.problem.name if design.problem is not None else "stage"
    ax.set_title(f"{name}\n{what} for sigma <= {design.pointing_tolerance_deg:.4g} deg{status}")
    return _finish(fig, path)
