"""The command line through its entry point, and end-to-end invariants on the example files."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from spinopt import load_problem, simulate
from spinopt.cli import main

ROOT = Path(__file__).resolve().parent.parent
SCOUT_FILE = str(ROOT / "problems" / "scout_like.yaml")

# The Scout-like stage of problems/scout_like.yaml written in slug, ft, lbf, lbm and in, with the
# exact conversion factors (1 lbf = 4.4482216152605 N, 1 slug ft^2 = 1.3558179483314 kg m^2).
SCOUT_IMPERIAL = """
name: Scout-like fourth stage, US customary units
source: the same estimates as problems/scout_like.yaml, converted by hand
vehicle:
  burn_time: 30 s
  thrust: {thrust_lbf} lbf
  mass: [{m0} lbm, {m1} slug]
  roll_inertia: [{ix0} slug*ft^2, {ix1} slug*ft^2]
  transverse_inertia: [{i0} slug*ft^2, {i1} slug*ft^2]
  nozzle_distance: {l_in} in
  nozzle_exit_radius: {rn_ft} ft
  jet_damping: none
  initial_speed: {v_fts} ft/s
disturbances:
  thrust_misalignment: {{value: 0.1 deg, azimuth: 0.5 rad}}
  initial_pitch_rate: {{value: 0.5 deg/s, azimuth: 45 deg}}
spin_rate: {spin_degs} deg/s
gravity: off
"""


def run(*args):
    """The installed console script, as a user runs it (a subprocess: real exit code and streams)."""
    return subprocess.run([sys.executable, "-m", "spinopt.cli", *args], capture_output=True, text=True)


def test_simulate_json_reports_sigma_and_model():
    """Invariant: the CLI's JSON sigma is the API's sigma for the same file and spin rate."""
    proc = run("simulate", SCOUT_FILE, "--spin-rate", "100 rpm", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["model"] == "sixdof"
    assert out["spin_rate_rpm"] == pytest.approx(100.0)
    api = simulate(load_problem(SCOUT_FILE), 100 * 2 * math.pi / 60)
    assert out["sigma_deg"] == pytest.approx(api.sigma_final_deg, rel=1e-12)
    assert isinstance(out["warnings"], list)


def test_simulate_table_and_plot(tmp_path, capsys):
    """Invariant: the table names the problem and sigma; the plot is written as a PNG."""
    png = tmp_path / "traj.png"
    assert main(["simulate", SCOUT_FILE, "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "Scout-like fourth stage" in text and "sigma at burnout" in text
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sweep_json_aligned_lists(tmp_path, capsys):
    """Invariant: sigma_deg is a list aligned with spin_rate_rpm and falls with spin (R-110 trend
    for thrust misalignment between 60 and 300 rpm)."""
    png = tmp_path / "sweep.png"
    assert main(["sweep", SCOUT_FILE, "--spin-range", "60 rpm", "300 rpm", "--points", "5", "--json",
                 "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["spin_rate_rpm"] == pytest.approx([60, 120, 180, 240, 300])
    assert len(out["sigma_deg"]) == 5
    assert out["sigma_deg"][0] > 3 * out["sigma_deg"][-1]
    assert png.exists()


@pytest.mark.parametrize("args, message", [
    (["simulate", SCOUT_FILE, "--spin-rate", "120 m"], r"--spin-rate.*angular rate"),
    (["simulate", SCOUT_FILE, "--model", "euler"], r"--model: must be one of sixdof, linear, r110"),
    (["sweep", SCOUT_FILE, "--spin-range", "400 rpm", "40 rpm"], r"command line: --spin-range: must be two spin rates, low then high \(0 <= low < high\); got 400 rpm, 40 rpm"),
    (["sweep", SCOUT_FILE, "--spin-range", "40 rpm", "400 rpm", "--points", "1"], r"--points: need at least 2"),
    (["simulate", "no/such/file.yaml"], r"no/such/file.yaml"),
])
def test_bad_input_exits_2_with_message_and_no_traceback(args, message):
    """Invariant: user errors exit 2 with a message that names the option, never a traceback."""
    proc = run(*args)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    import re

    assert re.search(message, proc.stderr), proc.stderr


def test_bad_problem_file_exits_2(tmp_path):
    """Invariant: a problem-file error reaches the user with the file and key, exit 2."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(Path(SCOUT_FILE).read_text().replace("mass: [304.3 kg, 97.5 kg]", "mass: 5 m"))
    proc = run("simulate", str(bad))
    assert proc.returncode == 2
    assert "bad.yaml" in proc.stderr and "vehicle.mass" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_help_lists_commands():
    """Invariant: the command line answers --help with every command, exit 0."""
    proc = run("--help")
    assert proc.returncode == 0
    assert "simulate" in proc.stdout and "sweep" in proc.stdout


