"""`itascc analyze` against independent oracles.

- Ranks, ranks added and DOF left of every level of every phase of the specs in specs/:
  numpy SVD of output Jacobians taken by central finite differences of the CasADi
  output function (not its AD), with the bands' binding state decided from the IR's
  bounds and the outputs' values.
- Hand-made specs whose answer is known by construction: one coordinate constrained
  twice (redundant, or conflicting by exactly K (a - b)), a posture level that can only
  add the DOF level 1 leaves, a cylindrical chain whose axis runs through the pinch point,
  a cartesian chain at its gimbal lock; distances checked against MuJoCo's kinematics.
- Index conditioning: singular values and value of the directional manipulability from
  MuJoCo's site Jacobian (mj_jacSite).
- A conflict found at a state is a level the oracle solver (tests/qp_oracle.py) relaxes.
- The command line: --help, every kind of bad --q, --phase, --tau, yaml and json.
"""

from __future__ import annotations

import json
import math

import casadi as ca
import mujoco
import numpy as np
import pytest
import qp_oracle
import yaml
from cli_helpers import ROOT, itascc

from itasc_dsl.front import ir
from itasc_dsl.pipeline import check_file
from itasc_dsl.symbolic.lower import lower
from itasc_dsl.tools.analyze import RANK_TOL, analyze
from itasc_dsl.tools.analyze_text import render_text, to_plain
from itasc_dsl.tools.configuration import BadConfiguration, parse_configuration

MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"
REFERENCE = ("pinch_grasp", "reach_cartesian", "envelope_spherical")
ARM = "arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7"
HAND = "f1_base, f1_distal, f2_base, f2_distal, f3_base, f3_distal, f1_rot, f2_rot"


def _spec(tmp_path, body: str, name: str = "t"):
    text = (f"task {name}\nrobot lwr from \"{MODEL}\" {{\n    group arm = {ARM}\n"
            f"    group hand = {HAND}\n    initial arm = [0, 30, 0, -90, 0, 60, 0] deg\n"
            "    initial hand = [-90, 0, -90, 0, -90, 0, 0, 0] deg\n}\n"
            "frame tip on lwr site pinch\n" + body)
    path = tmp_path / f"{name}.itasc"
    path.write_text(text)
    return check_file(path)[0]


# ---- the finite-difference oracle -----------------------------------------------------------


def _fd_jacobian(program, problem, q, p, h=1e-6):
    """(ny, n) d y / d q by central differences of the output function; the differences
    of feature angles are wrapped (reach_cartesian's yaw sits at -pi)."""
    f = ca.Function("y", [problem.q, problem.p], [problem.y])
    wraps = np.array([program.output(n).wraps for n in problem.output_names])
    cols = []
    for j in range(q.size):
        dq = np.zeros(q.size)
        dq[j] = h
        d = np.array(f(q + dq, p)).ravel() - np.array(f(q - dq, p)).ravel()
        d[wraps] = np.arctan2(np.sin(d[wraps]), np.cos(d[wraps]))
        cols.append(d / (2 * h))
    return np.array(cols).T, np.array(f(q, p)).ravel()


def _rank(rows):
    if not len(rows):
        return 0
    M = np.array(rows)
    M = M / np.linalg.norm(M, axis=1, keepdims=True)
    return int(np.sum(np.linalg.svd(M, compute_uv=False) > RANK_TOL))


def _oracle_levels(program: ir.TaskProgram, problem, q, phase: ir.Phase):
    """[(level, rows, rank, adds, dof_left)] from FD Jacobians and the IR's bands."""
    p = np.array(problem.param_defaults)
    J, y = _fd_jacobian(program, problem, q, p)
    at = {n: k for k, n in enumerate(problem.output_names)}
    active = [program.constraint(n) for n in phase.active]
    out, binding_above = [], []
    for level in sorted({c.level for c in active}):
        rows, binding = [], []
        for c in (c for c in program.constraints if c.name in phase.active and c.level == level):
            for k, o in enumerate(c.outputs):
                rows.append(J[at[o]])
                if c.kind == "band":
                    lo, hi = ir.constant_value(c.lower[k]), ir.constant_value(c.upper[k])
                    if lo < y[at[o]] < hi:  # strictly inside: free
                        continue
                binding.append(J[at[o]])
        above = _rank(binding_above)
        now = _rank(binding_above + binding)
        out.append((level, len(rows), _rank(rows), now - above, q.size - now))
        binding_above += binding
    return out


