"""Geometric uncertainty in the symbolic problem: chi_u, feed-forward, measurement models.

iTaSC's second pillar (De Schutter et al., IJRR 2007; docs/uncertainty.md). An object
declared ``uncertain glass: x, y { ... }`` has those components of its position replaced
by uncertainty coordinates ``chi`` (nu, 1), which the generated controller estimates.
This module gives the lowering

* :class:`Uncertainty`: the symbols ``chi`` and their rates ``chid`` (both (nu, 1)), and
  the object poses built on them (``object_pose``);
* :func:`feedforward`: ``ydot_u = dy/dp pdot + dy/dchi chid`` (ny, 1), the outputs' rate
  that the motion of the objects causes at fixed q (a known twist parameter, or the
  estimated rates); every row subtracts it, ``A qdot = ydot_d + K (y_d - y) - ydot_u``;
* :func:`estimator_model`: per sensor, the measurement equation ``h(q, chi)`` of the rows
  it models, ``H = dh/dchi`` and a validity flag, exact from the same CasADi model, and
  the estimator's static description (state, priors, motion models, buffer), which the
  emitter turns into tables for codegen/estimator.c.in.

The estimator's state is ``x = [chi; v]``: every coordinate, then the rate of each
coordinate with a ``constant_velocity`` model, in declaration order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..front import ir
from .kinematics import pose_from_position_quaternion

#: readings of each sensor kind: a pose (x y z qw qx qy qz in the sensor's frame), a range
READING_SIZE = {"pose": 7, "range": 1}
#: default gate: the Mahalanobis distance d with P(chi2_m > d^2) = 0.001 for m modelled
#: rows (sqrt of chi-square's 0.999 quantiles 10.828, 13.816, 16.266)
DEFAULT_GATE = {1: 3.2905, 2: 3.7169, 3: 4.0331}
#: the estimator keeps this much history (s) at least, and twice the largest latency:
#: a reading stamped earlier than now - horizon is too late to be used
MIN_HORIZON_S = 0.25
#: a range model is valid where the ray passes the axis at less than this fraction of
#: the radius: nearer the rim the range's slope (b / sqrt(R^2 - b^2) per metre of lateral
#: offset b) grows without bound, and a real rim is no sharp edge either
RANGE_RIM = 0.95
_AXIS = {"x": 0, "y": 1, "z": 2}


class Uncertainty:
    """The uncertainty coordinates of a program as CasADi symbols."""

    def __init__(self, program: ir.TaskProgram) -> None:
        self.coordinates = program.uncertain
        nu = len(self.coordinates)
        self.chi = ca.SX.sym("chi", nu)
        self.chid = ca.SX.sym("chid", nu)
        self.index = {(c.object, c.axis): k for k, c in enumerate(self.coordinates)}
        self.objects = {c.object for c in self.coordinates}

    @property
    def nu(self) -> int:
        return len(self.coordinates)

    @property
    def u(self) -> ca.SX:
        """(2 nu, 1) the input the generated functions take: ``[chi; chid]``."""
        return ca.vertcat(self.chi, self.chid)

    def object_pose(self, obj: ir.Object) -> ca.SX:
        """4x4 world pose of an uncertain object: its declared pose with the uncertain
        components of the position replaced by chi."""
        pos = []
        for axis, value in zip("xyz", obj.position, strict=True):
            k = self.index.get((obj.name, axis))
            pos.append(self.chi[k] if k is not None else ca.SX(value))
        return pose_from_position_quaternion(ca.vertcat(*pos), ca.DM(obj.quaternion))


def _quat_rate(quat: ca.SX, w: ca.SX) -> ca.SX:
    """(4, 1) d/dt of a unit quaternion (w, x, y, z) turning at w (3, 1), world frame:
    q' = 1/2 [0; w] * q."""
    a0, a = ca.SX(0), w
    b0, b = quat[0], quat[1:4]
    return 0.5 * ca.vertcat(a0 * b0 - ca.dot(a, b), a0 * b + b0 * a + ca.cross(a, b))


def feedforward(program: ir.TaskProgram, y: ca.SX, p: ca.SX, param_at: dict[str, int],
                uncertainty: Uncertainty | None) -> ca.SX | None:
    """(ny, 1) rate of the outputs due to the objects' motion at fixed q, or None when no
    object moves: ``dy/dp_pose pose_dot(twist)`` for every ``param twist`` object plus
    ``dy/dchi chid`` for the uncertainty coordinates. Exact (automatic differentiation)."""
    terms = []
    for obj in program.objects:
        if obj.twist is None or obj.parameter is None:
            continue
        k, t = param_at[obj.parameter], param_at[obj.twist]
        pose = p[k:k + 7]
        rate = ca.vertcat(p[t:t + 3], _quat_rate(pose[3:7], p[t + 3:t + 6]))
        terms.append(ca.mtimes(ca.jacobian(y, pose), rate))
    if uncertainty is not None and uncertainty.nu:
        terms.append(ca.mtimes(ca.jacobian(y, uncertainty.chi), uncertainty.chid))
    if not terms or y.numel() == 0:
        return None
    total = terms[0]
    for term in terms[1:]:
        total = total + term
    return total


