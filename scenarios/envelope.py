"""The second scenario: the envelope grasp of a ball, then a lift (docs/envelope.md).

``python -m scenarios.demo --scenario envelope --out out/envelope``: one MuJoCo run
(physics on) of ``specs/envelope_grasp.itasc``, its figures (``approach.png``,
``fingers.png``, ``lift.png``, ``snapshots.png``) and ``summary.md`` with the measured
numbers (:func:`envelope_evaluate`); see :func:`main`.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from itasc_dsl.sim.trace import Trace, load_state, load_trace
from scenarios.common import default_spec, fit_rate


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


def main(args) -> int:
    """One run of the envelope grasp: ``out/trace.csv``, ``out/run.json``, the single-run
    figures, ``approach.png``, ``fingers.png``, ``lift.png``, ``snapshots.png`` and
    ``summary.md`` (docs/envelope.md copies the four PNGs to docs/figures/envelope/)."""
    from itasc_dsl.sim import figures as sim_plots
    from itasc_dsl.sim.loop import run_spec
    from scenarios import figures as plots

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
        figs["snapshots"] = sim_plots.snapshots(st, out / "snapshots.png",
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
