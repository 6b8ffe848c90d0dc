"""AST + robot models -> IR: bind names, check dimensions, types and units, size vectors.

Every statement is checked even after an earlier one failed, so a user sees all the
errors of a spec at once (sorted by position). A statement that fails is left out of the
program, and later statements that depend on it do not repeat the complaint.

Units: a number may carry `m`, `mm`, `cm`, `deg`, `rad`, `s`, `ms`, `X/s` or `1/s`.
Plain numbers are taken as SI (metres, radians, seconds), so units are only ever
*checked* when written; writing metres where an angle is due is an error.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..model.chains import CHAIN_KINDS, UnsupportedChain
from ..model.chains import resolve as resolve_chain
from ..model.indices import INDEX_KINDS
from . import ir, syntax
from .diagnostics import (
    BadValue,
    Collector,
    Diagnostic,
    DimensionMismatch,
    DuplicateDefinition,
    ItascError,
    ModelProblem,
    Note,
    SpecErrors,
    UnitMismatch,
    UnknownName,
    UnreachablePhase,
    Unsupported,
    WrongType,
    did_you_mean,
)
from .reach import chain_position_ranges
from .source import Source, Span

# ---- units and dimensions ----------------------------------------------------------------

Dims = tuple[int, int, int]  # exponents of (metre, radian, second)
PLAIN: Dims = (0, 0, 0)
LENGTH: Dims = (1, 0, 0)
ANGLE: Dims = (0, 1, 0)
TIME: Dims = (0, 0, 1)
RATE: Dims = (0, 0, -1)
ANGULAR_VELOCITY: Dims = (0, 1, -1)
VELOCITY: Dims = (1, 0, -1)

_BASE_UNITS: dict[str, tuple[float, Dims]] = {
    "m": (1.0, LENGTH),
    "cm": (1e-2, LENGTH),
    "mm": (1e-3, LENGTH),
    "rad": (1.0, ANGLE),
    "deg": (math.pi / 180.0, ANGLE),
    "s": (1.0, TIME),
    "ms": (1e-3, TIME),
}

_DIM_NAMES: dict[Dims, str] = {
    PLAIN: "a plain number",
    LENGTH: "a length (m)",
    ANGLE: "an angle (rad, deg)",
    TIME: "a time (s)",
    RATE: "a rate (1/s)",
    ANGULAR_VELOCITY: "an angular velocity (rad/s)",
    VELOCITY: "a velocity (m/s)",
}

QUANTITY_DIMS: dict[str, Dims] = {"length": LENGTH, "angle": ANGLE, "plain": PLAIN}

FUNCTIONS = ("sin", "cos", "tan", "sqrt", "abs", "atan2")

_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto "
    "if inline int long register restrict return short signed sizeof static struct switch "
    "typedef union unsigned void volatile while".split()
)


def show(x: float) -> str:
    """A number for a message: 6 significant digits (SI units)."""
    return f"{x:.6g}"


def unit(text: str) -> tuple[float, Dims]:
    """Scale to SI and dimensions of a unit as the grammar lexes it."""
    if text == "1/s":
        return 1.0, RATE
    base, _, per = text.partition("/")
    scale, dims = _BASE_UNITS[base]
    if per:
        scale /= _BASE_UNITS[per][0]
        dims = (dims[0], dims[1], dims[2] - 1)
    return scale, dims


def dims_name(d: Dims) -> str:
    if d in _DIM_NAMES:
        return _DIM_NAMES[d]
    parts = [f"{u}^{e}" if e != 1 else u for u, e in zip(("m", "rad", "s"), d, strict=True)
             if e]
    return "a quantity in " + " ".join(parts)


def _compatible(have: Dims, want: Dims) -> bool:
    # Plain numbers are SI in any context, and radians are plain numbers: an angle may
    # stand where a plain number is due (and the other way round).
    if have == want or have == PLAIN:
        return True
    strip = (have[0], 0, have[2]), (want[0], 0, want[2])
    return strip[0] == strip[1] and (have[1] == 0 or want[1] == 0)


# ---- checked values -----------------------------------------------------------------------


@dataclass(frozen=True)
class Value:
    """A checked expression: SI items (scalars or a vector) and their dimensions."""

    items: tuple[ir.Expr, ...]
    dims: Dims
    vector: bool
    span: Span

    @property
    def constant(self) -> bool:
        return all(isinstance(x, ir.Num) for x in self.items)

    def floats(self) -> tuple[float, ...]:
        return tuple(x.value for x in self.items)  # type: ignore[union-attr]


def _fold(op: str, args: tuple[ir.Expr, ...]) -> ir.Expr:
    if all(isinstance(a, ir.Num) for a in args):
        v = [a.value for a in args]  # type: ignore[union-attr]
        try:
            result = {
                "+": lambda: v[0] + v[1],
                "-": lambda: v[0] - v[1],
                "*": lambda: v[0] * v[1],
                "/": lambda: v[0] / v[1],
                "neg": lambda: -v[0],
                "sin": lambda: math.sin(v[0]),
                "cos": lambda: math.cos(v[0]),
                "tan": lambda: math.tan(v[0]),
                "sqrt": lambda: math.sqrt(v[0]),
                "abs": lambda: abs(v[0]),
                "atan2": lambda: math.atan2(v[0], v[1]),
            }[op]()
        except (ZeroDivisionError, ValueError, OverflowError):
            raise ArithmeticError(op) from None
        if not math.isfinite(result):
            raise ArithmeticError(op)
        return ir.Num(float(result))
    return ir.Op(op, args)


# ---- declarations table --------------------------------------------------------------------


@dataclass
class _Decl:
    kind: str  # "const" "param" "flag" "robot" "object" "frame" "chain" "index" "synergy"
    # "output" "group"
    node: Any
    span: Span
    value: Any = None  # checked meaning, filled when the statement checks out


_KIND_WORDS = {
    "const": "a constant", "param": "a runtime parameter", "flag": "a flag",
    "robot": "a robot", "object": "an object", "frame": "a frame", "chain": "a chain",
    "index": "an index", "synergy": "a synergy", "output": "an output", "group": "a joint group",
    "joint": "a joint", "constraint": "a constraint", "phase": "a phase",
}


def check(spec: syntax.Spec, source: Source, overrides: Mapping[str, str] | None = None,
          ) -> tuple[ir.TaskProgram, list[Diagnostic]]:
    """Check a parsed spec. Returns the program and its warnings; raises SpecErrors."""
    return _Checker(spec, source, dict(overrides or {})).run()


class _Checker:
    def __init__(self, spec: syntax.Spec, source: Source, overrides: dict[str, str]) -> None:
        self.spec = spec
        self.source = source
        self.overrides = overrides
        self.out = Collector()
        self.decls: dict[str, _Decl] = {}
        self.robot_models: dict[str, Any] = {}  # robot name -> RobotModel (None if broken)
        self.joint_owner: dict[str, str] = {}  # joint name -> robot
        self.joint_spans: dict[str, Span] = {}
        self.broken: set[str] = set()  # names whose declaration failed: no cascades
        self.params: list[ir.Parameter] = []
        self.param_dims: dict[str, Dims] = {}
        self.outputs: dict[str, ir.Output] = {}
        self.used_joint_outputs: set[str] = set()
        self.initial: dict[str, tuple[float, Span]] = {}
        self.weights: dict[str, float] = {}
        self.pos_limits: dict[str, tuple[float, float, Span]] = {}
        self.vel_limits: dict[str, tuple[float, Span]] = {}
        self.limit_gain = 10.0
        self.band_spans: dict[str, Span] = {}  # constraint -> span of its `[lower, upper]`
        self._local_names = {i.name.name: _KIND_WORDS[k] for i in spec.items
                             for k, cls in (("constraint", syntax.Constraint), ("phase", syntax.Phase))
                             if isinstance(i, cls)}

    # -- driver

    def run(self) -> tuple[ir.TaskProgram, list[Diagnostic]]:
        self._declare()
        self._apply_overrides()
        items = self.spec.items
        handlers: dict[type, Callable[[Any], None]] = {
            syntax.Flag: self._flag, syntax.Const: self._const, syntax.Param: self._param,
            syntax.Robot: self._robot, syntax.Object: self._object, syntax.Frame: self._frame,
            syntax.Chain: self._chain, syntax.Index: self._index, syntax.Synergy: self._synergy,
        }
        # Scene-building statements first, so that constraints and outputs may refer to
        # things declared further down: values, then robots (their joints, groups,
        # links and sites), then what is built on them; source order within each stage.
        stages = ((syntax.Flag, syntax.Const, syntax.Param), (syntax.Robot,), (syntax.Object,),
                  (syntax.Frame,), (syntax.Chain, syntax.Index, syntax.Synergy))
        for stage in stages:
            for item in items:
                if isinstance(item, stage) and self._owns(item.name, item):
                    self._guarded(handlers[type(item)], item)
        for item in items:
            if isinstance(item, syntax.Output) and self._owns(item.name, item):
                self._guarded(self._output, item)
        for item in items:
            if isinstance(item, syntax.Limits):
                self._guarded(self._limits, item)
        joints = self._joints()
        constraints = []
        for item in items:
            if isinstance(item, syntax.Constraint):
                c = self._guarded(self._constraint, item)
                if c is not None:
                    constraints.append(c)
        constraints = self._levels(constraints)
        phases = self._phases(constraints)
        scene = self._scene()
        self.out.raise_if_errors()
        program = self._program(joints, constraints, phases, scene)
        # Only a spec without errors is complete enough to say what cannot hold together.
        self.out.items.extend(feasibility_warnings(program, self.band_spans,
                                                   self.robot_models))
        return program, self.out.warnings

    def _owns(self, name: syntax.Ident, node: Any) -> bool:
        """Whether `node` is the declaration of `name` (not a rejected duplicate)."""
        decl = self.decls.get(name.name)
        return decl is not None and decl.node is node

    def _guarded(self, fn: Callable[[Any], Any], item: Any) -> Any:
        try:
            return fn(item)
        except ItascError as e:
            self._error(e)
            name = getattr(item, "name", None)
            if isinstance(name, syntax.Ident):
                self.broken.add(name.name)
            return None

    def _error(self, error: ItascError) -> None:
        if not isinstance(error, _Quiet):
            self.out.add(error)

    # -- pass 1: names

    def _declare(self) -> None:
        kinds = {
            syntax.Const: "const", syntax.Param: "param", syntax.Flag: "flag", syntax.Robot: "robot",
            syntax.Object: "object", syntax.Frame: "frame", syntax.Chain: "chain", syntax.Index: "index",
            syntax.Synergy: "synergy", syntax.Output: "output",
        }
        seen_local: dict[tuple[str, str], Span] = {}
        tasks = [i for i in self.spec.items if isinstance(i, syntax.Task)]
        for extra in tasks[1:]:
            self._error(DuplicateDefinition("a spec has one `task` statement", extra.span,
                                            [Note("the first is here", tasks[0].span)]))
        scenes = [i for i in self.spec.items if isinstance(i, syntax.Scene)]
        for extra in scenes[1:]:
            self._error(DuplicateDefinition("a spec has one `scene` statement", extra.span,
                                            [Note("the first is here", scenes[0].span)]))
        limits = [i for i in self.spec.items if isinstance(i, syntax.Limits)]
        for extra in limits[1:]:
            self._error(DuplicateDefinition("a spec has one `limits` block", extra.span,
                                            [Note("the first is here", limits[0].span)]))
        for item in self.spec.items:
            kind = kinds.get(type(item))
            if kind is not None:
                self._define(item.name, kind, item)
            if isinstance(item, syntax.Robot):
                for stmt in item.body:
                    if isinstance(stmt, syntax.Group):
                        self._define(stmt.name, "group", stmt)
            for local_kind, cls in (("constraint", syntax.Constraint), ("phase", syntax.Phase)):
                if isinstance(item, cls):
                    key = (local_kind, item.name.name)
                    if key in seen_local:
                        self._error(DuplicateDefinition(
                            f"{local_kind} `{item.name.name}` is defined twice",
                            item.name.span, [Note("first defined here", seen_local[key])]))
                    else:
                        seen_local[key] = item.name.span

    def _define(self, name: syntax.Ident, kind: str, node: Any) -> None:
        if name.name in ("pi", "world", "q", "elapsed") or name.name in FUNCTIONS:
            self._error(BadValue(f"`{name.name}` is a reserved name", name.span))
            return
        if name.name in self.decls:
            first = self.decls[name.name]
            self._error(DuplicateDefinition(
                f"`{name.name}` is defined twice (as {_KIND_WORDS[first.kind]} and as "
                f"{_KIND_WORDS[kind]})" if first.kind != kind else
                f"{kind} `{name.name}` is defined twice",
                name.span, [Note("first defined here", first.span)]))
            self.broken.add(name.name)
            return
        self.decls[name.name] = _Decl(kind, node, name.span)

    def _apply_overrides(self) -> None:
        start = Span(1, 1, 1, 2, self.source.name)
        for key, _text in self.overrides.items():
            decl = self.decls.get(key)
            if decl is None or decl.kind not in ("flag", "const"):
                choices = [n for n, d in self.decls.items() if d.kind in ("flag", "const")]
                self._error(UnknownName(
                    f"--set {key}: no flag or constant `{key}` in this spec"
                    + did_you_mean(key, choices), start))

    def _lookup(self, name: syntax.Ident, kinds: tuple[str, ...], what: str) -> _Decl | None:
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
            raise WrongType(f"`{name.name}` is {_KIND_WORDS[decl.kind]}, not {article} {what}",
                            name.span, [Note("defined here", decl.span)])
        if decl.value is None and name.name in self.broken:
            return None
        return decl

    # -- expressions

    def eval(self, e: syntax.Expr) -> Value:
        try:
            return self._eval(e)
        except ArithmeticError:
            raise BadValue("this expression has no finite value (division by zero or a "
                           "function outside its domain)", e.span) from None

    def _eval(self, e: syntax.Expr) -> Value:
        if isinstance(e, syntax.Number):
            v = e.value
            if not math.isfinite(v):
                raise BadValue(f"number `{e.text}` is too large", e.span)
            return Value((ir.Num(v),), PLAIN, False, e.span)
        if isinstance(e, syntax.Name):
            return self._name_value(e)
        if isinstance(e, syntax.WithUnit):
            inner = self._eval(e.value)
            if inner.dims != PLAIN:
                raise UnitMismatch(f"unit `{e.unit}` applied to {dims_name(inner.dims)}, "
                                   "which already has a unit", e.unit_span)
            scale, dims = unit(e.unit)
            items = tuple(_fold("*", (x, ir.Num(scale))) if scale != 1.0 else x
                          for x in inner.items)
            return Value(items, dims, inner.vector, e.span)
        if isinstance(e, syntax.Unary):
            inner = self._eval(e.operand)
            return Value(tuple(_fold("neg", (x,)) for x in inner.items), inner.dims,
                         inner.vector, e.span)
        if isinstance(e, syntax.Binary):
            return self._binary(e)
        if isinstance(e, syntax.Vector):
            items: list[ir.Expr] = []
            dims = PLAIN
            for sub in e.items:
                v = self._eval(sub)
                if v.vector:
                    raise WrongType("vectors cannot be nested", sub.span)
                if v.dims != PLAIN:
                    if dims != PLAIN and not _compatible(v.dims, dims):
                        raise UnitMismatch(f"vector mixes {dims_name(dims)} and "
                                           f"{dims_name(v.dims)}", sub.span)
                    dims = v.dims
                items.extend(v.items)
            return Value(tuple(items), dims, True, e.span)
        if isinstance(e, syntax.Call):
            return self._call(e)
        raise AssertionError(type(e))  # pragma: no cover

    def _name_value(self, e: syntax.Name) -> Value:
        if e.name == "pi":
            return Value((ir.Num(math.pi),), PLAIN, False, e.span)
        decl = self.decls.get(e.name)
        if decl is None:
            if e.name in self.broken:
                raise _Quiet()
            candidates = [n for n, d in self.decls.items() if d.kind in ("const", "param")]
            raise UnknownName(f"unknown constant `{e.name}`"
                              + did_you_mean(e.name, candidates + ["pi"]), e.span)
        if decl.kind == "param":
            if decl.value is None:
                raise _Quiet()
            return Value((ir.ParamRef(e.name),), self.param_dims[e.name], False, e.span)
        if decl.kind != "const":
            raise WrongType(f"`{e.name}` is {_KIND_WORDS[decl.kind]}, not a number", e.span,
                            [Note("defined here", decl.span)])
        if decl.value is None:
            if e.name in self.broken:
                raise _Quiet()
            raise UnknownName(f"constant `{e.name}` is used before its definition", e.span,
                              [Note("defined here", decl.span)])
        v: Value = decl.value
        return Value(v.items, v.dims, v.vector, e.span)

    def _binary(self, e: syntax.Binary) -> Value:
        a, b = self._eval(e.left), self._eval(e.right)
        if a.vector and b.vector and len(a.items) != len(b.items):
            raise DimensionMismatch(f"vectors of different sizes ({len(a.items)} and "
                                    f"{len(b.items)})", e.span)
        if a.vector and b.vector and e.op in "*/":
            raise WrongType(f"`{e.op}` of two vectors is not defined", e.span)
        if e.op in "+-":
            if not (_compatible(a.dims, b.dims) or _compatible(b.dims, a.dims)):
                raise UnitMismatch(f"cannot {'add' if e.op == '+' else 'subtract'} "
                                   f"{dims_name(a.dims)} and {dims_name(b.dims)}", e.span)
            dims = a.dims if a.dims != PLAIN else b.dims
        else:
            sign = 1 if e.op == "*" else -1
            dims = tuple(x + sign * y for x, y in zip(a.dims, b.dims, strict=True))  # type: ignore
        n = max(len(a.items), len(b.items))
        ai = a.items if a.vector else a.items * n
        bi = b.items if b.vector else b.items * n
        op = e.op
        items = tuple(_fold(op, (x, y)) for x, y in zip(ai, bi, strict=True))
        return Value(items, dims, a.vector or b.vector, e.span)  # type: ignore[arg-type]

    def _call(self, e: syntax.Call) -> Value:
        fn = e.function.name
        if fn not in FUNCTIONS:
            raise UnknownName(f"unknown function `{fn}`" + did_you_mean(fn, FUNCTIONS),
                              e.function.span)
        args = [self._eval(a) for a in e.args]
        want = 2 if fn == "atan2" else 1
        if len(args) != want:
            raise WrongType(f"`{fn}` takes {want} argument{'s' if want > 1 else ''}, "
                            f"got {len(args)}", e.span)
        for a in args:
            if a.vector:
                raise WrongType(f"`{fn}` takes a scalar, not a vector", a.span)
        if fn in ("sin", "cos", "tan"):
            if not _compatible(args[0].dims, ANGLE):
                raise UnitMismatch(f"`{fn}` takes an angle, not {dims_name(args[0].dims)}",
                                   args[0].span)
            dims = PLAIN
        elif fn == "sqrt":
            if any(x % 2 for x in args[0].dims):
                raise UnitMismatch(f"square root of {dims_name(args[0].dims)}", args[0].span)
            dims = tuple(x // 2 for x in args[0].dims)  # type: ignore[assignment]
        elif fn == "atan2":
            if not (_compatible(args[0].dims, args[1].dims)
                    or _compatible(args[1].dims, args[0].dims)):
                raise UnitMismatch(f"`atan2` of {dims_name(args[0].dims)} and "
                                   f"{dims_name(args[1].dims)}", e.span)
            dims = ANGLE
        else:
            dims = args[0].dims
        return Value((_fold(fn, tuple(a.items[0] for a in args)),), dims, False, e.span)

    # -- value shapes

    def expect(self, v: Value, dims: Dims, what: str) -> Value:
        if not _compatible(v.dims, dims):
            raise UnitMismatch(f"{what} must be {dims_name(dims)}, not {dims_name(v.dims)}",
                               v.span)
        return v

    def scalar(self, e: syntax.Expr, dims: Dims, what: str, runtime: bool = False) -> ir.Expr:
        v = self.expect(self.eval(e), dims, what)
        if v.vector:
            raise WrongType(f"{what} must be a scalar, not a vector of {len(v.items)}", v.span)
        if not runtime and not v.constant:
            raise WrongType(f"{what} must be known at compile time, but it depends on a "
                            "runtime parameter", v.span)
        return v.items[0]

    def number(self, e: syntax.Expr, dims: Dims, what: str) -> float:
        return self.scalar(e, dims, what).value  # type: ignore[union-attr]

    def vector(self, e: syntax.Expr, size: int, dims: Dims, what: str) -> tuple[float, ...]:
        v = self.expect(self.eval(e), dims, what)
        if not v.vector or len(v.items) != size:
            got = f"a vector of {len(v.items)}" if v.vector else "a scalar"
            raise DimensionMismatch(f"{what} must be a vector of {size}, got {got}", v.span)
        if not v.constant:
            raise WrongType(f"{what} must be known at compile time", v.span)
        return v.floats()

    def sized(self, e: syntax.Expr, size: int, dims: Dims, what: str, runtime: bool = False,
              ) -> tuple[ir.Expr, ...]:
        """A vector of `size`, or a scalar broadcast to it."""
        v = self.expect(self.eval(e), dims, what)
        if v.vector and len(v.items) != size:
            raise DimensionMismatch(f"{what} must have {size} value{'s' if size > 1 else ''}"
                                    f", got {len(v.items)}", v.span)
        if not runtime and not v.constant:
            raise WrongType(f"{what} must be known at compile time", v.span)
        return v.items if v.vector else v.items * size

    def positive(self, value: float, span: Span, what: str, allow_zero: bool = False) -> float:
        if value < 0 or (value == 0 and not allow_zero):
            raise BadValue(f"{what} must be {'non-negative' if allow_zero else 'positive'}, "
                           f"got {show(value)}", span)
        return value

    def orientation(self, o: syntax.Orientation | None) -> tuple[float, float, float, float]:
        if o is None:
            return (1.0, 0.0, 0.0, 0.0)
        if o.kind == "rpy":
            r, p, y = self.vector(o.value, 3, ANGLE, "an rpy orientation")
            return _rpy_quaternion(r, p, y)
        w, x, y, z = self.vector(o.value, 4, PLAIN, "a quaternion (w, x, y, z)")
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if norm < 1e-9:
            raise BadValue("a quaternion must not be zero", o.value.span)
        return (w / norm, x / norm, y / norm, z / norm)

    def position(self, e: syntax.Expr | None) -> tuple[float, float, float]:
        if e is None:
            return (0.0, 0.0, 0.0)
        x, y, z = self.vector(e, 3, LENGTH, "a position")
        return (x, y, z)

    # -- statements

    def _flag(self, item: syntax.Flag) -> None:
        value = item.value
        text = self.overrides.get(item.name.name)
        if text is not None:
            if text.lower() not in ("on", "off", "true", "false", "1", "0"):
                raise BadValue(f"--set {item.name.name}={text}: a flag is `on` or `off`",
                               item.span)
            value = text.lower() in ("on", "true", "1")
        self.decls[item.name.name].value = value

    def _const(self, item: syntax.Const) -> None:
        text = self.overrides.get(item.name.name)
        if text is not None:
            # The value is an expression of the language, units included (`5 deg`).
            from .parser import parse_text

            old = self.eval(item.value)
            try:
                parsed = parse_text(f"const {item.name.name} = {text}", "--set")
                stmt = parsed.items[0]
                assert isinstance(stmt, syntax.Const) and len(parsed.items) == 1
                new = self.eval(stmt.value)
            except (SpecErrors, ItascError, AssertionError, IndexError):
                raise BadValue(f"--set {item.name.name}={text}: not a value (write e.g. "
                               f"`--set {item.name.name}=2.5` or `=10deg`)", item.span) from None
            if not (_compatible(new.dims, old.dims) or _compatible(old.dims, new.dims)):
                raise UnitMismatch(f"--set {item.name.name}={text}: {dims_name(new.dims)} "
                                   f"where the spec has {dims_name(old.dims)}", item.span)
            self.decls[item.name.name].value = Value(new.items, old.dims if new.dims == PLAIN
                                                     else new.dims, new.vector, item.value.span)
            return
        self.decls[item.name.name].value = self.eval(item.value)

    def _param(self, item: syntax.Param) -> None:
        v = self.eval(item.value)
        if v.vector or not v.constant:
            raise WrongType("a parameter's default must be a scalar number", v.span)
        self.param_dims[item.name.name] = v.dims
        self.decls[item.name.name].value = v
        meaning = f"{item.name.name} ({dims_name(v.dims)}, SI)"
        self.params.append(ir.Parameter(item.name.name, 1, v.floats(), meaning, item.span))

    def _robot(self, item: syntax.Robot) -> None:
        from ..model import robot as robot_files

        name = item.name.name
        path = self.source.directory / item.path.value
        try:
            model = robot_files.load_robot(path, name=name)
        except robot_files.RobotLoadError as e:
            self.broken.add(name)
            raise ModelProblem(f"cannot load robot model `{item.path.value}`: {e}",
                               item.path.span) from None
        except Exception as e:  # noqa: BLE001 - a model reader must never crash the checker
            self.broken.add(name)
            raise ModelProblem(f"cannot load robot model `{item.path.value}`: "
                               f"{type(e).__name__}: {e}", item.path.span) from None
        self.robot_models[name] = model
        clashes: dict[str, list[str]] = {}
        for joint in model.joints:
            if joint.name in self.joint_owner:
                clashes.setdefault(self.joint_owner[joint.name], []).append(joint.name)
                continue
            self.joint_owner[joint.name] = name
            self.joint_spans[joint.name] = item.name.span
        for other, names in clashes.items():
            listed = ", ".join(f"`{n}`" for n in names[:4]) + (", ..." if len(names) > 4 else "")
            self._error(DuplicateDefinition(
                f"robot `{name}` has {len(names)} joint name{'s' if len(names) > 1 else ''} "
                f"of robot `{other}` ({listed}); joint names must be unique in a scene",
                item.name.span, [Note(f"robot `{other}` is here", self.decls[other].span)]))
        groups: dict[str, tuple[str, ...]] = {}
        base_pos, base_quat = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)
        for stmt in item.body:
            try:
                if isinstance(stmt, syntax.Group):
                    if not self._owns(stmt.name, stmt):
                        continue
                    groups[stmt.name.name] = self._group(stmt, model, name)
                    self.decls[stmt.name.name].value = groups[stmt.name.name]
                elif isinstance(stmt, syntax.Base):
                    base_pos = self.position(stmt.position)
                    base_quat = self.orientation(stmt.orientation)
            except ItascError as e:
                self._error(e)
        for stmt in item.body:
            try:
                if isinstance(stmt, syntax.Initial):
                    self._initial(stmt, name)
                elif isinstance(stmt, syntax.JointWeight):
                    self._joint_weight(stmt, name)
            except ItascError as e:
                self._error(e)
        self.decls[name].value = ir.Robot(name, item.path.value, tuple(groups.items()),
                                          model.joint_names, base_pos, base_quat, item.span)

    def _group(self, stmt: syntax.Group, model: Any, robot: str) -> tuple[str, ...]:
        joints: list[str] = []
        for j in stmt.joints:
            if j.name not in model.joint_names:
                self._error(UnknownName(f"robot `{robot}` has no joint `{j.name}`"
                                        + did_you_mean(j.name, model.joint_names), j.span))
                continue
            if j.name in joints:
                self._error(DuplicateDefinition(f"joint `{j.name}` is twice in group "
                                                f"`{stmt.name.name}`", j.span))
                continue
            joints.append(j.name)
        return tuple(joints)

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
        candidates = [j for j, r in self.joint_owner.items() if robot is None or r == robot]
        candidates += [n for n, d in self.decls.items() if d.kind == "group"]
        raise UnknownName(f"unknown joint or group `{name.name}`"
                          + did_you_mean(name.name, candidates), name.span)

    def joint_dims(self, joints: tuple[str, ...]) -> Dims:
        kinds = {self._joint_model(j).kind for j in joints}
        if kinds <= {"revolute", "continuous"}:
            return ANGLE
        if kinds == {"prismatic"}:
            return LENGTH
        return PLAIN

    def _joint_model(self, joint: str) -> Any:
        model = self.robot_models[self.joint_owner[joint]]
        return model.joints[model.joint_names.index(joint)]

    def _initial(self, stmt: syntax.Initial, robot: str) -> None:
        joints = self.joints_of(stmt.target, robot)
        if not joints:
            return
        values = self.sized(stmt.value, len(joints), self.joint_dims(joints),
                            "an initial configuration")
        for j, v in zip(joints, values, strict=True):
            self.initial[j] = (v.value, stmt.span)  # type: ignore[union-attr]

    def _joint_weight(self, stmt: syntax.JointWeight, robot: str) -> None:
        joints = self.joints_of(stmt.target, robot)
        if not joints:
            return
        values = self.sized(stmt.value, len(joints), PLAIN, "a joint weight")
        for j, v in zip(joints, values, strict=True):
            self.weights[j] = self.positive(v.value, stmt.value.span, "a joint weight")  # type: ignore

    def _object(self, item: syntax.Object) -> None:
        pos = self.position(item.position)
        quat = self.orientation(item.orientation)
        pname = None
        if item.is_param:
            pname = f"{item.name.name}.pose"
            self.params.append(ir.Parameter(
                pname, 7, pos + quat, f"{item.name.name} pose: x y z qw qx qy qz", item.span))
        self.decls[item.name.name].value = ir.Object(item.name.name, pos, quat, pname,
                                                     item.span)

    def _frame(self, item: syntax.Frame) -> None:
        on = item.on.name
        pos = self.position(item.position)
        quat = self.orientation(item.orientation)
        if on == "world":
            if item.part is not None:
                raise WrongType(f"the world has no {item.part}s; write `on world` alone",
                                item.span)
            value = ir.Frame(item.name.name, "world", "world", None, None, pos, quat, item.span)
        else:
            decl = self._lookup(item.on, ("object", "robot"), "object or a robot")
            if decl is None:
                self.broken.add(item.name.name)
                return
            if decl.kind == "object":
                if item.part is not None:
                    raise WrongType(f"`{on}` is an object; `{item.part}` applies to robots",
                                    item.span)
                value = ir.Frame(item.name.name, "object", on, None, None, pos, quat,
                                 item.span)
            else:
                if item.part is None or item.part_name is None:
                    raise WrongType(f"a frame on robot `{on}` names a part: `on {on} site "
                                    f"NAME` or `on {on} link NAME`", item.on.span)
                model = self.robot_models.get(on)
                if model is not None:
                    names = model.site_names if item.part == "site" else model.link_names
                    if item.part_name.name not in names:
                        raise UnknownName(
                            f"robot `{on}` has no {item.part} `{item.part_name.name}`"
                            + did_you_mean(item.part_name.name, names), item.part_name.span)
                value = ir.Frame(item.name.name, "robot", on, item.part, item.part_name.name,
                                 pos, quat, item.span)
        self.decls[item.name.name].value = value

    def frame_ref(self, name: syntax.Ident) -> str | None:
        if name.name == "world":
            return "world"
        decl = self._lookup(name, ("frame",), "frame")
        return None if decl is None else name.name

    def _chain(self, item: syntax.Chain) -> None:
        types = _chain_types()
        kind = item.chain_type.name
        if kind not in types and kind != "custom":
            raise UnknownName(f"unknown chain type `{kind}`"
                              + did_you_mean(kind, list(types) + ["custom"]),
                              item.chain_type.span)
        o1, o2 = self.frame_ref(item.source), self.frame_ref(item.target)
        if o1 is None or o2 is None:
            self.broken.add(item.name.name)
            return
        if o1 == o2:
            raise BadValue(f"chain `{item.name.name}` goes from `{o1}` to itself",
                           item.target.span)
        motions: tuple[str, ...] = ()
        if kind == "custom":
            if len(item.coordinates) != 6:
                raise DimensionMismatch("a custom chain lists six elementary motions, e.g. "
                                        "`(tx x, ty y, tz z, rx a, ry b, rz c)`", item.span)
            moves = []
            for c in item.coordinates:
                if c.motion is None or c.motion.name not in _MOTIONS:
                    at = c.motion.span if c.motion is not None else c.span
                    got = c.motion.name if c.motion is not None else "nothing"
                    raise UnknownName(f"a custom chain coordinate starts with its motion "
                                      f"({', '.join(_MOTIONS)}), got `{got}`"
                                      + (did_you_mean(got, _MOTIONS) if c.motion else ""), at)
                moves.append(c.motion.name)
            motions = tuple(moves)
            try:
                resolve_chain("custom", motions)
            except UnsupportedChain as e:
                raise Unsupported(f"custom chain `{item.name.name}`: {e}", item.span) from None
            coords = tuple(c.name.name for c in item.coordinates)
            quantities = tuple("length" if m[0] == "t" else "angle" for m in motions)
        else:
            default, quantities = types[kind]
            if item.coordinates:
                if len(item.coordinates) != 6:
                    raise DimensionMismatch(
                        f"a {kind} chain has six coordinates ({', '.join(default)}), got "
                        f"{len(item.coordinates)}", item.coordinates[0].span.to(
                            item.coordinates[-1].span))
                for c in item.coordinates:
                    if c.motion is not None:
                        raise WrongType(f"only custom chains name motions; a {kind} chain "
                                        "names its coordinates alone", c.motion.span)
                coords = tuple(c.name.name for c in item.coordinates)
            else:
                coords = default
        for i, c in enumerate(coords):
            if c in coords[:i]:
                raise DuplicateDefinition(f"coordinate `{c}` appears twice in chain "
                                          f"`{item.name.name}`", item.coordinates[i].span)
        chain = ir.Chain(item.name.name, kind, o1, o2, coords, motions, quantities, item.span)
        self.decls[item.name.name].value = chain
        for i, (c, qty) in enumerate(zip(coords, quantities, strict=True)):
            name = f"{item.name.name}.{c}"
            self.outputs[name] = ir.Output(name, "feature", item.name.name, i, qty, item.span)

    def _options(self, options: tuple[syntax.Option, ...], allowed: tuple[str, ...],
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

    def _name_option(self, o: syntax.Option) -> syntax.Ident:
        if isinstance(o.value, syntax.Name):
            return syntax.Ident(o.value.name, o.value.span)
        raise WrongType(f"`{o.key}` takes a name", o.value.span)

    def _index(self, item: syntax.Index) -> None:
        kinds = _index_kinds()
        kind = item.kind.name
        if kind not in kinds:
            raise UnknownName(f"unknown index `{kind}`" + did_you_mean(kind, kinds),
                              item.kind.span)
        opts = self._options(item.options, ("of", "in", "along", "using", "weights",
                                            "damping"), f"index `{kind}`")
        for required in ("of", "along"):
            if required not in opts:
                raise WrongType(f"index `{kind}` needs `{required}`: e.g. `{kind} of FRAME "
                                "in FRAME along [0, 0, 1, 0, 0, 0]`", item.kind.span)
        of = self.frame_ref(self._name_option(opts["of"]))
        expressed = self.frame_ref(self._name_option(opts["in"])) if "in" in opts else "world"
        if of is None or expressed is None:
            self.broken.add(item.name.name)
            return
        direction = self.vector(opts["along"].value, 6, PLAIN,  # type: ignore[arg-type]
                                "a twist direction [vx, vy, vz, wx, wy, wz]")
        norm = math.sqrt(sum(x * x for x in direction))
        if norm < 1e-12:
            raise BadValue("the direction must not be zero", opts["along"].value.span)
        if abs(norm - 1.0) > 1e-9:
            self.out.warn(f"direction has norm {norm:.6g}; it is normalised",
                          opts["along"].value.span)
            direction = tuple(x / norm for x in direction)
        if "using" in opts:
            joints = self.joints_of(self._name_option(opts["using"]))
            if joints is None:
                self.broken.add(item.name.name)
                return
        else:
            joints = tuple(self.joint_owner)
        weights = tuple(1.0 for _ in joints)
        if "weights" in opts:
            w = self.sized(opts["weights"].value, len(joints), PLAIN,  # type: ignore[arg-type]
                           "index weights")
            weights = tuple(self.positive(x.value, opts["weights"].value.span,  # type: ignore
                                          "a joint weight") for x in w)
        damping = 1e-3
        if "damping" in opts:
            damping = self.positive(self.number(opts["damping"].value, PLAIN,  # type: ignore
                                                "the damping"),
                                    opts["damping"].value.span, "the damping", allow_zero=True)
        self.decls[item.name.name].value = ir.Index(item.name.name, kind, of, expressed,
                                                    direction, joints, weights, damping,
                                                    item.span)
        self.outputs[item.name.name] = ir.Output(item.name.name, "index", item.name.name, 0,
                                                 "plain", item.span)

    def _synergy(self, item: syntax.Synergy) -> None:
        decl = self._lookup(item.group, ("group",), "joint group")
        if decl is None or decl.value is None:
            self.broken.add(item.name.name)
            return
        joints: tuple[str, ...] = decl.value
        dims = self.joint_dims(joints)
        columns: list[tuple[float, ...]] = []
        offset = tuple(0.0 for _ in joints)
        offsets = 0
        for stmt in item.body:
            try:
                values = self.vector(stmt.value, len(joints), dims,  # type: ignore[arg-type]
                                     f"a synergy {stmt.key} for group `{item.group.name}` "
                                     f"({len(joints)} joints)")
            except ItascError as e:
                self._error(e)
                self.broken.add(item.name.name)
                continue
            if stmt.key == "column":
                columns.append(values)
            else:
                offsets += 1
                if offsets > 1:
                    raise DuplicateDefinition("a synergy has one `offset`", stmt.key_span)
                offset = values
        if item.name.name in self.broken:
            return
        if not columns:
            raise WrongType(f"synergy `{item.name.name}` needs at least one `column`",
                            item.name.span)
        matrix = tuple(tuple(col[i] for col in columns) for i in range(len(joints)))
        self.decls[item.name.name].value = ir.Synergy(item.name.name, item.group.name, joints,
                                                      matrix, offset, item.span)

    def _output(self, item: syntax.Output) -> None:
        targets = self.resolve(item.ref)
        if targets is None:
            self.broken.add(item.name.name)
            return
        if len(targets) != 1:
            raise WrongType(f"an output names one scalar; `{item.ref.text}` has "
                            f"{len(targets)}", item.ref.span)
        self.decls[item.name.name].value = targets[0]

    # -- references to outputs

    def resolve(self, ref: syntax.Ref) -> tuple[str, ...] | None:
        """The output names a reference stands for (several for a joint group)."""
        first = ref.parts[0]
        if first.name == "q":
            if len(ref.parts) != 2:
                raise WrongType("write `q.JOINT` or `q.GROUP`", ref.span)
            joints = self.joints_of(ref.parts[1])
            if joints is None:
                return None
            names = []
            for j in joints:
                name = f"q.{j}"
                if name not in self.outputs:
                    qty = {ANGLE: "angle", LENGTH: "length"}.get(self.joint_dims((j,)), "plain")
                    self.outputs[name] = ir.Output(name, "joint", j, 0, qty, ref.span)
                names.append(name)
            return tuple(names)
        decl = self.decls.get(first.name)
        if decl is None and first.name in self._local_names:
            raise WrongType(f"`{first.name}` is {self._local_names[first.name]}, not an "
                            "output", ref.span)
        if decl is None:
            if first.name in self.broken:
                return None
            chains = [n for n, d in self.decls.items() if d.kind == "chain"]
            raise UnknownName(f"unknown output `{ref.text}`"
                              + did_you_mean(ref.text, self._output_names(chains)), ref.span)
        if decl.value is None:
            return None
        if decl.kind == "chain":
            if len(ref.parts) != 2:
                coords = ", ".join(f"`{first.name}.{c}`" for c in decl.value.coordinates)
                raise WrongType(f"`{first.name}` is a chain; name one of its coordinates: "
                                f"{coords}", ref.span)
            name = f"{first.name}.{ref.parts[1].name}"
            if name not in self.outputs:
                coords = [f"{first.name}.{c}" for c in decl.value.coordinates]
                raise UnknownName(f"chain `{first.name}` has no coordinate "
                                  f"`{ref.parts[1].name}`" + did_you_mean(name, coords),
                                  ref.parts[1].span)
            return (name,)
        if len(ref.parts) != 1:
            raise WrongType(f"`{first.name}` is {_KIND_WORDS[decl.kind]}; it has no parts",
                            ref.span)
        if decl.kind == "index":
            return (first.name,)
        if decl.kind == "output":
            return (decl.value,)
        if decl.kind == "group":
            raise WrongType(f"`{first.name}` is a joint group; write `q.{first.name}`",
                            ref.span)
        raise WrongType(f"`{first.name}` is {_KIND_WORDS[decl.kind]}, not an output",
                        ref.span, [Note("defined here", decl.span)])

    def _output_names(self, chains: list[str]) -> list[str]:
        names = list(self.outputs)
        names += [n for n, d in self.decls.items() if d.kind in ("index", "output", "synergy")]
        return names

    # -- limits and joints

    def _limits(self, item: syntax.Limits) -> None:
        for stmt in item.body:
            try:
                if isinstance(stmt, syntax.LimitGain):
                    self.limit_gain = self.positive(
                        self.number(stmt.value, RATE, "the limit gain"), stmt.value.span,
                        "the limit gain")
                    continue
                joints = self.joints_of(stmt.joint)
                if not joints:
                    continue
                dims = self.joint_dims(joints)
                if isinstance(stmt, syntax.PositionLimit):
                    lo, hi = self.vector(stmt.value, 2, dims, "a position limit [lower, upper]")
                    if not lo < hi:
                        raise BadValue(f"the lower limit ({show(lo)}) must be below the "
                                       f"upper limit ({show(hi)})", stmt.value.span)
                    for j in joints:
                        self.pos_limits[j] = (lo, hi, stmt.span)
                else:
                    vdims = (dims[0], dims[1], dims[2] - 1)
                    v = self.positive(self.number(stmt.value, vdims, "a velocity limit"),
                                      stmt.value.span, "a velocity limit")
                    for j in joints:
                        self.vel_limits[j] = (v, stmt.span)
            except ItascError as e:
                self._error(e)

    def _joints(self) -> tuple[ir.Joint, ...]:
        joints = []
        for joint, robot in self.joint_owner.items():
            model = self._joint_model(joint)
            lo, hi = model.lower, model.upper
            span = self.joint_spans[joint]
            if joint in self.pos_limits:
                lo, hi, span = self.pos_limits[joint]
            vmax = model.velocity
            if joint in self.vel_limits:
                vmax = self.vel_limits[joint][0]
            elif not math.isfinite(vmax):
                self.out.warn(f"joint `{joint}` has no velocity limit in its model; add "
                              f"`velocity {joint} <= ...` to `limits`", span)
            q0, q0_span = self.initial.get(joint, (None, None))
            if q0 is None:
                q0 = min(max(0.0, lo), hi)
            elif not lo - 1e-12 <= q0 <= hi + 1e-12:
                self._error(BadValue(
                    f"initial value {show(q0)} of joint `{joint}` is outside its limits "
                    f"[{show(lo)}, {show(hi)}] (SI units: m, rad)", q0_span))
            quantity = "length" if model.kind == "prismatic" else "angle"
            joints.append(ir.Joint(joint, robot, quantity, lo, hi, vmax, q0,
                                   self.weights.get(joint, 1.0), span))
        return tuple(joints)

    # -- constraints

    def _constraint(self, item: syntax.Constraint) -> ir.Constraint | None:
        opts = self._options(item.options, ("gain", "priority", "weight", "damping", "if"),
                             "a constraint")
        synergy = None
        first = item.ref.parts[0].name
        decl = self.decls.get(first)
        if decl is not None and decl.kind == "synergy" and len(item.ref.parts) == 1:
            if decl.value is None:
                return None
            synergy = decl.value
            outputs = tuple(self.resolve(syntax.Ref((syntax.Ident("q", item.ref.span),
                                                  syntax.Ident(j, item.ref.span)), item.ref.span))
                            [0] for j in synergy.joints)  # type: ignore[index]
        else:
            resolved = self.resolve(item.ref)
            if resolved is None:
                return None
            outputs = resolved
        quantities = [self.outputs[o].quantity for o in outputs]
        dims = QUANTITY_DIMS[quantities[0]] if len(set(quantities)) == 1 else PLAIN
        target = lower = upper = None
        if item.kind == "equality":
            assert item.target is not None
            if synergy is not None:
                target = self._synergy_target(item.target, synergy)
            else:
                target = self._trajectory(item.target, len(outputs), dims)
        else:
            assert item.band is not None
            if synergy is not None:
                raise WrongType("a band applies to outputs, not to a synergy", item.ref.span)
            v = self.expect(self.eval(item.band), dims, "a band")
            if not v.vector or len(v.items) != 2:
                raise DimensionMismatch("a band is `[lower, upper]`", item.band.span)
            lo, hi = v.items
            if isinstance(lo, ir.Num) and isinstance(hi, ir.Num) and not lo.value < hi.value:
                raise BadValue(f"the band's lower bound ({show(lo.value)}) must be below "
                               f"its upper bound ({show(hi.value)})", item.band.span)
            lower, upper = (lo,) * len(outputs), (hi,) * len(outputs)
            self.band_spans[item.name.name] = item.band.span
        gain: ir.Expr = ir.Num(1.0)
        if "gain" in opts:
            gain = self.scalar(opts["gain"].value, RATE, "a gain", runtime=True)  # type: ignore
            if isinstance(gain, ir.Num):
                self.positive(gain.value, opts["gain"].value.span, "a gain")
        weight: ir.Expr = ir.Num(1.0)
        if "weight" in opts:
            weight = self.scalar(opts["weight"].value, PLAIN, "a weight",  # type: ignore
                                 runtime=True)
            if isinstance(weight, ir.Num):
                self.positive(weight.value, opts["weight"].value.span, "a weight")
        damping = 0.0
        if "damping" in opts:
            damping = self.positive(self.number(opts["damping"].value, PLAIN,  # type: ignore
                                                "a damping"),
                                    opts["damping"].value.span, "a damping")
        level = 1
        if "priority" in opts:
            p = self.number(opts["priority"].value, PLAIN, "a priority")  # type: ignore
            if p != int(p) or p < 1:
                raise BadValue(f"a priority is a whole number from 1 (highest), got "
                               f"{show(p)}", opts["priority"].value.span)
            level = int(p)
        enabled, guard = True, None
        if "if" in opts:
            ident = opts["if"].value
            assert isinstance(ident, syntax.Ident)
            fdecl = self._lookup(ident, ("flag",), "flag")
            guard = ident.name
            enabled = bool(fdecl.value) if fdecl is not None else True
        return ir.Constraint(item.name.name, level, item.kind, outputs, target, lower, upper,
                             gain, weight, damping, enabled, guard,
                             synergy.name if synergy is not None else None, item.span)

    def _trajectory(self, t: syntax.Target, size: int, dims: Dims) -> ir.Trajectory:
        if isinstance(t, syntax.Constant):
            v = self.sized(t.value, size, dims, "a target", runtime=True)
            return ir.Trajectory("constant", v, v, 0.0, t.span)
        if isinstance(t, syntax.Hold):
            zero = (ir.Num(0.0),) * size
            return ir.Trajectory("constant", zero, zero, 0.0, t.span, relative=True)
        if t.relative or t.start is None:
            change = self.sized(t.end, size, dims, "a ramp's change", runtime=True)
            duration = self.positive(self.number(t.duration, TIME, "a ramp's duration"),
                                     t.duration.span, "a ramp's duration")
            return ir.Trajectory(t.profile, (ir.Num(0.0),) * size, change, duration, t.span,
                                 relative=True)
        start = self.sized(t.start, size, dims, "a ramp's start", runtime=True)
        end = self.sized(t.end, size, dims, "a ramp's end", runtime=True)
        duration = self.positive(self.number(t.duration, TIME, "a ramp's duration"),
                                 t.duration.span, "a ramp's duration")
        return ir.Trajectory(t.profile, start, end, duration, t.span)

    def _synergy_target(self, t: syntax.Target, synergy: ir.Synergy) -> ir.Trajectory:
        # q_hand_d = S s_d + q_so (paper eq. 11): a synergy target becomes joint targets.
        k = len(synergy.matrix[0])
        s = self._trajectory(t, k, PLAIN)

        def joints(values: tuple[ir.Expr, ...]) -> tuple[ir.Expr, ...]:
            out = []
            for row, off in zip(synergy.matrix, synergy.offset, strict=True):
                # a relative target changes the joints by S delta_s: no offset
                acc: ir.Expr = ir.Num(0.0 if s.relative else off)
                for coef, sv in zip(row, values, strict=True):
                    if coef != 0.0:
                        acc = _fold("+", (acc, _fold("*", (ir.Num(coef), sv))))
                out.append(acc)
            return tuple(out)

        return ir.Trajectory(s.profile, joints(s.start), joints(s.end), s.duration, s.span,
                             s.relative)

    def _levels(self, constraints: list[ir.Constraint]) -> list[ir.Constraint]:
        # Priorities order the levels; only their order counts, so 1, 5, 9 become 1, 2, 3.
        used = sorted({c.level for c in constraints if c.enabled})
        rank = {p: i + 1 for i, p in enumerate(used)}
        return [ir.Constraint(c.name, rank.get(c.level, c.level), *_rest(c))
                for c in constraints]

    # -- phases

    def _phases(self, constraints: list[ir.Constraint]) -> tuple[ir.Phase, ...]:
        phases = [i for i in self.spec.items if isinstance(i, syntax.Phase)]
        known = {c.name: c for c in constraints}
        all_constraints = {i.name.name for i in self.spec.items if isinstance(i, syntax.Constraint)}
        enabled = [c.name for c in constraints if c.enabled]
        if not phases:
            return (ir.Phase("main", tuple(enabled), (), self.spec.span),)
        names = [p.name.name for p in phases]
        result = []
        activated: set[str] = set()
        edges: dict[str, list[str]] = {n: [] for n in names}
        for phase in phases:
            active: list[str] = []
            transitions: list[ir.Transition] = []
            for stmt in phase.body:
                try:
                    if isinstance(stmt, syntax.Activate):
                        for n in stmt.names:
                            if n.name not in all_constraints:
                                raise UnknownName(f"unknown constraint `{n.name}`"
                                                  + did_you_mean(n.name, all_constraints),
                                                  n.span)
                            if n.name in active:
                                raise DuplicateDefinition(f"constraint `{n.name}` is activated "
                                                          "twice in this phase", n.span)
                            activated.add(n.name)
                            c = known.get(n.name)
                            if c is not None and c.enabled:
                                active.append(n.name)
                    else:
                        target = stmt.target.name
                        if target not in names:
                            raise UnknownName(f"unknown phase `{target}`"
                                              + did_you_mean(target, names), stmt.target.span)
                        if target == phase.name.name:
                            raise BadValue(f"phase `{target}` cannot go to itself",
                                           stmt.target.span)
                        # the edge counts for reachability even if its condition is wrong
                        edges[phase.name.name].append(target)
                        cond = self._condition(stmt.condition)
                        transitions.append(ir.Transition(target, cond, stmt.span))
                except ItascError as e:
                    self._error(e)
            result.append(ir.Phase(phase.name.name, tuple(active), tuple(transitions),
                                   phase.span))
        reached = {names[0]}
        frontier = [names[0]]
        while frontier:
            for nxt in edges[frontier.pop()]:
                if nxt not in reached:
                    reached.add(nxt)
                    frontier.append(nxt)
        for phase in phases[1:]:
            if phase.name.name not in reached:
                self._error(UnreachablePhase(
                    f"phase `{phase.name.name}` is never reached: no transition leads to it "
                    f"from the first phase `{names[0]}`", phase.name.span))
        for item in self.spec.items:
            if isinstance(item, syntax.Constraint) and item.name.name not in activated:
                self.out.warn(f"constraint `{item.name.name}` is not activated by any phase",
                              item.name.span)
        return tuple(result)

    def _condition(self, c: syntax.Condition) -> ir.Condition:
        if isinstance(c, syntax.CondBinary):
            return ir.Condition(c.op, (self._condition(c.left), self._condition(c.right)),
                                span=c.span)
        if isinstance(c, syntax.CondNot):
            return ir.Condition("not", (self._condition(c.operand),), span=c.span)
        if isinstance(c, syntax.CondElapsed):
            t = self.number(c.value, TIME, "the time compared with `elapsed`")
            return ir.Condition("elapsed", cmp=c.op, value=t, span=c.span)
        outputs = self.resolve(c.ref)
        if outputs is None:
            raise _Quiet()
        if len(outputs) != 1:
            raise WrongType(f"a condition compares one output; `{c.ref.text}` has "
                            f"{len(outputs)}", c.ref.span)
        dims = QUANTITY_DIMS[self.outputs[outputs[0]].quantity]
        if isinstance(c, syntax.CondCompare):
            v = self.number(c.value, dims, f"a value compared with `{c.ref.text}`")
            return ir.Condition("compare", output=outputs[0], cmp=c.op, value=v, span=c.span)
        tol = self.positive(self.number(c.tolerance, dims, "a tolerance"), c.tolerance.span,
                            "a tolerance")
        v = self.number(c.value, dims, f"a value compared with `{c.ref.text}`")
        return ir.Condition("within", output=outputs[0], value=v, tolerance=tol, span=c.span)

    # -- scene and program

    def _scene(self) -> str | None:
        scenes = [i for i in self.spec.items if isinstance(i, syntax.Scene)]
        if not scenes:
            return None
        path = self.source.directory / scenes[0].path.value
        if not path.is_file():
            self._error(ModelProblem(f"scene file `{scenes[0].path.value}` not found "
                                     f"(looked in `{self.source.directory}`)",
                                     scenes[0].path.span))
        return scenes[0].path.value

    def _program(self, joints: tuple[ir.Joint, ...], constraints: list[ir.Constraint],
                 phases: tuple[ir.Phase, ...], scene: str | None) -> ir.TaskProgram:
        tasks = [i for i in self.spec.items if isinstance(i, syntax.Task)]
        if tasks:
            name = tasks[0].name.name
            if name in _C_KEYWORDS:
                raise SpecErrors([BadValue(f"task name `{name}` is a C keyword; the generated "
                                           "code is prefixed with it", tasks[0].name.span)
                                  .diagnostic])
        else:
            stem = Path(self.source.name).stem
            name = "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in stem) or "task"
            if name[0].isdigit():
                name = "task_" + name
        values = {n: d.value for n, d in self.decls.items()}
        kinds = {n: d.kind for n, d in self.decls.items()}

        def of(kind: str) -> tuple:
            return tuple(values[n] for n in self.decls if kinds[n] == kind and values[n])

        joint_index = {j.name: i for i, j in enumerate(joints)}
        features = [o for o in self.outputs.values() if o.kind == "feature"]
        indices = [o for o in self.outputs.values() if o.kind == "index"]
        joint_outputs = sorted((o for o in self.outputs.values() if o.kind == "joint"),
                               key=lambda o: joint_index[o.source])
        outputs = tuple(features + indices + joint_outputs)
        levels = max((c.level for c in constraints if c.enabled), default=0)
        aliases = tuple((n, values[n]) for n in self.decls if kinds[n] == "output" and values[n])
        flags = tuple((n, bool(values[n])) for n in self.decls if kinds[n] == "flag")
        return ir.TaskProgram(
            name=name, source=Path(self.source.name).name, flags=flags,
            robots=of("robot"), joints=joints, parameters=tuple(self.params),
            objects=of("object"), frames=of("frame"), chains=of("chain"),
            indices=of("index"), synergies=of("synergy"), outputs=outputs, aliases=aliases,
            constraints=tuple(constraints), levels=levels, limit_gain=self.limit_gain,
            phases=phases, scene=scene, span=self.spec.span,
            spec_dir=str(self.source.directory.resolve()))


class _Quiet(ItascError):
    """A statement depends on one that already failed: skip it without a new message."""

    kind = "quiet"

    def __init__(self) -> None:
        super().__init__("", Span(1, 1, 1, 1))


_MOTIONS = ("tx", "ty", "tz", "rx", "ry", "rz")


def _chain_types() -> dict[str, tuple[tuple[str, ...], tuple[str, ...]]]:
    """Chain type -> (default coordinate names, quantity of each), from the catalogue."""
    return {n: (k.coordinates, k.quantities) for n, k in CHAIN_KINDS.items()}


def _index_kinds() -> tuple[str, ...]:
    return tuple(INDEX_KINDS)


def _rest(c: ir.Constraint) -> tuple:
    return (c.kind, c.outputs, c.target, c.lower, c.upper, c.gain, c.weight, c.damping,
            c.enabled, c.guard, c.synergy, c.span)


def _rpy_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll) (URDF's fixed-axis rpy)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    w = cr * cp * cy + sr * sp * sy
    x = sr * cp * cy - cr * sp * sy
    y = cr * sp * cy + sr * cp * sy
    z = cr * cp * sy - sr * sp * cy
    return (w, x, y, z)


# ---- static infeasibility: what cannot hold together, told before anything runs -----------
#
# These are warnings, not errors: the controller degrades gracefully (least squares at the
# level that fails, status RELAXED), and a spec may mean it. Only constant values are
# compared; anything that depends on a `param`, a `hold` or a `by` is left to
# `itascc analyze` at a configuration.

#: kinds of the warnings below (Diagnostic.kind)
CONFLICT = "conflict"  # two constraints that cannot both hold in one phase
UNREACHABLE = "unreachable-target"  # a target no configuration can give
_SAME = 1e-9  # two constant values closer than this (SI) count as equal


def _wrap(x: float) -> float:
    """x wrapped to (-pi, pi], as the controller wraps feature angle errors."""
    return math.atan2(math.sin(x), math.cos(x))


def _with_unit(value: float, quantity: str) -> str:
    if quantity == "length":
        return f"{show(value)} m"
    if quantity == "angle":
        return f"{show(value)} rad ({show(math.degrees(value))} deg)"
    return show(value)


def _interval(lo: float, hi: float, quantity: str) -> str:
    def one(x: float, scale: float = 1.0) -> str:
        return show(x * scale) if math.isfinite(x) else ("inf" if x > 0 else "-inf")

    close = ")" if math.isinf(hi) else "]"
    if quantity == "angle":
        d = 180.0 / math.pi
        return f"[{one(lo)}, {one(hi)}{close} rad ([{one(lo, d)}, {one(hi, d)}{close} deg)"
    return f"[{one(lo)}, {one(hi)}{close}" + (" m" if quantity == "length" else "")


def _coordinate_ranges(chain: ir.Chain) -> dict[int, tuple[float, float, str]]:
    """Coordinate index -> (lowest, highest, why) of the values the chain can take."""
    try:
        return dict(resolve_chain(chain.chain_type, chain.motions).ranges)
    except UnsupportedChain:
        return {}


@dataclass(frozen=True)
class _Want:
    """What one constraint asks of one scalar output, when that is known statically."""

    constraint: ir.Constraint
    output: ir.Output
    value: float | None  # constant equality target (wrapped for feature angles)
    band: tuple[float, float] | None  # constant band
    span: Span


def _wants(c: ir.Constraint, outputs: dict[str, ir.Output],
           band_spans: Mapping[str, Span]) -> list[_Want]:
    out = []
    for k, name in enumerate(c.outputs):
        o = outputs[name]
        if c.kind == "equality":
            t = c.target
            if t is None or t.relative or t.profile != "constant":
                continue
            v = ir.constant_value(t.start[k])
            if v is None:
                continue
            out.append(_Want(c, o, _wrap(v) if o.wraps else v, None, t.span))
        else:
            lo = ir.constant_value(c.lower[k]) if c.lower else None
            hi = ir.constant_value(c.upper[k]) if c.upper else None
            if lo is None or hi is None:
                continue
            out.append(_Want(c, o, None, (lo, hi), band_spans.get(c.name, c.span)))
    return out


def _trajectory_values(c: ir.Constraint, k: int) -> list[float]:
    """The constant values an equality's target passes through at its ends (absolute)."""
    t = c.target
    if c.kind != "equality" or t is None or t.relative:
        return []
    ends = (t.start[k],) if t.profile == "constant" else (t.start[k], t.end[k])
    return [v for v in (ir.constant_value(e) for e in ends) if v is not None]


