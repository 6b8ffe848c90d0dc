"""Controller synthesis: fixtures, agreement with the independent oracle, bounds, loops.

Fixtures are hand-made symbolic problems (no front end): a planar 3-link arm with
analytic FK, and a random 15-joint, 3-level problem.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import qp_oracle

from itasc_dsl import runtime
from itasc_dsl.pipeline import Pipeline
from itasc_dsl.symbolic import synthesis as controller
from itasc_dsl.symbolic.synthesis import Phase, Rows, SymbolicProblem


def joint_limits(q, qmin, qmax, vmax, klim):
    lo = ca.fmax(-vmax, klim * (qmin - q))
    hi = ca.fmin(vmax, klim * (qmax - q))
    return lo, hi


def planar_arm(name="arm3", k=2.0, vmax=1.0):
    q = ca.SX.sym("q", 3)
    p = ca.SX.sym("p", 3)
    tau = ca.SX.sym("tau")
    lengths = (0.5, 0.4, 0.3)
    a1 = q[0]
    a2 = q[0] + q[1]
    a3 = a2 + q[2]
    x = lengths[0] * ca.cos(a1) + lengths[1] * ca.cos(a2) + lengths[2] * ca.cos(a3)
    yy = lengths[0] * ca.sin(a1) + lengths[1] * ca.sin(a2) + lengths[2] * ca.sin(a3)
    y = ca.vertcat(x, yy, q)
    xd, ymin, ymax = p[0], p[1], p[2]

    def A(e):
        return ca.jacobian(e, q)

    reach = Rows("reach", 1, "equality", A(x), k * (xd - x), k * (xd - x), 1.0)
    band = Rows("height", 1, "band", A(yy), k * (ymin - yy), k * (ymax - yy), 1.0)
    qd = ca.DM([0.3, 0.6, -0.4])
    posture = Rows("posture", 2, "equality", ca.SX.eye(3), 1.0 * (qd - q), 1.0 * (qd - q), 1.0)
    lo, hi = joint_limits(q, -2.0, 2.0, vmax, 5.0)
    cond = ca.vertcat(tau >= 1.0)
    return SymbolicProblem(
        name=name,
        q=q,
        p=p,
        tau=tau,
        joint_names=("j1", "j2", "j3"),
        param_names=("xd", "ymin", "ymax"),
        param_defaults=(0.6, 0.2, 0.5),
        param_groups=(("target", "target x", 0, 1), ("band", "height band: min max", 1, 2)),
        output_names=("tip.x", "tip.y", "q.j1", "q.j2", "q.j3"),
        y=y,
        constraints=(reach, band, posture),
        qdot_lo=lo,
        qdot_hi=hi,
        joint_weights=(1.0, 1.0, 1.0),
        phases=(Phase("approach", (0, 1, 2), ((1, 0),)), Phase("hold", (0, 2), ())),
        conditions=cond,
        constraint_meta=tuple(
            {"name": c.name, "level": c.level, "kind": c.kind, "outputs": o}
            for c, o in ((reach, ["tip.x"]), (band, ["tip.y"]), (posture, ["q.j1", "q.j2", "q.j3"]))
        ),
        spec_source="arm3.itasc",
        extra_manifest={"compiler_version": "test", "condition_text": ["tau >= 1.0"]},
    )


def random_problem(name="rand15", n=15, seed=0, levels=((1, 6, 3), (2, 4, 3), (3, 4, 0))):
    """levels: (level, n_equality_rows, n_band_rows), rows in constraints of <= 3 rows."""
    rng = np.random.default_rng(seed)
    q = ca.SX.sym("q", n)
    p = ca.SX.sym("p", 0)
    tau = ca.SX.sym("tau")
    cons = []
    meta = []
    for lvl, neq, nband in levels:
        for kind, cnt in (("equality", neq), ("band", nband)):
            done = 0
            while done < cnt:
                m = min(3, cnt - done)
                C = rng.normal(size=(m, n))
                D = rng.normal(size=(m, n)) * 0.3
                e = ca.mtimes(ca.DM(C), q) + ca.mtimes(ca.DM(D), ca.sin(q))
                A = ca.jacobian(e, q)
                tgt = ca.DM(rng.normal(size=m))
                if kind == "equality":
                    b = 1.5 * (tgt - e) + ca.DM(rng.normal(size=m)) * 0.1 * tau
                    lb = ub = b
                else:
                    width = ca.DM(rng.uniform(0.2, 1.0, size=m))
                    lb = 1.5 * (tgt - width - e)
                    ub = 1.5 * (tgt + width - e)
                w = ca.DM(rng.uniform(0.5, 2.0, size=m))
                nm = f"c{len(cons)}"
                cons.append(Rows(nm, lvl, kind, A, lb, ub, w))
                meta.append({"name": nm, "level": lvl, "kind": kind, "outputs": []})
                done += m
    qmin, qmax = -1.5, 1.5
    lo, hi = joint_limits(q, qmin, qmax, 2.0, 4.0)
    allc = tuple(range(len(cons)))
    half = tuple(i for i in allc if i % 2 == 0 or cons[i].level == 1)
    return SymbolicProblem(
        name=name,
        q=q,
        p=p,
        tau=tau,
        joint_names=tuple(f"j{i}" for i in range(n)),
        param_names=(),
        param_defaults=(),
        param_groups=(),
        output_names=tuple(f"q.j{i}" for i in range(n)),
        y=q,
        constraints=tuple(cons),
        qdot_lo=lo,
        qdot_hi=hi,
        joint_weights=tuple(rng.uniform(0.5, 2.0, size=n)),
        phases=(Phase("all", allc, ((1, 0),)), Phase("half", half, ())),
        conditions=ca.vertcat(tau >= 0.5),
        constraint_meta=tuple(meta),
        spec_source="rand.itasc",
        extra_manifest={"compiler_version": "test"},
    )


def arm_level1(name="arm1", k=1.0, vmax=2.0):
    """The arm with level-1 rows only (reach x, height band) and loose velocity limits."""
    base = planar_arm(name, k=k, vmax=vmax)
    cons = base.constraints[:2]
    return SymbolicProblem(
        **{
            **base.__dict__,
            "constraints": cons,
            "constraint_meta": base.constraint_meta[:2],
            "phases": (Phase("approach", (0, 1), ((1, 0),)), Phase("hold", (0,), ())),
        }
    )


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """name -> (problem, loaded controller)"""
    out = {}
    for prob in (planar_arm(), arm_level1(), random_problem()):
        d = tmp_path_factory.mktemp(prob.name)
        Pipeline().compile_problem(prob, d)
        out[prob.name] = (prob, runtime.load_controller(d))
    return out


def test_validate_rejects_bad_name():
    prob = planar_arm("Bad-Name")
    with pytest.raises(controller.ControllerError, match="C identifier"):
        controller.synthesize(prob)


def test_repaired_bounds_cross_to_the_bound_nearer_zero():
    lo, hi = ca.SX.sym("lo"), ca.SX.sym("hi")
    f = ca.Function("f", [lo, hi], list(controller.repaired_bounds(lo, hi)))
    assert [float(v) for v in f(-1.0, 1.0)] == [-1.0, 1.0]
    assert [float(v) for v in f(3.0, 1.0)] == [1.0, 1.0]  # below q_min: back at +vmax
    assert [float(v) for v in f(-1.0, -4.0)] == [-1.0, -1.0]  # above q_max: back at -vmax


def _agree(prob, ctl, rng, n, phase=0, qspan=1.0):
    pdef = np.array(prob.param_defaults)
    errs, statuses = [], []
    for _ in range(n):
        q = rng.uniform(-qspan, qspan, ctl.nq)
        ctl.reset()
        r = ctl.step(q, 0.0)
        statuses.append(r.status)
        o = qp_oracle.solve(prob, q, pdef, 0.0, phase)
        if r.status in (0, 1):
            errs.append(np.max(np.abs(r.qdot - o.qdot)))
    return np.array(errs), statuses


def test_level1_arm_agrees_with_oracle(built):
    prob, ctl = built["arm1"]
    errs, st = _agree(prob, ctl, np.random.default_rng(0), 40)
    assert all(s in (0, 1) for s in st), st
    assert errs.max() < 1e-8, errs.max()


def test_multilevel_agrees_with_oracle(built):
    prob, ctl = built["arm3"]
    errs, st = _agree(prob, ctl, np.random.default_rng(1), 40, qspan=1.3)
    assert all(s in (0, 1) for s in st), st
    assert errs.max() < 1e-8, errs.max()


def test_random_three_levels_agree_with_oracle(built):
    """15 joints, 3 levels, each level over-determined (large slacks, many joints at their
    velocity bounds). This is the ill-conditioned extreme; the well-posed fixtures above
    and the specs in test_specs_controller.py agree to 1e-8. qdot itself is only
    determined to about solver accuracy / EPS there:
    directions that no row fixes are set by the EPS |qdot|^2 term alone, so the two
    solvers' 1e-11 differences grow by up to 1/EPS = 1e6; the median agrees to 1e-8."""
    prob, ctl = built["rand15"]
    rng = np.random.default_rng(1)
    pdef = np.array(prob.param_defaults)
    syn = controller.synthesize(prob)
    qerr, serr = [], []
    for _ in range(40):
        q = rng.uniform(-1.3, 1.3, ctl.nq)
        ctl.reset()
        r = ctl.step(q, 0.0)
        assert r.status in (0, 1), r.status
        o = qp_oracle.solve(prob, q, pdef, 0.0, 0)
        qerr.append(np.max(np.abs(r.qdot - o.qdot)))
        at, lb, ub, w = (
            np.array(v).ravel() if k else np.array(v)
            for k, v in enumerate(syn.data(q, pdef, 0.0)[:4])
        )
        v = at.T @ r.qdot
        s_c = np.clip(v, lb, ub) - v
        for level, rows in o.rows.items():
            idx = [syn.row_constraint.index(ci) + ri for ci, ri in rows]
            f_c, f_o = np.sum(w[idx] * s_c[idx] ** 2), np.sum(w[idx] * o.slack[level] ** 2)
            serr.append(abs(f_c - f_o) / max(1.0, f_o))
    # Measured (seed 1, 40 states): objectives to 1.4e-6 relative, qdot median 2e-9 and
    # max 1.1e-5; both solvers stop at their own ~1e-9 primal tolerances, which the
    # near-singular EPS directions amplify.
    assert max(serr) < 1e-5, max(serr)
    assert np.median(qerr) < 1e-8 and max(qerr) < 1e-4, (np.median(qerr), max(qerr))


