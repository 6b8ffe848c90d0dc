"""Figures of simulation runs (matplotlib, Agg) and MuJoCo offscreen renders.

Generic figures, for any spec:

- single-run figures (written by ``sim.run_spec``): ``outputs.png`` (every output that
  is not a joint), ``joints.png`` (arm and hand joints), ``final_pose.png`` (renders);
- :func:`snapshots`: renders at the start of chosen phases and at the end of a run;
- :func:`render_state`: a render of a run's ``run.json`` state;
- helpers for figures of traces: :func:`shade_phases`, :func:`as_trace`,
  :func:`save_figure`.

The figures of the paper's scenarios (Fig. 6-8, the envelope grasp, the contact grasp,
the claim-2 map) are in ``scenarios/figures.py``, outside the package.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .trace import Trace, load_state, load_trace  # noqa: E402

# the hand joints of the robot model (specs/models/lwr_sdh.xml): joints_figure puts them
# in the lower panel
BASE = ["f1_base", "f2_base", "f3_base"]
OTHER = ["f1_distal", "f2_distal", "f3_distal", "f1_rot", "f2_rot"]
PHASE_COLORS = ["#f2f2f2", "#e3ecf7", "#eaf5e3", "#f7efe3", "#efe3f7"]


def as_trace(x) -> Trace:
    """A :class:`Trace`, or the path of a ``trace.csv`` loaded as one."""
    return x if isinstance(x, Trace) else load_trace(x)


def shade_phases(ax, tr: Trace, label: bool = True, t_min: float | None = None) -> None:
    """Light background per phase, phase names on top (only of the phases that end after
    ``t_min``, for a plot that starts there)."""
    names = list(dict.fromkeys(tr.phase.tolist()))
    for k, name in enumerate(names):
        idx = np.nonzero(tr.phase == name)[0]
        t0, t1 = tr.t[idx[0]], tr.t[idx[-1]]
        ax.axvspan(t0, t1, color=PHASE_COLORS[k % len(PHASE_COLORS)], zorder=0)
        if t_min is not None:
            if t1 <= t_min:
                continue
            t0 = max(t0, t_min)
        if label:
            ax.text(0.5 * (t0 + t1), 1.0, name, transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=8, color="0.35")


# ---- renders ---------------------------------------------------------------------------


def render_state(state: dict, camera: str = "overview", size=(480, 640)) -> np.ndarray:
    """Render the scene of a run's ``run.json`` at its final ``qpos``."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    model = mujoco.MjModel.from_xml_path(state["scene"])
    data = mujoco.MjData(model)
    data.qpos[:] = state["final_qpos"]
    mujoco.mj_forward(model, data)
    h, w = size
    h = min(h, model.vis.global_.offheight)
    w = min(w, model.vis.global_.offwidth)
    with mujoco.Renderer(model, h, w) as r:
        r.update_scene(data, camera=camera)
        return r.render().copy()


