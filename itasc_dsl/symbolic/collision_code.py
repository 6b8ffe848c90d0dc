"""The CasADi functions the generated C calls for collision avoidance (docs/collision.md,
"In the generated C").

The per-step QP data function holds no distance at all. Instead the C

1. evaluates ``<name>_shapes(q, p) -> (T (12, ns), J (6, n ns))``: every shape's world
   pose and twist Jacobian (forward kinematics only);
2. for each pair, computes a lower bound of its distance from bounding spheres (a few
   flops) and skips the pair when the bound is beyond its activation distance;
3. for the pairs left, calls the distance function of the pair's kinds,
   ``<name>_dist_<ka>_<kb>(Ta (12), Tb (12), sa (3), sb (3)) -> (d, g (12))``: the signed
   distance and its gradient with respect to the twists of both shapes' frames, and
   assembles the row ``A = g_a' J_a + g_b' J_b`` itself.

One distance function serves every pair of the same kinds (the sizes are inputs), so the
code to compile grows with the number of kind pairs, not of shape pairs, and the
Jacobian costs 12 n multiply-adds instead of a sweep through the kinematics per pair.

``g`` is CasADi's derivative of the same expression as symbolic/distance.py's ``d``
with respect to a perturbation ``p' = p + dv``, ``R' = R + [dw]x R`` of each frame (the
first-order part of a twist ``[dv; dw]`` applied at the frame's origin, world axes), so
``g' [v; w] = dd/dt`` for frames moving with twists ``[v; w]``: by the chain rule, the
same Jacobian as differentiating ``d(q)`` through the kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .competing import RANK, feature_terms
from .distance import Placed, box_parts, distance, slab_gap
from .problem import CollisionProblem

#: kinds in the order a distance function takes them (a pair is stored in this order)
_RANK = RANK
#: entries of a shape's size that the kind uses
_NSIZE = {"sphere": 1, "capsule": 2, "cylinder": 2, "box": 3, "plane": 0}


@dataclass(frozen=True)
class CollisionSynthesis:
    """The functions and tables of the C's collision part.

    ``pairs[k]`` = (a, b, f): shape indices in the order ``functions[f]`` takes them.
    ``bound[s]``: radius about shape s's frame origin of a sphere that holds the shape as
    its distance functions see it (for a cylinder, its enclosing capsule)."""

    problem: CollisionProblem
    shapes: ca.Function
    functions: tuple[ca.Function, ...]
    pairs: tuple[tuple[int, int, int], ...]
    bound: tuple[float, ...]


def function_kinds(kind_a: str, kind_b: str) -> tuple[str, str]:
    """The kinds of the distance function that computes a pair of these kinds, in its
    argument order."""
    ka, kb = sorted((kind_a, kind_b), key=_RANK.__getitem__)
    return ka, kb


def _skew(w: ca.SX) -> ca.SX:
    return ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]),
                      ca.horzcat(-w[1], w[0], 0))


def distance_function(prefix: str, kind_a: str, kind_b: str, features: bool = True
                      ) -> ca.Function:
    """``(Ta (12), Tb (12), sa (3), sb (3)) -> (d, g (12), fd (F), fg (12 F))`` for two
    shapes of these kinds (T: R column-major then p; s: the size, padded with zeros): the
    signed distance, ``g = [dd/d(v_a, w_a); dd/d(v_b, w_b)]`` (see the module
    docstring), and the pair's F competing features (symbolic/competing.py, ABSENT where
    not a row) with their gradients, column by column; F = 0 without ``features`` (kinds
    that only clearance outputs use: they read d and g only)."""
    T = [ca.SX.sym("Ta", 12), ca.SX.sym("Tb", 12)]
    S = [ca.SX.sym("sa", 3), ca.SX.sym("sb", 3)]
    dt = ca.SX.sym("dt", 12)
    placed = []
    for i, kind in enumerate((kind_a, kind_b)):
        R = ca.reshape(T[i][:9], 3, 3)
        dv, dw = dt[6 * i: 6 * i + 3], dt[6 * i + 3: 6 * i + 6]
        placed.append(Placed(kind, tuple(S[i][k] for k in range(_NSIZE[kind])),
                             R + ca.mtimes(_skew(dw), R), T[i][9:12] + dv))
    fv, fg = (_feature_gradients(T, placed, dt) if features else
              (ca.SX(0, 1), ca.SX(12, 0)))
    if kind_b == "box" and kind_a in ("capsule", "cylinder", "box"):
        d0, g0 = _box_pair(T, placed, dt)
        if kind_a == "cylinder":  # raised to the cylinder's slab gap (distance.py)
            slab = slab_gap(placed[0], placed[1])
            g_slab = ca.jacobian(slab, dt).T
            slab, g_slab = ca.substitute([slab, g_slab], [dt], [ca.DM.zeros(12)])
            d0, g0 = ca.fmax(d0, slab), ca.if_else(slab > d0, g_slab, g0)
    else:
        d = distance(placed[0], placed[1])[0]
        g = ca.jacobian(d, dt).T
        d0, g0 = ca.substitute([d, g], [dt], [ca.DM.zeros(12)])
    return ca.Function(f"{prefix}dist_{kind_a}_{kind_b}", T + S,
                       ca.cse([d0, g0, fv, ca.vec(fg)]),
                       ["Ta", "Tb", "sa", "sb"], ["d", "g", "fd", "fg"])


def _feature_gradients(T: list[ca.SX], placed: list[Placed], dt: ca.SX
                       ) -> tuple[ca.SX, ca.SX]:
    """The pair's competing features (F, 1) and their gradients in the twists (12, F),
    at dt = 0: from the witness points where a feature has them (the box candidates,
    as ``_box_pair`` does for the distance: half the code), else by differentiating."""
    terms = feature_terms(placed[0], placed[1])
    if not terms:
        return ca.SX(0, 1), ca.SX(12, 0)
    fv = ca.vertcat(*[v for v, _w in terms])
    cols = []
    pa, pb = T[0][9:12], T[1][9:12]
    for v, w in terms:
        if w is None:
            cols.append(ca.jacobian(v, dt).T)
            continue
        n = w[1] - w[0]
        n = n / ca.sqrt(ca.dot(n, n) + 1e-24)
        cols.append(ca.vertcat(-n, -ca.cross(w[0] - pa, n), n, ca.cross(w[1] - pb, n)))
    return tuple(ca.substitute([fv, ca.horzcat(*cols)], [dt], [ca.DM.zeros(12)]))


def _box_pair(T: list[ca.SX], placed: list[Placed], dt: ca.SX) -> tuple[ca.SX, ca.SX]:
    """d and g of a capsule or box against a box, ``placed`` with the twist perturbation
    ``dt`` applied. Where the cores are apart, g comes from the witness points (envelope
    theorem: the closest points move with their bodies, d along the unit normal n):
    g_a = -[n; (c_a - p_a) x n], g_b = [n; (c_b - p_b) x n]; where they overlap, from
    differentiating the separating-axis depth. Differentiating the whole candidate
    tree instead costs twice the code (box-box: 14547 instead of ~7000 operations)."""
    d_apart, ca_, cb_, depth, r = box_parts(placed[0], placed[1])
    g_in = ca.jacobian(-depth, dt).T
    d_apart, ca_, cb_, depth0, g_in = ca.substitute([d_apart, ca_, cb_, depth, g_in], [dt],
                                                    [ca.DM.zeros(12)])
    n = cb_ - ca_
    n = n / ca.sqrt(ca.dot(n, n) + 1e-24)
    pa, pb = T[0][9:12], T[1][9:12]
    g_out = ca.vertcat(-n, -ca.cross(ca_ - pa, n), n, ca.cross(cb_ - pb, n))
    inside = depth0 > 0
    return ca.if_else(inside, -depth0, d_apart) - r, ca.if_else(inside, g_in, g_out)


def _bound(kind: str, size: tuple[float, ...]) -> float:
    """Radius about the frame's origin of a sphere that holds the shape; a cylinder's is
    its enclosing capsule's, which holds whatever its distance functions see."""
    if kind == "sphere":
        return size[0]
    if kind in ("capsule", "cylinder"):
        return size[0] + size[1]
    if kind == "box":
        return (size[0] ** 2 + size[1] ** 2 + size[2] ** 2) ** 0.5
    return 0.0  # a plane: the C tests the other shape's sphere against it


