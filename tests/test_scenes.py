"""Generated MuJoCo scenes (sim/scene.py) and the MuJoCo loop with them: URDF robots
with converted COLLADA meshes and package:// paths, mimic joints as MuJoCo equalities,
mobile and floating bases, a user scene that holds only the world; the committed mobile
manipulator reaching beyond its arm's reach with physics on, checked by MuJoCo's own
forward kinematics; the Panda and UR5 of example-robot-data (the `robots` extra) too."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from itasc_dsl.errors import SceneError
from itasc_dsl.pipeline import Pipeline
from itasc_dsl.sim.loop import run_spec
from itasc_dsl.sim.scene import generate_scene

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "specs"
ROVER = EXAMPLES / "models" / "rover_arm.urdf"
HAS_ROBOTS = importlib.util.find_spec("example_robot_data") is not None or any(
    (Path(p) / "cmeel.prefix" / "share" / "example-robot-data").is_dir()
    for p in __import__("sys").path)

# a COLLADA triangle pair (a 0.1 m square in the xy plane), in centimetres
DAE = """<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
<asset><unit name="centimeter" meter="0.01"/><up_axis>Z_UP</up_axis></asset>
<library_geometries><geometry id="g"><mesh>
<source id="p"><float_array id="pa" count="12">0 0 0 10 0 0 10 10 0 0 10 0</float_array>
<technique_common><accessor source="#pa" count="4" stride="3"><param name="X" type="float"/>
<param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common>
</source><vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
<triangles count="2"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2 0 2 3</p>
</triangles></mesh></geometry></library_geometries>
<library_visual_scenes><visual_scene id="s"><node><instance_geometry url="#g"/></node>
</visual_scene></library_visual_scenes><scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


def _program(path: Path):
    return Pipeline({}).check_file(path).program


def _package(tmp_path: Path) -> Path:
    """A ROS-style package `toy` (urdf/ and meshes/, a COLLADA mesh) and a spec on it."""
    pkg = tmp_path / "share" / "toy"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    (pkg / "meshes" / "plate.dae").write_text(DAE)
    text = ROVER.read_text().replace(
        '<visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.04" length="0.1"/>'
        '</geometry></visual>',
        '<visual><geometry><mesh filename="package://toy/meshes/plate.dae"/></geometry>'
        '</visual>')
    assert "package://toy" in text
    (pkg / "urdf" / "toy.urdf").write_text(text)
    spec = tmp_path / "toy.itasc"
    spec.write_text('task toy\nrobot toy from "share/toy/urdf/toy.urdf" prefix "t_"\n'
                    'object o at [0.5, 0, 0.5] m\n')
    return spec


def test_urdf_package_meshes_converted_and_deterministic(tmp_path):
    spec = _package(tmp_path)
    prog = _program(spec)
    a = generate_scene(prog, tmp_path / "a")
    b = generate_scene(prog, tmp_path / "b")
    assert a.read_bytes() == b.read_bytes()
    stls = sorted((tmp_path / "a" / "meshes").glob("plate-*.stl"))
    assert len(stls) == 1 and stls[0].read_bytes() == next(
        (tmp_path / "b" / "meshes").glob("plate-*.stl")).read_bytes()
    m = mujoco.MjModel.from_xml_path(str(a))
    mesh = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_MESH, "t_" + stls[0].stem)
    assert mesh >= 0
    # the centimetre unit of the COLLADA file is applied: a 0.1 m square (MuJoCo moves
    # a mesh into its principal axes: its extents in some order)
    adr, n = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
    verts = m.mesh_vert[adr:adr + n]
    np.testing.assert_allclose(sorted(np.ptp(verts, axis=0)), [0.0, 0.1, 0.1], atol=1e-6)
    # prefixed names, a servo per coordinate, the mimic finger as an equality
    assert {m.actuator(i).name for i in range(m.nu)} == {
        "t_arm_yaw", "t_shoulder", "t_elbow", "t_wrist", "t_finger"}
    assert m.neq == 1 and m.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "o") >= 0


