"""The C compiler and its flags: what a build runs, without CasADi (the build cache's key
is decided from these before CasADi is imported)."""

from __future__ import annotations

import os
import shutil

from ..errors import BuildError

__all__ = ["CFLAGS", "SINGLE_TU_OPT", "find_cc"]

#: flags of every controller build (the optimisation level is each part's, backend/emit.py);
#: the project's own code passes them with -Werror
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-fPIC")
#: the level of a single-translation-unit build of <name>.c (its pragmas set each part's)
SINGLE_TU_OPT = "-O2"


def find_cc() -> str:
    """The C compiler: ``$CC`` (a name on PATH or a path) or ``gcc``."""
    given = os.environ.get("CC")
    cc = given or "gcc"
    path = shutil.which(cc)
    if not path:
        where = "(from the CC environment variable) " if given else ""
        fix = "set CC to a C compiler" if given else "install gcc or set CC"
        raise BuildError(f"C compiler `{cc}` {where}not found; {fix}")
    return path
