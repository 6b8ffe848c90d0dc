"""MJCF/URDF robot files -> a plain kinematic tree (`RobotModel`, model/tree.py).

The readers are our own (``mjcf.py``, ``urdf.py``): one pass over the XML, linear in the
size of the file, with MuJoCo's and the URDF specification's semantics (tests compare
them with MuJoCo's compiled models and with Pinocchio). Files are read by
``xmlfiles.py`` (regular files only, a byte limit, bounded includes). Everything crossing
this module's boundary is plain Python (tuples of floats), so no later stage depends on a
reader.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from .tree import (  # noqa: F401 - the model's types, re-exported
    BASE_KINDS,
    IDENTITY,
    JOINT_KINDS,
    Body,
    Coordinate,
    Coupling,
    Frame,
    Joint,
    Matrix4,
    Mimic,
    RobotLoadError,
    RobotModel,
    Velocity,
    finish,
    prefixed,
    with_base,
)

__all__ = ["RobotLoadError", "Joint", "Mimic", "Frame", "Body", "Coupling", "Coordinate",
           "Velocity", "RobotModel", "load_robot", "MAX_JOINTS", "MAX_LINKS", "JOINT_KINDS",
           "BASE_KINDS", "with_base"]

#: a robot may have at most this many joints and links (bodies + sites); beyond, load_robot
#: refuses it (docs/robots.md, "Limits")
MAX_JOINTS = 10_000
MAX_LINKS = 20_000

# --------------------------------------------------------------------------- loading

# (resolved path, name, prefix) -> (stamps of every file read, model)
_CACHE: dict[tuple[str, str | None, str], tuple[tuple, RobotModel]] = {}


def _stamps_current(stamps: tuple) -> bool:
    from .xmlfiles import Stamp

    for s in stamps:
        try:
            st = os.stat(s.path)
        except OSError:
            return False
        if Stamp(s.path, st.st_size, st.st_mtime_ns) != s:
            return False
    return True


def load_robot(path: str | os.PathLike, name: str | None = None,
               prefix: str = "") -> RobotModel:
    """Read an MJCF (.xml) or URDF (.urdf) file; RobotLoadError for any failure.

    `prefix` goes before every joint and frame name (two copies of one file in a scene).
    Results are cached per (resolved path, name, prefix) and reused while the file and
    every file it includes keep their size and modification time.
    """
    from .xmlfiles import FileSet, XmlFileError, parse_file

    given = str(path)
    p = Path(given)
    try:
        resolved = p.resolve()
    except (OSError, RuntimeError) as e:
        raise RobotLoadError(f"cannot read robot file '{given}': {e}") from None
    if not resolved.exists():
        raise RobotLoadError(f"robot file '{given}' does not exist")
    if resolved.is_dir():
        raise RobotLoadError(f"robot file '{given}' is not a file")
    key = (str(resolved), name, prefix)
    hit = _CACHE.get(key)
    if hit is not None and _stamps_current(hit[0]):
        model = hit[1]
        # same file reached through another spelling: same tree, `path` as given
        return model if model.path == given else dataclasses.replace(model, path=given)
    files = FileSet()
    try:
        root = parse_file(resolved, f"robot file '{given}'", files)
        model = _read(root, given, resolved, files)
    except (RobotLoadError, XmlFileError) as e:
        raise RobotLoadError(str(e)) from None
    except RecursionError:
        raise RobotLoadError(f"robot file '{given}' is nested too deeply to read") from None
    except MemoryError:
        raise RobotLoadError(f"robot file '{given}' does not fit in memory") from None
    model = dataclasses.replace(model, name=name or model.name or resolved.stem)
    model = prefixed(model, prefix)
    _CACHE[key] = (tuple(files.stamps), model)
    return model


def _read(root, given: str, resolved: Path, files) -> RobotModel:
    if root.tag == "mujoco":
        from . import mjcf

        model = mjcf.read(root, given, resolved, files)
    elif root.tag == "robot":
        from . import urdf

        model = urdf.read(root, given)
    else:
        raise RobotLoadError(
            f"robot file '{given}' is neither MJCF (<mujoco>) nor URDF (<robot>): "
            f"root element is <{root.tag}>")
    if not any(j.nq for j in model.joints):
        raise RobotLoadError(f"robot file '{given}' has no movable joint")
    if len(model.joints) > MAX_JOINTS:
        raise RobotLoadError(f"robot file '{given}' has {len(model.joints)} joints, more "
                             f"than the limit of {MAX_JOINTS}")
    if len(model.frames) > MAX_LINKS:
        raise RobotLoadError(f"robot file '{given}' has {len(model.frames)} links and "
                             f"sites, more than the limit of {MAX_LINKS}")
    return model