@pytest.mark.parametrize("spec", REFERENCE)
def test_ranks_and_dof_match_finite_differences(spec):
    program = check_file(ROOT / "specs" / f"{spec}.itasc")[0]
    problem = lower(program)
    q0 = np.array([j.initial for j in program.joints])
    rng = np.random.default_rng(3)
    for q in (q0, q0 + rng.normal(0.0, 0.1, q0.size)):
        a = analyze(program, q, problem=problem)
        assert [ph.name for ph in a.phases] == [ph.name for ph in program.phases]
        for ph_ir, ph in zip(program.phases, a.phases, strict=True):
            got = [(lv.level, lv.rows, lv.rank, lv.adds, lv.dof_left) for lv in ph.levels]
            assert got == _oracle_levels(program, problem, q, ph_ir), (spec, ph.name)
            assert not ph.conflicts and not ph.redundant, (spec, ph.name)


def test_sigma_min_is_that_of_the_level_in_the_null_space_above():
    """reach_cartesian: level 2 (orientation) projected onto the null space of level 1's
    binding rows, from FD Jacobians."""
    program = check_file(ROOT / "specs" / "reach_cartesian.itasc")[0]
    problem = lower(program)
    q = np.array([j.initial for j in program.joints])
    J, _y = _fd_jacobian(program, problem, q, np.array(problem.param_defaults))
    at = {n: k for k, n in enumerate(problem.output_names)}
    ph = program.phases[0]
    level1 = [J[at[o]] for n in ph.active for o in program.constraint(n).outputs
              if program.constraint(n).level == 1]  # the height band is binding here
    level2 = np.array([J[at[o]] for n in ph.active for o in program.constraint(n).outputs
                       if program.constraint(n).level == 2])
    U = np.array(level1) / np.linalg.norm(level1, axis=1, keepdims=True)
    _u, s, vt = np.linalg.svd(U)
    N = vt[int(np.sum(s > RANK_TOL)):].T
    unit2 = level2 / np.linalg.norm(level2, axis=1, keepdims=True)
    expect = np.linalg.svd(unit2 @ N, compute_uv=False)
    lv = analyze(program).phases[0].levels[1]
    assert lv.free_bands == ()
    assert np.allclose(lv.sigma, expect, rtol=1e-6, atol=1e-8)
    assert lv.sigma_min == pytest.approx(expect.min(), rel=1e-6)


# ---- known rank deficiencies ----------------------------------------------------------------


def test_one_coordinate_twice(tmp_path):
    program = _spec(tmp_path, (
        "chain c: cartesian world -> tip\n"
        "constraint a: c.z -> 0.5 m gain 2 1/s\n"
        "constraint same: c.z -> 0.5 m gain 2 1/s\n"
        "constraint other: c.z -> 0.3 m gain 2 1/s\n"
        "constraint x: c.x in [0.1, 0.2] m\n"
        "phase twice { activate a, same, x next clash when elapsed > 1 s }\n"
        "phase clash { activate a, other }\n"))
    a = analyze(program)
    twice, clash = a.phases
    (lv,) = twice.levels
    assert (lv.rows, lv.rank, lv.adds, lv.dof_left) == (3, 2, 2, 13)  # x is binding
    (dep,) = lv.dependencies
    assert (dep.constraint, dep.kind, dep.on) == ("same", "redundant", (("a", 1),))
    (lv,) = clash.levels
    assert (lv.rows, lv.rank, lv.adds, lv.dof_left) == (2, 1, 1, 14)
    (dep,) = lv.dependencies
    assert (dep.constraint, dep.kind, dep.on, dep.unit) == ("other", "conflict", (("a", 1),),
                                                           "m/s")
    assert dep.gap == pytest.approx(2 * (0.5 - 0.3), rel=1e-9)  # K (a - b), whatever z is
    text = render_text(a)
    assert "conflict: `other`: its row depends on `a` but asks for a velocity 0.4 m/s" in text
    assert "summary: 2 phases: 1 conflict (in `clash`), 1 redundant constraint" in text


