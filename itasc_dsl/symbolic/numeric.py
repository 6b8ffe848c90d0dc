"""The symbolic problem evaluated at one configuration, as numpy arrays (for ``analyze``).

The tools stage asks questions about a spec at a configuration (ranks, conflicts,
singularities); this module answers them with numbers so that the tools never touch
CasADi themselves.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..front import ir
from .problem import BIG, SymbolicProblem

__all__ = ["ProblemValues", "evaluate", "index_jacobians"]


@dataclass(frozen=True)
class ProblemValues:
    """The problem's rows and outputs at one (q, p, tau, y0); p the defaults, y0 = y(q).

    ``rows[k]`` is constraint k's ``(A (m, n), lb (m,), ub (m,))`` with +-inf where a
    bound is absent; ``y`` (ny,), ``dy_dq`` (ny, n); ``lo``, ``hi`` (n,) the hard qdot
    bounds; ``p`` (np,) the parameters used."""

    p: np.ndarray
    y: np.ndarray
    dy_dq: np.ndarray
    rows: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]
    lo: np.ndarray
    hi: np.ndarray


def _column(x, m: int) -> ca.SX:
    x = ca.SX(x)
    return ca.repmat(x, m, 1) if x.numel() == 1 and m != 1 else x


def evaluate(problem: SymbolicProblem, q: np.ndarray, tau: float) -> ProblemValues:
    """Every constraint's rows, the outputs and their Jacobian, and the hard bounds at
    ``q`` (n,), ``tau`` seconds into the phase, at the default parameters."""
    pr = problem
    p = np.array(pr.param_defaults, float)
    args, vals = [pr.q, pr.p, pr.tau], [q, p, float(tau)]
    if pr.motion is not None:  # the robot at rest, and the bounds without acceleration
        n = pr.nv             # and jerk limits (those describe the motion, not q)
        args += list(pr.motion)
        vals += [np.zeros(n), np.zeros(n), 0.0]
    if pr.monitors is not None:
        args.append(pr.monitors)
        vals.append(np.zeros(pr.monitors.numel()))
    y = ca.densify(ca.SX(pr.y))
    if pr.u is not None:  # uncertain objects: at their prior (docs/uncertainty.md)
        from .estimation import u_prior

        args.append(pr.u)
        vals.append(np.array(u_prior(pr.estimator), float))
    if pr.y0 is not None and pr.y0.numel():
        # the outputs where the phase starts (elapsed = 0 for those that read it)
        y_start = ca.substitute(y, pr.tau, ca.DM(0.0))
        y_at = ca.Function("y", args[:2] + args[3:], [y_start])(*vals[:2], *vals[3:])
        args.append(pr.y0)
        vals.append(np.array(y_at).ravel())
    outs = [y, ca.densify(ca.jacobian(y, pr.q)) if y.numel() else ca.SX(0, pr.q.numel())]
    for c in pr.constraints:
        m = c.A.shape[0]
        outs += [ca.densify(ca.SX(c.A)), ca.densify(_column(c.lb, m)),
                 ca.densify(_column(c.ub, m))]
    lo, hi = pr.safe_bounds if pr.safe_bounds is not None else (pr.qdot_lo, pr.qdot_hi)
    outs += [ca.densify(ca.SX(lo)), ca.densify(ca.SX(hi))]
    res = [np.array(v) for v in ca.Function("analyze", args, outs)(*vals)]
    yv = res[0].reshape(-1)
    rows = []
    for k, c in enumerate(pr.constraints):
        m = c.A.shape[0]
        A, lb, ub = res[2 + 3 * k: 5 + 3 * k]
        lb, ub = lb.reshape(-1), ub.reshape(-1)
        rows.append((A.reshape(m, -1), np.where(lb <= -BIG, -np.inf, lb),
                     np.where(ub >= BIG, np.inf, ub)))
    return ProblemValues(p, yv, res[1].reshape(yv.size, pr.q.numel()), tuple(rows),
                         res[-2].reshape(-1), res[-1].reshape(-1))


def index_jacobians(program: ir.TaskProgram, q: np.ndarray, p: np.ndarray,
                    ) -> dict[str, np.ndarray]:
    """Index name -> the (6, k) twist Jacobian of its frame (expressed in its `in` frame)
    over its k joints, at ``q`` (n,) and ``p`` (np,)."""
    from .kinematics import twist_jacobian
    from .lower import _Lowering  # the lowering's frames give the indices' Jacobians

    if not program.indices:
        return {}
    lowering = _Lowering(program)
    problem = lowering.run()
    ins, vals = [lowering.q, lowering.p], [q, p]
    if problem.u is not None:  # uncertain objects: at their prior
        from .estimation import u_prior

        ins.append(problem.u)
        vals.append(np.array(u_prior(problem.estimator), float))
    # one column per velocity of the scene (dy/dq G(q)), as the lowering's index rows
    names = [v.name for m in lowering.scene.robots for v in m.velocities]
    out = {}
    for index in program.indices:
        J = twist_jacobian(lowering.frames[index.of_frame], lowering.q,
                           lowering.frames[index.in_frame])
        if not program.trivial_velocities:
            J = ca.mtimes(J, lowering.scene.tangent_map())
        cols = [names.index(j) for j in index.joints]
        out[index.name] = np.array(ca.Function("J", ins, [ca.densify(J[:, cols])])(*vals))
    return out
