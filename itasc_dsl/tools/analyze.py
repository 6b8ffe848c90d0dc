"""Static analysis of a spec at one configuration (``itascc analyze``).

At a joint configuration ``q`` (default: the spec's initial one), a time ``tau`` into every
phase and the default runtime parameters, this evaluates the symbolic problem's rows
``lb <= A qdot <= ub`` (docs/formulation.md) and tells, per phase and priority level:

- the **rank** of the level's rows, the rank they **add** to the levels above, and the
  **degrees of freedom left** for the levels below;
- which constraints are **redundant** (their rows depend on rows before them and ask for
  nothing new) or **conflict** (dependent rows whose desired velocities cannot all hold);
- the **smallest singular value** of the level's rows in the null space of the levels
  above (how close the level is to losing rank: joint velocities grow like 1/sigma);
- **chains near a singular point** (cylindrical r ~ 0, spherical poles and centre, the
  gimbal lock of the orientation angles) and **indices near a kinematic singularity**
  (small sigma_min of the index's twist Jacobian).

Definitions (also in docs/analyze.md). Rows are scaled to unit norm before any rank
decision, so that metres and radians weigh alike: a row ``a`` becomes ``a / |a|`` and its
bounds ``lb / |a|``, ``ub / |a|`` (a joint velocity). A set of rows has rank r when r of
its singular values exceed ``RANK_TOL``. A band row is *binding* when ``qdot = 0`` does
not satisfy it with a margin (the output is on or outside its band); a free band takes no
degree of freedom, so ``adds`` and ``dof left`` count binding rows only (``rank`` counts
every row of the level). Rows are then taken in the cascade's order (levels, then
constraints, then rows): a row whose unit vector raises the rank of the rows before it is
independent; a dependent row is ``a_i = sum_j c_j a_j`` over the independent rows before
it, which allow ``a_i qdot`` anywhere in ``sum_j c_j [lb_j, ub_j]``: if that interval
misses ``[lb_i, ub_i]`` by more than ``CONFLICT_TOL`` the row *conflicts*, if it lies
inside the row is *redundant*. The joint velocity bounds are not part of these counts (a
joint at a position limit is listed instead).

The analysis is a function returning an immutable :class:`Analysis`; ``analyze_text.py``
presents it (``render_text``, and ``to_plain`` for YAML and JSON); ``configuration.py``
reads the configuration given on the command line.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..front import ir
from ..model.chains import CHAIN_KINDS, UnsupportedChain
from ..model.chains import resolve as resolve_chain
from ..symbolic.numeric import evaluate, index_jacobians
from ..symbolic.problem import SymbolicProblem
from .configuration import BadConfiguration

#: singular values of unit-norm rows at or below this count as zero (rank decisions)
RANK_TOL = 1e-6
#: a dependent row conflicts when its desired velocity misses what the rows it depends on
#: allow by more than this (after scaling to a unit row: a joint velocity, rad/s or m/s)
CONFLICT_TOL = 1e-6
#: a level whose smallest singular value (in the null space above) is below this is
#: ill-conditioned: a unit error rate needs joint velocities of about 1/sigma
ILL_CONDITIONED = 1e-2
#: a row with a norm below this does not depend on q at this configuration
ZERO_ROW = 1e-9
#: a chain whose distance to its singular axis or point is below this (m) is near it
NEAR_DISTANCE = 0.01
#: a chain whose middle orientation angle is within this of +-pi/2 is near its gimbal lock
NEAR_LOCK = math.radians(5.0)
#: an index whose twist Jacobian's smallest singular value is below this is near a
#: kinematic singularity (m/rad for the linear rows, rad/rad for the angular ones)
NEAR_SINGULAR_INDEX = 1e-2
#: a band row is free when qdot = 0 satisfies it with at least this margin (unit rows)
FREE_MARGIN = 1e-9


@dataclass(frozen=True)
class Dependency:
    """Rows of one constraint that depend on rows before them (in the cascade's order)."""

    constraint: str
    level: int
    kind: str  # "conflict" | "redundant" | "zero" (rows that do not depend on q here)
    rows: int  # how many of its rows
    of: int  # its number of rows
    on: tuple[tuple[str, int], ...]  # (constraint, level) whose rows they combine
    gap: float  # largest miss of a conflicting row, in its output's units per second
    unit: str  # of gap: "m/s", "rad/s" or "1/s"
    # the constraint's gain (1/s) at the default parameters, None if not constant: a
    # conflict's gap / gain is how far apart the rows' targets are (m, rad)
    gain: float | None = None


@dataclass(frozen=True)
class LevelAnalysis:
    level: int
    constraints: tuple[str, ...]  # active at this level, in spec order
    free_bands: tuple[str, ...]  # band constraints none of whose rows is binding
    rows: int
    rank: int  # of all the level's rows alone
    adds: int  # rank its binding rows add to the binding rows of the levels above
    dof_left: int  # n - rank of the binding rows of this level and every level above
    sigma: tuple[float, ...]  # singular values of the binding unit rows, projected onto
    # the null space of the binding rows above; descending
    dependencies: tuple[Dependency, ...]
    # the least-norm joint velocities that meet this level's binding rows (least squares)
    # and keep the levels above: the largest |qdot_j| / velocity limit_j, and that joint
    speed: float = 0.0
    speed_joint: str = ""

    @property
    def sigma_min(self) -> float:
        """Smallest singular value the level uses (nan if it has no binding rows)."""
        used = [s for s in self.sigma if s > RANK_TOL]
        return min(used) if used else math.nan


@dataclass(frozen=True)
class ChainSingularity:
    """A chain near one of its singular points, and which coordinates are lost there."""

    chain: str
    where: str  # "axis" | "pole" | "centre" | "gimbal lock"
    coordinate: str  # what measures the distance: "grasp.r", "sph.rho sin(polar)", ...
    distance: float  # m, or rad from +-pi/2 for the gimbal lock
    undefined: tuple[str, ...]  # outputs undefined at the singular point
    row_norm: float  # largest |dy/dq| of those outputs here (grows like 1/distance)
    kink: str = ""  # the output with no gradient at the singular point itself (r on the axis)


@dataclass(frozen=True)
class IndexCondition:
    """Singular values of an index's (weighted) twist Jacobian: J W^-1/2 (6, k)."""

    index: str
    value: float
    sigma_min: float
    sigma_max: float
    weakest: tuple[float, ...]  # (6,) unit twist [v; w] in the index's `in` frame that
    # needs the largest joint velocity (left singular vector of sigma_min)
    alignment: float  # |weakest . direction|: 1 when the index's direction is the weak one;
    # -1 for an index without a direction (yoshikawa)

    @property
    def near_singular(self) -> bool:
        return self.sigma_min < NEAR_SINGULAR_INDEX


@dataclass(frozen=True)
class PhaseAnalysis:
    name: str
    levels: tuple[LevelAnalysis, ...]
    chains: tuple[ChainSingularity, ...]  # those whose undefined outputs the phase uses
    indices: tuple[IndexCondition, ...]  # near-singular indices the phase uses
    outputs: tuple[str, ...] = ()  # every output its active constraints name

    @property
    def conflicts(self) -> tuple[Dependency, ...]:
        return tuple(d for lv in self.levels for d in lv.dependencies
                     if d.kind == "conflict")

    @property
    def redundant(self) -> tuple[Dependency, ...]:
        return tuple(d for lv in self.levels for d in lv.dependencies
                     if d.kind == "redundant")


@dataclass(frozen=True)
class Analysis:
    spec: str
    joint_names: tuple[str, ...]
    q: tuple[float, ...]  # SI
    q_origin: str  # "the initial configuration", "the given configuration", ...
    tau: float
    phases: tuple[PhaseAnalysis, ...]
    chains: tuple[ChainSingularity, ...]  # every chain near a singular point
    indices: tuple[IndexCondition, ...]  # every index
    joints_at_limits: tuple[tuple[str, str], ...]  # (joint, "lower" | "upper" | "outside")
    tolerances: dict = field(default_factory=dict)

    @property
    def nq(self) -> int:
        return len(self.q)


# ---- configurations -------------------------------------------------------------------------

def analyze(program: ir.TaskProgram, q: Sequence[float] | None = None, tau: float = 0.0,
            phases: Sequence[str] | None = None, q_origin: str | None = None,
            problem: SymbolicProblem | None = None) -> Analysis:
    """Analyse ``program`` at ``q`` (n,) SI (default: its initial configuration), ``tau``
    seconds into each phase (default every phase), at the default parameters. ``y0`` (the
    outputs at the phase start, for ``hold`` and ``by`` targets) is y(q)."""
    from ..symbolic.lower import lower

    if problem is None:
        problem = lower(program)
    n = program.nq
    qv = (np.array([j.initial for j in program.joints], float) if q is None
          else np.asarray(q, float).reshape(-1))
    if qv.size != n:
        raise BadConfiguration(f"q must have {n} entries, got {qv.size}")
    ev = _Evaluator(problem, program, qv, tau)
    names = [ph.name for ph in program.phases]
    chosen = names if phases is None else list(phases)
    for name in chosen:
        if name not in names:
            raise BadConfiguration(f"no phase `{name}`")
    chains = _chain_singularities(program, ev)
    indices = _index_conditions(program, index_jacobians(program, qv, ev.p))
    near_indices = tuple(c for c in indices if c.near_singular)
    quantity = {o.name: o.quantity for o in program.outputs}
    by_name = {c.name: c for c in program.constraints}
    results = []
    for ph_ir, ph in zip(program.phases, problem.phases, strict=True):
        if ph_ir.name not in chosen:
            continue
        # the rows' columns are qdot's: NV (program.nv), one per velocity
        levels = _phase_levels(problem, ph.active, ev, program.nv, quantity)
        used = {o for ci in ph.active for o in by_name[problem.constraints[ci].name].outputs}
        results.append(PhaseAnalysis(
            ph_ir.name, levels,
            tuple(c for c in chains if (set(c.undefined) | {c.kink}) & used),
            tuple(c for c in near_indices if c.index in used),
            tuple(o.name for o in program.outputs if o.name in used)))
    at_limits = []
    for j, v in zip(program.joints, qv, strict=True):
        span = max(j.upper - j.lower, 1e-12) if math.isfinite(j.upper - j.lower) else 1.0
        if v < j.lower or v > j.upper:
            at_limits.append((j.name, "outside"))
        elif v - j.lower <= 1e-6 * span:
            at_limits.append((j.name, "lower"))
        elif j.upper - v <= 1e-6 * span:
            at_limits.append((j.name, "upper"))
    return Analysis(
        spec=program.source, joint_names=tuple(j.name for j in program.joints),
        q=tuple(float(v) for v in qv),
        q_origin=q_origin or ("the initial configuration" if q is None
                              else "the given configuration"),
        tau=float(tau), phases=tuple(results), chains=chains, indices=indices,
        joints_at_limits=tuple(at_limits),
        tolerances={"rank": RANK_TOL, "conflict": CONFLICT_TOL,
                    "ill_conditioned": ILL_CONDITIONED, "near_distance_m": NEAR_DISTANCE,
                    "near_lock_rad": NEAR_LOCK, "near_singular_index": NEAR_SINGULAR_INDEX})


class _Evaluator:
    """The problem's values at one configuration (``symbolic.numeric.evaluate``) and the
    position part of the hard bounds."""

    def __init__(self, problem: SymbolicProblem, program: ir.TaskProgram, q: np.ndarray,
                 tau: float) -> None:
        values = evaluate(problem, q, tau)
        self.p, self.y, self.dy_dq = values.p, values.y, values.dy_dq
        self.rows = list(values.rows)
        self.lo, self.hi = values.lo, values.hi
        # the position part of the hard bounds, K_lim (q_min - q) <= qdot <= K_lim
        # (q_max - q): a joint row it excludes conflicts with the limits (the velocity
        # limits only make a level wait)
        # per velocity (qdot's entries): the limits of the coordinate it moves, if any
        k = program.limit_gain
        lo, hi = [], []
        for v in program.dofs:
            j = program.joints[v.coordinate] if v.coordinate >= 0 else None
            qv = q[v.coordinate] if j is not None else 0.0
            lo.append(k * (j.lower - qv) if j is not None and math.isfinite(j.lower)
                      else -np.inf)
            hi.append(k * (j.upper - qv) if j is not None and math.isfinite(j.upper)
                      else np.inf)
        self.pos_lo, self.pos_hi = np.array(lo), np.array(hi)
        self.vmax = np.array([v.limit for v in program.dofs], float)
        params = {prm.name: prm.default[0] for prm in program.parameters if prm.size == 1}
        self.gains = {c.name: _constant(c.gain, params) for c in program.constraints}
        self.output_at = {name: k for k, name in enumerate(problem.output_names)}


def _constant(e: ir.Expr, params: dict[str, float]) -> float | None:
    """The value of a gain expression at the default parameters; None if it has none."""
    if isinstance(e, ir.Num):
        return e.value
    if isinstance(e, ir.ParamRef):
        return params.get(e.name)
    args = [_constant(a, params) for a in e.args]
    if any(a is None for a in args):
        return None
    ops = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
           "/": lambda a, b: a / b if b else math.nan, "neg": lambda a: -a}
    return ops[e.op](*args) if e.op in ops else None


