"""What the editor features read about one document at one moment: a :class:`Snapshot`.

A snapshot is the text as it is now, parsed (cheap: a few ms), with the symbol index and
the tokens, plus what the last full check left (robot models, the checked program).
While the user types the text often does not parse; the index of the last text that did
parse is then kept (``stale``), and features look names up by their spelling instead of
their position.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...front import ir, syntax
from .analysis import Checked, Parsed, parse_document
from .index import Key, Symbol, SymbolIndex, build_index
from .lexer import Token, lex
from .positions import Lines


@dataclass(frozen=True)
class Snapshot:
    text: str  # as the editor has it (a BOM kept)
    path: Path | None
    lines: Lines
    parsed: Parsed
    index: SymbolIndex | None  # of this text, or of the last text that parsed (stale)
    stale: bool
    tokens: tuple[Token, ...]  # of this text, positions as spans count them (no BOM)
    program: ir.TaskProgram | None  # the check of exactly this text, if it passed
    models: dict[str, Any]

    tree: syntax.Spec | None = None  # the tree the index is of (this text's or the last good)

    @property
    def spec(self) -> syntax.Spec | None:
        return self.parsed.spec

    def token_at(self, line: int, column: int) -> Token | None:
        """The token under a 1-based point, or the one ending right before it."""
        best = None
        for t in self.tokens:
            if t.line == line and t.column <= column <= t.end:
                best = t
                if column < t.end:
                    return t
            elif (t.line, t.column) > (line, column):
                break
        return best

    def symbol_by_name(self, name: str) -> Symbol | None:
        """A declared name in any namespace (for a stale index, where positions moved)."""
        if self.index is None:
            return None
        for key in (("name", name), ("constraint", name), ("phase", name), ("joint", name)):
            s = self.index.symbols.get(key)
            if s is not None:
                return s
        return None

    def key_at(self, line: int, column: int) -> tuple[Key, Any] | None:
        """The symbol key under a point and the span it covers there (a Span or a Token)."""
        if self.index is None:
            return None
        if not self.stale:
            occ = self.index.at(line, column)
            return (occ.key, occ.span) if occ is not None else None
        tok = self.token_at(line, column)
        if tok is None or tok.kind != "name":
            return None
        s = self.symbol_by_name(tok.text)
        return (s.key, tok) if s is not None else None


def make_snapshot(text: str, path: Path | None, checked: Checked | None = None,
                  last_good: Parsed | None = None) -> Snapshot:
    """Parse ``text`` now; take models and the program from the last check ``checked``."""
    parsed = parse_document(text, path)
    models = dict(checked.models) if checked is not None else {}
    tree = parsed.spec
    stale = False
    if tree is None and last_good is not None and last_good.spec is not None:
        tree, stale = last_good.spec, True
    index = build_index(tree, models) if tree is not None else None
    program = None
    if checked is not None and checked.parsed.text == text:
        program = checked.program
    body = parsed.source.text if parsed.source is not None else text.removeprefix("\ufeff")
    return Snapshot(text, path, Lines.of(text), parsed, index, stale, tuple(lex(body)),
                    program, models, tree)
