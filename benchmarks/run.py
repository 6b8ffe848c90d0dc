"""itasc-dsl benchmarks (issue 6): step latency, side by side with mink, compile time,
scaling, no allocation.  ``make bench`` runs it; writes benchmarks/results.{md,json} and
benchmarks/scaling.png.  Build products go to benchmarks/work/ (git-ignored).

    python benchmarks/run.py [--quick] [--no-scaling] [--steps N]

C timings are pinned to one core with ``taskset -c 1`` when that is available.  The
machine is shared and noisy: compare the ratios of one run, not absolute numbers across
runs.  docs/benchmarks.md explains every measurement and the mink mapping.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
WORK = HERE / "work"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

import make_models  # noqa: E402
import make_specs as ms  # noqa: E402

DT = 1e-3  # control period of every closed loop (s)
MINK_VERSION = "1.3.0"
#: mink's LM damping = the level's mu (our EPS, since the spec sets no damping)
MINK_DAMPING = 1e-6


def log(msg: str) -> None:
    print(f"[bench] {msg}", flush=True)


# ---- setup ---------------------------------------------------------------------------------


def ensure_mink() -> str | None:
    try:
        import mink  # noqa: F401
    except ImportError:
        log(f"mink missing: pip install mink=={MINK_VERSION}")
        r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet",
                            f"mink=={MINK_VERSION}"], capture_output=True, text=True)
        if r.returncode != 0:
            log("could not install mink; the mink column is skipped:\n" + r.stderr[-2000:])
            return None
    import mink

    return getattr(mink, "__version__", MINK_VERSION)


def taskset_prefix() -> list[str]:
    if shutil.which("taskset") and (os.cpu_count() or 1) >= 2:
        return ["taskset", "-c", "1"]
    return []


# ---- compile (timed by stage) ------------------------------------------------------------


def compile_timed(spec: Path, out_dir: Path, overrides: dict[str, str] | None = None) -> dict:
    """Run the pipeline stage by stage; returns the timings (s) and the build's files."""
    from itasc_dsl import pipeline
    from itasc_dsl.backend import build, emit
    from itasc_dsl.symbolic import lower
    from itasc_dsl.symbolic import synthesis as controller

    t0 = time.perf_counter()
    program, _warn = pipeline.check_file(spec, overrides)
    t1 = time.perf_counter()
    problem = lower.lower(program)
    t2 = time.perf_counter()
    syn = controller.synthesize(problem)
    t3 = time.perf_counter()
    sources = emit.emit(syn)
    c_file, _h, _m = build.write_sources(sources, out_dir)
    t4 = time.perf_counter()
    lib = out_dir / f"lib{problem.name}.so"
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    build.compile_c(c_file, lib)
    t5 = time.perf_counter()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {
        "name": problem.name, "dir": str(Path(out_dir).relative_to(ROOT)), "nq": syn.nq,
        "nr": syn.nr,
        "levels": len(syn.levels),
        "front_end_s": t1 - t0, "lower_s": t2 - t1, "synthesize_s": t3 - t2,
        "symbolic_s": t3 - t1, "emit_s": t4 - t3, "gcc_s": t5 - t4, "total_s": t5 - t0,
        # CPU time of the C compiler: what the wall time would be on an idle machine
        "gcc_cpu_s": (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime),
        "c_bytes": c_file.stat().st_size, "so_bytes": lib.stat().st_size,
        "data_ops": int(syn.data.n_instructions()),
    }


def manifest(build_dir: Path) -> dict:
    import yaml

    (m,) = sorted(build_dir.glob("*.yaml"))
    with open(m, encoding="utf-8") as f:
        return yaml.safe_load(f)


# ---- C harness ---------------------------------------------------------------------------


def build_harness(build_dir: Path, name: str) -> Path:
    exe = build_dir / "harness"
    cmd = ["gcc", "-std=c99", "-O2", "-Wall", f"-DCTL_HEADER=\"{name}.h\"", f"-DCTL_NAME={name}",
           f"-DCTL_UNAME={name.upper()}", "-I", str(build_dir), str(HERE / "harness.c"),
           "-L", str(build_dir), f"-l{name}", f"-Wl,-rpath,{build_dir}", "-lm", "-ldl",
           "-o", str(exe)]
    subprocess.run(cmd, check=True)
    return exe


def build_malloc_counter() -> Path:
    so = WORK / "malloc_count.so"
    subprocess.run(["gcc", "-O2", "-shared", "-fPIC", str(HERE / "malloc_count.c"), "-o",
                    str(so), "-ldl"], check=True)
    return so


def run_harness(build_dir: Path, mode: str, steps: int, warmup: int,
                q0=None, preload: Path | None = None, p=None) -> dict:
    man = manifest(build_dir)
    name = man["name"]
    exe = build_dir / "harness"
    if not exe.exists():
        build_harness(build_dir, name)
    q0 = man["extra"]["initial_configuration"] if q0 is None else list(q0)
    p = (man.get("parameter_defaults") or []) if p is None else list(p)
    trace = build_dir / f"trace_{mode}.txt"
    cmd = taskset_prefix() + [str(exe), mode, str(steps), str(warmup), repr(DT), str(trace)]
    cmd += [repr(float(v)) for v in q0] + [repr(float(v)) for v in p]
    env = dict(os.environ)
    if preload:
        env["LD_PRELOAD"] = str(preload)
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    out = json.loads(r.stdout.strip().splitlines()[-1])
    data = np.loadtxt(trace, dtype=np.int64, ndmin=2)
    step_us = data[:, 0] / 1e3
    out.update(stats(step_us))
    if mode == "data":
        out["data"] = stats(data[:, 1] / 1e3)
    out["phases"] = {}
    for ph in np.unique(data[:, 2]):
        sel = data[:, 2] == ph
        out["phases"][man["phases"][int(ph)]["name"]] = stats(step_us[sel])
    return out


