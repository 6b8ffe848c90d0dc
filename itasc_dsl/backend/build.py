"""Write a controller's sources and build ``lib<name>.so`` with the C compiler.

The library links DAQP statically (``libdaqpstat.a`` shipped in the casadi wheel), so
it needs nothing but libc and libm at run time.

A build compiles the parts of ``EmittedSources`` (backend/emit.py) as separate objects, in
parallel, each taken from the object cache when it was compiled before (the QP kernel is
the same object for every controller), and links them. Everything is made in a staging
folder inside the output folder and then moved into place, under a lock, with one
``rename`` per file: an interrupted or failed compile leaves the previous build as it was,
and two compiles into one folder leave one of them, not a mix (docs/robustness.md).

The output folder is never on the include path: ``<name>.h`` is found beside the file
that includes it, so a ``string.h`` left in the output folder cannot stand in for the
system's.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from ..errors import BuildError
from . import cache as cache_mod
from . import emit as em
from . import retune
from .install import BuildResult, install, staging
from .toolchain import (  # noqa: F401 - find_cc re-exported
    CFLAGS,
    SINGLE_TU_OPT,
    cc_command,
    find_cc,
    link_command,
)
from .values import BUILD_ID_PENDING

_TIMEOUT_S = 300


def casadi_dir() -> Path:
    return Path(os.path.dirname(ca.__file__))


def daqp_include_dir() -> Path:
    """Folder holding ``daqp/api.h`` (the headers shipped in the casadi wheel)."""
    return casadi_dir() / "include"


def daqp_static_lib() -> Path:
    return casadi_dir() / "libdaqpstat.a"


def _write(path: Path, text: str) -> None:
    # newline="\n" and utf-8 so that the bytes do not depend on the platform
    try:
        with open(path, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
    except OSError as e:  # a read-only folder, a full disk: the user's to fix, not a bug
        raise BuildError(f"cannot write `{path}`: {e.strerror or e}") from None


def _daqp_lib() -> Path:
    lib = daqp_static_lib()
    if not lib.is_file():
        raise BuildError(f"DAQP static library not found at {lib} (casadi wheel incomplete?)")
    return lib


@dataclass
class _Job:
    """One compiler process; its messages go to a temporary file (a pipe that nobody reads
    while the others run could fill up and stall it)."""

    cmd: list[str]
    what: str
    proc: subprocess.Popen | None = None
    err: object = None


def _start(cmd: list[str], what: str) -> _Job:
    """Start ``cmd`` (the compiler on ``what``)."""
    job = _Job(cmd, what, err=tempfile.TemporaryFile("w+", encoding="utf-8",
                                                     errors="replace"))
    try:
        job.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=job.err, text=True)
    except OSError as e:
        job.err.close()
        raise BuildError(f"could not run the C compiler: {e}") from e
    return job


def _wait(jobs: Sequence[_Job]) -> None:
    """Wait for every compiler process, in whatever order they end; BuildError with the
    first failure's messages, and then (or if we are interrupted) the others are stopped."""
    deadline = time.monotonic() + _TIMEOUT_S
    try:
        running = list(jobs)
        while running:
            for job in list(running):
                code = job.proc.poll()
                if code is None:
                    continue
                running.remove(job)
                if code != 0:
                    job.err.seek(0)
                    raise BuildError(f"C compilation of {job.what} failed (exit {code}):\n"
                                     f"{' '.join(job.cmd)}\n{job.err.read().strip()}")
            if running:
                if time.monotonic() > deadline:
                    raise BuildError(f"the C compiler took more than {_TIMEOUT_S} s")
                time.sleep(0.005)
    finally:
        for job in jobs:
            if job.proc.poll() is None:
                job.proc.kill()
                job.proc.wait()
            job.err.close()


def _link_cmd(cc: Sequence[str], library: Path, inputs: Sequence[Path]) -> list[str]:
    return link_command(list(cc), str(library), [str(i) for i in inputs], str(_daqp_lib()))


def compile_c(c_file: Path, library: Path, include_dirs=(), defines=()) -> None:
    """``gcc -shared`` one generated translation unit (``<name>.c`` as a user would build
    it) into ``library``; ``defines`` are extra ``-D`` macros (the tests'
    ITASC_FALLBACK_ONLY, see codegen/kernel.c.in)."""
    cc = cc_command()
    cmd = [*cc, *CFLAGS, SINGLE_TU_OPT, *[f"-D{m}" for m in defines], "-c",
           "-I", str(daqp_include_dir()), *[f"-I{d}" for d in include_dirs],
           "-o", str(library) + ".o", str(c_file)]
    _wait([_start(cmd, c_file.name)])
    link = _link_cmd(cc, library, [Path(str(library) + ".o")])
    try:
        _wait([_start(link, library.name)])
    finally:
        Path(str(library) + ".o").unlink(missing_ok=True)


def _part_flags(part: em.Part, defines: Sequence[str]) -> list[str]:
    flags = [*CFLAGS, f"-{part.opt}", *[f"-D{m}" for m in defines]]
    if part.name == "kernel":
        flags.append("-fvisibility=hidden")
    return flags


