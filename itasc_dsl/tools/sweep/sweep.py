"""Run a planned sweep on a backend: resume, record every row, summarize.

The results folder holds ``results.csv`` (store.py), ``sweep.json`` (what was swept and
every session that worked on it: backend, workers, runs, wall time, runs per minute),
``summary.json``, ``summary.md`` and the figures (summary.py), and ``build/`` (the
compiled controllers, reused by a rerun).
"""

from __future__ import annotations

import json
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from ...errors import UsageError
from .description import Description
from .plan import Plan, plan_sweep
from .progress import SweepProgress
from .runner import OUTCOMES
from .store import open_results, read_rows
from .summary import write_summary

__all__ = ["SweepReport", "run_sweep", "sweep", "BACKENDS"]

BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class SweepReport:
    """What a call of :func:`run_sweep` did."""

    out_dir: Path
    results: Path
    total: int  # runs of the sweep
    resumed: int  # rows found in the results file
    ran: int  # runs done now
    wall_s: float  # of the runs done now
    summary: dict

    @property
    def runs_per_minute(self) -> float:
        return 60.0 * self.ran / self.wall_s if self.wall_s > 0 and self.ran else 0.0


def _description_record(plan: Plan) -> dict:
    d = plan.description
    return {"spec": str(plan.spec), "spec_hash": plan.spec_hash, "origin": d.origin,
            "simulation": d.simulation, "duration": d.duration, "rate_hz": d.rate_hz,
            "timeout_s": d.timeout_s, "seed": d.seed, "runs": len(plan.runs),
            "draws": d.runs, "scene": str(plan.scene) if plan.scene else None,
            "variables": [{"name": v.name, **asdict(v.law)} for v in d.variables],
            "on": dict(d.on), "metrics": dict(d.metrics), "success": list(plan.success)}


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str) + "\n", encoding="utf-8")
    tmp.replace(path)


class _Terminate:
    """SIGTERM (``kill``) as Ctrl-C while the sweep runs, so that the workers are stopped
    and the results file closed; only in the main thread, where signals are handled."""

    def __enter__(self):
        self.old = None
        if threading.current_thread() is threading.main_thread():
            def stop(_sig, _frame):
                raise KeyboardInterrupt

            self.old = signal.signal(signal.SIGTERM, stop)
        return self

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGTERM, self.old)


def run_sweep(plan: Plan, out_dir: str | Path, *, backend: str = "local", jobs: int = 1,
              address: str | None = None, fresh: bool = False, resume: bool = False,
              redo: Sequence[str] = (), progress: bool = True, figures: bool = True,
              retries: int = 1, target: Callable | None = None) -> SweepReport:
    """Do the runs of ``plan`` that ``out_dir/results.csv`` does not hold yet.

    backend: ``local`` (``jobs`` worker processes) or ``ray`` (``address``: a cluster;
    none: a local Ray with ``jobs`` CPUs). fresh: start over; resume: require a results
    file to resume; redo: outcomes whose runs are done again (``crash``, ``timeout``...).
    ``target`` replaces the run function of the local backend (tests)."""
    if backend not in BACKENDS:
        raise UsageError(f"unknown backend `{backend}` (choose {', '.join(BACKENDS)})")
    bad = sorted(set(redo) - set(OUTCOMES))
    if bad:
        raise UsageError(f"--redo: unknown outcome `{bad[0]}` (outcomes: {', '.join(OUTCOMES)})")
    if backend == "ray":
        from .ray_backend import import_ray

        import_ray()  # a clear error before anything runs
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    results = out_dir / "results.csv"
    if resume and not results.exists():
        raise UsageError(f"--resume: no results to resume in {out_dir} (no results.csv)")
    keys = {t.run.index: t.key for t in plan.tasks}
    store, done = open_results(results, plan.header, keys, fresh=fresh)
    todo = [t for t in plan.tasks if t.run.index not in done
            or done[t.run.index]["outcome"] in redo]
    kept = [r for i, r in done.items() if i not in {t.run.index for t in todo}]
    record_path = out_dir / "sweep.json"
    record = {"sweep": _description_record(plan), "sessions": []}
    if record_path.exists() and not fresh:
        try:
            record["sessions"] = json.loads(record_path.read_text(encoding="utf-8"))["sessions"]
        except (OSError, ValueError, KeyError):
            pass
    _write_json(record_path, record)
    bar = SweepProgress(len(plan.tasks), done=len(kept),
                        success=sum(r["outcome"] == "success" for r in kept), enabled=progress)
    if progress and done:
        print(f"itascc sweep: resuming: {len(kept)} of {len(plan.tasks)} runs already in "
              f"{results}", flush=True, file=sys.stderr)

    def on_row(row: dict) -> None:
        store.append(row)
        bar.row(row)

    info: dict = {}
    started = time.strftime("%Y-%m-%d %H:%M:%S")
    t0 = time.perf_counter()
    ran = 0
    try:
        with store, _Terminate():
            counted = _Counting(on_row)
            if backend == "local":
                from .local import run_local

                kw = {"target": target} if target is not None else {}
                run_local(todo, plan.payloads, plan.settings, counted, jobs=jobs, tick=bar.draw,
                          **kw)
            else:
                from .ray_backend import run_ray

                info = run_ray(todo, plan.payloads, plan.settings, counted, address=address,
                               jobs=jobs, retries=retries, tick=bar.draw)
            ran = counted.n
    finally:
        bar.close()
        wall = time.perf_counter() - t0
        if bar.done > len(kept):  # a session that recorded runs
            record["sessions"].append({
                "backend": backend, "jobs": jobs if backend == "local" else info.get("cpus"),
                "address": address, "nodes": info.get("nodes"), "runs": bar.done - len(kept),
                "wall_s": wall, "runs_per_minute": 60.0 * (bar.done - len(kept)) / wall
                if wall > 0 else None, "started": started})
            _write_json(record_path, record)
    _, rows = read_rows(results)
    last = {int(r["run"]): r for r in rows}
    final = [last[i] for i in sorted(last)]
    d = plan.description
    summary = write_summary(
        out_dir, final, total=len(plan.tasks), inputs=[v.name for v in d.variables],
        choices=[v.name for v in d.variables if v.law.kind == "choices"],
        metrics=[m for m, _ in d.metrics], success=plan.success,
        title=f"Sweep of {plan.spec.name}: {len(plan.tasks)} runs ({d.simulation})",
        figures=figures, extra={"sessions": record["sessions"]})
    return SweepReport(out_dir, results, len(plan.tasks), len(kept), ran, wall, summary)


class _Counting:
    def __init__(self, inner: Callable[[dict], None]):
        self.inner, self.n = inner, 0

    def __call__(self, row: dict) -> None:
        self.inner(row)
        self.n += 1


def sweep(spec: str | Path, desc: Description, out_dir: str | Path, **kw) -> SweepReport:
    """Plan (builds in ``out_dir/build``) and run a sweep; ``kw`` as :func:`run_sweep`."""
    out_dir = Path(out_dir)
    build_root = kw.pop("build_root", None) or out_dir / "build"
    return run_sweep(plan_sweep(spec, desc, build_root), out_dir, **kw)
