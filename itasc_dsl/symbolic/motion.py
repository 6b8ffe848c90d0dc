"""Acceleration and jerk limits (issue 14, item 5): hard bounds on the commanded qdot from
the previous step's.

With ``qdot_p`` the qdot the previous step commanded, ``a_p`` the acceleration it made
(``(qdot_p - qdot_pp) / h_p``, 0 when its h was 0) and ``h`` the time since it
(``<name>_step``'s h: 0 at the first step after ``init``), a joint's

- acceleration limit ``a`` keeps ``qdot`` in ``A = [qdot_p - a h, qdot_p + a h]``;
- jerk limit ``j`` keeps the acceleration's change in ``[-j h, j h]``:
  ``qdot`` in ``J = [qdot_p + h a_p - j h^2, qdot_p + h a_p + j h^2]``.

A joint with an acceleration limit also keeps its speed towards a position limit d away
below the speed from which it can still stop there braking at ``a`` (``sqrt(2 a d)`` for
small steps; ``_braking`` counts the steps). The limits give way in a fixed order when
they conflict with those position and velocity bounds
``P = [max(-v, K (q_min - q), -braking), min(v, K (q_max - q), braking)]`` (repaired as
in synthesis): the jerk box is first clamped into the acceleration box, then the result
into P. Clamping an interval into another keeps their intersection, or collapses onto
the end of the second nearest the first when they do not meet. So near a position limit
P wins and the limit is never crossed (K h < 1): within ``2 a / K^2`` of it, where
``K (q_max - q)`` is below the braking speed, following that bound may brake at up to
``2 a`` (the acceleration limit gives way there; a larger `limits` gain shrinks the
zone), and the jerk limit gives way whenever the acceleration or a position or velocity
bound binds. At the first step (h = 0, qdot_p = a_p = 0: the robot is taken to be at
rest) qdot is 0; a phase change changes nothing (the limits act on the sequence of
commands).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca

from ..front import ir

__all__ = ["motion_bounds", "has_motion_limits"]


def has_motion_limits(joints: Sequence[ir.Joint]) -> bool:
    return any(math.isfinite(j.acceleration) or math.isfinite(j.jerk) for j in joints)


def _clamp(lo: ca.SX, hi: ca.SX, into_lo: ca.SX, into_hi: ca.SX) -> tuple[ca.SX, ca.SX]:
    """The interval [lo, hi] clamped into [into_lo, into_hi] (both with lo <= hi)."""
    return (ca.fmin(ca.fmax(lo, into_lo), into_hi), ca.fmax(ca.fmin(hi, into_hi), into_lo))


def _braking(a: float, h: ca.SX, d: ca.SX) -> ca.SX:
    """The largest speed from which commands decreasing by ``a h`` a step stop within the
    distance ``d`` (>= 0): the root of ``v^2 + a h v = 2 a d``, ``sqrt(2 a d)`` as h -> 0
    (the steps cover ``v^2 / (2 a) + h v / 2``)."""
    d = ca.fmax(d, 0)
    return 0.5 * (ca.sqrt(a * a * h * h + 8 * a * d) - a * h)


def motion_bounds(lo: ca.SX, hi: ca.SX, joints: Sequence[ir.Joint],
                  velocities: Sequence[ir.Velocity], q: ca.SX, qdot_prev: ca.SX,
                  acc_prev: ca.SX, h: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(nv, 1) bounds of qdot: the position and velocity bounds ``[lo, hi]`` (already
    repaired, lo <= hi) tightened by the braking distance, with each joint's acceleration
    and jerk limits inside them. ``velocities`` are qdot's entries (the rate of the 1-dof
    coordinate ``joints[v.coordinate]``, or of no single coordinate: -1, unlimited)."""
    out_lo, out_hi = [], []
    for i, v in enumerate(velocities):
        plo, phi = lo[i], hi[i]
        if v.coordinate < 0:
            out_lo.append(plo)
            out_hi.append(phi)
            continue
        j = joints[v.coordinate]
        qj = q[v.coordinate]
        if math.isfinite(j.acceleration):
            # the speed from which the joint can still stop before its position limit
            # braking at its acceleration limit: without it the position bound
            # K (q_max - q) makes the joint brake harder than `a` near the limit
            a = j.acceleration
            if math.isfinite(j.upper):
                phi = ca.fmax(ca.fmin(phi, _braking(a, h, j.upper - qj)), plo)
            if math.isfinite(j.lower):
                plo = ca.fmin(ca.fmax(plo, -_braking(a, h, qj - j.lower)), phi)
        box: tuple[ca.SX, ca.SX] | None = None
        if math.isfinite(j.acceleration):
            box = (qdot_prev[i] - j.acceleration * h, qdot_prev[i] + j.acceleration * h)
        if math.isfinite(j.jerk):
            centre = qdot_prev[i] + h * acc_prev[i]
            jerk = (centre - j.jerk * h * h, centre + j.jerk * h * h)
            box = jerk if box is None else _clamp(*jerk, *box)
        if box is not None:
            plo, phi = _clamp(*box, plo, phi)
        out_lo.append(plo)
        out_hi.append(phi)
    return ca.vertcat(*out_lo), ca.vertcat(*out_hi)
