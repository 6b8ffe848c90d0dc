"""The MJCF reader against MuJoCo's own compiled model, on generated documents that use
every attribute it reads (tests/mjcfgen.py): limits (range, limited, autolimits, ref,
degrees), and the pose of every body and site at random configurations (pos and the
five orientations, eulerseq, frames, default classes, several joints per body, ball and
free joints, equality couplings)."""

from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np
import pytest
from mjcfgen import random_mjcf

from itasc_dsl.model.robot import RobotLoadError, load_robot
from itasc_dsl.symbolic.kinematics import build_scene


def _mj_qpos(mm, robot, q: np.ndarray) -> np.ndarray:
    """MuJoCo qpos for our q: coordinates by joint name; followers from their leader with
    MuJoCo's equality semantics q1 - ref1 = c0 + c1 (q2 - ref2)."""
    qpos = np.array(mm.qpos0)
    i = 0
    for jt in robot.joints:
        adr = mm.jnt_qposadr[mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, jt.name)]
        if jt.nq:
            qpos[adr:adr + jt.nq] = q[i:i + jt.nq]
            i += jt.nq
    for e in range(mm.neq):
        j1, j2 = mm.eq_obj1id[e], mm.eq_obj2id[e]
        c = mm.eq_data[e]
        a1, a2 = mm.jnt_qposadr[j1], mm.jnt_qposadr[j2]
        qpos[a1] = mm.qpos0[a1] + c[0] + c[1] * (qpos[a2] - mm.qpos0[a2])
    return qpos


def _random_q(robot, rng) -> np.ndarray:
    out = []
    for c in robot.coordinates:
        if c.quantity == "quaternion":
            out.append(None)
        else:
            lo = c.lower if np.isfinite(c.lower) else -2.0
            hi = c.upper if np.isfinite(c.upper) else 2.0
            out.append(rng.uniform(lo, hi))
    q = np.array([0.0 if v is None else v for v in out])
    k = 0
    while k < len(out):  # quaternions in blocks of four
        if out[k] is None:
            u = rng.normal(size=4)
            q[k:k + 4] = u / np.linalg.norm(u)
            k += 4
        else:
            k += 1
    return q


def _check_document(text: str, tmp_path, seed: int) -> None:
    path = tmp_path / "m.xml"
    path.write_text(text)
    mm = mujoco.MjModel.from_xml_path(str(path))
    md = mujoco.MjData(mm)
    robot = load_robot(path)
    # limits
    for jt in robot.joints:
        jid = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, jt.name)
        mj_kind = {0: "free", 1: "ball", 2: "prismatic", 3: "revolute"}[int(mm.jnt_type[jid])]
        assert jt.kind == mj_kind or (jt.kind, mj_kind) == ("continuous", "revolute")
        if jt.scalar:
            if mm.jnt_limited[jid]:
                assert (jt.lower, jt.upper) == pytest.approx(tuple(mm.jnt_range[jid]),
                                                             abs=1e-9)
            else:
                assert (jt.lower, jt.upper) == (-np.inf, np.inf)
    # poses of every body and site
    sk = build_scene([robot])
    frames = list(robot.frames)
    fk = ca.Function("fk", [sk.q], [sk.frame_pose(robot.name, f.name, f.kind) for f in frames])
    rng = np.random.default_rng(seed)
    for _ in range(3):
        q = _random_q(robot, rng)
        md.qpos[:] = _mj_qpos(mm, robot, q)
        mujoco.mj_kinematics(mm, md)
        poses = fk(q)
        poses = [poses] if len(frames) == 1 else poses
        for f, T in zip(frames, poses, strict=True):
            T = np.array(T)
            if f.kind == "link":
                i = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_BODY, f.name)
                p, R = md.xpos[i], md.xmat[i].reshape(3, 3)
            else:
                i = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, f.name)
                p, R = md.site_xpos[i], md.site_xmat[i].reshape(3, 3)
            # the documents round their numbers to 1e-6; MuJoCo works in double
            np.testing.assert_allclose(T[:3, 3], p, atol=1e-9, err_msg=f.name)
            np.testing.assert_allclose(T[:3, :3], R, atol=1e-9, err_msg=f.name)


@pytest.mark.parametrize("seed", range(6))
def test_random_mjcf_matches_mujoco(seed, tmp_path):
    _check_document(random_mjcf(seed, couple=seed % 2 == 1), tmp_path, seed)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6, 40))
def test_random_mjcf_matches_mujoco_more(seed, tmp_path):
    _check_document(random_mjcf(seed, free=seed % 3 == 0, couple=seed % 2 == 1), tmp_path,
                    seed)


@pytest.mark.parametrize("seed", range(40, 43))
def test_random_mjcf_free_roots_match_mujoco(seed, tmp_path):
    _check_document(random_mjcf(seed, free=True), tmp_path, seed)


def _one_joint(tmp_path, joint: str, compiler: str = "", default: str = "") -> str:
    path = tmp_path / "j.xml"
    path.write_text(f'<mujoco><compiler angle="radian" {compiler}/><default>{default}'
                    f'</default><worldbody><body name="a">{joint}<geom size="0.1"/></body>'
                    "</worldbody></mujoco>")
    return str(path)


@pytest.mark.parametrize("joint, compiler, message", [
    ('<joint name="j" range="1 -1"/>', "", r"range \[1, -1\] is inverted"),
    ('<joint name="j" limited="true"/>', "", r"range \[0, 0\] is empty"),
    ('<joint name="j" axis="0 0 0"/>', "", "axis .* is zero"),
    ('<joint name="j" class="nope"/>', "", "unknown default class 'nope'"),
    ('<joint range="-1 1"/>', "", "has no name"),
    ('<joint name="j" range="-1 1"/>', 'autolimits="false"', "autolimits='false'"),
])
def test_mjcf_mistakes_are_named(tmp_path, joint, compiler, message):
    with pytest.raises(RobotLoadError, match=message) as info:
        load_robot(_one_joint(tmp_path, joint, compiler))
    assert "\n" not in str(info.value)


def test_limited_false_with_a_range_is_unlimited_as_in_mujoco(tmp_path):
    path = _one_joint(tmp_path, '<joint name="j" limited="false" range="-1 1"/>')
    r = load_robot(path)
    mm = mujoco.MjModel.from_xml_path(path)
    assert not mm.jnt_limited[0]
    assert r.joints[0].kind == "continuous" and r.joints[0].lower == -np.inf


def test_class_main_is_the_top_default(tmp_path):
    path = _one_joint(tmp_path, '<joint name="j" class="main"/>', default='<joint range="-2 2"/>')
    assert (load_robot(path).joints[0].lower, load_robot(path).joints[0].upper) == (-2, 2)


def test_ref_keeps_mujocos_range_and_moves_the_body_by_q_minus_ref(tmp_path):
    path = _one_joint(tmp_path, '<joint name="j" axis="0 0 1" ref="0.5" range="-1 1"/>'
                      '</body><body name="c" pos="1 0 0"><geom size=".1"/>')
    r = load_robot(path)
    assert (r.joints[0].lower, r.joints[0].upper) == (-1.0, 1.0)  # MuJoCo's jnt_range
    sk = build_scene([r])
    T = np.array(ca.Function("f", [sk.q], [sk.frame_pose(r.name, "a")])(0.5))
    np.testing.assert_allclose(T, np.eye(4), atol=1e-12)  # at q = ref: the file's pose
