"""The reference scenario: the paper's pinch grasp, two runs, and its four claims.

``python -m scenarios.demo --out out`` (``make demo``): two MuJoCo runs (physics on) of
``specs/pinch_grasp.itasc`` (paper Sec. V-D):

- run A, with the manipulability index (the spec as written) -> ``out/with_manipulability/``
- run B, without (``--set manipulability=off``)               -> ``out/without_manipulability/``

each with ``trace.csv``, ``run.json`` and its figures; then the same two controllers in
the ideal kinematic simulation (``itasc_dsl.sim.kinematic``: q integrated from qdot, no
physics) -> ``out/kinematic/<run>/``, plus the approach of both at four times the control
rate (the convergence of claim 1); then the comparison figures (``out/fig6_r_h.png``,
``out/fig6_kinematic.png``, ``out/fig6a_claim1.png``, ``out/fig7_final_poses.png``,
``out/fig8_fingers.png``, ``out/iz.png``) and ``out/summary.md``: the paper's four claims,
each with the measured number behind it and PASS / FAIL / DIFFERS, claim 1 in both
simulations. Nothing is tuned towards the claims: the numbers are what the simulations
give.

``--scenario paper-geometry`` runs the same with ``examples/specs/paper_geometry.itasc``
(the table raised, docs/scenario.md "Claim 2, mapped").
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from itasc_dsl.sim.trace import Trace, load_state, load_trace
from scenarios.common import default_spec

RUNS = {"with": ("with_manipulability", None),
        "without": ("without_manipulability", {"manipulability": "off"})}
KINEMATIC = "kinematic"  # out/kinematic/<run>/: the kinematic runs

# tolerances of the claims (docs/scenario.md): not tuned to the results
RATE_TOL = 0.05  # claim 1: fitted decay rate within 5 % of the gain
R_SAME_TOL = 1e-3  # claim 1: r of both runs agree to 1 mm during the approach
LIMIT_TOL = 0.005  # claim 2: "at a band limit" = within 5 mm of it
BASE_TOL = 0.02  # claim 4: base joints within 0.02 rad of the ramp
OTHER_TOL = 0.01  # claim 4: the other five within 0.01 rad of 0
# claim 1 in the kinematic simulation, an exact zero-order hold of qdot: the two runs
# differ only by Euler's second-order term, O(h). "Identical to numerical precision"
# is read as: the fitted rate is the gain to 1 %, and max |r_A - r_B| shrinks with the
# step, at least 3x for a 4x smaller step (first order: 4x)
KIN_RATE_TOL = 0.01
KIN_REFINE = 4  # the convergence runs use rate x KIN_REFINE
KIN_CONVERGENCE = 3.0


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


def run_numbers(t: Trace, s: dict, facts: SpecFacts, *, physics: bool = True) -> dict:
    """The per-run numbers the claims use (``s``: the run's ``run.json``)."""
    ia = approach_end(t, facts)
    rate, resid = fit_decay(t)
    iz = float(t["i_z"][ia])
    glass = "glass.x" in t.data
    return {
        "rate": rate, "resid": resid,
        "h_start": float(t["grasp.h"][0]),
        "h_end": float(t["grasp.h"][ia]), "r_end": float(t["grasp.r"][ia]),
        "t_approach_end": float(t.t[ia]),
        "iz_end": iz, "mz_end": 1.0 / np.sqrt(iz) if iz > 0 else float("inf"),
        "pose": wrist_pose(s, row_q(t, ia)) if physics else {},
        "closing": closing_errors(t, facts),
        "limit_violations": s["joint_limit_violations"],
        "limit_excess": s["joint_limit_max_excess_rad"],
        "status_counts": s["status_counts"], "phase_start": s["phase_start_s"],
        "final_phase": s["final_phase"], "speed": s["speed"], "wall_s": s["wall_s"],
        "duration_s": s["duration_s"], "steps": s["steps"],
        "glass_start": [float(t[f"glass.{c}"][0]) for c in "xyz"] if glass else None,
        "glass_end": [float(t[f"glass.{c}"][-1]) for c in "xyz"] if glass else None,
        "hand_end": {j: float(t[f"q.{j}"][-1]) for j in ("f1_base", "f2_base", "f3_base")},
    }


def claim1(A: Trace, B: Trace, ra: dict, rb: dict, facts: SpecFacts) -> dict:
    """Claim 1 in MuJoCo: rates within RATE_TOL, r of both runs within R_SAME_TOL."""
    t_cmp = min(ra["t_approach_end"], rb["t_approach_end"])
    dr = r_difference(A, B, t_cmp)
    ok_rate = all(abs(r["rate"] - facts.gain_r) <= RATE_TOL * facts.gain_r for r in (ra, rb))
    return {
        "n": 1, "claim": "r(t) identical in both runs, first-order decay at the gain "
                         "(MuJoCo, physics on)",
        "status": "PASS" if ok_rate and dr <= R_SAME_TOL else "FAIL",
        "max_dr": dr, "max_dr_after_startup": r_difference(A, B, t_cmp, STARTUP_S),
        "measured": (f"fitted rate of log r on [0, 3] s: A {ra['rate']:.3f} 1/s, "
                     f"B {rb['rate']:.3f} 1/s (gain {facts.gain_r:g} 1/s, tolerance 5 %; "
                     f"max |log-residual| A {ra['resid']:.3f}, B {rb['resid']:.3f}); "
                     f"max |r_A - r_B| over the approach (t <= {t_cmp:.2f} s) "
                     f"{1000 * dr:.2f} mm (tolerance {1000 * R_SAME_TOL:g} mm), after the "
                     f"{STARTUP_S:g} s servo start-up "
                     f"{1000 * r_difference(A, B, t_cmp, STARTUP_S):.2f} mm; "
                     f"r at the end of the approach: A {1000 * ra['r_end']:.3f} mm, "
                     f"B {1000 * rb['r_end']:.3f} mm")}


def claim1_kinematic(A: Trace, B: Trace, ra: dict, rb: dict, facts: SpecFacts,
                     refined: dict | None) -> dict:
    """Claim 1 in the kinematic simulation: rates within KIN_RATE_TOL of the gain, and
    max |r_A - r_B| shrinking at least KIN_CONVERGENCE times with a KIN_REFINE times
    smaller step (``refined``: :func:`refined_difference`, None if not run)."""
    t_cmp = min(ra["t_approach_end"], rb["t_approach_end"])
    dr = r_difference(A, B, t_cmp)
    r0 = float(A["grasp.r"][0])
    ok_rate = all(abs(r["rate"] - facts.gain_r) <= KIN_RATE_TOL * facts.gain_r
                  for r in (ra, rb))
    h = float(A.t[1] - A.t[0])
    text = (f"fitted rate of log r on [0, 3] s: A {ra['rate']:.4f} 1/s, B {rb['rate']:.4f} "
            f"1/s (gain {facts.gain_r:g} 1/s, tolerance 1 %; Euler's exact discrete rate "
            f"{-np.log(1 - facts.gain_r * h) / h:.4f}); max |r_A - r_B| over the approach "
            f"{1000 * dr:.4f} mm at {1 / h:.0f} Hz ({dr / r0:.1e} of r(0) = "
            f"{1000 * r0:.1f} mm)")
    ok_conv = False
    if refined is not None:
        ratio = dr / refined["max_dr"] if refined["max_dr"] > 0 else float("inf")
        ok_conv = ratio >= KIN_CONVERGENCE
        text += (f", {1000 * refined['max_dr']:.4f} mm at {refined['rate_hz']:.0f} Hz "
                 f"({ratio:.2f}x smaller for a {KIN_REFINE}x smaller step: Euler's O(h), "
                 "r_A = r_B in the limit)")
    return {"n": 1, "claim": "r(t) identical in both runs, first-order decay at the gain "
                             "(kinematic simulation, the paper's)",
            "status": "PASS" if ok_rate and ok_conv else "FAIL", "max_dr": dr,
            "refined": refined, "measured": text}


def claim2(ra: dict, rb: dict, facts: SpecFacts) -> dict:
    wa, wb = where_in_band(ra["h_end"], facts.band), where_in_band(rb["h_end"], facts.band)
    above = min(ra["h_start"], rb["h_start"]) > facts.band[1]
    if wa == "at the lower limit" and wb == "at the upper limit" and above:
        s2 = "PASS"
    elif abs(ra["h_end"] - rb["h_end"]) > 2 * LIMIT_TOL:
        s2 = "DIFFERS"
    else:
        s2 = "FAIL"
    return {"n": 2, "claim": "h comes down to the band in both runs; B stops at the limit "
                             "it meets, A goes on to the lower limit h = -0.1 (driving i_z "
                             "to 0)", "status": s2,
            "measured": (f"h from {ra['h_start']:+.3f} m to, at the end of the approach: A "
                         f"{ra['h_end']:+.4f} m ({wa}), B {rb['h_end']:+.4f} m ({wb}); band "
                         f"[{facts.band[0]:g}, {facts.band[1]:g}] m, 'at a limit' = within "
                         f"{1000 * LIMIT_TOL:g} mm")}


def claim3(ra: dict, rb: dict) -> dict:
    pa, pb = ra["pose"], rb["pose"]
    dz = abs(pa.get("wrist_z", 0) - pb.get("wrist_z", 0))
    dyaw = abs((pa.get("approach_yaw_deg", 0) - pb.get("approach_yaw_deg", 0) + 180) % 360
               - 180)
    differ = dz > 0.01 or dyaw > 2.0
    nan = float("nan")
    return {"n": 3, "claim": "final wrist height and approach angle differ; run A has the "
                             "larger m_z = 1/sqrt(i_z)",
            "status": "PASS" if differ and ra["mz_end"] > rb["mz_end"] else "FAIL",
            "measured": (f"at the end of the approach: wrist (flange) height A "
                         f"{pa.get('wrist_z', nan):.3f} m, B {pb.get('wrist_z', nan):.3f} m "
                         f"(diff {100 * dz:.1f} cm); approach direction yaw A "
                         f"{pa.get('approach_yaw_deg', nan):.1f} deg, B "
                         f"{pb.get('approach_yaw_deg', nan):.1f} deg (diff {dyaw:.1f} deg); "
                         f"m_z A {ra['mz_end']:.4f}, B {rb['mz_end']:.4f} (i_z A "
                         f"{ra['iz_end']:.3f}, B {rb['iz_end']:.3f})")}


def claim4(A: Trace, B: Trace, ra: dict, rb: dict, facts: SpecFacts) -> dict:
    ca, cb = ra["closing"], rb["closing"]
    if ca is None or cb is None:
        s4 = "FAIL"
        m4 = ("the closing phase was not reached in run "
              + " and ".join(k for k, c in (("A", ca), ("B", cb)) if c is None))
    else:
        dd = closing_difference(A, B, facts)
        ok = all(c["base"] <= BASE_TOL and c["other"] <= OTHER_TOL for c in (ca, cb))
        s4 = "PASS" if ok else "FAIL"
        m4 = (f"max |base - ramp| during `{facts.close}`: A {ca['base']:.4f} rad, "
              f"B {cb['base']:.4f} rad (tolerance {BASE_TOL:g}); max |other five|: "
              f"A {ca['other']:.4f} rad, B {cb['other']:.4f} rad (tolerance {OTHER_TOL:g}); "
              f"max |base_A - base_B| (aligned at the closing start) {dd:.4f} rad")
    return {"n": 4, "claim": "during closing the three base joints follow the ramp "
                             "-pi/2 -> 0 in 10 s identically in both runs; the other five "
                             "stay 0", "status": s4, "measured": m4}


def evaluate(dirs: dict[str, Path], facts: SpecFacts, kin_dirs: dict[str, Path] | None = None,
             refined: dict | None = None) -> dict:
    """Measure the four claims in the MuJoCo runs ``dirs`` and, given ``kin_dirs``, claims
    1 and 2 in the kinematic runs; returns {"claims", "runs", "kinematic"}."""
    tr = {k: load_trace(d / "trace.csv") for k, d in dirs.items()}
    runs = {k: run_numbers(tr[k], load_state(dirs[k] / "run.json"), facts) for k in dirs}
    A, B = tr["with"], tr["without"]
    ra, rb = runs["with"], runs["without"]
    claims = [claim1(A, B, ra, rb, facts)]
    kin = None
    if kin_dirs is not None:
        kt = {k: load_trace(d / "trace.csv") for k, d in kin_dirs.items()}
        kr = {k: run_numbers(kt[k], load_state(kin_dirs[k] / "run.json"), facts,
                             physics=False) for k in kin_dirs}
        c1k = claim1_kinematic(kt["with"], kt["without"], kr["with"], kr["without"], facts,
                               refined)
        claims.append(c1k)
        kin = {"runs": kr, "claim1": c1k, "claim2": claim2(kr["with"], kr["without"], facts)}
    claims += [claim2(ra, rb, facts), claim3(ra, rb), claim4(A, B, ra, rb, facts)]
    return {"claims": claims, "runs": runs, "kinematic": kin}


# ---- the kinematic runs ----------------------------------------------------------------


def kinematic_runs(dirs: dict[str, Path], out: Path, *, rate: float, duration,
                   progress: bool) -> dict[str, Path]:
    """The kinematic runs of the controllers the MuJoCo runs built (``dirs[k]/build``),
    in ``out/kinematic/<run>/``."""
    from itasc_dsl.runtime import load_controller
    from itasc_dsl.sim.kinematic import simulate_kinematic

    kin = {}
    for key, (sub, _) in RUNS.items():
        kin[key] = out / KINEMATIC / sub
        res = simulate_kinematic(load_controller(dirs[key] / "build"), kin[key],
                                 duration=duration, rate_hz=rate, progress=progress)
        print(f"demo:   kinematic {sub}: {res}", file=sys.stderr)
    return kin


def refined_difference(dirs: dict[str, Path], facts: SpecFacts, rate: float) -> dict:
    """Max |r_A - r_B| over the approach of both controllers run kinematically at
    ``KIN_REFINE`` times the control rate (approach only; nothing written)."""
    from itasc_dsl.runtime import load_controller
    from itasc_dsl.sim.kinematic import integrate

    kt = {}
    for key in RUNS:
        ctl = load_controller(dirs[key] / "build")
        nxt = [ph["name"] for ph in ctl.manifest["phases"]]
        until = nxt[nxt.index(facts.approach) + 1] if facts.close else None
        kt[key] = integrate(ctl, rate_hz=KIN_REFINE * rate, until_phase=until, duration=30.0)
    ra, rb = kt["with"].column("grasp.r"), kt["without"].column("grasp.r")
    n = min(ra.size, rb.size)
    return {"rate_hz": KIN_REFINE * rate, "max_dr": float(np.max(np.abs(ra[:n] - rb[:n])))}


# ---- the summary -----------------------------------------------------------------------

FIG6A_NOTE = (
    "The paper's Fig. 6a corresponds to the **kinematic** simulation: the paper models no "
    "physical interaction (Sec. V-D compares the two runs' outputs only; its robot follows "
    "the solver's joint velocities, which is what `itasc_dsl.sim.kinematic` integrates), "
    "and there r is the same in both runs, as the paper says. MuJoCo adds what the paper "
    "leaves out: position servos that start from rest under a velocity step and lag "
    "differently behind the two runs' different null-space motions.")


def claim1_table(result: dict) -> list[str]:
    """The "claim 1 in both simulations" section of the summary."""
    kin = result["kinematic"]
    if kin is None:
        return []
    p = next(c for c in result["claims"] if c["n"] == 1 and "MuJoCo" in c["claim"])
    k = kin["claim1"]
    rp, rk = result["runs"], kin["runs"]
    ref = k["refined"]
    lines = ["", "## Claim 1 in both simulations", "",
             "| | MuJoCo, physics on | kinematic, q += h qdot |", "|---|---|---|"]
    lines.append(f"| fitted rate of log r on [0, 3] s, A / B [1/s] | "
                 f"{rp['with']['rate']:.4f} / {rp['without']['rate']:.4f} | "
                 f"{rk['with']['rate']:.4f} / {rk['without']['rate']:.4f} |")
    lines.append(f"| max \\|r_A - r_B\\| over the approach | {1000 * p['max_dr']:.3f} mm | "
                 f"{1000 * k['max_dr']:.4f} mm"
                 + (f" ({1000 * ref['max_dr']:.4f} mm at {ref['rate_hz']:.0f} Hz)" if ref
                    else "") + " |")
    lines.append(f"| the same after {STARTUP_S:g} s | {1000 * p['max_dr_after_startup']:.3f} mm "
                 f"| - |")
    lines.append(f"| r at the end of the approach, A / B | {1000 * rp['with']['r_end']:.3f} / "
                 f"{1000 * rp['without']['r_end']:.3f} mm | {1000 * rk['with']['r_end']:.4f} / "
                 f"{1000 * rk['without']['r_end']:.4f} mm |")
    lines.append(f"| h at the end of the approach, A / B (claim 2) | "
                 f"{rp['with']['h_end']:+.4f} / {rp['without']['h_end']:+.4f} m | "
                 f"{rk['with']['h_end']:+.4f} / {rk['without']['h_end']:+.4f} m |")
    lines.append(f"| claim 1 | **{p['status']}** | **{k['status']}** |")
    lines += ["", FIG6A_NOTE]
    return lines


def summary_markdown(result: dict, facts: SpecFacts, spec, cmd: str,
                     title: str = "Pinch grasp, two runs: summary") -> str:
    runs = result["runs"]
    lines = [
        f"# {title}",
        "",
        f"Spec `{spec}`, MuJoCo physics on, and the same controllers in the kinematic "
        "simulation (`kinematic/`). Run A: with the manipulability index "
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
    lines += claim1_table(result)
    lines += ["", "## Runs (MuJoCo)", "",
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
    if result["kinematic"] is not None:
        kr = result["kinematic"]["runs"]
        lines.append("| kinematic: simulated / wall time | " + " | ".join(
            f"{kr[k]['duration_s']:.2f} s / {kr[k]['wall_s']:.1f} s" for k in
            ("with", "without")) + " |")
        lines.append("| kinematic: status counts | " + " | ".join(
            ", ".join(f"{s} {v}" for s, v in kr[k]["status_counts"].items())
            for k in ("with", "without")) + " |")
    lines += ["", "Joint-limit violations must be 0. Statuses: `ok` every level satisfied; "
              "`relaxed` a level was relaxed (least squares); `solver_failed` the QP solver "
              "failed and the controller returned its fallback (see the manifest).", ""]
    return "\n".join(lines)


# ---- main ------------------------------------------------------------------------------


def main(args, *, spec=None, title: str = "Pinch grasp, two runs: summary",
         scenario_flag: str = "") -> int:
    """The two MuJoCo runs, the kinematic runs, figures and ``summary.md`` (``args``:
    the demo's parsed command line)."""
    from itasc_dsl.sim.loop import run_spec
    from scenarios import figures as plots

    spec = Path(args.spec) if args.spec else (Path(spec) if spec else default_spec())
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    facts = spec_facts(spec)
    dirs = {key: out / sub for key, (sub, _) in RUNS.items()}
    kin_dirs = {key: out / KINEMATIC / sub for key, (sub, _) in RUNS.items()}
    if not args.skip_runs:
        for key, (sub, overrides) in RUNS.items():
            print(f"demo: run {'A' if key == 'with' else 'B'} ({sub})", file=sys.stderr)
            res = run_spec(spec, dirs[key], duration=args.duration, rate_hz=args.rate,
                           overrides=overrides, progress=not args.no_progress)
            print(f"demo:   {res}", file=sys.stderr)
        print("demo: the same controllers, kinematic simulation", file=sys.stderr)
        kinematic_runs(dirs, out, rate=args.rate, duration=args.duration,
                       progress=not args.no_progress)
    have_kin = all((d / "trace.csv").is_file() for d in kin_dirs.values())
    refined = refined_difference(dirs, facts, args.rate) if have_kin else None
    figs = plots.comparison_figures(dirs["with"], dirs["without"], out, band=facts.band,
                                    ramp_s=facts.ramp_s,
                                    kinematic=kin_dirs if have_kin else None,
                                    gain=facts.gain_r)
    result = evaluate(dirs, facts, kin_dirs if have_kin else None, refined)
    cmd = "python -m scenarios.demo " + (f"--scenario {scenario_flag} " if scenario_flag
                                         else "") + "--out " + str(out)
    text = summary_markdown(result, facts, spec, cmd, title)
    text += "\n## Figures\n\n" + "\n".join(
        f"- `{p.relative_to(out) if p.is_relative_to(out) else p}`" for p in figs.values())
    text += "\n"
    (out / "summary.md").write_text(text, encoding="utf-8")
    for c in result["claims"]:
        print(f"claim {c['n']}: {c['status']}: {c['measured']}")
    print(f"demo: wrote {out / 'summary.md'} and the figures in {out} "
          f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0
