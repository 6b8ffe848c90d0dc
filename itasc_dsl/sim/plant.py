"""The controller's q and qdot in a MuJoCo model: where each coordinate of q is in qpos,
which position servo moves it, the mocap target that drives a free base, and the
objects whose poses are runtime parameters.

A 1-dof coordinate (a hinge or slide; a planar or diff-drive base's ``R_x``, ``R_y``,
``R_yaw``) is the MuJoCo joint of its name, moved by the position actuator of its name;
a free base ``R`` is MuJoCo's free joint ``R`` (qpos x y z qw qx qy qz, as our q), driven
through a weld to the mocap body ``R_target`` if the scene has one; a ball joint has no
servo in MuJoCo (the loop refuses to move one). Locked joints keep their servo at their
initial reading, or are passive if they have none.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..errors import SceneError

__all__ = ["Plant"]

_SCALAR = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def _blocks(ctl) -> list[dict]:
    """The manifest's configuration blocks; one per coordinate when it has none."""
    blocks = ctl.manifest.get("configuration")
    if blocks:
        return [dict(b) for b in blocks]
    return [{"joint": j, "kind": "revolute", "q": i, "nq": 1, "v": i, "nv": 1}
            for i, j in enumerate(ctl.joint_names)]


@dataclass
class Plant:
    """Index tables of one controller in one MuJoCo model (see the module docstring)."""

    qadr: np.ndarray  # (NQ,) qpos address of each coordinate of q
    servo_q: np.ndarray  # coordinates (indices into q) moved by a position servo
    servo_act: np.ndarray  # their actuators
    lo: np.ndarray  # their ctrlrange (-inf/inf where not limited)
    hi: np.ndarray
    mocap: list[tuple[int, int]] = field(default_factory=list)  # (q index, mocap id)
    dofs: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))  # compensated
    robot_free: set[int] = field(default_factory=set)  # free joints of the robots

    @classmethod
    def of(cls, model, ctl, scene, robot_joints=()) -> Plant:
        names = list(ctl.joint_names)
        qadr = np.zeros(len(names), dtype=int)
        missing, no_servo, servo_q, servo_act = [], [], [], []
        mocap, robot_free, jids = [], set(), []
        for b in _blocks(ctl):
            i, nq, locked = int(b["q"]), int(b["nq"]), int(b["v"]) < 0
            if b["kind"] in ("free", "ball"):
                jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, b["joint"])
                want = int(mujoco.mjtJoint.mjJNT_FREE if b["kind"] == "free"
                           else mujoco.mjtJoint.mjJNT_BALL)
                if jid < 0 or int(model.jnt_type[jid]) != want:
                    missing.append(f"{b['joint']} ({b['kind']} joint)")
                    continue
                jids.append(jid)
                qadr[i:i + nq] = model.jnt_qposadr[jid] + np.arange(nq)
                if b["kind"] == "ball" and not locked:
                    raise SceneError(f"ball joint `{b['joint']}` has no servo in MuJoCo: "
                                     "run this spec kinematically (itasc_dsl.sim.kinematic)")
                if b["kind"] == "free":
                    robot_free.add(jid)
                    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY,
                                            f"{b['joint']}_target")
                    if bid >= 0 and model.body_mocapid[bid] >= 0:
                        mocap.append((i, int(model.body_mocapid[bid])))
                    elif not locked:
                        print(f"itascc run: warning: free base `{b['joint']}` has no mocap "
                              f"body `{b['joint']}_target` welded to it in {scene}: it "
                              "moves by physics alone", file=sys.stderr)
                continue
            for k in range(nq):
                name = names[i + k]
                jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
                if jid < 0 or int(model.jnt_type[jid]) not in _SCALAR:
                    missing.append(name)
                    continue
                jids.append(jid)
                qadr[i + k] = model.jnt_qposadr[jid]
                aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
                if aid >= 0 and model.actuator_trnid[aid, 0] != jid:
                    raise SceneError(f"actuator `{name}` of scene {scene} does not drive "
                                     f"joint `{name}`")
                if aid < 0:
                    if not locked:
                        no_servo.append(name)
                    continue
                servo_q.append(i + k)
                servo_act.append(aid)
        if missing:
            listed = ", ".join(f"`{m}`" for m in missing[:6]) + (", ..." if len(missing) > 6
                                                                 else "")
            raise SceneError(
                f"scene {scene} lacks {len(missing)} of the controller's {len(names)} joint "
                f"coordinates ({listed}): it is not this spec's robot, or a robot has a "
                "prefix the scene does not use; leave out --scene (and the spec's `scene`) "
                "to generate a scene from the robot files")
        if no_servo:
            raise SceneError(f"scene {scene} has no position actuator named like joint"
                             + ("s " if len(no_servo) > 1 else " ")
                             + ", ".join(f"`{n}`" for n in no_servo[:6])
                             + " (the loop commands each joint through the actuator of its "
                             "name)")
        act = np.array(servo_act, dtype=int)
        lo = model.actuator_ctrlrange[act, 0].copy()
        hi = model.actuator_ctrlrange[act, 1].copy()
        limited = model.actuator_ctrllimited[act].astype(bool)
        lo[~limited], hi[~limited] = -np.inf, np.inf
        for name in robot_joints:  # mimic joints and other joints the controller has not
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid >= 0 and jid not in jids:
                jids.append(jid)
        dofs = sorted({int(model.jnt_dofadr[j]) + d for j in jids
                       for d in range(_ndof(model, j))})
        return cls(qadr, np.array(servo_q, dtype=int), act, lo, hi, mocap,
                   np.array(dofs, dtype=int), robot_free)


def _ndof(model, jid: int) -> int:
    return {mujoco.mjtJoint.mjJNT_FREE: 6, mujoco.mjtJoint.mjJNT_BALL: 3}.get(
        int(model.jnt_type[jid]), 1)
