"""The ideal kinematic simulation: joint positions integrated from the controller's qdot.

    from itasc_dsl.sim.kinematic import run_kinematic
    res = run_kinematic("specs/pinch_grasp.itasc", "out/kin")     # compile, integrate
    res.trace_path, res.summary

No physics, no servos, no contacts: every control tick (``h = 1/rate_hz`` s)

1. ``r = ctl.step(q, t, p)`` with ``q`` the integrated joint positions and ``p`` the
   parameter vector (default: the spec's defaults, i.e. the objects where the spec puts
   them; they never move);
2. ``q = ctl.integrate(q, r.qdot, h)``: ``q += h r.qdot`` (explicit Euler, no clipping:
   the controller's level 0 keeps ``q`` inside the limits, and a violation would be
   counted, not hidden); a quaternion (a free base, a ball joint) by the exponential map,
   a diff-drive base along its arc, locked joints not at all (runtime.Controller.integrate).

This is the simulation of an iTaSC paper: the robot follows the commanded velocities
exactly. It starts at the manifest's initial configuration
(``manifest["extra"]["initial_configuration"]``) or at ``q0``, and runs by the same
duration rule as the MuJoCo loop (``sim/defaults.py``: until the last phase has run
``HOLD_TIME_S``, at most ``MAX_DURATION_S``).

It writes ``trace.csv`` with the MuJoCo loop's column contract (``t``, ``phase``, the
outputs, ``q.<joint>``, ``qdot.<joint>``, ``status``; no free bodies, there are none)
and ``run.json`` with the summary numbers both simulations share
(:func:`itasc_dsl.sim.trace.common_summary`), plus ``"simulation": "kinematic"``, the
parameter vector and the initial configuration used. MuJoCo is not imported.

Euler's error: the level-1 outputs follow ``y_{k+1} = y_k + h J qdot_k + O(h^2 |qdot|^2)``;
the first-order term is what the controller prescribes, the second depends on the whole
``qdot`` (null-space motion included). Two runs that differ only below level 1 therefore
agree on level-1 outputs to ``O(h)``, not exactly (docs/scenario.md gives the numbers).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..backend.abi import status_value
from .defaults import CONTROL_RATE_HZ, MAX_DURATION_S, run_end
from .progress import Progress
from .trace import RunResult, common_summary, write_state, write_trace

# the status a controller returns once a phase's `finish when` has held: the run ends
_DONE = status_value("DONE")

__all__ = ["KinematicTrace", "integrate", "parameter_vector", "simulate_kinematic",
           "run_kinematic"]


@dataclass(frozen=True)
class KinematicTrace:
    """The arrays of one kinematic run (n control steps)."""

    t: np.ndarray  # (n,) s
    phase: np.ndarray  # (n,) phase index active during the step
    status: np.ndarray  # (n,) status code of the step
    y: np.ndarray  # (n, NY) outputs at the step's q, manifest order
    q: np.ndarray  # (n, NQ) joint positions at the step (rad or m)
    qdot: np.ndarray  # (n, NV) commanded joint velocities
    phases: list[str]  # phase names, by index
    output_names: list[str]
    joints: list[str]
    p: np.ndarray  # (NP,) the parameter vector used
    q0: np.ndarray  # (NQ,) the initial configuration used
    wall_s: float  # wall time of the loop
    controller_s: float  # of which in ctl.step

    def column(self, name: str) -> np.ndarray:
        """An output (by spec name) or ``q.<joint>`` as an (n,) array."""
        if name in self.output_names:
            return self.y[:, self.output_names.index(name)]
        if name.startswith("q.") and name[2:] in self.joints:
            return self.q[:, self.joints.index(name[2:])]
        raise KeyError(f"no output or joint `{name}`; outputs: {', '.join(self.output_names)}")

    def rows(self, phase: str) -> np.ndarray:
        """Indices of the rows run in ``phase``."""
        return np.nonzero(self.phase == self.phases.index(phase))[0]


def parameter_vector(manifest: dict, params=None) -> np.ndarray:
    """The controller's parameter vector (NP,).

    ``params``: None (the spec's defaults); a sequence of NP numbers; or a mapping from a
    parameter name (``"glass.pose"``: all its entries) or an entry's name
    (``"glass.x"``, from the manifest's ``parameter_names``) to its value(s), applied
    over the defaults.
    """
    p = np.array(manifest.get("parameter_defaults") or [], dtype=float)
    if params is None:
        return p
    if not isinstance(params, Mapping):
        v = np.asarray(params, dtype=float).reshape(-1)
        if v.size != p.size:
            raise ValueError(f"params must have {p.size} entries, got {v.size}")
        return v.copy()
    by_name = {par["name"]: (int(par["start"]), int(par["length"]))
               for par in manifest.get("parameters") or []}
    entries = list(manifest.get("parameter_names") or [])
    for name, value in params.items():
        v = np.asarray(value, dtype=float).reshape(-1)
        if name in by_name:
            start, length = by_name[name]
            if v.size != length:
                raise ValueError(f"parameter `{name}` has {length} entries, got {v.size}")
            p[start: start + length] = v
        elif name in entries:
            if v.size != 1:
                raise ValueError(f"parameter entry `{name}` is a scalar, got {v.size} values")
            p[entries.index(name)] = v[0]
        else:
            valid = ", ".join(list(by_name) + entries) or "none"
            raise ValueError(f"no parameter `{name}`; available: {valid}")
    return p


def integrate(ctl, *, q0=None, params=None, duration: float | None = None,
              rate_hz: float = CONTROL_RATE_HZ, until_phase: str | None = None,
              progress: bool = False) -> KinematicTrace:
    """Integrate ``q += h qdot`` with the loaded controller ``ctl`` (no files written).

    q0:          initial joint positions (NQ,), manifest order; default the manifest's
                 ``extra.initial_configuration``.
    params:      see :func:`parameter_vector`.
    duration:    simulated seconds; default until the last phase has run ``HOLD_TIME_S``,
                 at most ``MAX_DURATION_S``.
    until_phase: stop before the first step of this phase (its rows are not run).
    """
    man = ctl.manifest
    joints = list(ctl.joint_names)
    nq = len(joints)
    q = np.array(man["extra"]["initial_configuration"] if q0 is None else q0, dtype=float)
    if q.shape != (nq,):
        raise ValueError(f"q0 must have {nq} entries (joints {', '.join(joints)}), "
                         f"got {q.size}")
    if not np.all(np.isfinite(q)):
        raise ValueError("q0 must be finite")
    p = parameter_vector(man, params)
    if rate_hz <= 0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
    h = 1.0 / float(rate_hz)
    phases = [ph["name"] for ph in man["phases"]]
    stop = None
    if until_phase is not None:
        if until_phase not in phases:
            raise ValueError(f"no phase `{until_phase}`; phases: {', '.join(phases)}")
        stop = phases.index(until_phase)
    last = len(phases) - 1
    fixed = duration is not None
    t_end = float(duration) if fixed else MAX_DURATION_S
    n_max = int(math.floor(t_end / h + 1e-9)) + 1

    T = np.zeros(n_max)
    PH = np.zeros(n_max, dtype=int)
    ST = np.zeros(n_max, dtype=int)
    Y = np.zeros((n_max, len(ctl.output_names)))
    Q = np.zeros((n_max, nq))
    # a controller-like object without NV (a test double) moves q by q + h qdot
    QD = np.zeros((n_max, getattr(ctl, "nv", nq)))
    move = getattr(ctl, "integrate", lambda q, qdot, h: q + h * qdot)
    bar = Progress(t_end, enabled=progress)
    ctl.reset()
    p_arg = p if p.size else None
    q0_used = q.copy()
    wall0 = time.perf_counter()
    ctl_s = 0.0
    last_start = None
    n = 0
    for k in range(n_max):
        t = k * h
        phase_now = ctl.phase
        if phase_now == stop:
            break
        c0 = time.perf_counter()
        r = ctl.step(q, t, p_arg)
        ctl_s += time.perf_counter() - c0
        T[k], PH[k], ST[k] = t, phase_now, r.status
        Y[k], Q[k], QD[k] = r.y, q, r.qdot
        n = k + 1
        if phase_now == last and last_start is None:
            last_start = t
            if not fixed:
                t_end = run_end(t)
                bar.total = t_end
        if t >= t_end - 1e-9 or r.status == _DONE:  # DONE: the task says it is finished
            break
        q = move(q, r.qdot, h)
        bar.update(t, phases[phase_now])
    wall = time.perf_counter() - wall0
    if n == 0:
        raise ValueError(f"the run starts in phase `{until_phase}`: nothing to simulate")
    bar.done(T[n - 1], wall)
    return KinematicTrace(t=T[:n], phase=PH[:n], status=ST[:n], y=Y[:n], q=Q[:n],
                          qdot=QD[:n], phases=phases, output_names=list(ctl.output_names),
                          joints=joints, p=p, q0=q0_used, wall_s=wall, controller_s=ctl_s)


def simulate_kinematic(ctl, out_dir, *, duration: float | None = None,
                       rate_hz: float = CONTROL_RATE_HZ, params=None, progress: bool = True,
                       q0=None, until_phase: str | None = None,
                       decimate: int = 1) -> RunResult:
    """Run the loaded controller ``ctl`` kinematically (:func:`integrate`) and write
    ``out_dir/trace.csv`` and ``out_dir/run.json``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    kt = integrate(ctl, q0=q0, params=params, duration=duration, rate_hz=rate_hz,
                   until_phase=until_phase, progress=progress)
    man = ctl.manifest
    trace_path = write_trace(out_dir / "trace.csv", output_names=kt.output_names,
                             joints=kt.joints, phases=kt.phases,
                             status_names=ctl.status_names, t=kt.t, phase=kt.phase, y=kt.y,
                             q=kt.q, qdot=kt.qdot, status=kt.status, decimate=decimate,
                             velocities=getattr(ctl, "velocity_names", kt.joints))
    n = len(kt.t)
    summary = {"simulation": "kinematic", "integrator": "explicit Euler, q += h qdot",
               "status": "complete"}
    summary |= common_summary(output_names=kt.output_names, joints=kt.joints,
                              phases=kt.phases, status_names=ctl.status_names,
                              joint_limits=man["extra"]["joint_limits"], t=kt.t,
                              phase=kt.phase, y=kt.y, q=kt.q, status=kt.status)
    summary |= {
        "control_rate_hz": float(rate_hz),
        "wall_s": kt.wall_s,
        "speed": float(kt.t[-1]) / kt.wall_s if kt.wall_s > 0 else float("inf"),
        "controller_step_us": 1e6 * kt.controller_s / n,
        "parameters": {name: float(v) for name, v in
                       zip(man.get("parameter_names") or [], kt.p, strict=True)},
        "initial_q": {j: float(v) for j, v in zip(kt.joints, kt.q0, strict=True)},
        "free_bodies": [],
    }
    res = RunResult(out_dir=out_dir, build_dir=Path(), trace_path=trace_path,
                    state_path=out_dir / "run.json", summary=summary)
    write_state(res.state_path, res.summary)
    return res


def run_kinematic(spec, out_dir, *, overrides: dict[str, str] | None = None,
                  duration: float | None = None, rate_hz: float = CONTROL_RATE_HZ,
                  params=None, q0=None, progress: bool = True, build_dir=None,
                  figures: bool = True, until_phase: str | None = None,
                  decimate: int = 1) -> RunResult:
    """Compile ``spec`` (through ``itasc_dsl.pipeline.Pipeline``, as ``sim.loop.run_spec``
    does), load it, run it kinematically.

    spec, out_dir, overrides, duration, rate_hz, build_dir: as ``run_spec``; params, q0,
    until_phase: as :func:`integrate`. figures: write ``outputs.png`` and ``joints.png``
    (no renders: there is no scene). Raises ``SpecErrors`` if the spec has errors.
    """
    from ..pipeline import Pipeline
    from ..runtime import load_controller

    spec = Path(spec)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    build_dir = Path(build_dir) if build_dir is not None else out_dir / "build"
    pipe = Pipeline(dict(overrides or {}))
    program = pipe.check_file(spec).program
    t0 = time.perf_counter()
    if progress:
        print(f"itascc run (kinematic): compiling {spec} -> {build_dir}", file=sys.stderr)
    pipe.compile_program(program, build_dir)
    compile_s = time.perf_counter() - t0
    ctl = load_controller(build_dir)
    res = simulate_kinematic(ctl, out_dir, duration=duration, rate_hz=rate_hz, params=params,
                             progress=progress, q0=q0, until_phase=until_phase,
                             decimate=decimate)
    res.build_dir = build_dir
    res.summary["compile_s"] = compile_s
    res.summary["spec"] = str(spec)
    res.summary["overrides"] = dict(overrides or {})
    res.summary["output_quantities"] = {o.name: o.quantity for o in program.outputs}
    write_state(res.state_path, res.summary)
    if figures:
        res.figures = kinematic_figures(res.trace_path, res.state_path, out_dir)
    return res


def kinematic_figures(trace_path, state_path, out_dir) -> dict[str, Path]:
    """``outputs.png`` and ``joints.png`` of a kinematic run (matplotlib only)."""
    from . import figures as plots
    from .trace import load_state, load_trace

    tr = load_trace(trace_path)
    quantities = load_state(state_path).get("output_quantities")
    out_dir = Path(out_dir)
    return {"outputs": plots.outputs_figure(tr, out_dir / "outputs.png", quantities),
            "joints": plots.joints_figure(tr, out_dir / "joints.png")}
