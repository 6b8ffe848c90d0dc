"""``itascc``: the command line. The only place that prints diagnostics (with carets).

Exit codes: 0 success; 1 a mistake of the user's or the environment's (every error that
derives from ``itasc_dsl.errors.ItascError``: the spec or a file it names, a bad option
value, a missing compiler or scene); 2 bad command line syntax; 3 an internal error (a
bug: the message asks for a report, no traceback unless ``ITASC_DEBUG=1``).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path

from .errors import ItascError, SpecErrors, UsageError
from .front.diagnostics import Diagnostic, printable, render
from .front.source import Source
from .version import __version__


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except SpecErrors as e:
        _print_diagnostics(e.diagnostics, getattr(args, "_source", None))
        return 1
    except ItascError as e:
        where = f"{e.span}: " if e.span is not None else ""
        # a path or a name from the spec may hold terminal escapes: never print them raw
        print(printable(f"itascc: {where}error: {e.message}", keep="\n\t"), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("itascc: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `itascc ... | head`: the reader has gone; say nothing
        with contextlib.suppress(OSError, ValueError, AttributeError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as e:  # a folder that cannot be written, a full disk: not a bug
        what = f" `{e.filename}`" if e.filename else ""
        print(printable(f"itascc: error: cannot write or read{what}: {e.strerror or e}"),
              file=sys.stderr)
        return 1
    except Exception as e:  # noqa: BLE001 - last line of defence: no traceback for users
        if os.environ.get("ITASC_DEBUG"):
            traceback.print_exc()
        print(printable(f"itascc: internal error: {type(e).__name__}: {e}", keep="\n") + "\n"
              "This is a bug in itascc; please report it with the spec "
              "(set ITASC_DEBUG=1 for a traceback).", file=sys.stderr)
        return 3


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="itascc",
        description="Compile iTaSC task specifications (.itasc) into real-time C controllers.",
        epilog="Run `itascc COMMAND --help` for the options of a command.")
    p.add_argument("--version", action="version", version=f"itascc {__version__}")
    sub = p.add_subparsers(title="commands", metavar="COMMAND")

    def command(name: str, help_text: str, func: Callable[[argparse.Namespace], int],
                ) -> argparse.ArgumentParser:
        c = sub.add_parser(name, help=help_text, description=help_text)
        c.set_defaults(func=func, command=name)
        return c

    def spec_arg(c: argparse.ArgumentParser) -> None:
        c.add_argument("spec", metavar="SPEC", help="the .itasc file")
        c.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                       help="override a flag (on/off) or a constant (a value, with a unit that "
                            "fits the constant's, e.g. `k=2 1/s`, or a plain number in SI "
                            "units); may be repeated")

    c = command("check", "check a spec; print every error and warning", _check)
    spec_arg(c)
    c.add_argument("-W", "--no-warnings", action="store_true", help="do not print warnings")

    c = command("fmt", "print the spec in canonical layout (comments kept)", _fmt)
    c.add_argument("spec", metavar="SPEC", help="the .itasc file")
    c.add_argument("-i", "--in-place", action="store_true", help="rewrite the file")
    c.add_argument("--check", action="store_true",
                   help="exit 1 if the file is not in canonical layout; print nothing else")

    c = command("dump", "print the AST or the checked IR as YAML (stable order)", _dump)
    spec_arg(c)
    what = c.add_mutually_exclusive_group(required=True)
    what.add_argument("--ast", action="store_true", help="the syntax tree")
    what.add_argument("--ir", action="store_true", help="the checked task program")

    c = command("compile", "generate and build the C controller", _compile)
    spec_arg(c)
    c.add_argument("-o", "--output", metavar="DIR", required=True,
                   help="output folder (created); receives NAME.c, NAME.h, NAME.yaml, "
                        "libNAME.so")
    c.add_argument("--timings", action="store_true",
                   help="print the time each stage took (read, parse, cache, check, lower, "
                        "synthesize, emit, build)")
    _cache_options(c)

    c = command("solve", "position-level check with IPOPT: a configuration that meets the "
                "constraints of a phase and optimises its lowest-priority rows", _solve)
    spec_arg(c)
    c.add_argument("--phase", metavar="NAME", help="phase to solve (default: the last one)")
    c.add_argument("--verbose", action="store_true",
                   help="also print what IPOPT and CasADi said while solving")

    c = command("analyze", "rank, degrees of freedom, redundant and conflicting "
                "constraints, and singularities, per phase and level, at a configuration",
                _analyze)
    spec_arg(c)
    c.add_argument("--q", metavar="VALUES", default="initial",
                   help="the configuration: `initial` (the default), `solved` (where "
                        "`itascc solve` converges for --phase, or the last phase), N "
                        "comma-separated joint values in joint order (SI: rad, m; or with a "
                        "unit: 30deg, 5mm), or JOINT=VALUE items changing the initial "
                        "configuration (e.g. `arm_j2=40deg,arm_j4=-1.2`)")
    c.add_argument("--phase", metavar="NAME", action="append",
                   help="analyse this phase only (may be repeated; default: every phase)")
    c.add_argument("--tau", metavar="S", type=float, default=0.0,
                   help="time into each phase at which targets are evaluated (default 0)")
    c.add_argument("--format", choices=("text", "yaml", "json"), default="text",
                   help="text (tables, default) or machine-readable yaml/json")

    c = command("run", "run the controller against the MuJoCo scene (physics on); writes "
                "trace.csv and figures", _run)
    spec_arg(c)
    c.add_argument("--scene", metavar="MJCF", help="scene file (default: the spec's `scene`; "
                   "without either, one is generated from the robot files)")
    c.add_argument("--package-path", metavar="DIR", action="append", default=[],
                   help="where URDF `package://` mesh paths are looked up (may be repeated; "
                   "also ITASC_PACKAGE_PATH and ROS_PACKAGE_PATH)")
    c.add_argument("--duration", metavar="S", type=float, help="simulated seconds")
    c.add_argument("--rate", metavar="HZ", type=float, default=1000.0,
                   help="control rate (default 1000 Hz)")
    c.add_argument("--out", metavar="DIR", default="out/run", help="output folder")
    c.add_argument("--view", action="store_true", help="open the MuJoCo viewer if possible")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")

    _sweep_parser(command("sweep", "many runs of the spec over object poses, parameters, "
                          "--set values and scene options, on a local process pool or a Ray "
                          "cluster; one result row per run (docs/sweep.md)", _sweep),
                  spec_arg)

    c = command("lsp", "a Language Server Protocol server over stdio, for editors "
                "(docs/editors.md)", _lsp)
    c.add_argument("--stdio", action="store_true",
                   help="serve over stdin/stdout (the only transport; accepted because "
                        "editors pass it)")
    c.add_argument("--debounce", metavar="S", type=float, default=None,
                   help="seconds to wait after an edit before checking (default 0.3)")
    return p


# ---- helpers ------------------------------------------------------------------------------


def _overrides(args: argparse.Namespace) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in args.set:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise UsageError(f"--set expects NAME=VALUE, got `{item}`")
        out[name.strip()] = value.strip()
    return out


def _pipeline(args: argparse.Namespace):
    from .pipeline import Pipeline

    if getattr(args, "_pipeline", None) is None:
        args._pipeline = Pipeline(_overrides(args) if hasattr(args, "set") else {})
    return args._pipeline


def _load(args: argparse.Namespace) -> tuple[Source, object]:
    pipe = _pipeline(args)
    source = pipe.read(args.spec)
    args._source = source  # diagnostics draw their carets from it
    return source, pipe.parse(source)


def _other_sources(diags: Sequence[Diagnostic], source: Source | None) -> dict[str, Source]:
    """The texts of the other files the diagnostics point into (imported specs), read
    again by the names they carry, so that their carets are drawn from the right file."""
    from .front.parser import read_source

    if source is None:  # the spec itself could not be read: it imported nothing
        return {}
    names = {sp.file for d in diags for sp in (d.span, *(n.span for n in d.notes))}
    out = {}
    for name in names - {source.name}:
        with contextlib.suppress(ItascError):
            out[name] = read_source(name)
    return out


def _print_diagnostics(diags: Sequence[Diagnostic], source: Source | None) -> None:
    others = _other_sources(diags, source)
    for d in diags:
        print(render(d, source, others), file=sys.stderr)
    errors = sum(1 for d in diags if d.severity == "error")
    warnings = len(diags) - errors
    parts = []
    if errors:
        parts.append(f"{errors} error{'s' if errors != 1 else ''}")
    if warnings:
        parts.append(f"{warnings} warning{'s' if warnings != 1 else ''}")
    if parts:
        print(" and ".join(parts) + " generated.", file=sys.stderr)


def _checked(args: argparse.Namespace) -> tuple[Source, object, list[Diagnostic]]:
    source, spec = _load(args)
    checked = _pipeline(args).check(spec, source)  # type: ignore[arg-type]
    return source, checked.program, list(checked.warnings)


# ---- commands ---------------------------------------------------------------------------------


def _check(args: argparse.Namespace) -> int:
    source, _program, warnings = _checked(args)
    if warnings and not args.no_warnings:
        _print_diagnostics(warnings, source)
    return 0


def _fmt(args: argparse.Namespace) -> int:
    from .front.fmt import format_spec

    source, spec = _load(args)
    text = format_spec(spec, source)  # type: ignore[arg-type]
    if args.check:
        return 0 if text == source.text else 1
    if args.in_place:
        if text != source.text:
            _rewrite(Path(args.spec), text)
        return 0
    sys.stdout.write(text)
    return 0


def _rewrite(path: Path, text: str) -> None:
    """Replace the contents of ``path`` by ``text`` atomically, as ``fmt -i`` does.

    A symlink is written through to its target (and stays a symlink); the new file keeps
    the old one's permission bits (and owner, where allowed); the temporary file is made
    by ``mkstemp`` in the target's folder (unpredictable name, O_EXCL, mode 0600 until it
    is complete), so that no other file can be overwritten through it."""
    import stat
    import tempfile

    real = Path(os.path.realpath(path))
    tmp = None
    try:
        st = os.stat(real)
        fd, tmp = tempfile.mkstemp(dir=real.parent, prefix=f".{real.name}.", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, stat.S_IMODE(st.st_mode))
        with contextlib.suppress(OSError):  # only root may give a file away
            os.chown(tmp, st.st_uid, st.st_gid)
        os.replace(tmp, real)
    except OSError as e:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise UsageError(f"cannot rewrite `{path}`: {e.strerror or e}") from None


def _dump(args: argparse.Namespace) -> int:
    if args.ast:
        from .front.astdump import dump_ast

        _source, spec = _load(args)
        sys.stdout.write(dump_ast(spec))  # type: ignore[arg-type]
        return 0
    from .front.irdump import dump

    _source, program, _warnings = _checked(args)
    sys.stdout.write(dump(program))  # type: ignore[arg-type]
    return 0


def _cache_options(c: argparse.ArgumentParser) -> None:
    from .backend.cache import cache_dir

    c.add_argument("--no-cache", action="store_true",
                   help="neither use nor fill the build cache (also ITASC_NO_CACHE=1; "
                        f"the cache is in ITASC_CACHE_DIR, here {cache_dir()})")


def _compile(args: argparse.Namespace) -> int:
    import time

    t0 = time.perf_counter()
    out = Path(args.output)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"cannot create `{out}`: {e.strerror or e}") from None
    pipe = _pipeline(args)
    # nothing read from or written to the cache folder, the parser's too; through the
    # environment, restored afterwards so that an in-process caller keeps its cache
    before = os.environ.get("ITASC_NO_CACHE")
    if args.no_cache:
        pipe.cache = False
        os.environ["ITASC_NO_CACHE"] = "1"
    try:
        source, spec = _load(args)
        built = pipe.compile_parsed(source, spec, out)  # type: ignore[arg-type]
    finally:
        if before is None:
            os.environ.pop("ITASC_NO_CACHE", None)
        else:
            os.environ["ITASC_NO_CACHE"] = before
    if pipe.warnings:
        _print_diagnostics(pipe.warnings, source)
    dt = time.perf_counter() - t0
    name = built.name
    how = (" (from the build cache)" if built.cached else
           " (only its values part compiled: the structure came from the build cache)"
           if built.retuned else "")
    print(printable(f"itascc: wrote {out}/{name}.c, .h, .yaml and lib{name}.so in {dt:.2f} s"
                    f"{how}"),
          file=sys.stderr)
    if args.timings:
        for stage, seconds in pipe.timings.items():
            print(f"  {stage:<11} {seconds:8.3f} s", file=sys.stderr)
    return 0


def _solve(args: argparse.Namespace) -> int:
    from .tools.position import report, solve

    source, program, warnings = _checked(args)
    if warnings:
        _print_diagnostics(warnings, source)
    phases = [p.name for p in program.phases]  # type: ignore[attr-defined]
    if args.phase is not None and args.phase not in phases:
        from .front.diagnostics import did_you_mean

        raise UsageError(f"--phase: no phase `{args.phase}`" + did_you_mean(args.phase,
                                                                             phases))
    sol = solve(program, args.phase)  # type: ignore[arg-type]
    print(report(sol, verbose=args.verbose))
    return 0 if sol.feasible else 1


def _analyze(args: argparse.Namespace) -> int:
    import math

    from .front.diagnostics import did_you_mean
    from .tools.analyze import analyze
    from .tools.analyze_text import render_text, to_plain
    from .tools.configuration import BadConfiguration, parse_configuration

    source, program, warnings = _checked(args)
    if warnings:
        _print_diagnostics(warnings, source)
    phases = [p.name for p in program.phases]  # type: ignore[attr-defined]
    for name in args.phase or ():
        if name not in phases:
            raise UsageError(f"--phase: no phase `{name}`" + did_you_mean(name, phases))
    if not math.isfinite(args.tau) or args.tau < 0:
        raise UsageError(f"--tau must be a time >= 0 s, got {args.tau}")
    text = args.q.strip()
    origin = None
    if text == "solved":
        from .tools.position import solve

        target = args.phase[-1] if args.phase else None
        sol = solve(program, target)  # type: ignore[arg-type]
        q = list(sol.q)
        origin = f"the configuration `itascc solve` finds for phase `{sol.phase}`"
    elif text == "initial":
        q = None
    else:
        try:
            q = list(parse_configuration(text, program))  # type: ignore[arg-type]
        except BadConfiguration as e:
            raise UsageError(str(e)) from None
        origin = "the given configuration"
    result = analyze(program, q, args.tau, args.phase, origin)  # type: ignore[arg-type]
    if args.format == "text":
        sys.stdout.write(render_text(result))
    elif args.format == "json":
        import json

        sys.stdout.write(json.dumps(to_plain(result), indent=2) + "\n")
    else:
        from .yamlout import dump_yaml

        sys.stdout.write(dump_yaml(to_plain(result)))
    return 0


#: `itascc run`: the largest control rate and number of control steps (the trace buffers
#: hold every step: 1e7 steps of a 15-joint spec are about 5 GB)
MAX_RATE_HZ = 1e6
MAX_STEPS = 1e7


def _check_timing(rate: float, duration: float | None) -> None:
    """Refuse a control rate or duration that no run can have (UsageError)."""
    import math

    if not (math.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
        raise UsageError(f"--rate must be a rate in (0, {MAX_RATE_HZ:g}] Hz, got {rate:g}")
    if duration is None:
        return
    if not (math.isfinite(duration) and duration >= 0):
        raise UsageError(f"--duration must be a time >= 0 s, got {duration:g}")
    if duration * rate > MAX_STEPS:
        raise UsageError(f"--duration {duration:g} s at {rate:g} Hz is {duration * rate:g} "
                         f"control steps; the limit is {MAX_STEPS:g}")


def _run(args: argparse.Namespace) -> int:
    from .sim.loop import run_spec

    _check_timing(args.rate, args.duration)
    _checked(args)  # report spec errors before anything is built
    result = run_spec(args.spec, Path(args.out), scene=args.scene, duration=args.duration,
                      rate_hz=args.rate, overrides=_overrides(args),
                      progress=not args.no_progress, view=args.view,
                      package_path=args.package_path)
    print(printable(f"itascc: wrote {result.trace_path}"), file=sys.stderr)
    return 0


def _sweep_parser(c: argparse.ArgumentParser, spec_arg) -> None:
    spec_arg(c)
    c.add_argument("-d", "--description", metavar="FILE",
                   help="the sweep description (YAML): what varies, metrics, success "
                        "conditions; the options below add to it and win over it")
    c.add_argument("--vary", metavar="NAME=RANGE", action="append", default=[],
                   help="an input and its values: LOW:HIGH:N (a grid), A,B,C (a list), "
                        "[C+]uniform(LOW,HIGH) or [C+]normal(MEAN,SD) (random draws); NAME is "
                        "pose.BODY.{x,y,z,roll,pitch,yaw}, param.NAME, set.NAME or "
                        "scene.ELEMENT.ATTRIBUTE; may be repeated")
    c.add_argument("--runs", metavar="N", type=int, help="number of random draws")
    c.add_argument("--seed", metavar="S", type=int, help="seed of the draws (default 0)")
    c.add_argument("--on", metavar="BODY=GEOM", action="append", default=[],
                   help="draw again a pose whose BODY would not stand wholly on box GEOM")
    c.add_argument("--simulation", choices=("physics", "kinematic"),
                   help="MuJoCo with physics (default) or the ideal kinematic loop")
    c.add_argument("--scene", metavar="MJCF", help="scene file (default: the spec's `scene`)")
    c.add_argument("--duration", metavar="S", type=float,
                   help="simulated seconds (default: until the last phase has run 6 s)")
    c.add_argument("--rate", metavar="HZ", type=float, help="control rate (default 1000 Hz)")
    c.add_argument("--metric", metavar="NAME=EXPRESSION", action="append", default=[],
                   help="a summary number of each run, e.g. `r_end=abs(last(grasp.r))`")
    c.add_argument("--success", metavar="CONDITION", action="append", default=[],
                   help="a condition every successful run meets, e.g. `r_end < 0.02`, "
                        "`no_limit_violation` (default: `reached_final_phase`)")
    c.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local process pool (default) or Ray (pip install "
                        "'itasc-dsl[cluster]')")
    c.add_argument("-j", "--jobs", metavar="N", type=int, default=os.cpu_count() or 1,
                   help="worker processes (local; a local Ray's CPUs); default: all cores")
    c.add_argument("--address", metavar="ADDR",
                   help="Ray cluster to connect to (`auto`, or HOST:PORT of its head)")
    c.add_argument("--retries", metavar="N", type=int, default=1,
                   help="Ray: times a run whose worker died is tried again (default 1)")
    c.add_argument("--timeout", metavar="S", type=float,
                   help="wall-time limit of one run (default 600 s)")
    c.add_argument("--out", metavar="DIR", default="out/sweep",
                   help="results folder (default out/sweep): results.csv, summary, figures")
    c.add_argument("--build-dir", metavar="DIR",
                   help="where controllers are built (default OUT/build); a build whose "
                        "generated code is unchanged is reused, so sweeps may share one")
    again = c.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true",
                       help="finish the sweep in --out (an error if there is none); "
                            "rerunning the same command resumes too")
    again.add_argument("--fresh", action="store_true",
                       help="discard the results in --out and start over")
    c.add_argument("--redo", metavar="OUTCOMES", default="",
                   help="do again the runs recorded with these outcomes (comma-separated: "
                        "failure, error, timeout, crash)")
    c.add_argument("--dry-run", action="store_true", help="print the runs and stop")
    c.add_argument("--no-progress", action="store_true", help="no progress line")
    c.add_argument("--no-figures", action="store_true", help="no figures")


def _sweep_description(args: argparse.Namespace):
    from .tools.sweep.description import (
        Description,
        Law,
        Variable,
        load_description,
        merge,
        parse_cli_law,
    )

    base = load_description(args.description) if args.description else Description()
    variables = [Variable(f"set.{k}", Law("fixed", (v,))) for k, v in _overrides(args).items()]
    variables += [Variable(n, law) for n, law in map(parse_cli_law, args.vary)]
    metrics = dict(base.metrics)
    for item in args.metric:
        name, eq, text = item.partition("=")
        if not eq or not name.strip() or not text.strip():
            raise UsageError(f"--metric expects NAME=EXPRESSION, got `{item}`")
        metrics[name.strip()] = text.strip()
    on = dict(base.on)
    for item in args.on:
        body, eq, geom = item.partition("=")
        if not eq or not body.strip() or not geom.strip():
            raise UsageError(f"--on expects BODY=GEOM, got `{item}`")
        on[body.strip()] = geom.strip()
    for name, value in (("--runs", args.runs), ("--jobs", args.jobs), ("--retries", args.retries)):
        if value is not None and value < (0 if name == "--retries" else 1):
            raise UsageError(f"{name} must be >= {0 if name == '--retries' else 1}, got {value}")
    for name, value in (("--duration", args.duration), ("--rate", args.rate),
                        ("--timeout", args.timeout)):
        if value is not None and not (value > 0 and value < float("inf")):
            raise UsageError(f"{name} must be > 0, got {value}")
    if args.seed is not None and args.seed < 0:
        raise UsageError(f"--seed must be >= 0, got {args.seed}")
    return merge(base, variables=variables, runs=args.runs, seed=args.seed,
                 simulation=args.simulation, duration=args.duration, rate_hz=args.rate,
                 timeout_s=args.timeout, metrics=tuple(metrics.items()),
                 success=tuple(base.success) + tuple(args.success), on=tuple(on.items()),
                 scene=Path(args.scene).resolve() if args.scene else None)


def _sweep(args: argparse.Namespace) -> int:
    from .tools.sweep.plan import plan_sweep
    from .tools.sweep.sweep import run_sweep

    desc = _sweep_description(args)
    if args.backend == "ray":
        from .tools.sweep.ray_backend import check_address, import_ray

        import_ray()  # before anything is built: a clear error if Ray is missing
        if args.address:
            check_address(args.address)
    _checked(args)  # the spec's errors with carets, before anything is built
    out = Path(args.out)
    plan = plan_sweep(args.spec, desc, Path(args.build_dir) if args.build_dir else out / "build")
    if args.dry_run:
        names = [v.name for v in desc.variables]
        print("\t".join(["run", "seed", *names]))
        for r in plan.runs:
            values = dict(r.values)
            print("\t".join([str(r.index), str(r.seed)]
                            + [repr(values[n]) if isinstance(values[n], float) else
                               str(values[n]) for n in names]))
        return 0
    redo = [o.strip() for o in args.redo.split(",") if o.strip()]
    try:
        report = run_sweep(plan, out, backend=args.backend, jobs=args.jobs,
                           address=args.address, fresh=args.fresh, resume=args.resume,
                           redo=redo, progress=not args.no_progress,
                           figures=not args.no_figures, retries=args.retries)
    except KeyboardInterrupt:
        print(f"itascc sweep: interrupted; the finished runs are in {out / 'results.csv'}: "
              "rerun the same command to do the others", file=sys.stderr)
        return 130
    s = report.summary
    rate = s["success_rate"]
    lo, hi = s["wilson95"]
    print(f"itascc sweep: {s['recorded']} of {s['runs']} runs recorded ({report.resumed} "
          f"resumed, {report.ran} run now"
          + (f", {report.runs_per_minute:.1f} runs/min" if report.ran else "") + "); success "
          + (f"{s['successes']}/{s['recorded']} ({100 * rate:.1f} %, Wilson 95 % "
             f"{100 * lo:.1f}-{100 * hi:.1f} %)" if rate is not None else "-")
          + f"; {report.results}, {out / 'summary.md'}", file=sys.stderr)
    return 0


def _lsp(args: argparse.Namespace) -> int:
    # nothing may be printed to stdout before the server starts: it is the protocol channel
    from .tools.lsp import main as serve

    if args.debounce is not None and not (args.debounce >= 0 and args.debounce < 60):
        raise UsageError(f"--debounce must be a time in [0, 60) s, got {args.debounce}")
    return int(serve([] if args.debounce is None else ["--debounce", str(args.debounce)]))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
