"""Velocity-level rows (issue 14, item 4): ``rate`` and ``speed`` constraints.

A ``rate`` constraint bounds or sets the total rates of its outputs, ``ydot = A qdot + ff``
(``ff``: the objects' motion and ``elapsed`` at fixed q, the lowering's ``ydot_u``), with
no gain: ``lb - ff <= A qdot <= ub - ff`` directly. A ``speed`` constraint caps the norm
of the total rates of k = 1..3 outputs of one quantity, ``|A qdot + ff| <= v``, by a
polyhedron inside the ball: ``d_i' (A qdot + ff) <= v cos(theta)`` for unit directions d_i
whose covering angle is theta (every unit vector is within theta of some d_i). Then
``|A qdot + ff| <= v`` holds for every solution, and every rate of norm up to
``v cos(theta)`` is allowed:

- k = 1: d = +1, -1 (exact);
- k = 2: 16 directions, theta = 180/16 deg, cos = 0.981;
- k = 3: the 42 vertices of a once-subdivided icosahedron, theta = 20.9 deg, cos = 0.935.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable

import casadi as ca
import numpy as np

from ..front import ir
from .problem import Rows

__all__ = ["speed_directions", "rate_rows"]


def _infinite(e: ir.Expr) -> bool:
    v = ir.constant_value(e)
    return v is not None and not math.isfinite(v)


def rate_rows(c: ir.Constraint, A: ca.SX, weight: ca.SX,
              value: Callable[[ir.Expr], ca.SX], ff: ca.SX | None = None) -> Rows:
    """The rows of a velocity-level constraint: ``A`` (k, n) its outputs' Jacobian,
    ``value`` the lowering's evaluation of an IR expression, ``ff`` (k, 1) the outputs'
    rate at fixed q (moving objects, ``elapsed``; None: 0), so that the rate is
    ``A qdot + ff``. No gain: the rates themselves are bounded (``rate``), or their norm
    through the directions below (``speed``)."""
    if c.rate == "speed":
        assert c.upper is not None
        D, cos_cover = speed_directions(len(c.outputs))
        rows = ca.mtimes(ca.DM(D), A)
        ub = ca.repmat(cos_cover * value(c.upper[0]), D.shape[0], 1)
        if ff is not None:  # d_i' (A qdot + ff) <= v cos(theta)
            ub = ub - ca.mtimes(ca.DM(D), ff)
        lb = -ca.inf * ca.DM.ones(D.shape[0], 1)
        w = weight if weight.numel() == 1 else ca.repmat(weight[0], D.shape[0], 1)
        return Rows(c.name, c.level, "band", rows, lb, ub, w, c.damping)
    f = ff if ff is not None else ca.SX.zeros(len(c.outputs))
    if c.kind == "equality":
        assert c.target is not None
        lb = ub = ca.vertcat(*[value(v) - f[k] for k, v in enumerate(c.target.end)])
    else:  # an absent bound stays infinite
        assert c.lower is not None and c.upper is not None
        lb = ca.vertcat(*[-ca.inf if _infinite(v) else value(v) - f[k]
                          for k, v in enumerate(c.lower)])
        ub = ca.vertcat(*[ca.inf if _infinite(v) else value(v) - f[k]
                          for k, v in enumerate(c.upper)])
    return Rows(c.name, c.level, c.kind, A, lb, ub, weight, c.damping)


@functools.cache
def speed_directions(k: int) -> tuple[np.ndarray, float]:
    """(m, k) unit directions and the cosine of their covering angle, for k = 1, 2, 3."""
    if k == 1:
        return np.array([[1.0], [-1.0]]), 1.0
    if k == 2:
        n = 16
        a = 2 * math.pi * np.arange(n) / n
        return np.stack([np.cos(a), np.sin(a)], axis=1), math.cos(math.pi / n)
    if k != 3:
        raise ValueError(f"speed directions for 1 to 3 outputs, not {k}")
    return _icosphere()


def _icosphere() -> tuple[np.ndarray, float]:
    """The 42 vertices of the icosahedron subdivided once (projected on the sphere), and
    the exact cosine of their covering angle: the smallest, over the 80 faces, of the
    cosine between a face's circumcentre direction and its vertices."""
    phi = (1 + math.sqrt(5)) / 2
    base = []
    for s1, s2 in itertools.product((-1, 1), repeat=2):
        base += [(0, s1, s2 * phi), (s1, s2 * phi, 0), (s2 * phi, 0, s1)]
    V = np.array(base, float)
    V /= np.linalg.norm(V, axis=1)[:, None]
    d = np.linalg.norm(V[:, None] - V[None], axis=2)
    edge = d[d > 1e-9].min()
    near = np.abs(d - edge) < 1e-9
    faces = [f for f in itertools.combinations(range(12), 3)
             if near[f[0], f[1]] and near[f[1], f[2]] and near[f[0], f[2]]]
    points = [tuple(v) for v in V]
    index = {}

    def mid(a: int, b: int) -> int:
        key = (min(a, b), max(a, b))
        if key not in index:
            m = V[a] + V[b]
            points.append(tuple(m / np.linalg.norm(m)))
            index[key] = len(points) - 1
        return index[key]

    fine = []
    for a, b, c in faces:
        ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
        fine += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
    P = np.array(points)
    cosines = []
    for f in fine:
        a, b, c = P[list(f)]
        n = np.cross(b - a, c - a)
        n /= np.linalg.norm(n)
        if n @ a < 0:
            n = -n
        cosines.append(float(n @ a))
    return P, min(cosines)
