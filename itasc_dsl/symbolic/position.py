"""Position-level check with IPOPT (``itascc solve``).

The velocity-resolved controller converges to a configuration where the constraints of
its phase hold and the lowest-priority rows are locally optimal. The same problem stated
at position level is a small NLP, solved here level by level (lexicographically):

    level k:  minimise  sum_i w_i v_i(q)^2
              subject to  q_min <= q <= q_max
                          sum_{i in level j} w_i v_i(q)^2 <= f_j* + tol   for every j < k

where ``v_i`` is the violation of row i: ``wrap(y - y_d)`` for an equality (at the end of
its trajectory), ``max(0, y_lo - y) + max(0, y - y_hi)`` smoothed as a squared hinge for a
band. A level whose optimum is above tolerance cannot be met together with the levels
above it; its rows are reported. The start point is the spec's initial configuration, so
IPOPT finds the optimum the controller can reach (both are local methods).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..front import ir
from ..model.chains import CHAIN_KINDS
from .lower import lower

FEASIBLE_TOL = 1e-8  # a level's sum of squared violations below this counts as met

# The chain coordinate whose zero is the chain's singular point (cylindrical r = 0: theta
# and the radial frame, hence alpha..gamma, are undefined there). A position-level target
# of exactly 0 on it is replaced by this offset (m), where the chain is regular; the
# velocity controller only approaches 0 asymptotically and never sits on it either.
SINGULAR_OFFSET = 1e-4


def _at_singular_point(program: ir.TaskProgram, output: str) -> bool:
    out = program.output(output)
    if out.kind != "feature":
        return False
    chain = next(c for c in program.chains if c.name == out.source)
    kind = CHAIN_KINDS.get(chain.chain_type)  # the catalogue's chains, as before
    return kind is not None and kind.singular == out.coordinate


@dataclass(frozen=True)
class LevelResult:
    level: int
    objective: float  # sum of w_i v_i^2 at the solution
    constraints: tuple[str, ...]
    violations: tuple[tuple[str, float], ...]  # constraint -> max |violation| of its rows
    met: bool


@dataclass(frozen=True)
class Solution:
    phase: str
    q: tuple[float, ...]
    joint_names: tuple[str, ...]
    outputs: tuple[tuple[str, float], ...]
    levels: tuple[LevelResult, ...]
    ipopt_status: tuple[str, ...]

    @property
    def feasible(self) -> bool:
        return all(lv.met for lv in self.levels[:-1]) if self.levels else True


def _value(e: ir.Expr, params: dict[str, float]) -> float:
    if isinstance(e, ir.Num):
        return e.value
    if isinstance(e, ir.ParamRef):
        return params[e.name]
    args = [_value(a, params) for a in e.args]
    ops = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
           "/": lambda a, b: a / b, "neg": lambda a: -a, "sin": math.sin, "cos": math.cos,
           "tan": math.tan, "sqrt": math.sqrt, "abs": abs, "atan2": math.atan2}
    return ops[e.op](*args)


def solve(program: ir.TaskProgram, phase: str | None = None,
          q0: np.ndarray | None = None) -> Solution:
    """Solve the position-level problem of `phase` (default: the last phase)."""
    problem = lower(program)
    ph = program.phases[-1] if phase is None else next(
        p for p in program.phases if p.name == phase)
    q, p = problem.q, problem.p
    p_default = ca.DM(problem.param_defaults) if problem.param_defaults else ca.DM(0, 1)
    y = ca.substitute(problem.y, p, p_default) if program.np else problem.y
    if problem.u is not None:  # uncertain objects: at their prior (docs/uncertainty.md)
        from .estimation import u_prior

        y = ca.substitute(y, problem.u, ca.DM(u_prior(problem.estimator)))
    out_at = {name: k for k, name in enumerate(problem.output_names)}
    for alias, target in program.aliases:
        out_at[alias] = out_at[target]
    params = {prm.name: prm.default[0] for prm in program.parameters if prm.size == 1}

    by_level: dict[int, list[tuple[str, ca.SX, ca.SX]]] = {}
    # The rows themselves, imposed once their level is known to be met: (g, lower, upper).
    exact: dict[int, list[tuple[ca.SX, float, float]]] = {}
    for name in ph.active:
        c = program.constraint(name)
        v = []
        for k, out in enumerate(c.outputs):
            yk = y[out_at[out]]
            if c.kind == "equality":
                assert c.target is not None
                target = _value(c.target.end[k], params)
                if target == 0.0 and _at_singular_point(program, out):
                    target = SINGULAR_OFFSET
                err = yk - target
                if program.output(out).wraps:
                    err = ca.atan2(ca.sin(err), ca.cos(err))
                v.append(err)
                exact.setdefault(c.level, []).append((err, 0.0, 0.0))
            else:
                assert c.lower is not None and c.upper is not None
                lo, hi = _value(c.lower[k], params), _value(c.upper[k], params)
                v.append(ca.fmax(0, lo - yk) + ca.fmax(0, yk - hi))
                exact.setdefault(c.level, []).append((yk, lo, hi))
        w = _value(c.weight, params)
        by_level.setdefault(c.level, []).append((name, ca.vertcat(*v), ca.SX(w)))

    lbx = [j.lower for j in program.joints]
    ubx = [j.upper for j in program.joints]
    x = np.array([j.initial for j in program.joints], dtype=float) if q0 is None else q0
    fixed: list[tuple[ca.SX, float, float]] = []
    results, statuses = [], []
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.tol": 1e-12, "ipopt.constr_viol_tol": 1e-10, "ipopt.max_iter": 500}

    def run(name: str, f: ca.SX, rows: list[tuple[ca.SX, float, float]], x0: np.ndarray):
        g = ca.vertcat(*[gk for gk, _, _ in rows]) if rows else ca.SX(0, 1)
        solver = ca.nlpsol(name, "ipopt", {"x": q, "f": f, "g": g}, opts)
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=[lo for _, lo, _ in rows],
                     ubg=[hi for _, _, hi in rows])
        return np.array(sol["x"]).ravel(), float(sol["f"]), solver.stats()["return_status"]

    for level in sorted(by_level):
        rows = by_level[level]
        f_ls = sum((w * ca.sumsqr(v) for _, v, w in rows), ca.SX(0))
        f_of = ca.Function("f", [q], [f_ls])
        # First as constraints (Newton on the rows themselves: residuals to 1e-10), staying
        # near the last solution; only if that is infeasible, as least squares.
        x_try, _, status = run(f"level{level}_exact", 1e-6 * ca.sumsqr(q - x),
                               fixed + exact[level], x)
        f_try = float(f_of(x_try))
        if status in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and \
                f_try <= FEASIBLE_TOL:
            x, fval = x_try, f_try
            fixed.extend(exact[level])
        else:
            x, fval, status = run(f"level{level}", f_ls, fixed, x)
            fixed.append((f_ls, -ca.inf, fval + FEASIBLE_TOL))
        statuses.append(status)
        viol_fn = ca.Function("v", [q], [ca.vertcat(*[ca.mmax(ca.fabs(v)) for _, v, _ in rows])])
        viols = np.array(viol_fn(x)).ravel()
        results.append(LevelResult(level, fval, tuple(n for n, _, _ in rows),
                                   tuple((n, float(vv)) for (n, _, _), vv in zip(rows, viols,
                                                                                  strict=True)),
                                   fval <= FEASIBLE_TOL))
    y_fn = ca.Function("y", [q], [y])
    yv = np.array(y_fn(x)).ravel()
    return Solution(ph.name, tuple(float(v) for v in x), problem.joint_names,
                    tuple(zip(problem.output_names, (float(v) for v in yv), strict=True)),
                    tuple(results), tuple(statuses))
