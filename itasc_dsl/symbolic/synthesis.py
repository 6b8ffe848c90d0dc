"""Symbolic control problem (``problem.py``) -> CasADi functions of one control step.

This module turns the problem that ``lower`` builds into

* :func:`synthesize` -> :class:`Synthesis`: the CasADi functions that the generated C
  evaluates (QP data, hard bounds, outputs) and the static row/phase tables that the
  hand-written C runtime (``codegen/*.c.in``) reads;
* :func:`reference_step_function`: the whole step of one phase (all QPs of the cascade)
  as one CasADi function calling qpOASES through ``ca.conic``, for evaluation from Python.

The exact lexicographic formulation is written down in ``docs/abi.md``; the constants
below are the ones it quotes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import NamedTuple

import casadi as ca

from . import estimation
from .collision_code import CollisionSynthesis, synthesize_collision
from .indices import jacobian_reverse_rows
from .param_checks import check_function
from .problem import (  # noqa: F401 - the formulation's constants, re-exported
    BIG,
    DEP_TOL,
    EPS,
    FIX_TOL,
    MET_TOL,
    PRIMAL_TOL,
    READING_MARGIN,
    READING_MAX,
    RELAX_TOL,
    RETRY_TOL,
    STEP_DAMPING,
    STEP_H_MAX,
    ZERO_TOL,
    ControllerError,
    Phase,
    Rows,
    SymbolicProblem,
    iteration_cap,
    reading_window,
)


@dataclass(frozen=True)
class Synthesis:
    """Everything the emitter needs: CasADi functions and static tables.

    Row ``r`` (0..NR-1) is row ``row_in_constraint[r]`` of constraint
    ``row_constraint[r]``; rows are in constraint order.  ``levels`` are the distinct
    priority levels in order (``level_of_row[r]`` indexes into it).
    """

    problem: SymbolicProblem
    # (q, p, tau[, y0]) -> (At (n x NR), lb, ub, w (NR), lo, hi (n), y, cond); y0 (the
    # outputs at the phase start) only when a relative target uses it (uses_y0)
    data: ca.Function
    bounds: ca.Function  # (q, p) -> (lo, hi): repaired hard bounds, for the safe qdot
    outputs: ca.Function  # (q, p[, u][, tau]) -> (y, dy_dq (ny x n))
    levels: tuple[int, ...]
    row_constraint: tuple[int, ...]
    row_in_constraint: tuple[int, ...]
    level_of_row: tuple[int, ...]
    phase_rows: tuple[tuple[tuple[int, ...], ...], ...]  # [phase][level index] -> rows
    uses_y0: bool = False
    # row r's A depends on q (a chain, frame or index row; a joint row's A is constant):
    # the rows that take part in the step damping
    row_curved: tuple[bool, ...] = ()
    # geometric uncertainty (estimation.py): data and outputs take u = [chi; chid] last,
    # and each sensor has its measurement function (q, chi) -> (h, H, valid)
    uses_u: bool = False
    sensors: tuple[ca.Function, ...] = ()
    # the data function also takes the previous step (qdot_prev, acc_prev, h: acceleration
    # and jerk limits, rate conditions) and the latched monitors (mon), after y0
    uses_motion: bool = False
    uses_monitors: bool = False
    # the data function's last output is W_q's diagonal, a function of p (runtime joint
    # weights, problem.joint_weight_expr)
    uses_wq: bool = False
    # an output reads `elapsed`: the outputs function takes tau (the time in the phase)
    # last, after u
    uses_time: bool = False
    # the collision part of the C (docs/collision.md); None without avoid or clearance
    collision: CollisionSynthesis | None = None
    # row r's A is constant with one nonzero, at joint row_joint[r] (a joint row: a
    # posture or synergy target, a joint band); -1 otherwise, -2 for a collision
    # avoidance row (the collision part computes its A from values it has checked, so the
    # step does not scan it again). The cascade's kernel skips the zeros of joint rows and
    # knows when joint rows fix every joint; it treats -2 as -1.
    row_joint: tuple[int, ...] = ()
    # p -> the gains, weights and speed caps read from runtime parameters, each of which
    # must be finite and > 0 (param_checks.py; problem.param_check_info); None: none
    pcheck: ca.Function | None = None

    @property
    def nq(self) -> int:
        return self.problem.q.numel()

    @property
    def nv(self) -> int:
        """Length of qdot, the QP's variables (NV; NQ unless a joint has more coordinates
        than velocities or is locked)."""
        return self.problem.nv

    @property
    def np_(self) -> int:
        return self.problem.p.numel()

    @property
    def ny(self) -> int:
        return self.problem.y.numel()

    @property
    def nr(self) -> int:
        return len(self.row_constraint)

    @property
    def nc(self) -> int:
        return self.problem.conditions.numel()

    def level_eps(self, phase: int, level: int) -> float:
        """mu of a level in a phase: max(EPS, damping^2) over its active constraints."""
        dampings = [self.problem.constraints[self.row_constraint[r]].damping
                    for r in self.phase_rows[phase][level]]
        return max([EPS] + [d * d for d in dampings])

    @property
    def nmon(self) -> int:
        return len(self.problem.monitor_conditions)

    def data_inputs(self) -> list[str]:
        """The names of the data function's inputs, in order."""
        return (["q", "p", "tau"] + (["y0"] if self.uses_y0 else [])
                + (["u"] if self.uses_u else [])
                + (["qdot_prev", "acc_prev", "h"] if self.uses_motion else [])
                + (["mon"] if self.uses_monitors else [])
                + (["t"] if self.problem.nt else []))

    @property
    def max_level_rows(self) -> int:
        return max((len(r) for ph in self.phase_rows for r in ph), default=0)


