"""Semantic tokens: every token of the document with what it is, for highlighting.

Words the grammar fixes (keywords, units, numbers, strings, comments, operators) come from
the tolerant lexer, so they are right while the text does not parse; names get their
kind from the symbol index (a const, a joint, a chain, ...), or stay variables when the
index does not know them. :func:`encode` packs them the way LSP sends them (relative
positions in the negotiated code units).
"""

from __future__ import annotations

from dataclasses import dataclass

from ...front.source import Span
from .document import Snapshot
from .positions import UTF16, Lines, span_to_range

TOKEN_TYPES = ("keyword", "comment", "string", "number", "operator", "type", "variable",
               "parameter", "property", "function", "class", "enum", "enumMember",
               "struct", "interface", "event", "namespace")
TOKEN_MODIFIERS = ("declaration", "readonly", "defaultLibrary")

# symbol kind -> (token type, modifiers)
_KINDS: dict[str, tuple[str, tuple[str, ...]]] = {
    "const": ("variable", ("readonly",)), "param": ("parameter", ()),
    "flag": ("enumMember", ()), "robot": ("class", ()), "group": ("enum", ()),
    "joint": ("property", ()), "site": ("property", ()), "link": ("property", ()),
    "object": ("variable", ()), "frame": ("interface", ()), "chain": ("struct", ()),
    "coord": ("property", ()), "index": ("function", ()), "synergy": ("function", ()),
    "output": ("variable", ()), "constraint": ("event", ()), "phase": ("namespace", ()),
}
_FIXED: dict[str, tuple[str, tuple[str, ...]]] = {
    "builtin": ("variable", ("defaultLibrary",)),
    "function": ("function", ("defaultLibrary",)),
    "chain-type": ("type", ("defaultLibrary",)),
    "index-kind": ("type", ("defaultLibrary",)),
    "motion": ("keyword", ()),
}
_LEXICAL = {"keyword": "keyword", "comment": "comment", "string": "string",
            "number": "number", "unit": "type", "op": "operator"}


@dataclass(frozen=True)
class SemanticToken:
    span: Span  # one line
    type: str
    modifiers: tuple[str, ...] = ()


def semantic_tokens(snap: Snapshot) -> list[SemanticToken]:
    """Every token but error characters, in document order."""
    out: list[SemanticToken] = []
    ix = snap.index
    for t in snap.tokens:
        span = Span(t.line, t.column, t.line, t.end)
        if t.kind in _LEXICAL:
            out.append(SemanticToken(span, _LEXICAL[t.kind]))
            continue
        if t.kind != "name":
            continue
        kind, mods = "variable", ()
        key, declaration = None, False
        if ix is not None and not snap.stale:
            occ = ix.at(t.line, t.column)
            if occ is not None and (occ.span.line, occ.span.column) == (t.line, t.column):
                key, declaration = occ.key, occ.declaration
        elif ix is not None:
            sym = snap.symbol_by_name(t.text)
            key = sym.key if sym is not None else None
        if key is not None:
            if key[0] in _FIXED:
                kind, mods = _FIXED[key[0]]
            else:
                sym = ix.symbols.get(key) if ix is not None else None
                if sym is not None and sym.kind in _KINDS:
                    kind, mods = _KINDS[sym.kind]
        if declaration:
            mods = ("declaration",) + mods
        out.append(SemanticToken(span, kind, mods))
    return out


def encode(tokens: list[SemanticToken], lines: Lines, encoding: str = UTF16) -> list[int]:
    """LSP's flat list: per token delta line, delta start, length, type, modifier bits."""
    data: list[int] = []
    prev_line, prev_start = 0, 0
    for tok in tokens:
        sl, sc, el, ec = span_to_range(tok.span, lines, encoding)
        length = ec - sc if el == sl else 0
        if length <= 0:
            continue
        bits = 0
        for m in tok.modifiers:
            bits |= 1 << TOKEN_MODIFIERS.index(m)
        delta_line = sl - prev_line
        delta_start = sc - prev_start if delta_line == 0 else sc
        data.extend((delta_line, delta_start, length, TOKEN_TYPES.index(tok.type), bits))
        prev_line, prev_start = sl, sc
    return data
