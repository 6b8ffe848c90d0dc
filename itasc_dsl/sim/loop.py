"""Run a compiled controller against a MuJoCo scene: physics on, trace, figures, renders.

    from itasc_dsl.sim import run_spec
    res = run_spec("specs/pinch_grasp.itasc", "out/run")      # compile, simulate, plot
    res.trace_path, res.figures, res.summary

The closed loop (one control tick every ``1/rate_hz`` s of simulated time):

1. measure: the robot joint positions are read from MuJoCo ``qpos`` (by joint name, in the
   manifest's joint order); the pose of every object whose pose is a runtime parameter
   (``<object>.pose``: x y z qw qx qy qz) is read from the MuJoCo body of the same name
   (its frame, in world coordinates). This is *perfect sensing* of the object pose: no
   noise, no delay, the true simulated pose.
2. control: ``ctl.step(q_measured, t, p)`` gives ``qdot``.
3. actuate: ``qdot`` is integrated into a commanded position ``q_cmd += qdot / rate_hz``
   (``q_cmd`` starts at the spec's initial configuration and is clipped to the actuator's
   ``ctrlrange``), written to the position actuator of each joint (actuator name = joint
   name) with a velocity feed-forward: ``ctrl = q_cmd + kv/kp qdot``, so the servo force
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

The trace (``trace.csv``, architecture.md): one row per control step with ``t``,
``phase`` (the name of the phase active during the step), every output by its spec name
(an output named like a joint column, ``q.<joint>``, is that joint's position and appears
once, as the joint column), ``q.<joint>`` (measured) and ``qdot.<joint>`` (the
controller's command) per joint,
``status`` (the status code's name) and ``<body>.x``, ``<body>.y``, ``<body>.z`` for every
body with a free joint in the scene.

``run.json`` holds the summary numbers and what renders and checks need beyond the trace:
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

from ..errors import SceneError  # noqa: E402
from .defaults import HOLD_TIME_S, MAX_DURATION_S, run_end  # noqa: E402,F401
from .progress import Progress  # noqa: E402
from .sensors import SensorOptions, SimulatedSensors, load_scene  # noqa: E402
from .trace import (  # noqa: E402
    RunResult,
    Trace,
    common_summary,
    load_state,
    load_trace,
    write_state,
    write_trace,
)

__all__ = ["RunResult", "run_spec", "simulate", "Trace", "load_trace", "load_state"]

# ---- the run ---------------------------------------------------------------------------


def run_spec(spec, out_dir, *, scene=None, duration=None, rate_hz: float = 1000.0,
             overrides: dict[str, str] | None = None, progress: bool = True,
             view: bool = False, build_dir=None, figures: bool = True,
             settle: float = 0.3, decimate: int = 1, servo_damping: float = 1.0,
             **uncertainty) -> RunResult:
    """Compile ``spec``, load the controller and run it against a MuJoCo scene.

    spec:      path of the .itasc file.
    out_dir:   folder for ``trace.csv``, ``run.json`` and the figures (created).
    scene:     MJCF scene; default the spec's ``scene`` statement (relative to the spec).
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
    pipe = Pipeline(dict(overrides or {}))
    program = pipe.check_file(spec).program
    if scene is None:
        if not program.scene:
            raise SceneError(f"{spec} has no `scene` statement: give the MuJoCo scene with "
                             "`--scene FILE.xml` (or add `scene \"FILE.xml\"` to the spec)")
        scene = spec.parent / program.scene
    scene = Path(scene)
    if not scene.is_file():
        raise SceneError(f"scene file `{scene}` not found" if not scene.exists()
                         else f"scene `{scene}` is not a file")
    t0 = time.perf_counter()
    if progress:
        print(f"itascc run: compiling {spec} -> {build_dir}", file=sys.stderr)
    pipe.compile_program(program, build_dir)
    compile_s = time.perf_counter() - t0
    ctl = load_controller(build_dir)
    param_bodies = {o.parameter: o.name for o in program.objects if o.parameter}
    res = simulate(ctl, scene, out_dir, duration=duration, rate_hz=rate_hz,
                   progress=progress, view=view, settle=settle, decimate=decimate,
                   param_bodies=param_bodies, servo_damping=servo_damping, **uncertainty)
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