def scene_cameras(scene, preferred=("overview", "side")) -> list:
    """The cameras to render a scene with: the ``preferred`` ones it has, else its first
    two, else MuJoCo's free camera (-1)."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(scene))
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
    cams = [c for c in preferred if c in names]
    return cams or names[:2] or [-1]


# ---- single run ------------------------------------------------------------------------


def single_run_figures(trace_path, state_path, out_dir) -> dict[str, Path]:
    """The figures of one run: outputs, joints, final pose render."""
    tr = load_trace(trace_path)
    out_dir = Path(out_dir)
    try:
        quantities = load_state(state_path).get("output_quantities")
    except OSError:
        quantities = None
    figs = {"outputs": outputs_figure(tr, out_dir / "outputs.png", quantities),
            "joints": joints_figure(tr, out_dir / "joints.png")}
    try:
        state = load_state(state_path)
        cams = scene_cameras(state["scene"])
        fig, axes = plt.subplots(1, len(cams), figsize=(4.5 * len(cams), 3.6), squeeze=False)
        for ax, cam in zip(axes[0], cams, strict=True):
            ax.imshow(render_state(state, camera=cam))
            ax.set_title(f"final pose, camera `{cam}`" if isinstance(cam, str) else
                         "final pose, free camera", fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
        fig.tight_layout()
        figs["final_pose"] = save_figure(fig, out_dir / "final_pose.png")
    except Exception as e:  # noqa: BLE001 - no GL here: the trace and plots still count
        print(f"itascc run: no render of the final pose ({type(e).__name__}: {e})")
    return figs


UNITS = {"length": " [m]", "angle": " [rad]", "plain": ""}


def outputs_figure(tr: Trace, path, quantities: dict[str, str] | None = None) -> Path:
    """Every output that is not a joint against time, one panel each. ``quantities``
    (output name -> "length" | "angle" | "plain", from ``run.json``) labels the units;
    without it only the pinch grasp's ``grasp.*`` outputs get units."""
    first_q = next(i for i, c in enumerate(tr.columns) if c.startswith("q."))
    names = tr.columns[2:first_q]
    fig, axes = plt.subplots(len(names), 1, figsize=(7.5, 1.6 * len(names) + 0.8), sharex=True,
                             squeeze=False)
    for ax, n in zip(axes[:, 0], names, strict=True):
        ax.plot(tr.t, tr[n], color="tab:blue", linewidth=1.2)
        shade_phases(ax, tr, label=ax is axes[0, 0])
        if quantities and n in quantities:
            unit = UNITS.get(quantities[n], "")
        else:
            unit = (" [m]" if n in ("grasp.h", "grasp.r") else
                    " [rad]" if n.startswith("grasp.") else "")
        ax.set_ylabel(n + unit, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    return save_figure(fig, path)


def joints_figure(tr: Trace, path) -> Path:
    joints = [c[2:] for c in tr.columns if c.startswith("q.")]
    arm = [j for j in joints if j not in BASE + OTHER]
    hand = [j for j in joints if j in BASE + OTHER]
    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    for j in arm:
        a.plot(tr.t, tr[f"q.{j}"], label=j, linewidth=1.2)
    for j in hand:
        b.plot(tr.t, tr[f"q.{j}"], label=j, linewidth=1.2)
    # a robot other than the reference one: its joints in the upper panel, nothing below
    titles = (("arm joints (measured)", "hand joints (measured)") if hand else
              ("joint coordinates (measured; rad, m)", "no hand joints"))
    for ax, title in zip((a, b), titles, strict=True):
        shade_phases(ax, tr, label=ax is a)
        ax.set_ylabel("angle [rad]" if hand or ax is b else "rad, m")
        ax.set_title(title, fontsize=10, pad=12 if ax is a else 4)
        ax.grid(alpha=0.3)
        if ax.get_lines():
            ax.legend(fontsize=7, ncol=4)
    b.set_xlabel("time [s]")
    fig.tight_layout()
    return save_figure(fig, path)


def save_figure(fig, path) -> Path:
    """Write ``fig`` as a PNG (120 dpi) to ``path`` (folders created) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def snapshots(state: dict, path, phases: list[str], camera: str = "side",
              size=(300, 360)) -> Path:
    """Renders of the scene at the start of each of ``phases`` (``phase_start_qpos`` of
    ``run.json``) and at the end of the run, side by side."""
    starts = state.get("phase_start_qpos") or {}
    frames = [(f"start of `{p}` ({state['phase_start_s'][p]:.1f} s)", starts[p])
              for p in phases if p in starts]
    frames.append((f"end ({state['duration_s']:.1f} s)", state["final_qpos"]))
    fig, axes = plt.subplots(1, len(frames), figsize=(2.6 * len(frames), 2.6 * size[0]
                                                       / size[1] + 0.4), squeeze=False)
    for ax, (title, qpos) in zip(axes[0], frames, strict=True):
        ax.imshow(render_state(dict(state, final_qpos=qpos), camera=camera, size=size))
        ax.set_title(title, fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    return save_figure(fig, path)
