"""``import "PATH" as NAME``: another spec's declarations and constraints, names kept
apart (issue 14, item 11).

An imported spec (a robot set-up, a library of constraints) is parsed like any spec and
its items are put in place of the import statement with every name it declares prefixed
``NAME.``: its frame ``tool`` is ``setup.tool`` to the importing spec, its chain ``c``
gives the outputs ``setup.c.x``, its constraint ``reach`` is activated as
``setup.reach``. Two imports may each declare ``tool``. Joint names stay as the robot file
gives them (they are the model's, and must be unique in a scene anyway). Its robot paths
are taken relative to its own folder. Every node keeps its span in the imported file, so a
diagnostic points there (the command line draws its caret from that file's text).

An imported spec holds declarations, constraints, monitors and imports of its own; a
`task`, `scene`, `limits` or `phase` belongs to the importing spec (an error). Imports
nest up to ``MAX_DEPTH`` deep; a cycle is an error.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any

from ..errors import SourceProblem, SpecErrors, WrongType
from . import syntax
from .source import Source, Span

__all__ = ["resolve_imports", "MAX_DEPTH"]

MAX_DEPTH = 8

# Declarations whose name an import prefixes (`group` inside a robot too)
_DECLARATIONS = (syntax.Const, syntax.Param, syntax.Flag, syntax.Robot, syntax.Object,
                 syntax.Frame, syntax.Chain, syntax.Index, syntax.Synergy, syntax.Output,
                 syntax.Monitor, syntax.Constraint)
_FORBIDDEN = {syntax.Task: "task", syntax.Scene: "scene", syntax.Limits: "limits",
              syntax.Phase: "phase"}


def resolve_imports(spec: syntax.Spec, source: Source) -> syntax.Spec:
    """The spec with every import replaced by the imported items (names prefixed) and
    every reference to them (``setup.tool``, ``setup.c.z``) joined into one name.
    Raises SpecErrors (located in the file at fault)."""
    if not any(isinstance(i, syntax.Import) for i in spec.items):
        return spec
    return _resolve(spec, source, (), 0)


def _resolve(spec: syntax.Spec, source: Source, chain: tuple[str, ...],
             depth: int) -> syntax.Spec:
    from .parser import parse, read_source

    aliases = {i.alias.name for i in spec.items if isinstance(i, syntax.Import)}
    items: list[Any] = []
    errors = []
    for item in spec.items:
        if not isinstance(item, syntax.Import):
            items.append(item)
            continue
        if depth >= MAX_DEPTH:
            errors.append(SourceProblem(f"imports nested more than {MAX_DEPTH} deep",
                                        item.path.span))
            continue
        path = source.directory / item.path.value
        key = str(path.resolve())
        if key in chain or (source.path is not None and key == str(source.path.resolve())):
            errors.append(SourceProblem(f"`{item.path.value}` imports itself (a cycle)",
                                        item.path.span))
            continue
        display = os.path.normpath(os.path.join(os.path.dirname(source.name),
                                                item.path.value))
        try:
            imported_source = read_source(path, display)
        except SpecErrors as e:  # missing, unreadable, binary: located at the import
            errors.append(SourceProblem(f"cannot import `{item.path.value}`: "
                                        + "; ".join(d.message for d in e.diagnostics),
                                        item.path.span))
            continue
        # a syntax error or an import problem inside it is located there
        imported = _resolve(parse(imported_source), imported_source,
                            chain + (key,) + ((str(source.path.resolve()),)
                                              if source.path else ()), depth + 1)
        bad = [i for i in imported.items if type(i) in _FORBIDDEN]
        for i in bad:
            errors.append(WrongType(
                f"an imported spec holds declarations and constraints; its "
                f"`{_FORBIDDEN[type(i)]}` belongs to the importing spec", i.span))
        if bad:
            continue
        items.extend(_prefixed(imported, item.alias.name, imported_source, source))
        items.append(item)  # kept: the checker declares its alias
    if errors:
        raise SpecErrors([e.diagnostic for e in errors])
    joined = tuple(_join_refs(i, aliases) for i in items)
    return dataclasses.replace(spec, items=joined)


# ---- prefixing an imported spec -----------------------------------------------------------


def _declared(spec: syntax.Spec) -> set[str]:
    names = set()
    for item in spec.items:
        if isinstance(item, _DECLARATIONS):
            names.add(item.name.name)
        if isinstance(item, syntax.Robot):
            names.update(s.name.name for s in item.body if isinstance(s, syntax.Group))
    return names


def _prefixed(spec: syntax.Spec, alias: str, imported: Source, importer: Source,
              ) -> list[Any]:
    names = _declared(spec)
    out = []
    for item in spec.items:
        item = _Renamer(names, alias).node(item)
        if isinstance(item, syntax.Robot):  # its model, relative to the importer's folder
            target = imported.directory / item.path.value
            rel = os.path.relpath(target, importer.directory)
            item = dataclasses.replace(item, path=dataclasses.replace(item.path, value=rel))
        out.append(item)
    return out


class _Renamer:
    """Rebuilds nodes with every name of ``names`` prefixed ``alias.``: declarations and
    references alike, but not what names something else (coordinates, sites and links,
    the joints of a group, the parts of a reference after its first)."""

    def __init__(self, names: set[str], alias: str) -> None:
        self.names = names
        self.alias = alias

    def ident(self, i: syntax.Ident) -> syntax.Ident:
        return syntax.Ident(f"{self.alias}.{i.name}", i.span) if i.name in self.names else i

    def node(self, n: Any) -> Any:
        if isinstance(n, syntax.Ident):
            return self.ident(n)
        if isinstance(n, syntax.Name):
            return (syntax.Name(f"{self.alias}.{n.name}", n.span) if n.name in self.names
                    else n)
        if isinstance(n, syntax.Ref):
            if n.parts[0].name == "q" and len(n.parts) >= 2:  # q.GROUP: the group's name
                return dataclasses.replace(n, parts=(n.parts[0], self.ident(n.parts[1]))
                                           + n.parts[2:])
            return dataclasses.replace(n, parts=(self.ident(n.parts[0]),) + n.parts[1:])
        if isinstance(n, tuple):
            return tuple(self.node(x) for x in n)
        if isinstance(n, (syntax.Coordinate, syntax.Comment, syntax.Str, Span)):
            return n
        if isinstance(n, syntax.Group):
            return dataclasses.replace(n, name=self.ident(n.name))
        if isinstance(n, syntax.Frame) and n.part in ("site", "link"):
            return dataclasses.replace(n, name=self.ident(n.name), on=self.ident(n.on),
                                       position=self.node(n.position),
                                       orientation=self.node(n.orientation))
        if isinstance(n, syntax.Chain):
            return dataclasses.replace(n, name=self.ident(n.name),
                                       source=self.ident(n.source),
                                       target=self.ident(n.target))
        if dataclasses.is_dataclass(n) and not isinstance(n, type):
            changes = {f.name: self.node(getattr(n, f.name)) for f in dataclasses.fields(n)}
            return dataclasses.replace(n, **changes)
        return n


# ---- references to imported names in the importing spec ---------------------------------


def _join_refs(n: Any, aliases: set[str]) -> Any:
    """``setup.c.z`` (a reference whose first part is an import's alias) -> the parts
    ``setup.c``, ``z``: the imported declaration's name is one part."""
    if isinstance(n, syntax.Ref):
        # `q.setup.arm`: an imported group after `q`
        at = 1 if n.parts[0].name == "q" and len(n.parts) >= 3 else 0
        if len(n.parts) >= at + 2 and n.parts[at].name in aliases:
            a, b = n.parts[at], n.parts[at + 1]
            joined = syntax.Ident(f"{a.name}.{b.name}", a.span.to(b.span))
            return dataclasses.replace(n, parts=n.parts[:at] + (joined,) + n.parts[at + 2:])
        return n
    if isinstance(n, tuple):
        return tuple(_join_refs(x, aliases) for x in n)
    if isinstance(n, (syntax.Ident, syntax.Name, syntax.Comment, syntax.Str, Span,
                      syntax.Number)):
        return n
    if dataclasses.is_dataclass(n) and not isinstance(n, type):
        changes = {f.name: _join_refs(getattr(n, f.name), aliases)
                   for f in dataclasses.fields(n)}
        return dataclasses.replace(n, **changes)
    return n
