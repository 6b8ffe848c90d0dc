"""Floating bases, mimic joints and planar joints from URDF: poses and twist Jacobians
against Pinocchio (its free-flyer and mimic joints), the closed-form Jacobian against
automatic differentiation through the tangent map, and both against central finite
differences on the configuration manifold (quaternions moved by the exponential map)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from randomtrees import random_tree, to_urdf

from itasc_dsl.model.robot import RobotLoadError, load_robot, with_base
from itasc_dsl.symbolic.kinematics import build_scene, twist_jacobian


def _urdf(seed: int, floating: bool, mimic: bool) -> str:
    """A random URDF tree; `floating`: on a floating joint `base` from a `world` link;
    `mimic`: every other 1-dof joint with an ancestor of its type follows that ancestor
    (Pinocchio needs the leader before the follower)."""
    tree = random_tree(seed, max_joints=8, joint_pos=False)
    text = to_urdf(tree)
    rng = np.random.default_rng(seed)
    if mimic:
        def urdf_type(b):
            return "prismatic" if b.joint == "slide" else (
                "revolute" if b.limited else "continuous")

        follows = {}
        for k, b in enumerate(tree.bodies):
            a = b.parent
            while a >= 0 and (tree.bodies[a].joint == "fixed"
                              or urdf_type(tree.bodies[a]) != urdf_type(b)
                              or f"j_{tree.bodies[a].name}" in follows):
                a = tree.bodies[a].parent
            if b.joint != "fixed" and a >= 0 and k % 2 == 1:
                follows[f"j_{b.name}"] = f"j_{tree.bodies[a].name}"
        lines = []
        for line in text.splitlines():
            lines.append(line)
            name = line.split('name="')[1].split('"')[0] if "<joint name=" in line else ""
            if name in follows:
                m, o = rng.uniform(-1.5, 1.5), rng.uniform(-0.2, 0.2)
                lines.append(f'    <mimic joint="{follows[name]}" multiplier="{m!r}" '
                             f'offset="{o!r}"/>')
        text = "\n".join(lines) + "\n"
    if floating:
        text = text.replace('<link name="world_root"/>',
                            '<link name="world"/><link name="world_root"/>\n'
                            '  <joint name="base" type="floating"><parent link="world"/>'
                            '<child link="world_root"/></joint>', 1)
    return text


def _unit(v):
    return v / np.linalg.norm(v)


def _pin_q(pm, robot, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration for our q (its quaternions are x y z w; its unbounded
    revolute joints cos, sin)."""
    out = pin.neutral(pm)
    i = 0
    for c in robot.joints:
        if not c.nq:
            continue
        jid = pm.getJointId(c.name)
        iq, nq = pm.idx_qs[jid], pm.nqs[jid]
        if c.kind == "free":
            x, y, z, w, a, b, d = q[i:i + 7]
            out[iq:iq + 7] = [x, y, z, a, b, d, w]
        elif nq == 2:
            out[iq:iq + 2] = [np.cos(q[i]), np.sin(q[i])]
        else:
            out[iq] = q[i]
        i += c.nq
    return out


def _random_q(robot, rng):
    q = []
    for c in robot.joints:
        if c.kind == "free":
            q += list(rng.uniform(-1, 1, 3)) + list(_unit(rng.normal(size=4)))
        elif c.nq:
            lo = c.lower if np.isfinite(c.lower) else -2.0
            hi = c.upper if np.isfinite(c.upper) else 2.0
            q.append(rng.uniform(lo, hi))
    return np.array(q)


def _functions(robot):
    sk = build_scene([robot])
    G = sk.tangent_map()
    out = []
    for f in robot.frames:
        T = sk.frame_pose(robot.name, f.name)
        J = sk.frame_twist_jacobian(robot.name, f.name, T[:3, 3])
        J_ad = ca.mtimes(twist_jacobian(T, sk.q), G)
        out.append(ca.Function(f"f_{f.name}", [sk.q], [T, J, J_ad]))
    return sk, out


