"""Export: generated C, shared libraries, serialized functions, manifest, C driver, float code.

Oracles: the in-memory CasADi function the export was made from (compiled and serialized copies
must reproduce it: same operations, so to rounding); ``spinopt.simulate`` on the same problem (an
independent code path: one compiled RK4 step mapped over the burn, against the exported loop over
16-step blocks, the same RK4 steps, so sigma agrees to rounding, 1e-9 relative); and the
``steps_for`` rule the manifest's spin-rate range inverts.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import spinopt
from spinopt import native as compile_mod
from spinopt.errors import SpinoptError
from spinopt.codegen import CFunction, export, load_exported
from spinopt.codegen.check import CHECK_RTOL
from spinopt.codegen.exportables import burn_validity
from spinopt.models.sixdof import STATE_NAMES, initial_state, rhs_function, steps_for
from spinopt.vehicle import DISTURBANCE_NAMES, PARAM_NAMES

RPM = 2 * math.pi / 60
C_DIR = Path(__file__).resolve().parent / "c"
# Compiled (or serialized) burn against simulate(): the same RK4 steps, summed in a different
# grouping (CSE over 16-step blocks), so they agree to rounding accumulated over 2400 steps.
SAME_STEPS_RTOL = 1e-9

needs_compiler = pytest.mark.skipif(compile_mod.find_compiler() is None, reason="no C compiler")


HAS_COMPILER = compile_mod.find_compiler() is not None


@pytest.fixture(scope="module")
def exported(tmp_path_factory, scout):
    """The Scout-like stage's dynamics (rhs, burn), exported, compiled and checked."""
    out = tmp_path_factory.mktemp("export") / "scout"
    return export(scout, out, functions="rhs,burn", compile=HAS_COMPILER)


@pytest.fixture(scope="module")
def exported_surrogate(tmp_path_factory, scout):
    """The Scout-like stage's surrogate functions (sigma and design), compiled."""
    out = tmp_path_factory.mktemp("export") / "surrogate"
    # -O0: the linear model's sigma is 0.8 MB of C, 17 s to build at -O2 and 3 s at -O0; the check
    # compares generated code with the VM, which optimisation must not change (no FMA contraction).
    return export(scout, out, functions=["sigma", "design"],
                  compile=HAS_COMPILER, flags=("-O0", "-fPIC", "-shared", "-ffp-contract=off"))


@pytest.fixture(scope="module")
def scout_sigma(scout):
    """sigma at burnout from spinopt.simulate (RK4 at the file's 120 rpm, 2400 steps: the exported
    burn's method and step count)."""
    return spinopt.simulate(scout, method="rk4", steps=2400).sigma_final


# -- compile and compare -------------------------------------------------------------------------


def _assert_checked(result, expected):
    assert result.success, result.message
    checked = {c["function"] for c in result.checks if "skipped" not in c}
    codegen = {k for k, e in result.manifest["functions"].items() if e["files"]["c"]}
    assert codegen <= checked
    assert set(expected) <= checked
    for c in result.checks:
        if "skipped" in c:
            continue
        assert c["ok"] and c["max_relative_difference"] <= CHECK_RTOL, c
        assert (result.out_dir / c["library"]).is_file()


@needs_compiler
def test_dynamics_compile_and_match_in_memory(exported):
    """Each generated C file, built and loaded with casadi.external, reproduces the in-memory
    function on random inputs to CHECK_RTOL (1e-12 relative)."""
    _assert_checked(exported, {"rhs", "burn", "initial_state"})


@needs_compiler
def test_compile_into_a_relative_directory(scout, tmp_path, monkeypatch):
    """Reproducer: the README's `spinopt export ... --out exported/ --compile` failed ("cannot open
    output file exported/.lib...tmp/lib...so"): the compiler ran inside its work directory with
    an -o relative to the current one. Oracle: the compile check itself, against the in-memory
    function, from a relative --out."""
    monkeypatch.chdir(tmp_path)
    result = export(scout, "exported", functions="rhs", compile=True)
    _assert_checked(result, {"rhs"})
    assert (tmp_path / "exported" / "libspinopt_rhs.so").is_file()


