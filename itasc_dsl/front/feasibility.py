"""Static infeasibility: what cannot hold together, told before anything runs.

These are warnings, not errors: the controller degrades gracefully (least squares at the
level that fails, status RELAXED), and a spec may mean it. Only constant values are
compared; anything that depends on a `param`, a `hold` or a `by` is left to
`itascc analyze` at a configuration.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..model.chains import UnsupportedChain
from ..model.chains import resolve as resolve_chain
from . import ir
from .diagnostics import Diagnostic, Note
from .reach import chain_position_ranges
from .source import Span
from .units import show

#: kinds of the warnings below (Diagnostic.kind)
CONFLICT = "conflict"  # two constraints that cannot both hold in one phase
UNREACHABLE = "unreachable-target"  # a target no configuration can give
_SAME = 1e-9  # two constant values closer than this (SI) count as equal


def _wrap(x: float) -> float:
    """x wrapped to (-pi, pi], as the controller wraps feature angle errors."""
    return math.atan2(math.sin(x), math.cos(x))


def _with_unit(value: float, quantity: str) -> str:
    if quantity == "length":
        return f"{show(value)} m"
    if quantity == "angle":
        return f"{show(value)} rad ({show(math.degrees(value))} deg)"
    return show(value)


def _interval(lo: float, hi: float, quantity: str) -> str:
    def one(x: float, scale: float = 1.0) -> str:
        return show(x * scale) if math.isfinite(x) else ("inf" if x > 0 else "-inf")

    close = ")" if math.isinf(hi) else "]"
    if quantity == "angle":
        d = 180.0 / math.pi
        return f"[{one(lo)}, {one(hi)}{close} rad ([{one(lo, d)}, {one(hi, d)}{close} deg)"
    return f"[{one(lo)}, {one(hi)}{close}" + (" m" if quantity == "length" else "")


def _coordinate_ranges(chain: ir.Chain) -> dict[int, tuple[float, float, str]]:
    """Coordinate index -> (lowest, highest, why) of the values the chain can take."""
    try:
        return dict(resolve_chain(chain.chain_type, chain.motions).ranges)
    except UnsupportedChain:
        return {}


@dataclass(frozen=True)
class _Want:
    """What one constraint asks of one scalar output, when that is known statically."""

    constraint: ir.Constraint
    output: ir.Output
    value: float | None  # constant equality target (wrapped for feature angles)
    band: tuple[float, float] | None  # constant band
    span: Span


def _wants(c: ir.Constraint, outputs: dict[str, ir.Output],
           band_spans: Mapping[str, Span]) -> list[_Want]:
    out = []
    for k, name in enumerate(c.outputs):
        o = outputs[name]
        if c.kind == "equality":
            t = c.target
            if t is None or t.relative or t.profile != "constant":
                continue
            v = ir.constant_value(t.start[k])
            if v is None:
                continue
            out.append(_Want(c, o, _wrap(v) if o.wraps else v, None, t.span))
        else:
            lo = ir.constant_value(c.lower[k]) if c.lower else None
            hi = ir.constant_value(c.upper[k]) if c.upper else None
            if lo is None or hi is None:
                continue
            out.append(_Want(c, o, None, (lo, hi), band_spans.get(c.name, c.span)))
    return out


def _trajectory_values(c: ir.Constraint, k: int) -> list[float]:
    """The constant values an equality's target passes through at its ends (absolute)."""
    t = c.target
    if c.kind != "equality" or t is None or t.relative:
        return []
    ends = (t.start[k],) if t.profile == "constant" else (t.start[k], t.end[k])
    if t.points:  # waypoints: every point is a target the output passes through
        ends = tuple(p[k] for p in t.points)
    return [v for v in (ir.constant_value(e) for e in ends) if v is not None]


def feasibility_warnings(program: ir.TaskProgram, band_spans: Mapping[str, Span],
                         models: Mapping[str, Any] | None = None) -> list[Diagnostic]:
    """Warnings about targets no configuration reaches and constraints that conflict.

    Per constraint: a joint target outside the joint's position limits, a chain target
    outside the range of its coordinate (cylindrical r < 0, polar outside [0, pi], the
    middle orientation angle outside [-pi/2, pi/2]), an index target outside
    (0, 1/damping^2] without level damping. Per phase, for two active constraints on the
    same output: different constant targets, a constant target outside a constant band,
    two bands that do not overlap.
    """
    outputs = {o.name: o for o in program.outputs}
    joints = {j.name: j for j in program.joints}
    chains = {c.name: c for c in program.chains}
    indices = {i.name: i for i in program.indices}
    reach = {ch.name: chain_position_ranges(program, ch, models or {})
             for ch in program.chains}
    found: list[Diagnostic] = []
    # (velocity-level constraints say nothing about the values their outputs reach)
    enabled = [c for c in program.constraints if c.enabled and c.rate is None]
    for c in enabled:
        found.extend(_unreachable(c, outputs, joints, chains, indices, band_spans, reach))
    found.extend(_conflicts(program, enabled, outputs, band_spans))
    return found


