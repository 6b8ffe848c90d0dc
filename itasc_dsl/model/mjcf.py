"""MJCF -> joints and frames, with MuJoCo's semantics (its XML reference; tests compare
every attribute read here with MuJoCo's compiled model on generated files).

Read: ``<compiler angle eulerseq autolimits>``; ``<default>`` classes (nested, with
``class`` and ``childclass``; the top one is ``main``) for joints and sites; bodies and
``<frame>`` elements with ``pos`` and one of ``quat``, ``axisangle`` (any non-zero axis
length), ``euler`` (in ``eulerseq``), ``xyaxes``, ``zaxis``; joints (``hinge``,
``slide``, ``ball``, ``free`` / ``<freejoint>``) with ``pos``, ``axis``, ``range``,
``limited`` and ``ref`` (the body is at its pose in the file when the joint is at
``ref``: the joint moves it by ``q - ref``); several joints in one body, applied in order
as MuJoCo does; sites; ``<include>`` (``xmlfiles``); velocity limits from
``<custom><numeric name="itasc/velocity_limit/JOINT" data="v"/>``; couplings:
``<equality><joint>`` with a linear polynomial becomes a mimic joint, every other
equality and every tendon is reported as not honoured; masses from ``<inertial pos
mass>`` (a body whose mass MuJoCo computes from its geoms, with no ``<inertial>`` or
``<compiler inertiafromgeom="true">``, is marked: its mass is NaN).

The walk over the bodies is iterative: a tree nested thousands of levels deep is read
like a flat one.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .geometry import (
    as_tuple,
    axis_angle,
    euler_matrix,
    homogeneous,
    quat_matrix,
    rotation_about,
    translation,
    unit,
    xyaxes_matrix,
    zaxis_matrix,
)
from .tree import Body, Coupling, Frame, Joint, Mimic, RobotLoadError, RobotModel, finish
from .xmlfiles import inline_includes

_VELOCITY_PREFIX = "itasc/velocity_limit/"
_ORIENTATIONS = ("quat", "axisangle", "euler", "xyaxes", "zaxis")
_JOINT_TYPES = {"hinge": "revolute", "slide": "prismatic", "ball": "ball", "free": "free"}


class _Reader:
    def __init__(self, root: ET.Element, given: str) -> None:
        self.given = given
        self.degree = True  # MuJoCo's default
        self.eulerseq = "xyz"
        self.autolimits = True
        self.fromgeom = "auto"  # MuJoCo's default: from the geoms where no <inertial>
        for comp in root.iter("compiler"):
            angle = comp.get("angle")
            if angle is not None:
                if angle not in ("degree", "radian"):
                    self.fail(f"<compiler angle='{angle}'> must be 'degree' or 'radian'")
                self.degree = angle == "degree"
            seq = comp.get("eulerseq")
            if seq is not None:
                if len(seq) != 3 or any(ch not in "xyzXYZ" for ch in seq):
                    self.fail(f"<compiler eulerseq='{seq}'> must be three of x, y, z, X, Y, Z")
                self.eulerseq = seq
            auto = comp.get("autolimits")
            if auto is not None:
                self.autolimits = auto == "true"
            fromgeom = comp.get("inertiafromgeom")
            if fromgeom is not None:
                self.fromgeom = fromgeom
        self.classes = self._defaults(root)
        self.velocity = self._velocity_limits(root)
        self.joints: list[Joint] = []
        self.frames: list[Frame] = []
        self.bodies: list[Body] = []
        self.refs: dict[str, float] = {}
        self.home: dict[str, tuple[float, ...]] = {}

    def fail(self, message: str) -> None:
        raise RobotLoadError(f"robot file '{self.given}': {message}")

    # ---- values

    def numbers(self, elem: ET.Element, attr: str, text: str, n: int | None) -> list[float]:
        try:
            vals = [float(v) for v in text.split()]
        except ValueError:
            vals = []
            self.fail(f"{self.where(elem)}: {attr}='{text}' is not a list of numbers")
        if (n is not None and len(vals) != n) or not all(math.isfinite(v) for v in vals):
            self.fail(f"{self.where(elem)}: {attr}='{text}' must be {n} finite numbers")
        return vals

    @staticmethod
    def where(elem: ET.Element) -> str:
        name = elem.get("name")
        return f"<{elem.tag} name='{name}'>" if name else f"<{elem.tag}> (unnamed)"

    def angle(self, v: float) -> float:
        return math.radians(v) if self.degree else v

    def attrs(self, elem: ET.Element, cls: str) -> dict[str, str]:
        """Attributes of a joint or site: its class's defaults, then its own."""
        tag = "joint" if elem.tag == "freejoint" else elem.tag
        own = elem.get("class")
        name = own if own is not None else cls
        if name not in self.classes:
            self.fail(f"{self.where(elem)}: unknown default class '{name}'"
                      + ("" if own is None else "; classes: " + ", ".join(sorted(self.classes))))
        out = dict(self.classes[name].get(tag, {}))
        if any(k in elem.attrib for k in _ORIENTATIONS):  # its own orientation replaces
            for k in _ORIENTATIONS:
                out.pop(k, None)
        out.update(elem.attrib)
        return out

    def pose(self, elem: ET.Element, a: dict[str, str] | None = None) -> np.ndarray:
        """(4, 4) pose of a body, frame or site in its parent, from pos and orientation."""
        a = elem.attrib if a is None else a
        given = [k for k in _ORIENTATIONS if k in a]
        if len(given) > 1:
            self.fail(f"{self.where(elem)}: several orientations ({', '.join(given)}); "
                      "MuJoCo allows one")
        p = self.numbers(elem, "pos", a["pos"], 3) if "pos" in a else [0.0, 0.0, 0.0]
        R = np.eye(3)
        try:
            if given:
                k = given[0]
                if k == "quat":
                    R = quat_matrix(self.numbers(elem, k, a[k], 4))
                elif k == "axisangle":
                    v = self.numbers(elem, k, a[k], 4)
                    R = axis_angle(v[:3], self.angle(v[3]))
                elif k == "euler":
                    v = self.numbers(elem, k, a[k], 3)
                    R = euler_matrix([self.angle(x) for x in v], self.eulerseq)
                elif k == "xyaxes":
                    R = xyaxes_matrix(self.numbers(elem, k, a[k], 6))
                else:
                    R = zaxis_matrix(self.numbers(elem, k, a[k], 3))
        except ValueError as e:
            self.fail(f"{self.where(elem)}: {e}")
        return homogeneous(R, p)

    # ---- defaults and custom

    def _defaults(self, root: ET.Element) -> dict[str, dict[str, dict[str, str]]]:
        classes: dict[str, dict[str, dict[str, str]]] = {"main": {}}
        stack: list[tuple[ET.Element, str | None]] = [(d, None) for d in root.findall("default")]
        while stack:
            elem, parent = stack.pop()
            name = elem.get("class") or ("main" if parent is None else None)
            if name is None:
                self.fail("a nested <default> needs a class attribute")
            if parent is not None and name in classes:
                self.fail(f"default class '{name}' is defined twice")
            inherited = {t: dict(a) for t, a in classes.get(parent or "", {}).items()}
            mine = classes.get(name, {}) if parent is None else {}
            for t, a in mine.items():
                inherited.setdefault(t, {}).update(a)
            for child in elem:
                if child.tag == "default":
                    continue
                inherited.setdefault(child.tag, {}).update(child.attrib)
            classes[name] = inherited
            stack.extend((c, name) for c in elem.findall("default"))
        return classes

    def _velocity_limits(self, root: ET.Element) -> dict[str, float]:
        out: dict[str, float] = {}
        for custom in root.iter("custom"):
            for num in custom.iter("numeric"):
                nm = num.get("name", "")
                if nm.startswith(_VELOCITY_PREFIX):
                    try:
                        out[nm[len(_VELOCITY_PREFIX):]] = float(num.get("data", "").split()[0])
                    except (ValueError, IndexError):
                        self.fail(f"custom numeric '{nm}' must hold one number, got "
                                  f"'{num.get('data')}'")
        return out

    # ---- the tree

    def walk(self, worldbody: ET.Element) -> None:
        # (element, parent joint, pose of the element's parent frame in that joint's
        # frame, inherited childclass, inside the worldbody itself)
        stack: list[tuple[ET.Element, int, np.ndarray, str, bool]] = [
            (c, -1, np.eye(4), worldbody.get("childclass", "main"), True)
            for c in reversed(list(worldbody))]
        while stack:
            elem, pj, T, cls, top = stack.pop()
            if elem.tag == "body":
                stack.extend(self.body(elem, pj, T, cls, top))
            elif elem.tag == "frame":
                inner = T @ self.pose(elem)
                fcls = elem.get("childclass", cls)
                if fcls not in self.classes:
                    self.fail(f"{self.where(elem)}: unknown default class '{fcls}'")
                stack.extend((c, pj, inner, fcls, top) for c in reversed(list(elem)))
            elif elem.tag == "site":
                self.site(elem, pj, T, cls)
            elif elem.tag in ("joint", "freejoint"):
                self.fail(f"{self.where(elem)} must be inside a <body>")

    def site(self, elem: ET.Element, pj: int, T: np.ndarray, cls: str) -> None:
        a = self.attrs(elem, cls)
        name = elem.get("name")
        if name:
            self.frames.append(Frame(name, "site", pj, as_tuple(T @ self.pose(elem, a))))

    def body(self, elem: ET.Element, pj: int, T: np.ndarray, cls: str, top: bool) -> list:
        bcls = elem.get("childclass", cls)
        if bcls not in self.classes:
            self.fail(f"{self.where(elem)}: unknown default class '{bcls}'")
        T = T @ self.pose(elem)
        ball = False
        for j in elem:
            if j.tag not in ("joint", "freejoint"):
                continue
            if ball and self.attrs(j, bcls).get("type", "hinge") != "slide":
                self.fail(f"{self.where(elem)}: a rotation follows a ball joint in the same "
                          "body (MuJoCo refuses this)")
            pj, T = self.joint(j, elem, pj, T, bcls, top)
            ball = ball or self.joints[pj].kind == "ball"
        name = elem.get("name")
        if name:
            self.frames.append(Frame(name, "link", pj, as_tuple(T)))
        _mass(self, elem, pj, T)
        return [(c, pj, T, bcls, False) for c in reversed(list(elem))
                if c.tag in ("body", "frame", "site")]

    def joint(self, j: ET.Element, body: ET.Element, pj: int, T: np.ndarray, cls: str,
              top: bool) -> tuple[int, np.ndarray]:
        a = self.attrs(j, cls)
        kind = "free" if j.tag == "freejoint" else a.get("type", "hinge")
        if kind not in _JOINT_TYPES:
            self.fail(f"{self.where(j)}: unknown joint type '{kind}'")
        name = j.get("name")
        if not name:
            self.fail(f"a joint of {self.where(body)} has no name (the controller's joints "
                      "are named)")
        kind = _JOINT_TYPES[kind]
        if kind == "free":
            if not top or pj != -1:
                self.fail(f"{self.where(j)}: a free joint must be in a body of the "
                          "<worldbody> (as MuJoCo requires)")
            # the free joint's coordinates are the body's world pose: the file's pose is
            # their default value (MuJoCo's qpos0), not a fixed placement
            self.joints.append(Joint(name, "free", -1, as_tuple(np.eye(4)), (0.0, 0.0, 1.0),
                                     -math.inf, math.inf, self.velocity.get(name, math.inf)))
            self.home[name] = _pose_coordinates(T)
            return len(self.joints) - 1, np.eye(4)
        p = self.numbers(j, "pos", a["pos"], 3) if "pos" in a else [0.0, 0.0, 0.0]
        axis = (0.0, 0.0, 1.0)
        if kind != "ball":
            raw = self.numbers(j, "axis", a["axis"], 3) if "axis" in a else [0.0, 0.0, 1.0]
            try:
                axis = tuple(float(v) for v in unit(raw, "axis"))
            except ValueError:
                self.fail(f"{self.where(j)}: its axis {raw} is zero")
        lower, upper = self.limits(j, a, kind)
        ref = float(a["ref"]) if "ref" in a and kind != "ball" else 0.0
        if kind == "revolute":
            ref = self.angle(ref)
            shift = homogeneous(rotation_about(axis, -ref))
        elif kind == "prismatic":
            shift = translation(-ref * np.asarray(axis))
        else:
            shift = np.eye(4)
        self.refs[name] = ref
        placement = T @ translation(p) @ shift
        if kind == "revolute" and lower == -math.inf and upper == math.inf:
            kind = "continuous"
        self.joints.append(Joint(name, kind, pj, as_tuple(placement), axis,  # type: ignore
                                 lower, upper, self.velocity.get(name, math.inf)))
        return len(self.joints) - 1, translation(-np.asarray(p))

    def limits(self, j: ET.Element, a: dict[str, str], kind: str) -> tuple[float, float]:
        limited = a.get("limited", "auto")
        if limited not in ("auto", "true", "false"):
            self.fail(f"{self.where(j)}: limited='{limited}' must be true, false or auto")
        if "range" in a and limited == "auto" and not self.autolimits:
            self.fail(f"{self.where(j)} has a range but no `limited` and "
                      "<compiler autolimits='false'> (MuJoCo refuses this)")
        if limited == "false" or (limited == "auto" and "range" not in a) or kind == "ball":
            return -math.inf, math.inf
        lo, hi = self.numbers(j, "range", a.get("range", "0 0"), 2)
        if not lo < hi:
            self.fail(f"{self.where(j)}: range [{lo:g}, {hi:g}] is "
                      + ("inverted" if lo > hi else "empty")
                      + " (MuJoCo then leaves the joint unlimited, or refuses it with "
                      "limited='true'); write the lower limit first")
        if kind == "revolute":
            lo, hi = self.angle(lo), self.angle(hi)
        return lo, hi

    # ---- couplings

    def couplings(self, root: ET.Element) -> list[Coupling]:
        out: list[Coupling] = []
        names = {jt.name: i for i, jt in enumerate(self.joints)}
        for eq in root.iter("equality"):
            for c in eq:
                label = c.get("name") or f"{c.get('joint1') or c.get('body1') or ''}"
                if c.get("active", "true") == "false":
                    continue
                if c.tag != "joint":
                    out.append(Coupling(f"equality {c.tag}", label,
                                        "only <equality><joint> couplings are honoured"))
                    continue
                j1, j2 = c.get("joint1"), c.get("joint2")
                coef = self.numbers(c, "polycoef", c.get("polycoef", "0 1 0 0 0"), 5)
                if j1 not in names:
                    self.fail(f"<equality><joint> refers to joint '{j1}', which does not exist")
                if not j2:
                    out.append(Coupling("equality joint", label or j1,
                                        "without joint2 it fixes the joint; not honoured"))
                    continue
                if j2 not in names:
                    self.fail(f"<equality><joint> refers to joint '{j2}', which does not exist")
                if any(coef[2:]):
                    out.append(Coupling("equality joint", label or j1,
                                        "a polynomial of degree > 1 is not honoured"))
                    continue
                # MuJoCo: q1 - ref1 = c0 + c1 (q2 - ref2)
                r1, r2 = self.refs.get(j1, 0.0), self.refs.get(j2, 0.0)
                k = names[j1]
                if self.joints[k].mimic is not None:
                    self.fail(f"joint '{j1}' follows two joints in <equality>")
                self.joints[k] = _with_mimic(self.joints[k],
                                             Mimic(j2, coef[1], r1 + coef[0] - coef[1] * r2))
        for tendon in root.iter("tendon"):
            for t in tendon:
                out.append(Coupling(f"tendon {t.tag}", t.get("name") or "(unnamed)",
                                    "tendons are not part of the kinematics"))
        return out


