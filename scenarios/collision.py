"""Collision avoidance scenario and its Monte Carlo study (docs/collision.md).

    .venv/bin/python -m scenarios.collision --out out/collision            # the two runs
    .venv/bin/python -m scenarios.collision --out out/collision_mc --runs 200 --jobs 2
    .venv/bin/python -m scenarios.collision --out out/collision_mc --runs 200 --doc

The hand of the reference arm moves from one side of a second glass to a target behind
it (examples/specs/avoid_glass.itasc) in MuJoCo with physics on, once with the `avoid`
statement switched off (`--set avoidance=off`) and once with it. Every run is measured
independently of the controller: its joint trace is replayed in MuJoCo, whose collision
detection lists the robot-obstacle contacts at every step and whose mj_geomDistance gives
the clearance between the robot's geoms and the obstacle's.

The study draws obstacle placements (x, y uniform in a box around the straight path, a
fixed seed) and runs both controllers on each. ``run_one`` is a pure function of the
controller's folder, the placement and an output folder that returns one row; rows are
appended to results.csv as they come (a restart skips those already there), and up to
``--jobs`` runs go on at once in worker processes. ``--doc`` writes the study's summary
and figure into docs/.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import mujoco
import numpy as np

from itasc_dsl.pipeline import Pipeline
from itasc_dsl.runtime import load_controller
from itasc_dsl.sim.loop import simulate

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "examples/specs/avoid_glass.itasc"
SCENE = ROOT / "examples/specs/models/glass_obstacle_scene.xml"
OBSTACLE_Z = 0.15
DURATION = 25.0
#: the spec's margin (m; `held_distance` reads it from the controller, and a test checks
#: that they agree): the study's clearance test is margin - CLEARANCE_SLACK
MARGIN = 0.01
CLEARANCE_SLACK = 0.002
#: reached: the pinch point within this of the goal at the end (m)
REACHED_TOL = 0.005
#: the head-on placement of the scenario: the glass on the straight path
HEAD_ON = (0.45, 0.0)
#: the study's placements: x, y of the obstacle's axis (m)
X_RANGE = (0.35, 0.55)
Y_RANGE = (-0.12, 0.12)
MODES = {"on": {}, "off": {"avoidance": "off"}}
#: the replay measures clearances up to this (m); beyond, it records NEAR
NEAR = 0.1
FIELDS = ["run", "x", "y", "off_contact_steps", "off_min_clearance_m", "off_final_error_m",
          "on_contact_steps", "on_min_clearance_m", "on_min_controller_gap_m",
          "on_final_error_m", "on_reached", "on_reason", "on_controller_step_us"]


def scene_text(x: float, y: float) -> str:
    """The scene with the obstacle's axis at (x, y), the robot included by absolute path."""
    text = SCENE.read_text(encoding="utf-8")
    text = text.replace('<include file="../../../specs/models/lwr_sdh.xml"/>',
                        f'<include file="{ROOT / "specs/models/lwr_sdh.xml"}"/>')
    return text.replace('<body name="obstacle" pos="0.45 0.0 0.15">',
                        f'<body name="obstacle" pos="{x:.6f} {y:.6f} {OBSTACLE_Z}">')


def compile_modes(build: Path, modes=MODES) -> dict[str, Path]:
    """Each mode's controller compiled once into build/<mode>; returns the folders."""
    out = {}
    for mode, overrides in modes.items():
        pipe = Pipeline(dict(overrides))
        program = pipe.check_file(SPEC).program
        pipe.compile_program(program, build / mode)
        out[mode] = build / mode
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
                    if model.body_rootid[b] == model.body_rootid[robot_root]}
    robot_geoms = sorted(g for g in range(model.ngeom) if model.geom_bodyid[g] in robot_bodies)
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
        hit = any({data.contact[k].geom1, data.contact[k].geom2} & set(robot_geoms)
                  and obstacle in (model.geom_bodyid[data.contact[k].geom1],
                                   model.geom_bodyid[data.contact[k].geom2])
                  for k in range(data.ncon))
        if hit:
            contacts += 1
            if first_contact is None:
                first_contact = float(r["t"])
        # mj_geomDistance only where MuJoCo's own bounding spheres (geom_rbound) are
        # within NEAR of each other: elsewhere the clearance is at least NEAR
        dmin = NEAR
        for g in robot_geoms:
            for o in obs_geoms:
                bound = (np.linalg.norm(data.geom_xpos[g] - data.geom_xpos[o])
                         - model.geom_rbound[g] - model.geom_rbound[o])
                if bound < NEAR:
                    dmin = min(dmin, mujoco.mj_geomDistance(model, data, g, o, NEAR, ft))
        t.append(float(r["t"]))
        clearance.append(dmin)
    err = [math.sqrt(sum(float(r[f"to_goal.g{a}"]) ** 2 for a in "xyz")) for r in rows]
    return {"t": t, "clearance": clearance, "error": err, "contact_steps": contacts,
            "first_contact_s": first_contact, "final_error_m": err[-1],
            "min_clearance_m": min(clearance),
            "min_controller_gap_m": min(float(r["gap"]) for r in rows),
            "final_q": {c[2:]: float(rows[-1][c]) for c in qcols}}