def test_missing_package_is_named(tmp_path):
    spec = _package(tmp_path)
    urdf = tmp_path / "share" / "toy" / "urdf" / "toy.urdf"
    urdf.write_text(urdf.read_text().replace("package://toy/", "package://nope/"))
    with pytest.raises(SceneError, match="no package `nope`"):
        generate_scene(_program(spec), tmp_path / "s")


def test_generated_scene_matches_the_kinematics(tmp_path):
    """Every link of the generated scene, at a random configuration, where the
    controller's kinematics puts it (MuJoCo's forward kinematics as the oracle), for a
    diff-drive, a free and a planar base."""
    import casadi as ca

    from itasc_dsl.symbolic.kinematics import build_scene
    from itasc_dsl.symbolic.lower import lower  # noqa: F401 - CasADi is the tests' too

    shutil.copy(ROVER, tmp_path / ROVER.name)
    spec = tmp_path / "s.itasc"
    spec.write_text('task s\nrobot car from "rover_arm.urdf" {\n  base diff_drive at '
                    '[0.2, 0.1, 0.05] m rpy [0, 0, 20] deg\n}\nrobot fly from '
                    '"rover_arm.urdf" prefix "f_" {\n  base free at [0, 1, 1] m\n}\n'
                    'robot pl from "rover_arm.urdf" prefix "p_" {\n  base planar at '
                    '[1, -1, 0.1] m rpy [0, 0, -40] deg\n}\n')
    prog = _program(spec)
    m = mujoco.MjModel.from_xml_path(str(generate_scene(prog, tmp_path / "scene")))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    q = np.array([j.initial for j in prog.joints]) + rng.uniform(-0.3, 0.3, prog.nq)
    fq = [j.name for j in prog.joints].index("fly_qw")
    q[fq:fq + 4] /= np.linalg.norm(q[fq:fq + 4])
    for i, j in enumerate(prog.joints):
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j.name)
        if jid >= 0:
            d.qpos[m.jnt_qposadr[jid]] = q[i]
    fid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "fly")
    d.qpos[m.jnt_qposadr[fid]:m.jnt_qposadr[fid] + 7] = q[fq - 3:fq + 4]
    finger = [j.name for j in prog.joints].index("finger")
    names = [j.name for j in prog.joints]
    for name, lead in (("finger_mirror", finger), ("f_finger_mirror", names.index("f_finger")),
                       ("p_finger_mirror", names.index("p_finger"))):
        d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = q[lead]
    mujoco.mj_kinematics(m, d)
    robots = []
    for r, model in zip(prog.robots, prog.models, strict=True):
        base = np.eye(4)
        base[:3, 3] = r.base_position
        import dataclasses

        robots.append(dataclasses.replace(model, base=tuple(map(tuple, base))))
    sk = build_scene(robots)
    for model in prog.models:
        for f in model.frames:
            T = np.array(ca.Function("f", [sk.q], [sk.frame_pose(model.name, f.name)])(q))
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f.name)
            np.testing.assert_allclose(T[:3, 3], d.xpos[b], atol=1e-9, err_msg=f.name)
            np.testing.assert_allclose(T[:3, :3], d.xmat[b].reshape(3, 3), atol=1e-9)


def test_a_world_scene_gets_the_robots(tmp_path):
    shutil.copy(ROVER, tmp_path / ROVER.name)
    (tmp_path / "world.xml").write_text(
        '<mujoco><worldbody><geom name="ground" type="plane" size="3 3 .1"/>'
        '<body name="table" pos="1 0 0.3"><geom type="box" size=".3 .3 .02"/></body>'
        '</worldbody></mujoco>')
    spec = tmp_path / "s.itasc"
    spec.write_text('task s\nrobot r from "rover_arm.urdf"\nscene "world.xml"\n')
    prog = _program(spec)
    path = generate_scene(prog, tmp_path / "scene", world=tmp_path / "world.xml")
    m = mujoco.MjModel.from_xml_path(str(path))
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "table") >= 0
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "shoulder") >= 0


