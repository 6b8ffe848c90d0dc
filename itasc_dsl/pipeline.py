"""The stages chained: file -> source -> AST -> IR (-> symbolic -> C)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .front import ir, syntax
from .front.check import check
from .front.diagnostics import Diagnostic
from .front.parser import parse, read_source
from .front.source import Source


def load(path: str | Path) -> tuple[Source, syntax.Spec]:
    source = read_source(path)
    return source, parse(source)


def check_file(path: str | Path, overrides: dict[str, str] | None = None,
               ) -> tuple[ir.TaskProgram, list[Diagnostic]]:
    source, spec = load(path)
    return check(spec, source, overrides)


def compile_spec(path: str | Path, out_dir: str | Path,
                 overrides: dict[str, str] | None = None) -> Any:
    from .backend.build import compile_problem
    from .symbolic.lower import lower

    program, _warnings = check_file(path, overrides)
    problem = lower(program)
    return compile_problem(problem, Path(out_dir))
