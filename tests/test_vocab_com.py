"""Issue 14, item 10: the centre of mass as an output (examples/specs/centre_of_mass.itasc).

Oracle: MuJoCo, which reads the same file independently: the robot's centre of mass is
its root body's subtree_com and its Jacobian mj_jacSubtreeCom; a group's is the
mass-weighted mean of the bodies' xipos. (Pinocchio's own MJCF reader drops the root
body's pose, which model/robot.py works around, so it is no oracle for this file.)"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from cli_helpers import itascc
from vocab_helpers import ARM, EXAMPLES, ROOT, ArmOracle, build, closed_loop

SPEC = EXAMPLES / "centre_of_mass.itasc"
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ctl(tmp_path_factory):
    return build(SPEC, tmp_path_factory.mktemp("com"))


def test_centres_of_mass_and_their_jacobian_match_mujoco(ctl):
    o = ArmOracle(ctl.joint_names)
    root = mujoco.mj_name2id(o.model, mujoco.mjtObj.mjOBJ_BODY, "lwr_base")
    fore = [mujoco.mj_name2id(o.model, mujoco.mjtObj.mjOBJ_BODY, f"arm_link{k}")
            for k in (4, 5, 6, 7)]
    at = {c: [ctl.output_names.index(f"{c}.{a}") for a in "xyz"] for c in ("balance", "lower")}
    rng = np.random.default_rng(4)
    q0 = np.array(ctl.manifest["extra"]["initial_configuration"])
    for _ in range(5):
        q = q0 + rng.uniform(-0.5, 0.5, q0.size)
        y, dy = ctl.outputs(q)
        o.at(q)
        np.testing.assert_allclose(y[at["balance"]], o.data.subtree_com[root], atol=1e-12)
        m = o.model.body_mass[fore]
        np.testing.assert_allclose(y[at["lower"]], m @ o.data.xipos[fore] / m.sum(),
                                   atol=1e-12)
        jac = np.zeros((3, o.model.nv))
        mujoco.mj_jacSubtreeCom(o.model, o.data, jac, root)
        np.testing.assert_allclose(dy[at["balance"]], jac[:, o.dof], atol=1e-12)


def test_the_centre_of_mass_follows_its_first_order_law(ctl):
    h = 1e-3
    r = closed_loop(ctl, 3000, h)
    assert set(r.status) <= {0, 1}
    xy = r.y[:, [ctl.output_names.index("balance.x"), ctl.output_names.index("balance.y")]]
    k = np.arange(3000)[:, None]
    law = np.array([0.03, 0.0]) + (xy[0] - [0.03, 0.0]) * (1 - 2 * h) ** k
    assert abs(xy[0, 0] - 0.03) > 0.04
    assert np.max(np.abs(xy - law)) < 1e-4 * abs(xy[0, 0] - 0.03)
    assert r.y[:, ctl.output_names.index("lower.z")].min() >= 0.8 - 1e-9


def test_misuse_is_located(tmp_path):
    text = SPEC.read_text().replace("../../benchmarks/models/lwr_arm.xml", str(ARM))
    text += ("frame shifted on lwr com at [0, 0, 1] m\n"
             "frame nogroup on lwr com elbow\n")
    spec = tmp_path / "bad.itasc"
    spec.write_text(text)
    run = itascc("check", str(spec))
    assert run.code == 1
    assert "a centre-of-mass frame has no offset" in run.err
    assert "unknown joint or group `elbow`" in run.err


ROVER = ROOT / "examples" / "specs" / "models" / "rover_arm.urdf"


def _com_function(tmp_path, robot_line: str):
    """The lowered centre of mass of the rover arm as a CasADi function of q, and its
    joint names (no C: the readers and the kinematics are under test)."""
    import casadi as ca

    from itasc_dsl.pipeline import Pipeline

    spec = tmp_path / "rover_com.itasc"
    spec.write_text(f"task rover_com\n{robot_line}\nframe c on rover com\n"
                    "chain cc: cartesian world -> c\n"
                    "constraint hold_c: cc.(x, y, z) -> [0, 0, 0] m\n")
    pipe = Pipeline()
    problem = pipe.lower(pipe.check_file(spec).program)
    at = [problem.output_names.index(f"cc.{a}") for a in "xyz"]
    return ca.Function("com", [problem.q], [problem.y[at]]), problem.joint_names


def test_urdf_centre_of_mass_matches_pinocchio(tmp_path):
    """The URDF reader's link masses (model/urdf.py) through the symbolic kinematics equal
    Pinocchio's centerOfMass (its own URDF reader) at random configurations, the mimic
    finger included. Pinocchio's leaves out the links fixed to the base (its universe's
    inertia, which it reads too): they are added back from that inertia."""
    import pinocchio as pin

    com, names = _com_function(tmp_path, f'robot rover from "{ROVER}"')
    model = pin.buildModelFromUrdf(str(ROVER))
    data = model.createData()
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = rng.uniform(-0.8, 0.8, len(names))
        qp = pin.neutral(model)
        for jid in range(1, model.njoints):
            name = model.names[jid]
            v = q[names.index(name)] if name in names else q[names.index("finger")]
            qp[model.joints[jid].idx_q] = v  # the mimic finger: multiplier 1, offset 0
        moving = pin.centerOfMass(model, data, qp)
        fixed = model.inertias[0]
        m_moving = sum(model.inertias[j].mass for j in range(1, model.njoints))
        expected = ((m_moving * moving + fixed.mass * fixed.lever)
                    / (m_moving + fixed.mass))
        np.testing.assert_allclose(np.array(com(q)).ravel(), expected, atol=1e-12)


def test_a_base_carries_the_centre_of_mass(tmp_path):
    """On a diff-drive base (model/tree.with_base shifts the bodies' joints), the centre
    of mass at base pose (x, y, yaw) is Rz(yaw) c + (x, y, 0), c the fixed robot's."""
    fixed, names = _com_function(tmp_path, f'robot rover from "{ROVER}"')
    moving, mnames = _com_function(
        tmp_path, f'robot rover from "{ROVER}" {{\n    base diff_drive\n}}')
    rng = np.random.default_rng(8)
    for _ in range(3):
        q = rng.uniform(-0.8, 0.8, len(names))
        x, y, yaw = 0.7, -0.3, 1.1
        qm = np.array([{"rover_x": x, "rover_y": y, "rover_yaw": yaw}.get(n, 0.0)
                       if n not in names else q[names.index(n)] for n in mnames])
        c = np.array(fixed(q)).ravel()
        Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0],
                       [0, 0, 1]])
        np.testing.assert_allclose(np.array(moving(qm)).ravel(),
                                   Rz @ c + [x, y, 0], atol=1e-12)


