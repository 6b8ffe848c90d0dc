"""The grasp by direct contact specification (examples/specs/contact_grasp.itasc,
docs/contacts.md): three cartesian chains from frames on the glass's side to fingertip
sites, run in MuJoCo with physics on, and kinematically.

The contact positions are measured in MuJoCo's own terms (site positions in the glass
body's frame, MuJoCo's collision points and contact forces), not from the controller's
outputs. One compile and one MuJoCo run (~10 s) shared by the tests.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from itasc_dsl.pipeline import check_file  # noqa: E402
from itasc_dsl.runtime import load_controller  # noqa: E402
from itasc_dsl.sim.kinematic import integrate  # noqa: E402
from itasc_dsl.sim.loop import run_spec  # noqa: E402
from itasc_dsl.sim.trace import load_state, load_trace  # noqa: E402
from scenarios import contacts  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "examples" / "specs" / "contact_grasp.itasc"
SCENE = ROOT / "specs" / "models" / "pinch_scene.xml"
R_GLASS = 0.034
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"


# ---- the fingertip sites (lwr_sdh.xml) ----------------------------------------------------


def test_tip_sites_on_the_pads_facing_inwards():
    """Each fingertip site lies on its distal capsule's surface, z its outward normal
    there, x along the finger; with the fingers straight they face each other across the
    palm (fingers 1, 2 towards -x, the thumb towards +x, palm frame)."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(MODEL))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    palm = m.body("sdh_palm").id
    Rp, pp = d.xmat[palm].reshape(3, 3), d.xpos[palm]
    for f, side in (("f1", -1), ("f2", -1), ("f3", +1)):
        g = m.geom(f"{f}_distal_geom").id
        radius, half = m.geom_size[g][:2]
        Rg, pg = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g]
        s = m.site(f"{f}_tip").id
        p, R = d.site_xpos[s], d.site_xmat[s].reshape(3, 3)
        local = Rg.T @ (p - pg)  # in the capsule's frame (axis z)
        assert np.hypot(local[0], local[1]) == pytest.approx(radius, abs=1e-12)
        assert abs(local[2]) < half
        radial = Rg @ np.r_[local[:2], 0] / radius
        np.testing.assert_allclose(R[:, 2], radial, atol=1e-12)  # outward normal
        np.testing.assert_allclose(R[:, 0], Rg[:, 2], atol=1e-12)  # along the finger
        np.testing.assert_allclose(Rp.T @ R[:, 2], [side, 0, 0], atol=1e-12)
        # at the height of the pinch site along the fingers
        assert (Rp.T @ (p - pp))[2] == pytest.approx(0.234, abs=1e-12)


def test_tip_sites_mujoco_and_pinocchio_agree():
    """The compiler reads the model with Pinocchio, the simulation with MuJoCo: the tip
    frames agree at random joint positions."""
    import mujoco

    pin = pytest.importorskip("pinocchio")
    m = mujoco.MjModel.from_xml_path(str(MODEL))
    d = mujoco.MjData(m)
    pm = pin.buildModelFromMJCF(str(MODEL))
    pd = pm.createData()
    rng = np.random.default_rng(21)
    for _ in range(5):
        q = np.zeros(pm.nq)
        for j in range(m.njnt):
            lo, hi = m.jnt_range[j]
            v = rng.uniform(lo, hi)
            d.qpos[m.jnt_qposadr[j]] = v
            q[pm.idx_qs[pm.getJointId(m.joint(j).name)]] = v
        mujoco.mj_kinematics(m, d)
        pin.framesForwardKinematics(pm, pd, q)
        for s in contacts.TIPS:
            f = pd.oMf[pm.getFrameId(s)]
            np.testing.assert_allclose(f.translation, d.site(s).xpos, atol=1e-9)
            np.testing.assert_allclose(f.rotation, d.site(s).xmat.reshape(3, 3), atol=1e-9)


# ---- the contact grasp --------------------------------------------------------------------


@pytest.fixture(scope="module")
def targets():
    program, _ = check_file(SPEC)
    return contacts.contact_targets(program, "hold")


@pytest.fixture(scope="module")
def run(tmp_path_factory, targets):
    out = tmp_path_factory.mktemp("contact")
    res = run_spec(SPEC, out, progress=False, figures=False)
    return res, load_trace(res.trace_path), load_state(res.state_path), \
        contacts.measure(out, targets)


def test_the_spec_places_three_contacts_on_the_glass_side(targets):
    """The contact points as written: on the side (r = 0.034 m), fingers 1 and 2 on -x
    5 cm apart, the thumb opposite; normals inward; 1 mm deep in `hold`."""
    assert [t.site for t in targets] == ["f1_tip", "f2_tip", "f3_tip"]
    for t in targets:
        assert np.hypot(*t.point[:2]) == pytest.approx(R_GLASS)
        # inward: the normal points from the point back to the axis
        np.testing.assert_allclose(t.normal, -np.r_[t.point[:2], 0] / R_GLASS, atol=1e-12)
        assert t.depth == pytest.approx(1e-3)
    np.testing.assert_allclose([t.point[2] for t in targets], [0.075, 0.025, 0.05])