def test_equality_inside_a_band_is_neither(tmp_path):
    """A band the output is inside is free; an equality inside it narrows it; a second
    equality then conflicts with the first, not with the band."""
    program = _spec(tmp_path, (
        "chain c: cartesian world -> tip\n"
        "constraint wide: c.z in [0, 2] m\n"
        "constraint one: c.z -> 0.5 m\n"
        "constraint two: c.z -> 0.6 m\n"
        "phase a { activate wide, one next b when elapsed > 1 s }\n"
        "phase b { activate wide, one, two }\n"))
    pa, pb = analyze(program).phases
    assert pa.levels[0].free_bands == ("wide",) and pa.levels[0].dependencies == ()
    assert (pa.levels[0].adds, pa.levels[0].dof_left) == (1, 14)
    (dep,) = pb.levels[0].dependencies
    assert dep.constraint == "two" and dep.kind == "conflict"
    assert {n for n, _ in dep.on} == {"wide", "one"}
    assert dep.gap == pytest.approx(0.1, rel=1e-9)


def test_posture_level_gets_what_level_one_leaves(tmp_path):
    program = _spec(tmp_path, (
        "chain c: cartesian world -> tip\n"
        "constraint pos: c.x -> 0.4 m\n"
        "constraint pos_y: c.y -> 0 m\n"
        "constraint pos_z: c.z -> 0.8 m\n"
        "constraint fingers: q.hand -> [-90, 0, -90, 0, -90, 0, 0, 0] deg\n"
        "constraint posture: q.arm -> [10, 20, 30, -40, 50, 60, 70] deg priority 2\n"))
    (ph,) = analyze(program).phases
    one, two = ph.levels
    assert (one.rows, one.rank, one.adds, one.dof_left) == (11, 11, 11, 4)
    assert (two.rows, two.rank, two.adds, two.dof_left) == (7, 7, 4, 0)
    (dep,) = two.dependencies
    assert dep.constraint == "posture" and dep.kind == "conflict" and dep.rows == 3
    assert {n for n, _ in dep.on} >= {"pos", "pos_y", "pos_z", "posture"}
    assert "level 2 is relaxed (RELAXED) to keep the levels above" in render_text(
        analyze(program))


def _mujoco_site(q_named: dict[str, float], site: str = "pinch"):
    mm = mujoco.MjModel.from_xml_path(str(MODEL))
    md = mujoco.MjData(mm)
    for name, v in q_named.items():
        md.qpos[mm.jnt_qposadr[mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, name)]] = v
    mujoco.mj_kinematics(mm, md)
    mujoco.mj_comPos(mm, md)
    sid = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, site)
    jp, jr = np.zeros((3, mm.nv)), np.zeros((3, mm.nv))
    mujoco.mj_jacSite(mm, md, jp, jr, sid)
    dof = {mm.joint(i).name: mm.jnt_dofadr[i] for i in range(mm.njnt)}
    return md.site_xpos[sid].copy(), md.site_xmat[sid].reshape(3, 3).copy(), jp, jr, dof


CYL = ("object glass at [0, 0, 0] m\nframe axis on glass\n"
       "chain g: cylindrical axis -> tip\nchain s: spherical axis -> tip\n"
       "constraint reach: g.r -> 0 m\nconstraint turn: g.theta -> 0 deg\n"
       "constraint up: s.polar in [0, 10] deg\n")