def feasibility_warnings(program: ir.TaskProgram, band_spans: Mapping[str, Span],
                         models: Mapping[str, Any] | None = None) -> list[Diagnostic]:
    """Warnings about targets no configuration reaches and constraints that conflict.

    Per constraint: a joint target outside the joint's position limits, a chain target
    outside the range of its coordinate (cylindrical r < 0, polar outside [0, pi], the
    middle orientation angle outside [-pi/2, pi/2]), an index target outside
    (0, 1/damping^2] without level damping. Per phase, for two active constraints on the
    same output: different constant targets, a constant target outside a constant band,
    two bands that do not overlap.
    """
    outputs = {o.name: o for o in program.outputs}
    joints = {j.name: j for j in program.joints}
    chains = {c.name: c for c in program.chains}
    indices = {i.name: i for i in program.indices}
    reach = {ch.name: chain_position_ranges(program, ch, models or {})
             for ch in program.chains}
    found: list[Diagnostic] = []
    enabled = [c for c in program.constraints if c.enabled]
    for c in enabled:
        found.extend(_unreachable(c, outputs, joints, chains, indices, band_spans, reach))
    found.extend(_conflicts(program, enabled, outputs, band_spans))
    return found


def _unreachable(c: ir.Constraint, outputs: dict[str, ir.Output],
                 joints: dict[str, ir.Joint], chains: dict[str, ir.Chain],
                 indices: dict[str, ir.Index], band_spans: Mapping[str, Span],
                 reach: Mapping[str, Mapping[int, tuple[float, float, str]]],
                 ) -> list[Diagnostic]:
    found = []
    outside: list[str] = []  # joint targets outside their limits: one warning per constraint
    for k, name in enumerate(c.outputs):
        o = outputs[name]
        # the ranges the output cannot leave, (lo, hi, why); the first one the constraint
        # asks to leave is reported
        ranges: list[tuple[float, float, str]] = []
        if o.kind == "joint":
            j = joints[o.source]
            ranges.append((j.lower, j.upper, f"the limits {_interval(j.lower, j.upper, o.quantity)}"
                           f" of joint `{j.name}`"))
        elif o.kind == "feature":
            rng = _coordinate_ranges(chains[o.source]).get(o.coordinate)
            if rng is not None:
                lo, hi, what = rng
                ranges.append((lo, hi, f"the range of `{name}`, {what}: "
                                       f"{_interval(lo, hi, o.quantity)}"))
            rng = reach.get(o.source, {}).get(o.coordinate)
            if rng is not None:
                lo, hi, what = rng
                ranges.append((lo, hi, f"{what}, so `{name}` stays in "
                                       f"{_interval(lo, hi, o.quantity)}"))
        elif c.damping <= 0:  # a damped level settles at the best reachable value: intended
            index = indices[o.source]
            hi = 1.0 / index.damping ** 2 if index.damping > 0 else math.inf
            ranges.append((0.0, hi, f"the range of the index `{name}`: ({show(0.0)}, "
                           f"{show(hi)}] (1/damping^2); without `damping` on the constraint, "
                           "an index target out of reach drives its level's joints to their "
                           "velocity limits"))
        for lo, hi, why in ranges:
            if _report_outside(c, k, o, name, lo, hi, why, joints, band_spans, found,
                               outside):
                break
    if outside:
        assert c.target is not None
        where = f" (through synergy `{c.synergy}`)" if c.synergy else ""
        n = len(outside)
        listed = "; ".join(outside[:3]) + ("; ..." if n > 3 else "")
        found.append(Diagnostic(UNREACHABLE, (
            f"constraint `{c.name}`{where} sets {'a joint' if n == 1 else f'{n} joints'} "
            f"outside {'its' if n == 1 else 'their'} position limits: {listed}; the joint "
            "stops at its limit and the constraint stays relaxed (status RELAXED)"),
            c.target.span, "warning"))
    return found


