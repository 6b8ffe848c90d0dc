"""References to outputs (`grasp.r`, `q.arm_j1`, `q.GROUP`, `i_z`, aliases) and `output`
declarations."""

from __future__ import annotations

from ...errors import UnknownName, Unsupported, WrongType
from .. import ir, syntax
from ..diagnostics import Note, did_you_mean
from ..units import (
    ANGLE,
    LENGTH,
)
from .context import Context
from .scope import KIND_WORDS


def output(ck: Context, item: syntax.Output) -> None:
    targets = resolve(ck, item.ref)
    if targets is None:
        ck.broken.add(item.name.name)
        return
    if len(targets) != 1:
        raise WrongType(f"an output names one scalar; `{item.ref.text}` has "
                        f"{len(targets)}", item.ref.span)
    ck.decls[item.name.name].value = targets[0]


def resolve(ck: Context, ref: syntax.Ref) -> tuple[str, ...] | None:
    """The output names a reference stands for (several for a joint group)."""
    first = ref.parts[0]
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
        return None
    if decl.kind == "chain":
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
    if decl.kind in ("index", "clearance"):
        return (first.name,)
    if decl.kind == "output":
        return (decl.value,)
    if decl.kind == "group":
        raise WrongType(f"`{first.name}` is a joint group; write `q.{first.name}`",
                        ref.span)
    raise WrongType(f"`{first.name}` is {KIND_WORDS[decl.kind]}, not an output",
                    ref.span, [Note("defined here", decl.span)])


def output_names(ck: Context, chains: list[str]) -> list[str]:
    names = list(ck.outputs)
    names += [n for n, d in ck.decls.items()
              if d.kind in ("index", "output", "synergy", "clearance")]
    return names


def no_clearance(ck: Context, names: tuple[str, ...], ref: syntax.Ref, use: str) -> None:
    """A clearance output is computed by the generated C after the QP data (only the
    pairs that are near; docs/collision.md), so nothing in that data may depend on it:
    `use` says what the reference was for ("constrained", "tested in a condition")."""
    for o in names:
        out = ck.outputs.get(o)
        if out is not None and out.kind == "clearance":
            raise Unsupported(f"`{ref.text}` is a clearance: it can be traced and read, not "
                              f"{use}; keep shapes apart with `avoid` (docs/collision.md)",
                              ref.span)
