"""The feed-forward of moving objects (docs/uncertainty.md): every row subtracts
``ydot_u = dy/dp pdot + dy/dchi chid``, the outputs' rate that the objects' motion causes
at fixed q. Checked against finite differences in time of the outputs along the motion
(a twist moving and turning the glass; an uncertainty coordinate moving at its rate), in
the rows' bounds themselves. The closed loops (a moving glass tracked without the lag
v / K) are in tests/test_uncertainty_scenario.py, which shares their controllers."""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from itasc_dsl.pipeline import check_file
from itasc_dsl.symbolic.lower import _Lowering

ROOT = Path(__file__).resolve().parent.parent
KNOWN = ROOT / "examples" / "specs" / "conveyor_grasp.itasc"
ESTIMATED = ROOT / "examples" / "specs" / "conveyor_estimated.itasc"


def _quat_exp(w: np.ndarray, t: float) -> np.ndarray:
    """(w, x, y, z) of the rotation by angle |w| t about w."""
    a = np.linalg.norm(w) * t
    if a == 0:
        return np.array([1.0, 0, 0, 0])
    u = w / np.linalg.norm(w)
    return np.concatenate([[math.cos(a / 2)], math.sin(a / 2) * u])


def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


@pytest.fixture(scope="module")
def known():
    program, _ = check_file(KNOWN)
    low = _Lowering(program)
    return program, low, low.run()


def test_twist_feedforward_is_the_time_derivative_of_the_outputs(known):
    """ydot_u(q, p) against (y(q, p(t + e)) - y(q, p(t - e))) / 2e, with p(t) the glass
    pose moved by a twist (v, w) in the world frame, at random q and twists."""
    program, low, problem = known
    f = ca.Function("f", [low.q, low.p], [low.y, low.ydot_u])
    rng = np.random.default_rng(3)
    q0 = np.array([j.initial for j in program.joints])
    pose0 = np.array(problem.param_defaults[:7])
    wrap = np.array([o.wraps for o in program.outputs])
    for _ in range(5):
        q = q0 + 0.2 * rng.standard_normal(q0.size)
        v, w = 0.05 * rng.standard_normal(3), 0.3 * rng.standard_normal(3)
        quat0 = _quat_mul(_quat_exp(rng.standard_normal(3), 0.2), pose0[3:])

        def p_at(t, v=v, w=w, quat0=quat0):
            pos = pose0[:3] + v * t
            return np.concatenate([pos, _quat_mul(_quat_exp(w, t), quat0), v, w])

        eps = 1e-6
        y_plus = np.array(f(q, p_at(eps))[0]).ravel()
        y_minus = np.array(f(q, p_at(-eps))[0]).ravel()
        dy = y_plus - y_minus
        dy[wrap] = np.arctan2(np.sin(dy[wrap]), np.cos(dy[wrap]))
        fd = dy / (2 * eps)
        ff = np.array(f(q, p_at(0.0))[1]).ravel()
        np.testing.assert_allclose(ff, fd, rtol=1e-5, atol=1e-7)
        assert np.max(np.abs(ff)) > 1e-2  # the glass's motion does move the outputs


def test_rows_subtract_the_feedforward(known):
    """The equality row of `reach` and the band rows of `height`: their bounds with a
    twist minus without it are -ydot_u of their outputs."""
    program, low, problem = known
    names = [c.name for c in problem.constraints]
    rows = {n: problem.constraints[names.index(n)] for n in ("reach", "height")}
    ins = [low.q, low.p, low.tau, low.y0]
    f = ca.Function("rows", ins, [rows["reach"].lb, rows["height"].lb, rows["height"].ub,
                                  low.ydot_u])
    q = np.array([j.initial for j in program.joints])
    p0 = np.array(problem.param_defaults)
    p1 = p0.copy()
    p1[7:13] = [0.01, -0.02, 0.003, 0.1, -0.05, 0.2]
    y0 = np.zeros(program.ny)
    a, b = (np.array(ca.vertcat(*f(q, p, 0.3, y0))).ravel() for p in (p0, p1))
    ff = np.array(f(q, p1, 0.3, y0)[3]).ravel()
    at = {o.name: k for k, o in enumerate(program.outputs)}
    expect = -np.array([ff[at["grasp.r"]], ff[at["grasp.h"]], ff[at["grasp.h"]]])
    np.testing.assert_allclose(b[:3] - a[:3], expect, rtol=1e-12, atol=1e-14)
    assert np.all(np.abs(expect) > 1e-4)


def test_estimated_rates_feed_forward_too():
    """With uncertainty coordinates the rates chid enter the same way: ydot_u(q, u)
    against the finite difference of y(q, chi + chid t) in t."""
    program, _ = check_file(ESTIMATED)
    low = _Lowering(program)
    low.run()
    unc = low.uncertainty
    f = ca.Function("f", [low.q, unc.chi, unc.chid], [low.y, low.ydot_u])
    q = np.array([j.initial for j in program.joints])
    chi, chid = np.array([0.56, 0.28]), np.array([0.004, -0.021])
    eps = 1e-6
    wrap = np.array([o.wraps for o in program.outputs])
    dy = (np.array(f(q, chi + eps * chid, chid)[0]) - np.array(f(q, chi - eps * chid, chid)[0]))
    dy = dy.ravel()
    dy[wrap] = np.arctan2(np.sin(dy[wrap]), np.cos(dy[wrap]))
    ff = np.array(f(q, chi, chid)[1]).ravel()
    np.testing.assert_allclose(ff, dy / (2 * eps), rtol=1e-5, atol=1e-8)
