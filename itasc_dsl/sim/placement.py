"""Where objects can stand in a MuJoCo scene: the facts a sweep's placement rule needs.

    facts = scene_facts("specs/models/pinch_scene.xml", bodies=["glass"], boxes=["table_top"])
    facts.boxes["table_top"].holds(x, y, facts.bodies["glass"].footprint_m)

Read from the compiled model (after includes, defaults and nested frames), so the rule
holds for the scene MuJoCo simulates, not for what a text search of the XML would find.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..front.diagnostics import did_you_mean

__all__ = ["BodyFacts", "BoxTop", "SceneFacts", "scene_facts"]


@dataclass(frozen=True)
class BodyFacts:
    """A body at the scene's initial state: world position (3,) m, orientation (w, x, y,
    z), whether it hangs from the world (so its pose in the file is in world
    coordinates) and has a free joint, and its footprint: the radius (m) of a vertical
    cylinder about the body's origin that holds the horizontal outline of its geoms
    (exact for an upright cylinder, sphere or capsule; a box counts its half diagonal)."""

    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    top_level: bool
    free: bool
    footprint_m: float


@dataclass(frozen=True)
class BoxTop:
    """The top face of a box geom whose z axis is vertical: centre (2,) and half-sizes
    (2,) in the box's own x, y axes, its world rotation about z (2x2, box -> world) and
    height (m)."""

    centre: tuple[float, float]
    half: tuple[float, float]
    rot: tuple[tuple[float, float], tuple[float, float]]
    top_z: float

    def holds(self, x: float, y: float, radius: float) -> bool:
        """Whether a disc of ``radius`` (m) centred at world (x, y) lies on the face."""
        dx, dy = x - self.centre[0], y - self.centre[1]
        (a, b), (c, d) = self.rot  # box axes as world columns: local = rot^T (p - c)
        u, v = a * dx + c * dy, b * dx + d * dy
        return abs(u) <= self.half[0] - radius and abs(v) <= self.half[1] - radius


@dataclass(frozen=True)
class SceneFacts:
    free_bodies: tuple[str, ...]
    bodies: dict[str, BodyFacts]
    boxes: dict[str, BoxTop]


def _footprint(model, body: int) -> float:
    import mujoco

    out = 0.0
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != body:
            continue
        off = float(np.hypot(*model.geom_pos[g][:2]))
        size = model.geom_size[g]
        kind = int(model.geom_type[g])
        if kind in (int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_CAPSULE),
                    int(mujoco.mjtGeom.mjGEOM_SPHERE)):
            r = float(size[0])
        elif kind == int(mujoco.mjtGeom.mjGEOM_BOX):
            r = float(np.hypot(size[0], size[1]))
        else:
            r = float(model.geom_rbound[g])
        out = max(out, off + r)
    return out


def scene_facts(scene, bodies=(), boxes=()) -> SceneFacts:
    """Load ``scene`` with MuJoCo and describe the named bodies and box geoms; raises
    ``SceneError`` for a scene MuJoCo cannot load or a name it does not have."""
    import mujoco

    try:
        model = mujoco.MjModel.from_xml_path(str(scene))
    except ValueError as e:
        raise SceneError(f"MuJoCo cannot load scene `{scene}`: "
                         + " ".join(str(e).split())) from None
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)

    def names(kind, n):
        return [mujoco.mj_id2name(model, kind, i) for i in range(n)]

    free = []
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            free.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.jnt_bodyid[j]))
    body_facts = {}
    for name in bodies:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if b < 0:
            raise SceneError(f"scene `{scene}` has no body `{name}`"
                             + did_you_mean(name, names(mujoco.mjtObj.mjOBJ_BODY, model.nbody)))
        body_facts[name] = BodyFacts(tuple(float(v) for v in data.xpos[b]),
                                     tuple(float(v) for v in data.xquat[b]),
                                     bool(model.body_parentid[b] == 0), name in free,
                                     _footprint(model, b))
    box_facts = {}
    for name in boxes:
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if g < 0:
            raise SceneError(f"scene `{scene}` has no geom `{name}`"
                             + did_you_mean(name, names(mujoco.mjtObj.mjOBJ_GEOM, model.ngeom)))
        if int(model.geom_type[g]) != int(mujoco.mjtGeom.mjGEOM_BOX):
            raise SceneError(f"geom `{name}` of scene `{scene}` is not a box: an object "
                             "can be placed `on` a box's top face only")
        R = data.geom_xmat[g].reshape(3, 3)  # box axes as world columns
        if abs(R[2, 2]) < 1 - 1e-9:
            raise SceneError(f"box `{name}` of scene `{scene}` is tilted: its top face is "
                             "not horizontal")
        size = model.geom_size[g]
        box_facts[name] = BoxTop((float(data.geom_xpos[g][0]), float(data.geom_xpos[g][1])),
                                 (float(size[0]), float(size[1])),
                                 ((float(R[0, 0]), float(R[0, 1])),
                                  (float(R[1, 0]), float(R[1, 1]))),
                                 float(data.geom_xpos[g][2] + abs(R[2, 2]) * size[2]))
    return SceneFacts(tuple(free), body_facts, box_facts)
