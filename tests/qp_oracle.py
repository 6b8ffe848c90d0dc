"""An independent lexicographic solver, the oracle of the controller tests.

It shares no code with ``itasc_dsl.symbolic.synthesis`` or the generated C: it evaluates the
symbolic problem's fields itself, eliminates the pinned equalities with an SVD null space
in joint-velocity coordinates (the C uses Householder reflections in weighted
coordinates), and solves every stage with quadprog (Goldfarb-Idnani, a primal-dual
method on the full Hessian, where the C hands DAQP a scaled least-distance problem).

The definition it implements is docs/abi.md, "The QP cascade":

level k (1..L, the rows of the phase's active constraints; a level without rows is
skipped), mu_k = max(1e-6, damping^2 of the level's constraints):
    min_{qdot, s}  sum_i w_i s_i^2 + mu_k qdot' Wq qdot
    s.t. lo <= qdot <= hi                                 (hard, widened by TOL)
         lb_i <= a_i' qdot + s_i <= ub_i                  (this level; s_i = 0 if lb = ub
                                                           is not required: slack is free)
         a_j' qdot = v_j            for rows j above that are equalities or were not met
         lb_j - TOL <= a_j' qdot <= ub_j + TOL   for band rows j above that were met
    where v_j = a_j' qdot_j at the solution of row j's level, and "met" means
    |clip(v_j, lb_j, ub_j) - v_j| <= MET_TOL (1e-7); a met row's band is widened to hold
    v_j.
    step damping: mu_k is raised to h max w_i |s_i| (h the time since the previous step,
    capped at 1 s) over the level's rows whose A depends on q, with s_i their slack at the
    previous step (`prev`, when it was in the same phase).
final:
    min_qdot  qdot' Wq qdot  subject to the same pinned rows and the hard bounds,
    then qdot is clipped to [lo, hi].
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import quadprog

INF = 1e20
EPS = 1e-6
TOL = 1e-9
MET_TOL = 1e-7
STEP_DAMPING = 1.0
STEP_H_MAX = 1.0


@dataclass
class OracleResult:
    qdot: np.ndarray
    slack: dict  # level -> slack vector of that level's active rows (constraint order)
    rows: dict  # level -> list of (constraint index, row index)
    need: dict  # level -> max w |s| over its rows whose A depends on q (the step damping)
    phase: int


def _bounds_fixed(lo, hi):
    """Crossed bounds (joint outside its range) collapse to the one nearer zero."""
    lo, hi = lo.copy(), hi.copy()
    for j in range(lo.size):
        if lo[j] > hi[j]:
            v = 0.0 if (lo[j] > 0 > hi[j]) else (lo[j] if abs(lo[j]) <= abs(hi[j]) else hi[j])
            lo[j] = hi[j] = v
    return lo, hi


def u_at_prior(problem) -> list:
    """``[(u, value)]``: a program's uncertainty coordinates and their rates
    (docs/uncertainty.md) at the prior mean, what a controller that has had no reading
    uses at its first step; [] without any."""
    est = getattr(problem, "estimator", None)
    if est is None:
        return []
    chi = list(est.x0[:est.nu])
    rates = [est.x0[v] if v >= 0 else 0.0 for v in est.velocity_of]
    return [(problem.u, np.array(chi + rates, float))]


def _numeric(problem, q, p, tau, y0=None, motion=None):
    """Evaluate every constraint's A, lb, ub, w (and which rows of A depend on q) and the
    hard bounds at (q, p, tau), with
    y0 the outputs at the phase start (default: the outputs at q, a phase just begun) and
    uncertainty coordinates at their prior (u_at_prior),
    motion the previous step (qdot_prev, acc_prev, h; default: at rest, h = 0), with no
    monitor latched (a phase just begun)."""
    args = [problem.q, problem.p, problem.tau]
    vals = [np.asarray(q, float), np.asarray(p, float), float(tau)]
    for sym, value in u_at_prior(problem):
        args.append(sym)
        vals.append(value)
    if getattr(problem, "y0", None) is not None:
        if y0 is None:
            y0 = ca.Function("y", args[:2] + args[3:], [problem.y])(*vals[:2], *vals[3:])
        args.append(problem.y0)
        vals.append(np.asarray(y0, float).reshape(-1))
    if getattr(problem, "motion", None) is not None:
        n = problem.nv
        args += list(problem.motion)
        vals += list(motion) if motion is not None else [np.zeros(n), np.zeros(n), 0.0]
    if getattr(problem, "monitors", None) is not None:
        args.append(problem.monitors)
        vals.append(np.zeros(problem.monitors.numel()))

    def ev(e):
        return np.array(ca.Function("e", args, [ca.densify(ca.SX(e))])(*vals))

    cons = []
    for c in problem.constraints:
        m = c.A.shape[0]
        w = ev(c.weight).reshape(-1)
        A = ca.SX(c.A)
        curved = np.array([bool(ca.depends_on(A[i, :], problem.q)) for i in range(m)], bool)
        cons.append((ev(c.A).reshape(m, -1), ev(c.lb).reshape(-1), ev(c.ub).reshape(-1),
                     np.broadcast_to(w, (m,)).copy(), curved))
    return cons, ev(problem.qdot_lo).reshape(-1), ev(problem.qdot_hi).reshape(-1)


def _null_space(E, n):
    """Orthonormal N with E N = 0 (SVD, rank at a relative 1e-10)."""
    if not E:
        return np.eye(n)
    _U, S, Vt = np.linalg.svd(np.array(E))
    rank = int(np.sum(S > 1e-10 * max(S.max(), 1.0)))
    return Vt[rank:].T


def _stage(n, wq, mu, x0, N, lo, hi, pinned_ineq, rows):
    """One stage; rows = (A, lb, ub, w) of the level (None for the final stage)."""
    r = N.shape[1]
    m = 0 if rows is None else rows[0].shape[0]
    if r == 0 and m == 0:
        return x0, np.zeros(0)
    G = np.zeros((r + m, r + m))
    a = np.zeros(r + m)
    G[:r, :r] = 2 * mu * N.T @ np.diag(wq) @ N
    a[:r] = -2 * mu * N.T @ (wq * x0)
    if m:
        G[r:, r:] = 2 * np.diag(rows[3])
    G += 1e-14 * np.eye(r + m)  # quadprog wants strictly positive definite
    eq, eqb, ge, geb = [], [], [], []

    def band(coef, low, high):
        if low > -INF:
            ge.append(coef)
            geb.append(low)
        if high < INF:
            ge.append(-coef)
            geb.append(-high)

    for j in range(n):
        c = np.concatenate([N[j], np.zeros(m)])
        if np.linalg.norm(N[j]) > 1e-12:
            band(c, lo[j] - TOL - x0[j], hi[j] + TOL - x0[j])
    for arow, low, high in pinned_ineq:
        c = np.concatenate([arow @ N, np.zeros(m)])
        if np.linalg.norm(c) > 1e-12:
            off = arow @ x0
            band(c, low - off, high - off)
    n_pinned = len(ge)
    if m:
        A, lb, ub, _w = rows
        for i in range(m):
            c = np.concatenate([A[i] @ N, np.eye(m)[i]])
            off = A[i] @ x0
            if lb[i] == ub[i]:
                eq.append(c)
                eqb.append(lb[i] - off)
            else:
                band(c, lb[i] - off, ub[i] - off)
    C = np.array(eq + ge).reshape(-1, r + m)
    # z = 0 (the previous stage's qdot) satisfies every inequality up to rounding; make
    # that exact so that quadprog never sees a pinned band as inconsistent by 1e-15.
    b = np.array(eqb + [min(v, 0.0) - 1e-12 if i < n_pinned else v for i, v in enumerate(geb)])
    if C.shape[0] == 0:
        x = np.linalg.solve(G, a)
    else:
        x = quadprog.solve_qp(G, a, C.T.copy(), b, len(eq))[0]
    return x0 + N @ x[:r], x[r:]


def solve(problem, q, p, tau, phase: int, y0=None, h: float = 0.0,
          prev: OracleResult | None = None) -> OracleResult:
    """One step at (q, p, tau) in `phase`; h and prev: the time since the previous step
    and its result (None: the first step)."""
    n = problem.nv  # qdot's length: NQ unless a robot has a base, ball or locked joints
    # the previous step's command (at rest before a first step; a first step with h = 0
    # made no acceleration), for acceleration and jerk limits and rate conditions
    motion = (prev.qdot if prev is not None else np.zeros(n), np.zeros(n),
              min(max(h, 0.0), STEP_H_MAX))
    cons, lo, hi = _numeric(problem, q, p, tau, y0, motion)
    lo, hi = _bounds_fixed(lo, hi)
    wq = np.asarray(problem.joint_weights, float)
    if getattr(problem, "joint_weight_expr", None) is not None:  # runtime joint weights
        wq = np.array(ca.Function("wq", [problem.p], [problem.joint_weight_expr])(
            np.asarray(p, float))).ravel()
    active = sorted(problem.phases[phase].active)
    levels = sorted({problem.constraints[i].level for i in active})
    E = [np.eye(n)[j] for j in range(n) if lo[j] == hi[j]]
    pinned_ineq = []
    slacks, rowsets, needs = {}, {}, {}
    h = min(max(h, 0.0), STEP_H_MAX)
    # The affine set {E qdot = e} is x0 + N z with x0 the previous stage's solution, which
    # satisfies every pinned row (to the solver's accuracy); the first x0 is 0 clipped to
    # the bounds, which fixes the joints whose bounds coincide.
    qdot = np.clip(np.zeros(n), lo, hi)
    for lvl in levels:
        members = [ci for ci in active if problem.constraints[ci].level == lvl]
        A = np.vstack([cons[ci][0] for ci in members])
        lb = np.concatenate([cons[ci][1] for ci in members])
        ub = np.concatenate([cons[ci][2] for ci in members])
        w = np.concatenate([cons[ci][3] for ci in members])
        curved = np.concatenate([cons[ci][4] for ci in members])
        mu = max([EPS] + [problem.constraints[ci].damping ** 2 for ci in members])
        if prev is not None and prev.phase == phase:
            mu = max(mu, STEP_DAMPING * h * prev.need.get(lvl, 0.0))
        qdot, _ = _stage(n, wq, mu, qdot, _null_space(E, n), lo, hi, pinned_ineq,
                         (A, lb, ub, w))
        v = A @ qdot
        s = np.clip(v, lb, ub) - v
        needs[lvl] = float(np.max((w * np.abs(s))[curved], initial=0.0))
        for i in range(A.shape[0]):
            if lb[i] != ub[i] and abs(s[i]) <= MET_TOL:
                s[i] = 0.0
                pinned_ineq.append((A[i], min(lb[i], v[i]) - TOL, max(ub[i], v[i]) + TOL))
            else:
                E.append(A[i])
        slacks[lvl] = s
        rowsets[lvl] = [(ci, r) for ci in members for r in range(cons[ci][0].shape[0])]
    qdot, _ = _stage(n, wq, 1.0, qdot, _null_space(E, n), lo, hi, pinned_ineq, None)
    return OracleResult(np.clip(qdot, lo, hi), slacks, rowsets, needs, phase)
