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
above it; its rows are reported. The start point is the configuration the phase starts
from, so IPOPT finds the optimum the controller can reach (both are local methods).

Relative targets (``-> hold``, ``ramp by d``, ``smooth by d``) are offsets from the value
each output has when the phase starts, as in the closed loop: the phase's start
configuration is the initial one for the first phase and, for a later phase, the solution
of the phases before it on the way there (each solved from where the one before it
ended). A locked joint stays at its start value; each quaternion (a free base, a ball
joint) is kept unit. IPOPT's and CasADi's own messages are captured (``Solution.messages``)
instead of reaching the terminal.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import sys
import tempfile
from collections import deque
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
SINGULAR_OFFSET = 3e-3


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
    # velocity-level constraints (`rate`, `speed`) of the phase: they bound velocities,
    # which the position-level problem does not have, so they are left out
    skipped: tuple[str, ...] = ()
    # the quantity of each coordinate of q ("angle", "length", "quaternion"), for units
    quantities: tuple[str, ...] = ()
    # the phases solved before this one, in order (each from where the one before ended)
    path: tuple[str, ...] = ()
    # what IPOPT and CasADi printed while solving (kept off the terminal)
    messages: str = ""

    @property
    def feasible(self) -> bool:
        return all(lv.met for lv in self.levels[:-1]) if self.levels else True


def _value(e: ir.Expr, params: dict[str, float]) -> float:
    if isinstance(e, ir.Num):
        return e.value
    if isinstance(e, ir.ParamRef):
        return params[e.name] if e.index is None else params[f"{e.name}[{e.index}]"]
    args = [_value(a, params) for a in e.args]
    ops = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
           "/": lambda a, b: a / b, "neg": lambda a: -a, "sin": math.sin, "cos": math.cos,
           "tan": math.tan, "sqrt": math.sqrt, "abs": abs, "atan2": math.atan2}
    return ops[e.op](*args)


@contextlib.contextmanager
def captured_output():
    """Everything written to the process's stdout and stderr (file descriptors 1 and 2:
    IPOPT's banner, CasADi's warnings such as "NLP is overconstrained") goes to a
    temporary file; the list it yields receives the text when the block ends."""
    out: list[str] = []
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    # CasADi's Python bindings print through sys.stdout/sys.stderr, IPOPT (C) to the file
    # descriptors: both are caught
    text = io.StringIO()
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        try:
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
            with contextlib.redirect_stdout(text), contextlib.redirect_stderr(text):
                yield out
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            tmp.seek(0)
            out.append(text.getvalue() + tmp.read().decode("utf-8", "replace"))


def phase_path(program: ir.TaskProgram, phase: str) -> list[str]:
    """The phases from the initial one to `phase` along the transitions (the shortest
    way; `phase` last)."""
    succ = {ph.name: [t.target for t in ph.transitions] for ph in program.phases}
    start = program.phases[0].name
    prev: dict[str, str | None] = {start: None}
    todo = deque([start])
    while todo:
        n = todo.popleft()
        for m in succ[n]:
            if m not in prev:
                prev[m] = n
                todo.append(m)
    if phase not in prev:  # not reachable from the start (the check warns): alone
        return [phase]
    path = [phase]
    while prev[path[-1]] is not None:
        path.append(prev[path[-1]])  # type: ignore[arg-type]
    return path[::-1]


def solve(program: ir.TaskProgram, phase: str | None = None,
          q0: np.ndarray | None = None) -> Solution:
    """Solve the position-level problem of `phase` (default: the last phase), starting
    from `q0` (default: the initial configuration) at the first phase of the way to it."""
    problem = lower(program)
    target = program.phases[-1].name if phase is None else phase
    x = np.array([j.initial for j in program.joints], dtype=float) if q0 is None else \
        np.asarray(q0, dtype=float)
    path = phase_path(program, target)
    messages = []
    sol = None
    with captured_output() as text:
        for name in path:
            sol = _solve_phase(program, problem, name, x)
            x = np.array(sol.q)
    messages.extend(text)
    assert sol is not None
    return Solution(sol.phase, sol.q, sol.joint_names, sol.outputs, sol.levels,
                    sol.ipopt_status, skipped=sol.skipped,
                    quantities=tuple(j.quantity for j in program.joints),
                    path=tuple(path[:-1]), messages="".join(messages))


