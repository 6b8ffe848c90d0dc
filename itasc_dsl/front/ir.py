"""The resolved task program: names bound, units converted to SI, vectors sized.

Produced by ``check.py`` and consumed by the symbolic stage. Every node keeps the span
of the spec text it came from; ``irdump.py`` writes a stable YAML view of it for golden
files.

Units inside the IR are SI: metres, radians, seconds. Poses are position (3,) in metres
and unit quaternion (4,) as (w, x, y, z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Union

from .source import Span

#: a field whose default value is left out of the IR dump (fields added after the golden
#: files were written: a program that does not use them dumps as before)
OMIT_DEFAULT = {"omit_default": True}

#: accepted joint weights (`weight J = value` in a robot block; a runtime weight's value
#: at each step too, else REJECTED_INPUT): the cascade works in sqrt(weight) qdot, and far
#: outside this range rounding, not the weights, decides the answer
JOINT_WEIGHT_RANGE = (1e-6, 1e6)


# ---- runtime-capable scalar expressions ------------------------------------------------


@dataclass(frozen=True)
class Num:
    value: float

    def __str__(self) -> str:
        return _fmt(self.value)


@dataclass(frozen=True)
class ParamRef:
    """A runtime parameter (``param`` declaration), read from ``p`` at every step: the
    scalar ``name``, or entry ``index`` of the vector parameter ``name``."""

    name: str
    index: int | None = None

    def __str__(self) -> str:
        return self.name if self.index is None else f"{self.name}[{self.index}]"


@dataclass(frozen=True)
class Op:
    op: str  # "+", "-", "*", "/", "neg", or a function name: "sin", "cos", "sqrt", "abs"
    args: tuple[Expr, ...]

    def __str__(self) -> str:
        if self.op == "neg":
            return f"-({self.args[0]})"
        if len(self.args) == 2 and self.op in "+-*/":
            return f"({self.args[0]} {self.op} {self.args[1]})"
        return f"{self.op}({', '.join(str(a) for a in self.args)})"


@dataclass(frozen=True)
class OutputRef:
    """An output of the program (``c.x``, ``q.arm_j1``, an index), inside the expression
    of an ``output NAME = EXPR``: a function of the configuration."""

    name: str

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class FrameRef:
    """Entry ``index`` (0..2) of a frame's origin or of one of its axes, in world
    coordinates (``origin(tip)``, ``zaxis(tip)``), inside an output's expression."""

    frame: str
    what: str  # "origin" | "xaxis" | "yaxis" | "zaxis"
    index: int

    def __str__(self) -> str:
        return f"{self.what}({self.frame})[{self.index}]"


@dataclass(frozen=True)
class Elapsed:
    """``elapsed``, the time in the current phase (s; 0 when the phase starts), inside an
    output's expression: outputs that move with time (a circle, a periodic motion)."""

    def __str__(self) -> str:
        return "elapsed"


Expr = Union[Num, ParamRef, Op, OutputRef, FrameRef, Elapsed]


def depends_on_state(e: Expr) -> bool:
    """Whether ``e`` reads an output or a frame (is a function of the configuration)."""
    stack = [e]
    while stack:
        x = stack.pop()
        if isinstance(x, (OutputRef, FrameRef)):
            return True
        if isinstance(x, Op):
            stack.extend(x.args)
    return False


def depends_on_time(e: Expr) -> bool:
    """Whether ``e`` reads ``elapsed`` (the time in the current phase)."""
    stack = [e]
    while stack:
        x = stack.pop()
        if isinstance(x, Elapsed):
            return True
        if isinstance(x, Op):
            stack.extend(x.args)
    return False


def constant_value(e: Expr) -> float | None:
    """The value of an expression without parameters, else None."""
    return e.value if isinstance(e, Num) else None


