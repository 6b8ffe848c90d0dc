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
from ..model.robot import RobotLoadError, load_robot
from ..version import __version__
from . import estimation
from .features import UnsupportedChain, chain_type
from .indices import INDICES
from .kinematics import build_scene, pose_from_position_quaternion, pose_inverse, twist_jacobian
from .problem import Phase, Rows, SymbolicProblem, reading_window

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


def lower(program: ir.TaskProgram) -> SymbolicProblem:
    """Build the symbolic problem of a checked program. Raises SpecErrors (located)."""
    return _Lowering(program).run()


def _infinite(e: ir.Expr) -> bool:
    v = ir.constant_value(e)
    return v is not None and not np.isfinite(v)


def _pose(position: tuple[float, ...], quaternion: tuple[float, ...]) -> ca.SX:
    return pose_from_position_quaternion(ca.DM(position), ca.DM(quaternion))


class _Lowering:
    def __init__(self, program: ir.TaskProgram) -> None:
        self.program = program
        self.q = ca.SX.sym("q", program.nq)
        self.p = ca.SX.sym("p", program.np)
        self.tau = ca.SX.sym("tau")
        # outputs at the start of the current phase (relative targets: `hold`, `ramp by`)
        self.y0 = ca.SX.sym("y0", program.ny)
        self.param_at: dict[str, int] = {}
        start = 0
        for prm in program.parameters:
            self.param_at[prm.name] = start
            start += prm.size
        self.frames: dict[str, ca.SX] = {}
        # geometric uncertainty (estimation.py): chi_u and their rates, when declared
        self.uncertainty = estimation.Uncertainty(program) if program.uncertain else None
        self.ydot_u: ca.SX | None = None  # outputs' rate due to moving objects

    def run(self) -> SymbolicProblem:
        pr = self.program
        self.scene = self._scene()
        for frame in pr.frames:
            self.frames[frame.name] = self._frame(frame)
        self.frames["world"] = ca.SX.eye(4)
        chi = {c.name: self._chain(c) for c in pr.chains}
        index = {i.name: self._index(i) for i in pr.indices}
        joint_at = {j.name: k for k, j in enumerate(pr.joints)}
        y_items = []
        for out in pr.outputs:
            if out.kind == "feature":
                y_items.append(chi[out.source][out.coordinate])
            elif out.kind == "index":
                y_items.append(index[out.source])
            else:
                y_items.append(self.q[joint_at[out.source]])
        y = ca.vertcat(*y_items) if y_items else ca.SX(0, 1)
        A_all = ca.jacobian(y, self.q) if y_items else ca.SX(0, pr.nq)
        if not pr.trivial_velocities:  # rows per unit of qdot: dy/dq G(q)
            A_all = ca.mtimes(A_all, self.tangent) if y_items else ca.SX(0, pr.nv)
        self.y, self.A_all = y, A_all
        self.ydot_u = estimation.feedforward(pr, y, self.p, self.param_at, self.uncertainty)
        self.out_at = {o.name: k for k, o in enumerate(pr.outputs)}
        for alias, target in pr.aliases:
            self.out_at[alias] = self.out_at[target]

        enabled = [c for c in pr.constraints if c.enabled]
        rows = tuple(self._rows(c) for c in enabled)
        position = {c.name: k for k, c in enumerate(enabled)}
        conditions: list[ca.SX] = []
        phase_at = {ph.name: k for k, ph in enumerate(pr.phases)}
        phases = []
        for ph in pr.phases:
            transitions = []
            for tr in ph.transitions:
                conditions.append(self._condition(tr.condition))
                transitions.append((phase_at[tr.target], len(conditions) - 1))
            phases.append(Phase(ph.name, tuple(position[n] for n in ph.active),
                                tuple(transitions)))
        lo, hi = self._joint_bounds()
        meta = tuple({"name": c.name, "level": c.level, "kind": c.kind,
                      "outputs": list(c.outputs)} for c in enabled)
        param_names: list[str] = []
        groups = []
        for prm in pr.parameters:
            if prm.size == 7:
                param_names += [f"{prm.name.rsplit('.', 1)[0]}.{f}" for f in _POSE_FIELDS]
            elif prm.size == 6 and prm.name.endswith(".twist"):
                param_names += [f"{prm.name.rsplit('.', 1)[0]}.{f}" for f in _TWIST_FIELDS]
            else:
                param_names.append(prm.name)
            groups.append((prm.name, prm.meaning, self.param_at[prm.name], prm.size))
        extra = {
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
        }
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
            constraint_meta=meta, spec_source=pr.source, extra_manifest=extra, **velocity)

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

    def _frame(self, frame: ir.Frame) -> ca.SX:
        offset = _pose(frame.position, frame.quaternion)
        if frame.attached == "world":
            return offset
        if frame.attached == "object":
            obj = next(o for o in self.program.objects if o.name == frame.owner)
            if obj.parameter is not None:
                k = self.param_at[obj.parameter]
                base = pose_from_position_quaternion(self.p[k:k + 3], self.p[k + 3:k + 7])
            elif self.uncertainty is not None and obj.name in self.uncertainty.objects:
                base = self.uncertainty.object_pose(obj)
            else:
                base = _pose(obj.position, obj.quaternion)
            return ca.mtimes(base, offset)
        assert frame.part_name is not None
        return ca.mtimes(self.scene.frame_pose(frame.owner, frame.part_name, frame.part),
                         offset)

    def _chain(self, chain: ir.Chain) -> ca.SX:
        T = ca.mtimes(pose_inverse(self.frames[chain.source]), self.frames[chain.target])
        try:
            kind = chain_type(chain.chain_type, chain.motions)
        except UnsupportedChain as e:
            raise SpecErrors([Unsupported(str(e), chain.span).diagnostic]) from None
        return kind.inverse(T)

    def _index(self, index: ir.Index) -> ca.SX:
        of = next((f for f in self.program.frames if f.name == index.of_frame), None)
        T_in = self.frames[index.in_frame]
        if of is not None and of.attached == "robot" and of.part_name is not None:
            # closed form from the joints' axes: the same J, and much less code for the
            # index's gradient (which differentiates J again) than AD of the pose
            J = self.scene.frame_twist_jacobian(of.owner, of.part_name,
                                                self.frames[index.of_frame][:3, 3],
                                                T_in[:3, :3], kind=of.part)
        else:
            J = twist_jacobian(self.frames[index.of_frame], self.q, T_in)
            if not self.program.trivial_velocities:
                J = ca.mtimes(J, self.scene.tangent_map())
        # J has a column per velocity of the scene (locked joints' too)
        names = [v.name for m in self.scene.robots for v in m.velocities]
        cols = [names.index(j) for j in index.joints]
        return INDICES[index.kind].build(J[:, cols], list(index.direction),
                                         list(index.weights), index.damping)

    # -- expressions, trajectories, rows

    def value(self, e: ir.Expr) -> ca.SX:
        if isinstance(e, ir.Num):
            return ca.SX(e.value)
        if isinstance(e, ir.ParamRef):
            return self.p[self.param_at[e.name]]
        args = [self.value(a) for a in e.args]
        ops = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
               "/": lambda a, b: a / b, "neg": lambda a: -a, "sin": ca.sin, "cos": ca.cos,
               "tan": ca.tan, "sqrt": ca.sqrt, "abs": ca.fabs, "atan2": ca.atan2}
        return ops[e.op](*args)

    def _trajectory(self, t: ir.Trajectory, k: int, y0: ca.SX) -> tuple[ca.SX, ca.SX]:
        """Desired value and its exact time derivative at tau, for output k of the target;
        y0 is that output's value at the start of the phase (for relative targets)."""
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

    def _rows(self, c: ir.Constraint) -> Rows:
        idx = [self.out_at[o] for o in c.outputs]
        y = self.y[idx]
        A = self.A_all[idx, :]
        gain = self.value(c.gain)
        if c.kind == "equality":
            assert c.target is not None
            bounds = []
            for k, name in enumerate(c.outputs):
                yd, ydot = self._trajectory(c.target, k, self.y0[idx[k]])
                err = yd - y[k]
                if self.program.outputs[self.out_at[name]].wraps:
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
        return Rows(c.name, c.level, c.kind, A, lb, ub, self.value(c.weight), c.damping)

    def _joint_bounds(self) -> tuple[ca.SX, ca.SX]:
        """Per velocity: its limit, and for the rate of a 1-dof coordinate the gain K_lim
        times the distance to that coordinate's position limits."""
        k = self.program.limit_gain
        lo, hi = [], []
        for v in self.program.dofs:
            vl, vh = -v.limit, v.limit
            if v.coordinate < 0:
                lo.append(ca.SX(vl))
                hi.append(ca.SX(vh))
                continue
            j = self.program.joints[v.coordinate]
            q = self.q[v.coordinate]
            pl = k * (j.lower - q) if np.isfinite(j.lower) else -ca.inf
            ph = k * (j.upper - q) if np.isfinite(j.upper) else ca.inf
            lo.append(ca.fmax(vl, pl))
            hi.append(ca.fmin(vh, ph))
        return ca.vertcat(*lo), ca.vertcat(*hi)

    def _condition(self, c: ir.Condition) -> ca.SX:
        if c.op in ("and", "or"):
            a, b = (self._condition(x) for x in c.args)
            return ca.logic_and(a, b) if c.op == "and" else ca.logic_or(a, b)
        if c.op == "not":
            return ca.logic_not(self._condition(c.args[0]))
        lhs = self.tau if c.op == "elapsed" else self.y[self.out_at[c.output or ""]]
        if c.op == "within":
            return ca.fabs(lhs - c.value) <= c.tolerance
        cmp = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b,
               ">": lambda a, b: a > b, ">=": lambda a, b: a >= b}[c.cmp or "<"]
        return cmp(lhs, c.value)
