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

from ..errors import ItascError

__all__ = ["Trace", "RunResult", "load_trace", "load_state", "write_state", "trace_header",
           "write_trace", "common_summary", "TraceWriter", "SummaryAccumulator",
           "RunOutputError", "start_run", "RUN_FILES"]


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
                 bodies: Sequence[str] = (), velocities: Sequence[str] | None = None,
                 estimates: Sequence[str] = ()) -> tuple[list[str], list[int]]:
    """The trace's columns and which outputs they keep.

    Returns ``(header, kept)``: ``header`` is ``t, phase``, the outputs by spec name,
    ``q.<joint>`` (NQ: ``joints``), ``qdot.<velocity>`` (NV: ``velocities``, default the
    joints), ``status``, ``<body>.x/y/z`` per free body, and for an estimator's state
    (``glass.x``, ``glass.vx``; docs/uncertainty.md) the estimates
    ``est.<object>.<coordinate>`` then their standard deviations ``sd.<...>``; ``kept``
    the indices (into ``output_names``) of the outputs written. An output named like a joint column
    (``q.f1_base``, the joint itself as an output) is that joint's position: it is
    written once, as the joint column, and is not in ``kept``.

    Every column name is unique (docs/robustness.md, "Trace columns"): ``t``, ``phase``,
    ``q.*``, ``qdot.*`` and ``status`` keep their names; an output whose name is one of
    those gets ``output.`` before it (``output.qdot.x`` for a chain named ``qdot``), and a
    free body's column that meets any other gets ``body.`` (``body.glass.x`` when a chain
    is named like the body).
    """
    velocities = list(joints) if velocities is None else list(velocities)
    jcols = {f"q.{j}" for j in joints}
    kept = [i for i, name in enumerate(output_names) if name not in jcols]
    fixed = {"t", "phase", "status"} | jcols | {f"qdot.{v}" for v in velocities}
    outs = [output_names[i] if output_names[i] not in fixed else f"output.{output_names[i]}"
            for i in kept]
    header = (["t", "phase"] + outs + [f"q.{j}" for j in joints]
              + [f"qdot.{v}" for v in velocities] + ["status"])
    taken = set(header)
    for b in bodies:
        for c in "xyz":
            name = f"{b}.{c}"
            while name in taken:
                name = f"body.{name}"
            taken.add(name)
            header.append(name)
    header += [f"est.{e}" for e in estimates] + [f"sd.{e}" for e in estimates]
    return header, kept


class RunOutputError(ItascError):
    """The run's files cannot be written (a full disk, a folder without permission)."""


class TraceWriter:
    """Streams ``trace.csv``: the header when opened, then one row per control step,
    each flushed to the file as it is written, so that a run stopped by Ctrl-C or a
    crash leaves every row up to that step. A write that fails (a full disk) raises
    RunOutputError; the rows before it are complete lines."""

    def __init__(self, path, *, output_names: Sequence[str], joints: Sequence[str],
                 phases: Sequence[str], status_names: dict[int, str],
                 bodies: Sequence[str] = (), velocities: Sequence[str] | None = None,
                 decimate: int = 1, estimates: Sequence[str] = ()) -> None:
        self.path = Path(path)
        self.header, self.kept = trace_header(output_names, joints, bodies, velocities,
                                              estimates)
        self.phases, self.status_names = list(phases), status_names
        self.decimate = max(1, int(decimate))
        self.rows = 0
        self._k = 0
        try:
            self._fh = open(self.path, "w", newline="", encoding="utf-8")
            self._csv = csv.writer(self._fh)
            self._write(self.header)
        except OSError as e:
            raise RunOutputError(f"cannot write {self.path}: {e.strerror or e}") from None

    def _write(self, row: list) -> None:
        # a row goes out whole: it is formatted first, then written and flushed
        self._csv.writerow(row)
        self._fh.flush()

    def row(self, t: float, phase: int, y: np.ndarray, q: np.ndarray, qdot: np.ndarray,
            status: int, body_xyz: np.ndarray | None = None,
            est: np.ndarray | None = None) -> None:
        """One control step; ``est`` (2 NX,): the estimates, then their standard
        deviations, when the trace has estimate columns."""
        k, self._k = self._k, self._k + 1
        if k % self.decimate:
            return
        fb = list(() if body_xyz is None else body_xyz) + list(() if est is None else est)
        row = ([f"{t:.6f}", self.phases[phase]] + [repr(float(v)) for v in y[self.kept]]
               + [repr(float(v)) for v in q] + [repr(float(v)) for v in qdot]
               + [self.status_names.get(int(status), status)] + [repr(float(v)) for v in fb])
        try:
            self._write(row)
        except OSError as e:
            raise RunOutputError(f"cannot write {self.path} (row {self.rows + 1}): "
                                 f"{e.strerror or e}; the rows before it are in the "
                                 "file") from None
        self.rows += 1

    def close(self) -> None:
        try:
            self._fh.close()
        except OSError:
            pass


