"""The language server for .itasc specs (``itascc lsp``): LSP over stdio, on pygls.

Features (each a pure function over a :class:`~.document.Snapshot`, which the tests call
directly; ``server.py`` only translates positions and types): diagnostics as
``itascc check`` gives them (``analysis``), hover (``hover``), completion (``complete``),
go to definition, references, rename and the outline (``navigate``, over the symbol index
of ``index``), formatting through ``itascc fmt`` (``formatting``) and semantic tokens
(``tokens``). ``docs/editors.md`` says how to use it from VS Code, Neovim and Emacs.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="itascc lsp",
        description="Language Server Protocol server for .itasc specs, over stdio.")
    p.add_argument("--stdio", action="store_true",
                   help="talk LSP over stdin/stdout (the default and only transport; "
                        "accepted because editors' clients pass it)")
    p.add_argument("--debounce", metavar="S", type=float, default=None,
                   help="seconds of quiet after an edit before the spec is checked again "
                        "(default 0.3, or ITASC_LSP_DEBOUNCE)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Serve LSP on stdin/stdout until the client says exit. Returns the exit code."""
    args = _parser().parse_args(argv)
    from .server import SERVER

    if args.debounce is not None:
        if not args.debounce >= 0:
            print("itascc lsp: --debounce must be a time >= 0 s", file=sys.stderr)
            return 2
        SERVER.debounce = args.debounce
    SERVER.start_io()
    return 0
