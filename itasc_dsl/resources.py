"""Locate the data folders that ship with the compiler: the grammar and the C templates.

In a checkout they are the top-level ``grammar/`` and ``codegen/`` folders; in an
installed package they are the data packages ``itasc_dsl._grammar`` and
``itasc_dsl._codegen`` (see ``pyproject.toml``).
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

_CHECKOUT = Path(__file__).resolve().parent.parent


def _folder(checkout_name: str, package: str) -> Path:
    local = _CHECKOUT / checkout_name
    if local.is_dir() and (_CHECKOUT / "pyproject.toml").is_file():
        return local
    # The data folders are namespace packages (no __init__.py); resolve them through the
    # regular parent package, whose files() is a plain path.
    return Path(str(importlib.resources.files("itasc_dsl"))) / package.rsplit(".", 1)[1]


def grammar_dir() -> Path:
    """Folder holding ``itasc.lark``."""
    return _folder("grammar", "itasc_dsl._grammar")


def codegen_dir() -> Path:
    """Folder holding the C templates and hand-written C runtime pieces."""
    return _folder("codegen", "itasc_dsl._codegen")


def cache_disabled() -> bool:
    """``ITASC_NO_CACHE`` set to anything but ``""``/``0``: no cache files anywhere."""
    return os.environ.get("ITASC_NO_CACHE", "") not in ("", "0")


def cache_dir() -> Path:
    """Where itascc keeps what it can reuse (builds, compiled objects, the parser's tables):
    ``$ITASC_CACHE_DIR``, else ``$XDG_CACHE_HOME/itasc-dsl``, else ``~/.cache/itasc-dsl``.
    Only its owner should be able to write there: it holds compiled code."""
    given = os.environ.get("ITASC_CACHE_DIR")
    if given:
        return Path(given)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "itasc-dsl"
