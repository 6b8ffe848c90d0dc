"""Geometric uncertainty in MuJoCo, physics on (docs/uncertainty.md).

    python -m scenarios.uncertainty --out out/uncertainty          # both scenarios, ~2 min
    python -m scenarios.uncertainty --out out/uncertainty conveyor # one of them
    python -m scenarios.uncertainty --out out/uncertainty --doc    # and copy summary.md and
                                                                   # the figures to docs/

The conveyor (``examples/specs/conveyor_grasp.itasc``, ``conveyor_estimated.itasc``): a
glass carried at 2 cm/s, pinch grasp and lift, three runs:

- (i) ``known``: its pose known (read from MuJoCo), the twist input held at 0: no
  feed-forward, so r lags by v / K;
- (ii) ``feedforward``: the same controller given the true twist;
- (iii) ``estimated``: its position and velocity estimated from a simulated camera
  (30 Hz, 2 mm, 50 ms latency), the estimated motion fed forward;
- (iv) ``hostile``: (iii) with a bad camera: 30 % of the readings lost, 5 % replaced by
  outliers 3 cm off, the latency jittering by up to 100 ms (readings out of order).

The range finder (``examples/specs/range_locate.itasc``): a glass 3.9 cm from where the
spec expects it, located by a laser on the hand during a scan, then grasped; and the
same controller without the readings (its prior alone).

Every number is measured in MuJoCo's terms: the true distance of the pinch point from the
glass's axis (the ``place`` chain's pinch point against the glass body's position), the
estimate against the glass body, the glass's height for the lift. Writes ``summary.md``,
the figures (``uncertainty_figures.py``) and each run's folder (trace, run.json, figures).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from itasc_dsl.sim.sensors import SensorOptions
from itasc_dsl.sim.trace import Trace, load_state, load_trace
from scenarios.common import ROOT, default_spec

EXAMPLES = "examples/specs"
CONVEYOR = {  # run -> (spec, run_spec options)
    "known": ("conveyor_grasp.itasc", {"feed_twist": False}),
    "feedforward": ("conveyor_grasp.itasc", {"feed_twist": True}),
    "estimated": ("conveyor_estimated.itasc", {}),
    "hostile": ("conveyor_estimated.itasc", {"sensor_options": SensorOptions(
        seed=1, jitter_s=0.1, dropout=0.3, outliers=0.05, outlier_size=0.03)}),
}
RANGE = {
    "located": ("range_locate.itasc", {}),
    "prior": ("range_locate.itasc", {"measurements": False}),
}
LABELS = {"known": "(i) pose known, no feed-forward", "feedforward": "(ii) true twist fed forward",
          "estimated": "(iii) estimated from the camera",
          "hostile": "(iv) as (iii), 30 % lost, 5 % outliers, jitter", "located": "range finder",
          "prior": "prior alone"}
GAIN = 1.0  # k_wrist of the specs (1/s)
LIFT_MIN = 0.08  # the lift succeeds: the glass ends >= 8 cm higher than it started ...
HELD_MAX = 0.005  # ... and moves < 5 mm relative to the pinch point over the last 2 s
STEADY = (1.0, 4.0)  # the steady window: these seconds after `close` starts (before the
# fingers reach the glass at the end of the 5 s closing ramp)


def true_r(tr: Trace) -> np.ndarray:
    """(n,) m: horizontal distance of the pinch point from the glass's true axis (the
    glass stands upright until it is lifted)."""
    return np.hypot(tr["place.x"] - tr["glass.x"], tr["place.y"] - tr["glass.y"])


def _window(tr: Trace, phase: str, start: float, end: float) -> np.ndarray:
    t0 = tr.phase_start(phase)
    if t0 is None:
        return np.zeros(0, dtype=int)
    return np.nonzero((tr.t >= t0 + start) & (tr.t <= t0 + end))[0]


def lift(tr: Trace) -> dict:
    """How high the glass went and whether it stayed in the hand."""
    rise = float(tr["glass.z"][-1] - tr["glass.z"][0])
    last = tr.t >= tr.t[-1] - 2.0
    rel = np.stack([tr["glass.x"] - tr["place.x"], tr["glass.y"] - tr["place.y"],
                    tr["glass.z"] - tr["place.z"]], axis=1)[last]
    drift = float(np.max(np.linalg.norm(rel - rel[0], axis=1)))
    return {"rise_m": rise, "drift_m": drift,
            "success": bool(rise >= LIFT_MIN and drift < HELD_MAX)}


def conveyor_metrics(tr: Trace) -> dict:
    """Steady tracking error of r (true and as the controller sees it), the conveyor's
    speed, the lag a pure feedback law would have (v / K), the estimate's error."""
    idx = _window(tr, "close", *STEADY)
    r = true_r(tr)
    t = tr.t[idx]
    v = float(abs(np.polyfit(t, tr["glass.y"][idx], 1)[0])) if idx.size > 2 else float("nan")
    out = {"window_s": [float(t[0]), float(t[-1])] if idx.size else None,
           "r_mean_m": float(np.mean(r[idx])), "r_max_m": float(np.max(r[idx])),
           "r_controller_mean_m": float(np.mean(tr["grasp.r"][idx])),
           "speed_m_s": v, "lag_v_over_k_m": v / GAIN, "lift": lift(tr)}
    if "est.glass.x" in tr.data:
        ex = tr["est.glass.x"][idx] - tr["glass.x"][idx]
        ey = tr["est.glass.y"][idx] - tr["glass.y"][idx]
        out["estimate_error_mean_m"] = float(np.mean(np.hypot(ex, ey)))
        out["estimate_error_max_m"] = float(np.max(np.hypot(ex, ey)))
        out["estimate_sd_m"] = float(np.mean(np.hypot(tr["sd.glass.x"][idx],
                                                      tr["sd.glass.y"][idx])))
        vy = tr["est.glass.vy"][idx]
        out["velocity_estimate_m_s"] = float(np.mean(vy))
    return out


