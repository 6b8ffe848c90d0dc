"""Traces of runs: ``trace.csv`` (one row per control step) and ``run.json`` (summary).

The column contract is in docs/architecture.md ("Trace CSV"). Nothing here imports
MuJoCo, so figures and analyses of finished runs load fast, and both simulations (the
MuJoCo loop and the kinematic one, ``sim/kinematic.py``) write their traces and the
summary numbers they have in common through :func:`write_trace` and
:func:`common_summary`.
"""

from __future__ import annotations

import csv
import json
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Trace", "RunResult", "load_trace", "load_state", "write_state", "trace_header",
           "write_trace", "common_summary"]


@dataclass
class RunResult:
    """What a run wrote and measured (the MuJoCo loop's ``run_spec`` and the kinematic
    ``run_kinematic`` both return one)."""

    out_dir: Path
    build_dir: Path
    trace_path: Path
    state_path: Path  # run.json: summary numbers (and, in MuJoCo, what renders need)
    figures: dict[str, Path] = field(default_factory=dict)
    summary: dict = field(default_factory=dict)

    @property
    def trace(self) -> Path:
        return self.trace_path

    def __str__(self) -> str:
        s = self.summary
        return (f"{s.get('steps', 0)} steps, {s.get('duration_s', 0):.2f} s simulated in "
                f"{s.get('wall_s', 0):.1f} s ({s.get('speed', 0):.1f}x real time); "
                f"final phase {s.get('final_phase')}; trace {self.trace_path}")


def trace_header(output_names: Sequence[str], joints: Sequence[str],
                 bodies: Sequence[str] = (), estimates: Sequence[str] = (),
                 ) -> tuple[list[str], list[int]]:
    """The trace's columns and which outputs they keep.

    Returns ``(header, kept)``: ``header`` is ``t, phase``, the outputs by spec name,
    ``q.<joint>``, ``qdot.<joint>``, ``status``, ``<body>.x/y/z`` per free body, and for
    an estimator's state (``glass.x``, ``glass.vx``; docs/uncertainty.md) the estimates
    ``est.<object>.<coordinate>`` then their standard deviations ``sd.<...>``; ``kept``
    the indices (into ``output_names``) of the outputs written. An output named like a
    joint column (``q.f1_base``, the joint itself as an output) is that joint's position:
    it is written once, as the joint column, and is not in ``kept``.
    """
    jcols = {f"q.{j}" for j in joints}
    kept = [i for i, name in enumerate(output_names) if name not in jcols]
    header = (["t", "phase"] + [output_names[i] for i in kept] + [f"q.{j}" for j in joints]
              + [f"qdot.{j}" for j in joints] + ["status"]
              + [f"{b}.{c}" for b in bodies for c in "xyz"]
              + [f"est.{e}" for e in estimates] + [f"sd.{e}" for e in estimates])
    return header, kept


def write_trace(path, *, output_names: Sequence[str], joints: Sequence[str],
                phases: Sequence[str], status_names: dict[int, str], t: np.ndarray,
                phase: np.ndarray, y: np.ndarray, q: np.ndarray, qdot: np.ndarray,
                status: np.ndarray, bodies: Sequence[str] = (),
                body_xyz: np.ndarray | None = None, decimate: int = 1,
                estimates: Sequence[str] = (), est: np.ndarray | None = None) -> Path:
    """Write ``trace.csv`` (the contract of docs/architecture.md) from a run's arrays.

    ``n`` rows: ``t`` (n,) s, ``phase`` (n,) phase index (into ``phases``) active during
    the step, ``y`` (n, NY) outputs in ``output_names`` order, ``q`` (n, NQ) measured and
    ``qdot`` (n, NQ) commanded joint values in ``joints`` order, ``status`` (n,) codes
    (written by name, ``status_names``), ``body_xyz`` (n, 3 * len(bodies)) world
    positions of the free bodies, ``est`` (n, 2 * len(estimates)) an estimator's state
    ``estimates`` and then its standard deviations. ``decimate``: write every n-th row
    (1 = every step).
    """
    path = Path(path)
    header, kept = trace_header(output_names, joints, bodies, estimates)
    n = len(t)
    fb = np.zeros((n, 0)) if body_xyz is None else body_xyz
    if est is not None and len(estimates):
        fb = np.hstack([fb, est])
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        for i in range(0, n, max(1, int(decimate))):
            w.writerow([f"{t[i]:.6f}", phases[phase[i]]]
                       + [repr(float(v)) for v in y[i, kept]] + [repr(float(v)) for v in q[i]]
                       + [repr(float(v)) for v in qdot[i]]
                       + [status_names.get(int(status[i]), status[i])]
                       + [repr(float(v)) for v in fb[i]])
    return path


def common_summary(*, output_names: Sequence[str], joints: Sequence[str],
                   phases: Sequence[str], status_names: dict[int, str],
                   joint_limits: list[dict], t: np.ndarray, phase: np.ndarray,
                   y: np.ndarray, q: np.ndarray, status: np.ndarray) -> dict:
    """The summary numbers every simulation reports (``run.json``), from the arrays of
    :func:`write_trace` and the manifest's ``extra.joint_limits`` (rad or m): steps,
    duration, final phase, the start time of every phase reached, status counts by name,
    joint-limit violations (rows x joints outside a limit) and the largest excess, the
    final outputs and joint positions."""
    n = len(t)
    jlo = np.array([next(x["lower"] for x in joint_limits if x["joint"] == j) for j in joints])
    jhi = np.array([next(x["upper"] for x in joint_limits if x["joint"] == j) for j in joints])
    over = np.maximum(q - jhi, jlo - q)  # (n, NQ), > 0: outside
    phase_start: dict[str, float] = {}
    for i in range(n):
        phase_start.setdefault(phases[phase[i]], float(t[i]))
    return {
        "steps": n,
        "duration_s": float(t[n - 1]),
        "final_phase": phases[phase[n - 1]],
        "phase_start_s": phase_start,
        "status_counts": {status_names.get(int(s), str(s)): int(c)
                          for s, c in sorted(Counter(status.tolist()).items())},
        "joint_limit_violations": int(np.sum(over > 0)),
        "joint_limit_max_excess_rad": float(max(0.0, over.max())),
        "final_outputs": {name: float(y[n - 1, i]) for i, name in enumerate(output_names)},
        "final_q": {j: float(q[n - 1, i]) for i, j in enumerate(joints)},
    }


def write_state(path: Path, summary: dict) -> None:
    """Write a run's summary numbers (``run.json``)."""
    with open(path, "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=1)


@dataclass
class Trace:
    """A trace CSV loaded as columns: ``tr["grasp.r"]`` (float array), ``tr.phase``,
    ``tr.status`` (lists of str)."""

    columns: list[str]
    data: dict[str, np.ndarray]
    phase: np.ndarray
    status: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    @property
    def t(self) -> np.ndarray:
        return self.data["t"]

    def phase_start(self, name: str) -> float | None:
        idx = np.nonzero(self.phase == name)[0]
        return float(self.t[idx[0]]) if idx.size else None


def load_trace(path) -> Trace:
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    cols = list(zip(*body, strict=True)) if body else [[] for _ in header]
    data = {}
    phase = status = np.array([], dtype=object)
    for name, col in zip(header, cols, strict=True):
        if name == "phase":
            phase = np.array(col, dtype=object)
        elif name == "status":
            status = np.array(col, dtype=object)
        else:
            data[name] = np.array(col, dtype=float)
    return Trace(header, data, phase, status)


def load_state(path) -> dict:
    with open(path, encoding="utf-8") as f:
        return json.load(f)
