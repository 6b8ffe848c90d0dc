"""The reference scenario, end to end: ``python -m itasc_dsl.demo --out out`` (``make demo``).

Two MuJoCo runs (physics on) of ``specs/pinch_grasp.itasc`` (paper Sec. V-D):

- run A, with the manipulability index (the spec as written) -> ``out/with_manipulability/``
- run B, without (``--set manipulability=off``)               -> ``out/without_manipulability/``

each with ``trace.csv``, ``run.json`` and its figures; then the comparison figures
(``out/fig6_r_h.png``, ``out/fig7_final_poses.png``, ``out/fig8_fingers.png``,
``out/iz.png``) and ``out/summary.md``: the paper's four claims, each with the measured
number behind it and PASS / FAIL / DIFFERS. Nothing is tuned towards the claims: the
numbers are what the simulation gives.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .sim import Trace, load_state, load_trace

RUNS = {"with": ("with_manipulability", None),
        "without": ("without_manipulability", {"manipulability": "off"})}

# tolerances of the claims (scenario.md, the brief): not tuned to the results
RATE_TOL = 0.05  # claim 1: fitted decay rate within 5 % of the gain
R_SAME_TOL = 1e-3  # claim 1: r of both runs agree to 1 mm during the approach
LIMIT_TOL = 0.005  # claim 2: "at a band limit" = within 5 mm of it
BASE_TOL = 0.02  # claim 4: base joints within 0.02 rad of the ramp
OTHER_TOL = 0.01  # claim 4: the other five within 0.01 rad of 0


def default_spec() -> Path:
    here = Path("specs/pinch_grasp.itasc")
    if here.is_file():
        return here
    return Path(__file__).resolve().parent.parent / "specs" / "pinch_grasp.itasc"


@dataclass
class SpecFacts:
    """Numbers the claims are measured against, read from the checked spec."""

    gain_r: float  # gain of the constraint on grasp.r (1/s)
    band: tuple[float, float]  # the band on grasp.h (m)
    ramp_s: float  # duration of the synergy ramp (s)
    approach: str
    close: str


def spec_facts(spec) -> SpecFacts:
    from .ir import constant_value
    from .pipeline import check_file

    program, _ = check_file(spec)
    gain_r, band, ramp_s = 1.0, (-0.1, 0.1), 10.0
    for c in program.constraints:
        if c.kind == "equality" and c.outputs == ("grasp.r",):
            gain_r = constant_value(c.gain) or gain_r
        if c.kind == "band" and c.outputs == ("grasp.h",):
            band = (constant_value(c.lower[0]), constant_value(c.upper[0]))
        tgt = c.target
        if c.synergy and tgt is not None and tgt.profile == "ramp" and tgt.duration > 0:
            ramp_s = float(tgt.duration)
    phases = [p.name for p in program.phases]
    return SpecFacts(gain_r, band, ramp_s, phases[0], phases[1] if len(phases) > 1 else "")


# ---- measurements ----------------------------------------------------------------------


def fit_decay(tr: Trace, t0: float = 0.0, t1: float = 3.0) -> tuple[float, float]:
    """Least-squares fit of log r = a - rate t on [t0, t1]; returns (rate, max |residual|)."""
    m = (tr.t >= t0) & (tr.t <= t1) & (tr["grasp.r"] > 0)
    t, lr = tr.t[m], np.log(tr["grasp.r"][m])
    A = np.vstack([np.ones_like(t), -t]).T
    (a, rate), *_ = np.linalg.lstsq(A, lr, rcond=None)
    return float(rate), float(np.max(np.abs(A @ [a, rate] - lr)))


def approach_end(tr: Trace, facts: SpecFacts) -> int:
    """Index of the last row of the approach phase (the last row if it never ends)."""
    idx = np.nonzero(tr.phase == facts.approach)[0]
    return int(idx[-1]) if idx.size else len(tr.t) - 1


def r_difference(a: Trace, b: Trace, t_max: float, t_min: float = 0.0) -> float:
    n = min(len(a.t), len(b.t))
    m = (a.t[:n] <= t_max) & (a.t[:n] >= t_min)
    return float(np.max(np.abs(a["grasp.r"][:n][m] - b["grasp.r"][:n][m])))


# The servos start from rest while the first qdot is a step: the two runs' first
# ~0.5 s differ by how the servos lag behind different null-space motions.
STARTUP_S = 0.5


def where_in_band(h: float, band) -> str:
    lo, hi = band
    if abs(h - hi) <= LIMIT_TOL:
        return "at the upper limit"
    if abs(h - lo) <= LIMIT_TOL:
        return "at the lower limit"
    if lo < h < hi:
        return "inside the band"
    return "outside the band"


def closing_errors(tr: Trace, facts: SpecFacts) -> dict | None:
    """Max deviations of the hand joints during the closing phase (None: never closed)."""
    idx = np.nonzero(tr.phase == facts.close)[0]
    if not idx.size:
        return None
    t0 = tr.t[idx[0]]
    tt = tr.t[idx] - t0
    ramp = -np.pi / 2 + np.pi / 2 * np.clip(tt / facts.ramp_s, 0.0, 1.0)
    base = max(float(np.max(np.abs(tr[f"q.{j}"][idx] - ramp)))
               for j in ("f1_base", "f2_base", "f3_base"))
    other = max(float(np.max(np.abs(tr[f"q.{j}"][idx])))
                for j in ("f1_distal", "f2_distal", "f3_distal", "f1_rot", "f2_rot"))
    return {"base": base, "other": other, "start": float(t0),
            "duration": float(tt[-1]), "base_final": [float(tr[f"q.{j}"][idx[-1]])
                                                      for j in ("f1_base", "f2_base",
                                                                "f3_base")]}


def closing_difference(a: Trace, b: Trace, facts: SpecFacts) -> float | None:
    """Max difference of the base joints between the runs, aligned at the closing start."""
    ia = np.nonzero(a.phase == facts.close)[0]
    ib = np.nonzero(b.phase == facts.close)[0]
    if not ia.size or not ib.size:
        return None
    n = min(ia.size, ib.size)
    return max(float(np.max(np.abs(a[f"q.{j}"][ia[:n]] - b[f"q.{j}"][ib[:n]])))
               for j in ("f1_base", "f2_base", "f3_base"))


def wrist_pose(state: dict, q: dict) -> dict:
    """Wrist (flange) height and the approach direction of the hand, from MuJoCo FK."""
    from .sim import mujoco

    model = mujoco.MjModel.from_xml_path(state["scene"])
    data = mujoco.MjData(model)
    for j, v in q.items():
        data.qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)]] = v
    mujoco.mj_kinematics(model, data)
    out = {}
    fid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "flange")
    pid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "pinch")
    if fid >= 0:
        out["wrist_z"] = float(data.site_xpos[fid][2])
    if pid >= 0:
        z = data.site_xmat[pid].reshape(3, 3)[:, 2]
        out["approach_yaw_deg"] = float(np.degrees(np.arctan2(z[1], z[0])))
        out["approach_elev_deg"] = float(np.degrees(np.arcsin(np.clip(z[2], -1, 1))))
        out["pinch_z"] = float(data.site_xpos[pid][2])
    return out


def row_q(tr: Trace, i: int) -> dict:
    return {c[2:]: float(tr[c][i]) for c in tr.columns if c.startswith("q.")}


# ---- the claims ------------------------------------------------------------------------


def evaluate(dirs: dict[str, Path], facts: SpecFacts) -> dict:
    """Measure the four claims; returns {"claims": [...], "runs": {...}}."""
    tr = {k: load_trace(d / "trace.csv") for k, d in dirs.items()}
    st = {k: load_state(d / "run.json") for k, d in dirs.items()}
    A, B = tr["with"], tr["without"]
    runs = {}
    for k in ("with", "without"):
        t, s = tr[k], st[k]
        ia = approach_end(t, facts)
        rate, resid = fit_decay(t)
        iz = float(t["i_z"][ia])
        runs[k] = {
            "rate": rate, "resid": resid,
            "h_end": float(t["grasp.h"][ia]), "r_end": float(t["grasp.r"][ia]),
            "t_approach_end": float(t.t[ia]),
            "iz_end": iz, "mz_end": 1.0 / np.sqrt(iz) if iz > 0 else float("inf"),
            "pose": wrist_pose(s, row_q(t, ia)),
            "closing": closing_errors(t, facts),
            "limit_violations": s["joint_limit_violations"],
            "limit_excess": s["joint_limit_max_excess_rad"],
            "status_counts": s["status_counts"], "phase_start": s["phase_start_s"],
            "final_phase": s["final_phase"], "speed": s["speed"], "wall_s": s["wall_s"],
            "duration_s": s["duration_s"], "steps": s["steps"],
            "glass_start": [float(t[f"glass.{c}"][0]) for c in "xyz"] if "glass.x" in t.data
            else None,
            "glass_end": [float(t[f"glass.{c}"][-1]) for c in "xyz"] if "glass.x" in t.data
            else None,
            "hand_end": {j: float(t[f"q.{j}"][-1]) for j in ("f1_base", "f2_base", "f3_base")},
        }
    ra, rb = runs["with"], runs["without"]
    claims = []

    # 1. r identical and first order
    t_cmp = min(ra["t_approach_end"], rb["t_approach_end"])
    dr = r_difference(A, B, t_cmp)
    ok_rate = all(abs(runs[k]["rate"] - facts.gain_r) <= RATE_TOL * facts.gain_r
                  for k in runs)
    ok_same = dr <= R_SAME_TOL
    claims.append({
        "n": 1, "claim": "r(t) identical in both runs, first-order decay at the gain",
        "status": "PASS" if ok_rate and ok_same else "FAIL",
        "measured": (f"fitted rate of log r on [0, 3] s: A {ra['rate']:.3f} 1/s, "
                     f"B {rb['rate']:.3f} 1/s (gain {facts.gain_r:g} 1/s, tolerance 5 %; "
                     f"max |log-residual| A {ra['resid']:.3f}, B {rb['resid']:.3f}); "
                     f"max |r_A - r_B| over the approach (t <= {t_cmp:.2f} s) "
                     f"{1000 * dr:.2f} mm (tolerance {1000 * R_SAME_TOL:g} mm), after the "
                     f"{STARTUP_S:g} s servo start-up "
                     f"{1000 * r_difference(A, B, t_cmp, STARTUP_S):.2f} mm; "
                     f"r at the end of the approach: A {1000 * ra['r_end']:.3f} mm, "
                     f"B {1000 * rb['r_end']:.3f} mm")})

    # 2. h: both come down to the band; B stops there, A goes on to the lower limit
    wa, wb = where_in_band(ra["h_end"], facts.band), where_in_band(rb["h_end"], facts.band)
    if wa == "at the lower limit" and wb == "at the upper limit":
        s2 = "PASS"
    elif abs(ra["h_end"] - rb["h_end"]) > 2 * LIMIT_TOL:
        s2 = "DIFFERS"
    else:
        s2 = "FAIL"
    claims.append({
        "n": 2, "claim": "h comes down to the band in both runs; B stops at the limit it "
                         "meets, A goes on to the lower limit h = -0.1 (driving i_z to 0)",
        "status": s2,
        "measured": (f"h at the end of the approach: A {ra['h_end']:+.4f} m ({wa}), "
                     f"B {rb['h_end']:+.4f} m ({wb}); band [{facts.band[0]:g}, "
                     f"{facts.band[1]:g}] m, 'at a limit' = within {1000 * LIMIT_TOL:g} mm")})

    # 3. final wrist pose differs; A has the larger m_z
    pa, pb = ra["pose"], rb["pose"]
    dz = abs(pa.get("wrist_z", 0) - pb.get("wrist_z", 0))
    dyaw = abs((pa.get("approach_yaw_deg", 0) - pb.get("approach_yaw_deg", 0) + 180) % 360
               - 180)
    differ = dz > 0.01 or dyaw > 2.0
    s3 = "PASS" if differ and ra["mz_end"] > rb["mz_end"] else "FAIL"
    claims.append({
        "n": 3, "claim": "final wrist height and approach angle differ; run A has the "
                         "larger m_z = 1/sqrt(i_z)",
        "status": s3,
        "measured": (f"at the end of the approach: wrist (flange) height A "
                     f"{pa.get('wrist_z', float('nan')):.3f} m, B "
                     f"{pb.get('wrist_z', float('nan')):.3f} m (diff {100 * dz:.1f} cm); "
                     f"approach direction yaw A {pa.get('approach_yaw_deg', float('nan')):.1f} "
                     f"deg, B {pb.get('approach_yaw_deg', float('nan')):.1f} deg "
                     f"(diff {dyaw:.1f} deg); m_z A {ra['mz_end']:.4f}, B {rb['mz_end']:.4f} "
                     f"(i_z A {ra['iz_end']:.3f}, B {rb['iz_end']:.3f})")})

    # 4. closing: base joints follow the ramp, the others stay 0, identical in both runs
    ca, cb = ra["closing"], rb["closing"]
    dd = closing_difference(A, B, facts)
    if ca is None or cb is None:
        s4 = "FAIL"
        m4 = ("the closing phase was not reached in run "
              + " and ".join(k for k, c in (("A", ca), ("B", cb)) if c is None))
    else:
        ok = all(c["base"] <= BASE_TOL and c["other"] <= OTHER_TOL for c in (ca, cb))
        s4 = "PASS" if ok else "FAIL"
        m4 = (f"max |base - ramp| during `{facts.close}`: A {ca['base']:.4f} rad, "
              f"B {cb['base']:.4f} rad (tolerance {BASE_TOL:g}); max |other five|: "
              f"A {ca['other']:.4f} rad, B {cb['other']:.4f} rad (tolerance {OTHER_TOL:g}); "
              f"max |base_A - base_B| (aligned at the closing start) {dd:.4f} rad")
    claims.append({"n": 4, "claim": "during closing the three base joints follow the ramp "
                                    "-pi/2 -> 0 in 10 s identically in both runs; the other "
                                    "five stay 0", "status": s4, "measured": m4})
    return {"claims": claims, "runs": runs}


def summary_markdown(result: dict, facts: SpecFacts, spec, cmd: str) -> str:
    runs = result["runs"]
    lines = [
        "# Pinch grasp, two runs: summary",
        "",
        f"Spec `{spec}`, MuJoCo physics on. Run A: with the manipulability index "
        "(`with_manipulability/`); run B: `--set manipulability=off` "
        "(`without_manipulability/`). Written by `" + cmd + "`.",
        "",
        "## The paper's claims (Sec. V-D)",
        "",
        "| # | claim | result | measured |",
        "|---|---|---|---|",
    ]
    for c in result["claims"]:
        lines.append(f"| {c['n']} | {c['claim']} | **{c['status']}** | {c['measured']} |")
    lines += ["", "## Runs", "",
              "| | run A (with) | run B (without) |", "|---|---|---|"]

    def row(name, f):
        lines.append(f"| {name} | {f(runs['with'])} | {f(runs['without'])} |")

    row("simulated / wall time", lambda r: f"{r['duration_s']:.2f} s / {r['wall_s']:.1f} s "
        f"({r['speed']:.1f}x real time, {r['steps']} control steps)")
    row("phase starts [s]", lambda r: ", ".join(f"{k} {v:.3f}" for k, v in
                                               r["phase_start"].items()))
    row("final phase", lambda r: r["final_phase"])
    row("controller status counts", lambda r: ", ".join(f"{k} {v}" for k, v in
                                                        r["status_counts"].items()))
    row("joint-limit violations (rows x joints)", lambda r: f"{r['limit_violations']} "
        f"(max excess {r['limit_excess']:.2e} rad)")
    row("glass start -> end [m]", lambda r: "n/a" if r["glass_start"] is None else
        f"({', '.join(f'{v:.4f}' for v in r['glass_start'])}) -> "
        f"({', '.join(f'{v:.4f}' for v in r['glass_end'])})")
    row("base finger joints at the end of the run [rad]",
        lambda r: ", ".join(f"{v:+.3f}" for v in r["hand_end"].values()))
    notes = []
    for k, r in runs.items():
        end = list(r["hand_end"].values())
        if r["closing"] is not None and r["final_phase"] != facts.close and \
                max(abs(v) for v in end) > BASE_TOL:
            notes.append(
                f"Run {'A' if k == 'with' else 'B'}: after `{facts.close}` the base finger "
                f"joints end the run at {', '.join(f'{v:+.3f}' for v in end)} rad, not 0: "
                f"the phase `{r['final_phase']}` re-activates the ramp constraint, whose "
                "time restarts at the phase start, so the hand reopens (a spec issue, "
                "see docs/scenario.md).")
    if notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in notes]
    lines += ["", "Joint-limit violations must be 0. Statuses: `ok` every level satisfied; "
              "`relaxed` a level was relaxed (least squares); `solver_failed` the QP solver "
              "failed and the controller returned its fallback (see the manifest).", ""]
    return "\n".join(lines)


# ---- main ------------------------------------------------------------------------------


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m itasc_dsl.demo",
                                 description="Run the paper's pinch-grasp scenario twice "
                                             "(with / without the manipulability index) in "
                                             "MuJoCo and write traces, figures and a summary.")
    ap.add_argument("--out", default="out", help="output folder (default: out)")
    ap.add_argument("--spec", default=None, help="spec (default: specs/pinch_grasp.itasc)")
    ap.add_argument("--duration", type=float, default=None,
                    help="simulated seconds per run (default: until the last phase ran 3 s)")
    ap.add_argument("--rate", type=float, default=1000.0, help="control rate, Hz")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--skip-runs", action="store_true",
                    help="do not simulate: redo figures and summary from existing traces")
    args = ap.parse_args(argv)
    from . import plots
    from .sim import run_spec

    spec = Path(args.spec) if args.spec else default_spec()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    facts = spec_facts(spec)
    dirs = {}
    for key, (sub, overrides) in RUNS.items():
        dirs[key] = out / sub
        if args.skip_runs:
            continue
        print(f"demo: run {'A' if key == 'with' else 'B'} ({sub})", file=sys.stderr)
        res = run_spec(spec, dirs[key], duration=args.duration, rate_hz=args.rate,
                       overrides=overrides, progress=not args.no_progress)
        print(f"demo:   {res}", file=sys.stderr)
    figs = plots.comparison_figures(dirs["with"], dirs["without"], out, band=facts.band,
                                    ramp_s=facts.ramp_s)
    result = evaluate(dirs, facts)
    cmd = "python -m itasc_dsl.demo --out " + str(out)
    text = summary_markdown(result, facts, spec, cmd)
    text += "\n## Figures\n\n" + "\n".join(
        f"- `{p.relative_to(out) if p.is_relative_to(out) else p}`" for p in figs.values())
    text += "\n"
    (out / "summary.md").write_text(text, encoding="utf-8")
    for c in result["claims"]:
        print(f"claim {c['n']}: {c['status']}: {c['measured']}")
    print(f"demo: wrote {out / 'summary.md'} and the figures in {out} "
          f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