@pytest.mark.parametrize("j6", [0.0, 0.3, 1.0])
def test_cylindrical_chain_on_and_near_its_axis(tmp_path, j6):
    """With j2 = j4 = 0 the arm points up the world z axis, which is the chain's axis
    (the glass frame is the world's): r is the pinch point's distance from it."""
    program = _spec(tmp_path, CYL)
    named = {j.name: j.initial for j in program.joints}
    named.update(arm_j2=0.0, arm_j4=0.0, arm_j6=math.radians(j6))
    q = [named[j.name] for j in program.joints]
    a = analyze(program, q)
    pos, *_ = _mujoco_site(named)
    distance = math.hypot(pos[0], pos[1])
    by_where = {c.where: c for c in a.chains}
    assert by_where["axis"].chain == "g" and by_where["pole"].chain == "s"
    assert by_where["axis"].distance == pytest.approx(distance, abs=1e-12)
    assert by_where["pole"].distance == pytest.approx(distance, abs=1e-12)
    assert set(by_where["axis"].undefined) == {"g.theta", "g.alpha", "g.beta", "g.gamma"}
    (ph,) = a.phases
    assert {c.chain for c in ph.chains} == {"g", "s"}  # theta and polar are used
    if j6 == 0.0:
        assert distance < 1e-12
        zero = {d.constraint for d in ph.levels[0].dependencies if d.kind == "zero"}
        # guarded: finite, zero gradients of the angles on the axis; r's gradient there is
        # o1's x axis (the radial direction of theta = 0), so r's row keeps rank 1
        assert zero == {"turn", "up"}
        assert ph.levels[0].rank == 1
    else:
        assert 1e-3 < distance < 0.01
        problem = lower(program)
        J, _y = _fd_jacobian(program, problem, np.array(q), np.zeros(0))
        at = {n: k for k, n in enumerate(problem.output_names)}
        norm = max(np.linalg.norm(J[at[u]]) for u in by_where["axis"].undefined)
        assert by_where["axis"].row_norm == pytest.approx(norm, rel=1e-5)


def test_nothing_near_a_singularity_far_from_it(tmp_path):
    program = _spec(tmp_path, CYL)
    a = analyze(program)  # initial configuration: the hand is 0.6 m from the z axis
    assert a.chains == ()
    assert "nothing near a singularity" in render_text(a)


@pytest.mark.parametrize("j6, near", [(0.0, True), (3.0, True), (20.0, False)])
def test_gimbal_lock(tmp_path, j6, near):
    """A frame turned by 90 deg about y on the straight arm: the cartesian chain's beta
    is at +-90 deg; MuJoCo's site orientation gives beta independently."""
    program = _spec(tmp_path, "frame turned on lwr site pinch rpy [0, 90, 0] deg\n"
                    "chain c: cartesian world -> turned\n"
                    "constraint tilt: c.alpha -> 0 deg\n")
    named = {j.name: 0.0 for j in program.joints}
    named["arm_j6"] = math.radians(j6)
    a = analyze(program, [named[j.name] for j in program.joints])
    _pos, R, *_ = _mujoco_site(named)
    c90, s90 = 0.0, 1.0
    Ry = np.array([[c90, 0, s90], [0, 1, 0], [-s90, 0, c90]])
    beta = math.asin(np.clip((R @ Ry)[0, 2], -1, 1))
    locks = [c for c in a.chains if c.where == "gimbal lock"]
    assert bool(locks) == near
    if near:
        assert locks[0].distance == pytest.approx(math.pi / 2 - abs(beta), abs=1e-7)
        assert set(locks[0].undefined) == {"c.alpha", "c.gamma"}
        assert a.phases[0].chains == tuple(locks)  # alpha is used


@pytest.mark.parametrize("straight", [False, True])
def test_index_singular_values_match_mujoco(straight):
    """pinch_grasp's i_z: the twist Jacobian of `pinch` (the site, turned) in `pinched`
    (axes of the world) over the arm joints has the site's singular values."""
    program = check_file(ROOT / "specs" / "pinch_grasp.itasc")[0]
    named = {j.name: j.initial for j in program.joints}
    if straight:
        named.update({f"arm_j{k}": 0.0 for k in range(1, 8)})
    a = analyze(program, [named[j.name] for j in program.joints])
    (c,) = a.indices
    _pos, _R, jp, jr, dof = _mujoco_site(named)
    cols = [dof[f"arm_j{k}"] for k in range(1, 8)]
    J = np.vstack([jp[:, cols], jr[:, cols]])
    s = np.linalg.svd(J, compute_uv=False)
    assert c.sigma_max == pytest.approx(s[0], rel=1e-9)
    assert c.sigma_min == pytest.approx(s[5], abs=1e-9)
    x = np.array([0, 0, 1, 0, 0, 0.0])
    value = x @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), x)
    assert c.value == pytest.approx(value, rel=1e-6)
    assert c.near_singular == straight
    phases = {ph.name: ph for ph in a.phases}
    assert bool(phases["approach"].indices) == straight  # manip uses i_z there
    assert phases["hold"].indices == ()  # not in hold


