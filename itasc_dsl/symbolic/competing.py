"""The competing features of a pair's distance (docs/collision.md, "Competing features").

Every distance of symbolic/distance.py is a minimum over candidates: two segments' is
the smallest of their end points' distances to the other segment and of an inner
(stationary) pair; a segment's to a box, of its end points' and of three edge pairs';
two boxes', of 16 vertex and 9 edge candidates; a capsule's or a box's height over a
plane, of its end points' or vertices'; a cylinder's slab gap, of the other shape's end
points' (vertices', caps') gaps. Where two candidates are nearly equal the minimum has a
concave kink, and the nearest candidate can change from one step to the next: a row
that holds only the distance (the nearest candidate now) leaves the others free to
close for a step. ``features(a, b)`` gives the other candidates, so that the avoidance
of a pair holds each of them with a row of its own.

Each feature is a signed distance between the two shapes along one candidate (a point
of one shape and a point of the other, or a point and a cap's plane): never below the
distance itself, equal to it where that candidate is the nearest. A feature has the
value ``ABSENT`` (no row) where

- it is the distance's own candidate (the witness pair of the distance: the rows would
  be the same);
- the shapes' cores overlap (the distance is then a separating-axis depth, not one of
  the candidates);
- for a cylinder, its branch is not the distance's: the distance is the larger of the
  enclosing capsule's distance (its features: the capsule candidates) and the slab gap
  (its features: the slab candidates); while one is the larger, holding all of its
  candidates holds the distance, whatever the other does.

So wherever the distance is at least the margin, every feature is too, and a step that
keeps every present feature's row keeps every candidate the minimum can move to: the
distance's first-order change over the step is then bounded by the rows, not only its
current nearest candidate's. Not covered (the distance has a kink there that no feature
holds): a segment parallel to a box edge at the box's vertex, two box edges parallel to
each other (the 9 edge candidates keep their extreme-edge choice), a cylinder's rim
flat against a plane, and any overlapping (penetrating) state.

``feature_count(kind_a, kind_b)`` is the number of features of a pair of kinds (fixed,
absent ones included), in the order the generated C's distance functions emit them:
``features`` orders the two shapes as those functions do (symbolic/collision_code.py).
"""

from __future__ import annotations

import itertools

import casadi as ca

# the distance's own pieces: a feature is one of the candidates its minimum is taken over
from .distance import (
    Placed,
    _box_box_depth,
    _core,
    _distance,
    _norm,
    _pick,
    _point_segment,
    _segment_box_depth,
    best_candidate,
    box_box_candidates,
    segment_box_candidates,
    segment_parameters,
    slab_gap,
)

__all__ = ["ABSENT", "RANK", "feature_count", "feature_terms", "features", "ordered"]

#: the value of a feature that is not a row (m): finite, so that derivatives stay finite,
#: and beyond any activation distance
ABSENT = 1e9
#: kinds in the order the distance functions take them (symbolic/collision_code.py)
RANK = {"sphere": 0, "capsule": 1, "cylinder": 2, "box": 3, "plane": 4}


def ordered(a: Placed, b: Placed) -> tuple[Placed, Placed]:
    """The two shapes in the distance functions' order of kinds."""
    return (b, a) if RANK[a.kind] > RANK[b.kind] else (a, b)


def feature_count(kind_a: str, kind_b: str) -> int:
    """How many features ``features`` gives for shapes of these kinds."""
    ka, kb = sorted((kind_a, kind_b), key=RANK.__getitem__)
    if ka == "sphere" or (ka, kb) == ("cylinder", "plane"):
        return 0
    if kb == "plane":
        return 2 if ka == "capsule" else 8
    if kb == "box":
        return 25 if ka == "box" else 5 + (8 if ka == "cylinder" else 0)
    return 4 + 2 * (ka == "cylinder") + 2 * (kb == "cylinder")


def features(a: Placed, b: Placed) -> list[ca.SX]:
    """The features of the pair's distance (module docstring), ``feature_count`` of them,
    each a scalar SX (ABSENT where it is not a row)."""
    return [v for v, _w in feature_terms(a, b)]


def feature_terms(a: Placed, b: Placed) -> list[tuple[ca.SX, tuple | None]]:
    """``features`` with, for each, its witness points ``(c_a, c_b)`` (world, on the
    cores of the shapes in ``ordered`` order) where the feature is the distance between
    two points that the envelope theorem lets move with their bodies (the box
    candidates: the generated C takes their gradients from these, as for the distance
    itself), else None."""
    a, b = ordered(a, b)
    if a.kind == "sphere" or (a.kind, b.kind) == ("cylinder", "plane"):
        return []
    if b.kind == "plane":
        return [(v, None) for v in _plane_features(a, b)]
    if a.kind == "box":
        cands = box_box_candidates(a, b)
        apart = _box_box_depth(a, b) <= 0
        return _others(cands, apart, 0.0)
    cyl = [(c, o) for c, o in ((a, b), (b, a)) if c.kind == "cylinder"]
    raw = _distance(a, b)[0]  # the enclosing capsules' (or the segment-box) distance
    slabs = [slab_gap(c, o) for c, o in cyl]
    top = raw if not slabs else ca.fmax(raw, _max(slabs))
    own = [(_pick(raw >= top, f, ABSENT), w) for f, w in _core_features(a, b)]
    for i, (c, o) in enumerate(cyl):
        # this slab is the distance's branch: above the capsule distance, the first of
        # the largest slabs
        active = ca.logic_and(slabs[i] > raw, slabs[i] >= top)
        if i == 1:
            active = ca.logic_and(active, slabs[1] > slabs[0])
        own += [(_pick(active, f, ABSENT), None) for f in _slab_features(c, o)]
    return own


