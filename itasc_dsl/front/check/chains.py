"""Virtual kinematic chains (`chain`), configuration indices (`index`) and hand synergies
(`synergy`): each declares outputs."""

from __future__ import annotations

import math

from ...errors import (
    BadValue,
    DimensionMismatch,
    DuplicateDefinition,
    SpecError,
    UnknownName,
    Unsupported,
    WrongType,
)
from ...model.chains import CHAIN_KINDS, MOTIONS, UnsupportedChain
from ...model.chains import resolve as resolve_chain
from ...model.indices import INDEX_KINDS
from .. import ir, syntax
from ..diagnostics import did_you_mean
from ..units import (
    PLAIN,
)
from .context import Context


def chain_types() -> dict[str, tuple[tuple[str, ...], tuple[str, ...]]]:
    """Chain type -> (default coordinate names, quantity of each), from the catalogue."""
    return {n: (k.coordinates, k.quantities) for n, k in CHAIN_KINDS.items()}


def index_kinds() -> tuple[str, ...]:
    return tuple(INDEX_KINDS)



def chain(ck: Context, item: syntax.Chain) -> None:
    types = chain_types()
    kind = item.chain_type.name
    if kind not in types and kind != "custom":
        raise UnknownName(f"unknown chain type `{kind}`"
                          + did_you_mean(kind, list(types) + ["custom"]),
                          item.chain_type.span)
    o1, o2 = ck.frame_ref(item.source), ck.frame_ref(item.target)
    if o1 is None or o2 is None:
        ck.broken.add(item.name.name)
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
            if c.motion is None or c.motion.name not in MOTIONS:
                at = c.motion.span if c.motion is not None else c.span
                got = c.motion.name if c.motion is not None else "nothing"
                raise UnknownName(f"a custom chain coordinate starts with its motion "
                                  f"({', '.join(MOTIONS)}), got `{got}`"
                                  + (did_you_mean(got, MOTIONS) if c.motion else ""), at)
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
    ck.decls[item.name.name].value = chain
    wraps = CHAIN_KINDS[kind].wraps if kind in CHAIN_KINDS else True
    for i, (c, qty) in enumerate(zip(coords, quantities, strict=True)):
        name = f"{item.name.name}.{c}"
        ck.outputs[name] = ir.Output(name, "feature", item.name.name, i, qty, item.span,
                                     wrap=wraps)


def index(ck: Context, item: syntax.Index) -> None:
    kinds = index_kinds()
    kind = item.kind.name
    if kind not in kinds:
        raise UnknownName(f"unknown index `{kind}`" + did_you_mean(kind, kinds),
                          item.kind.span)
    spec_kind = INDEX_KINDS[kind]
    opts = ck.options(item.options, spec_kind.allows, f"index `{kind}`")
    for required in spec_kind.requires:
        if required not in opts:
            example = (f"`{kind} of FRAME in FRAME along [0, 0, 1, 0, 0, 0]`"
                       if "along" in spec_kind.requires else f"`{kind} of FRAME using GROUP`")
            raise WrongType(f"index `{kind}` needs `{required}`: e.g. {example}",
                            item.kind.span)
    of = ck.frame_ref(ck.name_option(opts["of"]))
    expressed = ck.frame_ref(ck.name_option(opts["in"])) if "in" in opts else "world"
    if of is None or expressed is None:
        ck.broken.add(item.name.name)
        return
    direction: tuple[float, ...] = ()  # (the Yoshikawa measure has none)
    if "along" in opts:
        direction = ck.vector(opts["along"].value, 6, PLAIN,  # type: ignore[arg-type]
                              "a twist direction [vx, vy, vz, wx, wy, wz]")
        norm = math.sqrt(sum(x * x for x in direction))
        if norm < 1e-12:
            raise BadValue("the direction must not be zero", opts["along"].value.span)
        if abs(norm - 1.0) > 1e-9:
            ck.out.warn(f"direction has norm {norm:.6g}; it is normalised",
                        opts["along"].value.span)
            direction = tuple(x / norm for x in direction)
    if "using" in opts:
        joints = ck.joints_of(ck.name_option(opts["using"]))
        if joints is None:
            ck.broken.add(item.name.name)
            return
    else:
        joints = tuple(ck.joint_owner)
    weights = tuple(1.0 for _ in joints)
    if "weights" in opts:
        w = ck.sized(opts["weights"].value, len(joints), PLAIN,  # type: ignore[arg-type]
                       "index weights")
        weights = tuple(ck.positive(x.value, opts["weights"].value.span,  # type: ignore
                                      "a joint weight") for x in w)
    damping = 1e-3
    if "damping" in opts:
        damping = ck.positive(ck.number(opts["damping"].value, PLAIN,  # type: ignore
                                            "the damping"),
                                opts["damping"].value.span, "the damping", allow_zero=True)
    ck.decls[item.name.name].value = ir.Index(item.name.name, kind, of, expressed,
                                                direction, joints, weights, damping,
                                                item.span)
    ck.outputs[item.name.name] = ir.Output(item.name.name, "index", item.name.name, 0,
                                             "plain", item.span)


def synergy(ck: Context, item: syntax.Synergy) -> None:
    decl = ck.lookup(item.group, ("group",), "joint group")
    if decl is None or decl.value is None:
        ck.broken.add(item.name.name)
        return
    joints: tuple[str, ...] = decl.value
    dims = ck.joint_dims(joints)
    columns: list[tuple[float, ...]] = []
    offset = tuple(0.0 for _ in joints)
    offsets = 0
    for stmt in item.body:
        try:
            values = ck.vector(stmt.value, len(joints), dims,  # type: ignore[arg-type]
                                 f"a synergy {stmt.key} for group `{item.group.name}` "
                                 f"({len(joints)} joints)")
        except SpecError as e:
            ck.error(e)
            ck.broken.add(item.name.name)
            continue
        if stmt.key == "column":
            columns.append(values)
        else:
            offsets += 1
            if offsets > 1:
                raise DuplicateDefinition("a synergy has one `offset`", stmt.key_span)
            offset = values
    if item.name.name in ck.broken:
        return
    if not columns:
        raise WrongType(f"synergy `{item.name.name}` needs at least one `column`",
                        item.name.span)
    matrix = tuple(tuple(col[i] for col in columns) for i in range(len(joints)))
    ck.decls[item.name.name].value = ir.Synergy(item.name.name, item.group.name, joints,
                                                  matrix, offset, item.span)
