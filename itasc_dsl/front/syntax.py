"""Surface syntax of a spec: what the user wrote, with a span on every node, no meaning.

The parser builds these; the checker (``check.py``) turns them into the IR. Numbers keep
the text the user wrote, so ``itascc fmt`` reprints them unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

from .source import Span

# ---- leaves and expressions ---------------------------------------------------------


@dataclass(frozen=True)
class Ident:
    name: str
    span: Span


@dataclass(frozen=True)
class Str:
    value: str
    span: Span


@dataclass(frozen=True)
class Number:
    text: str
    span: Span

    @property
    def value(self) -> float:
        return float(self.text)


@dataclass(frozen=True)
class Name:
    name: str
    span: Span


@dataclass(frozen=True)
class Call:
    function: Ident
    args: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True)
class Unary:
    op: str  # "-"
    operand: Expr
    span: Span


@dataclass(frozen=True)
class Binary:
    op: str  # "+" "-" "*" "/"
    left: Expr
    right: Expr
    span: Span


@dataclass(frozen=True)
class Vector:
    items: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True)
class WithUnit:
    value: Expr
    unit: str  # as written: "deg", "m", "rad/s", "1/s", ...
    span: Span
    unit_span: Span


@dataclass(frozen=True)
class Ref:
    """A dotted reference to an output: ``grasp.r``, ``q.arm_j1``, ``i_z``, or some
    coordinates of a chain, ``place.(x, y, z)`` (``subset``). In an expression (an
    ``output`` statement's) a dotted name is a Ref too."""

    parts: tuple[Ident, ...]
    span: Span
    subset: tuple[Ident, ...] | None = None

    @property
    def text(self) -> str:
        head = ".".join(p.name for p in self.parts)
        if self.subset is None:
            return head
        return f"{head}.({', '.join(s.name for s in self.subset)})"


Expr = Union[Number, Name, Call, Unary, Binary, Vector, WithUnit, Ref]


@dataclass(frozen=True)
class Comment:
    text: str  # including the leading '#'
    span: Span


# ---- declarations --------------------------------------------------------------------


@dataclass(frozen=True)
class Task:
    name: Ident
    span: Span


@dataclass(frozen=True)
class Import:
    """``import "PATH" as NAME``: the declarations and constraints of another spec, their
    names prefixed ``NAME.`` (``front/imports.py``)."""

    path: Str
    alias: Ident
    span: Span


@dataclass(frozen=True)
class Flag:
    name: Ident
    value: bool
    span: Span
    value_text: str = "on"


@dataclass(frozen=True)
class Const:
    name: Ident
    value: Expr
    span: Span


@dataclass(frozen=True)
class Param:
    name: Ident
    value: Expr
    span: Span


@dataclass(frozen=True)
class Orientation:
    kind: str  # "rpy" | "quat"
    value: Expr
    span: Span


@dataclass(frozen=True)
class Group:
    name: Ident
    joints: tuple[Ident, ...]
    span: Span


@dataclass(frozen=True)
class Initial:
    target: Ident  # a joint or a group
    value: Expr
    span: Span


@dataclass(frozen=True)
class JointWeight:
    target: Ident  # a joint or a group
    value: Expr
    span: Span


@dataclass(frozen=True)
class Base:
    position: Expr | None  # None: `base TYPE` alone
    orientation: Orientation | None
    span: Span
    kind: Ident | None = None  # fixed, planar, diff_drive, free; None: fixed


@dataclass(frozen=True)
class Control:
    """`control NAMES`: the joints or groups the controller moves; the rest are locked."""

    names: tuple[Ident, ...]
    span: Span


RobotStmt = Union[Group, Initial, JointWeight, Base, Control]


@dataclass(frozen=True)
class Robot:
    name: Ident
    path: Str
    body: tuple[RobotStmt, ...]
    span: Span
    has_body: bool = False
    prefix: Str | None = None  # `prefix "left_"`: before every joint and frame name


@dataclass(frozen=True)
class Scene:
    path: Str
    span: Span


@dataclass(frozen=True)
class Object:
    name: Ident
    is_param: bool
    position: Expr
    orientation: Orientation | None
    span: Span
    # `param twist`: its twist is a runtime parameter too, compensated by feed-forward
    has_twist: bool = False


@dataclass(frozen=True)
class Frame:
    name: Ident
    on: Ident  # `world`, an object, or a robot
    part: str | None  # "site" | "link" when `on` is a robot
    part_name: Ident | None
    position: Expr | None
    orientation: Orientation | None
    span: Span


@dataclass(frozen=True)
class Coordinate:
    name: Ident
    motion: Ident | None  # custom chains: tx ty tz rx ry rz
    span: Span


@dataclass(frozen=True)
class Chain:
    name: Ident
    chain_type: Ident
    source: Ident  # frame o1
    target: Ident  # frame o2
    coordinates: tuple[Coordinate, ...]
    span: Span


@dataclass(frozen=True)
class Output:
    """``output NAME = REF`` (an alias: ``ref``) or ``output NAME = EXPR`` (an output
    defined by an expression over outputs, parameters and constants: ``value``, and
    ``ref`` None)."""

    name: Ident
    ref: Ref | None
    span: Span
    value: Expr | None = None


@dataclass(frozen=True)
class Option:
    """``key value`` pair of an index, a synergy or a constraint."""

    key: str
    value: Expr | Ident
    span: Span
    key_span: Span


@dataclass(frozen=True)
class Index:
    name: Ident
    kind: Ident
    options: tuple[Option, ...]
    span: Span


@dataclass(frozen=True)
class Synergy:
    name: Ident
    group: Ident
    body: tuple[Option, ...]  # "column" and "offset" statements
    span: Span


@dataclass(frozen=True)
class Constant:
    value: Expr
    span: Span


@dataclass(frozen=True)
class Ramp:
    """``ramp a to b over T``; with ``relative`` (``ramp by d over T``) ``start`` is None
    and ``end`` the change from the value the output had when the phase started."""

    profile: str  # "ramp" (linear) | "smooth" (quintic, zero velocity and acceleration at ends)
    start: Expr | None
    end: Expr
    duration: Expr
    span: Span
    relative: bool = False


@dataclass(frozen=True)
class Profile:
    """``trapezoid a to b speed v acceleration a`` (``start`` None: ``trapezoid by d ...``,
    ``end`` the change), or ``waypoints P0, P1, ... speed v acceleration a`` (``points``):
    a motion limited in speed and acceleration, all outputs of a vector together."""

    profile: str  # "trapezoid" | "waypoints"
    start: Expr | None
    end: Expr | None
    speed: Expr
    acceleration: Expr
    span: Span
    points: tuple[Expr, ...] = ()
    relative: bool = False


@dataclass(frozen=True)
class Hold:
    """``-> hold``: keep the value the output had when the phase started."""

    span: Span


Target = Union[Constant, Ramp, Hold, Profile]


@dataclass(frozen=True)
class Constraint:
    name: Ident
    ref: Ref
    kind: str  # "equality" | "band"
    target: Target | None  # equality
    band: Expr | None  # band: a 2-vector [lower, upper], or its one bound when `side` is set
    options: tuple[Option, ...]  # gain, priority, weight, if
    span: Span
    side: str | None = None  # ">=" or "<=": a one-sided band (`y >= b`, `y <= b`)
    # "rate": on the output's rate, rows on A qdot (`rate c.z in [-0.1, 0.1] m/s`);
    # "speed": on the norm of a vector output's rate (`speed c.(x, y, z) <= 0.2 m/s`)
    rate: str | None = None
    # `q.GROUP away from limits by MARGIN`: `band` holds the margin (a fraction of each
    # joint's range, or a length or angle), `kind` is "band"
    away: bool = False


@dataclass(frozen=True)
class PositionLimit:
    joint: Ident
    value: Expr
    span: Span


@dataclass(frozen=True)
class VelocityLimit:
    joint: Ident
    value: Expr
    span: Span


@dataclass(frozen=True)
class LimitGain:
    value: Expr
    span: Span


@dataclass(frozen=True)
class RateLimit:
    """``rate REF in [lo, hi]``, ``rate REF <= v`` or ``speed REF <= v`` in ``limits``: a
    velocity-level constraint above every priority. ``side`` as in Constraint."""

    rate: str  # "rate" | "speed"
    ref: Ref
    band: Expr
    side: str | None
    span: Span


@dataclass(frozen=True)
class MotionLimit:
    """``acceleration J <= a`` or ``jerk J <= j`` in ``limits`` (a joint or a group)."""

    kind: str  # "acceleration" | "jerk"
    joint: Ident
    value: Expr
    span: Span


LimitStmt = Union[PositionLimit, VelocityLimit, LimitGain, RateLimit, MotionLimit]


@dataclass(frozen=True)
class Limits:
    body: tuple[LimitStmt, ...]
    span: Span


# ---- geometric uncertainty (docs/uncertainty.md) ------------------------------------


@dataclass(frozen=True)
class UncertainPrior:
    """``prior MEAN sigma SIGMA`` or ``velocity MEAN sigma SIGMA`` in an ``uncertain`` block."""

    kind: str  # "prior" (the coordinates) | "velocity" (their rates)
    mean: Expr
    sigma: Expr
    span: Span


@dataclass(frozen=True)
class UncertainMotion:
    """``motion KIND [drift D]``: the coordinates' motion model."""

    kind: Ident  # constant_position | constant_velocity
    drift: Expr | None
    span: Span


UncertainStmt = Union[UncertainPrior, UncertainMotion]


@dataclass(frozen=True)
class Uncertain:
    """``uncertain OBJECT: x, y { ... }``: components of an object's position that the
    controller estimates (uncertainty coordinates chi_u)."""

    name: Ident  # the object
    coordinates: tuple[Ident, ...]
    body: tuple[UncertainStmt, ...]
    span: Span


@dataclass(frozen=True)
class Sensor:
    """``sensor NAME: KIND of OBJECT [in F | from F] [KEY VALUE]...``."""

    name: Ident
    kind: Ident  # pose | range
    target: Ident  # the object measured
    options: tuple[Option, ...]  # `in`/`from` (an Ident value) and named settings
    span: Span


# ---- phases -------------------------------------------------------------------------


@dataclass(frozen=True)
class CondElapsed:
    op: str
    value: Expr
    span: Span


@dataclass(frozen=True)
class CondCompare:
    ref: Ref
    op: str
    value: Expr
    span: Span


@dataclass(frozen=True)
class CondWithin:
    ref: Ref
    tolerance: Expr
    value: Expr
    span: Span


@dataclass(frozen=True)
class CondRate:
    """``rate REF < v`` (one output's rate) or ``speed REF < v`` (the norm of a vector
    output's rates), the rates of the previous step; ``tolerance`` set for
    ``rate REF within tol of v``."""

    kind: str  # "rate" | "speed"
    ref: Ref
    op: str  # a comparison, or "within"
    value: Expr
    span: Span
    tolerance: Expr | None = None


@dataclass(frozen=True)
class CondMonitor:
    """A monitor's name: true once its condition has held in the current phase."""

    name: Ident
    span: Span


@dataclass(frozen=True)
class CondNot:
    operand: Condition
    span: Span


@dataclass(frozen=True)
class CondBinary:
    op: str  # "and" | "or"
    left: Condition
    right: Condition
    span: Span


Condition = Union[CondElapsed, CondCompare, CondWithin, CondRate, CondMonitor, CondNot,
                  CondBinary]


@dataclass(frozen=True)
class Activate:
    names: tuple[Ident, ...]
    span: Span


@dataclass(frozen=True)
class Transition:
    target: Ident
    condition: Condition
    span: Span


@dataclass(frozen=True)
class Finish:
    """``finish when CONDITION``: the task is done (status DONE) once it holds."""

    condition: Condition
    span: Span


@dataclass(frozen=True)
class Phase:
    name: Ident
    body: tuple[Activate | Transition | Finish, ...]
    span: Span


@dataclass(frozen=True)
class Monitor:
    """``monitor NAME: CONDITION``: latched (true from the step after its condition first
    held until the phase changes); conditions and ``while`` options read it."""

    name: Ident
    condition: Condition
    span: Span


Item = Union[
    Task, Import, Flag, Const, Param, Robot, Scene, Object, Frame, Chain, Output, Index,
    Synergy, Constraint, Limits, Phase, Monitor, Uncertain, Sensor,
]


@dataclass(frozen=True)
class Spec:
    items: tuple[Item, ...]
    comments: tuple[Comment, ...]
    file: str
    span: Span
