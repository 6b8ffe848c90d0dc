"""`avoid` and `clearance` statements: names of collision shapes and of sets of them,
resolved against the robots' and the scene's collision geometry (docs/collision.md).

A name in an `avoid` or `clearance` list is, in this order: a shape (an MJCF geom or a
URDF collision element), a robot link, a robot, a joint group (the shapes of the links its
joints move), a spec object or a scene body (its shapes and those of the bodies under
it), or `world` (every shape of the scene that is not on a robot); `avoid self` stands
for every pair of shapes of the same robot. Pairs that can never matter are left out
here and listed: a shape with itself, two shapes that do not move relative to each other
(the same rigid body, or both fixed in the world), and shapes on links adjacent in the
kinematic tree (joined by joints through links that carry no shape). The lowering leaves
out the self pairs that cannot meet within the joint limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ...errors import BadValue, ModelProblem, UnknownName
from ...model.shapes import ShapeLoadError, read_shapes
from .. import ir, syntax
from ..diagnostics import did_you_mean
from ..units import LENGTH, RATE
from .context import Context

#: defaults (docs/collision.md): the clearance kept, the distance below which a pair's
#: row is in the QP, and the velocity damper's gain
MARGIN = 0.01
ACTIVATION = 0.05
GAIN = 5.0


@dataclass
class _Catalogue:
    shapes: dict[str, ir.CollisionShape] = field(default_factory=dict)
    # rigid body of a robot shape: (robot, joint index it hangs from; -1 the base)
    body: dict[str, tuple[str, int]] = field(default_factory=dict)
    sets: dict[str, tuple[str, ...]] = field(default_factory=dict)
    has_scene: bool = False


def _quaternion(M) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of the rotation part of a 4x4 pose."""
    r = [[M[i][j] for j in range(3)] for i in range(3)]
    tr = r[0][0] + r[1][1] + r[2][2]
    if tr > 0:
        s = 2 * math.sqrt(tr + 1)
        q = (s / 4, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s)
    else:
        i = max(range(3), key=lambda k: r[k][k])
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2 * math.sqrt(max(1 + r[i][i] - r[j][j] - r[k][k], 1e-300))
        v = [0.0, 0.0, 0.0]
        v[i] = s / 4
        v[j] = (r[j][i] + r[i][j]) / s
        v[k] = (r[k][i] + r[i][k]) / s
        q = ((r[k][j] - r[j][k]) / s, v[0], v[1], v[2])
    n = math.sqrt(sum(x * x for x in q))
    return tuple(x / n for x in q)  # type: ignore[return-value]


def _inverse(M):
    R = [[M[j][i] for j in range(3)] for i in range(3)]
    p = [-sum(R[i][k] * M[k][3] for k in range(3)) for i in range(3)]
    return tuple(tuple(R[i] + [p[i]]) for i in range(3)) + ((0.0, 0.0, 0.0, 1.0),)


def _mul(a, b):
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4))
                 for i in range(4))


def _add_set(cat: _Catalogue, name: str, members) -> None:
    members = tuple(members)
    if members and name not in cat.sets:
        cat.sets[name] = members


def catalogue(ck: Context) -> _Catalogue:
    """Every collision shape of the spec's robots and scene, and the named sets of them
    (built once per check)."""
    cached = getattr(ck, "_collision_catalogue", None)
    if cached is not None:
        return cached
    cat = _Catalogue()
    robot_links: set[str] = set()
    for name, decl in ck.decls.items():
        if decl.kind != "robot" or decl.value is None or name not in ck.robot_models:
            continue
        model = ck.robot_models[name]
        robot_links |= set(model.link_names)
        try:
            sf = read_shapes(ck.source.directory / decl.value.path)
        except ShapeLoadError as e:
            ck.error(ModelProblem(f"robot `{name}`: {e}", decl.node.path.span))
            continue
        parent = {f.name: f.parent for f in model.frames}
        mine = []
        for s in sf.shapes:
            if s.body not in parent:
                continue  # on the file's world body: not part of the robot
            shape_name = s.name if s.name not in cat.shapes else f"{name}_{s.name}"
            # the pose in the body's frame, which is the link frame of the kinematics
            cat.shapes[shape_name] = ir.CollisionShape(
                shape_name, s.kind, s.size, "robot", name, s.body,
                (s.pose[0][3], s.pose[1][3], s.pose[2][3]), _quaternion(s.pose), s.origin)
            cat.body[shape_name] = (name, parent[s.body])
            mine.append(shape_name)
        _add_set(cat, name, mine)
        for link in model.link_names:
            _add_set(cat, link, [n for n in mine if cat.shapes[n].link == link])
        for gname, gdecl in ck.decls.items():
            if gdecl.kind == "group" and gdecl.value:
                idx = {model.joint_names.index(j) for j in gdecl.value
                       if j in model.joint_names}
                _add_set(cat, gname, [n for n in mine if cat.body[n][1] in idx])
    scenes = [i for i in ck.spec.items if isinstance(i, syntax.Scene)]
    if scenes:
        path = ck.source.directory / scenes[0].path.value
        try:
            sf = read_shapes(path) if path.is_file() else None
        except ShapeLoadError as e:
            ck.error(ModelProblem(str(e), scenes[0].path.span))
            sf = None
        if sf is not None:
            cat.has_scene = True
            _scene_shapes(ck, cat, sf, robot_links)
    ck._collision_catalogue = cat  # type: ignore[attr-defined]
    return cat


