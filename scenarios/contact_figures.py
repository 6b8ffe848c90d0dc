"""Figures of the contact-point grasp and its comparison with the synergy grasp
(``scenarios/contacts.py``, docs/contacts.md)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from itasc_dsl.sim.figures import save_figure, shade_phases
from itasc_dsl.sim.trace import Trace

COLORS = ("tab:green", "tab:orange", "tab:purple")
HAND = ("f1_base", "f1_distal", "f2_base", "f2_distal", "f3_base", "f3_distal", "f1_rot",
        "f2_rot")


def contact_depths(tr: Trace, targets, path) -> Path:
    """The contact chains over the run: (a) depth of each fingertip along its contact
    point's inward normal (``chain.z``, mm; < 0 outside the surface) with the surface and
    the grasp phase's target depth; (b) the tangential error ``hypot(x, y)`` (mm, log);
    (c) the pad's tilt against the surface normal ``hypot(roll, pitch)`` (deg, log)."""
    fig, (a, b, c) = plt.subplots(3, 1, figsize=(7.5, 8.0), sharex=True)
    for tg, color in zip(targets, COLORS, strict=False):
        ch = tg.chain
        a.plot(tr.t, 1000 * tr[f"{ch}.z"], color=color, linewidth=1.5,
               label=f"{ch}.z ({tg.site})")
        b.semilogy(tr.t, 1000 * np.maximum(np.hypot(tr[f"{ch}.x"], tr[f"{ch}.y"]), 1e-6),
                   color=color, linewidth=1.2, label=f"{ch}: hypot(x, y)")
        tilt = np.degrees(np.hypot(tr[f"{ch}.roll"], tr[f"{ch}.pitch"]))
        c.semilogy(tr.t, np.maximum(tilt, 1e-4), color=color, linewidth=1.2,
                   label=f"{ch}: hypot(roll, pitch)")
    a.axhline(0, color="k", linewidth=1.0)
    a.text(0.01, 0, " glass surface", transform=a.get_yaxis_transform(), va="bottom",
           fontsize=8)
    # the contact itself, magnified: from when the first tip is 2 mm from the surface
    near = np.nonzero(np.max([tr[f"{tg.chain}.z"] for tg in targets], axis=0) > -2e-3)[0] \
        if targets else np.array([], dtype=int)
    ins = a.inset_axes([0.06, 0.38, 0.3, 0.45]) if near.size else None
    if ins is not None:
        m = slice(near[0], None)
        for tg, color in zip(targets, COLORS, strict=False):
            ins.plot(tr.t[m], 1000 * tr[f"{tg.chain}.z"][m], color=color, linewidth=1.2)
        ins.axhline(0, color="k", linewidth=0.8)
        ins.set_ylim(-1.0, 1.5)
        ins.tick_params(labelsize=6)
        ins.set_title("near the surface [mm]", fontsize=7)
        ins.grid(alpha=0.3)
    for tg in targets[:1]:
        for ax in (a,) + ((ins,) if ins is not None else ()):
            ax.axhline(1000 * tg.depth, color="k", linestyle=":", linewidth=1.0)
    for ax in (a, b, c):
        shade_phases(ax, tr, label=ax is a)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper right")
    a.set_ylabel("depth inside [mm]")
    a.set_ylim(-40, 8)
    a.set_title("(a) each fingertip along its contact point's normal (target dotted)",
                fontsize=10, pad=14)
    b.set_ylabel("[mm]")
    b.set_title("(b) distance from the contact point's normal (tangential)", fontsize=10)
    c.set_ylabel("[deg]")
    c.set_title("(c) pad normal against the surface normal (priority 2)", fontsize=10)
    c.set_xlabel("time [s]")
    fig.suptitle("Contact-point grasp: the three contact chains (MuJoCo, physics on)",
                 fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)


def contact_hands(runs: dict[str, Trace], path) -> Path:
    """The eight hand joints over each run (one panel per run, deg)."""
    fig, axes = plt.subplots(len(runs), 1, figsize=(7.5, 2.9 * len(runs) + 0.6), sharex=True,
                             squeeze=False)
    for ax, (name, tr) in zip(axes[:, 0], runs.items(), strict=True):
        for j in HAND:
            ax.plot(tr.t, np.degrees(tr[f"q.{j}"]), linewidth=1.3, label=j,
                    linestyle="--" if j.endswith("_rot") else
                    (":" if j.endswith("distal") else "-"))
        shade_phases(ax, tr)
        ax.set_ylabel("angle [deg]")
        ax.set_title(f"{name} grasp", fontsize=10, pad=14)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4, loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("Hand joints: synergy grasp (bases only) and contact grasp", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)


def render_close(state: dict, qpos, body: str = "glass", size=(300, 340), azimuth=-150.0,
                 elevation=-15.0, distance=0.55) -> np.ndarray:
    """A render of ``state['scene']`` at ``qpos`` with a free camera looking at
    ``body`` (MuJoCo offscreen)."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    model = mujoco.MjModel.from_xml_path(state["scene"])
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = data.xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)]
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    with mujoco.Renderer(model, *size) as r:
        r.update_scene(data, camera=cam)
        return r.render().copy()


def contact_grasps(states: dict[str, dict], path) -> Path:
    """Renders of both grasps (rows) when the lift starts and at the end (columns)."""
    fig, axes = plt.subplots(len(states), 2, figsize=(6.4, 3.0 * len(states) + 0.3),
                             squeeze=False)
    for r, (name, st) in enumerate(states.items()):
        frames = [("lift starts", st["phase_start_qpos"]["lift"]),
                  (f"end ({st['duration_s']:.0f} s)", st["final_qpos"])]
        for c, (title, qpos) in enumerate(frames):
            ax = axes[r][c]
            ax.imshow(render_close(st, qpos))
            ax.set_title(f"{name} grasp: {title}", fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    return save_figure(fig, path)