def test_reference_casadi_step_agrees(built):
    """The same cascade written with CasADi's QP interface (qpOASES), evaluated from
    Python, on the one-level arm; tests/test_specs_controller.py checks it on every spec's
    phases, multi-level ones included."""
    for name in ("arm1",):
        prob, ctl = built[name]
        syn = controller.synthesize(prob)
        ref = controller.reference_step_function(syn, 0)
        rng = np.random.default_rng(3)
        pdef = np.array(prob.param_defaults)
        for _ in range(20):
            q = rng.uniform(-1, 1, 3)
            ctl.reset()
            r = ctl.step(q, 0.0)
            # a first step: h = 0, no slacks before it
            qd = np.array(ref(q, pdef, 0.0, 0.0, np.zeros(len(syn.levels)))[0]).ravel()
            assert np.max(np.abs(qd - r.qdot)) < 1e-8, (name, np.max(np.abs(qd - r.qdot)))


def test_hard_bounds_always_hold(built):
    rng = np.random.default_rng(4)
    for name, (prob, ctl) in built.items():
        syn = controller.synthesize(prob)
        pdef = np.array(prob.param_defaults)
        for _ in range(40):
            q = rng.uniform(-2.6, 2.6, ctl.nq)  # joints near and outside their limits
            ctl.reset()
            r = ctl.step(q, 0.0)
            lo, hi = (np.array(v).ravel() for v in syn.bounds(q, pdef))
            assert np.all(np.isfinite(r.qdot))
            assert np.all(r.qdot >= lo - 1e-12) and np.all(r.qdot <= hi + 1e-12), name


