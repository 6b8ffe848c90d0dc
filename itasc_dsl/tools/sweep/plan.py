"""From a spec and a description to the runs to do: check, compile, expand, ship.

:func:`plan_sweep` checks the spec once per compile group (the runs' ``set.*`` values),
compiles each group once (a build whose generated sources are unchanged is reused
without calling gcc), checks every input name, metric and condition against the
controller and the scene before any run starts, draws the runs, and packs the
controllers and the scene as payloads for the workers.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import SceneError, UsageError
from ...front.diagnostics import did_you_mean
from .description import Description, RunInput, expand
from .expr import RunData, compile_expression, evaluate
from .runner import Payload, RunSettings, Task
from .scene import bundle_scene, check_edits
from .store import columns, run_key

__all__ = ["Plan", "plan_sweep", "DEFAULT_SUCCESS"]

#: the success condition when a description gives none: the spec's last phase is reached
DEFAULT_SUCCESS = ("reached_final_phase",)

_SUMMARY_SCALARS = ("final_phase", "steps", "duration", "joint_limit_violations",
                    "joint_limit_max_excess_rad", "reached_final_phase", "no_limit_violation")


@dataclass(frozen=True)
class Plan:
    """Everything a backend needs, and what the summary reads."""

    spec: Path
    spec_hash: str
    description: Description
    success: tuple[str, ...]
    scene: Path | None
    runs: tuple[RunInput, ...]
    tasks: tuple[Task, ...]
    payloads: dict[str, Payload]
    settings: RunSettings
    header: list[str]
    phases: tuple[str, ...]
    builds: dict[tuple, Path]  # compile group (its set values) -> build folder


def _digest(*parts: bytes) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(hashlib.sha256(p).digest())
    return h.hexdigest()[:16]


def _build(program, overrides: dict, build_root: Path):
    """Build ``program`` under ``build_root`` (one folder per generated source), reusing a
    build of the same sources; returns (folder, controller hash, name)."""
    from ...errors import ControllerLoadError
    from ...pipeline import Pipeline
    from ...runtime import load_controller

    pipe = Pipeline(overrides)
    sources = pipe.emit(pipe.synthesize(pipe.lower(program)))
    digest = _digest(sources.c_source.encode(), sources.manifest.encode())
    folder = build_root / f"{sources.name}-{digest}"
    same = all((folder / f"{sources.name}.{ext}").is_file()
               and (folder / f"{sources.name}.{ext}").read_text(encoding="utf-8") == text
               for ext, text in (("c", sources.c_source), ("yaml", sources.manifest)))
    if same:
        try:
            load_controller(folder)
            return folder, digest, sources.name
        except ControllerLoadError:
            pass  # an interrupted build: build again
    pipe.build(sources, folder)
    return folder, digest, sources.name


def _check_inputs(desc: Description, program, manifest: dict, scene: Path | None) -> None:
    """Every ``pose.*``, ``param.*`` and ``scene.*`` name exists for this controller and
    scene (``set.*`` names are the checker's: unknown ones are spec errors)."""
    physics = desc.simulation == "physics"
    pose_objects = {o.name: o.parameter for o in program.objects if o.parameter}
    sensed = set(pose_objects.values()) if physics else set()
    bodies = {v.target.rsplit(".", 1)[0] for v in desc.variables if v.section == "pose"}
    attrs = {v.target for v in desc.variables if v.section == "scene"}
    if physics:
        assert scene is not None
        check_edits(scene, bodies, attrs)
    else:
        for v in desc.variables:
            if v.section in ("scene", "sensor"):
                raise UsageError(f"{v.name}: {v.section} inputs need the physics simulation "
                                 "(this sweep is kinematic)", v.span)
        for body in sorted(bodies):
            if body not in pose_objects:
                raise UsageError(f"pose.{body}: a kinematic run can move only an object whose "
                                 "pose is a parameter (`object NAME param at ...`)"
                                 + did_you_mean(body, pose_objects))
    names = list(manifest.get("parameter_names") or [])
    scalars = [p["name"] for p in manifest.get("parameters") or [] if int(p["length"]) == 1]
    for v in desc.variables:
        if v.section != "param":
            continue
        if v.target not in names and v.target not in scalars:
            raise UsageError(f"{v.name}: the controller has no parameter `{v.target}`"
                             + did_you_mean(v.target, names + scalars), v.span)
        owner = next((p for p in sensed if v.target.startswith(p.rsplit(".", 1)[0] + ".")), None)
        if owner is not None:
            obj = owner.rsplit(".", 1)[0]
            raise UsageError(f"{v.name}: the MuJoCo loop senses `{owner}` from the scene "
                             f"body `{obj}`; move the body instead (pose.{obj}.x ...)", v.span)


def _check_expressions(desc: Description, success: tuple[str, ...], manifest: dict,
                       free_bodies: tuple[str, ...], build: Path) -> None:
    """Evaluate every metric and condition once on a stand-in trace (two rows of zeros
    with the columns this controller's trace.csv has: sim/trace.py's ``trace_header``),
    so that an unknown name or phase stops the sweep before its first run rather than
    failing every run."""
    from ...runtime import load_controller
    from ...sim.trace import trace_header

    ctl = load_controller(build)
    physics = desc.simulation == "physics"
    header, _ = trace_header(ctl.output_names, ctl.joint_names, free_bodies if physics else (),
                             getattr(ctl, "velocity_names", ctl.joint_names),
                             getattr(ctl, "state_names", ()) if physics else ())
    cols = {name: np.zeros(2) for name in header if name not in ("phase", "status")}
    phases = [ph["name"] for ph in manifest["phases"]]
    scalars: dict = {n: 0.0 for n in _SUMMARY_SCALARS} | {"final_phase": phases[-1]}
    scalars |= {v.name: (v.law.values[0] if v.law.values else 0.0) for v in desc.variables}
    run = RunData(cols, np.array([phases[0], phases[-1]], dtype=object),
                  np.array(["ok", "ok"], dtype=object), phases, scalars)
    for name, text in desc.metrics:
        if name in scalars or name in cols:
            raise UsageError(f"metric `{name}`: the name is taken (a column, summary number "
                             "or input); choose another", desc.spans.get(f"metrics.{name}"))
        value = evaluate(compile_expression(text, f"metric `{name}`"), run)
        if np.ndim(value) != 0 or isinstance(value, str):
            raise UsageError(f"metric `{name}` = `{text}` is not one number: reduce the column "
                             "with first(), last(), max(), min(), mean()",
                             desc.spans.get(f"metrics.{name}"))
        scalars[name] = 0.0
    for text in success:
        value = evaluate(compile_expression(text, f"success condition `{text}`"), run)
        if np.ndim(value) != 0:
            raise UsageError(f"success condition `{text}` is a column, not one condition: "
                             "reduce it (last(...) < 0.02, all(...))")


def plan_sweep(spec: str | Path, desc: Description, build_root: str | Path) -> Plan:
    """Check, compile, expand and pack a sweep (see the module docstring). Raises
    ``SpecErrors`` (the spec, with a group's ``set`` values) or ``UsageError``."""
    from ...pipeline import Pipeline

    spec = Path(spec)
    try:
        spec_bytes = spec.read_bytes()
    except OSError as e:
        raise UsageError(f"cannot read spec `{spec}`: {e.strerror or e}") from None
    spec_hash = _digest(spec_bytes)
    build_root = Path(build_root)
    # the compile groups, in the order their first run comes; a dry expansion (no
    # placement rule) gives the same groups as the real one
    groups: dict[tuple, None] = dict.fromkeys(r.overrides for r in expand(desc, None))
    programs = {g: Pipeline(dict(g)).check_file(spec).program for g in groups}
    first = programs[next(iter(groups))]
    scene = desc.scene
    if scene is None and first.scene:
        scene = (spec.parent / first.scene).resolve()
    if desc.simulation == "physics" and scene is None:
        raise SceneError(f"{spec} has no `scene` statement: give the MuJoCo scene "
                         "(`scene: FILE.xml` in the description, or --scene)")
    builds, payloads, ctl_of = {}, {}, {}
    manifest = None
    for g, program in programs.items():
        folder, digest, name = _build(program, dict(g), build_root)
        builds[g] = folder
        ctl_of[g] = digest
        files = tuple((f, (folder / f).read_bytes()) for f in (f"lib{name}.so", f"{name}.yaml"))
        payloads.setdefault(digest, Payload(digest, controller=files))
        if manifest is None:
            import yaml

            manifest = yaml.safe_load((folder / f"{name}.yaml").read_text(encoding="utf-8"))
    assert manifest is not None
    _check_inputs(desc, first, manifest, scene)
    accept = None
    free: tuple[str, ...] = ()
    if scene is not None and (desc.simulation == "physics" or desc.on):
        from ...sim.placement import scene_facts

        facts = scene_facts(scene, bodies=[b for b, _ in desc.on],
                            boxes=[g for _, g in desc.on])
        free = facts.free_bodies if desc.simulation == "physics" else ()
        if desc.on:
            def accept(values):
                for body, geom in desc.on:
                    pos = facts.bodies[body].pos
                    x = float(values.get(f"pose.{body}.x", pos[0]))
                    y = float(values.get(f"pose.{body}.y", pos[1]))
                    if not facts.boxes[geom].holds(x, y, facts.bodies[body].footprint_m):
                        return False
                return True
    elif desc.on:
        raise UsageError("`on` needs the scene (the spec has no `scene` statement)",
                         desc.spans.get("on"))
    success = desc.success or DEFAULT_SUCCESS
    _check_expressions(desc, success, manifest, free, next(iter(builds.values())))
    runs = expand(desc, accept)
    bundle = bundle_scene(scene) if desc.simulation == "physics" else None
    if bundle is not None:
        payloads[bundle.key] = Payload(bundle.key, scene=bundle)
    settings = RunSettings(
        desc.simulation, desc.duration, desc.rate_hz, desc.timeout_s, desc.metrics, success,
        spec_hash,
        param_bodies={o.parameter: o.name for o in first.objects if o.parameter},
        pose_params={o.name: o.parameter for o in first.objects if o.parameter},
        robot_joints=tuple(j.name for m in first.models for j in m.joints))
    tasks = []
    for r in runs:
        key = run_key({"spec": spec_hash, "controller": ctl_of[r.overrides],
                       "scene": bundle.key if bundle else None, "sim": desc.simulation,
                       "duration": desc.duration, "rate": desc.rate_hz, "values": r.values,
                       "seed": r.seed, "metrics": desc.metrics, "success": success})
        tasks.append(Task(r, key, ctl_of[r.overrides], bundle.key if bundle else None))
    header = columns([v.name for v in desc.variables], [m for m, _ in desc.metrics])
    return Plan(spec, spec_hash, desc, success, scene, tuple(runs), tuple(tasks), payloads,
                settings, header, tuple(ph["name"] for ph in manifest["phases"]), builds)
