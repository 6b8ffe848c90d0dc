"""Kinematic trees -> symbolic (CasADi SX) forward kinematics and twist Jacobians.

Conventions (also in docs/kinematics.md):

- poses are 4x4 homogeneous transforms ``T_a_b`` (pose of frame b in frame a), so
  ``p_a = T_a_b p_b``;
- a twist is ``[v; w]``, linear part first: ``v`` the velocity of the frame's origin, ``w``
  its angular velocity, both expressed in a chosen frame (world unless stated);
- a joint's pose is ``T_parent_joint(q) = placement * M(axis, q)`` where ``M`` is a rotation
  about (revolute, continuous) or a translation along (prismatic) the joint's unit axis.

Forward kinematics is built from products of constant placements and closed-form joint
motions (Rodrigues' formula with the exact cos/sin of q), never generic matrix exponentials,
so the generated code is short and its derivatives are exact.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..model.robot import RobotModel

__all__ = [
    "SceneKinematics",
    "build_scene",
    "twist_jacobian",
    "pose_inverse",
    "pose_from_position_quaternion",
]

# Constants below this magnitude are rounding noise of the placement products: zeroing them
# lets CasADi drop the corresponding multiplications (the pose changes by < 1e-14).
_ZERO = 1e-14


def _clean(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a[np.abs(a) < _ZERO] = 0.0
    return a


def _pose(R, p) -> ca.SX:
    T = ca.SX.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


@dataclass(frozen=True)
class SceneKinematics:
    """Symbolic kinematics of every robot of a scene.

    `q` is the (n, 1) SX column of all joint positions, robots stacked in `robots` order;
    robot k's joints occupy ``q[offsets[k] : offsets[k] + robots[k].nq]``.
    """

    robots: tuple[RobotModel, ...]
    q: ca.SX
    offsets: tuple[int, ...]
    # memo of (R_w_joint, p_w_joint) per (robot index, joint index); not part of the value
    _joint_cache: dict = field(default_factory=dict, compare=False, repr=False)

    # ------------------------------------------------------------------ lookups
    def _robot_index(self, robot: str) -> int:
        for k, r in enumerate(self.robots):
            if r.name == robot:
                return k
        raise KeyError(
            f"unknown robot '{robot}'; available: " + ", ".join(r.name for r in self.robots)
        )

    def joint_index(self, robot: str, joint: str) -> int:
        """Index of `joint` of `robot` in the stacked `q`."""
        k = self._robot_index(robot)
        names = self.robots[k].joint_names
        if joint not in names:
            raise KeyError(
                f"robot '{robot}' has no joint '{joint}'; available: " + ", ".join(names)
            )
        return self.offsets[k] + names.index(joint)

    # ------------------------------------------------------------------ poses
    def _joint_pose(self, k: int, j: int) -> tuple[ca.SX, ca.SX]:
        """(R_w_j (3,3), p_w_j (3,1)) of joint j of robot k, world frame, as SX of q."""
        key = (k, j)
        hit = self._joint_cache.get(key)
        if hit is not None:
            return hit
        robot = self.robots[k]
        jt = robot.joints[j]
        P = np.array(jt.placement, dtype=float)
        Rp, pp = P[:3, :3], P[:3, 3]
        a = np.array(jt.axis, dtype=float)
        qj = self.q[self.offsets[k] + j]
        if jt.kind == "prismatic":
            R_local = ca.SX(_clean(Rp))
            p_local = ca.SX(_clean(pp)) + ca.SX(_clean(Rp @ a)) * qj
        else:
            # Rodrigues: Rot(a, q) = c I + s [a]x + (1 - c) a a'.  Folded with the constant
            # placement rotation: Rp Rot = c (Rp - Rp a a') + s (Rp [a]x) + Rp a a'.
            K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            aa = np.outer(a, a)
            c, s = ca.cos(qj), ca.sin(qj)
            R_local = (
                ca.SX(_clean(Rp - Rp @ aa)) * c + ca.SX(_clean(Rp @ K)) * s + ca.SX(_clean(Rp @ aa))
            )
            p_local = ca.SX(_clean(pp))
        if jt.parent < 0:
            B = np.array(robot.base, dtype=float)
            Rb, pb = ca.SX(_clean(B[:3, :3])), ca.SX(_clean(B[:3, 3]))
        else:
            Rb, pb = self._joint_pose(k, jt.parent)
        out = (ca.mtimes(Rb, R_local), pb + ca.mtimes(Rb, p_local))
        self._joint_cache[key] = out
        return out

    def _frame_parent(self, k: int, frame: str) -> int:
        """Joint index a link/site (or joint frame) of robot k is attached to (-1: base)."""
        r = self.robots[k]
        for f in r.frames:
            if f.name == frame:
                return f.parent
        if frame in r.joint_names:
            return r.joint_names.index(frame)
        raise KeyError(
            f"robot '{r.name}' has no frame '{frame}'; available: "
            + ", ".join(f.name for f in r.frames)
        )

    def frame_twist_jacobian(self, robot: str, frame: str, p_w_f: ca.SX,
                             R_w_e: ca.SX | None = None) -> ca.SX:
        """(6, n) twist Jacobian of a frame attached to `frame` of `robot` whose origin is
        at `p_w_f` (3, 1) in the world: the same matrix as :func:`twist_jacobian` of its
        pose, in closed form.

        Column of a revolute joint j that moves the frame: ``[z_j x (p_f - o_j); z_j]``
        with ``z_j`` the joint's axis and ``o_j`` its origin in the world; of a prismatic
        joint ``[z_j; 0]``; every other column is 0.  Rotated into e's axes (R_w_e) when
        given.  A handful of operations per joint once the forward kinematics exists,
        where differentiating the pose costs a sweep over it per joint; it matters most
        for the gradient of an index, which differentiates J once more.
        """
        k = self._robot_index(robot)
        r = self.robots[k]
        n = self.q.numel()
        cols = [ca.SX.zeros(6, 1) for _ in range(n)]
        j = self._frame_parent(k, frame)
        while j >= 0:
            jt = r.joints[j]
            P = np.array(jt.placement, dtype=float)
            if jt.parent < 0:
                B = np.array(r.base, dtype=float)
                Rb, pb = ca.SX(_clean(B[:3, :3])), ca.SX(_clean(B[:3, 3]))
            else:
                Rb, pb = self._joint_pose(k, jt.parent)
            # the axis in the world: Rb Rp a (the joint's own motion leaves its axis fixed)
            z = ca.mtimes(Rb, ca.SX(_clean(P[:3, :3] @ np.array(jt.axis, dtype=float))))
            if jt.kind == "prismatic":
                cols[self.offsets[k] + j] = ca.vertcat(z, ca.SX.zeros(3, 1))
            else:
                o = pb + ca.mtimes(Rb, ca.SX(_clean(P[:3, 3])))
                cols[self.offsets[k] + j] = ca.vertcat(ca.cross(z, p_w_f - o), z)
            j = jt.parent
        J = ca.horzcat(*cols)
        if R_w_e is not None:
            Rt = R_w_e.T
            J = ca.vertcat(ca.mtimes(Rt, J[:3, :]), ca.mtimes(Rt, J[3:, :]))
        return J

    def com_position(self, robot: str, joints: Sequence[str] | None = None) -> ca.SX:
        """(3, 1) world position of the centre of mass of `robot` (its model's bodies,
        base included), or of the bodies carried by `joints` (each joint's own links, not
        those of joints further out): sum m_b p_b / sum m_b."""
        k = self._robot_index(robot)
        r = self.robots[k]
        keep = None if joints is None else {r.joint_names.index(j) for j in joints}
        total, moment = 0.0, ca.SX.zeros(3, 1)
        for b in r.bodies:
            if keep is not None and b.parent not in keep:
                continue
            c = ca.SX(_clean(np.array(b.com, dtype=float)))
            if b.parent < 0:
                B = np.array(r.base, dtype=float)
                p = ca.SX(_clean(B[:3, :3])) @ c + ca.SX(_clean(B[:3, 3]))
            else:
                Rj, pj = self._joint_pose(k, b.parent)
                p = pj + ca.mtimes(Rj, c)
            moment = moment + b.mass * p
            total += b.mass
        if total <= 0.0:
            raise ValueError(f"robot '{robot}' has no mass "
                             + ("on those joints" if joints is not None else "in its model"))
        return moment / total

    def frame_pose(self, robot: str, frame: str) -> ca.SX:
        """(4, 4) SX pose T_world_frame(q) of a link or site (or, failing those, a joint frame)."""
        k = self._robot_index(robot)
        r = self.robots[k]
        for f in r.frames:
            if f.name == frame:
                P = np.array(f.placement, dtype=float)
                if f.parent < 0:
                    B = np.array(r.base, dtype=float)
                    return ca.SX(_clean(B @ P))
                Rj, pj = self._joint_pose(k, f.parent)
                R = ca.mtimes(Rj, ca.SX(_clean(P[:3, :3])))
                p = pj + ca.mtimes(Rj, ca.SX(_clean(P[:3, 3])))
                return _pose(R, p)
        if frame in r.joint_names:
            Rj, pj = self._joint_pose(k, r.joint_names.index(frame))
            return _pose(Rj, pj)
        raise KeyError(
            f"robot '{robot}' has no frame '{frame}'; available: "
            + ", ".join(f.name for f in r.frames)
        )


def build_scene(robots: Sequence[RobotModel], q: ca.SX | None = None) -> SceneKinematics:
    """Stack the robots' joints into one configuration; `q` (n, 1) SX, a fresh symbol if None."""
    robots = tuple(robots)
    names = [r.name for r in robots]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValueError(f"robot names must be unique in a scene; repeated: {sorted(dup)}")
    offsets, n = [], 0
    for r in robots:
        offsets.append(n)
        n += r.nq
    if q is None:
        q = ca.SX.sym("q", n, 1)
    elif q.shape != (n, 1):
        raise ValueError(f"q must be ({n}, 1), got {q.shape}")
    return SceneKinematics(robots=robots, q=q, offsets=tuple(offsets))