def test_conflict_keeps_higher_level(built):
    """Level 1 (reach) is kept; level 2 (posture) conflicts and is relaxed."""
    prob, ctl = built["arm3"]
    rng = np.random.default_rng(7)
    for _ in range(200):  # a state where level 1 is feasible within the velocity limits
        q = rng.uniform(-1, 1, 3)
        o = qp_oracle.solve(prob, q, np.array(prob.param_defaults), 0.0, 0)
        if np.max(np.abs(o.slack[1])) < 1e-5:
            break
    ctl.reset()
    r = ctl.step(q, 0.0)
    assert np.max(np.abs(o.slack[1])) < 1e-5  # level 1 satisfied
    assert np.max(np.abs(o.slack[2])) > 1e-2  # level 2 relaxed
    assert ctl.level_slack(1) < 1e-5 and ctl.level_slack(2) > 1e-2
    assert r.status == 1 and ctl.last_level == 2
    assert ctl.last_constraint == "posture"  # which constraint, by its manifest name
    assert np.max(np.abs(r.qdot - o.qdot)) < 1e-8


def test_closed_loop_first_order_rate(built):
    prob, ctl = built["arm1"]
    ctl.reset()
    q = np.array([0.3, 0.4, -0.2])
    dt, k = 1e-3, 1.0
    errs = []
    for i in range(800):
        r = ctl.step(q, i * dt)
        assert r.status in (0, 1)
        errs.append(abs(r.y[0] - prob.param_defaults[0]))
        q = q + dt * r.qdot
    t = np.arange(len(errs)) * dt
    sel = slice(50, 800)
    rate = -np.polyfit(t[sel], np.log(errs[sel]), 1)[0]
    assert abs(rate - k) / k < 0.02, rate


