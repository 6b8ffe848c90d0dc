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
        for stmt in phase.body:
            try:
                if isinstance(stmt, syntax.Activate):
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
                               phase.span))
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


def condition(ck: Context, c: syntax.Condition) -> ir.Condition:
    if isinstance(c, syntax.CondBinary):
        return ir.Condition(c.op, (condition(ck, c.left), condition(ck, c.right)),
                            span=c.span)
    if isinstance(c, syntax.CondNot):
        return ir.Condition("not", (condition(ck, c.operand),), span=c.span)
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
