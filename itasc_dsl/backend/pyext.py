"""The fast path of ``Controller.step``: a small CPython extension, codegen/pyext.c.

    mod = stepper_module()     # the loaded extension, or None: use the ctypes path
    why = unavailable_reason() # why the last stepper_module() returned None ("" if it did not)

The extension knows no controller (the runtime hands it the step function's address and
the buffers), so it is compiled once per Python, numpy and C compiler and kept in the
build cache's object store (backend/cache.py), like the QP kernel's object; with the cache
off (``ITASC_NO_CACHE``) it is compiled into a private temporary folder once per process.
Anything that stops it (no ``Python.h``, as with a Debian python without its -dev
package; no C compiler; a failed compile or load) makes ``stepper_module`` return None,
silently: the runtime then steps through ctypes, with the same results.
``ITASC_NO_PYEXT=1`` forces that fallback (the tests run both paths).

Plain Python: no CasADi (the runtime imports it when loading a controller).
"""

from __future__ import annotations

import functools
import importlib.machinery
import importlib.util
import os
import shutil
import sys
import sysconfig
import tempfile
from pathlib import Path
from types import ModuleType

import numpy as np

from ..errors import BuildError
from ..resources import codegen_dir
from . import cache as cache_mod
from .toolchain import cc_command, run_compiler

__all__ = ["ENV_DISABLE", "stepper_module", "unavailable_reason", "compile_extension"]

#: set to anything but ""/"0": never use the extension (the ctypes path)
ENV_DISABLE = "ITASC_NO_PYEXT"
_MODULE = "_itasc_step"
_SOURCE = "pyext.c"
#: the extension's flags: the compiler's own C standard (newer Pythons' headers need more
#: than C99), and warnings are not errors: Python's and numpy's headers are outside this
#: project and may warn with a newer compiler
_FLAGS = ("-O2", "-fPIC", "-shared", "-Wall", "-fvisibility=hidden")
_TIMEOUT_S = 120

_reason = ""


def disabled_by_environment() -> bool:
    return os.environ.get(ENV_DISABLE, "") not in ("", "0")


def unavailable_reason() -> str:
    """Why the last ``stepper_module()`` call returned None ("" when it returned the
    extension)."""
    return _reason


def stepper_module(timing: bool = False) -> ModuleType | None:
    """The extension (``timing``: the build whose Stepper also times each C step, for the
    benchmarks), or None when it cannot be had (``unavailable_reason`` says why)."""
    global _reason
    if disabled_by_environment():
        _reason = f"{ENV_DISABLE} is set"
        return None
    module, _reason = _load(timing, cache_mod.disabled_by_environment())
    return module


def _includes() -> tuple[Path, Path]:
    """Python's and numpy's header folders (BuildError if either lacks its header)."""
    py = Path(sysconfig.get_paths()["include"])
    if not (py / "Python.h").is_file():
        raise BuildError(f"Python.h not found in {py} (install Python's development headers)")
    npy = Path(np.get_include())
    if not (npy / "numpy" / "arrayobject.h").is_file():
        raise BuildError(f"numpy/arrayobject.h not found in {npy}")
    return py, npy


def _command(cc: list[str], out: Path, timing: bool) -> list[str]:
    py, npy = _includes()
    return [*cc, *_FLAGS, *(["-DITASC_PYEXT_TIMING"] if timing else []),
            "-isystem", str(py), "-isystem", str(npy), "-o", str(out),
            str(codegen_dir() / _SOURCE)]


def compile_extension(out: Path, timing: bool = False, cc: list[str] | None = None) -> None:
    """Compile codegen/pyext.c into the shared object ``out`` with the C compiler ``cc``
    (None: toolchain.cc_command()); BuildError if it fails."""
    run_compiler(_command(cc or cc_command(), out, timing), _SOURCE, _TIMEOUT_S)


def _key(cache: cache_mod.BuildCache, cc: list[str], timing: bool) -> str:
    """What the extension was made of: its source, the compiler, the flags, and the
    Python and numpy it is compiled for (their headers and ABI)."""
    py, npy = _includes()
    return cache.object_key("pyext", (codegen_dir() / _SOURCE).read_bytes(),
                            cache_mod.compiler_identity(cc), " ".join(_FLAGS), str(timing),
                            sys.version, sysconfig.get_config_var("EXT_SUFFIX") or "",
                            str(py), np.__version__, str(npy))


def _import(path: Path) -> ModuleType:
    loader = importlib.machinery.ExtensionFileLoader(_MODULE, str(path))
    spec = importlib.util.spec_from_loader(_MODULE, loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


@functools.lru_cache(maxsize=4)
def _load(timing: bool, no_cache: bool) -> tuple[ModuleType | None, str]:
    """The extension and "", or None and the reason; once per process (the file stays
    mapped after its folder is removed)."""
    try:
        cc = cc_command()
        cache = None if no_cache else cache_mod.BuildCache.default()
        if cache is not None:
            key = _key(cache, cc, timing)
            hit = cache.get_object(key)
            if hit is not None:
                try:
                    return _import(hit), ""
                except ImportError:  # a damaged entry: compiled again and replaced below
                    pass
        tmp = Path(tempfile.mkdtemp(prefix="itasc-pyext-"))
        try:
            built = tmp / f"{_MODULE}.so"
            compile_extension(built, timing, cc)
            module = _import(built)
            if cache is not None:
                cache.put_object(key, built)
            return module, ""
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    except (BuildError, OSError, ImportError) as e:
        return None, str(e)
