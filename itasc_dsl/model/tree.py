"""The kinematic tree of a robot as plain values: joints, frames, couplings, and the
model that holds them (``RobotModel``); what every later stage reads.

Joints are kept in the tree's depth-first order (MuJoCo's). A joint has one or several
coordinates in q (a hinge one angle; a ball joint a quaternion) and one or several
velocities in qdot (a ball joint three angular velocities): `coordinates` and
`velocities` list them. A joint that follows another (URDF ``<mimic>``, an MJCF
``<equality><joint>`` with a linear polynomial) is in the tree but has no coordinate of
its own. Couplings the model does not honour (tendons, other equalities) are listed in
`couplings`, for the checker to warn about.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

from ..errors import ModelError

__all__ = ["RobotLoadError", "Joint", "Mimic", "Frame", "Body", "Coupling", "Coordinate",
           "Velocity", "RobotModel", "JOINT_KINDS", "BASE_KINDS", "with_base", "prefixed", "finish",
           "IDENTITY", "Matrix4"]

Matrix4 = tuple[tuple[float, float, float, float], ...]

IDENTITY: Matrix4 = tuple(tuple(float(i == j) for j in range(4)) for i in range(4))

#: joint kind -> (coordinates in q, velocities in qdot)
JOINT_KINDS: dict[str, tuple[int, int]] = {
    "revolute": (1, 1), "continuous": (1, 1), "prismatic": (1, 1),
    "ball": (4, 3),  # quaternion (w, x, y, z); angular velocity in the joint's frame
    "free": (7, 6),  # position, quaternion; linear velocity in the parent, angular local
    "planar": (3, 3),  # x, y in the joint's xy plane, yaw about its z; their rates
    "unicycle": (3, 2),  # x, y, yaw; forward speed along the local x, yaw rate
}

#: the base types a spec can give a robot (`base planar`, ...) -> the joint kind added
BASE_KINDS = {"planar": "planar", "diff_drive": "unicycle", "free": "free"}

# coordinate and velocity name suffixes of the joints with several
_COORDS = {"ball": ("qw", "qx", "qy", "qz"), "free": ("x", "y", "z", "qw", "qx", "qy", "qz"),
           "planar": ("x", "y", "yaw"), "unicycle": ("x", "y", "yaw")}
_VELS = {"ball": ("wx", "wy", "wz"), "free": ("x", "y", "z", "wx", "wy", "wz"),
         "planar": ("x", "y", "yaw"), "unicycle": ("v", "omega")}
_VEL_QUANTITY = {"ball": ("angle",) * 3, "free": ("length",) * 3 + ("angle",) * 3,
                 "planar": ("length", "length", "angle"), "unicycle": ("length", "angle")}
_COORD_QUANTITY = {"ball": ("quaternion",) * 4,
                   "free": ("length",) * 3 + ("quaternion",) * 4,
                   "planar": ("length", "length", "angle"),
                   "unicycle": ("length", "length", "angle")}


class RobotLoadError(ModelError):
    """A robot file could not be read; the message is a one-line human-readable reason."""


@dataclass(frozen=True)
class Mimic:
    """The joint's position is ``multiplier * q[joint] + offset`` (same units)."""

    joint: str
    multiplier: float
    offset: float


@dataclass(frozen=True)
class Joint:
    """One joint of the tree.

    `placement` is the 4x4 homogeneous transform (nested tuples) of this joint's frame in the
    frame of its parent joint (or of the base when `parent == -1`) at q = 0. A 1-dof joint
    moves its child along/about `axis` (unit vector, in its own frame):
    T(q) = placement * M(axis, q); the others are described in `JOINT_KINDS`. Limits are
    those of its coordinate (1-dof joints; +-inf otherwise), the velocity limit applies
    to each of its velocities.
    """

    name: str
    kind: str  # a key of JOINT_KINDS
    parent: int
    placement: Matrix4
    axis: tuple[float, float, float]
    lower: float
    upper: float
    velocity: float
    mimic: Mimic | None = None

    @property
    def nq(self) -> int:
        return 0 if self.mimic is not None else JOINT_KINDS[self.kind][0]

    @property
    def nv(self) -> int:
        return 0 if self.mimic is not None else JOINT_KINDS[self.kind][1]

    @property
    def scalar(self) -> bool:
        return JOINT_KINDS[self.kind] == (1, 1)


@dataclass(frozen=True)
class Frame:
    """A named frame rigidly attached to joint `parent` (-1: the base), pose `placement` (4x4)
    in that joint's frame."""

    name: str
    kind: str  # 'link' | 'site'
    parent: int
    placement: Matrix4


