"""Monte Carlo of the reference scenario over random glass poses (`make montecarlo`).

    python tests/montecarlo.py -n 200 --jobs 2 --seed 1 --out out/montecarlo

The pinch-grasp spec (``specs/pinch_grasp.itasc``) is compiled once; every run then moves
the glass body of the scene (``specs/models/pinch_scene.xml``) to a random pose -- x, y
uniform in a box around the nominal (0.55, 0.20) m, yaw uniform in [-180, 180) deg, on
the table (z = 0.15 m) -- by writing a copy of the scene (and the robot model it
includes) to a temporary folder, and runs the closed loop of
:func:`itasc_dsl.sim.loop.simulate` (physics on, perfect sensing of the glass pose, which the
controller receives as the parameter ``glass.pose``) for the default duration (until
the lift phase has run 6 s).

Success of a run (all three):

1. the lift phase is reached;
2. lifted: the glass centre rises >= 8 cm above its height at the start of the lift
   phase at some time in the lift phase;
3. still held at the end: at the last step the glass is still >= 8 cm above that height
   and the hand's pinch point is within 2 cm of the glass axis (|grasp.r| < 0.02 m).

Also counted: joint-limit violations (samples x joints outside the model's range), and
the status of every controller step (summed over runs). Results: ``results.json``,
``results.csv`` (one line per run) and ``success.png`` (success vs glass position) in
``--out``; ``--doc`` also copies the figure to ``docs/montecarlo_success.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

SPEC = ROOT / "specs" / "pinch_grasp.itasc"
SCENE = ROOT / "specs" / "models" / "pinch_scene.xml"
NOMINAL = (0.55, 0.20, 0.15)
LIFT_M = 0.08
HELD_R_M = 0.02

_GLASS = re.compile(r'(<body\s+name="glass"\s+pos=")([^"]*)(")')


def scene_with_glass(folder: Path, x: float, y: float, z: float, yaw: float) -> Path:
    """Write a copy of the scene with the glass body at (x, y, z), rotated by yaw (rad)."""
    text = SCENE.read_text(encoding="utf-8")
    quat = f'{math.cos(yaw / 2):.12g} 0 0 {math.sin(yaw / 2):.12g}'
    new, n = _GLASS.subn(rf'\g<1>{x:.9g} {y:.9g} {z:.9g}" quat="{quat}\g<3>', text)
    if n != 1:
        raise RuntimeError("glass body not found in the scene (pattern changed?)")
    folder.mkdir(parents=True, exist_ok=True)
    for f in SCENE.parent.glob("*.xml"):
        if f.name != SCENE.name:
            shutil.copy(f, folder / f.name)
    out = folder / SCENE.name
    out.write_text(new, encoding="utf-8")
    return out


GLASS_RADIUS_M = 0.034  # specs/models/pinch_scene.xml


def sample_poses(n: int, seed: int, dx: float, dy: float) -> list[tuple[float, ...]]:
    """n glass poses (x, y, z, yaw): x, y uniform in the box around NOMINAL, drawn again
    where the glass would not stand wholly on the table top (it would fall)."""
    rng = np.random.default_rng(seed)
    (tx, ty), (hx, hy) = table_top()
    poses: list[tuple[float, ...]] = []
    while len(poses) < n:
        pose = (NOMINAL[0] + rng.uniform(-dx, dx), NOMINAL[1] + rng.uniform(-dy, dy),
                NOMINAL[2], rng.uniform(-math.pi, math.pi))
        if (abs(pose[0] - tx) <= hx - GLASS_RADIUS_M
                and abs(pose[1] - ty) <= hy - GLASS_RADIUS_M):
            poses.append(pose)
    return poses


_CTL = None


def _controller(build_dir: str):
    global _CTL
    if _CTL is None:
        from itasc_dsl.runtime import load_controller

        _CTL = load_controller(build_dir)
    return _CTL


def one_run(args) -> dict:
    i, pose, build_dir, work = args
    from itasc_dsl.sim.loop import load_trace, simulate

    x, y, z, yaw = pose
    folder = Path(work) / f"run{i:04d}"
    scene = scene_with_glass(folder / "scene", x, y, z, yaw)
    t0 = time.perf_counter()
    res = simulate(_controller(build_dir), scene, folder, progress=False,
                   param_bodies={"glass.pose": "glass"})
    tr = load_trace(res.trace_path)
    s = res.summary
    lift = np.nonzero(tr.phase == "lift")[0]
    out = {"i": i, "x": x, "y": y, "yaw_deg": math.degrees(yaw),
           "final_phase": s["final_phase"], "steps": s["steps"],
           "status_counts": s["status_counts"],
           "joint_limit_violations": s["joint_limit_violations"],
           "joint_limit_max_excess_rad": s["joint_limit_max_excess_rad"],
           "violating_joints": _violations(tr, _controller(build_dir)),
           "wall_s": time.perf_counter() - t0}
    if lift.size:
        gz = tr["glass.z"]
        z0 = gz[lift[0]]
        rise = gz[lift] - z0
        out["lift_max_m"] = float(rise.max())
        out["lift_end_m"] = float(rise[-1])
        out["r_end_m"] = float(abs(tr["grasp.r"][-1]))
        out["success"] = bool(rise.max() >= LIFT_M and rise[-1] >= LIFT_M
                              and out["r_end_m"] < HELD_R_M)
    else:
        out.update(lift_max_m=None, lift_end_m=None, r_end_m=None, success=False)
    r_app = tr["grasp.r"][tr.phase == "approach"]
    out["r_end_approach_m"] = float(abs(r_app[-1])) if r_app.size else None
    # the glass before the lift: pushed across the table, or tipped (its centre drops)
    pre = tr.phase != "lift"
    gx, gy = tr["glass.x"][pre], tr["glass.y"][pre]
    out["glass_moved_m"] = float(np.hypot(gx - gx[0], gy - gy[0]).max())
    out["glass_min_z_m"] = float(tr["glass.z"][pre].min())
    out["phase_start_s"] = s["phase_start_s"]
    out["status_by_phase"] = {ph: dict(Counter(tr.status[tr.phase == ph].tolist()))
                              for ph in dict.fromkeys(tr.phase.tolist())}
    out["cause"] = failure_cause(out)
    shutil.rmtree(folder, ignore_errors=True)  # the trace is large; keep the numbers only
    return out


def failure_cause(r: dict) -> str | None:
    """A one-phrase reason for a failed run, from its numbers (None for a success)."""
    if r["success"]:
        return None
    if r["glass_min_z_m"] < NOMINAL[2] - 0.02:
        return "glass tipped over before the lift"
    if r["glass_moved_m"] > 0.02:
        return "glass pushed > 2 cm before the lift"
    if r["final_phase"] != "lift":
        return f"lift not reached (stopped in {r['final_phase']})"
    if r["lift_max_m"] < LIFT_M:
        return "glass not lifted (slipped from the grip)"
    if r["lift_end_m"] < LIFT_M:
        return "glass dropped during the lift"
    return "hand off the glass axis at the end"


def _violations(tr, ctl) -> dict:
    """joint -> (samples outside its range, max excess in rad), for the joints that leave it."""
    out = {}
    for lim in ctl.manifest["extra"]["joint_limits"]:
        q = tr[f"q.{lim['joint']}"]
        over = np.maximum(q - lim["upper"], lim["lower"] - q)
        if (over > 0).any():
            out[lim["joint"]] = [int((over > 0).sum()), float(over.max())]
    return out


def table_top() -> tuple[tuple[float, float], tuple[float, float]]:
    """(centre x, y), (half-length x, y) of the table top in the scene (m, world)."""
    text = SCENE.read_text(encoding="utf-8")
    body = re.search(r'<body\s+name="table"\s+pos="([^"]*)"', text)
    top = re.search(r'<geom\s+name="table_top"\s+type="box"\s+size="([^"]*)"', text)
    if not body or not top:
        raise ValueError(f"{SCENE}: no table body or table_top box geom")
    bx, by, _ = (float(v) for v in body.group(1).split())
    hx, hy, _ = (float(v) for v in top.group(1).split())
    return (bx, by), (hx, hy)


def plot(results: list[dict], path: Path, extra: list[dict] | None = None,
         box: tuple[float, float] | None = None) -> Path:
    """Left: success by glass position (``extra``: more runs, drawn with hollow markers;
    ``box``: the half-widths of the main run's box). Right: how far the pinch point ended
    from the glass axis, against the glass's distance from the arm base."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    ax = axes[0]
    for runs, hollow, tag in ((results, False, ""), (extra or [], True, " (wider boxes)")):
        ok = [r for r in runs if r["success"]]
        bad = [r for r in runs if not r["success"]]
        if ok:
            ax.scatter([r["x"] for r in ok], [r["y"] for r in ok], s=22,
                       facecolors="none" if hollow else "tab:green", edgecolors="tab:green",
                       label=f"success{tag} ({len(ok)})")
        if bad:
            ax.scatter([r["x"] for r in bad], [r["y"] for r in bad], c="tab:red", s=30,
                       marker="+" if hollow else "x", label=f"failure{tag} ({len(bad)})")
    if box is not None:
        dx, dy = box
        ax.add_patch(plt.Rectangle((NOMINAL[0] - dx, NOMINAL[1] - dy), 2 * dx, 2 * dy,
                                   fill=False, ls="--", color="0.4"))
    (tx, ty), (hx, hy) = table_top()
    ax.add_patch(plt.Rectangle((tx - hx, ty - hy), 2 * hx, 2 * hy, fill=False, color="tab:brown",
                               lw=1, label="table top (a glass past its edge falls)"))
    ax.plot([NOMINAL[0]], [NOMINAL[1]], "k*", ms=12, label="nominal")
    ax.plot([0], [0], "ks", ms=8, label="arm base (world origin)")
    ax.set_xlabel("glass x [m]")
    ax.set_ylabel("glass y [m]")
    ax.set_aspect("equal")
    ax.legend(fontsize=7, loc="best")
    ax.set_title("grasp and lift success vs glass position")
    ax = axes[1]
    every = results + (extra or [])
    d = [math.hypot(r["x"], r["y"]) for r in every]
    r_end = [1000 * r["r_end_m"] if r["r_end_m"] is not None else float("nan") for r in every]
    low = [100 * (r["lift_max_m"] or 0.0) < 100 * LIFT_M for r in every]
    ax.scatter(d, r_end, s=14, c=["tab:red" if not r["success"] else "tab:green"
                                  for r in every])
    ax.axhline(1000 * HELD_R_M, ls="--", color="0.4", lw=1)
    ax.text(min(d), 1000 * HELD_R_M + 0.3, "success threshold (20 mm)", fontsize=8,
            color="0.3")
    ax.set_ylim(0, 1000 * HELD_R_M * 1.15)
    ax.set_xlabel("distance of the glass from the arm base [m]")
    ax.set_ylabel("pinch point from the glass axis at the end [mm]")
    ax.set_title(f"hold at the end of the lift ({sum(low)} run{'' if sum(low) == 1 else 's'} "
                 "lifted < 8 cm)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def summarize(results: list[dict], seconds: float) -> dict:
    n = len(results)
    statuses: Counter = Counter()
    for r in results:
        statuses.update(r["status_counts"])
    succ = sum(r["success"] for r in results)
    by_phase: dict = {}
    for r in results:
        for ph, c in r["status_by_phase"].items():
            by_phase.setdefault(ph, Counter()).update(c)
    by_phase = {ph: dict(sorted(c.items())) for ph, c in by_phase.items()}
    return {"runs": n, "successes": succ, "success_rate": succ / n if n else 0.0,
            "reached_lift": sum(r["final_phase"] == "lift" for r in results),
            "joint_limit_violations": sum(r["joint_limit_violations"] for r in results),
            "runs_with_violations": sum(r["joint_limit_violations"] > 0 for r in results),
            "max_excess_rad": max((r["joint_limit_max_excess_rad"] for r in results),
                                  default=0.0),
            "runs_with_excess_over_1mrad": sum(r["joint_limit_max_excess_rad"] > 1e-3
                                               for r in results),
            "violating_joints": dict(Counter(j for r in results
                                             for j in r["violating_joints"])),
            "status_counts": dict(sorted(statuses.items())),
            "status_by_phase": by_phase,
            "failure_causes": dict(Counter(r["cause"] for r in results if not r["success"])),
            "steps": sum(r["steps"] for r in results), "wall_s": seconds}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-n", type=int, default=200, help="number of runs (default 200)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=max(1, min(4, os.cpu_count() or 1)))
    ap.add_argument("--dx", type=float, default=0.10, help="x range: nominal +- dx [m]")
    ap.add_argument("--dy", type=float, default=0.10, help="y range: nominal +- dy [m]")
    ap.add_argument("--out", default=str(ROOT / "out" / "montecarlo"))
    ap.add_argument("--doc", action="store_true",
                    help="also write the figure to docs/montecarlo_success.png (with "
                         "--replot: and every study's runs to docs/montecarlo_results.csv)")
    ap.add_argument("--replot", nargs="+", metavar="RESULTS_JSON",
                    help="only redraw the figure from saved results.json files (the first "
                         "is the main run, a second is drawn hollow) into --out")
    args = ap.parse_args(argv)
    if args.replot:
        loaded = [json.loads(Path(f).read_text(encoding="utf-8")) for f in args.replot]
        main_run = loaded[0]
        fig = plot(main_run["runs"], Path(args.out) / "success.png",
                   extra=[r for d in loaded[1:] for r in d["runs"]],
                   box=(main_run["summary"]["dx"], main_run["summary"]["dy"]))
        if args.doc:
            shutil.copy(fig, ROOT / "docs" / "montecarlo_success.png")
            # every study's runs, labelled by its box (half-widths dx x dy, m)
            write_csv(ROOT / "docs" / "montecarlo_results.csv",
                      [(f"box_{d['summary']['dx']:.2f}x{d['summary']['dy']:.2f}", d["runs"])
                       for d in loaded])
        print(fig)
        return 0
    from itasc_dsl.pipeline import Pipeline, check_file

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    build = out / "build"
    program, _ = check_file(SPEC)
    Pipeline().compile_program(program, build)
    poses = sample_poses(args.n, args.seed, args.dx, args.dy)
    work = tempfile.mkdtemp(prefix="itasc_mc_")
    jobs = [(i, pose, str(build), work) for i, pose in enumerate(poses)]
    t0 = time.perf_counter()
    results = []
    try:
        if args.jobs > 1:
            import multiprocessing as mp

            with mp.get_context("fork").Pool(args.jobs) as pool:
                for r in pool.imap_unordered(one_run, jobs):
                    results.append(r)
                    _progress(r, len(results), args.n, t0)
        else:
            for j in jobs:
                r = one_run(j)
                results.append(r)
                _progress(r, len(results), args.n, t0)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    results.sort(key=lambda r: r["i"])
    summary = summarize(results, time.perf_counter() - t0)
    summary.update(seed=args.seed, dx=args.dx, dy=args.dy, nominal=NOMINAL,
                   lift_threshold_m=LIFT_M, held_r_m=HELD_R_M)
    (out / "results.json").write_text(json.dumps({"summary": summary, "runs": results},
                                                 indent=1), encoding="utf-8")
    write_csv(out / "results.csv", [(None, results)])
    fig = plot(results, out / "success.png", box=(args.dx, args.dy))
    if args.doc:
        shutil.copy(fig, ROOT / "docs" / "montecarlo_success.png")
    print(json.dumps(summary, indent=1))
    return 0


CSV_KEYS = ["i", "x", "y", "yaw_deg", "success", "final_phase", "lift_max_m", "lift_end_m",
            "r_end_m", "r_end_approach_m", "glass_moved_m", "glass_min_z_m",
            "joint_limit_violations", "joint_limit_max_excess_rad", "steps", "cause"]


def write_csv(path: Path, studies: list[tuple[str | None, list[dict]]]) -> None:
    """One line per run; with a study label (not None) in a first column `run`."""
    labelled = any(label is not None for label, _ in studies)
    with open(path, "w", encoding="utf-8") as f:
        f.write(",".join((["run"] if labelled else []) + CSV_KEYS + ["status_counts"]) + "\n")
        for label, runs in studies:
            for r in runs:
                cells = ([label] if labelled else []) + [
                    "" if r.get(k) is None else f"{r[k]:.6g}" if isinstance(r[k], float)
                    else str(r[k]) for k in CSV_KEYS]
                f.write(",".join(cells) + ","
                        + ";".join(f"{k}={v}" for k, v in sorted(r["status_counts"].items()))
                        + "\n")


def _progress(r: dict, k: int, n: int, t0: float) -> None:
    print(f"[{k}/{n} {time.perf_counter() - t0:.0f} s] run {r['i']}: x {r['x']:.3f} "
          f"y {r['y']:.3f} yaw {r['yaw_deg']:+.0f} -> "
          f"{'success' if r['success'] else 'FAIL'} (phase {r['final_phase']}, lift "
          f"{r['lift_max_m']}, statuses {r['status_counts']})", file=sys.stderr, flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
