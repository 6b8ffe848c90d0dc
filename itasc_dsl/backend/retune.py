"""The structure-keyed build cache: a recompile after changing only gains, targets, band
bounds or limits, without CasADi.

    skey = structure_key(split, source, spec, overrides, defines, cc, cflags)
    entry = lookup(cache, skey)          # a build of the same structure, or None
    built = install_retuned(entry, split.values, out_dir)   # None: entry unusable

The key is the build key of backend/cache.py with the spec's text replaced by its checked
program with the tunable values blanked (front/tunable.py ``structure_plain``): the
compiler's code, the compiler and flags, the ``--set`` overrides, the robot and scene
files, and that structure. Two specs with the same key lower to the same CasADi code of
the table ``t``; their builds differ only in the values part (backend/values.py), the
build id, the manifest's limits and the texts that show them. An entry keeps those
texts before the values were filled in (``values.Templates``), the object keys of the
other parts (in the object store of the same cache) and the commands that compile the
values part and link; a hit fills in the new values (``values.finish``, which a cold
build runs too: the same bytes), compiles the values part alone and links it with the
cached objects.

The checker runs before this (``Pipeline.compile_parsed``), so the errors and warnings
of the new values come out exactly as in a cold compile. Standard library only: no
CasADi, Pinocchio or PyYAML import of its own.
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..front import syntax
from ..front.source import Source
from ..front.tunable import TunableSplit, structure_plain
from . import values as vals
from .cache import BuildCache, inputs_key
from .install import BuildResult, install, staging
from .toolchain import link_command, run_compiler

__all__ = ["RetuneEntry", "structure_key", "lookup", "store", "install_retuned"]

_LAYOUT = "itasc-retune-1"
_TIMEOUT_S = 120
#: entries kept; the least recently used go first
MAX_ENTRIES = 200


@dataclass(frozen=True)
class RetuneEntry:
    """What a build of one structure leaves for the next (see the module docstring)."""

    templates: vals.Templates
    order: tuple[str, ...]  # the parts in link order ("values" among them)
    objects: dict[str, str]  # part name -> object key, every part but "values"
    compile_cmd: tuple[str, ...]  # cc and the values part's flags (no -c, -o or source)
    daqp_lib: str


def structure_key(split: TunableSplit, source: Source, spec: syntax.Spec,
                  overrides: Mapping[str, str], defines: Sequence[str], cc: Sequence[str],
                  cflags: Sequence[str]) -> str | None:
    """The key of a build's structure, or None if a file it reads cannot be read."""
    try:  # plain data only: a value that json cannot write exactly means no key
        plain = json.dumps(structure_plain(split), sort_keys=True, allow_nan=True)
    except (TypeError, ValueError):
        return None
    return inputs_key([_LAYOUT, plain], source, spec, overrides, defines, cc, cflags)


def _folder(cache: BuildCache, key: str) -> Path:
    return cache.root / "retune" / key


def lookup(cache: BuildCache, key: str) -> RetuneEntry | None:
    """The entry stored under ``key`` whose objects are all still cached, or None."""
    if not cache.enabled:
        return None
    try:
        with open(_folder(cache, key) / "entry.pickle", "rb") as f:
            entry = pickle.load(f)
    except (OSError, pickle.PickleError, EOFError, ValueError, TypeError, AttributeError,
            ImportError):
        return None
    if not isinstance(entry, RetuneEntry) or not Path(entry.daqp_lib).is_file():
        return None
    if any(cache.get_object(k) is None for k in entry.objects.values()):
        return None
    cache._touch(_folder(cache, key))
    return entry


def store(cache: BuildCache, key: str, entry: RetuneEntry) -> None:
    """Keep ``entry`` under ``key`` (written whole, then renamed into place)."""
    tmp = cache._tmp()
    if tmp is None:
        return
    try:
        with open(tmp / "entry.pickle", "wb") as f:
            pickle.dump(entry, f)
        target = _folder(cache, key)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(target, ignore_errors=True)  # an older entry of the same structure
        try:
            os.rename(tmp, target)
            tmp = None
        except OSError:  # another process stored it first
            pass
        cache._prune(target.parent, MAX_ENTRIES)
    except (OSError, pickle.PickleError):
        cache.enabled = False
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def install_retuned(cache: BuildCache, entry: RetuneEntry, values: Sequence[float],
                    out_dir: Path) -> BuildResult | None:
    """The build of ``entry``'s structure with the table ``values``, written and installed
    into ``out_dir`` as backend/build.py does; None when a cached object went missing."""
    t0 = time.perf_counter()
    objects = {name: cache.get_object(k) for name, k in entry.objects.items()}
    if any(o is None for o in objects.values()) or len(values) != entry.templates.nt:
        return None
    done = vals.finish(entry.templates, tuple(float(v) for v in values))
    name = entry.templates.name
    out_dir = Path(out_dir)
    with staging(out_dir) as stage:
        files = []
        for suffix, text in (("c", done.c_source), ("h", done.header), ("yaml", done.manifest)):
            f = stage / f"{name}.{suffix}"
            f.write_text(text, encoding="utf-8", newline="\n")
            files.append(f)
        # one compiler process compiles the values part and links it with the others
        src = stage / "part-values.c"
        src.write_text(done.values_part, encoding="utf-8", newline="\n")
        library = stage / f"lib{name}.so"
        inputs = [str(src) if part == "values" else str(objects[part]) for part in entry.order]
        run_compiler(link_command(list(entry.compile_cmd), str(library), inputs, entry.daqp_lib),
                     f"{name}.c (values part)", _TIMEOUT_S)
        install([*files, library], out_dir)
    c, h, m = (out_dir / f.name for f in files)
    return BuildResult(name, out_dir, c, h, m, out_dir / library.name,
                       time.perf_counter() - t0,
                       parts={p: "compiled" if p == "values" else "cached" for p in entry.order},
                       retuned=True)
