"""Figures of the claim-2 map (``scenarios/claim2_map.py``, docs/scenario.md)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from itasc_dsl.sim.figures import save_figure

# run A's end of the approach: the paper's lower limit blue, the upper red
CLASS_STYLE = {
    "lower": dict(color="tab:blue", label="A ends at the lower limit (the paper)"),
    "upper": dict(color="tab:red", label="A ends at the upper limit"),
    "inside": dict(color="#e8c547", label="A ends inside the band"),
    "outside": dict(color="tab:purple", label="A ends outside the band"),
    "not reached": dict(color="0.75", label="approach not finished (out of reach)"),
    "no start": dict(color="white", label="no initial pose (IK)"),
}
SHOULDER_Z = 0.31  # height of arm_j2's axis above the robot base (lwr_sdh.xml) [m]


def claim2_map(points, path, default_glass=(0.55, 0.20)) -> Path:
    """One panel per (table height, initial pose): run A's h at the end of the approach
    over the glass positions (x, y); a black ring where both runs end as in the paper's
    Fig. 6b (start above the band, B at the upper limit, A at the lower)."""
    heights = sorted({p.height for p in points})
    poses = list(dict.fromkeys(p.pose for p in points))
    xs = sorted({p.x for p in points})
    step = min(np.diff(xs)) if len(xs) > 1 else 0.05
    fig, axes = plt.subplots(len(heights), len(poses), figsize=(3.1 * len(poses) + 0.6,
                                                               3.0 * len(heights) + 0.9),
                             squeeze=False, sharex=True, sharey=True)
    for r, z in enumerate(heights):
        for c, pose in enumerate(poses):
            ax = axes[r][c]
            pts = [p for p in points if p.height == z and p.pose == pose]
            for p in pts:  # one cell per glass position, centred on it
                ax.add_patch(plt.Rectangle((p.x - step / 2, p.y - step / 2), step, step,
                                           facecolor=CLASS_STYLE[p.class_a]["color"],
                                           edgecolor="0.6", linewidth=0.3))
            f6 = [p for p in pts if p.fig6b]
            if f6:
                ax.scatter([p.x for p in f6], [p.y for p in f6], marker="o", s=10,
                           facecolors="none", edgecolors="k", linewidths=0.8)
            ax.plot(*default_glass, marker="*", color="k", markersize=9, linestyle="none")
            ax.add_patch(plt.Circle((0, 0), 0.07, color="0.4"))
            ax.set_aspect("equal")
            ax.set_xlim(-0.1, max(xs) + step / 2 + 0.02)
            ys = [p.y for p in points]
            ax.set_ylim(min(ys) - step / 2 - 0.02, max(ys) + step / 2 + 0.02)
            if r == 0:
                ax.set_title(f"initial pose: {pose}", fontsize=9)
            if c == 0:
                ax.set_ylabel(f"glass centre {z:.2f} m above base\n(band z {z - 0.1:.2f}-"
                              f"{z + 0.1:.2f} m)\ny [m]", fontsize=8)
            if r == len(heights) - 1:
                ax.set_xlabel("x [m]", fontsize=8)
            ax.tick_params(labelsize=7)
    handles = [plt.Line2D([], [], marker="s", linestyle="none", color=st["color"],
                          markeredgecolor="0.6", markersize=7, label=st["label"])
               for st in CLASS_STYLE.values()]
    handles += [plt.Line2D([], [], marker="o", linestyle="none", markerfacecolor="none",
                           markeredgecolor="k", label="the paper's Fig. 6b (A lower, B upper)"),
                plt.Line2D([], [], marker="*", linestyle="none", color="k",
                           label="the spec's glass (0.55, 0.20)")]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.suptitle(f"Claim 2: where run A's h ends (end of the approach, kinematic); "
                 f"the shoulder (arm_j2) is {SHOULDER_Z:.2f} m above the base", fontsize=10)
    fig.tight_layout(rect=(0, 0.09, 1, 0.97))
    return save_figure(fig, path)


def claim2_height(sweep, path, band=(-0.1, 0.1)) -> Path:
    """Run A's and B's h at the end of the approach (and A's at the end of ``close``)
    against the height of the glass centre above the robot base, at one (x, y); the line
    where the pinch point is level with the shoulder, h = z_shoulder - z_glass."""
    z = np.array([p.height for p in sweep])
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    ax.plot(z, [p.h_a for p in sweep], "o-", color="tab:blue",
            label="run A (index), end of the approach")
    ax.plot(z, [p.h_a_close for p in sweep], "s:", color="tab:blue", markersize=4,
            label="run A, end of `close` (the index acts 10 s more)")
    ax.plot(z, [p.h_b for p in sweep], "^-", color="tab:red",
            label="run B (no index), end of the approach")
    zz = np.linspace(z.min(), z.max(), 200)
    ax.plot(zz, SHOULDER_Z - zz, color="k", linestyle="--", linewidth=1.0,
            label="pinch point level with the shoulder")
    for lim in band:
        ax.axhline(lim, color="0.3", linestyle="-", linewidth=0.8)
    h0 = [p.h_start for p in sweep]
    ax.set_ylim(band[0] - 0.05, max(band[1] + 0.05, 0.05 + max(h0) if h0 else 0))
    ax.set_xlabel("glass centre above the robot base [m] (the spec's scene: 0.15)")
    ax.set_ylabel("h at the end [m]")
    x, y = sweep[0].x, sweep[0].y
    ax.set_title(f"h where the runs end, glass at ({x:.2f}, {y:.2f}); start "
                 f"h = {sweep[0].h_start:.2f} m (pose: {sweep[0].pose})", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return save_figure(fig, path)