def simulate(ctl, scene, out_dir, *, duration=None, rate_hz: float = 1000.0,
             progress: bool = True, view: bool = False, settle: float = 0.3,
             decimate: int = 1, param_bodies: dict[str, str] | None = None,
             servo_damping: float = 1.0, sensor_options: SensorOptions | None = None,
             measurements: bool = True, feed_twist: bool = True) -> RunResult:
    """Run a loaded controller ``ctl`` in ``scene``; write ``out_dir/trace.csv``.

    ``param_bodies`` maps a pose parameter's name (``glass.pose``) to the MuJoCo body that
    gives it; by default a parameter ``<obj>.pose`` of 7 entries is read from body ``<obj>``.

    Geometric uncertainty (docs/uncertainty.md): a twist parameter ``<obj>.twist`` is
    read from the body's free joint (world frame), or held at 0 with ``feed_twist=False``;
    the sensors of the manifest's estimator are simulated (``sensors.SimulatedSensors``,
    with ``sensor_options``) and their readings given to ``ctl.measure`` as they arrive,
    unless ``measurements=False`` (the estimator then keeps its prior).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    man = ctl.manifest
    model = load_scene(scene, man)  # with the range sensors' rangefinders, if any
    data = mujoco.MjData(model)
    joints = list(ctl.joint_names)
    nq = len(joints)

    # --- control period and substeps
    ctrl_dt = 1.0 / float(rate_hz)
    if ctrl_dt < model.opt.timestep * (1 - 1e-9):
        model.opt.timestep = ctrl_dt
    n_sub = max(1, int(round(ctrl_dt / model.opt.timestep)))
    ctrl_dt = n_sub * model.opt.timestep  # what is actually run

    # --- joints and actuators by name
    qadr = np.zeros(nq, dtype=int)
    act = np.zeros(nq, dtype=int)
    jids = []
    for i, name in enumerate(joints):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        jids.append(jid)
        if jid < 0:
            raise SceneError(f"scene {scene} has no joint `{name}` (a joint of the controller)")
        qadr[i] = model.jnt_qposadr[jid]
        aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if aid < 0:
            raise SceneError(f"scene {scene} has no actuator `{name}` for joint `{name}`")
        if model.actuator_trnid[aid, 0] != jid:
            raise SceneError(f"actuator `{name}` of scene {scene} does not drive joint "
                             f"`{name}`")
        act[i] = aid
    lo = model.actuator_ctrlrange[act, 0].copy()
    hi = model.actuator_ctrlrange[act, 1].copy()
    limited = model.actuator_ctrllimited[act].astype(bool)
    lo[~limited] = -np.inf
    hi[~limited] = np.inf

    # --- free bodies (traced) and pose parameters (sensed)
    free = []  # (body name, qpos address)
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            b = model.jnt_bodyid[j]
            free.append((mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b), b))
    p_default = np.array(man.get("parameter_defaults") or [], dtype=float)
    sensed = []  # (start, body id)
    twists = []  # (start, qvel address of the body's free joint, body id)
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
    data.qpos[qadr] = q0
    data.ctrl[act] = np.clip(q0, lo, hi)
    mujoco.mj_forward(model, data)
    kp, kv, added_kv = _servo_gains(model, data, act, qadr, servo_damping)
    ff = kv / kp  # velocity feed-forward through the position input (see _servo_gains)
    dofs = np.array([model.jnt_dofadr[j] for j in jids], dtype=int)
    for _ in range(int(round(settle / model.opt.timestep))):
        _bias_compensation(model, data, dofs)
        mujoco.mj_step(model, data)

    # --- duration
    phases = [ph["name"] for ph in man["phases"]]
    last = len(phases) - 1
    fixed = duration is not None
    t_end = float(duration) if fixed else MAX_DURATION_S
    n_max = int(math.floor(t_end / ctrl_dt + 1e-9)) + 1

    # --- trace buffers
    ny = len(ctl.output_names)
    T = np.zeros(n_max)
    PH = np.zeros(n_max, dtype=int)
    ST = np.zeros(n_max, dtype=int)
    Y = np.zeros((n_max, ny))
    Q = np.zeros((n_max, nq))
    QD = np.zeros((n_max, nq))
    FB = np.zeros((n_max, 3 * len(free)))
    suite = (SimulatedSensors(man, model, data, sensor_options)
             if measurements and ctl.sensors else None)
    states = list(ctl.state_names)
    EST = np.zeros((n_max, 2 * len(states)))  # estimate, then standard deviations

    viewer = _open_viewer(model, data) if view else None
    bar = Progress(t_end, enabled=progress)
    ctl.reset()
    q_cmd = q0.copy()
    p = p_default.copy()
    wall0 = time.perf_counter()
    ctl_time = 0.0
    last_start = None
    phase_qpos: dict[str, list[float]] = {}
    k = 0
    for k in range(n_max):
        t = k * ctrl_dt
        q = data.qpos[qadr].copy()
        read_p(p)
        if suite is not None:  # readings taken now, then those that have arrived
            suite.tick(t, q)
            suite.deliver(t, ctl)
        phase_now = ctl.phase
        c0 = time.perf_counter()
        r = ctl.step(q, t, p if p.size else None)
        ctl_time += time.perf_counter() - c0
        T[k], PH[k], ST[k] = t, phase_now, r.status
        if phases[phase_now] not in phase_qpos:
            phase_qpos[phases[phase_now]] = [float(v) for v in data.qpos]
        Y[k], Q[k], QD[k] = r.y, q, r.qdot
        if states:
            xe, Pe = ctl.estimate()
            EST[k] = np.concatenate([xe, np.sqrt(np.maximum(np.diag(Pe), 0.0))])
        for i, (_name, b) in enumerate(free):
            FB[k, 3 * i: 3 * i + 3] = data.xpos[b]
        if phase_now == last and last_start is None:
            last_start = t
            if not fixed:
                t_end = run_end(t)
                bar.total = t_end
        if t >= t_end - 1e-9:
            break
        q_cmd = np.clip(q_cmd + r.qdot * ctrl_dt, lo, hi)
        data.ctrl[act] = np.clip(q_cmd + ff * r.qdot, lo, hi)
        for _ in range(n_sub):
            _bias_compensation(model, data, dofs)
            mujoco.mj_step(model, data)
        if viewer is not None:
            if not viewer.is_running():
                viewer = None
            else:
                viewer.sync()
                lag = t - (time.perf_counter() - wall0)
                if lag > 0:
                    time.sleep(lag)
        bar.update(t, phases[phase_now])
    n = k + 1
    wall = time.perf_counter() - wall0
    bar.done(T[n - 1], wall)
    if viewer is not None:
        viewer.close()
    mujoco.mj_forward(model, data)

    # --- write the trace and the summary
    trace_path = write_trace(
        out_dir / "trace.csv", output_names=ctl.output_names, joints=joints, phases=phases,
        status_names=ctl.status_names, t=T[:n], phase=PH[:n], y=Y[:n], q=Q[:n], qdot=QD[:n],
        status=ST[:n], bodies=[b for b, _ in free], body_xyz=FB[:n], decimate=decimate,
        estimates=states, est=EST[:n])
    summary = common_summary(
        output_names=ctl.output_names, joints=joints, phases=phases,
        status_names=ctl.status_names, joint_limits=man["extra"]["joint_limits"], t=T[:n],
        phase=PH[:n], y=Y[:n], q=Q[:n], status=ST[:n])
    summary.update({
        "scene": str(Path(scene).resolve()),
        "control_rate_hz": 1.0 / ctrl_dt,
        "physics_timestep_s": float(model.opt.timestep),
        "substeps": n_sub,
        "wall_s": wall,
        "speed": float(T[n - 1]) / wall if wall > 0 else float("inf"),
        "controller_step_us": 1e6 * ctl_time / n,
        "final_free_bodies": {b: [float(v) for v in data.xpos[bid]] for b, bid in free},
        "final_qpos": [float(v) for v in data.qpos],
        "phase_start_qpos": phase_qpos,
        "final_contacts": _free_body_contacts(model, data, {b for _, b in free}),
        "final_actuator_force": {j: float(data.actuator_force[a])
                                 for j, a in zip(joints, act, strict=True)},
        "free_bodies": [b for b, _ in free],
        "servo_kp": {j: float(v) for j, v in zip(joints, kp, strict=True)},
        "servo_kv": {j: float(v) for j, v in zip(joints, kv, strict=True)},
        "servo_kv_added": bool(added_kv),
        "servo_damping_ratio": float(servo_damping),
    })
    if ctl.sensors:  # what the estimator did with the readings (docs/uncertainty.md)
        summary.update(suite.summary(ctl.status_names) if suite is not None
                       else {"measurements": {}})
        summary["feed_twist"] = bool(feed_twist)
    out = RunResult(out_dir=out_dir, build_dir=Path(), trace_path=trace_path,
                    state_path=out_dir / "run.json", summary=summary)
    write_state(out.state_path, out.summary)
    return out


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


def _servo_gains(model, data, act, qadr, zeta: float):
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
