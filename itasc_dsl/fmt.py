"""AST -> canonical text (``itascc fmt``), comments kept.

Each statement is printed on one line in a fixed layout (blocks indented by four spaces),
numbers as the user wrote them. Comments are put back by source line: a comment after code
stays at the end of that statement's line, a comment on a line of its own stays before the
statement that followed it. One blank line survives wherever the source had any.
Formatting formatted text changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from . import ast
from .source import Source, text_lines

INDENT = "    "

_PREC = {"+": 1, "-": 1, "*": 2, "/": 2}


@dataclass
class _Line:
    text: str
    first: int  # source lines this output line stands for
    last: int
    depth: int
    trailing: list[str] = field(default_factory=list)
    closing: bool = False  # a block's closing brace


def format_spec(spec: ast.Spec, source: Source) -> str:
    lines: list[_Line] = []
    for item in spec.items:
        _item(item, lines)
    return _weave(lines, spec.comments, source)


# ---- comments and blank lines -----------------------------------------------------------


def _weave(lines: list[_Line], comments: tuple[ast.Comment, ...], source: Source) -> str:
    src = text_lines(source.text)

    def blank_before(line: int) -> bool:
        return line >= 2 and line - 2 < len(src) and not src[line - 2].strip()

    leading: dict[int, list[ast.Comment]] = {}
    tail: list[ast.Comment] = []
    for c in comments:
        code_before = src[c.span.line - 1][: c.span.column - 1].strip() if c.span.line <= len(
            src) else ""
        owner = None
        if code_before:
            owner = max((i for i, ln in enumerate(lines) if ln.first <= c.span.line <= ln.last),
                        default=None, key=lambda i: (lines[i].first, i))
        if owner is not None:
            lines[owner].trailing.append(c.text.rstrip())
            continue
        nxt = next((i for i, ln in enumerate(lines) if ln.first > c.span.line
                    or (ln.first <= c.span.line <= ln.last and not ln.closing)), None)
        if nxt is None:
            tail.append(c)
        else:
            leading.setdefault(nxt, []).append(c)

    out: list[str] = []
    prev_depth_open = True  # at the start of the file or of a block: no blank line

    def emit(text: str, first_line: int, depth: int, closing: bool = False) -> None:
        nonlocal prev_depth_open
        if out and not prev_depth_open and not closing and blank_before(first_line):
            if out[-1] != "":
                out.append("")
        out.append(text)
        prev_depth_open = text.endswith("{")

    for i, ln in enumerate(lines):
        for c in leading.get(i, []):
            depth = ln.depth + (1 if ln.closing else 0)
            emit(INDENT * depth + c.text.rstrip(), c.span.line, depth)
        text = INDENT * ln.depth + ln.text
        if ln.trailing:
            text += "  " + " ".join(ln.trailing)
        emit(text, ln.first, ln.depth, ln.closing)
    for c in tail:
        emit(c.text.rstrip(), c.span.line, 0)
    return "\n".join(out) + "\n" if out else ""


# ---- statements -----------------------------------------------------------------------------


def _add(lines: list[_Line], text: str, node: object, depth: int = 0) -> None:
    span = node.span  # type: ignore[attr-defined]
    lines.append(_Line(text, span.line, span.end_line, depth))


def _block(lines: list[_Line], head: str, node: object, body: list[tuple[str, object]]) -> None:
    span = node.span  # type: ignore[attr-defined]
    lines.append(_Line(head + " {", span.line, span.line, 0))
    for text, stmt in body:
        _add(lines, text, stmt, 1)
    lines.append(_Line("}", span.end_line, span.end_line, 0, closing=True))


def _item(item: ast.Item, lines: list[_Line]) -> None:
    if isinstance(item, ast.Task):
        _add(lines, f"task {item.name.name}", item)
    elif isinstance(item, ast.Scene):
        _add(lines, f'scene "{item.path.value}"', item)
    elif isinstance(item, ast.Flag):
        _add(lines, f"flag {item.name.name} = {item.value_text}", item)
    elif isinstance(item, ast.Const):
        _add(lines, f"const {item.name.name} = {expr(item.value)}", item)
    elif isinstance(item, ast.Param):
        _add(lines, f"param {item.name.name} = {expr(item.value)}", item)
    elif isinstance(item, ast.Robot):
        head = f'robot {item.name.name} from "{item.path.value}"'
        if not item.has_body:
            _add(lines, head, item)
        else:
            _block(lines, head, item, [(_robot_stmt(s), s) for s in item.body])
    elif isinstance(item, ast.Object):
        text = f"object {item.name.name}{' param' if item.is_param else ''} at " \
               f"{expr(item.position)}{_orientation(item.orientation)}"
        _add(lines, text, item)
    elif isinstance(item, ast.Frame):
        text = f"frame {item.name.name} on {item.on.name}"
        if item.part is not None and item.part_name is not None:
            text += f" {item.part} {item.part_name.name}"
        if item.position is not None:
            text += f" at {expr(item.position)}"
        _add(lines, text + _orientation(item.orientation), item)
    elif isinstance(item, ast.Chain):
        text = f"chain {item.name.name}: {item.chain_type.name} {item.source.name} -> " \
               f"{item.target.name}"
        if item.coordinates:
            coords = ", ".join(f"{c.motion.name} {c.name.name}" if c.motion else c.name.name
                               for c in item.coordinates)
            text += f" ({coords})"
        _add(lines, text, item)
    elif isinstance(item, ast.Output):
        _add(lines, f"output {item.name.name} = {item.ref.text}", item)
    elif isinstance(item, ast.Index):
        opts = "".join(f" {o.key} {_option_value(o)}" for o in item.options)
        _add(lines, f"index {item.name.name}: {item.kind.name}{opts}", item)
    elif isinstance(item, ast.Synergy):
        _block(lines, f"synergy {item.name.name} on {item.group.name}", item,
               [(f"{o.key} {_option_value(o)}", o) for o in item.body])
    elif isinstance(item, ast.Constraint):
        if item.kind == "equality":
            assert item.target is not None
            body = f"-> {_target(item.target)}"
        else:
            assert item.band is not None
            body = f"in {expr(item.band)}"
        opts = "".join(f" {o.key} {_option_value(o)}" for o in item.options)
        _add(lines, f"constraint {item.name.name}: {item.ref.text} {body}{opts}", item)
    elif isinstance(item, ast.Limits):
        _block(lines, "limits", item, [(_limit_stmt(s), s) for s in item.body])
    elif isinstance(item, ast.Phase):
        body = []
        for s in item.body:
            if isinstance(s, ast.Activate):
                body.append((f"activate {', '.join(n.name for n in s.names)}", s))
            else:
                body.append((f"next {s.target.name} when {condition(s.condition)}", s))
        _block(lines, f"phase {item.name.name}", item, body)
    else:  # pragma: no cover - every item type is handled above
        raise AssertionError(type(item))


def _robot_stmt(s: ast.RobotStmt) -> str:
    if isinstance(s, ast.Group):
        return f"group {s.name.name} = {', '.join(j.name for j in s.joints)}"
    if isinstance(s, ast.Initial):
        return f"initial {s.target.name} = {expr(s.value)}"
    if isinstance(s, ast.JointWeight):
        return f"weight {s.target.name} = {expr(s.value)}"
    return f"base at {expr(s.position)}{_orientation(s.orientation)}"


def _limit_stmt(s: ast.LimitStmt) -> str:
    if isinstance(s, ast.PositionLimit):
        return f"position {s.joint.name} in {expr(s.value)}"
    if isinstance(s, ast.VelocityLimit):
        return f"velocity {s.joint.name} <= {expr(s.value)}"
    return f"gain {expr(s.value)}"


def _orientation(o: ast.Orientation | None) -> str:
    return "" if o is None else f" {o.kind} {expr(o.value)}"


def _option_value(o: ast.Option) -> str:
    return o.value.name if isinstance(o.value, ast.Ident) else expr(o.value)


def _target(t: ast.Target) -> str:
    if isinstance(t, ast.Constant):
        return expr(t.value)
    if isinstance(t, ast.Hold):
        return "hold"
    if t.relative or t.start is None:
        return f"{t.profile} by {expr(t.end)} over {expr(t.duration)}"
    return f"{t.profile} {expr(t.start)} to {expr(t.end)} over {expr(t.duration)}"


# ---- expressions and conditions -------------------------------------------------------------


def expr(e: ast.Expr, prec: int = 0) -> str:
    """Text of an expression with the parentheses its tree needs and no others."""
    if isinstance(e, ast.Number):
        return e.text
    if isinstance(e, ast.Name):
        return e.name
    if isinstance(e, ast.Vector):
        return "[" + ", ".join(expr(x) for x in e.items) + "]"
    if isinstance(e, ast.Call):
        return f"{e.function.name}(" + ", ".join(expr(x) for x in e.args) + ")"
    if isinstance(e, ast.WithUnit):
        return f"{expr(e.value, 4)} {e.unit}"
    if isinstance(e, ast.Unary):
        text = f"-{expr(e.operand, 3)}"
        return f"({text})" if prec > 3 else text
    p = _PREC[e.op]
    text = f"{expr(e.left, p)} {e.op} {expr(e.right, p + 1)}"
    return f"({text})" if prec > p else text


def condition(c: ast.Condition, prec: int = 0) -> str:
    if isinstance(c, ast.CondBinary):
        p = 1 if c.op == "or" else 2
        text = f"{condition(c.left, p)} {c.op} {condition(c.right, p + 1)}"
        return f"({text})" if prec > p else text
    if isinstance(c, ast.CondNot):
        return f"not {condition(c.operand, 3)}"
    if isinstance(c, ast.CondElapsed):
        return f"elapsed {c.op} {expr(c.value)}"
    if isinstance(c, ast.CondCompare):
        return f"{c.ref.text} {c.op} {expr(c.value)}"
    return f"{c.ref.text} within {expr(c.tolerance)} of {expr(c.value)}"
