"""Rows whose bounds are both absent (|b| >= BIG) are left out of every QP of the step
(codegen/step.c.in, active_rows: the kernel's row tables of the step; docs/abi.md): a
collision pair beyond its activation distance costs the cascade nothing.

The planar 3-link arm of test_controller.py gets extra rows: a level 0 and a level-1 row
that are absent at every state, and a level-0 row that is present only on part of the
states. Where they are absent the controller must give the very same qdot, with the same
DAQP iterations, as the arm without them; everywhere it must agree with the independent
oracle (tests/qp_oracle.py), which keeps every row.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
import qp_oracle
from rebuild import rebuilt
from test_controller import planar_arm

from itasc_dsl import runtime
from itasc_dsl.pipeline import Pipeline
from itasc_dsl.symbolic.synthesis import Phase, Rows

pytestmark = pytest.mark.slow


def _with_absent_rows(base):
    q = base.q
    x = 0.5 * ca.cos(q[0]) + 0.4 * ca.cos(q[0] + q[1]) + 0.3 * ca.cos(q[0] + q[1] + q[2])
    a_x = ca.jacobian(x, q)
    never = Rows("never", 1, "band", a_x, ca.SX(-ca.inf), ca.SX(ca.inf))
    hard_never = Rows("hard_never", 0, "band", ca.jacobian(q[1], q), ca.SX(-ca.inf),
                      ca.SX(ca.inf))
    # a velocity damper on x: x may not shrink below 0.4 faster than 3 (x - 0.4), present
    # only while x < 0.7
    damper = Rows("damper", 0, "band", a_x, ca.if_else(x < 0.7, -3.0 * (x - 0.4), -ca.inf),
                  ca.SX(ca.inf))
    cons = base.constraints + (never, hard_never, damper)
    meta = base.constraint_meta + tuple(
        {"name": c.name, "level": c.level, "kind": c.kind, "outputs": []}
        for c in (never, hard_never, damper))
    phases = tuple(Phase(ph.name, ph.active + (3, 4, 5), ph.transitions) for ph in base.phases)
    return dataclasses.replace(base, name="arm3x", constraints=cons, constraint_meta=meta,
                               phases=phases), x


@pytest.fixture(scope="module")
def controllers(tmp_path_factory):
    base = planar_arm()
    extra, x = _with_absent_rows(base)
    out = {}
    for prob in (base, extra):
        d = tmp_path_factory.mktemp(prob.name)
        Pipeline().compile_problem(prob, d)
        out[prob.name] = (prob, runtime.load_controller(d))
    out["x"] = ca.Function("x", [base.q], [x])
    return out


def test_absent_rows_cost_nothing_and_change_nothing(controllers):
    _assert_absent_rows_left_out(controllers["arm3"][1], *controllers["arm3x"],
                                 controllers["x"])


def test_absent_rows_left_out_on_the_daqp_path(controllers, tmp_path):
    """The same with the kernel's fast path off (ITASC_NO_FAST_PATH): every stage goes to
    DAQP, which must see the same row tables (a level 0 with every row absent skipped)."""
    c0 = rebuilt(controllers["arm3"][1], tmp_path / "arm3", defines=["ITASC_NO_FAST_PATH"])
    extra, c1 = controllers["arm3x"]
    c1 = rebuilt(c1, tmp_path / "arm3x", defines=["ITASC_NO_FAST_PATH"])
    _assert_absent_rows_left_out(c0, extra, c1, controllers["x"])


def _assert_absent_rows_left_out(c0, extra, c1, xf) -> None:
    """c1 (``extra``'s controller) against the oracle at 60 random states, and against c0
    (the arm without the extra rows) to rounding, iterations included, where every extra
    row is absent (x(q) >= 0.7, ``xf``)."""
    rng = np.random.default_rng(3)
    absent = present = 0
    for _ in range(60):
        q = rng.uniform(-1.3, 1.3, 3)
        c0.reset()
        c1.reset()
        r0, r1 = c0.step(q, 0.0), c1.step(q, 0.0)
        o = qp_oracle.solve(extra, q, np.array(extra.param_defaults), 0.0, 0)
        assert r1.status in (0, 1), r1.status
        assert np.max(np.abs(r1.qdot - o.qdot)) < 1e-8
        if float(xf(q)) >= 0.7:  # every extra row absent
            absent += 1
            assert np.max(np.abs(r1.qdot - r0.qdot)) < 1e-12
            assert c1.iterations == c0.iterations
        else:
            present += 1
    assert absent >= 10 and present >= 10, (absent, present)
