"""IR -> symbolic problem: frames, chains, outputs and constraint rows as CasADi SX.

For every constraint this builds rows ``lb <= A qdot <= ub`` (formulation.md):

- equality ``y -> y_d(tau)`` with gain K: ``lb = ub = ydot_d(tau) + K wrap(y_d(tau) - y)``;
- band ``y_min <= y <= y_max`` with gain K: ``K (y_min - y) <= A qdot <= K (y_max - y)``;
- hard joint bounds ``max(-v, K_lim (q_min - q)) <= qdot <= min(v, K_lim (q_max - q))``.

``A = dy/dq`` comes from CasADi's automatic differentiation of the closed-form chain
inverse, ``chi = Phi^-1(T_o1_o2(q, p))``. ``tau`` is the time since the current phase
started; trajectories are functions of it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import ModelProblem, SpecErrors, Unsupported
from ..front import ir
from ..front.tunable import TunableSplit, is_tunable_ref
from ..model.robot import RobotLoadError, load_robot
from ..version import __version__
from . import avoidance, estimation, param_checks
from .features import UnsupportedChain, chain_type
from .indices import INDICES, index_rows, output_jacobian
from .joint_bounds import joint_bounds, tunable_fields
from .kinematics import build_scene, pose_from_position_quaternion, pose_inverse, twist_jacobian
from .motion import has_motion_limits, motion_bounds
from .problem import Phase, Rows, SymbolicProblem, reading_window
from .profiles import trapezoid, waypoints
from .velocity import rate_rows

_POSE_FIELDS = ("x", "y", "z", "qw", "qx", "qy", "qz")
_TWIST_FIELDS = ("vx", "vy", "vz", "wx", "wy", "wz")  # `object NAME param twist`
# accepted readings of a quaternion's components (the kinematics normalises it)
_QUATERNION_WINDOW = (-2.0, 2.0)


def _blocks(robots, program: ir.TaskProgram) -> tuple[dict, ...]:
    """How q and qdot line up, joint by joint, for integration (the manifest's
    `configuration`): kind, first coordinate and count, first velocity and count (-1 and 0
    for a locked joint)."""
    at_q = {j.name: i for i, j in enumerate(program.joints)}
    at_v = {(v.robot, v.name): i for i, v in enumerate(program.dofs)}
    out = []
    for m in robots:
        coords = {c.joint: [] for c in m.coordinates}
        for c in m.coordinates:
            coords[c.joint].append(c.name)
        vels = {v.joint: [] for v in m.velocities}
        for v in m.velocities:
            vels[v.joint].append(v.name)
        for joint, names in coords.items():
            vs = [at_v[(m.name, n)] for n in vels[joint] if (m.name, n) in at_v]
            out.append({"joint": joint, "kind": m.joint(joint).kind, "q": at_q[names[0]],
                        "nq": len(names), "v": vs[0] if vs else -1, "nv": len(vs)})
    return tuple(out)


def lower(program: ir.TaskProgram, tunable: TunableSplit | None = None) -> SymbolicProblem:
    """Build the symbolic problem of a checked program. Raises SpecErrors (located).
    With ``tunable`` (front/tunable.py: ``split_program(program)``) its values are the
    entries of the symbol ``SymbolicProblem.tunable``, an input of the data and bounds
    functions, instead of constants."""
    lw = _Lowering(program) if tunable is None else _Lowering(tunable.program, tunable)
    problem = dataclasses.replace(lw.run(), index_outputs=index_rows(lw.program.outputs))
    return param_checks.attach(problem, lw)  # gains, weights, caps read from p: > 0


def _infinite(e: ir.Expr) -> bool:
    v = ir.constant_value(e)
    return v is not None and not np.isfinite(v)


#: length scale below which the norm of a runtime vector is regularised (m or plain)
NORM_EPS = 1e-9


def _guarded_norm(v: ca.SX) -> ca.SX:
    """|v| as n2 / sqrt(n2 + eps^2): 0 at 0 with a finite (zero) gradient there, exact to
    eps^2 / (2 |v|) away from it. sqrt(n2) itself has a 0/0 gradient at 0, which a
    distance that reaches its goal would hit (NaN data)."""
    n2 = ca.sumsqr(v)
    return n2 / ca.sqrt(n2 + NORM_EPS * NORM_EPS)


def _guarded_atan2(y: ca.SX, x: ca.SX) -> ca.SX:
    """atan2 with x replaced by 1 where (x, y) ~ (0, 0): value 0 and a finite gradient
    there (CasADi's atan2 has a 0/0 gradient at the origin)."""
    return ca.atan2(y, ca.if_else(x * x + y * y > 1e-200, x, 1.0))


def _compare(op: str, a: ca.SX, b: float) -> ca.SX:
    return {"<": lambda: a < b, "<=": lambda: a <= b, ">": lambda: a > b,
            ">=": lambda: a >= b}[op]()


def _column(x: ca.SX, m: int) -> ca.SX:
    x = ca.SX(x)
    return ca.repmat(x, m, 1) if x.numel() == 1 and m != 1 else x


def _pose(position: tuple[float, ...], quaternion: tuple[float, ...]) -> ca.SX:
    return pose_from_position_quaternion(ca.DM(position), ca.DM(quaternion))


class _Lowering:
    def __init__(self, program: ir.TaskProgram, tunable: TunableSplit | None = None) -> None:
        self.program, self.tunable = program, tunable
        self.t = ca.SX.sym("t", len(tunable) if tunable is not None else 0)
        self.q = ca.SX.sym("q", program.nq)
        self.p = ca.SX.sym("p", program.np)
        self.tau = ca.SX.sym("tau")
        # outputs at the start of the current phase (relative targets: `hold`, `ramp by`)
        self.y0 = ca.SX.sym("y0", program.ny)
        # the previous step (acceleration and jerk limits, rate conditions) and the
        # monitors latched at it
        self.motion = (ca.SX.sym("qdot_prev", program.nv), ca.SX.sym("acc_prev", program.nv),
                       ca.SX.sym("h"))
        self.mon = ca.SX.sym("mon", len(program.monitors))
        self.monitor_at = {m.name: k for k, m in enumerate(program.monitors)}
        self.param_at: dict[str, int] = {}
        start = 0
        for prm in program.parameters:
            self.param_at[prm.name] = start
            start += prm.size
        self.frames: dict[str, ca.SX] = {}
        # geometric uncertainty (estimation.py): chi_u and their rates, when declared
        self.uncertainty = estimation.Uncertainty(program) if program.uncertain else None
        # the outputs' rate at fixed q: from moving objects and from `elapsed` (dy/dtau);
        # every row subtracts it (the feed-forward)
        self.ydot_u: ca.SX | None = None
        self.dy_dt: ca.SX | None = None  # (ny, 1) dy/dtau, when an output reads `elapsed`

    def run(self) -> SymbolicProblem:
        pr = self.program
        self.scene = self._scene()
        for frame in pr.frames:
            self.frames[frame.name] = _frame_pose(self, frame)
        self.frames["world"] = ca.SX.eye(4)
        chi = {c.name: self._chain(c) for c in pr.chains}
        index = {i.name: _index_value(self, i) for i in pr.indices}
        joint_at = {j.name: k for k, j in enumerate(pr.joints)}
        self.geometry = avoidance.Geometry(self)
        y_items = []
        self.out_sx: dict[str, ca.SX] = {}  # outputs built so far, for expressions
        for out in pr.outputs:
            if out.kind == "feature":
                y_items.append(chi[out.source][out.coordinate])
            elif out.kind == "index":
                y_items.append(index[out.source])
            elif out.kind == "clearance":
                y_items.append(avoidance.clearance(self.geometry, out.source))
            elif out.kind == "expression":  # after the outputs it reads (program order)
                assert out.expression is not None
                y_items.append(self.value(out.expression))
            else:
                y_items.append(self.q[joint_at[out.source]])
            self.out_sx[out.name] = y_items[-1]
        y = ca.vertcat(*y_items) if y_items else ca.SX(0, 1)
        A_all = output_jacobian(y, self.q, pr.outputs) if y_items else ca.SX(0, pr.nq)
        if not pr.trivial_velocities:  # rows per unit of qdot: dy/dq G(q)
            A_all = ca.mtimes(A_all, self.tangent) if y_items else ca.SX(0, pr.nv)
        self.y, self.A_all = y, A_all
        self.dy_dt = ca.jacobian(y, self.tau) if y_items and ca.depends_on(y, self.tau) \
            else None
        self.ydot_u = _with_time(estimation.feedforward(
            pr, y, self.p, self.param_at, self.uncertainty), self.dy_dt)
        self.out_at = {o.name: k for k, o in enumerate(pr.outputs)}
        for alias, target in pr.aliases:
            self.out_at[alias] = self.out_at[target]

        enabled = [c for c in pr.constraints if c.enabled]
        rows = tuple(self._active_rows(c) for c in enabled)
        position = {c.name: k for k, c in enumerate(enabled)}
        phases, conditions, monitor_conditions = _phases(self, position)
        static = joint_bounds(self.program, self.q, self.t, self.tunable)
        lo, hi = static
        safe = None
        if has_motion_limits(pr.joints):
            from .synthesis import repaired_bounds

            lo, hi = motion_bounds(*repaired_bounds(*static), pr.joints, pr.dofs, self.q,
                                   *self.motion)
            safe = static
        meta = tuple({"name": c.name, "level": c.level, "kind": c.kind,
                      "outputs": list(c.outputs)} for c in enabled)
        rows, meta, phases, collision = avoidance.append_rows(self, rows, meta, phases)
        param_names, groups = _parameters(pr, self.param_at)
        extra = _manifest_extra(pr) | ({"collision": collision} if collision else {})
        unc = self.uncertainty
        if unc is not None:
            model = estimation.estimator_model(pr, unc, self.q, self.frames)
            extra["estimator"] = estimation.manifest_entry(model)
        velocity = {}
        if not pr.trivial_velocities:
            velocity = {"velocity_names": tuple(v.name for v in pr.dofs),
                        "configuration": self.blocks}
        return SymbolicProblem(
            u=unc.u if unc is not None else None,
            estimator=model if unc is not None else None,
            name=pr.name, q=self.q, p=self.p, tau=self.tau, y0=self.y0,
            joint_names=tuple(j.name for j in pr.joints),
            param_names=tuple(param_names),
            param_defaults=tuple(v for prm in pr.parameters for v in prm.default),
            param_groups=tuple(groups),
            output_names=tuple(o.name for o in pr.outputs),
            y=y, constraints=rows, qdot_lo=lo, qdot_hi=hi,
            joint_weights=tuple(v.weight for v in pr.dofs),
            reading_windows=tuple(_QUATERNION_WINDOW if j.quantity == "quaternion" else
                                  reading_window(j.lower, j.upper, j.quantity)
                                  for j in pr.joints),
            phases=tuple(phases),
            conditions=ca.vertcat(*conditions) if conditions else ca.SX(0, 1),
            constraint_meta=meta, spec_source=pr.source, extra_manifest=extra,
            motion=self.motion, monitors=self.mon if pr.monitors else None,
            monitor_conditions=tuple(monitor_conditions), joint_weight_expr=_joint_weights(self),
            monitor_names=tuple(m.name for m in pr.monitors), safe_bounds=safe,
            collision=avoidance.collision_problem_of(self), **velocity,
            **tunable_fields(self.t, self.tunable))

    # -- scene

    def _scene(self):
        robots = []
        loaded = {m.name: m for m in self.program.models}
        for r in self.program.robots:
            model = loaded.get(r.name)
            if model is None:  # a program built without the checker: read the file
                model = self._load(r)
            base = np.array(ca.DM(_pose(r.base_position, r.base_quaternion)))
            model = dataclasses.replace(model, base=tuple(tuple(float(v) for v in row)
                                                          for row in base))
            robots.append(model)
        scene = build_scene(robots, self.q)
        order = tuple(c.name for m in robots for c in m.coordinates)
        assert order == tuple(j.name for j in self.program.joints), "joint order drifted"
        # the scene's velocities -> qdot's: every robot's, less those of locked joints
        names = [(m.name, v.name) for m in robots for v in m.velocities]
        self.velocity_columns = [names.index((v.robot, v.name)) for v in self.program.dofs]
        if not self.program.trivial_velocities:
            self.tangent = scene.tangent_map()[:, self.velocity_columns]
        self.blocks = _blocks(robots, self.program)
        return scene

    def _load(self, r: ir.Robot):
        path = Path(self.program.spec_dir) / r.path
        try:
            return load_robot(path, name=r.name)
        except RobotLoadError as e:
            raise SpecErrors([ModelProblem(f"cannot load robot model `{r.path}`: {e}",
                                           r.span).diagnostic]) from None

    def _chain(self, chain: ir.Chain) -> ca.SX:
        T = ca.mtimes(pose_inverse(self.frames[chain.source]), self.frames[chain.target])
        try:
            kind = chain_type(chain.chain_type, chain.motions)
        except UnsupportedChain as e:
            raise SpecErrors([Unsupported(str(e), chain.span).diagnostic]) from None
        return kind.inverse(T)

    # -- expressions, trajectories, rows

    def value(self, e: ir.Expr) -> ca.SX:
        if isinstance(e, ir.Num):
            return ca.SX(e.value)
        if isinstance(e, ir.ParamRef):  # p, or the table of tunable values
            return self.t[e.index] if is_tunable_ref(e) else self.p[self.param_at[e.name]
                                                                     + (e.index or 0)]
        if isinstance(e, ir.OutputRef):
            return self.out_sx[e.name]
        if isinstance(e, ir.Elapsed):  # the phase clock, the data function's input tau
            return self.tau
        if isinstance(e, ir.FrameRef):
            T = self.frames[e.frame]
            col = {"origin": 3, "xaxis": 0, "yaxis": 1, "zaxis": 2}[e.what]
            return T[e.index, col]
        args = [self.value(a) for a in e.args]
        if e.op == "norm":
            return _guarded_norm(ca.vertcat(*args))
        ops = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
               "/": lambda a, b: a / b, "neg": lambda a: -a, "sin": ca.sin, "cos": ca.cos,
               "tan": ca.tan, "sqrt": ca.sqrt, "abs": ca.fabs, "atan2": _guarded_atan2}
        return ops[e.op](*args)

    def _trajectory(self, t: ir.Trajectory, k: int, y0s: list[ca.SX],
                    ) -> tuple[ca.SX, ca.SX]:
        """Desired value and its exact time derivative at tau, for output k of the target;
        y0s are the outputs' values at the start of the phase (for relative targets)."""
        y0 = y0s[k]
        if t.profile in ("trapezoid", "waypoints"):  # all outputs together (profiles.py)
            return _profile(self, t, y0s)[0][k], _profile(self, t, y0s)[1][k]
        a, b = self.value(t.start[k]), self.value(t.end[k])
        if t.relative:
            a, b = y0 + a, y0 + b
        if t.profile == "constant":
            return a, ca.SX(0)
        u = ca.fmin(ca.fmax(self.tau / t.duration, 0), 1)
        moving = ca.logic_and(self.tau >= 0, self.tau < t.duration)
        if t.profile == "ramp":
            s, ds = u, 1.0 / t.duration
        else:  # quintic: zero velocity and acceleration at both ends
            s = u**3 * (10 - 15 * u + 6 * u**2)
            ds = 30 * u**2 * (1 - u) ** 2 / t.duration
        return a + (b - a) * s, ca.if_else(moving, (b - a) * ds, 0)

    def _active_rows(self, c: ir.Constraint) -> Rows:
        """A constraint's rows; with `while CONDITION`, unbounded (no constraint) at the
        steps where the condition does not hold."""
        rows = self._rows(c)
        if c.active is None:
            return rows
        on = _condition(self, c.active)
        m = rows.A.shape[0]
        lb = ca.if_else(on, _column(rows.lb, m), -ca.inf * ca.DM.ones(m, 1))
        ub = ca.if_else(on, _column(rows.ub, m), ca.inf * ca.DM.ones(m, 1))
        return dataclasses.replace(rows, lb=lb, ub=ub)

    def _rows(self, c: ir.Constraint) -> Rows:
        idx = [self.out_at[o] for o in c.outputs]
        y = self.y[idx]
        A = self.A_all[idx, :]
        gains = [self.value(g) for g in c.gains] if c.gains else None
        weight = (ca.vertcat(*[self.value(w) for w in c.weights]) if c.weights
                  else self.value(c.weight))
        if c.rate is not None:
            # the total rate of y(q, p, u, tau): A qdot + ydot_u, the objects' motion and
            # dy/dtau (_with_time), so that a cap bounds what the output really does
            ff = self.ydot_u[idx] if self.ydot_u is not None else None
            return rate_rows(c, A, weight, self.value, ff)
        if gains is not None:
            return self._rows_per_output(c, idx, y, A, gains, weight)
        gain = self.value(c.gain)
        if c.kind == "equality":
            assert c.target is not None
            bounds = []
            for k, name in enumerate(c.outputs):
                yd, ydot = self._trajectory(c.target, k, [self.y0[i] for i in idx])
                err = yd - y[k]
                if self._wraps(name):
                    err = ca.atan2(ca.sin(err), ca.cos(err))  # wrap to (-pi, pi]
                bounds.append(ydot + gain * err)
            b = ca.vertcat(*bounds)
            if self.ydot_u is not None:  # feed-forward of the objects' motion
                b = b - self.ydot_u[idx]
            lb = ub = b
        else:
            assert c.lower is not None and c.upper is not None
            # an absent bound (a one-sided band's other side) stays infinite, whatever
            # the gain (a runtime gain of 0 must not make it NaN)
            lb = ca.vertcat(*[-ca.inf if _infinite(v) else gain * (self.value(v) - y[k])
                              for k, v in enumerate(c.lower)])
            ub = ca.vertcat(*[ca.inf if _infinite(v) else gain * (self.value(v) - y[k])
                              for k, v in enumerate(c.upper)])
            if self.ydot_u is not None:  # feed-forward; an absent bound stays infinite
                ff = self.ydot_u[idx]
                lb = ca.vertcat(*[lb[k] if _infinite(v) else lb[k] - ff[k]
                                  for k, v in enumerate(c.lower)])
                ub = ca.vertcat(*[ub[k] if _infinite(v) else ub[k] - ff[k]
                                  for k, v in enumerate(c.upper)])
        return Rows(c.name, c.level, c.kind, A, lb, ub, weight, c.damping)

    def _rows_per_output(self, c: ir.Constraint, idx: list[int], y: ca.SX, A: ca.SX,
                         gains: list[ca.SX], weight: ca.SX) -> Rows:
        """The rows of a vector constraint with one gain per output (the same laws)."""
        lbs, ubs = [], []
        for k, name in enumerate(c.outputs):
            if c.kind == "equality":
                assert c.target is not None
                yd, ydot = self._trajectory(c.target, k, [self.y0[i] for i in idx])
                err = yd - y[k]
                if self._wraps(name):
                    err = ca.atan2(ca.sin(err), ca.cos(err))
                ff = self.ydot_u[idx[k]] if self.ydot_u is not None else 0  # moving objects
                lbs.append(ydot + gains[k] * err - ff)
                ubs.append(lbs[-1])
            else:
                assert c.lower is not None and c.upper is not None
                lo, hi = c.lower[k], c.upper[k]
                ff = self.ydot_u[idx[k]] if self.ydot_u is not None else 0
                lbs.append(-ca.inf if _infinite(lo)
                           else gains[k] * (self.value(lo) - y[k]) - ff)
                ubs.append(ca.inf if _infinite(hi)
                           else gains[k] * (self.value(hi) - y[k]) - ff)
        return Rows(c.name, c.level, c.kind, A, ca.vertcat(*lbs), ca.vertcat(*ubs), weight,
                    c.damping)

    def _wraps(self, output: str) -> bool:
        """Whether differences of ``output`` (or the output an alias names) wrap."""
        return self.program.outputs[self.out_at[output]].wraps

