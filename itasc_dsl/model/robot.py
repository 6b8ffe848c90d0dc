"""MJCF/URDF robot files -> a plain kinematic tree (`RobotModel`).

Pinocchio is the reader of the kinematics (joint placements, axes, position and velocity
limits). This module only works around what Pinocchio 4.1's MJCF reader does not give:

- it keeps only the *first* body tree under ``<worldbody>`` and drops that root body's own
  pose; we therefore wrap the whole worldbody in two placeholder bodies before handing the
  file over (two, because sites attached to the very root body are dropped as well);
- it does not follow ``<include>`` once the file moves to a temporary folder, so includes are
  inlined here (paths relative to the main file's folder, as MuJoCo does);
- it converts ``range`` of *slide* joints from degrees as if they were angles when
  ``<compiler angle="degree">`` (MuJoCo's default); a probe model measures the factor once
  and undoes it, so the fix disappears by itself when Pinocchio is corrected;
- it places a site wrongly when the site's body is welded (no joint) to a body whose joint
  has a ``pos`` anchor; each site is therefore handed over as a placeholder body
  (``__itasc_site__NAME``, same pose attributes), whose placement Pinocchio gets right;
- MJCF has no velocity limits: they come from
  ``<custom><numeric name="itasc/velocity_limit/JOINT" data="v"/></custom>``.

Everything crossing this module's boundary is plain Python (tuples of floats), so no later
stage depends on Pinocchio.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from ..errors import ModelError

__all__ = ["RobotLoadError", "Joint", "Frame", "Body", "RobotModel", "load_robot"]

Matrix4 = tuple[tuple[float, float, float, float], ...]

IDENTITY: Matrix4 = tuple(tuple(float(i == j) for j in range(4)) for i in range(4))

# Placeholder bodies wrapped around the MJCF worldbody; never exposed as frames.
_WRAP_OUTER = "__itasc_world_outer__"
_WRAP_INNER = "__itasc_world_inner__"

_SITE_PREFIX = "__itasc_site__"
_POSE_ATTRS = ("pos", "quat", "euler", "axisangle", "xyaxes", "zaxis")

_VELOCITY_PREFIX = "itasc/velocity_limit/"


class RobotLoadError(ModelError):
    """A robot file could not be read; the message is a one-line human-readable reason."""


@dataclass(frozen=True)
class Joint:
    """One 1-dof joint.

    `placement` is the 4x4 homogeneous transform (nested tuples) of this joint's frame in the
    frame of its parent joint (or of the base when `parent == -1`) at q = 0. The joint moves
    its child along/about `axis` (unit vector, in its own frame): T(q) = placement * M(axis, q).
    """

    name: str
    kind: str  # 'revolute' | 'prismatic' | 'continuous'
    parent: int
    placement: Matrix4
    axis: tuple[float, float, float]
    lower: float
    upper: float
    velocity: float


@dataclass(frozen=True)
class Frame:
    """A named frame rigidly attached to joint `parent` (-1: the base), pose `placement` (4x4)
    in that joint's frame."""

    name: str
    kind: str  # 'link' | 'site'
    parent: int
    placement: Matrix4


@dataclass(frozen=True)
class Body:
    """The mass carried by joint `parent` (-1: fixed to the base): every link rigidly
    attached to it, merged. `com` (3,) is its centre of mass in that joint's frame (in the
    base frame for -1), metres; `mass` in kg."""

    name: str  # the joint's name, or "base"
    parent: int
    mass: float
    com: tuple[float, float, float]


@dataclass(frozen=True)
class RobotModel:
    """Kinematic tree of one robot. `joints` are in configuration order (index = q index)."""

    name: str
    path: str
    joints: tuple[Joint, ...]
    frames: tuple[Frame, ...]
    base: Matrix4 = IDENTITY
    # the masses the joints carry (centre of mass outputs); empty for a massless model
    bodies: tuple[Body, ...] = ()

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def link_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.frames if f.kind == "link")

    @property
    def site_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.frames if f.kind == "site")

    @property
    def nq(self) -> int:
        return len(self.joints)

    def frame(self, name: str) -> Frame:
        """The frame called `name`; KeyError listing the valid names otherwise."""
        for f in self.frames:
            if f.name == name:
                return f
        raise KeyError(
            f"robot '{self.name}' has no frame '{name}'; available: "
            + ", ".join(f.name for f in self.frames)
        )


