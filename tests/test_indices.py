"""Directional manipulability against NumPy on Pinocchio's Jacobian, gradient against
finite differences of that NumPy oracle, and behaviour at singular configurations."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from randomtrees import pinocchio_q, random_tree, to_urdf

from itasc_dsl.model.robot import load_robot
from itasc_dsl.symbolic.indices import INDICES, directional_manipulability
from itasc_dsl.symbolic.kinematics import (
    build_scene,
    pose_from_position_quaternion,
    twist_jacobian,
)

ROOT = Path(__file__).resolve().parent.parent
LWR = ROOT / "specs" / "models" / "lwr_sdh.xml"

# {o1}: a constant, rotated frame (the glass), as position + quaternion w x y z
O1 = np.array([0.55, 0.20, 0.15, 0.9, 0.1, -0.3, 0.2])


def _o1_rotation():
    w, x, y, z = O1[3:] / np.linalg.norm(O1[3:])
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def np_index(J, x, weights=None, damping=1e-3):
    """x' (J W^-1 J' + lambda^2 I)^-1 x, straight from the definition."""
    x = np.asarray(x, float) / np.linalg.norm(x)
    Winv = np.diag(1.0 / np.asarray(weights)) if weights is not None else np.eye(J.shape[1])
    M = J @ Winv @ J.T + damping**2 * np.eye(J.shape[0])
    return float(x @ np.linalg.solve(M, x))


def _oracle(pm, frame, names, cols_used, q):
    """Pinocchio's (6, k) Jacobian of `frame` expressed in {o1} (columns `cols_used`)."""
    pd = pm.createData()
    pin.computeJointJacobians(pm, pd, pinocchio_q(pm, names, q))
    pin.updateFramePlacements(pm, pd)
    J = np.reshape(
        pin.getFrameJacobian(pm, pd, pm.getFrameId(frame), pin.LOCAL_WORLD_ALIGNED), (6, -1)
    )
    J = J[:, [pm.idx_vs[pm.getJointId(names[c])] for c in cols_used]]
    R = _o1_rotation()
    return np.vstack([R.T @ J[:3], R.T @ J[3:]])


def _symbolic(robot, frame, cols_used, direction, weights, damping):
    sk = build_scene([robot])
    T1 = pose_from_position_quaternion(O1[:3], O1[3:])
    J = twist_jacobian(sk.frame_pose(robot.name, frame), sk.q, T1)[:, cols_used]
    i = directional_manipulability(J, direction, weights, damping)
    return ca.Function("i", [sk.q], [i, ca.gradient(i, sk.q)])


def _check(robot, pm, frame, cols_used, rng, n=4):
    for direction, weights, damping in [
        ([0, 0, 1, 0, 0, 0], None, 1e-3),
        ([0.3, -0.2, 0.5, 0.1, 0.0, 0.2], rng.uniform(0.5, 2.0, len(cols_used)), 1e-2),
        ([1, 0, 0, 0, 0, 0], None, 0.0),
    ]:
        f = _symbolic(robot, frame, cols_used, direction, weights, damping)
        done = 0
        while done < n:
            q = rng.uniform(-1.2, 1.2, robot.nq)
            J = _oracle(pm, frame, robot.joint_names, cols_used, q)
            if np.linalg.cond(J) > 1e3:  # finite differences of an ill-conditioned solve are noise
                continue
            done += 1
            val, grad = f(q)
            ref = np_index(J, direction, weights, damping)
            assert float(val) == pytest.approx(ref, rel=1e-9)
            h = 1e-6
            fd = np.zeros(robot.nq)
            for k in range(robot.nq):
                dq = np.zeros(robot.nq)
                dq[k] = h
                fd[k] = (
                    np_index(
                        _oracle(pm, frame, robot.joint_names, cols_used, q + dq),
                        direction,
                        weights,
                        damping,
                    )
                    - np_index(
                        _oracle(pm, frame, robot.joint_names, cols_used, q - dq),
                        direction,
                        weights,
                        damping,
                    )
                ) / (2 * h)
            np.testing.assert_allclose(np.array(grad).ravel(), fd, rtol=1e-5, atol=1e-7 * abs(ref))


def test_registry():
    assert list(INDICES)[0] == "manipulability"
    assert INDICES["manipulability"].build is directional_manipulability


