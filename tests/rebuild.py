"""Rebuild a compiled controller's C source into another folder, changed for a test."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from itasc_dsl import runtime
from itasc_dsl.backend import build


def rebuilt(ctl: runtime.Controller, out: Path, defines=(),
            edit: Callable[[str], str] | None = None) -> runtime.Controller:
    """``ctl``'s header, manifest and C source copied into ``out`` (created), the source
    passed through ``edit``, built with the extra ``-D`` macros ``defines``, and loaded."""
    out.mkdir(parents=True)
    for f in ctl.directory.iterdir():
        if f.suffix in (".h", ".yaml"):
            (out / f.name).write_bytes(f.read_bytes())
    src = (ctl.directory / f"{ctl.name}.c").read_text(encoding="utf-8")
    (out / f"{ctl.name}.c").write_text(edit(src) if edit else src, encoding="utf-8")
    build.compile_c(out / f"{ctl.name}.c", out / f"lib{ctl.name}.so", defines=defines)
    return runtime.load_controller(out)
