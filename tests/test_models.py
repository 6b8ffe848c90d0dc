"""Tests of the robot and scene models (specs/models/*.xml, docs/models.md).

MuJoCo simulates the scene; Pinocchio reads the robot file for the kinematics.  Both
must agree on joints, limits and the forward kinematics of the hand sites.
"""

from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")

MODELS = Path(__file__).parent.parent / "specs" / "models"
ROBOT = MODELS / "lwr_sdh.xml"
SCENE = MODELS / "pinch_scene.xml"

ARM = [f"arm_j{i}" for i in range(1, 8)]
# Joint order of paper eq. (15).
HAND = ["f1_base", "f1_distal", "f2_base", "f2_distal", "f3_base", "f3_distal", "f1_rot", "f2_rot"]
JOINTS = ARM + HAND
SITES = ["pinch", "envelope", "flange"]
BODIES = ["arm_link2", "arm_link4", "arm_link7", "sdh_palm", "f1_distal_link", "f3_distal_link"]

# Initial configuration of specs/pinch_grasp.itasc.
Q_ARM0 = np.deg2rad([0, 50, 0, -70, 0, 60, 0])
Q_HAND0 = np.deg2rad([-90, 0, -90, 0, -90, 0, 0, 0])
GLASS_POS = np.array([0.55, 0.20, 0.15])


@pytest.fixture(scope="module")
def mj_robot():
    return mujoco.MjModel.from_xml_path(str(ROBOT))


@pytest.fixture(scope="module")
def mj_scene():
    return mujoco.MjModel.from_xml_path(str(SCENE))


@pytest.fixture(scope="module")
def pin_robot():
    model = pin.buildModelFromMJCF(str(ROBOT))
    return model, model.createData()


def hinge_names(m):
    return [m.joint(i).name for i in range(m.njnt) if m.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]


def set_q(m, d, names, values):
    for n, v in zip(names, values, strict=True):
        d.qpos[m.joint(n).qposadr[0]] = v


def initial_data(m):
    d = mujoco.MjData(m)
    set_q(m, d, ARM + HAND, np.r_[Q_ARM0, Q_HAND0])
    mujoco.mj_forward(m, d)
    return d


def random_q(m, rng):
    """Random configuration (dict name -> value) inside the joint ranges."""
    return {n: rng.uniform(*m.jnt_range[m.joint(n).id]) for n in JOINTS}


# ---------------------------------------------------------------- loading and names


def test_files_load(mj_robot, mj_scene, pin_robot):
    model, _ = pin_robot
    assert mj_robot.nq == 15 and mj_robot.nv == 15
    assert model.nq == 15 and model.nv == 15
    assert mj_scene.nq == 15 + 7  # robot + glass free joint
    assert mj_scene.joint("glass_free").type == mujoco.mjtJoint.mjJNT_FREE
    assert mj_scene.body("glass").id > 0
    assert mj_scene.camera("overview").id >= 0


def test_joint_names_and_ranges_agree(mj_robot, mj_scene, pin_robot):
    model, _ = pin_robot
    assert sorted(hinge_names(mj_robot)) == sorted(JOINTS)
    assert sorted(hinge_names(mj_scene)) == sorted(JOINTS)
    assert sorted(model.names[1:]) == sorted(JOINTS)
    for name in JOINTS:
        j = mj_robot.joint(name)
        assert mj_robot.jnt_limited[j.id], name
        lo, hi = mj_robot.jnt_range[j.id]
        assert lo < 0 < hi, name
        jid = model.getJointId(name)
        idx = model.joints[jid].idx_q
        assert model.lowerPositionLimit[idx] == pytest.approx(lo, abs=1e-12), name
        assert model.upperPositionLimit[idx] == pytest.approx(hi, abs=1e-12), name
        # same ranges in the scene (the robot is included unchanged)
        assert np.allclose(mj_scene.jnt_range[mj_scene.joint(name).id], (lo, hi))
    # base joints must reach the open hand exactly (-pi/2) and the pinch pose (0)
    for name in ("f1_base", "f2_base", "f3_base"):
        lo, hi = mj_robot.jnt_range[mj_robot.joint(name).id]
        assert lo < -np.pi / 2 and hi > 0


