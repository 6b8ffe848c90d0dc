"""ROS-style ``package://NAME/path`` names: of robot files in specs and of meshes in URDF.

A package NAME is a folder called NAME inside one of the search roots, in order:

1. the folders given to the call (``itascc run --package-path DIR``);
2. ``ITASC_PACKAGE_PATH`` and ``ROS_PACKAGE_PATH`` (``os.pathsep``-separated);
3. the ``share`` folders of cmeel prefixes on ``sys.path``: where pip puts ROS-style
   packages such as ``example-robot-data`` (``<site-packages>/cmeel.prefix/share``);
4. for a mesh of a URDF, the folders above the URDF that are called NAME (a package's
   URDF refers to its own meshes).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ..errors import ModelError

__all__ = ["PackageError", "search_roots", "resolve"]

PREFIX = "package://"


class PackageError(ModelError):
    """A package:// name that resolves to no file."""


def search_roots(extra=()) -> list[Path]:
    """The roots packages are looked up in (see the module docstring), in order."""
    roots = [Path(p) for p in extra]
    for var in ("ITASC_PACKAGE_PATH", "ROS_PACKAGE_PATH"):
        roots += [Path(p) for p in os.environ.get(var, "").split(os.pathsep) if p]
    for p in sys.path:
        share = Path(p or ".") / "cmeel.prefix" / "share"
        if share.is_dir():
            roots.append(share)
    return roots


def resolve(uri: str, extra=(), near: Path | None = None) -> Path:
    """The file of a ``package://NAME/path`` name; PackageError naming the roots tried.
    ``near``: a file (a URDF) whose ancestors called NAME are tried last."""
    name, _, rest = uri[len(PREFIX):].partition("/")
    roots = search_roots(extra)
    if near is not None:
        roots += [p.parent for p in Path(near).resolve().parents if p.name == name]
    for root in roots:
        cand = root / name / rest
        if cand.is_file():
            return cand
    tried = ", ".join(str(r) for r in roots) or "none"
    raise PackageError(f"no package `{name}` with `{rest}` in the package search paths "
                       f"({tried}); give its folder in ITASC_PACKAGE_PATH (or "
                       "itascc run --package-path DIR)" + (
                           "; example-robot-data comes with `pip install "
                           "example-robot-data` (the project's `robots` extra)"
                           if name == "example-robot-data" else ""))
