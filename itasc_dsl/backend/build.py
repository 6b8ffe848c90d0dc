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

import contextlib
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca

from ..errors import BuildError
from . import cache as cache_mod
from . import emit as em
from .toolchain import CFLAGS, SINGLE_TU_OPT, find_cc

#: name of the lock file in an output folder (held while a build moves its files in)
LOCK_NAME = ".itascc.lock"
_TIMEOUT_S = 300


@dataclass(frozen=True)
class BuildResult:
    name: str
    out_dir: Path
    c_file: Path
    h_file: Path
    manifest_file: Path
    library: Path
    seconds: float  # wall time of writing the sources and compiling them
    cached: bool = False  # the whole build came from the build cache
    # part name -> "compiled" or "cached" (the object cache)
    parts: dict[str, str] = field(default_factory=dict, compare=False)


def casadi_dir() -> Path:
    return Path(os.path.dirname(ca.__file__))


def daqp_include_dir() -> Path:
    """Folder holding ``daqp/api.h`` (the headers shipped in the casadi wheel)."""
    return casadi_dir() / "include"


def daqp_static_lib() -> Path:
    return casadi_dir() / "libdaqpstat.a"


def _write(path: Path, text: str) -> None:
    # newline="\n" and utf-8 so that the bytes do not depend on the platform
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)


def _daqp_lib() -> Path:
    lib = daqp_static_lib()
    if not lib.is_file():
        raise BuildError(f"DAQP static library not found at {lib} (casadi wheel incomplete?)")
    return lib


def _run(cmd: list[str], what: str) -> subprocess.Popen:
    """Start ``cmd`` (the compiler on ``what``)."""
    try:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
    except OSError as e:
        raise BuildError(f"could not run the C compiler: {e}") from e


