"""The build cache: compiled objects and whole builds, addressed by what they were made of.

    cache = BuildCache.default()       # None when disabled (ITASC_NO_CACHE=1)
    cache.root                         # $ITASC_CACHE_DIR, else $XDG_CACHE_HOME/itasc-dsl,
                                       # else ~/.cache/itasc-dsl

Three stores under ``root``:

* ``objects/``: one object file per compiled part of a controller (backend/build.py), named
  by a hash of its source text, the compiler's identity and the flags. The QP kernel is
  the same text in every controller, so its object is compiled once per compiler and
  reused by every build after that.
* ``builds/``: complete builds (``NAME.c``, ``NAME.h``, ``NAME.yaml``, ``libNAME.so`` and
  the checker's warnings), named by :func:`build_key`: the spec's text, the files it
  reads, the ``--set`` overrides, the compiler, the flags, and the compiler's own code.
  ``Pipeline.compile_file`` looks here after parsing and before the checker, so a
  recompile of an unchanged spec imports neither Pinocchio nor CasADi.
* ``retune/``: builds by structure (backend/retune.py), for a recompile after an edit of
  only tunable values (gains, targets, band bounds, limits), tried after the checker.

Safe against concurrent use: every entry is written under ``tmp/`` and moved into place
with one ``rename`` (a reader sees a whole entry or none); an entry that disappears while
it is read (pruned by another process) is a miss. Any failure of the cache itself (a
read-only or full disk) turns it off for that build; it never fails a build.

Plain Python: no CasADi, no Pinocchio (the key is decided before they are imported).
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..front import syntax
from ..front.source import Source
from ..resources import cache_dir, cache_disabled

__all__ = ["BuildCache", "build_key", "inputs_key", "compiler_identity", "code_fingerprint",
           "cache_dir", "disabled_by_environment"]

#: entries kept in each store; the least recently used go first
MAX_BUILDS = 200
MAX_OBJECTS = 800
#: bumped when the layout of an entry changes
_LAYOUT = "itasc-build-cache-1"


def disabled_by_environment() -> bool:
    """``ITASC_NO_CACHE`` set to anything but ``""``/``0``."""
    return cache_disabled()


def _sha(*chunks: bytes | str) -> str:
    h = hashlib.sha256()
    for c in chunks:
        b = c.encode("utf-8", "surrogateescape") if isinstance(c, str) else c
        h.update(len(b).to_bytes(8, "little"))
        h.update(b)
    return h.hexdigest()


@functools.lru_cache(maxsize=8)
def _compiler_identity(cmd: tuple[str, ...], mtime: int, size: int) -> str:
    # through the whole command: `ccache gcc --version` is gcc's version
    try:
        out = subprocess.run([*cmd, "--version"], capture_output=True, text=True, timeout=30)
        machine = subprocess.run([*cmd, "-dumpmachine"], capture_output=True, text=True,
                                 timeout=30)
    except (OSError, subprocess.SubprocessError):
        return f"{' '.join(cmd)} (unknown)"
    first = (out.stdout.splitlines() or ["?"])[0]
    return f"{' '.join(cmd)} {size} {mtime} {first} {machine.stdout.strip()}"


def compiler_identity(cc: Sequence[str]) -> str:
    """The compiler command ``cc`` (its program's path first, toolchain.cc_command): its
    version line, target and the program's file identity."""
    try:
        st = os.stat(cc[0])
    except OSError:
        return f"{' '.join(cc)} (missing)"
    return _compiler_identity(tuple(cc), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """A hash of the compiler's own code: every module of itasc_dsl, the grammar and the C
    templates, and the versions of the libraries whose output ends up in a build. A
    change to any of them (a new release, or an edit in a checkout) changes every key."""
    from ..resources import codegen_dir, grammar_dir  # noqa: I001 - beside its use

    package = Path(__file__).resolve().parent.parent
    files = sorted(package.rglob("*.py")) + sorted(grammar_dir().glob("*")) + sorted(
        codegen_dir().glob("*"))
    chunks: list[bytes | str] = [_LAYOUT]
    for f in files:
        if f.is_file():
            chunks += [str(f.relative_to(f.parents[1])), f.read_bytes()]
    for dist in ("casadi", "pin", "numpy", "pyyaml"):
        chunks.append(f"{dist} {_dist_version(dist)}")
    return _sha(*chunks)


def _normal(name: str) -> str:
    return re.sub(r"[-_.]+", "_", name).lower()


@functools.lru_cache(maxsize=1)
def _installed() -> dict[str, str]:
    """Normalised distribution name -> version, from the ``NAME-VERSION.dist-info`` (or
    ``.egg-info``) folders on sys.path, first found first: what importlib.metadata reads,
    without importing it (about 30 ms of every recompile from the cache)."""
    found: dict[str, str] = {}
    for entry in sys.path:
        try:
            names = os.listdir(entry or ".")
        except OSError:
            continue
        for n in names:
            if n.endswith((".dist-info", ".egg-info")):
                name, _, version = n.rsplit(".", 1)[0].partition("-")
                found.setdefault(_normal(name), version.split("-")[0] or "?")
    return found


def _dist_version(dist: str) -> str:
    """The installed version of the distribution ``dist``, "-" if none is."""
    return _installed().get(_normal(dist), "-")


def _xml_includes(path: Path, seen: set[Path]) -> None:
    """``path`` and the files its MJCF ``<include file=...>`` pull in, recursively (paths
    relative to the first file's folder, as MuJoCo and model/robot.py resolve them)."""
    base = path.parent
    todo = [path]
    while todo:
        p = todo.pop()
        if p in seen or len(seen) > 200:
            continue
        seen.add(p)
        try:
            root = ET.parse(p).getroot()
        except (OSError, ET.ParseError):
            continue
        for inc in root.iter("include"):
            name = inc.get("file")
            if name:
                todo.append((base / name).resolve())


def files_read(source: Source, spec: syntax.Spec) -> list[Path]:
    """Every file compiling ``spec`` reads besides the spec itself: its robot models (with
    their MJCF includes), its scene, and the specs it imports with the files they read
    (front/imports.py: paths relative to each importing file's folder)."""
    seen: set[Path] = set()
    _spec_files(source, spec, seen, 0)
    return sorted(seen)


def _spec_files(source: Source, spec: syntax.Spec, seen: set[Path], depth: int) -> None:
    from ..errors import SpecErrors
    from ..front.imports import MAX_DEPTH
    from ..front.parser import parse, read_source

    for item in spec.items:
        if isinstance(item, (syntax.Robot, syntax.Scene)):
            p = (source.directory / item.path.value).resolve()
            if p.suffix.lower() == ".xml":
                _xml_includes(p, seen)
            else:
                seen.add(p)
        elif isinstance(item, syntax.Import) and depth < MAX_DEPTH:
            p = (source.directory / item.path.value).resolve()
            if p in seen:  # imported twice, or a cycle (the checker's error)
                continue
            seen.add(p)
            try:
                imported = read_source(p)
                _spec_files(imported, parse(imported), seen, depth + 1)
            except SpecErrors:  # unreadable or not a spec: the checker says so; its
                pass            # bytes (or absence) are in the key all the same


def build_key(source: Source, spec: syntax.Spec, overrides: Mapping[str, str],
              defines: Sequence[str], cc: Sequence[str], cflags: Sequence[str]) -> str | None:
    """The key of a whole build, or None if one of its inputs cannot be read (the build
    then runs without the cache and reports the problem itself)."""
    return inputs_key([Path(source.name).name, source.text], source, spec, overrides,
                      defines, cc, cflags)


def inputs_key(what: Sequence[bytes | str], source: Source, spec: syntax.Spec,
               overrides: Mapping[str, str], defines: Sequence[str], cc: Sequence[str],
               cflags: Sequence[str]) -> str | None:
    """A hash of everything a build is made from but the spec itself, with ``what`` standing
    for the spec (its text for a whole build, its structure for a retune, backend/retune.py):
    the compiler's own code, the C compiler, flags, defines, overrides, and the bytes of
    every file the spec reads. None if one of those files cannot be read."""
    chunks: list[bytes | str] = [code_fingerprint(), compiler_identity(cc), *cflags, "|",
                                 *sorted(defines), "|"]
    for k in sorted(overrides):
        chunks += [k, str(overrides[k])]
    chunks += ["|", *what]
    for f in files_read(source, spec):
        try:
            chunks += [str(f), f.read_bytes()]
        except OSError:
            return None
    return _sha(*chunks)


@dataclass(frozen=True)
class CachedBuild:
    """A build found in the cache: its folder and the checker's warnings."""

    folder: Path
    files: tuple[str, ...]
    warnings: tuple


class BuildCache:
    """The two stores of the module docstring under one root."""

    def __init__(self, root: Path):
        self.root = Path(root)
        self.enabled = True

    @classmethod
    def default(cls) -> BuildCache | None:
        """The cache the environment asks for, or None (``ITASC_NO_CACHE``)."""
        return None if disabled_by_environment() else cls(cache_dir())

    # -- helpers

    def _tmp(self) -> Path | None:
        try:
            (self.root / "tmp").mkdir(parents=True, exist_ok=True)
            return Path(tempfile.mkdtemp(dir=self.root / "tmp"))
        except OSError:
            self.enabled = False
            return None

    @staticmethod
    def _touch(path: Path) -> None:
        try:
            os.utime(path)
        except OSError:
            pass

    def _prune(self, store: Path, keep: int) -> None:
        try:
            entries = [(e.stat().st_mtime, e) for e in store.iterdir()]
        except OSError:
            return
        if len(entries) <= keep:
            return
        entries.sort()
        for _, e in entries[: len(entries) - keep]:
            if e.is_dir():
                shutil.rmtree(e, ignore_errors=True)
            else:
                try:
                    e.unlink()
                except OSError:
                    pass

    # -- objects

    def object_key(self, *chunks: bytes | str) -> str:
        return _sha(_LAYOUT, *chunks)

    def get_object(self, key: str) -> Path | None:
        """The cached object of ``key``, or None."""
        if not self.enabled:
            return None
        p = self.root / "objects" / f"{key}.o"
        if p.is_file():
            self._touch(p)
            return p
        return None

    def put_object(self, key: str, obj: Path) -> None:
        """Store a compiled object (copied; ``obj`` stays where it is)."""
        tmp = self._tmp()
        if tmp is None:
            return
        try:
            store = self.root / "objects"
            store.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(obj, tmp / "o")
            os.replace(tmp / "o", store / f"{key}.o")
            self._prune(store, MAX_OBJECTS)
        except OSError:
            self.enabled = False
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    # -- whole builds

    def get_build(self, key: str) -> CachedBuild | None:
        """The build stored under ``key``, or None."""
        if not self.enabled:
            return None
        folder = self.root / "builds" / key
        try:
            with open(folder / "entry.pickle", "rb") as f:
                files, warnings = pickle.load(f)
        except (OSError, pickle.PickleError, EOFError, ValueError, TypeError, AttributeError):
            return None
        if not all((folder / n).is_file() for n in files):
            return None
        self._touch(folder)
        return CachedBuild(folder, tuple(files), tuple(warnings))

    def put_build(self, key: str, files: Iterable[Path], warnings: Sequence) -> None:
        """Store a finished build (the files are copied) with the checker's warnings."""
        tmp = self._tmp()
        if tmp is None:
            return
        try:
            names = []
            for f in files:
                shutil.copyfile(f, tmp / f.name)
                names.append(f.name)
            with open(tmp / "entry.pickle", "wb") as fh:
                pickle.dump((names, list(warnings)), fh)
            store = self.root / "builds"
            store.mkdir(parents=True, exist_ok=True)
            try:
                os.rename(tmp, store / key)
                tmp = None
            except OSError:  # another process stored the same build first
                pass
            self._prune(store, MAX_BUILDS)
        except (OSError, pickle.PickleError):
            self.enabled = False
        finally:
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
