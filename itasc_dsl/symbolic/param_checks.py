"""Values read from runtime parameters that the language requires to be positive.

`check` refuses a gain, a weight or a `speed` cap that is not positive where it is a
constant, and where it is an expression of runtime parameters (`gain k`, `weight 2 * w`,
`speed ... <= v`) it refuses one that is not positive at the parameters' defaults
(front/check/constraints.py, ``positive_value``). At run time ``p`` can still make it
zero or negative: a negative gain drives the output away from its target, exponentially,
while every step reports OK. So the controller evaluates these values from ``p`` at every
step, before anything changes, and refuses the step (REJECTED_INPUT, nothing changed, the
safe qdot: docs/abi.md) where one is not finite and positive; `last_constraint()` then
names the constraint it belongs to.

Nothing else that must be positive can read a parameter: dampings, durations, profile
speeds and accelerations, tolerances, limits and the `avoid` options must be known at
compile time, and a joint weight read from p is checked by the step itself (its range
[WQ_MIN, WQ_MAX], codegen/step.c.in). A spec without such a value has no check, and its
step is what it was.
"""

from __future__ import annotations

import dataclasses

import casadi as ca

from ..front import ir
from ..front.tunable import is_tunable_ref
from .problem import ParamCheck, SymbolicProblem


def _reads(e: ir.Expr, param_at: dict[str, int]) -> tuple[int, ...]:
    """The entries of p that ``e`` reads, in order of first use (table entries are not
    p: they are constants of the build)."""
    found: list[int] = []
    stack = [e]
    while stack:
        x = stack.pop()
        if isinstance(x, ir.ParamRef) and not is_tunable_ref(x):
            k = param_at[x.name] + (x.index or 0)
            if k not in found:
                found.append(k)
        elif isinstance(x, ir.Op):
            stack.extend(reversed(x.args))
    return tuple(found)


def _positive_values(c: ir.Constraint) -> list[tuple[str, ir.Expr]]:
    """(option, value) of every value of ``c`` that must be positive."""
    if c.rate == "speed":
        assert c.upper is not None
        return [("speed", c.upper[0])]
    out = [("gain", g) for g in (c.gains or (c.gain,))] if c.rate is None else []
    return out + [("weight", w) for w in (c.weights or (c.weight,))]


def attach(problem: SymbolicProblem, lw) -> SymbolicProblem:
    """``problem`` with the checks of the program ``lw`` (lower._Lowering, after its run)
    lowered: ``param_checks`` (k, 1) as functions of p, ``param_check_info`` and the
    manifest's ``extra.parameter_checks``; unchanged when there are none."""
    enabled = [c for c in lw.program.constraints if c.enabled]  # the problem's order
    values: list[ca.SX] = []
    info: list[ParamCheck] = []
    for ci, c in enumerate(enabled):
        seen: set[tuple[str, ir.Expr]] = set()
        for option, e in _positive_values(c):
            reads = _reads(e, lw.param_at)
            if not reads or (option, e) in seen:
                continue
            seen.add((option, e))
            values.append(lw.value(e))
            info.append(ParamCheck(ci, option, str(e), reads))
    if not info:
        return problem
    names = problem.param_names
    manifest = [{"constraint": problem.constraints[k.constraint].name, "option": k.option,
                 "value": k.expression, "parameters": [names[i] for i in k.parameters]}
                for k in info]
    return dataclasses.replace(
        problem, param_checks=ca.vertcat(*values), param_check_info=tuple(info),
        extra_manifest=problem.extra_manifest | {"parameter_checks": manifest})


def check_function(problem: SymbolicProblem) -> ca.Function | None:
    """``<name>_pcheck(p) -> v``: the checked values (k,), each of which must be finite
    and positive; None without any."""
    if problem.param_checks is None:
        return None
    return ca.Function(f"{problem.name}_pcheck", [problem.p],
                       [ca.densify(ca.SX(problem.param_checks))], ["p"], ["v"])
