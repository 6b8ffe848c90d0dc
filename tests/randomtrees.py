"""Random kinematic trees for tests, written as MJCF (MuJoCo + Pinocchio) and URDF (Pinocchio).

A tree is a list of bodies; each body hangs from a parent body (or the world), has a random
placement, and is attached by a hinge, a slide, or nothing (rigidly). Every body carries a
small sphere (MuJoCo needs mass) and a site at a random offset, so the same tree can be
checked body by body and site by site against several oracles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Body:
    name: str
    parent: int  # index into the tree, -1 for the world
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]  # w x y z, unit
    joint: str  # 'hinge' | 'slide' | 'fixed'
    axis: tuple[float, float, float]  # unit
    limited: bool
    lower: float
    upper: float
    velocity: float  # inf: none given
    joint_pos: tuple[float, float, float]  # MJCF only: joint anchor in the body frame
    site_pos: tuple[float, float, float]
    site_quat: tuple[float, float, float, float]


@dataclass(frozen=True)
class Tree:
    name: str
    bodies: tuple[Body, ...]

    @property
    def joint_names(self) -> list[str]:
        return [f"j_{b.name}" for b in self.bodies if b.joint != "fixed"]


def _unit(rng, n):
    v = rng.normal(size=n)
    return v / np.linalg.norm(v)


def _axis(rng):
    # Mix aligned axes (Pinocchio's RX/PY/... joint models) with arbitrary ones.
    if rng.random() < 0.4:
        a = np.zeros(3)
        a[rng.integers(3)] = rng.choice([-1.0, 1.0])
        return a
    return _unit(rng, 3)


def random_tree(seed: int, max_joints: int = 30, joint_pos: bool = True, roots: int = 0) -> Tree:
    """A random tree with 1..max_joints joints; `roots` > 0 forces that many world children."""
    rng = np.random.default_rng(seed)
    nj = int(rng.integers(1, max_joints + 1))
    bodies: list[Body] = []
    count = 0
    i = 0
    while count < nj:
        if i < max(roots, 1):
            parent = -1
        else:
            # Prefer recent bodies (long chains) but branch often.
            parent = (
                int(rng.integers(max(0, i - 4), i))
                if rng.random() < 0.7
                else int(rng.integers(-1, i))
            )
        kind = rng.choice(["hinge", "hinge", "slide", "fixed"])
        limited = bool(rng.random() < 0.7)
        lo = float(rng.uniform(-2.0, -0.1))
        hi = float(rng.uniform(0.1, 2.0))
        if kind == "slide":
            lo, hi, limited = lo / 4, hi / 4, True
        b = Body(
            name=f"b{i}",
            parent=parent,
            pos=tuple(rng.uniform(-0.3, 0.3, 3)),
            quat=tuple(_unit(rng, 4)),
            joint=str(kind),
            axis=tuple(_axis(rng)),
            limited=limited,
            lower=lo,
            upper=hi,
            velocity=float(rng.uniform(0.5, 5.0)) if rng.random() < 0.8 else float("inf"),
            joint_pos=tuple(rng.uniform(-0.1, 0.1, 3)) if joint_pos else (0.0, 0.0, 0.0),
            site_pos=tuple(rng.uniform(-0.2, 0.2, 3)),
            site_quat=tuple(_unit(rng, 4)),
        )
        bodies.append(b)
        if kind != "fixed":
            count += 1
        i += 1
    return Tree(name=f"tree{seed}", bodies=tuple(bodies))


def _f(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def to_mjcf(tree: Tree, degrees: bool = False) -> str:
    """MJCF text; with `degrees`, hinge ranges are written in degrees (compiler angle)."""
    children: dict[int, list[int]] = {}
    for k, b in enumerate(tree.bodies):
        children.setdefault(b.parent, []).append(k)
    lines = [f'<mujoco model="{tree.name}">']
    lines.append(f'  <compiler angle="{"degree" if degrees else "radian"}" autolimits="true"/>')
    custom = [
        f'    <numeric name="itasc/velocity_limit/j_{b.name}" data="{b.velocity!r}"/>'
        for b in tree.bodies
        if b.joint != "fixed" and np.isfinite(b.velocity)
    ]
    if custom:
        lines += ["  <custom>", *custom, "  </custom>"]
    lines.append("  <worldbody>")

    def emit(k: int, depth: int) -> None:
        b = tree.bodies[k]
        ind = "  " * depth
        lines.append(f'{ind}<body name="{b.name}" pos="{_f(b.pos)}" quat="{_f(b.quat)}">')
        if b.joint != "fixed":
            attrs = f'name="j_{b.name}" type="{b.joint}" axis="{_f(b.axis)}"'
            attrs += f' pos="{_f(b.joint_pos)}"'
            if b.limited:
                lo, hi = b.lower, b.upper
                if degrees and b.joint == "hinge":
                    lo, hi = float(np.degrees(lo)), float(np.degrees(hi))
                attrs += f' range="{lo!r} {hi!r}"'
            lines.append(f"{ind}  <joint {attrs}/>")
        lines.append(f'{ind}  <geom type="sphere" size="0.02" mass="0.1"/>')
        lines.append(
            f'{ind}  <site name="s_{b.name}" pos="{_f(b.site_pos)}" quat="{_f(b.site_quat)}"/>'
        )
        for c in children.get(k, []):
            emit(c, depth + 1)
        lines.append(f"{ind}</body>")

    for k in children.get(-1, []):
        emit(k, 2)
    lines += ["  </worldbody>", "</mujoco>"]
    return "\n".join(lines) + "\n"


def _rpy(quat) -> tuple[float, float, float]:
    """URDF rpy (fixed-axis x-y-z, R = Rz(y) Ry(p) Rx(r)) of a unit quaternion w x y z."""
    w, x, y, z = quat
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return float(roll), float(pitch), float(yaw)


def to_urdf(tree: Tree) -> str:
    """URDF text of the same tree (joint anchors must be zero: URDF has no joint pos).

    Hinges without limits become 'continuous' joints; sites become child links on fixed
    joints, named like the MJCF sites.
    """
    lines = [f'<robot name="{tree.name}">', '  <link name="world_root"/>']
    for b in tree.bodies:
        if any(b.joint_pos):
            raise ValueError("URDF trees need joint_pos=False")
        parent = "world_root" if b.parent < 0 else tree.bodies[b.parent].name
        lines.append(f'  <link name="{b.name}"/>')
        if b.joint == "fixed":
            jtype = "fixed"
        elif b.joint == "slide":
            jtype = "prismatic"
        else:
            jtype = "revolute" if b.limited else "continuous"
        jname = f"j_{b.name}" if b.joint != "fixed" else f"fix_{b.name}"
        lines.append(f'  <joint name="{jname}" type="{jtype}">')
        lines.append(f'    <parent link="{parent}"/><child link="{b.name}"/>')
        lines.append(f'    <origin xyz="{_f(b.pos)}" rpy="{_f(_rpy(b.quat))}"/>')
        if jtype != "fixed":
            lines.append(f'    <axis xyz="{_f(b.axis)}"/>')
            vel = b.velocity if np.isfinite(b.velocity) else 0.0
            lim = f'velocity="{vel!r}" effort="1"'
            if jtype != "continuous":
                lim = f'lower="{b.lower!r}" upper="{b.upper!r}" ' + lim
            lines.append(f"    <limit {lim}/>")
        lines.append("  </joint>")
        lines.append(f'  <link name="s_{b.name}"/>')
        lines.append(f'  <joint name="site_{b.name}" type="fixed">')
        lines.append(f'    <parent link="{b.name}"/><child link="s_{b.name}"/>')
        lines.append(f'    <origin xyz="{_f(b.site_pos)}" rpy="{_f(_rpy(b.site_quat))}"/>')
        lines.append("  </joint>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def pinocchio_q(pmodel, joint_names, q) -> np.ndarray:
    """Pinocchio configuration for our q (one angle per joint, in `joint_names` order).

    Unbounded revolute joints (URDF continuous) are (cos, sin) pairs in Pinocchio.
    """
    out = np.zeros(pmodel.nq)
    for name, v in zip(joint_names, q, strict=True):
        jid = pmodel.getJointId(name)
        iq, nq = pmodel.idx_qs[jid], pmodel.nqs[jid]
        if nq == 2:
            out[iq], out[iq + 1] = np.cos(v), np.sin(v)
        else:
            out[iq] = v
    return out


def mujoco_qpos(mmodel, joint_names, q) -> np.ndarray:
    """MuJoCo qpos for our q, by joint name."""
    import mujoco

    out = np.array(mmodel.qpos0)
    for name, v in zip(joint_names, q, strict=True):
        jid = mujoco.mj_name2id(mmodel, mujoco.mjtObj.mjOBJ_JOINT, name)
        out[mmodel.jnt_qposadr[jid]] = v
    return out
