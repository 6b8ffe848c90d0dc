"""Source files and spans.

A :class:`Span` locates a piece of a spec: file, 1-based line and column of its first
character, and line and column one past its last character. Every AST and IR node
carries one, and every diagnostic points at one.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True, order=True)
class Span:
    """A range of text in a source file (lines and columns are 1-based)."""

    line: int
    column: int
    end_line: int
    end_column: int
    file: str = "<spec>"

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"

    def to(self, other: Span) -> Span:
        """The span from the start of ``self`` to the end of ``other``."""
        return Span(self.line, self.column, other.end_line, other.end_column, self.file)

    @property
    def short(self) -> str:
        """``line:column``, as written into IR dumps."""
        return f"{self.line}:{self.column}"


@dataclass(frozen=True)
class Source:
    """The text of one spec file, with the name diagnostics show for it."""

    name: str
    text: str
    path: Path | None = None

    def line_text(self, line: int) -> str:
        lines = text_lines(self.text)
        if 1 <= line <= len(lines):
            return lines[line - 1]
        return ""

    def span_at(self, line: int, column: int, length: int = 1) -> Span:
        return Span(line, column, line, column + max(length, 1), self.name)

    @property
    def directory(self) -> Path:
        """Folder that relative paths in the spec (robot models, scenes) resolve against."""
        return self.path.parent if self.path is not None else Path.cwd()


def text_lines(text: str) -> list[str]:
    """The lines of a spec as the parser numbers them: split at "\n" only, a "\r" before
    it dropped, no empty last line after a final newline. Not ``str.splitlines``, which
    also breaks at \x0b, \x0c, \x1c-\x1e, \x85, U+2028 and U+2029: with one of those in
    a comment, every later line number was off by one (found by tests/fuzz_front.py)."""
    lines = text.split("\n")
    if lines and lines[-1] == "" and len(lines) > 1:
        lines.pop()
    return [ln[:-1] if ln.endswith("\r") else ln for ln in lines]


# ---- reading a file, bounded ---------------------------------------------------------


class NotRegularFile(OSError):
    """The path names a directory, a device, a FIFO or a socket; ``what`` says which."""

    def __init__(self, what: str) -> None:
        super().__init__(what)
        self.what = what


class TooLarge(OSError):
    """The file holds more bytes than the limit."""


def read_bounded(path: str | Path, limit: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    Raises :class:`NotRegularFile` for anything but a regular file (checked on the open
    descriptor, so a path swapped in between cannot slip through), :class:`TooLarge` once
    more than ``limit`` bytes have been read (never more than ``limit + 1`` are), and the
    usual ``OSError`` subclasses. The open does not block: a FIFO without a writer is
    opened non-blocking, then refused as not a regular file.
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    fd = os.open(path, flags)
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise NotRegularFile(_file_kind(mode))
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 16, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise TooLarge(f"more than {limit} bytes")
        return b"".join(chunks)
    finally:
        os.close(fd)


def _file_kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"
