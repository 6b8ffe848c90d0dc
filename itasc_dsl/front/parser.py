"""Text -> AST. Lark (LALR, positions kept) is used here and nowhere else.

Reading a file into a Source is ``front/reading.py`` (``read_source`` and
``source_from_bytes`` are re-exported here, the front end's entry points).

Reading is defensive: a file that is missing, too large, binary or not UTF-8 becomes a
located :class:`SourceProblem`, and every Lark failure becomes one :class:`SyntaxProblem`
at the offending token. Nothing else escapes.
"""

from __future__ import annotations

import functools
import hashlib
from typing import Any

from ..errors import SpecErrors, SyntaxProblem
from ..resources import cache_dir, cache_disabled, grammar_dir
from . import syntax
from .reading import MAX_SPEC_BYTES, read_source, source_from_bytes  # noqa: F401 - re-exported
from .rules import CollisionRules, ExpressionRules, MotionRules, UncertaintyRules
from .source import Source, Span, text_lines

# Nesting of operators, vectors and `not` inside one statement. Lark's LALR parser is
# iterative, but the AST builder, the checker and `fmt` recurse on the tree (a few Python
# frames per level): without a limit, `1 + 1 + ... + 1` with 2,000 terms or 2,000 `not`s
# escaped as RecursionError (tests/fuzz_regressions/). A real spec nests a handful.
MAX_NESTING = 100


def parse(source: Source) -> syntax.Spec:
    """Parse a spec. Raises :class:`SpecErrors` holding the first syntax error."""
    import lark

    parser = _lark()
    _COMMENTS.clear()
    try:
        tree = parser.parse(source.text)
    except lark.exceptions.UnexpectedInput as e:
        _fail(SyntaxProblem(*_describe(e, source, parser)))
    except RecursionError:
        _fail(SyntaxProblem("expression nested too deeply", Span(1, 1, 1, 2, source.name)))
    comments = list(_COMMENTS)
    _COMMENTS.clear()
    _check_nesting(tree, source.name)
    try:
        return _Builder(source.name, comments, _keywords()).build(tree)
    except SyntaxProblem as e:
        raise SpecErrors([e.diagnostic]) from None


def parse_text(text: str, name: str = "<spec>") -> syntax.Spec:
    return parse(source_from_bytes(text.encode("utf-8"), name))


# ---- Lark -----------------------------------------------------------------------------


# Comments are ignored by the grammar but kept for `fmt`: the lexer hands each one to
# this list, which `parse` empties before and after every parse.
_COMMENTS: list[Any] = []


@functools.cache
def _lark() -> Any:
    import lark

    grammar = (grammar_dir() / "itasc.lark").read_text(encoding="utf-8")
    return lark.Lark(grammar, parser="lalr", propagate_positions=True,
                     maybe_placeholders=False, lexer="contextual",
                     lexer_callbacks={"COMMENT": _COMMENTS.append},
                     cache=_lark_cache(grammar))


def _lark_cache(grammar: str) -> str | bool:
    """Lark's LALR tables, kept in itascc's cache folder (one file per grammar; Lark also
    checks that a file belongs to its grammar, options and version): building them is most
    of a short command's time."""
    if cache_disabled():
        return False
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    digest = hashlib.sha256(grammar.encode("utf-8")).hexdigest()[:16]
    return str(folder / f"lark-{digest}.tables")


@functools.cache
def _keywords() -> frozenset[str]:
    """The grammar's words (`constraint`, `gain`, ...): never names, even where LALR's
    contextual lexer would take them for one."""
    return frozenset(t.pattern.value for t in _lark().terminals
                     if t.pattern.type == "str" and t.pattern.value.isalpha()) - _SOFT_KEYWORDS


# Words that are keywords only right after `->` or `ramp`/`smooth`, where a name cannot
# mean anything else useful; elsewhere they stay free for names (a phase called `hold`).
_SOFT_KEYWORDS = frozenset({"hold", "by"})
# ... and a sensor's settings, keywords only inside a `sensor` statement: common words
# (a chain coordinate `radius`, a constant `rate`) that stay free for names elsewhere
_SOFT_KEYWORDS |= {"radius", "noise", "rate", "latency", "gate"}


