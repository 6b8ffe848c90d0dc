"""Pass 1: every declared name into the table (duplicates and reserved names reported), and
the `--set` overrides matched to flags and constants."""

from __future__ import annotations

from ...errors import DuplicateDefinition, UnknownName
from .. import syntax
from ..diagnostics import Note, did_you_mean
from ..source import Span
from .context import Context


def declare(ck: Context) -> None:
    kinds = {
        syntax.Const: "const", syntax.Param: "param", syntax.Flag: "flag",
        syntax.Robot: "robot", syntax.Object: "object", syntax.Frame: "frame",
        syntax.Chain: "chain", syntax.Index: "index", syntax.Synergy: "synergy",
        syntax.Output: "output", syntax.Monitor: "monitor", syntax.Sensor: "sensor",
    }
    seen_local: dict[tuple[str, str], Span] = {}
    tasks = [i for i in ck.spec.items if isinstance(i, syntax.Task)]
    for extra in tasks[1:]:
        ck.error(DuplicateDefinition("a spec has one `task` statement", extra.span,
                                        [Note("the first is here", tasks[0].span)]))
    scenes = [i for i in ck.spec.items if isinstance(i, syntax.Scene)]
    for extra in scenes[1:]:
        ck.error(DuplicateDefinition("a spec has one `scene` statement", extra.span,
                                        [Note("the first is here", scenes[0].span)]))
    limits = [i for i in ck.spec.items if isinstance(i, syntax.Limits)]
    for extra in limits[1:]:
        ck.error(DuplicateDefinition("a spec has one `limits` block", extra.span,
                                        [Note("the first is here", limits[0].span)]))
    for item in ck.spec.items:
        kind = kinds.get(type(item))
        if kind is not None:
            ck.define(item.name, kind, item)
        if isinstance(item, syntax.Import):  # its alias prefixes the imported names
            ck.define(item.alias, "import", item)
        if isinstance(item, syntax.Robot):
            for stmt in item.body:
                if isinstance(stmt, syntax.Group):
                    ck.define(stmt.name, "group", stmt)
        for local_kind, cls in (("constraint", syntax.Constraint), ("phase", syntax.Phase)):
            if isinstance(item, cls):
                key = (local_kind, item.name.name)
                if key in seen_local:
                    ck.error(DuplicateDefinition(
                        f"{local_kind} `{item.name.name}` is defined twice",
                        item.name.span, [Note("first defined here", seen_local[key])]))
                else:
                    seen_local[key] = item.name.span


def apply_overrides(ck: Context) -> None:
    start = Span(1, 1, 1, 2, ck.source.name)
    for key, _text in ck.overrides.items():
        decl = ck.decls.get(key)
        if decl is None or decl.kind not in ("flag", "const"):
            choices = [n for n, d in ck.decls.items() if d.kind in ("flag", "const")]
            ck.error(UnknownName(
                f"--set {key}: no flag or constant `{key}` in this spec"
                + did_you_mean(key, choices), start))