def _exp_q(robot, q, v_dir, h):
    """q moved by h along the velocity direction v_dir (nv,): 1-dof coordinates
    linearly, a free joint's position linearly (its linear velocity is in the parent's
    frame) and its quaternion by the exponential map of a local angular velocity."""
    out = q.copy()
    i = k = 0
    for c in robot.joints:
        if not c.nq:
            continue
        if c.kind == "free":
            out[i:i + 3] += h * v_dir[k:k + 3]
            w = h * v_dir[k + 3:k + 6]
            th = np.linalg.norm(w)
            dq = np.r_[np.cos(th / 2), np.sinc(th / 2 / np.pi) / 2 * w]
            a = q[i + 3:i + 7]
            out[i + 3:i + 7] = [a[0] * dq[0] - a[1:] @ dq[1:],
                                *(a[0] * dq[1:] + dq[0] * a[1:] + np.cross(a[1:], dq[1:]))]
        else:
            out[i] += h * v_dir[k]
        i += c.nq
        k += c.nv
    return out


def _log_rotation(R):
    c = np.clip((np.trace(R) - 1) / 2, -1, 1)
    th = np.arccos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return w / 2 if th < 1e-9 else w * th / (2 * np.sin(th))


@pytest.mark.parametrize("seed", [0, 1, 2] + [pytest.param(s, marks=pytest.mark.slow)
                                          for s in range(3, 8)])
def test_floating_and_mimic_urdf_against_pinocchio(seed, tmp_path):
    path = tmp_path / "r.urdf"
    path.write_text(_urdf(seed, floating=True, mimic=seed % 2 == 0))
    robot = load_robot(path)
    assert robot.joints[0].kind == "free" and robot.nq == robot.nv + 1
    pm = pin.buildModelFromUrdf(str(path), mimic=True)
    pd = pm.createData()
    assert pm.nv == robot.nv  # (Pinocchio gives unbounded joints two coordinates)
    _, fns = _functions(robot)
    rng = np.random.default_rng(seed)
    # our velocity index of each Pinocchio velocity
    vmap = np.zeros(pm.nv, dtype=int)
    k = 0
    for c in robot.joints:
        if c.nv:
            vmap[pm.idx_vs[pm.getJointId(c.name)]:][:c.nv] = np.arange(k, k + c.nv)
            k += c.nv
    for _ in range(3):
        q = _random_q(robot, rng)
        qp = _pin_q(pm, robot, q)
        pin.computeJointJacobians(pm, pd, qp)
        pin.updateFramePlacements(pm, pd)
        R_base = pd.oMi[pm.getJointId("base")].rotation
        for f, fn in zip(robot.frames, fns, strict=True):
            T, J, J_ad = (np.array(x) for x in fn(q))
            fid = pm.getFrameId(f.name, pin.FrameType.BODY)
            np.testing.assert_allclose(T, pd.oMf[fid].homogeneous, atol=1e-10)
            Jp = pin.getFrameJacobian(pm, pd, fid, pin.LOCAL_WORLD_ALIGNED)
            Jp_ours = np.zeros_like(Jp)
            Jp_ours[:, vmap] = Jp
            # Pinocchio's free-flyer linear velocity is in the base frame, ours in the world
            Jp_ours[:, 0:3] = Jp_ours[:, 0:3] @ R_base.T
            np.testing.assert_allclose(J, Jp_ours, atol=1e-10, err_msg=f.name)
            np.testing.assert_allclose(J_ad, J, atol=1e-10, err_msg=f.name)


@pytest.mark.parametrize("seed", [0] + [pytest.param(s, marks=pytest.mark.slow)
                                      for s in (1, 2)])
