"""The summary of a sweep, from its results file: success rate, worst cases, figures.

Written next to the results: ``summary.json`` (the numbers), ``summary.md`` (the same
for people) and the figures (``success_<body>_xy.png``: success over a posed object's
x, y; ``success_<input>.png``: success against one swept input).
"""

from __future__ import annotations

import json
import math
import sys
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path

from .expr import compile_expression, worst_side

__all__ = ["wilson", "summarize", "write_summary"]

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default); (0, 1) for n = 0."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # the interval holds p (at p = 1 the rounded upper end can fall a bit short of it)
    return max(0.0, min(p, centre - half)), min(1.0, max(p, centre + half))


def _num(text: str | None) -> float | None:
    if text is None or text == "":
        return None
    try:
        return float(text)
    except ValueError:
        return None


def _inputs(row: Mapping[str, str], names: Sequence[str]) -> dict:
    return {n: (_num(row[n]) if _num(row[n]) is not None else row[n]) for n in names}


def summarize(rows: Sequence[Mapping[str, str]], *, total: int, inputs: Sequence[str],
              choices: Sequence[str], metrics: Sequence[str], success: Sequence[str],
              worst_n: int = 3) -> dict:
    """The summary numbers of ``rows`` (one per run, as read from the results file).

    ``total``: the sweep's number of runs; ``inputs``: the input columns, ``choices``
    those that take a list of values; ``metrics`` the metric columns; ``success`` the
    conditions (they say which end of a number is the bad one)."""
    n = len(rows)
    outcomes = Counter(r["outcome"] for r in rows)
    k = outcomes.get("success", 0)
    out: dict = {"runs": total, "recorded": n, "outcomes": dict(sorted(outcomes.items())),
                 "successes": k, "success_rate": k / n if n else None,
                 "wilson95": list(wilson(k, n))}
    by_value: dict = {}
    for name in choices:
        groups: dict = {}
        for r in rows:
            groups.setdefault(r[name], []).append(r["outcome"] == "success")
        by_value[name] = [{"value": _num(v) if _num(v) is not None else v, "runs": len(g),
                           "successes": sum(g), "rate": sum(g) / len(g),
                           "wilson95": list(wilson(sum(g), len(g)))}
                          for v, g in groups.items()]
    out["by_value"] = by_value
    sides = worst_side([compile_expression(c, "success") for c in success])
    worst, ranges = {}, {}
    for name in [*metrics, "joint_limit_max_excess_rad", "joint_limit_violations"]:
        vals = [(v, r) for r in rows if (v := _num(r.get(name))) is not None and not math.isnan(v)]
        if not vals:
            continue
        ranges[name] = [min(v for v, _ in vals), max(v for v, _ in vals)]
        side = sides.get(name, "high" if name.startswith("joint_limit") else "both")
        picks = []
        # every run alike: no worst case to name
        ends = () if ranges[name][0] == ranges[name][1] else \
            ("low", "high") if side == "both" else (side,)
        for end in ends:
            ordered = sorted(vals, key=lambda vr, e=end: (vr[0] if e == "low" else -vr[0],
                                                           int(vr[1]["run"])))
            picks += [{"end": end, "run": int(r["run"]), "value": v,
                       "outcome": r["outcome"], "inputs": _inputs(r, inputs)}
                      for v, r in ordered[:worst_n]]
        worst[name] = picks
    out["ranges"] = ranges
    out["worst"] = worst
    statuses: Counter = Counter()
    for r in rows:
        for item in filter(None, (r.get("status_counts") or "").split(";")):
            name, _, c = item.partition("=")
            statuses[name] += int(c)
    out["status_counts"] = dict(sorted(statuses.items()))
    out["steps"] = sum(int(r["steps"]) for r in rows if r.get("steps"))
    out["not_successful"] = [{"run": int(r["run"]), "outcome": r["outcome"],
                              "reason": r["reason"], "inputs": _inputs(r, inputs)}
                             for r in sorted(rows, key=lambda r: int(r["run"]))
                             if r["outcome"] != "success"][:100]
    return out


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _markdown(s: dict, title: str, figures: Sequence[Path]) -> str:
    lo, hi = s["wilson95"]
    lines = [f"# {title}", ""]
    rate = s["success_rate"]
    lines += [f"- runs recorded: **{s['recorded']} of {s['runs']}**",
              f"- success: **{s['successes']} / {s['recorded']}**"
              + (f" ({100 * rate:.1f} %), Wilson 95 % interval {100 * lo:.1f}-{100 * hi:.1f} %"
                 if rate is not None else ""),
              "- outcomes: " + ", ".join(f"{k} {v}" for k, v in s["outcomes"].items()),
              f"- controller steps: {s['steps']:,}; statuses: "
              + ", ".join(f"{k} {v:,}" for k, v in s["status_counts"].items()), ""]
    for name, groups in s["by_value"].items():
        lines += [f"## Success by `{name}`", "", "| value | runs | success | Wilson 95 % |",
                  "| --- | --- | --- | --- |"]
        lines += [f"| {_fmt(g['value'])} | {g['runs']} | {g['successes']} | "
                  f"{100 * g['wilson95'][0]:.1f}-{100 * g['wilson95'][1]:.1f} % |"
                  for g in groups]
        lines.append("")
    if s["ranges"]:
        lines += ["## Summary numbers", "", "| number | min | max | worst runs (value) |",
                  "| --- | --- | --- | --- |"]
        for name, (a, b) in s["ranges"].items():
            picks = ", ".join(f"{p['run']} ({_fmt(p['value'])}"
                              + (f", {p['end']}" if len({q['end'] for q in s['worst'][name]}) > 1
                                 else "") + ")" for p in s["worst"].get(name, []))
            lines.append(f"| `{name}` | {_fmt(a)} | {_fmt(b)} | {picks or '-'} |")
        lines.append("")
    if s["not_successful"]:
        lines += ["## Runs that did not succeed", "", "| run | outcome | reason | inputs |",
                  "| --- | --- | --- | --- |"]
        lines += [f"| {r['run']} | {r['outcome']} | {r['reason']} | "
                  + ", ".join(f"{k} {_fmt(v)}" for k, v in r["inputs"].items()) + " |"
                  for r in s["not_successful"]]
        lines.append("")
    if figures:
        lines += ["## Figures", ""] + [f"![{f.stem}]({f.name})" for f in figures] + [""]
    return "\n".join(lines)


