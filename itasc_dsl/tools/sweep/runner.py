"""One run of a sweep, in a worker: the controller and the scene arrive as bytes.

:func:`execute` is the same function on every backend (a local process, a Ray worker on
another machine): it installs the shipped files into a folder of its own the first time
it sees them, runs the simulation (``sim.loop.simulate`` with physics, the scene copy
moved as the run says, perfect sensing of the pose parameters; or the kinematic loop of
``sim.kinematic``), computes the metrics and the success conditions, and returns the
result row. Whatever goes wrong inside a run (an exception, the time limit) becomes the
row's outcome and reason; only a dead process is left to the backend to record.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import shutil
import signal
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .description import RunInput
from .expr import RunData, compile_expression, evaluate, holds
from .scene import SceneBundle, edited_scene, quat_from_rpy, write_bundle

__all__ = ["Payload", "RunSettings", "Task", "execute", "RunTimeout", "OUTCOMES",
           "summary_columns", "error_row"]

#: a run's outcome: the conditions held / did not; it raised, overran its time limit,
#: or its worker process died
OUTCOMES = ("success", "failure", "error", "timeout", "crash")


@dataclass(frozen=True)
class Payload:
    """Files shipped to the workers once: a built controller (``lib<name>.so`` and
    ``<name>.yaml``) or a scene (:class:`SceneBundle`), under ``key`` (their hash)."""

    key: str
    controller: tuple[tuple[str, bytes], ...] = ()
    scene: SceneBundle | None = None


@dataclass(frozen=True)
class RunSettings:
    """What every run of a sweep shares."""

    simulation: str  # "physics" | "kinematic"
    duration: float | None
    rate_hz: float
    timeout_s: float
    metrics: tuple[tuple[str, str], ...]
    success: tuple[str, ...]
    spec_hash: str
    param_bodies: dict[str, str] = field(default_factory=dict)  # pose parameter -> body
    pose_params: dict[str, str] = field(default_factory=dict)  # body -> pose parameter
    robot_joints: tuple[str, ...] = ()  # every joint of the robots (gravity compensation)


@dataclass(frozen=True)
class Task:
    """One run to do: its inputs, its row key, and the payload keys it needs."""

    run: RunInput
    key: str
    controller: str
    scene: str | None


class RunTimeout(Exception):
    """The run overran ``RunSettings.timeout_s`` (raised inside it by a timer)."""


# ---- installed payloads ------------------------------------------------------------------
#
# A payload is installed once per machine, in a folder named by its key (a hash of its
# files) under the temporary directory, written aside and renamed into place, so that the
# workers of one sweep, or of several, share it and a half-written copy is never used.
# A run works in a folder of its own there, named by its worker's pid and removed when
# the run ends (the local backend also removes those of a worker it lost).

_INSTALLED: dict[str, Path] = {}
_CONTROLLERS: dict[str, object] = {}
_SCENE_MAIN: dict[str, str] = {}  # scene payload -> its scene file's name


def cache_root() -> Path:
    """This user's folder for installed payloads and the runs' work folders."""
    root = Path(tempfile.gettempdir()) / f"itasc_sweep-{os.getuid()}"
    (root / "runs").mkdir(parents=True, exist_ok=True)
    return root


def installed(key: str) -> bool:
    return key in _INSTALLED


def install(payload: Payload) -> Path:
    """Install a payload's files (once per machine); returns their folder."""
    if payload.key in _INSTALLED:
        return _INSTALLED[payload.key]
    folder = cache_root() / payload.key
    if not folder.is_dir():
        tmp = Path(tempfile.mkdtemp(prefix=f".{payload.key}-", dir=cache_root()))
        if payload.scene is not None:
            write_bundle(payload.scene, tmp)
        for name, data in payload.controller:
            (tmp / name).write_bytes(data)
        try:
            tmp.rename(folder)
        except OSError:  # another worker installed it first
            shutil.rmtree(tmp, ignore_errors=True)
    if payload.scene is not None:
        _SCENE_MAIN[payload.key] = payload.scene.main
    _INSTALLED[payload.key] = folder
    return folder


