"""`phase` blocks: activated constraints, transitions and their conditions, reachability."""

from __future__ import annotations

from ...errors import (
    BadValue,
    DuplicateDefinition,
    SpecError,
    UnknownName,
    UnreachablePhase,
    WrongType,
)
from .. import ir, syntax
from ..diagnostics import did_you_mean
from ..units import (
    PLAIN,
    QUANTITY_DIMS,
    TIME,
)
from .context import Context
from .outputs import one_scalar, resolve
from .scope import Quiet

#: the name of a constraint made by a `rate` or `speed` statement of `limits` starts so
LIMITS_PREFIX = "limits: "


def phases(ck: Context, constraints: list[ir.Constraint]) -> tuple[ir.Phase, ...]:
    phases = [i for i in ck.spec.items if isinstance(i, syntax.Phase)]
    known = {c.name: c for c in constraints}
    all_constraints = {i.name.name for i in ck.spec.items if isinstance(i, syntax.Constraint)}
    enabled = [c.name for c in constraints if c.enabled]
    if not phases:
        return (ir.Phase("main", tuple(enabled), (), ck.spec.span),)
    names = [p.name.name for p in phases]
    result = []
    activated: set[str] = set()
    edges: dict[str, list[str]] = {n: [] for n in names}
    # the rate and speed limits of the `limits` block hold in every phase
    limits = [c.name for c in constraints if c.name.startswith(LIMITS_PREFIX) and c.enabled]
    for phase in phases:
        active: list[str] = list(limits)
        transitions: list[ir.Transition] = []
        finish: ir.Condition | None = None
        for stmt in phase.body:
            try:
                if isinstance(stmt, syntax.Finish):
                    if finish is not None:
                        raise DuplicateDefinition("a phase has one `finish`", stmt.span)
                    finish = condition(ck, stmt.condition)
                elif isinstance(stmt, syntax.Activate):
                    for n in stmt.names:
                        if n.name not in all_constraints:
                            raise UnknownName(f"unknown constraint `{n.name}`"
                                              + did_you_mean(n.name, all_constraints),
                                              n.span)
                        if n.name in active:
                            raise DuplicateDefinition(f"constraint `{n.name}` is activated "
                                                      "twice in this phase", n.span)
                        activated.add(n.name)
                        c = known.get(n.name)
                        if c is not None and c.enabled:
                            active.append(n.name)
                else:
                    target = stmt.target.name
                    if target not in names:
                        raise UnknownName(f"unknown phase `{target}`"
                                          + did_you_mean(target, names), stmt.target.span)
                    if target == phase.name.name:
                        raise BadValue(f"phase `{target}` cannot go to itself",
                                       stmt.target.span)
                    # the edge counts for reachability even if its condition is wrong
                    edges[phase.name.name].append(target)
                    cond = condition(ck, stmt.condition)
                    transitions.append(ir.Transition(target, cond, stmt.span))
            except SpecError as e:
                ck.error(e)
        result.append(ir.Phase(phase.name.name, tuple(active), tuple(transitions),
                               phase.span, finish=finish))
    reached = {names[0]}
    frontier = [names[0]]
    while frontier:
        for nxt in edges[frontier.pop()]:
            if nxt not in reached:
                reached.add(nxt)
                frontier.append(nxt)
    for phase in phases[1:]:
        if phase.name.name not in reached:
            ck.error(UnreachablePhase(
                f"phase `{phase.name.name}` is never reached: no transition leads to it "
                f"from the first phase `{names[0]}`", phase.name.span))
    for item in ck.spec.items:
        if isinstance(item, syntax.Constraint) and item.name.name not in activated:
            ck.out.warn(f"constraint `{item.name.name}` is not activated by any phase",
                          item.name.span)
    return tuple(result)


def monitor(ck: Context, item: syntax.Monitor) -> None:
    """``monitor NAME: CONDITION`` (a declaration: conditions and ``while`` read it)."""
    cond = condition(ck, item.condition, monitors=False)
    ck.decls[item.name.name].value = item.name.name
    ck.monitors.append(ir.Monitor(item.name.name, cond, item.span))


def condition(ck: Context, c: syntax.Condition, monitors: bool = True) -> ir.Condition:
    """A condition of a transition, a `finish`, a `while` or a monitor (``monitors``:
    whether it may read monitors; a monitor's own condition may not)."""
    if isinstance(c, syntax.CondBinary):
        return ir.Condition(c.op, (condition(ck, c.left, monitors),
                                   condition(ck, c.right, monitors)), span=c.span)
    if isinstance(c, syntax.CondNot):
        return ir.Condition("not", (condition(ck, c.operand, monitors),), span=c.span)
    if isinstance(c, syntax.CondMonitor):
        decl = ck.lookup(c.name, ("monitor",), "monitor")
        if decl is None:
            raise Quiet()
        if not monitors:
            raise WrongType("a monitor's condition cannot read monitors (they are latched "
                            "after it); combine their conditions instead", c.span)
        return ir.Condition("monitor", output=c.name.name, span=c.span)
    if isinstance(c, syntax.CondRate):
        return _rate_condition(ck, c)
    if isinstance(c, syntax.CondElapsed):
        t = ck.number(c.value, TIME, "the time compared with `elapsed`")
        return ir.Condition("elapsed", cmp=c.op, value=t, span=c.span)
    outputs = resolve(ck, c.ref)
    if outputs is None:
        raise Quiet()
    if len(outputs) != 1:
        raise WrongType(one_scalar("a condition compares one output", ck, c.ref, outputs),
                        c.ref.span)
    dims = QUANTITY_DIMS[ck.outputs[outputs[0]].quantity]
    if isinstance(c, syntax.CondCompare):
        v = ck.number(c.value, dims, f"a value compared with `{c.ref.text}`")
        return ir.Condition("compare", output=outputs[0], cmp=c.op, value=v, span=c.span)
    tol = ck.positive(ck.number(c.tolerance, dims, "a tolerance"), c.tolerance.span,
                        "a tolerance")
    v = ck.number(c.value, dims, f"a value compared with `{c.ref.text}`")
    return ir.Condition("within", output=outputs[0], value=v, tolerance=tol, span=c.span)


def _rate_condition(ck: Context, c: syntax.CondRate) -> ir.Condition:
    """``rate REF < v`` / ``rate REF within tol of v`` on one output's rate, ``speed REF
    < v`` on the norm of several outputs' rates, at the previous step."""
    outputs = resolve(ck, c.ref)
    if outputs is None:
        raise Quiet()
    quantities = {ck.outputs[o].quantity for o in outputs}
    dims = QUANTITY_DIMS[quantities.pop()] if len(quantities) == 1 else PLAIN
    vdims = (dims[0], dims[1], dims[2] - 1)
    if c.kind == "speed":
        v = ck.number(c.value, vdims, f"a speed compared with `{c.ref.text}`")
        return ir.Condition("speed", cmp=c.op, value=v, outputs=outputs, span=c.span)
    if len(outputs) != 1:
        raise WrongType(one_scalar("a rate condition compares one output's rate", ck, c.ref,
                                   outputs) + "; `speed` compares the norm of several",
                        c.ref.span)
    v = ck.number(c.value, vdims, f"a rate compared with `{c.ref.text}`")
    if c.tolerance is None:
        return ir.Condition("rate", output=outputs[0], cmp=c.op, value=v, span=c.span)
    tol = ck.positive(ck.number(c.tolerance, vdims, "a tolerance"), c.tolerance.span,
                      "a tolerance")
    return ir.Condition("rate_within", output=outputs[0], value=v, tolerance=tol,
                        span=c.span)
