"""Measurements behind docs/collision.md, "Why the head-on run failed": the head-on
placement with avoidance, the reach undamped (`--set d_go=0.001`, mu = EPS: the level as
it was) and damped (the spec's d_go = 0.1).

    .venv/bin/python -m scenarios.collision_diagnose --out out/collision_diagnose

At every control step the controller's own view (its clearance output `gap`, the
gap's Jacobian g from `outputs`, the commanded qdot) is set against MuJoCo's (its
mj_geomDistance between the robot's geoms and the glass at the measured q):

- distance: gap - d_MuJoCo (<= 0: the controller's is a lower bound for the glass), and
  |gap - d_MuJoCo| where MuJoCo's nearest point on the glass is on its side;
- the row's sign and Jacobian: central differences of d_MuJoCo along the commanded qdot
  against g qdot (side states where no other geom is within 1 mm of the nearest);
- tracking: the commanded rate g qdot against the executed (gap(k+1) - gap(k)) / h, the
  largest |qdot| and step-to-step jump |qdot(k) - qdot(k-1)|, and the servo lag
  |q_cmd - q| (q_cmd the loop's integrated command).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import mujoco
import numpy as np

from itasc_dsl.runtime import load_controller
from itasc_dsl.sim.loop import simulate

from .collision import DURATION, HEAD_ON, compile_modes, replay, scene_text

VARIANTS = {"undamped": {"d_go": "0.001"}, "damped": {}}
#: central-difference step along the direction of qdot (rad)
EPS_Q = 1e-6


class _Logged:
    """A controller whose steps are recorded with the gap and its Jacobian."""

    def __init__(self, ctl) -> None:
        self.ctl = ctl
        self.gi = ctl.output_names.index("gap")
        self.log: list[dict] = []

    def __getattr__(self, name):
        return getattr(self.ctl, name)

    def step(self, q, t, p=None):
        r = self.ctl.step(q, t, p)
        y, J = self.ctl.outputs(q, t, p)
        self.log.append({"t": t, "q": np.array(q), "qdot": r.qdot.copy(),
                         "gap": float(y[self.gi]), "g": J[self.gi].copy(), "p": np.array(p)})
        return r


class _MuJoCoDistance:
    """MuJoCo's distance between the robot's geoms and the glass at a robot q."""

    def __init__(self, scene: Path, joints: list[str]) -> None:
        self.m = mujoco.MjModel.from_xml_path(str(scene))
        self.d = mujoco.MjData(self.m)
        obs = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, "obstacle")
        self.obs = [g for g in range(self.m.ngeom) if self.m.geom_bodyid[g] == obs]
        root = self.m.body_rootid[mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY,
                                                    "lwr_base")]
        self.robot = [g for g in range(self.m.ngeom)
                      if self.m.body_rootid[self.m.geom_bodyid[g]] == root]
        self.adr = [self.m.jnt_qposadr[mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_JOINT, j)]
                    for j in joints]

    def __call__(self, q) -> tuple[float, bool, float]:
        """(distance, the nearest point on the glass is on its side, the distance of the
        second nearest geom)."""
        self.d.qpos[self.adr] = q
        mujoco.mj_kinematics(self.m, self.d)
        ft = np.zeros(6)
        best, second, side = np.inf, np.inf, False
        for g in self.robot:
            for o in self.obs:
                dist = mujoco.mj_geomDistance(self.m, self.d, g, o, 0.5, ft)
                if dist < best:
                    local = self.d.geom_xmat[o].reshape(3, 3).T @ (ft[3:] - self.d.geom_xpos[o])
                    best, second = dist, best
                    side = abs(local[2]) < self.m.geom_size[o][1] - 1e-4
                elif dist < second:
                    second = dist
        return best, side, second


def measure(ctl_dir: Path, out: Path) -> dict:
    ctl = _Logged(load_controller(ctl_dir))
    out.mkdir(parents=True, exist_ok=True)
    scene = out / "scene.xml"
    scene.write_text(scene_text(*HEAD_ON), encoding="utf-8")
    res = simulate(ctl, scene, out, duration=DURATION, progress=False,
                   param_bodies={"obstacle.pose": "obstacle"})
    contacts = replay(scene, res.trace_path)
    dist = _MuJoCoDistance(scene, list(ctl.joint_names))
    log = ctl.log
    h = log[1]["t"] - log[0]["t"]
    act = 0.05
    q_cmd = np.array(ctl.manifest["extra"]["initial_configuration"], dtype=float)
    err_d, err_fd, err_track, lag, jumps, below = [], [], [], [], [], []
    for k, e in enumerate(log[:-1]):
        if k:
            jumps.append(float(np.abs(e["qdot"] - log[k - 1]["qdot"]).max()))
        lag.append(float(np.abs(q_cmd - e["q"]).max()))
        q_cmd = q_cmd + h * e["qdot"]
        if e["gap"] >= act:
            continue
        commanded = float(e["g"] @ e["qdot"])
        executed = (log[k + 1]["gap"] - e["gap"]) / h
        err_track.append(abs(commanded - executed))
        if k % 10:
            continue
        d_mj, side, second = dist(e["q"])
        below.append(e["gap"] - d_mj)  # the controller's is a lower bound: <= 0
        if not side:
            continue
        err_d.append(abs(e["gap"] - d_mj))
        speed = float(np.linalg.norm(e["qdot"]))
        if second - d_mj < 1e-3 or speed < 1e-9:
            continue  # another geom as near: the difference would cross the switch
        u = e["qdot"] / speed
        up, _, _ = dist(e["q"] + EPS_Q * u)
        down, _, _ = dist(e["q"] - EPS_Q * u)
        err_fd.append(abs((up - down) / (2 * EPS_Q) * speed - commanded))
    qd = np.array([e["qdot"] for e in log])
    return {
        "contact_steps": contacts["contact_steps"],
        "min_clearance_mujoco_m": contacts["min_clearance_m"],
        "min_gap_controller_m": contacts["min_controller_gap_m"],
        "final_error_m": contacts["final_error_m"],
        "states_compared_side": len(err_d),
        "max_abs_gap_minus_mujoco_side_m": max(err_d, default=0.0),
        "median_abs_gap_minus_mujoco_side_m": float(np.median(err_d)) if err_d else 0.0,
        "gap_minus_mujoco_range_m": [min(below, default=0.0), max(below, default=0.0)],
        "max_fd_minus_g_qdot_m_per_s": max(err_fd, default=0.0),
        "steps_within_activation": len(err_track),
        "max_commanded_minus_executed_rate_m_per_s": max(err_track, default=0.0),
        "p99_commanded_minus_executed_rate_m_per_s": float(np.percentile(err_track, 99))
        if err_track else 0.0,
        "max_abs_qdot_rad_per_s": float(np.abs(qd).max()),
        "max_qdot_jump_per_step_rad_per_s": max(jumps),
        "max_servo_lag_rad": max(lag),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/collision_diagnose")
    a = ap.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    out = Path(a.out)
    variants = {name: {**ov} for name, ov in VARIANTS.items()}
    dirs = compile_modes(out / "build", variants)
    result = {name: measure(dirs[name], out / name) for name in variants}
    (out / "diagnosis.json").write_text(json.dumps(result, indent=1), encoding="utf-8")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
