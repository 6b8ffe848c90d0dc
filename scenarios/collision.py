"""Collision avoidance scenario and its Monte Carlo study (docs/collision.md).

    .venv/bin/python -m scenarios.collision --out out/collision            # the two runs
    .venv/bin/python -m scenarios.collision --out out/collision_mc --runs 200  # the study

The hand of the reference arm moves from one side of a second glass to the other
(examples/specs/avoid_glass.itasc) in MuJoCo with physics on, once with the `avoid`
statement switched off (`--set avoidance=off`) and once with it. Every run is measured
independently of the controller: its joint trace is replayed in MuJoCo, whose collision
detection lists the robot-obstacle contacts at every step and whose mj_geomDistance gives
the clearance between the robot's geoms and the obstacle's.

The study draws obstacle placements (x, y uniform in a box around the straight path, a
fixed seed) and runs both controllers on each; `run_one` is a pure function of its
inputs that returns one row, and rows are written as they come (a restart skips those
already in results.csv), so the study moves onto `itascc sweep` unchanged.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
from pathlib import Path

import mujoco
import numpy as np

from itasc_dsl.pipeline import Pipeline
from itasc_dsl.runtime import load_controller
from itasc_dsl.sim.loop import simulate

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "examples/specs/avoid_glass.itasc"
SCENE = ROOT / "examples/specs/models/glass_obstacle_scene.xml"
OBSTACLE_Z = 0.18
DURATION = 12.0
#: reached: the pinch point within this of the goal at the end (m)
REACHED_TOL = 0.005
#: the study's placements: x, y of the obstacle's axis (m)
X_RANGE = (0.38, 0.52)
Y_RANGE = (-0.12, 0.12)


def scene_text(x: float, y: float) -> str:
    """The scene with the obstacle's axis at (x, y), the robot included by absolute path."""
    text = SCENE.read_text(encoding="utf-8")
    text = text.replace('<include file="../../../specs/models/lwr_sdh.xml"/>',
                        f'<include file="{ROOT / "specs/models/lwr_sdh.xml"}"/>')
    return text.replace('<body name="obstacle" pos="0.45 0.0 0.18">',
                        f'<body name="obstacle" pos="{x:.6f} {y:.6f} {OBSTACLE_Z}">')


def compile_both(build: Path) -> dict:
    """The controller with avoidance (`on`) and without (`off`), compiled once each."""
    out = {}
    for mode, overrides in (("on", {}), ("off", {"avoidance": "off"})):
        pipe = Pipeline(overrides)
        program = pipe.check_file(SPEC).program
        pipe.compile_program(program, build / mode)
        out[mode] = load_controller(build / mode)
    return out


def replay(scene: Path, trace: Path) -> dict:
    """MuJoCo's own account of a run: contacts between robot and obstacle geoms at each
    traced step, and the clearance (smallest mj_geomDistance) between them."""
    model = mujoco.MjModel.from_xml_path(str(scene))
    data = mujoco.MjData(model)
    obstacle = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "obstacle")
    obs_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == obstacle]
    robot_root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "lwr_base")
    robot_bodies = {b for b in range(model.nbody)
                    if b == robot_root or model.body_rootid[b] == model.body_rootid[robot_root]}
    robot_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] in robot_bodies]
    rows = list(csv.DictReader(trace.open()))
    qcols = [c for c in rows[0] if c.startswith("q.")]
    adr = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, c[2:])]
           for c in qcols]
    t, clearance, contacts = [], [], 0
    first_contact = None
    ft = np.zeros(6)
    for r in rows:
        for a, c in zip(adr, qcols, strict=True):
            data.qpos[a] = float(r[c])
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        hit = any((model.geom_bodyid[data.contact[k].geom1] == obstacle)
                  != (model.geom_bodyid[data.contact[k].geom2] == obstacle)
                  and (data.contact[k].geom1 in robot_geoms or data.contact[k].geom2
                       in robot_geoms)
                  for k in range(data.ncon))
        if hit:
            contacts += 1
            if first_contact is None:
                first_contact = float(r["t"])
        dmin = min(mujoco.mj_geomDistance(model, data, g, o, 0.5, ft)
                   for g in robot_geoms for o in obs_geoms)
        t.append(float(r["t"]))
        clearance.append(dmin)
    last = rows[-1]
    err = math.sqrt(sum(float(last[f"to_goal.g{a}"]) ** 2 for a in "xyz"))
    return {"t": t, "clearance": clearance, "contact_steps": contacts,
            "first_contact_s": first_contact, "final_error_m": err,
            "min_clearance_m": min(clearance),
            "min_controller_gap_m": min(float(r["gap"]) for r in rows)}