def _report_outside(c: ir.Constraint, k: int, o: ir.Output, name: str, lo: float,
                    hi: float, why: str, joints: dict[str, ir.Joint],
                    band_spans: Mapping[str, Span], found: list[Diagnostic],
                    outside: list[str]) -> bool:
    """Warn (into found, or for joints into outside) if constraint c asks output o (its
    k-th) for a value outside [lo, hi]; whether it did."""
    if c.kind == "equality":
        values = _trajectory_values(c, k)
        if o.wraps:
            values = [_wrap(v) for v in values]
        bad = [v for v in values if not lo - _SAME <= v <= hi + _SAME
               or (o.kind == "index" and v <= 0.0)]
        if not bad:
            return False
        if o.kind == "joint":
            j = joints[o.source]
            limits = (f"[{show(math.degrees(lo))}, {show(math.degrees(hi))}] deg"
                      if o.quantity == "angle" else _interval(lo, hi, o.quantity))
            outside.append(f"`{j.name}` to {_with_unit(bad[0], o.quantity)}, limits "
                           f"{limits}")
            return True
        assert c.target is not None
        found.append(Diagnostic(UNREACHABLE, (
            f"constraint `{c.name}` asks `{name}` for {_with_unit(bad[0], o.quantity)}, "
            f"outside {why}; it stays relaxed (status RELAXED)"),
            c.target.span, "warning"))
        return True
    blo = ir.constant_value(c.lower[k]) if c.lower else None
    bhi = ir.constant_value(c.upper[k]) if c.upper else None
    if blo is None or bhi is None or (bhi >= lo - _SAME and blo <= hi + _SAME
                                      and not (o.kind == "index" and bhi <= 0.0)):
        return False
    found.append(Diagnostic(UNREACHABLE, (
        f"the band {_interval(blo, bhi, o.quantity)} of constraint `{c.name}` on "
        f"`{name}` does not meet {why}; it can never be met (status RELAXED)"),
        band_spans.get(c.name, c.span), "warning"))
    return True


