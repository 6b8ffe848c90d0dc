"""``itascc analyze`` results as text tables and as plain data (YAML, JSON)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from .analyze import (
    ILL_CONDITIONED,
    RANK_TOL,
    Analysis,
    ChainSingularity,
    Dependency,
    IndexCondition,
)


def _g(x: float, digits: int = 2) -> str:
    if isinstance(x, float) and math.isnan(x):
        return "-"
    return f"{x:.{digits}g}" if abs(x) < 1e4 else f"{x:.{max(digits - 1, 0)}e}"


def _names(on: Sequence[tuple[str, int]], level: int) -> str:
    return ", ".join(f"the limits of joint `{n}` (level 0)" if lv == 0 else
                     f"`{n}`" + ("" if lv == level else f" (level {lv})") for n, lv in on)


def describe(d: Dependency) -> str:
    """One line about a dependency, for people."""
    rows = "its row" if d.of == 1 else (f"all {d.of} of its rows" if d.rows == d.of
                                        else f"{d.rows} of its {d.of} rows")
    if d.kind == "zero":
        return (f"`{d.constraint}`: {rows} do{'es' if d.of == 1 else ''} not depend on the "
                "joints here (zero Jacobian row); it has no effect")
    above = any(lv < d.level for _, lv in d.on)
    if d.kind == "redundant":
        return (f"redundant: `{d.constraint}`: {rows} depend{'s' if d.of == 1 else ''} on "
                f"{_names(d.on, d.level)} and ask{'s' if d.of == 1 else ''} for nothing they "
                "do not already give")
    if not d.on:
        return (f"conflict: `{d.constraint}`: {rows} do{'es' if d.of == 1 else ''} not "
                f"depend on the joints here but ask{'s' if d.of == 1 else ''} for "
                f"{_g(d.gap, 3)} {d.unit}: level {d.level} cannot be met")
    verdict = (f"level {d.level} is relaxed (RELAXED) to keep the levels above"
               if above and all(lv < d.level or n == d.constraint for n, lv in d.on)
               else f"level {d.level} is met in least squares (RELAXED)")
    return (f"conflict: `{d.constraint}`: {rows} depend{'s' if d.of == 1 else ''} on "
            f"{_names(d.on, d.level)} but ask{'s' if d.of == 1 else ''} for a velocity "
            f"{_g(d.gap, 3)} {d.unit} away from what they allow{_apart(d)}; {verdict}")


def target_gap(d: Dependency) -> float | None:
    """How far apart (m, rad; plain for a plain output) the targets of a conflict are:
    its velocity gap over the constraint's gain (a row asks for gain x error, so a gap of
    124 rad/s at a gain of 5 1/s is two targets 24.8 rad apart); None without a constant
    gain > 0."""
    if d.kind != "conflict" or d.gain is None or not d.gain > 0:
        return None
    return d.gap / d.gain


def _apart(d: Dependency) -> str:
    """`` (its gain of 5 1/s on an error of 24.8 rad)``: the gap as a position error."""
    apart = target_gap(d)
    if apart is None:
        return ""
    unit = d.unit[:-2] if d.unit.endswith("/s") and d.unit != "1/s" else ""
    return (f" (that is its gain of {_g(d.gain, 3)} 1/s on an error of "
            f"{_g(apart, 3)}{' ' + unit if unit else ''}: the targets are that far apart)")


def _where(c: ChainSingularity) -> str:
    if c.where == "gimbal lock":
        return f"{_g(math.degrees(c.distance), 3)} deg from its gimbal lock ({c.coordinate})"
    return f"{_g(c.distance, 3)} m from its {c.where} ({c.coordinate})"


def _chain_line(c: ChainSingularity) -> str:
    lost = ", ".join(f"`{u}`" for u in c.undefined)
    kink = f", and `{c.kink}` has no gradient on it" if c.kink else ""
    return (f"chain `{c.chain}` is {_where(c)}: {lost} are undefined there{kink}; their rows "
            f"reach |dy/dq| = {_g(c.row_norm, 3)} here (a motion past it turns them like "
            "1/distance)")


def _index_line(c: IndexCondition) -> str:
    twist = "[" + ", ".join(f"{v:.2f}" for v in c.weakest) + "]"
    near = ("near a kinematic singularity" if c.near_singular
            else "regular")
    return (f"index `{c.index}` = {_g(c.value, 4)}: {near}, its Jacobian's singular values "
            f"{_g(c.sigma_min, 3)} .. {_g(c.sigma_max, 3)}; the twist hardest to produce is "
            f"{twist}" + (f" ({c.alignment:.2f} along the index's direction)"
                          if c.alignment >= 0 else ""))


def render_text(a: Analysis) -> str:
    """The report: what the configuration itself is near, a table per phase, a summary."""
    lines = [f"{a.spec}: {a.nq} joints at {a.q_origin}, tau = {_g(a.tau, 4)} s into each "
             "phase, default parameters",
             f"rank: singular values of the rows scaled to unit norm above {RANK_TOL:g}; "
             "adds and dof left count binding rows (a band the output is inside is free)"]
    about = [_chain_line(c) for c in a.chains] + [_index_line(c) for c in a.indices]
    if a.joints_at_limits:
        about.append("joints at a position limit (they move one way only; the counts "
                     "ignore this): " + ", ".join(f"`{j}` ({w})" for j, w in a.joints_at_limits))
    if about:
        lines.append("")
        lines.append("configuration")
        lines += [f"  - {n}" for n in about]
    lines += _collision_lines(a.collision)
    for ph in a.phases:
        lines.append("")
        lines.append(f"phase `{ph.name}`")
        if not ph.levels:
            lines.append("  - no active constraint: every joint is left to the final stage "
                         "(smallest |qdot|)")
            continue
        header = ("level", "rows", "rank", "adds", "dof left", "sigma_min", "constraints")
        table = []
        for lv in ph.levels:
            names = ", ".join(n + (" (free band)" if n in lv.free_bands else "")
                              for n in lv.constraints)
            table.append((str(lv.level), str(lv.rows), str(lv.rank), str(lv.adds),
                          str(lv.dof_left), _g(lv.sigma_min), names))
        widths = [max(len(r[k]) for r in [header, *table]) for k in range(6)]
        for r in [header, *table]:
            cells = [r[0].ljust(widths[0])] + [r[k].rjust(widths[k]) for k in range(1, 6)]
            lines.append("  " + "  ".join(cells) + "  " + r[6])
        notes = []
        before = 0.0
        for lv in ph.levels:
            notes += [describe(d) for d in lv.dependencies]
            if lv.speed > 1.0 >= before:
                notes.append(f"too fast: the least-norm joint velocities that meet level "
                             f"{lv.level} (and keep the levels above) move `{lv.speed_joint}` "
                             f"at {_g(lv.speed, 3)} times its velocity limit; expect the "
                             "level to wait on the limits (RELAXED) until its errors shrink")
            before = max(before, lv.speed)
            if lv.sigma_min < ILL_CONDITIONED:
                notes.append(f"ill-conditioned: level {lv.level} has sigma_min "
                             f"{_g(lv.sigma_min, 3)} in the null space of the levels above: "
                             f"a unit error rate needs joint velocities of ~"
                             f"{_g(1 / lv.sigma_min, 3)}")
        for c in ph.chains:
            uses = ", ".join(f"`{u}`" for u in (*c.undefined, c.kink) if u in ph.outputs)
            notes.append(f"near a singular point: uses {uses} of chain `{c.chain}`, "
                         f"{_where(c)}")
        for c in ph.indices:
            notes.append(f"near a kinematic singularity: uses index `{c.index}` (sigma_min "
                         f"{_g(c.sigma_min, 3)})")
        lines += [f"  - {n}" for n in notes] or ["  - no redundant or conflicting rows, "
                                                  "nothing near a singularity"]
    lines.append("")
    lines.append("summary: " + summary(a))
    return "\n".join(lines) + "\n"


def summary(a: Analysis) -> str:
    """One line: how many of each finding over the analysed phases."""
    def count(k: int, what: str, plural: str | None = None) -> str:
        return f"{k} {what if k == 1 else (plural or what + 's')}"

    deps = [d for ph in a.phases for lv in ph.levels for d in lv.dependencies]
    conflicts = sum(1 for d in deps if d.kind == "conflict")
    redundant = sum(1 for d in deps if d.kind == "redundant")
    zero = sum(1 for d in deps if d.kind == "zero")
    ill = sum(1 for ph in a.phases for lv in ph.levels if lv.sigma_min < ILL_CONDITIONED)
    fast = sum(1 for ph in a.phases if any(lv.speed > 1.0 for lv in ph.levels))
    where = [ph.name for ph in a.phases if ph.conflicts]
    near_indices = sum(1 for c in a.indices if c.near_singular)
    return (f"{count(len(a.phases), 'phase')}: {count(conflicts, 'conflict')}"
            + (f" (in {', '.join(f'`{w}`' for w in where)})" if where else "")
            + f", {count(redundant, 'redundant constraint')}"
            + (f", {count(zero, 'constraint')} without effect here" if zero else "")
            + f", {count(ill, 'ill-conditioned level')}"
            + (f", {count(fast, 'phase')} beyond a velocity limit" if fast else "")
            + "; "
            f"{count(len(a.chains), 'chain')} near a singular point, "
            f"{count(near_indices, 'index', 'indices')} near a kinematic singularity")


def to_plain(a: Analysis) -> dict:
    """The report as plain data (YAML, JSON): stable keys, SI units."""
    def dep(d: Dependency) -> dict:
        return {"constraint": d.constraint, "kind": d.kind, "rows": d.rows, "of": d.of,
                "on": [{"constraint": n, "level": lv} for n, lv in d.on],
                "gap": d.gap, "unit": d.unit, "gain": d.gain, "target_gap": target_gap(d)}

    def nan(x: float) -> float | None:
        return None if math.isnan(x) else x

    return {
        "spec": a.spec,
        "q": dict(zip(a.joint_names, a.q, strict=True)),
        "q_origin": a.q_origin,
        "tau": a.tau,
        "tolerances": dict(a.tolerances),
        "joints_at_limits": [{"joint": j, "where": w} for j, w in a.joints_at_limits],
        "phases": [{
            "name": ph.name,
            "levels": [{
                "level": lv.level, "constraints": list(lv.constraints),
                "free_bands": list(lv.free_bands), "rows": lv.rows, "rank": lv.rank,
                "adds": lv.adds, "dof_left": lv.dof_left, "sigma_min": nan(lv.sigma_min),
                "sigma": list(lv.sigma), "dependencies": [dep(d) for d in lv.dependencies],
                "speed": lv.speed, "speed_joint": lv.speed_joint,
            } for lv in ph.levels],
            "chains_near_singularity": [c.chain for c in ph.chains],
            "indices_near_singularity": [c.index for c in ph.indices],
        } for ph in a.phases],
        "chains": [{"chain": c.chain, "where": c.where, "coordinate": c.coordinate,
                    "distance": c.distance, "undefined": list(c.undefined),
                    "no_gradient": c.kink or None, "row_norm": c.row_norm}
                   for c in a.chains],
        "indices": [{"index": c.index, "value": c.value, "sigma_min": c.sigma_min,
                     "sigma_max": c.sigma_max, "weakest_twist": list(c.weakest),
                     "alignment": c.alignment, "near_singular": c.near_singular}
                    for c in a.indices],
        "summary": summary(a),
    }


def _collision_lines(collision: dict) -> list[str]:
    """The `avoid` statements: margin (and allowance), activation, gain, pairs monitored,
    pairs left out."""
    out = []
    for name, c in collision.items():
        allowance = f" + allowance {c['allowance']:g} m" if c.get("allowance") else ""
        out.append("")
        out.append(f"{name}: {len(c['pairs'])} pairs monitored (margin {c['margin']:g} m"
                   f"{allowance}, "
                   f"activation {c['activation']:g} m, gain {c['gain']:g} 1/s); "
                   f"{len(c['excluded'])} left out")
        out += [f"  - {a} / {b}: {why}" for a, b, why in c["excluded"]]
    return out
