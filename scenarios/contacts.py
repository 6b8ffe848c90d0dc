"""The grasp by direct contact specification (paper Sec. III-A, Fig. 2) against the
synergy-based grasp (docs/contacts.md).

    python -m scenarios.contacts --out out/contacts          # two MuJoCo runs, ~40 s
    python -m scenarios.contacts --out out/contacts --doc    # and copy the figures to
                                                             # docs/figures/contacts/

Runs ``examples/specs/contact_grasp.itasc`` (three cartesian chains from frames on the
glass's side to fingertip sites) and ``specs/pinch_grasp.itasc`` (the cylindrical chain
and the pinch synergy) in MuJoCo with physics on (``itasc_dsl.sim.loop.run_spec``), then
measures, for both, in MuJoCo's own terms:

- the constraints: distinct constraints, their rows per phase and priority level;
- the hand joints used: how far each moved before the lift, and which have constraints
  of their own;
- the contact positions reached: the fingertip sites (``f1_tip``, ``f2_tip``,
  ``f3_tip``) in the glass frame when the lift starts and at the end, their distance to
  the glass surface (negative: inside), against the specified contact points; the
  MuJoCo contacts of the glass at the end (which geoms, penetration, normal force);
- the lift: how high the glass went, whether it stayed in the hand, its tilt.

Writes ``summary.md`` (the comparison table), ``contact/`` and ``synergy/`` (each run's
trace, run.json and figures), ``contact_depths.png``, ``contact_hands.png`` and
``contact_grasps.png`` (renders of both grasps).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from itasc_dsl.sim.trace import Trace, load_state, load_trace
from scenarios.common import ROOT, default_spec

CONTACT_SPEC = "contact_grasp.itasc"  # under examples/specs/
SYNERGY_SPEC = "pinch_grasp.itasc"  # under specs/
TIPS = ("f1_tip", "f2_tip", "f3_tip")
HAND = ("f1_base", "f1_distal", "f2_base", "f2_distal", "f3_base", "f3_distal", "f1_rot",
        "f2_rot")
USED_DEG = 1.0  # a hand joint "is used" when it moves more than this before the lift
LIFT_MIN = 0.08  # the lift succeeds: the glass rises >= 8 cm ...
HELD_MAX = 0.005  # ... and moves < 5 mm relative to the hand over the last 2 s
GLASS_RADIUS = 0.034  # the scene's glass (specs/models/pinch_scene.xml)


@dataclass(frozen=True)
class ContactTarget:
    """A contact point of the contact spec: its chain, fingertip site, the point and its
    inward normal in the object frame, and the depth the grasp phase asks for."""

    chain: str
    site: str
    obj: str
    point: np.ndarray  # (3,) object frame [m]
    normal: np.ndarray  # (3,) inward unit normal, object frame
    depth: float  # [m], > 0 inside the surface


def _quat_matrix(q) -> np.ndarray:
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def contact_targets(program, grasp_phase: str) -> list[ContactTarget]:
    """The contact points of a checked program: each cartesian chain from a frame on an
    object to a frame on a robot site, with the constant target of its ``z`` active in
    ``grasp_phase`` as the depth."""
    from itasc_dsl.front.ir import constant_value

    frames = {f.name: f for f in program.frames}
    phase = next(p for p in program.phases if p.name == grasp_phase)
    out = []
    for ch in program.chains:
        src, dst = frames.get(ch.source), frames.get(ch.target)
        if ch.chain_type != "cartesian" or src is None or dst is None:
            continue
        if src.attached != "object" or dst.part != "site":
            continue
        z = f"{ch.name}.{ch.coordinates[2]}"
        depth = next((constant_value(c.target.start[0]) for c in program.constraints
                      if c.outputs == (z,) and c.name in phase.active and c.target
                      and c.target.profile == "constant" and not c.target.relative), None)
        if depth is None:
            continue
        R = _quat_matrix(src.quaternion)
        out.append(ContactTarget(ch.name, dst.part_name, src.owner, np.array(src.position),
                                 R[:, 2], float(depth)))
    return out


# ---- measurements in MuJoCo ------------------------------------------------------------


def tips_in_object(scene, qpos, body: str = "glass", sites=TIPS) -> dict[str, np.ndarray]:
    """The fingertip sites' positions (3,) in the frame of ``body`` at ``qpos``."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(scene))
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    R, g = data.xmat[b].reshape(3, 3), data.xpos[b]
    return {s: R.T @ (data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s)]
                      - g) for s in sites}


