"""The hard bounds on qdot from the joints' limits, and the tunable table's symbol.

Apart from lower.py so that the joint limits can be entries of the table of tunable
values (front/tunable.py): a velocity limit and the position-limit gain are then entries
of ``t`` instead of constants.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..front import ir
from ..front.tunable import TunableSplit


def joint_bounds(program: ir.TaskProgram, q: ca.SX, t: ca.SX,
                 tunable: TunableSplit | None) -> tuple[ca.SX, ca.SX]:
    """(NV, 1) each: per velocity, its limit, and for the rate of a 1-dof coordinate the
    gain K_lim times the distance to that coordinate's position limits (q (NQ, 1), ``t``
    the table, read where ``tunable`` says)."""
    velocity = tunable.velocity_of if tunable is not None else {}
    k: float | ca.SX = program.limit_gain
    if tunable is not None and tunable.limit_gain is not None:
        k = t[tunable.limit_gain]
    lo, hi = [], []
    for v in program.dofs:
        vmax = t[velocity[v.coordinate]] if v.coordinate in velocity else v.limit
        vl, vh = -vmax, vmax
        if v.coordinate < 0:
            lo.append(ca.SX(vl))
            hi.append(ca.SX(vh))
            continue
        j = program.joints[v.coordinate]
        qj = q[v.coordinate]
        pl = k * (j.lower - qj) if np.isfinite(j.lower) else -ca.inf
        ph = k * (j.upper - qj) if np.isfinite(j.upper) else ca.inf
        lo.append(ca.fmax(vl, pl))
        hi.append(ca.fmin(vh, ph))
    return ca.vertcat(*lo), ca.vertcat(*hi)


def tunable_fields(t: ca.SX, tunable: TunableSplit | None) -> dict:
    """SymbolicProblem's ``tunable`` and ``tunable_split`` (none without a table)."""
    if tunable is None or not len(tunable):
        return {}
    return {"tunable": t, "tunable_split": tunable}
