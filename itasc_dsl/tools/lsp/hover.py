"""Hover: what the thing under the cursor is, in the compiler's terms (Markdown).

A declaration's kind and value in SI units with its dimension; for a chain its type,
frames and the quantity and meaning of each coordinate (from the catalogue
``model/chains.py``); for a joint its limits from the robot model (and the spec's
``limits`` where they differ); for a constraint its kind, priority level and gain; for a
number with a unit, or a unit alone, what it is in SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ...front import ir, syntax
from ...front.source import Span
from .document import Snapshot
from .index import Symbol
from .lexer import Token
from .units import dims_name, si_symbol, unit
from .values import evaluate, tables


@dataclass(frozen=True)
class HoverInfo:
    markdown: str
    span: Span  # what the hover covers


def _g(x: float) -> str:
    return f"{x:.6g}"


_MOTION_WORDS = {"t": "translation along", "r": "rotation about",
                 "l": "rotation-vector (log map) component along"}
_ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth")


def motion_meaning(motion: str) -> str:
    """``tx`` -> ``translation along x``."""
    return f"{_MOTION_WORDS[motion[0]]} {motion[1]}"


def hover(snap: Snapshot, line: int, column: int) -> HoverInfo | None:
    """Hover at a 1-based point of the snapshot, or None when there is nothing to say."""
    tok = snap.token_at(line, column)
    if tok is not None and tok.kind == "unit":
        return HoverInfo(_unit_text(tok.text), _tok_span(tok))
    if tok is not None and tok.kind == "number":
        text = _number_text(snap, tok)
        if text:
            return HoverInfo(text, _tok_span(tok))
    found = snap.key_at(line, column)
    if found is None:
        return None
    key, where = found
    span = _tok_span(where) if isinstance(where, Token) else where
    text = describe(snap, key)
    return HoverInfo(text, span) if text else None


def _tok_span(tok: Token) -> Span:
    return Span(tok.line, tok.column, tok.line, tok.end)


def _unit_text(word: str) -> str:
    try:
        scale, dims = unit(word)
    except (KeyError, ValueError):
        return f"`{word}`: not a unit"
    si = si_symbol(dims)
    return f"**unit** `{word}`: {dims_name(dims)}; 1 {word} = {_g(scale)} {si} (SI)"


def _number_text(snap: Snapshot, tok: Token) -> str | None:
    """``-90 deg`` -> its SI value, when a unit follows the number."""
    i = snap.tokens.index(tok)
    nxt = snap.tokens[i + 1] if i + 1 < len(snap.tokens) else None
    if nxt is None or nxt.kind != "unit" or nxt.line != tok.line:
        return None
    try:
        scale, dims = unit(nxt.text)
        value = float(tok.text) * scale
    except (KeyError, ValueError, OverflowError):
        return None
    return (f"`{tok.text} {nxt.text}` = {_g(value)} {si_symbol(dims)}: "
            f"{dims_name(dims)}")


def describe(snap: Snapshot, key: tuple[str, ...]) -> str | None:
    """The hover text of a symbol key."""
    ix = snap.index
    kind = key[0]
    if kind == "builtin":
        return _BUILTIN.get(key[1])
    if kind == "chain-type":
        return _chain_type_text(key[1])
    if kind == "index-kind":
        from ...model.indices import INDEX_KINDS

        k = INDEX_KINDS.get(key[1])
        return f"**index kind** `{key[1]}`: {k.description}" if k else None
    if kind == "motion":
        m = key[1]
        return f"**motion** `{m}`: {motion_meaning(m)}" if m[:1] in "tr" and m[1:] in (
            "x", "y", "z") else None
    if kind == "function":
        return _FUNCTION.get(key[1])
    if ix is None:
        return None
    sym = ix.symbols.get(key)
    if sym is None:
        return None
    handler = _HANDLERS.get(sym.kind)
    return handler(snap, sym) if handler is not None else None


_BUILTIN = {
    "pi": f"**pi** = {_g(math.pi)} (a plain number)",
    "world": "**world**: the world frame (the scene's origin; z up)",
    "q": "**q**: the joint positions: `q.JOINT` for one joint, `q.GROUP` for a group "
         "(rad for revolute joints, m for prismatic ones)",
    "elapsed": "**elapsed**: the time in the current phase (s; 0 when it starts), in "
               "conditions (`elapsed > 2 s`) and in `output` expressions (outputs that "
               "move with time)",
}
_FUNCTION = {
    "sin": "**sin**(angle) -> a plain number", "cos": "**cos**(angle) -> a plain number",
    "tan": "**tan**(angle) -> a plain number",
    "sqrt": "**sqrt**(x): the square root; dimensions halve (sqrt of m^2 is m)",
    "abs": "**abs**(x): the absolute value, same dimensions",
    "atan2": "**atan2**(y, x) -> an angle (rad); y and x of the same dimensions",
}


def _chain_type_text(name: str) -> str | None:
    from ...model.chains import CHAIN_KINDS

    if name == "custom":
        return ("**chain type** `custom`: six elementary motions named in the list, "
                "`(tx x, ty y, tz z, rx a, ry b, rz c)`; three translations then three "
                "distinct rotations, or the motions of a catalogue chain")
    k = CHAIN_KINDS.get(name)
    if k is None:
        return None
    motions = " ".join(f"{m[0].upper()}{m[1]}({c})" for m, c in zip(k.transforms,
                                                                    k.coordinates,
                                                                    strict=True))
    text = f"**chain type** `{name}`: o1 -> o2 through {motions}"
    return text + (f"\n\nsingular where {k.singularities}" if k.singularities else "")


# ---- declarations ---------------------------------------------------------------------


def _si(snap: Snapshot, e: Any) -> Any:
    """The Quantity of an expression of the snapshot's spec, or None."""
    if snap.tree is None or isinstance(e, syntax.Ident):
        return None
    consts, params = tables(snap.tree)
    return evaluate(e, consts, params)


