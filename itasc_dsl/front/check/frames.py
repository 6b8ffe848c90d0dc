"""Objects (`object`), frames on the world, objects and robot parts (`frame`), and the
`scene` file."""

from __future__ import annotations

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
        else:
            if item.part is None or item.part_name is None:
                raise WrongType(f"a frame on robot `{on}` names a part: `on {on} site "
                                f"NAME` or `on {on} link NAME`", item.on.span)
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