# --------------------------------------------------------------------------- loading

_CACHE: dict[tuple[str, int, str | None], RobotModel] = {}


def load_robot(path: str | os.PathLike, name: str | None = None) -> RobotModel:
    """Read an MJCF (.xml) or URDF (.urdf) file; RobotLoadError for any failure.

    Results are cached per (resolved path, modification time, name): the checker calls this
    often. Files pulled in by ``<include>`` are not part of the key.
    """
    given = str(path)
    p = Path(given)
    try:
        resolved = p.resolve()
        mtime = resolved.stat().st_mtime_ns
    except FileNotFoundError:
        raise RobotLoadError(f"robot file '{given}' does not exist") from None
    except OSError as e:
        raise RobotLoadError(f"cannot read robot file '{given}': {e.strerror or e}") from None
    if not resolved.is_file():
        raise RobotLoadError(f"robot file '{given}' is not a file")
    key = (str(resolved), mtime, name)
    hit = _CACHE.get(key)
    if hit is not None:
        # same file reached through another spelling: same tree, `path` as given
        return hit if hit.path == given else dataclasses.replace(hit, path=given)
    try:
        model = _load_uncached(given, resolved, name)
    except RobotLoadError:
        raise
    except Exception as e:  # anything from Pinocchio or the XML layer, normalised
        msg = " ".join(str(e).split()) or type(e).__name__
        raise RobotLoadError(f"cannot load robot file '{given}': {msg}") from None
    _CACHE[key] = model
    return model


def _load_uncached(given: str, resolved: Path, name: str | None) -> RobotModel:
    try:
        text = resolved.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise RobotLoadError(f"cannot read robot file '{given}': {e}") from None
    if not text.strip():
        raise RobotLoadError(f"robot file '{given}' is empty")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise RobotLoadError(f"robot file '{given}' is not valid XML: {e}") from None

    import pinocchio as pin  # heavy; only needed here

    if root.tag == "mujoco":
        _inline_includes(root, resolved.parent, given, depth=0)
        velocity = _mjcf_velocity_limits(root)
        slide_factor = _slide_range_factor(pin) if _mjcf_angle_is_degree(root) else 1.0
        _wrap_worldbody(root, given)
        _sites_to_bodies(root)
        _absolutise_asset_dirs(root, resolved.parent)
        pmodel = _build_from_text(pin.buildModelFromMJCF, ET.tostring(root, encoding="unicode"))
        fmt = "mjcf"
    elif root.tag == "robot":
        _check_urdf_joint_types(root)
        velocity = {}
        slide_factor = 1.0
        pmodel = pin.buildModelFromUrdf(str(resolved))
        fmt = "urdf"
    else:
        raise RobotLoadError(
            f"robot file '{given}' is neither MJCF (<mujoco>) nor URDF (<robot>): "
            f"root element is <{root.tag}>"
        )
    return _convert(pmodel, pin, given, name, fmt, velocity, slide_factor)


_URDF_TYPES = ("revolute", "continuous", "prismatic", "fixed")


def _check_urdf_joint_types(root: ET.Element) -> None:
    # urdfdom rejects unknown types with a vague message; name the joint ourselves.
    for j in root.iter("joint"):
        if j.get("type") not in _URDF_TYPES and j.get("type") is not None:
            raise RobotLoadError(
                f"unsupported joint type '{j.get('type')}' of joint '{j.get('name')}'"
                f" (supported: {', '.join(_URDF_TYPES)})"
            )


def _build_from_text(builder, text: str):
    # Pinocchio reads files; a private temporary file keeps the user's folder untouched.
    fd, tmp = tempfile.mkstemp(suffix=".xml", prefix="itasc_robot_")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        return builder(tmp)
    finally:
        os.unlink(tmp)


