"""The position-level problem solved by IPOPT is the reference for where the velocity
controller converges (formulation.md, "Position-level check with IPOPT")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from itasc_dsl import runtime
from itasc_dsl.pipeline import Pipeline, check_file
from itasc_dsl.tools.position import SINGULAR_OFFSET, solve

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "pinch_grasp.itasc"


@pytest.fixture(scope="module")
def program():
    return check_file(SPEC)[0]


def test_ipopt_meets_level_one_of_the_approach(program):
    sol = solve(program, "approach")
    level1 = sol.levels[0]
    assert level1.met
    for name, violation in level1.violations:
        assert violation < 1e-6, name
    out = dict(sol.outputs)
    assert out["grasp.r"] == pytest.approx(SINGULAR_OFFSET, abs=1e-9)
    assert -0.1 - 1e-9 <= out["grasp.h"] <= 0.1 + 1e-9
    q = np.array(sol.q)
    lo = np.array([j.lower for j in program.joints])
    hi = np.array([j.upper for j in program.joints])
    assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)


@pytest.mark.slow
def test_closed_loop_converges_to_the_ipopt_optimum(program, tmp_path):
    """Integrate the generated controller's qdot (no physics) through the approach: the
    constraints hold and the index ends within 1 % of the position-level optimum."""
    sol = solve(program, "approach")
    iz_ipopt = dict(sol.outputs)["i_z"]
    Pipeline().compile_program(program, tmp_path)
    ctl = runtime.load_controller(tmp_path)
    q = np.array([j.initial for j in program.joints])
    dt, t = 1e-3, 0.0
    while ctl.phase == 0 and t < 30.0:
        r = ctl.step(q, t)
        assert r.status in (0, 1)
        q = q + dt * r.qdot
        t += dt
    y = dict(zip(ctl.output_names, ctl.step(q, t).y, strict=True))
    assert y["grasp.r"] < 1e-3
    for angle in ("grasp.alpha", "grasp.beta"):
        assert abs(y[angle]) < 1e-4, angle
    # gamma is measured from the radial direction, which the axis (r -> 0) leaves
    # undefined: its row grows like 1/r, and the Euler steps of the null-space motion
    # leave an error proportional to dt (measured 5.3e-3 rad at dt = 2 ms, 2.7e-3 at 1 ms)
    assert abs(y["grasp.gamma"]) < 1e-2
    # the band holds to second order in the step: Euler steps of a curved motion along
    # the bound overshoot by O(dt |qdot|^2) (measured 8e-5 m at dt = 1 ms)
    assert -0.1 - 2e-4 <= y["grasp.h"] <= 0.1 + 2e-4
    assert y["i_z"] == pytest.approx(iz_ipopt, rel=0.01), (y["i_z"], iz_ipopt)


def test_conflicting_phase_is_reported(program):
    """In `lift` the glass pose stays the default (p is fixed at position level), so
    raising the pinch point 0.1 m conflicts with the orientation rows measured on the
    glass: IPOPT cannot meet level 1 and says which rows remain violated."""
    sol = solve(program, "lift")
    assert not sol.levels[0].met
    violated = [n for n, v in sol.levels[0].violations if v > 1e-6]
    assert "raise" in violated