def write_summary(out_dir: Path, rows: Sequence[Mapping[str, str]], *, total: int,
                  inputs: Sequence[str], choices: Sequence[str], metrics: Sequence[str],
                  success: Sequence[str], title: str, figures: bool = True,
                  extra: Mapping | None = None) -> dict:
    """Write ``summary.json``, ``summary.md`` and (``figures``) the figures into
    ``out_dir``; returns the summary."""
    s = summarize(rows, total=total, inputs=inputs, choices=choices, metrics=metrics,
                  success=success)
    s.update(extra or {})
    written: list[Path] = []
    if figures and rows:
        try:
            written = _figures(out_dir, rows, inputs)
        except Exception as e:  # noqa: BLE001 - a figure must not cost the summary
            print(f"itascc sweep: warning: the figures failed ({type(e).__name__}: {e}); "
                  "the summary is written without them", file=sys.stderr)
        s["figures"] = [f.name for f in written]
    (out_dir / "summary.json").write_text(json.dumps(s, indent=1) + "\n", encoding="utf-8")
    (out_dir / "summary.md").write_text(_markdown(s, title, written), encoding="utf-8")
    return s


def _figures(out_dir: Path, rows, inputs: Sequence[str]) -> list[Path]:
    from ...sim.sweep_figures import success_map, success_vs

    numeric = [n for n in inputs
               if len({r[n] for r in rows}) > 1 and all(_num(r[n]) is not None for r in rows)]
    outcome = [r["outcome"] for r in rows]
    written = []
    mapped = set()
    for name in numeric:
        if name.startswith("pose.") and name.endswith(".x"):
            y = name[:-1] + "y"
            if y in numeric:
                body = name[len("pose."):-2]
                written.append(success_map(
                    [_num(r[name]) for r in rows], [_num(r[y]) for r in rows], outcome,
                    out_dir / f"success_{body}_xy.png", f"{body} x [m]", f"{body} y [m]",
                    f"outcome by the position of {body}"))
                mapped |= {name, y}
    for name in numeric:
        if name in mapped:
            continue
        written.append(success_vs([_num(r[name]) for r in rows], outcome,
                                  out_dir / f"success_{name.replace('.', '_')}.png", name))
    return written
