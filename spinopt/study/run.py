"""Running the study: the numbers behind R-110's figures 3 to 16, the figures, and the report."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..backend import Backend, resolve
from ..checks import check_spin_range, check_whole_number, output_directory
from ..design.gains import scan_grid
from ..errors import DeferredInterrupt, Interrupted, SpinoptError
from ..options import STUDY_POINTS
from ..problem import Problem
from ..progress import adapt, estimate
from ..simulation import SWEEP_SECONDS_PER_POINT, Sweep, Trajectory, simulate, sweep
from ..status import Outcome, Status
from ..text import format_count, format_duration
from ..units import DEG, RPM
from ..vehicle import Disturbance, Disturbances
from .report import FIGURES, LABELS, conclusions, render_report

MODELS = ("sixdof", "linear", "r110")
# R-110's figure magnitudes: 0.10 deg, 0.10 deg, 0.50 deg/s (its figs. 3 to 15); 0.5 mm offset.
STUDY_MAGNITUDES = {
    "initial_pitch_rate": 0.5 * DEG,
    "thrust_misalignment": 0.1 * DEG,
    "principal_axis_misalignment": 0.1 * DEG,
    "thrust_offset": 0.5e-3,
}
DISPLAY = {"initial_pitch_rate": 1 / DEG, "thrust_misalignment": 1 / DEG,
           "principal_axis_misalignment": 1 / DEG, "thrust_offset": 1e3}  # SI -> LABELS unit
DEFAULT_POINTS = STUDY_POINTS
DEFAULT_SPIN_RANGE_RPM = (60.0, 400.0)
ATTITUDE_SPIN_RPM = 80.0  # R-110's attitude figures (3 to 6)
LINEARITY_SPINS_RPM = (80.0, 160.0, 320.0)
LINEARITY_SCALES = (0.0, 0.5, 1.0, 1.5, 2.0)  # times the study magnitude
# The most spin rates the study's sweeps may take: its grid already follows the ripple of sigma
# against spin (``study_spin_rates``; 1114 on the spherical motor), so 10,000 is nine times the
# finest the examples need; a study at it takes about 5 minutes (9 three-model sweeps a point).
MAX_STUDY_POINTS = 10_000
STUDY_FIXED_SECONDS = 5.0  # [s] the attitude runs, the linearity burns and the figures


def check_study_points(points: int, argument: str = "points") -> int:
    """``points`` as a whole number from 5 to ``MAX_STUDY_POINTS``; past it, refused at once with
    what it would cost."""
    n = check_whole_number(points, argument, 5)
    if n > MAX_STUDY_POINTS:
        seconds = 9 * n * sum(SWEEP_SECONDS_PER_POINT[m] for m in MODELS)
        raise SpinoptError(f"{format_count(n)} spin rates are more than the "
                           f"{format_count(MAX_STUDY_POINTS)} the study may take (its nine "
                           f"three-model sweeps would take about {format_duration(seconds)}); the "
                           "study adds spin rates itself where the ripple of sigma needs them: take "
                           f"the default {DEFAULT_POINTS}, or fewer than {MAX_STUDY_POINTS}",
                           argument=argument)
    return n


def study_problem(problem: Problem, name: str, damped: bool, scale: float = 1.0) -> Problem:
    """``problem`` with only disturbance ``name`` at ``scale`` times its study magnitude, and jet
    damping from mass flow (``damped``) or none."""
    dist = replace(Disturbances(), **{name: Disturbance(STUDY_MAGNITUDES[name] * scale)})
    veh = replace(problem.vehicle, jet_damping="mass_flow" if damped else "none")
    return replace(problem, vehicle=veh, disturbances=dist)


def study_spin_rates(problem: Problem, spin_range_rpm=DEFAULT_SPIN_RANGE_RPM,
                     points: int = DEFAULT_POINTS) -> np.ndarray:
    """``points`` spin rates [rad/s], or more where sigma ripples faster than they would resolve.

    The ripple of sigma against spin has the period of the nutation phase at burnout (about 18 rpm
    on the Scout-like stage, 2.4 rpm on the spherical motor, whose I_x/I is near 0.8); the design
    scan's grid resolves it, and a sweep coarser than that would alias it into false peaks.
    """
    lo, hi = spin_range_rpm[0] * RPM, spin_range_rpm[1] * RPM
    return np.linspace(lo, hi, max(points, len(scan_grid(problem.vehicle, lo, hi))))


@dataclass(eq=False)
class Study(Outcome):
    """The R-110 study's numbers [SI, angles in rad] and what it wrote.

    ``sweeps`` maps (problem name, disturbance, damped) to a three-model ``Sweep``; ``linearity``
    maps a disturbance to {spin [rpm]: largest departure of the 6-DOF sigma from a straight line
    through zero, relative}; ``attitude`` the three models' trajectories at 80 rpm.

    ``status`` is ``ok``, or ``failed`` when a sweep or a run of it gave non-finite numbers
    (``message`` names them); R-110's conclusions are findings, not failures: one that does not
    hold is reported in ``conclusions`` with the study still ``ok``. ``warnings`` are those of its
    runs and sweeps, each text once, prefixed by the first run or sweep that gave it.
    """

    names: tuple[str, str | None]  # the Scout-like stage and the spherical motor (or None)
    spin_rates: np.ndarray
    sweeps: dict[tuple[str, str, bool], Sweep] = field(default_factory=dict)
    linearity: dict[str, dict[float, float]] = field(default_factory=dict)
    linearity_sigma: dict[str, dict[float, np.ndarray]] = field(default_factory=dict)
    attitude: dict[str, Trajectory] = field(default_factory=dict)
    figure_titles: list[tuple[str, str]] = field(default_factory=list)  # (file name, title)
    seconds: float = 0.0
    report: str = ""
    out_dir: str = ""

    NOT_A_TABLE = ("its numbers are sweeps (sweeps, each a Sweep with its own to_pandas()) and "
                   "trajectories (attitude, each a Trajectory with its own to_pandas())")

    @property
    def figures(self) -> list[str]:
        return [f for f, _ in self.figure_titles]

    def conclusions(self) -> list[tuple[str, bool, str]]:
        """R-110's conclusions checked on these numbers: (claim, holds, evidence)."""
        return conclusions(self)

    def to_dict(self) -> dict:
        return {**super().to_dict(), "out": self.out_dir, "figures": self.figures,
                "seconds": self.seconds,
                "spin_rate_rpm": [float(x) for x in self.spin_rates / RPM],
                "conclusions": [{"claim": c, "holds": ok, "evidence": e} for c, ok, e in self.conclusions()]}

    def __repr__(self) -> str:
        held = sum(ok for _, ok, _ in self.conclusions())
        return (f"Study({' and '.join(n for n in self.names if n)}: {len(self.sweeps)} sweeps of "
                f"{len(self.spin_rates)} spin rates, {len(self.figures)} figures in {self.out_dir}; "
                f"{held} of {len(self.conclusions())} R-110 conclusions hold; {self.seconds:.1f} s)")