def object_contacts(scene, qpos, body: str = "glass") -> list[dict]:
    """MuJoCo's contacts of ``body`` with the robot (or any non-world body) at ``qpos``
    (a forward pass: geometry only, no forces): the other geom, the contact point (3,) in
    the body's frame and the penetration (m, > 0 inside)."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(scene))
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    R, g = data.xmat[b].reshape(3, 3), data.xpos[b]
    out = []
    for i in range(data.ncon):
        c = data.contact[i]
        g1, g2 = int(c.geom1), int(c.geom2)
        if b not in (model.geom_bodyid[g1], model.geom_bodyid[g2]):
            continue
        other = g2 if model.geom_bodyid[g1] == b else g1
        if model.body_weldid[model.geom_bodyid[other]] == 0:
            continue  # the table (welded to the world): the glass standing on it
        out.append({"geom": mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, other),
                    "point": R.T @ (np.array(c.pos) - g), "penetration_m": float(-c.dist)})
    return out


def object_tilt_deg(scene, qpos, body: str = "glass") -> float:
    """Angle (deg) between the body's z axis and the world's vertical at ``qpos``."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(scene))
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    z = data.xmat[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)].reshape(3, 3)[:, 2]
    return float(np.degrees(np.arccos(np.clip(z[2], -1.0, 1.0))))


def surface_distance(p: np.ndarray, radius: float = GLASS_RADIUS) -> float:
    """Signed distance (m) of a point ``p`` (3,), glass frame, to the glass's side:
    negative inside the cylinder."""
    return float(np.hypot(p[0], p[1]) - radius)


def constraint_rows(manifest: dict) -> dict:
    """Per phase: {level: rows} of its active constraints; and the distinct constraints
    the phases use (name -> rows)."""
    rows = {c["name"]: (c["level"], c["rows"]) for c in manifest["constraints"]}
    per_phase = {}
    used = {}
    for ph in manifest["phases"]:
        lv: dict[int, int] = {}
        for name in ph["active"]:
            level, n = rows[name]
            lv[level] = lv.get(level, 0) + n
            used[name] = n
        per_phase[ph["name"]] = dict(sorted(lv.items()))
    return {"per_phase": per_phase, "constraints": used}


def measure(run_dir: Path, targets: list[ContactTarget] | None = None) -> dict:
    """The comparison numbers of one run folder (trace.csv, run.json, build/)."""
    import yaml

    tr = load_trace(run_dir / "trace.csv")
    st = load_state(run_dir / "run.json")
    (man_path,) = (run_dir / "build").glob("*.yaml")
    man = yaml.safe_load(man_path.read_text())
    lift = np.nonzero(tr.phase == "lift")[0]
    before = slice(0, lift[0]) if lift.size else slice(0, len(tr.t))
    q0 = {j: tr[f"q.{j}"][0] for j in HAND}
    moved = {j: float(np.degrees(np.max(np.abs(tr[f"q.{j}"][before] - q0[j])))) for j in HAND}
    own = sorted({o[2:] for c in man["constraints"] for o in c["outputs"]
                  if o.startswith("q.") and o[2:] in HAND
                  and any(c["name"] in ph["active"] for ph in man["phases"]
                          if ph["name"] != "lift")})
    out = {"rows": constraint_rows(man), "moved_deg": moved,
           "used": [j for j in HAND if moved[j] > USED_DEG], "own_constraints": own,
           "status_counts": st["status_counts"], "phase_start": st["phase_start_s"],
           "limit_violations": st["joint_limit_violations"],
           "final_contacts": st.get("final_contacts", []),
           "hand_at_lift": {j: float(np.degrees(tr[f"q.{j}"][lift[0]])) for j in HAND}
           if lift.size else {}}
    g = np.array([tr[f"glass.{c}"] for c in "xyz"]).T  # (n, 3)
    out["glass_moved_before_lift_mm"] = float(1000 * np.max(np.linalg.norm(
        g[before] - g[0], axis=1)))
    qpos_lift = st["phase_start_qpos"].get("lift")
    if qpos_lift is not None:
        out["tips_at_lift"] = tips_in_object(st["scene"], qpos_lift)
        out["contacts_at_lift"] = object_contacts(st["scene"], qpos_lift)
    out["tips_at_end"] = tips_in_object(st["scene"], st["final_qpos"])
    out["tilt_end_deg"] = object_tilt_deg(st["scene"], st["final_qpos"])
    if lift.size:
        z0 = float(g[lift[0] - 1, 2])
        out["lift_cm"] = 100 * (float(g[-1, 2]) - z0)
        last = tr.t >= tr.t[-1] - 2.0
        # the glass relative to a point on the hand (the trace's fingertip is not there,
        # the thumb tip's world z is `place.z` in the contact spec, `place.z` is the
        # pinch point in the synergy spec: both fixed to the hand)
        rel = g[last, 2] - tr["place.z"][last]
        out["held_drift_mm"] = float(1000 * np.max(np.abs(rel - rel[0])))
        out["lift_ok"] = bool(out["lift_cm"] >= 100 * LIFT_MIN
                              and out["held_drift_mm"] < 1000 * HELD_MAX)
    else:
        out["lift_cm"], out["held_drift_mm"], out["lift_ok"] = float("nan"), float("nan"), False
    if targets:
        out["targets"] = {}
        for tg in targets:
            aim = tg.point + tg.depth * tg.normal
            row = {"site": tg.site, "point": tg.point, "depth": tg.depth}
            for when in ("tips_at_lift", "tips_at_end"):
                if when in out:
                    p = out[when][tg.site]
                    row[when] = {"error_mm": float(1000 * np.linalg.norm(p - aim)),
                                 "depth_mm": float(1000 * (p - tg.point) @ tg.normal),
                                 "tangential_mm": float(1000 * np.linalg.norm(
                                     (p - tg.point) - ((p - tg.point) @ tg.normal)
                                     * tg.normal))}
            # MuJoCo's contact of this finger's pad: its distance to the specified point
            pad = [c for c in out.get("contacts_at_lift", [])
                   if c["geom"].startswith(tg.site.split("_")[0] + "_")]
            row["contact_mm"] = (float(1000 * min(np.linalg.norm(c["point"] - tg.point)
                                                  for c in pad)) if pad else float("nan"))
            out["targets"][tg.chain] = row
    return out


