"""Figures of the geometric-uncertainty scenarios (scenarios/uncertainty.py,
docs/uncertainty.md), from the runs' traces:

- ``conveyor_r.png``: the true distance r of the pinch point from the moving glass's
  axis in the three conveyor runs, with the lag v / K of a pure feedback law;
- ``conveyor_estimate.png``: run (iii)'s estimate of the glass's position and velocity
  against MuJoCo's, with its +-2 sigma band;
- ``range_estimate.png``: the range-finder run's estimate against the truth, and its
  standard deviations shrinking during the scan;
- ``range_r.png``: the pinch point's distance from the glass's axis and the glass's
  height, with the range finder and with the prior alone.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from itasc_dsl.sim.figures import save_figure, shade_phases
from itasc_dsl.sim.trace import Trace

COLORS = {"known": "tab:red", "feedforward": "tab:green", "estimated": "tab:blue",
          "hostile": "tab:purple", "located": "tab:blue", "prior": "tab:red"}
LABELS = {"known": "(i) pose known, no feed-forward", "feedforward": "(ii) true twist fed forward",
          "estimated": "(iii) estimated from the camera",
          "hostile": "(iv) as (iii), a bad camera", "located": "with the range finder",
          "prior": "prior alone (no readings)"}


def conveyor_figures(traces: dict[str, Trace], out: Path, gain: float,
                     true_r: Callable[[Trace], np.ndarray]) -> list[Path]:
    paths = []
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6.5))
    ref = traces.get("estimated") or next(iter(traces.values()))
    t_lift = ref.phase_start("lift") or ref.t[-1]
    for key, tr in traces.items():
        r = 1000 * true_r(tr)
        a.semilogy(tr.t, np.maximum(r, 1e-3), color=COLORS[key], label=LABELS[key], lw=1.4)
        m = (tr.t >= 4.0) & (tr.t <= t_lift)
        b.plot(tr.t[m], r[m], color=COLORS[key], label=LABELS[key], lw=1.4)
    v = np.abs(np.gradient(ref["glass.y"], ref.t))
    close = ref.phase_start("close") or 0.0
    speed = float(np.median(v[(ref.t > close) & (ref.t < close + 4)]))
    for ax in (a, b):
        ax.axhline(1000 * speed / gain, color="k", ls="--", lw=1.0)
        ax.grid(alpha=0.3)
    b.text(0.01, 1000 * speed / gain, f"  v / K = {1000 * speed / gain:.1f} mm",
           transform=b.get_yaxis_transform(), va="bottom", fontsize=8)
    shade_phases(a, ref)
    shade_phases(b, ref, label=False)
    a.set_ylabel("r (true)  [mm]")
    a.set_title("distance of the pinch point from the glass's axis (MuJoCo), "
                f"conveyor at {100 * speed:.1f} cm/s", fontsize=10, pad=14)
    a.legend(fontsize=8, loc="upper right")
    b.set_ylabel("r (true)  [mm]")
    b.set_xlabel("time [s]")
    b.set_title("from 4 s to the lift, linear", fontsize=9)
    fig.tight_layout()
    paths.append(save_figure(fig, out / "conveyor_r.png"))

    tr = traces.get("estimated")
    if tr is not None:
        fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
        for axis, col in (("x", "tab:orange"), ("y", "tab:blue")):
            e = 1000 * (tr[f"est.glass.{axis}"] - tr[f"glass.{axis}"])
            s = 2000 * tr[f"sd.glass.{axis}"]
            a.plot(tr.t, e, color=col, lw=1.0, label=f"{axis}: estimate - MuJoCo")
            a.fill_between(tr.t, -s, s, color=col, alpha=0.15, label=f"{axis}: +-2 sigma")
            vt = 1000 * np.gradient(tr[f"glass.{axis}"], tr.t)
            b.plot(tr.t, 1000 * tr[f"est.glass.v{axis}"], color=col, lw=1.2,
                   label=f"v{axis}: estimate")
            b.plot(tr.t, vt, color=col, lw=0.8, ls=":", label=f"v{axis}: MuJoCo")
        a.set_ylim(-8, 8)
        b.set_ylim(-40, 20)
        shade_phases(a, tr)
        shade_phases(b, tr, label=False)
        a.set_ylabel("position error  [mm]")
        a.set_title("run (iii): the estimate of the glass's position and velocity",
                    fontsize=10, pad=14)
        b.set_ylabel("velocity  [mm/s]")
        b.set_xlabel("time [s]")
        for ax in (a, b):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=2, loc="lower left")
        fig.tight_layout()
        paths.append(save_figure(fig, out / "conveyor_estimate.png"))
    return paths


def range_figures(traces: dict[str, Trace], out: Path,
                  true_r: Callable[[Trace], np.ndarray]) -> list[Path]:
    paths = []
    tr = traces.get("located")
    if tr is not None:
        fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
        for axis, col in (("x", "tab:orange"), ("y", "tab:blue")):
            e = 1000 * (tr[f"est.glass.{axis}"] - tr[f"glass.{axis}"])
            s = 2000 * tr[f"sd.glass.{axis}"]
            a.plot(tr.t, e, color=col, lw=1.2, label=f"{axis}: estimate - MuJoCo")
            a.fill_between(tr.t, e * 0 - s, s, color=col, alpha=0.15, label=f"{axis}: +-2 sigma")
            b.semilogy(tr.t, 1000 * tr[f"sd.glass.{axis}"], color=col, lw=1.4,
                       label=f"sd of {axis}")
        a.set_ylim(-45, 45)
        shade_phases(a, tr)
        shade_phases(b, tr, label=False)
        a.set_ylabel("position error  [mm]")
        a.set_title("the glass located by the range finder: estimate against MuJoCo",
                    fontsize=10, pad=14)
        b.set_ylabel("standard deviation  [mm]")
        b.set_xlabel("time [s]")
        for ax in (a, b):
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7, ncol=2, loc="upper right")
        fig.tight_layout()
        paths.append(save_figure(fig, out / "range_estimate.png"))
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for key, t in traces.items():
        a.plot(t.t, 1000 * true_r(t), color=COLORS[key], lw=1.4, label=LABELS[key])
        b.plot(t.t, t["glass.z"], color=COLORS[key], lw=1.4, label=LABELS[key])
    ref = tr if tr is not None else next(iter(traces.values()))
    shade_phases(a, ref)
    shade_phases(b, ref, label=False)
    a.set_ylim(0, 80)
    a.set_ylabel("r (true)  [mm]")
    a.set_title("the pinch point's distance from the glass's true axis", fontsize=10, pad=14)
    b.set_ylabel("glass height  [m]")
    b.set_xlabel("time [s]")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    paths.append(save_figure(fig, out / "range_r.png"))
    return paths