def remove_work(pid: int) -> None:
    """Remove the work folders a (dead) worker process left."""
    for path in (cache_root() / "runs").glob(f"{pid}-*"):
        shutil.rmtree(path, ignore_errors=True)


def _controller(key: str):
    if key not in _CONTROLLERS:
        from ...runtime import load_controller

        _CONTROLLERS[key] = load_controller(_INSTALLED[key])
    return _CONTROLLERS[key]


# ---- the run ------------------------------------------------------------------------------


@contextlib.contextmanager
def _time_limit(seconds: float):
    """Raise RunTimeout in this (main) thread after ``seconds`` of wall time. The loops
    are Python, stepping C a tick at a time, so the signal lands between two ticks."""
    usable = (hasattr(signal, "setitimer") and math.isfinite(seconds) and seconds > 0
              and threading.current_thread() is threading.main_thread())
    if not usable:
        yield
        return

    def fire(_sig, _frame):
        raise RunTimeout(f"the run exceeded its time limit of {seconds:g} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


class _WithParameters:
    """A controller whose spec defaults are replaced by the run's parameter vector: the
    MuJoCo loop starts from the manifest's defaults and overwrites the sensed poses."""

    def __init__(self, ctl, p: np.ndarray):
        self._ctl = ctl
        self.manifest = dict(ctl.manifest, parameter_defaults=[float(v) for v in p])

    def __getattr__(self, name):
        return getattr(self._ctl, name)


def _parameters(man: dict, run: RunInput, settings: RunSettings) -> np.ndarray:
    """The run's parameter vector (NP,): the spec's defaults, ``param.*`` entries, and in
    a kinematic run the pose parameters of the posed objects."""
    p = np.array(man.get("parameter_defaults") or [], dtype=float)
    names = list(man.get("parameter_names") or [])
    by_name = {par["name"]: (int(par["start"]), int(par["length"]))
               for par in man.get("parameters") or []}
    for name, value in run.by_section("param").items():
        start, length = by_name.get(name, (names.index(name), 1) if name in names else (-1, 0))
        if length != 1:
            raise ValueError(f"param.{name}: no scalar parameter or entry `{name}`")
        p[start] = float(value)
    if settings.simulation == "kinematic":
        for body, coords in _poses(run).items():
            start, _ = by_name[settings.pose_params[body]]
            for i, c in enumerate("xyz"):
                if c in coords:
                    p[start + i] = coords[c]
            if any(a in coords for a in ("roll", "pitch", "yaw")):
                p[start + 3: start + 7] = quat_from_rpy(
                    *(coords.get(a, 0.0) for a in ("roll", "pitch", "yaw")))
    return p


def _refuse_faulty_parameters(ctl, p: np.ndarray) -> None:
    """Raise (the run's outcome: error, with this reason) where the run's parameters make
    a gain, weight or speed cap not positive: the controller would reject every step
    (REJECTED_INPUT), and the run would stand still rather than say why."""
    fault = ctl.parameter_fault(p) if p.size and hasattr(ctl, "parameter_fault") else None
    if fault is not None:
        raise ValueError(f"{fault}: the controller rejects every step with these "
                         "parameters (REJECTED_INPUT)")


def _poses(run: RunInput) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for name, value in run.by_section("pose").items():
        body, coord = name.rsplit(".", 1)
        out.setdefault(body, {})[coord] = float(value)
    return out


def _physics(ctl, run: RunInput, settings: RunSettings, scene_dir: Path, bundle_main: str,
             work: Path):
    from ...sim.loop import load_trace, simulate

    scene = scene_dir / bundle_main
    edits = run.by_section("scene")
    poses = _poses(run)
    if poses or edits:
        # beside the scene's files (their relative paths hold); pid: workers share them
        scene = edited_scene(scene, scene.parent / f".sweep_{os.getpid()}_{run.index}.xml",
                             poses, edits)
    try:
        from ...sim.sensors import SensorOptions

        p = _parameters(ctl.manifest, run, settings)
        _refuse_faulty_parameters(ctl, p)
        # the sensors' noise from the run's own seed: the same on every backend
        sensors = SensorOptions(seed=run.seed, **{k: float(v) for k, v in
                                                   run.by_section("sensor").items()})
        res = simulate(_WithParameters(ctl, p) if p.size else ctl, scene, work,
                       duration=settings.duration, rate_hz=settings.rate_hz, progress=False,
                       param_bodies=settings.param_bodies,
                       robot_joints=settings.robot_joints, sensor_options=sensors)
        tr = load_trace(res.trace_path)
    finally:
        if scene.name.startswith(".sweep_"):
            scene.unlink(missing_ok=True)
    data = RunData(tr.data, tr.phase, tr.status, [ph["name"] for ph in ctl.manifest["phases"]],
                   {})
    return res.summary, data


def _kinematic(ctl, run: RunInput, settings: RunSettings):
    from ...sim.kinematic import integrate
    from ...sim.trace import common_summary, trace_header

    p = _parameters(ctl.manifest, run, settings)
    _refuse_faulty_parameters(ctl, p)
    kt = integrate(ctl, params=p, duration=settings.duration, rate_hz=settings.rate_hz)
    names = ctl.status_names
    summary = common_summary(output_names=kt.output_names, joints=kt.joints,
                             phases=kt.phases, status_names=names,
                             joint_limits=ctl.manifest["extra"]["joint_limits"], t=kt.t,
                             phase=kt.phase, y=kt.y, q=kt.q, status=kt.status)
    # the columns by the names trace.csv gives them (trace_header), so that a metric
    # reads the same in both simulations
    velocities = list(getattr(ctl, "velocity_names", kt.joints))
    header, kept = trace_header(kt.output_names, kt.joints, velocities=velocities)
    arrays = [kt.y[:, i] for i in kept] + list(kt.q.T) + list(kt.qdot.T)
    columns = {"t": kt.t} | dict(zip(header[2:2 + len(arrays)], arrays, strict=True))
    phase = np.array(kt.phases, dtype=object)[kt.phase]
    status = np.array([names.get(int(s), str(s)) for s in kt.status], dtype=object)
    return summary, RunData(columns, phase, status, kt.phases, {})


def _packed(items) -> str:
    return ";".join(f"{k}={v}" for k, v in items)


def summary_columns(summary: dict, data: RunData, man: dict) -> dict:
    """The row's summary numbers from a simulation's summary and its trace columns."""
    by_phase = []
    for ph in dict.fromkeys(data.phase.tolist()):
        counts = Counter(data.status[data.phase == ph].tolist())
        by_phase.append(f"{ph}:" + ",".join(f"{k}={v}" for k, v in sorted(counts.items())))
    violating = []
    for lim in man["extra"]["joint_limits"]:
        q = data.columns.get(f"q.{lim['joint']}")
        if q is None:
            continue
        over = np.maximum(q - lim["upper"], lim["lower"] - q)
        if (over > 0).any():
            violating.append((lim["joint"], f"{int((over > 0).sum())}:{float(over.max())!r}"))
    return {
        "final_phase": summary["final_phase"],
        "steps": int(summary["steps"]),
        "duration_s": float(summary["duration_s"]),
        "joint_limit_violations": int(summary["joint_limit_violations"]),
        "joint_limit_max_excess_rad": float(summary["joint_limit_max_excess_rad"]),
        "violating_joints": _packed(violating),
        "phase_starts": _packed((k, repr(float(v))) for k, v in summary["phase_start_s"].items()),
        "status_counts": _packed(sorted(summary["status_counts"].items())),
        "status_by_phase": "|".join(by_phase),
    }


def _clean(text: str) -> str:
    """One line (a row is one line of the results file)."""
    return " | ".join(part.strip() for part in str(text).splitlines() if part.strip())


def error_row(task: Task, settings: RunSettings, outcome: str, reason: str,
              wall_s: float) -> dict:
    """The row of a run that produced no results (error, timeout, crash)."""
    return {"run": task.run.index, "key": task.key, "spec_hash": settings.spec_hash,
            "seed": task.run.seed, **dict(task.run.values), "outcome": outcome,
            "reason": _clean(reason), "wall_s": wall_s}


def execute(task: Task, settings: RunSettings,
            fetch: Callable[[str], Payload] | None = None) -> dict:
    """Do one run; returns its row (every outcome but ``crash``, which only the backend
    sees). ``fetch(key)`` returns a payload this process has not installed yet."""
    t0 = time.perf_counter()
    work = Path(tempfile.mkdtemp(prefix=f"{os.getpid()}-run{task.run.index}-",
                                 dir=cache_root() / "runs"))
    captured = io.StringIO()  # the simulations' own messages: not onto the progress bar
    try:
        with _time_limit(settings.timeout_s), contextlib.redirect_stdout(captured), \
                contextlib.redirect_stderr(captured):
            for key in (task.controller, task.scene):
                if key is not None and not installed(key):
                    if fetch is None:
                        raise RuntimeError(f"payload {key} was not shipped to this worker")
                    install(fetch(key))
            ctl = _controller(task.controller)
            if settings.simulation == "physics":
                if task.scene is None:
                    raise RuntimeError("a physics run without a scene")
                summary, data = _physics(ctl, task.run, settings, _INSTALLED[task.scene],
                                         _SCENE_MAIN[task.scene], work)
            else:
                summary, data = _kinematic(ctl, task.run, settings)
            row = _judge(task, settings, ctl.manifest, summary, data)
    except RunTimeout as e:
        row = error_row(task, settings, "timeout", str(e), 0.0)
    except Exception as e:  # noqa: BLE001 - any failure of a run is its row, not the sweep's
        row = error_row(task, settings, "error", f"{type(e).__name__}: {e}", 0.0)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    row["wall_s"] = time.perf_counter() - t0
    return row


def _judge(task: Task, settings: RunSettings, man: dict, summary: dict, data: RunData) -> dict:
    phases = [ph["name"] for ph in man["phases"]]
    cols = summary_columns(summary, data, man)
    scalars: dict = dict(task.run.values)
    scalars |= {"final_phase": cols["final_phase"], "steps": cols["steps"],
                "duration": cols["duration_s"],
                "joint_limit_violations": cols["joint_limit_violations"],
                "joint_limit_max_excess_rad": cols["joint_limit_max_excess_rad"],
                "reached_final_phase": cols["final_phase"] == phases[-1],
                "no_limit_violation": cols["joint_limit_violations"] == 0}
    run = RunData(data.columns, data.phase, data.status, phases, scalars)
    metrics = {}
    for name, text in settings.metrics:
        v = evaluate(compile_expression(text, f"metric `{name}`"), run)
        if np.ndim(v) != 0 or isinstance(v, str):
            raise ValueError(f"metric `{name}` = `{text}` is not one number: reduce it with "
                             "first(), last(), max(), min(), mean()")
        metrics[name] = float(v)
        scalars[name] = float(v)
    failed = [c for c in settings.success
              if not holds(compile_expression(c, f"success condition `{c}`"), run)]
    row = {"run": task.run.index, "key": task.key, "spec_hash": settings.spec_hash,
           "seed": task.run.seed, **dict(task.run.values),
           "outcome": "failure" if failed else "success",
           "reason": _clean("not " + "; not ".join(failed)) if failed else ""}
    return row | cols | metrics
