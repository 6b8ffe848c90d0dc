"""Issue 14, item 3: outputs defined by expressions (examples/specs/expressions.itasc).

Oracles: MuJoCo for the frame the expressions read (values), central finite differences
of the controller's own outputs for their Jacobian (AD against FD), and the first-order
law of an equality written out by hand for the closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from cli_helpers import itascc
from vocab_helpers import EXAMPLES, ArmOracle, build, closed_loop

SPEC = EXAMPLES / "expressions.itasc"
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ctl(tmp_path_factory):
    return build(SPEC, tmp_path_factory.mktemp("expressions"))


def _expected(oracle: ArmOracle, names, q) -> dict[str, float]:
    pos, R = oracle.site("flange", q)
    j = {n: q[k] for k, n in enumerate(names)}
    return {
        "couple": j["arm_j1"] + j["arm_j3"],
        "ahead": float((pos - [0.5, 0, 0.4]) @ [0, 0.6, 0.8]),
        "tilt": math.acos(float(np.clip(R[:, 2] @ [0, 0, -1], -1, 1))),
        "radius": math.hypot(pos[0], pos[1]),
    }


def test_values_match_mujoco_and_jacobians_match_finite_differences(ctl):
    oracle = ArmOracle(ctl.joint_names)
    rng = np.random.default_rng(5)
    q0 = np.array(ctl.manifest["extra"]["initial_configuration"])
    at = {n: ctl.output_names.index(n) for n in ("couple", "ahead", "tilt", "radius")}
    for _ in range(5):
        q = q0 + rng.uniform(-0.3, 0.3, q0.size)
        y, J = ctl.outputs(q)
        for name, value in _expected(oracle, ctl.joint_names, q).items():
            assert y[at[name]] == pytest.approx(value, abs=1e-12), name
        h = 1e-6
        for k in range(q.size):
            dq = np.zeros(q.size)
            dq[k] = h
            fd = (ctl.outputs(q + dq)[0] - ctl.outputs(q - dq)[0]) / (2 * h)
            for name, i in at.items():
                assert J[i, k] == pytest.approx(fd[i], abs=1e-7), (name, k)


def test_closed_loop_follows_the_first_order_law(ctl):
    h, steps = 1e-3, 3000
    run = closed_loop(ctl, steps, h)
    assert set(run.status) <= {0, 1}
    couple = run.y[:, ctl.output_names.index("couple")]
    tilt = run.y[:, ctl.output_names.index("tilt")]
    k = np.arange(steps)
    # couple is linear in q: the law y_k = y_0 (1 - K h)^k holds up to the cascade's
    # regularisation (EPS = 1e-6 biases a met level's rows by ~EPS / sigma^2, docs/abi.md)
    assert np.max(np.abs(couple - couple[0] * (1 - 2 * h) ** k)) < 1e-5 * abs(couple[0])
    # tilt is curved: the same law to the second order of the step
    lean = 0.3
    law = lean + (tilt[0] - lean) * (1 - h) ** k
    assert abs(tilt[0] - lean) > 0.3
    assert np.max(np.abs(tilt - law)) < 1e-4 * abs(tilt[0] - lean)


def test_a_runtime_parameter_in_the_target_moves_the_goal(ctl):
    ctl.reset()
    run = closed_loop(ctl, 4000, 2e-3, p=[0.5])
    tilt = run.y[:, ctl.output_names.index("tilt")]
    assert tilt[-1] == pytest.approx(0.5 + (tilt[0] - 0.5) * (1 - 2e-3) ** 3999, abs=1e-4)


def test_misuse_is_located(tmp_path):
    spec = tmp_path / "bad.itasc"
    spec.write_text(SPEC.read_text().replace("../../benchmarks", str(EXAMPLES.parent.parent
                                                                        / "benchmarks"))
                    + "output area = c.x * c.y\nconst k = c.x\noutput two = origin(tool)\n"
                    "output flat = 2 * pi\noutput early = later + 1\n"
                    "output later = c.z\n")
    run = itascc("check", str(spec))
    assert run.code == 1
    err = run.err
    assert ("an output is a length, an angle or a plain number; this one is a quantity in "
            "m^2" in err)
    assert "`c.x` is an output; outputs are combined in `output NAME = EXPR`" in err
    assert "an output is one scalar; this expression has 3 values" in err
    assert "this expression does not depend on the robot's configuration" in err
    assert "output `later` is used before its definition" in err