def test_full_rank_undamped_is_x_JJt_inv_x():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 9))
    x = rng.normal(size=6)
    i = directional_manipulability(ca.SX(J), x, damping=0.0)
    xn = x / np.linalg.norm(x)
    assert float(ca.evalf(i)) == pytest.approx(xn @ np.linalg.inv(J @ J.T) @ xn, rel=1e-10)
    # and equals x' (J^+)' J^+ x with NumPy's pseudo-inverse
    Jp = np.linalg.pinv(J)
    assert float(ca.evalf(i)) == pytest.approx(xn @ Jp.T @ Jp @ xn, rel=1e-8)


@pytest.mark.parametrize("seed", range(3))
def test_random_tree_index_and_gradient(seed, tmp_path):
    # a tree with a frame that at least 7 joints move (full-rank 6 x n Jacobian)
    s = 60 + seed
    while True:
        tree = random_tree(s, max_joints=14, joint_pos=False)
        depth = {}
        for k, b in enumerate(tree.bodies):
            depth[k] = (depth[b.parent] if b.parent >= 0 else 0) + (b.joint != "fixed")
        deepest = max(depth, key=depth.get)
        if depth[deepest] >= 7:
            break
        s += 1000
    path = tmp_path / "t.urdf"
    path.write_text(to_urdf(tree))
    robot = load_robot(path)
    pm = pin.buildModelFromUrdf(str(path))
    frame = f"s_{tree.bodies[deepest].name}"
    _check(robot, pm, frame, list(range(robot.nq)), np.random.default_rng(seed), n=2)


def test_reference_robot_index_and_gradient():
    if not LWR.is_file():
        pytest.skip("lwr_sdh.xml not written yet")
    robot = load_robot(LWR)
    pm = pin.buildModelFromMJCF(str(LWR))
    arm = [robot.joint_names.index(f"arm_j{i}") for i in range(1, 8)]
    _check(robot, pm, "pinch", arm, np.random.default_rng(1), n=2)


def test_singular_configuration_is_finite_and_bounded():
    if not LWR.is_file():
        pytest.skip("lwr_sdh.xml not written yet")
    robot = load_robot(LWR)
    arm = list(range(7))
    lam = 1e-3
    sk = build_scene([robot])
    # arm straight up (q = 0): no linear velocity along the world z axis
    J = twist_jacobian(sk.frame_pose(robot.name, "pinch"), sk.q)[:, arm]
    i = directional_manipulability(J, [0, 0, 1, 0, 0, 0], damping=lam)
    f = ca.Function("i", [sk.q], [i, ca.gradient(i, sk.q)])
    val, grad = f(np.zeros(robot.nq))
    assert np.isfinite(float(val)) and np.all(np.isfinite(np.array(grad)))
    assert float(val) == pytest.approx(1 / lam**2, rel=1e-6)  # unreachable: the bound
    val2, _ = f(np.r_[0, 0.3, 0, -0.6, 0, 0.4, 0, np.zeros(8)])
    assert float(val2) < float(val) / 100  # moving away from the singularity improves it


def test_fewer_joints_than_task_directions_is_measured_where_they_span():
    """Issue 13.8: with n < 6 joints the index is 1/m^2 along the part of x they can
    produce, P x / |P x| (numpy SVD oracle), not ~1/damping^2."""
    rng = np.random.default_rng(3)
    for n in (1, 3, 5):
        J = rng.normal(size=(6, n))
        x = rng.normal(size=6)
        x /= np.linalg.norm(x)
        U, S, _ = np.linalg.svd(J, full_matrices=False)
        xr = U.T @ x
        expected = (xr / np.linalg.norm(xr)) @ np.diag(S**-2) @ (xr / np.linalg.norm(xr))
        for lam in (0.0, 1e-9):
            i = float(ca.evalf(directional_manipulability(ca.SX(J), x, damping=lam)))
            assert i == pytest.approx(expected, rel=1e-9), (n, lam)
        # with weights: the W-norm of the least-squares velocity over |P x|^2
        w = rng.uniform(0.5, 2.0, n)
        u = np.linalg.lstsq(J, x, rcond=None)[0]
        px = J @ u
        i = float(ca.evalf(directional_manipulability(ca.SX(J), x, w, damping=0.0)))
        assert i == pytest.approx(u @ (w * u) / (px @ px), rel=1e-9)
    # a Jacobian that loses all rank: towards the bound 1/lambda^2, as the full-rank form
    A = rng.normal(size=(6, 3))
    for eps in (1e-6, 1e-9):
        i = float(ca.evalf(directional_manipulability(ca.SX(eps * A), np.eye(6)[2],
                                                      damping=1e-3)))
        assert i == pytest.approx(1e6, rel=1e-5)
