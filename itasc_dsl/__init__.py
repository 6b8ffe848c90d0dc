"""itasc-dsl: compile declarative iTaSC task specifications into real-time C controllers.

One folder per stage (docs/architecture.md): ``front`` (text -> checked IR: parser,
check, fmt), ``model`` (robot files, the catalogue of chain types), ``symbolic`` (CasADi:
kinematics, features, lower, synthesis), ``backend`` (the ABI table, C emission, gcc),
``runtime`` (load a built controller), ``tools`` (analyze, position check, language
server), ``sim`` (MuJoCo and kinematic runs, traces, figures); ``pipeline`` chains them.
"""

from __future__ import annotations

from typing import Any

from .version import __version__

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
