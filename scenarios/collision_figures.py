"""Figures of the collision scenario and of its Monte Carlo study (docs/collision.md)."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib
import mujoco
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def scenario_figures(out: Path, margin: float, allowance: float = 0.0) -> None:
    """out/clearance.png (MuJoCo's clearance and the goal error against time, both
    modes; a panel near the margin, in mm, for the run with avoidance) and
    out/final_poses.png (renders of the last traced configuration)."""
    fig, (ax, zx, bx) = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True,
                                     gridspec_kw={"height_ratios": [3, 2, 2]})
    for mode, label in (("off", "without avoidance"), ("on", "with avoidance")):
        d = np.loadtxt(out / mode / "clearance.csv", delimiter=",", skiprows=1)
        ax.plot(d[:, 0], d[:, 1] * 100, label=label)
        bx.plot(d[:, 0], d[:, 2] * 100, label=label)
        if mode == "on":
            zx.plot(d[:, 0], d[:, 1] * 1e3, color="C1", label=label)
    ax.axhline(100 * margin, color="k", lw=0.8, ls="--", label=f"margin ({100 * margin:g} cm)")
    ax.axhline(0.0, color="r", lw=0.8)
    ax.set_ylabel("clearance robot-glass (cm)\n(MuJoCo, mj_geomDistance)")
    ax.set_ylim(-1, 8)
    ax.legend(loc="upper right")
    zx.axhline(1e3 * margin, color="k", lw=0.8, ls="--", label=f"margin ({1e3 * margin:g} mm)")
    if allowance:
        zx.axhline(1e3 * (margin + allowance), color="0.5", lw=0.8, ls=":",
                   label=f"held by the rows (+ allowance {1e3 * allowance:g} mm)")
    zx.set_ylim(1e3 * margin - 0.05, 1e3 * (margin + allowance) + 0.15)
    zx.set_ylabel("near the margin (mm)")
    zx.legend(loc="upper right", fontsize=8)
    bx.set_xlabel("t (s)")
    bx.set_ylabel("pinch point to target (cm)")
    bx.set_yscale("log")
    bx.legend(loc="upper right")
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


def study_figure(rows: list[dict], path: Path, margin: float) -> None:
    """The placements (which collide without avoidance, which are reached with it) and
    the smallest clearance of every run with avoidance against the margin."""
    path.parent.mkdir(parents=True, exist_ok=True)
    x = np.array([float(r["x"]) for r in rows])
    y = np.array([float(r["y"]) for r in rows])
    hit = np.array([int(r["off_contact_steps"]) > 0 for r in rows])
    reached = np.array([r["on_reached"] in ("True", True) for r in rows])
    clear = np.array([float(r["on_min_clearance_m"]) for r in rows])
    gap = np.array([float(r["on_min_controller_gap_m"]) for r in rows])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    for sel, style, label in ((hit & reached, "o", "collides without, reached with"),
                              (~hit & reached, "s", "clear without, reached with"),
                              (~reached, "x", "not reached with avoidance")):
        ax.plot(y[sel], x[sel], style, ms=5, mfc="none" if style != "x" else None,
                label=f"{label} ({int(sel.sum())})")
    ax.plot([-0.3, 0.3], [0.45, 0.45], "k--", lw=0.8, label="straight path of the hand")
    ax.set_xlim(-0.3, 0.3)
    ax.set_xlabel("obstacle y (m)")
    ax.set_ylabel("obstacle x (m)")
    ax.set_title(f"{len(rows)} placements")
    ax.legend(fontsize=8, loc="lower right")
    order = np.argsort(clear)
    bx.plot(100 * clear[order], ".", label="MuJoCo (true cylinder)")
    bx.plot(100 * gap[order], ".", label="controller (its lower bound for the glass)")
    bx.axhline(100 * margin, color="k", lw=0.8, ls="--", label="margin")
    bx.axhline(100 * (margin - 0.002), color="r", lw=0.8, ls=":", label="margin - 2 mm")
    bx.set_xlabel("run (sorted by MuJoCo clearance)")
    bx.set_ylabel("smallest clearance with avoidance (cm)")
    bx.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
