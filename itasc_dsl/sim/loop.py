"""Run a compiled controller against a MuJoCo scene: physics on, trace, figures, renders.

    from itasc_dsl.sim import run_spec
    res = run_spec("specs/pinch_grasp.itasc", "out/run")      # compile, simulate, plot
    res.trace_path, res.figures, res.summary

The closed loop (one control tick every ``1/rate_hz`` s of simulated time):

0. the scene: the one given, the spec's ``scene``, or one generated from the robot files
   (``sim/scene.py``; also when the given scene holds none of the robots' joints: it is
   then the world the robots are added to).
1. measure: the robot joint coordinates are read from MuJoCo ``qpos`` (by joint name, in
   the manifest's joint order; a free base's seven from its free joint: ``sim/plant.py``);
   the pose of every object whose pose is a runtime parameter
   (``<object>.pose``: x y z qw qx qy qz) is read from the MuJoCo body of the same name
   (its frame, in world coordinates). This is *perfect sensing* of the object pose: no
   noise, no delay, the true simulated pose.
2. control: ``ctl.step(q_measured, t, p)`` gives ``qdot``.
3. actuate: ``qdot`` (NV) moves a commanded configuration ``q_cmd = ctl.integrate(q_cmd,
   qdot, 1/rate_hz)`` (``q_cmd`` starts at the spec's initial configuration; its 1-dof
   coordinates are clipped to the actuator's ``ctrlrange``; locked joints stay), written
   to the position actuator of each 1-dof coordinate (actuator name = joint name) with a
   velocity feed-forward: ``ctrl = q_cmd + kv/kp qdot``, so the servo force
   is ``kp (q_cmd - q) + kv (qdot - qdot_measured)``. The scene's servos have no ``kv``
   (damping ratios 0.01-0.2: the loop rings and goes unstable); ``kv`` is then added to
   the loaded model for a damping ratio ``servo_damping`` (default 1, critical), see
   ``_servo_gains``. The integration of ``qdot`` in ``q_cmd`` is the integral action that
   rejects the servos' gravity sag (~0.02 rad on the shoulder).
4. physics: MuJoCo steps the scene at its own timestep (``n_sub`` steps per control tick;
   if the control period is shorter than the model's timestep, the timestep is reduced to
   the control period), gravity on.

Initial state: the robot joints at the spec's initial configuration (``mj_forward``), the
servos commanded there, then ``settle`` seconds of physics (not traced) so that the free
objects (the glass, the ball) come to rest and the arm settles; the control clock then
starts at 0.

A free base's commanded pose goes to its mocap target (welded to the base), each tick.

The trace (``trace.csv``, architecture.md) is written as the run goes, each row flushed:
one row per control step with ``t``,
``phase`` (the name of the phase active during the step), every output by its spec name
(an output named like a joint column, ``q.<joint>``, is that joint's position and appears
once, as the joint column), ``q.<joint>`` (measured) per coordinate and ``qdot.<name>``
(the controller's command) per velocity,
``status`` (the status code's name) and ``<body>.x``, ``<body>.y``, ``<body>.z`` for every
body with a free joint in the scene.

``run.json`` says ``"status": "running"`` from the start, then ``complete``, ``interrupted``
(Ctrl-C) or ``failed`` (the disk full); a previous run's files are removed when a run
starts. It holds the summary numbers and what renders and checks need beyond the trace:
the scene, the final ``qpos``, the full ``qpos`` at the first step of every phase
(``phase_start_qpos``), the contacts of the free bodies at the end (``final_contacts``,
geom names and normal force), the servo forces at the end (``final_actuator_force``, N m
or N) and the quantity of every output (``output_quantities``).
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import numpy as np

if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
    # headless: offscreen rendering through EGL (must be set before mujoco is imported)
    os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from ..backend.abi import status_value  # noqa: E402
from ..errors import SceneError  # noqa: E402
from .defaults import HOLD_TIME_S, MAX_DURATION_S, run_end  # noqa: E402,F401
from .plant import Plant  # noqa: E402
from .progress import Progress  # noqa: E402
from .sensors import SensorOptions, SimulatedSensors, load_scene  # noqa: E402
from .trace import (  # noqa: E402
    RunOutputError,
    RunResult,
    SummaryAccumulator,
    Trace,
    TraceWriter,
    load_state,
    load_trace,
    start_run,
    trace_header,
    write_state,
)

# the status a controller returns once a phase's `finish when` has held: the run ends
_DONE = status_value("DONE")

__all__ = ["RunResult", "run_spec", "simulate", "Trace", "load_trace", "load_state"]

# ---- the run ---------------------------------------------------------------------------


def run_spec(spec, out_dir, *, scene=None, duration=None, rate_hz: float = 1000.0,
             overrides: dict[str, str] | None = None, progress: bool = True,
             view: bool = False, build_dir=None, figures: bool = True,
             settle: float = 0.3, decimate: int = 1, servo_damping: float = 1.0,
             package_path=(), **uncertainty) -> RunResult:
    """Compile ``spec``, load the controller and run it against a MuJoCo scene.

    spec:      path of the .itasc file.
    out_dir:   folder for ``trace.csv``, ``run.json`` and the figures (created).
    scene:     MJCF scene; default the spec's ``scene`` statement (relative to the spec);
               without either, one is generated from the robot files into
               ``out_dir/scene`` (sim/scene.py); a scene with none of a robot's joints
               is the world the robots are added to.
    package_path: folders where ``package://`` mesh paths of URDF robots are looked up
               (besides ITASC_PACKAGE_PATH and ROS_PACKAGE_PATH).
    duration:  simulated seconds; default: until the last phase has run ``HOLD_TIME_S``
               (6 s), at most ``MAX_DURATION_S`` (40 s) if it is never reached.
    rate_hz:   control rate (Hz); MuJoCo substeps at the model's timestep.
    overrides: flag/constant overrides, as ``itascc --set`` (e.g. {"manipulability": "off"}).
    progress:  a text progress bar on stderr.
    view:      open ``mujoco.viewer`` (passive, real time) if a display exists.
    build_dir: where to compile (default ``out_dir/build``).
    figures:   write the single-run figures (outputs, joints, final pose render).
    settle:    seconds of physics before the control clock starts (not traced).
    decimate:  write every n-th control step to the CSV (default 1 = every step, the
               contract).
    servo_damping: damping ratio given to position servos that have no ``kv`` (see
               ``_servo_gains``); 0 keeps the scene's servos as they are.
    uncertainty: ``sensor_options``, ``measurements``, ``feed_twist`` of :func:`simulate`.

    Returns a :class:`RunResult` (paths and summary numbers). Raises ``SpecErrors`` if the
    spec has errors (the CLI prints them).
    """
    from ..pipeline import Pipeline
    from ..runtime import load_controller

    spec = Path(spec)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    build_dir = Path(build_dir) if build_dir is not None else out_dir / "build"
    _validate(rate_hz, duration, settle, decimate)
    pipe = Pipeline(dict(overrides or {}))
    program = pipe.check_file(spec).program
    scene = _scene_for(program, spec, scene, out_dir, package_path, progress)
    t0 = time.perf_counter()
    if progress:
        print(f"itascc run: compiling {spec} -> {build_dir}", file=sys.stderr)
    pipe.compile_program(program, build_dir)
    compile_s = time.perf_counter() - t0
    ctl = load_controller(build_dir)
    param_bodies = {o.parameter: o.name for o in program.objects if o.parameter}
    robot_joints = [j.name for m in program.models for j in m.joints]
    res = simulate(ctl, scene, out_dir, duration=duration, rate_hz=rate_hz,
                   progress=progress, view=view, settle=settle, decimate=decimate,
                   param_bodies=param_bodies, servo_damping=servo_damping,
                   robot_joints=robot_joints, info={"spec": str(spec)}, **uncertainty)
    res.build_dir = build_dir
    res.summary["compile_s"] = compile_s
    res.summary["spec"] = str(spec)
    res.summary["overrides"] = dict(overrides or {})
    res.summary["output_quantities"] = {o.name: o.quantity for o in program.outputs}
    write_state(res.state_path, res.summary)
    if figures:
        from . import figures as plots

        res.figures = plots.single_run_figures(res.trace_path, res.state_path, out_dir)
    return res


def _scene_for(program, spec: Path, scene, out_dir: Path, package_path, progress: bool
               ) -> Path:
    """The scene file to run: given, the spec's, or generated (see run_spec)."""
    from .scene import generate_scene

    if scene is None and program.scene:
        scene = spec.parent / program.scene
    if scene is not None:
        scene = Path(scene)
        if not scene.is_file():
            raise SceneError(f"scene file `{scene}` not found" if not scene.exists()
                             else f"scene `{scene}` is not a file")
        if scene.suffix.lower() == ".urdf":
            raise SceneError(f"`{scene}` is a URDF robot, not a MuJoCo scene: leave out "
                             "--scene and one is generated from the spec's robots "
                             "(docs/robots.md)")
        if _has_robots(scene, program):
            return scene
        if progress:
            print(f"itascc run: {scene} has none of the robots' joints: adding the robots "
                  f"to it -> {out_dir / 'scene'}", file=sys.stderr)
        return generate_scene(program, out_dir / "scene", package_path=package_path,
                              world=scene)
    if progress:
        print(f"itascc run: no scene given: generating one from the robot files -> "
              f"{out_dir / 'scene'}", file=sys.stderr)
    return generate_scene(program, out_dir / "scene", package_path=package_path)


