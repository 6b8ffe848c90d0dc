"""One document through the compiler's front end, the way ``itascc check`` takes it.

:func:`check_document` gives the same diagnostics as ``itascc check FILE`` (parse, then
check; every error and every warning, with the checker's messages and spans), plus what
the editor features read: the syntax tree, the checked program when there is one, and
the robot models the spec names. :func:`parse_document` is the cheap half (parse only)
that hover and completion run on the text as it is now.

Nothing here raises: a failure of the compiler itself becomes an ``internal`` diagnostic
at the top of the file, so the server never loses a document to a bug.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...errors import SpecErrors
from ...front import ir, syntax
from ...front.diagnostics import Diagnostic
from ...front.source import Source, Span

# The parser keeps the comments of the current parse in a module-level list (for fmt), so
# two parses must not overlap: the check worker and a hover on the event loop both parse.
FRONT_LOCK = threading.RLock()


@dataclass(frozen=True)
class Parsed:
    """A document's text through the parser: the tree, or the diagnostics that stopped it."""

    text: str
    path: Path | None
    source: Source | None  # None when the text is not a spec at all (NUL, not UTF-8)
    spec: syntax.Spec | None
    diagnostics: tuple[Diagnostic, ...]


@dataclass(frozen=True)
class Checked:
    """A document through parse and check: what ``itascc check`` would print, the program
    (None if the spec has errors), and the robot models by robot name (None: missing or
    broken)."""

    parsed: Parsed
    diagnostics: tuple[Diagnostic, ...]
    program: ir.TaskProgram | None
    models: dict[str, Any] = field(default_factory=dict)


def display_name(path: Path | None) -> str:
    """The file name diagnostics carry (``itascc check`` shows the path it was given)."""
    return str(path) if path is not None else "<spec>"


def _internal(exc: BaseException, name: str) -> Diagnostic:
    return Diagnostic("internal", f"internal error in itascc: {type(exc).__name__}: {exc}; "
                      "this is a bug, please report it with the spec", Span(1, 1, 1, 2, name))


def parse_document(text: str, path: Path | None) -> Parsed:
    """Parse ``text`` as the spec at ``path`` (robot paths resolve against its folder)."""
    from ...front.parser import parse, source_from_bytes

    name = display_name(path)
    # A lone surrogate cannot come from a file; encoding it anyway makes it the front
    # end's "not UTF-8" error at its position instead of an exception here.
    data = text.encode("utf-8", "surrogatepass")
    with FRONT_LOCK:
        try:
            source = source_from_bytes(data, name, path)
        except SpecErrors as e:
            return Parsed(text, path, None, None, tuple(e.diagnostics))
        except Exception as e:  # noqa: BLE001 - never lose the document to a bug
            return Parsed(text, path, None, None, (_internal(e, name),))
        try:
            spec = parse(source)
        except SpecErrors as e:
            return Parsed(text, path, source, None, tuple(e.diagnostics))
        except Exception as e:  # noqa: BLE001
            return Parsed(text, path, source, None, (_internal(e, name),))
    return Parsed(text, path, source, spec, ())


def check_document(text: str, path: Path | None) -> Checked:
    """Parse and check ``text``: the diagnostics of ``itascc check``, warnings included."""
    from ...front.check import check

    parsed = parse_document(text, path)
    if parsed.spec is None or parsed.source is None:
        return Checked(parsed, parsed.diagnostics, None, {})
    program = None
    try:
        program, warnings = check(parsed.spec, parsed.source)
        diags = tuple(warnings)
    except SpecErrors as e:
        diags = tuple(e.diagnostics)
    except Exception as e:  # noqa: BLE001
        diags = (_internal(e, parsed.source.name),)
    models = load_models(parsed.spec, parsed.source)
    if program is not None:  # the checked models: with their bases and prefixes
        models.update({m.name: m for m in program.models})
    return Checked(parsed, diags, program, models)


def load_models(spec: syntax.Spec, source: Source) -> dict[str, Any]:
    """Robot name -> RobotModel for every `robot` statement (None when it does not load).
    ``load_robot`` caches by path and modification time, so after a check this costs a
    ``stat`` per robot."""
    from ...model.robot import load_robot

    out: dict[str, Any] = {}
    for item in spec.items:
        if isinstance(item, syntax.Robot) and item.name.name not in out:
            try:
                out[item.name.name] = load_robot(
                    source.directory / item.path.value, name=item.name.name,
                    prefix=item.prefix.value if item.prefix is not None else "")
            except Exception:  # noqa: BLE001 - the checker reports it; here: no model
                out[item.name.name] = None
    return out


def model_path(spec: syntax.Spec, source: Source, robot: str) -> Path | None:
    """The file of robot ``robot`` as the spec names it, resolved against its folder."""
    for item in spec.items:
        if isinstance(item, syntax.Robot) and item.name.name == robot:
            return source.directory / item.path.value
    return None
