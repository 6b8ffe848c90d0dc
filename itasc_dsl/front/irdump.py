"""A stable YAML view of the resolved program (``itascc check --dump-ir`` and the IR golden
files): same program, same bytes. Field order is kept, spans are written short, and a
field marked ``OMIT_DEFAULT`` is left out while it has its default (fields added after the
golden files were written: a program that does not use them dumps as before)."""

from __future__ import annotations

import math
from dataclasses import fields, is_dataclass
from typing import Any

from .ir import Condition, Elapsed, FrameRef, Num, Op, OutputRef, ParamRef, TaskProgram
from .source import Span


def to_plain(node: Any) -> Any:
    """IR -> nested dicts/lists of str, int, float, bool; field order kept, spans short."""
    if isinstance(node, Span):
        return node.short
    if isinstance(node, (Num, ParamRef, Op, OutputRef, FrameRef, Elapsed)):
        return node.value if isinstance(node, Num) else str(node)
    if isinstance(node, Condition):
        return {"when": str(node), "at": node.span.short if node.span else None}
    if is_dataclass(node):
        out: dict[str, Any] = {}
        for f in fields(node):
            if f.name in ("spec_dir", "models"):
                continue
            value = getattr(node, f.name)
            if f.metadata.get("omit_default") and value == f.default:
                continue
            out["at" if f.name == "span" else f.name] = to_plain(value)
        return out
    if isinstance(node, tuple):
        if node and all(isinstance(x, tuple) and len(x) == 2 and isinstance(x[0], str)
                        for x in node):
            return {k: to_plain(v) for k, v in node}
        return [to_plain(x) for x in node]
    if isinstance(node, float):
        if math.isinf(node):
            return ".inf" if node > 0 else "-.inf"
        return node
    return node


def dump(program: TaskProgram) -> str:
    """Stable YAML text of the program (golden files)."""
    from ..yamlout import dump_yaml

    return dump_yaml(to_plain(program))
