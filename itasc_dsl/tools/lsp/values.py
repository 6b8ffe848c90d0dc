"""Values of constant expressions for hover: SI numbers and their dimensions.

Hover shows a constant's value even while another statement of the spec has an error,
when the checker gives no program, so the values are computed here from the syntax tree
with the checker's own units (``units.unit``). Only what hover shows is computed: a value
that the checker would reject (units that do not add up, a division by zero) is simply
not shown; the checker's diagnostic says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...front import syntax
from .units import Dims, dims_name, si_symbol, unit

PLAIN: Dims = (0, 0, 0)
_FUNCTIONS = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "sqrt": math.sqrt,
              "abs": abs, "atan2": math.atan2}


@dataclass(frozen=True)
class Quantity:
    """SI values (one for a scalar) and dimensions (exponents of m, rad, s)."""

    values: tuple[float, ...]
    dims: Dims
    vector: bool

    def show(self) -> str:
        """``1.5708 rad``, ``[0.55, 0.2, 0.15] m``, ``5 1/s``."""
        nums = ", ".join(f"{v:.6g}" for v in self.values)
        text = f"[{nums}]" if self.vector else nums
        sym = si_symbol(self.dims)
        return f"{text} {sym}" if sym else text

    @property
    def dimension(self) -> str:
        return dims_name(self.dims)


class _NoValue(Exception):
    pass


def evaluate(e: syntax.Expr, consts: dict[str, syntax.Expr],
             params: dict[str, syntax.Expr] | None = None) -> Quantity | None:
    """The value of ``e`` with constants ``consts`` (name -> defining expression) and
    parameters at their defaults; None when it has none."""
    try:
        return _eval(e, consts, params or {}, frozenset(), 0)
    except (_NoValue, ArithmeticError, ValueError, KeyError, TypeError, RecursionError):
        return None


def _eval(e: object, consts: dict[str, syntax.Expr], params: dict[str, syntax.Expr],
          seen: frozenset[str], depth: int) -> Quantity:
    if depth > 200:
        raise _NoValue
    d = depth + 1
    if isinstance(e, syntax.Number):
        v = e.value
        if not math.isfinite(v):
            raise _NoValue
        return Quantity((v,), PLAIN, False)
    if isinstance(e, syntax.Name):
        if e.name == "pi":
            return Quantity((math.pi,), PLAIN, False)
        table = consts if e.name in consts else params
        if e.name not in table or e.name in seen:
            raise _NoValue
        return _eval(table[e.name], consts, params, seen | {e.name}, d)
    if isinstance(e, syntax.WithUnit):
        inner = _eval(e.value, consts, params, seen, d)
        if inner.dims != PLAIN:
            raise _NoValue
        scale, dims = unit(e.unit)
        return Quantity(tuple(x * scale for x in inner.values), dims, inner.vector)
    if isinstance(e, syntax.Unary):
        inner = _eval(e.operand, consts, params, seen, d)
        return Quantity(tuple(-x for x in inner.values), inner.dims, inner.vector)
    if isinstance(e, syntax.Vector):
        items = [_eval(x, consts, params, seen, d) for x in e.items]
        if any(i.vector for i in items):
            raise _NoValue
        dims = next((i.dims for i in items if i.dims != PLAIN), PLAIN)
        return Quantity(tuple(i.values[0] for i in items), dims, True)
    if isinstance(e, syntax.Binary):
        return _binary(e, _eval(e.left, consts, params, seen, d),
                       _eval(e.right, consts, params, seen, d))
    if isinstance(e, syntax.Call):
        fn = _FUNCTIONS.get(e.function.name)
        args = [_eval(a, consts, params, seen, d) for a in e.args]
        if fn is None or any(a.vector for a in args):
            raise _NoValue
        value = float(fn(*(a.values[0] for a in args)))
        name = e.function.name
        dims = args[0].dims
        if name in ("sin", "cos", "tan"):
            dims = PLAIN
        elif name == "atan2":
            dims = (0, 1, 0)
        elif name == "sqrt":
            dims = tuple(x // 2 for x in dims)  # type: ignore[assignment]
        if not math.isfinite(value):
            raise _NoValue
        return Quantity((value,), dims, False)
    raise _NoValue


def _binary(e: syntax.Binary, a: Quantity, b: Quantity) -> Quantity:
    if a.vector and b.vector and len(a.values) != len(b.values):
        raise _NoValue
    n = max(len(a.values), len(b.values))
    av = a.values if a.vector else a.values * n
    bv = b.values if b.vector else b.values * n
    if e.op in "+-":
        dims = a.dims if a.dims != PLAIN else b.dims
        sign = 1.0 if e.op == "+" else -1.0
        vals = tuple(x + sign * y for x, y in zip(av, bv, strict=True))
    elif e.op == "*":
        dims = tuple(x + y for x, y in zip(a.dims, b.dims, strict=True))  # type: ignore
        vals = tuple(x * y for x, y in zip(av, bv, strict=True))
    else:
        dims = tuple(x - y for x, y in zip(a.dims, b.dims, strict=True))  # type: ignore
        vals = tuple(x / y for x, y in zip(av, bv, strict=True))
    if not all(math.isfinite(v) for v in vals):
        raise _NoValue
    return Quantity(vals, dims, a.vector or b.vector)  # type: ignore[arg-type]


def tables(spec: syntax.Spec) -> tuple[dict[str, syntax.Expr], dict[str, syntax.Expr]]:
    """(consts, params): name -> defining expression, first definition of each."""
    consts: dict[str, syntax.Expr] = {}
    params: dict[str, syntax.Expr] = {}
    for item in spec.items:
        if isinstance(item, syntax.Const):
            consts.setdefault(item.name.name, item.value)
        elif isinstance(item, syntax.Param):
            params.setdefault(item.name.name, item.value)
    return consts, params
