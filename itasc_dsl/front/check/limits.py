"""The `limits` block and the joints of the program (limits, velocity limits, initial
configuration, weights)."""

from __future__ import annotations

import math

from ...errors import BadValue, SpecError
from .. import ir, syntax
from ..units import (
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
    joints = []
    for joint, robot in ck.joint_owner.items():
        model = ck.joint_model(joint)
        lo, hi = model.lower, model.upper
        span = ck.joint_spans[joint]
        if joint in ck.pos_limits:
            lo, hi, span = ck.pos_limits[joint]
        vmax = model.velocity
        if joint in ck.vel_limits:
            vmax = ck.vel_limits[joint][0]
        elif not math.isfinite(vmax):
            ck.out.warn(f"joint `{joint}` has no velocity limit in its model; add "
                          f"`velocity {joint} <= ...` to `limits`", span)
        q0, q0_span = ck.initial.get(joint, (None, None))
        if q0 is None:
            q0 = min(max(0.0, lo), hi)
        elif not lo - 1e-12 <= q0 <= hi + 1e-12:
            ck.error(BadValue(
                f"initial value {show(q0)} of joint `{joint}` is outside its limits "
                f"[{show(lo)}, {show(hi)}] (SI units: m, rad)", q0_span))
        quantity = "length" if model.kind == "prismatic" else "angle"
        joints.append(ir.Joint(joint, robot, quantity, lo, hi, vmax, q0,
                               ck.weights.get(joint, 1.0), span,
                               acceleration=ck.acc_limits.get(joint, (math.inf,))[0],
                               jerk=ck.jerk_limits.get(joint, (math.inf,))[0]))
    return tuple(joints)
