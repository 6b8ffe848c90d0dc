"""A tolerant tokenizer of spec text, for what must work while the text does not parse.

Semantic tokens and completion see the document as the user is typing it, mostly with a
syntax error somewhere. This lexer follows the grammar's terminals (``grammar/itasc.lark``:
NAME, NUMBER, STRING, COMMENT, UNIT and the quoted words) but never fails: a character
the grammar does not know becomes an ``error`` token of its own. It does not replace the
parser; nothing here decides whether a spec is valid.

The keywords are read from the grammar file (its quoted words), so a new keyword there is
a keyword here too.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

from ...resources import grammar_dir

# Token kinds: "comment" "string" "number" "unit" "name" "keyword" "op" "error"


@dataclass(frozen=True)
class Token:
    """One token; ``line`` and ``column`` 1-based in characters, ``end`` one past it (the
    same line: no terminal of the grammar spans lines)."""

    kind: str
    text: str
    line: int
    column: int
    end: int

    @property
    def key(self) -> tuple[int, int]:
        return (self.line, self.column)


# The grammar's UNIT terminal: after a number, a bracketed vector or a parenthesised
# expression (the parser's contextual lexer only takes it there).
_UNIT = re.compile(r"(?:(?:mm|cm|m|deg|rad|ms|s)(?:/s(?:\^[23])?)?|1/s|Hz)(?![A-Za-z0-9_])|%")
_PATTERNS = re.compile(r"""
    (?P<ws>[ \t\r\f\v]+)
  | (?P<comment>\#[^\n]*)
  | (?P<string>"[^"\n]*"?)
  | (?P<number>(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op>->|<=|>=|[{}\[\]().,:=<>+\-*/])
""", re.VERBOSE)

# Words that are keywords only right after `->` or `ramp`/`smooth` (the parser's soft
# keywords); elsewhere they are names. A sensor's settings (`noise`, `rate`, ...) are soft
# keywords of the parser too, keywords only inside a `sensor` statement: names here.
SOFT_KEYWORDS = frozenset({"hold", "by", "radius", "noise", "rate", "latency", "gate"})


@functools.cache
def keywords() -> frozenset[str]:
    """Every quoted word of the grammar (``task``, ``gain``, ``on``, ``deg`` is not one)."""
    try:
        text = (grammar_dir() / "itasc.lark").read_text(encoding="utf-8")
    except OSError:  # pragma: no cover - an installation without its grammar
        return frozenset()
    words = set(re.findall(r'"([A-Za-z_]+)"', text))
    return frozenset(words)


def lex(text: str) -> list[Token]:
    """All tokens of ``text`` but whitespace, in order. Never raises."""
    kw = keywords()
    out: list[Token] = []
    line, line_start, pos = 1, 0, 0
    n = len(text)
    prev: Token | None = None
    while pos < n:
        ch = text[pos]
        if ch == "\n":
            line, line_start, pos = line + 1, pos + 1, pos + 1
            continue
        col = pos - line_start + 1
        if prev is not None and (prev.kind == "number" or prev.text in ("]", ")")):
            m = _UNIT.match(text, pos)
            if m:
                tok = Token("unit", m.group(), line, col, col + len(m.group()))
                out.append(tok)
                prev, pos = tok, m.end()
                continue
        m = _PATTERNS.match(text, pos)
        if m is None:
            tok = Token("error", ch, line, col, col + 1)
            out.append(tok)
            prev, pos = tok, pos + 1
            continue
        kind = m.lastgroup or "error"
        value = m.group()
        pos = m.end()
        if kind == "ws":
            continue
        if kind == "name":
            soft = value in SOFT_KEYWORDS and prev is not None and prev.text in (
                "->", "ramp", "smooth")
            if (value in kw and value not in SOFT_KEYWORDS) or soft:
                kind = "keyword"
        tok = Token(kind, value, line, col, col + len(value))
        out.append(tok)
        if kind != "comment":
            prev = tok
    return out


def code_tokens(tokens: list[Token]) -> list[Token]:
    """The tokens without comments."""
    return [t for t in tokens if t.kind != "comment"]
