"""`constraint` statements: outputs, targets (constants, `hold`, ramps, synergy targets),
bands, gains, weights, damping, priorities and `if` flags; then the levels."""

from __future__ import annotations

import dataclasses
import math

from ...errors import BadValue, DimensionMismatch, WrongType
from .. import ir, syntax
from ..units import (
    PLAIN,
    QUANTITY_DIMS,
    RATE,
    TIME,
    Dims,
    show,
)
from .context import Context
from .evaluate import fold
from .outputs import no_clearance, reads_time, resolve


def constraint(ck: Context, item: syntax.Constraint) -> ir.Constraint | None:
    opts = ck.options(item.options, ("gain", "priority", "weight", "damping", "if",
                                     "while"), "a constraint")
    c = _constraint(ck, item, opts)
    if c is not None and "while" in opts:
        from .phases import condition  # conditions are the phases family's

        active = condition(ck, opts["while"].value)  # type: ignore[arg-type]
        c = dataclasses.replace(c, active=active)
    return c


def _constraint(ck: Context, item: syntax.Constraint, opts: dict[str, syntax.Option],
                ) -> ir.Constraint | None:
    synergy = None
    first = item.ref.parts[0].name
    decl = ck.decls.get(first)
    if decl is not None and decl.kind == "synergy" and len(item.ref.parts) == 1:
        if decl.value is None:
            return None
        synergy = decl.value
        outputs = tuple(resolve(ck, syntax.Ref((syntax.Ident("q", item.ref.span),
                                              syntax.Ident(j, item.ref.span)), item.ref.span))
                        [0] for j in synergy.joints)  # type: ignore[index]
    else:
        resolved = resolve(ck, item.ref)
        if resolved is None:
            return None
        no_clearance(ck, resolved, item.ref, "constrained")
        outputs = resolved
    quantities = [ck.outputs[o].quantity for o in outputs]
    dims = QUANTITY_DIMS[quantities[0]] if len(set(quantities)) == 1 else PLAIN
    if item.rate is not None:
        return rate_constraint(ck, item, outputs, dims, opts, synergy)
    target = lower = upper = None
    if item.kind == "equality":
        assert item.target is not None
        if synergy is not None:
            target = synergy_target(ck, item.target, synergy)
        else:
            target = trajectory(ck, item.target, len(outputs), dims)
            if target.relative:
                _not_timed(ck, outputs, item.target.span)
    else:
        assert item.band is not None
        if synergy is not None:
            raise WrongType("a band applies to outputs, not to a synergy", item.ref.span)
        if item.away:
            lower, upper = _away_from_limits(ck, item, outputs, dims)
        else:
            lower, upper = _band_bounds(ck, item, len(outputs), dims, "a bound", "a band")
        ck.band_spans[item.name.name] = item.band.span
    size = len(synergy.matrix[0]) if synergy is not None else len(outputs)
    gain, gains = _per_output(ck, opts.get("gain"), size, RATE, "a gain", synergy)
    weight, weights = _per_output(ck, opts.get("weight"), size, PLAIN, "a weight", synergy)
    damping = 0.0
    if "damping" in opts:
        # 0 is the default written out (no damping), as docs/language.md says
        damping = ck.positive(ck.number(opts["damping"].value, PLAIN,  # type: ignore
                                            "a damping"),
                                opts["damping"].value.span, "a damping", allow_zero=True)
    level, enabled, guard = _priority_and_flag(ck, opts)
    return ir.Constraint(item.name.name, level, item.kind, outputs, target, lower, upper,
                         gain, weight, damping, enabled, guard,
                         synergy.name if synergy is not None else None, item.span,
                         gains=gains, weights=weights)


def _not_timed(ck: Context, outputs: tuple[str, ...], span) -> None:
    """A relative target (`hold`, `by`) starts from the output's value where the phase
    starts; an output that reads `elapsed` has none there (the clock restarts at 0 as the
    phase starts, so its value jumps), so such a target on it is refused."""
    for o in outputs:
        if reads_time(ck, o):
            raise WrongType(f"output `{o}` moves with `elapsed`, which restarts at 0 when "
                            "the phase starts: it has no start value for `hold` or `by`; "
                            "give the target as a value", span)