def _conflicts(program: ir.TaskProgram, enabled: list[ir.Constraint],
               outputs: dict[str, ir.Output], band_spans: Mapping[str, Span],
               ) -> list[Diagnostic]:
    order = {c.name: k for k, c in enumerate(program.constraints)}
    wants = {c.name: _wants(c, outputs, band_spans) for c in enabled}
    # (first, second, output) -> phases where both are active, in phase order
    pairs: dict[tuple[str, str, str], list[str]] = {}
    for ph in program.phases:
        per_output: dict[str, list[_Want]] = {}
        for name in sorted(ph.active, key=order.__getitem__):
            for w in wants.get(name, ()):
                per_output.setdefault(w.output.name, []).append(w)
        for out_name, ws in per_output.items():
            for i, a in enumerate(ws):
                for b in ws[i + 1:]:
                    if a.constraint.name != b.constraint.name and _clash(a, b):
                        key = (a.constraint.name, b.constraint.name, out_name)
                        pairs.setdefault(key, []).append(ph.name)
    found = []
    for (first, second, out_name), phases in pairs.items():
        a = next(w for w in wants[first] if w.output.name == out_name)
        b = next(w for w in wants[second] if w.output.name == out_name)
        found.append(_conflict_message(a, b, phases, len(program.phases) > 1))
    return found


