"""Objects (`object`), frames on the world, objects and robot parts (`frame`), and the
`scene` file."""

from __future__ import annotations

import math

from ...errors import ModelProblem, UnknownName, WrongType
from .. import ir, syntax
from ..diagnostics import did_you_mean
from .context import Context


def object_(ck: Context, item: syntax.Object) -> None:
    pos = ck.position(item.position)
    quat = ck.orientation(item.orientation)
    pname = twist = None
    if item.is_param:
        pname = f"{item.name.name}.pose"
        ck.params.append(ir.Parameter(
            pname, 7, pos + quat, f"{item.name.name} pose: x y z qw qx qy qz", item.span))
    if item.has_twist:  # docs/uncertainty.md: a known motion, compensated by feed-forward
        if not item.is_param:
            raise WrongType(f"`twist` is the rate of a runtime pose: write `object "
                            f"{item.name.name} param twist at ...`", item.span)
        twist = f"{item.name.name}.twist"
        ck.params.append(ir.Parameter(
            twist, 6, (0.0,) * 6, f"{item.name.name} twist: vx vy vz wx wy wz (world frame, "
            "m/s and rad/s)", item.span))
    ck.decls[item.name.name].value = ir.Object(item.name.name, pos, quat, pname,
                                                 item.span, twist=twist)


def frame(ck: Context, item: syntax.Frame) -> None:
    on = item.on.name
    pos = ck.position(item.position)
    quat = ck.orientation(item.orientation)
    if on == "world":
        if item.part is not None:
            raise WrongType(f"the world has no {item.part}s; write `on world` alone",
                            item.span)
        value = ir.Frame(item.name.name, "world", "world", None, None, pos, quat, item.span)
    else:
        decl = ck.lookup(item.on, ("object", "robot"), "object or a robot")
        if decl is None:
            ck.broken.add(item.name.name)
            return
        if decl.kind == "object":
            if item.part is not None:
                raise WrongType(f"`{on}` is an object; `{item.part}` applies to robots",
                                item.span)
            value = ir.Frame(item.name.name, "object", on, None, None, pos, quat,
                             item.span)
        elif item.part == "com":
            value = _com_frame(ck, item, on)
            if value is None:
                return
        else:
            if item.part is None or item.part_name is None:
                raise WrongType(f"a frame on robot `{on}` names a part: `on {on} site "
                                f"NAME`, `on {on} link NAME` or `on {on} com`", item.on.span)
            model = ck.robot_models.get(on)
            if model is not None:
                names = model.site_names if item.part == "site" else model.link_names
                if item.part_name.name not in names:
                    other = "link" if item.part == "site" else "site"
                    others = model.link_names if item.part == "site" else model.site_names
                    hint = (f"; it has a {other} `{item.part_name.name}`: write `on {on} "
                            f"{other} {item.part_name.name}`"
                            if item.part_name.name in others else
                            did_you_mean(item.part_name.name, names))
                    raise UnknownName(
                        f"robot `{on}` has no {item.part} `{item.part_name.name}`" + hint,
                        item.part_name.span)
            value = ir.Frame(item.name.name, "robot", on, item.part, item.part_name.name,
                             pos, quat, item.span)
    ck.decls[item.name.name].value = value


def _com_frame(ck: Context, item: syntax.Frame, robot: str) -> ir.Frame | None:
    """``frame F on ROBOT com [GROUP]``: at the centre of mass of the robot (or of the
    links the group's joints carry), with the world's orientation; no offset."""
    if item.position is not None or item.orientation is not None:
        raise WrongType("a centre-of-mass frame has no offset: it is at the centre of mass, "
                        "with the world's orientation", item.span)
    group = None
    if item.part_name is not None:
        joints = ck.joints_of(item.part_name, robot)
        if joints is None:
            ck.broken.add(item.name.name)
            return None
        group = item.part_name.name
    model = ck.robot_models.get(robot)
    if model is not None:
        bodies = [b for b in model.bodies if group is None
                  or (b.parent >= 0 and model.joints[b.parent].name in joints)]
        unknown = [b.name or "(unnamed)" for b in bodies if math.isnan(b.mass)]
        if unknown:
            raise ModelProblem(
                f"the centre of mass of robot `{robot}` needs the mass of "
                + ", ".join(f"`{n}`" for n in unknown[:3]) + (" ..." if len(unknown) > 3
                                                                else "")
                + ", which its file leaves to be computed from the geoms (MuJoCo's "
                "inertiafromgeom); itascc reads masses from `<inertial>` only: give "
                + ("it one" if len(unknown) == 1 else "each one"), item.span)
        mass = sum(b.mass for b in bodies)
        if mass <= 0:
            raise ModelProblem(f"robot `{robot}` has no mass "
                               + (f"on the joints of `{group}`" if group else "in its model")
                               + " (its file gives none)", item.span)
    return ir.Frame(item.name.name, "robot", robot, "com", group, (0.0, 0.0, 0.0),
                    (1.0, 0.0, 0.0, 0.0), item.span)


def scene(ck: Context) -> str | None:
    scenes = [i for i in ck.spec.items if isinstance(i, syntax.Scene)]
    if not scenes:
        return None
    path = ck.source.directory / scenes[0].path.value
    if not path.is_file():
        ck.error(ModelProblem(f"scene file `{scenes[0].path.value}` not found "
                                 f"(looked in `{ck.source.directory}`)",
                                 scenes[0].path.span))
    return scenes[0].path.value
