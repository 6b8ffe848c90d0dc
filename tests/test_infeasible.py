"""Infeasible specs: what `itascc check` says statically, and what the controller does.

Static part: every spec in tests/ui/warnings/ checks (exit 0) with warnings whose
text is golden (tests/ui/warnings/NAME.stderr), and the specs in specs/ stay free of
them. Dynamic part: one compiled spec whose phases are each infeasible in another way,
stepped from Python, against an independent expectation: the oracle's lexicographic solve
(tests/qp_oracle.py), least-squares arithmetic, and the arm's geometry from MuJoCo.

- `together`: two equalities on c.z (0.5 m and 0.3 m) in one level: least squares meets
  them half-way (c.z -> 0.4 m), status RELAXED at level 1; level 2 (the wrist) is still
  met in what level 1 leaves free.
- `levels`: c.z -> 0.5 m at level 1, c.z -> 0.3 m at level 2: level 1 is kept exactly,
  level 2 relaxed, and last_constraint names `down` in the manifest.
- `band`: a band on arm_j4 that the `limits` block excludes: the joint stops at its
  limit, which is never crossed; the band's slack is K (band - limit).
- `reach`: a point 3 m away: the arm stretches to the nearest reachable point, finite and
  inside its limits.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
import qp_oracle
from cli_helpers import ROOT, itascc

from itasc_dsl import runtime
from itasc_dsl.front.check import check
from itasc_dsl.front.parser import parse, source_from_bytes
from itasc_dsl.pipeline import Pipeline, check_file
from itasc_dsl.symbolic.lower import lower
from itasc_dsl.tools.analyze import analyze

WARNING_FILES = sorted((ROOT / "tests" / "ui" / "warnings").glob("*.itasc"))
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"


# ---- static warnings ------------------------------------------------------------------------


@pytest.mark.parametrize("spec", WARNING_FILES, ids=lambda p: p.stem)
def test_warnings(spec, golden):
    run = itascc("check", str(spec.relative_to(ROOT)))
    assert run.code == 0, run.err
    assert "error:" not in run.err and "Traceback" not in run.err
    assert run.err.splitlines()[0].startswith(f"{spec.relative_to(ROOT)}:")
    assert "warning:" in run.err
    golden(spec.with_suffix(".stderr"), run.err)
    assert itascc("check", "-W", str(spec.relative_to(ROOT))).err == ""


def test_warning_corpus_covers_every_case():
    assert len(WARNING_FILES) >= 10


@pytest.mark.parametrize("spec", ["pinch_grasp", "reach_cartesian", "envelope_spherical"])
def test_reference_specs_have_no_warnings(spec):
    run = itascc("check", f"specs/{spec}.itasc")
    assert run.code == 0 and run.err == "", run.err


def _warnings(text: str) -> list:
    source = source_from_bytes(text.encode(), "specs/t.itasc", ROOT / "specs" / "t.itasc")
    return check(parse(source), source)[1]


HEAD = ('task t\nrobot lwr from "models/lwr_sdh.xml"\nframe tip on lwr site pinch\n'
        'chain c: cartesian world -> tip\n')


def test_what_is_not_reported():
    """Same values up to an angle wrap, runtime parameters, different phases, a target
    inside a band, a relative target: no warning."""
    text = HEAD + (
        "param zp = 0.3 m\n"
        "constraint a: c.alpha -> 370 deg\n"
        "constraint b: c.alpha -> 10 deg\n"
        "constraint z1: c.z -> 0.5 m\n"
        "constraint z2: c.z -> zp\n"
        "constraint x1: c.x -> 0.5 m\n"
        "constraint x2: c.x -> 0.2 m\n"
        "constraint xb: c.x in [0.1, 0.6] m\n"
        "constraint y1: c.y -> hold\n"
        "constraint y2: c.y -> 0.1 m\n"
        "phase one { activate a, b, z1, z2, x1, xb, y1, y2 next two when elapsed > 1 s }\n"
        "phase two { activate x2, xb }\n")
    assert _warnings(text) == []


def test_warning_kinds_and_locations():
    text = HEAD + ("constraint hi: c.z -> 0.5 m\n"
                   "constraint lo: c.z -> 0.3 m\n")
    (w,) = _warnings(text)
    assert w.severity == "warning" and w.kind == "conflict"
    assert (w.span.line, w.span.column) == (6, 23)  # at `0.3 m` of `lo`
    assert w.notes[0].span.line == 5  # and a note at `hi`


# ---- the controller on infeasible phases -----------------------------------------------------

SPEC = f'''task infeasible
robot lwr from "{MODEL}" {{
    group arm = arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7
    group hand = f1_base, f1_distal, f2_base, f2_distal, f3_base, f3_distal, f1_rot, f2_rot
    initial arm = [0, 30, 0, -90, 0, 60, 0] deg
    initial hand = [-90, 0, -90, 0, -90, 0, 0, 0] deg
}}
frame tip on lwr site pinch
chain c: cartesian world -> tip
limits {{
    position arm_j4 in [-115, -10] deg
}}
constraint fingers: q.hand -> [-90, 0, -90, 0, -90, 0, 0, 0] deg gain 5 1/s
constraint high: c.z -> 0.5 m
constraint low: c.z -> 0.3 m
constraint side: c.y -> 0.1 m
constraint down: c.z -> 0.3 m priority 2
constraint wrist: q.arm_j7 -> 10 deg priority 2
constraint straight: q.arm_j4 in [0, 20] deg
constraint far_x: c.x -> 3 m priority 2
constraint far_y: c.y -> 0 m priority 2
constraint far_z: c.z -> 0.6 m priority 2
constraint far_x_damped: c.x -> 3 m priority 2 damping 0.1
phase together {{
    activate fingers, high, low, side, wrist
    next levels when elapsed > 100 s
}}
phase levels {{
    activate fingers, high, side, down, wrist
    next band when elapsed > 100 s
}}
phase band {{
    activate fingers, straight, side
    next reach when elapsed > 100 s
}}
phase reach {{
    activate fingers, far_x, far_y, far_z
    next reach_damped when elapsed > 100 s
}}
phase reach_damped {{
    activate fingers, far_x_damped, far_y, far_z
}}
'''
RELAXED = 1
RELAX_TOL = 1e-5  # docs/abi.md


@pytest.fixture(scope="module")
def infeasible(tmp_path_factory):
    d = tmp_path_factory.mktemp("infeasible")
    spec = d / "infeasible.itasc"
    spec.write_text(SPEC)
    program, warnings = check_file(spec)
    assert {w.kind for w in warnings} == {"conflict", "unreachable-target"}
    problem = lower(program)
    Pipeline().compile_problem(problem, d / "out")
    return program, problem, runtime.load_controller(d / "out")


def _start(ctl, phase: str):
    ctl.reset()
    ctl.set_phase(phase, 0.0)


def _limits(program):
    lo = np.array([j.lower for j in program.joints])
    hi = np.array([j.upper for j in program.joints])
    return lo, hi, np.array([j.velocity for j in program.joints])


def _loop(ctl, program, q, seconds, dt=2e-3):
    """Integrate qdot; every step finite, inside the velocity limits, q inside its range."""
    lo, hi, vmax = _limits(program)
    statuses = []
    for k in range(int(round(seconds / dt))):
        r = ctl.step(q, k * dt)
        statuses.append(r.status)
        assert np.all(np.isfinite(r.qdot)) and np.all(np.isfinite(r.y))
        assert np.all(np.abs(r.qdot) <= vmax * (1 + 1e-12)), k
        q = q + dt * r.qdot
        assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9), k
    return q, r, statuses


def test_equalities_that_cannot_hold_together(infeasible):
    program, problem, ctl = infeasible
    q0 = np.array([j.initial for j in program.joints])
    iz = ctl.output_names.index("c.z")
    _start(ctl, "together")
    r = ctl.step(q0, 0.0)
    o = qp_oracle.solve(problem, q0, np.array(problem.param_defaults), 0.0, 0)
    assert np.max(np.abs(r.qdot - o.qdot)) < 1e-8
    assert r.status == RELAXED and ctl.last_level == 1
    assert ctl.last_constraint in ("high", "low")
    # least squares of two rows with equal weights and gains: half-way, each off by 0.1
    y, J = ctl.outputs(q0)
    assert J[iz] @ r.qdot == pytest.approx(0.4 - y[iz], abs=RELAX_TOL)
    assert ctl.level_slack(1) == pytest.approx(0.1, abs=RELAX_TOL)
    q, r, statuses = _loop(ctl, program, q0, 6.0)
    assert set(statuses) == {RELAXED}
    # z - 0.4 decays like Euler's exp(-t), (1 - dt)^steps, up to the O(dt |qdot|^2) of
    # Euler steps along a curved motion (measured 2e-6 m)
    assert r.y[iz] - 0.4 == pytest.approx((y[iz] - 0.4) * (1 - 2e-3) ** 2999, abs=1e-5)
    iy = ctl.output_names.index("c.y")
    assert r.y[iy] - 0.1 == pytest.approx((y[iy] - 0.1) * (1 - 2e-3) ** 2999, abs=1e-5)
    # the level below still gets what level 1's least squares leaves: the wrist is met
    assert ctl.level_slack(2) < RELAX_TOL
    assert math.degrees(q[6]) == pytest.approx(10.0 * (1 - (1 - 2e-3) ** 3000), abs=1e-6)


def test_conflicting_levels(infeasible):
    program, problem, ctl = infeasible
    q0 = np.array([j.initial for j in program.joints])
    iz = ctl.output_names.index("c.z")
    _start(ctl, "levels")
    r = ctl.step(q0, 0.0)
    o = qp_oracle.solve(problem, q0, np.array(problem.param_defaults), 0.0, 1)
    assert np.max(np.abs(r.qdot - o.qdot)) < 1e-8
    assert np.max(np.abs(o.slack[1])) < RELAX_TOL and np.max(np.abs(o.slack[2])) > 0.1
    assert r.status == RELAXED and ctl.last_level == 2
    assert ctl.last_constraint == "down"
    entry = ctl.manifest["constraints"][int(ctl._last_constraint(ctl._work))]
    assert entry["name"] == "down" and entry["level"] == 2
    # level 1 holds: c.z moves at exactly K (0.5 - z); level 2 misses by K (0.5 - 0.3)
    y, J = ctl.outputs(q0)
    assert J[iz] @ r.qdot == pytest.approx(0.5 - y[iz], abs=RELAX_TOL)
    assert ctl.level_slack(1) < RELAX_TOL
    assert ctl.level_slack(2) == pytest.approx(0.2, abs=RELAX_TOL)
    q, r, statuses = _loop(ctl, program, q0, 6.0)
    assert r.y[iz] - 0.5 == pytest.approx((y[iz] - 0.5) * (1 - 2e-3) ** 2999, abs=1e-5)
    # the satisfiable part of level 2 (the wrist) is met in the null space of level 1. A
    # joint row is linear, so Euler is exact: q7 -> 10 deg by (1 - dt K / (1 + mu)) per step
    # (K = 1/s, joint weight 1). mu is the step damping of the relaxed level 2 (docs/abi.md):
    # h max w |s| over its rows whose A depends on q, i.e. dt * 0.2 from `down`'s slack;
    # the first step (h = 0) has mu = EPS only.
    dt, mu = 2e-3, 2e-3 * 0.2
    decay = (1 - dt) * (1 - dt / (1 + mu)) ** 2999
    assert math.degrees(q[6]) == pytest.approx(10.0 * (1 - decay), abs=1e-6)
    assert abs(math.degrees(q[6]) - 10.0 * (1 - (1 - dt) ** 3000)) > 1e-5  # undamped
    assert set(statuses) == {RELAXED} and ctl.last_constraint == "down"


def test_band_excluded_by_the_limits_block(infeasible):
    program, _problem, ctl = infeasible
    q0 = np.array([j.initial for j in program.joints])
    _start(ctl, "band")
    q, r, statuses = _loop(ctl, program, q0, 6.0)
    upper = math.radians(-10.0)  # the spec's limit
    assert q[3] <= upper + 1e-12 and q[3] == pytest.approx(upper, abs=1e-6)
    assert statuses[0] == 0 and statuses[-1] == RELAXED  # feasible until the limit
    assert ctl.last_level == 1 and ctl.last_constraint == "straight"
    # the band wants K (0 - q4) = 10 deg/s at the limit, where qdot4 = 0
    assert ctl.level_slack(1) == pytest.approx(math.radians(10.0), rel=1e-4)


def _two_steps(infeasible, name, phase, seconds, dt):
    """From the pose `seconds` into phase `name` (index `phase`) of a closed loop: two
    steps dt apart from a fresh controller, at q and at q2 = q + dt qdot, and the oracle's
    two steps (the second given the first). Returns (q2, first, second, o1, o2)."""
    program, problem, ctl = infeasible
    p = np.array(problem.param_defaults)
    _start(ctl, name)
    q, _r, _statuses = _loop(ctl, program, np.array([j.initial for j in program.joints]),
                             seconds)
    _start(ctl, name)
    first = ctl.step(q, 0.0)
    q2 = q + dt * first.qdot
    second = ctl.step(q2, dt)
    o1 = qp_oracle.solve(problem, q, p, 0.0, phase)
    o2 = qp_oracle.solve(problem, q2, p, dt, phase, h=dt, prev=o1)
    return q2, first, second, o1, o2


def test_step_damping_ignores_joint_rows(infeasible):
    """Phase `band` at its limit (3 s in): level 1 is relaxed by the joint row `straight`
    (slack 10 deg/s) while its chain row `side` is met. Joint rows cannot become singular,
    so they do not count towards the step damping (docs/abi.md): the damped step is the
    oracle's, and the oracle with the joint row's slack counted would differ."""
    import dataclasses

    _program, problem, ctl = infeasible
    phase, dt = 2, 2e-3
    q2, _first, second, o1, o2 = _two_steps(infeasible, "band", phase, 3.0, dt)
    assert second.status == RELAXED and ctl.level_slack(1) > 0.17
    assert np.max(np.abs(second.qdot - o2.qdot)) < 1e-8
    every_row = dataclasses.replace(o1, need={k: float(np.max(np.abs(v)))
                                              for k, v in o1.slack.items()})
    p = np.array(problem.param_defaults)
    counted = qp_oracle.solve(problem, q2, p, dt, phase, h=dt, prev=every_row)
    assert np.max(np.abs(counted.qdot - o2.qdot)) > 1e-6  # measured 4e-6


def _reachable_point(q):
    """Tip (pinch site) and shoulder (arm_j2 axis) in the world, from MuJoCo."""
    mm = mujoco.MjModel.from_xml_path(str(MODEL))
    md = mujoco.MjData(mm)
    names = ("arm_j1", "arm_j2", "arm_j3", "arm_j4", "arm_j5", "arm_j6", "arm_j7",
             "f1_rot", "f1_base", "f1_distal", "f2_rot", "f2_base", "f2_distal", "f3_base",
             "f3_distal")
    joint = {n: mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names}

    def at(qv):
        md.qpos[:] = 0.0
        for n, v in zip(names, qv, strict=True):
            md.qpos[mm.jnt_qposadr[joint[n]]] = v
        mujoco.mj_kinematics(mm, md)
        site = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, "pinch")
        anchors = {n: md.xanchor[joint[n]].copy() for n in ("arm_j2", "arm_j4", "arm_j6")}
        return md.site_xpos[site].copy(), anchors

    tip, anchors = at(np.zeros(len(names)))
    tip_q, anchors_q = at(q)
    return tip, anchors, tip_q, anchors_q


@pytest.mark.parametrize("phase", ["reach", "reach_damped"])
def test_target_out_of_reach(infeasible, phase):
    """The arm stretches as far as its elbow limit allows towards the point, stays finite
    and inside its limits. Expected reach (planar, j1 j3 j5 j7 = 0): shoulder-elbow a,
    elbow-wrist b, wrist-tip c (MuJoCo, arm straight), the elbow at its -10 deg limit and
    the wrist aligning the last link: d = |a + b e^(i 10 deg)| + c."""
    program, _problem, ctl = infeasible
    q0 = np.array([j.initial for j in program.joints])
    _start(ctl, phase)
    q, r, statuses = _loop(ctl, program, q0, 10.0)
    # at first the arm can still move the tip as fast as asked (OK); stretched, it cannot
    assert set(statuses) <= {0, RELAXED} and set(statuses[-2500:]) == {RELAXED}
    assert ctl.last_level == 2
    assert ctl.last_constraint in ("far_x", "far_x_damped", "far_z")
    assert ctl.level_slack(1) < RELAX_TOL  # the fingers (level 1) never give way
    tip0, a0, tip, anchors = _reachable_point(q)
    a = np.linalg.norm(a0["arm_j4"] - a0["arm_j2"])
    b = np.linalg.norm(a0["arm_j6"] - a0["arm_j4"])
    c = np.linalg.norm(tip0 - a0["arm_j6"])
    th = math.radians(10.0)
    reach = math.hypot(a + b * math.cos(th), b * math.sin(th)) + c
    shoulder = anchors["arm_j2"]
    target = np.array([3.0, 0.0, 0.6])
    nearest = shoulder + reach * (target - shoulder) / np.linalg.norm(target - shoulder)
    assert np.linalg.norm(tip - shoulder) == pytest.approx(reach, abs=1e-4)
    assert np.linalg.norm(tip - nearest) < 1e-3
    y = dict(zip(ctl.output_names, r.y, strict=True))
    assert np.allclose([y["c.x"], y["c.y"], y["c.z"]], tip, atol=1e-9)  # same kinematics
    # `itascc analyze` at the stretched pose: the rows are regular and do not conflict,
    # but meeting them would take joint velocities far beyond the limits
    (ph,) = analyze(program, q, phases=[phase]).phases
    assert not ph.conflicts and ph.levels[1].rank == 3
    assert ph.levels[1].speed > 10


@pytest.mark.parametrize("dt", [4e-3, 2e-3, 1e-3, 5e-4])
def test_unreachable_target_settles_without_damping(infeasible, dt):
    """Stretched towards the unreachable point, the arm comes to rest at any control rate.
    Without the step damping it chattered in a period-2 cycle at a velocity limit
    (arm_j6 +-3.21 rad/s, arm_j2 +-0.91 rad/s, alternating every step): the explicit step
    overshoots where the demand meets the singular direction (docs/robustness.md, 5)."""
    program, _problem, ctl = infeasible
    q0 = np.array([j.initial for j in program.joints])
    _start(ctl, "reach")
    _q, r, _statuses = _loop(ctl, program, q0, 10.0, dt)
    assert np.max(np.abs(r.qdot)) < 1e-6


def test_step_damping_on_the_stretched_arm_is_the_oracles(infeasible):
    """Two steps 2 ms apart from a fresh controller at a pose 1 s into phase `reach`: the
    second is damped by 2 ms times the first's largest slack (docs/abi.md), as the oracle
    says, and that damping changes qdot by more than 1e-3 rad/s there."""
    _program, problem, _ctl = infeasible
    phase, dt = 3, 2e-3
    q2, first, second, o1, o2 = _two_steps(infeasible, "reach", phase, 1.0, dt)
    assert np.max(np.abs(first.qdot - o1.qdot)) < 1e-8
    assert np.max(np.abs(second.qdot - o2.qdot)) < 1e-8
    undamped = qp_oracle.solve(problem, q2, np.array(problem.param_defaults), dt, phase)
    assert np.max(np.abs(undamped.qdot - o2.qdot)) > 1e-3


def test_damped_unreachable_target_settles(infeasible):
    program, _problem, ctl = infeasible
    q0 = np.array([j.initial for j in program.joints])
    _start(ctl, "reach_damped")
    _q, r, _statuses = _loop(ctl, program, q0, 10.0)
    assert np.max(np.abs(r.qdot)) < 1e-3


def test_static_warnings_of_the_infeasible_spec(infeasible, tmp_path):
    spec = tmp_path / "infeasible.itasc"
    spec.write_text(SPEC)
    run = itascc("check", str(spec))
    assert run.code == 0
    lines = [ln for ln in run.err.splitlines() if ": warning: " in ln]
    assert len(lines) == 5, run.err
    assert "`high` and `low` cannot both hold in phase `together`" in lines[0]
    assert "`down` (level 2) can never be met in phase `levels`" in lines[1]
    assert "`straight` on `q.arm_j4` does not meet the limits" in lines[2]
    # 3 m is beyond the arm's reach (1.302 m from its first joint, test_reach.py)
    assert "`far_x` asks `c.x` for 3 m, outside the reach of `tip`" in lines[3]
    assert "`far_x_damped` asks `c.x` for 3 m, outside the reach" in lines[4]


def test_relaxed_is_in_the_manifest(infeasible):
    _program, _problem, ctl = infeasible
    codes = ctl.manifest["status_codes"]
    assert codes["relaxed"]["value"] == RELAXED
    assert Path(ctl.manifest["spec"]).name == "infeasible.itasc"
