"""Collision avoidance in the generated C (examples/specs/avoid_glass.itasc) against
independent implementations: the QP cascade against tests/qp_oracle.py (which keeps the
avoidance rows as CasADi expressions differentiated through the kinematics, where the C
evaluates only near pairs and assembles the rows from twist gradients), the clearance
against MuJoCo's mj_geomDistance and its Jacobian against finite differences of it, the
self pairs left out by sampling against MuJoCo, and a closed loop in MuJoCo with physics
on (scenarios/collision.py, which replays the trace for MuJoCo's own contacts)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import qp_oracle
from cli_helpers import ROOT

from itasc_dsl.pipeline import Pipeline
from itasc_dsl.runtime import load_controller
from itasc_dsl.sim.kinematic import integrate

mujoco = pytest.importorskip("mujoco")
pytestmark = pytest.mark.slow

SPEC = ROOT / "examples/specs/avoid_glass.itasc"
P_HEAD_ON = np.array([0.45, 0.0, 0.15, 1.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    out = {}
    for mode, overrides in (("on", {}), ("off", {"avoidance": "off"})):
        pipe = Pipeline(overrides)
        problem = pipe.lower(pipe.check_file(SPEC).program)
        d = tmp_path_factory.mktemp(mode)
        pipe.compile_problem(problem, d)
        out[mode] = (problem, d)
    return out


def _scene(tmp_path, x, y):
    from scenarios.collision import scene_text

    path = tmp_path / "scene.xml"
    path.write_text(scene_text(x, y), encoding="utf-8")
    return path


def test_c_agrees_with_the_oracle_and_mujoco(compiled, tmp_path):
    problem, d = compiled["on"]
    ctl = load_controller(d)
    gi = ctl.output_names.index("gap")
    trace = integrate(ctl, params=P_HEAD_ON, duration=4.0)
    near = np.flatnonzero(trace.y[:, gi] < 0.05)
    ks = [0, 200] + list(near[:: max(1, len(near) // 12)])
    clearance = ca.Function("c", [problem.q, problem.p],
                            [problem.y[gi], ca.jacobian(problem.y[gi], problem.q)])
    m = mujoco.MjModel.from_xml_path(str(_scene(tmp_path, 0.45, 0.0)))
    data = mujoco.MjData(m)
    adr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)]
           for j in ctl.joint_names]
    glass = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "obstacle_geom")
    root = m.body_rootid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "lwr_base")]
    robot = [g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == root]

    def mj_distance(q):
        data.qpos[adr] = q
        mujoco.mj_kinematics(m, data)
        ft, best, side = np.zeros(6), np.inf, False
        for g in robot:
            dist = mujoco.mj_geomDistance(m, data, g, glass, 0.5, ft)
            if dist < best:
                z = (data.geom_xmat[glass].reshape(3, 3).T @ (ft[3:] - data.geom_xpos[glass]))[2]
                best, side = dist, abs(z) < 0.15 - 1e-4
        return best, side

    rows, cost = _level_rows(problem)
    rng = np.random.default_rng(5)
    sides = ill = smooth = 0
    for k in ks:
        q = trace.q[k]
        ctl.reset()
        r = ctl.step(q, 0.0, P_HEAD_ON)
        o = qp_oracle.solve(problem, q, P_HEAD_ON, 0.0, 0)
        # every avoidance row (the distances' and their features') met by both, to the
        # solvers' row tolerances (1e-9 the oracle's, 2e-9 the kernel's)
        A, lb = (np.array(v) for v in rows(q, P_HEAD_ON))
        lb = lb.ravel()
        on = lb > -1e19
        assert np.all(A[on] @ r.qdot >= lb[on] - 1e-8), k
        assert np.all(A[on] @ o.qdot >= lb[on] - 1e-8), k
        # the reach level's cost: the C's solution as good as the oracle's (to the
        # tolerance the rows leave)
        assert cost(r.qdot, q) <= cost(o.qdot, q) + 1e-9, k
        tight = on & (A @ o.qdot - lb < 1e-8)
        smin = np.linalg.svd(A[tight], compute_uv=False).min() if tight.any() else np.inf
        if smin >= 0.05:
            # a relaxed level on active inequality rows: DAQP's primal tolerance (in
            # scaled variables) leaves ~2e-7 between the two solvers; far from the glass
            # 1e-14
            assert np.max(np.abs(r.qdot - o.qdot)) < 1e-6, k
        else:
            # tight rows nearly dependent (both end points of a finger nearly parallel to
            # the glass, each with its row): the optimum is ill-conditioned, solutions
            # within the row tolerances differ by up to ~1e-5 rad/s with equal costs;
            # the two checks above are what is well defined there
            ill += 1
        y, J = ctl.outputs(q, 0.0, P_HEAD_ON)
        ys, Js = (np.array(v) for v in clearance(q, P_HEAD_ON))
        assert abs(y[gi] - ys.item()) < 1e-12 and np.max(np.abs(J[gi] - Js.ravel())) < 1e-10
        d_mj, side = mj_distance(q)
        assert y[gi] <= d_mj + 1e-9  # the glass's bound is never above the true distance
        if side and y[gi] < 0.05:  # there the bound is the cylinder itself
            sides += 1
            assert abs(y[gi] - d_mj) < 1e-7, k
            v = rng.normal(size=q.size)
            up, _ = mj_distance(q + 1e-6 * v)
            down, _ = mj_distance(q - 1e-6 * v)
            # only where MuJoCo's distance is smooth along v: the rows now hold several
            # features at the margin at once (both ends of a finger parallel to the
            # glass), where the distance has a kink and one-sided slopes differ
            if abs((up - d_mj) - (d_mj - down)) < 1e-11:
                smooth += 1
                assert abs((up - down) / 2e-6 - J[gi] @ v) < 1e-5, k
    assert sides >= 4 and smooth >= 3, (sides, smooth)
    assert ill < len(ks) // 2, ill  # the qdot comparison still covers most states


def _level_rows(problem):
    """(q, p) -> (A, lb) of every avoidance row, and cost(qdot, q): the reach level's
    objective sum s^2 + mu qdot' Wq qdot (s the rows' slack; docs/abi.md, "The QP
    cascade"), both from the symbolic problem."""
    av = [i for i, m in enumerate(problem.constraint_meta) if m["kind"] == "avoidance"]
    lv1 = [i for i, m in enumerate(problem.constraint_meta) if m["level"] == 1]
    rows = ca.Function("rows", [problem.q, problem.p],
                       [ca.vertcat(*[problem.constraints[i].A for i in av]),
                        ca.vertcat(*[problem.constraints[i].lb for i in av])])
    lvl = ca.Function("lvl", [problem.q, problem.p, problem.tau],
                      [ca.vertcat(*[problem.constraints[i].A for i in lv1]),
                       ca.vertcat(*[problem.constraints[i].lb for i in lv1]),
                       ca.vertcat(*[problem.constraints[i].ub for i in lv1])])
    mu = max([1e-6] + [problem.constraints[i].damping ** 2 for i in lv1])
    wq = np.array(problem.joint_weights)

    def cost(qdot, q):
        A, lo, hi = (np.array(v) for v in lvl(q, P_HEAD_ON, 0.0))
        v = A @ qdot
        s = np.clip(v, lo.ravel(), hi.ravel()) - v
        return float(s @ s + mu * qdot @ (wq * qdot))

    return rows, cost