def _with_time(ydot_u: ca.SX | None, dy_dt: ca.SX | None) -> ca.SX | None:
    """The moving objects' feed-forward ``ydot_u`` plus ``dy/dtau`` (None: none) when an
    output reads ``elapsed``: a row on y(q, p, tau) asks ``A qdot = K (y_d - y) + ydot_d -
    dy/dtau``, so that the output follows its own motion in time with no lag (exact:
    CasADi's AD)."""
    if dy_dt is None:
        return ydot_u
    return dy_dt if ydot_u is None else ydot_u + dy_dt


def _frame_pose(lw: _Lowering, frame: ir.Frame) -> ca.SX:
    """(4, 4) world pose of a frame of the program, as SX of q (and p)."""
    offset = _pose(frame.position, frame.quaternion)
    if frame.attached == "world":
        return offset
    if frame.attached == "object":
        obj = next(o for o in lw.program.objects if o.name == frame.owner)
        if obj.parameter is not None:
            k = lw.param_at[obj.parameter]
            base = pose_from_position_quaternion(lw.p[k:k + 3], lw.p[k + 3:k + 7])
        elif lw.uncertainty is not None and obj.name in lw.uncertainty.objects:
            base = lw.uncertainty.object_pose(obj)
        else:
            base = _pose(obj.position, obj.quaternion)
        return ca.mtimes(base, offset)
    if frame.part == "com":  # the centre of mass, world-aligned (kinematics.py)
        robot = next(r for r in lw.program.robots if r.name == frame.owner)
        groups = dict(robot.groups)
        joints = (None if frame.part_name is None else
                  groups.get(frame.part_name, (frame.part_name,)))
        T = ca.SX.eye(4)
        T[:3, 3] = lw.scene.com_position(frame.owner, joints)
        return T
    assert frame.part_name is not None
    return ca.mtimes(lw.scene.frame_pose(frame.owner, frame.part_name, frame.part),
                     offset)


