"""Rigid transforms for the robot readers: the orientation conventions of MJCF and URDF.

Plain NumPy on 4x4 homogeneous matrices and (w, x, y, z) quaternions. Each function
implements one convention exactly as the file format defines it (MuJoCo's XML reference,
the URDF specification); tests compare the readers' results with MuJoCo's compiled model
and Pinocchio.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["homogeneous", "translation", "quat_matrix", "axis_angle", "rpy_matrix",
           "euler_matrix", "xyaxes_matrix", "zaxis_matrix", "rotation_about", "as_tuple"]

#: an axis shorter than this is "zero" (MuJoCo refuses those; so do we)
AXIS_MIN = 1e-10


def homogeneous(R: np.ndarray | None = None, p=None) -> np.ndarray:
    """(4, 4) transform of rotation R (3, 3) and translation p (3,)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def translation(p) -> np.ndarray:
    return homogeneous(None, np.asarray(p, dtype=float))


def unit(v, what: str) -> np.ndarray:
    """v / |v|; ValueError naming `what` for a zero vector."""
    v = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(v))
    if not n > AXIS_MIN or not math.isfinite(n):
        raise ValueError(f"{what} is zero or not finite")
    return v / n


def quat_matrix(q) -> np.ndarray:
    """(3, 3) rotation of a quaternion (w, x, y, z), normalised first (as MuJoCo does)."""
    w, x, y, z = unit(q, "quaternion")
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rotation_about(axis, angle: float) -> np.ndarray:
    """(3, 3) rotation by `angle` (rad) about the unit `axis` (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * (K @ K)


def axis_angle(axis, angle: float) -> np.ndarray:
    """MJCF ``axisangle``: the axis is normalised (any non-zero length)."""
    return rotation_about(unit(axis, "axisangle axis"), angle)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF ``rpy``: fixed-axis roll about x, then pitch about y, then yaw about z:
    R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return (rotation_about((0, 0, 1), yaw) @ rotation_about((0, 1, 0), pitch)
            @ rotation_about((1, 0, 0), roll))


_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def euler_matrix(angles, seq: str) -> np.ndarray:
    """MJCF ``euler`` with ``<compiler eulerseq>``: one rotation per character; a lower
    case axis rotates about the moving (already rotated) axes (post-multiplied), an
    upper case one about the fixed axes (pre-multiplied)."""
    R = np.eye(3)
    for ch, angle in zip(seq, angles, strict=True):
        Ri = rotation_about(_AXES[ch.lower()], float(angle))
        R = R @ Ri if ch.islower() else Ri @ R
    return R


def xyaxes_matrix(values) -> np.ndarray:
    """MJCF ``xyaxes``: x normalised, y made orthogonal to x and normalised, z = x cross y."""
    x = unit(values[:3], "xyaxes x axis")
    y = np.asarray(values[3:6], dtype=float)
    y = unit(y - float(x @ y) * x, "xyaxes y axis (orthogonal to x)")
    return np.column_stack([x, y, np.cross(x, y)])


def zaxis_matrix(values) -> np.ndarray:
    """MJCF ``zaxis``: the smallest rotation taking (0, 0, 1) onto the given direction."""
    z = unit(values, "zaxis")
    c = float(z[2])
    axis = np.cross((0.0, 0.0, 1.0), z)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:  # parallel or antiparallel: identity, or a half turn about x
        return np.eye(3) if c > 0 else rotation_about((1.0, 0.0, 0.0), math.pi)
    return rotation_about(axis / s, math.atan2(s, c))


def as_tuple(T: np.ndarray) -> tuple[tuple[float, float, float, float], ...]:
    """A 4x4 array as nested tuples of floats (what crosses the model boundary)."""
    return tuple(tuple(float(T[i, j]) for j in range(4)) for i in range(4))  # type: ignore
