"""References to outputs (`grasp.r`, `q.arm_j1`, `q.GROUP`, `i_z`, aliases) and `output`
declarations."""

from __future__ import annotations

from ...errors import UnitMismatch, UnknownName, WrongType
from .. import ir, syntax
from ..diagnostics import Note, did_you_mean
from ..units import (
    ANGLE,
    LENGTH,
    PLAIN,
    QUANTITY_DIMS,
    dims_name,
)
from .context import Context
from .evaluate import Value
from .scope import KIND_WORDS, Quiet


def output(ck: Context, item: syntax.Output) -> None:
    if item.ref is None:
        expression_output(ck, item)
        return
    targets = resolve(ck, item.ref)
    if targets is None:
        ck.broken.add(item.name.name)
        return
    if len(targets) != 1:
        raise WrongType(one_scalar("an output names one scalar", ck, item.ref, targets),
                        item.ref.span)
    ck.decls[item.name.name].value = targets[0]


_QUANTITIES = {LENGTH: "length", ANGLE: "angle", PLAIN: "plain"}


def one_scalar(what: str, ck: Context, ref: syntax.Ref, targets: tuple[str, ...]) -> str:
    """The message for a reference to several outputs where one is due."""
    decl = ck.decls.get(ref.parts[0].name)
    if decl is not None and decl.kind == "chain" and len(ref.parts) == 1 and not ref.subset:
        coords = ", ".join(f"`{t}`" for t in targets)
        return f"{what}; `{ref.text}` is a chain: name one of its coordinates: {coords}"
    return f"{what}; `{ref.text}` has {len(targets)}"


def output_value(ck: Context, ref: syntax.Ref) -> Value:
    """The outputs ``ref`` names as a value of an expression: one item per output
    (OutputRef), the quantity's dimensions, a vector for a group, a chain or a subset."""
    names = resolve(ck, ref)
    if names is None:
        raise Quiet()
    quantities = {ck.outputs[n].quantity for n in names}
    dims = QUANTITY_DIMS[quantities.pop()] if len(quantities) == 1 else PLAIN
    first = ck.decls.get(ref.parts[0].name)
    whole_chain = first is not None and first.kind == "chain" and len(ref.parts) == 1
    group = ref.parts[0].name == "q" and len(ref.parts) == 2 and (
        ref.parts[1].name not in ck.joint_owner)
    vector = len(names) != 1 or ref.subset is not None or whole_chain or group
    return Value(tuple(ir.OutputRef(n) for n in names), dims, vector, ref.span)


def expression_output(ck: Context, item: syntax.Output) -> None:
    """``output NAME = EXPR``: a new scalar output, a function of the configuration (and
    of parameters and of ``elapsed``, the time in the phase), differentiated exactly like
    the others by the symbolic stage."""
    assert item.value is not None
    ck.output_scope = True
    try:
        v = ck.eval(item.value)
    finally:
        ck.output_scope = False
    if v.vector:
        raise WrongType(f"an output is one scalar; this expression has {len(v.items)} "
                        "values (take `dot`, `norm` or one coordinate)", item.value.span)
    quantity = _QUANTITIES.get(v.dims)
    if quantity is None:
        raise UnitMismatch(f"an output is a length, an angle or a plain number; this one "
                           f"is {dims_name(v.dims)}", item.value.span)
    if not ir.depends_on_state(v.items[0]) and ir.depends_on_time(v.items[0]):
        raise WrongType("this expression depends on time but not on the robot's "
                        "configuration: no motion can change it, so a constraint on it "
                        "could never be met; combine it with an output (`c.x - 0.1 m * "
                        "cos(1 rad/s * elapsed)`)", item.value.span)
    if not ir.depends_on_state(v.items[0]):
        raise WrongType("this expression does not depend on the robot's configuration: "
                        "an output reads outputs (`c.x`, `q.j1`, an index) or frames "
                        "(`origin(f)`); for a value use `const` or `param`",
                        item.value.span)
    name = item.name.name
    ck.outputs[name] = ir.Output(name, "expression", name, 0, quantity, item.span,
                                 expression=v.items[0])
    ck.decls[name].value = name


def reads_time(ck: Context, name: str) -> bool:
    """Whether output ``name`` reads ``elapsed``, itself or through the outputs it reads."""
    stack, seen = [name], set()
    while stack:
        n = stack.pop()
        out = ck.outputs.get(n)
        if n in seen or out is None or out.expression is None:
            continue
        seen.add(n)
        if ir.depends_on_time(out.expression):
            return True
        todo = [out.expression]
        while todo:
            x = todo.pop()
            if isinstance(x, ir.OutputRef):
                stack.append(x.name)
            elif isinstance(x, ir.Op):
                todo.extend(x.args)
    return False


