"""Messages about a spec (errors and warnings) and their gcc-style rendering.

Every stage reports problems as :class:`Diagnostic` values; the error classes that make
them are in ``itasc_dsl/errors.py`` (one root, a class per kind). A stage that finds
errors raises ``SpecErrors`` carrying all of them, sorted by position, so the user sees
every mistake of a spec at once (the ``Collector`` of ``errors.py`` gathers them). The
command line draws the source line and the caret (``render``); nothing else prints.
"""

from __future__ import annotations

import difflib
import unicodedata
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from .source import Source, Span


@dataclass(frozen=True)
class Note:
    """A secondary location attached to a diagnostic ("first defined here")."""

    message: str
    span: Span


@dataclass(frozen=True)
class Diagnostic:
    """One message about the spec. ``kind`` names the error class (e.g. ``unknown-name``)."""

    kind: str
    message: str
    span: Span
    severity: str = "error"  # "error" | "warning"
    notes: tuple[Note, ...] = ()

    def sort_key(self) -> tuple[int, int, str]:
        return (self.span.line, self.span.column, self.message)


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """`` ; did you mean `x`?`` for the closest candidate, or the list of choices."""
    choices = sorted(set(candidates))
    close = difflib.get_close_matches(name, choices, n=1, cutoff=0.6)
    if close:
        return f"; did you mean `{close[0]}`?"
    if not choices:
        return ""
    if len(choices) <= 8:
        return "; available: " + ", ".join(f"`{c}`" for c in choices)
    return "; available: " + ", ".join(f"`{c}`" for c in choices[:8]) + ", ..."


# Unicode's bidirectional controls: they reorder what a terminal shows ("trojan source")
_BIDI = frozenset("\u061c\u200e\u200f\u202a\u202b\u202c\u202d\u202e"
                  "\u2066\u2067\u2068\u2069")


def printable(text: str, keep: str = "") -> str:
    """``text`` safe to print on a terminal: every control character (C0, DEL, C1) and
    bidirectional control but those in ``keep`` written as an escape (``\\x1b``,
    ``\\u202e``). A spec's strings reach messages (a robot path, a name in a
    did-you-mean), and raw they could retitle or clear the user's terminal."""
    if text.isprintable() and not _BIDI.intersection(text):
        return text
    out = []
    for ch in text:
        if ch in keep or (ch not in _BIDI and unicodedata.category(ch) != "Cc"):
            out.append(ch)
        elif ord(ch) < 0x100:
            out.append(f"\\x{ord(ch):02x}")
        else:
            out.append(f"\\u{ord(ch):04x}")
    return "".join(out)


def render(diagnostic: Diagnostic, source: Source | None,
           others: Mapping[str, Source] | None = None) -> str:
    """gcc style: ``file:line:col: error: message``, the source line, a caret under the span.
    A span in another file (an imported spec) takes its line from ``others`` (by file
    name). Control characters in any of it are escaped (``printable``)."""
    sources = dict(others or {})
    if source is not None:
        sources[source.name] = source
    out = [f"{printable(str(diagnostic.span))}: {diagnostic.severity}: "
           f"{printable(diagnostic.message)}"]
    out.extend(_excerpt(diagnostic.span, sources.get(diagnostic.span.file)))
    for note in diagnostic.notes:
        out.append(f"{printable(str(note.span))}: note: {printable(note.message)}")
        out.extend(_excerpt(note.span, sources.get(note.span.file)))
    return "\n".join(out)


def _excerpt(span: Span, source: Source | None) -> list[str]:
    if source is None or span.file != source.name:
        return []
    text = source.line_text(span.line)
    if not text and span.line > 1:
        return []
    # Tabs keep their width in the caret line so the caret stays under the text; other
    # control characters are escaped, and the caret measured on the escaped text.
    text = text[:400]
    start = max(span.column - 1, 0)
    end = span.end_column - 1 if span.end_line == span.line else len(text)
    end = min(end, len(text))
    before = printable(text[:start], keep="\t")
    inside = printable(text[start:end], keep="\t")
    width = max(1, len(inside))
    pad = "".join("\t" if ch == "\t" else " " for ch in before)
    return [f"    {printable(text, keep=chr(9))}", f"    {pad}^{'~' * (width - 1)}"]
