"""Collision shapes of MJCF and URDF files, as plain Python (docs/collision.md).

A :class:`Shape` is one convex primitive attached to a body (an MJCF ``<body>``, a URDF
``<link>``): its kind, its size and its pose in that body's frame. The kinds are

| kind | size | shape in its own frame |
| --- | --- | --- |
| ``sphere`` | ``(r,)`` | ball of radius r about the origin |
| ``capsule`` | ``(r, h)`` | points within r of the segment z in [-h, h] |
| ``cylinder`` | ``(r, h)`` | radius r about z, z in [-h, h] |
| ``box`` | ``(hx, hy, hz)`` | half sizes along x, y, z |
| ``plane`` | ``()`` | the half space z <= 0 (MuJoCo's plane geom) |

Meshes become a fitted capsule at load time (:func:`fit_capsule`: the principal axis of
the vertices, the smallest radius about the axis segment that holds them all, the segment
as short as that radius allows), so every later stage sees primitives only.

MJCF: the collision shapes are the geoms whose ``contype`` or ``conaffinity`` is non-zero
(MuJoCo's own test), with defaults classes, ``childclass``, every orientation attribute
(``quat``, ``euler`` with ``eulerseq``, ``axisangle``, ``xyaxes``, ``zaxis``), ``fromto``
and ``<compiler angle>`` applied as MuJoCo does, and ``<include>`` followed. URDF: every
``<collision>`` element. No heavy library: ElementTree and math only.
"""

from __future__ import annotations

import math
import struct
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import ModelError

__all__ = ["Shape", "Body", "ShapeFile", "ShapeLoadError", "read_shapes", "fit_capsule",
           "KINDS"]

Matrix4 = tuple[tuple[float, float, float, float], ...]
Vec3 = tuple[float, float, float]

KINDS = ("sphere", "capsule", "cylinder", "box", "plane")

_IDENTITY: Matrix4 = tuple(tuple(float(i == j) for j in range(4)) for i in range(4))


class ShapeLoadError(ModelError):
    """A model's collision geometry cannot be read; a one-line reason."""


@dataclass(frozen=True)
class Shape:
    """One convex collision primitive. ``pose`` (4x4) places the shape's own frame in the
    frame of ``body``; ``origin`` says where it came from ("capsule", "mesh foo.stl
    (fitted capsule)")."""

    name: str
    kind: str
    size: tuple[float, ...]
    body: str
    pose: Matrix4
    origin: str


@dataclass(frozen=True)
class Body:
    """A body of the file: its parent (None under the world), its pose in the parent's
    frame at the reference configuration, and whether a joint moves it relative to it."""

    name: str
    parent: str | None
    pose: Matrix4
    jointed: bool


@dataclass(frozen=True)
class ShapeFile:
    path: str
    shapes: tuple[Shape, ...]
    bodies: tuple[Body, ...]

    def body(self, name: str) -> Body | None:
        return next((b for b in self.bodies if b.name == name), None)

    def world_pose(self, body: str | None) -> Matrix4:
        """The pose of `body` in the world at the reference configuration (every joint at
        its reference, a free body where the file puts it); identity for the world."""
        chain: list[Matrix4] = []
        b = self.body(body) if body else None
        while b is not None:
            chain.append(b.pose)
            b = self.body(b.parent) if b.parent else None
        out = _IDENTITY
        for m in reversed(chain):
            out = mat_mul(out, m)
        return out


# ----------------------------------------------------------------------- small algebra


def mat_mul(a: Matrix4, b: Matrix4) -> Matrix4:
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4))
                 for i in range(4))


def pose(R: Sequence[Sequence[float]], p: Sequence[float]) -> Matrix4:
    return tuple(tuple([float(R[i][0]), float(R[i][1]), float(R[i][2]), float(p[i])])
                 for i in range(3)) + ((0.0, 0.0, 0.0, 1.0),)


def quat_matrix(q: Sequence[float]) -> tuple[Vec3, Vec3, Vec3]:
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n == 0:
        raise ValueError("zero quaternion")
    w, x, y, z = w / n, x / n, y / n, z / n
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def _axis_angle(axis: Sequence[float], angle: float) -> tuple[Vec3, Vec3, Vec3]:
    n = math.sqrt(sum(a * a for a in axis))
    if n == 0:
        raise ValueError("zero rotation axis")
    s = math.sin(angle / 2) / n
    return quat_matrix((math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s))


