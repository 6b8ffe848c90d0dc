"""The C compiler and its flags: what a build runs, without CasADi (the build cache's key
is decided from these before CasADi is imported)."""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
from collections.abc import Sequence

from ..errors import BuildError

__all__ = ["CFLAGS", "SINGLE_TU_OPT", "cc_command", "find_cc", "link_command", "run_compiler"]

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


def run_compiler(cmd: Sequence[str], what: str, timeout_s: float = 120) -> None:
    """Run one compiler command to its end; BuildError naming ``what`` (the source being
    compiled) with the command and the compiler's messages if it cannot start, times out
    or fails. For the one-process compiles (the values part of a retune, the Python
    extension); a controller's parts run in parallel through backend/build.py."""
    try:
        run = subprocess.run(list(cmd), capture_output=True, text=True, timeout=timeout_s)
    except (OSError, subprocess.SubprocessError) as e:
        raise BuildError(f"could not run the C compiler on {what}: {e}") from None
    if run.returncode != 0:
        raise BuildError(f"C compilation of {what} failed (exit {run.returncode}):\n"
                         f"{' '.join(cmd)}\n{run.stderr.strip()}")
