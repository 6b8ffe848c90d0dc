"""The common problem (one frame task, a posture task, limits on a 7-dof arm) in Python:
mink, the CasADi step function, and Pinocchio + qpsolvers, beside the generated C."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
WORK = HERE / "work"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

import make_models  # noqa: E402,F401
import make_specs as ms  # noqa: E402,F401
from bench_core import DT, MINK_DAMPING, loop_times, manifest, run_harness, stats  # noqa: E402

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

    def generated_python(self, extension: bool = True):
        """The generated controller through its Python binding: the extension
        (codegen/pyext.c) or, ``extension=False``, ctypes (``ITASC_NO_PYEXT=1`` at load)."""
        import os

        import itasc_dsl
        from itasc_dsl.backend import pyext

        old = os.environ.get(pyext.ENV_DISABLE)
        os.environ[pyext.ENV_DISABLE] = "0" if extension else "1"
        try:
            ctl = itasc_dsl.load_controller(self.build_dir)
        finally:
            if old is None:
                del os.environ[pyext.ENV_DISABLE]
            else:
                os.environ[pyext.ENV_DISABLE] = old
        clock = [0.0]

        def f(q, p):
            clock[0] += DT
            return ctl.step(q, clock[0], p).qdot

        return f

    def generated_python_ctypes(self):
        """The generated controller through the ctypes binding (the fallback)."""
        return self.generated_python(extension=False)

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
            from itasc_dsl.pipeline import Pipeline

            pipe = Pipeline()
            program = pipe.check_file(HERE / "specs" / "common_arm.itasc").program
            self._syn = pipe.synthesize(pipe.lower(program))
        return self._syn


def time_loop(f, q0, p, steps: int, warmup: int) -> tuple[dict, np.ndarray]:
    """Closed loop q += dt f(q, p); wall time of every call of f."""
    times, q = loop_times(f, q0, p, steps, warmup)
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