def _unreachable(c: ir.Constraint, outputs: dict[str, ir.Output],
                 joints: dict[str, ir.Joint], chains: dict[str, ir.Chain],
                 indices: dict[str, ir.Index], band_spans: Mapping[str, Span],
                 reach: Mapping[str, Mapping[int, tuple[float, float, str]]],
                 ) -> list[Diagnostic]:
    found = []
    outside: list[str] = []  # joint targets outside their limits: one warning per constraint
    for k, name in enumerate(c.outputs):
        o = outputs[name]
        # the ranges the output cannot leave, (lo, hi, why); the first one the constraint
        # asks to leave is reported
        ranges: list[tuple[float, float, str]] = []
        if o.kind == "joint":
            j = joints[o.source]
            ranges.append((j.lower, j.upper, f"the limits {_interval(j.lower, j.upper, o.quantity)}"
                           f" of joint `{j.name}`"))
        elif o.kind == "feature":
            rng = _coordinate_ranges(chains[o.source]).get(o.coordinate)
            if rng is not None:
                lo, hi, what = rng
                ranges.append((lo, hi, f"the range of `{name}`, {what}: "
                                       f"{_interval(lo, hi, o.quantity)}"))
            rng = reach.get(o.source, {}).get(o.coordinate)
            if rng is not None:
                lo, hi, what = rng
                ranges.append((lo, hi, f"{what}, so `{name}` stays in "
                                       f"{_interval(lo, hi, o.quantity)}"))
        elif o.kind == "index" and c.damping <= 0 and indices[o.source].kind == "manipulability":
            # a damped level settles at the best reachable value: intended
            index = indices[o.source]
            hi = 1.0 / index.damping ** 2 if index.damping > 0 else math.inf
            ranges.append((0.0, hi, f"the range of the index `{name}`: ({show(0.0)}, "
                           f"{show(hi)}] (1/damping^2); without `damping` on the constraint, "
                           "an index target out of reach drives its level's joints to their "
                           "velocity limits"))
        for lo, hi, why in ranges:
            if _report_outside(c, k, o, name, lo, hi, why, joints, band_spans, found,
                               outside):
                break
    if outside:
        assert c.target is not None
        where = f" (through synergy `{c.synergy}`)" if c.synergy else ""
        n = len(outside)
        listed = "; ".join(outside[:3]) + ("; ..." if n > 3 else "")
        found.append(Diagnostic(UNREACHABLE, (
            f"constraint `{c.name}`{where} sets {'a joint' if n == 1 else f'{n} joints'} "
            f"outside {'its' if n == 1 else 'their'} position limits: {listed}; the joint "
            "stops at its limit and the constraint stays relaxed (status RELAXED)"),
            c.target.span, "warning"))
    return found


def _report_outside(c: ir.Constraint, k: int, o: ir.Output, name: str, lo: float,
                    hi: float, why: str, joints: dict[str, ir.Joint],
                    band_spans: Mapping[str, Span], found: list[Diagnostic],
                    outside: list[str]) -> bool:
    """Warn (into found, or for joints into outside) if constraint c asks output o (its
    k-th) for a value outside [lo, hi]; whether it did."""
    if c.kind == "equality":
        values = _trajectory_values(c, k)
        if o.wraps:
            values = [_wrap(v) for v in values]
        bad = [v for v in values if not lo - _SAME <= v <= hi + _SAME
               or (o.kind == "index" and v <= 0.0)]
        if not bad:
            return False
        if o.kind == "joint":
            j = joints[o.source]
            limits = (f"[{show(math.degrees(lo))}, {show(math.degrees(hi))}] deg"
                      if o.quantity == "angle" else _interval(lo, hi, o.quantity))
            outside.append(f"`{j.name}` to {_with_unit(bad[0], o.quantity)}, limits "
                           f"{limits}")
            return True
        assert c.target is not None
        found.append(Diagnostic(UNREACHABLE, (
            f"constraint `{c.name}` asks `{name}` for {_with_unit(bad[0], o.quantity)}, "
            f"outside {why}; it stays relaxed (status RELAXED)"),
            c.target.span, "warning"))
        return True
    blo = ir.constant_value(c.lower[k]) if c.lower else None
    bhi = ir.constant_value(c.upper[k]) if c.upper else None
    if blo is None or bhi is None or (bhi >= lo - _SAME and blo <= hi + _SAME
                                      and not (o.kind == "index" and bhi <= 0.0)):
        return False
    found.append(Diagnostic(UNREACHABLE, (
        f"the band {_interval(blo, bhi, o.quantity)} of constraint `{c.name}` on "
        f"`{name}` does not meet {why}; it can never be met (status RELAXED)"),
        band_spans.get(c.name, c.span), "warning"))
    return True


