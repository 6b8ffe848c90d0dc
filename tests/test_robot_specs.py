"""Robots in specs (docs/robots.md): namespaces (`prefix`), bases (`base planar |
diff_drive | free`), `control` (locked joints), mimic joints, couplings not honoured;
NV != NQ through the generated controller: its `integrate` (C) against the runtime's
(Python) and MuJoCo's mj_integratePos, and the floating-base example's closed loop."""

from __future__ import annotations

import ctypes
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from itasc_dsl.errors import SpecErrors
from itasc_dsl.pipeline import Pipeline
from itasc_dsl.runtime import load_controller

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "examples" / "specs" / "models"
ROVER = MODELS / "rover_arm.urdf"


def _check(tmp_path, text: str, robot_files=(ROVER,)):
    for f in robot_files:
        shutil.copy(f, tmp_path / f.name)
    path = tmp_path / "s.itasc"
    path.write_text(text)
    return Pipeline({}).check_file(path)


def _errors(tmp_path, text: str) -> list[str]:
    with pytest.raises(SpecErrors) as info:
        _check(tmp_path, text)
    return [d.message for d in info.value.diagnostics]


TWO_ARMS = """task two
robot left from "rover_arm.urdf" prefix "l_"
robot right from "rover_arm.urdf" prefix "r_" {
    base at [1, 0, 0] m
}
frame a on left link l_tool
frame b on right link r_tool
chain c: cartesian a -> b
constraint meet: c.x -> 0 m gain 1 1/s
"""


def test_the_same_file_twice_with_prefixes(tmp_path):
    prog = _check(tmp_path, TWO_ARMS).program
    names = [j.name for j in prog.joints]
    assert names[:5] == ["l_arm_yaw", "l_shoulder", "l_elbow", "l_wrist", "l_finger"]
    assert names[5:] == ["r_arm_yaw", "r_shoulder", "r_elbow", "r_wrist", "r_finger"]
    assert prog.robots[0].prefix == "l_"


def test_without_prefixes_the_clash_suggests_one(tmp_path):
    text = TWO_ARMS.replace(' prefix "l_"', "").replace(' prefix "r_"', "")
    msgs = _errors(tmp_path, text.replace("l_tool", "tool").replace("r_tool", "tool"))
    assert any('load one of them with a prefix (`robot right from "rover_arm.urdf" prefix '
               '"right_"`)' in m for m in msgs), msgs


def test_bad_prefix_and_base_type_are_named(tmp_path):
    msgs = _errors(tmp_path, 'task t\nrobot r from "rover_arm.urdf" prefix "1x"\n')
    assert any("prefix `1x` must be a name's beginning" in m for m in msgs)
    msgs = _errors(tmp_path, 'task t\nrobot r from "rover_arm.urdf" {\n  base planr\n}\n')
    assert any("unknown base type `planr`" in m and "did you mean `planar`" in m for m in msgs)
    msgs = _errors(tmp_path, 'task t\nrobot r from "rover_arm.urdf" {\n'
                   '  base planar at [0, 0, 0] m rpy [10, 0, 0] deg\n}\n')
    assert any("turns about the vertical only" in m for m in msgs)


def test_a_mimic_joint_is_named_as_one(tmp_path):
    msgs = _errors(tmp_path, 'task t\nrobot r from "rover_arm.urdf" {\n'
                   '  group g = finger_mirror\n}\n')
    assert msgs == ["joint `finger_mirror` follows joint `finger` (a mimic joint): it moves "
                    "with it and has no coordinate of its own"]