def _away_from_limits(ck: Context, item: syntax.Constraint, outputs: tuple[str, ...],
                      dims: Dims) -> tuple[tuple[ir.Expr, ...], tuple[ir.Expr, ...]]:
    """``q.GROUP away from limits by MARGIN``: the band ``[lo + m, hi - m]`` on each joint,
    ``m`` a fraction of the joint's range (`10 %`, `0.1`) or a length or angle (`5 deg`)."""
    assert item.band is not None
    if any(ck.outputs[o].kind != "joint" for o in outputs):
        raise WrongType("`away from limits` keeps joints away from their position limits: "
                        "write `q.JOINT` or `q.GROUP`", item.ref.span)
    margin = ck.eval(item.band)
    if margin.vector or not margin.constant:
        raise WrongType("the margin is one number known at compile time (`10 %`, `5 deg`)",
                        item.band.span)
    m = margin.items[0].value  # type: ignore[union-attr]
    fraction = margin.dims == PLAIN
    if not fraction:
        ck.expect(margin, dims, "a margin")
    if not (0 < m < 0.5) and fraction:
        raise BadValue(f"a margin is a fraction of each joint's range in (0, 50 %), got "
                       f"{show(100 * m)} %", item.band.span)
    lower, upper = [], []
    for o in outputs:
        joint = ck.outputs[o].source
        lo, hi = ck.pos_limits.get(joint, (None, None, None))[:2]
        if lo is None:
            model = ck.joint_model(joint)
            lo, hi = model.lower, model.upper
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise BadValue(f"joint `{joint}` has no position limits to keep away from",
                           item.ref.span)
        d = m * (hi - lo) if fraction else m
        if not lo + d < hi - d:
            raise BadValue(f"a margin of {show(d)} leaves nothing of joint `{joint}`'s "
                           f"range [{show(lo)}, {show(hi)}]", item.band.span)
        lower.append(ir.Num(lo + d))
        upper.append(ir.Num(hi - d))
    return tuple(lower), tuple(upper)


def _priority_and_flag(ck: Context, opts: dict[str, syntax.Option],
                       ) -> tuple[int, bool, str | None]:
    """(level, enabled, guard) of a constraint's `priority` and `if` options."""
    level = 1
    if "priority" in opts:
        p = ck.number(opts["priority"].value, PLAIN, "a priority")  # type: ignore
        if p != int(p) or p < 1:
            raise BadValue(f"a priority is a whole number from 1 (highest), got "
                           f"{show(p)}", opts["priority"].value.span)
        level = int(p)
    enabled, guard = True, None
    if "if" in opts:
        ident = opts["if"].value
        assert isinstance(ident, syntax.Ident)
        fdecl = ck.lookup(ident, ("flag",), "flag")
        guard = ident.name
        enabled = bool(fdecl.value) if fdecl is not None else True
    return level, enabled, guard


def _per_second(dims: Dims) -> Dims:
    return (dims[0], dims[1], dims[2] - 1)


def rate_constraint(ck: Context, item: syntax.Constraint | syntax.RateLimit,
                    outputs: tuple[str, ...], dims: Dims, opts: dict[str, syntax.Option],
                    synergy: ir.Synergy | None, level: int | None = None,
                    ) -> ir.Constraint:
    """``rate REF -> v``, ``rate REF in [lo, hi]``, ``rate REF <= v`` and
    ``speed REF <= v``: rows on the outputs' rates ``A qdot``, no gain."""
    rate = item.rate
    assert rate is not None
    if synergy is not None:
        raise WrongType(f"a {rate} constraint applies to outputs, not to a synergy",
                        item.ref.span)
    if "gain" in opts:
        raise WrongType(f"a {rate} constraint has no gain: it bounds the rate itself",
                        opts["gain"].key_span)
    vdims = _per_second(dims)
    target = lower = upper = None
    kind = "band"
    if isinstance(item, syntax.Constraint) and item.kind == "equality":
        assert item.target is not None
        if rate == "speed" or not isinstance(item.target, syntax.Constant):
            raise WrongType("a rate target is a velocity (`rate c.x -> 0.1 m/s`), not a "
                            "trajectory" if rate == "rate" else
                            "a speed is capped (`speed REF <= v`), not set", item.target.span)
        v = ck.sized(item.target.value, len(outputs), vdims, "a rate target", runtime=True)
        target = ir.Trajectory("constant", v, v, 0.0, item.target.span)
        kind = "equality"
    elif rate == "speed":
        if item.side != "<=":
            raise WrongType("a speed is capped from above: `speed REF <= v`",
                            item.band.span if item.band is not None else item.span)
        if not 1 <= len(outputs) <= 3 or len(set(ck.outputs[o].quantity
                                                 for o in outputs)) != 1:
            raise WrongType("`speed` caps the norm of the rate of one to three outputs of "
                            "one quantity, e.g. `speed c.(x, y, z) <= 0.2 m/s`",
                            item.ref.span)
        assert item.band is not None
        cap = ck.scalar(item.band, vdims, "a speed", runtime=True)
        positive_value(ck, cap, item.band.span, "a speed")
        lower, upper = (ir.Num(-math.inf),), (cap,)
    else:
        assert item.band is not None
        lower, upper = _band_bounds(ck, item, len(outputs), vdims, "a rate bound",
                                    "a rate band")
    weight, weights = _per_output(ck, opts.get("weight"), len(outputs), PLAIN, "a weight",
                                  None)
    damping = 0.0
    if "damping" in opts:
        damping = ck.positive(ck.number(opts["damping"].value, PLAIN,  # type: ignore
                                        "a damping"), opts["damping"].value.span,
                              "a damping", allow_zero=True)
    prio, enabled, guard = _priority_and_flag(ck, opts)
    name = (item.name.name if isinstance(item, syntax.Constraint)
            else f"limits: {rate} {item.ref.text}")
    return ir.Constraint(name, prio if level is None else level, kind, outputs, target,
                         lower, upper, ir.Num(0.0), weight, damping, enabled, guard, None,
                         item.span, weights=weights, rate=rate)