# ---- scene -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Joint:
    """One coordinate of q: a 1-dof joint's position, or one coordinate of a joint with
    several (a base's x, a quaternion's w)."""

    name: str
    robot: str
    quantity: str  # "angle" (revolute) | "length" (prismatic) | "quaternion"
    lower: float
    upper: float
    velocity: float  # velocity limit, rad/s or m/s
    initial: float
    weight: float  # diagonal of W_q in the minimum-norm stage
    span: Span
    # hard limits on the commanded qdot between steps (`limits`): |qdot - qdot_prev| / h
    # <= acceleration, and the change of that acceleration per step / h <= jerk
    acceleration: float = field(default=math.inf, metadata=OMIT_DEFAULT)
    jerk: float = field(default=math.inf, metadata=OMIT_DEFAULT)
    # read at every step but never moved (not in a robot's `control`): no velocity
    locked: bool = field(default=False, metadata=OMIT_DEFAULT)


@dataclass(frozen=True)
class Velocity:
    """One entry of qdot. `coordinate` is the index in `TaskProgram.joints` of the 1-dof
    coordinate it moves (whose position limits bound it too), -1 for the velocities of
    joints with several coordinates (a base's forward speed, an angular velocity)."""

    name: str
    robot: str
    quantity: str  # "angle" (rad/s) | "length" (m/s)
    limit: float
    weight: float
    coordinate: int
    span: Span


@dataclass(frozen=True)
class Robot:
    name: str
    path: str  # as written in the spec, relative to the spec's folder
    groups: tuple[tuple[str, tuple[str, ...]], ...]
    joints: tuple[str, ...]
    base_position: tuple[float, float, float]
    base_quaternion: tuple[float, float, float, float]
    span: Span
    # `base planar|diff_drive|free`: the moving base's joint (named after the robot);
    # base_position/quaternion are then where that joint is mounted
    base_kind: str = field(default="fixed", metadata=OMIT_DEFAULT)
    prefix: str = field(default="", metadata=OMIT_DEFAULT)


@dataclass(frozen=True)
class Parameter:
    """A block of the runtime parameter vector ``p``."""

    name: str
    size: int
    default: tuple[float, ...]
    meaning: str
    span: Span



@dataclass(frozen=True)
class Object:
    name: str
    position: tuple[float, float, float]  # fixed pose, or the default of the parameter
    quaternion: tuple[float, float, float, float]
    parameter: str | None  # name of the pose parameter when the pose is a runtime input
    span: Span
    # name of the twist parameter (`object NAME param twist`): vx vy vz wx wy wz, world
    # frame; the rows compensate it by feed-forward (docs/uncertainty.md)
    twist: str | None = field(default=None, metadata=OMIT_DEFAULT)


@dataclass(frozen=True)
class Frame:
    name: str
    attached: str  # "world" | "object" | "robot"
    owner: str  # object or robot name ("world" for the world)
    part: str | None  # "site" | "link" for robot frames
    part_name: str | None
    position: tuple[float, float, float]  # offset in the owner frame
    quaternion: tuple[float, float, float, float]
    span: Span


@dataclass(frozen=True)
class Chain:
    name: str
    chain_type: str  # "cartesian" | "cylindrical" | "spherical" | "custom"
    source: str  # frame o1
    target: str  # frame o2
    coordinates: tuple[str, ...]  # six names
    motions: tuple[str, ...]  # six elementary motions (tx ty tz rx ry rz), custom chains
    quantities: tuple[str, ...]  # "length" | "angle" per coordinate
    span: Span


@dataclass(frozen=True)
class Index:
    name: str
    kind: str  # "manipulability"
    of_frame: str
    in_frame: str
    direction: tuple[float, ...]  # (6,) unit twist direction [v; w] in `in_frame`
    joints: tuple[str, ...]  # Jacobian columns used
    weights: tuple[float, ...]  # per joint in `joints`
    damping: float
    span: Span


@dataclass(frozen=True)
class Synergy:
    name: str
    group: str
    joints: tuple[str, ...]
    matrix: tuple[tuple[float, ...], ...]  # (len(joints), n_synergies), row-major
    offset: tuple[float, ...]  # (len(joints),)
    span: Span


