"""Symbolic forward kinematics and twist Jacobians against Pinocchio, MuJoCo and finite
differences, on the reference robot and on random kinematic trees."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import mujoco
import numpy as np
import pinocchio as pin
import pytest
from randomtrees import mujoco_qpos, pinocchio_q, random_tree, to_mjcf, to_urdf

from itasc_dsl.model.robot import load_robot
from itasc_dsl.symbolic.kinematics import (
    build_scene,
    pose_from_position_quaternion,
    pose_inverse,
    twist_jacobian,
)

ROOT = Path(__file__).resolve().parent.parent
LWR = ROOT / "specs" / "models" / "lwr_sdh.xml"
TOL = 1e-9


def _symbolic(robot, frames, expressed_in=None):
    """ca.Function q -> [T_w_f, J_f (world), ...] for the given frame names."""
    sk = build_scene([robot])
    outs = []
    for f in frames:
        T = sk.frame_pose(robot.name, f)
        outs += [T, twist_jacobian(T, sk.q)]
    return ca.Function("fk", [sk.q], outs)


def _eval(fun, q):
    res = fun(q)
    return [np.array(r) for r in (res if isinstance(res, list | tuple) else [res])]


def _mj_frame(mm, md, name):
    """(T (4,4), J (6, nv) world [v; w]) of a MuJoCo site or body."""
    jp, jr = np.zeros((3, mm.nv)), np.zeros((3, mm.nv))
    T = np.eye(4)
    sid = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, name)
    if sid >= 0:
        mujoco.mj_jacSite(mm, md, jp, jr, sid)
        T[:3, :3] = md.site_xmat[sid].reshape(3, 3)
        T[:3, 3] = md.site_xpos[sid]
    else:
        bid = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_BODY, name)
        assert bid >= 0, name
        mujoco.mj_jacBody(mm, md, jp, jr, bid)
        T[:3, :3] = md.xmat[bid].reshape(3, 3)
        T[:3, 3] = md.xpos[bid]
    return T, np.vstack([jp, jr])


def _mj_columns(mm, names):
    return [mm.jnt_dofadr[mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names]


def _pin_columns(pm, names):
    return [pm.idx_vs[pm.getJointId(n)] for n in names]


def _check_against_mujoco(robot, xml_path, frames, qs):
    mm = mujoco.MjModel.from_xml_path(str(xml_path))
    md = mujoco.MjData(mm)
    cols = _mj_columns(mm, robot.joint_names)
    fun = _symbolic(robot, frames)
    for q in qs:
        md.qpos[:] = mujoco_qpos(mm, robot.joint_names, q)
        mujoco.mj_kinematics(mm, md)
        mujoco.mj_comPos(mm, md)
        ours = _eval(fun, q)
        for k, f in enumerate(frames):
            T, J = _mj_frame(mm, md, f)
            np.testing.assert_allclose(ours[2 * k], T, atol=TOL, err_msg=f"pose of {f}")
            np.testing.assert_allclose(ours[2 * k + 1], J[:, cols], atol=TOL, err_msg=f"J of {f}")


def _check_against_pinocchio(robot, pm, frames, qs):
    pd = pm.createData()
    cols = _pin_columns(pm, robot.joint_names)
    fun = _symbolic(robot, frames)
    # the closed-form twist Jacobian (joint axes and origins) that indices use
    sk = build_scene([robot])
    closed_fun = ca.Function("jc", [sk.q], [
        sk.frame_twist_jacobian(robot.name, f, sk.frame_pose(robot.name, f)[:3, 3])
        for f in frames])
    for q in qs:
        pq = pinocchio_q(pm, robot.joint_names, q)
        pin.computeJointJacobians(pm, pd, pq)
        pin.updateFramePlacements(pm, pd)
        ours = _eval(fun, q)
        closed = _eval(closed_fun, q)
        for k, f in enumerate(frames):
            fid = pm.getFrameId(f)
            np.testing.assert_allclose(
                ours[2 * k], pd.oMf[fid].homogeneous, atol=TOL, err_msg=f"pose of {f}"
            )
            J = np.reshape(pin.getFrameJacobian(pm, pd, fid, pin.LOCAL_WORLD_ALIGNED), (6, -1))
            np.testing.assert_allclose(ours[2 * k + 1], J[:, cols], atol=TOL, err_msg=f"J of {f}")
            np.testing.assert_allclose(closed[k], J[:, cols], atol=TOL,
                                       err_msg=f"closed-form J of {f}")
            # expressed in the frame itself = Pinocchio's LOCAL Jacobian
            if k == len(frames) - 1:
                sk = build_scene([robot])
                T = sk.frame_pose(robot.name, f)
                JL = ca.Function("jl", [sk.q], [twist_jacobian(T, sk.q, T)])(q)
                Jp = np.reshape(pin.getFrameJacobian(pm, pd, fid, pin.LOCAL), (6, -1))
                np.testing.assert_allclose(np.array(JL), Jp[:, cols], atol=TOL)


def _random_q(robot, rng):
    q = []
    for j in robot.joints:
        lo = j.lower if np.isfinite(j.lower) else -np.pi
        hi = j.upper if np.isfinite(j.upper) else np.pi
        q.append(rng.uniform(lo, hi))
    return np.array(q)


def _tree_frames(tree):
    return [b.name for b in tree.bodies] + [f"s_{b.name}" for b in tree.bodies]


# --------------------------------------------------------------------------- random trees


# a few random trees in the fast lane, the rest in the slow one
@pytest.mark.parametrize("seed", [s if s < 3 else pytest.param(s, marks=pytest.mark.slow)
                                  for s in range(50)])
def test_random_mjcf_tree_vs_mujoco_and_pinocchio(seed, tmp_path):
    tree = random_tree(seed, joint_pos=True, roots=1 + seed % 3)
    path = tmp_path / "tree.xml"
    path.write_text(to_mjcf(tree, degrees=bool(seed % 2)))
    robot = load_robot(path)
    assert sorted(robot.joint_names) == sorted(tree.joint_names)
    rng = np.random.default_rng(1000 + seed)
    qs = [_random_q(robot, rng) for _ in range(2)]
    frames = _tree_frames(tree)
    _check_against_mujoco(robot, path, frames, qs)
    # Pinocchio reads a single-rooted copy: it drops the pose of the root body and every
    # world child but the first (robot.py works around both; the oracle must not need to).
    text = to_mjcf(tree, degrees=bool(seed % 2))
    wrapped = text.replace("<worldbody>", '<worldbody>\n<body name="oracle_root">').replace(
        "</worldbody>", "</body>\n</worldbody>"
    )
    wpath = tmp_path / "wrapped.xml"
    wpath.write_text(wrapped)
    # Pinocchio 4.1 also misplaces sites of welded bodies below a joint with a `pos` anchor
    # (robot.py works around it; MuJoCo above checks those sites).
    pin_frames = [b.name for b in tree.bodies] + [
        f"s_{b.name}" for b in tree.bodies if b.joint != "fixed"
    ]
    _check_against_pinocchio(robot, pin.buildModelFromMJCF(str(wpath)), pin_frames, qs)


@pytest.mark.parametrize("seed", [s if s < 103 else pytest.param(s, marks=pytest.mark.slow)
                                  for s in range(100, 150)])
def test_random_urdf_tree_vs_pinocchio_and_mujoco(seed, tmp_path):
    tree = random_tree(seed, joint_pos=False)
    upath = tmp_path / "tree.urdf"
    upath.write_text(to_urdf(tree))
    robot = load_robot(upath)
    assert sorted(robot.joint_names) == sorted(tree.joint_names)
    rng = np.random.default_rng(seed)
    qs = [_random_q(robot, rng) for _ in range(2)]
    frames = _tree_frames(tree)
    _check_against_pinocchio(robot, pin.buildModelFromUrdf(str(upath)), frames, qs)
    mpath = tmp_path / "tree.xml"
    mpath.write_text(to_mjcf(tree))
    _check_against_mujoco(robot, mpath, frames, qs)


# --------------------------------------------------------------------------- reference robot


@pytest.fixture(scope="module")
def lwr():
    if not LWR.is_file():
        pytest.skip(f"{LWR} not written yet")
    return load_robot(LWR)


def test_lwr_vs_mujoco_and_pinocchio(lwr):
    frames = list(lwr.site_names) + list(lwr.link_names)
    rng = np.random.default_rng(7)
    qs = [np.zeros(lwr.nq)] + [_random_q(lwr, rng) for _ in range(3)]
    _check_against_mujoco(lwr, LWR, frames, qs)
    _check_against_pinocchio(lwr, pin.buildModelFromMJCF(str(LWR)), frames, qs)


def test_lwr_fk_operation_count(lwr):
    # Budget, not an oracle: the peers' floor is ~450 operations for 7-dof FK + position J.
    sk = build_scene([lwr])
    p = sk.frame_pose(lwr.name, "pinch")[:3, 3]
    f = ca.Function("fk", [sk.q], [p, ca.jacobian(p, sk.q)])
    assert f.n_instructions() < 600


# --------------------------------------------------------------------------- finite differences


def _fd_twist(fun, q, h=1e-6):
    """(6, n) central finite-difference twist Jacobian (world) of the pose q -> T."""
    n = len(q)
    J = np.zeros((6, n))
    for k in range(n):
        dq = np.zeros(n)
        dq[k] = h
        Tp, Tm = np.array(fun(q + dq)), np.array(fun(q - dq))
        T0 = np.array(fun(q))
        J[:3, k] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T
        J[3:, k] = 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])
    return J


@pytest.mark.parametrize("seed", range(5))
def test_twist_jacobian_vs_finite_differences(seed, tmp_path):
    tree = random_tree(300 + seed, max_joints=12)
    path = tmp_path / "t.xml"
    path.write_text(to_mjcf(tree))
    robot = load_robot(path)
    sk = build_scene([robot])
    rng = np.random.default_rng(seed)
    q = _random_q(robot, rng)
    for f in _tree_frames(tree)[-3:]:
        T = sk.frame_pose(robot.name, f)
        # expressed in a moving frame (another body) and in the world
        Te = sk.frame_pose(robot.name, tree.bodies[0].name)
        fT = ca.Function("T", [sk.q], [T])
        fTe = ca.Function("Te", [sk.q], [Te])
        J = np.array(ca.Function("J", [sk.q], [twist_jacobian(T, sk.q)])(q))
        Je = np.array(ca.Function("Je", [sk.q], [twist_jacobian(T, sk.q, Te)])(q))
        Jfd = _fd_twist(fT, q)
        np.testing.assert_allclose(J, Jfd, atol=1e-8)
        Re = np.array(fTe(q))[:3, :3]
        np.testing.assert_allclose(Je[:3], Re.T @ Jfd[:3], atol=1e-8)
        np.testing.assert_allclose(Je[3:], Re.T @ Jfd[3:], atol=1e-8)


# --------------------------------------------------------------------------- pose helpers


def _quat_to_R(w, x, y, z):
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_pose_from_position_quaternion_vs_pinocchio_and_numpy():
    rng = np.random.default_rng(3)
    pq = ca.SX.sym("pq", 7)
    T = pose_from_position_quaternion(pq[:3], pq[3:])
    f = ca.Function("T", [pq], [T, ca.jacobian(ca.vec(T), pq)])
    for _ in range(20):
        p = rng.normal(size=3)
        quat = rng.normal(size=4) * rng.uniform(0.01, 10)
        Tn, _ = f(np.concatenate([p, quat]))
        u = quat / np.linalg.norm(quat)
        M = pin.XYZQUATToSE3(np.concatenate([p, u[1:], u[:1]])).homogeneous  # x y z qx qy qz qw
        np.testing.assert_allclose(np.array(Tn), M, atol=1e-12)
        np.testing.assert_allclose(np.array(Tn)[:3, :3], _quat_to_R(*quat), atol=1e-12)
    # zero / tiny quaternion: identity, finite derivative
    for scale in (0.0, 1e-300, 1e-9):
        Tn, dT = f(np.concatenate([[1, 2, 3], scale * np.array([0.3, -0.5, 0.1, 0.8])]))
        assert np.all(np.isfinite(np.array(Tn))) and np.all(np.isfinite(np.array(dT)))
        np.testing.assert_allclose(np.array(Tn)[:3, :3], np.eye(3), atol=1e-5)


def test_pose_inverse():
    rng = np.random.default_rng(4)
    for _ in range(5):
        quat = rng.normal(size=4)
        M = np.eye(4)
        M[:3, :3] = _quat_to_R(*quat)
        M[:3, 3] = rng.normal(size=3)
        inv = np.array(ca.evalf(pose_inverse(ca.SX(M))))
        np.testing.assert_allclose(inv, np.linalg.inv(M), atol=1e-12)


def test_scene_stacks_robots_and_names(tmp_path):
    a, b = tmp_path / "a.xml", tmp_path / "b.xml"
    a.write_text(to_mjcf(random_tree(1, max_joints=4)))
    b.write_text(to_mjcf(random_tree(2, max_joints=5)))
    ra, rb = load_robot(a, name="ra"), load_robot(b, name="rb")
    sk = build_scene([ra, rb])
    assert sk.q.shape == (ra.nq + rb.nq, 1)
    assert sk.offsets == (0, ra.nq)
    assert sk.joint_index("rb", rb.joint_names[0]) == ra.nq
    # robot b's frames depend on b's joints only
    T = sk.frame_pose("rb", rb.frames[-1].name)
    deps = ca.jacobian(ca.vec(T), sk.q)
    assert deps[:, : ra.nq].nnz() == 0
    with pytest.raises(KeyError, match="available"):
        sk.frame_pose("rb", "nope")
    with pytest.raises(KeyError, match="available: ra, rb"):
        sk.joint_index("rc", "x")