def _index_value(lw: _Lowering, index: ir.Index) -> ca.SX:
    """The value of an index (indices.py) as SX of q."""
    of = next((f for f in lw.program.frames if f.name == index.of_frame), None)
    T_in = lw.frames[index.in_frame]
    if (of is not None and of.attached == "robot" and of.part_name is not None
            and of.part != "com"):
        # closed form from the joints' axes: the same J, and much less code for the
        # index's gradient (which differentiates J again) than AD of the pose
        J = lw.scene.frame_twist_jacobian(of.owner, of.part_name,
                                          lw.frames[index.of_frame][:3, 3],
                                          T_in[:3, :3], kind=of.part)
    else:
        J = twist_jacobian(lw.frames[index.of_frame], lw.q, T_in)
        if not lw.program.trivial_velocities:
            J = ca.mtimes(J, lw.scene.tangent_map())
    # J has a column per velocity of the scene (locked joints' too)
    names = [v.name for m in lw.scene.robots for v in m.velocities]
    cols = [names.index(j) for j in index.joints]
    return INDICES[index.kind].build(J[:, cols], list(index.direction),
                                     list(index.weights), index.damping)


def _joint_weights(lw: _Lowering) -> ca.SX | None:
    """W_q's diagonal as a function of p when a joint weight is a runtime parameter."""
    pr = lw.program
    if not pr.weight_params:
        return None
    by = dict(pr.weight_params)
    items = []
    for v in pr.dofs:
        ref = by.get(v.name)
        if ref is None and v.coordinate >= 0:
            ref = by.get(pr.joints[v.coordinate].name)
        items.append(lw.value(ref) if ref is not None else ca.SX(v.weight))
    return ca.vertcat(*items)