def test_phase_transition_time(built):
    prob, ctl = built["arm1"]
    ctl.reset()
    q = np.array([0.3, 0.4, -0.2])
    phases = [ctl.step(q, i * 0.1).phase for i in range(15)]
    # condition tau >= 1.0 holds at the step t = 1.0; the phase changes after it
    assert phases[:10] == [0] * 10 and phases[10:] == [1] * 5, phases


def test_bad_inputs(built):
    prob, ctl = built["arm1"]
    q = np.array([0.3, 0.4, -0.2])
    ctl.reset()
    assert ctl.step(q, 0.0).status in (0, 1)
    for bad_q, t, p in (
        ([np.nan, 0, 0], 0.1, None),
        ([np.inf, 0, 0], 0.1, None),
        (q, np.nan, None),
        (q, 0.1, [np.nan, 0.2, 0.5]),
    ):
        r = ctl.step(bad_q, t, p)
        assert r.status == 2 and np.all(np.isfinite(r.qdot))
    r = ctl.step(q, -1.0)
    assert r.status == 3 and np.all(np.isfinite(r.qdot))
    with pytest.raises(ValueError, match="3 entries"):
        ctl.step([0.0, 0.0], 0.0)
    with pytest.raises(ValueError, match="p must have 3"):
        ctl.step(q, 0.0, p=[1.0])


def test_outputs_jacobian_matches_finite_differences(built):
    prob, ctl = built["arm3"]
    q = np.array([0.3, -0.4, 0.9])
    y, J = ctl.outputs(q, 0.0)
    assert J.shape == (ctl.ny, ctl.nq)
    h = 1e-6
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        fd = (ctl.outputs(q + dq)[0] - ctl.outputs(q - dq)[0]) / (2 * h)
        assert np.allclose(fd, J[:, j], atol=1e-7)