def twist_jacobian(T_w_f: ca.SX, q: ca.SX, T_w_e: ca.SX | None = None) -> ca.SX:
    """(6, n) Jacobian J with J qdot = [v; w] of frame f, expressed in frame e (world if None).

    `v` is the velocity of f's origin and `w` its angular velocity; both are world-frame
    vectors rotated into e's axes (the motion of e itself is not subtracted: this is
    Pinocchio's LOCAL_WORLD_ALIGNED Jacobian re-expressed by R_w_e'). Exact by AD:
    [w]x = dR/dt R'; one entry of each skew pair is enough (the other is its negative up to
    rounding), which saves ~15 % of the operations of the whole twist Jacobian.
    """
    p = T_w_f[:3, 3]
    R = T_w_f[:3, :3]
    Jv = ca.jacobian(p, q)  # (3, n)
    JR = ca.jacobian(ca.vec(R), q)  # (9, n); row i + 3 j is dR[i, j]/dq (column-major vec)

    def omega(a: int, b: int) -> ca.SX:  # (1, n) row of (dR/dq) R' at entry (a, b)
        return sum(JR[a + 3 * j, :] * R[b, j] for j in range(3))

    wx, wy, wz = omega(2, 1), omega(0, 2), omega(1, 0)
    J = ca.vertcat(Jv, wx, wy, wz)
    if T_w_e is not None:
        Rt = T_w_e[:3, :3].T
        J = ca.vertcat(ca.mtimes(Rt, J[:3, :]), ca.mtimes(Rt, J[3:, :]))
    return J