@dataclass(frozen=True)
class Output:
    """One scalar of ``y``: a feature coordinate, a joint position, an index, or an
    expression over those (``output NAME = EXPR``)."""

    name: str  # "grasp.r", "q.arm_j1", "i_z"
    kind: str  # "feature" | "joint" | "index" | "expression"
    source: str  # chain, joint or index name (the output's own name for an expression)
    coordinate: int  # feature: 0..5; else 0
    quantity: str  # "length" | "angle" | "plain"
    span: Span
    expression: Expr | None = field(default=None, metadata=OMIT_DEFAULT)
    # False for a feature angle whose errors do not wrap (a rotation vector's component)
    wrap: bool = field(default=True, metadata=OMIT_DEFAULT)

    @property
    def wraps(self) -> bool:
        """Angle errors of feature angles wrap to (-pi, pi]; joint errors do not, nor do
        the components of a rotation vector (a ``pose`` chain's)."""
        return self.kind == "feature" and self.quantity == "angle" and self.wrap


@dataclass(frozen=True)
class Trajectory:
    """Desired values of a constraint's outputs over time since its phase started."""

    profile: str  # "constant" | "ramp" | "smooth"
    start: tuple[Expr, ...]  # per output
    end: tuple[Expr, ...]  # per output (== start for constants)
    duration: float  # seconds (0 for constants)
    span: Span
    # start and end are offsets from the value each output had when the phase started
    # (`hold`, `ramp by`), not absolute values
    relative: bool = False
    # "trapezoid" and "waypoints": the speed and acceleration of the motion (of the output
    # that moves farthest; the others in proportion), and the waypoints, per point and
    # output (start is the first, end the last)
    speed: float = field(default=math.inf, metadata=OMIT_DEFAULT)
    acceleration: float = field(default=math.inf, metadata=OMIT_DEFAULT)
    points: tuple[tuple[Expr, ...], ...] = field(default=(), metadata=OMIT_DEFAULT)


@dataclass(frozen=True)
class Constraint:
    name: str
    level: int  # 1 = highest soft priority; joint limits are the hard level 0
    kind: str  # "equality" | "band"
    outputs: tuple[str, ...]
    target: Trajectory | None  # equality
    lower: tuple[Expr, ...] | None  # band, per output
    upper: tuple[Expr, ...] | None
    gain: Expr
    weight: Expr
    # Damped least squares: the level's rows cost sum w s^2 + damping^2 |qdot|_W^2 (the
    # largest damping of a level's active constraints; 0: the solver's own 1e-3)
    damping: float
    enabled: bool  # False when its `if` flag is off
    guard: str | None
    synergy: str | None  # the synergy a joint-space target came from
    span: Span
    # per-output gains and weights (`gain [1, 1, 2]`), when they are not all equal;
    # `gain` and `weight` then hold the first
    gains: tuple[Expr, ...] | None = field(default=None, metadata=OMIT_DEFAULT)
    weights: tuple[Expr, ...] | None = field(default=None, metadata=OMIT_DEFAULT)
    # velocity level: "rate" (target or band on each output's rate, rows on A qdot, no
    # gain) or "speed" (the norm of the outputs' rates at most upper[0], a polyhedron)
    rate: str | None = field(default=None, metadata=OMIT_DEFAULT)
    # `while CONDITION`: the rows hold only at the steps where it is true (runtime)
    active: Condition | None = field(default=None, metadata=OMIT_DEFAULT)


@dataclass(frozen=True)
class Condition:
    """Transition condition. ``op``: "and" "or" "not" combine ``args``; the atoms are
    "elapsed" (time in the phase ``cmp`` value), "compare" (output ``cmp`` value) and
    "within" (|output - value| <= tolerance)."""

    op: str
    args: tuple[Condition, ...] = ()
    output: str | None = None
    cmp: str | None = None
    value: float = 0.0
    tolerance: float = 0.0
    span: Span | None = None
    # "rate" / "rate_within": the rate of `output` at the previous step; "speed": the norm
    # of the rates of `outputs`; "monitor": the latched monitor `output`
    outputs: tuple[str, ...] = ()

    def __str__(self) -> str:
        if self.op in ("and", "or"):
            return f"({self.args[0]} {self.op} {self.args[1]})"
        if self.op == "not":
            return f"not {self.args[0]}"
        if self.op == "monitor":
            return f"{self.output}"
        if self.op == "rate":
            return f"rate {self.output} {self.cmp} {_fmt(self.value)}"
        if self.op == "rate_within":
            return f"rate {self.output} within {_fmt(self.tolerance)} of {_fmt(self.value)}"
        if self.op == "speed":
            return f"speed ({', '.join(self.outputs)}) {self.cmp} {_fmt(self.value)}"
        if self.op == "elapsed":
            return f"elapsed {self.cmp} {_fmt(self.value)}"
        if self.op == "compare":
            return f"{self.output} {self.cmp} {_fmt(self.value)}"
        return f"{self.output} within {_fmt(self.tolerance)} of {_fmt(self.value)}"


