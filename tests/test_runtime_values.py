"""Status that cannot lie (issue 13, item 9; docs/robustness.md): a band whose bounds come
from p upside down is REJECTED_INPUT with the clock unchanged, and a step never says OK
while one of its rows, evaluated independently at the qdot it returns, is not met, even
where rounding breaks the cascade (a joint weight of 1e-50, which `check` refuses, forced
into the symbolic problem)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import qp_oracle

from itasc_dsl import runtime
from itasc_dsl.pipeline import Pipeline, check_file
from itasc_dsl.symbolic.lower import lower

pytestmark = pytest.mark.slow  # two builds and an oracle

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"
ARM = "arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7"
HEAD = (f'robot lwr from "{MODEL}" {{\n    group arm = {ARM}\n'
        "    initial arm = [0, 40, 0, -60, 0, 50, 0] deg\n}\n"
        "frame tip on lwr site flange\n"
        "chain c: cartesian world -> tip (x, y, z, roll, pitch, yaw)\n")
RELAX_TOL = 1e-5


def _unmet(problem, q, p, qdot, phase=0) -> float:
    """The largest miss of an active row at qdot, evaluated from the symbolic problem
    (the oracle's evaluation, not the controller's)."""
    cons, _lo, _hi = qp_oracle._numeric(problem, q, p, 0.0)
    worst = 0.0
    for ci in problem.phases[phase].active:
        A, lb, ub, _w, _c = cons[ci]
        v = A @ qdot
        worst = max(worst, float(np.max(np.abs(np.clip(v, lb, ub) - v))))
    return worst


@pytest.fixture(scope="module")
def band(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("band")
    spec = tmp / "band.itasc"
    spec.write_text("task band\nparam lo = 0.40 m\nparam hi = 0.60 m\n" + HEAD
                    + "constraint b: c.z in [lo, hi] gain 1 1/s\n")
    Pipeline().compile_file(spec, tmp / "out")
    program, _ = check_file(spec)
    return lower(program), runtime.load_controller(tmp / "out")


def test_an_upside_down_band_from_p_is_rejected(band):
    """z is 1.05 m; [0.9, 0.8] has no point: REJECTED_INPUT, the safe qdot, and the clock
    as it was (the next good step is the program's first: its phase starts there)."""
    problem, ctl = band
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    ctl.reset()
    r = ctl.step(q, 5.0, [0.9, 0.8])
    assert ctl.status_names[r.status] == "rejected_input"
    assert np.all(r.qdot == 0.0)
    good = ctl.step(q, 7.0, [0.8, 0.9])
    assert good.ok and float(ctl._phase_start(ctl._work)) == 7.0
    assert _unmet(problem, q, np.array([0.8, 0.9]), good.qdot) <= RELAX_TOL


@pytest.mark.parametrize("p", [[0.4, 0.6], [0.8, 0.9], [0.5, 0.5], [1.2, 1.3]])
def test_a_band_from_p_is_met_when_ok(band, p):
    problem, ctl = band
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    ctl.reset()
    r = ctl.step(q, 0.0, p)
    assert r.status in (0, 1)
    if r.status == 0:
        assert _unmet(problem, q, np.array(p), r.qdot) <= RELAX_TOL


def test_ok_never_goes_with_an_unmet_row(tmp_path):
    """Two position rows of a 7-joint arm whose first joint weighs 1e-50 (check refuses
    it; here it is forced into the lowered problem): the cascade, working in sqrt(weight)
    qdot, returns a qdot that misses a row by 0.1 m/s at the first step. The status must
    then be RELAXED, never OK; wherever it is OK, every row is met."""
    spec = tmp_path / "jw.itasc"
    spec.write_text("task jw\n" + HEAD + "constraint px: c.x -> 0.3 m gain 1 1/s\n"
                    "constraint py: c.y -> 0.2 m gain 1 1/s\n")
    program, _ = check_file(spec)
    problem = lower(program)
    weights = (1e-50,) + tuple(problem.joint_weights[1:])
    Pipeline().compile_problem(dataclasses.replace(problem, joint_weights=weights),
                               tmp_path / "out")
    ctl = runtime.load_controller(tmp_path / "out")
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    none = np.zeros(0)
    first = ctl.step(q, 0.0)
    assert _unmet(problem, q, none, first.qdot) > 0.01  # the cascade did break here
    assert ctl.status_names[first.status] == "relaxed"
    assert ctl.last_constraint in ("px", "py")
    for k in range(1, 200):
        r = ctl.step(q, k * 1e-3)
        if r.status == 0:
            assert _unmet(problem, q, none, r.qdot) <= RELAX_TOL
        q = q + 1e-3 * r.qdot