def _has_robots(scene: Path, program) -> bool:
    """Whether the scene holds any joint of the spec's robots (then it is the whole
    scene; a scene with none is a world to add them to)."""
    try:
        spec = mujoco.MjSpec.from_file(str(scene))
    except ValueError as e:
        raise SceneError(f"MuJoCo cannot load scene `{scene}`: "
                         + " ".join(str(e).split())) from None
    names = {j.name for j in spec.joints}
    return any(j.name in names or j.name.rsplit("_", 1)[0] in names
               for j in program.joints)


#: the fastest control rate the loop takes (MuJoCo's timestep would shrink below 1 us)
MAX_RATE_HZ = 1e6
#: the most control steps of one run (the trace would be tens of GB beyond)
MAX_STEPS = 100_000_000


def _validate(rate_hz, duration, settle, decimate) -> None:
    """Refuse what MuJoCo cannot take, by name (the command line checks these too)."""
    from ..errors import UsageError

    if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz)
            and 0 < rate_hz <= MAX_RATE_HZ):
        raise UsageError(f"the control rate must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate_hz}")
    if duration is not None and not (math.isfinite(duration) and duration >= 0):
        raise UsageError(f"the duration must be a finite time >= 0 s, got {duration}")
    if duration is not None and duration * rate_hz > MAX_STEPS:
        raise UsageError(f"{duration:g} s at {rate_hz:g} Hz is more than {MAX_STEPS} control "
                         "steps")
    if not (math.isfinite(settle) and 0 <= settle <= 60):
        raise UsageError(f"settle must be in [0, 60] s, got {settle}")
    if int(decimate) < 1:
        raise UsageError(f"decimate must be >= 1, got {decimate}")