def _check_nesting(tree: Any, file: str) -> None:
    """Reject a tree deeper than MAX_NESTING below its statement, without recursing."""
    import lark

    stack = [(child, 0) for child in reversed(tree.children)]
    while stack:
        node, depth = stack.pop()
        if not isinstance(node, lark.Tree):
            continue
        if depth > MAX_NESTING:
            m = node.meta
            line, col = getattr(m, "line", 1), getattr(m, "column", 1)
            _fail(SyntaxProblem(
                f"nested too deeply: more than {MAX_NESTING} levels of operators, vectors "
                "or `not` in one statement; split it with `const`",
                Span(line, col, line, col + 1, file)))
        stack.extend((c, depth + 1) for c in reversed(node.children))


def _fail(error: Exception) -> None:
    raise SpecErrors([error.diagnostic])  # type: ignore[attr-defined]


def _describe(e: Any, source: Source, parser: Any) -> tuple[str, Span]:
    import lark

    patterns = {t.name: t.pattern for t in parser.terminals}

    def show(name: str) -> str:
        friendly = {"NAME": "a name", "NUMBER": "a number", "STRING": 'a quoted "path"',
                    "UNIT": "a unit", "$END": "end of file"}
        if name in friendly:
            return friendly[name]
        pattern = patterns.get(name)
        if pattern is not None and pattern.type == "str":
            return f"`{pattern.value}`"
        return name.lower()

    def expected(names: set[str]) -> str:
        shown = sorted({show(n) for n in names})
        if len(shown) > 10:
            shown = shown[:10] + ["..."]
        return ", ".join(shown)

    if isinstance(e, lark.exceptions.UnexpectedCharacters):
        line, col = e.line, e.column
        char = source.text[e.pos_in_stream] if e.pos_in_stream < len(source.text) else "?"
        what = repr(char) if not char.isprintable() else f"`{char}`"
        msg = f"unexpected character {what}"
        if char == '"':
            line_end = source.text.find("\n", e.pos_in_stream)
            rest = source.text[e.pos_in_stream + 1: line_end if line_end >= 0 else None]
            if '"' not in rest:
                return ("unterminated string: a path ends with `\"` on the same line",
                        Span(line, col, line, col + 1, source.name))
        if e.allowed:
            msg += f"; expected {expected(set(e.allowed))}"
        return msg, Span(line, col, line, col + 1, source.name)
    if isinstance(e, lark.exceptions.UnexpectedEOF):
        lines = text_lines(source.text) or [""]
        line, col = len(lines), len(lines[-1]) + 1
        return (f"unexpected end of file; expected {expected(set(e.expected))}",
                Span(line, col, line, col + 1, source.name))
    if isinstance(e, lark.exceptions.UnexpectedToken):
        tok = e.token
        if tok.type == "$END":
            lines = text_lines(source.text) or [""]
            line, col = len(lines), len(lines[-1]) + 1
            return (f"unexpected end of file; expected {expected(set(e.expected))}",
                    Span(line, col, line, col + 1, source.name))
        span = Span(tok.line, tok.column, tok.end_line or tok.line,
                    tok.end_column or tok.column + 1, source.name)
        # A keyword where a value was due (`const k =` then `const g = 2` on the next
        # line) is read as a name by the contextual lexer, and the error only shows one
        # token later: point at the keyword instead.
        history = getattr(e, "token_history", None) or []
        prev = history[-1] if history else None
        if prev is not None and prev.type == "NAME" and str(prev) in _keywords():
            return (f"`{prev}` is a keyword, not a name here; is something missing before "
                    "it?", Span(prev.line, prev.column, prev.end_line or prev.line,
                                prev.end_column or prev.column + 1, source.name))
        return f"unexpected `{tok}`; expected {expected(set(e.expected))}", span
    line = getattr(e, "line", 1) or 1
    col = getattr(e, "column", 1) or 1
    return "syntax error", Span(line, col, line, col + 1, source.name)


# ---- tree -> AST ------------------------------------------------------------------------


