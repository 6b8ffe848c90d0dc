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


def report(sol: Solution) -> str:
    """Human-readable text of a solution."""
    lines = [f"phase `{sol.phase}`: position-level solution (IPOPT, lexicographic)"]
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
    for name, v in zip(sol.joint_names, sol.q, strict=True):
        lines.append(f"    {name:<24} {v: .6f} rad ({math.degrees(v): .2f} deg)")
    return "\n".join(lines)