def _matmul3(a, b):
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3))
                 for i in range(3))


def _cross(a, b) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _unit(v) -> Vec3:
    n = math.sqrt(sum(x * x for x in v))
    if n == 0:
        raise ValueError("zero vector")
    return (v[0] / n, v[1] / n, v[2] / n)


def _z_to(v: Sequence[float]) -> tuple[Vec3, Vec3, Vec3]:
    """The smallest rotation taking +z onto the direction v (MuJoCo's zaxis, fromto)."""
    z = _unit(v)
    c = z[2]
    if c < -1 + 1e-12:
        return ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0))
    axis = _cross((0.0, 0.0, 1.0), z)
    s = math.sqrt(sum(a * a for a in axis))
    if s < 1e-15:
        return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    return _axis_angle(axis, math.atan2(s, c))


def _transpose3(R):
    return tuple(tuple(R[j][i] for j in range(3)) for i in range(3))


# --------------------------------------------------------------------------- meshes


def read_mesh_vertices(path: Path, scale: Sequence[float] = (1.0, 1.0, 1.0)
                       ) -> list[Vec3]:
    """Vertices of an STL (binary or ASCII) or OBJ file, scaled per axis."""
    data = path.read_bytes()
    verts: list[Vec3] = []
    suffix = path.suffix.lower()
    if suffix == ".obj":
        for line in data.decode("utf-8", "replace").splitlines():
            parts = line.split()
            if parts[:1] == ["v"] and len(parts) >= 4:
                verts.append((float(parts[1]), float(parts[2]), float(parts[3])))
    elif suffix == ".stl":
        n_tri = struct.unpack_from("<I", data, 80)[0] if len(data) >= 84 else -1
        if len(data) == 84 + 50 * n_tri:
            for k in range(n_tri):
                vals = struct.unpack_from("<12f", data, 84 + 50 * k)
                verts += [vals[3:6], vals[6:9], vals[9:12]]
        else:
            for line in data.decode("utf-8", "replace").splitlines():
                parts = line.split()
                if parts[:1] == ["vertex"] and len(parts) >= 4:
                    verts.append((float(parts[1]), float(parts[2]), float(parts[3])))
    else:
        raise ShapeLoadError(f"mesh '{path.name}': only .stl and .obj meshes are read")
    if len(verts) < 2:
        raise ShapeLoadError(f"mesh '{path.name}' has no vertices")
    return [(v[0] * scale[0], v[1] * scale[1], v[2] * scale[2]) for v in verts]


def _principal_axis(pts: list[Vec3], centre: Vec3) -> Vec3:
    C = [[0.0] * 3 for _ in range(3)]
    for p in pts:
        d = (p[0] - centre[0], p[1] - centre[1], p[2] - centre[2])
        for i in range(3):
            for j in range(3):
                C[i][j] += d[i] * d[j]
    # power iteration from the box diagonal: the largest eigenvector of a 3x3 PSD matrix
    v = (1.0, 0.7, 0.4)
    for _ in range(200):
        w = tuple(sum(C[i][j] * v[j] for j in range(3)) for i in range(3))
        n = math.sqrt(sum(x * x for x in w))
        if n == 0:
            return (0.0, 0.0, 1.0)
        v = (w[0] / n, w[1] / n, w[2] / n)
    return v


def fit_capsule(pts: list[Vec3]) -> tuple[float, float, Matrix4]:
    """A capsule holding every point: ``(r, h, pose)``, pose placing its frame (z its axis)
    in the points' frame. Axis: the principal axis through the centroid; r: the largest
    distance of a point from that axis; the segment [-h, h] the shortest for which every
    point is within r of it (each point fixes how far along the axis the segment must
    reach: its axial coordinate minus, or plus, sqrt(r^2 - radial^2))."""
    n = len(pts)
    c = (sum(p[0] for p in pts) / n, sum(p[1] for p in pts) / n, sum(p[2] for p in pts) / n)
    a = _principal_axis(pts, c)
    axial, radial = [], []
    for p in pts:
        d = (p[0] - c[0], p[1] - c[1], p[2] - c[2])
        t = d[0] * a[0] + d[1] * a[1] + d[2] * a[2]
        perp2 = max(d[0] ** 2 + d[1] ** 2 + d[2] ** 2 - t * t, 0.0)
        axial.append(t)
        radial.append(perp2)
    r = math.sqrt(max(radial))
    hi = max(t - math.sqrt(max(r * r - p2, 0.0)) for t, p2 in zip(axial, radial, strict=True))
    lo = min(t + math.sqrt(max(r * r - p2, 0.0)) for t, p2 in zip(axial, radial, strict=True))
    if hi < lo:  # every point fits in the ball about a single axis point
        mid, h = 0.5 * (hi + lo), 0.0
    else:
        mid, h = 0.5 * (hi + lo), 0.5 * (hi - lo)
    centre = (c[0] + mid * a[0], c[1] + mid * a[1], c[2] + mid * a[2])
    return r, h, pose(_z_to(a), centre)


