"""One root for every error itasc-dsl raises on purpose, a class per kind.

Every deliberate error derives from :class:`ItascError`: a mistake of the user's (in a
spec, on the command line, in a robot or scene file) or of the environment (no C
compiler, a folder that cannot be written). The command line prints its message and
exits 1; anything else that escapes is a bug in itasc-dsl and exits 3.

Errors about the text of a spec (:class:`SpecError` and its kinds) carry a span and
become :class:`~itasc_dsl.front.diagnostics.Diagnostic` values; a stage that finds some
raises :class:`SpecErrors` with all of them, sorted by position. The others carry a span
where they have one (a robot file's error raised for the `robot` line of a spec).
"""

from __future__ import annotations

from collections.abc import Sequence

from .front.diagnostics import Diagnostic, Note
from .front.source import Span

__all__ = [
    "ItascError", "SpecErrors", "SpecError", "SyntaxProblem", "SourceProblem", "UnknownName",
    "DuplicateDefinition", "DimensionMismatch", "WrongType", "BadValue", "UnitMismatch",
    "ModelProblem", "UnreachablePhase", "Unsupported", "SPEC_ERROR_KINDS", "Collector",
    "ModelError",
    "UnsupportedChain", "BuildError", "ControllerLoadError", "UsageError", "SceneError",
]


class ItascError(Exception):
    """Root of every error itasc-dsl raises on purpose; ``span`` where one applies."""

    kind = "error"

    def __init__(self, message: str, span: Span | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.span = span


# ---- errors in a spec's text: located, reported as diagnostics ----------------------------


class SpecError(ItascError):
    """A mistake in a spec, at ``span``; ``diagnostic`` is what the user sees."""

    kind = "spec"

    def __init__(self, message: str, span: Span, notes: Sequence[Note] = ()) -> None:
        super().__init__(message, span)
        self.diagnostic = Diagnostic(self.kind, message, span, "error", tuple(notes))


class SyntaxProblem(SpecError):
    kind = "syntax"


class SourceProblem(SpecError):
    """The file cannot be read as a spec at all: missing, binary, too large."""

    kind = "source"


class UnknownName(SpecError):
    kind = "unknown-name"


class DuplicateDefinition(SpecError):
    kind = "duplicate"


class DimensionMismatch(SpecError):
    kind = "dimension"


class WrongType(SpecError):
    kind = "type"


class BadValue(SpecError):
    """A value of the right type that is out of range: a gain <= 0, a band upside down."""

    kind = "value"


class UnitMismatch(SpecError):
    kind = "unit"


class ModelProblem(SpecError):
    """A robot or scene model file that is missing or broken, or lacks a named part."""

    kind = "model"


class UnreachablePhase(SpecError):
    kind = "phase"


class Unsupported(SpecError):
    kind = "unsupported"


SPEC_ERROR_KINDS: tuple[type[SpecError], ...] = (
    SyntaxProblem, SourceProblem, UnknownName, DuplicateDefinition, DimensionMismatch,
    WrongType, BadValue, UnitMismatch, ModelProblem, UnreachablePhase, Unsupported,
)


class SpecErrors(ItascError):
    """All the errors (and warnings) found in one spec, sorted by position."""

    kind = "spec-errors"

    def __init__(self, diagnostics: Sequence[Diagnostic] = ()) -> None:
        self.diagnostics = list(diagnostics)
        super().__init__(str(self))

    def __str__(self) -> str:
        return "\n".join(f"{d.span}: {d.severity}: {d.message}" for d in self.diagnostics)


class Collector:
    """Gathers the diagnostics of a stage; ``raise_if_errors`` ends the stage with all of
    them (``SpecErrors``) if any is an error."""

    def __init__(self) -> None:
        self.items: list[Diagnostic] = []

    def add(self, error: SpecError) -> None:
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


# ---- errors outside a spec's text ----------------------------------------------------------


class ModelError(ItascError):
    """A robot or scene file could not be read; the message is a one-line reason."""

    kind = "model"


class UnsupportedChain(ItascError):
    """A chain that cannot be resolved (no closed-form inverse); the message says why."""

    kind = "unsupported-chain"


class BuildError(ItascError):
    """The C compiler is missing or failed, or the output folder cannot be written."""

    kind = "build"


class ControllerLoadError(ItascError):
    """A folder does not hold a loadable controller (manifest or library missing,
    or they do not belong together)."""

    kind = "controller"


class UsageError(ItascError, ValueError):
    """A bad command-line value or API argument (an option out of range, a bad
    configuration string, an unknown phase name)."""

    kind = "usage"


class SceneError(ItascError):
    """A simulation scene is missing or does not fit the controller (joints, actuators)."""

    kind = "scene"
