"""Motion profiles of equality targets (issue 14, item 6): trapezoids and waypoint paths.

Both move the outputs of a constraint together along one progress variable ``u(tau)``
that a trapezoidal profile drives (acceleration ``a`` up to the speed ``v``, cruise,
deceleration ``a`` to rest; a triangle when the distance is too short to reach ``v``),
with ``u`` measured in the outputs' own unit:

- ``trapezoid a to b``: a straight line in output space, ``y_d = a + (b - a) u / D`` with
  ``D = max_i |b_i - a_i|``: the output that moves farthest has speed ``v`` and
  acceleration ``a``, the others move in proportion, and all arrive together;
- ``waypoints P0, ..., Pn``: a C1 cubic Hermite curve through the points, knots at their
  cumulative chord lengths (the largest coordinate difference between neighbours, as
  above), tangents the chordal central differences (one-sided at the ends; the motion
  starts and stops at rest because ``u`` does), so that it passes the corners without
  stopping; ``u`` runs over the total chord length. The curve's speed in a coordinate
  is ``|dP/du| du/dt``: on a straight run ``|dP/du| = 1`` for the leading coordinate,
  and near a corner the cubic may exceed it (docs/language.md gives the measured excess).

``ydot_d`` is the exact time derivative of ``y_d`` (feed-forward), continuous for both.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

__all__ = ["trapezoid_progress", "trapezoid", "waypoints"]

_TINY = 1e-12


def trapezoid_progress(tau: ca.SX, D: ca.SX, v: float, a: float) -> tuple[ca.SX, ca.SX]:
    """(u, du/dt) at time tau of a trapezoid over the distance D >= 0 (speed v,
    acceleration a): u goes from 0 to D, at rest at both ends."""
    ta = ca.fmin(v / a, ca.sqrt(ca.fmax(D, 0) / a))  # the time spent accelerating
    vp = ca.fmax(a * ta, _TINY)  # the peak speed
    T = D / vp + ta  # the duration (0 when D = 0)
    t = ca.fmax(tau, 0)
    up = 0.5 * a * t * t
    cruise = 0.5 * a * ta * ta + vp * (t - ta)
    down = D - 0.5 * a * (T - t) ** 2
    u = ca.if_else(t <= ta, up, ca.if_else(t <= T - ta, cruise, ca.if_else(t < T, down, D)))
    du = ca.if_else(t <= ta, a * t, ca.if_else(t <= T - ta, vp,
                                               ca.if_else(t < T, a * (T - t), 0)))
    return ca.fmin(u, D), du


def trapezoid(tau: ca.SX, start: Sequence[ca.SX], end: Sequence[ca.SX], v: float, a: float,
              ) -> tuple[list[ca.SX], list[ca.SX]]:
    """Desired values and rates of every output of a trapezoid from start to end."""
    deltas = [e - s for s, e in zip(start, end, strict=True)]
    D = ca.SX(0)
    for d in deltas:
        D = ca.fmax(D, ca.fabs(d))
    u, du = trapezoid_progress(tau, D, v, a)
    scale = 1.0 / ca.fmax(D, _TINY)
    return ([s + d * u * scale for s, d in zip(start, deltas, strict=True)],
            [d * du * scale for d in deltas])


def waypoints(tau: ca.SX, points: np.ndarray, v: float, a: float,
              ) -> tuple[list[ca.SX], list[ca.SX]]:
    """Desired values and rates of a C1 path through ``points`` (n + 1, k), constant."""
    P = np.asarray(points, dtype=float)
    chords = np.max(np.abs(np.diff(P, axis=0)), axis=1)  # (n,)
    knots = np.concatenate([[0.0], np.cumsum(chords)])  # (n + 1,)
    n = len(chords)
    tangents = np.zeros_like(P)
    for i in range(n + 1):  # chordal central differences; one-sided at the ends
        lo, hi = max(i - 1, 0), min(i + 1, n)
        span = knots[hi] - knots[lo]
        if span > 0:
            tangents[i] = (P[hi] - P[lo]) / span
    u, du = trapezoid_progress(tau, ca.SX(knots[-1]), v, a)
    values = [ca.SX(P[-1, j]) for j in range(P.shape[1])]
    rates = [ca.SX(0) for _ in range(P.shape[1])]
    for i in reversed(range(n)):  # segment i covers [knots[i], knots[i + 1]]
        h = chords[i]
        if h <= 0:
            continue
        s = ca.fmin(ca.fmax((u - knots[i]) / h, 0), 1)
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        d00, d10 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1
        d01, d11 = -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        inside = u < knots[i + 1] if i < n - 1 else u <= knots[i + 1]
        for j in range(P.shape[1]):
            y = (h00 * P[i, j] + h10 * h * tangents[i, j] + h01 * P[i + 1, j]
                 + h11 * h * tangents[i + 1, j])
            dy_ds = (d00 * P[i, j] + d10 * h * tangents[i, j] + d01 * P[i + 1, j]
                     + d11 * h * tangents[i + 1, j])
            values[j] = ca.if_else(inside, y, values[j])
            rates[j] = ca.if_else(inside, dy_ds / h * du, rates[j])
    return values, rates