def _inline_includes(elem: ET.Element, base_dir: Path, given: str, depth: int) -> None:
    if depth > 20:
        raise RobotLoadError(f"robot file '{given}': <include> nested too deeply (a cycle?)")
    for i, child in enumerate(list(elem)):
        if child.tag == "include":
            fname = child.get("file")
            if not fname:
                raise RobotLoadError(f"robot file '{given}': <include> without a file attribute")
            inc_path = base_dir / fname
            try:
                inc_root = ET.fromstring(inc_path.read_text(encoding="utf-8"))
            except OSError:
                raise RobotLoadError(
                    f"robot file '{given}': included file '{fname}' cannot be read"
                ) from None
            except ET.ParseError as e:
                raise RobotLoadError(
                    f"robot file '{given}': included file '{fname}' is not valid XML: {e}"
                ) from None
            _inline_includes(inc_root, base_dir, given, depth + 1)
            elem.remove(child)
            for k, sub in enumerate(list(inc_root)):
                elem.insert(i + k, sub)
            # indices shifted: restart on this element (already-inlined parts have no include)
            _inline_includes(elem, base_dir, given, depth + 1)
            return
        _inline_includes(child, base_dir, given, depth)


def _mjcf_velocity_limits(root: ET.Element) -> dict[str, float]:
    out: dict[str, float] = {}
    for custom in root.iter("custom"):
        for num in custom.iter("numeric"):
            nm = num.get("name", "")
            if nm.startswith(_VELOCITY_PREFIX):
                try:
                    out[nm[len(_VELOCITY_PREFIX) :]] = float(num.get("data", "").split()[0])
                except (ValueError, IndexError):
                    raise RobotLoadError(
                        f"custom numeric '{nm}' must hold one number, got '{num.get('data')}'"
                    ) from None
    return out


def _mjcf_angle_is_degree(root: ET.Element) -> bool:
    angle = "degree"  # MuJoCo's default
    for comp in root.iter("compiler"):
        angle = comp.get("angle", angle)
    return angle == "degree"


def _wrap_worldbody(root: ET.Element, given: str) -> None:
    worldbodies = list(root.iter("worldbody"))
    if not worldbodies:
        raise RobotLoadError(f"MJCF file '{given}' has no <worldbody>")
    wb = worldbodies[0]
    outer = ET.Element("body", {"name": _WRAP_OUTER})
    inner = ET.SubElement(outer, "body", {"name": _WRAP_INNER})
    for child in list(wb):
        if child.tag in ("body", "site", "frame", "geom"):
            wb.remove(child)
            inner.append(child)
    wb.insert(0, outer)


def _sites_to_bodies(root: ET.Element) -> None:
    for parent in list(root.iter("body")):
        for i, child in enumerate(list(parent)):
            if child.tag == "site" and child.get("name"):
                attrs = {a: child.get(a) for a in _POSE_ATTRS if child.get(a) is not None}
                body = ET.Element("body", {"name": _SITE_PREFIX + child.get("name"), **attrs})
                parent.remove(child)
                parent.insert(i, body)


def _absolutise_asset_dirs(root: ET.Element, base_dir: Path) -> None:
    # The rewritten file lives in a temporary folder; relative asset paths must not break.
    comps = list(root.iter("compiler"))
    if not comps:
        comp = ET.Element("compiler")
        root.insert(0, comp)
        comps = [comp]
    for comp in comps:
        for attr in ("meshdir", "texturedir", "assetdir"):
            val = comp.get(attr)
            comp.set(attr, str((base_dir / val) if val else base_dir))


_SLIDE_FACTOR: float | None = None


def _slide_range_factor(pin) -> float:
    """Factor turning Pinocchio's slide-joint limits back into metres under angle="degree"."""
    global _SLIDE_FACTOR
    if _SLIDE_FACTOR is None:
        probe = (
            '<mujoco><compiler angle="degree"/><worldbody><body name="a"><body name="b">'
            '<joint name="s" type="slide" axis="1 0 0" range="0 1"/>'
            '<geom size="0.1" mass="1"/></body></body></worldbody></mujoco>'
        )
        m = _build_from_text(pin.buildModelFromMJCF, probe)
        up = float(m.upperPositionLimit[0])
        _SLIDE_FACTOR = 1.0 / up if up > 0 else 1.0
    return _SLIDE_FACTOR


_UNSUPPORTED = {
    "JointModelSpherical": "ball",
    "JointModelSphericalZYX": "ball",
    "JointModelFreeFlyer": "free/floating",
    "JointModelPlanar": "planar",
    "JointModelTranslation": "translation",
    "JointModelComposite": "several joints in one body",
}


def _joint_kind(short: str) -> str | None:
    if short.startswith("JointModelRUB") or short == "JointModelRevoluteUnboundedUnaligned":
        return "continuous"
    if short.startswith("JointModelR") and short != "JointModelRevoluteUnboundedUnaligned":
        return "revolute"
    if short.startswith("JointModelP") and short != "JointModelPlanar":
        return "prismatic"
    return None


