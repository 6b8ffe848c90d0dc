"""Metrics and success conditions: small expressions over one run's trace.

    lift_max_m: max(glass.z[lift] - first(glass.z[lift]))
    success: [reached(lift), lift_max_m >= 0.08, abs(last(grasp.r)) < 0.02]

Names are the trace's columns (``t``, outputs by spec name such as ``grasp.r``,
``q.<joint>``, ``qdot.<joint>``, ``<body>.x|y|z`` of the free bodies in MuJoCo), the
string columns ``phase`` and ``status``, the run's summary numbers (``final_phase``,
``steps``, ``duration``, ``joint_limit_violations``, ``joint_limit_max_excess_rad``,
``reached_final_phase``, ``no_limit_violation``), its inputs (``pose.glass.x``) and the
metrics defined before. ``column[phase]`` keeps the rows of a phase, ``column[~phase]``
the others, ``column[a | b]`` several. Functions: ``first``, ``last``, ``min``, ``max``,
``mean``, ``sum``, ``count``, ``any``, ``all`` (of a column; NaN for an empty one, 0 for
``sum`` and ``count``), ``abs``, ``sqrt``, ``hypot``, ``reached(phase)`` and
``start(phase)`` (the phase's start time, NaN if never reached). Arithmetic, comparisons,
``and``, ``or``, ``not``. A condition that is NaN (a phase never reached) does not hold.

Expressions are Python syntax read with :mod:`ast`, but only the constructs above are
accepted; nothing is ever passed to ``eval``.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ...errors import UsageError
from ...front.diagnostics import did_you_mean

__all__ = ["Expression", "RunData", "compile_expression", "evaluate", "holds", "worst_side"]

_REDUCE = {
    "first": lambda a: float(a[0]) if a.size else math.nan,
    "last": lambda a: float(a[-1]) if a.size else math.nan,
    "min": lambda a: float(np.min(a)) if a.size else math.nan,
    "max": lambda a: float(np.max(a)) if a.size else math.nan,
    "mean": lambda a: float(np.mean(a)) if a.size else math.nan,
    "sum": lambda a: float(np.sum(a)),
    "count": lambda a: float(np.count_nonzero(a)),
    "any": lambda a: bool(np.any(a)) if a.size else math.nan,
    "all": lambda a: bool(np.all(a)) if a.size else math.nan,
}
_ELEMENTWISE = {"abs": (1, np.abs), "sqrt": (1, np.sqrt), "hypot": (2, np.hypot)}
_PHASE_FUNCS = ("reached", "start")
FUNCTIONS = tuple(_REDUCE) + tuple(_ELEMENTWISE) + _PHASE_FUNCS

_BIN = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.Pow: operator.pow, ast.Mod: operator.mod}
_CMP = {ast.Lt: operator.lt, ast.LtE: operator.le, ast.Gt: operator.gt,
        ast.GtE: operator.ge, ast.Eq: operator.eq, ast.NotEq: operator.ne}


@dataclass(frozen=True)
class Expression:
    """A checked expression: its text, what it is (``metric lift_max_m``) and its tree."""

    text: str
    what: str
    tree: ast.Expression


@dataclass(frozen=True)
class RunData:
    """What an expression can read of one run (n control steps)."""

    columns: Mapping[str, np.ndarray]  # name -> (n,) float
    phase: np.ndarray  # (n,) phase names
    status: np.ndarray  # (n,) status names
    phases: Sequence[str]  # the controller's phases, in order
    scalars: Mapping[str, float | str | bool]  # summary numbers, inputs, earlier metrics


def _dotted(node: ast.AST) -> str | None:
    """``glass.z`` from the tree of ``glass.z`` (a name, or attributes of a name)."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return None if head is None else f"{head}.{node.attr}"
    return None


def _phase_names(node: ast.AST, what: str, text: str) -> None:
    """A phase selector: a name, ``~name``, or ``a | b``."""
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.BitOr):
        _phase_names(node.left, what, text)
        _phase_names(node.right, what, text)
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Invert):
        _phase_names(node.operand, what, text)
    elif not isinstance(node, ast.Name):
        raise UsageError(f"{what}: `{ast.unparse(node)}` in `{text}` is not a phase; select "
                         "rows with column[phase], column[~phase] or column[a | b]")