def _rank(M: np.ndarray) -> int:
    if M.size == 0:
        return 0
    return int(np.sum(np.linalg.svd(M, compute_uv=False) > RANK_TOL))


def _unit(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    norms = np.linalg.norm(A, axis=1)
    safe = np.where(norms > ZERO_ROW, norms, 1.0)
    return A / safe[:, None], norms


def _phase_levels(problem: SymbolicProblem, active: Sequence[int], ev: _Evaluator, n: int,
                  quantity: dict[str, str]) -> tuple[LevelAnalysis, ...]:
    """Rank, DOF and dependencies of each level of one phase (see the module docstring)."""
    levels = sorted({problem.constraints[ci].level for ci in active})
    unit_of = {"length": "m/s", "angle": "rad/s"}
    binding_above = np.zeros((0, n))
    x = np.zeros(n)  # least-norm qdot meeting the binding rows of the levels so far
    basis: list[list] = []  # [unit row, lb, ub, owners]: the independent rows so far
    out = []
    for level in levels:
        members = [ci for ci in sorted(active) if problem.constraints[ci].level == level]
        all_rows, binding, targets = [], [], []
        findings: dict[tuple[int, str], dict] = {}
        free_bands = []
        for ci in members:
            c = problem.constraints[ci]
            A, lb, ub = ev.rows[ci]
            U, norms = _unit(A)
            outputs = problem.constraint_meta[ci]["outputs"] if problem.constraint_meta \
                else []
            any_binding = False
            for i in range(A.shape[0]):
                row_unit = unit_of.get(quantity.get(outputs[i], "plain"), "1/s") \
                    if i < len(outputs) else "1/s"
                scale = norms[i] if norms[i] > ZERO_ROW else 1.0
                lo_i, hi_i = lb[i] / scale, ub[i] / scale
                all_rows.append(U[i])
                if norms[i] <= ZERO_ROW:
                    if not lb[i] <= 0.0 <= ub[i]:
                        _note(findings, ci, "conflict", (), max(lb[i], -ub[i]), row_unit,
                              A.shape[0])
                        any_binding = True  # asks for a motion: not a free band
                    else:
                        _note(findings, ci, "zero", (), 0.0, row_unit, A.shape[0])
                    continue
                # (an equality whose `while` does not hold has unbounded rows: free too)
                free = ((c.kind == "band" or (np.isinf(lo_i) and np.isinf(hi_i)))
                        and lo_i < -FREE_MARGIN and hi_i > FREE_MARGIN)
                if not free:
                    binding.append(U[i])
                    targets.append(min(max(0.0, lo_i), hi_i))  # the least motion it needs
                    any_binding = True
                joint_gap, j = _against_bounds(U[i], lo_i, hi_i, ev.pos_lo, ev.pos_hi)
                if joint_gap > CONFLICT_TOL:  # a joint row the position limits exclude
                    _note(findings, ci, "conflict", (-1 - j,), joint_gap * scale, row_unit,
                          A.shape[0])
                dependent, on, gap, inside = _dependency(basis, U[i], lo_i, hi_i, ci)
                if not dependent:
                    basis.append([U[i], lo_i, hi_i, {ci}])
                elif gap > CONFLICT_TOL:
                    _note(findings, ci, "conflict", on, gap * scale, row_unit, A.shape[0])
                elif inside:
                    _note(findings, ci, "redundant", on, 0.0, row_unit, A.shape[0])
            if c.kind == "band" and not any_binding:
                free_bands.append(c.name)
        B = np.array(binding).reshape(-1, n)
        stacked = np.vstack([binding_above, B])
        rank_above, rank_now = _rank(binding_above), _rank(stacked)
        sigma: tuple[float, ...] = ()
        if B.shape[0]:
            N = _null_space(binding_above, n)
            sigma = tuple(float(s) for s in np.linalg.svd(B @ N, compute_uv=False)) \
                if N.shape[1] else tuple(0.0 for _ in range(min(B.shape)))
            if N.shape[1] and max(sigma) > RANK_TOL:
                # directions the level does not add (singular values <= RANK_TOL) stay put
                z = np.linalg.lstsq(B @ N, np.array(targets) - B @ x,
                                    rcond=RANK_TOL / max(sigma))[0]
                x = x + N @ z
        ratio = np.abs(x) / ev.vmax
        worst = int(np.argmax(ratio))
        deps = []
        for (ci, kind), f in findings.items():
            on = tuple((problem.constraints[j].name, problem.constraints[j].level) if j >= 0
                       else (problem.qdot_names[-1 - j], 0)  # level 0: the hard bounds
                       for j in sorted(f["on"], key=lambda j: (j >= 0, abs(j))))
            name = problem.constraints[ci].name
            deps.append(Dependency(name, level, kind, f["rows"], f["of"], on, f["gap"],
                                   f["unit"], ev.gains.get(name)))
        deps.sort(key=lambda d: ({"conflict": 0, "redundant": 1, "zero": 2}[d.kind],
                                 members.index(next(ci for ci in members
                                                    if problem.constraints[ci].name
                                                    == d.constraint))))
        out.append(LevelAnalysis(
            level, tuple(problem.constraints[ci].name for ci in members), tuple(free_bands),
            len(all_rows), _rank(np.array(all_rows).reshape(-1, n)), rank_now - rank_above,
            n - rank_now, sigma, tuple(deps), float(ratio[worst]),
            problem.qdot_names[worst]))
        binding_above = stacked
    return tuple(out)


def _against_bounds(u: np.ndarray, lo: float, hi: float, qlo: np.ndarray, qhi: np.ndarray,
                    ) -> tuple[float, int]:
    """For a unit row along one joint (+-e_j): how far its band [lo, hi] misses what the
    bounds [qlo_j, qhi_j] allow, and j; (0, -1) for any other row."""
    big = np.flatnonzero(np.abs(u) > 1e-12)
    if big.size != 1:
        return 0.0, -1
    j = int(big[0])
    low, high = sorted((u[j] * qlo[j], u[j] * qhi[j]))
    return max(0.0, lo - high, low - hi), j


def _note(findings: dict, ci: int, kind: str, on: Sequence[int], gap: float, unit: str,
          of: int) -> None:
    f = findings.setdefault((ci, kind), {"rows": 0, "of": of, "on": set(), "gap": 0.0,
                                         "unit": unit})
    f["rows"] += 1
    f["on"].update(on)
    if gap > f["gap"]:
        f["gap"], f["unit"] = float(gap), unit


def _dependency(basis: list[list], a: np.ndarray, lo: float, hi: float, ci: int,
                ) -> tuple[bool, tuple[int, ...], float, bool]:
    """Whether unit row a depends on the basis rows ([unit row, lo, hi, owners]); then the
    constraints it combines, how far its band [lo, hi] misses what they allow, and whether
    that lies inside [lo, hi]. A dependent row that is a multiple of one basis row and
    narrows it (an equality inside a band) narrows that row's interval for the rows after
    it."""
    if not basis:
        return False, (), 0.0, False
    B = np.array([b[0] for b in basis])
    if _rank(np.vstack([B, a])) > _rank(B):
        return False, (), 0.0, False
    c = np.linalg.lstsq(B.T, a, rcond=None)[0]
    low = high = 0.0
    on: list[int] = []
    used = []
    for j, (cj, (_row, lj, uj, owners)) in enumerate(zip(c, basis, strict=True)):
        if abs(cj) <= 1e-9:
            continue
        used.append(j)
        on.extend(sorted(owners))
        a_, b_ = cj * lj, cj * uj
        low += min(a_, b_)
        high += max(a_, b_)
    gap = max(0.0, lo - high, low - hi)
    inside = lo - CONFLICT_TOL <= low and high <= hi + CONFLICT_TOL
    if len(used) == 1 and gap <= CONFLICT_TOL and not inside:
        j, cj = used[0], c[used[0]]
        nlo, nhi = sorted((lo / cj, hi / cj))
        basis[j][1] = max(basis[j][1], nlo)
        basis[j][2] = min(basis[j][2], nhi)
        basis[j][3].add(ci)  # the narrowed row now speaks for this constraint too
    return True, tuple(dict.fromkeys(on)), gap, inside


def _null_space(A: np.ndarray, n: int) -> np.ndarray:
    """Orthonormal (n, n - rank) basis of {x : A x = 0}, rank at RANK_TOL."""
    if A.shape[0] == 0:
        return np.eye(n)
    U, _ = _unit(A)
    _u, s, vt = np.linalg.svd(U)
    rank = int(np.sum(s > RANK_TOL))
    return vt[rank:].T


# ---- chains and indices ---------------------------------------------------------------------


def _chain_kind(chain: ir.Chain) -> str:
    """The geometry of a chain's coordinates (a custom chain equal to a catalogue chain
    has that chain's), or ``custom``."""
    try:
        geometry = resolve_chain(chain.chain_type, chain.motions).geometry
    except UnsupportedChain:
        return "custom"
    return geometry if geometry in CHAIN_KINDS else "custom"


def _chain_singularities(program: ir.TaskProgram, ev: _Evaluator,
                         ) -> tuple[ChainSingularity, ...]:
    found = []
    for chain in program.chains:
        names = [f"{chain.name}.{c}" for c in chain.coordinates]
        if any(n not in ev.output_at for n in names):
            continue
        y = [ev.y[ev.output_at[n]] for n in names]
        kind = _chain_kind(chain)
        checks: list[tuple[str, str, float, tuple[int, ...], str]] = []
        if kind == "cylindrical":
            checks.append(("axis", names[2], abs(y[2]), (1, 3, 4, 5), names[2]))
        elif kind == "spherical":
            checks.append(("centre", names[2], abs(y[2]), (0, 1, 3, 4, 5), names[2]))
            checks.append(("pole", f"{names[2]} sin({chain.coordinates[1]})",
                           abs(y[2] * math.sin(y[1])), (0, 3, 4, 5), names[1]))
        if kind == "pose":  # a rotation vector: no lock, but r and -r meet at a half turn
            half = math.pi - math.sqrt(y[3] ** 2 + y[4] ** 2 + y[5] ** 2)
            if half < NEAR_LOCK:
                checks.append(("gimbal lock", f"pi - |({', '.join(names[3:])})|", half,
                               (3, 4, 5), ""))
        else:
            lock = abs(math.pi / 2 - abs(y[4]))
            if lock < NEAR_LOCK:
                checks.append(("gimbal lock", f"pi/2 - |{names[4]}|", lock, (3, 5), ""))
        for where, coordinate, distance, lost, kink in checks:
            if where != "gimbal lock" and distance >= NEAR_DISTANCE:
                continue
            if where == "pole" and any(c.chain == chain.name and c.where == "centre"
                                       for c in found):
                continue
            undefined = tuple(names[k] for k in lost)
            norm = max(float(np.linalg.norm(ev.dy_dq[ev.output_at[u]])) for u in undefined)
            found.append(ChainSingularity(chain.name, where, coordinate, float(distance),
                                          undefined, norm, kink))
    return tuple(found)


def _index_conditions(program: ir.TaskProgram, jacobians: dict[str, np.ndarray],
                      ) -> tuple[IndexCondition, ...]:
    out = []
    for index in program.indices:
        cols = index.joints
        Jw = jacobians[index.name] / np.sqrt(np.asarray(index.weights, float))[None, :]
        u, s, _vt = np.linalg.svd(Jw)
        r = min(6, len(cols))  # the rank the Jacobian has away from singularities
        weakest = u[:, r - 1]
        full = s[:r]
        x = np.asarray(index.direction, float)
        damp = index.damping ** 2
        if index.kind == "yoshikawa":  # sqrt(det), in the task space the joints span
            G = Jw @ Jw.T if len(cols) >= 6 else Jw.T @ Jw
            value = float(np.sqrt(np.linalg.det(G + damp * np.eye(G.shape[0]))))
            out.append(IndexCondition(index.name, value, float(full.min()),
                                      float(full.max()), tuple(float(v) for v in weakest),
                                      -1.0))  # no direction
            continue
        if len(cols) < 6:  # measured in the task space the joints span (docs/language.md)
            J, w = jacobians[index.name], np.asarray(index.weights, float)
            g = J.T @ x
            v = np.linalg.solve(J.T @ J + damp * np.diag(w), g)
            value = float(v @ (w * v) / max(float(g @ v), 1e-300))
        else:
            value = float(x @ np.linalg.solve(Jw @ Jw.T + damp * np.eye(6), x))
        out.append(IndexCondition(index.name, value, float(full.min()), float(full.max()),
                                  tuple(float(v) for v in weakest),
                                  float(abs(weakest @ x))))
    return tuple(out)


# ---- presentation ---------------------------------------------------------------------------
