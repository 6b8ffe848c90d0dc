"""The checked program assembled from the context: its name and every table in order."""

from __future__ import annotations

from pathlib import Path

from ...errors import BadValue, SpecErrors
from .. import ir, syntax
from .context import Context

#: C keywords: the task name prefixes every generated symbol
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto "
    "if inline int long register restrict return short signed sizeof static struct switch "
    "typedef union unsigned void volatile while".split()
)



def program(ck: Context, joints: tuple[ir.Joint, ...], constraints: list[ir.Constraint],
             phases: tuple[ir.Phase, ...], scene: str | None,
             velocities: tuple[ir.Velocity, ...] = ()) -> ir.TaskProgram:
    tasks = [i for i in ck.spec.items if isinstance(i, syntax.Task)]
    if tasks:
        name = tasks[0].name.name
        if name in C_KEYWORDS:
            raise SpecErrors([BadValue(f"task name `{name}` is a C keyword; the generated "
                                       "code is prefixed with it", tasks[0].name.span)
                              .diagnostic])
    else:
        stem = Path(ck.source.name).stem
        name = "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in stem) or "task"
        if name[0].isdigit():
            name = "task_" + name
    values = {n: d.value for n, d in ck.decls.items()}
    kinds = {n: d.kind for n, d in ck.decls.items()}

    def of(kind: str) -> tuple:
        return tuple(values[n] for n in ck.decls if kinds[n] == kind and values[n])

    joint_index = {j.name: i for i, j in enumerate(joints)}
    features = [o for o in ck.outputs.values() if o.kind == "feature"]
    indices = [o for o in ck.outputs.values() if o.kind == "index"]
    joint_outputs = sorted((o for o in ck.outputs.values() if o.kind == "joint"),
                           key=lambda o: joint_index[o.source])
    clearances = [o for o in ck.outputs.values() if o.kind == "clearance"]
    expressions = [o for o in ck.outputs.values() if o.kind == "expression"]
    outputs = tuple(features + indices + clearances + joint_outputs + expressions)
    levels = max((c.level for c in constraints if c.enabled), default=0)
    # (an expression output is an output of its own name, not an alias)
    aliases = tuple((n, values[n]) for n in ck.decls
                    if kinds[n] == "output" and values[n] and values[n] != n)
    flags = tuple((n, bool(values[n])) for n in ck.decls if kinds[n] == "flag")
    return ir.TaskProgram(
        name=name, source=Path(ck.source.name).name, flags=flags,
        robots=of("robot"), joints=joints, parameters=tuple(ck.params),
        objects=of("object"), frames=of("frame"), chains=of("chain"),
        indices=of("index"), synergies=of("synergy"), outputs=outputs, aliases=aliases,
        constraints=tuple(constraints), levels=levels, limit_gain=ck.limit_gain,
        phases=phases, scene=scene, span=ck.spec.span,
        spec_dir=str(ck.source.directory.resolve()),
        uncertain=tuple(ck.uncertain), sensors=tuple(ck.sensors),
        models=tuple(ck.robot_models[r.name] for r in of("robot")), velocities=velocities,
        monitors=tuple(ck.monitors), weight_params=tuple(ck.weight_params.items()))
