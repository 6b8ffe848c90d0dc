"""Stable YAML view of the syntax tree (``itascc dump --ast``)."""

from __future__ import annotations

from dataclasses import fields, is_dataclass
from typing import Any

from ..yamlout import dump_yaml
from . import syntax
from .source import Span


def to_plain(node: Any) -> Any:
    if isinstance(node, Span):
        return node.short
    if isinstance(node, syntax.Ident):
        return node.name
    if is_dataclass(node):
        out: dict[str, Any] = {"node": type(node).__name__}
        for f in fields(node):
            if f.name in ("file", "comments", "unit_span", "key_span"):
                continue
            out["at" if f.name == "span" else f.name] = to_plain(getattr(node, f.name))
        return out
    if isinstance(node, tuple):
        return [to_plain(x) for x in node]
    return node


def dump_ast(spec: syntax.Spec) -> str:
    return dump_yaml(to_plain(spec))