# ----------------------------------------------------------------------------- MJCF


def _floats(text: str | None, what: str) -> list[float]:
    try:
        return [float(x) for x in (text or "").split()]
    except ValueError:
        raise ShapeLoadError(f"{what}: '{text}' is not a list of numbers") from None


class _Mjcf:
    """One MJCF file's geoms (after <include> is inlined)."""

    def __init__(self, root: ET.Element, folder: Path, given: str) -> None:
        self.given = given
        self.folder = folder
        comp = {}
        for c in root.iter("compiler"):
            comp.update(c.attrib)
        self.degree = comp.get("angle", "degree") == "degree"
        self.eulerseq = comp.get("eulerseq", "xyz")
        self.meshdir = folder / comp.get("meshdir", comp.get("assetdir", ""))
        self.classes: dict[str, dict[str, dict[str, str]]] = {}
        self.class_parent: dict[str, str | None] = {}
        for d in root.findall("default"):
            self._defaults(d, None)
        self.meshes = {m.get("name") or Path(m.get("file", "")).stem: m
                       for a in root.iter("asset") for m in a.iter("mesh")}
        self.shapes: list[Shape] = []
        self.bodies: list[Body] = []

    def _defaults(self, d: ET.Element, parent: str | None) -> None:
        name = d.get("class", "main")
        self.class_parent[name] = parent
        self.classes[name] = {child.tag: dict(child.attrib) for child in d
                              if child.tag != "default"}
        for sub in d.findall("default"):
            self._defaults(sub, name)

    def attrs(self, elem: ET.Element, cls: str | None) -> dict[str, str]:
        """The element's attributes over its class's defaults (and their parents')."""
        chain = []
        c: str | None = elem.get("class") or cls or "main"
        while c is not None and c in self.classes:
            chain.append(self.classes[c].get(elem.tag, {}))
            c = self.class_parent.get(c)
        out: dict[str, str] = {}
        for layer in reversed(chain):
            out.update(layer)
        out.update(elem.attrib)
        return out

    def angle(self, v: float) -> float:
        return math.radians(v) if self.degree else v

    def rotation(self, a: dict[str, str], what: str):
        if "quat" in a:
            return quat_matrix(_floats(a["quat"], what))
        if "axisangle" in a:
            v = _floats(a["axisangle"], what)
            return _axis_angle(v[:3], self.angle(v[3]))
        if "euler" in a:
            e = [self.angle(x) for x in _floats(a["euler"], what)]
            R = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
            for ax, ang in zip(self.eulerseq, e, strict=False):
                unit = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
                Ri = _axis_angle(unit[ax.lower()], ang)
                # lower case: axes that move with the frame (post-multiply)
                R = _matmul3(R, Ri) if ax.islower() else _matmul3(Ri, R)
            return R
        if "xyaxes" in a:
            v = _floats(a["xyaxes"], what)
            x = _unit(v[:3])
            y0 = v[3:6]
            d = sum(x[i] * y0[i] for i in range(3))
            y = _unit(tuple(y0[i] - d * x[i] for i in range(3)))
            z = _cross(x, y)
            return _transpose3((x, y, z))
        if "zaxis" in a:
            return _z_to(_floats(a["zaxis"], what))
        return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

    def frame(self, a: dict[str, str], what: str) -> Matrix4:
        p = _floats(a.get("pos", "0 0 0"), what)
        return pose(self.rotation(a, what), p)

    def walk(self, elem: ET.Element, body: str | None, to_body: Matrix4,
             cls: str | None) -> None:
        """Geoms and bodies under `elem`; `to_body` places elem's frame in `body`'s."""
        counter = 0
        for child in elem:
            if child.tag == "body":
                a = self.attrs(child, cls)
                name = child.get("name") or f"{body or 'world'}_body{counter}"
                counter += 1
                M = mat_mul(to_body, self.frame(a, f"body '{name}'"))
                jointed = any(c.tag in ("joint", "freejoint") for c in child)
                self.bodies.append(Body(name, body, M, jointed))
                self.walk(child, name, _IDENTITY, child.get("childclass") or cls)
            elif child.tag == "frame":
                a = self.attrs(child, cls)
                M = mat_mul(to_body, self.frame(a, "frame"))
                self.walk(child, body, M, child.get("childclass") or cls)
            elif child.tag == "geom":
                self.geom(child, body, to_body, cls, len(self.shapes))

    def geom(self, g: ET.Element, body: str | None, to_body: Matrix4, cls: str | None,
             k: int) -> None:
        a = self.attrs(g, cls)
        name = g.get("name") or f"{body or 'world'}_geom{k}"
        what = f"geom '{name}' of '{self.given}'"
        if int(a.get("contype", "1")) == 0 and int(a.get("conaffinity", "1")) == 0:
            return  # visual only: MuJoCo never collides it either
        kind = a.get("type", "sphere")
        size = _floats(a.get("size", "0 0 0"), what)
        origin = kind
        if "fromto" in a and kind in ("capsule", "cylinder", "box", "ellipsoid"):
            f = _floats(a["fromto"], what)
            # MuJoCo's z axis points from `to` back to `from`
            d = (f[0] - f[3], f[1] - f[4], f[2] - f[5])
            half = 0.5 * math.sqrt(sum(x * x for x in d))
            M = pose(_z_to(d), ((f[0] + f[3]) / 2, (f[1] + f[4]) / 2, (f[2] + f[5]) / 2))
            size = [size[0], half] if kind != "box" else [size[0], size[1], half]
        else:
            M = self.frame(a, what)
        M = mat_mul(to_body, M)
        if kind == "sphere":
            dims: tuple[float, ...] = (size[0],)
        elif kind in ("capsule", "cylinder"):
            dims = (size[0], size[1])
        elif kind == "box":
            dims = tuple(size[:3])
        elif kind == "plane":
            dims = ()
        elif kind == "ellipsoid":  # the sphere of its largest semi-axis holds it
            kind, dims, origin = "sphere", (max(size[:3]),), "ellipsoid (enclosing sphere)"
        elif kind == "mesh":
            mesh = self.meshes.get(a.get("mesh", ""))
            if mesh is None or not mesh.get("file"):
                raise ShapeLoadError(f"{what}: mesh '{a.get('mesh')}' has no file")
            scale = _floats(mesh.get("scale", "1 1 1"), what)
            pts = read_mesh_vertices(self.meshdir / mesh.get("file", ""), scale)
            r, h, local = fit_capsule(pts)
            kind, dims, M = "capsule", (r, h), mat_mul(M, local)
            origin = f"mesh {mesh.get('file')} (fitted capsule)"
        else:
            raise ShapeLoadError(f"{what}: geom type '{kind}' is not supported "
                                 f"(supported: {', '.join(KINDS)}, ellipsoid, mesh)")
        if any(not (x > 0) for x in dims):
            raise ShapeLoadError(f"{what}: size {size} must be positive")
        self.shapes.append(Shape(name, kind, tuple(float(x) for x in dims), body or "world",
                                 M, origin))