@dataclass(frozen=True)
class Body:
    """The mass of link `name`, rigidly attached to joint `parent` (-1: the base): `mass`
    in kg (NaN: the file leaves it to be computed from the link's geoms, which is not
    done here) and its centre of mass `com` (3,) in that joint's frame, metres."""

    name: str
    parent: int
    mass: float
    com: tuple[float, float, float]


@dataclass(frozen=True)
class Coupling:
    """A coupling of the file that the kinematics does not honour (the joints involved are
    controlled independently): ``kind`` the element (``tendon``, ``equality weld``, ...),
    ``name`` its name or a description, ``reason`` why it is left out."""

    kind: str
    name: str
    reason: str


@dataclass(frozen=True)
class Coordinate:
    """One entry of q: coordinate `index` of joint `joint`."""

    name: str
    joint: str
    index: int
    quantity: str  # 'angle' | 'length' | 'quaternion'
    lower: float
    upper: float
    velocity: float  # limit of the velocity that moves it (scalar joints; else inf)


@dataclass(frozen=True)
class Velocity:
    """One entry of qdot: velocity `index` of joint `joint`."""

    name: str
    joint: str
    index: int
    quantity: str  # 'angle' (rad/s) | 'length' (m/s)
    limit: float


@dataclass(frozen=True)
class RobotModel:
    """Kinematic tree of one robot: `joints` in tree (depth-first) order, parents before
    children; `joint_names` the joints with coordinates of their own, in q order."""

    name: str
    path: str
    joints: tuple[Joint, ...]
    frames: tuple[Frame, ...]
    base: Matrix4 = IDENTITY
    couplings: tuple[Coupling, ...] = ()
    prefix: str = ""
    # default coordinates of joints with several (a free joint's pose in the file):
    # (joint name, values); others default to 0 (a quaternion to the identity)
    home: tuple[tuple[str, tuple[float, ...]], ...] = ()
    # the links' masses (centre-of-mass outputs); massless links are left out
    bodies: tuple[Body, ...] = ()

    @functools.cached_property
    def _joint_at(self) -> dict[str, int]:
        return {j.name: i for i, j in enumerate(self.joints)}

    @functools.cached_property
    def _frame_at(self) -> dict[str, Frame]:
        out: dict[str, Frame] = {}
        for f in self.frames:  # a site and a link may share a name: the first is kept
            out.setdefault(f.name, f)
            out.setdefault(f"{f.kind}:{f.name}", f)
        return out

    @functools.cached_property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints if j.mimic is None)

    @property
    def link_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.frames if f.kind == "link")

    @property
    def site_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.frames if f.kind == "site")

    @functools.cached_property
    def coordinates(self) -> tuple[Coordinate, ...]:
        out = []
        for j in self.joints:
            if j.mimic is not None:
                continue
            if j.scalar:
                quantity = "length" if j.kind == "prismatic" else "angle"
                out.append(Coordinate(j.name, j.name, 0, quantity, j.lower, j.upper,
                                      j.velocity))
                continue
            for k, (suffix, quantity) in enumerate(zip(_COORDS[j.kind],
                                                       _COORD_QUANTITY[j.kind], strict=True)):
                out.append(Coordinate(f"{j.name}_{suffix}", j.name, k, quantity, -math.inf,
                                      math.inf, math.inf if quantity == "quaternion"
                                      else j.velocity))
        return tuple(out)

    @functools.cached_property
    def velocities(self) -> tuple[Velocity, ...]:
        out = []
        for j in self.joints:
            if j.mimic is not None:
                continue
            if j.scalar:
                quantity = "length" if j.kind == "prismatic" else "angle"
                out.append(Velocity(j.name, j.name, 0, quantity, j.velocity))
                continue
            for k, (suffix, quantity) in enumerate(zip(_VELS[j.kind], _VEL_QUANTITY[j.kind],
                                                       strict=True)):
                out.append(Velocity(f"{j.name}_{suffix}", j.name, k, quantity, j.velocity))
        return tuple(out)

    @property
    def nq(self) -> int:
        return sum(j.nq for j in self.joints)

    @property
    def nv(self) -> int:
        return sum(j.nv for j in self.joints)

    def default_coordinates(self, joint: Joint) -> tuple[float, ...]:
        """The default value of each coordinate of `joint` (see `home`)."""
        for name, values in self.home:
            if name == joint.name:
                return values
        if joint.kind == "ball":
            return (1.0, 0.0, 0.0, 0.0)
        if joint.kind == "free":
            return (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
        return (0.0,) * JOINT_KINDS[joint.kind][0]

    def joint_index(self, name: str) -> int:
        """Index of joint `name` in `joints` (the tree); KeyError otherwise."""
        try:
            return self._joint_at[name]
        except KeyError:
            raise KeyError(f"robot '{self.name}' has no joint '{name}'") from None

    def joint(self, name: str) -> Joint:
        return self.joints[self.joint_index(name)]

    def has_frame(self, name: str, kind: str | None = None) -> bool:
        return (name if kind is None else f"{kind}:{name}") in self._frame_at

    def frame(self, name: str, kind: str | None = None) -> Frame:
        """The frame called `name` (of `kind`, 'link' or 'site', if given); KeyError
        listing the valid names otherwise."""
        f = self._frame_at.get(name if kind is None else f"{kind}:{name}")
        if f is None:
            raise KeyError(f"robot '{self.name}' has no frame '{name}'; available: "
                           + ", ".join(f.name for f in self.frames))
        return f


def with_base(model: RobotModel, kind: str, name: str,
              mount: Matrix4 = IDENTITY) -> RobotModel:
    """The model on a moving base: a joint `name` of `kind` (a value of BASE_KINDS) between
    the base frame and the robot's root, mounted at `mount` (4x4) in the base frame. Every
    joint and frame that hung from the base hangs from it."""
    if kind not in ("planar", "unicycle", "free"):
        raise ValueError(f"unknown base joint kind {kind!r}")
    if name in model._joint_at or model.has_frame(name):
        raise RobotLoadError(f"robot '{model.name}' already has a joint or frame '{name}' "
                             "(the name of its base joint)")
    base = Joint(name, kind, -1, mount, (0.0, 0.0, 1.0), -math.inf, math.inf, math.inf)
    joints = [base] + [dataclasses.replace(j, parent=j.parent + 1) for j in model.joints]
    frames = [dataclasses.replace(f, parent=f.parent + 1) for f in model.frames]
    bodies = [dataclasses.replace(b, parent=b.parent + 1) for b in model.bodies]
    return dataclasses.replace(model, joints=tuple(joints), frames=tuple(frames),
                               bodies=tuple(bodies))


def prefixed(model: RobotModel, prefix: str) -> RobotModel:
    """The same model with `prefix` before every joint and frame name (a namespace)."""
    if not prefix:
        return model

    def joint(j: Joint) -> Joint:
        mimic = (dataclasses.replace(j.mimic, joint=prefix + j.mimic.joint)
                 if j.mimic is not None else None)
        return dataclasses.replace(j, name=prefix + j.name, mimic=mimic)

    return dataclasses.replace(
        model, joints=tuple(joint(j) for j in model.joints),
        frames=tuple(dataclasses.replace(f, name=prefix + f.name) for f in model.frames),
        home=tuple((prefix + n, v) for n, v in model.home), prefix=prefix,
        bodies=tuple(dataclasses.replace(b, name=prefix + b.name) for b in model.bodies))


def finish(name: str, given: str, joints: list[Joint], frames: list[Frame],
           couplings: list[Coupling], bodies: list[Body] = ()) -> RobotModel:
    """The model of a reader's joints and frames: mimic chains resolved to independent
    joints, duplicate names refused."""
    seen: dict[str, str] = {}
    for j in joints:
        if j.name in seen:
            raise RobotLoadError(f"robot file '{given}' has two joints named '{j.name}'")
        seen[j.name] = "joint"
    index = {j.name: i for i, j in enumerate(joints)}
    resolved: list[Joint] = []
    for j in joints:
        if j.mimic is None:
            resolved.append(j)
            continue
        m, hops = j.mimic, 0
        mult, off = m.multiplier, m.offset
        while True:
            if m.joint not in index:
                raise RobotLoadError(f"joint '{j.name}' of '{given}' follows joint "
                                     f"'{m.joint}', which does not exist")
            lead = joints[index[m.joint]]
            if not lead.scalar or not j.scalar:
                raise RobotLoadError(f"joint '{j.name}' of '{given}' follows joint "
                                     f"'{lead.name}': only 1-dof joints can be coupled")
            if lead.mimic is None:
                break
            # j = mult * lead + off and lead = m2 * next + o2
            mult, off = mult * lead.mimic.multiplier, mult * lead.mimic.offset + off
            m = lead.mimic
            hops += 1
            if hops > len(joints):
                raise RobotLoadError(f"joint '{j.name}' of '{given}': its couplings form "
                                     "a cycle")
        resolved.append(dataclasses.replace(j, mimic=Mimic(lead.name, mult, off)))
    return RobotModel(name=name, path=given, joints=tuple(resolved), frames=tuple(frames),
                      base=IDENTITY, couplings=tuple(couplings), bodies=tuple(bodies))