def run_one(ctl, x: float, y: float, out: Path) -> dict:
    """One closed-loop run with the obstacle at (x, y); the row of the study."""
    out.mkdir(parents=True, exist_ok=True)
    scene = out / "scene.xml"
    scene.write_text(scene_text(x, y), encoding="utf-8")
    res = simulate(ctl, scene, out, duration=DURATION, progress=False,
                   param_bodies={"obstacle.pose": "obstacle"})
    m = replay(scene, res.trace_path)
    np.savetxt(out / "clearance.csv", np.c_[m["t"], m["clearance"]], delimiter=",",
               header="t,clearance_mujoco", comments="")
    keep = {k: v for k, v in m.items() if k not in ("t", "clearance")}
    keep.update({"x": x, "y": y, "reached": m["final_error_m"] < REACHED_TOL,
                 "controller_step_us": res.summary.get("controller_step_us")})
    return keep


def _figures(out: Path, runs: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    for mode, label in (("off", "without avoidance"), ("on", "with avoidance")):
        d = np.loadtxt(out / mode / "clearance.csv", delimiter=",", skiprows=1)
        ax.plot(d[:, 0], d[:, 1] * 100, label=label)
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="margin (1 cm)")
    ax.axhline(0.0, color="r", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("clearance robot-glass (cm, MuJoCo)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "clearance.png", dpi=120)
    plt.close(fig)
    images = []
    for mode in ("off", "on"):
        model = mujoco.MjModel.from_xml_path(str(out / mode / "scene.xml"))
        data = mujoco.MjData(model)
        rows = list(csv.DictReader((out / mode / "trace.csv").open()))
        for c in rows[0]:
            if c.startswith("q."):
                j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, c[2:])
                data.qpos[model.jnt_qposadr[j]] = float(rows[-1][c])
        mujoco.mj_forward(model, data)
        with mujoco.Renderer(model, 480, 640) as r:
            r.update_scene(data, camera="overview")
            images.append(r.render())
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for a, img, title in zip(axes, images, ("without avoidance", "with avoidance"),
                             strict=True):
        a.imshow(img)
        a.set_title(f"final pose, {title}")
        a.axis("off")
    fig.tight_layout()
    fig.savefig(out / "final_poses.png", dpi=110)
    plt.close(fig)


def scenario(out: Path) -> dict:
    ctls = compile_both(out / "build")
    runs = {mode: run_one(ctls[mode], 0.45, 0.0, out / mode) for mode in ("off", "on")}
    (out / "summary.json").write_text(json.dumps(runs, indent=1), encoding="utf-8")
    _figures(out, runs)
    return runs


def study(out: Path, n: int, seed: int = 2024) -> list[dict]:
    ctls = compile_both(out / "build")
    rng = np.random.default_rng(seed)
    placements = [(float(rng.uniform(*X_RANGE)), float(rng.uniform(*Y_RANGE)))
                  for _ in range(n)]
    path = out / "results.csv"
    done = set()
    if path.exists():
        done = {int(r["run"]) for r in csv.DictReader(path.open())}
    fields = ["run", "x", "y", "off_contact_steps", "off_min_clearance_m", "on_contact_steps",
              "on_min_clearance_m", "on_min_controller_gap_m", "on_final_error_m",
              "on_reached", "on_controller_step_us"]
    new = not path.exists()
    with path.open("a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        if new:
            w.writeheader()
        for k, (x, y) in enumerate(placements):
            if k in done:
                continue
            res = {m: run_one(ctls[m], x, y, out / "runs" / f"{k:03d}_{m}") for m in ("off", "on")}
            w.writerow({"run": k, "x": x, "y": y,
                        "off_contact_steps": res["off"]["contact_steps"],
                        "off_min_clearance_m": res["off"]["min_clearance_m"],
                        "on_contact_steps": res["on"]["contact_steps"],
                        "on_min_clearance_m": res["on"]["min_clearance_m"],
                        "on_min_controller_gap_m": res["on"]["min_controller_gap_m"],
                        "on_final_error_m": res["on"]["final_error_m"],
                        "on_reached": res["on"]["reached"],
                        "on_controller_step_us": res["on"]["controller_step_us"]})
            fh.flush()
    return list(csv.DictReader(path.open()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/collision")
    ap.add_argument("--runs", type=int, default=0, help="Monte Carlo runs (0: the scenario)")
    a = ap.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    out = Path(a.out)
    if a.runs:
        rows = study(out, a.runs)
        print(json.dumps(summarise(rows), indent=1))
    else:
        print(json.dumps(scenario(out), indent=1))


def summarise(rows: list[dict]) -> dict:
    on_contacts = sum(int(r["on_contact_steps"]) > 0 for r in rows)
    off_contacts = sum(int(r["off_contact_steps"]) > 0 for r in rows)
    reached = sum(r["on_reached"] in ("True", True) for r in rows)
    return {"runs": len(rows), "colliding_without": off_contacts,
            "runs_with_contact_with_avoidance": on_contacts,
            "min_clearance_with_m": min(float(r["on_min_clearance_m"]) for r in rows),
            "reached_with": reached,
            "not_reached": [(r["run"], r["x"], r["y"], r["on_final_error_m"])
                            for r in rows if r["on_reached"] not in ("True", True)]}


if __name__ == "__main__":
    main()