def test_a_conflict_is_a_level_the_oracle_relaxes(tmp_path):
    program = _spec(tmp_path, (
        "chain c: cartesian world -> tip\n"
        "constraint up: c.z -> 0.5 m\n"
        "constraint down: c.z -> 0.3 m priority 2\n"
        "constraint wrist: q.arm_j7 -> 10 deg priority 2\n"))
    problem = lower(program)
    q = np.array([j.initial for j in program.joints])
    (ph,) = analyze(program, q, problem=problem).phases
    (dep,) = ph.levels[1].dependencies
    assert (dep.constraint, dep.kind, dep.on) == ("down", "conflict", (("up", 1),))
    o = qp_oracle.solve(problem, q, np.array(problem.param_defaults), 0.0, 0)
    rows = o.rows[2]
    down = [k for k, (ci, _r) in enumerate(rows) if problem.constraints[ci].name == "down"]
    assert np.max(np.abs(o.slack[1])) < 1e-5
    assert abs(o.slack[2][down[0]]) == pytest.approx(dep.gap, rel=1e-4)


# ---- configurations and the command line ----------------------------------------------------


@pytest.fixture(scope="module")
def reach():
    return check_file(ROOT / "specs" / "reach_cartesian.itasc")[0]


def test_parse_configuration(reach):
    q0 = np.array([j.initial for j in reach.joints])
    assert np.array_equal(parse_configuration("initial", reach), q0)
    q = parse_configuration("initial, arm_j2=40deg, arm_j4=-1.2", reach)
    assert q[1] == pytest.approx(math.radians(40)) and q[3] == -1.2
    assert np.array_equal(np.delete(q, [1, 3]), np.delete(q0, [1, 3]))
    full = ",".join(["0.1"] * 7 + ["-90deg", "0", "-90 deg", "0", "-90deg", "0", "0", "0"])
    q = parse_configuration(full, reach)
    assert q[0] == 0.1 and q[7] == pytest.approx(-math.pi / 2)
    for bad, message in (("1,2,3", "expected 15 joint values"),
                         ("abc", "`abc` is not a number"),
                         ("inf", "not a finite number"),
                         ("arm_j9=1", "did you mean `arm_j"),
                         ("arm_j2=5mm", "is an angle, not `mm`"),
                         ("1,,2", "empty value")):
        with pytest.raises(BadConfiguration, match=message):
            parse_configuration(bad, reach)


def test_cli_help():
    run = itascc("analyze", "--help")
    assert run.code == 0
    for option in ("--q", "--phase", "--tau", "--format", "--set"):
        assert option in run.out
    assert "analyze" in itascc("--help").out


@pytest.mark.parametrize("q, message", [
    ("1,2,3", "--q: expected 15 joint values (arm_j1, arm_j2, arm_j3, ...) in joint order, "
              "got 3"),
    ("0.1,x,0,0,0,0,0,0,0,0,0,0,0,0,0", "--q: `x` is not a number"),
    ("arm_j2=abc", "--q: `abc` is not a number (joint `arm_j2`)"),
    ("arm_j22=1", "--q: no joint `arm_j22`; did you mean `arm_j2`?"),
    ("nan", "--q: `nan` is not a finite number"),
])
def test_cli_bad_q(q, message):
    run = itascc("analyze", "specs/reach_cartesian.itasc", "--q", q)
    assert run.code == 1 and run.out == ""
    assert run.err.startswith("itascc: error: " + message), run.err
    assert "Traceback" not in run.err and "internal error" not in run.err


def test_cli_bad_phase_and_tau():
    run = itascc("analyze", "specs/pinch_grasp.itasc", "--phase", "hodl")
    assert run.code == 1 and "no phase `hodl`; did you mean `hold`?" in run.err
    run = itascc("analyze", "specs/pinch_grasp.itasc", "--tau", "-1")
    assert run.code == 1 and "--tau" in run.err
    run = itascc("analyze", "specs/pinch_grasp.itasc", "--tau", "soon")
    assert run.code == 2 and "invalid float value" in run.err