@needs_compiler
def test_surrogate_compiles_and_matches_in_memory(exported_surrogate):
    """Independent build: the compiled sigma library equals the in-memory CasADi function to
    rounding; the IPOPT design function cannot be generated and its check says skipped."""
    _assert_checked(exported_surrogate, {"sigma"})
    assert any(c["function"] == "design" and "skipped" in c for c in exported_surrogate.checks)


@needs_compiler
def test_library_loads_back_and_reproduces_simulate(exported, scout, scout_sigma):
    """Independent method: the compiled burn, loaded with casadi.external, gives the sigma of
    spinopt.simulate (the RK4 recorder) at the same step count."""
    lib = load_exported(exported.out_dir, source="library")
    params = scout.disturbances.params(scout.spin_rate)
    x0 = lib["initial_state"](params)
    xf, sigma = lib["burn"](x0, params)
    assert float(sigma) == pytest.approx(scout_sigma, rel=SAME_STEPS_RTOL)


def test_serialized_round_trip(exported, scout, scout_sigma):
    """The .casadi files load into functions equal to the ones exported (and to simulate)."""
    exp = load_exported(exported.out_dir)
    assert set(exp.functions) >= {"rhs", "burn", "initial_state"}
    params = scout.disturbances.params(scout.spin_rate)
    x0 = exp["initial_state"](params)
    assert np.allclose(np.array(x0).ravel(), np.array(initial_state(scout.vehicle, ca.DM(params))).ravel(),
                       rtol=0, atol=0)
    xf, sigma = exp["burn"](x0, params)
    assert float(sigma) == pytest.approx(scout_sigma, rel=SAME_STEPS_RTOL)
    rhs = rhs_function(scout.vehicle)
    t, x = 7.5, np.array(x0).ravel()
    assert np.array_equal(np.array(exp["rhs"](t, x, params)), np.array(rhs(t, x, params)))
    assert exp["burn"].name_in() == ["x0", "params"]
    assert exp["burn"].name_out() == ["xf", "sigma_final"]
    with pytest.raises(SpinoptError, match="no exported function 'nope'.*burn"):
        exp["nope"]


def test_manifest_fields(exported, scout):
    """Invariant: the manifest records versions, the problem's hashes, the layouts and each
    function's ports with their units, as the export contract says."""
    m = json.loads((exported.out_dir / "manifest.json").read_text())
    assert m["versions"]["spinopt"] == spinopt.__version__
    assert m["versions"]["casadi"] == ca.__version__
    import hashlib

    assert m["problem"]["file_sha256"] == hashlib.sha256(Path(scout.path).read_bytes()).hexdigest()
    assert len(m["problem"]["content_sha256"]) == 64
    assert m["real"] == "double"
    assert [s["name"] for s in m["state_layout"]] == list(STATE_NAMES)
    assert [p["name"] for p in m["param_layout"]] == list(PARAM_NAMES)
    burn = m["functions"]["burn"]
    assert burn["symbol"] == "spinopt_burn"
    assert [p["name"] for p in burn["inputs"]] == ["x0", "params"]
    assert [p["shape"] for p in burn["inputs"]] == [[13, 1], [len(PARAM_NAMES), 1]]
    assert burn["outputs"][1] == {"name": "sigma_final", "shape": [1, 1], "units": "rad",
                                  "description": burn["outputs"][1]["description"]}
    assert burn["inputs"][1]["units"][0] == "rad/s" and burn["inputs"][1]["layout"] == list(PARAM_NAMES)
    assert burn["steps"] == steps_for(scout.vehicle, scout.spin_rate) == 2400
    lo, hi = burn["validity"]["spin_rate_range"]
    assert lo == 0.0 and hi == pytest.approx(scout.spin_rate, rel=1e-12)  # 2400 = 40/rev at 120 rpm
    assert "under-resolved" in burn["validity"]["rule"]
    assert burn["helpers"]["initial_state"]["symbol"] == "spinopt_initial_state"
    rhs = m["functions"]["rhs"]
    assert [p["name"] for p in rhs["inputs"]] == ["t", "x", "params"]
    assert rhs["outputs"][0]["units"][3] == "m/s^2"
    for key, entry in m["functions"].items():
        for f in entry["files"]["casadi"].values():
            assert (exported.out_dir / f).is_file()
        if entry["files"]["c"]:
            assert (exported.out_dir / entry["files"]["c"]).is_file()
            assert (exported.out_dir / entry["files"]["h"]).is_file()
    readme = (exported.out_dir / "README.md").read_text()
    for key in m["functions"]:
        assert f"## `{key}`" in readme
    assert "spinopt.load_exported" in readme and '#include "spinopt_burn.h"' in readme
    layout = (exported.out_dir / "spinopt_layout.h").read_text()
    assert "#define SPINOPT_PARAM_INITIAL_PITCH_RATE_AZIMUTH 8" in layout
    assert "#define SPINOPT_BURN_STEPS 2400" in layout