def compile_expression(text: str, what: str) -> Expression:
    """Parse and check ``text``; raises ``UsageError`` naming ``what`` on a mistake."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise UsageError(f"{what}: cannot read `{text}` (column {e.offset}: "
                         f"{e.msg})") from None

    def visit(node: ast.AST) -> None:
        if isinstance(node, (ast.Name, ast.Attribute)):
            if _dotted(node) is None:
                raise UsageError(f"{what}: `{ast.unparse(node)}` is not a name")
            return
        if isinstance(node, ast.Constant):
            if not isinstance(node.value, (int, float, str, bool)):
                raise UsageError(f"{what}: the constant `{ast.unparse(node)}` is not allowed")
            return
        if isinstance(node, ast.Call):
            name = node.func.id if isinstance(node.func, ast.Name) else None
            if name not in FUNCTIONS or node.keywords:
                raise UsageError(f"{what}: unknown function `{ast.unparse(node.func)}`"
                                 + did_you_mean(str(name), FUNCTIONS))
            want = 2 if name == "hypot" else 1
            if len(node.args) != want:
                raise UsageError(f"{what}: {name}() takes {want} argument"
                                 f"{'s' if want > 1 else ''}, got {len(node.args)}")
            if name in _PHASE_FUNCS:
                if not isinstance(node.args[0], ast.Name):
                    raise UsageError(f"{what}: {name}() takes a phase name")
                return
            for a in node.args:
                visit(a)
            return
        if isinstance(node, ast.Subscript):
            visit(node.value)
            _phase_names(node.slice, what, text)
            return
        if isinstance(node, ast.BinOp) and type(node.op) in _BIN:
            visit(node.left)
            visit(node.right)
            return
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd, ast.Not)):
            visit(node.operand)
            return
        if isinstance(node, ast.Compare) and all(type(o) in _CMP for o in node.ops):
            visit(node.left)
            for c in node.comparators:
                visit(c)
            return
        if isinstance(node, ast.BoolOp):
            for v in node.values:
                visit(v)
            return
        raise UsageError(f"{what}: `{ast.unparse(node)}` is not allowed in an expression "
                         "(names, numbers, + - * / ** %, comparisons, and/or/not, "
                         f"column[phase] and the functions {', '.join(FUNCTIONS)})")

    visit(tree.body)
    return Expression(text, what, tree)


def evaluate(expr: Expression, run: RunData):
    """The value of ``expr`` for ``run``: a float, a bool or a str, or an (n,) array.
    Raises ``UsageError`` for an unknown name or phase (with suggestions)."""
    phases = list(run.phases)

    def phase_mask(node: ast.AST) -> np.ndarray:
        if isinstance(node, ast.BinOp):
            return phase_mask(node.left) | phase_mask(node.right)
        if isinstance(node, ast.UnaryOp):
            return ~phase_mask(node.operand)
        assert isinstance(node, ast.Name)
        check_phase(node.id)
        return run.phase == node.id

    def check_phase(name: str) -> None:
        if name not in phases:
            raise UsageError(f"{expr.what}: no phase `{name}`" + did_you_mean(name, phases))

    def value(node: ast.AST):
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, (ast.Name, ast.Attribute)):
            name = _dotted(node)
            if name in run.scalars:
                return run.scalars[name]
            if name in run.columns:
                return np.asarray(run.columns[name], dtype=float)
            if name == "phase":
                return run.phase
            if name == "status":
                return run.status
            raise UsageError(f"{expr.what}: no column, summary number or metric `{name}`"
                             + did_you_mean(str(name), list(run.columns) + list(run.scalars)
                                            + ["phase", "status"]))
        if isinstance(node, ast.Call):
            name = node.func.id  # type: ignore[attr-defined]
            if name in _PHASE_FUNCS:
                ph = node.args[0].id  # type: ignore[attr-defined]
                check_phase(ph)
                rows = np.nonzero(run.phase == ph)[0]
                if name == "reached":
                    return bool(rows.size)
                t = run.columns.get("t")
                return float(t[rows[0]]) if rows.size and t is not None else math.nan
            args = [value(a) for a in node.args]
            if name in _REDUCE:
                a = np.atleast_1d(np.asarray(args[0]))
                if a.dtype == object:
                    raise UsageError(f"{expr.what}: {name}() of a text column; compare it "
                                     "first (count(status == \"relaxed\"))")
                return _REDUCE[name](a)
            with np.errstate(all="ignore"):
                out = _ELEMENTWISE[name][1](*(np.asarray(a, dtype=float) for a in args))
            return float(out) if np.ndim(out) == 0 else out
        if isinstance(node, ast.Subscript):
            base = value(node.value)
            if np.ndim(base) != 1 or len(base) != len(run.phase):
                raise UsageError(f"{expr.what}: `{ast.unparse(node.value)}` is not a column: "
                                 "only columns have rows to select")
            return np.asarray(base)[phase_mask(node.slice)]
        if isinstance(node, ast.BinOp):
            with np.errstate(all="ignore"):
                try:
                    return _scalar(_BIN[type(node.op)](_num(value(node.left)),
                                                       _num(value(node.right))))
                except ZeroDivisionError:
                    return math.nan
        if isinstance(node, ast.UnaryOp):
            v = value(node.operand)
            if isinstance(node.op, ast.Not):
                return not _truth(v)
            return _scalar(-_num(v) if isinstance(node.op, ast.USub) else _num(v))
        if isinstance(node, ast.Compare):
            left = value(node.left)
            result = True
            for op, comp in zip(node.ops, node.comparators, strict=True):
                right = value(comp)
                with np.errstate(invalid="ignore"):
                    r = _CMP[type(op)](left, right)
                if np.ndim(r):
                    result = r if result is True else result & r
                else:
                    result = result and bool(r)
                left = right
            return result
        if isinstance(node, ast.BoolOp):
            vals = [_truth(value(v)) for v in node.values]
            return all(vals) if isinstance(node.op, ast.And) else any(vals)
        raise AssertionError(ast.dump(node))  # compile_expression let it through

    return value(expr.tree.body)


def _num(v):
    if isinstance(v, str):
        raise UsageError(f"text `{v}` used as a number")
    if isinstance(v, np.ndarray) and v.dtype == object:
        raise UsageError("a text column (phase, status) used as a number")
    return float(v) if isinstance(v, bool) else v


def _scalar(v):
    return float(v) if np.ndim(v) == 0 else v


def _truth(v) -> bool:
    """A condition's truth: NaN and arrays do not hold unless every element does."""
    if isinstance(v, np.ndarray):
        return bool(v.size) and bool(np.all(v))
    if isinstance(v, float) and math.isnan(v):
        return False
    return bool(v)


def holds(expr: Expression, run: RunData) -> bool:
    """Whether a success condition holds for ``run`` (NaN: no)."""
    return _truth(evaluate(expr, run))


def worst_side(conditions: Sequence[Expression]) -> dict[str, str]:
    """Which end of a summary number is the bad one, read from the conditions that bound
    it: ``lift_max_m >= 0.08`` makes small values bad ("low"), ``r_end_m < 0.02`` large
    ones ("high")."""
    out: dict[str, str] = {}
    for c in conditions:
        node = c.tree.body
        if not (isinstance(node, ast.Compare) and len(node.ops) == 1):
            continue
        left, right, op = node.left, node.comparators[0], type(node.ops[0])
        if _dotted(left) is not None and isinstance(right, ast.Constant):
            name, flip = _dotted(left), False
        elif _dotted(right) is not None and isinstance(left, ast.Constant):
            name, flip = _dotted(right), True
        else:
            continue
        if op in (ast.Gt, ast.GtE):
            out[str(name)] = "high" if flip else "low"
        elif op in (ast.Lt, ast.LtE):
            out[str(name)] = "low" if flip else "high"
    return out