def test_actuators(mj_scene):
    for name in JOINTS:
        a = mj_scene.actuator(name)
        assert mj_scene.actuator_trnid[a.id, 0] == mj_scene.joint(name).id
        assert np.allclose(
            mj_scene.actuator_ctrlrange[a.id], mj_scene.jnt_range[mj_scene.joint(name).id]
        )
        assert mj_scene.actuator_gainprm[a.id, 0] > 0  # kp


def test_velocity_limits_in_custom_section(mj_robot, mj_scene):
    for m in (mj_robot, mj_scene):
        for name in JOINTS:
            v = m.numeric(f"itasc/velocity_limit/{name}").data
            assert v.shape == (1,) and 0.1 < v[0] < 10.0, name
    # LWR4+ data sheet, deg/s
    lwr = np.deg2rad([110, 110, 128, 128, 204, 184, 184])
    got = [mj_robot.numeric(f"itasc/velocity_limit/{n}").data[0] for n in ARM]
    assert np.allclose(got, lwr, atol=1e-3)


def test_sites_are_op_frames_on_the_palm(pin_robot):
    model, _ = pin_robot
    for s in SITES:
        assert model.existFrame(s), s
        f = model.frames[model.getFrameId(s)]
        assert f.type == pin.FrameType.OP_FRAME, s
        assert model.names[f.parentJoint] == "arm_j7", s


# ---------------------------------------------------------------- kinematics


def mj_pose(m, d, kind, name):
    if kind == "site":
        return d.site(name).xpos.copy(), d.site(name).xmat.reshape(3, 3).copy()
    return d.body(name).xpos.copy(), d.body(name).xmat.reshape(3, 3).copy()


def test_fk_agrees_mujoco_pinocchio(mj_robot, pin_robot):
    model, data = pin_robot
    d = mujoco.MjData(mj_robot)
    rng = np.random.default_rng(1234)
    for _ in range(20):
        qd = random_q(mj_robot, rng)
        set_q(mj_robot, d, qd.keys(), qd.values())
        mujoco.mj_kinematics(mj_robot, d)
        q = np.zeros(model.nq)
        for n, v in qd.items():
            q[model.joints[model.getJointId(n)].idx_q] = v
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        for kind, names in (("site", SITES), ("body", BODIES)):
            for name in names:
                p, R = mj_pose(mj_robot, d, kind, name)
                oMf = data.oMf[model.getFrameId(name)]
                assert np.allclose(oMf.translation, p, atol=1e-9), name
                assert np.allclose(oMf.rotation, R, atol=1e-9), name


def test_sites_fixed_to_palm(mj_robot):
    d = mujoco.MjData(mj_robot)
    rng = np.random.default_rng(7)
    set_q(mj_robot, d, ARM, Q_ARM0)
    mujoco.mj_kinematics(mj_robot, d)
    ref = {s: mj_pose(mj_robot, d, "site", s) for s in SITES}
    for _ in range(10):
        set_q(
            mj_robot,
            d,
            HAND,
            [rng.uniform(*mj_robot.jnt_range[mj_robot.joint(n).id]) for n in HAND],
        )
        mujoco.mj_kinematics(mj_robot, d)
        for s in SITES:
            p, R = mj_pose(mj_robot, d, "site", s)
            assert np.allclose(p, ref[s][0], atol=1e-12) and np.allclose(R, ref[s][1], atol=1e-12)


