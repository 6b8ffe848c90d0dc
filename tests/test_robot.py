"""load_robot: the kinematic tree and limits against MuJoCo and the generator, and clear
RobotLoadError messages for every kind of bad input."""

from __future__ import annotations

import math
import os
from pathlib import Path

import mujoco
import numpy as np
import pytest
from randomtrees import random_tree, to_mjcf, to_urdf

from itasc_dsl.model.robot import RobotLoadError, load_robot

ROOT = Path(__file__).resolve().parent.parent
LWR = ROOT / "specs" / "models" / "lwr_sdh.xml"


@pytest.mark.parametrize("seed", range(10))
@pytest.mark.parametrize("degrees", [False, True])
def test_mjcf_limits_vs_mujoco(seed, degrees, tmp_path):
    tree = random_tree(seed, max_joints=10)
    path = tmp_path / "t.xml"
    path.write_text(to_mjcf(tree, degrees=degrees))
    robot = load_robot(path)
    mm = mujoco.MjModel.from_xml_path(str(path))
    bodies = {f"j_{b.name}": b for b in tree.bodies}
    for j in robot.joints:
        jid = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, j.name)
        kind = {0: "free", 1: "ball", 2: "prismatic", 3: "revolute"}[int(mm.jnt_type[jid])]
        if mm.jnt_limited[jid]:
            assert j.kind == kind
            # MuJoCo converts hinge ranges to radians; slide ranges stay metres.
            assert j.lower == pytest.approx(mm.jnt_range[jid][0], abs=1e-12)
            assert j.upper == pytest.approx(mm.jnt_range[jid][1], abs=1e-12)
        else:
            assert kind == "revolute" and j.kind == "continuous"
            assert (j.lower, j.upper) == (-math.inf, math.inf)
        assert j.velocity == bodies[j.name].velocity
        assert np.linalg.norm(j.axis) == pytest.approx(1.0)
    assert set(robot.site_names) == {f"s_{b.name}" for b in tree.bodies}
    assert set(robot.link_names) == {b.name for b in tree.bodies}


def test_urdf_limits_and_frames(tmp_path):
    tree = random_tree(5, max_joints=8, joint_pos=False)
    path = tmp_path / "t.urdf"
    path.write_text(to_urdf(tree))
    robot = load_robot(path)
    assert robot.name == tree.name and robot.path == str(path)
    bodies = {f"j_{b.name}": b for b in tree.bodies}
    for j in robot.joints:
        b = bodies[j.name]
        assert j.kind == {"slide": "prismatic"}.get(
            b.joint, "revolute" if b.limited else "continuous"
        )
        if j.kind != "continuous":
            assert (j.lower, j.upper) == pytest.approx((b.lower, b.upper))
        assert j.velocity == pytest.approx(b.velocity)
    assert "s_b0" in robot.link_names and robot.site_names == ()


def test_reference_robot():
    if not LWR.is_file():
        pytest.skip("lwr_sdh.xml not written yet")
    r = load_robot(LWR)
    assert r.nq == 15
    expected = {f"arm_j{i}" for i in range(1, 8)} | {
        "f1_base",
        "f1_distal",
        "f2_base",
        "f2_distal",
        "f3_base",
        "f3_distal",
        "f1_rot",
        "f2_rot",
    }
    assert set(r.joint_names) == expected
    assert {"pinch", "envelope"} <= set(r.site_names)
    mm = mujoco.MjModel.from_xml_path(str(LWR))
    for j in r.joints:
        jid = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, j.name)
        if mm.jnt_limited[jid]:
            assert (j.lower, j.upper) == pytest.approx(tuple(mm.jnt_range[jid]), abs=1e-12)
    # pinch and envelope are fixed to the wrist: they hang from arm_j7
    assert r.frame("pinch").parent == r.joint_names.index("arm_j7")


def test_include_and_world_children(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "arm.xml").write_text(
        '<mujoco><body name="a" pos="1 0 0"><joint name="ja" axis="0 0 1"/>'
        '<geom size="0.1"/><site name="tip" pos="0.5 0 0"/></body></mujoco>'
    )
    (tmp_path / "main.xml").write_text(
        '<mujoco model="m"><worldbody><site name="w" pos="0 0 1"/>'
        '<include file="sub/arm.xml"/>'
        '<body name="b" pos="0 2 0"><joint name="jb" type="slide"/><geom size="0.1"/></body>'
        "</worldbody></mujoco>"
    )
    r = load_robot(tmp_path / "main.xml", name="m2")
    assert r.name == "m2" and r.joint_names == ("ja", "jb")
    assert r.frame("w").parent == -1 and r.frame("w").placement[2][3] == 1.0
    assert r.joints[0].placement[0][3] == 1.0 and r.joints[1].placement[1][3] == 2.0
    assert r.frame("tip").parent == 0


def test_cache_and_reload_on_change(tmp_path):
    path = tmp_path / "t.xml"
    path.write_text(to_mjcf(random_tree(1, max_joints=3)))
    a = load_robot(path)
    assert load_robot(path) is a
    path.write_text(to_mjcf(random_tree(2, max_joints=5)))
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    b = load_robot(path)
    assert b is not a and b.name == "tree2"


BAD_URDF = """<robot name="r"><link name="a"/><link name="b"/>
<joint name="j" type="{kind}"><parent link="a"/><child link="b"/></joint></robot>"""

FLOATING_URDF = """<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
<joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint>
<joint name="k" type="floating"><parent link="b"/><child link="c"/></joint></robot>"""

BAD_MJCF = """<mujoco><worldbody><body name="a"><body name="b">
<joint name="j" type="{kind}"/><geom size="0.1"/></body></body></worldbody></mujoco>"""


@pytest.mark.parametrize(
    "name, text, message",
    [
        ("empty.xml", "", "is empty"),
        ("blank.urdf", "   \n", "is empty"),
        ("notxml.xml", "this is not <xml", "not valid XML"),
        ("binary.xml", b"\x00\xff\xfe\x00", "cannot read|not valid XML"),
        ("html.xml", "<html><body/></html>", "neither MJCF"),
        ("nojoint.xml", "<mujoco><worldbody><body name='a'/></worldbody></mujoco>", "no movable"),
        ("nojoint.urdf", "<robot name='r'><link name='a'/></robot>", "no movable"),
        ("noworld.xml", "<mujoco/>", "no <worldbody>"),
        ("ball.urdf", BAD_URDF.format(kind="ball"), "unsupported joint type 'ball' of joint 'j'"),
        ("float.urdf", FLOATING_URDF, "floating joint is supported only at the root"),
        ("kind.xml", BAD_MJCF.format(kind="screw"), "unknown joint type 'screw'"),
        ("free.xml", BAD_MJCF.format(kind="free"), "a free joint must be in a body of the "
         "<worldbody>"),
        ("badinc.xml", "<mujoco><include file='nope.xml'/></mujoco>", "included file 'nope.xml'"),
    ],
)
def test_bad_files_raise_robot_load_error(tmp_path, name, text, message):
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    with pytest.raises(RobotLoadError, match=message) as info:
        load_robot(path)
    assert "\n" not in str(info.value)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(RobotLoadError, match="does not exist"):
        load_robot(tmp_path / "nope.urdf")
    with pytest.raises(RobotLoadError, match="not a file"):
        load_robot(tmp_path)