def _reason(m: dict, limits: list[dict]) -> str:
    """Why a run ends away from its target (or "" if it is reached)."""
    if m["final_error_m"] < REACHED_TOL:
        return ""
    t, err = np.array(m["t"]), np.array(m["error"])
    last = t >= t[-1] - 1.0
    rate = -np.polyfit(t[last], err[last], 1)[0]
    at_limit = [lim["joint"] for lim in limits
                if min(m["final_q"][lim["joint"]] - lim["lower"],
                       lim["upper"] - m["final_q"][lim["joint"]]) < math.radians(1)]
    if at_limit:
        return "joint limit: " + " ".join(at_limit)
    if rate > 0.2 * err[-1]:  # still closing at more than a fifth of the error per second
        return f"still moving ({1e3 * rate:.1f} mm/s)"
    return f"stuck at the obstacle (clearance {1e3 * m['clearance'][-1]:.1f} mm)"


def run_one(ctl_dir: Path, x: float, y: float, out: Path, duration: float = DURATION) -> dict:
    """One closed-loop run with the obstacle at (x, y); the measures of one mode."""
    ctl = load_controller(ctl_dir)
    out.mkdir(parents=True, exist_ok=True)
    scene = out / "scene.xml"
    scene.write_text(scene_text(x, y), encoding="utf-8")
    res = simulate(ctl, scene, out, duration=duration, progress=False,
                   param_bodies={"obstacle.pose": "obstacle"})
    m = replay(scene, res.trace_path)
    np.savetxt(out / "clearance.csv", np.c_[m["t"], m["clearance"], m["error"]],
               delimiter=",", header="t,clearance_mujoco,goal_error", comments="")
    keep = {k: v for k, v in m.items() if k not in ("t", "clearance", "error", "final_q")}
    keep.update({"x": x, "y": y, "reached": m["final_error_m"] < REACHED_TOL,
                 "reason": _reason(m, ctl.manifest["extra"]["joint_limits"]),
                 "controller_step_us": res.summary.get("controller_step_us")})
    return keep


def scenario(out: Path) -> dict:
    """The head-on placement, both modes; figures clearance.png and final_poses.png."""
    from .collision_figures import scenario_figures

    dirs = compile_modes(out / "build")
    runs = {mode: run_one(dirs[mode], *HEAD_ON, out / mode) for mode in ("off", "on")}
    margin, allowance = held_distance(dirs["on"])
    d = np.loadtxt(out / "on" / "clearance.csv", delimiter=",", skiprows=1)[:, 1]
    runs["on"].update({
        "margin_m": margin, "allowance_m": allowance,
        "steps_below_margin": int((d < margin).sum()),
        "steps_below_held": int((d < margin + allowance).sum()),
        # how far MuJoCo's clearance went below what the rows hold (the tracking error)
        "allowance_used_m": max(0.0, margin + allowance - float(d.min()))})
    (out / "summary.json").write_text(json.dumps(runs, indent=1), encoding="utf-8")
    scenario_figures(out, margin, allowance)
    return runs


def held_distance(ctl_dir: Path) -> tuple[float, float]:
    """The margin and the allowance (m) of the spec's `avoid` statement, from the
    controller's manifest."""
    (block,) = load_controller(ctl_dir).manifest["extra"]["collision"].values()
    return float(block["margin"]), float(block.get("allowance", 0.0))


def placements(n: int, seed: int = 2024) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(*X_RANGE)), float(rng.uniform(*Y_RANGE))) for _ in range(n)]