def _values(snap: Snapshot, e: syntax.Expr) -> str:
    q = _si(snap, e)
    if q is None:
        return ""
    return f"\n\nvalue in SI units: `{q.show()}`; {q.dimension}"


def _const(snap: Snapshot, s: Symbol) -> str:
    item: syntax.Const = s.node
    return f"**const** `{s.name}`" + _values(snap, item.value)


def _param(snap: Snapshot, s: Symbol) -> str:
    item: syntax.Param = s.node
    return (f"**param** `{s.name}`: a runtime parameter (read from `p` at every step)"
            + _values(snap, item.value).replace("value in SI units", "default"))


def _flag(snap: Snapshot, s: Symbol) -> str:
    item: syntax.Flag = s.node
    return (f"**flag** `{s.name}` = {item.value_text} (switch it with "
            f"`--set {s.name}=on|off`)")


def _robot(snap: Snapshot, s: Symbol) -> str:
    item: syntax.Robot = s.node
    head = f"**robot** `{s.name}` from `{item.path.value}`"
    model = snap.models.get(s.name)
    if model is None:
        return head + ("\n\nthe model is not loaded (see the diagnostic on this line)"
                       if s.name in snap.models else "\n\nthe model is not loaded yet")
    groups = [f"`{g.name.name}` ({len(g.joints)})" for g in item.body
              if isinstance(g, syntax.Group)]
    text = (f"{head}\n\n{len(model.joints)} joints, {len(model.site_names)} sites, "
            f"{len(model.link_names)} links")
    return text + ("; groups: " + ", ".join(groups) if groups else "")


def _group(snap: Snapshot, s: Symbol) -> str:
    item: syntax.Group = s.node
    joints = ", ".join(f"`{j.name}`" for j in item.joints)
    return f"**group** `{s.name}` of robot `{s.owner}`: {len(item.joints)} joints: {joints}"


def _object(snap: Snapshot, s: Symbol) -> str:
    item: syntax.Object = s.node
    text = f"**object** `{s.name}`"
    pos = _values(snap, item.position).replace("value in SI units", "position")
    text += pos
    if item.is_param:
        text += (f"\n\nits pose is the runtime parameter `{s.name}.pose` "
                 "(x y z qw qx qy qz); the position above is its default")
    return text


def _frame(snap: Snapshot, s: Symbol) -> str:
    item: syntax.Frame = s.node
    on = item.on.name
    if on == "world":
        where = "on the world"
    elif item.part is not None and item.part_name is not None:
        where = f"on robot `{on}`, {item.part} `{item.part_name.name}`"
    else:
        where = f"on object `{on}`"
    text = f"**frame** `{s.name}` {where}"
    if item.position is not None:
        text += _values(snap, item.position).replace("value in SI units", "offset")
    if item.orientation is not None:
        o = item.orientation
        text += _values(snap, o.value).replace("value in SI units", o.kind)
    return text


