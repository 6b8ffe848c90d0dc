"""Claim 2, mapped: where on the table the index drives h to the lower limit, and where
to the upper (docs/scenario.md, "Claim 2, mapped").

    python -m scenarios.claim2_map --out out/claim2_map          # ~25 min on one core
    python -m scenarios.claim2_map --out out/claim2_map --doc    # and copy the CSV and
                                                                 # the figures to docs/

The paper (Sec. V-D, Fig. 6b): h comes down to the band in both runs; without the index
(run B) the motion along the glass axis stops at the limit it meets, with it (run A) the
hand goes on to the lower limit h = -0.1 m. The paper gives neither the glass pose nor
the robot's start, so this computes, with the ideal kinematic simulation
(``itasc_dsl.sim.kinematic``; cheap, and what the paper simulates), the end of both
runs' approach for

- glass positions (x, y) on a grid over the table (``XS`` x ``YS``), standing upright;
- three table heights: the glass centre 0.15 m above the robot base (the reference
  scene: the table top level with the base), 0.30 m and 0.45 m (the table top 15 and
  30 cm above the base, i.e. the robot mounted lower);
- three initial arm poses (``POSES``): the spec's own (the same joint angles for every
  glass), and the hand placed relative to the glass as the spec's start places it
  relative to the default glass (0.21 m from its axis, 0.34 m above its centre, palm
  level) by inverse kinematics, once from the spec's arm configuration and once with
  the elbow swivelled (a different point of the arm's self-motion).

The spec, its index, gains and constraints are ``specs/pinch_grasp.itasc`` as written:
only the glass pose (a runtime parameter) and the initial configuration change. The
MuJoCo scene serves only the inverse kinematics (the kinematic runs have no contacts: an
arm passing through the table is not noticed here).

Writes ``claim2_map.csv`` (one row per glass position, height and pose),
``claim2_map.png`` (the map: run A's end of the approach, lower / upper limit / inside),
``claim2_height.png`` (run A's h against the table height at the default glass position)
and ``claim2_height.csv``.
"""

from __future__ import annotations

import argparse
import csv
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from scenarios.common import ROOT, default_spec

SPEC = "pinch_grasp.itasc"
XS = np.round(np.arange(0.30, 0.8001, 0.05), 3)  # glass centre x [m], robot base at 0
YS = np.round(np.arange(-0.50, 0.5001, 0.05), 3)
HEIGHTS = (0.15, 0.30, 0.45)  # glass centre z [m] above the robot base
POSES = ("spec", "relative", "swivelled")
SWIVEL_DEG = 40.0  # the swivelled pose's preferred arm_j3, relative to the spec's
RELATIVE_ABOVE = 0.20  # the relative starts: pinch point this far above the glass centre
HEIGHT_SWEEP = np.round(np.arange(0.05, 0.6501, 0.05), 3)  # claim2_height.png
DEFAULT_GLASS = (0.55, 0.20, 0.15)  # the spec's default glass pose (its centre)
LIMIT_TOL = 0.005  # "at a limit" = within 5 mm of it (as scenarios/paper.py)
BAND = (-0.1, 0.1)
CSV_FIELDS = ("height", "pose", "x", "y", "h_start", "h_a", "h_a_close", "h_b", "r_a",
              "class_a", "class_b", "fig6b", "iz_a", "iz_b")


@dataclass(frozen=True)
class MapPoint:
    """One glass position, table height and initial pose: where both runs end."""

    height: float  # glass centre z [m]
    pose: str
    x: float
    y: float
    h_start: float  # h at t = 0 [m] (nan: no start, the IK failed)
    h_a: float  # run A's h at the end of the approach [m]
    h_a_close: float  # run A's h at the end of `close` (the index acts 10 s longer)
    h_b: float  # run B's h at the end of the approach
    r_a: float  # run A's r at the end of the approach [m]
    class_a: str  # lower / upper / inside / outside / not reached / no start
    class_b: str
    fig6b: bool  # the paper's Fig. 6b: starts above the band, A lower, B upper
    iz_a: float
    iz_b: float


def classify(h: float, band=BAND, tol: float = LIMIT_TOL) -> str:
    """Where ``h`` [m] is in the band: "lower" / "upper" (within ``tol`` of a limit),
    "inside", "outside", or "not reached" (nan)."""
    if not np.isfinite(h):
        return "not reached"
    lo, hi = band
    if abs(h - lo) <= tol:
        return "lower"
    if abs(h - hi) <= tol:
        return "upper"
    return "inside" if lo < h < hi else "outside"