def simulate(ctl, scene, out_dir, *, duration=None, rate_hz: float = 1000.0,
             progress: bool = True, view: bool = False, settle: float = 0.3,
             decimate: int = 1, param_bodies: dict[str, str] | None = None,
             servo_damping: float = 1.0, robot_joints=(), info: dict | None = None,
             sensor_options: SensorOptions | None = None, measurements: bool = True,
             feed_twist: bool = True) -> RunResult:
    """Run a loaded controller ``ctl`` in ``scene``; stream ``out_dir/trace.csv``.

    ``param_bodies`` maps a pose parameter's name (``glass.pose``) to the MuJoCo body that
    gives it; by default a parameter ``<obj>.pose`` of 7 entries is read from body
    ``<obj>``. ``robot_joints``: every joint of the robots (mimic joints too), whose
    gravity is compensated. ``info`` goes into ``run.json`` from the start.

    A previous run's files in ``out_dir`` are removed first and ``run.json`` says
    ``"status": "running"`` until the run ends (``complete``); Ctrl-C leaves the rows up
    to then and ``"status": "interrupted"``, a write that fails ``"failed"``.

    Geometric uncertainty (docs/uncertainty.md): a twist parameter ``<obj>.twist`` is
    read from the body's free joint (world frame), or held at 0 with ``feed_twist=False``;
    the sensors of the manifest's estimator are simulated (``sensors.SimulatedSensors``,
    with ``sensor_options``) and their readings given to ``ctl.measure`` as they arrive,
    unless ``measurements=False`` (the estimator then keeps its prior).
    """
    _validate(rate_hz, duration, settle, decimate)
    out_dir = Path(out_dir)
    state_path = start_run(out_dir, {"scene": str(Path(scene).resolve()), **(info or {})})
    man = ctl.manifest
    model = load_scene(scene, man)  # with the range sensors' rangefinders, if any
    data = mujoco.MjData(model)
    joints = list(ctl.joint_names)
    plant = Plant.of(model, ctl, scene, robot_joints)

    # --- control period and substeps
    ctrl_dt = 1.0 / float(rate_hz)
    if ctrl_dt < model.opt.timestep * (1 - 1e-9):
        model.opt.timestep = ctrl_dt
    n_sub = max(1, int(round(ctrl_dt / model.opt.timestep)))
    ctrl_dt = n_sub * model.opt.timestep  # what is actually run

    # --- free bodies (traced) and pose parameters (sensed)
    free = []  # (body name, body id) of the objects' free joints
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE and j not in plant.robot_free:
            b = model.jnt_bodyid[j]
            free.append((mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b), b))
    p_default = np.array(man.get("parameter_defaults") or [], dtype=float)
    sensed, twists = _sensed(model, man, param_bodies, feed_twist)

    def read_p(p):
        mujoco.mj_kinematics(model, data)
        for start, bid in sensed:
            p[start: start + 3] = data.xpos[bid]
            p[start + 3: start + 7] = data.xquat[bid]
        for start, dof, bid in twists:  # a free joint's qvel: v (world), w (body frame)
            p[start: start + 3] = data.qvel[dof: dof + 3]
            p[start + 3: start + 6] = data.xmat[bid].reshape(3, 3) @ data.qvel[dof + 3: dof + 6]
        return p

    # --- initial state
    q0 = np.array(man["extra"]["initial_configuration"], dtype=float)
    mujoco.mj_resetData(model, data)
    data.qpos[plant.qadr] = q0
    _command(model, data, plant, q0, np.zeros_like(q0), np.zeros(len(plant.servo_act)))
    mujoco.mj_forward(model, data)
    kp, kv, added_kv = _servo_gains(model, data, plant.servo_act, servo_damping)
    ff = kv / np.where(kp > 0, kp, 1.0)  # velocity feed-forward (see _servo_gains)
    for _ in range(int(round(settle / model.opt.timestep))):
        _bias_compensation(model, data, plant.dofs)
        mujoco.mj_step(model, data)

    # --- duration
    phases = [ph["name"] for ph in man["phases"]]
    last = len(phases) - 1
    fixed = duration is not None
    t_end = float(duration) if fixed else MAX_DURATION_S
    n_max = int(math.floor(t_end / ctrl_dt + 1e-9)) + 1

    velocities = list(ctl.velocity_names)
    suite = (SimulatedSensors(man, model, data, sensor_options)
             if measurements and ctl.sensors else None)
    states = list(ctl.state_names)
    est = np.zeros(2 * len(states))  # estimate, then standard deviations
    writer = TraceWriter(out_dir / "trace.csv", output_names=ctl.output_names, joints=joints,
                         phases=phases, status_names=ctl.status_names,
                         bodies=[b for b, _ in free], velocities=velocities,
                         decimate=decimate, estimates=states)
    acc = SummaryAccumulator(output_names=ctl.output_names, joints=joints, phases=phases,
                             status_names=ctl.status_names,
                             joint_limits=man["extra"]["joint_limits"])
    viewer = _open_viewer(model, data) if view else None
    bar = Progress(t_end, enabled=progress)
    ctl.reset()
    q_cmd = q0.copy()
    p = p_default.copy()
    wall0 = time.perf_counter()
    ctl_time = 0.0
    last_start = None
    phase_qpos: dict[str, list[float]] = {}
    status = "complete"
    fb = np.zeros(3 * len(free))
    try:
        for k in range(n_max):
            t = k * ctrl_dt
            q = data.qpos[plant.qadr].copy()
            read_p(p)
            if suite is not None:  # readings taken now, then those that have arrived
                suite.tick(t, q)
                suite.deliver(t, ctl)
            phase_now = ctl.phase
            c0 = time.perf_counter()
            r = ctl.step(q, t, p if p.size else None)
            ctl_time += time.perf_counter() - c0
            if states:
                xe, Pe = ctl.estimate()
                est[:] = np.concatenate([xe, np.sqrt(np.maximum(np.diag(Pe), 0.0))])
            if phases[phase_now] not in phase_qpos:
                phase_qpos[phases[phase_now]] = [float(v) for v in data.qpos]
            for i, (_name, b) in enumerate(free):
                fb[3 * i: 3 * i + 3] = data.xpos[b]
            writer.row(t, phase_now, r.y, q, r.qdot, r.status, fb, est if states else None)
            acc.add(t, phase_now, r.y, q, r.status)
            if phase_now == last and last_start is None:
                last_start = t
                if not fixed:
                    t_end = run_end(t)
                    bar.total = t_end
            if t >= t_end - 1e-9 or r.status == _DONE:  # DONE: the task says it is finished
                break
            q_next = ctl.integrate(q_cmd, r.qdot, ctrl_dt)
            rate = (q_next - q_cmd) / ctrl_dt  # (NQ,) of the 1-dof coordinates: qdot
            q_cmd = q_next
            q_cmd[plant.servo_q] = np.clip(q_cmd[plant.servo_q], plant.lo, plant.hi)
            _command(model, data, plant, q_cmd, rate, ff)
            for _ in range(n_sub):
                _bias_compensation(model, data, plant.dofs)
                mujoco.mj_step(model, data)
            if viewer is not None:
                viewer = _sync(viewer, t, wall0)
            bar.update(t, phases[phase_now])
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    except RunOutputError:
        status = "failed"
        raise
    finally:
        writer.close()
        wall = time.perf_counter() - wall0
        if viewer is not None:
            viewer.close()
        summary = acc.result()
        summary.update(info or {})
        summary.update({"status": status, "trace_rows": writer.rows,
                        "scene": str(Path(scene).resolve()), "control_rate_hz": 1.0 / ctrl_dt,
                        "physics_timestep_s": float(model.opt.timestep), "substeps": n_sub,
                        "wall_s": wall})
        if status != "complete":  # what is known of a run that did not finish
            _write_partial(state_path, summary)
    bar.done(summary.get("duration_s", 0.0), wall)
    mujoco.mj_forward(model, data)
    servo_names = [joints[i] for i in plant.servo_q]
    summary.update({
        "speed": summary.get("duration_s", 0.0) / wall if wall > 0 else float("inf"),
        "controller_step_us": 1e6 * ctl_time / max(1, summary["steps"]),
        "final_free_bodies": {b: [float(v) for v in data.xpos[bid]] for b, bid in free},
        "final_qpos": [float(v) for v in data.qpos],
        "phase_start_qpos": phase_qpos,
        "final_contacts": _free_body_contacts(model, data, {b for _, b in free}),
        "final_actuator_force": {j: float(data.actuator_force[a])
                                 for j, a in zip(servo_names, plant.servo_act, strict=True)},
        "free_bodies": [b for b, _ in free],
        "renamed_trace_columns": {a: b for a, b in zip(
            trace_header(ctl.output_names, joints, [b for b, _ in free], velocities,
                         states)[0],
            writer.header, strict=True) if a != b},
        "servo_kp": {j: float(v) for j, v in zip(servo_names, kp, strict=True)},
        "servo_kv": {j: float(v) for j, v in zip(servo_names, kv, strict=True)},
        "servo_kv_added": bool(added_kv),
        "servo_damping_ratio": float(servo_damping),
    })
    if ctl.sensors:  # what the estimator did with the readings (docs/uncertainty.md)
        summary.update(suite.summary(ctl.status_names) if suite is not None
                       else {"measurements": {}})
        summary["feed_twist"] = bool(feed_twist)
    out = RunResult(out_dir=out_dir, build_dir=Path(), trace_path=writer.path,
                    state_path=state_path, summary=summary)
    write_state(out.state_path, out.summary)
    return out


