"""The parse tree's rules for expressions, conditions, imports, motion profiles and
limits, monitors and the uncertainty statements, as mixins of the parser's tree builder
(front/parser.py, which alone holds the Lark parser): each ``r_RULE(children, span)``
returns the rule's syntax node."""

from __future__ import annotations

from typing import Any

from ..errors import SyntaxProblem
from . import syntax
from .source import Span

__all__ = ["ExpressionRules", "UncertaintyRules", "MotionRules"]


class ExpressionRules:
    """The names-and-expressions half of the builder (a mixin of ``_Builder``, which
    provides ``ident``, ``visit``, ``kids`` and ``_not_keyword``)."""

    file: str

    def r_import_stmt(self, n: Any, s: Span) -> syntax.Import:
        return syntax.Import(self._str(n.children[0]), self.ident(n.children[1]), s)

    def r_qname(self, n: Any, s: Span) -> syntax.Ident:
        return self.ident(n)

    def r_ref(self, n: Any, s: Span) -> syntax.Ref:
        subset = None
        parts = list(n.children)
        if parts and not hasattr(parts[-1], "type"):  # the `subset` tree
            subset = self._names(parts.pop().children[0])
        return syntax.Ref(tuple(self.ident(t) for t in parts), s, subset)

    def r_cond_rate(self, n: Any, s: Span) -> syntax.CondRate:
        kind, ref, op, value = n.children
        return syntax.CondRate(str(kind.children[0]), self.visit(ref), str(op.children[0]),
                               self.visit(value), s)

    def r_cond_rate_within(self, n: Any, s: Span) -> syntax.CondRate:
        kind = str(n.children[0].children[0])
        ref, tol, value = (self.visit(c) for c in n.children[1:])
        if kind != "rate":
            raise SyntaxProblem("`within` compares one output's rate: write `rate REF "
                                "within TOL of V`, or `speed REF < V`", s)
        return syntax.CondRate("rate", ref, "within", value, s, tol)

    def r_cond_monitor(self, n: Any, s: Span) -> syntax.CondMonitor:
        ref = self.visit(n.children[0])
        if len(ref.parts) != 1 or ref.subset is not None:
            raise SyntaxProblem(f"`{ref.text}` alone is not a condition: compare it "
                                f"(`{ref.text} < 1`) or name a monitor", ref.span)
        return syntax.CondMonitor(ref.parts[0], s)


    def r_cond_or(self, n: Any, s: Span) -> syntax.CondBinary:
        a, b = self.kids(n)
        return syntax.CondBinary("or", a, b, s)

    def r_cond_and(self, n: Any, s: Span) -> syntax.CondBinary:
        a, b = self.kids(n)
        return syntax.CondBinary("and", a, b, s)

    def r_cond_not(self, n: Any, s: Span) -> syntax.CondNot:
        return syntax.CondNot(self.visit(n.children[0]), s)

    def r_cond_elapsed(self, n: Any, s: Span) -> syntax.CondElapsed:
        return syntax.CondElapsed(str(n.children[0].children[0]), self.visit(n.children[1]), s)

    def r_cond_compare(self, n: Any, s: Span) -> syntax.CondCompare:
        return syntax.CondCompare(self.visit(n.children[0]), str(n.children[1].children[0]),
                               self.visit(n.children[2]), s)

    def r_cond_within(self, n: Any, s: Span) -> syntax.CondWithin:
        ref, tol, value = self.kids(n)
        return syntax.CondWithin(ref, tol, value, s)

    def r_cond_ref(self, n: Any, s: Span) -> syntax.Ref:
        parts, subset = [n.children[0]], None
        for child in n.children[1:]:
            if child.data == "subset":
                subset = self._names(child.children[0])
            else:
                parts += self._tail(child)
        return syntax.Ref(tuple(self.ident(t) for t in parts), s, subset)

    @staticmethod
    def _tail(tail: Any) -> list[Any]:
        """The NAME tokens of a left-recursive ``. NAME`` tail, in order."""
        rest = []
        while True:  # (((. a) . b) . c)
            rest.append(tail.children[-1])
            if len(tail.children) == 1:
                return rest[::-1]
            tail = tail.children[0]

    def r_dotted(self, n: Any, s: Span) -> syntax.Ref:
        tokens = [n.children[0]] + self._tail(n.children[1])
        return syntax.Ref(tuple(self.ident(t) for t in tokens), s)

    def _names(self, n: Any) -> tuple[syntax.Ident, ...]:
        return tuple(self.ident(t) for t in n.children)

    def _str(self, tok: Any) -> syntax.Str:
        return syntax.Str(str(tok)[1:-1], self._tok_span(tok))

    def r_number(self, n: Any, s: Span) -> syntax.Number:
        return syntax.Number(str(n.children[0]), s)

    def r_name(self, n: Any, s: Span) -> syntax.Name:
        # `elapsed` is a keyword of conditions and, in an output's expression, the time in
        # the current phase (the checker says where it may be used)
        if str(n.children[0]) != "elapsed":
            self._not_keyword(n.children[0])
        return syntax.Name(str(n.children[0]), s)

    def r_call(self, n: Any, s: Span) -> syntax.Call:
        return syntax.Call(self.ident(n.children[0]), tuple(self.kids(n)[1:]), s)

    def r_vector(self, n: Any, s: Span) -> syntax.Vector:
        return syntax.Vector(tuple(self.kids(n)), s)

    def r_with_unit(self, n: Any, s: Span) -> syntax.WithUnit:
        tok = n.children[1]
        return syntax.WithUnit(self.visit(n.children[0]), str(tok), s, self._tok_span(tok))

    def r_neg(self, n: Any, s: Span) -> syntax.Unary:
        return syntax.Unary("-", self.visit(n.children[0]), s)

    def _binary(self, op: str, n: Any, s: Span) -> syntax.Binary:
        a, b = self.kids(n)
        return syntax.Binary(op, a, b, s)

    def r_add(self, n: Any, s: Span) -> syntax.Binary:
        return self._binary("+", n, s)

    def r_sub(self, n: Any, s: Span) -> syntax.Binary:
        return self._binary("-", n, s)

    def r_mul(self, n: Any, s: Span) -> syntax.Binary:
        return self._binary("*", n, s)

    def r_div(self, n: Any, s: Span) -> syntax.Binary:
        return self._binary("/", n, s)



