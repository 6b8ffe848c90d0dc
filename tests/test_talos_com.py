"""A humanoid on a free base (issue 15, item 5; docs/robots.md, "A humanoid"):
examples/specs/talos_com.itasc, the TALOS of example-robot-data with both feet held, its
centre of mass kept over the support and the right hand reaching a point the arm alone
cannot reach, run kinematically through the generated C. Pinocchio is the oracle: its own
URDF reader, forward kinematics and centerOfMass on every configuration of the run.
Skips without example-robot-data (the `robots` extra)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "examples" / "specs" / "talos_com.itasc"


def _talos_dir() -> Path | None:
    for p in sys.path:
        d = Path(p) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / "talos_data"
        if d.is_dir():
            return d
    return None


TALOS = _talos_dir()
# the support polygon of the spec's comment: the convex hull of the two soles' 0.21 m x
# 0.13 m collision boxes at the half-sitting configuration (x, y in the world, m)
SUPPORT_X = (-0.114, 0.096)
SUPPORT_Y = (-0.150, 0.150)
TARGET = np.array([0.45, -0.35, 0.55])


def _pinocchio_q(model, names: list[str], qs: np.ndarray) -> np.ndarray:
    """Our q (x y z qw qx qy qz, then the joints in the manifest's order) -> Pinocchio's
    (x y z qx qy qz qw, its own joint order)."""
    q = np.zeros(model.nq)
    b = names.index("talos_x")
    q[0:3] = qs[b:b + 3]
    w, x, y, z = qs[b + 3:b + 7]
    q[3:7] = [x, y, z, w]
    for j in range(2, model.njoints):  # 0 the universe, 1 the free flyer
        q[model.joints[j].idx_q] = qs[names.index(model.names[j])]
    return q


@pytest.mark.slow
@pytest.mark.skipif(TALOS is None, reason="example-robot-data (the `robots` extra) absent")
def test_talos_reaches_with_feet_fixed_and_com_over_the_support(tmp_path):
    from itasc_dsl.pipeline import Pipeline
    from itasc_dsl.runtime import load_controller
    from itasc_dsl.sim.kinematic import integrate

    Pipeline({}).compile_file(SPEC, tmp_path)
    ctl = load_controller(tmp_path)
    tr = integrate(ctl, duration=12.0)  # 1 kHz, q moved by the controller's integrate
    assert (tr.status == 0).all()  # OK at every step: feet and balance met, no relaxation
    names = list(ctl.joint_names)
    assert len(names) == 39 and len(tr.qdot[0]) == 27  # NQ 39; NV 27 (head, left arm locked)

    model = pin.buildModelFromUrdf(str(TALOS / "robots" / "talos_reduced.urdf"),
                                   pin.JointModelFreeFlyer())
    data = model.createData()
    feet = [model.getFrameId(f) for f in ("left_sole_link", "right_sole_link")]
    hand = model.getFrameId("gripper_right_base_link")
    start = None
    foot_moved = foot_turned = 0.0
    com = np.empty((len(tr.q), 3))
    for k, qs in enumerate(tr.q):
        q = _pinocchio_q(model, names, qs)
        pin.framesForwardKinematics(model, data, q)
        poses = [data.oMf[f].copy() for f in feet]
        if start is None:
            start = poses
        for a, b in zip(poses, start, strict=True):
            foot_moved = max(foot_moved, np.linalg.norm(a.translation - b.translation))
            foot_turned = max(foot_turned, np.linalg.norm(pin.log3(b.rotation.T @ a.rotation)))
        com[k] = pin.centerOfMass(model, data, q)
    # the hand at the target (gain 1 1/s for 12 s: e(0) = 0.42 m times exp(-12) = 2.6 um)
    assert np.linalg.norm(data.oMf[hand].translation - TARGET) < 1e-5
    assert foot_moved < 1e-6 and foot_turned < 1e-6
    # the centre of mass inside the support at every step, and inside the spec's band
    # (x in [-0.06, 0.04] m, y in [-0.05, 0.05] m) to the first-order band law's O(h)
    assert SUPPORT_X[0] < com[:, 0].min() and com[:, 0].max() < SUPPORT_X[1]
    assert SUPPORT_Y[0] < com[:, 1].min() and com[:, 1].max() < SUPPORT_Y[1]
    assert -0.06 - 1e-6 < com[:, 0].min() and com[:, 0].max() < 0.04 + 1e-6
    assert -0.05 - 1e-6 < com[:, 1].min() and com[:, 1].max() < 0.05 + 1e-6
    # the band mattered: the reach pushed the centre of mass onto it (forward and right)
    assert com[:, 0].max() > 0.04 - 1e-4 and com[:, 1].min() < -0.05 + 1e-4
    # and the legs and the torso moved (the base lowered: a crouch)
    assert tr.q[-1, names.index("talos_z")] < tr.q[0, names.index("talos_z")] - 0.05