def _phases(lw: _Lowering, position: dict[str, int]
            ) -> tuple[list[Phase], list[ca.SX], list[int]]:
    """The phases (their constraints by position, transitions and finish condition as
    indices into the conditions), every condition, and the monitors' conditions."""
    pr = lw.program
    conditions: list[ca.SX] = []
    phase_at = {ph.name: k for k, ph in enumerate(pr.phases)}
    phases = []
    for ph in pr.phases:
        transitions = []
        for tr in ph.transitions:
            conditions.append(_condition(lw, tr.condition))
            transitions.append((phase_at[tr.target], len(conditions) - 1))
        finish = -1
        if ph.finish is not None:
            conditions.append(_condition(lw, ph.finish))
            finish = len(conditions) - 1
        phases.append(Phase(ph.name, tuple(position[n] for n in ph.active),
                            tuple(transitions), finish))
    monitor_conditions = []
    for m in pr.monitors:
        conditions.append(_condition(lw, m.condition))
        monitor_conditions.append(len(conditions) - 1)
    return phases, conditions, monitor_conditions


def _condition(lw: _Lowering, c: ir.Condition) -> ca.SX:
    """A condition as a 0/1 SX of q, p, tau, the previous step and the monitors."""
    if c.op in ("and", "or"):
        a, b = (_condition(lw, x) for x in c.args)
        return ca.logic_and(a, b) if c.op == "and" else ca.logic_or(a, b)
    if c.op == "not":
        return ca.logic_not(_condition(lw, c.args[0]))
    if c.op == "monitor":
        return lw.mon[lw.monitor_at[c.output or ""]] > 0.5
    qdot_prev = lw.motion[0]
    # the total rate of an output: A qdot plus the objects' motion and dy/dtau (ydot_u)
    ff = lw.ydot_u if lw.ydot_u is not None else ca.SX.zeros(lw.y.numel())
    if c.op == "speed":  # the norm of the outputs' rates at the previous step
        at = [lw.out_at[o] for o in c.outputs]
        rates = ca.mtimes(lw.A_all[at, :], qdot_prev) + ff[at]
        return _compare(c.cmp or "<", ca.norm_2(rates), c.value)
    if c.op in ("rate", "rate_within"):
        k = lw.out_at[c.output or ""]
        lhs = ca.mtimes(lw.A_all[k, :], qdot_prev) + ff[k]
        if c.op == "rate_within":
            return ca.fabs(lhs - c.value) <= c.tolerance
        return _compare(c.cmp or "<", lhs, c.value)
    lhs = lw.tau if c.op == "elapsed" else lw.y[lw.out_at[c.output or ""]]
    if c.op == "within":
        diff = lhs - c.value
        if c.output is not None and lw._wraps(c.output):
            # as targets do: 179.5 deg is within 1 deg of -180 deg (issue 13.10)
            diff = ca.atan2(ca.sin(diff), ca.cos(diff))
        return ca.fabs(diff) <= c.tolerance
    return _compare(c.cmp or "<", lhs, c.value)