def _scene_shapes(ck: Context, cat: _Catalogue, sf, robot_links: set[str]) -> None:
    objects = {n for n, d in ck.decls.items() if d.kind == "object"}

    def ancestors(body: str | None) -> list[str]:
        out = []
        while body:
            out.append(body)
            b = sf.body(body)
            body = b.parent if b else None
        return out

    world = []
    members: dict[str, list[str]] = {}
    for s in sf.shapes:
        up = ancestors(s.body if s.body != "world" else None)
        if any(b in robot_links for b in up):
            continue
        if s.name in cat.shapes:
            continue  # a robot's own geom, or a duplicate name
        owner = next((b for b in up if b in objects), None)
        if owner is not None:
            M = _mul(_mul(_inverse(sf.world_pose(owner)), sf.world_pose(s.body)), s.pose)
            shape = ir.CollisionShape(s.name, s.kind, s.size, "object", owner, None,
                                      (M[0][3], M[1][3], M[2][3]), _quaternion(M), s.origin)
        else:
            M = _mul(sf.world_pose(s.body if s.body != "world" else None), s.pose)
            shape = ir.CollisionShape(s.name, s.kind, s.size, "world", "world", None,
                                      (M[0][3], M[1][3], M[2][3]), _quaternion(M), s.origin)
        cat.shapes[s.name] = shape
        world.append(s.name)
        for b in up:
            members.setdefault(b, []).append(s.name)
    for b, names in members.items():
        _add_set(cat, b, names)
    _add_set(cat, "world", world)


def _resolve(ck: Context, cat: _Catalogue, names: tuple[syntax.Ident, ...]
             ) -> tuple[str, ...]:
    out: list[str] = []
    for n in names:
        if n.name in cat.shapes:
            found: tuple[str, ...] = (n.name,)
        elif n.name in cat.sets:
            found = cat.sets[n.name]
        else:
            hint = "" if cat.has_scene else " (shapes of the world come from the `scene` file)"
            choices = list(cat.shapes) + list(cat.sets)
            raise UnknownName(f"unknown collision shape or group `{n.name}`"
                              + did_you_mean(n.name, choices) + hint, n.span)
        out += [s for s in found if s not in out]
    return tuple(out)


def _adjacent(ck: Context, cat: _Catalogue, a: str, b: str) -> str | None:
    """Why the pair (both on one robot) never matters, or None."""
    ra, ja = cat.body[a]
    rb, jb = cat.body[b]
    if ra != rb:
        return None
    if ja == jb:
        return "same rigid body"
    model = ck.robot_models[ra]
    carrying = {cat.body[s][1] for s in cat.body if cat.body[s][0] == ra}

    def up(j: int) -> list[int]:
        path = [j]
        while j >= 0:
            j = model.joints[j].parent
            path.append(j)
        return path

    pa, pb = up(ja), up(jb)
    common = next(j for j in pa if j in pb)
    between = pa[1:pa.index(common)] + pb[1:pb.index(common)]
    if common not in (ja, jb):
        between.append(common)
    if not any(j in carrying for j in between):
        return "adjacent links"
    return None


def _moves(cat: _Catalogue, s: str) -> bool:
    """A joint moves the shape: it is on a robot link below at least one joint (a shape
    on a robot's base stays where the world's shapes are)."""
    return cat.shapes[s].owner == "robot" and cat.body[s][1] >= 0


def pairs_of(ck: Context, cat: _Catalogue, left: tuple[str, ...], right: tuple[str, ...] | None
             ) -> tuple[tuple[tuple[str, str], ...], tuple[tuple[str, str, str], ...]]:
    """(pairs kept, pairs left out with the reason). `right` None: self pairs of `left`."""
    kept: list[tuple[str, str]] = []
    excluded: list[tuple[str, str, str]] = []
    seen: set[frozenset[str]] = set()
    if right is None:
        cands = [(a, b) for i, a in enumerate(left) for b in left[i + 1:]
                 if cat.shapes[a].owner == "robot" and cat.shapes[b].owner == "robot"
                 and cat.body[a][0] == cat.body[b][0]]
    else:
        cands = [(a, b) for a in left for b in right]
    for a, b in cands:
        key = frozenset((a, b))
        if a == b or key in seen:
            continue
        seen.add(key)
        sa, sb = cat.shapes[a], cat.shapes[b]
        reason = None
        if not _moves(cat, a) and not _moves(cat, b):
            reason = "neither moves with the joints"
        elif sa.kind == "plane" and sb.kind == "plane":
            reason = "two planes"
        elif sa.owner == "robot" and sb.owner == "robot":
            reason = _adjacent(ck, cat, a, b)
        if reason is None:
            kept.append((a, b))
        else:
            excluded.append((a, b, reason))
    return tuple(kept), tuple(excluded)


