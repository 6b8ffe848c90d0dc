"""A symbol index over the syntax tree: every name a spec declares or uses, and where.

Each name occurrence in the tree becomes an :class:`Occurrence` with the key of the
symbol it stands for, resolved by the language's scoping rules (those of ``check.py``):

- ``("name", N)``: the one namespace of consts, params, flags, robots, objects, frames,
  chains, indices, synergies, outputs and joint groups;
- ``("constraint", N)`` and ``("phase", N)``: their own namespaces;
- ``("joint", N)``: a joint of a robot model (joint names are unique in a scene);
- ``("site", ROBOT, N)``, ``("link", ROBOT, N)``: a part of one robot's model
  (``PART_KINDS`` lists the parts; a later ``shape`` kind is one entry there);
- ``("coord", CHAIN, N)``: a coordinate of a chain (``grasp.r``);
- ``("builtin", N)``, ``("chain-type", N)``, ``("index-kind", N)``, ``("motion", N)``,
  ``("function", N)``: words with a fixed meaning, for highlighting and hover.

Go to definition, find references, rename, hover and semantic tokens all read this one
table. Declarations are the first statement that declares a name, as in the checker.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from ...front import syntax
from ...front.source import Span

Key = tuple[str, ...]

#: words of a frame's part (`frame f on ROBOT site NAME`) -> the RobotModel attribute
#: listing those names. Collision shapes, once robot models carry them, are one more
#: entry (``"shape": "shape_names"``); completion, hover and navigation follow.
PART_KINDS: dict[str, str] = {"site": "site_names", "link": "link_names"}

#: the declaration statements of the one global namespace -> their kind word
DECL_KINDS: dict[type, str] = {
    syntax.Const: "const", syntax.Param: "param", syntax.Flag: "flag", syntax.Robot: "robot",
    syntax.Object: "object", syntax.Frame: "frame", syntax.Chain: "chain",
    syntax.Index: "index", syntax.Synergy: "synergy", syntax.Output: "output",
    syntax.Monitor: "monitor", syntax.Sensor: "sensor",
}

BUILTINS = ("pi", "world", "q", "elapsed")
FUNCTIONS = ("sin", "cos", "tan", "sqrt", "abs", "atan2")


@dataclass(frozen=True)
class Symbol:
    """A declared thing. ``span`` is its name where the spec declares it (None for model
    parts and default chain coordinates, which the spec does not spell)."""

    key: Key
    kind: str  # "const" ... "group", "constraint", "phase", "joint", "site", "link", "coord"
    name: str
    span: Span | None
    node: Any = None  # the declaring statement (a Coordinate for listed coordinates)
    owner: str | None = None  # robot of a group or part, chain of a coordinate


@dataclass(frozen=True, order=True)
class Occurrence:
    span: Span
    key: Key
    declaration: bool = False


@dataclass
class SymbolIndex:
    symbols: dict[Key, Symbol] = field(default_factory=dict)
    occurrences: list[Occurrence] = field(default_factory=list)
    models: dict[str, Any] = field(default_factory=dict)  # robot name -> RobotModel | None

    def at(self, line: int, column: int) -> Occurrence | None:
        """The occurrence under a 1-based point (or ending right at it)."""
        starts = [(o.span.line, o.span.column) for o in self.occurrences]
        i = bisect.bisect_right(starts, (line, column))
        for o in reversed(self.occurrences[max(i - 2, 0): i]):
            if (o.span.line, o.span.column) <= (line, column) <= (o.span.end_line,
                                                                  o.span.end_column):
                return o
        return None

    def references(self, key: Key) -> list[Occurrence]:
        return [o for o in self.occurrences if o.key == key]

    def names(self, *kinds: str) -> list[Symbol]:
        """Declared symbols of the given kinds, in declaration order."""
        return [s for s in self.symbols.values() if s.kind in kinds]

    def lookup(self, name: str) -> Symbol | None:
        return self.symbols.get(("name", name))


def build_index(spec: syntax.Spec, models: dict[str, Any] | None = None) -> SymbolIndex:
    """The index of a parsed spec; ``models`` (robot name -> RobotModel or None) supply the
    joints, sites and links."""
    return _Indexer(spec, dict(models or {})).run()


class _Indexer:
    def __init__(self, spec: syntax.Spec, models: dict[str, Any]) -> None:
        self.spec = spec
        self.ix = SymbolIndex(models=models)
        self.joint_robot: dict[str, str] = {}
        for robot, model in models.items():
            # the coordinates of q (a base's `rover_x` too) and the velocities that are no
            # coordinate's rate (`rover_v`)
            names = [c.name for c in getattr(model, "coordinates", ())] + [
                v.name for v in getattr(model, "velocities", ())]
            for j in names if model is not None else ():
                self.joint_robot.setdefault(j, robot)
                self.ix.symbols.setdefault(("joint", j), Symbol(("joint", j), "joint", j, None,
                                                                None, robot))
            for part, attr in PART_KINDS.items():
                for n in getattr(model, attr, ()) if model is not None else ():
                    key = (part, robot, n)
                    self.ix.symbols.setdefault(key, Symbol(key, part, n, None, None, robot))

    def run(self) -> SymbolIndex:
        self._declare()
        for item in self.spec.items:
            visit = getattr(self, "_" + type(item).__name__.lower(), None)
            if visit is not None:
                visit(item)
        self.ix.occurrences.sort()
        return self.ix

    # -- declarations

    def _declare(self) -> None:
        for item in self.spec.items:
            kind = DECL_KINDS.get(type(item))
            if kind is not None:
                self._define(("name", item.name.name), kind, item.name, item)
            if isinstance(item, syntax.Robot):
                for stmt in item.body:
                    if isinstance(stmt, syntax.Group):
                        self._define(("name", stmt.name.name), "group", stmt.name, stmt,
                                     item.name.name)
            elif isinstance(item, syntax.Constraint):
                self._define(("constraint", item.name.name), "constraint", item.name, item)
            elif isinstance(item, syntax.Phase):
                self._define(("phase", item.name.name), "phase", item.name, item)
            elif isinstance(item, syntax.Chain):
                chain = item.name.name
                names = [c.name.name for c in item.coordinates]
                if not names:  # the chain type's defaults: declared by the catalogue
                    names = list(_default_coordinates(item.chain_type.name))
                for i, c in enumerate(names):
                    coord = item.coordinates[i] if item.coordinates else None
                    key = ("coord", chain, c)
                    if key not in self.ix.symbols:
                        self.ix.symbols[key] = Symbol(
                            key, "coord", c, coord.name.span if coord else None, coord, chain)
                    if coord is not None:
                        self._use(coord.name.span, key, declaration=True)

    def _define(self, key: Key, kind: str, ident: syntax.Ident, node: Any,
                owner: str | None = None) -> None:
        if key not in self.ix.symbols:
            self.ix.symbols[key] = Symbol(key, kind, ident.name, ident.span, node, owner)
        self._use(ident.span, key, declaration=True)

    def _use(self, span: Span, key: Key, declaration: bool = False) -> None:
        self.ix.occurrences.append(Occurrence(span, key, declaration))

    # -- uses

    def _name(self, ident: syntax.Ident | syntax.Name) -> None:
        """A name in the global namespace (or a builtin; or an imported one, `setup.tool`,
        which this document does not declare)."""
        if "." in ident.name:
            self._use(ident.span, ("imported", ident.name))
        elif ident.name in BUILTINS and ("name", ident.name) not in self.ix.symbols:
            self._use(ident.span, ("builtin", ident.name))
        else:
            self._use(ident.span, ("name", ident.name))

    def _joint_or_group(self, ident: syntax.Ident) -> None:
        # The checker's order (joints_of): a joint of a robot first, then a group.
        if ident.name in self.joint_robot:
            self._use(ident.span, ("joint", ident.name))
        elif "." in ident.name or (
                ("name", ident.name) not in self.ix.symbols
                and any(isinstance(i, syntax.Import) for i in self.spec.items)):
            # an imported group (`setup.arm`), or a joint of an imported robot
            self._use(ident.span, ("imported", ident.name))
        else:
            self._use(ident.span, ("name", ident.name))

    def _expr(self, e: Any) -> None:
        stack = [e]
        while stack:  # no recursion: the parser admits 100 levels of nesting
            x = stack.pop()
            if isinstance(x, syntax.Name):
                self._name(x)
            elif isinstance(x, syntax.Call):
                self._use(x.function.span, ("function", x.function.name))
                stack.extend(x.args)
            elif isinstance(x, syntax.Unary):
                stack.append(x.operand)
            elif isinstance(x, syntax.Binary):
                stack.extend((x.left, x.right))
            elif isinstance(x, syntax.Vector):
                stack.extend(x.items)
            elif isinstance(x, syntax.WithUnit):
                stack.append(x.value)
            elif isinstance(x, syntax.Ident):
                self._name(x)
            elif isinstance(x, syntax.Ref):  # a dotted name in an output's expression
                self._ref(x)

    def _ref(self, ref: syntax.Ref) -> None:
        first = ref.parts[0]
        if len(ref.parts) > 1 and self._is_alias(first.name):
            self._use(first.span, ("name", first.name))  # the alias of `setup.c.z`
            for part in ref.parts[1:]:
                self._use(part.span, ("imported", f"{first.name}.{part.name}"))
            return
        if first.name == "q" and ("name", "q") not in self.ix.symbols:
            self._use(first.span, ("builtin", "q"))
            if len(ref.parts) > 2 and self._is_alias(ref.parts[1].name):  # q.setup.arm
                self._use(ref.parts[1].span, ("name", ref.parts[1].name))
                self._use(ref.parts[2].span,
                          ("imported", f"{ref.parts[1].name}.{ref.parts[2].name}"))
                return
            for p in ref.parts[1:2]:
                self._joint_or_group(p)
            return
        self._name(first)
        decl = self.ix.lookup(first.name)
        if decl is not None and decl.kind == "chain" and len(ref.parts) > 1:
            self._use(ref.parts[1].span, ("coord", first.name, ref.parts[1].name))
        if decl is not None and decl.kind == "chain" and ref.subset:
            for c in ref.subset:  # place.(x, y, z)
                self._use(c.span, ("coord", first.name, c.name))

    def _is_alias(self, name: str) -> bool:
        return any(isinstance(i, syntax.Import) and i.alias.name == name
                   for i in self.spec.items)

    def _options(self, options: Iterable[syntax.Option]) -> None:
        for o in options:
            if o.key == "while":  # a condition
                self._condition(o.value)
            elif isinstance(o.value, syntax.Ident):  # `if FLAG`
                self._name(o.value)
            elif o.key == "using" and isinstance(o.value, syntax.Name):
                self._joint_or_group(syntax.Ident(o.value.name, o.value.span))
            else:
                self._expr(o.value)

    def _orientation(self, o: syntax.Orientation | None) -> None:
        if o is not None:
            self._expr(o.value)

    # -- statements (one method per item class, named after it)

    def _import(self, item: syntax.Import) -> None:
        self._define(("name", item.alias.name), "import", item.alias, item)

    def _const(self, item: syntax.Const) -> None:
        self._expr(item.value)

    _param = _const

    def _robot(self, item: syntax.Robot) -> None:
        for stmt in item.body:
            if isinstance(stmt, syntax.Group):
                for j in stmt.joints:
                    self._use(j.span, ("joint", j.name))
            elif isinstance(stmt, (syntax.Initial, syntax.JointWeight)):
                self._joint_or_group(stmt.target)
                self._expr(stmt.value)
            elif isinstance(stmt, syntax.Base):
                if stmt.kind is not None:
                    self._use(stmt.kind.span, ("base_type", stmt.kind.name))
                if stmt.position is not None:
                    self._expr(stmt.position)
                self._orientation(stmt.orientation)
            elif isinstance(stmt, syntax.Control):
                for n in stmt.names:
                    self._joint_or_group(n)

    def _object(self, item: syntax.Object) -> None:
        self._expr(item.position)
        self._orientation(item.orientation)

    def _frame(self, item: syntax.Frame) -> None:
        self._name(item.on)
        if item.part == "com" and item.part_name is not None:  # `com GROUP`
            self._joint_or_group(item.part_name)
        elif item.part is not None and item.part_name is not None:
            self._use(item.part_name.span, (item.part, item.on.name, item.part_name.name))
        if item.position is not None:
            self._expr(item.position)
        self._orientation(item.orientation)

    def _chain(self, item: syntax.Chain) -> None:
        self._use(item.chain_type.span, ("chain-type", item.chain_type.name))
        self._name(item.source)
        self._name(item.target)
        for c in item.coordinates:
            if c.motion is not None:
                self._use(c.motion.span, ("motion", c.motion.name))

    def _output(self, item: syntax.Output) -> None:
        if item.ref is not None:
            self._ref(item.ref)
        else:
            self._expr(item.value)

    def _index(self, item: syntax.Index) -> None:
        self._use(item.kind.span, ("index-kind", item.kind.name))
        self._options(item.options)

    def _synergy(self, item: syntax.Synergy) -> None:
        self._name(item.group)
        self._options(item.body)

    def _constraint(self, item: syntax.Constraint) -> None:
        self._ref(item.ref)
        t = item.target
        if isinstance(t, syntax.Constant):
            self._expr(t.value)
        elif isinstance(t, syntax.Ramp):
            for e in (t.start, t.end, t.duration):
                if e is not None:
                    self._expr(e)
        elif isinstance(t, syntax.Profile):
            for e in (t.start, t.end, t.speed, t.acceleration, *t.points):
                if e is not None:
                    self._expr(e)
        if item.band is not None:
            self._expr(item.band)
        self._options(item.options)

    def _uncertain(self, item: syntax.Uncertain) -> None:
        self._name(item.name)
        for c in item.coordinates:
            self._use(c.span, ("uncertain-coordinate", item.name.name, c.name))
        for stmt in item.body:
            if isinstance(stmt, syntax.UncertainPrior):
                self._expr(stmt.mean)
                self._expr(stmt.sigma)
            else:
                self._use(stmt.kind.span, ("motion-model", stmt.kind.name))
                if stmt.drift is not None:
                    self._expr(stmt.drift)

    def _sensor(self, item: syntax.Sensor) -> None:
        self._use(item.kind.span, ("sensor-kind", item.kind.name))
        self._name(item.target)
        self._options(item.options)

    def _limits(self, item: syntax.Limits) -> None:
        for stmt in item.body:
            if isinstance(stmt, syntax.RateLimit):
                self._ref(stmt.ref)
                self._expr(stmt.band)
                continue
            if isinstance(stmt, (syntax.PositionLimit, syntax.VelocityLimit,
                                 syntax.MotionLimit)):
                self._joint_or_group(stmt.joint)
            self._expr(stmt.value)

    def _phase(self, item: syntax.Phase) -> None:
        for stmt in item.body:
            if isinstance(stmt, syntax.Activate):
                for n in stmt.names:  # (an imported one, `arm.spare`: not this document's)
                    self._use(n.span, ("imported" if "." in n.name else "constraint",
                                       n.name))
            elif isinstance(stmt, syntax.Finish):
                self._condition(stmt.condition)
            else:
                self._use(stmt.target.span, ("phase", stmt.target.name))
                self._condition(stmt.condition)

    def _condition(self, c: Any) -> None:
        stack = [c]
        while stack:
            x = stack.pop()
            if isinstance(x, syntax.CondBinary):
                stack.extend((x.left, x.right))
            elif isinstance(x, syntax.CondNot):
                stack.append(x.operand)
            elif isinstance(x, syntax.CondMonitor):
                self._name(x.name)
            else:  # elapsed, a comparison, within, a rate: a reference and expressions
                if not isinstance(x, syntax.CondElapsed):
                    self._ref(x.ref)
                for e in (x.value, getattr(x, "tolerance", None)):
                    if e is not None:
                        self._expr(e)

    def _monitor(self, item: syntax.Monitor) -> None:
        self._condition(item.condition)


def _default_coordinates(chain_type: str) -> tuple[str, ...]:
    from ...model.chains import CHAIN_KINDS

    kind = CHAIN_KINDS.get(chain_type)
    return kind.coordinates if kind is not None else ()