def range_metrics(tr: Trace) -> dict:
    """The estimate before and after the scan, and at the grasp; the miss of the pinch
    point when the hand closes; the lift."""
    def at(t: float | None) -> dict:
        i = int(np.searchsorted(tr.t, t)) if t is not None else len(tr.t) - 1
        i = min(i, len(tr.t) - 1)
        e = np.hypot(tr["est.glass.x"][i] - tr["glass.x"][i],
                     tr["est.glass.y"][i] - tr["glass.y"][i])
        return {"t_s": float(tr.t[i]), "error_m": float(e),
                "sd_x_m": float(tr["sd.glass.x"][i]), "sd_y_m": float(tr["sd.glass.y"][i])}

    close = tr.phase_start("close")
    i_close = int(np.searchsorted(tr.t, close)) if close is not None else len(tr.t) - 1
    return {"prior": at(0.0), "after_scan": at(tr.phase_start("approach")),
            "at_close": at(close),
            "r_true_at_close_m": float(true_r(tr)[min(i_close, len(tr.t) - 1)]),
            "lift": lift(tr)}


def run(spec: str, out: Path, options: dict, duration: float | None = None) -> Path:
    from itasc_dsl.sim.loop import run_spec

    res = run_spec(default_spec(spec, EXAMPLES), out, progress=False, duration=duration,
                   **options)
    return res.out_dir


def _mm(x: float) -> str:
    return f"{1000 * x:.2f} mm"