def _length(ck: Context, opt: syntax.Option | None, default: float, what: str) -> float:
    if opt is None:
        return default
    return ck.positive(ck.number(opt.value, LENGTH, what), opt.value.span, what,  # type: ignore
                       allow_zero=True)


def avoid(ck: Context, item: syntax.Avoid, k: int) -> ir.Avoidance | None:
    """The `k`-th `avoid` statement (1-based) -> its pairs and options."""
    opts = ck.options(item.options, ("margin", "allowance", "activation", "gain", "if"),
                      "`avoid`")
    cat = catalogue(ck)
    is_self = not item.right and [n.name for n in item.left] == ["self"]
    if not item.right and not is_self:
        raise BadValue("write `avoid A, B with C, D` or `avoid self`", item.span)
    if is_self:
        left = tuple(n for n, s in cat.shapes.items() if s.owner == "robot")
        pairs, excluded = pairs_of(ck, cat, left, None)
    else:
        left, right = _resolve(ck, cat, item.left), _resolve(ck, cat, item.right)
        pairs, excluded = pairs_of(ck, cat, left, right)
    margin = _length(ck, opts.get("margin"), MARGIN, "a margin")
    allowance = _length(ck, opts.get("allowance"), 0.0, "an allowance")
    held = margin + allowance
    activation = _length(ck, opts.get("activation"), max(ACTIVATION, 2 * held),
                         "an activation distance")
    if activation <= held:
        span = (opts.get("activation") or opts.get("allowance") or opts.get("margin")
                or item).span
        what = (f"the margin plus the allowance ({margin:g} + {allowance:g} m)" if allowance
                else f"the margin ({margin:g} m)")
        raise BadValue(f"the activation distance ({activation:g} m) must exceed {what}", span)
    gain = GAIN
    if "gain" in opts:
        gain = ck.positive(ck.number(opts["gain"].value, RATE, "a gain"),  # type: ignore
                           opts["gain"].value.span, "a gain")
    enabled, guard = True, None
    if "if" in opts:
        ident = opts["if"].value
        assert isinstance(ident, syntax.Ident)
        fdecl = ck.lookup(ident, ("flag",), "flag")
        guard = ident.name
        enabled = bool(fdecl.value) if fdecl is not None else True
    phase_names = [i.name.name for i in ck.spec.items if isinstance(i, syntax.Phase)]
    for p in item.excepted:
        if p.name not in phase_names:
            raise UnknownName(f"unknown phase `{p.name}`" + did_you_mean(p.name, phase_names),
                              p.span)
    return ir.Avoidance(f"avoid_{k}", pairs, excluded, margin, activation, gain,
                        tuple(p.name for p in item.excepted), enabled, guard, item.span,
                        allowance)


def clearance(ck: Context, item: syntax.Clearance) -> None:
    """A `clearance` declaration: its pairs, and the output it names."""
    cat = catalogue(ck)
    left, right = _resolve(ck, cat, item.left), _resolve(ck, cat, item.right)
    pairs, _excluded = pairs_of(ck, cat, left, right)
    if not pairs:
        raise BadValue(f"clearance `{item.name.name}` has no pair of shapes that move "
                       "relative to each other", item.span)
    value = ir.Clearance(item.name.name, pairs, item.span)
    ck.decls[item.name.name].value = value
    ck.outputs[item.name.name] = ir.Output(item.name.name, "clearance", item.name.name, 0,
                                           "length", item.span)


def program_fields(ck: Context) -> dict:
    """The TaskProgram fields of this family: shapes used, avoidances, clearances."""
    avoids = []
    k = 0
    for item in ck.spec.items:
        if isinstance(item, syntax.Avoid):
            k += 1
            a = ck.guarded(lambda c, it, kk=k: avoid(c, it, kk), item)
            if a is not None:
                avoids.append(a)
    clear = [d.value for d in ck.decls.values() if d.kind == "clearance" and d.value]
    used: list[str] = []
    for group in [a.pairs for a in avoids] + [c.pairs for c in clear]:
        for a, b in group:
            used += [s for s in (a, b) if s not in used]
    if not used:
        return {"avoidances": tuple(avoids), "clearances": tuple(clear)}
    cat = catalogue(ck)
    return {"shapes": tuple(cat.shapes[s] for s in used), "avoidances": tuple(avoids),
            "clearances": tuple(clear)}