@pytest.mark.slow
def test_mobile_manipulator_reaches_beyond_its_arm_with_physics_on(tmp_path):
    """examples/specs/mobile_reach.itasc in MuJoCo (generated scene, physics on): the tool
    body ends within 5 mm of the target 2.2 m away (the arm reaches 0.85 m), by MuJoCo's
    forward kinematics of the final state; the base moved along its heading only."""
    res = run_spec(EXAMPLES / "mobile_reach.itasc", tmp_path, duration=15.0,
                   progress=False, figures=False)
    state = json.loads(res.state_path.read_text())
    assert state["status"] == "complete"
    m = mujoco.MjModel.from_xml_path(state["scene"])
    d = mujoco.MjData(m)
    d.qpos[:] = state["final_qpos"]
    mujoco.mj_kinematics(m, d)
    tool = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tool")]
    assert np.linalg.norm(tool - [1.6, 1.5, 0.55]) < 5e-3
    assert np.hypot(state["final_q"]["rover_x"], state["final_q"]["rover_y"]) > 0.8
    from itasc_dsl.sim.trace import load_trace

    tr = load_trace(res.trace_path)
    assert "qdot.rover_v" in tr.data and "qdot.rover_x" not in tr.data
    x, y, yaw = tr["q.rover_x"], tr["q.rover_y"], tr["q.rover_yaw"]
    lateral = -np.sin(yaw[:-1]) * np.diff(x) + np.cos(yaw[:-1]) * np.diff(y)
    forward = np.cos(yaw[:-1]) * np.diff(x) + np.sin(yaw[:-1]) * np.diff(y)
    assert np.abs(lateral).sum() < 0.02 * np.abs(forward).sum()


def _reach(spec: Path, tmp_path: Path, body: str, target, duration: float = 8.0) -> float:
    res = run_spec(spec, tmp_path, duration=duration, progress=False, figures=False)
    state = json.loads(res.state_path.read_text())
    # a joint held at a limit (a gripper at 0) may sag below it by rounding in physics
    assert state["status"] == "complete" and state["joint_limit_max_excess_rad"] < 1e-5
    m = mujoco.MjModel.from_xml_path(state["scene"])
    d = mujoco.MjData(m)
    d.qpos[:] = state["final_qpos"]
    mujoco.mj_kinematics(m, d)
    return float(np.linalg.norm(d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)]
                                - np.asarray(target)))


@pytest.mark.slow
def test_floating_base_example_in_mujoco(tmp_path):
    """examples/specs/floating_reach.itasc with physics on: the free base carried by its
    mocap weld, the tool within 5 mm of the goal (MuJoCo's forward kinematics)."""
    assert _reach(EXAMPLES / "floating_reach.itasc", tmp_path, "tool", [1.2, 0.4, 1.6],
                  duration=8.0) < 5e-3


@pytest.mark.slow
@pytest.mark.skipif(not HAS_ROBOTS, reason="example-robot-data (the `robots` extra) absent")
def test_panda_of_example_robot_data_reaches_its_target(tmp_path):
    assert _reach(EXAMPLES / "panda_reach.itasc", tmp_path, "panda_hand_tcp",
                  [0.45, 0.25, 0.30]) < 5e-3


@pytest.mark.slow
@pytest.mark.skipif(not HAS_ROBOTS, reason="example-robot-data (the `robots` extra) absent")
def test_ur5_of_example_robot_data_reaches_its_target(tmp_path):
    assert _reach(EXAMPLES / "ur5_reach.itasc", tmp_path, "tool0", [0.40, -0.30, 0.35]) < 5e-3