def _clash(a: _Want, b: _Want) -> bool:
    def apart(x: float, y: float) -> bool:
        d = _wrap(x - y) if a.output.wraps else x - y
        return abs(d) > _SAME * max(1.0, abs(x), abs(y))

    if a.value is not None and b.value is not None:
        return apart(a.value, b.value)
    if a.band is not None and b.band is not None:
        return a.band[1] < b.band[0] - _SAME or b.band[1] < a.band[0] - _SAME
    v, band = (a.value, b.band) if a.value is not None else (b.value, a.band)
    assert v is not None and band is not None
    return not band[0] - _SAME <= v <= band[1] + _SAME


def _describe(w: _Want) -> str:
    if w.value is not None:
        return f"sets it to {_with_unit(w.value, w.output.quantity)}"
    assert w.band is not None
    return f"keeps it in {_interval(*w.band, w.output.quantity)}"


def _conflict_message(a: _Want, b: _Want, phases: list[str], several: bool) -> Diagnostic:
    """a comes first in the spec; the warning points at b, a note at a."""
    la, lb = a.constraint.level, b.constraint.level
    out = a.output.name
    in_phase = ""
    if several:
        listed = ", ".join(f"`{p}`" for p in phases)
        in_phase = f" in phase{'s' if len(phases) > 1 else ''} {listed}"
    if la == lb:
        text = (f"constraints `{a.constraint.name}` and `{b.constraint.name}` cannot both "
                f"hold{in_phase}: on `{out}`, `{a.constraint.name}` {_describe(a)} and "
                f"`{b.constraint.name}` {_describe(b)}, at the same level {la}; the "
                f"controller meets them in least squares (status RELAXED, level {la})")
    else:
        hi_w, lo_w = (a, b) if la < lb else (b, a)
        text = (f"constraint `{lo_w.constraint.name}` (level {lo_w.constraint.level}) can "
                f"never be met{in_phase}: on `{out}` it {_describe(lo_w)}, but "
                f"`{hi_w.constraint.name}` (level {hi_w.constraint.level}) {_describe(hi_w)}"
                f" first (status RELAXED, level {lo_w.constraint.level})")
    return Diagnostic(CONFLICT, text, b.span, "warning",
                      (Note(f"`{a.constraint.name}` is here", a.span),))
