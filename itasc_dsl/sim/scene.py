"""A MuJoCo scene for any spec: its robots (MJCF or URDF), their bases, servos, and its
objects (docs/robots.md, "The generated scene").

    path = generate_scene(program, out_dir / "scene")       # scene.xml and meshes/

`itascc run` calls it when a spec has no `scene`, and when the scene it is given has none
of a robot's joints (the scene then holds the world, and the robots are added to it).

- URDF robots are read by MuJoCo's own URDF importer, from a copy whose mesh paths are
  resolved first: ``package://PKG/...`` through the package search paths
  (model/packages.py: ``--package-path``, ``ITASC_PACKAGE_PATH``, ``ROS_PACKAGE_PATH``,
  pip's cmeel prefix, the folders above the URDF named PKG), ``file://`` and relative
  paths against the URDF's folder. Meshes MuJoCo cannot
  read (COLLADA ``.dae`` and others) are converted to binary STL (model/meshes.py, through
  coal's assimp loader); a mesh that cannot be read is left out, with a warning. Fixed
  links are kept as bodies (``fusestatic`` off): frames on them stay where the spec
  says. ``<mimic>`` becomes MuJoCo's joint equality.
- MJCF robots are attached as they are; their mesh, texture and height-field files are
  copied next to the scene.
- Every robot is attached with its spec ``prefix`` at its ``base`` pose; a planar or
  diff-drive base is three joints (``R_x``, ``R_y`` slides, ``R_yaw`` hinge) under a body
  ``R_base``; a free base a free joint ``R`` under ``R_base``, driven through a weld to
  a mocap body ``R_target`` that the loop moves to the commanded pose.
- Servos: a position actuator named like each joint with a coordinate of its own (mimic
  joints follow through their equality), ``kp = M_jj (2 pi SERVO_HZ)^2`` from the joint's
  inertia at the initial configuration (the loop adds critical damping); joint armature
  at least ``ARMATURE``. Robot geoms collide with the world, not with each other.
- The spec's objects are small markers at their poses (they do not collide); the world is
  a floor at z = 0, a light, and two cameras (``overview``, ``side``) framing robots and
  objects.

Deterministic: the same program and robot files give the same bytes (converted meshes are
named by a hash of their content).
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import shutil
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from ..errors import SceneError

__all__ = ["generate_scene", "robot_file", "SERVO_HZ", "ARMATURE"]

#: natural frequency of the generated position servos (Hz), as the reference scene's
SERVO_HZ = 4.0
#: joint armature at least (kg m^2 or kg): the reflected inertia of a geared drive
ARMATURE = 0.05
_ROBOT_CONTYPE, _ROBOT_CONAFFINITY = 2, 1


def _resolve_mesh(filename: str, urdf: Path, search: list[Path]) -> Path:
    from ..model.packages import PREFIX, PackageError, resolve

    if filename.startswith(PREFIX):
        try:
            return resolve(filename, search, near=urdf)
        except PackageError as e:
            raise SceneError(f"robot `{urdf}`: mesh `{filename}`: {e}") from None
    path = Path(filename[len("file://"):] if filename.startswith("file://") else filename)
    path = path if path.is_absolute() else urdf.parent / path
    if not path.is_file():
        raise SceneError(f"robot `{urdf}`: mesh file `{filename}` not found ({path})")
    return path


def _mesh_copy(src: Path, meshes: Path, notes: list[str]) -> str | None:
    """A file MuJoCo reads for mesh `src`, inside `meshes`: copied, or converted to STL;
    its name relative to the scene folder, None if it cannot be converted."""
    from ..model.meshes import READABLE, MeshError, to_stl

    digest = hashlib.sha256(src.read_bytes()).hexdigest()[:12]
    ext = src.suffix.lower()
    name = f"{src.stem}-{digest}{ext if ext in READABLE else '.stl'}"
    dst = meshes / name
    if not dst.is_file():
        meshes.mkdir(parents=True, exist_ok=True)
        if ext in READABLE:
            shutil.copyfile(src, dst)
        else:
            try:
                to_stl(src, dst)
            except MeshError as e:
                notes.append(f"{e}; that geometry is left out of the scene")
                return None
    return f"meshes/{name}"


_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _repair_inertial(link: ET.Element, path: Path, notes: list[str]) -> None:
    """A link's inertia as MuJoCo takes it: positive principal moments, each below the sum
    of the other two by a margin that survives the 6 digits of the scene file (a physical
    body's are). URDFs have some that are not (TIAGo's antennas, its point masses): the
    nearest such inertia replaces it; a link with an inertia and no mass gets 1 g. The
    repaired links are named in `notes`."""
    inertial = link.find("inertial")
    if inertial is None:
        return
    mass = inertial.find("mass")
    inertia = inertial.find("inertia")
    try:
        m = float(mass.get("value", "0")) if mass is not None else 0.0
        v = {k: float(inertia.get(k, "0")) for k in _INERTIA} if inertia is not None else {}
    except ValueError:
        return  # MuJoCo's importer names a malformed number itself
    if not v or (m <= 0 and not any(v.values())):
        return  # no inertial at all: a massless frame, which MuJoCo takes
    full = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                     [v["ixz"], v["iyz"], v["izz"]]])
    lam, vec = np.linalg.eigh(full)
    fixed = np.maximum(lam, 1e-9)
    for k in range(3):  # each principal moment below the sum of the other two
        others = fixed.sum() - fixed[k]
        fixed[k] = min(fixed[k], others * (1 - 1e-4))
    changed = not np.allclose(fixed, lam, rtol=0, atol=0)
    if m <= 0 and mass is not None:  # an inertia without a mass
        mass.set("value", "0.001")
        changed = True
    if changed:
        full = vec @ np.diag(fixed) @ vec.T
        for (i, j), k in zip(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)), _INERTIA,
                             strict=True):
            inertia.set(k, repr(float(full[i, j])))  # type: ignore[union-attr]
        notes.append(str(link.get("name")))


def _urdf_spec(path: Path, scene_dir: Path, search: list[Path],
               notes: list[str]) -> mujoco.MjSpec:
    """A MuJoCo spec of a URDF robot, its meshes in scene_dir/meshes."""
    from ..model.xmlfiles import FileSet, parse_file

    root = parse_file(path, f"robot file '{path}'", FileSet())
    for parent in list(root.iter()):
        for geom in list(parent):
            if geom.tag != "geometry":
                continue
            for mesh in geom.findall("mesh"):
                src = _resolve_mesh(mesh.get("filename", ""), path, search)
                rel = _mesh_copy(src, scene_dir / "meshes", notes)
                if rel is None:
                    parent.remove(geom)
                    break
                mesh.set("filename", rel)
    repaired: list[str] = []
    for link in root.findall("link"):
        _repair_inertial(link, path, repaired)
    if repaired:
        notes.append(f"robot `{path.name}`: {len(repaired)} link inertias MuJoCo would refuse "
                     "(not positive, or a principal moment above the sum of the other two) "
                     "are replaced by the nearest it takes: " + ", ".join(repaired[:8])
                     + (", ..." if len(repaired) > 8 else ""))
    for old in root.findall("mujoco"):
        root.remove(old)
    ext = ET.Element("mujoco")
    ET.SubElement(ext, "compiler", {"fusestatic": "false", "discardvisual": "false",
                                    "strippath": "false", "balanceinertia": "true"})
    root.insert(0, ext)
    copy = scene_dir / f"{path.stem}-robot.urdf"
    copy.write_bytes(ET.tostring(root))
    try:
        spec = mujoco.MjSpec.from_file(str(copy))
    except ValueError as e:
        raise SceneError(f"MuJoCo cannot read robot `{path}`: " + " ".join(str(e).split())
                         ) from None
    # a mesh only seen (not collided with) needs no volume: a flat one would stop the
    # compile ("mesh volume is too small"); its inertia is a shell's
    solid = {g.meshname for g in spec.geoms if g.contype or g.conaffinity}
    for mesh in spec.meshes:
        if mesh.name not in solid:
            mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
    return spec


def _mjcf_spec(path: Path, scene_dir: Path) -> mujoco.MjSpec:
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as e:
        raise SceneError(f"MuJoCo cannot read robot `{path}`: " + " ".join(str(e).split())
                         ) from None
    base = path.parent
    for items, folder in ((spec.meshes, spec.meshdir), (spec.textures, spec.texturedir),
                          (spec.hfields, spec.meshdir)):
        for item in items:
            if item.file:
                src = Path(item.file)
                src = src if src.is_absolute() else base / (folder or "") / src
                digest = hashlib.sha256(src.read_bytes()).hexdigest()[:12]
                dst = scene_dir / "meshes" / f"{src.stem}-{digest}{src.suffix}"
                dst.parent.mkdir(parents=True, exist_ok=True)
                if not dst.is_file():
                    shutil.copyfile(src, dst)
                item.file = f"meshes/{dst.name}"
    spec.meshdir = ""
    spec.texturedir = ""
    return spec


def robot_file(spec_dir: Path, path: str, search=()) -> Path:
    """The file of a robot statement's path: relative to the spec's folder, or a
    package:// name (model/packages.py)."""
    from ..model.packages import PREFIX, PackageError, resolve

    if path.startswith(PREFIX):
        try:
            return resolve(path, search)
        except PackageError as e:
            raise SceneError(str(e)) from None
    return (spec_dir / path).resolve()