def test_masses_left_to_the_geoms_are_refused_by_name(tmp_path):
    """An MJCF body without `<inertial>` has the mass MuJoCo computes from its geoms, which
    the reader does not: the checker says so instead of leaving the body out; a sensor
    cannot sit at a centre of mass."""
    model = tmp_path / "geoms.xml"
    model.write_text('<mujoco><worldbody><body name="b"><joint name="j" axis="0 0 1"/>'
                     '<geom type="sphere" size="0.1"/></body></worldbody></mujoco>')
    spec = tmp_path / "geoms.itasc"
    spec.write_text(f'task geoms\nrobot r from "{model}"\nframe c on r com\n')
    run = itascc("check", str(spec))
    assert run.code == 1
    assert "needs the mass of `b`, which its file leaves to be computed from the geoms" \
        in run.err
    text = SPEC.read_text().replace("../../benchmarks/models/lwr_arm.xml", str(ARM))
    text += ("object box at [0.5, 0, 0.3] m\n"
             "uncertain box: x {\n    prior 0.5 m sigma 1 cm\n}\n"
             "sensor eye: pose of box in cm noise 1 mm rate 30 Hz\n")
    spec.write_text(text)
    run = itascc("check", str(spec))
    assert run.code == 1, run.err
    assert "frame `cm` is at a centre of mass, which carries no sensor" in run.err
