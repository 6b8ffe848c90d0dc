"""Issue 14, item 9 (second half): runtime parameters in joint weights
(examples/specs/runtime_weights.itasc).

Oracles: the weighted minimum-norm solution W^-1 J' (J W^-1 J')^-1 v of the position
task, J MuJoCo's Jacobian of the flange (which reads the robot file independently), W
the weights the parameters give at that step, v = K (target - position) from MuJoCo's
position of the flange; it is the cascade's answer up to the level's regularisation
(EPS = 1e-6 of the weighted norm, docs/formulation.md), so to 1e-4 relative. And the
independent QP cascade (tests/qp_oracle.py, quadprog) with the same weights, to 1e-8."""

from __future__ import annotations

import numpy as np
import pytest
import qp_oracle
from vocab_helpers import EXAMPLES, ArmOracle, build

from itasc_dsl.pipeline import Pipeline

SPEC = EXAMPLES / "runtime_weights.itasc"
TARGET = np.array([0.3, 0.15, 0.8])
H = 2e-3
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ctl(tmp_path_factory):
    return build(SPEC, tmp_path_factory.mktemp("weights"))


def _weights(p: np.ndarray) -> np.ndarray:
    """W's diagonal in joint order from p = [w_base, w_wrist[0..2]]."""
    return np.array([p[0], p[0], 1.0, 1.0, p[1], p[2], p[3]])


def test_weights_change_at_run_time_and_the_step_is_the_weighted_minimum_norm(ctl):
    assert ctl.manifest["extra"]["joint_weight_params"] == {
        "arm_j1": "w_base", "arm_j2": "w_base", "arm_j5": "w_wrist[0]",
        "arm_j6": "w_wrist[1]", "arm_j7": "w_wrist[2]"}
    o = ArmOracle(ctl.joint_names)
    pipe = Pipeline()
    problem = pipe.lower(pipe.check_file(SPEC).program)
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    schedule = [np.array([1.0, 1, 1, 1]), np.array([8.0, 1, 1, 1]),
                np.array([8.0, 0.2, 0.2, 0.2])]
    worst, worst_qp, share, q_before = 0.0, 0.0, [], None
    ctl.reset()
    for k in range(1500):
        p = schedule[k // 500]
        r = ctl.step(q, k * H, p)
        assert r.status == 0, (k, r.status)
        pos, _ = o.site("flange", q)
        J = o.site_jacobian("flange", q)[:3]
        Wi = np.diag(1.0 / _weights(p))
        expected = Wi @ J.T @ np.linalg.solve(J @ Wi @ J.T, TARGET - pos)
        worst = max(worst, float(np.max(np.abs(r.qdot - expected))
                                 / np.max(np.abs(expected))))
        if k % 100 == 1 or k in (500, 1000):
            # the step damping reads the step before (at q_before, its own weights)
            before = qp_oracle.solve(problem, q_before, schedule[(k - 1) // 500],
                                     (k - 1) * H, 0, h=H if k > 1 else 0.0)
            o_k = qp_oracle.solve(problem, q, p, k * H, 0, h=H, prev=before)
            worst_qp = max(worst_qp, float(np.max(np.abs(r.qdot - o_k.qdot))))
        share.append(np.sum(np.abs(r.qdot[:2])) / np.sum(np.abs(r.qdot)))
        q_before = q
        q = q + H * r.qdot
    assert worst < 1e-4, worst
    assert worst_qp < 1e-8, worst_qp
    share = np.array(share)
    # w_base 1 -> 8: the first two joints take a smaller part of the motion at once
    assert share[500] < 0.75 * share[499], (share[499], share[500])
    assert share[1000] < share[999]  # the wrist, now light, takes more


def test_a_weight_that_is_not_positive_is_rejected_with_the_clock_put_back(ctl):
    """A joint weight that p makes 0 or negative is an input no qdot can honour, like one
    outside [WQ_MIN, WQ_MAX] (it was NONFINITE_DATA with the clock moved): REJECTED_INPUT,
    the safe qdot, and a later step at an earlier t is not TIME_BACKWARDS. NaN and Inf in
    p are rejected before the data function."""
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    good = np.array([1.0, 1.0, 1.0, 1.0])
    for bad in (0.0, -0.0, -1.0, -1e-300, np.nan, np.inf):
        ctl.reset()
        r = ctl.step(q, 1.0, np.array([bad, 1.0, 1.0, 1.0]))
        assert r.status == 2, (bad, r.status)
        assert np.all(r.qdot == 0.0)  # the safe qdot: at rest, inside the limits
        assert ctl.step(q, 0.5, good).status == 0


def test_a_weight_outside_the_accepted_range_is_rejected_with_the_clock_put_back(ctl):
    """Issue 13.9: a weight of 1e-50 used to report OK while the arm moved away from its
    target (the cascade works in sqrt(weight) qdot). A runtime weight outside the range
    `check` accepts for a compiled one, [1e-6, 1e6], is REJECTED_INPUT with the safe qdot
    and the step undone: a later step at an earlier t is not TIME_BACKWARDS."""
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    good = np.array([1.0, 1.0, 1.0, 1.0])
    for bad in (1e-50, 9e-7, 1.1e6, 1e300):
        ctl.reset()
        r = ctl.step(q, 1.0, np.array([1.0, 1.0, bad, 1.0]))
        assert r.status == 2, (bad, r.status)
        assert np.all(r.qdot == 0.0)
        assert ctl.step(q, 0.5, good).status == 0
    for edge in (1e-6, 1e6):  # the range's ends are accepted
        ctl.reset()
        assert ctl.step(q, 0.0, np.array([edge, 1.0, 1.0, 1.0])).status in (0, 1), edge


def test_the_casadi_reference_step_reads_the_weights_from_p(ctl):
    """The third implementation (synthesis.reference_step_function, qpOASES) takes W_q
    from the data function's output too: a first step with w_base = 8 agrees with the C."""
    from itasc_dsl.symbolic import synthesis

    pipe = Pipeline()
    syn = synthesis.synthesize(pipe.lower(pipe.check_file(SPEC).program))
    assert syn.uses_wq
    step = synthesis.reference_step_function(syn, 0)
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    p = np.array([8.0, 0.5, 2.0, 1.0])
    ctl.reset()
    r = ctl.step(q, 0.0, p)
    qd = np.array(step(q, p, 0.0, 0.0, np.zeros(len(syn.levels)))[0]).ravel()
    np.testing.assert_allclose(qd, r.qdot, atol=1e-8)