def _mark_robot_geoms(spec: mujoco.MjSpec) -> None:
    # collision geoms collide with the world, not with each other (the reference scene's)
    for g in spec.geoms:
        if g.contype or g.conaffinity:
            g.contype, g.conaffinity = _ROBOT_CONTYPE, _ROBOT_CONAFFINITY


def _add_robot(scene: mujoco.MjSpec, robot, model, spec_dir: Path, scene_dir: Path,
               search: list[Path], notes: list[str]) -> None:
    path = robot_file(spec_dir, robot.path, search)
    child = (_mjcf_spec(path, scene_dir) if model.path.lower().endswith(".xml")
             or path.suffix.lower() == ".xml" else _urdf_spec(path, scene_dir, search,
                                                              notes))
    _mark_robot_geoms(child)
    for j in child.joints:
        j.armature = max(j.armature, ARMATURE)
    name = robot.name
    mount = scene.worldbody.add_frame(pos=list(robot.base_position),
                                      quat=list(robot.base_quaternion))
    parent = mount
    if robot.base_kind != "fixed":
        body = mount.add_body(name=f"{name}_base")
        body.mass, body.inertia = 0.01, [1e-4, 1e-4, 1e-4]
        if robot.base_kind == "free":
            body.add_freejoint(name=name)
            target = scene.worldbody.add_body(name=f"{name}_target", mocap=True)
            weld = scene.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name1=f"{name}_target",
                                      name2=f"{name}_base", objtype=mujoco.mjtObj.mjOBJ_BODY)
            weld.solref = [0.01, 1.0]
            del target
        else:
            for suffix, kind, axis in (("x", mujoco.mjtJoint.mjJNT_SLIDE, [1, 0, 0]),
                                       ("y", mujoco.mjtJoint.mjJNT_SLIDE, [0, 1, 0]),
                                       ("yaw", mujoco.mjtJoint.mjJNT_HINGE, [0, 0, 1])):
                body.add_joint(name=f"{name}_{suffix}", type=kind, axis=axis,
                               armature=1.0)
        parent = body.add_frame()
    try:
        with _quiet():
            scene.attach(child, prefix=robot.prefix, frame=parent)
    except ValueError as e:
        raise SceneError(f"cannot add robot `{name}` to the scene: "
                         + " ".join(str(e).split()) + " (give the robots prefixes?)"
                         ) from None


