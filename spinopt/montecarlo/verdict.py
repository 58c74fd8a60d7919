"""What a Monte Carlo run says about itself: its status and message (``verdict``, and
``screened_verdict`` for a screened run: ok, partial when samples were lost or the run stopped
early, failed), the sign-off sentence (``sign_off``), and the warnings its samples call for
(``run_warnings``: the rejected and failed samples, the linear model's validity, the 6-DOF's
integration error where the sign-off rests on it).

Probabilities and shares are fractions here, as in the rest of the API; the text shows them in
percent (``spinopt.text.percent``).
"""

from __future__ import annotations

import math

import numpy as np

from ..models.validity import TIERS
from ..problem import Problem
from ..status import Status
from ..text import percent, percent_text
from . import analysis
from .sampling import FAILED, OK, REJECTED

# A share of samples outside the linear model's validity above this is worth a warning.
VALIDITY_SHARE_WARNING = 0.01


def verdict(lost_chunks: dict, lost: int, n: int, present: int, total: int, columns: dict, stats,
             reasons: dict, store) -> tuple[Status, str]:
    """The run's status and message: partial (samples lost, or stopped early), failed, or ok."""
    if lost_chunks:
        why = sorted(set(lost_chunks.values()))
        shown = "; ".join(why[:3]) + (f"; and {len(why) - 3} more" if len(why) > 3 else "")
        if store is not None:
            how = (f"continue with resume (--resume) and the same out_dir (--out {store.directory}): "
                   "it computes exactly the lost samples")
        else:
            how = ("nothing was written to disk, so run again, and give out_dir (--out DIR) to keep "
                   "finished chunks so that a resume can continue a run")
        return Status.PARTIAL, (f"{lost} of {n} samples were lost by the cluster, not by the model "
                                f"({shown}); they are not counted or stored: {how}")
    if not columns:
        return Status.PARTIAL, "no chunk evaluated (max_chunks = 0)"
    if present < total:
        return Status.PARTIAL, (f"stopped after {present} of {total} chunks ({len(columns['sigma'])} "
                                f"of {n} samples): continue with resume"
                                + (" (--resume)" if store is not None else ""))
    if stats is None:
        return Status.FAILED, f"no sample could be run: {', '.join(reasons) or 'all failed'}"
    return Status.OK, sign_off(stats)


def screened_verdict(out, n: int, columns: dict, stats, reasons: dict, store) -> tuple[Status, str]:
    """A screened run's status and message (``tail.TailRun`` ``out``): partial when its 6-DOF phase
    lost samples or stopped early (``max_chunks``), failed, or ok."""
    if out.lost:
        status, message = verdict(out.lost, out.lost_samples, n, 0, 0, columns, stats, reasons, store)
        return status, "the screen's 6-DOF phase: " + message
    if out.stopped:
        return Status.PARTIAL, (f"stopped after {out.batches} 6-DOF batches of the screened tail "
                                f"(max_chunks): continue with resume" + (" (--resume)" if store else ""))
    if stats is None:
        return Status.FAILED, f"no sample could be run: {', '.join(reasons) or 'all failed'}"
    return Status.OK, sign_off(stats)


def accuracy_warnings(sigma: np.ndarray, error: np.ndarray, stats) -> list[str]:
    """The 6-DOF's error estimates where the sign-off rests on them: the samples at or above the
    percentile estimate, and those whose estimate could carry them across the tolerance (every
    sample's worst estimate is in ``MonteCarloResult.integration_error`` all the same)."""
    from ..models import sixdof_error

    if stats is None:
        return []
    tail = sigma >= stats.percentile_estimate
    out = []
    note = sixdof_error.warning(sigma[tail], error[tail], f" on {int(tail.sum())} samples at or above "
                                "the percentile estimate")
    if note:
        out.append(note)
    if stats.tolerance is not None:
        close = np.abs(sigma - stats.tolerance) <= error
        if close.any():
            out.append(f"{int(close.sum())} samples are within their integration-error estimate of the "
                       "tolerance, so the exceedance count may be off by as many: raise "
                       "steps_per_revolution")
    return out


def run_warnings(problem: Problem, run, columns: dict, stats) -> list[str]:
    model = run.model
    out = []
    if not columns:
        return out
    status = columns["status"]
    ok = status == OK
    vehicle = problem.dispersions.vehicle_names
    if model == "r110":
        out += analysis.r110_warnings(problem)
    if model == "linear" and vehicle and problem.vehicle.jet_damping != "none":
        out.append(f"model linear: the vehicle dispersions ({', '.join(vehicle)}) are carried by the "
                   "surrogate's scale laws, all but their change of the jet damping (its profile "
                   "stays the nominal one in stretched time); run model sixdof for it")
    note = analysis.rejected_warning(status, run.probability, run.rejected)
    if note:
        out.append(note)
    if ok.any():
        tiers = columns["validity_tier"][ok]
        share = float(np.count_nonzero(tiers > 0)) / len(tiers)
        if share > VALIDITY_SHARE_WARNING:
            worst = TIERS[int(tiers.max())]
            text = (f"the {'R-110' if model == 'r110' else 'linear'} model's small-angle limits may not "
                    f"hold on {percent(share):.3g} % of the "
                    f"samples (validity tier up to {worst} by the bound on the peak body tilt, up to "
                    f"{math.degrees(float(np.nanmax(columns['peak_body_tilt_bound'][ok]))):.3g} deg)")
            out.append(text + (": rely on model sixdof" if model != "sixdof" else
                               ": the 6-DOF is the answer; the surrogate comparison is indicative there"))
    rejected = int(np.count_nonzero(status == REJECTED))
    if rejected:
        out.append(f"{rejected} of {len(status)} samples rejected as outside the dispersion model "
                   "(see reasons); " + ("they are left out of the statistics" if run.rejected == "exclude"
                                        else "the tail statistics count them as exceeding every sample"))
    failed = int(np.count_nonzero(status == FAILED))
    if failed:
        out.append(f"{failed} of {len(status)} samples failed; the tail statistics count them as worse "
                   "than every sample")
    if stats is not None and stats.percentile_upper_bound is None:
        out.append(stats.bound.upper_order.message)
    if ok.any() and "integration_error" in columns:
        out += accuracy_warnings(columns["sigma"][ok], columns["integration_error"][ok], stats)
    return out


def sign_off(stats) -> str:
    p = f"{percent_text(stats.probability)}th percentile of sigma"
    if stats.percentile_upper_bound is None:
        return f"{p}: {math.degrees(stats.percentile_estimate):.4g} deg (too few samples for a bound)"
    text = (f"{p} {math.degrees(stats.percentile_estimate):.4g} deg, at most "
            f"{math.degrees(stats.percentile_upper_bound):.4g} deg with {percent_text(stats.confidence)} % "
            "confidence")
    if stats.tolerance is not None:
        verdict = "meets" if stats.meets_tolerance else "does not meet"
        text += f": {verdict} the {math.degrees(stats.tolerance):.4g} deg tolerance"
    return text