def _parameters(pr: ir.TaskProgram, param_at: dict[str, int],
                ) -> tuple[list[str], list[tuple[str, str, int, int]]]:
    """The manifest's name of every entry of p, and its blocks (name, meaning, start,
    length): an object's pose is x y z qw qx qy qz, a vector parameter name[k]."""
    param_names: list[str] = []
    groups = []
    for prm in pr.parameters:
        if prm.size == 7 and prm.name.endswith(".pose"):  # an object's pose
            param_names += [f"{prm.name.rsplit('.', 1)[0]}.{f}" for f in _POSE_FIELDS]
        elif prm.size == 6 and prm.name.endswith(".twist"):  # an object's twist
            param_names += [f"{prm.name.rsplit('.', 1)[0]}.{f}" for f in _TWIST_FIELDS]
        elif prm.size > 1:  # a vector param: name[k]
            param_names += [f"{prm.name}[{k}]" for k in range(prm.size)]
        else:
            param_names.append(prm.name)
        groups.append((prm.name, prm.meaning, param_at[prm.name], prm.size))
    return param_names, groups


def _manifest_extra(pr: ir.TaskProgram) -> dict:
    """The manifest's `extra` block: what runs and figures need beyond the ABI."""
    weights = ({"joint_weight_params": {n: str(ref) for n, ref in pr.weight_params}}
               if pr.weight_params else {})
    return {
        "compiler": f"itascc {__version__}",
        "spec": pr.source,
        "initial_configuration": [j.initial for j in pr.joints],
        "joint_limits": [{"joint": j.name, "lower": j.lower, "upper": j.upper,
                          "velocity": j.velocity} for j in pr.joints],
        "limit_gain": pr.limit_gain,
        "transition_conditions": [str(tr.condition) for ph in pr.phases
                                  for tr in ph.transitions],
        "disabled_constraints": [c.name for c in pr.constraints if not c.enabled],
        "flags": {name: value for name, value in pr.flags},
    } | weights


def _constant(e: ir.Expr) -> float:
    v = ir.constant_value(e)
    assert v is not None, "waypoints are known at compile time"
    return v


def _profile(lw: _Lowering, t: ir.Trajectory, y0s: list[ca.SX],
             ) -> tuple[list[ca.SX], list[ca.SX]]:
    """Desired values and rates of every output of a trapezoid or waypoint target."""
    if t.profile == "waypoints":
        points = np.array([[_constant(e) for e in p] for p in t.points])
        return waypoints(lw.tau, points, t.speed, t.acceleration)
    starts = [lw.value(e) for e in t.start]
    ends = [lw.value(e) for e in t.end]
    if t.relative:
        starts = [y + s for y, s in zip(y0s, starts, strict=True)]
        ends = [y + e for y, e in zip(y0s, ends, strict=True)]
    return trapezoid(lw.tau, starts, ends, t.speed, t.acceleration)