def _placement_row(dirs: dict[str, str], k: int, x: float, y: float, out: str) -> dict:
    res = {m: run_one(Path(dirs[m]), x, y, Path(out) / "runs" / f"{k:03d}_{m}")
           for m in ("off", "on")}
    return {"run": k, "x": x, "y": y,
            "off_contact_steps": res["off"]["contact_steps"],
            "off_min_clearance_m": res["off"]["min_clearance_m"],
            "off_final_error_m": res["off"]["final_error_m"],
            "on_contact_steps": res["on"]["contact_steps"],
            "on_min_clearance_m": res["on"]["min_clearance_m"],
            "on_min_controller_gap_m": res["on"]["min_controller_gap_m"],
            "on_final_error_m": res["on"]["final_error_m"],
            "on_reached": res["on"]["reached"], "on_reason": res["on"]["reason"],
            "on_controller_step_us": res["on"]["controller_step_us"]}


def study(out: Path, n: int, jobs: int = 1) -> list[dict]:
    """``n`` placements, both modes each; results.csv, restartable."""
    out.mkdir(parents=True, exist_ok=True)
    dirs = {m: str(d) for m, d in compile_modes(out / "build").items()}
    path = out / "results.csv"
    done = {int(r["run"]) for r in csv.DictReader(path.open())} if path.exists() else set()
    todo = [(k, x, y) for k, (x, y) in enumerate(placements(n)) if k not in done]
    new = not path.exists()
    with path.open("a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS)
        if new:
            w.writeheader()
        with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
            futures = [pool.submit(_placement_row, dirs, k, x, y, str(out)) for k, x, y in todo]
            for f in as_completed(futures):
                w.writerow(f.result())
                fh.flush()
    rows = sorted(csv.DictReader(path.open()), key=lambda r: int(r["run"]))
    return [r for r in rows if int(r["run"]) < n]


def summarise(rows: list[dict]) -> dict:
    """The study's numbers (docs/collision.md)."""
    def f(r, k):
        return float(r[k])

    off_hit = [r for r in rows if int(r["off_contact_steps"]) > 0]
    on_hit = [r for r in rows if int(r["on_contact_steps"]) > 0]
    reached = [r for r in rows if r["on_reached"] in ("True", True)]
    below = [r for r in rows if f(r, "on_min_clearance_m") < MARGIN - CLEARANCE_SLACK]
    return {
        "runs": len(rows),
        "colliding_without_avoidance": len(off_hit),
        "runs_with_contact_with_avoidance": len(on_hit),
        "min_clearance_with_avoidance_m": min(f(r, "on_min_clearance_m") for r in rows),
        "min_controller_gap_with_avoidance_m": min(f(r, "on_min_controller_gap_m")
                                                   for r in rows),
        "runs_below_margin_minus_2mm": len(below),
        "runs_below_margin": sum(f(r, "on_min_clearance_m") < MARGIN for r in rows),
        "reached_with_avoidance": len(reached),
        "reached_without_avoidance": sum(f(r, "off_final_error_m") < REACHED_TOL
                                         for r in rows),
        "median_step_us_with_avoidance": float(np.median([f(r, "on_controller_step_us")
                                                          for r in rows])),
        "not_reached": [{"run": int(r["run"]), "x": round(f(r, "x"), 4),
                         "y": round(f(r, "y"), 4),
                         "error_m": round(f(r, "on_final_error_m"), 4),
                         "reason": r["on_reason"]}
                        for r in rows if r["on_reached"] not in ("True", True)],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/collision")
    ap.add_argument("--runs", type=int, default=0, help="Monte Carlo runs (0: the scenario)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once (worker processes)")
    ap.add_argument("--doc", action="store_true",
                    help="write the study's summary and figure into docs/")
    a = ap.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    out = Path(a.out)
    if a.runs:
        from .collision_figures import study_figure

        rows = study(out, a.runs, a.jobs)
        summary = summarise(rows)
        (out / "summary.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")
        study_figure(rows, out / "collision_mc.png", MARGIN)
        if a.doc:
            docs = ROOT / "docs"
            (docs / "collision_mc.json").write_text(json.dumps(summary, indent=1) + "\n",
                                                    encoding="utf-8")
            (docs / "collision_mc.csv").write_text((out / "results.csv").read_text())
            study_figure(rows, docs / "figures/collision/collision_mc.png", MARGIN)
        print(json.dumps(summary, indent=1))
    else:
        print(json.dumps(scenario(out), indent=1))


if __name__ == "__main__":
    main()