def _write_partial(path: Path, summary: dict) -> None:
    try:
        write_state(path, summary)
    except RunOutputError:
        pass  # the disk is full: run.json keeps saying "running", never "complete"


def _sensed(model, man: dict, param_bodies, feed_twist: bool = True,
            ) -> tuple[list[tuple[int, int]], list[tuple[int, int, int]]]:
    """(start in p, body id) of every pose parameter read from a body of the scene, and
    (start in p, qvel address of its free joint, body id) of every twist parameter
    ``<obj>.twist`` read from a moving body (docs/uncertainty.md)."""
    sensed, twists = [], []
    for par in man.get("parameters") or []:
        name = par["name"]
        if name.endswith(".twist") and int(par["length"]) == 6:
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name[: -len(".twist")])
            jnt = [j for j in range(model.njnt) if model.jnt_bodyid[j] == bid
                   and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE] if bid >= 0 else []
            if jnt and feed_twist:
                twists.append((int(par["start"]), int(model.jnt_dofadr[jnt[0]]), bid))
            elif feed_twist:
                print(f"itascc run: warning: parameter `{name}` is not sensed in the scene; "
                      "using its default", file=sys.stderr)
            continue
        body = (param_bodies or {}).get(name)
        if body is None and name.endswith(".pose") and int(par["length"]) == 7:
            body = name[: -len(".pose")]
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body) if body else -1
        if int(par["length"]) == 7 and bid >= 0:
            sensed.append((int(par["start"]), bid))
        else:
            print(f"itascc run: warning: parameter `{name}` is not sensed in the scene; "
                  "using its default", file=sys.stderr)
    return sensed, twists