@dataclass(frozen=True)
class SensorModel:
    """One sensor: the rows of its reading that the filter models, as functions of q and
    chi. ``h`` (m, 1), ``H`` (m, nu), ``valid`` (1, 1): 1 where the model applies."""

    name: str
    kind: str
    object: str
    frame: str
    nz: int  # entries of a reading (READING_SIZE)
    rows: tuple[int, ...]  # the entries of a reading that are modelled (m of them)
    noise: tuple[float, ...]  # standard deviations as declared (pose: x y z; range: 1)
    gate: float
    rate: float
    latency: float
    radius: float
    uses_q: bool
    h: ca.SX
    H: ca.SX
    valid: ca.SX
    # where the frame is, for a simulator: attached ("world" | "robot"), owner, part,
    # part_name, position (3,), quaternion (4,) of its offset
    frame_def: tuple[tuple[str, object], ...] = ()

    @property
    def row_noise(self) -> tuple[float, ...]:
        """(m,) standard deviations of the modelled rows."""
        return tuple(self.noise[r] for r in self.rows)


@dataclass(frozen=True)
class EstimatorModel:
    """The estimator of a program (docs/uncertainty.md): state, priors, motion, sensors."""

    coordinates: tuple[ir.UncertainCoordinate, ...]
    chi: ca.SX  # (nu, 1)
    velocity_of: tuple[int, ...]  # per coordinate: its rate's index in x, or -1
    state_names: tuple[str, ...]  # (nx,) "glass.x", ..., "glass.vx", ...
    x0: tuple[float, ...]  # (nx,) prior mean
    p0: tuple[float, ...]  # (nx,) prior variances (diagonal)
    density: tuple[float, ...]  # per coordinate: drift^2, the spectral density
    sensors: tuple[SensorModel, ...]
    horizon: float  # s of history kept
    buffer: int  # readings the history holds

    @property
    def nu(self) -> int:
        return len(self.coordinates)

    @property
    def nx(self) -> int:
        return len(self.state_names)

    @property
    def max_rows(self) -> int:
        return max((len(s.rows) for s in self.sensors), default=1)

    @property
    def max_reading(self) -> int:
        return max((s.nz for s in self.sensors), default=1)


def _cleaned(T: ca.SX) -> ca.SX:
    """A constant pose with its rounding noise zeroed (a frame turned by `rpy [180, 0, 0]
    deg` has entries of 1e-16 where it means 0), so that which reading rows depend on chi
    is decided by the geometry, not by rounding; a pose that varies is left as it is."""
    if not T.is_constant():
        return T
    a = np.array(ca.evalf(T))
    a[np.abs(a) < 1e-12] = 0.0
    return ca.SX(ca.DM(a))


def _pose_rows(T_w_f: ca.SX, T_w_o: ca.SX) -> ca.SX:
    """(3, 1) the object's origin in frame f."""
    return ca.mtimes(T_w_f[:3, :3].T, T_w_o[:3, 3] - T_w_f[:3, 3])


def _range(T_w_f: ca.SX, T_w_o: ca.SX, radius: float) -> tuple[ca.SX, ca.SX]:
    """Distance along the z axis of frame f from its origin to the cylinder of ``radius``
    about the z axis of frame o, and 1 where the ray meets it from outside (else 0).

    With the ray o + s d and the axis c + t a, the parts normal to a, o' = P (o - c) and
    d' = P d (P = I - a a'), meet the circle |o' + s d'| = R at
    s = (-(o'.d') - sqrt(disc)) / |d'|^2, disc = (o'.d')^2 - |d'|^2 (|o'|^2 - R^2)."""
    o, d = T_w_f[:3, 3], T_w_f[:3, 2]
    c, a = T_w_o[:3, 3], T_w_o[:3, 2]
    rel = o - c
    o_n = rel - ca.dot(rel, a) * a
    d_n = d - ca.dot(d, a) * a
    dd = ca.fmax(ca.dot(d_n, d_n), 1e-12)  # a ray along the axis never meets the side
    od = ca.dot(o_n, d_n)
    outside = ca.dot(o_n, o_n) - radius**2
    disc = od * od - dd * outside  # = dd (R^2 - b^2), b the axis' distance from the ray
    rim = dd * (1.0 - RANGE_RIM**2) * radius**2
    s = (-od - ca.sqrt(ca.fmax(disc, rim))) / dd
    valid = ca.logic_and(ca.logic_and(disc > rim, outside > 0), s > 0)
    return s, ca.if_else(valid, 1.0, 0.0)