def is_fig6b(h_start: float, class_a: str, class_b: str, band=BAND) -> bool:
    """The paper's Fig. 6b: h starts above the band, run B ends at the upper limit (the
    one it meets), run A at the lower."""
    return bool(h_start > band[1] and class_a == "lower" and class_b == "upper")


# ---- the runs --------------------------------------------------------------------------


def build_controllers(build_root: Path, spec=None) -> dict:
    """Compile the spec with and without the index into ``build_root/{with,without}``
    (reused if built there already); returns {"with": ctl, "without": ctl}."""
    from itasc_dsl.pipeline import Pipeline
    from itasc_dsl.runtime import load_controller

    spec = Path(spec) if spec else default_spec(SPEC)
    ctls = {}
    for key, overrides in (("with", {}), ("without", {"manipulability": "off"})):
        d = build_root / key
        if not list(d.glob("*.yaml")):
            Pipeline(overrides).compile_file(spec, d)
        ctls[key] = load_controller(d)
    return ctls


def map_point(ctls: dict, x: float, y: float, z: float, q0, *, pose: str = "",
              rate_hz: float = 1000.0) -> MapPoint:
    """Both runs from ``q0`` (None: no start) with the glass upright at (x, y, z)."""
    from itasc_dsl.sim.kinematic import integrate

    nan = float("nan")
    if q0 is None:
        return MapPoint(z, pose, x, y, nan, nan, nan, nan, nan, "no start", "no start",
                        False, nan, nan)
    p = {"glass.pose": [x, y, z, 1.0, 0.0, 0.0, 0.0]}
    # A: through `close` (the index stays active there); B: the approach only
    ka = integrate(ctls["with"], q0=q0, params=p, rate_hz=rate_hz, until_phase="hold",
                   duration=30.0)
    kb = integrate(ctls["without"], q0=q0, params=p, rate_hz=rate_hz, until_phase="close",
                   duration=30.0)

    # the approach ends by `r < 1 mm and elapsed > 8 s`: never, if the glass is out of
    # reach (the run then stops at its 30 s cap, still in the approach)
    reached_a = ka.rows("close").size > 0
    ia = ka.rows("approach")[-1] if reached_a else None
    ic = ka.rows("close")[-1] if reached_a else None
    ib = kb.rows("approach")[-1] if kb.t[-1] < 30.0 - 1e-6 else None
    h_a = float(ka.column("grasp.h")[ia]) if ia is not None else nan
    h_b = float(kb.column("grasp.h")[ib]) if ib is not None else nan
    ca, cb = classify(h_a), classify(h_b)
    h0 = float(ka.column("grasp.h")[0])
    return MapPoint(
        height=z, pose=pose, x=x, y=y, h_start=h0, h_a=h_a,
        h_a_close=float(ka.column("grasp.h")[ic]) if ic is not None else nan, h_b=h_b,
        r_a=float(ka.column("grasp.r")[ia]) if ia is not None else nan,
        class_a=ca, class_b=cb, fig6b=is_fig6b(h0, ca, cb),
        iz_a=float(ka.column("i_z")[ia]) if ia is not None else nan,
        iz_b=float(kb.column("i_z")[ib]) if ib is not None else nan)


# ---- initial poses (inverse kinematics in MuJoCo) --------------------------------------