def _chain(snap: Snapshot, s: Symbol) -> str:
    from ...model.chains import CHAIN_KINDS, UnsupportedChain, resolve

    item: syntax.Chain = s.node
    ctype = item.chain_type.name
    kind = CHAIN_KINDS.get(ctype)
    if ctype == "custom":
        try:
            kind = resolve("custom", [c.motion.name if c.motion else "" for c in
                                      item.coordinates])
        except UnsupportedChain:
            kind = None
    head = (f"**chain** `{s.name}`: {ctype}, from frame `{item.source.name}` (o1) to "
            f"frame `{item.target.name}` (o2)")
    if kind is None:
        return head
    names = [c.name.name for c in item.coordinates] or list(kind.coordinates)
    rows = ["| coordinate | quantity | meaning |", "| --- | --- | --- |"]
    for i, (c, qty, m) in enumerate(zip(names, kind.quantities, kind.transforms,
                                        strict=False)):
        rows.append(f"| `{s.name}.{c}` | {_quantity(qty)} | "
                    f"{_coord_meaning(kind, i, m, names)} |")
    text = head + "\n\n" + "\n".join(rows)
    if kind.singularities:
        text += f"\n\nsingular where {kind.singularities}"
    return text


def _quantity(qty: str) -> str:
    return {"length": "length (m)", "angle": "angle (rad)"}.get(qty, qty)


def _coord_meaning(kind: Any, i: int, motion: str, names: list[str]) -> str:
    of = "of o1" if i == 0 else "of the frame reached by " + ", ".join(names[:i])
    text = f"{motion_meaning(motion)} {of} ({_ORDINALS[i]} motion)"
    rng = kind.ranges.get(i)
    if rng is not None:
        lo, hi, what = rng
        text += f"; {what}, in [{_g(lo)}, {_g(hi)}]"
    return text


def _coord(snap: Snapshot, s: Symbol) -> str:
    chain = snap.index.symbols.get(("name", s.owner)) if snap.index else None
    text = f"**coordinate** `{s.name}` of chain `{s.owner}`"
    if chain is None or not isinstance(chain.node, syntax.Chain):
        return text
    table = _chain(snap, chain)
    row = next((r for r in table.splitlines() if r.startswith(f"| `{s.owner}.{s.name}`")),
               None)
    if row is not None:
        cells = [c.strip() for c in row.strip("|").split("|")]
        text += f": {cells[1]}; {cells[2]}"
    return text + f"\n\n{table.splitlines()[0]}"


def _index(snap: Snapshot, s: Symbol) -> str:
    from ...model.indices import INDEX_KINDS

    item: syntax.Index = s.node
    k = INDEX_KINDS.get(item.kind.name)
    opts = ", ".join(f"{o.key} `{getattr(o.value, 'name', '...')}`" for o in item.options
                     if o.key in ("of", "in", "using"))
    text = f"**index** `{s.name}`: {item.kind.name}"
    if k is not None:
        text += f", {k.description}"
    return text + (f"\n\n{opts}" if opts else "") + "\n\na plain number (an output)"


def _synergy(snap: Snapshot, s: Symbol) -> str:
    item: syntax.Synergy = s.node
    cols = sum(1 for o in item.body if o.key == "column")
    return (f"**synergy** `{s.name}` on group `{item.group.name}`: {cols} "
            f"column{'s' if cols != 1 else ''} (q = offset + S s)")


def _output(snap: Snapshot, s: Symbol) -> str:
    item: syntax.Output = s.node
    if item.ref is None:
        from ...front.fmt import expr

        return f"**output** `{s.name}` = `{expr(item.value)}` (an expression)"
    return f"**output** `{s.name}` = `{item.ref.text}`"


def _joint(snap: Snapshot, s: Symbol) -> str:
    model = snap.models.get(s.owner or "")
    head = f"**joint** `{s.name}` of robot `{s.owner}`"
    if model is None:
        return head
    if s.name not in model.joint_names:  # a coordinate or velocity of a base or ball joint
        return head
    j = model.joint(s.name)
    text = head + f" ({j.kind})\n\n" + _limits_line("model limits", j.kind, j.lower, j.upper,
                                                     j.velocity)
    if snap.program is not None:
        pj = next((x for x in snap.program.joints if x.name == s.name), None)
        if pj is not None and (pj.lower, pj.upper, pj.velocity) != (j.lower, j.upper,
                                                                    j.velocity):
            text += "\n\n" + _limits_line("with the spec's `limits`", j.kind, pj.lower,
                                          pj.upper, pj.velocity)
    return text