def _inline(elem: ET.Element, folder: Path, depth: int = 0) -> None:
    if depth > 20:
        raise ShapeLoadError("<include> nested too deeply")
    for i, child in enumerate(list(elem)):
        if child.tag == "include":
            inc = ET.fromstring((folder / child.get("file", "")).read_text(encoding="utf-8"))
            _inline(inc, folder, depth + 1)
            elem.remove(child)
            for k, sub in enumerate(list(inc)):
                elem.insert(i + k, sub)
            _inline(elem, folder, depth + 1)
            return
        _inline(child, folder, depth)


def _read_mjcf(root: ET.Element, folder: Path, given: str) -> ShapeFile:
    _inline(root, folder)
    m = _Mjcf(root, folder, given)
    for wb in root.iter("worldbody"):
        m.walk(wb, None, _IDENTITY, None)
    return ShapeFile(given, tuple(m.shapes), tuple(m.bodies))


# ----------------------------------------------------------------------------- URDF


def _rpy(r: float, p: float, y: float):
    # URDF: fixed-axis roll about x, then pitch about y, then yaw about z: R = Rz Ry Rx
    Rx = _axis_angle((1, 0, 0), r)
    Ry = _axis_angle((0, 1, 0), p)
    Rz = _axis_angle((0, 0, 1), y)
    return _matmul3(Rz, _matmul3(Ry, Rx))