def _conflicts(program: ir.TaskProgram, enabled: list[ir.Constraint],
               outputs: dict[str, ir.Output], band_spans: Mapping[str, Span],
               ) -> list[Diagnostic]:
    order = {c.name: k for k, c in enumerate(program.constraints)}
    wants = {c.name: _wants(c, outputs, band_spans) for c in enabled}
    # (first, second, output) -> phases where both are active, in phase order
    pairs: dict[tuple[str, str, str], list[str]] = {}
    for ph in program.phases:
        per_output: dict[str, list[_Want]] = {}
        for name in sorted(ph.active, key=order.__getitem__):
            for w in wants.get(name, ()):
                per_output.setdefault(w.output.name, []).append(w)
        for out_name, ws in per_output.items():
            for i, a in enumerate(ws):
                for b in ws[i + 1:]:
                    if a.constraint.name != b.constraint.name and _clash(a, b):
                        key = (a.constraint.name, b.constraint.name, out_name)
                        pairs.setdefault(key, []).append(ph.name)
    found = []
    for (first, second, out_name), phases in pairs.items():
        a = next(w for w in wants[first] if w.output.name == out_name)
        b = next(w for w in wants[second] if w.output.name == out_name)
        found.append(_conflict_message(a, b, phases, len(program.phases) > 1))
    return found


def _clash(a: _Want, b: _Want) -> bool:
    def apart(x: float, y: float) -> bool:
        d = _wrap(x - y) if a.output.wraps else x - y
        return abs(d) > _SAME * max(1.0, abs(x), abs(y))

    if a.value is not None and b.value is not None:
        return apart(a.value, b.value)
    if a.band is not None and b.band is not None:
        return a.band[1] < b.band[0] - _SAME or b.band[1] < a.band[0] - _SAME
    v, band = (a.value, b.band) if a.value is not None else (b.value, a.band)
    assert v is not None and band is not None
    return not band[0] - _SAME <= v <= band[1] + _SAME


def _describe(w: _Want) -> str:
    if w.value is not None:
        return f"sets it to {_with_unit(w.value, w.output.quantity)}"
    assert w.band is not None
    return f"keeps it in {_interval(*w.band, w.output.quantity)}"


def _conflict_message(a: _Want, b: _Want, phases: list[str], several: bool) -> Diagnostic:
    """a comes first in the spec; the warning points at b, a note at a."""
    la, lb = a.constraint.level, b.constraint.level
    out = a.output.name
    in_phase = ""
    if several:
        listed = ", ".join(f"`{p}`" for p in phases)
        in_phase = f" in phase{'s' if len(phases) > 1 else ''} {listed}"
    if la == lb:
        text = (f"constraints `{a.constraint.name}` and `{b.constraint.name}` cannot both "
                f"hold{in_phase}: on `{out}`, `{a.constraint.name}` {_describe(a)} and "
                f"`{b.constraint.name}` {_describe(b)}, at the same level {la}; the "
                f"controller meets them in least squares (status RELAXED, level {la})")
    else:
        hi_w, lo_w = (a, b) if la < lb else (b, a)
        text = (f"constraint `{lo_w.constraint.name}` (level {lo_w.constraint.level}) can "
                f"never be met{in_phase}: on `{out}` it {_describe(lo_w)}, but "
                f"`{hi_w.constraint.name}` (level {hi_w.constraint.level}) {_describe(hi_w)}"
                f" first (status RELAXED, level {lo_w.constraint.level})")
    return Diagnostic(CONFLICT, text, b.span, "warning",
                      (Note(f"`{a.constraint.name}` is here", a.span),))