@pytest.mark.slow
def test_kinematic_run_puts_the_sites_on_the_points(targets, run):
    """Without physics the tips reach the points (1 mm inside) exactly: MuJoCo's forward
    kinematics of the kinematic run's last `hold` configuration, glass at its default."""
    res, _, _, _ = run
    ctl = load_controller(res.build_dir)
    kt = integrate(ctl, until_phase="lift")
    q = dict(zip(kt.joints, kt.q[-1], strict=True))
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(SCENE))
    qpos = np.zeros(model.nq)
    for j, v in q.items():
        qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)]] = v
    glass = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT,
                                                "glass_free")]
    qpos[glass: glass + 7] = [0.55, 0.20, 0.15, 1, 0, 0, 0]
    tips = contacts.tips_in_object(SCENE, qpos)
    for t in targets:
        np.testing.assert_allclose(tips[t.site], t.point + t.depth * t.normal, atol=2e-5)
    # the pads face the surface (priority 2): each site's z, the pad's outward normal,
    # along the inward surface normal (the glass frame is the world's here)
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    for t in targets:
        z = data.site_xmat[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, t.site)]
        assert z.reshape(3, 3)[:, 2] @ t.normal > np.cos(np.radians(0.1)), t.site


@pytest.mark.slow
def test_physics_tips_reach_the_contact_points(targets, run):
    """In MuJoCo the pads stop on the surface (the glass pushes back): each fingertip
    site is within 0.5 mm of its contact point when the lift starts, and between the
    surface (-0.2 mm outside) and the 1 mm target depth."""
    *_, m = run
    for t in targets:
        p = m["tips_at_lift"][t.site]
        d = (p - t.point) @ t.normal
        tangential = np.linalg.norm((p - t.point) - d * t.normal)
        assert np.linalg.norm(p - t.point) < 5e-4, (t.site, p)
        assert -2e-4 < d < t.depth, (t.site, d)
        assert tangential < 5e-4, (t.site, tangential)
        assert contacts.surface_distance(p) < 2e-4


@pytest.mark.slow
def test_mujoco_contacts_are_at_the_specified_points(targets, run):
    """MuJoCo's collision points of the glass when the lift starts: one per finger pad
    (the distal segments), each within 1 mm of its specified point; nothing else of the
    robot touches the glass."""
    *_, m = run
    cts = m["contacts_at_lift"]
    assert sorted(c["geom"] for c in cts) == ["f1_distal_geom", "f2_distal_geom",
                                             "f3_distal_geom"], cts
    for t in targets:
        (c,) = [c for c in cts if c["geom"].startswith(t.site[:3])]
        assert np.linalg.norm(c["point"] - t.point) < 1e-3, (t.site, c["point"])
        assert 0 < c["penetration_m"] < 1e-3


@pytest.mark.slow
def test_the_grasp_holds_and_lifts_the_glass(run):
    """The lift: >= 8 cm, the glass fixed in the hand over the last 2 s, upright, held by
    the three pads alone (MuJoCo's contact forces at the end carry its weight)."""
    res, tr, st, m = run
    assert m["lift_ok"], m
    assert m["lift_cm"] > 9.0 and m["held_drift_mm"] < 1.0
    assert m["tilt_end_deg"] < 2.0
    assert m["glass_moved_before_lift_mm"] < 2.0
    final = st["final_contacts"]
    others = {c["geom2"] if c["geom1"] == "glass_geom" else c["geom1"] for c in final}
    assert others == {"f1_distal_geom", "f2_distal_geom", "f3_distal_geom"}, final
    total = sum(c["normal_force_n"] for c in final)
    # friction 1.5 on the pads: the normal forces must at least carry the weight / 1.5
    assert total * 1.5 > 0.2 * 9.81, final
    assert st["joint_limit_violations"] == 0


@pytest.mark.slow
def test_hand_joints_used(run):
    """No hand joint has a constraint of its own before the lift; the contacts move the
    six base and distal joints and leave the finger rotations at 0."""
    *_, m = run
    assert m["own_constraints"] == []
    assert sorted(m["used"]) == sorted(["f1_base", "f1_distal", "f2_base", "f2_distal",
                                        "f3_base", "f3_distal"])
    assert m["moved_deg"]["f1_rot"] < 0.5 and m["moved_deg"]["f2_rot"] < 0.5
    rows = m["rows"]["per_phase"]
    assert rows["approach"] == {1: 9, 2: 6} and rows["hold"] == {1: 9, 2: 6}
