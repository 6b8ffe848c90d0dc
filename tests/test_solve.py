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


@pytest.mark.slow
def test_lift_honours_hold_and_by_from_where_the_phase_starts(program):
    """`lift` (raise: place.z -> smooth by 0.1 m, stay_x/stay_y: -> hold) starts where
    `approach`, `close` and `hold` end: there the pinch point is raised by exactly 0.1 m
    and keeps its x and y, and level 1 is met. The oracle is MuJoCo's forward kinematics
    of the pinch site at the two solutions. (Before, `hold` read as 0 and `by` as the
    absolute value 0.1 m: level 1 "NOT met".)"""
    import mujoco

    lift = solve(program, "lift")
    assert lift.path == ("approach", "close", "hold")
    assert lift.levels[0].met, lift.levels[0].violations
    hold = solve(program, "hold")
    model = mujoco.MjModel.from_xml_path(str(ROOT / "specs" / "models" / "lwr_sdh.xml"))
    data = mujoco.MjData(model)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "pinch")

    def pinch(q):
        for name, v in zip(program.joints, q, strict=True):
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name.name)
            data.qpos[model.jnt_qposadr[jid]] = v
        mujoco.mj_kinematics(model, data)
        return data.site_xpos[site].copy()

    np.testing.assert_allclose(pinch(lift.q) - pinch(hold.q), [0, 0, 0.1], atol=1e-6)


def test_hold_in_the_first_phase_is_the_initial_value_and_units_follow_joints(tmp_path):
    """`-> hold` in the first phase keeps the output's value at the initial
    configuration; prismatic joints print in m; CasADi's and IPOPT's messages (here "NLP
    is overconstrained": more equality rows than joints) stay off the terminal."""
    import shutil

    from itasc_dsl.tools.position import report

    rover = ROOT / "examples" / "specs" / "models" / "rover_arm.urdf"
    shutil.copy(rover, tmp_path / rover.name)
    spec = tmp_path / "s.itasc"
    spec.write_text('task s\nrobot r from "rover_arm.urdf" {\n  initial shoulder = 20 deg\n'
                    '  initial finger = 1 cm\n}\nframe tool on r link tool\n'
                    'chain c: cartesian world -> tool (x, y, z, a, b, g)\n'
                    'constraint keep_x: c.x -> hold gain 1 1/s\n'
                    'constraint up: c.z -> 0.8 m gain 1 1/s\n'
                    + "".join(f"constraint k{i}: c.{n} -> 0 gain 1 1/s\n"
                              for i, n in enumerate(("y", "a", "b", "g", "a")))
                    + 'constraint f: q.finger -> 2 cm gain 1 1/s\n')
    prog = check_file(spec)[0]
    sol = solve(prog)
    out = dict(sol.outputs)
    x0 = dict(solve(prog, q0=np.array([j.initial for j in prog.joints])).outputs)["c.x"]
    assert out["c.x"] == pytest.approx(x0)
    text = report(sol)
    assert "finger                    0.020000 m" in text
    assert "shoulder" in text and " deg)" in text
    assert "overconstrained" in sol.messages
    assert "overconstrained" not in text and "overconstrained" in report(sol, verbose=True)
