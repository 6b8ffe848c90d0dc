"""Issue 14, item 1: vector constraints and 6-D pose goals (examples/specs/pose_goal.itasc).

A `pose` chain (position and rotation vector) driven to zero in one line, with a gain per
coordinate, from a start where the Euler angles of a cartesian chain between the same
frames are at their gimbal lock (beta = 90 deg). Oracles: MuJoCo for the tool's pose (the
geodesic angle to the goal from its rotation matrix), the first-order law per coordinate,
and SciPy's rotation vector for the log map."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from cli_helpers import itascc
from scipy.spatial.transform import Rotation
from vocab_helpers import ARM, EXAMPLES, ArmOracle, build, closed_loop, rotation_angle

Q0 = np.radians([0, 30, 0, -90, 0, 60, 0])


def _spec(goal_p, goal_quat) -> str:
    p = ", ".join(repr(float(v)) for v in goal_p)
    w = ", ".join(repr(float(v)) for v in goal_quat)
    return f"""task pose_lock
robot lwr from "{ARM}" {{
    group arm = arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7
    initial arm = [0, 30, 0, -90, 0, 60, 0] deg
}}
frame goal on world at [{p}] m quat [{w}]
frame tool on lwr site flange
chain err: pose goal -> tool
chain euler: cartesian goal -> tool
constraint reach: err -> 0 gain [2, 2, 2, 1, 1, 1] 1/s
"""


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    oracle = ArmOracle([f"arm_j{k}" for k in range(1, 8)])
    p0, R0 = oracle.site("flange", Q0)
    # the goal: 5 cm away and turned so that R_goal' R_tool = Ry(90 deg) at the start
    R_goal = R0 @ Rotation.from_euler("y", -90, degrees=True).as_matrix()
    x, y, z, w = Rotation.from_matrix(R_goal).as_quat()
    goal_p = p0 + np.array([0.05, -0.04, 0.03])
    ctl = build("pose_lock.itasc", tmp_path_factory.mktemp("pose"),
                _spec(goal_p, (w, x, y, z)))
    return ctl, oracle, goal_p, R_goal


@pytest.mark.slow
def test_pose_goal_from_a_gimbal_lock_converges_first_order(case):
    ctl, oracle, goal_p, R_goal = case
    names = ctl.output_names
    beta = names.index("euler.beta")
    err = [names.index(f"err.{c}") for c in ("x", "y", "z", "rx", "ry", "rz")]
    h, steps = 1e-3, 3000
    run = closed_loop(ctl, steps, h)
    assert set(run.status) == {0}
    assert run.y[0, beta] == pytest.approx(np.pi / 2, abs=1e-7)  # Euler at their lock
    e = run.y[:, err]
    k = np.arange(steps)[:, None]
    law = e[0] * (1 - np.array([2, 2, 2, 1, 1, 1]) * h) ** k
    # the six coordinates follow their own first-order laws (to the step's second order)
    assert np.max(np.abs(e - law)) < 1e-4 * np.max(np.abs(e[0]))
    # MuJoCo: the geodesic angle to the goal is |r| and decays as exp(-t)
    for i in (0, 1000, 2999):
        p, R = oracle.site("flange", run.q[i])
        angle = rotation_angle(R_goal.T @ R)
        assert angle == pytest.approx(np.linalg.norm(e[i, 3:]), abs=1e-9)
        assert angle == pytest.approx(np.pi / 2 * (1 - h) ** i, rel=1e-3)
        np.testing.assert_allclose(R_goal.T @ (p - goal_p), e[i, :3], atol=1e-12)
    assert np.linalg.norm(e[-1, 3:]) < np.pi / 2 * np.exp(-2.9)


def test_rotation_vector_matches_scipy_and_its_derivative_is_finite():
    from itasc_dsl.symbolic.features import rotation_matrix, rotation_vector

    R = ca.SX.sym("R", 3, 3)
    r = rotation_vector(R)
    f = ca.Function("f", [R], [r, ca.jacobian(r, ca.vec(R))])
    rng = np.random.default_rng(1)
    for angle in (0.0, 1e-9, 1e-4, 0.01, 0.5, 1.5, 2.6, 2.75, 3.0, np.pi - 1e-7):
        for _ in range(10):
            a = rng.normal(size=3)
            a /= np.linalg.norm(a)
            Rm = Rotation.from_rotvec(angle * a).as_matrix()
            val, jac = f(Rm)
            np.testing.assert_allclose(np.array(val).ravel(), angle * a, atol=1e-12)
            assert np.all(np.isfinite(np.array(jac)))
    v = ca.SX.sym("v", 3)
    back = ca.Function("b", [v], [rotation_vector(rotation_matrix(v))])
    for rv in ([0, 0, 0], [1e-6, 0, 0], [0.3, -1.2, 0.5], [0, 2.9, 0.4]):
        np.testing.assert_allclose(np.array(back(rv)).ravel(), rv, atol=1e-12)


def test_vector_constraint_misuse_is_located(tmp_path):
    text = (EXAMPLES / "pose_goal.itasc").read_text().replace(
        "../../benchmarks/models/lwr_arm.xml", str(ARM))
    text += ("constraint few: err -> [0, 0] gain 1\n"
             "constraint gains: err -> 0 gain [1, 2]\n"
             "constraint nope: place.(x, w) -> 0\n"
             "constraint twice: place.(x, x) -> 0\n"
             "constraint notchain: q.(arm_j1) -> 0\n")
    spec = tmp_path / "bad.itasc"
    spec.write_text(text)
    run = itascc("check", str(spec))
    assert run.code == 1
    assert "a target must have 6 values, got 2" in run.err
    assert "a gain must have 6 values, got 2" in run.err
    assert "chain `place` has no coordinate `w`" in run.err
    assert "coordinate `x` is named twice" in run.err
    assert "`q.(arm_j1)`: `NAME.(a, b, ...)` picks coordinates of a chain" in run.err
