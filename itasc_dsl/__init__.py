"""itasc-dsl: compile declarative iTaSC task specifications into real-time C controllers.

Stages (one module each): ``parser`` (text -> ``ast``), ``check`` (ast -> ``ir``),
symbolic model (``kinematics``, ``features``, ``indices``, ``lower``), ``controller``
(QP cascade), ``emit`` and ``build`` (C code), ``runtime`` (load a built controller),
``sim`` (MuJoCo).
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

__all__ = ["__version__", "load_controller", "compile_spec", "check_file"]


def load_controller(directory: Any) -> Any:
    """Load a controller built by ``itascc compile`` (see ``itasc_dsl.runtime``)."""
    from .runtime import load_controller as _load

    return _load(directory)


def check_file(path: Any, overrides: dict[str, str] | None = None) -> Any:
    """Parse and check a spec file; returns ``(program, warnings)`` or raises SpecErrors."""
    from .pipeline import check_file as _check

    return _check(path, overrides)


def compile_spec(path: Any, out_dir: Any, overrides: dict[str, str] | None = None) -> Any:
    """Compile a spec file into ``out_dir`` (C sources, header, manifest, shared library)."""
    from .pipeline import compile_spec as _compile

    return _compile(path, out_dir, overrides)