def test_cli_text_yaml_json_agree():
    args = ("analyze", "specs/pinch_grasp.itasc", "--phase", "close", "--phase", "lift",
            "--tau", "2", "--q", "arm_j1=-50deg")
    text = itascc(*args)
    assert text.code == 0, text.err
    assert text.out.count("\nphase `") == 2 and "phase `close`" in text.out
    assert "at the given configuration, tau = 2 s" in text.out
    data = json.loads(itascc(*args, "--format", "json").out)
    assert data == yaml.safe_load(itascc(*args, "--format", "yaml").out)
    assert [ph["name"] for ph in data["phases"]] == ["close", "lift"]
    assert data["q"]["arm_j1"] == pytest.approx(math.radians(-50))
    program = check_file(ROOT / "specs" / "pinch_grasp.itasc")[0]
    q = parse_configuration("arm_j1=-50deg", program)
    direct = to_plain(analyze(program, q, 2.0, ["close", "lift"]))
    assert json.loads(json.dumps(direct)) == data
    assert text.out.rstrip().endswith(data["summary"])


def test_cli_set_and_spec_errors(tmp_path):
    run = itascc("analyze", "specs/pinch_grasp.itasc", "--set", "manipulability=off")
    assert run.code == 0 and "manip" not in run.out.split("summary")[0].replace(
        "manipulability", "")
    bad = tmp_path / "bad.itasc"
    bad.write_text("task t\nconst a = 1 m + 1 s\n")
    run = itascc("analyze", str(bad))
    assert run.code == 1 and "error: cannot add" in run.err


def test_joint_band_against_the_limits_block(tmp_path):
    """At the limit the `limits` block sets, a band beyond it asks for K (0 - q) against a
    hard bound of 0: a conflict with level 0; inside the range it is not one yet."""
    program = _spec(tmp_path, ("limits {\n    position arm_j4 in [-115, -10] deg\n}\n"
                               "constraint straight: q.arm_j4 in [0, 20] deg gain 2 1/s\n"))
    named = {j.name: j.initial for j in program.joints}
    (ph,) = analyze(program).phases  # arm_j4 at -90 deg: 2 (0 + 90 deg) < 2.234 rad/s
    assert ph.levels[0].dependencies == ()
    named["arm_j4"] = math.radians(-10.0)
    a = analyze(program, [named[j.name] for j in program.joints])
    assert a.joints_at_limits == (("arm_j4", "upper"),)
    (dep,) = a.phases[0].levels[0].dependencies
    assert (dep.constraint, dep.kind, dep.on) == ("straight", "conflict", (("arm_j4", 0),))
    assert dep.gap == pytest.approx(2 * math.radians(10.0), rel=1e-9)
    assert "depends on the limits of joint `arm_j4` (level 0)" in render_text(a)


@pytest.mark.parametrize("spec", sorted((ROOT / "tests" / "ui" / "warnings").glob("*.itasc")),
                         ids=lambda p: p.stem)
def test_cli_on_the_warnings_corpus(spec):
    """Specs with warnings (and, without `initial`, the straight singular arm): a report,
    never an internal error, in text and json."""
    run = itascc("analyze", str(spec.relative_to(ROOT)))
    assert run.code == 0, run.err
    assert "\nsummary: " in run.out and "internal error" not in run.err
    data = json.loads(itascc("analyze", str(spec.relative_to(ROOT)), "--format", "json").out)
    assert data["summary"] in run.out


def test_spec_without_constraints_or_with_an_empty_phase(tmp_path):
    program = _spec(tmp_path, "")
    a = analyze(program)
    assert a.phases[0].levels == ()
    assert "no active constraint" in render_text(a)
    program = _spec(tmp_path, ("constraint a: q.arm_j1 -> 0 deg\n"
                               "phase idle { next work when elapsed > 1 s }\n"
                               "phase work { activate a }\n"), name="idle")
    idle, work = analyze(program).phases
    assert idle.levels == () and [lv.dof_left for lv in work.levels] == [14]
    assert json.loads(json.dumps(to_plain(analyze(program))))["phases"][0]["levels"] == []


def test_where_the_approach_converges():
    """At the position-level optimum of `approach` (IPOPT) the index's gradient is a
    combination of the level-1 rows (Lagrange): `manip` depends on them and is relaxed,
    and the pinch point sits 0.1 mm (solve's SINGULAR_OFFSET) from the glass axis."""
    from itasc_dsl.tools.position import SINGULAR_OFFSET

    run = itascc("analyze", "specs/pinch_grasp.itasc", "--q", "solved", "--phase",
                 "approach", "--format", "json")
    assert run.code == 0, run.err
    data = json.loads(run.out)
    assert data["q_origin"] == "the configuration `itascc solve` finds for phase `approach`"
    one, two = data["phases"][0]["levels"]
    assert (one["adds"], two["adds"], two["dof_left"]) == (13, 0, 2)
    (dep,) = two["dependencies"]
    assert dep["constraint"] == "manip" and dep["kind"] == "conflict"
    assert {"reach", "level", "roll"} <= {d["constraint"] for d in dep["on"]}
    (chain,) = data["chains"]
    assert chain["chain"] == "grasp" and chain["where"] == "axis"
    assert chain["distance"] == pytest.approx(SINGULAR_OFFSET, rel=1e-6)


