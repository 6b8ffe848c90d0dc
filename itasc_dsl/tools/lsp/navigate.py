"""Go to definition, find references, rename and the outline, over the symbol index.

Locations are ``(path, span)`` with ``path`` None for the document itself. A joint, site
or link is declared in its robot's model file: its definition is the element of that
name there (found in the XML text, ``<joint name="...">``, ``<site ...>``, ``<body ...>``
or URDF ``<link ...>``), else the spec's ``robot`` statement.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ...front import syntax
from ...front.source import Span
from .analysis import model_path
from .document import Snapshot
from .index import FUNCTIONS, PART_KINDS, Key, Symbol
from .lexer import keywords

Location = tuple[Path | None, Span]

RESERVED = ("pi", "world", "q", "elapsed") + FUNCTIONS
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_MODEL_KINDS = ("joint",) + tuple(PART_KINDS)


class RenameError(Exception):
    """A rename that cannot be done; the message says why (shown by the editor)."""


def definition(snap: Snapshot, line: int, column: int) -> list[Location]:
    found = snap.key_at(line, column)
    if found is None or snap.index is None:
        return []
    key = found[0]
    sym = snap.index.symbols.get(key)
    if sym is None:
        return []
    if sym.kind in _MODEL_KINDS:
        return _model_location(snap, sym)
    if sym.span is not None:
        return [(None, sym.span)]
    if sym.kind == "coord":  # a chain type's default coordinate: the chain's type word
        chain = snap.index.lookup(sym.owner or "")
        if chain is not None and isinstance(chain.node, syntax.Chain):
            return [(None, chain.node.chain_type.span)]
    return []


def references(snap: Snapshot, line: int, column: int, include_declaration: bool = True,
               ) -> list[Location]:
    found = snap.key_at(line, column)
    if found is None or snap.index is None or snap.stale:
        return []
    key = found[0]
    if key[0] not in ("name", "constraint", "phase", "joint", "coord") + tuple(PART_KINDS):
        return []
    out: list[Location] = [(None, o.span) for o in snap.index.references(key)
                           if include_declaration or not o.declaration]
    sym = snap.index.symbols.get(key)
    if include_declaration and sym is not None and sym.kind in _MODEL_KINDS:
        out = [loc for loc in _model_location(snap, sym) if loc[0] is not None] + out
    return out


def _model_location(snap: Snapshot, sym: Symbol) -> list[Location]:
    spec, source = snap.spec, snap.parsed.source
    robot = sym.owner or ""
    if spec is None or source is None:
        return []
    path = model_path(spec, source, robot)
    if path is not None:
        where = _find_in_model(path, sym.kind, sym.name)
        if where is not None:
            return [where]
    decl = snap.index.lookup(robot) if snap.index else None
    return [(None, decl.node.path.span)] if decl is not None and isinstance(
        decl.node, syntax.Robot) else []


def _find_in_model(path: Path, kind: str, name: str) -> Location | None:
    """The element declaring ``name`` in a robot file (and the files it includes)."""
    tags = {"joint": "joint", "site": "site", "link": "body|link"}.get(kind, kind)
    pattern = re.compile(r"<(?:" + tags + r")\b[^>]*?\bname\s*=\s*[\"'](" + re.escape(name)
                         + r")[\"']")
    todo, seen = [path], set()
    while todo and len(seen) < 20:
        p = todo.pop(0)
        try:
            key = p.resolve()
            if key in seen:
                continue
            seen.add(key)
            text = p.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        m = pattern.search(text)
        if m is not None:
            start = m.start(1)
            line = text.count("\n", 0, start) + 1
            col = start - (text.rfind("\n", 0, start) + 1) + 1
            return (p, Span(line, col, line, col + len(name), str(p)))
        for inc in re.findall(r"<include\b[^>]*\bfile\s*=\s*[\"']([^\"']+)[\"']", text):
            todo.append(p.parent / inc)
    return None


# ---- rename ------------------------------------------------------------------------------


def prepare_rename(snap: Snapshot, line: int, column: int) -> Span:
    """The span of the name to rename; RenameError when it cannot be renamed here."""
    key, span = _renamable(snap, line, column)
    del key
    return span


def _renamable(snap: Snapshot, line: int, column: int) -> tuple[Key, Span]:
    if snap.index is None or snap.stale:
        raise RenameError("the spec has a syntax error; fix it before renaming")
    occ = snap.index.at(line, column)
    if occ is None:
        raise RenameError("no name here")
    kind = occ.key[0]
    if kind in _MODEL_KINDS:
        raise RenameError(f"`{occ.key[-1]}` is a {kind} of the robot model; rename it in "
                          "the model file")
    sym = snap.index.symbols.get(occ.key)
    if kind not in ("name", "constraint", "phase", "coord") or sym is None:
        raise RenameError(f"`{occ.key[-1]}` is not declared in this spec")
    if sym.span is None:
        raise RenameError(f"`{sym.name}` is a default coordinate of its chain type; list "
                          "the chain's coordinates to rename one")
    return occ.key, occ.span


def rename(snap: Snapshot, line: int, column: int, new_name: str) -> list[Span]:
    """The spans to replace by ``new_name`` (every occurrence of the symbol)."""
    key, _span = _renamable(snap, line, column)
    assert snap.index is not None
    if not _NAME.match(new_name):
        raise RenameError(f"`{new_name}` is not a name (letters, digits and `_`, not "
                          "starting with a digit)")
    if new_name in keywords() or new_name in RESERVED:
        raise RenameError(f"`{new_name}` is a keyword or a reserved name")
    clash = key[:-1] + (new_name,)
    if clash != key and clash in snap.index.symbols:
        raise RenameError(f"`{new_name}` is already declared")
    return [o.span for o in snap.index.references(key)]


# ---- outline -------------------------------------------------------------------------------


@dataclass(frozen=True)
class OutlineItem:
    name: str
    kind: str  # the statement's keyword (or "coordinate", "group")
    detail: str
    span: Span  # the whole statement
    selection: Span  # its name
    children: tuple[OutlineItem, ...] = field(default_factory=tuple)


def outline(spec: syntax.Spec) -> list[OutlineItem]:
    """One item per statement, robots with their groups and chains with their listed
    coordinates as children."""
    out: list[OutlineItem] = []
    for item in spec.items:
        kind = type(item).__name__.lower()
        name = getattr(item, "name", None)
        if isinstance(item, syntax.Scene):
            out.append(OutlineItem(item.path.value, "scene", "scene", item.span, item.path.span))
            continue
        if isinstance(item, syntax.Limits):
            out.append(OutlineItem("limits", "limits", f"{len(item.body)} statements",
                                   item.span, Span(item.span.line, item.span.column,
                                                   item.span.line, item.span.column + 6,
                                                   item.span.file)))
            continue
        if not isinstance(name, syntax.Ident):
            continue
        children: tuple[OutlineItem, ...] = ()
        detail = kind
        if isinstance(item, syntax.Robot):
            detail = f"robot from {item.path.value}"
            children = tuple(OutlineItem(g.name.name, "group", f"{len(g.joints)} joints",
                                         g.span, g.name.span)
                             for g in item.body if isinstance(g, syntax.Group))
        elif isinstance(item, syntax.Chain):
            detail = f"{item.chain_type.name} {item.source.name} -> {item.target.name}"
            children = tuple(OutlineItem(c.name.name, "coordinate", "coordinate", c.span,
                                         c.name.span) for c in item.coordinates)
        elif isinstance(item, syntax.Constraint):
            detail = f"{item.kind} on {item.ref.text}"
        out.append(OutlineItem(name.name, kind, detail, item.span, name.span, children))
    return out