def stats(us: np.ndarray) -> dict:
    us = np.asarray(us, dtype=float)
    return {"n": int(us.size), "p50_us": float(np.percentile(us, 50)),
            "p99_us": float(np.percentile(us, 99)), "p999_us": float(np.percentile(us, 99.9)),
            "max_us": float(us.max()),
            "mean_us": float(us.mean()), "min_us": float(us.min())}


# ---- the common problem in Python: mink, CasADi, Pinocchio + qpsolvers -------------------


class Common:
    """The common problem's pieces shared by every Python implementation.

    Every implementation is a factory returning ``f(q, p) -> qdot`` with ``p`` the target
    pose ``[x, y, z, qw, qx, qy, qz]`` (the spec's runtime parameter); each keeps its own
    state (its closed loop, mink's Configuration).
    """

    def __init__(self, build_dir: Path):
        self.build_dir = build_dir
        self.man = manifest(build_dir)
        self.q0 = np.array(ms.ARM_Q0)
        self.p0 = np.array(self.man["parameter_defaults"], dtype=float)  # the goal pose
        lim = {d["joint"]: d for d in self.man["extra"]["joint_limits"]}
        self.lower = np.array([lim[j]["lower"] for j in ms.ARM_JOINTS])
        self.upper = np.array([lim[j]["upper"] for j in ms.ARM_JOINTS])
        self.vmax = np.array([lim[j]["velocity"] for j in ms.ARM_JOINTS])
        self.xml = HERE / "models" / "lwr_arm.xml"

    def qdot_lo(self, q) -> np.ndarray:
        """Hard lower bound of qdot at q: velocity limit and K_lim (q_min - q)."""
        return np.maximum(-self.vmax, ms.K_LIMIT * (self.lower - np.asarray(q)))

    def qdot_hi(self, q) -> np.ndarray:
        return np.minimum(self.vmax, ms.K_LIMIT * (self.upper - np.asarray(q)))

    def pose_at(self, q) -> np.ndarray:
        """The flange pose at q as a target p (frame error exactly 0 there)."""
        pos, quat = ms.site_pose(self.xml, "flange", q)
        return np.concatenate([pos, quat / np.linalg.norm(quat)])

    # -- implementations

    def generated_python(self):
        """The generated controller through its Python binding (ctypes)."""
        import itasc_dsl

        ctl = itasc_dsl.load_controller(self.build_dir)
        clock = [0.0]

        def f(q, p):
            clock[0] += DT
            return ctl.step(q, clock[0], p).qdot

        return f

    def mink(self):
        """mink.solve_ik with daqp: FrameTask + PostureTask, ConfigurationLimit +
        VelocityLimit, with the spec's weights (cost = sqrt(weight)), gains (gain = K dt)
        and damping (mink's LM damping = our EPS)."""
        import mink
        import mujoco

        model = mujoco.MjModel.from_xml_path(str(self.xml))
        conf = mink.Configuration(model)
        frame = mink.FrameTask("flange", "site", position_cost=np.sqrt(ms.W_POSITION),
                               orientation_cost=np.sqrt(ms.W_ORIENTATION),
                               gain=ms.K_FRAME * DT, lm_damping=0.0)
        posture = mink.PostureTask(model, cost=np.sqrt(ms.W_POSTURE), gain=ms.K_POSTURE * DT,
                                   lm_damping=0.0)
        posture.set_target(self.q0)
        limits = [mink.ConfigurationLimit(model, gain=ms.K_LIMIT * DT),
                  mink.VelocityLimit(model, dict(zip(ms.ARM_JOINTS, self.vmax, strict=True)))]
        tasks = [frame, posture]
        last = [None]

        def set_target(p):
            if last[0] is None or not np.array_equal(last[0], p):
                frame.set_target(mink.SE3(np.concatenate([p[3:7], p[:3]])))
                last[0] = np.array(p)

        def f(q, p):
            set_target(p)
            conf.update(q)
            return mink.solve_ik(conf, tasks, DT, "daqp", damping=MINK_DAMPING,
                                 limits=limits)

        def solve_only():  # after conf.update(q): solve_ik alone (the peers.md figure)
            return mink.solve_ik(conf, tasks, DT, "daqp", damping=MINK_DAMPING, limits=limits)

        f.conf = conf
        f.set_target = set_target
        f.solve_only = solve_only
        return f

    def casadi_step(self):
        """The step as one CasADi function evaluated from Python: our QP data function
        (the same SX graph the C is generated from) and the level's QP through CasADi's
        DAQP interface (``ca.conic``), in mink's form (H = A' W A + mu I, box bounds).
        With one priority level and every row pinned by it, that is the whole cascade."""
        import casadi as ca

        syn = self._synthesis()
        rows = list(syn.phase_rows[0][0])
        n = syn.nq
        mu = syn.level_eps(0, 0)
        qm, pm = ca.MX.sym("q", n), ca.MX.sym("p", syn.np_)
        at, lb, _ub, w, lo, hi, _y, _c = syn.data(qm, pm, 0.0)
        a = at[:, rows].T
        wa = a * ca.repmat(w[rows], 1, n)
        h = ca.mtimes(a.T, wa) + mu * ca.MX.eye(n)
        g = -ca.mtimes(wa.T, lb[rows])
        solver = ca.conic("common_qp", "daqp", {"h": ca.Sparsity.dense(n, n),
                                                "a": ca.Sparsity(0, n)},
                          {"error_on_fail": False, "daqp": {"primal_tol": 1e-9}})
        sol = solver(h=h, g=g, lbx=lo, ubx=hi, a=ca.MX(0, n), lba=ca.MX(0, 1),
                     uba=ca.MX(0, 1))
        fn = ca.Function("common_step", [qm, pm], [sol["x"]])

        def f(q, p):
            return np.array(fn(q, p)).ravel()

        return f

    def casadi_data_qpsolvers(self):
        """Our QP data function evaluated by CasADi from Python, the QP through qpsolvers."""
        import qpsolvers

        syn = self._synthesis()
        data = syn.data
        rows = list(syn.phase_rows[0][0])
        mu = syn.level_eps(0, 0)
        n = syn.nq

        def f(q, p):
            at, lb, _ub, w, lo, hi, _y, _c = data(q, p, 0.0)
            a = np.array(at)[:, rows].T
            b = np.array(lb).ravel()[rows]
            wv = np.array(w).ravel()[rows]
            h = a.T @ (wv[:, None] * a) + mu * np.eye(n)
            c = -a.T @ (wv * b)
            return qpsolvers.solve_qp(h, c, lb=np.array(lo).ravel(), ub=np.array(hi).ravel(),
                                      solver="daqp")

        return f

    def pinocchio_qpsolvers(self):
        """Plain Python: Pinocchio FK + Jacobian, the cartesian chain's coordinates (Euler
        x-y-z of goal -> flange) and their Jacobian written by hand, one QP through
        qpsolvers + daqp."""
        import pinocchio as pin
        import qpsolvers

        model = pin.buildModelFromMJCF(str(self.xml))
        data = model.createData()
        fid = model.getFrameId("flange")
        wt = np.array([ms.W_POSITION] * 3 + [ms.W_ORIENTATION] * 3 + [ms.W_POSTURE] * 7)
        n = 7
        eye = np.eye(n)

        def f(q, p):
            pg = np.asarray(p[:3])
            qw, qx, qy, qz = np.asarray(p[3:7]) / np.linalg.norm(p[3:7])
            rg = pin.Quaternion(qw, qx, qy, qz).toRotationMatrix()
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            j6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            pose = data.oMf[fid]
            r = rg.T @ pose.rotation
            x = rg.T @ (pose.translation - pg)
            # R = Rx(a) Ry(b) Rz(c): intrinsic x-y-z
            b = np.arcsin(np.clip(r[0, 2], -1, 1))
            a = np.arctan2(-r[1, 2], r[2, 2])
            c = np.arctan2(-r[0, 1], r[0, 0])
            ca_, sa = np.cos(a), np.sin(a)
            cb = np.cos(b)
            sb = np.sin(b)
            # omega (goal frame) = E [a', b', c']
            e = np.array([[1, 0, sb], [0, ca_, -sa * cb], [0, sa, ca_ * cb]])
            jx = rg.T @ j6[:3]
            jr = np.linalg.solve(e, rg.T @ j6[3:])
            a_all = np.vstack([jx, jr, eye])
            bvec = np.concatenate([-ms.K_FRAME * x, -ms.K_FRAME * np.array([a, b, c]),
                                   ms.K_POSTURE * (self.q0 - q)])
            h = a_all.T @ (wt[:, None] * a_all) + 1e-6 * eye
            g = -a_all.T @ (wt * bvec)
            return qpsolvers.solve_qp(h, g, lb=self.qdot_lo(q), ub=self.qdot_hi(q),
                                      solver="daqp")

        return f

    def _synthesis(self):
        if not hasattr(self, "_syn"):
            from itasc_dsl import pipeline
            from itasc_dsl.symbolic import lower
            from itasc_dsl.symbolic import synthesis as controller

            program, _ = pipeline.check_file(HERE / "specs" / "common_arm.itasc")
            self._syn = controller.synthesize(lower.lower(program))
        return self._syn