def write_trace(path, *, output_names: Sequence[str], joints: Sequence[str],
                phases: Sequence[str], status_names: dict[int, str], t: np.ndarray,
                phase: np.ndarray, y: np.ndarray, q: np.ndarray, qdot: np.ndarray,
                status: np.ndarray, bodies: Sequence[str] = (),
                body_xyz: np.ndarray | None = None, decimate: int = 1,
                velocities: Sequence[str] | None = None, estimates: Sequence[str] = (),
                est: np.ndarray | None = None) -> Path:
    """Write ``trace.csv`` (the contract of docs/architecture.md) from a run's arrays.

    ``n`` rows: ``t`` (n,) s, ``phase`` (n,) phase index (into ``phases``) active during
    the step, ``y`` (n, NY) outputs in ``output_names`` order, ``q`` (n, NQ) measured
    joint coordinates in ``joints`` order and ``qdot`` (n, NV) commanded velocities in
    ``velocities`` order (default ``joints``), ``status`` (n,) codes (written by name,
    ``status_names``), ``body_xyz`` (n, 3 * len(bodies)) world positions of the free
    bodies, ``est`` (n, 2 * len(estimates)) an estimator's state ``estimates`` and then
    its standard deviations. ``decimate``: write every n-th row (1 = every step).
    """
    w = TraceWriter(path, output_names=output_names, joints=joints, phases=phases,
                    status_names=status_names, bodies=bodies, velocities=velocities,
                    decimate=decimate, estimates=estimates if est is not None else ())
    try:
        for i in range(len(t)):
            w.row(float(t[i]), int(phase[i]), y[i], q[i], qdot[i], int(status[i]),
                  None if body_xyz is None else body_xyz[i],
                  None if est is None else est[i])
    finally:
        w.close()
    return w.path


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


class SummaryAccumulator:
    """:func:`common_summary` row by row, for a run whose rows are not kept in memory:
    ``add`` every step, ``result()`` the same dict as common_summary of the same rows."""

    def __init__(self, *, output_names: Sequence[str], joints: Sequence[str],
                 phases: Sequence[str], status_names: dict[int, str],
                 joint_limits: list[dict]) -> None:
        self.output_names, self.joints = list(output_names), list(joints)
        self.phases, self.status_names = list(phases), status_names
        limits = {x["joint"]: (x["lower"], x["upper"]) for x in joint_limits}
        self.lo = np.array([limits[j][0] for j in joints], dtype=float)
        self.hi = np.array([limits[j][1] for j in joints], dtype=float)
        self.n = 0
        self.violations = 0
        self.excess = 0.0
        self.counts: Counter = Counter()
        self.phase_start: dict[str, float] = {}
        self.last: tuple | None = None

    def add(self, t: float, phase: int, y: np.ndarray, q: np.ndarray, status: int) -> None:
        over = np.maximum(q - self.hi, self.lo - q)
        self.violations += int(np.sum(over > 0))
        self.excess = max(self.excess, float(over.max()) if over.size else 0.0)
        self.counts[int(status)] += 1
        self.phase_start.setdefault(self.phases[phase], float(t))
        self.n += 1
        self.last = (float(t), phase, np.array(y, dtype=float), np.array(q, dtype=float))

    def result(self) -> dict:
        if self.last is None:
            return {"steps": 0}
        t, phase, y, q = self.last
        return {
            "steps": self.n,
            "duration_s": t,
            "final_phase": self.phases[phase],
            "phase_start_s": dict(self.phase_start),
            "status_counts": {self.status_names.get(s, str(s)): int(c)
                              for s, c in sorted(self.counts.items())},
            "joint_limit_violations": self.violations,
            "joint_limit_max_excess_rad": float(max(0.0, self.excess)),
            "final_outputs": {name: float(y[i]) for i, name in enumerate(self.output_names)},
            "final_q": {j: float(q[i]) for i, j in enumerate(self.joints)},
        }


#: files of a run in its folder, removed when a new run starts there (so that nothing of
#: a previous run can be taken for this one's)
RUN_FILES = ("trace.csv", "run.json", "outputs.png", "joints.png", "final_pose.png")


def start_run(out_dir: Path, info: dict) -> Path:
    """Clear a previous run's files from `out_dir` and write ``run.json`` saying that a
    run is under way (``"status": "running"``) with `info`; its path."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        for name in RUN_FILES:
            (out_dir / name).unlink(missing_ok=True)
        path = out_dir / "run.json"
        write_state(path, {"status": "running", **info})
    except OSError as e:
        raise RunOutputError(f"cannot write the run's files in {out_dir}: "
                             f"{e.strerror or e}") from None
    return path


def write_state(path: Path, summary: dict) -> None:
    """Write a run's summary numbers (``run.json``), whole or not at all: into a temporary
    file first, renamed over the old one."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(summary, f, indent=1)
        tmp.replace(path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise RunOutputError(f"cannot write {path}: {e.strerror or e}") from None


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
    """A trace CSV; ValueError if two columns have one name (a column would be lost) or
    the last row is cut short (a run stopped while writing it: the row is dropped)."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise ValueError(f"{path}: columns named twice: {', '.join(dup)}")
    if body and len(body[-1]) != len(header):
        body = body[:-1]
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