def summary_markdown(conv: dict, rng: dict, counts: dict, cmd: str,
                     outliers: dict | None = None, disorder: dict | None = None) -> str:
    lines = ["# Geometric uncertainty: measured in MuJoCo, physics on", "",
             f"Made by `{cmd}` ({time.strftime('%Y-%m-%d')}); docs/uncertainty.md "
             "discusses it.", ""]
    if conv:
        lines += ["## The conveyor (2 cm/s), pinch grasp and lift", "",
                  f"Steady window: {STEADY[0]:g}-{STEADY[1]:g} s after `close` starts (the "
                  "hand follows the glass, the fingers have not reached it). r is the true "
                  "distance of the pinch point from the glass's axis (MuJoCo's glass body); "
                  "the lag of a pure feedback law is v / K.", "",
                  "| run | r, mean | r, max | v / K | r the controller sees | lift | "
                  "grasp and lift |", "|---|---|---|---|---|---|---|"]
        for key, m in conv.items():
            lines.append(f"| {LABELS[key]} | {_mm(m['r_mean_m'])} | {_mm(m['r_max_m'])} | "
                         f"{_mm(m['lag_v_over_k_m'])} | {_mm(m['r_controller_mean_m'])} | "
                         f"{100 * m['lift']['rise_m']:.1f} cm | "
                         f"{'succeeds' if m['lift']['success'] else 'fails'} |")
        est = conv.get("estimated")
        if est is not None:
            vel = 100 * est["velocity_estimate_m_s"]
            lines += ["", f"Run (iii)'s estimate in the window: position error "
                      f"{_mm(est['estimate_error_mean_m'])} mean, "
                      f"{_mm(est['estimate_error_max_m'])} max, standard deviation "
                      f"{_mm(est['estimate_sd_m'])}; velocity {vel:.2f} cm/s (the "
                      f"conveyor: {100 * est['speed_m_s']:.2f} cm/s along -y)."]
    if rng:
        lines += ["", "## The range finder: a glass 3.9 cm from its prior", "",
                  "| run | estimate error before / after the scan / at the grasp | sd (x, y) "
                  "after the scan | pinch point from the axis at the grasp | lift | "
                  "grasp and lift |", "|---|---|---|---|---|---|"]
        for key, m in rng.items():
            a = m["after_scan"]
            lines.append(
                f"| {LABELS[key]} | {_mm(m['prior']['error_m'])} / {_mm(a['error_m'])} / "
                f"{_mm(m['at_close']['error_m'])} | {_mm(a['sd_x_m'])}, {_mm(a['sd_y_m'])} | "
                f"{_mm(m['r_true_at_close_m'])} | {100 * m['lift']['rise_m']:.1f} cm | "
                f"{'succeeds' if m['lift']['success'] else 'fails'} |")
    if counts:
        lines += ["", "## What the estimators did with the readings", "",
                  "| run | sensor | status counts |", "|---|---|---|"]
        for key, per in counts.items():
            for sensor, c in per.items():
                lines.append(f"| {LABELS[key]} | {sensor} | "
                             + ", ".join(f"{k} {v}" for k, v in c.items()) + " |")
    for key, per in (outliers or {}).items():
        for sensor, c in per.items():
            lines += ["", f"{LABELS[key]}: of the {sum(c.values())} outliers injected into "
                      f"`{sensor}`'s readings, " + ", ".join(f"{v} {k}" for k, v in c.items())
                      + "."]
    for key, per in (disorder or {}).items():
        for sensor, n in per.items():
            lines += ["", f"{LABELS[key]}: {n} of `{sensor}`'s readings arrived after one "
                      "taken later (out of order)."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("which", nargs="*", metavar="conveyor|range",
                    help="the scenarios to run (default: both)")
    ap.add_argument("--out", default="out/uncertainty")
    ap.add_argument("--duration", type=float, help="simulated seconds of each run")
    ap.add_argument("--doc", action="store_true",
                    help="copy summary.md and the figures to docs/ (uncertainty_summary.md, "
                         "figures/uncertainty/)")
    args = ap.parse_args(argv)
    which = args.which or ["conveyor", "range"]
    for w in which:
        if w not in ("conveyor", "range"):
            ap.error(f"unknown scenario {w!r}: conveyor or range")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from scenarios import uncertainty_figures as figs

    conv, rng, counts, outliers, disorder, figures = {}, {}, {}, {}, {}, []
    for group, runs, metrics in (("conveyor", CONVEYOR, conveyor_metrics),
                                 ("range", RANGE, range_metrics)):
        if group not in which:
            continue
        traces = {}
        for key, (spec, options) in runs.items():
            t0 = time.perf_counter()
            d = run(spec, out / f"{group}_{key}", options, args.duration)
            traces[key] = load_trace(d / "trace.csv")
            (conv if group == "conveyor" else rng)[key] = metrics(traces[key])
            state = load_state(d / "run.json")
            if state.get("measurements"):
                counts[key] = state["measurements"]
            if state.get("injected_outliers"):
                outliers[key] = state["injected_outliers"]
            late = {s: n for s, n in (state.get("out_of_order") or {}).items() if n}
            if late:
                disorder[key] = late
            print(f"{group} {key}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        if group == "conveyor":
            figures += figs.conveyor_figures(traces, out, GAIN, true_r)
        else:
            figures += figs.range_figures(traces, out, true_r)
    cmd = "python -m scenarios.uncertainty " + " ".join(argv if argv is not None else
                                                         sys.argv[1:])
    text = summary_markdown(conv, rng, counts, cmd.strip(), outliers, disorder)
    (out / "summary.md").write_text(text)
    print(text)
    if args.doc:
        dest = ROOT / "docs" / "figures" / "uncertainty"
        dest.mkdir(parents=True, exist_ok=True)
        for f in figures:
            shutil.copy(f, dest / Path(f).name)
        shutil.copy(out / "summary.md", ROOT / "docs" / "uncertainty_summary.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
