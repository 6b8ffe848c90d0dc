"""`robot` statements: load the model file, its joints, groups, initial values, weights and
base pose."""

from __future__ import annotations

from typing import Any

from ...errors import BadValue, DuplicateDefinition, ModelProblem, SpecError, UnknownName
from .. import ir, syntax
from ..diagnostics import Note, did_you_mean
from ..units import (
    PLAIN,
)
from .context import Context


def robot(ck: Context, item: syntax.Robot) -> None:
    from ...model import robot as robot_files

    name = item.name.name
    path = ck.source.directory / item.path.value
    try:
        model = robot_files.load_robot(path, name=name)
    except robot_files.RobotLoadError as e:
        ck.broken.add(name)
        raise ModelProblem(f"cannot load robot model `{item.path.value}`: {e}",
                           item.path.span) from None
    except Exception as e:  # noqa: BLE001 - a model reader must never crash the checker
        ck.broken.add(name)
        raise ModelProblem(f"cannot load robot model `{item.path.value}`: "
                           f"{type(e).__name__}: {e}", item.path.span) from None
    ck.robot_models[name] = model
    clashes: dict[str, list[str]] = {}
    for joint in model.joints:
        if joint.name in ck.joint_owner:
            clashes.setdefault(ck.joint_owner[joint.name], []).append(joint.name)
            continue
        ck.joint_owner[joint.name] = name
        ck.joint_spans[joint.name] = item.name.span
    for other, names in clashes.items():
        listed = ", ".join(f"`{n}`" for n in names[:4]) + (", ..." if len(names) > 4 else "")
        ck.error(DuplicateDefinition(
            f"robot `{name}` has {len(names)} joint name{'s' if len(names) > 1 else ''} "
            f"of robot `{other}` ({listed}); joint names must be unique in a scene",
            item.name.span, [Note(f"robot `{other}` is here", ck.decls[other].span)]))
    groups: dict[str, tuple[str, ...]] = {}
    base_pos, base_quat = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)
    for stmt in item.body:
        try:
            if isinstance(stmt, syntax.Group):
                if not ck.owns(stmt.name, stmt):
                    continue
                groups[stmt.name.name] = group(ck, stmt, model, name)
                ck.decls[stmt.name.name].value = groups[stmt.name.name]
            elif isinstance(stmt, syntax.Base):
                base_pos = ck.position(stmt.position)
                base_quat = ck.orientation(stmt.orientation)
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
    ck.decls[name].value = ir.Robot(name, item.path.value, tuple(groups.items()),
                                      model.joint_names, base_pos, base_quat, item.span)


def group(ck: Context, stmt: syntax.Group, model: Any, robot: str) -> tuple[str, ...]:
    joints: list[str] = []
    for j in stmt.joints:
        if j.name not in model.joint_names:
            ck.error(UnknownName(f"robot `{robot}` has no joint `{j.name}`"
                                    + did_you_mean(j.name, model.joint_names), j.span))
            continue
        if j.name in joints:
            ck.error(DuplicateDefinition(f"joint `{j.name}` is twice in group "
                                            f"`{stmt.name.name}`", j.span))
            continue
        joints.append(j.name)
    return tuple(joints)


def initial(ck: Context, stmt: syntax.Initial, robot: str) -> None:
    joints = ck.joints_of(stmt.target, robot)
    if not joints:
        return
    values = ck.sized(stmt.value, len(joints), ck.joint_dims(joints),
                        "an initial configuration")
    for j, v in zip(joints, values, strict=True):
        ck.initial[j] = (v.value, stmt.span)  # type: ignore[union-attr]


#: accepted joint weights (`weight J = value` in a robot block)
JOINT_WEIGHT_RANGE = (1e-6, 1e6)


def joint_weight(ck: Context, stmt: syntax.JointWeight, robot: str) -> None:
    joints = ck.joints_of(stmt.target, robot)
    if not joints:
        return
    values = ck.sized(stmt.value, len(joints), PLAIN, "a joint weight")
    for j, v in zip(joints, values, strict=True):
        w = ck.positive(v.value, stmt.value.span, "a joint weight")  # type: ignore
        # the cascade works in sqrt(weight) qdot: far outside this range rounding, not the
        # weights, decides the answer (1e-50 moved the arm away from its target)
        if not JOINT_WEIGHT_RANGE[0] <= w <= JOINT_WEIGHT_RANGE[1]:
            raise BadValue(f"a joint weight must be between {JOINT_WEIGHT_RANGE[0]:g} and "
                           f"{JOINT_WEIGHT_RANGE[1]:g}, got {w:g}", stmt.value.span)
        ck.weights[j] = w