def _command(model, data, plant: Plant, q_cmd: np.ndarray, rate: np.ndarray,
             ff: np.ndarray) -> None:
    """Servo inputs for the commanded configuration: the position of each 1-dof
    coordinate plus the velocity feed-forward kv/kp * its rate, and the pose of each free
    base's mocap target."""
    i = plant.servo_q
    data.ctrl[plant.servo_act] = np.clip(q_cmd[i] + ff * rate[i], plant.lo, plant.hi)
    for k, m in plant.mocap:
        data.mocap_pos[m] = q_cmd[k:k + 3]
        data.mocap_quat[m] = q_cmd[k + 3:k + 7]


def _sync(viewer, t: float, wall0: float):
    if not viewer.is_running():
        return None
    viewer.sync()
    lag = t - (time.perf_counter() - wall0)
    if lag > 0:
        time.sleep(lag)
    return viewer


def _free_body_contacts(model, data, bodies: set[int]) -> list[dict]:
    """The contacts of the free bodies in ``data`` (after a forward pass): geom names,
    penetration (m, > 0 inside) and normal force (N)."""
    out = []
    f = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        b1, b2 = model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]
        if b1 not in bodies and b2 not in bodies:
            continue
        mujoco.mj_contactForce(model, data, i, f)
        out.append({"geom1": mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, c.geom1),
                    "geom2": mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, c.geom2),
                    "penetration_m": float(-c.dist), "normal_force_n": float(f[0])})
    return out


