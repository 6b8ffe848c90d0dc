"""The Monte Carlo of the reference scenario over glass poses, on `itascc sweep`.

    make montecarlo       # itascc sweep specs/pinch_grasp.itasc -d tests/montecarlo.yaml ...
                          # then: python tests/montecarlo.py out/montecarlo --doc

The runs are an ordinary sweep (``tests/montecarlo.yaml``: the glass at random poses on
the table, the study's metrics and success conditions; robustness.mk gives the wider
studies by their ranges and seeds on the command line). This script reads the sweeps'
results (``results.csv`` and ``sweep.json`` of each folder) and writes what
docs/robustness.md quotes:

- ``study.json`` in the first folder: the study's summary (successes, lift reached,
  joint-limit violations and the joints, status counts overall and per phase, phase
  starts, the ranges of every metric, a cause for each failure);
- ``success.png`` there: success by glass position (the first study filled, the others
  hollow) and how far the pinch point ended from the glass axis against the glass's
  distance from the arm base; ``--doc`` copies it to docs/montecarlo_success.png and
  writes every study's runs to docs/montecarlo_results.csv (column ``run``: the box).

``--compare A B`` checks that two sweeps of the same description have the same rows
except for the wall-time column (the local pool against Ray: robustness.mk's
``montecarlo-ray``).

Success of a run (tests/montecarlo.yaml): the lift phase is reached; the glass centre
rises >= 8 cm above its height at the start of the lift phase at some time in it; at
the last step it is still >= 8 cm up and the pinch point is within 2 cm of the glass axis.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

SCENE = ROOT / "specs" / "models" / "pinch_scene.xml"
NOMINAL = (0.55, 0.20, 0.15)
LIFT_M = 0.08
HELD_R_M = 0.02
METRICS = ("lift_max_m", "lift_end_m", "r_end_m", "r_end_approach_m", "glass_moved_m",
           "glass_min_z_m")


def _f(v: str | None) -> float | None:
    return None if v in (None, "") else float(v)


def _packed(text: str, sep: str = ";") -> dict[str, str]:
    return dict(item.split("=", 1) for item in filter(None, (text or "").split(sep)))


def load_study(folder: Path) -> tuple[dict, list[dict]]:
    """A sweep folder's description record and its runs (the last row of each run), as
    the study's run records: x, y, yaw_deg, success, the metrics, the summary numbers."""
    import csv

    record = json.loads((folder / "sweep.json").read_text(encoding="utf-8"))["sweep"]
    with open(folder / "results.csv", newline="", encoding="utf-8") as f:
        last = {int(r["run"]): r for r in csv.DictReader(f)}
    runs = []
    for i in sorted(last):
        r = last[i]
        run = {"i": i, "x": float(r["pose.glass.x"]), "y": float(r["pose.glass.y"]),
               "yaw_deg": math.degrees(float(r["pose.glass.yaw"])),
               "outcome": r["outcome"], "success": r["outcome"] == "success",
               "reason": r["reason"], "final_phase": r["final_phase"] or None,
               "steps": int(r["steps"]) if r["steps"] else 0,
               "joint_limit_violations": int(r["joint_limit_violations"] or 0),
               "joint_limit_max_excess_rad": float(r["joint_limit_max_excess_rad"] or 0.0),
               "violating_joints": {j: [int(v.split(":")[0]), float(v.split(":")[1])]
                                    for j, v in _packed(r["violating_joints"]).items()},
               "status_counts": {k: int(v) for k, v in _packed(r["status_counts"]).items()},
               "status_by_phase": {
                   ph: {k: int(v) for k, v in _packed(counts, ",").items()}
                   for ph, _, counts in (p.partition(":") for p in
                                         filter(None, r["status_by_phase"].split("|")))},
               "phase_start_s": {k: float(v) for k, v in _packed(r["phase_starts"]).items()}}
        run |= {m: _f(r.get(m)) for m in METRICS}
        run["cause"] = failure_cause(run)
        runs.append(run)
    return record, runs


def box_of(record: dict) -> tuple[float, float]:
    """The half-widths (dx, dy) of a study's box, from its description record."""
    laws = {v["name"]: v for v in record["variables"]}
    return laws["pose.glass.x"]["b"], laws["pose.glass.y"]["b"]


def failure_cause(r: dict) -> str | None:
    """A one-phrase reason for a failed run, from its numbers (None for a success)."""
    if r["success"]:
        return None
    if r.get("outcome") in ("error", "timeout", "crash"):
        return f"{r['outcome']}: {r.get('reason', '')}"
    if r["glass_min_z_m"] is not None and r["glass_min_z_m"] < NOMINAL[2] - 0.02:
        return "glass tipped over before the lift"
    if r["glass_moved_m"] is not None and r["glass_moved_m"] > 0.02:
        return "glass pushed > 2 cm before the lift"
    if r["final_phase"] != "lift":
        return f"lift not reached (stopped in {r['final_phase']})"
    if r["lift_max_m"] < LIFT_M:
        return "glass not lifted (slipped from the grip)"
    if r["lift_end_m"] < LIFT_M:
        return "glass dropped during the lift"
    return "hand off the glass axis at the end"


