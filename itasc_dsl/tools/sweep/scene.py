"""The MuJoCo scene of a sweep as files to ship, and a run's copy of it (pure XML, no MuJoCo).

A physics run moves bodies and changes attributes of the scene: the worker writes an
edited copy of the scene file beside the scene's other files, so that the relative
paths inside it (``<include file=...>``, meshes, textures) still resolve. The files are
shipped to the workers as bytes (:class:`SceneBundle`), so a cluster needs no shared
filesystem: the scene file, the files it includes (recursively) and every asset file
they name (``file*`` attributes of assets, under the compiler's ``meshdir``,
``texturedir`` or ``assetdir``).
"""

from __future__ import annotations

import hashlib
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from ...errors import SceneError, UsageError
from ...front.diagnostics import did_you_mean

__all__ = ["SceneBundle", "bundle_scene", "check_edits", "edited_scene", "quat_from_rpy",
           "write_bundle"]

_ORIENTATIONS = ("quat", "euler", "axisangle", "xyaxes", "zaxis")
_ASSETS = ("mesh", "texture", "hfield", "skin", "model")
_DIRS = {"mesh": "meshdir", "skin": "meshdir", "texture": "texturedir", "hfield": "assetdir",
         "model": "assetdir"}


@dataclass(frozen=True)
class SceneBundle:
    """The files of a scene: ``files`` (relative POSIX path, bytes) and ``main``, the
    scene file's relative path; ``key`` a hash of all of them."""

    main: str
    files: tuple[tuple[str, bytes], ...]
    key: str

    @property
    def size(self) -> int:
        return sum(len(b) for _, b in self.files)


def _parse(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise SceneError(f"cannot read scene file `{path}`: {e}") from None


def bundle_scene(scene: Path) -> SceneBundle:
    """The scene file, its includes and their asset files, relative to their common folder."""
    scene = Path(scene).resolve()
    if not scene.is_file():
        raise SceneError(f"scene file `{scene}` not found")
    root_dir = scene.parent
    seen: dict[Path, None] = {}
    dirs = {"meshdir": "", "texturedir": "", "assetdir": ""}

    def walk(path: Path) -> None:
        if path in seen:
            return
        seen[path] = None
        root = _parse(path)
        for comp in root.iter("compiler"):
            for d in dirs:
                if comp.get(d) is not None:
                    dirs[d] = comp.get(d) or ""
        # includes resolve against the main scene file's folder (MuJoCo's rule)
        for inc in root.iter("include"):
            if inc.get("file"):
                walk((root_dir / inc.get("file")).resolve())
        for kind in _ASSETS:
            for el in root.iter(kind):
                for attr, value in el.attrib.items():
                    if attr.startswith("file") and value:
                        base = dirs[_DIRS[kind]] or dirs["assetdir"]
                        seen.setdefault((root_dir / base / value).resolve(), None)

    walk(scene)
    # the files keep their places relative to each other (an include may reach out of
    # the scene's folder: ../../specs/models/robot.xml), under their common folder
    base = Path(os.path.commonpath([str(p.parent) for p in seen]))
    files = []
    for path in seen:
        try:
            files.append((PurePosixPath(path.relative_to(base)).as_posix(), path.read_bytes()))
        except OSError as e:
            raise SceneError(f"cannot read `{path}` (named by the scene): "
                             f"{e.strerror or e}") from None
    h = hashlib.sha256()
    for name, data in sorted(files):
        h.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    return SceneBundle(PurePosixPath(scene.relative_to(base)).as_posix(), tuple(files),
                       h.hexdigest()[:16])


def _named(root: ET.Element) -> dict[str, ET.Element]:
    return {el.get("name"): el for el in root.iter() if el.get("name")}


def check_edits(scene: Path, bodies: set[str], attributes: set[str]) -> None:
    """Raise ``UsageError`` unless every posed body and every ``ELEMENT.ATTRIBUTE`` names
    a top-level body / element of the scene file itself (its includes are not edited)."""
    root = _parse(Path(scene))
    named = _named(root)
    world = root.find("worldbody")
    top = {el.get("name") for el in (world if world is not None else []) if el.tag == "body"}
    for body in sorted(bodies):
        if body not in named or named[body].tag != "body":
            raise UsageError(f"pose.{body}: no body `{body}` in scene file {scene}"
                             + did_you_mean(body, [n for n, e in named.items()
                                                   if e.tag == "body"]))
        if body not in top:
            raise UsageError(f"pose.{body}: body `{body}` is not a child of the worldbody of "
                             f"{scene}: its pose would be relative to its parent")
    for item in sorted(attributes):
        element = item.rsplit(".", 1)[0]
        if element != "option" and element not in named:
            raise UsageError(f"scene.{item}: no element named `{element}` in scene file "
                             f"{scene}" + did_you_mean(element, list(named) + ["option"]))


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll) (fixed axes x, then y, then z)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def _text(v) -> str:
    return repr(float(v)) if isinstance(v, (int, float)) else str(v)


def edited_scene(scene_file: Path, out: Path, poses: Mapping[str, Mapping[str, float]],
                 attributes: Mapping[str, str | float]) -> Path:
    """Write ``scene_file`` with bodies moved and attributes set to ``out`` (same folder,
    so relative paths hold). ``poses``: body -> {x, y, z, roll, pitch, yaw} (m, rad; world
    frame; given coordinates replace the body's, the angles its whole orientation).
    ``attributes``: ``ELEMENT.ATTRIBUTE`` -> value."""
    tree = ET.parse(scene_file)
    root = tree.getroot()
    named = _named(root)
    for body, coords in poses.items():
        el = named[body]
        pos = [float(v) for v in (el.get("pos") or "0 0 0").split()]
        for i, c in enumerate("xyz"):
            if c in coords:
                pos[i] = float(coords[c])
        el.set("pos", " ".join(_text(v) for v in pos))
        if any(a in coords for a in ("roll", "pitch", "yaw")):
            for attr in _ORIENTATIONS:
                el.attrib.pop(attr, None)
            quat = quat_from_rpy(*(float(coords.get(a, 0.0)) for a in ("roll", "pitch", "yaw")))
            el.set("quat", " ".join(_text(v) for v in quat))
    for item, value in attributes.items():
        element, attr = item.rsplit(".", 1)
        if element == "option":
            el = root.find("option")
            if el is None:
                el = ET.SubElement(root, "option")
        else:
            el = named[element]
        el.set(attr, _text(value))
    tree.write(out, encoding="utf-8", xml_declaration=False)
    return out


def write_bundle(bundle: SceneBundle, folder: Path) -> Path:
    """Write the bundle's files under ``folder``; returns the scene file's path there."""
    for name, data in bundle.files:
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    return folder / bundle.main