def rate_limit(ck: Context, stmt: syntax.RateLimit) -> ir.Constraint | None:
    """A `rate` or `speed` statement of the `limits` block: a constraint at level 0,
    above every priority (ranked first by ``levels``), active in every phase."""
    outputs = resolve(ck, stmt.ref)
    if outputs is None:
        return None
    no_clearance(ck, outputs, stmt.ref, "constrained")
    quantities = [ck.outputs[o].quantity for o in outputs]
    dims = QUANTITY_DIMS[quantities[0]] if len(set(quantities)) == 1 else PLAIN
    return rate_constraint(ck, stmt, outputs, dims, {}, None, level=0)


def _per_output(ck: Context, option: syntax.Option | None, size: int, dims: Dims, what: str,
                synergy: ir.Synergy | None) -> tuple[ir.Expr, tuple[ir.Expr, ...] | None]:
    """A gain or weight option: one positive value, or one per output of a vector
    constraint (``gain [1, 1, 1, 2, 2, 2]``). Returns (the first, all of them or None
    when they are one value)."""
    if option is None:
        return ir.Num(1.0), None
    e = option.value
    assert not isinstance(e, syntax.Ident)
    v = ck.expect(ck.eval(e), dims, what)
    if v.vector and synergy is not None:
        raise WrongType(f"a synergy constraint takes one {what[2:]}, not one per joint",
                        e.span)
    if v.vector and size == 1:
        raise WrongType(f"{what} must be a scalar, not a vector of {len(v.items)}", e.span)
    items = ck.sized(e, size, dims, what, runtime=True) if v.vector else v.items
    for x in items:
        positive_value(ck, x, e.span, what)
    if len(items) == 1 or all(x == items[0] for x in items):
        return items[0], None
    return items[0], tuple(items)


def positive_value(ck: Context, x: ir.Expr, span, what: str) -> None:
    """A gain, weight or speed cap, which must be positive: a constant, or an expression
    of runtime parameters that is positive at their defaults. The controller checks it
    again at every step, from p (REJECTED_INPUT where it is not: docs/abi.md)."""
    if isinstance(x, ir.Num):
        ck.positive(x.value, span, what)
        return
    try:
        v = _at_defaults(ck, x)
    except ArithmeticError:
        raise BadValue(f"{what} must be positive; `{x}` has no finite value at the "
                       "parameters' defaults", span) from None
    if not v > 0:
        raise BadValue(f"{what} must be positive; parameter `{x}`'s default is {show(v)}"
                       if isinstance(x, ir.ParamRef) else f"{what} must be positive; `{x}` "
                       f"is {show(v)} at the parameters' defaults", span)


def _at_defaults(ck: Context, x: ir.Expr) -> float:
    """The value of an expression of runtime parameters at their defaults (ArithmeticError
    where it has none)."""
    if isinstance(x, ir.Num):
        return x.value
    if isinstance(x, ir.ParamRef):
        prm = next(p for p in ck.params if p.name == x.name)
        return prm.default[x.index or 0]
    assert isinstance(x, ir.Op), x  # outputs and `elapsed` are not values here
    v = fold(x.op, tuple(ir.Num(_at_defaults(ck, a)) for a in x.args))
    assert isinstance(v, ir.Num)
    return v.value


def _profile(ck: Context, t: syntax.Profile, size: int, dims: Dims) -> ir.Trajectory:
    """A trapezoidal or waypoint motion: its speed and acceleration (the output's quantity
    per second and per second squared, positive, known at compile time) and its points."""
    per_s = (dims[0], dims[1], dims[2] - 1)
    per_s2 = (dims[0], dims[1], dims[2] - 2)
    v = ck.positive(ck.number(t.speed, per_s, "a profile's speed"), t.speed.span,
                    "a profile's speed")
    a = ck.positive(ck.number(t.acceleration, per_s2, "a profile's acceleration"),
                    t.acceleration.span, "a profile's acceleration")
    if t.profile == "waypoints":
        points = tuple(ck.sized(p, size, dims, "a waypoint") for p in t.points)
        return ir.Trajectory("waypoints", points[0], points[-1], 0.0, t.span, speed=v,
                             acceleration=a, points=points)
    assert t.end is not None
    if t.relative or t.start is None:
        change = ck.sized(t.end, size, dims, "a profile's change", runtime=True)
        return ir.Trajectory("trapezoid", (ir.Num(0.0),) * size, change, 0.0, t.span,
                             relative=True, speed=v, acceleration=a)
    start = ck.sized(t.start, size, dims, "a profile's start", runtime=True)
    end = ck.sized(t.end, size, dims, "a profile's end", runtime=True)
    return ir.Trajectory("trapezoid", start, end, 0.0, t.span, speed=v, acceleration=a)


