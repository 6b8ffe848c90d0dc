"""The symbolic control problem that lowering builds and synthesis turns into functions.

``lower`` turns a checked task program into a :class:`SymbolicProblem`: every constraint
becomes :class:`Rows` (``lb <= A qdot <= ub`` with a priority level and a weight), phases
select which constraints are active, and conditions (``1.0``/``0.0``) trigger transitions.
The constants of the QP cascade's formulation (docs/abi.md, "The QP cascade") are here
too, since the generated C, the manifest and the reference step function share them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import casadi as ca

# -- formulation constants (docs/abi.md, "The QP cascade") ----------------------------
#: weight of qdot' W_q qdot in every priority level's QP (relative to row weights ~ 1)
EPS = 1e-6
#: a higher level's row keeps its found slack up to this absolute tolerance (y units / s)
FIX_TOL = 1e-9
#: DAQP primal feasibility tolerance (absolute, in the units of A qdot)
PRIMAL_TOL = 1e-9
#: a pinned equality row is "dependent" when its residual after projection on the rows
#: pinned before it has squared norm <= DEP_TOL * its squared norm (relative 1e-5)
DEP_TOL = 1e-10
#: DAQP's zero tolerance on pivots of its LDL' factors (its default)
ZERO_TOL = 1e-11
#: a band row whose |slack| is at most this counts as met: it stays an inequality for the
#: levels below (else it keeps its value as an equality). Far above the solver's accuracy
#: (~1e-9), so that rounding never flips the decision, and far below RELAX_TOL.
MET_TOL = 1e-7
#: widening of inherited inequalities when DAQP declines a stage the first time
RETRY_TOL = 1e-7
#: a level whose largest |slack| exceeds this (y units / s) is reported as relaxed
RELAX_TOL = 1e-5
#: any bound with |value| >= BIG is "no bound" (ca.inf is accepted too)
BIG = 1e20
#: step damping of a relaxed level (docs/abi.md): mu_k >= STEP_DAMPING h max w_i |s_i|
#: over the level's rows whose A depends on q, |s_i| their slacks at the previous step
#: (same phase) and h the time since it. It
#: keeps the explicit step q += h qdot stable where an unreachable demand meets a
#: singular direction (the velocity along it has slope ~ w |s| d(sigma)/dq / mu, which
#: overshoots once h times that exceeds 2); d(sigma)/dq was ~0.2 (row units per rad) on
#: the LWR, so 1 leaves a margin of ~10.
STEP_DAMPING = 1.0
#: h is capped here (s) so that a long pause does not make mu absurd
STEP_H_MAX = 1.0
#: a joint reading outside its window is a sensor fault, rejected (REJECTED_INPUT) before
#: it can latch `hold` / `by` start values: the window is the joint's range widened by
#: its width, at least READING_MARGIN (2 pi rad, or 1 m for a prismatic joint), on each
#: side, and never beyond +-READING_MAX (where sin and cos would lose all precision)
READING_MARGIN = {"angle": 6.283185307179586, "length": 1.0}
READING_MAX = 1e9


def reading_window(lower: float, upper: float, quantity: str) -> tuple[float, float]:
    """The accepted readings [lo, hi] of a joint with limits [lower, upper] (rad or m;
    +-inf where it has none) and quantity 'angle' or 'length'."""
    width = upper - lower if math.isfinite(lower) and math.isfinite(upper) else 0.0
    margin = max(width, READING_MARGIN[quantity])
    lo = lower - margin if math.isfinite(lower) else -READING_MAX
    hi = upper + margin if math.isfinite(upper) else READING_MAX
    return max(lo, -READING_MAX), min(hi, READING_MAX)


def iteration_cap(n_vars: int, n_cons: int) -> int:
    """DAQP iteration limit of one QP: generous for an active-set method, but finite."""
    return 50 + 4 * (n_vars + n_cons)


class ControllerError(Exception):
    """The symbolic problem is malformed (shapes, indices, names)."""


@dataclass(frozen=True)
class Rows:
    """One constraint of the spec: ``m`` rows ``lb <= A qdot <= ub`` at priority ``level``."""

    name: str
    level: int  # 1..L, 1 highest
    kind: str  # 'equality' | 'band'
    A: ca.SX  # (m, n)
    lb: ca.SX  # (m, 1); -inf / <= -BIG: no lower bound
    ub: ca.SX  # (m, 1); +inf / >= BIG: no upper bound
    weight: float | ca.SX = 1.0  # scalar or (m, 1), > 0
    # Levenberg-Marquardt damping of the level: its QP costs sum w s^2 + mu |qdot|_Wq^2
    # with mu = max(EPS, damping^2) over the level's active constraints
    damping: float = 0.0


@dataclass(frozen=True)
class Phase:
    name: str
    active: tuple[int, ...]  # indices into SymbolicProblem.constraints
    transitions: tuple[tuple[int, int], ...] = ()  # (target phase, condition index)
    finish: int = -1  # condition index of `finish when` (status DONE), -1 for none


@dataclass(frozen=True)
class CollisionPair:
    """A pair of collision shapes (indices into CollisionProblem's shapes) whose distance
    the generated C evaluates: the avoidance row ``row`` (index into the constraints;
    -1 for a pair that only a clearance output uses) with the distance its rows hold
    (``margin``: the statement's margin plus its allowance), activation distance (m) and
    gain (1/s)."""

    a: int
    b: int
    row: int = -1
    margin: float = 0.0
    activation: float = 0.0
    gain: float = 0.0


@dataclass(frozen=True)
class CollisionProblem:
    """What the generated C needs to evaluate distances only for the pairs that are near
    (docs/collision.md, "In the generated C"): the shapes' kinds and sizes, their world
    poses ``poses`` (12, ns: column s is R (column-major) then p of shape s's frame, SX of
    q and p) and twist Jacobians ``jacobians`` (6, n ns: columns s n .. s n + n - 1 are
    shape s's [v of its frame's origin; w] per unit of qdot, zero for a shape no joint
    moves), the pairs,
    and the clearance outputs as (output index, pair indices).

    The constraints of the avoidance rows and the clearance entries of ``y`` keep their
    full CasADi expressions in the SymbolicProblem (for Python-side evaluation: analyze,
    the reference step, the tests); synthesis leaves them out of the generated CasADi
    functions and the C fills them from these."""

    names: tuple[str, ...]
    kinds: tuple[str, ...]
    sizes: tuple[tuple[float, ...], ...]
    moves: tuple[bool, ...]
    poses: ca.SX
    jacobians: ca.SX
    pairs: tuple[CollisionPair, ...]
    clearances: tuple[tuple[int, tuple[int, ...]], ...]


@dataclass(frozen=True)
class ParamCheck:
    """A value that a constraint reads from runtime parameters and that the language
    requires to be positive (its gain, weight or speed cap: symbolic/param_checks.py);
    the controller refuses a step whose p makes it not (REJECTED_INPUT, docs/abi.md)."""

    constraint: int  # index into SymbolicProblem.constraints (the manifest's order)
    option: str  # "gain" | "weight" | "speed"
    expression: str  # as the IR prints it: `k`, `(2 * k)`
    parameters: tuple[int, ...]  # the entries of p it reads


@dataclass(frozen=True)
class SymbolicProblem:
    name: str
    q: ca.SX  # (n, 1)
    p: ca.SX  # (np, 1)
    tau: ca.SX  # scalar, time since the current phase started
    joint_names: tuple[str, ...]
    param_names: tuple[str, ...]
    param_defaults: tuple[float, ...]
    param_groups: tuple[tuple[str, str, int, int], ...]  # (name, meaning, start, length)
    output_names: tuple[str, ...]
    y: ca.SX  # (ny, 1)
    constraints: tuple[Rows, ...]
    qdot_lo: ca.SX  # (n, 1), functions of q (and p)
    qdot_hi: ca.SX  # (n, 1)
    joint_weights: tuple[float, ...]  # (n,) W_q diagonal
    phases: tuple[Phase, ...]
    conditions: ca.SX  # (nc, 1), functions of q, p, tau
    constraint_meta: tuple[dict, ...] = ()
    spec_source: str = ""
    extra_manifest: dict = field(default_factory=dict)
    # (ny, 1) outputs at the start of the current phase, for relative targets (`hold`,
    # `ramp by`); None: no row depends on it
    y0: ca.SX | None = None
    # (n,) accepted joint readings [lo, hi] (reading_window); empty: +-READING_MAX
    reading_windows: tuple[tuple[float, float], ...] = ()
    # the previous step: (qdot_prev (n, 1), acc_prev (n, 1), h (1, 1)) symbols, which
    # acceleration and jerk limits and rate conditions read; None: nothing reads them
    motion: tuple[ca.SX, ca.SX, ca.SX] | None = None
    # (nm, 1) the monitors latched at the previous step (0 or 1), and the condition index
    # of each monitor; None: no monitors
    monitors: ca.SX | None = None
    monitor_conditions: tuple[int, ...] = ()
    monitor_names: tuple[str, ...] = ()
    # the hard bounds without acceleration and jerk limits (the safe qdot's), functions of
    # q and p; None: qdot_lo and qdot_hi are those
    safe_bounds: tuple[ca.SX, ca.SX] | None = None
    # geometric uncertainty (docs/uncertainty.md): (2 nu, 1) [chi_u; chi_u rates], an
    # input of the outputs and rows that the generated estimator fills, and the
    # estimator's description (symbolic.estimation.EstimatorModel); None without one
    u: ca.SX | None = None
    estimator: Any = None
    # qdot's names when qdot is not the rate of q (NV != NQ, or locked joints: A, the
    # bounds and the weights have one column / entry per velocity); empty: qdot is the
    # rate of q, named as q (joint_names)
    velocity_names: tuple[str, ...] = ()
    # how q and qdot line up joint by joint (lower._blocks), for integration; empty: q and
    # qdot entry by entry
    configuration: tuple[dict, ...] = ()
    # (n, 1) W_q's diagonal as a function of p when some joint weights are runtime
    # parameters (`weight arm = w_arm`); None: joint_weights (which then hold the
    # parameters' defaults) are constants
    joint_weight_expr: ca.SX | None = None
    # collision avoidance rows and clearance outputs, evaluated by the C (docs/collision.md)
    collision: CollisionProblem | None = None
    # (NT, 1) the table of tunable values (front/tunable.py: gains, targets, band bounds,
    # limits), the last input of the data and bounds functions, and where its entries
    # came from (front.tunable.TunableSplit); None: every value is folded
    tunable: ca.SX | None = None
    tunable_split: Any = None
    # the outputs that are configuration indices: their gradient is taken in reverse mode
    # (indices.output_jacobian), in the outputs function's dy/dq as in the rows
    index_outputs: tuple[int, ...] = ()
    # (k, 1) the values of `param_check_info`, functions of p alone; None: no constraint
    # reads a gain, weight or speed cap from a runtime parameter
    param_checks: ca.SX | None = None
    param_check_info: tuple[ParamCheck, ...] = ()

    @property
    def nv(self) -> int:
        """Length of qdot: the columns of every row's A."""
        return len(self.velocity_names) if self.velocity_names else self.q.numel()

    @property
    def nt(self) -> int:
        """Entries of the table of tunable values (0: none)."""
        return 0 if self.tunable is None else self.tunable.numel()

    @property
    def tunable_values(self) -> tuple[float, ...]:
        """(NT,) the table's entries."""
        return tuple(self.tunable_split.values) if self.nt else ()

    @property
    def qdot_names(self) -> tuple[str, ...]:
        return self.velocity_names or self.joint_names
