"""Outputs that move with time (issue 14, item 3): `elapsed` in `output NAME = EXPR`,
lowered with the exact feed-forward dy/dt (docs/language.md, "Outputs that move with
time"). examples/specs/circle.itasc through the generated C, kinematically:

- the velocity-level row against finite differences of the C's own outputs in time;
- the flange against the analytic circle (positions from MuJoCo's forward kinematics of
  the model file): the error decays as e(0) exp(-K t) and settles at O(h) (halving h halves
  it);
- the same circle with the time as a runtime parameter set at each step (no dy/dt in the
  rows) lags by r omega / sqrt(K^2 + omega^2), the first-order law's steady lag.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from itasc_dsl.pipeline import Pipeline
from itasc_dsl.runtime import load_controller
from itasc_dsl.symbolic.lower import lower
from itasc_dsl.symbolic.numeric import evaluate
from itasc_dsl.symbolic.position import solve
from itasc_dsl.tools.analyze import analyze

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "examples" / "specs" / "circle.itasc"
MODEL = ROOT / "benchmarks" / "models" / "lwr_arm.xml"
R, OMEGA, K, Z = 0.1, 0.5, 2.0, 0.8  # the spec's radius, omega, gains and height


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The circle spec and its twin whose clock is a parameter, both compiled."""
    root = tmp_path_factory.mktemp("circle")
    text = SPEC.read_text().replace('"../../benchmarks/models/lwr_arm.xml"', f'"{MODEL}"')
    # the same outputs of a clock the caller sets: y(q, p), no dy/dt in the rows
    twin = text.replace("task circle", "task circle_param").replace(
        "const omega", "param clock = 0 s\nconst omega").replace("elapsed", "clock")
    out = {}
    for name, spec_text in (("ff", text), ("param", twin)):
        path = root / f"{name}.itasc"
        path.write_text(spec_text)
        Pipeline({}).compile_file(path, root / name)
        out[name] = load_controller(root / name)
    return out


def _flange(model, data, q: np.ndarray) -> np.ndarray:
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    return data.site("flange").xpos.copy()


def _circle(t: float) -> np.ndarray:
    return np.array([0.5 + R * np.cos(OMEGA * t), R * np.sin(OMEGA * t), Z])


def _run(ctl, h: float, duration: float, clock_param: bool = False):
    """Kinematic loop through the C: q moved by the controller's integrate. Returns the
    times and configurations (n, NQ)."""
    q = np.array(ctl.manifest["extra"]["initial_configuration"], float)
    ctl.reset()
    n = int(round(duration / h)) + 1
    ts, qs = np.arange(n) * h, np.empty((n, q.size))
    for k, t in enumerate(ts):
        p = [R, t] if clock_param else None
        r = ctl.step(q, t, p)
        assert r.status == 0, (k, r.status)
        qs[k] = q
        q = ctl.integrate(q, r.qdot, h)
    return ts, qs


def _errors(ts, qs) -> np.ndarray:
    model = mujoco.MjModel.from_xml_path(str(MODEL))
    data = mujoco.MjData(model)
    return np.array([np.linalg.norm(_flange(model, data, q) - _circle(t))
                     for t, q in zip(ts, qs, strict=True)])


@pytest.mark.slow
def test_the_row_holds_dy_dt_by_finite_differences(built):
    """The step's qdot against the level's least-squares solution with the rows
    b = -K y - dy/dt, y and A from the C's `outputs` at the step's time and dy/dt by
    central differences of the same outputs in time, at configurations near the circle."""
    ctl = built["ff"]
    names = list(ctl.output_names)
    rows = [names.index(n) for n in ("ex", "ey", "c.z")]  # level 1, the only level
    rng = np.random.default_rng(4)
    ts, qs = _run(ctl, 1e-2, 5.2)  # configurations along the circle
    d = 1e-5
    for tau in (0.7, 2.3, 5.1):
        q = qs[int(round(tau / 1e-2))] + rng.normal(0, 0.01, qs.shape[1])
        # the first step after a reset has h = 0: mu = EPS exactly (docs/abi.md); the
        # phase entered tau seconds before it
        ctl.reset()
        ctl.set_phase(0, -tau)
        r = ctl.step(q, 0.0)
        assert r.status == 0
        y, J = ctl.outputs(q, 0.0)
        dy_dt = (ctl.outputs(q, d)[0] - ctl.outputs(q, -d)[0]) / (2 * d)
        b = np.array([-K * y[rows[0]] - dy_dt[rows[0]], -K * y[rows[1]] - dy_dt[rows[1]],
                      K * (Z - y[rows[2]])])
        A = J[rows]
        # min |A qdot - b|^2 + EPS |qdot|^2 (unit joint weights, no bound active)
        want = A.T @ np.linalg.solve(A @ A.T + 1e-6 * np.eye(3), b)
        assert np.abs(r.qdot).max() < 1.0  # well inside the velocity limits (1.92 rad/s)
        assert r.qdot == pytest.approx(want, abs=1e-9)
        assert min(abs(dy_dt[rows[0]]), abs(dy_dt[rows[1]])) > 1e-3  # the term matters
        # the analytic rate of the moving point, negated (the outputs are offsets from it)
        rate = R * OMEGA * np.array([np.sin(OMEGA * tau), -np.cos(OMEGA * tau)])
        assert dy_dt[rows[:2]] == pytest.approx(rate, abs=1e-8)