# the task name prefixes files and C symbols, and CasADi function names (<name>_data):
# a letter first, no double underscore, none at the end (front/check/program.py checks it)
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)*\Z")


def repaired_bounds(lo: ca.SX, hi: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Hard qdot bounds with ``lo > hi`` resolved (docs/abi.md, "Hard bounds").

    A joint outside its position range can ask for ``K_lim (q_min - q) > qdot_max``: the
    two bounds cross.  Both then collapse to the one nearer zero, which for the standard
    bounds is the velocity limit in the direction back into the range (and 0 if the two
    bounds have opposite signs, which standard bounds never produce).
    """
    bad = lo > hi
    v = ca.if_else(ca.fabs(lo) <= ca.fabs(hi), lo, hi)
    v = ca.if_else(ca.logic_and(lo > 0, hi < 0), 0, v)
    return ca.if_else(bad, v, lo), ca.if_else(bad, v, hi)


def _col(x, m: int, what: str) -> ca.SX:
    x = ca.SX(x)
    if x.numel() == 1 and m != 1:
        x = ca.repmat(x, m, 1)
    if x.shape != (m, 1):
        raise ControllerError(f"{what}: expected shape ({m}, 1), got {x.shape}")
    return x


def validate(problem: SymbolicProblem) -> None:
    """Raise :class:`ControllerError` with a precise message for any malformed field."""
    pr = problem
    if not _NAME.match(pr.name):
        raise ControllerError(f"name {pr.name!r} is not a C identifier that starts with a "
                              "letter and has no double or trailing underscore")
    nq = pr.q.numel()
    if pr.q.shape != (nq, 1) or nq == 0:
        raise ControllerError(f"q must be a non-empty column, got {pr.q.shape}")
    n = pr.nv
    if len(pr.joint_names) != nq or len(pr.joint_weights) != n:
        raise ControllerError("joint_names need one entry per coordinate, joint_weights one "
                              "per velocity")
    if any(not w > 0 for w in pr.joint_weights):
        raise ControllerError("joint_weights must be > 0")
    wx = pr.joint_weight_expr
    if wx is not None and (ca.SX(wx).shape != (n, 1) or ca.depends_on(wx, pr.q)):
        raise ControllerError("joint_weight_expr must be (n, 1), a function of p only")
    if pr.reading_windows and (len(pr.reading_windows) != nq or
                               any(not lo < hi for lo, hi in pr.reading_windows)):
        raise ControllerError("reading_windows needs one [lo, hi] with lo < hi per joint")
    if len(pr.param_names) != pr.p.numel() or len(pr.param_defaults) != pr.p.numel():
        raise ControllerError("param_names and param_defaults need one entry per parameter")
    if len(pr.output_names) != pr.y.numel():
        raise ControllerError("output_names needs one entry per output")
    if pr.tau.numel() != 1:
        raise ControllerError("tau must be a scalar symbol")
    for c in pr.constraints:
        m = c.A.shape[0]
        if c.A.shape[1] != n:
            raise ControllerError(f"constraint {c.name!r}: A has {c.A.shape[1]} columns, not {n}")
        if c.level < 0:
            # level 0: the hard rows of collision avoidance, solved before level 1
            raise ControllerError(f"constraint {c.name!r}: level must be >= 0")
        _col(c.lb, m, f"constraint {c.name!r} lb")
        _col(c.ub, m, f"constraint {c.name!r} ub")
        w = c.weight
        if isinstance(w, (int, float)) and not w > 0:
            raise ControllerError(f"constraint {c.name!r}: weight must be > 0")
        _col(w, m, f"constraint {c.name!r} weight")
    if not pr.phases:
        raise ControllerError("at least one phase is needed")
    nc = pr.conditions.numel()
    for i, ph in enumerate(pr.phases):
        for a in ph.active:
            if not 0 <= a < len(pr.constraints):
                raise ControllerError(f"phase {ph.name!r}: constraint index {a} out of range")
        for tgt, cond in ph.transitions:
            if not 0 <= tgt < len(pr.phases) or not 0 <= cond < nc:
                raise ControllerError(f"phase {i} {ph.name!r}: bad transition ({tgt}, {cond})")
    for what, v in (("qdot_lo", pr.qdot_lo), ("qdot_hi", pr.qdot_hi)):
        if ca.SX(v).shape != (n, 1):
            raise ControllerError(f"{what} must be ({n}, 1)")


def synthesize(problem: SymbolicProblem) -> Synthesis:
    """Build the per-step CasADi functions and the row/phase tables."""
    validate(problem)
    pr = problem
    q, p, tau = pr.q, pr.p, pr.tau
    levels = tuple(sorted({c.level for c in pr.constraints}))
    row_c, row_i, row_l = [], [], []
    for ci, c in enumerate(pr.constraints):
        m = c.A.shape[0]
        row_c += [ci] * m
        row_i += list(range(m))
        row_l += [levels.index(c.level)] * m
    nr = len(row_c)
    # the rows and outputs that the C fills (collision avoidance, docs/collision.md) are
    # left out of the CasADi functions: the rows are not there, the outputs are 0
    cp = pr.collision
    c_rows = {pair.row for pair in cp.pairs if pair.row >= 0} if cp else set()
    c_outs = {k for k, _ in cp.clearances} if cp else set()
    fn = _data_function(pr, c_rows, c_outs)
    data, a_all, y, uses_y0 = fn.data, fn.a_all, fn.y, fn.uses_y0
    lo, hi = repaired_bounds(ca.SX(pr.qdot_lo), ca.SX(pr.qdot_hi))
    name = pr.name
    uses_u = pr.u is not None
    u_in = [pr.u] if uses_u else []
    # the safe qdot's bounds: without acceleration and jerk limits, which need the
    # previous step (a rejected input, a failure: the joints stop as fast as they may)
    safe_lo, safe_hi = (repaired_bounds(ca.SX(pr.safe_bounds[0]), ca.SX(pr.safe_bounds[1]))
                        if pr.safe_bounds is not None else (lo, hi))
    t_last = [pr.tunable] if pr.nt else []  # the tunable values, the last input
    bounds = ca.Function(f"{name}_bounds", [q, p, *t_last],
                         ca.cse([ca.densify(safe_lo), ca.densify(safe_hi)]),
                         ["q", "p"] + (["t"] if pr.nt else []), ["lo", "hi"])
    uses_time = y.numel() > 0 and bool(ca.depends_on(y, tau))
    t_in = [tau] if uses_time else []
    outputs = ca.Function(f"{name}_outputs_cg", [q, p, *u_in, *t_in],
                          ca.cse([ca.densify(y),
                                  ca.densify(jacobian_reverse_rows(y, q, pr.index_outputs))]),
                          ["q", "p"] + (["u"] if uses_u else []) + (["tau"] if uses_time
                                                                     else []),
                          ["y", "dy_dq"])
    sensors = (estimation.sensor_functions(pr.estimator, name, q)
               if pr.estimator is not None else ())
    phase_rows = []
    for ph in pr.phases:
        act = set(ph.active)
        phase_rows.append(tuple(
            tuple(r for r in range(nr) if row_l[r] == li and row_c[r] in act)
            for li in range(len(levels))))
    curved = tuple(row_c[r] in c_rows or bool(ca.depends_on(a_all[r, :], q))
                   for r in range(nr))
    collision = None if cp is None else synthesize_collision(name, cp, q, p)
    return Synthesis(pr, data, bounds, outputs, levels, tuple(row_c), tuple(row_i),
                     tuple(row_l), tuple(phase_rows), uses_y0, curved, uses_u, sensors,
                     fn.uses_motion, fn.uses_monitors, fn.uses_wq, uses_time, collision,
                     # a collision row is not in the data function: never a joint row
                     row_joint=tuple(-2 if row_c[r] in c_rows else _joint_of_row(a_all[r, :])
                                     for r in range(nr)),
                     pcheck=check_function(pr))


class _Data(NamedTuple):
    """The QP data function of a problem and what it reads (see :func:`_data_function`)."""

    data: ca.Function
    a_all: ca.SX  # (NR, NV)
    y: ca.SX  # (NY, 1), the placeholders 0
    uses_y0: bool
    uses_motion: bool
    uses_monitors: bool
    uses_wq: bool


def _data_function(pr: SymbolicProblem, c_rows=frozenset(), c_outs=frozenset()) -> _Data:
    """``(q, p, tau[, y0][, u][, qdot_prev, acc_prev, h][, mon]) -> (At, lb, ub, w, lo, hi,
    y, cond[, wq])`` of a problem, without the constraints ``c_rows`` (the collision
    avoidance rows, the last constraints: At, lb, ub and w cover the rows before them, and
    the C's collision part writes the rest, codegen/collision.c.in) and with the outputs
    ``c_outs`` as placeholders (y = 0) that the C fills."""
    n = pr.nv
    first = min(c_rows) if c_rows else len(pr.constraints)
    # the C writes the data function's rows from row 0 and the collision part's after them
    assert set(c_rows) == set(range(first, len(pr.constraints))), "avoidance rows not last"
    a_blocks, lb_blocks, ub_blocks, w_blocks = [], [], [], []
    for c in pr.constraints[:first]:
        m = c.A.shape[0]
        a_blocks.append(ca.SX(c.A))
        lb_blocks.append(_col(c.lb, m, "lb"))
        ub_blocks.append(_col(c.ub, m, "ub"))
        w_blocks.append(_col(c.weight, m, "weight"))
    if a_blocks:
        a_all = ca.vertcat(*a_blocks)
        lb_all, ub_all, w_all = (ca.vertcat(*b) for b in (lb_blocks, ub_blocks, w_blocks))
    else:
        a_all, lb_all, ub_all, w_all = ca.SX(0, n), ca.SX(0, 1), ca.SX(0, 1), ca.SX(0, 1)
    lo, hi = repaired_bounds(ca.SX(pr.qdot_lo), ca.SX(pr.qdot_hi))
    cond = ca.SX(pr.conditions) if pr.conditions.numel() else ca.SX(0, 1)
    y = ca.SX(pr.y)
    if c_outs:
        y = ca.vertcat(*[ca.SX(0) if k in c_outs else y[k] for k in range(y.numel())])
    uses_y0 = pr.y0 is not None and pr.y0.numel() > 0 and bool(
        ca.depends_on(ca.vertcat(lb_all, ub_all, cond), pr.y0))
    ins, in_names = [pr.q, pr.p, pr.tau], ["q", "p", "tau"]
    if uses_y0:
        ins, in_names = ins + [pr.y0], in_names + ["y0"]
    if pr.u is not None:
        ins, in_names = ins + [pr.u], in_names + ["u"]
    # after u: the previous step and the latched monitors, when something reads them
    reads = ca.vertcat(lb_all, ub_all, cond, lo, hi)
    uses_motion = pr.motion is not None and any(
        v.numel() and bool(ca.depends_on(reads, v)) for v in pr.motion)
    if uses_motion:
        assert pr.motion is not None
        ins, in_names = ins + list(pr.motion), in_names + ["qdot_prev", "acc_prev", "h"]
    uses_monitors = pr.monitors is not None and pr.monitors.numel() > 0
    if uses_monitors:
        ins, in_names = ins + [pr.monitors], in_names + ["mon"]
    if pr.nt:  # the table of tunable values (front/tunable.py), last
        ins, in_names = ins + [pr.tunable], in_names + ["t"]
    uses_wq = pr.joint_weight_expr is not None
    wq_out = [ca.densify(ca.SX(pr.joint_weight_expr))] if uses_wq else []
    # ca.cse merges the structurally identical subexpressions that building the rows
    # separately leaves (the same kinematics in several chains, the index and its
    # gradient): the same values with fewer operations, and less C for gcc to compile.
    data = ca.Function(
        f"{pr.name}_data",
        ins,
        ca.cse([ca.densify(a_all.T), ca.densify(lb_all), ca.densify(ub_all), ca.densify(w_all),
                ca.densify(lo), ca.densify(hi), ca.densify(y), ca.densify(cond), *wq_out]),
        in_names,
        ["At", "lb", "ub", "w", "lo", "hi", "y", "cond"] + (["wq"] if uses_wq else []),
    )
    return _Data(data, a_all, y, uses_y0, uses_motion, uses_monitors, uses_wq)


def _joint_of_row(row: ca.SX) -> int:
    """The joint of a constant row with one nonzero (a joint row), else -1."""
    if not row.is_constant():
        return -1
    values = [float(v) for v in ca.DM(row).full().ravel()]
    nonzero = [j for j, v in enumerate(values) if v != 0.0]
    return nonzero[0] if len(nonzero) == 1 else -1


def _finite_or_inf(x: ca.MX) -> ca.MX:
    """Map the |b| >= BIG convention onto +-inf, as the C code does."""
    return ca.if_else(x >= BIG, ca.inf, ca.if_else(x <= -BIG, -ca.inf, x))


def reference_step_function(syn: Synthesis, phase: int) -> ca.Function:
    """The whole step of ``phase`` as one CasADi function (qpOASES through ``ca.conic``).

    ``(q, p, tau[, y0][, u], h, need) -> (qdot (n), slack (NR; 0 for inactive rows),
    need_next)`` (``u`` = [chi; chid], the uncertainty coordinates and their rates, when
    the program has them): ``h`` is the time since the previous step and ``need`` (one per level of
    ``syn.levels``) the previous step's max w |s| over each level's rows whose A depends
    on q (0 for a first step), which set the step damping; ``need_next`` is this step's,
    for the next. It is the cascade of
    docs/abi.md written with CasADi's QP interface, a second implementation evaluated from
    Python: it keeps the pinned rows as constraints instead of eliminating them, so a
    stage sees dependent equality rows (a level's rows pinned in the null space of the
    ones above). qpOASES handles those; DAQP through ``ca.conic`` did not (it declined
    such stages, off by up to 2.1 rad/s on specs/reach_cartesian.itasc), nor did qrqp.
    """
    pr = syn.problem
    n = syn.nv
    wq = ca.DM(pr.joint_weights)
    qm = ca.MX.sym("q", syn.nq)
    pm = ca.MX.sym("p", syn.np_)
    tm = ca.MX.sym("tau")
    ym = ca.MX.sym("y0", syn.ny)
    hm = ca.MX.sym("h")
    nm = ca.MX.sym("need", len(syn.levels))
    extra = [ym] if syn.uses_y0 else []
    if syn.uses_u:
        extra.append(ca.MX.sym("u", syn.problem.u.numel()))
    # the previous step and the monitors, when the data function reads them (inputs after
    # h and need: qdot_prev, acc_prev, mon)
    later = []
    if syn.uses_motion:
        later += [ca.MX.sym("qdot_prev", n), ca.MX.sym("acc_prev", n)]
    if syn.uses_monitors:
        later.append(ca.MX.sym("mon", syn.nmon))
    motion = later[:2] + [hm] if syn.uses_motion else []
    # the collision rows with their CasADi expressions (the C's data leaves them out)
    data = syn.data if syn.collision is None else _data_function(pr).data
    t_values = [ca.DM(list(pr.tunable_values))] if pr.nt else []
    at, lb, ub, w, lo, hi, _y, _c, *wq_p = data(qm, pm, tm, *extra, *motion,
                                                *later[2 if syn.uses_motion else 0:],
                                                *t_values)
    if wq_p:  # runtime joint weights
        wq = wq_p[0]
    lb, ub = _finite_or_inf(lb), _finite_or_inf(ub)
    h_eff = ca.fmin(ca.fmax(hm, 0), STEP_H_MAX)
    opts = {"error_on_fail": False, "printLevel": "none"}
    slack = ca.MX.zeros(syn.nr, 1)
    fix_lo = ca.MX.zeros(syn.nr, 1)
    fix_hi = ca.MX.zeros(syn.nr, 1)
    need_out = ca.MX.zeros(len(syn.levels), 1)
    fixed_rows: list[int] = []
    stages = [(li, rows) for li, rows in enumerate(syn.phase_rows[phase]) if rows] + [(-1, None)]
    qdot = None
    for k, (li, rows) in enumerate(stages):
        own = list(rows) if rows else []
        mk = len(own)
        nv = n + mk
        ng = len(fixed_rows) + mk
        a_parts, lba, uba = [], [], []
        if fixed_rows:
            a_parts.append(ca.horzcat(at[:, fixed_rows].T, ca.MX.zeros(len(fixed_rows), mk)))
            lba.append(fix_lo[fixed_rows])
            uba.append(fix_hi[fixed_rows])
        if mk:
            a_parts.append(ca.horzcat(at[:, own].T, ca.MX.eye(mk)))
            lba.append(lb[own])
            uba.append(ub[own])
        lbx = ca.vertcat(lo - FIX_TOL, -ca.inf * ca.DM.ones(mk))
        ubx = ca.vertcat(hi + FIX_TOL, ca.inf * ca.DM.ones(mk))
        solver = ca.conic(f"{pr.name}_ref_{phase}_{k}", "qpoases",
                          {"h": ca.Sparsity.dense(nv, nv), "a": ca.Sparsity.dense(ng, nv)}, opts)

        # the step damping raises the level's mu (docs/abi.md); the final stage has mu 1
        mu = (ca.fmax(syn.level_eps(phase, li), STEP_DAMPING * h_eff * nm[li]) if mk
              else 1.0)
        hdiag = [2 * mu * wq] + ([2 * w[own]] if mk else [])
        sol = solver(h=ca.diag(ca.vertcat(*hdiag)), g=ca.MX.zeros(nv),
                     a=ca.vertcat(*a_parts) if ng else ca.MX(0, nv),
                     lba=ca.vertcat(*lba) if ng else ca.MX(0, 1),
                     uba=ca.vertcat(*uba) if ng else ca.MX(0, 1), lbx=lbx, ubx=ubx)
        qdot = sol["x"][:n]
        if not mk:
            break
        v = ca.mtimes(at[:, own].T, qdot)
        s_own = ca.fmin(ca.fmax(v, lb[own]), ub[own]) - v
        curved = [i for i, r in enumerate(own) if syn.row_curved[r]]
        if curved:
            need_out[li] = ca.mmax(w[own][curved] * ca.fabs(s_own[curved]))
        met = ca.logic_and(lb[own] != ub[own], ca.fabs(s_own) <= MET_TOL)
        slack[own] = ca.if_else(met, 0, s_own)
        fix_lo[own] = ca.if_else(met, ca.fmin(lb[own], v) - FIX_TOL, v)
        fix_hi[own] = ca.if_else(met, ca.fmax(ub[own], v) + FIX_TOL, v)
        fixed_rows += own
    qdot = ca.fmin(ca.fmax(qdot, lo), hi)
    later_names = (["qdot_prev", "acc_prev"] if syn.uses_motion else []) + (
        ["mon"] if syn.uses_monitors else [])
    return ca.Function(f"{pr.name}_ref_step_{phase}", [qm, pm, tm, *extra, hm, nm, *later],
                       [qdot, slack, need_out],
                       ["q", "p", "tau"] + (["y0"] if syn.uses_y0 else [])
                       + (["u"] if syn.uses_u else []) + ["h", "need"] + later_names,
                       ["qdot", "slack", "need_next"])
