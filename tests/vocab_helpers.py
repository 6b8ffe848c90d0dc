"""Shared pieces of the vocabulary tests (issue 14): compiling a spec once per module,
the kinematic closed loop, and MuJoCo as the independent oracle of frame poses."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "specs"
ARM = ROOT / "benchmarks" / "models" / "lwr_arm.xml"


def build(spec: Path | str, out: Path, text: str | None = None):
    """Compile a spec (a file, or ``text`` written to ``out/NAME.itasc``); the loaded
    controller."""
    from itasc_dsl import runtime
    from itasc_dsl.pipeline import Pipeline

    spec = Path(spec)
    if text is not None:
        out.mkdir(parents=True, exist_ok=True)
        spec = out / spec.name
        spec.write_text(text)
    Pipeline().compile_file(spec, out / "build")
    return runtime.load_controller(out / "build")


@dataclass
class Run:
    t: np.ndarray  # (k,)
    q: np.ndarray  # (k, n) at each step, before it
    qdot: np.ndarray  # (k, n)
    y: np.ndarray  # (k, ny)
    status: np.ndarray  # (k,)
    phase: np.ndarray  # (k,) after the step


def closed_loop(ctl, steps: int, h: float, q0=None, p=None, t0: float = 0.0,
                stop_on=None) -> Run:
    """Explicit Euler ``q += h qdot`` (no physics), ``steps`` steps from ``q0`` (the
    spec's initial configuration by default); ``stop_on`` a status value that ends it."""
    q = np.array(ctl.manifest["extra"]["initial_configuration"] if q0 is None else q0,
                 dtype=float)
    T, Q, QD, Y, S, P = [], [], [], [], [], []
    for k in range(steps):
        t = t0 + k * h
        r = ctl.step(q, t, p)
        T.append(t), Q.append(q.copy()), QD.append(r.qdot), Y.append(r.y)
        S.append(r.status), P.append(r.phase)
        if stop_on is not None and r.status == stop_on:
            break
        q = q + h * r.qdot
    return Run(np.array(T), np.array(Q), np.array(QD), np.array(Y), np.array(S),
               np.array(P))


class ArmOracle:
    """The LWR arm (benchmarks/models/lwr_arm.xml) in MuJoCo: site and body poses and
    Jacobians at a configuration given in the controller's joint order."""

    def __init__(self, joint_names, path: Path = ARM) -> None:
        import mujoco

        self.mj = mujoco
        self.model = mujoco.MjModel.from_xml_path(str(path))
        self.data = mujoco.MjData(self.model)
        ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n)
               for n in joint_names]
        self.qadr = [self.model.jnt_qposadr[j] for j in ids]
        self.dof = [self.model.jnt_dofadr[j] for j in ids]

    def at(self, q) -> None:
        self.data.qpos[self.qadr] = q
        self.mj.mj_forward(self.model, self.data)

    def site(self, name: str, q) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation (3, 3) of a site."""
        self.at(q)
        sid = self.mj.mj_name2id(self.model, self.mj.mjtObj.mjOBJ_SITE, name)
        return self.data.site_xpos[sid].copy(), self.data.site_xmat[sid].reshape(3, 3).copy()

    def site_jacobian(self, name: str, q) -> np.ndarray:
        """(6, n) world twist Jacobian [v; w] of a site, columns in joint order."""
        self.at(q)
        sid = self.mj.mj_name2id(self.model, self.mj.mjtObj.mjOBJ_SITE, name)
        jp, jr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        self.mj.mj_jacSite(self.model, self.data, jp, jr, sid)
        return np.vstack([jp, jr])[:, self.dof]


def rotation_angle(R: np.ndarray) -> float:
    """The angle of a rotation matrix (0..pi), from its quaternion (well conditioned)."""
    from scipy.spatial.transform import Rotation

    return float(np.linalg.norm(Rotation.from_matrix(R).as_rotvec()))