def test_floating_jacobian_against_finite_differences_on_the_manifold(seed, tmp_path):
    path = tmp_path / "r.urdf"
    path.write_text(_urdf(seed + 20, floating=True, mimic=True))
    robot = load_robot(path)
    _, fns = _functions(robot)
    rng = np.random.default_rng(seed)
    q = _random_q(robot, rng)
    h = 1e-6
    for fn in fns[-3:]:
        _, J, _ = (np.array(x) for x in fn(q))
        for k in range(robot.nv):
            e = np.zeros(robot.nv)
            e[k] = 1.0
            Tp = np.array(fn(_exp_q(robot, q, e, h))[0])
            Tm = np.array(fn(_exp_q(robot, q, e, -h))[0])
            np.testing.assert_allclose((Tp[:3, 3] - Tm[:3, 3]) / (2 * h), J[:3, k], atol=1e-6)
            w = _log_rotation(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
            np.testing.assert_allclose(w, J[3:, k], atol=1e-6)


def test_planar_and_unicycle_bases(tmp_path):
    """A planar base moves its robot in the plane; a unicycle's columns are its forward
    axis and yaw; both against finite differences of the pose."""
    path = tmp_path / "r.urdf"
    path.write_text(to_urdf(random_tree(3, max_joints=4, joint_pos=False)))
    arm = load_robot(path)
    for kind in ("planar", "unicycle"):
        robot = with_base(arm, kind, "base")
        sk = build_scene([robot])
        G = sk.tangent_map()
        f = robot.frames[-1].name
        T = sk.frame_pose(robot.name, f)
        J = sk.frame_twist_jacobian(robot.name, f, T[:3, 3])
        fn = ca.Function("f", [sk.q], [T, J, ca.mtimes(twist_jacobian(T, sk.q), G), G])
        q = np.random.default_rng(1).uniform(-1, 1, robot.nq)
        T0, J0, Jad, G0 = (np.array(x) for x in fn(q))
        np.testing.assert_allclose(J0, Jad, atol=1e-12)
        yaw = q[2]
        if kind == "unicycle":
            np.testing.assert_allclose(G0[:3, :2], [[np.cos(yaw), 0], [np.sin(yaw), 0],
                                                    [0, 1]], atol=1e-15)
        # moving x by 1 moves the frame by 1 along the world x
        q2 = q.copy()
        q2[0] += 1.0
        np.testing.assert_allclose(np.array(fn(q2)[0])[:3, 3] - T0[:3, 3], [1, 0, 0],
                                   atol=1e-12)


def test_planar_urdf_joint_against_pinocchio(tmp_path):
    path = tmp_path / "p.urdf"
    path.write_text('<robot name="p"><link name="a"/><link name="b"/><link name="c"/>'
                    '<joint name="pl" type="planar"><parent link="a"/><child link="b"/>'
                    '<origin xyz="0.1 0.2 0.3" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/></joint>'
                    '<joint name="h" type="revolute"><parent link="b"/><child link="c"/>'
                    '<origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>'
                    '<limit lower="-1" upper="1" velocity="1" effort="1"/></joint></robot>')
    robot = load_robot(path)
    pm = pin.buildModelFromUrdf(str(path))
    pd = pm.createData()
    sk = build_scene([robot])
    fn = ca.Function("f", [sk.q], [sk.frame_pose("p", "c")])
    q = np.array([0.3, -0.2, 0.7, 0.4])
    qp = np.array([0.3, -0.2, np.cos(0.7), np.sin(0.7), 0.4])
    pin.framesForwardKinematics(pm, pd, qp)
    np.testing.assert_allclose(np.array(fn(q)), pd.oMf[pm.getFrameId("c")].homogeneous,
                               atol=1e-12)


def test_mimic_of_a_missing_joint_is_named(tmp_path):
    path = tmp_path / "m.urdf"
    path.write_text('<robot name="m"><link name="a"/><link name="b"/>'
                    '<joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
                    '<mimic joint="nope"/></joint></robot>')
    with pytest.raises(RobotLoadError, match="follows joint 'nope', which does not exist"):
        load_robot(path)


@pytest.mark.parametrize("seed", range(6))
def test_urdf_joints_in_mujocos_order(seed, tmp_path):
    """Depth first, children in the file's order: the order MuJoCo's URDF importer gives
    the joints (and the one the generated scenes' qpos has)."""
    import re

    import mujoco

    path = tmp_path / "r.urdf"
    text = _urdf(seed + 40, floating=False, mimic=False)
    # MuJoCo wants mass on moving bodies
    path.write_text(re.sub(r'<link name="([^"]+)"/>', r'<link name="\1"><inertial><mass '
                           r'value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" '
                           r'ixz="0" iyz="0"/></inertial></link>', text))
    robot = load_robot(path)
    m = mujoco.MjModel.from_xml_path(str(path))
    assert [j.name for j in robot.joints] == [m.joint(i).name for i in range(m.njnt)]