def _limits_line(what: str, kind: str, lo: float, hi: float, v: float) -> str:
    angle = kind != "prismatic"
    u = "rad" if angle else "m"

    def deg(*xs: float) -> str:
        return " (" + ", ".join(_g(math.degrees(x)) for x in xs) + " deg)" if angle else ""

    text = f"{what}: position in [{_g(lo)}, {_g(hi)}] {u}"
    if math.isfinite(lo) and math.isfinite(hi):
        text += deg(lo, hi).replace("(", "([").replace(" deg)", "] deg)")
    if math.isfinite(v):
        text += f"; velocity <= {_g(v)} {u}/s" + (f" ({_g(math.degrees(v))} deg/s)"
                                                   if angle else "")
    else:
        text += "; no velocity limit"
    return text


def _part(snap: Snapshot, s: Symbol) -> str:
    model = snap.models.get(s.owner or "")
    text = f"**{s.kind}** `{s.name}` of robot `{s.owner}`"
    if model is None:
        return text
    try:
        f = model.frame(s.name)
    except KeyError:
        return text
    parent = "the base" if f.parent < 0 else f"joint `{model.joints[f.parent].name}`"
    xyz = ", ".join(_g(f.placement[r][3]) for r in range(3))
    return text + f", attached to {parent} at [{xyz}] m"


def _constraint(snap: Snapshot, s: Symbol) -> str:
    item: syntax.Constraint = s.node
    checked = None
    if snap.program is not None:
        checked = next((c for c in snap.program.constraints if c.name == s.name), None)
    what = "an equality" if item.kind == "equality" else "a band"
    text = f"**constraint** `{s.name}`: {what} on `{item.ref.text}`"
    target = item.target.value if isinstance(item.target, syntax.Constant) else item.band
    q = _si(snap, target) if target is not None else None
    if q is not None:
        text += f" {'->' if item.kind == 'equality' else 'in'} `{q.show()}`"
    elif isinstance(item.target, (syntax.Ramp, syntax.Hold)):
        text += " -> " + ("hold" if isinstance(item.target, syntax.Hold) else
                          f"a {item.target.profile} trajectory")
    opts = {o.key: o for o in item.options}
    if checked is not None:
        gain = (f"{_g(checked.gain.value)} 1/s" if isinstance(checked.gain, ir.Num)
                else f"`{checked.gain}` (runtime)")
        text += f"\n\nlevel {checked.level} (1 is the highest), gain {gain}"
        if checked.damping:
            text += f", damping {_g(checked.damping)}"
        if checked.guard is not None:
            state = "on" if checked.enabled else "off"
            text += f"; only if flag `{checked.guard}` (now {state})"
    else:
        level, gain = "1 (default)", "1 1/s (default)"
        if "priority" in opts:
            q = _si(snap, opts["priority"].value)
            level = q.show() if q is not None else "?"
        if "gain" in opts:
            q = _si(snap, opts["gain"].value)
            gain = q.show() if q is not None else "`" + _expr_text(opts["gain"].value) + "`"
        text += f"\n\nlevel {level} (1 is the highest), gain {gain}"
    return text


def _expr_text(e: Any) -> str:
    return getattr(e, "name", None) or getattr(e, "text", None) or "..."


def _phase(snap: Snapshot, s: Symbol) -> str:
    item: syntax.Phase = s.node
    active = [n.name for st in item.body if isinstance(st, syntax.Activate) for n in st.names]
    nexts = [st.target.name for st in item.body if isinstance(st, syntax.Transition)]
    text = f"**phase** `{s.name}`: activates " + (", ".join(f"`{a}`" for a in active)
                                                  or "nothing")
    if nexts:
        text += "; next: " + ", ".join(f"`{n}`" for n in nexts)
    if snap.tree is not None:
        first = next((i for i in snap.tree.items if isinstance(i, syntax.Phase)), None)
        if first is not None and first.name.name == s.name:
            text += " (the initial phase)"
    return text


_HANDLERS = {
    "const": _const, "param": _param, "flag": _flag, "robot": _robot, "group": _group,
    "object": _object, "frame": _frame, "chain": _chain, "coord": _coord, "index": _index,
    "synergy": _synergy, "output": _output, "joint": _joint, "site": _part, "link": _part,
    "constraint": _constraint, "phase": _phase,
}
