"""Random MJCF documents that use every attribute the robot reader reads, for tests
against MuJoCo's compiled model.

Each document draws: ``<compiler angle eulerseq autolimits>``; nested ``<default>``
classes giving joints an axis, a range, an anchor and ``limited``, and sites a pose;
bodies posed by ``pos`` and one of ``quat`` (not normalised), ``axisangle`` (non-unit
axis), ``euler``, ``xyaxes`` (not orthogonal), ``zaxis``; ``<frame>`` elements around
bodies and sites; ``childclass`` and ``class``; hinge and slide joints with ``ref`` and
``limited`` true/false/auto, several joints in one body, ball joints, a free joint on a
root body; sites; ``<equality><joint>`` couplings with linear polynomials.
"""

from __future__ import annotations

import math

import numpy as np


def _f(v) -> str:
    return " ".join(repr(round(float(x), 6)) for x in v)


class _Gen:
    def __init__(self, seed: int, free: bool, couple: bool) -> None:
        self.rng = np.random.default_rng(seed)
        self.degree = bool(self.rng.random() < 0.5)
        seq = "".join(self.rng.choice(list("xyzXYZ"), 3))
        self.eulerseq = seq
        self.free = free
        self.couple = couple
        self.joints: list[str] = []
        self.scalar: list[str] = []
        self.n = 0

    def ang(self, rad: float) -> float:
        return math.degrees(rad) if self.degree else rad

    def orientation(self) -> str:
        r = self.rng
        k = int(r.integers(6))
        if k == 0:
            return ""
        if k == 1:
            return f'quat="{_f(r.normal(size=4) * r.uniform(0.5, 2))}"'
        if k == 2:
            axis = r.normal(size=3) * r.uniform(0.3, 3)
            return f'axisangle="{_f([*axis, self.ang(r.uniform(-3, 3))])}"'
        if k == 3:
            return f'euler="{_f([self.ang(a) for a in r.uniform(-3, 3, 3)])}"'
        if k == 4:
            return f'xyaxes="{_f(r.normal(size=6))}"'
        return f'zaxis="{_f(r.normal(size=3))}"'

    def pose(self) -> str:
        return f'pos="{_f(self.rng.uniform(-0.3, 0.3, 3))}" {self.orientation()}'

    def joint(self, cls: str | None) -> str:
        r = self.rng
        self.n += 1
        name = f"j{self.n}"
        kind = r.choice(["hinge", "hinge", "slide", "ball"])
        attrs = [f'name="{name}"']
        if cls is not None and kind == "ball":
            attrs.append('class="main"')  # the "arm" class has a range: not for a ball
        elif cls is not None and r.random() < 0.5:
            attrs.append(f'class="{cls}"')
        if kind != "hinge" or r.random() < 0.3:
            attrs.append(f'type="{kind}"')
        if r.random() < 0.7:
            attrs.append(f'pos="{_f(r.uniform(-0.1, 0.1, 3))}"')
        if kind != "ball":
            if r.random() < 0.8:
                attrs.append(f'axis="{_f(r.normal(size=3) * r.uniform(0.2, 3))}"')
            if r.random() < 0.5:
                ref = r.uniform(-0.5, 0.5)
                attrs.append(f'ref="{_f([self.ang(ref) if kind == "hinge" else ref])}"')
            limited = r.choice(["", "true", "false"])
            lo = r.uniform(-2, -0.1)
            hi = r.uniform(0.1, 2)
            if kind == "hinge":
                lo, hi = self.ang(lo), self.ang(hi)
            if limited == "true" or (limited == "" and r.random() < 0.6):
                attrs.append(f'range="{_f([lo, hi])}"')
            elif limited == "false" and r.random() < 0.5:
                attrs.append(f'range="{_f([lo, hi])}"')
            if limited:
                attrs.append(f'limited="{limited}"')
            self.scalar.append(name)
        self.joints.append(name)
        return f'<joint {" ".join(attrs)}/>'

    def body(self, depth: int, cls: str | None, root: bool) -> list[str]:
        r = self.rng
        self.n += 1
        name = f"b{self.n}"
        head = f'<body name="{name}" {self.pose()}'
        if r.random() < 0.3:
            head += ' childclass="arm"'
            cls = "arm"
        out = [head + ">"]
        if root and self.free:
            out.append(f'<freejoint name="root{self.n}"/>')
            self.joints.append(f"root{self.n}")
        else:
            joints = [self.joint(cls) for _ in range(int(r.choice([0, 1, 1, 1, 2])))]
            # MuJoCo allows no rotation after a ball joint in the same body
            balls = [j for j in joints if 'type="ball"' in j]
            out += [j for j in joints if j not in balls] + balls[:1]
            for j in balls[1:]:
                self.joints.remove(j.split('"')[1])
        out.append('<geom type="sphere" size="0.03" mass="0.2"/>')
        out.append(f'<site name="s{self.n}" {self.pose()}/>')
        if r.random() < 0.4:
            out.append(f'<site name="d{self.n}" class="tool"/>')
        if depth < 4:
            for _ in range(int(r.integers(0, 3))):
                child = self.body(depth + 1, cls, False)
                if r.random() < 0.3:
                    child = [f"<frame {self.pose()}>", *child, "</frame>"]
                out += child
        out.append("</body>")
        return out

    def document(self) -> str:
        r = self.rng
        auto = "" if r.random() < 0.7 else ' autolimits="true"'
        lines = ["<mujoco>",
                 f'<compiler angle="{"degree" if self.degree else "radian"}" '
                 f'eulerseq="{self.eulerseq}"{auto}/>',
                 "<default>",
                 # armature: MuJoCo's compile (mj_setConst) warns of a singular mass
                 # matrix for some random trees otherwise
                 f'  <joint axis="{_f(r.normal(size=3))}" armature="0.01"/>',
                 '  <default class="arm">',
                 f'    <joint axis="{_f(r.normal(size=3))}" '
                 f'range="{_f([self.ang(-1.0), self.ang(1.2)])}"/>',
                 '    <default class="tool">',
                 f'      <site {self.pose()}/>',
                 "    </default>",
                 "  </default>",
                 "</default>", "<worldbody>"]
        bodies = []
        for _ in range(int(r.integers(1, 3))):
            bodies += self.body(0, None, True)
        if r.random() < 0.5:
            bodies = [f"<frame {self.pose()}>", *bodies, "</frame>"]
        lines += bodies
        lines.append("</worldbody>")
        if self.couple and len(self.scalar) >= 2:
            a, b = self.scalar[-1], self.scalar[0]
            c0, c1 = r.uniform(-0.2, 0.2), r.uniform(-1.5, 1.5)
            lines.append(f'<equality><joint joint1="{a}" joint2="{b}" '
                         f'polycoef="{_f([c0, c1, 0, 0, 0])}"/></equality>')
        lines.append("</mujoco>")
        return "\n".join(lines) + "\n"


def random_mjcf(seed: int, free: bool = False, couple: bool = False) -> str:
    """A random MJCF document (see the module docstring); free: a free joint on each
    root body; couple: an equality coupling of two 1-dof joints."""
    return _Gen(seed, free, couple).document()
