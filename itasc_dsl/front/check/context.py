"""The state of one check: the spec, the declarations, what has been found so far.

The statement families (``values``, ``robots``, ``frames``, ``chains``, ``outputs``,
``limits``, ``constraints``, ``phases``, ``program``) are functions of a ``Context``;
``check/__init__.py`` runs them in an explicit order. The context holds what one family
hands the next (robots' joints and models, the outputs created so far, limits) and the
scope queries that several families share (joints of a name, frames, options).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ...errors import BadValue, Collector, DuplicateDefinition, SpecError, UnknownName, WrongType
from .. import ir, syntax
from ..diagnostics import Note, did_you_mean
from ..source import Source, Span
from ..units import ANGLE, FUNCTIONS, LENGTH, PLAIN, Dims
from .evaluate import Evaluator, Value
from .scope import KIND_WORDS, Decl, Quiet


class Context(Evaluator):
    """Everything the statement families read and write while checking one spec."""

    def __init__(self, spec: syntax.Spec, source: Source, overrides: dict[str, str]) -> None:
        self.spec = spec
        self.source = source
        self.overrides = overrides
        self.out = Collector()
        self.decls: dict[str, Decl] = {}
        self.broken: set[str] = set()  # names whose declaration failed: no cascades
        # robots: name -> RobotModel (absent if broken); joint -> robot; joint -> span
        self.robot_models: dict[str, Any] = {}
        self.joint_owner: dict[str, str] = {}
        self.joint_spans: dict[str, Span] = {}
        self.initial: dict[str, tuple[float, Span]] = {}
        self.weights: dict[str, float] = {}
        # joint weights read from a runtime parameter (`weight arm = w_arm`): velocity
        # name -> the parameter; `weights` holds its default
        self.weight_params: dict[str, ir.ParamRef] = {}
        # coordinates of q: name -> model.robot.Coordinate; robot -> its coordinates in
        # order; mimic joints -> the joint they follow; coordinates `control` leaves out
        self.coordinate_info: dict[str, Any] = {}
        self.coordinates: dict[str, tuple[Any, ...]] = {}
        self.followers: dict[str, str] = {}
        self.locked: set[str] = set()
        # velocities that are no coordinate's rate (a base's forward speed): name -> quantity
        self.velocity_only: dict[str, str] = {}
        # runtime parameters, in order, and the dimensions of scalar ones
        self.params: list[ir.Parameter] = []
        self.param_dims: dict[str, Dims] = {}
        # outputs by name, created as declarations and references need them
        self.outputs: dict[str, ir.Output] = {}
        # the `limits` block
        self.pos_limits: dict[str, tuple[float, float, Span]] = {}
        self.vel_limits: dict[str, tuple[float, Span]] = {}
        # acceleration and jerk limits: joint -> (limit, span), and the monitors in order
        self.acc_limits: dict[str, tuple[float, Span]] = {}
        self.jerk_limits: dict[str, tuple[float, Span]] = {}
        self.monitors: list[ir.Monitor] = []
        self.limit_gain = 10.0
        self.band_spans: dict[str, Span] = {}  # constraint -> span of its `[lower, upper]`
        # outputs.output_value: how an expression reads outputs (set by `check`)
        self.output_hook: Callable[[Context, syntax.Ref], Value] | None = None
        # geometric uncertainty (check/uncertainty.py): estimated coordinates, sensors
        self.uncertain: list[ir.UncertainCoordinate] = []
        self.sensors: list[ir.Sensor] = []
        self.local_names = {i.name.name: KIND_WORDS[k] for i in spec.items
                            for k, cls in (("constraint", syntax.Constraint),
                                           ("phase", syntax.Phase))
                            if isinstance(i, cls)}

    def runtime_weight(self, joint: str, v: ir.Expr, span: Span) -> float:
        """A joint weight: a positive number, or a runtime parameter (recorded in
        `weight_params`, its default checked); the value to compile in (the default)."""
        if isinstance(v, ir.Num):
            return self.positive(v.value, span, "a joint weight")
        if not isinstance(v, ir.ParamRef):
            raise WrongType("a joint weight read at runtime is a parameter (`weight arm = "
                            "w_arm`, or a vector parameter's entry `w[0]`), not an "
                            "expression of one", span)
        prm = next(x for x in self.params if x.name == v.name)
        default = prm.default[v.index or 0]
        if not default > 0:
            raise BadValue(f"a joint weight must be positive; parameter `{v}`'s default is "
                           f"{default:g}", span)
        self.weight_params[joint] = v
        return default

    def output_value(self, ref: syntax.Ref) -> Value:
        """The outputs ``ref`` names as a value (``outputs.output_value``, which
        ``check`` installs as ``output_hook``: this module cannot import that family)."""
        assert self.output_hook is not None
        return self.output_hook(self, ref)

    def frame_value(self, name: syntax.Name, what: str) -> Value:
        frame = self.frame_ref(syntax.Ident(name.name, name.span))
        if frame is None:
            raise Quiet()
        dims = LENGTH if what == "origin" else PLAIN
        return Value(tuple(ir.FrameRef(frame, what, k) for k in range(3)), dims, True,
                     name.span)

    def owns(self, name: syntax.Ident, node: Any) -> bool:
        """Whether `node` is the declaration of `name` (not a rejected duplicate)."""
        decl = self.decls.get(name.name)
        return decl is not None and decl.node is node

    def guarded(self, fn: Callable[[Context, Any], Any], item: Any) -> Any:
        """``fn(self, item)``; an error it raises is reported and its name marked broken."""
        try:
            return fn(self, item)
        except SpecError as e:
            self.error(e)
            name = getattr(item, "name", None)
            if isinstance(name, syntax.Ident):
                self.broken.add(name.name)
            return None

    def error(self, error: SpecError) -> None:
        if not isinstance(error, Quiet):
            self.out.add(error)

    def lookup(self, name: syntax.Ident, kinds: tuple[str, ...], what: str) -> Decl | None:
        """The declaration of `name` if it has one of `kinds`; None if it failed earlier."""
        decl = self.decls.get(name.name)
        if decl is None:
            if name.name in self.broken:
                return None
            candidates = [n for n, d in self.decls.items() if d.kind in kinds]
            raise UnknownName(f"unknown {what} `{name.name}`" + did_you_mean(name.name,
                                                                             candidates),
                              name.span)
        if decl.kind not in kinds:
            article = "an" if what[0] in "aeiou" else "a"
            raise WrongType(f"`{name.name}` is {KIND_WORDS[decl.kind]}, not {article} {what}",
                            name.span, [Note("defined here", decl.span)])
        if decl.value is None and name.name in self.broken:
            return None
        return decl

    def joints_of(self, name: syntax.Ident, robot: str | None = None) -> tuple[str, ...] | None:
        """A joint or a group named `name` (of `robot` if given); None if it failed."""
        if name.name in self.joint_owner and (robot is None
                                              or self.joint_owner[name.name] == robot):
            return (name.name,)
        decl = self.decls.get(name.name)
        if decl is not None and decl.kind == "group":
            return decl.value
        if name.name in self.broken or (robot is not None and robot in self.broken):
            return None
        if name.name in self.followers:
            raise BadValue(f"joint `{name.name}` follows joint `{self.followers[name.name]}` "
                           "(a mimic joint): it moves with it and has no coordinate of its "
                           "own", name.span)
        candidates = [j for j, r in self.joint_owner.items() if robot is None or r == robot]
        candidates += [n for n, d in self.decls.items() if d.kind == "group"]
        raise UnknownName(f"unknown joint or group `{name.name}`"
                          + did_you_mean(name.name, candidates), name.span)

    def joint_dims(self, joints: tuple[str, ...]) -> Dims:
        kinds = {self.joint_model(j).quantity for j in joints}
        if kinds == {"angle"}:
            return ANGLE
        if kinds == {"length"}:
            return LENGTH
        return PLAIN

    def joint_model(self, joint: str) -> Any:
        """The coordinate (model.robot.Coordinate: quantity, limits, velocity) `joint`."""
        return self.coordinate_info[joint]

    def frame_ref(self, name: syntax.Ident) -> str | None:
        if name.name == "world":
            return "world"
        decl = self.lookup(name, ("frame",), "frame")
        return None if decl is None else name.name

    def options(self, options: tuple[syntax.Option, ...], allowed: tuple[str, ...],
                 what: str) -> dict[str, syntax.Option]:
        seen: dict[str, syntax.Option] = {}
        for o in options:
            if o.key not in allowed:
                raise UnknownName(f"{what} has no option `{o.key}`; its options: "
                                  + ", ".join(f"`{a}`" for a in allowed), o.key_span)
            if o.key in seen:
                raise DuplicateDefinition(f"option `{o.key}` is given twice", o.key_span,
                                          [Note("first given here", seen[o.key].key_span)])
            seen[o.key] = o
        return seen

    def name_option(self, o: syntax.Option) -> syntax.Ident:
        if isinstance(o.value, syntax.Name):
            return syntax.Ident(o.value.name, o.value.span)
        if isinstance(o.value, syntax.Ref) and len(o.value.parts) == 1:  # `setup.tool`
            return o.value.parts[0]
        raise WrongType(f"`{o.key}` takes a name", o.value.span)

    def define(self, name: syntax.Ident, kind: str, node: Any) -> None:
        if name.name in ("pi", "world", "q", "elapsed") or name.name in FUNCTIONS:
            self.error(BadValue(f"`{name.name}` is a reserved name", name.span))
            return
        if name.name in self.decls:
            first = self.decls[name.name]
            self.error(DuplicateDefinition(
                f"`{name.name}` is defined twice (as {KIND_WORDS[first.kind]} and as "
                f"{KIND_WORDS[kind]})" if first.kind != kind else
                f"{kind} `{name.name}` is defined twice",
                name.span, [Note("first defined here", first.span)]))
            self.broken.add(name.name)
            return
        self.decls[name.name] = Decl(kind, node, name.span)