@pytest.mark.slow
def test_the_circle_is_tracked_with_no_lag_and_the_term_matters(built):
    ts, qs = _run(built["ff"], 1e-3, 10.0)
    e = _errors(ts, qs)
    # first-order decay from e(0) (about 3 cm): e(t) = e(0) exp(-K t) while the decay
    # dominates the O(h) floor
    for t in (0.5, 1.0, 2.0):
        k = int(round(t / 1e-3))
        assert e[k] == pytest.approx(e[0] * np.exp(-K * t), rel=0.03)
    late = e[ts >= 8.0].max()
    assert late < 2e-5
    # O(h): half the step, half the floor
    ts2, qs2 = _run(built["ff"], 2e-3, 10.0)
    late2 = _errors(ts2, qs2)[ts2 >= 8.0].max()
    assert 1.6 < late2 / late < 2.4
    # without dy/dt (the clock a parameter): the steady lag of the first-order law
    # edot = -K e - r omega (-sin, cos) behind the point, r omega / sqrt(K^2 + omega^2) =
    # 24.3 mm, three orders of magnitude above
    ts3, qs3 = _run(built["param"], 1e-3, 10.0, clock_param=True)
    lag = _errors(ts3, qs3)[ts3 >= 8.0]
    assert lag.mean() == pytest.approx(R * OMEGA / np.hypot(K, OMEGA), rel=2e-3)
    assert lag.max() - lag.min() < 1e-5


@pytest.mark.slow
def test_solve_and_analyze_take_time_at_the_phase_start():
    """`solve` solves at elapsed = 0 (the circle's start point); `analyze` evaluates the
    rows at its tau, the feed-forward included."""
    program = Pipeline({}).check_file(SPEC).program
    sol = solve(program)
    outs = dict(sol.outputs)
    assert outs["c.x"] == pytest.approx(0.5 + R, abs=1e-6)
    assert outs["c.y"] == pytest.approx(0.0, abs=1e-6)
    # analyze's numbers at tau: the round rows' bound is -K y - dy/dt (central
    # differences of analyze's own y in tau), and the level keeps its rank 3
    problem = lower(program)
    q = np.array([j.initial for j in program.joints])
    names = list(problem.output_names)
    at = {c.name: k for k, c in enumerate(problem.constraints)}
    for tau in (0.0, 1.3):
        v = evaluate(problem, q, tau)
        dy_dt = (evaluate(problem, q, tau + 1e-6).y - evaluate(problem, q, tau - 1e-6).y) / 2e-6
        for row, out in (("round_x", "ex"), ("round_y", "ey")):
            k = names.index(out)
            _, lb, ub = v.rows[at[row]]
            assert lb[0] == ub[0] == pytest.approx(-K * v.y[k] - dy_dt[k], abs=1e-8)
        level = analyze(program, q, tau).phases[0].levels[0]
        assert level.rank == 3


def test_rate_rows_and_conditions_bound_the_full_rate(tmp_path):
    """`rate ex <= v` on an output of time: A qdot <= v - dy/dt, and a rate condition
    reads A qdot_prev + dy/dt; dy/dt by central differences of y in time (lowering only:
    CasADi evaluates the rows)."""
    import casadi as ca

    text = SPEC.read_text().replace('"../../benchmarks/models/lwr_arm.xml"', f'"{MODEL}"')
    text += ("constraint slow: rate ex <= 0.01 m/s priority 2\n"
             "phase go {\n    activate round_x, round_y, level, slow\n"
             "    next rest when rate ex > 0.02 m/s\n}\nphase rest {\n    activate level\n}\n")
    spec = tmp_path / "rate.itasc"
    spec.write_text(text)
    problem = lower(Pipeline({}).check_file(spec).program)
    rows = next(c for c in problem.constraints if c.name == "slow")
    ins = [problem.q, problem.p, problem.tau, problem.motion[0]]
    f = ca.Function("f", ins, [problem.y, rows.ub, problem.conditions])
    q = np.radians([5.0, 70, -3, -50, 2, 60, 1])
    k = list(problem.output_names).index("ex")
    d = 1e-6
    for tau in (0.4, 3.0):
        y_p = np.array(f(q, [R], tau + d, np.zeros(7))[0]).ravel()
        y_m = np.array(f(q, [R], tau - d, np.zeros(7))[0]).ravel()
        dy_dt = (y_p[k] - y_m[k]) / (2 * d)
        assert abs(dy_dt) > 1e-3
        ub = float(f(q, [R], tau, np.zeros(7))[1])
        assert ub == pytest.approx(0.01 - dy_dt, abs=1e-8)
        # at rest (qdot_prev = 0) the output still moves at dy/dt: the condition holds
        # exactly when dy/dt > 0.02 m/s
        cond = float(f(q, [R], tau, np.zeros(7))[2][0])
        assert cond == float(dy_dt > 0.02)
