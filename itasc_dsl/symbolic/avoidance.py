"""Collision avoidance rows and clearance outputs (docs/collision.md).

For every pair (a, b) of an `avoid` statement, with ``d(q, p)`` their signed distance
(symbolic/distance.py) and ``A = dd/dq``, one hard one-sided row of the velocity-damper
form (Faverjon and Tournassoud):

    A qdot >= -K (d - d_s)    while d < d_i;   no bound (the row is absent) beyond

(with RECOVERY K instead of K inside the margin, d < d_s), followed by one row of the
same form for each competing feature of the distance (symbolic/competing.py: the other
candidates of its minimum, which the nearest pair can jump to within a step; absent
where a feature is the distance's own candidate or beyond ``d_i``).

``d_s`` the distance held, the margin plus the allowance (``Avoidance.held``; the
allowance, 0 unless stated, is clearance kept in reserve for what the rows cannot see: a
plant that executes a little less than the commanded qdot), ``d_i`` the activation
distance, ``K`` the gain (1/s): the distance
may shrink no faster than a first-order approach to ``d_s``, and the QP sees the row
only while the pair is nearer than ``d_i`` (the cascade leaves out rows whose bounds are
both absent, docs/abi.md). The rows are at level 0, solved before every priority level;
qdot = 0 meets them wherever ``d >= d_s``, so that level keeps them met and every level
below inherits them as inequalities: they are hard as long as the joint limits allow it.

Self pairs (both shapes on one robot) that cannot come within the activation distance
anywhere in the joint limits, or that are within the margin everywhere, are left out
here: that is decided on ``SAMPLES`` configurations drawn uniformly inside the limits
(deterministic seed), with a ``SAMPLE_SLACK`` safety distance for the first test.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from ..errors import SpecErrors, Unsupported
from ..front import ir
from .competing import features
from .distance import distance, method, place
from .kinematics import pose_from_position_quaternion
from .problem import CollisionPair, CollisionProblem, Rows

#: inside the margin (d < d_s) the row asks the distance back at RECOVERY times the gain:
#: what the rows cannot prevent (a servo that does not execute the command exactly,
#: docs/collision.md) settles (closing speed) / (RECOVERY gain) below the margin instead
#: of (closing speed) / gain. The concave kinks of the distance, where this used to
#: matter most, have rows of their own now (the competing features, symbolic/competing.py)
RECOVERY = 4.0
#: configurations sampled to decide which self pairs can meet
SAMPLES = 2000
#: a self pair is left out when every sample keeps it farther than activation + this (m)
SAMPLE_SLACK = 0.05


def shape_pose(low, shape: ir.CollisionShape) -> ca.SX:
    """(4, 4) world pose of a shape's frame, SX of q and p. `low` is the lowering (its
    scene kinematics, objects and parameter offsets)."""
    local = pose_from_position_quaternion(ca.DM(shape.position), ca.DM(shape.quaternion))
    if shape.owner == "robot":
        return ca.mtimes(low.scene.frame_pose(shape.owner_name, shape.link, "link"), local)
    if shape.owner == "object":
        obj = next(o for o in low.program.objects if o.name == shape.owner_name)
        if obj.parameter is not None:
            k = low.param_at[obj.parameter]
            base = pose_from_position_quaternion(low.p[k:k + 3], low.p[k + 3:k + 7])
        else:
            base = pose_from_position_quaternion(ca.DM(obj.position), ca.DM(obj.quaternion))
        return ca.mtimes(base, local)
    return ca.SX(local)


class Geometry:
    """The placed shapes of a program and the distances between them, built once."""

    def __init__(self, low) -> None:
        self.low = low
        _supported(low)
        self.by_name = {s.name: s for s in low.program.shapes}
        self._placed: dict[str, object] = {}
        self._d: dict[tuple[str, str], ca.SX] = {}

    def placed(self, name: str):
        if name not in self._placed:
            s = self.by_name[name]
            self._placed[name] = place(s.kind, s.size, shape_pose(self.low, s))
        return self._placed[name]

    def distance(self, a: str, b: str) -> ca.SX:
        key = (a, b)
        if key not in self._d:
            self._d[key] = distance(self.placed(a), self.placed(b))[0]
        return self._d[key]

    def features(self, a: str, b: str) -> list[ca.SX]:
        """The competing features of the pair's distance (symbolic/competing.py)."""
        return features(self.placed(a), self.placed(b))


