"""``itascc solve``: the position-level check of a phase, and its report.

The NLP itself (lexicographic, IPOPT through CasADi) is in ``symbolic/position.py``, the
symbolic stage being the only one that imports CasADi; this module presents its result.
"""

from __future__ import annotations

import math

from ..symbolic.position import (  # noqa: F401 - the check's API, re-exported
    FEASIBLE_TOL,
    SINGULAR_OFFSET,
    LevelResult,
    Solution,
    solve,
)


def _coordinate(value: float, quantity: str) -> str:
    """A coordinate of q in its unit: rad (and degrees) for an angle, m for a length, a
    quaternion's component as a plain number."""
    if quantity == "length":
        return f"{value: .6f} m"
    if quantity == "quaternion":
        return f"{value: .6f}"
    return f"{value: .6f} rad ({math.degrees(value): .2f} deg)"


def report(sol: Solution, verbose: bool = False) -> str:
    """Human-readable text of a solution; `verbose`: IPOPT's and CasADi's messages too."""
    lines = [f"phase `{sol.phase}`: position-level solution (IPOPT, lexicographic)"]
    if sol.path:
        lines.append(f"  from where {' -> '.join(f'`{p}`' for p in sol.path)} end (relative "
                     "targets: from the outputs there)")
    for lv, status in zip(sol.levels, sol.ipopt_status, strict=True):
        verdict = "met" if lv.met else "NOT met"
        lines.append(f"  level {lv.level}: {verdict} (sum of squared violations "
                     f"{lv.objective:.3g}; IPOPT: {status})")
        for name, v in lv.violations:
            mark = "" if v <= 1e-6 else "   <- violated"
            lines.append(f"    {name:<24} max |violation| {v:.3g}{mark}")
    if sol.skipped:
        lines.append("  left out (they bound velocities, which a position-level problem does "
                     "not have): " + ", ".join(f"`{n}`" for n in sol.skipped))
    lines.append("  outputs:")
    for name, v in sol.outputs:
        lines.append(f"    {name:<24} {v: .6g}")
    lines.append("  configuration:")
    quantities = sol.quantities or ("angle",) * len(sol.q)
    for name, v, quantity in zip(sol.joint_names, sol.q, quantities, strict=True):
        lines.append(f"    {name:<24} {_coordinate(v, quantity)}")
    if verbose and sol.messages.strip():
        lines.append("  IPOPT and CasADi said:")
        lines += [f"    {line}" for line in sol.messages.rstrip().splitlines()]
    return "\n".join(lines)