def _part_key(cache: cache_mod.BuildCache, ident: str, part: em.Part, flags: Sequence[str],
              header: str) -> str:
    return cache.object_key(ident, ca.__version__, " ".join(flags), part.text,
                            header if part.uses_header else "")


def kernel_object(cache: cache_mod.BuildCache, defines: Sequence[str] = ()) -> Path:
    """Where the QP kernel's object is (or would be) in ``cache`` (benchmarks)."""
    part = em.kernel_part()
    flags = _part_flags(part, defines)
    key = _part_key(cache, cache_mod.compiler_identity(cc_command()), part, flags, "")
    return cache.root / "objects" / f"{key}.o"


def _key_header(sources: em.EmittedSources, part: em.Part) -> str:
    """The header as a part's object key sees it: only the values part reads the build id
    (emit.py checks it), so the others' objects do not change with it."""
    if part.name == "values" or not sources.build_id:
        return sources.header
    return sources.header.replace(sources.build_id, BUILD_ID_PENDING)


def _compile_parts(sources: em.EmittedSources, stage: Path, defines: Sequence[str],
                   cache: cache_mod.BuildCache | None,
                   ) -> tuple[list[Path], dict[str, str], dict[str, str]]:
    """Objects of every part in ``stage`` (from the cache where they exist), compiled in
    parallel; returns them in link order, what came from where, and each part's object
    key (none without a cache)."""
    cc = cc_command()
    ident = cache_mod.compiler_identity(cc) if cache is not None else ""
    inc = str(daqp_include_dir())
    objects, todo, how, keys = [], [], {}, {}
    for part in sources.parts:
        flags = _part_flags(part, defines)
        key = None
        if cache is not None:
            key = _part_key(cache, ident, part, flags, _key_header(sources, part))
            keys[part.name] = key
            hit = cache.get_object(key)
            if hit is not None:
                objects.append(hit)
                how[part.name] = "cached"
                continue
        # short names: the staging folder is private, and a long task name would make
        # `<name>.<part>.c` longer than a file name may be
        src = stage / f"part-{part.name}.c"
        obj = stage / f"part-{part.name}.o"
        _write(src, part.text)
        cmd = [*cc, *flags, "-c", "-I", inc, "-o", str(obj), str(src)]
        todo.append((part, cmd, obj, key))
        objects.append(obj)
        how[part.name] = "compiled"
    # the longest first: with two cores the data function runs beside all the rest
    todo.sort(key=lambda t: -len(t[0].text))
    jobs: list[_Job] = []
    try:
        for part, cmd, _obj, _key in todo:
            jobs.append(_start(cmd, f"{sources.name}.c ({part.name} part)"))
    except BaseException:
        for job in jobs:
            job.proc.kill()
            job.proc.wait()
            job.err.close()
        raise
    _wait(jobs)
    if cache is not None:
        for _part, _cmd, obj, key in todo:
            cache.put_object(key, obj)
    return objects, how, keys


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


def build(sources: em.EmittedSources, out_dir: Path, defines=(),
          cache: cache_mod.BuildCache | None = None) -> BuildResult:
    """Write ``<name>.{c,h,yaml}`` into ``out_dir`` and build ``lib<name>.so`` (the build
    stage of the pipeline); ``defines`` are extra ``-D`` macros; ``cache`` the object
    cache (None: compile every part)."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    name = sources.name
    with staging(out_dir) as stage:
        c_file, h_file, m_file = write_sources(sources, stage)
        library = stage / f"lib{name}.so"
        if sources.parts:
            objects, how, keys = _compile_parts(sources, stage, defines, cache)
            link = _link_cmd(cc_command(), library, objects)
            _wait([_start(link, library.name)])
        else:  # sources made without parts: the single translation unit
            compile_c(c_file, library, defines=defines)
            how, keys = {"single": "compiled"}, {}
        install([c_file, h_file, library, m_file], out_dir)
    return BuildResult(name, out_dir, out_dir / c_file.name, out_dir / h_file.name,
                       out_dir / m_file.name, out_dir / library.name,
                       time.perf_counter() - t0, parts=how, objects=keys)


def retune_entry(sources: em.EmittedSources, built: BuildResult, defines: Sequence[str] = (),
                 ) -> retune.RetuneEntry | None:
    """What a build leaves for a recompile of the same structure with other tunable values
    (backend/retune.py), or None (a build without parts, or without the object cache)."""
    if sources.templates is None or not sources.parts:
        return None
    others = {p.name: built.objects.get(p.name) for p in sources.parts if p.name != "values"}
    if any(k is None for k in others.values()):
        return None
    values = next(p for p in sources.parts if p.name == "values")
    cc = cc_command()
    return retune.RetuneEntry(
        sources.templates, tuple(p.name for p in sources.parts), others,
        (*cc, *_part_flags(values, defines), "-I", str(daqp_include_dir())), str(_daqp_lib()))