def pose_inverse(T) -> ca.SX:
    """(4, 4) inverse of a homogeneous transform: [R' -R'p; 0 1]."""
    T = ca.SX(T) if not isinstance(T, ca.SX) else T
    Rt = T[:3, :3].T
    return _pose(Rt, -ca.mtimes(Rt, T[:3, 3]))


# Squared-norm floor of the quaternion: below |quat| = 1e-6 the rotation is shrunk towards
# the identity instead of dividing by ~0 (see pose_from_position_quaternion).
_QUAT_N2_FLOOR = 1e-12


def pose_from_position_quaternion(p, quat) -> ca.SX:
    """(4, 4) SX pose from a position p (3,) and a quaternion quat = (w, x, y, z) (4,).

    The quaternion need not be unit: with n2 = |quat|^2 the rotation is
    R = I + (2 / n2) (w [v]x + [v]x^2), v = (x, y, z), which equals the rotation of
    quat / |quat|. The division uses max(n2, 1e-12), branch-free: for |quat| >= 1e-6 this is
    exact, below it R moves continuously to the identity (reached at quat = 0), and value and
    derivative stay finite everywhere, so a zero quaternion yields the identity, never NaN.
    A quaternion whose largest component exceeds 1 is first divided by it (the same
    rotation): n2 would overflow above |quat| ~ 1e154.
    """
    p = ca.SX(p) if not isinstance(p, ca.SX) else p
    quat = ca.SX(quat) if not isinstance(quat, ca.SX) else quat
    p = ca.reshape(p, 3, 1)
    quat = ca.reshape(quat, 4, 1)
    big = ca.fmax(ca.fmax(ca.fabs(quat[0]), ca.fabs(quat[1])),
                  ca.fmax(ca.fabs(quat[2]), ca.fabs(quat[3])))
    quat = quat / ca.fmax(big, 1.0)
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    n2 = w * w + x * x + y * y + z * z
    s = 2.0 / ca.fmax(n2, _QUAT_N2_FLOOR)
    K = ca.vertcat(ca.horzcat(0, -z, y), ca.horzcat(z, 0, -x), ca.horzcat(-y, x, 0))
    R = ca.SX.eye(3) + s * (w * K + ca.mtimes(K, K))
    return _pose(R, p)