def run_study(scout: Problem, spherical: Problem | None, out_dir, *, points: int = DEFAULT_POINTS,
              spin_range_rpm=DEFAULT_SPIN_RANGE_RPM, log=None, progress=None,
              backend: Backend | None = None, spin_range=None) -> Study:
    """Write R-110 figs. 3-16 counterparts and ``report.md`` into ``out_dir``; return the numbers.

    ``scout`` carries figs. 3 to 15; ``spherical`` (a stage whose I_x/I varies, optional) fig. 16.
    ``points`` spin rates (5 to ``MAX_STUDY_POINTS``) over ``spin_range`` (two spin rates: rad/s,
    pint quantities or texts such as ``("60 rpm", "400 rpm")``; ``spin_range_rpm``, two numbers
    in rpm, is the older spelling, kept), more where the
    ripple needs them. ``log`` gets a line as each group of figures is done, ``progress(done,
    total)`` counts the study's stages (the attitude runs, each disturbance's sweeps and
    linearity, the thrust offset, fig. 16); nothing is printed. ``backend`` (``spinopt.Backend``)
    says how the 6-DOF runs; a missing library is built before the burns run, even with a
    background backend, as the study runs hundreds of them per vehicle. Ctrl-C raises
    ``spinopt.errors.Interrupted`` (the figures written so far are kept).
    """
    backend = resolve(backend, where="run_study").with_(background=False)
    check_study_points(points)
    if spin_range is not None:
        if spin_range_rpm is not DEFAULT_SPIN_RANGE_RPM:
            raise SpinoptError("give spin_range or spin_range_rpm, not both", argument="spin_range")
        spin_range_rpm = tuple(x / RPM for x in check_spin_range(spin_range))
    else:  # checked, and kept as given (the figures' spins are computed from rpm)
        check_spin_range([r * RPM for r in spin_range_rpm], "spin_range_rpm")
    log = log or (lambda _msg: None)
    start = time.perf_counter()
    out = output_directory(out_dir)
    study = Study((scout.name, spherical.name if spherical else None),
                  study_spin_rates(scout, spin_range_rpm, points), out_dir=str(out))
    try:
        _compute(study, scout, spherical, out, points, spin_range_rpm, log, start, progress, backend)
    except KeyboardInterrupt:  # Ctrl-C: the figures written so far stay; the study does not resume
        raise Interrupted(f"the {len(study.figures)} figures finished are kept in {out} (report.md "
                          "is written at the end); the study does not resume: run it again to "
                          "finish") from None
    study.seconds = time.perf_counter() - start
    _verdict(study)
    study.report = render_report(study, scout, spherical)
    (out / "report.md").write_text(study.report)
    return study