def _bias_compensation(model, data, dofs: np.ndarray) -> None:
    """Gravity and Coriolis compensation of the robot joints, as the LWR's own joint
    controller does: the joint torques add the bias forces of the current state
    (``qfrc_bias``, from the last forward pass, one physics step old), so the position
    servos only track the motion instead of sagging by a configuration-dependent amount.
    Free objects (the glass) keep their weight; contact forces are not compensated."""
    data.qfrc_applied[dofs] = data.qfrc_bias[dofs]


def _servo_gains(model, data, act, zeta: float):
    """Position servo gains ``kp``, ``kv`` of the actuators ``act``; adds damping if absent.

    A MuJoCo ``<position>`` actuator applies ``kp (ctrl - q) - kv qdot`` (``gainprm[0]`` =
    kp, ``biasprm[2]`` = -kv). Without ``kv`` (the scene's actuators) the servo is damped by
    the joint damping alone: damping ratios 0.01-0.2 for this arm, and the closed loop
    with the task controller rings and goes unstable. So, when every actuator has
    ``kv = 0``, ``kv`` is set here (in the loaded model only, not in the file) to give the
    damping ratio ``zeta`` with the joint's own inertia at the initial configuration:
    ``kv = 2 zeta sqrt(kp M_jj) - damping_j`` (at least 0). The velocity feed-forward
    ``ctrl = q_cmd + kv/kp qdot_cmd`` then makes the force
    ``kp (q_cmd - q) + kv (qdot_cmd - qdot)``, a PD servo tracking (q_cmd, qdot_cmd).
    ``zeta <= 0`` leaves the model as it is. Returns (kp, kv, added).
    """
    kp = model.actuator_gainprm[act, 0].copy()
    kv = -model.actuator_biasprm[act, 2].copy()
    if zeta <= 0 or np.any(kv > 0):
        return kp, np.maximum(kv, 0.0), False
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    dof = model.jnt_dofadr[model.actuator_trnid[act, 0]]
    kv = np.maximum(0.0, 2.0 * zeta * np.sqrt(kp * np.diag(M)[dof]) - model.dof_damping[dof])
    model.actuator_biasprm[act, 2] = -kv
    return kp, kv, True


def _open_viewer(model, data):
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        print("itascc run: --view: no display (DISPLAY/WAYLAND_DISPLAY unset); "
              "running headless", file=sys.stderr)
        return None
    try:
        import mujoco.viewer

        return mujoco.viewer.launch_passive(model, data)
    except Exception as e:  # noqa: BLE001 - a viewer problem must not stop the run
        print(f"itascc run: --view: cannot open the viewer ({e}); running headless",
              file=sys.stderr)
        return None
