"""Figures of the paper's scenarios (matplotlib, Agg; renders through MuJoCo).

The reference scenario (docs/scenario.md, Borghesan et al. Sec. V-D), from the traces of
runs A (with the manipulability index) and B (without):

- ``fig6_r_h.png``: ``grasp.r`` and ``grasp.h`` against time, band limits dashed (red
  solid = without, blue dash-dot = with, as in the paper), for the MuJoCo runs and, in
  ``fig6_kinematic.png``, the kinematic ones;
- ``fig8_fingers.png``: the finger joints during closing (the three base joints and the
  other five);
- ``iz.png``: the index ``i_z`` (and ``m_z = 1/sqrt(i_z)``) against time;
- ``fig7_final_poses.png``: offscreen renders of the final poses, side by side.

The envelope grasp (``specs/envelope_grasp.itasc``, docs/envelope.md), from one trace:
``approach.png``, ``fingers.png``, ``lift.png`` (renders: ``itasc_dsl.sim.figures``).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from itasc_dsl.sim.figures import BASE, OTHER, as_trace, render_state, save_figure, shade_phases
from itasc_dsl.sim.trace import Trace, load_state, load_trace

# paper Fig. 6: red solid = without, blue dash-dot = with the manipulability index
STYLE = {
    "without": dict(color="tab:red", linestyle="-", linewidth=1.6),
    "with": dict(color="tab:blue", linestyle="-.", linewidth=1.8),
}


def _runs(runs: dict) -> list[tuple[str, Trace, dict]]:
    """``{"with": trace, "without": trace}`` -> [(key, Trace, style)], 'without' first."""
    out = []
    for key in ("without", "with"):
        if key in runs and runs[key] is not None:
            out.append((key, as_trace(runs[key]), STYLE[key]))
    return out


def _label(key: str) -> str:
    return {"with": "with manipulability (run A)",
            "without": "without manipulability (run B)"}[key]


# ---- comparison figures ---------------------------------------------------------------


def fig6_r_h(runs: dict, path, band=(-0.1, 0.1), t_max: float | None = None,
             simulation: str = "MuJoCo, physics on") -> Path:
    """Paper Fig. 6: (a) r(t), (b) h(t) with the band limits dashed; ``simulation`` names
    the simulation in the title."""
    rs = _runs(runs)
    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    for key, tr, st in rs:
        a.plot(tr.t, 1000 * tr["grasp.r"], label=_label(key), **st)
        b.plot(tr.t, tr["grasp.h"], label=_label(key), **st)
    for lim in band:
        b.axhline(lim, color="k", linestyle="--", linewidth=1.0)
    b.text(0.99, band[1], " band upper limit", transform=b.get_yaxis_transform(),
           ha="right", va="bottom", fontsize=8)
    b.text(0.99, band[0], " band lower limit", transform=b.get_yaxis_transform(),
           ha="right", va="top", fontsize=8)
    if rs:
        shade_phases(a, rs[0][1])
        shade_phases(b, rs[0][1], label=False)
    a.set_ylabel("r  [mm]")
    a.set_title("(a) distance r of the pinch point from the glass axis", fontsize=10, pad=14)
    b.set_ylabel("h  [m]")
    b.set_xlabel("time [s]")
    b.set_title("(b) height h of the pinch point along the glass axis", fontsize=10)
    lo = min(band[0], *(np.nanmin(tr["grasp.h"]) for _, tr, _ in rs)) if rs else band[0]
    hi = max(band[1], *(np.nanmax(tr["grasp.h"]) for _, tr, _ in rs)) if rs else band[1]
    b.set_ylim(lo - 0.03, hi + 0.03)
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
        if t_max:
            ax.set_xlim(0, t_max)
    fig.suptitle(f"Fig. 6 - approach: outputs r and h ({simulation})", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)


def fig_iz(runs: dict, path) -> Path:
    """i_z = 1/m_z^2 and m_z against time."""
    rs = _runs(runs)
    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True)
    for key, tr, st in rs:
        iz = tr["i_z"]
        a.plot(tr.t, iz, label=_label(key), **st)
        b.plot(tr.t, 1.0 / np.sqrt(np.maximum(iz, 1e-12)), label=_label(key), **st)
    if rs:
        shade_phases(a, rs[0][1])
        shade_phases(b, rs[0][1], label=False)
    a.set_ylabel(r"$i_z = 1/m_z^2$")
    a.set_title(r"manipulability index $i_z$ along the glass axis (driven to 0 in run A)",
                fontsize=10, pad=14)
    b.set_ylabel(r"$m_z = 1/\sqrt{i_z}$")
    b.set_xlabel("time [s]")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def fig8_fingers(runs: dict, path, ramp_s: float = 10.0, phase: str = "close") -> Path:
    """Paper Fig. 8: finger joints against the time since ``phase`` started."""
    rs = _runs(runs)
    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    colors = {"f1_base": "tab:green", "f2_base": "tab:orange", "f3_base": "tab:purple"}
    t_end = ramp_s + 3.0
    for key, tr, st in rs:
        t0 = tr.phase_start(phase)
        if t0 is None:
            continue
        m = (tr.t >= t0 - 1.0) & (tr.t <= t0 + t_end)
        tt = tr.t[m] - t0
        for j in BASE:
            a.plot(tt, tr[f"q.{j}"][m], color=colors[j], linestyle=st["linestyle"],
                   linewidth=st["linewidth"], label=f"{j} ({key})")
        for j in OTHER:
            b.plot(tt, 1000 * tr[f"q.{j}"][m], linestyle=st["linestyle"], linewidth=1.2,
                   label=f"{j} ({key})")
    tr_ = np.linspace(-1.0, t_end, 300)
    ref = -np.pi / 2 + np.pi / 2 * np.clip(tr_ / ramp_s, 0, 1)
    a.plot(tr_, ref, color="k", linestyle=":", linewidth=1.2,
           label=r"ramp $-\pi/2 + (\pi/2)\,s_1(t)$")
    a.axvline(0, color="0.5", linewidth=0.8)
    a.axvline(ramp_s, color="0.5", linewidth=0.8)
    b.axvline(0, color="0.5", linewidth=0.8)
    b.axvline(ramp_s, color="0.5", linewidth=0.8)
    a.set_ylabel("base joint angle [rad]")
    a.set_yticks([-np.pi / 2, -np.pi / 4, 0])
    a.set_yticklabels([r"$-\pi/2$", r"$-\pi/4$", "0"])
    a.set_title(f"(a) base joints while $s_1$ ramps 0 -> 1 in {ramp_s:g} s "
                "(solid = run B, dash-dot = run A)", fontsize=10)
    b.set_ylabel("angle [mrad]")
    b.set_xlabel(f"time since the start of phase `{phase}` [s]")
    b.set_title("(b) the other five hand joints (distal, rotation): target 0", fontsize=10)
    a.legend(fontsize=7, ncol=2, loc="lower right")
    b.legend(fontsize=6, ncol=3, loc="best")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 8 - hand closing", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)


def fig7_final_poses(states: dict, path, cameras=("overview", "side"),
                     size=(480, 640)) -> Path:
    """Paper Fig. 7: offscreen renders of the final poses, runs side by side."""
    keys = [k for k in ("with", "without") if states.get(k)]
    cams = list(cameras)
    fig, axes = plt.subplots(len(cams), len(keys), figsize=(4.2 * len(keys), 3.3 * len(cams)),
                             squeeze=False)
    for c, cam in enumerate(cams):
        for k, key in enumerate(keys):
            st = states[key] if isinstance(states[key], dict) else load_state(states[key])
            img = render_state(st, camera=cam, size=size)
            ax = axes[c][k]
            ax.imshow(img)
            ax.set_xticks([])
            ax.set_yticks([])
            if c == 0:
                ax.set_title(("(a) " if key == "with" else "(b) ") + _label(key), fontsize=9)
            if k == 0:
                ax.set_ylabel(f"camera `{cam}`", fontsize=9)
    fig.suptitle("Fig. 7 - final poses (MuJoCo offscreen render)", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)



def fig6a_claim1(physics: dict, kinematic: dict, path, gain: float = 1.0,
                 t_max: float | None = None) -> Path:
    """Claim 1 in both simulations: (a) r of the four runs (log scale) against the
    first-order reference ``r(0) exp(-gain t)``; (b) |r_A - r_B| in each simulation
    (log scale). ``physics``, ``kinematic``: ``{"with": trace, "without": trace}``."""
    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    sims = (("MuJoCo", physics, 1.0), ("kinematic", kinematic, 0.6))
    for sim, runs, alpha in sims:
        for key, tr, st in _runs(runs):
            a.semilogy(tr.t, 1000 * np.maximum(tr["grasp.r"], 1e-9), alpha=alpha,
                       label=f"{sim}: {_label(key)}",
                       **dict(st, color=st["color"] if sim == "MuJoCo" else "0.3"))
    rs = _runs(kinematic)
    if rs:
        tr = rs[0][1]
        tt = np.linspace(0, tr.t[-1], 400)
        a.semilogy(tt, 1000 * tr["grasp.r"][0] * np.exp(-gain * tt), color="k",
                   linestyle=":", linewidth=1.2, label=rf"$r(0)\,e^{{-{gain:g} t}}$")
    for (sim, runs, _), color in zip(sims, ("tab:purple", "tab:green"), strict=True):
        A, B = as_trace(runs["with"]), as_trace(runs["without"])
        n = min(len(A.t), len(B.t))
        d = np.abs(A["grasp.r"][:n] - B["grasp.r"][:n])
        b.semilogy(A.t[:n], 1000 * np.maximum(d, 1e-9), color=color, linewidth=1.4,
                   label=f"{sim}: |r_A - r_B|")
    b.axhline(1.0, color="k", linestyle="--", linewidth=1.0)
    b.text(0.35, 1.0, "tolerance 1 mm", transform=b.get_yaxis_transform(), ha="left",
           va="bottom", fontsize=8)
    if rs:
        shade_phases(a, rs[0][1])
        shade_phases(b, rs[0][1], label=False)
    a.set_ylim(bottom=1e-3)
    a.set_ylabel("r  [mm]")
    a.set_title("(a) r in both runs, both simulations", fontsize=10, pad=14)
    b.set_ylim(1e-5, 10)
    b.set_ylabel("|r_A - r_B|  [mm]")
    b.set_xlabel("time [s]")
    b.set_title("(b) the difference between the runs: physics (servos) vs kinematic (Euler)",
                fontsize=10)
    for ax, loc in ((a, "upper right"), (b, "lower left")):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc=loc)
        ax.set_xlim(0, t_max if t_max else (rs[0][1].t[-1] if rs else None))
    fig.suptitle("Claim 1 (Fig. 6a): r identical in both runs?", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)


def comparison_figures(with_dir, without_dir, out_dir, band=(-0.1, 0.1),
                       ramp_s: float = 10.0, kinematic: dict | None = None,
                       gain: float = 1.0) -> dict[str, Path]:
    """All comparison figures from two run folders (each with trace.csv and run.json);
    ``kinematic`` ({"with": dir, "without": dir}) adds the kinematic runs' Fig. 6
    (``fig6_kinematic.png``) and the claim-1 figure (``fig6a_claim1.png``)."""
    with_dir, without_dir, out_dir = Path(with_dir), Path(without_dir), Path(out_dir)
    runs = {"with": load_trace(with_dir / "trace.csv"),
            "without": load_trace(without_dir / "trace.csv")}
    figs = {
        "fig6": fig6_r_h(runs, out_dir / "fig6_r_h.png", band=band),
        "iz": fig_iz(runs, out_dir / "iz.png"),
        "fig8": fig8_fingers(runs, out_dir / "fig8_fingers.png", ramp_s=ramp_s),
    }
    if kinematic is not None:
        kin = {k: load_trace(Path(d) / "trace.csv") for k, d in kinematic.items()}
        figs["fig6_kinematic"] = fig6_r_h(kin, out_dir / "fig6_kinematic.png", band=band,
                                          simulation="kinematic simulation, no physics")
        figs["fig6a_claim1"] = fig6a_claim1(runs, kin, out_dir / "fig6a_claim1.png",
                                            gain=gain)
    try:
        figs["fig7"] = fig7_final_poses({"with": with_dir / "run.json",
                                         "without": without_dir / "run.json"},
                                        out_dir / "fig7_final_poses.png")
    except Exception as e:  # noqa: BLE001
        print(f"demo: no Fig. 7 render ({type(e).__name__}: {e})")
    return figs


# ---- the envelope grasp (docs/envelope.md) --------------------------------------------


def _quintic(u):
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10 - 15 * u + 6 * u**2)


def envelope_approach(tr: Trace, path, *, distance: str, gain: float,
                      directions: list[tuple[str, float, float]], phase: str) -> Path:
    """(a) the spherical chain's distance ``distance`` (mm, log scale) over the whole run
    with its first-order reference ``rho(0) exp(-gain t)``; (b) the errors of the
    direction outputs ``directions`` = [(output, target rad, gain 1/s)] in deg during
    ``phase``, each with its reference."""
    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6.0))
    rho = tr[distance]
    a.semilogy(tr.t, 1000 * np.maximum(rho, 1e-7), color="tab:blue", linewidth=1.6,
               label=f"{distance} (MuJoCo)")
    tt = np.linspace(0, tr.t[-1], 400)
    a.semilogy(tt, 1000 * rho[0] * np.exp(-gain * tt), color="k", linestyle=":",
               linewidth=1.2, label=rf"$\rho(0)\,e^{{-{gain:g} t}}$")
    shade_phases(a, tr)
    a.set_ylim(1e-2, 1000 * rho[0] * 2)
    a.set_ylabel("distance [mm]")
    a.set_xlabel("time [s]")
    a.set_title("(a) distance of the envelope point from the object centre", fontsize=10,
                pad=14)
    idx = np.nonzero(tr.phase == phase)[0]
    m = slice(idx[0], idx[-1] + 1) if idx.size else slice(0, len(tr.t))
    t = tr.t[m]
    for (out, target, k), color in zip(directions, ("tab:orange", "tab:green", "tab:red"),
                                       strict=False):
        e = np.degrees(np.arctan2(np.sin(tr[out][m] - target), np.cos(tr[out][m] - target)))
        b.plot(t, e, color=color, linewidth=1.6, label=f"{out} - {np.degrees(target):g} deg")
        b.plot(t, e[0] * np.exp(-k * (t - t[0])), color=color, linestyle=":", linewidth=1.2,
               label=f"first order at {k:g} 1/s")
    b.axhline(0, color="0.5", linewidth=0.8)
    b.set_ylabel("direction error [deg]")
    b.set_xlabel("time [s]")
    b.set_title(f"(b) approach direction during `{phase}`", fontsize=10)
    for ax in (a, b):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle("Envelope grasp: the approach (spherical chain)", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)


def envelope_fingers(tr: Trace, path, *, joints: list[str], start, end, ramp_s: float,
                     phase: str) -> Path:
    """The hand joints ``joints`` against their synergy targets (dotted): the linear ramp
    from ``start`` to ``end`` (rad, one per joint) over ``ramp_s`` from the start of
    ``phase``, then ``end``; (a) base joints, (b) the others."""
    t0 = tr.phase_start(phase)
    t0 = 0.0 if t0 is None else t0
    m = tr.t >= t0 - 1.0
    tt = tr.t[m] - t0
    u = np.clip(tt / ramp_s, 0.0, 1.0)
    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, j in enumerate(joints):
        ax = a if j.endswith("_base") else b
        c = colors[k % len(colors)]
        ref = np.where(tt < 0, start[k], start[k] + (end[k] - start[k]) * u)
        ax.plot(tt, np.degrees(tr[f"q.{j}"][m]), color=c, linewidth=1.6, label=j)
        ax.plot(tt, np.degrees(ref), color=c, linestyle=":", linewidth=1.2)
    for ax in (a, b):
        ax.axvline(0, color="0.5", linewidth=0.8)
        ax.axvline(ramp_s, color="0.5", linewidth=0.8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=3, loc="best")
        ax.set_ylabel("angle [deg]")
    a.set_title(f"(a) base joints: measured (solid), synergy target (dotted); the ramp "
                f"takes {ramp_s:g} s", fontsize=10)
    b.set_title("(b) distal joints and finger rotations", fontsize=10)
    b.set_xlabel(f"time since the start of phase `{phase}` [s]")
    fig.suptitle("Envelope grasp: the synergy closes the hand", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)


def envelope_lift(tr: Trace, path, *, body: str, height: str, lift_by: float, lift_s: float,
                  phase: str, holds: list[str], distance: str, since: str) -> Path:
    """(a) the height of the object ``body`` and of the hand (``height``, the cartesian
    chain's z) with the reference ``z0 + lift_by * quintic(tau / lift_s)`` from the start
    of ``phase``; (b) from the start of ``since``: the distance object centre - envelope
    point (``distance``) and the deviations of ``holds`` from their values at the start
    of ``phase`` (mm)."""
    t_lift = tr.phase_start(phase)
    t_since = tr.phase_start(since)
    t_since = 0.0 if t_since is None else t_since
    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
    a.plot(tr.t, tr[f"{body}.z"], color="tab:orange", linewidth=1.8,
           label=f"{body} centre z (MuJoCo body)")
    a.plot(tr.t, tr[height], color="tab:blue", linewidth=1.2, linestyle="--",
           label=f"{height} (envelope point)")
    if t_lift is not None:
        i0 = int(np.nonzero(tr.phase == phase)[0][0])
        tt = tr.t[i0:]
        a.plot(tt, tr[height][i0 - 1] + lift_by * _quintic((tt - t_lift) / lift_s),
               color="k", linestyle=":", linewidth=1.2, label=f"target: smooth by "
               f"{100 * lift_by:g} cm over {lift_s:g} s")
    shade_phases(a, tr, t_min=t_since - 0.5)
    a.set_ylabel("height [m]")
    a.set_title("(a) object and hand in the world (cartesian chain)", fontsize=10, pad=14)
    m = tr.t >= t_since
    b.plot(tr.t[m], 1000 * tr[distance][m], color="tab:purple", linewidth=1.6,
           label=f"{distance}: object centre to envelope point")
    if t_lift is not None:
        i0 = int(np.nonzero(tr.phase == phase)[0][0])
        for h, c in zip(holds, ("tab:green", "tab:red", "tab:brown"), strict=False):
            b.plot(tr.t[i0:], 1000 * (tr[h][i0:] - tr[h][i0 - 1]), color=c, linewidth=1.2,
                   label=f"{h} - its value at the start of `{phase}` (hold)")
    shade_phases(b, tr, label=False)
    b.set_xlim(left=t_since - 0.5)
    a.set_xlim(left=t_since - 0.5)
    b.set_ylabel("[mm]")
    b.set_xlabel("time [s]")
    b.set_title("(b) the object in the hand; the held coordinates", fontsize=10)
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.suptitle("Envelope grasp: the lift", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)