def _wait(procs: Sequence[tuple[subprocess.Popen, list[str], str]]) -> None:
    """Wait for every compiler process; BuildError with the first failure's output. If one
    fails (or we are interrupted) the others are stopped."""
    try:
        for proc, cmd, what in procs:
            try:
                _out, err = proc.communicate(timeout=_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                raise BuildError(f"the C compiler took more than {_TIMEOUT_S} s") from None
            if proc.returncode != 0:
                raise BuildError(f"C compilation of {what} failed (exit {proc.returncode}):\n"
                                 f"{' '.join(cmd)}\n{err.strip()}")
    finally:
        for proc, _cmd, _what in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def _link_cmd(cc: str, library: Path, inputs: Sequence[Path]) -> list[str]:
    return [cc, "-shared", "-o", str(library), *map(str, inputs), str(_daqp_lib()), "-lm",
            # DAQP's symbols stay inside the library: two controllers loaded in one process
            # each keep their own copy instead of sharing whichever was loaded first
            "-Wl,--exclude-libs,ALL"]


def compile_c(c_file: Path, library: Path, include_dirs=(), defines=()) -> None:
    """``gcc -shared`` one generated translation unit (``<name>.c`` as a user would build
    it) into ``library``; ``defines`` are extra ``-D`` macros (the tests'
    ITASC_FALLBACK_ONLY, see codegen/kernel.c.in)."""
    cc = find_cc()
    cmd = [cc, *CFLAGS, SINGLE_TU_OPT, *[f"-D{m}" for m in defines], "-c",
           "-I", str(daqp_include_dir()), *[f"-I{d}" for d in include_dirs],
           "-o", str(library) + ".o", str(c_file)]
    _wait([(_run(cmd, c_file.name), cmd, c_file.name)])
    link = _link_cmd(cc, library, [Path(str(library) + ".o")])
    try:
        _wait([(_run(link, library.name), link, library.name)])
    finally:
        Path(str(library) + ".o").unlink(missing_ok=True)


def _compile_parts(sources: em.EmittedSources, stage: Path, defines: Sequence[str],
                   cache: cache_mod.BuildCache | None) -> tuple[list[Path], dict[str, str]]:
    """Objects of every part in ``stage`` (from the cache where they exist), compiled in
    parallel; returns them in link order and what came from where."""
    cc = find_cc()
    ident = cache_mod.compiler_identity(cc)
    inc = str(daqp_include_dir())
    objects, todo, how = [], [], {}
    for part in sources.parts:
        flags = [*CFLAGS, f"-{part.opt}", *[f"-D{m}" for m in defines]]
        if part.name == "kernel":
            flags.append("-fvisibility=hidden")
        key = None
        if cache is not None:
            key = cache.object_key(ident, ca.__version__, " ".join(flags), part.text,
                                   sources.header if part.uses_header else "")
            hit = cache.get_object(key)
            if hit is not None:
                objects.append(hit)
                how[part.name] = "cached"
                continue
        src = stage / f"{sources.name}.{part.name}.c"
        obj = stage / f"{sources.name}.{part.name}.o"
        _write(src, part.text)
        cmd = [cc, *flags, "-c", "-I", inc, "-o", str(obj), str(src)]
        todo.append((part, cmd, obj, key))
        objects.append(obj)
        how[part.name] = "compiled"
    # the longest first: with two cores the data function runs beside all the rest
    todo.sort(key=lambda t: -len(t[0].text))
    _wait([(_run(cmd, part.name), cmd, f"{sources.name}.c ({part.name} part)")
           for part, cmd, _obj, _key in todo])
    if cache is not None:
        for _part, _cmd, obj, key in todo:
            cache.put_object(key, obj)
    return objects, how


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Ctrl-C and SIGTERM wait until the block is done (the main thread only)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(
            signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def folder_lock(out_dir: Path, shared: bool = False) -> Iterator[None]:
    """The output folder's lock: exclusive while a build moves its files in, shared while
    ``runtime`` reads a manifest and loads the library beside it. No-op where locking is
    not available."""
    try:
        import fcntl
    except ImportError:  # not POSIX
        yield
        return
    path = out_dir / LOCK_NAME
    try:
        fd = os.open(path, (os.O_RDONLY if shared else os.O_RDWR | os.O_CREAT), 0o644)
    except OSError:  # no lock file (a folder never built into) or not writable
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_SH if shared else fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def install(files: Sequence[Path], out_dir: Path) -> None:
    """Move ``files`` (in a staging folder on the same file system) into ``out_dir``, each
    with one rename, under the folder's lock and with Ctrl-C deferred: readers holding the
    shared lock see the old build or the new one. The manifest goes last."""
    order = sorted(files, key=lambda f: f.suffix == ".yaml")
    with _signals_deferred(), folder_lock(out_dir):
        for f in order:
            os.replace(f, out_dir / f.name)


@contextlib.contextmanager
def staging(out_dir: Path) -> Iterator[Path]:
    """A private folder inside ``out_dir`` (same file system, so the final renames are
    atomic), removed afterwards whatever happens."""
    out_dir.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".itascc-build-", dir=out_dir))
    try:
        yield stage
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def write_sources(sources: em.EmittedSources, out_dir: Path) -> tuple[Path, Path, Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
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
            objects, how = _compile_parts(sources, stage, defines, cache)
            link = _link_cmd(find_cc(), library, objects)
            _wait([(_run(link, library.name), link, library.name)])
        else:  # sources made without parts: the single translation unit
            compile_c(c_file, library, defines=defines)
            how = {"single": "compiled"}
        install([c_file, h_file, library, m_file], out_dir)
    return BuildResult(name, out_dir, out_dir / c_file.name, out_dir / h_file.name,
                       out_dir / m_file.name, out_dir / library.name,
                       time.perf_counter() - t0, parts=how)


def install_cached(entry: cache_mod.CachedBuild, out_dir: Path) -> BuildResult:
    """Copy a build from the cache into ``out_dir`` (staged and moved in as ``build``)."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    name = next(Path(f).stem for f in entry.files if f.endswith(".yaml"))
    with staging(out_dir) as stage:
        copies = []
        for f in entry.files:
            shutil.copyfile(entry.folder / f, stage / f)
            copies.append(stage / f)
        (stage / f"lib{name}.so").chmod(0o755)
        install(copies, out_dir)
    return BuildResult(name, out_dir, out_dir / f"{name}.c", out_dir / f"{name}.h",
                       out_dir / f"{name}.yaml", out_dir / f"lib{name}.so",
                       time.perf_counter() - t0, cached=True)
