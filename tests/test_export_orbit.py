"""Export of a problem with a trajectory section (issue 18): the burn in its orbit, its helpers,
and the elements of a burnout state; escape burns end to end.

Oracles: the in-memory CasADi functions the export was made from (the compiled libraries must
reproduce them to rounding); ``spinopt.simulate`` on the same problem with the same RK4 steps (its
own code path: a compiled step mapped over the burn, and the compiled undisturbed burn), so sigma
and the burnout agree to rounding; ``orbit.orbital_elements`` (NumPy, with its None for what an
orbit lacks) for the exported elements and their flags; a C program built from the README's own
example; the rules (nothing silently flat).
"""

from __future__ import annotations

import json
import math
import re
import subprocess

import numpy as np
import pytest

import spinopt
from spinopt import native
from spinopt.codegen import export, load_exported
from spinopt.errors import SpinoptError
from spinopt.models.orbit import SMOOTH_ELEMENT_NAMES, orbital_elements

HAS_COMPILER = native.find_compiler() is not None
needs_compiler = pytest.mark.skipif(not HAS_COMPILER, reason="no C compiler")
# the exported burn against simulate's: the same RK4 steps and the same undisturbed burn, summed
# in another grouping
SAME_STEPS_RTOL = 1e-9


@pytest.fixture(scope="module")
def exported(tmp_path_factory, injection):
    out = tmp_path_factory.mktemp("export") / "orbit"
    return export(injection, out, compile=HAS_COMPILER)


def _nominal_x0(exp):
    m = exp.manifest
    trajectory = [x["value"] for x in m["trajectory"]["ignition"]]
    row = np.array(exp.functions["ignition"](trajectory)).ravel()
    return row


def test_defaults_and_checks(exported):
    """Oracle: the in-memory functions. A trajectory problem exports the orbit-aware rhs and burn
    and the elements (not the flat-space sigma and design), and every compiled library matches
    its function to 1e-12."""
    assert exported.functions == ("rhs", "burn", "elements")
    if HAS_COMPILER:
        checked = {c["function"] for c in exported.checks if c.get("ok")}
        assert checked == {"rhs", "burn", "initial_state", "ignition", "elements"}
        assert exported.success


@pytest.mark.parametrize("source", ["casadi", "library"])
def test_the_burn_reproduces_simulate(exported, injection, source):
    """Oracle: ``spinopt.simulate`` (RK4, the export's 2400 steps): sigma, the inertial burnout
    and the undisturbed burnout to rounding, from the ignition the helpers build of the file's
    named ignition quantities."""
    if source == "library" and not HAS_COMPILER:
        pytest.skip("no C compiler")
    exp = load_exported(exported.out_dir, source=source)
    row = _nominal_x0(exp)
    assert row == pytest.approx(np.array([x["value"] for x in exp.manifest["trajectory"]["ignition_layout"]]),
                                rel=1e-15, abs=1e-9)
    params = injection.disturbances.params(injection.spin_rate)
    xf, sigma, undisturbed = (np.array(o).ravel() for o in exp.functions["burn"](
        exp.functions["initial_state"](params, row), params))
    run = spinopt.simulate(injection, method="rk4", steps=2400)
    assert float(sigma[0]) == pytest.approx(run.sigma_final, rel=SAME_STEPS_RTOL)
    assert xf[:6] == pytest.approx(run.injection.burnout_state, rel=1e-12)
    assert undisturbed == pytest.approx(run.injection.undisturbed_state, rel=1e-13)


def test_the_elements_against_orbital_elements(exported, injection):
    """Oracle: ``orbit.orbital_elements``: each exported element equals its value, on the
    6-DOF's burnout and on an escape state, where the apogee is undefined: value 0 and flag 0
    (spinopt's None), never NaN."""
    exp = load_exported(exported.out_dir)
    run = spinopt.simulate(injection)
    hyperbolic = run.injection.burnout_state * np.array([1, 1, 1, 1.5, 1.5, 1.5])
    for state in (run.injection.burnout_state, hyperbolic):
        values, jac, defined = (np.array(o) for o in exp.functions["elements"](state[:3], state[3:6]))
        values, defined = values.ravel(), defined.ravel()
        assert np.all(np.isfinite(values)) and np.all(np.isfinite(jac))
        e = orbital_elements(state[:3], state[3:6])
        for i, name in enumerate(SMOOTH_ELEMENT_NAMES):
            field = re.sub(r"_(m|rad|m_s|m2_s2|m2_s)$", "", name)
            want = getattr(e, field, None) if hasattr(e, field) else "n/a"
            if want == "n/a":  # eccentricity components, radius, speed: not OrbitalElements fields
                continue
            if want is None:
                assert defined[i] == 0.0 and values[i] == 0.0, name
            else:
                assert defined[i] == 1.0, name
                got = values[i] % (2 * math.pi) if name.endswith("_rad") and "flight" not in name else values[i]
                assert got == pytest.approx(want, rel=1e-12, abs=1e-12), name
    assert e.c3 > 0 and e.apogee_altitude is None