def _se3_to_tuple(M) -> Matrix4:
    H = M.homogeneous
    return tuple(tuple(float(H[i, j]) for j in range(4)) for i in range(4))  # type: ignore


def _convert(pm, pin, given, name, fmt, velocity, slide_factor) -> RobotModel:
    data = pm.createData()
    pin.forwardKinematics(pm, data, pin.neutral(pm))
    joints: list[Joint] = []
    # Pinocchio joint id (1..) -> our index; 0 (universe) -> -1
    index_of = {0: -1}
    for jid in range(1, pm.njoints):
        jm = pm.joints[jid]
        short = jm.shortname()
        kind = _joint_kind(short)
        jname = pm.names[jid]
        if kind is None:
            what = _UNSUPPORTED.get(short, short)
            raise RobotLoadError(f"unsupported joint type '{what}' of joint '{jname}'")
        # (6,) motion subspace in the joint frame, linear part first
        S = data.joints[jid].S.reshape(-1)
        vec = [float(S[k]) for k in ((0, 1, 2) if kind == "prismatic" else (3, 4, 5))]
        nrm = math.sqrt(sum(v * v for v in vec))
        axis = tuple(v / nrm for v in vec)
        iq, iv = jm.idx_q, jm.idx_v
        if kind == "continuous":
            lower, upper = -math.inf, math.inf
        else:
            lower = float(pm.lowerPositionLimit[iq])
            upper = float(pm.upperPositionLimit[iq])
            if kind == "prismatic":
                lower *= slide_factor
                upper *= slide_factor
            # Pinocchio's "no limit" is +-max double: report it as infinite.
            if lower <= -1e300:
                lower = -math.inf
            if upper >= 1e300:
                upper = math.inf
            if fmt == "mjcf" and kind == "revolute" and lower == -math.inf and upper == math.inf:
                kind = "continuous"
        if fmt == "mjcf":
            vel = velocity.get(jname, math.inf)
        else:
            vel = float(pm.velocityLimit[iv])
            if vel <= 0 or vel >= 1e300:  # URDF without <limit velocity>
                vel = math.inf
        index_of[jid] = len(joints)
        joints.append(
            Joint(
                name=jname,
                kind=kind,
                parent=index_of[int(pm.parents[jid])],
                placement=_se3_to_tuple(pm.jointPlacements[jid]),
                axis=axis,  # type: ignore[arg-type]
                lower=lower,
                upper=upper,
                velocity=vel,
            )
        )
    if not joints:
        raise RobotLoadError(f"robot file '{given}' has no movable joint")

    frames: list[Frame] = []
    seen: set[str] = set()
    for f in pm.frames:
        if f.name in (_WRAP_OUTER, _WRAP_INNER, "universe") or f.name in seen:
            continue
        fname = f.name
        if f.type == pin.FrameType.BODY and fname.startswith(_SITE_PREFIX):
            kind, fname = "site", fname[len(_SITE_PREFIX) :]
        elif f.type == pin.FrameType.BODY:
            kind = "link"
        elif f.type == pin.FrameType.OP_FRAME:
            kind = "site"
        else:
            continue
        if fname in seen:
            continue
        seen.add(fname)
        frames.append(
            Frame(
                name=fname,
                kind=kind,
                parent=index_of[int(f.parentJoint)],
                placement=_se3_to_tuple(f.placement),
            )
        )
    robot_name = name or pm.name or Path(given).stem
    return RobotModel(
        name=robot_name, path=given, joints=tuple(joints), frames=tuple(frames), base=IDENTITY,
        bodies=_bodies(pm, index_of),
    )


def _bodies(pm, index_of: dict[int, int]) -> tuple[Body, ...]:
    """Per joint (and the base, Pinocchio's universe), the merged inertia's mass and
    centre of mass (its lever, in the joint's frame); massless ones left out."""
    out = []
    for jid in range(pm.njoints):
        inertia = pm.inertias[jid]
        mass = float(inertia.mass)
        if mass <= 0.0:
            continue
        lever = tuple(float(v) for v in inertia.lever)
        out.append(Body("base" if jid == 0 else pm.names[jid], index_of[jid], mass,
                        lever))  # type: ignore[arg-type]
    return tuple(out)
