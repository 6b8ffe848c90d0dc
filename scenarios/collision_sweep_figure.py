"""The figure of the collision sweep with avoidance (docs/collision.md, "The Monte Carlo
study"): each placement's smallest controller clearance in this sweep and in earlier ones
(the same 200 placements), beside the margin.

    .venv/bin/python -m scenarios.collision_sweep_figure \
        docs/figures/collision/collision_sweep_clearance.png \
        OLDEST.csv "its label" ... docs/collision_sweep/results.csv "this sweep"

Each CSV a sweep's results.csv (an earlier one from git, for example
`git show db3f729:docs/collision_sweep/results.csv`); the placements are ordered by the
first one's clearance, and the map on the left is of the last one.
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


def figure(out: Path, sweeps: list[tuple[Path, str]]) -> Path:
    """out: the figure; sweeps: (results.csv, label), the oldest first, this sweep last."""
    gaps = [_min_gaps(path) for path, _ in sweeps]
    runs = sorted(set.intersection(*(set(g) for g in gaps)))
    a = gaps[-1]
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    sc = left.scatter([a[k][0] for k in runs], [a[k][1] for k in runs],
                      c=[1e3 * (a[k][2] - MARGIN) for k in runs], cmap="viridis", s=18)
    fig.colorbar(sc, ax=left, label="smallest clearance minus margin (mm), last sweep")
    left.set_xlabel("glass x (m)")
    left.set_ylabel("glass y (m)")
    left.set_title("placements (hand's straight path: x = 0.45 m)")
    order = sorted(runs, key=lambda k: gaps[0][k][2])
    for g, (_, label) in zip(gaps, sweeps, strict=True):
        right.plot([1e3 * g[k][2] for k in order], ".", ms=4, label=label)
    right.axhline(1e3 * MARGIN, color="k", ls="--", lw=1, label="margin")
    right.axhline(1e3 * (MARGIN - CLEARANCE_SLACK), color="r", lw=1, label="margin - 2 mm")
    right.set_xlabel("placements, by the first sweep's smallest clearance")
    right.set_ylabel("smallest controller clearance (mm)")
    right.set_ylim(7.5, 11.0)
    right.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


if __name__ == "__main__":
    args = sys.argv[1:]
    if len(args) < 3 or len(args) % 2 == 0:
        sys.exit("usage: python -m scenarios.collision_sweep_figure OUT.png "
                 "RESULTS.csv LABEL [RESULTS.csv LABEL ...]")
    print(figure(Path(args[0]), [(Path(args[i]), args[i + 1])
                                 for i in range(1, len(args), 2)]))
