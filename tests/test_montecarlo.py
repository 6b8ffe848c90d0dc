"""The Monte Carlo harness (tests/montecarlo.py, `make montecarlo`), without simulating.

The long run itself is not part of the suite. Checked here: the scene copy puts the
glass where the run says (MuJoCo's own body pose and free-joint state, independent of
the regex that writes it), the poses are seeded, inside the stated box and on the table,
and a failed
run gets the cause its numbers imply.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from montecarlo import LIFT_M, NOMINAL, failure_cause, sample_poses, scene_with_glass


@pytest.mark.parametrize("pose", [(0.62, 0.13, 0.15, 2.5), (0.48, 0.29, 0.15, -1.0)])
def test_scene_copy_moves_the_glass(tmp_path, pose):
    mujoco = pytest.importorskip("mujoco")
    x, y, z, yaw = pose
    model = mujoco.MjModel.from_xml_path(str(scene_with_glass(tmp_path, x, y, z, yaw)))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    body = model.body("glass").id
    np.testing.assert_allclose(data.xpos[body], [x, y, z], atol=1e-12)
    quat = data.xquat[body]  # w x y z, a rotation about the world z axis by yaw
    np.testing.assert_allclose(abs(quat @ [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]), 1,
                               atol=1e-12)
    jnt = model.joint("glass_free")
    np.testing.assert_allclose(data.qpos[jnt.qposadr[0]:jnt.qposadr[0] + 3], [x, y, z],
                               atol=1e-12)


def test_poses_are_seeded_and_in_the_box():
    a, b = sample_poses(50, 3, 0.1, 0.08), sample_poses(50, 3, 0.1, 0.08)
    assert a == b and a != sample_poses(50, 4, 0.1, 0.08)
    p = np.array(a)
    assert np.all(np.abs(p[:, 0] - NOMINAL[0]) <= 0.1)
    assert np.all(np.abs(p[:, 1] - NOMINAL[1]) <= 0.08)
    assert np.all(p[:, 2] == NOMINAL[2])
    assert np.all(np.abs(p[:, 3]) <= math.pi)


def test_poses_keep_the_glass_on_the_table():
    """A box wider than the table: every pose's glass footprint (its geom's radius) lies
    on the table top as MuJoCo places it (the geoms' world poses and sizes), and inside
    the box."""
    mujoco = pytest.importorskip("mujoco")
    from montecarlo import SCENE

    model = mujoco.MjModel.from_xml_path(str(SCENE))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    top = model.geom("table_top").id
    centre, half = data.geom_xpos[top][:2], model.geom_size[top][:2]
    radius = model.geom_size[model.geom("glass_geom").id][0]
    poses = np.array(sample_poses(300, 5, 0.9, 0.9))
    assert len(poses) == 300
    assert np.all(np.abs(poses[:, 0] - centre[0]) + radius <= half[0] + 1e-12)
    assert np.all(np.abs(poses[:, 1] - centre[1]) + radius <= half[1] + 1e-12)
    assert np.all(np.abs(poses[:, :2] - NOMINAL[:2]) <= 0.9)
    # and the box is filled up to the table's edges, not only its middle
    assert poses[:, 1].max() > centre[1] + half[1] - radius - 0.05


def _run(**kw):
    r = {"success": False, "final_phase": "lift", "glass_min_z_m": NOMINAL[2] - 1e-4,
         "glass_moved_m": 1e-3, "lift_max_m": 0.0995, "lift_end_m": 0.0994}
    r.update(kw)
    return r


@pytest.mark.parametrize("kw, cause", [
    ({"success": True}, None),
    ({"glass_min_z_m": 0.05}, "glass tipped over before the lift"),
    ({"glass_moved_m": 0.05}, "glass pushed > 2 cm before the lift"),
    ({"final_phase": "close", "lift_max_m": None}, "lift not reached (stopped in close)"),
    ({"lift_max_m": LIFT_M / 2}, "glass not lifted (slipped from the grip)"),
    ({"lift_end_m": 0.01}, "glass dropped during the lift"),
    ({}, "hand off the glass axis at the end"),
])
def test_failure_cause(kw, cause):
    assert failure_cause(_run(**kw)) == cause
