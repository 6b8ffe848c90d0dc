"""A spec file -> ``Source``: bounded, decoded, every failure one located error.

Reading is defensive: a file that is missing, too large, not a regular file, binary or
not UTF-8 becomes a located :class:`SourceProblem` (``itasc_dsl.front.parser``
re-exports these entry points).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import SourceProblem, SpecErrors
from .source import NotRegularFile, Source, Span, TooLarge, read_bounded

__all__ = ["MAX_SPEC_BYTES", "read_source", "source_from_bytes"]

MAX_SPEC_BYTES = 1_000_000  # a task spec is a page or two; anything this large is a mistake


def _fail(error: SourceProblem) -> None:
    raise SpecErrors([error.diagnostic])


def _position(prefix: str) -> tuple[int, int]:
    line = prefix.count("\n") + 1
    col = len(prefix) - (prefix.rfind("\n") + 1) + 1
    return line, col


def read_source(path: str | Path, display: str | None = None) -> Source:
    """Read a spec file. Raises :class:`SpecErrors` with one located error on failure.

    Only a regular file is read, and never more than ``MAX_SPEC_BYTES + 1`` bytes of it:
    the size the file system reports is not trusted (it is 0 for a device or a FIFO, so
    ``/dev/urandom`` grew without bound, ``/dev/zero`` ended in MemoryError and a FIFO
    blocked forever before this check)."""
    path = Path(path)
    name = display if display is not None else str(path)
    start = Span(1, 1, 1, 2, name)
    try:
        data = read_bounded(path, MAX_SPEC_BYTES)
    except FileNotFoundError:
        _fail(SourceProblem(f"cannot read `{path}`: no such file", start))
    except PermissionError:
        _fail(SourceProblem(f"cannot read `{path}`: permission denied", start))
    except NotRegularFile as e:
        _fail(SourceProblem(f"`{path}` is {e.what}, not a spec file", start))
    except TooLarge:
        _fail(SourceProblem(
            f"spec file is too large (over {MAX_SPEC_BYTES / 1e6:.0f} MB, the limit)", start))
    except OSError as e:
        _fail(SourceProblem(f"cannot read `{path}`: {e.strerror or e}", start))
    return source_from_bytes(data, name, path)


def source_from_bytes(data: bytes, name: str, path: Path | None = None) -> Source:
    """Decode spec text; binary or non-UTF-8 content is reported where it starts."""
    if len(data) > MAX_SPEC_BYTES:
        _fail(SourceProblem(
            f"spec is too large ({len(data) / 1e6:.1f} MB; the limit is "
            f"{MAX_SPEC_BYTES / 1e6:.0f} MB)", Span(1, 1, 1, 2, name)))
    nul = data.find(b"\0")
    if nul >= 0:
        line, col = _position(data[:nul].decode("utf-8", "replace"))
        _fail(SourceProblem("file contains a NUL byte (binary data?)",
                            Span(line, col, line, col + 1, name)))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line, col = _position(data[: e.start].decode("utf-8", "replace"))
        _fail(SourceProblem("file is not UTF-8 text (binary data?)", Span(line, col, line,
                                                                           col + 1, name)))
    if text.startswith("\ufeff"):
        text = text[1:]
    return Source(name, text, path)
