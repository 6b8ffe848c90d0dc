"""The `limits` block and the joints of the program (limits, velocity limits, initial
configuration, weights)."""

from __future__ import annotations

import math

from ...errors import BadValue, SpecError
from .. import ir, syntax
from ..units import (
    ANGLE,
    LENGTH,
    RATE,
    show,
)
from .context import Context


def limits(ck: Context, item: syntax.Limits) -> None:
    for stmt in item.body:
        try:
            if isinstance(stmt, syntax.RateLimit):  # a row above every priority:
                continue  # checked with the constraints (constraints.rate_limit)
            if isinstance(stmt, syntax.LimitGain):
                ck.limit_gain = ck.positive(
                    ck.number(stmt.value, RATE, "the limit gain"), stmt.value.span,
                    "the limit gain")
                continue
            if (isinstance(stmt, syntax.VelocityLimit)
                    and stmt.joint.name in ck.velocity_only):
                # a velocity of a joint with several coordinates (a base's `_v`, `_wx`)
                q = ck.velocity_only[stmt.joint.name]
                dims = ANGLE if q == "angle" else LENGTH
                v = ck.positive(ck.number(stmt.value, (dims[0], dims[1], dims[2] - 1),
                                          "a velocity limit"), stmt.value.span,
                                "a velocity limit")
                ck.vel_limits[stmt.joint.name] = (v, stmt.span)
                continue
            joints = ck.joints_of(stmt.joint)
            if not joints:
                continue
            dims = ck.joint_dims(joints)
            if isinstance(stmt, syntax.MotionLimit):
                power = 2 if stmt.kind == "acceleration" else 3
                mdims = (dims[0], dims[1], dims[2] - power)
                what = "an acceleration limit" if stmt.kind == "acceleration" else "a jerk limit"
                v = ck.positive(ck.number(stmt.value, mdims, what), stmt.value.span, what)
                table = ck.acc_limits if stmt.kind == "acceleration" else ck.jerk_limits
                for j in joints:
                    table[j] = (v, stmt.span)
                continue
            if isinstance(stmt, syntax.PositionLimit):
                lo, hi = ck.vector(stmt.value, 2, dims, "a position limit [lower, upper]")
                if not lo < hi:
                    raise BadValue(f"the lower limit ({show(lo)}) must be below the "
                                   f"upper limit ({show(hi)})", stmt.value.span)
                for j in joints:
                    ck.pos_limits[j] = (lo, hi, stmt.span)
            else:
                vdims = (dims[0], dims[1], dims[2] - 1)
                v = ck.positive(ck.number(stmt.value, vdims, "a velocity limit"),
                                  stmt.value.span, "a velocity limit")
                for j in joints:
                    ck.vel_limits[j] = (v, stmt.span)
        except SpecError as e:
            ck.error(e)


def joints(ck: Context) -> tuple[ir.Joint, ...]:
    """q: one ir.Joint per coordinate of every robot, in order."""
    joints = []
    for joint, robot in ck.joint_owner.items():
        model = ck.joint_model(joint)
        lo, hi = model.lower, model.upper
        span = ck.joint_spans[joint]
        if joint in ck.pos_limits:
            lo, hi, span = ck.pos_limits[joint]
        vmax = model.velocity
        locked = joint in ck.locked
        if joint in ck.vel_limits:
            vmax = ck.vel_limits[joint][0]
        elif (not math.isfinite(vmax) and model.quantity != "quaternion" and not locked
              and ck.robot_models[robot].joint(model.joint).kind != "unicycle"):
            # (a diff-drive base's x, y, yaw are no velocity's rate: its _v and _omega are)
            ck.out.warn(f"joint `{joint}` has no velocity limit in its model; add "
                          f"`velocity {joint} <= ...` to `limits`", span)
        q0, q0_span = ck.initial.get(joint, (None, None))
        if q0 is None:
            q0 = _default(ck, joint, robot, lo, hi)
        elif not lo - 1e-12 <= q0 <= hi + 1e-12:
            ck.error(BadValue(
                f"initial value {show(q0)} of joint `{joint}` is outside its limits "
                f"[{show(lo)}, {show(hi)}] (SI units: m, rad)", q0_span))
        joints.append(ir.Joint(joint, robot, model.quantity, lo, hi, vmax, q0,
                               ck.weights.get(joint, 1.0), span, locked=locked,
                               acceleration=ck.acc_limits.get(joint, (math.inf,))[0],
                               jerk=ck.jerk_limits.get(joint, (math.inf,))[0]))
    return tuple(joints)


def _default(ck: Context, coordinate: str, robot: str, lo: float, hi: float) -> float:
    """The initial value of a coordinate the spec does not set: the model's default for
    joints with several coordinates (a quaternion's identity, a free joint's pose in the
    file), else 0 clipped to the limits."""
    c = ck.coordinate_info[coordinate]
    model = ck.robot_models[robot]
    joint = model.joint(c.joint)
    if not joint.scalar:
        return model.default_coordinates(joint)[c.index]
    return min(max(0.0, lo), hi)


def velocities(ck: Context, joints: tuple[ir.Joint, ...]) -> tuple[ir.Velocity, ...]:
    """qdot when it is not one velocity per coordinate (locked joints, joints with
    several coordinates); () otherwise."""
    at = {j.name: i for i, j in enumerate(joints)}
    trivial = not ck.locked and all(c.quantity != "quaternion" and
                                    ck.robot_models[r].joint(c.joint).scalar
                                    for r, cs in ck.coordinates.items() for c in cs)
    if trivial:
        return ()
    out = []
    for robot, coords in ck.coordinates.items():
        model = ck.robot_models[robot]
        span = ck.joint_spans[coords[0].name] if coords else None
        for v in model.velocities:
            first = next(c for c in coords if c.joint == v.joint)
            if first.name in ck.locked:
                continue
            joint = model.joint(v.joint)
            if joint.scalar or joint.kind == "planar":
                name = v.name if joint.scalar else f"{v.joint}_{v.name.rsplit('_', 1)[1]}"
                coordinate = at[name]
                limit, weight = joints[coordinate].velocity, joints[coordinate].weight
            else:
                coordinate = -1
                limit = ck.vel_limits[v.name][0] if v.name in ck.vel_limits else v.limit
                weight = ck.weights.get(v.name, 1.0)
                if not math.isfinite(limit):
                    ck.out.warn(f"velocity `{v.name}` of joint `{v.joint}` has no limit; "
                                f"add `velocity {v.name} <= ...` to `limits`", span)
            out.append(ir.Velocity(v.name, robot, v.quantity, limit, weight, coordinate,
                                   span))
    return tuple(out)
