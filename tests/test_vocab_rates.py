"""Issue 14, items 4 and 9: velocity-level constraints and vector parameters
(examples/specs/speed_limits.itasc).

Oracles: MuJoCo's site Jacobian for the tool's Cartesian velocity J qdot (independent of
the controller's own A = dy/dq), the polyhedron's guarantee |v| <= cap (and how close to
the cap it lets the speed come), and the commanded joint rate itself."""

from __future__ import annotations

import numpy as np
import pytest
from cli_helpers import itascc
from vocab_helpers import ARM, EXAMPLES, ArmOracle, build, closed_loop

SPEC = EXAMPLES / "speed_limits.itasc"
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ctl(tmp_path_factory):
    return build(SPEC, tmp_path_factory.mktemp("rates"))


def test_the_manifest_names_the_vector_parameters(ctl):
    assert ctl.manifest["parameter_names"] == ["point[0]", "point[1]", "point[2]",
                                               "glide[0]", "glide[1]", "glide[2]"]
    assert ctl.manifest["constraints"][-1]["name"] == "limits: speed place.(x, y, z)"
    assert ctl.manifest["constraints"][-1]["rows"] == 42


def test_speed_cap_rate_band_and_joint_rate_hold_against_mujoco(ctl):
    oracle = ArmOracle(ctl.joint_names)
    h = 2e-3
    point = [0.35, 0.25, 0.75]
    run = closed_loop(ctl, 2500, h, p=point + [0, -0.04, 0.02])
    assert set(run.status) <= {0, 1}
    speeds, vz = [], []
    for q, qd in zip(run.q, run.qdot, strict=True):
        v = (oracle.site_jacobian("flange", q) @ qd)[:3]
        speeds.append(np.linalg.norm(v))
        vz.append(v[2])
    speeds, vz = np.array(speeds), np.array(vz)
    assert speeds.max() <= 0.2 * (1 + 1e-9)  # the polyhedron lies inside the ball
    assert speeds.max() >= 0.2 * 0.934  # and lets the speed reach v cos(theta)
    # the rate band, priority 1 (met band rows are widened by FIX_TOL = 1e-9, docs/abi.md)
    assert np.abs(vz).max() <= 0.1 + 2e-9
    reach = run.phase == 0
    j7 = ctl.joint_names.index("arm_j7")
    # the joint rate target of priority 3, met once the goal's level leaves it free
    assert np.sum(np.abs(run.qdot[reach, j7] - np.radians(30)) < 1e-6) > 100
    # the goal point (a runtime vector parameter) is reached, then the phase changes
    first_sweep = int(np.argmax(run.phase == 1))
    assert first_sweep > 0
    y = run.y[first_sweep, [ctl.output_names.index(f"place.{c}") for c in "xyz"]]
    np.testing.assert_allclose(y, point, atol=2e-3)


def test_a_twist_parameter_sets_the_velocity(ctl):
    oracle = ArmOracle(ctl.joint_names)
    ctl.reset()
    ctl.set_phase("sweep", 0.0)
    glide = np.array([0.03, 0.02, -0.01])
    run = closed_loop(ctl, 200, 2e-3, p=[0.35, 0.25, 0.75, *glide])
    assert set(run.status) == {0}
    for q, qd in zip(run.q[::20], run.qdot[::20], strict=True):
        # up to the cascade's regularisation, EPS / sigma^2 relative (docs/abi.md)
        np.testing.assert_allclose((oracle.site_jacobian("flange", q) @ qd)[:3], glide,
                                   rtol=1e-4)


def test_misuse_is_located(tmp_path):
    text = SPEC.read_text().replace("../../benchmarks/models/lwr_arm.xml", str(ARM))
    text += ("constraint g: rate place.z -> 0.1 m/s gain 2\n"
             "constraint u: rate place.z in [-1, 1] m\n"
             "constraint s: speed place.(x, y, z) >= 0.1 m/s\n"
             "constraint n: speed place -> 0\n"
             "constraint t: rate place.z -> ramp 0 to 1 over 1 s\n")
    spec = tmp_path / "bad.itasc"
    spec.write_text(text)
    run = itascc("check", str(spec))
    assert run.code == 1
    assert "a rate constraint has no gain: it bounds the rate itself" in run.err
    assert "a rate band must be a velocity (m/s), not a length (m)" in run.err
    assert "a speed is capped from above: `speed REF <= v`" in run.err
    assert "a speed is capped (`speed REF <= v`), not set" in run.err
    assert "a rate target is a velocity (`rate c.x -> 0.1 m/s`), not a trajectory" in run.err