def test_control_locks_the_other_joints(tmp_path):
    prog = _check(tmp_path, """task t
robot r from "rover_arm.urdf" {
    base diff_drive at [1, 2, 0] m rpy [0, 0, 90] deg
    group arm = arm_yaw, shoulder, elbow, wrist
    group platform = r_x, r_y, r_yaw
    control platform, arm
}
""").program
    locked = [j.name for j in prog.joints if j.locked]
    assert locked == ["finger"]
    assert [v.name for v in prog.dofs] == ["r_v", "r_omega", "arm_yaw", "shoulder", "elbow",
                                           "wrist"]
    init = {j.name: j.initial for j in prog.joints}
    assert (init["r_x"], init["r_y"]) == (1.0, 2.0) and init["r_yaw"] == pytest.approx(np.pi / 2)
    msgs = _errors(tmp_path, 'task t\nrobot r from "rover_arm.urdf" {\n  base free\n'
                   '  group g = r_x\n  control g\n}\n')
    assert any("moves some coordinates of joint `r`" in m for m in msgs), msgs


def test_couplings_that_are_not_honoured_are_warned_about(tmp_path):
    (tmp_path / "t.xml").write_text(
        '<mujoco><worldbody><body name="a"><joint name="j1" range="-1 1"/><geom size=".1"/>'
        '<body name="b"><joint name="j2" range="-1 1"/><geom size=".1"/></body></body>'
        '</worldbody><tendon><fixed name="tie"><joint joint="j1" coef="1"/>'
        '<joint joint="j2" coef="-1"/></fixed></tendon>'
        '<equality><weld name="glue" body1="a" body2="b"/>'
        '<joint joint1="j2" joint2="j1" polycoef="0 2 0 0 0"/></equality></mujoco>')
    path = tmp_path / "s.itasc"
    path.write_text('task t\nrobot r from "t.xml"\n')
    result = Pipeline({}).check_file(path)
    warned = [d.message for d in result.warnings if "not honoured" in d.message]
    assert len(warned) == 2, warned
    assert any("tendon fixed `tie`" in m for m in warned)
    assert any("equality weld `glue`" in m for m in warned)
    # the joint equality is honoured: j2 follows j1, twice as fast
    assert [j.name for j in result.program.joints] == ["j1"]
    assert result.program.models[0].joint("j2").mimic.multiplier == 2.0
    assert all(d.span.line == 2 for d in result.warnings if "not honoured" in d.message)


BASES = """task bases
robot car from "rover_arm.urdf" {
    base diff_drive at [0.5, -0.2, 0] m rpy [0, 0, 30] deg
    group arm = arm_yaw, shoulder, elbow, wrist
    control arm, car_x, car_y, car_yaw
}
robot fly from "rover_arm.urdf" prefix "f_" {
    base free at [0, 1, 1] m rpy [10, 20, 30] deg
}
frame a on car link tool
frame b on fly link f_tool
chain c: cartesian a -> b
constraint meet: c.x -> 0 m gain 1 1/s
limits {
    velocity car_v <= 1 m/s
    velocity car_omega <= 1 rad/s
}
"""


@pytest.fixture(scope="module")
def bases(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bases")
    shutil.copy(ROVER, tmp / ROVER.name)
    (tmp / "s.itasc").write_text(BASES)
    pipe = Pipeline({})
    pipe.compile_program(pipe.check_file(tmp / "s.itasc").program, tmp / "build")
    return load_controller(tmp / "build")


def _c_integrate(ctl, q, qdot, h):
    out = np.zeros(ctl.nq)
    dp = ctypes.POINTER(ctypes.c_double)
    q, qdot = np.ascontiguousarray(q, float), np.ascontiguousarray(qdot, float)
    status = ctl._integrate(q.ctypes.data_as(dp), qdot.ctypes.data_as(dp), h,
                            out.ctypes.data_as(dp))
    assert status == 0
    return out


@pytest.mark.slow
def test_integrate_c_python_and_mujoco_agree(bases):
    ctl = bases
    assert (ctl.nq, ctl.nv) == (3 + 5 + 7 + 5, 2 + 4 + 6 + 5)
    assert ctl.velocity_names[:2] == ["car_v", "car_omega"]
    rng = np.random.default_rng(0)
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    fly = ctl.joint_names.index("fly_x")
    for h in (1e-3, 0.05, 0.7):
        qdot = rng.normal(size=ctl.nv)
        py = ctl.integrate(q, qdot, h)
        np.testing.assert_allclose(_c_integrate(ctl, q, qdot, h), py, atol=1e-14)
        # the locked finger does not move
        assert py[ctl.joint_names.index("finger")] == q[ctl.joint_names.index("finger")]
        # the free base: MuJoCo's own integration of a free joint
        m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/>'
                                           '<geom size=".1"/></body></worldbody></mujoco>')
        qpos = q[fly:fly + 7].copy()
        vfly = ctl.velocity_names.index("fly_x")
        mujoco.mj_integratePos(m, qpos, qdot[vfly:vfly + 6], h)
        np.testing.assert_allclose(py[fly:fly + 7], qpos, atol=1e-12)
        # the diff-drive base against a fine Euler integration of its ODE
        x, y, yaw = q[:3]
        v, w = qdot[:2]
        n = 20000
        for _ in range(n):
            x, y, yaw = x + v * np.cos(yaw) * h / n, y + v * np.sin(yaw) * h / n, yaw + w * h / n
        np.testing.assert_allclose(py[:3], [x, y, yaw], atol=5e-4 * h)


