"""Figures of a sweep's outcomes (matplotlib, Agg): written by ``itascc sweep``.

- :func:`success_map`: each run at an object's (x, y), marked by its outcome;
- :func:`success_vs`: the success rate against one input, with Wilson 95 % intervals
  (per value for a list or grid, per bin of runs for a random input), and the runs.

Here rather than in ``tools/sweep`` because matplotlib stays in the simulation stage.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["success_map", "success_vs"]

_STYLE = {
    "success": dict(marker="o", color="tab:green", s=18),
    "failure": dict(marker="x", color="tab:red", s=30),
    "error": dict(marker="s", color="black", s=22),
    "timeout": dict(marker="v", color="tab:orange", s=26),
    "crash": dict(marker="D", color="tab:purple", s=22),
}


def _wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    if n == 0:
        return 0.0, 1.0
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z / d * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, min(p, c - h)), min(1.0, max(p, c + h))  # rounding: keep p inside


def success_map(x: Sequence[float], y: Sequence[float], outcome: Sequence[str], path: Path,
                xlabel: str, ylabel: str, title: str) -> Path:
    """A scatter of the runs at (x, y) (m, world), one marker per outcome."""
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    xa, ya, oa = np.asarray(x, float), np.asarray(y, float), np.asarray(outcome)
    for name, style in _STYLE.items():
        sel = oa == name
        if sel.any():
            ax.scatter(xa[sel], ya[sel], label=f"{name} ({int(sel.sum())})", **style)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def success_vs(values: Sequence[float], outcome: Sequence[str], path: Path, label: str,
               bins: int = 10) -> Path:
    """Success rate against ``values`` (one input): per distinct value when there are few
    (a list or grid), else per bin of equal width; error bars are the Wilson 95 %
    interval; the runs themselves are drawn at 0 (not successful) and 1 (successful)."""
    v = np.asarray(values, float)
    ok = np.asarray(outcome) == "success"
    distinct = np.unique(v)
    if len(distinct) <= 12:
        centres, groups = distinct, [v == d for d in distinct]
    else:
        edges = np.linspace(v.min(), v.max(), bins + 1)
        idx = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, bins - 1)
        centres = 0.5 * (edges[:-1] + edges[1:])
        groups = [idx == b for b in range(bins)]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    rate, lo, hi, keep = [], [], [], []
    for c, g in zip(centres, groups, strict=True):
        n = int(g.sum())
        if n == 0:
            continue
        k = int(ok[g].sum())
        a, b = _wilson(k, n)
        keep.append(c)
        rate.append(k / n)
        lo.append(max(0.0, k / n - a))
        hi.append(max(0.0, b - k / n))
    ax.errorbar(keep, rate, yerr=[lo, hi], fmt="o-", color="tab:blue", capsize=3,
                label="success rate (Wilson 95 %)")
    jitter = 0.02 * (np.arange(len(v)) % 5 - 2)
    ax.scatter(v[ok], 1.0 + jitter[ok], s=8, color="tab:green", alpha=0.5, label="successful runs")
    ax.scatter(v[~ok], 0.0 + jitter[~ok], s=10, color="tab:red", alpha=0.6,
               label="other runs")
    ax.set_ylim(-0.1, 1.1)
    ax.set_xlabel(label)
    ax.set_ylabel("success")
    ax.set_title(f"success vs {label}")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