def _urdf_origin(e: ET.Element | None, what: str) -> Matrix4:
    if e is None:
        return _IDENTITY
    xyz = _floats(e.get("xyz", "0 0 0"), what)
    rpy = _floats(e.get("rpy", "0 0 0"), what)
    return pose(_rpy(*rpy), xyz)


def _read_urdf(root: ET.Element, folder: Path, given: str) -> ShapeFile:
    shapes: list[Shape] = []
    bodies: list[Body] = []
    parent_of = {}
    for j in root.findall("joint"):
        par, ch = j.find("parent"), j.find("child")
        if par is not None and ch is not None:
            parent_of[ch.get("link")] = (par.get("link"),
                                         _urdf_origin(j.find("origin"), "joint origin"),
                                         j.get("type") != "fixed")
    for link in root.findall("link"):
        lname = link.get("name", "")
        par, M, jointed = parent_of.get(lname, (None, _IDENTITY, False))
        bodies.append(Body(lname, par, M, jointed))
        for k, col in enumerate(link.findall("collision")):
            name = col.get("name") or f"{lname}_collision{k}"
            what = f"collision '{name}' of '{given}'"
            P = _urdf_origin(col.find("origin"), what)
            geo = col.find("geometry")
            prim = geo[0] if geo is not None and len(geo) else None
            if prim is None:
                raise ShapeLoadError(f"{what}: no <geometry>")
            origin = prim.tag
            if prim.tag == "sphere":
                kind, dims = "sphere", (float(prim.get("radius", "0")),)
            elif prim.tag in ("cylinder", "capsule"):
                kind = prim.tag
                dims = (float(prim.get("radius", "0")), 0.5 * float(prim.get("length", "0")))
            elif prim.tag == "box":
                kind, dims = "box", tuple(0.5 * s for s in _floats(prim.get("size"), what))
            elif prim.tag == "mesh":
                fname = prim.get("filename", "")
                for pre in ("package://", "file://"):
                    if fname.startswith(pre):
                        fname = fname[len(pre):]
                scale = _floats(prim.get("scale", "1 1 1"), what)
                pts = read_mesh_vertices(folder / fname, scale)
                r, h, local = fit_capsule(pts)
                kind, dims, P = "capsule", (r, h), mat_mul(P, local)
                origin = f"mesh {prim.get('filename')} (fitted capsule)"
            else:
                raise ShapeLoadError(f"{what}: geometry <{prim.tag}> is not supported")
            if any(not (x > 0) for x in dims):
                raise ShapeLoadError(f"{what}: sizes must be positive")
            shapes.append(Shape(name, kind, tuple(float(x) for x in dims), lname, P, origin))
    return ShapeFile(given, tuple(shapes), tuple(bodies))


# ---------------------------------------------------------------------------- entry

_CACHE: dict[tuple[str, int], ShapeFile] = {}


def read_shapes(path: str | Path) -> ShapeFile:
    """The collision shapes and bodies of an MJCF (.xml) or URDF (.urdf) file."""
    given = str(path)
    p = Path(given)
    try:
        key = (str(p.resolve()), p.stat().st_mtime_ns)
    except OSError:
        raise ShapeLoadError(f"model file '{given}' cannot be read") from None
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    try:
        root = ET.fromstring(p.read_text(encoding="utf-8"))
        if root.tag == "mujoco":
            out = _read_mjcf(root, p.parent, given)
        elif root.tag == "robot":
            out = _read_urdf(root, p.parent, given)
        else:
            raise ShapeLoadError(f"'{given}' is neither MJCF nor URDF")
    except ShapeLoadError:
        raise
    except (OSError, ET.ParseError, ValueError, IndexError, struct.error) as e:
        raise ShapeLoadError(f"cannot read the collision shapes of '{given}': {e}") from None
    _CACHE[key] = out
    return out
