"""The figure of the collision sweep with avoidance (docs/collision.md, "The Monte Carlo
study"): each placement's smallest controller clearance, this sweep's against an earlier
one's (the same 200 placements), beside the margin.

    .venv/bin/python -m scenarios.collision_sweep_figure docs/collision_sweep/results.csv \
        OLD_RESULTS.csv docs/figures/collision/collision_sweep_clearance.png

OLD_RESULTS.csv: an earlier sweep's results.csv, for example the record of commit db3f729
(`git show db3f729:docs/collision_sweep/results.csv`).
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .collision import CLEARANCE_SLACK, MARGIN  # noqa: E402


def _min_gaps(path: Path) -> dict[int, tuple[float, float, float]]:
    """run -> (x, y, min_gap_m) of the runs with avoidance."""
    return {int(r["run"]): (float(r["pose.obstacle.x"]), float(r["pose.obstacle.y"]),
                            float(r["min_gap_m"]))
            for r in csv.DictReader(path.open()) if r["set.avoidance"] == "on"}


def figure(new: Path, old: Path, out: Path) -> Path:
    a, b = _min_gaps(new), _min_gaps(old)
    runs = sorted(set(a) & set(b))
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    sc = left.scatter([a[k][0] for k in runs], [a[k][1] for k in runs],
                      c=[1e3 * (a[k][2] - MARGIN) for k in runs], cmap="viridis", s=18)
    fig.colorbar(sc, ax=left, label="smallest clearance minus margin (mm), this sweep")
    left.set_xlabel("glass x (m)")
    left.set_ylabel("glass y (m)")
    left.set_title("placements (hand's straight path: x = 0.45 m)")
    order = sorted(runs, key=lambda k: b[k][2])
    right.plot([1e3 * b[k][2] for k in order], ".", ms=4,
               label="commit 3bcbef2 (distance rows only)")
    right.plot([1e3 * a[k][2] for k in order], ".", ms=4,
               label="with the competing features' rows")
    right.axhline(1e3 * MARGIN, color="k", ls="--", lw=1, label="margin")
    right.axhline(1e3 * (MARGIN - CLEARANCE_SLACK), color="r", lw=1, label="margin - 2 mm")
    right.set_xlabel("placements, by the earlier sweep's smallest clearance")
    right.set_ylabel("smallest controller clearance (mm)")
    right.set_ylim(7.5, 11.0)
    right.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(figure(*(Path(v) for v in sys.argv[1:4])))
