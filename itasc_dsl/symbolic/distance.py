"""Signed distances between collision shapes as CasADi expressions (docs/collision.md).

``distance(a, b)`` gives ``(d, p_a, p_b)``: the signed distance between two placed
shapes (> 0 apart, < 0 overlapping) and the witness points on each (world frame, (3, 1)),
``p_b - p_a = d n`` where they are apart. Every distance is the minimum of closed-form
candidates (point-segment, segment-segment, point-box, ...) in which the inner closest
points are either stationary or clamped, so the derivative CasADi takes of ``d`` is the
envelope-theorem gradient ``n' (dp_b/dq - dp_a/dq)`` with the witness points held on their
bodies: exact wherever the closest pair is unique.

Pairs (``METHODS`` says which are exact):

- sphere, capsule (a point or a segment swept by a radius) with sphere and capsule:
  exact, segment-segment with the parallel case taken by its limit (no division by the
  vanishing determinant);
- sphere and capsule with box: exact apart (a segment's closest approach to a box is at
  an end point or at one of the box's 12 edges); overlapping, minus the depth along the
  separating axes (box faces and their crosses with the segment), which is exact for a
  point and a lower bound of the depth for a segment;
- box with box: exact apart (16 vertex-box and 144 edge-edge candidates); overlapping,
  minus the smallest overlap over the 15 separating axes;
- sphere with cylinder: exact (radial and axial excess);
- cylinder with capsule, box or cylinder: the larger of the distance to the cylinder's
  enclosing capsule (same radius and half length) and the gap to its slab (between the
  planes of its caps; ``slab_gap``): a lower bound (the cylinder is that capsule
  intersected with that slab), exact where the closest point is on the cylinder's side
  or inside a cap's face, short near the rims;
- anything with a plane (the half space z <= 0 of its frame): exact, by the support
  function of the other shape.

Nothing divides by a quantity that can vanish without a guard, so values and derivatives
stay finite at touching, parallel and deeply penetrating configurations.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

__all__ = ["Placed", "place", "distance", "box_parts", "slab_gap", "METHODS", "method",
           "distance_function"]

#: a squared length below this (m^2) counts as zero in guards (1e-12 m)
_TINY2 = 1e-24
#: relative determinant below which two segments are treated as parallel
_PARALLEL = 1e-10


@dataclass(frozen=True)
class Placed:
    """A shape in the world: kind, size (as model.shapes.Shape), rotation R (3, 3) and
    position p (3, 1) of its own frame, CasADi SX of q and p."""

    kind: str
    size: tuple[float, ...]
    R: ca.SX
    p: ca.SX


def place(kind: str, size: tuple[float, ...], T: ca.SX) -> Placed:
    """The shape whose frame has pose T (4, 4) in the world."""
    return Placed(kind, tuple(size), T[:3, :3], T[:3, 3])


def _dot(a, b):
    return ca.dot(a, b)


def _norm(v):
    # sqrt(|v|^2 + 1e-24): 1e-12 m of bias at 0, a finite derivative everywhere
    return ca.sqrt(ca.dot(v, v) + _TINY2)


def _clamp(x, lo, hi):
    return ca.fmin(ca.fmax(x, lo), hi)


def _pick(cond, a, b):
    return ca.if_else(cond, a, b)


def _core(s: Placed) -> tuple[ca.SX, ca.SX, float]:
    """(a, b, radius): the segment (or point) that, swept by radius, is the shape."""
    if s.kind == "sphere":
        return s.p, s.p, s.size[0]
    # capsules, and cylinders approximated by their enclosing capsule
    axis = s.R[:, 2] * s.size[1]
    return s.p - axis, s.p + axis, s.size[0]


# ------------------------------------------------------------------ segment primitives


def _segment_segment(p1, q1, p2, q2):
    """Closest points c1 on [p1, q1] and c2 on [p2, q2] (Ericson's clamped solution; where
    the segments are parallel s = 0 and the clamps pick the overlap's end)."""
    s, t, d1, d2 = segment_parameters(p1, q1, p2, q2)
    return p1 + s * d1, p2 + t * d2


def segment_parameters(p1, q1, p2, q2):
    """(s, t, q1 - p1, q2 - p2): the closest points of ``_segment_segment`` are
    p1 + s (q1 - p1) and p2 + t (q2 - p2), s and t in [0, 1], exactly 0 or 1 where
    clamped (symbolic/competing.py reads which end the witness is at)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = _dot(d1, d1) + _TINY2
    e = _dot(d2, d2) + _TINY2
    f = _dot(d2, r)
    c = _dot(d1, r)
    b = _dot(d1, d2)
    den = a * e - b * b
    regular = den > _PARALLEL * a * e
    s = _pick(regular, _clamp((b * f - c * e) / _pick(regular, den, 1.0), 0, 1), 0.0)
    t = (b * s + f) / e
    s = _pick(t < 0, _clamp(-c / a, 0, 1), _pick(t > 1, _clamp((b - c) / a, 0, 1), s))
    t = _clamp(t, 0, 1)
    return s, t, d1, d2


def _point_segment(x, a, b):
    d = b - a
    t = _clamp(_dot(x - a, d) / (_dot(d, d) + _TINY2), 0, 1)
    return a + t * d


def _rounded(c1, c2, r1, r2):
    """Signed distance and witnesses of two cores' closest points swept by radii."""
    v = c2 - c1
    n = _norm(v)
    u = v / n
    return n - r1 - r2, c1 + r1 * u, c2 - r2 * u


# ----------------------------------------------------------------------- boxes


def _point_box_local(x, h):
    """Signed distance of a point x (box frame) to the box of half sizes h, and the
    closest point on the box's surface (box frame)."""
    cl = ca.vertcat(*[_clamp(x[i], -h[i], h[i]) for i in range(3)])
    out = _norm(x - cl)
    # inside: distance to the nearest face, witness projected on it
    depth = [h[i] - ca.fabs(x[i]) for i in range(3)]
    k01 = depth[0] <= depth[1]
    kmin = _pick(k01, _pick(depth[0] <= depth[2], 0, 2), _pick(depth[1] <= depth[2], 1, 2))
    dmin = ca.fmin(ca.fmin(depth[0], depth[1]), depth[2])
    face = ca.vertcat(*[_pick(kmin == i, ca.sign(x[i]) * h[i] + (x[i] == 0) * h[i], x[i])
                        for i in range(3)])
    inside = dmin > 0
    return _pick(inside, -dmin, out), _pick(inside, face, cl)


def _extreme_edge(R, c, h, i, n):
    """The edge of the box (frame R, centre c, half sizes h; world or any common frame)
    parallel to its axis i that is farthest along direction n: the other two axes' signs
    follow n (sign 0 where n is perpendicular to an axis: the middle line of a face, which
    is inside the box and as near as its edges there)."""
    off = c
    for k in range(3):
        if k != i:
            off = off + ca.sign(_dot(n, R[:, k])) * h[k] * R[:, k]
    return off - h[i] * R[:, i], off + h[i] * R[:, i]


def _edge_normal(u, v, gap):
    """The direction from one convex set to the other that is perpendicular to edge
    directions u and v: +-(u x v), signed along gap; for parallel edges the part of gap
    perpendicular to u."""
    c = ca.cross(u, v)
    par = _dot(c, c) < 1e-12 * (_dot(u, u) * _dot(v, v) + _TINY2)
    c = _pick(par, gap - _dot(gap, u) / (_dot(u, u) + _TINY2) * u, c)
    return ca.sign(_dot(c, gap)) * c


def _box_vertices(h):
    # vertcat, not DM: the half sizes may be symbols (the generated C's distance
    # functions take the sizes as inputs), and DM() of symbols is silently NaN
    return [ca.vertcat(sx * h[0], sy * h[1], sz * h[2])
            for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]


def _best(cands):
    """The candidate (d, pa, pb) of smallest d."""
    return best_candidate(cands)[:3]


def best_candidate(cands):
    """(d, pa, pb, k): the candidate (d, pa, pb) of smallest d and its index k (SX; the
    first of equal ones)."""
    d, pa, pb = cands[0]
    k = ca.SX(0)
    for i, (dk, pak, pbk) in enumerate(cands[1:], start=1):
        better = dk < d
        d, pa, pb = _pick(better, dk, d), _pick(better, pak, pa), _pick(better, pbk, pb)
        k = _pick(better, i, k)
    return d, pa, pb, k


def _sat_overlap(axes, centre_gap, radius_a, radius_b):
    """Smallest overlap over candidate separating axes (> 0 on every axis: the convex
    sets overlap; the smallest is the depth along the best axis). Axes of (nearly) zero
    length are skipped (they separate nothing)."""
    best = None
    for L, ra, rb in zip(axes, radius_a, radius_b, strict=True):
        n2 = _dot(L, L)
        ok = n2 > 1e-12
        nl = ca.sqrt(_pick(ok, n2, 1.0))
        ov = _pick(ok, (ra(L) + rb(L) - ca.fabs(_dot(L, centre_gap))) / nl, 1e9)
        best = ov if best is None else ca.fmin(best, ov)
    return best


def _segment_box_apart(a, b, box: Placed):
    """Segment [a, b] (world) against a box, ignoring any overlap: the distance between
    the segment and the box and the closest points on each (world). Where the segment
    enters the box this is 0 (an end point's depth where an end is inside): the
    separating-axis depth (``_segment_box_depth``) takes over there."""
    d, cs, cb = _best(segment_box_candidates(a, b, box))
    return d, box.p + ca.mtimes(box.R, cs), box.p + ca.mtimes(box.R, cb)


def segment_box_candidates(a, b, box: Placed):
    """The candidates (d, c_s, c_b) of ``_segment_box_apart`` (closest points in the box's
    frame): the two end points against the box, then the segment against the box's
    three edges farthest towards it (one per edge direction)."""
    h = box.size
    Rt = box.R.T
    la, lb = ca.mtimes(Rt, a - box.p), ca.mtimes(Rt, b - box.p)
    cands = []
    for x in (la, lb):
        d, w = _point_box_local(x, h)
        cands.append((d, x, w))
    # where the closest points are inside the segment and on an edge of the box, that
    # edge is the box's farthest towards the segment among those parallel to it
    I3 = ca.DM.eye(3)
    mid0 = 0.5 * (la + lb)
    for j in range(3):
        n = _edge_normal(lb - la, I3[:, j], mid0)
        e0, e1 = _extreme_edge(I3, ca.DM.zeros(3), h, j, n)
        c1, c2 = _segment_segment(la, lb, e0, e1)
        cands.append((_norm(c2 - c1), c1, c2))
    return cands


def _segment_box_depth(a, b, box: Placed):
    """How deep segment [a, b] (world) is in the box along the best separating axis (box
    faces, their crosses with the segment); <= 0 where it is outside."""
    h = box.size
    Rt = box.R.T
    la, lb = ca.mtimes(Rt, a - box.p), ca.mtimes(Rt, b - box.p)
    seg = lb - la
    mid = 0.5 * (la + lb)
    half = 0.5 * seg
    axes = [ca.DM([1.0 if i == k else 0.0 for i in range(3)]) for k in range(3)]
    axes += [ca.cross(ax, seg) for ax in axes[:3]]
    ra = [lambda L: ca.fabs(_dot(L, half)) for _ in axes]
    rb = [lambda L: sum(h[i] * ca.fabs(L[i]) for i in range(3)) for _ in axes]
    return _sat_overlap(axes, mid, ra, rb)


def _segment_box(a, b, r, box: Placed):
    """Swept segment [a, b] (world) of radius r against a box."""
    d, cs, cb = _segment_box_apart(a, b, box)
    depth = _segment_box_depth(a, b, box)
    core = _pick(depth > 0, -depth, d)
    # witnesses: the core pair moved out by the radius along the core normal
    v = cb - cs
    u = v / _norm(v)
    return core - r, cs + r * _pick(core > 0, u, -u), cb


def _box_box_apart(A: Placed, B: Placed):
    """Two boxes, ignoring any overlap: their distance and closest points (world)."""
    return _best(box_box_candidates(A, B))


def box_box_candidates(A: Placed, B: Placed):
    """The candidates (d, p_a, p_b) of ``_box_box_apart`` (world): A's 8 vertices against
    B, B's 8 against A, then the 9 pairs of extreme edges."""
    ha, hb = A.size, B.size
    RtA, RtB = A.R.T, B.R.T
    cands = []
    # vertices of A against B (B's frame), and of B against A (A's frame)
    for v in _box_vertices(ha):
        x = ca.mtimes(RtB, A.p + ca.mtimes(A.R, v) - B.p)
        d, w = _point_box_local(x, hb)
        cands.append((d, B.p + ca.mtimes(B.R, x), B.p + ca.mtimes(B.R, w)))
    for v in _box_vertices(hb):
        x = ca.mtimes(RtA, B.p + ca.mtimes(B.R, v) - A.p)
        d, w = _point_box_local(x, ha)
        cands.append((d, A.p + ca.mtimes(A.R, w), A.p + ca.mtimes(A.R, x)))
    # edge against edge: for each pair of edge directions, the edge of A farthest towards
    # B and the edge of B farthest towards A (_extreme_edge), 9 pairs instead of 144
    gap = B.p - A.p
    for i in range(3):
        for j in range(3):
            n = _edge_normal(A.R[:, i], B.R[:, j], gap)
            a0, a1 = _extreme_edge(A.R, A.p, ha, i, n)
            b0, b1 = _extreme_edge(B.R, B.p, hb, j, -n)
            c1, c2 = _segment_segment(a0, a1, b0, b1)
            cands.append((_norm(c2 - c1), c1, c2))
    return cands


def _box_box_depth(A: Placed, B: Placed):
    """Overlap of two boxes: the smallest over the 3 + 3 face normals and 9 edge crosses
    (> 0 overlapping, the depth along the best axis)."""
    ha, hb = A.size, B.size
    gap = B.p - A.p
    axes = [A.R[:, i] for i in range(3)] + [B.R[:, i] for i in range(3)]
    axes += [ca.cross(A.R[:, i], B.R[:, j]) for i in range(3) for j in range(3)]
    ra = [lambda L: sum(ha[i] * ca.fabs(_dot(L, A.R[:, i])) for i in range(3))] * 15
    rb = [lambda L: sum(hb[i] * ca.fabs(_dot(L, B.R[:, i])) for i in range(3))] * 15
    return _sat_overlap(axes, gap, ra, rb)


def _box_box(A: Placed, B: Placed):
    d, pa, pb = _box_box_apart(A, B)
    depth = _box_box_depth(A, B)
    return _pick(depth > 0, -depth, d), pa, pb


# ------------------------------------------------------------------------ cylinders


def _point_cylinder(x, cyl: Placed):
    """Signed distance of a world point to a cylinder, and the closest surface point."""
    r, h = cyl.size
    lx = ca.mtimes(cyl.R.T, x - cyl.p)
    rho = ca.sqrt(lx[0] ** 2 + lx[1] ** 2 + _TINY2)
    ux, uy = lx[0] / rho, lx[1] / rho
    dr, dz = rho - r, ca.fabs(lx[2]) - h
    out = ca.sqrt(ca.fmax(dr, 0) ** 2 + ca.fmax(dz, 0) ** 2 + _TINY2)
    inside = ca.logic_and(dr < 0, dz < 0)
    # closest point: clamp radially and axially; inside, onto the nearer of side and cap
    rc = ca.fmin(rho, r)
    zc = _clamp(lx[2], -h, h)
    side = dr >= dz
    rho_w = _pick(inside, _pick(side, r, rho), rc)
    z_w = _pick(inside, _pick(side, lx[2], ca.sign(lx[2]) * h + (lx[2] == 0) * h), zc)
    w = cyl.p + ca.mtimes(cyl.R, ca.vertcat(ux * rho_w, uy * rho_w, z_w))
    return _pick(inside, ca.fmax(dr, dz), out), w


# -------------------------------------------------------------------------- planes


def _plane(s: Placed, plane: Placed):
    """Signed distance of shape s from the half space z <= 0 of the plane's frame and the
    witnesses (s's support point, its projection on the plane)."""
    n = plane.R[:, 2]
    height = lambda x: _dot(n, x - plane.p)  # noqa: E731
    if s.kind == "sphere":
        deep = s.p - s.size[0] * n
    elif s.kind == "capsule":
        a, b, _r = _core(s)
        deep = _pick(height(a) <= height(b), a, b) - s.size[0] * n
    elif s.kind == "box":
        deep = s.p
        for i in range(3):
            ax = s.R[:, i]
            deep = deep - s.size[i] * ca.sign(_dot(n, ax)) * ax
    elif s.kind == "cylinder":
        r, h = s.size
        ax = s.R[:, 2]
        c = _dot(n, ax)
        # the rim's lowest point: along -(n - c ax) / |n - c ax|; at c = +-1 any rim
        # point is lowest, and the guard makes the radial term vanish smoothly
        radial = n - c * ax
        k2 = ca.fmax(1 - c * c, 0)
        scale = 1.0 / ca.sqrt(k2 + 1e-12)
        deep = s.p - h * ca.sign(c) * ax - r * scale * radial
    else:
        raise ValueError(f"no distance between a plane and a {s.kind}")
    d = height(deep)
    return d, deep, deep - d * n


# ---------------------------------------------------------------------------- entry

_EXACT = "exact"
_CYL = "cylinder as its enclosing capsule intersected with its slab (a lower bound)"

#: how each unordered pair of kinds is computed (docs/collision.md)
METHODS: dict[frozenset[str], str] = {
    frozenset({"sphere"}): _EXACT,
    frozenset({"sphere", "capsule"}): _EXACT,
    frozenset({"capsule"}): _EXACT,
    frozenset({"sphere", "box"}): _EXACT,
    frozenset({"capsule", "box"}): _EXACT + " apart; separating-axis depth overlapping",
    frozenset({"box"}): _EXACT + " apart; separating-axis depth overlapping",
    frozenset({"sphere", "cylinder"}): _EXACT,
    frozenset({"capsule", "cylinder"}): _CYL,
    frozenset({"box", "cylinder"}): _CYL,
    frozenset({"cylinder"}): _CYL,
    frozenset({"sphere", "plane"}): _EXACT,
    frozenset({"capsule", "plane"}): _EXACT,
    frozenset({"box", "plane"}): _EXACT,
    frozenset({"cylinder", "plane"}): _EXACT,
}


def method(kind_a: str, kind_b: str) -> str | None:
    """How the distance between the two kinds is computed; None: not supported."""
    return METHODS.get(frozenset({kind_a, kind_b}))


def slab_gap(cyl: Placed, other: Placed) -> ca.SX:
    """How far ``other`` is from the slab of cylinder ``cyl`` (the space between the
    planes of its caps) along the cylinder's axis: a lower bound of their distance
    (< 0 where ``other`` reaches into the slab). A cylinder is its enclosing capsule
    intersected with its slab, so the larger of the capsule's distance and this gap is
    a lower bound of the distance to the cylinder, exact where the closest point is on
    the cylinder's side or inside a cap's face."""
    u = cyl.R[:, 2]
    if other.kind == "sphere":
        reach = other.size[0]
    elif other.kind == "capsule":
        reach = other.size[1] * ca.fabs(_dot(u, other.R[:, 2])) + other.size[0]
    elif other.kind == "cylinder":
        c = _dot(u, other.R[:, 2])
        # the rim's reach along u; the guard keeps the derivative finite at c = +-1 (it
        # adds at most 1e-6 r: the bound stays on the safe side)
        reach = other.size[1] * ca.fabs(c) + other.size[0] * ca.sqrt(
            ca.fmax(1 - c * c, 0) + 1e-12)
    elif other.kind == "box":
        reach = sum(other.size[i] * ca.fabs(_dot(u, other.R[:, i])) for i in range(3))
    else:
        raise ValueError(f"no slab gap for a {other.kind}")
    return ca.fabs(_dot(u, other.p - cyl.p)) - cyl.size[1] - reach


def distance(a: Placed, b: Placed) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(d, p_a, p_b): signed distance and witness points (world, (3, 1) each)."""
    d, pa, pb = _distance(a, b)
    if {a.kind, b.kind} & {"sphere", "plane"}:
        return d, pa, pb
    # a cylinder against a capsule, a box or a cylinder: its enclosing capsule's distance,
    # raised to the slab gap where that is larger (the witnesses stay the capsule's)
    for cyl, other in ((a, b), (b, a)):
        if cyl.kind == "cylinder":
            d = ca.fmax(d, slab_gap(cyl, other))
    return d, pa, pb


def _distance(a: Placed, b: Placed) -> tuple[ca.SX, ca.SX, ca.SX]:
    if method(a.kind, b.kind) is None:
        raise ValueError(f"no distance between a {a.kind} and a {b.kind}")
    if b.kind == "plane":
        d, pa, pb = _plane(a, b)
        return d, pa, pb
    if a.kind == "plane":
        d, pb, pa = _plane(b, a)
        return d, pa, pb
    if a.kind == "box" and b.kind == "box":
        return _box_box(a, b)
    if b.kind == "box" or a.kind == "box":
        swap = a.kind == "box"
        s, box = (b, a) if swap else (a, b)
        if s.kind == "sphere":
            x = ca.mtimes(box.R.T, s.p - box.p)
            dc, w = _point_box_local(x, box.size)
            wb = box.p + ca.mtimes(box.R, w)
            v = s.p - wb
            u = v / _norm(v)
            ps = s.p - s.size[0] * _pick(dc > 0, u, -u)
            d = dc - s.size[0]
            pa, pb = (wb, ps) if swap else (ps, wb)
            return d, pa, pb
        sa, sb, r = _core(s)
        d, ps, pbx = _segment_box(sa, sb, r, box)
        return (d, pbx, ps) if swap else (d, ps, pbx)
    if "cylinder" in (a.kind, b.kind) and "sphere" in (a.kind, b.kind):
        swap = a.kind == "cylinder"
        s, cyl = (b, a) if swap else (a, b)
        dc, w = _point_cylinder(s.p, cyl)
        v = s.p - w
        u = v / _norm(v)
        ps = s.p - s.size[0] * _pick(dc > 0, u, -u)
        d = dc - s.size[0]
        return (d, w, ps) if swap else (d, ps, w)
    # point/segment cores swept by radii (cylinders as enclosing capsules)
    a0, a1, ra = _core(a)
    b0, b1, rb = _core(b)
    if a.kind == "sphere" and b.kind == "sphere":
        c1, c2 = a0, b0
    elif a.kind == "sphere":
        c1, c2 = a0, _point_segment(a0, b0, b1)
    elif b.kind == "sphere":
        c1, c2 = _point_segment(b0, a0, a1), b0
    else:
        c1, c2 = _segment_segment(a0, a1, b0, b1)
    return _rounded(c1, c2, ra, rb)


def box_parts(a: Placed, b: Placed) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX, ca.SX]:
    """The pieces of ``distance`` for a capsule (or a cylinder as its enclosing capsule)
    or a box ``a`` against a box ``b``: ``(d_apart, c_a, c_b, depth, r)`` with the
    distance ``d = (-depth if depth > 0 else d_apart) - r``; ``c_a``, ``c_b`` the closest
    points of the cores (the segment, or box a, and box b; world), ``depth`` the
    separating-axis overlap of the cores, ``r`` a's radius (0 for a box). Lets the
    generated C's distance functions take the gradient from the witness points where the
    cores are apart (symbolic/collision_code.py)."""
    if a.kind == "box":
        d, pa, pb = _box_box_apart(a, b)
        return d, pa, pb, _box_box_depth(a, b), ca.SX(0)
    a0, a1, r = _core(a)
    d, cs, cb = _segment_box_apart(a0, a1, b)
    return d, cs, cb, _segment_box_depth(a0, a1, b), ca.SX(r)


def distance_function(kind_a: str, size_a, kind_b: str, size_b) -> ca.Function:
    """(Ta (4, 4), Tb (4, 4)) -> (d, p_a, p_b) for two shapes; for tests and tools."""
    Ta, Tb = ca.SX.sym("Ta", 4, 4), ca.SX.sym("Tb", 4, 4)
    d, pa, pb = distance(place(kind_a, tuple(size_a), Ta), place(kind_b, tuple(size_b), Tb))
    return ca.Function("distance", [Ta, Tb], [d, pa, pb], ["Ta", "Tb"], ["d", "pa", "pb"])
