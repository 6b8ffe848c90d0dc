"""Every spec in specs/, compiled for real: the generated C against the independent oracle.

For random states near each spec's initial configuration, in every phase and at random
times into the phase, the C controller's qdot agrees with the oracle's lexicographic
solve (tests/qp_oracle.py: SVD null space + quadprog, the same definition written
separately) of the symbolic problem the compiler built. Also: hard bounds hold, the
manifest is self-describing, and the reference spec's closed loop converges to what IPOPT
finds at position level.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import qp_oracle
from rebuild import rebuilt

from itasc_dsl import runtime
from itasc_dsl.backend.abi import status_value
from itasc_dsl.pipeline import Pipeline, check_file
from itasc_dsl.symbolic.lower import lower

# every spec built and stepped against the oracle: the slow lane
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
# specs/ and, for what they leave out (a robot base, a custom chain, arithmetic, `ramp by`,
# `within`, ...), tests/specs/; test_the_specs_use_every_construct keeps it that way
SPECS = [*sorted((ROOT / "specs").glob("*.itasc")),
         *sorted((ROOT / "tests" / "specs").glob("*.itasc")),
         ROOT / "benchmarks" / "specs" / "common_arm.itasc"]  # one weighted level, mink's form
VARIANTS = [(s, {}) for s in SPECS] + [(ROOT / "specs" / "pinch_grasp.itasc",
                                         {"manipulability": "off"})]

SOLVED = (0, 1, status_value("DONE"))  # OK, RELAXED, DONE (solved and finished)


def test_the_specs_use_every_construct():
    """Every node the grammar can produce occurs in one of SPECS, and every chain type:
    the agreement tests below then exercise every construct of the language."""
    import lark

    grammar = (ROOT / "grammar" / "itasc.lark").read_text(encoding="utf-8")
    parser = lark.Lark(grammar, parser="lalr", maybe_placeholders=False)
    possible = {str(r.alias or r.origin.name) for r in parser.rules
                if not str(r.origin.name).startswith("_")
                and (r.alias or not r.options.expand1)}
    used, chain_types = set(), set()
    for spec in SPECS:
        tree = parser.parse(spec.read_text(encoding="utf-8"))
        used |= {str(t.data) for t in tree.iter_subtrees()}
        program, _ = check_file(spec)
        chain_types |= {c.chain_type for c in program.chains}
    assert possible - used == set()
    assert chain_types == {"cartesian", "cylindrical", "spherical", "custom", "pose"}


def _id(v):
    return v[0].stem + ("-" + "-".join(f"{k}={x}" for k, x in v[1].items()) if v[1] else "")


@pytest.fixture(scope="module", params=VARIANTS, ids=_id)
def compiled(request, tmp_path_factory):
    spec, overrides = request.param
    program, _ = check_file(spec, overrides)
    problem = lower(program)
    out = tmp_path_factory.mktemp(spec.stem)
    # the C as itascc compiles it (gains, targets, band bounds and limits read from its
    # table of tunable values, front/tunable.py), against the problem with those values
    # folded in (the reference step and the oracle evaluate its expressions)
    Pipeline().compile_program(program, out)
    return program, problem, runtime.load_controller(out)


def _states(program, problem, per_phase):
    """(phase, q, tau): per_phase random states near the initial configuration in each
    phase, at random times into it (one generator, seed 7, over all phases)."""
    rng = np.random.default_rng(7)
    q0 = np.array([j.initial for j in program.joints])
    for phase in range(len(problem.phases)):
        for _ in range(per_phase):
            q = q0 + rng.normal(0.0, 0.05, q0.size)
            yield phase, q, float(rng.uniform(0.0, 12.0))


def _step_into(ctl, phase, q, tau):
    """The C step tau after entering `phase` (at t = 100 s) from a fresh controller."""
    ctl.reset()
    ctl.set_phase(phase, 100.0)
    return ctl.step(q, 100.0 + tau)


def _agreement(compiled):
    """|qdot_C - qdot_oracle| (largest entry) at random states near the initial
    configuration in every phase, split by whether the oracle's first level is met (its
    slacks are the EPS trade-off, ~1e-6) or relaxed (slack above RELAX_TOL = 1e-5: the
    level is infeasible, velocity bounds saturated); and the statuses."""
    program, problem, ctl = compiled
    p = np.array(problem.param_defaults)
    met, relaxed, statuses = [], [], []
    for phase, q, tau in _states(program, problem, 12):
        r = _step_into(ctl, phase, q, tau)
        statuses.append(r.status)
        o = qp_oracle.solve(problem, q, p, tau, phase)
        err = float(np.max(np.abs(r.qdot - o.qdot)))
        first = min(o.slack) if o.slack else None
        ok = first is None or np.max(np.abs(o.slack[first]), initial=0.0) <= 1e-5
        (met if ok else relaxed).append(err)
    return met, relaxed, statuses


def test_c_agrees_with_oracle_in_every_phase(compiled):
    met, relaxed, statuses = _agreement(compiled)
    assert all(s in SOLVED for s in statuses), statuses
    assert max(met + relaxed) < 1e-8, (max(met, default=0), max(relaxed, default=0))


def test_c_agrees_with_oracle_where_the_first_level_is_relaxed(compiled):
    # With most joints at a velocity bound these stages have ill-conditioned working sets
    # (smallest singular value ~1e-5); before the cascade polished DAQP's solution and
    # took over the stages DAQP called infeasible, the C was off by up to 1e-4 here.
    _, relaxed, _ = _agreement(compiled)
    if not relaxed:
        pytest.skip("no state near the initial configuration relaxes the first level")
    assert max(relaxed) < 1e-8, max(relaxed)


def test_casadi_step_function_agrees_with_c_and_oracle(compiled):
    """The third implementation: the whole cascade as one CasADi function evaluated from
    Python (controller.reference_step_function, qpOASES through ca.conic, pinned rows kept
    as constraints), at 6 states per phase drawn as _agreement's, against the C and the
    oracle."""
    import casadi as ca

    from itasc_dsl.symbolic import synthesis as controller

    program, problem, ctl = compiled
    _skip_reference_where_qpoases_declines(program)
    syn = controller.synthesize(problem)
    u = qp_oracle.u_at_prior(problem)  # uncertainty coordinates: at the prior
    y_of = ca.Function("y", [problem.q, problem.p, *(s for s, _ in u)], [problem.y])
    uv = [v for _, v in u]
    p = np.array(problem.param_defaults)
    steps = [controller.reference_step_function(syn, ph) for ph in range(len(problem.phases))]
    worst_c, worst_o = 0.0, 0.0
    for phase, q, tau in _states(program, problem, 6):
        r = _step_into(ctl, phase, q, tau)
        extra = [np.array(y_of(q, p, *uv)).ravel()] if syn.uses_y0 else []  # y0: phase start
        extra += uv
        first = [0.0, np.zeros(len(syn.levels))]  # h = 0, no slacks before: a first step
        qd = np.array(steps[phase](q, p, tau, *extra, *first, *_at_rest(syn))[0]).ravel()
        o = qp_oracle.solve(problem, q, p, tau, phase)
        worst_c = max(worst_c, float(np.max(np.abs(qd - r.qdot))))
        worst_o = max(worst_o, float(np.max(np.abs(qd - o.qdot))))
    assert worst_c < 1e-8 and worst_o < 1e-8, (worst_c, worst_o)


def _skip_reference_where_qpoases_declines(program):
    """The CasADi reference step (qpOASES through ca.conic) raises on about 1 in 15 of
    coverage_vocab's states (2 of 30 at h = 0, 1 at h = 10 ms, in phase 0: its 42-row
    speed cap and joints boxed by acceleration limits; the cause was not pinned down).
    The C agrees with the independent oracle there (the tests above and the damped
    agreement of the rebuilt controllers), so only this third implementation is skipped."""
    if program.name == "coverage_vocab":
        pytest.skip("qpOASES through ca.conic declines some of coverage_vocab's stages")


def _at_rest(syn):
    """The reference step function's last inputs: the previous step at rest (qdot_prev,
    acc_prev) and no monitor latched, when it takes them."""
    n = syn.nv
    return (([np.zeros(n), np.zeros(n)] if syn.uses_motion else [])
            + ([np.zeros(syn.nmon)] if syn.uses_monitors else []))


def _step_after(ctl, phase, q, tau, h):
    """The C step tau after entering `phase` (at t = 100 s), h after a previous step at q
    (set_phase again after it: its transitions and its y0 do not carry over)."""
    ctl.reset()
    ctl.set_phase(phase, 100.0)
    ctl.step(q, 100.0 + tau - h)
    ctl.set_phase(phase, 100.0)
    return ctl.step(q, 100.0 + tau)


def _damped_agreement(program, problem, ctl, steps=None, uses_y0=False, h=0.01, syn=None):
    """At 6 states per phase (drawn as _states'): a step h after a first one at the same
    q (_step_after) against the oracle given that first step (`prev`), and, with `steps`
    (reference_step_function per phase; uses_y0: they take y0), the CasADi function
    given the first step's slacks. Returns (worst C - oracle, worst CasADi - oracle,
    largest change the damping made to the oracle's qdot)."""
    import casadi as ca

    u = qp_oracle.u_at_prior(problem)  # uncertainty coordinates: at the prior
    y_of = ca.Function("y", [problem.q, problem.p, *(s for s, _ in u)], [problem.y])
    uv = [v for _, v in u]
    p = np.array(problem.param_defaults)
    nl = len({c.level for c in problem.constraints})
    worst_c, worst_f, moved = 0.0, 0.0, 0.0
    for phase, q, tau in _states(program, problem, 6):
        r = _step_after(ctl, phase, q, tau, h)
        before = qp_oracle.solve(problem, q, p, tau - h, phase)
        o = qp_oracle.solve(problem, q, p, tau, phase, h=h, prev=before)
        worst_c = max(worst_c, float(np.max(np.abs(r.qdot - o.qdot))))
        if steps is not None:
            extra = [np.array(y_of(q, p, *uv)).ravel()] if uses_y0 else []  # y0: phase start
            extra += uv
            # (a first step at rest commands 0 where acceleration limits apply: qdot_prev
            # of the second is 0 either way, as the C's)
            rest = _at_rest(syn) if syn is not None else []
            need = steps[phase](q, p, tau - h, *extra, 0.0, np.zeros(nl), *rest)[2]
            qd = np.array(steps[phase](q, p, tau, *extra, h, need, *rest)[0]).ravel()
            worst_f = max(worst_f, float(np.max(np.abs(qd - o.qdot))))
        undamped = qp_oracle.solve(problem, q, p, tau, phase)
        moved = max(moved, float(np.max(np.abs(undamped.qdot - o.qdot))))
    return worst_c, worst_f, moved


def test_step_damping_agrees_with_oracle(compiled):
    """A step h = 10 ms after a first one at the same q: each level's mu is raised to
    h max w |s| over its rows whose A depends on q, |s| their slacks at the first step
    (docs/abi.md). The C, the oracle and the CasADi function agree to 1e-8 with it, and it
    changed qdot somewhere (else the test is skipped: nothing to damp; so for pinch_grasp,
    whose relaxed index level has damping 1, and coverage_arm)."""
    from itasc_dsl.symbolic import synthesis as controller

    program, problem, ctl = compiled
    _skip_reference_where_qpoases_declines(program)
    syn = controller.synthesize(problem)
    steps = [controller.reference_step_function(syn, ph) for ph in range(len(problem.phases))]
    worst_c, worst_f, moved = _damped_agreement(program, problem, ctl, steps, syn.uses_y0,
                                                syn=syn)
    assert worst_c < 1e-8 and worst_f < 1e-8, (worst_c, worst_f)
    if moved < 1e-6:
        pytest.skip(f"no relaxed level with slack near the initial configuration ({moved:.1e})")


def _assert_rebuilt_agrees(compiled, folder, define):
    """The controller rebuilt with the test switch `define` agrees with the oracle to 1e-8
    at _agreement's states and on damped steps (a second step 10 ms after the first)."""
    program, problem, ctl = compiled
    switched = rebuilt(ctl, folder, defines=[define])
    met, relaxed, statuses = _agreement((program, problem, switched))
    assert all(s in SOLVED for s in statuses), statuses
    assert max(met + relaxed) < 1e-8, (max(met, default=0), max(relaxed, default=0))
    worst_c, _, _ = _damped_agreement(program, problem, switched)
    assert worst_c < 1e-8, worst_c


def test_primal_fallback_alone_agrees_with_oracle(compiled, tmp_path):
    """The same states with every stage solved by the cascade's primal active-set fallback
    (built with ITASC_FALLBACK_ONLY): the path taken where DAQP calls a stage infeasible,
    checked here on every stage instead of on the few where that happens."""
    _assert_rebuilt_agrees(compiled, tmp_path / "fallback", "ITASC_FALLBACK_ONLY")


def test_daqp_path_alone_agrees_with_oracle(compiled, tmp_path):
    """The same states with the fast path off (built with ITASC_NO_FAST_PATH): every
    stage goes to DAQP, as it does wherever an inequality binds."""
    _assert_rebuilt_agrees(compiled, tmp_path / "daqp", "ITASC_NO_FAST_PATH")


def test_fast_path_solves_the_common_problem(tmp_path):
    """benchmarks/specs/common_arm.itasc (one level of equalities, frame + posture): in a
    closed loop from its initial configuration no inequality binds, so every stage is
    solved by the fast path (0 DAQP iterations), with DAQP's qdot (a build without the
    fast path, stepped along the same states) to 1e-9 and the oracle's to 1e-8."""
    spec = ROOT / "benchmarks" / "specs" / "common_arm.itasc"
    program, _ = check_file(spec)
    problem = lower(program)
    Pipeline().compile_problem(problem, tmp_path / "fast")
    fast = runtime.load_controller(tmp_path / "fast")
    daqp_only = rebuilt(fast, tmp_path / "daqp", defines=["ITASC_NO_FAST_PATH"])
    p = np.array(problem.param_defaults)
    q = np.array([j.initial for j in program.joints])
    fast.reset()
    daqp_only.reset()
    q_last, dt = None, 1e-3
    for k in range(300):
        r, rd = fast.step(q, k * dt), daqp_only.step(q, k * dt)
        assert fast.iterations == 0 and daqp_only.iterations > 0, k
        assert np.max(np.abs(r.qdot - rd.qdot)) < 1e-9, k
        if k % 50 == 1:
            # the oracle's step after its own (undamped) step at the C's previous state:
            # its slacks there differ from the C's (damped) ones by O(mu) relative, which
            # moves this step's mu = h max w |s| by about 1e-10, far below 1e-8 in qdot
            before = qp_oracle.solve(problem, q_last, p, (k - 1) * dt, 0)
            o = qp_oracle.solve(problem, q, p, k * dt, 0, h=dt, prev=before)
            assert np.max(np.abs(r.qdot - o.qdot)) < 1e-8, k
        q_last, q = q, q + dt * r.qdot


def test_closed_loop_from_the_initial_configuration_never_fails(compiled):
    """q += qdot dt for 0.6 s from the initial configuration (every phase in turn): every
    step's QPs are solved, none SOLVER_FAILED or ITERLIMIT (reach_cartesian used to fail
    its level 2 on 337 of its first 340 steps, DAQP calling it infeasible)."""
    program, problem, ctl = compiled
    q0 = np.array([j.initial for j in program.joints])
    bad = {}
    for phase in range(len(problem.phases)):
        q = q0.copy()
        ctl.reset()
        ctl.set_phase(phase, 0.0)
        for k in range(600):
            r = ctl.step(q, k * 1e-3)
            if r.status not in (0, 1):
                bad[(phase, k)] = ctl.status_names[r.status]
            q = ctl.integrate(q, r.qdot, 1e-3)  # q + dt qdot unless NV != NQ
    assert not bad, f"{len(bad)} steps failed, first: {sorted(bad.items())[:5]}"


def test_hard_bounds_hold_far_from_home(compiled):
    """Random q around and beyond the joint ranges (coordinates without limits within 1
    of their initial value; quaternions unit): every velocity within its limit, and each
    velocity of a 1-dof coordinate within K_lim times its distance to the range (back
    into it from outside)."""
    program, problem, ctl = compiled
    rng = np.random.default_rng(11)
    q0 = np.array([j.initial for j in program.joints])
    lo_q = np.array([j.lower for j in program.joints])
    hi_q = np.array([j.upper for j in program.joints])
    draw_lo = np.where(np.isfinite(lo_q), lo_q - 0.1, q0 - 1.0)
    draw_hi = np.where(np.isfinite(hi_q), hi_q + 0.1, q0 + 1.0)
    quats = [i for i, j in enumerate(program.joints) if j.quantity == "quaternion"]
    dofs = program.dofs
    vmax = np.array([v.limit for v in dofs])
    at = np.array([v.coordinate for v in dofs])
    scalar = at >= 0
    k = program.limit_gain
    for _ in range(30):
        q = rng.uniform(draw_lo, draw_hi)  # some joints outside their range
        for i in quats[::4]:
            q[i:i + 4] /= np.linalg.norm(q[i:i + 4])
        ctl.reset()
        r = ctl.step(q, 0.0)
        assert np.all(np.isfinite(r.qdot))
        assert np.all(np.abs(r.qdot) <= vmax * (1 + 1e-9))
        qs, v = q[at[scalar]], r.qdot[scalar]
        lo_s, hi_s, vm = lo_q[at[scalar]], hi_q[at[scalar]], vmax[scalar]
        inside = (qs >= lo_s) & (qs <= hi_s)
        lo = np.maximum(-vm, k * (lo_s - qs))
        hi = np.minimum(vm, k * (hi_s - qs))
        assert np.all(v[inside] >= lo[inside] - 1e-9)
        assert np.all(v[inside] <= hi[inside] + 1e-9)
        # outside the range every joint moves back towards it
        assert np.all(v[qs < lo_s] >= 0) and np.all(v[qs > hi_s] <= 0)


def test_manifest_describes_the_controller(compiled):
    program, problem, ctl = compiled
    m = ctl.manifest
    assert m["joints"] == [j.name for j in program.joints]
    assert m["outputs"] == [o.name for o in program.outputs]
    assert [ph["name"] for ph in m["phases"]] == [ph.name for ph in program.phases]
    # the spec's enabled constraints, and one avoidance row per monitored pair (level 0)
    avoid = [f"{av}[{a}, {b}]" for av, block in m.get("extra", {}).get("collision", {}).items()
             for a, b in block["pairs"]]
    assert {c["name"] for c in m["constraints"]} == {c.name for c in program.constraints
                                                    if c.enabled} | set(avoid)
    assert {a.name for a in program.avoidances if a.enabled} == set(
        m.get("extra", {}).get("collision", {}))
    assert m["NQ"] == ctl.nq == program.nq and m["NY"] == program.ny
    assert m["NV"] == ctl.nv == program.nv and m["velocities"] == [v.name for v in program.dofs]