def _verdict(study: Study) -> None:
    """The study's status, message and warnings from those of its runs and sweeps."""
    parts = [(f"attitude run ({model})", t) for model, t in study.attitude.items()]
    parts += [(f"{name}, {what}, {'damped' if damped else 'undamped'}", res)
              for (name, what, damped), res in study.sweeps.items()]
    failed = [f"{label}: {r.message}" for label, r in parts if not r.success]
    seen = set()
    for label, r in parts:  # each text once, with the first run or sweep that gave it
        for w in r.warnings:
            if w not in seen:
                seen.add(w)
                study.warnings.append(f"{label}: {w}")
    if failed:
        study.status = Status.FAILED
        study.message = (f"{len(failed)} of the study's {len(parts)} runs and sweeps gave non-finite "
                         "numbers, so the figures and conclusions that use them are not to be "
                         "trusted: " + "; ".join(failed[:3]) + ("; ..." if len(failed) > 3 else ""))
    else:
        held = sum(ok for _, ok, _ in study.conclusions())
        study.message = (f"{len(study.figures)} figures and report.md in {study.out_dir}; {held} of "
                         f"{len(study.conclusions())} of R-110's conclusions hold on these stages")


def _save(figs: list, fig, out, name: str) -> None:
    """Write one figure and count it: whole, or not at all (a Ctrl-C waits for the write)."""
    from .. import plots

    with DeferredInterrupt():
        figs.append(plots.save(fig, out, name))