def synthesize_collision(name: str, cp: CollisionProblem, q: ca.SX, p: ca.SX
                         ) -> CollisionSynthesis:
    """The shapes function, one distance function per kind pair used, and the tables."""
    shapes = ca.Function(f"{name}_shapes", [q, p],
                         ca.cse([ca.densify(cp.poses), ca.densify(cp.jacobians)]),
                         ["q", "p"], ["T", "J"])
    keys: list[tuple[str, str]] = []
    pairs = []
    for pr in cp.pairs:
        ka, kb = cp.kinds[pr.a], cp.kinds[pr.b]
        key = function_kinds(ka, kb)
        if key not in keys:
            keys.append(key)
        a, b = (pr.a, pr.b) if _RANK[ka] <= _RANK[kb] else (pr.b, pr.a)
        pairs.append((a, b, keys.index(key)))
    # the features only where a pair of those kinds has avoidance rows
    rows = {keys[f] for (_a, _b, f), pr in zip(pairs, cp.pairs, strict=True) if pr.row >= 0}
    functions = tuple(distance_function(f"{name}_", ka, kb, (ka, kb) in rows)
                      for ka, kb in keys)
    bound = tuple(_bound(k, sz) for k, sz in zip(cp.kinds, cp.sizes, strict=True))
    return CollisionSynthesis(cp, shapes, functions, tuple(pairs), bound)