def trace_of(run_dir: Path) -> Trace:
    return load_trace(Path(run_dir) / "trace.csv")


# ---- the comparison --------------------------------------------------------------------


def _tips(tips: dict) -> str:
    """Per fingertip: distance to the glass surface (mm, negative inside), height in the
    glass frame (mm) and azimuth about its axis (deg)."""
    return "; ".join(f"{s[:2]}: {1000 * surface_distance(p):+.2f} mm, z {1000 * p[2]:+.1f} "
                     f"mm, {np.degrees(np.arctan2(p[1], p[0])):+.1f} deg"
                     for s, p in tips.items())


def _contacts(contacts: list[dict]) -> str:
    parts = []
    for c in contacts:
        other = c["geom2"] if c["geom1"].startswith("glass") else c["geom1"]
        parts.append(f"{other} {c['normal_force_n']:.2f} N ({1000 * c['penetration_m']:.2f} mm)")
    return "; ".join(parts) or "none"


def comparison_markdown(syn: dict, con: dict, specs: dict[str, Path], cmd: str) -> str:
    lines = ["# Contact-point grasp against the synergy grasp: summary", "",
             f"MuJoCo, physics on. Synergy grasp `{specs['synergy']}` (the spec as written, "
             f"index on), contact grasp `{specs['contact']}`. Written by `{cmd}`.", "",
             "| | synergy grasp | contact grasp |", "|---|---|---|"]

    def row(name, f):
        lines.append(f"| {name} | {f(syn)} | {f(con)} |")

    row("distinct constraints (rows)", lambda r: f"{len(r['rows']['constraints'])} "
        f"({sum(r['rows']['constraints'].values())} rows)")
    row("rows per phase, by priority level", lambda r: "; ".join(
        f"{ph}: " + ", ".join(f"L{lv} {n}" for lv, n in lvs.items())
        for ph, lvs in r["rows"]["per_phase"].items()))
    row("hand joints with constraints of their own (before the lift)",
        lambda r: ", ".join(r["own_constraints"]) or "none")
    row(f"hand joints used (moved > {USED_DEG:g} deg before the lift)",
        lambda r: f"{len(r['used'])}: " + ", ".join(
            f"{j} {r['moved_deg'][j]:.1f}" for j in r["used"]) + " deg")
    row("hand joints when the lift starts [deg]", lambda r: ", ".join(
        f"{j} {v:+.1f}" for j, v in r["hand_at_lift"].items()))
    row("fingertip sites when the lift starts (distance to the glass surface, height and "
        "azimuth in the glass frame)", lambda r: _tips(r.get("tips_at_lift", {})))
    row("fingertip sites at the end (glass lifted)", lambda r: _tips(r["tips_at_end"]))
    row("fingertips against the specified contact points (start of the lift / end)",
        lambda r: "no contact points specified" if "targets" not in r else "; ".join(
            f"{t['site'][:2]}: {t['tips_at_lift']['error_mm']:.2f} / "
            f"{t['tips_at_end']['error_mm']:.2f} mm from the point {1000 * t['depth']:g} mm "
            f"inside (depth reached {t['tips_at_lift']['depth_mm']:+.2f} mm, tangential "
            f"{t['tips_at_lift']['tangential_mm']:.2f} mm)" for t in r["targets"].values()))
    row("MuJoCo contacts of the glass when the lift starts (contact point: height and "
        "azimuth in the glass frame, penetration)", lambda r: "; ".join(
            f"{c['geom']}: z {1000 * c['point'][2]:+.1f} mm, "
            f"{np.degrees(np.arctan2(c['point'][1], c['point'][0])):+.1f} deg, "
            f"{1000 * c['penetration_m']:.2f} mm" for c in r.get("contacts_at_lift", []))
        or "none")
    row("MuJoCo contact points against the specified ones (distance)",
        lambda r: "no contact points specified" if "targets" not in r else "; ".join(
            f"{t['site'][:2]}: {t['contact_mm']:.2f} mm" for t in r["targets"].values()))
    row("MuJoCo contacts of the glass at the end (normal force, penetration)",
        lambda r: _contacts(r["final_contacts"]))
    row("glass moved before the lift", lambda r: f"{r['glass_moved_before_lift_mm']:.2f} mm")
    row("lift: glass raised / drift in the hand (last 2 s) / tilt at the end",
        lambda r: f"{r['lift_cm']:.2f} cm / {r['held_drift_mm']:.2f} mm / "
        f"{r['tilt_end_deg']:.2f} deg")
    row(f"lift succeeds (>= {100 * LIFT_MIN:g} cm, drift < {1000 * HELD_MAX:g} mm)",
        lambda r: "**yes**" if r["lift_ok"] else "**no**")
    row("phase starts [s]", lambda r: ", ".join(f"{k} {v:.2f}" for k, v in
                                               r["phase_start"].items()))
    row("controller status counts", lambda r: ", ".join(f"{k} {v}" for k, v in
                                                        r["status_counts"].items()))
    row("joint-limit violations", lambda r: str(r["limit_violations"]))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m scenarios.contacts",
                                 description="The grasp by contact points (paper Sec. "
                                             "III-A) and the synergy grasp, both in MuJoCo "
                                             "with physics on, compared.")
    ap.add_argument("--out", default="out/contacts", help="output folder")
    ap.add_argument("--skip-runs", action="store_true",
                    help="do not simulate: redo figures and summary from existing runs")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--doc", action="store_true",
                    help="copy the figures to docs/figures/contacts/")
    args = ap.parse_args(argv)
    from itasc_dsl.pipeline import check_file
    from itasc_dsl.sim.loop import run_spec
    from scenarios import contact_figures as plots

    out = Path(args.out)
    t0 = time.perf_counter()
    specs = {"contact": default_spec(CONTACT_SPEC, "examples/specs"),
             "synergy": default_spec(SYNERGY_SPEC)}
    dirs = {k: out / k for k in specs}
    if not args.skip_runs:
        for k, spec in specs.items():
            print(f"contacts: {k} grasp ({spec})", file=sys.stderr)
            res = run_spec(spec, dirs[k], progress=not args.no_progress)
            print(f"contacts:   {res}", file=sys.stderr)
    program, _ = check_file(specs["contact"])
    targets = contact_targets(program, "hold")
    syn, con = measure(dirs["synergy"]), measure(dirs["contact"], targets)
    figs = [plots.contact_depths(trace_of(dirs["contact"]), targets, out / "contact_depths.png"),
            plots.contact_hands({"synergy": trace_of(dirs["synergy"]),
                                 "contact": trace_of(dirs["contact"])},
                                out / "contact_hands.png")]
    try:
        figs.append(plots.contact_grasps({k: load_state(d / "run.json") for k, d in
                                          dirs.items()}, out / "contact_grasps.png"))
    except Exception as e:  # noqa: BLE001 - no GL: the numbers and plots still count
        print(f"contacts: no renders ({type(e).__name__}: {e})", file=sys.stderr)
    cmd = f"python -m scenarios.contacts --out {out}"
    text = comparison_markdown(syn, con, specs, cmd)
    text += "\n## Figures\n\n" + "\n".join(f"- `{f.name}`" for f in figs) + "\n"
    (out / "summary.md").write_text(text, encoding="utf-8")
    print(text)
    if args.doc:
        dest = ROOT / "docs" / "figures" / "contacts"
        dest.mkdir(parents=True, exist_ok=True)
        for f in figs:
            shutil.copy(f, dest / f.name)
    print(f"contacts: wrote {out} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
