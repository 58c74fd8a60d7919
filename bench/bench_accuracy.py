"""Accuracy of the 6-DOF on motor curves, and how its error estimate compares with the true error.

For each stage (the examples and three RASP curves with an ignition spike, a near-discontinuity
and a tail-off, masses and inertias following the impulse, mass-flow damping; the curves are those
of tests/test_accuracy.py): the relative error of sigma against CVODES (rtol 1e-12) restarted at
every breakpoint, for the default ``dp5_nonrolling`` batch at 1, 2 and 4 times the default
resolution and for the old rule (the same steps from the rotation alone, no step boundaries on the
breakpoints), with the steps taken, the error estimate and its ratio to the true error.

    python bench/bench_accuracy.py            # about a minute (CasADi's virtual machine)
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from spinopt import load_problem  # noqa: E402
from spinopt.models.sixdof import (  # noqa: E402
    N_SCALES, N_STATES, SixDof, initial_state, reference_velocity, sigma_of_velocity, steps_for_burn,
)
from test_accuracy import CURVES, MOTOR_YAML, cvodes_sigma  # noqa: E402  (the curves and the oracle)


def old_rule(sim, vehicle, params, n):
    """sigma of the burn at ``n`` uniform steps, breakpoints straddled (the rule before issue 15)."""
    xt = ca.vertcat(initial_state(vehicle, ca.DM(params)), ca.DM.zeros(1 + sim.error_states))
    xt = sim.block.fold(n // sim.block_steps)(xt, vehicle.burn_time / n, params, ca.DM.ones(N_SCALES))
    return float(sigma_of_velocity(xt[3:6], reference_velocity(vehicle, (0.0, 0.0, 0.0))))


def main():
    stages = {name: load_problem(ROOT / "problems" / f"{name}.yaml")
              for name in ("scout_like", "spherical_motor", "scout_motor_file")}
    tmp = Path(tempfile.mkdtemp(prefix="bench_accuracy_"))
    for name, text in CURVES.items():
        (tmp / f"{name}.eng").write_text(text)
        (tmp / f"{name}.yaml").write_text(MOTOR_YAML.format(name=name))
        stages[name] = load_problem(tmp / f"{name}.yaml")
    print("| stage | resolution | steps | sigma rel. error | estimate (rel.) | estimate / error | old rule: steps, error |")
    print("|---|---|---|---|---|---|---|")
    for name, problem in stages.items():
        v = problem.vehicle
        params = np.array(problem.disturbances.params(problem.spin_rate))
        truth = cvodes_sigma(v, problem.gravity, params)
        sim = SixDof.build(v, problem.gravity, method="dp5_nonrolling", compile=False)
        n = int(steps_for_burn(v, params, method="dp5_nonrolling")[0])
        for k in (1, 2, 4):
            out = sim.batch(params[None, :], n_steps=k * n, lanes=False)
            error = abs(out.sigma[0] / truth - 1)
            old = abs(old_rule(sim, v, params, k * n) / truth - 1)
            print(f"| {name} | {k} x default | {out.steps_taken[0]} | {error:.1e} | "
                  f"{out.error[0] / truth:.1e} | {out.error[0] / truth / error:.1f} | {k * n}, {old:.1e} |")


if __name__ == "__main__":
    main()
