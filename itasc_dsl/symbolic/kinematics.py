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


def _sx(a: np.ndarray) -> ca.SX:
    return ca.SX(_clean(a))


def _quat_rotation(w, x, y, z) -> ca.SX:
    """(3, 3) rotation of the quaternion (w, x, y, z), which need not be unit (the
    rotation of its normalised value; see pose_from_position_quaternion)."""
    return pose_from_position_quaternion(ca.SX.zeros(3, 1), ca.vertcat(w, x, y, z))[:3, :3]


def _quat_rate(w, x, y, z) -> ca.SX:
    """(4, 3) d(quat)/dt per unit of angular velocity in the rotated (local) frame:
    quat_dot = 1/2 quat (x) (0, omega)."""
    return 0.5 * ca.vertcat(ca.horzcat(-x, -y, -z), ca.horzcat(w, -z, y),
                            ca.horzcat(z, w, -x), ca.horzcat(-y, x, w))


@dataclass(frozen=True)
class SceneKinematics:
    """Symbolic kinematics of every robot of a scene.

    `q` is the (nq, 1) SX column of all joint coordinates, robots stacked in `robots`
    order; robot k's coordinates occupy ``q[offsets[k] : offsets[k] + robots[k].nq]`` and
    its velocities ``qdot[v_offsets[k] : v_offsets[k] + robots[k].nv]``. A joint with
    several coordinates (a ball or free joint, a mobile base) has fewer velocities than
    coordinates: ``tangent_map()`` (nq, nv) maps qdot to the rate of q.
    """

    robots: tuple[RobotModel, ...]
    q: ca.SX
    offsets: tuple[int, ...]
    v_offsets: tuple[int, ...] = ()
    # memo of (R_w_joint, p_w_joint) per (robot index, joint index); not part of the value
    _joint_cache: dict = field(default_factory=dict, compare=False, repr=False)
    # per robot: tree joint index -> its first coordinate and first velocity (mimic
    # joints: those of the joint they follow)
    _index: tuple = field(default=(), compare=False, repr=False)

    @property
    def nv(self) -> int:
        return sum(r.nv for r in self.robots)

    # ------------------------------------------------------------------ lookups
    def _robot_index(self, robot: str) -> int:
        for k, r in enumerate(self.robots):
            if r.name == robot:
                return k
        raise KeyError(
            f"unknown robot '{robot}'; available: " + ", ".join(r.name for r in self.robots)
        )

    def joint_index(self, robot: str, joint: str) -> int:
        """Index in the stacked `q` of `joint` of `robot` (its first coordinate)."""
        k = self._robot_index(robot)
        r = self.robots[k]
        if joint not in r.joint_names:
            raise KeyError(
                f"robot '{robot}' has no joint '{joint}'; available: " + ", ".join(r.joint_names)
            )
        return self._index[k][r.joint_index(joint)][0]

    def velocity_index(self, robot: str, joint: str) -> int:
        """Index in the stacked qdot of `joint`'s first velocity."""
        k = self._robot_index(robot)
        r = self.robots[k]
        return self._index[k][r.joint_index(joint)][1]

    # ------------------------------------------------------------------ poses
    def _angle(self, k: int, j: int) -> ca.SX:
        """The scalar position of 1-dof joint j of robot k (a mimic joint's from its
        leader)."""
        jt = self.robots[k].joints[j]
        qj = self.q[self._index[k][j][0]]
        if jt.mimic is None:
            return qj
        return jt.mimic.multiplier * qj + jt.mimic.offset

    def _local(self, k: int, j: int) -> tuple[ca.SX, ca.SX]:
        """(R, p) of joint j's motion composed with its placement, in its parent's frame."""
        jt = self.robots[k].joints[j]
        P = np.array(jt.placement, dtype=float)
        Rp, pp = P[:3, :3], P[:3, 3]
        a = np.array(jt.axis, dtype=float)
        if jt.kind == "prismatic":
            return _sx(Rp), _sx(pp) + _sx(Rp @ a) * self._angle(k, j)
        if jt.kind in ("revolute", "continuous"):
            # Rodrigues: Rot(a, q) = c I + s [a]x + (1 - c) a a'.  Folded with the constant
            # placement rotation: Rp Rot = c (Rp - Rp a a') + s (Rp [a]x) + Rp a a'.
            K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            aa = np.outer(a, a)
            qj = self._angle(k, j)
            c, s = ca.cos(qj), ca.sin(qj)
            return _sx(Rp - Rp @ aa) * c + _sx(Rp @ K) * s + _sx(Rp @ aa), _sx(pp)
        i = self._index[k][j][0]
        q = self.q
        if jt.kind == "ball":
            return ca.mtimes(_sx(Rp), _quat_rotation(q[i], q[i + 1], q[i + 2], q[i + 3])), _sx(pp)
        if jt.kind == "free":
            R = _quat_rotation(q[i + 3], q[i + 4], q[i + 5], q[i + 6])
            return ca.mtimes(_sx(Rp), R), _sx(pp) + ca.mtimes(_sx(Rp), q[i:i + 3])
        # planar, unicycle: x, y in the joint's xy plane, yaw about its z
        c, s = ca.cos(q[i + 2]), ca.sin(q[i + 2])
        Rz = ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
        t = ca.vertcat(q[i], q[i + 1], 0)
        return ca.mtimes(_sx(Rp), Rz), _sx(pp) + ca.mtimes(_sx(Rp), t)

    def _base(self, k: int) -> tuple[ca.SX, ca.SX]:
        B = np.array(self.robots[k].base, dtype=float)
        return _sx(B[:3, :3]), _sx(B[:3, 3])

    def _joint_pose(self, k: int, j: int) -> tuple[ca.SX, ca.SX]:
        """(R_w_j (3,3), p_w_j (3,1)) of joint j of robot k, world frame, as SX of q."""
        hit = self._joint_cache.get((k, j))
        if hit is not None:
            return hit
        joints = self.robots[k].joints
        # iterative: the path up to the first known ancestor, then down again (a chain
        # thousands of joints long must not meet the recursion limit)
        path = []
        i = j
        while i >= 0 and (k, i) not in self._joint_cache:
            path.append(i)
            i = joints[i].parent
        Rb, pb = self._base(k) if i < 0 else self._joint_cache[(k, i)]
        for i in reversed(path):
            R_local, p_local = self._local(k, i)
            Rb, pb = ca.mtimes(Rb, R_local), pb + ca.mtimes(Rb, p_local)
            self._joint_cache[(k, i)] = (Rb, pb)
        return Rb, pb

    def _parent_pose(self, k: int, j: int) -> tuple[ca.SX, ca.SX]:
        """(R, p) in the world of joint j's placement frame (its parent's frame times
        its placement): the frame its motion is expressed in."""
        jt = self.robots[k].joints[j]
        P = np.array(jt.placement, dtype=float)
        Rb, pb = self._base(k) if jt.parent < 0 else self._joint_pose(k, jt.parent)
        return ca.mtimes(Rb, _sx(P[:3, :3])), pb + ca.mtimes(Rb, _sx(P[:3, 3]))

    def _frame(self, k: int, frame: str, kind: str | None = None):
        r = self.robots[k]
        if r.has_frame(frame, kind):
            return r.frame(frame, kind)
        if kind is None and frame in r.joint_names:
            return None
        raise KeyError(
            f"robot '{r.name}' has no frame '{frame}'; available: "
            + ", ".join(f.name for f in r.frames)
        )

    def _frame_parent(self, k: int, frame: str, kind: str | None = None) -> int:
        """Joint index a link/site (or joint frame) of robot k is attached to (-1: base)."""
        f = self._frame(k, frame, kind)
        return self.robots[k].joint_index(frame) if f is None else f.parent

    def tangent_map(self) -> ca.SX:
        """(nq, nv) G(q) with qdot_of_q = G(q) qdot: identity for 1-dof joints, the
        quaternion rate of ball and free joints (angular velocity in the joint's rotated
        frame; a free joint's linear velocity is in its parent's frame), the unicycle's
        (v, omega) -> (x, y, yaw) rates."""
        nq, nv = self.q.numel(), self.nv
        G = ca.SX.zeros(nq, nv)
        q = self.q
        for k, r in enumerate(self.robots):
            for j, jt in enumerate(r.joints):
                if jt.mimic is not None:
                    continue
                i, v = self._index[k][j]
                if jt.scalar or jt.kind == "planar":
                    for d in range(jt.nq):
                        G[i + d, v + d] = 1
                elif jt.kind == "ball":
                    G[i:i + 4, v:v + 3] = _quat_rate(q[i], q[i + 1], q[i + 2], q[i + 3])
                elif jt.kind == "free":
                    for d in range(3):
                        G[i + d, v + d] = 1
                    G[i + 3:i + 7, v + 3:v + 6] = _quat_rate(q[i + 3], q[i + 4], q[i + 5],
                                                             q[i + 6])
                else:  # unicycle: forward speed along the local x, yaw rate
                    G[i, v] = ca.cos(q[i + 2])
                    G[i + 1, v] = ca.sin(q[i + 2])
                    G[i + 2, v + 1] = 1
        return G

    def frame_twist_jacobian(self, robot: str, frame: str, p_w_f: ca.SX,
                             R_w_e: ca.SX | None = None, kind: str | None = None) -> ca.SX:
        """(6, nv) twist Jacobian (per unit of qdot) of a frame attached to `frame` of
        `robot` whose origin is at `p_w_f` (3, 1) in the world: the same matrix as
        :func:`twist_jacobian` of its pose times ``tangent_map()``, in closed form.

        Column of a revolute joint j that moves the frame: ``[z_j x (p_f - o_j); z_j]``
        with ``z_j`` the joint's axis and ``o_j`` its origin in the world; of a prismatic
        joint ``[z_j; 0]``; a mimic joint adds its column, times its multiplier, to its
        leader's; an angular velocity about the axis e of a ball, free or planar joint
        gives ``[e x (p_f - o_j); e]``, a linear one along e ``[e; 0]``; every other
        column is 0.  Rotated into e's axes (R_w_e) when given.  A handful of operations
        per joint once the forward kinematics exists, where differentiating the pose costs
        a sweep over it per joint; it matters most for the gradient of an index, which
        differentiates J once more.
        """
        k = self._robot_index(robot)
        r = self.robots[k]
        cols = [ca.SX.zeros(6, 1) for _ in range(self.nv)]

        def add(c: int, col: ca.SX) -> None:
            cols[c] = cols[c] + col

        def spin(e: ca.SX, o: ca.SX) -> ca.SX:
            return ca.vertcat(ca.cross(e, p_w_f - o), e)

        def slide(e: ca.SX) -> ca.SX:
            return ca.vertcat(e, ca.SX.zeros(3, 1))

        j = self._frame_parent(k, frame, kind)
        while j >= 0:
            jt = r.joints[j]
            v = self._index[k][j][1]
            Rpl, ppl = self._parent_pose(k, j)
            if jt.scalar:
                m = 1.0 if jt.mimic is None else jt.mimic.multiplier
                # the axis in the world: Rpl a (the joint's own motion leaves its axis fixed)
                z = ca.mtimes(Rpl, ca.SX(_clean(np.array(jt.axis, dtype=float))))
                add(v, m * (slide(z) if jt.kind == "prismatic" else spin(z, ppl)))
            else:
                Rj, pj = self._joint_pose(k, j)
                if jt.kind == "ball":
                    for d in range(3):
                        add(v + d, spin(Rj[:, d], pj))
                elif jt.kind == "free":
                    for d in range(3):
                        add(v + d, slide(Rpl[:, d]))
                        add(v + 3 + d, spin(Rj[:, d], pj))
                elif jt.kind == "planar":
                    add(v, slide(Rpl[:, 0]))
                    add(v + 1, slide(Rpl[:, 1]))
                    add(v + 2, spin(Rpl[:, 2], pj))
                else:  # unicycle
                    add(v, slide(Rj[:, 0]))
                    add(v + 1, spin(Rpl[:, 2], pj))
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
        keep = None if joints is None else {r.joint_index(j) for j in joints}
        total, moment = 0.0, ca.SX.zeros(3, 1)
        for b in r.bodies:
            if keep is not None and b.parent not in keep:
                continue
            c = ca.SX(_clean(np.array(b.com, dtype=float)))
            Rj, pj = self._base(k) if b.parent < 0 else self._joint_pose(k, b.parent)
            p = pj + ca.mtimes(Rj, c)
            moment = moment + b.mass * p
            total += b.mass
        if total <= 0.0:
            raise ValueError(f"robot '{robot}' has no mass "
                             + ("on those joints" if joints is not None else "in its model"))
        return moment / total

    def frame_pose(self, robot: str, frame: str, kind: str | None = None) -> ca.SX:
        """(4, 4) SX pose T_world_frame(q) of a link or site (of `kind` if given) or,
        failing those, a joint frame."""
        k = self._robot_index(robot)
        r = self.robots[k]
        f = self._frame(k, frame, kind)
        if f is None:
            Rj, pj = self._joint_pose(k, r.joint_index(frame))
            return _pose(Rj, pj)
        P = np.array(f.placement, dtype=float)
        if f.parent < 0:
            B = np.array(r.base, dtype=float)
            return ca.SX(_clean(B @ P))
        Rj, pj = self._joint_pose(k, f.parent)
        R = ca.mtimes(Rj, ca.SX(_clean(P[:3, :3])))
        p = pj + ca.mtimes(Rj, ca.SX(_clean(P[:3, 3])))
        return _pose(R, p)


def build_scene(robots: Sequence[RobotModel], q: ca.SX | None = None) -> SceneKinematics:
    """Stack the robots' coordinates into one configuration; `q` (nq, 1) SX, a fresh
    symbol if None."""
    robots = tuple(robots)
    names = [r.name for r in robots]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValueError(f"robot names must be unique in a scene; repeated: {sorted(dup)}")
    offsets, v_offsets, index = [], [], []
    n = nv = 0
    for r in robots:
        offsets.append(n)
        v_offsets.append(nv)
        at: list[tuple[int, int]] = []
        for jt in r.joints:
            if jt.mimic is not None:
                at.append((-1, -1))  # filled below from the leader
                continue
            at.append((n, nv))
            n += jt.nq
            nv += jt.nv
        for i, jt in enumerate(r.joints):
            if jt.mimic is not None:
                at[i] = at[r.joint_index(jt.mimic.joint)]
        index.append(tuple(at))
    if q is None:
        q = ca.SX.sym("q", n, 1)
    elif q.shape != (n, 1):
        raise ValueError(f"q must be ({n}, 1), got {q.shape}")
    return SceneKinematics(robots=robots, q=q, offsets=tuple(offsets),
                           v_offsets=tuple(v_offsets), _index=tuple(index))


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
