"""Issue 14, item 5: acceleration and jerk limits (examples/specs/smooth_limits.itasc).

The oracle is the command sequence itself, differenced: the acceleration
(qdot_k - qdot_{k-1}) / h and the jerk of every step, against the limits and the give-way
rules of symbolic/motion.py, and the closed form of a jerk-limited start from rest,
qdot_k = j h^2 k (k + 1) / 2."""

from __future__ import annotations

import numpy as np
import pytest
from cli_helpers import itascc
from vocab_helpers import ARM, EXAMPLES, build, closed_loop

SPEC = EXAMPLES / "smooth_limits.itasc"
A, J, K, H = 4.0, 40.0, 10.0, 1e-3  # the spec's limits, the limit gain, the step
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    ctl = build(SPEC, tmp_path_factory.mktemp("motion"))
    limits = ctl.manifest["extra"]["joint_limits"]
    return ctl, closed_loop(ctl, 4000, H), np.array([j["lower"] for j in limits]), \
        np.array([j["upper"] for j in limits])


def test_a_jerk_limited_start_from_rest(run):
    ctl, r, _lo, _hi = run
    assert np.all(r.qdot[0] == 0.0)  # h = 0 at the first step: the robot is at rest
    k = np.arange(6)
    ramp = J * H * H * k * (k + 1) / 2  # the acceleration grows by j h a step
    fastest = np.abs(r.qdot[1:6]).max(axis=1)
    np.testing.assert_allclose(fastest, ramp[1:], rtol=1e-12)


def test_limits_hold_and_give_way_only_as_documented(run):
    ctl, r, lo, hi = run
    assert set(r.status) <= {0, 1}
    assert np.all(r.q >= lo - 1e-12) and np.all(r.q <= hi + 1e-12)  # never crossed
    acc = np.diff(r.qdot, axis=0) / H  # acc[k]: made by step k + 1
    d = np.minimum(hi - r.q, r.q - lo)[1:]  # at step k + 1
    zone = d < 2 * A / K**2  # where K (q_max - q) is below the braking speed
    assert np.abs(acc[~zone]).max() <= A * (1 + 1e-9), np.abs(acc[~zone]).max()
    assert np.abs(acc[zone]).max() <= 2 * A * (1 + 1e-9)  # the position bound's braking
    assert zone.any() and np.abs(acc[zone]).max() > A  # it did happen in this run
    # the jerk holds wherever neither the acceleration nor a position or velocity bound
    # bound the step or the one before it
    braking = 0.5 * (np.sqrt(A * A * H * H + 8 * A * np.maximum(
        np.minimum(hi - r.q, r.q - lo), 0)) - A * H)
    vmax = np.array([j["velocity"] for j in ctl.manifest["extra"]["joint_limits"]])
    near = ((np.abs(r.qdot) >= np.minimum(np.minimum(braking, K * np.minimum(
        hi - r.q, r.q - lo)), vmax) - 1e-9) | (np.minimum(hi - r.q, r.q - lo) < 2 * A / K**2))
    jerk = np.diff(acc, axis=0) / H  # made by step k + 2
    free = (~near[2:] & ~near[1:-1] & (np.abs(acc[1:]) < A - 1e-6)
            & (np.abs(acc[:-1]) < A - 1e-6))
    assert free.sum() > 10000
    assert np.abs(jerk[free]).max() <= J * (1 + 1e-6), np.abs(jerk[free]).max()


def test_a_phase_change_keeps_the_limits(run):
    ctl, r, lo, hi = run
    k = int(np.argmax(r.phase == 1))  # the step whose transition fired
    acc = np.diff(r.qdot[k - 2:k + 4], axis=0) / H
    assert k > 0 and np.abs(acc).max() <= A * (1 + 1e-9)


def test_misuse_is_located(tmp_path):
    spec = tmp_path / "bad.itasc"
    spec.write_text(SPEC.read_text().replace("../../benchmarks/models/lwr_arm.xml", str(ARM))
                    .replace("acceleration arm <= 4 rad/s^2", "acceleration arm <= 4 rad/s")
                    .replace("jerk arm <= 40 rad/s^3", "jerk arm <= 0 rad/s^3"))
    run = itascc("check", str(spec))
    assert run.code == 1
    assert ("an acceleration limit must be an angular acceleration (rad/s^2), not an "
            "angular velocity (rad/s)" in run.err)
    assert "a jerk limit must be positive, got 0" in run.err