@contextlib.contextmanager
def _quiet():
    """A robot without a spec prefix keeps its names (attached with an empty prefix);
    MuJoCo then warns, at every attach, compile and save, that such a robot's default
    classes might clash with the scene's. They do not (the scene has none of its own, and
    tests reload every generated scene), so the warning is kept off the terminal and out
    of MUJOCO_LOG.TXT."""
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda _msg: None)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        mujoco.set_mju_user_warning(previous)


def _add_world(scene: mujoco.MjSpec, program) -> None:
    scene.option.timestep = 0.002
    scene.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    scene.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                      builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=[0.85, 0.9, 0.95],
                      rgb2=[0.55, 0.6, 0.7], width=64, height=64)
    scene.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
                             size=[0, 0, 0.05], rgba=[0.82, 0.84, 0.86, 1])
    scene.worldbody.add_light(name="sun", pos=[0, 0, 4], dir=[0, 0, -1],
                              type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    for obj in program.objects:
        body = scene.worldbody.add_body(name=obj.name, pos=list(obj.position),
                                        quat=list(obj.quaternion))
        body.add_geom(name=f"{obj.name}_marker", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                      size=[0.02, 0, 0], rgba=[1.0, 0.45, 0.1, 0.8], contype=0,
                      conaffinity=0)


def _add_servos(scene: mujoco.MjSpec, program) -> list:
    """A position servo for every 1-dof coordinate that has none; the servos added."""
    added = []
    for j in program.joints:
        if j.quantity == "quaternion" or scene.joint(j.name) is None:
            continue  # a free base is moved through its weld
        if scene.actuator(j.name) is not None:
            continue  # the robot file's own servo
        act = scene.add_actuator(name=j.name, target=j.name,
                                 trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=1.0)
        if math.isfinite(j.lower) and math.isfinite(j.upper):
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [j.lower, j.upper]
        added.append(act)
    return added


def _tune(scene: mujoco.MjSpec, program, servos: list) -> mujoco.MjModel:
    """kp of every servo from its joint's inertia at the initial configuration; cameras
    framing the scene. Returns the compiled model."""
    try:
        with _quiet():
            model = scene.compile()
    except ValueError as e:
        raise SceneError("MuJoCo cannot compile the generated scene: "
                         + " ".join(str(e).split())) from None
    data = mujoco.MjData(model)
    initial = {j.name: j.initial for j in program.joints}
    for j in range(model.njnt):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        adr = model.jnt_qposadr[j]
        if name in initial:
            data.qpos[adr] = initial[name]
        elif f"{name}_x" in initial and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            data.qpos[adr:adr + 7] = [initial[f"{name}_{s}"]
                                      for s in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    w2 = (2 * math.pi * SERVO_HZ) ** 2
    for act in servos:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, act.target)
        d = model.jnt_dofadr[jid]
        kp = float(M[d, d]) * w2
        act.gainprm[0] = kp
        act.biasprm[1] = -kp
    points = [data.xpos[b] for b in range(1, model.nbody)]
    centre = np.mean(points, axis=0) if points else np.zeros(3)
    radius = max(0.5, max((float(np.linalg.norm(p - centre)) for p in points), default=0))
    for name, direction in (("overview", (1.0, -1.0, 0.8)), ("side", (0.0, -1.0, 0.25))):
        d = np.asarray(direction) / np.linalg.norm(direction)
        z = d  # the camera looks along -z: its z points from the scene to it
        x = np.cross((0.0, 0.0, 1.0), z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        scene.worldbody.add_camera(name=name, pos=list(centre + 2.6 * radius * d),
                                   xyaxes=[*x, *y])
    return model


def generate_scene(program, scene_dir, *, package_path=(), world=None) -> Path:
    """Write ``scene_dir/scene.xml`` (and ``scene_dir/meshes/``) for a checked program;
    returns its path. ``world``: an MJCF scene without the robots to add them to (its
    world, objects and options are kept); None: a floor and the spec's objects. Warnings
    (meshes left out) are printed on stderr. SceneError for anything MuJoCo refuses."""
    import sys

    scene_dir = Path(scene_dir)
    scene_dir.mkdir(parents=True, exist_ok=True)
    search = [Path(p) for p in package_path]
    notes: list[str] = []
    if world is None:
        scene = mujoco.MjSpec()
        scene.modelname = f"{program.name}_scene"
        _add_world(scene, program)
    else:
        scene = _mjcf_spec(Path(world).resolve(), scene_dir)
    # inertias off the triangle inequality by rounding (URDFs have them) are balanced
    scene.compiler.balanceinertia = True
    spec_dir = Path(program.spec_dir)
    for robot, model in zip(program.robots, program.models, strict=True):
        _add_robot(scene, robot, model, spec_dir, scene_dir, search, notes)
    added = _add_servos(scene, program)
    _tune(scene, program, added)
    path = scene_dir / "scene.xml"
    with _quiet():
        text = scene.to_xml()
    path.write_text(text, encoding="utf-8")
    for w in notes:
        print(f"itascc run: warning: {w}", file=sys.stderr)
    return path
