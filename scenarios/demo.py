"""The demo scenarios, end to end.

``python -m scenarios.demo --out out`` (``make demo``) is the reference scenario; with
``--scenario envelope`` the second one (docs/envelope.md): one run of
``specs/envelope_grasp.itasc`` with its figures and ``summary.md``, see
:func:`envelope_main`.

The reference scenario:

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

from itasc_dsl.sim.trace import Trace, load_state, load_trace

RUNS = {"with": ("with_manipulability", None),
        "without": ("without_manipulability", {"manipulability": "off"})}

# tolerances of the claims (scenario.md, the brief): not tuned to the results
RATE_TOL = 0.05  # claim 1: fitted decay rate within 5 % of the gain
R_SAME_TOL = 1e-3  # claim 1: r of both runs agree to 1 mm during the approach
LIMIT_TOL = 0.005  # claim 2: "at a band limit" = within 5 mm of it
BASE_TOL = 0.02  # claim 4: base joints within 0.02 rad of the ramp
OTHER_TOL = 0.01  # claim 4: the other five within 0.01 rad of 0


def default_spec(name: str = "pinch_grasp.itasc") -> Path:
    here = Path("specs") / name
    if here.is_file():
        return here
    return Path(__file__).resolve().parent.parent / "specs" / name


@dataclass
class SpecFacts:
    """Numbers the claims are measured against, read from the checked spec."""

    gain_r: float  # gain of the constraint on grasp.r (1/s)
    band: tuple[float, float]  # the band on grasp.h (m)
    ramp_s: float  # duration of the synergy ramp (s)
    approach: str
    close: str


def spec_facts(spec) -> SpecFacts:
    from itasc_dsl.front.ir import constant_value
    from itasc_dsl.pipeline import check_file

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
    from itasc_dsl.sim.loop import mujoco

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
    ap = argparse.ArgumentParser(prog="python -m scenarios.demo",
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
    ap.add_argument("--scenario", choices=("pinch", "envelope"), default="pinch",
                    help="pinch: the paper's two runs (default); envelope: the envelope "
                         "grasp of specs/envelope_grasp.itasc (docs/envelope.md)")
    args = ap.parse_args(argv)
    if args.scenario == "envelope":
        return envelope_main(args)
    from itasc_dsl.sim import figures as plots
    from itasc_dsl.sim.loop import run_spec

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
    cmd = "python -m scenarios.demo --out " + str(out)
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


# ---- the envelope grasp (docs/envelope.md) ---------------------------------------------


@dataclass
class EnvelopeFacts:
    """What the envelope-grasp measurements refer to, found in the checked spec by
    structure (not by name): the spherical chain's distance, the direction constraints of
    the first phase, the synergy ramp, the relative lift and its held coordinates."""

    distance: str  # the spherical chain's radius output (`wrap.rho`)
    gain: float  # gain of its equality `-> 0`
    directions: list[tuple[str, float, float]]  # (output, target rad, gain) in `approach`
    approach: str  # the first phase
    body: str  # the object whose pose is a runtime parameter (its MuJoCo body)
    joints: list[str]  # the synergy ramp's joints, in group order
    start: list[float]  # joint targets at the start and end of the ramp (rad)
    end: list[float]
    ramp_s: float
    close: str  # the phase that runs the ramp
    height: str  # the relative `smooth by` output (`box.z`)
    lift_by: float
    lift_s: float
    lift: str  # its phase
    holds: list[str]  # outputs held (`-> hold`) in the lift phase
    chain_outputs: list[str]  # every output of the cartesian chain of `height`


def envelope_facts(spec) -> EnvelopeFacts:
    from itasc_dsl.front.ir import constant_value
    from itasc_dsl.pipeline import check_file

    program, _ = check_file(spec)
    sph = next(ch for ch in program.chains if ch.chain_type == "spherical")
    distance = f"{sph.name}.{sph.coordinates[2]}"
    angles = {f"{sph.name}.{sph.coordinates[i]}" for i in (0, 1)}
    phases = {p.name: p for p in program.phases}
    first = program.phases[0]

    def active_in(c):
        return next((p.name for p in program.phases if c.name in p.active), "")

    gain, directions = 1.0, []
    ramp = lift = None
    for c in program.constraints:
        tgt = c.target
        if c.kind != "equality" or tgt is None:
            continue
        if c.outputs == (distance,) and tgt.profile == "constant":
            gain = constant_value(c.gain)
        if c.outputs[0] in angles and len(c.outputs) == 1 and c.name in first.active:
            directions.append((c.outputs[0], constant_value(tgt.start[0]),
                               constant_value(c.gain)))
        if c.synergy and tgt.profile == "ramp" and ramp is None:
            ramp = c
        if tgt.relative and tgt.profile == "smooth" and lift is None:
            lift = c
    if ramp is None or lift is None:
        raise ValueError(f"{spec}: no synergy ramp or no relative `smooth by` lift")
    lift_phase = active_in(lift)
    holds = [c.outputs[0] for c in program.constraints
             if c.target is not None and c.target.relative and c.target.profile == "constant"
             and c.name in phases[lift_phase].active]
    chain = lift.outputs[0].split(".")[0]
    body = next(o.name for o in program.objects if o.parameter)
    return EnvelopeFacts(
        distance=distance, gain=gain, directions=directions, approach=first.name, body=body,
        joints=[o[2:] for o in ramp.outputs],
        start=[constant_value(x) for x in ramp.target.start],
        end=[constant_value(x) for x in ramp.target.end], ramp_s=float(ramp.target.duration),
        close=active_in(ramp), height=lift.outputs[0],
        lift_by=constant_value(lift.target.end[0]), lift_s=float(lift.target.duration),
        lift=lift_phase, holds=holds,
        chain_outputs=[o.name for o in program.outputs if o.name.startswith(chain + ".")])


def fit_rate(t: np.ndarray, err: np.ndarray) -> tuple[float, float]:
    """Least-squares fit of log |err| = a - rate t; returns (rate, max |log-residual|)."""
    m = np.abs(err) > 0
    t, le = t[m], np.log(np.abs(err[m]))
    A = np.vstack([np.ones_like(t), -t]).T
    (a, rate), *_ = np.linalg.lstsq(A, le, rcond=None)
    return float(rate), float(np.max(np.abs(A @ [a, rate] - le)))


def _rows(tr: Trace, phase: str) -> np.ndarray:
    return np.nonzero(tr.phase == phase)[0]


def joint_margins(tr: Trace, manifest_limits: list[dict]) -> dict[str, float]:
    """Smallest distance (rad) of every joint to its nearer limit over the run."""
    out = {}
    for lim in manifest_limits:
        q = tr[f"q.{lim['joint']}"]
        out[lim["joint"]] = float(min(np.min(q - lim["lower"]), np.min(lim["upper"] - q)))
    return out


def envelope_evaluate(run_dir: Path, facts: EnvelopeFacts) -> dict:
    """The measured numbers of one envelope-grasp run (docs/envelope.md, Results)."""
    import yaml

    tr = load_trace(run_dir / "trace.csv")
    st = load_state(run_dir / "run.json")
    (man,) = (run_dir / "build").glob("*.yaml")
    limits = yaml.safe_load(man.read_text())["extra"]["joint_limits"]
    out: dict = {"phase_start": st["phase_start_s"], "final_phase": st["final_phase"],
                 "status_counts": st["status_counts"], "duration_s": st["duration_s"],
                 "wall_s": st["wall_s"], "speed": st["speed"], "steps": st["steps"],
                 "limit_violations": st["joint_limit_violations"],
                 "limit_excess": st["joint_limit_max_excess_rad"]}
    ia = _rows(tr, facts.approach)
    t, rho = tr.t[ia], tr[facts.distance][ia]
    out["rho_start"], out["rho_end_approach"] = float(rho[0]), float(rho[-1])
    out["rate"], out["resid"] = fit_rate(t, rho)
    out["directions"] = []
    for name, target, k in facts.directions:
        e = np.arctan2(np.sin(tr[name][ia] - target), np.cos(tr[name][ia] - target))
        rate, resid = fit_rate(t, e) if np.max(np.abs(e)) > 1e-3 else (float("nan"), 0.0)
        out["directions"].append({"output": name, "gain": k, "start_deg": float(np.degrees(
            e[0])), "end_deg": float(np.degrees(e[-1])), "rate": rate, "resid": resid})
    # the object before the grasp
    ic = _rows(tr, facts.close)
    b = np.array([tr[f"{facts.body}.{c}"] for c in "xyz"]).T  # (n, 3)
    pre = b[: ic[0]] if ic.size else b
    out["object_moved_before_close_mm"] = float(1000 * np.max(np.linalg.norm(pre - b[0], axis=1)))
    out["rho_at_close"] = float(tr[facts.distance][ic[0]]) if ic.size else float("nan")
    # the fingers: targets at the end of the ramp, measured at the end of the close phase
    if ic.size:
        iend = ic[-1]
        out["fingers"] = {j: {"target_deg": float(np.degrees(e)),
                              "end_close_deg": float(np.degrees(tr[f"q.{j}"][iend])),
                              "final_deg": float(np.degrees(tr[f"q.{j}"][-1])),
                              "stopped_s": _stopped(tr, j, ic, s0, e, facts.ramp_s)}
                          for j, s0, e in zip(facts.joints, facts.start, facts.end,
                                              strict=True)}
    # the lift
    il = _rows(tr, facts.lift)
    if il.size:
        i0 = il[0] - 1  # the step that fired the transition: where relative targets start
        z0 = float(tr[f"{facts.body}.z"][i0])
        out["object_z_start"], out["object_z_end"] = z0, float(tr[f"{facts.body}.z"][-1])
        out["lift_height"] = out["object_z_end"] - z0
        hz0 = float(tr[facts.height][i0])
        tau = tr.t[il] - tr.t[il[0]]
        u = np.clip(tau / facts.lift_s, 0.0, 1.0)
        ref = hz0 + facts.lift_by * u**3 * (10 - 15 * u + 6 * u**2)  # lower.py's quintic
        out["height_error_max_mm"] = float(1000 * np.max(np.abs(tr[facts.height][il] - ref)))
        out["height_end"] = float(tr[facts.height][-1] - hz0)
        out["hold_error_max_mm"] = {h: float(1000 * np.max(np.abs(tr[h][il] - tr[h][i0])))
                                    for h in facts.holds}
        # the cartesian chain's translation (its first three coordinates, world frame)
        rel = b[il] - np.array([tr[o][il] for o in facts.chain_outputs[:3]]).T
        out["object_in_hand_drift_mm"] = float(1000 * np.max(np.linalg.norm(
            rel - rel[0], axis=1)))
        out["rho_lift_max_mm"] = float(1000 * np.max(tr[facts.distance][il]))
        angles = [o for o in facts.chain_outputs if o.split(".")[1] in ("roll", "pitch")]
        out["level_max_deg"] = {o: float(np.degrees(np.max(np.abs(tr[o][il])))) for o in
                                angles}
    out["contacts"] = st.get("final_contacts", [])
    out["actuator_force"] = st.get("final_actuator_force", {})
    out["margins"] = joint_margins(tr, limits)
    return out


def _stopped(tr: Trace, joint: str, rows: np.ndarray, start: float, end: float,
             ramp_s: float, tol: float = 0.02) -> float | None:
    """Time into the close phase at which ``joint`` first lags its ramp by more than
    ``tol`` rad (the finger met the object), or None if it never does."""
    tau = tr.t[rows] - tr.t[rows[0]]
    ref = start + (end - start) * np.clip(tau / ramp_s, 0, 1)
    lag = np.abs(tr[f"q.{joint}"][rows] - ref)
    k = np.nonzero(lag > tol)[0]
    return float(tau[k[0]]) if k.size else None


def envelope_summary(r: dict, facts: EnvelopeFacts, spec, cmd: str) -> str:
    lines = ["# Envelope grasp: summary", "",
             f"Spec `{spec}`, MuJoCo physics on. Written by `{cmd}`.", "",
             "| quantity | measured |", "|---|---|"]

    def row(k, v):
        lines.append(f"| {k} | {v} |")

    row("simulated / wall time", f"{r['duration_s']:.2f} s / {r['wall_s']:.1f} s "
        f"({r['speed']:.1f}x real time, {r['steps']} control steps)")
    row("phase starts [s]", ", ".join(f"{k} {v:.3f}" for k, v in r["phase_start"].items()))
    row("controller status counts", ", ".join(f"{k} {v}" for k, v in
                                              r["status_counts"].items()))
    row(f"approach: {facts.distance}", f"{1000 * r['rho_start']:.1f} mm -> "
        f"{1000 * r['rho_end_approach']:.1f} mm; fitted rate {r['rate']:.4f} 1/s (gain "
        f"{facts.gain:g} 1/s, {100 * (r['rate'] / facts.gain - 1):+.2f} %), max "
        f"|log-residual| {r['resid']:.3f}")
    for d in r["directions"]:
        row(f"approach: {d['output']} error", f"{d['start_deg']:+.2f} -> {d['end_deg']:+.2f} "
            f"deg; fitted rate {d['rate']:.4f} 1/s (gain {d['gain']:g} 1/s)")
    row("object moved before the close", f"{r['object_moved_before_close_mm']:.3f} mm")
    row(f"{facts.distance} at the start of `{facts.close}`",
        f"{1000 * r['rho_at_close']:.3f} mm")
    for j, f in (r.get("fingers") or {}).items():
        st = "follows the ramp" if f["stopped_s"] is None else \
            f"lags the ramp by > 0.02 rad from {f['stopped_s']:.2f} s"
        row(f"finger joint {j}", f"target {f['target_deg']:+.1f} deg, end of "
            f"`{facts.close}` {f['end_close_deg']:+.1f} deg, end of run {f['final_deg']:+.1f} "
            f"deg; {st}")
    if "lift_height" in r:
        row(f"{facts.body} centre z", f"{r['object_z_start']:.4f} m -> {r['object_z_end']:.4f} m "
            f"(lifted {100 * r['lift_height']:.2f} cm; target {100 * facts.lift_by:g} cm)")
        row(f"{facts.height} vs its `smooth by` target", f"max error "
            f"{r['height_error_max_mm']:.2f} mm; moved {100 * r['height_end']:.2f} cm")
        row("held coordinates (max deviation)", ", ".join(
            f"{k} {v:.2f} mm" for k, v in r["hold_error_max_mm"].items()))
        row("level hand during the lift (max)", ", ".join(
            f"{k} {v:.3f} deg" for k, v in r["level_max_deg"].items()))
        row("object in the hand during the lift", f"max drift relative to the envelope "
            f"point {r['object_in_hand_drift_mm']:.2f} mm; max {facts.distance} "
            f"{r['rho_lift_max_mm']:.2f} mm")
    row("contacts of the object at the end", "; ".join(
        f"{c['geom2'] if c['geom1'].startswith(facts.body) else c['geom1']} "
        f"{c['normal_force_n']:.1f} N ({1000 * c['penetration_m']:.2f} mm)"
        for c in r["contacts"]) or "none")
    row("joint-limit violations (rows x joints)", f"{r['limit_violations']} (max excess "
        f"{r['limit_excess']:.2e} rad)")
    row("servo forces at the end [N m]", ", ".join(
        f"{j} {v:+.2f}" for j, v in r["actuator_force"].items() if j in facts.joints))
    row("joint-limit margins over the run (smallest first)", ", ".join(
        f"{k} {np.degrees(v):.1f} deg" for k, v in sorted(r["margins"].items(),
                                                           key=lambda kv: kv[1])))
    return "\n".join(lines) + "\n"


def envelope_main(args) -> int:
    """One run of the envelope grasp: ``out/trace.csv``, ``out/run.json``, the single-run
    figures, ``approach.png``, ``fingers.png``, ``lift.png``, ``snapshots.png`` and
    ``summary.md`` (docs/envelope.md copies the four PNGs to docs/figures/envelope/)."""
    from itasc_dsl.sim import figures as plots
    from itasc_dsl.sim.loop import run_spec

    spec = Path(args.spec) if args.spec else default_spec("envelope_grasp.itasc")
    out = Path(args.out)
    t0 = time.perf_counter()
    facts = envelope_facts(spec)
    if not args.skip_runs:
        res = run_spec(spec, out, duration=args.duration, rate_hz=args.rate,
                       progress=not args.no_progress)
        print(f"demo:   {res}", file=sys.stderr)
    tr = load_trace(out / "trace.csv")
    st = load_state(out / "run.json")
    figs = {
        "approach": plots.envelope_approach(tr, out / "approach.png", distance=facts.distance,
                                            gain=facts.gain, directions=facts.directions,
                                            phase=facts.approach),
        "fingers": plots.envelope_fingers(tr, out / "fingers.png", joints=facts.joints,
                                          start=facts.start, end=facts.end,
                                          ramp_s=facts.ramp_s, phase=facts.close),
        "lift": plots.envelope_lift(tr, out / "lift.png", body=facts.body,
                                    height=facts.height, lift_by=facts.lift_by,
                                    lift_s=facts.lift_s, phase=facts.lift,
                                    holds=facts.holds, distance=facts.distance,
                                    since=facts.close),
    }
    try:
        figs["snapshots"] = plots.snapshots(st, out / "snapshots.png",
                                            [facts.approach, facts.close, facts.lift],
                                            camera="closeup")
    except Exception as e:  # noqa: BLE001 - no GL: the numbers and plots still count
        print(f"demo: no snapshots ({type(e).__name__}: {e})", file=sys.stderr)
    result = envelope_evaluate(out, facts)
    cmd = f"python -m scenarios.demo --scenario envelope --out {out}"
    text = envelope_summary(result, facts, spec, cmd)
    text += "\n## Figures\n\n" + "\n".join(f"- `{p.name}`" for p in figs.values()) + "\n"
    (out / "summary.md").write_text(text, encoding="utf-8")
    print(text)
    print(f"demo: wrote {out / 'summary.md'} and the figures in {out} "
          f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
