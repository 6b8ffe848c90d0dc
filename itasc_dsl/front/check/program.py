"""The checked program assembled from the context: its name and every table in order."""

from __future__ import annotations

import hashlib
import re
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
#: the longest task name: it names the files lib<name>.so, <name>.yaml (255 bytes at most
#: on common file systems) and every generated symbol
MAX_NAME = 128
#: prefixes of the controller kernel's own symbols (codegen/kernel.c.in), case-insensitive
RESERVED_PREFIXES = ("itasc_rt",)
_C_PREFIX = re.compile(r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)*\Z")


def task_name_problem(name: str) -> str | None:
    """Why ``name`` cannot prefix a controller's files and C symbols, or None. It must be
    a C identifier that starts with a letter, has no double underscore and does not end
    with one (C reserves such names, and CasADi refuses them in its function names), at
    most MAX_NAME characters, not a C keyword, and not a prefix of the kernel's symbols."""
    if len(name) > MAX_NAME:
        return f"is {len(name)} characters long; at most {MAX_NAME} (it names files)"
    if not _C_PREFIX.match(name):
        return ("must start with a letter and have no double underscore and no underscore "
                "at its end (it prefixes every generated C symbol)")
    if name in C_KEYWORDS:
        return "is a C keyword; the generated code is prefixed with it"
    if name.lower().startswith(RESERVED_PREFIXES):
        return f"starts with `{RESERVED_PREFIXES[0]}`, the prefix of the QP kernel's symbols"
    return None


def name_from_file(file_name: str) -> str:
    """The task name of a spec without a `task` line: its file name's stem made a valid
    one (ASCII letters and digits kept, every other run of characters one `_`)."""
    stem = Path(file_name).stem
    name = re.sub(r"[^A-Za-z0-9]+", "_", stem).strip("_") or "task"
    if not name[0].isalpha():
        name = "task_" + name
    if len(name) > MAX_NAME:  # keep it unique: a hash of the whole stem at the end
        digest = hashlib.sha256(stem.encode("utf-8", "surrogateescape")).hexdigest()[:8]
        name = name[: MAX_NAME - 9].rstrip("_") + "_" + digest
    if task_name_problem(name) is not None:
        name = "task_" + name
    return name


def _printable(file_name: str) -> str:
    """A file name as text the generated files can hold: bytes that are not UTF-8 (kept
    by Python as surrogates) become U+FFFD."""
    return file_name.encode("utf-8", "surrogateescape").decode("utf-8", "replace")


def program(ck: Context, joints: tuple[ir.Joint, ...], constraints: list[ir.Constraint],
             phases: tuple[ir.Phase, ...], scene: str | None,
             velocities: tuple[ir.Velocity, ...] = ()) -> ir.TaskProgram:
    tasks = [i for i in ck.spec.items if isinstance(i, syntax.Task)]
    if tasks:
        name = tasks[0].name.name
        problem = task_name_problem(name)
        if problem is not None:
            raise SpecErrors([BadValue(f"task name `{name}` {problem}",
                                       tasks[0].name.span).diagnostic])
    else:
        name = name_from_file(ck.source.name)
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
        name=name, source=_printable(Path(ck.source.name).name), flags=flags,
        robots=of("robot"), joints=joints, parameters=tuple(ck.params),
        objects=of("object"), frames=of("frame"), chains=of("chain"),
        indices=of("index"), synergies=of("synergy"), outputs=outputs, aliases=aliases,
        constraints=tuple(constraints), levels=levels, limit_gain=ck.limit_gain,
        phases=phases, scene=scene, span=ck.spec.span,
        spec_dir=str(ck.source.directory.resolve()),
        uncertain=tuple(ck.uncertain), sensors=tuple(ck.sensors),
        models=tuple(ck.robot_models[r.name] for r in of("robot")), velocities=velocities,
        monitors=tuple(ck.monitors), weight_params=tuple(ck.weight_params.items()))
