"""Moving a finished build into its output folder: staged, locked, one rename per file.

Standard library only: a build taken from the cache is installed without importing
CasADi, and ``runtime`` takes the folder's lock from here.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the runtime imports this module: nothing but the standard library
    from .cache import CachedBuild

__all__ = ["BuildResult", "LOCK_NAME", "folder_lock", "install", "install_cached", "staging"]

#: name of the lock file in an output folder (held while a build moves its files in)
LOCK_NAME = ".itascc.lock"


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
    # part name -> its object's key in the object cache (backend/retune.py)
    objects: dict[str, str] = field(default_factory=dict, compare=False)
    # rebuilt from a build of the same structure: only the values part compiled
    retuned: bool = False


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


def install_cached(entry: CachedBuild, out_dir: Path) -> BuildResult:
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