def trajectory(ck: Context, t: syntax.Target, size: int, dims: Dims) -> ir.Trajectory:
    if isinstance(t, syntax.Profile):
        return _profile(ck, t, size, dims)
    if isinstance(t, syntax.Constant):
        v = ck.sized(t.value, size, dims, "a target", runtime=True)
        return ir.Trajectory("constant", v, v, 0.0, t.span)
    if isinstance(t, syntax.Hold):
        zero = (ir.Num(0.0),) * size
        return ir.Trajectory("constant", zero, zero, 0.0, t.span, relative=True)
    if t.relative or t.start is None:
        change = ck.sized(t.end, size, dims, "a ramp's change", runtime=True)
        duration = ck.positive(ck.number(t.duration, TIME, "a ramp's duration"),
                                 t.duration.span, "a ramp's duration")
        return ir.Trajectory(t.profile, (ir.Num(0.0),) * size, change, duration, t.span,
                             relative=True)
    start = ck.sized(t.start, size, dims, "a ramp's start", runtime=True)
    end = ck.sized(t.end, size, dims, "a ramp's end", runtime=True)
    duration = ck.positive(ck.number(t.duration, TIME, "a ramp's duration"),
                             t.duration.span, "a ramp's duration")
    return ir.Trajectory(t.profile, start, end, duration, t.span)


def synergy_target(ck: Context, t: syntax.Target, synergy: ir.Synergy) -> ir.Trajectory:
    # q_hand_d = S s_d + q_so (paper eq. 11): a synergy target becomes joint targets.
    if isinstance(t, syntax.Profile):
        raise WrongType(f"a synergy's target is a value, a ramp or `hold`, not a "
                        f"`{t.profile}`", t.span)
    k = len(synergy.matrix[0])
    s = trajectory(ck, t, k, PLAIN)

    def joints(values: tuple[ir.Expr, ...]) -> tuple[ir.Expr, ...]:
        out = []
        for row, off in zip(synergy.matrix, synergy.offset, strict=True):
            # a relative target changes the joints by S delta_s: no offset
            acc: ir.Expr = ir.Num(0.0 if s.relative else off)
            for coef, sv in zip(row, values, strict=True):
                if coef != 0.0:
                    acc = fold("+", (acc, fold("*", (ir.Num(coef), sv))))
            out.append(acc)
        return tuple(out)

    return ir.Trajectory(s.profile, joints(s.start), joints(s.end), s.duration, s.span,
                         s.relative)


def levels(ck: Context, constraints: list[ir.Constraint]) -> list[ir.Constraint]:
    # Priorities order the levels; only their order counts, so 1, 5, 9 become 1, 2, 3.
    used = sorted({c.level for c in constraints if c.enabled})
    rank = {p: i + 1 for i, p in enumerate(used)}
    return [dataclasses.replace(c, level=rank.get(c.level, c.level)) for c in constraints]


def _band_bounds(ck: Context, item: syntax.Constraint | syntax.RateLimit, n: int, dims: Dims,
                 bound_what: str, band_what: str
                 ) -> tuple[tuple[ir.Expr, ...], tuple[ir.Expr, ...]]:
    """The (lower, upper) bounds, n each, of a band `in [lo, hi]` or a one-sided
    `>= b` / `<= b` (the band [b, inf) or (-inf, b]; one bound per output, a scalar
    applying to all), for value and rate constraints alike."""
    if item.side is not None:
        bound = ck.sized(item.band, n, dims, bound_what, runtime=True)
        free = (ir.Num(math.inf if item.side == ">=" else -math.inf),) * n
        return (bound, free) if item.side == ">=" else (free, bound)
    v = ck.expect(ck.eval(item.band), dims, band_what)
    if not v.vector or len(v.items) != 2:
        raise DimensionMismatch("a band is `[lower, upper]`", item.band.span)
    lo, hi = v.items
    if isinstance(lo, ir.Num) and isinstance(hi, ir.Num) and not lo.value < hi.value:
        raise BadValue(f"the band's lower bound ({show(lo.value)}) must be below "
                       f"its upper bound ({show(hi.value)})", item.band.span)
    return (lo,) * n, (hi,) * n
