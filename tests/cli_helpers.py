"""Run ``itascc`` in-process and capture what it prints (no subprocess start-up cost)."""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import dataclass
from pathlib import Path

from itasc_dsl.cli import main

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class Run:
    code: int
    out: str
    err: str


def itascc(*args: str, cwd: Path = ROOT) -> Run:
    out, err = io.StringIO(), io.StringIO()
    old = Path.cwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(args))
            except SystemExit as e:  # argparse: --help, --version, usage errors
                code = int(e.code or 0)
    finally:
        os.chdir(old)
    return Run(code, out.getvalue(), err.getvalue())