class StartPoses:
    """Initial configurations: the spec's (the same joint angles for every glass), or the
    hand placed relative to the glass (``relative``: the orientation of the spec's start,
    hand level and fingers open, offset from the glass axis as the spec's start is from
    the default glass, 0.21 m along -y, but ``RELATIVE_ABOVE`` above its centre, so that
    h starts above the band and the hand is in reach on the raised tables) by damped
    least squares on the pinch site's pose, with a null-space pull towards a preferred
    arm posture: the spec's (``relative``), and the same with arm_j3 ``SWIVEL_DEG``
    further (``swivelled``: another elbow position of the same hand pose)."""

    def __init__(self, ctl, scene: Path):
        import mujoco

        self.mj = mujoco
        self.model = mujoco.MjModel.from_xml_path(str(scene))
        self.data = mujoco.MjData(self.model)
        self.joints = list(ctl.joint_names)
        self.q_spec = np.array(ctl.manifest["extra"]["initial_configuration"], dtype=float)
        m = self.model
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in self.joints]
        self.qadr = np.array([m.jnt_qposadr[j] for j in jid])
        self.dof = np.array([m.jnt_dofadr[j] for j in jid])
        self.lo = np.array([m.jnt_range[j][0] for j in jid])
        self.hi = np.array([m.jnt_range[j][1] for j in jid])
        self.site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "pinch")
        self.arm = np.array([i for i, j in enumerate(self.joints) if j.startswith("arm_")])
        p, self.R = self.pinch(self.q_spec)  # the spec's start: hand level, along +y
        self.offset = p - np.array(DEFAULT_GLASS)  # (3,) its offset from the glass centre

    def pinch(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and orientation (3, 3) of the pinch site at ``q`` (NQ,)."""
        self.data.qpos[self.qadr] = q
        self.mj.mj_kinematics(self.model, self.data)
        self.mj.mj_comPos(self.model, self.data)  # cdof: what mj_jacSite needs
        return (self.data.site_xpos[self.site].copy(),
                self.data.site_xmat[self.site].reshape(3, 3).copy())

    def start(self, pose: str, glass, seed=None) -> np.ndarray | None:
        """The initial configuration (NQ,) of ``pose`` for the glass centre ``glass``
        (3,) m, or None where the inverse kinematics finds none within the limits;
        ``seed`` (NQ,): where the iteration starts (default: the preferred posture)."""
        if pose == "spec":
            return self.q_spec.copy()
        g = np.asarray(glass, float)
        p_goal = g + np.array([self.offset[0], self.offset[1], RELATIVE_ABOVE])
        pref = self.q_spec.copy()
        if pose == "swivelled":
            pref[self.joints.index("arm_j3")] += np.radians(SWIVEL_DEG)
        return self.ik(p_goal, self.R, pref, seed)

    def ik(self, p_goal, R_goal, pref, seed=None, iters: int = 500, tol: float = 1e-5):
        """Arm joints putting the pinch site at ``p_goal`` (3,) with orientation
        ``R_goal`` (3, 3) to ``tol`` (m and rad), from ``seed`` (default ``pref``, NQ,)
        and pulled towards ``pref`` in the null space; None unless it converges within
        the joint limits."""
        q = (pref if seed is None else np.asarray(seed, float)).copy()
        arm = self.arm
        jp = np.zeros((3, self.model.nv))
        jr = np.zeros((3, self.model.nv))
        for _ in range(iters):
            p, R = self.pinch(q)
            e = np.concatenate([p_goal - p, 0.5 * sum(np.cross(R[:, k], R_goal[:, k])
                                                      for k in range(3))])  # (6,) world
            if np.linalg.norm(e) < tol:
                inside = np.all(q >= self.lo) and np.all(q <= self.hi)
                return q if inside else None
            self.mj.mj_jacSite(self.model, self.data, jp, jr, self.site)
            J = np.vstack([jp, jr])[:, self.dof[arm]]  # (6, 7)
            Jp = J.T @ np.linalg.inv(J @ J.T + 1e-6 * np.eye(6))
            dq = Jp @ e + 0.2 * (np.eye(len(arm)) - Jp @ J) @ (pref[arm] - q[arm])
            n = np.linalg.norm(dq)
            q[arm] = np.clip(q[arm] + dq * min(1.0, 0.2 / n) if n > 0 else q[arm],
                             self.lo[arm], self.hi[arm])
        return None


# ---- the map ---------------------------------------------------------------------------


def compute_map(ctls: dict, starts: StartPoses, *, heights=HEIGHTS, poses=POSES, xs=XS,
                ys=YS, rate_hz: float = 1000.0, progress: bool = True) -> list[MapPoint]:
    """Every (height, pose, x, y) of the grid. The inverse kinematics of a point starts
    from the nearest point already solved at the same height and pose (a continuation
    from the default glass position outwards), so that one elbow branch is followed."""
    points = []
    total = len(heights) * len(poses) * len(xs) * len(ys)
    t0 = time.perf_counter()
    order = sorted(((float(x), float(y)) for x in xs for y in ys),
                   key=lambda g: np.hypot(g[0] - DEFAULT_GLASS[0], g[1] - DEFAULT_GLASS[1]))
    for z in heights:
        for pose in poses:
            solved: dict[tuple[float, float], np.ndarray] = {}
            for x, y in order:
                seed = None
                if solved:
                    near = min(solved, key=lambda g: np.hypot(g[0] - x, g[1] - y))
                    seed = solved[near]
                q0 = starts.start(pose, (x, y, z), seed)
                if q0 is not None:
                    solved[(x, y)] = q0
                points.append(map_point(ctls, x, y, float(z), q0, pose=pose,
                                        rate_hz=rate_hz))
                if progress and len(points) % 25 == 0:
                    print(f"claim2_map: {len(points)}/{total} points, "
                          f"{time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return sorted(points, key=lambda p: (p.height, POSES.index(p.pose) if p.pose in POSES
                                         else 99, p.x, p.y))


def write_csv(points: list[MapPoint], path: Path) -> Path:
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        w.writeheader()
        for pt in points:
            row = asdict(pt)
            w.writerow({k: (f"{v:.5f}" if isinstance(v, float) else v) for k, v in row.items()})
    return path


def read_csv(path: Path) -> list[MapPoint]:
    out = []
    with open(path, newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            vals = {}
            for k in CSV_FIELDS:
                v = row[k]
                vals[k] = (v == "True" if k == "fig6b" else v if k in ("pose", "class_a",
                                                                       "class_b")
                           else float(v))
            out.append(MapPoint(**vals))
    return out


def counts(points: list[MapPoint]) -> dict:
    """{(height, pose): {class: n, ..., "fig6b": n}} over the reached points."""
    out: dict = {}
    for pt in points:
        c = out.setdefault((pt.height, pt.pose), {})
        c[pt.class_a] = c.get(pt.class_a, 0) + 1
        c["fig6b"] = c.get("fig6b", 0) + int(pt.fig6b)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m scenarios.claim2_map",
                                 description="Where does the manipulability index drive h? "
                                             "Kinematic runs over glass positions, table "
                                             "heights and initial poses.")
    ap.add_argument("--out", default="out/claim2_map", help="output folder")
    ap.add_argument("--doc", action="store_true",
                    help="copy the CSVs and figures to docs/ and docs/figures/")
    ap.add_argument("--replot", action="store_true",
                    help="redraw the figures from the CSVs in --out (no runs)")
    ap.add_argument("--step", type=float, default=0.05, help="grid step [m] (default 0.05)")
    args = ap.parse_args(argv)
    if args.step <= 0:
        print(f"claim2_map: error: --step must be > 0, got {args.step:g}", file=sys.stderr)
        return 2
    from scenarios import map_figures

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    if not args.replot:
        ctls = build_controllers(out / "build")
        starts = StartPoses(ctls["with"], ROOT / "specs" / "models" / "pinch_scene.xml")
        xs = np.round(np.arange(XS[0], XS[-1] + 1e-9, args.step), 3)
        ys = np.round(np.arange(YS[0], YS[-1] + 1e-9, args.step), 3)
        sweep = [map_point(ctls, DEFAULT_GLASS[0], DEFAULT_GLASS[1], float(z),
                           starts.start("relative", (DEFAULT_GLASS[0], DEFAULT_GLASS[1], z)),
                           pose="relative") for z in HEIGHT_SWEEP]
        write_csv(sweep, out / "claim2_height.csv")
        write_csv(compute_map(ctls, starts, xs=xs, ys=ys), out / "claim2_map.csv")
    points = read_csv(out / "claim2_map.csv")
    sweep = read_csv(out / "claim2_height.csv")
    figs = [map_figures.claim2_map(points, out / "claim2_map.png"),
            map_figures.claim2_height(sweep, out / "claim2_height.png")]
    for (z, pose), c in sorted(counts(points).items()):
        print(f"height {z:.2f} m, pose {pose}: " + ", ".join(f"{k} {v}" for k, v in
                                                            sorted(c.items())))
    if args.doc:
        for name in ("claim2_map.csv", "claim2_height.csv"):
            shutil.copy(out / name, ROOT / "docs" / name)
        for f in figs:
            shutil.copy(f, ROOT / "docs" / "figures" / f.name)
    print(f"claim2_map: wrote {out} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