def time_loop(f, q0, p, steps: int, warmup: int) -> tuple[dict, np.ndarray]:
    """Closed loop q += dt f(q, p); wall time of every call of f."""
    q = np.array(q0, dtype=float)
    times = np.empty(steps)
    for k in range(warmup + steps):
        t0 = time.perf_counter_ns()
        v = f(q, p)
        t1 = time.perf_counter_ns()
        if k >= warmup:
            times[k - warmup] = (t1 - t0) / 1e3
        q = q + DT * np.asarray(v)
    return stats(times), q


def agreement_points(c: Common) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(label, q, target p) of the agreement table.

    On target (p = the flange pose at q, so the frame error is exactly 0 and mink's
    SE(3)-log error and our Euler-angle chain coordinates coincide, with their
    Jacobians): the goal configuration, three other configurations, and one where a
    joint's position limit binds.  Off target (p = the goal, q at a distance eps from
    the goal configuration): the two frame-error definitions part to first order in the
    error, which shows in mink's column only.
    """
    rng = np.random.default_rng(6)
    q_goal = np.array(ms.ARM_Q0) + np.array(ms.ARM_GOAL_DQ)
    pts = [("on target: goal configuration", q_goal, c.pose_at(q_goal))]
    for k in range(3):
        q = c.q0 + rng.uniform(-0.6, 0.6, 7)
        pts.append((f"on target: random configuration {k + 1}", q, c.pose_at(q)))
    # a joint close to its position limit, moving towards it: at q_goal, the joint the
    # posture term moves fastest is put where K_lim (limit - q) is 30 % of that speed
    v = c_qdot(c.build_dir, q_goal, c.pose_at(q_goal))
    j = int(np.argmax(np.abs(v)))
    q = q_goal.copy()
    q[j] = (c.upper[j] if v[j] > 0 else c.lower[j]) - 0.3 * v[j] / ms.K_LIMIT
    pts.append((f"on target: joint {j + 1} near its position limit", q, c.pose_at(q)))
    d = np.array([0.6, -0.3, 0.5, 0.2, -0.7, 0.4, 0.3])
    d /= np.linalg.norm(d)
    for eps in (1e-3, 1e-2, 1e-1):
        pts.append((f"off target: eps = {eps:g} rad", q_goal + eps * d, c.p0))
    return pts


def frame_error(c: Common, q, p) -> dict:
    """Distance (m) and angle (rad) of the flange from the target p at q."""
    pos, quat = ms.site_pose(c.xml, "flange", q)
    quat = quat / np.linalg.norm(quat)
    pq = np.asarray(p[3:7]) / np.linalg.norm(p[3:7])
    ang = 2 * np.arccos(min(1.0, abs(float(quat @ pq))))
    return {"position_error_m": float(np.linalg.norm(pos - p[:3])), "angle_error_rad": ang}


def c_qdot(build_dir: Path, q, p=None) -> np.ndarray:
    """qdot of the generated C controller (the harness, one step from a fresh init)."""
    out = run_harness(build_dir, "step", 1, 0, q0=q, p=p)
    return np.array(out["qdot0"])


# ---- sections ----------------------------------------------------------------------------


def section_compile(specs_dir: Path, quick: bool) -> tuple[list[dict], dict]:
    rows = []
    builds = {}
    for spec in sorted(specs_dir.glob("*.itasc")):
        variants = [(spec.stem, None)]
        if spec.stem == "pinch_grasp":
            variants.append(("pinch_grasp_nomanip", {"manipulability": "off"}))
        for label, ov in variants:
            log(f"compile {spec.name} {ov or ''}")
            try:
                r = compile_timed(spec, WORK / label, ov)
            except Exception as e:  # noqa: BLE001 - a spec others are editing; report it
                msg = str(getattr(e, "diagnostics", "") or e)
                log(f"  FAILED: {type(e).__name__}: {msg[:300]}")
                rows.append({"spec": f"specs/{spec.name}", "error": f"{type(e).__name__}: "
                             f"{msg[:300]}"})
                continue
            r["spec"] = f"specs/{spec.name}" + (" --set manipulability=off" if ov else "")
            rows.append(r)
            builds[label] = WORK / label
    # end to end through the CLI for the reference spec (includes Python start-up)
    t0 = time.perf_counter()
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-m", "itasc_dsl.cli", "compile",
                    str(specs_dir / "pinch_grasp.itasc"), "-o", str(WORK / "cli_pinch")],
                   check=True, capture_output=True, cwd=ROOT,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cli = {"command": "itascc compile specs/pinch_grasp.itasc -o DIR",
           "wall_s": time.perf_counter() - t0,
           "cpu_s": (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)}
    return rows, {"cli": cli, "builds": {k: str(v) for k, v in builds.items()}}


def section_reference(builds: dict, steps: int, warmup: int) -> dict:
    res = {}
    for label in ("pinch_grasp", "pinch_grasp_nomanip"):
        d = Path(builds[label])
        build_harness(d, manifest(d)["name"])
        log(f"C step latency {label}")
        res[label] = run_harness(d, "data", steps, warmup)
    return res


def _trace_us(build_dir: Path, mode: str) -> np.ndarray:
    return np.loadtxt(build_dir / f"trace_{mode}.txt", dtype=np.int64, ndmin=2)[:, 0] / 1e3


def section_common(steps_c: int, steps_py: int, warmup: int, rounds: int = 5) -> dict:
    """The common problem, every implementation in the same run, interleaved in
    ``rounds`` rounds (each a closed loop from q0 towards the default target) so that a
    change of the machine's load affects them alike; statistics over all rounds."""
    spec = HERE / "specs" / "common_arm.itasc"
    d = WORK / "common_arm"
    comp = compile_timed(spec, d)
    build_harness(d, "common_arm")
    c = Common(d)
    have_mink = ensure_mink() is not None
    makers = {"generated C, from Python (ctypes binding)": c.generated_python,
              "CasADi step function from Python (data + ca.conic daqp)": c.casadi_step,
              "CasADi data from Python + qpsolvers daqp": c.casadi_data_qpsolvers,
              "plain Python: Pinocchio + qpsolvers daqp": c.pinocchio_qpsolvers}
    if have_mink:
        makers[f"mink {MINK_VERSION} solve_ik daqp (update + solve_ik)"] = c.mink
    samples: dict[str, list[np.ndarray]] = {k: [] for k in makers}
    c_samples = []
    c_status = np.zeros(8, dtype=int)
    mink_only: list[float] = []
    n_c, n_py = max(steps_c // rounds, 1), max(steps_py // rounds, 1)
    for rnd in range(rounds):
        log(f"common problem: round {rnd + 1}/{rounds}")
        c_run = run_harness(d, "step", n_c, warmup)
        c_samples.append(_trace_us(d, "step"))
        c_status += np.array(c_run["status_counts"])
        for name, make in makers.items():
            f = make()
            q = np.array(c.q0)
            for k in range(min(warmup, 100) + n_py):
                t0 = time.perf_counter_ns()
                v = f(q, c.p0)
                t1 = time.perf_counter_ns()
                if k >= min(warmup, 100):
                    samples[name].append((t1 - t0) / 1e3)
                if have_mink and name.startswith("mink") and k >= min(warmup, 100):
                    # solve_ik alone at the same q (configuration already updated)
                    t0 = time.perf_counter_ns()
                    f.solve_only()
                    mink_only.append((time.perf_counter_ns() - t0) / 1e3)
                q = q + DT * np.asarray(v)
    out = {"compile": comp, "c": {**stats(np.concatenate(c_samples)),
                                  "status_counts": c_status.tolist()},
           "rounds": rounds}
    timings = {name: stats(np.array(v)) for name, v in samples.items()}
    if have_mink:
        timings[f"mink {MINK_VERSION} solve_ik alone (after Configuration.update)"] = \
            stats(np.array(mink_only))
    base = out["c"]["p50_us"]
    for st in timings.values():
        st["ratio_to_c_p50"] = st["p50_us"] / base
    out["python"] = timings

    # agreement: qdot of every implementation against the generated controller (C)
    agree = []
    for label, q, p in agreement_points(c):
        ref = c_qdot(d, q, p)
        row = {"point": label, "q": q.tolist(), "p": list(map(float, p)),
               "frame_error": frame_error(c, q, p), "qdot_c": ref.tolist(),
               "max_abs_qdot": float(np.abs(ref).max()),
               "at_limit": bool(np.any(np.isclose(ref, c.qdot_lo(q), rtol=0, atol=1e-9)
                                       | np.isclose(ref, c.qdot_hi(q), rtol=0, atol=1e-9))),
               "diff": {}}
        for name, make in makers.items():
            v = np.asarray(make()(np.array(q), np.asarray(p)), dtype=float)
            row["diff"][name] = float(np.abs(v - ref).max())
        agree.append(row)
    out["agreement"] = agree
    return out


def section_malloc(builds: dict, steps: int) -> dict:
    so = build_malloc_counter()
    res = {}
    for label in ("pinch_grasp", "common_arm"):
        d = Path(builds[label])
        log(f"malloc count {label} ({steps} steps)")
        res[label] = run_harness(d, "malloc", steps, 1000, preload=so)
    return res


def section_scaling(steps: int, warmup: int) -> dict:
    series = {"joints": [f"chain_{n}" for n in ms.CHAIN_SIZES],
              "rows": [f"rows_{k}" for k in ms.ROW_CHAINS],
              "levels": [f"levels_{lv}" for lv in ms.LEVELS]}
    out = {}
    for key, names in series.items():
        out[key] = []
        for name in names:
            spec = HERE / "specs" / f"{name}.itasc"
            d = WORK / name
            log(f"scaling: compile {name}")
            comp = compile_timed(spec, d)
            build_harness(d, name)
            log(f"scaling: run {name}")
            r = run_harness(d, "data", steps, warmup)
            out[key].append({"name": name, "compile": comp, "run": r})
    return out


def section_profile(builds: dict, steps: int) -> dict:
    """Where the time of a step goes, in instructions (callgrind: deterministic, unlike
    the wall clock of a shared machine): the CasADi data function, the cascade's own
    code (building each QP in the null space, pinning rows) and DAQP."""
    if not shutil.which("valgrind") or not shutil.which("callgrind_annotate"):
        log("valgrind not found: no instruction profile")
        return {}
    out = {}
    for label, d in builds.items():
        d = Path(d)
        man = manifest(d)
        name = man["name"]
        exe = d / "harness"
        q0 = man["extra"]["initial_configuration"]
        p = man.get("parameter_defaults") or []
        cg = d / "callgrind.out"
        log(f"instruction profile {label} ({steps} steps under callgrind)")
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}",
                        str(exe), "step", str(steps), "0", repr(DT), str(d / "trace_cg.txt")]
                       + [repr(float(v)) for v in q0] + [repr(float(v)) for v in p],
                       check=True, capture_output=True)
        r = subprocess.run(["callgrind_annotate", "--inclusive=yes", str(cg)],
                           capture_output=True, text=True, check=True)
        incl = {}
        for line in r.stdout.splitlines():
            parts = line.split()
            if len(parts) >= 2 and parts[0].replace(",", "").isdigit() and ":" in line:
                fn = line.split(":", 1)[1].split()[0] if "???:" in line else parts[-2]
                incl.setdefault(fn.split(".")[0], int(parts[0].replace(",", "")))
        step = incl.get(f"{name}_step", 0)
        data = incl.get(f"{name}_data", 0)
        daqp = incl.get("daqp_ldp", 0) + incl.get("activate_constraints", 0)
        out[label] = {"steps": steps, "step_instr": step / steps, "data_instr": data / steps,
                      "daqp_instr": daqp / steps,
                      "cascade_own_instr": (step - data - daqp) / steps,
                      "top": {k: v / steps for k, v in sorted(incl.items(), key=lambda kv: -kv[1])
                              if k.startswith(name) or k in ("daqp_ldp", "update_LDL_add",
                                                             "activate_constraints")}}
    return out


