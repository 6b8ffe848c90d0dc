"""`robot` statements: load the model file (with its `prefix`), its base (`base TYPE at
POSE`), its joints and their coordinates, groups, `control`, initial values and weights.

A robot's coordinates (``ck.coordinates``) are what q holds: one per 1-dof joint, several
for a base or a ball joint. A joint that follows another (mimic) has none; naming it
says so. `control` lists the joints that move; the others are locked (read, not moved).
"""

from __future__ import annotations

import math
import re
from typing import Any

from ...errors import BadValue, DuplicateDefinition, ModelProblem, SpecError, UnknownName
from .. import ir, syntax
from ..diagnostics import Note, did_you_mean
from ..units import PLAIN
from .context import Context

_PREFIX = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
BASE_TYPES = ("fixed", "planar", "diff_drive", "free")


def _load(ck: Context, item: syntax.Robot) -> Any:
    from ...model import robot as robot_files

    name = item.name.name
    prefix = item.prefix.value if item.prefix is not None else ""
    if prefix and not _PREFIX.match(prefix):
        raise BadValue(f"prefix `{prefix}` must be a name's beginning (letters, digits, _; "
                       "not a digit first): it goes before every joint and link name",
                       item.prefix.span)  # type: ignore[union-attr]
    from ...model.packages import PREFIX, PackageError, resolve

    path = ck.source.directory / item.path.value
    try:
        if item.path.value.startswith(PREFIX):
            path = resolve(item.path.value)
        return robot_files.load_robot(path, name=name, prefix=prefix)
    except PackageError as e:
        raise ModelProblem(f"cannot find robot model `{item.path.value}`: {e}",
                           item.path.span) from None
    except robot_files.RobotLoadError as e:
        raise ModelProblem(f"cannot load robot model `{item.path.value}`: {e}",
                           item.path.span) from None
    except Exception as e:  # noqa: BLE001 - a model reader must never crash the checker
        raise ModelProblem(f"cannot load robot model `{item.path.value}`: "
                           f"{type(e).__name__}: {e}", item.path.span) from None


def _base(ck: Context, item: syntax.Robot, model: Any):
    """The base statement applied: (model, base kind, mount position, mount quaternion,
    initial coordinates of the base joint or None)."""
    from ...model import robot as robot_files

    bases = [s for s in item.body if isinstance(s, syntax.Base)]
    for extra in bases[1:]:
        ck.error(DuplicateDefinition("a robot has one `base` statement", extra.span,
                                     [Note("the first is here", bases[0].span)]))
    if not bases:
        return model, "fixed", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), None
    b = bases[0]
    kind = b.kind.name if b.kind is not None else "fixed"
    if kind not in BASE_TYPES:
        raise UnknownName(f"unknown base type `{kind}`; base types: "
                          + ", ".join(f"`{t}`" for t in BASE_TYPES) + did_you_mean(
                              kind, BASE_TYPES), b.kind.span)  # type: ignore[union-attr]
    pos = ck.position(b.position)
    quat = ck.orientation(b.orientation)
    if kind == "fixed":
        return model, kind, pos, quat, None
    if any(j.kind == "free" for j in model.joints):
        raise BadValue(f"robot `{item.name.name}` is floating already (its file has a free "
                       "joint); leave out `base`", b.span)
    name = item.name.name
    if kind == "free":
        mount, initial = IDENTITY_POSE, pos + quat
    else:
        # planar and diff_drive: x, y and the yaw of the pose start the base's coordinates;
        # its height is where the plane is
        w, x, y, z = quat
        if abs(x) > 1e-9 or abs(y) > 1e-9:
            raise BadValue(f"a {kind} base turns about the vertical only: give its "
                           "orientation as `rpy [0, 0, YAW]`", b.span)
        yaw = 2.0 * math.atan2(z, w)
        mount, initial = ((0.0, 0.0, pos[2]), (1.0, 0.0, 0.0, 0.0)), (pos[0], pos[1], yaw)
    try:
        moved = robot_files.with_base(model, robot_files.BASE_KINDS[kind], name)
    except robot_files.RobotLoadError as e:
        raise ModelProblem(str(e), b.span) from None
    return moved, kind, mount[0], mount[1], initial