def _supported(low) -> None:
    """Collision shapes need qdot to be the rate of q (the C assembles a row from twist
    Jacobians per velocity, and a clearance's dy_dq per coordinate) and poses that q and
    p give (not an estimated object's)."""
    pr = low.program
    statements = [a.span for a in pr.avoidances] + [c.span for c in pr.clearances]
    if not statements:
        return
    why = None
    if not pr.trivial_velocities:
        why = ("`avoid` and `clearance` need qdot to be the rate of q: not yet with locked "
               "joints, ball, free or planar joints or mobile bases")
    estimated = set(low.uncertainty.objects) if low.uncertainty is not None else set()
    on = sorted({s.owner_name for s in pr.shapes if s.owner == "object"} & estimated)
    if on:
        why = (f"collision shapes on an estimated object (`{on[0]}`, `uncertain`) are not "
               "supported yet")
    if why:
        raise SpecErrors([Unsupported(why, statements[0]).diagnostic])


def clearance(geo: Geometry, name: str) -> ca.SX:
    """The smallest signed distance over the pairs of the clearance ``name`` (its
    derivative: that of the nearest pair)."""
    c = next(c for c in geo.low.program.clearances if c.name == name)
    out = None
    for a, b in c.pairs:
        d = geo.distance(a, b)
        out = d if out is None else ca.fmin(out, d)
    return out


def _never_meet(geo: Geometry, av: ir.Avoidance, pairs) -> dict[tuple[str, str], str]:
    """Self pairs left out by sampling the joint limits, with the reason."""
    low = geo.low
    selfish = [(a, b) for a, b in pairs
               if geo.by_name[a].owner == "robot" and geo.by_name[b].owner == "robot"
               and geo.by_name[a].owner_name == geo.by_name[b].owner_name]
    if not selfish:
        return {}
    f = ca.Function("self_pairs", [low.q, low.p],
                    [ca.vertcat(*[geo.distance(a, b) for a, b in selfish])])
    rng = np.random.default_rng(17)
    lo = np.array([max(j.lower, -np.pi) for j in low.program.joints])
    hi = np.array([min(j.upper, np.pi) for j in low.program.joints])
    qs = lo[:, None] + (hi - lo)[:, None] * rng.random((len(lo), SAMPLES))
    pdef = np.array([v for prm in low.program.parameters for v in prm.default])
    fm = f.map(SAMPLES)
    d = np.array(fm(qs, np.repeat(pdef[:, None], SAMPLES, axis=1) if pdef.size else
                    np.zeros((0, SAMPLES))))
    out = {}
    for k, pair in enumerate(selfish):
        lo_d, hi_d = float(d[k].min()), float(d[k].max())
        if lo_d > av.activation + SAMPLE_SLACK:
            out[pair] = (f"never nearer than {lo_d:.3f} m on {SAMPLES} configurations "
                         "within the joint limits")
        elif hi_d < av.held:
            out[pair] = (f"always within the margin{' and allowance' if av.allowance else ''}"
                         f" (at most {hi_d:.3f} m on {SAMPLES} configurations)")
    return out


def avoidance_rows(geo: Geometry, av: ir.Avoidance) -> tuple[list[Rows], list[dict], dict]:
    """The rows of one `avoid` statement (one Rows per pair, level 0), their manifest
    entries, and the statement's summary for the manifest."""
    low = geo.low
    dropped = _never_meet(geo, av, av.pairs)
    rows, meta = [], []
    for a, b in av.pairs:
        if (a, b) in dropped:
            continue
        # the distance's row first, then one per competing feature (absent while the
        # feature is the distance's own candidate or beyond the activation distance)
        feats = geo.features(a, b)
        d = ca.vertcat(geo.distance(a, b), *feats)
        A = ca.jacobian(d, low.q)
        gain = ca.if_else(d < av.held, RECOVERY * av.gain, av.gain)
        lb = ca.if_else(d < av.activation, -gain * (d - av.held), -ca.inf)
        name = f"{av.name}[{a}, {b}]"
        rows.append(Rows(name, 0, "band", A, lb, ca.repmat(ca.SX(ca.inf), d.numel(), 1),
                         1.0, 0.0))
        meta.append({"name": name, "level": 0, "kind": "avoidance", "outputs": [],
                     "pair": [a, b], "features": len(feats),
                     "method": method(geo.by_name[a].kind, geo.by_name[b].kind)})
    summary = {
        "margin": av.margin, "allowance": av.allowance, "activation": av.activation,
        "gain": av.gain,
        "pairs": [[a, b] for a, b in av.pairs if (a, b) not in dropped],
        "excluded": [[a, b, r] for a, b, r in av.excluded]
        + [[a, b, r] for (a, b), r in dropped.items()],
        "except_phases": list(av.excepted),
    }
    return rows, meta, summary


