"""The study's report: surrogate errors against the 6-DOF, and R-110's conclusions checked."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..models.validity import outside_validity
from ..problem import Problem
from ..simulation import Sweep
from ..text import percent
from ..units import DISPLAY_UNITS, RPM
from ..vehicle import DISTURBANCE_LABELS, DISTURBANCE_NAMES

# Jet damping "reduces sigma" when the damped envelope is at least this much lower on average.
DAMPING_EFFECT = 0.01
# Each disturbance's words and the unit its study magnitude is shown in (deg/s, deg, deg, mm).
LABELS = {name: (DISTURBANCE_LABELS[name], DISPLAY_UNITS[name]) for name in DISTURBANCE_NAMES}
# R-110's figure numbers: 7-9 initial pitch rate, 10-12 thrust misalignment, 13-15 principal axis
# (undamped sweep, damped sweep, linearity); 16 the spherical motor.
FIGURES = {"initial_pitch_rate": 7, "thrust_misalignment": 10, "principal_axis_misalignment": 13}


def envelope(sigma: np.ndarray) -> np.ndarray:
    """Worst sigma at each spin rate or above it (spin rates ascending)."""
    return np.maximum.accumulate(sigma[::-1])[::-1]


def linear_warns(res: Sweep) -> np.ndarray:
    """Spins of a sweep where the linear model flags itself (``validity.outside_validity``)."""
    return outside_validity(res.problem.vehicle, res.spin_rates, res.peak_body_tilt["linear"])


def relative_errors(result: Sweep) -> dict[str, np.ndarray]:
    """|surrogate / 6-DOF - 1| per surrogate of a multi-model sweep."""
    truth = result.sigma["sixdof"]
    return {m: np.abs(result.sigma[m] / truth - 1) for m in result.models if m != "sixdof"}


def error_table(study) -> list[str]:
    """Markdown rows: surrogate against 6-DOF over each sweep (max and median relative error)."""
    rows = ["| problem | disturbance | jet damping | linear: max / median error | "
            "linear: max error where it does not warn | R-110: max / median error | max 6-DOF sigma [deg] |",
            "|---|---|---|---|---|---|---|"]
    for (pname, name, damped), res in study.sweeps.items():
        err = relative_errors(res)
        quiet = ~linear_warns(res)
        within = (f"{percent(err['linear'][quiet].max()):.2f} % ({quiet.sum()} of {quiet.size} spins)"
                  if quiet.any() else "it warns at every spin")
        rows.append(
            f"| {pname} | {LABELS[name][0]} | {'mass flow' if damped else 'none'} | "
            f"{percent(err['linear'].max()):.2f} % / {percent(np.median(err['linear'])):.2f} % | {within} | "
            f"{percent(err['r110'].max()):.1f} % / {percent(np.median(err['r110'])):.1f} % | "
            f"{np.degrees(res.sigma['sixdof'].max()):.3g} |")
    return rows


def conclusions(study) -> list[tuple[str, bool, str]]:
    """R-110's conclusions, each checked by a number of ``study`` (a ``Study``): (claim, holds,
    evidence)."""
    scout_name, spherical_name = study.names
    sw = study.sweeps
    out = []

    def fall(name):  # sigma at the top of the range over sigma at the bottom (6-DOF, undamped)
        s = sw[(scout_name, name, False)].sigma["sixdof"]
        return s[-1] / s[0]

    for name in ("thrust_misalignment", "initial_pitch_rate"):
        f = fall(name)
        out.append((f"spin is effective against {LABELS[name][0]}", f < 0.25,
                    f"6-DOF sigma at the top of the range is {percent(f):.1f} % of that at the bottom"))
    pam = sw[(scout_name, "principal_axis_misalignment", False)]
    s6, sr = pam.sigma["sixdof"], pam.sigma["r110"]
    spread6 = s6.max() / s6.min()
    spreadr = sr.max() / sr.min()
    out.append(("spin is ineffective against principal-axis misalignment", spread6 < 2.0,
                f"sigma varies by a factor {spread6:.2f} over the spin range on the 6-DOF "
                f"({spreadr:.2f} in the R-110 closed form), against "
                f"{1 / fall('thrust_misalignment'):.0f} for thrust misalignment"))
    worst = max(max(v.values()) for v in study.linearity.values())
    out.append(("sigma is linear in each disturbance", worst < 0.01,
                f"largest departure from a straight line through zero: {percent(worst):.3f} % of sigma "
                "(0 to 2 times the nominal magnitude, 80 to 320 rpm)"))
    # What a designer needs is the envelope, the worst sigma at this spin or above (the ripple of
    # sigma against spin is the undamped nutation left at burnout; damping takes it out first).
    for name in FIGURES:
        und = sw[(scout_name, name, False)].sigma["sixdof"]
        dam = sw[(scout_name, name, True)].sigma["sixdof"]
        env_u, env_d = envelope(und), envelope(dam)
        ripple_u, ripple_d = np.mean(1 - und / env_u), np.mean(1 - dam / env_d)
        ratio = float(np.mean(env_d / env_u))
        out.append((f"jet damping reduces sigma ({LABELS[name][0]})", ratio <= 1 - DAMPING_EFFECT,
                    f"envelope (worst sigma at or above each spin) damped/undamped {ratio:.3f} on "
                    f"average, below at {percent(np.mean(env_d < env_u)):.0f} % of spins; ripple "
                    f"below the envelope {percent(ripple_u):.1f} % undamped, {percent(ripple_d):.1f} % damped; "
                    f"pointwise ratio {np.mean(dam / und):.3f}"))
    if spherical_name is None:
        return [(c, bool(ok), e) for c, ok, e in out]
    # The 90th percentile over the spins: the closed form's typical bad case, robust to the few
    # spins where any surrogate lands on the wrong side of a sharp ripple.
    e_scout = relative_errors(sw[(scout_name, "thrust_misalignment", False)])["r110"]
    e_sph = relative_errors(sw[(spherical_name, "thrust_misalignment", False)])["r110"]
    p_scout, p_sph = np.percentile(e_scout, 90), np.percentile(e_sph, 90)
    out.append(("the closed form degrades as I_x/I varies", p_sph > 2 * p_scout,
                f"R-110 error (median / 90th percentile over the spins) {percent(np.median(e_scout)):.1f} % / "
                f"{percent(p_scout):.1f} % on the Scout-like stage (I_x/I nearly constant) against "
                f"{percent(np.median(e_sph)):.1f} % / {percent(p_sph):.1f} % on the spherical motor (0.82 to 0.32)"))
    return [(c, bool(ok), e) for c, ok, e in out]


def render_report(study, scout: Problem, spherical: Problem | None) -> str:
    """``report.md`` of a study: the surrogate errors, the conclusions and the figures."""
    rates = study.spin_rates
    lines = [
        "# The R-110 study, reproduced by spinopt",
        "",
        f"Problems: `{scout.path}` ({scout.name})"
        + (f" and `{spherical.path}` ({spherical.name}). " if spherical else ". ") +
        "Their values are estimates from public figures, not R-110's tables. "
        f"Spin from {rates[0] / RPM:g} to {rates[-1] / RPM:g} rpm ({len(rates)} points, more for a stage "
        "whose sigma ripples faster); disturbances one at a "
        "time at R-110's figure magnitudes (0.10 deg, 0.10 deg, 0.50 deg/s; offset 0.5 mm). "
        "Damped means jet damping from mass flow with the exit-radius term.",
        "",
        "## Surrogates against the 6-DOF",
        "",
        *error_table(study),
        "",
        "## R-110's conclusions, checked",
        "",
        "| conclusion | holds | evidence |",
        "|---|---|---|",
    ]
    for claim, ok, evidence in conclusions(study):
        lines.append(f"| {claim} | {'yes' if ok else '**no**'} | {evidence} |")
    veh = replace(scout.vehicle, jet_damping="mass_flow")
    t = np.linspace(0.0, veh.burn_time, 301)
    c = veh.sample_damping_coefficient(t) / veh.transverse_inertia.sample(t)
    ratio = veh.roll_inertia.sample(t) / veh.transverse_inertia.sample(t)
    worst = float(np.max(c / (ratio * rates[0])))
    lines += [
        "",
        f"Jet damping from mass flow on {scout.name} gives c = c'/I from {c.min():.3f} to "
        f"{c.max():.3f} 1/s, at most {percent(worst):.0f} % of the nutation frequency n = (I_x/I) p0 "
        f"(at {rates[0] / RPM:g} rpm). The damping removes the nutation left at burnout, which "
        "is what ripples sigma against spin, but the mean tilt that the thrust follows is set by "
        "the disturbance and n, not by c; so where c is small against n, damping changes sigma "
        f"by a few per cent at most. A 'no' above (envelope less than {percent(DAMPING_EFFECT):g} % "
        "lower) is a measured fact about this stage, not a defect: with c' = 60 N*m*s, c comparable "
        "to n, sigma falls at every spin (tests/test_study.py::test_jet_damping_trend).",
    ]
    lines += ["", "## Figures", ""]
    for fname, title in study.figure_titles:
        lines += [f"### {title}", "", f"![{title}]({fname})", ""]
    lines.append(f"Run time: {study.seconds:.1f} s.")
    return "\n".join(lines) + "\n"