IDENTITY_POSE = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))


def robot(ck: Context, item: syntax.Robot) -> None:
    name = item.name.name
    try:
        model = _load(ck, item)
        model, base_kind, base_pos, base_quat, base_initial = _base(ck, item, model)
    except SpecError:
        ck.broken.add(name)
        raise
    ck.robot_models[name] = model
    for c in model.couplings:
        ck.out.warn(f"{c.kind} `{c.name}` of `{item.path.value}` is not honoured ({c.reason}):"
                    " its joints are controlled independently", item.path.span)
    clashes: dict[str, list[str]] = {}
    coordinates = model.coordinates
    for coord in coordinates:
        if coord.name in ck.joint_owner:
            clashes.setdefault(ck.joint_owner[coord.name], []).append(coord.name)
            continue
        ck.joint_owner[coord.name] = name
        ck.joint_spans[coord.name] = item.name.span
        ck.coordinate_info[coord.name] = coord
    for j in model.joints:
        if j.mimic is not None:
            ck.followers[j.name] = j.mimic.joint
    for v in model.velocities:
        if v.name not in ck.coordinate_info:
            ck.velocity_only[v.name] = v.quantity
    ck.coordinates[name] = tuple(c for c in coordinates
                                 if ck.joint_owner.get(c.name) == name)
    for other, names in clashes.items():
        listed = ", ".join(f"`{n}`" for n in names[:4]) + (", ..." if len(names) > 4 else "")
        ck.error(DuplicateDefinition(
            f"robot `{name}` has {len(names)} joint name{'s' if len(names) > 1 else ''} "
            f"that robot `{other}` has too ({listed}); joint names must be unique in a "
            f"scene: load one of them with a prefix (`robot {name} from "
            f"\"{item.path.value}\" prefix \"{name}_\"`)",
            item.name.span, [Note(f"robot `{other}` is here", ck.decls[other].span)]))
    if base_initial is not None:
        base_coords = [c for c in coordinates if c.joint == name]
        for c, v in zip(base_coords, base_initial, strict=True):
            ck.initial[c.name] = (v, item.span)
    groups: dict[str, tuple[str, ...]] = {}
    for stmt in item.body:
        try:
            if isinstance(stmt, syntax.Group):
                if not ck.owns(stmt.name, stmt):
                    continue
                groups[stmt.name.name] = group(ck, stmt, model, name)
                ck.decls[stmt.name.name].value = groups[stmt.name.name]
        except SpecError as e:
            ck.error(e)
    for stmt in item.body:
        try:
            if isinstance(stmt, syntax.Initial):
                initial(ck, stmt, name)
            elif isinstance(stmt, syntax.JointWeight):
                joint_weight(ck, stmt, name)
        except SpecError as e:
            ck.error(e)
    controls = [s for s in item.body if isinstance(s, syntax.Control)]
    for extra in controls[1:]:
        ck.error(DuplicateDefinition("a robot has one `control` statement", extra.span,
                                     [Note("the first is here", controls[0].span)]))
    if controls:
        try:
            control(ck, controls[0], model, name)
        except SpecError as e:
            ck.error(e)
    ck.decls[name].value = ir.Robot(
        name, item.path.value, tuple(groups.items()), model.joint_names, base_pos,
        base_quat, item.span, base_kind=base_kind,
        prefix=item.prefix.value if item.prefix is not None else "")


