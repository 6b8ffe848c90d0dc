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
from vocab_helpers import ARM, EXAMPLES, ArmOracle, build, closed_loop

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