def test_site_orientation_and_pinch_geometry(mj_robot):
    """pinch: z along the fingers at base 0, x from the thumb towards fingers 1 and 2,
    midway between the fingertip pads; the gap between the straight inner surfaces of
    the thumb and of fingers 1+2 is the design glass diameter 0.066 m."""
    d = mujoco.MjData(mj_robot)
    rng = np.random.default_rng(3)
    set_q(mj_robot, d, ARM, [rng.uniform(-1, 1) for _ in ARM])  # any arm pose; hand at 0
    mujoco.mj_kinematics(mj_robot, d)
    p, R = mj_pose(mj_robot, d, "site", "pinch")
    pe, Re = mj_pose(mj_robot, d, "site", "envelope")
    assert np.allclose(R, Re)
    assert np.allclose(np.cross(R[:, 2], R[:, 0]), R[:, 1])  # y = z x x
    tips = {}
    for f in ("f1", "f2", "f3"):
        g = mj_robot.geom(f"{f}_distal_geom")
        bp, bR = mj_pose(mj_robot, d, "body", f"{f}_distal_link")
        # along the finger (z of the distal link) == approach axis at base/distal 0
        assert np.allclose(bR[:, 2], R[:, 2], atol=1e-12)
        local = R.T @ (bp - p)
        tips[f] = (local, mj_robot.geom_size[g.id][0])
    # thumb at -x, fingers 1 and 2 at +x; inner surfaces 2 * 0.033 apart
    (l1, r1), (l2, _r2), (l3, r3) = tips["f1"], tips["f2"], tips["f3"]
    assert l1[0] > 0 and l2[0] > 0 and l3[0] < 0
    assert (l1[0] - r1) - (l3[0] + r3) == pytest.approx(0.066, abs=1e-9)
    assert l1[0] == pytest.approx(-l3[0]) and l1[1] == pytest.approx(-l2[1])
    # pinch site lies within the distal segments (between pad and tip)
    assert -0.0685 < l1[2] < -0.01


# ---------------------------------------------------------------- scene and physics


def penetrating_contacts(m, d, tol=1e-3):
    bad = []
    for c in d.contact[: d.ncon]:
        names = {m.geom(c.geom1).name, m.geom(c.geom2).name}
        if names == {"glass_geom", "table_top"}:
            continue
        if c.dist < -tol:
            bad.append((sorted(names), c.dist))
    return bad


def test_initial_pose_collision_free(mj_scene):
    d = initial_data(mj_scene)
    assert penetrating_contacts(mj_scene, d) == []
    # glass at its default pose, hand above and away from it
    assert np.allclose(d.body("glass").xpos, GLASS_POS)
    p = d.site("pinch").xpos
    assert p[2] > GLASS_POS[2] + 0.15 + 0.1
    assert np.hypot(*(p[:2] - GLASS_POS[:2])) > 0.15


def test_hold_initial_pose(mj_scene):
    m = mj_scene
    d = initial_data(m)
    targets = np.r_[Q_ARM0, Q_HAND0]
    for n, v in zip(ARM + HAND, targets, strict=True):
        d.ctrl[m.actuator(n).id] = v
    steps = int(round(1.0 / m.opt.timestep))
    for _ in range(steps):
        mujoco.mj_step(m, d)
    for n, v in zip(ARM + HAND, targets, strict=True):
        assert abs(d.qpos[m.joint(n).qposadr[0]] - v) < 0.05, n
    # the glass still stands where it was
    gp = d.body("glass").xpos
    gz = d.body("glass").xmat.reshape(3, 3)[:, 2]
    assert np.allclose(gp, GLASS_POS, atol=2e-3)
    assert gz[2] > np.cos(np.deg2rad(1.0))


def test_masses_agree(mj_robot, pin_robot):
    model, data = pin_robot
    moving_mj = mj_robot.body_subtreemass[mj_robot.body("arm_link1").id]
    moving_pin = sum(model.inertias[i].mass for i in range(1, model.njoints))
    assert moving_pin == pytest.approx(moving_mj, rel=1e-12)
    assert moving_mj == pytest.approx(14.0 + 1.95)
    # gravity torques agree at a random configuration (inertial frames parsed alike)
    rng = np.random.default_rng(5)
    qd = random_q(mj_robot, rng)
    d = mujoco.MjData(mj_robot)
    set_q(mj_robot, d, qd.keys(), qd.values())
    mujoco.mj_forward(mj_robot, d)
    q = np.zeros(model.nq)
    for n, v in qd.items():
        q[model.joints[model.getJointId(n)].idx_q] = v
    g = pin.computeGeneralizedGravity(model, data, q)
    for n in JOINTS:
        j = mj_robot.joint(n)
        idx = model.joints[model.getJointId(n)].idx_v
        assert g[idx] == pytest.approx(d.qfrc_bias[j.dofadr[0]], abs=1e-9), n
