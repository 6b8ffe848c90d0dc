"""The C compiler and its flags: what a build runs, without CasADi (the build cache's key
is decided from these before CasADi is imported)."""

from __future__ import annotations

import os
import shlex
import shutil

from ..errors import BuildError

__all__ = ["CFLAGS", "SINGLE_TU_OPT", "cc_command", "find_cc", "link_command"]

#: flags of every controller build (the optimisation level is each part's, backend/emit.py);
#: the project's own code passes them with -Werror
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-fPIC")
#: the level of a single-translation-unit build of <name>.c (its pragmas set each part's)
SINGLE_TU_OPT = "-O2"


def cc_command() -> list[str]:
    """The C compiler as a command: ``$CC`` split like a shell would (``CC="ccache gcc"``,
    ``CC="gcc -m64"``), its program found on PATH or given as a path; ``gcc`` without CC."""
    given = os.environ.get("CC")
    try:
        words = shlex.split(given) if given else ["gcc"]
    except ValueError as e:  # an unbalanced quote
        raise BuildError(f"CC=`{given}` cannot be split into a command: {e}") from None
    if not words:
        raise BuildError("CC is set but empty; set CC to a C compiler or unset it")
    path = shutil.which(words[0])
    if not path:
        where = "(from the CC environment variable) " if given else ""
        fix = "set CC to a C compiler" if given else "install gcc or set CC"
        raise BuildError(f"C compiler `{words[0]}` {where}not found; {fix}")
    return [path, *words[1:]]


def find_cc() -> str:
    """The program of the C compiler command (``cc_command()[0]``)."""
    return cc_command()[0]


def link_command(cc: list[str], library: str, inputs: list[str], daqp_lib: str) -> list[str]:
    """``cc -shared`` of ``inputs`` (objects) and DAQP's static library into ``library``."""
    return [*cc, "-shared", "-o", library, *inputs, daqp_lib, "-lm",
            # DAQP's symbols stay inside the library: two controllers loaded in one process
            # each keep their own copy instead of sharing whichever was loaded first
            "-Wl,--exclude-libs,ALL"]
