"""AST -> canonical text (``itascc fmt``), comments kept.

Each statement is printed on one line in a fixed layout (blocks indented by four spaces),
numbers as the user wrote them. Comments are put back by source line: a comment after code
stays at the end of that statement's line, a comment on a line of its own stays before the
statement that followed it. One blank line survives wherever the source had any.
Formatting formatted text changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from . import syntax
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


def format_spec(spec: syntax.Spec, source: Source) -> str:
    lines: list[_Line] = []
    for item in spec.items:
        _item(item, lines)
    return _weave(lines, spec.comments, source)


# ---- comments and blank lines -----------------------------------------------------------


def _weave(lines: list[_Line], comments: tuple[syntax.Comment, ...], source: Source) -> str:
    src = text_lines(source.text)

    def blank_before(line: int) -> bool:
        return line >= 2 and line - 2 < len(src) and not src[line - 2].strip()

    leading: dict[int, list[syntax.Comment]] = {}
    tail: list[syntax.Comment] = []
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


def _item(item: syntax.Item, lines: list[_Line]) -> None:
    if isinstance(item, syntax.Task):
        _add(lines, f"task {item.name.name}", item)
    elif isinstance(item, syntax.Import):
        _add(lines, f'import "{item.path.value}" as {item.alias.name}', item)
    elif isinstance(item, syntax.Scene):
        _add(lines, f'scene "{item.path.value}"', item)
    elif isinstance(item, syntax.Flag):
        _add(lines, f"flag {item.name.name} = {item.value_text}", item)
    elif isinstance(item, syntax.Const):
        _add(lines, f"const {item.name.name} = {expr(item.value)}", item)
    elif isinstance(item, syntax.Param):
        _add(lines, f"param {item.name.name} = {expr(item.value)}", item)
    elif isinstance(item, syntax.Robot):
        head = f'robot {item.name.name} from "{item.path.value}"'
        if item.prefix is not None:
            head += f' prefix "{item.prefix.value}"'
        if not item.has_body:
            _add(lines, head, item)
        else:
            _block(lines, head, item, [(_robot_stmt(s), s) for s in item.body])
    elif isinstance(item, syntax.Object):
        text = f"object {item.name.name}{' param' if item.is_param else ''}" \
               f"{' twist' if item.has_twist else ''} at " \
               f"{expr(item.position)}{_orientation(item.orientation)}"
        _add(lines, text, item)
    elif isinstance(item, syntax.Frame):
        text = f"frame {item.name.name} on {item.on.name}"
        if item.part is not None and item.part_name is not None:
            text += f" {item.part} {item.part_name.name}"
        elif item.part == "com":
            text += " com"
        if item.position is not None:
            text += f" at {expr(item.position)}"
        _add(lines, text + _orientation(item.orientation), item)
    elif isinstance(item, syntax.Chain):
        text = f"chain {item.name.name}: {item.chain_type.name} {item.source.name} -> " \
               f"{item.target.name}"
        if item.coordinates:
            coords = ", ".join(f"{c.motion.name} {c.name.name}" if c.motion else c.name.name
                               for c in item.coordinates)
            text += f" ({coords})"
        _add(lines, text, item)
    elif isinstance(item, syntax.Output):
        value = item.ref.text if item.ref is not None else expr(item.value)  # type: ignore
        _add(lines, f"output {item.name.name} = {value}", item)
    elif isinstance(item, syntax.Index):
        opts = "".join(f" {o.key} {_option_value(o)}" for o in item.options)
        _add(lines, f"index {item.name.name}: {item.kind.name}{opts}", item)
    elif isinstance(item, syntax.Synergy):
        _block(lines, f"synergy {item.name.name} on {item.group.name}", item,
               [(f"{o.key} {_option_value(o)}", o) for o in item.body])
    elif isinstance(item, syntax.Constraint):
        if item.kind == "equality":
            assert item.target is not None
            body = f"-> {_target(item.target)}"
        else:
            assert item.band is not None
            body = f"{item.side} {expr(item.band)}" if item.side else f"in {expr(item.band)}"
            if item.away:
                body = f"away from limits by {expr(item.band)}"
        opts = "".join(f" {o.key} {_option_value(o)}" for o in item.options)
        rate = f"{item.rate} " if item.rate else ""
        _add(lines, f"constraint {item.name.name}: {rate}{item.ref.text} {body}{opts}", item)
    elif isinstance(item, syntax.Limits):
        _block(lines, "limits", item, [(_limit_stmt(s), s) for s in item.body])
    elif isinstance(item, syntax.Phase):
        body = []
        for s in item.body:
            if isinstance(s, syntax.Activate):
                body.append((f"activate {', '.join(n.name for n in s.names)}", s))
            elif isinstance(s, syntax.Finish):
                body.append((f"finish when {condition(s.condition)}", s))
            else:
                body.append((f"next {s.target.name} when {condition(s.condition)}", s))
        _block(lines, f"phase {item.name.name}", item, body)
    elif isinstance(item, syntax.Monitor):
        _add(lines, f"monitor {item.name.name}: {condition(item.condition)}", item)
    elif isinstance(item, syntax.Uncertain):
        coords = ", ".join(c.name for c in item.coordinates)
        _block(lines, f"uncertain {item.name.name}: {coords}", item,
               [(_uncertain_stmt(s), s) for s in item.body])
    elif isinstance(item, syntax.Sensor):
        opts = "".join(f" {o.key} {_option_value(o)}" for o in item.options)
        _add(lines, f"sensor {item.name.name}: {item.kind.name} of {item.target.name}{opts}",
             item)
    else:  # pragma: no cover - every item type is handled above
        raise AssertionError(type(item))


def _robot_stmt(s: syntax.RobotStmt) -> str:
    if isinstance(s, syntax.Group):
        return f"group {s.name.name} = {', '.join(j.name for j in s.joints)}"
    if isinstance(s, syntax.Initial):
        return f"initial {s.target.name} = {expr(s.value)}"
    if isinstance(s, syntax.JointWeight):
        return f"weight {s.target.name} = {expr(s.value)}"
    if isinstance(s, syntax.Control):
        return f"control {', '.join(j.name for j in s.names)}"
    kind = f" {s.kind.name}" if s.kind is not None else ""
    if s.position is None:
        return f"base{kind}"
    return f"base{kind} at {expr(s.position)}{_orientation(s.orientation)}"


def _uncertain_stmt(s: syntax.UncertainStmt) -> str:
    if isinstance(s, syntax.UncertainPrior):
        return f"{s.kind} {expr(s.mean)} sigma {expr(s.sigma)}"
    drift = f" drift {expr(s.drift)}" if s.drift is not None else ""
    return f"motion {s.kind.name}{drift}"


def _limit_stmt(s: syntax.LimitStmt) -> str:
    if isinstance(s, syntax.PositionLimit):
        return f"position {s.joint.name} in {expr(s.value)}"
    if isinstance(s, syntax.VelocityLimit):
        return f"velocity {s.joint.name} <= {expr(s.value)}"
    if isinstance(s, syntax.RateLimit):
        body = f"{s.side} {expr(s.band)}" if s.side else f"in {expr(s.band)}"
        return f"{s.rate} {s.ref.text} {body}"
    if isinstance(s, syntax.MotionLimit):
        return f"{s.kind} {s.joint.name} <= {expr(s.value)}"
    return f"gain {expr(s.value)}"


def _orientation(o: syntax.Orientation | None) -> str:
    return "" if o is None else f" {o.kind} {expr(o.value)}"


def _option_value(o: syntax.Option) -> str:
    if o.key == "while":  # a condition
        return condition(o.value)  # type: ignore[arg-type]
    return o.value.name if isinstance(o.value, syntax.Ident) else expr(o.value)


def _target(t: syntax.Target) -> str:
    if isinstance(t, syntax.Constant):
        return expr(t.value)
    if isinstance(t, syntax.Hold):
        return "hold"
    if isinstance(t, syntax.Profile):
        limits = f"speed {expr(t.speed)} acceleration {expr(t.acceleration)}"
        if t.profile == "waypoints":
            return f"waypoints {', '.join(expr(p) for p in t.points)} {limits}"
        if t.relative or t.start is None:
            return f"trapezoid by {expr(t.end)} {limits}"  # type: ignore[arg-type]
        return f"trapezoid {expr(t.start)} to {expr(t.end)} {limits}"  # type: ignore
    if t.relative or t.start is None:
        return f"{t.profile} by {expr(t.end)} over {expr(t.duration)}"
    return f"{t.profile} {expr(t.start)} to {expr(t.end)} over {expr(t.duration)}"


# ---- expressions and conditions -------------------------------------------------------------


def expr(e: syntax.Expr, prec: int = 0) -> str:
    """Text of an expression with the parentheses its tree needs and no others."""
    if isinstance(e, syntax.Number):
        return e.text
    if isinstance(e, syntax.Name):
        return e.name
    if isinstance(e, syntax.Ref):
        return e.text
    if isinstance(e, syntax.Vector):
        return "[" + ", ".join(expr(x) for x in e.items) + "]"
    if isinstance(e, syntax.Call):
        return f"{e.function.name}(" + ", ".join(expr(x) for x in e.args) + ")"
    if isinstance(e, syntax.WithUnit):
        return f"{expr(e.value, 4)} {e.unit}"
    if isinstance(e, syntax.Unary):
        text = f"-{expr(e.operand, 3)}"
        return f"({text})" if prec > 3 else text
    p = _PREC[e.op]
    text = f"{expr(e.left, p)} {e.op} {expr(e.right, p + 1)}"
    return f"({text})" if prec > p else text


def condition(c: syntax.Condition, prec: int = 0) -> str:
    if isinstance(c, syntax.CondBinary):
        p = 1 if c.op == "or" else 2
        text = f"{condition(c.left, p)} {c.op} {condition(c.right, p + 1)}"
        return f"({text})" if prec > p else text
    if isinstance(c, syntax.CondNot):
        return f"not {condition(c.operand, 3)}"
    if isinstance(c, syntax.CondElapsed):
        return f"elapsed {c.op} {expr(c.value)}"
    if isinstance(c, syntax.CondCompare):
        return f"{c.ref.text} {c.op} {expr(c.value)}"
    if isinstance(c, syntax.CondRate):
        if c.tolerance is not None:
            return f"rate {c.ref.text} within {expr(c.tolerance)} of {expr(c.value)}"
        return f"{c.kind} {c.ref.text} {c.op} {expr(c.value)}"
    if isinstance(c, syntax.CondMonitor):
        return c.name.name
    return f"{c.ref.text} within {expr(c.tolerance)} of {expr(c.value)}"