def test_validity_range_inverts_the_step_rule(scout, spherical):
    """The manifest's top spin is the highest spin for which steps_for asks no more steps."""
    for problem in (scout, spherical):
        n = steps_for(problem.vehicle, problem.spin_rate)
        hi = burn_validity(problem, n)["spin_rate_range"][1]
        assert steps_for(problem.vehicle, hi * (1 - 1e-9)) <= n
        assert steps_for(problem.vehicle, hi * 1.02) > n


# -- the C driver --------------------------------------------------------------------------------


@needs_compiler
def test_c_driver_gets_the_sigma_of_simulate(exported, scout, scout_sigma, tmp_path):
    """tests/c/burn_driver.c, linked with the generated burn source, prints simulate's sigma."""
    out = exported.out_dir
    exe = tmp_path / "burn_driver"
    cmd = [compile_mod.find_compiler(), "-O2", "-std=c99", "-I", str(out), str(C_DIR / "burn_driver.c"),
           str(out / "spinopt_burn.c"), "-o", str(exe), "-lm"]
    build = subprocess.run(cmd, capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    params = scout.disturbances.params(scout.spin_rate)
    run = subprocess.run([str(exe), *[repr(float(p)) for p in params]], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    values = dict(line.split() for line in run.stdout.splitlines())
    assert int(values["steps"]) == 2400
    assert float(values["sigma_final"]) == pytest.approx(scout_sigma, rel=SAME_STEPS_RTOL)
    bad = subprocess.run([str(exe), "1", "2"], capture_output=True, text=True)
    assert bad.returncode == 2 and "usage" in bad.stderr


# -- float ---------------------------------------------------------------------------------------


@needs_compiler
def test_float_export_within_float_accuracy(scout, tmp_path, scout_sigma):
    """casadi_real float: the burn agrees with the double function to its float tolerance (single
    precision random-walks to ~1e-5 in sigma over 2400 RK4 steps; codegen.check.float_tolerance),
    and is not bit-equal to it (so the float code really is single precision)."""
    result = export(scout, tmp_path / "f", functions="burn", real="float", compile=True)
    assert result.success, result.message
    header = (tmp_path / "f" / "spinopt_burn.h").read_text()
    assert "#define casadi_real float" in header
    burn_check = next(c for c in result.checks if c["function"] == "burn")
    assert burn_check["real"] == "float" and burn_check["ok"]
    assert 1e-9 < burn_check["per_output"]["sigma_final"] <= burn_check["tolerance"] <= 1e-3
    c_burn = CFunction(tmp_path / "f" / "libspinopt_burn.so", "spinopt_burn", "float")
    params = scout.disturbances.params(scout.spin_rate)
    x0 = np.array(initial_state(scout.vehicle, ca.DM(params))).ravel()
    assert c_burn([x0, params])[1].item() == pytest.approx(scout_sigma, rel=burn_check["tolerance"])
    with pytest.raises(SpinoptError, match="double code only"):
        load_exported(tmp_path / "f", source="library")


@needs_compiler
@pytest.mark.slow
def test_float_sigma_export_passes_its_own_check(scout, tmp_path):
    """Reproducer: 'export --real float --compile' of the linear sigma failed its own check (1.2e-4
    against a flat 1e-4). Oracle: the double function; the float tolerance comes from what single
    precision delivers over the function's segments (codegen.check.float_tolerance), and the
    measured difference is single-precision sized (above 1e-7, so not double by mistake)."""
    result = export(scout, tmp_path / "fs", functions="sigma", real="float", compile=True,
                    flags=["-O0", "-fPIC", "-shared", "-ffp-contract=off"])
    assert result.success, result.message
    check = next(c for c in result.checks if c["function"] == "sigma")
    assert 1e-7 < check["max_relative_difference"] <= check["tolerance"] <= 1e-3


# -- user errors ---------------------------------------------------------------------------------


def test_output_directory_is_a_file(scout, tmp_path, capsys):
    """Invariant: a user error naming the path and the argument (the library names its Python
    argument, the command line its flag), and the fix."""
    f = tmp_path / "taken"
    f.write_text("x")
    with pytest.raises(SpinoptError, match="taken: out_dir: the output directory is an existing file"):
        export(scout, f, functions="rhs")
    with pytest.raises(SpinoptError, match="because .*taken is a file"):
        export(scout, f / "sub", functions="rhs")
    from spinopt.cli import main

    assert main(["export", scout.path, "--out", str(f), "--functions", "rhs"]) == 2
    assert "taken: --out: the output directory is an existing file" in capsys.readouterr().err


def test_unknown_function_and_options(scout, tmp_path):
    """Invariant: each bad option is a user error naming the argument and the choices; nothing is
    written."""
    with pytest.raises(SpinoptError, match="unknown function 'brun'; choose from rhs, burn, sigma, design"):
        export(scout, tmp_path, functions="rhs,brun")
    with pytest.raises(SpinoptError, match="real: must be one of double, float; got 'half'"):
        export(scout, tmp_path, functions="rhs", real="half")
    with pytest.raises(SpinoptError, match="spin_rate"):
        export(scout, tmp_path, functions="burn", spin_rate=-1.0)
    with pytest.raises(SpinoptError, match="flags: must be a list of compiler options"):
        export(scout, tmp_path, functions="rhs", flags="-O2 -fPIC; rm -rf /")
    assert not any(tmp_path.iterdir())  # nothing written on bad input


def test_missing_compiler_message_and_sources_written(scout, tmp_path, monkeypatch):
    """Invariant: without a C compiler the export fails loudly with the fix, and still writes the
    C sources and the manifest (no library)."""
    monkeypatch.setattr(compile_mod, "find_compiler", lambda: None)
    result = export(scout, tmp_path / "nocc", functions="rhs", compile=True)
    assert not result.success
    assert "no C compiler found" in result.message and "apt-get install gcc" in result.message
    assert "set CC" in result.message
    assert (tmp_path / "nocc" / "spinopt_rhs.c").is_file()
    assert (tmp_path / "nocc" / "manifest.json").is_file()
    assert not list((tmp_path / "nocc").glob("*.so"))


def test_casadi_version_mismatch_is_reported(exported, tmp_path):
    """Invariant: serialized functions from another CasADi version are refused (or, with
    strict=False, loaded with a warning); a directory without a manifest is a user error."""
    copy = tmp_path / "old"
    shutil.copytree(exported.out_dir, copy)
    m = json.loads((copy / "manifest.json").read_text())
    m["versions"]["casadi"] = "3.5.5"
    (copy / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(SpinoptError, match=f"exported with CasADi 3.5.5, running CasADi {ca.__version__}"):
        load_exported(copy)
    with pytest.warns(UserWarning, match="3.5.5"):
        exp = load_exported(copy, strict=False)
    assert "burn" in exp and exp.warnings
    with pytest.raises(SpinoptError, match="not an export directory"):
        load_exported(tmp_path / "nothing")


def test_prefix_is_sanitised_and_spin_option_sets_steps(scout, tmp_path):
    """A user prefix becomes a C identifier; exporting for 240 rpm doubles the burn's steps."""
    result = export(scout, tmp_path, functions="burn", prefix="my-rocket ", spin_rate=240 * RPM)
    assert any("not a C identifier" in w for w in result.warnings)
    m = result.manifest
    assert m["prefix"] == "my_rocket_"
    burn = m["functions"]["burn"]
    assert burn["symbol"] == "my_rocket_burn" and (tmp_path / "my_rocket_burn.c").is_file()
    assert burn["steps"] == 4800
    assert burn["validity"]["spin_rate_range_rpm"][1] == pytest.approx(240, rel=1e-9)
    assert "MY_ROCKET_BURN_STEPS 4800" in (tmp_path / "my_rocket_layout.h").read_text()


def test_problem_from_dict_hashes_its_content(tmp_path, problems_dir):
    """Invariant: the content hash identifies the validated problem, not the file: a dict and the
    file it came from hash alike; changing the spin changes the hash."""
    import yaml

    data = yaml.safe_load((problems_dir / "scout_like.yaml").read_text())
    a = export(spinopt.problem_from_dict(data), tmp_path / "a", functions="rhs").manifest["problem"]
    b = export(spinopt.load_problem(problems_dir / "scout_like.yaml"), tmp_path / "b",
               functions="rhs").manifest["problem"]
    assert a["file_sha256"] is None and a["content_sha256"] == b["content_sha256"]
    data["spin_rate"] = "121 rpm"
    c = export(spinopt.problem_from_dict(data), tmp_path / "c", functions="rhs").manifest["problem"]
    assert c["content_sha256"] != a["content_sha256"]


# -- surrogate functions -------------------------------------------------------------------------


def test_sigma_gradient_matches_finite_differences(exported_surrogate, scout):
    """Oracle: central finite differences of the exported sigma itself."""
    exp = load_exported(exported_surrogate.out_dir)
    params = np.array(scout.disturbances.params(scout.spin_rate), dtype=float)
    sigma, grad = exp["sigma"](params)
    grad = np.array(grad).ravel()
    for name in ("spin_rate", "thrust_misalignment"):
        i = PARAM_NAMES.index(name)
        h = 1e-6 * max(abs(params[i]), 1e-3)
        up, dn = params.copy(), params.copy()
        up[i] += h
        dn[i] -= h
        fd = (float(exp["sigma"](up)[0]) - float(exp["sigma"](dn)[0])) / (2 * h)
        assert grad[i] == pytest.approx(fd, rel=1e-5, abs=1e-12)


# -- command line --------------------------------------------------------------------------------


def test_cli_export_writes_files(problems_dir, tmp_path, capsys):
    """Invariant: the CLI export writes the functions asked for with the validity range of the
    burn; an unknown function is a user error listing the choices (exit 2, no traceback)."""
    from spinopt.cli import main

    code = main(["export", str(problems_dir / "scout_like.yaml"), "--out", str(tmp_path / "o"),
                 "--functions", "rhs,burn", "--spin-rate", "200 rpm"])
    out = capsys.readouterr().out
    assert code == 0
    assert "valid for spin rates up to 200 rpm" in out
    m = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert set(m["functions"]) == {"rhs", "burn"} and m["checks"] == []
    code = main(["export", str(problems_dir / "scout_like.yaml"), "--out", str(tmp_path / "o"),
                 "--functions", "rhs,bogus"])
    err = capsys.readouterr().err
    assert code == 2 and "unknown function 'bogus'; choose from rhs, burn, sigma, design" in err
    assert "Traceback" not in err


def test_cli_export_without_compiler_exits_1(problems_dir, tmp_path, capsys, monkeypatch):
    """Invariant: --compile without a compiler exits 1 (a failed result, not bad input) and keeps
    the C sources."""
    from spinopt.cli import main

    monkeypatch.setattr(compile_mod, "find_compiler", lambda: None)
    code = main(["export", str(problems_dir / "scout_like.yaml"), "--out", str(tmp_path),
                 "--functions", "rhs", "--compile"])
    captured = capsys.readouterr()
    assert code == 1 and "no C compiler found" in captured.err and "install" in captured.err
    assert (tmp_path / "spinopt_rhs.c").is_file()


# -- the design function -------------------------------------------------------------------------


def _rippled_gains(spin_rates):
    """An analytic gain model (as in tests/test_design.py): thrust-misalignment gain 1/p^2 with a
    30 % ripple of period 10 rad/s, so sigma(p) = tol has several roots; other gains zero."""
    p = np.atleast_1d(spin_rates)
    g = np.zeros((len(p), len(DISTURBANCE_NAMES)))
    g[:, 0] = 400.0 / p**2 * (1 + 0.3 * np.sin(2 * math.pi * p / 10.0))
    return g


def test_design_function_matches_design_solve_and_raises_when_infeasible(tmp_path, problems_dir):
    """Independent method: spinopt.design.solve (NumPy scan, then IPOPT called numerically) on the
    same gain model and grid, against the exported symbolic graph, 1e-9 relative; the serialized
    copy behaves the same, and an unreachable tolerance raises (error_on_fail)."""
    from dataclasses import replace

    from spinopt.design import solve, tabulated_gain_model
    from spinopt.design.nlp import design_function
    from spinopt.vehicle import Disturbance, Disturbances

    table = np.linspace(1.0, 60.0, 6000)
    model = tabulated_gain_model(table, _rippled_gains(table), "rippled")
    grid = np.linspace(5.0, 55.0, 400)
    f = design_function(model.function, grid)
    f.save(str(tmp_path / "design.casadi"))
    loaded = ca.Function.load(str(tmp_path / "design.casadi"))
    base = spinopt.load_problem(problems_dir / "scout_min_spin.yaml")
    x = math.radians(0.1)
    for tol_deg in (0.02, 0.05, 0.2):
        tol = math.radians(tol_deg)
        prob = replace(base, design=replace(base.design, pointing_tolerance=tol, spin_rate_range=(5.0, 55.0)),
                       disturbances=Disturbances(thrust_misalignment=Disturbance(x)))
        want = solve(prob, gains=model, verify=False, scan_points=len(grid))
        assert want.success
        for fn in (f, loaded):
            spin, sigma = fn(tol, [x] + [0] * (len(DISTURBANCE_NAMES) - 1))
            assert float(spin) == pytest.approx(want.spin_rate, rel=1e-9)
            assert float(sigma) == pytest.approx(tol, rel=1e-7)
    assert float(f(math.radians(10.0), [x] + [0] * (len(DISTURBANCE_NAMES) - 1))[0]) == pytest.approx(5.0, rel=1e-12)  # bottom
    for fn in (f, loaded):
        with pytest.raises(RuntimeError, match="nlpsol process failed"):
            fn(math.radians(0.001), [x] + [0] * (len(DISTURBANCE_NAMES) - 1))


def test_exported_design_matches_solve(problems_dir, tmp_path):
    """Independent method: design.solve on the linear surrogate (no 6-DOF verification) gives the
    spin the exported (serialized) design function returns for the same tolerance and
    disturbances; an unreachable tolerance raises."""
    from spinopt.models import linear
    from spinopt.design import solve

    problem = spinopt.load_problem(problems_dir / "scout_min_spin.yaml")
    result = export(problem, tmp_path, functions="design")
    assert result.manifest["functions"]["design"]["files"]["c"] is None
    exp = load_exported(tmp_path)
    want = solve(problem, verify=False, surrogate="linear")
    x = [getattr(problem.disturbances, n).value for n in spinopt.DISTURBANCE_NAMES]
    spin, sigma = exp["design"](problem.design.pointing_tolerance, x)
    assert float(spin) == pytest.approx(want.spin_rate, rel=1e-6)
    # At the exported spin the linear model's own complex gains (NumPy) meet the tolerance.
    worst = float(np.sum(np.abs(linear.gains(problem.vehicle, [float(spin)]))[0] * np.array(x)))
    assert worst == pytest.approx(problem.design.pointing_tolerance, rel=1e-6)
    assert float(sigma) == pytest.approx(worst, rel=1e-9)
    with pytest.raises(RuntimeError, match="nlpsol process failed"):
        exp["design"](1e-9, x)


def test_exported_burn_carries_the_physics_options(scout, tmp_path):
    """Independent method: the serialized burn of a stage with a free roll and the jet Coriolis
    force against spinopt.simulate with the same options (RK4, the same 2400 steps); the manifest
    says which options it was built with. (A rigid body whose spin changes gives a different
    sigma from the default: 5 % on this stage, so the options are in, not ignored.)"""
    from dataclasses import replace

    opts = replace(scout, vehicle=replace(scout.vehicle, roll="free", jet_coriolis=True))
    result = export(opts, tmp_path / "opts", functions="burn", compile=False)
    assert result.manifest["physics"]["roll"] == "free" and result.manifest["physics"]["jet_coriolis"]
    exp = load_exported(result.out_dir)
    params = opts.disturbances.params(opts.spin_rate)
    _, sigma = exp["burn"](exp["initial_state"](params), params)
    expected = spinopt.simulate(opts, method="rk4", steps=2400).sigma_final
    assert float(sigma) == pytest.approx(expected, rel=SAME_STEPS_RTOL)
    assert abs(expected / spinopt.simulate(scout, method="rk4", steps=2400).sigma_final - 1) > 0.01