def test_same_stage_in_si_and_us_units_gives_same_sigma(tmp_path):
    """Invariant (unit-system equivalence): the stage written in slug/ft/lbf/lbm/in gives the SI
    file's sigma to 1e-10."""
    lbf, lbm, slug, ft, inch = 4.4482216152605, 0.45359237, 14.593902937206, 0.3048, 0.0254
    slugft2 = slug * ft**2
    text = SCOUT_IMPERIAL.format(
        thrust_lbf=repr(17.3e3 / lbf), m0=repr(304.3 / lbm), m1=repr(97.5 / slug),
        ix0=repr(8.8 / slugft2), ix1=repr(2.8 / slugft2), i0=repr(79 / slugft2), i1=repr(25 / slugft2),
        l_in=repr(0.9 / inch), rn_ft=repr(0.15 / ft), v_fts=repr(4850 / ft), spin_degs=repr(120 * 6.0))
    us_file = tmp_path / "scout_us.yaml"
    us_file.write_text(text)
    si_text = Path(SCOUT_FILE).read_text().replace(
        "thrust_misalignment: 0.1 deg", "thrust_misalignment: {value: 0.1 deg, azimuth: 0.5 rad}"
    ).replace("thrust_offset: 0 mm", "initial_pitch_rate: {value: 0.5 deg/s, azimuth: 45 deg}")
    si_file = tmp_path / "scout_si.yaml"
    si_file.write_text(si_text)
    si = simulate(load_problem(si_file))
    us = simulate(load_problem(us_file))
    assert si.sigma_final > 0
    assert us.sigma_final == pytest.approx(si.sigma_final, rel=1e-10)


def test_multi_model_sweep_with_gains(capsys):
    """Independent method: in one multi-model sweep the linear gains reproduce the linear sigma
    (|G| times the magnitude for a single disturbance), and the models agree within 1 % at 200 rpm."""
    assert main(["sweep", SCOUT_FILE, "--spin-range", "150 rpm", "250 rpm", "--points", "3",
                 "--model", "sixdof,linear,r110", "--json", "--gains"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["sigma_deg"]) == {"sixdof", "linear", "r110"}
    g = out["gains"]["thrust_misalignment"]
    assert g["unit"] == "rad/(rad)"
    mag = math.radians(0.1)
    for k in range(3):
        sigma = math.degrees(math.hypot(g["real"][k], g["imag"][k]) * mag)
        assert sigma == pytest.approx(out["sigma_deg"]["linear"][k], rel=1e-9)
    assert out["sigma_deg"]["linear"][1] == pytest.approx(out["sigma_deg"]["sixdof"][1], rel=0.01)


def test_gains_need_the_linear_model():
    """Invariant: --gains without the linear model is a user error (exit 2) that says why."""
    proc = run("sweep", SCOUT_FILE, "--spin-range", "150 rpm", "250 rpm", "--points", "2", "--json", "--gains")
    assert proc.returncode == 2 and "--gains needs the linear model" in proc.stderr


def test_r110_fit_options_are_applied_and_reported(capsys):
    """Invariant: each R-110 fit option reaches the model and is reported with its constants; the
    ignition fit's M/I exponent is exactly -dI/dt / I at t = 0 (54/30/79 1/s for this stage)."""
    out = {}
    for fit in ("least_squares", "ignition"):
        assert main(["simulate", SCOUT_FILE, "--model", "r110", "--r110-fit", fit, "--json"]) == 0
        out[fit] = json.loads(capsys.readouterr().out)
        assert out[fit]["info"]["fit"] == fit
    assert out["ignition"]["info"]["k_thrust_misalignment"] == pytest.approx(54 / 30 / 79, rel=1e-9)
    assert out["ignition"]["sigma_deg"] != out["least_squares"]["sigma_deg"]
    assert main(["simulate", SCOUT_FILE, "--r110-inertia-ratio", "mean"]) == 2
    assert "apply to --model r110 only" in capsys.readouterr().err


def test_r110_options_in_a_multi_model_sweep(capsys):
    """Invariant: R-110 options reach only the r110 curve; the other models are unchanged."""
    args = ["sweep", SCOUT_FILE, "--spin-range", "100 rpm", "200 rpm", "--points", "3",
            "--model", "sixdof,linear,r110", "--json"]
    assert main(args) == 0
    base = json.loads(capsys.readouterr().out)["sigma_deg"]
    assert main(args + ["--r110-fit", "ignition"]) == 0
    fitted = json.loads(capsys.readouterr().out)["sigma_deg"]
    assert fitted["sixdof"] == base["sixdof"] and fitted["linear"] == base["linear"]
    assert fitted["r110"] != base["r110"]
