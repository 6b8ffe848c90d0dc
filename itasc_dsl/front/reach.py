"""How far a robot frame can get: a ball that holds every position it reaches.

Used by the checker's static warnings (a chain target beyond a robot's reach). The bound
is the triangle inequality along the kinematic path from the robot's first joint to the
frame: every point of the frame stays within ``radius`` of the first joint's origin
(``centre``, in the world), where ``radius`` is the sum of the distances between
successive joint origins on the path, the frame's offset from its joint, and the travel
of every prismatic joint on it. It ignores joint limits, so it never calls a reachable
point unreachable; it can miss unreachable ones (a point inside the ball that the
limits or the link geometry exclude).

Pure Python on the data of ``robot.RobotModel`` and the IR: no heavy library.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ..model.chains import CHAIN_KINDS, position_ranges
from . import ir

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


@dataclass(frozen=True)
class Reach:
    """Every position of the frame lies within ``radius`` (m) of ``centre`` (world, m)."""

    centre: Vec3
    radius: float
    robot: str


def rotation(quaternion: Sequence[float]) -> Mat3:
    """Rotation matrix (rows) of a quaternion (w, x, y, z), normalised here."""
    w, x, y, z = quaternion
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / n, x / n, y / n, z / n
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def _apply(R: Mat3, v: Sequence[float]) -> Vec3:
    return (R[0][0] * v[0] + R[0][1] * v[1] + R[0][2] * v[2],
            R[1][0] * v[0] + R[1][1] * v[1] + R[1][2] * v[2],
            R[2][0] * v[0] + R[2][1] * v[1] + R[2][2] * v[2])


def _apply_transposed(R: Mat3, v: Sequence[float]) -> Vec3:
    return (R[0][0] * v[0] + R[1][0] * v[1] + R[2][0] * v[2],
            R[0][1] * v[0] + R[1][1] * v[1] + R[2][1] * v[2],
            R[0][2] * v[0] + R[1][2] * v[1] + R[2][2] * v[2])


def _translation(M) -> Vec3:
    return (float(M[0][3]), float(M[1][3]), float(M[2][3]))


def _rotation_of(M) -> Mat3:
    return tuple(tuple(float(M[i][j]) for j in range(3)) for i in range(3))  # type: ignore


def robot_frame_reach(robot: ir.Robot, model, frame: ir.Frame,
                      limits: Mapping[str, tuple[float, float]] | None = None,
                      ) -> Reach | None:
    """The ball of a frame on ``robot`` (``model``: its robot.RobotModel), or None if the
    model has no such part. ``limits``: joint name -> (lower, upper) position limits that
    replace the model's (a spec's `limits` block may widen them; the controller enforces
    the spec's)."""
    try:
        part = model.frame(frame.part_name)
    except KeyError:
        return None
    # the frame's origin in its joint's frame: the part's placement and the spec's offset
    offset = _apply(_rotation_of(part.placement), frame.position)
    tip = tuple(a + b for a, b in zip(_translation(part.placement), offset, strict=True))
    radius = math.hypot(*tip)
    j = part.parent
    if j < 0:  # fixed to the base: it stays put
        base_R, base_t = rotation(robot.base_quaternion), robot.base_position
        p = _apply(base_R, tip)
        return Reach(tuple(a + b for a, b in zip(base_t, p, strict=True)), 0.0, robot.name)
    while True:
        joint = model.joints[j]
        if joint.kind in ("free", "planar", "unicycle"):
            return None  # a moving base: no bound on where the frame can get
        if joint.kind == "prismatic":
            lo, hi = (limits or {}).get(joint.name, (joint.lower, joint.upper))
            radius += max(abs(lo), abs(hi))
        if joint.parent < 0:
            break
        radius += math.hypot(*_translation(joint.placement))
        j = joint.parent
    # the first joint's origin, fixed in the world whatever q: base * placement
    base_R, base_t = rotation(robot.base_quaternion), robot.base_position
    origin = _apply(base_R, _translation(model.joints[j].placement))
    centre = tuple(a + b for a, b in zip(base_t, origin, strict=True))
    return Reach(centre, radius, robot.name)  # type: ignore[arg-type]


def fixed_frame_pose(program: ir.TaskProgram, name: str) -> tuple[Mat3, Vec3] | None:
    """World pose (R, t) of a frame that does not move: the world, a frame on the world
    or on an object whose pose is not a runtime parameter; None otherwise."""
    if name == "world":
        return rotation((1.0, 0.0, 0.0, 0.0)), (0.0, 0.0, 0.0)
    frame = next((f for f in program.frames if f.name == name), None)
    if frame is None or frame.attached == "robot":
        return None
    R, t = rotation(frame.quaternion), frame.position
    if frame.attached == "object":
        obj = next((o for o in program.objects if o.name == frame.owner), None)
        if obj is None or obj.parameter is not None:
            return None
        Ro = rotation(obj.quaternion)
        R = tuple(tuple(sum(Ro[i][k] * R[k][j] for k in range(3)) for j in range(3))
                  for i in range(3))  # type: ignore[assignment]
        t = tuple(a + b for a, b in zip(obj.position, _apply(Ro, frame.position),
                                        strict=True))  # type: ignore[assignment]
    return R, t  # type: ignore[return-value]


def chain_position_ranges(program: ir.TaskProgram, chain: ir.Chain,
                          models: Mapping[str, object]) -> dict[int, tuple[float, float, str]]:
    """Coordinate index -> (lowest, highest, why) that the chain's position coordinates
    can reach, for a chain from a fixed frame to a robot frame (empty otherwise). Cartesian
    x, y, z; cylindrical h and r; spherical rho."""
    kind = CHAIN_KINDS.get(chain.chain_type)  # the catalogue's chains, not custom ones
    if kind is None:
        return {}
    pose = fixed_frame_pose(program, chain.source)
    target = next((f for f in program.frames if f.name == chain.target), None)
    if pose is None or target is None or target.attached != "robot":
        return {}
    robot = next((r for r in program.robots if r.name == target.owner), None)
    model = models.get(target.owner)
    if robot is None or model is None:
        return {}
    ball = robot_frame_reach(robot, model, target,
                             {j.name: (j.lower, j.upper) for j in program.joints})
    if ball is None:
        return {}
    R, t = pose
    # the ball's centre in the chain's source frame
    c = _apply_transposed(R, tuple(a - b for a, b in zip(ball.centre, t, strict=True)))
    rad = ball.radius
    why = (f"the reach of `{target.name}`: within {rad:.4g} m of robot `{robot.name}`'s "
           f"first joint, at {_show(c)} m in `{chain.source}`")
    return position_ranges(kind, c, rad, why)


def _show(v: Sequence[float]) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
