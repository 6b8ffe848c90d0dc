"""Write a controller's sources and build ``lib<name>.so`` with the C compiler.

The library links DAQP statically (``libdaqpstat.a`` shipped in the casadi wheel), so
it needs nothing but libc and libm at run time.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from ..errors import BuildError
from . import emit as em

#: flags of every controller build; the project's own code passes them with -Werror
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-fPIC")


@dataclass(frozen=True)
class BuildResult:
    name: str
    out_dir: Path
    c_file: Path
    h_file: Path
    manifest_file: Path
    library: Path
    seconds: float  # wall time of writing the sources and compiling them


def casadi_dir() -> Path:
    return Path(os.path.dirname(ca.__file__))


def daqp_include_dir() -> Path:
    """Folder holding ``daqp/api.h`` (the headers shipped in the casadi wheel)."""
    return casadi_dir() / "include"


def daqp_static_lib() -> Path:
    return casadi_dir() / "libdaqpstat.a"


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


def _write(path: Path, text: str) -> None:
    # newline="\n" and utf-8 so that the bytes do not depend on the platform
    try:
        with open(path, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
    except OSError as e:  # a read-only folder, a full disk: the user's to fix, not a bug
        raise BuildError(f"cannot write `{path}`: {e.strerror or e}") from None


def compile_c(c_file: Path, library: Path, include_dirs=(), defines=()) -> None:
    """``gcc -shared`` one generated translation unit into ``library``; ``defines`` are
    extra ``-D`` macros (the tests' ITASC_FALLBACK_ONLY, see codegen/cascade.c.in)."""
    lib = daqp_static_lib()
    if not lib.is_file():
        raise BuildError(f"DAQP static library not found at {lib} (casadi wheel incomplete?)")
    cmd = [*cc_command(), *CFLAGS, *[f"-D{m}" for m in defines], "-shared",
           "-I", str(c_file.parent), "-I", str(daqp_include_dir()),
           *[f"-I{d}" for d in include_dirs],
           "-o", str(library), str(c_file), str(lib), "-lm",
           # DAQP's symbols stay inside the library: two controllers loaded in one process
           # each keep their own copy instead of sharing whichever was loaded first
           "-Wl,--exclude-libs,ALL"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except OSError as e:
        raise BuildError(f"could not run the C compiler: {e}") from e
    except subprocess.TimeoutExpired as e:
        raise BuildError("the C compiler took more than 300 s") from e
    if proc.returncode != 0:
        raise BuildError(f"C compilation of {c_file.name} failed (exit {proc.returncode}):\n"
                         f"{' '.join(cmd)}\n{proc.stderr.strip()}")


def write_sources(sources: em.EmittedSources, out_dir: Path) -> tuple[Path, Path, Path]:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BuildError(f"cannot create `{out_dir}`: {e.strerror or e}") from None
    c_file = out_dir / f"{sources.name}.c"
    h_file = out_dir / f"{sources.name}.h"
    m_file = out_dir / f"{sources.name}.yaml"
    _write(c_file, sources.c_source)
    _write(h_file, sources.header)
    _write(m_file, sources.manifest)
    return c_file, h_file, m_file


def build(sources: em.EmittedSources, out_dir: Path, defines=()) -> BuildResult:
    """Write ``<name>.{c,h,yaml}`` into ``out_dir`` and build ``lib<name>.so`` (the build
    stage of the pipeline); ``defines`` are extra ``-D`` macros."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    c_file, h_file, m_file = write_sources(sources, out_dir)
    library = out_dir / f"lib{sources.name}.so"
    compile_c(c_file, library, defines=defines)
    return BuildResult(sources.name, out_dir, c_file, h_file, m_file, library,
                       time.perf_counter() - t0)