def _mass(self: _Reader, elem: ET.Element, pj: int, T: np.ndarray) -> None:
    """The body's mass and centre of mass (T: the body's frame in joint pj's)."""
    inertial = elem.find("inertial")
    geoms = elem.find("geom") is not None
    if self.fromgeom == "true" or (inertial is None and geoms and self.fromgeom == "auto"):
        self.bodies.append(Body(elem.get("name") or "", pj, math.nan, (0.0, 0.0, 0.0)))
        return
    if inertial is None:
        return
    mass = self.numbers(inertial, "mass", inertial.get("mass", ""), 1)[0]
    pos = self.numbers(inertial, "pos", inertial.get("pos", ""), 3)
    if mass > 0:
        c = T @ np.array([*pos, 1.0])
        self.bodies.append(Body(elem.get("name") or "", pj, mass,
                                (float(c[0]), float(c[1]), float(c[2]))))


def _with_mimic(j: Joint, m: Mimic) -> Joint:
    import dataclasses

    return dataclasses.replace(j, mimic=m)


def _pose_coordinates(T: np.ndarray) -> tuple[float, ...]:
    """(x, y, z, qw, qx, qy, qz) of a pose."""
    R = T[:3, :3]
    w = math.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2,
                      R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2,
                      R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2,
                      R[1, 0] - R[0, 1])
    return (float(T[0, 3]), float(T[1, 3]), float(T[2, 3]), w, x, y, z)


def read(root: ET.Element, given: str, resolved: Path, files) -> RobotModel:
    """The model of an MJCF document (includes inlined here)."""
    inline_includes(root, resolved.parent, given, files)
    r = _Reader(root, given)
    worldbodies = root.findall("worldbody")
    if not worldbodies:
        raise RobotLoadError(f"MJCF file '{given}' has no <worldbody>")
    for wb in worldbodies:
        r.walk(wb)
    couplings = r.couplings(root)
    model = finish(root.get("model") or "", given, r.joints, r.frames, couplings, r.bodies)
    if r.home:
        import dataclasses

        model = dataclasses.replace(model, home=tuple(sorted(r.home.items())))
    return model
