"""Configuration indices i = J(q): scalar functions of the joint positions (paper eq. 12, 16).

The paper's index is the directional manipulability at a frame: ``i_x = 1 / m_x^2``, the
squared (weighted) norm of the smallest joint velocity that produces the unit twist ``x``.
Its gradient di/dq, which the controller uses to optimise the index in the null space of
higher priorities, is CasADi's exact AD of the expression below (it needs second
derivatives of the kinematics, which CasADi provides).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca

from ..model.indices import DEFAULT_DAMPING, INDEX_KINDS

__all__ = ["INDICES", "IndexType", "directional_manipulability", "yoshikawa", "DEFAULT_DAMPING",
           "output_jacobian", "index_rows", "jacobian_reverse_rows"]


def _cholesky(M: ca.SX) -> ca.SX:
    """Lower-triangular L with L L' = M, for a symmetric positive definite (k, k) SX M.

    Written out symbolically (no pivoting needed for SPD matrices): cheaper and better
    conditioned in the generated code than a generic symbolic QR solve.
    """
    k = M.shape[0]
    L = [[ca.SX(0) for _ in range(k)] for _ in range(k)]
    for j in range(k):
        s = M[j, j] - sum((L[j][m] * L[j][m] for m in range(j)), ca.SX(0))
        L[j][j] = ca.sqrt(s)
        for i in range(j + 1, k):
            t = M[i, j] - sum((L[i][m] * L[j][m] for m in range(j)), ca.SX(0))
            L[i][j] = t / L[j][j]
    return ca.vertcat(*[ca.horzcat(*row) for row in L])


def _spd_solve(M: ca.SX, b: ca.SX) -> ca.SX:
    """M^-1 b for SPD M (k, k) and b (k, 1), by Cholesky and two triangular substitutions."""
    L = _cholesky(M)
    k = M.shape[0]
    z: list[ca.SX] = []
    for i in range(k):  # L z = b
        z.append((b[i] - sum((L[i, m] * z[m] for m in range(i)), ca.SX(0))) / L[i, i])
    y: list[ca.SX] = [ca.SX(0)] * k
    for i in reversed(range(k)):  # L' y = z
        y[i] = (z[i] - sum((L[m, i] * y[m] for m in range(i + 1, k)), ca.SX(0))) / L[i, i]
    return ca.vertcat(*y)


def directional_manipulability(
    J: ca.SX,
    direction: Sequence[float] | ca.DM | ca.SX,
    weights: Sequence[float] | None = None,
    damping: float = DEFAULT_DAMPING,
) -> ca.SX:
    """Directional manipulability index i = x' (J^+)' W J^+ x = 1 / m_x^2 (paper eq. 16).

    J: (6, n) twist Jacobian, linear part first, expressed in the frame the direction is
    given in; direction x: (6,) twist direction (normalised here when numeric; an SX
    direction, e.g. rotated into another frame, must already be unit); weights: (n,) positive
    joint weights W = diag(weights), None for W = I; damping: lambda >= 0.

    Convention: J^+ = W^-1 J' (J W^-1 J')^-1 is the W-weighted pseudo-inverse, J^+ x the
    joint velocity of least W-norm producing the twist x, and i its squared W-norm:
    i = x' (J W^-1 J')^-1 x. For W = I this is the paper's x' (J^+)' J^+ x = x' (J J')^-1 x.
    Damped: i = x' (J W^-1 J' + lambda^2 I)^-1 x, positive definite at and near singular
    configurations, so i and its gradient stay finite; i <= 1 / lambda^2 (reached where x is
    unreachable). Damping the inverse rather than the pseudo-inverse matters: the damped
    pseudo-inverse J' (J J' + lambda^2 I)^-1 maps an unreachable x to 0, which would report a
    singular direction as *infinitely* manipulable. With fewer joints than the six task
    directions (n < m) the index is measured in the task space they span (``_projected``).
    Returns a (1, 1) SX.
    """
    J = J if isinstance(J, ca.SX) else ca.SX(J)
    m, n = J.shape
    x = ca.reshape(ca.SX(ca.DM(direction)) if not isinstance(direction, ca.SX) else direction, m, 1)
    if not isinstance(direction, ca.SX):
        nx = float(ca.norm_2(ca.DM(direction)))
        if nx == 0.0:
            raise ValueError("manipulability direction must be non-zero")
        x = x / nx
    if weights is None:
        winv = ca.DM.ones(n)
    else:
        w = ca.DM(weights)
        if w.numel() != n or float(ca.mmin(w)) <= 0:
            raise ValueError(f"weights must be {n} positive numbers")
        winv = 1.0 / w
    if n < m:
        return _projected(J, x, winv, damping)
    JW = J * ca.repmat(winv.T, m, 1)  # J W^-1  (m, n)
    M = ca.mtimes(JW, J.T) + (damping * damping) * ca.SX.eye(m)
    return ca.dot(x, _spd_solve(M, x))


#: floor of the projected index's denominator: a direction none of the joints can produce
_PROJECTED_FLOOR = 1e-300


def _projected(J: ca.SX, x: ca.SX, winv: ca.DM, damping: float) -> ca.SX:
    """The index of a (m, n) J with fewer joints than task directions (n < m): measured in
    the task space the joints span (issue 13.8).

    ``J W^-1 J' + lambda^2 I`` is then rank n plus the damping: the m - n directions the
    joints cannot produce made the index ~ 1/lambda^2 everywhere (and NaN for a tiny
    lambda), and its gradient drove the joints to their velocity limits. Instead, with
    ``u = (J' J + lambda^2 W)^-1 J' x`` (the damped least-squares joint velocity for x) and
    ``v = J u`` (the twist it produces),

        i = u' W u / (x' v),

    which for lambda = 0 is ``|J^+ x|_W^2 / |P x|^2``, P the projection on J's column
    space: the paper's 1/m^2 along the direction ``P x / |P x|`` that the joints can
    produce (``x_p' (J J')^+ x_p`` for W = I). As J loses rank it tends to 1/lambda^2, as
    the full-rank form does at a singularity; a direction none of the joints can ever
    produce gives 0 (no information: the checker cannot tell, docs/language.md says so).
    """
    w = ca.DM(1.0 / winv)
    g = ca.mtimes(J.T, x)  # (n, 1)
    M = ca.mtimes(J.T, J) + (damping * damping) * ca.diag(w)
    u = _spd_solve(M, g)
    return ca.dot(u, w * u) / ca.fmax(ca.dot(g, u), _PROJECTED_FLOOR)


@dataclass(frozen=True)
class IndexType:
    """A kind of configuration index: `build(J, direction, weights, damping)` -> (1, 1) SX."""

    name: str
    description: str
    build: Callable[..., ca.SX]


def yoshikawa(J: ca.SX, direction: Sequence[float] = (), weights: Sequence[float] | None = None,
              damping: float = DEFAULT_DAMPING) -> ca.SX:
    """Yoshikawa's manipulability measure w = sqrt(det(J W^-1 J' + lambda^2 I)) (1, 1).

    J: (6, n) twist Jacobian; W = diag(weights) (None: I). The volume of the ellipsoid of
    twists that unit-W-norm joint velocities make (times a constant); damped so that it
    stays positive and smooth at singularities. With fewer joints than twist directions
    (n < 6) ``J W^-1 J'`` is singular: the measure is then taken in the task space the
    joints span, ``sqrt(det(W^-1/2 J' J W^-1/2 + lambda^2 I))`` (the same nonzero
    eigenvalues). Computed as the product of a Cholesky factor's diagonal, so CasADi's AD
    gives its exact gradient. ``direction`` is unused (the measure has none).
    """
    J = J if isinstance(J, ca.SX) else ca.SX(J)
    m, n = J.shape
    winv = ca.DM.ones(n) if weights is None else 1.0 / ca.DM(weights)
    JW = J * ca.repmat(ca.sqrt(winv).T, m, 1)  # J W^-1/2
    G = ca.mtimes(JW, JW.T) if n >= m else ca.mtimes(JW.T, JW)
    L = _cholesky(G + (damping * damping) * ca.SX.eye(G.shape[0]))
    w = ca.SX(1)
    for k in range(G.shape[0]):
        w = w * L[k, k]
    return w


def output_jacobian(y: ca.SX, q: ca.SX, outputs: Sequence) -> ca.SX:
    """dy/dq (ny, nq) of the outputs ``y`` (ny, 1), ``outputs`` their IR entries: the rows
    of configuration indices by reverse mode (``ca.gradient``), the others together.

    CasADi differentiates a whole column of outputs in forward mode, one sweep per joint,
    which suits the chain features (their kinematics are shared). An index is one scalar
    of a long expression (a Jacobian, a Cholesky factor, a solve) that nothing else reads:
    one reverse sweep gives its gradient in about 2.6 times the index's operations where
    the forward sweeps took about 7 (the reference's data function: 8,359 operations
    with it forward, about half with it reverse; docs/benchmarks.md). The same derivative,
    to rounding.
    """
    return jacobian_reverse_rows(y, q, index_rows(outputs))


def index_rows(outputs: Sequence) -> tuple[int, ...]:
    """The positions of the configuration indices among the outputs (their IR entries)."""
    return tuple(k for k, o in enumerate(outputs) if o.kind == "index")


def jacobian_reverse_rows(y: ca.SX, q: ca.SX, rows: Sequence[int]) -> ca.SX:
    """dy/dq (ny, nq), the ``rows`` by reverse mode and the others together (see
    :func:`output_jacobian`)."""
    reverse = set(rows)
    if not reverse:
        return ca.jacobian(y, q)
    rest = [k for k in range(y.numel()) if k not in reverse]
    together = ca.jacobian(y[rest], q) if rest else ca.SX(0, q.numel())
    at = {k: i for i, k in enumerate(rest)}
    return ca.vertcat(*[ca.gradient(y[k], q).T if k in reverse else together[at[k], :]
                        for k in range(y.numel())])


_BUILDERS: dict[str, Callable[..., ca.SX]] = {"manipulability": directional_manipulability,
                                              "yoshikawa": yoshikawa}

INDICES: dict[str, IndexType] = {
    name: IndexType(name, kind.description, _BUILDERS[name]) for name, kind in INDEX_KINDS.items()
}