# ---- report ------------------------------------------------------------------------------


def plot(scaling: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    ax = axes[0]
    js = scaling["joints"]
    n = [e["compile"]["nq"] for e in js]
    ax.plot(n, [e["run"]["p50_us"] for e in js], "o-", label="step p50")
    ax.plot(n, [e["run"]["p99_us"] for e in js], "s--", label="step p99")
    ax.plot(n, [e["run"]["data"]["p50_us"] for e in js], "^:", label="CasADi data p50")
    ax.axhline(100, color="r", lw=0.8, label="goal at 60 joints: 100 us")
    ax.set_xlabel("joints (serial chain)")
    ax.set_ylabel("us per step")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax2 = ax.twinx()
    ax2.plot(n, [e["compile"]["c_bytes"] / 1e6 for e in js], "k.-", alpha=0.5)
    ax2.set_ylabel("generated C (MB, black)")
    ax.set_title("step time and code size vs joints")
    for ax, key, xl in ((axes[1], "rows", "QP rows (30 joints, 2 levels)"),
                        (axes[2], "levels", "priority levels (30 joints, 54 rows)")):
        es = scaling[key]
        x = [e["compile"]["nr"] if key == "rows" else e["compile"]["levels"] for e in es]
        ax.plot(x, [e["run"]["p50_us"] for e in es], "o-", label="step p50")
        ax.plot(x, [e["run"]["p99_us"] for e in es], "s--", label="step p99")
        ax.plot(x, [e["run"]["data"]["p50_us"] for e in es], "^:", label="CasADi data p50")
        ax.set_xlabel(xl)
        ax.set_ylabel("us per step")
        ax.set_yscale("log")  # p99 carries the machine's preemption spikes
        ax.legend(fontsize=8)
        ax.set_title(f"step time vs {key}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fmt(x, nd=1) -> str:
    return f"{x:.{nd}f}"


def write_md(res: dict, path: Path) -> None:
    L = []
    env = res["environment"]
    L += ["# itasc-dsl benchmark results", "",
          f"Generated by `make bench` (benchmarks/run.py) on {env['date']}; {env['machine']}, "
          f"{env['cpus']} CPUs, Python {env['python']}, mink {env.get('mink')}, "
          f"C timings pinned with `{' '.join(env['pin']) or '(no taskset)'}`. "
          "Shared, noisy machine: read ratios, not absolute numbers.", ""]
    L += ["## Goals", "", "| goal | measured | met |", "| --- | --- | --- |"]
    for g in res["goals"]:
        L.append(f"| {g['goal']} | {g['measured']} | {'yes' if g['met'] else 'NO'} |")
    L += ["", "## 1. Step latency in C (closed loop, dt = 1 ms)", "",
          "| controller | steps | p50 us | p99 us | max us | CasADi data p50 us | "
          "statuses (ok, relaxed, ..., failed) |",
          "| --- | --- | --- | --- | --- | --- | --- |"]
    for label, r in list(res["reference"].items()) + [("common_arm", res["common"]["c"])]:
        L.append(f"| {label} | {r['n']} | {fmt(r['p50_us'], 2)} | {fmt(r['p99_us'], 2)} | "
                 f"{fmt(r['max_us'])} | "
                 f"{fmt(r['data']['p50_us'], 2) if 'data' in r else '(not timed)'} | "
                 f"{r['status_counts'][:6]} |")
    L += ["", "Per phase (pinch_grasp, with the index):", "",
          "| phase | steps | p50 us | p99 us | max us |", "| --- | --- | --- | --- | --- |"]
    for ph, s in res["reference"]["pinch_grasp"]["phases"].items():
        L.append(f"| {ph} | {s['n']} | {fmt(s['p50_us'], 2)} | {fmt(s['p99_us'], 2)} | "
                 f"{fmt(s['max_us'])} |")
    cm = res["common"]
    L += ["", "## 2. Common problem, side by side (7-dof LWR arm, frame + posture, limits)", "",
          f"All in one run, interleaved in {cm['rounds']} rounds; each a closed loop "
          "(dt = 1 ms) from q0 towards the target.", "",
          "| implementation | p50 us | p99 us | mean us | p50 / generated C |",
          "| --- | --- | --- | --- | --- |",
          f"| generated C controller (`common_arm_step`, C harness) | "
          f"{fmt(cm['c']['p50_us'], 2)} | {fmt(cm['c']['p99_us'], 2)} | "
          f"{fmt(cm['c']['mean_us'], 2)} | 1 |"]
    for name, st in cm["python"].items():
        L.append(f"| {name} | {fmt(st['p50_us'])} | {fmt(st['p99_us'])} | "
                 f"{fmt(st['mean_us'])} | {fmt(st['ratio_to_c_p50'])} |")
    names = list(cm["agreement"][0]["diff"])
    L += ["", "Agreement: max_j |qdot_j - qdot_C,j| (rad/s) against the generated C "
          "controller. Frame error: distance and angle of the flange from the target.", "",
          "| point | frame error m, rad | a limit binds | max abs qdot_C | "
          + " | ".join(names) + " |",
          "| --- | --- | --- | --- | " + " | ".join("---" for _ in names) + " |"]
    for row in cm["agreement"]:
        fe = row["frame_error"]
        L.append(f"| {row['point']} | {fe['position_error_m']:.1e}, "
                 f"{fe['angle_error_rad']:.1e} | {'yes' if row['at_limit'] else 'no'} | "
                 f"{row['max_abs_qdot']:.3g} | "
                 + " | ".join(f"{row['diff'][n]:.1e}" for n in names) + " |")
    L += ["", "## 3. Compile time (s) by stage", "",
          "| spec | NQ | rows | front end | lower | synthesize | emit | gcc | total | gcc CPU "
          "| C bytes | data ops |",
          "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in res["compile"]:
        if "error" in r:
            L.append(f"| {r['spec']} | failed to compile: {r['error'][:120]} |")
            continue
        L.append(f"| {r['spec']} | {r['nq']} | {r['nr']} | {fmt(r['front_end_s'], 2)} | "
                 f"{fmt(r['lower_s'], 2)} | {fmt(r['synthesize_s'], 2)} | {fmt(r['emit_s'], 2)} | "
                 f"{fmt(r['gcc_s'], 2)} | {fmt(r['total_s'], 2)} | {fmt(r['gcc_cpu_s'], 2)} | "
                 f"{r['c_bytes']} | {r['data_ops']} |")
    cli = res["compile_cli"]
    L += ["", "Front end = parse + check (`pipeline.check_file`); symbolic build = lower + "
          "synthesize (CasADi expressions and functions); emit = CasADi code generation, "
          "templates and writing the files; gcc = the C compiler building the .so. gcc CPU "
          "is the compiler's CPU time (user + system), what its wall time is on an idle "
          "machine.", "",
          f"End to end `{cli['command']}` (a new Python process): "
          f"{fmt(cli['wall_s'], 2)} s wall, {fmt(cli.get('cpu_s', float('nan')), 2)} s CPU.",
          ""]
    if res.get("scaling"):
        L += ["## 4. Scaling", "", "![scaling](scaling.png)", "",
              "| series | spec | NQ | rows | levels | step p50 us | p99 us | max us | "
              "data p50 us | C bytes | .so bytes | compile s | statuses |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for key, es in res["scaling"].items():
            for e in es:
                c, r = e["compile"], e["run"]
                L.append(f"| {key} | {e['name']} | {c['nq']} | {c['nr']} | {c['levels']} | "
                         f"{fmt(r['p50_us'], 1)} | {fmt(r['p99_us'], 1)} | {fmt(r['max_us'])} | "
                         f"{fmt(r['data']['p50_us'], 1)} | {c['c_bytes']} | {c['so_bytes']} | "
                         f"{fmt(c['total_s'], 1)} | {r['status_counts'][:6]} |")
        L.append("")
    L += ["## 5. No allocation in step (LD_PRELOAD counter), worst case", "",
          "| controller | steps | malloc | calloc | realloc | free | counter saw before the "
          "loop (m, c, r, f) | p50 us | p99.9 us | worst step us |",
          "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for label, r in res["malloc"].items():
        L.append(f"| {label} | {r['n']} | {r['malloc']} | {r['calloc']} | {r['realloc']} | "
                 f"{r['free']} | {r.get('setup_calls')} | {fmt(r['p50_us'], 2)} | "
                 f"{fmt(r['p999_us'], 1)} | {fmt(r['max_us'])} |")
    L.append("")
    if res.get("profile"):
        L += ["## 6. Where the time goes (instructions per step, callgrind)", "",
              "| controller | per step | CasADi data | DAQP | cascade's own code | top "
              "functions (inclusive) |", "| --- | --- | --- | --- | --- | --- |"]
        for label, r in res["profile"].items():
            top = ", ".join(f"{k.split('_', 2)[-1] if k.startswith(label.split('_')[0]) else k}"
                            f" {v / 1e3:.0f}k" for k, v in list(r["top"].items())[:7])
            L.append(f"| {label} | {r['step_instr'] / 1e3:.0f}k | {r['data_instr'] / 1e3:.0f}k |"
                     f" {r['daqp_instr'] / 1e3:.0f}k | {r['cascade_own_instr'] / 1e3:.0f}k | "
                     f"{top} |")
        L.append("")
    path.write_text("\n".join(L) + "\n", encoding="utf-8")


def goals(res: dict) -> list[dict]:
    ref = res["reference"]["pinch_grasp"]["p50_us"]
    ref_off = res["reference"]["pinch_grasp_nomanip"]["p50_us"]
    g = [{"goal": "reference scenario p50 <= 10 us",
          "measured": f"{ref:.2f} us (with index), {ref_off:.2f} us (manipulability=off)",
          "met": ref <= 10.0}]
    py = res["common"]["python"]
    alone = [k for k in py if "solve_ik alone" in k]
    full = [k for k in py if "update + solve_ik" in k]
    if alone and full:
        r1, r2 = py[alone[0]]["ratio_to_c_p50"], py[full[0]]["ratio_to_c_p50"]
        on = [r for r in res["common"]["agreement"] if r["point"].startswith("on target")]
        worst = max(r["diff"][full[0]] for r in on)
        g.append({"goal": ">= 25x faster than mink (common problem, p50)",
                  "measured": f"{r1:.1f}x vs solve_ik alone, {r2:.1f}x vs update + solve_ik;"
                              f" qdot agree to {worst:.1e} rad/s on target",
                  "met": r1 >= 25})
    tot = next((r for r in res["compile"] if r["spec"] == "specs/pinch_grasp.itasc"),
               {}).get("total_s", float("nan"))
    cli = res["compile_cli"]["wall_s"]
    cpu = res["compile_cli"].get("cpu_s", float("nan"))
    g.append({"goal": "itascc compile of the reference spec < 5 s",
              "measured": f"CLI end to end {cli:.2f} s wall, {cpu:.2f} s CPU; "
                          f"{tot:.2f} s wall in-process",
              "met": cli < 5.0})
    if res.get("scaling"):
        c60 = next(e for e in res["scaling"]["joints"] if e["compile"]["nq"] == 60)["run"]
        g.append({"goal": "60 joints: < 100 us per step",
                  "measured": f"p50 {c60['p50_us']:.1f} us, p99 {c60['p99_us']:.1f} us",
                  "met": c60["p50_us"] < 100.0})
    m = res["malloc"]
    g.append({"goal": "no malloc/calloc/realloc/free in step",
              "measured": "; ".join(f"{k}: {v['malloc'] + v['calloc'] + v['realloc'] + v['free']}"
                                    f" calls in {v['n']} steps" for k, v in m.items()),
              "met": all(v["malloc"] + v["calloc"] + v["realloc"] + v["free"] == 0
                         for v in m.values())})
    return g


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps (a smoke run)")
    ap.add_argument("--no-scaling", action="store_true", help="skip the scaling series")
    ap.add_argument("--no-profile", action="store_true",
                    help="skip the instruction profile (callgrind)")
    ap.add_argument("--steps", type=int, default=20000, help="timed C steps per run")
    ap.add_argument("--report-only", action="store_true",
                    help="only write results.md again from results.json")
    args = ap.parse_args(argv)
    if args.report_only:
        res = json.loads((HERE / "results.json").read_text(encoding="utf-8"))
        write_md(res, HERE / "results.md")
        if res.get("scaling"):
            plot(res["scaling"], HERE / "scaling.png")
        return 0
    steps = 2000 if args.quick else args.steps
    steps_py = 300 if args.quick else 2000
    malloc_steps = 5000 if args.quick else 100000
    warmup = 200 if args.quick else 1000
    t_start = time.perf_counter()
    WORK.mkdir(parents=True, exist_ok=True)
    make_models.main()
    ms.main()
    mink_version = ensure_mink()
    res: dict = {"environment": {
        "date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.processor() or
        platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version(),
        "mink": mink_version, "pin": taskset_prefix(), "dt": DT,
        "steps_c": steps, "steps_python": steps_py}}
    try:
        import casadi

        res["environment"]["casadi"] = casadi.__version__
    except ImportError:
        pass
    compile_rows, extra = section_compile(ROOT / "specs", args.quick)
    res["compile"] = compile_rows
    res["compile_cli"] = extra["cli"]
    builds = dict(extra["builds"])
    res["reference"] = section_reference(builds, steps, warmup)
    res["common"] = section_common(steps, steps_py, warmup)
    builds["common_arm"] = str(WORK / "common_arm")
    res["malloc"] = section_malloc(builds, malloc_steps)
    if not args.no_scaling:
        res["scaling"] = section_scaling(steps // 2 if not args.quick else steps, warmup)
        plot(res["scaling"], HERE / "scaling.png")
    if not args.no_profile:
        prof = {k: builds[k] for k in ("pinch_grasp", "pinch_grasp_nomanip", "common_arm")}
        if res.get("scaling"):
            prof["chain_60"] = str(WORK / "chain_60")
        res["profile"] = section_profile(prof, 50 if args.quick else 200)
    res["goals"] = goals(res)
    res["environment"]["wall_s"] = time.perf_counter() - t_start
    (HERE / "results.json").write_text(json.dumps(res, indent=1, sort_keys=False) + "\n",
                                       encoding="utf-8")
    write_md(res, HERE / "results.md")
    log(f"done in {res['environment']['wall_s']:.0f} s: benchmarks/results.md")
    for g in res["goals"]:
        log(f"{'MET ' if g['met'] else 'MISS'} {g['goal']}: {g['measured']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