def _compute(study: Study, scout: Problem, spherical: Problem | None, out, points: int,
             spin_range_rpm, log, start: float, progress=None, backend=None) -> None:
    """The study's sweeps, runs and figures, into ``study`` and ``out`` as each is done."""
    from .. import plots

    figs = study.figure_titles
    total = 2 + len(FIGURES) + (spherical is not None)
    tick = adapt(progress) or (lambda *_: None)
    rates = len(study.spin_rates) * (2 * len(FIGURES) + 2)
    if spherical is not None:
        rates += len(study_spin_rates(spherical, spin_range_rpm, points))
    estimate(progress, STUDY_FIXED_SECONDS + rates * sum(SWEEP_SECONDS_PER_POINT[m] for m in MODELS),
             f"{rates} spin rates in {2 * len(FIGURES) + 2 + (spherical is not None)} three-model sweeps")
    tick(0, total)

    # Figs. 3-6: attitude, sigma and Euler angles at 80 rpm, thrust misalignment, undamped.
    base = study_problem(scout, "thrust_misalignment", damped=False)
    study.attitude = {m: simulate(base, ATTITUDE_SPIN_RPM * RPM, model=m, backend=backend) for m in MODELS}
    _save(figs, plots.plot_attitude_comparison(study.attitude), out, "fig03_attitude.png")
    for fig_no, key in ((4, "sigma"), (5, "pitch"), (6, "yaw")):
        fig = plots.plot_history_comparison(study.attitude, key, fig_no)
        _save(figs, fig, out, f"fig{fig_no:02d}_{key}_time.png")
    log(f"figs. 3-6 done ({time.perf_counter() - start:.1f} s)")
    tick(1, total)

    # Figs. 7-15: sigma against spin, each disturbance, undamped and damped; linearity.
    for name, first in FIGURES.items():
        label, unit = LABELS[name]
        for k, damped in enumerate((False, True)):
            res = sweep(study_problem(scout, name, damped), study.spin_rates, models=MODELS, backend=backend)
            study.sweeps[(scout.name, name, damped)] = res
            title = (f"R-110 fig. {first + k}: sigma against spin; {label} "
                     f"{STUDY_MAGNITUDES[name] * DISPLAY[name]:g} {unit} alone, "
                     f"{'damped (mass flow)' if damped else 'undamped'}")
            fname = f"fig{first + k:02d}_{name}_{'damped' if damped else 'undamped'}.png"
            _save(figs, plots.plot_sweep(res, title=title), out, fname)
        sig = {rpm: np.array([simulate(study_problem(scout, name, False, s), rpm * RPM,
                                       backend=backend).sigma_final
                              for s in LINEARITY_SCALES]) for rpm in LINEARITY_SPINS_RPM}
        scales = np.asarray(LINEARITY_SCALES)
        study.linearity_sigma[name] = sig
        study.linearity[name] = {rpm: float(np.max(np.abs(s - s[-1] / scales[-1] * scales)) / s[-1])
                                 for rpm, s in sig.items()}
        fig = plots.plot_linearity(scales * STUDY_MAGNITUDES[name] * DISPLAY[name], sig,
                                   f"{label} [{unit}]", first + 2, label)
        _save(figs, fig, out, f"fig{first + 2:02d}_{name}_linearity.png")
        log(f"figs. {first}-{first + 2} ({label}) done ({time.perf_counter() - start:.1f} s)")
        tick(2 + list(FIGURES).index(name), total)

    # Thrust offset, beyond R-110, in the same form (report table only).
    for damped in (False, True):
        study.sweeps[(scout.name, "thrust_offset", damped)] = sweep(
            study_problem(scout, "thrust_offset", damped), study.spin_rates, models=MODELS, backend=backend)

    tick(1 + len(FIGURES) + 1, total)

    # Fig. 16: the spherical motor (I_x/I from 0.82 to 0.32), thrust misalignment, undamped.
    if spherical is not None:
        rates = study_spin_rates(spherical, spin_range_rpm, points)
        res = sweep(study_problem(spherical, "thrust_misalignment", False), rates, models=MODELS, backend=backend)
        study.sweeps[(spherical.name, "thrust_misalignment", False)] = res
        title = ("R-110 fig. 16: spherical motor, sigma against spin; thrust misalignment 0.1 deg "
                 "alone, undamped")
        _save(figs, plots.plot_sweep(res, title=title), out, "fig16_spherical_motor.png")
        log(f"fig. 16 done ({time.perf_counter() - start:.1f} s)")
    tick(total, total)