@pytest.mark.parametrize("stem, phase, constraint", [
    ("equalities_same_level", "main", "low"),
    ("equalities_two_levels", "main", "down"),
    ("target_outside_band", "main", "wish"),
    ("bands_disjoint", "one", "right"),
    ("bands_disjoint", "two", "centre"),
])
def test_static_conflicts_are_conflicts_at_a_configuration(stem, phase, constraint):
    """What `check` says from the constant targets, `analyze` finds in the rows at a
    regular configuration (the arm bent; these specs have no `initial`)."""
    program = check_file(ROOT / "tests" / "ui" / "warnings" / f"{stem}.itasc")[0]
    q = parse_configuration("arm_j2=30deg,arm_j4=-90deg,arm_j6=60deg", program)
    a = analyze(program, q, phases=[phase])
    conflicts = {d.constraint for d in a.phases[0].conflicts}
    assert conflicts == {constraint}, render_text(a)


def test_too_fast_is_the_velocity_a_joint_target_needs(tmp_path):
    """A joint row is its own least-norm solution: K (target - q) against the model's
    velocity limit (arm_j1: 1.9199 rad/s); the oracle relaxes the level by the excess."""
    program = _spec(tmp_path, "constraint swing: q.arm_j1 -> 90 deg gain 5 1/s\n")
    problem = lower(program)
    q = np.array([j.initial for j in program.joints])
    (lv,) = analyze(program, q, problem=problem).phases[0].levels
    need = 5 * math.radians(90.0)
    assert lv.speed_joint == "arm_j1" and lv.speed == pytest.approx(need / 1.9199, rel=1e-9)
    assert "too fast: the least-norm joint velocities that meet level 1" in render_text(
        analyze(program, q))
    o = qp_oracle.solve(problem, q, np.array(problem.param_defaults), 0.0, 0)
    assert abs(o.slack[1][0]) == pytest.approx(need - 1.9199, rel=1e-6)
    named = {j.name: j.initial for j in program.joints}
    named["arm_j1"] = math.radians(80.0)  # 10 deg to go: 0.87 rad/s, within the limit
    (lv,) = analyze(program, [named[j.name] for j in program.joints]).phases[0].levels
    assert lv.speed == pytest.approx(5 * math.radians(10.0) / 1.9199, rel=1e-9) and lv.speed < 1


def test_a_conflict_gap_reads_as_the_distance_between_targets(tmp_path):
    """Two targets 2 rad apart on one joint at gain 5 1/s: the velocity gap is 10 rad/s
    whatever the configuration, and the report gives it as an error of 2 rad."""
    import shutil

    from itasc_dsl.tools.analyze_text import target_gap

    rover = ROOT / "examples" / "specs" / "models" / "rover_arm.urdf"
    shutil.copy(rover, tmp_path / rover.name)
    spec = tmp_path / "c.itasc"
    spec.write_text('task c\nrobot r from "rover_arm.urdf" {\n  initial shoulder = 20 deg\n}\n'
                    "constraint up: q.shoulder -> 1 rad gain 5 1/s\n"
                    "constraint down: q.shoulder -> -1 rad gain 5 1/s priority 2\n")
    a = analyze(check_file(spec)[0])
    dep = next(d for lv in a.phases[0].levels for d in lv.dependencies if d.kind == "conflict")
    assert dep.constraint == "down" and dep.gap == pytest.approx(10.0)
    assert target_gap(dep) == pytest.approx(2.0)
    assert "its gain of 5 1/s on an error of 2 rad" in render_text(a)
    plain = to_plain(a)["phases"][0]["levels"][1]["dependencies"][0]
    assert plain["target_gap"] == pytest.approx(2.0) and plain["gain"] == 5.0