def test_margin_held_in_the_kinematic_loop(compiled):
    """Head-on, the ideal kinematic loop (q integrated from qdot, no servos): the
    clearance never goes below what the rows hold, the margin plus the allowance
    (docs/collision.md, "Competing features"; without the features' rows it settled
    0.39 mm below). The first 6 s hold the approach and the slide along the glass with
    the fingers parallel to its axis."""
    from scenarios.collision import MARGIN, held_distance

    margin, allowance = held_distance(compiled["on"][1])
    assert margin == MARGIN and allowance > 0  # the spec keeps an allowance
    ctl = load_controller(compiled["on"][1])
    gi = ctl.output_names.index("gap")
    trace = integrate(ctl, params=P_HEAD_ON, duration=6.0)
    assert trace.y[:, gi].min() >= margin + allowance - 1e-9, trace.y[:, gi].min()


def test_self_pairs_left_out_by_sampling_never_meet_in_mujoco():
    from itasc_dsl.front.check import check
    from itasc_dsl.front.parser import parse, source_from_bytes
    from itasc_dsl.symbolic.lower import lower

    text = SPEC.read_text().replace("avoid arm, hand with obstacle, table margin 1 cm "
                                    "allowance 0.1 mm if avoidance", "avoid self margin 1 cm")
    assert "avoid self" in text
    source = source_from_bytes(text.encode(), str(SPEC), SPEC)
    problem = lower(check(parse(source), source)[0])
    block = next(iter(problem.extra_manifest["collision"].values()))
    sampled = [(a, b) for a, b, why in block["excluded"] if why.startswith("never nearer")]
    assert len(sampled) >= 10, block["excluded"]
    m = mujoco.MjModel.from_xml_path(str(ROOT / "specs/models/lwr_sdh.xml"))
    data = mujoco.MjData(m)
    ids = {a: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, a) for p in sampled for a in p}
    lo, hi = m.jnt_range[:, 0], m.jnt_range[:, 1]
    rng = np.random.default_rng(99)  # not the lowering's samples
    worst = {p: np.inf for p in sampled}
    ft = np.zeros(6)
    for _ in range(1000):
        data.qpos[:] = lo + (hi - lo) * rng.random(m.nq)
        mujoco.mj_kinematics(m, data)
        for a, b in sampled:
            worst[(a, b)] = min(worst[(a, b)],
                                mujoco.mj_geomDistance(m, data, ids[a], ids[b], 1.0, ft))
    # left out only if never within the activation distance (5 cm)
    assert min(worst.values()) > 0.05, min(worst.items(), key=lambda kv: kv[1])


def test_closed_loop_in_mujoco(compiled, tmp_path):
    from scenarios import collision as sc

    # a placement that blocks the straight path a little off its centre (the head-on one
    # needs 20 s to slide off the saddle: scenarios/collision.py runs that)
    x, y = 0.50, 0.0
    on = sc.run_one(compiled["on"][1], x, y, tmp_path / "on", duration=12.0)
    off = sc.run_one(compiled["off"][1], x, y, tmp_path / "off", duration=3.0)
    assert off["contact_steps"] > 0 and off["min_clearance_m"] < 0
    assert on["contact_steps"] == 0
    # with physics the servos' tracking takes some of the allowance, never the margin
    assert on["min_clearance_m"] >= sc.MARGIN, on["min_clearance_m"]
    assert on["final_error_m"] < 0.01