@pytest.mark.slow
def test_locked_joints_are_read_and_not_moved(bases):
    ctl = bases
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    r0 = ctl.step(q, 0.0)
    assert r0.qdot.shape == (ctl.nv,) and "finger" not in ctl.velocity_names
    # the reading of a locked joint changes the kinematics (it is in q)
    q2 = q.copy()
    q2[ctl.joint_names.index("finger")] += 0.02
    y, _ = ctl.outputs(q, 0.0)
    y2, _ = ctl.outputs(q2, 0.0)
    assert y2[0] == pytest.approx(y[0])  # the tool sits between the fingers
    # the diff-drive base moves along its heading only: its lateral velocity is 0
    yaw = q[2]
    h = 0.01
    qn = ctl.integrate(q, r0.qdot, h)
    lateral = -np.sin(yaw) * (qn[0] - q[0]) + np.cos(yaw) * (qn[1] - q[1])
    assert abs(lateral) < 1e-6 * h


@pytest.mark.slow
def test_floating_base_example_reaches_its_6d_goal(tmp_path):
    """examples/specs/floating_reach.itasc, kinematically (q moved by integrate): the
    tool's pose error decays as the gain says, e(t) = e(0) exp(-t), to below 1e-6, and
    the base quaternion stays unit."""
    spec = ROOT / "examples" / "specs" / "floating_reach.itasc"
    pipe = Pipeline({})
    pipe.compile_program(pipe.check_file(spec).program, tmp_path)
    ctl = load_controller(tmp_path)
    assert (ctl.nq, ctl.nv) == (12, 10)
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    h = 0.005
    e0 = None
    for k in range(int(20 / h)):
        r = ctl.step(q, k * h)
        assert r.status == 0
        e0 = np.abs(r.y).max() if e0 is None else e0
        if k == int(2 / h):  # velocity limits inactive: exponential decay at gain 1
            assert np.abs(r.y).max() == pytest.approx(e0 * np.exp(-2.0), rel=0.05)
        q = ctl.integrate(q, r.qdot, h)
    assert np.abs(r.y).max() < 1e-6
    assert np.linalg.norm(q[3:7]) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.slow
def test_analyze_counts_velocities_not_coordinates():
    """`itascc analyze` on the floating example: 6 rows of rank 6 leave NV - 6 = 4 degrees
    of freedom (NQ is 12, NV 10), and a diff-drive base's velocity is named as such."""
    from itasc_dsl.pipeline import check_file
    from itasc_dsl.tools.analyze import analyze

    a = analyze(check_file(ROOT / "examples" / "specs" / "floating_reach.itasc")[0])
    level = a.phases[0].levels[0]
    assert (level.rank, level.dof_left) == (6, 4)
    m = analyze(check_file(ROOT / "examples" / "specs" / "mobile_reach.itasc")[0])
    assert m.phases[0].levels[0].speed_joint == "rover_v"