def resolve(ck: Context, ref: syntax.Ref) -> tuple[str, ...] | None:
    """The output names a reference stands for (several for a joint group, a whole chain
    `place` or some of its coordinates `place.(x, y, z)`)."""
    first = ref.parts[0]
    if ref.subset is not None:
        return _subset(ck, ref)
    if first.name == "q":
        if len(ref.parts) != 2:
            raise WrongType("write `q.JOINT` or `q.GROUP`", ref.span)
        joints = ck.joints_of(ref.parts[1])
        if joints is None:
            return None
        names = []
        for j in joints:
            name = f"q.{j}"
            if name not in ck.outputs:
                qty = {ANGLE: "angle", LENGTH: "length"}.get(ck.joint_dims((j,)), "plain")
                ck.outputs[name] = ir.Output(name, "joint", j, 0, qty, ref.span)
            names.append(name)
        return tuple(names)
    decl = ck.decls.get(first.name)
    if decl is None and first.name in ck.local_names:
        raise WrongType(f"`{first.name}` is {ck.local_names[first.name]}, not an "
                        "output", ref.span)
    if decl is None:
        if first.name in ck.broken:
            return None
        chains = [n for n, d in ck.decls.items() if d.kind == "chain"]
        raise UnknownName(f"unknown output `{ref.text}`"
                          + did_you_mean(ref.text, output_names(ck, chains)), ref.span)
    if decl.value is None:
        if decl.kind == "output" and first.name not in ck.broken:
            raise UnknownName(f"output `{first.name}` is used before its definition",
                              ref.span, [Note("defined here", decl.span)])
        return None
    if decl.kind == "chain":
        if len(ref.parts) == 1:  # the whole chain: its six coordinates, in order
            return tuple(f"{first.name}.{c}" for c in decl.value.coordinates)
        if len(ref.parts) != 2:
            coords = ", ".join(f"`{first.name}.{c}`" for c in decl.value.coordinates)
            raise WrongType(f"`{first.name}` is a chain; name one of its coordinates: "
                            f"{coords}", ref.span)
        name = f"{first.name}.{ref.parts[1].name}"
        if name not in ck.outputs:
            coords = [f"{first.name}.{c}" for c in decl.value.coordinates]
            raise UnknownName(f"chain `{first.name}` has no coordinate "
                              f"`{ref.parts[1].name}`" + did_you_mean(name, coords),
                              ref.parts[1].span)
        return (name,)
    if len(ref.parts) != 1:
        raise WrongType(f"`{first.name}` is {KIND_WORDS[decl.kind]}; it has no parts",
                        ref.span)
    if decl.kind == "index":
        return (first.name,)
    if decl.kind == "output":
        return (decl.value,)
    if decl.kind == "group":
        raise WrongType(f"`{first.name}` is a joint group; write `q.{first.name}`",
                        ref.span)
    raise WrongType(f"`{first.name}` is {KIND_WORDS[decl.kind]}, not an output",
                    ref.span, [Note("defined here", decl.span)])


def _subset(ck: Context, ref: syntax.Ref) -> tuple[str, ...] | None:
    """``place.(x, y, z)``: coordinates of a chain, in the order written."""
    first = ref.parts[0]
    decl = ck.decls.get(first.name)
    if len(ref.parts) != 1 or decl is None or decl.kind != "chain":
        if decl is None and first.name in ck.broken:
            return None
        raise WrongType(f"`{ref.text}`: `NAME.(a, b, ...)` picks coordinates of a chain",
                        ref.span)
    if decl.value is None:
        return None
    coords = decl.value.coordinates
    names: list[str] = []
    assert ref.subset is not None
    for c in ref.subset:
        if c.name not in coords:
            raise UnknownName(f"chain `{first.name}` has no coordinate `{c.name}`"
                              + did_you_mean(c.name, coords), c.span)
        name = f"{first.name}.{c.name}"
        if name in names:
            raise WrongType(f"coordinate `{c.name}` is named twice", c.span)
        names.append(name)
    return tuple(names)


def output_names(ck: Context, chains: list[str]) -> list[str]:
    names = list(ck.outputs)
    names += [n for n, d in ck.decls.items() if d.kind in ("index", "output", "synergy")]
    return names
