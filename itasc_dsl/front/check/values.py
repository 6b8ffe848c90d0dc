"""Flags, constants and runtime parameters (`flag`, `const`, `param`), with `--set`."""

from __future__ import annotations

from ...errors import BadValue, ItascError, UnitMismatch, WrongType
from .. import ir, syntax
from ..units import (
    PLAIN,
    compatible,
    dims_name,
)
from .context import Context
from .evaluate import Value


def flag(ck: Context, item: syntax.Flag) -> None:
    value = item.value
    text = ck.overrides.get(item.name.name)
    if text is not None:
        if text.lower() not in ("on", "off", "true", "false", "1", "0"):
            raise BadValue(f"--set {item.name.name}={text}: a flag is `on` or `off`",
                           item.span)
        value = text.lower() in ("on", "true", "1")
    ck.decls[item.name.name].value = value


def const(ck: Context, item: syntax.Const) -> None:
    text = ck.overrides.get(item.name.name)
    if text is not None:
        # The value is an expression of the language, units included (`5 deg`).
        from ..parser import parse_text

        old = ck.eval(item.value)
        try:
            parsed = parse_text(f"const {item.name.name} = {text}", "--set")
            stmt = parsed.items[0]
            assert isinstance(stmt, syntax.Const) and len(parsed.items) == 1
            new = ck.eval(stmt.value)
        except (ItascError, AssertionError, IndexError):
            raise BadValue(f"--set {item.name.name}={text}: not a value (write e.g. "
                           f"`--set {item.name.name}=2.5` or `=10deg`)", item.span) from None
        if not (compatible(new.dims, old.dims) or compatible(old.dims, new.dims)):
            raise UnitMismatch(f"--set {item.name.name}={text}: {dims_name(new.dims)} "
                               f"where the spec has {dims_name(old.dims)}", item.span)
        ck.decls[item.name.name].value = Value(new.items, old.dims if new.dims == PLAIN
                                                 else new.dims, new.vector, item.value.span)
        return
    ck.decls[item.name.name].value = ck.eval(item.value)


def param(ck: Context, item: syntax.Param) -> None:
    v = ck.eval(item.value)
    if not v.constant:
        raise WrongType("a parameter's default must be a number or a vector of numbers "
                        "(known at compile time)", v.span)
    ck.param_dims[item.name.name] = v.dims
    ck.decls[item.name.name].value = v
    size = len(v.items)
    if v.vector:  # a 3-D point, a 6-D pose, a twist: one entry of p per item
        meaning = f"{item.name.name} ({size} values, {dims_name(v.dims)}, SI)"
    else:
        meaning = f"{item.name.name} ({dims_name(v.dims)}, SI)"
    ck.params.append(ir.Parameter(item.name.name, size, v.floats(), meaning, item.span))
