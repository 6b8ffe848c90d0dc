"""Meshes of robot files that MuJoCo cannot read, converted to binary STL.

MuJoCo reads STL, OBJ and MSH meshes; URDF robots often come with COLLADA (``.dae``) ones
(the TIAGo of example-robot-data has eleven collision meshes in ``.dae``). coal (brought
by the ``pin`` wheel) loads those through assimp, with the file's unit and axes applied;
we write the triangles as binary STL ourselves. Deterministic: the same mesh gives the
same bytes (no timestamp in the header).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from ..errors import ModelError

__all__ = ["MeshError", "READABLE", "to_stl", "write_stl"]

#: mesh formats MuJoCo reads as they are
READABLE = (".stl", ".obj", ".msh")

_HEADER = b"itasc-dsl: converted mesh".ljust(80, b" ")


class MeshError(ModelError):
    """A mesh file could not be read or converted."""


def write_stl(path: Path, vertices: np.ndarray, triangles: np.ndarray) -> int:
    """Binary STL of `vertices` (n, 3) and `triangles` (m, 3) vertex indices; the normals
    are the faces' (zero for a degenerate face). Returns m."""
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    n = np.cross(b - a, c - a)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)
    rows = np.zeros(len(t), dtype=[("n", "<f4", 3), ("a", "<f4", 3), ("b", "<f4", 3),
                                   ("c", "<f4", 3), ("attr", "<u2")])
    rows["n"], rows["a"], rows["b"], rows["c"] = n, a, b, c
    with open(path, "wb") as fh:
        fh.write(_HEADER)
        fh.write(struct.pack("<I", len(t)))
        fh.write(rows.tobytes())
    return len(t)


def collada_unit(src: Path) -> float:
    """Metres per unit of a COLLADA file (``<asset><unit meter="..."/>``; 1 if absent).
    coal's loader returns the file's numbers as they are: the unit is applied here."""
    import re

    head = Path(src).read_bytes()[:65536].decode("utf-8", "replace")
    asset = re.search(r"<asset>(.*?)</asset>", head, re.S)
    unit = re.search(r"<unit\b[^>]*\bmeter\s*=\s*[\"']([^\"']+)", asset.group(1)) if asset else None
    try:
        value = float(unit.group(1)) if unit else 1.0
    except ValueError:
        value = 1.0
    return value if value > 0 else 1.0


def to_stl(src: Path, dst: Path) -> int:
    """Convert the mesh file `src` (any format assimp reads: COLLADA, PLY, 3DS, ...) to
    binary STL at `dst`; the number of triangles. MeshError if it cannot be read or has
    no triangles. A COLLADA file's unit is applied; its axes are kept as coal reads them
    (the orientation Pinocchio's tools use for the same files)."""
    try:
        import coal  # heavy; only for a conversion
    except ImportError as e:  # pragma: no cover - coal comes with the pin wheel
        raise MeshError(f"cannot convert mesh '{src}': coal is not installed ({e})") from None
    try:
        mesh = coal.MeshLoader().load(str(src), np.ones(3))
        vertices = np.asarray(mesh.vertices(), dtype=float)
        tris = np.array([[mesh.tri_indices(i)[k] for k in range(3)]
                         for i in range(mesh.num_tris)], dtype=np.int64).reshape(-1, 3)
    except Exception as e:  # noqa: BLE001 - assimp's errors, whatever their type
        msg = " ".join(str(e).split()) or type(e).__name__
        raise MeshError(f"cannot read mesh '{src}': {msg}") from None
    if len(tris) == 0:
        raise MeshError(f"mesh '{src}' has no triangles")
    if Path(src).suffix.lower() == ".dae":
        vertices = vertices * collada_unit(src)
    return write_stl(dst, vertices, tris)