def _frame_def(program: ir.TaskProgram, name: str) -> tuple[tuple[str, object], ...]:
    if name == "world":
        return (("attached", "world"), ("position", [0.0] * 3),
                ("quaternion", [1.0, 0.0, 0.0, 0.0]))
    f = next(f for f in program.frames if f.name == name)
    out: list[tuple[str, object]] = [("attached", f.attached), ("owner", f.owner)]
    if f.part is not None:
        out += [("part", f.part), ("part_name", f.part_name)]
    return tuple(out + [("position", list(f.position)), ("quaternion", list(f.quaternion))])


def estimator_model(program: ir.TaskProgram, unc: Uncertainty, q: ca.SX,
                    frames: dict[str, ca.SX]) -> EstimatorModel:
    """The estimator of ``program``; ``frames`` are the lowering's world poses of every
    frame (functions of q and chi), "world" included."""
    coords = program.uncertain
    objects = {o.name: o for o in program.objects}
    vel: list[int] = []
    names = [c.name for c in coords]
    x0 = [c.prior for c in coords]
    p0 = [c.sigma**2 for c in coords]
    for c in coords:
        if c.motion == "constant_velocity":
            vel.append(len(names))
            names.append(f"{c.object}.v{c.axis}")
            x0.append(c.velocity)
            p0.append(c.velocity_sigma**2)
        else:
            vel.append(-1)
    sensors = []
    for s in program.sensors:
        T_o = unc.object_pose(objects[s.object])
        T_f = _cleaned(frames[s.frame])
        if s.kind == "pose":
            full = _pose_rows(T_f, T_o)
            rows = tuple(i for i in range(3) if ca.depends_on(full[i], unc.chi))
            h = full[list(rows)] if rows else ca.SX(0, 1)
            valid = ca.SX(1.0)
        else:
            h, valid = _range(T_f, T_o, s.radius)
            rows = (0,)
        H = ca.jacobian(h, unc.chi) if h.numel() else ca.SX(0, unc.nu)
        gate = s.gate if s.gate > 0 else DEFAULT_GATE.get(len(rows), 4.0)
        uses_q = bool(ca.depends_on(ca.vertcat(h, valid), q))
        sensors.append(SensorModel(s.name, s.kind, s.object, s.frame, READING_SIZE[s.kind],
                                   rows, s.noise, gate, s.rate, s.latency, s.radius, uses_q,
                                   h, H, valid, _frame_def(program, s.frame)))
    horizon = max(MIN_HORIZON_S, 2.0 * max((s.latency for s in program.sensors), default=0))
    # every reading of the horizon at the declared rates, and a margin for jitter
    buffer = sum(math.ceil(s.rate * horizon) + 2 for s in program.sensors) + 2
    return EstimatorModel(coords, unc.chi, tuple(vel), tuple(names), tuple(x0), tuple(p0),
                          tuple(c.drift**2 for c in coords), tuple(sensors), horizon,
                          buffer)


def u_prior(model: EstimatorModel) -> list[float]:
    """(2 nu,) ``[chi; chid]`` at the prior mean: what the tools evaluate a program at."""
    chi = list(model.x0[:model.nu])
    chid = [model.x0[v] if v >= 0 else 0.0 for v in model.velocity_of]
    return chi + chid


def sensor_functions(model: EstimatorModel, prefix: str, q: ca.SX) -> tuple[ca.Function, ...]:
    """One CasADi function per sensor, ``(q, chi) -> (h (m), H (m x nu) column-major,
    valid (1))``, named ``<prefix>_h<k>``."""
    out = []
    for k, s in enumerate(model.sensors):
        out.append(ca.Function(f"{prefix}_h{k}", [q, model.chi],
                               ca.cse([ca.densify(s.h), ca.densify(s.H), ca.densify(s.valid)]),
                               ["q", "chi"], ["h", "H", "valid"]))
    return tuple(out)


def manifest_entry(model: EstimatorModel) -> dict:
    """The manifest's ``estimator`` block (docs/uncertainty.md, "ABI")."""
    return {
        "state": list(model.state_names),
        "coordinates": [c.name for c in model.coordinates],
        "prior_mean": [float(v) for v in model.x0],
        "prior_sd": [math.sqrt(v) for v in model.p0],
        "motion": [{"coordinate": c.name, "model": c.motion, "drift": float(c.drift)}
                   for c in model.coordinates],
        "horizon_s": float(model.horizon),
        "buffer": int(model.buffer),
        "sensors": [{"name": s.name, "index": k, "kind": s.kind, "object": s.object,
                     "frame": s.frame, "frame_pose": dict(s.frame_def),
                     "reading": int(s.nz), "rows": list(s.rows),
                     "noise": [float(v) for v in s.noise], "gate": float(s.gate),
                     "rate_hz": float(s.rate), "latency_s": float(s.latency),
                     **({"radius": float(s.radius)} if s.kind == "range" else {}),
                     "uses_q": bool(s.uses_q)}
                    for k, s in enumerate(model.sensors)],
    }
