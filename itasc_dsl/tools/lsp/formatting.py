"""Formatting: the document through ``itascc fmt`` (``front.fmt.format_spec``).

A spec with a syntax error is left alone (no edit): fmt needs the tree, and rewriting
text the parser could not read would lose it.
"""

from __future__ import annotations

from pathlib import Path

from .analysis import FRONT_LOCK, parse_document


def format_text(text: str, path: Path | None) -> str | None:
    """The canonical text of the spec, or None when it cannot be formatted (a syntax
    error, or text that is not a spec). Equal to ``text`` when it is already canonical.
    A byte order mark the document starts with is kept."""
    from ...front.fmt import format_spec

    parsed = parse_document(text, path)
    if parsed.spec is None or parsed.source is None:
        return None
    try:
        with FRONT_LOCK:
            out = format_spec(parsed.spec, parsed.source)
    except Exception:  # noqa: BLE001 - fmt failing is a bug; the editor keeps its text
        return None
    if text.startswith("\ufeff"):
        out = "\ufeff" + out
    return out

