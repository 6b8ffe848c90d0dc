"""``itascc``: the command line. The only place that prints diagnostics (with carets).

Exit codes: 0 success; 1 a mistake of the user's or the environment's (every error that
derives from ``itasc_dsl.errors.ItascError``: the spec or a file it names, a bad option
value, a missing compiler or scene); 2 bad command line syntax; 3 an internal error (a
bug: the message asks for a report, no traceback unless ``ITASC_DEBUG=1``).
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path

from .errors import ItascError, SpecErrors, UsageError
from .front.diagnostics import Diagnostic, render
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
        print(f"itascc: {where}error: {e.message}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("itascc: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - last line of defence: no traceback for users
        if os.environ.get("ITASC_DEBUG"):
            traceback.print_exc()
        print(f"itascc: internal error: {type(e).__name__}: {e}\n"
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
                       help="override a flag (on/off) or a constant (a number in SI units); "
                            "may be repeated")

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
    c.add_argument("--scene", metavar="MJCF", help="scene file (default: the spec's `scene`)")
    c.add_argument("--duration", metavar="S", type=float, help="simulated seconds")
    c.add_argument("--rate", metavar="HZ", type=float, default=1000.0,
                   help="control rate (default 1000 Hz)")
    c.add_argument("--out", metavar="DIR", default="out/run", help="output folder")
    c.add_argument("--view", action="store_true", help="open the MuJoCo viewer if possible")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")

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


def _print_diagnostics(diags: Sequence[Diagnostic], source: Source | None) -> None:
    for d in diags:
        print(render(d, source), file=sys.stderr)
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
            path = Path(args.spec)
            tmp = path.with_name(path.name + ".itascc-tmp")
            try:
                tmp.write_text(text, encoding="utf-8")
                os.replace(tmp, path)
            except OSError as e:
                tmp.unlink(missing_ok=True)
                raise UsageError(f"cannot rewrite `{path}`: {e.strerror or e}") from None
        return 0
    sys.stdout.write(text)
    return 0


def _dump(args: argparse.Namespace) -> int:
    if args.ast:
        from .front.astdump import dump_ast

        _source, spec = _load(args)
        sys.stdout.write(dump_ast(spec))  # type: ignore[arg-type]
        return 0
    from .front.ir import dump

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
    if args.no_cache:  # nothing read from or written to the cache folder, the parser's too
        pipe.cache = False
        os.environ["ITASC_NO_CACHE"] = "1"
    source, spec = _load(args)
    built = pipe.compile_parsed(source, spec, out)  # type: ignore[arg-type]
    if pipe.warnings:
        _print_diagnostics(pipe.warnings, source)
    dt = time.perf_counter() - t0
    name = built.name
    how = " (from the build cache)" if built.cached else ""
    print(f"itascc: wrote {out}/{name}.c, .h, .yaml and lib{name}.so in {dt:.2f} s{how}",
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
    print(report(sol))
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


def _run(args: argparse.Namespace) -> int:
    from .sim.loop import run_spec

    _checked(args)  # report spec errors before anything is built
    result = run_spec(args.spec, Path(args.out), scene=args.scene, duration=args.duration,
                      rate_hz=args.rate, overrides=_overrides(args),
                      progress=not args.no_progress, view=args.view)
    print(f"itascc: wrote {result.trace_path}", file=sys.stderr)
    return 0


def _lsp(args: argparse.Namespace) -> int:
    # nothing may be printed to stdout before the server starts: it is the protocol channel
    from .tools.lsp import main as serve

    if args.debounce is not None and not (args.debounce >= 0 and args.debounce < 60):
        raise UsageError(f"--debounce must be a time in [0, 60) s, got {args.debounce}")
    return int(serve([] if args.debounce is None else ["--debounce", str(args.debounce)]))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
