"""Positions: the compiler's spans against the editor's positions.

A :class:`~itasc_dsl.front.source.Span` counts lines and columns from 1, in characters
(code points), its end one past the last character. LSP counts from 0, end exclusive, and
columns in code units of the negotiated encoding: UTF-16 by default (an emoji or a CJK
extension character is two units), or UTF-8 / UTF-32. Everything here is pure so the
tests can check the conversions on their own.

A byte order mark is dropped by the front end (``source_from_bytes``) but stays in the
editor's text, so on line 1 every column the compiler reports is one character left of
the editor's: ``bom`` shifts them back.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...front.source import Span, text_lines

UTF8, UTF16, UTF32 = "utf-8", "utf-16", "utf-32"


@dataclass(frozen=True)
class Lines:
    """The lines of a document as the parser numbers them (``text_lines``)."""

    lines: tuple[str, ...]
    bom: bool = False

    @staticmethod
    def of(text: str) -> Lines:
        return Lines(tuple(text_lines(text)) or ("",), text.startswith("\ufeff"))

    def line(self, index0: int) -> str:
        """Line ``index0`` (0-based), "" past the end."""
        return self.lines[index0] if 0 <= index0 < len(self.lines) else ""


def _units(ch: str, encoding: str) -> int:
    if encoding == UTF8:
        return len(ch.encode("utf-8", "surrogatepass"))
    if encoding == UTF32:
        return 1
    return 2 if ord(ch) > 0xFFFF else 1


def chars_to_units(line: str, column0: int, encoding: str = UTF16) -> int:
    """Code units of the first ``column0`` characters of ``line`` (past its end: counted
    as one unit per missing character, so a span one past the end stays one past it)."""
    head = line[:column0]
    extra = max(column0 - len(line), 0)
    return sum(_units(c, encoding) for c in head) + extra


def units_to_chars(line: str, units: int, encoding: str = UTF16) -> int:
    """The character index reached after ``units`` code units of ``line`` (a position in
    the middle of a character counts as that character's start)."""
    count = 0
    for i, c in enumerate(line):
        n = _units(c, encoding)
        if count + n > units:
            return i
        count += n
    return len(line) + max(units - count, 0)


def span_to_range(span: Span, lines: Lines, encoding: str = UTF16,
                  ) -> tuple[int, int, int, int]:
    """``(start_line, start_char, end_line, end_char)`` of an LSP range, 0-based, end
    exclusive, in code units; clamped to the document (a diagnostic at the end of the
    file points just past its last character)."""
    last = len(lines.lines) - 1

    def point(line1: int, col1: int) -> tuple[int, int]:
        line0 = max(line1 - 1, 0)
        col0 = max(col1 - 1, 0)
        if line0 > last:  # past the last line: just after its last character
            line0, col0 = last, len(lines.line(last))
        if line0 == 0 and lines.bom:
            col0 += 1
        text = lines.line(line0)
        col0 = min(col0, len(text) + 1)
        return line0, chars_to_units(text, col0, encoding)

    sl, sc = point(span.line, span.column)
    el, ec = point(span.end_line, span.end_column)
    if (el, ec) < (sl, sc):
        el, ec = sl, sc
    return sl, sc, el, ec


def position_to_point(line0: int, units: int, lines: Lines, encoding: str = UTF16,
                      ) -> tuple[int, int]:
    """An editor position -> ``(line, column)`` 1-based in characters, as spans count."""
    text = lines.line(line0)
    col0 = units_to_chars(text, max(units, 0), encoding)
    if line0 == 0 and lines.bom:
        col0 = max(col0 - 1, 0)
    return line0 + 1, col0 + 1


def contains(span: Span, line: int, column: int) -> bool:
    """Whether the 1-based point is inside ``span`` or just at its end (the cursor after
    the last character of a name still means that name)."""
    return (span.line, span.column) <= (line, column) <= (span.end_line, span.end_column)