@dataclass(frozen=True)
class Transition:
    target: str
    condition: Condition
    span: Span


@dataclass(frozen=True)
class Phase:
    name: str
    active: tuple[str, ...]  # enabled constraints active in this phase
    transitions: tuple[Transition, ...]
    span: Span
    # `finish when`: the task is done (status DONE) once this holds in the phase
    finish: Condition | None = field(default=None, metadata=OMIT_DEFAULT)


@dataclass(frozen=True)
class Monitor:
    """``monitor NAME: CONDITION``: latched from the step after the condition first holds
    until the phase changes (or ``set_phase``/``init``)."""

    name: str
    condition: Condition
    span: Span


# ---- collision avoidance (docs/collision.md) ----------------------------------------


@dataclass(frozen=True)
class CollisionShape:
    """A convex collision primitive (model.shapes kinds and sizes, metres) placed in the
    frame of its owner: a robot link (`owner` "robot", `owner_name` the robot, `link`),
    a spec object (`owner` "object": the object's frame) or the world ("world")."""

    name: str
    kind: str  # sphere | capsule | cylinder | box | plane
    size: tuple[float, ...]
    owner: str  # "robot" | "object" | "world"
    owner_name: str
    link: str | None
    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]
    origin: str  # "capsule", "mesh arm.stl (fitted capsule)", ...


@dataclass(frozen=True)
class Avoidance:
    """An `avoid` statement: hard velocity-damper rows on its pairs of shapes, in every
    phase but `excepted`. `excluded` lists (shape, shape, reason) left out."""

    name: str
    pairs: tuple[tuple[str, str], ...]
    excluded: tuple[tuple[str, str, str], ...]
    margin: float  # m, the clearance never to be crossed
    activation: float  # m, > held
    gain: float  # 1/s
    excepted: tuple[str, ...]  # phases without these rows
    enabled: bool
    guard: str | None
    span: Span
    allowance: float = field(default=0.0, metadata=OMIT_DEFAULT)  # m, for tracking errors

    @property
    def held(self) -> float:
        """The distance the rows hold (m): the margin plus the allowance."""
        return self.margin + self.allowance


@dataclass(frozen=True)
class Clearance:
    """A `clearance` output: the smallest signed distance over `pairs` (m)."""

    name: str
    pairs: tuple[tuple[str, str], ...]
    span: Span


@dataclass(frozen=True)
class UncertainCoordinate:
    """One uncertainty coordinate chi_u: a component of an object's position (world frame)
    that the controller estimates (docs/uncertainty.md). SI units throughout."""

    object: str
    axis: str  # "x" | "y" | "z"
    prior: float  # prior mean (m)
    sigma: float  # prior standard deviation (m)
    motion: str  # "constant_position" | "constant_velocity"
    # sqrt of the spectral density of the white noise driving the model's last derivative:
    # the standard deviation it adds over one second (m, or m/s for constant_velocity)
    drift: float
    velocity: float  # prior mean of the rate (m/s; constant_velocity)
    velocity_sigma: float  # its standard deviation (m/s)
    span: Span

    @property
    def name(self) -> str:
        return f"{self.object}.{self.axis}"


@dataclass(frozen=True)
class Sensor:
    """A measurement z = h(q, chi_u) + noise (docs/uncertainty.md).

    ``pose``: the object's pose in ``frame`` (7 numbers: x y z qw qx qy qz); the
    position rows that depend on chi_u are used. ``range``: the distance along the z
    axis of ``frame`` from its origin to a cylinder of ``radius`` about the object's z
    axis (1 number)."""

    name: str
    kind: str  # "pose" | "range"
    object: str
    frame: str  # `in` (pose) or `from` (range) frame; "world"
    noise: tuple[float, ...]  # standard deviation of each modelled row (m)
    rate: float  # Hz: how often it reads (the simulator, the buffer's size)
    latency: float  # s: nominal delay from taking a reading to delivering it
    gate: float  # Mahalanobis distance beyond which a reading is an outlier; 0: default
    radius: float  # range: the cylinder's radius (m); 0 for pose
    span: Span


