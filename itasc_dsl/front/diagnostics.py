"""Errors and warnings about a spec, one class per kind, and their gcc-style rendering.

Every stage reports problems as :class:`Diagnostic` values. A stage that finds errors
raises :class:`SpecErrors` carrying all of them, sorted by position, so the user sees
every mistake of a spec at once. The command line draws the source line and the caret
(``render``); nothing else prints.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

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


class ItascError(Exception):
    """Root of every error the compiler raises on purpose."""

    kind = "error"

    def __init__(self, message: str, span: Span, notes: Sequence[Note] = ()) -> None:
        super().__init__(message)
        self.diagnostic = Diagnostic(self.kind, message, span, "error", tuple(notes))


class SyntaxProblem(ItascError):
    kind = "syntax"


class SourceProblem(ItascError):
    """The file cannot be read as a spec at all: missing, binary, too large."""

    kind = "source"


class UnknownName(ItascError):
    kind = "unknown-name"


class DuplicateDefinition(ItascError):
    kind = "duplicate"


class DimensionMismatch(ItascError):
    kind = "dimension"


class WrongType(ItascError):
    kind = "type"


class BadValue(ItascError):
    """A value of the right type that is out of range: a gain <= 0, a band upside down."""

    kind = "value"


class UnitMismatch(ItascError):
    kind = "unit"


class ModelProblem(ItascError):
    """A robot or scene model file that is missing or broken, or lacks a named part."""

    kind = "model"


class UnreachablePhase(ItascError):
    kind = "phase"


class Unsupported(ItascError):
    kind = "unsupported"


ERROR_KINDS: tuple[type[ItascError], ...] = (
    SyntaxProblem,
    SourceProblem,
    UnknownName,
    DuplicateDefinition,
    DimensionMismatch,
    WrongType,
    BadValue,
    UnitMismatch,
    ModelProblem,
    UnreachablePhase,
    Unsupported,
)


@dataclass
class SpecErrors(Exception):
    """All the errors (and warnings) found in one spec."""

    diagnostics: list[Diagnostic] = field(default_factory=list)

    def __str__(self) -> str:
        return "\n".join(f"{d.span}: {d.severity}: {d.message}" for d in self.diagnostics)


class Collector:
    """Gathers diagnostics during a stage; ``raise_if_errors`` ends the stage."""

    def __init__(self) -> None:
        self.items: list[Diagnostic] = []

    def add(self, error: ItascError) -> None:
        self.items.append(error.diagnostic)

    def warn(self, message: str, span: Span, kind: str = "warning") -> None:
        self.items.append(Diagnostic(kind, message, span, "warning"))

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "error"]

    @property
    def warnings(self) -> list[Diagnostic]:
        return sorted((d for d in self.items if d.severity == "warning"), key=Diagnostic.sort_key)

    def raise_if_errors(self) -> None:
        if self.errors:
            raise SpecErrors(sorted(self.items, key=Diagnostic.sort_key))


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


def render(diagnostic: Diagnostic, source: Source | None) -> str:
    """gcc style: ``file:line:col: error: message``, the source line, a caret under the span."""
    out = [f"{diagnostic.span}: {diagnostic.severity}: {diagnostic.message}"]
    out.extend(_excerpt(diagnostic.span, source))
    for note in diagnostic.notes:
        out.append(f"{note.span}: note: {note.message}")
        out.extend(_excerpt(note.span, source))
    return "\n".join(out)


def _excerpt(span: Span, source: Source | None) -> list[str]:
    if source is None or span.file != source.name:
        return []
    text = source.line_text(span.line)
    if not text and span.line > 1:
        return []
    # Tabs keep their width in the caret line so the caret stays under the text.
    text = text[:400]
    start = max(span.column - 1, 0)
    end = span.end_column - 1 if span.end_line == span.line else len(text)
    width = max(1, min(end, len(text)) - start)
    pad = "".join("\t" if ch == "\t" else " " for ch in text[:start])
    return [f"    {text}", f"    {pad}^{'~' * (width - 1)}"]
