"""Issue 14, item 7: joint-limit avoidance in one line and Yoshikawa's manipulability
(examples/specs/limit_avoidance.itasc).

Oracles: the band's first-order law written out for the joint that starts inside the
margin, MuJoCo's site Jacobian for the Yoshikawa measure (numpy's determinant), and
central finite differences of the controller's outputs for its gradient."""

from __future__ import annotations

import numpy as np
import pytest
from cli_helpers import itascc
from vocab_helpers import ARM, EXAMPLES, ArmOracle, build, closed_loop

SPEC = EXAMPLES / "limit_avoidance.itasc"
H = 1e-3
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ctl(tmp_path_factory):
    return build(SPEC, tmp_path_factory.mktemp("limits"))


def test_yoshikawa_matches_the_determinant_of_mujocos_jacobian(ctl):
    oracle = ArmOracle(ctl.joint_names)
    at = ctl.output_names.index("volume")
    rng = np.random.default_rng(2)
    q0 = np.array(ctl.manifest["extra"]["initial_configuration"])
    for _ in range(4):
        q = q0 + rng.uniform(-0.3, 0.3, q0.size)
        J = oracle.site_jacobian("flange", q)
        expected = np.sqrt(np.linalg.det(J @ J.T + 1e-4 * np.eye(6)))
        y, dy = ctl.outputs(q)
        assert y[at] == pytest.approx(expected, rel=1e-9)
        fd = np.array([(ctl.outputs(q + e)[0][at] - ctl.outputs(q - e)[0][at]) / 2e-6
                       for e in 1e-6 * np.eye(q.size)])
        np.testing.assert_allclose(dy[at], fd, rtol=1e-5, atol=1e-9)


def test_the_margin_band_and_the_measure_in_closed_loop(ctl):
    r = closed_loop(ctl, 3000, H)
    limits = ctl.manifest["extra"]["joint_limits"]
    lo = np.array([j["lower"] for j in limits])
    hi = np.array([j["upper"] for j in limits])
    band_lo, band_hi = lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)
    j4 = ctl.joint_names.index("arm_j4")
    assert r.q[0, j4] < band_lo[j4]  # the elbow starts inside the margin
    # it leaves it no slower than the band's first-order law (gain 1), which binds:
    # q_k = b + (q_0 - b) (1 - K h)^k, up to the cascade's EPS bias
    k = np.arange(3000)
    law = band_lo[j4] + (r.q[0, j4] - band_lo[j4]) * (1 - H) ** k
    assert np.max(np.abs(r.q[:, j4] - law)) < 1e-5 * abs(r.q[0, j4] - band_lo[j4])
    others = [i for i in range(len(lo)) if i != j4]
    assert np.all(r.q[:, others] >= band_lo[others] - 1e-9)
    assert np.all(r.q[:, others] <= band_hi[others] + 1e-9)
    # the measure, pushed up at the lowest priority, grows (by 46 % in 3 s from here)
    w = r.y[:, ctl.output_names.index("volume")]
    assert w[-1] > 1.3 * w[0]


def test_misuse_is_located(tmp_path):
    text = SPEC.read_text().replace("../../benchmarks/models/lwr_arm.xml", str(ARM))
    text += ("constraint far: q.arm away from limits by 60 %\n"
             "constraint chainy: place.z away from limits by 10 %\n"
             "constraint metres: q.arm_j1 away from limits by 5 cm\n"
             "index bad: yoshikawa of tool along [0, 0, 1, 0, 0, 0]\n")
    spec = tmp_path / "bad.itasc"
    spec.write_text(text)
    run = itascc("check", str(spec))
    assert run.code == 1
    assert "a margin is a fraction of each joint's range in (0, 50 %), got 60 %" in run.err
    assert "`away from limits` keeps joints away from their position limits" in run.err
    assert "a margin must be an angle (rad, deg), not a length (m)" in run.err
    assert "index `yoshikawa` has no option `along`" in run.err