def _solve_phase(program: ir.TaskProgram, problem, phase: str, start: np.ndarray
                 ) -> Solution:
    """One phase, from configuration `start` (its relative targets from y(start))."""
    ph = next(p for p in program.phases if p.name == phase)
    q, p = problem.q, problem.p
    p_default = ca.DM(problem.param_defaults) if problem.param_defaults else ca.DM(0, 1)
    y = ca.substitute(problem.y, p, p_default) if program.np else problem.y
    # outputs that read `elapsed` are solved for at the phase's start (elapsed = 0): the
    # position-level problem has no time (docs/language.md)
    y = ca.substitute(y, problem.tau, ca.DM(0.0))
    if problem.u is not None:  # uncertain objects: at their prior (docs/uncertainty.md)
        from .estimation import u_prior

        y = ca.substitute(y, problem.u, ca.DM(u_prior(problem.estimator)))
    y_fn = ca.Function("y", [q], [y])
    y0 = np.array(y_fn(start)).ravel()  # the outputs where the phase starts
    out_at = {name: k for k, name in enumerate(problem.output_names)}
    for alias, target in program.aliases:
        out_at[alias] = out_at[target]
    params = {prm.name: prm.default[0] for prm in program.parameters if prm.size == 1}
    params.update({f"{prm.name}[{k}]": v for prm in program.parameters
                   if not prm.name.endswith(".pose") for k, v in enumerate(prm.default)})

    by_level: dict[int, list[tuple[str, ca.SX, ca.SX]]] = {}
    # The rows themselves, imposed once their level is known to be met: (g, lower, upper);
    # an equality's target moves from the output's start value (s = 0) to its target
    # (s = 1), for the continuation below
    s_sym = ca.SX.sym("s")
    exact: dict[int, list[tuple[ca.SX, float, float]]] = {}
    skipped = []
    for name in ph.active:
        c = program.constraint(name)
        if c.rate is not None:
            skipped.append(name)
            continue
        v = []
        for k, out in enumerate(c.outputs):
            yk = y[out_at[out]]
            if c.kind == "equality":
                assert c.target is not None
                target = _value(c.target.end[k], params)
                if c.target.relative:  # `hold`, `by`: from where the phase starts
                    target += float(y0[out_at[out]])
                if target == 0.0 and _at_singular_point(program, out):
                    target = SINGULAR_OFFSET
                err = yk - target
                # the target on the way there: y0 + s (target - y0), the short way round
                step = target - float(y0[out_at[out]])
                if program.output(out).wraps:
                    err = ca.atan2(ca.sin(err), ca.cos(err))
                    step = math.atan2(math.sin(step), math.cos(step))
                err_s = yk - (target - (1 - s_sym) * step)
                if program.output(out).wraps:
                    err_s = ca.atan2(ca.sin(err_s), ca.cos(err_s))
                v.append(err)
                exact.setdefault(c.level, []).append((err_s, 0.0, 0.0))
            else:
                assert c.lower is not None and c.upper is not None
                lo, hi = _value(c.lower[k], params), _value(c.upper[k], params)
                v.append(ca.fmax(0, lo - yk) + ca.fmax(0, yk - hi))
                exact.setdefault(c.level, []).append((yk, lo, hi))
        w = _value(c.weight, params)
        by_level.setdefault(c.level, []).append((name, ca.vertcat(*v), ca.SX(w)))

    # locked joints stay where the phase found them
    lbx = [float(start[i]) if j.locked else j.lower for i, j in enumerate(program.joints)]
    ubx = [float(start[i]) if j.locked else j.upper for i, j in enumerate(program.joints)]
    x = start.copy()
    # every quaternion unit: the kinematics normalises it, so its scale is free otherwise
    fixed: list[tuple[ca.SX, float, float]] = [
        (ca.sumsqr(q[i:i + 4]), 1.0, 1.0) for i, j in enumerate(program.joints)
        if j.quantity == "quaternion" and (i == 0 or
                                           program.joints[i - 1].quantity != "quaternion")]
    results, statuses = [], []
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.tol": 1e-12, "ipopt.constr_viol_tol": 1e-10, "ipopt.max_iter": 500}

    def run(name: str, f: ca.SX, rows: list[tuple[ca.SX, float, float]], x0: np.ndarray,
            s: float = 1.0):
        g = ca.vertcat(*[gk for gk, _, _ in rows]) if rows else ca.SX(0, 1)
        solver = ca.nlpsol(name, "ipopt", {"x": q, "p": s_sym, "f": f, "g": g}, opts)
        sol = solver(x0=x0, p=s, lbx=lbx, ubx=ubx, lbg=[lo for _, lo, _ in rows],
                     ubg=[hi for _, _, hi in rows])
        return np.array(sol["x"]).ravel(), float(sol["f"]), solver.stats()["return_status"]

    def ok(status: str) -> bool:
        return status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")

    for level in sorted(by_level):
        rows = by_level[level]
        f_ls = sum((w * ca.sumsqr(v) for _, v, w in rows), ca.SX(0))
        f_of = ca.Function("f", [q], [f_ls])
        # First as constraints (Newton on the rows themselves: residuals to 1e-10), staying
        # near the last solution; if IPOPT fails on them (rows that vary fast near a
        # chain's singular point), along the way from the start values (s = 1/8 ... 1),
        # as the closed loop moves; only if that fails too, as least squares.
        x_try, _, status = run(f"level{level}_exact", 1e-6 * ca.sumsqr(q - x),
                               fixed + exact[level], x)
        if not ok(status):
            x_try = x
            for s in np.linspace(0.125, 1.0, 8):
                x_try, _, status = run(f"level{level}_on_the_way", 1e-6 * ca.sumsqr(q - x_try),
                                       fixed + exact[level], x_try, float(s))
                if not ok(status):
                    break
        f_try = float(f_of(x_try))
        if ok(status) and f_try <= FEASIBLE_TOL:
            x, fval = x_try, f_try
            fixed.extend((ca.substitute(g, s_sym, 1.0), lo, hi) for g, lo, hi in exact[level])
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
    yv = np.array(y_fn(x)).ravel()
    return Solution(ph.name, tuple(float(v) for v in x), problem.joint_names,
                    tuple(zip(problem.output_names, (float(v) for v in yv), strict=True)),
                    tuple(results), tuple(statuses), skipped=tuple(skipped))