def _unknown_joint(ck: Context, j: syntax.Ident, model: Any, robot: str) -> SpecError:
    if j.name in ck.followers:
        return BadValue(f"joint `{j.name}` follows joint `{ck.followers[j.name]}` (a mimic "
                        "joint): it moves with it and has no coordinate of its own", j.span)
    names = [c.name for c in model.coordinates]
    return UnknownName(f"robot `{robot}` has no joint `{j.name}`" + did_you_mean(j.name, names),
                       j.span)


def group(ck: Context, stmt: syntax.Group, model: Any, robot: str) -> tuple[str, ...]:
    joints: list[str] = []
    names = {c.name for c in model.coordinates}
    for j in stmt.joints:
        if j.name not in names:
            ck.error(_unknown_joint(ck, j, model, robot))
            continue
        if j.name in joints:
            ck.error(DuplicateDefinition(f"joint `{j.name}` is twice in group "
                                            f"`{stmt.name.name}`", j.span))
            continue
        joints.append(j.name)
    return tuple(joints)


def control(ck: Context, stmt: syntax.Control, model: Any, robot: str) -> None:
    """Lock every coordinate of `robot` that `stmt` does not list (by joint or group; a
    joint with several coordinates, such as the base named after the robot, by its name).
    A joint with several coordinates moves or is locked as a whole."""
    moving: set[str] = set()
    whole = {c.joint for c in ck.coordinates[robot] if not model.joint(c.joint).scalar}
    for n in stmt.names:
        if n.name in ck.followers:
            raise _unknown_joint(ck, n, model, robot)
        if n.name in whole:  # a base (named after the robot) or a ball joint: all of it
            moving.update(c.name for c in ck.coordinates[robot] if c.joint == n.name)
            continue
        joints = ck.joints_of(n, robot)
        if joints is None:
            continue
        moving.update(joints)
    by_joint: dict[str, list[str]] = {}
    for c in ck.coordinates[robot]:
        by_joint.setdefault(c.joint, []).append(c.name)
    for joint, coords in by_joint.items():
        listed = [c for c in coords if c in moving]
        if listed and len(listed) != len(coords):
            raise BadValue(f"`control` moves some coordinates of joint `{joint}` "
                           f"({', '.join(listed)}) but not the others: a joint moves or is "
                           "locked as a whole", stmt.span)
        if not listed:
            ck.locked.update(coords)
    if not moving:
        raise BadValue(f"`control` of robot `{robot}` moves no joint", stmt.span)


def initial(ck: Context, stmt: syntax.Initial, robot: str) -> None:
    joints = ck.joints_of(stmt.target, robot)
    if not joints:
        return
    values = ck.sized(stmt.value, len(joints), ck.joint_dims(joints),
                        "an initial configuration")
    for j, v in zip(joints, values, strict=True):
        ck.initial[j] = (v.value, stmt.span)  # type: ignore[union-attr]


def joint_weight(ck: Context, stmt: syntax.JointWeight, robot: str) -> None:
    if stmt.target.name in ck.velocity_only:  # a base's `_v`, a ball's `_wx`
        names: tuple[str, ...] = (stmt.target.name,)
    else:
        names = ck.joints_of(stmt.target, robot) or ()
        if not names:
            return
    values = ck.sized(stmt.value, len(names), PLAIN, "a joint weight", runtime=True)
    for j, v in zip(names, values, strict=True):
        w = ck.runtime_weight(j, v, stmt.value.span)  # a runtime parameter: its default
        # the cascade works in sqrt(weight) qdot: far outside this range rounding, not the
        # weights, decides the answer (1e-50 moved the arm away from its target); the
        # controller refuses a runtime weight outside it (REJECTED_INPUT, docs/abi.md)
        if not ir.JOINT_WEIGHT_RANGE[0] <= w <= ir.JOINT_WEIGHT_RANGE[1]:
            raise BadValue(f"a joint weight must be between {ir.JOINT_WEIGHT_RANGE[0]:g} and "
                           f"{ir.JOINT_WEIGHT_RANGE[1]:g}, got {w:g}", stmt.value.span)
        ck.weights[j] = w
