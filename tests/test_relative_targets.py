"""Relative targets: `-> hold`, `-> ramp by D over T`, `-> smooth by D over T`.

The start of a relative target is the value its output had when the phase started (y0,
latched by the generated controller on the phase's first step or at the transition).
Checked here against an independent oracle: the C qdot against tests/qp_oracle.py given
the y0 the test itself recorded, and the closed loop (integrating qdot, no physics)
against the target written out by hand: y0 + D * s(tau / T).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import qp_oracle

from itasc_dsl import runtime
from itasc_dsl.errors import SpecErrors
from itasc_dsl.front.fmt import format_spec
from itasc_dsl.front.parser import parse, source_from_bytes
from itasc_dsl.pipeline import Pipeline, check_file
from itasc_dsl.symbolic.lower import lower

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"

SPEC = f"""
task relative
robot lwr from "{MODEL}" {{
    group arm = arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7
    group hand = f1_base, f1_distal, f2_base, f2_distal, f3_base, f3_distal, f1_rot, f2_rot
    initial arm = [0, 30, 0, -90, 0, 60, 0] deg
    initial hand = [-90, 0, -90, 0, -90, 0, 0, 0] deg
}}
frame tool on lwr site flange
chain tip: cartesian world -> tool (x, y, z, roll, pitch, yaw)
constraint up: tip.z -> smooth by 5 cm over 1 s gain 10 1/s
constraint out: tip.x -> ramp by -3 cm over 1 s gain 10 1/s
constraint side: tip.y -> hold gain 10 1/s
constraint fingers: q.hand -> hold gain 5 1/s
constraint back: tip.z -> hold gain 10 1/s
phase move {{
    activate up, out, side, fingers
    next stay when elapsed > 1.5 s
}}
phase stay {{
    activate back, side, fingers
}}
"""


def _fmt(text: str) -> str:
    source = source_from_bytes(text.encode(), "relative.itasc")
    return format_spec(parse(source), source)


def check_text(text: str, tmp_path: Path):
    path = tmp_path / "relative.itasc"
    path.write_text(text)
    return check_file(path)


def _smooth(u):
    u = min(max(u, 0.0), 1.0)
    return u**3 * (10 - 15 * u + 6 * u * u)


def test_relative_targets_format_round_trip():
    text = _fmt(SPEC)
    assert "tip.z -> smooth by 5 cm over 1 s" in text
    assert "tip.x -> ramp by -3 cm over 1 s" in text
    assert "tip.y -> hold gain" in text
    assert _fmt(text) == text


def test_hold_and_by_stay_free_as_names(tmp_path):
    # a phase called `hold` (the reference spec has one) is still a phase
    spec = SPEC.replace("stay", "hold")
    program, _ = check_text(spec, tmp_path)
    assert [ph.name for ph in program.phases] == ["move", "hold"]


def test_relative_ramp_needs_a_positive_duration_and_the_right_unit(tmp_path):
    bad = (SPEC.replace("smooth by 5 cm over 1 s", "smooth by 5 deg over 1 s")
           .replace("ramp by -3 cm over 1 s", "ramp by -3 cm over 0 s"))
    with pytest.raises(SpecErrors) as e:
        check_text(bad, tmp_path)
    found = [(d.span.line, d.message) for d in e.value.diagnostics]
    assert len(found) == 2, found
    assert found[0][0] == 11 and "must be a length" in found[0][1]
    assert found[1][0] == 12 and "duration" in found[1][1] and "positive" in found[1][1]


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    program, _ = check_text(SPEC, tmp_path_factory.mktemp("spec"))
    problem = lower(program)
    out = tmp_path_factory.mktemp("relative")
    Pipeline().compile_problem(problem, out)
    return program, problem, runtime.load_controller(out)


def test_c_uses_the_outputs_at_the_phase_start(compiled):
    """Away from the phase start the C qdot is the oracle's with y0 = y(q at the start),
    not with y0 = y(current q): the start value is latched, not re-read."""
    program, problem, ctl = compiled
    q0 = np.array([j.initial for j in program.joints])
    p = np.array(problem.param_defaults)
    y0, _ = ctl.outputs(q0)
    ctl.reset()
    ctl.set_phase("move", 0.0)
    first = ctl.step(q0, 0.0)
    assert first.ok
    o = qp_oracle.solve(problem, q0, p, 0.0, 0, y0=y0)
    assert np.max(np.abs(first.qdot - o.qdot)) < 1e-8
    rng = np.random.default_rng(3)
    prev, t_prev = o, 0.0  # the previous step, for the step damping of a relaxed level
    for tau in (0.2, 0.5, 0.9):
        q = q0 + rng.normal(0.0, 0.02, q0.size)
        r = ctl.step(q, tau)
        assert r.ok, r.status
        latched = qp_oracle.solve(problem, q, p, tau, 0, y0=y0, h=tau - t_prev, prev=prev)
        reread = qp_oracle.solve(problem, q, p, tau, 0, h=tau - t_prev, prev=prev)
        prev, t_prev = latched, tau
        assert np.max(np.abs(r.qdot - latched.qdot)) < 1e-8
        assert np.max(np.abs(r.qdot - reread.qdot)) > 1e-3


def test_closed_loop_follows_the_relative_trajectory_and_holds_after(compiled):
    program, problem, ctl = compiled
    names = list(problem.output_names)
    ix, iy, iz = (names.index(f"tip.{c}") for c in "xyz")
    hand = [names.index(f"q.{j}") for j in ("f1_base", "f1_distal", "f2_base", "f3_base")]
    q = np.array([j.initial for j in program.joints])
    y0, _ = ctl.outputs(q)
    ctl.reset()
    dt, worst_lag, t = 1e-3, 0.0, 0.0
    z_at_switch = None
    for k in range(2500):
        t = k * dt
        r = ctl.step(q, t)
        assert r.ok, r.status
        y, _ = ctl.outputs(q)
        if ctl.phase == 0 and t > 0.1:
            # first-order lag behind the moving target: |e| <= |ydot_d| / k (+ transient)
            want_z = y0[iz] + 0.05 * _smooth(t / 1.0)
            want_x = y0[ix] - 0.03 * min(t / 1.0, 1.0)
            worst_lag = max(worst_lag, abs(y[iz] - want_z), abs(y[ix] - want_x))
        if ctl.phase == 1 and z_at_switch is None:
            z_at_switch = y[iz]
        q = q + dt * r.qdot
    y, _ = ctl.outputs(q)
    assert ctl.phase == 1
    # smooth by 5 cm peaks at 0.094 m/s: lag 0.094 / 10 = 9.4 mm at most, less in fact
    assert worst_lag < 0.01, worst_lag
    assert abs(y[ix] - (y0[ix] - 0.03)) < 1e-4
    assert abs(y[iy] - y0[iy]) < 1e-4
    assert np.max(np.abs(y[hand] - y0[hand])) < 1e-4
    # `back: tip.z -> hold` holds the value at the transition, not the one at t = 0
    assert abs(y0[iz] + 0.05 - z_at_switch) < 1e-3
    assert abs(y[iz] - z_at_switch) < 1e-4