def collision_problem(geo: Geometry, rows: list[tuple[int, str, str, ir.Avoidance]],
                      clearances: list[tuple[int, ir.Clearance]]) -> CollisionProblem:
    """The generated C's view of the avoidance rows and clearance outputs: ``rows`` are
    (constraint index, shape, shape, statement), ``clearances`` (output index, clearance)."""
    low = geo.low
    used: list[str] = []
    for _, a, b, _av in rows:
        used += [s for s in (a, b) if s not in used]
    for _, c in clearances:
        for a, b in c.pairs:
            used += [s for s in (a, b) if s not in used]
    order = [s.name for s in low.program.shapes if s.name in used]
    at = {n: k for k, n in enumerate(order)}
    poses, jacs, moves = [], [], []
    n = low.program.nv
    for name in order:
        s = geo.by_name[name]
        T = shape_pose(low, s)
        poses.append(ca.vertcat(ca.vec(T[:3, :3]), T[:3, 3]))
        if s.owner == "robot":
            # a column per velocity of the scene; qdot's are low.velocity_columns
            J = low.scene.frame_twist_jacobian(s.owner_name, s.link, T[:3, 3],
                                               kind="link")[:, low.velocity_columns]
            moves.append(not J.is_zero())  # a shape on the base: no joint moves it
        else:
            J = ca.SX.zeros(6, n)
            moves.append(False)
        jacs.append(J)
    pairs = [CollisionPair(at[a], at[b], ci, av.held, av.activation, av.gain)
             for ci, a, b, av in rows]
    clr = []
    for k, c in clearances:
        idx = []
        for a, b in c.pairs:
            idx.append(len(pairs))
            pairs.append(CollisionPair(at[a], at[b]))
        clr.append((k, tuple(idx)))
    return CollisionProblem(
        names=tuple(order), kinds=tuple(geo.by_name[s].kind for s in order),
        sizes=tuple(tuple(geo.by_name[s].size) for s in order), moves=tuple(moves),
        poses=ca.horzcat(*poses) if poses else ca.SX(12, 0),
        jacobians=ca.horzcat(*jacs) if jacs else ca.SX(6, 0),
        pairs=tuple(pairs), clearances=tuple(clr))


def append_rows(low, rows, meta, phases):
    """The constraints of a lowering (``low``) with the rows of every enabled `avoid`
    statement appended (level 0, each active in every phase but its `except in` ones),
    and the manifest's summary per statement; ``low.collision_rows`` records them as
    (constraint index, shape, shape, statement) for :func:`collision_problem_of`."""
    geo = low.geometry
    summary = {}
    rows, meta = list(rows), list(meta)
    low.collision_rows = []
    for av in low.program.avoidances:
        if not av.enabled:
            continue
        new, new_meta, summary[av.name] = avoidance_rows(geo, av)
        start = len(rows)
        rows += new
        meta += new_meta
        low.collision_rows += [(start + i, *m["pair"], av) for i, m in enumerate(new_meta)]
        idx = tuple(range(start, len(rows)))
        phases = [ph if ph.name in av.excepted else
                  dataclasses.replace(ph, active=ph.active + idx) for ph in phases]
    return tuple(rows), tuple(meta), phases, summary


def collision_problem_of(low) -> CollisionProblem | None:
    """The C's view of a lowering's avoidance rows and clearance outputs (None if
    neither); after :func:`append_rows`."""
    clear = {c.name: c for c in low.program.clearances}
    outs = [(k, clear[o.source]) for k, o in enumerate(low.program.outputs)
            if o.kind == "clearance"]
    if not low.collision_rows and not outs:
        return None
    return collision_problem(low.geometry, low.collision_rows, outs)
