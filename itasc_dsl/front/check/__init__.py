"""AST + robot models -> IR: bind names, check dimensions, types and units, size vectors.

Every statement is checked even after an earlier one failed, so a user sees all the
errors of a spec at once (sorted by position). A statement that fails is left out of the
program, and later statements that depend on it do not repeat the complaint.

One module per statement family; the order in which they run is the table below. Units
are in ``front/units.py``; the warnings about what cannot hold together, which need a
complete program, in ``front/feasibility.py``.

Adding a statement kind: a function ``family.kind(ck, item)`` in the family it belongs to
(or a new module), and its entry in ``DECLARATION_PASSES`` (declarations other statements
refer to) or in ``check`` below (statements that only use declarations).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from .. import ir, syntax
from ..diagnostics import Diagnostic
from ..feasibility import feasibility_warnings
from ..source import Source
from . import (
    chains,
    constraints,
    declare,
    frames,
    limits,
    outputs,
    phases,
    program,
    robots,
    uncertainty,
    values,
)
from .context import Context

__all__ = ["check", "DECLARATION_PASSES"]

Handler = Callable[[Context, Any], Any]

#: Declarations, one pass per row, each in source order: values first, then robots (their
#: joints, groups, links and sites), then what is built on them, so that a statement may
#: refer to one declared further down in the file.
DECLARATION_PASSES: tuple[dict[type, Handler], ...] = (
    {syntax.Flag: values.flag, syntax.Const: values.const, syntax.Param: values.param},
    {syntax.Robot: robots.robot},
    {syntax.Object: frames.object_},
    {syntax.Frame: frames.frame},
    {syntax.Chain: chains.chain, syntax.Index: chains.index, syntax.Synergy: chains.synergy},
    {syntax.Output: outputs.output},
    {syntax.Monitor: phases.monitor},
)


def check(spec: syntax.Spec, source: Source, overrides: Mapping[str, str] | None = None,
          ) -> tuple[ir.TaskProgram, list[Diagnostic]]:
    """Check a parsed spec. Returns the program and its warnings; raises SpecErrors."""
    from ..imports import resolve_imports

    spec = resolve_imports(spec, source)  # imported items, their names prefixed
    ck = Context(spec, source, dict(overrides or {}))
    ck.output_hook = outputs.output_value
    declare.declare(ck)
    declare.apply_overrides(ck)
    for handlers in DECLARATION_PASSES:
        for item in spec.items:
            handler = handlers.get(type(item))
            if handler is not None and ck.owns(item.name, item):
                ck.guarded(handler, item)
    uncertainty.uncertainty(ck)  # `uncertain` blocks, then `sensor`s: on objects and frames
    for item in spec.items:
        if isinstance(item, syntax.Limits):
            ck.guarded(limits.limits, item)
    joints = limits.joints(ck)
    checked = []
    for item in spec.items:
        if isinstance(item, syntax.Constraint):
            c = ck.guarded(constraints.constraint, item)
            if c is not None:
                checked.append(c)
        elif isinstance(item, syntax.Limits):
            for stmt in item.body:  # rate and speed limits: above every priority
                if isinstance(stmt, syntax.RateLimit):
                    c = ck.guarded(constraints.rate_limit, stmt)
                    if c is not None:
                        checked.append(c)
    checked = constraints.levels(ck, checked)
    phase_list = phases.phases(ck, checked)
    scene = frames.scene(ck)
    ck.out.raise_if_errors()
    result = program.program(ck, joints, checked, phase_list, scene,
                             limits.velocities(ck, joints))
    # Only a spec without errors is complete enough to say what cannot hold together.
    ck.out.items.extend(feasibility_warnings(result, ck.band_spans, ck.robot_models))
    return result, ck.out.warnings