class _Builder(ExpressionRules, UncertaintyRules, MotionRules, CollisionRules):
    """Turns Lark's tree into AST nodes; one method per grammar rule."""

    def __init__(self, file: str, comments: list, keywords: frozenset[str]) -> None:
        self.file = file
        self.keywords = keywords
        self.comments = tuple(syntax.Comment(str(c), self._tok_span(c)) for c in comments)

    def build(self, tree: Any) -> syntax.Spec:
        items = tuple(self.visit(child) for child in tree.children)
        end = items[-1].span if items else Span(1, 1, 1, 1, self.file)
        start = items[0].span if items else end
        return syntax.Spec(items, self.comments, self.file, start.to(end))

    # -- helpers

    def _span(self, meta: Any) -> Span:
        return Span(meta.line, meta.column, meta.end_line, meta.end_column, self.file)

    def _tok_span(self, tok: Any) -> Span:
        end_line = tok.end_line if tok.end_line is not None else tok.line
        end_col = tok.end_column if tok.end_column is not None else tok.column + len(tok)
        return Span(tok.line, tok.column, end_line, end_col, self.file)

    def ident(self, tok: Any) -> syntax.Ident:
        """A NAME token, or a `qname` tree (an imported name `setup.tool`, joined)."""
        if getattr(tok, "data", None) == "qname":
            parts = []
            node = tok
            while getattr(node, "data", None) == "qname":  # left-recursive: ((a . b) . c)
                parts.append(node.children[-1])
                node = node.children[0] if len(node.children) > 1 else None
            for t in parts:
                self._not_keyword(t)
            first, last = self._tok_span(parts[-1]), self._tok_span(parts[0])
            return syntax.Ident(".".join(str(t) for t in reversed(parts)), first.to(last))
        self._not_keyword(tok)
        return syntax.Ident(str(tok), self._tok_span(tok))

    def _not_keyword(self, tok: Any) -> None:
        if str(tok) in self.keywords:
            raise SyntaxProblem(f"`{tok}` is a keyword, not a name here; is something "
                                "missing before it?", self._tok_span(tok))

    def visit(self, node: Any) -> Any:
        import lark

        if isinstance(node, lark.Token):
            return node
        method = getattr(self, "r_" + node.data, None)
        if method is None:  # pragma: no cover - the grammar and this class go together
            raise AssertionError(f"no builder for rule {node.data}")
        return method(node, self._span(node.meta))

    def kids(self, node: Any) -> list[Any]:
        return [self.visit(c) for c in node.children]

    # -- items

    def r_task(self, n: Any, s: Span) -> syntax.Task:
        return syntax.Task(self.ident(n.children[0]), s)

    def r_scene(self, n: Any, s: Span) -> syntax.Scene:
        return syntax.Scene(self._str(n.children[0]), s)

    def r_flag(self, n: Any, s: Span) -> syntax.Flag:
        word = str(n.children[1].children[0])
        return syntax.Flag(self.ident(n.children[0]), word in ("on", "true"), s, word)

    def r_const(self, n: Any, s: Span) -> syntax.Const:
        return syntax.Const(self.ident(n.children[0]), self.visit(n.children[1]), s)

    def r_param(self, n: Any, s: Span) -> syntax.Param:
        return syntax.Param(self.ident(n.children[0]), self.visit(n.children[1]), s)

    def r_robot(self, n: Any, s: Span) -> syntax.Robot:
        rest = list(n.children[2:])
        prefix = None
        if rest and not isinstance(rest[0], str) and rest[0].data == "robot_prefix":
            prefix = self._str(rest.pop(0).children[0])
        body = tuple(self.visit(c) for c in rest[0].children) if rest else ()
        return syntax.Robot(self.ident(n.children[0]), self._str(n.children[1]), body, s,
                            bool(rest), prefix)

    def r_control(self, n: Any, s: Span) -> syntax.Control:
        return syntax.Control(self._names(n.children[0]), s)

    def r_base_type_only(self, n: Any, s: Span) -> syntax.Base:
        return syntax.Base(None, None, s, self.ident(n.children[0]))

    def r_group(self, n: Any, s: Span) -> syntax.Group:
        return syntax.Group(self.ident(n.children[0]), self._names(n.children[1]), s)

    def r_initial(self, n: Any, s: Span) -> syntax.Initial:
        return syntax.Initial(self.ident(n.children[0]), self.visit(n.children[1]), s)

    def r_joint_weight(self, n: Any, s: Span) -> syntax.JointWeight:
        return syntax.JointWeight(self.ident(n.children[0]), self.visit(n.children[1]), s)

    def r_base(self, n: Any, s: Span) -> syntax.Base:
        ch = list(n.children)
        kind = self.ident(ch.pop(0)) if isinstance(ch[0], str) else None
        orient = self.visit(ch[1]) if len(ch) > 1 else None
        return syntax.Base(self.visit(ch[0]), orient, s, kind)

    def r_object(self, n: Any, s: Span) -> syntax.Object:
        ch = list(n.children)
        name = self.ident(ch.pop(0))
        flags = set()
        while ch and not isinstance(ch[0], str) and ch[0].data in ("param_flag", "twist_flag"):
            flags.add(ch.pop(0).data)
        position = self.visit(ch.pop(0))
        orient = self.visit(ch[0]) if ch else None
        return syntax.Object(name, "param_flag" in flags, position, orient, s,
                             has_twist="twist_flag" in flags)

    def r_orientation(self, n: Any, s: Span) -> syntax.Orientation:
        return syntax.Orientation(str(n.children[0].children[0]), self.visit(n.children[1]), s)

    def r_frame(self, n: Any, s: Span) -> syntax.Frame:
        ch = list(n.children)
        name, on = self.ident(ch[0]), self.ident(ch[1])
        part = part_name = position = orient = None
        for c in ch[2:]:
            if c.data == "frame_part":
                part = str(c.children[0].children[0])
                part_name = self.ident(c.children[1])
            elif c.data == "com_part":  # the centre of mass, of a joint group if named
                part = "com"
                part_name = self.ident(c.children[0]) if c.children else None
            elif c.data == "offset":
                for o in c.children:
                    if getattr(o, "data", None) == "orientation":
                        orient = self.visit(o)
                    else:
                        position = self.visit(o)
        return syntax.Frame(name, on, part, part_name, position, orient, s)

    def r_chain(self, n: Any, s: Span) -> syntax.Chain:
        ch = n.children
        coords: tuple = ()
        if len(ch) > 4:
            coords = tuple(self.visit(c) for c in ch[4].children)
        return syntax.Chain(self.ident(ch[0]), self.ident(ch[1]), self.ident(ch[2]),
                         self.ident(ch[3]), coords, s)

    def r_coordinate(self, n: Any, s: Span) -> syntax.Coordinate:
        if len(n.children) == 2:
            return syntax.Coordinate(self.ident(n.children[1]), self.ident(n.children[0]), s)
        return syntax.Coordinate(self.ident(n.children[0]), None, s)

    def r_output(self, n: Any, s: Span) -> syntax.Output:
        name, value = self.ident(n.children[0]), self.visit(n.children[1])
        if isinstance(value, syntax.Name):  # a bare name: an alias, as before expressions
            return syntax.Output(name, syntax.Ref((syntax.Ident(value.name, value.span),),
                                                  value.span), s)
        if isinstance(value, syntax.Ref):
            return syntax.Output(name, value, s)
        return syntax.Output(name, None, s, value)

    def r_index(self, n: Any, s: Span) -> syntax.Index:
        options = tuple(self._option(c) for c in n.children[2:])
        return syntax.Index(self.ident(n.children[0]), self.ident(n.children[1]), options, s)

    def r_synergy(self, n: Any, s: Span) -> syntax.Synergy:
        body = tuple(self._option(c) for c in n.children[2:])
        return syntax.Synergy(self.ident(n.children[0]), self.ident(n.children[1]), body, s)

    def _option(self, n: Any) -> syntax.Option:
        key_tok = n.children[0].children[0]
        return syntax.Option(str(key_tok), self.visit(n.children[1]), self._span(n.meta),
                          self._tok_span(key_tok))

    def r_constraint(self, n: Any, s: Span) -> syntax.Constraint:
        ch = list(n.children)
        name = self.ident(ch.pop(0))
        rate = None
        if getattr(ch[0], "data", None) == "rate_kind":
            rate = str(ch.pop(0).children[0])
        ref, body = self.visit(ch[0]), ch[1]
        options = tuple(self.visit(c) for c in ch[2:])
        if body.data == "equality":
            return syntax.Constraint(name, ref, "equality", self.visit(body.children[0]), None,
                                     options, s, rate=rate)
        if body.data == "bound":
            side, bound = body.children
            return syntax.Constraint(name, ref, "band", None, self.visit(bound), options, s,
                                     side=str(side.children[0]), rate=rate)
        if body.data == "away":
            return syntax.Constraint(name, ref, "band", None, self.visit(body.children[0]),
                                     options, s, rate=rate, away=True)
        return syntax.Constraint(name, ref, "band", None, self.visit(body.children[0]),
                                 options, s, rate=rate)

    def r_constant(self, n: Any, s: Span) -> syntax.Constant:
        return syntax.Constant(self.visit(n.children[0]), s)

    def r_ramp(self, n: Any, s: Span) -> syntax.Ramp:
        a, b, d = self.kids(n)
        return syntax.Ramp("ramp", a, b, d, s)

    def r_smooth(self, n: Any, s: Span) -> syntax.Ramp:
        a, b, d = self.kids(n)
        return syntax.Ramp("smooth", a, b, d, s)

    def r_ramp_by(self, n: Any, s: Span) -> syntax.Ramp:
        b, d = self.kids(n)
        return syntax.Ramp("ramp", None, b, d, s, relative=True)

    def r_smooth_by(self, n: Any, s: Span) -> syntax.Ramp:
        b, d = self.kids(n)
        return syntax.Ramp("smooth", None, b, d, s, relative=True)

    def r_hold(self, n: Any, s: Span) -> syntax.Hold:
        return syntax.Hold(s)

    def _constraint_option(self, key: str, n: Any, s: Span) -> syntax.Option:
        first = n.meta
        key_span = Span(first.line, first.column, first.line, first.column + len(key),
                        self.file)
        child = n.children[0]
        value = self.visit(child) if not hasattr(child, "type") else self.ident(child)
        return syntax.Option(key, value, s, key_span)

    def r_gain(self, n: Any, s: Span) -> syntax.Option:
        return self._constraint_option("gain", n, s)

    def r_priority(self, n: Any, s: Span) -> syntax.Option:
        return self._constraint_option("priority", n, s)

    def r_weight(self, n: Any, s: Span) -> syntax.Option:
        return self._constraint_option("weight", n, s)

    def r_damping(self, n: Any, s: Span) -> syntax.Option:
        return self._constraint_option("damping", n, s)

    def r_guard(self, n: Any, s: Span) -> syntax.Option:
        return self._constraint_option("if", n, s)

    def r_active_while(self, n: Any, s: Span) -> syntax.Option:
        # the value is a condition (fmt and the checker know the `while` key)
        return self._constraint_option("while", n, s)

    def r_limits(self, n: Any, s: Span) -> syntax.Limits:
        return syntax.Limits(tuple(self.kids(n)), s)

    def r_position_limit(self, n: Any, s: Span) -> syntax.PositionLimit:
        return syntax.PositionLimit(self.ident(n.children[0]), self.visit(n.children[1]), s)

    def r_velocity_limit(self, n: Any, s: Span) -> syntax.VelocityLimit:
        return syntax.VelocityLimit(self.ident(n.children[0]), self.visit(n.children[1]), s)

    def r_limit_gain(self, n: Any, s: Span) -> syntax.LimitGain:
        return syntax.LimitGain(self.visit(n.children[0]), s)

    def r_phase(self, n: Any, s: Span) -> syntax.Phase:
        return syntax.Phase(self.ident(n.children[0]), tuple(self.kids(n)[1:]), s)

    def r_activate(self, n: Any, s: Span) -> syntax.Activate:
        return syntax.Activate(tuple(self.ident(q) for q in n.children[0].children), s)

    def r_transition(self, n: Any, s: Span) -> syntax.Transition:
        return syntax.Transition(self.ident(n.children[0]), self.visit(n.children[1]), s)
