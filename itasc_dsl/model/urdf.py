"""URDF -> joints and frames, with the URDF specification's semantics (tests compare them
with Pinocchio's and MuJoCo's readings of generated files).

Read: links (each a frame, kind ``link``); joints ``revolute``, ``continuous``,
``prismatic``, ``fixed`` (merged into its parent), ``floating`` (a free joint: position
and quaternion) and ``planar`` (x, y in the plane normal to its axis, and the rotation
about it), each with ``origin`` (``xyz``, ``rpy`` = Rz(yaw) Ry(pitch) Rx(roll)), ``axis``
(normalised; default x), ``limit`` (``lower``, ``upper``, ``velocity``; required for
revolute and prismatic joints, as urdfdom requires) and ``mimic`` (``joint``,
``multiplier`` 1, ``offset`` 0: followed exactly); a link's mass and centre of mass from
``<inertial>`` (``<origin xyz>``, ``<mass value>``). Joints are numbered depth first from
the root link, children in the order of the file. Iterative: a chain of thousands of
links is read like a short one.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from .geometry import as_tuple, homogeneous, rpy_matrix, unit, zaxis_matrix
from .tree import Body, Frame, Joint, Mimic, RobotLoadError, RobotModel, finish

_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


def _numbers(given: str, what: str, text: str | None, default: tuple[float, ...]
             ) -> tuple[float, ...]:
    if text is None:
        return default
    try:
        vals = tuple(float(v) for v in text.split())
    except ValueError:
        vals = ()
    if len(vals) != len(default) or not all(math.isfinite(v) for v in vals):
        raise RobotLoadError(f"robot file '{given}': {what}='{text}' must be "
                             f"{len(default)} finite numbers")
    return vals


def _number(given: str, what: str, text: str | None, default: float) -> float:
    return _numbers(given, what, text, (default,))[0]


def read(root: ET.Element, given: str) -> RobotModel:
    links = [e for e in root if e.tag == "link"]
    link_names = [e.get("name") for e in links]
    if any(not n for n in link_names):
        raise RobotLoadError(f"robot file '{given}': a <link> has no name")
    if len(set(link_names)) != len(link_names):
        dup = sorted({n for n in link_names if link_names.count(n) > 1})
        raise RobotLoadError(f"robot file '{given}': links named twice: {', '.join(dup)}")
    known = set(link_names)
    children: dict[str, list[ET.Element]] = {}
    parent_of: dict[str, str] = {}
    for j in (e for e in root if e.tag == "joint"):
        name, jtype = j.get("name"), j.get("type")
        if not name:
            raise RobotLoadError(f"robot file '{given}': a <joint> has no name")
        if jtype not in _TYPES:
            raise RobotLoadError(f"unsupported joint type '{jtype}' of joint '{name}'"
                                 f" (supported: {', '.join(_TYPES)})")
        p, c = j.find("parent"), j.find("child")
        parent = p.get("link") if p is not None else None
        child = c.get("link") if c is not None else None
        for role, link in (("parent", parent), ("child", child)):
            if link not in known:
                raise RobotLoadError(f"joint '{name}' of '{given}': its {role} link "
                                     f"'{link}' is not a <link> of the file")
        if child in parent_of:
            raise RobotLoadError(f"robot file '{given}': link '{child}' is the child of "
                                 f"two joints (a URDF is a tree)")
        parent_of[child] = parent  # type: ignore[index]
        children.setdefault(parent, []).append(j)  # type: ignore[arg-type]
    roots = [n for n in link_names if n not in parent_of]
    if len(roots) != 1:
        raise RobotLoadError(f"robot file '{given}': " + (
            "its joints form a cycle (no root link)" if not roots else
            f"{len(roots)} root links ({', '.join(roots[:5])}); a URDF has one"))
    joints: list[Joint] = []
    frames: list[Frame] = []
    bodies: list[Body] = []
    by_name = dict(zip(link_names, links, strict=True))
    # depth first, children in the file's order: (link, parent joint index, pose of the
    # link in that joint's frame), or a joint still to read (its element, the parent
    # link's joint and pose); a joint is numbered when its child's subtree comes next
    stack: list[tuple] = [("link", roots[0], -1, np.eye(4))]
    while stack:
        item = stack.pop()
        if item[0] == "joint":
            _, j, pj, T, root_joint = item
            stack.append(("link", *_joint(j, pj, T, given, joints, root_joint)))
            continue
        _, link, pj, T = item
        frames.append(Frame(link, "link", pj, as_tuple(T)))
        body = _mass(by_name[link], link, pj, T, given)
        if body is not None:
            bodies.append(body)
        stack.extend(("joint", j, pj, T, link == roots[0])
                     for j in reversed(children.get(link, [])))
    if len(frames) != len(link_names):
        raise RobotLoadError(f"robot file '{given}': links not connected to the root "
                             f"'{roots[0]}' (a cycle among the others)")
    return finish(root.get("name") or "", given, joints, frames, [], bodies)


def _mass(elem: ET.Element, link: str, pj: int, T: np.ndarray, given: str) -> Body | None:
    """Link `link`'s mass and centre of mass in joint pj's frame (T: the link's pose in
    it); None for a link without mass."""
    inertial = elem.find("inertial")
    if inertial is None:
        return None
    m = inertial.find("mass")
    mass = _number(given, f"inertial mass of link '{link}'",
                   m.get("value") if m is not None else None, 0.0)
    o = inertial.find("origin")
    xyz = _numbers(given, f"inertial origin xyz of link '{link}'",
                   o.get("xyz") if o is not None else None, (0.0, 0.0, 0.0))
    if not mass > 0:
        return None
    c = T @ np.array([*xyz, 1.0])
    return Body(link, pj, mass, (float(c[0]), float(c[1]), float(c[2])))


def _joint(j: ET.Element, pj: int, T: np.ndarray, given: str, joints: list[Joint],
           root_joint: bool) -> tuple[str, int, np.ndarray]:
    name, jtype = j.get("name") or "", j.get("type") or ""
    child = j.find("child").get("link")  # type: ignore[union-attr]
    o = j.find("origin")
    xyz = _numbers(given, f"origin xyz of joint '{name}'",
                   o.get("xyz") if o is not None else None, (0.0, 0.0, 0.0))
    rpy = _numbers(given, f"origin rpy of joint '{name}'",
                   o.get("rpy") if o is not None else None, (0.0, 0.0, 0.0))
    origin = T @ homogeneous(rpy_matrix(*rpy), xyz)
    if jtype == "fixed":
        return child, pj, origin  # type: ignore[return-value]
    a = j.find("axis")
    raw = _numbers(given, f"axis of joint '{name}'", a.get("xyz") if a is not None else None,
                   (1.0, 0.0, 0.0))
    try:
        axis = tuple(float(v) for v in unit(raw, "axis"))
    except ValueError:
        raise RobotLoadError(f"joint '{name}' of '{given}': its axis {list(raw)} is "
                             "zero") from None
    lim = j.find("limit")
    velocity = math.inf
    if lim is not None:
        velocity = _number(given, f"limit velocity of joint '{name}'", lim.get("velocity"),
                           0.0)
        if not velocity > 0:  # URDF without a velocity limit (0 by default)
            velocity = math.inf
    lower, upper = -math.inf, math.inf
    if jtype in ("revolute", "prismatic"):
        if lim is None:
            raise RobotLoadError(f"joint '{name}' of '{given}' is {jtype} but has no "
                                 "<limit> (URDF requires one)")
        lower = _number(given, f"limit lower of joint '{name}'", lim.get("lower"), 0.0)
        upper = _number(given, f"limit upper of joint '{name}'", lim.get("upper"), 0.0)
        if lower > upper:
            raise RobotLoadError(f"joint '{name}' of '{given}': limit lower {lower:g} is "
                                 f"above upper {upper:g}")
    mimic = None
    m = j.find("mimic")
    if m is not None:
        if not m.get("joint"):
            raise RobotLoadError(f"joint '{name}' of '{given}': <mimic> without a joint")
        mimic = Mimic(m.get("joint"),  # type: ignore[arg-type]
                      _number(given, f"mimic multiplier of joint '{name}'",
                              m.get("multiplier"), 1.0),
                      _number(given, f"mimic offset of joint '{name}'", m.get("offset"), 0.0))
    kind = {"revolute": "revolute", "continuous": "continuous", "prismatic": "prismatic",
            "floating": "free", "planar": "planar"}[jtype]
    child_pose = np.eye(4)
    if kind == "free" and not root_joint:
        raise RobotLoadError(f"joint '{name}' of '{given}': a floating joint is supported "
                             "only at the root link (a floating base)")
    if kind == "planar":
        # the joint's frame has its z along the plane's normal
        align = homogeneous(zaxis_matrix(axis))
        origin = origin @ align
        child_pose = align.T
        axis = (0.0, 0.0, 1.0)
    joints.append(Joint(name, kind, pj, as_tuple(origin), axis, lower, upper,  # type: ignore
                        velocity, mimic))
    return child, len(joints) - 1, child_pose  # type: ignore[return-value]