def _max(values):
    out = values[0]
    for v in values[1:]:
        out = ca.fmax(out, v)
    return out


def _others(cands, apart, radius, frame: Placed | None = None):
    """Every candidate (d, p, p') of a minimum but its chosen one, less ``radius``, where
    ``apart`` (the cores do not overlap), with its witness points (world; ``frame``: the
    box whose frame the candidates' points are in, None for world)."""
    k = best_candidate(cands)[3]
    out = []
    for i, (d, pa, pb) in enumerate(cands):
        if frame is not None:
            pa, pb = (frame.p + ca.mtimes(frame.R, x) for x in (pa, pb))
        out.append((_pick(ca.logic_and(apart, k != i), d - radius, ABSENT), (pa, pb)))
    return out


def _core_features(a: Placed, b: Placed):
    """The capsule candidates: capsule (or a cylinder's enclosing capsule) with capsule,
    end points against the other segment; or with a box, the segment-box candidates."""
    a0, a1, ra = _core(a)
    if b.kind == "box":
        return _others(segment_box_candidates(a0, a1, b), _segment_box_depth(a0, a1, b) <= 0,
                       ra, b)
    b0, b1, rb = _core(b)
    s, t, _d1, _d2 = segment_parameters(a0, a1, b0, b1)
    out = []
    for x, seg, own in ((a0, (b0, b1), s == 0), (a1, (b0, b1), s == 1),
                        (b0, (a0, a1), t == 0), (b1, (a0, a1), t == 1)):
        d = _norm(_point_segment(x, *seg) - x) - ra - rb
        # apart: where the cores overlap the distance's witness is not a candidate
        out.append((_pick(ca.logic_or(own, d + ra + rb <= 1e-9), ABSENT, d), None))
    return out


def _slab_side(cyl: Placed, other: Placed):
    """(u, sign): the cylinder's axis, and +1 / -1 for the side of its slab the other
    shape's centre is on (as ``slab_gap``'s absolute value takes it)."""
    u = cyl.R[:, 2]
    along = ca.dot(u, other.p - cyl.p)
    return u, _pick(along >= 0, 1.0, -1.0), along


def _slab_features(cyl: Placed, other: Placed) -> list[ca.SX]:
    """The slab candidates of ``slab_gap(cyl, other)``: the gap of each end point
    (capsule), cap (cylinder) or vertex (box) of ``other`` beyond the plane of the cap on
    its side, the one ``slab_gap`` takes left absent. Their minimum is ``slab_gap``."""
    u, sg, along = _slab_side(cyl, other)
    h = cyl.size[1]
    if other.kind in ("capsule", "cylinder"):
        c = ca.dot(u, other.R[:, 2])
        side = other.size[0] if other.kind == "capsule" else other.size[0] * ca.sqrt(
            ca.fmax(1 - c * c, 0) + 1e-12)
        reach = other.size[1] * sg * c  # the + end's offset along the outward normal
        # slab_gap takes the - end where sg c >= 0 (the + end otherwise)
        lower_minus = sg * c >= 0
        return [_pick(lower_minus, sg * along + reach - h - side, ABSENT),
                _pick(lower_minus, ABSENT, sg * along - reach - h - side)]
    # a box: its vertices; slab_gap's is the one whose every sign is against sg (u.R_i),
    # taken as -1 where u.R_i = 0
    hb = other.size
    t = [sg * ca.dot(u, other.R[:, i]) for i in range(3)]
    out = []
    for sig in itertools.product((-1, 1), repeat=3):
        own = None
        for i in range(3):
            mine = (t[i] >= 0) if sig[i] < 0 else (t[i] < 0)
            own = mine if own is None else ca.logic_and(own, mine)
        gap = sg * along + sum(sig[i] * hb[i] * t[i] for i in range(3)) - h
        out.append(_pick(own, ABSENT, gap))
    return out


def _plane_features(s: Placed, plane: Placed) -> list[ca.SX]:
    """Heights over the plane of a capsule's two end points (less its radius) or a box's
    8 vertices, the one ``_plane`` takes left absent."""
    n = plane.R[:, 2]

    def height(x):
        return ca.dot(n, x - plane.p)

    if s.kind == "capsule":
        a, b, r = _core(s)
        takes_a = height(a) <= height(b)
        return [_pick(takes_a, ABSENT, height(a) - r), _pick(takes_a, height(b) - r, ABSENT)]
    out = []
    t = [ca.dot(n, s.R[:, i]) for i in range(3)]
    for sig in itertools.product((-1, 1), repeat=3):
        # _plane's vertex: -sign(n.R_i) h_i along each axis; ca.sign(0) = 0 there (a
        # face's middle, no vertex of its own)
        own = None
        for i in range(3):
            mine = t[i] > 0 if sig[i] < 0 else t[i] < 0
            own = mine if own is None else ca.logic_and(own, mine)
        x = s.p + sum(sig[i] * s.size[i] * s.R[:, i] for i in range(3))
        out.append(_pick(own, ABSENT, height(x)))
    return out

