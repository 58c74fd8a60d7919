"""The R-110 study end to end: figures, report, and the report's conclusions checked on the numbers."""

import json
import math

import numpy as np
import pytest

from spinopt.cli import main
from spinopt.errors import SpinoptError
from spinopt.study import conclusions, run_study


PROGRESS = []  # the study's progress calls, (done, total)


@pytest.fixture(scope="module")
def study(scout, spherical, tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    return out, run_study(scout, spherical, out, points=15,
                          progress=lambda done, total: PROGRESS.append((done, total)))


@pytest.mark.slow  # the study of both stages: 25 s (the figures, the sweeps on the ripple grid)
def test_study_reports_its_stages_as_progress(study):
    """Oracle: the progress convention (spinopt.progress): from 0 to the total without going back,
    one step a stage: the attitude runs, the three disturbances of figs. 7-15, the thrust offset,
    fig. 16."""
    assert PROGRESS[0] == (0, 6) and PROGRESS[-1] == (6, 6)
    assert [d for d, _ in PROGRESS] == list(range(7))


@pytest.mark.slow  # the study of both stages: 25 s (the figures, the sweeps on the ripple grid)
def test_study_writes_every_figure_and_the_report(study):
    """Invariant: one PNG per R-110 figure 3 to 16, each referenced in report.md."""
    out, numbers = study
    numbers_in_names = sorted(int(f[3:5]) for f in numbers.figures)
    assert numbers_in_names == list(range(3, 17))
    report = (out / "report.md").read_text()
    for f in numbers.figures:
        assert (out / f).read_bytes()[:4] == b"\x89PNG"
        assert f"]({f})" in report
    assert "## Surrogates against the 6-DOF" in report and "## R-110's conclusions, checked" in report


@pytest.mark.slow  # the study of both stages: 25 s (the figures, the sweeps on the ripple grid)
def test_reproduces_r110_conclusions(study, scout, spherical):
    """Published (R-110, Summary of results): spin averages out thrust misalignment and pitch rate,
    not principal-axis misalignment; sigma is linear in each disturbance; the closed form is good
    only while I_x/I is nearly constant. (Jet damping is judged in test_jet_damping_trend.)"""
    _, numbers = study
    held = {claim: ok for claim, ok, _ in conclusions(numbers)}
    for claim in ("spin is effective against thrust misalignment",
                  "spin is effective against initial pitch rate",
                  "spin is ineffective against principal-axis misalignment",
                  "sigma is linear in each disturbance",
                  "the closed form degrades as I_x/I varies"):
        assert held[claim], claim


@pytest.mark.slow  # the study of both stages: 25 s (the figures, the sweeps on the ripple grid)
def test_linear_surrogate_within_one_percent_where_it_does_not_warn(study):
    """Independent method: in every sweep of the study, the linear model is within 1 % of the 6-DOF
    wherever it does not flag itself (tilt above 5 deg, or nutation phase lost above 0.1 rad)."""
    from spinopt.study import linear_warns

    _, numbers = study
    for key, res in numbers.sweeps.items():
        quiet = ~linear_warns(res)
        err = np.abs(res.sigma["linear"] / res.sigma["sixdof"] - 1)
        assert np.all(err[quiet] < 0.01), key


@pytest.mark.slow  # 17 s, the Scout-like stage alone (figs. 3 to 15)
def test_cli_study_json(scout, tmp_path, capsys, problems_dir):
    """Invariant: the CLI runs the study and reports its conclusions as JSON, with status,
    message and warnings like every command (the warnings are its runs' and sweeps', each once:
    the surrogates outside their validity at low spin, which the study shows on purpose)."""
    code = main(["study", str(problems_dir / "scout_like.yaml"), "--out", str(tmp_path), "--points", "7",
                 "--json"])
    assert code == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["status"] == "ok" and out["success"] and "13 figures and report.md" in out["message"]
    assert out["warnings"] and len(set(out["warnings"])) == len(out["warnings"])
    assert any(w.startswith("attitude run (linear): linear: at 80 rpm") for w in out["warnings"])
    assert f"{len(out['warnings'])} warnings from its runs and sweeps" in captured.err
    assert len(out["figures"]) == 13
    assert {c["claim"] for c in out["conclusions"]} >= {"sigma is linear in each disturbance"}
    assert (tmp_path / "report.md").exists()


def test_study_rejects_a_file_as_output(scout, tmp_path):
    """Invariant: a user error, named with the option and the fix."""
    target = tmp_path / "afile"
    target.write_text("x")
    with pytest.raises(SpinoptError, match="afile: out_dir: the output directory is an existing file"):
        run_study(scout, None, target, points=5)


def test_cli_study_too_many_problems_exits_2(problems_dir, tmp_path, capsys):
    """Invariant: three problem files are a user error (exit 2) that says how many the study takes."""
    p = str(problems_dir / "scout_like.yaml")
    assert main(["study", p, p, p, "--out", str(tmp_path)]) == 2
    assert "one or two problem files" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["thrust_misalignment", "initial_pitch_rate"])
def test_jet_damping_trend(scout, name):
    """Published (R-110 figs. 8 and 11): jet damping reduces sigma. It shows where c = c'/I is a
    fair fraction of the nutation frequency n = (I_x/I) p0: with c' = 60 N m s (c from 0.8 to 2.4
    1/s against n = 0.7 to 1.4 rad/s at 60 to 120 rpm) the 6-DOF sigma falls at every spin."""
    from dataclasses import replace

    from spinopt.simulation import sweep
    from spinopt.study import STUDY_MAGNITUDES
    from spinopt.vehicle import Disturbance, Disturbances, Profile

    dist = replace(Disturbances(), **{name: Disturbance(STUDY_MAGNITUDES[name])})
    rates = np.linspace(60, 120, 7) * 2 * math.pi / 60
    undamped = sweep(replace(scout, disturbances=dist), rates).sigma["sixdof"]
    veh = replace(scout.vehicle, jet_damping="coefficient", jet_damping_coefficient=Profile.constant(60.0))
    damped = sweep(replace(scout, vehicle=veh, disturbances=dist), rates).sigma["sixdof"]
    assert np.all(damped < undamped)
