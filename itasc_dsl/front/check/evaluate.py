"""Expressions of a spec -> checked values: SI items, dimensions, vector or scalar.

An expression is folded to a number where it has no runtime parameter, else kept as an
``ir.Expr`` tree that the symbolic stage evaluates at every step. The evaluator reads the
declarations table of the check context (``Context`` derives from ``Evaluator``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ...errors import BadValue, DimensionMismatch, UnitMismatch, UnknownName, WrongType
from .. import ir, syntax
from ..diagnostics import Note, did_you_mean
from ..source import Span
from ..units import (
    ANGLE,
    FRAME_FUNCTIONS,
    FUNCTIONS,
    LENGTH,
    PLAIN,
    TIME,
    VECTOR_FUNCTIONS,
    Dims,
    compatible,
    dims_name,
    show,
    unit,
)
from .scope import KIND_WORDS, Quiet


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


def fold(op: str, args: tuple[ir.Expr, ...]) -> ir.Expr:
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
                "norm": lambda: math.sqrt(sum(x * x for x in v)),
            }[op]()
        except (ZeroDivisionError, ValueError, OverflowError):
            raise ArithmeticError(op) from None
        if not math.isfinite(result):
            raise ArithmeticError(op)
        return ir.Num(float(result))
    if len(args) == 2 and op in "+-*":
        # x + 0, x - 0, x * 1 and x * 0 with a runtime x: the vector functions (dot,
        # cross with constant directions) make many of them
        a, b = args
        av = a.value if isinstance(a, ir.Num) else None
        bv = b.value if isinstance(b, ir.Num) else None
        if op == "*" and (av == 0.0 or bv == 0.0):
            return ir.Num(0.0)
        if op == "*" and av == 1.0:
            return b
        if op == "*" and bv == 1.0 or op in "+-" and bv == 0.0:
            return a
        if op == "+" and av == 0.0:
            return b
    return ir.Op(op, args)


def rpy_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll) (URDF's fixed-axis rpy)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    w = cr * cp * cy + sr * sp * sy
    x = sr * cp * cy - cr * sp * sy
    y = cr * sp * cy + sr * cp * sy
    z = cr * cp * sy - sr * sp * cy
    return (w, x, y, z)


def _sum(terms: list[ir.Expr]) -> ir.Expr:
    acc = terms[0]
    for t in terms[1:]:
        acc = fold("+", (acc, t))
    return acc


def _dot(a: tuple[ir.Expr, ...], b: tuple[ir.Expr, ...]) -> ir.Expr:
    return _sum([fold("*", (x, y)) for x, y in zip(a, b, strict=True)])


def _cross(a: tuple[ir.Expr, ...], b: tuple[ir.Expr, ...]) -> tuple[ir.Expr, ...]:
    def term(i: int, j: int) -> ir.Expr:
        return fold("-", (fold("*", (a[i], b[j])), fold("*", (a[j], b[i]))))

    return (term(1, 2), term(2, 0), term(0, 1))


class Evaluator:
    """Checks expressions against the declarations of a spec (see ``Context``)."""

    decls: dict[str, Any]
    broken: set[str]
    param_dims: dict[str, Dims]
    #: True while the expression of an ``output NAME = EXPR`` is checked: only there may
    #: an expression read outputs (``c.x``, ``q.j1``, an index) and frames (``origin(f)``)
    output_scope: bool = False

    def output_value(self, ref: syntax.Ref) -> Value:
        """The outputs a reference names, as a value (``Context`` implements it)."""
        raise NotImplementedError

    def frame_value(self, name: syntax.Name, what: str) -> Value:
        """``origin(F)`` or an axis of frame F, world coordinates (``Context``)."""
        raise NotImplementedError

    def _ref_value(self, e: syntax.Ref) -> Value:
        if len(e.parts) == 1 and e.subset is None:  # an imported name, `setup.k`, joined
            return self._name_value(syntax.Name(e.parts[0].name, e.span))
        if not self.output_scope:
            raise WrongType(f"`{e.text}` is an output; outputs are combined in "
                            "`output NAME = EXPR` statements, not in values", e.span)
        return self.output_value(e)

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
            items = tuple(fold("*", (x, ir.Num(scale))) if scale != 1.0 else x
                          for x in inner.items)
            return Value(items, dims, inner.vector, e.span)
        if isinstance(e, syntax.Unary):
            inner = self._eval(e.operand)
            return Value(tuple(fold("neg", (x,)) for x in inner.items), inner.dims,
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
                    if dims != PLAIN and not compatible(v.dims, dims):
                        raise UnitMismatch(f"vector mixes {dims_name(dims)} and "
                                           f"{dims_name(v.dims)}", sub.span)
                    dims = v.dims
                items.extend(v.items)
            return Value(tuple(items), dims, True, e.span)
        if isinstance(e, syntax.Call):
            return self._call(e)
        if isinstance(e, syntax.Ref):
            return self._ref_value(e)
        raise AssertionError(type(e))  # pragma: no cover

    def _name_value(self, e: syntax.Name) -> Value:
        if e.name == "pi":
            return Value((ir.Num(math.pi),), PLAIN, False, e.span)
        if e.name == "elapsed":
            return self._elapsed(e)
        decl = self.decls.get(e.name)
        if decl is None:
            if e.name in self.broken:
                raise Quiet()
            candidates = [n for n, d in self.decls.items() if d.kind in ("const", "param")]
            raise UnknownName(f"unknown constant `{e.name}`"
                              + did_you_mean(e.name, candidates + ["pi"]), e.span)
        if decl.kind == "param":
            if decl.value is None:
                raise Quiet()
            size = len(decl.value.items)
            if decl.value.vector:  # a vector parameter: one entry of p per item
                return Value(tuple(ir.ParamRef(e.name, k) for k in range(size)),
                             self.param_dims[e.name], True, e.span)
            return Value((ir.ParamRef(e.name),), self.param_dims[e.name], False, e.span)
        if decl.kind in ("index", "output", "chain") and self.output_scope:
            return self.output_value(syntax.Ref((syntax.Ident(e.name, e.span),), e.span))
        if decl.kind != "const":
            raise WrongType(f"`{e.name}` is {KIND_WORDS[decl.kind]}, not a number", e.span,
                            [Note("defined here", decl.span)])
        if decl.value is None:
            if e.name in self.broken:
                raise Quiet()
            raise UnknownName(f"constant `{e.name}` is used before its definition", e.span,
                              [Note("defined here", decl.span)])
        v: Value = decl.value
        return Value(v.items, v.dims, v.vector, e.span)

    def _elapsed(self, e: syntax.Name) -> Value:
        """``elapsed``: the time in the current phase (s), a value of output expressions
        only; anywhere else it would be a value that changes while the phase runs."""
        if not self.output_scope:
            raise WrongType("`elapsed` (the time in the current phase) can be used in "
                            "`output NAME = EXPR` statements and in conditions "
                            "(`elapsed > 2 s`), not in values; for a target that moves with "
                            "time write an output (`output e = c.x - 0.1 m * "
                            "cos(1 rad/s * elapsed)`) and constrain it, or use `ramp`",
                            e.span)
        return Value((ir.Elapsed(),), TIME, False, e.span)

    def _binary(self, e: syntax.Binary) -> Value:
        a, b = self._eval(e.left), self._eval(e.right)
        if a.vector and b.vector and len(a.items) != len(b.items):
            raise DimensionMismatch(f"vectors of different sizes ({len(a.items)} and "
                                    f"{len(b.items)})", e.span)
        if a.vector and b.vector and e.op in "*/":
            raise WrongType(f"`{e.op}` of two vectors is not defined", e.span)
        if e.op in "+-":
            if not (compatible(a.dims, b.dims) or compatible(b.dims, a.dims)):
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
        items = tuple(fold(op, (x, y)) for x, y in zip(ai, bi, strict=True))
        return Value(items, dims, a.vector or b.vector, e.span)  # type: ignore[arg-type]

    def _call(self, e: syntax.Call) -> Value:
        fn = e.function.name
        if fn in FRAME_FUNCTIONS:
            return self._frame_call(e)
        if fn in VECTOR_FUNCTIONS:
            return self._vector_call(e)
        if fn not in FUNCTIONS:
            known = FUNCTIONS + VECTOR_FUNCTIONS + FRAME_FUNCTIONS
            raise UnknownName(f"unknown function `{fn}`" + did_you_mean(fn, known),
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
            if not compatible(args[0].dims, ANGLE):
                raise UnitMismatch(f"`{fn}` takes an angle, not {dims_name(args[0].dims)}",
                                   args[0].span)
            dims = PLAIN
        elif fn == "sqrt":
            if any(x % 2 for x in args[0].dims):
                raise UnitMismatch(f"square root of {dims_name(args[0].dims)}", args[0].span)
            dims = tuple(x // 2 for x in args[0].dims)  # type: ignore[assignment]
        elif fn == "atan2":
            if not (compatible(args[0].dims, args[1].dims)
                    or compatible(args[1].dims, args[0].dims)):
                raise UnitMismatch(f"`atan2` of {dims_name(args[0].dims)} and "
                                   f"{dims_name(args[1].dims)}", e.span)
            dims = ANGLE
        else:
            dims = args[0].dims
        return Value((fold(fn, tuple(a.items[0] for a in args)),), dims, False, e.span)

    def _frame_call(self, e: syntax.Call) -> Value:
        fn = e.function.name
        arg = e.args[0] if len(e.args) == 1 else None
        if isinstance(arg, syntax.Ref) and len(arg.parts) == 1 and arg.subset is None:
            arg = syntax.Name(arg.parts[0].name, arg.span)  # an imported frame, `setup.tool`
        if not isinstance(arg, syntax.Name):
            raise WrongType(f"`{fn}` takes one frame, e.g. `{fn}(tip)`", e.span)
        if not self.output_scope:
            raise WrongType(f"`{fn}(...)` moves with the robot; it can be used in "
                            "`output NAME = EXPR` statements, not in values", e.span)
        return self.frame_value(arg, fn)

    def _vector_call(self, e: syntax.Call) -> Value:
        """dot(a, b), cross(a, b) (3-vectors), norm(a), angle(a, b) (3-vectors: the angle
        between them, in [0, pi])."""
        fn = e.function.name
        want = 1 if fn == "norm" else 2
        if len(e.args) != want:
            raise WrongType(f"`{fn}` takes {want} vector{'s' if want > 1 else ''}, got "
                            f"{len(e.args)} argument{'s' if len(e.args) != 1 else ''}",
                            e.span)
        args = [self._eval(a) for a in e.args]
        for a in args:
            if not a.vector:
                raise WrongType(f"`{fn}` takes vectors, not a scalar", a.span)
        if fn == "norm":
            a = args[0]
            return Value((fold("norm", a.items),), a.dims, False, e.span)
        a, b = args
        if len(a.items) != len(b.items):
            raise DimensionMismatch(f"`{fn}` of vectors of different sizes "
                                    f"({len(a.items)} and {len(b.items)})", e.span)
        if fn in ("cross", "angle") and len(a.items) != 3:
            raise DimensionMismatch(f"`{fn}` takes 3-vectors, got {len(a.items)} values",
                                    e.span)
        dims = tuple(x + y for x, y in zip(a.dims, b.dims, strict=True))
        if fn == "dot":
            return Value((_dot(a.items, b.items),), dims, False, e.span)  # type: ignore
        if fn == "cross":
            return Value(_cross(a.items, b.items), dims, True, e.span)  # type: ignore
        # the angle between two vectors, atan2(|a x b|, a . b): well conditioned everywhere
        # (acos of the normalised dot product loses half the digits near 0 and pi)
        angle = fold("atan2", (fold("norm", _cross(a.items, b.items)), _dot(a.items, b.items)))
        return Value((angle,), ANGLE, False, e.span)

    def expect(self, v: Value, dims: Dims, what: str) -> Value:
        if not compatible(v.dims, dims):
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
            return rpy_quaternion(r, p, y)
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