class UncertaintyRules:
    """The builder's rules of the geometric-uncertainty statements (`uncertain`, `sensor`;
    docs/uncertainty.md), kept apart so that each class stays small. A mixin of
    :class:`_Builder`, whose helpers (``ident``, ``visit``, ``kids``, ...) it uses."""

    file: str

    def r_uncertain(self, n: Any, s: Span) -> syntax.Uncertain:
        ch = n.children
        return syntax.Uncertain(self.ident(ch[0]), self._names(ch[1]),
                                tuple(self.visit(c) for c in ch[2:]), s)

    def r_uncertain_prior(self, n: Any, s: Span) -> syntax.UncertainPrior:
        mean, sigma = self.kids(n)
        return syntax.UncertainPrior("prior", mean, sigma, s)

    def r_uncertain_velocity(self, n: Any, s: Span) -> syntax.UncertainPrior:
        mean, sigma = self.kids(n)
        return syntax.UncertainPrior("velocity", mean, sigma, s)

    def r_uncertain_motion(self, n: Any, s: Span) -> syntax.UncertainMotion:
        drift = self.visit(n.children[1]) if len(n.children) > 1 else None
        return syntax.UncertainMotion(self.ident(n.children[0]), drift, s)

    def r_sensor(self, n: Any, s: Span) -> syntax.Sensor:
        ch = n.children
        return syntax.Sensor(self.ident(ch[0]), self.ident(ch[1]), self.ident(ch[2]),
                             tuple(self.visit(c) for c in ch[3:]), s)

    def _sensor_frame(self, key: str, n: Any, s: Span) -> syntax.Option:
        first = n.meta
        key_span = Span(first.line, first.column, first.line, first.column + len(key),
                        self.file)
        return syntax.Option(key, self.ident(n.children[0]), s, key_span)

    def r_sensor_in(self, n: Any, s: Span) -> syntax.Option:
        return self._sensor_frame("in", n, s)

    def r_sensor_from(self, n: Any, s: Span) -> syntax.Option:
        return self._sensor_frame("from", n, s)

    def r_sensor_setting(self, n: Any, s: Span) -> syntax.Option:
        key = n.children[0].children[0]
        return syntax.Option(str(key), self.visit(n.children[1]), s, self._tok_span(key))


class MotionRules:
    """Motion profiles, acceleration and jerk limits, monitors and rate limits."""

    def r_trapezoid(self, n: Any, s: Span) -> syntax.Profile:
        a, b, v, acc = self.kids(n)
        return syntax.Profile("trapezoid", a, b, v, acc, s)

    def r_trapezoid_by(self, n: Any, s: Span) -> syntax.Profile:
        d, v, acc = self.kids(n)
        return syntax.Profile("trapezoid", None, d, v, acc, s, relative=True)

    def r_waypoints(self, n: Any, s: Span) -> syntax.Profile:
        listed, v, acc = n.children
        points = []
        while True:  # waypoint_list is left-recursive: ((p0, p1), p2)
            points.append(self.visit(listed.children[-1]))
            if getattr(listed.children[0], "data", None) != "waypoint_list":
                points.append(self.visit(listed.children[0]))
                break
            listed = listed.children[0]
        return syntax.Profile("waypoints", None, None, self.visit(v), self.visit(acc), s,
                              points=tuple(points[::-1]))

    def r_acceleration_limit(self, n: Any, s: Span) -> syntax.MotionLimit:
        return syntax.MotionLimit("acceleration", self.ident(n.children[0]),
                                  self.visit(n.children[1]), s)

    def r_jerk_limit(self, n: Any, s: Span) -> syntax.MotionLimit:
        return syntax.MotionLimit("jerk", self.ident(n.children[0]),
                                  self.visit(n.children[1]), s)

    def r_monitor(self, n: Any, s: Span) -> syntax.Monitor:
        return syntax.Monitor(self.ident(n.children[0]), self.visit(n.children[1]), s)

    def r_finish(self, n: Any, s: Span) -> syntax.Finish:
        return syntax.Finish(self.visit(n.children[0]), s)

    def r_rate_limit(self, n: Any, s: Span) -> syntax.RateLimit:
        kind, ref, body = n.children
        if body.data == "bound":
            side, bound = body.children
            return syntax.RateLimit(str(kind.children[0]), self.visit(ref), self.visit(bound),
                                    str(side.children[0]), s)
        return syntax.RateLimit(str(kind.children[0]), self.visit(ref),
                                self.visit(body.children[0]), None, s)