@dataclass(frozen=True)
class TaskProgram:
    name: str
    source: str
    flags: tuple[tuple[str, bool], ...]
    robots: tuple[Robot, ...]
    joints: tuple[Joint, ...]  # q, in order
    parameters: tuple[Parameter, ...]  # p, in order
    objects: tuple[Object, ...]
    frames: tuple[Frame, ...]
    chains: tuple[Chain, ...]
    indices: tuple[Index, ...]
    synergies: tuple[Synergy, ...]
    outputs: tuple[Output, ...]  # y, in order
    aliases: tuple[tuple[str, str], ...]  # output declarations: alias -> output name
    constraints: tuple[Constraint, ...]
    levels: int
    limit_gain: float
    phases: tuple[Phase, ...]  # the first is the initial phase
    scene: str | None
    span: Span
    spec_dir: str = field(default="", compare=False)  # absolute folder; not dumped
    # the loaded robot models (model.robot.RobotModel), one per robot in order, so that
    # later stages never reread the files; not dumped
    models: tuple[Any, ...] = field(default=(), compare=False, repr=False)
    monitors: tuple[Monitor, ...] = field(default=(), metadata=OMIT_DEFAULT)
    # collision avoidance (docs/collision.md); not dumped while empty
    shapes: tuple[CollisionShape, ...] = field(default=(), metadata=OMIT_DEFAULT)
    avoidances: tuple[Avoidance, ...] = field(default=(), metadata=OMIT_DEFAULT)
    clearances: tuple[Clearance, ...] = field(default=(), metadata=OMIT_DEFAULT)
    # geometric uncertainty (docs/uncertainty.md): the estimated coordinates chi_u, in
    # the order of the estimator's state, and the sensors that measure them
    uncertain: tuple[UncertainCoordinate, ...] = field(default=(), metadata=OMIT_DEFAULT)
    sensors: tuple[Sensor, ...] = field(default=(), metadata=OMIT_DEFAULT)
    # qdot, in order, when it is not one velocity per coordinate of q (locked joints,
    # joints with several coordinates); empty otherwise (see `dofs`)
    velocities: tuple[Velocity, ...] = field(default=(), metadata=OMIT_DEFAULT)
    # joint weights read from runtime parameters: (velocity name, parameter); the
    # velocity's `weight` holds the parameter's default
    weight_params: tuple[tuple[str, ParamRef], ...] = field(default=(), metadata=OMIT_DEFAULT)

    @property
    def nq(self) -> int:
        return len(self.joints)

    @property
    def dofs(self) -> tuple[Velocity, ...]:
        """qdot in order: `velocities`, or one per coordinate of q."""
        if self.velocities:
            return self.velocities
        return tuple(Velocity(j.name, j.robot, j.quantity, j.velocity, j.weight, i, j.span)
                     for i, j in enumerate(self.joints))

    @property
    def nv(self) -> int:
        return len(self.velocities) if self.velocities else len(self.joints)

    @property
    def trivial_velocities(self) -> bool:
        """qdot is the rate of q (no locked joints, no joint with several coordinates)."""
        return not self.velocities

    @property
    def np(self) -> int:
        return sum(p.size for p in self.parameters)

    @property
    def ny(self) -> int:
        return len(self.outputs)

    def output(self, name: str) -> Output:
        return next(o for o in self.outputs if o.name == name)

    def constraint(self, name: str) -> Constraint:
        return next(c for c in self.constraints if c.name == name)


# ---- numbers as the dump and the conditions print them ------------------------------


def _fmt(x: float) -> str:
    if isinstance(x, float) and math.isinf(x):
        return "inf" if x > 0 else "-inf"
    r = repr(float(x))
    return r[:-2] if r.endswith(".0") else r