def test_manifest_names_the_ignition_with_units(exported, injection):
    """Oracle: the problem file: the manifest's trajectory section names each ignition quantity
    with its unit and value (SI), the burn says what method it is and the frame, and the layout
    header gives C the indices."""
    m = json.loads((exported.out_dir / "manifest.json").read_text())
    t = m["trajectory"]
    names = {x["name"]: (x["units"], x["value"]) for x in t["ignition"]}
    assert names["altitude"] == ("m", 700e3) and names["speed"] == ("m/s", 4850.0)
    assert names["latitude"] == ("rad", pytest.approx(math.radians(28.5)))
    assert [x["name"] for x in t["ignition_layout"]] == ["x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz"]
    assert t["undisturbed_orbit"]["apogee_altitude_km"] == pytest.approx(1518.92, abs=0.01)
    burn = m["functions"]["burn"]
    assert burn["method"] == "rk4" and burn["undisturbed_burn"]["method"] == "dp5"
    assert "inertial" in burn["frame"] and burn["steps"] == 2400
    assert [p["name"] for p in burn["helpers"]["ignition"]["inputs"]] == ["trajectory"]
    header = (exported.out_dir / "spinopt_layout.h").read_text()
    assert "#define SPINOPT_TRAJECTORY_PITCH 6  /* [rad] */" in header
    assert "#define SPINOPT_ELEMENT_APOGEE_ALTITUDE_M 11  /* [m] */" in header
    readme = (exported.out_dir / "README.md").read_text()
    assert "spinopt_ignition" in readme and "inertial" in readme


@needs_compiler
def test_the_readmes_c_example_runs(exported, injection, tmp_path):
    """Oracle: ``spinopt.simulate`` again, through the README's own C example for the burn
    (wrapped in a main that prints sigma): it compiles, runs, and gives the file's sigma for
    its 0.1 deg at 120 rpm to the example's rounded inputs."""
    readme = (exported.out_dir / "README.md").read_text()
    block = readme.split("## `burn`")[1].split("```c")[1].split("```")[0]
    includes = [line for line in block.splitlines() if line.startswith("#include")]
    body = [line for line in block.splitlines() if not line.startswith("#include")]
    source = "\n".join(["#include <stdio.h>", *includes, "int main(void) {", *body,
                        'printf("%.17g\\n", sigma);', "return status;", "}"])
    path = tmp_path / "example.c"
    path.write_text(source)
    exe = tmp_path / "example"
    out = exported.out_dir
    build = subprocess.run([native.find_compiler(), "-O2", "-std=c99", "-I", str(out), str(path),
                            str(out / "spinopt_burn.c"), "-o", str(exe), "-lm"], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    # the example's inputs are the file's rounded (heading 1.5708, latitude 0.4974, 12.566 rad/s)
    assert float(run.stdout) == pytest.approx(spinopt.simulate(injection).sigma_final, rel=2e-3)


def test_flat_space_functions_are_refused_with_a_trajectory(injection, tmp_path, scout):
    """Oracle: the rule (nothing silently flat): sigma and design are flat-space functions and are
    refused for a trajectory problem, elements needs one; without a trajectory the default set
    is unchanged."""
    with pytest.raises(SpinoptError, match="flat-space function"):
        export(injection, tmp_path / "a", functions="burn,sigma")
    with pytest.raises(SpinoptError, match="no trajectory section"):
        export(scout, tmp_path / "b", functions="elements")
    flat = export(scout, tmp_path / "c", functions=None)
    assert flat.functions == ("rhs", "burn", "sigma", "design")


def _escape_file(problems_dir, tmp_path):
    text = (problems_dir / "scout_injection.yaml").read_text().replace("speed: 4850 m/s", "speed: 8600 m/s")
    assert "8600 m/s" in text
    path = tmp_path / "escape.yaml"
    path.write_text(text)
    return path


def _no_nan(text: str):
    def refuse(name):
        raise AssertionError(f"{name} in the JSON")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("model", ["sixdof", "linear"])
def test_escape_burn_end_to_end(problems_dir, tmp_path, capsys, model):
    """Oracle: an escape orbit (C3 > 0) has no apogee and no period: ``spinopt simulate --json``
    of a problem whose ignition speed (8600 m/s at 700 km) makes the burnout hyperbolic gives
    them null with a note, in the orbit and its deviation, and no NaN anywhere in the JSON; the
    text prints "none"."""
    from spinopt.cli import main

    path = _escape_file(problems_dir, tmp_path)
    assert main(["simulate", str(path), "--json", "--model", model]) == 0
    data = _no_nan(capsys.readouterr().out)
    for key in ("orbit", "orbit_undisturbed"):
        assert data[key]["c3_km2_s2"] > 0
        assert data[key]["apogee_altitude_km"] is None and data[key]["period_s"] is None
        assert any("escape" in n for n in data[key]["notes"])
    assert data["orbit_deviation"]["apogee_altitude_km"] is None and data["orbit_deviation"]["period_s"] is None
    assert data["orbit"]["semi_major_axis_km"] < 0
    assert main(["simulate", str(path), "--model", model]) == 0
    out = capsys.readouterr().out
    assert "apogee none" in out or "x none" in out


def test_escape_burn_exports(problems_dir, tmp_path):
    """Oracle: the same escape orbit through the export: the manifest's undisturbed orbit has the
    apogee and period null with the note (JSON without NaN), and the exported elements flag the
    apogee undefined on its burnout."""
    problem = spinopt.load_problem(_escape_file(problems_dir, tmp_path))
    result = export(problem, tmp_path / "out", functions="burn,elements")
    manifest = _no_nan((tmp_path / "out" / "manifest.json").read_text())
    orbit = manifest["trajectory"]["undisturbed_orbit"]
    assert orbit["apogee_altitude_km"] is None and orbit["period_s"] is None and orbit["c3_km2_s2"] > 0
    assert any("escape" in n for n in orbit["notes"])
    exp = load_exported(result.out_dir)
    state = np.array(manifest["trajectory"]["undisturbed_burnout_state"]["value"])
    values, _, defined = (np.array(o).ravel() for o in exp.functions["elements"](state[:3], state[3:6]))
    k = SMOOTH_ELEMENT_NAMES.index("apogee_altitude_m")
    assert defined[k] == 0.0 and values[k] == 0.0 and np.all(np.isfinite(values))