def summarize(runs: list[dict], record: dict) -> dict:
    """The study's numbers (docs/robustness.md, section 4)."""
    statuses: Counter = Counter()
    by_phase: dict = {}
    for r in runs:
        statuses.update(r["status_counts"])
        for ph, c in r["status_by_phase"].items():
            by_phase.setdefault(ph, Counter()).update(c)
    ok = [r for r in runs if r["success"]]
    ranges = {m: [min(vals), max(vals)] for m in METRICS
              if (vals := [r[m] for r in runs if r[m] is not None])}
    dx, dy = box_of(record)
    return {"runs": len(runs), "successes": len(ok),
            "success_rate": len(ok) / len(runs) if runs else 0.0,
            "reached_lift": sum(r["final_phase"] == "lift" for r in runs),
            "joint_limit_violations": sum(r["joint_limit_violations"] for r in runs),
            "runs_with_violations": sum(r["joint_limit_violations"] > 0 for r in runs),
            "max_excess_rad": max((r["joint_limit_max_excess_rad"] for r in runs), default=0.0),
            "violating_joints": dict(Counter(j for r in runs for j in r["violating_joints"])),
            "status_counts": dict(sorted(statuses.items())),
            "status_by_phase": {ph: dict(sorted(c.items())) for ph, c in by_phase.items()},
            "phase_starts": sorted({json.dumps(r["phase_start_s"]) for r in runs}),
            "ranges": ranges,
            "distance_from_base_m": [min(math.hypot(r["x"], r["y"]) for r in runs),
                                     max(math.hypot(r["x"], r["y"]) for r in runs)],
            "failure_causes": dict(Counter(r["cause"] for r in runs if not r["success"])),
            "steps": sum(r["steps"] for r in runs), "seed": record["seed"], "dx": dx, "dy": dy,
            "nominal": NOMINAL, "lift_threshold_m": LIFT_M, "held_r_m": HELD_R_M}


def table_top() -> tuple[tuple[float, float], tuple[float, float]]:
    """(centre x, y), (half-length x, y) of the table top, as MuJoCo compiles the scene."""
    from itasc_dsl.sim.placement import scene_facts

    top = scene_facts(SCENE, boxes=["table_top"]).boxes["table_top"]
    return top.centre, top.half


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
    low = [(r["lift_max_m"] or 0.0) < LIFT_M for r in every]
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


def compare(a: Path, b: Path) -> int:
    """0 if the sweeps in folders ``a`` and ``b`` have the same rows except ``wall_s``."""
    import csv

    def rows(folder: Path) -> dict[int, dict]:
        with open(folder / "results.csv", newline="", encoding="utf-8") as f:
            return {int(r["run"]): {k: v for k, v in r.items() if k != "wall_s"}
                    for r in csv.DictReader(f)}

    ra, rb = rows(a), rows(b)
    differ = sorted(i for i in set(ra) | set(rb) if ra.get(i) != rb.get(i))
    print(f"{a} and {b}: {len(ra)} and {len(rb)} runs; "
          + (f"{len(differ)} differ (first: run {differ[0]})" if differ
             else "the rows are identical except for wall_s"))
    return 1 if differ else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("studies", nargs="*", type=Path,
                    help="sweep folders (results.csv, sweep.json); the first is the main study")
    ap.add_argument("--doc", action="store_true",
                    help="copy the figure to docs/montecarlo_success.png and write every "
                         "study's runs to docs/montecarlo_results.csv")
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("A", "B"),
                    help="only check that two sweeps have the same rows (but wall_s)")
    args = ap.parse_args(argv)
    if args.compare:
        return compare(*args.compare)
    if not args.studies:
        ap.error("give at least one sweep folder")
    loaded = [load_study(folder) for folder in args.studies]
    (record, runs), others = loaded[0], loaded[1:]
    summary = summarize(runs, record)
    out = args.studies[0]
    (out / "study.json").write_text(json.dumps(
        {"summary": summary, "others": {str(f): summarize(r, d) for f, (d, r)
                                        in zip(args.studies[1:], others, strict=True)}},
        indent=1) + "\n", encoding="utf-8")
    fig = plot(runs, out / "success.png", extra=[r for _, rs in others for r in rs],
               box=box_of(record))
    if args.doc:
        shutil.copy(fig, ROOT / "docs" / "montecarlo_success.png")
        write_csv(ROOT / "docs" / "montecarlo_results.csv",
                  [("box_{:.2f}x{:.2f}".format(*box_of(d)), rs) for d, rs in loaded])
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
