"""Rate and speed caps, and rate conditions, on outputs relative to a moving object bound
the outputs' total rate: the robot's motion and the object's (examples/specs/
approach_cap.itasc; docs/language.md, "Velocity level").

Oracle: MuJoCo's flange position along the closed loop, with the ball moved by its twist
between steps, and finite differences of the distance and of the relative position over
the trajectory (independent of the controller's A and of its feed-forward ydot_u)."""

from __future__ import annotations

import numpy as np
import pytest
from vocab_helpers import EXAMPLES, ArmOracle, build

SPEC = EXAMPLES / "approach_cap.itasc"
H = 2e-3
BALL0 = np.array([0.40, 0.0, 0.93])  # the spec's default position of the ball
V_BALL = np.array([-0.03, 0.0, 0.0])  # towards the flange (at x = 0.15 m)
CAP = 0.05  # m/s: `careful` (rate gap.rho >= -CAP) and `gentle` (speed rel <= CAP)
pytestmark = pytest.mark.slow


def _loop(ctl, steps: int):
    """Explicit Euler q += h qdot with the ball at BALL0 + V_BALL t: q (steps, NQ), the
    ball's position (steps, 3) and the phase after each step (steps,)."""
    q = np.array(ctl.manifest["extra"]["initial_configuration"], float)
    Q, B, P = [], [], []
    for k in range(steps):
        ball = BALL0 + V_BALL * k * H
        r = ctl.step(q, k * H, np.concatenate([ball, [1, 0, 0, 0], V_BALL, [0, 0, 0]]))
        # RELAXED while a cap holds the goal of priority 2 back, never the cap's level
        assert r.status == 0 or (r.status == 1 and ctl.last_level == 2), r.status
        Q.append(q.copy()), B.append(ball), P.append(r.phase)
        q = q + H * r.qdot
    return np.array(Q), np.array(B), np.array(P)


def test_caps_and_conditions_bound_the_total_rate(tmp_path):
    ctl = build(SPEC, tmp_path)
    Q, ball, phase = _loop(ctl, 2000)
    oracle = ArmOracle(ctl.joint_names)
    rel = np.array([oracle.site("flange", q)[0] for q in Q]) - ball  # (steps, 3) world
    gap = np.linalg.norm(rel, axis=1)
    rate = np.diff(gap) / H  # rate[k]: over step k, the ball's motion included
    speed = np.linalg.norm(np.diff(rel, axis=0), axis=1) / H
    switch = int(np.argmax(phase == 1))  # the step at which `back_off` was entered
    assert 0 < switch < len(phase) - 500 and np.all(phase[switch:] == 1)
    # approach: the distance's total rate stays above -CAP, and the cap does act
    assert rate[:switch].min() >= -CAP * (1 + 1e-5)
    assert rate[:switch].min() <= -CAP * 0.99
    # the transition: the first step k > 0.2 s whose previous step's total rate is
    # above -0.02 m/s (the condition reads qdot_prev; up to the O(h) of the difference)
    k = np.arange(1, len(rate) + 1)
    expect = int(k[(rate > -0.02) & (k * H > 0.2)][0])
    assert abs(switch - expect) <= 2, (switch, expect)
    # back_off: the speed relative to the ball stays below CAP, and the cap does act
    after = speed[switch + 1:]
    assert after.max() <= CAP * (1 + 1e-5)
    assert after.max() >= CAP * 0.93  # the polyhedron lets v cos(20.9 deg) through
